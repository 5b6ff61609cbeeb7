"""The sliding-mode family: classical (eq. 8), GVC (eqs. 9-10) and normalized quasi-velocities.

All three share the model feedforward M θ̈_r + C(θ, θ̇) θ̇_r + G and differ only in the gain on s:

* M a + C(θ, θ̇) w + G = rnea(θ, (θ̇+w)/2, a) − rnea₀(θ, (θ̇−w)/2, 0), where rnea₀ has no
  gravity, because C(θ, θ̇) w is the polarization of the quadratic form C(θ, x) x
  (Christoffel-consistent C); with w = θ̇_r = θ̇ + s that is rnea(θ, θ̇ + s/2, θ̈_r) − rnea₀(θ, s/2, 0);
* Υ⁻ᵀ [N u̇_r + C(θ, u) u_r] = M θ̈_r + C(θ, θ̇) θ̇_r exactly (the Υ̇ terms cancel), so eq. (10)
  is eq. (8) with the gain K_D replaced by Υ⁻ᵀ K_D Υ⁻¹ = F K_D Fᵀ (Remark 5), F the unit
  triangular factor of M = F N Fᵀ;
* likewise Υₙ⁻ᵀ [ν̇_r + C_ν ν_r] = M θ̈_r + C θ̇_r, so the normalized law is eq. (8) with the
  gain Υₙ⁻ᵀ K_D Υₙ⁻¹ = F N^(1/2) K_D N^(1/2) Fᵀ.

For the paper's ordering the gains come from the upper Cholesky factor R of M = Rᵀ R
(F = Rᵀ diag(R)⁻¹, N = diag(R)²): F K_D Fᵀ = Rᵀ diag(K_D/N) R and F N^½ K_D N^½ Fᵀ = Rᵀ K_D R;
for ``jain-rodriguez`` from ``pinocchio.cholesky.decompose`` (M = U D Uᵀ, tree-sparse).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import blas, lapack

from ..dynamics import mass_matrix_derivative
from ..gvc import coriolis, factorize, quasi_kinetic_energy, quasi_velocities
from .base import Controller, Recorded, Reference, RunData, Workspace, saturation, switching_gain, switching_params
from .batched import BatchedClassical, BatchedGVC, BatchedNQV
from .registry import register_controller


def model_torque(c: Controller, ws: Workspace, q: np.ndarray, v: np.ndarray, s: np.ndarray, a_r: np.ndarray):
    """M θ̈_r + C(θ, θ̇) θ̇_r + G + D θ̇ with θ̇_r = θ̇ + s: two RNEA calls, no dense C (polarization).
    D θ̇ compensates the model's joint damping (zero for the paper's arm)."""
    half_s = 0.5 * s
    tau = pin.rnea(c.model, ws.data, q, v + half_s, a_r)
    tau -= pin.rnea(c.model0, ws.data0, q, half_s, ws.zero)
    if c.damped:  # the plant feels τ − D θ̇ (simulate.py); the law adds D θ̇ back
        tau += c.damping * v
    return tau


def factor_gain(
    c: Controller,
    ws: Workspace,
    q: np.ndarray,
    s: np.ndarray,
    normalized: bool,
    model: pin.Model | None = None,
    data: pin.Data | None = None,
    switching: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """F K_D Fᵀ s (GVC, Remark 5) or F N^½ K_D N^½ Fᵀ s (normalized), F N Fᵀ = M(q) in the
    controller's ordering, M of the controller's model (or of ``model``, e.g. an estimated one);
    ``LinAlgError`` when M is not positive definite.

    ``switching = (K, φ)`` adds the switching term in the law's coordinates: Υ⁻ᵀ K sat(s_u/φ)
    with s_u = Υ⁻¹ s = Fᵀ s (GVC), or Υₙ⁻ᵀ K sat(s_ν/φ) with s_ν = Υₙ⁻¹ s = N^½ Fᵀ s (normalized)."""
    if model is None:
        model, data = c.model, ws.data
    elif data is None:
        data = model.createData()
    M = pin.crba(model, data, q)
    if c.ordering == "loduha-ravani":
        R, info = lapack.dpotrf(M, lower=0)  # M = Rᵀ R, R upper
        if info:
            raise np.linalg.LinAlgError(f"M is not positive definite (pivot {info})")
        Rs = blas.dtrmv(R, s)  # N^½ Fᵀ s = s_ν
        if normalized:
            y = c.K_D * Rs
            if switching is not None:
                y += switching[0] * saturation(Rs / switching[1])
            return blas.dtrmv(R, y, trans=1)  # Rᵀ K_D R s
        r = R.diagonal()
        y = c.K_D / (r * r) * Rs
        if switching is not None:  # s_u = Rs / r; F y = Rᵀ (y / r)
            y += switching[0] * saturation(Rs / (r * switching[1])) / r
        return blas.dtrmv(R, y, trans=1)  # Rᵀ (K_D/N) R s
    U = pin.cholesky.decompose(model, data)  # M = U D Uᵀ
    D = data.D
    if D.min() <= 0:
        raise np.linalg.LinAlgError("M is not positive definite")
    w = U.T @ s  # s_u
    y = (c.K_D * D if normalized else c.K_D) * w
    if switching is not None:
        if normalized:  # s_ν = D^½ s_u, Υₙ⁻ᵀ = U D^½
            root = np.sqrt(D)
            y += root * (switching[0] * saturation(root * w / switching[1]))
        else:
            y += switching[0] * saturation(w / switching[1])
    return U @ y


def factorization_along(c: Controller, run: RunData, rate: bool = True):
    """(M, C, factorization) of the controller's model at every recorded state, batched."""
    data = c.model.createData()
    M = np.array([pin.crba(c.model, data, q) for q in run.q])
    if not rate:
        return M, None, factorize(M, np.zeros_like(M), c.ordering)
    C = np.array([pin.computeCoriolisMatrix(c.model, data, q, v) for q, v in zip(run.q, run.v, strict=True)])
    return M, C, factorize(M, mass_matrix_derivative(C), c.ordering)


class SlidingMode(Controller):
    """Eq. (8)'s structure: τ = M θ̈_r + C θ̇_r + G + (the law's gain) s, and optionally the
    switching term K sat(σ/φ) on the law's own sliding variable σ (off unless ``switching``)."""

    options = ("kd", "lam", "ordering", "switching", "boundary")

    def __init__(self, model, trajectory, kd=None, lam=12.0, ordering="loduha-ravani", switching=None, boundary=None):
        super().__init__(model, trajectory, kd, lam, ordering)
        self.K_S, self.phi = switching_gain(switching, boundary, model.nv)

    def switching(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(K, φ) of the switching term, None when it is off."""
        return None if self.K_S is None else (self.K_S, self.phi)

    def params(self):
        return {**super().params(), **switching_params(self.K_S, self.phi)}

    def torque(self, ws: Workspace, t: float, q: np.ndarray, v: np.ndarray, ref: Reference) -> np.ndarray:
        s, a_r = self.sliding(q, v, ref)
        tau = model_torque(self, ws, q, v, s, a_r)
        tau += self.feedback(ws, q, s)
        return tau

    def feedback(self, ws: Workspace, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@register_controller("classical")
class Classical(SlidingMode):
    """Slotine and Li's sliding-mode controller, eq. (8)."""

    law = "τ = M θ̈_r + C(θ, θ̇) θ̇_r + G + K_D s"
    source = "Slotine and Li, IJRR 6(3) 1987; the paper's eq. (8)"
    label = "CL (eq. 8)"
    color = "#d95319"
    batched = BatchedClassical

    def feedback(self, ws: Workspace, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """K_D s (+ K sat(s/φ), the switching term on s)."""
        if self.K_S is None:
            return self.K_D * s
        return self.K_D * s + self.K_S * saturation(s / self.phi)


@register_controller("gvc")
class GVC(SlidingMode):
    """Sliding mode in generalized velocity components, eqs. (9)-(10): τ = Υ⁻ᵀ π + G,
    evaluated as eq. (8) with the gain F K_D Fᵀ (Remark 5)."""

    law = "π = N u̇_r + C(θ, u) u_r + K_D s_u, s_u = Υ⁻¹ s, τ = Υ⁻ᵀ π + G"
    source = "Herman, the paper's eqs. (9)-(10); quasi-velocities of Loduha and Ravani, JAM 62, 1995"
    label = "GVC (eq. 10)"
    color = "#0072bd"
    batched = BatchedGVC

    def feedback(self, ws: Workspace, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Υ⁻ᵀ K_D Υ⁻¹ s = F K_D Fᵀ s (Remark 5): the whole of eqs. (9)-(10) beyond eq. (8)
        (+ Υ⁻ᵀ K sat(s_u/φ), the switching term on s_u)."""
        return factor_gain(self, ws, q, s, normalized=False, switching=self.switching())

    def record(self, run: RunData) -> dict[str, Recorded]:
        """u = Υ⁻¹ θ̇ (eq. 3), the diagonal of N (eq. 4), ½ N_k u_k² (eq. 7), ‖Υ⁻¹‖₂ (Remark 3)
        and C(θ, u) (eq. 5) with the exact Υ̇, at every recorded step."""
        M, C, fac = factorization_along(self, run)
        u = quasi_velocities(fac.Upsilon_inv, run.v)
        return {
            "u": Recorded("u", "rad/s", "quasi-velocities u = Υ⁻¹ θ̇ (eq. 3)", u),
            "N": Recorded("N", "kg m^2", "diagonal of N = Υᵀ M Υ (eq. 4)", fac.N),
            "yinv_norm": Recorded(
                "yinv_norm", "-", "‖Υ⁻¹‖₂ (Remark 3)", np.linalg.norm(fac.Upsilon_inv, 2, axis=(-2, -1))
            ),
            "quasi_kinetic_energy": Recorded(
                "quasi_kinetic_energy",
                "J",
                "½ N_k u_k², kinetic energy of each quasi-velocity (eq. 7)",
                quasi_kinetic_energy(fac.N, u),
            ),
            "C_u": Recorded(
                "C_u", "kg m^2/s", "C(θ, u) = Υᵀ(M Υ̇ + C Υ) (eq. 5)", coriolis(M, C, fac.Upsilon, fac.Upsilon_dot)
            ),
        }


NQV_DEFAULT_KD = 3.0
"""K_D of the normalized law when a run gives none, in 1/s (see :class:`NQV`)."""


@register_controller("nqv")
class NQV(SlidingMode):
    """Sliding mode in normalized quasi-velocities ν = Υₙ⁻¹ θ̇, Υₙ = Υ N^(-1/2) (Υₙᵀ M Υₙ = I).

    K_D is a rate here (1/s): on the sliding surface dynamics ṡ_ν = −(C_ν + K_D) s_ν every
    normalized component decays at K_D. Its default, 3 1/s, is of the order of the geometric
    mean of the GVC law's rates K_D/N_k on the paper's arm (9/19.3, 9/20.0, 9/0.29 1/s).
    """

    law = "π_ν = ν̇_r + C_ν(θ, ν) ν_r + K_D s_ν, s_ν = Υₙ⁻¹ s, Υₙ = Υ N^(-1/2), τ = Υₙ⁻ᵀ π_ν + G"
    source = "normalized quasi-velocities (Jain and Rodriguez, IEEE TRA 11(4) 1995; Herman and Kozłowski)"
    label = "NQV"
    color = "#2ca02c"
    default_kd = NQV_DEFAULT_KD
    kd_unit = "1/s"
    batched = BatchedNQV

    def feedback(self, ws: Workspace, q: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Υₙ⁻ᵀ K_D Υₙ⁻¹ s = F N^½ K_D N^½ Fᵀ s (+ Υₙ⁻ᵀ K sat(s_ν/φ), the switching term on s_ν)."""
        return factor_gain(self, ws, q, s, normalized=True, switching=self.switching())

    def fastest_rate(self, lam_min_M: float) -> float:
        return max(float(self.K_D.max()), float(self.Lambda.max()))

    def record(self, run: RunData) -> dict[str, Recorded]:
        """ν = N^½ Υ⁻¹ θ̇ and ½ ν_k² (their sum is the kinetic energy)."""
        _, _, fac = factorization_along(self, run, rate=False)
        nu = np.sqrt(fac.N) * quasi_velocities(fac.Upsilon_inv, run.v)
        return {
            "nu": Recorded("nu", "J^(1/2)", "normalized quasi-velocities ν = N^½ Υ⁻¹ θ̇", nu),
            "nu_kinetic_energy": Recorded("nu_kinetic_energy", "J", "½ ν_k², kinetic energy of each ν_k", 0.5 * nu**2),
            "N": Recorded("N", "kg m^2", "diagonal of N = Υᵀ M Υ (eq. 4)", fac.N),
        }
