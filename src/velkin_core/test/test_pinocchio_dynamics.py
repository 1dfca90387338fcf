"""Cross-checks against Pinocchio (the test oracle; never imported by velkin itself).

Dynamics (RNEA, g, M, C q_dot) on the built-in UR5e URDF (the whole tree's dynamics: test_inertia.py).
Kinematics (J and J_dot in the three frames) on the UR5e and on a tree-shaped arm
(data/arm_with_gripper.urdf: a camera, a flange and a gripper whose fingers are joints off the chain),
whose chain base_link -> tool0 velkin models and Pinocchio sees with the fingers locked
(``buildReducedModel``).
"""

import os

import numpy as np
import pytest

from velkin_core import jacobian, load_robot
from velkin_core.dynamics import DynamicsWorkspace, coriolis_matrix, coriolis_torques, gravity_torques, mass_matrix, rnea
from velkin_core.jdot import jacobian_dot

pin = pytest.importorskip("pinocchio")

UR5E_URDF = os.path.join(os.path.dirname(__file__), "..", "velkin_core", "robots", "ur5e.urdf")
TREE_URDF = os.path.join(os.path.dirname(__file__), "data", "arm_with_gripper.urdf")
FINGERS = ("left_finger_joint", "left_finger_inner_joint", "right_jaw_joint")  # off the chain
RNG = np.random.default_rng(29)
# velkin's Jacobian frames and Pinocchio's reference frames (README, "Jacobian frames"; Pinocchio's ReferenceFrame).
FRAMES = {"base": pin.LOCAL_WORLD_ALIGNED, "space": pin.WORLD, "tool": pin.LOCAL}


def ur5e():
    return load_robot(UR5E_URDF), pin.buildModelFromUrdf(UR5E_URDF)


def tree():
    """velkin's chain base_link -> tool0 and Pinocchio's tree with the fingers locked at 0.02 (m or rad)."""
    full = pin.buildModelFromUrdf(TREE_URDF)
    fingers = [full.getJointId(name) for name in FINGERS]
    q0 = pin.neutral(full)
    q0[[full.joints[j].idx_q for j in fingers]] = 0.02
    return load_robot(TREE_URDF, base="base_link", tip="tool0"), pin.buildReducedModel(full, fingers, q0)


def states(n, count=6):
    return RNG.uniform(-2.5, 2.5, (count, 3, n))


def test_the_models_agree_on_the_joints():
    for robot, model in (ur5e(), tree()):
        assert model.nq == model.nv == robot.n
        assert [model.names[i] for i in range(1, model.njoints)] == list(robot.joint_names)


def test_rnea_gravity_and_mass_matrix_equal_pinocchios_on_the_ur5e():
    robot, model = ur5e()
    data, ws = model.createData(), DynamicsWorkspace(robot)
    np.testing.assert_array_equal(model.gravity.linear, [0.0, 0.0, -9.81])  # velkin's default gravity too
    for q, qd, qdd in states(robot.n):
        np.testing.assert_allclose(rnea(robot, q, qd, qdd, workspace=ws), pin.rnea(model, data, q, qd, qdd), rtol=0, atol=1e-10)
        np.testing.assert_allclose(ws.rnea(q, qd, qdd), pin.rnea(model, data, q, qd, qdd), rtol=0, atol=1e-10)
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        np.testing.assert_allclose(gravity_torques(robot, q, workspace=ws), g, rtol=0, atol=1e-10)
        np.testing.assert_allclose(ws.gravity_torques(q), g, rtol=0, atol=1e-10)
        np.testing.assert_allclose(coriolis_torques(robot, q, qd, ws), pin.rnea(model, data, q, qd, np.zeros(robot.n)) - g, rtol=0, atol=1e-10)
        np.testing.assert_allclose(coriolis_matrix(robot, q, qd, ws) @ qd, pin.computeCoriolisMatrix(model, data, q, qd) @ qd, rtol=0, atol=1e-10)
        upper = pin.crba(model, data, q).copy()  # Pinocchio fills the upper triangle
        M = np.triu(upper) + np.triu(upper, 1).T
        np.testing.assert_allclose(mass_matrix(robot, q, ws), M, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ws.mass_matrix(q), M, rtol=0, atol=1e-12)


def test_batched_dynamics_equal_pinocchio_configuration_by_configuration():
    robot, model = ur5e()
    data = model.createData()
    Q, Qd, Qdd = RNG.uniform(-2.5, 2.5, (3, 50, robot.n))
    np.testing.assert_allclose(rnea(robot, Q, Qd, Qdd), [pin.rnea(model, data, *x).copy() for x in zip(Q, Qd, Qdd)], rtol=0, atol=1e-10)
    np.testing.assert_allclose(gravity_torques(robot, Q), [pin.computeGeneralizedGravity(model, data, q).copy() for q in Q], rtol=0, atol=1e-10)


def test_a_custom_gravity_is_pinocchios_model_gravity():
    robot, model = ur5e()
    model.gravity.linear = np.array([1.5, -2.0, -7.0])
    data = model.createData()
    q, qd, qdd = states(robot.n, 1)[0]
    np.testing.assert_allclose(rnea(robot, q, qd, qdd, gravity=[1.5, -2.0, -7.0]), pin.rnea(model, data, q, qd, qdd), rtol=0, atol=1e-10)
    np.testing.assert_allclose(gravity_torques(robot, q, [1.5, -2.0, -7.0]), pin.computeGeneralizedGravity(model, data, q), rtol=0, atol=1e-10)


def pinocchio_jacobians(model, frame, q, qd, point=None):
    """(J, J_dot) of Pinocchio for each velkin frame at (q, qd), of frame ``frame`` moved to ``point`` (its coordinates)."""
    if point is not None:
        parent = model.frames[model.getFrameId(frame)]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(point, dtype=float))
        model.addFrame(pin.Frame(frame + "_point", parent.parentJoint, model.getFrameId(frame), placement, pin.OP_FRAME))
        frame += "_point"
    data = model.createData()
    fid = model.getFrameId(frame)
    pin.computeJointJacobiansTimeVariation(model, data, q, qd)
    pin.updateFramePlacements(model, data)
    return {
        name: (pin.getFrameJacobian(model, data, fid, rf), pin.getFrameJacobianTimeVariation(model, data, fid, rf))
        for name, rf in FRAMES.items()
    }


@pytest.mark.parametrize(
    "which, frame, point",
    [
        ("ur5e", "tool0", None),
        ("ur5e", "forearm_link", [0.1, -0.05, 0.2]),
        ("tree", "tool0", None),
        ("tree", "tool0", [0.01, 0.02, -0.03]),
        ("tree", "link3", [0.2, 0.0, 0.05]),
        ("tree", "gripper_body", None),
        ("tree", "camera_optical_frame", None),
    ],
)
def test_jacobian_and_jdot_equal_pinocchios_in_every_frame(which, frame, point):
    robot, model = ur5e() if which == "ur5e" else tree()
    for q, qd, _ in states(robot.n, 4):
        expected = pinocchio_jacobians(model.copy(), frame, q, qd, point)
        for name, (J, dJ) in expected.items():
            np.testing.assert_allclose(jacobian(robot, q, frame=name, link=frame, point=point), J, rtol=0, atol=1e-12, err_msg=name)
            np.testing.assert_allclose(jacobian_dot(robot, q, qd, frame=name, link=frame, point=point), dJ, rtol=0, atol=1e-11, err_msg=name)
