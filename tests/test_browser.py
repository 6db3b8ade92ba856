"""Real-browser tests: the animations notebooks 06 and 07 export, JupyterLab running notebook 06 (the site: test_site.py).

Chromium is driven by Playwright (fixtures `browser` and `empty_scene` in conftest.py, helpers in
browser_support.py). The animations are the files the notebooks write, build/leg-step.html and
build/hexapod-tripod.html (tools/notebook_exports.py runs a notebook first when its file is stale).
Screenshots land in build/screenshots/ for people to look at.
Without chromium a person gets a skip that says how to install it; under CI=true it fails.
"""

import re

import pytest

from browser_support import (SHOTS, Requests, changed_fraction, jupyterlab_server, leg_coloured, play_scene,
                             run_all_cells, screenshot_until)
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

@pytest.fixture
def jupyterlab(tmp_path):
    """JupyterLab on a free 127.0.0.1 port serving a copy of the course (browser_support.jupyterlab_server)."""
    with jupyterlab_server(tmp_path) as lab:
        yield lab


def test_jupyterlab_runs_notebook_06_and_its_viewer_shows_the_leg(browser, jupyterlab, empty_scene):
    base, token, course = jupyterlab
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    seen = Requests(page)
    prompts, n_code = run_all_cells(page, f"{base}/lab/tree/06-meshcat-animation.ipynb?token={token}", base, token,
                                    course / "notebooks" / "06-meshcat-animation.ipynb")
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
