"""Batched lock-step simulation (issue 13): every run of a batch equals the same run simulated
alone in every recorded quantity, with and without conditions; a diverging run drops out alone;
the batched laws equal the laws as written on dense M, C, G; a study's rows do not depend on
how its points were batched."""

import re
import warnings
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from _robot_urdfs import INERTIA, two_link, write

from gvc_pin import load_robot
from gvc_pin.batch import batched_form, can_batch, simulate_batch
from gvc_pin.controllers import GVC, controller_class, laws
from gvc_pin.controllers.batched import (
    BatchedClassical,
    BatchedComputedTorque,
    BatchedGVC,
    BatchedGVCPD,
    BatchedNQV,
    BatchedPDGravity,
    cholesky_stack,
    factor_gain_stack,
    mass_matrices,
    mass_matrices_rnea,
)
from gvc_pin.dynamics import without_gravity
from gvc_pin.gvc import ORDERINGS, factorize
from gvc_pin.plant import nominal, perturbed, with_friction, with_payload
from gvc_pin.scenario import Scenario, controllers_of, default_scenario, from_coordinates, paper_scenario, stable_dt
from gvc_pin.simulate import Conditions, simulate
from gvc_pin.study.runner import run_chunk, run_point
from gvc_pin.study.spec import Point

TOL = 1e-12
"""Every recorded quantity of a batched run equals the run alone to TOL times the quantity's
largest magnitude (at least 1): abaInParallel works in Pinocchio's WORLD convention and pin.aba in
LOCAL, and numpy's batched Cholesky is not LAPACK's dpotrf called from scipy, so the two differ
in the last bits (some 1e-15 to 1e-13 here)."""

LAWS = [
    ("classical", "loduha-ravani"),
    ("gvc", "loduha-ravani"),
    ("gvc", "jain-rodriguez"),
    ("nqv", "loduha-ravani"),
    ("nqv", "jain-rodriguez"),
    ("computed-torque", "loduha-ravani"),
    ("pd-gravity", "loduha-ravani"),
    ("gvc-pd", "loduha-ravani"),
    ("gvc-pd", "jain-rodriguez"),
]
KD = (5.0, 9.0, 15.0, 4.0)
LAM = (12.0, 8.0, 14.0, 10.0)
OFFSET = (0.2, -0.1, 0.3, 0.0)
GOAL_SHIFT = (0.0, 0.0, 0.3, -0.2)  # runs 2 and 3 follow trajectories of their own
FIELDS = ("t", "q", "v", "q_des", "v_des", "tau", "tau_cmd", "e", "e_norm", "ev_norm", "kinetic_energy")


@pytest.fixture(scope="module")
def ur5():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_robot("ur5")


def _close(a, b, msg="", tol=TOL):
    assert a.shape == b.shape, msg
    if b.size:
        np.testing.assert_allclose(a, b, rtol=0, atol=tol * max(1.0, float(np.abs(b).max())), err_msg=msg)


DIVERGED_TOL = 1e-9
"""A diverging run's rows: the instability grows every difference, the last bits too, by the
same factor as the state (here 10-100 per step), so the batch and the run alone part by some
1e-11 of the state before it blows up; the blown-up last row is left out."""


def _rows(result, keep):
    """The result with only the rows ``keep``."""
    arrays = {f: getattr(result, f)[keep] for f in FIELDS}
    arrays["tau_cmd"] = None if result.tau_cmd is result.tau else arrays["tau_cmd"]
    recorded = {k: replace(x, values=x.values[keep]) for k, x in result.recorded.items()}
    return replace(result, **arrays, recorded=recorded)


def _scenarios(base: Scenario, name: str, ordering: str) -> list[Scenario]:
    kd = KD if name != "nqv" else tuple(k / 3 for k in KD)  # NQV's K_D is a rate
    goal = np.array(base.goal)
    return [
        base.with_(kd=k, lam=lam, offset=off, ordering=ordering, goal=tuple(goal + shift))
        for k, lam, off, shift in zip(kd, LAM, OFFSET, GOAL_SHIFT, strict=True)
    ]


def _batch_and_alone(robot, scenarios, name, plant=None, conditions=None, record_every=1, sampled=False):
    """The batch of the scenarios' runs and each run alone; ``plant``: one for all, or one per run."""
    model = robot.model
    plant = plant or nominal(model)
    plants = plant if isinstance(plant, list) else [plant] * len(scenarios)
    ctrls = [controllers_of(model, s, (name,))[name] for s in scenarios]
    q0 = np.array([s.initial_state(model)[0] for s in scenarios])
    conds = conditions or [Conditions()] * len(scenarios)
    base = scenarios[0]
    batch = simulate_batch(
        plant, ctrls, q0, None, base.duration, base.dt, sampled, conditions=conds, record_every=record_every
    )
    alone = [
        simulate(
            plants[i],
            c,
            q0[i],
            None,
            base.duration,
            base.dt,
            sampled,
            conditions=conds[i],
            record_every=record_every,
            on_divergence="return",
        )
        for i, c in enumerate(ctrls)
    ]
    return batch, alone


def _unnamed(message: str) -> str:
    """A message with the joint a blow-up is named after masked: when a state overflows, which
    joint runs away fastest is amplified rounding (batched and single runs differ at 1e-13 before
    the blow-up and by orders of magnitude in its last finite step), so tests compare the time,
    the status and the rest of the message, never the joint."""
    return re.sub(r"in joint '[^']*'", "in joint <J>", message) if "no longer finite" in message else message


def _assert_same(batch, alone):
    """Every field of every run's SimulationResult, the recorded quantities included; a diverged
    run's rows to DIVERGED_TOL, its blown-up last row left out."""
    assert len(batch.results) == len(alone)
    for i, (r, a) in enumerate(zip(batch.results, alone, strict=True)):
        tol = TOL if a.success else DIVERGED_TOL
        if not a.success:
            assert len(r.t) == len(a.t) and len(a.t) > 1, f"run {i}"
            keep = slice(0, len(a.t) - 1)
            r, a = (_rows(x, keep) for x in (r, a))
        assert (r.status, _unnamed(r.message)) == (a.status, _unnamed(a.message)), f"run {i}"
        assert (r.controller, r.label, r.joint_names, r.dt, r.sampled, r.record_every) == (
            a.controller,
            a.label,
            a.joint_names,
            a.dt,
            a.sampled,
            a.record_every,
        )
        assert r.params == a.params
        assert (r.tau_cmd is r.tau) == (a.tau_cmd is a.tau), f"run {i}: tau_cmd kept only under torque limits"
        for field in FIELDS:
            _close(getattr(r, field), getattr(a, field), f"run {i}, {field}", tol)
        assert list(r.recorded) == list(a.recorded)
        for key in a.recorded:
            _close(r.recorded[key].values, a.recorded[key].values, f"run {i}, {key}", tol)
            assert r.recorded[key].unit == a.recorded[key].unit


@pytest.mark.parametrize(("name", "ordering"), LAWS)
def test_paper_arm_batch_equals_single_runs(yasukawa, name, ordering):
    batch, alone = _batch_and_alone(yasukawa, _scenarios(paper_scenario(), name, ordering), name)
    assert all(r.success for r in batch.results)
    assert batch.failures == (None,) * len(alone)
    _assert_same(batch, alone)
    assert np.abs(batch.results[0].q - batch.results[1].q).max() > 1e-3  # the runs do differ


@pytest.mark.parametrize(("name", "ordering"), [("classical", "loduha-ravani"), ("gvc", "jain-rodriguez")])
def test_ur5_batch_equals_single_runs(ur5, name, ordering):
    base = default_scenario(ur5)
    dt = stable_dt(ur5.model, (base.start, base.goal), max(KD))  # the light wrist needs a short step
    batch, alone = _batch_and_alone(ur5, _scenarios(base.with_(duration=0.2, dt=dt), name, ordering), name)
    _assert_same(batch, alone)


@pytest.mark.parametrize(("name", "ordering"), LAWS)
def test_conditions_equal_single_runs(yasukawa, name, ordering):
    """Per-run torque limits (binding for runs 0 and 2 in the transient: the peaks are 200-550
    N m; limits the arm cannot track make the loop chaotic, and any rounding grows), sensor
    noise with per-run seeds and levels (none for run 1) at a 100 Hz control rate, friction and
    a payload on the plant, every third step recorded."""
    model = yasukawa.model
    plant = with_friction(with_payload(nominal(model), 1.0), 0.2, 0.3)
    conditions = [
        Conditions(np.array([300.0, 180.0, 250.0]), 1e-3, 1e-2, 1, 2),
        Conditions(None, 0.0, 0.0, 0, 2),
        Conditions(np.array([200.0] * 3), 2e-3, 0.0, 7, 2),
        Conditions(None, 5e-4, 5e-3, 1, 2),
    ]
    scenarios = _scenarios(paper_scenario().with_(duration=1.5), name, ordering)
    batch, alone = _batch_and_alone(yasukawa, scenarios, name, plant, conditions, record_every=3)
    _assert_same(batch, alone)
    limited = batch.results[0]
    assert limited.limited and np.all(np.abs(limited.tau) <= conditions[0].torque_limit)
    # the noise is that of the run alone, seed for seed: runs 0 and 3 share a seed, not a level
    same_seed = [simulate(plant, controllers_of(model, scenarios[3], (name,))[name],
                          scenarios[3].initial_state(model)[0], None, 1.5, 0.005, conditions=c, record_every=3)
                 for c in (conditions[3], Conditions(None, 5e-4, 5e-3, 2, 2))]  # fmt: skip
    _close(batch.results[3].q, same_seed[0].q)
    assert np.abs(batch.results[3].q - same_seed[1].q).max() > 1e-7


@pytest.mark.parametrize(("name", "ordering"), LAWS)
def test_continuous_runs_with_binding_torque_limits_equal_single_runs(yasukawa, name, ordering):
    """The controller evaluated at every RK4 stage (control_every = 0, the paper's setting) with
    per-run limits binding in the transient: the batch clips every stage's torque as the run
    alone does (its clip is written separately, in the single run's stages)."""
    conditions = [
        Conditions(np.array([300.0, 180.0, 250.0]), 0.0, 0.0, 0, 0),
        Conditions(None, 0.0, 0.0, 0, 0),
        Conditions(np.array([200.0] * 3), 0.0, 0.0, 0, 0),
    ]
    scenarios = _scenarios(paper_scenario().with_(duration=1.0), name, ordering)[:3]
    batch, alone = _batch_and_alone(yasukawa, scenarios, name, nominal(yasukawa.model), conditions)
    _assert_same(batch, alone)
    for i in (0, 2):
        r = batch.results[i]
        assert r.limited and np.all(np.abs(r.tau) <= conditions[i].torque_limit), i


@pytest.mark.parametrize(("name", "ordering"), LAWS)
def test_runs_of_different_plants_share_a_batch(yasukawa, name, ordering):
    """One scenario, four plants (nominal; two model-error draws, one with a payload; friction):
    the law is batched on the shared nominal model and each plant stepped by its own ABA. Every
    run equals the run alone on its plant, and the plants are really different (the runs part)."""
    model = yasukawa.model
    plants = [
        nominal(model),
        perturbed(nominal(model), 20.0, 1),
        with_payload(perturbed(nominal(model), 20.0, 2), 1.5),
        with_friction(nominal(model), 0.5, 0.2),
    ]
    scenario = _scenarios(paper_scenario().with_(duration=0.6), name, ordering)[1]
    batch, alone = _batch_and_alone(yasukawa, [scenario] * 4, name, plants, record_every=2)
    _assert_same(batch, alone)
    q = [r.q for r in batch.results]
    assert min(np.abs(q[i] - q[j]).max() for i in range(4) for j in range(i)) > 1e-4


def test_the_plants_of_a_batch_are_one_per_run_of_one_arm(yasukawa, ur5):
    model = yasukawa.model
    sc = paper_scenario().with_(duration=0.05)
    c = controllers_of(model, sc, ("classical",))["classical"]
    q0 = np.tile(sc.initial_state(model)[0], (2, 1))
    with pytest.raises(ValueError, match="3 plants for 2 runs"):
        simulate_batch([nominal(model)] * 3, [c, c], q0)
    with pytest.raises(ValueError, match="other joints"):
        simulate_batch([nominal(model), nominal(ur5.model)], [c, c], q0)


@pytest.mark.parametrize(("name", "ordering"), [("classical", "loduha-ravani"), ("gvc", "loduha-ravani")])
def test_sampled_runs_equal_single_runs(yasukawa, name, ordering):
    batch, alone = _batch_and_alone(
        yasukawa, _scenarios(paper_scenario(), name, ordering), name, sampled=True, record_every=2
    )
    assert all(r.sampled for r in batch.results)
    _assert_same(batch, alone)


@pytest.mark.parametrize(("name", "ordering"), [("classical", "loduha-ravani"), ("gvc", "jain-rodriguez")])
def test_continuous_joint_batch_equals_single_runs(tmp_path, name, ordering):
    """nq = 3 > nv = 2 (cos, sin of joint 1): pin.difference and pin.integrate run by run."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = load_robot(write(tmp_path, two_link(kind1="continuous", axis1="0 0 1", extra2="", inertia2=INERTIA)))
    model = robot.model
    start, goal = from_coordinates(model, [2.8, 0.2]), from_coordinates(model, [-2.8, 1.0])
    base = Scenario(start=tuple(start), goal=tuple(goal), duration=0.5)
    base = base.with_(dt=stable_dt(model, (start, goal), max(KD)))
    scenarios = [
        base.with_(kd=k, lam=lam, offset=o, ordering=ordering) for k, lam, o in zip(KD, LAM, OFFSET, strict=True)
    ]
    conditions = [Conditions(None, 1e-3, 1e-2, i, 1) for i in range(4)]  # noise through pin.integrate
    for conds, sampled in ((None, False), (conditions, True)):
        batch, alone = _batch_and_alone(robot, scenarios, name, conditions=conds, sampled=sampled)
        _assert_same(batch, alone)
        q = batch.results[0].q
        np.testing.assert_allclose(np.hypot(q[:, 0], q[:, 1]), 1.0, atol=1e-9)  # on the circle


@pytest.mark.parametrize(("name", "ordering"), [("classical", "loduha-ravani"), ("gvc", "loduha-ravani")])
@pytest.mark.parametrize("every", [0, 2])
def test_a_diverging_run_drops_out_alone(yasukawa, name, ordering, every):
    """Run 2's gain is too high for the RK4 step (K_D / λ_min(M) h ≈ 10 > 2.78): it stops with
    the single run's time, joint and message, and its partial rows equal the single run's; the
    others equal their single runs."""
    scenarios = _scenarios(paper_scenario().with_(duration=0.5), name, ordering)
    scenarios[2] = scenarios[2].with_(kd=600.0)
    conditions = [Conditions(control_every=every)] * 4
    with np.errstate(over="ignore", invalid="ignore"):  # the blow-up is reported by the result
        batch, alone = _batch_and_alone(yasukawa, scenarios, name, conditions=conditions, record_every=1)
    assert [r.status for r in batch.results] == ["ok", "ok", "diverged", "ok"]
    failure = batch.failures[2]
    assert failure is not None and failure.joint in yasukawa.model.names and 0.01 < failure.t < 0.5
    assert "diverged at t =" in batch.results[2].message
    assert len(batch.results[2].t) < len(batch.results[0].t)
    _assert_same(batch, alone)


@pytest.mark.parametrize("name", ["gvc", "gvc-pd", "nqv", "classical"])
@pytest.mark.parametrize("every", [0, 2])
def test_a_law_that_cannot_factor_m_fails_as_the_single_run(name, every):
    """Link 2 has no mass and no inertia: M is singular. The laws that factor M fail at t = 0 at
    the first stage (nothing recorded) with the single run's message and joint, found by asking
    the run's own controller; the classical law's state blows up instead, as alone."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "j1")
    model.appendBodyToJoint(j1, pin.Inertia(1.0, np.array([0, 0, 0.1]), np.eye(3) * 0.01), pin.SE3.Identity())
    j2 = model.addJoint(j1, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, 0.2])), "j2")
    model.appendBodyToJoint(j2, pin.Inertia.Zero(), pin.SE3.Identity())
    model.gravity.linear = np.array([0, 0, -9.81])
    sc = Scenario(start=(0.0, 0.0), goal=(0.5, 0.5), duration=0.1)
    c = controllers_of(model, sc, (name,))[name]
    q0 = sc.initial_state(model)[0]
    conditions = Conditions(control_every=every)
    with np.errstate(all="ignore"):
        alone = simulate(model, c, q0, None, 0.1, 0.005, conditions=conditions, on_divergence="return")
        batch = simulate_batch(model, [c, c], np.array([q0, q0]), None, 0.1, 0.005, conditions=conditions)
    for r, failure in zip(batch.results, batch.failures, strict=True):
        # a failed factorization names its pivot's joint; a blow-up's joint (classical) is the rule's, not compared
        assert (r.status, _unnamed(r.message), len(r.t)) == (alone.status, _unnamed(alone.message), len(alone.t))
        assert failure is not None
        if name != "classical":
            assert failure.joint == "j2" and r.message == alone.message
    assert ("not positive definite" in alone.message) == (name != "classical") and len(alone.t) <= 1


def test_the_runs_of_one_batch_share_a_control_rate_and_a_law(yasukawa):
    model, sc = yasukawa.model, paper_scenario().with_(duration=0.1)
    q0 = np.tile(sc.initial_state(model)[0], (2, 1))
    cl, gvc = (controllers_of(model, sc, (n,))[n] for n in ("classical", "gvc"))
    with pytest.raises(ValueError, match="one controller"):
        simulate_batch(model, [cl, gvc], q0, None, 0.1, 0.005)
    with pytest.raises(ValueError, match="control rate"):
        simulate_batch(model, [cl, cl], q0, None, 0.1, 0.005, conditions=[Conditions(), Conditions(control_every=2)])
    with pytest.raises(ValueError, match="noise"):
        simulate_batch(model, [cl, cl], q0, None, 0.1, 0.005, conditions=Conditions(noise_q=1e-3))
    with pytest.raises(ValueError, match="q0"):
        simulate_batch(model, [cl, cl], q0[:1], None, 0.1, 0.005)
    with pytest.raises(ValueError, match="torque_limit"):
        simulate_batch(model, [cl, cl], q0, None, 0.1, 0.005, conditions=Conditions(torque_limit=np.zeros(3)))
    with pytest.raises(ValueError, match="ordering"):
        other = controllers_of(model, sc.with_(ordering="jain-rodriguez"), ("gvc",))["gvc"]
        simulate_batch(model, [gvc, other], q0, None, 0.1, 0.005)
    adaptive = controllers_of(model, sc, ("adaptive",))["adaptive"]
    assert not can_batch(adaptive)
    with pytest.raises(ValueError, match="no batched form"):
        simulate_batch(model, [adaptive], q0[:1], None, 0.1, 0.005)


def test_a_subclass_that_changes_the_law_runs_alone():
    """The batched form belongs to the class that declares it, not to its subclasses."""

    class Variant(GVC):  # not registered: the registry stays the built-ins'
        law = source = "a variant"

    assert batched_form.__doc__ and controller_class("gvc").batched is BatchedGVC
    model = pin.buildSampleModelManipulator()
    traj = paper_scenario().make_trajectory()
    assert batched_form(GVC(model, traj)) is BatchedGVC
    assert batched_form(Variant(model, traj)) is None


# --- the batched laws against the laws as written, on dense M, C, G ----------------------------


def _dense(model, q, v):
    data = model.createData()
    M = np.array([pin.crba(model, data, a) for a in q])
    C = np.array([pin.computeCoriolisMatrix(model, data, a, b).copy() for a, b in zip(q, v, strict=True)])
    G = np.array([pin.computeGeneralizedGravity(model, data, a).copy() for a in q])
    return M, C, G


@pytest.mark.parametrize("robot_name", ["yasukawa", "ur5"])
def test_batched_laws_equal_the_laws_as_written(request, rng, robot_name):
    """Each batched law against gvc_pin.controllers.laws (eqs. 8-10, the normalized law and the
    baselines) with M, C, G from CRBA, the Coriolis matrix and gravity, and the factorization with
    its exact Υ̇ from gvc.factorize: the Υ̇ terms cancel, so the batched laws need neither C nor Υ̇."""
    model, B = request.getfixturevalue(robot_name).model, 5
    q = rng.uniform(-1.5, 1.5, (B, model.nq))
    v = rng.uniform(-1, 1, (B, model.nv))
    ref = tuple(rng.uniform(-1, 1, (B, model.nv)) for _ in range(3))
    q_d, v_d, a_d = ref
    kd, lam = rng.uniform(2, 20, (B, model.nv)), rng.uniform(2, 20, (B, model.nv))
    M, C, G = _dense(model, q, v)
    e, ev = q_d - q, v_d - v
    v_r, a_r, s = laws.reference(e, ev, v_d, a_d, lam)
    traj = paper_scenario().make_trajectory()

    def batched(cls, name, ordering="loduha-ravani"):
        ctrls = [controller_class(name)(model, traj, kd=kd[i], lam=lam[i], ordering=ordering) for i in range(B)]
        return cls(ctrls).torque(q, v, ref)

    def each(fn):
        return np.array([fn(i) for i in range(B)])

    def check(got, expected):
        np.testing.assert_allclose(got, expected, rtol=1e-11, atol=1e-11 * np.abs(expected).max())

    check(
        batched(BatchedClassical, "classical"),
        each(lambda i: laws.classical_law(M[i], C[i], G[i], v_r[i], a_r[i], s[i], kd[i])),
    )
    check(
        batched(BatchedComputedTorque, "computed-torque"),
        each(lambda i: laws.computed_torque_law(M[i], C[i], G[i], v[i], e[i], ev[i], a_d[i], lam[i])),
    )
    check(batched(BatchedPDGravity, "pd-gravity"), each(lambda i: laws.pd_gravity_law(G[i], s[i], kd[i])))  # fmt: skip
    for ordering in ORDERINGS:
        f = [factorize(M[i], C[i] + C[i].T, ordering) for i in range(B)]
        gvc = np.array([laws.gvc_law(f[i], M[i], C[i], G[i], v_r[i], a_r[i], s[i], kd[i])[0] for i in range(B)])
        nqv = np.array([laws.nqv_law(f[i], M[i], C[i], G[i], v_r[i], a_r[i], s[i], kd[i])[0] for i in range(B)])
        gvc_pd = np.array([laws.gvc_pd_law(f[i], G[i], s[i], kd[i]) for i in range(B)])
        check(batched(BatchedGVC, "gvc", ordering), gvc)
        check(batched(BatchedNQV, "nqv", ordering), nqv)
        check(batched(BatchedGVCPD, "gvc-pd", ordering), gvc_pd)


def test_mass_matrices_two_ways_equal_crba(ur5, rng):
    model = ur5.model
    q = rng.uniform(-2, 2, size=(7, model.nq))
    data = model.createData()
    dense = np.array([pin.crba(model, data, qi) for qi in q])
    dense = np.triu(dense) + np.triu(dense, 1).transpose(0, 2, 1)
    pool0 = pin.ModelPool(without_gravity(model), 1)
    np.testing.assert_allclose(mass_matrices(model, model.createData(), q), dense, rtol=0, atol=1e-13)
    np.testing.assert_allclose(mass_matrices_rnea(1, pool0, q), dense, rtol=0, atol=1e-13)


def test_a_matrix_that_is_not_positive_definite_gives_its_row_nan():
    """A stack with one indefinite M and one NaN M: their rows NaN, the others F K_D Fᵀ s (F = I
    for a diagonal M, so K_D s) and, normalized, F N^½ K_D N^½ Fᵀ s = N K_D s."""
    M = np.stack([np.eye(3) * 2.0, -np.eye(3), np.diag([1.0, 2.0, 3.0]), np.full((3, 3), np.nan)])
    for ordering in ORDERINGS:
        _, ok = cholesky_stack(M, ordering == "loduha-ravani")
        assert ok.tolist() == [True, False, True, False]
        assert cholesky_stack(M[[0, 2]], ordering == "loduha-ravani")[1] is None
        out = factor_gain_stack(M, np.full((4, 3), 4.0), np.ones((4, 3)), ordering, normalized=False)
        assert np.isnan(out[[1, 3]]).all()
        np.testing.assert_allclose(out[[0, 2]], 4.0, rtol=1e-15)
        nqv = factor_gain_stack(M, np.full((4, 3), 4.0), np.ones((4, 3)), ordering, normalized=True)
        np.testing.assert_allclose(nqv[2], 4.0 * np.array([1.0, 2.0, 3.0]), rtol=1e-15)


# --- studies ---------------------------------------------------------------------------------


def test_a_chunks_rows_do_not_depend_on_how_its_points_were_batched(yasukawa):
    """Five points: four share batches (two gain settings, a torque limit, noise), one runs an
    adaptive law alone, one is refused. The chunk's rows equal each point run alone
    (run_point), exactly, and the batched rows equal the single runs' metrics closely."""
    from conftest import YASUKAWA

    base = {"robot": str(YASUKAWA), "duration": 0.6, "controller": ["classical", "gvc"]}
    options = [
        {**base, "kd": 9},
        {**base, "kd": 20, "lambda": 8},
        {**base, "torque-limit": [60, 40, 10]},
        {**base, "noise": [1e-3, 1e-2], "control-rate": 100, "seed": 3},
        {**base, "controller": ["adaptive", "gvc"]},
        {**base, "kd": [1, 2]},
    ]
    points = [Point(i, o, {}, None) for i, o in enumerate(options)]
    chunk, _ = run_chunk(points)  # the rows and the runs' warnings
    alone = [{"run": i, "seed": None, **row} for i, o in enumerate(options) for row in run_point(o)]
    assert _same_rows(chunk, alone)
    statuses = [(r["controller"], r["status"]) for r in chunk]
    assert statuses[-2:] == [("classical", "refused"), ("gvc", "refused")] and statuses[8] == ("adaptive", "ok")
    assert all(s == "ok" for _, s in statuses[:-2])


def _same_rows(a, b) -> bool:
    if len(a) != len(b):
        return False
    for x, y in zip(a, b, strict=True):
        if x.keys() != y.keys():
            return False
        for k in x:
            same = x[k] == y[k] or (isinstance(x[k], float) and np.isnan(x[k]) and np.isnan(y[k]))
            if not same:
                return False
    return True
