"""3-D view of a run: a meshcat live view and a self-contained HTML replay of both controllers.

The last module of the data flow robot -> ... -> result -> view: it reads a :class:`~gvc_pin.robot.Robot`
(model and visual geometry) and :class:`~gvc_pin.simulate.SimulationResult` rows (``t``, ``q``,
``q_des``) and never calls the simulator.

The scene, one meshcat tree for both the live view and the HTML page::

    /meshcat/robots/<controller>/arm           the arm at the simulated θ (Pinocchio MeshcatVisualizer)
    /meshcat/robots/<controller>/desired       a translucent ghost at θ_d
    /meshcat/robots/<controller>/paths/actual  the end-effector path of the run
    /meshcat/robots/<controller>/paths/desired the end-effector path of θ_d
    /meshcat/robots/<controller>/label         the controller's name

with one copy per controller, side by side along the y axis (classical on the left).
"""

from __future__ import annotations

import base64
import contextlib
import io
import signal
import sys
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TextIO

import numpy as np
import pinocchio as pin

with warnings.catch_warnings():  # meshcat 0.3 imports pyzmq's deprecated zmq.eventloop.ioloop
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    import meshcat.animation
    import meshcat.geometry as mg
    import umsgpack
    from pinocchio.visualize import MeshcatVisualizer

from .robot import Robot
from .simulate import SimulationResult

COLORS: dict[str, tuple[float, float, float]] = {"classical": (0.85, 0.33, 0.10), "gvc": (0.00, 0.45, 0.74)}
"""Colour of each controller's arm and path (RGB in [0, 1])."""
LABELS: dict[str, str] = {"classical": "Classical (CL)", "gvc": "GVC"}
DESIRED_COLOR = (0.35, 0.35, 0.40)
"""Colour of the desired end-effector path; the ghost is a lighter shade of it."""
GHOST_RGBA = (0.50, 0.53, 0.60, 0.40)
FPS = 50.0
"""Target frame rate of the replay (the exact rate divides the simulation's)."""
MAX_PATH_POINTS = 2000
"""Paths of longer runs use every k-th recorded row (the page stays small)."""
VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
"""The meshcat viewer (three.js and all) that meshcat ships; inlined into the HTML page."""


# ---------------------------------------------------------------------------------------------------
# Pure functions on arrays


def end_effector_frame(model: pin.Model) -> int:
    """Index of the end-effector frame: the model's last frame (robots/yasukawa.urdf's ``tool``)."""
    return model.nframes - 1


def frame_path(model: pin.Model, q_rows: np.ndarray, frame: int | None = None) -> np.ndarray:
    """World position of ``frame`` (default the end effector) for each row of ``q_rows``, shape (n, 3)."""
    frame = end_effector_frame(model) if frame is None else frame
    data = model.createData()
    out = np.empty((len(q_rows), 3))
    for i, q in enumerate(q_rows):
        pin.framesForwardKinematics(model, data, q)
        out[i] = data.oMf[frame].translation
    return out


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


# ---------------------------------------------------------------------------------------------------
# meshcat objects that the Python package does not have but its viewer draws


class _TextTexture(mg.Texture):
    """The viewer's ``_text`` texture: ``text`` drawn on a 256 x 256 canvas."""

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


class _Plane(mg.Geometry):
    def __init__(self, width: float, height: float):
        super().__init__()
        self.width, self.height = width, height

    def lower(self, object_data: Any) -> dict:
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}


def _hex(rgb: tuple[float, ...]) -> int:
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgb[:3])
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


def _extent(model: pin.Model, q_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounding box of every frame's origin over the rows."""
    data = model.createData()
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for q in q_rows:
        pin.framesForwardKinematics(model, data, q)
        pts = np.array([f.translation for f in data.oMf])
        lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    return lo, hi


class Scene:
    """Both controllers' runs side by side in one meshcat viewer (live or recording).

    ``viewer`` is a ``meshcat.Visualizer``; :meth:`show` puts every copy at row ``k`` of its
    result (the arm at θ, its ghost at θ_d). ``offsets`` holds each copy's base position.
    """

    def __init__(self, viewer: meshcat.Visualizer, robot: Robot, results: Mapping[str, SimulationResult]):
        if not results:
            raise ValueError("no result to show")
        self.viewer, self.robot = viewer, robot
        self.results = dict(results)
        first = next(iter(self.results.values()))
        self.t = first.t
        model = robot.model
        rows = replay_rows(self.t)
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for r in self.results.values():
            for q_rows in (r.q[rows], r.q_des[rows]):
                a, b = _extent(model, q_rows)
                lo, hi = np.minimum(lo, a), np.maximum(hi, b)
        self.reach = float(max(np.max(np.abs(np.r_[lo, hi])), 0.1))
        pad = 0.15 * self.reach
        lo, hi = lo - pad, hi + pad
        width = hi[1] - lo[1]
        n = len(self.results)
        self.offsets = {
            name: np.array([0.0, (i - (n - 1) / 2) * width - (lo[1] + hi[1]) / 2, 0.0])
            for i, name in enumerate(self.results)
        }
        self.bounds = (
            lo + min(o[1] for o in self.offsets.values()) * np.array([0, 1, 0]),
            hi + max(o[1] for o in self.offsets.values()) * np.array([0, 1, 0]),
        )
        self.copies = [self._add_copy(name, r) for name, r in self.results.items()]
        self._set_stage()
        self.show(0)

    # -- building
    def _add_copy(self, name: str, result: SimulationResult) -> _Copy:
        robot, model = self.robot, self.robot.model
        root = f"robots/{name}"
        rgb = np.array(COLORS.get(name, (0.5, 0.5, 0.5)))

        def arm_colour(obj: pin.GeometryObject) -> tuple[float, ...]:
            shade = 1.0 if obj.parentJoint % 2 else 0.75  # alternate links a little darker
            return (*(rgb * shade), 1.0)

        arm = _Visualizer(model, None, _recoloured(robot.visual_model, arm_colour))
        arm.initViewer(viewer=self.viewer)
        arm.loadViewerModel(rootNodeName=f"{root}/arm")
        ghost_model = _recoloured(robot.visual_model, lambda _: GHOST_RGBA)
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
        for path_name, q_rows, colour in (("actual", result.q, rgb), ("desired", result.q_des, DESIRED_COLOR)):
            vertices, faces = tube(frame_path(model, q_rows[rows]), radius)
            self.viewer[f"{root}/paths/{path_name}"].set_object(
                mg.TriangularMeshGeometry(vertices, faces), mg.MeshBasicMaterial(color=_hex(colour))
            )

        size = 0.7 * self.reach
        self.viewer[f"{root}/label"].set_object(
            _Plane(size, size),
            mg.MeshBasicMaterial(map=_TextTexture(LABELS.get(name, name)), transparent=True),
        )
        # the plane's x (text right) along +y, its y (text up) along +z: it faces a camera on +x
        label = np.eye(4)
        label[:3, :3] = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        label[:3, 3] = [0.0, 0.0, self.bounds[1][2] + 0.05 * self.reach]
        self.viewer[f"{root}/label"].set_transform(label)
        self.viewer[root].set_transform(pin.SE3(np.eye(3), self.offsets[name]).homogeneous)
        return _Copy(arm, ghost, result.q, result.q_des)

    def _set_stage(self) -> None:
        """A light background, the grid under the lowest point, no world axes (no robot stands at the
        origin) and a 40° camera on +x, a little above, that frames every copy in a 16:9 window."""
        viewer = self.viewer
        viewer["/Background"].set_property("top_color", [0.96, 0.96, 0.98])
        viewer["/Background"].set_property("bottom_color", [0.78, 0.80, 0.85])
        viewer["/Axes"].set_property("visible", False)
        lo, hi = self.bounds
        viewer["/Grid"].set_property("visible", False)  # 20 m wide: a floor under the scene instead
        viewer["floor"].set_object(
            mg.LineSegments(mg.PointsGeometry(floor_grid(lo, hi, self.reach).T), mg.LineBasicMaterial(color=0x9A9AA5))
        )
        target = np.eye(4)
        target[:3, 3] = (lo + hi) / 2
        viewer["/Cameras/default"].set_transform(target)
        fov = 40.0
        viewer["/Cameras/default/rotated"].set_object(mg.PerspectiveCamera(fov=fov, near=0.01, far=100))
        # fit the box's width (16:9 window) and its height seen from ~27° above, both at its near face
        elevation = np.arctan(0.5)
        extent = hi - lo
        half_width = extent[1] / 2
        half_height = (extent[2] * np.cos(elevation) + extent[0] * np.sin(elevation)) / 2
        tan_v = np.tan(np.radians(fov / 2))
        distance = max(half_width / (tan_v * 16 / 9), half_height / tan_v) + extent[0] / 2
        eye = distance * np.array([np.cos(elevation), 0.0, np.sin(elevation)])
        # the camera node is y-up: world (x, y, z) is (x, z, -y) there
        viewer["/Cameras/default/rotated/<object>"].set_property("position", [eye[0], eye[2], -eye[1]])

    # -- playing
    def show(self, k: int) -> None:
        """Every arm at row ``k`` of its result, every ghost at θ_d of row ``k``."""
        for c in self.copies:
            c.arm.display(c.q[k])
            c.ghost.display(c.q_des[k])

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
# The self-contained HTML page


class _RecordingWindow:
    """A meshcat window without a server: it keeps the packed commands, in order."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        self.commands.append(umsgpack.packb(command.lower()))


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="default-src 'none'; script-src 'unsafe-inline' 'unsafe-eval'; \
style-src 'unsafe-inline'; img-src data: blob:; connect-src data: blob:; worker-src blob:">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#legend {{ position: absolute; left: 12px; bottom: 10px; font: 14px sans-serif; color: #222;
  background: rgba(255, 255, 255, 0.75); padding: 6px 10px; border-radius: 4px; }}
#legend span {{ display: inline-block; width: 22px; height: 4px; margin: 0 4px 3px 10px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="legend">{legend}</div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = [
{commands}
];
for (const c of commands) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(c), (ch) => ch.charCodeAt(0)));
}}
// animation.html#t=0.5 opens paused at t = 0.5 s
var match = /[#&]t=([0-9.]+)/.exec(window.location.hash);
if (match) {{
  viewer.animator.pause();
  viewer.animator.seek(parseFloat(match[1]));
  viewer.animator.display_progress(parseFloat(match[1]));
}}
</script>
</body>
</html>
"""


def _legend(names: list[str]) -> str:
    items = [
        f'<span style="background:#{_hex(COLORS.get(n, (0.5, 0.5, 0.5))):06x}"></span>{LABELS.get(n, n)}' for n in names
    ]
    items.append(f'<span style="background:#{_hex(DESIRED_COLOR):06x}"></span>desired (ghost and path)')
    return "end-effector paths:" + "".join(items)


def html(robot: Robot, results: Mapping[str, SimulationResult], fps: float = FPS) -> str:
    """A self-contained meshcat page replaying ``results`` (viewer JavaScript inlined, no network)."""
    window = _RecordingWindow()
    viewer = meshcat.Visualizer(window=window)
    scene = Scene(viewer, robot, results)
    anim = scene.animation(fps)
    viewer.set_animation(anim, play=True, repetitions=1_000_000)
    viewer_js = VIEWER_JS.read_text(encoding="utf-8").replace("</script", "<\\/script")
    commands = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in window.commands)
    return _PAGE.format(
        title=f"gvc-pin: {robot.name}, {' vs '.join(LABELS.get(n, n) for n in results)}",
        legend=_legend(list(results)),
        viewer_js=viewer_js,
        commands=commands,
    )


def write_html(robot: Robot, results: Mapping[str, SimulationResult], path: str | Path, fps: float = FPS) -> Path:
    """Write :func:`html` to ``path`` (e.g. ``results/animation.html``)."""
    path = Path(path)
    path.write_text(html(robot, results, fps), encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------------
# The live view


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def serve(
    robot: Robot,
    results: Mapping[str, SimulationResult],
    speed: float = 1.0,
    loops: int | None = None,
    stream: TextIO = sys.stdout,
    fps: float = 30.0,
) -> None:
    """Start a meshcat server on 127.0.0.1, print its URL and replay ``results`` at ``speed`` times
    real time, ``loops`` times (default: until Ctrl-C or SIGTERM). The server process is always
    stopped before returning."""
    if not (np.isfinite(speed) and speed > 0):
        raise ValueError(f"speed must be a positive number, got {speed}")
    # Ctrl-C and SIGTERM end the replay, even where the shell started us with SIGINT ignored
    previous = {sig: signal.signal(sig, _raise_interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    viewer = None
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL its own way
            viewer = meshcat.Visualizer()
        scene = Scene(viewer, robot, results)
        pid = viewer.window.server_proc.pid
        print(f"meshcat live view: {viewer.url()} (server pid {pid}); Ctrl-C stops", file=stream)
        stream.flush()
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
    except KeyboardInterrupt:
        print("meshcat live view stopped", file=stream)
    finally:
        for sig in previous:
            signal.signal(sig, signal.SIG_IGN)  # a second Ctrl-C must not interrupt the clean-up
        if viewer is not None:
            _stop(viewer)
        for sig, handler in previous.items():
            signal.signal(sig, handler)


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
    for pipe in (proc.stdout, proc.stderr):
        with contextlib.suppress(Exception):
            pipe.close()


__all__ = [
    "COLORS",
    "FPS",
    "LABELS",
    "Scene",
    "end_effector_frame",
    "frame_path",
    "html",
    "replay_rows",
    "serve",
    "tube",
    "write_html",
]
