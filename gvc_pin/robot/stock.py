"""Robots known by name: the fixed-base robots of example-robot-data and the ones shipped with
gvc-pin (``gvc_pin/robots``). Listing them reads their URDF files only (no meshes), so it is quick."""

from __future__ import annotations

import difflib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .capture import _captured_output, _reason
from .checks import check_mass_matrix, validate_urdf
from .errors import RobotError

PACKAGED = Path(__file__).parent.parent / "robots"
"""Robots shipped inside the package, loadable by name: the paper's arm ``yasukawa`` and the
benchmark arms ``pelican``, ``slotine-li`` and ``puma560`` (robots/README.md)."""

PAPER_ARM_URDF = PACKAGED / "yasukawa.urdf"
"""The paper's arm (Section 4): its URDF, the reference :func:`is_paper_arm` compares with."""


@dataclass(frozen=True)
class StockRobot:
    """A fixed-base robot known by name (of example-robot-data, or shipped with gvc-pin): its
    name, URDF file and number of joints."""

    name: str
    urdf: str
    nv: int


def _stock_loaders() -> dict:
    from example_robot_data.robots_loader import ROBOTS

    return ROBOTS


def _stock_urdf(loader) -> str | None:
    from example_robot_data.utils import getModelPath

    if not loader.urdf_filename:
        return None
    sub = str(Path(loader.path) / loader.urdf_subpath / loader.urdf_filename)
    try:
        return str((Path(getModelPath(sub)) / sub).resolve())
    except OSError:
        return None


def list_stock_robots() -> list[StockRobot]:
    """The fixed-base robots of example-robot-data that load, in registry order.

    A robot is fixed-base when its loader adds no free-flyer root joint; it loads when its URDF
    passes :func:`validate_urdf` and its mass matrix is regular. Only the kinematic model is
    built (no meshes), so the whole list takes a fraction of a second.
    """
    out = []
    for name, loader in _stock_loaders().items():
        if loader.free_flyer:
            continue
        urdf = _stock_urdf(loader)
        if urdf is None:
            continue
        try:
            validate_urdf(urdf)
            with _captured_output():
                model = pin.buildModelFromUrdf(urdf)
            check_mass_matrix(model, pin.neutral(model), urdf)
        except (RobotError, RuntimeError, ValueError):
            continue
        out.append(StockRobot(name, urdf, model.nv))
    return out


def _unknown_robot(spec: str) -> RobotError:
    names = ["yasukawa", *(r.name for r in list_stock_robots())]
    close = difflib.get_close_matches(spec, names, n=4, cutoff=0.5)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    return RobotError(
        f"{spec}: no such file and no stock robot of that name; {hint}give a URDF path or see gvc-sim --list-robots"
    )


def _load_stock(name: str) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, np.ndarray, str]:
    import example_robot_data

    loader = _stock_loaders()[name]
    if loader.free_flyer:
        raise RobotError(f"{name}: a floating-base robot; gvc-sim needs a fixed-base arm (see gvc-sim --list-robots)")
    with _captured_output() as noise:
        try:
            wrapper, error = example_robot_data.load(name), None
        except (OSError, RuntimeError, ValueError) as exc:
            error = exc
    if error is not None:
        raise RobotError(f"{name}: example-robot-data cannot load it ({_reason(noise, error)}); choose another robot")
    urdf = str(Path(getattr(wrapper, "urdf", None) or _stock_urdf(loader) or name).resolve())
    return wrapper.model, wrapper.visual_model, wrapper.collision_model, np.array(wrapper.q0, dtype=float), urdf


def list_packaged_robots() -> list[StockRobot]:
    """The robots shipped with gvc-pin (``PACKAGED/*.urdf``), by name: the paper's arm first, then
    the others in alphabetical order."""
    out = []
    for urdf in sorted(PACKAGED.glob("*.urdf"), key=lambda p: (p.resolve() != PAPER_ARM_URDF.resolve(), p.stem)):
        with _captured_output():
            model = pin.buildModelFromUrdf(str(urdf))
        out.append(StockRobot(urdf.stem, str(urdf), model.nv))
    return out
