"""pytest settings for the course notebooks (not a notebook: you can leave this file alone).

Any pytest run that reaches this folder reads it, `make test` or a plain
`pytest --nbval notebooks/06-meshcat-animation.ipynb`, so both run the notebooks the same way:

- nbval's options: the kernel of the Python running pytest (--nbval-current-env), the sanitize file
  tests/sanitize.cfg (the viewer's port varies), a cell timeout of 300 s; options given on the command
  line win.
- only the course's notebooks (tests/tools/course.py) are collected: your own notebooks and files here
  (Untitled.ipynb, 03-jacobian-Copy1.ipynb, a folder of yours, ...) are left alone unless you name them
  on the command line (`pytest --nbval notebooks/Untitled.ipynb`, or a folder of yours).
- kernels write their history and caches under build/run-home/, not in your home folder, and run with
  the hash seed the stored outputs were made with (PYTHONHASHSEED=0, unless you set another).
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "tools"))
import course  # noqa: E402

SANITIZE = course.REPO / "tests" / "sanitize.cfg"
CELL_TIMEOUT_S = 300        # s: far above the slowest cell (seconds, on a loaded 2-core machine); nbval's default is 2000
NBVAL_DEFAULT_TIMEOUT = 2000
_LEFT_ALONE = pytest.StashKey()   # the files of this folder that were not collected

course.set_run_environment()   # for the kernels: history and caches in build/run-home/, the outputs' hash seed


def pytest_configure(config):
    option = config.option
    if not getattr(option, "nbval", False) and not getattr(option, "nbval_lax", False):
        return
    if option.nbval_kernel_name is None:
        option.nbval_current_env = True
    if option.nbval_sanitize_with is None:
        option.nbval_sanitize_with = str(SANITIZE)
    if int(option.nbval_cell_timeout) == NBVAL_DEFAULT_TIMEOUT:
        option.nbval_cell_timeout = CELL_TIMEOUT_S


def _command_line_paths(config):
    here = Path(config.invocation_params.dir)
    return [Path(here, arg.split("::")[0]).resolve() for arg in config.args]


def pytest_ignore_collect(collection_path, config):
    if not collection_path.is_file() or course.is_course_notebook(collection_path):
        return None
    path, here = collection_path.resolve(), course.NOTEBOOKS.resolve()
    for asked in _command_line_paths(config):
        if asked == path or (here in asked.parents and asked in path.parents):
            return None                              # named on the command line, or in a folder of yours named there
    config.stash.setdefault(_LEFT_ALONE, []).append(collection_path)
    return True


def pytest_terminal_summary(terminalreporter, config):
    here = course.NOTEBOOKS.resolve()
    if not any(a == here or a in here.parents for a in _command_line_paths(config)):
        return                                       # notebooks/ was not asked for as a whole: nothing to say
    left = [p for p in config.stash.get(_LEFT_ALONE, []) if p.suffix == ".ipynb"]
    if left:
        names = ", ".join(p.relative_to(course.NOTEBOOKS).as_posix() for p in left)
        terminalreporter.write_line(f"notebooks/: not course notebooks, left alone: {names}")

