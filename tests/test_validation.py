"""Every class of bad URDF gets a one-line RobotError naming the file, the element and the fix."""

from __future__ import annotations

from pathlib import Path

import pytest
from _robot_urdfs import INERTIA, joint, link, robot, two_link, write

from gvc_pin.cli import main
from gvc_pin.robot import RobotError, load_robot, validate_urdf

PAPER_ARM = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"


def error_of(spec) -> str:
    with pytest.raises(RobotError) as info:
        load_robot(spec)
    message = str(info.value)
    assert "\n" not in message
    return message


def cli_error(capsys, *argv: str) -> str:
    assert main([*argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if not line.startswith("gvc-sim: warning:")]
    assert len(errors) == 1 and errors[0].startswith("gvc-sim: error: ")
    return errors[0]


def test_missing_file(tmp_path):
    path = tmp_path / "nope.urdf"
    message = error_of(path)
    assert str(path) in message and "no such file" in message


def test_directory(tmp_path):
    write(tmp_path, two_link())
    message = error_of(tmp_path)
    assert "directory" in message and "arm.urdf" in message


def test_empty_file(tmp_path):
    assert "empty" in error_of(write(tmp_path, "  \n"))


def test_not_xml(tmp_path):
    message = error_of(write(tmp_path, "solid cube\nfacet normal 0 0 1\n"))
    assert "not XML" in message


def test_malformed_xml(tmp_path):
    text = two_link().replace("</robot>", "")  # unclosed root
    message = error_of(write(tmp_path, text))
    assert "malformed XML at line" in message


def test_xml_that_is_not_a_urdf(tmp_path):
    message = error_of(write(tmp_path, '<?xml version="1.0"?><sdf version="1.6"><model name="m"/></sdf>'))
    assert "<sdf>" in message and "not a URDF" in message


def test_joint_naming_a_missing_link(tmp_path):
    text = robot(link("base", None), joint("j1", "base", "ghost"), link("l1"))
    message = error_of(write(tmp_path, text))
    assert "'j1'" in message and "ghost" in message


def test_no_movable_joint(tmp_path):
    text = robot(link("base", None), joint("j1", "base", "l1", "fixed"), link("l1"))
    assert "no movable joint" in error_of(write(tmp_path, text))


def test_floating_joint_is_not_a_fixed_base_arm(tmp_path):
    text = robot(link("world", None), joint("free", "world", "base", "floating"), link("base"))
    message = error_of(write(tmp_path, text))
    assert "'free'" in message and "floating" in message and "make it fixed" in message


def test_negative_mass(tmp_path):
    message = error_of(write(tmp_path, two_link(mass2=-2.0)))
    assert "'l2'" in message and "negative" in message


def test_inertia_not_positive_definite(tmp_path):
    bad = 'ixx="0.01" ixy="0.05" ixz="0" iyy="0.01" iyz="0" izz="0.01"'  # eigenvalue 0.01 - 0.05 < 0
    message = error_of(write(tmp_path, two_link(inertia2=bad)))
    assert "'l2'" in message and "not positive definite" in message


def test_massless_last_link_makes_M_singular(tmp_path):
    message = error_of(write(tmp_path, two_link(mass2=None)))
    assert "singular" in message and "'j2'" in message and "--lock j2" in message


def test_massless_middle_link_is_a_warning(tmp_path):
    # l1 carries nothing, but l2 (moved by both joints, with offset) keeps M regular
    text = robot(
        link("base", None),
        joint("j1", "base", "l1", axis="0 0 1"),
        link("l1", None),
        joint("j2", "l1", "l2", axis="0 1 0"),
        link("l2", 1.0, INERTIA, com="0.3 0 0.1"),
    )
    path = write(tmp_path, text)
    r = load_robot(path)
    assert r.nv == 2
    assert any("'l1'" in w and "no mass" in w for w in r.warnings)


def test_triangle_inequality_of_the_paper_arm_is_a_warning():
    # the paper's data: J_xx1 = 0.317 > J_yy1 + J_zz1 = 0.2829 and J_xx3 = 0.862 > 0.002 + 0.35,
    # while link 2 (0.14, 0.609, 0.626) is a possible body
    warnings = validate_urdf(PAPER_ARM)
    triangle = [w for w in warnings if "triangle" in w]
    assert len(triangle) == 2
    assert "'link1'" in triangle[0] and "'link3'" in triangle[1]


def test_cli_reports_bad_urdf_in_one_line(tmp_path, capsys):
    line = cli_error(capsys, str(write(tmp_path, two_link(mass2=-1.0))), "--out", str(tmp_path / "out"))
    assert "negative" in line
    assert not (tmp_path / "out").exists()


def test_unknown_stock_name_lists_close_matches(capsys):
    line = cli_error(capsys, "pandda")
    assert "did you mean panda" in line


def test_floating_base_stock_robot_is_refused():
    assert "fixed-base" in error_of("talos")


def test_unresolvable_mesh_is_a_warning_not_an_error(tmp_path):
    text = two_link().replace(
        '<link name="l2">',
        '<link name="l2"><visual><geometry><mesh filename="package://nowhere/m.stl"/></geometry></visual>',
    )
    r = load_robot(write(tmp_path, text))
    assert r.nv == 2 and any("geometry not loaded" in w and "m.stl" in w for w in r.warnings)


def test_attribute_that_is_not_a_number(tmp_path):
    message = error_of(write(tmp_path, two_link().replace('<mass value="1.0"/>', '<mass value="heavy"/>', 1)))
    assert "link 'l1' <mass value='heavy'>" in message and "not a number" in message


def test_link_without_a_name(tmp_path):
    message = error_of(write(tmp_path, two_link().replace('<link name="l2">', "<link>")))
    assert "<link> number 3" in message and "no name" in message
