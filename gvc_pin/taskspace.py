"""Task space: where a frame of the arm is, desired and actual, along a run.

x(t) = FK_frame(θ(t)) and x_d(t) = FK_frame(θ_d(t)) (``pin.forwardKinematics`` and that frame's
placement: the world position of its origin) at the recorded rows; the frame is ``--frame`` (default: the
frame a Cartesian motion draws with, else the model's last frame, the tool of a serial arm).
Computed from the recorded θ and θ_d after the integration, so the hot loop is untouched.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from .result import SimulationResult


def frame_index(model: pin.Model, name: str | None) -> int:
    """The frame ``name`` or, for ``None``, the model's last frame; ``ValueError`` naming the
    frames otherwise."""
    if name is None:
        return model.nframes - 1
    if not model.existFrame(name):
        names = ", ".join(f.name for f in list(model.frames)[1:])
        raise ValueError(f"frame {name!r} does not exist; choose one of {names}")
    return model.getFrameId(name)


def frame_path(model: pin.Model, q_rows: np.ndarray, frame: int | None = None) -> np.ndarray:
    """World position of ``frame`` (default the last frame) for each row of ``q_rows``, shape (n, 3)."""
    frame = model.nframes - 1 if frame is None else frame
    data = model.createData()
    out = np.empty((len(q_rows), 3))
    kinematics, place = pin.forwardKinematics, pin.updateFramePlacement  # that frame alone: oMi[parent] * placement
    for i, q in enumerate(q_rows):
        kinematics(model, data, q)
        out[i] = place(model, data, frame).translation
    return out


def with_task_space(
    result: SimulationResult, model: pin.Model, frame: int, x_des: np.ndarray | None = None
) -> SimulationResult:
    """The result with ``x``, ``x_des`` (rows of 3, m) and ``frame`` (its name) of ``frame``;
    ``x_des``: the path of ``result.q_des`` when known already (runs of one motion share it)."""
    x = frame_path(model, result.q, frame)
    x_des = frame_path(model, result.q_des, frame) if x_des is None else x_des
    return replace(result, x=x, x_des=x_des, frame=model.frames[frame].name)


def task_frame(model: pin.Model, name: str | None, trajectory=None) -> int:
    """The frame a run records: ``name``, else the frame the trajectory draws with (its
    ``frame_name``), else the last frame."""
    drawn = getattr(trajectory, "frame_name", None)
    return frame_index(model, name if name is not None else drawn)


__all__ = ["frame_index", "frame_path", "task_frame", "with_task_space"]
