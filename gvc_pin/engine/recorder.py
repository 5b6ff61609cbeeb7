"""The recorded rows of B runs (partial on failure) and the result of one run built from them."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from ..conditions import Conditions
from ..controllers import Controller, RunData
from ..plant import Plant
from ..result import SimulationDiverged, SimulationResult
from ..trajectories import sample


class RunArrays(NamedTuple):
    """The recorded rows of one run: θ, θ̇, τ applied, τ commanded (None without a torque limit), x."""

    Q: np.ndarray
    V: np.ndarray
    TAU: np.ndarray
    TAU_CMD: np.ndarray | None
    X: np.ndarray


class Recorder:
    """θ, θ̇, τ (applied and, with a torque limit, commanded) and the controller state x of B runs at
    the recorded steps ``rows``: arrays [m, B, ·]; ``filled[i]`` rows of run i are written."""

    def __init__(self, rows: np.ndarray, B: int, nq: int, nv: int, nx: int, limited: bool):
        m = len(rows)
        self.rows, self.count = rows, 0
        self.Q, self.V, self.TAU = np.empty((m, B, nq)), np.empty((m, B, nv)), np.empty((m, B, nv))
        self.TAU_CMD = np.empty((m, B, nv)) if limited else self.TAU
        self.X = np.empty((m, B, nx))
        self.filled = np.zeros(B, dtype=int)

    def record(self, k: int, live, q, v, x, cmd, tau) -> None:
        """Step k's row of the live runs (``live``: their indices, or 0 for a single run)."""
        i = self.count
        if i < len(self.rows) and self.rows[i] == k:
            self.Q[i, live], self.V[i, live], self.TAU[i, live] = q, v, tau
            if self.TAU_CMD is not self.TAU:
                self.TAU_CMD[i, live] = cmd
            if self.X.shape[2]:
                self.X[i, live] = x
            self.filled[live] = i + 1
            self.count = i + 1

    def unrecord(self, i: int, k: int) -> None:
        """Run i failed at the first stage of step k: that step's row is not its."""
        if self.count and self.rows[self.count - 1] == k:
            self.filled[i] = self.count - 1

    def run(self, i: int, limited: bool) -> RunArrays:
        """The filled rows of run i, each contiguous (``limited``: whether it had a torque limit)."""
        m = int(self.filled[i])
        Q, V, TAU, TAU_CMD, X = (
            np.ascontiguousarray(a[:m, i]) for a in (self.Q, self.V, self.TAU, self.TAU_CMD, self.X)
        )
        return RunArrays(Q, V, TAU, TAU_CMD if limited else None, X)


def velocity_names(model: pin.Model) -> list[str]:
    """One name per velocity coordinate: the joint's, with ``[i]`` for multi-dof joints."""
    out = []
    for j in range(1, model.njoints):
        n = model.nvs[j]
        out += [model.names[j]] if n == 1 else [f"{model.names[j]}[{i}]" for i in range(n)]
    return out


def _trajectory(controller: Controller) -> dict:
    spec = getattr(controller.trajectory, "spec", None)
    return dict(spec()) if callable(spec) else {"kind": type(controller.trajectory).__name__}


def _derived(model: pin.Model, controller: Controller, t: np.ndarray, Q: np.ndarray, V: np.ndarray) -> dict:
    """What the rows give: θ_d, θ̇_d, θ̃ = θ_d ⊖ θ, ‖θ̃‖, ‖θ̃̇‖ and the kinetic energy."""
    q_des, v_des, _ = sample(controller.trajectory, t)
    if model.nq == model.nv:
        e = q_des - Q
    else:
        e = np.array([pin.difference(model, a, b) for a, b in zip(Q, q_des, strict=True)]).reshape(len(Q), model.nv)
    data = model.createData()
    ke = np.array([pin.computeKineticEnergy(model, data, a, b) for a, b in zip(Q, V, strict=True)])
    return {
        "q_des": q_des,
        "v_des": v_des,
        "e": e,
        "e_norm": np.linalg.norm(e, axis=1),
        "ev_norm": np.linalg.norm(v_des - V, axis=1),
        "kinetic_energy": ke.reshape(len(Q)),
    }


def build_result(
    plant: Plant,
    controller: Controller,
    t_grid: np.ndarray,
    rows: np.ndarray,
    arrays: RunArrays,
    conditions: Conditions,
    start: tuple[np.ndarray, np.ndarray],
    wall_time: float,
    failure: SimulationDiverged | None,
    diagnostics: bool = True,
) -> SimulationResult:
    """The :class:`SimulationResult` of one run from its recorded ``arrays`` (the filled rows of
    ``rows``, indices into ``t_grid``) with everything derived from them, the controller's
    recorded quantities (unless ``diagnostics`` is false: a study needs only the metrics) and
    parameters; ``conditions`` (the control rate resolved) and ``start`` = (q0, v0) describe the run."""
    ctrl, model, m = controller, plant.model, len(arrays.Q)
    t = t_grid[rows[:m]]
    params = {**ctrl.params(), "conditions": list(plant.description)}
    if conditions.torque_limit is not None:
        params["torque_limit"] = conditions.torque_limit.tolist()
    return SimulationResult(
        controller=ctrl.name,
        t=t,
        q=arrays.Q,
        v=arrays.V,
        tau=arrays.TAU,
        tau_cmd=arrays.TAU_CMD,
        **_derived(model, ctrl, t, arrays.Q, arrays.V),
        recorded=ctrl.record(RunData(t, arrays.Q, arrays.V, arrays.X, model)) if m and diagnostics else {},
        label=getattr(ctrl, "label", None) or ctrl.name,
        joint_names=tuple(velocity_names(model)),
        params=params,
        dt=float(t_grid[1] - t_grid[0]) if len(t_grid) > 1 else 0.0,
        sampled=conditions.control_every == 1,
        record_every=int(rows[1] - rows[0]) if len(rows) > 1 else 1,
        status="ok" if failure is None else "diverged",
        message="" if failure is None else str(failure),
        wall_time=wall_time,
        conditions=conditions,
        q0=start[0].copy(),
        v0=start[1].copy(),
        trajectory=_trajectory(ctrl),
    )


__all__ = ["Recorder", "RunArrays", "build_result", "velocity_names"]
