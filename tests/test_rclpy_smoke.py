"""Real rclpy in the project's venv: a JointState goes out and comes back in process."""
import os
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState


def test_joint_state_round_trip(ros_context, ros_domain_id):
    assert ros_context.get_domain_id() == ros_domain_id
    node = rclpy.create_node('velkin_smoke', namespace=f'/t{os.getpid()}_smoke', context=ros_context)
    received = []
    node.create_subscription(JointState, 'smoke/joint_states', received.append, 10)
    publisher = node.create_publisher(JointState, 'smoke/joint_states', 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)

    sent = JointState()
    sent.header.stamp = node.get_clock().now().to_msg()
    sent.header.frame_id = 'base_link'
    sent.name = ['shoulder', 'elbow', 'wrist']
    sent.position = [0.5, -1.25, 3.0]
    sent.velocity = [0.0, 0.1, -0.2]

    # Discovery between the publisher and the subscription takes a moment.
    deadline = time.monotonic() + 60.0  # against a hang only
    while not received and time.monotonic() < deadline:
        publisher.publish(sent)
        executor.spin_once(timeout_sec=0.05)

    executor.shutdown()
    node.destroy_node()

    assert received, 'no JointState arrived within 10 s'
    got = received[0]
    assert got.name == ['shoulder', 'elbow', 'wrist']
    assert list(got.position) == [0.5, -1.25, 3.0]
    assert list(got.velocity) == [0.0, 0.1, -0.2]
    assert list(got.effort) == []
    assert got.header.frame_id == 'base_link'
    assert got.header.stamp == sent.header.stamp
