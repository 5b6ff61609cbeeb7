"""gvc-tune (issue 23): known optima, exact reproduction, Pareto fronts, resume, determinism, bad input.

Every tuning here is a few short trials of the paper's arm (0.3-0.6 s of simulated time)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gvc_pin.cli import main as gvc_sim
from gvc_pin.tune import cli as tune_cli
from gvc_pin.tune import evaluate, search
from gvc_pin.tune.spec import read

ROBOT = str(Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf")


def _file(tmp_path: Path, body: str, name: str = "t.toml") -> Path:
    path = tmp_path / name
    path.write_text(f'[base]\nrobot = "{ROBOT}"\n' + body, encoding="utf-8")
    return path


def _tune(path: Path, out: Path, *extra: str) -> int:
    return tune_cli.main([str(path), "--out", str(out), "--workers", "1", "--no-plots", "-q", *extra])


SINGLE = """duration = 0.5
[tune]
controller = ["classical", "gvc"]
trials = 8
batch = 4
seed = 3
objective = "e_int"
constraints = ["peak_tau_1 <= 450"]
[tune.space]
kd = {low = 1, high = 100, log = true}
lambda = {low = 2, high = 40, log = true}
"""


@pytest.fixture(scope="module")
def single(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("single")
    path = _file(tmp, SINGLE)
    assert _tune(path, tmp / "out") == 0
    return path, tmp / "out", pd.read_csv(tmp / "out" / "trials.csv")


def test_computed_torque_tuned_for_the_least_error_finds_the_largest_lambda(tmp_path):
    """With the exact model computed torque's error is e(t) = e₀(1 + Λt)e^(−Λt) on every joint,
    which falls at every t as Λ grows: ∫‖θ̃‖dt is least at the top of the range. The tuner gets
    within 10 % of it, and the recorded objective is the trapezoid rule of that closed form."""
    path = _file(
        tmp_path,
        'duration = 0.5\n[tune]\ncontroller = "computed-torque"\ntrials = 16\nbatch = 8\nseed = 1\n'
        'objective = "e_int"\n[tune.space]\nlambda = {low = 2, high = 40}\n',
    )
    assert _tune(path, tmp_path / "out") == 0
    df = pd.read_csv(tmp_path / "out" / "trials.csv")
    best = df.loc[df["e_int"].idxmin()]
    assert best["lambda"] >= 36.0
    lam, t = best["lambda"], np.arange(0, 101) * 0.005
    closed = np.sqrt(3) * 0.2 * (1 + lam * t) * np.exp(-lam * t)
    trapezoid = float(np.sum(0.5 * (closed[1:] + closed[:-1]) * np.diff(t)))
    assert best["e_int"] == pytest.approx(trapezoid, rel=1e-4)  # RK4's own error at h Λ ≈ 0.2: 1e-5
    assert (df["e_int"].to_numpy() >= best["e_int"]).all()
    assert len(df) == 16 and set(df["status"]) == {"ok"}


def test_the_best_trial_rerun_through_gvc_sim_gives_its_objective(single, tmp_path):
    _, out, df = single
    for name in ("classical", "gvc"):
        scenario = str(out / "best" / f"{name}.toml")
        assert gvc_sim(["--scenario", scenario, "--out", str(tmp_path / name), "--no-plots", "-q"]) == 0
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        recorded = df[df["controller"] == name]
        best = recorded[recorded["feasible"]].sort_values("e_int").iloc[0]
        assert summary["controllers"] == [name]
        assert summary["results"][name]["metrics"]["e_int"] == pytest.approx(best["e_int"], rel=1e-9, abs=0)


def test_no_infeasible_trial_is_reported_best(single):
    _, out, df = single
    assert set(df["feasible"]) == {True, False}  # the constraint binds: the test is not vacuous
    np.testing.assert_array_equal(df["feasible"], (df["status"] == "ok") & (df["peak_tau_1"] <= 450))
    for name in ("classical", "gvc"):
        text = (out / "best" / f"{name}.toml").read_text()
        trial = int(text.split("trial ")[1].split(":")[0])
        row = df[(df["controller"] == name) & (df["trial"] == trial)].iloc[0]
        assert row["feasible"] and row["peak_tau_1"] <= 450
        mine = df[(df["controller"] == name) & df["feasible"]]
        assert row["e_int"] == mine["e_int"].min()
    # each controller had the same budget and, in its first (random) generation, the same trials
    first = df[df["trial"] < 4].pivot(index="trial", columns="controller", values="kd")
    np.testing.assert_array_equal(first["classical"], first["gvc"])
    assert (df.groupby("controller").size() == 8).all()


def test_every_pareto_point_is_nondominated_among_the_feasible_trials(tmp_path):
    path = _file(
        tmp_path,
        SINGLE.replace('objective = "e_int"', 'objective = ["e_rms_after_tf", "effort"]').replace(
            "duration = 0.5", "duration = 1.2"
        ),
    )
    assert _tune(path, tmp_path / "out") == 0
    df = pd.read_csv(tmp_path / "out" / "trials.csv")
    front = pd.read_csv(tmp_path / "out" / "pareto.csv")
    assert len(front) and set(front["feasible"]) == {True} and set(front["status"]) == {"ok"}
    assert not df["feasible"].all()
    for name in ("classical", "gvc"):
        feasible = df[(df["controller"] == name) & df["feasible"]]
        points = front[front["controller"] == name]
        objectives = feasible[["e_rms_after_tf", "effort"]].to_numpy()
        for a in points[["e_rms_after_tf", "effort"]].to_numpy():
            dominated = np.all(objectives <= a, axis=1) & np.any(objectives < a, axis=1)
            assert not dominated.any()
        listed = points[["e_rms_after_tf", "effort"]].to_numpy()
        for trial, b in zip(feasible["trial"], objectives, strict=True):  # the front is complete, each point once
            on = trial in set(points["trial"])
            beaten = np.any(np.all(objectives <= b, axis=1) & np.any(objectives < b, axis=1))
            repeated = not on and np.any(np.all(listed == b, axis=1))  # a point found twice: listed once
            assert on + beaten + repeated == 1


def _count(monkeypatch, fail_on: int | None = None) -> list[int]:
    """Count the trials evaluated (optionally raise Ctrl-C on the ``fail_on``-th evaluation)."""
    calls: list[int] = []
    rows = evaluate.Evaluator.rows

    def counting(self, points):
        if fail_on is not None and len(calls) + 1 == fail_on:
            raise KeyboardInterrupt
        calls.append(len(points))
        return rows(self, points)

    monkeypatch.setattr(evaluate.Evaluator, "rows", counting)
    return calls


def _run(path, out, **kwargs):
    tune = read(path, tune_cli.nv_of)
    return search.run(tune, 3, out, **kwargs)


def test_resume_repeats_no_trial_and_gives_the_same_trials(single, tmp_path, monkeypatch):
    path, _, reference = single
    calls = _count(monkeypatch, fail_on=2)  # Ctrl-C while the second generation runs: asked, not told
    first = _run(path, tmp_path / "out")
    assert first.interrupted and sum(calls) == 8  # one generation of 4 trials of 2 controllers
    monkeypatch.undo()
    calls = _count(monkeypatch)
    second = _run(path, tmp_path / "out")
    assert not second.interrupted and sum(calls) == 8  # only the 8 trials not told before
    assert _run(path, tmp_path / "out").computed == 0 and sum(calls) == 8  # a third start runs nothing
    assert tune_cli.main([str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--no-plots", "-q"]) == 0
    again = pd.read_csv(tmp_path / "out" / "trials.csv")
    pd.testing.assert_frame_equal(again, reference)  # interrupted and resumed: the same trials, the same numbers


def test_the_same_seed_gives_the_same_trials_and_another_seed_others(single, tmp_path):
    path, _, reference = single
    assert _tune(path, tmp_path / "same") == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "same" / "trials.csv"), reference)
    other = _file(tmp_path, SINGLE.replace("seed = 3", "seed = 4"), "other.toml")
    assert _tune(other, tmp_path / "other") == 0
    assert not np.allclose(pd.read_csv(tmp_path / "other" / "trials.csv")["kd"], reference["kd"])


def test_robust_objective_is_the_mean_over_the_same_draws(tmp_path):
    """Each trial's metric is the mean of its runs under the n drawn payloads; the draws are the same
    for every trial and controller: a trial's metric equals the mean of gvc-sim runs at the draws."""
    path = _file(
        tmp_path,
        'duration = 0.3\n[tune]\ncontroller = ["classical", "gvc"]\ntrials = 2\nbatch = 2\nseed = 1\n'
        'objective = "e_final"\n[tune.space]\nkd = {low = 5, high = 20}\n'
        "[tune.robust]\nn = 2\nseed = 5\npayload = {low = 0.5, high = 3}\n",
    )
    assert _tune(path, tmp_path / "out") == 0
    df = pd.read_csv(tmp_path / "out" / "trials.csv")
    tune = read(path, tune_cli.nv_of)
    payloads = [d["payload"] for d in tune.draws]
    assert len(set(payloads)) == 2
    for _, row in df.iterrows():
        finals = []
        for k, payload in enumerate(payloads):
            where = tmp_path / f"{row['controller']}{row['trial']}{k}"
            argv = [ROBOT, "--duration", "0.3", "--kd", repr(row["kd"]), "--payload", repr(payload)]
            assert gvc_sim([*argv, "--controller", row["controller"], "--out", str(where), "--no-plots", "-q"]) == 0
            summary = json.loads((where / "summary.json").read_text())
            finals.append(summary["results"][row["controller"]]["metrics"]["e_final"])
        assert row["e_final"] == pytest.approx(np.mean(finals), rel=1e-9)


def test_dask_gives_the_trials_of_one_local_worker(single, tmp_path, dask_scheduler):
    """A real scheduler and two workers on 127.0.0.1 (conftest's cluster): a chunk is a whole
    group of runs, so the trials do not depend on where or on how many workers they ran."""
    path, _, reference = single
    assert tune_cli.main([str(path), "--out", str(tmp_path / "out"), "--dask", dask_scheduler, "--no-plots", "-q"]) == 0
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "out" / "trials.csv"), reference)


def test_a_changed_file_is_refused_unless_restart(single, tmp_path, capsys):
    _, out, _ = single
    changed = _file(tmp_path, SINGLE.replace("trials = 8", "trials = 9"))
    assert _tune(changed, out) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "tune.trials is 9, was 8" in err and "--restart" in err


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (('objective = "e_int"', 'objective = "e_innt"'), "not a metric"),
        (('"peak_tau_1 <= 450"', '"peak_tau_1 < 450"'), "METRIC <= NUMBER"),
        (("low = 2, high = 40", "low = 40, high = 2"), "low < high"),
        (('controller = ["classical", "gvc"]', 'controller = ["classical", "nope"]'), "unknown controller"),
        (("kd = {low = 1", "gamma = {low = 0.001, high = 0.01}\nkd = {low = 1"), "takes it"),
        (("trials = 8", "trials = 0"), "trials must be"),
        (("kd = {low = 1, high = 100", "kd = {low = -1, high = 100"), "low > 0"),
        (("lambda = {low = 2, high = 40, log = true}", "lambda = [{low = 2, high = 40}]"), "ranges for 3 joints"),
        (("[tune.space]", 'sampler = "cmaes"\n[tune.space]'), "no constraints"),
        (("duration = 0.5", "duration = -1"), "duration"),
    ],
)
def test_bad_files_are_one_line_exit_2(tmp_path, capsys, edit, words):
    path = _file(tmp_path, SINGLE.replace(*edit))
    code = _tune(path, tmp_path / "out")
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("gvc-tune: error:"), err
    assert words in err, err
    assert not (tmp_path / "out").exists()


def test_a_missing_file_is_one_line_exit_2(tmp_path, capsys):
    assert _tune(tmp_path / "nope.toml", tmp_path / "out") == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no such file" in err


@pytest.mark.parametrize(("sampler", "storage"), [("cmaes", "sqlite"), ("random", "journal")])
def test_other_samplers_and_storages_tune_and_repeat(tmp_path, sampler, storage):
    """CMA-ES on an SQLite storage and the random sampler on a journal: the budget is met, every
    trial ran, and the same file gives the same trials again."""
    body = (
        'duration = 0.3\n[tune]\ncontroller = "gvc"\ntrials = 8\nbatch = 4\nseed = 2\nobjective = "e_int"\n'
        f'sampler = "{sampler}"\nstorage = "{storage}"\n'
        "[tune.space]\nkd = {low = 1, high = 100, log = true}\nlambda = {low = 2, high = 40}\n"
    )
    path = _file(tmp_path, body)
    tables = []
    for out in ("a", "b"):
        assert _tune(path, tmp_path / out) == 0
        tables.append(pd.read_csv(tmp_path / out / "trials.csv"))
    assert len(tables[0]) == 8 and set(tables[0]["status"]) == {"ok"}
    assert (tmp_path / "a" / ("optuna.sqlite3" if storage == "sqlite" else "optuna.journal")).is_file()
    pd.testing.assert_frame_equal(tables[0], tables[1])
