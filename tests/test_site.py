"""The course site (`make site`, tests/tools/build_site.py, Jupyter Book 1) in a real browser, every page of it.

The site is built as `make site` builds it (into build/test-site/, cached while its inputs do not change) and
served from a local HTTP server on 127.0.0.1. Chromium visits every page and checks: no request to any other
host (each is refused and recorded), every internal link and its #anchor resolves, every formula is typeset by
the site's own MathJax with no error, every 3-D scene is drawn and plays, every widget is replaced by the figure
it showed, every figure has alt text saying what it shows, no nbval marker shows, the sidebar lists the
course in order, previous/next follow it, the download button gives the notebook as committed and the Binder
button launches that notebook. Search finds a page. Screenshots go to build/screenshots/site-*.png.
"""

import functools
import html.parser
import http.server
import re
import threading
import urllib.parse

import nbformat
import pytest

from browser_support import SHOTS, Requests, changed_fraction, leg_coloured, screenshot_until
import build_site
import course
from notebook_exports import BUILD, EXPORTS

REPOSITORY = "https://github.com/example/hexleg"
# Drawn: a share of leg-coloured pixels (orange coxae, green tibiae) above 0.2 %, the share the six small legs
# of notebook 07's wide view give at 640 x 400 (500 pixels); the empty scene gives under 0.04 % (only meshcat's
# thin axes). Plays: a share of pixels changing between screenshots above 0.2 %; on a still scene none do.
DRAWN_SHARE, MOVED = 0.002, 0.002
DEFAULT_ALT = "No description has been provided for this image"


@pytest.fixture(scope="module")
def site():
    """(base URL, site folder) of the site built as `make site` builds it, served on a free 127.0.0.1 port."""
    index = build_site.build_site(BUILD / "test-site", BUILD, execute=True, repository=REPOSITORY)
    folder = index.parent
    handler = functools.partial(QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/", folder
    server.shutdown()
    server.server_close()


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


class Ids(html.parser.HTMLParser):
    """Every id= in an HTML file: the anchors a link's #fragment may name."""

    def __init__(self, text):
        super().__init__()
        self.ids = set()
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        self.ids.update(v for k, v in attrs if k == "id")


def open_page(browser, base, path):
    """A page of the site with every request outside it refused and recorded; returns (page, Requests, refused)."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    seen, refused = Requests(page), []
    page.route(lambda url: not url.startswith(base) and not url.startswith(("data:", "blob:", "about:")),
               lambda route: (refused.append(route.request.url), route.abort()))
    page.goto(base + path)
    page.wait_for_load_state("load")
    return page, seen, refused


def check_links(page, base, folder):
    """Every link to the site names a file in it and, if it has a #fragment, an id in that file."""
    hrefs = page.locator("a[href]").evaluate_all("as => as.map(a => a.href)")
    broken = []
    for href in hrefs:
        if not href.startswith(base):
            continue
        url = urllib.parse.urlsplit(href[len(base):])
        target = folder / urllib.parse.unquote(url.path or "index.html")
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            broken.append(href)
        elif url.fragment and target.suffix == ".html" and url.fragment not in Ids(target.read_text("utf-8")).ids:
            broken.append(href)
    assert broken == [], broken
    return hrefs


def check_formulas(page):
    """Every formula on the page typeset by MathJax, none left as TeX source, none with a TeX error."""
    # Sphinx marks each formula's source span.math.notranslate / div.math.notranslate (MathJax's own output
    # has spans of class "math" too); MathJax 2 turns each \\(..\\) into a script[type^=math/tex] and its output
    page.wait_for_function("() => window.MathJax && MathJax.Hub && MathJax.Hub.queue.running === 0"
                           " && MathJax.Hub.queue.pending === 0 && [...document.querySelectorAll('.math.notranslate')]"
                           ".every(m => m.querySelector('script[type^=\"math/tex\"]'))", timeout=120_000)
    report = page.evaluate("""() => ({
        math: document.querySelectorAll('.math.notranslate').length,
        typeset: [...document.querySelectorAll('.math.notranslate')].filter(m => m.querySelector(
                 'script[type^="math/tex"]') && m.querySelector('.MathJax, .MathJax_Display')).length,
        errors: document.querySelectorAll('.MathJax .merror, .MathJax_Error, [data-mjx-error]').length,
        raw: [...document.querySelectorAll('article p, article li')].map(e => e.innerText)
             .filter(t => /\\$[^$\\s][^$]*\\$|\\\\\\(|\\\\\\[/.test(t)).slice(0, 3)})""")
    assert report["typeset"] == report["math"], report
    assert report["errors"] == 0 and report["raw"] == [], report
    return report["math"]


def check_scene(frame, name, plays=True):
    """The 3-D scene in iframe `frame` is drawn and (if `plays`) plays."""
    frame.scroll_into_view_if_needed()
    box = frame.bounding_box()
    area = box["width"] * box["height"]
    first = screenshot_until(frame, lambda img: leg_coloured(img) > DRAWN_SHARE * area, path=SHOTS / f"{name}.png")
    assert leg_coloured(first) > DRAWN_SHARE * area, name
    if plays:
        later = screenshot_until(frame, lambda img: changed_fraction(first, img) > MOVED)
        assert changed_fraction(first, later) > MOVED, name


def pages(folder):
    return sorted(p.name for p in folder.glob("*.html"))


def test_site_has_a_page_per_course_notebook_the_home_page_search_and_the_animations(site):
    _, folder = site
    expected = [f"{p.stem}.html" for p in course.course_notebooks()] + ["index.html", "search.html", "genindex.html"]
    assert pages(folder) == sorted(expected + [name for name in EXPORTS if (BUILD / name).is_file()])
    assert (folder / "_static" / "mathjax" / "MathJax.js").is_file()


@pytest.mark.parametrize("number", range(len(course.COURSE)))
def test_every_course_page_offline_linked_typeset_drawn_and_described(browser, site, number):
    base, folder = site
    path = course.course_notebooks()[number]
    nb = nbformat.read(path, as_version=4)
    page, seen, refused = open_page(browser, base, f"{path.stem}.html")

    h1 = page.locator("article h1").first.inner_text()
    h1 = h1.replace("\u2019", "'")           # Sphinx's typographic apostrophe
    assert h1.startswith(path.stem[:2]) and re.sub(r"\$[^$]*\$", "", build_site.title(nb)).split(":")[0] in h1
    hrefs = check_links(page, base, folder)
    n_math = check_formulas(page)
    # the sidebar lists the course in order; previous and next follow it
    order = ["index.html"] + [f"{p.stem}.html" for p in course.course_notebooks()]
    sidebar = page.locator("nav.bd-docs-nav a.reference.internal").evaluate_all("as => as.map(a => a.href)")
    assert [h[len(base):].split("#")[0] for h in sidebar] == order
    prev = page.locator(".prev-next-area a.left-prev").get_attribute("href")
    assert prev == order[number]
    nxt = page.locator(".prev-next-area a.right-next")
    assert (nxt.get_attribute("href") if nxt.count() else None) == (order[number + 2] if number + 2 < len(order)
                                                                   else None)
    # download: the notebook as committed; Binder: a link that launches it (nothing fetched from Binder)
    assert (folder / "_sources" / path.name).read_bytes() == path.read_bytes()
    assert f"{base}_sources/{path.name}" in hrefs
    assert (f"https://mybinder.org/v2/gh/example/hexleg/main?urlpath=lab/tree/notebooks/{path.name}") in hrefs
    # every figure described; widgets replaced by the figure they showed; no nbval marker
    alts = page.locator("article img").evaluate_all("is => is.map(i => i.getAttribute('alt') || '')")
    assert all(a.startswith("Figure: ") and len(a) > 15 and DEFAULT_ALT not in a for a in alts), alts
    figures = sum("image/png" in o.get("data", {}) or "application/vnd.jupyter.widget-view+json" in o.get("data", {})
                  for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert len(alts) == figures
    assert page.locator("script[type='application/vnd.jupyter.widget-view+json'], .jupyter-widgets").count() == 0
    assert "NBVAL" not in page.locator("article").inner_text()
    # every exercise's worked solution folded, its source and output behind a closed toggle, as in JupyterLab
    solutions = sum("solution" in c.metadata.get("tags", []) for c in nb.cells)
    assert page.locator("article .tag_solution details.hide:not([open])").count() == solutions
    assert not any(page.locator("article .tag_solution .cell_input").evaluate_all(
        "cs => cs.map(c => c.checkVisibility())"))
    # every 3-D scene drawn and playing, served by the site: none points at a kernel's server
    frames = page.locator("article iframe")
    sources = frames.evaluate_all("fs => fs.map(f => f.getAttribute('src'))")
    viewers = sum(build_site.LIVE_VIEWER.search(o.get("data", {}).get("text/html", "")) is not None
                  for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert len(sources) == viewers and all(s in EXPORTS for s in sources), sources
    for k in range(frames.count()):
        check_scene(frames.nth(k), f"site-{path.stem}-{k}")
    page.screenshot(path=SHOTS / f"site-{path.stem}.png")
    page.close()

    assert n_math > 0 or "$" not in "".join(c.source for c in nb.cells if c.cell_type == "markdown")
    assert refused == [] and seen.outside(base, "data:", "blob:", "about:") == []
    assert seen.errors == []


def test_home_page_lists_the_course_and_plays_every_animation_offline(browser, site):
    base, folder = site
    page, seen, refused = open_page(browser, base, "index.html")
    check_links(page, base, folder)
    check_formulas(page)
    contents = page.locator("article a.reference.internal").evaluate_all("as => as.map(a => a.href)")
    course_pages = [f"{base}{p.stem}.html" for p in course.course_notebooks()]
    assert [h for h in contents if h in course_pages] == course_pages
    frames = page.locator("article iframe")
    assert frames.evaluate_all("fs => fs.map(f => f.getAttribute('src'))") == [
        n for n in EXPORTS if (BUILD / n).is_file()]
    for k in range(frames.count()):                 # drawn here; each plays on its notebook's page
        check_scene(frames.nth(k), f"site-index-{k}", plays=False)
    page.close()
    assert refused == [] and seen.errors == []


def test_search_finds_the_jacobian_page_offline(browser, site):
    base, folder = site
    page, seen, refused = open_page(browser, base, "search.html?q=manipulability")
    results = page.locator("#search-results ul.search li a")
    results.first.wait_for(timeout=60_000)
    assert "03-jacobian.html" in " ".join(results.evaluate_all("as => as.map(a => a.href)"))
    page.close()
    assert refused == [] and seen.errors == []


def test_a_second_build_with_nothing_changed_is_skipped(site):
    _, folder = site
    build_site.build_site(folder, BUILD, execute=True, repository=REPOSITORY)   # as now (a notebook may have changed)
    marker = (folder / build_site.MARKER).stat().st_mtime_ns
    build_site.build_site(folder, BUILD, execute=True, repository=REPOSITORY)
    assert (folder / build_site.MARKER).stat().st_mtime_ns == marker
