"""The hexapod section of hexleg_utils: layout, tripod gait and the measurements of notebook 07.

Tolerances: positions are a few hundred mm, computed through ik -> fk and 4x4 products, so float64
rounding leaves ~1e-13 mm; 1e-6 mm (the issue's slip bound) is far above rounding and far below any
real slip (a single resolved-rate Euler step at 100 Hz already slips ~1e-2 mm). Angles: 1e-9 rad.
"""

import math
import re

import numpy as np
import pytest

import hexleg_utils as hu

SLIP_MM = 1e-6
ANGLE_RAD = 1e-9
GAITS = [
    {},                                            # the default gait of notebook 07
    dict(step_length=40.0, step_height=15.0),
    dict(step_length=160.0, step_height=50.0),
    dict(step_length=120.0, step_height=20.0, body_height=80.0, speed=150.0, cycles=3),
]


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


@pytest.fixture(scope="module", params=range(len(GAITS)),
                ids=lambda i: ",".join(f"{k}={v:g}" for k, v in GAITS[i].items()) or "default")
def gait(request):
    kw = GAITS[request.param]
    return kw, hu.tripod_gait(**kw)


# ------------------------------------------------------------------ layout

def test_layout_legs_are_numbered_counter_clockwise_from_front_left():
    hips = np.array(hu.HEXAPOD_HIPS)
    angles = np.unwrap(np.arctan2(hips[:, 1], hips[:, 0]))
    assert np.all(np.diff(angles) > 0), "hip positions 1..6 must go counter-clockwise seen from above"
    assert hips[0, 0] > 0 and hips[0, 1] > 0, "leg 1 is front-left"
    # each leg points straight out of the body: its heading is the direction away from the body centre
    # within 90 deg, and left legs point left (+y_b), right legs right
    out = np.stack([np.cos(hips[:, 2]), np.sin(hips[:, 2])], axis=1)
    assert np.all(np.einsum("ij,ij->i", out, hips[:, :2]) > 0)
    assert np.all(np.sign(out[:, 1]) == np.sign(hips[:, 1]))
    L, W, _ = hu.HEXAPOD_BODY_MM
    assert np.all(np.abs(hips[:, 0]) <= L / 2) and np.all(np.abs(hips[:, 1]) <= W / 2), "hips on the body"


def test_mounts_place_frame0_at_the_hip_with_z0_up():
    M = hu.hexapod_mounts()
    hips = np.array(hu.HEXAPOD_HIPS)
    np.testing.assert_allclose(M[:, :2, 3], hips[:, :2], atol=1e-12)
    np.testing.assert_allclose(M[:, :3, 2], np.tile([0, 0, 1], (6, 1)), atol=1e-12)   # z0 = z_b
    for leg in range(6):
        np.testing.assert_allclose(M[leg, :3, :3], _rz(hips[leg, 2]), atol=1e-12)


@pytest.mark.parametrize("tripod", hu.HEXAPOD_TRIPODS)
def test_each_tripod_contains_the_body_centre(tripod):
    idx = [leg - 1 for leg in tripod]
    hips = np.array(hu.HEXAPOD_HIPS)[idx]
    hips3 = np.c_[hips[:, :2], np.zeros(3)][None]
    assert hu.support_margin(hips3, np.ones((1, 3), bool), [[0.0, 0.0]])[0] > 0   # triangle of the hips
    g = hu.tripod_gait(cycles=1)
    assert hu.support_margin(g.feet[:, idx], np.ones((len(g.t), 3), bool), g.body_xyz)[0] > 0


# ------------------------------------------------------------------ identities

def test_body_pose_is_rz_ry_rx(rng_seed):
    rng = np.random.default_rng(rng_seed)
    for rpy in rng.uniform(-math.pi, math.pi, (20, 3)):
        T = hu.body_pose([1.0, 2.0, 3.0], rpy)
        np.testing.assert_allclose(T[:3, :3], _rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0]), atol=1e-12)
        np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_feet_equal_body_pose_times_mount_times_fk(gait):
    _, g = gait
    T = hu.body_pose(g.body_xyz, g.body_rpy)
    for leg in range(6):
        foot_h = T @ g.mounts[leg] @ hu.frames(g.q[:, leg])[:, -1]      # (T, 4, 4): foot frame in world
        np.testing.assert_allclose(foot_h[:, :3, 3], g.feet[:, leg], atol=SLIP_MM)
        p = np.c_[hu.fk(g.q[:, leg]), np.ones(len(g.t))]
        np.testing.assert_allclose(np.einsum("tij,tj->ti", T @ g.mounts[leg], p)[:, :3], g.feet[:, leg],
                                   atol=SLIP_MM)


def test_fit_body_pose_recovers_a_known_tilted_pose(rng_seed):
    rng = np.random.default_rng(rng_seed)
    q = np.tile(hu.ik([150.0, 0.0, -100.0]), (50, 6, 1)) + rng.uniform(-0.3, 0.3, (50, 6, 3))
    xyz = rng.uniform(-100, 100, (50, 3))
    rpy = rng.uniform(-0.5, 0.5, (50, 3))
    feet = hu.hexapod_feet(xyz, rpy, q)
    stance = np.zeros((50, 6), bool)
    stance[:, [0, 2, 4]] = True
    fxyz, frpy, res = hu.fit_body_pose(q, feet, stance)
    np.testing.assert_allclose(fxyz, xyz, atol=1e-9)
    np.testing.assert_allclose(frpy, rpy, atol=ANGLE_RAD)
    assert res.max() < 1e-9


# ------------------------------------------------------------------ gait properties

def test_tripods_alternate_three_feet_always_stand(gait):
    _, g = gait
    odd, even = [i - 1 for i in hu.HEXAPOD_TRIPODS[0]], [i - 1 for i in hu.HEXAPOD_TRIPODS[1]]
    assert np.all(g.stance.sum(axis=1) == 3)
    assert np.all(g.stance[:, odd] == g.stance[:, [odd[0]]])      # a tripod moves as one
    assert np.all(g.stance[:, even] == ~g.stance[:, [odd[0]]])
    assert not g.stance[0, 0] and g.stance[0, 1], "1-3-5 swing first"
    # half of each cycle in swing: duty factor 0.5
    np.testing.assert_allclose(g.stance.mean(axis=0), 0.5, atol=2 / len(g.t))


def test_no_stance_foot_slips(gait):
    _, g = gait
    slip = np.abs(g.feet - hu.stance_footholds(g.feet, g.stance)).max()
    assert slip < SLIP_MM, f"a stance foot moved {slip:.3g} mm"
    np.testing.assert_allclose(g.feet[..., 2][g.stance], 0.0, atol=SLIP_MM)   # on the ground


def test_swing_feet_lift_to_step_height_and_advance_one_step(gait):
    kw, g = gait
    h = kw.get("step_height", 30.0)
    z = g.feet[..., 2]
    assert np.all(z[~g.stance] >= -SLIP_MM)
    # the apex h is reached mid-swing; the nearest sample is at most half a sample away in swing fraction s,
    # where the height (1 - cos 2 pi s) / 2 is still h cos^2(pi ds)
    ds = 1 / (2 * (g.period / 2) / (g.t[1] - g.t[0]))
    assert np.all(z.max(axis=0) <= h + SLIP_MM) and np.all(z.max(axis=0) >= h * math.cos(math.pi * ds) ** 2 - SLIP_MM)
    held = hu.stance_footholds(g.feet, g.stance)
    for leg in range(6):
        starts = np.flatnonzero(np.diff(g.stance[:, leg].astype(int)) == 1) + 1
        x = held[starts, leg, 0]
        np.testing.assert_allclose(np.diff(x), g.step_length, atol=SLIP_MM)


def test_foot_velocity_is_continuous(gait):
    _, g = gait
    dt = g.t[1] - g.t[0]
    v = np.diff(g.feet, axis=0) / dt                    # mm/s between samples
    jump = np.abs(np.diff(v, axis=0)).max()
    # a velocity jump would show as a change ~ speed in one sample; smooth motion changes by ~accel * dt
    vmax = np.abs(v).max()
    assert jump < 0.15 * vmax, f"foot velocity jumps by {jump:.1f} mm/s between samples (peak {vmax:.1f})"


def test_body_stays_level_at_constant_height_and_speed_measured_from_the_legs(gait):
    kw, g = gait
    xyz, rpy, res = hu.fit_body_pose(g.q, hu.stance_footholds(g.feet, g.stance), g.stance)
    assert res.max() < SLIP_MM
    np.testing.assert_allclose(rpy, 0.0, atol=ANGLE_RAD)                          # roll, pitch, yaw
    np.testing.assert_allclose(xyz[:, 2], kw.get("body_height", 100.0), atol=SLIP_MM)
    np.testing.assert_allclose(xyz[:, 1], 0.0, atol=SLIP_MM)
    np.testing.assert_allclose(np.diff(xyz[:, 0]) / np.diff(g.t), kw.get("speed", 80.0), rtol=1e-9)


def test_statically_stable_with_margin_of_at_least_10_mm(gait):
    _, g = gait
    margin = hu.support_margin(g.feet, g.stance, g.body_xyz)
    assert margin.min() >= 10.0, f"stability margin drops to {margin.min():.1f} mm"


def test_joints_within_limits_and_away_from_the_straight_knee(gait):
    _, g = gait
    lim = np.asarray(hu.JOINT_LIMITS)
    assert np.all(g.q >= lim[:, 0]) and np.all(g.q <= lim[:, 1])
    assert np.abs(np.sin(g.q[..., 2])).min() > 0.5          # knee bent at least 30 deg from straight/folded
    det = np.linalg.det(hu.jacobian(g.q)[..., :3, :])
    assert np.abs(det).min() > 1e5                          # mm^3; 2e6 at the neutral stance


def test_a_longer_gait_repeats_the_first_cycle():
    one, three = hu.tripod_gait(cycles=1), hu.tripod_gait(cycles=3)
    n = len(one.t) - 1
    np.testing.assert_allclose(three.q[n:2 * n + 1], one.q, atol=1e-9)
    np.testing.assert_allclose(three.feet[n:2 * n + 1, :, 0] - one.feet[:, :, 0], one.step_length, atol=1e-9)


# ------------------------------------------------------------------ errors

def test_leaving_the_workspace_names_the_leg_and_time():
    with pytest.raises(ValueError, match=r"leg \d \([a-z-]+\) leaves its workspace at t = \d+\.\d{3} s"):
        hu.tripod_gait(step_length=400.0)
    with pytest.raises(ValueError, match=r"leg 1 \(front-left\) leaves its workspace at t = 0\.000 s"):
        hu.tripod_gait(body_height=190.0)


def test_breaking_a_joint_limit_names_the_leg_joint_and_time():
    # at t = 0 leg 1 starts its swing a quarter step (30 mm) behind a neutral foothold only 20 mm out
    # along its heading h: in its frame 0 the foot is at (20 - 30 cos h, 30 sin h), so q1 = atan2 of that,
    # beyond pi/2 because 30 cos h > 20
    h = hu.HEXAPOD_HIPS[0][2]
    q1 = math.atan2(30 * math.sin(h), 20 - 30 * math.cos(h))
    lo, hi = hu.JOINT_LIMITS[0]
    with pytest.raises(ValueError, match=r"leg 1 \(front-left\) breaks the limit of joint 1 at t = 0\.000 s: "
                                         r"q1 = (\S+) rad, JOINT_LIMITS allow \[(\S+), (\S+)\]") as info:
        hu.tripod_gait(foot_reach=20.0, step_length=120.0)
    shown = [float(x) for x in re.search(r"q1 = (\S+) rad, JOINT_LIMITS allow \[(\S+), (\S+)\]",
                                          str(info.value)).groups()]
    np.testing.assert_allclose(shown, [q1, lo, hi], rtol=1e-4)    # printed to 5 significant digits


@pytest.mark.parametrize("kw, msg", [
    (dict(step_length=0), "step_length"), (dict(step_height=-5), "step_height"),
    (dict(speed=float("nan")), "speed"), (dict(body_height="high"), "body_height"),
    (dict(cycles=0), "cycles"), (dict(cycles=1.5), "cycles"), (dict(rate_hz=2), "rate_hz"),
])
def test_bad_parameters_are_rejected_clearly(kw, msg):
    with pytest.raises(ValueError, match=msg):
        hu.tripod_gait(**kw)


# ------------------------------------------------------------------ support margin

def test_support_margin_sign_matches_barycentric_inside_test(rng_seed):
    rng = np.random.default_rng(rng_seed)
    tri = rng.uniform(-100, 100, (200, 3, 2))
    pts = rng.uniform(-100, 100, (200, 2))
    feet = np.concatenate([tri, np.zeros((200, 3, 1))], axis=2)
    m = hu.support_margin(feet, np.ones((200, 3), bool), pts)
    A = np.stack([tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 2]], axis=2)      # barycentric coordinates
    lam = np.linalg.solve(A, (pts - tri[:, 2])[..., None])[..., 0]
    inside = (lam.min(axis=1) > 0) & (lam.sum(axis=1) < 1)
    assert np.all((m > 0) == inside)


def test_support_margin_uses_the_hull_and_needs_three_feet():
    square = np.array([[0, 0, 0], [100, 0, 0], [100, 100, 0], [0, 100, 0], [50, 60, 0]], float)[None]
    assert hu.support_margin(square, np.ones((1, 5), bool), [[50, 50]])[0] == pytest.approx(50.0)
    assert hu.support_margin(square, np.ones((1, 5), bool), [[150, 50]])[0] == pytest.approx(-50.0)
    two = np.array([[True, True, False, False, False]])
    assert hu.support_margin(square, two, [[50, 0]])[0] == -np.inf
