"""Notebook 09's whole-robot physics: the two engines agree, the force split is physical, the simulator is valid.

The model builders, the force split and the simulation are lesson code: they live in notebook 09's cells (tagged
"definitions"), where the student reads them, and these tests load exactly those cells, so what is tested is what
the notebook teaches (no copy in the helper, which is over its line budget).
"""

import math
import pathlib

import numpy as np
import pytest

import hexleg_utils as hu
from notebook_definitions import definitions

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "notebooks" / "09-hexapod-physics.ipynb"


@pytest.fixture(scope="module")
def nb():
    """Notebook 09's definition cells run in one namespace, with the robot built: model, data, feet, mj, MASS."""
    ns = definitions(NOTEBOOK, "hexapod_model", "hexapod_mjcf", "mujoco", "pin")
    ns["model"], ns["feet"] = ns["hexapod_model"]()
    ns["data"] = ns["model"].createData()
    ns["mj"] = ns["mujoco"].MjModel.from_xml_string(ns["hexapod_mjcf"](ns["model"], ns["feet"]))
    ns["MASS"] = ns["pin"].computeTotalMass(ns["model"])
    ns["q_neutral"] = np.tile(hu.ik(hu.STANCE_FOOT), 6)
    return ns


@pytest.fixture(scope="module")
def plan(nb):
    """One cycle of the seed's gait as Pinocchio states (q, v, a) and its stance flags."""
    gait = hu.tripod_gait(cycles=1)
    return (*nb["planned_motion"](gait), np.asarray(gait.stance))


@pytest.fixture(scope="module")
def two_cycles(nb):
    """The servo-driven walk over two cycles at the seed's step, MuJoCo at 1 ms."""
    return nb["walk"](cycles=2)


def test_engines_agree_on_the_whole_body_mass_matrix_and_bias_forces_at_random_states(nb):
    """Pinocchio's crba / rnea(q, v, 0) against MuJoCo's mj_fullM / qfrc_bias brought to Pinocchio's coordinates.
    Tolerance 1e-12 of the largest entry: each entry sums at most 19 bodies' products of ~10 rounded factors,
    19 * 10 * eps = 4e-14 per engine (notebook 09, section 1). Seen to fail: with the T-dot v term dropped from
    the bias (off by 300 %), and with the body's inertia written to the MJCF as 1.01 times Pinocchio's."""
    rng = np.random.default_rng(9)
    md = nb["mujoco"].MjData(nb["mj"])
    for _ in range(100):
        quat = rng.normal(size=4)
        q = np.r_[rng.uniform(-0.5, 0.5, 3), quat / np.linalg.norm(quat), rng.uniform(-np.pi, np.pi, 18)]
        v = rng.uniform(-5.0, 5.0, 24)
        (M_mj, b_mj), (M_pin, b_pin) = nb["both_engines"](q, v, md)
        assert np.abs(M_mj - M_pin).max() < 1e-12 * np.abs(M_pin).max()
        assert np.abs(b_mj - b_pin).max() < 1e-12 * np.abs(b_pin).max()


def check_split(nb, q, v, a, st, f, tau, mu):
    """The equations of motion, unilaterality and the cone, with the tolerances derived in notebook 09: the base
    rows within EPS_N (ProxQP's stopping test bounds |A f - b|_inf) plus 64 eps of |rnea| <= 30 N; the joint rows,
    which hold by the definition of tau, within 1e-12 N m (crba + nonLinearEffects against rnea); each pyramid row
    within EPS_N, so the true cone within sqrt(2) EPS_N."""
    pin, model, data, eps = nb["pin"], nb["model"], nb["data"], nb["EPS_N"]
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    gap = M @ a + pin.nonLinearEffects(model, data, q, v) - np.r_[np.zeros(6), tau] - np.einsum(
        "cji,cj->i", nb["contact_jacobians"](q), f)
    assert np.abs(gap[:6]).max() < eps + 64 * np.finfo(float).eps * 30.0
    assert np.abs(gap[6:]).max() < 1e-12
    assert np.all(f[~st] == 0) and np.all(f[st] @ nb["pyramid"](mu).T <= eps)
    assert np.all(np.hypot(f[st, 0], f[st, 1]) <= mu * f[st, 2] + math.sqrt(2) * eps)


MU_LOW = 0.018


@pytest.mark.parametrize("minimise", ["force", "torque"])
@pytest.mark.parametrize("period", [1.0, 0.4])
def test_force_split_satisfies_the_equations_of_motion_the_cone_and_unilaterality(nb, period, minimise):
    """Over one cycle of the gait, both splits (least-norm forces, least joint torques). Seen to fail: with the
    pyramid's rows dropped from the QP and mu = 0.005 in the check (the cone is violated), and with the joint
    torques returned without the contact forces' part (the joint rows miss by ~1 N m)."""
    gait = hu.tripod_gait(period=period, cycles=1, rate_hz=100 / period)
    q_, v_, a_ = nb["planned_motion"](gait)
    for k in range(len(gait.t)):
        st = np.asarray(gait.stance[k])
        f, tau = nb["force_split"](q_[k], v_[k], a_[k], st, minimise=minimise)
        check_split(nb, q_[k], v_[k], a_[k], st, f, tau, nb["MU"])


def test_the_friction_pyramid_binds_when_mu_is_just_above_the_least_feasible(nb, plan):
    """At mu = 0.018, between the 0.0172 the plan needs (notebook 09, exercise 2) and the 0.0188 at which the
    unconstrained least-norm split's largest tangential component (0.0133 f_z) fits the half-width, the split
    still exists, keeps
    to the pyramid, and on some foot carrying more than 1 N a tangential component sits on the half-width
    mu / sqrt(2) (within 1e-6 N), measured against that half-width directly: the friction constraint is active.
    Seen to fail: with pyramid()'s half-width set to mu (no component is then tight)."""
    q_, v_, a_, stance = plan
    tight = -np.inf
    for k in range(len(q_)):
        f, tau = nb["force_split"](q_[k], v_[k], a_[k], stance[k], mu=MU_LOW)
        check_split(nb, q_[k], v_[k], a_[k], stance[k], f, tau, MU_LOW)
        loaded = f[:, 2] > 1.0                        # N: a foot with f_z ~ 0 is "tight" trivially
        tight = max(tight, (np.abs(f[loaded, :2]).max(axis=1) - MU_LOW / math.sqrt(2) * f[loaded, 2]).max())
    assert abs(tight) < 1e-6            # on the half-width: not inside it, and not beyond it


def test_the_zmp_is_the_centre_of_pressure_of_either_split(nb, plan):
    """The ZMP (from the base rows only) equals the centre of pressure of the normal forces of any split that
    satisfies the base equations: least-norm and torque-minimising, at 1e-9 m (the split's EPS_N over f_z ~ 20 N
    is 5e-12 m, rounding far below). Seen to fail: with dz = q[2] (the pad radius left out) in zmp()."""
    q_, v_, a_, stance = plan
    for k in range(0, len(q_), 7):
        pts = hu.hexapod_feet(q_[k, :3][None] / hu.MM_TO_M, np.zeros((1, 3)),
                              q_[k, 7:].reshape(1, 6, 3))[0, :, :2] * hu.MM_TO_M
        for minimise in ("force", "torque"):
            f, _ = nb["force_split"](q_[k], v_[k], a_[k], stance[k], minimise=minimise)
            cop = f[:, 2] @ pts / f[:, 2].sum()
            np.testing.assert_allclose(cop, nb["zmp"](q_[k], v_[k], a_[k]), rtol=0, atol=1e-9)


def test_the_contact_jacobian_is_the_velocity_of_the_pads_lowest_material_point(nb):
    """J_c v against central differences of the material point that sits FOOT_R below the foot point at q (it
    turns with the tibia): h = 1e-6, truncation h^2 |c'''| ~ 1e-12 m/s, rounding eps |c| / h ~ 1e-10 m/s; asserted
    at 1e-8 m/s for |v| ~ 1. Seen to fail: with the sign of the EZ term flipped in contact_jacobians."""
    pin, model, data, feet = nb["pin"], nb["model"], nb["data"], nb["feet"]
    rng = np.random.default_rng(11)
    quat = rng.normal(size=4)
    q = np.r_[0.01, -0.02, 0.1, quat / np.linalg.norm(quat), rng.uniform(-1.0, 1.0, 18)]
    v, h = rng.uniform(-1.0, 1.0, 24), 1e-6
    pin.framesForwardKinematics(model, data, q)
    offset = [data.oMf[f].rotation.T @ np.array([0.0, 0.0, -nb["FOOT_R"]]) for f in feet]   # tibia frame

    def points(qq):
        pin.framesForwardKinematics(model, data, qq)
        return np.array([data.oMf[f].act(o) for f, o in zip(feet, offset)])

    fd = (points(pin.integrate(model, q, h * v)) - points(pin.integrate(model, q, -h * v))) / (2 * h)
    np.testing.assert_allclose(nb["contact_jacobians"](q) @ v, fd, rtol=0, atol=1e-8)


def test_force_split_tells_no_split_from_a_solver_that_stopped(nb, plan, monkeypatch):
    """mu = 0: ProxQP proves infeasibility (the plan needs friction): ValueError saying no ground forces exist.
    ProxQP limited to one iteration: RuntimeError naming the status, not a claim that no split exists."""
    q_, v_, a_, stance = plan
    with pytest.raises(ValueError, match="no ground forces exist"):
        nb["force_split"](q_[0], v_[0], a_[0], stance[0], mu=0.0)
    dense, real = nb["proxsuite"].proxqp.dense, nb["proxsuite"].proxqp.dense.QP

    def one_iteration(*args):
        qp = real(*args)
        qp.settings.max_iter = 1
        return qp

    monkeypatch.setattr(dense, "QP", one_iteration)
    with pytest.raises(RuntimeError, match="stopped without a solution"):
        nb["force_split"](q_[0], v_[0], a_[0], stance[0])


def test_servo_share_is_one_exactly_on_the_servo_envelope(nb):
    """u <= 1 exactly when hu.servo_limits lets the torque through, for speeds within the no-load speed (beyond
    it the share counts the speed, the envelope nothing): driving and braking, 10^4 random (tau, qd). And the
    two corners: half stall torque at half no-load speed is u = 1 driving, 0.5 braking. Seen to fail: with the
    driving and braking branches swapped."""
    rng = np.random.default_rng(12)
    tau = rng.uniform(-1.2, 1.2, 10**4) * hu.SERVO_TORQUE_NM
    qd = rng.uniform(-1.0, 1.0, 10**4) * hu.SERVO_SPEED_RAD_S
    lo, hi = hu.servo_limits(qd)
    u = nb["servo_share"](tau, qd)
    far = np.abs(u - 1) > 1e-12                                     # off the boundary, where rounding decides
    assert np.array_equal((u <= 1)[far], ((lo <= tau) & (tau <= hi))[far])
    half = np.array([0.5 * hu.SERVO_TORQUE_NM])
    np.testing.assert_allclose(nb["servo_share"](half, half / hu.SERVO_TORQUE_NM * hu.SERVO_SPEED_RAD_S), 1.0)
    np.testing.assert_allclose(nb["servo_share"](half, -half / hu.SERVO_TORQUE_NM * hu.SERVO_SPEED_RAD_S), 0.5)


def test_contact_slips_integrates_the_pad_speed_over_each_contact(nb):
    """A synthetic record: pad 1 loaded for ticks 100-199 sliding at (3, 4) mm/s, then again for 300-349 back
    and forth: the net slip of the first contact is 5 mm/s x 0.1 s = 0.5 mm, its path too; the second ends
    where it began (net 0) after a 0.1 mm path. Seen to fail: with the 1 ms tick dropped from the integral."""
    t = np.arange(1000) * 1e-3
    rec = {"t": t, "fz": np.zeros((1000, 6)), "slip": np.zeros((1000, 6, 2))}
    rec["fz"][100:200, 0] = rec["fz"][300:350, 0] = 1.0
    rec["slip"][100:200, 0] = [3e-3, 4e-3]                                             # m/s
    rec["slip"][300:325, 0], rec["slip"][325:350, 0] = [2e-3, 0.0], [-2e-3, 0.0]
    net, path = nb["contact_slips"](rec, 0.0)
    np.testing.assert_allclose(net, [0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(path, [0.5, 0.1], atol=1e-12)


def test_the_standing_robot_stays_put(nb):
    """Six feet down at the neutral stance, servos holding: between 1 s and 2 s the body moves less than 1 um and
    turns less than 1 urad, a thousandth of the mm and mrad the walk is measured in. Seen to fail: with the servo
    torques halved and then switched off at 1.2 s (the robot sinks). Not on a frictionless floor: the symmetric
    stance needs no friction (the slope test below is the friction test)."""
    rec = nb["walk"](cycles=2, q_hold=nb["q_neutral"])
    late = rec["t"] >= 1.0
    moved = np.abs(rec["qpos"][late, :3] - rec["qpos"][late][0, :3]).max()
    turned = np.abs(nb["rpy_of"](rec["qpos"][late]) - nb["rpy_of"](rec["qpos"][late][0])).max()
    assert moved < 1e-6 and turned < 1e-6
    assert np.all(rec["fz"][late] > 0)


def test_a_pad_inside_the_cone_sticks_and_outside_it_slides(nb):
    """The standing robot on a slope: at tan(theta) = mu / 2 it creeps less than 1 um in a second (the flat
    floor's bound) with every pad inside the cone; at tan(theta) = 1.2 mu no standing solution exists (the feet
    together need tan(theta) > mu), and it slides more than 10 mm; with MuJoCo's default contact (pyramidal cone,
    impratio 1, no no-slip pass, 20 ms) it slides more than 10 mm at mu / 2 too. Seen to fail: with the elliptic
    cone, impratio and no-slip pass taken out of hexapod_mjcf."""
    creep_in, use_in = nb["on_slope"](nb["MU"] / 2)
    creep_out, _ = nb["on_slope"](1.2 * nb["MU"])
    assert creep_in < 1e-6 and use_in < nb["MU"] and creep_out > 10e-3
    assert nb["on_slope"](nb["MU"] / 2, default=True)[0] > 10e-3      # MuJoCo's default contact creeps


def test_the_pads_normal_forces_add_up_to_the_weight_and_the_momentum_change(nb, two_cycles):
    """Over n ticks, mean(sum f_z) = m g + m (v_z(n) - v_z(0)) / (n dt), the CoM's vertical speed at the start of
    each tick (MuJoCo's Euler step applies each tick's forces for one tick). Tolerance 1e-5 N: one missed 1 N
    contact tick moves the mean over 2000 ticks by 5e-4 N. Seen to fail: with vz the body's vertical speed
    instead of the robot's centre of mass's (the legs' momentum left out)."""
    rec, n = two_cycles, len(two_cycles["t"]) - 1
    impulse = nb["MASS"] * (rec["vz"][n] - rec["vz"][0]) / (n * 1e-3)
    assert abs(rec["fz"].sum(axis=1)[:n].mean() - nb["MASS"] * nb["G"] - impulse) < 1e-5


def test_the_wobble_is_within_the_noise_floor_on_halving_the_time_step_and_the_contact_time(nb, two_cycles):
    """Roll, pitch, yaw and height excursions over the second cycle. MuJoCo at 1 ms against 0.5 ms (the servo
    loop at 1 kHz in both): within the 5 % noise floor notebook 09 states (the changes do not shrink on halving,
    so it is a floor, not a convergence order); the contact time constant halved to 2.5 ms: within the 10 %
    notebook 09's verdict carries. Seen to fail: with MuJoCo's step at 10 ms against 5 ms (the servo loop held at
    the step's rate), where the robot collapses onto its pads; and with MuJoCo's default contact time constant
    (20 ms) against 10 ms (roll off by 30 %)."""
    w1 = nb["wobble"](two_cycles, 1.0)
    w2 = nb["wobble"](nb["walk"](cycles=2, substeps=2), 1.0)
    stiff = nb["mujoco"].MjModel.from_xml_string(nb["hexapod_mjcf"](nb["model"], nb["feet"],
                                                                    contact_s=nb["CONTACT_S"] / 2))
    w_stiff = nb["wobble"](nb["walk"](cycles=2, sim=stiff), 1.0)
    assert np.all(np.abs(w1 - w2) < 0.05 * w2)
    assert np.all(np.abs(w_stiff - w1) < 0.10 * w1)


@pytest.mark.parametrize("call, message", [
    (lambda nb: hu.tripod_gait(period=0.0), "period"),
    (lambda nb: hu.tripod_gait(step_length=400.0), "out of reach"),
    (lambda nb: nb["walk"](period=-1.0, cycles=1), "period"),
    (lambda nb: nb["walk"](cycles=0), "walk: cycles must be a whole number >= 1"),
    (lambda nb: nb["walk"](cycles=2.5), "walk: cycles must be a whole number >= 1"),
    (lambda nb: nb["force_split"](*(x[0] for x in nb["planned_motion"](hu.tripod_gait(cycles=1))),
                                  np.asarray(hu.tripod_gait(cycles=1).stance[0]), minimise="power"),
     "minimise must be 'force' or 'torque'"),
])
def test_bad_gait_parameters_get_a_clear_error(nb, call, message):
    with pytest.raises(ValueError, match=message):
        call(nb)


def test_exported_physics_scene_draws_the_robot_and_plays_with_no_network(browser, empty_scene):
    """build/hexapod-physics.html (notebook 09, run first if stale): the robot drawn, the animation advancing, no
    network request. The threshold is notebook 07's for its hexapod at a similar distance (500 leg-coloured
    pixels at 640 x 400; test_browser.SCENES), the empty scene under 200."""
    from browser_support import changed_fraction, leg_coloured, play_scene
    from notebook_exports import exported_scene
    first, later, seen = play_scene(browser, exported_scene("hexapod-physics.html"), drawn=500, moved=0.002,
                                    name="hexapod-physics")
    assert seen.errors == [] and seen.outside("file://", "data:", "blob:") == []
    assert leg_coloured(empty_scene) < 200 and leg_coloured(first) > 500
    assert changed_fraction(first, empty_scene) > 0.10 and changed_fraction(first, later) > 0.002
