"""Loading a robot: a URDF file, a robot shipped with gvc-pin or a stock robot of example-robot-data
into a :class:`Robot` (Pinocchio model, geometry, reference posture from the SRDF beside it)."""

from __future__ import annotations

import difflib
import math
import warnings as _warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .capture import _captured_output, _first_line, _reason
from .checks import _NUMBER, _fail, _is, check_input_file, check_mass_matrix, validate_urdf
from .errors import RobotError, ValidationWarning
from .stock import PACKAGED, _load_stock, _stock_loaders, _unknown_robot

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity of the paper's reading: 9.81 m/s^2 along -z of the base."""


@dataclass(frozen=True)
class Robot:
    """A fixed-base arm: Pinocchio model, its geometry, and where it came from.

    ``source`` is what :func:`load_robot` was given (a URDF path or a stock robot name), so
    ``load_robot(robot.source, robot.locked)`` loads the same robot again; ``q_reference`` is the
    configuration the default scenario starts from (the SRDF's reference posture when the robot
    has one, else the neutral configuration); ``locked`` the joints frozen by ``lock``;
    ``warnings`` the one-line remarks of the validation (physically doubtful but simulable data).
    """

    name: str
    source: str
    model: pin.Model
    visual_model: pin.GeometryModel
    collision_model: pin.GeometryModel
    q_reference: np.ndarray
    warnings: tuple[str, ...] = ()
    locked: tuple[str, ...] = ()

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


def _reference_configuration(model: pin.Model, srdf: Path) -> tuple[np.ndarray, list[str]]:
    """The first ``<group_state>`` of an SRDF beside the URDF (its joint values), or the neutral
    configuration with a warning when the SRDF cannot be read, holds a joint value that is not
    a finite number, or names a joint the model lacks."""
    from lxml import etree

    q_ref = pin.neutral(model)
    fallback = "; starting from the neutral configuration"
    try:
        check_input_file(srdf, "SRDF file")
        root = etree.fromstring(srdf.read_bytes(), etree.XMLParser(resolve_entities=False, no_network=True))
    except (ValueError, OSError, etree.XMLSyntaxError, MemoryError, RecursionError) as exc:
        return q_ref, [f"{srdf}: reference configuration not read ({_first_line(exc)}){fallback}"]
    states = [e for e in root.iter("group_state") if e.get("name")]
    if not states:
        return q_ref, []
    state = states[0]
    movable = set(list(model.names)[1:])
    for joint in state.iter("joint"):
        name, value = joint.get("name"), joint.get("value")
        if name not in movable:
            continue  # a fixed or locked joint: Pinocchio skips it too
        tokens = (value or "").split()
        count = model.joints[model.getJointId(name)].nv  # one angle or length per (1-dof) joint
        if len(tokens) != count or not all(_NUMBER.fullmatch(t) and math.isfinite(float(t)) for t in tokens):
            return q_ref, [
                f"{srdf}: group_state {state.get('name')!r} joint {name!r} value={value!r} is not a finite number"
                f"{fallback}"
            ]
    with _captured_output() as noise:
        try:
            pin.loadReferenceConfigurations(model, str(srdf), False)
            error = None
        except (RuntimeError, ValueError, TypeError, IndexError) as exc:
            error = exc
    if error is not None:
        return q_ref, [f"{srdf}: reference configuration not read ({_reason(noise, error)}){fallback}"]
    name = state.get("name")
    q = model.referenceConfigurations[name] if name in model.referenceConfigurations else None
    if q is None or len(q) != model.nq or not np.all(np.isfinite(q)):
        reason = _reason(noise) if noise else "no configuration read"
        return q_ref, [f"{srdf}: group_state {state.get('name')!r} not read ({reason}){fallback}"]
    return np.array(q, dtype=float), []


def _rotor_parameters(model: pin.Model, srdf: Path) -> list[str]:
    """Add the armature of the SRDF's ``<rotor_params>`` to ``model`` in place: for each
    ``<joint name mass gear_ratio>``, armature_k += Jm G² (``mass`` is the rotor's inertia Jm in
    kg m², ``gear_ratio`` G), by :func:`pinocchio.loadRotorParameters`, as example-robot-data
    reads its robots. Warnings (and no armature) for values that are not finite numbers, a
    negative inertia, or a joint the model lacks."""
    from lxml import etree

    try:
        root = etree.fromstring(srdf.read_bytes(), etree.XMLParser(resolve_entities=False, no_network=True))
    except (OSError, etree.XMLSyntaxError, ValueError, MemoryError, RecursionError):
        return []  # the reference configuration's reading already warns about an unreadable SRDF
    joints = [j for params in root.iter("rotor_params") for j in params.iter("joint")]
    if not joints:
        return []
    movable = set(list(model.names)[1:])
    for joint in joints:
        name, values = joint.get("name"), [joint.get("mass"), joint.get("gear_ratio")]
        numbers = [float(v) if v is not None and _NUMBER.fullmatch(v.strip()) else math.nan for v in values]
        if name not in movable or not all(math.isfinite(x) for x in numbers) or numbers[0] < 0:
            why = f"no movable joint {name!r}" if name not in movable else "mass >= 0 and gear_ratio must be numbers"
            return [f"{srdf}: <rotor_params> not read ({why}); simulated without armature"]
        if model.joints[model.getJointId(name)].nv != 1:
            return [f"{srdf}: <rotor_params> joint {name!r} has more than one velocity; simulated without armature"]
    with _captured_output() as noise:
        try:
            pin.loadRotorParameters(model, str(srdf), False)
        except (RuntimeError, ValueError, TypeError, IndexError) as exc:
            return [f"{srdf}: <rotor_params> not read ({_reason(noise, exc)}); simulated without armature"]
    return []


def _load_file(path: Path) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, np.ndarray, list[str]]:
    notes: list[str] = []
    with _captured_output() as noise:
        try:
            model, error = pin.buildModelFromUrdf(str(path)), None
        except (RuntimeError, ValueError, TypeError, IndexError, MemoryError) as exc:
            error = exc
    if error is not None:
        raise _fail(path, f"Pinocchio cannot parse it ({_reason(noise, error)}); give a valid URDF") from None
    dirs = [str(path.parent)]
    with _captured_output() as noise:
        try:
            visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
            collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
            error = None
        except (RuntimeError, ValueError, TypeError, IndexError, MemoryError) as exc:
            error = exc
    if error is not None:
        notes.append(f"{path}: geometry not loaded ({_reason(noise, error)}); the dynamics do not need it")
        visual, collision = pin.GeometryModel(), pin.GeometryModel()
    q_ref = pin.neutral(model)
    srdf = path.with_suffix(".srdf")
    if srdf.exists():
        q_ref, srdf_notes = _reference_configuration(model, srdf)
        notes += srdf_notes + _rotor_parameters(model, srdf)
    return model, visual, collision, q_ref, notes


def _joint_ids(model: pin.Model, names: Iterable[str], source: str) -> list[int]:
    movable = list(model.names)[1:]
    ids = []
    for name in names:
        if name not in movable:
            close = difflib.get_close_matches(name, movable, n=3, cutoff=0.4)
            hint = f"did you mean {', '.join(close)}? " if close else ""
            raise RobotError(f"{source}: --lock {name}: no such joint; {hint}the joints are {', '.join(movable)}")
        ids.append(model.getJointId(name))
    return ids


def _reduced_reference(full: pin.Model, reduced: pin.Model, q_full: np.ndarray) -> np.ndarray:
    """The configuration of ``reduced`` whose joints are where they are in ``q_full``."""
    q = pin.neutral(reduced)
    for j in range(1, reduced.njoints):
        src = full.joints[full.getJointId(reduced.names[j])]
        dst = reduced.joints[j]
        q[dst.idx_q : dst.idx_q + dst.nq] = q_full[src.idx_q : src.idx_q + src.nq]
    return q


def load_robot(spec: str | Path, lock: Sequence[str] = ()) -> Robot:
    """Load a URDF file, or a stock robot by name, into a :class:`Robot` (gravity 9.81 along -z).

    ``spec`` is a path to a URDF file or the name of a fixed-base robot of example-robot-data
    (see :func:`list_stock_robots`). ``lock`` names joints to freeze at the reference
    configuration (Pinocchio's reduced model), e.g. a gripper's fingers. Armature and joint
    damping of the URDF stay in ``model.armature`` and ``model.damping``. Raises
    :class:`RobotError` with a one-line message for anything that cannot be simulated.
    """
    text = str(spec)
    if not text.strip():
        raise RobotError("the robot is empty; give a URDF path or a stock robot name (gvc-sim --list-robots)")
    packaged = PACKAGED / f"{text}.urdf"
    if "/" not in text and "\\" not in text and not _is(Path(text).exists) and _is(packaged.is_file):
        text = str(packaged)  # a robot shipped with gvc-pin, by name (``gvc-sim yasukawa``)
    path = Path(text)
    path_like = text.endswith((".urdf", ".xml")) or "/" in text or "\\" in text
    looks_like_file = _is(path.exists) or path_like
    if not _is(path.is_file) and not path_like and text in _stock_loaders():  # a stock name wins over a directory
        model, visual, collision, q_ref, source = _load_stock(text)
        label = f"{text} ({Path(source).name})"  # messages name the stock robot, not its long path
        try:
            warnings = [w.replace(source, label, 1) for w in validate_urdf(source)]
        except RobotError as exc:
            raise RobotError(str(exc).replace(source, label, 1)) from None
        name = source = text
    elif not looks_like_file:
        raise _unknown_robot(text)
    else:
        warnings = validate_urdf(path)
        model, visual, collision, q_ref, notes = _load_file(path)
        warnings += notes
        source, name = str(path), model.name or path.stem
        label = source

    if lock:
        ids = _joint_ids(model, lock, label)
        full = model
        model, (visual, collision) = pin.buildReducedModel(full, [visual, collision], ids, q_ref)
        q_ref = _reduced_reference(full, model, q_ref)
        warnings = [w for w in warnings if not any(f"joint {name!r} mimics" in w for name in lock)]
        if model.nv == 0:
            raise RobotError(f"{label}: --lock {','.join(lock)} freezes every joint; leave at least one free")
    if model.nv == 0:
        raise RobotError(f"{label}: no movable joint; a URDF with a revolute, continuous or prismatic joint is needed")
    model.gravity.linear = GRAVITY.copy()
    check_mass_matrix(model, q_ref, label)
    robot = Robot(
        name=name,
        source=source,
        model=model,
        visual_model=visual,
        collision_model=collision,
        q_reference=q_ref,
        warnings=tuple(" ".join(w.splitlines()) for w in warnings),  # one line each, whatever the names hold
        locked=tuple(lock),
    )
    for warning in robot.warnings:  # through Python's warnings (gvc-sim prints them as its own lines)
        _warnings.warn(warning, ValidationWarning, stacklevel=2)
    return robot
