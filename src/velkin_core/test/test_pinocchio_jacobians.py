"""velkin's Jacobians against Pinocchio (the test oracle), which parses the same URDF by itself.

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
REFERENCES = {"base": "LOCAL_WORLD_ALIGNED", "tool": "LOCAL", "space": "WORLD"}
LINKS = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link", "tool0"]


@pytest.fixture(scope="module")
def models():
    model = pin.buildModelFromUrdf(str(UR5E_URDF))
    return load_robot(str(UR5E_URDF)), model, model.createData()


def pinocchio_jacobian(model, data, q, link, frame, point=None):
    """Pinocchio's frame Jacobian of ``link`` (a new frame at ``point`` of it, when given) in velkin's ``frame``."""
    fid = model.getFrameId(link)
    if point is not None:
        parent = model.frames[fid]
        placement = parent.placement * pin.SE3(np.eye(3), np.asarray(point))
        fid = model.addFrame(pin.Frame(f"{link}_point", parent.parentJoint, placement, pin.FrameType.OP_FRAME))
        data = model.createData()
    return pin.computeFrameJacobian(model, data, q, fid, getattr(pin.ReferenceFrame, REFERENCES[frame]))


@pytest.mark.parametrize("frame", list(REFERENCES))
@pytest.mark.parametrize("link", LINKS)
def test_every_link_and_frame_matches_pinocchio(models, frame, link):
    robot, model, data = models
    rng = np.random.default_rng(len(link))
    Q = rng.uniform(-np.pi, np.pi, (10, robot.n))
    expected = np.array([pinocchio_jacobian(model, data, q, link, frame) for q in Q])
    np.testing.assert_allclose(jacobian(robot, Q, frame=frame, link=link), expected, atol=1e-12)
    workspace = KinematicsWorkspace(robot, frame=frame, link=link)
    for q, J in zip(Q, expected):
        np.testing.assert_allclose(jacobian(robot, q, frame=frame, link=link), J, atol=1e-12)
        np.testing.assert_allclose(workspace.jacobian(q), J, atol=1e-12)


@pytest.mark.parametrize("frame", list(REFERENCES))
def test_a_point_on_a_link_matches_a_pinocchio_frame_there(models, frame):
    robot, model, _ = models
    point = np.array([0.05, -0.12, 0.3])
    for q in np.random.default_rng(7).uniform(-np.pi, np.pi, (5, robot.n)):
        expected = pinocchio_jacobian(model.copy(), None, q, "forearm_link", frame, point)
        np.testing.assert_allclose(jacobian(robot, q, frame=frame, link="forearm_link", point=point), expected, atol=1e-12)


def test_tool_pose_matches_pinocchio(models):
    robot, model, data = models
    fid = model.getFrameId("tool0")
    for q in np.random.default_rng(3).uniform(-np.pi, np.pi, (5, robot.n)):
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(velkin_core.fk(robot, q), data.oMf[fid].homogeneous, atol=1e-12)
        np.testing.assert_allclose(KinematicsWorkspace(robot).pose(q), data.oMf[fid].homogeneous, atol=1e-12)
