"""Build the course website with Jupyter Book 1: `make site` -> build/site/ (open build/site/index.html).

The site has a sidebar in course order, previous/next links, full-text search, a download button on each
page (its notebook as committed) and a link that launches it on Binder (.binder/). It shows each notebook's
committed outputs (no cell is executed), and it works offline: it makes no request to any other host.

The pages are built from copies of the course's notebooks (tests/tools/course.py's COURSE, in order; a
student's own notebook in notebooks/ is never published) in build/site-book/, prepared for a reader who has no
kernel (`prepare_notebook`; the committed notebooks are never changed):
- nbval's markers (`# NBVAL_IGNORE_OUTPUT`) are taken out of the cells' sources;
- an exercise's worked solution (a cell tagged "solution", folded in JupyterLab) is folded on the page too,
  its source and its output behind one toggle (myst-nb's "hide-cell");
- a live Meshcat viewer's output (an iframe on the kernel's 127.0.0.1 server, blank on a website) becomes
  the animation that notebook exports (tests/tools/notebook_exports.py's EXPORTS), played from the site;
- a widget (notebook 01's sliders) becomes the figure it showed when the notebook was run: no widget
  manager is loaded from a CDN;
- every figure gets alt text saying what it shows: its titles and axis labels, read from the cell's source,
  else the first sentence of the text before it;
- links to ../README.md go to the site's home page (README.md's introduction and contents), links to
  ../build/*.html to the animations in the site.
Formulas are typeset by a copy of MathJax 2.7 (from the jupyter-server-mathjax package) inside the site.
An animation that is missing or older than its notebook or hexleg_utils.py is made by running its notebook
in memory (notebook_exports.exported_scene; the notebook file is not changed), unless --no-execute is given.

    python tests/tools/build_site.py [--out build/site] [--build build] [--no-execute] [--repository URL]

The build is cached: it is skipped when no input (notebook, animation, README, configuration, this file)
changed since the last build into --out; otherwise every page is built again (about 10 s). The builder deletes and rewrites --out only if the
folder is one it made (it holds the marker file .hexleg-site) or is empty; any other folder is refused, with
a message, and left as it is. The book's configuration is tests/tools/book/_config.yml.
"""

import argparse
import copy
import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat

import course
from notebook_exports import BUILD, EXPORTS, exported_scene

BOOK_CONFIG = Path(__file__).resolve().parent / "book" / "_config.yml"
MARKER = ".hexleg-site"       # written into every site folder the builder makes: the folders it may delete
NBVAL_MARK = re.compile(r"^[ \t]*# NBVAL_[A-Z_]+[^\n]*\n?", re.M)
LIVE_VIEWER = re.compile(r'<iframe src="https?://[^"]*/static/"')
WIDGET_VIEW = "application/vnd.jupyter.widget-view+json"
WIDGET_STATE = "application/vnd.jupyter.widget-state+json"
LABELS = re.compile(r"""(?:set_title|suptitle|title|set_xlabel|set_ylabel|set_zlabel|xlabel|ylabel)\s*[(=]\s*"""
                    r"""f?(["'])(.*?)(?<!\\)\1""")
ANIMATION = ('<div class="hexleg-animation"><iframe src="{name}" title="{title}" loading="lazy" '
             'style="width: 100%; height: {height}px; border: 1px solid #ccc"></iframe>\n'
             '<p>The exported animation ({name}, <a href="{name}">full window</a>): drag to orbit, scroll to zoom, '
             '<em>Open Controls &rarr; Animations</em> to pause or scrub. In JupyterLab this cell shows the live '
             'viewer.</p></div>')


def course_notebooks():
    return course.course_notebooks()


class NotASiteFolder(SystemExit):
    """--out names a folder the builder did not make: it is refused, never deleted."""


def check_site_folder(out):
    """Refuse (NotASiteFolder, nothing touched) a file, or a folder with content but no MARKER."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise NotASiteFolder(f"site: {out} exists and is not a folder; not touching it. Choose another --out.")
    if out.exists() and not (out / MARKER).is_file() and any(out.iterdir()):
        raise NotASiteFolder(
            f"site: {out} is not empty and was not made by build_site.py (it has no {MARKER} file); "
            "not deleting it. Choose another --out, or empty or remove that folder yourself.")


def clear_site_folder(out, stamp=""):
    """Make `out` an empty folder holding only MARKER (its text: made by, then `stamp`), deleting it first only
    if it was made by the builder (MARKER in it) or is empty; refuse any other (check_site_folder)."""
    check_site_folder(out)
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    (out / MARKER).write_text("made by tests/tools/build_site.py (make site): rebuilt from scratch on each run\n"
                              + stamp, encoding="utf-8")


def title(nb):
    """The text of the notebook's one H1, without a leading number ("06 The step" -> "The step")."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return re.sub(r"^\d\d\s+", "", line[2:].strip())
    raise ValueError("notebook has no H1 title")


def ensure_animations(build, execute):
    """{notebook name: animation path} for the animations that exist (made or remade first when allowed)."""
    found = {}
    for name, notebook in EXPORTS.items():
        target = build / name
        if execute and build.resolve() == BUILD.resolve():
            target = exported_scene(name)
        elif execute and not target.exists():
            raise SystemExit(f"site: {target} is missing; notebooks write to {BUILD}, run without --build")
        if target.exists():
            found[notebook] = target
        else:
            print(f"site: no {name} (run {notebook} to make it); the site goes without it", file=sys.stderr)
    return found


# ---------------------------------------------------------------- one notebook, for a reader without a kernel

def plain(text):
    """Markdown/TeX/f-string text as plain words for alt text: $, \\, {...} and newlines out."""
    text = re.sub(r"\{[^{}]*\}", "…", text.replace("\\n", " "))
    return re.sub(r"\s+", " ", re.sub(r"[$\\*`]|\[|\]\([^)]*\)", "", text)).strip()


def alt_text(cell, before):
    """What the figures of a code cell show: their titles and axis labels, else the text before the cell."""
    labels = [plain(m.group(2)) for m in LABELS.finditer(cell.source)]
    if labels:
        return "Figure: " + "; ".join(dict.fromkeys(labels))
    sentence = re.split(r"(?<=[.:])\s", plain(re.sub(r"^#+\s*", "", before.strip(), flags=re.M)))[0]
    return "Figure: " + (sentence or "a plot made by the code above")


def widget_outputs(state, model_id):
    """The outputs the widget `model_id` showed (its Output widgets' stored outputs, depth first)."""
    model = state.get(model_id, {})
    found = list(model.get("state", {}).get("outputs", [])) if model.get("model_name") == "OutputModel" else []
    for child in model.get("state", {}).get("children", []):
        found += widget_outputs(state, child.removeprefix("IPY_MODEL_"))
    return found


def prepare_notebook(nb, animation=None):
    """A copy of `nb` as the site shows it (the module's docstring lists the changes); `animation`: the file name
    of the scene the notebook exports, shown where its live viewer stood."""
    nb = copy.deepcopy(nb)
    state = nb.metadata.pop("widgets", {}).get(WIDGET_STATE, {}).get("state", {})
    before = ""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            before = cell.source
            cell.source = re.sub(r"\]\(\.\./README\.md(#[\w-]*)?\)", "](index.md)", cell.source)
            cell.source = re.sub(r"\[([^\]]+)\]\(\.\./build/([\w.-]+\.html)\)", r'<a href="\2">\1</a>', cell.source)
            continue
        if cell.cell_type != "code":
            continue
        cell.source = NBVAL_MARK.sub("", cell.source)
        if "solution" in cell.metadata.get("tags", []):     # an exercise's worked solution: folded, input and output
            cell.metadata["tags"] = [*cell.metadata["tags"], "hide-cell"]
        outputs = []
        for output in cell.get("outputs", []):
            data = output.get("data", {})
            if WIDGET_VIEW in data:
                outputs += [nbformat.from_dict(o) for o in widget_outputs(state, data[WIDGET_VIEW]["model_id"])]
            elif LIVE_VIEWER.search(data.get("text/html", "")):
                height = re.search(r"height: (\d+)px", data["text/html"])
                html = (ANIMATION.format(name=animation, title=f"3-D animation {animation}",
                                         height=height.group(1) if height else 400) if animation else
                        "<p>(The live 3-D viewer: run this notebook in JupyterLab to see it.)</p>")
                outputs.append(nbformat.from_dict(dict(output, data={"text/html": html, "text/plain": html})))
            else:
                outputs.append(output)
        cell.outputs = outputs
        if any("image/png" in o.get("data", {}) for o in outputs):
            cell.metadata.setdefault("mystnb", {})["image"] = {"alt": alt_text(cell, before)}
    return nb


# ---------------------------------------------------------------- the book's sources in build/site-book/

def write_if_changed(path, data):
    """Write bytes or text to `path` only if they differ from what is there (Sphinx rebuilds by mtime)."""
    data = data.encode("utf-8") if isinstance(data, str) else data
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_bytes() != data:
        path.write_bytes(data)


def home_page(animations):
    """The site's home page: README.md's introduction and contents (links made the site's), the animations."""
    readme = (course.REPO / "README.md").read_text(encoding="utf-8")
    intro = readme[:readme.index("\n## ")]
    start = readme.index("## Contents")
    contents = readme[start:readme.index("\n## ", start + 1)]
    text = (intro + "\n\n" + contents).replace("](notebooks/img/", "](img/").replace("](notebooks/", "](")
    frames = [ANIMATION.format(name=path.name, title=f"3-D animation {path.name}", height=420)
              for path in animations.values()]
    return text + "\n\n## The 3-D animations\n\n" + "\n\n".join(frames) + "\n"


def book_config(repository):
    import yaml
    config = yaml.safe_load(BOOK_CONFIG.read_text(encoding="utf-8"))
    config["repository"]["url"] = repository or ""
    if not repository:
        config["launch_buttons"]["binderhub_url"] = ""
    config["sphinx"]["config"].update(html_extra_path=["_extra"], html_static_path=["_mathjax"])
    config["sphinx"]["local_extensions"] = {"hexleg_offline": str(BOOK_CONFIG.parent)}
    config["sphinx"]["config"]["myst_heading_anchors"] = 3
    return yaml.safe_dump(config, sort_keys=False)


def write_book(src, notebooks, animations, repository):
    """The book's sources in `src`, each file written only if it changed."""
    import jupyter_server_mathjax
    # not in the book's _static/, whose every .js file Jupyter Book would load on every page
    mathjax = src / "_mathjax" / "mathjax"
    if not (mathjax / "MathJax.js").is_file():
        shutil.copytree(Path(jupyter_server_mathjax.__file__).parent / "static", mathjax, dirs_exist_ok=True)
    for path in (course.NOTEBOOKS / "img").glob("*"):
        write_if_changed(src / "img" / path.name, path.read_bytes())
    for path in animations.values():
        write_if_changed(src / "_extra" / path.name, path.read_bytes())
    for path in notebooks:
        animation = animations.get(path.name)
        nb = prepare_notebook(nbformat.read(path, as_version=4), animation and animation.name)
        write_if_changed(src / path.name, nbformat.writes(nb))
    for stale in set(src.glob("*.ipynb")) - {src / p.name for p in notebooks}:
        stale.unlink()
    write_if_changed(src / "index.md", home_page(animations))
    toc = "format: jb-book\nroot: index\nchapters:\n" + "".join(f"- file: {p.stem}\n" for p in notebooks)
    write_if_changed(src / "_toc.yml", toc)
    write_if_changed(src / "_config.yml", book_config(repository))


def git_repository_url():
    """The https URL of the git remote `origin` (git@github.com:o/r.git -> https://github.com/o/r), or None."""
    try:
        done = subprocess.run(["git", "remote", "get-url", "origin"], cwd=course.REPO, capture_output=True, text=True)
    except OSError:                                     # no git on this machine: no Binder button either
        return None
    url = done.stdout.strip().removesuffix(".git")
    url = re.sub(r"^git@([^:]+):", r"https://\1/", url)
    return url if done.returncode == 0 and url.startswith("https://") else None


def inputs_stamp(notebooks, animations, repository):
    """A hash of everything the site is made from: when it is unchanged, so is the site."""
    digest = hashlib.sha256(repr(repository).encode())
    for path in [*notebooks, *animations.values(), *sorted((course.NOTEBOOKS / "img").glob("*")),
                 *sorted(BOOK_CONFIG.parent.glob("*.*")), Path(__file__), course.REPO / "README.md"]:
        digest.update(path.name.encode() + hashlib.sha256(path.read_bytes()).digest())
    return "inputs " + digest.hexdigest() + "\n"


def build_site(out, build, execute=True, repository=None):
    """Build the site into `out` (a folder the builder made, or new or empty) from the course's notebooks and the
    animations in `build`; returns out/index.html. The book's sources and Sphinx's cache go to
    `out`-book/ beside it (build/site-book/)."""
    notebooks = course_notebooks()
    check_site_folder(out)                  # first: a refused --out costs nothing
    animations = ensure_animations(build, execute)
    stamp = inputs_stamp(notebooks, animations, repository)
    if (out / MARKER).is_file() and (out / MARKER).read_text(encoding="utf-8").endswith(stamp):
        return out / "index.html"           # nothing changed since the last build
    src = out.with_name(out.name + "-book")     # build/site -> build/site-book: one Sphinx cache per site
    write_book(src, notebooks, animations, repository)
    jb = Path(sys.executable).with_name("jupyter-book")
    # --all: every page written again (an unchanged page's sidebar must still list a notebook new in COURSE)
    done = subprocess.run([str(jb), "build", str(src), "--builder", "html", "--all", "--keep-going", "--quiet"],
                          capture_output=True, text=True)
    html = src / "_build" / "html"
    if done.returncode != 0 or not (html / "index.html").is_file():
        raise SystemExit(f"site: jupyter-book failed:\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}")
    clear_site_folder(out, stamp)
    shutil.copytree(html, out, dirs_exist_ok=True, ignore=shutil.ignore_patterns(".buildinfo", ".doctrees"))
    for path in notebooks:                   # the download button gives the notebook as committed
        shutil.copy2(path, out / "_sources" / path.name)
    return out / "index.html"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=BUILD / "site")
    parser.add_argument("--build", type=Path, default=BUILD, help="where the animations are")
    parser.add_argument("--no-execute", action="store_true", help="never run a notebook to make an animation")
    parser.add_argument("--repository", help="the GitHub URL for the Binder button (default: git remote origin)")
    args = parser.parse_args(argv)
    course.set_run_environment()        # a notebook run for an animation writes under build/run-home/
    repository = args.repository or git_repository_url()
    if repository is None:
        print("site: no https git remote `origin` and no --repository: the pages go without a Binder button",
              file=sys.stderr)
    index = build_site(args.out, args.build, execute=not args.no_execute, repository=repository)
    print(f"site: {len(course_notebooks())} notebooks -> {index}")


if __name__ == "__main__":
    main()
