"""Every setting of a gvc-sim run, described once: :data:`SETTINGS`.

A :class:`Setting` gives its name in the library (the :class:`~gvc_pin.scenario.Scenario` field or
the parsed option), its command-line spelling, what it holds and in which unit, its one check of a
value (``parse``: the text of an option, as gvc-sim, a ``--scenario`` file and a study give it;
``check``: a recorded field, as summary.json and :meth:`Scenario.from_dict` give it), its help
text, its role (``run``: it changes a run's numbers; ``output``: where and how a run is reported;
``command``: a command of its own, e.g. ``--list-robots``) and whether runs that differ in it can
advance in one batch (:mod:`gvc_pin.batch`).

From the schema come gvc-sim's parser (:func:`add_arguments`), the ``--scenario`` merge and a
study's values (:func:`value_of`), the fields of a recorded scenario (:func:`check_field`) and
the batch rule (:func:`batch_fields`). Each face spells a setting its own way
(:meth:`Setting.spelled`): ``--dt`` on the command line, ``dt`` in a file.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from . import args as types
from .gvc import ORDERINGS
from .robot import check_input_file
from .simulate import MAX_STEPS
from .trajectories import inline_table, trajectory_table
from .version import __version__

Role = Literal["run", "output", "command"]

CONDITIONS = "conditions (plant, actuators, sensors; all off by default)"
"""The help's group of the plant, actuator and sensor conditions."""


@dataclass(frozen=True)
class Setting:
    """One setting: ``name`` in the library, ``flags`` on the command line (none: a file key
    alone; ``("robot",)``: the positional ROBOT), its type and unit in words, ``parse`` (the
    option's text to its value, ``argparse.ArgumentTypeError`` otherwise) and ``check`` (a
    recorded field's value, ``ValueError`` otherwise), and how argparse shows it."""

    name: str
    flags: tuple[str, ...]
    help: str
    type: str = "text"
    unit: str = ""
    parse: Callable[[str], Any] | None = None
    check: Callable[[str, Any], Any] | None = None
    role: Role = "run"
    batch: bool = False
    """Whether runs that differ in it may share a batch (each run's plant is stepped by its own ABA)."""
    field: str | None = None
    """The Scenario field it sets (None: none, or not by this name)."""
    metavar: str | None = None
    default: Any = None
    choices: tuple[str, ...] | None = None
    action: str | None = None
    group: str | None = None
    hidden: bool = False
    recorded: str | None = None
    """What a recorded value must be, in the words of summary.json's reader (None: said by ``check``)."""

    @property
    def key(self) -> str:
        """Its name in a file (a study, a ``--scenario`` file): the long option without dashes."""
        long = next((f for f in self.flags if f.startswith("--")), None)
        return long[2:] if long else self.flags[0] if self.flags else self.name

    @property
    def is_flag(self) -> bool:
        """Whether it takes no value on the command line (true or false in a file)."""
        return self.action in ("store_true", "boolean", "version")

    def spelled(self, face: Literal["cli", "file"]) -> str:
        """``--dt`` (gvc-sim's messages) or ``dt`` (a file's)."""
        long = next((f for f in self.flags if f.startswith("--")), None)
        return (long or self.key) if face == "cli" else self.key


# --- checks of recorded values (summary.json, Scenario.from_dict) ------------------------------


def number(key: str, v: Any, positive: bool = False, minimum: float | None = None) -> float:
    """A finite number (booleans are not numbers), positive or >= ``minimum`` when asked."""
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ValueError(f"{key} must be a finite number, got {v!r}")
    if positive and not v > 0:
        raise ValueError(f"{key} must be positive, got {v!r}")
    if minimum is not None and v < minimum:
        raise ValueError(f"{key} must be >= {minimum:g}, got {v!r}")
    return float(v)


def numbers(key: str, v: Any, positive: bool = False, minimum: float | None = None) -> float | tuple[float, ...]:
    """A number or a non-empty list of them (each as :func:`number`)."""
    if isinstance(v, list | tuple):
        if not v:
            raise ValueError(f"{key} is an empty list; give a number or a list of numbers")
        return tuple(number(key, x, positive, minimum) for x in v)
    return number(key, v, positive, minimum)


def _coordinates(key: str, v: Any) -> tuple[float, ...]:
    if not isinstance(v, list | tuple) or not v:
        raise ValueError(f"{key} must be a list of numbers, got {v!r}")
    return tuple(number(key, x) for x in v)


def _positive(key: str, v: Any) -> float:
    return number(key, v, positive=True)


def _optional(check: Callable[[str, Any], Any]) -> Callable[[str, Any], Any]:
    """``check``, with None (unset) allowed."""

    def optional(key: str, v: Any) -> Any:
        return None if v is None else check(key, v)

    return optional


def _gains(key: str, v: Any) -> Any:
    return numbers(key, v, positive=True)


def _levels(key: str, v: Any) -> Any:
    return numbers(key, v, minimum=0.0)


def _limit(key: str, v: Any) -> Any:
    return "urdf" if v == "urdf" else _gains(key, v)


def _offset(key: str, v: Any) -> Any:
    return numbers(key, v)


def _level(key: str, v: Any) -> float:
    return number(key, v, minimum=0.0)


def _percent(key: str, v: Any) -> float:
    """A percentage in [0, 100), as ``--model-error`` takes it."""
    value = number(key, v)
    if not 0 <= value < 100:
        raise ValueError(f"{key} must be a percentage in [0, 100), got {v!r}")
    return value


def _friction(key: str, v: Any) -> tuple[Any, Any]:
    if not isinstance(v, list | tuple) or len(v) != 2:
        raise ValueError(
            f"friction must be a list of two (viscous, Coulomb), each a number >= 0 or a list of one "
            f"per joint, got {v!r}"
        )
    return (_levels(key, v[0]), _levels(key, v[1]))


def _noise(key: str, v: Any) -> tuple[float, float]:
    pair = _levels(key, v)
    if not isinstance(pair, tuple) or len(pair) != 2:
        raise ValueError(f"{key} must be a list of two numbers >= 0, got {v!r}")
    return (pair[0], pair[1])


def _whole(minimum: int) -> Callable[[str, Any], int]:
    def whole(key: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise ValueError(f"{key} must be a whole number >= {minimum}, got {v!r}")
        return v

    return whole


def _ordering(key: str, v: Any) -> str:
    if v not in ORDERINGS:
        raise ValueError(f"ordering must be one of {', '.join(ORDERINGS)}, got {v!r}")
    return str(v)


def _boolean(key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"{key} must be true or false, got {v!r}")
    return v


def _text(key: str, v: Any) -> str | None:
    if v is not None and not isinstance(v, str):
        raise ValueError(f"{key} must be a string, got {v!r}")
    return v


def _table(key: str, v: Any) -> dict[str, Any] | None:
    return None if v is None else trajectory_table(v)


# --- the schema ----------------------------------------------------------------------------------


def _seed(name: str, of: str) -> Setting:
    """The seed of one condition alone (``--model-error-seed``, ``--noise-seed``): ``--seed`` unless given."""
    return Setting(
        name,
        ("--" + name.replace("_", "-"),),
        f"seed of {of} alone (default --seed)",
        "whole number",
        "",
        types.seed,
        _optional(_whole(0)),
        field=name,
        metavar="SEED",
        group=CONDITIONS,
        batch=True,
    )


_COMMAND: dict[str, Any] = {"role": "command", "action": "store_true"}
_BATCH: dict[str, Any] = {"batch": True}

SETTINGS: tuple[Setting, ...] = (
    Setting(
        "robot",
        ("robot",),
        "URDF file of a fixed-base arm (e.g. robots/yasukawa.urdf) or a stock robot name (e.g. ur5, panda); "
        "optional with --from",
        parse=types.robot,
    ),
    Setting("version", ("--version",), "show program's version number and exit", role="command", action="version"),
    Setting(
        "list_robots",
        ("--list-robots",),
        "list the arms shipped with gvc-pin and the stock robots that load, and exit",
        **_COMMAND,
    ),
    Setting(
        "scenario",
        ("--scenario",),
        "TOML file of options by their CLI names (CLI wins)",
        "path",
        parse=Path,
        role="command",
        metavar="FILE.toml",
    ),
    Setting(
        "lock",
        ("--lock",),
        "freeze these joints (e.g. a gripper)",
        "names",
        parse=types.names,
        metavar="JOINT[,JOINT...]",
    ),
    Setting(
        "start",
        ("--start",),
        "start coordinates, one per joint velocity (rad, m for prismatic)",
        "numbers",
        "rad",
        types.numbers,
        _coordinates,
        recorded="a list of numbers (finite, one per coordinate)",
        field="start",
        **_BATCH,
    ),
    Setting(
        "goal",
        ("--goal",),
        "goal coordinates, one per joint velocity (rad, m for prismatic)",
        "numbers",
        "rad",
        types.numbers,
        _coordinates,
        recorded="a list of numbers (finite, one per coordinate)",
        field="goal",
        **_BATCH,
    ),
    Setting(
        "t_f",
        ("--t-f",),
        "duration of the quintic in s (default 1)",
        "number",
        "s",
        types.positive,
        _positive,
        recorded="a positive number",
        field="t_f",
        metavar="S",
        **_BATCH,
    ),
    Setting(
        "trajectory",
        ("--trajectory",),
        "the desired motion: a kind (its defaults), a TOML file with a top-level kind, a CSV file of samples "
        "(t,q_1,...) or an inline table '{kind = \"sine\", frequency = 1}' (default the quintic; "
        "see --list-trajectories)",
        "table",
        parse=types.trajectory,
        check=_table,
        field="trajectory",
        metavar="KIND|FILE",
        **_BATCH,
    ),
    Setting("list_trajectories", ("--list-trajectories",), "list the kinds of motion, and exit", **_COMMAND),
    Setting(
        "frame",
        ("--frame",),
        "the frame whose position is recorded (default the last frame)",
        check=_text,
        field="frame",
        metavar="NAME",
        **_BATCH,
    ),
    Setting(
        "from_",
        ("--from",),
        "repeat the run recorded in DIR/summary.json; options given here override the file's",
        "path",
        parse=Path,
        role="output",
        metavar="SUMMARY",
    ),
    Setting(
        "controller",
        ("--controller",),
        "which controllers to run (default classical,gvc, the paper's; see --list-controllers)",
        "names",
        parse=types.controllers,
        metavar="NAME[,NAME...]|all",
        **_BATCH,
    ),
    Setting(
        "list_controllers",
        ("--list-controllers",),
        "list the controllers, their laws and sources",
        **_COMMAND,
    ),
    Setting(
        "kd",
        ("--kd",),
        "K_D diagonal: one value or one per joint (default 9; nqv's is a rate, default 3 1/s)",
        "numbers",
        "N m s/rad",
        types.numbers,
        _optional(_gains),
        field="kd",
        **_BATCH,
    ),
    Setting(
        "lam",
        ("--lambda",),
        "Λ diagonal: one value or one per joint (default 12)",
        "numbers",
        "1/s",
        types.numbers,
        _gains,
        field="lam",
        **_BATCH,
    ),
    Setting(
        "offset",
        (),
        "start offset from the motion's start, one value or one per joint",
        "numbers",
        "rad",
        types.numbers,
        _offset,
        field="offset",
        **_BATCH,
    ),
    Setting(
        "dt",
        ("--dt",),
        "RK4 step in s (default 0.005, smaller when the arm's gains need it)",
        "number",
        "s",
        types.positive,
        _positive,
        recorded="a positive number",
        field="dt",
    ),
    Setting(
        "duration",
        ("--duration",),
        "simulated time in s (default 3)",
        "number",
        "s",
        types.positive,
        _positive,
        recorded="a positive number",
        field="duration",
    ),
    Setting(
        "ordering",
        ("--ordering",),
        "GVC factorization ordering (default loduha-ravani, the paper's)",
        "choice",
        check=_ordering,
        recorded=f"one of {', '.join(ORDERINGS)}",
        field="ordering",
        choices=tuple(ORDERINGS),
    ),
    Setting(
        "sampled",
        ("--sampled",),
        "hold the torque over each RK4 step (default: controller at every stage)",
        "bool",
        check=_boolean,
        recorded="true or false",
        field="sampled",
        action="boolean",
    ),
    Setting(
        "payload",
        ("--payload",),
        "point mass in kg at a frame (default the last)",
        "number",
        "kg",
        types.payload,
        _level,
        field="payload",
        metavar="MASS[@FRAME]",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "payload_frame",
        (),
        "the frame of the payload (default the last)",
        check=_text,
        field="payload_frame",
        hidden=True,
        **_BATCH,
    ),
    Setting(
        "model_error",
        ("--model-error",),
        "perturb the plant's inertias at random by ±PCT %%",
        "number",
        "%",
        types.percent,
        _percent,
        field="model_error",
        metavar="PCT",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "seed",
        ("--seed",),
        "seed of --model-error and --noise (default 0)",
        "whole number",
        "",
        types.seed,
        _whole(0),
        field="seed",
        group=CONDITIONS,
        **_BATCH,
    ),
    *(_seed(name, of) for name, of in (("model_error_seed", "--model-error"), ("noise_seed", "--noise"))),
    Setting(
        "plant",
        ("--plant",),
        "integrate another URDF of the same arm as the plant",
        "path",
        check=_text,
        field="plant",
        metavar="FILE.urdf",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "friction",
        ("--friction",),
        "unmodelled joint friction of the plant",
        "numbers",
        "N m s/rad, N m",
        types.pair,
        _friction,
        field="friction",
        metavar="VISCOUS[,COULOMB]",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "torque_limit",
        ("--torque-limit",),
        "|τ_k| <= limit (N m), or the URDF's effort",
        "numbers",
        "N m",
        types.limit,
        _optional(_limit),
        field="torque_limit",
        metavar="LIST|urdf",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "noise",
        ("--noise",),
        "Gaussian noise on the θ, θ̇ the controller reads",
        "numbers",
        "rad, rad/s",
        types.noise,
        _noise,
        field="noise",
        metavar="SIGMA_Q,SIGMA_V",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "control_rate",
        ("--control-rate",),
        "run the controller at HZ, zero-order hold",
        "number",
        "Hz",
        types.positive,
        _optional(_positive),
        field="control_rate",
        metavar="HZ",
        group=CONDITIONS,
    ),
    Setting(
        "armature",
        ("--armature",),
        "motor armature (reflected rotor inertia, kg m^2), one value or one per joint, in model and plant",
        "numbers",
        "kg m^2",
        types.nonnegative_numbers,
        _optional(_levels),
        field="armature",
        metavar="LIST",
        group=CONDITIONS,
    ),
    Setting(
        "gamma",
        ("--gamma",),
        "adaptation rate γ of the adaptive laws, relative to each body's size (default 0.001)",
        "numbers",
        "",
        types.nonnegative_numbers,
        _optional(_levels),
        field="gamma",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "switching",
        ("--switching",),
        "switching term K sat(σ/φ) of the sliding laws on their own sliding variable: one K or one per joint "
        "(default off)",
        "numbers",
        "N m",
        types.nonnegative_numbers,
        _optional(_levels),
        field="switching",
        metavar="K",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "boundary",
        ("--boundary",),
        "boundary layer φ of the switching term: one value or one per joint (default 0.05)",
        "numbers",
        "",
        types.numbers,
        _optional(_gains),
        field="boundary",
        metavar="PHI",
        group=CONDITIONS,
        **_BATCH,
    ),
    Setting(
        "record_every",
        ("--record-every",),
        "record every K-th RK4 step (default: ~5 ms apart)",
        "whole number",
        "",
        types.whole,
        _optional(_whole(1)),
        field="record_every",
        metavar="K",
    ),
    Setting(
        "record_dt",
        ("--record-dt",),
        "record a step every T seconds (rounded to steps)",
        "number",
        "s",
        types.positive,
        metavar="T",
    ),
    Setting(
        "max_steps",
        ("--max-steps",),
        f"refuse runs of more RK4 steps than this (default {MAX_STEPS})",
        "whole number",
        "",
        types.whole,
        _whole(1),
        field="max_steps",
    ),
    Setting(
        "out",
        ("--out",),
        "output directory (default results/)",
        "path",
        parse=types.out,
        role="output",
        default=Path("results"),
    ),
    Setting(
        "bench",
        ("--bench",),
        "time the controllers, an RK4 step and raw Pinocchio calls",
        role="output",
        action="store_true",
    ),
    Setting(
        "bench_batch",
        ("--bench-batch",),
        "time the batched lock-step simulator on a 1000-run gain study of both paper laws against the naive loop",
        **_COMMAND,
    ),
    Setting(
        "bench_scaling",
        ("--bench-scaling",),
        "time the controllers against nv: the paper's arm, ur5, panda (no fingers) and a 30-link chain",
        **_COMMAND,
    ),
    Setting("no_plots", ("--no-plots",), "do not write the figures", role="output", action="store_true"),
    Setting(
        "t_range",
        ("--t-range",),
        "the figures' time panels over [T0, T1] s (default: all)",
        "numbers",
        "s",
        types.time_range,
        role="output",
        metavar="T0,T1",
    ),
    Setting(
        "show",
        ("--show",),
        "also open the figures in a window (where a display exists)",
        role="output",
        action="store_true",
    ),
    Setting(
        "format",
        ("--format",),
        "file format of the figures (default png)",
        "choice",
        role="output",
        default="png",
        choices=("png", "pdf", "svg"),
    ),
    Setting("quiet", ("-q", "--quiet"), "print nothing but errors and warnings", role="output", action="store_true"),
    Setting(
        "html",
        ("--html",),
        "also write OUT/animation.html, a self-contained 3-D replay",
        role="output",
        action="store_true",
    ),
    Setting(
        "report",
        ("--report",),
        "also write OUT/report.html: table, metrics, figures, 3-D replay, configuration, in one offline page",
        role="output",
        action="store_true",
    ),
    Setting(
        "view",
        ("--view",),
        "replay the run live in meshcat (127.0.0.1) until Ctrl-C",
        role="output",
        action="store_true",
    ),
    Setting(
        "speed",
        ("--speed",),
        "--view replay speed, 1 = real time (default 1)",
        "number",
        "",
        types.positive,
        role="output",
        default=1.0,
    ),
    Setting(
        "host",
        ("--host",),
        "--view listens on ADDRESS (e.g. 0.0.0.0: every interface) instead of 127.0.0.1 (this machine alone)",
        role="output",
        metavar="ADDRESS",
    ),
    Setting("view_loops", ("--view-loops",), argparse.SUPPRESS, "whole number", parse=int, role="command"),
)
"""Every setting, in gvc-sim's ``--help`` order."""

BY_NAME = {s.name: s for s in SETTINGS}
BY_FIELD = {s.field: s for s in SETTINGS if s.field}


def setting(name: str) -> Setting:
    """The setting of a library name (``lam``, ``t_f``)."""
    return BY_NAME[name]


# --- faces -----------------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """gvc-sim's options, from :data:`SETTINGS` (their groups made as the first member asks)."""
    groups: dict[str, Any] = {}
    for s in SETTINGS:
        if not s.flags:
            continue
        where: Any = parser
        if s.group is not None:
            where = groups.get(s.group) or groups.setdefault(s.group, parser.add_argument_group(s.group))
        where.add_argument(*s.flags, **_argparse(s))
    return parser


def _argparse(s: Setting) -> dict[str, Any]:
    """The keyword arguments of ``add_argument`` for a setting."""
    kw: dict[str, Any] = {"help": s.help}
    if s.action == "version":
        return {**kw, "action": "version", "version": f"%(prog)s {__version__}"}
    if s.action == "boolean":
        return {**kw, "action": argparse.BooleanOptionalAction, "default": None}
    if s.action is not None:
        return {**kw, "action": s.action}
    if s.flags == (s.name,):  # positional
        kw["nargs"] = "?"
    elif s.name != s.key.replace("-", "_"):
        kw["dest"] = s.name
    for key in ("metavar", "choices"):
        if getattr(s, key) is not None:
            kw[key] = getattr(s, key)
    if s.parse is not None:
        kw["type"] = s.parse
    if s.default is not None:
        kw["default"] = s.default
    return kw


def in_file(key: str, roles: Iterable[Role]) -> Setting | None:
    """The setting a file key names (its CLI name, with ``_`` or ``-``, or its Scenario field),
    among those of the given roles."""
    roles = tuple(roles)
    for s in SETTINGS:
        if s.role in roles and not s.hidden and key in (s.key, s.key.replace("-", "_"), s.field):
            return s
    return None


def file_keys(roles: Iterable[Role]) -> list[str]:
    """The file keys of the settings of the given roles (for close matches)."""
    roles = tuple(roles)
    return [s.key for s in SETTINGS if s.role in roles and not s.hidden]


class SettingError(ValueError):
    """A bad value of a setting in a file: ``problem`` is ``flag`` (not true or false), ``choice``
    (not one of the choices), ``table`` (a table where a value belongs) or ``value`` (its parse
    refused it, ``str(self)`` says why); each face words it its own way."""

    def __init__(self, setting: Setting, problem: str, value: Any, message: str = ""):
        super().__init__(message)
        self.setting, self.problem, self.value = setting, problem, value


def text_of(value: Any) -> str:
    """A file value as an option's text: numbers exactly (repr), lists as comma lists, tables inline."""
    if isinstance(value, dict):
        return inline_table(value)
    if isinstance(value, list):
        return ",".join(map(text_of, value))
    return repr(value) if isinstance(value, float) else str(value)


def value_of(s: Setting, value: Any, folder: Path | None = None) -> Any:
    """The value of a setting given in a file (TOML: a number, a list, a string, a table, a
    boolean), checked as the option's text is: :class:`SettingError` otherwise. A trajectory
    table's files are found from ``folder``."""
    if s.is_flag:
        if not isinstance(value, bool):
            raise SettingError(s, "flag", value)
        return value
    if isinstance(value, dict) and folder is not None:
        if s.name != "trajectory":
            raise SettingError(s, "table", value)
        try:
            return trajectory_table(value, folder)
        except ValueError as exc:
            raise SettingError(s, "table", value, str(exc)) from None
    try:
        converted = s.parse(text_of(value)) if s.parse else text_of(value)
    except argparse.ArgumentTypeError as exc:
        raise SettingError(s, "value", value, str(exc)) from None
    if s.choices is not None and converted not in s.choices:
        raise SettingError(s, "choice", value)
    return converted


def defaults() -> dict[str, Any]:
    """Every setting's value when it is not given (what gvc-sim's parser leaves), by name."""
    out = {s.name: s.default for s in SETTINGS if s.flags and s.action != "version"}
    return {**out, **{s.name: False for s in SETTINGS if s.action == "store_true"}}


def check_field(key: str, value: Any) -> Any:
    """A recorded scenario field's value, checked (lists as tuples); ValueError naming the field."""
    s = BY_FIELD[key]
    assert s.check is not None
    return s.check(key, value)


def check_recorded(key: str, value: Any) -> str | None:
    """What a recorded field must be when its value fails its check (summary.json's words), or
    None when it passes (or the field has no such words)."""
    s = BY_FIELD.get(key)
    if s is None or s.recorded is None or s.check is None:
        return None
    try:
        s.check(key, value)
    except ValueError:
        return s.recorded
    return None


def batch_fields() -> tuple[str, ...]:
    """The Scenario fields in which runs of one batch must agree (the others may differ)."""
    return tuple(s.field for s in SETTINGS if s.field and not s.batch)


def batch_keys() -> frozenset[str]:
    """The file keys (a study's options) in which the runs of one batch may differ."""
    return frozenset(s.key for s in SETTINGS if s.batch)


__all__ = [
    "SETTINGS",
    "Setting",
    "SettingError",
    "add_arguments",
    "batch_fields",
    "batch_keys",
    "check_field",
    "check_recorded",
    "defaults",
    "file_keys",
    "in_file",
    "load_toml",
    "number",
    "numbers",
    "setting",
    "text_of",
    "value_of",
]


def load_toml(path: Path, what: str, error_names: bool = False) -> dict[str, Any]:
    """A TOML file read as a table; ValueError in one line naming ``path`` and asking for
    ``what`` (e.g. "a study TOML file") otherwise. ``error_names``: a too-deep file's message
    names the Python error."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    if path.exists() and not path.is_dir():  # a missing file and a folder get the messages below
        check_input_file(path, what.removeprefix("a ").removeprefix("an "))  # not a device or a FIFO, not huge
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file; give {what}") from None
    except IsADirectoryError:
        raise ValueError(f"{path}: is a directory; give {what}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid TOML ({exc}); fix the file") from None
    except (RecursionError, MemoryError) as exc:  # e.g. 100000 nested arrays
        name = f"{type(exc).__name__}: " if error_names else ""
        raise ValueError(f"{path}: not readable ({name}nested too deep or too large); fix the file") from None
