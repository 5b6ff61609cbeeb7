"""The C-level output of Pinocchio's parsers, captured: urdfdom (C++) prints its own ``Error: ...``
lines to file descriptor 2 whatever Python does with ``sys.stderr``; :func:`_captured_output`
catches them and :func:`_reason` puts the root cause into a one-line error instead."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator, Sequence


def _first_line(exc: Exception) -> str:
    """The gist of an exception's message in one line: Pinocchio's run to many lines, and its C++
    exceptions start with the source file (``From file: ...``), so their ``message:`` line (and
    the line after it, the loader's reason) is taken when there is one, else the first line."""
    lines = [x.strip() for x in str(exc).strip().splitlines() if x.strip()]
    if not lines:
        return type(exc).__name__
    for i, line in enumerate(lines):
        if line.startswith("message:"):
            gist = [line.removeprefix("message:").strip()]
            if i + 1 < len(lines) and not lines[i + 1].startswith("Hint"):
                gist.append(lines[i + 1])
            return ": ".join(x.rstrip(".") for x in gist if x)
    return lines[0]


@contextlib.contextmanager
def _captured_output() -> Iterator[list[str]]:
    """Send the C-level stdout and stderr (file descriptors 1 and 2) to a temporary file while
    the block runs, and put the lines written there into the list yielded (once the block ends).

    Pinocchio's URDF and SRDF parsers (urdfdom, C++) print their own ``Error: ...`` lines to fd 2
    whatever Python does with ``sys.stderr``; captured, they go into the one-line error instead.
    """
    lines: list[str] = []
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(AttributeError, OSError, ValueError):
            stream.flush()
    libc = _libc()
    saved: list[int] = []
    try:
        saved.extend(os.dup(fd) for fd in (1, 2))
    except OSError:  # stdout or stderr closed: nothing to protect
        for fd in saved:
            os.close(fd)
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield lines
        finally:
            if libc is not None:
                libc.fflush(None)  # C stdio buffers (std::cout is synced with them) go to the file, not the user
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            tmp.seek(0)
            lines.extend(x.strip() for x in tmp.read().decode("utf-8", "replace").splitlines() if x.strip())


def _libc():
    import ctypes

    try:
        return ctypes.CDLL(None)
    except OSError:  # pragma: no cover - no C library to flush (not on Linux or macOS)
        return None


def _reason(lines: Sequence[str], exc: Exception | None = None) -> str:
    """The cause of a Pinocchio failure: its first ``Error:`` line (urdfdom's root cause), else
    the exception's first line."""
    errors = [x.split(":", 1)[1].strip() for x in lines if x.startswith("Error:") and x.split(":", 1)[1].strip()]
    if errors:
        return errors[0]
    if exc is not None:
        return _first_line(exc)
    return lines[0] if lines else "no reason given"
