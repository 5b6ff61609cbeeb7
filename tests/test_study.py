"""gvc-study: study files to runs, rows equal to gvc-sim's own runs, resuming, workers and Dask."""

import csv
import json
import os
import signal
import subprocess
import sys
from collections import Counter

import numpy as np
import pandas as pd
import pytest

from gvc_pin.cli import main as gvc_sim
from gvc_pin.study import load, parse, run_point
from gvc_pin.study.cli import main as gvc_study
from gvc_pin.study.execute import execute
from gvc_pin.study.spec import StudyError, read, to_argv

from conftest import ROOT, YASUKAWA, wait_for

"""gvc-sim options announced by the lead but not merged yet (the example studies use them)."""


def _study(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


GRID = f"""
[base]
robot = "{YASUKAWA}"
duration = 0.3
[grid]
kd = [3, 9, 27]
lambda = [6, 12]
"""


# --- the study file -------------------------------------------------------------------------


def test_grid_as_written_in_the_issue():
    study = parse(
        {"base": {"robot": "robots/yasukawa.urdf", "duration": 3}, "grid": {"kd": [3, 9, 27], "lambda": [6, 12]}}
    )
    assert study.axes == ("kd", "lambda")
    assert [p.params for p in study.points] == [{"kd": k, "lambda": l} for k in (3, 9, 27) for l in (6, 12)]
    assert [p.run for p in study.points] == list(range(6))
    assert study.points[0].options == {"robot": "robots/yasukawa.urdf", "duration": 3, "kd": 3, "lambda": 6}


def test_ranges_zip_and_constant_axes():
    study = parse(
        {
            "grid": {"kd": {"start": 1, "stop": 100, "num": 3, "log": True}, "dt": {"start": 1, "stop": 3, "num": 3}},
            "zip": {"start": ["0,0,0", "0.1,0.1,0.1"], "goal": ["1,1,1", "1.1,1.1,1.1"], "duration": 2},
        }
    )
    kd = sorted({p.options["kd"] for p in study.points})
    np.testing.assert_allclose(kd, [1.0, 10.0, 100.0], rtol=1e-12)
    assert sorted({p.options["dt"] for p in study.points}) == [1, 2, 3]  # an integer range stays integer
    assert all(type(p.options["dt"]) is int for p in study.points)
    assert len(study.points) == 3 * 3 * 2
    assert {(p.options["start"], p.options["goal"]) for p in study.points} == {
        ("0,0,0", "1,1,1"),
        ("0.1,0.1,0.1", "1.1,1.1,1.1"),
    }
    assert all(p.options["duration"] == 2 for p in study.points)
    assert study.axes == ("kd", "dt", "start", "goal")  # duration has one value: not a varied axis


def test_random_draws_are_reproducible_from_the_run_seed():
    doc = {"random": {"n": 50, "seed": 7, "kd": {"low": 5, "high": 15}, "lambda": {"low": 1, "high": 100, "log": True}}}
    a, b = parse(doc), parse(doc)
    assert [p.options for p in a.points] == [p.options for p in b.points]
    seeds = [p.seed for p in a.points]
    assert len(set(seeds)) == 50
    kd = np.array([p.options["kd"] for p in a.points])
    lam = np.array([p.options["lambda"] for p in a.points])
    assert kd.min() >= 5 and kd.max() <= 15 and lam.min() >= 1 and lam.max() <= 100
    # every row's seed alone gives its draw (the documented rule: keys in file order)
    for p in a.points[:5]:
        rng = np.random.default_rng(p.seed)
        assert p.options["kd"] == rng.uniform(5, 15)
        assert p.options["lambda"] == pytest.approx(np.exp(rng.uniform(np.log(1), np.log(100))), rel=1e-15)
    other = parse({"random": {**doc["random"], "seed": 8}})
    assert [p.options["kd"] for p in other.points] != list(kd)


@pytest.mark.parametrize(
    ("doc", "words"),
    [
        ({"grid": {"kdd": [1, 2]}}, ["unknown option 'kdd'", "did you mean kd"]),
        ({"base": {"out": "x"}}, ["out", "not a setting of a run"]),
        ({"grids": {"kd": [1]}}, ["'grids'", "did you mean [grid]"]),
        ({"base": {"kd": 3}, "grid": {"kd": [1, 2]}}, ["kd is in both [base] and [grid]"]),
        ({"zip": {"kd": [1, 2], "lambda": [1, 2, 3]}}, ["different lengths", "kd 2", "lambda 3"]),
        ({"grid": {"kd": {"start": 1, "stop": 2}}}, ["missing num"]),
        ({"random": {"kd": {"low": 1, "high": 2}}}, ["no n"]),
        ({"random": {"n": 3, "kd": [1, 2]}}, ["give a distribution"]),
        ({"grid": {"kd": []}}, ["empty list"]),
    ],
)
def test_bad_study_files_are_named(doc, words):
    with pytest.raises(StudyError) as info:
        parse(doc)
    assert all(w in str(info.value) for w in words), str(info.value)


def test_options_become_gvc_sims_command_line():
    argv = to_argv({"kd": [9, 9, 3], "start": [-1.5, 0.25, 2], "sampled": False, "robot": "ur5", "dt": 0.1 + 0.2})
    assert argv == ["ur5", "--kd=9,9,3", "--start=-1.5,0.25,2", "--no-sampled", f"--dt={0.1 + 0.2!r}"]


@pytest.mark.parametrize(
    ("base", "grid", "words"),
    [
        ("", 'kd = [3, "x"]', ["run 1", "kd = 'x'", "--kd", "'x' is not a number"]),
        ("", "kd = [3, -1]", ["run 1", "--kd must be positive"]),
        ("", "lambda = [[1, 2]]", ["--lambda has 2 values for 3 joints"]),
        ("ordering = 'lr'", "", ["--ordering", "invalid choice"]),
        ("kdd = 3", "", ["unknown option 'kdd'"]),
    ],
)
def test_bad_values_stop_the_study_before_any_run(tmp_path, capsys, base, grid, words):
    path = _study(tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.2\n{base}\n[grid]\n{grid}\n')
    out = tmp_path / "out"
    assert gvc_study([str(path), "--out", str(out)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if "warning" not in line]
    assert len(err) == 1 and err[0].startswith("gvc-study: error: "), err
    assert all(w in err[0] for w in words), err[0]
    assert not out.exists()  # nothing ran, nothing was written


def test_dry_run_counts_runs(tmp_path, capsys):
    path = _study(tmp_path, GRID)
    assert gvc_study([str(path), "--dry-run", "--workers", "2", "--out", str(tmp_path / "o")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0] == "6 runs" and lines[1].startswith("12 rows") and "on 2 workers" in lines[1]
    assert not (tmp_path / "o").exists()


# --- one run --------------------------------------------------------------------------------


def _read_csv(path):
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if not r[0].startswith("#")]  # the first line is the run's metadata
    data = np.array(rows[1:], dtype=float)
    return {h: data[:, i] for i, h in enumerate(rows[0])}


def test_a_row_equals_the_same_gvc_sim_run(tmp_path):
    """The row's metrics against gvc-sim's files of the same options, recomputed here from
    the CSV (np.trapezoid, numpy max) and summary.json. The study runs its points in lock-step
    batches (gvc_pin.batch) and gvc-sim alone: the two agree to some 1e-13 of each quantity
    (abaInParallel's WORLD convention against pin.aba's LOCAL one, numpy's Cholesky against
    scipy's dpotrf), so the comparison is to REL, not exact."""
    options = {"robot": str(YASUKAWA), "kd": 27, "lambda": 6, "duration": 1.5, "sampled": True}
    out = tmp_path / "sim"
    assert gvc_sim([*to_argv(options), "--out", str(out), "--no-plots", "-q"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    rows = {r["controller"]: r for r in run_point(options)}
    assert list(rows) == doc["controllers"]
    for name, row in rows.items():
        col = _read_csv(out / f"{name}.csv")
        tau = np.column_stack([col[f"tau_{k}"] for k in (1, 2, 3)])
        after = col["t"] >= 1.0 - 1e-9
        assert row["status"] == "ok"
        assert row["e_final"] == pytest.approx(doc["results"][name]["at"]["1.5"]["e_norm"], rel=REL)
        assert [row[f"peak_tau_{k}"] for k in (1, 2, 3)] == pytest.approx(doc["results"][name]["max_abs_tau"], rel=REL)
        assert row["e_int"] == pytest.approx(np.trapezoid(col["e_norm"], col["t"]), rel=REL)
        assert row["e2_int"] == pytest.approx(np.trapezoid(col["e_norm"] ** 2, col["t"]), rel=REL)
        assert row["effort"] == pytest.approx(np.trapezoid((tau**2).sum(axis=1), col["t"]), rel=REL)
        assert row["e_max_after_tf"] == pytest.approx(col["e_norm"][after].max(), rel=REL)
        rms = np.sqrt(np.trapezoid(col["e_norm"][after] ** 2, col["t"][after]) / 0.5)
        assert row["e_rms_after_tf"] == pytest.approx(rms, rel=REL)


REL = 1e-9
"""A batched run against the same run alone: they differ by some 1e-13 (see above)."""


def test_failures_are_rows_not_exceptions():
    refused = run_point({"robot": str(YASUKAWA), "kd": [1, 2]})  # a row per controller, each saying why
    assert [r["controller"] for r in refused] == ["classical", "gvc"]
    assert all(r["status"] == "refused" and "--kd has 2 values for 3 joints" in r["message"] for r in refused)
    (unparsed,) = run_point({"robot": str(YASUKAWA), "kd": "x"})  # refused before its controllers are known
    assert unparsed["controller"] == "" and unparsed["status"] == "refused" and "'x'" in unparsed["message"]
    rows = run_point({"robot": str(YASUKAWA), "dt": 0.2, "kd": 200, "duration": 1.0})
    assert [r["status"] for r in rows] == ["diverged", "diverged"]
    for r in rows:
        assert 0 < r["diverged_t"] <= 1.0 and r["diverged_joint"].startswith("joint")
        assert f"t = {r['diverged_t']:.4g} s" in r["message"]
    missing = run_point({"robot": str(ROOT / "no-such-arm.urdf")})
    assert all(r["status"] == "refused" and "no such file" in r["message"] for r in missing)


# --- whole studies --------------------------------------------------------------------------

MIXED = f"""
[base]
robot = "{YASUKAWA}"
duration = 0.5
[grid]
dt = [0.005, 0.1]
kd = [9, 200]
[random]
n = 2
seed = 3
lambda = {{low = 6, high = 7}}
"""


@pytest.fixture(scope="module")
def local_table(tmp_path_factory):
    """The MIXED study on one process: 8 runs, the dt = 0.1, kd = 200 ones diverge."""
    tmp = tmp_path_factory.mktemp("local")
    path = _study(tmp, MIXED)
    outcome = execute(read(path), tmp / "out", workers=1, quiet=True)
    return path, tmp / "out", outcome.table


def test_the_table(local_table):
    _, out, df = local_table
    assert list(df.columns[:5]) == ["run", "dt", "kd", "lambda", "seed"]
    assert len(df) == 16 and df["run"].tolist() == [r for r in range(8) for _ in range(2)]
    assert df["controller"].tolist() == ["classical", "gvc"] * 8
    diverged = df[(df["dt"] == 0.1) & (df["kd"] == 200)]
    assert len(diverged) == 4 and (diverged["status"] == "diverged").all() and diverged["e_final"].isna().all()
    ok = df["status"] == "ok"
    assert df.loc[ok, "e_final"].notna().all() and df.loc[~ok, "e_final"].isna().all() and ok.sum() >= 8
    assert (df.loc[~ok, "message"].str.contains("diverged at t = ")).all()
    # the random draws are shared by every grid point (common random numbers) and reproducible
    assert df.groupby("run")["lambda"].first().tolist()[:2] == df.groupby("run")["lambda"].first().tolist()[2:4]
    pd.testing.assert_frame_equal(load(out), df)
    csv_table = pd.read_csv(out / "runs.csv", keep_default_na=False, na_values=[""])
    np.testing.assert_allclose(csv_table["e_int"], df["e_int"], rtol=1e-15)
    assert not (out / "runs").exists()  # per-run CSVs only with --keep-runs


def test_two_workers_and_other_chunks_give_the_same_table(local_table, tmp_path):
    path, _, df = local_table
    two = execute(read(path), tmp_path / "two", workers=2, chunk=3, quiet=True, keep_runs=True)
    pd.testing.assert_frame_equal(two.table, df)
    kept = _read_csv(tmp_path / "two" / "runs" / "000000" / "gvc.csv")
    assert kept["e_norm"][-1] == df.loc[(df["run"] == 0) & (df["controller"] == "gvc"), "e_final"].item()


def test_an_interrupted_study_computes_only_what_is_missing(local_table, tmp_path):
    path, _, df = local_table
    first = execute(read(path), tmp_path / "r", workers=1, chunk=2, quiet=True)
    parts = sorted((tmp_path / "r" / "parts").glob("*.parquet"))
    assert len(parts) == 4 and first.computed == 8
    for p in parts[1:3]:  # as if the study had stopped before these chunks were written
        p.unlink()
    (tmp_path / "r" / "runs.parquet").unlink()
    again = execute(read(path), tmp_path / "r", workers=1, quiet=True)
    assert (again.computed, again.reused) == (4, 4)
    pd.testing.assert_frame_equal(again.table, df)
    pd.testing.assert_frame_equal(load(tmp_path / "r"), df)


def test_a_changed_study_is_refused_unless_restart(tmp_path, capsys):
    out = tmp_path / "c"
    small = _study(tmp_path, GRID.replace("[3, 9, 27]", "[3]"))
    assert gvc_study([str(small), "--out", str(out), "--workers", "1", "--no-plots", "-q"]) == 0
    changed = _study(tmp_path, GRID.replace("[3, 9, 27]", "[3, 9]"))
    assert gvc_study([str(changed), "--out", str(out), "--workers", "1", "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "grid.kd is [3, 9], was [3]" in err and "--restart" in err
    assert gvc_study([str(changed), "--out", str(out), "--workers", "1", "--no-plots", "-q", "--restart"]) == 0
    assert load(out)["kd"].tolist() == [3] * 4 + [9] * 4


def test_dask_cluster_gives_the_same_table(local_table, tmp_path, dask_scheduler):
    """A real scheduler and two workers, each its own process, on 127.0.0.1 (conftest's cluster)."""
    path, _, df = local_table
    outcome = execute(read(path), tmp_path / "dask", dask=dask_scheduler, chunk=2, quiet=True)
    pd.testing.assert_frame_equal(outcome.table, df)


# --- figures and examples -------------------------------------------------------------------


def test_heatmaps_and_their_ratio(tmp_path):
    from gvc_pin.study.figures import heatmaps, study_figures

    path = _study(tmp_path, GRID.replace("0.3", "0.2"))
    study = read(path)
    df = execute(study, tmp_path / "out", workers=1, quiet=True).table
    fig = heatmaps(df, "e_final", "lambda", "kd", ("classical", "gvc"))
    panels = [ax for ax in fig.axes if ax.images]
    assert [ax.get_title() for ax in panels][:2] == ["CL (eq. 8)", "GVC (eq. 10)"]
    ratio = panels[2].images[0].get_array()
    cl = df[df.controller == "classical"].set_index(["kd", "lambda"])["e_final"]
    gvc = df[df.controller == "gvc"].set_index(["kd", "lambda"])["e_final"]
    assert ratio.shape == (3, 2)
    assert ratio[2, 0] == pytest.approx(cl[(27, 6)] / gvc[(27, 6)], rel=1e-12)  # rows kd, columns lambda
    names = set(study_figures(df, study))
    assert {"heatmap_e_final", "heatmap_effort"} <= names and not any(n.startswith("distribution") for n in names)


def test_distributions_of_random_draws(local_table):
    from gvc_pin.study.figures import distributions, study_figures

    path, _, df = local_table
    fig = distributions(df, "e_final")
    (ax,) = fig.axes
    assert [t.get_text() for t in ax.get_xticklabels()] == ["CL (eq. 8)", "GVC (eq. 10)"]
    runs = df.loc[df.e_final.notna(), "run"].nunique()  # diverged rows have no e_final
    assert f"({runs} runs, 2 controllers)" in ax.get_title()
    assert any(n.startswith("distribution_") for n in study_figures(df, read(path)))


@pytest.mark.parametrize("name", ["gains", "robustness", "arms", "frequency"])
def test_example_studies_parse(name):
    study = read(ROOT / "examples" / "studies" / f"{name}.toml")
    assert len(study.points) > 1 and study.axes


def test_ctrl_c_then_the_same_command_ends_with_the_uninterrupted_table(tmp_path):
    """gvc-study in its own process, SIGINT once two chunks are written (exit 130), rerun."""
    path = _study(tmp_path, GRID.replace("0.3", "1.5"))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "gvc_pin.study.cli", str(path), "--out", str(out), "--workers", "1"]
    command += ["--chunk", "1", "--no-plots", "-q"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(list((out / "parts").glob("*.parquet"))) >= 2 or proc.poll() is not None, 60, "parts")
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    if proc.returncode == 0:
        pytest.skip("the study ended before it could be interrupted")
    assert proc.returncode == 130 and "rerun the same command to finish" in err
    done = len(list((out / "parts").glob("*.parquet")))
    assert 2 <= done < 6 and not (out / "runs.parquet").exists()
    again = execute(read(path), out, workers=1, quiet=True)
    assert (again.computed, again.reused) == (6 - done, done)
    whole = execute(read(path), tmp_path / "whole", workers=1, quiet=True)
    pd.testing.assert_frame_equal(again.table, whole.table)


def test_an_axis_of_numbers_and_lists_is_one_column_of_text(tmp_path):
    path = _study(tmp_path, GRID.replace("kd = [3, 9, 27]", "kd = [3, [9, 9, 3]]").replace("0.3", "0.1"))
    df = execute(read(path), tmp_path / "out", workers=1, quiet=True).table
    assert df["kd"].tolist() == ["3"] * 4 + ["9,9,3"] * 4 and (df["status"] == "ok").all()


def test_progress_without_a_terminal_is_a_line_in_the_log():
    import io

    from gvc_pin.study.execute import Progress

    log = io.StringIO()
    progress = Progress(total=10, done=4, stream=log, every=0.0)
    progress.update(runs=2, failed=1)
    progress.close()
    (line,) = log.getvalue().splitlines()
    assert line.startswith("gvc-study: 6/10 runs done, 1 failed, ") and "runs/s" in line and "min left" in line


def test_several_robots_share_one_table(tmp_path):
    path = _study(tmp_path, f'[base]\nduration = 0.1\n[grid]\nrobot = ["{YASUKAWA}", "ur5"]\n')
    df = execute(read(path), tmp_path / "out", workers=1, quiet=True).table
    assert df["robot"].tolist() == [str(YASUKAWA)] * 2 + ["ur5"] * 2 and (df["status"] == "ok").all()
    peaks = [f"peak_tau_{k}" for k in range(1, 7)]
    first = list(df.columns).index("peak_tau_1")
    assert list(df.columns[first : first + 6]) == peaks
    assert df.loc[:1, peaks[3:]].isna().all().all() and df.loc[2:, peaks].notna().all().all()


def test_runs_batch_only_with_other_runs_of_their_plant():
    """A batch of one costs about twice a single run: a run is batched when another run of the study
    has its robot and time grid, whatever its gains, start, limits, noise or plant conditions (each
    run's plant is stepped by its own ABA in the batch)."""
    from gvc_pin.study.runner import batchable
    from gvc_pin.study.spec import Point

    base = {"robot": "yasukawa", "duration": 1}
    points = [
        Point(0, {**base, "kd": 3}, {}),
        Point(1, {**base, "model-error": 20, "seed": 1}, {}),
        Point(2, {**base, "kd": 9, "noise": [0.001, 0.01], "seed": 4}, {}),  # a noise seed does not change the plant
        Point(3, {**base, "model-error": 20, "seed": 2}, {}),  # another plant
        Point(4, {**base, "payload": 2.0}, {}),
        Point(5, {**base, "duration": 2}, {}),  # another time grid, alone
        Point(6, {**base, "robot": "ur5"}, {}),  # another robot, alone
    ]
    out = batchable(points)
    assert sorted(p.run for p in out) == list(range(7))
    assert {p.run: p.batch for p in out} == {0: True, 1: True, 2: True, 3: True, 4: True, 5: False, 6: False}
    runs = [p.run for p in out]
    pos = sorted(runs.index(i) for i in range(5))
    assert pos == list(range(pos[0], pos[0] + 5))  # one group, side by side for the chunks


@pytest.mark.parametrize(
    "axes",
    [
        "controller = ['classical', 'gvc']\nkd = [2, 4, 6, 8, 10, 12]",
        "kd = [2, 4, 6, 8, 10, 12]\ncontroller = ['classical', 'gvc']",
    ],
)
def test_a_shared_batch_goes_to_the_workers_in_equal_shares_of_each_controller(tmp_path, axes):
    """A GVC run costs about twice a classical one: the chunks of a group that shares a batch take
    the same number of runs of each controller, whichever axis varies the controller, so that the
    workers finish together; every run is in one chunk."""
    from gvc_pin.study.execute import chunks

    study = read(_study(tmp_path, f'[base]\nrobot = "{YASUKAWA}"\nduration = 0.1\n[grid]\n{axes}\n'))
    out = list(chunks(study, np.zeros(len(study.points), dtype=bool), 50, workers=2, fixed=False))
    assert sorted(p.run for c in out for p in c) == list(range(12))
    assert all(p.batch for c in out for p in c)
    assert [sorted(Counter(p.options["controller"] for p in c).values()) for c in out] == [[3, 3], [3, 3]]


@pytest.mark.parametrize("content", ["{bad", "[1]", '{"study": 3}'])
def test_a_damaged_study_record_is_one_line(tmp_path, capsys, content):
    path = _study(tmp_path, GRID)
    out = tmp_path / "o"
    out.mkdir()
    (out / "study.json").write_text(content)
    assert gvc_study([str(path), "--out", str(out), "--workers", "1"]) == 2
    err = [ln for ln in capsys.readouterr().err.strip().splitlines() if ": warning: " not in ln]
    assert len(err) == 1 and "study.json" in err[0] and "--restart" in err[0]
