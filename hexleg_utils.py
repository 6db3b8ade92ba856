"""hexleg_utils: the shared helper of the hexleg course.

Only what two notebooks or the tests need. The teaching happens in the
notebooks; every function here names the notebook that derives it.

Units: millimetres and radians everywhere, as in the seed report.
Pinocchio models, URDF and Meshcat scenes are in metres; the conversion
happens at those boundaries only, through ``MM_TO_M``.

Convention: standard Denavit-Hartenberg (Spong),
A_i = Rz(theta_i) . Tz(d_i) . Tx(a_i) . Rx(alpha_i), with theta_i = q_i.

Sections, in derivation order: DH -> symbolic -> export -> numeric -> IK ->
plots -> Pinocchio -> motion -> viewer -> hexapod.
"""

from __future__ import annotations

import functools
import math
import pathlib
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np
import sympy as sp
from sympy.simplify.fu import TR10i

__all__ = [
    "MM_TO_M", "DHTable", "LEG",
    "exact_angle", "dh_transform", "trig_simplify", "dh_symbols", "symbolic_transforms", "symbolic_jacobian",
    "latex_code", "numpy_code", "matlab_code", "matlab_function_block",
    "frames", "fk", "jacobian",
    "reach_range", "ik",
    "draw_leg", "leg_axes", "zoom_leg_axes",
    "LinkSolid", "LINK_SOLIDS", "JOINT_SOLID", "FOOT_SOLID", "URDF_JOINT_LIMITS", "link_solids",
    "pinocchio_model", "pinocchio_geometry", "to_urdf",
    "JOINT_LIMITS", "STANCE_FOOT", "dls_damping", "joint_rates", "resolved_rate", "step_path", "leg_step",
    "start_viewer", "viewer_running", "stop_viewer", "leg_solid_poses", "add_leg", "pose_leg",
    "add_ground", "add_triad", "add_path", "frame_camera", "animate", "animate_leg", "export_html",
    "HEXAPOD_LEG_NAMES", "HEXAPOD_TRIPODS", "HEXAPOD_BODY_MM", "HEXAPOD_HIPS", "hexapod_mounts",
    "body_pose", "TripodGait", "hexapod_feet", "tripod_gait", "support_margin", "stance_footholds",
    "fit_body_pose", "add_hexapod", "animate_hexapod",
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
        """The table as rows (i, a_i mm, alpha_i rad, d_i mm), 1-based i, for printing.

        >>> LEG.rows()[0]
        (1, 50.0, -1.5707963267948966, 0.0)
        """
        return [(i + 1, self.a[i], self.alpha[i], self.d[i]) for i in range(self.n)]


LEG = DHTable(a=(50.0, 100.0, 100.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(0.0, 0.0, 0.0))
"""The seed's leg (report, Table 1): coxa a1 = 50 mm, femur a2 = 100 mm, tibia a3 = 100 mm."""


# --------------------------------------------------------------------- symbolic

def exact_angle(angle, max_denominator=12):
    """An angle in rad as an exact sympy multiple of pi when it is one, else a Float.

    Derived in notebooks/01-dh-table.ipynb.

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

    Four steps, each cheap: expand; sin(q)^2 -> 1 - cos(q)^2 (the Pythagorean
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

    Derived in notebooks/01-dh-table.ipynb.

    >>> dh_symbols(3)[0]
    (q1, q2, q3)
    """
    q = sp.symbols(f"q1:{n + 1}", real=True)
    a = sp.symbols(f"a1:{n + 1}", real=True)
    d = sp.symbols(f"d1:{n + 1}", real=True)
    return q, a, d


@functools.lru_cache(maxsize=None)
def _symbolic_chain(table, symbolic_lengths, simplify=True):
    q, a_sym, d_sym = dh_symbols(table.n)
    tidy = trig_simplify if simplify else (lambda M: M)
    T = sp.eye(4)
    Ts = []
    for i in range(table.n):
        a_i = a_sym[i] if symbolic_lengths else sp.nsimplify(table.a[i])
        if table.d[i] == 0:
            d_i = 0
        else:
            d_i = d_sym[i] if symbolic_lengths else sp.nsimplify(table.d[i])
        A = dh_transform(q[i], d_i, a_i, exact_angle(table.alpha[i]))
        T = tidy(T * A)
        Ts.append(T)
    z = [sp.Matrix([0, 0, 1])] + [T[:3, 2] for T in Ts]
    o = [sp.zeros(3, 1)] + [T[:3, 3] for T in Ts]
    cols = [sp.Matrix.vstack(z[i].cross(o[-1] - o[i]), z[i]) for i in range(table.n)]
    J = tidy(sp.Matrix.hstack(*cols))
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


# ---------------------------------------------------------------------- export
# (code generation: LaTeX, NumPy, MATLAB/Octave; notebook 03)

def _table_values(table):
    """{a_i / d_i symbol: its value in mm} for the symbols ``symbolic_transforms`` uses."""
    _, a_sym, d_sym = dh_symbols(table.n)
    values = dict(zip(a_sym, table.a))
    values.update({d_sym[i]: table.d[i] for i in range(table.n) if table.d[i] != 0})
    return values


def _number(value):
    """A float as the shortest text that reads back exactly: 50.0 -> '50', 0.1 -> '0.1'."""
    return repr(int(value)) if float(value).is_integer() else repr(float(value))


def _check_export(matrix, name, where):
    if not isinstance(matrix, sp.MatrixBase):
        raise ValueError(f"{where}: matrix must be a sympy Matrix, got {type(matrix).__name__}")
    if not (name.isidentifier() and name.isascii()):
        raise ValueError(f"{where}: name must be a valid identifier (letters, digits, _), got {name!r}")


def latex_code(matrix, name):
    r"""LaTeX source ``name = [matrix]`` of a sympy matrix, ready to paste into a report.

    >>> q1 = sp.Symbol('q1')
    >>> latex_code(sp.Matrix([[sp.cos(q1), 0]]), 'v')
    'v = \\left[\\begin{matrix}\\cos{\\left(q_{1} \\right)} & 0\\end{matrix}\\right]'

    Derived in notebooks/03-jacobian.ipynb.
    """
    if not isinstance(matrix, sp.MatrixBase):
        raise ValueError(f"latex_code: matrix must be a sympy Matrix, got {type(matrix).__name__}")
    return f"{name} = {sp.latex(matrix)}"


def numpy_code(matrix, name, table=LEG):
    """Python source of ``def name(q1, ..., qn, a1=..., ...)`` returning the matrix as a NumPy array.

    The entries are sympy's NumPy printing of ``matrix`` (in the symbols of
    ``symbolic_transforms``); the link lengths (mm) default to ``table``'s.
    The function takes scalar joint angles (rad) and needs ``import numpy as np``.
    Derived in notebooks/03-jacobian.ipynb.

    >>> q1, a1 = sp.symbols('q1 a1', real=True)
    >>> print(numpy_code(sp.Matrix([[a1 * sp.cos(q1)], [0]]), 'x_of_q', DHTable(a=(50,), alpha=(0,))))
    def x_of_q(q1, a1=50):
        return np.array([
            [a1*np.cos(q1)],
            [0],
        ])
    """
    from sympy.printing.numpy import NumPyPrinter
    _check_export(matrix, name, "numpy_code")
    q = dh_symbols(table.n)[0]
    values = _table_values(table)
    unknown = matrix.free_symbols - set(q) - set(values)
    if unknown:
        raise ValueError(f"numpy_code: the matrix has symbols {sorted(map(str, unknown))} that are neither "
                         f"joint angles {[str(s) for s in q]} nor lengths of the table {[str(s) for s in values]}")
    lengths = [(s, v) for s, v in values.items() if s in matrix.free_symbols]
    args = [str(s) for s in q] + [f"{s}={_number(v)}" for s, v in lengths]
    printer = NumPyPrinter()
    rows = ["        [" + ", ".join(printer.doprint(e) for e in matrix.row(i)) + "],"
            for i in range(matrix.rows)]
    body = "\n".join(rows).replace("numpy.", "np.")
    return f"def {name}({', '.join(args)}):\n    return np.array([\n{body}\n    ])"


def matlab_code(matrix, name):
    """MATLAB/Octave source ``name = [...; ...];`` of a sympy matrix, one matrix row per line.

    Entries are ``sympy.octave_code`` (element-wise ``.*``, so a line also
    evaluates on arrays of configurations). Derived in notebooks/03-jacobian.ipynb.

    >>> q1, a1 = sp.symbols('q1 a1')
    >>> print(matlab_code(sp.Matrix([[a1 * sp.cos(q1), 0], [0, 1]]), 'M'))
    M = [a1.*cos(q1), 0;
         0, 1];
    """
    _check_export(matrix, name, "matlab_code")
    indent = " " * (len(name) + 4)
    rows = [", ".join(sp.octave_code(e) for e in matrix.row(i)) for i in range(matrix.rows)]
    return f"{name} = [" + (";\n" + indent).join(rows) + "];"


def matlab_function_block(table=LEG):
    """Source of a Simulink MATLAB Function block ``y = fcn(u)``: the seed's Algorithm 2, regenerated.

    Same interface as the seed's block: u = [q1 ... qn dx dy dz] (joint angles
    in rad, wanted foot velocity in frame 0 in mm/s); y = pinv(jac) * [dx; dy;
    dz; 0; 0; 0] (joint rates, rad/s), with ``jac`` the 6 x n geometric Jacobian
    printed from ``symbolic_jacobian(table)`` and the link lengths (mm) assigned
    from ``table`` at the top. Runs unchanged in GNU Octave (tests/test_export.py).
    Derived in notebooks/03-jacobian.ipynb.

    >>> print(matlab_function_block().splitlines()[0])
    function y = fcn(u)
    >>> print(matlab_function_block().splitlines()[-2])
    y = pinv(jac) * [dx; dy; dz; 0; 0; 0];
    """
    n = table.n
    q = dh_symbols(n)[0]
    lengths = "; ".join(f"{s} = {_number(v)}" for s, v in _table_values(table).items()) + ";"
    joints = "; ".join(f"{s} = u({i + 1})" for i, s in enumerate(q)) + ";"
    rates = f"dx = u({n + 1}); dy = u({n + 2}); dz = u({n + 3});"
    return "\n".join([
        "function y = fcn(u)",
        f"% u = [{' '.join(map(str, q))} dx dy dz]: joint angles (rad), wanted foot velocity in frame 0 (mm/s).",
        "% y = joint rates (rad/s). jac = geometric Jacobian [Jv; Jw] of the foot in frame 0,",
        "% generated by hexleg_utils.matlab_function_block (notebooks/03-jacobian.ipynb).",
        lengths,
        joints,
        rates,
        matlab_code(symbolic_jacobian(table), "jac"),
        "y = pinv(jac) * [dx; dy; dz; 0; 0; 0];",
        "end",
    ])


# ---------------------------------------------------------------------- numeric

def _half_angle_sin(x):
    # sin x = 2t / (1 + t^2), t = tan(x/2): one tan is ~3x cheaper than numpy's float64 sin (no SIMD
    # kernel for it); within 1e-15 of np.sin (tests/test_kinematics.py). Plain floats take math.sin.
    if isinstance(x, float):
        return math.sin(x)
    t = np.tan(0.5 * x)
    return 2 * t / (1 + t * t)


def _half_angle_cos(x):
    # cos x = (1 - t^2) / (1 + t^2), t = tan(x/2)
    if isinstance(x, float):
        return math.cos(x)
    t2 = np.tan(0.5 * x) ** 2
    return (1 - t2) / (1 + t2)


_TRIG = [{"sin": _half_angle_sin, "cos": _half_angle_cos}, "numpy"]


@functools.lru_cache(maxsize=None)
def _numeric_chain(table):
    """lambdified (frames, foot position, jacobian) of the symbolic chain, the table's numbers put in.

    Tables whose twists are exact multiples of pi (the leg) are simplified first: shorter code, faster
    evaluation. Others (random twists) skip the simplification, which would cost seconds and gain little.
    Each callable takes q1..qn (floats or arrays) and returns the flat list of entries.
    """
    exact = not any(isinstance(exact_angle(al), sp.Float) for al in table.alpha)
    Ts, J = _symbolic_chain(table, False, simplify=exact)
    q = dh_symbols(table.n)[0]
    f_frames = sp.lambdify(q, [e for T in Ts for e in T[:3, :]], modules=_TRIG, cse=True)
    f_foot = sp.lambdify(q, list(Ts[-1][:3, 3]), modules=_TRIG, cse=True)
    f_jac = sp.lambdify(q, list(J), modules=_TRIG, cse=True)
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

    Derived in notebooks/01-dh-table.ipynb (section 8, the leg plane).

    >>> reach_range()
    (0.0, 200.0)
    """
    _check_ik_table(table)
    return abs(table.a[1] - table.a[2]), table.a[1] + table.a[2]


def _leg_plane(p, table):
    """Foot positions p (..., 3) mm, frame 0, seen from joint 2 in the leg plane: (r, h, dist, out).

    r along the coxa and h downward (mm), dist = hypot(r, h) (mm), out (bool): dist outside
    ``reach_range`` by more than 1e-9 of r_max (rounding). The one reach test of ik, resolved_rate
    and tripod_gait.
    """
    x, y, z = np.moveaxis(p, -1, 0)
    r = np.hypot(x, y) - table.a[0]
    h = table.d[0] - z
    dist = np.hypot(r, h)
    lo, hi = reach_range(table)
    tol = 1e-9 * hi
    return r, h, dist, (dist > hi + tol) | (dist < lo - tol)


def ik(p, table=LEG, knee="up"):
    """Closed-form inverse kinematics: joint angles q (rad), shape (..., 3), that put the foot at p.

    Parameters
    ----------
    p : array (..., 3), mm, foot position in frame 0 (the hip frame, z0 along joint 1).
    knee : "up" (q3 >= 0: the knee above the hip-foot line, the usual hexapod stance)
           or "down" (q3 <= 0).

    The hip angle is q1 = atan2(y, x): the coxa points at the foot. The other
    hip branch, q1 + pi, has the leg reach back over its own hip; ik does not
    return it.
    Raises ValueError naming the target and the reachable range when p is out of
    reach or not finite. Derived in notebooks/01-dh-table.ipynb (section 8, the leg
    plane) and checked against ``fk`` in tests/test_kinematics.py.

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
    _, a2, a3 = table.a
    q1 = np.arctan2(p[..., 1], p[..., 0])
    r, h, dist, out = _leg_plane(p, table)
    if np.any(out):
        lo, hi = reach_range(table)
        idx = tuple(int(i) for i in np.argwhere(out)[0]) if out.ndim else ()
        raise ValueError(
            f"ik: target p[{idx}] = {np.round(p[idx], 6).tolist()} mm is out of reach: it is "
            f"{float(np.round(dist[idx], 6))} mm from joint 2, the leg reaches {lo} to {hi} mm")
    c3 = np.clip((dist ** 2 - a2 ** 2 - a3 ** 2) / (2 * a2 * a3), -1.0, 1.0)
    q3 = np.arccos(c3) * (1.0 if knee == "up" else -1.0)
    q2 = np.arctan2(h, r) - np.arctan2(a3 * np.sin(q3), a2 + a3 * np.cos(q3))
    return np.stack([q1, q2, q3], axis=-1)


# ------------------------------------------------------------------------ plots
# (matplotlib drawing of the leg and its frames; notebooks 01-03)

_TRIAD_COLORS = ("tab:red", "tab:green", "tab:blue")   # x, y, z axes of a frame
_frames_of = frames   # draw_leg's `frames` flag shadows the function inside it


def _is_positive_number(x):
    """True for a finite real number > 0 (not a string, not a bool): lengths, zooms, rates."""
    return (isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool)
            and math.isfinite(x) and x > 0)


def draw_leg(ax, q, table=LEG, frames=True, triad_mm=30.0, color="C0", label=None):
    """Draw the leg at one configuration q on a 3D matplotlib axes, in frame 0 (mm).

    Parameters
    ----------
    ax : a 3D axes (``fig.add_subplot(projection="3d")``).
    q : array (n,), rad, the joint angles.
    frames : also draw each frame i = 0..n as a triad x (red), y (green), z (blue)
             of length ``triad_mm`` (mm) with the text label "i" at its origin.
    color, label : colour and legend label of the links.

    Returns a dict of the artists: "links" (one Line3D through the frame origins
    o_0..o_n, i.e. ``frames(q)[:, :3, 3]``, joints as dots), "triads" (per frame a
    tuple of 3 Line3D, x y z) and "labels" (per frame a Text); the last two are
    empty when ``frames=False``. Limits and axis labels are left to ``leg_axes``.
    Derived in notebooks/01-dh-table.ipynb.

    >>> from matplotlib.figure import Figure
    >>> ax = Figure().add_subplot(projection="3d")
    >>> art = draw_leg(ax, [0, 0, 0])
    >>> np.array(art["links"].get_data_3d()).T + 0.0  # o_0..o_3 at home, mm
    array([[  0.,   0.,   0.],
           [ 50.,   0.,   0.],
           [150.,   0.,   0.],
           [250.,   0.,   0.]])
    >>> len(art["triads"]), [t.get_text() for t in art["labels"]]
    (4, ['0', '1', '2', '3'])
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (table.n,):
        raise ValueError(f"draw_leg: q must have shape ({table.n},) (one configuration, rad), got shape {q.shape}")
    if frames and not _is_positive_number(triad_mm):
        raise ValueError(f"draw_leg: triad_mm must be a positive length in mm, got {triad_mm!r}")
    T = _frames_of(q, table)
    o = T[:, :3, 3]
    (links,) = ax.plot(o[:, 0], o[:, 1], o[:, 2], "-o", color=color, lw=3, ms=5, label=label)
    triads, labels = [], []
    if frames:
        for i, Ti in enumerate(T):
            ends = o[i] + triad_mm * Ti[:3, :3].T          # rows: tips of x_i, y_i, z_i
            triads.append(tuple(
                ax.plot(*np.stack([o[i], tip]).T, color=c, lw=1.5)[0]
                for tip, c in zip(ends, _TRIAD_COLORS)))
            labels.append(ax.text(*(o[i] - 0.25 * triad_mm * Ti[:3, 2]), str(i), fontsize=9))
    return {"links": links, "triads": triads, "labels": labels}


def leg_axes(ax, table=LEG, title=None):
    """Prepare a 3D axes for the leg in frame 0: labels in mm, equal aspect, the whole reach in view.

    The limits are a cube of half-width sum(a) + sum(|d|) (mm) centred on the hip,
    so every configuration fits and one mm is the same length on x0, y0 and z0.
    Returns ax. Derived in notebooks/01-dh-table.ipynb.

    >>> from matplotlib.figure import Figure
    >>> ax = leg_axes(Figure().add_subplot(projection="3d"), title="home pose")
    >>> [float(v) for v in ax.get_xlim()], ax.get_zlabel()
    ([-250.0, 250.0], 'z0 (mm)')
    """
    half = float(sum(table.a) + sum(abs(d) for d in table.d))
    for axis in "xyz":
        getattr(ax, f"set_{axis}lim")(-half, half)
        getattr(ax, f"set_{axis}label")(f"{axis}0 (mm)")
    ax.set_box_aspect((1, 1, 1))
    if title is not None:
        ax.set_title(title)
    return ax


def zoom_leg_axes(ax, points_mm, margin_mm=40.0):
    """Zoom a 3D axes onto some points (frame 0, mm), keeping equal aspect: returns ax.

    The limits become one cube, centred on the middle of the points' bounding box, with
    half-width half its largest side plus ``margin_mm``; so one mm stays the same length
    on x0, y0 and z0 (use after ``leg_axes``, e.g. with ``frames(q)[:, :3, 3]``).
    Derived in notebooks/01-dh-table.ipynb.

    >>> from matplotlib.figure import Figure
    >>> ax = zoom_leg_axes(leg_axes(Figure().add_subplot(projection="3d")), frames([0, 0, 0])[:, :3, 3])
    >>> [[float(v) for v in lim] for lim in (ax.get_xlim(), ax.get_ylim(), ax.get_zlim())]
    [[-40.0, 290.0], [-165.0, 165.0], [-165.0, 165.0]]
    >>> zoom_leg_axes(ax, [[0.0, 0.0, float("nan")]])
    Traceback (most recent call last):
    ...
    ValueError: zoom_leg_axes: points_mm must be finite points of shape (..., 3) in mm, got shape (1, 3)
    """
    p = np.asarray(points_mm, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 3 or p.size == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"zoom_leg_axes: points_mm must be finite points of shape (..., 3) in mm, got shape "
                         f"{np.shape(points_mm)}")
    if not _is_positive_number(margin_mm):
        raise ValueError(f"zoom_leg_axes: margin_mm must be a positive length in mm, got {margin_mm!r}")
    p = p.reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre, half = (lo + hi) / 2, float((hi - lo).max()) / 2 + margin_mm
    from matplotlib.ticker import MaxNLocator
    for axis, c in zip("xyz", centre):
        getattr(ax, f"set_{axis}lim")(c - half, c + half)
        getattr(ax, f"{axis}axis").set_major_locator(MaxNLocator(4))   # few ticks: labels do not overlap
    ax.set_box_aspect((1, 1, 1))
    return ax


# -------------------------------------------------------------------- Pinocchio

@dataclass(frozen=True)
class LinkSolid:
    """The simple solid that stands for one link (or a joint housing, or the foot).

    name : str -- the link / body name ("coxa", "femur", "tibia"; "joint", "foot").
    shape : "tube" (hollow circular cylinder), "cylinder" (solid) or "sphere".
    diameter_mm : float, mm -- outer diameter.
    wall_mm : float, mm -- wall thickness of a tube (None for solids).
    length_mm : float, mm -- length of a cylinder; None for a link tube, whose length
        comes from the table: it runs from o_{i-1} to o_i (the frame origins of
        ``frames``), length hypot(a_i, d_i).
    density_kg_m3 : float, kg/m^3 -- material density (None: visual only, no mass).
    material : str -- what the density is.
    rgba : (r, g, b, a), each in [0, 1] -- colour, shared by Pinocchio, URDF and Meshcat.
    Derived in notebooks/04-pinocchio-crosscheck.ipynb.

    >>> LINK_SOLIDS[1].name, LINK_SOLIDS[1].diameter_mm, LINK_SOLIDS[1].wall_mm
    ('femur', 20.0, 2.0)
    """

    name: str
    shape: str
    diameter_mm: float
    wall_mm: float
    length_mm: float
    density_kg_m3: float
    material: str
    rgba: tuple


LINK_SOLIDS = (
    LinkSolid("coxa", "tube", 24.0, 2.0, None, 2700.0, "aluminium 6061 tube", (0.85, 0.33, 0.10, 1.0)),
    LinkSolid("femur", "tube", 20.0, 2.0, None, 2700.0, "aluminium 6061 tube", (0.00, 0.45, 0.74, 1.0)),
    LinkSolid("tibia", "tube", 16.0, 1.5, None, 2700.0, "aluminium 6061 tube", (0.47, 0.67, 0.19, 1.0)),
)
"""Link i of the leg is an aluminium tube from o_{i-1} to o_i (orange coxa, blue femur, green tibia).

Its mass, centre of mass (the tube's midpoint) and inertia go into ``pinocchio_model``
and ``to_urdf``. A table with n != 3 rows uses LINK_SOLIDS[i % 3] for row i,
renamed "link1".."linkn".
"""

JOINT_SOLID = LinkSolid("joint", "cylinder", 30.0, None, 36.0, None, "servo housing (visual only)",
                        (0.25, 0.25, 0.25, 1.0))
"""Joint i's housing: a dark-grey cylinder centred at o_{i-1}, its axis along z_{i-1}; no mass."""

FOOT_SOLID = LinkSolid("foot", "sphere", 16.0, None, None, None, "rubber foot pad (visual only)",
                       (0.10, 0.10, 0.10, 1.0))
"""The foot: a black sphere centred at o_n (the foot point); no mass."""

URDF_JOINT_LIMITS = (-math.pi, math.pi, 10.0, 10.0)
"""(lower rad, upper rad, effort N*m, velocity rad/s) of every joint in the Pinocchio model and
the URDF. URDF requires them; these are placeholders wide enough for any q in [-pi, pi]
(the servo travel the motion lesson enforces is ``JOINT_LIMITS``)."""


def link_solids(table=LEG):
    """The n ``LinkSolid`` s of a table's links: LINK_SOLIDS for a 3-row table, else
    LINK_SOLIDS[i % 3] renamed "link1".."linkn".

    Derived in notebooks/04-pinocchio-crosscheck.ipynb.

    >>> [s.name for s in link_solids()]
    ['coxa', 'femur', 'tibia']
    >>> [s.name for s in link_solids(DHTable(a=(1, 2), alpha=(0, 0)))]
    ['link1', 'link2']
    """
    if not isinstance(table, DHTable):
        raise ValueError(f"expected a DHTable, got {type(table).__name__}")
    if table.n == len(LINK_SOLIDS):
        return LINK_SOLIDS
    return tuple(replace(LINK_SOLIDS[i % 3], name=f"link{i + 1}") for i in range(table.n))


def _solid_m(solid):
    """(outer radius, inner radius, length) of a ``LinkSolid`` in metres; None where the solid has none."""
    r_out = solid.diameter_mm / 2 * MM_TO_M
    r_in = None if solid.wall_mm is None else r_out - solid.wall_mm * MM_TO_M
    length = None if solid.length_mm is None else solid.length_mm * MM_TO_M
    return r_out, r_in, length


@functools.lru_cache(maxsize=None)
def _dh_row_m(table, i):
    """Tz(d_i) Tx(a_i) Rx(alpha_i) = ``dh_transform(0, d_i, a_i, alpha_i)`` of row i (0-based), (4, 4),
    translation in metres: DH frame i in the body frame of joint i (the q-independent part of A_i).
    Cached (sympy is slow to build it), so read-only."""
    T = np.array(dh_transform(0, table.d[i], table.a[i], table.alpha[i]), dtype=float)
    T[:3, 3] *= MM_TO_M
    T.setflags(write=False)
    return T


def _link_geometry_m(table):
    """Per link, in metres and in the body frame of joint i (frame i-1 turned by q_i about z_{i-1}):
    (solid, length L, segment end (a_i, 0, d_i), mass kg, COM, 3x3 inertia at the COM kg*m^2)."""
    out = []
    for i, solid in enumerate(link_solids(table)):
        end = _dh_row_m(table, i)[:3, 3]                     # (a_i, 0, d_i), m
        length = math.hypot(end[0], end[2])
        if length == 0.0:
            raise ValueError(
                f"pinocchio_model / to_urdf: row {i + 1} has a = d = 0, so link {solid.name!r} has no length for its "
                f"solid (a tube from o_{i} to o_{i + 1}); a Pinocchio/URDF leg needs hypot(a_i, d_i) > 0 mm")
        r_out, r_in, _ = _solid_m(solid)
        mass = solid.density_kg_m3 * math.pi * (r_out ** 2 - r_in ** 2) * length
        u = end / length                                     # tube axis, body frame
        i_axial = mass / 2 * (r_out ** 2 + r_in ** 2)
        i_transverse = mass / 12 * (3 * (r_out ** 2 + r_in ** 2) + length ** 2)
        inertia = i_transverse * (np.eye(3) - np.outer(u, u)) + i_axial * np.outer(u, u)
        out.append((solid, length, end, mass, end / 2, inertia))
    return out


def _dh_placement_m(table, i):
    """``_dh_row_m(table, i)`` as a pin.SE3 (metres)."""
    import pinocchio as pin
    return pin.SE3(_dh_row_m(table, i))


def pinocchio_model(table=LEG):
    """The leg as a Pinocchio model, in SI units (m, kg): ``(model, foot_frame_id)``.

    Joint i (named "joint1".."jointn") is revolute about its local z; it sits at DH frame i-1,
    so its placement in joint i-1 is Tz(d_{i-1}) Tx(a_{i-1}) Rx(alpha_{i-1}) (identity for
    i = 1) and A_i = (that placement) Rz(q_i): the model's q is the table's q (rad).
    The world frame is DH frame 0 (the hip), gravity -9.81 m/s^2 along z_0.
    Link i carries the mass, centre of mass and inertia of its ``link_solids(table)[i]``, a
    tube from o_{i-1} to o_i. Frames: "frame0".."framen" (the DH frames, OP_FRAME), a body
    frame per link, and "foot" (OP_FRAME, = DH frame n, origin at the foot point).
    The table's mm become metres here, through MM_TO_M, and nowhere else.
    Raises ValueError for a row with a_i = d_i = 0 (no length for a solid).
    Derived in notebooks/04-pinocchio-crosscheck.ipynb.

    >>> model, foot = pinocchio_model()
    >>> model.nq, model.frames[foot].name, [model.names[j] for j in range(1, model.njoints)]
    (3, 'foot', ['joint1', 'joint2', 'joint3'])
    """
    import pinocchio as pin
    links = _link_geometry_m(table)
    lower, upper, effort, velocity = URDF_JOINT_LIMITS
    model = pin.Model()
    model.name = "hexleg"
    parent_frame = model.addFrame(pin.Frame("frame0", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    joint = 0
    for i, (solid, _, _, mass, com, inertia) in enumerate(links):
        placement = pin.SE3.Identity() if i == 0 else _dh_placement_m(table, i - 1)
        joint = model.addJoint(joint, pin.JointModelRZ(), placement, f"joint{i + 1}",
                               np.array([effort]), np.array([velocity]), np.array([lower]), np.array([upper]))
        model.appendBodyToJoint(joint, pin.Inertia(mass, com, inertia), pin.SE3.Identity())
        parent_frame = model.addBodyFrame(solid.name, joint, pin.SE3.Identity(), parent_frame)
        model.addFrame(pin.Frame(f"frame{i + 1}", joint, parent_frame, _dh_placement_m(table, i),
                                 pin.FrameType.OP_FRAME))
    foot = model.addFrame(pin.Frame("foot", joint, parent_frame, _dh_placement_m(table, table.n - 1),
                                    pin.FrameType.OP_FRAME))
    return model, foot


def pinocchio_geometry(table=LEG):
    """The leg's visual ``pin.GeometryModel`` (metres), matching ``pinocchio_model(table)``.

    One object per link (its name, a cylinder of the tube's outer diameter from o_{i-1} to
    o_i), per joint ("joint1".."jointn", JOINT_SOLID centred at o_{i-1} along z_{i-1}) and
    "foot" (FOOT_SOLID at o_n); colours (meshColor, rgba) from the solids.
    Derived in notebooks/04-pinocchio-crosscheck.ipynb (the solids, seen there as the URDF's visuals;
    tests/test_pinocchio.py checks that the two agree). The viewer (notebook 06) does not use it: it
    places the same solids with ``leg_solid_poses``.

    >>> [g.name for g in pinocchio_geometry().geometryObjects]
    ['joint1', 'coxa', 'joint2', 'femur', 'joint3', 'tibia', 'foot']
    """
    import coal
    import pinocchio as pin
    model, foot = pinocchio_model(table)
    geom = pin.GeometryModel()
    housing_r, _, housing_len = _solid_m(JOINT_SOLID)

    def add(name, joint, frame, placement, shape, solid):
        obj = pin.GeometryObject(name, joint, frame, placement, shape)
        obj.meshColor = np.array(solid.rgba, dtype=float)
        geom.addGeometryObject(obj)

    for i, (solid, length, end, *_) in enumerate(_link_geometry_m(table)):
        joint, frame = i + 1, model.getFrameId(solid.name)
        add(f"joint{i + 1}", joint, frame, pin.SE3.Identity(), coal.Cylinder(housing_r, housing_len), JOINT_SOLID)
        tilt = math.atan2(end[0], end[2])                # Ry(tilt) turns the cylinder's z onto the tube axis
        add(solid.name, joint, frame, pin.SE3(pin.utils.rotate("y", tilt), end / 2),
            coal.Cylinder(_solid_m(solid)[0], length), solid)
    add("foot", table.n, foot, model.frames[foot].placement, coal.Sphere(_solid_m(FOOT_SOLID)[0]), FOOT_SOLID)
    return geom


def to_urdf(table=LEG):
    """URDF text of the leg (metres, kg), the same model as ``pinocchio_model(table)``.

    Links: "hip" (DH frame 0, massless), one per row (``link_solids`` names, inertial =
    the tube's mass, COM and inertia; visuals = tube and joint housing with their rgba), and
    "foot" (massless, fixed at DH frame n, foot sphere visual). Joints "joint1".."jointn" are
    "revolute" about z (limits URDF_JOINT_LIMITS), origin xyz/rpy = Tz(d)Tx(a)Rx(alpha) of the row
    before; "foot_joint" is fixed. Numbers are written with repr, so they round-trip exactly.
    ``pin.buildModelFromXML(to_urdf(table))`` gives the kinematics and inertias of
    ``pinocchio_model(table)``. Derived in notebooks/04-pinocchio-crosscheck.ipynb.

    >>> text = to_urdf()
    >>> text.splitlines()[0], '<link name="foot">' in text
    ('<?xml version="1.0"?>', True)
    """
    links = _link_geometry_m(table)
    lower, upper, effort, velocity = URDF_JOINT_LIMITS

    def num(*values):
        return " ".join(repr(float(v)) for v in values)

    def material(solid):
        return f'<material name="{solid.name}_colour"><color rgba="{num(*solid.rgba)}"/></material>'

    def origin_of_row(i):   # Tz(d) Tx(a) Rx(alpha) as URDF xyz (m) and rpy (rad)
        return f'<origin xyz="{num(*_dh_row_m(table, i)[:3, 3])}" rpy="{num(table.alpha[i], 0, 0)}"/>'

    housing_r, _, housing_len = _solid_m(JOINT_SOLID)
    joint_cyl = f'<cylinder radius="{num(housing_r)}" length="{num(housing_len)}"/>'
    lines = ['<?xml version="1.0"?>', '<robot name="hexleg">',
             f'  <!-- from a DHTable: a={table.a} mm, alpha={table.alpha} rad, d={table.d} mm -->',
             '  <link name="hip"/>']
    parent = "hip"
    for i, (solid, length, end, mass, com, inertia) in enumerate(links):
        origin = '<origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>' if i == 0 else origin_of_row(i - 1)
        tilt = math.atan2(end[0], end[2])
        lines += [
            f'  <joint name="joint{i + 1}" type="revolute">',
            f'    <parent link="{parent}"/>', f'    <child link="{solid.name}"/>',
            f'    {origin}', '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{num(lower)}" upper="{num(upper)}" effort="{num(effort)}" velocity="{num(velocity)}"/>',
            '  </joint>',
            f'  <link name="{solid.name}">',
            f'    <!-- {solid.material}: {solid.diameter_mm} mm x {solid.wall_mm} mm wall, {solid.density_kg_m3} kg/m^3 -->',
            '    <inertial>', f'      <origin xyz="{num(*com)}" rpy="0.0 0.0 0.0"/>', f'      <mass value="{num(mass)}"/>',
            f'      <inertia ixx="{num(inertia[0, 0])}" ixy="{num(inertia[0, 1])}" ixz="{num(inertia[0, 2])}" '
            f'iyy="{num(inertia[1, 1])}" iyz="{num(inertia[1, 2])}" izz="{num(inertia[2, 2])}"/>',
            '    </inertial>',
            f'    <visual name="{solid.name}">', f'      <origin xyz="{num(*(end / 2))}" rpy="{num(0, tilt, 0)}"/>',
            f'      <geometry><cylinder radius="{num(_solid_m(solid)[0])}" length="{num(length)}"/></geometry>',
            f'      {material(solid)}', '    </visual>',
            f'    <visual name="joint{i + 1}">', '      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>',
            f'      <geometry>{joint_cyl}</geometry>', f'      {material(JOINT_SOLID)}', '    </visual>',
            '  </link>']
        parent = solid.name
    lines += [
        '  <joint name="foot_joint" type="fixed">', f'    <parent link="{parent}"/>', '    <child link="foot"/>',
        f'    {origin_of_row(table.n - 1)}', '  </joint>',
        '  <link name="foot">', '    <visual name="foot">', '      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>',
        f'      <geometry><sphere radius="{num(_solid_m(FOOT_SOLID)[0])}"/></geometry>',
        f'      {material(FOOT_SOLID)}', '    </visual>', '  </link>', '</robot>', '']
    return "\n".join(lines)


# ----------------------------------------------------------------------- motion

JOINT_LIMITS = np.array([[-math.pi / 2, math.pi / 2],
                         [-math.pi / 2, math.pi / 2],
                         [0.0, math.pi]])
"""Joint limits of the leg's servos, rad, shape (3, 2): row i is (min, max) of q_{i+1}.

Each joint is a hobby servo with 180 deg of travel (+-90 deg about its centre).
The coxa and femur servos are centred at the DH zero (q1 = 0: coxa straight out
from the body along x0; q2 = 0: femur level); the knee servo is centred at
q3 = pi/2 (tibia at right angles to the femur, the usual stance), so
q3 runs from 0 (straight knee) to pi (tibia folded onto the femur).
These are the angles of the knee-up branch of ``ik`` (q3 >= 0).
``resolved_rate`` reports a joint leaving them (1e-9 rad slack for rounding).
Derived in notebooks/05-resolved-rate-step.ipynb.
"""

STANCE_FOOT = np.array([150.0, 0.0, -100.0])
"""Default neutral foot position, mm, frame 0 (the hip frame, z0 up): mid-stance of ``step_path``.

q = (0, 0, pi/2): coxa straight out, femur level, tibia vertical; the hip 100 mm above the ground.
"""


_SOLVERS = ("jv", "pinv6", "dls")
_INTEGRATORS = ("euler", "rk4")
_SINGULAR = 1e-9        # |det| below this times the matrix's own scale^3 counts as singular
_LIMIT_SLACK = 1e-9     # rad: rounding allowed beyond JOINT_LIMITS
_DLS_W0 = 0.1           # fraction of the manipulability scale a2 a3 (a1 + a2 + a3) where damping starts
_DLS_LAM0 = 10.0        # mm: damping at w = 0


def _check_choice(name, value, allowed):
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(repr(a) for a in allowed)}; got {value!r}")


def _check_leg3(table):
    if not isinstance(table, DHTable) or table.n != 3:
        raise ValueError(f"resolved-rate motion needs a 3-joint DHTable (3 rates for 3 foot velocities); got {table!r}")


def _manipulability_scale(table):
    """mm^3: a2 a3 (a1 + a2 + a3), the size of |det J_v| for a well-bent leg.

    (+1e-300 so that w / W0 in the damping rule stays finite for a table with a2 or a3 = 0.)"""
    a1, a2, a3 = table.a
    return a2 * a3 * (a1 + a2 + a3) + 1e-300


def _solve3(A, b):
    """x with A x = b for a 3x3 A (row-major 9 floats), by Cramer's rule; (x, det)."""
    a, b_, c, d, e, f, g, h, i = A
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b_ * c1 + c * c2
    if det == 0.0:
        return None, 0.0
    x, y, z = b
    inv = 1.0 / det
    return ((c0 * x + (c * h - b_ * i) * y + (b_ * f - c * e) * z) * inv,
            (c1 * x + (a * i - c * g) * y + (c * d - a * f) * z) * inv,
            (c2 * x + (b_ * g - a * h) * y + (a * e - b_ * d) * z) * inv), det


def _rate_one(J, v, solver, w0, lam0):
    """Joint rates (3 floats) for one Jacobian J (18 entries, row-major 6x3) and velocity v (3 floats).

    The single-configuration path of ``joint_rates`` (same rule, plain floats: fast in a loop);
    None when an undamped solve is singular.
    """
    jv = [float(x) for x in J[:9]]
    lam2 = 0.0
    if solver == "dls":
        a, b_, c, d, e, f, g, h, i = jv
        w = abs(a * (e * i - f * h) + b_ * (f * g - d * i) + c * (d * h - e * g))
        if w < w0:
            lam2 = (lam0 * (1.0 - w / w0)) ** 2
        else:
            solver = "jv"                      # undamped: the same solve as jv, to the last bit
    if solver == "jv":
        A, rhs = jv, v
        scale = (jv[0] ** 2 + jv[1] ** 2 + jv[2] ** 2 + jv[3] ** 2 + jv[4] ** 2 + jv[5] ** 2
                 + jv[6] ** 2 + jv[7] ** 2 + jv[8] ** 2) / 3.0
        scale = scale * math.sqrt(scale)       # (rms singular value)^3
    else:
        rows = [[float(x) for x in J[3 * r:3 * r + 3]] for r in range(6 if solver == "pinv6" else 3)]
        A = [sum(row[m] * row[n] for row in rows) for m in range(3) for n in range(3)]   # J^T J
        rhs = [sum(rows[r][m] * v[r] for r in range(3)) for m in range(3)]               # J_v^T v
        A[0] += lam2
        A[4] += lam2
        A[8] += lam2
        scale = ((A[0] + A[4] + A[8]) / 3.0) ** 3
    x, det = _solve3(A, rhs)
    if x is None or (solver != "dls" and abs(det) <= _SINGULAR * scale):
        return None
    return x


def dls_damping(q, *, table=LEG):
    """Damping lam (mm), shape (...), of the "dls" solver at q (..., 3) rad (Nakamura-Hanafusa rule).

    lam = LAM0 (1 - w / W0) while the manipulability w = |det J_v| (mm^3) is below W0, else 0,
    with LAM0 = 10 mm and W0 = 0.1 a2 a3 (a1 + a2 + a3) (2.5e5 mm^3 for LEG: a straight-out leg
    with the knee bent by 5.7 deg). Damped rates obey |q_dot| <= |v| / (2 lam).
    Derived in notebooks/05-resolved-rate-step.ipynb.

    >>> float(dls_damping([0, 0, 0]))          # straight knee: full damping
    10.0
    >>> float(dls_damping(ik(STANCE_FOOT)))    # the stance: no damping, dls = jv
    0.0
    """
    _check_leg3(table)
    q = _check_q(q, table)
    w = np.abs(np.linalg.det(jacobian(q, table)[..., :3, :]))
    w0 = _DLS_W0 * _manipulability_scale(table)
    return np.where(w < w0, _DLS_LAM0 * (1.0 - w / w0), 0.0)


def joint_rates(q, v, *, solver="jv", table=LEG):
    """Joint rates q_dot (rad/s), shape (..., 3), that the resolved-rate solver commands.

    q : (..., 3) rad; v : (..., 3) mm/s, the wanted foot velocity in frame 0 (broadcast with q).
    solver : "jv" (solve J_v q_dot = v), "pinv6" (the seed's pinv(J) [v; 0 0 0], J the 6x3
             geometric Jacobian) or "dls" (damped least squares, damping from ``dls_damping``).
    Raises ValueError at a singular matrix for the undamped solvers.
    Derived in notebooks/05-resolved-rate-step.ipynb.

    >>> joint_rates(ik(STANCE_FOOT), [0, 0, -100.0]).round(4)   # foot down: femur down, knee opens
    array([ 0.,  1., -1.])
    """
    _check_choice("solver", solver, _SOLVERS)
    _check_leg3(table)
    q = _check_q(q, table)
    v = np.asarray(v, dtype=float)
    if v.ndim == 0 or v.shape[-1] != 3 or not np.all(np.isfinite(v)):
        raise ValueError(f"v must be a finite foot velocity of shape (..., 3), mm/s; got shape {v.shape}")
    q, v = np.broadcast_arrays(q, v)
    J = jacobian(q, table)
    Jv = J[..., :3, :]
    if solver == "jv":
        A, rhs = Jv, v
        scale = (np.sum(Jv ** 2, axis=(-2, -1)) / 3.0) ** 1.5
    else:
        Js = J if solver == "pinv6" else Jv
        A = np.swapaxes(Js, -1, -2) @ Js
        rhs = np.einsum("...ji,...j->...i", Jv, v)
        if solver == "dls":
            lam = dls_damping(q, table=table)
            A = A + (lam ** 2)[..., None, None] * np.eye(3)
            undamped = lam == 0                # there: the jv system, as in resolved_rate
            A = np.where(undamped[..., None, None], Jv, A)
            rhs = np.where(undamped[..., None], v, rhs)
        scale = (np.trace(A, axis1=-2, axis2=-1) / 3.0) ** 3
    det = np.linalg.det(A)
    if solver != "dls" and np.any(np.abs(det) <= _SINGULAR * scale):
        idx = tuple(int(i) for i in np.argwhere(np.abs(det) <= _SINGULAR * scale)[0])
        raise ValueError(f"joint_rates: the Jacobian is singular at q[{idx}] = {np.round(q[idx], 6).tolist()} rad "
                         f"(solver {solver!r}); use solver='dls' or keep away from the straight or folded knee")
    return np.linalg.solve(A, rhs[..., None])[..., 0]


def _times(t):
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"t must be a 1-D array of times in s; got {t!r}") from exc
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of times in s; got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("t must be finite (s); found NaN or inf")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"t must be strictly increasing; t[{k}] = {t[k]} s, t[{k + 1}] = {t[k + 1]} s")
    return t


def _sample(fn, name, times, unit):
    """fn(t) at each time, (len(times), 3) float array, with a clear error for a bad value."""
    out = np.empty((len(times), 3))
    for k, s in enumerate(times.tolist()):
        try:
            value = np.asarray(fn(s), dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}({s}) must return 3 numbers in {unit}; it raised {exc!r}") from exc
        if value.shape != (3,) or not np.all(np.isfinite(value)):
            raise ValueError(f"{name}({s}) must return a finite array of shape (3,) in {unit}; got {value!r}")
        out[k] = value
    return out


def _check_reachable(p, times, what, table):
    """Raise a ValueError naming the first time at which the foot position p (N, 3) mm is out of reach."""
    try:
        _check_ik_table(table)
    except ValueError:
        return                  # no closed-form workspace: the singularity test remains
    out = _leg_plane(p, table)[3]
    if not np.any(out):
        return
    bad = int(np.argmax(out))
    lo, hi = reach_range(table)
    raise ValueError(f"resolved_rate: {what} leaves the workspace at t = {times[bad]:.6g} s: "
                     f"p = {np.round(p[bad], 6).tolist()} mm is not within {lo} to {hi} mm of joint 2")


def _outside_limits(q):
    """Bool, shape of q (..., 3) rad: True where a joint is outside JOINT_LIMITS (beyond _LIMIT_SLACK)."""
    return (q < JOINT_LIMITS[:, 0] - _LIMIT_SLACK) | (q > JOINT_LIMITS[:, 1] + _LIMIT_SLACK)


def _check_limits(q, times, what):
    """Raise a ValueError naming the first joint outside JOINT_LIMITS (q (N, 3) rad at times (N,) s)."""
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{what}: joint angles became non-finite at t = {times[0]:.6g} s")
    bad = _outside_limits(q)
    if np.any(bad):
        k, j = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{what}: joint {j + 1} leaves its limit at t = {times[k]:.6g} s: q{j + 1} = "
                         f"{q[k, j]:.6g} rad, JOINT_LIMITS allow {JOINT_LIMITS[j, 0]:.6g} to "
                         f"{JOINT_LIMITS[j, 1]:.6g} rad")


def resolved_rate(q0, foot_velocity, t, *, solver="jv", integrator="rk4", gain=0.0, foot_path=None, table=LEG):
    """Integrate the resolved-rate loop q_dot = solve(J(q), v(t)); joint angles at the times t, rad, (len(t), 3).

    Parameters
    ----------
    q0 : (3,) rad, joint angles at t[0]; must lie within JOINT_LIMITS.
    foot_velocity : callable t (s, a float) -> (3,) mm/s, the wanted foot velocity in frame 0.
    t : (N,) s, strictly increasing sample times; one integrator step per interval.
    solver : "jv" -- solve the 3x3 linear part J_v q_dot = v;
             "pinv6" -- the seed's Simulink block, pinv(J) [v; 0 0 0] with the 6x3 J
             (computed as (J^T J)^-1 J_v^T v, equal to pinv for this full-rank J);
             "dls" -- damped least squares q_dot = (J_v^T J_v + lam^2 I)^-1 J_v^T v, lam from
             ``dls_damping`` (Nakamura-Hanafusa: 0 away from singularities, so dls = jv there).
             Its rates are finite everywhere, |q_dot| <= |v| / (2 lam); exactly at a singularity it
             cannot move the foot along the lost direction (J_v^T v = 0 there) and the foot lags.
    integrator : "euler" (first order) or "rk4" (classical fourth order).
    gain : 1/s, >= 0. With gain > 0 the loop is closed (CLIK): v(t) + gain (p_d(t) - fk(q)) is commanded,
           and ``foot_path`` is required.
    foot_path : callable t (s) -> (3,) mm, the wanted foot position in frame 0. Without it the wanted
                path is fk(q0) plus the integral of foot_velocity; either way it is checked to stay
                reachable (by ``ik``) before integrating.

    Raises ValueError (never returns NaN angles) for: non-finite or wrongly shaped input,
    t not strictly increasing, an unknown solver or integrator, a negative gain or gain without
    foot_path, a wanted foot path that leaves the workspace, a singular Jacobian with "jv" or
    "pinv6" (|det| below 1e-9 of its scale), and a joint leaving JOINT_LIMITS (joint, time, limit named).
    Derived in notebooks/05-resolved-rate-step.ipynb.

    >>> t = np.linspace(0.0, 1.0, 101)
    >>> q = resolved_rate(ik(STANCE_FOOT), lambda s: np.array([0.0, 20.0, 0.0]), t)
    >>> (fk(q[-1]) - STANCE_FOOT).round(9) + 0.0   # 1 s at 20 mm/s along y0
    array([ 0., 20.,  0.])
    """
    _check_choice("solver", solver, _SOLVERS)
    _check_choice("integrator", integrator, _INTEGRATORS)
    _check_leg3(table)
    q0 = _check_q(q0, table)
    if q0.shape != (3,):
        raise ValueError(f"q0 must have shape (3,) rad, got {q0.shape}")
    t = _times(t)
    if not callable(foot_velocity):
        raise ValueError(f"foot_velocity must be a callable t (s) -> (3,) mm/s; got {type(foot_velocity).__name__}")
    if foot_path is not None and not callable(foot_path):
        raise ValueError(f"foot_path must be a callable t (s) -> (3,) mm or None; got {type(foot_path).__name__}")
    try:
        gain = float(gain)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"gain must be a number >= 0 (1/s); got {gain!r}") from exc
    if not (math.isfinite(gain) and gain >= 0):
        raise ValueError(f"gain must be finite and >= 0 (1/s); got {gain}")
    if gain > 0 and foot_path is None:
        raise ValueError("gain > 0 closes the loop on the foot position: pass foot_path (callable t -> (3,) mm)")
    _check_limits(q0[None], t[:1], "q0")

    rk4 = integrator == "rk4"
    dt = np.diff(t)
    tm = t[:-1] + dt / 2
    V = _sample(foot_velocity, "foot_velocity", t, "mm/s")
    Vm = _sample(foot_velocity, "foot_velocity", tm, "mm/s") if rk4 and len(t) > 1 else V[:-1]
    if foot_path is not None:
        P = _sample(foot_path, "foot_path", t, "mm")
        _check_reachable(P, t, "foot_path", table)
        Pm = _sample(foot_path, "foot_path", tm, "mm") if rk4 and gain > 0 and len(t) > 1 else P[:-1]
    else:
        inc = dt[:, None] * ((V[:-1] + 4 * Vm + V[1:]) / 6 if rk4 else V[:-1])
        P = fk(q0, table) + np.concatenate([np.zeros((1, 3)), np.cumsum(inc, axis=0)])
        _check_reachable(P, t, "the integrated foot_velocity", table)
        Pm = P[:-1]
    _, f_foot, f_jac = _numeric_chain(table)
    w0 = _DLS_W0 * _manipulability_scale(table)

    def rate(q, s, v, p):
        if gain > 0:
            x, y, z = f_foot(*q)
            v = (v[0] + gain * (p[0] - x), v[1] + gain * (p[1] - y), v[2] + gain * (p[2] - z))
        out = _rate_one(f_jac(*q), v, solver, w0, _DLS_LAM0)
        if out is None:
            raise ValueError(f"resolved_rate: the Jacobian is singular at t = {s:.6g} s, q = "
                             f"{np.round(q, 6).tolist()} rad (solver {solver!r}); the path runs into the straight "
                             f"or folded knee or the hip axis: use solver='dls' or another path")
        return out

    out = [tuple(float(x) for x in q0)]
    q = out[0]
    lo, hi = (JOINT_LIMITS[:, 0] - _LIMIT_SLACK).tolist(), (JOINT_LIMITS[:, 1] + _LIMIT_SLACK).tolist()
    Vl, Vml, Pl, Pml = V.tolist(), Vm.tolist(), P.tolist(), Pm.tolist()
    tl, dtl, tml = t.tolist(), dt.tolist(), tm.tolist()
    for k in range(len(t) - 1):
        h = dtl[k]
        k1 = rate(q, tl[k], Vl[k], Pl[k])
        if rk4:
            h2 = h / 2
            k2 = rate([q[j] + h2 * k1[j] for j in range(3)], tml[k], Vml[k], Pml[k])
            k3 = rate([q[j] + h2 * k2[j] for j in range(3)], tml[k], Vml[k], Pml[k])
            k4 = rate([q[j] + h * k3[j] for j in range(3)], tl[k + 1], Vl[k + 1], Pl[k + 1])
            q = tuple(q[j] + h / 6 * (k1[j] + 2 * k2[j] + 2 * k3[j] + k4[j]) for j in range(3))
        else:
            q = tuple(q[j] + h * k1[j] for j in range(3))
        if not all(lo[j] <= q[j] <= hi[j] for j in range(3)):
            _check_limits(np.array([q]), t[k + 1:k + 2], "resolved_rate")
        out.append(q)
    return np.array(out)


def _positive(where, name, value, *, zero_ok=False):
    """float(value), or a ValueError "where: name must be ..." unless it is a finite number > 0 (>= 0 if zero_ok)."""
    rule = ">= 0" if zero_ok else "> 0"
    try:
        value = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: {name} must be a number {rule}; got {value!r}") from exc
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
        raise ValueError(f"{where}: {name} must be finite and {rule}; got {value!r}")
    return value


def step_path(t, *, center=STANCE_FOOT, step_length=60.0, step_height=30.0, period=1.0, duty=0.5,
              heading=math.pi / 2, phase=0.0):
    """One leg's walking foot path in frame 0: positions p (..., 3) mm and velocities v (..., 3) mm/s.

    The cycle (period s) begins with the swing, then the stance:
    - swing, the first (1 - duty) of the period: the foot lifts (up to step_height mm above
      center's z), moves forward by step_length mm along the heading and sets down;
    - stance, the last duty of the period: the foot is on the ground (z = center z) and moves back
      at the constant speed step_length / (duty period) mm/s, as it does relative to a hip whose body
      walks forward.
    heading : rad, the forward direction in the x0-y0 plane, from x0 toward y0. The default pi/2 is +y0,
              the body's forward direction for a right-side leg (x0 out of the body, z0 up).
    phase : fraction of a period added to t / period (0.5 shifts a leg by half a cycle, as in a tripod gait).
    Position and velocity are continuous everywhere: the swing is a cubic Hermite along the heading
    and a sin^2 lift, both meeting the stance velocity at lift-off and touch-down (so the foot is at rest
    relative to the ground there). The path is periodic and symmetric about center.
    t : array (...) s (any shape); duty in (0, 1).
    Derived in notebooks/05-resolved-rate-step.ipynb.

    >>> p, v = step_path([0.0, 0.25, 0.5])
    >>> p.round(6) + 0.0          # lift-off, top of the swing, touch-down
    array([[ 150.,  -30., -100.],
           [ 150.,    0.,  -70.],
           [ 150.,   30., -100.]])
    >>> v[0].round(6) + 0.0       # lift-off at the stance speed, 60 mm in 0.5 s, backward
    array([   0., -120.,    0.])
    """
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"step_path: t must be an array of times in s; got {t!r}") from exc
    if not np.all(np.isfinite(t)):
        raise ValueError("step_path: t must be finite (s); found NaN or inf")
    center = np.asarray(center, dtype=float)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise ValueError(f"step_path: center must be a finite (3,) position in mm; got {center!r}")
    step_length = _positive("step_path", "step_length (mm)", step_length, zero_ok=True)
    step_height = _positive("step_path", "step_height (mm)", step_height, zero_ok=True)
    period = _positive("step_path", "period (s)", period)
    try:
        duty, heading, phase = float(duty), float(heading), float(phase)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"step_path: duty, heading (rad) and phase must be numbers; got {duty!r}, {heading!r}, "
                         f"{phase!r}") from exc
    if not 0 < duty < 1:
        raise ValueError(f"step_path: duty (the stance fraction of the period) must be in (0, 1); got {duty}")
    if not (math.isfinite(heading) and math.isfinite(phase)):
        raise ValueError(f"step_path: heading (rad) and phase must be finite; got {heading}, {phase}")
    L, H = step_length, step_height
    swing = 1.0 - duty
    t_swing, t_stance = swing * period, duty * period
    speed = L / t_stance                                   # mm/s, stance, backward
    s = np.mod(t / period + phase, 1.0)
    in_swing = s < swing
    u = np.where(in_swing, s / swing, (s - swing) / duty)  # 0..1 within the phase
    m = -speed * t_swing                                   # d(along)/du at both ends of the swing
    h00, h10, h01, h11 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2
    d00, d10, d01, d11 = 6 * u**2 - 6 * u, 3 * u**2 - 4 * u + 1, -6 * u**2 + 6 * u, 3 * u**2 - 2 * u
    along = np.where(in_swing, -L / 2 * h00 + m * h10 + L / 2 * h01 + m * h11, L / 2 - L * u)
    d_along = np.where(in_swing, (-L / 2 * d00 + m * d10 + L / 2 * d01 + m * d11) / t_swing, -speed)
    lift = np.where(in_swing, H * np.sin(np.pi * u) ** 2, 0.0)
    d_lift = np.where(in_swing, H * np.pi / t_swing * np.sin(2 * np.pi * u), 0.0)
    c, sn = math.cos(heading), math.sin(heading)
    p = center + np.stack([along * c, along * sn, lift], axis=-1)
    v = np.stack([d_along * c, d_along * sn, d_lift], axis=-1)
    return p, v


def leg_step(*, periods=1, dt=1e-3, gain=1.0, solver="jv", integrator="rk4", **path):
    """The default real step of notebook 05: (t (N,) s, q (N, 3) rad, p (N, 3) mm, the wanted foot path).

    t = 0, dt, ..., periods * period (s); starts from q0 = ik(p(0)) (knee up, within JOINT_LIMITS) and
    drives the leg along p, v = ``step_path(t, **path)`` with ``resolved_rate`` (closed loop, gain 1/s:
    small, so it only removes slow drift; RK4 at 1 kHz is already exact to ~1e-9 mm).
    path : any keyword of ``step_path`` (center, step_length, step_height, period, duty, heading, phase).
    Derived in notebooks/05-resolved-rate-step.ipynb.

    >>> t, q, p = leg_step()
    >>> t.shape, q.shape, bool(np.abs(fk(q) - p).max() < 1e-9)
    ((1001,), (1001, 3), True)
    """
    step_path(0.0, **path)                       # validates the path keywords
    period = float(path.get("period", 1.0))
    try:
        n = float(periods) * period / float(dt)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"leg_step: periods and dt (s) must be numbers; got {periods!r}, {dt!r}") from exc
    if not (math.isfinite(n) and n >= 1 and float(dt) > 0):
        raise ValueError(f"leg_step: need periods > 0 and 0 < dt <= periods * period; got periods={periods}, dt={dt}")
    t = np.arange(int(round(n)) + 1) * float(dt)
    # step_path is vectorised: tabulate it at the samples and midpoints resolved_rate asks for
    times = np.concatenate([t, t[:-1] + np.diff(t) / 2])
    p_all, v_all = step_path(times, **path)
    p_at = dict(zip(times.tolist(), p_all))
    v_at = dict(zip(times.tolist(), v_all))
    q = resolved_rate(ik(p_all[0]), lambda s: v_at[s] if s in v_at else step_path(s, **path)[1], t,
                      solver=solver, integrator=integrator, gain=gain,
                      foot_path=lambda s: p_at[s] if s in p_at else step_path(s, **path)[0])
    return t, q, p_all[:len(t)]


# ----------------------------------------------------------------------- viewer
# (Meshcat: the leg as solids, its animation, a self-contained HTML file; notebook 06)

# meshcat's own server listens on every interface; this one listens on loopback only, and
# reports each viewer page served ("browser=page") and each page connected ("browser=connected").
_VIEWER_SERVER = """
import tornado.web
from meshcat.servers import zmqserver as z
_listen = tornado.web.Application.listen
tornado.web.Application.listen = lambda self, port, address=None, **kw: _listen(self, port, "127.0.0.1", **kw)
_get, _open = z.StaticFileHandlerNoCache.get, z.WebSocketHandler.open
def _page(self, path, *a, **kw):
    if path in ("", "index.html"):
        print("browser=page", flush=True)
    return _get(self, path, *a, **kw)
def _connected(self):
    _open(self)
    print("browser=connected", flush=True)
z.StaticFileHandlerNoCache.get, z.WebSocketHandler.open = _page, _connected
z.main()
"""


def _to_m(x):
    """mm -> m, the viewer's one conversion: lengths, points (..., 3) or the translations of poses (..., 4, 4)."""
    x = np.array(x, dtype=float)
    if x.shape[-2:] == (4, 4):
        x[..., :3, 3] *= MM_TO_M
    else:
        x *= MM_TO_M
    return x


def _translation(p_mm):
    T = np.eye(4)
    T[:3, 3] = p_mm
    return T


def _meshcat():
    """The meshcat package, imported quietly (0.3.2 imports pyzmq's deprecated zmq.eventloop.ioloop)."""
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
    return meshcat


def _hex_colour(rgba):
    """0xRRGGBB, the three.js colour of rgba (each in [0, 1]; alpha ignored)."""
    r, g, b = (int(round(255 * c)) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def _material(rgba):
    mg = _meshcat().geometry
    return mg.MeshPhongMaterial(color=_hex_colour(rgba), opacity=float(rgba[3]), transparent=bool(rgba[3] < 1.0))


def _die_with_parent():
    import ctypes
    import signal
    try:   # Linux: the server gets SIGTERM when the process that started it (the kernel) dies
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)   # 1 = PR_SET_PDEATHSIG
    except OSError:
        pass


def start_viewer():
    """Start a meshcat-server on 127.0.0.1 only; return a ``meshcat.Visualizer`` connected to it.

    Both of the server's ports (ZMQ for Python, HTTP + websocket for the browser) are
    bound to loopback, so nothing outside this machine reaches them. The server dies
    with the process that started it; ``stop_viewer`` stops it sooner. Prints nothing;
    show the viewer in a notebook with ``vis.jupyter_cell(height=...)``.
    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> vis = start_viewer()
    >>> vis.url().startswith("http://127.0.0.1:"), viewer_running(vis)
    (True, True)
    >>> stop_viewer(vis) is not None, viewer_running(vis)
    (True, False)
    """
    import contextlib
    import io

    meshcat = _meshcat()
    proc = subprocess.Popen([sys.executable, "-u", "-c", _VIEWER_SERVER], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                            preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
    urls = {}
    while len(urls) < 2:
        line = proc.stdout.readline().decode().strip()
        if not line and proc.poll() is not None:
            raise RuntimeError(f"start_viewer: meshcat-server exited with code {proc.returncode} before it was ready")
        key, sep, value = line.partition("=")
        if sep and key in ("zmq_url", "web_url"):
            urls[key] = value
    with contextlib.redirect_stdout(io.StringIO()):   # meshcat prints its URL; the notebook shows the viewer instead
        vis = meshcat.Visualizer(zmq_url=urls["zmq_url"])
    vis.window.server_proc = proc
    vis.window.web_url = urls["web_url"]
    vis.window.browsers = {"page": 0, "connected": 0}

    def count_browsers():
        for line in proc.stdout:
            key, _, event = line.decode().strip().partition("=")
            if key == "browser" and event in vis.window.browsers:
                vis.window.browsers[event] += 1

    vis.window.browser_thread = threading.Thread(target=count_browsers, daemon=True)
    vis.window.browser_thread.start()
    return vis


def viewer_running(vis):
    """True while the server of ``start_viewer`` is alive and its HTTP port on 127.0.0.1 accepts connections.

    Derived in notebooks/06-meshcat-animation.ipynb (and see ``start_viewer``).

    >>> viewer_running(None)   # not a viewer of start_viewer
    False
    """
    proc = getattr(getattr(vis, "window", None), "server_proc", None)
    if proc is None or proc.poll() is not None:
        return False
    port = int(vis.window.web_url.split(":")[2].split("/")[0])
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=1.0):
            return True
    except OSError:
        return False


def stop_viewer(vis, timeout_s=10.0):
    """Stop the server of ``start_viewer`` and close ``vis``'s socket; return the exit code (< 0: the signal).

    A viewer page that is still loading (served, not yet connected) gets up to ``timeout_s``
    seconds to connect and half a second to receive the scene, so "Run All" still shows
    the leg; with no page open it stops at once. Afterwards ``viewer_running(vis)`` is False;
    an open viewer page keeps its scene and animation but gets no more updates.
    Derived in notebooks/06-meshcat-animation.ipynb (and see ``start_viewer``).

    >>> stop_viewer(None)
    Traceback (most recent call last):
    ...
    ValueError: stop_viewer: this Visualizer was not made by start_viewer (it has no server process)
    """
    proc = getattr(getattr(vis, "window", None), "server_proc", None)
    if proc is None:
        raise ValueError("stop_viewer: this Visualizer was not made by start_viewer (it has no server process)")
    browsers = vis.window.browsers
    deadline = time.monotonic() + timeout_s
    while browsers["page"] > browsers["connected"] and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    if browsers["connected"]:
        time.sleep(0.5)   # s: the scene is queued on the websocket; let it flush before the server goes
    vis.window.zmq_socket.close(linger=0)
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    vis.window.browser_thread.join(timeout=5)
    proc.stdout.close()
    return proc.returncode


def _rot_y_to(u):
    """The rotation (3, 3) taking y (the axis of a three.js cylinder) onto the unit vector u (Rodrigues)."""
    y = np.array([0.0, 1.0, 0.0])
    v = np.cross(y, u)
    s, c = float(np.linalg.norm(v)), float(y @ u)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]]) / s
    return np.eye(3) + s * K + (1 - c) * K @ K


def leg_solid_poses(table=LEG):
    """Where each solid of the leg sits: a list of (k, name, solid, pose (4, 4) mm in frame k, length mm).

    Link i (``link_solids(table)[i-1]``) is rigid in frame i and runs from o_{i-1} to o_i;
    seen from frame i, o_{i-1} is a constant of the DH row (q_i moves both ends together).
    Joint i's housing (``JOINT_SOLID``) is centred at o_{i-1} along z_{i-1}, rigid in frame i-1;
    the foot (``FOOT_SOLID``) is centred at o_n. The pose's y axis is the solid's axis
    (three.js cylinders are along y). Derived in notebooks/06-meshcat-animation.ipynb.

    >>> [(k, name, length) for k, name, _, _, length in leg_solid_poses()]
    [(1, 'coxa', 50.0), (2, 'femur', 100.0), (3, 'tibia', 100.0), (0, 'joint1', 36.0), (1, 'joint2', 36.0), (2, 'joint3', 36.0), (3, 'foot', 0.0)]
    >>> leg_solid_poses()[1][3][:3, 3] + 0.0   # the femur's centre, mm in frame 2: halfway back to o_1
    array([-50.,   0.,   0.])
    """
    T0 = frames(np.zeros(table.n), table)
    out = []
    for i, solid in enumerate(link_solids(table), start=1):
        p = (np.linalg.inv(T0[i]) @ T0[i - 1][:, 3])[:3]      # o_{i-1} in frame i, mm
        length = float(np.linalg.norm(p))
        pose = np.eye(4)
        if length > 0:
            pose[:3, :3] = _rot_y_to(-p / length)
        pose[:3, 3] = p / 2
        out.append((i, solid.name, solid, pose, length))
    housing = np.eye(4)
    housing[:3, :3] = _rot_y_to(np.array([0.0, 0.0, 1.0]))
    out += [(i - 1, f"joint{i}", JOINT_SOLID, housing, float(JOINT_SOLID.length_mm)) for i in range(1, table.n + 1)]
    out.append((table.n, "foot", FOOT_SOLID, np.eye(4), 0.0))
    return out


def _check_pose(T, what):
    T = np.asarray(T, dtype=float)
    if T.ndim < 2 or T.shape[-2:] != (4, 4) or not np.all(np.isfinite(T)):
        raise ValueError(f"{what} must be finite homogeneous transforms of shape (..., 4, 4), mm, got shape {T.shape}")
    return T


def add_leg(vis, name="leg", mount=None, q=None, table=LEG):
    """Draw the leg in Meshcat as solids in the model's colours (``leg_solid_poses``); return ``name``.

    Parameters
    ----------
    vis : meshcat.Visualizer.
    name : scene path of the leg's node, whose transform is ``mount``.
    mount : (4, 4), mm: the pose of the leg's frame 0 (hip) in the parent node's frame; None = identity.
    q : (n,), rad: the configuration shown first; None = zeros.

    Each solid hangs under the node ``f"{name}/frame{k}"`` of the frame k it is rigid in;
    ``pose_leg`` and ``animate`` set those nodes to ``frames(q)[k]``.
    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> add_leg(None, mount=np.eye(3))
    Traceback (most recent call last):
    ...
    ValueError: add_leg: mount must be finite homogeneous transforms of shape (..., 4, 4), mm, got shape (3, 3)
    """
    mg = _meshcat().geometry
    mount = np.eye(4) if mount is None else _check_pose(mount, "add_leg: mount")
    q = np.zeros(table.n) if q is None else q
    node = vis[name]
    node.set_transform(_to_m(mount))
    for k, solid_name, solid, pose, length in leg_solid_poses(table):
        radius = float(_to_m(0.5 * solid.diameter_mm))
        shape = mg.Sphere(radius) if solid.shape == "sphere" else mg.Cylinder(float(_to_m(length)), radius)
        node[f"frame{k}"][solid_name].set_object(shape, _material(solid.rgba))   # tubes: their outer surface
        node[f"frame{k}"][solid_name].set_transform(_to_m(pose))
    pose_leg(vis, q, name, table)
    return name


def pose_leg(vis, q, name="leg", table=LEG):
    """Show the leg drawn by ``add_leg`` at one configuration q, (n,) rad: node frame{k} <- ``frames(q)[k]``.

    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> pose_leg(None, [0.0, 1.0])
    Traceback (most recent call last):
    ...
    ValueError: pose_leg: q must have shape (3,) (one configuration, rad), got shape (2,)
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (table.n,):
        raise ValueError(f"pose_leg: q must have shape ({table.n},) (one configuration, rad), got shape {q.shape}")
    T = _to_m(frames(q, table))
    for k in range(table.n + 1):
        vis[name][f"frame{k}"].set_transform(T[k])


def add_ground(vis, z_mm=-100.0, size_mm=(600.0, 600.0), name="ground", rgba=(0.82, 0.82, 0.80, 1.0)):
    """A floor slab, 4 mm thick, whose top face is the plane z = z_mm (mm, world frame); return ``name``.

    Also hides meshcat's own grid (at z = 0, it would cut through the leg) and axes.
    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> add_ground(None, size_mm=(600, 0))
    Traceback (most recent call last):
    ...
    ValueError: add_ground: size_mm must be two positive lengths (mm) and z_mm finite, got (600, 0) and -100.0
    """
    mg = _meshcat().geometry
    sx, sy = (float(s) for s in size_mm)
    if not (sx > 0 and sy > 0 and math.isfinite(z_mm)):
        raise ValueError(f"add_ground: size_mm must be two positive lengths (mm) and z_mm finite, got {size_mm} and {z_mm}")
    vis[name].set_object(mg.Box(_to_m([sx, sy, 4.0])), _material(rgba))
    vis[name].set_transform(_to_m(_translation([0.0, 0.0, z_mm - 2.0])))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    return name


def add_triad(vis, name="leg/hip_triad", length_mm=60.0):
    """A frame triad at node ``name`` (in its parent's frame), ``length_mm`` mm long; return ``name``.

    Axes x red, y green, z blue.

    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> add_triad(None, length_mm=0.0)
    Traceback (most recent call last):
    ...
    ValueError: add_triad: length_mm must be a positive length in mm, got 0.0
    """
    mg = _meshcat().geometry
    if not _is_positive_number(length_mm):
        raise ValueError(f"add_triad: length_mm must be a positive length in mm, got {length_mm!r}")
    vis[name].set_object(mg.triad(float(_to_m(length_mm))))
    return name


def add_path(vis, points_mm, name="leg/foot_path", rgba=(0.85, 0.10, 0.10, 1.0)):
    """A polyline through points (T, 3), mm, in the frame of the node's parent; return ``name``.

    For a node "leg/..." that frame is the leg's hip frame 0.

    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> add_path(None, [[150, 0, -100]])
    Traceback (most recent call last):
    ...
    ValueError: add_path: points_mm must be a finite (T, 3) array in mm with T >= 2, got shape (1, 3)
    """
    mg = _meshcat().geometry
    p = np.asarray(points_mm, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"add_path: points_mm must be a finite (T, 3) array in mm with T >= 2, got shape {p.shape}")
    line = mg.Line(mg.PointsGeometry(_to_m(p).T.astype(np.float32)),
                   mg.LineBasicMaterial(color=_hex_colour(rgba), linewidth=2))
    vis[name].set_object(line)
    return name


def frame_camera(vis, target_mm, eye_mm, zoom=1.0):
    """Look from eye_mm at target_mm, both (3,) mm in the world frame (z up); the mouse orbits about target.

    ``zoom`` > 1 narrows the 75-degree field of view: a far eye with a zoom frames the leg
    with less perspective distortion than a near eye.
    This meshcat's orbit controls always look at, and turn about, the world origin, so the
    scene root ``/meshcat`` (every node drawn through ``vis``) is shifted by -target instead.
    The camera node is y-up (three.js): the offset eye - target = (x, y, z) is sent as (x, z, -y).
    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> frame_camera(None, [0, 0, 0], [0, 0, 0])
    Traceback (most recent call last):
    ...
    ValueError: frame_camera: eye_mm and target_mm must differ, both are [0.0, 0.0, 0.0]
    """
    target, eye = np.asarray(target_mm, dtype=float), np.asarray(eye_mm, dtype=float)
    if target.shape != (3,) or eye.shape != (3,) or not np.all(np.isfinite(np.r_[target, eye])):
        raise ValueError(f"frame_camera: target_mm and eye_mm must be finite points (3,) in mm, got {target_mm} and {eye_mm}")
    if np.array_equal(eye, target):
        raise ValueError(f"frame_camera: eye_mm and target_mm must differ, both are {eye.tolist()}")
    if not _is_positive_number(zoom):
        raise ValueError(f"frame_camera: zoom must be a positive number, got {zoom!r}")
    d = _to_m(eye - target)
    vis["/meshcat"].set_transform(_to_m(_translation(-target)))
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
    camera.set_property("zoom", float(zoom))


def animate(vis, legs, fps, poses=None, play=True, repetitions=1000, table=LEG):
    """Send one Meshcat animation of many legs (and other nodes); sample k plays at time k / fps (s).

    Parameters
    ----------
    legs : {name: q_path (T, n) rad}, legs drawn with ``add_leg``.
    fps : samples per second of the paths (1 / their time step, 1/s).
    poses : {path: (T, 4, 4) mm}, the pose over time of any other node in its parent's frame
            (e.g. a body node the legs hang under); None = none.
    play, repetitions : start playing at once; how many times to loop (1 = once).

    All paths must have the same T. Returns the ``meshcat.animation.Animation`` (already sent);
    the student plays and scrubs it in the viewer's Animations panel.
    Derived in notebooks/06-meshcat-animation.ipynb.

    >>> import tempfile
    >>> vis = start_viewer()
    >>> add_leg(vis)
    'leg'
    >>> q = np.linspace([0.0, 0.0, 1.0], [0.5, -0.3, 1.5], 25)   # rad, 1 s at 24 fps
    >>> anim = animate(vis, {"leg": q}, fps=24)
    >>> sorted(path.lower() for path in anim.clips)
    ['/meshcat/leg/frame1', '/meshcat/leg/frame2', '/meshcat/leg/frame3']
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     html = export_html(vis, pathlib.Path(tmp) / "leg.html").read_text()
    >>> "new MeshCat.Viewer" in html, 'fetch("data:' in html, "viewer.connect(" in html, stop_viewer(vis) is not None
    (True, True, False, True)
    """
    Animation = _meshcat().animation.Animation
    if not _is_positive_number(fps):
        raise ValueError(f"animate: fps must be a positive number of samples per second, got {fps!r}")
    tracks = {}
    for name, q_path in legs.items():
        q_path = _check_q(q_path, table)
        if q_path.ndim != 2:
            raise ValueError(f"animate: legs[{name!r}] must have shape (T, {table.n}), rad, got shape {q_path.shape}")
        T = _to_m(frames(q_path, table))
        tracks.update({f"{name}/frame{k}": T[:, k] for k in range(1, table.n + 1)})
    for path, T in (poses or {}).items():
        T = _check_pose(T, f"animate: poses[{path!r}]")
        if T.ndim != 3:
            raise ValueError(f"animate: poses[{path!r}] must have shape (T, 4, 4), mm, got shape {T.shape}")
        tracks[path] = _to_m(T)
    counts = sorted({len(T) for T in tracks.values()})
    if len(counts) != 1:
        raise ValueError(f"animate: every path must have the same number of samples T, got {counts}")
    anim = Animation(default_framerate=fps)
    for k in range(counts[0]):
        with anim.at_frame(vis, k) as frame:
            for path, T in tracks.items():
                frame[path].set_transform(T[k])
    vis.set_animation(anim, play=play, repetitions=int(repetitions))
    return anim


def animate_leg(vis, q_path, fps, name="leg", **kw):
    """The animation of one leg: ``animate(vis, {name: q_path}, fps, **kw)``, q_path (T, n) rad.

    Derived in notebooks/06-meshcat-animation.ipynb (and see ``animate``).

    >>> animate_leg(None, np.zeros(3), fps=10)
    Traceback (most recent call last):
    ...
    ValueError: animate: legs['leg'] must have shape (T, 3), rad, got shape (3,)
    """
    return animate(vis, {name: q_path}, fps, **kw)


def export_html(vis, path):
    """Write the scene and its animation as one self-contained HTML file; return its resolved path.

    The viewer's JavaScript is inlined and the scene is held in data: URLs, so the file plays
    from a file:// URL with no server and makes no network request. Creates parent directories.
    Derived in notebooks/06-meshcat-animation.ipynb; example in ``animate``.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(vis.static_html(), encoding="utf-8")
    return path.resolve()


# ---------------------------------------------------------------------- hexapod

HEXAPOD_LEG_NAMES = ("front-left", "middle-left", "rear-left", "rear-right", "middle-right", "front-right")
"""Legs 1..6 (index 0..5), counter-clockwise seen from above, starting front-left."""

HEXAPOD_TRIPODS = ((1, 3, 5), (2, 4, 6))
"""The two tripods, 1-based leg numbers: front-left, rear-left, middle-right; and the mirror."""

HEXAPOD_BODY_MM = (200.0, 120.0, 40.0)
"""The body, a box: length along x_b, width along y_b, thickness along z_b, mm; its centre is the body frame origin."""

HEXAPOD_HIPS = (
    (100.0, 60.0, math.pi / 4),
    (0.0, 60.0, math.pi / 2),
    (-100.0, 60.0, 3 * math.pi / 4),
    (-100.0, -60.0, -3 * math.pi / 4),
    (0.0, -60.0, -math.pi / 2),
    (100.0, -60.0, -math.pi / 4),
)
"""Per leg 1..6: (x_b mm, y_b mm, heading rad) of the hip (frame 0) on the body.

Body frame: origin at the body centre, x_b forward, y_b left, z_b up. Frame 0 of
each leg sits at its hip on the body's mid-plane, z0 = z_b (joint 1 vertical), and
x0 (the coxa at q1 = 0) turned by the heading about z_b: the hips sit on the box's
corners and side centres, each leg pointing straight out.
"""


def hexapod_mounts(hips=HEXAPOD_HIPS):
    """Each leg's frame 0 in the body frame: shape (6, 4, 4), translations in mm.

    mounts[i] = Tx(x_i) Ty(y_i) Rz(heading_i) = ``body_pose((x_i, y_i, 0), (0, 0, heading_i))`` for
    the rows (x mm, y mm, heading rad) of ``hips``, so a foot at p (frame 0 of leg i+1) is at
    mounts[i] @ [p, 1] in the body frame.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> hexapod_mounts()[1].round(6) + 0.0   # leg 2, middle-left: x0 points along y_b
    array([[ 0., -1.,  0.,  0.],
           [ 1.,  0.,  0., 60.],
           [ 0.,  0.,  1.,  0.],
           [ 0.,  0.,  0.,  1.]])
    """
    hips = np.asarray(hips, dtype=float)
    if hips.ndim != 2 or hips.shape[1] != 3 or not np.all(np.isfinite(hips)):
        raise ValueError(f"hexapod_mounts: hips must be finite rows (x mm, y mm, heading rad), got shape {hips.shape}")
    zero = np.zeros(len(hips))
    mounts = body_pose(np.stack([hips[:, 0], hips[:, 1], zero], axis=-1), np.stack([zero, zero, hips[:, 2]], axis=-1))
    return mounts + 0.0   # -sin(pitch = 0) gives -0.0 entries; + 0.0 makes them 0.0


def body_pose(xyz, rpy):
    """The body frame in the world frame, shape (..., 4, 4), from position xyz (..., 3) mm and rpy (..., 3) rad.

    R = Rz(yaw) Ry(pitch) Rx(roll) with rpy = (roll, pitch, yaw); world frame: x forward,
    y left, z up, the ground is z = 0. Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> body_pose([10, 0, 100], [0, 0, math.pi / 2]).round(6) + 0.0
    array([[  0.,  -1.,   0.,  10.],
           [  1.,   0.,   0.,   0.],
           [  0.,   0.,   1., 100.],
           [  0.,   0.,   0.,   1.]])
    >>> body_pose([0, 0, 100], [0, float("nan"), 0])
    Traceback (most recent call last):
    ...
    ValueError: body_pose: xyz (mm) and rpy (rad) must be finite; found NaN or inf
    """
    xyz, rpy = np.asarray(xyz, dtype=float), np.asarray(rpy, dtype=float)
    if xyz.shape[-1:] != (3,) or rpy.shape[-1:] != (3,):
        raise ValueError(f"body_pose: xyz and rpy must have shape (..., 3), got {xyz.shape} and {rpy.shape}")
    if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rpy))):
        raise ValueError("body_pose: xyz (mm) and rpy (rad) must be finite; found NaN or inf")
    cr, cp, cy = (np.cos(rpy[..., i]) for i in range(3))
    sr, sp_, sy = (np.sin(rpy[..., i]) for i in range(3))
    shape = np.broadcast_shapes(xyz.shape[:-1], rpy.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., 0, :3] = np.stack([cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr], axis=-1)
    out[..., 1, :3] = np.stack([sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr], axis=-1)
    out[..., 2, :3] = np.stack([-sp_, cp * sr, cp * cr], axis=-1)
    out[..., :3, 3] = xyz
    out[..., 3, 3] = 1.0
    return out


@dataclass(frozen=True, eq=False)
class TripodGait:
    """A computed tripod gait, sampled at times t; world frame x forward, y left, z up (ground z = 0).

    t : (T,) s.  body_xyz : (T, 3) mm and body_rpy : (T, 3) rad, the body pose
    (R = Rz(yaw) Ry(pitch) Rx(roll)).  q : (T, 6, 3) rad, joint angles of legs 1..6.
    feet : (T, 6, 3) mm, foot positions in the world, computed from q as
    body_pose(body_xyz, body_rpy) @ mounts[leg] @ fk(q).  stance : (T, 6) bool, foot on
    the ground carrying the body.  mounts : (6, 4, 4) each leg's frame 0 in the body frame.
    period : s, one gait cycle (both tripods swing once).  step_length, step_height,
    body_height (mm), speed (mm/s): the parameters it was made with.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> g = tripod_gait(cycles=1)
    >>> g.stance.shape, g.feet.flags.writeable
    ((101, 6), False)
    """

    t: np.ndarray
    body_xyz: np.ndarray
    body_rpy: np.ndarray
    q: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    mounts: np.ndarray
    period: float
    step_length: float
    step_height: float
    body_height: float
    speed: float


def hexapod_feet(body_xyz, body_rpy, q, mounts=None, table=LEG):
    """World foot positions (..., 6, 3) mm: body_pose(body_xyz, body_rpy) @ mounts[leg] @ [fk(q[..., leg, :]), 1].

    body_xyz (..., 3) mm, body_rpy (..., 3) rad, q (..., 6, 3) rad; mounts (6, 4, 4),
    default ``hexapod_mounts()``. The hexapod's forward kinematics.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> hexapod_feet([0, 0, 100], [0, 0, 0], np.zeros((6, 3)))[1].round(6) + 0.0  # leg 2 stretched along y
    array([  0., 310., 100.])
    """
    mounts = hexapod_mounts() if mounts is None else _check_pose(mounts, "hexapod_feet: mounts")
    q = np.asarray(q, dtype=float)
    if mounts.ndim != 3 or q.shape[-2:] != (len(mounts), table.n):
        raise ValueError(f"hexapod_feet: need mounts (m, 4, 4) and q (..., m, {table.n}) rad, "
                         f"got {mounts.shape} and {q.shape}")
    W = body_pose(body_xyz, body_rpy)[..., None, :, :] @ mounts      # (..., 6, 4, 4): frame 0 of each leg in world
    p0 = fk(q, table)
    return np.einsum("...ij,...j->...i", W[..., :3, :3], p0) + W[..., :3, 3]


def _swing_profile(s):
    """Swing foot path, s in [0, 1] the swing fraction: (forward fraction, height fraction).

    Forward: cycloid s - sin(2 pi s) / (2 pi), height: (1 - cos(2 pi s)) / 2. Both have
    zero velocity at lift-off and touch-down, so the foot's world velocity is continuous
    (it is zero while the foot stands)."""
    return s - np.sin(2 * np.pi * s) / (2 * np.pi), (1 - np.cos(2 * np.pi * s)) / 2


def tripod_gait(step_length=80.0, step_height=30.0, body_height=100.0, speed=80.0, cycles=2,
                rate_hz=100.0, foot_reach=150.0, table=LEG):
    """A tripod gait: legs 1-3-5 swing while 2-4-6 stand, then the reverse; the body walks along x level.

    Parameters (keyword, all with defaults)
    ----------
    step_length : mm, > 0 -- how far each foot (and the body, per cycle) advances along the world x.
    step_height : mm, > 0 -- the swing foot's highest point above the ground.
    body_height : mm, > 0 -- height of the hips (body frame origin) above the ground, constant.
    speed : mm/s, > 0 -- the body's constant forward speed; one cycle lasts step_length / speed s.
    cycles : int >= 1 -- how many gait cycles. rate_hz : samples per second, >= 4 per cycle.
    foot_reach : mm, > 0 -- horizontal hip-to-foot distance of the neutral foothold, along the heading.

    The body moves at (speed * t, 0, body_height), roll = pitch = yaw = 0. A stance foot stays
    at its world foothold; a swing foot lifts, travels step_length forward on a cycloid
    (zero velocity at both ends, so the velocity is continuous) and lands. Each leg's joints
    come from the closed-form ``ik`` of the foot in its frame 0 (exact: a stance foot cannot slip).
    ``feet`` is then recomputed from q by ``hexapod_feet`` (forward kinematics).

    Raises ValueError naming the leg and the time when a foot leaves the leg's workspace
    or a joint leaves ``JOINT_LIMITS``, and when a parameter is out of range.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> g = tripod_gait(cycles=1)
    >>> g.t.shape, g.q.shape, g.feet.shape, g.stance.sum(axis=1).min(), g.period
    ((101,), (101, 6, 3), (101, 6, 3), np.int64(3), 1.0)
    >>> tripod_gait(step_length=400)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: tripod_gait: leg 3 (rear-left) leaves its workspace at t = 0.000 s: ...
    """
    step_length = _positive("tripod_gait", "step_length (mm)", step_length)
    step_height = _positive("tripod_gait", "step_height (mm)", step_height)
    body_height = _positive("tripod_gait", "body_height (mm)", body_height)
    speed = _positive("tripod_gait", "speed (mm/s)", speed)
    rate_hz = _positive("tripod_gait", "rate_hz (1/s)", rate_hz)
    foot_reach = _positive("tripod_gait", "foot_reach (mm)", foot_reach)
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ValueError(f"tripod_gait: cycles must be an integer >= 1, got {cycles!r}")
    period = step_length / speed
    if period * rate_hz < 4:
        raise ValueError(f"tripod_gait: rate_hz = {rate_hz} gives {period * rate_hz:.3g} samples per "
                         f"{period:.3g} s cycle; need >= 4 (raise rate_hz to >= {4 / period:.3g})")
    mounts = hexapod_mounts()
    n_samples = int(math.floor(cycles * period * rate_hz + 1e-9)) + 1
    t = np.arange(n_samples) / rate_hz
    body_xyz = np.zeros((n_samples, 3))
    body_xyz[:, 0] = speed * t
    body_xyz[:, 2] = body_height
    body_rpy = np.zeros((n_samples, 3))

    # phase of tripod 1-3-5 in [0, 1): it swings in [0, 0.5), stands in [0.5, 1); 2-4-6 half a cycle later
    cyc = t / period
    phase = cyc - np.floor(cyc)
    a_stands = phase >= 0.5
    odd = np.array([leg in HEXAPOD_TRIPODS[0] for leg in range(1, 7)])
    stance = np.where(odd, a_stands[:, None], ~a_stands[:, None])
    # half-cycle fraction u in [0, 1) of each leg's current swing or stance
    u_a = np.where(a_stands, 2 * phase - 1, 2 * phase)
    u = np.broadcast_to(u_a[:, None], stance.shape)
    stroke = step_length / 2                                 # foot travel relative to the body per stance, mm
    fwd, up = _swing_profile(u)
    # foot x relative to the neutral foothold, in the body frame (= world x minus body x), mm
    dx = np.where(stance, stroke / 2 - stroke * u, -stroke / 2 - stroke * u + step_length * fwd)
    dz = np.where(stance, 0.0, step_height * up)

    neutral = (mounts @ np.array([foot_reach, 0.0, 0.0, 1.0]))[:, :2]   # foot_reach mm along each x0: body x, y mm
    feet_target = np.empty((n_samples, 6, 3))
    feet_target[..., 0] = body_xyz[:, None, 0] + neutral[:, 0] + dx
    feet_target[..., 1] = neutral[:, 1]
    feet_target[..., 2] = dz
    W = body_pose(body_xyz, body_rpy)[:, None] @ mounts       # (T, 6, 4, 4) frame 0 of each leg in world
    Winv_R = np.swapaxes(W[..., :3, :3], -1, -2)
    p0 = np.einsum("...ij,...j->...i", Winv_R, feet_target - W[..., :3, 3])

    _, _, dist, out = _leg_plane(p0, table)
    if np.any(out):
        lo, hi = reach_range(table)
        k, leg = (int(i) for i in np.argwhere(out)[0])
        raise ValueError(
            f"tripod_gait: leg {leg + 1} ({HEXAPOD_LEG_NAMES[leg]}) leaves its workspace at t = {t[k]:.3f} s: "
            f"its foot target is {dist[k, leg]:.1f} mm from joint 2, the leg reaches {lo:g} to {hi:g} mm; "
            f"use a shorter step_length, a lower step_height or body_height, or a smaller foot_reach")
    q = ik(p0, table)
    bad = _outside_limits(q)
    if np.any(bad):
        k, leg, j = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(
            f"tripod_gait: leg {leg + 1} ({HEXAPOD_LEG_NAMES[leg]}) breaks the limit of joint {j + 1} at "
            f"t = {t[k]:.3f} s: q{j + 1} = {q[k, leg, j]:.4f} rad, JOINT_LIMITS allow "
            f"[{JOINT_LIMITS[j, 0]:.4f}, {JOINT_LIMITS[j, 1]:.4f}] rad")
    feet = hexapod_feet(body_xyz, body_rpy, q, mounts, table)
    for arr in (t, body_xyz, body_rpy, q, feet, stance, mounts):
        arr.setflags(write=False)   # a computed gait is a record: read-only arrays
    return TripodGait(t=t, body_xyz=body_xyz, body_rpy=body_rpy, q=q, feet=feet, stance=stance,
                      mounts=mounts, period=period, step_length=step_length, step_height=step_height,
                      body_height=body_height, speed=speed)


def support_margin(feet, stance, point):
    """Static stability margin, mm, shape (T,): signed distance of `point` to the support polygon's nearest edge.

    feet : (T, m, 3) world foot positions, mm; stance : (T, m) bool; point : (T, 2) or (T, 3)
    world positions (the body centre; only x, y are used: its ground projection).
    The support polygon is the convex hull of the stance feet's ground projections.
    Positive inside (the body cannot tip over), negative outside; -inf when fewer than three
    stance feet span an area. Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> feet = np.array([[[0, 0, 0], [100, 0, 0], [0, 100, 0]]], float)
    >>> support_margin(feet, np.ones((1, 3), bool), [[20, 30]]).round(6)
    array([20.])
    """
    feet, stance, point = np.asarray(feet, float), np.asarray(stance, bool), np.asarray(point, float)
    if feet.ndim != 3 or stance.shape != feet.shape[:2] or point.shape[:1] != feet.shape[:1] or point.ndim != 2:
        raise ValueError(f"support_margin: need feet (T, m, 3), stance (T, m), point (T, 2|3); "
                         f"got {feet.shape}, {stance.shape}, {point.shape}")
    if not (np.all(np.isfinite(feet)) and np.all(np.isfinite(point))):
        raise ValueError("support_margin: feet and point must be finite (mm); found NaN or inf")
    out = np.full(len(feet), -np.inf)
    for k in range(len(feet)):
        hull = _convex_hull_ccw(feet[k, stance[k], :2])
        if len(hull) < 3:
            continue
        edge = np.roll(hull, -1, axis=0) - hull
        rel = point[k, :2] - hull
        # left of each counter-clockwise edge is inside; cross(edge, rel) / |edge| is the signed distance
        out[k] = np.min((edge[:, 0] * rel[:, 1] - edge[:, 1] * rel[:, 0]) / np.hypot(edge[:, 0], edge[:, 1]))
    return out


def _convex_hull_ccw(points):
    """Vertices (h, 2) of the convex hull of points (m, 2), counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 9))))
    if len(pts) < 3:
        return np.array(pts).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-9:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-9:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def stance_footholds(feet, stance):
    """Where each stance foot was put down: feet (T, m, 3) with every stance sample replaced by the
    foot's position at the first sample of that stance; swing samples unchanged. mm, world frame.

    ``np.abs(feet - stance_footholds(feet, stance)).max()`` is the largest slip of any stance foot.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> feet = np.array([[[0, 0, 5]], [[1, 0, 0]], [[1.5, 0, 0]], [[2, 0, 3]]], float)
    >>> stance_footholds(feet, [[False], [True], [True], [False]])[:, 0, 0]
    array([0., 1., 1., 2.])
    """
    feet, stance = np.asarray(feet, float), np.asarray(stance, bool)
    if feet.ndim != 3 or feet.shape[-1] != 3 or stance.shape != feet.shape[:2]:
        raise ValueError(f"stance_footholds: need feet (T, m, 3) and stance (T, m), got {feet.shape}, {stance.shape}")
    k = np.arange(len(feet))[:, None]
    touchdown = stance & ~np.vstack([np.zeros((1, stance.shape[1]), bool), stance[:-1]])
    start = np.maximum.accumulate(np.where(touchdown, k, 0), axis=0)   # sample index of the current stance's start
    held = np.take_along_axis(feet, start[..., None], axis=0)
    return np.where(stance[..., None], held, feet)


def fit_body_pose(q, footholds, stance, mounts=None, table=LEG):
    """The body pose the stance legs hold: rigid fit of the body to the planted feet, per sample.

    q : (T, m, 3) rad; footholds : (T, m, 3) mm, world frame (e.g. ``stance_footholds``);
    stance : (T, m) bool, at least 3 non-collinear stance feet per sample; mounts : (m, 4, 4).
    Each stance foot is at P = mounts[leg] @ fk(q) in the body frame and at Q in the world;
    the rotation R and translation p minimising sum |R P + p - Q|^2 (Kabsch, via the SVD)
    are the body pose. Returns (body_xyz (T, 3) mm, body_rpy (T, 3) rad with
    R = Rz(yaw) Ry(pitch) Rx(roll), residual (T,) mm: the largest |R P + p - Q| of a stance foot).
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> g = tripod_gait(cycles=1)
    >>> xyz, rpy, res = fit_body_pose(g.q, g.feet, g.stance)
    >>> bool(np.allclose(xyz, g.body_xyz, atol=1e-9) and np.allclose(rpy, 0, atol=1e-12))
    True
    """
    mounts = hexapod_mounts() if mounts is None else _check_pose(mounts, "fit_body_pose: mounts")
    q, Q, w = np.asarray(q, float), np.asarray(footholds, float), np.asarray(stance, float)
    if q.shape[-2:] != (len(mounts), table.n) or Q.shape != q.shape[:-1] + (3,) or w.shape != q.shape[:-1]:
        raise ValueError(f"fit_body_pose: need q (T, {len(mounts)}, {table.n}), footholds (T, {len(mounts)}, 3) "
                         f"and stance (T, {len(mounts)}); got {q.shape}, {Q.shape}, {w.shape}")
    if not np.all(np.isfinite(Q)):
        raise ValueError("fit_body_pose: footholds must be finite (mm); found NaN or inf")
    if np.any(w.sum(axis=-1) < 3):
        k = int(np.argmax(w.sum(axis=-1) < 3))
        raise ValueError(f"fit_body_pose: sample {k} has {int(w[k].sum())} stance feet; the fit needs at least 3")
    P = hexapod_feet(np.zeros(3), np.zeros(3), q, mounts, table)     # stance feet in the body frame, mm
    n = w.sum(axis=-1)[..., None]
    Pc = (w[..., None] * P).sum(axis=-2) / n
    Qc = (w[..., None] * Q).sum(axis=-2) / n
    H = np.einsum("...l,...li,...lj->...ij", w, P - Pc[..., None, :], Q - Qc[..., None, :])
    U, _, Vt = np.linalg.svd(H)
    D = np.ones(H.shape[:-1])
    D[..., -1] = np.sign(np.linalg.det(np.swapaxes(Vt, -1, -2) @ np.swapaxes(U, -1, -2)))
    R = np.swapaxes(Vt, -1, -2) @ (D[..., :, None] * np.swapaxes(U, -1, -2))
    p = Qc - np.einsum("...ij,...j->...i", R, Pc)
    rpy = np.stack([np.arctan2(R[..., 2, 1], R[..., 2, 2]),
                    np.arcsin(np.clip(-R[..., 2, 0], -1.0, 1.0)),
                    np.arctan2(R[..., 1, 0], R[..., 0, 0])], axis=-1)
    err = np.linalg.norm(np.einsum("...ij,...lj->...li", R, P) + p[..., None, :] - Q, axis=-1)
    return p, rpy, np.where(w > 0, err, 0.0).max(axis=-1)


_TRIPOD_RGBA = ((0.00, 0.45, 0.74, 1.0), (0.85, 0.33, 0.10, 1.0))   # trails: tripod 1-3-5 blue, 2-4-6 orange


def _check_gait(gait, where):
    if not isinstance(gait, TripodGait):
        raise ValueError(f"{where}: gait must be a TripodGait (from tripod_gait), got {type(gait).__name__}")


def add_hexapod(vis, gait, name="hexapod", trails=True, ground_mm=(1200.0, 800.0)):
    """Draw the hexapod of a ``TripodGait`` in Meshcat at its first sample; return the body's node path.

    Nodes (world frame, mm converted to m by the viewer helpers): ``f"{name}/body"`` (pose
    ``body_pose``; a grey box of HEXAPOD_BODY_MM), under it the legs ``f"{name}/body/leg{i}"``
    (i = 1..6, ``add_leg`` with mount ``gait.mounts[i-1]``); ``f"{name}/ground"``, a slab of
    ``ground_mm`` (mm) whose top is z = 0, if ground_mm is not None; and, if ``trails``, each
    foot's whole world path ``f"{name}/trail{i}"`` (blue tripod 1-3-5, orange 2-4-6).
    ``animate_hexapod`` then moves it. Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> add_hexapod(None, gait=None)
    Traceback (most recent call last):
    ...
    ValueError: add_hexapod: gait must be a TripodGait (from tripod_gait), got NoneType
    """
    _check_gait(gait, "add_hexapod")
    mg = _meshcat().geometry
    if ground_mm is not None:
        add_ground(vis, z_mm=0.0, size_mm=ground_mm, name=f"{name}/ground")
    body = f"{name}/body"
    vis[body].set_transform(_to_m(body_pose(gait.body_xyz[0], gait.body_rpy[0])))
    vis[body]["box"].set_object(mg.Box(_to_m(HEXAPOD_BODY_MM)), _material((0.55, 0.57, 0.60, 1.0)))
    for i in range(1, len(gait.mounts) + 1):
        add_leg(vis, f"{body}/leg{i}", mount=gait.mounts[i - 1], q=gait.q[0, i - 1])
        if trails:
            rgba = _TRIPOD_RGBA[0 if i in HEXAPOD_TRIPODS[0] else 1]
            add_path(vis, gait.feet[:, i - 1], name=f"{name}/trail{i}", rgba=rgba)
    return body


def animate_hexapod(vis, gait, name="hexapod", **kw):
    """Animate a hexapod drawn by ``add_hexapod``: the body pose and the six legs' q over gait.t.

    One ``animate`` call: legs ``{f"{name}/body/leg{i}": gait.q[:, i-1]}``, poses
    ``{f"{name}/body": body_pose(gait.body_xyz, gait.body_rpy)}``, fps = 1 / the sample step (1/s).
    Keywords go to ``animate`` (play, repetitions). Returns the Animation.
    Derived in notebooks/07-hexapod-tripod-gait.ipynb.

    >>> animate_hexapod(None, gait=np.zeros((10, 6, 3)))
    Traceback (most recent call last):
    ...
    ValueError: animate_hexapod: gait must be a TripodGait (from tripod_gait), got ndarray
    """
    _check_gait(gait, "animate_hexapod")
    fps = 1.0 / float(gait.t[1] - gait.t[0])
    legs = {f"{name}/body/leg{i}": gait.q[:, i - 1] for i in range(1, len(gait.mounts) + 1)}
    return animate(vis, legs, fps, poses={f"{name}/body": body_pose(gait.body_xyz, gait.body_rpy)}, **kw)
