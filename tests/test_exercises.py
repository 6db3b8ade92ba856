"""Every exercise has a worked solution, folded until the student opens it, and a check the student can run.

The shape, read from the notebooks themselves: after `## Exercises`, each numbered exercise ("1. **Title.**")
is followed, before the next one, by a code cell tagged "solution" whose input is folded
(metadata jupyter.source_hidden: JupyterLab shows a "..." bar; the site folds it too) and which calls a
`check_...` function defined in a visible cell, the same check a student calls on their own answer. nbval runs
every cell of the course, so CI executes each solution and its check; a wrong solution fails there.
"""

import json
import re

import pytest

import course

# Notebooks whose exercises still have no solution or check (issue 12): strict, so converting one without
# taking it off this list fails too.
PENDING = set()

EXERCISE = re.compile(r"^\s*(\d+)\. \*\*", re.MULTILINE)


def exercises(cells):
    """[(number, [the cells up to the next exercise])] for the numbered exercises after `## Exercises`."""
    start = next(k for k, c in enumerate(cells) if c["cell_type"] == "markdown" and "## Exercises" in
                 "".join(c["source"]))
    out = []
    for cell in cells[start:]:
        text = "".join(cell["source"])
        found = EXERCISE.findall(text) if cell["cell_type"] == "markdown" else []
        for number in found:
            out.append((int(number), []))
        if out and not found:
            out[-1][1].append(cell)
    return out


def is_solution(cell):
    return cell["cell_type"] == "code" and "solution" in cell["metadata"].get("tags", [])


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.xfail(
    strict=True, reason="issue 12: this notebook's exercises have no worked solution and check yet"))
    if n in PENDING else n for n in course.COURSE])
def test_every_exercise_has_a_folded_solution_that_runs_a_check_the_student_can_call(name):
    cells = json.loads((course.NOTEBOOKS / name).read_text())["cells"]
    found = exercises(cells)
    assert len(found) >= 2, f"{name}: {len(found)} numbered exercises after '## Exercises' (house style: 2 or 3)"
    assert [n for n, _ in found] == list(range(1, len(found) + 1)), f"{name}: exercises numbered {found}"
    visible = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code" and not is_solution(c))
    checks = set(re.findall(r"^def (check_\w+)\(", visible, re.MULTILINE))
    for number, after in found:
        solutions = [c for c in after if is_solution(c)]
        assert len(solutions) == 1, f"{name}, exercise {number}: {len(solutions)} solution cells"
        solution = solutions[0]
        assert solution["metadata"].get("jupyter", {}).get("source_hidden") is True, \
            f"{name}, exercise {number}: the solution's input is not folded"
        called = set(re.findall(r"\b(check_\w+)\(", "".join(solution["source"])))
        assert called & checks, (f"{name}, exercise {number}: the solution calls no check_ function defined in "
                                 f"a visible cell (calls {sorted(called)}; visible checks {sorted(checks)})")
