"""Properties (P1)-(P4) of the dynamics from Pinocchio, against finite differences."""

import numpy as np
import pinocchio as pin

from gvc_pin.dynamics import coriolis_matrix, forward_dynamics, gravity, mass_matrix, mass_matrix_derivative


def _state(rng, n=3):
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)


def test_mass_matrix_is_symmetric_positive_definite(yasukawa, rng):
    data = yasukawa.model.createData()
    for _ in range(20):
        M = mass_matrix(yasukawa.model, data, rng.uniform(-np.pi, np.pi, 3))
        np.testing.assert_array_equal(M, M.T)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mass_matrix_derivative_is_c_plus_c_transpose(yasukawa, rng):
    """(P4) Ṁ = C + Cᵀ, with Ṁ from central differences of CRBA along θ̇."""
    model, data = yasukawa.model, yasukawa.model.createData()
    eps = 1e-6
    for _ in range(10):
        q, v = _state(rng)
        fd = (mass_matrix(model, data, q + eps * v) - mass_matrix(model, data, q - eps * v)) / (2 * eps)
        np.testing.assert_allclose(mass_matrix_derivative(coriolis_matrix(model, data, q, v)), fd, atol=1e-7)


def test_mdot_minus_2c_is_skew_symmetric(yasukawa, rng):
    """(P3) xᵀ(½Ṁ − C)x = 0, with Ṁ from central differences of CRBA along θ̇."""
    model, data = yasukawa.model, yasukawa.model.createData()
    eps = 1e-6
    for _ in range(10):
        q, v = _state(rng)
        C = coriolis_matrix(model, data, q, v)
        Mdot = (mass_matrix(model, data, q + eps * v) - mass_matrix(model, data, q - eps * v)) / (2 * eps)
        S = Mdot - 2 * C
        np.testing.assert_allclose(S, -S.T, atol=1e-7)
        x = rng.normal(size=3)
        assert abs(x @ S @ x) < 1e-7 * np.abs(S).max() + 1e-9


def test_equation_of_motion_matches_rnea(yasukawa, rng):
    """Eq. (1): M θ̈ + C θ̇ + G = τ, each term from its own Pinocchio algorithm."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        a = rng.normal(size=3)
        lhs = mass_matrix(model, data, q) @ a + coriolis_matrix(model, data, q, v) @ v + gravity(model, data, q)
        np.testing.assert_allclose(lhs, pin.rnea(model, data, q, v, a), atol=1e-10)


def test_coriolis_matrix_is_christoffel_consistent(yasukawa, rng):
    """C(θ, v) w = C(θ, w) v: C comes from Christoffel symbols, symmetric in the velocity slots.

    This is what lets the controllers form C(θ, θ̇) θ̇_r from two RNEA calls.
    """
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        w = rng.normal(size=3)
        np.testing.assert_allclose(
            coriolis_matrix(model, data, q, v) @ w, coriolis_matrix(model, data, q, w) @ v, atol=1e-10
        )


def test_forward_dynamics_inverts_the_equation_of_motion(yasukawa, rng):
    """ABA's θ̈ solves M θ̈ = τ − C θ̇ − G with M, C, G from their own algorithms."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        tau = rng.normal(scale=50, size=3)
        M, C, G = mass_matrix(model, data, q), coriolis_matrix(model, data, q, v), gravity(model, data, q)
        np.testing.assert_allclose(
            forward_dynamics(model, data, q, v, tau), np.linalg.solve(M, tau - C @ v - G), atol=1e-9
        )
