"""The helper holds only what is shared: every public name is used by a notebook or by another public name.

Read from the files themselves: the notebooks' code cells (as `hu.NAME`) and the helper's own syntax
tree (names referenced inside the definition of another public function, class or constant).
"""

import ast
import json
import re
from pathlib import Path

import course
import hexleg_utils as hu

REPO = Path(__file__).resolve().parent.parent
HELPER = ast.parse((REPO / "hexleg_utils.py").read_text())


def _public_definitions():
    """{public name: the syntax node that defines it} for the helper's top level."""
    out = {}
    for node in HELPER.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
            out[node.name] = node
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name) and not target.id.startswith("_") and target.id != "__all__":
                    out[target.id] = node
    return out


def _notebook_code():
    """The course notebooks' code cells, comments left out (a name mentioned in a comment is not a use)."""
    cells = ("".join(cell["source"]) for path in course.course_notebooks()
             for cell in json.loads(path.read_text())["cells"] if cell["cell_type"] == "code")
    return "\n".join(re.sub(r"#.*", "", cell) for cell in cells)


def test_all_lists_exactly_the_public_names_the_helper_defines():
    assert sorted(hu.__all__) == sorted(_public_definitions())


def test_every_public_name_is_used_by_a_notebook_or_another_public_name():
    code = _notebook_code()
    definitions = _public_definitions()
    used_inside = {}
    for name, node in definitions.items():
        for ref in {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} - {name}:
            used_inside.setdefault(ref, set()).add(name)
    unused = [name for name in hu.__all__
              if not re.search(rf"\bhu\.{name}\b", code) and not used_inside.get(name)]
    assert unused == [], f"public but used by no notebook and no other public name: {unused}"


def test_every_course_notebook_names_the_same_kernel():
    """One kernelspec: a notebook whose kernelspec differs from the others' is marked modified when opened.

    Seen to fail: notebook 05 given {"name": "python3", "display_name": "Python 3"} (as it once had)."""
    specs = {path.name: json.loads(path.read_text())["metadata"].get("kernelspec")
             for path in course.course_notebooks()}
    assert len({json.dumps(spec, sort_keys=True) for spec in specs.values()}) == 1, specs
    assert next(iter(specs.values()))["name"] == "python3"
