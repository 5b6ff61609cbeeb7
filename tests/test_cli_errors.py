"""Bad options and diverging runs: one line on stderr, exit 2, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pinocchio as pin
import pytest
from _robot_urdfs import two_link, write

from gvc_pin.cli import main
from gvc_pin.controllers import make_controller
from gvc_pin.robot import load_robot
from gvc_pin.scenario import Scenario
from gvc_pin.simulate import SimulationDiverged, simulate

PAPER_ARM = str(Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf")


def one_error_line(capsys, *argv: str) -> str:
    """Run main in-process; argparse errors exit through SystemExit(2)."""
    try:
        code = main([*argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("gvc-sim: warning:")]
    assert len(err) == 1 and err[0].startswith("gvc-sim: error: "), err
    return err[0]


@pytest.mark.parametrize(
    ("option", "value", "expected"),
    [
        ("--kd", "-9", "positive"),
        ("--kd", "0", "positive"),
        ("--lambda", "0,12,12", "positive"),
        ("--kd", "9,9", "2 values for 3 joints"),
        ("--dt", "0", "positive"),
        ("--dt", "-0.005", "positive"),
        ("--dt", "fast", "not a number"),
        ("--kd", "nine", "not a number"),
        ("--duration", "nan", "positive"),
        ("--duration", "0", "positive"),
        ("--duration", "-3", "positive"),
        ("--start", "1,2", "2 values for the 3 joint coordinates"),
        ("--goal", "1,2,3,4", "4 values for the 3 joint coordinates"),
        ("--start", "1,x,3", "not a number"),
    ],
)
def test_bad_option(capsys, tmp_path, option, value, expected):
    line = one_error_line(capsys, PAPER_ARM, f"{option}={value}", "--out", str(tmp_path))
    assert expected in line and option in line


def test_unknown_lock_joint_names_the_joints(capsys, tmp_path):
    line = one_error_line(capsys, PAPER_ARM, "--lock", "joint4", "--out", str(tmp_path))
    assert "joint4" in line and "joint1, joint2, joint3" in line


def test_lock_every_joint(capsys, tmp_path):
    line = one_error_line(capsys, PAPER_ARM, "--lock", "joint1,joint2,joint3", "--out", str(tmp_path))
    assert "every joint" in line


def test_scenario_file_errors(capsys, tmp_path):
    bad_key = tmp_path / "bad_key.toml"
    bad_key.write_text("kdd = 3\n")
    assert "did you mean kd" in one_error_line(capsys, PAPER_ARM, "--scenario", str(bad_key))
    bad_value = tmp_path / "bad_value.toml"
    bad_value.write_text("dt = -1\n")
    assert "dt" in one_error_line(capsys, PAPER_ARM, "--scenario", str(bad_value))
    not_toml = tmp_path / "not.toml"
    not_toml.write_text("kd = = 3\n")
    assert "not valid TOML" in one_error_line(capsys, PAPER_ARM, "--scenario", str(not_toml))
    assert "no such file" in one_error_line(capsys, PAPER_ARM, "--scenario", str(tmp_path / "missing.toml"))


def test_divergence_names_time_and_joint(capsys, tmp_path):
    # K_D = 1e5 with the paper's 5 ms step: h K_D / λ_min(M) is far outside RK4's stability interval
    line = one_error_line(capsys, PAPER_ARM, "--kd", "1e5", "--dt", "0.005", "--out", str(tmp_path))
    assert "diverged at t = " in line and "joint 'joint" in line


def run_cli(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from gvc_pin.cli import main; sys.exit(main())", *argv],
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("case", ["missing", "malformed", "bad-option", "singular", "diverging"])
def test_subprocess_exit_2_one_line_no_traceback(tmp_path, case):
    if case == "missing":
        argv = [str(tmp_path / "nope.urdf")]
    elif case == "malformed":
        argv = [str(write(tmp_path, "<robot name='x'><link name='a'>"))]
    elif case == "bad-option":
        argv = [PAPER_ARM, "--dt", "0"]
    elif case == "singular":
        argv = [str(write(tmp_path, two_link(mass2=None)))]
    else:
        argv = [PAPER_ARM, "--kd", "1e5", "--dt", "0.005", "--duration", "0.5"]
    proc = run_cli(*argv, "--out", str(tmp_path / "out"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if not line.startswith("gvc-sim: warning:")]
    assert len(lines) == 1 and lines[0].startswith("gvc-sim: error: ")
    assert "wrote" not in proc.stdout and not (tmp_path / "out").exists()  # at most the run's header


def test_mass_matrix_losing_positive_definiteness_names_the_joint(tmp_path):
    # the validated arm, then its last link's inertia removed behind the validation's back
    robot = load_robot(write(tmp_path, two_link()))
    model = pin.Model(robot.model)
    model.inertias[2] = pin.Inertia.Zero()
    sc = Scenario(start=(0.0, 0.0), goal=(0.5, 0.5), duration=0.1)
    with pytest.raises(SimulationDiverged) as info:
        simulate(model, make_controller("gvc", model, sc.trajectory()), *sc.initial_state(model), sc.duration, sc.dt)
    assert info.value.joint == "j2" and info.value.t == 0.0
    assert "not positive definite" in str(info.value)


@pytest.fixture
def paper_summary(tmp_path):
    out = tmp_path / "paper"
    assert main([PAPER_ARM, "--duration", "0.1", "--out", str(out), "--no-plots", "-q"]) == 0
    return out / "summary.json"


def test_from_a_run_of_another_robot_is_one_line_even_with_bench(paper_summary, capsys):
    assert "leave out ROBOT" in one_error_line(capsys, "ur5", "--from", str(paper_summary), "--bench")


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (lambda d: d["scenario"].update(dt="abc"), "bad scenario"),
        (lambda d: d["scenario"].update(start="abc"), "start must be a list of numbers"),
        (lambda d: d.update(lock="joint1"), "'lock' must be a list of joint names"),
    ],
)
def test_a_tampered_summary_is_one_line(paper_summary, capsys, change, expected):
    import json

    doc = json.loads(paper_summary.read_text())
    change(doc)
    paper_summary.write_text(json.dumps(doc))
    assert expected in one_error_line(capsys, "--from", str(paper_summary))


def test_new_gains_under_from_get_a_stable_step(paper_summary, tmp_path, capsys):
    """The recorded h = 5 ms diverges with K_D = 3000; without --dt, --from shrinks the step as a
    plain run does, and the run completes."""
    import json

    assert "diverged" in one_error_line(capsys, "--from", str(paper_summary), "--kd", "3000", "--dt", "0.005")
    runs = {}
    for name, argv in (("from", ["--from", str(paper_summary)]), ("plain", [PAPER_ARM])):
        out = tmp_path / name
        assert main([*argv, "--kd", "3000", "--duration", "0.02", "--out", str(out), "-q", "--no-plots"]) == 0
        runs[name] = json.loads((out / "summary.json").read_text())["scenario"]["dt"]
    assert runs["from"] == runs["plain"] < 0.005


def test_lock_names_movable_joints_only_and_repeats_are_harmless(capsys, tmp_path):
    import json

    assert "no such joint" in one_error_line(capsys, PAPER_ARM, "--lock", "universe")
    out = tmp_path / "locked"
    assert (
        main([PAPER_ARM, "--lock", "joint1,joint1", "--duration", "0.05", "--no-plots", "-q", "--out", str(out)]) == 0
    )
    doc = json.loads((out / "summary.json").read_text())
    assert doc["lock"] == ["joint1"] and doc["joints"] == ["joint2", "joint3"]


def test_quiet_in_a_scenario_file(tmp_path, capsys):
    toml = tmp_path / "run.toml"
    toml.write_text(f'robot = "{PAPER_ARM}"\nquiet = true\nduration = 0.05\nno_plots = true\n')
    assert main(["--scenario", str(toml), "--out", str(tmp_path / "o")]) == 0
    assert capsys.readouterr().out == ""


def test_integer_offset_is_written(tmp_path):
    from gvc_pin.results import write_results
    from gvc_pin.scenario import paper_scenario, run

    robot = load_robot(PAPER_ARM)
    sc = paper_scenario().with_(offset=0, duration=0.05)
    from gvc_pin.results import read_summary

    write_results(tmp_path, robot, sc, run(robot, sc), {})
    assert read_summary(tmp_path / "summary.json").scenario == sc
