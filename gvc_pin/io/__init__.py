"""Writing and reading results' tables: one interface, one module per format.

A result is written as a table: its metadata (a JSON-able dict: controller, robot, joints, step,
parameters, the recorded quantities' units, ...) and its columns (name -> 1-D array), as
:meth:`gvc_pin.result.SimulationResult.metadata` and ``.columns`` give them and
:meth:`~gvc_pin.result.SimulationResult.read` builds a result back from them. A format is a
:class:`Format` (its name, its file extensions, ``write(path, metadata, columns) -> Path`` and
``read(path) -> (metadata, columns)``) registered by name with :func:`register`; :func:`write`
and :func:`read` pick it by name or by the file's extension. CSV (:mod:`gvc_pin.io.csv`) is built
in; a new format (NPZ, HDF5) is one module that calls :func:`register`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

Table = tuple[dict[str, Any], dict[str, np.ndarray]]
"""(metadata, columns) of a result."""


@dataclass(frozen=True)
class Format:
    """A file format of results' tables: its writer and reader."""

    name: str
    extensions: tuple[str, ...]
    write: Callable[[Path, dict[str, Any], dict[str, np.ndarray]], Path]
    read: Callable[[Path], Table]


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


def write(
    path: str | Path, metadata: dict[str, Any], columns: dict[str, np.ndarray], format: str | None = None
) -> Path:
    """Write a result's table to ``path`` in ``format`` (default: by the extension); returns the path."""
    return format_of(path, format).write(Path(path), metadata, columns)


def read(path: str | Path, format: str | None = None) -> Table:
    """A result's table (metadata, columns) read from ``path`` in ``format`` (default: by the extension)."""
    return format_of(path, format).read(Path(path))


from . import csv as _csv  # noqa: E402  (the built-in format registers itself)

__all__ = ["FORMATS", "Format", "Table", "format_of", "read", "register", "write"]
del _csv
