"""The 3-D view: replay frames, end-effector paths, the self-contained HTML page (decoded and
rendered in headless Chromium) and the live meshcat server's start and stop."""

from __future__ import annotations

import base64
import itertools
import json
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
from gvc_pin.controllers import PAPER_CONTROLLERS, style
from gvc_pin.robot import Robot, load_robot
from gvc_pin.scenario import default_scenario, run
from gvc_pin.simulate import read_csv

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT / "robots" / "yasukawa.urdf"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
NODE = shutil.which("node")
VIEW_JS_BYTES = view.VIEWER_JS.stat().st_size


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
    results = {name: read_csv(out / f"{name}.csv") for name in ("classical", "gvc")}
    return out, robot, results


def _commands(page: str) -> list[dict]:
    """The meshcat commands the page feeds its viewer, decoded (base64 msgpack)."""
    block = page[page.index("var commands = [") : page.index("];", page.index("var commands = ["))]
    return [umsgpack.unpackb(base64.b64decode(c)) for c in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def _shared(page: str) -> dict[str, str]:
    """The page's map from an object's path to the path of the object whose mesh it shows."""
    start = page.index("})(viewer, ") + len("})(viewer, ")
    return json.loads(page[start : page.index(");\n", start)])


def _hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i : i + 2], 16) for i in (1, 3, 5)]) / 255


def _int_rgb(color: int) -> np.ndarray:
    return np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255]) / 255


def _offsets(commands: list[dict]) -> dict[str, np.ndarray]:
    """Each copy's base position: the translation of /meshcat/robots/<name>."""
    return {
        c["path"].split("/")[3]: np.array(c["matrix"]).reshape(4, 4).T[:3, 3]
        for c in commands
        if c["type"] == "set_transform" and re.fullmatch(r"/meshcat/robots/[^/]+", c["path"])
    }


def _stock(name: str) -> Robot:
    pytest.importorskip("example_robot_data")
    return load_robot(name)


def _many(results: dict, n: int) -> dict:
    """``n`` controllers' results: the paper's two and copies of them under other names."""
    items = list(results.values())
    names = [*results, *(f"copy{i}" for i in range(len(results), n))]
    return {name: items[i % len(items)] for i, name in enumerate(names[:n])}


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
    for i, name in enumerate(results):
        root = f"/meshcat/robots/{name}"
        for g in ("base_link_0", "link1_0", "link1_1", "link2_0", "link3_0", "link3_1"):
            assert f"{root}/arm/visuals/{g}" in objects
        assert f"{root}/desired/visuals/link3_1" in objects
        assert f"{root}/desired/visuals/base_link_0" not in objects  # the fixed base is the arm's
        assert f"{root}/label" in objects
        ghost = objects[f"{root}/desired/visuals/link2_0"]["object"]["materials"][0]
        assert ghost["transparent"] and 0 < ghost["opacity"] < 1
        arm = objects[f"{root}/arm/visuals/link3_1"]["object"]["materials"][0]
        assert arm["opacity"] == 1 and np.abs(_int_rgb(arm["color"]) - _hex_rgb(style(name, i).color)).max() < 1.5 / 255

    offsets = _offsets(commands)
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
    # side by side: the two copies' motions do not overlap along y, the first on the left (−y)
    first, second = PAPER_CONTROLLERS
    assert world[first, "actual"][:, 1].max() < world[second, "actual"][:, 1].min()
    np.testing.assert_allclose(offsets[first][[0, 2]], offsets[second][[0, 2]])
    # the two controllers really differ (else the comparison shows nothing)
    assert np.abs(results[first].q - results[second].q).max() > 1e-4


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


@pytest.mark.parametrize(("name", "n"), [("ur5", 2), ("panda", 6)])
def test_stock_robot_page_holds_each_mesh_file_once_for_all_arms(name, n):
    robot = _stock(name)
    results = _many(run(robot, default_scenario(robot).with_(duration=0.1)), n)
    page = view.html(robot, results)
    objects = {c["path"]: c for c in _commands(page) if c["type"] == "set_object"}
    meshes = {p: c for p, c in objects.items() if "/arm/visuals/" in p or "/desired/visuals/" in p}
    visuals = {o.name: o for o in robot.visual_model.geometryObjects}
    base = [o for o in visuals.values() if o.parentJoint == 0]
    assert len(meshes) == n * (2 * len(visuals) - len(base))  # every copy: the arm and its ghost (no fixed base)
    assert {p.split("/")[3] for p in meshes} == set(results)
    mesh_file = {p: visuals[p.rsplit("/", 1)[1]].meshPath for p in meshes}

    carriers = {}  # mesh file -> the one object whose geometry holds its data
    for path, c in meshes.items():
        (geometry,) = c["object"]["geometries"]
        if geometry["type"] in ("_meshfile", "_meshfile_geometry"):
            assert mesh_file[path] not in carriers, f"{mesh_file[path]} is in the page twice"
            carriers[mesh_file[path]] = path
            assert geometry["format"] == "dae" and geometry["data"] == Path(mesh_file[path]).read_text(), path
        else:
            assert geometry["data"]["attributes"] == {}, path  # an empty stand-in until the page fills it
        (material,) = c["object"]["materials"]  # recoloured: each controller's colour or the translucent ghost
        assert material["transparent"] == ("/desired/" in path), path
    assert set(carriers) == set(mesh_file.values())  # every mesh file once
    shared = _shared(page)
    assert set(shared) == set(meshes) - set(carriers.values())
    for path, source in shared.items():
        assert carriers[mesh_file[path]] == source, path  # shown with the geometry of its own mesh file
    # the page's size: the viewer, each mesh file once (base64: 4/3) and the rest, however many arms
    mesh_bytes = sum(Path(f).stat().st_size for f in carriers)
    assert len(page) < VIEW_JS_BYTES + 4 / 3 * mesh_bytes * 1.02 + 2_000_000


def _look_at(eye: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points in the frame of a camera at ``eye`` looking at the origin with world z up: columns
    (right, up, depth along the view)."""
    forward = -eye / np.linalg.norm(eye)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - eye
    return np.column_stack([rel @ right, rel @ up, rel @ forward])


def _label_boxes(commands: list[dict]) -> dict[str, np.ndarray]:
    """World corners (4 x 3) of each copy's label: its strip's vertices through the label's and the
    copy's transforms."""
    offsets = _offsets(commands)
    strips, poses = {}, {}
    for c in commands:
        match = re.fullmatch(r"/meshcat/robots/([^/]+)/label", c["path"])
        if match and c["type"] == "set_object":
            attributes = c["object"]["geometries"][0]["data"]["attributes"]
            strips[match[1]] = np.frombuffer(attributes["position"]["array"].data, dtype=np.float32).reshape(-1, 3)
        elif match and c["type"] == "set_transform":
            poses[match[1]] = np.array(c["matrix"]).reshape(4, 4).T
    return {n: strips[n] @ poses[n][:3, :3].T + poses[n][:3, 3] + offsets[n] for n in strips}


def _camera(commands: list[dict]) -> tuple[np.ndarray, float]:
    """The camera's world position and vertical field of view (the camera node is y-up)."""
    (position,) = [
        c["value"]
        for c in commands
        if c["type"] == "set_property" and c["path"].endswith("/rotated/<object>") and c["property"] == "position"
    ]
    (camera,) = [c["object"]["object"] for c in commands if c["type"] == "set_object" and "Cameras" in c["path"]]
    # the camera group stays at the world origin: the orbit controls turn about it, the camera looks at it
    (group,) = [c["matrix"] for c in commands if c["type"] == "set_transform" and c["path"] == "/Cameras/default"]
    np.testing.assert_allclose(np.array(group).reshape(4, 4), np.eye(4))
    x, y, z = position
    return np.array([x, -z, y]), camera["fov"]


def test_six_controllers_six_arms_in_run_order_each_in_its_style_with_labels_apart(yasukawa_run):
    _, robot, results = yasukawa_run
    many = _many(results, 6)
    page = view.html(robot, many)
    commands = _commands(page)
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    offsets = _offsets(commands)
    assert list(offsets) == list(many)  # one copy per result, placed in run order
    ys = np.array([offsets[n][1] for n in many])
    assert np.all(np.diff(ys) > 0) and np.allclose(np.diff(ys), np.diff(ys)[0])  # left to right, evenly
    colours = []
    for i, name in enumerate(many):
        arm = objects[f"/meshcat/robots/{name}/arm/visuals/link3_1"]["object"]["materials"][0]
        assert np.abs(_int_rgb(arm["color"]) - _hex_rgb(style(name, i).color)).max() < 1.5 / 255
        path = objects[f"/meshcat/robots/{name}/paths/actual"]["object"]["materials"][0]
        colours.append(path["color"])
        assert f"</span>{style(name, i).label}<" in page  # in the legend
    assert len(set(colours)) == 6
    # the labels: side by side without overlap, each over its own arm, above every point the arms reach
    boxes = _label_boxes(commands)
    spans = sorted((b[:, 1].min(), b[:, 1].max(), n) for n, b in boxes.items())
    assert [n for *_, n in spans] == list(many)
    assert all(a[1] < b[0] for a, b in itertools.pairwise(spans))
    for name, r in many.items():
        tool = np.array([_dh_points(q)[1] for q in np.r_[r.q, r.q_des]]) + offsets[name]
        assert boxes[name][:, 2].min() > tool[:, 2].max()
        assert boxes[name][:, 1].min() < offsets[name][1] < boxes[name][:, 1].max()


@pytest.mark.parametrize("name", ["yasukawa", "panda"])
def test_camera_sees_every_arm_mesh_frame_and_label(yasukawa_run, name):
    if name == "yasukawa":
        _, robot, results = yasukawa_run
        results = _many(results, 3)
    else:
        robot = _stock(name)
        results = run(robot, default_scenario(robot).with_(duration=0.3))
    commands = _commands(view.html(robot, results))
    offsets = _offsets(commands)
    eye, fov = _camera(commands)
    points = [*_label_boxes(commands).values()]
    data = robot.model.createData()
    for n, r in results.items():
        for q in np.r_[r.q[::5], r.q_des[::5]]:  # every frame of the robot (the tool too) along both motions
            pin.framesForwardKinematics(robot.model, data, q)
            points.append(np.array([f.translation for f in data.oMf]) + offsets[n])
    if robot.visual_model.ngeoms and hasattr(robot.visual_model.geometryObjects[0].geometry, "vertices"):
        visuals = robot.visual_model
        geometry_data = visuals.createData()
        for n, r in results.items():  # every vertex of every mesh, as Pinocchio loaded it, now and then
            for q in r.q[:: max(1, len(r.q) // 5)]:
                pin.framesForwardKinematics(robot.model, data, q)
                pin.updateGeometryPlacements(robot.model, data, visuals, geometry_data)
                for obj, M in zip(visuals.geometryObjects, geometry_data.oMg, strict=True):
                    points.append(np.asarray(obj.geometry.vertices()) @ M.rotation.T + M.translation + offsets[n])
    camera = _look_at(eye, np.vstack(points))
    assert camera[:, 2].min() > 0.01  # in front of the camera
    tan_v = np.tan(np.radians(fov) / 2)
    assert np.abs(camera[:, 1] / camera[:, 2]).max() < tan_v  # within the field of view, up and down
    assert np.abs(camera[:, 0] / camera[:, 2]).max() < tan_v * 16 / 9  # and across a 16:9 window
    # and the scene fills the view: not a speck in the middle
    assert (
        max(
            np.abs(camera[:, 1] / camera[:, 2]).max() / tan_v,
            np.abs(camera[:, 0] / camera[:, 2]).max() / (tan_v * 16 / 9),
        )
        > 0.6
    )


def test_robot_without_visuals_is_drawn_from_its_kinematics_with_a_warning(yasukawa_run):
    _, robot, results = yasukawa_run
    bare = Robot("bare", robot.source, robot.model, pin.GeometryModel(), pin.GeometryModel(), robot.q_reference)
    with pytest.warns(UserWarning, match="no <visual>"):
        page = view.html(bare, results)
    commands = _commands(page)
    objects = {c["path"]: c for c in commands if c["type"] == "set_object"}
    name = next(iter(results))
    arm = {
        p.rsplit("/", 1)[1]: c["object"]["geometries"][0] for p, c in objects.items() if f"/{name}/arm/visuals/" in p
    }
    cylinders = {k: g for k, g in arm.items() if g["type"] == "CylinderGeometry"}
    spheres = {k: g for k, g in arm.items() if g["type"] == "SphereGeometry"}
    assert len(spheres) == 3  # one on each joint
    # two links of the DH arm: joint 2 to joint 3 (a2 = 0.4318 m) and joint 3 to the tool (0.6156 m)
    assert sorted(round(g["height"], 4) for g in cylinders.values()) == [0.4318, 0.6156]
    (forearm,) = [k for k, g in cylinders.items() if round(g["height"], 4) == 0.6156]
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    clip = {a["path"]: a["clip"] for a in anim["animations"]}[f"/meshcat/robots/{name}/arm/visuals/{forearm}"]
    (position,) = [tr for tr in clip["tracks"] if tr["name"] == ".position"]
    rows = view.replay_rows(results[name].t)
    middle = np.array([np.mean(_dh_points(q), axis=0) for q in results[name].q[rows]])  # the forearm's centre
    np.testing.assert_allclose(np.array([k["value"] for k in position["keys"]]), middle, atol=1e-9)


def test_title_and_legend_are_on_the_page(yasukawa_run):
    _, robot, results = yasukawa_run
    page = view.html(robot, results, title="torque limit 50 N·m & 10 % payload <test>")
    assert '<div id="title">torque limit 50 N·m &amp; 10 % payload &lt;test&gt;</div>' in page
    assert "<title>gvc-pin: torque limit 50 N·m &amp; 10 % payload &lt;test&gt;</title>" in page
    legend = page[page.index('<div id="legend">') : page.index("</div>", page.index('<div id="legend">'))]
    for i, name in enumerate(results):
        assert f'<span style="background:{style(name, i).color}"></span>{style(name, i).label}' in legend
    default = view.html(robot, results)  # without one: the robot and the controllers
    assert (
        f'<div id="title">{robot.name}: {" vs ".join(style(n, i).label for i, n in enumerate(results))}</div>'
        in default
    )


_FAKE_BROWSER = """
exports = undefined;  // node runs this file as a module: the viewer then defines MeshCat as a global
module = undefined;
// just enough of a browser for the meshcat viewer to build its scene: a DOM and a WebGL context that
// accept everything and draw nothing
function element() {
  return new Proxy(function () {}, {
    get: (target, key) => {
      if (key === Symbol.toPrimitive) return () => "";
      if (key === "getContext") return (kind) => (kind === "2d" ? element() : gl);
      if (["width", "height", "offsetWidth", "clientWidth", "clientHeight"].includes(key)) return 256;
      if (key === "measureText") return () => ({width: 100});
      return element();
    },
    apply: () => element(),
    construct: () => element(),
    set: () => true,
  });
}
var gl = new Proxy({}, {
  get: (target, key) => {
    if (typeof key !== "string") return undefined;
    if (key === "getParameter")  // VERSION, SHADING_LANGUAGE_VERSION; SCISSOR_BOX, VIEWPORT; the rest
      return (p) => (p === 7938 || p === 35724 ? "WebGL 1.0" : p === 3088 || p === 2978 ? [0, 0, 256, 256] : 16);
    if (key === "getShaderPrecisionFormat") return () => ({precision: 23, rangeMin: 127, rangeMax: 127});
    if (key === "getContextAttributes") return () => ({alpha: true, antialias: true});
    if (key === "getExtension") return () => null;
    if (key === "getSupportedExtensions") return () => [];
    if (key === "getShaderParameter" || key === "getProgramParameter")
      return (object, p) => (p === 35718 || p === 35721 ? 0 : true);  // no active uniforms or attributes
    if (key === "getProgramInfoLog" || key === "getShaderInfoLog") return () => "";
    if (key === "getAttribLocation" || key === "getUniformLocation") return () => 0;
    if (key === "canvas") return element();
    return () => ({});
  },
});
var window = globalThis;
globalThis.self = globalThis;
globalThis.document = element();
globalThis.navigator = {userAgent: "node", platform: "linux", vendor: "", language: "en", appVersion: "5.0"};
for (const name of ["HTMLElement", "HTMLCanvasElement", "HTMLImageElement", "HTMLVideoElement", "ImageBitmap",
                    "OffscreenCanvas", "Worker", "Blob"]) globalThis[name] = function () {};
globalThis.URL = {createObjectURL: () => ""};
globalThis.requestAnimationFrame = () => 0;
globalThis.addEventListener = () => {};
globalThis.innerWidth = 1280;
globalThis.innerHeight = 720;
globalThis.devicePixelRatio = 1;
globalThis.location = {hash: "", host: "", protocol: "file:"};
"""


def _stl(path: Path, vertices: np.ndarray) -> None:
    """A binary STL file of the tetrahedron on four ``vertices``."""
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    body = b"".join(np.r_[np.zeros(3), vertices[list(f)].ravel()].astype("<f4").tobytes() + b"\0\0" for f in faces)
    path.write_bytes(b"\0" * 80 + np.uint32(len(faces)).tobytes() + body)


_MESH_ARM = """<?xml version="1.0"?>
<robot name="meshes">
  <link name="base"><visual><geometry><mesh filename="{base}"/></geometry></visual></link>
  <link name="upper">
    <inertial><mass value="1"/><origin xyz="0.2 0 0"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="{link}"/></geometry></visual>
  </link>
  <link name="lower">
    <inertial><mass value="1"/><origin xyz="0.2 0 0"/>
      <inertia ixx="0.01" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="{link}"/></geometry></visual>
  </link>
  <link name="tool"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.1"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="lower"/><child link="tool"/><origin xyz="0.4 0 0"/></joint>
</robot>
"""


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_page_runs_in_the_meshcat_viewer_and_shares_each_mesh(tmp_path):
    """The page's scripts (meshcat's viewer and ours) run by node on a stand-in DOM and WebGL: every
    object made of a mesh file that the page holds once shows that mesh (the same three.js geometry,
    its triangles read from the file), and each label has its strip of text."""
    _stl(tmp_path / "base.stl", np.array([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0, 0.1, 0], [0, 0, 0.1]]))
    _stl(tmp_path / "link.stl", np.array([[0, -0.03, -0.03], [0.4, 0, 0], [0, 0.03, -0.03], [0, 0, 0.04]]))
    urdf = tmp_path / "meshes.urdf"
    urdf.write_text(_MESH_ARM.format(base=tmp_path / "base.stl", link=tmp_path / "link.stl"))
    robot = load_robot(urdf)
    results = _many(run(robot, default_scenario(robot).with_(duration=0.2)), 3)
    page = view.html(robot, results)
    shared = _shared(page)
    assert len(shared) == 3 * 5 - 2  # 3 arms of 3 objects, 3 ghosts of 2: two mesh files
    scripts = re.findall(r"<script>\n(.*?)</script>", page, flags=re.S)
    check = """
const mesh = (path) =>
  viewer.scene_tree.find(path.split("/").filter((x) => x.length > 0).concat(["<object>"])).object;
const paths = Object.keys(viewer.scene_tree.find(["meshcat", "robots"]).children).flatMap((name) =>
  ["arm", "desired"].flatMap((part) =>
    Object.keys(viewer.scene_tree.find(["meshcat", "robots", name, part, "visuals"]).children).map(
      (visual) => `/meshcat/robots/${name}/${part}/visuals/${visual}`)));
const result = {objects: {}, labels: {}};
for (const path of paths) {
  const object = mesh(path);
  result.objects[path] = {
    triangles: object.geometry.attributes.position ? object.geometry.attributes.position.count / 3 : 0,
    same_as_source: path in shared ? object.geometry === mesh(shared[path]).geometry : null,
    colour: object.material.color.getHex(),
  };
}
for (const name of Object.keys(viewer.scene_tree.find(["meshcat", "robots"]).children)) {
  const label = mesh(`/meshcat/robots/${name}/label`);
  result.labels[name] = {corners: label.geometry.attributes.position.count, uv: label.geometry.attributes.uv.count,
                         text: label.material.map !== null};
}
console.log(JSON.stringify(result));
"""
    js = tmp_path / "page.js"
    js.write_text(_FAKE_BROWSER + scripts[0] + "\n" + scripts[1] + f"const shared = {json.dumps(shared)};" + check)
    done = subprocess.run([NODE, str(js)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    assert len(result["objects"]) == 3 * 5
    for path, seen in result["objects"].items():
        assert seen["triangles"] == 4, path  # a tetrahedron from its STL file, shared or not
        assert seen["same_as_source"] in ((True,) if path in shared else (None,)), path
    assert len({seen["colour"] for path, seen in result["objects"].items() if "/arm/" in path}) >= 3
    assert result["labels"] == {n: {"corners": 4, "uv": 4, "text": True} for n in results}


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_paper_page_runs_in_the_meshcat_viewer_paused_with_its_camera(yasukawa_run, tmp_path):
    out, _, results = yasukawa_run
    page = (out / "animation.html").read_text()
    eye, fov = _camera(_commands(page))
    scripts = re.findall(r"<script>\n(.*?)</script>", page, flags=re.S)
    check = """
const camera = viewer.camera;
console.log(JSON.stringify({position: camera.position.toArray(), fov: camera.fov, labels:
  Object.keys(viewer.scene_tree.find(["meshcat", "robots"]).children)}));
"""
    js = tmp_path / "page.js"
    browser = _FAKE_BROWSER.replace('hash: ""', 'hash: "#t=0.35"')  # the screenshot's address: paused
    js.write_text(browser + scripts[0] + "\n" + scripts[1] + check)
    done = subprocess.run([NODE, str(js)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-3000:]
    result = json.loads(done.stdout.strip().splitlines()[-1])
    x, y, z = result["position"]  # the viewer's camera, y-up, where the page put it
    np.testing.assert_allclose([x, -z, y], eye, rtol=1e-6)
    assert result["fov"] == fov and result["labels"] == list(results)


def test_human_size():
    from gvc_pin.results import human_size

    assert human_size(812) == "812 B"
    assert human_size(3_400) == "3.4 kB"
    assert human_size(12_345_678) == "12.3 MB"
    assert human_size(999_999) == "1.0 MB"
    assert human_size(56_000_000_000) == "56.0 GB"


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


def _start_view(tmp_path: Path, *extra: str, robot: str = str(URDF)) -> tuple[subprocess.Popen, str, int]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "gvc_pin.cli", robot, "--duration", "0.5", "--out", str(tmp_path), "--view", *extra],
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
    proc, url, server = _start_view(tmp_path, "--html")
    try:
        assert server in _children(proc.pid) and _alive(server)
        assert "meshcat.servers.zmqserver" in Path(f"/proc/{server}/cmdline").read_text()
        with urllib.request.urlopen(url, timeout=10) as response:
            live = response.read().decode("utf-8")
        assert "MeshCat.Viewer" in live and "viewer.connect()" in live
        # the legend and title of the HTML page
        html_page = (tmp_path / "animation.html").read_text()
        for part in ("legend", "title"):
            start = html_page.index(f'<div id="{part}">')
            assert html_page[start : html_page.index("</div>", start)] in live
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


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc to see processes")
def test_view_goes_on_after_browsers_leave_while_a_stock_arm_loads(tmp_path):
    """Tabs closed while the scene (ur5's meshes) is still arriving: the server writes a few lines for
    each, which filled the pipe nobody read after some 30 tabs and froze server and replay."""
    import asyncio

    import tornado.websocket

    pytest.importorskip("example_robot_data")
    proc, url, server = _start_view(tmp_path, "--no-plots", robot="ur5")
    ws_url = url.replace("http://", "ws://").replace("/static/", "/")

    async def leave_mid_load() -> None:
        ws = await tornado.websocket.websocket_connect(ws_url, connect_timeout=10)
        for _ in range(3):  # the first objects of the scene (meshes), then the tab is gone: no close handshake
            assert await asyncio.wait_for(ws.read_message(), 10) is not None
        ws.protocol.stream.close()

    async def watch() -> tuple[dict[str, int], dict[str, str]]:
        ws = await tornado.websocket.websocket_connect(ws_url, connect_timeout=10)
        counts: dict[str, int] = {}
        geometry: dict[str, str] = {}  # path of each arm's or ghost's visual -> its geometry's type
        try:
            while counts.get("set_transform", 0) < 1500:  # the whole scene, then the replay's poses
                message = await asyncio.wait_for(ws.read_message(), 10)
                assert message is not None, "the server closed the connection"
                command = umsgpack.unpackb(message)
                counts[command["type"]] = counts.get(command["type"], 0) + 1
                if command["type"] == "set_object" and "/visuals/" in command["path"]:
                    geometry[command["path"]] = command["object"]["geometries"][0]["type"]
        finally:
            ws.close()
        return counts, geometry

    async def visit() -> tuple[dict[str, int], dict[str, str]]:
        for _ in range(80):
            await leave_mid_load()
        return await watch()

    try:
        counts, geometry = asyncio.run(visit())
        assert _alive(server) and proc.poll() is None
        n_objects = 2 * (2 * 7 - 1) + 2 * 2 + 2 + 2  # arms and ghosts, paths, labels, floor and camera
        assert counts["set_object"] >= n_objects and len(geometry) == 2 * (2 * 7 - 1)
        # each of ur5's 7 mesh files comes once; the page hands it to the other arm and the ghosts
        carriers = {p for p, kind in geometry.items() if kind.startswith("_meshfile")}
        assert len(carriers) == 7
        with urllib.request.urlopen(url, timeout=10) as response:
            shared = _shared(response.read().decode("utf-8"))
        assert set(shared) == set(geometry) - carriers and set(shared.values()) == carriers
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
    assert not _alive(server)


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
