"""Result files and the command line: CSVs read back exactly, summary.json repeats a run with
``gvc-sim --from``, bad input is one line and exit 2, the terminal report is clean."""

from __future__ import annotations

import hashlib
import io
import json
import re
import shutil
import subprocess
import sys
import unicodedata
from dataclasses import fields
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin import Scenario, load_robot, paper_scenario, read_csv, run
from gvc_pin.cli import Progress, main
from gvc_pin.results import load_results, read_summary
from gvc_pin.scenario import OPTIONAL_FIELDS

URDF = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"
ARRAYS = ("t", "q", "v", "q_des", "v_des", "tau", "e", "e_norm", "ev_norm", "kinetic_energy", "u", "N", "yinv_norm")


@pytest.fixture(scope="module")
def paper():
    return run(load_robot(URDF), paper_scenario())


def paper_data_warnings_removed(err: str) -> str:
    """stderr without the two warnings every run of the paper's arm gets (issue #5): its links 1
    and 3 violate the triangle inequality of the principal moments."""
    return "".join(line for line in err.splitlines(keepends=True) if "violate the triangle inequality" not in line)


def gvc_sim(*argv: str | Path) -> int:
    """``gvc-sim argv`` in-process; argparse errors exit through SystemExit."""
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return int(exc.code)


def assert_same_bits(a: np.ndarray | None, b: np.ndarray | None) -> None:
    assert (a is None) == (b is None)
    if a is not None:
        assert a.shape == b.shape and a.dtype == b.dtype
        assert np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()


@pytest.mark.parametrize("name", ["classical", "gvc"])
def test_csv_reads_back_bit_for_bit(paper, tmp_path, name):
    result = paper[name]
    back = read_csv(result.to_csv(tmp_path / f"{name}.csv"))
    assert back.controller == name
    for field in ARRAYS:
        assert_same_bits(getattr(result, field), getattr(back, field))
    assert_same_bits(result.quasi_kinetic_energy, back.quasi_kinetic_energy)
    assert back.dt == pytest.approx(result.dt, rel=1e-12)


def test_scenario_round_trips_through_its_dict():
    s = paper_scenario().with_(kd=(9.0, 8.0, 7.0), sampled=True, ordering="jain-rodriguez")
    again = Scenario.from_dict(json.loads(json.dumps(s.as_dict())))
    assert again == s and isinstance(again.kd, tuple)
    with pytest.raises(ValueError, match="unknown scenario field"):
        Scenario.from_dict({**s.as_dict(), "gain": 3})
    with pytest.raises(ValueError, match="lacks goal"):
        Scenario.from_dict({"start": [0.0]})


def test_summary_records_the_full_configuration(tmp_path, capsys):
    out = tmp_path / "run"
    assert gvc_sim(URDF, "--duration", "0.4", "--kd", "7", "--sampled", "--out", out, "--no-plots", "-q") == 0
    doc = json.loads((out / "summary.json").read_text())
    assert doc["robot"] == str(URDF)
    assert doc["robot_sha256"] == hashlib.sha256(URDF.read_bytes()).hexdigest()
    assert set(doc["scenario"]) == {f.name for f in fields(Scenario)} - set(OPTIONAL_FIELDS)  # unset: left out
    assert doc["scenario"]["duration"] == 0.4 and doc["scenario"]["kd"] == 7.0
    assert doc["scenario"]["dt"] == 0.005 and doc["scenario"]["lam"] == 12.0
    assert doc["scenario"]["sampled"] is True and "sampled" in doc["integrator"]["controller"]
    assert doc["scenario"]["offset"] == 0.2 and doc["trajectory"]["start_offset"] == 0.2
    assert doc["scenario"]["ordering"] == "loduha-ravani"
    assert doc["trajectory"]["t_f"] == 1.0 and doc["trajectory"]["goal"] == pytest.approx(
        [-2 * np.pi / 3, 0, np.pi / 2]
    )
    assert doc["versions"]["pin"] == pin.__version__ and doc["versions"]["numpy"] == np.__version__
    assert "gvc-pin" in doc["versions"]
    assert doc["controllers"] == ["classical", "gvc"]
    assert doc["command"].startswith("gvc-sim ") and "--kd 7" in doc["command"]
    assert capsys.readouterr().out == ""  # --quiet


def test_from_repeats_the_run_and_options_override(tmp_path):
    first, again, shorter = tmp_path / "first", tmp_path / "again", tmp_path / "shorter"
    assert gvc_sim(URDF, "--duration", "0.6", "--kd", "7", "--out", first, "--no-plots", "-q") == 0
    assert gvc_sim("--from", first / "summary.json", "--out", again, "--no-plots", "-q") == 0
    for name in ("classical.csv", "gvc.csv"):
        assert (first / name).read_bytes() == (again / name).read_bytes()
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, again))
    assert a["scenario"] == b["scenario"] and a["robot_sha256"] == b["robot_sha256"]
    for doc in (a, b):
        for row in doc["results"].values():
            row.pop("wall_time_s")
    assert a["results"] == b["results"]

    # an option on the command line overrides the file's; the rest is kept (K_D = 7)
    assert (
        gvc_sim("--from", first, "--duration", "0.3", "--controller", "gvc", "--out", shorter, "--no-plots", "-q") == 0
    )
    s = json.loads((shorter / "summary.json").read_text())
    assert s["scenario"]["duration"] == 0.3 and s["scenario"]["kd"] == 7.0 and s["controllers"] == ["gvc"]
    long_, short = read_csv(first / "gvc.csv"), read_csv(shorter / "gvc.csv")
    assert len(short.t) == 61  # 0.3 s in steps of 0.005 s
    np.testing.assert_array_equal(short.q, long_.q[:61])  # the same run, cut short
    assert not (shorter / "classical.csv").exists()


def test_load_results_gives_back_the_in_memory_results(tmp_path):
    out = tmp_path / "run"
    assert gvc_sim(URDF, "--duration", "0.5", "--out", out, "--no-plots", "-q") == 0
    scenario = read_summary(out / "summary.json").scenario
    assert scenario == paper_scenario().with_(duration=0.5)
    fresh, loaded = run(load_robot(URDF), scenario), load_results(out)
    assert set(loaded) == {"classical", "gvc"}
    for name in loaded:
        for field in ARRAYS:
            assert_same_bits(getattr(fresh[name], field), getattr(loaded[name], field))
        assert loaded[name].dt == 0.005 and loaded[name].sampled is False


def test_from_finds_a_relative_robot_and_warns_when_it_changed(tmp_path, monkeypatch, capsys):
    project = tmp_path / "project"
    (project / "robots").mkdir(parents=True)
    shutil.copy(URDF, project / "robots" / "arm.urdf")
    monkeypatch.chdir(project)
    assert gvc_sim("robots/arm.urdf", "--duration", "0.2", "--out", "results", "--no-plots", "-q") == 0
    assert json.loads(Path("results/summary.json").read_text())["robot"] == "robots/arm.urdf"  # as given

    monkeypatch.chdir(tmp_path)  # elsewhere: the recorded absolute path is used
    assert gvc_sim("--from", project / "results" / "summary.json", "--out", "again", "--no-plots", "-q") == 0
    assert paper_data_warnings_removed(capsys.readouterr().err) == ""
    with (project / "robots" / "arm.urdf").open("a") as fh:
        fh.write("<!-- edited -->\n")
    assert gvc_sim("--from", project / "results" / "summary.json", "--out", "again", "--no-plots", "-q") == 0
    err = capsys.readouterr().err
    assert "warning" in err and "changed" in err and "arm.urdf" in err
    assert (Path("again/gvc.csv").read_bytes()) == (project / "results" / "gvc.csv").read_bytes()


ONE_JOINT = """<robot name="pendulum"><link name="base"/>
  <joint name="j" type="revolute"><parent link="base"/><child link="bob"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/></joint>
  <link name="bob"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
</robot>"""


def bad_inputs(tmp_path: Path) -> list[list[str | Path]]:
    malformed = tmp_path / "malformed.json"
    malformed.write_text("{not json")
    unknown = tmp_path / "unknown.json"
    unknown.write_text(json.dumps({"robot": str(URDF), "scenario": {"start": [0], "goal": [1], "gain": 2}}))
    paper_run = tmp_path / "paper_run.json"
    paper_run.write_text(json.dumps({"robot": str(URDF), "scenario": paper_scenario().as_dict()}))
    one_joint = tmp_path / "one_joint.urdf"
    one_joint.write_text(ONE_JOINT)
    wrong_n = tmp_path / "wrong_n.json"
    wrong_n.write_text(json.dumps({"robot": str(URDF), "scenario": paper_scenario().with_(kd=(1.0, 2.0)).as_dict()}))
    return [
        [],
        ["--from", tmp_path / "missing.json"],
        ["--from", malformed],
        ["--from", unknown],
        ["--from", wrong_n],
        [URDF, "--format", "gif"],
        [URDF, "--kd", "1,2"],
        [tmp_path / "missing.urdf"],
        [one_joint, "--from", paper_run],  # a run of a 3-joint arm on a 1-joint one
    ]


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    for argv in bad_inputs(tmp_path):
        assert gvc_sim(*argv, "--out", tmp_path / "out", "-q") == 2, argv
        err = capsys.readouterr().err
        assert err.startswith("gvc-sim: error: ") and err.count("\n") == 1, (argv, err)
        assert "Traceback" not in err


def test_report_on_a_pipe_table_marks_the_smaller_value_and_no_progress_bar(tmp_path, capsys):
    out = tmp_path / "run"
    assert gvc_sim(URDF, "--out", out, "--no-plots") == 0
    captured = capsys.readouterr()
    assert paper_data_warnings_removed(captured.err) == ""  # not a terminal: no progress bar
    lines = captured.out.splitlines()
    rows = [ln for ln in lines if "e-" in ln or "e+" in ln]
    assert len(rows) == 15 + 6 + 3  # 3 quantities at t = 0.5, 1, 1.5, 2, 3 s; 6 + 3 (task space) metrics in e-notation
    for row in rows:  # the starred value is the smaller one
        cells = re.findall(r"(\d\.\d{4}e[+-]\d\d)( \*)?", row)
        values, stars = [float(v) for v, _ in cells], [bool(s) for _, s in cells]
        assert len(values) == 2 and stars == [v == min(values) for v in values], row

    def width(text: str) -> int:
        return sum(not unicodedata.combining(c) for c in text)

    ends = {width(row[: row.index("e", row.index(".")) + 4]) for row in rows}  # end of the first number
    assert len(ends) == 1, "the first number column is not aligned"
    for name in ("classical.csv", "gvc.csv", "summary.json"):
        assert any(name in ln for ln in lines)
    assert any(ln.startswith("repeat with: gvc-sim --from ") for ln in lines)


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_bar_only_on_a_terminal_and_only_for_slow_runs():
    tty = FakeTerminal()
    bar = Progress(2.0, ["classical", "gvc"], stream=tty, delay=0.0)
    bar("gvc")(1.0)  # half of the second of two 2 s runs: 3 of the 4 s simulated, then the writing
    bar.bar.refresh()
    share = 3.0 / (4.0 * (1 + Progress.WRITING))
    assert f"{100 * share:3.0f}%" in tty.getvalue()
    bar.stage("done", 1.0)
    bar.bar.refresh()
    assert "100%" in tty.getvalue()  # the writing is on the bar: it ends at 100 %
    bar.close()

    pipe = io.StringIO()
    bar = Progress(2.0, ["gvc"], stream=pipe, delay=0.0)
    bar("gvc")(1.0)
    bar.close()
    assert pipe.getvalue() == ""

    quick = FakeTerminal()
    bar = Progress(2.0, ["gvc"], stream=quick, delay=1e9)  # the run is over before the bar shows
    bar("gvc")(1.0)
    bar.close()
    assert quick.getvalue() == ""


def test_figures_are_written_by_default_and_skipped_with_no_plots(tmp_path):
    assert gvc_sim(URDF, "--duration", "0.2", "--out", tmp_path / "a", "--format", "svg", "-q") == 0
    assert sorted(p.name for p in (tmp_path / "a").glob("figure*")) == ["figure2.svg", "figure3.svg", "figure4.svg"]
    assert gvc_sim(URDF, "--duration", "0.2", "--out", tmp_path / "b", "--no-plots", "-q") == 0
    assert list((tmp_path / "b").glob("figure*")) == []


def test_reproduce_paper_example_runs(tmp_path):
    example = URDF.parents[1] / "examples" / "reproduce_paper.py"
    done = subprocess.run([sys.executable, str(example), str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "min ‖Υ⁻¹‖₂ = 1.00" in done.stdout and "K_GVC < K_CL for all t >= 1.5 s: True" in done.stdout
    names = {p.name for p in tmp_path.iterdir()}
    assert {"gvc.csv", "classical.csv", "summary.json", "figure2.png", "figure3.png", "figure4.png"} <= names
    # the API run is the command line's run: same numbers
    assert gvc_sim("--from", tmp_path / "summary.json", "--out", tmp_path / "cli", "--no-plots", "-q") == 0
    assert (tmp_path / "cli" / "gvc.csv").read_bytes() == (tmp_path / "gvc.csv").read_bytes()


def test_unwritable_out_is_one_line_and_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    assert gvc_sim(URDF, "--duration", "0.1", "--out", blocker / "sub", "--no-plots", "-q") == 2
    err = capsys.readouterr().err
    assert err.startswith("gvc-sim: error: cannot write to") and err.count("\n") == 1


def test_a_result_is_strict_about_its_attributes(paper):
    """A misspelled name raises instead of answering None; the recorded quantities are reached
    through ``recorded`` or their known names (None where the controller does not record them)."""
    gvc, classical = paper["gvc"], paper["classical"]
    with pytest.raises(AttributeError, match="e_nrom"):
        gvc.e_nrom  # noqa: B018
    with pytest.raises(AttributeError):
        classical.s_u  # noqa: B018
    assert gvc.u is gvc.recorded["u"].values and gvc.N is gvc.recorded["N"].values
    assert classical.u is None and "u" not in classical.recorded


def test_a_result_describes_its_run(tmp_path):
    """Conditions (noise, seed, limit, rate), start state and trajectory are on the result: the
    start state is the first recorded row, the rate of ``sampled`` is one step per update, and the
    limit is one value per joint; the CSV's first line keeps the keys it always had."""
    from gvc_pin import Conditions, simulate
    from gvc_pin.scenario import controllers_of

    model = load_robot(URDF).model
    sc = paper_scenario().with_(duration=0.1)
    gvc = controllers_of(model, sc, ("gvc",))["gvc"]
    q0, v0 = sc.initial_state(model)[0], np.array([0.1, -0.2, 0.3])
    given = Conditions(torque_limit=np.array(50.0), noise_q=1e-3, noise_v=2e-3, seed=11)
    r = simulate(model, gvc, q0, v0, sc.duration, sc.dt, sampled=True, conditions=given)
    c = r.conditions
    assert (c.noise_q, c.noise_v, c.seed, c.control_every) == (1e-3, 2e-3, 11, 1)
    assert c.torque_limit.tolist() == [50.0, 50.0, 50.0] == r.params["torque_limit"]
    assert np.array_equal(r.q0, q0) and np.array_equal(r.v0, v0)
    assert np.array_equal(r.q[0], q0) and np.array_equal(r.v[0], v0)
    assert r.trajectory == gvc.trajectory.spec() and r.trajectory["t_f"] == sc.t_f
    meta = json.loads(r.to_csv(tmp_path / "gvc.csv").read_text().splitlines()[0].split(" ", 3)[3])
    assert set(meta) == {"controller", "label", "robot", "joint_names", "dt", "sampled", "record_every", "status",
                         "message", "params", "recorded"}  # fmt: skip
    continuous = simulate(model, gvc, q0, None, sc.duration, sc.dt)
    assert continuous.conditions.control_every == 0 and not continuous.conditions.noisy
    assert continuous.conditions.torque_limit is None and not continuous.v0.any()


def test_a_new_format_is_one_registration(paper, tmp_path, monkeypatch):
    """The I/O interface alone: a format of the test's own (NPZ of the columns, the metadata as
    JSON) registered by name and extension writes and reads a result's table, and the result
    round-trips the bits through it; CSV goes through the same registry."""
    import gvc_pin.io as gio
    from gvc_pin.result import SimulationResult

    def write(path, meta, cols):
        np.savez(path, **{f"col:{k}": v for k, v in cols.items()}, meta=json.dumps(meta))
        return path

    def read(path):
        z = np.load(path)
        cols = {k[4:]: z[k] for k in z.files if k.startswith("col:")}
        return json.loads(str(z["meta"])), cols

    monkeypatch.setitem(gio.FORMATS, "npz", gio.Format("npz", (".npz",), write, read))
    back = SimulationResult.read(paper["gvc"].write(tmp_path / "gvc.npz"))
    for field in ARRAYS:
        assert_same_bits(getattr(paper["gvc"], field), getattr(back, field))
    assert back.recorded.keys() == {n for n, r in paper["gvc"].recorded.items() if r.values.ndim <= 2}
    csv_back = SimulationResult.read(paper["classical"].write(tmp_path / "classical.csv"))
    assert_same_bits(csv_back.q, paper["classical"].q)
    meta, cols = gio.read(tmp_path / "classical.csv")
    assert meta == paper["classical"].metadata(task_space=False) and list(cols) == list(
        paper["classical"].columns(False)
    )
    with pytest.raises(ValueError, match=r"no result format for \.h5; give one of .*\.csv"):
        paper["gvc"].write(tmp_path / "gvc.h5")
    with pytest.raises(ValueError, match="unknown result format 'hdf5'"):
        gio.read(tmp_path / "gvc.csv", "hdf5")
