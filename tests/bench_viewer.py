"""Viewer rows for `make bench`: what the Meshcat part of notebook 06 costs (best of 3, no assertions)."""

import tempfile
import time
from pathlib import Path

import hexleg_utils as hu


def _best(f, repeats=3):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def _start_stop():
    hu.stop_viewer(hu.start_viewer())


def _scene_and_export(q, p, path):
    vis = hu.start_viewer()
    try:
        hu.add_ground(vis, z_mm=hu.STANCE_FOOT[2], size_mm=(500, 500))
        hu.add_leg(vis, "leg", q=q[0])
        hu.add_triad(vis, "leg/hip_triad", length_mm=100)
        hu.add_path(vis, p, "leg/foot_path")
        hu.frame_camera(vis, [95, 0, -40], [365, -270, 70], zoom=1.8)
        hu.animate_leg(vis, q[::20], fps=50)
        return hu.export_html(vis, path).stat().st_size
    finally:
        hu.stop_viewer(vis)


def rows():
    t, q, p = hu.leg_step()
    start, _ = _best(_start_stop)
    with tempfile.TemporaryDirectory() as tmp:
        scene, size = _best(lambda: _scene_and_export(q, p, Path(tmp) / "leg-step.html"))
    return [
        ("viewer: start_viewer + stop_viewer (meshcat-server on 127.0.0.1)", f"{start:.2f} s"),
        ("viewer: notebook 06 scene + 51-frame animation + export_html, incl. server", f"{scene:.2f} s"),
        ("viewer: build/leg-step.html, self-contained", f"{size / 1e6:.2f} MB"),
    ]


if __name__ == "__main__":
    for label, value in rows():
        print(f"{label:80s} {value}")
