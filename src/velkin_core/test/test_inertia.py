"""The inertia of the whole URDF tree: the lumping formulas, and g(q), RNEA, M(q) and C q_dot of a chain that
carries bodies off it (fixed camera, sensor, flange; a gripper with movable and mimic fingers) against
Pinocchio's full model with the joints off the chain held (at zero, or at given positions)."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from velkin_core import Inertial, VelkinError, load_robot
from velkin_core.dynamics import coriolis_matrix, coriolis_torques, gravity_torques, mass_matrix, rnea
from velkin_core.inertia import combine_inertials, parallel_axis, rotate_inertia, transform_inertial
from velkin_core.se3 import rot_z, transform

URDF = (Path(__file__).parent / "data" / "arm_with_gripper.urdf").read_text()
CHAIN = ("j1", "j2", "j3", "j4", "j5", "j6")
BRANCH = ("left_finger_joint", "left_finger_inner_joint", "right_jaw_joint")
RNG = np.random.default_rng(20261215)


# --- the formulas --------------------------------------------------------------------------------


def test_parallel_axis_of_a_point_mass_is_m_r_squared_about_the_axes_across_it():
    np.testing.assert_allclose(parallel_axis(2.0, np.zeros((3, 3)), [0.0, 0.0, 0.5]), np.diag([0.5, 0.5, 0.0]), atol=0)
    I = np.diag([1.0, 2.0, 3.0])
    np.testing.assert_allclose(parallel_axis(1.0, I, [1.0, 1.0, 0.0]), I + [[1, -1, 0], [-1, 1, 0], [0, 0, 2]], atol=1e-15)


def test_combined_rod_halves_are_the_whole_rod():
    # two 1 kg rods of 1 m along x, about their own centres m l^2 / 12 across: one 2 kg rod of 2 m, 2 * 4 / 12 across.
    half = np.diag([0.0, 1.0, 1.0]) / 12.0
    whole = combine_inertials([Inertial(1.0, np.array([-0.5, 0, 0]), half), Inertial(1.0, np.array([0.5, 0, 0]), half)])
    assert whole.mass == 2.0
    np.testing.assert_allclose(whole.com, 0.0, atol=0)
    np.testing.assert_allclose(whole.inertia, np.diag([0.0, 8.0, 8.0]) / 12.0, atol=1e-15)
    assert combine_inertials([]) is None


def test_transform_inertial_moves_the_com_and_turns_the_tensor():
    body = Inertial(3.0, np.array([0.1, 0.0, 0.0]), np.diag([1.0, 2.0, 3.0]))
    moved = transform_inertial(body, transform(rot_z(np.pi / 2), [0.0, 0.0, 1.0]))
    np.testing.assert_allclose(moved.com, [0.0, 0.1, 1.0], atol=1e-15)
    np.testing.assert_allclose(moved.inertia, np.diag([2.0, 1.0, 3.0]), atol=1e-15)
    np.testing.assert_allclose(rotate_inertia(rot_z(np.pi / 2), body.inertia), moved.inertia, atol=0)


# --- the tree against Pinocchio ------------------------------------------------------------------


@pytest.fixture(scope="module")
def oracle():
    """Pinocchio's model of the whole tree (every joint its own, the mimic one included) and its data."""
    model = pin.buildModelFromXML(URDF)
    return model, model.createData()


def full(model, chain_values, others=None):
    """A Pinocchio configuration (or velocity) vector: the chain joints at chain_values, the others as given, else 0."""
    x = np.zeros(model.nv)
    for name, value in {**dict(zip(CHAIN, chain_values)), **(others or {})}.items():
        x[model.joints[model.getJointId(name)].idx_v] = value
    return x


def chain_rows(model):
    return [model.joints[model.getJointId(name)].idx_v for name in CHAIN]


def expected_mimic(left):
    return -0.5 * left + 0.004  # the URDF's <mimic multiplier="-0.5" offset="0.004"/>


CASES = {
    "fingers at zero": ({}, {"left_finger_inner_joint": expected_mimic(0.0)}),
    "fingers open": (
        {"left_finger_joint": 0.03, "right_jaw_joint": -0.6},
        {"left_finger_joint": 0.03, "right_jaw_joint": -0.6, "left_finger_inner_joint": expected_mimic(0.03)},
    ),
    "mimic given": (
        {"left_finger_joint": 0.01, "left_finger_inner_joint": 0.015, "right_jaw_joint": 0.4},
        {"left_finger_joint": 0.01, "left_finger_inner_joint": 0.015, "right_jaw_joint": 0.4},
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_gravity_rnea_mass_matrix_and_coriolis_equal_pinocchios_full_tree(oracle, case):
    model, data = oracle
    given, held = CASES[case]
    robot = load_robot(URDF, tip="tool0").with_branch_positions(given)
    assert robot.joint_names == CHAIN
    rows = chain_rows(model)
    for _ in range(5):
        q, qd, qdd = RNG.uniform(-np.pi, np.pi, 6), RNG.normal(size=6), RNG.normal(size=6)
        Q, V, A = full(model, q, held), full(model, qd), full(model, qdd)
        np.testing.assert_allclose(gravity_torques(robot, q), pin.computeGeneralizedGravity(model, data, Q)[rows], rtol=0, atol=1e-10)
        np.testing.assert_allclose(rnea(robot, q, qd, qdd), pin.rnea(model, data, Q, V, A)[rows], rtol=0, atol=1e-10)
        M = np.triu(pin.crba(model, data, Q))
        np.testing.assert_allclose(mass_matrix(robot, q), (M + np.triu(M, 1).T)[np.ix_(rows, rows)], rtol=0, atol=1e-10)
        coriolis = pin.rnea(model, data, Q, V, np.zeros(model.nv)) - pin.computeGeneralizedGravity(model, data, Q)
        np.testing.assert_allclose(coriolis_torques(robot, q, qd), coriolis[rows], rtol=0, atol=1e-10)
        np.testing.assert_allclose(coriolis_matrix(robot, q, qd) @ qd, coriolis[rows], rtol=0, atol=1e-10)


def test_every_body_the_joints_move_is_carried_once(oracle):
    # Pinocchio's body of joint k holds the links fixed to it; the base's (the lamp) is carried by no joint.
    model, _ = oracle
    robot = load_robot(URDF, tip="tool0")
    carried = sum(j.inertial.mass for j in robot.joints)
    assert carried == pytest.approx(sum(model.inertias[k].mass for k in range(1, model.njoints)), abs=1e-12)
    assert carried == pytest.approx(20.09, abs=1e-12)  # the URDF's masses, less base_link and lamp


# --- with_branch_positions -----------------------------------------------------------------------


def test_branch_joint_names_are_the_movable_joints_the_chain_carries():
    robot = load_robot(URDF, tip="tool0")
    assert robot.branch_joint_names == BRANCH
    assert load_robot(URDF, tip="link3").branch_joint_names == ("j4", "j5", "j6") + BRANCH  # the rest of the arm hangs there
    assert load_robot("ur5e").branch_joint_names == ()


def test_with_branch_positions_is_cached_and_returns_self_when_nothing_moves():
    robot = load_robot(URDF, tip="tool0")
    assert robot.with_branch_positions({}) is robot
    assert robot.with_branch_positions({"left_finger_joint": 0.0, "left_finger_inner_joint": 0.004}) is robot
    opened = robot.with_branch_positions({"left_finger_joint": 0.02})
    assert opened is not robot and opened.with_branch_positions({"left_finger_joint": 0.02}) is opened
    assert robot.with_branch_positions({"left_finger_joint": np.float64(0.02)}) is opened
    assert opened.branch_joint_names == BRANCH and opened.frames.keys() == robot.frames.keys()
    np.testing.assert_array_equal(opened.with_branch_positions({}).joints[5].inertial.com, robot.joints[5].inertial.com)
    assert not np.array_equal(opened.joints[5].inertial.com, robot.joints[5].inertial.com)
    for a, b in zip(opened.joints[:5], robot.joints[:5]):  # the fingers hang from link6 only
        assert a.inertial.mass == b.inertial.mass
        np.testing.assert_array_equal(a.inertial.com, b.inertial.com)


@pytest.mark.parametrize(
    "positions, words",
    [
        ({"j3": 0.1}, ["'j3'", "not movable joints off the chain", "left_finger_joint"]),
        ({"left_finger_joint": float("nan")}, ["'left_finger_joint'", "finite"]),
        ({"right_jaw_joint": "open"}, ["'right_jaw_joint'", "'open'"]),
        ([0.1, 0.2], ["mapping"]),
    ],
)
def test_bad_branch_positions_name_the_joint(positions, words):
    with pytest.raises(VelkinError) as e:
        load_robot(URDF, tip="tool0").with_branch_positions(positions)
    assert all(w in str(e.value) for w in words), str(e.value)


def test_a_robot_without_branches_refuses_branch_positions():
    robot = load_robot("ur5e")
    assert robot.with_branch_positions({}) is robot
    with pytest.raises(VelkinError, match="'finger'.*none"):
        robot.with_branch_positions({"finger": 0.0})


# --- the URDF's joints off the chain -------------------------------------------------------------


def small_tree(branch_joint):
    """A one-joint chain a -> b -> tip whose link b carries a 2 kg body c by ``branch_joint`` (the XML of joint b -> c)."""
    body = '<inertial><origin xyz="0 0.1 0"/><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.3"/></inertial>'
    return (
        '<robot name="t"><link name="a"/><link name="b"/><link name="tip"/>' f'<link name="c">{body}</link>'
        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>'
        '<joint name="to_tip" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>'
        f"{branch_joint}</robot>"
    )


def test_floating_and_planar_joints_off_the_chain_hold_their_body_at_the_origin():
    fixed = load_robot(small_tree('<joint name="f" type="fixed"><parent link="b"/><child link="c"/><origin xyz="0.2 0 0" rpy="0 0 1"/></joint>'), tip="tip")
    for jtype in ("floating", "planar"):
        held = load_robot(small_tree(f'<joint name="f" type="{jtype}"><parent link="b"/><child link="c"/><origin xyz="0.2 0 0" rpy="0 0 1"/></joint>'), tip="tip")
        assert held.branch_joint_names == ()
        a, b = held.joints[0].inertial, fixed.joints[0].inertial
        assert a.mass == b.mass == 2.0
        np.testing.assert_allclose(a.com, b.com, atol=0)
        np.testing.assert_allclose(a.inertia, b.inertia, atol=0)


@pytest.mark.parametrize(
    "joints, words",
    [
        ('<joint name="g" type="revolute"><parent link="b"/><child link="c"/><axis xyz="0 0 0"/></joint>', ["'g'", "axis", "non-zero"]),
        ('<joint name="g" type="prismatic"><parent link="b"/><child link="c"/><mimic multiplier="2"/></joint>', ["'g'", "<mimic>", "'joint'"]),
        ('<joint name="g" type="prismatic"><parent link="b"/><child link="c"/><mimic joint="h" multiplier="x"/></joint>', ["'g'", "multiplier"]),
        (
            '<joint name="g" type="prismatic"><parent link="b"/><child link="c"/><mimic joint="h"/></joint>'
            '<link name="d"/><joint name="h" type="prismatic"><parent link="c"/><child link="d"/><mimic joint="g"/></joint>',
            ["'g'", "'h'", "loop"],
        ),
    ],
)
def test_malformed_joints_off_the_chain_are_named(joints, words):
    with pytest.raises(VelkinError) as e:
        load_robot(small_tree(joints), tip="tip")
    assert all(w in str(e.value) for w in words), str(e.value)


def test_a_mimic_of_a_chain_joint_is_held_at_its_offset():
    robot = load_robot(small_tree('<joint name="g" type="prismatic"><parent link="b"/><child link="c"/><axis xyz="1 0 0"/>'
                                  '<mimic joint="j" multiplier="3" offset="0.25"/></joint>'), tip="tip")
    assert robot.branch_joint_names == ("g",)
    np.testing.assert_allclose(robot.joints[0].inertial.com, [0.25, 0.1, 0.0], atol=1e-15)
    np.testing.assert_allclose(robot.with_branch_positions({"g": -0.1}).joints[0].inertial.com, [-0.1, 0.1, 0.0], atol=1e-15)
