"""The leg's dynamics (notebook 08): M, C, g against Pinocchio, the MATLAB export in Octave, the simulator.

Units: SI (kg, m, s, N m) for dynamics; the kinematics' mm are converted with hu.MM_TO_M. Each tolerance says where
it comes from; each test was seen to fail once with its property broken (the docstrings say how).
"""

import json
import math
import pathlib
import re

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import hexleg_utils as hu
from conftest import require_tool
from notebook_definitions import definitions
from test_export import run_octave

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "notebooks" / "08-leg-dynamics.ipynb"
G_ACC = 9.81                                        # m/s^2, pinocchio_model's gravity along -z0
W_SHARE = hu.HEXAPOD_BODY_KG * G_ACC / 3            # N, a stance foot's share of the body (notebooks 04, 07)


@pytest.fixture(scope="module")
def simulate():
    """Notebook 08's servo-driven leg, from its cells tagged "definitions" (a broken cell errors these tests only)."""
    return definitions(NOTEBOOK, "simulate")["simulate"]


def legs_expected():
    """Leg-coloured pixels the two legs of build/leg-dynamics.html should give at 640 x 400, scaled from
    test_browser's one leg at notebook 06's camera (about 2700 px; eye (365, -270, 70) mm, target (95, 0, -40) mm,
    397 mm apart, zoom 1.8): a leg's projected area goes as (zoom / distance)^2. Notebook 08 looks from
    (440, -380, 120) mm with zoom 1.2 at two legs mounted at y = +-130 mm, their feet near (100, y, -50) mm:
    about 1380 in all (seen: 1387), the far leg 470 of it, the near one 910."""
    eye_06, target_06 = np.array([365.0, -270.0, 70.0]), np.array([95.0, 0.0, -40.0])    # mm
    per_leg_at_unit_distance = 2700.0 * (1.2 / 1.8) ** 2 * np.sum((eye_06 - target_06) ** 2)   # px mm^2
    eye = np.array([440.0, -380.0, 120.0])                                                 # mm
    return sum(per_leg_at_unit_distance / np.sum((eye - [100.0, y, -50.0]) ** 2) for y in (130.0, -130.0))


# Half the expected count: a margin of 2 for the estimate (a leg's pose and outline change its area), and still
# well above an empty scene (under 100 leg-coloured pixels, test_browser; under 200 asserted below).
LEGS_DRAWN = legs_expected() / 2


def random_leg(rng):
    """A random 3-joint DH table (mm, rad), random physical solids (kg, m, kg m^2) and the Pinocchio model of both."""
    table = hu.DHTable(a=rng.uniform(10, 150, 3), alpha=rng.uniform(-np.pi, np.pi, 3), d=rng.uniform(-50, 50, 3))
    model, _ = hu.pinocchio_model(table)
    solids = []
    for j in range(1, 4):
        mass, com, p = rng.uniform(0.01, 0.5), rng.uniform(-0.1, 0.1, 3), rng.uniform(1e-5, 1e-3, 3)
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        inertia = R @ np.diag(p.sum() - p) @ R.T      # principal moments obey the triangle inequality
        inertia = (inertia + inertia.T) / 2
        model.inertias[j] = pin.Inertia(mass, com, inertia)
        solids.append((mass, com, inertia))
    return table, solids, model


def worst_relative_differences(model, table, solids, n, rng):
    """max over n random states of |A - B| / |B|, helper (A) against Pinocchio (B), per algorithm."""
    data = model.createData()
    q, qd, qdd, tau = (rng.uniform(-r, r, (n, table.n)) for r in (np.pi, 10.0, 100.0, 1.0))   # rad, /s, /s^2, N m
    M, C, G = hu.dynamics(q, qd, table, solids)
    rnea = np.einsum("kij,kj->ki", M, qdd) + np.einsum("kij,kj->ki", C, qd) + G
    aba = np.linalg.solve(M, (tau - np.einsum("kij,kj->ki", C, qd) - G)[..., None])[..., 0]
    worst = dict.fromkeys(("crba", "coriolis", "gravity", "rnea", "aba"), 0.0)
    for k in range(n):
        M_pin = np.triu(pin.crba(model, data, q[k]))                      # crba fills the upper triangle
        pairs = ((M[k], M_pin + np.triu(M_pin, 1).T), (C[k], pin.computeCoriolisMatrix(model, data, q[k], qd[k])),
                 (G[k], pin.computeGeneralizedGravity(model, data, q[k])),
                 (rnea[k], pin.rnea(model, data, q[k], qd[k], qdd[k])),
                 (aba[k], pin.aba(model, data, q[k], qd[k], tau[k])))
        for name, (mine, theirs) in zip(worst, pairs):
            worst[name] = max(worst[name], np.linalg.norm(mine - theirs) / np.linalg.norm(theirs))
    return worst


def test_dynamics_match_pinocchio_on_the_seed_leg_and_on_random_legs(rng_seed):
    """1000 states of the seed's leg and 4 x 250 of random legs. Two exact methods in double precision differ by
    rounding: the entries are sums of tens of terms, each good to eps, so about 1e-14 relative (seen: <= 3e-14);
    1e-9 is the issue's promise, still 1e5 times below the effect of any wrong term (>= 1e-4: the smallest solid
    parameter over the largest). Seen to fail: the Christoffel sum's last term added instead of subtracted
    (+ dM[j][k][i] in hu._dynamics) gave coriolis 1.6 and rnea 5.8 on the seed's leg; the rotational term
    Jw^T I Jw left out of M gave crba 0.36."""
    rng = np.random.default_rng(rng_seed)
    model, _ = hu.pinocchio_model()
    legs = [(model, hu.LEG, None, 1000)]
    for _ in range(4):
        table, solids, model_r = random_leg(rng)
        legs.append((model_r, table, solids, 250))
    assert sum(n for *_, n in legs) >= 2000
    for model_, table, solids, n in legs:
        worst = worst_relative_differences(model_, table, solids, n, rng)
        assert max(worst.values()) <= 1e-9, (table, worst)


def test_symbolic_solids_with_the_leg_numbers_are_the_numeric_dynamics(rng_seed):
    """The "symbolic" result (lengths, masses, COM offsets, inertias, g as symbols), its symbols replaced by the
    leg's numbers, is hu.dynamics's. Same formulas, lambdified twice: rounding, 1e-12 relative. Seen to fail:
    every COM offset named by its axis (cx1, not c1) left cx1 unsubstituted (the free-symbol assert)."""
    rng = np.random.default_rng(rng_seed + 1)
    model, _ = hu.pinocchio_model()
    values = {sp.Symbol("g", real=True): G_ACC}
    for i in range(3):
        body = model.inertias[i + 1]
        values |= {sp.Symbol(f"a{i + 1}", real=True): hu.LEG.a[i] * hu.MM_TO_M,
                   sp.Symbol(f"m{i + 1}", real=True): body.mass, sp.Symbol(f"c{i + 1}", real=True): body.lever[0]}
        values |= {sp.Symbol(f"I{ax}{i + 1}", real=True): body.inertia[k, k] for k, ax in enumerate(("xx", "yy", "zz"))}
    M, C, G = (X.subs(values) for X in hu.symbolic_dynamics())
    assert all(X.free_symbols <= set(hu.dh_symbols(3)[0]) | set(sp.symbols("qd1:4", real=True)) for X in (M, C, G))
    f = sp.lambdify(hu.dh_symbols(3)[0] + sp.symbols("qd1:4", real=True), [M, C, G])
    for q, qd in zip(rng.uniform(-np.pi, np.pi, (50, 3)), rng.uniform(-10, 10, (50, 3))):
        for mine, theirs in zip(f(*q, *qd), hu.dynamics(q, qd)):
            np.testing.assert_allclose(np.array(mine, dtype=float).reshape(theirs.shape), theirs, rtol=1e-12,
                                       atol=1e-12 * np.abs(theirs).max())


def stored_outputs(notebook):
    nb = json.loads(notebook.read_text())
    return ["".join(out["text"]) for cell in nb["cells"] if cell["cell_type"] == "code"
            for out in cell.get("outputs", []) if out["output_type"] == "stream"]


def test_matlab_export_of_M_C_g_runs_in_octave_and_matches_numpy(tmp_path, rng_seed):
    """The MATLAB lines notebook 08 prints (checked to be hu.matlab_code of hu.symbolic_dynamics) are run by Octave
    with every symbol a variable and must give hu.dynamics. Same formulas in IEEE doubles, evaluated in another
    order: a few ulp of the largest entry (the test allows 1e-12 of it). Seen to fail: one sign changed in the
    exported M ("+ Izz3" -> "- Izz3") failed the comparison; the COM symbol renamed in the helper (cx1) failed the
    printed-code check."""
    rng = np.random.default_rng(rng_seed + 2)
    M, C, G = hu.symbolic_dynamics()
    code = [hu.matlab_code(M, "M"), hu.matlab_code(C, "C"), hu.matlab_code(G, "G")]
    printed = "\n".join(stored_outputs(NOTEBOOK))
    assert all(block in printed for block in code), "the notebook prints exactly the tested MATLAB code"
    model, _ = hu.pinocchio_model()
    params = {"g": G_ACC}
    for i in range(3):
        body = model.inertias[i + 1]
        params |= {f"a{i + 1}": hu.LEG.a[i] * hu.MM_TO_M, f"m{i + 1}": body.mass, f"c{i + 1}": body.lever[0],
                   **{f"I{ax}{i + 1}": body.inertia[k, k] for k, ax in enumerate(("xx", "yy", "zz"))}}
    states = np.hstack([rng.uniform(-np.pi, np.pi, (20, 3)), rng.uniform(-10, 10, (20, 3))])
    np.savetxt(tmp_path / "states.txt", states, fmt="%.17g")
    script = ["X = load('states.txt');", *(f"{k} = {float(v)!r};" for k, v in params.items()), "for k = 1:rows(X)",
              "  q1 = X(k, 1); q2 = X(k, 2); q3 = X(k, 3); qd1 = X(k, 4); qd2 = X(k, 5); qd3 = X(k, 6);",
              *("  " + line for block in code for line in block.splitlines()),
              "  fprintf('%.17g ', M.', C.', G); fprintf('\\n');", "end"]
    printed_by_octave = run_octave(tmp_path, {}, "\n".join(script))
    out = np.array([[float(x) for x in line.split()] for line in printed_by_octave.splitlines() if line.strip()])
    Mn, Cn, Gn = hu.dynamics(states[:, :3], states[:, 3:])
    for got, want in ((out[:, :9], Mn.reshape(-1, 9)), (out[:, 9:18], Cn.reshape(-1, 9)), (out[:, 18:], Gn)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())


def kinetic_and_potential(model, q, qd):
    data = model.createData()
    return (np.array([pin.computeKineticEnergy(model, data, a, b) for a, b in zip(q, qd)]),
            np.array([pin.computePotentialEnergy(model, data, a) for a in q]))


@pytest.mark.parametrize("qd0", [(0.0, 0.0, 0.0), (3.0, 0.0, 0.0)], ids=["from-rest", "hip-spinning"])
def test_unactuated_leg_conserves_energy(simulate, qd0):
    """Servos off, released at q = (0, 0.3, 0.6) rad: E = T + V must stay constant to 1e-6 of the peak kinetic
    energy (25 mJ: a 0.04 um error in the height of the leg's centre of mass, below anything the course prints);
    RK4 at 1 ms gives ~1e-8 (order 4, notebook 08). Seen to fail, released from rest: RK4's weights (1, 2, 2, 1)/6
    changed to (1, 2, 2, 2)/7 in simulate drifted by 1.2e-2 of the peak, a midpoint step (h k2) by 3.5e-5, the
    Christoffel sign of the first test by 0.78."""
    model, _ = hu.pinocchio_model()
    q, qd, tau = simulate([0.0, 0.3, 0.6], qd0, np.arange(1001) * 1e-3, lambda k, q, qd: np.zeros(3))
    T, V = kinetic_and_potential(model, q, qd)
    assert np.all(tau == 0) and np.abs(qd).max() > 10                 # it really swung
    assert np.abs(T + V - T[0] - V[0]).max() <= 1e-6 * T.max()


def test_gravity_compensated_leg_stays_where_it_is(simulate):
    """The former hu.simulate's doctest, now a test of notebook 08's: servos commanding exactly g(q) (hu.dynamics's)
    hold the leg at the stance pose. The residual is rounding: g's error, ~10 eps of its 0.033 N m, over the
    smallest eigenvalue of M (5e-5 kg m^2) is a qdd of ~1e-12 rad/s^2, under 1e-12 rad in 1 s (seen: 2e-16);
    1e-9 rad leaves a factor of 1000. Seen to fail: gravity taken as 9.8 instead of Pinocchio's 9.81 m/s^2 in
    simulate moved the leg by 0.06 rad."""
    q0 = hu.ik(hu.STANCE_FOOT)
    q, qd, tau = simulate(q0, [0.0, 0.0, 0.0], np.arange(1001) * 1e-3, lambda k, q, qd: hu.dynamics(q, qd)[2])
    assert np.abs(tau).max() > 0.03 and np.abs(q - q0).max() < 1e-9


def test_rk4_convergence_order_is_four(simulate):
    """Differences of runs at h and h/2 over 0.5 s of the free fall: their ratio is 2^p. The next error term is
    smaller by about h * max|qd| (0.008 at 0.25 ms), so the finest pair must read 4 within 0.2. Seen to fail:
    simulate made a midpoint method (h k2) read 2.07; the weights (1, 2, 2, 2)/7 read 0.89."""
    steps = [2e-3, 1e-3, 5e-4, 2.5e-4]
    finals = [np.concatenate(simulate([0.0, 0.3, 0.6], [0.0, 0.0, 0.0], np.arange(int(round(0.5 / h)) + 1) * h,
                                         lambda k, q, qd: np.zeros(3))[:2], axis=1)[-1] for h in steps]
    e = [np.abs(finals[i] - finals[i + 1]).max() for i in range(len(steps) - 1)]
    assert abs(math.log2(e[-2] / e[-1]) - 4) < 0.2


def step_reference(period=1.0, dt=1e-3, periods=1):
    """Times (s), q (rad), qd (rad/s), p (mm) along hu.step_path; the ground's push on the foot (N) over each tick."""
    t = np.arange(int(round(periods * period / dt)) + 1) * dt
    p, v = hu.step_path(t, period=period)
    q = hu.ik(p)
    qd = np.linalg.solve(hu.jacobian(q)[..., :3, :], v[..., None])[..., 0]
    on_ground = np.mod(t[:-1], period) >= (1 - hu.STEP["duty"]) * period
    return t, q, qd, p, np.where(on_ground[:, None], [0.0, 0.0, W_SHARE], 0.0)


def pd_command(kp, q_ref, qd_ref):
    """Plain PD, the same stiffness kp (N m/rad) at every joint, kd critically damped on each joint's inertia."""
    kd = 2 * np.sqrt(kp * np.diag(hu.dynamics(hu.ik(hu.STANCE_FOOT), np.zeros(3))[0]))   # N m s/rad
    return lambda k, q, qd: kp * (q_ref[k] - q) + kd * (qd_ref[k] - qd)


def pd_run(simulate, kp, t, q_ref, qd_ref, force):
    return simulate(q_ref[0], qd_ref[0], t, pd_command(kp, q_ref, qd_ref), foot_force=force)


def test_pd_tracking_error_falls_as_the_gain_rises(simulate):
    """Plain PD along one step carrying the body's share in stance: the static sag is tau_0 / kp, so doubling kp
    must (to first order) halve the error; the first-order term is off by O(e) ~ 10 % at kp = 10 N m/rad, so
    each doubling must divide it by more than 1.6. Seen to fail: simulate reading the command one tick late (a
    delayed loop) divided it by 1.47 from kp = 5 to 10 (23.4 to 15.9 mm); a servo of half the stall torque lets the
    leg fold under the body at every gain (325 mm)."""
    t, q_ref, qd_ref, p_ref, force = step_reference()
    errors = [np.linalg.norm(hu.fk(pd_run(simulate, kp, t, q_ref, qd_ref, force)[0]) - p_ref, axis=1).max()
              for kp in (5, 10, 20)]
    assert errors[0] > 1.6 * errors[1] > 1.6**2 * errors[2]


def test_servo_torque_never_exceeds_its_torque_speed_envelope(simulate):
    """A PD loop stiffer than the 1 kHz loop can hold (notebook 08: unstable above ~34 N m/rad) chatters, and a
    0.3 s step asks the coxa for more than its no-load speed; in both the delivered torque must stay inside
    [-tau_s min(1, 1 + qd/w0)^+, tau_s min(1, 1 - qd/w0)^+] (rounding 1e-15 N m) and reach it (not vacuous).
    Seen to fail: the speed clip removed from simulate (the stall torque alone) put torques above the envelope;
    the torque clip removed as well, the chattering loop diverged (simulate's ValueError)."""
    for kp, period in ((80.0, 1.0), (10.0, 0.3)):
        t, q_ref, qd_ref, _, force = step_reference(period, periods=2)
        q, qd, tau = pd_run(simulate, kp, t, q_ref, qd_ref, force)
        speed = qd[:-1] / hu.SERVO_SPEED_RAD_S
        lo, hi = -hu.SERVO_TORQUE_NM * np.clip(1 + speed, 0, 1), hu.SERVO_TORQUE_NM * np.clip(1 - speed, 0, 1)
        assert np.all(tau >= lo - 1e-15) and np.all(tau <= hi + 1e-15)
        assert np.any(np.isclose(tau, lo, rtol=0, atol=1e-12) | np.isclose(tau, hi, rtol=0, atol=1e-12))
        # and the speed part of the envelope acts: some tick sits on a limit below the stall torque (with the
        # speed clip removed from simulate this fails, while the stall clip alone keeps the two lines above)
        on_speed_limit = (np.isclose(tau, lo, rtol=0, atol=1e-12) & (lo > -hu.SERVO_TORQUE_NM + 1e-9)) | \
                         (np.isclose(tau, hi, rtol=0, atol=1e-12) & (hi < hu.SERVO_TORQUE_NM - 1e-9))
        assert on_speed_limit.any()


def test_simulator_agrees_with_pinocchio_aba_loop(simulate):
    """simulate (notebook 08: symbolic M^-1) against the same closed loop written on pin.aba (PD, the servo's
    envelope, RK4) over 0.7 s of the step: the swing, touch-down at 0.5 s, then the body's share on the foot. The
    two differ by rounding in qdd (1e-14 relative, test above), which the stable loop keeps near that size (seen:
    5e-16); a wrong model term shows at 1e-4 (the smallest solid term over the largest); 1e-9 of the state's scale
    splits the two.
    Seen to fail: J_v in mm, not m, for the foot force in simulate: it diverged at touch-down (t = 0.503 s)."""
    model, foot = hu.pinocchio_model()
    data = model.createData()
    t, q_ref, qd_ref, _, force = step_reference()
    t, force = t[:701], force[:700]
    assert not force[:500].any() and force[500:].any()                   # both phases
    command = pd_command(10.0, q_ref, qd_ref)
    q_hu, qd_hu, tau_hu = simulate(q_ref[0], qd_ref[0], t, command, foot_force=force)
    x, scale = np.r_[q_hu[0], qd_hu[0]], np.repeat([np.abs(q_hu).max(), np.abs(qd_hu).max()], 3)   # rad, rad/s

    def rate(x, tau, F):
        J = pin.computeFrameJacobian(model, data, x[:3], foot, pin.LOCAL_WORLD_ALIGNED)[:3]   # m/rad
        return np.r_[x[3:], pin.aba(model, data, x[:3], x[3:], tau + J.T @ F)]

    for k in range(700):
        h, speed = t[k + 1] - t[k], x[3:] / hu.SERVO_SPEED_RAD_S
        tau = np.clip(command(k, x[:3], x[3:]), -hu.SERVO_TORQUE_NM * np.clip(1 + speed, 0, 1),
                      hu.SERVO_TORQUE_NM * np.clip(1 - speed, 0, 1))
        k1 = rate(x, tau, force[k])
        k2 = rate(x + h / 2 * k1, tau, force[k])
        k3 = rate(x + h / 2 * k2, tau, force[k])
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + rate(x + h * k3, tau, force[k]))
        assert np.all(np.abs(tau - tau_hu[k]) <= 1e-9 * hu.SERVO_TORQUE_NM)
        assert np.all(np.abs(x - np.r_[q_hu[k + 1], qd_hu[k + 1]]) <= 1e-9 * scale), k


@pytest.mark.parametrize("call, message", [
    (lambda: hu.dynamics([0.0, np.nan, 1.0], [0.0, 0.0, 0.0]), "q"),
    (lambda: hu.dynamics([0.0, 0.0, 1.0], [0.0, np.inf, 0.0]), "qd"),
    (lambda: hu.dynamics([0.0, 0.0], [0.0, 0.0]), "shape"),
    (lambda: hu.dynamics([0, 0, 1], [0, 0, 0], solids=[(-0.1, [0, 0, 0], np.eye(3) * 1e-5)] * 3), "mass"),
    (lambda: hu.dynamics([0, 0, 1], [0, 0, 0], solids=[(0.1, [0, 0, 0], np.diag([1e-5, 1e-5, -1e-6]))] * 3),
     "positive definite"),
    (lambda: hu.dynamics([0, 0, 1], [0, 0, 0],
                         solids=[(0.1, [0, 0, 0], [[1e-5, 2e-6, 0], [0, 1e-5, 0], [0, 0, 1e-5]])] * 3), "symmetric"),
    (lambda: hu.dynamics([0, 0, 1], [0, 0, 0], solids=[(0.1, [0, np.nan, 0], np.eye(3) * 1e-5)] * 3), "COM"),
    (lambda: hu.dynamics([0, 0, 1], [0, 0, 0], solids=[(0.1, [0, 0, 0], np.eye(3) * 1e-5)] * 2), "3 triples"),
    (lambda: hu.symbolic_dynamics(solids="symbolc"), "'symbolic'"),
    (lambda: hu.servo_limits([0.0, np.nan]), "qd"),
    (lambda: hu.servo_limits("fast"), "real numbers"),
], ids=["nan-q", "inf-qd", "wrong-shape", "negative-mass", "inertia-not-positive", "inertia-asymmetric", "nan-com",
        "two-solids", "misspelt-symbolic", "nan-servo-speed", "text-servo-speed"])
def test_bad_input_gets_a_clear_value_error(call, message):
    """Seen to fail: with the eigenvalue check removed from hu._solids the negative principal moment went through (no
    error); with the mass check removed, the negative mass."""
    with pytest.raises(ValueError, match=message):
        call()


ZERO = lambda k, q, qd: np.zeros(3)        # noqa: E731 (servos off, N m)
RUN = dict(q0=[0.0, 0.0, 1.0], qd0=[0.0, 0.0, 0.0], t=[0.0, 1e-3], command=ZERO)   # rad, rad/s, s: one tick


def case(name, kind, message, **changed):
    return pytest.param(kind, message, {**RUN, **changed}, id=name)


V, T = ValueError, TypeError
NAN_TORQUE, TWO_TORQUES = (lambda k, q, qd: [np.nan, 0, 0]), (lambda k, q, qd: [0, 0])      # noqa: E731
NO_TORQUES = lambda k, q, qd: None                                                             # noqa: E731


@pytest.mark.parametrize("kind, message, run", [
    case("nan-q0", V, "q0 must be finite (rad) and |q0| <= 1e+06; got q0[1] = nan", q0=[0.0, np.nan, 1.0]),
    case("huge-q0", V, "q0 must be finite (rad) and |q0| <= 1e+06; got q0[0] = 1000000000.0", q0=[1e9, 0, 0]),
    case("q0-2-qd0-4", V, "q0 must have shape (3,); got shape (2,)", q0=[0.0, 0.0], qd0=[0.0, 0.0, 0.0, 0.0]),
    case("text-q0", T, "q0 must be real numbers (rad); got 'abc'", q0="abc"),
    case("strings-q0", T, "q0 must be real numbers (rad); got ['0', '0', '1']", q0=["0", "0", "1"]),
    case("qd0-shape", V, "qd0 must have shape (3,); got shape (4,)", qd0=[0.0, 0.0, 0.0, 0.0]),
    case("inf-qd0", V, "qd0 must be finite (rad/s) and |qd0| <= 1e+06; got qd0[2] = -inf", qd0=[0, 0, -np.inf]),
    case("scalar-t", V, "t must have shape (N,); got shape ()", t=0.5),
    case("2d-t", V, "t must have shape (N,); got shape (1, 2)", t=[[0.0, 1e-3]]),
    case("inf-t", V, "t must be finite (s) and |t| <= 1e+06; got t[1] = inf", t=[0.0, np.inf]),
    case("one-time", V, "t (s) must hold at least 2 times; got 1", t=[0.0]),
    case("t-not-increasing", V, "t must be strictly increasing; t[1] = 0.001 s, t[2] = 0.0005 s", t=[0.0, 1e-3, 5e-4]),
    case("command-not-callable", T, "command must be a function (k, q, qd) -> 3 torques (N m); got 3 (int)",
         command=3),
    case("nan-command", V, "command(0, q, qd) must be finite (N m)", command=NAN_TORQUE),
    case("command-shape", V, "command(0, q, qd) must have shape (3,); got shape (2,)", command=TWO_TORQUES),
    case("command-none", T, "command(0, q, qd) must be real numbers (N m); got None", command=NO_TORQUES),
    case("foot-force-shape", V, "foot_force must have shape (1, 3); got shape (2, 3)", foot_force=np.zeros((2, 3))),
    case("nan-foot-force", V, "foot_force must be finite (N) and |foot_force| <= 1e+06; got foot_force[0, 2] = nan",
         foot_force=[[0.0, 0.0, np.nan]]),
])
def test_bad_input_to_simulate_gets_an_error_naming_the_problem(simulate, kind, message, run):
    """Each parameter checked on its own, before anything runs: the message starts with "simulate:" (the function
    the student called, not one it calls) and names the parameter, what was given and what is allowed, as the
    helper's former simulate did. Seen to fail, all 18, before notebook 08 checked each parameter on its own:
    q0 = [0, 0] with qd0 = [0, 0, 0, 0] and q0 = ["0", "0", "1"] ran without an error; t = 0.5 gave "len() of
    unsized object"; t = [0, inf] and |q0| = 1e9 were reported as a diverged state; q0 = "abc" gave np.r_'s
    "unknown special directive"; t of shape (1, 2) was called "not increasing"; command = 3 gave "'int' object is
    not callable"."""
    with pytest.raises(kind, match="^" + re.escape(f"simulate: {message}")):
        simulate(**run)


def test_a_diverging_simulation_is_refused_not_returned_as_nan(simulate):
    """An unbounded command torque cannot diverge (the servo clips it), so divergence needs a bad step: 2 s steps
    of the falling leg leave every bound. Seen to fail: without the check, the helper's former simulate returned
    non-finite states; notebook 08's passed its NaN speeds on to hu.servo_limits, whose error names no divergence."""
    with pytest.raises(ValueError, match="diverged"):
        simulate([0.0, 0.3, 0.6], [0.0, 0.0, 0.0], np.arange(200) * 2.0, ZERO)


def test_exported_dynamics_scene_draws_both_legs_and_plays_with_no_network(browser, empty_scene):
    """build/leg-dynamics.html (notebook 08, run first if stale): the planned and the simulated leg drawn, the
    animation advancing, no network request. Leg-coloured pixels at 640 x 400: the two legs at notebook 08's
    camera give about legs_expected() (1380, seen: 1387); half of that is the threshold; a scene without the legs
    looks like conftest's empty scene (seen: 82). Seen to fail: with a wider camera (eye at 520, -420, 260 mm) the legs gave
    584 pixels, under the threshold then in force (1500)."""
    from browser_support import changed_fraction, leg_coloured, play_scene
    from notebook_exports import exported_scene
    first, later, seen = play_scene(browser, exported_scene("leg-dynamics.html"), drawn=LEGS_DRAWN, moved=0.005,
                                    name="leg-dynamics")
    assert seen.errors == [] and seen.outside("file://", "data:", "blob:") == []
    assert leg_coloured(empty_scene) < 200 and leg_coloured(first) > LEGS_DRAWN
    assert changed_fraction(first, empty_scene) > 0.10 and changed_fraction(first, later) > 0.005



def test_servo_limits_are_the_torque_speed_line_of_the_servo_class():
    """The envelope at its corners, from the servo's two numbers: stall torque at rest (both directions), half of it
    forward at half the no-load speed, none forward at or beyond the no-load speed, the full stall torque braking.
    Exact in binary: 0.98 * 0.5 and the clip to 0 and 1 round nothing away. Seen to fail: the speed clip written
    1 - |speed| (braking limited too) gave 0.49 braking at half speed."""
    w0, ts = hu.SERVO_SPEED_RAD_S, hu.SERVO_TORQUE_NM
    lo, hi = hu.servo_limits([0.0, w0 / 2, w0, 2 * w0, -w0 / 2])
    np.testing.assert_allclose(hi, [ts, ts / 2, 0.0, 0.0, ts], rtol=1e-15)
    np.testing.assert_allclose(lo, [-ts, -ts, -ts, -ts, -ts / 2], rtol=1e-15)
