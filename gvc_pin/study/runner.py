"""One run of a study, in-process: its settings -> robot, scenario, controllers -> rows.

:func:`run_points` is the one place a study runs simulations; :func:`run_chunk` is the task
sent to a worker process (local or Dask). The runs of a chunk that can share a batch (same
robot, plant, time grid, control rate, recording and controller: :func:`batch_key`) advance in
lock step (:func:`gvc_pin.batch.simulate_batch`), one batch per group in the worker's process;
the others (controllers without a batched form, e.g. the adaptive laws) run alone. Loaded
robots are cached per process.
"""

from __future__ import annotations

import argparse
import json
import math
import warnings
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from functools import cache
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from ..args import OneLineParser
from ..batch import can_batch, simulate_batch
from ..configure import configure
from ..controllers import PAPER_CONTROLLERS, Controller
from ..metrics import metrics
from ..plant import Plant
from ..robot import Robot, ValidationWarning, load_robot
from ..scenario import Scenario, controllers_of, run
from ..settings import add_arguments, batch_fields, batch_keys, defaults
from ..simulate import SimulationDiverged, time_grid
from ..taskspace import frame_path, task_frame, with_task_space
from .spec import Point, run_settings, setting_value

STATUSES = ("ok", "diverged", "refused")


class _Refused(ValueError):
    pass


class Infeasible(ValueError):
    """A run of valid values that cannot be made (more RK4 steps than ``--max-steps``, a step
    longer than the run): a ``refused`` row, never a reason to stop the study."""


class _Parser(OneLineParser):
    """gvc-sim's parser whose errors are ValueErrors (not argparse's exit)."""

    def error(self, message: str) -> NoReturn:
        raise _Refused(message)


@cache
def _parser() -> argparse.ArgumentParser:
    return add_arguments(_Parser(prog="gvc-sim"))


def parse(argv: list[str]) -> argparse.Namespace:
    """gvc-sim's parse of a command line; a bad option raises ValueError (not SystemExit)."""
    return _parser().parse_args(argv)


def settings_of(options: Mapping[str, Any]) -> dict[str, Any]:
    """The settings (by name, every other at its default) of a study point's options (by CLI
    name), each value checked by the schema: ValueError in gvc-sim's words otherwise."""
    values = defaults()
    for key in sorted(options, key=lambda k: k != "robot"):  # ROBOT first, as on gvc-sim's command line
        values[run_settings()[key].name] = setting_value(key, options[key])
    return values


_ROBOTS: dict[tuple[str, tuple[str, ...]], Robot] = {}
"""The robots loaded in this process, by path and locked joints."""


def robot_of(path: str, lock: tuple[str, ...] = ()) -> Robot:
    """The loaded robot (cached per process, keyed by path and locked joints); its validation
    warnings stay in ``robot.warnings`` (the study prints them once)."""
    key = (path, tuple(lock))
    if key not in _ROBOTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ValidationWarning)
            _ROBOTS[key] = load_robot(path, lock=lock)
    return _ROBOTS[key]


def loaded_robots() -> dict[tuple[str, tuple[str, ...]], Robot]:
    """The robots :func:`robot_of` loaded in this process, by (path, locked joints)."""
    return dict(_ROBOTS)


def remember_robots(robots: dict[tuple[str, tuple[str, ...]], Robot]) -> None:
    """Take robots loaded elsewhere, by (path, locked joints): a worker process starts with those
    its parent loaded and checked, and loads (and validates) no robot again."""
    _ROBOTS.update(robots)


def _chosen(value: Any) -> tuple[str, ...]:
    return PAPER_CONTROLLERS if value is None else tuple(value)


def prepare(
    options: Mapping[str, Any] | list[str], note: Callable[[str], None] | None = None
) -> tuple[Robot, Scenario, tuple[str, ...]]:
    """(robot, scenario, controllers) of a point's options (by CLI name; or a gvc-sim command
    line), as ``gvc-sim`` would run them; raises ValueError with gvc-sim's message for a bad
    option, :class:`Infeasible` for valid values whose run cannot be made. ``note`` receives
    gvc-sim's warnings (default: dropped)."""
    return configured(vars(parse(options)) if isinstance(options, list) else settings_of(options), note)


def configured(
    values: Mapping[str, Any] | argparse.Namespace, note: Callable[[str], None] | None = None
) -> tuple[Robot, Scenario, tuple[str, ...]]:
    """:func:`prepare` of checked settings (by name)."""
    v = vars(values) if isinstance(values, argparse.Namespace) else values
    if v.get("robot") is None:
        raise ValueError("no robot; give robot = FILE.urdf or a stock robot name in [base] or an axis")
    robot = robot_of(v["robot"], tuple(v.get("lock") or ()))
    chosen = _chosen(v.get("controller"))
    scenario = configure(v, robot, None, chosen, note=note or (lambda _: None))
    robot = scenario.on(robot)  # the armature, in the model the controllers and the plant start from
    scenario.conditions(robot.model)  # every condition checked, as gvc-sim does before a run
    try:
        time_grid(scenario.duration, scenario.dt, scenario.max_steps)
    except ValueError as exc:
        raise Infeasible(str(exc)) from None
    return robot, scenario, chosen


def _row(name: str, status: str, message: str = "", t: float = math.nan, joint: str = "") -> dict[str, Any]:
    return {"controller": name, "status": status, "message": message, "diverged_t": t, "diverged_joint": joint}


def _flat(values: dict[str, float | list[float]]) -> dict[str, float]:
    """A metrics dict with the per-joint lists as columns NAME_1 .. NAME_n."""
    out = {}
    for key, value in values.items():
        if isinstance(value, list):
            out.update({f"{key}_{k + 1}": float(x) for k, x in enumerate(value)})
        else:
            out[key] = float(value)
    return out


def _controller_rows(
    name: str, outcome, scenario: Scenario, keep: str | Path | None, t_f: float | None = None
) -> dict[str, Any]:
    """The row of one controller's run: its metrics, or why it did not finish."""
    if isinstance(outcome, SimulationDiverged):
        return _row(name, "diverged", str(outcome), outcome.t, outcome.joint)
    if isinstance(outcome, ValueError):
        return _row(name, "refused", str(outcome))
    if keep is not None:
        Path(keep).mkdir(parents=True, exist_ok=True)
        outcome.to_csv(Path(keep) / f"{name}.csv", task_space=scenario.task_space_in_files)
    return {**_row(name, "ok"), **_flat(metrics(outcome, scenario.t_f if t_f is None else t_f))}


def plant_key(scenario: Scenario) -> tuple:
    """The plant's conditions (another URDF, model error and its seed, payload, friction): runs
    with equal keys integrate one plant."""
    s = scenario
    return (s.plant, s.model_error, s.plant_seed if s.model_error > 0 else None, s.payload, s.payload_frame, s.friction)


def batch_key(robot: Robot, scenario: Scenario, controller: Controller) -> tuple:
    """What runs must share to advance in one batch: the robot (its locked joints), the
    controller's class and every Scenario field whose setting is not ``batch`` in
    :data:`gvc_pin.settings.SETTINGS` (the time grid, the control rate, the recording, the
    ordering, the armature: the controllers' nominal model). Gains, start, goal, offset, motion,
    torque limits, noise (with its seed) and the plant (model error, payload, friction, another
    URDF) may differ: each run's plant is stepped by its own ABA inside the batched stage."""
    fields = tuple(getattr(scenario, name) for name in batch_fields())
    return (robot.source, tuple(robot.locked), *fields, type(controller))


FREE_IN_A_BATCH = batch_keys()
"""Study options (CLI names) in which the runs of one batch may differ: the ``batch`` settings."""


def plant_signature(options: dict[str, Any]) -> str:
    """The options that decide whether two runs can share a batch (robot, plant conditions, time
    grid, control rate, recording), as a comparable string: runs of a study whose signature no
    other run shares are simulated alone (a batch of one costs about twice a single run)."""
    fixed = {k: v for k, v in options.items() if k not in FREE_IN_A_BATCH}
    return json.dumps(fixed, sort_keys=True, default=str)


def batchable(points: list[Point]) -> list[Point]:
    """The points with ``batch`` set where another point of the list has the same plant signature,
    sorted by signature so that a chunk holds whole groups. Whether a run is batched depends on
    the whole study only, never on the chunks, so a row is the same however the study is split."""
    signatures = [plant_signature(p.options) for p in points]
    counts = Counter(signatures)
    order = sorted(range(len(points)), key=lambda i: (signatures[i], points[i].run))
    return [replace(points[i], batch=counts[signatures[i]] > 1) for i in order]


Prepared = tuple[Robot, Scenario, tuple[str, ...]]
Member = tuple[int, str, Controller]


def _simulate(
    prepared: Sequence[Prepared | None],
    batch: Sequence[bool] | None = None,
    diagnostics: bool = True,
) -> dict[tuple[int, str], Any]:
    """Every controller run of the prepared points: (point index, controller) -> result, or the
    SimulationDiverged / ValueError that stopped it. Runs whose controller has a batched form (and
    whose point is to be batched, ``batch[i]``) are grouped by :func:`batch_key` and simulated in
    lock step; the others run alone. ``diagnostics``: also the controllers' own recorded
    quantities (only for per-run CSVs: the table needs the metrics alone)."""
    out: dict[tuple[int, str], Any] = {}
    groups: dict[tuple, list[Member]] = {}
    for i, prep in enumerate(prepared):
        if prep is None:
            continue
        robot, scenario, names = prep
        for name in names:
            try:
                controller = controllers_of(robot.model, scenario, (name,))[name]
            except ValueError as exc:
                out[i, name] = exc
                continue
            if can_batch(controller) and (batch is None or batch[i]):
                groups.setdefault(batch_key(robot, scenario, controller), []).append((i, name, controller))
            else:
                out[i, name] = _alone(robot, scenario, name, diagnostics)
    paths: dict[tuple, np.ndarray] = {}  # the task-space path of each desired motion, once (runs share it)
    for members in groups.values():
        out.update(_batched(members, [prepared[i] for i, _, _ in members], diagnostics, paths))
    return out


def _batched(
    members: list[Member], prepared: list[Any], diagnostics: bool, paths: dict[tuple, np.ndarray]
) -> dict[tuple[int, str], Any]:
    """The runs of one batch group (``prepared``: each member's point), simulated in lock step;
    ``paths`` holds the task-space path of each desired motion, computed once for the runs that share it."""
    robot, scenario, _ = prepared[0]
    scenarios: list[Scenario] = [p[1] for p in prepared]
    try:
        plants: dict[tuple, Plant] = {}
        for s in scenarios:
            if plant_key(s) not in plants:  # runs of one plant share it (one abaInParallel for them all)
                plants[plant_key(s)] = s.make_plant(robot)
        states = [s.initial_state(robot.model) for s in scenarios]
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by the run's failure
            done = simulate_batch(
                [plants[plant_key(s)] for s in scenarios],
                [c for _, _, c in members],
                np.array([q for q, _ in states]),
                np.array([v for _, v in states]),
                scenario.duration,
                scenario.dt,
                conditions=[s.conditions(robot.model) for s in scenarios],
                record_every=scenario.recording(),
                max_steps=scenario.max_steps,
                diagnostics=diagnostics,
            )
    except ValueError as exc:
        return {(i, name): exc for i, name, _ in members}
    out: dict[tuple[int, str], Any] = {}
    for (i, name, c), s, result, failure in zip(members, scenarios, done.results, done.failures, strict=True):
        if failure is not None:
            out[i, name] = failure
            continue
        frame = task_frame(robot.model, s.frame, c.trajectory)
        key = (id(robot.model), frame, result.q_des.shape, result.q_des.tobytes())
        if key not in paths:
            paths[key] = frame_path(robot.model, result.q_des, frame)
        out[i, name] = with_task_space(replace(result, robot=robot.name), robot.model, frame, paths[key])
    return out


def _alone(robot: Robot, scenario: Scenario, name: str, diagnostics: bool = True):
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by SimulationDiverged
            return run(robot, scenario, (name,), diagnostics=diagnostics)[name]
    except (SimulationDiverged, ValueError) as exc:
        return exc


def _prepared(options: dict[str, Any], note: Callable[[str], None]):
    """(prepared, None) or (None, (the error, the controllers when the options named them))."""
    try:
        values = settings_of(options)
    except ValueError as exc:
        return None, (exc, ("",))
    try:
        return configured(values, note), None
    except ValueError as exc:
        return None, (exc, _chosen(values.get("controller")))


def _note_of(note: Callable[[int, str], None] | None, i: int) -> Callable[[str], None]:
    """Point ``i``'s notes, handed to ``note`` (dropped without one)."""

    def say(text: str) -> None:
        if note is not None:
            note(i, text)

    return say


def run_points(
    options: Sequence[dict[str, Any]],
    keep: Sequence[str | Path | None] | None = None,
    batch: Sequence[bool] | None = None,
    note: Callable[[int, str], None] | None = None,
) -> list[list[dict[str, Any]]]:
    """The rows of several points (gvc-sim options by CLI name), one list per point, one row per
    controller: status ``ok`` with every metric, ``diverged`` with the time and joint, or
    ``refused`` with the message (a point refused before its controllers were known: one row
    with no controller). Never raises for a bad run. Runs that can share a batch are simulated
    in lock step (:mod:`gvc_pin.batch`); ``keep``: per point, a directory for its
    per-controller CSVs (or None). ``note(i, message)`` receives the warnings of point ``i``:
    gvc-sim's and the libraries' (``warnings.warn``), which are never printed here."""
    keep = keep or [None] * len(options)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = []
        for i, o in enumerate(options):
            results.append(_prepared(o, _note_of(note, i)))
            _forward(caught, note, i)
        prepared, refused = zip(*results, strict=True) if options else ((), ())
        outcomes = _simulate(list(prepared), batch, diagnostics=any(k is not None for k in keep))
        _forward(caught, note, 0 if len(options) == 1 else None)
    rows = []
    for i, (prep, failure) in enumerate(zip(prepared, refused, strict=True)):
        if prep is None:
            exc, names = failure
            rows.append([_row(name, "refused", str(exc)) for name in names])
            continue
        robot, scenario, names = prep
        t_f = scenario.motion_end(robot.model)
        rows.append([_controller_rows(name, outcomes[i, name], scenario, keep[i], t_f) for name in names])
    return rows


def _forward(caught: list[warnings.WarningMessage], note: Callable[[int, str], None] | None, i: int | None) -> None:
    """Hand the caught library warnings to ``note`` as point ``i``'s (-1: of the chunk's batch)."""
    for w in caught:
        if note is not None and not issubclass(w.category, ValidationWarning):  # a robot's: the study says them once
            note(-1 if i is None else i, f"{w.category.__name__}: {' '.join(str(w.message).split())}")
    caught.clear()


def run_point(options: dict[str, Any], keep: str | Path | None = None) -> list[dict[str, Any]]:
    """Run one point (gvc-sim options by CLI name) with each of its controllers: the rows of
    :func:`run_points` for that point alone (the same numbers as in any chunk)."""
    return run_points([options], [keep])[0]


def run_chunk(points: list[Point], keep: str | None = None) -> tuple[list[dict[str, Any]], list[tuple[int, str]]]:
    """The rows of several points (a worker's task): run id, varied parameters, seed, then
    :func:`run_point`'s columns; the points' runs that can share a batch advance in lock step.
    Also the warnings, as (run id, message); run -1: a warning of a batch of several runs."""
    where = [None if keep is None else Path(keep) / f"{p.run:06d}" for p in points]
    notes: list[tuple[int, str]] = []

    def note(i: int, text: str) -> None:
        notes.append((points[i].run if i >= 0 else -1, text))

    rows: list[dict[str, Any]] = []
    rows_of = run_points([p.options for p in points], where, [p.batch for p in points], note)
    for p, point_rows in zip(points, rows_of, strict=True):
        rows.extend({"run": p.run, **p.params, "seed": p.seed, **row} for row in point_rows)
    return rows, list(dict.fromkeys(notes))


__all__ = [
    "STATUSES",
    "Infeasible",
    "batch_key",
    "batchable",
    "configured",
    "loaded_robots",
    "parse",
    "plant_key",
    "plant_signature",
    "prepare",
    "remember_robots",
    "robot_of",
    "run_chunk",
    "run_point",
    "run_points",
    "settings_of",
]
