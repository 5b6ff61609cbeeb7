"""Running a study: check every value first, then send chunks of runs to local processes or a
Dask cluster, writing each chunk's rows as it arrives, and build the table from them.

Nothing grows with the number of runs but one byte per run (which are done): the runs are made
when a window of :data:`~gvc_pin.study.store.WINDOW` run ids is handed out, a bounded number of
chunks is in flight, and the table is written a window at a time from the parts on disk.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from importlib import metadata
from multiprocessing import active_children, get_context
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..controllers import ENTRY_POINT_GROUP, PAPER_CONTROLLERS, resolve
from ..robot import Robot
from .runner import (
    Infeasible,
    batchable,
    loaded_robots,
    plant_signature,
    prepare,
    remember_robots,
    robot_of,
    run_chunk,
    run_point,
)
from .spec import Point, Study, StudyError
from .store import WINDOW, done_mask, load, locked, open_dir, write_part, write_table

if TYPE_CHECKING:
    import pandas as pd

CHUNKS_PER_WORKER = 4
"""Chunks sent per worker at least (for balance); each chunk of one run at least."""
MAX_CHUNK = 50
"""Runs per chunk at most of the runs simulated alone (no batched form, or no other run to share it)."""
MAX_BATCH_CHUNK = 500
"""Runs per chunk at most of a group that shares a batch: one chunk is one batch, so a study costs
what its batches cost; 500 runs of the paper's 3 s scenario are some 10 s of one worker, the most a
killed worker loses."""
IN_FLIGHT = 4
"""Chunks in flight per worker at most (what is queued is held in memory)."""
SURVEY = 200
"""--dry-run checks every run of a study up to this many, else this many spread over it."""
CONNECT_TIMEOUT = 10.0
"""Seconds to reach a Dask scheduler before giving up (``--dask``)."""
RESTARTS = 3
"""Times a broken local pool (a worker killed) is restarted with the chunks it lost."""


@dataclass(frozen=True)
class Plan:
    """What was learned checking one run: its robot (path, locked joints), RK4 steps and
    number of controllers."""

    robot: tuple[str, tuple[str, ...]]
    steps: int
    controllers: int
    dt: float


def absolute(points: Iterable[Point]) -> list[Point]:
    """The points with every option naming an existing file made absolute (workers may run
    elsewhere on a shared file system); the table keeps the names as given."""
    return [replace(p, options={k: _absolute(v) for k, v in p.options.items()}) for p in points]


def _absolute(value: Any) -> Any:
    return str(Path(value).resolve()) if isinstance(value, str) and value and Path(value).is_file() else value


def _robots_for_workers(study: Study) -> dict[tuple[str, tuple[str, ...]], Robot]:
    """The study's robots that this process loaded (checking it), loaded by the names the chunks
    give them (:func:`absolute`): each local worker starts with them (a URDF's validation imports
    yourdfpy and trimesh, seconds of every worker's start)."""
    pts = study.points
    given = [pts.base.get("robot"), *pts.grid.get("robot", []), *pts.zipped.get("robot", [])]
    given += pts.drawn.get("robot", {}).get("choice", [])
    names = {str(v) for v in given if v is not None}
    out = {}
    for path, lock in loaded_robots():
        if path not in names and _absolute(path) not in names:
            continue
        try:
            out[_absolute(path), lock] = robot_of(_absolute(path), lock)
        except ValueError:  # gone since: the worker says why
            continue
    return out


def _where(point: Point, what: str) -> str:
    if what.startswith("[random]"):
        return f"{what} (an end of its range, with run {point.run}'s other values)"
    return f"run {point.run}" + (f" ({what})" if what else "")


def check(study: Study, warn: Callable[[str], None] | None = None) -> None:
    """Check every value of the study with gvc-sim's parser and configuration, without making
    every run: the points of :meth:`~gvc_pin.study.spec.Points.probes` (each value at least
    once, with every robot). A bad value (unknown, wrong type, wrong length) raises StudyError
    naming the run; a valid point that cannot run (too many steps) is no error: it is a
    ``refused`` row. ``warn`` receives the robots' validation warnings (once per robot) and
    gvc-sim's warnings, each naming its run. No simulation runs."""
    robots: set[str] = set()
    for point, what in study.points.probes():
        notes: list[str] = []
        try:
            robot, _, _ = prepare(point.options, note=notes.append)
        except Infeasible:
            continue
        except ValueError as exc:
            raise StudyError(f"{study.path}: {_where(point, what)}: {exc}") from None
        if warn is None:
            continue
        if robot.source not in robots:
            robots.add(robot.source)
            for w in robot.warnings:
                warn(f"robot {robot.source} (run {point.run} and every run of it): {w}")
        for note in notes:
            warn(f"{_where(point, what)}: {note}")


@dataclass(frozen=True)
class Survey:
    """What --dry-run learns from the runs it looks at (all, or a spread of them): the plans of
    those that can run, how many cannot (with the first one's run and message) and how many it
    looked at."""

    plans: list[tuple[Point, Plan]]
    refused: int
    looked: int
    first: str = ""


def survey(study: Study, limit: int = SURVEY) -> Survey:
    """:class:`Survey` of the study's runs: all of them, or ``limit`` spread evenly over a larger study."""
    n = len(study.points)
    ids = list(dict.fromkeys(range(n) if n <= limit else np.linspace(0, n - 1, limit).astype(np.int64).tolist()))
    plans, refused, first = [], 0, ""
    for i in ids:
        p = study.points[i]
        try:
            robot, scenario, controllers = prepare(p.options)
        except ValueError as exc:  # a point that cannot run (bad values were refused by check)
            refused += 1
            first = first or f"run {p.run}: {exc}"
            continue
        steps = math.ceil(scenario.duration / scenario.dt - 1e-9)
        plans.append((p, Plan((robot.source, tuple(robot.locked)), steps, len(controllers), scenario.dt)))
    return Survey(plans, refused, len(ids), first)


def estimate(plans: list[tuple[Point, Plan]], runs: int, workers: int, probe_steps: int = 100) -> float:
    """Seconds the study of ``runs`` runs should take on ``workers`` processes: a short run
    (``probe_steps`` RK4 steps) of each robot, timed, times the RK4 steps of the planned runs,
    scaled to all the runs."""
    per_step: dict[tuple, float] = {}
    for p, plan in plans:
        if plan.robot in per_step:
            continue
        short = {**p.options, "duration": probe_steps * plan.dt, "dt": plan.dt}
        run_point(short)  # warm up (first calls, caches)
        start = time.perf_counter()
        run_point(short)
        per_step[plan.robot] = (time.perf_counter() - start) / (probe_steps * plan.controllers)
    total = sum(per_step[plan.robot] * plan.steps * plan.controllers for _, plan in plans)
    return total * runs / max(1, len(plans)) / max(1, workers)


def resolution(study: Study) -> dict[str, Any]:
    """What the study's values resolved to: each controller value's controllers (``all`` is
    every registered one) and the versions of gvc-pin and of the plug-ins providing them."""
    pts = study.points
    values = [pts.base["controller"]] if "controller" in pts.base else []
    values += pts.grid.get("controller", []) + pts.zipped.get("controller", [])
    values += pts.drawn.get("controller", {}).get("choice", [])
    values = values or [None]  # gvc-sim's default: the paper's pair
    controllers: dict[str, list[str]] = {}
    for value in values:
        key = "default" if value is None else ",".join(map(str, value)) if isinstance(value, list) else str(value)
        controllers[key] = list(PAPER_CONTROLLERS if value is None else resolve(value))
    names = {n for v in controllers.values() for n in v}
    versions = {"gvc-pin": _version("gvc-pin")}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in names and ep.dist is not None:
            versions[ep.dist.name] = ep.dist.version
    return {"controllers": controllers, "versions": versions}


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        from ..version import __version__

        return __version__


def windows(study: Study, done: np.ndarray) -> Iterator[list[Point]]:
    """The runs still to do, :data:`WINDOW` run ids at a time, each window sorted for batching
    (:func:`~gvc_pin.study.runner.batchable`: whether a run is batched depends on its window of
    the study alone, never on the chunks or workers)."""
    n = len(study.points)
    for w in range(0, n, WINDOW):
        todo = [study.points[i] for i in range(w, min(n, w + WINDOW)) if not done[i]]
        if todo:
            yield batchable(absolute(todo))


def chunks(study: Study, done: np.ndarray, size: int, workers: int = 1, fixed: bool = True) -> Iterator[list[Point]]:
    """The chunks of runs to do (never across windows): ``size`` runs each when ``fixed`` (the
    user's ``--chunk``); else each group of runs that share a batch goes out whole, in as few
    chunks of about equal cost as keep every worker busy and none over :data:`MAX_BATCH_CHUNK`
    runs (:func:`_balanced`), and the runs simulated alone in chunks of ``size``."""
    for todo in windows(study, done):
        if fixed:
            for i in range(0, len(todo), size):
                yield todo[i : i + size]
            continue
        for group in _groups(todo):
            if not group[0].batch:
                for i in range(0, len(group), size):
                    yield group[i : i + size]
                continue
            parts = max(min(workers, len(group)), math.ceil(len(group) / MAX_BATCH_CHUNK))
            yield from (part for part in _balanced(group, parts) if part)


def _balanced(group: list[Point], parts: int) -> list[list[Point]]:
    """A group of runs that share a batch cut into ``parts`` chunks of about equal cost: a run's
    cost is set by its controllers (a GVC run costs about twice a classical one, a law with no
    batched form far more), so each chunk takes an equal share of the runs of each controller
    value, and the workers finish together however the study orders its controllers."""
    by_controllers: dict[str, list[Point]] = {}
    for p in group:
        by_controllers.setdefault(repr(p.options.get("controller")), []).append(p)
    out: list[list[Point]] = [[] for _ in range(parts)]
    for runs in by_controllers.values():
        for j in range(parts):
            out[j] += runs[j * len(runs) // parts : (j + 1) * len(runs) // parts]
    return out


def _groups(todo: list[Point]) -> Iterator[list[Point]]:
    """The runs of a window (sorted by :func:`~gvc_pin.study.runner.batchable`) cut where the
    batch signature changes: each batched group whole, and the runs alone as one group."""
    keys = [(p.batch, plant_signature(p.options) if p.batch else "") for p in todo]
    start = 0
    for i in range(1, len(todo) + 1):
        if i == len(todo) or keys[i] != keys[start]:
            yield todo[start:i]
            start = i


def chunk_size(n: int, workers: int) -> int:
    """Runs per task: enough tasks to keep every worker busy, at most :data:`MAX_CHUNK`."""
    return max(1, min(MAX_CHUNK, math.ceil(n / (CHUNKS_PER_WORKER * max(1, workers)))))


def _quiet_worker() -> None:  # Ctrl-C goes to the parent, which stops the pool
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _start_worker(robots: dict[tuple[str, tuple[str, ...]], Robot]) -> None:
    """A local worker's start: quiet (:func:`_quiet_worker`), with the robots its parent loaded."""
    _quiet_worker()
    remember_robots(robots)


class Progress:
    """Runs done, failed, rate and time left: a tqdm bar on a terminal, a line a minute in the
    log (stderr) otherwise, nothing when ``quiet``."""

    def __init__(self, total: int, done: int, quiet: bool = False, stream=None, every: float = 60.0):
        self.total, self.done, self.failed, self.start_done = total, done, 0, done
        self.stream = stream or sys.stderr
        self.every, self.last, self.start = every, time.monotonic(), time.monotonic()
        self.bar = None
        self.quiet = quiet
        if not quiet and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="run", file=self.stream, dynamic_ncols=True)

    def update(self, runs: int, failed: int) -> None:
        self.done += runs
        self.failed += failed
        if self.bar is not None:
            self.bar.update(runs)
            self.bar.set_postfix(failed=self.failed, refresh=False)
        elif not self.quiet and time.monotonic() - self.last >= self.every:
            self.last = time.monotonic()
            print(f"gvc-study: {self.line()}", file=self.stream, flush=True)

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        rate = (self.done - self.start_done) / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else math.nan
        when = f", {left / 60:.1f} min left" if math.isfinite(left) else ""
        return f"{self.done}/{self.total} runs done, {self.failed} failed, {rate:.2f} runs/s{when}"

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


@dataclass
class Outcome:
    """How a study ended: runs computed now, runs that were already there, chunks lost to a failed
    worker, interrupted by Ctrl-C, and where the table is (None if runs are missing) with its
    rows of each status. ``table`` reads it (a study's whole table, in memory)."""

    computed: int
    reused: int
    lost: int = 0
    interrupted: bool = False
    out: Path | None = None
    counts: dict[str, int] | None = None

    @property
    def table(self) -> pd.DataFrame | None:
        return None if self.out is None else load(self.out)

    @property
    def rows(self) -> int:
        return sum((self.counts or {}).values())


class Notes:
    """The warnings of a study's runs, each said once (the first run that gave it named), as
    ``gvc-study: warning:`` lines through ``warn``."""

    def __init__(self, study: Study, warn: Callable[[str], None] | None):
        self.study, self.warn = study, warn
        self.seen: set[str] = set()

    def __call__(self, notes: list[tuple[int, str]], runs: list[int]) -> None:
        for run, text in notes:
            if self.warn is None or text in self.seen:
                continue
            self.seen.add(text)
            if run < 0:
                where = f"runs {min(runs)}-{max(runs)} (one batch)"
            else:
                params = self.study.points[run].params
                where = f"run {run}" + (f" ({', '.join(f'{k} = {v!r}' for k, v in params.items())})" if params else "")
            self.warn(f"{where}: {text} (said once for every run that gives it)")


def _failed(rows: list[dict[str, Any]]) -> int:
    return len({r["run"] for r in rows if r["status"] != "ok"})


def execute(
    study: Study,
    out: Path,
    workers: int = 1,
    dask: str | None = None,
    chunk: int | None = None,
    keep_runs: bool = False,
    restart: bool = False,
    quiet: bool = False,
    log: Callable[[str], None] | None = None,
    warn: Callable[[str], None] | None = None,
    connect_timeout: float | None = None,
) -> Outcome:
    """Run the runs of ``study`` not yet in ``out`` and write the table (see
    :mod:`gvc_pin.study.store`). ``workers`` local processes (1: in this process), or the
    Dask scheduler at ``dask`` (reached within ``connect_timeout`` seconds, before anything is
    written, else StudyError). ``out`` is locked while the study runs (another gvc-study on it is
    refused). A chunk lost to a dead worker is sent again (Dask's retries, a restarted local pool);
    one that stays lost leaves its runs missing for a rerun. No run's failure stops the study;
    ``warn`` receives the runs' warnings, each naming its run."""
    with contextlib.ExitStack() as stack:
        timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
        client = stack.enter_context(_dask_client(dask, timeout)) if dask is not None else None
        stack.enter_context(locked(out))
        open_dir(out, study, restart, resolution(study))
        n = len(study.points)
        done = done_mask(out, n)
        reused = int(done.sum())
        if log is not None:
            log(f"{n} runs, {reused} already done, {n - reused} to do")
        keep = str((out / "runs").resolve()) if keep_runs else None
        progress = Progress(n, reused, quiet)
        notes = Notes(study, warn)
        lost = computed = 0
        interrupted = False

        def finished(result: tuple[list[dict[str, Any]], list[tuple[int, str]]]) -> None:
            nonlocal computed
            rows, said = result
            write_part(out, rows)
            runs = sorted({r["run"] for r in rows})
            notes(said, runs)
            computed += len(runs)
            progress.update(len(runs), _failed(rows))

        n_workers = 1 if client is None and workers <= 1 else workers
        if client is not None:
            n_workers = sum(client.nthreads().values()) or 1
        size = chunk or chunk_size(n - reused, n_workers)
        fixed = chunk is not None
        try:
            if client is not None:
                lost = _on_dask(client, chunks(study, done, size, n_workers, fixed), keep, finished, log, n_workers)
            elif workers <= 1:
                for c in chunks(study, done, size, n_workers, fixed):
                    finished(run_chunk(c, keep))
            else:
                lost = _on_processes(workers, chunks(study, done, size, n_workers, fixed), keep, finished, log, study)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            progress.close()
        if interrupted or lost or reused + computed < n:
            return Outcome(computed, reused, lost, interrupted)
        counts = write_table(out, study)
        return Outcome(computed, reused, out=out, counts=counts)


def _on_processes(workers, todo: Iterator[list[Point]], keep, finished, log, study: Study) -> int:
    """Chunks on a pool of local processes, at most :data:`IN_FLIGHT` per worker at a time, each
    worker started once with the study's robots (:func:`_robots_for_workers`); a pool broken by a
    killed worker is replaced (up to :data:`RESTARTS` times) and sent the chunks it lost."""
    ctx = get_context("spawn")  # a clean interpreter: no fork of the parent's threads
    robots = _robots_for_workers(study)
    retry: list[list[Point]] = []
    for attempt in range(RESTARTS + 1):
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_start_worker, initargs=(robots,))
        pending: dict[Any, list[Point]] = {}
        broken: list[list[Point]] = []

        def collect(block: bool, pending=pending, broken=broken) -> None:
            ready, _ = wait(pending, return_when=FIRST_COMPLETED) if block else (list(pending), None)
            for fut in ready:
                item = pending.pop(fut)
                try:
                    result = fut.result()
                except BrokenProcessPool:
                    broken.append(item)
                    continue
                finished(result)

        try:
            for c in _chain(retry, todo):
                if broken:  # the pool is broken: keep the rest for the next one
                    broken.append(c)
                    break
                try:
                    pending[pool.submit(run_chunk, c, keep)] = c
                except BrokenProcessPool:
                    broken.append(c)
                    break
                while len(pending) >= IN_FLIGHT * workers:
                    collect(True)
            while pending:
                collect(True)
        except BaseException:  # Ctrl-C, a full disk: stop the workers now, the chunks in flight are lost
            pool.shutdown(wait=False, cancel_futures=True)
            for child in active_children():
                child.terminate()
            raise
        pool.shutdown(wait=True)
        if not broken:
            return 0
        retry = broken
        if log is not None and attempt < RESTARTS:
            log(f"a worker died; {len(broken)} chunk(s) sent again to a new pool")
    lost = len(retry) + sum(1 for _ in todo)
    if log is not None:
        log(f"{lost} chunk(s) not run: workers died {RESTARTS + 1} times; rerun the same command to finish")
    return lost


def _chain(first: list, rest: Iterator) -> Iterator:
    yield from first
    yield from rest


class _DaskLog(logging.Handler):
    """Dask's log records of WARNING and above as ``gvc-study: warning: dask:`` lines (one line each)."""

    def emit(self, record: logging.LogRecord) -> None:
        text = " ".join(record.getMessage().split())
        print(f"gvc-study: warning: dask: {text[:300]}", file=sys.stderr)


@contextlib.contextmanager
def _dask_client(address: str, timeout: float):
    """A client of the scheduler at ``address``, reached within ``timeout`` s, or StudyError; Dask's
    own log lines become gvc-study warnings meanwhile."""
    from distributed import Client

    logger = logging.getLogger("distributed")
    handlers, level, propagate = logger.handlers[:], logger.level, logger.propagate
    logger.handlers, logger.propagate = [_DaskLog(logging.WARNING)], False
    logger.setLevel(logging.WARNING)
    try:
        try:
            with warnings_off():
                client = Client(address, timeout=f"{timeout}s")
        except (OSError, ValueError, TimeoutError, TypeError) as exc:
            reason = " ".join(str(exc).split())[:200] or type(exc).__name__
            raise StudyError(
                f"--dask {address}: no scheduler answered within {timeout:g} s ({reason}); start one (dask scheduler) "
                "or fix the address"
            ) from None
        with client:
            yield client
    finally:
        logger.handlers, logger.propagate = handlers, propagate
        logger.setLevel(level)


@contextlib.contextmanager
def warnings_off():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _on_dask(client, todo: Iterator[list[Point]], keep, finished, log, workers: int) -> int:
    """Chunks on a Dask cluster: a chunk whose worker dies is run again by the scheduler (a
    task may see three workers die) and then resubmitted once."""
    from distributed import as_completed as dask_completed

    lost = 0
    queue = dask_completed()
    pending: dict[Any, tuple[list[Point], int]] = {}

    def submit(c: list[Point], attempt: int = 0) -> None:
        fut = client.submit(run_chunk, c, keep, pure=False, retries=1)
        pending[fut] = (c, attempt)
        queue.add(fut)

    def collect(fut) -> None:
        nonlocal lost
        c, attempt = pending.pop(fut)
        try:
            result = fut.result()
        except Exception as exc:  # KilledWorker and the like
            if attempt == 0:
                submit(c, 1)
                return
            lost += 1
            if log is not None:
                log(f"a chunk was lost ({type(exc).__name__}: {exc}); rerun the same command to finish")
            return
        finished(result)

    try:
        for c in todo:
            submit(c)
            while len(pending) >= IN_FLIGHT * workers:
                collect(next(queue))
        while pending:
            collect(next(queue))
    except BaseException:
        client.cancel(list(pending))
        raise
    return lost


def default_workers() -> int:
    """All the cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


__all__ = [
    "CONNECT_TIMEOUT",
    "Outcome",
    "Plan",
    "Progress",
    "Survey",
    "absolute",
    "check",
    "chunk_size",
    "default_workers",
    "estimate",
    "execute",
    "resolution",
    "survey",
]
