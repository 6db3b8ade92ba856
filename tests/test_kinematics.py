"""Tests of the helper's kinematics core: DH table, symbolic T and J, numeric fk/jacobian, closed-form ik.

Every numeric result is checked against a second, independent computation:
plain sympy.simplify, a NumPy DH chain written from the convention (not from
the symbolic result), finite differences, or the forward map itself.
"""

import math
import re

import numpy as np
import pytest
import sympy as sp

import hexleg_utils as hu


def random_table(rng, n=3, convention="standard"):
    """Signed lengths, joint offsets, either convention (a modified table with a random tool)."""
    tool = (rng.uniform(-150, 150), rng.uniform(-math.pi, math.pi)) if convention == "modified" else (0, 0)
    return hu.DHTable(a=rng.uniform(-150, 150, n), alpha=rng.uniform(-math.pi, math.pi, n),
                      d=rng.uniform(-80, 80, n), offset=rng.uniform(-math.pi, math.pi, n),
                      convention=convention, tool=tool)


def as_modified(table):
    """The same leg in Craig's convention: row i takes a_{i-1}, alpha_{i-1}; the last a, alpha become the tool."""
    return hu.DHTable(a=(0,) + table.a[:-1], alpha=(0,) + table.alpha[:-1], d=table.d, offset=table.offset,
                      convention="modified", tool=(table.a[-1], table.alpha[-1]))


def numpy_dh_chain(q, table):
    """Frames 0..n (and the foot, modified) of one configuration, multiplied out in NumPy from the convention's
    elementary moves, theta = q + offset: an independent path."""
    def rz(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def rx(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def trans(x, y, z):
        m = np.eye(4)
        m[:3, 3] = x, y, z
        return m

    T = [np.eye(4)]
    for qi, a, al, d, off in zip(q, table.a, table.alpha, table.d, table.offset):
        if table.convention == "standard":
            T.append(T[-1] @ rz(qi + off) @ trans(0, 0, d) @ trans(a, 0, 0) @ rx(al))
        else:
            T.append(T[-1] @ rx(al) @ trans(a, 0, 0) @ rz(qi + off) @ trans(0, 0, d))
    if table.convention == "modified":
        T.append(T[-1] @ trans(table.tool[0], 0, 0) @ rx(table.tool[1]))
    return np.array(T)


def numpy_geometric_jacobian(q, table):
    T = numpy_dh_chain(q, table)
    o_n = T[-1][:3, 3]
    axes = T[:table.n] if table.convention == "standard" else T[1:table.n + 1]   # joint i: z_{i-1}, or z_i (Craig)
    cols = [np.concatenate([np.cross(Ti[:3, 2], o_n - Ti[:3, 3]), Ti[:3, 2]]) for Ti in axes]
    return np.array(cols).T


# ------------------------------------------------------------------- DH table

@pytest.mark.parametrize("kwargs, words", [
    (dict(a=(50, 100), alpha=(0, 0, 0)), "equal lengths"),
    (dict(a=(50, float("nan"), 100), alpha=(0, 0, 0)), "finite and |a| <= 1e+06 mm; row 2 has a = nan"),
    (dict(a=(50, 100, 100), alpha=(0, float("inf"), 0)), "finite"),
    (dict(a=(50, 100, 100), alpha=(0, 0, 0), convention="craig"), "convention must be one of 'standard', 'modified'"),
    (dict(a=(50, 100, 100), alpha=(0, 0, 0), offset=(0, 0, 7.0)), "in [-pi, pi] rad; row 3 has offset = 7.0"),
    (dict(a=(50, 100, 100), alpha=(0, 0, 0), offset=(0, 0)), "got 3 rows of a and 2 of offset"),
    (dict(a=(50, 100, 100), alpha=(0, 0, 0), tool=(100, 0)), "tool is for the modified convention"),
    (dict(a=(50, 100, 100), alpha=(0, 4.0, 0)), "[-pi, pi] rad; row 2 has alpha = 4.0"),
    (dict(a=(), alpha=()), "at least one joint"),
    (dict(a=("x", 1, 2), alpha=(0, 0, 0)), "real numbers"),
])
def test_dhtable_rejects_bad_tables_with_a_message_naming_the_problem(kwargs, words):
    with pytest.raises(ValueError) as info:
        hu.DHTable(**kwargs)
    assert words in str(info.value)


def test_dhtable_is_frozen_and_hashable():
    with pytest.raises(AttributeError):
        hu.LEG.a = (1, 2, 3)
    assert hash(hu.LEG) == hash(hu.DHTable(a=[50, 100, 100], alpha=[-math.pi / 2, 0, 0]))


def test_dhtable_accepts_signed_lengths_and_prints_only_what_is_not_default():
    ur = hu.DHTable(a=(0, -425, -392.25), alpha=(math.pi / 2, 0, 0), d=(89.2, 0, 0))   # a 6-axis arm's first rows
    assert ur.a == (0.0, -425.0, -392.25)
    assert repr(hu.LEG) == "DHTable(a=(50.0, 100.0, 100.0), alpha=(-1.5707963267948966, 0.0, 0.0), d=(0.0, 0.0, 0.0))"
    assert repr(as_modified(hu.LEG)).endswith(", convention='modified', tool=(100.0, 0.0))")


# ------------------------------------------------------------------- symbolic

def test_fast_simplification_equals_plain_sympy_simplify():
    q, a, _ = hu.dh_symbols(3)
    raw = sp.eye(4)
    for i in range(3):
        raw = raw * hu.dh_transform(q[i], 0, a[i], hu.exact_angle(hu.LEG.alpha[i]))
    fast = hu.symbolic_transforms()[-1]
    assert (raw - fast).applyfunc(sp.simplify) == sp.zeros(4)


def test_symbolic_results_are_compact_and_exact():
    T3 = hu.symbolic_transforms()[-1]
    J = hu.symbolic_jacobian()
    for M in (T3, J):
        assert not M.atoms(sp.Float), "twists must be exact multiples of pi"
        assert not any(p.exp == 2 for p in M.atoms(sp.Pow)), "no sin^2 / cos^2 left over"
    q1, q2, q3 = hu.dh_symbols(3)[0]
    assert sp.cos(q2 + q3) in T3.atoms(sp.cos)
    # no larger than what sympy's full trigsimp makes of the same matrix
    assert sp.count_ops(J) <= sp.count_ops(sp.trigsimp(J))


def test_symbolic_jacobian_columns_are_z_cross_o_over_z():
    Ts = hu.symbolic_transforms()
    J = hu.symbolic_jacobian()
    o3 = Ts[-1][:3, 3]
    z = [sp.Matrix([0, 0, 1])] + [T[:3, 2] for T in Ts[:-1]]
    o = [sp.zeros(3, 1)] + [T[:3, 3] for T in Ts[:-1]]
    for i in range(3):
        col = sp.Matrix.vstack(z[i].cross(o3 - o[i]), z[i])
        assert (col - J[:, i]).applyfunc(sp.simplify) == sp.zeros(6, 1)


def test_symbolic_jacobian_linear_part_is_the_derivative_of_the_foot_position():
    q = hu.dh_symbols(3)[0]
    o3 = hu.symbolic_transforms()[-1][:3, 3]
    assert (o3.jacobian(q) - hu.symbolic_jacobian()[:3, :]).applyfunc(sp.simplify) == sp.zeros(3)


# -------------------------------------------------------------------- numeric

def test_fk_and_jacobian_match_the_symbolic_matrices_evaluated_by_sympy(rng_seed):
    # 1e-9 mm (and mm/rad): evalf is good to ~15 digits, the lambdified float64 to ~1e-13 at 250 mm;
    # any wrong term is off by mm
    rng = np.random.default_rng(rng_seed)
    q_sym, a_sym, _ = hu.dh_symbols(3)
    T3, J = hu.symbolic_transforms()[-1], hu.symbolic_jacobian()
    for q in rng.uniform(-math.pi, math.pi, (5, 3)):
        subs = dict(zip(q_sym, q)) | dict(zip(a_sym, hu.LEG.a))
        np.testing.assert_allclose(hu.fk(q), np.array(T3[:3, 3].evalf(subs=subs), float).ravel(), atol=1e-9)
        np.testing.assert_allclose(hu.jacobian(q), np.array(J.evalf(subs=subs), float), atol=1e-9)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_fk_and_jacobian_match_an_independent_numpy_dh_chain_for_random_tables(rng_seed, convention):
    # 1e-9 mm: both are double-precision evaluations of the same products, at lengths ~100 mm (rounding ~1e-13 mm)
    rng = np.random.default_rng(rng_seed)
    for _ in range(5):
        table = random_table(rng, n=int(rng.integers(1, 5)), convention=convention)
        qs = rng.uniform(-math.pi, math.pi, (20, table.n))
        got_frames, got_J = hu.frames(qs, table), hu.jacobian(qs, table)
        for k, q in enumerate(qs):
            np.testing.assert_allclose(got_frames[k], numpy_dh_chain(q, table), atol=1e-9)
            np.testing.assert_allclose(got_J[k], numpy_geometric_jacobian(q, table), atol=1e-9)


def test_jacobian_matches_central_finite_differences_of_fk(rng_seed):
    # central differences with h = 1e-6 rad: truncation ~h^2 * 250 mm, rounding ~1e-16 * 250 / h,
    # both far below 1e-6 mm/rad
    rng = np.random.default_rng(rng_seed)
    q = rng.uniform(-math.pi, math.pi, (200, 3))
    h = 1e-6
    fd = np.stack([(hu.fk(q + h * e) - hu.fk(q - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(hu.jacobian(q)[:, :3, :], fd, atol=1e-6)


def test_jacobian_angular_part_matches_the_derivative_of_the_foot_rotation(rng_seed):
    # central differences of R (entries <= 1) with h = 1e-6 rad: truncation ~h^2 = 1e-12, rounding
    # ~eps / h = 2e-10 (seen: 3e-10); 1e-8 rad/rad leaves a 30x margin
    rng = np.random.default_rng(rng_seed)
    h = 1e-6
    for q in rng.uniform(-math.pi, math.pi, (20, 3)):
        R = hu.frames(q)[-1, :3, :3]
        for i, e in enumerate(np.eye(3)):
            dR = (hu.frames(q + h * e)[-1, :3, :3] - hu.frames(q - h * e)[-1, :3, :3]) / (2 * h)
            W = dR @ R.T   # skew matrix of the angular velocity per unit joint rate
            omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
            np.testing.assert_allclose(hu.jacobian(q)[3:, i], omega, atol=1e-8)


def test_numeric_functions_accept_any_leading_batch_shape(rng_seed):
    q = np.random.default_rng(rng_seed).uniform(-3, 3, (2, 4, 3))
    assert hu.fk(q).shape == (2, 4, 3)
    assert hu.jacobian(q).shape == (2, 4, 6, 3)
    assert hu.frames(q).shape == (2, 4, 4, 4, 4)
    np.testing.assert_array_equal(hu.fk(q)[1, 2], hu.fk(q[1, 2]))
    np.testing.assert_array_equal(hu.jacobian(q)[1, 3], hu.jacobian(q[1, 3]))


@pytest.mark.parametrize("q, words", [
    ([0.0, float("nan"), 0.0], "finite"),
    ([0.0, 0.0], r"shape \(\.\.\., 3\)"),
    (0.5, r"shape \(\.\.\., 3\)"),
])
def test_numeric_functions_reject_bad_joint_angles(q, words):
    for f in (hu.fk, hu.jacobian, hu.frames):
        with pytest.raises(ValueError, match=words):
            f(q)


# ------------------------------------------------------------------------- IK

def sample_workspace(rng, n, knee):
    """Joint samples whose foot lies in front of the hip (the branch ik returns), away from singularities."""
    q = rng.uniform([-math.pi, -math.pi, 0.02], [math.pi, math.pi, math.pi - 0.02], (n, 3))
    if knee == "down":
        q[:, 2] *= -1
    a1, a2, a3 = hu.LEG.a
    reach = a1 + a2 * np.cos(q[:, 1]) + a3 * np.cos(q[:, 1] + q[:, 2])
    return q[reach > 1.0]


@pytest.mark.parametrize("knee", ["up", "down"])
def test_ik_inverts_fk_over_the_workspace_on_both_knee_branches(rng_seed, knee):
    rng = np.random.default_rng(rng_seed)
    q = sample_workspace(rng, 5000, knee)
    assert len(q) > 1000
    q_back = hu.ik(hu.fk(q), knee=knee)
    # same joint angles, modulo 2 pi (the closed form returns angles in (-pi, pi]). fk leaves ~1e-13 mm
    # of rounding in p; the closed form magnifies it by at most r / (a2 a3 sin q3) and 1 / reach
    # (sin q3 >= sin 0.02, reach > 1 mm): ~1e-13 rad (seen: 3e-14), so 1e-10 rad is a wide margin
    np.testing.assert_allclose(np.angle(np.exp(1j * (q_back - q))), 0, atol=1e-10)
    # and the same foot position: fk(ik(p)) = p, to rounding at 250 mm (seen: 7e-13 mm)
    np.testing.assert_allclose(hu.fk(q_back), hu.fk(q), atol=1e-9)
    assert np.all(q_back[:, 2] >= 0) if knee == "up" else np.all(q_back[:, 2] <= 0)


def test_knee_up_puts_the_knee_above_the_hip_foot_line():
    p = np.array([[130.0, 40.0, -90.0], [160.0, -60.0, -70.0], [90.0, 0.0, -120.0], [120.0, 0.0, 60.0]])
    for knee, sign in (("up", 1), ("down", -1)):
        q = hu.ik(p, knee=knee)
        F = hu.frames(q)
        u = np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=-1)   # the coxa direction, horizontal
        rel_knee, rel_foot = F[:, 2, :3, 3] - F[:, 1, :3, 3], F[:, 3, :3, 3] - F[:, 1, :3, 3]
        r_k, z_k = np.sum(rel_knee[:, :2] * u, axis=1), rel_knee[:, 2]
        r_f, z_f = np.sum(rel_foot[:, :2] * u, axis=1), rel_foot[:, 2]
        # in the leg plane (r out along the coxa, z up): the knee is left of the line joint 2 -> foot
        assert np.all(sign * (r_f * z_k - z_f * r_k) > 0), knee


@pytest.mark.parametrize("p, words", [
    ([400.0, 0.0, 0.0], "out of reach.*reaches 0 to 200 mm"),
    ([np.nan, 0.0, 0.0], "p must be finite"),
    ([100.0, 0.0], r"shape \(\.\.\., 3\)"),
])
def test_ik_rejects_bad_targets_naming_the_target_and_the_range(p, words):
    with pytest.raises(ValueError, match=words):
        hu.ik(p)


def test_ik_names_the_first_unreachable_target_in_a_batch():
    p = np.array([[150.0, 0, -100], [150.0, 0, -100], [900.0, 0, 0]])
    with pytest.raises(ValueError, match=r"p\[\(2,\)\] is out of reach: p = \[900.0, 0.0, 0.0\]"):
        hu.ik(p)


def test_standard_and_modified_tables_of_the_same_leg_give_the_same_foot_and_jacobian(rng_seed):
    # symbolically (the same symbols a_i, d_i in both: the difference simplifies to 0) and numerically for random
    # legs with offsets and signed lengths: both are the same product of the same elementary moves, regrouped
    # (Rx Tx commute), so they agree to rounding, ~1e-13 mm at these lengths; 1e-9 mm is far from any wrong term
    std, mod = hu.symbolic_transforms(), hu.symbolic_transforms(as_modified(hu.LEG))
    assert len(mod) == 4 and hu.trig_simplify(mod[-1] - std[-1]) == sp.zeros(4)
    assert hu.trig_simplify(hu.symbolic_jacobian(as_modified(hu.LEG)) - hu.symbolic_jacobian()) == sp.zeros(6, 3)
    rng = np.random.default_rng(rng_seed)
    for _ in range(4):
        table = random_table(rng, n=int(rng.integers(1, 5)))
        q = rng.uniform(-math.pi, math.pi, (50, table.n))
        np.testing.assert_allclose(hu.fk(q, as_modified(table)), hu.fk(q, table), rtol=0, atol=1e-9)
        np.testing.assert_allclose(hu.jacobian(q, as_modified(table)), hu.jacobian(q, table), rtol=0, atol=1e-9)
        np.testing.assert_allclose(hu.frames(q, as_modified(table))[:, -1], hu.frames(q, table)[:, -1], atol=1e-9)


def seed_geometry(rng, convention):
    """A random leg with the seed's twists (alpha1 = +-pi/2), signed lengths, d1 and joint offsets."""
    a, sign = rng.uniform(20, 150, 3) * rng.choice([-1, 1], 3), rng.choice([-1, 1])
    table = hu.DHTable(a=a, alpha=(sign * math.pi / 2, 0, rng.uniform(-3, 3)), d=(rng.uniform(-80, 80), 0, 0),
                       offset=rng.uniform(-math.pi, math.pi, 3))
    return table if convention == "standard" else as_modified(table)


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_ik_inverts_fk_for_the_seed_geometry_with_offsets_signed_lengths_and_either_convention(rng_seed, convention):
    # fk rounds p by ~1e-13 mm at these lengths; the closed form magnifies it by at most ~1 / sin(theta3) (kept
    # >= sin 0.02 = 0.02 here) and 1 / reach: ~1e-11 mm; 1e-9 mm is far below a wrong sign (mm-sized)
    rng = np.random.default_rng(rng_seed)
    for _ in range(6):
        table = seed_geometry(rng, convention)
        _, (a1, a2, a3), sin_alpha1, _ = hu._ik_geometry(table)
        theta = rng.uniform([-math.pi, -math.pi, 0.02], [math.pi, math.pi, math.pi - 0.02], (600, 3))
        theta[::2, 2] *= -1
        ahead = np.sign(a1) * (a1 + a2 * np.cos(theta[:, 1]) + a3 * np.cos(theta[:, 1] + theta[:, 2])) > 1.0
        p = hu.fk(theta[ahead] - table.offset, table)                 # joint 1 turns the coxa toward the foot
        for knee, sign in (("up", 1), ("down", -1)):
            q = hu.ik(p, table, knee=knee)
            np.testing.assert_allclose(hu.fk(q, table), p, rtol=0, atol=1e-9)
            # the knee's side is physical: the knee above the line joint 2 -> foot ("up"), in the vertical plane
            F = hu.frames(q, table)
            k = table.convention == "modified"                       # joint 2, knee and foot origins
            j2, knee_p, foot = F[:, 1 + k, :3, 3], F[:, 2 + k, :3, 3], F[:, -1, :3, 3]
            out = foot[:, :2] / np.linalg.norm(foot[:, :2], axis=1, keepdims=True)   # horizontal, hip to foot
            r = lambda v: np.sum(v[:, :2] * out, axis=1)                             # noqa: E731
            cross = r(foot - j2) * (knee_p - j2)[:, 2] - (foot - j2)[:, 2] * r(knee_p - j2)
            assert np.all(sign * cross > 0), (table, knee)


@pytest.mark.parametrize("table, condition", [
    (hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0)), "alpha1 = -pi/2 or pi/2"),
    (hu.DHTable(a=(50, 100, 100), alpha=(-math.pi / 2, 0.1, 0)), "alpha2 = 0"),
    (hu.DHTable(a=(50, 100, 100), alpha=(-math.pi / 2, 0, 0), d=(0, 10, 0)), "d2 = d3 = 0"),
    (hu.DHTable(a=(50, 0, 100), alpha=(-math.pi / 2, 0, 0)), "a2 != 0, a3 != 0"),
    (hu.DHTable(a=(50, 100), alpha=(-math.pi / 2, 0)), "3 joints"),
    (hu.DHTable(a=(10, 50, 100), alpha=(0, -math.pi / 2, 0), convention="modified", tool=(100, 0)), "a0 = alpha0 = 0"),
])
def test_ik_names_the_condition_a_table_without_the_closed_form_breaks(table, condition):
    with pytest.raises(ValueError, match=r"^ik: the closed form needs the seed's geometry: .*" + re.escape(condition)
                       + r".*Solve this leg numerically"):
        hu.ik([150, 0, -100], table)


def test_ik_rejects_unknown_knee_and_tables_without_a_closed_form():
    with pytest.raises(ValueError, match="knee must be one of 'up', 'down'"):
        hu.ik([150, 0, -100], knee="sideways")
    with pytest.raises(ValueError, match="closed form"):
        hu.ik([150, 0, -100], table=hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0)))


def test_half_angle_sine_and_cosine_equal_numpy_to_rounding(rng_seed):
    # the numeric functions take sin and cos from one tan of the half angle (faster than np.sin);
    # 2e-15 absolute is a few ulps of 1: invisible at 250 mm (5e-13 mm)
    x = np.concatenate([np.random.default_rng(rng_seed).uniform(-50, 50, 10**5),
                        np.pi * np.arange(-8, 9) / 2, np.nextafter(np.pi, 0) * np.array([-1, 1]), [0.0, 1e-300]])
    np.testing.assert_allclose(hu._half_angle_sin(x), np.sin(x), rtol=0, atol=2e-15)
    np.testing.assert_allclose(hu._half_angle_cos(x), np.cos(x), rtol=0, atol=2e-15)
    assert hu._half_angle_sin(0.3) == math.sin(0.3) and hu._half_angle_cos(0.3) == math.cos(0.3)


def test_the_dynamics_refuse_the_tables_they_do_not_model_yet():
    # notebook 08's derivation turns frame i-1 by q_i (standard, no offset): a modified or offset table is refused
    # with a clear error instead of a silently wrong M, C, g
    for table in (as_modified(hu.LEG), hu.DHTable(a=hu.LEG.a, alpha=hu.LEG.alpha, offset=(0, 0.1, 0))):
        with pytest.raises(ValueError, match=r"^dynamics: the dynamics need a standard table without joint offsets"):
            hu.dynamics([0, 0, 0], [0, 0, 0], table=table)
