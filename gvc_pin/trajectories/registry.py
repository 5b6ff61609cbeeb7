"""The trajectory registry: every kind of motion, built in or from another package, by name.

A kind is a class registered with :func:`register_trajectory`, built from its TOML table (a
mapping with a top-level ``kind``) by :func:`make_trajectory`::

    @gvc_pin.register_trajectory("my-motion")
    class MyMotion(gvc_pin.trajectories.Motion):
        keys = ("amplitude",)
        @classmethod
        def from_spec(cls, spec, model): ...      # ValueError naming the key (and joint, row)
        def sample(self, times): ...              # (θ_d, θ̇_d, θ̈_d), one row per time
        def spec(self): ...                       # its table, for summary.json

Third-party packages register theirs through the entry-point group ``gvc_pin.trajectories``
(``[project.entry-points."gvc_pin.trajectories"] my-motion = "my_package.module:MyMotion"``),
loaded the first time the registry is asked for a kind, as the controllers' plug-ins are.
Nothing outside this package knows which motions exist.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar, Protocol, TypeVar, cast

import pinocchio as pin

from ..plugins import load_entry_points
from .base import Trajectory, file_sha256

ENTRY_POINT_GROUP = "gvc_pin.trajectories"
DEFAULT_KIND = "quintic"
"""The motion of a run that names none: the paper's point-to-point quintic."""

SOURCE_KEYS = ("source", "source_sha256")
"""Where a table read from a TOML file came from (its path and SHA-256): recorded with the table
(summary.json), never passed to the kind."""

_NAME = re.compile(r"^[a-z][a-z0-9]*(-[a-z0-9]+)*$")


class TrajectoryKind(Protocol):
    """What the registry holds: a class built from its table, registered under ``kind``."""

    kind: ClassVar[str]

    @classmethod
    def from_spec(cls, spec: dict[str, Any], model: pin.Model) -> Trajectory: ...


_registry: dict[str, type[TrajectoryKind]] = {}
_entry_points_loaded = [False]

T = TypeVar("T", bound=type)


def register_trajectory(kind: str):
    """Class decorator: register a trajectory class under ``kind`` (lower-case words joined by
    hyphens). The class needs a classmethod ``from_spec(spec, model)``; it may declare ``keys``,
    the keys of its table besides ``kind`` (then unknown keys are refused and a scenario's
    ``start``, ``goal`` and ``t_f`` fill the ones it declares and the table leaves out).
    Registering a second class under a taken kind raises ``ValueError``."""
    if not isinstance(kind, str) or not _NAME.match(kind):
        raise ValueError(f"trajectory kind {kind!r} must be lower-case words joined by hyphens, e.g. 'my-motion'")

    def decorate(cls: T) -> T:
        if not (isinstance(cls, type) and callable(getattr(cls, "from_spec", None))):
            raise TypeError(
                f"register_trajectory({kind!r}) decorates a class with a from_spec classmethod, got {cls!r}"
            )
        known = _registry.get(kind)
        if known is not None and known is not cls and known.__qualname__ != cls.__qualname__:
            raise ValueError(f"a trajectory kind {kind!r} is registered already ({known.__module__}.{known.__name__})")
        registered = cast("type[TrajectoryKind]", cls)  # it has its from_spec: checked above
        registered.kind = kind
        _registry[kind] = registered
        return cls

    return decorate


def _load_entry_points() -> None:
    if _entry_points_loaded[0]:
        return
    _entry_points_loaded[0] = True
    load_entry_points(ENTRY_POINT_GROUP, _registry, register_trajectory, "trajectory")


def trajectory_kinds() -> tuple[str, ...]:
    """The registered kinds: the default (``quintic``) first, then in the order they registered
    (the built-in ones, then the plug-ins')."""
    _load_entry_points()
    return tuple(sorted(_registry, key=lambda k: k != DEFAULT_KIND))


def trajectory_class(kind: str) -> type[TrajectoryKind]:
    """The class registered under ``kind``; ``ValueError`` naming the known kinds otherwise."""
    _load_entry_points()
    try:
        return _registry[kind]
    except (KeyError, TypeError):
        raise ValueError(f"unknown trajectory kind {kind!r}; choose from {', '.join(trajectory_kinds())}") from None


def make_trajectory(spec: Mapping[str, Any], model: pin.Model, defaults: Mapping[str, Any] | None = None) -> Trajectory:
    """The motion of a table ``spec`` (its top-level ``kind`` and that kind's keys) on ``model``.

    ``defaults`` (a scenario's ``start``, ``goal``, ``t_f``) fill the keys the kind declares in
    its ``keys`` and ``spec`` leaves out. Raises ``ValueError`` in one line naming the key (and
    the joint or row) when the table is wrong."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"a trajectory is a table with a kind, got {spec!r:.60}")
    if "kind" not in spec:
        raise ValueError(f"the trajectory table has no kind; give kind = one of {', '.join(trajectory_kinds())}")
    cls = trajectory_class(spec["kind"])
    table = {k: v for k, v in spec.items() if k not in SOURCE_KEYS}
    for key, value in (defaults or {}).items():
        if key in getattr(cls, "keys", ()) and key not in table and value is not None:
            table[key] = value
    return cls.from_spec(table, model)


def describe() -> list[tuple[str, str]]:
    """(kind, first paragraph of its docstring in one line) of every registered kind
    (``--list-trajectories``)."""
    out = []
    for kind in trajectory_kinds():
        first = (_registry[kind].__doc__ or "").strip().split("\n\n")[0]
        out.append((kind, " ".join(first.replace("``", "").split())))
    return out


# --- the --trajectory option ---------------------------------------------------------------------


def trajectory_table(value: str | Mapping[str, Any], base: Path | None = None) -> dict[str, Any]:
    """The table of a ``--trajectory`` value: a kind's name (its defaults), a TOML file with a
    top-level ``kind``, a CSV file of samples (kind ``csv``), an inline TOML table
    (``"{kind = 'sine', frequency = 2}"``) or a table itself. Relative file names inside a table
    are taken relative to ``base`` (the directory of the file that holds the table); a table read
    from a TOML file records that file's path and SHA-256 (:data:`SOURCE_KEYS`). Checks the form
    only; :func:`make_trajectory` checks the keys against the robot."""
    if isinstance(value, Mapping):
        table = dict(value)
    elif not isinstance(value, str) or not value.strip():
        raise ValueError("--trajectory is empty; give a kind (e.g. sine), a .toml or .csv file")
    elif value.strip().startswith("{"):
        table = _inline_toml(value)
    elif _NAME.match(value.strip()) and not Path(value).exists():
        table = {"kind": value.strip()}
    else:
        path = Path(value)
        if path.suffix.lower() == ".csv":
            table = {"kind": "csv", "file": str(path)}
        else:
            table = read_toml(path)
            base = path.resolve().parent
            digest = file_sha256(path)
            table.update(source=str(path.resolve()), source_sha256=digest)
    if "kind" not in table:
        raise ValueError(f"the trajectory table has no kind; give kind = one of {', '.join(trajectory_kinds())}")
    if not isinstance(table["kind"], str):
        raise ValueError(f"the trajectory's kind must be a name, got {table['kind']!r:.60}")
    trajectory_class(table["kind"])
    if isinstance(table.get("file"), str) and base is not None and not Path(table["file"]).is_absolute():
        table["file"] = str(base / table["file"])
    if isinstance(table.get("file"), str):
        table["file"] = str(Path(table["file"]).resolve()) if Path(table["file"]).exists() else table["file"]
    return table


def _toml():
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    return tomllib


def _inline_toml(text: str) -> dict[str, Any]:
    tomllib = _toml()
    try:
        table = tomllib.loads(f"trajectory = {text.strip()}")["trajectory"]
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
        raise ValueError(f"--trajectory {text!r:.60} is not an inline TOML table ({exc}); fix it") from None
    if not isinstance(table, dict):
        raise ValueError(f"--trajectory {text!r:.60} is not a table; give {{kind = ..., ...}}")
    return table


def read_toml(path: Path) -> dict[str, Any]:
    """The table of a trajectory file (TOML with a top-level ``kind``); one-line ``ValueError``
    naming the file otherwise."""
    from ..robot import check_input_file

    tomllib = _toml()
    if not path.exists():
        raise ValueError(
            f"--trajectory {path}: no such file or kind; give a kind ({', '.join(trajectory_kinds())}), "
            "a .toml or a .csv file"
        )
    check_input_file(path, "trajectory file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"--trajectory {path}: not valid TOML ({exc}); fix the file") from None
    except (RecursionError, MemoryError) as exc:
        raise ValueError(f"--trajectory {path}: not readable ({type(exc).__name__}); fix the file") from None
    except OSError as exc:
        raise ValueError(f"--trajectory {path}: cannot be read ({exc.strerror or exc})") from None


def inline_table(table: Mapping[str, Any]) -> str:
    """A table as an inline TOML table, ``{kind = "sine", frequency = 2.0}``: what
    :func:`trajectory_table` reads back (the command line of a study's run)."""
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()) + "}"


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isfinite(value):
            return repr(value)
        return "nan" if math.isnan(value) else ("-inf" if value < 0 else "inf")
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        return inline_table(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ValueError(f"a trajectory value must be a number, string, list or table, got {value!r:.60}")
