"""The exported hexapod scene (build/hexapod-tripod.html, notebook 07) plays in a real browser.

Extends tests/test_browser.py to the hexapod, with the same Chromium fixture and empty-scene baseline
(conftest.py) and pixel helpers (browser_support.py): the page is rebuilt with the helpers notebook 07
uses (so the test does not depend on the notebook having run), opened from a file:// URL, and checked:
no network request, no script error, the body and six legs are drawn, and the gait plays.
Screenshots land in build/screenshots/.
"""

import hexleg_utils as hu
from browser_support import changed_fraction, export_scene, leg_coloured, play_scene

# the legs' orange coxae and green tibiae: the six small legs of this wide view give about 1300 such
# pixels at 640 x 400; an empty scene has under 100 (meshcat's thin red and green axes)
LEGS_DRAWN = 500


def build_hexapod_html(path):
    """The scene of notebook 07 (one gait cycle), built through the helper, exported to `path`."""
    gait = hu.tripod_gait(cycles=1)

    def draw(vis):
        hu.add_hexapod(vis, gait)
        hu.frame_camera(vis, target_mm=[40.0, 0.0, 40.0], eye_mm=[-300.0, -520.0, 330.0])
        hu.animate_hexapod(vis, gait)

    return export_scene(path, draw)


def test_hexapod_html_draws_six_legs_and_walks_with_no_network(browser, empty_scene, tmp_path):
    # the gait plays: the swing tripod and the body move on (a still page changes 0 pixels)
    first, later, seen = play_scene(browser, build_hexapod_html(tmp_path / "hexapod-tripod.html"),
                                    drawn=LEGS_DRAWN, moved=0.002, name="hexapod-tripod")

    assert seen.errors == []
    assert seen.outside("file://", "data:", "blob:") == [], "the exported file must make no network request"
    # drawn: the picture differs clearly from an empty scene (ground, body and legs cover over a tenth of it)
    assert changed_fraction(first, empty_scene) > 0.10
    assert leg_coloured(first) > LEGS_DRAWN
    assert changed_fraction(first, later) > 0.002
