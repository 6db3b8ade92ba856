"""The viewer section of hexleg_utils: the Meshcat scene, its animation, the HTML export, the server's lifetime.

Scene commands are checked without a browser: a recording window stands in for the server
(``meshcat.Visualizer(window=...)``), so each test sees exactly what a browser would receive.
Tests of the server itself start a real meshcat-server on 127.0.0.1.
"""

import base64
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import umsgpack

import hexleg_utils as hu

M = hu.MM_TO_M
ODD_TABLE = hu.DHTable(a=(30.0, 80.0, 60.0), alpha=(-math.pi / 2, 0.3, 0.0), d=(20.0, 10.0, -15.0))


class RecordingWindow:
    """Stands in for meshcat's ViewerWindow: keeps every command as the browser would get it."""

    def __init__(self):
        self.commands = []

    def send(self, command):
        self.commands.append(command.lower())


@pytest.fixture
def recorded():
    hu._meshcat()
    import meshcat
    window = RecordingWindow()
    return meshcat.Visualizer(window=window), window.commands


def last(commands, kind, path):
    """The last command of type `kind` sent to scene path `path`."""
    found = [c for c in commands if c["type"] == kind and c["path"] == path]
    assert found, f"no {kind} for {path}; paths sent: {sorted({c['path'] for c in commands})}"
    return found[-1]


def matrix(command):
    """A set_transform's 4x4 matrix (meshcat sends it column-major)."""
    return np.array(command["matrix"], dtype=float).reshape(4, 4).T


# ------------------------------------------------------------------ the scene

@pytest.mark.parametrize("table", [hu.LEG, ODD_TABLE], ids=["LEG", "odd-table"])
def test_link_solids_span_frame_origins_at_random_configurations(table, rng_seed):
    # Each link, carried to frame 0 by frames(q)[k], must run from o_{k-1} to o_k. 1e-9 mm: rounding
    # of a few 4x4 products of numbers below 300 mm (eps * 300 * a handful of terms is ~1e-12).
    rng = np.random.default_rng(rng_seed)
    q = rng.uniform(-math.pi, math.pi, size=(300, table.n))
    T = hu.frames(q, table)
    names = [s.name for s in hu.link_solids(table)]
    links = [s for s in hu.leg_solid_poses(table) if s[1] in names]
    assert [s[1] for s in links] == names
    for k, name, solid, pose, length in links:
        ends = pose @ np.array([[0, -length / 2, 0, 1], [0, length / 2, 0, 1]]).T
        ends0 = (T[:, k] @ ends)[:, :3]
        np.testing.assert_allclose(ends0[..., 0], T[:, k - 1, :3, 3], atol=1e-9)
        np.testing.assert_allclose(ends0[..., 1], T[:, k, :3, 3], atol=1e-9)
        assert math.isclose(length, math.hypot(table.a[k - 1], table.d[k - 1]))


def test_housings_sit_on_the_joint_axes_and_the_foot_on_the_foot_point(rng_seed):
    rng = np.random.default_rng(rng_seed)
    q = rng.uniform(-math.pi, math.pi, size=(100, 3))
    T = hu.frames(q)
    for k, name, solid, pose, length in hu.leg_solid_poses():
        if name.startswith("joint"):
            i = int(name[5:])
            placed = T[:, i - 1] @ pose
            np.testing.assert_allclose(placed[:, :3, 3], T[:, i - 1, :3, 3], atol=1e-9)   # centred at o_{i-1}
            np.testing.assert_allclose(placed[:, :3, 1], T[:, i - 1, :3, 2], atol=1e-12)  # its axis is z_{i-1}
        elif name == "foot":
            np.testing.assert_allclose((T[:, k] @ pose)[:, :3, 3], hu.fk(q), atol=1e-9)


def test_add_leg_sends_every_solid_in_metres_with_the_models_colours(recorded):
    vis, commands = recorded
    q = np.array([0.3, -0.4, 1.2])
    mount = np.eye(4)
    mount[:3, 3] = [100.0, -50.0, 20.0]                    # mm
    hu.add_leg(vis, "body/leg", mount=mount, q=q)
    np.testing.assert_allclose(matrix(last(commands, "set_transform", "/meshcat/body/leg"))[:3, 3],
                               [0.1, -0.05, 0.02], atol=1e-15)
    T = hu.frames(q)
    for k in range(4):
        sent = matrix(last(commands, "set_transform", f"/meshcat/body/leg/frame{k}"))
        np.testing.assert_allclose(sent[:3, :3], T[k, :3, :3], atol=1e-12)
        np.testing.assert_allclose(sent[:3, 3], T[k, :3, 3] * M, atol=1e-12)        # m
    for k, name, solid, pose, length in hu.leg_solid_poses():
        obj = last(commands, "set_object", f"/meshcat/body/leg/frame{k}/{name}")["object"]
        geometry, material = obj["geometries"][0], obj["materials"][0]
        radius = geometry.get("radius", geometry.get("radiusTop"))
        assert math.isclose(radius, solid.diameter_mm / 2 * M)
        if solid.shape != "sphere":
            assert math.isclose(geometry["height"], length * M)
        r, g, b = (round(255 * c) for c in solid.rgba[:3])
        assert material["color"] == (r << 16) | (g << 8) | b


def test_ground_top_face_is_at_z_mm_and_the_grid_is_hidden(recorded):
    vis, commands = recorded
    hu.add_ground(vis, z_mm=-100.0, size_mm=(500, 400))
    box = last(commands, "set_object", "/meshcat/ground")["object"]["geometries"][0]
    centre_z = matrix(last(commands, "set_transform", "/meshcat/ground"))[2, 3]
    assert box["width"] == pytest.approx(0.5) and box["height"] == pytest.approx(0.4)
    assert centre_z + box["depth"] / 2 == pytest.approx(-0.1, abs=1e-15)         # top face, m
    assert last(commands, "set_property", "/Grid")["value"] is False


def test_foot_path_line_vertices_are_the_points_in_metres(recorded):
    vis, commands = recorded
    p = hu.step_path(np.linspace(0, 1, 41))[0]                                    # mm
    hu.add_path(vis, p, "leg/foot_path")
    geometry = last(commands, "set_object", "/meshcat/leg/foot_path")["object"]["geometries"][0]
    packed = geometry["data"]["attributes"]["position"]
    vertices = np.frombuffer(packed["array"].data, dtype=np.float32).reshape(-1, 3)
    np.testing.assert_allclose(vertices, p * M, atol=1e-7)                      # float32 of < 0.2 m: ~1e-8


def test_frame_camera_turns_the_scene_so_the_eye_looks_at_the_target(recorded):
    vis, commands = recorded
    hu.frame_camera(vis, [95, 0, -40], [365, -270, 70], zoom=1.8)
    shift = matrix(last(commands, "set_transform", "/meshcat"))[:3, 3]
    np.testing.assert_allclose(shift, [-0.095, 0, 0.04], atol=1e-15)             # target -> world origin
    zoom = last(commands, "set_property", "/Cameras/default/rotated/<object>")
    camera = [c for c in commands if c["type"] == "set_property" and c["property"] == "position"][-1]
    np.testing.assert_allclose(camera["value"], [0.27, 0.11, 0.27], atol=1e-15)  # (x, z, -y) of eye - target
    assert zoom["property"] == "zoom" and zoom["value"] == 1.8


def test_animation_keyframes_are_the_leg_frames_in_metres(recorded):
    vis, commands = recorded
    t, q, p = hu.leg_step()
    q_anim = q[::50]
    anim = hu.animate(vis, {"leg": q_anim}, fps=20)
    sent = last(commands, "set_animation", "")
    assert sent["options"] == {"play": True, "repetitions": 1000}
    T = hu.frames(q_anim)
    by_path = {a["path"]: a["clip"] for a in sent["animations"]}
    assert sorted(by_path) == [f"/meshcat/leg/frame{k}" for k in (1, 2, 3)]
    for k in (1, 2, 3):
        clip = by_path[f"/meshcat/leg/frame{k}"]
        assert clip["fps"] == 20
        tracks = {tr["name"]: tr["keys"] for tr in clip["tracks"]}
        assert [key["time"] for key in tracks[".position"]] == list(range(len(q_anim)))
        np.testing.assert_allclose([key["value"] for key in tracks[".position"]], T[:, k, :3, 3] * M, atol=1e-12)
    np.testing.assert_allclose([key["value"] for key in tracks[".position"]], p[::50] * M, atol=1e-9)
    assert len(anim.clips) == 3


def test_animate_moves_other_nodes_with_poses(recorded):
    vis, commands = recorded
    body = np.tile(np.eye(4), (5, 1, 1))
    body[:, 1, 3] = np.linspace(0, 60, 5)                                         # mm along y
    hu.animate(vis, {"body/leg": np.zeros((5, 3))}, fps=5, poses={"body": body})
    clip = {a["path"]: a["clip"] for a in last(commands, "set_animation", "")["animations"]}["/meshcat/body"]
    positions = {tr["name"]: tr["keys"] for tr in clip["tracks"]}[".position"]
    np.testing.assert_allclose([key["value"][1] for key in positions], np.linspace(0, 0.06, 5), atol=1e-15)


@pytest.mark.parametrize("call, message", [
    (lambda vis: hu.animate(vis, {"leg": np.zeros((4, 3))}, fps=0), r"fps \(samples per second\) must be finite and > 0"),
    (lambda vis: hu.animate(vis, {"leg": np.zeros(3)}, fps=10), r"must have shape \(T, 3\)"),
    (lambda vis: hu.animate(vis, {"a": np.zeros((4, 3)), "b": np.zeros((5, 3))}, fps=10), "same number of samples"),
    (lambda vis: hu.animate(vis, {"leg": np.full((4, 3), np.nan)}, fps=10), "finite"),
    (lambda vis: hu.animate(vis, {}, fps=10, poses={"body": np.eye(4)}), r"shape \(T, 4, 4\)"),
    (lambda vis: hu.add_leg(vis, q=[0.0, 0.0]), r"shape \(3,\)"),
    (lambda vis: hu.add_path(vis, np.zeros((5, 2))), r"\(T, 3\)"),
    (lambda vis: hu.frame_camera(vis, [0, 0, 0], [1, 0, 0], zoom=0), "zoom must be finite and > 0"),
    (lambda vis: hu.stop_viewer(vis), "not made by start_viewer"),
])
def test_bad_input_raises_a_value_error_naming_the_problem(recorded, call, message):
    vis, commands = recorded
    with pytest.raises(ValueError, match=message):
        call(vis)


# ------------------------------------------------------------- the server

def listening_addresses(port):
    """Local addresses (hex, as in /proc/net/tcp*) of sockets listening on `port`."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                local, state = line.split()[1], line.split()[3]
                address, hex_port = local.rsplit(":", 1)
                if state == "0A" and int(hex_port, 16) == port:                # 0A = LISTEN
                    found.append(address)
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/net/tcp; Linux only")
def test_server_listens_on_loopback_only_and_stops():
    vis = hu.start_viewer()
    try:
        ports = {"web": int(re.search(r":(\d+)/", vis.url()).group(1)),
                 "zmq": int(vis.window.zmq_url.rsplit(":", 1)[1])}
        assert vis.url().startswith("http://127.0.0.1:") and vis.window.zmq_url.startswith("tcp://127.0.0.1:")
        for name, port in ports.items():
            assert listening_addresses(port) == ["0100007F"], f"{name} port {port}"   # 127.0.0.1 and nothing else
        assert hu.viewer_running(vis)
    finally:
        code = hu.stop_viewer(vis)
    assert code == -signal.SIGTERM
    assert vis.window.server_proc.poll() is not None and not hu.viewer_running(vis)
    assert all(listening_addresses(port) == [] for port in ports.values())


def process_gone(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            return "\nState:\tZ" in f.read()                                     # a zombie has exited
    except FileNotFoundError:
        return True


STARTED_IN = {   # kernel code that leaves the Visualizer in `vis`
    "main thread": "vis = hu.start_viewer()\n",
    # the thread ends before the kernel does: the server's lifetime is the process's, not the thread's
    # (PR_SET_PDEATHSIG, per thread, killed it at once; seen: gone within the 1 s below)
    "worker thread": "box = []\nworker = threading.Thread(target=lambda: box.append(hu.start_viewer()))\n"
                     "worker.start()\nworker.join()\nvis = box[0]\n",
}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc to see the server; Linux only")
@pytest.mark.parametrize("started_in", sorted(STARTED_IN))
def test_server_dies_when_the_kernel_that_started_it_is_killed(started_in):
    kernel = subprocess.Popen(
        [sys.executable, "-c", "import threading, time, hexleg_utils as hu\n" + STARTED_IN[started_in] +
         "print(vis.window.server_proc.pid, flush=True)\ntime.sleep(60)"],
        stdout=subprocess.PIPE, text=True)
    server_pid = None
    try:
        server_pid = int(kernel.stdout.readline())
        time.sleep(1.0)                                                          # s: time to die, were it to
        assert not process_gone(server_pid), f"meshcat-server died with the {started_in} that started it"
        kernel.send_signal(signal.SIGKILL)                                       # no atexit, no cleanup
        kernel.wait()
        deadline = time.monotonic() + 30                                         # s; ~0.1 s when idle
        while not process_gone(server_pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert process_gone(server_pid), "meshcat-server outlived the process that started it"
    finally:                                                                     # leave no process behind
        if kernel.poll() is None:
            kernel.kill()
            kernel.wait()
        kernel.stdout.close()
        if server_pid is not None and not process_gone(server_pid):
            os.kill(server_pid, signal.SIGKILL)


def decoded_commands(html):
    """The scene commands inlined in an exported HTML file, msgpack-decoded."""
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', html)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_export_html_holds_the_whole_scene_and_animation_and_no_server(tmp_path):
    vis = hu.start_viewer()
    try:
        t, q, p = hu.leg_step()
        hu.add_ground(vis)
        hu.add_leg(vis)
        hu.animate(vis, {"leg": q[::20]}, fps=50)
        out = hu.export_html(vis, tmp_path / "sub" / "leg.html")
    finally:
        hu.stop_viewer(vis)
    html = out.read_text()
    commands = decoded_commands(html)
    kinds = [c["type"] for c in commands]
    assert kinds.count("set_animation") == 1
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    assert {f"/meshcat/leg/frame{k}/{name}" for k, name, *_ in hu.leg_solid_poses()} <= objects
    anim = next(c for c in commands if c["type"] == "set_animation")
    foot = {a["path"]: a["clip"] for a in anim["animations"]}["/meshcat/leg/frame3"]
    keys = {tr["name"]: tr["keys"] for tr in foot["tracks"]}[".position"]
    np.testing.assert_allclose([k["value"] for k in keys], p[::20] * M, atol=1e-9)
    # self-contained: no external script, stylesheet or image, no websocket to a server
    assert not re.search(r'<(script|link|img|iframe)[^>]+(src|href)=', html)
    assert "viewer.connect(" not in html and "127.0.0.1" not in html
