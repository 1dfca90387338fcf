"""velkin's Jacobians against Pinocchio (the test oracle), which parses the same URDF by itself.

Two URDFs: the built-in UR5e, and a tree (an arm with a camera, a flange and a gripper whose fingers are
joints off the chain, test/data/arm_with_gripper.urdf), where velkin's columns are Pinocchio's columns
of the chain joints.

Frames: velkin ``base`` = Pinocchio LOCAL_WORLD_ALIGNED (velocity of the frame origin, base axes),
``tool`` = LOCAL (the frame's own axes), ``space`` = WORLD (the body point at the base origin, base
axes; Lynch & Park's J_s). Both order twists [v; w].
"""

import pathlib

import numpy as np
import pytest

import velkin_core
from velkin_core import jacobian, load_robot
from velkin_core.kinematics import KinematicsWorkspace

pin = pytest.importorskip("pinocchio")

UR5E_URDF = pathlib.Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf"
TREE_URDF = pathlib.Path(__file__).parent / "data" / "arm_with_gripper.urdf"
REFERENCES = {"base": "LOCAL_WORLD_ALIGNED", "tool": "LOCAL", "space": "WORLD"}
LINKS = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link", "tool0"]
TREE_LINKS = ["link1", "cable_guide", "link3", "camera_optical_frame", "link6", "flange", "tool0", "gripper_body", "lamp"]


class Oracle:
    """Pinocchio's model of a URDF and the map from velkin's chain to its configuration and velocity vectors."""

    def __init__(self, urdf, robot):
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.data = self.model.createData()
        joints = [self.model.joints[self.model.getJointId(name)] for name in robot.joint_names]
        self.iq = [j.idx_q for j in joints]
        self.iv = [j.idx_v for j in joints]

    def q(self, q_chain):
        q = pin.neutral(self.model)
        q[self.iq] = q_chain
        return q

    def jacobian(self, q_chain, link, frame, point=None):
        """Pinocchio's frame Jacobian of ``link`` (a new frame at ``point`` of it, when given) in velkin's ``frame``."""
        model, data = self.model, self.data
        fid = model.getFrameId(link)
        if point is not None:
            model = model.copy()
            parent = model.frames[fid]
            placement = parent.placement * pin.SE3(np.eye(3), np.asarray(point))
            fid = model.addFrame(pin.Frame(f"{link}_point", parent.parentJoint, placement, pin.FrameType.OP_FRAME))
            data = model.createData()
        J = pin.computeFrameJacobian(model, data, self.q(q_chain), fid, getattr(pin.ReferenceFrame, REFERENCES[frame]))
        return J[:, self.iv]


@pytest.fixture(scope="module", params=["ur5e", "tree"])
def models(request):
    urdf = UR5E_URDF if request.param == "ur5e" else TREE_URDF
    robot = load_robot(str(urdf), tip="tool0")
    return robot, Oracle(urdf, robot), LINKS if request.param == "ur5e" else TREE_LINKS


@pytest.mark.parametrize("frame", list(REFERENCES))
def test_every_link_and_frame_matches_pinocchio(models, frame):
    robot, oracle, links = models
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, (10, robot.n))
    for link in links:
        expected = np.array([oracle.jacobian(q, link, frame) for q in Q])
        np.testing.assert_allclose(jacobian(robot, Q, frame=frame, link=link), expected, atol=1e-12)
        workspace = KinematicsWorkspace(robot, frame=frame, link=link)
        for q, J in zip(Q, expected):
            np.testing.assert_allclose(jacobian(robot, q, frame=frame, link=link), J, atol=1e-12)
            np.testing.assert_allclose(workspace.jacobian(q), J, atol=1e-12)


@pytest.mark.parametrize("frame", list(REFERENCES))
def test_a_point_on_a_link_matches_a_pinocchio_frame_there(models, frame):
    robot, oracle, links = models
    point = np.array([0.05, -0.12, 0.3])
    for q in np.random.default_rng(7).uniform(-np.pi, np.pi, (5, robot.n)):
        expected = oracle.jacobian(q, links[2], frame, point)
        np.testing.assert_allclose(jacobian(robot, q, frame=frame, link=links[2], point=point), expected, atol=1e-12)


def test_tool_pose_matches_pinocchio(models):
    robot, oracle, _ = models
    fid = oracle.model.getFrameId("tool0")
    for q in np.random.default_rng(3).uniform(-np.pi, np.pi, (5, robot.n)):
        pin.framesForwardKinematics(oracle.model, oracle.data, oracle.q(q))
        expected = oracle.data.oMf[fid].homogeneous
        np.testing.assert_allclose(velkin_core.fk(robot, q), expected, atol=1e-12)
        np.testing.assert_allclose(KinematicsWorkspace(robot).pose(q), expected, atol=1e-12)


def test_links_fixed_beside_the_chain_are_frames_and_links_behind_a_finger_are_not():
    robot = load_robot(str(TREE_URDF), tip="tool0")
    assert robot.frame("camera_optical_frame")[0] == 4 and robot.frame("lamp")[0] == 0
    with pytest.raises(velkin_core.VelkinError, match="right_pad"):
        robot.frame("right_pad")  # it moves with right_jaw_joint
