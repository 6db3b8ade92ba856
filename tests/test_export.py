"""The code that notebook 03 exports (LaTeX, NumPy, MATLAB) is the code that is tested.

The MATLAB Function block (written in notebook 03's cells tagged "definitions", loaded here) is run by GNU
Octave and must give the same joint rates as NumPy's pseudo-inverse of ``hu.jacobian``; the notebook's stored
output must contain exactly that block; the LaTeX must parse back to the
sympy result and the NumPy source must evaluate to ``hu.jacobian`` / ``hu.frames``.
"""

import json
import math
import pathlib
import re
import subprocess

import numpy as np
import pytest
import sympy as sp
from sympy.parsing.sympy_parser import (implicit_multiplication_application, parse_expr,
                                        standard_transformations)

import hexleg_utils as hu
import test_own_leg
from conftest import require_tool
from notebook_definitions import definitions

NOTEBOOK = pathlib.Path(__file__).resolve().parents[1] / "notebooks" / "03-jacobian.ipynb"
OTHER_LEG = hu.DHTable(a=(30.0, 80.0, 120.0), alpha=(-math.pi / 2, 0.0, 0.0), d=(15.0, 0.0, 0.0))
OWN_LEG = hu.use_leg(test_own_leg.OWN_LEG)     # Craig's convention, d1, joint offsets, a signed tibia


@pytest.fixture(scope="module")
def matlab_function_block():
    """Notebook 03's MATLAB Function block writer, from its cells tagged "definitions" (a broken cell errors the
    tests that use it, not the whole run)."""
    return definitions(NOTEBOOK, "matlab_function_block")["matlab_function_block"]


def run_octave(tmp_path, files, script):
    """Write `files` (name -> text) and driver.m into tmp_path, run Octave there, return stdout."""
    octave = require_tool("octave", "apt-get install octave")
    for name, text in files.items():
        (tmp_path / name).write_text(text + "\n")
    (tmp_path / "driver.m").write_text(script + "\n")
    done = subprocess.run(
        [octave, "--no-gui", "--no-window-system", "--quiet", "--norc", "driver.m"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, f"octave failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def numbers(text, shape):
    return np.array([float(x) for x in text.split()]).reshape(shape)


@pytest.mark.parametrize("table", [hu.LEG, OTHER_LEG, OWN_LEG], ids=["LEG", "other-leg-with-d1", "own-leg-modified"])
def test_matlab_function_block_in_octave_matches_numpy_pinv_at_random_inputs(matlab_function_block, tmp_path, rng_seed,
                                                                             table):
    rng = np.random.default_rng(rng_seed)
    n_samples = 50
    q = rng.uniform(-np.pi, np.pi, (n_samples, 3))           # rad
    v = rng.uniform(-100.0, 100.0, (n_samples, 3))           # mm/s, foot velocity in frame 0
    u = np.hstack([q, v])
    np.savetxt(tmp_path / "u.txt", u, fmt="%.17g")
    out = run_octave(tmp_path, {"fcn.m": matlab_function_block(table)}, "\n".join([
        "U = load('u.txt');",
        "for k = 1:rows(U)",
        "  fprintf('%.17g %.17g %.17g\\n', fcn(U(k, :)));",
        "end",
    ]))
    y_octave = numbers(out, (n_samples, 3))                  # rad/s

    J = hu.jacobian(q, table)
    twist = np.concatenate([v, np.zeros_like(v)], axis=-1)
    y_numpy = np.einsum("kij,kj->ki", np.linalg.pinv(J), twist)
    # Both sides compute the SVD pseudo-inverse in double precision; two correct
    # implementations differ by about cond(J) * eps relative. The drawn samples
    # have cond(J) < 1e4, so that is < 1e-11: rtol 1e-9 leaves a 100x margin,
    # while any wrong term in jac changes y at the 1e-3 level or more.
    assert np.linalg.cond(J).max() < 1e4
    np.testing.assert_allclose(y_octave, y_numpy, rtol=1e-9, atol=1e-9 * np.abs(y_numpy).max())
    assert not np.allclose(y_numpy, 0), "a test of the zero vector would prove nothing"


def test_matlab_matrix_exports_in_octave_match_frames_and_jacobian(tmp_path, rng_seed):
    rng = np.random.default_rng(rng_seed + 1)
    q = rng.uniform(-np.pi, np.pi, 3)
    a1, a2, a3 = hu.LEG.a
    T30 = hu.matlab_code(hu.symbolic_transforms()[-1], "T30")
    J = hu.matlab_code(hu.symbolic_jacobian(), "J")
    out = run_octave(tmp_path, {}, "\n".join([
        f"q1 = {q[0]:.17g}; q2 = {q[1]:.17g}; q3 = {q[2]:.17g}; a1 = {a1:.17g}; a2 = {a2:.17g}; a3 = {a3:.17g};",
        T30, J,
        "fprintf('%.17g\\n', T30.');",
        "fprintf('%.17g\\n', J.');",
    ]))
    values = numbers(out, (-1,))
    # Same formulas, same IEEE operations up to ordering: a few ulp of 250 mm.
    np.testing.assert_allclose(values[:16].reshape(4, 4), hu.frames(q)[-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(values[16:].reshape(6, 3), hu.jacobian(q), rtol=0, atol=1e-12)


def stored_outputs(notebook):
    """All text the notebook's code cells print (stream outputs), one string per output."""
    nb = json.loads(notebook.read_text())
    return [
        "".join(out["text"]) if isinstance(out["text"], list) else out["text"]
        for cell in nb["cells"] if cell["cell_type"] == "code"
        for out in cell.get("outputs", []) if out["output_type"] == "stream"
    ]


@pytest.mark.parametrize("exported", [
    lambda block: block(),
    lambda block: hu.numpy_code(hu.symbolic_jacobian(), "jacobian_leg"),
], ids=["matlab-block", "numpy-jacobian_leg"])
def test_notebook_prints_exactly_the_tested_code(matlab_function_block, exported):
    # print() adds one newline; the whole printed output is the code, nothing else.
    assert exported(matlab_function_block) + "\n" in stored_outputs(NOTEBOOK)


def read_latex_matrix(body):
    r"""Read back sympy's LaTeX of a matrix of q_i, a_i, sin, cos, the way a reader does.

    Rows split at \\, cells at &; \left( \right) are parentheses, braces are
    grouping, juxtaposition is multiplication. (sympy's own LaTeX parsers need
    ANTLR, not installed, or read ``\cos{(x)} \cos{(y)}`` ambiguously with lark.)
    """
    head, tail = r"\left[\begin{matrix}", r"\end{matrix}\right]"
    assert body.startswith(head) and body.endswith(tail), body[:40]
    q, a, _ = hu.dh_symbols(3)
    names = {s.name: s for s in q + a} | {"sin": sp.sin, "cos": sp.cos}
    rules = standard_transformations + (implicit_multiplication_application,)

    def cell(text):
        text = text.replace(r"\left", "").replace(r"\right", "")
        text = re.sub(r"([aq])_\{(\d+)\}", r"\1\2", text)
        text = text.replace("{", "").replace("}", "").replace("\\", "")
        return parse_expr(text, local_dict=names, transformations=rules)

    inner = body[len(head):-len(tail)]
    return sp.Matrix([[cell(c) for c in row.split("&")] for row in inner.split(r"\\")])


@pytest.mark.parametrize("which", ["T30", "J"])
def test_latex_export_reads_back_as_the_symbolic_result(which):
    matrix = hu.symbolic_transforms()[-1] if which == "T30" else hu.symbolic_jacobian()
    name, _, body = hu.latex_code(matrix, which).partition(" = ")
    assert name == which
    parsed = read_latex_matrix(body)
    assert parsed.shape == matrix.shape
    assert hu.trig_simplify(parsed - matrix) == sp.zeros(*matrix.shape)
    assert parsed.free_symbols == matrix.free_symbols   # nothing read as a stray symbol


def test_numpy_export_evaluates_to_jacobian_and_frames(rng_seed):
    namespace = {"np": np}
    exec(hu.numpy_code(hu.symbolic_jacobian(), "jacobian_leg"), namespace)
    exec(hu.numpy_code(hu.symbolic_transforms()[-1], "foot_pose_leg"), namespace)
    exec(hu.numpy_code(hu.symbolic_jacobian(OTHER_LEG), "jacobian_other", OTHER_LEG), namespace)
    exec(hu.numpy_code(hu.symbolic_jacobian(OWN_LEG), "jacobian_own", OWN_LEG), namespace)
    exec(hu.numpy_code(hu.symbolic_transforms(OWN_LEG)[-1], "foot_pose_own", OWN_LEG), namespace)
    rng = np.random.default_rng(rng_seed + 2)
    for q in rng.uniform(-np.pi, np.pi, (20, 3)):
        # same expressions evaluated in another order (lambdify uses cse): a few ulp of 250 mm
        np.testing.assert_allclose(namespace["jacobian_leg"](*q), hu.jacobian(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(namespace["foot_pose_leg"](*q), hu.frames(q)[-1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(namespace["jacobian_other"](*q), hu.jacobian(q, OTHER_LEG),
                                   rtol=0, atol=1e-12)
        # the offsets print as 15-digit floats (sympy's Float): cos(q + 0.1) off by ~1e-16 rad, 1e-13 mm here
        np.testing.assert_allclose(namespace["jacobian_own"](*q), hu.jacobian(q, OWN_LEG), rtol=0, atol=1e-11)
        np.testing.assert_allclose(namespace["foot_pose_own"](*q), hu.frames(q, OWN_LEG)[-1], rtol=0, atol=1e-11)


def test_exports_take_the_link_lengths_from_the_table(matlab_function_block):
    block = matlab_function_block(OTHER_LEG)
    assert "a1 = 30; a2 = 80; a3 = 120; d1 = 15;" in block.splitlines()
    assert "a1 = 40; a2 = 110; a3 = -95; d1 = 25;" in matlab_function_block(OWN_LEG).splitlines()   # Craig's a_i
    assert "def jacobian_leg(q1, q2, q3, a1=50, a2=100, a3=100):" in \
        hu.numpy_code(hu.symbolic_jacobian(), "jacobian_leg")


def test_table_lengths_read_back_exactly_and_print_as_the_table_does(matlab_function_block):
    """Seen to fail: with the int() for whole lengths dropped (the block then reads "a1 = 30.0; ...", the test
    above fails too), and with each length rounded to 6 characters (0.1 + 0.2 no longer reads back)."""
    odd = hu.DHTable(a=(0.1 + 0.2, 2.5), alpha=(0.3, 0.0), d=(1e6, 0.0))
    lengths = hu.table_lengths(odd)
    assert {str(s): repr(v) for s, v in lengths.items()} == {"a1": "0.30000000000000004", "a2": "2.5", "d1": "1000000"}
    assert all(float(repr(v)) == v for v in lengths.values())
    assert {str(s) for s in hu.table_lengths(OWN_LEG)} == {"a1", "a2", "a3", "d1"}   # Craig: a_0 = 0 has no symbol
    with pytest.raises(TypeError, match=r"^matlab_function_block: table must be a DHTable"):   # its own check
        matlab_function_block(None)


def test_exports_reject_bad_input_with_a_clear_message():
    J = hu.symbolic_jacobian()
    with pytest.raises(ValueError, match="neither joint angles"):
        hu.numpy_code(J + sp.ones(6, 3) * sp.Symbol("x", real=True), "jacobian_leg")
    with pytest.raises(ValueError, match="valid identifier"):
        hu.numpy_code(J, "jacobian leg")
    with pytest.raises(ValueError, match="sympy Matrix"):
        hu.matlab_code(np.eye(3), "M")
    with pytest.raises(ValueError, match="sympy Matrix"):
        hu.latex_code([[1, 0]], "M")
