"""The exported hexapod scene (build/hexapod-tripod.html, notebook 07) plays in a real browser.

The page is rebuilt here with the same helpers the notebook uses (so the test does not depend on the
notebook having run), opened from a file:// URL in headless Chromium (software WebGL), and checked:
no network request, no error, the scene is drawn (the hexapod's colours are on screen) and it moves.
"""

import io

import matplotlib.image
import numpy as np
import pytest

import hexleg_utils as hu
from conftest import require_tool

CHROMIUM_ARGS = ["--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox",
                 "--disable-background-networking"]


@pytest.fixture(scope="module")
def hexapod_html(tmp_path_factory):
    gait = hu.tripod_gait(cycles=1)
    vis = hu.start_viewer()
    try:
        hu.add_hexapod(vis, gait)
        hu.frame_camera(vis, target_mm=[40.0, 0.0, 40.0], eye_mm=[-300.0, -520.0, 330.0])
        hu.animate_hexapod(vis, gait)
        return hu.export_html(vis, tmp_path_factory.mktemp("site") / "hexapod-tripod.html")
    finally:
        hu.stop_viewer(vis)


@pytest.fixture(scope="module")
def page_run(hexapod_html):
    """Load the page, wait for it to draw, take two screenshots 0.6 s apart; return what was seen."""
    chromium = require_tool("chromium", "apt-get install chromium")
    from playwright import sync_api   # in environment.txt; only the browser itself may be missing
    requests, errors = [], []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 640, "height": 480})
            page.on("request", lambda r: requests.append(r.url))
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(hexapod_html.as_uri())
            page.wait_for_function("document.querySelector('canvas') !== null", timeout=20000)
            page.wait_for_timeout(2500)                       # software WebGL: let the first frames draw
            first = page.screenshot()
            page.wait_for_timeout(600)
            second = page.screenshot()
        finally:
            browser.close()
    decode = lambda png: matplotlib.image.imread(io.BytesIO(png), format="png")[..., :3]
    return {"requests": requests, "errors": errors, "first": decode(first), "second": decode(second)}


def _share_near(img, rgb, tol=0.12):
    """Fraction of pixels within tol (per channel, 0..1) of a colour."""
    return float(np.mean(np.all(np.abs(img - np.asarray(rgb)) < tol, axis=-1)))


def test_exported_hexapod_page_makes_no_network_request(page_run):
    outside = [u for u in page_run["requests"] if not u.startswith(("file:", "data:", "blob:"))]
    assert outside == [], f"the page fetched {outside}"


def test_exported_hexapod_page_has_no_errors(page_run):
    assert page_run["errors"] == []


def test_exported_hexapod_page_draws_body_legs_and_ground(page_run):
    img = page_run["first"]
    # colours of the model, lit: at least a few hundred pixels of femur blue and tibia green, and the ground
    femur, tibia = hu.LINK_SOLIDS[1].rgba[:3], hu.LINK_SOLIDS[2].rgba[:3]
    assert _share_near(img, femur, tol=0.2) > 5e-4, "no femur-blue pixels: the legs are not drawn"
    assert _share_near(img, tibia, tol=0.2) > 5e-4, "no tibia-green pixels: the legs are not drawn"
    assert img.std() > 0.05, "the page is (nearly) one flat colour"


def test_exported_hexapod_page_animates(page_run):
    changed = np.mean(np.any(np.abs(page_run["first"] - page_run["second"]) > 0.05, axis=-1))
    assert changed > 1e-3, f"only {changed:.2%} of the pixels changed in 0.6 s: the animation does not play"
