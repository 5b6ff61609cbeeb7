"""Closed-loop simulation: Pinocchio ABA forward dynamics integrated by fixed-step RK4.

:func:`simulate` is the one solver interface (in the spirit of ``scipy.integrate.solve_ivp``);
it returns a :class:`SimulationResult` holding every recorded quantity at every step.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from .dynamics import joint_torque
from .robot import joint_of_velocity
from .trajectory import Trajectory, sample


class Controller(Protocol):
    """What the simulator needs of a controller (both :mod:`gvc_pin.controllers` classes)."""

    name: str
    trajectory: Trajectory

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray: ...

    def diagnostics(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]: ...


class SimulationDiverged(RuntimeError):
    """The closed loop blew up: the message names the time and the joint."""

    def __init__(self, t: float, joint: str, reason: str):
        self.t, self.joint, self.reason = t, joint, reason
        super().__init__(
            f"simulation diverged at t = {t:.4g} s in joint {joint!r}: {reason}; "
            "lower --dt or the gains, or check the robot's inertias"
        )


@dataclass(frozen=True)
class SimulationResult:
    """One closed-loop run, every array with one row per step from t = 0 (len(t) rows).

    ``e`` is θ̃ = θ_d ⊖ θ; ``tau`` the torque applied at the start of each step. For the GVC
    controller ``u`` (quasi-velocities, eq. 3), ``N`` (diagonal of N, eq. 4), ``yinv_norm``
    (‖Υ⁻¹‖₂) and ``C_u`` (the matrix C(θ, u) of eq. 5, one n×n matrix a step) are recorded too;
    they are ``None`` for the classical one. The CSV files hold all but ``C_u``.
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
    u: np.ndarray | None = None
    N: np.ndarray | None = None
    yinv_norm: np.ndarray | None = None
    C_u: np.ndarray | None = None
    dt: float = 0.0
    sampled: bool = False
    wall_time: float = field(default=0.0, compare=False)

    @property
    def quasi_kinetic_energy(self) -> np.ndarray | None:
        """½ N_k u_k², the kinetic energy of each quasi-velocity (eq. 7); sums to kinetic_energy."""
        return None if self.u is None else 0.5 * self.N * self.u**2

    def index(self, t: float) -> int:
        """Row of the recorded step nearest to time t."""
        return int(np.argmin(np.abs(self.t - t)))

    def columns(self) -> dict[str, np.ndarray]:
        """The CSV columns, name -> 1-D array."""
        cols: dict[str, np.ndarray] = {"t": self.t}
        for name in ("q", "v", "q_des", "v_des", "tau"):
            arr = getattr(self, name)
            cols.update({f"{name}_{k + 1}": arr[:, k] for k in range(arr.shape[1])})
        cols.update(e_norm=self.e_norm, ev_norm=self.ev_norm, kinetic_energy=self.kinetic_energy)
        if self.u is not None:
            cols.update({f"u_{k + 1}": self.u[:, k] for k in range(self.u.shape[1])})
            cols.update({f"N_{k + 1}": self.N[:, k] for k in range(self.N.shape[1])})
            cols["yinv_norm"] = self.yinv_norm
        return cols

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`columns` as CSV, every value at full double precision (repr)."""
        path = Path(path)
        cols = self.columns()
        with path.open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow(cols)
            writer.writerows(np.column_stack(list(cols.values())).tolist())
        return path


def read_csv(path: str | Path, controller: str | None = None, model: pin.Model | None = None) -> SimulationResult:
    """Read a CSV written by :meth:`SimulationResult.to_csv` back into a result.

    θ̃ is rebuilt as θ_d − θ, or with ``pin.difference`` when ``model`` is given.
    """
    path = Path(path)
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        data = np.array([[float(x) for x in row] for row in reader])
    col = {name: data[:, i] for i, name in enumerate(header)}

    def block(prefix: str) -> np.ndarray | None:
        names = [h for h in header if h.startswith(prefix + "_") and h[len(prefix) + 1 :].isdigit()]
        return np.column_stack([col[h] for h in names]) if names else None

    q, q_des = block("q"), block("q_des")
    if model is None:
        e = q_des - q
    else:
        e = np.array([pin.difference(model, a, b) for a, b in zip(q, q_des, strict=False)])
    t = col["t"]
    return SimulationResult(
        controller=controller or path.stem,
        t=t,
        q=q,
        v=block("v"),
        q_des=q_des,
        v_des=block("v_des"),
        tau=block("tau"),
        e=e,
        e_norm=col["e_norm"],
        ev_norm=col["ev_norm"],
        kinetic_energy=col["kinetic_energy"],
        u=block("u"),
        N=block("N"),
        yinv_norm=col.get("yinv_norm"),
        dt=float(t[1] - t[0]) if len(t) > 1 else 0.0,
    )


def _failing_pivot(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> int:
    """Velocity index of the first vanishing Cholesky pivot of M(q), else that of the fastest joint."""
    _, info = lapack.dpotrf(pin.crba(model, data, q), lower=0)
    return info - 1 if info > 0 else int(np.argmax(np.abs(v)))


def _time_grid(duration: float, dt: float) -> np.ndarray:
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration}")
    n = int(np.ceil(duration / dt - 1e-9))
    return np.minimum(np.arange(n + 1) * dt, duration)


def simulate(
    model: pin.Model,
    controller: Controller,
    q0: np.ndarray,
    v0: np.ndarray | None = None,
    duration: float = 3.0,
    dt: float = 0.005,
    sampled: bool = False,
    progress: Callable[[float], None] | None = None,
) -> SimulationResult:
    """Integrate θ̈ = ABA(θ, θ̇, τ) from (q0, v0) for ``duration`` seconds with fixed-step RK4.

    ``model`` is the plant (it may differ from the controller's model, for robustness
    studies). By default the controller is evaluated at every RK4 stage, as a continuous
    controller; ``sampled=True`` holds the torque of the step's start over the whole step.
    Positions are advanced with ``pin.integrate``. The joints feel τ − D θ̇, D = ``model.damping``
    (the URDF's ``<dynamics damping>``; ABA does not apply it itself). Raises :class:`SimulationDiverged` when the
    state stops being finite or M stops being positive definite.
    """
    t = _time_grid(duration, dt)
    n, nq, nv = len(t), model.nq, model.nv
    q = np.array(q0, dtype=float)
    v = np.zeros(nv) if v0 is None else np.array(v0, dtype=float)
    if q.shape != (nq,) or v.shape != (nv,):
        raise ValueError(f"q0 needs {nq} values and v0 {nv}; got {q.size} and {v.size}")
    data = model.createData()
    aba, integrate, torque = pin.aba, pin.integrate, controller.torque
    damping = model.damping.copy()
    if np.any(damping != 0):

        def aba(model, data, q, v, tau):  # the plant: θ̈ = ABA(θ, θ̇, τ − D θ̇), D the URDF's joint damping
            return pin.aba(model, data, q, v, joint_torque(damping, v, tau))

    Q, V, TAU = np.empty((n, nq)), np.empty((n, nv)), np.empty((n, nv))
    prepare = getattr(controller, "prepare", None)
    if prepare is not None:  # every time the loop below asks for a torque at, computed as it does
        prepare(t if sampled else np.concatenate([t, t[:-1] + 0.5 * (t[1:] - t[:-1])]))

    start = time.perf_counter()
    k, tk = 0, 0.0
    try:
        for k in range(n - 1):
            tk, tn = float(t[k]), float(t[k + 1])
            h = tn - tk
            tau = torque(tk, q, v)
            Q[k], V[k], TAU[k] = q, v, tau
            a1 = aba(model, data, q, v, tau)
            q2, v2 = integrate(model, q, 0.5 * h * v), v + 0.5 * h * a1
            a2 = aba(model, data, q2, v2, tau if sampled else torque(tk + 0.5 * h, q2, v2))
            q3, v3 = integrate(model, q, 0.5 * h * v2), v + 0.5 * h * a2
            a3 = aba(model, data, q3, v3, tau if sampled else torque(tk + 0.5 * h, q3, v3))
            q4, v4 = integrate(model, q, h * v3), v + h * a3
            a4 = aba(model, data, q4, v4, tau if sampled else torque(tn, q4, v4))
            q = integrate(model, q, (h / 6.0) * (v + 2.0 * (v2 + v3) + v4))
            v = v + (h / 6.0) * (a1 + 2.0 * (a2 + a3) + a4)
            if not np.isfinite(v @ v):
                bad = int(np.argmax(np.where(np.isfinite(v), np.abs(v), np.inf)))
                raise SimulationDiverged(tn, joint_of_velocity(model, bad), "the state is no longer finite")
            if progress is not None:
                progress(tn)
        k, tk = n - 1, float(t[-1])
        Q[k], V[k], TAU[k] = q, v, torque(tk, q, v)
    except np.linalg.LinAlgError as exc:
        raise SimulationDiverged(tk, joint_of_velocity(model, _failing_pivot(model, data, q, v)), str(exc)) from None
    wall_time = time.perf_counter() - start

    # everything else is a function of the recorded states, computed once per step
    q_des, v_des, _ = sample(controller.trajectory, t)
    if nq == nv:
        e = q_des - Q
    else:
        e = np.array([pin.difference(model, a, b) for a, b in zip(Q, q_des, strict=True)])
    ke = np.array([pin.computeKineticEnergy(model, data, a, b) for a, b in zip(Q, V, strict=True)])
    extra = controller.diagnostics(Q, V)
    return SimulationResult(
        controller=controller.name,
        t=t,
        q=Q,
        v=V,
        q_des=q_des,
        v_des=v_des,
        tau=TAU,
        e=e,
        e_norm=np.linalg.norm(e, axis=1),
        ev_norm=np.linalg.norm(v_des - V, axis=1),
        kinetic_energy=ke,
        u=extra.get("u"),
        N=extra.get("N"),
        yinv_norm=extra.get("yinv_norm"),
        C_u=extra.get("C_u"),
        dt=float(dt),
        sampled=sampled,
        wall_time=wall_time,
    )
