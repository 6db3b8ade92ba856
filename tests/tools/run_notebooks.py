"""`make notebooks`: re-run course notebooks top to bottom in a fresh kernel and store their outputs (what nbval
compares against).

    python tests/tools/run_notebooks.py [--force] [NOTEBOOK ...]     # default: every course notebook

Safe for a student's work:
- only the course's notebooks (tests/tools/course.py) are run; naming another (Untitled.ipynb,
  03-jacobian-Copy1.ipynb) is refused, since running it here would rewrite the student's file;
- a re-run keeps every cell's source and replaces the outputs, so a course notebook is re-run only if its
  outputs can be had back: they are those of git's last commit, or those this tool last wrote
  (build/notebooks-run/written.json). Outputs from cells run or edited since (a student's, in JupyterLab)
  exist nowhere else: that notebook is refused, since they would be replaced and become nbval's reference.
  `--force` (`make notebooks FORCE=1`) runs it anyway.
Nothing is run unless every named notebook passes both checks.

Each notebook is executed by nbconvert (timeout 600 s per cell, kernel python3, no timing metadata) into
build/notebooks-run/, its widget model IDs are replaced by stable ones (stable_widget_ids), and it replaces
the notebook only if its bytes differ: run twice, the second run changes nothing.
"""

import argparse
import copy
import hashlib
import json
import re
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import nbformat

import course

WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
REF = "IPY_MODEL_"
NAMESPACE = uuid.UUID("6c1f3c52-8d7e-4b8a-9a55-4e1f0d2c7b31")   # any fixed UUID: the IDs' name space
OUT = course.BUILD / "notebooks-run"
WRITTEN = OUT / "written.json"        # the outputs this tool last wrote, per notebook


def stable_widget_ids(nb, name):
    """A copy of notebook `nb` whose ipywidgets model IDs (random uuid4 hex, new on every run) are replaced by
    uuid5(NAMESPACE, f"{name}:{n}").hex, n counting the models in a fixed order: the widget views in cell order,
    each followed depth-first by the models its state refers to ("IPY_MODEL_<id>", keys sorted), then any model
    no view reaches, ordered by its content. Every reference (view outputs, the state's keys and its
    IPY_MODEL_ links) is renamed together, so the stored widget state stays consistent. Nothing nbval compares
    changes: it skips the widget-view output, and the notebook's metadata is not compared.
    """
    nb = copy.deepcopy(nb)
    state = nb.metadata.get("widgets", {}).get(WIDGET_STATE, {}).get("state", {})
    views = [output["data"][WIDGET_VIEW] for cell in nb.cells if cell.cell_type == "code"
             for output in cell.get("outputs", []) if WIDGET_VIEW in output.get("data", {})]
    order = []

    def visit(model_id):
        if model_id in order:
            return
        order.append(model_id)
        walk(state.get(model_id, {}).get("state", {}))

    def walk(value):
        if isinstance(value, str) and value.startswith(REF):
            visit(value[len(REF):])
        elif isinstance(value, list):
            for item in value:
                walk(item)
        elif isinstance(value, dict):
            for key in sorted(value):
                walk(value[key])

    for view in views:
        visit(view["model_id"])
    unreached = set(state) - set(order)
    for model_id in sorted(unreached, key=lambda m: repr(_masked(state[m], set(state)))):
        visit(model_id)
    new = {old: uuid.uuid5(NAMESPACE, f"{name}:{n}").hex for n, old in enumerate(order)}

    def rename(value):
        if isinstance(value, str):
            if value.startswith(REF) and value[len(REF):] in new:
                return REF + new[value[len(REF):]]
            return value
        if isinstance(value, list):
            return [rename(item) for item in value]
        if isinstance(value, dict):
            return {key: rename(item) for key, item in value.items()}
        return value

    for view in views:
        view["model_id"] = new[view["model_id"]]
    if state:
        nb.metadata["widgets"][WIDGET_STATE]["state"] = {new[k]: rename(v) for k, v in state.items()}
    return nbformat.from_dict(nb)


def _masked(value, ids):
    """`value` with the model IDs `ids` it refers to masked, dict keys sorted: a model's content, not its name."""
    if isinstance(value, str):
        return REF + "?" if value.startswith(REF) and value[len(REF):] in ids else value
    if isinstance(value, list):
        return [_masked(item, ids) for item in value]
    if isinstance(value, dict):
        return {key: _masked(value[key], ids) for key in sorted(value)}
    return value


def outputs_fingerprint(nb):
    """sha256 of the outputs of `nb`'s code cells that have any, in order: what a re-run replaces (it keeps
    every cell's source). Widget views' model IDs are left out: they name a widget, they hold no one's work."""
    outputs = [cell.get("outputs") for cell in nb.cells if cell.cell_type == "code" and cell.get("outputs")]
    text = json.dumps(outputs, sort_keys=True)
    text = re.sub(r'("model_id": )"[0-9a-f]+"', r'\1""', text)
    return hashlib.sha256(text.encode()).hexdigest()


def committed_fingerprint(path):
    """outputs_fingerprint of `path` as in git's last commit; None if git, a checkout or that commit's file is missing."""
    git = shutil.which("git")
    if git is None:
        return None
    done = subprocess.run([git, "show", f"HEAD:./{path.name}"], cwd=path.parent, capture_output=True,
                          text=True, encoding="utf-8")
    if done.returncode != 0:
        return None
    return outputs_fingerprint(nbformat.reads(done.stdout, as_version=4))


def written_fingerprints():
    """{notebook name: outputs_fingerprint} of what this tool last wrote (or found unchanged)."""
    return json.loads(WRITTEN.read_text()) if WRITTEN.is_file() else {}


def refusals(paths, force):
    """The reasons not to run, one line each, for the notebooks `paths`; empty if all may run.

    A course notebook may run if its outputs are ones that can be had back: those of git's last commit or
    those this tool last wrote. Otherwise someone ran cells in it (a student in JupyterLab) or edited them,
    and those outputs exist nowhere else; only `force` runs it then.
    """
    lines, written = [], written_fingerprints()
    for path in paths:
        shown = _shown(path)
        if not course.is_course_notebook(path):
            lines.append(f"{shown}: not a course notebook (the course is the list in tests/tools/course.py); "
                         "make never re-runs, rewrites or publishes your own notebooks")
        elif not path.is_file():
            lines.append(f"{shown}: no such file")
        elif not force:
            now = outputs_fingerprint(nbformat.read(path, as_version=4))
            if now not in (committed_fingerprint(path), written.get(path.name)):
                lines.append(f"{shown}: its outputs are neither git's last commit's nor the last `make notebooks` "
                             "run's (cells were run or edited since); re-running would replace them. Commit it, "
                             "or save your work under another name, or FORCE=1 to re-run anyway")
    return lines


def coalesce_streams(nb):
    """Merge each cell's consecutive stream outputs of one name (stdout, stderr) into one, as nbval compares
    them: how a kernel splits a cell's prints into messages depends on timing, and must not make a second run
    of an unchanged notebook differ from the first."""
    for cell in nb.cells:
        merged = []
        for out in cell.get("outputs", []):
            if merged and out.output_type == "stream" and merged[-1].output_type == "stream" \
                    and merged[-1].name == out.name:
                merged[-1].text += out.text
            else:
                merged.append(out)
        if "outputs" in cell:
            cell.outputs = merged
    return nb


def _shown(path):
    try:
        return Path(path).resolve().relative_to(course.REPO).as_posix()
    except ValueError:
        return str(path)


def run(path):
    """Execute the course notebook `path` (from notebooks/), stabilise its widget IDs, store it if it changed and
    record its outputs' fingerprint; returns "rewritten" or "unchanged". If nbconvert fails, or the file changed
    while it ran (a student saved it), the notebook is left as it is and SystemExit says so."""
    OUT.mkdir(parents=True, exist_ok=True)
    before = path.read_bytes()
    executed = OUT / path.name
    done = subprocess.run([str(Path(sys.executable).with_name("jupyter")), "nbconvert", "--to", "notebook",
                           "--execute", "--ExecutePreprocessor.timeout=600", "--ExecutePreprocessor.kernel_name=python3",
                           "--ExecutePreprocessor.record_timing=False", f"--output-dir={OUT}",
                           f"--output={path.stem}", path.name], cwd=path.parent)
    if done.returncode != 0:
        raise SystemExit(f"make notebooks: {_shown(path)} did not run to the end (nbconvert's message above); "
                         "it is left as it was")
    nb = stable_widget_ids(coalesce_streams(nbformat.read(executed, as_version=4)), path.name)
    text = nbformat.writes(nb, version=4)
    text += "" if text.endswith("\n") else "\n"                 # as nbconvert writes it
    if path.read_bytes() != before:
        raise SystemExit(f"make notebooks: {_shown(path)} was saved by someone else while it ran; it is left as "
                         f"they saved it (this run's result: {executed})")
    executed.unlink()
    changed = before.decode("utf-8") != text
    if changed:
        path.write_text(text, encoding="utf-8")
    written = written_fingerprints()
    written[path.name] = outputs_fingerprint(nb)
    WRITTEN.write_text(json.dumps(written, indent=1, sort_keys=True) + "\n")
    return "rewritten" if changed else "unchanged"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("notebooks", nargs="*", type=Path, help="default: every course notebook")
    parser.add_argument("--force", action="store_true", help="re-run course notebooks whose outputs exist nowhere else too")
    args = parser.parse_args(argv)
    paths = [p.resolve() for p in args.notebooks] or course.course_notebooks()
    refused = refusals(paths, args.force)
    if refused:
        print("make notebooks: nothing run.\n  " + "\n  ".join(refused), file=sys.stderr)
        return 2
    course.set_run_environment()
    for path in paths:
        print(f"{_shown(path)}: {run(path)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
