"""Motions through given samples: ``via`` points and ``csv`` files of recorded samples.

Both are piecewise quintics in joint coordinates, one per interval [t_i, t_{i+1}], each the
quintic with the knots' (θ_i, θ̇_i, θ̈_i) at its ends (scipy's ``BPoly.from_derivatives``,
evaluated as a ``PPoly``), so
θ_d, θ̇_d and θ̈_d are continuous (C²) and θ_d(t_i) is θ_i to the last bit. The knots' θ̇_i, θ̈_i
are given (a CSV's ``v_k``, ``a_k`` columns) or are those of the quintic interpolating spline
through all the θ_i with zero velocity and acceleration at both ends (scipy's
``make_interp_spline(k=5)`` with ``bc_type`` fixing θ̇ and θ̈): then the motion *is* that
spline, C⁴, the smoothest of its degree through the points, at rest at the first and the last.
Piecewise quintics fitted interval by interval (rest at every point) would stop at every via
point; a cubic spline would be only C². After the last time the motion holds its last point
(at rest; a CSV whose last row moves is warned).
"""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pinocchio as pin

from ..robot import check_input_file, joint_of_velocity

if TYPE_CHECKING:
    from scipy.interpolate import PPoly

from .base import Motion, Samples, check_keys, check_limits, configurations, file_sha256, matrix, times_of
from .registry import register_trajectory

LIMIT_SAMPLES = 64
"""Samples per interval at which a spline motion is checked against the joint limits (it may
overshoot between its points)."""


def rest_spline_derivatives(t: np.ndarray, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(θ̇_i, θ̈_i) at the times ``t`` of the quintic spline through the rows of X with zero
    velocity and acceleration at both ends (make_interp_spline, k = 5)."""
    from scipy.interpolate import make_interp_spline  # here, not at the top: it takes a second to import

    zero = np.zeros(X.shape[1])
    ends = [(1, zero), (2, zero)]
    spline = make_interp_spline(t, X, k=5, bc_type=(ends, ends))
    return spline.derivative(1)(t), spline.derivative(2)(t)


@dataclass(frozen=True, eq=False)
class PiecewiseQuintic(Motion):
    """The piecewise quintic through knots (t_i, θ_i, θ̇_i, θ̈_i) in joint coordinates (``times``,
    ``points``, ``velocities``, ``accelerations``), held at (θ_n, 0, 0) after t_n (and at θ_0
    before 0)."""

    times: np.ndarray
    points: np.ndarray
    velocities: np.ndarray = field(repr=False)
    accelerations: np.ndarray = field(repr=False)
    model: pin.Model | None = field(repr=False)
    position: PPoly = field(init=False, repr=False)  # θ(t) between the knots, and its derivatives
    velocity: PPoly = field(init=False, repr=False)
    acceleration: PPoly = field(init=False, repr=False)

    def __post_init__(self) -> None:
        from scipy.interpolate import BPoly, PPoly

        knots = np.stack([self.points, self.velocities, self.accelerations], axis=1)  # (n, 3 orders, nv)
        # Bernstein form from the knots, evaluated in the power basis (13x faster, θ_i kept to the bit)
        position = PPoly.from_bernstein_basis(BPoly.from_derivatives(self.times, knots, extrapolate=False))
        for name, value in (("t_f", float(self.times[-1])), ("position", position)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "velocity", position.derivative(1))
        object.__setattr__(self, "acceleration", position.derivative(2))
        for a in (self.times, self.points, self.velocities, self.accelerations):
            a.flags.writeable = False

    def sample(self, times: np.ndarray) -> Samples:
        t = np.asarray(times, dtype=float)
        inside = (t >= self.times[0]) & (t < self.t_f)
        x = np.empty((t.size, self.points.shape[1]))
        v, a = np.zeros_like(x), np.zeros_like(x)
        x[:] = np.where((t < self.times[0])[:, None], self.points[0], self.points[-1])
        if inside.any():
            ti = t[inside]
            x[inside], v[inside], a[inside] = self.position(ti), self.velocity(ti), self.acceleration(ti)
        return configurations(self.model, x), v, a

    def check_limits(self, model: pin.Model) -> None:
        """The points and the motion between them inside the joint limits (naming row or time)."""
        check_limits(self.kind, model, self.points, lambda row: f"point {row} (t = {self.times[row]:g} s):")
        dense = np.concatenate(
            [np.linspace(a, b, LIMIT_SAMPLES, endpoint=False) for a, b in zip(self.times, self.times[1:], strict=False)]
        )
        x = self.position(dense)
        check_limits(self.kind, model, x, lambda row: f"between the points, at t = {dense[row]:.4g} s,")


@register_trajectory("via")
@dataclass(frozen=True, eq=False)
class Via(PiecewiseQuintic):
    """Through ``points`` (one row of joint coordinates per time) at ``times`` (s, from 0): the
    quintic spline at rest at the first and last point, C⁴, held after the last.

    Keys: ``times`` (strictly increasing, the first 0), ``points`` (one row per time, one value
    per joint).
    """

    keys: ClassVar[tuple[str, ...]] = ("times", "points")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], model: pin.Model) -> Via:
        check_keys("via", spec, cls.keys)
        missing = [k for k in cls.keys if k not in spec]
        if missing:
            raise ValueError(f"trajectory via: give {' and '.join(missing)} (one row of joint coordinates per time)")
        t = times_of("via", spec["times"])
        X = matrix("via", "points", spec["points"], model.nv)
        if len(X) != len(t):
            raise ValueError(f"trajectory via: {len(t)} times and {len(X)} points; give one point per time")
        motion = cls(t, X, *rest_spline_derivatives(t, X), model)
        motion.check_limits(model)
        return motion

    def spec(self) -> dict[str, Any]:
        return {"kind": "via", "times": self.times.tolist(), "points": self.points.tolist()}


@register_trajectory("csv")
@dataclass(frozen=True, eq=False)
class Recorded(PiecewiseQuintic):
    """Recorded samples from a CSV ``file``: header ``t,q_1,...,q_n`` (or the joint names),
    optional ``v_k`` and ``a_k`` columns; through every sample exactly at its time, C², held
    after the last row.

    Without ``v_k`` the knots' velocities and accelerations are the rest spline's; with ``v_k``
    but no ``a_k`` the accelerations are the derivative of the cubic spline through the ``v_k``.
    """

    file: Path
    digest: str
    keys: ClassVar[tuple[str, ...]] = ("file", "sha256")

    @classmethod
    def from_spec(cls, spec: Mapping[str, Any], model: pin.Model) -> Recorded:
        check_keys("csv", spec, cls.keys)
        if not isinstance(spec.get("file"), str) or not spec["file"].strip():
            raise ValueError("trajectory csv: give file, the CSV of samples (t,q_1,...,q_n)")
        path = Path(spec["file"])
        if not path.is_file():
            raise ValueError(f"trajectory csv: {path}: no such file; give a CSV of samples (t,q_1,...,q_n)")
        check_input_file(path, "CSV of samples")
        digest = file_sha256(path)
        recorded = spec.get("sha256")
        if isinstance(recorded, str) and recorded != digest:
            warnings.warn(
                f"the trajectory file {path} has changed since the run (its SHA-256 differs); the motion may differ",
                stacklevel=2,
            )
        t, X, V, A = read_samples(path, model)
        if V is not None and (np.any(V[-1] != 0) or (A is not None and np.any(A[-1] != 0))):
            warnings.warn(f"{path}: the last row moves; the motion is held at rest after it", stacklevel=2)
        if V is None:
            V, A = rest_spline_derivatives(t, X)
        elif A is None:
            from scipy.interpolate import make_interp_spline

            A = make_interp_spline(t, V, k=min(3, len(t) - 1)).derivative(1)(t)
        motion = cls(t, X, V, A, model, path.resolve(), digest)
        motion.check_limits(model)
        return motion

    def spec(self) -> dict[str, Any]:
        return {"kind": "csv", "file": str(self.file), "sha256": self.digest}


def _columns(model: pin.Model) -> dict[str, tuple[str, int]]:
    """Accepted column name -> (block q, v or a; velocity index)."""
    names: dict[str, tuple[str, int]] = {}
    for k in range(model.nv):
        joint = joint_of_velocity(model, k)
        for block in ("q", "v", "a"):
            names[f"{block}_{k + 1}"] = (block, k)
            names[f"{block}_{joint}"] = (block, k)
        names[joint] = ("q", k)
    return names


def read_samples(path: Path, model: pin.Model):
    """(t, X, V or None, A or None) of a CSV of samples; ``ValueError`` naming the row and the
    column of a bad value, a missing joint or times that do not increase."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"trajectory csv: {path}: cannot be read ({exc})") from None
    lines = [line for line in text.splitlines() if line.strip() and not line.lstrip().startswith("#")]
    if len(lines) < 3:
        raise ValueError(f"trajectory csv: {path}: give a header t,q_1,...,q_{model.nv} and at least two rows")
    rows = list(csv.reader(io.StringIO("\n".join(lines))))
    header = [h.strip() for h in rows[0]]
    if not header or header[0] != "t":
        raise ValueError(f"trajectory csv: {path}: the first column must be t (s), got {header[0]!r:.40}")
    known = _columns(model)
    unknown = [h for h in header[1:] if h not in known]
    if unknown:
        raise ValueError(
            f"trajectory csv: {path}: unknown column {unknown[0]!r}; give q_1..q_{model.nv} (or the joint names) "
            "and optionally v_k, a_k"
        )
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"trajectory csv: {path}: row {i} has {len(row)} values for {len(header)} columns")
        for j, cell in enumerate(row):
            try:
                data[i - 2, j] = float(cell)
            except ValueError:
                raise ValueError(
                    f"trajectory csv: {path}: row {i}, column {header[j]}: {cell!r:.30} is not a number"
                ) from None
            if not np.isfinite(data[i - 2, j]):
                raise ValueError(f"trajectory csv: {path}: row {i}, column {header[j]} is {cell.strip()}")
    blocks: dict[str, np.ndarray] = {}
    for j, name in enumerate(header[1:], start=1):
        block, k = known[name]
        arr = blocks.setdefault(block, np.full((len(data), model.nv), np.nan))
        if not np.isnan(arr[0, k]):
            raise ValueError(f"trajectory csv: {path}: joint {joint_of_velocity(model, k)!r} has two {block} columns")
        arr[:, k] = data[:, j]
    for block, arr in blocks.items():
        lacking = [joint_of_velocity(model, k) for k in range(model.nv) if np.isnan(arr[0, k])]
        if lacking:
            raise ValueError(f"trajectory csv: {path}: no {block} column for joint {lacking[0]!r}; give one per joint")
    if "q" not in blocks:
        raise ValueError(f"trajectory csv: {path}: no position columns; give q_1..q_{model.nv} or the joint names")
    if "a" in blocks and "v" not in blocks:
        raise ValueError(f"trajectory csv: {path}: a_k columns without v_k; give v_k too, or neither")
    t = data[:, 0]
    if t[0] != 0:
        raise ValueError(f"trajectory csv: {path}: the first time is {t[0]:g} s; shift the times to start at 0")
    steps = np.diff(t)
    if np.any(~(steps > 0)):
        i = int(np.argmax(~(steps > 0))) + 1
        raise ValueError(
            f"trajectory csv: {path}: row {i + 2}: t = {t[i]:g} s does not follow {t[i - 1]:g} s; "
            "give strictly increasing times"
        )
    return t, blocks["q"], blocks.get("v"), blocks.get("a")
