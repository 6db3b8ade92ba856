"""The course as a function of the leg: notebooks 01-05 run a second time, for another leg (issue 13).

Each of the five notebooks takes its leg from one cell tagged ``parameters`` (``LEG_TABLE = None``: the seed's
``hu.LEG``). Here that cell is replaced by ``OWN_LEG``, the README's "Your own leg" example, and the notebook runs top
to bottom in a fresh kernel with nbclient (as papermill would): the notebook's own asserts are the checks, so every
cell must run. Cells about the seed's own numbers (its typos, its a2 = a3 workspace, its Figures 8 and 9) start
with ``%%seed_leg`` and say so; they are skipped for another leg, and this test counts that they were. What teaches
something general must run for this leg: in 05 the RK4 loop, the ode45 loop, the step (``hu.leg_step(table=...)``)
and the damping and gain sliders (GENERAL).

OWN_LEG differs from the seed's leg in every way issue 13 names: Craig's modified convention, a hip offset d1, joint
offsets (servo zeros that are not the DH zeros) and a signed length (the tibia, a3 < 0, points along -x3).
"""

import math

import nbclient
import nbformat
import pytest

import course
import hexleg_utils as hu

OWN_LEG = {"a": [0.0, 40.0, 110.0], "alpha": [0.0, -math.pi / 2, 0.0], "d": [25.0, 0.0, 0.0],
           "offset": [0.1, -0.2, 0.3 - math.pi], "convention": "modified", "tool": [-95.0, 0.0]}
NOTEBOOKS = ["01-dh-table", "02-forward-kinematics", "03-jacobian", "04-pinocchio-crosscheck", "05-resolved-rate-step"]
SKIPPED = "(a cell about the seed's leg: skipped for this leg)"
GENERAL = {"05-resolved-rate-step": ("resolved_rate_rk4(", "def ode45(", "hu.leg_step(", "interact(")}


def test_own_leg_is_what_the_issue_asks_for():
    leg = hu.use_leg(OWN_LEG)
    assert leg.convention == "modified" and leg.d[0] != 0 and all(leg.offset) and min(leg.a + leg.tool[:1]) < 0
    assert leg != hu.LEG


def parameters_cell(nb):
    cells = [c for c in nb.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(cells) == 1, "one cell tagged 'parameters'"
    assert cells[0].source.splitlines()[-1] == "LEG_TABLE = None", "the seed's leg by default"
    return cells[0]


@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_for_another_leg(name):
    nb = nbformat.read(course.NOTEBOOKS / f"{name}.ipynb", as_version=4)
    parameters_cell(nb).source = f"LEG_TABLE = {OWN_LEG!r}"
    seed_cells = [c for c in nb.cells if c.cell_type == "code" and c.source.startswith("%%seed_leg")]
    client = nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                     resources={"metadata": {"path": str(course.NOTEBOOKS)}})
    client.execute()                                   # raises CellExecutionError naming the failing cell
    for cell in seed_cells:
        assert all(o.output_type == "stream" for o in cell.outputs), cell.source[:80]   # a print may come in pieces
        assert "".join(o.text for o in cell.outputs) == SKIPPED + "\n", cell.source[:80]
    general = [c for c in nb.cells if c.cell_type == "code" and c not in seed_cells]
    assert len(general) >= 3                           # the leg, its table and more ran for this leg
    for needle in GENERAL.get(name, ()):
        assert any(needle in c.source for c in general), f"{name}: no cell with {needle!r} runs for this leg"
