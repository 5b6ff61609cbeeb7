"""Oracles the loops cannot be checked against each other for (issue 17, item 6): each test computes
its fact a second way here (one RK4 step of the plant, a law on dense M, C, G, a run of gvc-sim
alone, a statistic of many draws) and names, in its docstring, the mutation of the library it was
seen to catch (applied by hand, the test failing, then reverted)."""

import shutil

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

from gvc_pin import Conditions, simulate
from gvc_pin import plant as plants
from gvc_pin.batch import simulate_batch
from gvc_pin.cli import main as gvc_sim
from gvc_pin.controllers import make_controller
from gvc_pin.scenario import controllers_of, paper_scenario, run
from gvc_pin.study.execute import execute
from gvc_pin.study.runner import run_points
from gvc_pin.study.spec import read
from gvc_pin.study.store import part_files, write_part

from conftest import YASUKAWA

DT = 0.005
REL = 1e-9
"""A run of a batch against the same run alone (abaInParallel against pin.aba, numpy's Cholesky
against LAPACK's): some 1e-13 of each quantity apart; REL leaves room and no more."""


# --- the plant, one RK4 step written here ------------------------------------------------------


def _rk4_step(model, q, v, h, torque, x=None, rate=None):
    """One classical RK4 step of θ̈ = ABA(θ, θ̇, τ_joint) (and ẋ = rate, a controller state), written
    here: ``torque(stage, q, v, x)`` is the torque the joints feel at stage 0..3 (times t, t + h/2,
    t + h/2, t + h); positions advance by ``pin.integrate``."""
    data = model.createData()
    x = np.zeros(0) if x is None else x

    def f(stage, qs, vs, xs):
        a = pin.aba(model, data, qs, vs, torque(stage, qs, vs, xs))
        return a, (np.zeros(0) if rate is None else rate(stage, qs, vs, xs))

    a1, x1 = f(0, q, v, x)
    q2, v2, y2 = pin.integrate(model, q, 0.5 * h * v), v + 0.5 * h * a1, x + 0.5 * h * x1
    a2, x2 = f(1, q2, v2, y2)
    q3, v3, y3 = pin.integrate(model, q, 0.5 * h * v2), v + 0.5 * h * a2, x + 0.5 * h * x2
    a3, x3 = f(2, q3, v3, y3)
    q4, v4, y4 = pin.integrate(model, q, h * v3), v + h * a3, x + h * x3
    a4, x4 = f(3, q4, v4, y4)
    return (
        pin.integrate(model, q, h / 6 * (v + 2 * (v2 + v3) + v4)),
        v + h / 6 * (a1 + 2 * (a2 + a3) + a4),
        x + h / 6 * (x1 + 2 * (x2 + x3) + x4),
    )


def _assert_rows_follow_the_plant(model, r, damping=None, tol=1e-10):
    """Every recorded row k + 1 is one RK4 step of the plant from row k with row k's applied
    torque held (a held schedule, every step recorded): θ̈ = ABA(θ, θ̇, τ − D θ̇)."""
    D = np.zeros(model.nv) if damping is None else damping
    assert r.record_every == 1
    for k in range(len(r.t) - 1):
        tau = r.tau[k]
        q1, v1, _ = _rk4_step(model, r.q[k], r.v[k], r.t[k + 1] - r.t[k], lambda i, q, v, x, tau=tau: tau - D * v)
        np.testing.assert_allclose(r.q[k + 1], q1, rtol=0, atol=tol, err_msg=f"q, row {k + 1}")
        np.testing.assert_allclose(r.v[k + 1], v1, rtol=0, atol=tol * max(1.0, np.abs(v1).max()), err_msg=f"v {k + 1}")


def _stack(x, n):
    return np.tile(np.asarray(x, dtype=float), (n, 1))


@pytest.mark.parametrize("batched", [False, True], ids=["alone", "batched"])
def test_sensor_noise_reaches_the_law_and_never_the_plant(yasukawa, batched):
    """Sensor noise at 100 Hz (a hold of 2 steps), every step recorded: each recorded row is one RK4
    step of the exact plant from the row before with its recorded torque held (computed here), and
    the torque is not the law at the true state (the noise did reach the controller).

    Mutation caught (first written against the loops before engine/; the same faults there): the
    noise added to the plant's state instead of the state read (engine/loop.py's held step
    integrating from ``b.read(q, v)``, single and batched alike); and the noise dropped (the law
    reading the true state)."""
    model, sc = yasukawa.model, paper_scenario()
    q0, v0 = sc.initial_state(model)
    ctrl = make_controller("gvc", model, sc.make_trajectory())
    cond = Conditions(noise_q=2e-3, noise_v=2e-2, seed=5, control_every=2)
    if batched:
        other = make_controller("gvc", model, sc.make_trajectory(), kd=15.0)
        out = simulate_batch(model, [ctrl, other], _stack(q0, 2), _stack(v0, 2), 0.1, DT,
                             conditions=[cond, Conditions(noise_q=1e-3, seed=8, control_every=2)])  # fmt: skip
        r = out.results[0]
    else:
        r = simulate(model, ctrl, q0, v0, duration=0.1, dt=DT, conditions=cond)
    assert r.success and len(r.t) == 21
    _assert_rows_follow_the_plant(model, r)
    clean = [ctrl.evaluate(r.t[k], r.q[k], r.v[k]) for k in range(0, len(r.t), 2)]
    assert min(np.abs(c - tau).max() for c, tau in zip(clean, r.tau[::2], strict=True)) > 1e-3


# --- a batched law on a damped model -----------------------------------------------------------

DAMPING = np.array([4.0, 6.0, 2.5])
"""Joint damping D (N m s/rad) of the damped copy of the paper's arm: the joints feel τ − D θ̇."""


def _damped(model):
    out = pin.Model(model)
    out.damping = DAMPING.copy()
    return out


def _lower_unit_factor_gain(M, K_D):
    """F K_D Fᵀ for M = F N Fᵀ, F unit lower triangular (the paper's ordering), from numpy's
    Cholesky factor L = F N^½."""
    L = np.linalg.cholesky(M)
    F = L / np.diag(L)
    return F @ np.diag(K_D) @ F.T


def _law_by_hand(name, model, c, t, q, v):
    """The law of ``name`` at (t, q, v) on dense M, C, G of ``model`` (its damping compensated by
    D θ̇, as the model-based laws do): classical M θ̈_r + C θ̇_r + G + D θ̇ + K_D s, GVC with
    F K_D Fᵀ s, computed torque M(θ̈_d + 2Λθ̃̇ + Λ²θ̃) + C θ̇ + G + D θ̇."""
    data = model.createData()
    q_d, v_d, a_d = c.trajectory(t)
    e, ev = q_d - q, v_d - v
    K_D, Lam = np.asarray(c.K_D), np.asarray(c.Lambda)
    s, v_r, a_r = ev + Lam * e, v_d + Lam * e, a_d + Lam * ev
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    G = pin.computeGeneralizedGravity(model, data, q).copy()
    D = model.damping * v
    if name == "computed-torque":
        return M @ (a_d + 2 * Lam * ev + Lam**2 * e) + C @ v + G + D
    gain = np.diag(K_D) if name == "classical" else _lower_unit_factor_gain(M, K_D)
    return M @ a_r + C @ v_r + G + D + gain @ s


@pytest.mark.parametrize("name", ["classical", "gvc", "computed-torque"])
def test_a_batched_law_on_a_damped_model_is_the_law_by_hand_and_the_run_alone(yasukawa, name):
    """Three runs (own gains, offsets) of one law on the paper's arm with joint damping, continuous:
    every recorded torque is the law computed here on dense M, C, G with + D θ̇ (to 1e-9 of its
    scale), and every run equals the same run alone.

    Mutation caught: the batched laws' damping term dropped (``BatchedLaw.compensated`` returning
    τ unchanged), and the batched plant taken as undamped (``engine.backends.direct`` returning True)."""
    model = _damped(yasukawa.model)
    sc = paper_scenario().with_(duration=0.25)
    gains = [(9.0, 12.0, 0.2), (5.0, 8.0, -0.1), (15.0, 14.0, 0.3)]
    ctrls, starts = [], []
    for kd, lam, offset in gains:
        s = sc.with_(kd=kd, lam=lam, offset=offset)
        ctrls.append(controllers_of(model, s, (name,))[name])
        starts.append(s.initial_state(model)[0])
    batch = simulate_batch(model, ctrls, np.array(starts), None, sc.duration, DT)
    assert all(r.success for r in batch.results)
    for c, q0, r in zip(ctrls, starts, batch.results, strict=True):
        for k in range(0, len(r.t), 5):
            expected = _law_by_hand(name, model, c, r.t[k], r.q[k], r.v[k])
            np.testing.assert_allclose(r.tau[k], expected, rtol=0, atol=1e-9 * np.abs(expected).max())
        alone = simulate(model, c, q0, None, sc.duration, DT)
        for field in ("q", "v", "tau"):
            a, b = getattr(r, field), getattr(alone, field)
            np.testing.assert_allclose(a, b, rtol=0, atol=REL * max(1.0, np.abs(b).max()), err_msg=field)
    # the damping is felt: the same law on the undamped model gives another torque
    undamped = controllers_of(yasukawa.model, sc.with_(kd=9.0, lam=12.0, offset=0.2), (name,))[name]
    r0 = batch.results[0]
    assert np.abs(undamped.evaluate(r0.t[10], r0.q[10], r0.v[10]) - r0.tau[10]).max() > 1e-2


@pytest.mark.parametrize("batched", [False, True], ids=["alone", "batched"])
def test_a_damped_plant_feels_the_torque_less_d_times_the_velocity(yasukawa, batched):
    """Held torques on the damped arm, every step recorded: each row is one RK4 step of
    ABA(θ, θ̇, τ − D θ̇) computed here from the row before.

    Mutation caught: the plant's damping dropped in the batched loop (``engine.backends.direct``
    returning True) or in the single one (``Plant.joint_torque`` returning τ)."""
    model = _damped(yasukawa.model)
    sc = paper_scenario()
    q0, _ = sc.initial_state(model)
    ctrl = make_controller("classical", model, sc.make_trajectory())
    if batched:
        r = simulate_batch(model, [ctrl, ctrl], _stack(q0, 2), None, 0.1, DT, sampled=True).results[1]
    else:
        r = simulate(model, ctrl, q0, None, 0.1, DT, sampled=True)
    _assert_rows_follow_the_plant(model, r, DAMPING)
    assert np.abs(DAMPING * r.v).max() > 0.5  # the damping torque matters here


# --- adaptive laws: armature, torque limits ----------------------------------------------------

ARMATURE = (0.4, 0.25, 0.1)


def _with_parameters(model, p, armature=None):
    out = pin.Model(model)
    for k in range(1, out.njoints):
        out.inertias[k] = pin.Inertia.FromDynamicParameters(p[10 * (k - 1) : 10 * k])
    if armature is not None:
        out.armature = np.asarray(armature, dtype=float)
    return out


def _parameters(model):
    return np.concatenate([model.inertias[k].toDynamicParameters() for k in range(1, model.njoints)])


def _feedforward(model, armature, q, v, v_r, a_r):
    """(M + diag(armature)) θ̈_r + C θ̇_r + G with M, C, G of ``model`` (its bodies alone, no armature)."""
    bare = pin.Model(model)
    bare.armature = np.zeros(model.nv)
    data = bare.createData()
    M = pin.crba(bare, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T + np.diag(armature)
    return M, M @ a_r + pin.computeCoriolisMatrix(bare, data, q, v) @ v_r + pin.computeGeneralizedGravity(bare, data, q)


@pytest.mark.parametrize("name", ["adaptive", "adaptive-gvc"])
def test_the_adaptive_laws_count_the_armature_as_known_inertia(yasukawa, name):
    """On the paper's arm with armature (the motors' reflected inertia, in the controllers' model):
    for estimates â near the nominal bodies, τ = (M̂ + diag(armature)) θ̈_r + Ĉ θ̇_r + Ĝ + K s with
    M̂, Ĉ, Ĝ of bodies â computed here (K = K_D, or F̂ K_D F̂ᵀ of M̂ + diag(armature)), and the update
    is Γ Yᵀ s with Y the feedforward's derivative in â (finite differences here: the armature,
    known, is no estimated parameter); a run with Γ = 0 is the classical law's run.

    Mutation caught: the armature term of the adaptive laws dropped (``tau += self.model.armature
    * a_r`` removed in ``AdaptiveBase.torque_and_rate``) or counted twice."""
    robot = paper_scenario().with_(armature=ARMATURE).on(yasukawa)
    model, arm = robot.model, np.array(ARMATURE)
    sc = paper_scenario().with_(armature=ARMATURE, duration=0.5, gamma=0.0)
    traj = sc.make_trajectory()
    c = make_controller(name, model, traj, kd=(9.0, 7.0, 5.0), lam=(12.0, 10.0, 8.0), gamma=0.3)
    rng = np.random.default_rng(17)
    nominal = _parameters(model)
    for _ in range(3):
        t, q, v = rng.uniform(0, 1.5), rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        a_hat = c.project(nominal * rng.uniform(0.9, 1.1, nominal.size))  # an estimate the law accepts
        q_d, v_d, a_d = traj(t)
        e, ev = q_d - q, v_d - v
        s, v_r, a_r = ev + c.Lambda * e, v_d + c.Lambda * e, a_d + c.Lambda * ev
        hat = _with_parameters(model, a_hat)
        M, ff = _feedforward(hat, arm, q, v, v_r, a_r)
        gain = np.diag(c.K_D) if name == "adaptive" else _lower_unit_factor_gain(M, c.K_D)
        tau, rate = c.torque_and_rate(c.workspace(), t, q, v, (q_d, v_d, a_d), a_hat)
        expected = ff + gain @ s
        np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
        step = 1e-6 * np.maximum(np.abs(a_hat), 1e-3)
        Y = np.column_stack(
            [(_feedforward(_with_parameters(model, a_hat + d), arm, q, v, v_r, a_r)[1] - ff) / d.max()
             for d in np.diag(step)]
        )  # fmt: skip
        expected_rate = c.Gamma @ (Y.T @ s)
        np.testing.assert_allclose(rate, expected_rate, rtol=0, atol=1e-5 * np.abs(expected_rate).max())
    res = run(robot, sc, ("classical", "adaptive"))
    np.testing.assert_allclose(res["adaptive"].tau, res["classical"].tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["adaptive"].q, res["classical"].q, rtol=0, atol=1e-12)


def test_a_held_adaptive_law_holds_its_estimate_rate_over_the_control_period(yasukawa):
    """A sampled controller (the law every second 1 ms RK4 step, zero-order hold) holds its torque
    and its estimate's rate â̇ = Γ Yᵀ s over the period: every recorded â[k+1] is â[k] + h â̇_m,
    projected, where â̇_m is the law's rate, computed here, at the period's start m (k rounded
    down to even), and the command is the law at m.

    Mutation caught: the held estimate advanced by half its step (``x + 0.5 * (tn - tk) * xd``
    in engine/loop.py's held step), which the rest of the suite let through."""
    model, sc = yasukawa.model, paper_scenario()
    ctrl = make_controller("adaptive", model, sc.make_trajectory(), gamma=0.05)
    q0, v0 = sc.initial_state(model)
    r = simulate(model, ctrl, q0, v0, 0.1, 0.001, conditions=Conditions(control_every=2))  # 500 Hz: stable
    assert r.success
    a_hat = r.recorded["a_hat"].values
    assert np.abs(a_hat[-1] - a_hat[0]).max() > 1e-4  # the estimate moves
    ws = ctrl.workspace()
    for k in range(len(r.t) - 1):
        m = k - k % 2
        tau_m, rate_m = ctrl.torque_and_rate(ws, r.t[m], r.q[m], r.v[m], ctrl.trajectory(r.t[m]), a_hat[m])
        np.testing.assert_allclose(r.tau_cmd[k], tau_m, rtol=0, atol=1e-9)
        expected = ctrl.project(a_hat[k] + (r.t[k + 1] - r.t[k]) * rate_m)
        np.testing.assert_allclose(a_hat[k + 1], expected, rtol=1e-12, atol=1e-15, err_msg=f"step {k}")


def test_adaptive_under_torque_limits_in_continuous_mode(yasukawa):
    """The adaptive law, continuous (the law at every RK4 stage), with torque limits that bind:
    the applied torque never exceeds them and is the command clipped; the recorded command is the
    law at the recorded state and estimate; and each recorded row (θ, θ̇, â) is one RK4 step,
    computed here, of the plant fed the clipped law at every stage together with the estimate's
    update â̇ = Γ Yᵀ s of the law (which takes no torque: the update is the same clipped or not),
    projected after the step.

    Mutation caught: the clipping left out of the later RK4 stages of a stateful continuous run
    (the single run's stage in engine/backends.py taking the command unclipped), and the
    estimate advanced by its first stage's rate alone (Euler, ``x + h * x1``)."""
    model, sc = yasukawa.model, paper_scenario()
    limit = np.array([250.0, 250.0, 90.0])
    ctrl = make_controller("adaptive", model, sc.make_trajectory(), gamma=0.05)
    q0, v0 = sc.initial_state(model)
    r = simulate(model, ctrl, q0, v0, 0.2, DT, conditions=Conditions(torque_limit=limit))
    assert r.success and r.limited
    a_hat = r.recorded["a_hat"].values
    assert np.all(np.abs(r.tau) <= limit)
    np.testing.assert_array_equal(r.tau, np.clip(r.tau_cmd, -limit, limit))
    assert np.any(np.abs(r.tau_cmd) > limit + 1.0)  # the limits bind
    assert np.abs(a_hat[-1] - a_hat[0]).max() > 1e-4  # the estimate moves
    ws = ctrl.workspace()
    for k in range(len(r.t) - 1):
        t, h = r.t[k], r.t[k + 1] - r.t[k]
        times = (t, t + h / 2, t + h / 2, t + h)
        np.testing.assert_allclose(ctrl.evaluate(t, r.q[k], r.v[k], a_hat[k]), r.tau_cmd[k], rtol=0, atol=1e-9)

        def law(i, q, v, x, times=times):
            return ctrl.torque_and_rate(ws, times[i], q, v, ctrl.trajectory(times[i]), x)

        q1, v1, x1 = _rk4_step(
            model, r.q[k], r.v[k], h,
            lambda i, q, v, x: np.clip(law(i, q, v, x)[0], -limit, limit),
            a_hat[k],
            lambda i, q, v, x: law(i, q, v, x)[1],
        )  # fmt: skip
        x1 = ctrl.project(x1)
        np.testing.assert_allclose(r.q[k + 1], q1, rtol=0, atol=1e-10, err_msg=f"q, row {k + 1}")
        np.testing.assert_allclose(r.v[k + 1], v1, rtol=0, atol=1e-9, err_msg=f"v, row {k + 1}")
        np.testing.assert_allclose(a_hat[k + 1], x1, rtol=0, atol=1e-10 * np.abs(x1).max(), err_msg=f"â {k + 1}")


# --- model error in studies --------------------------------------------------------------------


def _csv(path):
    """The columns of a gvc-sim result CSV (its first line is the run's metadata)."""
    df = pd.read_csv(path, comment=None, skiprows=1)
    return {c: df[c].to_numpy() for c in df.columns}


def _gvc_sim_metrics(tmp_path, argv, name):
    """e_final, e_int and peak |τ_k| of gvc-sim's own run of ``argv``, recomputed here from its CSV."""
    out = tmp_path / "sim"
    shutil.rmtree(out, ignore_errors=True)
    assert gvc_sim([*argv, "--out", str(out), "--no-plots", "-q"]) == 0
    col = _csv(out / f"{name}.csv")
    tau = np.column_stack([col[f"tau_{k}"] for k in (1, 2, 3)])
    return {
        "e_final": col["e_norm"][-1],
        "e_int": np.trapezoid(col["e_norm"], col["t"]),
        **{f"peak_tau_{k + 1}": np.abs(tau[:, k]).max() for k in range(3)},
    }


def test_a_random_model_error_study_draws_a_plant_per_run(tmp_path):
    """``[random] n = 3`` with a ±20 % model error in [base]: each draw has its own seed (the
    table's seed column), so its own plant; rows of different draws differ, and each row equals
    ``gvc-sim --model-error 20 --seed SEED`` run alone (metrics recomputed here from its CSV).

    Mutation caught: runs of one batch sharing one perturbed plant whatever their seeds
    (``runner.plant_key`` without the seed), and every draw given the study's seed instead of
    its own (``Points.draw`` returning ``self.seed``)."""
    path = tmp_path / "s.toml"
    path.write_text(f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.3\nmodel-error = 20\n[random]\nn = 3\nseed = 4\n')
    df = execute(read(path), tmp_path / "out", workers=1, quiet=True).table
    assert len(df) == 6 and (df["status"] == "ok").all()
    seeds = df.groupby("run")["seed"].first().tolist()
    assert len(set(seeds)) == 3
    for name in ("classical", "gvc"):
        rows = df[df["controller"] == name].set_index("run")
        finals = rows["e_final"].tolist()
        assert min(abs(a - b) for i, a in enumerate(finals) for b in finals[:i]) > 1e-6 * max(finals)
        for run_id, row in rows.iterrows():
            argv = [str(YASUKAWA), "--duration", "0.3", "--model-error", "20", "--seed", str(int(row["seed"]))]
            alone = _gvc_sim_metrics(tmp_path, [*argv, "--controller", name], name)
            for key, value in alone.items():
                assert row[key] == pytest.approx(value, rel=REL), f"run {run_id}, {name}, {key}"


def test_run_points_never_batch_points_of_different_seeds_into_one_plant():
    """Five points of one batch signature: model error 20 % with seeds 1, 2, 1 (other gains: the
    same plant as the first), 3, and no model error with seed 2 (the nominal plant). Batched
    together, every row equals the point run alone (``batch=[False]``: the single loop), and the
    points of other seeds and equal gains differ.

    Mutation caught: ``runner.plant_key`` keyed without the seed (all perturbed points of the
    batch on the first one's plant)."""
    base = {"robot": str(YASUKAWA), "duration": 0.3, "controller": "classical,gvc"}
    points = [
        {**base, "model-error": 20, "seed": 1, "kd": 9},
        {**base, "model-error": 20, "seed": 2, "kd": 9},
        {**base, "model-error": 20, "seed": 1, "kd": 12},
        {**base, "model-error": 20, "seed": 3, "kd": 9},
        {**base, "seed": 2, "kd": 9},
    ]
    together = run_points(points, batch=[True] * len(points))
    alone = [run_points([p], batch=[False])[0] for p in points]
    for i, (rows, ref) in enumerate(zip(together, alone, strict=True)):
        assert [r["status"] for r in rows] == ["ok", "ok"]
        for row, expected in zip(rows, ref, strict=True):
            for key in ("e_final", "e_int", "effort", "peak_tau_1", "peak_tau_3"):
                assert row[key] == pytest.approx(expected[key], rel=REL), f"point {i}, {row['controller']}, {key}"
    finals = [rows[0]["e_final"] for rows in together]
    assert min(abs(finals[i] - finals[j]) for i, j in [(0, 1), (0, 3), (1, 3), (0, 4), (1, 4)]) > 1e-6 * max(finals)


def test_mass_and_centre_of_mass_draws_of_a_model_error_are_independent(yasukawa):
    """Over 400 seeds of ``perturbed`` at ±20 %, each body's mass factor 1 + δ_m and each non-zero
    centre-of-mass coordinate's factor 1 + δ_c are uniform on [0.8, 1.2] and uncorrelated: |r| < 0.25
    (five standard errors of r for 400 independent draws; a shared draw gives r = 1). The same
    seed gives the same plant.

    Mutation caught: the centre of mass scaled by the mass's draw (``inertia.lever * (1 + d[0])``
    in ``plant.perturbed``)."""
    model, pct = yasukawa.model, 20.0
    nominal = plants.nominal(model)
    dm, dc, where = [], [], []
    for seed in range(400):
        p = plants.perturbed(nominal, pct, seed).model
        m_row, c_row = [], []
        for j in range(1, model.njoints):
            m_row.append(p.inertias[j].mass / model.inertias[j].mass - 1)
            lever = model.inertias[j].lever
            for i in np.flatnonzero(np.abs(lever) > 1e-9):
                c_row.append(p.inertias[j].lever[i] / lever[i] - 1)
                if seed == 0:
                    where.append((j, i))
        dm.append(m_row)
        dc.append(c_row)
    dm, dc = np.array(dm), np.array(dc)
    assert dc.shape[1] >= 4
    for x in (dm, dc):
        assert x.min() >= -0.2 - 1e-12 and x.max() <= 0.2 + 1e-12
        assert x.std(axis=0).min() > 0.2 / np.sqrt(3) * 0.8  # uniform on ±0.2: σ = 0.2/√3
    r = np.corrcoef(np.hstack([dm, dc]).T)[: dm.shape[1], dm.shape[1] :]
    assert np.abs(r).max() < 0.25, (r, where)
    again = plants.perturbed(nominal, pct, 7).model
    assert all(again.inertias[j] == plants.perturbed(nominal, pct, 7).model.inertias[j] for j in range(1, 4))


# --- study parts and Dask ----------------------------------------------------------------------

SMALL = f"""
[base]
robot = "{YASUKAWA}"
duration = 0.1
controller = "classical,adaptive"
[grid]
kd = [5, 12]
[random]
n = 2
seed = 3
lambda = {{low = 8, high = 14}}
"""
"""4 runs of a batched law (classical) and one that runs alone (adaptive)."""


@pytest.fixture(scope="module")
def small_local(tmp_path_factory):
    """The SMALL study on this process, per-run files kept, in chunks of 2."""
    tmp = tmp_path_factory.mktemp("small")
    path = tmp / "s.toml"
    path.write_text(SMALL)
    outcome = execute(read(path), tmp / "out", workers=1, chunk=2, keep_runs=True, quiet=True)
    return path, tmp / "out", outcome.table


def _kept(out):
    return {p.relative_to(out / "runs"): p.read_bytes() for p in sorted((out / "runs").rglob("*.csv"))}


def test_dask_with_kept_runs_and_chunks_writes_every_file_and_the_same_table(small_local, dask_scheduler, tmp_path):
    """A local Dask cluster (two worker processes), ``--keep-runs``, ``--chunk 2``: the table of
    the local run, and every ok row's run file (``runs/RUN/CONTROLLER.csv``) written, byte for byte
    that of the local run.

    Mutation caught: the Dask path dropping the per-run directory (``client.submit(run_chunk, c,
    None, ...)`` in ``execute._on_dask``)."""
    path, local, df = small_local
    outcome = execute(read(path), tmp_path / "dask", dask=dask_scheduler, chunk=2, keep_runs=True, quiet=True)
    pd.testing.assert_frame_equal(outcome.table, df)
    ok = df[df["status"] == "ok"]
    assert len(ok) == 8
    expected = {f"{run:06d}/{name}.csv" for run, name in zip(ok["run"], ok["controller"], strict=True)}
    kept, kept_local = _kept(tmp_path / "dask"), _kept(local)
    assert {str(p) for p in kept} == expected == {str(p) for p in kept_local}
    assert kept == kept_local


def test_a_part_written_twice_gives_each_row_once(small_local, tmp_path):
    """The same chunk delivered twice (a retried task: the part copied under another name) and a
    resumed chunk that overlaps another (one run's rows written again as a part of their own):
    the table built again has each (run, controller) row once and is the table of one delivery.

    Mutation caught: ``store.write_table`` without its ``drop_duplicates``."""
    path, local, df = small_local
    out = tmp_path / "out"
    shutil.copytree(local, out, ignore=shutil.ignore_patterns("runs", ".lock"))
    first = part_files(out)[0]
    shutil.copy(first, first.with_name(first.stem[:-8] + "deadbeef.parquet"))  # the retried task's part
    rows = pd.read_parquet(part_files(out)[-1]).to_dict("records")
    write_part(out, [r for r in rows if r["run"] == rows[0]["run"]])  # one run of a chunk, written again
    for name in ("runs.parquet", "runs.csv"):
        (out / name).unlink()
    again = execute(read(path), out, workers=1, quiet=True)
    assert again.computed == 0 and again.reused == 4
    table = again.table
    assert not table.duplicated(["run", "controller"]).any()
    pd.testing.assert_frame_equal(table, df)
    csv_rows = pd.read_csv(out / "runs.csv")
    assert len(csv_rows) == len(df)


def test_a_study_may_vary_the_controller(tmp_path):
    """``[grid] controller = [...]`` is a study axis (``execute.resolution`` reads it): its table
    has one row per run, that run's controller, as gvc-sim runs it alone."""
    path = tmp_path / "c.toml"
    path.write_text(f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.05\n[grid]\ncontroller = ["classical", "gvc"]\n')
    df = execute(read(path), tmp_path / "out", workers=1, quiet=True).table
    assert df["controller"].tolist() == ["classical", "gvc"]
    for name in ("classical", "gvc"):
        alone = _gvc_sim_metrics(tmp_path, [str(YASUKAWA), "--duration", "0.05", "--controller", name], name)
        assert df.loc[df["controller"] == name, "e_final"].item() == pytest.approx(alone["e_final"], rel=REL)
