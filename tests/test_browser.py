"""Real-browser tests: the animations notebooks 06 and 07 export, JupyterLab running notebook 06, the site.

Chromium is driven by Playwright (fixtures `browser` and `empty_scene` in conftest.py, helpers in
browser_support.py). The animations are the files the notebooks write, build/leg-step.html and
build/hexapod-tripod.html (tools/notebook_exports.py runs a notebook first when its file is stale).
Screenshots land in build/screenshots/ for people to look at.
Without chromium a person gets a skip that says how to install it; under CI=true it fails.
"""

import json
import os
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import nbformat
import pytest

from browser_support import REPO, SHOTS, Requests, changed_fraction, leg_coloured, play_scene, screenshot_until
from course import course_notebooks
from notebook_exports import exported_scene

# Leg-coloured pixels (the orange coxae and green tibiae) at 640 x 400: one leg at notebook 06's camera
# gives about 2700, the six small legs of notebook 07's wide view about 1300, the empty scene under 100
# (only meshcat's thin red and green axes have such colours). Moved: the share of pixels that change
# while the animation plays; on a still page none do. The step loops with a period of exactly 1 s, so
# screenshots every 240 ms (plus the time each takes) soon catch another phase (swing vs stance).
LEG_DRAWN = 1500
SCENES = {   # exported file (its notebook writes it): leg pixels it must show, share that must change
    "leg-step.html": (LEG_DRAWN, 0.01),
    "hexapod-tripod.html": (500, 0.002),
}


@pytest.mark.parametrize("name", SCENES)
def test_exported_scene_draws_the_legs_and_plays_with_no_network(browser, empty_scene, name):
    drawn, moved = SCENES[name]
    first, later, seen = play_scene(browser, exported_scene(name), drawn=drawn, moved=moved, name=name[:-5])

    assert seen.errors == []
    assert seen.outside("file://", "data:", "blob:") == [], "the exported file must make no network request"
    # drawn: the picture differs clearly from an empty scene (ground, body and legs cover over a tenth
    # of it), and the orange coxae and green tibiae are there
    assert changed_fraction(first, empty_scene) > 0.10
    assert leg_coloured(empty_scene) < 200
    assert leg_coloured(first) > drawn
    assert changed_fraction(first, later) > moved      # the animation advances


# ---------------------------------------------------------------- JupyterLab

def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def jupyterlab(tmp_path):
    """JupyterLab on a free 127.0.0.1 port with a token, serving a copy of the course's notebooks.

    The copy matters: notebook 06 writes ../build/leg-step.html, which then lands in tmp_path,
    not in the repository. Settings, workspaces and runtime files are private to the run too; the rest
    (kernels' history, notebook signatures) goes to build/run-home/ (tests/conftest.py).
    """
    course = tmp_path / "course"
    (course / "notebooks").mkdir(parents=True)
    for path in course_notebooks():          # the course, not a student's own notebooks beside it
        shutil.copy2(path, course / "notebooks")
    shutil.copytree(REPO / "notebooks" / "img", course / "notebooks" / "img")
    config = tmp_path / "config"
    settings = tmp_path / "settings" / "@jupyterlab" / "notebook-extension"
    settings.mkdir(parents=True)
    # every cell in the page (no virtual scrolling), so the test sees every output
    (settings / "tracker.jupyterlab-settings").write_text(json.dumps({"windowingMode": "none"}))
    config.mkdir()
    (config / "jupyter_server_config.py").write_text(
        "c.LabApp.news_url = None\n"
        "c.LabApp.check_for_updates_class = 'jupyterlab.handlers.announcements.NeverCheckForUpdate'\n"
        "c.LabApp.extension_manager = 'readonly'\n"
        "c.LanguageServerManager.autodetect = False\n")     # its search for servers runs npm, which logs to ~/.npm
    port, token = free_port(), secrets.token_hex(16)
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(config), JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"),
               JUPYTERLAB_SETTINGS_DIR=str(tmp_path / "settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "workspaces"))
    log = open(tmp_path / "jupyterlab.log", "w")
    lab = subprocess.Popen(
        [str(Path(sys.executable).with_name("jupyter")), "lab", "--no-browser",
         "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
         f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={course / 'notebooks'}",
         f"--ServerApp.allow_root={os.geteuid() == 0}"],                     # CI runs as root
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90                 # s: about 3 s on an idle machine
        while True:
            try:
                urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
                break
            except OSError:
                if lab.poll() is not None or time.monotonic() > deadline:
                    raise RuntimeError("JupyterLab did not start:\n" + (tmp_path / "jupyterlab.log").read_text())
                time.sleep(0.2)
        yield base, token, course
    finally:
        lab.terminate()                                       # also shuts its kernels down
        try:
            lab.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(lab.pid, 9)
            lab.wait()
        log.close()


def test_jupyterlab_runs_notebook_06_and_its_viewer_shows_the_leg(browser, jupyterlab, empty_scene):
    base, token, course = jupyterlab
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    seen = Requests(page)
    page.goto(f"{base}/lab/tree/06-meshcat-animation.ipynb?token={token}")
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=60_000)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=60_000)

    notebook = nbformat.read(course / "notebooks" / "06-meshcat-animation.ipynb", as_version=4)
    n_code = sum(cell.cell_type == "code" for cell in notebook.cells)
    page.wait_for_function("n => document.querySelectorAll('.jp-CodeCell .jp-InputPrompt').length === n",
                           arg=n_code, timeout=60_000)                 # every cell rendered
    # as a student: Edit -> Clear Outputs of All Cells (so the committed prompts [1]..[n] cannot pass
    # for a finished run), then Run -> Run All Cells
    page.click(".lm-MenuBar-item:has-text('Edit')")
    page.click(".lm-Menu-item:has-text('Clear Outputs of All Cells')")
    page.wait_for_function("() => [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')]"
                           ".every(p => !/\\d/.test(p.textContent))", timeout=30_000)
    page.click(".lm-MenuBar-item:has-text('Run')")
    page.click(".lm-Menu-item:has-text('Run All Cells')")
    prompts = page.locator(".jp-CodeCell .jp-InputPrompt")
    deadline = time.monotonic() + 180                         # s; a run takes about 15 s on an idle 2-core machine
    while True:
        numbered = all(re.fullmatch(r"\[\d+\]:", p.strip()) for p in prompts.all_inner_texts())
        kernels = json.load(urllib.request.urlopen(f"{base}/api/kernels?token={token}", timeout=5))
        if numbered and prompts.count() == n_code and all(k["execution_state"] == "idle" for k in kernels):
            break
        if time.monotonic() > deadline:
            page.screenshot(path=SHOTS / "jupyterlab-timeout.png")
            raise AssertionError(f"Run All did not finish in 180 s; prompts {prompts.all_inner_texts()}, kernels {kernels}")
        page.wait_for_timeout(250)
    page.screenshot(path=SHOTS / "jupyterlab-notebook-06.png")

    assert [int(p.strip()[1:-2]) for p in prompts.all_inner_texts()] == list(range(1, n_code + 1))   # once, in order
    errors = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']")
    assert errors.count() == 0, errors.all_inner_texts()
    assert page.locator(".jp-OutputArea-output:has-text('meshcat-server stopped')").count() == 1

    viewer = page.locator("iframe[src*='127.0.0.1'][src*='/static/']")
    assert viewer.count() == 1
    shot = screenshot_until(viewer, lambda img: leg_coloured(img) > LEG_DRAWN, path=SHOTS / "jupyterlab-viewer.png")
    page.close()

    assert leg_coloured(shot) > LEG_DRAWN                    # the orange coxa and green tibia are drawn
    h, w = min(shot.shape[0], empty_scene.shape[0]), min(shot.shape[1], empty_scene.shape[1])
    assert changed_fraction(shot[:h, :w], empty_scene[:h, :w]) > 0.10
    assert seen.outside(base, "http://127.0.0.1:", "ws://127.0.0.1:", "data:", "blob:") == []
    assert (course / "build" / "leg-step.html").stat().st_size > 100_000   # the notebook wrote its export


# ---------------------------------------------------------------- make site

def test_site_index_lists_the_course_in_order_and_plays_the_animation(browser, tmp_path):
    import build_site
    build = tmp_path / "build"
    build.mkdir()
    shutil.copy2(exported_scene("leg-step.html"), build)
    index = build_site.build_site(tmp_path / "site", build, execute=False)
    site = index.parent
    notebooks = build_site.course_notebooks()

    page = browser.new_page(viewport={"width": 1000, "height": 900})
    seen = Requests(page)
    blocked = []                       # the site must work offline: any http(s) request is refused and recorded
    page.route(re.compile(r"^(https?|wss?)://"), lambda route: (blocked.append(route.request.url), route.abort()))
    page.goto(index.as_uri())
    links = page.locator("#notebooks a")
    assert links.evaluate_all("as => as.map(a => a.getAttribute('href'))") == [f"{p.stem}.html" for p in notebooks]
    titles = [build_site.title(nbformat.read(p, as_version=4)) for p in notebooks]
    # course order, each under its H1 (inline TeX such as $T_1^0$ shown as T<sub>1</sub><sup>0</sup>)
    assert links.all_inner_texts() == [f"{p.stem[:2]} {re.sub(r'[$_^{}]', '', t)}" for p, t in zip(notebooks, titles)]
    local = page.locator("a[href]").evaluate_all("as => as.map(a => a.getAttribute('href'))")
    assert all((site / href).is_file() for href in local if "://" not in href), local

    frame = page.locator("iframe[src='leg-step.html']")
    frame.scroll_into_view_if_needed()
    shot = screenshot_until(frame, lambda img: leg_coloured(img) > LEG_DRAWN, path=SHOTS / "site-index-animation.png")
    assert leg_coloured(shot) > LEG_DRAWN

    page.goto((site / "06-meshcat-animation.html").as_uri())
    title_06 = build_site.title(nbformat.read(REPO / "notebooks" / "06-meshcat-animation.ipynb", as_version=4))
    assert page.locator("h1").first.inner_text().strip().endswith(title_06)
    viewer = page.locator("iframe")
    assert viewer.evaluate_all("fs => fs.map(f => f.getAttribute('src'))") == ["leg-step.html"]  # live viewer -> file
    hrefs = page.locator("a[href]").evaluate_all("as => as.map(a => a.getAttribute('href'))")
    assert "07-hexapod-tripod-gait.html" in hrefs and "05-resolved-rate-step.html" in hrefs
    assert all((site / h.split("#")[0]).is_file() for h in hrefs if "://" not in h and not h.startswith("#")), hrefs
    page.screenshot(path=SHOTS / "site-notebook-06.png")

    page.goto((site / "03-jacobian.html").as_uri())            # formulas typeset by the site's own MathJax
    page.wait_for_function("() => window.MathJax && MathJax.Hub && MathJax.Hub.queue.pending === 0"
                           " && document.querySelectorAll('.MathJax_Display, .MathJax').length > 20",
                           timeout=60_000)
    page.close()
    fonts = [u for u in seen.urls if "/mathjax/" in u and "/fonts/" in u]
    assert fonts and all("/STIX-Web/" in u for u in fonts), fonts   # the fonts the copy ships, none missing
    assert blocked == [], blocked
    assert seen.errors == []
    # about:blank (seen since MathJax uses its web fonts) is an empty document: nothing leaves the machine
    assert all(u.startswith(("file://", "data:", "blob:")) or u == "about:blank" for u in seen.urls if u not in blocked)
