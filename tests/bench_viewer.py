"""Viewer rows for `make bench`: what the Meshcat part of notebook 06 costs (best of 3, no assertions)."""

import tempfile
from pathlib import Path

import hexleg_utils as hu
from bench import best
from test_browser import build_leg_step_html   # the scene of notebook 06, as the browser test builds it


def _start_stop():
    hu.stop_viewer(hu.start_viewer())


def rows():
    start = best(_start_stop)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "leg-step.html"
        scene = best(lambda: build_leg_step_html(path))
        size = path.stat().st_size
    return [
        ("viewer: start_viewer + stop_viewer (meshcat-server on 127.0.0.1)", f"{start:.2f} s"),
        ("viewer: notebook 06 scene (leg_step, solids, 51-frame animation, export_html, incl. server)", f"{scene:.2f} s"),
        ("viewer: build/leg-step.html, self-contained", f"{size / 1e6:.2f} MB"),
    ]


if __name__ == "__main__":
    for label, value in rows():
        print(f"{label:80s} {value}")
