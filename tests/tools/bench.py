"""`make bench`: the performance figures the README reports, measured side by side with a peer.

Not a test: nothing here asserts a time. Run it on an otherwise idle machine;
each figure is the best of a few repeats (min), which is the least noisy
estimate of what the code costs. Per-topic rows come from tests/tools/bench_*.py
modules, each exposing rows() -> [(label, measured text)] and timing with `best` from here.
"""

import glob
import importlib.util
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import hexleg_utils as hu  # noqa: E402
import course  # noqa: E402  (tests/tools/, this script's folder, is on sys.path)

COLD_SYMBOLIC = """
import time
t0 = time.perf_counter()
import hexleg_utils as hu
t1 = time.perf_counter()
hu.symbolic_jacobian()
t2 = time.perf_counter()
print(t1 - t0, t2 - t1)
"""

PLAIN_SYMPY = """
import time
import sympy as sp
import hexleg_utils as hu
t0 = time.perf_counter()
q, a, _ = hu.dh_symbols(3)
T = sp.eye(4)
Ts = []
for i in range(3):
    T = sp.simplify(T * hu.dh_transform(q[i], 0, a[i], hu.exact_angle(hu.LEG.alpha[i])))
    Ts.append(T)
z = [sp.Matrix([0, 0, 1])] + [M[:3, 2] for M in Ts]
o = [sp.zeros(3, 1)] + [M[:3, 3] for M in Ts]
J = sp.simplify(sp.Matrix.hstack(*[sp.Matrix.vstack(z[i].cross(o[3] - o[i]), z[i]) for i in range(3)]))
print(time.perf_counter() - t0)
"""


def best(f, repeat=3):
    """The least of `repeat` wall times of f(), in s: the least noisy estimate of what f costs."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times)


def run_python(code):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return [float(x) for x in out.stdout.split()]


def core_rows():
    rows = []
    cold = min((run_python(COLD_SYMBOLIC) for _ in range(3)), key=lambda r: r[1])
    plain = min(run_python(PLAIN_SYMPY)[0] for _ in range(2))
    rows.append(("symbolic_jacobian(), cold interpreter (target <= 0.5 s)",
                 f"{cold[1]:.3f} s (+ {cold[0]:.2f} s to import sympy and the helper); "
                 f"plain sympy.simplify over T and J: {plain:.2f} s ({plain / cold[1]:.0f}x slower)"))

    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (10**6, 3))
    hu.jacobian(q[:10])
    t_hu = best(lambda: hu.jacobian(q))
    rows.append(("jacobian() over 10^6 configurations, one call (target <= 0.5 s)",
                 f"{t_hu:.3f} s = {t_hu / 1e6 * 1e9:.0f} ns per configuration "
                 "(against Pinocchio: the bench_pinocchio rows below)"))

    return rows


def nbval_rows():
    rows = []
    env = dict(os.environ, PYTHONHASHSEED="0", MPLBACKEND="Agg")
    notebooks = [str(p) for p in course.course_notebooks()]
    for label, nbs, target in (("notebooks 01-03", notebooks[:3], " (target <= 20 s)"),
                               ("all notebooks", notebooks, "")):
        # nbval's options (current env, sanitize file, cell timeout) come from notebooks/conftest.py, as in make test
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--nbval", *nbs]
        t0 = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
        wall = time.perf_counter() - t0
        status = "passed" if res.returncode == 0 else f"FAILED (exit {res.returncode})"
        rows.append((f"{label} under nbval, {len(nbs)} notebooks, wall time{target}", f"{wall:.1f} s, {status}"))
    return rows


def topic_rows():
    rows = []
    for path in sorted(glob.glob(str(Path(__file__).resolve().parent / "bench_*.py"))):
        spec = importlib.util.spec_from_file_location(Path(path).stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        rows.extend(module.rows())
    return rows


def main():
    course.set_run_environment()          # kernels' history and caches under build/run-home/
    print(f"hexleg make bench — {os.cpu_count()} cores, Python {sys.version.split()[0]}, numpy {np.__version__}")
    for group in (core_rows, topic_rows, nbval_rows):
        for label, text in group():
            print(f"- {label}: {text}", flush=True)


if __name__ == "__main__":
    main()
