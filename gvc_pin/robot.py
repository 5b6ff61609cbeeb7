"""Robot loading: a URDF file or a stock robot into a Pinocchio model (the constant description).

The first link of the data flow robot -> dynamics -> factorization -> controller -> simulator.

* :func:`load_robot` takes a URDF path or the name of a fixed-base robot of example-robot-data
  (``"ur5"``, ``"panda"``, ...), optionally freezes some joints (``lock``), checks the model
  and returns a :class:`Robot`.
* :func:`validate_urdf` checks a URDF file before Pinocchio sees it (on the XML with lxml: every
  number, the tree, xacro left unexpanded, limits; then yourdfpy for required elements) and
  raises :class:`RobotError` with a one-line message naming the file, the element and the fix;
  physically doubtful but simulable data give warnings. :func:`check_input_file` refuses a
  directory, a device, a FIFO or a huge file before reading it.
* :func:`check_mass_matrix` checks that M is regular, each LDLᵀ pivot on its own joint's scale.
* :func:`is_paper_arm` recognizes the paper's arm by its content (masses, inertias, placements).
* :func:`check_configuration` checks joint coordinates (``--start``, ``--goal``) against the limits.
* :func:`list_stock_robots` lists the fixed-base robots of example-robot-data, from their URDF
  files only (no meshes are loaded), so it is quick.
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import math
import os
import re
import stat
import sys
import tempfile
import warnings as _warnings
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity of the paper's reading: 9.81 m/s^2 along -z of the base."""

MOVABLE_JOINT_TYPES = ("revolute", "continuous", "prismatic")
_SINGULAR_PIVOT = 1e-10  # relative size of an LDLᵀ pivot of M below which M counts as singular


class RobotError(ValueError):
    """A robot description that cannot be simulated; the message names the problem and the fix.

    Always one line: line breaks (a link named across two lines, say) become spaces."""

    def __init__(self, message: object = "") -> None:
        super().__init__(" ".join(str(message).splitlines()))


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

MAX_FILE_BYTES = 50 * 1024 * 1024
"""The largest robot, SRDF, summary or scenario file read (50 MB; a URDF with meshes apart is far smaller)."""

MASS_IMPLAUSIBLE = 1e4
"""A link mass above this (kg) is warned: a unit error, or not an arm."""
MOMENT_IMPLAUSIBLE = 1e6
"""A principal moment of inertia above this (kg m^2) is warned."""
TINY = 1e-9
"""A non-zero mass (kg) or principal moment (kg m^2) below this is warned: a unit error."""


def _fail(path: Path | str, message: str) -> RobotError:
    return RobotError(f"{path}: {message}")


def check_input_file(path: Path | str, what: str = "file", limit: int | None = None) -> Path:
    """``path`` if it names a regular file of at most ``limit`` bytes; else raise ValueError
    (:class:`RobotError`), without opening it: a directory, a device (/dev/zero), a FIFO or a
    huge file is refused before a byte is read. ``what`` names the file in the fix; ``limit``
    defaults to MAX_FILE_BYTES."""
    limit = MAX_FILE_BYTES if limit is None else limit
    p = Path(path)
    if not str(path).strip():
        raise RobotError(f"the {what} path is empty; give the path of a {what}")
    try:
        info = p.stat()
    except FileNotFoundError:
        raise _fail(p, f"no such file; give the path of a {what}") from None
    except (OSError, ValueError) as exc:  # permission, a name too long, a NUL byte
        raise _fail(p, f"cannot be read ({getattr(exc, 'strerror', None) or exc}); give the path of a {what}") from None
    if stat.S_ISDIR(info.st_mode):
        raise _fail(p, f"is a directory, not a {what}; give the file inside it")
    if not stat.S_ISREG(info.st_mode):
        raise _fail(p, f"is not a regular file (a device, a FIFO or a socket); give the path of a {what}")
    if info.st_size > limit:
        raise _fail(p, f"is {info.st_size / 2**20:.0f} MB, over the {limit / 2**20:.0f} MB limit; give a {what}")
    return p


def _is(test, failed: bool = False) -> bool:
    """``test()`` of a path, or ``failed`` when the name cannot be looked up at all (too long, say)."""
    try:
        return bool(test())
    except (OSError, ValueError):
        return failed


def _read_xml(path: Path):
    """The root element of an existing, non-empty, well-formed XML file, and its bytes."""
    from lxml import etree

    if not _is(path.exists) and not _is(path.is_symlink):
        raise _fail(path, "no such file; give the path of a URDF file or a stock robot name (gvc-sim --list-robots)")
    if _is(path.is_dir):
        urdfs = sorted(p.name for p in path.glob("*.urdf"))
        hint = f" (it holds {', '.join(urdfs[:3])})" if urdfs else ""
        raise _fail(path, f"is a directory, not a URDF file; give the .urdf file inside it{hint}")
    check_input_file(path, "URDF file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise _fail(path, f"cannot be read ({exc.strerror or exc}); give a readable URDF file") from None
    text = raw.lstrip()
    if text.startswith(b"\xef\xbb\xbf"):  # a byte-order mark
        text = text[3:].lstrip()
    if not text:
        raise _fail(path, "the file is empty; give a URDF file with a <robot> element")
    if not text.startswith(b"<"):
        raise _fail(path, "is not XML (it does not start with '<'); give a URDF file, an XML <robot> description")
    try:
        root = etree.fromstring(raw, etree.XMLParser(resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as exc:
        line = exc.lineno or (exc.position[0] if exc.position else "?")
        reason = str(exc.msg).split(", line")[0]
        if "prefix xacro" in reason:  # a xacro file that does not even declare its namespace
            raise _fail(path, f"unprocessed xacro at line {line} ({reason}); {_XACRO_FIX}") from None
        raise _fail(path, f"malformed XML at line {line}: {reason}; fix the XML (is a tag left unclosed?)") from None
    except (ValueError, MemoryError, RecursionError) as exc:  # e.g. a NUL byte in a string
        raise _fail(path, f"not readable as XML ({type(exc).__name__}: {exc}); give a URDF file") from None
    dtd = root.getroottree().docinfo.internalDTD
    entities = [e.name for e in dtd.iterentities()] if dtd is not None else []
    if entities:  # lxml would read them, Pinocchio's parser would not: the two would see different robots
        raise _fail(
            path,
            f"declares XML entities ({', '.join(entities[:3])}) that Pinocchio's parser does not expand; expand "
            "them first (xmllint --noent FILE) and give the result",
        )
    return root, raw


def _inertia_matrix(inertial) -> np.ndarray:
    return np.asarray(inertial.inertia if inertial.inertia is not None else np.zeros((3, 3)), dtype=float)


_XACRO_FIX = "run xacro first (xacro FILE.urdf.xacro > FILE.urdf) and give the URDF it writes"


def _check_xacro(path: Path, root) -> None:
    """A xacro file (``xacro:`` elements or attributes, ``${...}`` or ``$(...)`` in a value) has not
    been expanded: refuse it before anything reads its unexpanded numbers."""
    for element in root.iter():
        if not isinstance(element.tag, str):
            continue  # comments, processing instructions
        qname = _qname(element.tag)
        if qname[0] is not None and ("xacro" in qname[0] or element.prefix == "xacro"):
            raise _fail(path, f"unprocessed xacro: <xacro:{qname[1]}> at line {element.sourceline}; {_XACRO_FIX}")
        for attribute, value in element.attrib.items():
            ns, local = _qname(attribute)
            if ns is not None and "xacro" in ns:
                raise _fail(
                    path, f"unprocessed xacro: attribute xacro:{local} at line {element.sourceline}; {_XACRO_FIX}"
                )
            if "${" in value or "$(" in value:
                raise _fail(
                    path,
                    f"unprocessed xacro: <{qname[1]} {local}={value!r}> at line {element.sourceline}; {_XACRO_FIX}",
                )


def _qname(tag: str) -> tuple[str | None, str]:
    """(namespace, local name) of an lxml tag or attribute name ``{ns}local``."""
    if tag.startswith("{"):
        ns, _, local = tag[1:].partition("}")
        return ns, local
    return None, tag


_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?")
_NUMERIC: dict[str, dict[str, int]] = {  # tag -> attribute -> how many numbers it holds
    "origin": {"xyz": 3, "rpy": 3},
    "axis": {"xyz": 3},
    "limit": {"lower": 1, "upper": 1, "effort": 1, "velocity": 1},
    "dynamics": {"damping": 1, "friction": 1},
    "mass": {"value": 1},
    "inertia": {a: 1 for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "safety_controller": {"soft_lower_limit": 1, "soft_upper_limit": 1, "k_position": 1, "k_velocity": 1},
    "calibration": {"rising": 1, "falling": 1},
    "mimic": {"multiplier": 1, "offset": 1},
    "box": {"size": 3},
    "cylinder": {"radius": 1, "length": 1},
    "capsule": {"radius": 1, "length": 1},
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}


def _numbers(text: str, count: int) -> tuple[list[float] | None, str]:
    """The ``count`` finite numbers of an attribute value, or (None, why not)."""
    tokens = text.split()
    if count == 1 and text != text.strip():
        return None, "spaces around the number (Pinocchio's parser cannot read it)"
    for token in tokens:
        if not _NUMBER.fullmatch(token):
            what = "not a finite number" if token.lower().lstrip("+-") in ("nan", "inf", "infinity") else "not a number"
            return None, f"{token!r} is {what}"
    values = [float(t) for t in tokens]
    if len(values) != count:
        return None, f"{len(values)} number{'s' if len(values) != 1 else ''}, not {count}"
    bad = [t for t, v in zip(tokens, values, strict=True) if not math.isfinite(v)]
    if bad:
        return None, f"{bad[0]!r} overflows (not a finite number)"
    return values, ""


_COMMENT = re.compile(rb"<!--.*?-->", re.DOTALL)


def _check_separators(path: Path, raw: bytes) -> None:
    """The numbers of an attribute are separated by spaces only. An XML parser turns a tab or a
    line break inside an attribute into a space, but Pinocchio's parser (urdfdom) does not: it
    cannot read the value and silently drops the element (an <inertial> whose origin holds a tab
    weighs nothing), so this is checked on the file's bytes."""
    names = b"|".join(a.encode() for a in sorted({a for spec in _NUMERIC.values() for a in spec}))
    pattern = re.compile(rb"[\s<](" + names + rb")\s*=\s*(\"[^\"]*\"|'[^']*')")
    text = _COMMENT.sub(lambda m: b"\n" * m.group().count(b"\n"), raw)  # keep line numbers
    for match in pattern.finditer(text):
        value = match.group(2)[1:-1]
        if re.search(rb"[\t\r\n]", value):
            line = text.count(b"\n", 0, match.start(2)) + 1
            shown = value.decode("utf-8", "replace")
            raise _fail(
                path,
                f"line {line}: {match.group(1).decode()}={shown!r} holds a tab or a line break; separate the "
                "numbers with spaces only (Pinocchio's parser reads nothing else)",
            )


def _where(owner: str, chain: Sequence[str], attribute: str, value: str) -> str:
    return f"{owner} <{'><'.join(chain)} {attribute}={value!r}>"


def _check_elements(path: Path, root) -> None:
    """Every <link> and <joint> has a name, and every attribute of the URDF that holds numbers
    (origins of joints, inertials, visuals and collisions; axes, limits, dynamics, masses,
    inertias, safety controllers, calibrations, mimics, shapes, colours) holds the right count of
    finite numbers; a movable joint's axis has a length."""
    for kind in ("link", "joint"):
        for i, element in enumerate(root.findall(kind), start=1):
            if not element.get("name", "").strip():
                raise _fail(path, f"<{kind}> number {i} (line {element.sourceline}) has no name attribute; name it")
    owners = [(f"{e.tag} {e.get('name')!r}", e) for e in root if e.tag in ("link", "joint", "material")]
    for owner, element in owners:
        for sub in element.iter():
            if not isinstance(sub.tag, str) or sub.tag not in _NUMERIC:
                continue
            chain = [a.tag for a in reversed(list(sub.iterancestors())) if a is not root and a is not element]
            chain = [*chain, sub.tag]
            for attribute, count in _NUMERIC[sub.tag].items():
                value = sub.get(attribute)
                if value is None:
                    continue
                numbers, why = _numbers(value, count)
                if numbers is None:
                    plural = f"{count} finite numbers separated by spaces" if count > 1 else "a finite number"
                    raise _fail(path, f"{_where(owner, chain, attribute, value)}: {why}; give {plural}")
    _check_children(path, root)
    for element in root.findall("joint"):
        axis = element.find("axis")
        if element.get("type") in MOVABLE_JOINT_TYPES and axis is not None and axis.get("xyz") is not None:
            xyz, _ = _numbers(axis.get("xyz"), 3)
            if xyz is not None and math.hypot(*xyz) <= 1e-12:
                raise _fail(
                    path,
                    f"joint {element.get('name')!r} <axis xyz={axis.get('xyz')!r}>: the axis has zero length; "
                    "give the direction the joint moves along, e.g. '0 0 1'",
                )


_ONCE = {  # (owner tag, path below it) -> elements a URDF parser reads only the first of
    "link": ("inertial", "inertial/origin", "inertial/mass", "inertial/inertia"),
    "joint": ("parent", "child", "origin", "axis", "limit", "dynamics", "mimic", "safety_controller", "calibration"),
}
_SHAPES = ("box", "cylinder", "sphere", "mesh", "capsule")
_REQUIRED = {  # tag -> attributes Pinocchio's parser needs (without them it drops the element, or the file)
    "mass": ("value",),
    "inertia": ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"),
    "axis": ("xyz",),
    "mimic": ("joint",),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
    "mesh": ("filename",),
}


def _check_children(path: Path, root) -> None:
    """An element that a link or joint has once is there at most once (a parser would read the
    first and silently drop the others); every <geometry> holds exactly one shape."""
    for tag, children in _ONCE.items():
        for element in root.findall(tag):
            for child in children:
                found = element.findall(child)
                if len(found) > 1:
                    lines = ", ".join(str(e.sourceline) for e in found)
                    raise _fail(
                        path,
                        f"{tag} {element.get('name')!r} has {len(found)} <{child.replace('/', '><')}> (lines {lines}); "
                        "keep one",
                    )
    for element in root:
        if element.tag not in ("link", "joint"):
            continue
        owner = f"{element.tag} {element.get('name')!r}"
        for inertial in element.findall("inertial"):
            for child in ("mass", "inertia"):
                if inertial.find(child) is None:
                    raise _fail(
                        path,
                        f"{owner} <inertial> (line {inertial.sourceline}) has no <{child}>; give both <mass> and "
                        "<inertia> (Pinocchio's parser drops the <inertial> otherwise)",
                    )
        for sub in element.iter(*_REQUIRED):
            missing = [a for a in _REQUIRED[sub.tag] if sub.get(a) is None]
            if missing:
                chain = [a.tag for a in reversed(list(sub.iterancestors())) if a is not root and a is not element]
                where = "<" + "><".join([*chain, sub.tag]) + ">"
                raise _fail(
                    path,
                    f"{owner} {where} (line {sub.sourceline}) has no {', '.join(missing)} attribute; give "
                    f"{', '.join(_REQUIRED[sub.tag])}",
                )
    for element in root.findall("link"):
        for kind in ("visual", "collision"):
            for i, sub in enumerate(element.findall(kind), start=1):
                geometry = sub.findall("geometry")
                shapes = [e.tag for g in geometry for e in g if isinstance(e.tag, str)]
                if len(geometry) != 1 or len(shapes) != 1 or shapes[0] not in _SHAPES:
                    got = "no <geometry>" if not geometry else f"<geometry> holding {', '.join(shapes) or 'nothing'}"
                    raise _fail(
                        path,
                        f"link {element.get('name')!r} <{kind}> number {i} (line {sub.sourceline}) has {got}; give "
                        "one <geometry> with one <box>, <cylinder>, <sphere> or <mesh>",
                    )


JOINT_TYPES = (*MOVABLE_JOINT_TYPES, "fixed", "floating", "planar")


def _check_tree(path: Path, root) -> None:
    """The links and joints form one tree (on the XML): unique link and joint names, every joint
    has a parent and a child link that exist and differ, every link at most one parent joint, no
    cycle, exactly one root link."""
    links: dict[str, int] = {}
    for element in root.findall("link"):
        name = element.get("name")
        if name in links:
            lines = f"lines {links[name]} and {element.sourceline}"
            raise _fail(path, f"two links are named {name!r} ({lines}); rename one")
        links[name] = element.sourceline
    if not links:
        raise _fail(path, "<robot> has no <link>; a URDF needs at least one link")
    joints: dict[str, int] = {}
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (parent link, joint)
    for element in root.findall("joint"):
        name = element.get("name")
        if name in joints:
            lines = f"lines {joints[name]} and {element.sourceline}"
            raise _fail(path, f"two joints are named {name!r} ({lines}); rename one")
        joints[name] = element.sourceline
        kind = element.get("type")
        if kind not in JOINT_TYPES:
            raise _fail(
                path,
                f"joint {name!r} has type={kind!r}; give revolute, continuous, prismatic or fixed"
                if kind is not None
                else f"joint {name!r} has no type attribute; give type='revolute' (or continuous, prismatic, fixed)",
            )
        ends = {}
        for role in ("parent", "child"):
            sub = element.find(role)
            ends[role] = None if sub is None else sub.get("link")
            if ends[role] is None:
                raise _fail(path, f"joint {name!r} has no <{role} link='...'/>; name its {role} link")
            if ends[role] not in links:
                raise _fail(path, f"joint {name!r}: <{role} link={ends[role]!r}/> names no <link>; fix the link name")
        if ends["parent"] == ends["child"]:
            raise _fail(path, f"joint {name!r} has link {ends['child']!r} as its parent and its child; fix one of them")
        child = ends["child"]
        if child in parent_of:
            raise _fail(
                path,
                f"link {child!r} is the child of joints {parent_of[child][1]!r} and {name!r}; a link has one parent "
                "joint (a URDF is a tree): remove one of them",
            )
        parent_of[child] = (ends["parent"], name)
    for start in links:  # follow the parents up: a cycle comes back to a link already seen
        seen = [start]
        link = start
        while link in parent_of:
            link = parent_of[link][0]
            if link in seen:
                cycle = seen[seen.index(link) :][::-1]  # parent to child
                joints_in = [parent_of[x][1] for x in cycle]
                raise _fail(
                    path,
                    f"the joints {', '.join(map(repr, joints_in))} form a cycle through links "
                    f"{', '.join(map(repr, cycle))}; a URDF is a tree: remove one of those joints",
                )
            seen.append(link)
    roots = [name for name in links if name not in parent_of]
    if len(roots) > 1:
        shown = ", ".join(map(repr, roots[:5])) + (", ..." if len(roots) > 5 else "")
        raise _fail(
            path,
            f"{len(roots)} root links ({shown}): a URDF is one tree with one root; join them with joints or remove "
            "the extra links",
        )


def _check_joints(path: Path, root) -> list[str]:
    """Limits and dynamics (on the XML, numbers already checked): a revolute or prismatic joint has
    a <limit>; a <limit> has effort and velocity (Pinocchio's parser needs them), effort and
    velocity >= 0, lower <= upper (lower == upper is a warning); damping and friction >= 0."""
    warnings = []
    for element in root.findall("joint"):
        name, kind = element.get("name"), element.get("type")
        limit, dynamics = element.find("limit"), element.find("dynamics")
        if kind in ("revolute", "prismatic") and limit is None:
            raise _fail(
                path,
                f"joint {name!r} is {kind} but has no <limit>; add <limit lower=... upper=... effort=... "
                "velocity=.../> (or make it continuous)",
            )
        if limit is not None:
            for attribute in ("effort", "velocity"):
                value = limit.get(attribute)
                if value is None:
                    raise _fail(path, f"joint {name!r} <limit> has no {attribute} attribute; add it (>= 0)")
                if float(value) < 0:
                    raise _fail(path, f"joint {name!r} <limit {attribute}={value!r}> is negative; give a value >= 0")
            lower, upper = float(limit.get("lower", 0)), float(limit.get("upper", 0))
            if kind in ("revolute", "prismatic") and lower > upper:
                raise _fail(
                    path,
                    f"joint {name!r} <limit lower={limit.get('lower', '0')!r} upper={limit.get('upper', '0')!r}>: "
                    "lower > upper; swap them (lower <= upper)",
                )
            if kind in ("revolute", "prismatic") and lower == upper:
                warnings.append(
                    f"{path}: joint {name!r} <limit lower={lower:g} upper={upper:g}>: the joint cannot move; "
                    f"lock it with --lock {name}"
                )
        if dynamics is not None:
            for attribute in ("damping", "friction"):
                value = dynamics.get(attribute)
                if value is not None and float(value) < 0:
                    raise _fail(path, f"joint {name!r} <dynamics {attribute}={value!r}> is negative; give a value >= 0")
    return warnings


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


def _check_inertial(path: Path, link) -> list[str]:
    """Raise for a negative mass or an inertia with a negative principal moment; return warnings
    for a singular inertia (point mass, zero thickness), one that violates the triangle
    inequality a + b ≥ c of the principal moments, and implausible magnitudes (a mass above
    MASS_IMPLAUSIBLE kg or a principal moment above MOMENT_IMPLAUSIBLE kg m^2, or a non-zero one
    below TINY: a unit error)."""
    inertial = link.inertial
    mass = 0.0 if inertial is None or inertial.mass is None else float(inertial.mass)
    element = f"link {link.name!r} <inertial>"
    if not math.isfinite(mass):
        raise _fail(path, f"{element}: <mass value={mass}/> is not a finite number; give the mass in kg")
    if mass < 0:
        raise _fail(path, f"{element}: <mass value={mass:g}/> is negative; give a mass >= 0 kg")
    if inertial is None or mass == 0.0:
        return []
    warnings = []
    if mass > MASS_IMPLAUSIBLE or mass < TINY:
        side = f"above {MASS_IMPLAUSIBLE:g}" if mass > MASS_IMPLAUSIBLE else f"below {TINY:g}"
        warnings.append(f"{path}: {element}: mass {mass:g} kg is implausible ({side} kg: a unit error?); simulated")
    I = _inertia_matrix(inertial)
    if not np.all(np.isfinite(I)):
        raise _fail(path, f"{element}: <inertia> has a non-finite entry; give finite ixx ... izz in kg m^2")
    with np.errstate(all="ignore"):
        eig = np.linalg.eigvalsh(I)
    if not np.all(np.isfinite(eig)):
        raise _fail(path, f"{element}: <inertia> is too large to compute with (it overflows); give it in kg m^2")
    moments = ", ".join(f"{e:.4g}" for e in eig)
    tol = 1e-9 * max(abs(eig[-1]), 1e-300)
    if eig[0] < -tol:
        raise _fail(
            path,
            f"{element}: <inertia> is not positive definite (principal moments {moments} kg m^2); give ixx, iyy, "
            "izz > 0 with products of inertia small enough that every principal moment is positive",
        )
    if eig[-1] > MOMENT_IMPLAUSIBLE or 0 < eig[-1] < TINY:
        side = f"above {MOMENT_IMPLAUSIBLE:g}" if eig[-1] > MOMENT_IMPLAUSIBLE else f"below {TINY:g}"
        warnings.append(
            f"{path}: {element}: principal moments {moments} kg m^2 are implausible ({side} kg m^2: a unit "
            "error?); simulated"
        )
    if eig[0] <= tol:
        shape = "a point mass" if eig[-1] <= tol else "a body of zero thickness"
        warnings.append(
            f"{path}: {element}: <inertia> is singular ({shape}: principal moments {moments} kg m^2); simulated"
        )
    elif eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        warnings.append(
            f"{path}: {element}: principal moments {moments} kg m^2 violate the triangle inequality "
            "(no rigid body has them); simulated as given"
        )
    return warnings


_OPTIONAL_LIMIT = re.compile(r"<limit> .*attribute '(lower|upper)'")  # optional in URDF (default 0); yourdfpy asks


def _without_comments(root):
    """A copy of the XML tree without comments and processing instructions (yourdfpy fails on a
    comment where it expects an element)."""
    import copy

    from lxml import etree

    root = copy.deepcopy(root)
    etree.strip_elements(root, etree.Comment, etree.ProcessingInstruction, with_tail=False)
    return root


def validate_urdf(path: str | Path) -> list[str]:
    """Check a URDF file; return its warnings, or raise :class:`RobotError` (one line).

    Everything is checked on the XML before Pinocchio sees the file (Pinocchio's parser would
    silently drop an <inertial> whose origin it cannot read). Errors: an empty path, a missing
    file, a directory, not a regular file (a device, a FIFO), a file over MAX_FILE_BYTES, an
    empty file, not XML, malformed XML, declared XML entities (Pinocchio's parser would not expand
    them), XML that is not a URDF (root is not ``<robot>``),
    unprocessed xacro, an unnamed link or joint, an attribute holding numbers that holds
    something else, a non-finite number or the wrong count of numbers (:data:`_NUMERIC`), a
    movable joint's axis of zero length, a required element or attribute missing (an <inertial>
    without <mass> or <inertia>, an <inertia> without izz, ...), an element a link or joint has once given twice, a
    <visual> or <collision> without one shape, two links or two joints of one name, an unknown joint
    type, a joint without parent or child or naming a link that does not exist or whose parent
    is its child, a link with two parent joints, a cycle, several root links, a revolute or
    prismatic joint without <limit>, a <limit> without effort or velocity, negative effort or
    velocity, lower > upper, negative damping or friction, a missing required element or
    attribute as yourdfpy sees it, a floating or planar joint (the base must be fixed), no
    movable joint, a negative mass, an inertia tensor with a negative principal moment.
    Warnings: lower == upper (the joint cannot move), implausible masses and moments, singular
    inertias and inertias that violate the triangle inequality (physically impossible but
    simulable), massless links moved by a joint, mimic joints (simulated as independent joints).
    Whether the masses make M singular is checked on the model (:func:`check_mass_matrix`).
    """
    import yourdfpy

    if not str(path).strip():
        raise RobotError("the robot is empty; give a URDF path or a stock robot name (gvc-sim --list-robots)")
    path = Path(path)
    root, raw = _read_xml(path)
    tag = root.tag if isinstance(root.tag, str) else "?"
    if tag != "robot":
        raise _fail(path, f"XML but not a URDF: the root element is <{tag}>, not <robot>; give a URDF file")
    _check_xacro(path, root)
    _check_separators(path, raw)
    _check_elements(path, root)
    _check_tree(path, root)
    warnings = _check_joints(path, root)
    try:
        urdf = yourdfpy.URDF(
            robot=yourdfpy.URDF._parse_robot(xml_element=_without_comments(root)),
            build_scene_graph=False,
            load_meshes=False,
        )
    except KeyError as exc:
        raise _fail(path, f"not a valid URDF: an element misses its {exc} attribute; add it") from None
    except (ValueError, TypeError, AttributeError, IndexError, RecursionError, MemoryError) as exc:
        reason = _first_line(exc)
        raise _fail(path, f"not a valid URDF ({type(exc).__name__}: {reason}); fix the element's attributes") from None
    urdf.validate()
    errors = [e for e in urdf.errors if not _OPTIONAL_LIMIT.search(str(e))]
    if errors:
        first = str(errors[0]).strip().splitlines()[0].rstrip(".")
        raise _fail(path, f"not a valid URDF: {first}; fix that element")

    robot = urdf.robot
    _check_structure(path, robot)
    for link in robot.links:
        warnings += _check_inertial(path, link)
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


def _first_line(exc: Exception) -> str:
    """The gist of an exception's message in one line: Pinocchio's run to many lines, and its C++
    exceptions start with the source file (``From file: ...``), so their ``message:`` line (and
    the line after it, the loader's reason) is taken when there is one, else the first line."""
    lines = [x.strip() for x in str(exc).strip().splitlines() if x.strip()]
    if not lines:
        return type(exc).__name__
    for i, line in enumerate(lines):
        if line.startswith("message:"):
            gist = [line.removeprefix("message:").strip()]
            if i + 1 < len(lines) and not lines[i + 1].startswith("Hint"):
                gist.append(lines[i + 1])
            return ": ".join(x.rstrip(".") for x in gist if x)
    return lines[0]


@contextlib.contextmanager
def _captured_output() -> Iterator[list[str]]:
    """Send the C-level stdout and stderr (file descriptors 1 and 2) to a temporary file while
    the block runs, and put the lines written there into the list yielded (once the block ends).

    Pinocchio's URDF and SRDF parsers (urdfdom, C++) print their own ``Error: ...`` lines to fd 2
    whatever Python does with ``sys.stderr``; captured, they go into the one-line error instead.
    """
    lines: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    libc = _libc()
    saved: list[int] = []
    try:
        saved.extend(os.dup(fd) for fd in (1, 2))
    except OSError:  # stdout or stderr closed: nothing to protect
        for fd in saved:
            os.close(fd)
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            if libc is not None:
                libc.fflush(None)  # C stdio buffers (std::cout is synced with them) go to the file, not the user
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            lines.extend(x.strip() for x in tmp.read().decode("utf-8", "replace").splitlines() if x.strip())


def _libc():
    import ctypes

    try:
        return ctypes.CDLL(None)
    except OSError:  # pragma: no cover - no C library to flush (not on Linux or macOS)
        return None


def _reason(lines: Sequence[str], exc: Exception | None = None) -> str:
    """The cause of a Pinocchio failure: its first ``Error:`` line (urdfdom's root cause), else
    the exception's first line."""
    errors = [x.split(":", 1)[1].strip() for x in lines if x.startswith("Error:") and x.split(":", 1)[1].strip()]
    if errors:
        return errors[0]
    if exc is not None:
        return _first_line(exc)
    return lines[0] if lines else "no reason given"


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


def check_mass_matrix(model: pin.Model, q: np.ndarray, source: str) -> None:
    """Raise :class:`RobotError` when M(q) is singular, naming the joint whose pivot vanishes.

    The LDLᵀ pivots N_k of M (the paper's ordering, eq. 4) are the inertia each joint moves that
    the joints after it do not already move; a zero pivot means the joint carries no mass or
    inertia of its own (a massless last link, say). Each pivot is judged against its own joint's
    scale, never against the largest entry of M (a regular M with one huge inertia elsewhere is
    regular): N_k counts as zero when N_k <= 1e-10 M_kk (joint k moves nothing the others do not
    already move), or when M_kk itself is below 1e-12 of the size of the composite inertia joint
    k carries (the whole subtree's mass sits on its axis: a point mass or a massless subtree).
    """
    data = model.createData()
    M = pin.crba(model, data, np.asarray(q, dtype=float))  # symmetric (Pinocchio's Python crba fills both)
    if not np.all(np.isfinite(M)):
        raise RobotError(
            f"{source}: the mass matrix has non-finite entries; give masses and inertias of plausible size (kg, kg m^2)"
        )
    carried = np.zeros(model.nv)  # size of the composite inertia (mass and moments) each joint carries
    for j in range(1, model.njoints):
        Y = data.Ycrb[j]
        size = float(Y.mass) * (1.0 + float(np.dot(Y.lever, Y.lever))) + float(np.abs(Y.inertia).max())
        carried[model.idx_vs[j] : model.idx_vs[j] + model.nvs[j]] = size
    if not np.all(np.isfinite(carried)):
        raise RobotError(
            f"{source}: the masses and inertias are too large to compute with (they overflow); give masses and "
            "inertias of plausible size (kg, kg m^2)"
        )
    L = M.copy()
    singular: list[int] = []
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(model.nv):  # in-place LDLᵀ, skipping (and recording) vanishing pivots
            pivot = L[k, k]
            own = M[k, k]
            if not (pivot > _SINGULAR_PIVOT * own and own > 1e-12 * carried[k] and np.isfinite(pivot)):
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
"""Robots shipped inside the package, loadable by name: the paper's arm ``yasukawa`` and the
benchmark arms ``pelican``, ``slotine-li`` and ``puma560`` (robots/README.md)."""


def list_packaged_robots() -> list[StockRobot]:
    """The robots shipped with gvc-pin (``PACKAGED/*.urdf``), by name: the paper's arm first, then
    the others in alphabetical order."""
    out = []
    for urdf in sorted(PACKAGED.glob("*.urdf"), key=lambda p: (p.resolve() != PAPER_ARM_URDF.resolve(), p.stem)):
        with _captured_output():
            model = pin.buildModelFromUrdf(str(urdf))
        out.append(StockRobot(urdf.stem, str(urdf), model.nv))
    return out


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


class ValidationWarning(UserWarning):
    """A remark of the URDF validation: physically doubtful but simulable data (also in
    :attr:`Robot.warnings`)."""


# --- the paper's arm and configurations ------------------------------------------------------------

PAPER_ARM_URDF = PACKAGED / "yasukawa.urdf"
"""The paper's arm (Section 4): its URDF, the reference :func:`is_paper_arm` compares with."""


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


ABSURD_ANGLE = 100.0
"""A revolute or continuous coordinate beyond this (rad) is refused: not an angle."""
ABSURD_LENGTH = 100.0
"""A prismatic coordinate beyond this (m) is refused."""


def _is_prismatic(joint) -> bool:
    kind = joint.shortname()
    return kind.startswith("JointModelP") and not kind.startswith("JointModelPlanar")


def check_configuration(model: pin.Model, q, what: str) -> list[str]:
    """Warnings for coordinates outside the joint limits, naming joint, value and limits; raise
    ValueError for a non-finite or absurd one (beyond ABSURD_ANGLE rad, or ABSURD_LENGTH m for a
    prismatic joint). ``what`` names the input in the messages (e.g. ``"--start"``).

    ``q`` holds either the joint coordinates (size nv: one per joint velocity, rad or m, as
    ``--start`` takes them; a continuous joint's angle) or a configuration (size nq; a continuous
    joint's (cos, sin) is then not checked). Continuous joints have no limits.
    """
    x = np.asarray(q, dtype=float).ravel()
    if x.size == model.nv:
        index = model.idx_vs
    elif x.size == model.nq:
        index = model.idx_qs
    else:
        raise ValueError(f"{what}: {x.size} values for {model.nv} joint coordinates; give {model.nv}")
    warnings = []
    for j in range(1, model.njoints):
        joint, name = model.joints[j], model.names[j]
        if joint.nv != 1 or (x.size != model.nv and joint.nq != 1):
            continue
        value = float(x[index[j]])
        prismatic = _is_prismatic(joint)
        unit, absurd = ("m", ABSURD_LENGTH) if prismatic else ("rad", ABSURD_ANGLE)
        if not math.isfinite(value) or abs(value) > absurd:
            raise ValueError(
                f"{what}: joint {name!r} = {value:g} {unit} is absurd (beyond {absurd:g} {unit}); give joint "
                "coordinates in rad (m for prismatic joints)"
            )
        if joint.nq != 1:
            continue  # continuous: no limits
        lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
        if value < lo or value > hi:
            warnings.append(
                f"{what}: joint {name!r} = {value:g} {unit} is outside its limits [{lo:g}, {hi:g}] {unit}; "
                "simulated as given (joint limits are not enforced)"
            )
    return warnings
