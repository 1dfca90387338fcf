"""The analytic Jacobian derivative J_dot(q, qd) against finite differences of J along qd."""

import numpy as np
import pytest

from velkin_core import VelkinError, fk, jacobian, load_robot
from velkin_core.jdot import jacobian_dot
from velkin_core.kinematics import FRAMES
from velkin_core.rigid_body import motion_cross
from velkin_core.robots.builtins import BUILTINS
from velkin_core.se3 import skew

RNG = np.random.default_rng(13)
H = 1e-6


def jacobian_rate_fd(robot, q, qd, **kw):
    """(J(q + h qd) - J(q - h qd)) / 2h."""
    return (jacobian(robot, q + H * qd, **kw) - jacobian(robot, q - H * qd, **kw)) / (2 * H)


def assert_relative(actual, expected, rtol=1e-6):
    """|actual - expected| < rtol max|expected| per configuration (floor 1e-3: a J_dot may be exactly zero)."""
    scale = np.maximum(np.abs(expected).max(axis=(-2, -1), keepdims=True), 1e-3)
    assert np.all(np.abs(actual - expected) < rtol * scale), np.abs(actual - expected).max()


def lie_bracket(V, W):
    """ad_V W by the compiled kernel the J_dot columns use (rigid_body.motion_cross)."""
    return np.array(motion_cross(V, W))


def se3_matrix(V):
    M = np.zeros((4, 4))
    M[:3, :3], M[:3, 3] = skew(V[3:]), V[:3]
    return M


@pytest.mark.parametrize("frame", FRAMES)
@pytest.mark.parametrize("name", sorted(BUILTINS))
def test_jdot_equals_the_central_difference_of_j_for_every_builtin(name, frame):
    robot = load_robot(name)
    q, qd = RNG.uniform(-np.pi, np.pi, (5, robot.n)), RNG.normal(size=(5, robot.n))
    expected = jacobian_rate_fd(robot, q, qd, frame=frame)
    batch = jacobian_dot(robot, q, qd, frame=frame)
    assert batch.shape == (5, 6, robot.n)
    assert_relative(batch, expected)
    for k in range(5):  # the batch is the loop
        np.testing.assert_allclose(jacobian_dot(robot, q[k], qd[k], frame=frame), batch[k], rtol=0, atol=1e-14)


@pytest.mark.parametrize("seed", range(15))
def test_jdot_on_random_chains_in_every_frame(random_robot, seed):
    robot = random_robot(seed)
    q, qd = RNG.uniform(-np.pi, np.pi, (3, robot.n)), RNG.normal(size=(3, robot.n))
    for frame in FRAMES:
        assert_relative(jacobian_dot(robot, q, qd, frame=frame), jacobian_rate_fd(robot, q, qd, frame=frame))


def test_jdot_of_a_point_on_an_inner_link():
    robot = load_robot("puma560")
    q, qd, point = RNG.uniform(-2, 2, robot.n), RNG.normal(size=robot.n), np.array([0.1, -0.2, 0.05])
    for frame in FRAMES:
        dJ = jacobian_dot(robot, q, qd, frame=frame, link="link3", point=point)
        assert_relative(dJ, jacobian_rate_fd(robot, q, qd, frame=frame, link="link3", point=point))
        np.testing.assert_array_equal(dJ[:, 3:], 0.0)


def test_planar_2r_closed_form():
    # J = [[-a1 s1 - a2 s12, -a2 s12], [a1 c1 + a2 c12, a2 c12]] differentiated by hand (a1 = a2 = 1).
    robot = load_robot("planar2r")
    (t1, t2), (d1, d2) = (0.4, 1.1), (0.7, -1.9)
    c1, s1, c12, s12 = np.cos(t1), np.sin(t1), np.cos(t1 + t2), np.sin(t1 + t2)
    expected = [[-c1 * d1 - c12 * (d1 + d2), -c12 * (d1 + d2)], [-s1 * d1 - s12 * (d1 + d2), -s12 * (d1 + d2)]]
    dJ = jacobian_dot(robot, [t1, t2], [d1, d2])
    np.testing.assert_allclose(dJ[:2], expected, atol=1e-15)
    np.testing.assert_array_equal(dJ[2:], 0.0)


@pytest.mark.parametrize("name", ["stanford", "ur5e", "panda"])
def test_jdot_qd_is_the_tool_acceleration_at_constant_joint_rates(name):
    # q(t) = q + t qd, q_ddot = 0: the tool origin's acceleration is J_dot qd (second difference of fk).
    robot = load_robot(name)
    q, qd = RNG.uniform(-2, 2, robot.n), RNG.normal(size=robot.n)
    h = 1e-4
    p = [fk(robot, q + k * h * qd)[:3, 3] for k in (-1, 0, 1)]
    np.testing.assert_allclose(jacobian_dot(robot, q, qd)[:3] @ qd, (p[2] - 2 * p[1] + p[0]) / h**2, atol=1e-6)


def test_lie_bracket_is_the_matrix_commutator():
    for _ in range(5):
        V, W = RNG.normal(size=(2, 6))
        commutator = se3_matrix(V) @ se3_matrix(W) - se3_matrix(W) @ se3_matrix(V)
        np.testing.assert_allclose(se3_matrix(lie_bracket(V, W)), commutator, atol=1e-14)
        np.testing.assert_allclose(lie_bracket(V, W), -lie_bracket(W, V), atol=1e-15)


def test_the_first_column_of_the_space_jacobian_is_constant():
    robot = load_robot("ur5e")
    q, qd = RNG.uniform(-2, 2, robot.n), RNG.normal(size=robot.n)
    dJs = jacobian_dot(robot, q, qd, frame="space")
    np.testing.assert_array_equal(dJs[:, 0], 0.0)
    assert np.abs(dJs[:, 1:]).max() > 0.1


def test_bad_input_names_the_problem():
    robot = load_robot("ur5e")
    with pytest.raises(VelkinError, match="qd: shape"):
        jacobian_dot(robot, np.zeros((2, 6)), np.zeros((3, 6)))
    with pytest.raises(VelkinError, match="qd: non-finite value for joint.*elbow_joint"):
        jacobian_dot(robot, np.zeros(6), [0, 0, np.inf, 0, 0, 0])
    with pytest.raises(VelkinError, match="qd: expected 6 values"):
        jacobian_dot(robot, np.zeros(6), np.zeros(4))
    with pytest.raises(VelkinError, match="frame: 'world'"):
        jacobian_dot(robot, np.zeros(6), np.zeros(6), frame="world")
