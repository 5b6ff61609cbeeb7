"""Rigid-body dynamics from Pinocchio, eq. (1): M(θ) θ̈ + C(θ, θ̇) θ̇ + G(θ) = τ.

Each function is one Pinocchio algorithm on (model, data): CRBA for M, the Coriolis matrix
for C, the generalized gravity for G, ABA for the forward dynamics. Results are copies, so
they stay valid after the next call on the same data.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """M(θ) by CRBA, symmetric (property P1)."""
    return pin.crba(model, data, q)


def coriolis_matrix(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(θ, θ̇), the Christoffel-consistent Coriolis matrix, so that Ṁ = C + Cᵀ (P4)."""
    return pin.computeCoriolisMatrix(model, data, q, v).copy()


def gravity(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """G(θ), the generalized gravity."""
    return pin.computeGeneralizedGravity(model, data, q).copy()


def mass_matrix_derivative(C: np.ndarray) -> np.ndarray:
    """Ṁ = C + Cᵀ (property P4), exact for the Christoffel-consistent C (or a stack of them)."""
    return C + np.swapaxes(C, -1, -2)


def forward_dynamics(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """θ̈ = M⁻¹(τ − C θ̇ − G) by the articulated-body algorithm (ABA)."""
    return pin.aba(model, data, q, v, tau)


def joint_torque(damping: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """τ − D θ̇: the torque the joints feel, the motor torque less the viscous joint damping D
    (``model.damping``, from the URDF's ``<dynamics damping>``), which ABA does not apply."""
    return tau - damping * v


def without_gravity(model: pin.Model) -> pin.Model:
    """A copy of ``model`` with zero gravity (for the quadratic-form tricks of the controllers)."""
    model0 = pin.Model(model)
    model0.gravity.linear = np.zeros(3)
    return model0
