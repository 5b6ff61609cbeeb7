"""Nothing lost, bounded work, options that do what they say (issue: reliability)."""

from __future__ import annotations

import dataclasses
import errno
import json
from pathlib import Path

import numpy as np
import pytest

import gvc_pin
from gvc_pin.cli import main
from gvc_pin.results import load_results

from conftest import YASUKAWA as _YASUKAWA

YASUKAWA = str(_YASUKAWA)
SHORT = ["--duration", "0.2"]


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


def error_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if not ln.startswith("gvc-sim: warning:")]
    assert len(err) == 1 and err[0].startswith("gvc-sim: error: "), err
    return err[0]


@pytest.fixture(scope="module")
def _earlier_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("earlier") / "out"
    assert main([YASUKAWA, *SHORT, "--out", str(out), "-q"]) == 0
    return out


@pytest.fixture
def earlier_run(_earlier_run, tmp_path):
    """A directory of an earlier gvc-sim run (with its figures), this test's own copy."""
    import shutil

    return Path(shutil.copytree(_earlier_run, tmp_path / "out"))


def test_a_figure_that_cannot_be_drawn_leaves_the_earlier_run_untouched(earlier_run, monkeypatch, capsys):
    before = snapshot(earlier_run)
    import gvc_pin.plots

    def broken(results, out_dir, *args, **kwargs):
        (Path(out_dir) / "figure2.png").write_bytes(b"half a figure")
        raise RuntimeError("the renderer ran out of memory")

    monkeypatch.setattr(gvc_pin.plots, "save_figures", broken)
    assert main([YASUKAWA, *SHORT, "--kd", "5", "--out", str(earlier_run), "-q"]) == 2
    assert "renderer ran out of memory" in error_line(capsys)
    assert snapshot(earlier_run) == before
    assert not any(p.name.startswith(".gvc-sim") for p in earlier_run.iterdir())  # no staging left behind


def test_a_full_disk_leaves_the_earlier_run_untouched(earlier_run, monkeypatch, capsys):
    before = snapshot(earlier_run)

    def full(path, meta, cols):
        Path(path).write_text("t,q_1\n0.0,")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setitem(gvc_pin.io.FORMATS, "csv", dataclasses.replace(gvc_pin.io.FORMATS["csv"], write=full))
    assert main([YASUKAWA, *SHORT, "--kd", "5", "--out", str(earlier_run), "-q"]) == 2
    assert "No space left on device" in error_line(capsys)
    assert snapshot(earlier_run) == before


def test_a_diverging_run_leaves_the_earlier_run_untouched(earlier_run, capsys):
    before = snapshot(earlier_run)
    assert main([YASUKAWA, "--kd", "1e5", "--dt", "0.005", "--duration", "0.5", "--out", str(earlier_run), "-q"]) == 2
    assert "diverged" in error_line(capsys)
    assert snapshot(earlier_run) == before


def test_no_files_of_an_earlier_run_stay_beside_a_new_one(earlier_run):
    assert {"figure2.png", "classical.csv", "gvc.csv"} <= set(snapshot(earlier_run))
    (earlier_run / "notes.txt").write_text("mine")  # not gvc-sim's: kept
    assert main([YASUKAWA, *SHORT, "--controller", "gvc", "--no-plots", "--out", str(earlier_run), "-q"]) == 0
    assert set(snapshot(earlier_run)) == {"gvc.csv", "summary.json", "notes.txt"}
    assert json.loads((earlier_run / "summary.json").read_text())["files"] == ["gvc.csv", "summary.json"]


def test_jain_rodriguez_ordering_reaches_the_files(tmp_path):
    """The mirror ordering has u_1 = θ̇_1 (N_N = M_NN); the paper's has u_N = θ̇_N."""
    lr, jr = tmp_path / "lr", tmp_path / "jr"
    assert main([YASUKAWA, *SHORT, "--controller", "gvc", "--no-plots", "--out", str(lr), "-q"]) == 0
    argv = [YASUKAWA, *SHORT, "--controller", "gvc", "--ordering", "jain-rodriguez", "--no-plots", "-q"]
    assert main([*argv, "--out", str(jr)]) == 0
    a, b = load_results(lr)["gvc"], load_results(jr)["gvc"]
    np.testing.assert_array_equal(a.u[:, 2], a.v[:, 2])
    np.testing.assert_array_equal(b.u[:, 0], b.v[:, 0])
    assert np.abs(a.u[:, 0] - a.v[:, 0]).max() > 1e-6 and np.abs(b.u[:, 2] - b.v[:, 2]).max() > 1e-3
    assert json.loads((jr / "summary.json").read_text())["scenario"]["ordering"] == "jain-rodriguez"


def test_load_results_restores_a_sampled_run_step_and_mode(tmp_path):
    out = tmp_path / "s"
    assert main([YASUKAWA, *SHORT, "--sampled", "--dt", "0.01", "--no-plots", "--out", str(out), "-q"]) == 0
    for r in load_results(out).values():
        assert r.sampled is True and r.dt == 0.01
        np.testing.assert_allclose(np.diff(r.t), 0.01)


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--dt", "0.5", "--duration", "0.2"], ["--dt", "--duration"]),
        (["--dt", "1e-12"], ["--max-steps", "--dt", "--duration"]),
        (["--duration", "1e9"], ["--max-steps", "--duration"]),
        (["--duration", "1", "--max-steps", "100"], ["--max-steps = 100", "200 RK4 steps"]),
        (["--control-rate", "33"], ["--control-rate 33", "whole number of RK4 steps"]),
        (["--noise", "0.01,0.1"], ["--noise", "control rate"]),
        (["--record-every", "2", "--record-dt", "0.01"], ["--record-every", "--record-dt"]),
        (["--payload", "5@no_such_frame"], ["no_such_frame", "tool"]),
        (["--torque-limit", "1,2"], ["--torque-limit", "2 values for 3 joints"]),
        (["--gamma", "-1"], ["--gamma", ">= 0"]),
        (["--model-error", "150"], ["--model-error", "[0, 100)"]),
        (["--friction", "1,2,3"], ["--friction", "one or two"]),
        (["--out", ""], ["--out"]),
    ],
)
def test_bad_run_settings_are_one_line_naming_the_option(argv, fragments, tmp_path, capsys):
    try:
        code = main([YASUKAWA, *argv, "--out", str(tmp_path / "o"), "-q"] if "--out" not in argv else [YASUKAWA, *argv])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    line = error_line(capsys)
    for fragment in fragments:
        assert fragment in line, line
    assert not (tmp_path / "o").exists()


def test_an_automatic_step_shrunk_by_the_gains_names_the_joint(tmp_path, capsys):
    assert main(["ur5", "--kd", "1e300", "--out", str(tmp_path / "o"), "-q"]) == 2
    line = error_line(capsys)
    assert "--max-steps" in line and "forced by joint 'wrist_3_joint'" in line


def test_a_step_beyond_the_stability_limit_is_warned_with_the_limit_and_its_cause(tmp_path, capsys):
    """UR5: K_D / λ_min(M) = 9 / 0.0158 = 569 1/s, so RK4 is stable below 2.785 / 569 = 4.9 ms; the
    automatic step (2.5 ms) keeps h · rate <= 2, and a --dt between the two is not warned."""
    for dt, warned in (("0.004", False), ("0.006", True)):
        assert main(["ur5", "--dt", dt, "--duration", "0.02", "--no-plots", "--out", str(tmp_path), "-q"]) == 0
        warnings = [ln for ln in capsys.readouterr().err.splitlines() if "stability limit" in ln]
        assert len(warnings) == warned
    assert "below 0.0049 s" in warnings[0] and "K_D / λ_min(M)" in warnings[0] and "'wrist_3_joint'" in warnings[0]


def test_library_errors_name_the_parameter(yasukawa):
    controller = gvc_pin.make_controller("classical", yasukawa.model, gvc_pin.paper_scenario().make_trajectory())
    q0 = np.zeros(3)
    for kwargs, name in (({"dt": -1.0}, "dt"), ({"duration": 0.0}, "duration"), ({"max_steps": 5}, "max_steps")):
        with pytest.raises(ValueError, match=rf"\b{name}\b"):
            gvc_pin.simulate(yasukawa.model, controller, q0, **kwargs)
    with pytest.raises(ValueError, match=r"\bkd\b"):
        gvc_pin.make_controller("gvc", yasukawa.model, gvc_pin.paper_scenario().make_trajectory(), kd=[1.0, 2.0])


def test_from_repeats_a_noisy_run_byte_for_byte_and_a_seed_changes_it(tmp_path):
    argv = [YASUKAWA, *SHORT, "--noise", "0.001,0.01", "--control-rate", "200", "--seed", "7", "--no-plots", "-q"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert main(["--from", str(tmp_path / "a" / "summary.json"), "--out", str(tmp_path / "b"), "--no-plots", "-q"]) == 0
    assert main([*argv, "--seed", "8", "--out", str(tmp_path / "c")]) == 0
    for name in ("classical.csv", "gvc.csv"):
        a, b, c = ((tmp_path / d / name).read_bytes() for d in "abc")
        assert a == b and a != c


def test_a_scenario_file_takes_every_condition(tmp_path):
    toml = tmp_path / "conditions.toml"
    toml.write_text(
        'controller = "classical,adaptive"\nduration = 0.2\npayload = "5@tool"\nmodel-error = 10\nseed = 3\n'
        "friction = [0.1, 0.2]\ntorque-limit = [300, 300, 300]\nnoise = [0.0001, 0.001]\ncontrol-rate = 200\n"
        "gamma = 0.5\nrecord-every = 2\n"
    )
    assert main([YASUKAWA, "--scenario", str(toml), "--no-plots", "--out", str(tmp_path / "o"), "-q"]) == 0
    doc = json.loads((tmp_path / "o" / "summary.json").read_text())
    sc = doc["scenario"]
    assert (sc["payload"], sc["payload_frame"], sc["model_error"], sc["seed"]) == (5.0, "tool", 10.0, 3)
    assert sc["friction"] == [0.1, 0.2] and sc["torque_limit"] == [300.0] * 3 and sc["noise"] == [0.0001, 0.001]
    assert (sc["control_rate"], sc["gamma"], sc["record_every"]) == (200.0, 0.5, 2)
    assert doc["controllers"] == ["classical", "adaptive"]
    for word in ("payload 5 kg at tool", "model error ±10 %", "|τ| ≤ (300, 300, 300) N m", "control at 200 Hz"):
        assert word in doc["conditions"]
    r = load_results(tmp_path / "o")["classical"]
    assert np.abs(r.tau).max() <= 300.0 and r.limited
    np.testing.assert_allclose(np.diff(r.t), 0.01)  # every 2nd step of 0.005 s


def test_a_recorded_start_outside_the_limits_is_warned(tmp_path, capsys):
    out = tmp_path / "ur5"
    assert main(["ur5", "--duration", "0.01", "--no-plots", "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    doc["scenario"]["start"][0] = 7.0  # beyond shoulder_pan_joint's ±2π
    (out / "summary.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["--from", str(out / "summary.json"), "--no-plots", "--out", str(tmp_path / "again"), "-q"]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "recorded start" in ln]
    assert len(warned) == 1 and "shoulder_pan_joint" in warned[0] and "'shoulder_pan_joint' = 7 rad" in warned[0]
    doc["scenario"]["start"][0] = 1e6  # absurd: refused
    (out / "summary.json").write_text(json.dumps(doc))
    assert main(["--from", str(out / "summary.json"), "--no-plots", "--out", str(tmp_path / "third"), "-q"]) == 2
    assert "recorded start" in error_line(capsys)


def test_the_users_own_files_in_out_are_never_removed(tmp_path):
    """Only what an earlier gvc-sim run wrote (its summary.json says which) makes way for a new run."""
    out = tmp_path / "mine"
    out.mkdir()
    for name in ("my_data.csv", "comparison.txt", "figure2.png"):
        (out / name).write_text("the user's")
    assert main([YASUKAWA, *SHORT, "--controller", "gvc", "--no-plots", "--out", str(out), "-q"]) == 0
    assert {"my_data.csv", "comparison.txt", "figure2.png", "gvc.csv", "summary.json"} == set(snapshot(out))
    assert (out / "figure2.png").read_text() == "the user's"
    assert main([YASUKAWA, *SHORT, "--controller", "classical", "--no-plots", "--out", str(out), "-q"]) == 0
    assert {"my_data.csv", "comparison.txt", "figure2.png", "classical.csv", "summary.json"} == set(snapshot(out))


def test_from_keeps_the_recorded_step_and_finds_a_relative_plant(tmp_path, monkeypatch, capsys):
    """A repeat with fewer controllers does not lengthen the recorded (stability-shortened) step; a
    --plant given relative to where the run was made is found from anywhere; a bad offset in a
    summary is one line naming the field."""
    import shutil

    from gvc_pin.robot import PAPER_ARM_URDF

    work = tmp_path / "work"
    work.mkdir()
    shutil.copy(PAPER_ARM_URDF, work / "plant.urdf")
    monkeypatch.chdir(work)
    argv = ["panda", "--controller", "classical,computed-torque", "--duration", "0.05", "--no-plots", "-q"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    dt = json.loads((tmp_path / "a" / "summary.json").read_text())["scenario"]["dt"]
    assert dt < 0.005
    summary = str(tmp_path / "a" / "summary.json")
    assert (
        main(["--from", summary, "--controller", "computed-torque", "--no-plots", "--out", str(tmp_path / "b"), "-q"])
        == 0
    )
    assert (tmp_path / "b" / "computed-torque.csv").read_bytes() == (
        tmp_path / "a" / "computed-torque.csv"
    ).read_bytes()
    assert main([YASUKAWA, "--plant", "plant.urdf", *SHORT, "--no-plots", "--out", str(tmp_path / "c"), "-q"]) == 0
    monkeypatch.chdir(tmp_path)
    assert main(["--from", str(tmp_path / "c" / "summary.json"), "--out", str(tmp_path / "d"), "--no-plots", "-q"]) == 0
    assert (tmp_path / "d" / "gvc.csv").read_bytes() == (tmp_path / "c" / "gvc.csv").read_bytes()
    doc = json.loads((tmp_path / "c" / "summary.json").read_text())
    doc["scenario"]["offset"] = [0.1, 0.2]
    (tmp_path / "c" / "summary.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["--from", str(tmp_path / "c" / "summary.json"), "--out", str(tmp_path / "e"), "-q"]) == 2
    assert "offset has 2 values for 3 joints" in error_line(capsys)


# --- single-run readings that were silent (issue 18, point 8) ----------------------------------


@pytest.mark.parametrize(
    ("argv", "fragments"),
    [
        (["--noise", "0.01"], ["--noise", "1 value", "SIGMA_Q,SIGMA_V"]),
        (["--noise", "0.01,0.1,0.2"], ["--noise", "3 values", "SIGMA_Q,SIGMA_V"]),
        (["--controller", "gvc,classical,gvc"], ["'gvc' is named 2 times"]),
        (["--controller", "all,gvc"], ["'all' with gvc", "all alone"]),
        (["--controller", "classical,all"], ["'all' with classical"]),
    ],
)
def test_ambiguous_options_are_refused_in_one_line(argv, fragments, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main([YASUKAWA, *argv, "--out", str(tmp_path / "o"), "-q"])
    assert info.value.code == 2
    line = error_line(capsys)
    assert all(f in line for f in fragments), line
    assert not (tmp_path / "o").exists()


def test_gamma_without_an_adaptive_law_is_warned_and_with_one_is_not(tmp_path, capsys):
    assert main([YASUKAWA, *SHORT, "--gamma", "0.1", "--no-plots", "--out", str(tmp_path / "a"), "-q"]) == 0
    warned = [ln for ln in capsys.readouterr().err.splitlines() if "--gamma" in ln]
    assert len(warned) == 1 and warned[0].startswith("gvc-sim: warning: ") and "no effect" in warned[0]
    argv = [YASUKAWA, *SHORT, "--gamma", "0.002", "--controller", "gvc,adaptive", "--no-plots", "-q"]
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    assert not [ln for ln in capsys.readouterr().err.splitlines() if "--gamma" in ln]


def _plant_urdf(tmp_path: Path, old: str, new: str) -> Path:
    from gvc_pin.robot import PAPER_ARM_URDF

    text = Path(PAPER_ARM_URDF).read_text()
    assert old in text
    path = tmp_path / "plant.urdf"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(
    ("old", "new", "words"),
    [
        ('type="revolute"', 'type="prismatic"', ["'joint1'", "JointModelPZ", "JointModelRZ"]),
        ('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', ["'joint1'", "JointModelRX", "JointModelRZ"]),
    ],
)
def test_a_plant_with_other_joint_types_is_refused(tmp_path, capsys, old, new, words):
    plant = _plant_urdf(tmp_path, old, new)
    assert main([YASUKAWA, *SHORT, "--plant", str(plant), "--out", str(tmp_path / "o"), "-q"]) == 2
    line = error_line(capsys)
    assert "--plant" in line or "plant" in line
    assert all(w in line for w in words), line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("field", "option"), [("kd", "--kd"), ("lam", "--lambda"), ("torque_limit", None), ("offset", None)]
)
def test_a_wrong_length_field_of_a_summary_is_named(tmp_path, capsys, field, option):
    out = tmp_path / "a"
    assert main([YASUKAWA, *SHORT, "--controller", "gvc", "--no-plots", "--out", str(out), "-q"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    doc["scenario"][field] = [10.0, 20.0]
    (out / "summary.json").write_text(json.dumps(doc))
    capsys.readouterr()
    assert main(["--from", str(out / "summary.json"), "--out", str(tmp_path / "b"), "-q"]) == 2
    line = error_line(capsys)
    assert f"summary.json: scenario.{field} has 2 values for 3 joints" in line, line
    if option is not None:  # overriding it on the command line is the other fix
        assert option in line
        argv = ["--from", str(out / "summary.json"), option, "5", "--no-plots", "--out", str(tmp_path / "c"), "-q"]
        assert main(argv) == 0


@pytest.mark.parametrize("value", ["NaN", "-nan", "inf", "-Infinity"])
def test_an_srdf_reference_configuration_that_is_not_finite_is_warned(tmp_path, value):
    import pinocchio as pin
    from _robot_urdfs import two_link, write

    from gvc_pin import load_robot

    path = write(tmp_path, two_link())
    srdf = (
        '<?xml version="1.0"?>\n<robot name="test_arm"><group name="arm"/><group_state name="home" group="arm">'
        f'<joint name="j1" value="0.4"/><joint name="j2" value="{value}"/></group_state></robot>\n'
    )
    write(tmp_path, srdf, "arm.srdf")
    r = load_robot(path)
    np.testing.assert_array_equal(r.q_reference, pin.neutral(r.model))
    assert np.all(np.isfinite(r.q_reference))
    assert any("'j2'" in w and "not a finite number" in w for w in r.warnings)


@pytest.mark.parametrize(
    ("settings", "words"),
    [
        ({"Kd": 50}, ["'Kd'", "did you mean kd"]),
        ({"lamda": 5}, ["'lamda'", "lam"]),
        ({"gama": 0.1}, ["'gama'", "gamma"]),
        ({"ordering": "loduha-ravani", "zzz": 1}, ["'zzz'"]),
    ],
)
def test_make_controller_refuses_an_unknown_setting_naming_the_close_ones(yasukawa, settings, words):
    trajectory = gvc_pin.paper_scenario().make_trajectory()
    with pytest.raises(ValueError) as info:
        gvc_pin.make_controller("gvc", yasukawa.model, trajectory, **settings)
    assert all(w in str(info.value) for w in words), str(info.value)
    # a setting another controller takes (gamma of the adaptive laws) is no error: one run's settings build all
    assert gvc_pin.make_controller("gvc", yasukawa.model, trajectory, kd=50, gamma=0.1).K_D[0] == 50


def test_scenario_fields_are_checked_by_name(yasukawa):
    scenario = gvc_pin.paper_scenario()
    with pytest.raises(ValueError, match=r"'kd_'.*did you mean kd"):
        scenario.with_(kd_=3)
    with pytest.raises(ValueError, match=r"'durration'.*duration"):
        gvc_pin.Scenario.from_dict({**scenario.as_dict(), "durration": 2})
