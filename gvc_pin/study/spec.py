"""A study file: a base scenario of gvc-sim options and the axes to vary, turned into runs.

```toml
[base]                      # any gvc-sim option by its CLI name, ROBOT as `robot`
robot = "robots/yasukawa.urdf"
duration = 3
[grid]                      # every combination (first key varies slowest)
kd = [3, 9, 27]
lambda = {start = 6, stop = 24, num = 3, log = true}
[zip]                       # equal-length axes varied together, combined with the grid
start = ["0,0,0", "0.1,0.1,0.1"]
goal = ["1,1,1", "1.1,1.1,1.1"]
[random]                    # n draws, each combined with every grid and zip point
n = 500
seed = 1                    # the study's seed: draw i uses its own seed, the table's `seed`
kd = {low = 5, high = 15}   # uniform; log = true for log-uniform
ordering = {choice = ["loduha-ravani", "jain-rodriguez"]}
```

Keys are the run settings of :data:`gvc_pin.settings.SETTINGS` by their CLI names (or their
Scenario fields: ``lam``, ``t_f``, ``offset``); each value is checked as the option's text is
(:func:`gvc_pin.settings.value_of`): a setting takes what ``gvc-sim --OPTION VALUE`` takes, a
list being the comma list.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from difflib import get_close_matches
from functools import cache
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..settings import SETTINGS, Setting, SettingError, file_keys, in_file, load_toml, text_of, value_of
from ..trajectories import inline_table
from .subkeys import SubkeyError, expand, fold, split

T = TypeVar("T")
SECTIONS = ("base", "grid", "zip", "random")
DISTRIBUTIONS = ("low/high", "integers", "choice")
MAX_RUNS = 10_000_000
"""The most runs a study may have unless told otherwise (``gvc-study --max-runs``)."""
MAX_RANGE = 10_000_000
"""The most values of one range axis (each is held in memory; the runs are not)."""
STRUCTURAL = ("robot", "lock", "plant")
"""Options that decide how many joints a run has: every other value is checked with each of theirs."""


class StudyError(ValueError):
    """A bad study file: one line naming the key and the fix."""


@dataclass(frozen=True)
class Point:
    """One run of a study: ``options`` (every gvc-sim option by CLI name, base and axes
    merged), ``params`` (the varied ones, as the table shows them) and the run's ``seed``."""

    run: int
    options: dict[str, Any]
    params: dict[str, Any]
    seed: int | None = None
    batch: bool = True
    """Whether the run's controllers advance in a batch (the study has other runs of its plant)."""


class Points(Sequence[Point]):
    """The runs of a study, made when asked for (index arithmetic over grid x zip x draws), so a
    study of any size has its count at once and holds only its axes' values in memory. Run ``i``
    is grid point ``i // (Z D)`` (first key slowest), zip row ``(i // D) % Z``, draw ``i % D``;
    draw ``d`` has the seed ``SeedSequence(seed).spawn(n)[d]`` gives (computed alone)."""

    def __init__(
        self,
        base: dict[str, Any],
        grid: dict[str, list[Any]],
        zipped: dict[str, list[Any]],
        drawn: dict[str, Any],
        n: int | None,
        seed: int,
        pass_seed: bool,
        axes: tuple[str, ...],
        folder: Path | None = None,
    ):
        self.base, self.grid, self.zipped, self.drawn = base, grid, zipped, drawn
        self.folder = folder  # where a trajectory file named by a varied table key is found
        self.n, self.seed, self.pass_seed, self.axes = n, seed, pass_seed, axes
        self.rows = len(next(iter(zipped.values()))) if zipped else 1
        self.draws = n or 1
        self.grid_size = math.prod(len(v) for v in grid.values())
        self.text = frozenset(a for a in axes if len({k == "text" for k in self._kinds(a)}) > 1)

    def _kinds(self, axis: str) -> set[str]:
        """What an axis's values are: text or a number (``bool``, ``int``, ``float``)."""
        if axis in self.drawn:
            spec = self.drawn[axis]
            values = spec["choice"] if "choice" in spec else [0] if "integers" in spec else [0.0]
        else:
            values = self.grid.get(axis) or self.zipped[axis]
        return {"text" if isinstance(_display(v), str) else type(v).__name__ for v in values}

    def column_type(self, axis: str) -> str:
        """The table column type of an axis: ``text``, ``bool``, ``int`` or ``float``."""
        kinds = self._kinds(axis)
        if axis in self.text or kinds == {"text"}:
            return "text"
        return "bool" if kinds == {"bool"} else "int" if kinds <= {"int", "bool"} else "float"

    def __len__(self) -> int:
        return self.grid_size * self.rows * self.draws

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError(f"run {i} of a study of {len(self)} runs")
        g, rest = divmod(i, self.rows * self.draws)
        z, d = divmod(rest, self.draws)
        return self.point(i, self.grid_values(g), z, d)

    def grid_values(self, g: int) -> dict[str, Any]:
        """The grid axes' values of grid point ``g`` (the last key varying fastest)."""
        values = {}
        for key in reversed(self.grid):
            g, k = divmod(g, len(self.grid[key]))
            values[key] = self.grid[key][k]
        return {key: values[key] for key in self.grid}

    def index(self, grid: dict[str, int] | None = None, row: int = 0, draw: int = 0) -> int:
        """The run id of the grid point with these axis indices (others 0), zip ``row`` and ``draw``."""
        g = 0
        for key, values in self.grid.items():
            g = g * len(values) + (grid or {}).get(key, 0)
        return (g * self.rows + row) * self.draws + draw

    def draw(self, d: int) -> tuple[dict[str, Any], int | None]:
        """The drawn values of draw ``d`` and its seed (None without [random])."""
        if self.n is None:
            return {}, None
        child = np.random.SeedSequence(self.seed, spawn_key=(d,))
        run_seed = int(child.generate_state(1)[0])
        rng = np.random.default_rng(run_seed)
        values = {k: _draw(spec, rng, k) for k, spec in self.drawn.items()}
        return ({**values, "seed": run_seed} if self.pass_seed else values), run_seed

    def point(self, i: int, grid: dict[str, Any], z: int, d: int, **override: Any) -> Point:
        drawn, run_seed = self.draw(d)
        row = {k: v[z] for k, v in self.zipped.items()}
        options = {**self.base, **grid, **row, **drawn, **override}
        seed_value = options.get("seed", run_seed)
        params = {k: _display(options[k]) for k in self.axes}
        params = {k: str(v) if k in self.text else v for k, v in params.items()}
        try:
            options = fold(options, self.folder)  # "trajectory.KEY" values into the trajectory table
        except SubkeyError as exc:
            raise StudyError(str(exc)) from None
        return Point(i, options, params, seed_value if isinstance(seed_value, int) else None)

    def probes(self) -> list[tuple[Point, str]]:
        """Points that hold every value of the study at least once, each with what it checks:
        every grid value and zip row (others at their first value), every choice and both ends
        of every [random] distribution, each with every robot (``STRUCTURAL`` values) of the study.
        Checking them checks every value without making every run."""
        structural = [k for k in self.grid if k in STRUCTURAL]
        contexts = [
            dict(zip(structural, idx, strict=True))
            for idx in itertools.product(*(range(len(self.grid[k])) for k in structural))
        ] or [{}]
        rows: dict[tuple[str, ...], int] = {}
        for z in range(self.rows):  # zip rows of distinct robots
            rows.setdefault(tuple(repr(self.zipped[k][z]) for k in self.zipped if k in STRUCTURAL), z)
        out: dict[int | tuple, tuple[Point, str]] = {}
        for context in contexts:
            for z0 in rows.values():
                base = {**context}
                for key, values in self.grid.items():
                    for j in range(len(values)) if key not in structural else [context[key]]:
                        idx = {**base, key: j}
                        i = self.index(idx, z0)
                        out.setdefault(i, (self[i], f"{key} = {values[j]!r}"))
                for z in range(self.rows):
                    i = self.index(base, z)
                    out.setdefault(i, (self[i], ", ".join(f"{k} = {v[z]!r}" for k, v in self.zipped.items())))
                first = self[self.index(base, z0)]
                for key, spec in self.drawn.items():
                    for value in _ends(spec):
                        probe = replace(first, options={**first.options, key: value})
                        out.setdefault((first.run, key, repr(value)), (probe, f"[random] {key} = {value!r}"))
        if not out:
            out[0] = (self[0], "")
        return list(out.values())


@dataclass(frozen=True)
class Study:
    """A parsed study file: its TOML ``table``, the ``points`` in run order, the varied option
    names (``axes``, grid and zip first, then random ones), those drawn at random and the
    number of random draws (0 without ``[random]``)."""

    path: Path
    table: dict[str, Any]
    points: Points
    axes: tuple[str, ...]
    random: tuple[str, ...] = ()
    draws: int = 0


@cache
def run_settings() -> dict[str, Setting]:
    """The settings a study may give, by CLI name (``kd``, ``lambda``, ``robot``, ``t-f``); one
    table, made once (a study looks its keys up for every run)."""
    return {s.key: s for s in SETTINGS if s.role == "run" and not s.hidden}


def option_name(key: str, where: str) -> str:
    """The CLI name of a study key (``model_error`` and ``model-error`` both work, and a
    Scenario field: ``lam``)."""
    if split(key):  # trajectory.frequency: a key of a table-valued option
        return key
    found = in_file(key, ("run",))
    if found is not None:
        return found.key
    if in_file(key, ("output", "command")) is not None or key == "help":
        raise StudyError(f"[{where}] {key}: not a setting of a run; leave it out (gvc-study has its own --out)")
    close = get_close_matches(key, file_keys(("run",)), n=3)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    raise StudyError(f"[{where}] unknown option {key!r}; {hint}use gvc-sim's option names")


def setting_value(key: str, value: Any) -> Any:
    """The value of a run's option (CLI name), checked by the schema; ValueError in gvc-sim's
    words (``argument --kd: 'x' is not a number ...``) otherwise."""
    s = run_settings()[key]
    try:
        return value_of(s, value)
    except SettingError as exc:
        if exc.problem == "flag":
            raise StudyError(f"{key} must be true or false, got {value!r}") from None
        choices = ", ".join(map(repr, s.choices or ()))
        detail = f"invalid choice: {text_of(value)!r} (choose from {choices})" if exc.problem == "choice" else exc
        raise StudyError(f"argument {s.spelled('cli')}: {detail}") from None


def finite(value: Any, what: str, error: type[StudyError] = StudyError) -> float:
    """A finite number (a boolean is not one), else ``error`` naming ``what``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise error(f"{what} must be a finite number, got {value!r}")
    return value


def _values(value: Any, where: str, key: str) -> list[Any]:
    """The values of one axis: a list, or a range table {start, stop, num[, log]}."""
    if isinstance(value, list):
        if not value:
            raise StudyError(f"[{where}] {key} is an empty list; give at least one value")
        return value
    if isinstance(value, dict):
        unknown = sorted(set(value) - {"start", "stop", "num", "log"})
        missing = sorted({"start", "stop", "num"} - set(value))
        if unknown or missing:
            raise StudyError(
                f"[{where}] {key} = {value!r}: a range is {{start = A, stop = B, num = N, log = false}}"
                + (f"; unknown {', '.join(unknown)}" if unknown else f"; missing {', '.join(missing)}")
            )
        a, b = finite(value["start"], f"[{where}] {key}.start"), finite(value["stop"], f"[{where}] {key}.stop")
        num, log = value["num"], value.get("log", False)
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise StudyError(f"[{where}] {key}.num must be a positive integer, got {num!r}")
        if num > MAX_RANGE:
            raise StudyError(f"[{where}] {key}.num = {num}: a range holds at most {MAX_RANGE} values; split the axis")
        if not isinstance(log, bool):
            raise StudyError(f"[{where}] {key}.log must be true or false, got {log!r}")
        if log:
            if a <= 0 or b <= 0:
                raise StudyError(f"[{where}] {key}: a log range needs start and stop > 0, got {a} and {b}")
            return np.geomspace(a, b, num).tolist()
        xs = np.linspace(a, b, num)
        integral = isinstance(a, int) and isinstance(b, int) and np.all(xs == np.round(xs))
        return [int(x) for x in xs] if integral else xs.tolist()
    return [value]  # one value: a constant axis


def section(doc: dict[str, Any], name: str, where: str | None = None, error: type[StudyError] = StudyError) -> dict:
    """The table ``doc[name]`` (empty when absent), else ``error`` naming ``[where]``."""
    value = doc.get(name, {})
    if not isinstance(value, dict):
        raise error(f"{where or name} must be a table [{where or name}], got {value!r}")
    return value


def _draw(spec: Any, rng: np.random.Generator, key: str) -> Any:
    """One value of a [random] distribution."""
    if not isinstance(spec, dict):
        raise StudyError(f"[random] {key} = {spec!r}: give a distribution ({', '.join(DISTRIBUTIONS)})")
    if "choice" in spec and set(spec) == {"choice"}:
        if not isinstance(spec["choice"], list) or not spec["choice"]:
            raise StudyError(f"[random] {key}.choice must be a non-empty list")
        return spec["choice"][int(rng.integers(len(spec["choice"])))]
    if "integers" in spec and set(spec) == {"integers"}:
        bounds = spec["integers"]
        if not (isinstance(bounds, list) and len(bounds) == 2 and all(type(b) is int for b in bounds)):
            raise StudyError(f"[random] {key}.integers must be [LOW, HIGH] (integers, both included)")
        return int(rng.integers(bounds[0], bounds[1], endpoint=True))
    if {"low", "high"} <= set(spec) <= {"low", "high", "log"}:
        lo, hi = finite(spec["low"], f"[random] {key}.low"), finite(spec["high"], f"[random] {key}.high")
        log = spec.get("log", False)
        if not isinstance(log, bool) or hi < lo or (log and lo <= 0):
            raise StudyError(f"[random] {key}: need low <= high (> 0 with log = true) and log true or false")
        return float(np.exp(rng.uniform(np.log(lo), np.log(hi)))) if log else float(rng.uniform(lo, hi))
    raise StudyError(
        f"[random] {key} = {spec!r}: give {{low = A, high = B[, log = true]}}, {{integers = [A, B]}} or "
        "{choice = [...]}"
    )


def _display(value: Any) -> Any:
    """How a value shows in the table: numbers, strings and booleans as they are, lists as
    gvc-sim's comma lists."""
    if isinstance(value, dict):
        return inline_table(value)
    return ",".join(map(str, value)) if isinstance(value, list) else value


def parse(doc: dict[str, Any], path: str | Path = "study.toml") -> Study:
    """The runs of a study table (the TOML read as a dict); raises :class:`StudyError`."""
    unknown = sorted(set(doc) - set(SECTIONS))
    if unknown:
        close = get_close_matches(unknown[0], SECTIONS, n=1)
        hint = f"did you mean [{close[0]}]? " if close else ""
        raise StudyError(f"unknown section or key {unknown[0]!r}; {hint}use {', '.join(f'[{s}]' for s in SECTIONS)}")
    base = {option_name(k, "base"): v for k, v in section(doc, "base").items()}
    grid = {option_name(k, "grid"): _values(v, "grid", k) for k, v in expand(section(doc, "grid"), "grid").items()}
    zipped = {option_name(k, "zip"): _values(v, "zip", k) for k, v in expand(section(doc, "zip"), "zip").items()}
    longest = max((len(v) for v in zipped.values()), default=1)
    zipped = {k: v * longest if len(v) == 1 else v for k, v in zipped.items()}  # one value goes with every point
    lengths = {len(v) for v in zipped.values()}
    if len(lengths) > 1:
        sizes = ", ".join(f"{k} {len(v)}" for k, v in zipped.items())
        raise StudyError(f"[zip] axes have different lengths ({sizes}); give them all the same length")
    random = expand(dict(section(doc, "random")), "random")
    n, seed = random.pop("n", None), random.pop("seed", 0)
    drawn = {option_name(k, "random"): v for k, v in random.items()}
    if random and n is None:
        raise StudyError("[random] has distributions but no n; add n = NUMBER_OF_DRAWS")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise StudyError(f"[random] n must be a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise StudyError(f"[random] seed must be a non-negative integer, got {seed!r}")
    sources = [("grid", grid), ("zip", zipped), ("random", drawn)]
    for (a, da), (b, db) in itertools.combinations([("base", base), *sources], 2):
        both = sorted(set(da) & set(db))
        if both:
            raise StudyError(f"{both[0]} is in both [{a}] and [{b}]; give it in one of them")

    for key, spec in drawn.items():  # every distribution checked now, though draws are made when asked for
        _draw(spec, np.random.default_rng(0), key)
    # the run's seed goes to gvc-sim's --seed, when gvc-sim has one and the study sets none
    pass_seed = not any("seed" in d for d in (base, grid, zipped, drawn))
    axes = tuple(k for k, v in [*grid.items(), *zipped.items()] if len({repr(x) for x in v}) > 1) + tuple(drawn)
    points = Points(base, grid, zipped, drawn, n, seed, pass_seed, axes, Path(path).resolve().parent)
    if len(points):
        points[0]  # a varied table key without its table is the whole study's error, said now
    return Study(Path(path), doc, points, axes, tuple(drawn), n or 0)


def _ends(spec: dict[str, Any]) -> list[Any]:
    """The values that bound a [random] distribution: every choice, or both ends."""
    if "choice" in spec:
        return list(spec["choice"])
    if "integers" in spec:
        return list(spec["integers"])
    return [float(spec["low"]), float(spec["high"])]


def bounded(study: Study, limit: int = MAX_RUNS) -> Study:
    """The study if it has at most ``limit`` runs; StudyError naming its size otherwise."""
    if len(study.points) > limit:
        raise StudyError(
            f"{study.path}: {len(study.points):.3g} runs is over the limit of {limit} runs; make the study smaller "
            "or raise --max-runs"
        )
    return study


def read(path: str | Path) -> Study:
    """Read and parse a study file; raises :class:`StudyError` with a one-line message."""
    return read_file(path, "a study TOML file", parse)


def read_file(
    path: str | Path, what: str, parse_doc: Callable[[dict, Path], T], error: type[StudyError] = StudyError
) -> T:
    """``parse_doc(table, path)`` of a TOML file; ``error`` with a one-line message naming the
    file (and asking for ``what``) when it cannot be read or parsed."""
    p = Path(path)
    try:
        doc = load_toml(p, what)
    except ValueError as exc:
        raise error(str(exc)) from None
    try:
        return parse_doc(doc, p)
    except StudyError as exc:
        raise error(f"{p}: {exc}") from None


def to_argv(options: dict[str, Any]) -> list[str]:
    """The gvc-sim command line of a run's options (ROBOT first, lists as comma lists), e.g. to
    repeat a study's run with gvc-sim; a study itself never parses it."""
    argv: list[str] = []
    for name, value in options.items():
        s = run_settings()[name]
        if s.flags == ("robot",):
            argv.insert(0, str(value))
        elif s.is_flag:
            if not isinstance(value, bool):
                raise StudyError(f"{name} must be true or false, got {value!r}")
            if s.action == "boolean":
                argv.append(f"--{name}" if value else f"--no-{name}")
            elif value:
                argv.append(f"--{name}")
        else:
            argv.append(f"--{name}={text_of(value)}")
    return argv


__all__ = [
    "MAX_RUNS",
    "Point",
    "Points",
    "Study",
    "StudyError",
    "bounded",
    "option_name",
    "parse",
    "read",
    "run_settings",
    "setting_value",
    "to_argv",
]
