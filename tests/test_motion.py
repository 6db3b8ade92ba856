"""Tests of the helper's motion section: resolved-rate solvers and integrators, DLS, the step path.

Ground truth is independent of the loop under test: the closed-form ``hu.ik`` of the wanted path,
NumPy's ``np.linalg.pinv`` for the seed's block, and finite differences for velocities.
Coarse time steps (4 and 8 ms) keep the runs short; the bounds below say why they hold at those steps.
"""

import math
import re

import numpy as np
import pytest

import hexleg_utils as hu

# The seed's experiment as notebook 05 sets it up: start pose with the coxa turned (all joints move),
# foot along x0 as x0 + A sin(2 pi f t), A = 30 mm, f = 0.5 Hz, one period.
Q0 = np.radians([30.0, 15.0, 90.0])
P0 = hu.fk(Q0)
A, W, T = 30.0, math.pi, 2.0


def wanted_velocity(s):
    return np.array([A * W * math.cos(W * s), 0.0, 0.0])


def wanted_path(s):
    return P0 + np.array([A * math.sin(W * s), 0.0, 0.0])


def run(solver, integrator, h, gain=0.0):
    """Largest foot-position error (mm), foot-velocity error (mm/s) and joint error against ik (rad)."""
    t = np.arange(0.0, T + h / 2, h)
    q = hu.resolved_rate(Q0, wanted_velocity, t, solver=solver, integrator=integrator,
                         gain=gain, foot_path=wanted_path)
    p_d = P0 + np.stack([A * np.sin(W * t), 0 * t, 0 * t], axis=-1)
    v_d = np.stack([A * W * np.cos(W * t), 0 * t, 0 * t], axis=-1)
    command = v_d + gain * (p_d - hu.fk(q))
    v_foot = np.einsum("kij,kj->ki", hu.jacobian(q)[:, :3, :], hu.joint_rates(q, command, solver=solver))
    return (np.abs(hu.fk(q) - p_d).max(), np.abs(v_foot - v_d).max(), np.abs(q - hu.ik(p_d)).max())


@pytest.fixture(scope="module")
def seed_runs():
    return {(s, i, h): run(s, i, h) for s in ("jv", "pinv6", "dls") for i in ("euler", "rk4") for h in (4e-3, 8e-3)}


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
    # one Euler step (q1 - q0) / h is the loop's own rate; compare it with the vectorised joint_rates,
    # at a comfortable and at a damped (nearly straight-knee) configuration
    for q0 in (Q0, np.array([0.2, 0.3, 0.02])):
        v = np.array([12.0, -7.0, 5.0])
        h = 1e-3
        q = hu.resolved_rate(q0, lambda s: v, [0.0, h], solver=solver, integrator="euler")
        np.testing.assert_allclose((q[1] - q[0]) / h, hu.joint_rates(q0, v, solver=solver), rtol=1e-9, atol=1e-9)


def test_dls_damping_follows_the_nakamura_hanafusa_rule():
    w0 = 0.1 * 100 * 100 * 250                                         # mm^3, 0.1 a2 a3 (a1 + a2 + a3)
    q = np.array([[0.0, 0.0, q3] for q3 in np.linspace(0.0, 0.3, 61)])
    w = np.abs(np.linalg.det(hu.jacobian(q)[:, :3, :]))
    expected = np.where(w < w0, 10.0 * (1 - w / w0), 0.0)
    np.testing.assert_allclose(hu.dls_damping(q), expected, atol=1e-12)
    assert hu.dls_damping([0, 0, 0]) == 10.0 and hu.dls_damping(hu.ik(hu.STANCE_FOOT)) == 0.0


# ------------------------------------------------------------ error bounds on the seed's sinusoid

@pytest.mark.parametrize("solver", ["jv", "dls"])
def test_rk4_with_jv_or_dls_stays_within_1e_9_mm_and_agrees_with_ik(seed_runs, solver):
    pos, vel, joints = seed_runs[solver, "rk4", 4e-3]
    assert pos < 1e-9                  # mm: the course's target; RK4's O(h^4) error is 4e-10 mm at h = 4 ms
    assert vel < 1e-9                  # mm/s: J_v q_dot = v is solved exactly (rounding only)
    assert joints < 1e-10              # rad, against the closed-form ik on the start's branch
    pos8 = seed_runs[solver, "rk4", 8e-3][0]
    assert 12 < pos8 / pos < 20        # fourth order: doubling h multiplies the error by about 2^4 = 16


@pytest.mark.parametrize("solver", ["jv", "dls"])
def test_euler_drift_is_first_order_in_the_step(seed_runs, solver):
    pos4, vel4, _ = seed_runs[solver, "euler", 4e-3]
    pos8 = seed_runs[solver, "euler", 8e-3][0]
    assert 0.2 < pos4 < 0.6            # mm: C h with C ~ 100 mm/s for this motion (a visible drift)
    assert 1.9 < pos8 / pos4 < 2.1     # first order: doubling h doubles the drift
    assert vel4 < 1e-9                 # Euler asks for exactly v at every step: the error is drift only


def test_pinv6_velocity_error_is_the_blocks_not_the_integrators(seed_runs):
    vel = {(i, h): seed_runs["pinv6", i, h][1] for i in ("euler", "rk4") for h in (4e-3, 8e-3)}
    assert all(1e-3 < v < 2e-2 for v in vel.values())   # mm/s: least squares against omega = 0, ~1e-4 of |v|
    # independent of the integrator and of h: within 0.2 % of each other
    assert max(vel.values()) / min(vel.values()) < 1.002
    pos_rk4 = seed_runs["pinv6", "rk4", 4e-3][0]
    assert 1e-3 < pos_rk4 < 5e-3       # mm: the velocity error integrated over the run
    # with Euler the integrator's drift dominates: within 1 % of jv + Euler
    np.testing.assert_allclose(seed_runs["pinv6", "euler", 4e-3][0], seed_runs["jv", "euler", 4e-3][0], rtol=0.01)


def test_pinv6_error_depends_on_the_length_unit_but_jv_does_not():
    leg_m = hu.DHTable(a=tuple(a * hu.MM_TO_M for a in hu.LEG.a), alpha=hu.LEG.alpha)
    v_mm = wanted_velocity(0.0)

    def rel(table, v, solver):
        qd = hu.joint_rates(Q0, v, solver=solver, table=table)
        return np.linalg.norm(hu.jacobian(Q0, table)[:3] @ qd - v) / np.linalg.norm(v)

    assert rel(hu.LEG, v_mm, "pinv6") < 1e-3 and rel(leg_m, v_mm * hu.MM_TO_M, "pinv6") > 0.5
    assert rel(hu.LEG, v_mm, "jv") < 1e-12 and rel(leg_m, v_mm * hu.MM_TO_M, "jv") < 1e-12


def test_clik_feedback_cuts_euler_drift(seed_runs):
    open_loop = seed_runs["jv", "euler", 4e-3][0]
    closed = run("jv", "euler", 4e-3, gain=10.0)[0]
    assert closed < open_loop / 5      # e' = -K e bounds the drift at about (drift rate) / K


# --------------------------------------------------------------------------------- singularities

def straighten(solver, n=200):
    """Foot driven from STANCE_FOOT straight away from joint 2 at 50 mm/s to exactly full reach."""
    joint2 = hu.frames(hu.ik(hu.STANCE_FOOT))[1, :3, 3]
    out = (hu.STANCE_FOOT - joint2) / np.linalg.norm(hu.STANCE_FOOT - joint2)
    t_end = (hu.reach_range()[1] - np.linalg.norm(hu.STANCE_FOOT - joint2)) / 50.0
    t = t_end * (1 - (1 - np.linspace(0, 1, n + 1)) ** 2)            # graded toward the singular end
    q = hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: 50.0 * out, t, solver=solver)
    return t, q, hu.joint_rates(q, np.broadcast_to(50.0 * out, q.shape), solver=solver)


def test_dls_rates_are_bounded_and_finite_at_the_straight_knee():
    t, q, rates = straighten("dls")
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(rates))
    lam = hu.dls_damping(q)
    damped = lam > 0
    assert damped[-1]                                                # the damping is on at the end
    # the DLS bound |q_dot| <= |v| / (2 lam), |v| = 50 mm/s (plus rounding)
    assert np.all(np.linalg.norm(rates[damped], axis=1) <= 50.0 / (2 * lam[damped]) + 1e-9)
    assert np.abs(rates).max() < 10.0
    assert q[:, 2].min() > 0.05                                      # the knee never reaches q3 = 0


def test_jv_rates_grow_without_bound_toward_the_straight_knee():
    peaks = [np.abs(straighten("jv", n)[2]).max() for n in (100, 200)]
    assert peaks[0] > 100 and peaks[1] > 1.8 * peaks[0]             # finer grid, closer, larger: no bound


def test_dls_starting_exactly_at_the_straight_knee_is_finite_and_jv_refuses():
    t = np.linspace(0.0, 0.5, 51)
    # in and down: the downward part is reachable by J_v, bends the knee, and the foot then comes in
    v = np.array([-10.0, 0.0, -10.0])
    q = hu.resolved_rate([0.0, 0.0, 0.0], lambda s: v, t, solver="dls")
    assert np.all(np.isfinite(q)) and q[-1, 2] > 0.01
    foot = hu.fk(q[-1])                                              # wanted: (245, 0, -5) mm
    assert abs(foot[2] + 5.0) < 0.1                                  # down: tracked
    assert 245.0 < foot[0] < 249.9                                   # in: started, lagging (the damping's price)
    # straight in along the leg: J_v^T v = 0 exactly, so dls stays put (bounded, but stuck)
    v_in = np.array([-10.0, 0.0, 0.0])
    q = hu.resolved_rate([0.0, 0.0, 0.0], lambda s: v_in, t, solver="dls")
    assert np.all(q == 0.0)
    with pytest.raises(ValueError, match="singular"):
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
    with pytest.raises(ValueError, match=rf"foot_velocity leaves the workspace at t = {first_out} s"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: np.array([50.0, 0.0, 0.0]), t)
    with pytest.raises(ValueError, match=rf"foot_path leaves the workspace at t = {first_out} s"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: np.array([50.0, 0.0, 0.0]), t, solver="dls",
                         gain=1.0, foot_path=lambda s: hu.STANCE_FOOT + np.array([50.0 * s, 0.0, 0.0]))


def test_a_joint_beyond_its_servo_limit_is_reported():
    r = np.hypot(*hu.STANCE_FOOT[:2])
    lo, hi = (re.escape(f"{x:.6g}") for x in hu.JOINT_LIMITS[0])
    with pytest.raises(ValueError, match=rf"joint 1 leaves its limit .* allow {lo} to {hi} rad"):
        hu.resolved_rate(hu.ik(hu.STANCE_FOOT), lambda s: r * np.array([-np.sin(s), np.cos(s), 0.0]),
                         np.linspace(0.0, 3.0, 301))
    with pytest.raises(ValueError, match="q0: joint 3 leaves its limit"):
        hu.resolved_rate([0.0, 0.0, -0.5], lambda s: np.zeros(3), [0.0, 1.0])


@pytest.mark.parametrize("kwargs, message", [
    (dict(q0=[0.0, np.nan, 1.0]), "q must be finite"),
    (dict(q0=[0.0, 1.0]), r"shape \(\.\.\., 3\)"),
    (dict(t=[0.0, 0.2, 0.1]), "strictly increasing"),
    (dict(t=[0.0, np.nan]), "t must be finite"),
    (dict(t=[]), "non-empty"),
    (dict(solver="pinv"), "solver must be one of 'jv', 'pinv6', 'dls'"),
    (dict(integrator="rk45"), "integrator must be one of 'euler', 'rk4'"),
    (dict(gain=-1.0), "gain must be finite and >= 0"),
    (dict(gain=5.0), "pass foot_path"),
    (dict(foot_velocity=lambda s: np.array([np.nan, 0.0, 0.0])), r"foot_velocity\(0\.0\) must return a finite"),
    (dict(foot_velocity=lambda s: np.zeros(2)), r"shape \(3,\)"),
    (dict(foot_velocity=np.zeros(3)), "must be a callable"),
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
    period, duty, length, height = 1.0, 0.5, 60.0, 30.0                 # step_path's defaults
    for edge in (0.0, 0.5, 1.0):                                     # lift-off, touch-down, lift-off
        (p_a, p_b), (v_a, v_b) = hu.step_path(np.array([edge - 1e-9, edge + 1e-9]))
        np.testing.assert_allclose(p_a, p_b, atol=1e-6)              # 2e-9 s x |v| < 3e-7 mm
        np.testing.assert_allclose(v_a, v_b, atol=1e-5)              # 2e-9 s x |a| < 1e-5 mm/s
    t = np.linspace(0.0, 1.0, 1001)
    p, v = hu.step_path(t)
    np.testing.assert_allclose(hu.step_path(t + 3 * period)[0], p, atol=1e-9)   # periodic
    np.testing.assert_allclose(hu.step_path(t, phase=0.5)[0], hu.step_path(t + 0.5)[0], atol=1e-9)
    stance = t >= (1 - duty) * period
    np.testing.assert_allclose(p[stance, 2], hu.STANCE_FOOT[2], atol=1e-12)
    # stance: back along the default heading +y0 at step_length / (duty period)
    np.testing.assert_allclose(v[stance], [[0.0, -length / (duty * period), 0.0]] * int(stance.sum()), atol=1e-9)
    assert abs(p[:, 2].max() - (hu.STANCE_FOOT[2] + height)) < 1e-9
    # v is dp/dt: central differences with a 1e-6 s step (error ~ 1e-12 |p'''| plus rounding 1e-8)
    s = np.linspace(0.01, 0.99, 97)
    s = s[np.abs(s - 0.5) > 1e-3]                                    # not across the touch-down kink
    dp = (hu.step_path(s + 1e-6)[0] - hu.step_path(s - 1e-6)[0]) / 2e-6
    np.testing.assert_allclose(dp, hu.step_path(s)[1], atol=1e-5)


def test_step_path_heading_rotates_the_step_in_the_ground_plane():
    p0, _ = hu.step_path(0.0, heading=0.0)
    p1, _ = hu.step_path(0.5, heading=0.0)
    np.testing.assert_allclose(p1 - p0, [60.0, 0.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("kwargs, message", [
    (dict(duty=1.0), r"duty .* must be in \(0, 1\)"),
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
    assert t.shape == (2001,) and q.shape == (2001, 3) and p.shape == (2001, 3)
    assert np.abs(hu.fk(q) - p).max() < 1e-9                         # mm
    assert np.abs(q - hu.ik(p)).max() < 1e-9                         # rad
    assert np.all((q >= hu.JOINT_LIMITS[:, 0]) & (q <= hu.JOINT_LIMITS[:, 1]))
    # the same loop driven directly, without leg_step's tabulation, at 5 ms
    t5 = np.arange(0.0, 1.0 + 2.5e-3, 5e-3)
    q5 = hu.resolved_rate(hu.ik(hu.step_path(0.0)[0]), lambda s: hu.step_path(s)[1], t5, gain=1.0,
                          foot_path=lambda s: hu.step_path(s)[0])
    np.testing.assert_allclose(q[::5][:len(t5)], q5, atol=1e-6)     # RK4 at 5 ms vs 1 ms: ~1e-7 rad apart


def test_leg_step_heading_for_another_leg():
    t, q, p = hu.leg_step(dt=5e-3, heading=math.radians(60), phase=0.5)
    np.testing.assert_allclose(p, hu.step_path(t, heading=math.radians(60), phase=0.5)[0])
    assert np.abs(hu.fk(q) - p).max() < 1e-6
