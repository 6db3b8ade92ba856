"""The course notebooks read on the site at 100 % zoom (issue 12, item 5).

- No code line is longer than the site's code column shows: it clips longer lines instead of wrapping them.
- Every notebook that draws with matplotlib sets the course's one figure resolution, in the cell that imports
  pyplot (before any figure), the same in every notebook: a figure of about 8 in then fills the text column at
  its own size, and one notebook's text is as large as the next one's.

And the lesson code the tests load (cells tagged "definitions", tests/tools/notebook_definitions.py) stays what
the student reads:

- Every definitions cell is at most 20 lines (issue 9: "Notebook cells of 20 lines or fewer" where they teach).
- No other cell rebinds a name a definitions cell defines: the tests run the definitions cells alone, so a later
  cell that redefines `simulate` or changes a constant would make the notebook teach what is not tested.

All read the notebooks' JSON only (no kernel), so they run in a second and name the cell and line to fix.
"""

import ast
import json
import re

import pytest
from IPython.core.inputtransformer2 import TransformerManager

import course
from notebook_definitions import TAG, definition_cells, python_source

MAX_CODE_LINE = 100     # characters: what the site's code column shows (the README's and the house style's limit)
COURSE_DPI = 100        # the course's plt.rcParams["figure.dpi"]: 8 in -> 800 px, the site's text column
MAX_DEFINITIONS_LINES = 20   # issue 9 and the house style: lesson code in cells of 20 lines or fewer

SETS_DPI = re.compile(r"""figure\.dpi["']\]\s*=(?!=)|["']figure\.dpi["']\s*:""")   # rcParams[...] = , {...: }
IMPORTS_MATPLOTLIB = re.compile(r"^\s*(import matplotlib|from matplotlib)", re.MULTILINE)
IMPORTS_PYPLOT = re.compile(r"^\s*import matplotlib\.pyplot as plt\s*$", re.MULTILINE)

NOTEBOOKS = course.course_notebooks()


def code_cells(path):
    """(cell index, source) of each code cell of the notebook at `path`."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    return [(n, "".join(c["source"])) for n, c in enumerate(nb["cells"]) if c["cell_type"] == "code"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_code_line_is_longer_than_the_site_shows(path):
    too_long = [f"cell {n}, line {k}: {len(line)} characters: {line.strip()[:60]}..."
                for n, source in code_cells(path)
                for k, line in enumerate(source.splitlines(), start=1) if len(line) > MAX_CODE_LINE]
    assert not too_long, (f"{path.name}: {len(too_long)} code lines over {MAX_CODE_LINE} characters "
                          "(the site clips them):\n" + "\n".join(too_long))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_a_notebook_that_draws_sets_the_course_figure_dpi_where_it_imports_pyplot(path):
    cells = code_cells(path)
    mentions = [(n, line.strip()) for n, source in cells for line in source.splitlines()
                if SETS_DPI.search(line)]
    if not any(IMPORTS_MATPLOTLIB.search(source) for _, source in cells):
        assert not mentions, f"{path.name} sets figure.dpi but never imports matplotlib: {mentions}"
        return
    expected = f'plt.rcParams["figure.dpi"] = {COURSE_DPI}'
    assert [line for _, line in mentions] == [expected], (
        f"{path.name}: figure.dpi must be set once, as `{expected}`; found {mentions or 'none'}")
    pyplot_cell = next(n for n, source in cells if IMPORTS_PYPLOT.search(source))
    assert mentions[0][0] == pyplot_cell, (
        f"{path.name}: figure.dpi is set in cell {mentions[0][0]}, not in the cell that imports pyplot "
        f"(cell {pyplot_cell}), before any figure")


def bound_names(code):
    """The names a cell's code binds at its top level: assignments (also for, with, except and := targets),
    imports, def and class; not the names local to a function, lambda or comprehension."""
    names = set()

    def visit(node):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
            return                                            # its body is its own scope
        if isinstance(node, (ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)):
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update(alias.asname or alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, (ast.Store, ast.Del)):
            names.add(node.id)
        elif isinstance(node, ast.ExceptHandler) and node.name:
            names.add(node.name)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(code))
    return names


def imports(code):
    """{name: the module (or module.attribute) a top-level import binds it to}."""
    return {alias.asname or alias.name.split(".")[0]: (f"{node.module}.{alias.name}" if isinstance(node, ast.ImportFrom)
                                                       else alias.name if alias.asname else alias.name.split(".")[0])
            for node in ast.parse(code).body if isinstance(node, (ast.Import, ast.ImportFrom)) for alias in node.names}


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_definitions_cell_is_at_most_20_lines(path):
    long = [f"cell {i}: {len(source.splitlines())} lines, from {source.splitlines()[0][:50]!r}"
            for i, source in definition_cells(path) if len(source.splitlines()) > MAX_DEFINITIONS_LINES]
    assert not long, (f"{path.name}: cells tagged {TAG!r} longer than {MAX_DEFINITIONS_LINES} lines (split them):\n"
                      + "\n".join(long))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_no_other_cell_rebinds_a_name_a_definitions_cell_defines(path):
    defined = {}                                              # name: the definitions cell that binds it
    for i, source in definition_cells(path):
        for name in bound_names(python_source(source, f"{path.name} cell {i}")):
            defined.setdefault(name, i)
    tagged = {i for i, _ in definition_cells(path)}
    transform = TransformerManager().transform_cell          # IPython's magics and ! lines into calls

    def to_python(source):                                   # a %%seed_leg cell: the code it runs
        return transform(source.split("\n", 1)[1] if source.startswith("%%") else source)
    same = {name: module for i, source in definition_cells(path)
            for name, module in imports(python_source(source, f"{path.name} cell {i}")).items()}
    rebound = [f"cell {n} rebinds {name!r} (defined in cell {defined[name]})"
               for n, source in code_cells(path) if n not in tagged
               for name in sorted(bound_names(to_python(source)) & set(defined))
               if imports(to_python(source)).get(name, ...) != same.get(name)]   # `import math` twice: one module
    assert not rebound, (f"{path.name}: the tests load only the cells tagged {TAG!r}; a later cell that rebinds "
                         "one of their names makes the notebook run other code than the tests:\n" + "\n".join(rebound))
