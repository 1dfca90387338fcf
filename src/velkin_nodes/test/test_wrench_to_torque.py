"""wrench_to_torque in process: tau = J^T F from wrenches in any chain frame, gravity compensation, the estimate."""
import math
import pathlib

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from velkin_core.dynamics import gravity_torques
from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_core.se3 import inv_transform, wrench_transform
from velkin_msgs_adapters.geometry import array_to_wrench_stamped
from velkin_nodes.wrench_to_torque import WrenchToTorque

PLANAR = load_robot("planar2r")
UR5E = load_robot("ur5e")
Q_UR = np.array([0.3, -1.1, 1.4, -0.9, 1.2, 0.4])


def js(robot, q, effort=None):
    msg = JointState(name=list(robot.joint_names), position=[float(v) for v in q])
    if effort is not None:
        msg.effort = [float(v) for v in effort]
    return msg


@pytest.fixture
def rig(harness):
    def make(robot_name, **params):
        node = harness.start(WrenchToTorque, robot=robot_name, **params)
        efforts = harness.record(JointState, "/wrench_to_torque/joint_efforts")
        estimates = harness.record(WrenchStamped, "/wrench_to_torque/estimated_wrench")
        jpub = harness.publisher(JointState, "joint_states")
        wpub = harness.publisher(WrenchStamped, "/wrench_to_torque/wrench")
        harness.connect(jpub)
        harness.connect(wpub)
        return node, jpub, wpub, efforts, estimates

    return make


def test_seeds_2r_torque_example(harness, rig):
    """Spong's 2R: a force F at the tip, tau = J^T F: tau1 = -(s1 + s12) fx + (c1 + c12) fy, tau2 = -s12 fx + c12 fy.

    A WrenchStamped acts at the origin of its frame_id in its axes: the tip force (2, -3) in base axes is sent
    in the tool frame tool0, i.e. rotated by -(q1 + q2).
    """
    node, jpub, wpub, efforts, _ = rig("planar2r")
    q = [0.4, 0.9]
    jpub.publish(js(PLANAR, q))
    assert harness.spin_until(lambda: node.q is not None, 5.0)
    c, s = math.cos(1.3), math.sin(1.3)
    wpub.publish(array_to_wrench_stamped([c * 2.0 + s * -3.0, -s * 2.0 + c * -3.0, 0, 0, 0, 0], "tool0"))
    assert harness.spin_until(lambda: efforts, 5.0)
    s1, c1, s12, c12 = math.sin(0.4), math.cos(0.4), math.sin(1.3), math.cos(1.3)
    expected = [-(s1 + s12) * 2.0 + (c1 + c12) * -3.0, -s12 * 2.0 + c12 * -3.0]
    np.testing.assert_allclose(efforts[-1].effort, expected, atol=1e-12)
    assert list(efforts[-1].name) == ["joint1", "joint2"] and list(efforts[-1].position) == q


def test_wrench_in_a_link_frame_is_moved_to_the_tool(harness, rig):
    node, jpub, wpub, efforts, _ = rig("ur5e")
    jpub.publish(js(UR5E, Q_UR))
    assert harness.spin_until(lambda: node.q is not None, 5.0)
    F_link = np.array([5.0, -2.0, 10.0, 0.3, 0.1, -0.2])
    link = UR5E.joints[3].link  # a link of the chain, e.g. a wrist-mounted force-torque sensor
    wpub.publish(array_to_wrench_stamped(F_link, link))
    assert harness.spin_until(lambda: efforts, 5.0)
    # Independent check: move the wrench to the base axes at the tool point by hand, then J_base^T F.
    T_tool = fk(UR5E, Q_UR)
    T_link = fk(UR5E, Q_UR, frame=link)
    F_tool = wrench_transform(inv_transform(T_tool) @ T_link) @ F_link
    R = T_tool[:3, :3]
    F_base_at_tool = np.concatenate([R @ F_tool[:3], R @ F_tool[3:]])
    np.testing.assert_allclose(efforts[-1].effort, jacobian(UR5E, Q_UR).T @ F_base_at_tool, atol=1e-9)
    # Power balance tau . qdot = F . (J qdot) for an arbitrary qdot.
    qd = np.array([0.1, -0.2, 0.3, 0.05, -0.4, 0.2])
    assert np.dot(efforts[-1].effort, qd) == pytest.approx(F_base_at_tool @ (jacobian(UR5E, Q_UR) @ qd), abs=1e-9)


def test_gravity_compensation(harness, rig):
    node, jpub, wpub, efforts, _ = rig("ur5e", gravity_compensation=True)
    jpub.publish(js(UR5E, Q_UR))
    assert harness.spin_until(lambda: efforts, 5.0)  # published on joint_states when compensating
    g = gravity_torques(UR5E, Q_UR)
    np.testing.assert_allclose(efforts[-1].effort, g, atol=1e-9)
    assert np.abs(g).max() > 1.0  # a real load, not zeros
    F = np.array([0.0, 0.0, -20.0, 0.0, 0.0, 0.0])
    wpub.publish(array_to_wrench_stamped(F, "base_link"))
    assert harness.spin_until(lambda: len(efforts) >= 2, 5.0)
    # A force at the base origin (frame base_link): the space-frame wrench, tau = J_s^T F + g.
    np.testing.assert_allclose(efforts[-1].effort, g + jacobian(UR5E, Q_UR, frame="space").T @ F, atol=1e-9)
    assert node.set_parameters([Parameter("gravity_compensation", value=False)])[0].successful


def test_gravity_compensation_needs_inertia(harness, tmp_path):
    with pytest.raises(Exception, match="inertial"):
        harness.start(WrenchToTorque, robot="planar3r", gravity_compensation=True)


def test_estimated_wrench_from_measured_efforts(harness, rig):
    node, jpub, wpub, efforts, estimates = rig("ur5e")
    F = np.array([3.0, -4.0, 5.0, 0.2, -0.1, 0.3])  # tool frame
    tau = jacobian(UR5E, Q_UR, frame="tool").T @ F
    jpub.publish(js(UR5E, Q_UR, effort=tau))
    assert harness.spin_until(lambda: estimates, 5.0)
    est = estimates[-1]
    assert est.header.frame_id == "tool0"
    got = [est.wrench.force.x, est.wrench.force.y, est.wrench.force.z, est.wrench.torque.x, est.wrench.torque.y, est.wrench.torque.z]
    np.testing.assert_allclose(got, F, atol=1e-6)


def test_estimate_bounded_at_a_singularity(harness, rig):
    node, jpub, wpub, efforts, estimates = rig("ur5e")
    q = Q_UR.copy()
    q[4] = 0.0  # wrist singularity
    jpub.publish(js(UR5E, q, effort=[0.0, 0.0, 0.0, 1.0, 0.0, 1.0]))
    assert harness.spin_until(lambda: estimates, 5.0)
    est = estimates[-1].wrench
    values = [est.force.x, est.force.y, est.force.z, est.torque.x, est.torque.y, est.torque.z]
    assert np.all(np.isfinite(values)) and np.linalg.norm(values) < 1e3


def test_malformed_wrenches_dropped(harness, rig):
    node, jpub, wpub, efforts, _ = rig("planar2r")
    wpub.publish(array_to_wrench_stamped([1.0, 0, 0, 0, 0, 0], "base_link"))  # before joint_states
    assert harness.spin_until(lambda: node.drops["no_joint_states"] == 1, 5.0)
    jpub.publish(js(PLANAR, [0.1, 0.2]))
    assert harness.spin_until(lambda: node.q is not None, 5.0)
    nan = WrenchStamped()
    nan.header.frame_id = "base_link"
    nan.wrench.force.x = math.nan
    wpub.publish(nan)
    wpub.publish(array_to_wrench_stamped([1.0, 0, 0, 0, 0, 0], "no_such_frame"))
    assert harness.spin_until(lambda: node.drops["bad_wrench"] == 2, 5.0), node.drops
    assert not efforts
    wpub.publish(array_to_wrench_stamped([1.0, 0, 0, 0, 0, 1.0], ""))  # empty frame_id = base link
    assert harness.spin_until(lambda: efforts, 5.0)
    np.testing.assert_allclose(efforts[-1].effort, jacobian(PLANAR, [0.1, 0.2], frame="space").T @ [1.0, 0, 0, 0, 0, 1.0], atol=1e-12)


def test_gravity_counts_the_fingers_where_joint_states_put_them(harness, rig):
    """A gripper's fingers hang off the chain: at zero until joint_states gives their positions, then where it puts them."""
    urdf = pathlib.Path(__file__).parents[2] / "velkin_core" / "test" / "data" / "arm_with_gripper.urdf"
    robot = load_robot(str(urdf), tip="tool0")
    fingers = list(robot.branch_joint_names)
    assert fingers
    node, jpub, _, efforts, _ = rig(str(urdf), tip_link="tool0", gravity_compensation=True)
    q = np.array([0.2, -0.7, 0.9, 0.3, -1.1, 0.5])
    jpub.publish(js(robot, q))
    assert harness.spin_until(lambda: efforts, 5.0)
    np.testing.assert_allclose(efforts[-1].effort, gravity_torques(robot, q), atol=1e-9)
    open_positions = {name: 0.02 + 0.01 * k for k, name in enumerate(fingers)}
    opened = robot.with_branch_positions(open_positions)
    assert np.abs(gravity_torques(opened, q) - gravity_torques(robot, q)).max() > 1e-4  # the fingers' moment changes
    msg = js(robot, q)
    msg.name = list(msg.name) + list(open_positions)
    msg.position = list(msg.position) + list(open_positions.values())
    jpub.publish(msg)
    assert harness.spin_until(lambda: len(efforts) >= 2, 5.0)
    np.testing.assert_allclose(efforts[-1].effort, gravity_torques(opened, q), atol=1e-9)


def test_effort_command_carries_the_joint_efforts_for_an_effort_controller(harness, rig):
    from std_msgs.msg import Float64MultiArray

    node, jpub, wpub, efforts, _ = rig("ur5e", gravity_compensation=True, publish_effort_command=True)
    commands = harness.record(Float64MultiArray, "/wrench_to_torque/effort_command")
    assert harness.spin_until(lambda: node.pub_command.get_subscription_count(), 5.0)
    jpub.publish(js(UR5E, Q_UR))
    assert harness.spin_until(lambda: commands and efforts, 5.0)
    np.testing.assert_allclose(commands[-1].data, gravity_torques(UR5E, Q_UR), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(commands[-1].data, efforts[-1].effort)  # the same efforts, chain order
    F = np.array([0.0, 0.0, 10.0, 0.0, 0.0, 0.0])
    wpub.publish(array_to_wrench_stamped(F, "tool0"))
    assert harness.spin_until(lambda: len(commands) >= 2, 5.0)
    expected = jacobian(UR5E, Q_UR, frame="tool").T @ F + gravity_torques(UR5E, Q_UR)
    np.testing.assert_allclose(commands[-1].data, expected, rtol=0, atol=1e-12)


def test_effort_command_is_off_by_default(harness, rig):
    node, *_ = rig("ur5e")
    assert node.pub_command is None and node.p.publish_effort_command is False
