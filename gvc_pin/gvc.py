"""Generalized velocity components (GVC) of Loduha and Ravani, eqs. (2)-(7).

The mass matrix is factored as M = F N Fᵀ with F unit triangular and N diagonal; then
Υ = F⁻ᵀ gives Υᵀ M Υ = N (eq. 4) and u = Υ⁻¹ θ̇ = Fᵀ θ̇ (eq. 3).

Two orderings of the factorization exist:

``loduha-ravani`` (the paper's, default)
    F = L unit *lower* triangular, Υ = L⁻ᵀ unit upper: N_1 = M_11, u_N = θ̇_N and u_1 carries
    the couplings of all links.
``jain-rodriguez`` (the mirror ordering)
    F = U unit *upper* triangular, Υ = U⁻ᵀ unit lower: N_N = M_NN, u_1 = θ̇_1. This is what
    ``pinocchio.cholesky.decompose`` computes, tree-sparse.

Υ̇ is exact, from Ṁ = C + Cᵀ: with X = F⁻¹ Ṁ F⁻ᵀ, Ṅ = diag(X), Ḟ = F · tri(X) · N⁻¹ where tri
keeps the strictly lower (LR) or strictly upper (JR) part, and Υ̇ = −Υ Ḟᵀ Υ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

Ordering = Literal["loduha-ravani", "jain-rodriguez"]
ORDERINGS: tuple[Ordering, ...] = ("loduha-ravani", "jain-rodriguez")


def _lower(ordering: str) -> bool:
    if ordering not in ORDERINGS:
        raise ValueError(f"unknown ordering {ordering!r}; choose one of {', '.join(ORDERINGS)}")
    return ordering == "loduha-ravani"


def factor(M: np.ndarray, ordering: Ordering = "loduha-ravani") -> tuple[np.ndarray, np.ndarray]:
    """M = F diag(N) Fᵀ with F unit lower (``loduha-ravani``) or unit upper (``jain-rodriguez``).

    ``M`` may be a stack of matrices (..., n, n); then F is (..., n, n) and N (..., n).
    Raises ``numpy.linalg.LinAlgError`` when M is not positive definite.
    """
    if _lower(ordering):
        C = np.linalg.cholesky(M)  # M = C Cᵀ, C lower
    else:
        J = M[..., ::-1, ::-1]  # reversal turns the upper factorization into a lower one
        C = np.linalg.cholesky(J)[..., ::-1, ::-1]  # M = C Cᵀ, C upper
    d = np.diagonal(C, axis1=-2, axis2=-1).copy()
    return C / d[..., None, :], d * d


def _T(A: np.ndarray) -> np.ndarray:
    """Transpose of a matrix, or of each matrix of a stack."""
    return np.swapaxes(A, -1, -2)


def upsilon(F: np.ndarray, ordering: Ordering = "loduha-ravani") -> np.ndarray:
    """Υ = F⁻ᵀ, so that Υᵀ M Υ = N (eq. 4); unit upper for the paper's ordering."""
    _lower(ordering)
    return _T(np.linalg.inv(F))


def factor_rate(
    F: np.ndarray, N: np.ndarray, Mdot: np.ndarray, ordering: Ordering = "loduha-ravani"
) -> tuple[np.ndarray, np.ndarray]:
    """(Ḟ, Ṅ) from Ṁ, exactly: X = F⁻¹ Ṁ F⁻ᵀ, Ṅ = diag X, Ḟ = F · tri(X) · N⁻¹, where tri keeps
    the strictly lower (``loduha-ravani``) or strictly upper (``jain-rodriguez``) part."""
    F_inv = np.linalg.inv(F)
    X = F_inv @ Mdot @ _T(F_inv)
    tri = np.tril(X, -1) if _lower(ordering) else np.triu(X, 1)
    return F @ (tri / N[..., None, :]), np.diagonal(X, axis1=-2, axis2=-1).copy()


def upsilon_rate(Upsilon: np.ndarray, F_dot: np.ndarray) -> np.ndarray:
    """Υ̇ = −Υ Ḟᵀ Υ (the derivative of Υ = F⁻ᵀ)."""
    return -Upsilon @ _T(F_dot) @ Upsilon


def coriolis(M: np.ndarray, C: np.ndarray, Upsilon: np.ndarray, Upsilon_dot: np.ndarray) -> np.ndarray:
    """C(θ, u) = Υᵀ [M Υ̇ + C(θ, θ̇) Υ], eq. (5)."""
    return _T(Upsilon) @ (M @ Upsilon_dot + C @ Upsilon)


def quasi_velocities(Upsilon_inv: np.ndarray, v: np.ndarray) -> np.ndarray:
    """u = Υ⁻¹ θ̇, eq. (3)."""
    return (Upsilon_inv @ v[..., None])[..., 0]


def quasi_forces(Upsilon: np.ndarray, tau: np.ndarray, G: np.ndarray) -> np.ndarray:
    """π = Υᵀ (τ − G), eq. (6)."""
    return (_T(Upsilon) @ (tau - G)[..., None])[..., 0]


def quasi_kinetic_energy(N: np.ndarray, u: np.ndarray) -> np.ndarray:
    """½ N_k u_k², the kinetic energy carried by each quasi-velocity (eq. 7, Remark 2)."""
    return 0.5 * N * u * u


@dataclass(frozen=True)
class Factorization:
    """Everything eqs. (2)-(6) need at one state (θ, θ̇).

    Attributes are named after the paper: ``Upsilon`` (Υ), ``Upsilon_inv`` (Υ⁻¹ = Fᵀ),
    ``Upsilon_dot`` (Υ̇), ``N`` and ``N_dot`` (the diagonals of N and Ṅ), and ``F``, the unit
    triangular factor of M = F N Fᵀ.
    """

    ordering: str
    F: np.ndarray
    N: np.ndarray
    Upsilon: np.ndarray
    Upsilon_inv: np.ndarray
    Upsilon_dot: np.ndarray
    N_dot: np.ndarray


def factorize(M: np.ndarray, Mdot: np.ndarray, ordering: Ordering = "loduha-ravani") -> Factorization:
    """Υ, Υ⁻¹, N, Υ̇ and Ṅ from M(θ) and Ṁ(θ, θ̇) (eqs. 3-4 and their time derivative); M and
    Ṁ may be stacks of matrices (a whole run), and so are the attributes then."""
    F, N = factor(M, ordering)
    Upsilon = upsilon(F, ordering)
    F_dot, N_dot = factor_rate(F, N, Mdot, ordering)
    return Factorization(ordering, F, N, Upsilon, _T(F).copy(), upsilon_rate(Upsilon, F_dot), N_dot)
