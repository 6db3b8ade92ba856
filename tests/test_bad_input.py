"""Bad input gets a clear error, never a silent wrong answer: every public function of the helper (issue 15).

A careless student's inputs, one parameter at a time: a wrong type gets a TypeError; a wrong shape, a
non-finite or an out-of-range value a ValueError. Each message starts with the function's name and names the
parameter, what was given and what is allowed (asserted on words, not whole sentences), never numpy's own
text. Then the issue's reproducers, the solvers at a singularity, the size bounds that refuse a run before it
allocates gigabytes, and seeded randomised properties: ik inverts fk on random legs, nothing finite turns
into NaN or inf, and junk in any parameter of any function gets one of these errors.
"""

import dataclasses
import inspect
import math
import os
import pathlib
import re
import time
import types
import warnings

import numpy as np
import pytest
import sympy as sp
from matplotlib.figure import Figure

import hexleg_utils as hu

STRAIGHT, FOLDED = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, math.pi])   # rad: the knee's singularities
Q = hu.ik(hu.STANCE_FOOT)                                                         # rad: a regular pose
NUMPY_TEXT = ("could not convert", "setting an array element", "shape mismatch", "could not be broadcast",
              "has no attribute", "unhashable type", "not subscriptable", "truth value of an array")
# the dynamics section (notebook 08) checks its input with the same helpers, tested in tests/test_dynamics.py
OWNED_ELSEWHERE = {"symbolic_dynamics", "dynamics", "servo_limits"}
CAST_WARNINGS = (RuntimeWarning, np.exceptions.ComplexWarning)   # overflow, invalid value, complex -> real


class RecordingWindow:
    """Stands in for meshcat's ViewerWindow: no server, the commands are dropped, the scene is an empty page."""

    def send(self, command):
        pass

    def get_scene(self):
        return "<!DOCTYPE html><html></html>"


@pytest.fixture(scope="module")
def ctx():
    """What the calls need besides the bad value: a Visualizer without a server, a 3D axes, a gait."""
    hu._meshcat()
    import meshcat
    return types.SimpleNamespace(vis=meshcat.Visualizer(window=RecordingWindow()),
                                 ax=Figure().add_subplot(projection="3d"), gait=hu.tripod_gait(cycles=1))


def case(fn, kind, call, *words):
    return pytest.param(fn, kind, call, words, id=f"{fn}-{words[0]}-{kind.__name__}")


T = TypeError
V = ValueError
M = sp.Matrix([[sp.Symbol("q1", real=True), 0]])
NO_CLOSED_FORM = hu.DHTable(a=(50, 0, 100), alpha=(-math.pi / 2, 0, 0))        # a2 = 0: ik would divide by 0
v10 = lambda s: np.array([0.0, 10.0, 0.0])                                      # noqa: E731 (mm/s)

CASES = [
    case("DHTable", T, lambda c: hu.DHTable(a="505", alpha=(0, 0, 0)), "a must be real numbers", "'505'"),
    case("DHTable", T, lambda c: hu.DHTable(a=(50, 1j, 100), alpha=(0, 0, 0)), "a must be real numbers", "1j"),
    case("DHTable", T, lambda c: hu.DHTable(a=None, alpha=(0, 0, 0)), "a must be real numbers", "None"),
    case("DHTable", T, lambda c: hu.DHTable(a=(50, True, 100), alpha=(0, 0, 0)), "a must be real numbers", "True"),
    case("DHTable", V, lambda c: hu.DHTable(a=[[50, 100, 100]], alpha=(0, 0, 0)), "a must have shape (n,)", "(1, 3)"),
    case("DHTable", V, lambda c: hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0), d=(0, np.nan, 0)),
         "d must be finite", "nan"),
    case("DHTable", V, lambda c: hu.DHTable(a=(5e6, 100, 100), alpha=(0, 0, 0)), "|a| <= 1e+06", "row 1", "5000000.0"),
    case("DHTable", V, lambda c: hu.DHTable(a=(50, 100, 100), alpha=(4, 0, 0)), "[-pi, pi]", "row 1 has alpha = 4.0"),
    case("DHTable", V, lambda c: hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0), offset=(0, np.inf, 0)),
         "offset must be finite", "row 2 has offset = inf"),
    case("DHTable", V, lambda c: hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0), convention="Craig"),
         "convention must be one of 'standard', 'modified'", "'Craig'"),
    case("DHTable", T, lambda c: hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0), convention=None),
         "convention must be one of", "None"),
    case("DHTable", V, lambda c: hu.DHTable(a=(0, 50), alpha=(0, 0), convention="modified", tool=(1, 2, 3)),
         "tool (a_n mm, alpha_n rad) must have shape (2,)", "(3,)"),
    case("DHTable", V, lambda c: hu.DHTable(a=(0, 50), alpha=(0, 0), convention="modified", tool=(100, 4)),
         "tool alpha_n (rad) must be finite", "4.0"),
    case("DHTable", V, lambda c: hu.DHTable(a=[1] * 101, alpha=[0] * 101), "at most 100", "101"),
    case("use_leg", V, lambda c: hu.use_leg({"a": (50,), "alpha": (0,), "twist": 1}), "use_leg: table's keys", "'twist'"),
    case("exact_angle", T, lambda c: hu.exact_angle("0.5"), "angle (rad) must be", "'0.5'"),
    case("exact_angle", T, lambda c: hu.exact_angle(1j), "angle (rad) must be", "1j"),
    case("exact_angle", T, lambda c: hu.exact_angle(sp.I), "angle (rad) must be", "ImaginaryUnit"),
    case("exact_angle", V, lambda c: hu.exact_angle(math.inf), "angle (rad) must be a sympy expression or finite",
         "got inf"),
    case("exact_angle", V, lambda c: hu.exact_angle(1e7), "at most 1e+06", "10000000.0"),
    case("dh_transform", T, lambda c: hu.dh_transform("theta", 0, 50, 0), "theta (rad) must be", "'theta'"),
    case("dh_transform", T, lambda c: hu.dh_transform(0, [1, 2], 50, 0), "d (mm) must be", "[1, 2]"),
    case("dh_transform", T, lambda c: hu.dh_transform(0, 0, sp.zoo, 0), "a (mm) must be", "zoo"),
    case("dh_transform", V, lambda c: hu.dh_transform(0, 0, 50, math.nan), "alpha (rad) must be", "nan"),
    case("trig_simplify", T, lambda c: hu.trig_simplify("sin(x)**2"), "expr must be a sympy expression", "'sin"),
    case("trig_simplify", T, lambda c: hu.trig_simplify(None), "expr must be a sympy expression", "None"),
    case("dh_symbols", T, lambda c: hu.dh_symbols("3"), "n (joints) must be an integer", "'3'"),
    case("dh_symbols", T, lambda c: hu.dh_symbols(2.5), "n (joints) must be an integer", "2.5"),
    case("dh_symbols", V, lambda c: hu.dh_symbols(0), "n (joints) must be an integer and >= 1", "got 0"),
    case("dh_symbols", V, lambda c: hu.dh_symbols(10**9), "at most 100", "1000000000"),
    case("symbolic_transforms", T, lambda c: hu.symbolic_transforms([50, 100, 100]), "table must be a DHTable",
         "[50, 100, 100]"),
    case("symbolic_jacobian", T, lambda c: hu.symbolic_jacobian("LEG"), "table must be a DHTable", "'LEG'"),
    case("latex_code", T, lambda c: hu.latex_code(np.eye(2), "M"), "matrix must be a sympy Matrix", "ndarray"),
    case("latex_code", T, lambda c: hu.latex_code(M, 5), "name a str", "5 (int)"),
    case("latex_code", V, lambda c: hu.latex_code(sp.Matrix([[sp.nan]]), "M"), "matrix must be finite", "nan"),
    case("numpy_code", V, lambda c: hu.numpy_code(M, "jacobian leg"), "name must be a valid identifier",
         "'jacobian leg'"),
    case("numpy_code", V, lambda c: hu.numpy_code(sp.Matrix([[sp.oo]]), "f"), "matrix must be finite", "oo"),
    case("numpy_code", T, lambda c: hu.numpy_code(M, "f", table=(50, 100, 100)), "table must be a DHTable", "tuple"),
    case("matlab_code", T, lambda c: hu.matlab_code([[1, 0]], "M"), "matrix must be a sympy Matrix", "list"),
    case("matlab_code", V, lambda c: hu.matlab_code(M, "1M"), "name must be a valid identifier", "'1M'"),
    case("table_lengths", T, lambda c: hu.table_lengths(None), "table must be a DHTable", "None"),
]
for fn in ("frames", "fk", "jacobian"):
    CASES += [
        case(fn, T, lambda c, fn=fn: getattr(hu, fn)(["0", 0, 0]), "q must be real numbers (rad)", "['0', 0, 0]"),
        case(fn, T, lambda c, fn=fn: getattr(hu, fn)([0, 1j, 0]), "q must be real numbers (rad)", "1j"),
        case(fn, V, lambda c, fn=fn: getattr(hu, fn)([0, 0]), "q must have shape (..., 3)", "(2,)"),
        case(fn, V, lambda c, fn=fn: getattr(hu, fn)([0, np.inf, 0]), "q must be finite (rad)", "q[1] = inf"),
        case(fn, V, lambda c, fn=fn: getattr(hu, fn)([0, 1e308, 1e308]), "|q| <= 1e+06", "q[1] = 1e+308"),
        case(fn, T, lambda c, fn=fn: getattr(hu, fn)([0, 0, 0], "LEG"), "table must be a DHTable", "'LEG'"),
    ]
CASES += [
    case("reach_range", V, lambda c: hu.reach_range(hu.DHTable(a=(50, 100, 100), alpha=(0, 0, 0))),
         "the closed form needs the seed's geometry", "alpha1 = -pi/2 or pi/2"),
    case("reach_range", V, lambda c: hu.reach_range(NO_CLOSED_FORM), "a2 != 0, a3 != 0", "a=(50.0, 0.0, 100.0)"),
    case("ik", T, lambda c: hu.ik("150, 0, -100"), "p must be real numbers (mm)", "'150, 0, -100'"),
    case("ik", V, lambda c: hu.ik([150, 0]), "p must have shape (..., 3)", "(2,)"),
    case("ik", V, lambda c: hu.ik([150, np.nan, -100]), "p must be finite (mm)", "p[1] = nan"),
    case("ik", V, lambda c: hu.ik([400, 0, 0]), "out of reach", "reaches 0 to 200 mm"),
    case("ik", T, lambda c: hu.ik([150, 0, -100], knee=1), "knee must be one of 'up', 'down'", "1 (int)"),
    case("ik", V, lambda c: hu.ik([150, 0, -100], knee="sideways"), "knee must be one of", "'sideways'"),
    case("ik", V, lambda c: hu.ik([150, 0, 0], NO_CLOSED_FORM), "a2 != 0, a3 != 0", "divides by a2 a3", "numerically"),
    case("draw_leg", T, lambda c: hu.draw_leg(None, Q), "ax must be a 3D matplotlib Axes", "None"),
    case("draw_leg", V, lambda c: hu.draw_leg(c.ax, np.zeros((2, 3))), "q must have shape (3,)", "(2, 3)"),
    case("draw_leg", T, lambda c: hu.draw_leg(c.ax, Q, triad_mm="30"), "triad_mm (mm) must be finite and > 0",
         "'30'"),
    case("draw_leg", V, lambda c: hu.draw_leg(c.ax, Q, triad_mm=-5.0), "triad_mm (mm) must be finite and > 0",
         "-5.0"),
    case("leg_axes", T, lambda c: hu.leg_axes(Figure().add_subplot(), hu.LEG), "ax must be a 3D matplotlib Axes",
         "Axes"),
    case("leg_axes", T, lambda c: hu.leg_axes(c.ax, "LEG"), "table must be a DHTable", "'LEG'"),
    case("zoom_leg_axes", T, lambda c: hu.zoom_leg_axes("ax", [[0, 0, 0]]), "ax must be a 3D matplotlib Axes",
         "'ax'"),
    case("zoom_leg_axes", V, lambda c: hu.zoom_leg_axes(c.ax, np.zeros((0, 3))), "points_mm must hold at least one",
         "(0, 3)"),
    case("zoom_leg_axes", V, lambda c: hu.zoom_leg_axes(c.ax, [[0, 0, 1e300]]), "points_mm must be finite (mm)",
         "|points_mm| <= 1e+06"),
    case("zoom_leg_axes", V, lambda c: hu.zoom_leg_axes(c.ax, [[0, 0, 0]], margin_mm=0), "margin_mm (mm) must be",
         "> 0"),
    case("link_solids", T, lambda c: hu.link_solids({"a": (50, 100, 100)}), "table must be a DHTable", "dict"),
    case("pinocchio_model", T, lambda c: hu.pinocchio_model("LEG"), "table must be a DHTable", "'LEG'"),
    case("dls_damping", V, lambda c: hu.dls_damping([0, 0]), "q must have shape (..., 3)", "(2,)"),
    case("dls_damping", V, lambda c: hu.dls_damping(Q, table=hu.DHTable(a=(50, 100), alpha=(0, 0))),
         "table must be a 3-joint DHTable", "2 joints"),
    case("joint_rates", T, lambda c: hu.joint_rates(Q, [0, 0, -10], solver=None), "solver must be one of", "None"),
    case("joint_rates", V, lambda c: hu.joint_rates(Q, [0, 0, -10], solver="pinv"), "solver must be one of 'jv'",
         "'pinv'"),
    case("joint_rates", T, lambda c: hu.joint_rates(Q, [0, 0, "-10"]), "v must be real numbers (mm/s)", "'-10'"),
    case("joint_rates", V, lambda c: hu.joint_rates(Q, [0, 0]), "v must have shape (..., 3)", "(2,)"),
    case("joint_rates", V, lambda c: hu.joint_rates(Q, [0, 0, 1e7]), "v must be finite (mm/s) and |v| <= 1e+06",
         "v[2] = 10000000.0"),
    case("joint_rates", V, lambda c: hu.joint_rates(np.zeros((2, 3)), np.zeros((3, 3))), "q (2, 3) and v (3, 3)",
         "must broadcast"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(np.zeros((2, 3)), v10, [0, 1]), "q0 must have shape (3,)",
         "(2, 3)"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(Q, v10, [0, 2e6]), "t must be finite (s) and |t| <= 1e+06",
         "t[1] = 2000000.0"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(Q, v10, [0, 1, 1]), "t must be strictly increasing",
         "t[1] = 1.0 s"),
    case("resolved_rate", T, lambda c: hu.resolved_rate(Q, [0, 10, 0], [0, 1]), "foot_velocity must be a callable",
         "list"),
    case("resolved_rate", T, lambda c: hu.resolved_rate(Q, v10, [0, 1], foot_path="path"),
         "foot_path must be a callable", "'path'"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(Q, lambda s: [0, 0, 1e9], [0, 1]),
         "foot_velocity(t) must be finite (mm/s)", "1000000000.0"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(Q, v10, [0, 1], gain=1e7), "gain (1/s) must be finite",
         "at most 1e+06"),
    case("resolved_rate", V, lambda c: hu.resolved_rate(Q, v10, [0, 1], integrator="rk45"),
         "integrator must be one of 'euler', 'rk4'", "'rk45'"),
    case("step_path", T, lambda c: hu.step_path("1"), "t must be real numbers (s)", "'1'"),
    case("step_path", V, lambda c: hu.step_path([0.0, np.inf]), "t must be finite (s)", "t[1] = inf"),
    case("step_path", V, lambda c: hu.step_path(0.3, center=[150, 0]), "center must have shape (3,)", "(2,)"),
    case("step_path", T, lambda c: hu.step_path(0.3, step_length="60"), "step_length (mm) must be finite and >= 0",
         "'60'"),
    case("step_path", V, lambda c: hu.step_path(0.3, period=1e-310), "period (s) must be finite and >= 0.001",
         "1e-310"),
    case("step_path", V, lambda c: hu.step_path(0.3, duty=1.0), "duty (the stance fraction of the period)",
         "at most 0.999"),
    case("step_path", V, lambda c: hu.step_path(0.3, heading=np.nan), "heading (rad) must be finite", "nan"),
    case("step_path", T, lambda c: hu.step_path(0.3, phase=None), "phase must be finite", "None"),
    case("leg_step", V, lambda c: hu.leg_step(dt=0), "dt (s) must be finite and > 0", "got 0"),
    case("leg_step", T, lambda c: hu.leg_step(periods="2"), "periods must be finite and > 0", "'2'"),
    case("leg_step", V, lambda c: hu.leg_step(dt=2.0), "must be at most 1e+06 s and hold 1 to 99999 steps",
         "dt = 2 s"),
    case("start_viewer", T, lambda c: hu.start_viewer("30"), "timeout_s (s) must be finite and > 0", "'30'"),
    case("start_viewer", V, lambda c: hu.start_viewer(0), "timeout_s (s) must be finite and > 0", "got 0"),
    case("stop_viewer", T, lambda c: hu.stop_viewer(c.vis), "vis was not made by start_viewer", "Visualizer"),
    case("leg_solid_poses", T, lambda c: hu.leg_solid_poses("LEG"), "table must be a DHTable", "'LEG'"),
    case("leg_solid_poses", V, lambda c: hu.leg_solid_poses(hu.DHTable(
        a=(0, 50, 100), alpha=(0, -math.pi / 2, 0), convention="modified", tool=(100, 0))),
        "solids hang in standard (Spong) frames", "'modified'"),
    case("add_leg", T, lambda c: hu.add_leg(None), "vis must be a meshcat.Visualizer", "None"),
    case("add_leg", T, lambda c: hu.add_leg(c.vis, name=5), "name a non-empty str", "5 (int)"),
    case("add_leg", V, lambda c: hu.add_leg(c.vis, mount=np.eye(3)), "mount must have shape (4, 4)", "(3, 3)"),
    case("add_leg", V, lambda c: hu.add_leg(c.vis, q=[0, 0]), "q must have shape (3,)", "(2,)"),
    case("add_ground", V, lambda c: hu.add_ground(c.vis, size_mm=(600, 0)), "size_mm must be finite (mm)",
         "in [0.001, 1e+06]", "size_mm[1] = 0.0"),
    case("add_ground", T, lambda c: hu.add_ground(c.vis, size_mm="big"), "size_mm must be real numbers", "'big'"),
    case("add_ground", V, lambda c: hu.add_ground(c.vis, z_mm=np.inf), "z_mm (mm) must be finite", "inf"),
    case("add_path", V, lambda c: hu.add_path(c.vis, [[150, 0, -100]]), "points_mm must hold T >= 2 points",
         "(1, 3)"),
    case("add_path", V, lambda c: hu.add_path(c.vis, np.zeros((5, 2))), "points_mm must have shape (T, 3)", "(5, 2)"),
    case("add_path", V, lambda c: hu.add_path(c.vis, [[0, 0, 0], [0, 0, 1e300]]), "|points_mm| <= 1e+06",
         "points_mm[1, 2] = 1e+300"),
    case("add_path", T, lambda c: hu.add_path(None, [[0, 0, 0], [1, 0, 0]]), "vis must be a meshcat.Visualizer",
         "None"),
    case("frame_camera", V, lambda c: hu.frame_camera(c.vis, [0, 0], [1, 0, 0]), "target_mm must have shape (3,)",
         "(2,)"),
    case("frame_camera", V, lambda c: hu.frame_camera(c.vis, [0, 0, 0], [1e300, 0, 0]), "|eye_mm| <= 1e+06",
         "eye_mm[0] = 1e+300"),
    case("frame_camera", V, lambda c: hu.frame_camera(c.vis, [1, 2, 3], [1, 2, 3]), "must differ", "[1.0, 2.0, 3.0]"),
    case("frame_camera", V, lambda c: hu.frame_camera(c.vis, [0, 0, 0], [1, 0, 0], zoom=0),
         "zoom must be finite and > 0", "got 0"),
    case("animate", T, lambda c: hu.animate(c.vis, [np.zeros((4, 3))], fps=10), "legs and poses must be dicts",
         "list"),
    case("animate", T, lambda c: hu.animate(c.vis, {"leg": np.zeros((4, 3))}, fps="10"),
         "fps (samples per second) must be finite and > 0", "'10'"),
    case("animate", V, lambda c: hu.animate(c.vis, {"leg": np.full((4, 3), np.nan)}, fps=10),
         "legs['leg'] must be finite (rad)", "nan"),
    case("animate", V, lambda c: hu.animate(c.vis, {"leg": np.zeros(3)}, fps=10), "legs['leg'] must have shape (T, 3)",
         "(3,)"),
    case("animate", V, lambda c: hu.animate(c.vis, {"a": np.zeros((4, 3)), "b": np.zeros((5, 3))}, fps=10),
         "same number of samples T", "[4, 5]"),
    case("export_html", T, lambda c: hu.export_html(c.vis, 5), "path must be a str or os.PathLike", "5 (int)"),
    case("export_html", T, lambda c: hu.export_html("vis", "x.html"), "vis must be a meshcat.Visualizer", "'vis'"),
    case("body_pose", T, lambda c: hu.body_pose("origin", [0, 0, 0]), "xyz must be real numbers (mm)", "'origin'"),
    case("body_pose", V, lambda c: hu.body_pose([0, 0, 0], [0, 0]), "rpy must have shape (..., 3)", "(2,)"),
    case("body_pose", V, lambda c: hu.body_pose([0, 0, np.nan], [0, 0, 0]), "xyz must be finite (mm)", "nan"),
    case("body_pose", V, lambda c: hu.body_pose(np.zeros((2, 3)), np.zeros((3, 3))), "xyz (2, 3) and rpy (3, 3)",
         "must broadcast"),
    case("hexapod_feet", V, lambda c: hu.hexapod_feet([0, 0, 100], [0, 0, 0], np.zeros((6, 2))),
         "q must have shape (..., 6, 3)", "(6, 2)"),
    case("hexapod_feet", V, lambda c: hu.hexapod_feet(np.zeros((2, 3)), np.zeros(3), np.zeros((3, 6, 3))),
         "body_xyz (2, 3)", "q (3, 6, 3) must broadcast"),
    case("hexapod_feet", T, lambda c: hu.hexapod_feet([0, 0, 100], [0, 0, 0], np.zeros((6, 3)), table="LEG"),
         "table must be a DHTable", "'LEG'"),
    case("tripod_gait", T, lambda c: hu.tripod_gait(cycles=True), "cycles must be an integer", "True"),
    case("tripod_gait", T, lambda c: hu.tripod_gait(step_length="long"), "step_length (mm) must be finite", "'long'"),
    case("tripod_gait", V, lambda c: hu.tripod_gait(period=1e-310), "period (s) must be finite and >= 0.001",
         "1e-310"),
    case("tripod_gait", V, lambda c: hu.tripod_gait(center=(150, 0, np.nan)), "center must be finite (mm)", "nan"),
    case("tripod_gait", V, lambda c: hu.tripod_gait(table=NO_CLOSED_FORM), "a2 != 0, a3 != 0", "closed form"),
    case("add_hexapod", T, lambda c: hu.add_hexapod(c.vis, {"t": [0, 1]}), "gait must be a TripodGait", "dict"),
    case("add_hexapod", T, lambda c: hu.add_hexapod(None, c.gait), "vis must be a meshcat.Visualizer", "None"),
    case("add_hexapod", V, lambda c: hu.add_hexapod(c.vis, dataclasses.replace(c.gait, t=[0.0, np.nan])),
         "gait.t must be finite (s)", "nan"),
]


@pytest.mark.parametrize("fn, kind, call, words", CASES)
def test_bad_input_gets_our_error_naming_the_function_the_parameter_what_was_given_and_what_is_allowed(
        ctx, fn, kind, call, words):
    with warnings.catch_warnings():
        for warning in CAST_WARNINGS:               # e.g. ComplexWarning: complex input is refused, not cast
            warnings.simplefilter("error", warning)
        with pytest.raises(kind) as info:
            call(ctx)
    if kind is ValueError:
        assert not isinstance(info.value, TypeError), "a wrong value, not a wrong type"
    message = str(info.value)
    assert message.startswith(f"{fn}:") or (fn == "DHTable" and message.startswith("DHTable.")), message
    for word in words:
        assert word in message, f"{word!r} not in {message!r}"
    assert not any(text in message for text in NUMPY_TEXT), message


def test_every_public_function_has_bad_input_cases_here():
    functions = {name for name in hu.__all__ if callable(getattr(hu, name))} - OWNED_ELSEWHERE
    records = {"LinkSolid", "TripodGait"}        # records of computed values: checked where they are used
    no_parameters = {"hexapod_mounts"}
    always_an_answer = {"viewer_running"}        # any object: True only for a live start_viewer server
    checked = functions - records - no_parameters - always_an_answer
    assert checked == {p.values[0] for p in CASES} == set(VALID)
    assert all(hu.viewer_running(junk) is False for junk in JUNK)


def test_a_wrong_table_type_gets_a_type_error_in_every_function_that_takes_one(ctx):
    takes_table = {name for name in VALID if "table" in inspect.signature(getattr(hu, name)).parameters}
    everyone = {name for name in hu.__all__ if callable(getattr(hu, name)) and name not in OWNED_ELSEWHERE
                and "table" in inspect.signature(getattr(hu, name)).parameters}
    assert takes_table == everyone
    for name in sorted(takes_table):
        rule = r"table must be a (3-joint )?DHTable \(such as hu.LEG\); got 'LEG' \(str\)"
        with pytest.raises(TypeError, match=rf"^{name}: {rule}"):
            getattr(hu, name)(**{**VALID[name](ctx), "table": "LEG"})   # fk([0, 0, 0], "LEG") and the like


# ------------------------------------------------------------------ the issue's reproducers

def test_pinv6_reports_the_singular_straight_and_folded_knee_as_jv_does():
    # J^T J of the 6 x 3 J stays invertible there (J_omega's rows), so the seed's pinv6 used to return zero
    # rates and resolved_rate ended 10 mm short of the commanded foot; the singularity is J_v's, what moves the foot
    for q in (STRAIGHT, FOLDED):
        J = hu.jacobian(q)
        assert np.linalg.matrix_rank(J.T @ J) == 3 and np.linalg.matrix_rank(J[:3]) == 2
        for solver in ("jv", "pinv6"):
            with pytest.raises(ValueError, match=rf"^joint_rates: the Jacobian is singular .*\(solver '{solver}'\)"):
                hu.joint_rates(q, [-10.0, 0.0, 0.0], solver=solver)
            with pytest.raises(ValueError, match=r"^resolved_rate: at t = 0 s, joint_rates: the Jacobian is singular"):
                hu.resolved_rate(q, lambda s: np.array([-10.0, 0.0, 0.0]), np.linspace(0.0, 1.0, 11), solver=solver)


@pytest.mark.parametrize("q", [STRAIGHT, FOLDED], ids=["straight knee", "folded knee"])
def test_dls_at_a_singularity_returns_the_damped_least_squares_rates_and_drops_the_unreachable_direction(
        q, rng_seed):
    # There w = |det J_v| = 0 (to rounding), so lam is its full 10 mm, and dls returns exactly
    # (J_v^T J_v + lam^2 I)^-1 J_v^T v. With J_v = U S V^T the foot then moves at U diag(s^2 / (s^2 + lam^2)) U^T v:
    # each direction's share of v, nothing along the direction J_v lacks (s = 0), and |q_dot| <= |v| / (2 lam).
    Jv, lam = hu.jacobian(q)[:3], float(hu.dls_damping(q))
    assert lam == pytest.approx(10.0, rel=1e-12)
    U, s, _ = np.linalg.svd(Jv)
    assert s[-1] <= 1e-15 * s[0]
    for v in np.random.default_rng(rng_seed).uniform(-100.0, 100.0, (5, 3)):
        rates = hu.joint_rates(q, v, solver="dls")
        # the push-through form J_v^T (J_v J_v^T + lam^2 I)^-1 v is an independent solve; its matrix has eigenvalues
        # in [lam^2, |J_v|^2 + lam^2] = [100, 6.3e4], cond < 700, so both agree to ~1e-13 relative (1e-11 allowed)
        np.testing.assert_allclose(rates, Jv.T @ np.linalg.solve(Jv @ Jv.T + lam ** 2 * np.eye(3), v),
                                   rtol=1e-11, atol=1e-11 * np.linalg.norm(v) / lam)
        np.testing.assert_allclose(Jv @ rates, U @ (s ** 2 / (s ** 2 + lam ** 2) * (U.T @ v)),
                                   rtol=0, atol=1e-11 * np.linalg.norm(v))
        assert abs(U[:, -1] @ (Jv @ rates)) <= 1e-11 * np.linalg.norm(v)
        assert np.linalg.norm(rates) <= np.linalg.norm(v) / (2 * lam) * (1 + 1e-12)


@pytest.mark.parametrize("a", [(50, 0, 100), (50, 100, 0), (50, 0, 0)], ids=["a2=0", "a3=0", "a2=a3=0"])
def test_ik_refuses_a_zero_link_length_instead_of_returning_nan(a):
    table = hu.DHTable(a=a, alpha=(-math.pi / 2, 0, 0))           # DHTable accepts it: a = 0 is a valid DH row
    with pytest.raises(ValueError, match=r"^ik: the closed form needs the seed's geometry: a2 != 0, a3 != 0 \(it divides by a2 a3\)"):
        hu.ik([150, 0, 0], table)
    assert np.all(np.isfinite(hu.fk([0.0, 0.5, 0.5], table)))    # the forward chain has no such limit


def test_public_constants_are_read_only_and_stance_foot_cannot_be_moved():
    before = hu.step_path(0.0)[0]
    with pytest.raises(ValueError, match="read-only"):
        hu.STANCE_FOOT -= [0, 0, 20]                               # the issue's reproducer: moved every later step
    with pytest.raises(ValueError, match="read-only"):
        hu.JOINT_LIMITS[2, 1] = 4.0
    np.testing.assert_array_equal(hu.step_path(0.0)[0], before)
    for name in (n for n in hu.__all__ if not callable(getattr(hu, n))):
        value = getattr(hu, name)
        if isinstance(value, np.ndarray):
            with pytest.raises(ValueError):
                value.setflags(write=True)                          # not even on purpose: its memory is bytes
        elif isinstance(value, types.MappingProxyType):
            with pytest.raises(TypeError):
                value["period"] = 2.0
            hash(tuple(value.items()))
        else:
            hash(value)   # floats, tuples of numbers and frozen records: immutable all the way down
    T = hu.symbolic_transforms()
    T[0][0, 0] = 0                                                  # a student's edit of the returned matrix ...
    assert hu.symbolic_transforms()[0][0, 0] == sp.cos(hu.dh_symbols(1)[0][0])   # ... leaves the cache intact


def test_strings_are_never_evaluated(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    payload = "__import__('pathlib').Path('evaluated').touch()"   # sympify would run it (the issue: it made a file)
    for call in (lambda: hu.dh_transform(payload, 0, 50, 0), lambda: hu.dh_transform(0, 0, 50, payload),
                 lambda: hu.trig_simplify(payload), lambda: hu.exact_angle(payload)):
        with pytest.raises(TypeError, match="must be a sympy expression or finite"):
            call()
    assert not (tmp_path / "evaluated").exists()


def test_the_issues_obscure_errors_are_now_clear():
    with pytest.raises(TypeError, match=r"^fk: table must be a DHTable .*'LEG'"):
        hu.fk([0, 0, 0], "LEG")
    with pytest.raises(ValueError, match=r"^leg_step: dt \(s\) must be finite and > 0"):
        hu.leg_step(dt=0)                                           # the issue saw a ZeroDivisionError
    with pytest.raises(ValueError, match=r"^exact_angle: angle \(rad\) must be .*finite.*; got inf"):
        hu.exact_angle(math.inf)                                    # was an OverflowError
    with pytest.raises(TypeError, match=r"^DHTable: a must be real numbers \(mm\); got '505'"):
        hu.DHTable(a="505", alpha=(0, 0, 0))                        # was read digit by digit: a = (5, 0, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("error", np.exceptions.ComplexWarning)
        with pytest.raises(TypeError, match=r"^fk: q must be real numbers \(rad\); got \[\(1\+1j\), 0, 0\]"):
            hu.fk([1 + 1j, 0, 0])                                   # was cast with a ComplexWarning, 1j dropped


def test_a_one_sample_gait_is_refused_by_the_viewer_functions(ctx):
    one = dataclasses.replace(ctx.gait, t=ctx.gait.t[:1], q=ctx.gait.q[:1], feet=ctx.gait.feet[:1])
    with pytest.raises(ValueError, match=r"^add_hexapod: gait must be a TripodGait .* of T >= 2 samples"):
        hu.add_hexapod(ctx.vis, one)


def test_finite_input_never_becomes_nan_or_inf_in_the_issues_cases():
    # fk([0, 1e308, 1e308]): tan(q / 2)^2 overflowed (NaN); step_path(period=1e-310): t / period overflowed
    with pytest.raises(ValueError, match=r"^fk: q must be finite \(rad\) and \|q\| <= 1e\+06; got q\[1\] = 1e\+308"):
        hu.fk([0, 1e308, 1e308])
    with pytest.raises(ValueError, match=r"^step_path: period \(s\) must be finite and >= 0.001"):
        hu.step_path(0.3, period=1e-310)
    assert np.all(np.isfinite(hu.fk([0, 1e6, -1e6])))               # the bound itself is fine


@pytest.mark.parametrize("call, words", [
    (lambda c: hu.tripod_gait(rate_hz=1e6), "2000001 in 2 s; need >= 4 per cycle"),    # was 2.9 GB in 11 s
    (lambda c: hu.tripod_gait(rate_hz=1e7), "rate_hz (1/s) must be finite and > 0, at most 1e+06"),   # took 23 GB
    (lambda c: hu.tripod_gait(cycles=10**6), "at most 100000 samples and 1e+06 s"),
    (lambda c: hu.leg_step(dt=1e-7), "hold 1 to 99999 steps of dt = 1e-07 s; got 1e+07 steps"),   # ~30 GB
    (lambda c: hu.leg_step(dt=1e-320), "got inf steps"),                                 # was an OverflowError
    (lambda c: hu.resolved_rate(Q, v10, np.arange(10**5 + 1) * 1e-3), "at most 100000 times; got 100001"),
    (lambda c: hu.animate(c.vis, {"leg": np.zeros((40000, 3))}, fps=100), "at most 100000 keyframes"),
], ids=["gait-1e6-Hz", "gait-1e7-Hz", "gait-1e6-cycles", "leg_step-1e-7-s", "leg_step-1e-320-s",
        "resolved_rate-1e5+1-times", "animate-120000-keyframes"])
def test_a_run_beyond_the_size_bounds_is_refused_before_it_allocates(ctx, call, words):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=re.escape(words)):
        call(ctx)
    assert time.perf_counter() - start < 1.0                        # s: refused up front, not after the work


# ------------------------------------------------------------------ the viewer's start-up

def test_a_server_that_fails_to_start_is_quoted_in_the_error(monkeypatch):
    # meshcat-server with its ports taken printed its reason on stderr, which was discarded
    monkeypatch.setattr(hu, "_VIEWER_SERVER", "import sys\nprint('zmq_url=tcp://127.0.0.1:1', flush=True)\n"
                                              "sys.exit('OSError: ports 7000 to 7099 are all in use')")
    with pytest.raises(RuntimeError, match=r"^start_viewer: meshcat-server exited \(exit code 1\); its last output:\n"
                                           r"OSError: ports 7000 to 7099 are all in use$"):
        hu.start_viewer()


def test_a_server_not_ready_within_the_timeout_is_killed_and_reported(monkeypatch):
    marker = f"hexleg-timeout-test-{os.getpid()}"
    monkeypatch.setattr(hu, "_VIEWER_SERVER", f"import time\nprint('loading', flush=True)\ntime.sleep(60)  # {marker}")
    start = time.monotonic()
    with pytest.raises(RuntimeError, match=r"^start_viewer: meshcat-server was not ready within 0.5 s "
                                           r"\(exit code -9\); its last output:\nloading$"):
        hu.start_viewer(timeout_s=0.5)
    assert time.monotonic() - start < 10.0
    alive = [p for p in pathlib.Path("/proc").glob("[0-9]*") if marker in _cmdline(p)]
    assert alive == [], "the timed-out server was left running"


def _cmdline(proc_dir):
    try:
        return (proc_dir / "cmdline").read_bytes().decode(errors="replace")
    except OSError:
        return ""


# ------------------------------------------------------------------ junk in every parameter

JUNK = [None, "1", b"1", True, 1j, math.nan, math.inf, -math.inf, 1e308, -1e308, -1, 0, [], [[1, 2], [3]],
        object(), {"a": 1}, [1, "x"], np.array([1 + 1j]), np.zeros((2, 7))]
_vel = lambda s: np.array([0.0, 10.0, 0.0])                                        # noqa: E731 (mm/s)
VALID = {   # keywords of a call that works, per public function: junk then replaces one of them at a time
    "DHTable": lambda c: dict(a=(50, 100, 100), alpha=(-math.pi / 2, 0, 0), d=None, offset=None, convention="standard",
                              tool=(0, 0)),
    "use_leg": lambda c: dict(table={"a": (50, 100, 100), "alpha": (-math.pi / 2, 0, 0)}),
    "exact_angle": lambda c: dict(angle=0.5),
    "dh_transform": lambda c: dict(theta=sp.Symbol("theta"), d=0, a=50, alpha=-sp.pi / 2),
    "trig_simplify": lambda c: dict(expr=sp.cos(sp.Symbol("q")) ** 2),
    "dh_symbols": lambda c: dict(n=3),
    "symbolic_transforms": lambda c: dict(table=hu.LEG),
    "symbolic_jacobian": lambda c: dict(table=hu.LEG),
    "latex_code": lambda c: dict(matrix=M, name="M"),
    "numpy_code": lambda c: dict(matrix=M, name="f", table=hu.LEG),
    "matlab_code": lambda c: dict(matrix=M, name="M"),
    "table_lengths": lambda c: dict(table=hu.LEG),
    "frames": lambda c: dict(q=Q, table=hu.LEG),
    "fk": lambda c: dict(q=Q, table=hu.LEG),
    "jacobian": lambda c: dict(q=Q, table=hu.LEG),
    "reach_range": lambda c: dict(table=hu.LEG),
    "ik": lambda c: dict(p=hu.STANCE_FOOT, table=hu.LEG, knee="up"),
    "draw_leg": lambda c: dict(ax=c.ax, q=Q, table=hu.LEG, triad_mm=30.0),        # frames, color: NOT_FUZZED
    "leg_axes": lambda c: dict(ax=c.ax, table=hu.LEG, title=None),
    "zoom_leg_axes": lambda c: dict(ax=c.ax, points_mm=[[0, 0, 0]], margin_mm=40.0),
    "link_solids": lambda c: dict(table=hu.LEG),
    "pinocchio_model": lambda c: dict(table=hu.LEG),
    "dls_damping": lambda c: dict(q=Q, table=hu.LEG),
    "joint_rates": lambda c: dict(q=Q, v=[0, 0, -10.0], solver="jv", table=hu.LEG),
    "resolved_rate": lambda c: dict(q0=Q, foot_velocity=_vel, t=[0.0, 0.1], solver="jv", integrator="rk4",
                                    gain=0.0, foot_path=None, table=hu.LEG),
    "step_path": lambda c: dict(t=0.3, center=hu.STANCE_FOOT, step_length=60.0, step_height=30.0, period=1.0,
                                duty=0.5, heading=math.pi / 2, phase=0.0),
    "leg_step": lambda c: dict(periods=1, dt=0.1, table=hu.LEG),
    "start_viewer": lambda c: dict(timeout_s=30.0),                                 # not called as it is:
    "stop_viewer": lambda c: dict(vis=c.vis),                                       # no server here (NO_BASELINE)
    "leg_solid_poses": lambda c: dict(table=hu.LEG),
    "add_leg": lambda c: dict(vis=c.vis, name="leg", mount=None, q=None, table=hu.LEG),
    "add_ground": lambda c: dict(vis=c.vis, z_mm=-100.0, size_mm=(600, 600), name="ground"),
    "add_path": lambda c: dict(vis=c.vis, points_mm=[[0, 0, 0], [1, 0, 0]], name="path", rgba=(1, 0, 0, 1)),
    "frame_camera": lambda c: dict(vis=c.vis, target_mm=[0, 0, 0], eye_mm=[300, 0, 0], zoom=1.0),
    "animate": lambda c: dict(vis=c.vis, legs={"leg": np.zeros((4, 3))}, fps=10.0, poses=None, play=True,
                              table=hu.LEG),
    "export_html": lambda c: dict(vis=c.vis, path="scene.html"),
    "body_pose": lambda c: dict(xyz=[0, 0, 100], rpy=[0, 0, 0]),
    "hexapod_feet": lambda c: dict(body_xyz=[0, 0, 100], body_rpy=[0, 0, 0], q=np.zeros((6, 3)), table=hu.LEG),
    "tripod_gait": lambda c: dict(step_length=60.0, step_height=30.0, period=1.0, cycles=1, rate_hz=20.0,
                                  center=hu.STANCE_FOOT, table=hu.LEG),
    "add_hexapod": lambda c: dict(vis=c.vis, gait=c.gait),
}
NO_BASELINE = {"start_viewer", "stop_viewer"}   # the valid call would start a server, or needs one
# a flag read for its truth value, and a colour matplotlib checks (its ValueError names the colour)
NOT_FUZZED = {("draw_leg", "frames"), ("draw_leg", "color")}


def finite_everywhere(result):
    """True unless a number in the result (arrays, tuples, lists, floats) is NaN or inf."""
    if isinstance(result, (tuple, list)):
        return all(finite_everywhere(r) for r in result)
    if isinstance(result, (float, np.floating, np.ndarray)) and np.asarray(result).dtype.kind == "f":
        return bool(np.all(np.isfinite(result)))
    return True


@pytest.mark.parametrize("name", sorted(VALID))
def test_junk_in_any_parameter_gets_one_of_our_errors_or_a_finite_answer(ctx, name, tmp_path, monkeypatch):
    # each of 19 junk values in each parameter, the others valid: a TypeError or ValueError that starts with the
    # function's name and carries none of numpy's text, or (where the junk happens to be valid) a finite answer
    monkeypatch.chdir(tmp_path)                                     # export_html may write a file "1"
    fn, kwargs = getattr(hu, name), VALID[name](ctx)
    params = [p.name for p in inspect.signature(fn).parameters.values() if p.kind not in (p.VAR_KEYWORD,)]
    assert set(params) == set(kwargs) | {p for f, p in NOT_FUZZED if f == name}, "VALID must name every parameter"
    assert name in NO_BASELINE or finite_everywhere(fn(**kwargs))
    for param in (p for p in params if (name, p) not in NOT_FUZZED):
        for junk in JUNK:
            with warnings.catch_warnings():
                for warning in CAST_WARNINGS:
                    warnings.simplefilter("error", warning)
                try:
                    result = fn(**{**kwargs, param: junk})
                except (TypeError, ValueError) as exc:
                    message = str(exc)
                    assert message.startswith((f"{name}:", "DHTable")), (param, junk, message)
                    assert not any(text in message for text in NUMPY_TEXT), (param, junk, message)
                else:
                    assert finite_everywhere(result), (param, junk, result)


# ------------------------------------------------------------------ seeded randomised properties

def test_ik_inverts_fk_on_random_legs_over_their_workspace(rng_seed):
    # fk(ik(p)) = p for p = fk(q) on random closed-form legs. fk rounds p by ~10 eps x the leg's length L, and
    # ik magnifies that by at most 1 / sin q3 <= 1 / sin 0.02 = 50 away from the knee's singularities: ~1e-13 L;
    # 1e-10 L leaves a wide margin, while a wrong sign or branch is off by millimetres
    rng = np.random.default_rng(rng_seed)
    for _ in range(6):
        table = hu.DHTable(a=(rng.uniform(0, 200), rng.uniform(1, 200), rng.uniform(1, 200)),
                           alpha=(-math.pi / 2, 0, 0), d=(rng.uniform(-100, 100), 0, 0))
        q = rng.uniform([-math.pi, -math.pi, 0.02], [math.pi, math.pi, math.pi - 0.02], (800, 3))
        a1, a2, a3 = table.a
        q = q[a1 + a2 * np.cos(q[:, 1]) + a3 * np.cos(q[:, 1] + q[:, 2]) > 1.0]   # the foot ahead of the hip axis:
        p = hu.fk(q, table)                                                          # the branch q1 = atan2(y, x)
        assert len(p) > 200
        length = sum(table.a) + abs(table.d[0])
        for knee, sign in (("up", 1), ("down", -1)):
            q_back = hu.ik(p, table, knee=knee)
            assert np.all(sign * q_back[:, 2] >= 0)
            np.testing.assert_allclose(hu.fk(q_back, table), p, rtol=0, atol=1e-10 * length)


def test_finite_input_never_gives_nan_or_inf_from_fk_jacobian_or_frames(rng_seed):
    # joint angles over the whole allowed range |q| <= 1e6 rad, on a log scale, with the edges of tan(q / 2) (odd
    # multiples of pi) and of the bound; tables from micrometres to the 1e6 mm bound. Every result is finite, and
    # the foot is never farther from frame 0 than the chain is long (to rounding): no overflow to a huge number
    rng = np.random.default_rng(rng_seed)
    edges = np.array([0.0, 5e-324, 1e-300, math.pi, 3 * math.pi, np.nextafter(math.pi, 0), 1e6, np.nextafter(1e6, 0)])
    wide = rng.choice([-1, 1], (2000, 3)) * 10 ** rng.uniform(-300, 6, (2000, 3))   # rad, |q| < 1e6
    q = np.concatenate([np.c_[edges, -edges, edges], wide])
    tables = [hu.LEG] + [hu.DHTable(a=10 ** rng.uniform(-3, 6, 3) * (rng.uniform(size=3) > 0.2),
                                    alpha=rng.uniform(-math.pi, math.pi, 3), d=rng.uniform(-1e6, 1e6, 3))
                         for _ in range(3)]
    for table in tables:
        F, J = hu.frames(q, table), hu.jacobian(q, table)
        assert np.all(np.isfinite(F)) and np.all(np.isfinite(J)) and np.all(np.isfinite(hu.fk(q, table)))
        reach = sum(table.a) + sum(abs(d) for d in table.d)
        assert np.all(np.linalg.norm(F[..., -1, :3, 3], axis=-1) <= reach * (1 + 1e-12))


def test_step_path_is_finite_over_the_whole_range_of_its_bounds(rng_seed):
    rng = np.random.default_rng(rng_seed)
    t = np.concatenate([[-1e6, 0.0, 1e6], rng.uniform(-1e6, 1e6, 200)])
    for _ in range(50):
        kw = dict(step_length=rng.choice([0.0, 60.0, 1e6]), step_height=rng.choice([0.0, 30.0, 1e6]),
                  period=rng.choice([1e-3, 1.0, 1e6]), duty=rng.choice([1e-3, 0.5, 0.999]),
                  heading=rng.uniform(-1e6, 1e6), phase=rng.uniform(-1e6, 1e6), center=rng.uniform(-1e6, 1e6, 3))
        p, v = hu.step_path(t, **kw)
        assert np.all(np.isfinite(p)) and np.all(np.isfinite(v)), kw
        assert np.all(p[:, 2] >= kw["center"][2])                  # on the ground (stance) or above it (swing)


def test_joint_rates_are_finite_or_refused_and_dls_is_always_finite(rng_seed):
    # random configurations within the servo limits, with the singular ones mixed in, and foot velocities up to the
    # 1e6 mm/s bound: jv and pinv6 either refuse a singular J_v or return finite rates; dls never refuses
    rng = np.random.default_rng(rng_seed)
    lim = hu.JOINT_LIMITS
    q = np.concatenate([[STRAIGHT, FOLDED], rng.uniform(lim[:, 0], lim[:, 1], (300, 3))])
    v = rng.choice([-1, 1], (len(q), 3)) * 10 ** rng.uniform(-3, 6, (len(q), 3))
    assert np.all(np.isfinite(hu.joint_rates(q, v, solver="dls")))
    for solver in ("jv", "pinv6"):
        for qi, vi in zip(q, v):
            try:
                rates = hu.joint_rates(qi, vi, solver=solver)
            except ValueError as exc:
                assert "the Jacobian is singular" in str(exc)
            else:
                assert np.all(np.isfinite(rates))
