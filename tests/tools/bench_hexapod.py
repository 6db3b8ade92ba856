"""`make bench` rows for the hexapod (notebook 07): how long a 10-cycle tripod gait takes to compute.

Not a test: nothing asserts a time. Each figure is the best of a few repeats.
"""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import hexleg_utils as hu  # noqa: E402
from bench import best, run_python  # noqa: E402

# a fresh interpreter: the first gait also lambdifies fk from the symbolic chain (cached afterwards)
COLD_GAIT = """
import time
import hexleg_utils as hu
t0 = time.perf_counter()
hu.tripod_gait(cycles=10)
print(time.perf_counter() - t0)
"""


def rows():
    """[(label, measured text)]: the 10-cycle default gait, warm and in a cold interpreter."""
    n = len(hu.tripod_gait(cycles=10).t)
    warm = best(lambda: hu.tripod_gait(cycles=10), repeat=5)
    cold = min(run_python(COLD_GAIT)[0] for _ in range(3))
    return [
        (f"tripod_gait(cycles=10): {n} samples x 6 legs, closed-form ik + fk (target <= 1 s)",
         f"{warm * 1e3:.1f} ms warm; {cold:.2f} s in a fresh interpreter (includes lambdifying fk once)"),
    ]


if __name__ == "__main__":
    for label, text in rows():
        print(f"- {label}: {text}")
