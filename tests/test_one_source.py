"""The helper holds only what is shared: what two notebooks, or a notebook and another public name, use.

Read from the files themselves: the notebooks' code cells (as `hu.NAME`) and the helper's own syntax
tree (names referenced inside the definition of another public function, class or constant, directly or
through the private helpers it calls).
"""

import ast
import json
import re
from pathlib import Path

import course
import hexleg_utils as hu

REPO = Path(__file__).resolve().parent.parent
HELPER = ast.parse((REPO / "hexleg_utils.py").read_text())


def _definitions(tree=HELPER, public=True):
    """{name: the syntax node that defines it} for the helper's top level, public names (or private ones)."""
    out = {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            out[node.name] = node
        elif isinstance(node, ast.Assign):
            out |= {target.id: node for target in node.targets if isinstance(target, ast.Name)}
    return {name: node for name, node in out.items()
            if name != "__all__" and name.startswith("_") != public}


def _public_definitions():
    return _definitions()


def _notebooks_using():
    """{public name: the course notebooks whose code cells use it as hu.NAME}, comments left out (a name mentioned
    in a comment is not a use)."""
    out = {}
    for path in course.course_notebooks():
        code = "\n".join(re.sub(r"#.*", "", "".join(cell["source"]))
                         for cell in json.loads(path.read_text())["cells"] if cell["cell_type"] == "code")
        for name in re.findall(r"\bhu\.([A-Za-z_]\w*)", code):
            out.setdefault(name, set()).add(path.name)
    return out


def _public_users(tree=HELPER):
    """{name: the public names whose definitions use it, directly or through the private helpers they call}."""
    public, private = _definitions(tree), _definitions(tree, public=False)
    refs = {name: {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} - {name}
            for name, node in {**public, **private}.items()}
    users = {}
    for user in public:
        seen, todo = set(), list(refs[user])
        while todo:
            name = todo.pop()
            if name not in seen:
                seen.add(name)
                todo += refs.get(name, set()) if name in private else []
        for name in seen:
            users.setdefault(name, set()).add(user)
    return users


def not_shared(tree=HELPER, notebooks=None):
    """Public names the rule keeps out of the helper: those no notebook reaches (directly, or through a chain of
    public users that starts in a notebook: two unused names that use each other are still unused), and those
    reached but used by one notebook only and by no reached public name."""
    notebooks = _notebooks_using() if notebooks is None else notebooks
    users = _public_users(tree)
    reached = {name for name in _definitions(tree) if notebooks.get(name)}
    while True:
        more = {name for name in _definitions(tree) if users.get(name, set()) & reached} - reached
        if not more:
            break
        reached |= more
    return sorted(name for name in _definitions(tree)
                  if name not in reached or not (len(notebooks.get(name, ())) >= 2 or users.get(name, set()) & reached))


def test_all_lists_exactly_the_public_names_the_helper_defines():
    assert sorted(hu.__all__) == sorted(_public_definitions())


def test_each_public_name_serves_two_notebooks_or_a_notebook_and_another_public_name():
    """The rule's strict reading. What one notebook alone uses lives in that notebook (cells tagged "definitions").
    Seen to fail: on the helper before issue 9's last step it named matlab_function_block (03), to_urdf (04),
    simulate and symbolic_dynamics (08)."""
    assert not_shared() == []


MADE_UP = ast.parse("""
LIMIT = 1.0                              # used by `shared` only: kept (a notebook and another public name)
def shared(x): return _clip(x) * LIMIT   # two notebooks
def _clip(x): return through_private(x)  # a private helper: its uses count for `shared`
def through_private(x): return x         # used only via _clip by `shared`: kept
def single(x): return x                  # one notebook, no public user: out
def orphan(x): return x                  # nothing: out
def ping(x): return pong(x)              # ping and pong use each other, no notebook reaches them: out
def pong(x): return ping(x)
def _dead(x): return dead_end(x)         # a private helper no public name calls
def dead_end(x): return x                # used by _dead only: out
def caller(x): return helped(x)          # one notebook, but it uses `helped`
def helped(x): return x                  # used by `caller` (reached): kept
""")


def test_not_shared_follows_the_chain_of_users_back_to_a_notebook():
    """On a made-up helper and made-up notebook uses. Seen to fail: with the users counted whether or not a
    notebook reaches them (the rule as first written), ping and pong were kept."""
    notebooks = {"shared": {"01.ipynb", "02.ipynb"}, "single": {"03.ipynb"}, "caller": {"04.ipynb"}}
    assert not_shared(MADE_UP, notebooks) == ["caller", "dead_end", "orphan", "ping", "pong", "single"]


def test_every_course_notebook_names_the_same_kernel():
    """One kernelspec: a notebook whose kernelspec differs from the others' is marked modified when opened.

    Seen to fail: notebook 05 given {"name": "python3", "display_name": "Python 3"} (as it once had)."""
    specs = {path.name: json.loads(path.read_text())["metadata"].get("kernelspec")
             for path in course.course_notebooks()}
    assert len({json.dumps(spec, sort_keys=True) for spec in specs.values()}) == 1, specs
    assert next(iter(specs.values()))["name"] == "python3"
