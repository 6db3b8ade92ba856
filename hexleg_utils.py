"""hexleg_utils: the shared helper of the hexleg course: what two notebooks (or a notebook and another
helper function) use. The teaching happens in the notebooks; each docstring ends with the one that derives it.

Units: mm and rad, as in the seed; Pinocchio, URDF and Meshcat work in metres, converted at those boundaries only,
through ``MM_TO_M``. Standard DH (Spong) unless a DHTable says "modified"; sections in derivation order, as ``__all__``.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import io
import math
import os
import pathlib
import socket
import subprocess
import sys
import threading
import time
import types
from dataclasses import dataclass, field, fields, make_dataclass, replace
from fractions import Fraction

import numpy as np
import sympy as sp
from sympy.simplify.fu import TR10i

__all__ = [   # DH, symbolic, export, numeric, IK, plots, Pinocchio, motion, dynamics, viewer, hexapod
    "MM_TO_M", "DHTable", "LEG", "use_leg", "exact_angle", "dh_transform", "trig_simplify", "dh_symbols",
    "symbolic_transforms", "symbolic_jacobian", "table_lengths", "latex_code", "numpy_code", "matlab_code",
    "frames", "fk", "jacobian", "reach_range", "ik", "draw_leg", "leg_axes", "zoom_leg_axes",
    "LinkSolid", "LINK_SOLIDS", "JOINT_SOLID", "FOOT_SOLID", "link_solids", "pinocchio_model",
    "JOINT_LIMITS", "SERVO_TORQUE_NM", "SERVO_SPEED_RAD_S", "STANCE_FOOT", "STEP", "dls_damping", "joint_rates",
    "resolved_rate", "step_path", "leg_step", "symbolic_dynamics", "dynamics", "servo_limits",
    "start_viewer", "viewer_running", "stop_viewer", "leg_solid_poses", "add_leg", "add_ground", "add_path",
    "frame_camera", "animate", "export_html", "HEXAPOD_LEG_NAMES", "HEXAPOD_TRIPODS", "HEXAPOD_BODY_MM",
    "HEXAPOD_BODY_KG", "HEXAPOD_HIPS", "hexapod_mounts", "body_pose", "TripodGait", "hexapod_feet", "tripod_gait",
    "add_hexapod",
]

MM_TO_M = 1e-3  # the one conversion factor: helper (mm) -> Pinocchio / URDF / Meshcat (m)

# ----------------------------------------------------------------------- checks
# Every input is checked here: the error names the function, the parameter, what was given and what is allowed.
# Magnitudes <= _MAX (1e6 mm = 1 km, rad, s = 11.6 days, mm/s, 1/s): nothing overflows to inf or NaN (tan(q / 2)
# stays finite); runs and animations <= _MAX_SAMPLES samples (a gait of that many: ~250 MB); <= _MAX_JOINTS rows.
_MAX, _MAX_SAMPLES, _MAX_JOINTS = 1e6, 10**5, 100
_NOT_REAL = (str, bytes, bool, np.bool_, complex, np.complexfloating, type(None))

class _WrongType(TypeError, ValueError):
    """A wrong type: a TypeError, and a ValueError as the helper raised before (numpy's AxisError is both too)."""

def _given(value):
    return f"{repr(value)[:60]}{'...' * (len(repr(value)) > 60)} ({type(value).__name__})"

def _real(where, name, value, lo=None, hi=_MAX, *, open_lo=False, integer=False, symbolic=False):
    """value as a float (int if integer) in [lo, hi] ((lo, hi] if open_lo; |value| <= hi if lo is None), else a
    _WrongType (str, bool: never converted) or ValueError "where: name must ..."; symbolic: a sympy Expr passes."""
    if symbolic and isinstance(value, sp.Expr) and (not value.is_number or value.is_real and value.is_finite):
        return value
    kind = "an integer" if integer else "a sympy expression or finite" if symbolic else "finite"
    low, above = (-hi, "") if lo is None else (lo, f" and {'>' if open_lo else '>='} {lo:g}")
    rule = kind + above + f", at most {hi:g}" + " in magnitude" * (lo is None)
    kinds = (int, np.integer) if integer else (int, float, np.integer, np.floating)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, kinds):
        raise _WrongType(f"{where}: {name} must be {rule}; got {_given(value)}")
    if not ((low < value if open_lo else low <= value) and value <= hi):   # False for NaN
        raise ValueError(f"{where}: {name} must be {rule}; got {value!r}")
    return int(value) if integer else float(value)

def _as_array(where, name, value, shape=(...,), unit="", limit=_MAX):
    """value as a float array, else "where: name must ...; got ...": real numbers (str, bytes, bool, complex, None:
    a _WrongType), the shape (``...``: any leading axes, a str: any length), finite with |x| <= limit or x in
    limit = (lo, hi) (ValueErrors; limit None: any values)."""
    unit = f" ({unit})" if unit else ""
    try:
        arr = np.asarray(value)
        if arr.dtype.kind not in "iufO" or (arr.dtype == object or not isinstance(value, np.ndarray)) and any(
                isinstance(x, _NOT_REAL) for x in np.array(value, dtype=object).flat):
            raise TypeError(name)
        arr = arr.astype(float, copy=False)
    except (TypeError, ValueError, OverflowError):
        raise _WrongType(f"{where}: {name} must be real numbers{unit}; got {_given(value)}") from None
    lead, tail = shape[:1] == (...,), [n for n in shape if n is not ...]
    if arr.ndim < len(tail) or (arr.ndim > len(tail) and not lead) or any(
            isinstance(n, int) and m != n for m, n in zip(arr.shape[arr.ndim - len(tail):], tail)):
        text = ", ".join("..." if n is ... else str(n) for n in shape) + ("," if len(shape) == 1 else "")
        raise ValueError(f"{where}: {name} must have shape ({text}); got shape {arr.shape}")
    lo, hi = (-math.inf, math.inf) if limit is None else limit if isinstance(limit, tuple) else (-limit, limit)
    ok = limit is None or (arr >= lo) & (arr <= hi) & (np.isfinite(arr) if hi == math.inf else True)
    if not np.all(ok):
        idx = [int(i) for i in np.argwhere(~ok)[0]] if arr.ndim else ""
        rule = f"|{name}| <= {hi:g}" if lo == -hi else f"in [{lo:g}, {hi:g}]"
        raise ValueError(f"{where}: {name} must be finite{unit}" + (f" and {rule}" if hi < math.inf else "") +
                         f"; got {name}{idx} = {float(arr[tuple(idx)])!r}")
    return arr

def _check_table(table, where, n=None, closed_form=False):
    """table, else a _WrongType (not a DHTable) or ValueError (not n joints; not the closed form of ``ik``)."""
    ok = isinstance(table, DHTable)
    if not ok or (n is not None and table.n != n):
        got = f"{table.n} joints" if ok else _given(table)
        raise (ValueError if ok else _WrongType)(f"{where}: table must be a {f'{n}-joint ' if n else ''}DHTable "
                                                 f"(such as hu.LEG); got {got}")
    if where in ("symbolic_dynamics", "dynamics") and (table.convention != "standard" or any(table.offset)):
        raise ValueError(f"{where}: the dynamics need a standard table without joint offsets; got {table!r}")
    if closed_form and _ik_geometry(table)[0]:
        raise ValueError(f"{where}: the closed form needs the seed's geometry: {'; '.join(_ik_geometry(table)[0])}; "
                         f"got {table!r}. Solve this leg numerically (Newton or damped least squares on hu.fk and "
                         f"hu.jacobian, notebook 11)")
    return table

def _check_choice(where, name, value, allowed):
    if not (isinstance(value, str) and value in allowed):
        raise (ValueError if isinstance(value, str) else _WrongType)(
            f"{where}: {name} must be one of {', '.join(map(repr, allowed))}; got {_given(value)}")

def _batch(where, **arrays):
    """The leading batch shape shared by arrays {name: (array, trailing axes)}, else a ValueError naming theirs."""
    try:
        return np.broadcast_shapes(*(a.shape[:a.ndim - k] for a, k in arrays.values()))
    except ValueError:
        shapes = " and ".join(f"{name} {a.shape}" for name, (a, k) in arrays.items())
        raise ValueError(f"{where}: the leading (batch) axes of {shapes} must broadcast") from None

def _frozen(x, dtype=None):
    """A copy of x nothing can write to: its memory is bytes, so even ``setflags(write=True)`` fails."""
    x = np.asarray(x, dtype=dtype)
    return np.frombuffer(x.tobytes(), dtype=x.dtype).reshape(x.shape)

# --------------------------------------------------------------------------- DH

@dataclass(frozen=True, repr=False)
class DHTable:
    """A DH table of an n-joint revolute chain, mm and rad; theta_i = q_i + offset_i (q is not in it).

    "standard" (Spong, the default): row i is (a_i, alpha_i, d_i), A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), the
    foot is o_n. "modified" (Craig): row i is (a_{i-1}, alpha_{i-1}, d_i), A_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i)
    Tz(d_i); tool = (a_n mm, alpha_n rad) takes frame n to the foot, Tx(a_n) Rx(alpha_n); d, offset default to 0. Nb 01.

    >>> DHTable(a=(0, 50, 100), alpha=(0, -math.pi / 2, 0), convention="modified", tool=(100, 0)).n
    3
    """

    a: tuple
    alpha: tuple
    d: tuple = field(default=None)
    offset: tuple = field(default=None)
    convention: str = "standard"
    tool: tuple = (0.0, 0.0)

    def __post_init__(self):
        _check_choice("DHTable", "convention", self.convention, ("standard", "modified"))
        n = len(_as_array("DHTable", "a", self.a, ("n",), "mm", limit=None))
        for k, angle in (("a", False), ("alpha", True), ("d", False), ("offset", True)):
            v = getattr(self, k)
            v = _as_array("DHTable", k, np.zeros(n) if v is None else v, ("n",), limit=None)
            if not (len(v) == n and 1 <= n <= _MAX_JOINTS):
                raise ValueError(f"DHTable: a, alpha, d and offset must have equal lengths, at least one joint and at "
                                 f"most {_MAX_JOINTS}; got {n} rows of a and {len(v)} of {k}")
            bad = np.flatnonzero(~(np.abs(v) <= (math.pi + 1e-12 if angle else _MAX)))   # ~(<=): NaN is bad too
            if bad.size:
                raise ValueError(f"DHTable: {k} must be finite and " + ("in [-pi, pi] rad" if angle else f"|{k}| <= "
                                 f"{_MAX:g} mm") + f"; row {bad[0] + 1} has {k} = {float(v[bad[0]])!r}")
            object.__setattr__(self, k, tuple(v.tolist()))
        tool = _as_array("DHTable", "tool (a_n mm, alpha_n rad)", self.tool, (2,), limit=None).tolist()
        object.__setattr__(self, "tool", (_real("DHTable", "tool a_n (mm)", tool[0]),
                                          _real("DHTable", "tool alpha_n (rad)", tool[1], -math.pi, math.pi)))
        if self.convention == "standard" and self.tool != (0.0, 0.0):
            raise ValueError(f"DHTable: tool is for the modified convention (a standard table's last row ends at the "
                             f"foot); got tool = {self.tool}")

    def __repr__(self):   # the fields that are not their defaults: the seed's table reads as it was written
        return f"DHTable(a={self.a!r}, alpha={self.alpha!r}, d={self.d!r}" + "".join(
            f", {k}={getattr(self, k)!r}" for k in ("offset", "convention", "tool")
            if getattr(self, k) not in ((0.0,) * self.n, "standard", (0.0, 0.0))) + ")"

    @property
    def n(self):
        """Number of joints (rows of the table)."""
        return len(self.a)

    def rows(self):
        """The table as rows (i, a mm, alpha rad, d mm), i from 1 (modified: a, alpha are a_{i-1}, alpha_{i-1}).

        >>> LEG.rows()[0]
        (1, 50.0, -1.5707963267948966, 0.0)
        """
        return [(i + 1, self.a[i], self.alpha[i], self.d[i]) for i in range(self.n)]

LEG = DHTable(a=(50.0, 100.0, 100.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(0.0, 0.0, 0.0))
"""The seed's leg (report, Table 1): coxa a1 = 50 mm, femur a2 = 100 mm, tibia a3 = 100 mm."""

def use_leg(table=None):
    """The leg a notebook runs for: LEG for None, else a DHTable or its keywords (a dict, as papermill passes them);
    in IPython also the cell magic ``%%seed_leg`` (a cell run for LEG only). Notebooks 01-05, README "Your own leg".

    >>> use_leg() is LEG, use_leg({"a": (50, 100, 100), "alpha": (-math.pi / 2, 0, 0)}) == LEG
    (True, True)
    """
    if isinstance(table, dict) and not {"a", "alpha"} <= set(table) <= {f.name for f in fields(DHTable)}:
        raise ValueError(f"use_leg: table's keys must be DHTable's (a and alpha, and d, offset, convention, tool); "
                         f"got {sorted(map(str, table))}")
    leg = LEG if table is None else DHTable(**table) if isinstance(table, dict) else _check_table(table, "use_leg")
    ip = sys.modules["IPython"].get_ipython() if "IPython" in sys.modules else None
    if ip is not None:   # the cell runs as a cell of its own: its output and errors are the notebook's
        ip.register_magic_function(lambda line, cell: ip.run_cell(cell).raise_error() if leg == LEG else print(
            "(a cell about the seed's leg: skipped for this leg)"), "cell", "seed_leg")
    return leg

# --------------------------------------------------------------------- symbolic

def exact_angle(angle):
    """An angle (rad) as an exact multiple of pi (denominator <= 12) if it is one, else a Float (sympy: as is). Nb 01.

    >>> exact_angle(-math.pi / 2), exact_angle(0.3)
    (-pi/2, 0.300000000000000)
    """
    if isinstance(_real("exact_angle", "angle (rad)", angle, symbolic=True), sp.Expr):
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
    for name, value in (("theta (rad)", theta), ("d (mm)", d), ("a (mm)", a), ("alpha (rad)", alpha)):
        _real("dh_transform", name, value, symbolic=True)
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])

def trig_simplify(expr):
    """Simplify a DH expression or Matrix, fast: expand, sin^2 -> 1 - cos^2, Fu's TR10i (-> cos(a + b)), factor. Nb 02.

    >>> trig_simplify(sp.cos(sp.Symbol('q'))**2 + sp.sin(sp.Symbol('q'))**2)
    1
    """
    if isinstance(expr, sp.MatrixBase):
        return expr.applyfunc(trig_simplify)
    _real("trig_simplify", "expr", expr, symbolic=True)
    expr = sp.expand(expr)
    pyth = {p: 1 - sp.cos(p.base.args[0]) ** 2 for p in expr.atoms(sp.Pow) if p.exp == 2 and isinstance(p.base, sp.sin)}
    return sp.factor_terms(TR10i(sp.expand(expr.xreplace(pyth)) if pyth else expr))

def dh_symbols(n):
    """The real symbols (q, a, d) of an n-joint chain (1 <= n <= 100): q1..qn (rad), a1..an, d1..dn (mm). Notebook 01.

    >>> dh_symbols(3)[0]
    (q1, q2, q3)
    """
    n = _real("dh_symbols", "n (joints)", n, 1, _MAX_JOINTS, integer=True)
    return tuple(sp.symbols(f"{x}1:{n + 1}", real=True) for x in "qad")

def _lengths(table, symbolic):
    """{name: (symbol, mm)} of the non-zero lengths: a_i, d_i (modified: a_0..a_{n-1}, the tool's a_n), and the
    rows' (a, d) and the tool's a, as those symbols (``symbolic``) or exact numbers; a zero length is 0."""
    k = table.convention == "modified"
    named = [(f"a{i + 1 - k}", v) for i, v in enumerate(table.a + table.tool[:k])]
    named += [(f"d{i + 1}", v) for i, v in enumerate(table.d)]
    values = {name: (sp.Symbol(name, real=True), v) for name, v in named if v != 0}
    x = [0 if v == 0 else values[name][0] if symbolic else sp.nsimplify(v) for name, v in named]
    return values, x[:table.n], x[table.n + k:], x[table.n] if k else 0

@functools.lru_cache(maxsize=None)
def _symbolic_chain(table, symbolic_lengths, simplify=True):
    """([T_1^0 .. T_n^0] (+ the foot's pose if modified), the 6 x n Jacobian), sympy, in the table's convention."""
    q, (_, a, d, tool_a) = dh_symbols(table.n)[0], _lengths(table, symbolic_lengths)
    tidy, Ts, axes, mod = trig_simplify if simplify else (lambda M: M), [sp.eye(4)], [], table.convention == "modified"
    for i, alpha in enumerate(map(exact_angle, table.alpha)):
        theta = q[i] + exact_angle(table.offset[i])
        Ts.append(tidy(Ts[-1] * (dh_transform(0, 0, a[i], alpha) * dh_transform(theta, d[i], 0, 0) if mod
                                 else dh_transform(theta, d[i], a[i], alpha))))
        axes.append(Ts[-1 - (not mod)])   # joint i turns about z at o of frame i-1 (Craig: frame i)
    if mod:
        Ts.append(tidy(Ts[-1] * dh_transform(0, 0, tool_a, exact_angle(table.tool[1]))))
    cols = [sp.Matrix.vstack(T[:3, 2].cross(Ts[-1][:3, 3] - T[:3, 3]), T[:3, 2]) for T in axes]
    return tuple(Ts[1:]), tidy(sp.Matrix.hstack(*cols))

def symbolic_transforms(table=LEG):
    """[T_1^0, ..., T_n^0], 4x4 sympy in q1..qn (rad) and the non-zero lengths a_i, d_i (mm); exact twists and
    offsets. A modified table adds the foot's pose T_n^0 Tx(a_n) Rx(alpha_n) as an (n+1)-th. Notebook 02.

    >>> symbolic_transforms()[0][:3, 3].T
    Matrix([[a1*cos(q1), a1*sin(q1), 0]])
    """
    return [T.copy() for T in _symbolic_chain(_check_table(table, "symbolic_transforms"), True)[0]]   # cache intact

def symbolic_jacobian(table=LEG):
    """The 6 x n geometric Jacobian [J_v; J_omega] of the foot in frame 0, sympy, mm/rad over 1: column i is
    [z x (o_foot - o); z] for joint i's axis z through o (z_{i-1}, o_{i-1}; Craig's z_i, o_i). Notebook 03.

    >>> symbolic_jacobian()[:, 0].T
    Matrix([[-(a1 + a2*cos(q2) + a3*cos(q2 + q3))*sin(q1), (a1 + a2*cos(q2) + a3*cos(q2 + q3))*cos(q1), 0, 0, 0, 1]])
    """
    return _symbolic_chain(_check_table(table, "symbolic_jacobian"), True)[1].copy()

# ---------------------------------------------------------------------- export

def table_lengths(table=LEG):
    """{symbol: mm} for the non-zero lengths in ``symbolic_transforms(table)`` (a_i, d_i; Craig's a_0..a_n), an int
    when whole, so that its repr reads as the table does and back exactly. Notebook 03.

    >>> table_lengths()
    {a1: 50, a2: 100, a3: 100}
    """
    values = _lengths(_check_table(table, "table_lengths"), True)[0].values()
    return {s: int(v) if v.is_integer() else v for s, v in values}

def _check_export(matrix, name, where, identifier=True):
    if not (isinstance(matrix, sp.MatrixBase) and isinstance(name, str)):
        raise _WrongType(f"{where}: matrix must be a sympy Matrix and name a str; got {_given(matrix)}, {_given(name)}")
    if identifier and not (name.isidentifier() and name.isascii()):
        raise ValueError(f"{where}: name must be a valid identifier (letters, digits, _), got {name!r}")
    if matrix.has(sp.nan, sp.zoo, sp.oo, -sp.oo):
        raise ValueError(f"{where}: matrix must be finite; it holds nan, oo or zoo")

def latex_code(matrix, name):
    r"""LaTeX source ``name = [matrix]`` of a sympy matrix. Notebook 03.

    >>> latex_code(sp.Matrix([[sp.cos(sp.Symbol('q1')), 0]]), 'v')
    'v = \\left[\\begin{matrix}\\cos{\\left(q_{1} \\right)} & 0\\end{matrix}\\right]'
    """
    _check_export(matrix, name, "latex_code", identifier=False)
    return f"{name} = {sp.latex(matrix)}"

def numpy_code(matrix, name, table=LEG):
    """Python source of ``def name(q1, ..., qn, a1=...)`` returning the matrix as an array: scalar angles (rad),
    lengths (mm) defaulting to the table's; needs ``import numpy as np``. Notebook 03.

    >>> print(numpy_code(sp.Matrix([[sp.Symbol('a1', real=True)]]), 'f', DHTable(a=(50,), alpha=(0,))))
    def f(q1, a1=50):
        return np.array([
            [a1],
        ])
    """
    from sympy.printing.numpy import NumPyPrinter
    _check_export(matrix, name, "numpy_code")
    q = dh_symbols(_check_table(table, "numpy_code").n)[0]
    values = table_lengths(table)
    unknown = matrix.free_symbols - set(q) - set(values)
    if unknown:
        raise ValueError(f"numpy_code: the matrix has symbols {sorted(map(str, unknown))} that are neither "
                         f"joint angles {[str(s) for s in q]} nor lengths of the table {[str(s) for s in values]}")
    args = [str(s) for s in q] + [f"{s}={v!r}" for s, v in values.items() if s in matrix.free_symbols]
    rows = ["        [" + ", ".join(map(NumPyPrinter().doprint, matrix.row(i))) + "]," for i in range(matrix.rows)]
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

# ---------------------------------------------------------------------- numeric

def _half_angle(x, cos):
    # sin x = 2t / (1 + t^2), cos x = (1 - t^2) / (1 + t^2), t = tan(x/2): one tan is ~3x cheaper than numpy's
    # float64 sin (no SIMD kernel for it); within 1e-15 of np.sin (tests/test_kinematics.py). Floats: math's.
    if isinstance(x, float):
        return math.cos(x) if cos else math.sin(x)
    t = np.tan(0.5 * x)
    return (1 - t * t if cos else 2 * t) / (1 + t * t)

_half_angle_sin, _half_angle_cos = functools.partial(_half_angle, cos=False), functools.partial(_half_angle, cos=True)
_TRIG = [{"sin": _half_angle_sin, "cos": _half_angle_cos}, "numpy"]

@functools.lru_cache(maxsize=None)
def _numeric_chain(table):
    """lambdified (frames, foot, jacobian), each q1..qn (floats, arrays) -> the flat list of entries. Only exact
    angles are simplified first (for random ones it costs seconds and gains little)."""
    exact = not any(isinstance(exact_angle(x), sp.Float) for x in table.alpha + table.offset + table.tool[1:])
    Ts, J = _symbolic_chain(table, False, simplify=exact)
    entries = ([e for T in Ts for e in T[:3, :]], list(Ts[-1][:3, 3]), list(J))   # frames, foot, jacobian
    return tuple(sp.lambdify(dh_symbols(table.n)[0], e, modules=_TRIG, cse=True) for e in entries)

def _n_frames(table):
    """Frames 0..n, and the foot's for a modified table (its frame n sits on joint n)."""
    return table.n + 1 + (table.convention == "modified")

def _check_q(q, table, where, name="q", lead=(...,)):
    """q (*lead, n) rad as a float array: finite, |q| <= 1e6 rad (so tan(q / 2) stays finite)."""
    return _as_array(where, name, q, (*lead, table.n), "rad")

def _evaluate(where, which, q, table):
    """Lambdified chain function ``which`` (0 frames, 1 foot, 2 jacobian) at q (..., n) rad: (..., *shape)."""
    q = _check_q(q, _check_table(table, where), where)
    f, shape = _numeric_chain(table)[which], ((_n_frames(table) - 1, 3, 4), (3,), (6, table.n))[which]
    columns = np.ascontiguousarray(q.reshape(-1, table.n).T)   # contiguous rows: faster ufuncs
    out = np.empty((math.prod(shape), columns.shape[1]))
    for k, entry in enumerate(f(*columns)):
        out[k] = entry
    # entries first in memory, batch first in the view: no transposing copy of large batches
    return np.moveaxis(out.reshape(shape + q.shape[:-1]), tuple(range(len(shape))), tuple(range(-len(shape), 0)))

def frames(q, table=LEG):
    """Poses of frames 0..n in frame 0, (..., n + 1, 4, 4), mm, at q (..., n) rad; a modified table adds the
    foot's (..., n + 2, 4, 4): the last is always the foot's. Notebook 01.

    >>> frames([0, 0, 0])[-1, :3, 3] + 0.0  # + 0.0 turns -0. into 0.
    array([250.,   0.,   0.])
    """
    top = _evaluate("frames", 0, q, table)
    out = np.broadcast_to(np.eye(4), top.shape[:-3] + (_n_frames(table), 4, 4)).copy()
    out[..., 1:, :3, :] = top
    return out

def fk(q, table=LEG):
    """Foot position o_n in frame 0, (..., 3) mm, at joint angles q (..., n) rad. Notebook 02.

    >>> fk(np.zeros((4, 5, 3))).shape
    (4, 5, 3)
    """
    return _evaluate("fk", 1, q, table)

def jacobian(q, table=LEG):
    """Geometric Jacobian [J_v; J_omega] of the foot in frame 0, (..., 6, n), mm/rad over 1. Notebook 03.

    >>> jacobian([0, 0, 0])[:3] + 0.0
    array([[   0.,    0.,    0.],
           [ 250.,    0.,    0.],
           [   0., -200., -100.]])
    """
    return _evaluate("jacobian", 2, q, table)

# --------------------------------------------------------------------------- IK

def _ik_geometry(table):
    """([conditions of ``ik``'s closed form the table breaks], its standard lengths (a1, a2, a3), sin alpha1, d1)."""
    k = table.convention == "modified"                     # Craig's rows hold a_{i-1}, alpha_{i-1}; the tool a_n
    a, alpha = (table.a + table.tool[:k])[k:], (table.alpha + table.tool[1:1 + k])[k:]
    need = [("3 joints", table.n == 3),
            ("a0 = alpha0 = 0 (frame 0 on joint 1)", not (k and any(table.a[:1] + table.alpha[:1])))]
    if table.n == 3:
        need += [("alpha1 = -pi/2 or pi/2", abs(abs(alpha[0]) - math.pi / 2) < 1e-12), ("alpha2 = 0", alpha[1] == 0),
                 ("d2 = d3 = 0", table.d[1] == table.d[2] == 0),
                 ("a2 != 0, a3 != 0 (it divides by a2 a3)", a[1] * a[2] != 0)]
    return [rule for rule, ok in need if not ok], a, math.sin(alpha[0]), table.d[0]

def reach_range(table=LEG):
    """(r_min, r_max) mm, the foot's distances from joint 2: ||a2| - |a3|| and |a2| + |a3|. Notebook 01.

    >>> reach_range()
    (0.0, 200.0)
    """
    a2, a3 = map(abs, _ik_geometry(_check_table(table, "reach_range", closed_form=True))[1][1:])
    return abs(a2 - a3), a2 + a3

def _leg_plane(p, table):
    """Foot positions p (..., 3) mm, frame 0, seen from joint 2: r along the coxa, h downward, dist (mm)."""
    x, y, z = np.moveaxis(p, -1, 0)
    r, h = np.hypot(x, y) - abs(_ik_geometry(table)[1][0]), table.d[0] - z
    return r, h, np.hypot(r, h)

def _check_reach(p, table, where, subject):
    """The one reach check: a ValueError naming the first foot position of p (..., 3) mm, frame 0, farther from
    joint 2 than ``reach_range`` allows (by more than 1e-9 of r_max: rounding); ``subject(index)`` names it."""
    dist = _leg_plane(p, table)[2]
    lo, hi = reach_range(table)
    out = (dist > hi * (1 + 1e-9)) | (dist < lo - 1e-9 * hi)
    if np.any(out):
        idx = tuple(int(i) for i in np.argwhere(out)[0]) if out.ndim else ()
        raise ValueError(f"{where}: {subject(idx)} is out of reach: p = {np.round(p[idx], 6).tolist()} mm is "
                         f"{float(np.round(dist[idx], 6))} mm from joint 2, the leg reaches {lo:g} to {hi:g} mm")

def ik(p, table=LEG, knee="up"):
    """Closed-form IK: joint angles q (..., 3) rad that put the foot at p (..., 3) mm, frame 0.

    For the seed's geometry with any lengths (signed), joint offsets, d1 and convention. knee "up" (the knee above
    the line from joint 2 to the foot, as in the hexapod's stance: q3 >= 0 for LEG) or "down"; joint 1 turns the
    coxa toward the foot (the other branch is not returned). Notebook 01 (the leg plane).

    >>> ik([150, 0, -100]).round(4)  # femur level, tibia straight down
    array([0.    , 0.    , 1.5708])
    """
    _check_table(table, "ik", closed_form=True)
    _check_choice("ik", "knee", knee, ("up", "down"))
    p = _as_array("ik", "p", p, (..., 3), "mm")
    _check_reach(p, table, "ik", lambda idx: f"target p[{idx}]" if idx else "target p")
    _, (a1, a2, a3), sin_alpha1, _ = _ik_geometry(table)
    s, (r, h, dist) = 1.0 if a1 >= 0 else -1.0, _leg_plane(p, table)    # s: the coxa's sign along x_1
    c3 = np.clip((dist ** 2 - a2 ** 2 - a3 ** 2) / (2 * a2 * a3), -1.0, 1.0)
    q3 = np.arccos(c3) * np.sign(-s * sin_alpha1 * a2 * a3) * (1.0 if knee == "up" else -1.0)
    q2 = np.arctan2(-sin_alpha1 * h, s * r) - np.arctan2(a3 * np.sin(q3), a2 + a3 * np.cos(q3))
    return np.stack([np.arctan2(s * p[..., 1], s * p[..., 0]), q2, q3], axis=-1) - table.offset

# ------------------------------------------------------------------------ plots

_frames_of = frames   # draw_leg's `frames` flag shadows the function inside it

def _check_axes(where, ax):
    from mpl_toolkits.mplot3d import Axes3D
    if not isinstance(ax, Axes3D):
        raise _WrongType(f"{where}: ax must be a 3D matplotlib Axes (add_subplot(projection='3d')); got {_given(ax)}")

def draw_leg(ax, q, table=LEG, frames=True, triad_mm=30.0, color="C0"):
    """Draw the leg at q (n,) rad on a 3D axes, frame 0, mm, with each frame's triad if ``frames``: {"links": the
    Line3D through o_0..o_n, "triads": per frame its (x, y, z) Line3Ds, "labels": per frame its Text}. Notebook 01.

    >>> from matplotlib.figure import Figure
    >>> len(draw_leg(leg_axes(Figure().add_subplot(projection="3d")), [0, 0, 0])["triads"])   # frames 0..3
    4
    """
    _check_axes("draw_leg", ax)
    q = _check_q(q, _check_table(table, "draw_leg"), "draw_leg", lead=())
    if frames:
        triad_mm = _real("draw_leg", "triad_mm (mm)", triad_mm, 0, open_lo=True)
    T = _frames_of(q, table)
    o = T[:, :3, 3]
    (links,) = ax.plot(o[:, 0], o[:, 1], o[:, 2], "-o", color=color, lw=3, ms=5)
    triads, labels = [], []
    if frames:
        for i, Ti in enumerate(T):
            ends = o[i] + triad_mm * Ti[:3, :3].T          # rows: tips of x_i, y_i, z_i
            triads.append(tuple(ax.plot(*np.stack([o[i], tip]).T, color=c, lw=1.5)[0]
                                for tip, c in zip(ends, ("tab:red", "tab:green", "tab:blue"))))
            labels.append(ax.text(*(o[i] - 0.25 * triad_mm * Ti[:3, 2]), str(i), fontsize=9))
    return {"links": links, "triads": triads, "labels": labels}

def leg_axes(ax, table=LEG, title=None):
    """A 3D axes for the leg in frame 0: mm labels, equal aspect, a cube of half-width sum(|a|) + sum(|d|). Nb 01.

    >>> from matplotlib.figure import Figure
    >>> leg_axes(Figure().add_subplot(projection="3d")).get_xlim()
    (np.float64(-250.0), np.float64(250.0))
    """
    _check_axes("leg_axes", ax)
    half = float(sum(map(abs, _check_table(table, "leg_axes").a + table.d + table.tool[:1])))
    for axis in "xyz":
        getattr(ax, f"set_{axis}lim")(-half, half)
        getattr(ax, f"set_{axis}label")(f"{axis}0 (mm)")
    ax.set_box_aspect((1, 1, 1))
    if title is not None:
        ax.set_title(title)
    return ax

def zoom_leg_axes(ax, points_mm, margin_mm=40.0):
    """Zoom a 3D axes onto points (..., 3) mm, frame 0: a cube around them plus margin_mm (mm). Notebook 01.

    >>> from matplotlib.figure import Figure
    >>> zoom_leg_axes(Figure().add_subplot(projection="3d"), [[0, 0, 0], [100, 0, 0]]).get_xlim()
    (np.float64(-40.0), np.float64(140.0))
    """
    _check_axes("zoom_leg_axes", ax)
    p = _as_array("zoom_leg_axes", "points_mm", points_mm, (..., 3), "mm")
    if p.size == 0:
        raise ValueError(f"zoom_leg_axes: points_mm must hold at least one point (..., 3); got shape {p.shape}")
    margin_mm = _real("zoom_leg_axes", "margin_mm (mm)", margin_mm, 0, open_lo=True)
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
    or "sphere"; mm; length_mm None for a link tube (joint i to the next); density_kg_m3 None: no mass. Notebook 04.

    >>> LINK_SOLIDS[0].name, LINK_SOLIDS[0].diameter_mm
    ('coxa', 24.0)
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
"""Link i is an aluminium tube from o_{i-1} to o_i: its mass, COM and inertia go into ``pinocchio_model``."""

JOINT_SOLID = LinkSolid("joint", "cylinder", 30.0, None, 36.0, None, "servo housing (visual only)",
                        (0.25, 0.25, 0.25, 1.0))
"""Joint i's housing: a dark-grey cylinder centred at o_{i-1}, its axis along z_{i-1}; no mass."""

FOOT_SOLID = LinkSolid("foot", "sphere", 16.0, None, None, None, "rubber foot pad (visual only)",
                       (0.10, 0.10, 0.10, 1.0))
"""The foot: a black sphere centred at o_n (the foot point); no mass."""

def link_solids(table=LEG):
    """The table's ``LinkSolid`` s: LINK_SOLIDS, or for n != 3 rows LINK_SOLIDS[i % 3] as "link1".."linkn". Nb 04.

    >>> [s.name for s in link_solids(DHTable(a=(1, 2), alpha=(0, 0)))]
    ['link1', 'link2']
    """
    if _check_table(table, "link_solids").n == len(LINK_SOLIDS):
        return LINK_SOLIDS
    return tuple(replace(LINK_SOLIDS[i % 3], name=f"link{i + 1}") for i in range(table.n))

@functools.lru_cache(maxsize=None)
def _placements_m(table):
    """(P, F), (4, 4) each, m, read-only: P[i] places joint i + 1 (0-based i; P[n]: the foot) in the body of joint i
    (P[0] in frame 0), F[i] DH frame i + 1 in the body of joint i + 1. The body of joint i is frame i - 1 turned by
    theta_i (standard), frame i (modified): A_i = before_i Rz(q_i) after_i, P[i] = after_{i-1} before_i."""
    T = lambda theta, d, a, alpha: np.array(dh_transform(theta, d, a, alpha), dtype=float)   # noqa: E731
    mod, rows = table.convention == "modified", list(zip(table.a, table.alpha, table.d, table.offset))
    after = [np.eye(4) if mod else T(0, d, a, al) for a, al, d, _ in rows]
    before = [T(0, 0, a, al) @ T(off, d, 0, 0) if mod else T(off, 0, 0, 0) for a, al, d, off in rows]
    P = [x @ y for x, y in zip([np.eye(4)] + after, before + [T(0, 0, *table.tool)])]
    for M in P + after:
        M[:3, 3] *= MM_TO_M
    return tuple(map(_frozen, P)), tuple(map(_frozen, after))

def _link_geometry_m(table):
    """Per link, SI, in the body frame of joint i: (solid, mass kg, COM (3,) m, inertia (3, 3) kg m^2 at the COM)
    of its tube from the joint to the next joint's origin (or the foot)."""
    out = []
    for i, solid in enumerate(link_solids(table)):
        end = _placements_m(table)[0][i + 1][:3, 3]          # m, body frame of joint i + 1
        length = float(np.linalg.norm(end))
        if length == 0.0:
            zero = f"a_{i + 1} = d_{i + 2} = 0" if table.convention == "modified" else f"row {i + 1} has a = d = 0"
            raise ValueError(f"pinocchio_model: {zero}, so link {solid.name!r} has no length for its tube; a "
                             f"Pinocchio leg (and notebook 04's URDF, to_urdf) needs one > 0")
        r_out = solid.diameter_mm / 2 * MM_TO_M
        r_in, u = r_out - solid.wall_mm * MM_TO_M, end / length              # m; the tube's axis
        mass, r2 = solid.density_kg_m3 * math.pi * (r_out ** 2 - r_in ** 2) * length, r_out ** 2 + r_in ** 2
        i_axial, i_transverse = mass / 2 * r2, mass / 12 * (3 * r2 + length ** 2)
        out.append((solid, mass, end / 2, i_transverse * (np.eye(3) - np.outer(u, u)) + i_axial * np.outer(u, u)))
    return out

def pinocchio_model(table=LEG):
    """The leg as a Pinocchio model in SI units (m, kg): ``(model, foot_frame_id)``, q the table's q. Joint i turns
    about its axis (z of the DH frame it turns, offset included) and carries its ``link_solids`` tube; frames "frame0"
    .."framen" and "foot"; gravity -9.81 m/s^2 along z_0; limits JOINT_LIMITS, SERVO_*. mm -> m here. Notebook 04.

    >>> pinocchio_model()[0].nq
    3
    """
    import pinocchio as pin
    links = _link_geometry_m(_check_table(table, "pinocchio_model"))
    model, joint, (P, F) = pin.Model(), 0, _placements_m(table)
    model.name = "hexleg"
    parent_frame = model.addFrame(pin.Frame("frame0", 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    for i, (solid, mass, com, inertia) in enumerate(links):
        lower, upper = JOINT_LIMITS[i % 3]
        joint = model.addJoint(joint, pin.JointModelRZ(), pin.SE3(P[i]), f"joint{i + 1}", np.array([SERVO_TORQUE_NM]),
                               np.array([SERVO_SPEED_RAD_S]), np.array([lower]), np.array([upper]))
        model.appendBodyToJoint(joint, pin.Inertia(mass, com, inertia), pin.SE3.Identity())
        parent_frame = model.addBodyFrame(solid.name, joint, pin.SE3.Identity(), parent_frame)
        model.addFrame(pin.Frame(f"frame{i + 1}", joint, parent_frame, pin.SE3(F[i]), pin.FrameType.OP_FRAME))
    foot = model.addFrame(pin.Frame("foot", joint, parent_frame, pin.SE3(P[-1]), pin.FrameType.OP_FRAME))
    return model, foot

# ----------------------------------------------------------------------- motion

JOINT_LIMITS = _frozen([[-math.pi / 2, math.pi / 2], [-math.pi / 2, math.pi / 2], [0.0, math.pi]])
"""Servo travel of joints 1..3, (3, 2) rad, rows (min, max), read-only: the one limit set (notebook 01's
sliders, the URDF, every check). 180 deg servos, the knee's centred at q3 = pi/2, so 0 (straight) <= q3
<= pi (folded): ``ik``'s knee-up branch. Notebook 05."""

SERVO_TORQUE_NM = 0.98
SERVO_SPEED_RAD_S = 6.5
"""The servo class behind JOINT_LIMITS, the URDF's effort and velocity: a standard-size hobby servo,
10 kg·cm stall torque and 0.16 s per 60 deg at 6 V (0.98 N·m, 6.5 rad/s)."""

STANCE_FOOT = _frozen([150.0, 0.0, -100.0])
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

def _check_limits(q, where, at=str):
    """The one joint-limit check: raise a ValueError naming the first joint of q (..., 3) rad outside
    JOINT_LIMITS (beyond 1e-9 rad of rounding); ``at(index)`` says where in the batch it happened."""
    bad = (q < JOINT_LIMITS[:, 0] - _LIMIT_SLACK) | (q > JOINT_LIMITS[:, 1] + _LIMIT_SLACK) | ~np.isfinite(q)
    if np.any(bad):
        *idx, j = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{where}: joint {j + 1} leaves its limit {at(tuple(idx))}: q{j + 1} = {q[(*idx, j)]:.6g} "
                         f"rad, JOINT_LIMITS allow {JOINT_LIMITS[j, 0]:.6g} to {JOINT_LIMITS[j, 1]:.6g} rad")

def _damping(Jv, table):
    """lam (mm), shape (...), of the Nakamura-Hanafusa rule for J_v (..., 3, 3): see ``dls_damping``."""
    a1, a2, a3 = map(abs, _ik_geometry(table)[1])    # the standard rows' lengths, either convention, any sign
    w, w0 = np.abs(np.linalg.det(Jv)), _DLS_W0 * a2 * a3 * (a1 + a2 + a3) + 1e-300   # mm^3; 1e-300: w / w0 finite
    return np.where(w < w0, _DLS_LAM0 * (1.0 - w / w0), 0.0)

def dls_damping(q, *, table=LEG):
    """Damping lam (mm), (...), of the "dls" solver at q (..., 3) rad: 10 mm (1 - w / w0) for
    w = |det J_v| < w0 = 0.1 |a2 a3| (|a1| + |a2| + |a3|), else 0 (the lengths of the standard rows). Notebook 05.

    >>> float(dls_damping([0, 0, 0])), float(dls_damping(ik(STANCE_FOOT)))   # straight knee; stance
    (10.0, 0.0)
    """
    q = _check_q(q, _check_table(table, "dls_damping", 3), "dls_damping")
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
    else:   # jv, pinv6: tested on J_v, what moves the foot (pinv6's J^T J stays invertible through J_omega)
        scale = ((Jv * Jv).sum(axis=(-2, -1)) / 3.0) ** 1.5   # (rms singular value of J_v)^3
        singular = np.abs(np.linalg.det(Jv)) <= _SINGULAR * scale
        if singular.any():
            idx = tuple(int(i) for i in np.argwhere(singular)[0])
            raise ValueError(f"joint_rates: the Jacobian is singular at q = {np.round(q[idx], 6).tolist()} rad "
                             f"(solver {solver!r}); use solver='dls' or keep away from the straight or folded "
                             f"knee and the hip axis")
    return np.linalg.solve(A, rhs[..., None])[..., 0]

def joint_rates(q, v, *, solver="jv", table=LEG):
    """Joint rates q_dot (..., 3) rad/s for a wanted foot velocity v (..., 3) mm/s, frame 0.

    "jv" solves J_v q_dot = v; "pinv6" is the seed's pinv(J) [v; 0]; "dls" solves (J_v^T J_v + lam^2 I) q_dot =
    J_v^T v, lam = ``dls_damping``. jv and pinv6 refuse a singular J_v. Notebook 05.

    >>> joint_rates(ik(STANCE_FOOT), [0, 0, -100.0]).round(4)   # foot down: femur down, knee opens
    array([ 0.,  1., -1.])
    """
    _check_choice("joint_rates", "solver", solver, _SOLVERS)
    q = _check_q(q, _check_table(table, "joint_rates", 3), "joint_rates")
    v = _as_array("joint_rates", "v", v, (..., 3), "mm/s")
    batch = _batch("joint_rates", q=(q, 1), v=(v, 1)) + (3,)
    q, v = np.broadcast_to(q, batch), np.broadcast_to(v, batch)
    return _rates(q, jacobian(q, table), v, solver, table)

def _sample(fn, name, times, unit):
    """fn(times) for a vectorised callable: a finite (len(times), 3) array, |x| <= 1e6, or a clear error."""
    try:
        value = np.broadcast_to(_as_array("resolved_rate", f"{name}(t)", fn(times), limit=None), (len(times), 3))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"resolved_rate: {name}(t) must take an array of times (N,) s and return (N, 3) or (3,) "
                         f"{unit}; it raised {exc!r}") from exc
    return _as_array("resolved_rate", f"{name}(t)", value, unit=unit)

def resolved_rate(q0, foot_velocity, t, *, solver="jv", integrator="rk4", gain=0.0, foot_path=None, table=LEG):
    """Integrate q_dot = ``joint_rates``(q, v(t)) from q0 (3,) rad; the angles at the times t, (len(t), 3) rad.

    foot_velocity(t), t (N,) s -> (N, 3) or (3,) mm/s, frame 0; "euler" or "rk4", one step per interval; gain (1/s)
    > 0 commands v + gain (foot_path(t) - fk(q)). Notebook 05, where the loop is written out.

    >>> q = resolved_rate(ik(STANCE_FOOT), lambda s: [0.0, 20.0, 0.0], np.linspace(0.0, 1.0, 101))
    >>> (fk(q[-1]) - STANCE_FOOT).round(9) + 0.0   # 1 s at 20 mm/s along y0
    array([ 0., 20.,  0.])
    """
    _check_choice("resolved_rate", "solver", solver, _SOLVERS)
    _check_choice("resolved_rate", "integrator", integrator, ("euler", "rk4"))
    q0 = _check_q(q0, _check_table(table, "resolved_rate", 3), "resolved_rate", "q0", lead=())
    t = _as_array("resolved_rate", "t", t, ("N",), "s")
    if not 1 <= t.size <= _MAX_SAMPLES:
        raise ValueError(f"resolved_rate: t must be a non-empty 1-D array of at most {_MAX_SAMPLES} times; "
                         f"got {t.size}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"resolved_rate: t must be strictly increasing; t[{k}] = {t[k]} s, t[{k + 1}] = {t[k + 1]} s")
    if not (callable(foot_velocity) and (foot_path is None or callable(foot_path))):
        name, fn = ("foot_path", foot_path) if callable(foot_velocity) else ("foot_velocity", foot_velocity)
        raise _WrongType(f"resolved_rate: {name} must be a callable of the times t (s); got {_given(fn)}")
    gain = _real("resolved_rate", "gain (1/s)", gain, 0)
    if gain > 0 and foot_path is None:
        raise ValueError("resolved_rate: gain > 0 closes the loop on the foot position: pass foot_path")
    _check_limits(q0, "resolved_rate", lambda _: "at the start (q0)")
    dt, tm = np.diff(t), (t[:-1] + t[1:]) / 2                     # RK4's midpoints
    V, Vm = _sample(foot_velocity, "foot_velocity", t, "mm/s"), _sample(foot_velocity, "foot_velocity", tm, "mm/s")
    if foot_path is None:
        P = fk(q0, table) + np.concatenate([np.zeros((1, 3)), np.cumsum(dt[:, None] * (V[:-1] + 4 * Vm + V[1:]) / 6,
                                                                         axis=0)])   # Simpson: exact for cubics
        Pm, what = P[:-1], "the integrated foot_velocity"
    else:
        P, Pm, what = _sample(foot_path, "foot_path", t, "mm"), _sample(foot_path, "foot_path", tm, "mm"), "foot_path"
    if not _ik_geometry(table)[0]:      # otherwise no closed-form workspace: the singularity test remains
        _check_reach(P, table, "resolved_rate", lambda k: f"{what} at t = {t[k[0]]:.6g} s")

    f_foot, f_jac = _numeric_chain(table)[1:]         # one configuration: skip jacobian()'s batch handling

    def rate(q, s, v, p):
        command = v + gain * (p - f_foot(*q)) if gain > 0 else v
        try:
            return _rates(q, np.array(f_jac(*q)).reshape(6, 3), command, solver, table)
        except ValueError as exc:
            raise ValueError(f"resolved_rate: at t = {s:.6g} s, {exc}") from None

    q = np.tile(q0, (len(t), 1))
    for k, h in enumerate(dt):
        k1 = rate(q[k], t[k], V[k], P[k])
        if integrator == "rk4":
            k2 = rate(q[k] + h / 2 * k1, tm[k], Vm[k], Pm[k])
            k3 = rate(q[k] + h / 2 * k2, tm[k], Vm[k], Pm[k])
            k4 = rate(q[k] + h * k3, t[k + 1], V[k + 1], P[k + 1])
            q[k + 1] = q[k] + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        else:
            q[k + 1] = q[k] + h * k1
        _check_limits(q[k + 1], "resolved_rate", lambda _: f"at t = {t[k + 1]:.6g} s")
    return q

def _gait_phase(t, period, duty, phase):
    """(in_swing, u): whether each time (s) is in the swing, and the fraction u in [0, 1) of its phase."""
    s, swing = np.mod(np.asarray(t) / period + phase, 1.0), 1.0 - duty
    in_swing = s < swing
    return in_swing, np.where(in_swing, s / swing, (s - swing) / duty)

def step_path(t, *, center=STANCE_FOOT, step_length=STEP["step_length"], step_height=STEP["step_height"],
              period=STEP["period"], duty=STEP["duty"], heading=math.pi / 2, phase=0.0):
    """One leg's walking foot path in frame 0, positions (..., 3) mm and velocities (..., 3) mm/s at t (...) s.

    Each period begins with the swing (1 - duty of it), then the stance: on the ground (center's z), moving back
    along the heading at V = step_length / (duty period). In swing the foot advances over the ground on a cycloid
    V period (u - sin(2 pi u) / (2 pi)) and lifts step_height sin^2(pi u) (u: swing fraction), so p and v are
    continuous. heading (rad from x0 toward y0): the body's forward direction; phase: in periods. Notebook 05.

    >>> step_path([0.0, 0.25, 0.5])[0].round(6) + 0.0          # lift-off, top of the swing, touch-down
    array([[ 150.,  -30., -100.],
           [ 150.,    0.,  -70.],
           [ 150.,   30., -100.]])
    """
    t, center = _as_array("step_path", "t", t, unit="s"), _as_array("step_path", "center", center, (3,), "mm")
    L = _real("step_path", "step_length (mm)", step_length, 0)
    H = _real("step_path", "step_height (mm)", step_height, 0)
    period = _real("step_path", "period (s)", period, 1e-3)         # with duty: V and u stay finite and exact
    duty = _real("step_path", "duty (the stance fraction of the period)", duty, 1e-3, 0.999)
    heading, phase = (_real("step_path", k, v) for k, v in (("heading (rad)", heading), ("phase", phase)))
    V, t_swing = L / (duty * period), (1.0 - duty) * period
    in_swing, u = _gait_phase(t, period, duty, phase)
    ground = V * period * (u - np.sin(2 * np.pi * u) / (2 * np.pi))        # mm advanced over the ground
    along = np.where(in_swing, -L / 2 + ground - V * t_swing * u, L / 2 - L * u)
    d_along = np.where(in_swing, V * period * (1 - np.cos(2 * np.pi * u)) / t_swing - V, -V)
    lift = np.where(in_swing, H * np.sin(np.pi * u) ** 2, 0.0)
    d_lift = np.where(in_swing, H * np.pi / t_swing * np.sin(2 * np.pi * u), 0.0)
    c, s = math.cos(heading), math.sin(heading)
    return center + np.stack([along * c, along * s, lift], axis=-1), np.stack([d_along * c, d_along * s, d_lift], -1)

def leg_step(*, periods=1, dt=1e-3, table=LEG, **path):
    """Notebook 05's step (t (N,) s, q (N, 3) rad, p (N, 3) mm, frame 0) along ``step_path(t, **path)``, t = k dt for
    k = 0 .. round(periods * period / dt): ``resolved_rate`` from ik(p(0), table) (by whole turns into JOINT_LIMITS),
    jv + rk4, gain 1/s; a table other than LEG needs its own ``center`` (and step_length, step_height scaled to it,
    as 05 does). Notebook 05; animated in 06.

    >>> t, q, p = leg_step()
    >>> t.shape, bool(np.abs(fk(q) - p).max() < 1e-9)
    ((1001,), True)
    """
    step_path(0.0, **path), _check_table(table, "leg_step", closed_form=True)   # validates the path and the leg
    if table != LEG and "center" not in path:
        raise ValueError("leg_step: a table other than LEG needs center= (mm, frame 0), its own neutral foot: the "
                         "default, STANCE_FOOT, is the seed's (notebook 05, section 2, gives the rule)")
    duration = _real("leg_step", "periods", periods, 0, open_lo=True) * float(path.get("period", STEP["period"]))
    dt = _real("leg_step", "dt (s)", dt, 0, open_lo=True)
    if not (dt <= duration <= _MAX and duration / dt < _MAX_SAMPLES - 0.5):
        raise ValueError(f"leg_step: the run, periods * period = {duration:g} s, must be at most {_MAX:g} s and hold "
                         f"1 to {_MAX_SAMPLES - 1} steps of dt = {dt:g} s; got {duration / dt:.6g} steps")
    t = np.arange(int(round(duration / dt)) + 1) * dt
    q0 = ik(step_path(0.0, **path)[0], table)   # the same pose by whole turns into the servo window (0 if in it)
    q0 = q0 + 2 * math.pi * np.round((JOINT_LIMITS.mean(axis=1) - q0) / (2 * math.pi))
    q = resolved_rate(q0, lambda s: step_path(s, **path)[1], t, gain=1.0,
                      foot_path=lambda s: step_path(s, **path)[0], table=table)
    return t, q, step_path(t, **path)[0]

# --------------------------------------------------------------------- dynamics

_GRAVITY = 9.81   # m/s^2 along -z0, as pinocchio_model's

def _solids(table, solids, where):
    """Per link (mass kg, COM (3,) m, inertia (3, 3) kg m^2 at the COM), body frame of joint i, as tuples."""
    links = [(m, com, inertia) for *_, m, com, inertia in _link_geometry_m(_check_table(table, where))]
    if isinstance(solids, str) and solids == "symbolic":     # a symbol where pinocchio_model's entry is not 0
        sym = lambda name, i, v: sp.Symbol(f"{name}{i}", real=True) if v != 0 else sp.S.Zero
        return tuple((sym("m", i, 1), tuple(sym("c" if np.count_nonzero(c) == 1 else "c" + x, i, v) for x, v in
                      zip("xyz", c)), tuple(tuple(sym("I" + "xyz"[min(r, k)] + "xyz"[max(r, k)], i, I[r, k])
                      for k in range(3)) for r in range(3))) for i, (_, c, I) in enumerate(links, start=1))
    solids = links if solids is None else solids
    if isinstance(solids, str) or not (hasattr(solids, "__len__") and len(solids) == table.n
                                       and all(hasattr(s, "__len__") and len(s) == 3 for s in solids)):
        raise ValueError(f"{where}: solids must be None, 'symbolic' or {table.n} triples (mass kg, COM (3,) m, "
                         f"inertia (3, 3) kg m^2 at the COM), one per link; got {_given(solids)}")
    out = []
    for i, (m, c, I) in enumerate(solids, start=1):
        m = _real(where, f"link {i}'s mass (kg)", m, 0, open_lo=True)
        c = _as_array(where, f"link {i}'s COM", c, (3,), "m")
        I = _as_array(where, f"link {i}'s inertia", I, (3, 3), "kg m^2")
        if np.abs(I - I.T).max() > 1e-12 * np.abs(I).max() or np.linalg.eigvalsh(I)[0] <= 0:
            raise ValueError(f"{where}: link {i}'s inertia (kg m^2) must be symmetric positive definite; got "
                             f"{I.tolist()}, eigenvalues {np.linalg.eigvals(I).real.tolist()}")
        out.append((m, tuple(c.tolist()), tuple(map(tuple, I.tolist()))))
    return tuple(out)

@functools.lru_cache(maxsize=None)
def _dynamics(table, solids):
    """(M, C, g) by notebook 08's steps, in polynomials of s_i, c_i = sin, cos theta_i (theta_i = q_k + ... + q_i
    over joints with parallel axes) reduced by s_i^2 + c_i^2 = 1 after each product: fast, and no swell."""
    from sympy.polys.constructor import construct_domain
    from sympy.polys.rings import ring
    n, sym, (q, a, d) = table.n, isinstance(solids[0][0], sp.Basic), dh_symbols(table.n)
    rows = [dh_transform(0, d[i] if table.d[i] else 0, a[i] if table.a[i] else 0, exact_angle(table.alpha[i])) if sym
            else dh_transform(0, table.d[i] * MM_TO_M, table.a[i] * MM_TO_M, table.alpha[i]) for i in range(n)]
    entries = [sp.sympify(e) for e in sp.flatten([A.tolist() for A in rows] + list(solids))]
    domain = construct_domain([e for e in entries if e.is_number], extension=True)[0].get_field() if sym else sp.RR
    sc = sp.symbols(f"_s1:{n + 1}") + sp.symbols(f"_c1:{n + 1}")
    R, *x = ring([*sc, *sorted(set().union(*(e.free_symbols for e in entries)), key=str), sp.Symbol("g", real=True),
                  *sp.symbols(f"qd1:{n + 1}", real=True)], domain)
    s, c, ideal = x[:n], x[n:2 * n], [x[i] ** 2 + x[n + i] ** 2 - 1 for i in range(n)]
    red, ring_of = (np.vectorize(f, otypes=[object]) for f in (lambda f: f.rem(ideal), lambda e: R(sp.sympify(e))))
    start = [max(k for k in range(i + 1) if k == 0 or table.alpha[k - 1] != 0) for i in range(n)]
    diff = lambda f, k: sum((c[i] * f.diff(s[i]) - s[i] * f.diff(c[i]) for i in range(k, n) if start[i] == start[k]),
                            R(0)).rem(ideal)                                 # d/dq_k
    Rot, o, Z, M, V = ring_of(np.eye(3)), ring_of(np.zeros(3)), ring_of(np.zeros((3, n))), ring_of(np.zeros((n, n))), 0
    for i in range(n):
        Z[:, i], base = Rot[:, 2], Rot if start[i] == i else base           # z_{i-1}; theta_i turns about base's z
        Rb = red(base @ np.array([[c[i], -s[i], 0], [s[i], c[i], 0], [0, 0, 1]], dtype=object))   # joint i's body
        m, com, inertia = (ring_of(np.array(v, dtype=object)) for v in solids[i])
        p = red(o + Rb @ com)                                                # its COM, frame 0
        Jv, Jw = np.array([[diff(e, k) for k in range(n)] for e in p], dtype=object), red(Rb.T @ Z)   # Jw: body frame
        M, V = red(M + (Jv.T @ Jv) * m[()] + Jw.T @ inertia @ Jw), V + p[2] * m[()] * x[-n - 1]
        A = ring_of(np.array(rows[i].tolist(), dtype=object))
        o, Rot = red(o + Rb @ A[:3, 3]), red(Rb @ A[:3, :3])
    dM = [[[diff(M[i, j], k) for k in range(n)] for j in range(n)] for i in range(n)]
    C = [[(sum((dM[i][j][k] + dM[i][k][j] - dM[j][k][i]) * x[k - n] for k in range(n)) * R(sp.Rational(1, 2)))
          .rem(ideal) for j in range(n)] for i in range(n)]                  # Christoffel symbols times qd_k
    theta = [sum(q[start[i]:i + 1]) for i in range(n)]
    back = dict(zip(sc, [sp.sin(t) for t in theta] + [sp.cos(t) for t in theta]))
    tidy = trig_simplify if sym and not any(isinstance(exact_angle(al), sp.Float) for al in table.alpha) else sp.S
    return tuple(sp.Matrix([[tidy(R(f).as_expr().xreplace(back)) for f in row] for row in X])
                 for X in (M, C, [[diff(V, k)] for k in range(n)]))

def symbolic_dynamics(table=LEG, solids="symbolic"):
    """(M (n, n), C (n, n), g (n, 1)) of tau = M(q) qdd + C(q, qd) qd + g(q), sympy, SI; C in qd1..qdn (rad/s)
    from the Christoffel symbols, g = dV/dq for gravity g (m/s^2) along -z0. solids, per link in the body frame of
    joint i: "symbolic" (m_i, c_i or cx_i.., Ixx_i.. where pinocchio_model's are not 0; a_i, d_i in m), None
    (pinocchio_model's) or (mass kg, COM (3,) m, inertia (3, 3) kg m^2 at the COM). Derived in notebook 08.

    >>> symbolic_dynamics()[2].T            # g(q): the leg's weight on the femur and knee
    Matrix([[0, -g*(a2*m3*cos(q2) + c2*m2*cos(q2) + c3*m3*cos(q2 + q3)), -c3*g*m3*cos(q2 + q3)]])
    """
    return tuple(X.copy() for X in _dynamics(table, _solids(table, solids, "symbolic_dynamics")))

@functools.lru_cache(maxsize=None)
def _numeric_dynamics(table, solids):
    (M, C, g), qd = symbolic_dynamics(table, solids), sp.symbols(f"qd1:{table.n + 1}", real=True)
    return sp.lambdify(dh_symbols(table.n)[0] + qd, [*M, *C, *g.subs(sp.Symbol("g", real=True), _GRAVITY)],
                       modules=_TRIG, cse=True)

def dynamics(q, qd, table=LEG, solids=None):
    """(M (..., n, n) kg m^2, C (..., n, n) kg m^2/s, g (..., n) N m) at q (..., n) rad, qd (..., n) rad/s: the
    numbers of ``symbolic_dynamics(table, solids)``, lambdified, gravity 9.81 m/s^2; any batch shape. Notebook 08.

    >>> dynamics(ik(STANCE_FOOT), [0.0, 0.0, 0.0])[2].round(4) + 0.0    # the leg's weight on the femur, N m
    array([ 0.    , -0.0331,  0.    ])
    """
    n = _check_table(table, "dynamics").n
    q, qd = _check_q(q, table, "dynamics"), _as_array("dynamics", "qd", qd, (..., n), "rad/s")
    batch, f = _batch("dynamics", q=(q, 1), qd=(qd, 1)), _numeric_dynamics(table, _solids(table, solids, "dynamics"))
    out = np.array(np.broadcast_arrays(*f(*np.concatenate(np.broadcast_arrays(q, qd), -1).reshape(-1, 2 * n).T)))
    out = np.moveaxis(out, 0, -1).reshape(batch + (-1,))
    return out[..., :n * n].reshape(batch + (n, n)), out[..., n * n:-n].reshape(batch + (n, n)), out[..., -n:]

def servo_limits(qd):
    """(lowest, highest) torque (..., n) N m a servo gives at speeds qd (..., n) rad/s: SERVO_TORQUE_NM at rest,
    falling linearly to 0 at SERVO_SPEED_RAD_S in the direction of motion (braking: the stall torque). Notebook 08.

    >>> [(x + 0.0).tolist() for x in servo_limits([0.0, 3.25, -6.5])]   # at rest, half speed, no-load backwards
    [[-0.98, -0.98, 0.0], [0.98, 0.49, 0.98]]
    """
    speed = _as_array("servo_limits", "qd", qd, unit="rad/s") / SERVO_SPEED_RAD_S   # the line of a DC motor
    return -SERVO_TORQUE_NM * np.clip(1 + speed, 0, 1), SERVO_TORQUE_NM * np.clip(1 - speed, 0, 1)

# ----------------------------------------------------------------------- viewer

# meshcat's own server listens on every interface; this one on loopback only. It reports each viewer page served
# ("browser=page") and connected ("browser=connected"), and exits once its parent, pid argv[1], ends (not the thread).
# Its page opens its websocket at "../" from /static/, not meshcat's ws://<host>/ (wrong behind a URL prefix).
_VIEWER_SERVER = """
import os, sys, threading, time
import tornado.web
from meshcat.servers import zmqserver as z
_html = open(os.path.join(z.VIEWER_ROOT, z.VIEWER_HTML)).read().replace("viewer.connect();",
    "viewer.connect(new URL('..', location.href).href.replace(/^http/, 'ws'));")
def _watch_parent(parent=int(sys.argv.pop(1))):
    while os.getppid() == parent:
        time.sleep(0.1)
    os._exit(0)
threading.Thread(target=_watch_parent, daemon=True).start()
_listen = tornado.web.Application.listen
tornado.web.Application.listen = lambda self, port, address=None, **kw: _listen(self, port, "127.0.0.1", **kw)
_get, _open = z.StaticFileHandlerNoCache.get, z.WebSocketHandler.open
def _page(self, path, *a, **kw):
    if path in ("", z.VIEWER_HTML):
        print("browser=page", flush=True)
        self.compute_etag = lambda: None   # StaticFileHandler's is for a file
        return self.finish(_html)
    return _get(self, path, *a, **kw)
def _connected(self):
    _open(self)
    print("browser=connected", flush=True)
z.StaticFileHandlerNoCache.get, z.WebSocketHandler.open = _page, _connected
z.main()
"""

_NO_SERVER = types.SimpleNamespace(send=id)   # a Meshcat window that drops what it is sent: the doctests' scenes

def _to_m(x):
    """mm -> m, the viewer's one conversion: lengths, points (..., 3) or the translations of poses (..., 4, 4)."""
    x = np.array(x, dtype=float)
    (x[..., :3, 3] if x.shape[-2:] == (4, 4) else x)[...] *= MM_TO_M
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

def _browser_url(port, env=os.environ, proxy=None):
    """The viewer's URL for a browser: on 127.0.0.1, or behind a URL prefix (JupyterHub's, Binder's, the base URL of
    the Jupyter server that started this kernel) jupyter-server-proxy's; None there without the proxy.

    >>> _browser_url(7001, {"JUPYTERHUB_SERVICE_PREFIX": "/user/ann/"}, proxy=True)
    '/user/ann/proxy/7001/static/'
    """
    import importlib.util, json
    from jupyter_core.paths import jupyter_runtime_dir
    server = pathlib.Path(jupyter_runtime_dir(), f"jpserver-{os.getppid()}.json")
    prefix = env.get("JUPYTERHUB_SERVICE_PREFIX") or (json.loads(server.read_text())["base_url"] if server.is_file()
                                                      else "/")
    if prefix == "/":
        return f"http://127.0.0.1:{port}/static/"
    proxy = importlib.util.find_spec("jupyter_server_proxy") if proxy is None else proxy
    return f"{prefix.rstrip('/')}/proxy/{port}/static/" if proxy else None

def start_viewer(timeout_s=30.0):
    """A ``meshcat.Visualizer`` on a new meshcat-server on 127.0.0.1, ending with this process (or ``stop_viewer``);
    ``vis.jupyter_cell()`` shows it, behind a URL prefix via jupyter-server-proxy (else the static scene). Notebook 06.

    >>> start_viewer(timeout_s=0)
    Traceback (most recent call last):
    ValueError: start_viewer: timeout_s (s) must be finite and > 0, at most 1e+06; got 0
    """
    timeout_s = _real("start_viewer", "timeout_s (s)", timeout_s, 0, open_lo=True)
    proc = subprocess.Popen([sys.executable, "-u", "-c", _VIEWER_SERVER, str(os.getpid())], stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    urls, tail, ready, browsers = {}, collections.deque(maxlen=20), threading.Event(), {"page": 0, "connected": 0}

    def read():   # the server's stdout and stderr until it exits: its URLs, browser events, the rest for errors
        for raw in proc.stdout:
            key, sep, value = raw.decode(errors="replace").rstrip().partition("=")
            if sep and key in ("zmq_url", "web_url"):
                urls[key] = value
            elif key == "browser" and value in browsers:
                browsers[value] += 1
            else:
                tail.append(key + sep + value)
            if len(urls) == 2:
                ready.set()
        ready.set()

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    if not ready.wait(timeout_s) or len(urls) < 2:
        why = "exited" if ready.is_set() else f"was not ready within {timeout_s:g} s"   # set: at its EOF
        proc.kill()
        thread.join(timeout=5)
        proc.stdout.close()
        raise RuntimeError(f"start_viewer: meshcat-server {why} (exit code {proc.wait()}); its last output:\n"
                           + ("\n".join(tail) or "(none)"))
    with contextlib.redirect_stdout(io.StringIO()):   # meshcat prints its URL; the notebook shows the viewer instead
        vis = _meshcat().Visualizer(zmq_url=urls["zmq_url"])
    vis.window.server_proc, vis.window.browsers, vis.window.browser_thread = proc, browsers, thread
    vis.window.port = int(urls["web_url"].split(":")[2].split("/")[0])
    vis.window.web_url = url = _browser_url(vis.window.port)   # what vis.jupyter_cell shows
    if url is None:   # behind a prefix with no proxy: the static scene (animate redraws it), not a blank box
        vis.__class__ = type("StaticCellVisualizer", (type(vis),), {"__slots__": (), "jupyter_cell": _static_cell})
    return vis

def _static_cell(vis, height=400):
    from IPython.display import display
    vis.window.static = (display(vis.render_static(height), display_id=True), height)

def viewer_running(vis):
    """True while the server of ``start_viewer`` is alive and accepts connections. Notebook 06.

    >>> viewer_running(None)
    False
    """
    proc = getattr(getattr(vis, "window", None), "server_proc", None)
    if proc is None or proc.poll() is not None:
        return False
    with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", vis.window.port), timeout=1.0):
        return True
    return False

def stop_viewer(vis):
    """Stop the server of ``start_viewer``; its exit code. A page still loading first gets 10 s to connect. Notebook 06.

    >>> stop_viewer(None)
    Traceback (most recent call last):
    hexleg_utils._WrongType: stop_viewer: vis was not made by start_viewer (it has no server process); got None (NoneType)
    """
    proc = getattr(getattr(vis, "window", None), "server_proc", None)
    if proc is None:
        raise _WrongType(f"stop_viewer: vis was not made by start_viewer (it has no server process); got {_given(vis)}")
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
    """Where the leg's solids sit: [(k, name, solid, pose (4, 4) mm in frame k, length mm)], y their axis: link i
    from o_{i-1} to o_i (frame i), joint i's housing at o_{i-1} along z_{i-1} (frame i-1), the foot at o_n. Nb 06.

    >>> [(k, name, round(length)) for k, name, _, _, length in leg_solid_poses()][:3]
    [(1, 'coxa', 50), (2, 'femur', 100), (3, 'tibia', 100)]
    """
    if _check_table(table, "leg_solid_poses").convention != "standard":   # link i in frame i: Spong's frames
        raise ValueError("leg_solid_poses: the solids hang in standard (Spong) frames; write the leg as a standard "
                         f"table (notebook 01, section 9, converts one); got convention {table.convention!r}")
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

def _check_vis(where, vis, name=...):   # name: the scene node's, if the function takes one
    named = name is not ...
    if not (isinstance(vis, _meshcat().Visualizer) and (not named or isinstance(name, str) and name)):
        raise _WrongType(f"{where}: vis must be a meshcat.Visualizer" + " and name a non-empty str" * named +
                         f"; got {_given(vis)}" + f", {_given(name)}" * named)

def add_leg(vis, name="leg", mount=None, q=None, table=LEG):
    """Draw the leg's solids at q (n,) rad under node ``name`` posed by mount (4, 4) mm, each under
    ``{name}/frame{k}`` set to ``frames(q)[k]``; returns ``name``. Notebook 06.

    >>> vis = _meshcat().Visualizer(window=_NO_SERVER)
    >>> add_leg(vis, "leg", q=[0.0, -0.3, 1.6]), add_ground(vis), add_path(vis, [[150, 0, -100], [150, 30, -80]])
    ('leg', 'ground', 'leg/foot_path')
    """
    mg, table = _meshcat().geometry, _check_table(table, "add_leg")
    mount = np.eye(4) if mount is None else _as_array("add_leg", "mount", mount, (4, 4), "mm", limit=math.inf)
    q = _check_q(np.zeros(table.n) if q is None else q, table, "add_leg", lead=())
    _check_vis("add_leg", vis, name)
    vis[name].set_transform(_to_m(mount))
    T = _to_m(frames(q, table))
    for k, solid_name, solid, pose, length in leg_solid_poses(table):
        radius = float(_to_m(0.5 * solid.diameter_mm))
        shape = mg.Sphere(radius) if solid.shape == "sphere" else mg.Cylinder(float(_to_m(length)), radius)
        vis[name][f"frame{k}"][solid_name].set_object(shape, _material(solid.rgba))   # tubes: their outer surface
        vis[name][f"frame{k}"][solid_name].set_transform(_to_m(pose))
        vis[name][f"frame{k}"].set_transform(T[k])
    return name

def add_ground(vis, z_mm=-100.0, size_mm=(600.0, 600.0), name="ground"):
    """A 4 mm slab whose top is z = z_mm (mm, world); hides meshcat's grid and axes; returns ``name``. Notebook 06.

    >>> add_ground(_meshcat().Visualizer(window=_NO_SERVER), z_mm=-120.0, size_mm=(600, 400))
    'ground'
    """
    mg = _meshcat().geometry
    sx, sy = _as_array("add_ground", "size_mm", size_mm, (2,), "mm", limit=(1e-3, _MAX))
    z_mm = _real("add_ground", "z_mm (mm)", z_mm)
    _check_vis("add_ground", vis, name)
    vis[name].set_object(mg.Box(_to_m([sx, sy, 4.0])), _material((0.82, 0.82, 0.80, 1.0)))   # light grey
    vis[name].set_transform(_to_m(body_pose([0.0, 0.0, z_mm - 2.0], np.zeros(3))))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    return name

def add_path(vis, points_mm, name="leg/foot_path", rgba=(0.85, 0.10, 0.10, 1.0)):
    """A polyline through points (T, 3) mm in the frame of the node's parent; returns ``name``. Notebook 06.

    >>> add_path(_meshcat().Visualizer(window=_NO_SERVER), [[150, -30, -100], [150, 0, -70], [150, 30, -100]])
    'leg/foot_path'
    """
    mg, p = _meshcat().geometry, _as_array("add_path", "points_mm", points_mm, ("T", 3), "mm")
    if len(p) < 2:
        raise ValueError(f"add_path: points_mm must hold T >= 2 points (T, 3) mm; got shape {p.shape}")
    rgba = _as_array("add_path", "rgba", rgba, (4,), limit=(0, 1))
    _check_vis("add_path", vis, name)
    vis[name].set_object(mg.Line(mg.PointsGeometry(_to_m(p).T.astype(np.float32)),
                                 mg.LineBasicMaterial(color=_hex_colour(rgba), linewidth=2)))
    return name

def frame_camera(vis, target_mm, eye_mm, zoom=1.0):
    """Look from eye_mm at target_mm ((3,) mm, world); zoom > 1 narrows the view. Orbit is about target. Notebook 06.

    >>> frame_camera(_meshcat().Visualizer(window=_NO_SERVER), target_mm=[95, 0, -40], eye_mm=[365, -270, 70])
    """
    target, eye = (_as_array("frame_camera", k, v, (3,), "mm") for k, v in (("target_mm", target_mm),
                                                                             ("eye_mm", eye_mm)))
    if np.array_equal(eye, target):
        raise ValueError(f"frame_camera: eye_mm and target_mm must differ, both are {eye.tolist()}")
    zoom = _real("frame_camera", "zoom", zoom, 0, open_lo=True)
    _check_vis("frame_camera", vis)
    d = _to_m(eye - target)
    vis["/meshcat"].set_transform(_to_m(body_pose(-target, np.zeros(3))))
    camera = vis["/Cameras/default/rotated/<object>"]
    camera.set_property("position", [float(d[0]), float(d[2]), float(-d[1])])
    camera.set_property("zoom", float(zoom))

def animate(vis, legs, fps, poses=None, play=True, table=LEG):
    """One Meshcat animation of legs {name: q (T, n) rad} (``add_leg``) and poses {path: (T, 4, 4) mm}: sample k at
    k / fps s, looping if play; at most 1e5 keyframes (T times the paths). Returns the Animation. Notebook 06.

    >>> len(animate(_meshcat().Visualizer(window=_NO_SERVER), {"leg": np.zeros((5, 3))}, fps=10).clips)   # frames 1-3
    3
    """
    Animation = _meshcat().animation.Animation
    fps = _real("animate", "fps (samples per second)", fps, 0, open_lo=True)
    _check_vis("animate", vis)
    if not (isinstance(legs, dict) and isinstance(poses, (dict, type(None))) and isinstance(play, (bool, np.bool_))):
        raise _WrongType(f"animate: legs and poses must be dicts {{path: samples}}, play a bool; got {_given(legs)}, "
                         f"{_given(poses)}, {play!r}")
    tracks, table = {}, _check_table(table, "animate")
    for name, q_path in legs.items():
        T = _to_m(frames(_check_q(q_path, table, "animate", f"legs[{name!r}]", lead=("T",)), table))
        tracks.update({f"{name}/frame{k}": T[:, k] for k in range(1, table.n + 1)})
    for path, T in (poses or {}).items():
        tracks[path] = _to_m(_as_array("animate", f"poses[{path!r}]", T, ("T", 4, 4), "mm", limit=math.inf))
    counts = sorted({len(T) for T in tracks.values()})
    if len(counts) != 1 or counts[0] * len(tracks) > _MAX_SAMPLES:
        raise ValueError(f"animate: every path must have the same number of samples T, and T times the {len(tracks)} "
                         f"paths must be at most {_MAX_SAMPLES} keyframes; got T = {counts}")
    anim = Animation(default_framerate=fps)
    for k in range(counts[0]):
        with anim.at_frame(vis, k) as frame:
            for path, T in tracks.items():
                frame[path].set_transform(T[k])
    vis.set_animation(anim, play=bool(play), repetitions=1000)   # 1000 loops: about as long as anyone watches
    if getattr(vis.window, "static", None):
        vis.window.static[0].update(vis.render_static(vis.window.static[1]))
    return anim

def export_html(vis, path):
    """Write the scene and its animation as one self-contained HTML file (no server, no network); its path. Notebook 06.

    >>> export_html(_meshcat().Visualizer(window=_NO_SERVER), 42)
    Traceback (most recent call last):
    hexleg_utils._WrongType: export_html: path must be a str or os.PathLike; got 42 (int)
    """
    _check_vis("export_html", vis)
    if not isinstance(path, (str, os.PathLike)):
        raise _WrongType(f"export_html: path must be a str or os.PathLike; got {_given(path)}")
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

HEXAPOD_HIPS = ((100.0, 60.0, math.pi / 4), (0.0, 60.0, math.pi / 2), (-100.0, 60.0, 3 * math.pi / 4),          # left
                (-100.0, -60.0, -3 * math.pi / 4), (0.0, -60.0, -math.pi / 2), (100.0, -60.0, -math.pi / 4))   # right
"""Per leg 1..6: (x_b mm, y_b mm, heading rad) of the hip (frame 0) on the body (x_b forward, y_b left,
z_b up): on the box's corners and side centres, z0 = z_b, x0 turned by the heading, pointing straight out."""

def hexapod_mounts():
    """Each leg's frame 0 in the body frame, (6, 4, 4) mm: Tx(x_i) Ty(y_i) Rz(heading_i) of HEXAPOD_HIPS. Nb 07.

    >>> hexapod_mounts()[1, :3, 3]   # leg 2, middle-left
    array([ 0., 60.,  0.])
    """
    hips = np.array(HEXAPOD_HIPS)
    zero = np.zeros(len(hips))
    return body_pose(np.c_[hips[:, :2], zero], np.c_[zero, zero, hips[:, 2]]) + 0.0   # -sin(0) = -0.0; + 0.0: 0.0

def body_pose(xyz, rpy):
    """The body frame in the world (x forward, y left, z up, ground z = 0), (..., 4, 4): xyz (..., 3) mm, R = Rz(yaw)
    Ry(pitch) Rx(roll) for rpy (..., 3) rad. Notebook 07.

    >>> body_pose([10, 0, 100], [0, 0, math.pi / 2])[:3, :2].round(6) + 0.0
    array([[ 0., -1.],
           [ 1.,  0.],
           [ 0.,  0.]])
    """
    xyz, rpy = (_as_array("body_pose", k, v, (..., 3), u, limit) for k, v, u, limit in
                (("xyz", xyz, "mm", math.inf), ("rpy", rpy, "rad", _MAX)))
    (cr, cp, cy), (sr, sp_, sy) = np.cos(np.moveaxis(rpy, -1, 0)), np.sin(np.moveaxis(rpy, -1, 0))
    out = np.broadcast_to(np.eye(4), _batch("body_pose", xyz=(xyz, 1), rpy=(rpy, 1)) + (4, 4)).copy()
    out[..., 0, :3] = np.stack([cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr], axis=-1)
    out[..., 1, :3] = np.stack([sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr], axis=-1)
    out[..., 2, :3] = np.stack([-sp_, cp * sr, cp * cr], axis=-1)
    out[..., :3, 3] = xyz
    return out

TripodGait = make_dataclass("TripodGait", "t body_xyz body_rpy q feet stance mounts period step_length step_height "
                            "speed".split(), frozen=True, eq=False, namespace={"__module__": __name__, "__doc__": """A computed tripod gait at times
    t (T,) s, world x forward, y left, z up (ground z = 0): body_xyz (T, 3) mm, body_rpy (T, 3) rad, the PLANNED
    body pose (an input, not a measurement); q (T, 6, 3) rad; feet (T, 6, 3) mm from q by ``hexapod_feet``; stance
    (T, 6); mounts (6, 4, 4); period s; step_length, step_height mm; speed mm/s. Notebook 07.

    >>> tripod_gait(cycles=1).stance.shape          # 101 samples at 100 Hz, 6 legs
    (101, 6)
    """})

def hexapod_feet(body_xyz, body_rpy, q, table=LEG):
    """World feet (..., 6, 3) mm, body_pose(body_xyz, body_rpy) @ mounts[leg] @ [fk(q[..., leg, :]), 1], for
    body_xyz (..., 3) mm, body_rpy (..., 3) rad, q (..., 6, 3) rad. Notebook 07.

    >>> hexapod_feet([0, 0, 100], [0, 0, 0], np.zeros((6, 3)))[1].round(6) + 0.0  # leg 2 stretched along y
    array([  0., 310., 100.])
    """
    xyz, rpy = (_as_array("hexapod_feet", k, v, (..., 3), u, limit) for k, v, u, limit in
                (("body_xyz", body_xyz, "mm", math.inf), ("body_rpy", body_rpy, "rad", _MAX)))
    q = _check_q(q, _check_table(table, "hexapod_feet"), "hexapod_feet", lead=(..., 6))
    _batch("hexapod_feet", body_xyz=(xyz, 1), body_rpy=(rpy, 1), q=(q, 2))
    W = body_pose(xyz, rpy)[..., None, :, :] @ hexapod_mounts()   # (..., 6, 4, 4): each frame 0 in world
    return np.einsum("...ij,...j->...i", W[..., :3, :3], fk(q, table)) + W[..., :3, 3]

def tripod_gait(*, step_length=STEP["step_length"], step_height=STEP["step_height"], period=STEP["period"],
                cycles=2, rate_hz=100.0, center=STANCE_FOOT, table=LEG):
    """A tripod gait: legs 1-3-5 swing while 2-4-6 stand, then the reverse; the body walks level along x, hips
    -center[2] high, at step_length / (period / 2); each leg: ``step_path`` in its frame 0 (heading x), ``ik``. Nb 07.

    >>> g = tripod_gait(cycles=1)
    >>> g.q.shape, int(g.stance.sum(axis=1).min()), g.speed
    ((101, 6, 3), 3, 120.0)
    """
    _check_table(table, "tripod_gait", closed_form=True)
    period = _real("tripod_gait", "period (s)", period, 1e-3)
    rate_hz = _real("tripod_gait", "rate_hz (1/s)", rate_hz, 0, open_lo=True)
    cycles = _real("tripod_gait", "cycles", cycles, 1, integer=True)
    samples = int(math.floor(cycles * period * rate_hz + 1e-9)) + 1
    if period * rate_hz < 4 or cycles * period > _MAX or samples > _MAX_SAMPLES:
        raise ValueError(f"tripod_gait: rate_hz = {rate_hz:g} gives {period * rate_hz:.3g} samples per {period:.3g} s "
                         f"cycle, {samples} in {cycles * period:g} s; need >= 4 per cycle (rate_hz >= "
                         f"{4 / period:.3g}), at most {_MAX_SAMPLES} samples and {_MAX:g} s")
    step_length = _real("tripod_gait", "step_length (mm)", step_length, 0, open_lo=True)
    step_height = _real("tripod_gait", "step_height (mm)", step_height, 0)
    center, mounts = _as_array("tripod_gait", "center", center, (3,), "mm"), hexapod_mounts()
    duty = 0.5                                           # a tripod gait: each tripod stands half the cycle
    t, speed = np.arange(samples) / rate_hz, step_length / (duty * period)
    body_xyz = np.stack([speed * t, 0 * t, 0 * t - center[2]], axis=-1)
    body_rpy = np.zeros_like(body_xyz)
    p0, stance = np.empty((len(t), 6, 3)), np.empty((len(t), 6), bool)
    for leg in range(6):
        heading = -HEXAPOD_HIPS[leg][2]                      # the body's x_b, seen in this leg's frame 0
        phase = 0.0 if leg + 1 in HEXAPOD_TRIPODS[0] else 0.5
        p0[:, leg] = step_path(t, center=center, step_length=step_length, step_height=step_height,
                               period=period, duty=duty, heading=heading, phase=phase)[0]
        stance[:, leg] = ~_gait_phase(t, period, duty, phase)[0]

    def at(idx):
        return f"in leg {idx[1] + 1} ({HEXAPOD_LEG_NAMES[idx[1]]}) at t = {t[idx[0]]:.3f} s"

    _check_reach(p0, table, "tripod_gait", lambda idx: f"the foot target {at(idx)}")
    q = ik(p0, table)
    _check_limits(q, "tripod_gait", at)
    feet = hexapod_feet(body_xyz, body_rpy, q, table)
    t, body_xyz, body_rpy, q, feet, stance, mounts = map(_frozen, (t, body_xyz, body_rpy, q, feet, stance, mounts))
    return TripodGait(t=t, body_xyz=body_xyz, body_rpy=body_rpy, q=q, feet=feet, stance=stance, mounts=mounts,
                      period=period, step_length=step_length, step_height=step_height, speed=speed)

_TRIPOD_RGBA = ((0.00, 0.45, 0.74, 1.0), (0.85, 0.33, 0.10, 1.0))   # trails: tripod 1-3-5 blue, 2-4-6 orange

def add_hexapod(vis, gait):
    """Draw a ``TripodGait``'s hexapod at its first sample; returns "hexapod/body" (a grey HEXAPOD_BODY_MM box), its
    legs "hexapod/body/leg1..6" (``add_leg``), "hexapod/ground" (z = 0) and the feet's world paths
    "hexapod/trail1..6" (tripod 1-3-5 blue, 2-4-6 orange). Notebook 07.

    >>> add_hexapod(None, tripod_gait(cycles=1))
    Traceback (most recent call last):
    hexleg_utils._WrongType: add_hexapod: vis must be a meshcat.Visualizer; got None (NoneType)
    """
    _check_vis("add_hexapod", vis)
    if not isinstance(gait, TripodGait) or len(_as_array("add_hexapod", "gait.t", gait.t, ("T",), "s")) < 2:
        raise (ValueError if isinstance(gait, TripodGait) else _WrongType)(
            f"add_hexapod: gait must be a TripodGait (from tripod_gait) of T >= 2 samples, got {_given(gait)}")
    mg = _meshcat().geometry
    half = float(np.abs(gait.body_xyz[:, 0]).max()) + 600.0         # mm: the walk, then the legs' span and more
    add_ground(vis, z_mm=0.0, size_mm=(2 * half, 800.0), name="hexapod/ground")
    body = "hexapod/body"
    vis[body].set_transform(_to_m(body_pose(gait.body_xyz[0], gait.body_rpy[0])))
    vis[body]["box"].set_object(mg.Box(_to_m(HEXAPOD_BODY_MM)), _material((0.55, 0.57, 0.60, 1.0)))
    for i in range(1, len(gait.mounts) + 1):
        add_leg(vis, f"{body}/leg{i}", mount=gait.mounts[i - 1], q=gait.q[0, i - 1])
        add_path(vis, gait.feet[:, i - 1], name=f"hexapod/trail{i}",
                 rgba=_TRIPOD_RGBA[0 if i in HEXAPOD_TRIPODS[0] else 1])
    return body
