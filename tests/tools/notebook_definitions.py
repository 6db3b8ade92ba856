"""The lesson code of a notebook: its code cells tagged "definitions", run for the tests and `make bench`.

What one notebook teaches lives in that notebook, not in hexleg_utils (which holds only what two notebooks, or a
notebook and another helper function, use). Its functions are written in cells tagged "definitions" (cell
metadata tags, as JupyterLab's property inspector sets them), and the tests and benchmarks load exactly those
cells, so what is tested is what the student reads.

    ns = definitions("08-leg-dynamics", "simulate")     # a LookupError if no definitions cell defines simulate
    ns["simulate"](...)

A definitions cell is plain Python, except for line magics at its start (`%matplotlib inline`), which are left
out; any other IPython syntax (a `%%` cell magic, a `%` or `!` line after the first code) is refused, naming the
notebook and the cell. Each cell is compiled as "<notebook> cell <i>" (its index in the notebook's cells) and its
source is registered with linecache, so a traceback through notebook code shows the notebook's own lines. The
cells run in a fresh namespace named notebook_<stem>, under np.printoptions() and matplotlib.rc_context(), so
the print options and rcParams the import cell sets do not leak into the test session.
"""

import json
import linecache
from pathlib import Path

import matplotlib
import numpy as np

NOTEBOOKS = Path(__file__).resolve().parents[2] / "notebooks"
TAG = "definitions"


def notebook_path(notebook):
    """The .ipynb file of `notebook`: a stem ("03-jacobian") in notebooks/, or a path."""
    return Path(notebook) if str(notebook).endswith(".ipynb") else NOTEBOOKS / f"{notebook}.ipynb"


def definition_cells(path):
    """(cell index, source) of each code cell tagged "definitions" in the notebook at `path`, in order."""
    cells = json.loads(Path(path).read_text(encoding="utf-8"))["cells"]
    return [(i, "".join(cell["source"])) for i, cell in enumerate(cells)
            if cell["cell_type"] == "code" and TAG in cell.get("metadata", {}).get("tags", [])]


def python_source(source, where):
    """The cell's source as Python: its leading line magics (% lines before the first code) blanked, so the line
    numbers stay the cell's. Else a SyntaxError at `where` ("08-leg-dynamics.ipynb cell 56") and the line, for a
    cell magic, or a magic or shell line anywhere else."""
    lines = source.splitlines()
    if source.lstrip().startswith("%%"):
        first = next(line for line in lines if line.strip())
        raise SyntaxError(f"a cell magic ({first.strip()!r}) in a cell tagged {TAG!r}: its code must be plain "
                          "Python (only line magics before the first code, such as %matplotlib, are left out)",
                          (where, lines.index(first) + 1, 1, first))
    leading = 0
    while leading < len(lines) and (lines[leading].startswith("%") or not lines[leading].strip()):
        leading += 1
    code = "\n".join([""] * leading + lines[leading:]) + "\n"
    try:
        compile(code, where, "exec")
    except SyntaxError as exc:
        line = lines[exc.lineno - 1] if exc.lineno and exc.lineno <= len(lines) else ""
        if line.lstrip().startswith(("%", "!")):
            raise SyntaxError(f"IPython syntax ({line.strip()!r}) in a cell tagged {TAG!r}: only line magics "
                              "before the cell's first code are left out",
                              (where, exc.lineno, 1, line)) from None
        raise
    return code


def definitions(notebook, *names):
    """A fresh namespace (dict) in which notebook `notebook` ("03-jacobian", or a path) ran its "definitions"
    cells in order. Each of `names` must be defined there, else a LookupError naming the notebook, the tag and
    the names the cells do define; with no cell tagged at all, a LookupError saying so."""
    path = notebook_path(notebook)
    cells = definition_cells(path)
    if not cells:
        raise LookupError(f"{path.name}: no code cell is tagged {TAG!r} (cell metadata tags), so none of "
                          f"{list(names) or 'its lesson code'} can be loaded from it")
    ns = {"__name__": f"notebook_{path.stem}"}
    with np.printoptions(), matplotlib.rc_context():
        for i, source in cells:
            where = f"{path.name} cell {i}"
            code = python_source(source, where)
            linecache.cache[where] = (len(source), None, source.splitlines(keepends=True), where)
            exec(compile(code, where, "exec"), ns)
    missing = [name for name in names if name not in ns]
    if missing:
        found = sorted(name for name in ns if not name.startswith("__"))
        raise LookupError(f"{path.name}: no cell tagged {TAG!r} (cells {[i for i, _ in cells]}) defines "
                          f"{', '.join(map(repr, missing))}; they define: {', '.join(found)}")
    return ns
