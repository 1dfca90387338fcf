"""load_robot: built-in names, DH YAML files (standard and modified), chain selection, and bad input."""

import math

import numpy as np
import pytest
import yaml

from velkin_core import Robot, VelkinError, fk, jacobian, link_poses, load_robot
from velkin_core.robots.builtins import BUILTINS
from velkin_core.se3 import rot_x, rot_z, transform, xyz_rpy

RNG = np.random.default_rng(7)


def reference_fk(doc, q):
    """Product of DH matrices written out from the convention's definition (Spong eq. 3.10 / Craig eq. 3.6)."""
    T = np.eye(4)
    for row, qi in zip(doc["joints"], q):
        prismatic = row.get("type", "revolute") == "prismatic"
        theta = row["theta"] + (0.0 if prismatic else qi)
        d = row["d"] + (qi if prismatic else 0.0)
        Rz_d = transform(rot_z(theta), [0, 0, d])
        Rx_a = transform(rot_x(row["alpha"]), [row["a"], 0, 0])
        T = T @ (Rz_d @ Rx_a if doc.get("convention", "standard") == "standard" else Rx_a @ Rz_d)
    tool = doc.get("tool")
    return T if tool is None else T @ xyz_rpy(tool["xyz"], tool["rpy"])


def test_the_builtins_are_the_ones_the_issue_lists():
    assert set(BUILTINS) == {"planar2r", "planar3r", "scara", "stanford", "elbow", "puma560", "ur5e", "panda"}


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_every_builtin_loads_and_matches_its_dh_table(name):
    doc = BUILTINS[name]
    r = load_robot(name)
    assert isinstance(r, Robot) and r.name == name
    assert r.joint_names == tuple(row["name"] for row in doc["joints"])
    assert r.is_revolute.tolist() == [row["type"] == "revolute" for row in doc["joints"]]
    for q in RNG.uniform(-np.pi, np.pi, (5, r.n)):
        np.testing.assert_allclose(fk(r, q), reference_fk(doc, q), atol=1e-12)


def test_builtin_limits_are_loaded():
    r = load_robot("panda")
    assert r.lower[3] == -3.0718 and r.upper[3] == -0.0698 and r.velocity_limits[6] == 2.61 and r.effort_limits[0] == 87.0
    assert np.all(np.isinf(load_robot("planar2r").upper))


STANDARD_YAML = """
name: rpr
convention: standard
joints:
  - {name: j1, type: revolute, a: 0.0, alpha: -1.5707963267948966, d: 0.5, theta: 0.1,
     limits: {lower: -3.0, upper: 3.0, velocity: 2.0, effort: 50.0},
     mass: 2.5, com: [0.0, 0.1, -0.2], inertia: [0.1, 0.2, 0.3, 0.01, 0.02, 0.03]}
  - {name: j2, type: prismatic, a: 0.0, alpha: 1.5707963267948966, d: 0.2, theta: 0.0,
     limits: {lower: 0.0, upper: 0.8}}
  - {name: j3, type: revolute, a: 0.3, alpha: 0.0, d: 0.0, theta: 0.0}
tool: {xyz: [0.0, 0.0, 0.1], rpy: [0.0, 1.5707963267948966, 0.0]}
"""

MODIFIED_YAML = """
name: craig3r
convention: modified
joints:
  - {name: j1, a: 0.0, alpha: 0.0, d: 0.0, theta: 0.0}
  - {name: j2, a: 0.1, alpha: -1.5707963267948966, d: 0.05, theta: 0.0}
  - {name: j3, a: 0.4, alpha: 0.0, d: 0.0, theta: 0.2}
"""


ONE_JOINT = "joints:\n  - {name: j1, a: 0.5, alpha: 0.3, d: 0.1, theta: 0.0}\n"


def test_dh_yaml_frames_fixed_to_a_link_or_the_base(tmp_path):
    r = load_robot(write(tmp_path, ONE_JOINT + "frames:\n  cam: {link: link1, xyz: [0.1, 0, 0.2], rpy: [0, 0.5, 0]}\n  mount: {link: base_link}\n"))
    assert r.frames["mount"][0] == 0 and r.frames["cam"][0] == 1
    q = [0.7]
    np.testing.assert_allclose(fk(r, q, "cam"), fk(r, q, "link1") @ xyz_rpy([0.1, 0, 0.2], [0, 0.5, 0]), atol=1e-15)
    np.testing.assert_allclose(fk(r, q, "mount"), np.eye(4), atol=0)
    assert load_robot(r, tip="cam").tip == "cam"


def write(tmp_path, text, name="robot.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def test_standard_dh_yaml_with_tool_limits_and_inertials(tmp_path):
    doc = yaml.safe_load(STANDARD_YAML)
    r = load_robot(write(tmp_path, STANDARD_YAML))
    assert r.name == "rpr" and r.joint_names == ("j1", "j2", "j3") and r.is_revolute.tolist() == [True, False, True]
    for q in RNG.uniform(-1, 1, (10, 3)):
        np.testing.assert_allclose(fk(r, q), reference_fk(doc, q), atol=1e-12)
    np.testing.assert_allclose(r.tool, xyz_rpy([0, 0, 0.1], [0, math.pi / 2, 0]), atol=1e-15)
    np.testing.assert_array_equal(r.lower, [-3.0, 0.0, -np.inf])
    np.testing.assert_array_equal(r.upper, [3.0, 0.8, np.inf])
    np.testing.assert_array_equal(r.velocity_limits, [2.0, np.inf, np.inf])
    I = r.joints[0].inertial
    assert I.mass == 2.5 and r.joints[1].inertial is None
    np.testing.assert_array_equal(I.com, [0.0, 0.1, -0.2])
    np.testing.assert_array_equal(I.inertia, [[0.1, 0.01, 0.02], [0.01, 0.2, 0.03], [0.02, 0.03, 0.3]])


def test_modified_dh_yaml(tmp_path):
    r = load_robot(write(tmp_path, MODIFIED_YAML, "craig.yml"))
    assert r.name == "craig3r" and r.n == 3
    for q in RNG.uniform(-np.pi, np.pi, (10, 3)):
        np.testing.assert_allclose(fk(r, q), reference_fk(yaml.safe_load(MODIFIED_YAML), q), atol=1e-12)
    # Craig's convention: joint 2's axis is x1-rotated by alpha_1 = -pi/2, so at q = 0 it points along +y.
    np.testing.assert_allclose(jacobian(r, np.zeros(3), "space")[3:, 1], [0, 1, 0], atol=1e-15)


def test_standard_and_modified_tables_of_the_same_arm_agree(tmp_path):
    # planar 2R, L1 = L2 = 1: standard rows (a_i) vs modified rows (a_{i-1}) plus a tool along x.
    std = load_robot("planar2r")
    mod = load_robot(write(tmp_path, """
convention: modified
joints:
  - {name: joint1, a: 0.0, alpha: 0.0, d: 0.0, theta: 0.0}
  - {name: joint2, a: 1.0, alpha: 0.0, d: 0.0, theta: 0.0}
tool: {xyz: [1.0, 0.0, 0.0], rpy: [0.0, 0.0, 0.0]}
"""))
    q = RNG.uniform(-np.pi, np.pi, (20, 2))
    np.testing.assert_allclose(fk(mod, q), fk(std, q), atol=1e-12)
    np.testing.assert_allclose(jacobian(mod, q), jacobian(std, q), atol=1e-12)


@pytest.mark.parametrize(
    "text, words",
    [
        ("joints: [ {name: j1, a: 0", ["malformed YAML"]),
        ("joints:\n  - {name: elbow, a: 0.0, alpha: 0.0, theta: 0.0}\n", ["'elbow'", "'d'", "missing"]),
        ("joints:\n  - {name: elbow, a: 0.0, alpha: zero, d: 0.0, theta: 0.0}\n", ["'elbow'", "'alpha'", "number"]),
        ("joints:\n  - {name: elbow, a: .nan, alpha: 0.0, d: 0.0, theta: 0.0}\n", ["'elbow'", "'a'", "finite"]),
        ("joints:\n  - {name: elbow, a: 0, alpha: 0, d: 0, theta: 0, limits: {lower: low}}\n", ["'elbow'", "lower"]),
        ("joints:\n  - {name: elbow, a: 0, alpha: 0, d: 0, theta: 0, mass: -1}\n", ["'elbow'", "'mass'"]),
        ("joints:\n  - {name: elbow, a: 0, alpha: 0, d: 0, theta: 0, mass: 1, com: [0, 0]}\n", ["'elbow'", "'com'"]),
        ("joints:\n  - {name: elbow, type: spherical, a: 0, alpha: 0, d: 0, theta: 0}\n", ["'elbow'", "spherical"]),
        ("convention: craig\njoints:\n  - {name: j1, a: 0, alpha: 0, d: 0, theta: 0}\n", ["'craig'", "standard", "modified"]),
        ("joints: []\n", ["'joints'"]),
        ("- just\n- a list\n", ["mapping"]),
        (ONE_JOINT + "frames: [cam]\n", ["'frames'", "mapping"]),
        (ONE_JOINT + "frames: {cam: {link: link9}}\n", ["frames.cam", "link9", "'link1'"]),
        (ONE_JOINT + "frames: {cam: {link: link1, xyz: [0, 0]}}\n", ["frames.cam.xyz", "3 numbers"]),
        (ONE_JOINT + "frames: {cam: {link: link1, rpy: [0, 0, x]}}\n", ["frames.cam.rpy", "number"]),
        (ONE_JOINT + "frames: {cam: {link: link1, pose: [0]}}\n", ["frames.cam", "pose"]),
        (ONE_JOINT + "frames: {link1: {link: base_link}}\n", ["frames.link1", "already"]),
        (ONE_JOINT + "frames: {tool0: {link: link1}}\n", ["frames.tool0", "already"]),
    ],
)
def test_bad_dh_yaml_names_the_file_joint_and_field(tmp_path, text, words):
    path = write(tmp_path, text, "bad.yaml")
    with pytest.raises(VelkinError) as e:
        load_robot(path)
    msg = str(e.value)
    assert all(w in msg for w in words), msg
    if words == ["malformed YAML"]:
        assert "bad.yaml" in msg


def test_unknown_builtin_lists_the_builtins():
    with pytest.raises(VelkinError) as e:
        load_robot("ur6")
    assert "'ur6'" in str(e.value) and all(name in str(e.value) for name in BUILTINS)


@pytest.mark.parametrize("spec", [None, 3, "", "   "])
def test_non_spec_values_are_refused(spec):
    with pytest.raises(VelkinError, match="robot"):
        load_robot(spec)


def test_unreadable_path_names_the_path(tmp_path):
    missing = str(tmp_path / "nope.yaml")
    with pytest.raises(VelkinError, match="nope.yaml"):
        load_robot(missing)
    with pytest.raises(VelkinError, match="cannot read"):
        load_robot(str(tmp_path / "nope.urdf"))


def test_select_chain_by_tip_on_a_builtin():
    full = load_robot("ur5e")
    part = load_robot("ur5e", tip="link3")
    assert part.joint_names == full.joint_names[:3] and part.tip == "link3" and part.base == "base_link"
    q = RNG.uniform(-np.pi, np.pi, 6)
    np.testing.assert_allclose(fk(part, q[:3]), link_poses(full, q)[3], atol=1e-12)
    # the prefix's Jacobian is the full Jacobian of link3 with the wrist columns dropped
    np.testing.assert_allclose(jacobian(part, q[:3]), jacobian(full, q, link="link3")[:, :3], atol=1e-12)
    assert "link4" not in part.frames and set(part.frames) == {"base_link", "link1", "link2", "link3", "shoulder_link", "upper_arm_link", "forearm_link"}


def test_select_chain_errors():
    with pytest.raises(VelkinError, match="'wrist'.*known"):
        load_robot("ur5e", tip="wrist")
    with pytest.raises(VelkinError, match="'base_link'.*fixed to the base"):
        load_robot("ur5e", tip="base_link")
    with pytest.raises(VelkinError, match="base: 'world'"):
        load_robot("ur5e", base="world")


def test_a_robot_passes_through_and_can_be_cut():
    r = load_robot("panda")
    assert load_robot(r) is r
    assert load_robot(r, tip="link2").n == 2


@pytest.mark.parametrize("q, words", [([0.0] * 5, ["6 values", "wrist_3_joint"]), ([0, 0, 0, np.nan, 0, 0], ["wrist_1_joint"]), ([0, np.inf, 0, 0, 0, 0], ["shoulder_lift_joint"])])
def test_bad_q_on_a_loaded_robot_names_the_joints(q, words):
    with pytest.raises(VelkinError) as e:
        jacobian(load_robot("ur5e"), q)
    assert all(w in str(e.value) for w in words), str(e.value)
