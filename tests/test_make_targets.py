"""The make targets and a student's work: nothing of theirs is collected, re-run, rewritten, published or
deleted, and a run writes only under build/ and temporary folders.

The targets run in a copy of the repository in a temporary folder (the working tree's files, committed to a
fresh git repository there), with a student's work added: an Untitled.ipynb whose cell fails, JupyterLab's
"Duplicate" of notebook 03 (03-jacobian-Copy1.ipynb) with an output of the student's own, and a course
notebook in which the student ran a cell. Each target runs as from a person's shell whose home folder is an
empty temporary folder, which must stay empty. The copy uses this venv as its .venv, and make runs with
`-o venv`, so the venv and its .pth line (which points at the real repository) are never touched; PYTHONPATH
makes the copy's kernels import the copy's hexleg_utils.py.
"""

import json
import os
import re
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
import uuid
from pathlib import Path

import nbformat
import pytest

import build_site
import course
import run_notebooks
from conftest import require_tool

REPO = course.REPO
STUDENT_OUTPUT = "my answer: 42 (worked out in class)"


def course_copy(dest):
    """The working tree's files (tracked and untracked, not ignored) at `dest`, committed to a new git repository."""
    git = require_tool("git", "apt-get install git")
    dest.mkdir(parents=True, exist_ok=True)
    listed = subprocess.run([git, "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO,
                            capture_output=True, text=True, check=True).stdout.split("\0")
    for name in filter(None, listed):
        source = REPO / name
        if not source.is_file():                                       # deleted in the working tree
            continue
        if source.suffix == ".ipynb" and not course.is_course_notebook(source):
            continue                                                   # a student's own, in the real tree
        (dest / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(source, dest / name)
    (dest / ".venv").symlink_to(Path(sys.prefix), target_is_directory=True)
    for args in (["init", "-q"], ["add", "-A"],
                 ["-c", "user.name=hexleg tests", "-c", "user.email=tests@invalid", "-c", "commit.gpgsign=false",
                  "commit", "-q", "-m", "the course as the working tree has it"]):
        subprocess.run([git, *args], cwd=dest, check=True, capture_output=True)
    return dest


# set by tests/conftest.py for this run, or by a person's shell: unset, a target must find its own way
OUTSIDE = ("XDG_CONFIG_HOME", "XDG_CACHE_HOME", "XDG_DATA_HOME", "XDG_STATE_HOME", "XDG_RUNTIME_DIR",
           "PYTHONHASHSEED", "MPLBACKEND", "MAKEFLAGS", "MFLAGS", "MAKELEVEL", *course.RUN_DIRS, *course.RUN_FILES)


def environment(copy, home):
    """The environment of a person's shell in the copy, their home folder `home` (empty)."""
    env = {k: v for k, v in os.environ.items() if k not in OUTSIDE}
    return dict(env, PYTHONPATH=str(copy), HOME=str(home))


def make(copy, *args):
    """`make -o venv -o test-venv ARGS` in the classroom copy (the venv is used as it is, never rebuilt or re-pointed)."""
    return subprocess.run(["make", "-o", "venv", "-o", "test-venv", *args], cwd=copy, env=environment(copy, copy.parent / "home"),
                          capture_output=True, text=True, timeout=600)


def home_contents(home):
    return sorted(str(p.relative_to(home)) for p in home.rglob("*"))


def notebook_with_output(source, text):
    nb = nbformat.v4.new_notebook()
    cell = nbformat.v4.new_code_cell(source, execution_count=1)
    cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
    nb.cells = [cell]
    return nb


@pytest.fixture(scope="module")
def classroom(tmp_path_factory):
    """A copy of the course with a student's work in notebooks/; returns (copy, {name: bytes as the student left it})."""
    require_tool("make", "apt-get install make")
    copy = course_copy(tmp_path_factory.mktemp("classroom") / "course")
    (copy.parent / "home").mkdir()                  # the student's home folder, for every make run (make())
    notebooks = copy / "notebooks"
    untitled = notebook_with_output('raise RuntimeError("half-done: my own work")', "")
    nbformat.write(untitled, notebooks / "Untitled.ipynb")
    duplicate = nbformat.read(notebooks / "03-jacobian.ipynb", as_version=4)
    duplicate.cells.append(notebook_with_output(f'print("{STUDENT_OUTPUT}")', STUDENT_OUTPUT + "\n").cells[0])
    nbformat.write(duplicate, notebooks / "03-jacobian-Copy1.ipynb")
    student = {name: (notebooks / name).read_bytes() for name in ("Untitled.ipynb", "03-jacobian-Copy1.ipynb")}
    return copy, student


def assert_untouched(copy, student):
    """The student's notebooks are as they left them, and nothing was written in their home folder."""
    for name, data in student.items():
        assert (copy / "notebooks" / name).read_bytes() == data, f"{name} was changed"
    assert home_contents(copy.parent / "home") == []


# ---------------------------------------------------------------- which notebooks are the course

def test_course_list_is_what_the_readme_lists_and_every_one_is_there():
    # in CI, a fresh clone: there means committed
    assert [name for name in course.COURSE if not (course.NOTEBOOKS / name).is_file()] == []
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    contents = readme[readme.index("## Contents"):readme.index("\n## ", readme.index("## Contents") + 1)]
    assert re.findall(r"\]\(notebooks/([^)]+\.ipynb)\)", contents) == list(course.COURSE)


def test_make_test_collects_the_course_notebooks_and_not_a_students_own(classroom):
    copy, student = classroom
    done = make(copy, "test", "PYTEST_ARGS=--collect-only -q --ignore=tests")     # the notebooks' part of make test
    assert done.returncode == 0, done.stdout + done.stderr
    collected = {line.split("::")[0] for line in done.stdout.splitlines() if line.startswith("notebooks/") and "::" in line}
    assert collected == {f"notebooks/{name}" for name in course.COURSE}
    assert "notebooks/: not course notebooks, left alone: 03-jacobian-Copy1.ipynb, Untitled.ipynb" in done.stdout
    assert_untouched(copy, student)


def test_plain_pytest_from_the_root_collects_the_tests_and_only_the_course_notebooks(classroom):
    copy, student = classroom
    done = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", "--collect-only", "-q",
                           "--nbval", "--doctest-modules"], cwd=copy, env=environment(copy, copy.parent / "home"),
                          capture_output=True, text=True, timeout=600)
    # both conftest.py files are modules named "conftest": the tests must still import theirs
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    collected = {line.split("::")[0] for line in done.stdout.splitlines() if "::" in line}
    assert {p for p in collected if p.startswith("notebooks/")} == {f"notebooks/{name}" for name in course.COURSE}
    assert {"tests/test_export.py", "tests/test_make_targets.py", "hexleg_utils.py"} <= collected
    assert_untouched(copy, student)


# ---------------------------------------------------------------- make notebooks

@pytest.mark.parametrize("name", ["Untitled.ipynb", "03-jacobian-Copy1.ipynb"])
def test_make_notebooks_refuses_a_students_own_notebook_and_leaves_it_as_it_was(classroom, name):
    copy, student = classroom
    done = make(copy, "notebooks", f"NB=notebooks/{name}")
    assert done.returncode != 0
    assert f"notebooks/{name}: not a course notebook" in done.stderr
    assert "nothing run" in done.stderr
    assert_untouched(copy, student)


def test_make_notebooks_refuses_a_course_notebook_a_student_ran_unless_forced(classroom):
    copy, student = classroom
    path = copy / "notebooks" / "02-forward-kinematics.ipynb"
    committed = path.read_bytes()
    nb = nbformat.read(path, as_version=4)
    ran = next(cell for cell in nb.cells if cell.cell_type == "code" and cell.outputs)
    ran.outputs = notebook_with_output("", STUDENT_OUTPUT).cells[0].outputs      # what the student's run printed
    nbformat.write(nb, path)
    edited = path.read_bytes()

    refused = make(copy, "notebooks", "NB=notebooks/02-forward-kinematics.ipynb")
    assert refused.returncode != 0
    assert "02-forward-kinematics.ipynb: its outputs are neither" in refused.stderr and "FORCE=1" in refused.stderr
    assert path.read_bytes() == edited

    forced = make(copy, "notebooks", "NB=notebooks/02-forward-kinematics.ipynb", "FORCE=1")
    assert forced.returncode == 0, forced.stdout + forced.stderr
    rerun = nbformat.read(path, as_version=4)
    assert run_notebooks.outputs_fingerprint(rerun) == run_notebooks.outputs_fingerprint(nbformat.reads(
        committed.decode(), as_version=4))                       # the student's output replaced by a fresh run's
    assert [c.source for c in rerun.cells] == [c.source for c in nb.cells]
    assert_untouched(copy, student)


def test_make_notebooks_run_twice_changes_nothing_the_second_time(classroom):
    copy, student = classroom
    path = copy / "notebooks" / "01-dh-table.ipynb"
    first = make(copy, "notebooks", "NB=notebooks/01-dh-table.ipynb")
    assert first.returncode == 0, first.stdout + first.stderr
    after_first, mtime = path.read_bytes(), path.stat().st_mtime_ns
    second = make(copy, "notebooks", "NB=notebooks/01-dh-table.ipynb")
    assert second.returncode == 0, second.stdout + second.stderr     # allowed: its outputs are the last run's
    assert path.read_bytes() == after_first, differences(json.loads(after_first), json.loads(path.read_bytes()))
    assert "notebooks/01-dh-table.ipynb: unchanged" in second.stdout
    assert path.stat().st_mtime_ns == mtime
    assert_untouched(copy, student)


def differences(a, b, where=""):
    """The places (JSON paths) where `a` and `b` differ, for a failure message."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b)) for d in differences(a.get(k), b.get(k), f"{where}/{k}")]
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {str(a)[:80]!r} -> {str(b)[:80]!r}"]


def widget_ids(nb):
    """The model IDs of `nb`'s widget views, its state's keys, and the IDs its state refers to."""
    state = nb.metadata["widgets"][run_notebooks.WIDGET_STATE]["state"]
    views = [o["data"][run_notebooks.WIDGET_VIEW]["model_id"] for c in nb.cells if c.cell_type == "code"
             for o in c.outputs if run_notebooks.WIDGET_VIEW in o.get("data", {})]
    refs = re.findall(r"IPY_MODEL_([0-9a-f]+)", json.dumps(state))
    return views, set(state), set(refs)


def as_another_run(nb):
    """`nb` as another kernel run would give it: the same widgets under new random (uuid4) model IDs."""
    text = nbformat.writes(nb)
    for old in widget_ids(nb)[1]:
        text = text.replace(old, uuid.uuid4().hex)
    return nbformat.reads(text, as_version=4)


def test_stable_widget_ids_do_not_depend_on_the_run_and_keep_the_widget_state_consistent():
    committed = nbformat.read(course.NOTEBOOKS / "01-dh-table.ipynb", as_version=4)
    run_a, run_b = as_another_run(committed), as_another_run(committed)
    views, keys, refs = widget_ids(run_a)
    assert views and refs and widget_ids(run_b)[1].isdisjoint(keys)      # notebook 01's sliders: IDs to rename

    stable = run_notebooks.stable_widget_ids(run_a, "01-dh-table.ipynb")
    assert nbformat.writes(run_notebooks.stable_widget_ids(run_b, "01-dh-table.ipynb")) == nbformat.writes(stable)
    s_views, s_keys, s_refs = widget_ids(stable)
    assert s_keys.isdisjoint(keys) and len(s_keys) == len(keys)
    assert set(s_views) <= s_keys and s_refs <= s_keys          # every view and link names a stored model

    # nothing nbval compares changed: every output but the widget view's IDs, and every source, are as they were
    def compared(notebook):
        return [(c.source, [{k: v for k, v in o.items() if k != "data"} | {"data": {
                    k: v for k, v in o.get("data", {}).items() if k != run_notebooks.WIDGET_VIEW}}
                 for o in c.get("outputs", [])]) for c in notebook.cells]
    assert compared(stable) == compared(run_a)


# ---------------------------------------------------------------- make site

def test_make_site_publishes_the_course_and_not_a_students_notebook(classroom):
    from notebook_exports import EXPORTS
    copy, student = classroom
    (copy / "build").mkdir(exist_ok=True)
    for name in EXPORTS:                 # stand-ins for the animations, newer than the notebooks: nothing runs
        (copy / "build" / name).write_text("<!DOCTYPE html><title>animation</title>")
    done = make(copy, "site")
    assert done.returncode == 0, done.stdout + done.stderr
    site = copy / "build" / "site"
    pages = sorted(p.name for p in site.glob("*.html"))
    assert pages == sorted([f"{Path(n).stem}.html" for n in course.COURSE] +
                           ["index.html", "search.html", "genindex.html", *EXPORTS])
    assert sorted(p.name for p in (site / "_sources").glob("*.ipynb")) == sorted(course.COURSE)
    text = " ".join(p.read_text(encoding="utf-8") for p in [*site.glob("*.html"), site / "searchindex.js"])
    assert "Copy1" not in text and "Untitled" not in text and "half-done" not in text
    assert_untouched(copy, student)


def test_site_builder_refuses_to_delete_a_folder_it_did_not_make(tmp_path, capsys):
    mine = tmp_path / "my-folder"
    mine.mkdir()
    (mine / "notes.md").write_text("a student's notes")
    with pytest.raises(SystemExit) as refused:
        build_site.main(["--out", str(mine), "--no-execute"])
    assert "not made by build_site.py" in str(refused.value) and "not deleting it" in str(refused.value)
    assert [p.name for p in mine.iterdir()] == ["notes.md"]
    assert (mine / "notes.md").read_text() == "a student's notes"

    made = tmp_path / "site"                         # a folder the builder made is cleared and rebuilt
    build_site.clear_site_folder(made)
    (made / "old-page.html").write_text("from the last build")
    build_site.clear_site_folder(made)
    assert [p.name for p in made.iterdir()] == [build_site.MARKER]

    empty = tmp_path / "empty"                       # an empty folder is taken
    empty.mkdir()
    build_site.clear_site_folder(empty)
    assert (empty / build_site.MARKER).is_file()


# ---------------------------------------------------------------- a plain pytest run, and the home folder

@pytest.fixture(scope="module")
def plain_run(tmp_path_factory):
    """The README's plain pytest line for notebook 06 (no nbval options given), run in a copy of the course
    with port 7000 (Meshcat's first choice) taken and HOME an empty folder; returns (result, copy, home).
    (The classroom's make runs check the home folder for notebooks 01 and 02 and their matplotlib figures.)"""
    copy = course_copy(tmp_path_factory.mktemp("plain"))
    home = tmp_path_factory.mktemp("home")
    env = environment(copy, home)
    taken = socket.socket()
    try:
        taken.bind(("127.0.0.1", 7000))
        taken.listen()
    except OSError:
        pass                                         # already taken by someone else: as good
    try:
        done = subprocess.run([sys.executable, "-m", "pytest", "notebooks/06-meshcat-animation.ipynb", "--nbval"],
                              cwd=copy, env=env, capture_output=True, text=True, timeout=600)
    finally:
        taken.close()
    return done, copy, home


def test_plain_pytest_runs_the_notebooks_with_their_nbval_options_while_port_7000_is_taken(plain_run):
    done, _, _ = plain_run
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    assert re.search(r"\d+ passed", done.stdout)


def test_a_notebook_run_writes_nothing_in_the_home_folder(plain_run):
    done, copy, home = plain_run
    assert home_contents(home) == []
    # it did write: there instead
    assert (copy / "build" / "run-home" / "ipython" / "profile_default" / "history.sqlite").is_file()


def test_chromium_writes_nothing_in_the_home_folder(tmp_path):
    executable = require_tool("chromium", "apt-get install chromium")
    home, chromium_home = tmp_path / "home", tmp_path / "chromium-home"
    home.mkdir()
    script = ("import sys; from pathlib import Path; from playwright.sync_api import sync_playwright\n"
              "from browser_support import launch_chromium\n"
              "with sync_playwright() as pw:\n"
              "    browser = launch_chromium(pw, sys.argv[1], Path(sys.argv[2]))\n"
              "    page = browser.new_page(); page.goto('data:text/html,<canvas></canvas>'); page.close()\n"
              "    browser.close()\n")
    env = dict(os.environ, HOME=str(home), PYTHONPATH=str(REPO / "tests"))
    for variable in ("XDG_CONFIG_HOME", "XDG_CACHE_HOME", "XDG_DATA_HOME"):
        env.pop(variable, None)
    done = subprocess.run([sys.executable, "-c", script, executable, str(chromium_home)], env=env,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert home_contents(home) == []
    assert any(chromium_home.rglob("*"))            # what it writes besides its profile went there instead


# ---------------------------------------------------------------- make lab: the student's copies, a quiet start

def git(repo, *args):
    return subprocess.run(["git", "-c", "user.name=hexleg tests", "-c", "user.email=tests@invalid",
                           "-c", "commit.gpgsign=false", *args], cwd=repo, check=True, capture_output=True,
                          text=True).stdout


def test_students_copies_never_block_git_pull_and_take_course_updates(tmp_path):
    upstream = course_copy(tmp_path / "upstream")          # the course as published
    student = tmp_path / "student"
    git(tmp_path, "clone", "-q", str(upstream), str(student))
    run = [sys.executable, str(student / "tests" / "tools" / "workspace.py")]
    done = subprocess.run(run, cwd=student, capture_output=True, text=True, check=True)
    mywork = student / ".mywork" / "notebooks"
    assert sorted(p.name for p in mywork.glob("*.ipynb")) == sorted(course.COURSE)
    assert f".mywork/notebooks/{course.COURSE[0]}: copied from the course" in done.stdout
    # the student works on two copies and saves a notebook of their own
    edited = {name: mywork / name for name in course.COURSE[1:3]}
    for path in edited.values():
        nb = nbformat.read(path, as_version=4)
        nb.cells.append(notebook_with_output('print("mine")', "mine\n").cells[0])
        nbformat.write(nb, path)
    nbformat.write(notebook_with_output("1 + 1", "2"), mywork / "Untitled.ipynb")
    theirs = {p.name: p.read_bytes() for p in mywork.glob("*.ipynb")}
    assert git(student, "status", "--porcelain") == ""      # nothing of theirs is in git's way
    # the course moves on: a new version of the first (untouched) and the second (edited) copy's notebooks
    for name in course.COURSE[:2]:
        path = upstream / "notebooks" / name
        nb = nbformat.read(path, as_version=4)
        nb.cells.append(nbformat.v4.new_markdown_cell("A new paragraph of the course."))
        nbformat.write(nb, path)
    git(upstream, "commit", "-qam", "the next version of the course")
    git(student, "pull", "-q", "--ff-only")                  # never blocked
    done = subprocess.run(run, cwd=student, capture_output=True, text=True, check=True)
    new_first = (upstream / "notebooks" / course.COURSE[0]).read_bytes()
    assert (mywork / course.COURSE[0]).read_bytes() == new_first           # untouched copy: updated
    assert f".mywork/notebooks/{course.COURSE[0]}: updated from the course" in done.stdout
    second = Path(course.COURSE[1])
    assert (mywork / second.name).read_bytes() == theirs[second.name]      # the student's: kept ...
    assert (mywork / f"{second.stem}.new.ipynb").read_bytes() == (upstream / "notebooks" / second).read_bytes()
    assert f"{second.stem}.new.ipynb beside it" in done.stderr             # ... the new version beside it
    for name in [course.COURSE[2], "Untitled.ipynb"]:
        assert (mywork / name).read_bytes() == theirs[name]
    assert git(student, "status", "--porcelain") == ""


def kernel_connected(base, token, kernel_id):
    """Whether the JupyterLab at `base` counts a websocket connection to kernel `kernel_id`."""
    request = urllib.request.Request(f"{base}/api/kernels/{kernel_id}", headers={"Authorization": f"token {token}"})
    with urllib.request.urlopen(request, timeout=5) as reply:
        return json.load(reply).get("connections", 0) >= 1


def test_make_lab_starts_quietly_and_opens_every_copy_unmodified(classroom, browser, tmp_path):
    from browser_support import free_port, wait_for_lab
    copy, student = classroom
    port = free_port()
    token, log = uuid.uuid4().hex, tmp_path / "lab.log"
    settings = tmp_path / "settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True)
    (settings / "tracker.jupyterlab-settings").write_text(json.dumps({"windowingMode": "none"}))
    # a JupyterLab and its kernels write in a person's home folder (runtime files, keys, IPython's profile): here
    # a home of this test's own, so the classroom's stays empty for the other tests
    (tmp_path / "home").mkdir()
    env = dict(environment(copy, tmp_path / "home"), JUPYTERLAB_SETTINGS_DIR=str(tmp_path / "settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "workspaces"), JUPYTER_RUNTIME_DIR=str(tmp_path / "rt"),
               JUPYTER_DATA_DIR=str(tmp_path / "data"))
    args = (f"LAB_ARGS=--no-browser --ServerApp.port={port} --ServerApp.port_retries=0 "
            f"--IdentityProvider.token={token} --LabApp.expose_app_in_browser=True")
    with open(log, "w") as out:
        lab = subprocess.Popen(["make", "-o", "venv", "-o", "test-venv", "lab", args], cwd=copy, env=env,
                               stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    mywork = copy / ".mywork" / "notebooks"
    try:
        wait_for_lab(base, token, lab, log)
        before = {p.name: p.read_bytes() for p in mywork.glob("*.ipynb")}
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        requests = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(f"{base}/lab?token={token}")
        page.wait_for_function("() => window.jupyterapp && window.jupyterapp.started", timeout=60_000)
        page.wait_for_function("() => window.jupyterapp.started.then(() => true)", timeout=60_000)
        for name in course.COURSE:                       # each copy opened, rendered, left clean, closed
            page.evaluate("name => window.jupyterapp.commands.execute('docmanager:open', {path: name})", name)
            page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=60_000)
            page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=60_000)
            # closing while the kernel's websocket is still being set up makes jupyter-server 2.21.2 log an
            # "Uncaught exception" (its handler's on_close runs before select_subprotocol): wait until the server
            # counts the connection of every kernel, however loaded the machine
            kernel = page.wait_for_function("() => window.jupyterapp.shell.currentWidget?.sessionContext?.session"
                                            "?.kernel?.id", timeout=60_000).json_value()
            deadline = time.monotonic() + 60
            while not kernel_connected(base, token, kernel) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert page.locator(".lm-TabBar-tab.jp-mod-dirty").count() == 0, name
            page.evaluate("() => window.jupyterapp.commands.execute('application:close-all')")
            page.wait_for_selector(".jp-NotebookPanel", state="detached", timeout=30_000)
        toasts = page.locator(".Toastify__toast").all_inner_texts()
        page.close()
        after = {p.name: p.read_bytes() for p in mywork.glob("*.ipynb")}
    finally:
        os.killpg(lab.pid, 15)                           # make and the JupyterLab it started (and its kernels)
        try:
            lab.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(lab.pid, 9)
            lab.wait()
    text = log.read_text()
    assert toasts == [], toasts                           # no news question, no update notice
    assert after == before                                # opening a notebook changes nothing on disk
    assert sorted(before) == sorted(course.COURSE)        # make lab opened the student's copies
    # nothing leaves the machine (the committed viewer outputs of 06-08 name a kernel's server on 127.0.0.1)
    assert [u for u in requests if not u.startswith((base, "data:", "blob:", "http://127.0.0.1:"))] == []
    assert "Kernel started" in text                       # the notebooks' kernels did start ...
    # the session, up to the test's Ctrl-C: what the server prints while it stops is not the student's session (when a
    # kernel is shut down with replies in flight, pyzmq warns "Got events for closed stream", seen once in 5 runs)
    session = text.split("received signal 15, stopping")[0]
    server = [line for line in session.splitlines() if not line.startswith((".venv/bin/", "touch "))]   # make's echo
    # no warning at all: the last one, Tornado 6.5's "The websocket_ping_timeout (90000) cannot be longer than the
    # websocket_ping_interval", is answered by the Makefile's ws_ping_timeout (seen to fail without it)
    noisy = [line for line in server if re.search(r"WARNING|\[W |\[E |pypi|news|Checking for|npm", line)]
    assert noisy == [], noisy                             # ... and nothing asked a student to ignore it
    for name, data in student.items():                    # the student's own notebooks in notebooks/: as they were
        assert (copy / "notebooks" / name).read_bytes() == data
