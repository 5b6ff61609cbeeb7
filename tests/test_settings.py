"""The settings schema (gvc_pin.settings): gvc-sim's options are its entries, each face spells a
setting's errors its own way, the batch flag agrees with what the batched engine does, the two
seeds (model error, sensor noise) are independent, and a study can vary every run setting."""

import csv
import json
import re

import numpy as np
import pytest

from gvc_pin.cli import build_parser
from gvc_pin.cli import main as gvc_sim
from gvc_pin.cli import prepare as cli_prepare
from gvc_pin.results import read_summary
from gvc_pin.scenario import Scenario
from gvc_pin.settings import SETTINGS, batch_keys
from gvc_pin.study import parse, run_point
from gvc_pin.study.runner import run_points

from conftest import ROOT, YASUKAWA

REL = 1e-9
"""A batched run against the same run alone differ by some 1e-13 (see tests/test_study.py)."""


def _documented_options() -> set[str]:
    """The long options of the option table in docs/cli.md (the user's reference, written by hand)."""
    rows = [line.split(" | ")[0] for line in (ROOT / "docs" / "cli.md").read_text().splitlines()]
    cells = [row for row in rows if row.startswith("| `")]
    return {o for cell in cells for o in re.findall(r"(--[a-z][\w-]*)", cell)}


def test_every_gvc_sim_option_is_documented_and_every_documented_one_exists():
    import argparse

    shown = {
        o
        for action in build_parser()._actions
        if action.help != argparse.SUPPRESS
        for o in action.option_strings
        if o.startswith("--")
    }
    assert shown - {"--help"} == _documented_options()
    assert {s.key for s in SETTINGS if not s.flags} == {"offset", "payload_frame"}  # file keys alone


def test_settings_roles_and_fields():
    roles = {s.key: s.role for s in SETTINGS}
    for key in ("out", "no-plots", "format", "quiet", "html", "report", "bench", "view", "from", "show"):
        assert roles[key] == "output", key
    for key in ("list-robots", "bench-batch", "bench-scaling", "scenario"):
        assert roles[key] == "command", key
    fields = {s.field for s in SETTINGS if s.field}
    from dataclasses import fields as dataclass_fields

    assert fields == {f.name for f in dataclass_fields(Scenario)}  # every Scenario field is a setting


def _error(capsys, argv):
    try:
        code = gvc_sim([*argv, "--no-plots", "-q"])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    (line,) = [x for x in capsys.readouterr().err.splitlines() if "warning" not in x]
    return line


def test_each_face_spells_the_setting_its_way(tmp_path, capsys):
    assert "argument --dt: '-1' must be a positive number" in _error(capsys, [str(YASUKAWA), "--dt", "-1"])
    toml = tmp_path / "s.toml"
    toml.write_text("dt = -1\n")
    line = _error(capsys, [str(YASUKAWA), "--scenario", str(toml), "--out", str(tmp_path / "o")])
    assert line.endswith(f"--scenario {toml}: dt: '-1' must be a positive number"), line
    (row, *_) = run_point({"robot": str(YASUKAWA), "dt": -1})
    assert row["status"] == "refused" and "'-1' must be a positive number" in row["message"]
    with pytest.raises(ValueError, match=r"^dt must be positive, got -1"):
        Scenario.from_dict({"start": [0.0], "goal": [1.0], "dt": -1})
    with pytest.raises(ValueError, match=r"model_error must be a percentage in \[0, 100\), got 150"):
        Scenario.from_dict({"start": [0.0], "goal": [1.0], "model_error": 150})  # as --model-error 150 is refused
    out = tmp_path / "run"
    assert gvc_sim([str(YASUKAWA), "--duration", "0.1", "--out", str(out), "--no-plots", "-q"]) == 0
    doc = json.loads((out / "summary.json").read_text())
    doc["scenario"]["dt"] = -1
    (out / "summary.json").write_text(json.dumps(doc))
    with pytest.raises(ValueError, match="bad scenario: dt must be a positive number, got -1"):
        read_summary(out)


def test_a_packaged_scenario_file_reads_as_a_scenario_file(tmp_path):
    """gvc_pin/robots/pelican.toml (Scenario field names: lam, t_f, offset) given to --scenario is
    the pelican's own default run."""
    from gvc_pin.robot import PACKAGED

    common = ["--duration", "0.3", "--no-plots", "-q", "--controller", "gvc"]
    assert gvc_sim(["pelican", *common, "--out", str(tmp_path / "a")]) == 0
    packaged = ["--scenario", str(PACKAGED / "pelican.toml")]
    assert gvc_sim(["pelican", *packaged, *common, "--out", str(tmp_path / "b")]) == 0
    assert (tmp_path / "a" / "gvc.csv").read_bytes() == (tmp_path / "b" / "gvc.csv").read_bytes()
    toml = tmp_path / "s.toml"
    toml.write_text(f"robot = '{YASUKAWA}'\nlam = 6.0\nt_f = 0.5\noffset = 0.1\nduration = 0.2\n")
    _, _, scenario, _ = cli_prepare([str(YASUKAWA), "--scenario", str(toml)])
    assert (scenario.lam, scenario.t_f, scenario.offset, scenario.duration) == (6.0, 0.5, 0.1, 0.2)


# --- the batch flag ------------------------------------------------------------------------------

BATCHED = {  # a batch setting and two values of it
    "kd": (9, 27),
    "frame": ("link2", "link3"),
    "noise-seed": (1, 2),
    "model-error-seed": (1, 2),
    "t-f": (0.5, 0.8),
}


@pytest.mark.parametrize("key", list(BATCHED))
def test_runs_differing_in_a_batch_setting_give_batched_the_rows_they_give_alone(key):
    assert key in batch_keys()
    base = {
        "robot": str(YASUKAWA),
        "duration": 0.3,
        "controller": "gvc",
        "model-error": 10,
        "noise": [0.001, 0.01],
        "control-rate": 200,
    }
    points = [{**base, key: value} for value in BATCHED[key]]
    together = run_points(points, batch=[True, True])
    alone = [run_point(p) for p in points]
    for rows, single in zip(together, alone, strict=True):
        assert rows[0]["status"] == single[0]["status"] == "ok"
        for metric in ("e_int", "e2_int", "effort", "e_final"):
            assert rows[0][metric] == pytest.approx(single[0][metric], rel=REL), (key, metric)
    changed = "x_err_rms" if key == "frame" else "e_int"
    assert together[0][0][changed] != together[1][0][changed]  # the setting does change the run


def test_settings_that_change_the_time_grid_are_not_batch_settings():
    for key in ("dt", "duration", "control-rate", "sampled", "record-every", "max-steps", "armature", "robot"):
        assert key not in batch_keys(), key


# --- the two seeds -------------------------------------------------------------------------------


def _csv(path):
    with open(path, newline="") as fh:
        rows = [r for r in csv.reader(fh) if not r[0].startswith("#")]
    return np.array(rows[1:], dtype=float)


def _run(tmp_path, name, *options):
    out = tmp_path / name
    argv = [str(YASUKAWA), "--duration", "0.3", "--controller", "gvc", "--control-rate", "200", *options]
    assert gvc_sim([*argv, "--out", str(out), "--no-plots", "-q"]) == 0
    return _csv(out / "gvc.csv"), out


def test_the_model_error_seed_and_the_noise_seed_are_independent(tmp_path):
    noisy = ("--noise", "0.001,0.01")
    a, _ = _run(tmp_path, "a", *noisy, "--model-error-seed", "1", "--noise-seed", "5")
    b, _ = _run(tmp_path, "b", *noisy, "--model-error-seed", "2", "--noise-seed", "5")
    c, _ = _run(tmp_path, "c", *noisy, "--model-error-seed", "1", "--noise-seed", "6")
    np.testing.assert_array_equal(a, b)  # no model error: its seed changes nothing
    assert not np.array_equal(a, c)  # the noise seed does
    perturbed = ("--model-error", "20")
    d, _ = _run(tmp_path, "d", *perturbed, "--model-error-seed", "1", "--noise-seed", "5")
    e, _ = _run(tmp_path, "e", *perturbed, "--model-error-seed", "1", "--noise-seed", "6")
    f, _ = _run(tmp_path, "f", *perturbed, "--model-error-seed", "2", "--noise-seed", "5")
    np.testing.assert_array_equal(d, e)  # no noise: its seed changes nothing
    assert not np.array_equal(d, f)  # the model-error seed does


def test_two_runs_with_one_plant_seed_have_one_plant_and_their_own_noise(tmp_path):
    from gvc_pin.robot import load_robot

    robot = load_robot(str(YASUKAWA))
    base = Scenario(start=(0.0, 0.0, 0.0), goal=(1.0, 1.0, 1.0), model_error=20.0, noise=(0.001, 0.01))
    base = base.with_(control_rate=200.0)
    one, two = base.with_(model_error_seed=3, noise_seed=1), base.with_(model_error_seed=3, noise_seed=2)
    other = base.with_(model_error_seed=4, noise_seed=1)
    inertia = [np.array([i.inertia for i in s.make_plant(robot).model.inertias]) for s in (one, two, other)]
    np.testing.assert_array_equal(inertia[0], inertia[1])
    assert not np.array_equal(inertia[0], inertia[2])
    seeds = [s.conditions(robot.model).seed for s in (one, two, other)]
    assert seeds == [1, 2, 1]


def test_the_seeds_default_to_seed_and_are_recorded_only_when_given(tmp_path):
    both = ("--model-error", "20", "--noise", "0.001,0.01")
    a, out_a = _run(tmp_path, "a", *both, "--seed", "3")
    b, _ = _run(tmp_path, "b", *both, "--model-error-seed", "3", "--noise-seed", "3")
    np.testing.assert_array_equal(a, b)
    assert "noise_seed" not in json.loads((out_a / "summary.json").read_text())["scenario"]
    c, out_c = _run(tmp_path, "c", *both, "--seed", "3", "--noise-seed", "8")
    recorded = json.loads((out_c / "summary.json").read_text())["scenario"]
    assert recorded["noise_seed"] == 8 and "model_error_seed" not in recorded
    again = tmp_path / "again"
    assert gvc_sim(["--from", str(out_c / "summary.json"), "--out", str(again), "--no-plots", "-q"]) == 0
    np.testing.assert_array_equal(_csv(again / "gvc.csv"), c)


# --- a study varies every run setting ------------------------------------------------------------


def test_a_study_varying_t_f_gives_gvc_sims_rows(tmp_path):
    study = parse({"base": {"robot": str(YASUKAWA), "duration": 1.0, "controller": "gvc"}, "grid": {"t-f": [0.5, 0.8]}})
    assert study.axes == ("t-f",)
    for point, t_f in zip(study.points, (0.5, 0.8), strict=True):
        (row,) = run_point(point.options)
        out = tmp_path / f"t{t_f}"
        argv = [str(YASUKAWA), "--duration", "1", "--controller", "gvc", "--t-f", str(t_f)]
        assert gvc_sim([*argv, "--out", str(out), "--no-plots", "-q"]) == 0
        col = _csv(out / "gvc.csv")
        doc = json.loads((out / "summary.json").read_text())
        t, e = col[:, 0], np.array(doc["results"]["gvc"]["at"]["1"]["e_norm"])
        assert row["e_final"] == pytest.approx(float(e), rel=REL)
        header = next(r for r in csv.reader(open(out / "gvc.csv")) if not r[0].startswith("#"))
        e_norm = col[:, header.index("e_norm")]
        assert row["e_int"] == pytest.approx(np.trapezoid(e_norm, t), rel=REL)
        after = t >= t_f - 1e-9
        assert row["e_max_after_tf"] == pytest.approx(e_norm[after].max(), rel=REL)
