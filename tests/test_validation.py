"""Every class of bad URDF gets a one-line RobotError naming the file, the element and the fix.

Messages are checked with the file's path removed (:func:`reason`): pytest's temporary
directories are named after the tests ("test_negative_mass0"), so a word looked for in the whole
message may be found in the path.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _robot_urdfs import INERTIA, joint, link, robot, two_link, write

from gvc_pin import robot as robot_module
from gvc_pin.cli import main
from gvc_pin.robot import RobotError, ValidationWarning, check_mass_matrix, load_robot, validate_urdf

PAPER_ARM = Path(__file__).resolve().parents[1] / "robots" / "yasukawa.urdf"


def reason(message: str, path) -> str:
    """The message without the file it names (it must start with it)."""
    prefix = f"{path}: "
    assert message.startswith(prefix), message
    rest = message[len(prefix) :]
    assert str(path) not in rest and len(rest.splitlines()) == 1
    return rest


def error_of(spec) -> str:
    with pytest.raises(RobotError) as info:
        load_robot(spec)
    message = str(info.value)
    assert "\n" not in message
    return message


def reason_of(path) -> str:
    return reason(error_of(path), path)


def cli_error(capsys, *argv: str) -> str:
    try:
        code = main([*argv])
    except SystemExit as exc:  # argparse
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    errors = [line for line in err if not line.startswith("gvc-sim: warning:")]
    assert len(errors) == 1 and errors[0].startswith("gvc-sim: error: "), err
    return errors[0]


# --- files ----------------------------------------------------------------------------------


def test_missing_file(tmp_path):
    path = tmp_path / "nope.urdf"
    assert reason_of(path).startswith("no such file; give the path of a URDF file")


def test_directory(tmp_path):
    write(tmp_path, two_link())
    rest = reason_of(tmp_path)
    assert rest.startswith("is a directory, not a URDF file") and "arm.urdf" in rest


@pytest.mark.parametrize("text", ["", "  \n", "\n\t\n", "\ufeff", "\ufeff  \n"])
def test_empty_file(tmp_path, text):
    """Exactly the empty-file message: without that check lxml would say 'Document is empty'
    inside a 'malformed XML' message, which this assertion does not accept."""
    path = write(tmp_path, text)
    assert reason_of(path) == "the file is empty; give a URDF file with a <robot> element"


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_a_device_is_refused_without_reading_it(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    assert reason_of(device).startswith("is not a regular file")


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)  # reading it would wait for a writer forever
    assert reason_of(fifo).startswith("is not a regular file")


def test_a_huge_file_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "huge.urdf"
    with path.open("wb") as fh:  # sparse: 51 MB of size, nothing written
        fh.truncate(robot_module.MAX_FILE_BYTES + 2**20)
    assert "over the 50 MB limit" in reason_of(path)


@pytest.mark.parametrize("spec", ["", " ", "\t"])
def test_an_empty_robot_is_refused(spec, capsys):
    assert "the robot is empty" in error_of(spec)
    assert "argument robot: empty; give a URDF file" in cli_error(capsys, spec)


def test_an_empty_out_is_refused(capsys):
    assert "argument --out: empty; give an output directory" in cli_error(capsys, str(PAPER_ARM), "--out", "")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("solid cube\nfacet normal 0 0 1\n", "is not XML"),
        (two_link().replace("</robot>", ""), "malformed XML at line"),
        ("<robot name='x'>" + "<a>" * 5000 + "</a>" * 5000 + "</robot>", "malformed XML at line 1: Excessive depth"),
        (
            '<?xml version="1.0"?><sdf version="1.6"><model name="m"/></sdf>',
            "XML but not a URDF: the root element is <sdf>",
        ),
    ],
)
def test_not_a_urdf(tmp_path, text, expected):
    assert reason_of(write(tmp_path, text)).startswith(expected)


# --- numbers: every attribute that holds numbers, before Pinocchio sees the file -----------------

_INERTIAL_ORIGIN = '<origin xyz="0 0 0.1"/>'  # first one: link l1's <inertial>
_JOINT_ORIGIN = '<origin xyz="0 0 0.2"/>'  # first one: joint j1
_LIMIT = '<limit lower="-3" upper="3" effort="100" velocity="10"/>'


def _replace_first(old: str, new: str):
    return lambda text: text.replace(old, new, 1)


@pytest.mark.parametrize(
    ("edit", "where", "why"),
    [
        (_replace_first(_INERTIAL_ORIGIN, '<origin xyz="0 0 nan"/>'), "link 'l1' <inertial><origin xyz=", "'nan'"),
        (_replace_first(_INERTIAL_ORIGIN, '<origin xyz="0 0 x"/>'), "link 'l1' <inertial><origin xyz=", "'x'"),
        (_replace_first(_INERTIAL_ORIGIN, '<origin xyz="0 0"/>'), "link 'l1' <inertial><origin xyz=", "2 numbers"),
        (_replace_first(_INERTIAL_ORIGIN, '<origin xyz="0 0 1e999"/>'), "link 'l1' <inertial><origin", "overflows"),
        (
            _replace_first(_INERTIAL_ORIGIN, '<origin xyz="0 0 0.1" rpy="0 -inf 0"/>'),
            "link 'l1' <inertial><origin rpy=",
            "'-inf'",
        ),
        (_replace_first(_JOINT_ORIGIN, '<origin xyz="0 0 0.2" rpy="0 inf 0"/>'), "joint 'j1' <origin rpy=", "'inf'"),
        (_replace_first(_JOINT_ORIGIN, '<origin xyz="0,0,0.2"/>'), "joint 'j1' <origin xyz=", "'0,0,0.2'"),
        (_replace_first('<axis xyz="0 1 0"/>', '<axis xyz="0 1"/>'), "joint 'j1' <axis xyz=", "2 numbers"),
        (_replace_first('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0 0"/>'), "joint 'j1' <axis xyz=", "4 numbers"),
        (_replace_first('<axis xyz="0 1 0"/>', '<axis xyz="NaN 1 0"/>'), "joint 'j1' <axis xyz=", "'NaN'"),
        (_replace_first(_LIMIT, _LIMIT.replace('"-3"', '"low"')), "joint 'j1' <limit lower=", "'low'"),
        (_replace_first(_LIMIT, _LIMIT.replace('"100"', '"nan"')), "joint 'j1' <limit effort=", "'nan'"),
        (_replace_first(_LIMIT, _LIMIT.replace('"10"', '"Infinity"')), "joint 'j1' <limit velocity=", "'Infinity'"),
        (_replace_first(_LIMIT, _LIMIT.replace('"100"', '"100 "')), "joint 'j1' <limit effort=", "spaces around"),
        (_replace_first(_LIMIT, _LIMIT.replace('"-3"', '" -3"')), "joint 'j1' <limit lower=", "spaces around"),
        (_replace_first(_LIMIT, _LIMIT + '<dynamics damping="nan"/>'), "joint 'j1' <dynamics damping=", "'nan'"),
        (_replace_first(_LIMIT, _LIMIT + '<dynamics friction="1 2"/>'), "joint 'j1' <dynamics friction=", "2 numbers"),
        (_replace_first('<mass value="1.0"/>', '<mass value="nan"/>'), "link 'l1' <inertial><mass value=", "'nan'"),
        (_replace_first('<mass value="1.0"/>', '<mass value="heavy"/>'), "link 'l1' <inertial><mass value=", "'heavy'"),
        (_replace_first('<mass value="1.0"/>', '<mass value=""/>'), "link 'l1' <inertial><mass value=", "0 numbers"),
        (_replace_first('ixx="0.01"', 'ixx="nan"'), "link 'l1' <inertial><inertia ixx=", "'nan'"),
        (_replace_first('izz="0.01"', 'izz="1e400"'), "link 'l1' <inertial><inertia izz=", "overflows"),
        (_replace_first('iyz="0"', 'iyz="0x10"'), "link 'l1' <inertial><inertia iyz=", "'0x10'"),
        (
            _replace_first(
                '<link name="l1">', '<link name="l1"><visual><geometry><box size="1 1"/></geometry></visual>'
            ),
            "link 'l1' <visual><geometry><box size=",
            "2 numbers",
        ),
        (
            _replace_first('<link name="l1">', '<link name="l1"><collision><origin xyz="0 0 nan"/></collision>'),
            "link 'l1' <collision><origin xyz=",
            "'nan'",
        ),
    ],
)
def test_a_number_that_is_not_a_finite_number(tmp_path, edit, where, why):
    text = edit(two_link())
    assert text != two_link()
    rest = reason_of(write(tmp_path, text))
    assert rest.startswith(where) and why in rest, rest
    assert "; give " in rest


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (_INERTIAL_ORIGIN, '<origin xyz="0 0 x"/>', "link 'l1' <inertial><origin xyz='0 0 x'>: 'x' is not a number"),
        (_INERTIAL_ORIGIN, '<origin xyz="0\t0 0.1"/>', "line 5: xyz='0\\t0 0.1' holds a tab or a line break"),
        (_INERTIAL_ORIGIN, '<origin xyz="0\n0 0.1"/>', "line 5: xyz='0\\n0 0.1' holds a tab or a line break"),
        ('<mass value="1.0"/>', '<mass value="1.0 "/>', "link 'l1' <inertial><mass value='1.0 '>: spaces around"),
        ('<mass value="1.0"/>', '<mass value="1.0\t"/>', "line 5: value='1.0\\t' holds a tab"),
    ],
)
def test_pinocchio_alone_would_drop_an_unreadable_inertial(tmp_path, capfd, old, new, expected):
    """Why the numbers are checked before Pinocchio: its parser reads link l1 without its
    <inertial> (mass 0) when the inertial origin or mass is not what it reads (three numbers
    separated by spaces, a number alone), prints a line on fd 2 and goes on."""
    path = write(tmp_path, two_link().replace(old, new, 1))
    model = pin.buildModelFromUrdf(str(path))
    assert model.inertias[1].mass == 0.0  # the file says 1 kg
    assert "Error:" in capfd.readouterr().err
    assert reason_of(path).startswith(expected)
    assert capfd.readouterr() == ("", "")  # gvc-sim's own check printed nothing


@pytest.mark.parametrize("axis", ["0 0 0", "0.0 -0 0", "1e-300 0 0"])
@pytest.mark.parametrize("kind", ["revolute", "continuous", "prismatic"])
def test_axis_of_zero_length(tmp_path, kind, axis):
    rest = reason_of(write(tmp_path, two_link(kind1=kind, axis1=axis)))
    assert rest.startswith(f"joint 'j1' <axis xyz='{axis}'>: the axis has zero length")


# --- unprocessed xacro ----------------------------------------------------------------------

_XMLNS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (
            lambda t: t.replace('name="test_arm">', f'name="test_arm" {_XMLNS}><xacro:property name="m" value="1"/>'),
            "<xacro:property>",
        ),
        (
            lambda t: t.replace('name="test_arm">', f'name="test_arm" {_XMLNS}><xacro:include filename="a.xacro"/>'),
            "<xacro:include>",
        ),
        (
            lambda t: t.replace('name="test_arm">', f'name="test_arm" {_XMLNS}>').replace(
                '<link name="base"/>', '<link name="base" xacro:if="1"/>'
            ),
            "attribute xacro:if",
        ),
        (
            lambda t: t.replace('<link name="base"/>', '<link name="base"/><xacro:property name="m" value="1"/>'),
            "(Namespace prefix xacro on property is not defined)",
        ),
        (
            lambda t: t.replace(
                'name="test_arm">', 'name="test_arm" xmlns:x="http://ros.org/wiki/xacro"><x:macro name="m"/>'
            ),
            "<xacro:macro>",
        ),
        (lambda t: t.replace('<mass value="1.0"/>', '<mass value="${m}"/>', 1), "<mass value='${m}'>"),
        (
            lambda t: t.replace('<origin xyz="0 0 0.2"/>', '<origin xyz="0 0 $(arg z)"/>', 1),
            "<origin xyz='0 0 $(arg z)'>",
        ),
        (lambda t: t.replace('<mass value="1.0"/>', '<mass value="${2 * m}"/>', 1), "value='${2 * m}'"),
        (
            lambda t: t.replace(
                '<link name="base"/>',
                '<link name="base"><visual><geometry><mesh filename="$(find pkg)/m.stl"/></geometry></visual></link>',
            ),
            "$(find pkg)",
        ),
    ],
)
def test_unprocessed_xacro(tmp_path, edit, expected):
    text = edit(two_link())
    assert text != two_link()
    rest = reason_of(write(tmp_path, text, "arm.urdf.xacro"))
    assert (
        rest.startswith("unprocessed xacro")
        and expected in rest
        and rest.endswith("run xacro first (xacro FILE.urdf.xacro > FILE.urdf) and give the URDF it writes")
    )


def test_a_xacro_namespace_declared_but_unused_is_fine(tmp_path):
    text = two_link().replace('name="test_arm">', f'name="test_arm" {_XMLNS}>')
    assert load_robot(write(tmp_path, text)).nv == 2


# --- the tree ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("elements", "expected"),
    [
        ((link("base", None), joint("j1", "base", "l1"), link("l1"), link("l1")), "two links are named 'l1'"),
        (
            (link("base", None), joint("j1", "base", "l1"), link("l1"), joint("j1", "l1", "l2"), link("l2")),
            "two joints are named 'j1'",
        ),
        (
            (link("base", None), joint("j1", "base", "l1"), link("l1"), link("orphan")),
            "2 root links ('base', 'orphan')",
        ),
        ((link("a"), link("b"), link("c")), "3 root links ('a', 'b', 'c')"),
        (
            (link("base"), joint("j1", "base", "l1"), link("l1"), joint("j2", "l1", "base")),
            "the joints 'j1', 'j2' form a cycle through links",
        ),
        (
            (link("a"), joint("j1", "a", "b"), link("b"), joint("j2", "b", "c"), link("c"), joint("j3", "c", "a")),
            "the joints 'j1', 'j2', 'j3' form a cycle through links 'b', 'c', 'a'",
        ),
        (
            (link("base", None), joint("j1", "base", "l1"), link("l1"), joint("j2", "base", "l1")),
            "link 'l1' is the child of joints 'j1' and 'j2'",
        ),
        ((link("base", None), joint("j1", "base", "base")), "joint 'j1' has link 'base' as its parent and its child"),
        (
            (link("base", None), joint("j1", "base", "ghost"), link("l1")),
            "joint 'j1': <child link='ghost'/> names no <link>",
        ),
        (
            (link("base", None), joint("j1", "ghost", "l1"), link("l1")),
            "joint 'j1': <parent link='ghost'/> names no <link>",
        ),
        (
            (link("base", None), joint("j1", "base", "l1").replace('<parent link="base"/>', ""), link("l1")),
            "joint 'j1' has no <parent link='...'/>",
        ),
        ((link("base", None), joint("j1", "base", "l1", kind="revolut"), link("l1")), "joint 'j1' has type='revolut'"),
        ((), "<robot> has no <link>"),
    ],
)
def test_not_a_tree(tmp_path, elements, expected):
    rest = reason_of(write(tmp_path, robot(*elements)))
    assert rest.startswith(expected), rest


def test_floating_joint_is_not_a_fixed_base_arm(tmp_path):
    text = robot(link("world", None), joint("free", "world", "base", "floating"), link("base"))
    rest = reason_of(write(tmp_path, text))
    assert rest.startswith("joint 'free' is floating") and "make it fixed" in rest


def test_no_movable_joint(tmp_path):
    text = robot(link("base", None), joint("j1", "base", "l1", "fixed"), link("l1"))
    assert reason_of(write(tmp_path, text)).startswith("no movable joint (fixed)")


@pytest.mark.parametrize("kind", ["link", "joint"])
def test_element_without_a_name(tmp_path, kind):
    text = (
        two_link().replace('<link name="l2">', "<link>")
        if kind == "link"
        else two_link().replace('<joint name="j2"', "<joint")
    )
    number = 3 if kind == "link" else 2
    assert reason_of(write(tmp_path, text)).startswith(f"<{kind}> number {number} (line ")


# --- limits and dynamics ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kind", "edit", "expected"),
    [
        (
            "revolute",
            lambda t: t.replace('lower="-3" upper="3"', 'lower="3" upper="-3"', 1),
            "<limit lower='3' upper='-3'>: lower > upper",
        ),
        ("prismatic", lambda t: t.replace('lower="-3" upper="3"', 'lower="0.5" upper="0.1"', 1), "lower > upper"),
        ("revolute", lambda t: t.replace('effort="100"', 'effort="-100"', 1), "<limit effort='-100'> is negative"),
        (
            "continuous",
            lambda t: t.replace("<axis", '<limit effort="1" velocity="-2"/><axis', 1),
            "<limit velocity='-2'> is negative",
        ),
        (
            "revolute",
            lambda t: t.replace(_LIMIT, _LIMIT + '<dynamics damping="-0.1"/>', 1),
            "<dynamics damping='-0.1'> is negative",
        ),
        (
            "prismatic",
            lambda t: t.replace(_LIMIT, _LIMIT + '<dynamics friction="-1e-3"/>', 1),
            "<dynamics friction='-1e-3'> is negative",
        ),
        ("revolute", lambda t: t.replace(_LIMIT, "", 1), "is revolute but has no <limit>"),
        ("prismatic", lambda t: t.replace(_LIMIT, "", 1), "is prismatic but has no <limit>"),
        ("revolute", lambda t: t.replace(' effort="100"', "", 1), "<limit> has no effort attribute"),
        ("revolute", lambda t: t.replace(' velocity="10"', "", 1), "<limit> has no velocity attribute"),
    ],
)
def test_bad_limits_and_dynamics(tmp_path, kind, edit, expected):
    text = edit(two_link(kind1=kind, axis1="0 0 1"))
    rest = reason_of(write(tmp_path, text))
    assert rest.startswith("joint 'j1' ") and expected in rest, rest


@pytest.mark.parametrize(("lower", "upper"), [("1", "1"), ("0", "0"), ("-0.5", "-0.5")])
def test_limits_that_leave_no_motion_are_a_warning(tmp_path, lower, upper):
    path = write(tmp_path, two_link().replace('lower="-3" upper="3"', f'lower="{lower}" upper="{upper}"', 1))
    warnings = [reason(w, path) for w in load_robot(path).warnings]
    assert any(w.startswith("joint 'j1' <limit") and "cannot move" in w and w.endswith("--lock j1") for w in warnings)


def test_missing_lower_and_upper_default_to_zero_as_in_urdf(tmp_path):
    """URDF makes lower and upper optional (0): such a joint loads, with the cannot-move warning."""
    path = write(tmp_path, two_link().replace(' lower="-3" upper="3"', "", 1))
    r = load_robot(path)
    assert (r.model.lowerPositionLimit[0], r.model.upperPositionLimit[0]) == (0.0, 0.0)
    assert any("cannot move" in w for w in r.warnings)


# --- masses and inertias ---------------------------------------------------------------------


@pytest.mark.parametrize("mass", [-2.0, -1e-9, -1e6])
def test_negative_mass(tmp_path, mass):
    rest = reason_of(write(tmp_path, two_link(mass2=mass)))
    assert rest.startswith(f"link 'l2' <inertial>: <mass value={mass:g}/> is negative; give a mass >= 0 kg")


@pytest.mark.parametrize(
    "inertia",
    [
        'ixx="0.01" ixy="0.05" ixz="0" iyy="0.01" iyz="0" izz="0.01"',  # eigenvalue 0.01 - 0.05 < 0
        'ixx="-0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"',
        'ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="-1e-3"',
    ],
)
def test_inertia_not_positive_definite(tmp_path, inertia):
    rest = reason_of(write(tmp_path, two_link(inertia2=inertia)))
    assert rest.startswith("link 'l2' <inertial>: <inertia> is not positive definite")


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        ({"mass2": 2e4}, "mass 20000 kg is implausible (above 10000 kg"),
        ({"mass2": 1e-12}, "mass 1e-12 kg is implausible (below 1e-09 kg"),
        ({"inertia2": INERTIA.replace('izz="0.01"', 'izz="3e6"')}, "kg m^2 are implausible (above 1e+06 kg m^2"),
        ({"inertia2": INERTIA.replace("0.01", "1e-12")}, "kg m^2 are implausible (below 1e-09 kg m^2"),
    ],
)
def test_implausible_magnitudes_are_warned_naming_the_link(tmp_path, kw, expected):
    path = write(tmp_path, two_link(**kw))
    warnings = [reason(w, path) for w in validate_urdf(path)]
    assert any(w.startswith("link 'l2' <inertial>: ") and expected in w for w in warnings), warnings
    plain = write(tmp_path, two_link(), "plain.urdf")
    assert not any("implausible" in w for w in validate_urdf(plain))


def test_massless_last_link_makes_M_singular(tmp_path):
    rest = reason_of(write(tmp_path, two_link(mass2=None)))
    assert rest.startswith("the mass matrix is singular: joint 'j2' moves no mass") and rest.endswith("--lock j2")


def _jacobi_scaled_min_eig(M: np.ndarray) -> float:
    """Smallest eigenvalue of D^-1/2 M D^-1/2 (D = diag M): scale-free, each joint on its own scale."""
    d = np.sqrt(np.diag(M))
    return float(np.linalg.eigvalsh(M / np.outer(d, d))[0])


def test_a_regular_M_with_one_huge_inertia_elsewhere_is_not_singular(tmp_path):
    """Link 1 turns about z with 1e7 kg m^2; joint 2 moves a 1 g link (M_22 ~ 1e-5): M is
    regular (the test's own scaled eigenvalue), though M_22 is 1e-12 of M's largest entry."""
    huge = INERTIA.replace('izz="0.01"', 'izz="1e7"')
    small = INERTIA.replace("0.01", "1e-6")
    path = write(tmp_path, two_link(axis1="0 0 1", inertia1=huge, mass2=1e-3, inertia2=small))
    r = load_robot(path)
    M = pin.crba(r.model, r.model.createData(), r.q_reference)
    assert M[1, 1] < 1e-10 * np.abs(M).max()  # a test against M's largest entry would call it singular
    assert _jacobi_scaled_min_eig(M) > 0.5
    np.linalg.cholesky(M)  # and positive definite


@pytest.mark.parametrize(
    ("kw", "joint_name", "link_name"),
    [
        ({"axis1": "0 0 1", "inertia1": INERTIA.replace('izz="0.01"', 'izz="1e7"'), "mass2": None}, "j2", "l2"),
        # a point mass on joint 2's own axis (z, through the centre of mass at 0 0 0.1): moves nothing
        ({"axis2": "0 0 1", "inertia2": 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'}, "j2", "l2"),
        ({"axis2": "0 0 1", "mass1": 1e4, "inertia2": 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'}, "j2", "l2"),
        (
            {"axis2": "1 2 3", "com2": "0.1 0.2 0.3", "inertia2": 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'},
            "j2",
            "l2",
        ),
        (
            {
                "axis2": "1 2 3",
                "com2": "0.1 0.2 0.3",
                "mass1": 1e-6,
                "inertia2": 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
            },
            "j2",
            "l2",
        ),
    ],
)
def test_a_singular_M_names_its_own_joint_whatever_the_rest_weighs(tmp_path, kw, joint_name, link_name):
    if "com2" in kw:  # a point mass on a skew axis: M_22 is rounding noise (1e-33), not exactly 0
        kw = dict(kw)
        com = kw.pop("com2")
        text = robot(
            link("base", None),
            joint("j1", "base", "l1"),
            link("l1", kw.pop("mass1", 1.0)),
            joint("j2", "l1", "l2", axis=kw.pop("axis2")),
            link("l2", 1.0, kw.pop("inertia2"), com=com),
        )
    else:
        text = two_link(**kw)
    path = write(tmp_path, text)
    rest = reason_of(path)
    assert rest.startswith(f"the mass matrix is singular: joint '{joint_name}' moves")
    assert f"give link '{link_name}' a mass" in rest
    model = pin.buildModelFromUrdf(str(path))
    M = pin.crba(model, model.createData(), pin.neutral(model))
    assert np.linalg.eigvalsh(M)[0] <= 1e-12 * np.abs(M).max()  # singular by the test's own reading


def test_check_mass_matrix_against_the_scaled_eigenvalue(tmp_path):
    """Regular exactly when the Jacobi-scaled M has a clearly positive eigenvalue, over arms whose
    masses span 12 orders of magnitude."""
    for i, (m1, m2) in enumerate([(1e6, 1e-6), (1e-6, 1e6), (1.0, 1.0), (1e3, 1e-3)]):
        i1 = INERTIA.replace("0.01", f"{0.01 * m1:g}")
        i2 = INERTIA.replace("0.01", f"{0.01 * m2:g}")
        path = write(tmp_path, two_link(mass1=m1, mass2=m2, inertia1=i1, inertia2=i2), f"arm{i}.urdf")
        model = pin.buildModelFromUrdf(str(path))
        q = pin.neutral(model)
        assert _jacobi_scaled_min_eig(pin.crba(model, model.createData(), q)) > 1e-3
        check_mass_matrix(model, q, str(path))  # no error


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
    assert any(reason(w, path).startswith("link 'l1' moved by joint 'j1' has no mass") for w in r.warnings)


def test_triangle_inequality_of_the_paper_arm_is_a_warning():
    # the paper's data: J_xx1 = 0.317 > J_yy1 + J_zz1 = 0.2829 and J_xx3 = 0.862 > 0.002 + 0.35,
    # while link 2 (0.14, 0.609, 0.626) is a possible body
    warnings = validate_urdf(PAPER_ARM)
    triangle = [w for w in warnings if "triangle" in w]
    assert len(triangle) == 2
    assert "'link1'" in triangle[0] and "'link3'" in triangle[1]


# --- the CLI --------------------------------------------------------------------------------


def test_cli_reports_bad_urdf_in_one_line(tmp_path, capsys):
    path = write(tmp_path, two_link(mass2=-1.0))
    line = cli_error(capsys, str(path), "--out", str(tmp_path / "out"))
    assert reason(line.removeprefix("gvc-sim: error: "), path).startswith("link 'l2' <inertial>: <mass value=-1/>")
    assert not (tmp_path / "out").exists()


def test_unknown_stock_name_lists_close_matches(capsys):
    line = cli_error(capsys, "pandda")
    assert "did you mean panda" in line


def test_floating_base_stock_robot_is_refused():
    assert "fixed-base" in error_of("talos")


def test_unresolvable_mesh_is_a_warning_not_an_error(tmp_path, capfd):
    text = two_link().replace(
        '<link name="l2">',
        '<link name="l2"><visual><geometry><mesh filename="package://nowhere/m.stl"/></geometry></visual>',
    )
    path = write(tmp_path, text)
    r = load_robot(path)
    assert r.nv == 2 and any(reason(w, path).startswith("geometry not loaded") and "m.stl" in w for w in r.warnings)
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")  # Pinocchio's own lines (fd 1 and 2) do not reach the user


@pytest.mark.parametrize("spec", ["x" * 5000, "x" * 5000 + ".urdf", "/" + "y/" * 3000 + "arm.urdf", "a\x00b.urdf"])
def test_a_name_the_system_cannot_look_up_is_one_line(spec):
    assert "no such file" in error_of(spec)


@pytest.mark.parametrize("mesh", ["garbage.stl", "/dev/zero", "."])
def test_an_unreadable_mesh_is_a_warning_with_the_loader_reason(tmp_path, capfd, mesh):
    (tmp_path / "garbage.stl").write_bytes(b"\x00\x01 not a mesh" * 10)
    filename = str(tmp_path / mesh) if not mesh.startswith("/") else mesh
    text = two_link().replace(
        '<link name="l2">', f'<link name="l2"><visual><geometry><mesh filename="{filename}"/></geometry></visual>'
    )
    path = write(tmp_path, text)
    (note,) = [reason(w, path) for w in load_robot(path).warnings if "geometry" in w]
    assert note.startswith("geometry not loaded (Could not load resource") and "From file" not in note
    assert capfd.readouterr() == ("", "")


_SECOND_INERTIAL = '<inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (_replace_first('<link name="l1">', f'<link name="l1">{_SECOND_INERTIAL}'), "link 'l1' has 2 <inertial>"),
        (
            _replace_first('<mass value="1.0"/>', '<mass value="1.0"/><mass value="2"/>'),
            "link 'l1' has 2 <inertial><mass>",
        ),
        (_replace_first(_INERTIAL_ORIGIN, _INERTIAL_ORIGIN * 2), "link 'l1' has 2 <inertial><origin>"),
        (_replace_first('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><axis xyz="1 0 0"/>'), "joint 'j1' has 2 <axis>"),
        (_replace_first(_LIMIT, _LIMIT * 3), "joint 'j1' has 3 <limit>"),
        (_replace_first('<child link="l1"/>', '<child link="l1"/><child link="l2"/>'), "joint 'j1' has 2 <child>"),
        (_replace_first(_JOINT_ORIGIN, _JOINT_ORIGIN * 2), "joint 'j1' has 2 <origin>"),
        (_replace_first('<mass value="1.0"/>', ""), "link 'l1' <inertial> (line 5) has no <mass>"),
        (_replace_first("<inertia " + INERTIA + "/>", ""), "link 'l1' <inertial> (line 5) has no <inertia>"),
        (
            _replace_first('<mass value="1.0"/>', "<mass/>"),
            "link 'l1' <inertial><mass> (line 5) has no value attribute",
        ),
        (_replace_first(' izz="0.01"', ""), "link 'l1' <inertial><inertia> (line 5) has no izz attribute"),
        (_replace_first(' ixy="0" ixz="0"', ""), "link 'l1' <inertial><inertia> (line 5) has no ixy, ixz attribute"),
        (_replace_first('<axis xyz="0 1 0"/>', "<axis/>"), "joint 'j1' <axis> (line 4) has no xyz attribute"),
        (_replace_first(_LIMIT, _LIMIT + "<mimic/>"), "joint 'j1' <mimic> (line 4) has no joint attribute"),
        (
            _replace_first(
                '<link name="l2">', '<link name="l2"><visual><geometry><cylinder radius="1"/></geometry></visual>'
            ),
            "link 'l2' <visual><geometry><cylinder> (line 7) has no length attribute",
        ),
        (
            _replace_first('<link name="l2">', '<link name="l2"><collision><geometry><mesh/></geometry></collision>'),
            "link 'l2' <collision><geometry><mesh> (line 7) has no filename attribute",
        ),
        (
            _replace_first('<link name="l2">', '<link name="l2"><visual><geometry/></visual>'),
            "link 'l2' <visual> number 1 (line 7) has <geometry> holding nothing",
        ),
        (
            _replace_first('<link name="l2">', '<link name="l2"><collision><origin xyz="0 0 0"/></collision>'),
            "link 'l2' <collision> number 1 (line 7) has no <geometry>",
        ),
        (
            _replace_first(
                '<link name="l2">', '<link name="l2"><visual><geometry><cone radius="1"/></geometry></visual>'
            ),
            "link 'l2' <visual> number 1 (line 7) has <geometry> holding cone",
        ),
        (
            _replace_first(
                '<link name="l2">',
                '<link name="l2"><visual><geometry><box size="1 1 1"/><sphere radius="1"/></geometry></visual>',
            ),
            "link 'l2' <visual> number 1 (line 7) has <geometry> holding box, sphere",
        ),
    ],
)
def test_an_element_a_parser_would_drop_or_misread(tmp_path, edit, expected):
    """Pinocchio's parser reads the first <inertial>, <axis>, ... and drops the others silently."""
    text = edit(two_link())
    assert text != two_link()
    rest = reason_of(write(tmp_path, text))
    assert rest.startswith(expected), rest


@pytest.mark.parametrize("name", ["j&#10;2", "j&#13;&#10;2", "a&#10;&#10;b"])
def test_a_name_with_a_line_break_keeps_the_error_on_one_line(tmp_path, name):
    text = two_link(mass2=None).replace('name="j2"', f'name="{name}"')
    rest = reason_of(write(tmp_path, text))  # reason() asserts one line
    assert rest.startswith("the mass matrix is singular")


@pytest.mark.parametrize(
    ("dtd", "edit"),
    [
        ('<!ENTITY m "1.0">', _replace_first('<mass value="1.0"/>', '<mass value="&m;"/>')),
        ('<!ENTITY l SYSTEM "file:///etc/hostname">', _replace_first('<link name="base"/>', '<link name="base"/>&l;')),
        ('<!ENTITY a "0"><!ENTITY b "&a;&a;">', _replace_first('ixy="0"', 'ixy="&a;"')),
    ],
)
def test_xml_entities_are_refused(tmp_path, dtd, edit):
    """lxml would expand them and Pinocchio's parser would not (it drops the <inertial> whose
    mass reads '&m;'): the two would simulate different robots."""
    body = edit(two_link()).split("\n", 1)[1]
    path = write(tmp_path, f'<?xml version="1.0"?>\n<!DOCTYPE robot [{dtd}]>\n{body}')
    assert reason_of(path).startswith("declares XML entities (")


def test_a_doctype_without_entities_is_fine(tmp_path):
    body = two_link().split("\n", 1)[1]
    assert load_robot(write(tmp_path, f'<?xml version="1.0"?>\n<!DOCTYPE robot>\n{body}')).nv == 2


@pytest.mark.parametrize(
    ("kw", "expected"),
    [
        ({"inertia2": 'ixx="1.7e308" ixy="1.7e308" ixz="0" iyy="1.7e308" iyz="0" izz="1.7e308"'}, "overflows"),
        ({"mass2": 1.7e308}, "too large to compute with (they overflow)"),
        ({"mass1": 1e300, "inertia1": INERTIA.replace("0.01", "1e300")}, None),  # huge but computable: warned
    ],
)
def test_magnitudes_near_overflow(tmp_path, kw, expected):
    import warnings

    path = write(tmp_path, two_link(**kw))
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no numpy RuntimeWarning on the way
        warnings.simplefilter("ignore", ValidationWarning)  # the robot's own, checked below
        if expected is None:
            assert any("implausible" in w for w in load_robot(path).warnings)
        else:
            assert expected in reason_of(path)
