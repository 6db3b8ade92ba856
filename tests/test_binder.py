"""Binder / JupyterHub images: what repo2docker would build from .binder/, checked without Docker.

`repo2docker --no-build --debug` prints the Dockerfile it would build from this repository (no Docker engine
is needed for that); the tests read it for the Python version, the one pip install of the student's pinned
environment and the postBuild step, and run postBuild itself in a throw-away venv.
"""

import os
import re
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from course import REPO

BINDER = REPO / ".binder"


@pytest.fixture(scope="module")
def dockerfile(tmp_path_factory):
    """The Dockerfile repo2docker would build from the repository (its stdout) and its log (stderr)."""
    repo2docker = Path(sys.executable).with_name("repo2docker")
    assert repo2docker.is_file(), "repo2docker missing: make test installs tests/requirements.txt"
    # as BinderHub runs it: user jovyan, uid 1000 (repo2docker's default is the uid running it: root in CI)
    done = subprocess.run([str(repo2docker), "--no-build", "--debug", "--user-id", "1000", "--user-name", "jovyan",
                           str(REPO)], capture_output=True, text=True, timeout=120, cwd=tmp_path_factory.mktemp("r2d"))
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout, done.stderr


def requirements(path):
    """The requirement lines of a pip file, following -r includes (relative to the file, as pip reads them)."""
    lines = []
    for raw in path.read_text().splitlines():
        line = raw.split("#")[0].strip()
        if line.startswith("-r "):
            lines += requirements(path.parent / line[3:].strip())
        elif line:
            lines.append(line)
    return lines


def test_binder_builds_python_3_11_the_course_needs(dockerfile):
    # numpy 2.4.6 has no wheel for Python 3.10, repo2docker's default without runtime.txt
    stdout, stderr = dockerfile
    assert "python=3.11" in stderr
    # the conda lock file it copies in is the 3.11 one (its name escaped: "." -> "-2e", "-" -> "-2d")
    # (linux-64 on an x86_64 host, linux-aarch64 on an ARM one: repo2docker picks the host's)
    assert re.search(r"environment-2epy-2d3-2e11-2dlinux-2d(64|aarch64)-2elock", stdout)
    assert sys.version_info[:2] == (3, 11)          # the venv the tests run in: the same Python as Binder's


def test_binder_installs_exactly_the_students_pinned_environment_then_runs_postbuild(dockerfile):
    stdout, _ = dockerfile
    steps = [line for line in stdout.splitlines() if line.startswith("RUN ")]
    pip = [s for s in steps if "pip install" in s]
    assert pip == ['RUN ${KERNEL_PYTHON_PREFIX}/bin/pip install --no-cache-dir -r ".binder/requirements.txt"']
    # the install runs after the whole repository is copied in, so the -r ../environment.txt it follows is there
    assert stdout.index("COPY --chown=1000:1000 src/ ${REPO_DIR}/") < stdout.index(pip[0][4:])
    assert steps.index(pip[0]) < steps.index("RUN ./.binder/postBuild")
    assert requirements(BINDER / "requirements.txt") == requirements(REPO / "environment.txt")
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+==[\w.]+", line) for line in requirements(REPO / "environment.txt"))
    assert not any(line.startswith(("pytest", "nbval", "playwright", "jupyter-book"))
                   for line in requirements(BINDER / "requirements.txt"))       # the tests' tools stay out


def test_postbuild_makes_hexleg_utils_importable_from_any_folder_and_lab_quiet(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    env = dict(os.environ, PATH=f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}")
    env.pop("PYTHONPATH", None)
    # the image's `jupyter`, standing in: it records what postBuild asks of it
    (venv / "bin" / "jupyter").write_text(f"#!/bin/sh\necho \"$@\" >> {tmp_path / 'jupyter-calls'}\n")
    (venv / "bin" / "jupyter").chmod(0o755)
    bash = shutil.which("bash")
    subprocess.run([bash, str(BINDER / "postBuild")], cwd=REPO, env=env, check=True, timeout=60)
    assert (tmp_path / "jupyter-calls").read_text().split() == [           # no news toast, as `make lab`
        "labextension", "disable", "--level=sys_prefix", "@jupyterlab/apputils-extension:announcements"]
    found = subprocess.run([str(venv / "bin" / "python"), "-c",
                            "import importlib.util as u; print(u.find_spec('hexleg_utils').origin)"],
                           cwd=tmp_path, env=env, capture_output=True, text=True, timeout=60)
    assert found.returncode == 0, found.stderr
    assert Path(found.stdout.strip()) == REPO / "hexleg_utils.py"
    assert sysconfig.get_paths()["purelib"] != str(venv)         # the throw-away venv, not this one, was changed
