"""Stock robots, any fixed-base URDF (continuous, prismatic, mimic joints), --lock, damping and armature."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from _robot_urdfs import INERTIA, joint, link, robot, two_link, write

from gvc_pin.cli import main
from gvc_pin.controllers import Controller, make_controller
from gvc_pin.plots import figure2
from gvc_pin.robot import check_configuration, is_paper_arm, list_stock_robots, load_robot
from gvc_pin.scenario import Scenario, default_scenario, paper_scenario, run
from gvc_pin.simulate import simulate

PAPER_ARM = str(Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf")
PAPER_FILES = {"classical.csv", "gvc.csv", "summary.json"}


def read_columns(path: Path) -> dict[str, np.ndarray]:
    with path.open() as fh:
        rows = [r for r in csv.reader(fh) if not r[0].startswith("#")]  # the first line is the run's metadata
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(rows[0])}


def final_q(out: Path, name: str, nq: int) -> np.ndarray:
    cols = read_columns(out / f"{name}.csv")
    return np.array([cols[f"q_{k + 1}"][-1] for k in range(nq)])


# --- stock robots -----------------------------------------------------------------------------


def test_list_robots_has_the_arms_and_no_floating_base(capsys):
    names = {r.name for r in list_stock_robots()}
    assert {"ur5", "panda", "kinova", "xarm7"} <= names
    assert not names & {"talos", "anymal", "solo12", "go1"}  # free-flyer roots
    assert "tiago" not in names  # an antenna link with a negative principal moment: does not load
    assert main(["--list-robots"]) == 0
    out = capsys.readouterr().out
    assert "ur5" in out and "panda" in out


@pytest.mark.parametrize(("name", "duration"), [("ur5", 2.0), ("panda", 1.5)])
def test_stock_arm_tracks_its_default_motion(tmp_path, name, duration):
    paper_out, out = tmp_path / "paper", tmp_path / name
    assert main([PAPER_ARM, "--duration", "0.05", "--out", str(paper_out)]) == 0
    assert main([name, "--duration", str(duration), "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == {p.name for p in paper_out.iterdir()} >= PAPER_FILES

    r = example_robot_data.load(name)  # the reference posture, read a second way
    model = r.model
    summary = json.loads((out / "summary.json").read_text())
    start, goal = np.array(summary["scenario"]["start"]), np.array(summary["scenario"]["goal"])
    np.testing.assert_allclose(start, np.clip(r.q0, model.lowerPositionLimit, model.upperPositionLimit))
    assert np.all(goal >= model.lowerPositionLimit) and np.all(goal <= model.upperPositionLimit)
    assert np.abs(goal - start).max() > 0.03  # a real motion
    for controller in ("classical", "gvc"):
        e_final = summary["results"][controller]["at"][f"{duration:g}"]["e_norm"]
        assert e_final < 0.02, (controller, e_final)
        np.testing.assert_allclose(final_q(out, controller, model.nq), goal, atol=0.02)


def test_ur5_default_goal_is_half_a_radian_on_every_joint():
    r = load_robot("ur5")  # neutral reference (no reference posture), limits ±2π: room forward
    sc = default_scenario(r)
    np.testing.assert_allclose(sc.start, np.zeros(6))
    np.testing.assert_allclose(sc.goal, np.full(6, 0.5))
    assert (sc.kd, sc.lam, sc.offset, sc.t_f) == (None, 12.0, 0.2, 1.0)  # the paper's (K_D: each law's, 9)


def test_paper_arm_keeps_the_paper_scenario(tmp_path):
    assert main([PAPER_ARM, "--duration", "0.05", "--out", str(tmp_path)]) == 0
    sc = json.loads((tmp_path / "summary.json").read_text())["scenario"]
    assert sc["dt"] == 0.005
    np.testing.assert_allclose(sc["start"], [np.pi / 3, np.pi, -np.pi / 2])
    np.testing.assert_allclose(sc["goal"], [-2 * np.pi / 3, 0.0, np.pi / 2])


def test_start_offset_is_clipped_to_the_limits():
    r = load_robot("panda")  # finger reference 0.001 m, upper limit 0.04 m: +0.2 would leave it
    q0, _ = default_scenario(r).initial_state(r.model)
    assert np.all(q0 <= r.model.upperPositionLimit) and np.all(q0 >= r.model.lowerPositionLimit)
    assert q0[7] == pytest.approx(0.04)


# --- --lock -----------------------------------------------------------------------------------


def test_lock_reduces_nv_and_keeps_the_reference_posture(tmp_path):
    fingers = ["panda_finger_joint1", "panda_finger_joint2"]
    full, locked = load_robot("panda"), load_robot("panda", lock=fingers)
    assert (full.nv, locked.nv) == (9, 7)
    assert not set(fingers) & set(locked.joint_names)
    np.testing.assert_allclose(locked.q_reference, example_robot_data.load("panda").q0[:7])
    assert main(["panda", "--lock", ",".join(fingers), "--duration", "0.1", "--out", str(tmp_path)]) == 0
    assert "q_7" in read_columns(tmp_path / "gvc.csv") and "q_8" not in read_columns(tmp_path / "gvc.csv")


def test_lock_makes_a_massless_finger_usable():
    # bravo7_gripper's finger links are massless (M singular); frozen, the arm's M is regular
    r = load_robot("bravo7_gripper", lock=["bravo_finger1_joint", "bravo_finger2_joint"])
    assert r.nv == 6
    M = pin.crba(r.model, r.model.createData(), r.q_reference)
    assert np.linalg.eigvalsh(M)[0] > 1e-6 * np.abs(M).max()


# --- comments ----------------------------------------------------------------------------------


def test_comments_anywhere_load_as_pinocchio_reads_them(tmp_path):
    """A comment before a link's shape (where a reader looking for the first child element would
    take it for one) is no element: the file is valid, and the visual is the box given."""
    visual = '<visual><geometry><!-- a box --><box size="0.1 0.2 0.3"/></geometry></visual>'
    text = two_link().replace('<link name="l2">', f'<link name="l2"><!-- the last link -->{visual}')
    arm = load_robot(write(tmp_path, text))
    (box,) = [g for g in arm.visual_model.geometryObjects if g.parentJoint == arm.model.getJointId("j2")]
    np.testing.assert_allclose(2 * box.geometry.halfSide, [0.1, 0.2, 0.3])


# --- continuous, prismatic and mimic joints -----------------------------------------------------


def test_continuous_joint_robot(tmp_path):
    path = write(tmp_path, two_link(kind1="continuous", axis1="0 0 1", extra2="", inertia2=INERTIA))
    r = load_robot(path)
    assert (r.nq, r.nv) == (3, 2)  # cos, sin of joint 1
    out = tmp_path / "out"
    argv = [str(path), "--start", "2.8,0.2", "--goal", "-2.8,1.0", "--duration", "2", "--out", str(out)]
    assert main(argv) == 0
    for controller in ("classical", "gvc"):
        c, s, q2 = final_q(out, controller, 3)
        assert np.hypot(c, s) == pytest.approx(1.0, abs=1e-9)  # stays on the circle
        assert np.angle(np.exp(1j * (np.arctan2(s, c) - (-2.8)))) == pytest.approx(0.0, abs=0.01)
        assert q2 == pytest.approx(1.0, abs=0.01)
        cols = read_columns(out / f"{controller}.csv")
        # the short way from 2.8 to -2.8 rad is through π: joint 1 turns forward, never backward
        assert cols["v_des_1"].min() >= -1e-12 and cols["v_des_1"].max() > 0


def test_prismatic_joint_robot(tmp_path):
    # a vertical slide carrying a revolute link: gravity pulls the slide with (m1 + m2) g
    text = two_link(kind1="prismatic", axis1="0 0 1", mass1=2.0, mass2=1.5)
    r = load_robot(write(tmp_path, text))
    data = r.model.createData()
    for q in (np.array([0.0, 0.0]), np.array([0.4, 1.2])):
        G = pin.computeGeneralizedGravity(r.model, data, q)
        assert G[0] == pytest.approx((2.0 + 1.5) * 9.81)
    sc = Scenario(start=(0.0, 0.0), goal=(0.3, 1.0), duration=2.0, dt=0.0025)
    for name, res in run(r, sc).items():
        assert res.e_norm[-1] < 0.01, name
        np.testing.assert_allclose(res.q[-1], [0.3, 1.0], atol=0.01)


def test_mimic_joint_is_an_independent_joint_with_a_warning(tmp_path):
    text = two_link(extra2='<mimic joint="j1" multiplier="1" offset="0"/>')
    r = load_robot(write(tmp_path, text))
    assert r.nv == 2
    assert any("mimics 'j1'" in w for w in r.warnings)


# --- damping and armature ---------------------------------------------------------------------


class ZeroTorque(Controller):
    """A controller that applies nothing (open-loop plant test), holding the neutral posture as its reference."""

    name = "zero"

    def __init__(self, model):
        q_neutral, zero = pin.neutral(model), np.zeros(model.nv)
        super().__init__(model, lambda t: (q_neutral, zero, zero))

    def torque(self, ws, t, q, v, ref):
        return np.zeros(self.model.nv)


def spinner(tmp_path: Path, damping: float | None) -> Path:
    """One link spinning about the vertical axis through its centre of mass: I = izz = 0.01."""
    extra = "" if damping is None else f'<dynamics damping="{damping}" friction="0"/>'
    text = robot(
        link("base", None), joint("j1", "base", "l1", "continuous", "0 0 1", extra), link("l1", 1.0, com="0 0 0")
    )
    return write(tmp_path, text, f"spinner_{damping}.urdf")


def test_damping_slows_the_plant_exponentially(tmp_path):
    r = load_robot(spinner(tmp_path, 0.01))
    assert r.model.damping[0] == pytest.approx(0.01)
    res = simulate(r.model, ZeroTorque(r.model), pin.neutral(r.model), np.array([2.0]), duration=1.0, dt=0.001)
    # I θ̈ = −D θ̇: θ̇(t) = θ̇0 exp(−D t / I) with D / I = 1 per second
    np.testing.assert_allclose(res.v[:, 0], 2.0 * np.exp(-res.t), rtol=1e-9)


def test_controller_compensates_the_damping_it_shares_with_the_plant(tmp_path):
    text = two_link(extra1='<dynamics damping="0.8"/>', extra2='<dynamics damping="0.3"/>')
    damped, plain = load_robot(write(tmp_path, text, "damped.urdf")), load_robot(write(tmp_path, two_link()))
    np.testing.assert_allclose(damped.model.damping, [0.8, 0.3])
    sc = Scenario(start=(0.0, 0.0), goal=(1.0, -0.5), duration=1.5, dt=0.0025)
    for name in ("classical", "gvc"):
        a, b = run(damped, sc, (name,))[name], run(plain, sc, (name,))[name]
        np.testing.assert_allclose(a.q, b.q, atol=1e-10)  # the same closed loop
        np.testing.assert_allclose(a.tau - b.tau, a.v * [0.8, 0.3], atol=1e-9)  # τ differs by D θ̇


class ConstantTorque(ZeroTorque):
    def torque(self, ws, t, q, v, ref):
        return np.full(self.model.nv, 0.05)


def test_armature_slows_the_simulated_plant_as_the_reflected_inertia_says(tmp_path):
    """A spinner with I = 0.01 and armature a = 0.04 under τ = 0.05: θ̇(t) = τ t / (I + a) = t."""
    r = load_robot(spinner(tmp_path, None))
    r.model.armature = np.array([0.04])
    res = simulate(r.model, ConstantTorque(r.model), pin.neutral(r.model), np.zeros(1), duration=1.0, dt=0.01)
    np.testing.assert_allclose(res.v[:, 0], res.t, atol=1e-12)


def test_armature_is_in_M_and_in_aba(tmp_path):
    r = load_robot(write(tmp_path, two_link()))
    model, data = r.model, r.model.createData()
    q = np.array([0.3, -0.7])
    M0 = pin.crba(model, data, q).copy()
    model.armature = np.array([0.2, 0.05])
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(M, np.triu(M0) + np.triu(M0, 1).T + np.diag([0.2, 0.05]), atol=1e-12)
    Minv = pin.computeMinverse(model, data, q)
    np.testing.assert_allclose(np.triu(Minv) + np.triu(Minv, 1).T, np.linalg.inv(M), atol=1e-10)
    # and the controllers, built on the same model, track on the plant with armature
    sc = Scenario(start=(0.0, 0.0), goal=(0.5, 0.5), duration=2.0, dt=0.0025)
    for name in ("classical", "gvc"):
        c = make_controller(name, model, sc.make_trajectory(), kd=sc.kd, lam=sc.lam)
        res = simulate(model, c, *sc.initial_state(model), sc.duration, sc.dt)
        assert res.e_norm[-1] < 0.01


# --- --scenario FILE.toml -----------------------------------------------------------------------


def test_scenario_file_sets_options_and_the_command_line_wins(tmp_path):
    toml = tmp_path / "run.toml"
    toml.write_text(
        'robot = "ur5"\nkd = 20\nlambda = [10, 10, 10, 10, 10, 10]\nduration = 0.2\ngoal = "0.1,0,0,0,0,0"\n'
        "sampled = true\nno-plots = true\n"
    )
    out = tmp_path / "out"
    assert main(["--scenario", str(toml), "--duration", "0.1", "--out", str(out)]) == 0
    sc = json.loads((out / "summary.json").read_text())["scenario"]
    assert sc["kd"] == 20.0 and sc["lam"] == [10.0] * 6 and sc["duration"] == 0.1
    assert sc["sampled"] is True and not list(out.glob("figure*"))  # flags: sampled, no-plots
    np.testing.assert_allclose(sc["goal"], [0.1, 0, 0, 0, 0, 0])


def test_stock_name_wins_over_a_directory_of_that_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "ur5").mkdir()  # e.g. left by "gvc-sim ur5 --out ur5"
    assert load_robot("ur5").nv == 6


def test_armature_and_damping_survive_loading_and_lock():
    # talos_arm: rotor inertia × gear ratio² from its SRDF (example-robot-data's reading), URDF damping
    reference = example_robot_data.load("talos_arm").model
    assert np.any(reference.armature > 0) and np.any(reference.damping > 0)
    r = load_robot("talos_arm")
    np.testing.assert_array_equal(r.model.armature, reference.armature)
    np.testing.assert_array_equal(r.model.damping, reference.damping)
    locked = load_robot("talos_arm", lock=[r.joint_names[-1]])
    keep = [reference.idx_vs[reference.getJointId(n)] for n in locked.joint_names]
    np.testing.assert_array_equal(locked.model.armature, reference.armature[keep])
    np.testing.assert_array_equal(locked.model.damping, reference.damping[keep])


def test_from_repeats_a_locked_stock_run(tmp_path, capsys):
    fingers = "panda_finger_joint1,panda_finger_joint2"
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["panda", "--lock", fingers, "--duration", "0.2", "--out", str(first), "--no-plots", "-q"]) == 0
    assert "mimics" not in capsys.readouterr().err  # the mimic joint is frozen: nothing to warn about
    assert main(["--from", str(first / "summary.json"), "--out", str(again), "--no-plots", "-q"]) == 0
    a, b = (json.loads((d / "summary.json").read_text()) for d in (first, again))
    assert a["robot"] == "panda" and a["lock"] == b["lock"] == fingers.split(",")
    assert a["results"]["gvc"]["at"] == b["results"]["gvc"]["at"]
    assert (first / "gvc.csv").read_text() == (again / "gvc.csv").read_text()


def test_figure_2_shows_joint_angles_of_a_continuous_joint(tmp_path):
    """Panel (a) plots one desired angle per joint (not cos and sin), ending at the angle travelled:
    the short way from 2.8 to -2.8 rad is 2π - 5.6 rad; joint 2 goes from 0.2 to 1.0 rad."""
    path = write(tmp_path, two_link(kind1="continuous", axis1="0 0 1", extra2="", inertia2=INERTIA))
    r = load_robot(path)
    q0 = pin.integrate(r.model, pin.neutral(r.model), np.array([2.8, 0.2]))
    q1 = pin.integrate(r.model, pin.neutral(r.model), np.array([-2.8, 1.0]))
    res = run(r, Scenario(start=tuple(q0), goal=tuple(q1), duration=1.5, dt=0.001))
    a = figure2(res["gvc"], res["classical"]).axes[0]
    angles = [line for line in a.get_lines() if line.get_linestyle() == "-" and len(line.get_xdata()) > 2]
    assert len(angles) == 2
    np.testing.assert_allclose([line.get_ydata()[-1] for line in angles], [2 * np.pi - 5.6, 0.8], atol=1e-6)


# --- the paper's arm by its content -----------------------------------------------------------


def _paper_arm_text(**changes: str) -> str:
    text = Path(PAPER_ARM).read_text()
    for old, new in changes.items():
        assert old in text
        text = text.replace(old, new, 1)
    return text


@pytest.mark.parametrize(
    ("name", "changes"),
    [
        ("yasukawa.urdf", {}),
        ("another_name.urdf", {}),
        ("renamed.urdf", {'<robot name="yasukawa">': '<robot name="my_arm">'}),
        ("display.urdf", {'<cylinder radius="0.10" length="0.50"/>': '<cylinder radius="0.2" length="0.9"/>'}),
    ],
)
def test_a_copy_of_the_paper_arm_gets_the_paper_scenario(tmp_path, name, changes):
    r = load_robot(write(tmp_path, _paper_arm_text(**changes), name))
    assert is_paper_arm(r.model)
    assert default_scenario(r) == paper_scenario()


@pytest.mark.parametrize(
    "changes",
    [
        {'<mass value="35"/>': '<mass value="36"/>'},  # link 3 heavier
        {'<origin xyz="0.4318 0 0" rpy="0 0 0"/>': '<origin xyz="0.5 0 0" rpy="0 0 0"/>'},  # a2 longer
        {'ixx="0.14"': 'ixx="0.15"'},  # link 2's inertia
        {
            '<axis xyz="0 0 1"/>\n    <limit': '<axis xyz="0 0 1"/>\n    <dynamics damping="0.5"/>\n    <limit'
        },  # damping
        {'lower="-6.2832" upper="6.2832"': 'lower="-3" upper="3"'},  # limits of joint 1
    ],
)
def test_another_arm_named_yasukawa_gets_the_default_scenario(tmp_path, changes):
    r = load_robot(write(tmp_path, _paper_arm_text(**changes), "yasukawa.urdf"))
    assert r.name == "yasukawa" and r.nv == 3
    assert not is_paper_arm(r.model)
    sc = default_scenario(r)
    assert sc != paper_scenario()
    np.testing.assert_allclose(sc.start, np.clip(np.zeros(3), r.model.lowerPositionLimit, r.model.upperPositionLimit))


def test_a_three_link_arm_named_yasukawa_is_not_the_paper_arm(tmp_path):
    text = robot(
        link("base", None),
        joint("j1", "base", "l1", axis="0 0 1"),
        link("l1"),
        joint("j2", "l1", "l2"),
        link("l2"),
        joint("j3", "l2", "l3"),
        link("l3"),
        name="yasukawa",
    )
    r = load_robot(write(tmp_path, text, "yasukawa.urdf"))
    assert not is_paper_arm(r.model)
    np.testing.assert_allclose(default_scenario(r).start, np.zeros(3))


# --- the SRDF beside a URDF: its reference configuration ---------------------------------------


def _srdf(*states: tuple[str, dict[str, str]]) -> str:
    body = "".join(
        f'<group_state name="{name}" group="arm">'
        + "".join(f'<joint name="{j}" value="{v}"/>' for j, v in values.items())
        + "</group_state>"
        for name, values in states
    )
    return f'<?xml version="1.0"?>\n<robot name="test_arm"><group name="arm"/>{body}</robot>\n'


def test_the_srdf_reference_configuration_is_the_start(tmp_path, capfd):
    path = write(tmp_path, two_link())
    write(tmp_path, _srdf(("home", {"j1": "0.4", "j2": "-0.7"})), "arm.srdf")
    r = load_robot(path)
    np.testing.assert_allclose(r.q_reference, [0.4, -0.7])
    assert not r.warnings
    np.testing.assert_allclose(default_scenario(r).start, [0.4, -0.7])
    out = tmp_path / "out"
    assert main([str(path), "--duration", "0.05", "--out", str(out), "--no-plots", "-q"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    np.testing.assert_allclose(summary["scenario"]["start"], [0.4, -0.7])
    for controller in ("classical", "gvc"):  # the run starts at rest at start + 0.2 rad
        cols = read_columns(out / f"{controller}.csv")
        np.testing.assert_allclose([cols["q_1"][0], cols["q_2"][0]], [0.6, -0.5], atol=1e-12)
    assert capfd.readouterr().err == ""


def test_the_first_group_state_of_the_file_is_the_reference(tmp_path):
    """Pinocchio keeps group states in a map sorted by name ('aaa' first); the file's order wins."""
    path = write(tmp_path, two_link())
    write(tmp_path, _srdf(("zzz", {"j1": "1.0", "j2": "0.5"}), ("aaa", {"j1": "-1.0", "j2": "0"})), "arm.srdf")
    np.testing.assert_allclose(load_robot(path).q_reference, [1.0, 0.5])


def test_a_continuous_joint_in_the_srdf(tmp_path):
    path = write(tmp_path, two_link(kind1="continuous", axis1="0 0 1"))
    write(tmp_path, _srdf(("home", {"j1": "2.0", "j2": "0.3"})), "arm.srdf")
    r = load_robot(path)
    np.testing.assert_allclose(r.q_reference, [np.cos(2.0), np.sin(2.0), 0.3], atol=1e-12)


@pytest.mark.parametrize("value", ["abc", "nan", "", "1e999", "0.1 0.2"])
def test_an_srdf_value_that_cannot_be_read_is_a_warning_and_neutral(tmp_path, capfd, value):
    path = write(tmp_path, two_link())
    srdf = write(tmp_path, _srdf(("home", {"j1": "0.4", "j2": value})), "arm.srdf")
    r = load_robot(path)
    np.testing.assert_array_equal(r.q_reference, pin.neutral(r.model))
    notes = [w for w in r.warnings if w.startswith(f"{srdf}: ")]
    assert len(notes) == 1 and "'j2'" in notes[0] and "neutral configuration" in notes[0]
    assert capfd.readouterr().err == ""  # Pinocchio's 'Could not read joint config' is captured


@pytest.mark.parametrize("text", ["<robot><group_state name='home'>", "not xml at all", ""])
def test_an_srdf_that_is_not_xml_is_a_warning_and_neutral(tmp_path, text):
    path = write(tmp_path, two_link())
    write(tmp_path, text, "arm.srdf")
    r = load_robot(path)
    np.testing.assert_array_equal(r.q_reference, pin.neutral(r.model))
    assert any("arm.srdf: reference configuration not read" in w for w in r.warnings)


# --- check_configuration: --start and --goal against the limits ---------------------------------


@pytest.mark.parametrize(
    ("kind", "values", "expected"),
    [
        ("revolute", (3.5, 0.0), ["joint 'j1' = 3.5 rad is outside its limits [-3, 3] rad"]),
        ("revolute", (0.0, -3.01), ["joint 'j2' = -3.01 rad is outside its limits [-3, 3] rad"]),
        ("revolute", (3.0, -3.0), []),  # on the limits
        ("prismatic", (5.0, 4.0), ["joint 'j1' = 5 m is outside", "joint 'j2' = 4 rad is outside"]),
        ("continuous", (50.0, 0.0), []),  # no limits, a plausible angle
    ],
)
def test_check_configuration_warns_outside_the_limits(tmp_path, kind, values, expected):
    r = load_robot(write(tmp_path, two_link(kind1=kind, axis1="0 0 1")))
    warnings = check_configuration(r.model, np.array(values), "--start")
    assert len(warnings) == len(expected)
    for w, e in zip(warnings, expected, strict=True):
        assert w.startswith(f"--start: {e}")


@pytest.mark.parametrize(
    ("kind", "values", "expected"),
    [
        ("revolute", (101.0, 0.0), "joint 'j1' = 101 rad is absurd (beyond 100 rad)"),
        ("continuous", (0.0, -1e6), "joint 'j2' = -1e+06 rad is absurd"),
        ("continuous", (1e3, 0.0), "joint 'j1' = 1000 rad is absurd"),
        ("prismatic", (150.0, 0.0), "joint 'j1' = 150 m is absurd (beyond 100 m)"),
    ],
)
def test_check_configuration_refuses_absurd_values(tmp_path, kind, values, expected):
    r = load_robot(write(tmp_path, two_link(kind1=kind, axis1="0 0 1")))
    with pytest.raises(ValueError, match=r"^--goal: ") as info:
        check_configuration(r.model, np.array(values), "--goal")
    assert expected in str(info.value)


def test_check_configuration_of_a_configuration_vector(tmp_path):
    """A configuration (size nq: cos, sin of a continuous joint) is read as such."""
    r = load_robot(write(tmp_path, two_link(kind1="continuous", axis1="0 0 1")))
    q = pin.integrate(r.model, pin.neutral(r.model), np.array([1.0, 3.5]))
    assert len(q) == 3
    (w,) = check_configuration(r.model, q, "start")
    assert w.startswith("start: joint 'j2' = 3.5 rad is outside its limits [-3, 3] rad")


def test_start_outside_the_limits_is_a_cli_warning(tmp_path, capsys):
    path = write(tmp_path, two_link())
    out = tmp_path / "out"
    argv = [str(path), "--start", "3.5,0", "--goal", "0,0", "--duration", "0.05", "--out", str(out), "--no-plots", "-q"]
    assert main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    assert any(line.startswith("gvc-sim: warning: --start: joint 'j1' = 3.5 rad is outside") for line in err)
    assert main([str(path), "--goal", "0,200", "--out", str(out), "-q"]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("gvc-sim: error: --goal: joint 'j2' = 200 rad is absurd")
