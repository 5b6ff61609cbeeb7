"""Figures drawn beside the work: forked worker processes, and one started before the run.

matplotlib takes about a second to import and its first text costs more than the next, so a
run's figures are not drawn by the process that simulates it. :func:`prestart` forks one
process as soon as a command knows it will draw figures: it imports :mod:`gvc_pin.plots` and
typesets a rehearsal label (:func:`gvc_pin.plots.rehearse`) while the robot is loaded and the
run simulated, on a core the simulation leaves idle. :func:`start_figures` hands it the
results (pickled through a pipe); it forks one worker per usable core from its warmed state,
and they draw the figures while the caller writes its other files.

This module imports no matplotlib: the command's own process never does.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from .figureset import figure_names


class Pending:
    """Work handed to forked worker processes (:func:`start_in_workers`); :meth:`result` waits
    and returns the workers' results in order, or raises what a worker raised."""

    def __init__(self, jobs: Sequence[Any], pool: ProcessPoolExecutor | None):
        self._jobs, self._pool = list(jobs), pool

    def result(self) -> list:
        try:
            return [job.result() if isinstance(job, Future) else job for job in self._jobs]
        finally:
            self.cancel()

    def cancel(self) -> None:
        """Stop what has not started and wait for what has (so nothing is written afterwards)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)


def usable_cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def can_fork() -> bool:
    """Whether worker processes can be forked here (not on macOS or Windows)."""
    return "fork" in multiprocessing.get_all_start_methods()


def start_in_workers(function: Callable[..., Any], groups: list[tuple], workers: int | None = None) -> Pending:
    """``function(*group)`` for every group, in up to ``workers`` forked processes (default: one
    per usable core, at most one per group). A forked worker starts with everything its parent
    imported and holds, so it costs milliseconds. Where processes cannot be forked (macOS,
    Windows) or one worker is all there is, the groups run here, before this returns."""
    n = min(len(groups), usable_cores() if workers is None else workers)
    if n <= 1 or not can_fork():
        return Pending([function(*group) for group in groups], None)
    pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("fork"))
    try:
        jobs = [pool.submit(function, *group) for group in groups]
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    return Pending(jobs, pool)


class PendingFigures:
    """The figures of :func:`start_figures`: :meth:`result` waits for them and returns their
    paths in :func:`gvc_pin.plots.figure_names` order; :meth:`cancel` waits for what is being
    drawn and draws nothing more."""

    def __init__(self, pending: Pending | FigureServer, order: list[Path]):
        self._pending, self._order = pending, order

    def result(self) -> list[Path]:
        done = {p for paths in self._pending.result() for p in paths}
        return [p for p in self._order if p in done]

    def cancel(self) -> None:
        self._pending.cancel()


class FigureServer:
    """One forked process that imports :mod:`gvc_pin.plots` and rehearses at once, then
    waits for the results to draw (:func:`prestart`). Its answer is the list of the groups'
    paths, as :meth:`Pending.result` gives, or the exception a worker raised."""

    def __init__(self) -> None:
        import sys

        for stream in (sys.stdout, sys.stderr):  # a fork copies unwritten output: it would be written twice
            stream.flush()
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, self._conn), name="gvc-pin figures")
        self._process.start()
        child.close()
        self._sent = False

    def submit(self, job: tuple) -> None:
        self._conn.send(job)
        self._sent = True

    def result(self) -> list:
        try:
            reply = self._conn.recv() if self._sent else []
        except EOFError:
            reply = RuntimeError("the figure worker stopped without drawing the figures")
        finally:
            self.cancel()
        if isinstance(reply, BaseException):
            raise reply
        return reply

    def cancel(self) -> None:
        """Wait for what is being drawn; a server given nothing to draw is stopped at once (it
        writes nothing before it is given the results)."""
        if self._process.exitcode is None:
            if not self._sent:
                self._process.terminate()
            self._process.join()
        self._conn.close()


_PRESTARTED: list[FigureServer] = []


def prestart() -> FigureServer | None:
    """Fork the process that will draw this command's figures, so matplotlib is imported and
    warmed while the command loads the robot and simulates (``None`` where processes cannot be
    forked). :func:`start_figures` uses it; :func:`discard` stops it when no figure is drawn."""
    if not can_fork():
        return None
    discard()
    server = FigureServer()
    _PRESTARTED.append(server)
    return server


def discard() -> None:
    """Stop the process of :func:`prestart` that was not used (e.g. the command failed)."""
    while _PRESTARTED:
        _PRESTARTED.pop().cancel()


def _serve(conn: Connection, parent_end: Connection) -> None:
    """The body of :class:`FigureServer`: rehearse, wait for the job, draw it, answer (the
    parent's end of the pipe is closed here, so a parent that dies is seen as the end)."""
    parent_end.close()
    try:
        try:
            from . import plots

            plots.rehearse()
        except Exception:
            pass
        try:
            job = conn.recv()
        except EOFError:
            return
        if job is None:
            return
        results, out, fmt, workers, kw = job
        try:
            pending = start_figures(results, out, fmt, workers=workers, prestarted=False, **kw)
            reply: Any = pending._pending.result()
        except Exception as exc:
            reply = exc
        try:
            conn.send(reply)
        except Exception:
            conn.send(RuntimeError(f"{type(reply).__name__}: {reply}"))
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the command reports it
        return


def start_figures(
    results: Mapping[str, Any],
    out_dir: str | Path,
    fmt: str = "png",
    workers: int | None = None,
    prestarted: bool = True,
    **kw: Any,
) -> PendingFigures:
    """Start :func:`gvc_pin.plots.save_figures` in worker processes (one figure or more each),
    so the figures are drawn while the caller writes its other files, and on two cores in about
    half the time. The process of :func:`prestart`, when there is one (and ``prestarted``), draws
    them: it forks the workers from its warmed state. Otherwise this process forks them."""
    names = figure_names(results)
    out = Path(out_dir)
    order = [out / f"{name}.{fmt}" for name in names]
    if prestarted and _PRESTARTED:
        server = _PRESTARTED.pop()
        server.submit((dict(results), out, fmt, workers, kw))
        return PendingFigures(server, order)
    n = max(1, min(len(names), usable_cores() if workers is None else workers))
    # the costliest first, spread over the workers: on two, figure 4 + figure 2 and comparison + figure 3
    groups = [(results, out, fmt, names[::-1][i::n], kw) for i in range(n)]
    return PendingFigures(start_in_workers(_save_group, groups, n), order)


def _save_group(results: Mapping[str, Any], out: Path, fmt: str, names: list[str], kw: dict) -> list[Path]:
    """One worker's share of :func:`start_figures`."""
    from .plots import save_figures

    return save_figures(results, out, fmt, names=names, **kw)


__all__ = [
    "FigureServer",
    "Pending",
    "PendingFigures",
    "can_fork",
    "discard",
    "figure_names",
    "prestart",
    "start_figures",
    "start_in_workers",
    "usable_cores",
]
