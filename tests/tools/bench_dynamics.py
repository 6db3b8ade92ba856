"""Bench rows for the leg's dynamics (issue 10, notebook 08), wired into `make bench` by tests/tools/bench.py.

Targets: the symbolic M, C, g in a cold interpreter <= 3 s (beside plain sympy.simplify on the same matrices);
M, C, g over 10^5 states in one call (beside a Python loop over Pinocchio's crba + computeCoriolisMatrix +
computeGeneralizedGravity); a 2 s forward-dynamics run at 1 kHz <= 0.5 s. Best of 3 repeats (min), the plain
sympy run once (it takes tens of seconds). Nothing here asserts a time.
Run alone: `.venv/bin/python tests/tools/bench_dynamics.py`.
"""

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import hexleg_utils as hu  # noqa: E402
from bench import best, run_python  # noqa: E402
from notebook_definitions import definitions  # noqa: E402

COLD = """
import time
t0 = time.perf_counter()
import hexleg_utils as hu
t1 = time.perf_counter()
hu.symbolic_dynamics()
t2 = time.perf_counter()
hu.dynamics([0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
print(t1 - t0, t2 - t1, time.perf_counter() - t2)
"""

# the same M, C, g the plain way: the chain multiplied out unsimplified, then sympy.simplify on M, on each C_ij
# (Christoffel, from the simplified M) and on g
PLAIN = """
import time
import sympy as sp
import hexleg_utils as hu
t0 = time.perf_counter()
q, a, _ = hu.dh_symbols(3)
qd = sp.symbols("qd1:4", real=True)
m, c, g = sp.symbols("m1:4", real=True), sp.symbols("c1:4", real=True), sp.Symbol("g", real=True)
I = [sp.diag(*sp.symbols(f"Ixx{i} Iyy{i} Izz{i}", real=True)) for i in (1, 2, 3)]
T, z, M, V = sp.eye(4), [], sp.zeros(3, 3), 0
for i in range(3):
    z.append(T[:3, 2])
    B = T * hu.dh_transform(q[i], 0, 0, 0)
    p = (B * sp.Matrix([c[i], 0, 0, 1]))[:3, 0]
    Jv, Jw = p.jacobian(q), B[:3, :3].T * sp.Matrix.hstack(*z, *[sp.zeros(3, 1)] * (2 - i))
    M += m[i] * Jv.T * Jv + Jw.T * I[i] * Jw
    V += m[i] * g * p[2]
    T = B * hu.dh_transform(0, 0, a[i], hu.exact_angle(hu.LEG.alpha[i]))
M = sp.simplify(M)
C = sp.Matrix(3, 3, lambda i, j: sp.simplify(sum((M[i, j].diff(q[k]) + M[i, k].diff(q[j]) - M[j, k].diff(q[i])) / 2
                                                 * qd[k] for k in range(3))))
G = sp.simplify(sp.Matrix([V]).jacobian(q).T)
M_hu, C_hu, G_hu = hu.symbolic_dynamics()
same = all(hu.trig_simplify(sp.expand_trig(x - y)) == sp.zeros(*x.shape) for x, y in ((M, M_hu), (C, C_hu), (G, G_hu)))
print(time.perf_counter() - t0, int(same))
"""


def rows():
    cold = min((run_python(COLD) for _ in range(3)), key=lambda r: r[1])
    plain, same = run_python(PLAIN)
    out = [("symbolic_dynamics() (M, C, g in symbols), cold interpreter (target <= 3 s)",
            f"{cold[1]:.2f} s (+ {cold[0]:.2f} s to import sympy and the helper; the leg's numeric M, C, g lambdified "
            f"on first use: {cold[2]:.2f} s); plain sympy.simplify on the same matrices: {plain:.1f} s "
            f"({plain / cold[1]:.0f}x slower){'' if same else ', AND A DIFFERENT RESULT'}")]

    import pinocchio as pin
    rng = np.random.default_rng(0)
    n = 10**5
    q, qd = rng.uniform(-np.pi, np.pi, (n, 3)), rng.uniform(-10, 10, (n, 3))
    hu.dynamics(q[:10], qd[:10])                                    # lambdified once, outside the timing
    t_hu = best(lambda: hu.dynamics(q, qd))
    model, _ = hu.pinocchio_model()
    data = model.createData()

    def pinocchio_loop():
        for qk, qdk in zip(q, qd):
            pin.crba(model, data, qk)
            pin.computeCoriolisMatrix(model, data, qk, qdk)
            pin.computeGeneralizedGravity(model, data, qk)

    t_pin = best(pinocchio_loop)
    out.append(("dynamics() (M, C, g) over 10^5 states, one call",
                f"{t_hu:.3f} s = {t_hu / n * 1e9:.0f} ns per state; Pinocchio's crba + computeCoriolisMatrix + "
                f"computeGeneralizedGravity in a Python loop: {t_pin:.2f} s = {t_pin / n * 1e9:.0f} ns per state "
                f"({t_pin / t_hu:.0f}x)"))

    t = np.arange(2001) * 1e-3                                      # 2 s at 1 kHz
    q0 = hu.ik(hu.STANCE_FOOT)
    kp, kd = 10.0, 2 * np.sqrt(10.0 * np.diag(hu.dynamics(q0, np.zeros(3))[0]))
    force = np.tile([0.0, 0.0, hu.HEXAPOD_BODY_KG * 9.81 / 3], (2000, 1))   # N: the body's share on the foot
    simulate = definitions("08-leg-dynamics")["simulate"]               # notebook 08's, its "definitions" cells
    simulate(q0, np.zeros(3), t[:3], lambda k, q_, qd_: np.zeros(3))
    t_free = best(lambda: simulate(q0, np.zeros(3), t, lambda k, q_, qd_: np.zeros(3)))
    t_pd = best(lambda: simulate(q0, np.zeros(3), t, lambda k, q_, qd_: kp * (q0 - q_) - kd * qd_, foot_force=force))
    out.append(("simulate() of notebook 08, 2 s at 1 kHz, RK4 (target <= 0.5 s)",
                f"servos off {t_free * 1e3:.0f} ms; PD servos holding the body's share on the foot "
                f"{t_pd * 1e3:.0f} ms"))
    return out


if __name__ == "__main__":
    for label, text in rows():
        print(f"- {label}: {text}")
