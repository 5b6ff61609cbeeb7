"""The paper's arm (Section 4), recognized by its content, whatever its name or file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from .capture import _captured_output
from .stock import PAPER_ARM_URDF


def is_paper_arm(model: pin.Model, reference: str | Path = PAPER_ARM_URDF) -> bool:
    """Whether ``model`` is the paper's arm by its content, whatever its name or file: the same
    joints (types, placements, position limits, damping, friction, armature) carrying the same
    masses, centres of mass and inertias as ``reference`` (robots/yasukawa.urdf), to 1e-9."""
    reference = Path(reference)
    if model.nv != 3 or model.nq != 3 or not reference.is_file():
        return False
    with _captured_output():
        try:
            ref = pin.buildModelFromUrdf(str(reference))
        except (RuntimeError, ValueError):
            return False
    if model.njoints != ref.njoints:
        return False

    def close(a, b) -> bool:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-9, atol=1e-12))

    for j in range(1, ref.njoints):
        if model.joints[j].shortname() != ref.joints[j].shortname():
            return False
        if not close(model.jointPlacements[j].homogeneous, ref.jointPlacements[j].homogeneous):
            return False
        a, b = model.inertias[j], ref.inertias[j]
        if not (close(a.mass, b.mass) and close(a.lever, b.lever) and close(a.inertia, b.inertia)):
            return False
    vectors = ("lowerPositionLimit", "upperPositionLimit", "damping", "friction", "armature")
    return all(close(getattr(model, name), getattr(ref, name)) for name in vectors)
