"""What the controller meets beyond its model, one block per condition:

* the schedule: the control rate (``control_every`` RK4 steps per update with a zero-order
  hold; 0 = at every RK4 stage, the paper's continuous controller) and the fixed-step
  integrator (``integrator``, a name of :data:`~gvc_pin.engine.stepper.STEPPERS`; RK4);
* the sensor: Gaussian noise on the θ and θ̇ the controller reads (seeded);
* the actuator: torque limits |τ_k| ≤ limit_k (the applied torque is the commanded one clipped).

The plant (payload, model error, friction, another URDF) is :mod:`gvc_pin.plant`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Conditions:
    """What the controller meets beyond its model: torque limits (|τ_k| ≤ limit_k, the applied
    torque is the commanded one clipped), sensor noise (Gaussian, standard deviations on the θ
    and θ̇ it reads, seeded) and a control rate (``control_every`` RK4 steps per update, zero-order
    hold; 0 = at every RK4 stage), integrated by the fixed-step ``integrator``."""

    torque_limit: np.ndarray | None = None
    noise_q: float = 0.0
    noise_v: float = 0.0
    seed: int = 0
    control_every: int = 0
    integrator: str = "rk4"

    @property
    def noisy(self) -> bool:
        return self.noise_q > 0 or self.noise_v > 0


NOMINAL = Conditions()


# --- the schedule ----------------------------------------------------------------------------


def control_every(conditions: Sequence[Conditions], sampled: bool) -> int:
    """The control rate the runs share, in RK4 steps per update (``sampled``: 1 unless given);
    ``ValueError`` when they differ, when it is negative, or when a noisy run has none."""
    everys = {1 if sampled and not c.control_every else int(c.control_every) for c in conditions}
    if len(everys) != 1:
        raise ValueError("the runs of a batch share one control rate; batch runs of one control_every")
    (every,) = everys
    if every < 0:
        raise ValueError(f"control_every must be >= 0, got {every}")
    if any(c.noisy for c in conditions) and not every:
        raise ValueError(
            "sensor noise needs a control rate (a noisy law evaluated at every RK4 stage is meaningless); "
            "give control_every (--control-rate) or sampled"
        )
    return every


# --- the actuator ----------------------------------------------------------------------------


def torque_limit(conditions: Conditions, nv: int) -> np.ndarray | None:
    """The run's torque limit as nv positive values (None without one), or ``ValueError``."""
    limit = conditions.torque_limit
    if limit is None:
        return None
    limit = np.broadcast_to(np.asarray(limit, dtype=float), (nv,))
    if np.any(~(limit > 0)):
        raise ValueError(f"torque_limit must be positive, got {limit.tolist()}")
    return limit


class Actuator:
    """The torque the joints get: the command clipped to each live run's limits (as is without)."""

    def __init__(self, limits: Sequence[np.ndarray | None], nv: int, single: bool):
        self.limited = any(lim is not None for lim in limits)
        self.all = np.array([np.full(nv, np.inf) if lim is None else lim for lim in limits])
        self.single = single
        self.select(np.arange(len(limits)))

    def select(self, rows: np.ndarray) -> None:
        self.hi = self.all[0] if self.single else self.all[rows]
        self.lo = -self.hi

    def act(self, cmd: np.ndarray) -> np.ndarray:
        return np.clip(cmd, self.lo, self.hi) if self.limited else cmd


# --- the sensor ------------------------------------------------------------------------------


class Sensor:
    """Each noisy run's sensor noise: its own ``default_rng(seed)``, one ``standard_normal(2 nv)``
    per control update (drawn a block of updates at a time: the same numbers); θ is read as
    θ ⊕ σ_q z_q (``integrate``), θ̇ as θ̇ + σ_v z_v."""

    BLOCK = 256

    def __init__(self, conditions: Sequence[Conditions], nv: int, integrate: Callable | None, single: bool):
        self.nv, self.integrate, self.single = nv, integrate, single
        self.rngs = [np.random.default_rng(c.seed) if c.noisy else None for c in conditions]
        self.sq_all = np.array([[c.noise_q] for c in conditions])
        self.sv_all = np.array([[c.noise_v] for c in conditions])
        self.Z = np.zeros((len(conditions), self.BLOCK, 2 * nv))
        self.j = self.BLOCK
        self.select(np.arange(len(conditions)))

    def select(self, rows: np.ndarray) -> None:
        self.rows: int | np.ndarray
        if self.single:
            self.rows, self.sq, self.sv = 0, self.sq_all[0, 0], self.sv_all[0, 0]
        else:
            self.rows, self.sq, self.sv = rows, self.sq_all[rows], self.sv_all[rows]

    def _next(self) -> np.ndarray:
        if self.j == self.BLOCK:
            for i, rng in enumerate(self.rngs):
                if rng is not None:
                    self.Z[i] = rng.standard_normal((self.BLOCK, 2 * self.nv))
            self.j = 0
        z = self.Z[self.rows, self.j]
        self.j += 1
        return z

    def read(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the controllers read of the state (q, v): one draw per call."""
        z, nv = self._next(), self.nv
        dq = self.sq * z[..., :nv]
        qm = q + dq if self.integrate is None else self.integrate(q, dq)
        return qm, v + self.sv * z[..., nv:]


__all__ = ["NOMINAL", "Actuator", "Conditions", "Sensor", "control_every", "torque_limit"]
