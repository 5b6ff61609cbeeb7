"""The two sliding-mode controllers of the paper, behind one interface.

* :class:`Classical`, Slotine and Li, eq. (8): τ = M θ̈_r + C(θ, θ̇) θ̇_r + G + K_D s.
* :class:`GVC`, the same in generalized velocity components, eqs. (9)-(10):
  π = N u̇_r + C(θ, u) u_r + K_D s_u,  τ = Υ⁻ᵀ π + G.

with θ̃ = θ_d − θ, θ̇_r = θ̇_d + Λ θ̃, θ̈_r = θ̈_d + Λ θ̃̇, s = θ̃̇ + Λ θ̃ and s_u = Υ⁻¹ s.

The module-level functions are the laws written as in the paper, on dense matrices. The
classes evaluate the same laws in the simulation's hot loop without forming C or Υ̇:

* M a + C(θ, θ̇) w + G = rnea(θ, (θ̇+w)/2, a) − rnea₀(θ, (θ̇−w)/2, 0), where rnea₀ has no
  gravity, because C(θ, θ̇) w is the polarization of the quadratic form C(θ, x) x
  (Christoffel-consistent C);
* Υ⁻ᵀ [N u̇_r + C(θ, u) u_r] = M θ̈_r + C(θ, θ̇) θ̇_r exactly (the Υ̇ terms cancel), so eq. (10)
  is eq. (8) with the gain K_D replaced by Υ⁻ᵀ K_D Υ⁻¹ = F K_D Fᵀ (Remark 5).

So both classes share :meth:`SlidingModeController.torque` and differ only in ``feedback``:
K_D s for the classical law, F K_D Fᵀ s for the GVC law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.linalg import blas, lapack

from .dynamics import mass_matrix_derivative, without_gravity
from .gvc import ORDERINGS, Factorization, Ordering, coriolis, factorize, quasi_velocities
from .trajectory import Trajectory, sample

PAPER_CONTROLLERS = ("classical", "gvc")
"""The two laws the paper compares (Figures 2-4 need both)."""


@dataclass(frozen=True)
class Style:
    """How a controller is shown: its label in tables and legends and its colour (hex RGB)."""

    label: str
    color: str


STYLES = {"classical": Style("CL (eq. 8)", "#d95319"), "gvc": Style("GVC (eq. 10)", "#0072bd")}
PALETTE = ("#0072bd", "#d95319", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
"""Colours of the controllers that have none of their own, in order of appearance."""


def style(name: str, index: int = 0) -> Style:
    """The label and colour of controller ``name``, the ``index``-th of a run (its palette slot
    when it has no colour of its own)."""
    return STYLES.get(name) or Style(name, PALETTE[index % len(PALETTE)])


TABLE_SIZE = 50_000
"""At most this many reference samples are prepared ahead of a simulation (some 30 MB at 7 DoF)."""


def diagonal_gain(value: float | np.ndarray, n: int, name: str) -> np.ndarray:
    """A scalar or per-joint gain as a vector of n positive entries (the diagonal of K_D or Λ)."""
    gain = np.array(value, dtype=float)
    if gain.ndim == 0:
        gain = np.full(n, float(gain))
    if gain.shape != (n,):
        raise ValueError(f"{name} has {gain.size} values for {n} joints; give one value or {n}")
    if not np.all(np.isfinite(gain)) or np.any(gain <= 0):
        raise ValueError(f"{name} must be positive and finite, got {gain.tolist()}")
    return gain


# --- the laws as written in the paper -------------------------------------------------------


def reference(
    e: np.ndarray, ev: np.ndarray, v_d: np.ndarray, a_d: np.ndarray, Lambda: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ̇_r, θ̈_r, s) = (θ̇_d + Λ θ̃, θ̈_d + Λ θ̃̇, θ̃̇ + Λ θ̃) for diagonal Λ (Section 3)."""
    return v_d + Lambda * e, a_d + Lambda * ev, ev + Lambda * e


def classical_law(
    M: np.ndarray, C: np.ndarray, G: np.ndarray, v_r: np.ndarray, a_r: np.ndarray, s: np.ndarray, K_D: np.ndarray
) -> np.ndarray:
    """τ = M θ̈_r + C(θ, θ̇) θ̇_r + G + K_D s, eq. (8)."""
    return M @ a_r + C @ v_r + G + K_D * s


def gvc_law(
    fac: Factorization,
    M: np.ndarray,
    C: np.ndarray,
    G: np.ndarray,
    v_r: np.ndarray,
    a_r: np.ndarray,
    s: np.ndarray,
    K_D: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(τ, π) of the GVC law: u_r = Υ⁻¹ θ̇_r, u̇_r = Υ⁻¹(θ̈_r − Υ̇ u_r), s_u = Υ⁻¹ s (eq. 9),
    π = N u̇_r + C(θ, u) u_r + K_D s_u (eq. 10), τ = Υ⁻ᵀ π + G (from eq. 6)."""
    u_r = fac.Upsilon_inv @ v_r
    u_r_dot = fac.Upsilon_inv @ (a_r - fac.Upsilon_dot @ u_r)
    s_u = fac.Upsilon_inv @ s
    pi = fac.N * u_r_dot + coriolis(M, C, fac.Upsilon, fac.Upsilon_dot) @ u_r + K_D * s_u
    return fac.Upsilon_inv.T @ pi + G, pi


# --- the controllers ------------------------------------------------------------------------


class SlidingModeController:
    """Common part of both controllers: the trajectory, the gains and a Pinocchio workspace.

    ``torque(t, q, v)`` is the control law, the simulator's hot path. ``diagnostics(q, v)``
    gives, for whole recorded runs (arrays with a leading time axis), the extra quantities the
    controller's result records (none here).
    """

    name = "sliding-mode"

    def __init__(
        self,
        model: pin.Model,
        trajectory: Trajectory,
        kd: float | np.ndarray = 9.0,
        lam: float | np.ndarray = 12.0,
    ):
        self.model = model
        self.trajectory = trajectory
        self.K_D = diagonal_gain(kd, model.nv, "K_D")
        self.Lambda = diagonal_gain(lam, model.nv, "Lambda")
        self.data = model.createData()
        self._model0 = without_gravity(model)
        self._data0 = self._model0.createData()
        self._zero = np.zeros(model.nv)
        self._euclidean = model.nq == model.nv
        self._t_ref, self._ref = float("nan"), None
        self._table: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._damping = model.damping.copy()  # joint damping D θ̇ of the model, compensated
        self._damped = bool(np.any(self._damping != 0))

    def prepare(self, times: np.ndarray) -> None:
        """Sample the reference once, vectorized, at the times the simulator will ask for (when
        the trajectory has a ``sample`` method, as :class:`~gvc_pin.trajectory.Quintic` has, and
        there are at most ``TABLE_SIZE`` of them); other times are evaluated when asked."""
        self._table = {}
        if hasattr(self.trajectory, "sample") and len(times) <= TABLE_SIZE:
            rows = zip(*sample(self.trajectory, times), strict=True)
            self._table = dict(zip(np.asarray(times, dtype=float).tolist(), rows, strict=True))

    def _reference(self, t: float):
        """trajectory(t): from the prepared table, else remembered for the next call (RK4 asks
        for each stage time twice)."""
        ref = self._table.get(t)
        if ref is not None:
            return ref
        if t != self._t_ref:
            self._t_ref, self._ref = t, self.trajectory(t)
        return self._ref

    def tracking_errors(
        self, t: float, q: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(θ_d, θ̇_d, θ̈_d, θ̃, θ̃̇) at time t; θ̃ = θ_d ⊖ θ (pin.difference on manifolds)."""
        q_d, v_d, a_d = self._reference(t)
        e = q_d - q if self._euclidean else pin.difference(self.model, q, q_d)
        return q_d, v_d, a_d, e, v_d - v

    def torque(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """τ = M θ̈_r + C(θ, θ̇) θ̇_r + G + D θ̇ + (the law's gain) s, with two RNEA calls, no dense C.

        With θ̇_r = θ̇ + s, C(θ, θ̇) θ̇_r is the polarization of the quadratic form c(x) = C(θ, x) x,
        c(θ̇ + s/2) − c(s/2), so M θ̈_r + C θ̇_r + G = rnea(θ, θ̇ + s/2, θ̈_r) − rnea₀(θ, s/2, 0).
        D θ̇ compensates the model's joint damping (zero for the paper's arm).
        """
        q_d, v_d, a_d = self._reference(t)
        e = q_d - q if self._euclidean else pin.difference(self.model, q, q_d)
        ev = v_d - v
        s = self.Lambda * e
        s += ev  # s = θ̃̇ + Λ θ̃
        a_r = self.Lambda * ev
        a_r += a_d  # θ̈_r = θ̈_d + Λ θ̃̇
        half_s = 0.5 * s
        tau = pin.rnea(self.model, self.data, q, v + half_s, a_r)
        tau -= pin.rnea(self._model0, self._data0, q, half_s, self._zero)
        if self._damped:  # the plant feels τ − D θ̇ (simulate.py); the law adds D θ̇ back
            tau += self._damping * v
        tau += self.feedback(q, s)
        return tau

    def feedback(self, q: np.ndarray, s: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        """The law's gain times s: K_D s (eq. 8) or Υ⁻ᵀ K_D Υ⁻¹ s (eq. 10, Remark 5)."""
        raise NotImplementedError

    def diagnostics(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        return {}


class Classical(SlidingModeController):
    """Slotine-Li sliding mode, eq. (8): τ = M θ̈_r + C(θ, θ̇) θ̇_r + G + K_D s."""

    name = "classical"

    def feedback(self, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """K_D s."""
        return self.K_D * s


class GVC(SlidingModeController):
    """Sliding mode in generalized velocity components, eqs. (9)-(10): τ = Υ⁻ᵀ π + G.

    Evaluated as eq. (8) with the gain Υ⁻ᵀ K_D Υ⁻¹ = F K_D Fᵀ (Remark 5), F the unit
    triangular factor of M = F N Fᵀ: for the paper's ordering from the upper Cholesky factor
    R of M (F = Rᵀ diag(R)⁻¹, N = diag(R)², so F K_D Fᵀ = Rᵀ diag(K_D / N) R), for
    ``jain-rodriguez`` from ``pinocchio.cholesky.decompose``.
    """

    name = "gvc"

    def __init__(
        self,
        model: pin.Model,
        trajectory: Trajectory,
        kd: float | np.ndarray = 9.0,
        lam: float | np.ndarray = 12.0,
        ordering: Ordering = "loduha-ravani",
    ):
        if ordering not in ORDERINGS:
            raise ValueError(f"unknown ordering {ordering!r}; choose one of {', '.join(ORDERINGS)}")
        super().__init__(model, trajectory, kd, lam)
        self.ordering = ordering

    def feedback(self, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Υ⁻ᵀ K_D Υ⁻¹ s = F K_D Fᵀ s (Remark 5): the whole of eqs. (9)-(10) beyond eq. (8)."""
        M = pin.crba(self.model, self.data, q)
        if self.ordering == "loduha-ravani":
            R, info = lapack.dpotrf(M, lower=0)  # M = Rᵀ R, R upper
            if info:
                raise np.linalg.LinAlgError(f"M is not positive definite (pivot {info})")
            r = R.diagonal()
            return blas.dtrmv(R, self.K_D / (r * r) * blas.dtrmv(R, s), trans=1)  # Rᵀ (K_D/N) R s
        U = pin.cholesky.decompose(self.model, self.data)  # M = U D Uᵀ, tree-sparse
        if self.data.D.min() <= 0:
            raise np.linalg.LinAlgError("M is not positive definite")
        return U @ (self.K_D * (U.T @ s))

    def diagnostics(self, q: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """Along a run (rows of q and v), batched: u = Υ⁻¹ θ̇ (eq. 3), the diagonal of N (eq. 4),
        ‖Υ⁻¹‖₂ (Remark 3) and C(θ, u) (eq. 5) with the exact Υ̇, once per recorded step."""
        model, data = self.model, self.data
        M = np.array([pin.crba(model, data, qk) for qk in q])
        C = np.array([pin.computeCoriolisMatrix(model, data, qk, vk) for qk, vk in zip(q, v, strict=True)])
        fac = factorize(M, mass_matrix_derivative(C), self.ordering)
        return {
            "u": quasi_velocities(fac.Upsilon_inv, v),
            "N": fac.N,
            "yinv_norm": np.linalg.norm(fac.Upsilon_inv, 2, axis=(-2, -1)),
            "C_u": coriolis(M, C, fac.Upsilon, fac.Upsilon_dot),
        }
