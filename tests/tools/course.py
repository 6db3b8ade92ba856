"""Which notebooks are the course, and where a run of them writes: one source for the Makefile, the tests,
`make notebooks` and `make site`.

The course is the fixed list COURSE, in course order. Any other file in notebooks/ is a student's own
(Untitled.ipynb, JupyterLab's 03-jacobian-Copy1.ipynb, a folder of exercises): no make target collects,
re-runs, rewrites or publishes it. A new course notebook is added here, and to the README's contents
(tests/test_make_targets.py checks that the two agree and that every notebook listed is there).

``set_run_environment()`` points what a run writes outside the repository (IPython's history and profile,
Jupyter's runtime, data and config files, matplotlib's font cache, Octave's history) at build/run-home/, so the
tests, `make notebooks` and `make site` leave the home folder alone.

    python3 tests/tools/course.py      # prints the course notebooks, one a line, for the Makefile

Standard library only: the Makefile runs this before the venv exists.
"""

import os
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
BUILD = REPO / "build"
RUN_HOME = BUILD / "run-home"

COURSE = (
    "01-dh-table.ipynb",
    "02-forward-kinematics.ipynb",
    "03-jacobian.ipynb",
    "04-pinocchio-crosscheck.ipynb",
    "05-resolved-rate-step.ipynb",
    "06-meshcat-animation.ipynb",
    "07-hexapod-tripod-gait.ipynb",
    "08-leg-dynamics.ipynb",
    "09-hexapod-physics.ipynb",
    "10-velocity-force-and-screws.ipynb",
    "11-numerical-ik.ipynb",
    "12-appendix-seed-audit.ipynb",
)


def course_notebooks():
    """The course's notebooks as paths, in course order."""
    return [NOTEBOOKS / name for name in COURSE]


def is_course_notebook(path):
    """True if `path` (any spelling of it) is one of the course's notebooks."""
    return Path(path).resolve() in {p.resolve() for p in course_notebooks()}


def not_course(directory=NOTEBOOKS):
    """Notebooks under `directory` that are not the course's (a student's own), hidden folders left out."""
    found = []
    for path in sorted(Path(directory).rglob("*.ipynb")):
        hidden = any(part.startswith(".") for part in path.relative_to(directory).parts)
        if not hidden and not is_course_notebook(path):
            found.append(path)
    return found


# what a notebook run writes under the home folder unless told otherwise -> where it goes instead
RUN_DIRS = {
    "IPYTHONDIR": "ipython",                    # ~/.ipython: profile, history.sqlite
    "JUPYTER_RUNTIME_DIR": "jupyter/runtime",   # ~/.local/share/jupyter/runtime: kernel connection files
    "JUPYTER_DATA_DIR": "jupyter/data",         # ~/.local/share/jupyter: notebook signatures, secrets
    "JUPYTER_CONFIG_DIR": "jupyter/config",     # ~/.jupyter: the `migrated` marker; a person's config not read
    "MPLCONFIGDIR": "matplotlib",               # ~/.config/matplotlib, ~/.cache/matplotlib: the font cache
}
RUN_FILES = {
    "OCTAVE_HISTFILE": "octave/history",        # ~/.local/share/octave/history
}
# the kernels' environment the stored outputs were made with (sympy orders some terms by hash); the Makefile
# exports the same for the processes it starts itself
NOTEBOOK_ENV = {"PYTHONHASHSEED": "0", "MPLBACKEND": "Agg"}


def set_run_environment(home=RUN_HOME):
    """Set os.environ for running notebooks and tests, so this process and every kernel, server or tool it
    starts inherit it: RUN_DIRS and RUN_FILES point under `home` (folders made if missing; a value already set
    is replaced, the point being to keep a person's own profile out of it), NOTEBOOK_ENV where not already set.
    Returns the variables and the values set."""
    home = Path(home)
    changes = {}
    for variable, sub in RUN_DIRS.items():
        (home / sub).mkdir(parents=True, exist_ok=True)
        changes[variable] = str(home / sub)
    for variable, sub in RUN_FILES.items():
        (home / sub).parent.mkdir(parents=True, exist_ok=True)
        changes[variable] = str(home / sub)
    os.environ.update(changes)
    for variable, value in NOTEBOOK_ENV.items():
        changes[variable] = os.environ.setdefault(variable, value)
    return changes


if __name__ == "__main__":
    for path in course_notebooks():
        print(path.relative_to(REPO).as_posix())
