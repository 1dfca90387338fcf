"""frame_ids with tf2's leading "/" are the frame without it; a second node of the same name is warned about."""
import numpy as np
from rclpy.parameter import Parameter
from geometry_msgs.msg import TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState

from velkin_core.kinematics import jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist_stamped
from velkin_nodes.jacobian_server import JacobianServer
from velkin_nodes.node.base import NAME_CHECK_DELAY
from velkin_nodes.twist_resolver import TwistResolver
from velkin_nodes.wrench_to_torque import WrenchToTorque

UR5E = load_robot("ur5e")
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]


def test_twist_frame_id_with_a_leading_slash(harness):
    node = harness.start(TwistResolver, robot="ur5e", integrate=True, initial_positions=Q0, unstamped_frame="/tool0")
    out = harness.record(JointState, "/twist_resolver/joint_command", qos=100)
    pub = harness.publisher(TwistStamped, "/twist_resolver/twist_cmd")
    harness.connect(pub)
    xi = np.array([0.02, 0.0, -0.01, 0.0, 0.05, 0.0])
    assert harness.publish_until(pub, array_to_twist_stamped(xi, "/tool0"), lambda: any(any(m.velocity) for m in out), 5.0)
    m = next(m for m in out if any(m.velocity))
    np.testing.assert_allclose(jacobian(UR5E, np.array(Q0), frame="tool") @ np.array(m.velocity), xi, atol=1e-9)
    assert node.drops["unknown_frame"] == 0
    assert not node.set_parameters([Parameter("unstamped_frame", value="/nowhere")])[0].successful


def test_wrench_frame_id_with_a_leading_slash(harness):
    node = harness.start(WrenchToTorque, robot="ur5e")
    efforts = harness.record(JointState, "/wrench_to_torque/joint_efforts")
    js = harness.publisher(JointState, "joint_states")
    wrench = harness.publisher(WrenchStamped, "/wrench_to_torque/wrench")
    harness.connect(js)
    harness.connect(wrench)
    assert harness.publish_until(js, JointState(name=list(UR5E.joint_names), position=Q0), lambda: node.q is not None, 5.0)
    msg = WrenchStamped()
    msg.header.frame_id = "/" + UR5E.tip
    msg.wrench.force.z = 10.0
    assert harness.publish_until(wrench, msg, lambda: efforts, 5.0)
    J_tool = jacobian(UR5E, np.array(Q0), frame="tool")
    np.testing.assert_allclose(efforts[0].effort, J_tool.T @ np.array([0, 0, 10.0, 0, 0, 0]), atol=1e-9)
    assert node.drops["bad_wrench"] == 0


def test_a_second_node_of_the_same_name_is_warned_about(harness):
    first = harness.start(JacobianServer, robot="ur5e")
    other = harness.start(JacobianServer, name="jacobian_server_2", robot="ur5e")
    warnings = {first: [], other: []}
    for node in warnings:
        node.get_logger().warning = lambda msg, _w=warnings[node], **kw: _w.append(msg)
    second = harness.start(JacobianServer, robot="ur5e")
    warnings[second] = []
    second.get_logger().warning = lambda msg, **kw: warnings[second].append(msg)
    assert harness.spin_until(lambda: warnings[second], NAME_CHECK_DELAY + 10.0)
    harness.spin_for(0.2)
    assert "another node is named" in warnings[second][0] and first.get_fully_qualified_name() in warnings[second][0]
    assert not warnings[other]  # its name is its own
