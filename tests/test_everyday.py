"""The second day: long runs, repeatable numbers on any machine, the API's small promises."""

from __future__ import annotations

import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

import gvc_pin
from gvc_pin.cli import main
from gvc_pin.results import load_results
from gvc_pin.robot import ValidationWarning

from conftest import YASUKAWA as _YASUKAWA

YASUKAWA = str(_YASUKAWA)


def test_validation_warnings_go_through_python_warnings():
    with pytest.warns(ValidationWarning, match="link1.*triangle inequality"):
        robot = gvc_pin.load_robot(YASUKAWA)
    assert any("link1" in w for w in robot.warnings)  # and stay on the robot


def test_import_gvc_pin_gives_the_modules_a_user_asks_for():
    code = "import sys, gvc_pin; gvc_pin.results, gvc_pin.load_results; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"  # plots are imported on first use only
    assert gvc_pin.plots.figures is not None and gvc_pin.results.load_results is gvc_pin.load_results


def test_result_arrays_are_read_only(yasukawa):
    r = gvc_pin.run(yasukawa, gvc_pin.paper_scenario().with_(duration=0.05), ("gvc",))["gvc"]
    for arr in (r.t, r.q, r.tau, r.e_norm, r.u, r.N):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0


def test_the_paper_arm_is_in_the_package_by_name(tmp_path):
    assert gvc_pin.load_robot("yasukawa").nv == 3
    out = tmp_path / "o"
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)  # nowhere near the repository's robots/
        assert main(["yasukawa", "--duration", "0.1", "--no-plots", "--out", str(out), "-q"]) == 0
    finally:
        os.chdir(cwd)
    r = load_results(out)["classical"]
    np.testing.assert_allclose(r.q[0], np.array([np.pi / 3, np.pi, -np.pi / 2]) + 0.2)  # the paper's start


def test_a_long_run_records_about_every_five_milliseconds(tmp_path, capsys):
    """A small RK4 step (here 1e-4 s) is not what is written: rows every 5 ms, the last one kept."""
    argv = [YASUKAWA, "--dt", "0.0001", "--duration", "0.2", "--no-plots", "--out", str(tmp_path / "a")]
    assert main(argv) == 0
    header = capsys.readouterr().out.split("\n\n")[0]
    assert "2000 steps of 0.0001 s" in header and "recording every 50th step" in header
    r = load_results(tmp_path / "a")["gvc"]
    assert len(r.t) == 41 and r.record_every == 50 and r.dt == 0.0001
    np.testing.assert_allclose(np.diff(r.t), 0.005, rtol=1e-9)
    assert main([*argv[:-1], str(tmp_path / "b"), "--record-every", "1", "-q"]) == 0
    full = load_results(tmp_path / "b")["gvc"]
    assert len(full.t) == 2001
    np.testing.assert_array_equal(full.q[::50], r.q)  # the same integration, fewer rows
    assert main([*argv[:-1], str(tmp_path / "c"), "--record-dt", "0.02", "-q"]) == 0
    assert len(load_results(tmp_path / "c")["gvc"].t) == 11


@pytest.mark.parametrize("arm", ["yasukawa", "ur5"])
def test_the_numbers_do_not_depend_on_the_thread_count(arm):
    """The batched simulator's Pinocchio calls (rneaInParallel, abaInParallel) on 1 or 2 threads give
    the same bits: each state is computed by one thread whatever the split."""
    from gvc_pin.batch import simulate_batch
    from gvc_pin.plant import nominal
    from gvc_pin.scenario import controllers_of, default_scenario

    robot = gvc_pin.load_robot(arm)
    sc = default_scenario(robot).with_(duration=0.2)
    q0, _ = sc.initial_state(robot.model)
    for name in ("classical", "gvc"):
        runs = [controllers_of(robot.model, sc.with_(kd=3.0 + k), (name,))[name] for k in range(8)]
        out = [
            simulate_batch(nominal(robot.model), runs, np.tile(q0, (8, 1)), None, sc.duration, sc.dt, num_threads=n)
            for n in (1, 2)
        ]
        for a, b in zip(out[0].results, out[1].results, strict=True):
            np.testing.assert_array_equal(a.q, b.q)
            np.testing.assert_array_equal(a.tau, b.tau)


def test_show_without_a_display_says_where_the_figures_are(tmp_path, capsys, monkeypatch):
    for var in ("DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    assert main([YASUKAWA, "--duration", "0.1", "--show", "--out", str(tmp_path), "-q"]) == 0
    err = capsys.readouterr().err
    assert f"--show: no display here; the figures are in {tmp_path}/" in err


def test_a_diverging_run_can_be_handed_back_by_the_api(yasukawa):
    sc = gvc_pin.paper_scenario().with_(duration=0.5, kd=1e5)
    partial = gvc_pin.run(yasukawa, sc, ("classical",), on_divergence="return")["classical"]
    assert not partial.success and partial.status == "diverged" and "diverged at t =" in partial.message
    assert 1 < len(partial.t) < 101 and np.all(np.isfinite(partial.q))
    with pytest.raises(gvc_pin.SimulationDiverged) as info:
        gvc_pin.run(yasukawa, sc, ("classical",))
    np.testing.assert_array_equal(info.value.result.q, partial.q)


def test_a_result_converts_itself_to_pandas(yasukawa):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = gvc_pin.run(yasukawa, gvc_pin.paper_scenario().with_(duration=0.05), ("gvc",))["gvc"]
    df = r.to_pandas()
    assert list(df.index) == list(r.t) and np.array_equal(df["u_1"].to_numpy(), r.u[:, 0])


def test_a_run_estimated_to_take_minutes_says_so_first(tmp_path, capsys, monkeypatch):
    import gvc_pin.cli

    seen = []

    def estimate(robot, scenario, controllers):
        seen.append(len(controllers))
        return 600.0  # as if: ten minutes

    monkeypatch.setattr(gvc_pin.cli, "estimate_seconds", estimate)
    argv = [YASUKAWA, "--controller", "classical", "--dt", "0.00002", "--duration", "1.2", "--no-plots"]
    assert main([*argv, "--record-every", "500", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    header, rest = out.split("this run will take about 10 min", 1)
    assert "60000 steps of 2e-05 s" in header and "‖θ̃‖" in rest  # said before the run's table
    assert seen == [1]


def test_a_continuous_joint_run_reads_back_its_own_errors(tmp_path):
    """θ̃ = θ_d ⊖ θ on a continuous joint is an angle (nv values), not a difference of (cos, sin):
    the file holds it, and load_results gives it back without the model."""
    out = tmp_path / "o"
    assert main(["double_pendulum_continuous", "--duration", "0.05", "--no-plots", "--out", str(out), "-q"]) == 0
    robot = gvc_pin.load_robot("double_pendulum_continuous")
    import pinocchio as pin

    for r in load_results(out).values():
        assert r.e.shape == (len(r.t), robot.nv) and robot.nq > robot.nv
        expected = np.array([pin.difference(robot.model, q, qd) for q, qd in zip(r.q, r.q_des, strict=True)])
        np.testing.assert_allclose(r.e, expected, atol=1e-12)
        np.testing.assert_allclose(r.e_norm, np.linalg.norm(expected, axis=1), atol=1e-12)
