"""hexleg_utils: the shared helper of the hexleg course.

Only what two notebooks or the tests need. The teaching happens in the
notebooks; every function here names the notebook that derives it.

Units: millimetres and radians everywhere, as in the seed report.
Pinocchio models, URDF and Meshcat scenes are in metres; the conversion
happens at those boundaries only, through ``MM_TO_M``.

Convention: standard Denavit-Hartenberg (Spong),
A_i = Rz(theta_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i), with theta_i = q_i.

Sections, in derivation order: DH -> symbolic -> numeric -> IK ->
Pinocchio -> motion -> viewer -> hexapod.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from fractions import Fraction

import numpy as np
import sympy as sp
from sympy.simplify.fu import TR10i

__all__ = [
    "DHTable", "LEG", "MM_TO_M",
    "dh_transform", "exact_angle", "trig_simplify", "dh_symbols",
    "symbolic_transforms", "symbolic_jacobian",
    "frames", "fk", "jacobian",
    "ik", "reach_range",
]

MM_TO_M = 1e-3  # the one conversion factor: helper (mm) -> Pinocchio / URDF / Meshcat (m)


# --------------------------------------------------------------------------- DH

def _as_float_tuple(name, values):
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"DHTable.{name} must be a sequence of numbers, got {values!r}") from exc
    bad = [i + 1 for i, v in enumerate(out) if not math.isfinite(v)]
    if bad:
        raise ValueError(f"DHTable.{name} must be finite; entries {bad} (1-based) are {[out[i - 1] for i in bad]}")
    return out


@dataclass(frozen=True)
class DHTable:
    """A standard (Spong) Denavit-Hartenberg table of an n-joint revolute chain.

    Parameters
    ----------
    a : sequence of n floats, mm, each >= 0 -- link lengths along x_i.
    alpha : sequence of n floats, rad, each in [-pi, pi] -- link twists about x_i.
    d : sequence of n floats, mm -- link offsets along z_{i-1}; zeros if omitted.

    The joint variables are the theta_i = q_i, so they are not in the table.
    Derived in notebooks/01-dh-table.ipynb.

    >>> DHTable(a=(50, 100, 100), alpha=(-math.pi / 2, 0, 0)).n
    3
    >>> DHTable(a=(50, 100), alpha=(0,))
    Traceback (most recent call last):
    ...
    ValueError: DHTable: a, alpha and d must have equal lengths, got 2, 1 and 2
    """

    a: tuple
    alpha: tuple
    d: tuple = field(default=None)

    def __post_init__(self):
        a = _as_float_tuple("a", self.a)
        alpha = _as_float_tuple("alpha", self.alpha)
        d = _as_float_tuple("d", self.d) if self.d is not None else (0.0,) * len(a)
        if not (len(a) == len(alpha) == len(d)):
            raise ValueError(
                f"DHTable: a, alpha and d must have equal lengths, got {len(a)}, {len(alpha)} and {len(d)}")
        if len(a) == 0:
            raise ValueError("DHTable: a table needs at least one joint, got 0 rows")
        neg = [i + 1 for i, v in enumerate(a) if v < 0]
        if neg:
            raise ValueError(
                f"DHTable.a is a distance (mm) and must be >= 0; rows {neg} (1-based) are negative: "
                f"{[a[i - 1] for i in neg]} (flip the sign of the next x axis instead)")
        wide = [i + 1 for i, v in enumerate(alpha) if abs(v) > math.pi + 1e-12]
        if wide:
            raise ValueError(f"DHTable.alpha must lie in [-pi, pi] rad; rows {wide} (1-based) are outside")
        object.__setattr__(self, "a", a)
        object.__setattr__(self, "alpha", alpha)
        object.__setattr__(self, "d", d)

    @property
    def n(self):
        """Number of joints (rows of the table)."""
        return len(self.a)

    def rows(self):
        """The table as rows (i, a_i mm, alpha_i rad, d_i mm), 1-based i, for printing."""
        return [(i + 1, self.a[i], self.alpha[i], self.d[i]) for i in range(self.n)]


LEG = DHTable(a=(50.0, 100.0, 100.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(0.0, 0.0, 0.0))
"""The seed's leg (report, Table 1): coxa a1 = 50 mm, femur a2 = 100 mm, tibia a3 = 100 mm."""


# --------------------------------------------------------------------- symbolic

def exact_angle(angle, max_denominator=12):
    """An angle in rad as an exact sympy multiple of pi when it is one, else a Float.

    >>> exact_angle(-math.pi / 2)
    -pi/2
    >>> exact_angle(0.3)
    0.300000000000000
    """
    if isinstance(angle, sp.Basic):
        return angle
    frac = Fraction(float(angle) / math.pi).limit_denominator(max_denominator)
    if abs(float(frac) * math.pi - float(angle)) < 1e-12:
        return sp.Rational(frac.numerator, frac.denominator) * sp.pi
    return sp.Float(angle)


def dh_transform(theta, d, a, alpha):
    """The DH link transform A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha), a 4x4 sympy Matrix.

    Arguments may be sympy symbols or numbers (mm, rad).
    Derived in notebooks/01-dh-table.ipynb.

    >>> th = sp.Symbol('theta')
    >>> dh_transform(th, 0, 50, -sp.pi / 2)
    Matrix([
    [cos(theta),  0, -sin(theta), 50*cos(theta)],
    [sin(theta),  0,  cos(theta), 50*sin(theta)],
    [         0, -1,           0,             0],
    [         0,  0,           0,             1]])
    """
    ct, st = sp.cos(theta), sp.sin(theta)
    ca, sa = sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0, sa, ca, d],
        [0, 0, 0, 1],
    ])


def trig_simplify(expr):
    """Simplify a DH-chain expression to the compact form a student writes, fast.

    Three steps, each cheap: expand; sin(q)^2 -> 1 - cos(q)^2 (the Pythagorean
    identity, so sin^2 + cos^2 disappears); then sympy's Fu rule TR10i, which
    folds cos(a)cos(b) - sin(a)sin(b) into cos(a + b); finally factor common
    terms. About 50x faster than ``sympy.simplify`` on the leg.
    Derived in notebooks/02-forward-kinematics.ipynb.

    >>> q1, q2 = sp.symbols('q1 q2')
    >>> trig_simplify(sp.cos(q1)*sp.cos(q2) - sp.sin(q1)*sp.sin(q2) + sp.sin(q1)**2 + sp.cos(q1)**2)
    cos(q1 + q2) + 1
    """
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(trig_simplify)
    expr = sp.expand(expr)
    pyth = {p: 1 - sp.cos(p.base.args[0]) ** 2 for p in expr.atoms(sp.Pow)
            if p.exp == 2 and isinstance(p.base, sp.sin)}
    if pyth:
        expr = sp.expand(expr.xreplace(pyth))
    return sp.factor_terms(TR10i(expr))


def dh_symbols(n):
    """The symbols (q, a, d) of an n-joint chain: q1..qn (rad), a1..an and d1..dn (mm), all real.

    >>> dh_symbols(3)[0]
    (q1, q2, q3)
    """
    q = sp.symbols(f"q1:{n + 1}", real=True)
    a = sp.symbols(f"a1:{n + 1}", real=True)
    d = sp.symbols(f"d1:{n + 1}", real=True)
    return q, a, d


@functools.lru_cache(maxsize=None)
def _symbolic_chain(table, symbolic_lengths):
    q, a_sym, d_sym = dh_symbols(table.n)
    T = sp.eye(4)
    Ts = []
    for i in range(table.n):
        a_i = a_sym[i] if symbolic_lengths else sp.nsimplify(table.a[i])
        if table.d[i] == 0:
            d_i = 0
        else:
            d_i = d_sym[i] if symbolic_lengths else sp.nsimplify(table.d[i])
        A = dh_transform(q[i], d_i, a_i, exact_angle(table.alpha[i]))
        T = trig_simplify(T * A)
        Ts.append(T)
    z = [sp.Matrix([0, 0, 1])] + [T[:3, 2] for T in Ts]
    o = [sp.zeros(3, 1)] + [T[:3, 3] for T in Ts]
    cols = [sp.Matrix.vstack(z[i].cross(o[-1] - o[i]), z[i]) for i in range(table.n)]
    J = trig_simplify(sp.Matrix.hstack(*cols))
    return tuple(Ts), J


def symbolic_transforms(table=LEG):
    """[T_1^0, ..., T_n^0], the frame poses in frame 0 as 4x4 sympy matrices.

    In the symbols q1..qn (rad) and a1..an (mm); d_i appears as a symbol only
    where the table's d_i is non-zero; twists are exact (-pi/2, not -1.5707...).
    Derived in notebooks/02-forward-kinematics.ipynb.

    >>> symbolic_transforms()[0]
    Matrix([
    [cos(q1),  0, -sin(q1), a1*cos(q1)],
    [sin(q1),  0,  cos(q1), a1*sin(q1)],
    [      0, -1,        0,          0],
    [      0,  0,        0,          1]])
    """
    return list(_symbolic_chain(table, True)[0])


def symbolic_jacobian(table=LEG):
    """The 6 x n geometric Jacobian [J_v; J_omega] of the foot, in frame 0.

    Column i is [z_{i-1} x (o_n - o_{i-1}); z_{i-1}] (all joints revolute).
    Rows 1-3: foot linear velocity, mm/s per rad/s; rows 4-6: angular velocity, rad/s per rad/s.
    Same symbols as ``symbolic_transforms``. Derived in notebooks/03-jacobian.ipynb.

    >>> symbolic_jacobian()[:, 0].T
    Matrix([[-(a1 + a2*cos(q2) + a3*cos(q2 + q3))*sin(q1), (a1 + a2*cos(q2) + a3*cos(q2 + q3))*cos(q1), 0, 0, 0, 1]])
    """
    return _symbolic_chain(table, True)[1]


# ---------------------------------------------------------------------- numeric

@functools.lru_cache(maxsize=None)
def _numeric_chain(table):
    """lambdified (frames, foot position, jacobian) of the symbolic chain, the table's numbers put in."""
    Ts, J = _symbolic_chain(table, False)
    q = dh_symbols(table.n)[0]
    f_frames = sp.lambdify(q, [e for T in Ts for e in T[:3, :]], modules="numpy", cse=True)
    f_foot = sp.lambdify(q, list(Ts[-1][:3, 3]), modules="numpy", cse=True)
    f_jac = sp.lambdify(q, list(J), modules="numpy", cse=True)
    return f_frames, f_foot, f_jac


def _check_q(q, table):
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != table.n:
        raise ValueError(f"q must have shape (..., {table.n}) for a {table.n}-joint table, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("q must be finite (rad); found NaN or inf")
    return q


def _evaluate(f, q, table, shape):
    """Call a lambdified chain function on q (..., n); its flat entries fill an array (..., *shape)."""
    q = _check_q(q, table)
    batch = q.shape[:-1]
    columns = np.ascontiguousarray(q.reshape(-1, table.n).T)   # contiguous rows: faster ufuncs
    out = np.empty((math.prod(shape), columns.shape[1]))
    for k, entry in enumerate(f(*columns)):
        out[k] = entry
    # entries first in memory, batch first in the view: no transposing copy of large batches
    out = out.reshape(shape + batch)
    return np.moveaxis(out, tuple(range(len(shape))), tuple(range(-len(shape), 0)))


def frames(q, table=LEG):
    """Poses of frames 0..n in frame 0, shape (..., n + 1, 4, 4); translations in mm.

    Frame 0 is the hip (identity); frame n is the foot. Numeric values of
    ``symbolic_transforms`` (lambdified), vectorised over any leading batch shape.
    Derived in notebooks/01-dh-table.ipynb.

    >>> frames([0, 0, 0])[-1, :3, 3] + 0.0  # + 0.0 turns -0. into 0.
    array([250.,   0.,   0.])
    """
    top = _evaluate(_numeric_chain(table)[0], q, table, (table.n, 3, 4))
    out = np.zeros(top.shape[:-3] + (table.n + 1, 4, 4))
    out[..., 0, :, :] = np.eye(4)
    out[..., 1:, :3, :] = top
    out[..., 1:, 3, 3] = 1.0
    return out


def fk(q, table=LEG):
    """Foot position o_n in frame 0, mm, shape (..., 3), for joint angles q (rad), shape (..., n).

    The translation of ``symbolic_transforms(table)[-1]``, lambdified.
    Derived in notebooks/02-forward-kinematics.ipynb.

    >>> fk([0, 0, 0]) + 0.0
    array([250.,   0.,   0.])
    >>> fk(np.zeros((4, 5, 3))).shape
    (4, 5, 3)
    """
    return _evaluate(_numeric_chain(table)[1], q, table, (3,))


def jacobian(q, table=LEG):
    """Geometric Jacobian [J_v; J_omega] of the foot in frame 0, shape (..., 6, n).

    J_v in mm/rad, J_omega dimensionless (rad/s per rad/s). Numeric values of
    ``symbolic_jacobian`` (lambdified), vectorised over any leading batch shape.
    Derived in notebooks/03-jacobian.ipynb.

    >>> jacobian([0, 0, 0]) + 0.0
    array([[   0.,    0.,    0.],
           [ 250.,    0.,    0.],
           [   0., -200., -100.],
           [   0.,    0.,    0.],
           [   0.,    1.,    1.],
           [   1.,    0.,    0.]])
    """
    return _evaluate(_numeric_chain(table)[2], q, table, (6, table.n))


# --------------------------------------------------------------------------- IK

def _check_ik_table(table):
    ok = (table.n == 3 and abs(table.alpha[0] + math.pi / 2) < 1e-12
          and table.alpha[1] == 0 and table.alpha[2] == 0 and table.d[1] == 0 and table.d[2] == 0)
    if not ok:
        raise ValueError("ik: the closed form is for a 3-joint leg with alpha = (-pi/2, 0, 0) "
                         f"and d2 = d3 = 0 (d1 free); got a={table.a}, alpha={table.alpha}, d={table.d}")


def reach_range(table=LEG):
    """(r_min, r_max) mm: the distances from joint 2 that the foot can reach, |a2 - a3| and a2 + a3.

    >>> reach_range()
    (0.0, 200.0)
    """
    _check_ik_table(table)
    return abs(table.a[1] - table.a[2]), table.a[1] + table.a[2]


def ik(p, table=LEG, knee="up"):
    """Closed-form inverse kinematics: joint angles q (rad), shape (..., 3), that put the foot at p.

    Parameters
    ----------
    p : array (..., 3), mm, foot position in frame 0 (the hip frame, z0 along joint 1).
    knee : "up" (q3 >= 0: the knee above the hip-foot line, the usual hexapod stance)
           or "down" (q3 <= 0).

    The hip angle is q1 = atan2(y, x): the coxa points at the foot. The other
    hip branch, q1 + pi, asks the leg to reach back over its own hip and is
    left as an exercise.
    Raises ValueError naming the target and the reachable range when p is out of
    reach or not finite. Derived in notebooks/01-dh-table.ipynb (workspace) and
    checked against ``fk`` in tests/test_kinematics.py.

    >>> ik([150, 0, -100]).round(4)  # knee up: femur level, tibia straight down
    array([0.    , 0.    , 1.5708])
    >>> ik([500, 0, 0])
    Traceback (most recent call last):
    ...
    ValueError: ik: target p[()] = [500.0, 0.0, 0.0] mm is out of reach: it is 450.0 mm from joint 2, the leg reaches 0.0 to 200.0 mm
    """
    _check_ik_table(table)
    if knee not in ("up", "down"):
        raise ValueError(f"ik: knee must be 'up' or 'down', got {knee!r}")
    p = np.asarray(p, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 3:
        raise ValueError(f"ik: p must have shape (..., 3) in mm, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        idx = tuple(int(i) for i in np.argwhere(~np.all(np.isfinite(p), axis=-1))[0])
        raise ValueError(f"ik: target p[{idx}] = {p[idx].tolist()} mm is not finite")
    a1, a2, a3 = table.a
    x, y, z = np.moveaxis(p, -1, 0)
    q1 = np.arctan2(y, x)
    r = np.hypot(x, y) - a1           # along the coxa, in the leg plane
    h = table.d[0] - z                # downward from joint 2
    dist = np.hypot(r, h)
    lo, hi = reach_range(table)
    tol = 1e-9 * hi
    out = (dist > hi + tol) | (dist < lo - tol)
    if np.any(out):
        idx = tuple(int(i) for i in np.argwhere(out)[0]) if out.ndim else ()
        raise ValueError(
            f"ik: target p[{idx}] = {np.round(p[idx], 6).tolist()} mm is out of reach: it is "
            f"{float(np.round(dist[idx], 6))} mm from joint 2, the leg reaches {lo} to {hi} mm")
    c3 = np.clip((dist ** 2 - a2 ** 2 - a3 ** 2) / (2 * a2 * a3), -1.0, 1.0)
    q3 = np.arccos(c3) * (1.0 if knee == "up" else -1.0)
    q2 = np.arctan2(h, r) - np.arctan2(a3 * np.sin(q3), a2 + a3 * np.cos(q3))
    return np.stack([q1, q2, q3], axis=-1)


# -------------------------------------------------------------------- Pinocchio


# ----------------------------------------------------------------------- motion


# ----------------------------------------------------------------------- viewer


# ---------------------------------------------------------------------- hexapod
