"""The GVC factorization, eqs. (2)-(7), against its defining identities and finite differences."""

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin.dynamics import coriolis_matrix, gravity, mass_matrix, mass_matrix_derivative
from gvc_pin.gvc import ORDERINGS, coriolis, factor, factorize, quasi_forces, quasi_kinetic_energy, quasi_velocities


def _state(rng, n=3):
    return rng.uniform(-np.pi, np.pi, n), rng.uniform(-3, 3, n)


def _fac(model, data, q, v, ordering):
    M = mass_matrix(model, data, q)
    return M, factorize(M, mass_matrix_derivative(coriolis_matrix(model, data, q, v)), ordering)


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_upsilon_diagonalizes_the_mass_matrix(yasukawa, rng, ordering):
    """Eq. (4): Υᵀ M Υ = N diagonal; Υ⁻¹ Υ = I."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(20):
        M, f = _fac(model, data, *_state(rng), ordering)
        np.testing.assert_allclose(f.Upsilon.T @ M @ f.Upsilon, np.diag(f.N), atol=1e-12)
        np.testing.assert_allclose(f.Upsilon_inv @ f.Upsilon, np.eye(3), atol=1e-12)
        assert np.all(f.N > 0)


def test_paper_ordering_is_unit_upper_with_n1_equal_m11(yasukawa, rng):
    """Loduha-Ravani: Υ unit upper, N_1 = M_11, u_N = θ̇_N, and u_1 carries the couplings."""
    model, data = yasukawa.model, yasukawa.model.createData()
    q, v = _state(rng)
    M, f = _fac(model, data, q, v, "loduha-ravani")
    np.testing.assert_array_equal(np.tril(f.Upsilon, -1), 0)
    np.testing.assert_array_equal(np.diag(f.Upsilon), 1)
    assert f.N[0] == pytest.approx(M[0, 0], rel=1e-14)
    u = quasi_velocities(f.Upsilon_inv, v)
    assert u[-1] == v[-1]
    assert u[0] != pytest.approx(v[0])


def test_mirror_ordering_is_pinocchios_tree_sparse_cholesky(yasukawa, rng):
    """Jain-Rodriguez: M = U N Uᵀ with U unit upper, as pinocchio.cholesky.decompose computes it."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        M, f = _fac(model, data, q, v, "jain-rodriguez")
        pin.crba(model, data, q)
        pin.cholesky.decompose(model, data)
        np.testing.assert_allclose(f.F, data.U, atol=1e-12)
        np.testing.assert_allclose(f.N, data.D, rtol=1e-12)
        np.testing.assert_array_equal(np.triu(f.Upsilon, 1), 0)
        assert f.N[-1] == pytest.approx(M[-1, -1], rel=1e-14)


def test_orderings_are_different_factorizations(yasukawa, rng):
    model, data = yasukawa.model, yasukawa.model.createData()
    q, v = _state(rng)
    _, lr = _fac(model, data, q, v, "loduha-ravani")
    _, jr = _fac(model, data, q, v, "jain-rodriguez")
    assert not np.allclose(lr.N, jr.N)


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_upsilon_dot_and_n_dot_match_central_differences(yasukawa, rng, ordering):
    """Exact Υ̇ and Ṅ from Ṁ = C + Cᵀ against central differences along θ(t) = θ + t θ̇."""
    model, data = yasukawa.model, yasukawa.model.createData()
    eps = 1e-6
    for _ in range(10):
        q, v = _state(rng)
        _, f = _fac(model, data, q, v, ordering)
        Fp, Np = factor(mass_matrix(model, data, q + eps * v), ordering)
        Fm, Nm = factor(mass_matrix(model, data, q - eps * v), ordering)
        Yp, Ym = np.linalg.inv(Fp.T), np.linalg.inv(Fm.T)
        np.testing.assert_allclose(f.Upsilon_dot, (Yp - Ym) / (2 * eps), atol=1e-6)
        np.testing.assert_allclose(f.N_dot, (Np - Nm) / (2 * eps), atol=1e-6)


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_kinetic_energy_in_quasi_velocities(yasukawa, rng, ordering):
    """Eq. (7): ½ θ̇ᵀ M θ̇ = ½ uᵀ N u = Σ ½ N_k u_k²."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        M, f = _fac(model, data, q, v, ordering)
        u = quasi_velocities(f.Upsilon_inv, v)
        assert quasi_kinetic_energy(f.N, u).sum() == pytest.approx(0.5 * v @ M @ v, rel=1e-12)
        assert quasi_kinetic_energy(f.N, u).sum() == pytest.approx(pin.computeKineticEnergy(model, data, q, v))


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_first_order_equations_of_motion(yasukawa, rng, ordering):
    """Eq. (2): N u̇ + C(θ, u) u = π along the true motion (ABA), with u̇ from finite differences
    of u = Υ⁻¹(θ) θ̇ and π = Υᵀ(τ − G) (eq. 6)."""
    model, data = yasukawa.model, yasukawa.model.createData()
    eps = 1e-6
    for _ in range(10):
        q, v = _state(rng)
        tau = rng.normal(scale=50, size=3)
        a = pin.aba(model, data, q, v, tau)
        M, f = _fac(model, data, q, v, ordering)

        def u_of(dt, q=q, v=v, a=a):
            F, _ = factor(mass_matrix(model, data, q + dt * v + 0.5 * dt**2 * a), ordering)
            return F.T @ (v + dt * a)

        u_dot = (u_of(eps) - u_of(-eps)) / (2 * eps)
        C_u = coriolis(M, coriolis_matrix(model, data, q, v), f.Upsilon, f.Upsilon_dot)
        u = quasi_velocities(f.Upsilon_inv, v)
        pi = quasi_forces(f.Upsilon, tau, gravity(model, data, q))
        np.testing.assert_allclose(f.N * u_dot + C_u @ u, pi, atol=1e-6 * np.abs(pi).max())


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_n_dot_minus_2c_u_is_skew_symmetric(yasukawa, rng, ordering):
    """The GVC counterpart of (P3), used in the proof (15): Ṅ − 2 C(θ, u) is skew-symmetric."""
    model, data = yasukawa.model, yasukawa.model.createData()
    for _ in range(10):
        q, v = _state(rng)
        M, f = _fac(model, data, q, v, ordering)
        S = np.diag(f.N_dot) - 2 * coriolis(M, coriolis_matrix(model, data, q, v), f.Upsilon, f.Upsilon_dot)
        np.testing.assert_allclose(S, -S.T, atol=1e-10)


def test_factor_rejects_a_matrix_that_is_not_positive_definite():
    with pytest.raises(np.linalg.LinAlgError):
        factor(np.array([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(ValueError, match="ordering"):
        factor(np.eye(2), "cholesky")
