"""The CSV format of a result: a first comment line ``# gvc-pin result {json}`` (controller,
label, robot, joints, step, status, parameters, the recorded quantities' units and meanings), the
header, then one row per recorded step at full double precision (shortest repr)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

from . import Format, Table, register

CSV_MAGIC = "# gvc-pin result "


def write(path: str | Path, metadata: dict[str, Any], columns: dict[str, np.ndarray]) -> Path:
    """Write a result's table as CSV: the metadata line, the header, then the columns at full
    double precision (repr), one row per recorded step."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        fh.write(CSV_MAGIC + json.dumps(metadata, ensure_ascii=False) + "\n")
        fh.write(",".join(columns) + "\n")
        np.savetxt(fh, np.column_stack(list(columns.values())), delimiter=",", fmt="%s")  # shortest repr
    return path


def read(path: str | Path) -> Table:
    """(metadata, columns) of a result CSV, or ``ValueError`` naming the file."""
    path = Path(path)
    try:
        with path.open(encoding="utf-8") as fh:
            first = fh.readline()
            if not first.startswith(CSV_MAGIC):
                raise ValueError(f"{path}: not a gvc-pin result (its first line is not '{CSV_MAGIC.strip()} ...')")
            meta = json.loads(first[len(CSV_MAGIC) :])
            header = next(csv.reader([fh.readline()]))
            data = np.loadtxt(fh, delimiter=",", ndmin=2)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read it as a gvc-pin result ({exc})") from None
    if not isinstance(meta, dict) or data.shape[1:] != (len(header),):
        raise ValueError(f"{path}: the rows do not match the header; give a CSV written by gvc-sim")
    return meta, {name: data[:, i] for i, name in enumerate(header)}


FORMAT = register(Format("csv", (".csv",), write, read))

__all__ = ["CSV_MAGIC", "FORMAT", "read", "write"]
