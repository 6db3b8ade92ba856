"""Helpers of the real-browser tests (tests/test_browser*.py); the fixtures `browser` and `empty_scene` are in conftest.py.

Chromium (Debian's, /usr/bin/chromium) is driven by Playwright for Python; WebGL runs on
SwiftShader, so no GPU is needed. Screenshots land in build/screenshots/ for people to look at.

A WebGL page on a loaded 2-core CI machine may take seconds to draw its first frame, so no test
waits a fixed time and hopes: `screenshot_until` takes screenshots until the picture shows what the
test is about to assert (or a generous deadline passes, and the assertion then fails on the last one).
"""

import contextlib
import io
import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SHOTS = REPO / "build" / "screenshots"
CHROMIUM_ARGS = [
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",   # software WebGL
    "--no-sandbox",                                                              # we run as root
    "--disable-background-networking", "--disable-component-update", "--disable-sync", "--no-first-run",
]
VIEW = {"width": 640, "height": 400}
DRAW_TIMEOUT_S = 60.0     # s: far above the ~1 s SwiftShader needs on an idle machine; only a broken page waits it out


class Requests:
    """Every request a page makes, and every script error it throws."""

    def __init__(self, page):
        self.urls, self.errors = [], []
        page.on("request", lambda request: self.urls.append(request.url))
        page.on("pageerror", lambda error: self.errors.append(str(error)))

    def outside(self, *allowed_prefixes):
        return [u for u in self.urls if not u.startswith(allowed_prefixes)]


def launch_chromium(playwright, executable, home):
    """Headless Chromium that writes nothing outside temporary folders; returns the Playwright Browser.

    Playwright gives it a fresh temporary profile (--user-data-dir in the system's temp folder, deleted on
    close). What Chromium writes besides the profile (its crash-report database under ~/.config/chromium,
    dconf's cache under ~/.cache) goes to the folder `home`: HOME and the XDG folders point into it.
    """
    env = dict(os.environ, HOME=str(home), XDG_CONFIG_HOME=str(home / ".config"),
               XDG_CACHE_HOME=str(home / ".cache"), XDG_DATA_HOME=str(home / ".local" / "share"))
    return playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS, env=env)


def pixels(png_bytes):
    """A PNG as an (H, W, 3) int array of 0..255 RGB."""
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png_bytes)).convert("RGB")).astype(int)


def changed_fraction(a, b):
    """Fraction of pixels whose colour differs by more than 24 of 255 in some channel (above anti-aliasing noise)."""
    return float(np.mean(np.abs(a - b).max(axis=-1) > 24))


def leg_coloured(img):
    """Pixels the orange coxa or the green tibia could give: saturated, not blue (sky) and not grey (ground)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    saturated = img.max(axis=-1) - img.min(axis=-1) > 60
    orange = (r > g) & (g > b) & (r - b > 80)
    green = (g > r) & (g > b + 40)
    return int(np.sum(saturated & (orange | green)))


def export_empty_scene(path):
    """An empty Meshcat scene (its default grid, axes and sky only) exported to the file `path`; returns path."""
    import hexleg_utils as hu
    vis = hu.start_viewer()
    try:
        return hu.export_html(vis, path)
    finally:
        hu.stop_viewer(vis)


def open_scene(browser, html):
    """A new page showing the exported scene file `html`, its canvas in the DOM; returns (page, Requests)."""
    page = browser.new_page(viewport=VIEW)
    seen = Requests(page)
    page.goto(html.as_uri())
    page.wait_for_selector("canvas", timeout=DRAW_TIMEOUT_S * 1000)
    return page, seen


def play_scene(browser, html, *, drawn, moved, name):
    """Open an exported scene, wait until it is drawn (leg_coloured > drawn) and then moves on
    (changed_fraction > moved); returns (first, later, Requests), screenshots saved as SHOTS/name(-later).png.

    The caller asserts on what comes back: the waits end at a deadline, not on success.
    """
    page, seen = open_scene(browser, html)
    first = screenshot_until(page, lambda img: leg_coloured(img) > drawn, path=SHOTS / f"{name}.png")
    later = screenshot_until(page, lambda img: changed_fraction(first, img) > moved, path=SHOTS / f"{name}-later.png")
    page.close()
    return first, later, seen


def screenshot_until(target, done, *, path=None, interval_ms=240, timeout_s=DRAW_TIMEOUT_S):
    """Screenshots of `target` (a page or a locator) every interval_ms until done(pixels) is true or timeout_s passes.

    Returns the pixels of the last screenshot (the caller asserts on them), saved to `path` if given.
    """
    page = getattr(target, "page", target)
    deadline = time.monotonic() + timeout_s
    while True:
        png = target.screenshot()
        img = pixels(png)
        if done(img) or time.monotonic() > deadline:
            if path is not None:
                Path(path).write_bytes(png)
            return img
        page.wait_for_timeout(interval_ms)


# ---------------------------------------------------------------- JupyterLab, as a student meets it

def free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def jupyterlab_server(tmp_path, *args):
    """JupyterLab on a free 127.0.0.1 port with a token, serving a copy of the course's notebooks; yields
    (base URL, token, the copy). `args`: more options (``--ServerApp.base_url=/user/student/``); base ends there.

    The copy matters: notebook 06 writes ../build/leg-step.html, which then lands in tmp_path, not in the
    repository. Settings, workspaces and runtime files are private to the run too; the rest (kernels' history,
    notebook signatures) goes to build/run-home/ (tests/conftest.py).
    """
    from course import course_notebooks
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
    base_url = next((a.split("=", 1)[1] for a in args if a.startswith("--ServerApp.base_url=")), "/")
    env = dict(os.environ, JUPYTER_CONFIG_DIR=str(config), JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"),
               JUPYTERLAB_SETTINGS_DIR=str(tmp_path / "settings"),
               JUPYTERLAB_WORKSPACES_DIR=str(tmp_path / "workspaces"))
    log = open(tmp_path / "jupyterlab.log", "w")
    lab = subprocess.Popen(
        [str(Path(sys.executable).with_name("jupyter")), "lab", "--no-browser",
         "--ServerApp.ip=127.0.0.1", f"--ServerApp.port={port}", "--ServerApp.port_retries=0",
         f"--IdentityProvider.token={token}", f"--ServerApp.root_dir={course / 'notebooks'}",
         f"--ServerApp.allow_root={os.geteuid() == 0}", *args],                     # CI runs as root
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}{base_url.rstrip('/')}"
    try:
        wait_for_lab(base, token, lab, tmp_path / "jupyterlab.log")
        yield base, token, course
    finally:
        lab.terminate()                                       # also shuts its kernels down
        try:
            lab.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(lab.pid, 9)
            lab.wait()
        log.close()


def wait_for_lab(base, token, process, log):
    """Wait until the JupyterLab at `base` answers (RuntimeError quoting `log` if `process` ends or 90 s pass)."""
    deadline = time.monotonic() + 90                 # s: about 3 s on an idle machine
    while True:
        try:
            urllib.request.urlopen(f"{base}/api/status?token={token}", timeout=2)
            return
        except OSError:
            if process.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError("JupyterLab did not start:\n" + Path(log).read_text())
            time.sleep(0.2)


def run_all_cells(page, url, base, token, notebook_path):
    """Open the notebook at `url` in JupyterLab and, as a student, View -> Expand All Code, Edit -> Clear Outputs of All Cells (so the
    committed prompts [1]..[n] cannot pass for a finished run), then Run -> Run All Cells; wait until every
    code cell is numbered and every kernel idle. Returns (the prompts' locator, the number of code cells)."""
    import nbformat
    page.goto(url)
    page.wait_for_selector(".jp-NotebookPanel .jp-Cell", timeout=60_000)
    page.wait_for_selector(".jp-Notebook-ExecutionIndicator[data-status='idle']", timeout=60_000)
    notebook = nbformat.read(notebook_path, as_version=4)
    n_code = sum(cell.cell_type == "code" for cell in notebook.cells)
    page.wait_for_function("n => document.querySelectorAll('.jp-CodeCell .jp-InputPrompt').length === n",
                           arg=n_code, timeout=60_000)                 # every cell rendered
    page.click(".lm-MenuBar-item:has-text('View')")      # the exercises' hidden solutions: shown, so every
    page.click(".lm-Menu-item:has-text('Expand All Code')")  # code cell has its prompt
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
            return prompts, n_code
        if time.monotonic() > deadline:
            page.screenshot(path=SHOTS / "jupyterlab-timeout.png")
            raise AssertionError(f"Run All did not finish in 180 s; prompts {prompts.all_inner_texts()}, kernels {kernels}")
        page.wait_for_timeout(250)
