"""3-D view of a run: a meshcat live view and a self-contained HTML replay of every controller.

The last module of the data flow robot -> ... -> result -> view: it reads a :class:`~gvc_pin.robot.Robot`
(model and visual geometry), :class:`~gvc_pin.simulate.SimulationResult` rows (``t``, ``q``, ``q_des``)
and each controller's label and colour (:func:`gvc_pin.controllers.style`); it never calls the simulator
and names no controller.

The scene, one meshcat tree for both the live view and the HTML page::

    /meshcat/robots/<controller>/arm           the arm at the simulated θ (Pinocchio MeshcatVisualizer)
    /meshcat/robots/<controller>/desired       a translucent ghost at θ_d
    /meshcat/robots/<controller>/paths/actual  the end-effector path of the run
    /meshcat/robots/<controller>/paths/desired the end-effector path of θ_d
    /meshcat/robots/<controller>/label         the controller's label

with one copy per controller, side by side along the y axis in run order (the first on the left), the
whole scene centred on the world origin, where the camera looks.
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from html import escape
from importlib import resources
from pathlib import Path
from string import Template
from typing import Any, ClassVar, TextIO

import coal
import numpy as np
import pinocchio as pin

with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.animation
    import meshcat.geometry as mg
    import umsgpack
    from meshcat.visualizer import ViewerWindow
    from pinocchio.visualize import MeshcatVisualizer

from .controllers import style
from .result import SimulationResult
from .robot import Robot
from .taskspace import frame_path

DESIRED_COLOR = (0.35, 0.35, 0.40)
"""Colour of the desired end-effector path; the ghost is a lighter shade of it."""
GHOST_RGBA = (0.50, 0.53, 0.60, 0.40)
FPS = 50.0
"""Target frame rate of the replay (the exact rate divides the simulation's)."""
MAX_PATH_POINTS = 2000
"""Paths of longer runs use every k-th recorded row (the page stays small)."""
EXTENT_ROWS = 100
"""At most this many rows of each run are posed to find the box the arms sweep."""
FOV = 40.0
"""Vertical field of view of the camera (degrees)."""
ASPECT = 16 / 9
"""Window shape the camera frames the scene for (width / height)."""
ELEVATION = float(np.arctan(0.5))
"""The camera looks from +x, this far (about 27°) above the horizon."""
VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
"""The meshcat viewer (three.js and all) that meshcat ships; inlined into the HTML page."""


def _asset(name: str) -> str:
    """A file of ``gvc_pin/assets``: the pages' HTML templates (``string.Template``), their style and
    scripts, the live view's server."""
    return (resources.files("gvc_pin") / "assets" / name).read_text(encoding="utf-8")


def rgb(color: str) -> tuple[float, float, float]:
    """``"#d95319"`` as (r, g, b) in [0, 1]."""
    match = re.fullmatch(r"#?([0-9a-fA-F]{2})([0-9a-fA-F]{2})([0-9a-fA-F]{2})", color.strip())
    if match is None:
        raise ValueError(f"color must be a hex colour like '#d95319', got {color!r}")
    r, g, b = (int(h, 16) / 255 for h in match.groups())
    return r, g, b


# ---------------------------------------------------------------------------------------------------
# Pure functions on arrays


def end_effector_frame(model: pin.Model) -> int:
    """Index of the end-effector frame: the model's last frame (robots/yasukawa.urdf's ``tool``)."""
    return model.nframes - 1


def motion_yaw(paths: list[np.ndarray]) -> float:
    """The turn ψ about the vertical that puts the arms' horizontal motion across the camera's
    line of sight (the camera looks along x, the screen's horizontal is y): 0 when the
    end-effector ``paths`` (rows of world points) move more along y than along x, else the angle
    that turns their principal horizontal direction onto y. A planar arm swinging in the x-z
    plane turns by 90°, and its motion shows."""
    xy = np.concatenate([p[:, :2] for p in paths]) if paths else np.zeros((0, 2))
    if len(xy) < 2:
        return 0.0
    spread = np.cov((xy - xy.mean(axis=0)).T)
    if spread[0, 0] <= spread[1, 1]:
        return 0.0
    w, V = np.linalg.eigh(spread)
    dx, dy = V[:, np.argmax(w)]
    return float(np.arctan2(dx, dy))


def _yawed(points: np.ndarray, yaw: float) -> np.ndarray:
    """Points turned by ``yaw`` about the vertical."""
    c, s = np.cos(yaw), np.sin(yaw)
    return points @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]).T


def replay_rows(t: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Rows of a recorded time grid ``t`` shown by a replay at about ``fps`` frames per second:
    every k-th row, with k the integer nearest the ratio of rates, and always the last row."""
    if len(t) < 2:
        return np.arange(len(t))
    dt = float(np.median(np.diff(t)))
    stride = max(1, round(1.0 / (fps * dt)))
    rows = np.arange(0, len(t), stride)
    return rows if rows[-1] == len(t) - 1 else np.append(rows, len(t) - 1)


def floor_grid(lo: np.ndarray, hi: np.ndarray, reach: float) -> np.ndarray:
    """End points (2 m rows, 3 columns) of the line segments of a floor grid at height lo[2] that covers
    the box [lo, hi] in x and y, with a round spacing near a quarter of ``reach``."""
    steps = np.array([0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0])
    step = float(steps[np.argmin(np.abs(np.log(steps / (reach / 4))))])
    xs = step * np.arange(np.floor(lo[0] / step), np.ceil(hi[0] / step) + 1)
    ys = step * np.arange(np.floor(lo[1] / step), np.ceil(hi[1] / step) + 1)
    z = lo[2]
    along_y = [[(x, ys[0], z), (x, ys[-1], z)] for x in xs]
    along_x = [[(xs[0], y, z), (xs[-1], y, z)] for y in ys]
    return np.array(along_y + along_x, dtype=float).reshape(-1, 3)


def tube(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a tube of ``radius`` around a polyline (WebGL draws lines 1 px wide)."""
    p = np.asarray(points, dtype=float)
    keep = np.r_[True, np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9]
    p = p[keep]
    if len(p) < 2:
        p = np.vstack([p[:1], p[:1] + np.array([0.0, 0.0, 1e-6])])
    tangent = np.gradient(p, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    # a normal that turns smoothly along the path: project a fixed axis, fall back where parallel
    ref = np.where(np.abs(tangent[:, 2:3]) < 0.9, [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]])
    n1 = np.cross(tangent, ref)
    n1 /= np.linalg.norm(n1, axis=1, keepdims=True)
    n2 = np.cross(tangent, n1)
    angles = 2 * np.pi * np.arange(sides) / sides
    ring = np.cos(angles)[None, :, None] * n1[:, None, :] + np.sin(angles)[None, :, None] * n2[:, None, :]
    vertices = (p[:, None, :] + radius * ring).reshape(-1, 3)
    i = np.arange(len(p) - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    a, b, c, d = i + j, i + (j + 1) % sides, i + sides + j, i + sides + (j + 1) % sides
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([b, d, c], -1)], axis=1).reshape(-1, 3)
    return vertices, faces


def skeleton(model: pin.Model, radius: float | None = None) -> pin.GeometryModel:
    """Stand-in visuals for a robot without ``<visual>`` elements, drawn from its kinematics: a
    cylinder along each link, from its parent joint's origin to its joint's origin (and from the last
    joint to the end-effector frame), and a sphere on each joint. ``radius`` (of the cylinders; the
    spheres are 1.6 times as large) defaults to 2.5 % of the summed link lengths."""
    links = [(int(model.parents[j]), model.jointPlacements[j].translation.copy()) for j in range(1, model.njoints)]
    tool = model.frames[end_effector_frame(model)]
    links.append((int(tool.parentJoint), tool.placement.translation.copy()))
    links = [(parent, t) for parent, t in links if np.linalg.norm(t) > 1e-9]
    if radius is None:
        total = sum(float(np.linalg.norm(t)) for _, t in links)
        radius = 0.025 * total if total > 0 else 0.02
    geometry = pin.GeometryModel()
    z = np.array([0.0, 0.0, 1.0])
    for i, (parent, t) in enumerate(links):
        length = float(np.linalg.norm(t))
        R = pin.Quaternion.FromTwoVectors(z, t / length).matrix()  # the cylinder's axis (z) along the link
        obj = pin.GeometryObject(f"link_{i}", parent, pin.SE3(R, t / 2), coal.Cylinder(radius, length))
        geometry.addGeometryObject(obj)
    for j in range(1, model.njoints):
        obj = pin.GeometryObject(f"joint_{j}", j, pin.SE3.Identity(), coal.Sphere(1.6 * radius))
        geometry.addGeometryObject(obj)
    return geometry


def visual_points(model: pin.Model, visual: pin.GeometryModel, q_rows: np.ndarray) -> np.ndarray:
    """World points that bound the robot at each row of ``q_rows``: every frame's origin and the 8 corners
    of every visual's box (its geometry's local bounding box, or its origin when it has none)."""
    corners = []
    for obj in visual.geometryObjects:
        try:
            obj.geometry.computeLocalAABB()
            lo, hi = np.asarray(obj.geometry.aabb_local.min_), np.asarray(obj.geometry.aabb_local.max_)
        except Exception:  # no geometry to measure: its origin stands for it
            lo = hi = np.zeros(3)
        corners.append(np.array([[(hi if (k >> a) & 1 else lo)[a] for a in range(3)] for k in range(8)]))
    data, geometry_data = model.createData(), visual.createData()
    out: list[np.ndarray] = []
    for q in q_rows:
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, visual, geometry_data)
        out.extend(f.translation for f in data.oMf)
        for M, c in zip(geometry_data.oMg, corners, strict=True):
            out.extend(c @ M.rotation.T + M.translation)
    return np.array(out).reshape(-1, 3)


def camera_distance(points: np.ndarray, direction: np.ndarray, fov: float = FOV, aspect: float = ASPECT) -> float:
    """Distance from the origin, along the unit vector ``direction``, of a camera that looks at the
    origin (world z up) and sees every point within its vertical ``fov`` (degrees) and ``aspect``."""
    d = np.asarray(direction, dtype=float)
    right = np.cross(-d, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -d)
    tan_v = np.tan(np.radians(fov) / 2)
    p = np.asarray(points, dtype=float)
    # a point at depth D - p·d is seen when its offsets from the view axis are at most depth · tan
    need = p @ d + np.maximum(np.abs(p @ right) / (tan_v * aspect), np.abs(p @ up) / tan_v)
    return float(need.max())


# ---------------------------------------------------------------------------------------------------
# meshcat objects that the Python package does not have but its viewer draws

TEXT_BAND = (84, 148)
"""Rows (of 256, from the top) of the viewer's text canvas that hold the text: a label shows only them."""


class _TextTexture(mg.Texture):
    """The viewer's ``_text`` texture: ``text`` drawn on a 256 x 256 canvas, centred on row 128."""

    def __init__(self, text: str, font_size: int = 44, font_face: str = "sans-serif"):
        super().__init__()
        self.text, self.font_size, self.font_face = text, font_size, font_face

    def lower(self, object_data: Any) -> dict:
        return {
            "uuid": self.uuid,
            "type": "_text",
            "text": self.text,
            "font_size": self.font_size,
            "font_face": self.font_face,
        }


class _Strip(mg.Geometry):
    """A ``width`` x ``height`` rectangle in its x-y plane, centred on its origin, textured with the
    :data:`TEXT_BAND` rows of a text canvas (so the text keeps its shape for height = width / 4)."""

    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data: Any) -> dict:
        w, h = self.width / 2, self.height / 2
        top, bottom = (1 - TEXT_BAND[0] / 256, 1 - TEXT_BAND[1] / 256)  # texture v runs bottom-up
        position = np.array([[-w, -h, 0], [w, -h, 0], [w, h, 0], [-w, h, 0]], dtype=np.float32)
        uv = np.array([[0, bottom], [1, bottom], [1, top], [0, top]], dtype=np.float32)
        faces = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
        return {
            "uuid": self.uuid,
            "type": "BufferGeometry",
            "data": {
                "attributes": {"position": mg.pack_numpy_array(position.T), "uv": mg.pack_numpy_array(uv.T)},
                "index": mg.pack_numpy_array(faces.T),
            },
        }


def _hex(colour: Sequence[float] | np.ndarray) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in colour[:3])
    return (r << 16) + (g << 8) + b


def _recoloured(geometry: pin.GeometryModel, rgba_of: Any) -> pin.GeometryModel:
    """A copy of a visual model whose objects (meshes too) get the colour ``rgba_of(object)``."""
    copy = geometry.copy()
    for obj in copy.geometryObjects:
        obj.meshColor = np.asarray(rgba_of(obj), dtype=float)
        obj.overrideMaterial = True  # else meshes (.dae) keep their own materials
    return copy


class _Visualizer(MeshcatVisualizer):
    """Pinocchio's MeshcatVisualizer with mesh files sent as plain geometry, so that meshes take their
    geometry object's colour like primitives do (the meshcat viewer ignores a material sent with a
    Collada object, and a set_property colour fails on multi-material meshes)."""

    _LOADERS: ClassVar[dict[str, Any]] = {
        ".dae": mg.DaeMeshGeometry,
        ".stl": mg.StlMeshGeometry,
        ".obj": mg.ObjMeshGeometry,
    }

    def loadMeshFromFile(self, geometry_object: pin.GeometryObject) -> Any:
        loader = self._LOADERS.get(Path(geometry_object.meshPath).suffix.lower())
        if loader is None:
            return super().loadMeshFromFile(geometry_object)
        return loader.from_file(geometry_object.meshPath)


# ---------------------------------------------------------------------------------------------------
# The scene


@dataclass(frozen=True)
class _Copy:
    arm: MeshcatVisualizer
    ghost: MeshcatVisualizer
    q: np.ndarray
    q_des: np.ndarray


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The robot's visuals, or (with a warning) its :func:`skeleton` when it has none."""
    if robot.visual_model is not None and robot.visual_model.ngeoms > 0:
        return robot.visual_model
    warnings.warn(
        f"robot {robot.name} has no <visual> geometry; the 3-D view draws its links as cylinders between joint origins",
        UserWarning,
        stacklevel=3,
    )
    return skeleton(robot.model)


def _sample(rows: np.ndarray, at_most: int) -> np.ndarray:
    return rows if len(rows) <= at_most else rows[np.unique(np.linspace(0, len(rows) - 1, at_most).round().astype(int))]


class Scene:
    """Every controller's run side by side in one meshcat viewer (live or recording).

    ``viewer`` is a ``meshcat.Visualizer``; :meth:`show` puts every copy at row ``k`` of its
    result (the arm at θ, its ghost at θ_d). ``offsets`` holds each copy's base position, ``labels``
    each label's centre (world) and size, ``yaw`` the turn of every copy about the vertical
    (:func:`motion_yaw`), ``bounds`` the box of everything drawn (centred on the origin) and
    ``camera`` the camera's world position (it looks at the origin).
    """

    def __init__(self, viewer: meshcat.Visualizer, robot: Robot, results: Mapping[str, SimulationResult]):
        if not results:
            raise ValueError("results is empty; give at least one controller's SimulationResult")
        self.viewer, self.robot = viewer, robot
        self.results = dict(results)
        self.styles = {name: style(name, i) for i, name in enumerate(self.results)}
        self.visual = visual_model(robot)
        self.t = max((r.t for r in self.results.values()), key=len)
        model = robot.model

        # every arm turned about the vertical so that its motion runs across the camera's view
        sampled = [
            q_rows[_sample(replay_rows(r.t), EXTENT_ROWS)] for r in self.results.values() for q_rows in (r.q, r.q_des)
        ]
        self.yaw = motion_yaw([frame_path(model, q_rows) for q_rows in sampled])
        # the box one arm sweeps (its meshes and both motions), in its own (turned) base frame
        points = [_yawed(visual_points(model, self.visual, q_rows), self.yaw) for q_rows in sampled]
        arm_lo, arm_hi = np.min([p.min(axis=0) for p in points], axis=0), np.max([p.max(axis=0) for p in points], 0)
        self.reach = float(max(np.max(np.abs(np.r_[arm_lo, arm_hi])), 0.1))
        pad = 0.15 * self.reach
        spacing = float(arm_hi[1] - arm_lo[1]) + 2 * pad

        # labels above the arms, never wider than the gap between two arms' centres
        width = min(0.9 * spacing, 0.7 * self.reach)
        label_z = float(arm_hi[2]) + 0.05 * self.reach + width / 8
        n = len(self.results)
        ys = [(i - (n - 1) / 2) * spacing - (arm_lo[1] + arm_hi[1]) / 2 for i in range(n)]
        lo = np.array([arm_lo[0], min(ys) + arm_lo[1], arm_lo[2]])
        hi = np.array([arm_hi[0], max(ys) + arm_hi[1], label_z + width / 8])
        lo[1], hi[1] = min(lo[1], ys[0] - width / 2), max(hi[1], ys[-1] + width / 2)
        centre = (lo + hi) / 2
        self.offsets = {name: np.array([0.0, y, 0.0]) - centre for name, y in zip(self.results, ys, strict=True)}
        self.labels = {name: (np.array([0.0, 0.0, label_z]) + o, width, width / 4) for name, o in self.offsets.items()}
        self.bounds = (lo - centre, hi - centre)
        self.floor = self.bounds[0][2]

        self.copies = [self._add_copy(name, r) for name, r in self.results.items()]
        self._set_stage()
        self.show(0)

    # -- building
    def _add_copy(self, name: str, result: SimulationResult) -> _Copy:
        model = self.robot.model
        root = f"robots/{name}"
        colour = np.array(rgb(self.styles[name].color))

        def arm_colour(obj: pin.GeometryObject) -> tuple[float, ...]:
            shade = 1.0 if obj.parentJoint % 2 else 0.75  # alternate links a little darker
            return (*(colour * shade), 1.0)

        arm = _Visualizer(model, None, _recoloured(self.visual, arm_colour))
        arm.initViewer(viewer=self.viewer)
        arm.loadViewerModel(rootNodeName=f"{root}/arm")
        ghost_model = _recoloured(self.visual, lambda _: GHOST_RGBA)
        for obj in [o for o in ghost_model.geometryObjects if o.parentJoint == 0]:
            ghost_model.removeGeometryObject(obj.name)  # the fixed base: where the arm's is
        for obj in ghost_model.geometryObjects:
            obj.meshScale = 1.03 * obj.meshScale  # a shell a little larger than the arm: no z-fighting
        ghost = _Visualizer(model, None, ghost_model)
        ghost.initViewer(viewer=self.viewer)
        ghost.loadViewerModel(rootNodeName=f"{root}/desired")

        radius = 0.006 * self.reach
        n = len(result.t)
        rows = np.unique(np.r_[np.arange(0, n, max(1, n // MAX_PATH_POINTS)), n - 1])
        frame = model.getFrameId(result.frame) if result.frame and model.existFrame(result.frame) else None
        for path_name, q_rows, path_colour in (("actual", result.q, colour), ("desired", result.q_des, DESIRED_COLOR)):
            vertices, faces = tube(frame_path(model, q_rows[rows], frame), radius)  # the run's task-space frame
            self.viewer[f"{root}/paths/{path_name}"].set_object(
                mg.TriangularMeshGeometry(vertices, faces), mg.MeshBasicMaterial(color=_hex(path_colour))
            )

        centre, width, height = self.labels[name]
        self.viewer[f"{root}/label"].set_object(
            _Strip(width, height),
            mg.MeshBasicMaterial(map=_TextTexture(self.styles[name].label), transparent=True, depthWrite=False),
        )
        # the strip's x (text right) along +y, its y (text up) along +z: it faces a camera on +x
        # (in the copy's frame, which is turned by the yaw: the label turns back)
        turn = pin.utils.rpyToMatrix(0.0, 0.0, self.yaw)
        label = np.eye(4)
        label[:3, :3] = turn.T @ np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        label[:3, 3] = turn.T @ (centre - self.offsets[name])
        self.viewer[f"{root}/label"].set_transform(label)
        self.viewer[root].set_transform(pin.SE3(turn, self.offsets[name]).homogeneous)
        return _Copy(arm, ghost, result.q, result.q_des)

    def _set_stage(self) -> None:
        """A light background, a floor grid under the lowest point, no world axes (no robot stands at the
        origin) and a 40° camera on +x, a little above, that frames the whole box in a 16:9 window."""
        viewer = self.viewer
        viewer["/Background"].set_property("top_color", [0.96, 0.96, 0.98])
        viewer["/Background"].set_property("bottom_color", [0.78, 0.80, 0.85])
        viewer["/Axes"].set_property("visible", False)
        lo, hi = self.bounds
        viewer["/Grid"].set_property("visible", False)  # 20 m wide: a floor under the scene instead
        floor_lo = np.array([lo[0], lo[1], self.floor])
        viewer["floor"].set_object(
            mg.LineSegments(
                mg.PointsGeometry(floor_grid(floor_lo, hi, self.reach).T), mg.LineBasicMaterial(color=0x9A9AA5)
            )
        )
        # the orbit controls turn about the world origin and the camera looks at it: the scene is centred
        viewer["/Cameras/default"].set_transform(np.eye(4))
        room = np.array([0.0, 0.0, 0.08 * (hi[2] - lo[2])])  # for the title above and the legend below
        corners = np.array([[(hi + room if (k >> a) & 1 else lo - room)[a] for a in range(3)] for k in range(8)])
        direction = np.array([np.cos(ELEVATION), 0.0, np.sin(ELEVATION)])
        distance = 1.05 * camera_distance(corners, direction, FOV * 0.95)  # a margin round the box
        self.camera = distance * direction
        viewer["/Cameras/default/rotated"].set_object(
            mg.PerspectiveCamera(fov=FOV, near=0.01, far=max(100.0, 10 * distance))
        )
        # the camera node is y-up: world (x, y, z) is (x, z, -y) there
        eye = self.camera
        viewer["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])

    # -- playing
    def show(self, k: int) -> None:
        """Every arm at row ``k`` of its result, every ghost at θ_d of row ``k`` (a shorter run, one that
        stopped early, holds its last row)."""
        for c in self.copies:
            row = min(k, len(c.q) - 1)
            c.arm.display(c.q[row])
            c.ghost.display(c.q_des[row])

    def animation(self, fps: float = FPS) -> meshcat.animation.Animation:
        """A meshcat animation of the rows :func:`replay_rows` picks.

        Keyframe times are the recorded times (key = t · fps frames at ``fps`` frames per second).
        """
        rows = replay_rows(self.t, fps)
        exact_fps = (len(rows) - 1) / (self.t[rows[-1]] - self.t[0]) if len(rows) > 1 else fps
        anim = meshcat.animation.Animation(default_framerate=exact_fps)
        for k in rows:
            frame = anim.at_frame(self.viewer, float((self.t[k] - self.t[0]) * exact_fps))
            with self._viewing(frame):
                self.show(int(k))
        return anim

    @contextlib.contextmanager
    def _viewing(self, viewer: Any) -> Iterator[None]:
        """Point every visualizer at ``viewer`` (an animation frame) for a while."""
        for c in self.copies:
            c.arm.viewer = c.ghost.viewer = viewer
        try:
            yield
        finally:
            for c in self.copies:
                c.arm.viewer = c.ghost.viewer = self.viewer


# ---------------------------------------------------------------------------------------------------
# The pages: the legend and title both show


def _legend(scene: Scene) -> str:
    items = [f'<span style="background:{escape(s.color)}"></span>{escape(s.label)}' for s in scene.styles.values()]
    items.append(f'<span style="background:#{_hex(DESIRED_COLOR):06x}"></span>desired (ghost and path)')
    return "end-effector paths:" + "".join(items)


def _heading(scene: Scene, title: str | None) -> str:
    if title:
        return title
    return f"{scene.robot.name}: {' vs '.join(s.label for s in scene.styles.values())}"


def _overlay(scene: Scene, title: str | None) -> str:
    """The title (top left) and legend (bottom left) over the 3-D pane, as HTML."""
    return f'<div id="title">{escape(_heading(scene, title))}</div>\n<div id="legend">{_legend(scene)}</div>'


# ---------------------------------------------------------------------------------------------------
# Each mesh once (both pages), and the self-contained HTML page


class _MeshShare:
    """Each mesh file's data in the first object made of it only: the others' ``set_object`` commands
    get an empty geometry instead, and ``shared`` maps their paths to the path of the object that
    carries the data. The page's script (``assets/share.js``) gives them that object's geometry."""

    def __init__(self) -> None:
        self.shared: dict[str, str] = {}
        self._first: dict[str, str] = {}  # digest of a mesh's format and data -> path of the object carrying it

    def lower(self, command: Any) -> dict:
        """``command.lower()``, its mesh data dropped when it was sent before."""
        data = command.lower()
        if data["type"] != "set_object":
            return data
        geometries = data["object"].get("geometries", [])
        if len(geometries) != 1 or geometries[0].get("type") not in ("_meshfile", "_meshfile_geometry"):
            return data
        mesh = geometries[0]
        payload = mesh["data"]
        payload = payload.encode("utf-8") if isinstance(payload, str) else bytes(getattr(payload, "data", payload))
        digest = hashlib.sha256(mesh["format"].encode("ascii") + b"\0" + payload).hexdigest()
        source = self._first.setdefault(digest, data["path"])
        if source != data["path"]:
            geometries[0] = {"uuid": mesh["uuid"], "type": "BufferGeometry", "data": {"attributes": {}}}
            self.shared[data["path"]] = source
        return data

    def script(self) -> str:
        """The JavaScript that installs the sharing on ``viewer`` (before any command arrives)."""
        pairs = ",\n".join(f"  {_js_string(p)}: {_js_string(s)}" for p, s in self.shared.items())
        return _asset("share.js").replace("SHARED", "{\n" + pairs + "\n}" if pairs else "{}")


class _RecordingWindow:
    """A meshcat window without a server: it keeps the packed commands, in order, each mesh file's
    data once (:class:`_MeshShare`)."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []
        self.meshes = _MeshShare()

    def send(self, command: Any) -> None:
        self.commands.append(umsgpack.packb(self.meshes.lower(command)))


def html(robot: Robot, results: Mapping[str, SimulationResult], fps: float = FPS, title: str | None = None) -> str:
    """A self-contained meshcat page replaying ``results`` (viewer JavaScript inlined, no network), with
    ``title`` (e.g. the run's conditions; default: the robot and the controllers) and a legend."""
    window = _RecordingWindow()
    viewer = meshcat.Visualizer(window=window)
    scene = Scene(viewer, robot, results)
    anim = scene.animation(fps)
    viewer.set_animation(anim, play=True, repetitions=1_000_000)
    viewer_js = VIEWER_JS.read_text(encoding="utf-8").replace("</script", "<\\/script")
    commands = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in window.commands)
    return Template(_asset("replay.html")).substitute(
        title=escape(f"gvc-pin: {_heading(scene, title)}"),
        css=_asset("overlay.css"),
        overlay=_overlay(scene, title),
        viewer_js=viewer_js,
        share=window.meshes.script(),
        commands=commands,
    )


def _js_string(text: str) -> str:
    """``text`` as a JavaScript string literal that is safe inside a <script> element."""
    body = text.replace("\\", "\\\\").replace('"', '\\"').replace("<", "\\u003c").replace("\n", "\\n")
    return f'"{body}"'


def write_html(
    robot: Robot,
    results: Mapping[str, SimulationResult],
    path: str | Path,
    fps: float = FPS,
    title: str | None = None,
) -> Path:
    """Write :func:`html` to ``path`` (e.g. ``results/animation.html``); ``results.human_size(path.stat().st_size)``
    tells its size."""
    path = Path(path)
    path.write_text(html(robot, results, fps, title), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------------
# The live view (its server: assets/meshcat_server.py)

LOCAL = "127.0.0.1"
"""Where the live view listens unless ``host`` says otherwise: this machine alone."""


class _ServerWindow(ViewerWindow):
    """A meshcat window on a server of our own: meshcat's server serving ``root`` (the live page and
    meshcat's viewer), its output written to ``log`` (never a pipe nobody reads, which fills up and
    stops the server when browsers come and go)."""

    def __init__(self, root: Path, log: Path, timeout: float = 60.0, host: str = LOCAL):
        self.log = log
        with open(log, "wb") as out:
            self.server_proc = subprocess.Popen(
                [sys.executable, "-u", "-c", _asset("meshcat_server.py"), str(root), host],
                stdin=subprocess.DEVNULL,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,  # a Ctrl-C reaches us, and we stop the server
            )
        try:
            self.zmq_url, self.web_url = _server_urls(self.server_proc, log, timeout)
            if host in ("0.0.0.0", "::", ""):  # every interface: talk to it on this machine
                self.zmq_url = re.sub(r"//[^:/]*:", f"//{LOCAL}:", self.zmq_url)
            self.connect_zmq()
        except BaseException:  # a Ctrl-C while it starts too
            self.server_proc.kill()
            self.server_proc.wait()
            raise
        self.meshes = _MeshShare()

    def send(self, command: Any) -> None:
        data = self.meshes.lower(command)
        self.zmq_socket.send_multipart([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])
        self.zmq_socket.recv()


def _server_urls(proc: subprocess.Popen, log: Path, timeout: float) -> tuple[str, str]:
    """The zmq and web URLs a starting meshcat server writes to its log."""
    deadline = time.monotonic() + timeout
    while True:
        text = log.read_text(encoding="utf-8", errors="replace")
        zmq_url = re.search(r"^zmq_url=(\S+)$", text, re.M)
        web_url = re.search(r"^web_url=(\S+)$", text, re.M)
        if zmq_url and web_url:
            return zmq_url.group(1), web_url.group(1)
        if proc.poll() is not None or time.monotonic() > deadline:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            tail = text.strip().splitlines()[-1:] or ["no output"]
            raise RuntimeError(f"the meshcat server did not start (exit code {proc.poll()}): {tail[0]}; see {log}")
        time.sleep(0.05)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def serve(
    robot: Robot,
    results: Mapping[str, SimulationResult],
    speed: float = 1.0,
    loops: int | None = None,
    stream: TextIO = sys.stdout,
    fps: float = 30.0,
    title: str | None = None,
    log: str | Path | None = None,
    host: str = LOCAL,
) -> None:
    """Start a meshcat server, print its URL and replay ``results`` at ``speed`` times real time,
    ``loops`` times (default: until Ctrl-C or SIGTERM). Its web page and ZMQ socket listen on
    ``host`` alone (default 127.0.0.1: this machine only). The page shows ``title`` and the
    legend of the HTML page; the server's output goes to ``log`` (default: a temporary file). The
    server process is always stopped before returning."""
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number, got {speed}")
    # Ctrl-C and SIGTERM end the replay, even where the shell started us with SIGINT ignored
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        with tempfile.TemporaryDirectory(prefix="gvc-pin-view-") as folder:
            root = Path(folder)
            shutil.copyfile(VIEWER_JS, root / "main.min.js")
            window = _ServerWindow(root, Path(log) if log else root / "meshcat.log", host=host)
            viewer = meshcat.Visualizer(window=window)
            try:
                scene = Scene(viewer, robot, results)
                page = Template(_asset("live.html")).substitute(
                    title=escape(f"gvc-pin: {_heading(scene, title)}"),
                    css=_asset("overlay.css"),
                    overlay=_overlay(scene, title),
                    share=viewer.window.meshes.script(),
                )
                (root / "index.html").write_text(page, encoding="utf-8")
                pid = viewer.window.server_proc.pid
                print(f"meshcat live view: {viewer.url()} (server pid {pid}); Ctrl-C stops", file=stream)
                stream.flush()
                _replay(scene, speed, loops, fps)
            finally:
                for sig in previous:
                    signal.signal(sig, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
                _stop(viewer)
    except KeyboardInterrupt:
        print("meshcat live view stopped", file=stream)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _replay(scene: Scene, speed: float, loops: int | None, fps: float) -> None:
    t0, t_end = float(scene.t[0]), float(scene.t[-1])
    played = 0
    while loops is None or played < loops:
        start = time.perf_counter()
        while True:
            sim_t = t0 + (time.perf_counter() - start) * speed
            k = min(int(np.searchsorted(scene.t, sim_t)), len(scene.t) - 1)
            scene.show(k)
            if sim_t >= t_end:
                break
            time.sleep(1.0 / fps)
        played += 1
        time.sleep(min(1.0, 1.0 / speed))  # hold the final pose a moment


def _stop(viewer: meshcat.Visualizer) -> None:
    """Close the zmq socket without lingering and end the server process (and reap it)."""
    window = viewer.window
    with contextlib.suppress(Exception):
        window.zmq_socket.close(linger=0)
    proc = window.server_proc
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout=5)
    except Exception:
        proc.kill()
        proc.wait()


__all__ = [
    "FPS",
    "Scene",
    "camera_distance",
    "end_effector_frame",
    "frame_path",
    "html",
    "motion_yaw",
    "replay_rows",
    "rgb",
    "serve",
    "skeleton",
    "tube",
    "visual_model",
    "visual_points",
    "write_html",
]
