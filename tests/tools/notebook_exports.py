"""The scenes the notebooks export to build/, made on demand: one source for the browser tests, `make site`
and `make bench`.

Notebook 06 writes build/leg-step.html and notebook 07 build/hexapod-tripod.html. ``exported_scene(name)``
returns that path, first running the notebook when the file is missing or older than the notebook or
hexleg_utils.py, so what a test opens is what the notebook as it stands exports. In `make test`, nbval
runs 06 and 07 before the browser tests, which then find the files fresh and run nothing.
"""

import sys

from course import BUILD, NOTEBOOKS, REPO

HELPER = REPO / "hexleg_utils.py"
EXPORTS = {   # the file in build/ -> the notebook that writes it
    "leg-step.html": "06-meshcat-animation.ipynb",
    "hexapod-tripod.html": "07-hexapod-tripod-gait.ipynb",
    "leg-dynamics.html": "08-leg-dynamics.ipynb",
    "hexapod-physics.html": "09-hexapod-physics.ipynb",
}


def run_in_memory(path):
    """Execute a notebook top to bottom in a fresh python3 kernel, from notebooks/, without saving it."""
    import nbformat
    from nbclient import NotebookClient
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()


def is_stale(name):
    """True if build/`name` is missing or older than its notebook or hexleg_utils.py."""
    path = BUILD / name
    sources = (NOTEBOOKS / EXPORTS[name], HELPER)
    return not path.exists() or path.stat().st_mtime < max(s.stat().st_mtime for s in sources)


def exported_scene(name):
    """The path of build/`name` ("leg-step.html" or "hexapod-tripod.html") as its notebook exports it,
    the notebook run first (in memory) when the file is stale."""
    if is_stale(name):
        notebook = EXPORTS[name]
        print(f"{name} is missing or older than {notebook} or hexleg_utils.py: running {notebook}", file=sys.stderr)
        run_in_memory(NOTEBOOKS / notebook)
        if is_stale(name):
            raise RuntimeError(f"{notebook} ran to the end but did not write {BUILD / name}")
    return BUILD / name
