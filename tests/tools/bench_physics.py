"""Bench rows for the hexapod's physics (issue 11, notebook 09), wired into `make bench` by tests/tools/bench.py.

Targets: whole-body inverse dynamics plus the QP force split for ten gait cycles at 100 Hz <= 2 s; ten seconds of
MuJoCo at 1 kHz with the servo loop <= 10 s; notebook 09 under nbval <= 30 s. The model code is notebook 09's own
(its cells tagged "definitions", loaded as tests/test_physics.py does). Best of 3 repeats (min); nbval once.
Nothing here asserts a time. Run alone: `.venv/bin/python tests/tools/bench_physics.py`.
"""

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import hexleg_utils as hu  # noqa: E402
from bench import best  # noqa: E402
from notebook_definitions import definitions  # noqa: E402

NOTEBOOK = ROOT / "notebooks" / "09-hexapod-physics.ipynb"


def robot():
    ns = definitions(NOTEBOOK)
    ns["model"], ns["feet"] = ns["hexapod_model"]()
    ns["data"] = ns["model"].createData()
    ns["mj"] = ns["mujoco"].MjModel.from_xml_string(ns["hexapod_mjcf"](ns["model"], ns["feet"]))
    return ns


def rows():
    ns = robot()
    gait = hu.tripod_gait(cycles=10)

    def inverse_dynamics():
        q, v, a = ns["planned_motion"](gait)
        for k in range(len(gait.t)):
            ns["force_split"](q[k], v[k], a[k], gait.stance[k])

    t_id = best(inverse_dynamics)
    t_sim = best(lambda: ns["walk"](cycles=10, settle_s=0.0))
    env = dict(os.environ, PYTHONHASHSEED="0", MPLBACKEND="Agg")
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbval", str(NOTEBOOK)],
                         capture_output=True, text=True, env=env, cwd=ROOT)
    wall, status = time.perf_counter() - t0, "passed" if res.returncode == 0 else f"FAILED (exit {res.returncode})"
    return [("whole-body inverse dynamics + ProxQP force split, 10 cycles at 100 Hz (1001 samples) (target <= 2 s)",
             f"{t_id:.3f} s = {t_id / len(gait.t) * 1e3:.2f} ms per sample"),
            ("MuJoCo, 10 s at 1 kHz with the Python servo loop, contacts and slip measurement (target <= 10 s)",
             f"{t_sim:.2f} s ({t_sim / 10:.2f} s per simulated second)"),
            ("notebook 09 under nbval, wall time (target <= 30 s)", f"{wall:.1f} s, {status}")]


if __name__ == "__main__":
    import course
    course.set_run_environment()
    for label, text in rows():
        print(f"- {label}: {text}")
