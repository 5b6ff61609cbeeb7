"""A study's directory: the study it belongs to, one Parquet part per finished chunk, the table.

```
DIR/study.json          the study file's table (a rerun must match it), the number of runs, the
                        resolved controllers and the versions that ran them
DIR/.lock               held (flock) by the gvc-study writing DIR; the kernel frees it when it dies
DIR/parts/*.parquet     the rows of each finished chunk, written as it arrives (atomic rename)
DIR/runs.parquet        the table, one row per (run, controller), sorted by run id
DIR/runs.csv            the same as CSV
DIR/runs/RUN/*.csv      per-run result files (only with --keep-runs)
```

Every file is written whole beside its place and renamed into it, so a process killed at any
moment leaves each file as it was or as it is meant to be, never half written. pandas and pyarrow
are imported where a table is read or written: a worker process, which only runs chunks, starts
without them.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..metrics import METRICS
from .spec import Study, StudyError

if TYPE_CHECKING:
    import pandas as pd

STUDY = "study.json"
PARTS = "parts"
TABLE = "runs"
LOCK = ".lock"
ROW_COLUMNS = ("controller", "status", "message", "diverged_t", "diverged_joint")
WINDOW = 10_000
"""Runs are handed out, and the table written, this many run ids at a time (memory stays flat)."""


def atomic_write(path: Path, write) -> Path:
    """``write(tmp)`` to a file beside ``path``, then rename it into place (the old file, if any,
    stays whole until then); the partial file is removed if writing fails."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def _remove_leftovers(out: Path) -> None:
    """The partial files of a process killed while writing (under the lock: none is in use)."""
    for folder in (out, out / PARTS):
        for tmp in folder.glob(".*.tmp") if folder.is_dir() else ():
            tmp.unlink(missing_ok=True)


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold ``out``'s lock while the block runs; StudyError at once when another process holds
    it. The lock is an flock on DIR/.lock: the kernel releases it when its holder dies, however."""
    try:
        import fcntl
    except ModuleNotFoundError:  # not POSIX: no lock
        yield
        return
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "another process"
            raise StudyError(
                f"{out} is in use by another gvc-study (pid {holder}); wait for it to end, or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        _remove_leftovers(out)
        yield
    finally:
        os.close(fd)  # releases the lock


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: d}


def difference(old: dict[str, Any], new: dict[str, Any]) -> list[str]:
    """The keys of two study tables that differ, as ``section.key`` with both values."""
    a, b = _flatten(old), _flatten(new)
    out = []
    for key in sorted(set(a) | set(b)):
        if key not in a:
            out.append(f"{key} = {b[key]!r} is new")
        elif key not in b:
            out.append(f"{key} (was {a[key]!r}) is gone")
        elif a[key] != b[key] and not (isinstance(a[key], float) and math.isnan(a[key])):
            out.append(f"{key} is {b[key]!r}, was {a[key]!r}")
    return out


def open_dir(out: Path, study: Study, restart: bool = False, resolved: dict[str, Any] | None = None) -> None:
    """Make ``out`` the directory of ``study``: refuse one made for another study (naming the
    difference) unless ``restart``, which empties it first. ``resolved`` (what the study's
    values resolved to: controllers, versions of gvc-pin and its plug-ins) is recorded, and a
    directory whose runs resolved otherwise is refused, naming the difference."""
    record = out / STUDY
    if restart and out.exists():
        for name in (PARTS, "runs", "figures"):
            shutil.rmtree(out / name, ignore_errors=True)
        for name in (STUDY, f"{TABLE}.parquet", f"{TABLE}.csv", "report.html"):
            (out / name).unlink(missing_ok=True)
    if record.is_file():
        try:
            old = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as exc:
            raise StudyError(f"{record}: unreadable ({exc}); rerun with --restart to start over") from None
        if not isinstance(old, dict) or not isinstance(old.get("study", {}), dict):
            raise StudyError(f"{record}: not a gvc-study record; rerun with --restart to start over")
        changes = difference(old.get("study", {}), study.table)
        if changes:
            more = f" (and {len(changes) - 1} more)" if len(changes) > 1 else ""
            raise StudyError(
                f"{out} holds another study: {changes[0]}{more}; rerun with --restart to start over, "
                "or choose another --out"
            )
        recorded = old.get("resolved")
        if resolved is not None and isinstance(recorded, dict):
            changes = [c.replace(" is new", " is new here") for c in difference(recorded, resolved)]
            if changes:
                more = f" (and {len(changes) - 1} more)" if len(changes) > 1 else ""
                raise StudyError(
                    f"{out}: its runs resolved otherwise: {changes[0]}{more}; the table would mix them, so "
                    "rerun with --restart to start over, or restore what ran them"
                )
        return
    (out / PARTS).mkdir(parents=True, exist_ok=True)
    doc = {"study": study.table, "file": str(study.path), "runs": len(study.points), "axes": list(study.axes)}
    if resolved is not None:
        doc["resolved"] = resolved
    text = json.dumps(doc, indent=2, ensure_ascii=False) + "\n"
    atomic_write(record, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_part(out: Path, rows: list[dict[str, Any]]) -> Path:
    """Write the rows of one finished chunk as a new part file (written whole, then renamed). A
    full disk or another write error is a StudyError saying that the parts written stay valid."""
    import pandas as pd

    parts = out / PARTS
    first = min(r["run"] for r in rows)
    path = parts / f"part-{first:09d}-{uuid.uuid4().hex[:8]}.parquet"
    try:
        parts.mkdir(parents=True, exist_ok=True)
        return atomic_write(path, lambda tmp: pd.DataFrame(rows).to_parquet(tmp, index=False))
    except OSError as exc:
        written = len(part_files(out))
        raise StudyError(
            f"cannot write the rows of runs from {first} to {parts} ({exc.strerror or exc}); the {written} parts "
            "written are intact: free space (or fix the directory) and rerun the same command to finish"
        ) from None


def part_files(out: Path) -> list[Path]:
    return sorted((out / PARTS).glob("part-*.parquet"))


def _runs_of(path: Path) -> np.ndarray:
    import pyarrow.parquet as pq

    return pq.read_table(path, columns=["run"]).column("run").to_numpy().astype(np.int64)


def read_parts(out: Path) -> pd.DataFrame:
    """Every row written so far (a run written twice counts once); for a small study, or a test."""
    import pandas as pd

    files = part_files(out)
    if not files:
        return pd.DataFrame(columns=["run", *ROW_COLUMNS])
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    return df.drop_duplicates(subset=["run", "controller"], keep="first")


def done_mask(out: Path, n: int) -> np.ndarray:
    """``done[i]``: run i has rows in the parts (one byte per run: memory flat in the rows)."""
    done = np.zeros(n, dtype=bool)
    for f in part_files(out):
        runs = _runs_of(f)
        done[runs[(runs >= 0) & (runs < n)]] = True
    return done


def done_runs(out: Path) -> set[int]:
    """The run ids that have rows in the parts."""
    files = part_files(out)
    return set(np.concatenate([_runs_of(f) for f in files]).tolist()) if files else set()


def metric_columns(columns: list[str]) -> list[str]:
    """The metric columns among ``columns`` in :data:`gvc_pin.metrics.METRICS` order (per-joint
    ones as NAME_1 .. NAME_n)."""
    out = []
    for name in METRICS:
        if name in columns:
            out.append(name)
        else:
            out += sorted(
                (c for c in columns if c.startswith(f"{name}_") and c[len(name) + 1 :].isdigit()),
                key=lambda c: int(c.rsplit("_", 1)[1]),
            )
    return out


def tidy(df: pd.DataFrame, study: Study, metric_cols: list[str] | None = None) -> pd.DataFrame:
    """The table in its fixed layout: run, the varied parameters, seed, controller, status,
    message, divergence time and joint, then the metrics in :data:`gvc_pin.metrics.METRICS`
    order (``metric_cols``, default those of ``df``); rows by run id, controllers in run order.
    Each column has one type whatever rows it holds (a study's axis its values' type), so the
    table can be written a window of runs at a time."""
    import pandas as pd

    metric_cols = metric_columns(list(df.columns)) if metric_cols is None else metric_cols
    axes = [a for a in study.axes if a not in ROW_COLUMNS]  # a varied controller is the row's own column
    columns = ["run", *axes, "seed", *ROW_COLUMNS, *metric_cols]
    df = df.copy()
    for c in columns:
        if c not in df.columns:
            df[c] = pd.NA
    df["order"] = df.groupby("run").cumcount()  # controllers in the order they ran
    df = df.sort_values(["run", "order"], kind="stable")[columns].reset_index(drop=True)
    df["run"] = df["run"].astype("int64")
    df["seed"] = df["seed"].astype("Int64")
    for c in ("message", "diverged_joint", "controller", "status"):
        df[c] = df[c].fillna("").astype(str)
    for c in ["diverged_t", *metric_cols]:
        df[c] = df[c].astype("float64")
    kinds = {"text": str, "bool": "bool", "int": "int64", "float": "float64"}
    for axis in axes:
        df[axis] = df[axis].astype(kinds[study.points.column_type(axis)])
    return df


def write_table(out: Path, study: Study) -> dict[str, int]:
    """Write DIR/runs.parquet and DIR/runs.csv from the parts, :data:`WINDOW` runs at a time (the
    table is never whole in memory); the number of rows of each status."""
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = part_files(out)
    spans = []
    columns: dict[str, None] = {}
    for f in files:
        runs = _runs_of(f)
        spans.append((f, int(runs.min()) // WINDOW, int(runs.max()) // WINDOW))
        columns.update(dict.fromkeys(pq.read_schema(f).names))
    metric_cols = metric_columns(list(columns))
    counts: dict[str, int] = {}
    parquet, csv = out / f"{TABLE}.parquet", out / f"{TABLE}.csv"

    def windows() -> Iterator[pd.DataFrame]:
        for w in range(math.ceil(len(study.points) / WINDOW)):
            mine = [f for f, a, b in spans if a <= w <= b]
            df = pd.concat([pd.read_parquet(f) for f in mine], ignore_index=True) if mine else pd.DataFrame()
            if not df.empty:
                df = df[(df["run"] // WINDOW) == w].drop_duplicates(subset=["run", "controller"], keep="first")
            yield tidy(df if not df.empty else pd.DataFrame(columns=["run"]), study, metric_cols)

    def write(tmp_parquet: Path) -> None:
        writer = None
        with open(tmp_csv, "w", newline="", encoding="utf-8") as fh:
            for k, df in enumerate(windows()):
                table = pa.Table.from_pandas(df, preserve_index=False, schema=None if writer is None else writer.schema)
                if writer is None:
                    writer = pq.ParquetWriter(tmp_parquet, table.schema)
                writer.write_table(table)
                df.to_csv(fh, index=False, header=k == 0)
                for status, count in df["status"].value_counts().items():
                    counts[status] = counts.get(status, 0) + int(count)
        if writer is not None:
            writer.close()

    tmp_csv = csv.with_name(f".{csv.name}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        atomic_write(parquet, write)
        os.replace(tmp_csv, csv)
    finally:
        tmp_csv.unlink(missing_ok=True)
    return counts


def load(out: str | Path) -> pd.DataFrame:
    """The table of a finished study directory (``DIR/runs.parquet``) as a DataFrame."""
    import pandas as pd

    path = Path(out) / f"{TABLE}.parquet"
    if not path.is_file():
        raise ValueError(f"{out}: no {TABLE}.parquet; give a directory written by gvc-study --out")
    return pd.read_parquet(path)


__all__ = [
    "WINDOW",
    "atomic_write",
    "difference",
    "done_mask",
    "done_runs",
    "load",
    "locked",
    "metric_columns",
    "open_dir",
    "part_files",
    "read_parts",
    "tidy",
    "write_part",
    "write_table",
]
