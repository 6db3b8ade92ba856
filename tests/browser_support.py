"""Helpers of the real-browser tests (tests/test_browser*.py); the fixtures `browser` and `empty_scene` are in conftest.py.

Chromium (Debian's, /usr/bin/chromium) is driven by Playwright for Python; WebGL runs on
SwiftShader, so no GPU is needed. Screenshots land in build/screenshots/ for people to look at.

A WebGL page on a loaded 2-core CI machine may take seconds to draw its first frame, so no test
waits a fixed time and hopes: `screenshot_until` takes screenshots until the picture shows what the
test is about to assert (or a generous deadline passes, and the assertion then fails on the last one).
"""

import io
import os
import time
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
