"""The hexapod section of hexleg_utils: the layout, the world foot chain and the tripod gait.

Ground truth is independent of the code under test where it can be: a plain-NumPy DH chain written
here from the table, barycentric coordinates for the support triangle, and the acceleration bound of
the step_path formulas. The measurements notebook 07 teaches (the support margin on the convex hull,
the stance footholds, the Kabsch fit of the body pose) live in that notebook, asserted there.

Tolerances: coordinates here stay below ~500 mm (body travel or pose, hip offset, the leg's 250 mm
reach); a float64 operation rounds by at most eps/2 = 1.1e-16 of its result, and every position goes
through at most ~20 roundings of that size (the ~15 4x4 products of the DH chain below, or an
ik -> fk round trip), so rounding stays below ROUND_MM = 20 * 500 mm * eps ~ 2e-12 mm. A slip, a
wrong mount or a DH parameter off by 1e-9 mm is orders of magnitude above that.
"""

import math
import re

import numpy as np
import pytest

import hexleg_utils as hu

EPS = np.finfo(float).eps
ROUND_MM = 20 * 500.0 * EPS
ROUND_RAD = 20 * math.pi * EPS     # the same count of roundings on angles of at most pi
GAITS = [
    {},                                                    # the default gait of notebook 07
    dict(step_length=30.0, step_height=15.0),
    dict(step_length=120.0, step_height=50.0),
    dict(step_length=40.0, step_height=20.0, period=0.4, cycles=3),       # fast: 200 mm/s, 0.2 s swings
    dict(step_length=80.0, step_height=25.0, center=(140.0, 0.0, -80.0), rate_hz=250.0),   # a lower body
]


def _rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def _ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def _rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def _homogeneous(R=np.eye(3), p=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def _dh_chain(q, table=hu.LEG):
    """Foot frame T_3^0 (4, 4) mm at q (3,) rad: A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha), multiplied out."""
    T = np.eye(4)
    for theta, (_, a, alpha, d) in zip(q, table.rows()):
        T = T @ _homogeneous(_rz(theta)) @ _homogeneous(p=(0, 0, d)) @ _homogeneous(p=(a, 0, 0)) \
              @ _homogeneous(_rx(alpha))
    return T


def _world_foot(body_xyz, body_rpy, leg, q_leg):
    """World position (3,) mm of one foot: body Rz Ry Rx, mount Tx Ty Rz(heading), then the DH chain."""
    roll, pitch, yaw = body_rpy
    x, y, heading = hu.HEXAPOD_HIPS[leg]
    T = _homogeneous(_rz(yaw) @ _ry(pitch) @ _rx(roll), body_xyz) @ _homogeneous(_rz(heading), (x, y, 0.0))
    return (T @ _dh_chain(q_leg))[:3, 3]


def _phase(leg):
    """Phase of leg (0-based) in the gait: 0 for tripod 1-3-5, half a cycle for 2-4-6."""
    return 0.0 if leg + 1 in hu.HEXAPOD_TRIPODS[0] else 0.5


def _stance_intervals(stance_leg):
    """[(first, last + 1)] sample ranges of each stance of one leg, from its stance (T,) bool."""
    edges = np.flatnonzero(np.diff(np.r_[0, stance_leg.astype(int), 0]))
    return list(zip(edges[::2], edges[1::2]))


@pytest.fixture(scope="module", params=range(len(GAITS)),
                ids=lambda i: ",".join(f"{k}={v}" for k, v in GAITS[i].items()) or "default")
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
    np.testing.assert_allclose(M[:, :2, 3], hips[:, :2], atol=ROUND_MM)
    np.testing.assert_allclose(M[:, :3, 2], np.tile([0, 0, 1], (6, 1)), atol=ROUND_RAD)   # z0 = z_b
    for leg in range(6):
        np.testing.assert_allclose(M[leg, :3, :3], _rz(hips[leg, 2]), atol=ROUND_RAD)


# ------------------------------------------------------------------ the world foot chain

def test_body_pose_is_rz_ry_rx(rng_seed):
    rng = np.random.default_rng(rng_seed)
    for rpy in rng.uniform(-math.pi, math.pi, (20, 3)):
        T = hu.body_pose([1.0, 2.0, 3.0], rpy)
        np.testing.assert_allclose(T[:3, :3], _rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0]), atol=ROUND_RAD)
        np.testing.assert_allclose(T[:3, 3], [1, 2, 3])
        np.testing.assert_allclose(T[3], [0, 0, 0, 1])


def test_hexapod_feet_match_an_independent_dh_chain_at_random_poses(rng_seed):
    rng = np.random.default_rng(rng_seed)
    lim = hu.JOINT_LIMITS
    for _ in range(20):
        xyz, rpy = rng.uniform(-100, 100, 3), rng.uniform(-0.5, 0.5, 3)        # mm, rad
        q = rng.uniform(lim[:, 0], lim[:, 1], (6, 3))
        ours = np.array([_world_foot(xyz, rpy, leg, q[leg]) for leg in range(6)])
        np.testing.assert_allclose(hu.hexapod_feet(xyz, rpy, q), ours, rtol=0, atol=ROUND_MM)


def test_gait_feet_are_the_independent_chain_of_the_gait_joints(gait):
    _, g = gait
    for k in range(0, len(g.t), 7):                       # every 7th sample: all phases, a fast test
        ours = np.array([_world_foot(g.body_xyz[k], g.body_rpy[k], leg, g.q[k, leg]) for leg in range(6)])
        np.testing.assert_allclose(g.feet[k], ours, rtol=0, atol=ROUND_MM)


# ------------------------------------------------------------------ the plan

def test_a_standing_foot_moves_back_one_stroke_relative_to_the_body_per_stance(gait):
    # measured from the feet (fk of the joints) and the body pose, not restated from tripod_gait: relative to
    # the body a standing foot moves straight back along x at step_length per stance (period / 2), at the
    # height -center z below the hips; the body's level pose is an input of the plan, so only that is asserted
    kw, g = gait
    center = np.asarray(kw.get("center", hu.STANCE_FOOT), dtype=float)
    rel = g.feet - g.body_xyz[:, None, :]                                   # mm, world axes (body level)
    dt = g.t[1] - g.t[0]
    both = g.stance[1:] & g.stance[:-1]                                     # consecutive samples on the ground
    speed = np.diff(rel, axis=0)[both] / dt                                 # mm/s
    np.testing.assert_allclose(speed, np.tile([-g.step_length / (g.period / 2), 0, 0], (len(speed), 1)),
                               rtol=0, atol=2 * ROUND_MM / dt)             # two positions' rounding, over dt
    np.testing.assert_allclose(rel[..., 2][g.stance], center[2], rtol=0, atol=ROUND_MM)
    np.testing.assert_array_equal(g.body_rpy, 0.0)          # level: an input of the plan, not a measurement


def test_every_leg_follows_step_path_in_its_frame0(gait):
    # the one-leg step of notebook 05 is each leg's step: heading = the body's x_b in frame 0 = -hip heading
    kw, g = gait
    center = kw.get("center", hu.STANCE_FOOT)
    for leg in range(6):
        p, _ = hu.step_path(g.t, center=center, step_length=g.step_length, step_height=g.step_height,
                            period=g.period, heading=-hu.HEXAPOD_HIPS[leg][2], phase=_phase(leg))
        np.testing.assert_allclose(hu.fk(g.q[:, leg]), p, rtol=0, atol=ROUND_MM)   # ik -> fk round trip


def test_tripods_alternate_three_feet_always_stand(gait):
    _, g = gait
    odd, even = [i - 1 for i in hu.HEXAPOD_TRIPODS[0]], [i - 1 for i in hu.HEXAPOD_TRIPODS[1]]
    assert np.all(g.stance.sum(axis=1) == 3)
    assert np.all(g.stance[:, odd] == g.stance[:, [odd[0]]])      # a tripod moves as one
    assert np.all(g.stance[:, even] == ~g.stance[:, [odd[0]]])
    assert not g.stance[0, 0] and g.stance[0, 1], "1-3-5 swing first"
    # half of each cycle in swing: duty factor 0.5, up to the one sample that closes the last cycle
    np.testing.assert_allclose(g.stance.mean(axis=0), 0.5, atol=1 / len(g.t))


def test_the_stance_tripod_surrounds_the_body_centre_at_every_sample(gait):
    # barycentric coordinates of the body centre's ground point in the triangle of the three stance feet
    # (the swing feet are not support); lambda_j * (triangle height over edge j) is the distance to that
    # edge, so min_j of it is the static stability margin: asked to be at least 10 mm everywhere
    _, g = gait
    tri = g.feet[g.stance].reshape(len(g.t), 3, 3)[..., :2]                   # (T, 3, 2) mm, world xy
    A = np.stack([tri[:, 0] - tri[:, 2], tri[:, 1] - tri[:, 2]], axis=2)
    l12 = np.linalg.solve(A, (g.body_xyz[:, :2] - tri[:, 2])[..., None])[..., 0]
    lam = np.c_[l12, 1 - l12.sum(axis=1)]
    area2 = np.abs(np.linalg.det(A))                                           # 2 x area, mm^2
    opposite = np.linalg.norm(np.roll(tri, -1, axis=1) - np.roll(tri, -2, axis=1), axis=2)
    margin = (lam * area2[:, None] / opposite).min(axis=1)
    assert margin.min() >= 10.0, f"stability margin drops to {margin.min():.1f} mm at t = {g.t[margin.argmin()]} s"


def test_no_stance_foot_slips(gait):
    # measured directly: over each stance interval of each leg the world foot stays where it touched down
    _, g = gait
    for leg in range(6):
        for a, b in _stance_intervals(g.stance[:, leg]):
            slip = np.abs(g.feet[a:b, leg] - g.feet[a, leg]).max()
            assert slip <= ROUND_MM, f"leg {leg + 1} slips {slip:.3g} mm in its stance from t = {g.t[a]} s"
    np.testing.assert_allclose(g.feet[..., 2][g.stance], 0.0, rtol=0, atol=ROUND_MM)   # on the ground


def test_swing_feet_lift_to_step_height_and_advance_two_strokes(gait):
    _, g = gait
    h = g.step_height
    z = g.feet[..., 2]
    assert np.all(z[~g.stance] >= -ROUND_MM)
    # the apex h sin^2(pi u) = h is at mid-swing, u = 1/2; the nearest sample is at most half a sample,
    # du = dt / (period / 2) / 2, away, where the height is still h cos^2(pi du) (attained when a swing
    # spans an odd number of sample intervals: hence the rounding allowance on both sides)
    du = (g.t[1] - g.t[0]) / g.period
    top = z.max(axis=0)
    assert np.all(top <= h + ROUND_MM) and np.all(top >= h * math.cos(math.pi * du) ** 2 - ROUND_MM)
    for leg in range(6):
        down = np.array([g.feet[a, leg] for a, _ in _stance_intervals(g.stance[:, leg])])   # touch-down points
        # per cycle the body advances two strokes (two stances), and so does each foot over the ground
        np.testing.assert_allclose(np.diff(down, axis=0), [[2 * g.step_length, 0, 0]] * (len(down) - 1),
                                   rtol=0, atol=ROUND_MM)


def test_foot_velocity_is_continuous(gait):
    # Between successive samples the mean velocity v_k = (p[k+1] - p[k]) / dt changes by
    # |v_(k+1) - v_k| = |1/dt int_(t_k)^(t_k+1) (v(s + dt) - v(s)) ds| <= max|a| dt when v is continuous
    # (a jump J in v would add up to J). The body moves at constant velocity, so a foot's acceleration is
    # that of step_path, in swing (u = swing fraction, Ts = period / 2 the swing time): along the heading
    # d2/dt2 [2L (u - sin(2 pi u) / (2 pi))] = 4 pi L sin(2 pi u) / Ts^2, up d2/dt2 [H sin^2(pi u)] =
    # 2 pi^2 H cos(2 pi u) / Ts^2; in stance 0. |a| = sqrt of the sum of squares peaks at max(4 pi L, 2 pi^2 H) / Ts^2.
    _, g = gait
    dt, Ts = np.diff(g.t), g.period / 2
    a_max = max(4 * math.pi * g.step_length, 2 * math.pi ** 2 * g.step_height) / Ts ** 2     # mm/s^2
    v = np.diff(g.feet, axis=0) / dt[:, None, None]                                          # mm/s
    jump = np.linalg.norm(np.diff(v, axis=0), axis=-1)
    bound = a_max * dt.max() + 4 * ROUND_MM / dt.min()          # + the rounding of p, differenced twice
    assert jump.max() <= bound, f"foot velocity jumps by {jump.max():.3f} mm/s between samples (bound {bound:.3f})"


def test_joints_within_limits_and_clear_of_singularities(gait):
    _, g = gait
    lim = np.asarray(hu.JOINT_LIMITS)
    assert np.all(g.q >= lim[:, 0]) and np.all(g.q <= lim[:, 1])
    # notebook 05's damped solver starts damping where |det J_v| < 0.1 a2 a3 (a1 + a2 + a3): no leg gets there
    np.testing.assert_array_equal(hu.dls_damping(g.q), 0.0)


def test_a_longer_gait_repeats_the_first_cycle():
    one, three = hu.tripod_gait(cycles=1), hu.tripod_gait(cycles=3)
    n = len(one.t) - 1
    np.testing.assert_allclose(three.q[n:2 * n + 1], one.q, rtol=0, atol=ROUND_RAD)
    # one cycle later the body, and every foot, is two strokes further along x
    np.testing.assert_allclose(three.feet[n:2 * n + 1] - one.feet, np.broadcast_to([2 * one.step_length, 0, 0],
                               one.feet.shape), rtol=0, atol=ROUND_MM)


def test_a_computed_gait_is_read_only():
    g = hu.tripod_gait(cycles=1)
    for name in ("t", "body_xyz", "body_rpy", "q", "feet", "stance", "mounts"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(g, name)[0] = 0


# ------------------------------------------------------------------ errors

def test_a_foot_out_of_reach_names_the_leg_time_position_and_distance():
    # step_length 400: at t = 0 leg 2 (middle-left, heading -pi/2 in frame 0) starts its stance L/2 ahead,
    # at p = (150, -200, -100) mm in its frame 0: |p_xy| - a1 = 200 mm out, 100 mm down from joint 2
    with pytest.raises(ValueError) as info:
        hu.tripod_gait(step_length=400.0)
    m = re.fullmatch(r"tripod_gait: the foot target in leg 2 \(middle-left\) at t = 0\.000 s is out of reach: "
                     r"p = \[(\S+), (\S+), (\S+)\] mm is (\S+) mm from joint 2, the leg reaches 0 to 200 mm",
                     str(info.value))
    assert m, str(info.value)
    np.testing.assert_allclose([float(x) for x in m.groups()], [150, -200, -100, math.hypot(200, 100)], atol=1e-6)
    # a body too high: every foot 190 mm below its hip, 100 mm out, at sqrt(100^2 + 190^2) > 200 mm
    with pytest.raises(ValueError, match=r"the foot target in leg 1 \(front-left\) at t = 0\.000 s is out of reach"):
        hu.tripod_gait(center=(150.0, 0.0, -190.0))


def test_breaking_a_joint_limit_names_the_leg_joint_and_time():
    # center 20 mm out, step_length 120: at t = 0 leg 1 lifts off L/2 = 60 mm behind the center along its
    # heading h = -pi/4 (frame 0), at (20 - 60 cos h, -60 sin h): q1 = atan2 of that, beyond pi/2
    h = -hu.HEXAPOD_HIPS[0][2]
    q1 = math.atan2(-60 * math.sin(h), 20 - 60 * math.cos(h))
    lo, hi = hu.JOINT_LIMITS[0]
    with pytest.raises(ValueError) as info:
        hu.tripod_gait(center=(20.0, 0.0, -100.0), step_length=120.0)
    m = re.fullmatch(r"tripod_gait: joint 1 leaves its limit in leg 1 \(front-left\) at t = 0\.000 s: "
                     r"q1 = (\S+) rad, JOINT_LIMITS allow (\S+) to (\S+) rad", str(info.value))
    assert m, str(info.value)
    np.testing.assert_allclose([float(x) for x in m.groups()], [q1, lo, hi], rtol=1e-5)   # 6 significant digits


@pytest.mark.parametrize("kw, msg", [
    (dict(step_length=-5), "step_length"), (dict(step_height=-5), "step_height"),
    (dict(step_length="long"), "step_length"), (dict(period=float("nan")), "period"),
    (dict(center=(150.0, 0.0)), "center"), (dict(cycles=0), "cycles"), (dict(cycles=1.5), "cycles"),
    (dict(rate_hz=2), "rate_hz"),
])
def test_bad_parameters_are_rejected_clearly(kw, msg):
    with pytest.raises(ValueError, match=msg):
        hu.tripod_gait(**kw)
