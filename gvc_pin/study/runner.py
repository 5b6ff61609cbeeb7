"""One run of a study, in-process: gvc-sim's options -> robot, scenario, controllers -> rows.

:func:`run_point` is the one place a study runs a simulation; :func:`run_chunk` is the task
sent to a worker process (local or Dask). Loaded robots are cached per process.
"""

from __future__ import annotations

import argparse
import math
import warnings
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ..cli import build_parser, configure
from ..controllers import PAPER_CONTROLLERS
from ..metrics import metrics
from ..robot import Robot, ValidationWarning, load_robot
from ..scenario import Scenario, run
from ..simulate import SimulationDiverged, time_grid
from .spec import Point, to_argv

STATUSES = ("ok", "diverged", "refused")


class _Refused(ValueError):
    pass


@cache
def _parser() -> argparse.ArgumentParser:
    parser = build_parser()

    def error(message: str) -> None:  # a ValueError instead of argparse's exit
        raise _Refused(message)

    parser.error = error
    return parser


def parse(argv: list[str]) -> argparse.Namespace:
    """gvc-sim's parse of a command line; a bad option raises ValueError (not SystemExit)."""
    return _parser().parse_args(argv)


@cache
def robot_of(path: str, lock: tuple[str, ...] = ()) -> Robot:
    """The loaded robot (cached per process, keyed by path and locked joints); its validation
    warnings stay in ``robot.warnings`` (the study prints them once)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ValidationWarning)
        return load_robot(path, lock=lock)


def _chosen(value: Any) -> tuple[str, ...]:
    return PAPER_CONTROLLERS if value is None else tuple(value)


def prepare(argv: list[str]) -> tuple[Robot, Scenario, tuple[str, ...]]:
    """(robot, scenario, controllers) of a gvc-sim command line, as ``gvc-sim`` would run it;
    raises ValueError with gvc-sim's message for a bad option."""
    args = parse(argv)
    if args.robot is None:
        raise ValueError("no robot; give robot = FILE.urdf or a stock robot name in [base] or an axis")
    robot = robot_of(args.robot, tuple(args.lock or ()))
    chosen = _chosen(args.controller)
    scenario = configure(args, robot, None, chosen)
    scenario.conditions(robot.model)  # every condition checked, as gvc-sim does before a run
    time_grid(scenario.duration, scenario.dt, scenario.max_steps)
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


def run_point(options: dict[str, Any], keep: str | Path | None = None) -> list[dict[str, Any]]:
    """Run one point (gvc-sim options by CLI name) with each of its controllers; one row per
    controller: status ``ok`` with every metric, ``diverged`` with the time and joint, or
    ``refused`` with the message. Never raises for a bad run. ``keep``: a directory for the
    per-controller CSVs."""
    try:
        robot, scenario, controllers = prepare(to_argv(options))
    except ValueError as exc:
        return [_row("", "refused", str(exc))]
    rows = []
    for name in controllers:
        try:
            with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported by SimulationDiverged
                result = run(robot, scenario, (name,))[name]
        except SimulationDiverged as exc:
            rows.append(_row(name, "diverged", str(exc), exc.t, exc.joint))
            continue
        except ValueError as exc:
            rows.append(_row(name, "refused", str(exc)))
            continue
        rows.append({**_row(name, "ok"), **_flat(metrics(result, scenario.t_f))})
        if keep is not None:
            Path(keep).mkdir(parents=True, exist_ok=True)
            result.to_csv(Path(keep) / f"{name}.csv")
    return rows


def run_chunk(points: list[Point], keep: str | None = None) -> list[dict[str, Any]]:
    """The rows of several points (a worker's task): run id, varied parameters, seed, then
    :func:`run_point`'s columns."""
    rows = []
    for p in points:
        where = None if keep is None else Path(keep) / f"{p.run:06d}"
        for row in run_point(p.options, where):
            rows.append({"run": p.run, **p.params, "seed": p.seed, **row})
    return rows


__all__ = ["STATUSES", "parse", "prepare", "robot_of", "run_chunk", "run_point"]
