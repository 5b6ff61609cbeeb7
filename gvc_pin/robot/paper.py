"""The paper's arm (Section 4), recognized by its content, whatever its name or file."""

from __future__ import annotations

import functools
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
    stamp = reference.stat()
    ref = _reference_model(str(reference), stamp.st_mtime_ns, stamp.st_size)
    if ref is None or model.njoints != ref.njoints:
        return False
    joints = range(1, ref.njoints)
    if any(model.joints[j].shortname() != ref.joints[j].shortname() for j in joints):
        return False
    pairs = [(model.jointPlacements[j].homogeneous, ref.jointPlacements[j].homogeneous) for j in joints]
    for j in joints:
        a, b = model.inertias[j], ref.inertias[j]
        pairs += [(a.mass, b.mass), (a.lever, b.lever), (a.inertia, b.inertia)]
    vectors = ("lowerPositionLimit", "upperPositionLimit", "damping", "friction", "armature")
    pairs += [(getattr(model, name), getattr(ref, name)) for name in vectors]
    mine = [np.asarray(a, dtype=float) for a, _ in pairs]
    theirs = [np.asarray(b, dtype=float) for _, b in pairs]
    if any(a.shape != b.shape for a, b in zip(mine, theirs, strict=True)):
        return False
    flat = [np.concatenate([a.ravel() for a in arrays]) for arrays in (mine, theirs)]
    return bool(np.allclose(flat[0], flat[1], rtol=1e-9, atol=1e-12))  # one call: each number as before


@functools.lru_cache(maxsize=8)
def _reference_model(path: str, mtime_ns: int, size: int) -> pin.Model | None:
    """The model of a reference URDF (cached per file version: a study asks once per run), or None."""
    with _captured_output():
        try:
            return pin.buildModelFromUrdf(path)
        except (RuntimeError, ValueError):
            return None
