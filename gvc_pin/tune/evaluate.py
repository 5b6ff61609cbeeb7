"""Evaluating a generation of trials: their runs as one set of study points, grouped so that the
runs that can share a batch go to one worker as one chunk, in this process, on local worker
processes or on a Dask cluster (the study's machinery: :func:`gvc_pin.study.runner.run_chunk`).

A chunk is one whole group of runs of one plant signature (one controller under one drawn
condition, the trials differing in gains), so which runs are batched together never depends
on the number of workers."""

from __future__ import annotations

import math
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import active_children, get_context
from typing import Any

import numpy as np

from ..study.execute import _quiet_worker, absolute
from ..study.runner import plant_signature, run_chunk
from ..study.spec import Point
from .spec import Constraint, Tune, TuneError


@dataclass(frozen=True)
class Job:
    """One trial to evaluate: the controller, Optuna's trial number and the searched values."""

    controller: str
    number: int
    params: dict[str, float]


def points_of(tune: Tune, jobs: list[Job]) -> list[Point]:
    """Every run of the jobs: job j under draw d is run j · D + d (D draws)."""
    points = []
    for j, job in enumerate(jobs):
        for d, draw in enumerate(tune.draws):
            options = tune.options(job.params, draw, job.controller)
            points.append(Point(j * len(tune.draws) + d, options, {}))
    return points


def groups(points: list[Point]) -> list[list[Point]]:
    """The points by plant signature and controller, each group one chunk (batched when it holds
    more than one run), in a fixed order."""
    by: dict[str, list[Point]] = defaultdict(list)
    for p in points:
        by[plant_signature(p.options) + "\0" + str(p.options["controller"])].append(p)
    out = []
    for key in sorted(by):
        members = by[key]
        out.append([Point(p.run, p.options, p.params, p.seed, len(members) > 1) for p in members])
    return out


class WorkerLost(RuntimeError):
    """A worker process or Dask worker died with a generation in flight (its trials stay untold)."""


class Evaluator:
    """Runs chunks of points: ``workers`` local processes (1: in this process) or the Dask
    scheduler at ``dask``; a context manager that keeps the pool or client for the whole tuning."""

    def __init__(self, workers: int = 1, dask: str | None = None):
        self.workers, self.dask = workers, dask
        self.pool: ProcessPoolExecutor | None = None
        self.client: Any = None

    def __enter__(self) -> Evaluator:
        if self.dask is not None:
            from distributed import Client

            try:
                self.client = Client(self.dask, timeout="30s")
            except (OSError, ValueError) as exc:
                raise TuneError(
                    f"--dask {self.dask}: cannot reach a scheduler ({exc}); start one (dask scheduler) "
                    "or fix the address"
                ) from None
        elif self.workers > 1:
            ctx = get_context("spawn")
            self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=ctx, initializer=_quiet_worker)
        return self

    def __exit__(self, kind, exc, tb) -> None:
        if self.client is not None:
            self.client.close()
        if self.pool is not None:
            if kind is not None:  # Ctrl-C or a failure: stop the workers now
                self.pool.shutdown(wait=False, cancel_futures=True)
                for child in active_children():
                    child.terminate()
            else:
                self.pool.shutdown(wait=True)

    def rows(self, points: list[Point]) -> list[dict[str, Any]]:
        """The rows of every point (one per point: each has one controller), sorted by run id."""
        chunks = groups(list(absolute(tuple(points))))
        if self.client is not None:
            futures = self.client.map(run_chunk, chunks, pure=False)
            try:
                results = self.client.gather(futures)
            except Exception as exc:  # KilledWorker and the like (run_chunk itself never raises for a run)
                self.client.cancel(futures)
                raise WorkerLost(f"{type(exc).__name__}: {exc}") from None
            except BaseException:
                self.client.cancel(futures)
                raise
        elif self.pool is not None:
            from concurrent.futures.process import BrokenProcessPool

            try:
                results = [f.result() for f in [self.pool.submit(run_chunk, c) for c in chunks]]
            except BrokenProcessPool as exc:
                raise WorkerLost(f"a worker process died ({exc})") from None
        else:
            results = [run_chunk(c) for c in chunks]
        rows = [r for chunk_rows, _warnings in results for r in chunk_rows]  # run_chunk: (rows, warnings)
        return sorted(rows, key=lambda r: r["run"])


def _aggregate(values: np.ndarray, how: str | float) -> float:
    if values.size == 0 or not np.all(np.isfinite(values)):
        return math.nan
    return float(np.mean(values)) if isinstance(how, str) else float(np.quantile(values, how))


def trial_rows(tune: Tune, jobs: list[Job], rows: list[dict[str, Any]], metrics: tuple[str, ...]) -> list[dict]:
    """One row per job: controller, trial number, the searched values, the status (``ok`` when
    every draw ran, else the first failure's), each metric aggregated over the draws (mean or
    quantile; the value itself without draws), for a constraint's metric under draws also its
    worst value (``METRIC_worst``, what the constraint is checked on), and ``feasible``."""
    D = len(tune.draws)
    out = []
    for j, job in enumerate(jobs):
        mine = rows[j * D : (j + 1) * D]
        assert [r["run"] for r in mine] == list(range(j * D, (j + 1) * D))
        failed = [r for r in mine if r["status"] != "ok"]
        row: dict[str, Any] = {"controller": job.controller, "trial": job.number, **job.params}
        row["status"] = failed[0]["status"] if failed else "ok"
        row["message"] = failed[0].get("message", "") if failed else ""
        for m in metrics:
            row[m] = _aggregate(np.array([r.get(m, math.nan) for r in mine], dtype=float), tune.aggregate)
        for c in tune.constraints:
            if D > 1:
                values = np.array([r.get(c.metric, math.nan) for r in mine], dtype=float)
                worst = values.max() if c.op == "<=" else values.min()
                row[f"{c.metric}_worst"] = float(worst) if np.all(np.isfinite(values)) else math.nan
        row["feasible"] = row["status"] == "ok" and all(
            c.violation(constraint_value(row, c, D)) <= 0 for c in tune.constraints
        )
        out.append(row)
    return out


def constraint_value(row: dict[str, Any], c: Constraint, draws: int) -> float:
    """The value a constraint is checked on: the metric, or its worst over several draws."""
    return float(row[f"{c.metric}_worst"] if draws > 1 else row[c.metric])


__all__ = ["Evaluator", "Job", "WorkerLost", "constraint_value", "groups", "points_of", "trial_rows"]
