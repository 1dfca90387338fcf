"""Forward kinematics and geometric Jacobians: the seeds' worked examples, finite differences in every
frame, batch forms, property tests, twist/wrench frame changes and bad input."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from velkin_core import VelkinError, fk, jacobian, link_poses, load_robot
from velkin_core.dh import robot_from_dh
from velkin_core.kinematics import FRAMES
from velkin_core.robots.builtins import BUILTINS
from velkin_core.se3 import (
    adjoint,
    inv_transform,
    rotate_twist,
    se3_exp,
    shift_twist,
    shift_wrench,
    skew,
    so3_exp,
    so3_log,
    transform,
    wrench_transform,
)

RNG = np.random.default_rng(17)
ROBOTS = {name: load_robot(name) for name in sorted(BUILTINS)}
H = 1e-6


def trig(q):
    """(cos q, sin q), elementwise."""
    return np.cos(q), np.sin(q)


def twist_fd(robot, q, qd, frame="base", link=None, point=None, h=H):
    """The reference point's twist along q(t) = q + t qd by central differences of fk, in ``frame``:
    linear from the point's positions, angular from the rotation log of R(+h) R(-h)^T."""
    def pose(qq):
        T = fk(robot, qq, link)
        p = T[:3, 3] if point is None else T[:3, :3] @ point + T[:3, 3]
        return T[:3, :3], p

    (R1, p1), (R0, p0), (R, p) = pose(q + h * qd), pose(q - h * qd), pose(q)
    v, w = (p1 - p0) / (2 * h), so3_log(R1 @ R0.T) / (2 * h)
    if frame == "tool":
        return np.concatenate([R.T @ v, R.T @ w])
    if frame == "space":
        return np.concatenate([v - np.cross(w, p), w])
    return np.concatenate([v, w])


def dh_robot(rows, convention="standard", tool=None):
    joints = [dict(name=f"j{i + 1}", type=t, a=a, alpha=al, d=d, theta=th) for i, (t, a, al, d, th) in enumerate(rows)]
    doc = {"convention": convention, "joints": joints}
    if tool is not None:
        doc["tool"] = tool
    return robot_from_dh(doc)


# --- the seeds' worked examples --------------------------------------------------------------------


@pytest.mark.parametrize("q", [(0.0, 0.0), (0.4, 1.1), (-2.0, 2.5)])
def test_spong_two_link_planar_jacobian(q):
    # Seed 000: J = [[-a1 s1 - a2 s12, -a2 s12], [a1 c1 + a2 c12, a2 c12], 0, 0, 0, [1, 1]].
    a1, a2 = 0.7, 0.4
    robot = dh_robot([("revolute", a1, 0.0, 0.0, 0.0), ("revolute", a2, 0.0, 0.0, 0.0)])
    (c1, c12), (s1, s12) = trig(np.array([q[0], q[0] + q[1]]))
    expected = np.zeros((6, 2))
    expected[:2] = [[-a1 * s1 - a2 * s12, -a2 * s12], [a1 * c1 + a2 * c12, a2 * c12]]
    expected[5] = 1.0
    np.testing.assert_allclose(jacobian(robot, q), expected, atol=1e-15)


def test_lynch_park_two_link_numbers_and_singularity():
    # Seed 004, L1 = L2 = 1: J(0, pi/4) = [[-0.71, -0.71], [1.71, 0.71]], J(0, 3pi/4) = [[-0.71, -0.71], [0.29, -0.71]].
    robot = ROBOTS["planar2r"]
    np.testing.assert_allclose(jacobian(robot, [0, np.pi / 4])[:2], [[-0.71, -0.71], [1.71, 0.71]], atol=0.005)
    np.testing.assert_allclose(jacobian(robot, [0, 3 * np.pi / 4])[:2], [[-0.71, -0.71], [0.29, -0.71]], atol=0.005)
    for theta2 in (0.0, np.pi):  # J1 and J2 collinear: rank 1 whatever theta1
        assert np.linalg.matrix_rank(jacobian(robot, [0.8, theta2])[:2], tol=1e-12) == 1
    assert np.linalg.matrix_rank(jacobian(robot, [0.8, np.pi / 4])[:2], tol=1e-12) == 2


def stanford_closed_form(q, d2, d6):
    """Spong's Stanford Jacobian (seed 000) from z_0..z_5, o_3 and o_6 written from Table 3.4; d3 = q3.
    (The seed's o_6,y reads '- c1 d2': a sign slip, o_3,y has + c1 d2.)"""
    (c1, c2, _, c4, c5, _), (s1, s2, _, s4, s5, _) = trig(np.asarray(q))
    d3 = q[2]
    z0, z1, z2 = np.array([0, 0, 1.0]), np.array([-s1, c1, 0]), np.array([c1 * s2, s1 * s2, c2])
    z4 = np.array([-c1 * c2 * s4 - s1 * c4, -s1 * c2 * s4 + c1 * c4, s2 * s4])
    z5 = np.array([c1 * c2 * c4 * s5 - s1 * s4 * s5 + c1 * s2 * c5, s1 * c2 * c4 * s5 + c1 * s4 * s5 + s1 * s2 * c5, -s2 * c4 * s5 + c2 * c5])
    o3 = np.array([c1 * s2 * d3 - s1 * d2, s1 * s2 * d3 + c1 * d2, c2 * d3])
    o6 = o3 + d6 * z5
    cols = [
        np.concatenate([np.cross(z0, o6), z0]),  # o0 = o1 = 0
        np.concatenate([np.cross(z1, o6), z1]),
        np.concatenate([z2, np.zeros(3)]),  # prismatic
        np.concatenate([np.cross(z2, o6 - o3), z2]),  # z3 = z2
        np.concatenate([np.cross(z4, o6 - o3), z4]),
        np.concatenate([np.zeros(3), z5]),  # o6 - o5 = d6 z5
    ]
    return np.array(cols).T, o6


def test_stanford_jacobian_columns_match_spongs_closed_form():
    robot = ROBOTS["stanford"]
    d2, d6 = BUILTINS["stanford"]["joints"][1]["d"], BUILTINS["stanford"]["joints"][5]["d"]
    for q in [np.array([0.3, 0.9, 0.25, -0.6, 1.2, 0.4])] + list(RNG.uniform(-np.pi, np.pi, (4, 6))):
        expected, o6 = stanford_closed_form(q, d2, d6)
        J = jacobian(robot, q)
        np.testing.assert_allclose(fk(robot, q)[:3, 3], o6, atol=1e-15)
        np.testing.assert_allclose(J, expected, atol=1e-15)
        np.testing.assert_allclose(J[:, 0], [-o6[1], o6[0], 0, 0, 0, 1], atol=1e-15)  # Spong's J1 = (-d_y, d_x, 0, 0, 0, 1)


def test_scara_jacobian_and_arm_determinant():
    # Seed 000: J = [[-a1 s1 - a2 s12, -a2 s12, 0, 0], [a1 c1 + a2 c12, a2 c12, 0, 0], [0, 0, -1, 0], 0, 0, [1, 1, 0, -1]];
    # by hand det J11 = -a1 a2 s2 (the seed's a1^2 s2 follows from its typo -a1 s12 in column 2).
    robot = ROBOTS["scara"]
    a1, a2 = BUILTINS["scara"]["joints"][0]["a"], BUILTINS["scara"]["joints"][1]["a"]
    for q in RNG.uniform(-np.pi, np.pi, (5, 4)):
        (c1, c12), (s1, s12) = trig(np.array([q[0], q[0] + q[1]]))
        expected = np.zeros((6, 4))
        expected[:3, :3] = [[-a1 * s1 - a2 * s12, -a2 * s12, 0], [a1 * c1 + a2 * c12, a2 * c12, 0], [0, 0, -1]]
        expected[5] = [1, 1, 0, -1]
        J = jacobian(robot, q)
        np.testing.assert_allclose(J, expected, atol=1e-15)
        assert np.linalg.det(J[:3, :3]) == pytest.approx(-a1 * a2 * np.sin(q[1]), abs=1e-15)


@pytest.mark.parametrize("a2, a3", [(0.5, 0.5), (0.6, 0.4)])
def test_elbow_arm_j11_and_its_determinant(a2, a3):
    # Seed 000 J11 = [[-a2 s1 c2 - a3 s1 c23, -a2 s2 c1 - a3 s23 c1, -a3 c1 s23],
    #                 [a2 c1 c2 + a3 c1 c23, -a2 s1 s2 - a3 s1 s23, -a3 s1 s23], [0, a2 c2 + a3 c23, a3 c23]].
    # Expanding it (e.g. at theta1 = 0 along column 1) gives det J11 = -a2 a3 s3 (a2 c2 + a3 c23): the seed prints
    # it without the minus sign; the singular set (s3 = 0 or a2 c2 + a3 c23 = 0) is the same.
    robot = dh_robot([("revolute", 0.0, np.pi / 2, 0.5, 0.0), ("revolute", a2, 0.0, 0.0, 0.0), ("revolute", a3, 0.0, 0.0, 0.0)])
    for q in RNG.uniform(-np.pi, np.pi, (5, 3)):
        (c1, c2, _), (s1, s2, s3) = trig(q)
        c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
        J11 = [
            [-a2 * s1 * c2 - a3 * s1 * c23, -a2 * s2 * c1 - a3 * s23 * c1, -a3 * c1 * s23],
            [a2 * c1 * c2 + a3 * c1 * c23, -a2 * s1 * s2 - a3 * s1 * s23, -a3 * s1 * s23],
            [0.0, a2 * c2 + a3 * c23, a3 * c23],
        ]
        J = jacobian(robot, q)[:3]
        np.testing.assert_allclose(J, J11, atol=1e-15)
        assert np.linalg.det(J) == pytest.approx(-a2 * a3 * s3 * (a2 * c2 + a3 * c23), abs=1e-14)
    assert abs(np.linalg.det(jacobian(robot, [0.3, 0.8, 0.0])[:3])) < 1e-15  # elbow fully extended
    assert abs(np.linalg.det(jacobian(ROBOTS["elbow"], [0.3, 0.8, np.pi - 2 * 0.8])[:3])) < 1e-15  # wrist on z0


# --- a point on a link (Spong sec. 4.7) -------------------------------------------------------------


@pytest.mark.parametrize("name, link", [("puma560", "link2"), ("stanford", "link3"), ("panda", "link5"), ("ur5e", "tool0")])
def test_jacobian_of_a_point_on_a_link_is_the_rate_of_that_point(name, link):
    robot = ROBOTS[name]
    k = robot.frame(link)[0]
    point = np.array([0.05, -0.1, 0.2])
    for q in RNG.uniform(-np.pi, np.pi, (3, robot.n)):
        qd = RNG.normal(size=robot.n)
        for frame in FRAMES:
            J = jacobian(robot, q, frame=frame, link=link, point=point)
            np.testing.assert_allclose(J @ qd, twist_fd(robot, q, qd, frame, link, point), atol=1e-8)
            np.testing.assert_array_equal(J[:, k:], 0.0)  # joints after the link do not move it


# --- finite differences, batches, properties -----------------------------------------------------


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_jacobian_columns_are_finite_differences_for_every_builtin(name, frame):
    robot = ROBOTS[name]
    for q in RNG.uniform(-np.pi, np.pi, (3, robot.n)):
        J = jacobian(robot, q, frame=frame)
        for i in range(robot.n):  # column i: the twist of a unit rate of joint i
            np.testing.assert_allclose(J[:, i], twist_fd(robot, q, np.eye(robot.n)[i], frame), atol=1e-8)


@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_batch_forms_equal_a_loop(name):
    robot = ROBOTS[name]
    q = RNG.uniform(-np.pi, np.pi, (7, robot.n))
    T, P = fk(robot, q), link_poses(robot, q)
    assert T.shape == (7, 4, 4) and P.shape == (7, robot.n + 1, 4, 4)
    for frame in FRAMES:
        J, Tj = jacobian(robot, q, frame=frame, with_pose=True)
        assert J.shape == (7, 6, robot.n)
        for k in range(len(q)):
            np.testing.assert_allclose(J[k], jacobian(robot, q[k], frame=frame), atol=1e-14)
            np.testing.assert_allclose(Tj[k], fk(robot, q[k]), atol=1e-14)
    for k in range(len(q)):
        np.testing.assert_allclose(T[k], fk(robot, q[k]), atol=1e-14)
        np.testing.assert_allclose(P[k], link_poses(robot, q[k]), atol=1e-14)
        np.testing.assert_allclose(P[k, -1] @ robot.tool, T[k], atol=1e-14)


@st.composite
def robot_and_state(draw):
    name = draw(st.sampled_from(sorted(ROBOTS)))
    n = ROBOTS[name].n
    q = draw(arrays(float, n, elements=st.floats(-np.pi, np.pi)))
    qd = draw(arrays(float, n, elements=st.floats(-2.0, 2.0)))
    return ROBOTS[name], q, qd


@settings(max_examples=60, deadline=None)
@given(robot_and_state())
def test_the_three_frames_are_related_by_the_rotation_and_the_adjoint(state):
    robot, q, _ = state
    Jb, T = jacobian(robot, q, frame="base", with_pose=True)
    Jt, Js = jacobian(robot, q, frame="tool"), jacobian(robot, q, frame="space")
    R, p = T[:3, :3], T[:3, 3]
    np.testing.assert_allclose(np.apply_along_axis(lambda c: rotate_twist(R, c), 0, Jt), Jb, atol=1e-12)
    np.testing.assert_allclose(adjoint(T) @ Jt, Js, atol=1e-12)  # V_s = Ad_T_sb V_b
    np.testing.assert_allclose(np.apply_along_axis(lambda c: shift_twist(c, p), 0, Js), Jb, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(robot_and_state())
def test_j_qd_is_the_finite_difference_twist(state):
    robot, q, qd = state
    for frame in FRAMES:
        np.testing.assert_allclose(jacobian(robot, q, frame=frame) @ qd, twist_fd(robot, q, qd, frame), atol=1e-7)


@settings(max_examples=60, deadline=None)
@given(robot_and_state(), arrays(float, 6, elements=st.floats(-10, 10)))
def test_joint_torques_of_a_tool_wrench_are_the_same_in_every_frame(state, F_tool):
    # tau = J^T F (seed 000, 004): one wrench, expressed about the tool origin in tool axes, about the
    # tool origin in base axes, and about the base origin in base axes, needs the same torques.
    robot, q, _ = state
    Jt, T = jacobian(robot, q, frame="tool", with_pose=True)
    tau = Jt.T @ F_tool
    np.testing.assert_allclose(jacobian(robot, q).T @ rotate_twist(T[:3, :3], F_tool), tau, atol=1e-9)
    np.testing.assert_allclose(jacobian(robot, q, frame="space").T @ (wrench_transform(T) @ F_tool), tau, atol=1e-9)


# --- twist and wrench frame changes ------------------------------------------------------------


def random_transform():
    w = RNG.normal(size=3)
    return transform(so3_exp(w / np.linalg.norm(w), RNG.uniform(-3, 3)), RNG.normal(size=3))


def hat(V):
    """[V] in se(3) for V = [v; w]."""
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = skew(V[3:]), V[:3]
    return M


def test_adjoint_changes_the_frame_of_a_twist():
    for _ in range(5):
        T, T2, V = random_transform(), random_transform(), RNG.normal(size=6)
        np.testing.assert_allclose(hat(adjoint(T) @ V), T @ hat(V) @ inv_transform(T), atol=1e-12)  # [Ad_T V] = T [V] T^-1
        np.testing.assert_allclose(adjoint(T @ T2), adjoint(T) @ adjoint(T2), atol=1e-12)
        np.testing.assert_allclose(adjoint(inv_transform(T)), np.linalg.inv(adjoint(T)), atol=1e-12)
        # a body moving as T_sb(t) = T exp([V] t): its space twist T_dot T^-1 is Ad_T V
        Tdot = (T @ se3_exp(V, H) - T @ se3_exp(V, -H)) / (2 * H)
        np.testing.assert_allclose(hat(adjoint(T) @ V), Tdot @ inv_transform(T), atol=1e-8)


def test_craigs_velocity_and_force_moment_transforms():
    # Seed 002: [Bv; Bw] = [[R_BA, -R_BA [P_AB]x], [0, R_BA]] [Av; Aw]; [AF; AN] = [[R_AB, 0], [[P_AB]x R_AB, R_AB]] [BF; BN].
    T_AB = random_transform()
    R, P = T_AB[:3, :3], T_AB[:3, 3]
    velocity = np.block([[R.T, -R.T @ skew(P)], [np.zeros((3, 3)), R.T]])
    force = np.block([[R, np.zeros((3, 3))], [skew(P) @ R, R]])
    np.testing.assert_allclose(adjoint(inv_transform(T_AB)), velocity, atol=1e-12)
    np.testing.assert_allclose(wrench_transform(T_AB), force, atol=1e-12)
    np.testing.assert_allclose(wrench_transform(T_AB), np.linalg.inv(adjoint(T_AB)).T, atol=1e-12)  # Ad^-T


def test_wrench_transform_preserves_power():
    for _ in range(5):
        T, V_b, F_b = random_transform(), RNG.normal(size=6), RNG.normal(size=6)
        assert (wrench_transform(T) @ F_b) @ (adjoint(T) @ V_b) == pytest.approx(F_b @ V_b, rel=1e-12)


def test_shift_twist_gives_the_velocity_of_another_body_point():
    V, point = RNG.normal(size=6), RNG.normal(size=3)  # V: space twist (about the origin) of T(t) = exp([V] t)
    moved = [(se3_exp(V, t) @ np.append(point, 1.0))[:3] for t in (-H, H)]
    shifted = shift_twist(V, point)
    np.testing.assert_allclose(shifted[:3], (moved[1] - moved[0]) / (2 * H), atol=1e-8)
    np.testing.assert_array_equal(shifted[3:], V[3:])


def test_shift_wrench_moves_the_moment_reference_point():
    f, c, r = RNG.normal(size=(3, 3))  # a pure force f acting at point c
    F_origin = np.concatenate([f, np.cross(c, f)])
    np.testing.assert_allclose(shift_wrench(F_origin, r), np.concatenate([f, np.cross(c - r, f)]), atol=1e-12)
    V = RNG.normal(size=6)  # power does not depend on the reference point
    assert shift_wrench(F_origin, r) @ shift_twist(V, r) == pytest.approx(F_origin @ V, rel=1e-12)


# --- bad input ---------------------------------------------------------------------------------------


def test_bad_input_to_fk_and_jacobian_names_the_problem():
    robot = ROBOTS["ur5e"]
    with pytest.raises(VelkinError, match=r"q: expected 6 values for joints \['shoulder_pan_joint'"):
        fk(robot, np.zeros(5))
    with pytest.raises(VelkinError, match="q: expected 6 values"):
        jacobian(robot, np.zeros((2, 3, 6)))
    with pytest.raises(VelkinError, match=r"q: non-finite value for joint\(s\) \['elbow_joint'\]"):
        jacobian(robot, [0, 0, np.nan, 0, 0, 0])
    with pytest.raises(VelkinError, match=r"non-finite value for joint\(s\) \['wrist_3_joint'\]"):
        fk(robot, [[0] * 6, [0, 0, 0, 0, 0, np.inf]])
    with pytest.raises(VelkinError, match="unknown frame/link 'forearm'.*known:.*'link3'"):
        jacobian(robot, np.zeros(6), link="forearm")
    with pytest.raises(VelkinError, match="unknown frame/link 'hand'"):
        fk(robot, np.zeros(6), "hand")
    with pytest.raises(VelkinError, match=r"frame: 'world' is not one of \['base', 'tool', 'space'\]"):
        jacobian(robot, np.zeros(6), frame="world")
    with pytest.raises(VelkinError, match="point: expected a finite 3-vector"):
        jacobian(robot, np.zeros(6), point=[0.0, 1.0])


def test_workspace_returns_its_own_buffers_and_equals_the_functions():
    from velkin_core.kinematics import KinematicsWorkspace

    robot = load_robot("panda")
    rng = np.random.default_rng(11)
    for frame in ("base", "tool", "space"):
        workspace = KinematicsWorkspace(robot, frame=frame, link="link4", point=[0.1, 0.0, -0.2])
        for q in rng.uniform(-2, 2, (5, robot.n)):
            J = workspace.jacobian(q)
            assert J is workspace.J
            np.testing.assert_array_equal(J, jacobian(robot, q, frame=frame, link="link4", point=[0.1, 0.0, -0.2]))
            np.testing.assert_allclose(workspace.pose(), fk(robot, q, "link4") @ transform(p=[0.1, 0.0, -0.2]), atol=1e-15)


@pytest.mark.parametrize(
    "q, message",
    [
        ([0.0] * 6, "expected 7 values"),
        (np.zeros(8), "expected 7 values"),
        (np.array([0.0, 1.0, np.nan, 0.0, 0.0, 0.0, 0.0]), "non-finite value for joint(s) ['panda_joint3']"),
        (np.zeros((2, 7)), "expected one configuration"),
        (np.full(14, np.inf)[::2], "non-finite"),
    ],
)
def test_workspace_refuses_bad_q_like_the_functions(q, message):
    from velkin_core.kinematics import KinematicsWorkspace

    workspace = KinematicsWorkspace(load_robot("panda"))
    with pytest.raises(VelkinError, match=re.escape(message)):
        workspace.jacobian(q)
    with pytest.raises(VelkinError, match=re.escape(message)):
        workspace.pose(q)


def test_workspace_takes_lists_integers_and_strided_views():
    from velkin_core.kinematics import KinematicsWorkspace

    robot = load_robot("panda")
    workspace = KinematicsWorkspace(robot)
    wide = np.zeros((7, 2))
    wide[:, 0] = [0, 1, 0, -1, 0, 1, 0]
    expected = jacobian(robot, wide[:, 0].copy())
    for q in ([0, 1, 0, -1, 0, 1, 0], np.array([0, 1, 0, -1, 0, 1, 0]), wide[:, 0]):
        np.testing.assert_array_equal(workspace.jacobian(q), expected)
