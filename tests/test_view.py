"""The 3-D view: replay frames, end-effector paths, the self-contained HTML page (decoded and
rendered in headless Chromium) and the live meshcat server's start and stop."""

from __future__ import annotations

import base64
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

from gvc_pin import view
from gvc_pin.cli import main
from gvc_pin.robot import Robot, load_robot
from gvc_pin.scenario import default_scenario, run
from gvc_pin.simulate import read_csv

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "robots" / "yasukawa.urdf"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


def _dh_points(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-3 origin and tool point of the paper's arm by modified (Craig) DH, written out by hand:
    α0 = 0, α1 = −90°, α2 = 0, a2 = 0.4318 m, every d = 0; the tool is at (0, 0.6156, 0) in frame 3."""
    c1, s1, c2, s2 = np.cos(q[0]), np.sin(q[0]), np.cos(q[1]), np.sin(q[1])
    c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
    a2, l3 = 0.4318, 0.6156
    # frame 2's x axis in the base: R01 Rx(-90°) Rz(q2) e_x; frame 3's y axis: R03 e_y
    x2 = np.array([c1 * c2, s1 * c2, -s2])
    y3 = np.array([-c1 * s23, -s1 * s23, -c23])
    joint3 = a2 * x2
    return joint3, joint3 + l3 * y3


@pytest.fixture(scope="module")
def yasukawa_run(tmp_path_factory):
    """``gvc-sim robots/yasukawa.urdf --html`` once: its output folder and the CSVs read back."""
    out = tmp_path_factory.mktemp("run")
    assert main([str(URDF), "--out", str(out), "--html"]) == 0
    robot = load_robot(URDF)
    results = {name: read_csv(out / f"{name}.csv", name) for name in ("classical", "gvc")}
    return out, robot, results


def _commands(page: str) -> list[dict]:
    """The meshcat commands the page feeds its viewer, decoded (base64 msgpack)."""
    block = page[page.index("var commands = [") : page.index("];", page.index("var commands = ["))]
    return [umsgpack.unpackb(base64.b64decode(c)) for c in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


# ---------------------------------------------------------------------------------------------------
# Pure functions


def test_replay_rows_subsample_to_the_frame_rate_and_keep_the_last_row():
    t = np.arange(601) * 0.005  # 3 s at 200 Hz
    rows = view.replay_rows(t, fps=50)
    assert len(rows) == 151 and np.all(np.diff(rows) == 4) and rows[-1] == 600
    t = np.arange(203) * 0.005  # 1.01 s: 4 does not divide 202
    rows = view.replay_rows(t, fps=50)
    assert rows[-1] == 202 and rows[-2] == 200


def test_end_effector_path_is_the_tool_of_the_dh_arm():
    robot = load_robot(URDF)
    assert robot.model.frames[view.end_effector_frame(robot.model)].name == "tool"
    rng = np.random.default_rng(4)
    q = rng.uniform(-np.pi, np.pi, (20, 3))
    expected = np.array([_dh_points(qi)[1] for qi in q])
    np.testing.assert_allclose(view.frame_path(robot.model, q), expected, atol=1e-12)


def test_tube_rings_surround_the_polyline():
    s = np.linspace(0, 2, 40)
    points = np.column_stack([np.cos(s), np.sin(s), 0.3 * s])
    vertices, faces = view.tube(points, radius=0.01, sides=8)
    rings = vertices.reshape(len(points), 8, 3)
    np.testing.assert_allclose(rings.mean(axis=1), points, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(rings - points[:, None], axis=2), 0.01, rtol=1e-9)
    tangent = np.gradient(points, axis=0)
    assert np.abs(np.einsum("nkd,nd->nk", rings - points[:, None], tangent)).max() < 1e-12  # rings ⟂ path
    assert faces.shape == (2 * 8 * (len(points) - 1), 3) and faces.min() == 0 and faces.max() == len(vertices) - 1


# ---------------------------------------------------------------------------------------------------
# The HTML page, read as data


def test_html_is_self_contained(yasukawa_run):
    out, _, _ = yasukawa_run
    page = (out / "animation.html").read_text()
    assert len(page) > 500_000  # the viewer's JavaScript is inside
    assert not re.search(r"""<(script|link|img|iframe)[^>]*\s(src|href)\s*=""", page, re.I)
    assert not re.search(r"""(import\s*\(|url\(\s*['"]?https?:|fetch\(\s*['"]https?:)""", page)
    # the only absolute URLs are XML namespace names, never fetched
    assert set(re.findall(r"https?://[^\s\"'<>)]+", page)) <= {"http://www.w3.org/1999/xhtml"}
    assert "default-src 'none'" in page  # and the browser is told to load nothing from anywhere


def test_html_scene_has_both_arms_side_by_side_with_ghosts_paths_and_labels(yasukawa_run):
    out, _, results = yasukawa_run
    commands = _commands((out / "animation.html").read_text())
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    for name in ("classical", "gvc"):
        root = f"/meshcat/robots/{name}"
        for g in ("base_link_0", "link1_0", "link1_1", "link2_0", "link3_0", "link3_1"):
            assert f"{root}/arm/visuals/{g}" in objects
        assert f"{root}/desired/visuals/link3_1" in objects
        assert f"{root}/desired/visuals/base_link_0" not in objects  # the fixed base is the arm's
        assert f"{root}/label" in objects
        ghost = objects[f"{root}/desired/visuals/link2_0"]["object"]["materials"][0]
        assert ghost["transparent"] and 0 < ghost["opacity"] < 1
        arm = objects[f"{root}/arm/visuals/link3_1"]["object"]["materials"][0]
        rgb = np.array([(arm["color"] >> 16) & 255, (arm["color"] >> 8) & 255, arm["color"] & 255]) / 255
        assert arm["opacity"] == 1 and np.abs(rgb - view.COLORS[name]).max() < 1.5 / 255

    offsets = {}
    for c in commands:
        if c["type"] == "set_transform" and c["path"] in ("/meshcat/robots/classical", "/meshcat/robots/gvc"):
            offsets[c["path"].rsplit("/", 1)[1]] = np.array(c["matrix"]).reshape(4, 4).T[:3, 3]
    # end-effector paths: the tube around each is centred on the tool of the recorded θ (CSV, DH)
    world = {}
    for name, r in results.items():
        for kind, q_rows in (("actual", r.q), ("desired", r.q_des)):
            geometry = objects[f"/meshcat/robots/{name}/paths/{kind}"]["object"]["geometries"][0]
            position = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, dtype=np.float32)
            centres = position.reshape(-1, 8, 3).mean(axis=1)  # 8 vertices a ring, x y z each
            tool = np.array([_dh_points(q)[1] for q in q_rows])
            distance = np.linalg.norm(centres[:, None] - tool[None], axis=2)
            # every ring on the path and every recorded point on a ring (repeats are dropped), float32
            assert distance.min(axis=1).max() < 1e-5 and distance.min(axis=0).max() < 1e-5
            np.testing.assert_allclose(centres[[0, -1]], tool[[0, -1]], atol=1e-5)
            world[name, kind] = tool + offsets[name]
    # side by side: the two copies' motions do not overlap along y, classical on the left (−y)
    assert world["classical", "actual"][:, 1].max() < world["gvc", "actual"][:, 1].min()
    assert np.allclose(offsets["classical"][[0, 2]], 0) and np.allclose(offsets["gvc"][[0, 2]], 0)
    # the two controllers really differ (else the comparison shows nothing)
    assert np.abs(results["classical"].q - results["gvc"].q).max() > 1e-4


def test_html_animation_has_a_keyframe_per_replay_frame_at_the_recorded_pose(yasukawa_run):
    out, _, results = yasukawa_run
    commands = _commands((out / "animation.html").read_text())
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert anim["options"]["play"] and anim["options"]["repetitions"] > 1000
    t = results["gvc"].t
    rows = np.arange(0, len(t), 4)  # 200 Hz simulated, 50 frames per second shown
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert len(clips) == 2 * (6 + 5)  # every visual of both arms and both ghosts
    for name in ("classical", "gvc"):
        for copy, q_rows in (("arm", results[name].q), ("desired", results[name].q_des)):
            clip = clips[f"/meshcat/robots/{name}/{copy}/visuals/link3_0"]
            (position,) = [tr for tr in clip["tracks"] if tr["name"] == ".position"]
            keys = position["keys"]
            assert len(keys) == len(rows) == 151
            times = np.array([k["time"] for k in keys]) / clip["fps"]
            np.testing.assert_allclose(times, t[rows], atol=1e-9)
            assert times[-1] == pytest.approx(3.0)
            # link3_0 sits on joint 3: its keyed position is joint 3 of the DH arm at that row
            expected = np.array([_dh_points(q_rows[k])[0] for k in rows])
            np.testing.assert_allclose(np.array([k["value"] for k in keys]), expected, atol=1e-9)


def test_stock_robot_meshes_are_inlined():
    example_robot_data = pytest.importorskip("example_robot_data")
    wrapper = example_robot_data.load("ur5")
    model = wrapper.model
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    robot = Robot("ur5", "ur5", model, wrapper.visual_model, wrapper.collision_model, pin.neutral(model))
    results = run(robot, default_scenario(robot).with_(duration=0.1))
    objects = {c["path"]: c for c in _commands(view.html(robot, results)) if c["type"] == "set_object"}
    meshes = {p: c for p, c in objects.items() if "/arm/visuals/" in p or "/desired/visuals/" in p}
    n_visuals = len(wrapper.visual_model.geometryObjects)
    assert len(meshes) == 2 * (2 * n_visuals - 1)  # both copies: the arm and its ghost (no fixed base)
    for path, c in meshes.items():
        (geometry,) = c["object"]["geometries"]
        assert geometry["format"] == "dae" and "<COLLADA" in geometry["data"], path
        (material,) = c["object"]["materials"]  # recoloured: CL, GVC or the translucent ghost
        assert material["transparent"] == ("/desired/" in path), path


# ---------------------------------------------------------------------------------------------------
# The page in a real browser


def _screenshot(page: Path, png: Path, profile: Path) -> subprocess.Popen:
    args = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-background-networking",
        "--no-first-run",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=8000",
        "--window-size=1280,720",
        f"--screenshot={png}",
        page.as_uri() + "#t=0.35",  # paused at t = 0.35 s: arms and ghosts apart
    ]
    return subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (.ci/run installs Debian's chromium)")
def test_browser_draws_both_arms_side_by_side(yasukawa_run, tmp_path):
    from PIL import Image

    out, _, _ = yasukawa_run
    page = (out / "animation.html").read_text()
    hide = "".join(
        f'viewer.handle_command({{type: "set_property", path: "/meshcat/robots/{n}/{part}", '
        f'property: "visible", value: false}});'
        for n in ("classical", "gvc")
        for part in ("arm", "desired")
    )
    hidden = tmp_path / "hidden.html"
    hidden.write_text(page.replace("</body>", f"<script>{hide}</script>\n</body>"))
    shown = tmp_path / "shown.html"
    shown.write_text(page)
    procs = [_screenshot(p, tmp_path / f"{p.stem}.png", tmp_path / f"profile-{p.stem}") for p in (shown, hidden)]
    for proc in procs:
        assert proc.wait(timeout=120) == 0
    a = np.asarray(Image.open(tmp_path / "shown.png").convert("RGB")).astype(int)
    b = np.asarray(Image.open(tmp_path / "hidden.png").convert("RGB")).astype(int)
    assert a.shape == b.shape == (720, 1280, 3)
    differs = np.abs(a - b).sum(axis=2) > 40
    half = a.shape[1] // 2
    left, right = differs[:, :half], differs[:, half:]
    # each arm covers a meaningful part of its half of the window (the arms: about 2-3 % each)
    assert left.mean() > 0.01 and right.mean() > 0.01, (left.mean(), right.mean())
    # and is drawn in its controller's colour: orange (R > B) on the left, blue (B > R) on the right
    red_minus_blue = a[..., 0] - a[..., 2]
    assert np.median(red_minus_blue[:, :half][left]) > 40
    assert np.median(red_minus_blue[:, half:][right]) < -40


# ---------------------------------------------------------------------------------------------------
# The live view


def _children(pid: int) -> set[int]:
    kids = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.add(int(entry.name))
    return kids


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _start_view(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, str, int]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "gvc_pin.cli", str(URDF), "--duration", "0.5", "--out", str(tmp_path), "--view", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    watchdog = threading.Timer(60, proc.kill)  # a child that hangs silently cannot hang the test
    watchdog.start()
    try:
        for line in proc.stdout:
            match = re.match(r"meshcat live view: (http://127\.0\.0\.1:\d+/static/) \(server pid (\d+)\)", line)
            if match:
                return proc, match.group(1), int(match.group(2))
    finally:
        watchdog.cancel()
    proc.kill()
    pytest.fail(f"--view printed no URL; stderr: {proc.stderr.read()}")


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to see processes")
def test_view_serves_the_scene_and_ctrl_c_stops_its_server(tmp_path):
    proc, url, server = _start_view(tmp_path)
    try:
        assert server in _children(proc.pid) and _alive(server)
        assert "meshcat.servers.zmqserver" in Path(f"/proc/{server}/cmdline").read_text()
        with urllib.request.urlopen(url, timeout=10) as response:
            assert b"MeshCat" in response.read()
        wanted = {
            "/meshcat/robots/classical/arm/visuals/link3_1",
            "/meshcat/robots/gvc/arm/visuals/link3_1",
            "/meshcat/robots/gvc/desired/visuals/link3_1",
            "/meshcat/robots/gvc/paths/actual",
        }
        assert _live_scene_paths(url, wanted) >= wanted
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    stderr = proc.stderr.read()
    assert "Traceback" not in stderr, stderr
    assert not _alive(server), "the meshcat server survived"
    with pytest.raises(OSError):
        urllib.request.urlopen(url, timeout=5)


def test_view_loops_end_by_themselves_without_orphans(tmp_path):
    proc, _, server = _start_view(tmp_path, "--speed", "4", "--view-loops", "2")
    assert proc.wait(timeout=30) == 0
    assert not _alive(server)
    assert "stopped" not in proc.stdout.read()  # ended by the loop count, not a signal


def _live_scene_paths(url: str, wanted: set[str]) -> set[str]:
    """Paths of the objects a browser connecting to the live server receives (until all ``wanted``
    came or 10 s passed)."""
    import asyncio

    import tornado.websocket

    async def receive() -> set[str]:
        ws = await tornado.websocket.websocket_connect(url.replace("http://", "ws://").replace("/static/", "/"))
        paths: set[str] = set()
        deadline = time.monotonic() + 10
        try:
            while not wanted <= paths and time.monotonic() < deadline:
                message = await asyncio.wait_for(ws.read_message(), 5.0)
                if message is None:
                    break
                command = umsgpack.unpackb(message)
                if command.get("type") == "set_object":
                    paths.add(command["path"])
        finally:
            ws.close()
        return paths

    return asyncio.run(receive())


def test_bad_speed_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main([str(URDF), "--view", "--speed", "0"])
    assert exc.value.code == 2
    assert "--speed" in capsys.readouterr().err


def test_one_controller_gives_one_copy(tmp_path):
    assert main([str(URDF), "--controller", "gvc", "--duration", "0.2", "--out", str(tmp_path), "--html"]) == 0
    commands = _commands((tmp_path / "animation.html").read_text())
    roots = {c["path"].split("/")[3] for c in commands if c["path"].startswith("/meshcat/robots/")}
    assert roots == {"gvc"}
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    keys = anim["animations"][0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == 11  # 0.2 s at 50 frames per second, both ends
