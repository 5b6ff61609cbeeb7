"""Figures drawn beside the work: forked worker processes, and one started before the run.

matplotlib takes about a second to import and its first text costs more than the next, so a
run's figures are not drawn by the process that simulates it. :func:`prestart` forks one
process as soon as a command knows it will draw figures: it imports :mod:`gvc_pin.plots`,
makes one blank figure (:func:`gvc_pin.plots.blank`: panels and ticks, a quarter of a figure's
cost) and typesets the figures' titles, axis labels and, once the command knows the run's
joints and controllers (:func:`expect`), legends with its renderer
(:func:`gvc_pin.plots.typeset_ahead`: their formulas are a fifth of a figure's cost) while the
robot is loaded and the run simulated, on a core the simulation leaves idle. :func:`start_figures` hands
it the results (pickled through a pipe); it forks one worker per figure from its warmed state,
and every worker draws its figure into its own copy of that one blank (a fork copies it for
free), while the system shares the cores among them and the caller writes its other files.

This module imports no matplotlib: the command's own process never does.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import sys
from collections.abc import Callable, Mapping, Sequence
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from pathlib import Path
from typing import Any, NamedTuple

from .figureset import figure_names


class Pending:
    """Work handed to forked worker processes (:func:`start_in_workers`); :meth:`result` waits
    and returns the groups' results in order, or raises what a worker raised."""

    def __init__(self, done: list | None, workers: Sequence[tuple[BaseProcess, Connection, list[int]]] = ()):
        self._done, self._workers = done, list(workers)

    def result(self) -> list:
        """Every worker's answer (so none is still writing when this returns or raises): the
        groups' results in order, or the first error a worker raised."""
        if self._done is not None:
            return self._done
        out: dict[int, Any] = {}
        errors = []
        try:
            for _, conn, indices in self._workers:
                try:
                    reply = conn.recv()
                except EOFError:
                    reply = RuntimeError("a figure worker stopped without drawing its figures")
                if isinstance(reply, BaseException):
                    errors.append(reply)
                else:
                    out.update(zip(indices, reply, strict=True))
        finally:
            self.cancel()
        if errors:
            raise errors[0]
        return [out[i] for i in sorted(out)]

    def cancel(self) -> None:
        """Stop the workers that are still at work and wait until they have stopped (so nothing
        is written afterwards; a command that failed discards what they wrote)."""
        for process, conn, _ in self._workers:
            if process.exitcode is None:
                process.terminate()
            process.join()
            conn.close()


def usable_cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def can_fork() -> bool:
    """Whether worker processes can be forked here (not on macOS or Windows)."""
    return "fork" in multiprocessing.get_all_start_methods()


def start_in_workers(function: Callable[..., Any], groups: list[tuple], workers: int | None = None) -> Pending:
    """``function(*group)`` for every group, in up to ``workers`` forked processes (default: one
    per usable core, at most one per group), the groups dealt out in turn. A forked worker
    starts with everything its parent imported and holds, its group included (nothing is
    pickled but the answer), so it costs milliseconds. Where processes cannot be forked (macOS,
    Windows) or one worker is all there is, the groups run here, before this returns."""
    n = min(len(groups), usable_cores() if workers is None else workers)
    if n <= 1 or not can_fork():
        return Pending([function(*group) for group in groups])
    _flush()
    context = multiprocessing.get_context("fork")
    started = []
    gc.freeze()  # the workers' collector leaves what they inherit alone: no page of it is copied by a collection
    try:
        for k in range(n):
            indices = list(range(k, len(groups), n))
            conn, child = context.Pipe(duplex=False)
            process = context.Process(target=_work, args=(child, function, [groups[i] for i in indices]))
            process.start()
            child.close()
            started.append((process, conn, indices))
    except BaseException:
        Pending(None, started).cancel()
        raise
    finally:
        gc.unfreeze()
    return Pending(None, started)


def _work(conn: Connection, function: Callable[..., Any], groups: list[tuple]) -> None:
    """The body of a worker of :func:`start_in_workers`: its groups' results, or what it raised."""
    try:
        reply: Any = [function(*group) for group in groups]
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the command reports it
        return
    except Exception as exc:
        reply = exc
    _answer(conn, reply)


def _answer(conn: Connection, reply: Any) -> None:
    """Send ``reply`` back, or an error saying what it was when it does not pickle."""
    try:
        conn.send(reply)
    except Exception:
        conn.send(RuntimeError(f"{type(reply).__name__}: {reply}"))


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):  # a fork copies unwritten output: it would be written twice
        stream.flush()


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


class Expected(NamedTuple):
    """What a run's figures will show before its results come (:func:`expect`)."""

    joints: int
    controllers: tuple[str, ...]


class FigureServer:
    """One forked process that imports :mod:`gvc_pin.plots` and prepares a blank at once, then
    waits for the results to draw (:func:`prestart`). Its answer is the list of the groups'
    paths, as :meth:`Pending.result` gives, or the exception a worker raised."""

    def __init__(self) -> None:
        _flush()
        context = multiprocessing.get_context("fork")
        self._conn, child = context.Pipe()
        self._process = context.Process(target=_serve, args=(child, self._conn), name="gvc-pin figures")
        gc.freeze()  # what it inherits is left alone by its collector: no page of it is copied by a collection
        try:
            self._process.start()
        finally:
            gc.unfreeze()
        child.close()
        self._sent = False

    def expect(self, joints: int, controllers: Sequence[str]) -> None:
        """Tell the process the run's number of joints and its controllers (:func:`expect`);
        nothing when it has stopped (:meth:`result` says so)."""
        try:
            self._conn.send(Expected(joints, tuple(controllers)))
        except OSError:
            pass

    def submit(self, job: tuple) -> None:
        """Hand the process the job; when it has stopped, :meth:`result` says so."""
        self._sent = True
        try:
            self._conn.send(job)
        except OSError:
            pass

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


def expect(joints: int, controllers: Sequence[str]) -> None:
    """Tell the process of :func:`prestart` the run's number of joints and its controllers as
    soon as the command knows them, so it typesets the legends of the run's figures too while it
    waits for the results (:func:`gvc_pin.plots.typeset_ahead`). Nothing when there is none."""
    if _PRESTARTED:
        _PRESTARTED[-1].expect(joints, controllers)


def discard() -> None:
    """Stop the process of :func:`prestart` that was not used (e.g. the command failed)."""
    while _PRESTARTED:
        _PRESTARTED.pop().cancel()


def _serve(conn: Connection, parent_end: Connection) -> None:
    """The body of :class:`FigureServer`: make the blank figure and typeset ahead, wait for the job, draw
    it, answer (the parent's end of the pipe is closed here, so a parent that dies is seen as
    the end)."""
    parent_end.close()
    blank = None
    try:
        gc.disable()  # until the results come: importing and typesetting make objects that all stay
        try:
            from . import plots

            plots.keep_formulas()  # what is typeset ahead is more than matplotlib keeps
            blank = plots.blank()  # one for all: each worker forked from here draws into its own copy
        except Exception:
            pass
        try:
            job = _typeset_until_job(conn, blank)
        except EOFError:
            return
        finally:
            gc.freeze()  # what it made stays: a collection of all of it would delay the workers
            gc.enable()
        if job is None:
            return
        results, out, fmt, kw = job
        try:
            pending = start_figures(results, out, fmt, prestarted=False, blank=blank, **kw)
            reply: Any = pending._pending.result()
        except Exception as exc:
            reply = exc
        _answer(conn, reply)
    except KeyboardInterrupt:  # Ctrl-C reaches the whole process group: the command reports it
        return


def _typeset_until_job(conn: Connection, blank: Any) -> Any:
    """Typeset ahead with the renderer of ``blank`` (:func:`gvc_pin.plots.typeset_ahead`: every
    worker forked afterwards inherits what it typeset) until the job comes, and return it. What
    the run's figures will show (:class:`Expected`), when it comes first, adds their legends to
    what is typeset. Raises EOFError when the command is gone."""
    expected: dict[str, Any] = {}
    while True:
        if blank is not None:
            try:
                from . import plots

                plots.typeset_ahead(blank, stop=conn.poll, **expected)
            except Exception:
                blank = None  # the workers typeset for themselves
        message = conn.recv()
        if not isinstance(message, Expected):
            return message
        expected = message._asdict()


def start_figures(
    results: Mapping[str, Any],
    out_dir: str | Path,
    fmt: str = "png",
    prestarted: bool = True,
    blank: Any = None,
    **kw: Any,
) -> PendingFigures:
    """Start :func:`gvc_pin.plots.save_figures` in worker processes, so the figures are drawn
    while the caller writes its other files, and on two cores in about half the time. The
    process of :func:`prestart`, when there is one (and ``prestarted``), draws them: it forks
    the workers from its warmed state. Otherwise this process forks them. A process that has
    imported matplotlib forks one worker per figure (the system balances them over the cores);
    one that has not forks one per core (each imports it). ``blank``, a figure of
    :func:`gvc_pin.plots.blank`, is drawn into by every worker that draws one figure (each
    inherits its own copy of it), else by the first figure only."""
    names = figure_names(results)
    out = Path(out_dir)
    order = [out / f"{name}.{fmt}" for name in names]
    if prestarted and _PRESTARTED:
        server = _PRESTARTED.pop()
        server.submit((dict(results), out, fmt, kw))
        return PendingFigures(server, order)
    workers = len(names) if "gvc_pin.plots" in sys.modules else usable_cores()
    one_each = can_fork() and workers >= len(names) > 1  # every figure in a forked worker of its own
    given = () if blank is None else (blank,)
    groups = [(results, out, fmt, name, kw, given if one_each or i == 0 else ()) for i, name in enumerate(names)]
    return PendingFigures(start_in_workers(_save_one, groups, workers), order)


def _save_one(
    results: Mapping[str, Any], out: Path, fmt: str, name: str, kw: dict, blanks: Sequence[Any]
) -> list[Path]:
    """One figure of :func:`start_figures`."""
    from . import plots

    return plots.save_figures(results, out, fmt, names=(name,), blanks=blanks, **kw)


__all__ = [
    "Expected",
    "FigureServer",
    "Pending",
    "PendingFigures",
    "can_fork",
    "discard",
    "expect",
    "prestart",
    "start_figures",
    "start_in_workers",
    "usable_cores",
]
