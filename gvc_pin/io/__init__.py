"""Writing and reading results: one interface, one module per format.

A format is a :class:`Format` (its name, its file extensions, ``write(result, path, **options)
-> Path`` and ``read(path, **options) -> SimulationResult``) registered by name with
:func:`register`; :func:`write` and :func:`read` pick it by name or by the file's extension.
CSV (:mod:`gvc_pin.io.csv`) is built in; a new format (NPZ, HDF5) is one module that calls
:func:`register`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..result import SimulationResult


@dataclass(frozen=True)
class Format:
    """A file format of results: its writer and reader."""

    name: str
    extensions: tuple[str, ...]
    write: Callable[..., Path]
    read: Callable[..., SimulationResult]


FORMATS: dict[str, Format] = {}
"""The registered formats by name."""


def register(fmt: Format) -> Format:
    """Add a format to the registry (a later one of the same name replaces it)."""
    FORMATS[fmt.name] = fmt
    return fmt


def format_of(path: str | Path, name: str | None = None) -> Format:
    """The format ``name``, or the one whose extension ``path`` has; ``ValueError`` naming the choices."""
    if name is None:
        suffix = Path(path).suffix.lower()
        found = [f for f in FORMATS.values() if suffix in f.extensions]
        if not found:
            raise ValueError(f"{path}: no result format for {suffix or 'no extension'}; give one of {_known()}")
        return found[0]
    if name not in FORMATS:
        raise ValueError(f"unknown result format {name!r}; choose one of {', '.join(FORMATS)}")
    return FORMATS[name]


def _known() -> str:
    return ", ".join(ext for f in FORMATS.values() for ext in f.extensions)


def write(result: SimulationResult, path: str | Path, format: str | None = None, **options: Any) -> Path:
    """Write ``result`` to ``path`` in ``format`` (default: by the extension); returns the path."""
    return format_of(path, format).write(result, Path(path), **options)


def read(path: str | Path, format: str | None = None, **options: Any) -> SimulationResult:
    """Read a result from ``path`` in ``format`` (default: by the extension)."""
    return format_of(path, format).read(Path(path), **options)


from . import csv as _csv  # noqa: E402  (the built-in format registers itself)

__all__ = ["FORMATS", "Format", "format_of", "read", "register", "write"]
del _csv
