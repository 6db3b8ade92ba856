"""The exported hexapod scene (build/hexapod-tripod.html, notebook 07) plays in a real browser.

Extends tests/test_browser.py (its Chromium fixture, empty-scene baseline and pixel helpers) to the
hexapod: the page is rebuilt with the helpers notebook 07 uses (so the test does not depend on the
notebook having run), opened from a file:// URL, and checked: no network request, no script error,
the body and six legs are drawn, and the gait plays. Screenshots land in build/screenshots/.
"""

import hexleg_utils as hu
from test_browser import (SHOTS, VIEW, Requests, browser, changed_fraction, empty_scene,  # noqa: F401 (fixtures)
                          leg_coloured, pixels)


def build_hexapod_html(path):
    """The scene of notebook 07 (one gait cycle), built through the helper, exported to `path`."""
    gait = hu.tripod_gait(cycles=1)
    vis = hu.start_viewer()
    try:
        hu.add_hexapod(vis, gait)
        hu.frame_camera(vis, target_mm=[40.0, 0.0, 40.0], eye_mm=[-300.0, -520.0, 330.0])
        hu.animate_hexapod(vis, gait)
        return hu.export_html(vis, path)
    finally:
        hu.stop_viewer(vis)


def test_hexapod_html_draws_six_legs_and_walks_with_no_network(browser, empty_scene, tmp_path):
    html = build_hexapod_html(tmp_path / "hexapod-tripod.html")
    page = browser.new_page(viewport=VIEW)
    seen = Requests(page)
    page.goto(html.as_uri())
    page.wait_for_selector("canvas")
    page.wait_for_timeout(2000)                               # ms: first frames drawn, animation playing
    first = pixels(page.screenshot(path=SHOTS / "hexapod-tripod-0s.png"))
    page.wait_for_timeout(600)                                # ms: the swing tripod has moved on
    later = pixels(page.screenshot(path=SHOTS / "hexapod-tripod-later.png"))
    page.close()

    assert seen.errors == []
    assert seen.outside("file://", "data:", "blob:") == [], "the exported file must make no network request"
    # drawn: the picture differs clearly from an empty scene (ground, body and legs cover over a tenth
    # of it), and the legs' orange coxae and green tibiae are there (an empty scene has none; the six
    # small legs of this wide view give about 1300 such pixels)
    assert changed_fraction(first, empty_scene) > 0.10
    assert leg_coloured(first) > 500
    # plays: 0.6 s later the legs and the body have moved (a still page changes 0 pixels)
    assert changed_fraction(first, later) > 0.002
