"""Build the course website: `make site` -> build/site/.

Every notebook is rendered to HTML with its committed outputs (nbconvert, no re-execution), an
index lists them in course order under the title of each notebook's H1, and the 3D animations
(build/leg-step.html from notebook 06, build/hexapod-tripod.html from notebook 07) are copied next
to the pages: the index embeds them, and each notebook's live-viewer cell, whose iframe pointed at a
meshcat-server on 127.0.0.1, shows its notebook's animation instead.
An animation that is missing or older than its notebook or hexleg_utils.py is made by running its
notebook in memory (notebook_exports.exported_scene; the notebook file is not changed), unless
--no-execute is given.

    python tests/tools/build_site.py [--out build/site] [--build build] [--no-execute]

Only the course's notebooks (the list in tests/tools/course.py) are published; a student's own notebook in
notebooks/ never is. The builder deletes and rewrites --out only if the folder is one it made (it holds the
marker file .hexleg-site) or is empty; any other folder is refused, with a message, and left as it is.

The site works offline: formulas are typeset by a copy of MathJax 2.7 (from the
jupyter-server-mathjax package in environment.txt) placed in build/site/mathjax/, instead of
nbconvert's default CDN, and nbconvert's require.js line (a CDN script that only widget and
JavaScript outputs would use; the course has none that need it) is left out.
"""

import argparse
import html
import re
import shutil
import sys
from pathlib import Path

import nbformat

import course
from notebook_exports import BUILD, EXPORTS, exported_scene

LIVE_VIEWER = re.compile(r'<iframe src="http://127\.0\.0\.1:\d+/static/"')
MATHJAX_URL = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe"   # relative to the site
# that MathJax copy carries the STIX-Web fonts only (not MathJax's default TeX fonts): say so before it loads
MATHJAX_FONTS = ('<script type="text/x-mathjax-config">MathJax.Hub.Config({"HTML-CSS": '
                 '{availableFonts: [], preferredFont: null, webFont: "STIX-Web", imageFont: null}});</script>\n')
REQUIRE_JS = re.compile(r'<script src="https://[^"]*require\.min\.js"></script>\n?')


MARKER = ".hexleg-site"       # written into every site folder the builder makes: the folders it may delete


def course_notebooks():
    return course.course_notebooks()


class NotASiteFolder(SystemExit):
    """--out names a folder the builder did not make: it is refused, never deleted."""


def clear_site_folder(out):
    """Make `out` an empty folder holding only MARKER, deleting it first only if it was made by the builder
    (MARKER in it) or is empty; refuse (NotASiteFolder, nothing touched) a file or a folder with other content."""
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise NotASiteFolder(f"site: {out} exists and is not a folder; not touching it. Choose another --out.")
    if out.exists():
        if (out / MARKER).is_file():
            shutil.rmtree(out)
        elif any(out.iterdir()):
            raise NotASiteFolder(
                f"site: {out} is not empty and was not made by build_site.py (it has no {MARKER} file); "
                "not deleting it. Choose another --out, or empty or remove that folder yourself.")
    out.mkdir(parents=True, exist_ok=True)
    (out / MARKER).write_text("made by tests/tools/build_site.py (make site): rebuilt from scratch on each run\n",
                              encoding="utf-8")


def title(nb):
    """The text of the notebook's one H1, without a leading number ("06 The step" -> "The step")."""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("# "):
                    return re.sub(r"^\d\d\s+", "", line[2:].strip())
    raise ValueError("notebook has no H1 title")


def title_html(text):
    """A title as HTML: escaped, and simple inline TeX ($T_1^0$) as sub/superscripts, the $ dropped."""
    def tex(match):
        s = re.sub(r"_\{([^}]*)\}|_(\w)", lambda m: f"<sub>{m.group(1) or m.group(2)}</sub>", match.group(1))
        return re.sub(r"\^\{([^}]*)\}|\^(\w)", lambda m: f"<sup>{m.group(1) or m.group(2)}</sup>", s)
    return re.sub(r"\$([^$]+)\$", tex, html.escape(text, quote=False))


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


def page_html(path, animation):
    """A notebook as one HTML page; links to notebooks and to ../build/ rewritten for the site."""
    from nbconvert import HTMLExporter
    body, _ = HTMLExporter(template_name="lab", mathjax_url=MATHJAX_URL).from_filename(str(path))
    body = REQUIRE_JS.sub("", body)
    body = body.replace("<!-- Load mathjax -->", "<!-- Load mathjax -->\n" + MATHJAX_FONTS, 1)
    body = re.sub(r'href="(\d\d-[\w-]+)\.ipynb', r'href="\1.html', body)
    body = body.replace('href="../build/', 'href="')
    if animation is not None:
        body = LIVE_VIEWER.sub(f'<iframe src="{animation.name}"', body)
    return body


INDEX = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>hexleg: kinematics of a hexapod leg</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 56rem; margin: 2rem auto; padding: 0 1rem; line-height: 1.5; }}
iframe {{ width: 100%; height: 420px; border: 1px solid #ccc; }}
ul#notebooks {{ list-style: none; padding-left: 0; }}
li {{ margin: 0.3rem 0; }}
</style>
</head>
<body>
<h1>hexleg: kinematics of a hexapod leg</h1>
<p>An open Jupyter course, one notebook per topic, in order. Each page shows the notebook with the
outputs of its last run.</p>
<h2>Notebooks</h2>
<ul id="notebooks">
{items}
</ul>
<h2>3D animations</h2>
<p>Drag to orbit, scroll to zoom; <em>Open Controls &rarr; Animations</em> to pause or scrub.
Each plays from its one HTML file, with no server.</p>
{animations}
</body>
</html>
"""


def build_site(out, build, execute=True):
    notebooks = course_notebooks()
    clear_site_folder(out)                  # first: a refused --out costs nothing
    animations = ensure_animations(build, execute)
    import jupyter_server_mathjax
    shutil.copytree(Path(jupyter_server_mathjax.__file__).parent / "static", out / "mathjax")
    items, frames = [], []
    for path in notebooks:
        nb = nbformat.read(path, as_version=4)
        animation = animations.get(path.name)
        (out / f"{path.stem}.html").write_text(page_html(path, animation), encoding="utf-8")
        items.append(f'<li><a href="{path.stem}.html">{path.stem[:2]} {title_html(title(nb))}</a></li>')
        if animation is not None:
            shutil.copy2(animation, out / animation.name)
            frames.append(f'<h3>{path.stem[:2]} {title_html(title(nb))}</h3>\n'
                          f'<iframe src="{animation.name}" title="{animation.stem}"></iframe>\n'
                          f'<p><a href="{animation.name}">{animation.name}</a> (full window) &middot; '
                          f'<a href="{path.stem}.html">the notebook</a></p>')
    (out / "index.html").write_text(INDEX.format(items="\n".join(items), animations="\n".join(frames)),
                                    encoding="utf-8")
    return out / "index.html"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=BUILD / "site")
    parser.add_argument("--build", type=Path, default=BUILD, help="where the animations are")
    parser.add_argument("--no-execute", action="store_true", help="never run a notebook to make an animation")
    args = parser.parse_args(argv)
    course.set_run_environment()        # a notebook run for an animation writes under build/run-home/
    index = build_site(args.out, args.build, execute=not args.no_execute)
    print(f"site: {len(course_notebooks())} notebooks -> {index}")


if __name__ == "__main__":
    main()
