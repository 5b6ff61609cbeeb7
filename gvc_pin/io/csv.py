"""The CSV format of a result: a first comment line ``# gvc-pin result {json}`` (controller,
label, robot, joints, step, status, parameters, the recorded quantities' units and meanings), the
header, then one row per recorded step at full double precision (shortest repr)."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers import Recorded
from ..result import SimulationResult
from . import Format, register

CSV_MAGIC = "# gvc-pin result "


def columns(result: SimulationResult, task_space: bool = True) -> dict[str, np.ndarray]:
    """The CSV columns, name -> 1-D array: the states, references and torques per joint, the
    task-space positions ``x_k``, ``x_des_k`` (when attached and ``task_space``), the norms and
    energy, then each recorded per-step scalar or vector (matrices are left out)."""
    r = result
    cols: dict[str, np.ndarray] = {"t": r.t}
    blocks = ["q", "v", "q_des", "v_des", "tau"] + (["tau_cmd"] if r.limited else [])
    if task_space and r.x is not None:
        blocks += ["x", "x_des"]
    if r.q.shape[1] != r.e.shape[1]:  # θ̃ = θ_d ⊖ θ is not θ_d − θ on non-Euclidean joints: write it
        blocks.append("e")
    for name in blocks:
        arr = getattr(r, name)
        cols.update({f"{name}_{k + 1}": arr[:, k] for k in range(arr.shape[1])})
    cols.update(e_norm=r.e_norm, ev_norm=r.ev_norm, kinetic_energy=r.kinetic_energy)
    for name, rec in r.recorded.items():
        if rec.values.ndim == 1:
            cols[name] = rec.values
        elif rec.values.ndim == 2:
            cols.update({f"{name}_{k + 1}": rec.values[:, k] for k in range(rec.values.shape[1])})
    return cols


def metadata(result: SimulationResult, task_space: bool = True) -> dict[str, Any]:
    """What the CSV's first line records besides the columns (``frame`` with task space)."""
    r = result
    recorded = {n: {"unit": x.unit, "meaning": x.meaning} for n, x in r.recorded.items() if x.values.ndim <= 2}
    frame = {"frame": r.frame} if task_space and r.x is not None else {}
    return {
        "controller": r.controller,
        "label": r.label,
        "robot": r.robot,
        "joint_names": list(r.joint_names),
        "dt": r.dt,
        "sampled": r.sampled,
        "record_every": r.record_every,
        "status": r.status,
        "message": r.message,
        "params": dict(r.params),
        "recorded": recorded,
        **frame,
    }


def write(result: SimulationResult, path: str | Path, task_space: bool = False) -> Path:
    """Write the result as CSV: the metadata line, the header, then :func:`columns` at full
    double precision (repr), one row per recorded step (with ``task_space``, also the frame's
    positions ``x_k``, ``x_des_k`` and its name)."""
    path = Path(path)
    cols = columns(result, task_space)
    with path.open("w", newline="") as fh:
        fh.write(CSV_MAGIC + json.dumps(metadata(result, task_space), ensure_ascii=False) + "\n")
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, np.column_stack(list(cols.values())), delimiter=",", fmt="%s")  # shortest repr
    return path


def _load(path: Path) -> tuple[dict[str, Any], list[str], np.ndarray]:
    """(metadata, header, rows) of a result CSV, or ``ValueError`` naming the file."""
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
    return meta, header, data


def read(path: str | Path, model: pin.Model | None = None) -> SimulationResult:
    """Read a CSV written by :func:`write` back into a result (controller, label, recorded
    quantities and their units from the file itself).

    θ̃ is read from the file when it holds it (non-Euclidean joints: ``e_k``), else rebuilt as
    θ_d − θ, or with ``pin.difference`` when ``model`` is given. Raises ``ValueError`` naming
    the file when it is not such a CSV.
    """
    path = Path(path)
    meta, header, data = _load(path)
    col = {name: data[:, i] for i, name in enumerate(header)}

    def block(prefix: str) -> np.ndarray:
        names = [h for h in header if h.startswith(prefix + "_") and h[len(prefix) + 1 :].isdigit()]
        return np.column_stack([col[h] for h in names]) if names else None  # type: ignore[return-value]

    try:
        return _result(meta, col, block, model)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{path}: lacks a column or field of a gvc-pin result ({exc})") from None


def _result(meta: dict[str, Any], col: dict[str, np.ndarray], block, model: pin.Model | None) -> SimulationResult:
    """The result of a CSV's metadata and columns (``block(prefix)``: the columns prefix_1, ...)."""
    q, q_des, e = block("q"), block("q_des"), block("e")
    if e is None:  # Euclidean joints: θ̃ = θ_d − θ exactly
        e = (
            q_des - q
            if model is None
            else np.array([pin.difference(model, a, b) for a, b in zip(q, q_des, strict=True)])
        )
    recorded = {}
    for name, info in (meta.get("recorded") or {}).items():
        values = col.get(name)
        values = block(name) if values is None else values
        if values is not None:
            recorded[name] = Recorded(name, str(info.get("unit", "")), str(info.get("meaning", "")), values)
    blocks = {name: block(name) for name in ("v", "v_des", "tau", "tau_cmd", "x", "x_des")}
    return SimulationResult(
        controller=str(meta["controller"]),
        t=col["t"],
        q=q,
        q_des=q_des,
        e=e,
        e_norm=col["e_norm"],
        ev_norm=col["ev_norm"],
        kinetic_energy=col["kinetic_energy"],
        recorded=recorded,
        params=dict(meta.get("params") or {}),
        joint_names=tuple(meta.get("joint_names") or ()),
        dt=float(meta.get("dt") or 0.0),
        sampled=bool(meta.get("sampled", False)),
        record_every=int(meta.get("record_every") or 1),
        status=str(meta.get("status") or "ok"),
        label=str(meta.get("label") or ""),
        robot=str(meta.get("robot") or ""),
        message=str(meta.get("message") or ""),
        frame=str(meta.get("frame") or ""),
        **blocks,
    )


FORMAT = register(Format("csv", (".csv",), write, read))

__all__ = ["CSV_MAGIC", "FORMAT", "columns", "metadata", "read", "write"]
