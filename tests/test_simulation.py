"""Closed-loop simulations: RK4's order, the Lyapunov identity (15), and the paper's stated results."""

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin import run, simulate
from gvc_pin.controllers import GVC, Classical, Controller
from gvc_pin.dynamics import without_gravity
from gvc_pin.gvc import ORDERINGS
from gvc_pin.scenario import paper_scenario
from gvc_pin.simulate import SimulationDiverged

from paper_arm import unit_factor

PAPER_KD = 9.0  # eq. (17)


@pytest.fixture(scope="module")
def paper_runs(yasukawa):
    return run(yasukawa, paper_scenario())


class ZeroTorque(Controller):
    name = "zero"

    def torque(self, ws, t, q, v, ref):
        return np.zeros(self.model.nv)


def test_result_layout(paper_runs):
    for name, r in paper_runs.items():
        assert r.controller == name
        assert len(r.t) == 601 and r.t[0] == 0.0 and r.t[-1] == 3.0
        np.testing.assert_allclose(np.diff(r.t), 0.005, rtol=1e-9)
        for arr in (r.q, r.v, r.q_des, r.v_des, r.tau, r.e):
            assert arr.shape == (601, 3)
        # the paper's quintic written out here: θ_d = θi + (θf − θi)(10x³ − 15x⁴ + 6x⁵), x = t / t_f
        x = np.clip(r.t, 0, 1)[:, None]
        qi, qf = np.array([np.pi / 3, np.pi, -np.pi / 2]), np.array([-2 * np.pi / 3, 0.0, np.pi / 2])
        q_des = qi + (qf - qi) * (10 * x**3 - 15 * x**4 + 6 * x**5)
        v_des = (qf - qi) * (30 * x**2 - 60 * x**3 + 30 * x**4)
        np.testing.assert_allclose(r.e_norm, np.linalg.norm(q_des - r.q, axis=1), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(r.ev_norm, np.linalg.norm(v_des - r.v, axis=1), rtol=1e-12, atol=1e-12)
    assert paper_runs["classical"].u is None
    np.testing.assert_allclose(paper_runs["classical"].q[0], np.array(paper_scenario().start) + 0.2)


def test_rk4_is_fourth_order(yasukawa):
    """τ = 0 and no gravity: the energy drift of RK4 falls ~16x when h is halved."""
    model = without_gravity(yasukawa.model)
    ctrl = ZeroTorque(model, paper_scenario().make_trajectory())
    q0, v0 = np.array([0.3, 1.0, -0.5]), np.array([2.0, -1.0, 1.5])
    drift = []
    for h in (0.02, 0.01, 0.005):
        r = simulate(model, ctrl, q0, v0, duration=1.0, dt=h)
        drift.append(abs(r.kinetic_energy[-1] - r.kinetic_energy[0]))
    ratios = np.array(drift[:-1]) / np.array(drift[1:])
    assert np.all((ratios > 14) & (ratios < 18)), ratios


def _lyapunov_check(result, model, K_D, Lambda, gain):
    """V = ½ sᵀ M s (= ½ s_uᵀ N s_u) has dV/dt = −sᵀ K s; dV/dt by central differences."""
    data = model.createData()
    s = (result.v_des - result.v) + Lambda * result.e
    M = np.array([pin.crba(model, data, q) for q in result.q])
    V = 0.5 * np.einsum("ti,tij,tj->t", s, M, s)
    dV = np.gradient(V, result.t)
    rate = -np.array([si @ gain(Mi) @ si for si, Mi in zip(s, M, strict=True)])
    inner = slice(2, -2)
    scale = np.abs(rate[inner]).max()
    np.testing.assert_allclose(dV[inner], rate[inner], atol=2e-3 * scale)
    return V


@pytest.mark.parametrize("ordering", ORDERINGS)
def test_lyapunov_gvc_equation_15(yasukawa, ordering):
    """Along a GVC run d/dt(½ s_uᵀ N s_u) = −s_uᵀ K_D s_u, with s_u = Υ⁻¹ s and N, Υ from a
    Cholesky factorization computed here."""
    sc = paper_scenario().with_(dt=0.001, duration=1.5)
    model = yasukawa.model
    q0, v0 = sc.initial_state(model)
    r = simulate(model, GVC(model, sc.make_trajectory(), PAPER_KD, sc.lam, ordering), q0, v0, sc.duration, sc.dt)
    K = np.diag(np.full(3, PAPER_KD))

    def gain(M):
        F = unit_factor(M, ordering)[0]  # M = F N Fᵀ, Υ = F⁻ᵀ, Υ⁻¹ = Fᵀ
        return F @ K @ F.T

    # ½ s_uᵀ N s_u evaluated through the recorded u-space quantities agrees with ½ sᵀ M s
    s = (r.v_des - r.v) + sc.lam * r.e
    data = model.createData()
    for k in (0, 300, 1200):
        M = pin.crba(model, data, r.q[k])
        F, N = unit_factor(M, ordering)
        np.testing.assert_allclose(r.N[k], N, rtol=1e-12)
        s_u = F.T @ s[k]
        assert 0.5 * s_u @ (r.N[k] * s_u) == pytest.approx(0.5 * s[k] @ M @ s[k])
    V = _lyapunov_check(r, model, PAPER_KD, sc.lam, gain)
    assert np.all(np.diff(V) <= 1e-12)


def test_lyapunov_classical(yasukawa):
    """Along a classical run d/dt(½ sᵀ M s) = −sᵀ K_D s (Slotine and Li)."""
    sc = paper_scenario().with_(dt=0.001, duration=1.5)
    model = yasukawa.model
    q0, v0 = sc.initial_state(model)
    r = simulate(model, Classical(model, sc.make_trajectory(), PAPER_KD, sc.lam), q0, v0, sc.duration, sc.dt)
    V = _lyapunov_check(r, model, PAPER_KD, sc.lam, lambda M: np.diag(np.full(3, PAPER_KD)))
    assert np.all(np.diff(V) <= 1e-12)


def test_paper_results(paper_runs):
    """Section 4: after some time the GVC errors tend to zero faster than the CL ones (Fig. 2d,
    3a); kinetic energy is reduced faster with GVC after t_f (Fig. 4d); ‖Υ⁻¹‖₂ > 1 all the time
    (Fig. 4a)."""
    cl, gvc = paper_runs["classical"], paper_runs["gvc"]
    late = cl.t >= 1.5
    assert np.all(gvc.e_norm[late] < cl.e_norm[late])
    assert np.all(gvc.kinetic_energy[late] < cl.kinetic_energy[late])
    assert np.all(gvc.yinv_norm > 1)
    # both converge: the error falls by orders of magnitude by t = 3 s
    assert gvc.e_norm[-1] < 1e-2 * gvc.e_norm[0] and cl.e_norm[-1] < 1e-2 * cl.e_norm[0]


def test_gvc_records_quasi_velocities(paper_runs, yasukawa):
    """u = Υ⁻¹ θ̇ has u_N = θ̇_N (paper ordering), and Σ ½ N_k u_k² is the kinetic energy."""
    gvc = paper_runs["gvc"]
    np.testing.assert_array_equal(gvc.u[:, -1], gvc.v[:, -1])
    np.testing.assert_allclose(gvc.quasi_kinetic_energy.sum(axis=1), gvc.kinetic_energy, rtol=1e-10, atol=1e-12)
    data = yasukawa.model.createData()
    np.testing.assert_allclose(gvc.N[:, 0], [pin.crba(yasukawa.model, data, q)[0, 0] for q in gvc.q], rtol=1e-13)


def test_sampled_mode_holds_the_torque_and_differs_by_o_h(yasukawa):
    sc = paper_scenario().with_(duration=1.0)
    cont = run(yasukawa, sc)["gvc"]
    samp = run(yasukawa, sc.with_(sampled=True))["gvc"]
    assert samp.sampled and not cont.sampled
    diff = np.abs(samp.q - cont.q).max()
    assert 1e-6 < diff < 5e-2
    # halving h roughly halves the gap (zero-order hold is first order)
    cont2 = run(yasukawa, sc.with_(dt=0.0025))["gvc"]
    samp2 = run(yasukawa, sc.with_(dt=0.0025, sampled=True))["gvc"]
    ratio = diff / np.abs(samp2.q - cont2.q).max()
    assert 1.5 < ratio < 2.6


def test_divergence_names_time_and_joint(yasukawa):
    sc = paper_scenario().with_(dt=0.2, kd=1e4, lam=1e3)
    with pytest.raises(SimulationDiverged, match=r"diverged at t = .* in joint 'joint\d'"):
        run(yasukawa, sc)


def test_recorded_gvc_coriolis_satisfies_the_first_order_equations(paper_runs, yasukawa):
    """Eq. (2) along the recorded GVC run: N u̇ + C(θ, u) u = π = Υᵀ(τ − G), with u̇ from
    central differences of the recorded u and Υ, G computed here."""
    gvc = paper_runs["gvc"]
    model, data = yasukawa.model, yasukawa.model.createData()
    k = np.arange(20, 180, 7)  # inside the motion, away from t = 0 and t_f
    u_dot = (gvc.u[k + 1] - gvc.u[k - 1]) / (2 * gvc.dt)
    for i, j in enumerate(k):
        Lc = np.linalg.cholesky(pin.crba(model, data, gvc.q[j]))
        Y = np.linalg.inv((Lc / np.diag(Lc)).T)
        pi = Y.T @ (gvc.tau[j] - pin.computeGeneralizedGravity(model, data, gvc.q[j]))
        lhs = gvc.N[j] * u_dot[i] + gvc.C_u[j] @ gvc.u[j]
        np.testing.assert_allclose(lhs, pi, atol=2e-3 * np.abs(pi).max())


def _euler(stage, integrate, tk, tn, q, v, a1, refs, x=None, x1=None):
    """Explicit Euler, written here: θ⁺ = θ ⊕ h θ̇, θ̇⁺ = θ̇ + h θ̈(t_k)."""
    h = tn - tk
    return integrate(q, h * v), v + h * a1, None if x is None else x + h * x1


def test_a_registered_integrator_is_the_one_the_loop_steps_with(yasukawa, monkeypatch):
    """A stepper registered in STEPPERS and named by the conditions is the integrator: each
    recorded row is one Euler step of θ̈ = ABA(θ, θ̇, τ) from the row before (computed here); the
    same run with RK4 is not. Runs of a batch must share one integrator."""
    from gvc_pin.batch import simulate_batch
    from gvc_pin.engine import stepper
    from gvc_pin.simulate import Conditions

    monkeypatch.setitem(stepper.STEPPERS, "euler", _euler)
    model = yasukawa.model
    data = model.createData()
    sc = paper_scenario()
    q0 = np.array([np.pi / 3, np.pi, -np.pi / 2]) + 0.2
    law = Classical(model, sc.make_trajectory(), PAPER_KD, sc.lam)
    args = (model, law, q0, None, 0.05, 0.005)
    euler = simulate(*args, conditions=Conditions(integrator="euler"))
    rk4 = simulate(*args)
    h = 0.005
    for k in range(len(euler.t) - 1):
        a = pin.aba(model, data, euler.q[k], euler.v[k], euler.tau[k])
        np.testing.assert_allclose(euler.q[k + 1], euler.q[k] + h * euler.v[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(euler.v[k + 1], euler.v[k] + h * a, rtol=0, atol=1e-9)
    assert np.abs(rk4.v[1:] - euler.v[1:]).max() > 1e-6
    with pytest.raises(ValueError, match="unknown integrator 'midpoint'; choose from rk4, euler"):
        simulate(*args, conditions=Conditions(integrator="midpoint"))
    with pytest.raises(ValueError, match="share one integrator"):
        simulate_batch(model, [law, law], np.array([q0, q0]), duration=0.05,
                       conditions=[Conditions(), Conditions(integrator="euler")])  # fmt: skip
