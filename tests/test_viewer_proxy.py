"""The live 3-D viewer behind a URL prefix, as on JupyterHub or Binder: JupyterLab under the base URL /user/student/,
the viewer's meshcat-server reached only through jupyter-server-proxy (environment.txt).

A student runs notebook 06 from JupyterLab's menus in Chromium; the viewer cell's iframe must point under the
prefix (/user/student/proxy/<port>/static/), its page must open its websocket there too, and the leg must be drawn
and move. Every request and websocket outside the prefix is refused and recorded: the browser reaches the viewer
through the proxy or not at all. Without a proxy the cell shows the static scene (checked without a browser).
"""

import re

import pytest

import hexleg_utils as hu
from browser_support import (SHOTS, changed_fraction, jupyterlab_server, leg_coloured, run_all_cells,
                             screenshot_until)
from test_browser import LEG_DRAWN, SCENES

PREFIX = "/user/student/"
# the same bounds as notebook 06's viewer in JupyterLab and its exported step (tests/test_browser.py)
MOVED = SCENES["leg-step.html"][1]


def test_notebook_06_run_under_a_base_url_shows_the_leg_through_the_proxy_and_animates(browser, tmp_path):
    with jupyterlab_server(tmp_path, f"--ServerApp.base_url={PREFIX}") as (base, token, course):
        assert base.endswith(PREFIX.rstrip("/"))
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        refused, sockets = [], []
        page.route(lambda url: not url.startswith((base + "/", "data:", "blob:", "about:")),
                   lambda route: (refused.append(route.request.url), route.abort()))
        page.on("websocket", lambda ws: sockets.append(ws.url))
        run_all_cells(page, f"{base}/lab/tree/06-meshcat-animation.ipynb?token={token}", base, token,
                      course / "notebooks" / "06-meshcat-animation.ipynb")
        errors = page.locator(".jp-OutputArea-output[data-mime-type='application/vnd.jupyter.stderr']")
        assert errors.count() == 0, errors.all_inner_texts()

        viewer = page.locator("iframe[src*='/static/']")
        assert viewer.count() == 1
        src = viewer.get_attribute("src")
        assert re.fullmatch(re.escape(PREFIX) + r"proxy/\d+/static/", src), src
        viewer.scroll_into_view_if_needed()
        # once, in a fresh-clone CI run after 1000 tests, the proxy's first request to the viewer it had just
        # started was reset ("500 : Internal Server Error", ConnectionResetError in the server's log); a student
        # reloads the frame, and so does this test, once: a second failure fails it (cause not yet found)
        frame = viewer.element_handle().content_frame()
        frame.wait_for_load_state()
        reloaded = "Internal Server Error" in frame.content()
        if reloaded:
            viewer.evaluate("f => { f.src = f.src; }")
        first = screenshot_until(viewer, lambda img: leg_coloured(img) > LEG_DRAWN, path=SHOTS / "proxy-viewer.png")
        later = screenshot_until(viewer, lambda img: changed_fraction(first, img) > MOVED)
        page.close()

    assert leg_coloured(first) > LEG_DRAWN, f"reloaded: {reloaded}"   # the coxa and tibia, through the proxy
    assert changed_fraction(first, later) > MOVED             # and the step plays
    ws_base = "ws" + base[4:]
    assert any(u.startswith(f"{ws_base}/proxy/") for u in sockets), sockets     # the viewer's own websocket
    assert [u for u in sockets if not u.startswith(ws_base + "/")] == []
    assert refused == []                                      # nothing tried 127.0.0.1:<viewer port> directly


def test_viewer_url_follows_the_prefix_and_without_a_proxy_is_none():
    # JupyterHub / Binder set JUPYTERHUB_SERVICE_PREFIX in the kernel's environment
    assert hu._browser_url(7003, {"JUPYTERHUB_SERVICE_PREFIX": PREFIX}, proxy=True) == f"{PREFIX}proxy/7003/static/"
    assert hu._browser_url(7003, {"JUPYTERHUB_SERVICE_PREFIX": PREFIX}, proxy=False) is None
    assert hu._browser_url(7003, {}) == "http://127.0.0.1:7003/static/"      # this process: no Jupyter server parent


@pytest.fixture
def no_proxy(monkeypatch):
    """A kernel behind a prefix where jupyter-server-proxy is not installed."""
    monkeypatch.setenv("JUPYTERHUB_SERVICE_PREFIX", PREFIX)
    real = hu._browser_url
    monkeypatch.setattr(hu, "_browser_url", lambda port, env=None, proxy=None: real(port, {
        "JUPYTERHUB_SERVICE_PREFIX": PREFIX}, proxy=False))


def test_without_a_proxy_the_viewer_cell_shows_the_static_scene_and_animate_redraws_it(no_proxy, monkeypatch):
    shown = []

    class Handle:
        def update(self, obj):
            shown.append(obj)

    import IPython.display
    monkeypatch.setattr(IPython.display, "display", lambda obj, display_id=None: (shown.append(obj), Handle())[1])
    vis = hu.start_viewer()
    try:
        assert vis.jupyter_cell(height=300) is None           # displayed, not an iframe on an unreachable port
        hu.add_leg(vis, "leg")
        hu.animate(vis, {"leg": [[0.0, -0.3, 1.6], [0.2, -0.3, 1.6]]}, fps=2)
    finally:
        hu.stop_viewer(vis)
    assert len(shown) == 2                                   # the cell, then redrawn with the animated leg
    html = [obj.data for obj in shown]
    assert all("srcdoc=" in h and "127.0.0.1" not in h for h in html)
    assert "leg" not in html[0].lower().split("srcdoc")[0] and len(html[1]) > len(html[0])
