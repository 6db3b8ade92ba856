"""Bench rows for the resolved-rate step (issue 4), wired into `make bench` by tests/bench.py.

The target: a 2 s step at 1 kHz (2000 steps) with `jv` + `rk4` in <= 0.2 s. Measured two ways:
- `hu.leg_step(periods=2)`: the real step of notebook 05 end to end (path tabulation, closed loop K = 1/s);
- `hu.resolved_rate` alone on the same 2001 samples, with a cheap constant-time velocity callable,
  for every solver x integrator, so the cost of the loop itself is visible and comparable.
Best of 3 repeats (min). Nothing here asserts a time. Run alone: `.venv/bin/python tests/tools/bench_motion.py`.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import hexleg_utils as hu  # noqa: E402
from bench import best  # noqa: E402


def rows():
    hu.leg_step(dt=0.1)                                   # lambdify once, outside the timing
    t_step = best(lambda: hu.leg_step(periods=2))
    t = np.arange(2001) * 1e-3                            # 2 s at 1 kHz
    q0 = hu.ik(hu.STANCE_FOOT)
    v = np.array([0.0, 20.0, 0.0])                        # mm/s, along y0: stays reachable for 2 s

    def velocity(s):
        return v

    hu.resolved_rate(q0, velocity, t)                     # warm up
    loop = {(s, i): best(lambda s=s, i=i: hu.resolved_rate(q0, velocity, t, solver=s, integrator=i))
            for s in ("jv", "dls", "pinv6") for i in ("rk4", "euler")}
    others = ", ".join(f"{s}+{i} {sec * 1e3:.0f} ms" for (s, i), sec in loop.items() if (s, i) != ("jv", "rk4"))
    return [
        ("resolved-rate step, 2 s at 1 kHz, jv + rk4 (target <= 0.2 s)",
         f"hu.leg_step(periods=2) {t_step * 1e3:.0f} ms; hu.resolved_rate alone {loop['jv', 'rk4'] * 1e3:.0f} ms"),
        ("hu.resolved_rate alone, 2 s at 1 kHz, the other solver + integrator pairs", others),
    ]


if __name__ == "__main__":
    for label, text in rows():
        print(f"- {label}: {text}")
