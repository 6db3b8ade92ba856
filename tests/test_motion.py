"""Tests of the helper's motion section: resolved-rate solvers and integrators, DLS, the step path.

Ground truth is independent of the loop under test: the closed-form ``hu.ik`` of the wanted path,
NumPy's ``np.linalg.pinv`` for the seed's block, closed-form determinants, and the velocity the foot
really has over each step of the returned trajectory. Coarse time steps (4 and 8 ms) keep the runs
short; each bound says which formula or error order it comes from.
"""

import math
import re

import numpy as np
import pytest

import hexleg_utils as hu
from test_own_leg import OWN_LEG

EPS = np.finfo(float).eps

# The seed's experiment as notebook 05 sets it up: start pose with the coxa turned (all joints move),
# foot along x0 as x0 + A sin(w t), A = 30 mm, w = pi rad/s (0.5 Hz), one period T.
Q0 = np.radians([30.0, 15.0, 90.0])
P0 = hu.fk(Q0)
A, W, T = 30.0, math.pi, 2.0


def wanted_velocity(s):                  # s: times (N,) s -> (N, 3) mm/s, frame 0
    s = np.asarray(s, dtype=float)
    return np.stack([A * W * np.cos(W * s), 0 * s, 0 * s], axis=-1)


def wanted_path(s):                      # s: times (N,) s -> (N, 3) mm, frame 0
    s = np.asarray(s, dtype=float)
    return P0 + np.stack([A * np.sin(W * s), 0 * s, 0 * s], axis=-1)


def run(solver, integrator, h, gain=0.0):
    """Largest foot-position error (mm), foot-velocity error over a step (mm/s) and joint error against ik (rad).

    The velocity is the one the foot really has over each step of the returned angles,
    (fk(q[k+1]) - fk(q[k])) / h, against the wanted path's (p_d(t[k+1]) - p_d(t[k])) / h."""
    t = np.arange(0.0, T + h / 2, h)
    q = hu.resolved_rate(Q0, wanted_velocity, t, solver=solver, integrator=integrator,
                         gain=gain, foot_path=wanted_path)
    error = hu.fk(q) - wanted_path(t)                                  # mm
    return np.abs(error).max(), np.abs(np.diff(error, axis=0) / h).max(), np.abs(q - hu.ik(wanted_path(t))).max()


@pytest.fixture(scope="module")
def seed_runs():
    return {(s, i, h): run(s, i, h) for s in ("jv", "pinv6", "dls") for i in ("euler", "rk4") for h in (4e-3, 8e-3)}


def cumulative_trapezoid(y, t):
    return np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum((y[1:] + y[:-1]) / 2 * np.diff(t)[:, None], axis=0)])


@pytest.fixture(scope="module")
def exact():
    """Along the closed-form motion q(t) = ik(p_d(t)), every 0.1 ms: J_v q_ddot (mm/s^2) and its integral (mm/s),
    the seed block's foot-velocity error e (mm/s, from np.linalg.pinv) and its integral (mm), min sigma(J_v) (mm)."""
    t = np.linspace(0.0, T, 20001)
    q = hu.ik(wanted_path(t))
    J = hu.jacobian(q)
    v = wanted_velocity(t)
    rates = np.linalg.solve(J[:, :3, :], v[..., None])[..., 0]        # rad/s, not through joint_rates
    # central differences at 0.1 ms: relative error (1e-4 s w)^2 / 6 ~ 2e-8
    Jv_qdd = np.einsum("kij,kj->ki", J[:, :3, :], np.gradient(rates, t, axis=0, edge_order=2))
    pinv_rates = np.einsum("kij,kj->ki", np.linalg.pinv(J), np.concatenate([v, 0 * v], axis=1))
    e = np.einsum("kij,kj->ki", J[:, :3, :], pinv_rates) - v
    def block_error(q):   # the seed block's foot-velocity error at q for the wanted velocity v, mm/s
        J = hu.jacobian(q)
        return np.einsum("kij,kj->ki", J[:, :3, :] @ np.linalg.pinv(J)[..., :3], v) - v

    # relative sensitivity of |e| to each joint, by central differences (step 1e-6 rad: error ~1e-12 relative)
    slope = [np.linalg.norm(block_error(q + d) - block_error(q - d), axis=1) / 2e-6 for d in 1e-6 * np.eye(3)]
    sensitivity = (np.max(slope, axis=0) / np.linalg.norm(e, axis=1)).max()
    return {"Jv_qdd": Jv_qdd, "int_Jv_qdd": cumulative_trapezoid(Jv_qdd, t),
            "e": e, "int_e": cumulative_trapezoid(e, t), "e_sensitivity": sensitivity,
            "sigma_min": np.linalg.svd(J[:, :3, :], compute_uv=False)[:, -1].min()}


def manipulability(q):
    """|det J_v| (mm^3) in closed form, a2 a3 |sin q3 (a1 + a2 cos q2 + a3 cos(q2 + q3))| (notebook 03)."""
    a1, a2, a3 = hu.LEG.a
    q = np.asarray(q, dtype=float)
    return np.abs(a2 * a3 * np.sin(q[..., 2]) * (a1 + a2 * np.cos(q[..., 1]) + a3 * np.cos(q[..., 1] + q[..., 2])))


W0 = 0.1 * hu.LEG.a[1] * hu.LEG.a[2] * sum(hu.LEG.a)                # mm^3: where the damping starts
LAM0 = 10.0                                                          # mm: the damping at w = 0


# ------------------------------------------------------------------ solvers at one configuration

def test_pinv6_is_numpy_pinv_of_the_6x3_jacobian_at_random_configurations(rng_seed):
    rng = np.random.default_rng(rng_seed)
    q = rng.uniform(hu.JOINT_LIMITS[:, 0] + 0.1, hu.JOINT_LIMITS[:, 1] - 0.1, (100, 3))
    v = rng.uniform(-100, 100, (100, 3))
    J = hu.jacobian(q)
    expected = np.einsum("kij,kj->ki", np.linalg.pinv(J), np.concatenate([v, np.zeros_like(v)], axis=1))
    # 1e-9 relative: two exact formulas for the same least-squares solution, differing by rounding only
    np.testing.assert_allclose(hu.joint_rates(q, v, solver="pinv6"), expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("solver", ["jv", "dls"])
def test_jv_and_undamped_dls_rates_produce_exactly_the_wanted_foot_velocity(rng_seed, solver):
    rng = np.random.default_rng(rng_seed)
    q = hu.ik(hu.STANCE_FOOT + rng.uniform(-30, 30, (100, 3)))      # well inside the workspace
    assert np.all(hu.dls_damping(q) == 0)
    v = rng.uniform(-100, 100, (100, 3))
    v_foot = np.einsum("kij,kj->ki", hu.jacobian(q)[:, :3, :], hu.joint_rates(q, v, solver=solver))
    np.testing.assert_allclose(v_foot, v, atol=1e-9)                   # mm/s; rounding of a 3x3 solve


@pytest.mark.parametrize("solver", ["jv", "pinv6", "dls"])
def test_loop_uses_the_same_rates_as_joint_rates(solver):
    # the loop evaluates the Jacobian one configuration at a time and then calls joint_rates' rule; one Euler
    # step (q1 - q0) / h is its rate, at a comfortable and at a damped (nearly straight-knee) configuration
    for q0 in (Q0, np.array([0.2, 0.3, 0.02])):
        v = np.array([12.0, -7.0, 5.0])
        h = 1e-3
        q = hu.resolved_rate(q0, lambda s: v, [0.0, h], solver=solver, integrator="euler")
        # (q0 + h r) - q0 loses the rounding of q0, 2 eps |q0| / h; the two Jacobians agree to rounding, which
        # the solve amplifies by cond(J_v) (jv solves J_v itself) or cond(J_v)^2 (pinv6, dls: normal equations)
        rate = hu.joint_rates(q0, v, solver=solver)
        cond = np.linalg.cond(hu.jacobian(q0)[:3]) ** (1 if solver == "jv" else 2)
        tol = 2 * EPS * np.abs(q0).max() / h + 10 * EPS * cond * np.abs(rate).max()
        np.testing.assert_allclose((q[1] - q[0]) / h, rate, rtol=0, atol=tol)


# ------------------------------------------------------------------------- the damping rule

def test_manipulability_is_the_closed_form_determinant_of_jv(rng_seed):
    q = np.random.default_rng(rng_seed).uniform(hu.JOINT_LIMITS[:, 0], hu.JOINT_LIMITS[:, 1], (500, 3))
    # det of a 3x3 with entries up to 250 mm: rounding ~ 6 eps 250^3 = 2e-8 mm^3
    np.testing.assert_allclose(np.abs(np.linalg.det(hu.jacobian(q)[:, :3, :])), manipulability(q), rtol=0, atol=1e-7)


def test_dls_damping_is_lam0_at_the_straight_knee_and_zero_once_w_reaches_w0(rng_seed):
    rng = np.random.default_rng(rng_seed)
    straight = np.column_stack([rng.uniform(-1.5, 1.5, 50), rng.uniform(-1.5, 1.5, 50), np.zeros(50)])
    # w = 0 there (sin q3 = 0); the numerical det is 0 to 2e-8 mm^3, i.e. lam to 1e-12 mm
    np.testing.assert_allclose(hu.dls_damping(straight), LAM0, rtol=0, atol=1e-12)
    q = rng.uniform(hu.JOINT_LIMITS[:, 0], hu.JOINT_LIMITS[:, 1], (2000, 3))
    w = manipulability(q)
    lam = hu.dls_damping(q)
    clear = w > W0 * (1 + 1e-9)                                      # beyond the det's rounding
    assert clear.sum() > 500 and (w < W0 * (1 - 1e-9)).sum() > 50   # both sides sampled
    assert np.all(lam[clear] == 0.0) and np.all(lam[w < W0 * (1 - 1e-9)] > 0.0)
    # where lam = 0, dls is the jv solve to the last bit
    v = rng.uniform(-100, 100, (int(clear.sum()), 3))
    assert np.array_equal(hu.joint_rates(q[clear], v, solver="dls"), hu.joint_rates(q[clear], v, solver="jv"))
    # at half of w0 (closed form, bisection on q3 with q2 = 0, where w grows with q3) lam is half of lam0
    lo, hi = 0.0, 0.3
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if manipulability([0.0, 0.0, mid]) < W0 / 2 else (lo, mid)
    assert abs(hu.dls_damping([0.0, 0.0, lo]) - LAM0 / 2) < 1e-9     # w to 2e-8 of 1.25e5 mm^3


def test_dls_damping_is_continuous_and_falls_as_w_grows():
    # q2 = 0, q3 from 0 (w = 0) through the w = w0 crossing: w grows with q3 there
    def sweep(n):
        q3 = np.linspace(0.0, 0.3, n)
        q = np.column_stack([0 * q3, 0 * q3, q3])
        return manipulability(q), hu.dls_damping(q)
    w, lam = sweep(3001)
    assert np.all(np.diff(w) > 0) and w[-1] > W0
    assert np.all(np.diff(lam) <= 1e-12)                             # never rises as w grows (+ rounding)
    # continuous, also at w0: neighbours differ by O(step), so halving the step halves the largest jump
    # (a jump would not shrink); 2 to 1 % for the curvature of w(q3)
    jump = np.abs(np.diff(lam)).max()
    np.testing.assert_allclose(jump / np.abs(np.diff(sweep(6001)[1])).max(), 2.0, rtol=0.01)
    assert lam[np.argmax(lam == 0) - 1] <= jump                      # the last damped sample: lam -> 0 at w0


def test_dls_rates_obey_the_damped_least_squares_bounds(rng_seed):
    rng = np.random.default_rng(rng_seed)
    q = np.column_stack([rng.uniform(-1.5, 1.5, 800), rng.uniform(-1.5, 1.5, 800), rng.uniform(0.0, 0.12, 800)])
    lam = hu.dls_damping(q)
    q, lam = q[lam > 0], lam[lam > 0]                                # nearly straight knees that are damped
    assert len(q) > 200
    v = rng.uniform(-100, 100, (len(q), 3))
    rates = hu.joint_rates(q, v, solver="dls")
    Jv = hu.jacobian(q)[:, :3, :]
    speed, size = np.linalg.norm(v, axis=1), np.linalg.norm(rates, axis=1)
    # sigma / (sigma^2 + lam^2) <= 1 / (2 lam) and <= 1 / sigma: both bound |q_dot| / |v|, plus rounding
    assert np.all(size <= speed / (2 * lam) * (1 + 1e-9))
    assert np.all(size <= speed / np.linalg.svd(Jv, compute_uv=False)[:, -1] * (1 + 1e-9))
    # the foot gets y = P v with 0 <= P <= I: never more than asked, never beyond it (y . v >= |y|^2)
    y = np.einsum("kij,kj->ki", Jv, rates)
    assert np.all(np.einsum("ki,ki->k", y, v) >= np.einsum("ki,ki->k", y, y) - 1e-9 * speed ** 2)


# ------------------------------------------------------------ error bounds on the seed's sinusoid

@pytest.mark.parametrize("solver", ["jv", "dls"])
def test_rk4_with_jv_or_dls_stays_within_1e_9_mm_and_agrees_with_ik(seed_runs, exact, solver):
    pos, vel, joints = seed_runs[solver, "rk4", 4e-3]
    assert pos < 1e-9                  # mm: the course's target; RK4's O(h^4) error, 4e-10 mm at h = 4 ms
    # |J_v dq| = |dp| >= sigma_min |dq|: the joints are off by at most sqrt(3) pos / sigma_min (max norms),
    # plus ik's rounding
    assert joints <= math.sqrt(3) * pos / exact["sigma_min"] + 1e-13
    pos8, vel8, _ = seed_runs[solver, "rk4", 8e-3]
    # fourth order: doubling h multiplies the error by 2^4 = 16, in position and in the velocity over a step
    # (the local error per step is O(h^5)). With E(h) = C h^4 (1 + a h), the ratio is 16 (1 + a h) + O(h^2),
    # and |a| <= 2 w: the joints move at the sinusoid's w and its harmonics, 2 w the largest that matters here
    for ratio in (pos8 / pos, vel8 / vel):
        assert abs(ratio / 16 - 1) <= 2 * W * 4e-3


@pytest.mark.parametrize("solver", ["jv", "dls"])
def test_euler_drift_is_the_leading_error_term_first_order_in_the_step(seed_runs, exact, solver):
    # per step Euler leaves out -(h^2/2) J_v q_ddot of the foot's motion, and in foot space nothing damps or
    # amplifies it: E(t) = -(h/2) int_0^t J_v q_ddot dt + O(h^2), and the velocity over a step is off by
    # (h/2) J_v q_ddot; the O(h^2) remainder is a relative O(h / tau), tau = 1 / w the motion's time scale
    for h in (4e-3, 8e-3):
        pos, vel, _ = seed_runs[solver, "euler", h]
        np.testing.assert_allclose(pos, h / 2 * np.abs(exact["int_Jv_qdd"]).max(), rtol=W * h)
        np.testing.assert_allclose(vel, h / 2 * np.abs(exact["Jv_qdd"]).max(), rtol=W * h)


def test_pinv6_velocity_error_is_the_blocks_least_squares_error(seed_runs, exact):
    for h in (4e-3, 8e-3):
        pos, vel, joints = seed_runs["pinv6", "rk4", h]
        # the run leaves the closed form by `joints` rad, which changes e by at most S joints (relative), S the
        # largest relative sensitivity |de/dq| / |e| along the closed form; a step's average and the sampled
        # maximum differ from the largest e by O((h w)^2)
        rtol = math.sqrt(3) * exact["e_sensitivity"] * joints + (W * h) ** 2
        np.testing.assert_allclose(vel, np.abs(exact["e"]).max(), rtol=rtol)     # mm/s, whatever h
        np.testing.assert_allclose(pos, np.abs(exact["int_e"]).max(), rtol=rtol)  # mm: e integrated (RK4: 4e-10 mm)
    # with Euler two small errors add: pinv6 moves Euler's drift by at most its own
    for h in (4e-3, 8e-3):
        drift = {k: seed_runs[k + (h,)][0] for k in (("pinv6", "euler"), ("jv", "euler"), ("pinv6", "rk4"))}
        assert abs(drift["pinv6", "euler"] - drift["jv", "euler"]) <= drift["pinv6", "rk4"]


def test_pinv6_error_depends_on_the_length_unit_but_jv_does_not():
    leg_m = hu.DHTable(a=tuple(a * hu.MM_TO_M for a in hu.LEG.a), alpha=hu.LEG.alpha)
    v_mm = wanted_velocity(0.0)

    def rel(table, v, solver):
        qd = hu.joint_rates(Q0, v, solver=solver, table=table)
        return np.linalg.norm(hu.jacobian(Q0, table)[:3] @ qd - v) / np.linalg.norm(v)

    # mm: first order in rho = |(J_v^T J_v)^-1 J_w^T J_w| ~ 1e-4, e = -J_v^-T J_w^T J_w J_v^-1 v, remainder rho^2
    J = hu.jacobian(Q0)
    Jv, Jw = J[:3], J[3:]
    rho = np.linalg.norm(np.linalg.solve(Jv.T @ Jv, Jw.T @ Jw), 2)
    e1 = -np.linalg.solve(Jv.T, Jw.T @ Jw @ np.linalg.solve(Jv, v_mm))
    remainder = np.linalg.norm(Jv, 2) * rho ** 2 / (1 - rho) * np.linalg.norm(np.linalg.solve(Jv, v_mm))
    speed = np.linalg.norm(v_mm)
    assert abs(rel(hu.LEG, v_mm, "pinv6") - np.linalg.norm(e1) / speed) <= remainder / speed
    # m: rho ~ 1e2, the J_w rows win; only n in null(J_w) moves freely, so the foot keeps the part of v along
    # J_v n, to a relative (|J_v| / sigma_min+(J_w))^2
    Jm = hu.jacobian(Q0, leg_m)
    n = np.linalg.svd(Jm[3:])[2][-1]
    u, v_m = Jm[:3] @ n, v_mm * hu.MM_TO_M
    limit = np.linalg.norm(v_m - u * (u @ v_m) / (u @ u)) / np.linalg.norm(v_m)
    small = (np.linalg.norm(Jm[:3], 2) / np.linalg.svd(Jm[3:], compute_uv=False)[1]) ** 2
    np.testing.assert_allclose(rel(leg_m, v_m, "pinv6"), limit, rtol=small)
    assert rel(hu.LEG, v_mm, "jv") < 1e-12 and rel(leg_m, v_m, "jv") < 1e-12   # jv: exact in any unit


def test_clik_feedback_holds_euler_drift_below_its_rate_over_the_gain(exact):
    h, K = 4e-3, 10.0
    closed = run("jv", "euler", h, gain=K)[0]
    # E_k+1 = (1 - K h) E_k + l_k with |l_k| <= (h^2 / 2) max|J_v q_ddot|: |E| <= (h / 2) max|J_v q_ddot| / K,
    # to the relative O(h w) of the next-order term
    assert closed <= h / 2 * np.abs(exact["Jv_qdd"]).max() / K * (1 + W * h)


# --------------------------------------------------------------------------------- singularities

def straighten(solver, n=200):
    """Foot driven from STANCE_FOOT straight away from joint 2 at 50 mm/s to exactly full reach."""
    joint2 = hu.frames(hu.ik(hu.STANCE_FOOT))[1, :3, 3]
    out = (hu.STANCE_FOOT - joint2) / np.linalg.norm(hu.STANCE_FOOT - joint2)
    t_end = (hu.reach_range()[1] - np.linalg.norm(hu.STANCE_FOOT - joint2)) / 50.0
    t = t_end * (1 - (1 - np.linspace(0, 1, n + 1)) ** 2)            # graded toward the singular end
    q = hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: 50.0 * out, t, solver=solver)
    return t, q, hu.joint_rates(q, np.broadcast_to(50.0 * out, q.shape), solver=solver), 50.0 * (t_end - t)


def test_dls_rates_are_bounded_and_finite_at_the_straight_knee():
    t, q, rates, _ = straighten("dls")
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(rates))
    lam = hu.dls_damping(q)
    assert lam[-1] > 0                                               # the damping is on at the end
    # |q_dot| <= |v| min(1 / (2 lam), 1 / sigma_min(J_v)), |v| = 50 mm/s, at every sample (plus rounding)
    s_min = np.linalg.svd(hu.jacobian(q)[:, :3, :], compute_uv=False)[:, -1]
    with np.errstate(divide="ignore"):
        bound = 50.0 * np.minimum(1 / (2 * lam), 1 / s_min)
    assert np.all(np.linalg.norm(rates, axis=1) <= bound * (1 + 1e-9))
    assert q[:, 2].min() > 0                                         # the knee never reaches q3 = 0


def test_jv_rates_grow_like_one_over_the_square_root_of_the_distance_to_full_reach():
    # near full stretch (a2 = a3 = a = 100 mm) the reach is 2a cos(q3 / 2) = 2a - delta, so q3 = 2 sqrt(delta / a),
    # q3_dot = -|v| / sqrt(a delta) and q2_dot = -q3_dot / 2 (the foot keeps its direction):
    # |q_dot| sqrt(delta) = |v| sqrt(5 / (4 a)), to a relative O(delta / a) <= 1 % for delta <= 1 mm
    for n in (100, 200):
        _, _, rates, delta = straighten("jv", n)
        near = (delta <= 1.0) & (delta > 0)                          # the last sample is the singular end itself
        np.testing.assert_allclose(np.linalg.norm(rates[near], axis=1) * np.sqrt(delta[near]),
                                   50.0 * math.sqrt(5 / (4 * hu.LEG.a[2])), rtol=0.01)


def test_dls_starting_exactly_at_the_straight_knee_is_finite_and_jv_refuses():
    v = np.array([-10.0, 0.0, -10.0])                                # mm/s: in and down
    a1, a2, a3 = hu.LEG.a
    # at q = 0, J_v has rows (0, 0, 0), (a1 + a2 + a3, 0, 0), (0, -(a2 + a3), -a3): nothing moves the foot in
    # (x0), and the z0 row r gives the foot r r^T / (|r|^2 + lam0^2) of v_z
    r2 = (a2 + a3) ** 2 + a3 ** 2
    y0 = hu.jacobian([0.0, 0.0, 0.0])[:3] @ hu.joint_rates([0.0, 0.0, 0.0], v, solver="dls")
    np.testing.assert_allclose(y0, [0.0, 0.0, v[2] * r2 / (r2 + LAM0 ** 2)], atol=1e-12)   # mm/s, rounding

    def end(n):
        t = np.linspace(0.0, 0.5, n)
        q = hu.resolved_rate([0.0, 0.0, 0.0], lambda s: v, t, solver="dls")
        return t, q, hu.fk(q)

    t, q, foot = end(51)
    assert np.all(np.isfinite(q)) and q[-1, 2] > 0                   # the down part bends the knee
    # the foot's velocity P v (0 <= P <= I) lies in the ball with diameter [0, v]; so does its average, and
    # the foot stays in the ball of diameter [start, start + v t]: it lags, never gets ahead (+ RK4's 1e-4 mm)
    start = hu.fk([0.0, 0.0, 0.0])
    assert np.all(np.linalg.norm(foot - (start + v * t[:, None] / 2), axis=1)
                  <= np.linalg.norm(v) * t / 2 + 1e-3)
    # and it does come in, by far more than RK4's error at 10 ms steps (16/15 of the change when halving them)
    rk4_error = 16 / 15 * np.abs(foot[-1] - end(101)[2][-1]).max()
    assert start[0] - foot[-1, 0] > 100 * rk4_error
    # straight in along the leg: J_v^T v = 0 exactly, so dls stays put (bounded, but stuck)
    v_in = np.array([-10.0, 0.0, 0.0])
    q = hu.resolved_rate([0.0, 0.0, 0.0], lambda s: v_in, t, solver="dls")
    assert np.all(q == 0.0)
    with pytest.raises(ValueError, match=r"^resolved_rate: at t = 0 s, joint_rates: the Jacobian is singular"):
        hu.resolved_rate([0.0, 0.0, 0.0], lambda s: v_in, t, solver="jv")
    with pytest.raises(ValueError, match="singular"):
        hu.joint_rates([0.0, 0.0, 0.0], v_in, solver="jv")


# -------------------------------------------------------------------------------- refusals

def test_unreachable_paths_raise_a_clear_error_at_the_first_sample_out_of_reach():
    t = np.linspace(0.0, 2.0, 101)
    # the foot moves along x0 at 50 mm/s from STANCE_FOOT (y = 0, so joint 2 stays at (a1, 0, 0)): it is out
    # of reach once (x - a1)^2 + z^2 > r_max^2; the error names the first sample after that
    x0, _, z0 = hu.STANCE_FOOT
    t_out = (hu.LEG.a[0] + math.sqrt(hu.reach_range()[1] ** 2 - z0 ** 2) - x0) / 50.0
    first_out = re.escape(f"{t[t > t_out][0]:.6g}")                    # 1.48 s: 1.464 s rounded up to the grid
    reach = r"is out of reach: p = \[.*\] mm is [0-9.]+ mm from joint 2, the leg reaches 0 to 200 mm"
    with pytest.raises(ValueError, match=rf"^resolved_rate: the integrated foot_velocity at t = {first_out} s {reach}"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: np.array([50.0, 0.0, 0.0]), t)
    with pytest.raises(ValueError, match=rf"^resolved_rate: foot_path at t = {first_out} s {reach}"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: np.array([50.0, 0.0, 0.0]), t, solver="dls", gain=1.0,
                         foot_path=lambda s: hu.STANCE_FOOT + np.stack([50.0 * s, 0 * s, 0 * s], axis=-1))


def test_a_joint_beyond_its_servo_limit_is_reported():
    r = np.hypot(*hu.STANCE_FOOT[:2])
    t = np.linspace(0.0, 3.0, 301)
    # the foot circles the hip at 1 rad/s from q1 = 0, so q1 = t passes pi/2 between two samples
    first = re.escape(f"{t[t > math.pi / 2][0]:.6g}")
    lo, hi = (re.escape(f"{x:.6g}") for x in hu.JOINT_LIMITS[0])
    with pytest.raises(ValueError, match=rf"^resolved_rate: joint 1 leaves its limit at t = {first} s: "
                                         rf"q1 = {first} rad, JOINT_LIMITS allow {lo} to {hi} rad"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: r * np.stack([-np.sin(s), np.cos(s), 0 * s], axis=-1), t)
    with pytest.raises(ValueError, match=r"^resolved_rate: joint 3 leaves its limit at the start \(q0\): q3 = -0\.5"):
        hu.resolved_rate([0.0, 0.0, -0.5], lambda s: np.zeros(3), [0.0, 1.0])


@pytest.mark.parametrize("kwargs, message", [
    (dict(q0=[0.0, np.nan, 1.0]), "q0 must be finite"),
    (dict(q0=[0.0, 1.0]), r"^resolved_rate: q0 must have shape \(3,\)"),
    (dict(q0=np.zeros((2, 3))), r"^resolved_rate: q0 must have shape \(3,\)"),
    (dict(t=[0.0, 0.2, 0.1]), r"^resolved_rate: t must be strictly increasing"),
    (dict(t=[0.0, np.nan]), r"^resolved_rate: t must be finite \(s\)"),
    (dict(t=[]), r"^resolved_rate: t must be a non-empty 1-D array"),
    (dict(solver="pinv"), "solver must be one of 'jv', 'pinv6', 'dls'"),
    (dict(integrator="rk45"), "integrator must be one of 'euler', 'rk4'"),
    (dict(gain=-1.0), r"^resolved_rate: gain \(1/s\) must be finite and >= 0"),
    (dict(gain=5.0), r"^resolved_rate: gain > 0 closes the loop .*: pass foot_path"),
    (dict(foot_velocity=lambda s: np.array([np.nan, 0.0, 0.0])),
     r"^resolved_rate: foot_velocity\(t\) must be finite"),
    (dict(foot_velocity=lambda s: np.zeros(2)), r"^resolved_rate: foot_velocity\(t\) must take an array of times"),
    # a callable written for one scalar time no longer works: it is told why
    (dict(foot_velocity=lambda s: np.array([math.cos(s), 0.0, 0.0])),
     r"must take an array of times \(N,\) s and return"),
    (dict(foot_velocity=np.zeros(3)), r"^resolved_rate: foot_velocity must be a callable"),
    (dict(gain=1.0, foot_path=lambda s: np.zeros((len(s), 2))), r"^resolved_rate: foot_path\(t\) must take an array"),
    (dict(table=hu.DHTable(a=(50, 100), alpha=(0, 0))), "3-joint DHTable"),
])
def test_bad_input_gets_a_clear_value_error(kwargs, message):
    args = dict(q0=hu.ik(hu.STANCE_FOOT), foot_velocity=lambda s: np.array([0.0, 10.0, 0.0]),
                t=np.linspace(0.0, 1.0, 11))
    args.update(kwargs)
    q0, v, t = args.pop("q0"), args.pop("foot_velocity"), args.pop("t")
    with pytest.raises(ValueError, match=message):
        hu.resolved_rate(q0, v, t, **args)


def test_a_single_time_returns_the_start():
    q = hu.resolved_rate(Q0, wanted_velocity, [0.5])
    assert q.shape == (1, 3) and np.array_equal(q[0], Q0)


# ------------------------------------------------------------------------------- the step

def test_step_path_is_continuous_periodic_and_on_the_ground_in_stance():
    length, height, period, duty = (hu.STEP[k] for k in ("step_length", "step_height", "period", "duty"))
    V, t_swing = length / (duty * period), (1 - duty) * period       # mm/s, s
    d = 1e-6                                                         # s
    for edge in (0.0, t_swing, period):                              # lift-off, touch-down, lift-off
        p, v = hu.step_path(edge + np.array([-1e-9 - d, -1e-9, 1e-9, 1e-9 + d]))
        np.testing.assert_allclose(p[1], p[2], atol=1e-6)            # 2e-9 s x |v| < 3e-7 mm
        np.testing.assert_allclose(v[1], v[2], atol=1e-5)            # 2e-9 s x |a| < 1e-5 mm/s
        # one-sided differences over 1e-6 s are off by d |jerk| / 2 < 0.02 mm/s^2 (|jerk| < 4e4 mm/s^3)
        jump = (v[3] - v[2]) / d - (v[1] - v[0]) / d
        assert abs(jump[1]) < 0.1                                    # the cycloid: continuous along the heading
        # the sin^2 lift: its acceleration steps by 2 pi^2 H / T_s^2
        assert abs(abs(jump[2]) - 2 * math.pi ** 2 * height / t_swing ** 2) < 0.1
    t = np.linspace(0.0, 1.0, 1001)
    p, v = hu.step_path(t)
    np.testing.assert_allclose(hu.step_path(t + 3 * period)[0], p, atol=1e-9)   # periodic
    np.testing.assert_allclose(hu.step_path(t, phase=0.5)[0], hu.step_path(t + 0.5)[0], atol=1e-9)
    stance = t >= t_swing
    np.testing.assert_allclose(p[stance, 2], hu.STANCE_FOOT[2], atol=1e-12)
    # stance: back along the default heading +y0 at V = step_length / (duty period), the stroke step_length
    np.testing.assert_allclose(v[stance], [[0.0, -V, 0.0]] * int(stance.sum()), atol=1e-9)
    np.testing.assert_allclose(hu.step_path(t_swing)[0] - hu.step_path(period)[0], [0.0, length, 0.0], atol=1e-9)
    # swing, over the ground (the hip moves at V): it never moves backward, and it is at rest at both ends
    ground = v[~stance, 1] + V
    assert ground.min() >= -1e-9 and abs(ground[0]) < 1e-9
    assert abs(p[:, 2].max() - (hu.STANCE_FOOT[2] + height)) < 1e-9
    # v is dp/dt: central differences with a 1e-6 s step (error ~ 1e-12 |p'''| plus rounding 1e-8)
    s = np.linspace(0.01, 0.99, 97)
    s = s[np.abs(s - 0.5) > 1e-3]                                    # not across the touch-down kink
    dp = (hu.step_path(s + 1e-6)[0] - hu.step_path(s - 1e-6)[0]) / 2e-6
    np.testing.assert_allclose(dp, hu.step_path(s)[1], atol=1e-5)


def test_step_path_heading_rotates_the_step_in_the_ground_plane():
    p0, _ = hu.step_path(0.0, heading=0.0)
    p1, _ = hu.step_path(0.5, heading=0.0)
    np.testing.assert_allclose(p1 - p0, [hu.STEP["step_length"], 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("kwargs, message", [
    (dict(duty=1.0), r"duty .* must be finite and >= 0.001, at most 0.999"),
    (dict(period=0.0), "period"),
    (dict(step_length=-1.0), "step_length"),
    (dict(center=[1.0, 2.0]), "center"),
    (dict(heading=np.nan), "heading"),
])
def test_step_path_bad_input(kwargs, message):
    with pytest.raises(ValueError, match=message):
        hu.step_path(0.0, **kwargs)
    with pytest.raises(ValueError, match="t must be finite"):
        hu.step_path([0.0, np.inf])


def test_leg_step_follows_its_path_and_the_closed_form_within_limits():
    t, q, p = hu.leg_step(periods=2)
    np.testing.assert_allclose(t, np.arange(2001) * 1e-3, rtol=0, atol=1e-12)   # 2 periods of 1 s at 1 ms
    assert np.abs(hu.fk(q) - p).max() < 1e-9                         # mm
    assert np.abs(q - hu.ik(p)).max() < 1e-9                         # rad
    assert np.all((q >= hu.JOINT_LIMITS[:, 0]) & (q <= hu.JOINT_LIMITS[:, 1]))


def test_leg_step_drives_any_step_of_step_path_to_rk4_accuracy():
    # another leg's step (heading 60 deg, half a cycle later) with another period: leg_step must pass every
    # keyword to both the velocity and the path, time the run by the path's period, start on ik(p(0)), and
    # be RK4: at 5 ms, 5^4 = 625 times its 1 ms error, up to the next-order term: E(h) = C h^4 (1 + a h)
    # gives 625 (1 + a (5 - 1) ms), with |a| <= 2 w_swing, w_swing = 2 pi / (swing time 0.4 s) the cycloid's
    path = dict(heading=math.radians(60), phase=0.5, period=0.8, step_length=40.0)
    errors = {}
    for dt in (1e-3, 5e-3):
        t, q, _ = hu.leg_step(periods=2, dt=dt, **path)
        np.testing.assert_allclose(t, np.arange(int(round(1.6 / dt)) + 1) * dt, rtol=0, atol=1e-12)
        expected = hu.step_path(t, **path)[0]                        # mm, independent of leg_step
        np.testing.assert_allclose(q[0], hu.ik(expected[0]), rtol=0, atol=1e-15)
        errors[dt] = np.abs(q - hu.ik(expected)).max()               # rad
    assert errors[1e-3] < 1e-9
    w_swing = 2 * math.pi / (0.5 * path["period"])
    assert abs(errors[5e-3] / errors[1e-3] / 5 ** 4 - 1) <= 2 * w_swing * 4e-3


def test_dls_damping_is_the_same_for_the_leg_in_either_convention_and_sign():
    """The damping reads the leg's lengths, not a convention's rows: the seed written in Craig's convention (its
    a_i one row later, the tibia as the tool) damps exactly as the standard table, at the straight knee, near it
    and away from it. Both tables give the same J_v to rounding (tests/test_kinematics.py), so lam agrees to
    rounding of w / w0 (1e-12 of lam0). Seen to fail: with table.a unpacked as (a1, a2, a3), the modified table's
    w0 came out 0.3 of the standard's and lam differed by up to 4.5 mm."""
    modified = hu.DHTable(a=(0.0, 50.0, 100.0), alpha=(0.0, -math.pi / 2, 0.0), convention="modified",
                          tool=(100.0, 0.0))
    q = np.array([[0.0, 0.0, 0.0], [0.2, 0.3, 0.02], [0.1, -0.4, 0.3], [0.0, 0.0, math.pi / 2]])   # rad
    np.testing.assert_allclose(hu.dls_damping(q, table=modified), hu.dls_damping(q), rtol=0, atol=1e-11)


def test_leg_step_takes_the_legs_table_to_the_ik_start_and_to_the_loop():
    """leg_step(table=...) for another leg (tests/test_own_leg.py's: Craig's convention, d1, offsets, a signed
    tibia) follows its path through that leg's fk and starts on that leg's ik; RK4 at 1 ms is within 1e-9 of the
    closed form, as for the seed. With the knee's offset pi - 0.3 (not 0.3 - pi), hu.ik's q3 lies a whole turn
    below the servo window and leg_step turns it back: the same foot path, q3 larger by 2 pi - (2 pi - 0.6). Without a
    center it refuses (the default is the seed's neutral foot). Seen to fail: with table passed to ik only, the
    loop integrated the seed's Jacobian and the foot left the path by millimetres (or a joint its limit); without
    the whole-turn shift the knee variant stopped on "joint 3 leaves its limit at the start"; without the check
    leg_step(table=own) stepped around the seed's (150, 0, -100) mm."""
    own = hu.use_leg(OWN_LEG)
    a_std = (own.a[1], own.a[2], own.tool[0])                          # mm: Craig's rows, standard names
    reach = abs(a_std[1]) + abs(a_std[2])                             # mm, the leg's full reach from joint 2
    k = reach / (hu.LEG.a[1] + hu.LEG.a[2])                           # notebook 05's rule (section 2)
    center = np.array([abs(a_std[0]) + reach / 2, 0.0, own.d[0] - reach / 2])   # mm
    path = dict(center=center, step_length=k * hu.STEP["step_length"], step_height=k * hu.STEP["step_height"])
    t, q, p = hu.leg_step(table=own, **path)
    np.testing.assert_allclose(q[0], hu.ik(p[0], own), rtol=0, atol=1e-15)
    assert np.abs(hu.fk(q, own) - p).max() < 1e-9                     # mm
    assert np.abs(q - hu.ik(p, own)).max() < 1e-9                     # rad
    knee = hu.use_leg({**OWN_LEG, "offset": OWN_LEG["offset"][:2] + [math.pi - 0.3]})
    t_k, q_k, p_k = hu.leg_step(table=knee, **path)
    np.testing.assert_allclose(p_k, p, rtol=0, atol=1e-9)                       # the same foot path
    shift = 2 * math.pi - (knee.offset[2] - own.offset[2])           # rad: the same theta3, a turn up
    # both runs within 1e-9 rad of their closed forms, which differ by exactly the shift
    np.testing.assert_allclose(q_k - q, np.broadcast_to([0.0, 0.0, shift], q.shape), rtol=0, atol=2e-9)
    assert np.all((q_k >= hu.JOINT_LIMITS[:, 0]) & (q_k <= hu.JOINT_LIMITS[:, 1]))
    with pytest.raises(ValueError, match=r"^leg_step: a table other than LEG needs center="):
        hu.leg_step(table=own, step_length=10.0)
