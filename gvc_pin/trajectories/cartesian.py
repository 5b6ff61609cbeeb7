"""A path of a frame in Cartesian space turned into a joint motion by inverse kinematics
(kind ``cartesian``).

The path x_d(t) (and, when asked, an orientation R_d(t)) is one of

* ``times`` and ``points = [[x, y, z], ...]`` (optional ``rpy`` per point): the quintic spline
  through the points at rest at both ends (as the ``via`` kind, in space);
* ``shape = "circle"``: x_d = c + r (cos φ u + sin φ w), u, w ⊥ ``normal``, φ(t) = 2π turns
  p(t / T), T = period · turns, p the quintic blend (at rest at both ends); without ``centre``
  the circle starts at the frame's position at ``start``;
* ``shape = "line"``: from ``from`` (default the frame's position at ``start``) to ``to`` in
  ``t_f`` s along the quintic blend.

Inverse kinematics (damped least squares on ``pin.computeFrameJacobian``): at the IK times
τ_j = j · ``step``, each solved from the previous solution (the first from ``start``),
Δθ = −Jᵀ (J Jᵀ + μ² I)⁻¹ e until ‖e‖ < 1e-10 (e the position error, or the 6-D ``log`` error with
an orientation). The joint motion is the piecewise quintic through the solutions θ_j with the
velocities and accelerations of the quintic spline through them at rest at both ends (as ``via``),
so θ̇_d and θ̈_d are the exact derivatives of θ_d. Its forward kinematics is checked against the
path at the midpoints between IK times: farther than ``tolerance`` (1e-6 m) there, ``step`` is
halved (at most MAX_REFINE times). An unreachable point, a singular Jacobian, a joint limit
or an IK solution that jumps is one line naming the time and the point.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from ..robot import joint_of_velocity
from .base import (
    check_keys,
    check_limits,
    coordinates,
    matrix,
    number,
    times_of,
    vector,
)
from .quintic import quintic_blend
from .registry import register_trajectory
from .splines import PiecewiseQuintic, rest_spline_derivatives

Path = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None]]
"""times -> (positions (m, 3), rotations (m, 3, 3) or None)."""

IK_TOLERANCE = 1e-10
"""‖e‖ (m, rad) at which an IK solve stops."""
IK_ITERATIONS = 200
DAMPING = 1e-6
"""μ of the damped least squares (small: the fixed point is exact, μ only bounds the step)."""
SINGULAR = 1e-5
"""σ_min(J) below this (m/rad) at a solution: the Jacobian is singular there."""
JUMP = 0.5
"""A joint moving more than this (rad) between two IK times: the solution jumped branches."""
MAX_REFINE = 3
SHAPES = ("circle", "line")


def _frame(model: pin.Model, name: Any) -> int:
    if name is None:
        return model.nframes - 1
    if not isinstance(name, str) or not model.existFrame(name):
        names = ", ".join(f.name for f in list(model.frames)[1:])
        raise ValueError(f"trajectory cartesian: frame {name!r:.40} does not exist; choose one of {names}")
    return model.getFrameId(name)


def _unit(key: str, v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if not n > 0:
        raise ValueError(f"trajectory cartesian: {key} must be a non-zero vector, got {v.tolist()}")
    return v / n


def _plane(normal: np.ndarray, toward: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(u, w): an orthonormal basis of the plane ⊥ normal, u along ``toward`` projected on the
    plane (else along the base axis least aligned with the normal), w = normal × u."""
    u = None
    if toward is not None:
        p = toward - (toward @ normal) * normal
        if np.linalg.norm(p) > 1e-9:
            u = p / np.linalg.norm(p)
    if u is None:
        e = np.eye(3)[int(np.argmin(np.abs(normal)))]
        u = _unit("normal", e - (e @ normal) * normal)
    return u, np.cross(normal, u)


def circle(centre: np.ndarray, radius: float, u: np.ndarray, w: np.ndarray, duration: float, turns: float):
    """x_d(t) = c + r (cos φ u + sin φ w), φ = 2π turns p(t / T)."""

    def path(t: np.ndarray):
        phi = 2 * np.pi * turns * quintic_blend(np.clip(t / duration, 0.0, 1.0))[0]
        return centre + radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * w), None

    return path


def line(a: np.ndarray, b: np.ndarray, duration: float):
    """x_d(t) = a + p(t / t_f)(b − a)."""

    def path(t: np.ndarray):
        p, _, _ = quintic_blend(np.clip(t / duration, 0.0, 1.0))
        return a + p[:, None] * (b - a), None

    return path


def through(times: np.ndarray, points: np.ndarray, rpy: np.ndarray | None):
    """The rest spline through the points (and the rpy angles) at their times."""
    from scipy.interpolate import BPoly  # here, not at the top: it takes a second to import

    knots = np.hstack([points, rpy]) if rpy is not None else points
    V, A = rest_spline_derivatives(times, knots)
    spline = BPoly.from_derivatives(times, np.stack([knots, V, A], axis=1))

    def path(t: np.ndarray):
        y = spline(np.clip(t, times[0], times[-1]))
        if rpy is None:
            return y, None
        return y[:, :3], np.array([pin.rpy.rpyToMatrix(*r) for r in y[:, 3:]])

    return path


def solve(
    model: pin.Model,
    frame: int,
    q: np.ndarray,
    x: np.ndarray,
    R: np.ndarray | None,
    t: float,
    data: pin.Data,
) -> np.ndarray:
    """θ with the frame at x (and R): damped least squares from q; ``ValueError`` naming the
    time and the point when it does not converge (out of reach) or J is singular there."""
    target = pin.SE3(np.eye(3) if R is None else R, x)
    name = model.frames[frame].name
    for _ in range(IK_ITERATIONS):
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[frame]
        if R is None:
            e = M.translation - x
            J = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
        else:
            dM = target.actInv(M)
            e = pin.log6(dM).vector
            J = pin.Jlog6(dM) @ pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL)
        if np.linalg.norm(e) < IK_TOLERANCE:
            sigma = np.linalg.svd(J, compute_uv=False)
            if sigma[-1] < SINGULAR:
                raise ValueError(
                    f"trajectory cartesian: the Jacobian of frame {name!r} is singular at t = {t:.4g} s, point "
                    f"{np.round(x, 6).tolist()}; move the path (or start) away from the singularity"
                )
            return q
        dq = -J.T @ np.linalg.solve(J @ J.T + DAMPING**2 * np.eye(len(e)), e)
        q = pin.integrate(model, q, dq)
    raise ValueError(
        f"trajectory cartesian: the point {np.round(x, 6).tolist()} at t = {t:.4g} s is out of reach of frame "
        f"{name!r} (the IK ends {np.linalg.norm(e[:3]):.3g} m away); move the path closer or give another start"
    )


@register_trajectory("cartesian")
@dataclass(frozen=True, eq=False)
class Cartesian(PiecewiseQuintic):
    """A path of a frame (``frame``, default the last) by inverse kinematics: ``times`` with
    ``points`` (and ``rpy``), ``shape = "circle"`` or ``shape = "line"``.

    Keys: ``frame``, ``start`` (IK seed, default the scenario's), ``times``, ``points``, ``rpy``;
    ``shape``, ``centre``, ``radius``, ``normal``, ``period``, ``turns`` (circle), ``from``,
    ``to``, ``t_f`` (line), ``orientation`` (``"free"`` or ``"hold"`` the start's), ``step``
    (s between IK solutions, default 0.01), ``tolerance`` (m, default 1e-6).
    """

    keys: ClassVar[tuple[str, ...]] = (
        "frame", "start", "times", "points", "rpy", "shape", "centre", "radius", "normal", "period", "turns",
        "from", "to", "t_f", "orientation", "step", "tolerance",
    )  # fmt: skip

    table: dict[str, Any]
    frame: int
    path: Path = field(repr=False)

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], model: pin.Model) -> Cartesian:
        check_keys("cartesian", spec, cls.keys)
        frame = _frame(model, spec.get("frame"))
        if "start" not in spec:
            raise ValueError(
                "trajectory cartesian: give start, the joint coordinates the inverse kinematics starts from"
            )
        x0 = coordinates("cartesian", "start", spec["start"], model)
        q0 = pin.integrate(model, pin.neutral(model), x0)
        data = model.createData()
        pin.framesForwardKinematics(model, data, q0)
        start_pose = data.oMf[frame].copy()
        orientation = spec.get("orientation", "free")
        if orientation not in ("free", "hold"):
            raise ValueError(f"trajectory cartesian: orientation must be 'free' or 'hold', got {orientation!r:.40}")
        table = {"kind": "cartesian", "frame": model.frames[frame].name, "start": x0.tolist()}
        path, duration = _path(spec, start_pose.translation, table)
        if orientation == "hold":
            if "rpy" in spec:
                raise ValueError("trajectory cartesian: give rpy or orientation = 'hold', not both")
            held = start_pose.rotation.copy()
            free_path = path

            def path(t, free_path=free_path):
                return free_path(t)[0], np.broadcast_to(held, (len(t), 3, 3))

        if (orientation == "hold" or "rpy" in spec) and model.nv < 6:
            raise ValueError(
                f"trajectory cartesian: an orientation (rpy, orientation = 'hold') needs 6 joints and the arm has "
                f"{model.nv}; leave it out to follow the position only"
            )
        table["orientation"] = orientation
        step = number("cartesian", "step", spec.get("step", 0.01), positive=True)
        tolerance = number("cartesian", "tolerance", spec.get("tolerance", 1e-6), positive=True)
        table["tolerance"] = tolerance
        for _ in range(MAX_REFINE + 1):
            n = max(2, int(np.ceil(duration / step - 1e-9)) + 1)
            ik_times = np.linspace(0.0, duration, n)
            X = _ik_samples(model, frame, q0, path, ik_times, data)
            motion = cls(ik_times, X, *rest_spline_derivatives(ik_times, X), model, table, frame, path)
            error, where = motion.path_error(0.5 * (ik_times[1:] + ik_times[:-1]), data)
            if error <= tolerance:
                break
            step /= 2
        else:
            raise ValueError(
                f"trajectory cartesian: the joint motion leaves the path by {error:.3g} m at t = {where:.4g} s even "
                f"with IK every {step * 2:.3g} s; slow the path down or keep it away from singularities"
            )
        table["step"] = float(step)
        motion.check_limits(model)
        return motion

    @property
    def _solved_on(self) -> pin.Model:
        """The model the inverse kinematics solved the path on (:meth:`from_spec` always gives one)."""
        if self.model is None:
            raise ValueError("trajectory cartesian: no model; build the motion with Cartesian.from_spec(spec, model)")
        return self.model

    @property
    def frame_name(self) -> str:
        """The frame that draws the path (the task-space frame of a run by default)."""
        return self._solved_on.frames[self.frame].name

    def path_error(self, times: np.ndarray, data: pin.Data | None = None) -> tuple[float, float]:
        """(max ‖FK(θ_d(t)) − x_d(t)‖, the time of it) over ``times``."""
        model = self._solved_on
        data = data or model.createData()
        Q = self.sample(times)[0]
        x_d, _ = self.path(times)
        errors = np.empty(len(times))
        for i, q in enumerate(Q):
            pin.framesForwardKinematics(model, data, q)
            errors[i] = np.linalg.norm(data.oMf[self.frame].translation - x_d[i])
        k = int(np.argmax(errors))
        return float(errors[k]), float(times[k])

    def spec(self) -> dict[str, Any]:
        return dict(self.table)


def _ik_samples(model, frame, q0, path: Path, times: np.ndarray, data) -> np.ndarray:
    """The IK solutions (joint coordinates, one row per time), each from the previous one."""
    x, R = path(times)
    neutral = pin.neutral(model)
    q, rows = q0.copy(), []
    for j, t in enumerate(times):
        q_new = solve(model, frame, q, x[j], None if R is None else R[j], float(t), data)
        step = pin.difference(model, q, q_new)
        if j > 0 and np.max(np.abs(step)) > JUMP:
            k = int(np.argmax(np.abs(step)))
            raise ValueError(
                f"trajectory cartesian: the inverse kinematics jumps {step[k]:.3g} rad in joint "
                f"{joint_of_velocity(model, k)!r} at t = {t:.4g} s, point {np.round(x[j], 6).tolist()}; slow the "
                "path down or move it away from a singularity"
            )
        q = q_new
        rows.append(pin.difference(model, neutral, q))
    X = np.array(rows)
    check_limits(
        "cartesian", model, X, lambda row: f"at t = {times[row]:.4g} s (point {np.round(x[row], 4).tolist()}):"
    )
    return X


def _path(spec: Mapping[str, Any], x_start: np.ndarray, table: dict[str, Any]) -> tuple[Path, float]:
    """The path of a table and its duration; fills ``table`` with its keys (defaults given)."""
    shape = spec.get("shape")
    if shape is None:
        if "points" not in spec or "times" not in spec:
            raise ValueError(
                "trajectory cartesian: give times and points = [[x, y, z], ...], or shape = 'circle' or 'line'"
            )
        times = times_of("cartesian", spec["times"])
        points = matrix("cartesian", "points", spec["points"], 3, "coordinate (x, y, z)")
        if len(points) != len(times):
            raise ValueError(f"trajectory cartesian: {len(times)} times and {len(points)} points; give one per time")
        rpy = None
        if "rpy" in spec:
            rpy = matrix("cartesian", "rpy", spec["rpy"], 3, "angle (roll, pitch, yaw)")
            if len(rpy) != len(times):
                raise ValueError(f"trajectory cartesian: {len(times)} times and {len(rpy)} rpy rows; give one per time")
            table["rpy"] = rpy.tolist()
        table.update(times=times.tolist(), points=points.tolist())
        return through(times, points, rpy), float(times[-1])
    if shape not in SHAPES:
        raise ValueError(f"trajectory cartesian: shape must be one of {', '.join(SHAPES)}, got {shape!r:.40}")
    for key in ("times", "points", "rpy"):
        if key in spec:
            raise ValueError(f"trajectory cartesian: {key} is for a path through points; leave it out with a shape")
    table["shape"] = shape
    if shape == "circle":
        radius = number("cartesian", "radius", spec.get("radius", 0.1), positive=True)
        normal = _unit("normal", vector("cartesian", "normal", spec.get("normal", [0, 0, 1]), 3))
        period = number("cartesian", "period", spec.get("period", 2.0), positive=True)
        turns = number("cartesian", "turns", spec.get("turns", 1.0), positive=True)
        if "centre" in spec:
            centre = vector("cartesian", "centre", spec["centre"], 3)
            u, w = _plane(normal, x_start - centre)
        else:
            u, w = _plane(normal, None)
            centre = x_start - radius * u
        table.update(centre=centre.tolist(), radius=radius, normal=normal.tolist(), period=period, turns=turns)
        duration = period * turns
        return circle(centre, radius, u, w, duration, turns), duration
    a = vector("cartesian", "from", spec["from"], 3) if "from" in spec else x_start
    if "to" not in spec:
        raise ValueError("trajectory cartesian: a line needs to = [x, y, z] (and from, default the start's position)")
    b = vector("cartesian", "to", spec["to"], 3)
    t_f = number("cartesian", "t_f", spec.get("t_f", 1.0), positive=True)
    table.update({"from": a.tolist(), "to": b.tolist(), "t_f": t_f})
    return line(a, b, t_f), t_f
