"""hexleg_utils: the shared helper of the hexleg course: what two notebooks (or a notebook and another
helper function) use. The teaching happens in the notebooks; each docstring ends with the one that derives it.

Units: mm and rad, as in the seed; Pinocchio, URDF and Meshcat work in metres, converted at those
boundaries only, through ``MM_TO_M``. Standard DH (Spong): A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
Sections in derivation order: DH, symbolic, export, numeric, IK, plots, Pinocchio, motion, viewer, hexapod.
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
import types
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np
import sympy as sp
from sympy.simplify.fu import TR10i

__all__ = [
    "MM_TO_M", "DHTable", "LEG",
    "exact_angle", "dh_transform", "trig_simplify", "dh_symbols", "symbolic_transforms", "symbolic_jacobian",
    "latex_code", "numpy_code", "matlab_code", "matlab_function_block",
    "frames", "fk", "jacobian", "reach_range", "ik",
    "draw_leg", "leg_axes", "zoom_leg_axes",
    "LinkSolid", "LINK_SOLIDS", "JOINT_SOLID", "FOOT_SOLID", "link_solids", "pinocchio_model", "to_urdf",
    "JOINT_LIMITS", "SERVO_TORQUE_NM", "SERVO_SPEED_RAD_S", "STANCE_FOOT", "STEP",
    "dls_damping", "joint_rates", "resolved_rate", "step_path", "leg_step",
    "start_viewer", "viewer_running", "stop_viewer", "leg_solid_poses", "add_leg",
    "add_ground", "add_path", "frame_camera", "animate", "export_html",
    "HEXAPOD_LEG_NAMES", "HEXAPOD_TRIPODS", "HEXAPOD_BODY_MM", "HEXAPOD_BODY_KG", "HEXAPOD_HIPS",
    "hexapod_mounts", "body_pose", "TripodGait", "hexapod_feet", "tripod_gait", "add_hexapod", "animate_hexapod",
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
    """A standard (Spong) DH table of an n-joint revolute chain (theta_i = q_i, so q is not in it).

    a (n,) mm >= 0 along x_i; alpha (n,) rad in [-pi, pi] about x_i; d (n,) mm along z_{i-1} (zeros if
    omitted). A ValueError names the rows that break a rule. Notebook 01.
    """

    a: tuple
    alpha: tuple
    d: tuple = field(default=None)

    def __post_init__(self):
        a, alpha = _as_float_tuple("a", self.a), _as_float_tuple("alpha", self.alpha)
        d = _as_float_tuple("d", self.d) if self.d is not None else (0.0,) * len(a)
        if not (len(a) == len(alpha) == len(d)):
            raise ValueError(f"DHTable: a, alpha and d must have equal lengths, got {len(a)}, {len(alpha)} "
                             f"and {len(d)}")
        if len(a) == 0:
            raise ValueError("DHTable: a table needs at least one joint, got 0 rows")
        neg = [i + 1 for i, v in enumerate(a) if v < 0]
        if neg:
            raise ValueError(f"DHTable.a is a distance (mm) and must be >= 0; rows {neg} (1-based) are negative: "
                             f"{[a[i - 1] for i in neg]} (flip the sign of the next x axis instead)")
        wide = [i + 1 for i, v in enumerate(alpha) if abs(v) > math.pi + 1e-12]
        if wide:
            raise ValueError(f"DHTable.alpha must lie in [-pi, pi] rad; rows {wide} (1-based) are outside")
        for name, value in (("a", a), ("alpha", alpha), ("d", d)):
            object.__setattr__(self, name, value)

    @property
    def n(self):
        """Number of joints (rows of the table)."""
        return len(self.a)

    def rows(self):
        """The table as rows (i, a_i mm, alpha_i rad, d_i mm), i from 1, for printing.

        >>> LEG.rows()[0]
        (1, 50.0, -1.5707963267948966, 0.0)
        """
        return [(i + 1, self.a[i], self.alpha[i], self.d[i]) for i in range(self.n)]

LEG = DHTable(a=(50.0, 100.0, 100.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(0.0, 0.0, 0.0))
"""The seed's leg (report, Table 1): coxa a1 = 50 mm, femur a2 = 100 mm, tibia a3 = 100 mm."""

# --------------------------------------------------------------------- symbolic

def exact_angle(angle):
    """An angle (rad) as an exact multiple of pi (denominator <= 12) if it is one, else a Float. Notebook 01.

    >>> exact_angle(-math.pi / 2), exact_angle(0.3)
    (-pi/2, 0.300000000000000)
    """
    if isinstance(angle, sp.Basic):
        return angle
    frac = Fraction(float(angle) / math.pi).limit_denominator(12)
    if abs(float(frac) * math.pi - float(angle)) < 1e-12:
        return sp.Rational(frac.numerator, frac.denominator) * sp.pi
    return sp.Float(angle)

def dh_transform(theta, d, a, alpha):
    """A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha), 4x4 sympy; symbols or numbers (mm, rad). Notebook 01.

    >>> dh_transform(sp.Symbol('theta'), 0, 50, -sp.pi / 2)[:, 3].T
    Matrix([[50*cos(theta), 50*sin(theta), 0, 1]])
    """
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])

def trig_simplify(expr):
    """Simplify a DH-chain expression or Matrix to the compact form a student writes, fast.

    Expand; sin^2 -> 1 - cos^2; Fu's TR10i (cos a cos b - sin a sin b -> cos(a + b)); factor.
    Notebook 02.

    >>> trig_simplify(sp.cos(sp.Symbol('q'))**2 + sp.sin(sp.Symbol('q'))**2)
    1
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
    """The real symbols (q, a, d) of an n-joint chain: q1..qn (rad), a1..an, d1..dn (mm). Notebook 01.

    >>> dh_symbols(3)[0]
    (q1, q2, q3)
    """
    return tuple(sp.symbols(f"{x}1:{n + 1}", real=True) for x in "qad")

@functools.lru_cache(maxsize=None)
def _symbolic_chain(table, symbolic_lengths, simplify=True):
    q, a_sym, d_sym = dh_symbols(table.n)
    tidy = trig_simplify if simplify else (lambda M: M)
    T = sp.eye(4)
    Ts = []
    for i in range(table.n):
        a_i = a_sym[i] if symbolic_lengths else sp.nsimplify(table.a[i])
        d_i = 0 if table.d[i] == 0 else d_sym[i] if symbolic_lengths else sp.nsimplify(table.d[i])
        T = tidy(T * dh_transform(q[i], d_i, a_i, exact_angle(table.alpha[i])))
        Ts.append(T)
    z = [sp.Matrix([0, 0, 1])] + [T[:3, 2] for T in Ts]
    o = [sp.zeros(3, 1)] + [T[:3, 3] for T in Ts]
    cols = [sp.Matrix.vstack(z[i].cross(o[-1] - o[i]), z[i]) for i in range(table.n)]
    J = tidy(sp.Matrix.hstack(*cols))
    return tuple(Ts), J

def symbolic_transforms(table=LEG):
    """[T_1^0, ..., T_n^0], 4x4 sympy in q1..qn (rad), a1..an (mm) and the non-zero d_i; exact twists.

    Notebook 02.

    >>> symbolic_transforms()[0][:3, 3].T
    Matrix([[a1*cos(q1), a1*sin(q1), 0]])
    """
    return list(_symbolic_chain(table, True)[0])

def symbolic_jacobian(table=LEG):
    """The 6 x n geometric Jacobian [J_v; J_omega] of the foot in frame 0, sympy; mm/rad over 1.

    Column i is [z_{i-1} x (o_n - o_{i-1}); z_{i-1}]. Notebook 03.

    >>> symbolic_jacobian()[:, 0].T
    Matrix([[-(a1 + a2*cos(q2) + a3*cos(q2 + q3))*sin(q1), (a1 + a2*cos(q2) + a3*cos(q2 + q3))*cos(q1), 0, 0, 0, 1]])
    """
    return _symbolic_chain(table, True)[1]

# ---------------------------------------------------------------------- export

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
    r"""LaTeX source ``name = [matrix]`` of a sympy matrix. Notebook 03.

    >>> latex_code(sp.Matrix([[sp.cos(sp.Symbol('q1')), 0]]), 'v')
    'v = \\left[\\begin{matrix}\\cos{\\left(q_{1} \\right)} & 0\\end{matrix}\\right]'
    """
    if not isinstance(matrix, sp.MatrixBase):
        raise ValueError(f"latex_code: matrix must be a sympy Matrix, got {type(matrix).__name__}")
    return f"{name} = {sp.latex(matrix)}"

def numpy_code(matrix, name, table=LEG):
    """Python source of ``def name(q1, ..., qn, a1=...)`` returning the matrix as an array. Notebook 03.

    Scalar angles (rad); lengths (mm) default to the table's; needs ``import numpy as np``.

    >>> print(numpy_code(sp.Matrix([[sp.Symbol('a1', real=True)]]), 'f', DHTable(a=(50,), alpha=(0,))))
    def f(q1, a1=50):
        return np.array([
            [a1],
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
    """MATLAB/Octave source ``name = [...; ...];``, a row per line, element-wise (``.*``). Notebook 03.

    >>> print(matlab_code(sp.Matrix([[sp.Symbol('a1') * sp.cos(sp.Symbol('q1')), 0], [0, 1]]), 'M'))
    M = [a1.*cos(q1), 0;
         0, 1];
    """
    _check_export(matrix, name, "matlab_code")
    indent = " " * (len(name) + 4)
    rows = [", ".join(sp.octave_code(e) for e in matrix.row(i)) for i in range(matrix.rows)]
    return f"{name} = [" + (";\n" + indent).join(rows) + "];"

def matlab_function_block(table=LEG):
    """The seed's Simulink MATLAB Function block ``y = fcn(u)`` (its Algorithm 2), regenerated from sympy.

    u = [q1 ... qn dx dy dz] (rad, mm/s in frame 0); y = pinv(jac) [dx; dy; dz; 0; 0; 0] (rad/s).
    Runs in GNU Octave (tests/test_export.py). Notebook 03.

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
        lengths, joints, rates, matlab_code(symbolic_jacobian(table), "jac"),
        "y = pinv(jac) * [dx; dy; dz; 0; 0; 0];", "end"])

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
    """lambdified (frames, foot, jacobian) of the symbolic chain with the table's numbers: each takes
    q1..qn (floats or arrays) and returns the flat list of entries. Only tables with exact twists are
    simplified first (for random twists it costs seconds and gains little)."""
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
    """Poses of frames 0..n in frame 0, (..., n + 1, 4, 4), mm, at q (..., n) rad. Notebook 01.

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
    """Foot position o_n in frame 0, (..., 3) mm, at joint angles q (..., n) rad. Notebook 02.

    >>> fk(np.zeros((4, 5, 3))).shape
    (4, 5, 3)
    """
    return _evaluate(_numeric_chain(table)[1], q, table, (3,))

def jacobian(q, table=LEG):
    """Geometric Jacobian [J_v; J_omega] of the foot in frame 0, (..., 6, n), mm/rad over 1. Notebook 03.

    >>> jacobian([0, 0, 0])[:3] + 0.0
    array([[   0.,    0.,    0.],
           [ 250.,    0.,    0.],
           [   0., -200., -100.]])
    """
    return _evaluate(_numeric_chain(table)[2], q, table, (6, table.n))

# --------------------------------------------------------------------------- IK

def _closed_form(table):
    """True for the tables ``ik`` solves: 3 joints, alpha = (-pi/2, 0, 0), d2 = d3 = 0 (any lengths, d1)."""
    return (isinstance(table, DHTable) and table.n == 3 and abs(table.alpha[0] + math.pi / 2) < 1e-12
            and table.alpha[1] == 0 and table.alpha[2] == 0 and table.d[1] == 0 and table.d[2] == 0)

def _check_ik_table(table):
    if not _closed_form(table):
        raise ValueError("ik: the closed form is for a 3-joint leg with alpha = (-pi/2, 0, 0) "
                         f"and d2 = d3 = 0 (d1 free); got {table!r}")

def reach_range(table=LEG):
    """(r_min, r_max) mm, the foot's distances from joint 2: |a2 - a3| and a2 + a3. Notebook 01.

    >>> reach_range()
    (0.0, 200.0)
    """
    _check_ik_table(table)
    return abs(table.a[1] - table.a[2]), table.a[1] + table.a[2]

def _leg_plane(p, table):
    """Foot positions p (..., 3) mm, frame 0, seen from joint 2: r along the coxa, h downward, dist (mm)."""
    x, y, z = np.moveaxis(p, -1, 0)
    r = np.hypot(x, y) - table.a[0]
    h = table.d[0] - z
    return r, h, np.hypot(r, h)

def _check_reach(p, table, where, subject):
    """The one reach check: a ValueError naming the first foot position of p (..., 3) mm, frame 0, farther
    from joint 2 than ``reach_range`` allows (by more than 1e-9 of r_max: rounding); ``subject(index)``
    says which position it is."""
    dist = _leg_plane(p, table)[2]
    lo, hi = reach_range(table)
    out = (dist > hi * (1 + 1e-9)) | (dist < lo - 1e-9 * hi)
    if np.any(out):
        idx = tuple(int(i) for i in np.argwhere(out)[0]) if out.ndim else ()
        raise ValueError(f"{where}: {subject(idx)} is out of reach: p = {np.round(p[idx], 6).tolist()} mm is "
                         f"{float(np.round(dist[idx], 6))} mm from joint 2, the leg reaches {lo:g} to {hi:g} mm")

def ik(p, table=LEG, knee="up"):
    """Closed-form IK: joint angles q (..., 3) rad that put the foot at p (..., 3) mm, frame 0.

    knee "up" (q3 >= 0, the hexapod stance) or "down"; q1 = atan2(y, x), the coxa toward the foot
    (the branch q1 + pi is not returned). A ValueError names a target out of reach or not finite.
    Notebook 01 (the leg plane).

    >>> ik([150, 0, -100]).round(4)  # femur level, tibia straight down
    array([0.    , 0.    , 1.5708])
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
    _check_reach(p, table, "ik", lambda idx: f"target p[{idx}]")
    _, a2, a3 = table.a
    r, h, dist = _leg_plane(p, table)
    c3 = np.clip((dist ** 2 - a2 ** 2 - a3 ** 2) / (2 * a2 * a3), -1.0, 1.0)
    q3 = np.arccos(c3) * (1.0 if knee == "up" else -1.0)
    q2 = np.arctan2(h, r) - np.arctan2(a3 * np.sin(q3), a2 + a3 * np.cos(q3))
    return np.stack([np.arctan2(p[..., 1], p[..., 0]), q2, q3], axis=-1)

# ------------------------------------------------------------------------ plots

_TRIAD_COLORS = ("tab:red", "tab:green", "tab:blue")   # x, y, z axes of a frame
_frames_of = frames   # draw_leg's `frames` flag shadows the function inside it

def _positive(where, name, value, *, zero_ok=False):
    """float(value), or a ValueError "where: name must be ..." unless it is a finite real number > 0
    (>= 0 with zero_ok); strings and bools are refused, not converted."""
    rule = ">= 0" if zero_ok else "> 0"
    if isinstance(value, (str, bytes, bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{where}: {name} must be a number {rule}; got {value!r}")
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
        raise ValueError(f"{where}: {name} must be finite and {rule}; got {value!r}")
    return float(value)

def draw_leg(ax, q, table=LEG, frames=True, triad_mm=30.0, color="C0"):
    """Draw the leg at q (n,) rad on a 3D axes, frame 0, mm, with each frame's triad if ``frames``.

    Returns {"links": Line3D through o_0..o_n, "triads": per frame its (x, y, z) Line3Ds, "labels":
    per frame its Text}. Notebook 01.
    """
    q = np.asarray(q, dtype=float)
    if q.shape != (table.n,):
        raise ValueError(f"draw_leg: q must have shape ({table.n},) (one configuration, rad), got shape {q.shape}")
    if frames:
        triad_mm = _positive("draw_leg", "triad_mm (mm)", triad_mm)
    T = _frames_of(q, table)
    o = T[:, :3, 3]
    (links,) = ax.plot(o[:, 0], o[:, 1], o[:, 2], "-o", color=color, lw=3, ms=5)
    triads, labels = [], []
    if frames:
        for i, Ti in enumerate(T):
            ends = o[i] + triad_mm * Ti[:3, :3].T          # rows: tips of x_i, y_i, z_i
            triads.append(tuple(ax.plot(*np.stack([o[i], tip]).T, color=c, lw=1.5)[0]
                                for tip, c in zip(ends, _TRIAD_COLORS)))
            labels.append(ax.text(*(o[i] - 0.25 * triad_mm * Ti[:3, 2]), str(i), fontsize=9))
    return {"links": links, "triads": triads, "labels": labels}

def leg_axes(ax, table=LEG, title=None):
    """A 3D axes for the leg in frame 0: mm labels, equal aspect, a cube of half-width sum(a) + sum(|d|).

    Notebook 01.

    >>> from matplotlib.figure import Figure
    >>> leg_axes(Figure().add_subplot(projection="3d")).get_xlim()
    (np.float64(-250.0), np.float64(250.0))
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
    """Zoom a 3D axes onto points (..., 3) mm, frame 0: one cube around them plus margin_mm, equal aspect.

    Notebook 01.
    """
    p = np.asarray(points_mm, dtype=float)
    if p.ndim == 0 or p.shape[-1] != 3 or p.size == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"zoom_leg_axes: points_mm must be finite points (..., 3) in mm, got shape {p.shape}")
    margin_mm = _positive("zoom_leg_axes", "margin_mm (mm)", margin_mm)
    lo, hi = p.reshape(-1, 3).min(axis=0), p.reshape(-1, 3).max(axis=0)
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
    """The solid of a link, joint housing or foot, for Pinocchio, URDF and Meshcat: shape "tube", "cylinder"
    or "sphere"; mm; length_mm None for a link tube (o_{i-1} to o_i); density_kg_m3 None: no mass. Notebook 04."""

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
"""Link i is an aluminium tube from o_{i-1} to o_i: its mass, COM and inertia go into ``pinocchio_model``."""

JOINT_SOLID = LinkSolid("joint", "cylinder", 30.0, None, 36.0, None, "servo housing (visual only)",
                        (0.25, 0.25, 0.25, 1.0))
"""Joint i's housing: a dark-grey cylinder centred at o_{i-1}, its axis along z_{i-1}; no mass."""

FOOT_SOLID = LinkSolid("foot", "sphere", 16.0, None, None, None, "rubber foot pad (visual only)",
                       (0.10, 0.10, 0.10, 1.0))
"""The foot: a black sphere centred at o_n (the foot point); no mass."""

def link_solids(table=LEG):
    """The table's ``LinkSolid`` s: LINK_SOLIDS, or for n != 3 rows LINK_SOLIDS[i % 3] as "link1".."linkn".

    Notebook 04.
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

def pinocchio_model(table=LEG):
    """The leg as a Pinocchio model in SI units (m, kg): ``(model, foot_frame_id)``, q the table's q.

    Joint i turns about its z at DH frame i-1 and carries its ``link_solids`` tube; frames "frame0"..
    "framen" and "foot"; gravity -9.81 m/s^2 along z_0; limits JOINT_LIMITS, SERVO_TORQUE_NM,
    SERVO_SPEED_RAD_S. mm -> m here only. Notebook 04.
    """
    import pinocchio as pin
    links = _link_geometry_m(table)
    model = pin.Model()
    model.name = "hexleg"
    parent_frame = model.addFrame(pin.Frame("frame0", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    joint = 0
    for i, (solid, _, _, mass, com, inertia) in enumerate(links):
        placement = pin.SE3.Identity() if i == 0 else pin.SE3(_dh_row_m(table, i - 1))
        lower, upper = JOINT_LIMITS[i % 3]
        joint = model.addJoint(joint, pin.JointModelRZ(), placement, f"joint{i + 1}", np.array([SERVO_TORQUE_NM]),
                               np.array([SERVO_SPEED_RAD_S]), np.array([lower]), np.array([upper]))
        model.appendBodyToJoint(joint, pin.Inertia(mass, com, inertia), pin.SE3.Identity())
        parent_frame = model.addBodyFrame(solid.name, joint, pin.SE3.Identity(), parent_frame)
        model.addFrame(pin.Frame(f"frame{i + 1}", joint, parent_frame, pin.SE3(_dh_row_m(table, i)),
                                 pin.FrameType.OP_FRAME))
    foot = model.addFrame(pin.Frame("foot", joint, parent_frame, pin.SE3(_dh_row_m(table, table.n - 1)),
                                    pin.FrameType.OP_FRAME))
    return model, foot

def to_urdf(table=LEG):
    """URDF text of ``pinocchio_model(table)`` (m, kg, the same limits), numbers written to round-trip exactly.

    Links "hip", one per row (inertial and visuals of its solids) and "foot" (fixed at DH frame n).
    Notebook 04.

    >>> to_urdf().splitlines()[1]
    '<robot name="hexleg">'
    """
    links = _link_geometry_m(table)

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
            f'    <limit lower="{num(JOINT_LIMITS[i % 3, 0])}" upper="{num(JOINT_LIMITS[i % 3, 1])}" '
            f'effort="{num(SERVO_TORQUE_NM)}" velocity="{num(SERVO_SPEED_RAD_S)}"/>',
            '  </joint>',
            f'  <link name="{solid.name}">',
            f'    <!-- {solid.material}: {solid.diameter_mm} mm x {solid.wall_mm} mm wall, '
            f'{solid.density_kg_m3} kg/m^3 -->',
            '    <inertial>', f'      <origin xyz="{num(*com)}" rpy="0.0 0.0 0.0"/>',
            f'      <mass value="{num(mass)}"/>',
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
JOINT_LIMITS.setflags(write=False)
"""Servo travel of joints 1..3, (3, 2) rad, rows (min, max), read-only: the one limit set (notebook 01's
sliders, the URDF, every check). 180 deg servos, the knee's centred at q3 = pi/2, so 0 (straight) <= q3
<= pi (folded): ``ik``'s knee-up branch. Notebook 05."""

SERVO_TORQUE_NM = 0.98
SERVO_SPEED_RAD_S = 6.5
"""The servo class behind JOINT_LIMITS, the URDF's effort and velocity: a standard-size hobby servo,
10 kg·cm stall torque and 0.16 s per 60 deg at 6 V (0.98 N·m, 6.5 rad/s)."""

STANCE_FOOT = np.array([150.0, 0.0, -100.0])
STANCE_FOOT.setflags(write=False)
"""The neutral foot, mm, frame 0: q = (0, 0, pi/2), coxa out, femur level, tibia vertical, the hip
100 mm above the ground. Mid-stance of ``step_path`` and of every leg of ``tripod_gait``; read-only."""

STEP = types.MappingProxyType({"step_length": 60.0, "step_height": 30.0, "period": 1.0, "duty": 0.5})
"""The course's one step (read-only), for ``step_path``, ``leg_step`` and ``tripod_gait``: step_length, the
stance stroke (mm the foot moves back relative to the hip on the ground = the body's advance per stance);
step_height (mm), period (s), duty (stance fraction). Body speed step_length / (duty period) = 120 mm/s."""

_SOLVERS = ("jv", "pinv6", "dls")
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

def _check_limits(q, where, at=str):
    """The one joint-limit check: raise a ValueError naming the first joint of q (..., 3) rad outside
    JOINT_LIMITS (beyond 1e-9 rad of rounding); ``at(index)`` says where in the batch it happened."""
    q = np.asarray(q, dtype=float)
    bad = (q < JOINT_LIMITS[:, 0] - _LIMIT_SLACK) | (q > JOINT_LIMITS[:, 1] + _LIMIT_SLACK) | ~np.isfinite(q)
    if np.any(bad):
        *idx, j = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{where}: joint {j + 1} leaves its limit {at(tuple(idx))}: q{j + 1} = {q[(*idx, j)]:.6g} "
                         f"rad, JOINT_LIMITS allow {JOINT_LIMITS[j, 0]:.6g} to {JOINT_LIMITS[j, 1]:.6g} rad")

def _damping(Jv, table):
    """lam (mm), shape (...), of the Nakamura-Hanafusa rule for J_v (..., 3, 3): see ``dls_damping``."""
    a1, a2, a3 = table.a
    w, w0 = np.abs(np.linalg.det(Jv)), _DLS_W0 * a2 * a3 * (a1 + a2 + a3) + 1e-300   # mm^3; 1e-300: w / w0 finite
    return np.where(w < w0, _DLS_LAM0 * (1.0 - w / w0), 0.0)

def dls_damping(q, *, table=LEG):
    """Damping lam (mm), (...), of the "dls" solver at q (..., 3) rad: 10 mm (1 - w / w0) for
    w = |det J_v| < w0 = 0.1 a2 a3 (a1 + a2 + a3), else 0. Notebook 05.

    >>> float(dls_damping([0, 0, 0])), float(dls_damping(ik(STANCE_FOOT)))   # straight knee; stance
    (10.0, 0.0)
    """
    _check_leg3(table)
    return _damping(jacobian(q, table)[..., :3, :], table)

def _rates(q, J, v, solver, table):
    """The one solver rule of ``joint_rates``: rates (..., 3) rad/s from J (..., 6, 3) at q and v (..., 3) mm/s."""
    Jv = J[..., :3, :]
    A, rhs = Jv, v
    if solver != "jv":
        Js = J if solver == "pinv6" else Jv
        A = np.swapaxes(Js, -1, -2) @ Js
        rhs = (np.swapaxes(Jv, -1, -2) @ v[..., None])[..., 0]
    if solver == "dls":
        lam = _damping(Jv, table)
        undamped = (lam == 0)[..., None]                  # there: the jv system, to the last bit
        A = np.where(undamped[..., None], Jv, A + (lam ** 2)[..., None, None] * np.eye(3))
        rhs = np.where(undamped, v, rhs)
    else:
        scale = ((A * A).sum(axis=(-2, -1)) / 3.0) ** 1.5   # (rms singular value)^3
        singular = np.abs(np.linalg.det(A)) <= _SINGULAR * scale
        if singular.any():
            idx = tuple(int(i) for i in np.argwhere(singular)[0])
            raise ValueError(f"joint_rates: the Jacobian is singular at q = {np.round(q[idx], 6).tolist()} rad "
                             f"(solver {solver!r}); use solver='dls' or keep away from the straight or folded "
                             f"knee and the hip axis")
    return np.linalg.solve(A, rhs[..., None])[..., 0]

def joint_rates(q, v, *, solver="jv", table=LEG):
    """Joint rates q_dot (..., 3) rad/s for a wanted foot velocity v (..., 3) mm/s, frame 0.

    "jv" solves J_v q_dot = v; "pinv6" is the seed's pinv(J) [v; 0]; "dls" solves (J_v^T J_v + lam^2 I)
    q_dot = J_v^T v, lam = ``dls_damping``. The undamped solvers refuse a singular matrix (ValueError).
    Notebook 05.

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
    return _rates(q, jacobian(q, table), v, solver, table)

def _check_times(t, where, increasing=False):
    """t as a float array of times (s): finite, and for the loop 1-D, non-empty, strictly increasing."""
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: t must be an array of times in s; got {t!r}") from exc
    if not np.all(np.isfinite(t)):
        raise ValueError(f"{where}: t must be finite (s); found NaN or inf")
    if increasing and (t.ndim != 1 or t.size == 0):
        raise ValueError(f"{where}: t must be a non-empty 1-D array of times in s; got shape {t.shape}")
    if increasing and np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"{where}: t must be strictly increasing; t[{k}] = {t[k]} s, t[{k + 1}] = {t[k + 1]} s")
    return t

def _sample(fn, name, times, unit):
    """fn(times) for a vectorised callable: a finite (len(times), 3) array, or a clear error."""
    try:
        value = np.broadcast_to(np.asarray(fn(times), dtype=float), (len(times), 3))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"resolved_rate: {name}(t) must take an array of times (N,) s and return (N, 3) or (3,) "
                         f"{unit}; it raised {exc!r}") from exc
    if not np.all(np.isfinite(value)):
        raise ValueError(f"resolved_rate: {name}(t) must return finite values in {unit}; found NaN or inf")
    return value

def resolved_rate(q0, foot_velocity, t, *, solver="jv", integrator="rk4", gain=0.0, foot_path=None, table=LEG):
    """Integrate q_dot = ``joint_rates``(q, v(t)) from q0 (3,) rad; the angles at the times t, (len(t), 3) rad.

    foot_velocity(t), t (N,) s -> (N, 3) or (3,) mm/s, frame 0; "euler" or "rk4", one step per interval;
    gain (1/s) > 0 commands v + gain (foot_path(t) - fk(q)). The wanted path must stay in reach; a
    ValueError names the time of a singular solve or a joint leaving JOINT_LIMITS.
    Notebook 05, where the loop is written out.

    >>> q = resolved_rate(ik(STANCE_FOOT), lambda s: [0.0, 20.0, 0.0], np.linspace(0.0, 1.0, 101))
    >>> (fk(q[-1]) - STANCE_FOOT).round(9) + 0.0   # 1 s at 20 mm/s along y0
    array([ 0., 20.,  0.])
    """
    _check_choice("solver", solver, _SOLVERS)
    _check_choice("integrator", integrator, ("euler", "rk4"))
    _check_leg3(table)
    q0 = _check_q(q0, table)
    if q0.shape != (3,):
        raise ValueError(f"resolved_rate: q0 must have shape (3,) rad, got {q0.shape}")
    t = _check_times(t, "resolved_rate", increasing=True)
    for name, fn in (("foot_velocity", foot_velocity), ("foot_path", foot_path)):
        if not (callable(fn) or (fn is None and name == "foot_path")):
            raise ValueError(f"resolved_rate: {name} must be a callable of the times t (s); got {type(fn).__name__}")
    gain = _positive("resolved_rate", "gain (1/s)", gain, zero_ok=True)
    if gain > 0 and foot_path is None:
        raise ValueError("resolved_rate: gain > 0 closes the loop on the foot position: pass foot_path")
    _check_limits(q0, "resolved_rate", lambda _: "at the start (q0)")
    dt = np.diff(t)
    tm = t[:-1] + dt / 2                                   # RK4's midpoints
    V, Vm = _sample(foot_velocity, "foot_velocity", t, "mm/s"), _sample(foot_velocity, "foot_velocity", tm, "mm/s")
    if foot_path is None:
        P = fk(q0, table) + np.concatenate([np.zeros((1, 3)), np.cumsum(dt[:, None] * (V[:-1] + 4 * Vm + V[1:]) / 6,
                                                                         axis=0)])   # Simpson: exact for cubics
        Pm = P[:-1]
        what = "the integrated foot_velocity"
    else:
        P, Pm = _sample(foot_path, "foot_path", t, "mm"), _sample(foot_path, "foot_path", tm, "mm")
        what = "foot_path"
    if _closed_form(table):             # otherwise no closed-form workspace: the singularity test remains
        _check_reach(P, table, "resolved_rate", lambda k: f"{what} at t = {t[k[0]]:.6g} s")

    f_foot, f_jac = _numeric_chain(table)[1:]         # one configuration: skip jacobian()'s batch handling

    def rate(q, s, v, p):
        command = v + gain * (p - f_foot(*q)) if gain > 0 else v
        try:
            return _rates(q, np.array(f_jac(*q)).reshape(6, 3), command, solver, table)
        except ValueError as exc:
            raise ValueError(f"resolved_rate: at t = {s:.6g} s, {exc}") from None

    lo, hi = JOINT_LIMITS[:, 0] - _LIMIT_SLACK, JOINT_LIMITS[:, 1] + _LIMIT_SLACK
    q = np.empty((len(t), 3))
    q[0] = q0
    for k, h in enumerate(dt):
        k1 = rate(q[k], t[k], V[k], P[k])
        if integrator == "rk4":
            k2 = rate(q[k] + h / 2 * k1, tm[k], Vm[k], Pm[k])
            k3 = rate(q[k] + h / 2 * k2, tm[k], Vm[k], Pm[k])
            k4 = rate(q[k] + h * k3, t[k + 1], V[k + 1], P[k + 1])
            q[k + 1] = q[k] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:
            q[k + 1] = q[k] + h * k1
        if not ((q[k + 1] >= lo).all() and (q[k + 1] <= hi).all()):     # also False for NaN
            _check_limits(q[k + 1], "resolved_rate", lambda _: f"at t = {t[k + 1]:.6g} s")
    return q

def _gait_phase(t, period, duty, phase):
    """(in_swing, u): whether each time (s) is in the swing, and the fraction u in [0, 1) of its phase."""
    s = np.mod(np.asarray(t) / period + phase, 1.0)
    swing = 1.0 - duty
    in_swing = s < swing
    return in_swing, np.where(in_swing, s / swing, (s - swing) / duty)

def step_path(t, *, center=STANCE_FOOT, step_length=STEP["step_length"], step_height=STEP["step_height"],
              period=STEP["period"], duty=STEP["duty"], heading=math.pi / 2, phase=0.0):
    """One leg's walking foot path in frame 0, positions (..., 3) mm and velocities (..., 3) mm/s at t (...) s.

    Each period begins with the swing (1 - duty of it), then the stance: on the ground (center's z),
    moving back along the heading at V = step_length / (duty period). In swing the foot advances over
    the ground on a cycloid V period (u - sin(2 pi u) / (2 pi)) and lifts step_height sin^2(pi u) (u:
    swing fraction), so p and v are continuous. heading (rad from x0 toward y0): the body's forward
    direction; phase: fraction of a period added. Notebook 05.

    >>> step_path([0.0, 0.25, 0.5])[0].round(6) + 0.0          # lift-off, top of the swing, touch-down
    array([[ 150.,  -30., -100.],
           [ 150.,    0.,  -70.],
           [ 150.,   30., -100.]])
    """
    t = _check_times(t, "step_path")
    center = np.asarray(center, dtype=float)
    if center.shape != (3,) or not np.all(np.isfinite(center)):
        raise ValueError(f"step_path: center must be a finite (3,) position in mm; got {center!r}")
    L = _positive("step_path", "step_length (mm)", step_length, zero_ok=True)
    H = _positive("step_path", "step_height (mm)", step_height, zero_ok=True)
    period = _positive("step_path", "period (s)", period)
    duty = _positive("step_path", "duty (the stance fraction of the period)", duty)
    if duty >= 1:
        raise ValueError(f"step_path: duty (the stance fraction of the period) must be in (0, 1); got {duty}")
    try:
        heading, phase = float(heading), float(phase)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"step_path: heading (rad) and phase must be numbers; got {heading!r}, {phase!r}") from exc
    if not (math.isfinite(heading) and math.isfinite(phase)):
        raise ValueError(f"step_path: heading (rad) and phase must be finite; got {heading}, {phase}")
    V, t_swing = L / (duty * period), (1.0 - duty) * period
    in_swing, u = _gait_phase(t, period, duty, phase)
    ground = V * period * (u - np.sin(2 * np.pi * u) / (2 * np.pi))        # mm advanced over the ground
    along = np.where(in_swing, -L / 2 + ground - V * t_swing * u, L / 2 - L * u)
    d_along = np.where(in_swing, V * period * (1 - np.cos(2 * np.pi * u)) / t_swing - V, -V)
    lift = np.where(in_swing, H * np.sin(np.pi * u) ** 2, 0.0)
    d_lift = np.where(in_swing, H * np.pi / t_swing * np.sin(2 * np.pi * u), 0.0)
    c, s = math.cos(heading), math.sin(heading)
    return center + np.stack([along * c, along * s, lift], axis=-1), np.stack([d_along * c, d_along * s, d_lift], -1)

def leg_step(*, periods=1, dt=1e-3, **path):
    """Notebook 05's step: (t (N,) s, q (N, 3) rad, p (N, 3) mm, frame 0) for ``step_path(t, **path)``.

    t = 0, dt, ..., periods * period; ``resolved_rate`` from ik(p(0)), jv + rk4 with gain 1/s.
    Notebook 05; animated in 06.

    >>> t, q, p = leg_step()
    >>> t.shape, bool(np.abs(fk(q) - p).max() < 1e-9)
    ((1001,), True)
    """
    step_path(0.0, **path)                       # validates the path keywords
    duration = _positive("leg_step", "periods", periods) * float(path.get("period", STEP["period"]))
    dt = _positive("leg_step", "dt (s)", dt)
    if dt > duration:
        raise ValueError(f"leg_step: dt = {dt} s must not exceed the run, periods * period = {duration} s")
    t = np.arange(int(round(duration / dt)) + 1) * dt
    q = resolved_rate(ik(step_path(0.0, **path)[0]), lambda s: step_path(s, **path)[1], t, gain=1.0,
                      foot_path=lambda s: step_path(s, **path)[0])
    return t, q, step_path(t, **path)[0]

# ----------------------------------------------------------------------- viewer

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
    """Start a meshcat-server bound to 127.0.0.1 only; return a ``meshcat.Visualizer`` connected to it.

    The server dies with the process that started it (``stop_viewer`` stops it sooner); show it
    with ``vis.jupyter_cell(height=...)``. Notebook 06 (tests/test_viewer.py runs real servers).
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
    """True while the server of ``start_viewer`` is alive and accepts connections. Notebook 06.

    >>> viewer_running(None)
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

def stop_viewer(vis):
    """Stop the server of ``start_viewer``; its exit code. A page still loading first gets 10 s to connect.

    Notebook 06.
    """
    proc = getattr(getattr(vis, "window", None), "server_proc", None)
    if proc is None:
        raise ValueError("stop_viewer: this Visualizer was not made by start_viewer (it has no server process)")
    browsers = vis.window.browsers
    deadline = time.monotonic() + 10.0   # s, for a loading page to connect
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
    """Where the leg's solids sit: [(k, name, solid, pose (4, 4) mm in frame k, length mm)], y its axis.

    Link i runs from o_{i-1} to o_i (frame i), joint i's housing sits at o_{i-1} along z_{i-1} (frame
    i-1), the foot at o_n. Notebook 06.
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
    """Draw the leg in Meshcat as its solids at q (n,) rad under node ``name``, posed by mount (4, 4) mm.

    Each solid hangs under ``{name}/frame{k}``, set to ``frames(q)[k]``; returns ``name``. Notebook 06.
    """
    mg = _meshcat().geometry
    mount = np.eye(4) if mount is None else _check_pose(mount, "add_leg: mount")
    q = _check_q(np.zeros(table.n) if q is None else q, table)
    if q.shape != (table.n,):
        raise ValueError(f"add_leg: q must have shape ({table.n},) (one configuration, rad), got shape {q.shape}")
    vis[name].set_transform(_to_m(mount))
    T = _to_m(frames(q, table))
    for k, solid_name, solid, pose, length in leg_solid_poses(table):
        radius = float(_to_m(0.5 * solid.diameter_mm))
        shape = mg.Sphere(radius) if solid.shape == "sphere" else mg.Cylinder(float(_to_m(length)), radius)
        vis[name][f"frame{k}"][solid_name].set_object(shape, _material(solid.rgba))   # tubes: their outer surface
        vis[name][f"frame{k}"][solid_name].set_transform(_to_m(pose))
        vis[name][f"frame{k}"].set_transform(T[k])
    return name

def add_ground(vis, z_mm=-100.0, size_mm=(600.0, 600.0), name="ground", rgba=(0.82, 0.82, 0.80, 1.0)):
    """A 4 mm floor slab whose top is z = z_mm (mm, world); hides meshcat's grid and axes; returns ``name``.

    Notebook 06.

    >>> add_ground(None, size_mm=(600, 0))
    Traceback (most recent call last):
    ValueError: add_ground: size_mm must be two positive lengths (mm) and z_mm finite, got (600, 0) and -100.0
    """
    mg = _meshcat().geometry
    sx, sy = (float(s) for s in size_mm)
    if not (sx > 0 and sy > 0 and math.isfinite(z_mm)):
        raise ValueError(f"add_ground: size_mm must be two positive lengths (mm) and z_mm finite, got {size_mm} "
                         f"and {z_mm}")
    vis[name].set_object(mg.Box(_to_m([sx, sy, 4.0])), _material(rgba))
    vis[name].set_transform(_to_m(body_pose([0.0, 0.0, z_mm - 2.0], np.zeros(3))))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    return name

def add_path(vis, points_mm, name="leg/foot_path", rgba=(0.85, 0.10, 0.10, 1.0)):
    """A polyline through points (T, 3) mm in the frame of the node's parent; returns ``name``.

    Notebook 06.

    >>> add_path(None, [[150, 0, -100]])
    Traceback (most recent call last):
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
    """Look from eye_mm at target_mm ((3,) mm, world); zoom > 1 narrows the view. Orbit is about target.

    Notebook 06.
    """
    target, eye = np.asarray(target_mm, dtype=float), np.asarray(eye_mm, dtype=float)
    if target.shape != (3,) or eye.shape != (3,) or not np.all(np.isfinite(np.r_[target, eye])):
        raise ValueError(f"frame_camera: target_mm and eye_mm must be finite points (3,) in mm, got {target_mm} "
                         f"and {eye_mm}")
    if np.array_equal(eye, target):
        raise ValueError(f"frame_camera: eye_mm and target_mm must differ, both are {eye.tolist()}")
    zoom = _positive("frame_camera", "zoom", zoom)
    d = _to_m(eye - target)
    vis["/meshcat"].set_transform(_to_m(body_pose(-target, np.zeros(3))))
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
    camera.set_property("zoom", float(zoom))

def animate(vis, legs, fps, poses=None, play=True, repetitions=1000, table=LEG):
    """One Meshcat animation of legs {name: q (T, n) rad} (``add_leg``) and poses {path: (T, 4, 4) mm}.

    Sample k plays at k / fps s; returns the Animation it sent. Notebook 06.
    """
    Animation = _meshcat().animation.Animation
    fps = _positive("animate", "fps (samples per second)", fps)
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

def export_html(vis, path):
    """Write the scene and its animation as one self-contained HTML file (no server, no network); its path.

    Notebook 06.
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
"""The body, a box: length along x_b, width along y_b, thickness along z_b, mm; centred on the body frame."""

HEXAPOD_BODY_KG = 2.0
"""The body's mass, kg: frame, electronics and battery of a small hobby hexapod, the six legs not
included (each leg's own mass is its solids', ``pinocchio_model``). The one mass of notebooks 04 and 07."""

HEXAPOD_HIPS = (
    (100.0, 60.0, math.pi / 4),
    (0.0, 60.0, math.pi / 2),
    (-100.0, 60.0, 3 * math.pi / 4),
    (-100.0, -60.0, -3 * math.pi / 4),
    (0.0, -60.0, -math.pi / 2),
    (100.0, -60.0, -math.pi / 4),
)
"""Per leg 1..6: (x_b mm, y_b mm, heading rad) of the hip (frame 0) on the body (x_b forward, y_b left,
z_b up): on the box's corners and side centres, z0 = z_b, x0 turned by the heading, pointing straight out."""

def hexapod_mounts():
    """Each leg's frame 0 in the body frame, (6, 4, 4) mm: Tx(x_i) Ty(y_i) Rz(heading_i), rows of HEXAPOD_HIPS.

    Notebook 07.

    >>> hexapod_mounts()[1, :3, 3]   # leg 2, middle-left
    array([ 0., 60.,  0.])
    """
    hips = np.array(HEXAPOD_HIPS)
    zero = np.zeros(len(hips))
    mounts = body_pose(np.stack([hips[:, 0], hips[:, 1], zero], axis=-1), np.stack([zero, zero, hips[:, 2]], axis=-1))
    return mounts + 0.0   # -sin(pitch = 0) gives -0.0 entries; + 0.0 makes them 0.0

def body_pose(xyz, rpy):
    """The body frame in the world, (..., 4, 4): xyz (..., 3) mm, R = Rz(yaw) Ry(pitch) Rx(roll), rpy (..., 3) rad.

    World: x forward, y left, z up, ground z = 0. Notebook 07.

    >>> body_pose([10, 0, 100], [0, 0, math.pi / 2])[:3, :2].round(6) + 0.0
    array([[ 0., -1.],
           [ 1.,  0.],
           [ 0.,  0.]])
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
    """A computed tripod gait at times t (T,) s; world x forward, y left, z up (ground z = 0). Notebook 07.

    body_xyz (T, 3) mm, body_rpy (T, 3) rad: the PLANNED body pose (an input, not a measurement); q (T, 6, 3)
    rad; feet (T, 6, 3) mm from q by ``hexapod_feet``; stance (T, 6); mounts (6, 4, 4); period s; mm, mm/s.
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
    speed: float

def hexapod_feet(body_xyz, body_rpy, q, table=LEG):
    """World feet (..., 6, 3) mm: body_pose(body_xyz, body_rpy) @ mounts[leg] @ [fk(q[..., leg, :]), 1].

    body_xyz (..., 3) mm, body_rpy (..., 3) rad, q (..., 6, 3) rad. Notebook 07.

    >>> hexapod_feet([0, 0, 100], [0, 0, 0], np.zeros((6, 3)))[1].round(6) + 0.0  # leg 2 stretched along y
    array([  0., 310., 100.])
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-2:] != (6, table.n):
        raise ValueError(f"hexapod_feet: q must have shape (..., 6, {table.n}) rad, got {q.shape}")
    W = body_pose(body_xyz, body_rpy)[..., None, :, :] @ hexapod_mounts()   # (..., 6, 4, 4): each frame 0 in world
    return np.einsum("...ij,...j->...i", W[..., :3, :3], fk(q, table)) + W[..., :3, 3]

def tripod_gait(*, step_length=STEP["step_length"], step_height=STEP["step_height"], period=STEP["period"],
                cycles=2, rate_hz=100.0, center=STANCE_FOOT, table=LEG):
    """A tripod gait: legs 1-3-5 swing while 2-4-6 stand, then the reverse; the body walks along x, level.

    Each leg runs ``step_path`` in its frame 0 (heading: the body's x; tripod 2-4-6 half a period later),
    so notebook 05's step is each leg's step; body speed step_length / (period / 2), hips -center[2]
    high. Joints from ``ik``; feet from q by ``hexapod_feet``. A ValueError names the leg and time of a
    foot out of reach or a joint beyond JOINT_LIMITS. Notebook 07.

    >>> g = tripod_gait(cycles=1)
    >>> g.q.shape, int(g.stance.sum(axis=1).min()), g.speed
    ((101, 6, 3), 3, 120.0)
    """
    period = _positive("tripod_gait", "period (s)", period)
    rate_hz = _positive("tripod_gait", "rate_hz (1/s)", rate_hz)
    if isinstance(cycles, bool) or not isinstance(cycles, (int, np.integer)) or cycles < 1:
        raise ValueError(f"tripod_gait: cycles must be an integer >= 1, got {cycles!r}")
    if period * rate_hz < 4:
        raise ValueError(f"tripod_gait: rate_hz = {rate_hz} gives {period * rate_hz:.3g} samples per {period:.3g} s "
                         f"cycle; need >= 4 (raise rate_hz to >= {4 / period:.3g})")
    step_length = _positive("tripod_gait", "step_length (mm)", step_length)
    step_height = _positive("tripod_gait", "step_height (mm)", step_height, zero_ok=True)
    step_path(0.0, center=center)                        # validates center
    mounts = hexapod_mounts()
    t = np.arange(int(math.floor(cycles * period * rate_hz + 1e-9)) + 1) / rate_hz
    speed = float(step_length) / (0.5 * period)
    body_xyz = np.stack([speed * t, 0 * t, 0 * t - center[2]], axis=-1)
    body_rpy = np.zeros_like(body_xyz)
    p0, stance = np.empty((len(t), 6, 3)), np.empty((len(t), 6), bool)
    for leg in range(6):
        heading = -HEXAPOD_HIPS[leg][2]                      # the body's x_b, seen in this leg's frame 0
        phase = 0.0 if leg + 1 in HEXAPOD_TRIPODS[0] else 0.5
        p0[:, leg] = step_path(t, center=center, step_length=step_length, step_height=step_height,
                               period=period, heading=heading, phase=phase)[0]
        stance[:, leg] = ~_gait_phase(t, period, 0.5, phase)[0]

    def at(idx):
        return f"in leg {idx[1] + 1} ({HEXAPOD_LEG_NAMES[idx[1]]}) at t = {t[idx[0]]:.3f} s"

    _check_reach(p0, table, "tripod_gait", lambda idx: f"the foot target {at(idx)}")
    q = ik(p0, table)
    _check_limits(q, "tripod_gait", at)
    feet = hexapod_feet(body_xyz, body_rpy, q, table)
    for arr in (t, body_xyz, body_rpy, q, feet, stance, mounts):
        arr.setflags(write=False)   # a computed gait is a record: read-only arrays
    return TripodGait(t=t, body_xyz=body_xyz, body_rpy=body_rpy, q=q, feet=feet, stance=stance, mounts=mounts,
                      period=period, step_length=float(step_length), step_height=float(step_height), speed=speed)

_TRIPOD_RGBA = ((0.00, 0.45, 0.74, 1.0), (0.85, 0.33, 0.10, 1.0))   # trails: tripod 1-3-5 blue, 2-4-6 orange

def _check_gait(gait, where):
    if not isinstance(gait, TripodGait):
        raise ValueError(f"{where}: gait must be a TripodGait (from tripod_gait), got {type(gait).__name__}")

def add_hexapod(vis, gait):
    """Draw the hexapod of a ``TripodGait`` in Meshcat at its first sample; return the body's node path.

    Nodes: "hexapod/body" (``body_pose``, a grey HEXAPOD_BODY_MM box), the legs "hexapod/body/leg1..6"
    (``add_leg`` on ``gait.mounts``), "hexapod/ground" (top at z = 0) and each foot's world path
    "hexapod/trail1..6" (blue tripod 1-3-5, orange 2-4-6). Notebook 07.
    """
    _check_gait(gait, "add_hexapod")
    mg = _meshcat().geometry
    add_ground(vis, z_mm=0.0, size_mm=(1200.0, 800.0), name="hexapod/ground")
    body = "hexapod/body"
    vis[body].set_transform(_to_m(body_pose(gait.body_xyz[0], gait.body_rpy[0])))
    vis[body]["box"].set_object(mg.Box(_to_m(HEXAPOD_BODY_MM)), _material((0.55, 0.57, 0.60, 1.0)))
    for i in range(1, len(gait.mounts) + 1):
        add_leg(vis, f"{body}/leg{i}", mount=gait.mounts[i - 1], q=gait.q[0, i - 1])
        add_path(vis, gait.feet[:, i - 1], name=f"hexapod/trail{i}",
                 rgba=_TRIPOD_RGBA[0 if i in HEXAPOD_TRIPODS[0] else 1])
    return body

def animate_hexapod(vis, gait):
    """Animate the hexapod of ``add_hexapod``: body pose and joints over gait.t; the Animation. Notebook 07."""
    _check_gait(gait, "animate_hexapod")
    fps = 1.0 / float(gait.t[1] - gait.t[0])
    legs = {f"hexapod/body/leg{i}": gait.q[:, i - 1] for i in range(1, len(gait.mounts) + 1)}
    return animate(vis, legs, fps, poses={"hexapod/body": body_pose(gait.body_xyz, gait.body_rpy)})
