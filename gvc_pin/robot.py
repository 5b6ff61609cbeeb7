"""Robot loading: a URDF file into a Pinocchio model (the constant description of the arm).

The first link of the data flow robot -> dynamics -> factorization -> controller -> simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity of the paper's reading: 9.81 m/s^2 along -z of the base."""


class RobotError(ValueError):
    """A robot description that cannot be simulated; the message names the problem and the fix."""


@dataclass(frozen=True)
class Robot:
    """A fixed-base arm: Pinocchio model, its geometry, and where it came from."""

    name: str
    source: str
    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    q_reference: np.ndarray

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def joint_names(self) -> list[str]:
        """Names of the movable joints (universe excluded), in model order."""
        return list(self.model.names)[1:]


def load_robot(spec: str | Path) -> Robot:
    """Load a URDF file into a :class:`Robot` with gravity 9.81 m/s^2 along -z."""
    path = Path(spec)
    if not path.is_file():
        raise RobotError(f"{path}: no such file; give the path of a URDF file")
    try:
        model, collision_model, visual_model = pin.buildModelsFromUrdf(str(path), str(path.parent))
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotError(f"{path}: Pinocchio cannot parse it ({first}); give a valid URDF") from None
    if model.nv == 0:
        raise RobotError(f"{path}: no movable joint; a URDF with at least one revolute or prismatic joint is needed")
    model.gravity.linear = GRAVITY.copy()
    return Robot(
        name=model.name or path.stem,
        source=str(path),
        model=model,
        visual_model=visual_model,
        collision_model=collision_model,
        q_reference=pin.neutral(model),
    )
