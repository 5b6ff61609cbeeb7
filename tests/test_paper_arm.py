"""robots/yasukawa.urdf against the paper's numbers (Section 4) under the reading of robots/README.md."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from gvc_pin.dynamics import gravity, mass_matrix

import paper_arm
from conftest import YASUKAWA


@pytest.fixture(scope="module")
def urdf():
    return ET.parse(YASUKAWA).getroot()


def _floats(text):
    return [float(x) for x in text.split()]


@pytest.mark.parametrize("k", [1, 2, 3])
def test_link_parameters_equal_the_paper(urdf, k):
    inertial = urdf.find(f"./link[@name='link{k}']/inertial")
    assert float(inertial.find("mass").get("value")) == paper_arm.MASS[k - 1]
    origin = inertial.find("origin")
    assert _floats(origin.get("xyz")) == list(paper_arm.COM[k])
    assert _floats(origin.get("rpy")) == [0.0, 0.0, 0.0]
    xx, yy, zz, xy, xz, yz = paper_arm.J[k]
    i = {a: float(v) for a, v in inertial.find("inertia").attrib.items()}
    assert (i["ixx"], i["iyy"], i["izz"]) == (xx, yy, zz)
    assert (i["ixy"], i["ixz"], i["iyz"]) == (-xy, -xz, -yz)


def test_joints_follow_modified_dh(urdf):
    joints = {j.get("name"): j for j in urdf.findall("joint")}
    for k, (alpha, a, d) in enumerate(paper_arm.DH, start=1):
        j = joints[f"joint{k}"]
        assert j.get("type") == "revolute"
        assert _floats(j.find("axis").get("xyz")) == [0.0, 0.0, 1.0]
        assert _floats(j.find("origin").get("xyz")) == pytest.approx([a, 0.0, d], abs=0)
        assert _floats(j.find("origin").get("rpy")) == pytest.approx([alpha, 0.0, 0.0], abs=1e-15)


def test_mass_matrix_equals_the_dh_derivation(yasukawa, rng):
    data = yasukawa.model.createData()
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(mass_matrix(yasukawa.model, data, q), paper_arm.mass_matrix(q), rtol=0, atol=1e-12)


def test_gravity_equals_the_gradient_of_the_potential_energy(yasukawa, rng):
    data = yasukawa.model.createData()
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(gravity(yasukawa.model, data, q), paper_arm.gravity(q), rtol=0, atol=1e-6)


def test_gravity_points_down_the_base_z_axis(yasukawa):
    np.testing.assert_array_equal(yasukawa.model.gravity.linear, [0.0, 0.0, -9.81])
    assert pin.computeTotalMass(yasukawa.model) == pytest.approx(sum(paper_arm.MASS))
