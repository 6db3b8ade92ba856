"""Shared test fixtures for hexleg.

``require_tool`` is the one rule for tests that need an outside program:
a person without it gets a skip that says how to install it; CI (CI=true)
gets a failure, so a missing tool can never pass unnoticed.

tests/tools/ holds what `make bench`, `make notebooks` and `make site` run: not tests, so pytest does not
collect it (nor import it under --doctest-modules); the tests may import from it (build_site,
notebook_exports, course).

A test run writes only under build/ and temporary folders: IPython, Jupyter, matplotlib and Octave are
pointed at build/run-home/ (course.set_run_environment, here and in notebooks/conftest.py), and Chromium
runs with a temporary profile and its home, config and cache folders in a temporary folder.
"""

import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

collect_ignore = ["tools"]
sys.path.insert(0, str(Path(__file__).resolve().parent / "tools"))
import course  # noqa: E402

course.set_run_environment()

_THIS = sys.modules[__name__]


def pytest_collectstart(collector):
    """Make `from conftest import require_tool` in a test module find this file.

    notebooks/conftest.py is a module named "conftest" too, and sys.modules keeps whichever pytest imported
    last (with `pytest` run from the root, or `pytest tests notebooks`, that is the notebooks' one). A test
    module here is imported while it is collected, so "conftest" is made this file just before.
    """
    if isinstance(collector, pytest.File):
        sys.modules["conftest"] = _THIS


def require_tool(name, install):
    """Return the path of executable `name`; skip (fail under CI=true) if it is absent."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not found; install it with: {install}"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"CI=true and {message}")
        pytest.skip(message)
    return path


@pytest.fixture(scope="session")
def rng_seed():
    """The one seed for randomised tests, so a failure reproduces."""
    return 20261213


# ------------------------------------------------------------------ real browser (tests/test_browser*.py)

@pytest.fixture(scope="session")
def browser(tmp_path_factory):
    """One headless Chromium for every browser test of the run (Playwright, software WebGL), writing only
    in a temporary folder (browser_support.launch_chromium)."""
    from browser_support import SHOTS, launch_chromium
    executable = require_tool("chromium", "apt-get install chromium")
    from playwright.sync_api import sync_playwright
    SHOTS.mkdir(parents=True, exist_ok=True)
    with sync_playwright() as pw:
        chromium = launch_chromium(pw, executable, tmp_path_factory.mktemp("chromium-home"))
        yield chromium
        chromium.close()


@pytest.fixture(scope="session")
def empty_scene(browser, tmp_path_factory):
    """Pixels of an empty exported Meshcat scene: the baseline a drawn leg or hexapod must differ from."""
    from browser_support import SHOTS, changed_fraction, export_empty_scene, open_scene, screenshot_until

    page, _ = open_scene(browser, export_empty_scene(tmp_path_factory.mktemp("empty") / "empty.html"))
    previous = []

    def drawn_and_still(img):
        # drawn: the sky gradient runs down the left edge (an undrawn canvas is one colour);
        # still: nothing changed since the last screenshot, so the first frames are done
        drawn = np.ptp(img[:, 0], axis=0).max() > 60
        still = bool(previous) and changed_fraction(img, previous[-1]) < 1e-3
        previous.append(img)
        return drawn and still

    shot = screenshot_until(page, drawn_and_still, path=SHOTS / "empty-scene.png")
    page.close()
    return shot
