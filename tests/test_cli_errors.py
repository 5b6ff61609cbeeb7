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
    line = one_error_line(capsys, PAPER_ARM, "--scenario", str(bad_value))
    assert line.endswith(f"--scenario {bad_value}: dt: '-1' must be a positive number"), line
    command = tmp_path / "command.toml"
    command.write_text("list_controllers = true\n")  # a command, not an option of a run: refused, not ignored
    assert "unknown option 'list_controllers'" in one_error_line(capsys, PAPER_ARM, "--scenario", str(command))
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
        simulate(
            model, make_controller("gvc", model, sc.make_trajectory()), *sc.initial_state(model), sc.duration, sc.dt
        )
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


# --- summary.json: types and shapes ------------------------------------------------------------


def _set(path: str, value):
    """A change to a summary document: set the value at a dotted key path."""

    def change(doc):
        *parents, last = path.split(".")
        target = doc
        for key in parents:
            target = target[key]
        target[last] = value

    return change


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        (_set("scenario.start", [True, 0.0, 0.0]), "start must be a list of numbers"),
        (_set("scenario.start", ["1", 0.0, 0.0]), "start must be a list of numbers"),
        (_set("scenario.goal", []), "goal must be a list of numbers"),
        (_set("scenario.goal", [0.0, 0.0]), "start has 3 coordinates and goal 2"),
        (_set("scenario.goal", [0.0, float("nan"), 0.0]), "goal must be a list of numbers"),
        (_set("scenario.kd", True), "kd must be a number or a list"),
        (_set("scenario.kd", "9"), "kd must be a number or a list"),
        (_set("scenario.lam", [12.0, None, 12.0]), "lam must be a number or a non-empty list"),
        (
            lambda d: (_set("scenario.kd", [9.0, 9.0])(d), _set("scenario.lam", [12.0] * 3)(d)),
            "lists of different lengths (kd 2, lam 3)",
        ),
        (_set("scenario.offset", [0.1] * 5), "5 values per joint for 3 coordinates"),
        (_set("scenario.dt", True), "dt must be a positive number"),
        (_set("scenario.dt", -0.005), "dt must be a positive number"),
        (_set("scenario.duration", "3"), "duration must be a positive number"),
        (_set("scenario.t_f", None), "t_f must be a positive number"),
        (_set("scenario.sampled", "yes"), "sampled must be true or false"),
        (_set("scenario.ordering", 3), "ordering must be one of loduha-ravani"),
        (_set("scenario.ordering", "random"), "ordering must be one of"),
        (_set("robot", 5), "lacks 'robot' or 'scenario'"),
        (_set("robot", ""), "'robot' is empty"),
        (_set("robot", "arm\x00.urdf"), "'robot' holds a NUL character"),
        (_set("robot_resolved", "/a\x00b"), "'robot_resolved' holds a NUL character"),
        (_set("robot_sha256", 12), "'robot_sha256' must be a string"),
        (_set("robot_resolved", ["a"]), "'robot_resolved' must be a string"),
        (_set("lock", [1]), "'lock' must be a list of joint names"),
        (_set("controllers", "gvc"), "'controllers' must be a list of controller names"),
        (_set("controllers", [{"a": 1}]), "'controllers' must be a list of controller names"),
        (_set("versions", ["pin"]), "'versions' must be a table"),
        (_set("versions", {"pin": 3}), "'versions' must be a table"),
        (_set("format", 99), "'format' is 99; this gvc-sim reads summary.json formats 1 to 2"),
        (_set("format", "1"), "'format' is '1'"),
        (_set("format", True), "'format' is True"),
    ],
)
def test_summary_fields_are_type_and_shape_checked(paper_summary, capsys, change, expected):
    import json

    doc = json.loads(paper_summary.read_text())
    change(doc)
    paper_summary.write_text(json.dumps(doc))
    line = one_error_line(capsys, "--from", str(paper_summary), "--out", str(paper_summary.parent / "again"))
    assert line.startswith(f"gvc-sim: error: {paper_summary}: ") and expected in line, line


@pytest.mark.parametrize("text", ["[" * 100000 + "]" * 100000, '{"a":' * 50000 + "1" + "}" * 50000])
def test_a_deeply_nested_summary_is_one_line(tmp_path, capsys, text):
    path = tmp_path / "summary.json"
    path.write_text(text)
    line = one_error_line(capsys, "--from", str(path))
    assert line.startswith(f"gvc-sim: error: {path}: ") and "nested too deep" in line


@pytest.mark.parametrize(
    "text", ["kd = " + "[" * 100000 + "]" * 100000 + "\n", "a = " + "{b = " * 30000 + "1" + "}" * 30000 + "\n"]
)
def test_a_deeply_nested_scenario_file_is_one_line(tmp_path, capsys, text):
    path = tmp_path / "deep.toml"
    path.write_text(text)
    line = one_error_line(capsys, PAPER_ARM, "--scenario", str(path))
    assert line.startswith(f"gvc-sim: error: --scenario {path}: ")


@pytest.mark.parametrize("option", ["--scenario", "--from"])
def test_a_device_or_fifo_as_a_file_option_is_refused_without_reading(tmp_path, capsys, option):
    import os

    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for path in ("/dev/zero", str(fifo)):
        line = one_error_line(capsys, PAPER_ARM, option, path)
        assert f"{path}: is not a regular file" in line


# --- Pinocchio's own output never reaches the user -----------------------------------------------


def test_pinocchio_parser_lines_go_into_the_one_error(tmp_path, capfd):
    """Past the validation, urdfdom prints 'Error: ...' lines to fd 2 itself; they are captured and
    the first one is the reason in the error."""
    from gvc_pin.robot import RobotError, _load_file

    text = two_link().replace('<limit lower="-3" upper="3" effort="100" velocity="10"/>', "", 1)
    path = write(tmp_path, text)
    with pytest.raises(RobotError) as info:
        _load_file(path)  # Pinocchio alone (validate_urdf would refuse it first)
    assert "Joint [j1] is of type REVOLUTE but it does not specify limits" in str(info.value)
    assert capfd.readouterr() == ("", "")


@pytest.mark.parametrize("case", ["srdf", "start-outside", "flat-limits"])
def test_subprocess_warnings_only_gvc_sim_lines(tmp_path, case):
    path = write(tmp_path, two_link())
    argv = [str(path)]
    if case == "srdf":
        (tmp_path / "arm.srdf").write_text(
            '<robot name="a"><group_state name="h" group="g"><joint name="j1" value="abc"/></group_state></robot>'
        )
    elif case == "start-outside":
        argv += ["--start", "3.5,0"]
    else:
        path.write_text(two_link().replace('lower="-3" upper="3"', 'lower="0" upper="0"', 1))
    proc = run_cli(*argv, "--duration", "0.05", "--no-plots", "-q", "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert lines and all(line.startswith("gvc-sim: warning: ") for line in lines), lines
    assert proc.stdout == ""


@pytest.mark.parametrize("command", ["gvc-study", "gvc-tune"])
def test_a_fifo_as_a_study_or_tuning_file_is_refused_without_reading(tmp_path, capsys, command):
    """As gvc-sim's --scenario: the file is looked at before it is opened (reading a FIFO waits forever)."""
    import os

    from gvc_pin.study.cli import main as gvc_study
    from gvc_pin.tune.cli import main as gvc_tune

    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    main = gvc_study if command == "gvc-study" else gvc_tune
    try:
        code = main([str(fifo), "--out", str(tmp_path / "out")])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"{fifo}: is not a regular file" in line, line
