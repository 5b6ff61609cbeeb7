"""What every controller is: a constant description beside a per-run workspace.

As Pinocchio keeps ``Model`` apart from ``Data``, a :class:`Controller` is the constant part
(the controller's model of the robot, its trajectory, its gains), and :meth:`Controller.workspace`
makes the mutable part one run needs (Pinocchio datas, scratch vectors). The simulator calls

* ``torque(ws, t, q, v, ref)`` at every RK4 stage (the hot path), ``ref = (θ_d, θ̇_d, θ̈_d)``
  sampled by the simulator at the stage time, or, for a controller with a state of its own
  (``state_size > 0``, e.g. the adaptive laws' parameter estimates â),
  ``torque_and_rate(ws, t, q, v, ref, x) -> (τ, ẋ)``, the state integrated by the same RK4 step;
* ``record(run)`` once after the run: the controller's own recorded quantities (u, N, ...),
  batched over the recorded steps, as :class:`Recorded` values with name, unit and meaning.

Errors follow the paper: θ̃ = θ_d − θ (``pin.difference`` on non-Euclidean joints),
s = θ̃̇ + Λ θ̃, θ̇_r = θ̇_d + Λ θ̃ = θ̇ + s, θ̈_r = θ̈_d + Λ θ̃̇.

The sliding laws also take the switching term of sliding-mode control (Slotine and Li,
*Applied Nonlinear Control*, 1991, ch. 7), in their own coordinates, off by default: K sat(σ/φ)
on the law's sliding variable σ (s, s_u = Υ⁻¹ s, s_ν = Υₙ⁻¹ s), mapped back to torques as the
K_D term is. Slotine and Li write s = x̃̇ + λx̃ with x̃ = x − x_d and the term −k sat(s/φ); here
θ̃ = θ_d − θ, so s has the opposite sign and the term, like K_D s, is added: + K sat(s/φ).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from ..dynamics import without_gravity
from ..gvc import ORDERINGS, Ordering
from ..trajectories import Trajectory

Reference = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(θ_d, θ̇_d, θ̈_d) at one time."""


def diagonal_gain(value: float | np.ndarray, n: int, name: str) -> np.ndarray:
    """A scalar or per-joint gain as a read-only vector of n positive entries (a diagonal gain)."""
    try:
        gain = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number or a list of numbers, got {value!r}") from None
    if gain.ndim == 0:
        gain = np.full(n, float(gain))
    if gain.shape != (n,):
        raise ValueError(f"{name} has {gain.size} values for {n} joints; give one value or {n}")
    if not np.all(np.isfinite(gain)) or np.any(gain <= 0):
        raise ValueError(f"{name} must be positive and finite, got {gain.tolist()}")
    gain.flags.writeable = False
    return gain


DEFAULT_BOUNDARY = 0.05
"""φ, the boundary layer of the switching term, when a run gives K but no φ (in the units of the
law's sliding variable: rad/s for s and s_u)."""


def switching_gain(
    switching: float | np.ndarray | None, boundary: float | np.ndarray | None, n: int
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(K, φ) of the switching term K sat(σ/φ) as read-only vectors of n entries, or (None, None)
    when it is off (no K, or K = 0 on every joint): K >= 0, φ > 0 (default
    :data:`DEFAULT_BOUNDARY`)."""
    if switching is None:
        return None, None
    try:
        K = np.array(switching, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"switching must be a number or a list of numbers, got {switching!r}") from None
    if K.ndim == 0:
        K = np.full(n, float(K))
    if K.shape != (n,):
        raise ValueError(f"switching has {K.size} values for {n} joints; give one value or {n}")
    if not np.all(np.isfinite(K)) or np.any(K < 0):
        raise ValueError(f"switching must be >= 0 and finite, got {K.tolist()}")
    if not np.any(K):
        return None, None
    K.flags.writeable = False
    return K, diagonal_gain(DEFAULT_BOUNDARY if boundary is None else boundary, n, "boundary")


def switching_params(K: np.ndarray | None, phi: np.ndarray | None) -> dict[str, Any]:
    """The switching term's settings for :meth:`Controller.params` (none when it is off, so a run
    without it records what it always did)."""
    if K is None or phi is None:  # both or neither (switching_gain)
        return {}
    return {"switching": K.tolist(), "boundary": phi.tolist()}


def saturation(x: np.ndarray) -> np.ndarray:
    """sat(x) = x for |x| <= 1, sign(x) beyond, elementwise (the boundary-layer switching)."""
    return np.clip(x, -1.0, 1.0)


@dataclass(frozen=True)
class Recorded:
    """One recorded quantity of a run: ``values`` has one row per recorded step (a scalar, a
    vector of one entry per joint or quasi-velocity, or a matrix per step)."""

    name: str
    unit: str
    meaning: str
    values: np.ndarray


@dataclass(frozen=True)
class RunData:
    """What :meth:`Controller.record` sees of a finished run: the recorded times, states and
    controller states (one row per recorded step) and the plant that was integrated."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    x: np.ndarray
    plant: pin.Model


class Workspace:
    """The mutable part of one run of a controller: Pinocchio datas and scratch arrays."""

    __slots__ = ("data", "data0", "extra", "zero")

    def __init__(self, model: pin.Model, model0: pin.Model):
        self.data = model.createData()
        self.data0 = model0.createData()
        self.zero = np.zeros(model.nv)
        self.extra: dict[str, Any] = {}


class Controller:
    """Base of every controller: the constant description of one law on one model.

    Subclasses set the class attributes ``law`` (the law in one line), ``source`` (where it
    comes from), optionally ``label`` and ``color`` (tables, legends, 3-D view) and
    ``default_kd``, and implement :meth:`torque`. ``options`` names the settings of a run the
    constructor takes (every controller takes ``kd``, ``lam`` and ``ordering``).
    """

    name: ClassVar[str] = "controller"
    law: ClassVar[str] = ""
    source: ClassVar[str] = ""
    label: ClassVar[str | None] = None
    color: ClassVar[str | None] = None
    default_kd: ClassVar[float] = 9.0
    """K_D when a run does not give one (N m s/rad for a torque gain)."""
    kd_unit: ClassVar[str] = "N m s/rad"
    """The unit of K_D: a torque gain's, or 1/s for a law whose K_D is a rate (nqv)."""
    options: ClassVar[tuple[str, ...]] = ("kd", "lam", "ordering")
    state_size: int = 0
    batched: ClassVar[type | None] = None
    """The law's batched form (:mod:`gvc_pin.controllers.batched`), built from the runs'
    controllers, for :func:`gvc_pin.batch.simulate_batch`; ``None``: the controller runs alone."""

    def __init__(
        self,
        model: pin.Model,
        trajectory: Trajectory,
        kd: float | np.ndarray | None = None,
        lam: float | np.ndarray = 12.0,
        ordering: str = "loduha-ravani",
    ):
        if ordering not in ORDERINGS:
            raise ValueError(f"unknown ordering {ordering!r}; choose one of {', '.join(ORDERINGS)}")
        self.model = model
        self.trajectory = trajectory
        self.K_D = diagonal_gain(self.default_kd if kd is None else kd, model.nv, "kd")
        self.Lambda = diagonal_gain(lam, model.nv, "lambda")
        self.ordering: Ordering = ordering  # one of ORDERINGS: checked above
        self.model0 = without_gravity(model)
        self.damping = model.damping.copy()  # joint damping D θ̇ of the model, compensated by model-based laws
        self.damping.flags.writeable = False
        self.damped = bool(np.any(self.damping != 0))
        self.euclidean = model.nq == model.nv

    def workspace(self) -> Workspace:
        """A fresh workspace for one run (one per thread, as Pinocchio's ``Data``)."""
        return Workspace(self.model, self.model0)

    def params(self) -> dict[str, Any]:
        """The controller's settings, for the result and summary.json."""
        return {"kd": self.K_D.tolist(), "lambda": self.Lambda.tolist(), "ordering": self.ordering}

    def errors(self, q: np.ndarray, v: np.ndarray, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        """(θ̃, θ̃̇) = (θ_d ⊖ θ, θ̇_d − θ̇)."""
        q_d, v_d, _ = ref
        e = q_d - q if self.euclidean else pin.difference(self.model, q, q_d)
        return e, v_d - v

    def sliding(self, q: np.ndarray, v: np.ndarray, ref: Reference) -> tuple[np.ndarray, np.ndarray]:
        """(s, θ̈_r) = (θ̃̇ + Λ θ̃, θ̈_d + Λ θ̃̇), Section 3."""
        e, ev = self.errors(q, v, ref)
        s = self.Lambda * e
        s += ev
        a_r = self.Lambda * ev
        a_r += ref[2]
        return s, a_r

    def torque(self, ws: Workspace, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        """τ at time t and state (q, v): the hot path."""
        raise NotImplementedError

    def initial_state(self) -> np.ndarray:
        """The controller's own state at t = 0 (empty unless ``state_size > 0``)."""
        return np.zeros(self.state_size)

    def torque_and_rate(
        self, ws: Workspace, t: float, q: np.ndarray, v: np.ndarray, ref: Reference, x: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(τ, ẋ) for a controller with a state of its own; stateless controllers give ẋ empty."""
        return self.torque(ws, t, q, v, ref), x[:0]

    def project(self, x: np.ndarray) -> np.ndarray:
        """The controller state after an RK4 step, projected onto its admissible set (identity)."""
        return x

    def record(self, run: RunData) -> dict[str, Recorded]:
        """The controller's own quantities along a run (none here)."""
        return {}

    def fastest_rate(self, lam_min_M: float) -> float:
        """The fastest rate (1/s) of the closed loop on the sliding variable, for the stable RK4
        step: max K_D / λ_min(M) for a torque gain (M ṡ = −(K_D + C) s), and Λ."""
        return max(float(self.K_D.max()) / lam_min_M, float(self.Lambda.max()))

    def evaluate(self, t: float, q: np.ndarray, v: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """τ at one time and state, with a fresh workspace (for notebooks and tests, not the hot path)."""
        ws, ref = self.workspace(), self.trajectory(t)
        if self.state_size:
            return self.torque_and_rate(ws, t, q, v, ref, self.initial_state() if x is None else x)[0]
        return self.torque(ws, t, q, v, ref)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, nv={self.model.nv}, kd={self.K_D.tolist()})"
