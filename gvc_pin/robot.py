"""Robot loading: a URDF file or a stock robot into a Pinocchio model (the constant description).

The first link of the data flow robot -> dynamics -> factorization -> controller -> simulator.

* :func:`load_robot` takes a URDF path or the name of a fixed-base robot of example-robot-data
  (``"ur5"``, ``"panda"``, ...), optionally freezes some joints (``lock``), checks the model
  and returns a :class:`Robot`.
* :func:`validate_urdf` checks a URDF file before Pinocchio sees it (yourdfpy for the
  structure) and raises :class:`RobotError` with a one-line message naming the file, the element
  and the fix; physically doubtful but simulable data give warnings.
* :func:`list_stock_robots` lists the fixed-base robots of example-robot-data, from their URDF
  files only (no meshes are loaded), so it is quick.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity of the paper's reading: 9.81 m/s^2 along -z of the base."""

MOVABLE_JOINT_TYPES = ("revolute", "continuous", "prismatic")
_SINGULAR_PIVOT = 1e-10  # relative size of an LDLᵀ pivot of M below which M counts as singular


class RobotError(ValueError):
    """A robot description that cannot be simulated; the message names the problem and the fix."""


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


# --- validation of a URDF file ------------------------------------------------------------------


def _fail(path: Path | str, message: str) -> RobotError:
    return RobotError(f"{path}: {message}")


def _read_xml(path: Path):
    """The root element of an existing, non-empty, well-formed XML file."""
    from lxml import etree

    if not path.exists():
        raise _fail(path, "no such file; give the path of a URDF file or a stock robot name (gvc-sim --list-robots)")
    if path.is_dir():
        urdfs = sorted(p.name for p in path.glob("*.urdf"))
        hint = f" (it holds {', '.join(urdfs[:3])})" if urdfs else ""
        raise _fail(path, f"is a directory, not a URDF file; give the .urdf file inside it{hint}")
    raw = path.read_bytes()
    if not raw.strip():
        raise _fail(path, "the file is empty; give a URDF file with a <robot> element")
    text = raw.lstrip()
    if text.startswith(b"\xef\xbb\xbf"):
        text = text[3:].lstrip()
    if not text.startswith(b"<"):
        raise _fail(path, "is not XML (it does not start with '<'); give a URDF file, an XML <robot> description")
    try:
        return etree.fromstring(raw, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as exc:
        line = exc.lineno or (exc.position[0] if exc.position else "?")
        reason = str(exc.msg).split(", line")[0]
        raise _fail(path, f"malformed XML at line {line}: {reason}; fix the XML (is a tag left unclosed?)") from None


def _inertia_matrix(inertial) -> np.ndarray:
    return np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)


_NUMERIC = {
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "limit": ("lower", "upper", "effort", "velocity"),
    "dynamics": ("damping", "friction"),
}


def _check_elements(path: Path, root) -> None:
    """Every <link> and <joint> has a name, and every number yourdfpy reads is a number."""
    for kind in ("link", "joint"):
        for i, element in enumerate(root.findall(kind), start=1):
            if not element.get("name"):
                raise _fail(path, f"<{kind}> number {i} (line {element.sourceline}) has no name attribute; name it")
            owner = f"{kind} {element.get('name')!r}"
            for tag, attributes in _NUMERIC.items():
                for sub in element.iter(tag):
                    for attribute in attributes:
                        value = sub.get(attribute)
                        if value is None:
                            continue
                        try:
                            float(value)
                        except ValueError:
                            raise _fail(
                                path, f"{owner} <{tag} {attribute}={value!r}>: not a number; give a number"
                            ) from None


def _check_structure(path: Path, robot) -> None:
    """Links exist, the base is fixed, at least one joint moves (on yourdfpy's robot)."""
    links = {link.name for link in robot.links}
    if not links:
        raise _fail(path, "<robot> has no <link>; a URDF needs at least one link")
    for joint in robot.joints:
        for role, name in (("parent", joint.parent), ("child", joint.child)):
            if name not in links:
                raise _fail(path, f"joint {joint.name!r}: <{role} link={name!r}/> names no <link>; fix the link name")
        if joint.type in ("floating", "planar"):
            raise _fail(
                path,
                f"joint {joint.name!r} is {joint.type}: gvc-sim simulates fixed-base arms whose joints are all "
                "actuated; make it fixed (or revolute, continuous, prismatic)",
            )
    if not any(j.type in MOVABLE_JOINT_TYPES for j in robot.joints):
        kinds = sorted({j.type for j in robot.joints}) or ["no joint at all"]
        raise _fail(
            path,
            f"no movable joint ({', '.join(kinds)}); a fixed-base arm needs a revolute, continuous or prismatic joint",
        )


def _check_inertial(path: Path, link) -> str | None:
    """Raise for a negative mass or an inertia with a negative principal moment; return a warning
    for a singular inertia (point mass, zero thickness) or one that violates the triangle
    inequality a + b ≥ c of the principal moments."""
    inertial = link.inertial
    mass = 0.0 if inertial is None or inertial.mass is None else float(inertial.mass)
    element = f"link {link.name!r} <inertial>"
    if not math.isfinite(mass):
        raise _fail(path, f"{element}: <mass value={mass}/> is not a finite number; give the mass in kg")
    if mass < 0:
        raise _fail(path, f"{element}: <mass value={mass:g}/> is negative; give a mass >= 0 kg")
    if inertial is None or mass == 0.0:
        return None
    I = _inertia_matrix(inertial)
    if not np.all(np.isfinite(I)):
        raise _fail(path, f"{element}: <inertia> has a non-finite entry; give finite ixx ... izz in kg m^2")
    eig = np.linalg.eigvalsh(I)
    moments = ", ".join(f"{e:.4g}" for e in eig)
    tol = 1e-9 * max(abs(eig[-1]), 1e-300)
    if eig[0] < -tol:
        raise _fail(
            path,
            f"{element}: <inertia> is not positive definite (principal moments {moments} kg m^2); give ixx, iyy, "
            "izz > 0 with products of inertia small enough that every principal moment is positive",
        )
    if eig[0] <= tol:
        shape = "a point mass" if eig[-1] <= tol else "a body of zero thickness"
        return f"{path}: {element}: <inertia> is singular ({shape}: principal moments {moments} kg m^2); simulated"
    if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        return (
            f"{path}: {element}: principal moments {moments} kg m^2 violate the triangle inequality "
            "(no rigid body has them); simulated as given"
        )
    return None


def validate_urdf(path: str | Path) -> list[str]:
    """Check a URDF file; return its warnings, or raise :class:`RobotError` (one line).

    Errors: missing file, directory, empty file, not XML, malformed XML, XML that is not a URDF
    (root is not ``<robot>``, an unnamed link or joint, a non-numeric attribute, a missing
    required element or attribute as yourdfpy sees it, a joint naming a link that does not
    exist), a floating or planar joint (the base must be fixed), no movable joint, a negative or
    non-finite mass, an inertia tensor with a negative principal moment. Warnings: singular
    inertias and inertias that violate the triangle inequality (physically impossible but
    simulable), massless links moved by a joint, mimic joints (simulated as independent joints).
    Whether the masses make M singular is checked on the model (:func:`check_mass_matrix`).
    """
    import yourdfpy

    path = Path(path)
    root = _read_xml(path)
    tag = root.tag if isinstance(root.tag, str) else "?"
    if tag != "robot":
        raise _fail(path, f"XML but not a URDF: the root element is <{tag}>, not <robot>; give a URDF file")
    _check_elements(path, root)
    try:
        urdf = yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=root), build_scene_graph=False, load_meshes=False
        )
    except KeyError as exc:
        raise _fail(path, f"not a valid URDF: an element misses its {exc} attribute; add it") from None
    except (ValueError, TypeError, AttributeError, IndexError) as exc:
        raise _fail(path, f"not a valid URDF ({exc}); fix the element's attributes") from None
    if not urdf.validate():
        first = str(urdf.errors[0]).strip().rstrip(".")
        raise _fail(path, f"not a valid URDF: {first}; fix that element")

    robot = urdf.robot
    _check_structure(path, robot)
    warnings = [w for w in (_check_inertial(path, link) for link in robot.links) if w]
    moved_by = {j.child: j for j in robot.joints if j.type in MOVABLE_JOINT_TYPES}
    for link in robot.links:
        if link.name in moved_by and (link.inertial is None or not link.inertial.mass):
            warnings.append(
                f"{path}: link {link.name!r} moved by joint {moved_by[link.name].name!r} has no mass; "
                "fine if the links after it carry inertia"
            )
    for joint in robot.joints:
        if joint.mimic is not None:
            warnings.append(
                f"{path}: joint {joint.name!r} mimics {joint.mimic.joint!r}; it is simulated as an independent "
                "joint (lock it with --lock to freeze it)"
            )
    return warnings


# --- stock robots (example-robot-data) ----------------------------------------------------------


@dataclass(frozen=True)
class StockRobot:
    """A fixed-base robot of example-robot-data: its name, URDF file and number of joints."""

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
            model = pin.buildModelFromUrdf(urdf)
            check_mass_matrix(model, pin.neutral(model), urdf)
        except (RobotError, RuntimeError, ValueError):
            continue
        out.append(StockRobot(name, urdf, model.nv))
    return out


def _unknown_robot(spec: str) -> RobotError:
    names = [r.name for r in list_stock_robots()]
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
    try:
        wrapper = example_robot_data.load(name)
    except (OSError, RuntimeError, ValueError) as exc:
        raise RobotError(f"{name}: example-robot-data cannot load it ({exc}); choose another robot") from None
    urdf = str(Path(getattr(wrapper, "urdf", None) or _stock_urdf(loader) or name).resolve())
    return wrapper.model, wrapper.visual_model, wrapper.collision_model, np.array(wrapper.q0, dtype=float), urdf


def _first_line(exc: Exception) -> str:
    """The first line of an exception's message (Pinocchio's can run to many lines)."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _load_file(path: Path) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel, np.ndarray, list[str]]:
    notes: list[str] = []
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise _fail(path, f"Pinocchio cannot parse it ({_first_line(exc)}); give a valid URDF") from None
    try:
        dirs = [str(path.parent)]
        visual = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.VISUAL, package_dirs=dirs)
        collision = pin.buildGeomFromUrdf(model, str(path), pin.GeometryType.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        notes.append(f"{path}: geometry not loaded ({_first_line(exc)}); the dynamics do not need it")
        visual, collision = pin.GeometryModel(), pin.GeometryModel()
    q_ref = pin.neutral(model)
    srdf = path.with_suffix(".srdf")
    if srdf.is_file():
        try:
            pin.loadReferenceConfigurations(model, str(srdf), False)
            if len(model.referenceConfigurations):
                q_ref = np.array(next(iter(model.referenceConfigurations.values())), dtype=float)
        except (RuntimeError, ValueError) as exc:
            notes.append(f"{srdf}: reference configuration not read ({exc}); starting from neutral")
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


def check_mass_matrix(model: pin.Model, q: np.ndarray, source: str) -> None:
    """Raise :class:`RobotError` when M(q) is singular, naming the joint whose pivot vanishes.

    The LDLᵀ pivots N_k of M (the paper's ordering, eq. 4) are the inertia each joint moves that
    the joints after it do not already move; a zero pivot means the joint carries no mass or
    inertia of its own (a massless last link, say).
    """
    data = model.createData()
    M = pin.crba(model, data, q)  # symmetric (Pinocchio's Python crba fills both triangles)
    scale = max(float(np.max(np.abs(np.diag(M)))), 1e-300)
    L = M.copy()
    singular: list[int] = []
    for k in range(model.nv):  # in-place LDLᵀ, skipping (and recording) vanishing pivots
        pivot = L[k, k]
        if not pivot > _SINGULAR_PIVOT * scale:
            singular.append(k)
            continue
        L[k + 1 :, k] /= pivot
        L[k + 1 :, k + 1 :] -= pivot * np.outer(L[k + 1 :, k], L[k + 1 :, k])
    if singular:
        joints = list(dict.fromkeys(joint_of_velocity(model, k) for k in singular))
        links = [_child_link(model, j) for j in joints]
        which = ", ".join(repr(j) for j in joints)
        raise RobotError(
            f"{source}: the mass matrix is singular: joint{'s' if len(joints) > 1 else ''} {which} "
            f"move{'' if len(joints) > 1 else 's'} no mass or inertia of {'their' if len(joints) > 1 else 'its'} own; "
            f"give link{'s' if len(links) > 1 else ''} {', '.join(repr(x) for x in links)} a mass and inertia, "
            f"or freeze {'them' if len(joints) > 1 else 'it'} with --lock {','.join(joints)}"
        )


def joint_of_velocity(model: pin.Model, index: int) -> str:
    """Name of the joint owning velocity coordinate ``index``."""
    for j in range(1, model.njoints):
        if model.idx_vs[j] <= index < model.idx_vs[j] + model.nvs[j]:
            return model.names[j]
    return f"#{index}"


def _child_link(model: pin.Model, joint: str) -> str:
    jid = model.getJointId(joint)
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == jid:
            return frame.name
    return joint


PACKAGED = Path(__file__).parent / "robots"
"""Robots shipped inside the package, loadable by name: the paper's arm ``yasukawa``."""


def load_robot(spec: str | Path, lock: Sequence[str] = ()) -> Robot:
    """Load a URDF file, or a stock robot by name, into a :class:`Robot` (gravity 9.81 along -z).

    ``spec`` is a path to a URDF file or the name of a fixed-base robot of example-robot-data
    (see :func:`list_stock_robots`). ``lock`` names joints to freeze at the reference
    configuration (Pinocchio's reduced model), e.g. a gripper's fingers. Armature and joint
    damping of the URDF stay in ``model.armature`` and ``model.damping``. Raises
    :class:`RobotError` with a one-line message for anything that cannot be simulated.
    """
    text = str(spec)
    packaged = PACKAGED / f"{text}.urdf"
    if text and "/" not in text and "\\" not in text and not Path(text).exists() and packaged.is_file():
        text = str(packaged)  # a robot shipped with gvc-pin, by name (``gvc-sim yasukawa``)
    path = Path(text)
    path_like = text.endswith((".urdf", ".xml")) or "/" in text or "\\" in text
    looks_like_file = path.exists() or path_like
    if not path.is_file() and not path_like and text in _stock_loaders():  # a stock name wins over a directory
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
    return Robot(
        name=name,
        source=source,
        model=model,
        visual_model=visual,
        collision_model=collision,
        q_reference=q_ref,
        warnings=tuple(warnings),
        locked=tuple(lock),
    )
