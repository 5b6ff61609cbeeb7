"""A tuning file: a base scenario (``[base]``, as in a study file), what to tune and how.

```toml
[base]                                  # any gvc-sim option by its CLI name, ROBOT as `robot`
robot = "robots/yasukawa.urdf"
[tune]
controller = ["classical", "gvc"]       # each tuned on its own: same budget, same seed
trials = 60                             # per controller
seed = 1
objective = "e_int"                     # a metric; a list of two or more: a Pareto front
constraints = ["peak_tau_1 <= 500"]     # METRIC <= NUMBER or METRIC >= NUMBER
batch = 10                              # trials per generation, evaluated as one batch
sampler = "tpe"                         # tpe (default), cmaes, random; nsga2 (default for a front)
[tune.space]                            # any numeric run option: a range, or one per joint
kd = {low = 1, high = 100, log = true}
lambda = {low = 2, high = 50, log = true, per_joint = true}
[tune.robust]                           # optional: the objective over n draws of conditions
n = 8
seed = 2
aggregate = "mean"                      # or a quantile in [0, 1], e.g. 0.9
payload = {low = 0, high = 5}           # distributions as in a study's [random]
```
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Any

from ..metrics import METRICS
from ..study.spec import StudyError, finite, option_name, read_file, section
from ..study.spec import parse as parse_study

TUNE_KEYS = ("controller", "trials", "seed", "objective", "constraints", "batch", "sampler", "storage")
SAMPLERS = ("tpe", "cmaes", "random", "nsga2")
STORAGES = ("journal", "sqlite")
DEFAULT_BATCH = 10
CONTROLLER_SETTINGS = {"kd": "kd", "lambda": "lam", "gamma": "gamma", "switching": "switching", "boundary": "boundary"}
"""gvc-sim options that are controller settings, and the setting each sets (a controller that does
not take one cannot be tuned over it)."""
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][\w]*)\s*(<=|>=)\s*(\S+)\s*$")


class TuneError(StudyError):
    """A bad tuning file: one line naming the key and the fix."""


@dataclass(frozen=True)
class Parameter:
    """One searched value: ``name`` (the column and Optuna's name: ``kd`` or ``kd_2``), the
    gvc-sim ``option`` it sets, its ``joint`` (0-based) for a per-joint one, and its range.
    A controller that does not take the option (``kd`` for computed torque) is not searched over
    it (its column is empty)."""

    name: str
    option: str
    low: float
    high: float
    log: bool = False
    integer: bool = False
    joint: int | None = None


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` (``op`` "<=") or ``metric >= bound``; met when ``violation <= 0``."""

    metric: str
    op: str
    bound: float

    def violation(self, value: float) -> float:
        """Optuna's constraint value: <= 0 when met (a NaN metric is a violation)."""
        if not math.isfinite(value):
            return math.inf
        return value - self.bound if self.op == "<=" else self.bound - value

    def __str__(self) -> str:
        return f"{self.metric} {self.op} {self.bound:g}"


@dataclass(frozen=True)
class Tune:
    """A parsed tuning file. ``draws`` are the conditions every trial is evaluated under (the
    options of each robust draw, or the base alone); ``aggregate`` is ``"mean"`` or a quantile."""

    path: Path
    table: dict[str, Any]
    base: dict[str, Any]
    controllers: tuple[str, ...]
    trials: int
    seed: int
    objectives: tuple[str, ...]
    constraints: tuple[Constraint, ...]
    space: tuple[Parameter, ...]
    batch: int
    sampler: str
    storage: str
    draws: tuple[dict[str, Any], ...]
    takes: dict[str, tuple[str, ...]]
    robust: bool = False
    aggregate: str | float = "mean"

    def space_of(self, controller: str) -> tuple[Parameter, ...]:
        """The searched values a controller takes (``kd`` is no setting of computed torque)."""
        return tuple(p for p in self.space if p.name in self.takes[controller])

    @property
    def pareto(self) -> bool:
        return len(self.objectives) > 1

    def options(self, params: dict[str, float], draw: dict[str, Any], controller: str) -> dict[str, Any]:
        """The gvc-sim options of one trial's run under one draw: the draw (base included), the
        searched values (per-joint ones gathered into the option's list) and the controller."""
        out = dict(draw)
        per_joint: dict[str, dict[int, float]] = {}
        for p in self.space:
            if p.name not in params:
                continue
            value = params[p.name]
            if p.joint is None:
                out[p.option] = value
            else:
                per_joint.setdefault(p.option, {})[p.joint] = value
        for option, values in per_joint.items():
            out[option] = [values[k] for k in sorted(values)]
        out["controller"] = controller
        return out


def _whole(value: Any, what: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise TuneError(f"{what} must be a whole number >= {minimum}, got {value!r}")
    return value


def _finite(value: Any, what: str) -> float:
    return float(finite(value, what, TuneError))


def _names(value: Any, what: str) -> tuple[str, ...]:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, list) or not names or not all(isinstance(x, str) and x.strip() for x in names):
        raise TuneError(f"{what} must be a name or a list of names, got {value!r}")
    if len(set(names)) != len(names):
        raise TuneError(f"{what} names one twice ({value!r}); give each once")
    return tuple(x.strip() for x in names)


def metric_names(nv: int) -> tuple[str, ...]:
    """The metric columns of a run of ``nv`` joints (per-joint metrics as NAME_1 .. NAME_n)."""
    out: list[str] = []
    for name in METRICS:
        out += [f"{name}_{k + 1}" for k in range(nv)] if name == "peak_tau" else [name]
    return tuple(out)


def check_metric(name: str, nv: int, where: str) -> None:
    """Refuse a name that is not a metric column of a run of ``nv`` joints."""
    names = metric_names(nv)
    if name not in names:
        close = get_close_matches(name, names, n=3)
        hint = f"did you mean {', '.join(close)}? " if close else ""
        raise TuneError(f"{where}: {name!r} is not a metric; {hint}use one of {', '.join(names)}")


def _constraint(text: Any) -> Constraint:
    m = _CONSTRAINT.match(text) if isinstance(text, str) else None
    if m is None:
        raise TuneError(f"[tune] constraints: {text!r} is not METRIC <= NUMBER or METRIC >= NUMBER")
    try:
        bound = float(m.group(3))
    except ValueError:
        raise TuneError(f"[tune] constraints: {text!r}: {m.group(3)!r} is not a number") from None
    if not math.isfinite(bound):
        raise TuneError(f"[tune] constraints: {text!r}: the bound must be finite")
    return Constraint(m.group(1), m.group(2), bound)


def _range(spec: Any, where: str) -> tuple[float, float, bool, bool, bool]:
    """(low, high, log, integer, per_joint) of one [tune.space] range."""
    keys = {"low", "high", "log", "int", "per_joint"}
    if not isinstance(spec, dict) or not {"low", "high"} <= set(spec) or set(spec) - keys:
        raise TuneError(
            f"[tune.space] {where} = {spec!r}: give {{low = A, high = B}} (with log, int, per_joint = true "
            "if wanted) or a list of such ranges, one per joint"
        )
    low, high = _finite(spec["low"], f"[tune.space] {where}.low"), _finite(spec["high"], f"[tune.space] {where}.high")
    flags = [spec.get(k, False) for k in ("log", "int", "per_joint")]
    for k, flag in zip(("log", "int", "per_joint"), flags, strict=True):
        if not isinstance(flag, bool):
            raise TuneError(f"[tune.space] {where}.{k} must be true or false, got {flag!r}")
    log, integer, per_joint = flags
    if not low < high:
        raise TuneError(f"[tune.space] {where}: need low < high, got {low:g} and {high:g}")
    if log and low <= 0:
        raise TuneError(f"[tune.space] {where}: a log range needs low > 0, got {low:g}")
    if integer and (low != int(low) or high != int(high)):
        raise TuneError(f"[tune.space] {where}: an int range needs whole-number ends, got {low:g} and {high:g}")
    return low, high, log, integer, per_joint


def _space(table: dict[str, Any], nv: int) -> tuple[Parameter, ...]:
    if not table:
        raise TuneError("[tune.space] is empty; give at least one option to search, e.g. kd = {low = 1, high = 100}")
    out = []
    for key, spec in table.items():
        option = option_name(key, "tune.space")
        if option in ("robot", "controller"):
            raise TuneError(f"[tune.space] {key}: not a numeric option; controllers go in [tune] controller")
        ranges = spec if isinstance(spec, list) else [spec]
        parsed = [_range(r, f"{key}[{i}]" if isinstance(spec, list) else key) for i, r in enumerate(ranges)]
        if isinstance(spec, list) and len(parsed) != nv:
            raise TuneError(f"[tune.space] {key} has {len(parsed)} ranges for {nv} joints; give one range or {nv}")
        if isinstance(spec, list) and any(p[4] for p in parsed):
            raise TuneError(f"[tune.space] {key}: per_joint goes with one range, not a list of them")
        if not isinstance(spec, list) and parsed[0][4]:
            parsed = parsed * nv
        if len(parsed) == 1 and not isinstance(spec, list):
            low, high, log, integer, _ = parsed[0]
            out.append(Parameter(option, option, low, high, log, integer))
            continue
        for k, (low, high, log, integer, _) in enumerate(parsed):
            out.append(Parameter(f"{option}_{k + 1}", option, low, high, log, integer, k))
    return tuple(out)


def _takes(controller: str, option: str) -> bool:
    """Whether a controller uses a run option (every option but another controller's settings)."""
    from ..controllers import controller_class

    setting = CONTROLLER_SETTINGS.get(option)
    return setting is None or setting in controller_class(controller).options


def _aggregate(value: Any) -> str | float:
    if value == "mean":
        return "mean"
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 <= value <= 1:
        raise TuneError(f'[tune.robust] aggregate must be "mean" or a quantile in [0, 1] (0.9), got {value!r}')
    return float(value)


def _sections(doc: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any], bool]:
    """([tune] without its subtables, [tune.space], [tune.robust], whether [tune.robust] is given)."""
    unknown = sorted(set(doc) - {"base", "tune"})
    if unknown:
        raise TuneError(f"unknown section or key {unknown[0]!r}; use [base], [tune], [tune.space] and [tune.robust]")
    tune = dict(section(doc, "tune", "tune", TuneError))
    space_table = section(tune, "space", "tune.space", TuneError)
    robust_table = dict(section(tune, "robust", "tune.robust", TuneError))
    tune.pop("space", None)
    robust = tune.pop("robust", None) is not None
    bad = sorted(set(tune) - set(TUNE_KEYS))
    if bad:
        close = get_close_matches(bad[0], TUNE_KEYS, n=1)
        hint = f"did you mean {close[0]}? " if close else ""
        raise TuneError(f"[tune] unknown key {bad[0]!r}; {hint}use {', '.join(TUNE_KEYS)}, [tune.space], [tune.robust]")
    for key in ("controller", "trials", "objective"):
        if key not in tune:
            raise TuneError(f"[tune] has no {key}; add it (see gvc-tune --help)")
    return tune, space_table, robust_table, robust


def _controllers(tune: dict[str, Any]) -> tuple[str, ...]:
    """The controllers of [tune] controller (``all`` and lists resolved)."""
    names = _names(tune["controller"], "[tune] controller")
    from ..controllers import resolve

    try:
        controllers = resolve(list(names))
    except ValueError as exc:
        raise TuneError(f"[tune] controller: {exc}") from None
    return controllers


def _search(tune: dict[str, Any]) -> tuple[tuple[str, ...], str, tuple[Constraint, ...], str]:
    """(objectives, sampler, constraints, storage) of [tune], each checked."""
    objectives = _names(tune["objective"], "[tune] objective")
    pareto = len(objectives) > 1
    sampler = tune.get("sampler", "nsga2" if pareto else "tpe")
    if sampler not in SAMPLERS:
        raise TuneError(f"[tune] sampler = {sampler!r}; choose one of {', '.join(SAMPLERS)}")
    if sampler == "cmaes" and pareto:
        raise TuneError("[tune] sampler = cmaes takes one objective; use nsga2 (or tpe) for a Pareto front")
    if not isinstance(tune.get("constraints", []), list):
        raise TuneError(f"[tune] constraints must be a list of strings, got {tune['constraints']!r}")
    constraints = tuple(_constraint(c) for c in tune.get("constraints", []))
    if constraints and sampler == "cmaes":
        raise TuneError("[tune] sampler = cmaes: Optuna's CMA-ES takes no constraints; use tpe with constraints")
    storage = tune.get("storage", "journal")
    if storage not in STORAGES:
        raise TuneError(f"[tune] storage = {storage!r}; choose one of {', '.join(STORAGES)}")
    return objectives, sampler, constraints, storage


def _taken(space: tuple[Parameter, ...], names: dict[str, Any], controllers: tuple[str, ...]) -> dict:
    """The searched values each controller takes (a value none takes, or a controller that takes
    none, is an error)."""
    for p in space:
        if p.option in names:
            raise TuneError(f"{p.option} is in [base] and [tune.space]; give it in one of them")
    takes = {c: tuple(p.name for p in space if _takes(c, p.option)) for c in controllers}
    for p in space:
        if not any(p.name in takes[c] for c in controllers):
            raise TuneError(f"[tune.space] {p.option}: no controller of [tune] controller takes it; leave it out")
    for name in controllers:
        if not takes[name]:
            raise TuneError(f"[tune.space]: controller {name!r} takes none of the searched options; tune it apart")
    return takes


def _draws(
    robust: bool, robust_table: dict[str, Any], base: dict[str, Any], space: tuple[Parameter, ...], seed: int, path
) -> tuple[tuple[dict[str, Any], ...], str | float]:
    """The options of every robust draw (the base alone without [tune.robust]) and the aggregate."""
    aggregate: str | float = "mean"
    if robust:
        aggregate = _aggregate(robust_table.pop("aggregate", "mean"))
        if "n" not in robust_table:
            raise TuneError("[tune.robust] has no n; add n = NUMBER_OF_DRAWS")
        robust_table.setdefault("seed", seed)
        for key in robust_table:
            if key not in ("n", "seed") and option_name(key, "tune.robust") in {p.option for p in space}:
                raise TuneError(f"{key} is in [tune.space] and [tune.robust]; give it in one of them")
        study = parse_study({"base": base, "random": robust_table}, path)
    else:
        study = parse_study({"base": base}, path)
    return tuple(p.options for p in study.points), aggregate


def parse(doc: dict[str, Any], nv_of, path: str | Path = "tune.toml") -> Tune:
    """The tuning of a TOML table. ``nv_of(options)`` gives the joint count of the base scenario's
    robot (per-joint ranges and metric names need it); raises :class:`TuneError`."""
    tune, space_table, robust_table, robust = _sections(doc)
    base = section(doc, "base", "base", TuneError)
    names = {option_name(k, "base"): v for k, v in base.items()}
    if "controller" in names:
        raise TuneError("[base] controller: the controllers to tune go in [tune] controller")
    controllers = _controllers(tune)
    trials = _whole(tune["trials"], "[tune] trials", 1)
    seed = _whole(tune.get("seed", 0), "[tune] seed", 0)
    batch = _whole(tune.get("batch", min(DEFAULT_BATCH, trials)), "[tune] batch", 1)
    objectives, sampler, constraints, storage = _search(tune)
    nv = nv_of(names)
    space = _space(space_table, nv)
    takes = _taken(space, names, controllers)
    for name in objectives:
        check_metric(name, nv, "[tune] objective")
    for constraint in constraints:
        check_metric(constraint.metric, nv, "[tune] constraints")
    draws, aggregate = _draws(robust, robust_table, base, space, seed, path)
    return Tune(
        Path(path),
        doc,
        names,
        controllers,
        trials,
        seed,
        objectives,
        constraints,
        space,
        batch,
        sampler,
        storage,
        draws,
        takes,
        robust,
        aggregate,
    )


def read(path: str | Path, nv_of) -> Tune:
    """Read and parse a tuning file; raises :class:`TuneError` with a one-line message."""
    return read_file(path, "a tuning TOML file", lambda doc, p: parse(doc, nv_of, p), TuneError)


__all__ = ["Constraint", "Parameter", "Tune", "TuneError", "check_metric", "metric_names", "parse", "read"]
