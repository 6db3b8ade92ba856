"""Viewer rows for `make bench`: what the Meshcat part of the course costs (best of 3, no assertions).

Notebook 06 is timed as a student or nbval meets it: executed end to end in a fresh kernel, from
notebooks/, so it writes build/leg-step.html (its file size is the last row).
"""

import hexleg_utils as hu
from bench import best
from notebook_exports import BUILD, NOTEBOOKS, run_in_memory


def _start_stop():
    hu.stop_viewer(hu.start_viewer())


def rows():
    start = best(_start_stop)
    notebook = best(lambda: run_in_memory(NOTEBOOKS / "06-meshcat-animation.ipynb"))
    size = (BUILD / "leg-step.html").stat().st_size
    return [
        ("viewer: start_viewer + stop_viewer (meshcat-server on 127.0.0.1)", f"{start:.2f} s"),
        ("viewer: notebook 06 end to end in a fresh kernel (kernel start, every cell: the step, "
         "the scene, its animation, export_html, server start and stop)", f"{notebook:.2f} s"),
        ("viewer: build/leg-step.html, self-contained", f"{size / 1e6:.2f} MB"),
    ]


if __name__ == "__main__":
    for label, value in rows():
        print(f"{label:80s} {value}")
