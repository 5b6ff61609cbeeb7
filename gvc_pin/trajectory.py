"""Desired joint trajectories t -> (θ_d, θ̇_d, θ̈_d).

Any callable with that signature is a trajectory; :class:`Quintic` is the paper's
fifth-order point-to-point motion (zero velocity and acceleration at both ends), held at the
goal after ``t_f``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

Trajectory = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""A desired motion: t -> (θ_d (nq), θ̇_d (nv), θ̈_d (nv))."""


def sample(trajectory: Trajectory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ_d, θ̇_d, θ̈_d) at many times, one row per time: vectorized when the trajectory has a
    ``sample`` method (as :class:`Quintic` has), else one call per time."""
    if hasattr(trajectory, "sample"):
        return trajectory.sample(times)
    rows = [trajectory(float(t)) for t in times]
    return tuple(np.array([r[i] for r in rows]) for i in range(3))


def quintic_blend(tau: float | np.ndarray) -> tuple:
    """p(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its first two derivatives, for τ in [0, 1] (or an array)."""
    t2 = tau * tau
    p = t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    dp = 30.0 * t2 * (1.0 + tau * (-2.0 + tau))
    ddp = 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau))
    return p, dp, ddp


@dataclass(frozen=True)
class Quintic:
    """Quintic from ``q_start`` to ``q_goal`` in ``t_f`` seconds, then hold.

    The arrays returned are read-only (after t_f the same arrays every time).

    With a ``model`` whose configurations are not a vector space (continuous joints), the
    motion runs along ``pin.difference(q_start, q_goal)`` and is mapped by ``pin.integrate``.
    """

    q_start: np.ndarray
    q_goal: np.ndarray
    t_f: float
    model: pin.Model | None = field(default=None, repr=False, compare=False)
    delta: np.ndarray = field(init=False, repr=False, compare=False)
    _hold: tuple[np.ndarray, np.ndarray, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.t_f > 0:
            raise ValueError(f"t_f must be positive, got {self.t_f}")
        q0 = np.asarray(self.q_start, dtype=float)
        q1 = np.asarray(self.q_goal, dtype=float)
        if q0.shape != q1.shape:
            raise ValueError(f"q_start has {q0.size} values and q_goal {q1.size}; give the same number")
        euclidean = self.model is None or self.model.nq == self.model.nv
        delta = q1 - q0 if euclidean else pin.difference(self.model, q0, q1)
        hold = (q1.copy(), np.zeros_like(delta), np.zeros_like(delta))
        for a in (q0, q1, delta, *hold):
            a.flags.writeable = False  # returned as they are: read-only
        object.__setattr__(self, "q_start", q0)
        object.__setattr__(self, "q_goal", q1)
        object.__setattr__(self, "delta", delta)
        object.__setattr__(self, "_hold", hold)
        if euclidean:
            object.__setattr__(self, "model", None)

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if t >= self.t_f:
            return self._hold
        t_f, delta = self.t_f, self.delta
        p, dp, ddp = quintic_blend(t / t_f if t > 0.0 else 0.0)
        q = self.q_start + p * delta if self.model is None else pin.integrate(self.model, self.q_start, p * delta)
        return q, (dp / t_f) * delta, (ddp / (t_f * t_f)) * delta

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(θ_d, θ̇_d, θ̈_d) at many times at once, one row per time; the same numbers, to the
        last bit, as calling the trajectory at each time."""
        t = np.asarray(times, dtype=float)
        p, dp, ddp = quintic_blend(np.where(t > 0.0, t / self.t_f, 0.0))
        delta, t_f = self.delta, self.t_f
        if self.model is None:
            q = self.q_start + p[:, None] * delta
        else:
            q = np.array([pin.integrate(self.model, self.q_start, x * delta) for x in p])
        v, a = (dp / t_f)[:, None] * delta, (ddp / (t_f * t_f))[:, None] * delta
        hold = t >= t_f
        q[hold], v[hold], a[hold] = self._hold
        return q, v, a

    @property
    def peak_velocity(self) -> np.ndarray:
        """|θ̇_d| at t_f/2: 1.875 |Δθ| / t_f (5.89 rad/s for the paper's scenario)."""
        return 1.875 * np.abs(self.delta) / self.t_f

    @property
    def peak_acceleration(self) -> np.ndarray:
        """max |θ̈_d|: 10/√3 |Δθ| / t_f² (18.14 rad/s² for the paper's scenario)."""
        return 10.0 / np.sqrt(3.0) * np.abs(self.delta) / self.t_f**2
