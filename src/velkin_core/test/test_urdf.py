"""URDF loading: joint types, origins, axes, limits, inertials, trees, fixed-joint merging, bad input,
and the hand-written ur5e.urdf against the DH built-in."""

import math
import time
from pathlib import Path

import numpy as np
import pytest

import velkin_core
from velkin_core import Resolver, VelkinError, fk, jacobian, link_poses, load_robot
from velkin_core.robots.builtins import BUILTINS
from velkin_core.se3 import rot_x, rot_y, rot_z, so3_exp, transform, xyz_rpy
from velkin_core.urdf import robot_from_urdf

UR5E_URDF = Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf"
RNG = np.random.default_rng(20240611)


def urdf(*parts, name="test"):
    return f'<robot name="{name}">' + "".join(parts) + "</robot>"


def link(name, inertial=""):
    return f'<link name="{name}">{inertial}</link>'


def joint(name, parent, child, type="revolute", xyz="0 0 0", rpy="0 0 0", axis="0 0 1", extra=""):
    axis_el = f'<axis xyz="{axis}"/>' if axis is not None else ""
    return (
        f'<joint name="{name}" type="{type}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}" rpy="{rpy}"/>{axis_el}{extra}</joint>'
    )


def inertial(mass, xyz="0 0 0", rpy="0 0 0", ixx=0, iyy=0, izz=0, ixy=0, ixz=0, iyz=0):
    return (
        f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="{ixy}" ixz="{ixz}" iyy="{iyy}" iyz="{iyz}" izz="{izz}"/></inertial>'
    )


def two_link(j2_type="revolute", j2_axis="0 0 1", j2_extra=""):
    return urdf(
        link("base"), link("l1"), link("l2"),
        joint("j1", "base", "l1", xyz="0 0 0.3"),
        joint("j2", "l1", "l2", type=j2_type, xyz="0.5 0 0", axis=j2_axis, extra=j2_extra),
    )


# --- ur5e.urdf against the DH built-in ---------------------------------------------------------

UR_DH = [(0.0, math.pi / 2, 0.1625), (-0.425, 0.0, 0.0), (-0.3922, 0.0, 0.0), (0.0, math.pi / 2, 0.1333), (0.0, -math.pi / 2, 0.0997), (0.0, 0.0, 0.0996)]
UR_MASS = [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
UR_COM = [(0, -0.02561, 0.00193), (0.2125, 0, 0.11336), (0.15, 0.0, 0.0265), (0, -0.0018, 0.01634), (0, 0.0018, 0.01634), (0, 0, -0.001159)]


@pytest.fixture(scope="module")
def ur5e_pair():
    return load_robot("ur5e"), load_robot(str(UR5E_URDF))


def test_ur5e_urdf_names_limits_and_ends_match_the_builtin(ur5e_pair):
    dh, ur = ur5e_pair
    assert ur.name == "ur5e" and ur.base == "base_link" and ur.tip == "tool0"
    assert ur.joint_names == dh.joint_names
    assert [j.link for j in ur.joints] == ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]
    for attr in ("lower", "upper", "velocity_limits", "effort_limits"):
        np.testing.assert_allclose(getattr(ur, attr), getattr(dh, attr), rtol=0, atol=1e-15)


def test_ur5e_urdf_fk_and_jacobians_equal_the_dh_model(ur5e_pair):
    dh, ur = ur5e_pair
    q = RNG.uniform(-2 * np.pi, 2 * np.pi, (500, 6))
    np.testing.assert_allclose(fk(ur, q), fk(dh, q), rtol=0, atol=1e-9)
    for frame in ("base", "tool", "space"):
        np.testing.assert_allclose(jacobian(ur, q, frame), jacobian(dh, q, frame), rtol=0, atol=1e-9)
    for qi in q[:20]:  # the single-configuration path too
        np.testing.assert_allclose(fk(ur, qi), fk(dh, qi), rtol=0, atol=1e-9)
        np.testing.assert_allclose(jacobian(ur, qi, "tool"), jacobian(dh, qi, "tool"), rtol=0, atol=1e-9)


def test_ur5e_urdf_link_frames_are_dh_frames_up_to_the_documented_fixed_offset(ur5e_pair):
    # ur5e.urdf header: DH frame i = link i * Tx(a_i) Rx(alpha_i).
    dh, ur = ur5e_pair
    for q in RNG.uniform(-np.pi, np.pi, (20, 6)):
        dh_frames = link_poses(dh, q)
        for i, (a, alpha, _) in enumerate(UR_DH, start=1):
            np.testing.assert_allclose(fk(ur, q, ur.joints[i - 1].link) @ transform(rot_x(alpha), [a, 0, 0]), dh_frames[i], atol=1e-12)


def test_the_builtin_names_every_ur5e_urdf_link_frame_and_keeps_its_dh_names(ur5e_pair):
    # a UR driver's TwistStamped in wrist_2_link or tool0 means the URDF's frame, in the DH built-in too
    dh, ur = ur5e_pair
    assert set(ur.frames) <= set(dh.frames) and {f"link{i}" for i in range(1, 7)} <= set(dh.frames)
    resolve_dh, resolve_ur = Resolver(dh, limits=False), Resolver(ur, limits=False)
    for q in RNG.uniform(-np.pi, np.pi, (10, 6)):
        for name in ur.frames:
            assert dh.frame(name)[0] == ur.frame(name)[0], name
            np.testing.assert_allclose(fk(dh, q, name), fk(ur, q, name), rtol=0, atol=1e-12, err_msg=name)
        xi = RNG.normal(size=6)
        np.testing.assert_allclose(resolve_dh.step(q, xi, 0.01, frame="wrist_2_link").qdot, resolve_ur.step(q, xi, 0.01, frame="wrist_2_link").qdot, atol=1e-9)


def test_ur5e_urdf_inertials_are_the_published_masses_and_coms(ur5e_pair):
    # COM in the base frame, from the URDF link frame, equals the UR table's COM placed in DH frame i.
    dh, ur = ur5e_pair
    assert [j.inertial.mass for j in ur.joints] == UR_MASS
    q = RNG.uniform(-np.pi, np.pi, 6)
    dh_frames = link_poses(dh, q)
    for i, j in enumerate(ur.joints, start=1):
        com_base = fk(ur, q, j.link) @ np.append(j.inertial.com, 1.0)
        np.testing.assert_allclose(com_base, dh_frames[i] @ np.append(UR_COM[i - 1], 1.0), atol=1e-12)
        np.testing.assert_allclose(j.inertial.inertia, j.inertial.inertia.T, atol=0)
    # the upper arm's tensor (ur_description values, DH-aligned axes; the link is DH-aligned too)
    np.testing.assert_allclose(np.diag(ur.joints[1].inertial.inertia), [0.01505885, 0.33388086, 0.33247207])
    # the shoulder link is turned by Rx(pi/2) from DH frame 1: its DH-axes tensor comes back unrotated
    I_dh = rot_x(math.pi / 2).T @ ur.joints[0].inertial.inertia @ rot_x(math.pi / 2)
    np.testing.assert_allclose(np.diag(I_dh), [0.00700210, 0.00648091, 0.00657286], atol=1e-15)
    assert I_dh[1, 2] == pytest.approx(0.00049994, abs=1e-15)


# --- joint types, origins, axes, limits --------------------------------------------------------


def test_origin_xyz_rpy_then_rotation_about_the_axis():
    xyz, rpy = [0.1, -0.2, 0.3], [0.4, -0.5, 0.6]
    r = robot_from_urdf(urdf(link("a"), link("b"), joint("j", "a", "b", xyz="0.1 -0.2 0.3", rpy="0.4 -0.5 0.6")))
    for q in (0.0, 0.7, -2.0):
        np.testing.assert_allclose(fk(r, [q]), xyz_rpy(xyz, rpy) @ transform(rot_z(q)), atol=1e-15)


def test_origin_and_axis_defaults():
    # no <origin>: identity; no <axis>: x (URDF default).
    doc = urdf(link("a"), link("b"), '<joint name="j" type="revolute"><parent link="a"/><child link="b"/></joint>')
    r = robot_from_urdf(doc)
    np.testing.assert_allclose(fk(r, [0.3]), transform(rot_x(0.3)), atol=1e-15)


@pytest.mark.parametrize("axis", ["0 0 -1", "0 0 -2.5"])
def test_negative_axis_is_the_flipped_axis_with_negated_q(axis):
    pos, neg = robot_from_urdf(two_link()), robot_from_urdf(two_link(j2_axis=axis))
    for q in RNG.uniform(-3, 3, (10, 2)):
        flipped = q * [1, -1]
        np.testing.assert_allclose(fk(neg, q), fk(pos, flipped), atol=1e-12)
        np.testing.assert_allclose(jacobian(neg, q), jacobian(pos, flipped) * [1, -1], atol=1e-12)


def test_non_unit_axis_is_normalised():
    raw, unit = robot_from_urdf(two_link(j2_axis="0 3 4")), robot_from_urdf(two_link(j2_axis="0 0.6 0.8"))
    np.testing.assert_allclose(raw.joints[1].axis, [0, 0.6, 0.8])
    q = np.array([0.4, 1.1])
    np.testing.assert_allclose(fk(raw, q), fk(unit, q), atol=1e-15)
    expected = xyz_rpy([0, 0, 0.3], [0, 0, 0]) @ transform(rot_z(0.4)) @ transform(so3_exp([0, 0.6, 0.8], 1.1), [0.5, 0, 0])
    np.testing.assert_allclose(fk(raw, q), expected, atol=1e-15)


def test_prismatic_joint_translates_along_its_normalised_axis():
    r = robot_from_urdf(two_link("prismatic", "0 -2 0"))
    T = fk(r, [0.0, 0.25])
    np.testing.assert_allclose(T[:3, 3], [0.5, -0.25, 0.3], atol=1e-15)
    np.testing.assert_allclose(jacobian(r, [0.0, 0.25])[:, 1], [0, -1, 0, 0, 0, 0], atol=1e-15)


def test_continuous_joint_is_revolute_without_position_limits():
    lim = '<limit lower="-1" upper="1" velocity="2" effort="3"/>'
    cont, rev = robot_from_urdf(two_link("continuous", j2_extra=lim)), robot_from_urdf(two_link(j2_extra=lim))
    assert cont.is_revolute.tolist() == [True, True]
    assert (cont.lower[1], cont.upper[1]) == (-math.inf, math.inf)
    assert (cont.velocity_limits[1], cont.effort_limits[1]) == (2.0, 3.0)
    assert (rev.lower[1], rev.upper[1]) == (-1.0, 1.0)
    np.testing.assert_allclose(fk(cont, [0.2, 5.0]), fk(rev, [0.2, 5.0]), atol=0)


def test_limits_parsed_and_defaults():
    r = robot_from_urdf(two_link(j2_extra='<limit lower="-0.5" upper="1.5" velocity="2.5" effort="40"/>'))
    assert (r.lower[1], r.upper[1], r.velocity_limits[1], r.effort_limits[1]) == (-0.5, 1.5, 2.5, 40.0)
    assert (r.lower[0], r.upper[0], r.velocity_limits[0]) == (-math.inf, math.inf, math.inf)  # no <limit>
    r = robot_from_urdf(two_link(j2_extra='<limit velocity="1" effort="2"/>'))
    assert (r.lower[1], r.upper[1]) == (0.0, 0.0)  # URDF: lower and upper default to 0


@pytest.mark.parametrize(
    "doc, words",
    [
        (two_link(j2_extra='<limit lower="a" upper="1" velocity="1" effort="1"/>'), ["'j2'", "lower"]),
        (two_link(j2_axis="0 0 x"), ["'j2'", "axis"]),
        (two_link(j2_axis="0 1"), ["'j2'", "axis"]),
        (urdf(link("a"), link("b"), joint("j", "a", "b", xyz="0 0 nan")), ["'j'", "origin xyz"]),
        (urdf(link("a"), link("b"), joint("j", "a", "b", rpy="0 0")), ["'j'", "origin rpy"]),
    ],
)
def test_non_numeric_or_malformed_numbers_name_the_joint_and_field(doc, words):
    with pytest.raises(VelkinError) as e:
        robot_from_urdf(doc)
    assert all(w in str(e.value) for w in words), str(e.value)


def test_zero_axis_names_the_joint():
    with pytest.raises(VelkinError, match="'j2'.*zero"):
        robot_from_urdf(two_link(j2_axis="0 0 0"))


# --- fixed joints ------------------------------------------------------------------------------

FIXED_MIDDLE = urdf(
    link("world"), link("mount"), link("l1"), link("bracket"), link("l2"), link("flange"), link("tcp"),
    joint("to_mount", "world", "mount", type="fixed", xyz="0 0 0.1", rpy="0 0 0.5", axis=None),
    joint("j1", "mount", "l1", xyz="0 0 0.2"),
    joint("to_bracket", "l1", "bracket", type="fixed", xyz="0.3 0 0", rpy="0.2 0 0", axis=None),
    joint("j2", "bracket", "l2", xyz="0 0.1 0", axis="0 1 0"),
    joint("to_flange", "l2", "flange", type="fixed", xyz="0.4 0 0", axis=None),
    joint("to_tcp", "flange", "tcp", type="fixed", xyz="0 0 0.05", rpy="0 1.5707963267948966 0", axis=None),
)


def test_fixed_joints_merge_into_the_next_origin_and_the_tool():
    r = robot_from_urdf(FIXED_MIDDLE)
    assert r.joint_names == ("j1", "j2") and (r.base, r.tip) == ("world", "tcp")
    M = xyz_rpy([0, 0, 0.1], [0, 0, 0.5])
    Bk = xyz_rpy([0.3, 0, 0], [0.2, 0, 0])
    F = xyz_rpy([0.4, 0, 0], [0, 0, 0])
    tcp = F @ xyz_rpy([0, 0, 0.05], [0, math.pi / 2, 0])
    np.testing.assert_allclose(r.joints[0].origin, M @ xyz_rpy([0, 0, 0.2], [0, 0, 0]), atol=1e-15)
    np.testing.assert_allclose(r.joints[1].origin, Bk @ xyz_rpy([0, 0.1, 0], [0, 0, 0]), atol=1e-15)
    np.testing.assert_allclose(r.tool, tcp, atol=1e-15)
    q1, q2 = 0.7, -1.2
    T_l1 = M @ xyz_rpy([0, 0, 0.2], [0, 0, 0]) @ transform(rot_z(q1))
    T_l2 = T_l1 @ Bk @ xyz_rpy([0, 0.1, 0], [0, 0, 0]) @ transform(rot_y(q2))
    np.testing.assert_allclose(fk(r, [q1, q2]), T_l2 @ tcp, atol=1e-14)
    expected = {"world": np.eye(4), "mount": M, "l1": T_l1, "bracket": T_l1 @ Bk, "l2": T_l2, "flange": T_l2 @ F, "tcp": T_l2 @ tcp}
    assert set(r.frames) == set(expected)
    for name, T in expected.items():
        np.testing.assert_allclose(fk(r, [q1, q2], name), T, atol=1e-14, err_msg=name)
    assert [r.frames[n][0] for n in expected] == [0, 0, 1, 1, 2, 2, 2]
    np.testing.assert_allclose(r.frames["bracket"][1], Bk, atol=1e-15)


def test_jacobian_of_a_fixed_link_in_the_middle_ignores_later_joints():
    r = robot_from_urdf(FIXED_MIDDLE)
    J = jacobian(r, [0.3, 0.4], link="bracket")
    assert np.all(J[:, 1] == 0) and np.any(J[:, 0] != 0)


def test_a_chain_of_fixed_joints_only_is_an_error():
    doc = urdf(link("a"), link("b"), joint("f", "a", "b", type="fixed", axis=None))
    with pytest.raises(VelkinError, match="'a' -> 'b'.*no actuated joint"):
        robot_from_urdf(doc)


# --- inertials ---------------------------------------------------------------------------------


def test_inertial_origin_rotates_the_tensor_into_the_link_axes():
    # yaw pi/2 about z swaps the x and y principal moments.
    doc = urdf(link("a"), link("b", inertial(2.0, xyz="0.1 0.2 0.3", rpy="0 0 1.5707963267948966", ixx=1, iyy=2, izz=3)), joint("j", "a", "b"))
    I = robot_from_urdf(doc).joints[0].inertial
    assert I.mass == 2.0
    np.testing.assert_allclose(I.com, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(I.inertia, np.diag([2.0, 1.0, 3.0]), atol=1e-15)


def test_inertials_of_fixed_children_on_the_chain_are_merged_by_the_parallel_axis_theorem():
    # l1: 1 kg point at its origin. Fixed child 'pad' 1 m along x: 1 kg, tensor diag(1,2,3) in axes turned
    # by yaw pi/2 -> diag(2,1,3). Merged: 2 kg, COM (0.5,0,0); each mass is 0.5 m from it, adding
    # 2 * 1 * 0.5^2 = 0.5 to Iyy and Izz. 'world' (fixed to nothing that moves) is ignored.
    doc = urdf(
        link("world", inertial(100.0, ixx=5, iyy=5, izz=5)),
        link("l1", inertial(1.0)),
        link("pad", inertial(1.0, ixx=1, iyy=2, izz=3)),
        joint("j", "world", "l1"),
        joint("f", "l1", "pad", type="fixed", xyz="1 0 0", rpy="0 0 1.5707963267948966", axis=None),
    )
    I = robot_from_urdf(doc).joints[0].inertial
    assert I.mass == 2.0
    np.testing.assert_allclose(I.com, [0.5, 0, 0], atol=1e-15)
    np.testing.assert_allclose(I.inertia, np.diag([2.0, 1.5, 3.5]), atol=1e-15)


def test_inertial_of_a_fixed_link_merges_into_the_link_it_is_fixed_to_not_the_next():
    doc = urdf(
        link("a"), link("l1", inertial(1.0)), link("bracket", inertial(3.0)), link("l2"),
        joint("j1", "a", "l1"),
        joint("f", "l1", "bracket", type="fixed", xyz="0 0 1", axis=None),
        joint("j2", "bracket", "l2"),
    )
    r = robot_from_urdf(doc)
    assert r.joints[0].inertial.mass == 4.0 and r.joints[1].inertial is None
    np.testing.assert_allclose(r.joints[0].inertial.com, [0, 0, 0.75])


@pytest.mark.parametrize(
    "body, words",
    [
        ('<inertial><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>', ["'b'", "<mass>"]),
        ('<inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0"/></inertial>', ["'b'", "izz"]),
        (inertial(-1.0), ["'b'", "mass"]),
        (inertial("heavy"), ["'b'", "mass"]),
    ],
)
def test_bad_inertial_names_the_link_and_field(body, words):
    with pytest.raises(VelkinError) as e:
        robot_from_urdf(urdf(link("a"), link("b", body), joint("j", "a", "b")))
    assert all(w in str(e.value) for w in words), str(e.value)


# --- trees -------------------------------------------------------------------------------------


def arm(side, parent, y):
    """Two revolute joints, a fixed tool, and a gripper with two fingers (one a mimic) as extra leaves."""
    return "".join([
        link(f"{side}_l1"), link(f"{side}_l2"), link(f"{side}_tool"), link(f"{side}_finger_a"), link(f"{side}_finger_b"),
        joint(f"{side}_j1", parent, f"{side}_l1", xyz=f"0 {y} 0.4", rpy="0.3 0 0"),
        joint(f"{side}_j2", f"{side}_l1", f"{side}_l2", xyz="0.3 0 0", axis="0 1 0"),
        joint(f"{side}_tool_fixed", f"{side}_l2", f"{side}_tool", type="fixed", xyz="0.2 0 0", axis=None),
        joint(f"{side}_finger_a_joint", f"{side}_tool", f"{side}_finger_a", type="prismatic", xyz="0 0.01 0", axis="0 1 0"),
        joint(f"{side}_finger_b_joint", f"{side}_tool", f"{side}_finger_b", type="prismatic", xyz="0 -0.01 0", axis="0 -1 0",
              extra=f'<mimic joint="{side}_finger_a_joint"/>'),
    ])


DUAL = urdf(
    link("world"), link("torso"), link("camera"),
    joint("torso_fixed", "world", "torso", type="fixed", xyz="0 0 1", axis=None),
    joint("camera_fixed", "torso", "camera", type="fixed", xyz="0.1 0 0.5", axis=None),
    arm("left", "torso", 0.2), arm("right", "torso", -0.2),
    link("ball"), joint("ball_free", "world", "ball", type="floating", axis=None),
    name="dual",
)
SINGLE = urdf(
    link("world"), link("torso"),
    joint("torso_fixed", "world", "torso", type="fixed", xyz="0 0 1", axis=None),
    arm("left", "torso", 0.2),
)


def test_tree_chain_selected_by_tip_ignores_joints_off_the_chain():
    tree, alone = robot_from_urdf(DUAL, tip="left_tool"), robot_from_urdf(SINGLE, tip="left_tool")
    assert tree.joint_names == ("left_j1", "left_j2") and (tree.base, tree.tip) == ("world", "left_tool")
    # the camera hangs off the torso by a fixed joint: a named frame; the right arm moves, so none of it is one
    assert set(tree.frames) == {"world", "torso", "camera", "left_l1", "left_l2", "left_tool"}
    q = RNG.uniform(-3, 3, (50, 2))
    np.testing.assert_allclose(fk(tree, q), fk(alone, q), atol=0)
    np.testing.assert_allclose(jacobian(tree, q, "space"), jacobian(alone, q, "space"), atol=0)


def test_tree_chain_selected_by_base_and_tip():
    r = robot_from_urdf(DUAL, base="torso", tip="right_l2")
    assert r.joint_names == ("right_j1", "right_j2") and r.base == "torso"
    q = [0.5, -0.4]
    expected = xyz_rpy([0, -0.2, 0.4], [0.3, 0, 0]) @ transform(rot_z(0.5)) @ xyz_rpy([0.3, 0, 0], [0, 0, 0]) @ transform(rot_y(-0.4))
    np.testing.assert_allclose(fk(r, q), expected, atol=1e-15)
    # from world, the fixed torso offset enters the first origin
    np.testing.assert_allclose(fk(robot_from_urdf(DUAL, tip="right_l2"), q), xyz_rpy([0, 0, 1], [0, 0, 0]) @ expected, atol=1e-15)


def test_tree_chain_to_a_gripper_finger():
    r = robot_from_urdf(DUAL, base="torso", tip="left_finger_a")
    assert r.joint_names == ("left_j1", "left_j2", "left_finger_a_joint")
    assert r.is_revolute.tolist() == [True, True, False]
    assert r.frames["left_tool"][0] == 2


def test_tree_with_several_leaves_lists_the_candidates():
    with pytest.raises(VelkinError) as e:
        robot_from_urdf(DUAL)
    msg = str(e.value)
    for leaf in ("camera", "ball", "left_finger_a", "left_finger_b", "right_finger_a", "right_finger_b"):
        assert f"'{leaf}'" in msg, msg
    with pytest.raises(VelkinError) as e:
        robot_from_urdf(DUAL, base="left_l2")
    assert "left_finger_a" in str(e.value) and "right" not in str(e.value) and "camera" not in str(e.value)


def test_single_leaf_is_the_default_tip_and_root_the_default_base():
    r = robot_from_urdf(FIXED_MIDDLE)
    assert (r.base, r.tip) == ("world", "tcp")


def test_mimic_joint_on_the_chain_names_the_joint():
    with pytest.raises(VelkinError, match="'left_finger_b_joint'.*mimic"):
        robot_from_urdf(DUAL, tip="left_finger_b")


@pytest.mark.parametrize("jtype", ["floating", "planar", "spherical"])
def test_unsupported_joint_type_on_the_chain_names_the_joint(jtype):
    with pytest.raises(VelkinError, match=f"'j2'.*{jtype}"):
        robot_from_urdf(two_link(jtype))


def test_floating_joint_off_the_chain_is_ignored():
    assert robot_from_urdf(DUAL, tip="right_tool").n == 2  # DUAL has a floating 'ball' under world


def test_base_and_tip_on_different_branches_are_not_connected():
    with pytest.raises(VelkinError, match="'left_l1'.*'right_l2'.*not connected"):
        robot_from_urdf(DUAL, base="left_l1", tip="right_l2")


def test_chain_going_up_the_tree_is_refused():
    with pytest.raises(VelkinError, match="'torso' is above base 'left_l2'"):
        robot_from_urdf(DUAL, base="left_l2", tip="torso")


@pytest.mark.parametrize("kw", [{"tip": "nowhere"}, {"base": "nowhere", "tip": "left_tool"}])
def test_unknown_base_or_tip_link(kw):
    with pytest.raises(VelkinError, match="'nowhere' is not in the URDF"):
        robot_from_urdf(DUAL, **kw)


def test_base_equal_to_tip():
    with pytest.raises(VelkinError, match="same link 'torso'"):
        robot_from_urdf(DUAL, base="torso", tip="torso")


# --- malformed trees and documents -------------------------------------------------------------


@pytest.mark.parametrize(
    "doc, pattern",
    [
        (urdf(link("a"), joint("j", "ghost", "a")), "joint 'j': parent link 'ghost' is not defined"),
        (urdf(link("a"), joint("j", "a", "ghost")), "joint 'j': child link 'ghost' is not defined"),
        (urdf(link("a"), link("b"), '<joint name="j" type="revolute"><child link="b"/></joint>'), "joint 'j' has no <parent"),
        (urdf(link("a"), link("b"), link("c"), joint("j1", "a", "b"), joint("j2", "b", "c"), joint("j3", "c", "a")), r"loop through links \['a', 'b', 'c'\]"),
        (urdf(link("r"), link("a"), link("b"), joint("j0", "r", "a"), joint("j1", "a", "b"), joint("j2", "b", "a")), "link 'a' is the child of two joints"),
        (urdf(link("r"), link("a"), link("b"), joint("j1", "a", "b"), joint("j2", "b", "a"), joint("j3", "r", "r")), "loop through links"),
        (urdf(link("a"), link("b"), link("c"), link("d"), joint("j1", "a", "b"), joint("j2", "c", "d")), r"several root links \['a', 'c'\]"),
        (urdf(link("a"), link("a")), "link 'a' is defined twice"),
        (urdf(link("a"), link("b"), link("c"), joint("j", "a", "b"), joint("j", "b", "c")), "joint 'j' is defined twice"),
        (urdf(), "no <link>"),
        ("<robot><link name='a'></robot>", "malformed XML"),
        ("<model name='x'/>", "root element is <model>"),
    ],
)
def test_malformed_urdf(doc, pattern):
    with pytest.raises(VelkinError, match=pattern):
        robot_from_urdf(doc)


def test_loop_disconnected_from_the_root():
    doc = urdf(link("r"), link("a"), link("b"), link("c"), joint("j0", "r", "c"), joint("j1", "a", "b"), joint("j2", "b", "a"))
    with pytest.raises(VelkinError, match=r"loop through links \['a', 'b'\]"):
        robot_from_urdf(doc, tip="c")


BILLION_LAUGHS = (
    '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n <!ENTITY lol "lol">\n'
    + "".join(f' <!ENTITY lol{i} "{("&lol%s;" % (i - 1 if i > 1 else "")) * 10}">\n' for i in range(1, 10))
    + ']>\n<robot name="&lol9;"><link name="a"/></robot>'
)


def test_billion_laughs_is_refused_quickly():
    start = time.perf_counter()
    with pytest.raises(VelkinError, match="DOCTYPE"):
        load_robot(BILLION_LAUGHS)
    assert time.perf_counter() - start < 1.0


def test_external_entity_dtd_is_refused():
    doc = '<?xml version="1.0"?><!DOCTYPE robot SYSTEM "file:///etc/passwd"><robot name="x"><link name="a"/></robot>'
    with pytest.raises(VelkinError, match="refused"):
        robot_from_urdf(doc)


# --- load_robot --------------------------------------------------------------------------------


def test_load_robot_urdf_file_and_string_agree(tmp_path):
    path = tmp_path / "dual.urdf"
    path.write_text('\n<?xml version="1.0" encoding="UTF-8"?>\n' + DUAL)
    from_file = load_robot(str(path), base="torso", tip="left_tool")
    from_text = load_robot("\n  " + DUAL, base="torso", tip="left_tool")
    assert from_file.joint_names == from_text.joint_names == ("left_j1", "left_j2")
    q = [0.1, 0.2]
    np.testing.assert_allclose(fk(from_file, q), fk(from_text, q), atol=0)
    np.testing.assert_allclose(fk(from_file, q), fk(robot_from_urdf(DUAL, base="torso", tip="left_tool"), q), atol=0)


def test_load_robot_error_names_the_file(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text(urdf(link("a"), joint("j", "ghost", "a")))
    with pytest.raises(VelkinError, match="broken.urdf"):
        load_robot(str(path))


def test_ur_dh_constant_mirrors_the_builtin_table():
    # the frame and COM tests above read UR_DH; it must be the built-in's table
    assert [(r["a"], r["alpha"], r["d"]) for r in BUILTINS["ur5e"]["joints"]] == UR_DH
