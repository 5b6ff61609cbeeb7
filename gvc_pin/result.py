"""The result of one closed-loop run: a small immutable type, apart from the loop that fills it.

A :class:`SimulationResult` holds every recorded array (one row per recorded step), the
controller's own recorded quantities (``recorded``, each a :class:`~gvc_pin.controllers.Recorded`
with name, unit and meaning), and what describes the run: the step, the conditions the controller
met (noise, seed, torque limit, control rate), the start state and the trajectory. It is strict:
an unknown attribute raises ``AttributeError``; the recorded quantities code reads are
properties of known names (``u``, ``N``, ...: ``None`` when the controller does not record them),
the others are in ``recorded``. Files are written and read by :mod:`gvc_pin.io`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from . import io
from .controllers import Recorded

if TYPE_CHECKING:
    from .conditions import Conditions


class SimulationDiverged(RuntimeError):
    """The closed loop blew up: the message names the time and the joint; ``result`` is the
    partial run up to the failure."""

    def __init__(self, t: float, joint: str, reason: str, result: SimulationResult | None = None):
        self.t, self.joint, self.reason, self.result = t, joint, reason, result
        super().__init__(
            f"simulation diverged at t = {t:.4g} s in joint {joint!r}: {reason}; "
            "lower --dt or the gains, or check the robot's inertias"
        )


ARRAYS = ("t", "q", "v", "q_des", "v_des", "tau", "tau_cmd", "e", "e_norm", "ev_norm", "kinetic_energy")
"""The arrays every result has, one row per recorded step."""


def _recorded(name: str):
    """A property answering the recorded quantity ``name`` (its values), None when not recorded."""

    def get(self: SimulationResult) -> np.ndarray | None:
        rec = self.recorded.get(name)
        return None if rec is None else rec.values

    return property(get, doc=f"The recorded quantity {name!r} (``recorded[{name!r}].values``), None if not recorded.")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run, every array with one row per recorded step from t = 0.

    ``e`` is θ̃ = θ_d ⊖ θ; ``tau`` the torque the actuators applied at the start of each step and
    ``tau_cmd`` the one the controller commanded (the same array without torque limits).
    ``recorded`` holds the controller's own quantities (u, N, ... for GVC), each a
    :class:`~gvc_pin.controllers.Recorded` with name, unit and meaning; the known ones are also
    properties (``result.u``, ``None`` when the controller does not record it). ``status`` is
    ``"ok"`` or ``"diverged"`` (then the arrays end at the failure and ``message`` says where).
    Arrays are read-only. Rows are every ``record_every``-th RK4 step of ``dt`` (and the last).
    ``x`` and ``x_des`` are the world positions of ``frame`` at θ and θ_d (m; see
    :mod:`gvc_pin.taskspace`), ``None`` until a run attaches them. ``conditions`` (sensor noise
    and its seed, torque limit, control rate as ``control_every``), ``q0``, ``v0`` and
    ``trajectory`` (its table, ``spec()``) say how the run was made (``None`` for a result read
    back from a file that does not record them).
    """

    controller: str
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    tau: np.ndarray
    e: np.ndarray
    e_norm: np.ndarray
    ev_norm: np.ndarray
    kinetic_energy: np.ndarray
    tau_cmd: np.ndarray | None = None
    recorded: Mapping[str, Recorded] = field(default_factory=dict)
    label: str = ""
    robot: str = ""
    joint_names: tuple[str, ...] = ()
    params: Mapping[str, Any] = field(default_factory=dict)
    dt: float = 0.0
    sampled: bool = False
    record_every: int = 1
    status: str = "ok"
    message: str = ""
    wall_time: float = field(default=0.0, compare=False)
    x: np.ndarray | None = None
    x_des: np.ndarray | None = None
    frame: str = ""
    conditions: Conditions | None = None
    q0: np.ndarray | None = None
    v0: np.ndarray | None = None
    trajectory: Mapping[str, Any] | None = None

    u = _recorded("u")
    N = _recorded("N")
    nu = _recorded("nu")
    yinv_norm = _recorded("yinv_norm")
    quasi_kinetic_energy = _recorded("quasi_kinetic_energy")
    nu_kinetic_energy = _recorded("nu_kinetic_energy")
    C_u = _recorded("C_u")
    a_hat = _recorded("a_hat")
    param_error = _recorded("param_error")

    def __post_init__(self) -> None:
        if self.tau_cmd is None:
            object.__setattr__(self, "tau_cmd", self.tau)
        if not self.label:
            object.__setattr__(self, "label", self.controller)
        for name in ARRAYS:
            getattr(self, name).flags.writeable = False
        for r in self.recorded.values():
            r.values.flags.writeable = False
        for name in ("x", "x_des", "q0", "v0"):
            if getattr(self, name) is not None:
                getattr(self, name).flags.writeable = False

    @property
    def success(self) -> bool:
        return self.status == "ok"

    @property
    def limited(self) -> bool:
        """Whether the applied torque differs from the commanded one (a torque limit was reached)."""
        return self.tau_cmd is not self.tau and not np.array_equal(np.asarray(self.tau_cmd), self.tau)

    def index(self, t: float) -> int:
        """Row of the recorded step nearest to time t."""
        return int(np.argmin(np.abs(self.t - t)))

    def columns(self, task_space: bool = True) -> dict[str, np.ndarray]:
        """The table of the result, name -> 1-D array: the states, references and torques per
        joint, the task-space positions ``x_k``, ``x_des_k`` (when attached and ``task_space``),
        the norms and energy, then each recorded per-step scalar or vector (matrices are left out)."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        blocks = ["q", "v", "q_des", "v_des", "tau"] + (["tau_cmd"] if self.limited else [])
        if task_space and self.x is not None:
            blocks += ["x", "x_des"]
        if self.q.shape[1] != self.e.shape[1]:  # θ̃ = θ_d ⊖ θ is not θ_d − θ on non-Euclidean joints: write it
            blocks.append("e")
        for name in blocks:
            arr = getattr(self, name)
            cols.update({f"{name}_{k + 1}": arr[:, k] for k in range(arr.shape[1])})
        cols.update(e_norm=self.e_norm, ev_norm=self.ev_norm, kinetic_energy=self.kinetic_energy)
        for name, rec in self.recorded.items():
            if rec.values.ndim == 1:
                cols[name] = rec.values
            elif rec.values.ndim == 2:
                cols.update({f"{name}_{k + 1}": rec.values[:, k] for k in range(rec.values.shape[1])})
        return cols

    def metadata(self, task_space: bool = True) -> dict[str, Any]:
        """What a file records besides the columns (``frame`` with task space)."""
        recorded = {n: {"unit": x.unit, "meaning": x.meaning} for n, x in self.recorded.items() if x.values.ndim <= 2}
        frame = {"frame": self.frame} if task_space and self.x is not None else {}
        return {
            "controller": self.controller,
            "label": self.label,
            "robot": self.robot,
            "joint_names": list(self.joint_names),
            "dt": self.dt,
            "sampled": self.sampled,
            "record_every": self.record_every,
            "status": self.status,
            "message": self.message,
            "params": dict(self.params),
            "recorded": recorded,
            **frame,
        }

    def write(self, path: str | Path, format: str | None = None, task_space: bool = False) -> Path:
        """Write the result in ``format`` (default: by the extension; :mod:`gvc_pin.io`): its
        :meth:`metadata` and :meth:`columns` (with ``task_space``, also the frame's positions
        ``x_k``, ``x_des_k`` and its name)."""
        return io.write(path, self.metadata(task_space), self.columns(task_space), format)

    def to_csv(self, path: str | Path, task_space: bool = False) -> Path:
        """Write the result as CSV (:mod:`gvc_pin.io.csv`)."""
        return self.write(path, "csv", task_space)

    @classmethod
    def read(cls, path: str | Path, model: pin.Model | None = None, format: str | None = None) -> SimulationResult:
        """Read a file written by :meth:`write` back into a result (controller, label, recorded
        quantities and their units from the file itself).

        θ̃ is read from the file when it holds it (non-Euclidean joints: ``e_k``), else rebuilt as
        θ_d − θ, or with ``pin.difference`` when ``model`` is given. Raises ``ValueError`` naming
        the file when it is not such a file.
        """
        meta, col = io.read(path, format)
        try:
            return cls._from_table(meta, col, model)
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValueError(f"{path}: lacks a column or field of a gvc-pin result ({exc})") from None

    @classmethod
    def _from_table(cls, meta: dict[str, Any], col: dict[str, np.ndarray], model: pin.Model | None):
        """The result of a table's metadata and columns."""

        def block(prefix: str) -> Any:  # the columns prefix_1, prefix_2, ... as one array (None: none)
            names = [h for h in col if h.startswith(prefix + "_") and h[len(prefix) + 1 :].isdigit()]
            return np.column_stack([col[h] for h in names]) if names else None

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
        return cls(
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

    def to_pandas(self):
        """The CSV columns as a pandas DataFrame indexed by t."""
        import pandas as pd

        return pd.DataFrame(self.columns()).set_index("t")


def read_csv(path: str | Path, model: pin.Model | None = None) -> SimulationResult:
    """Read a result CSV written by gvc-sim (:meth:`SimulationResult.read`)."""
    return SimulationResult.read(path, model, "csv")


__all__ = ["ARRAYS", "SimulationDiverged", "SimulationResult", "read_csv"]
