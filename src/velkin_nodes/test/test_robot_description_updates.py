"""A new URDF on /robot_description under a moving arm: robot_description_updates = when_idle (deferred until no
command is live), never (refused), always (applied at once, but never a new joint set under a live command).

twist_resolver simulates the arm (integrate mode) and takes its model from the topic; the test streams a twist,
publishes a model with a 10 cm longer forearm meanwhile, and checks from the published joint_states which model the
velocities were resolved with: J(q) qdot equals the commanded twist for one model and not for the other.
"""
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

import velkin_core
from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist_stamped
from velkin_nodes.node.qos import ROBOT_DESCRIPTION_QOS
from velkin_nodes.twist_resolver import TwistResolver

URDF = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()
LONGER = URDF.replace('<origin xyz="-0.3922 0 0.1333"', '<origin xyz="-0.4922 0 0.1333"')  # the forearm, +10 cm
RENAMED = LONGER.replace('"wrist_3_joint"', '"wrist_3_joint_b"')  # and another joint set
ORIGINAL, LONG = load_robot(URDF), load_robot(LONGER)
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
XI = np.array([0.03, -0.02, 0.02, 0.0, 0.05, 0.1])


def resolved_with(robot, m):
    """Whether the velocity of joint_states m realises XI with robot's Jacobian (in the base frame)."""
    return bool(np.allclose(jacobian(robot, np.array(m.position)) @ np.array(m.velocity), XI, rtol=0, atol=1e-9))


@pytest.fixture
def arm(harness):
    """(node, states, description publisher, twist message sender) for a policy: the arm on the original UR5e."""
    def make(policy):
        node = harness.start(TwistResolver, integrate=True, initial_positions=Q0, rate=100.0, robot_description_updates=policy)
        states = harness.record(JointState, "/joint_states", qos=1000)
        description = harness.publisher(String, "/robot_description", qos=ROBOT_DESCRIPTION_QOS)
        description.publish(String(data=URDF))
        assert harness.spin_until(lambda: node.robot is not None, 30.0)
        twist = harness.publisher(TwistStamped, "/twist_resolver/twist_cmd")
        harness.connect(twist)

        def stream_until(until):
            return harness.publish_until(twist, array_to_twist_stamped(XI, ""), until, timeout=60.0, period=0.01)

        return node, states, description, stream_until

    return make


def moving_steps(states, since):
    return [m for m in states[since:] if any(m.velocity)]


def test_when_idle_defers_an_update_until_the_arm_stops(harness, arm):
    node, states, description, stream_until = arm("when_idle")
    original = node.robot
    assert stream_until(lambda: len(moving_steps(states, 0)) >= 5)
    description.publish(String(data=LONGER))
    assert stream_until(lambda: node.counters["robot_description_deferred"] == 1)
    n = len(states)
    assert stream_until(lambda: len(moving_steps(states, n)) >= 20)  # moving on with the old model
    assert node.robot is original
    assert all(resolved_with(ORIGINAL, m) and not resolved_with(LONG, m) for m in moving_steps(states, n))
    # No more twists: the command times out, the arm stops, and then the deferred model is put in place.
    assert harness.spin_until(lambda: node.robot is not original, 30.0)
    assert not node.command_live()
    np.testing.assert_array_equal(fk(node.robot, np.array(Q0)), fk(LONG, np.array(Q0)))
    n = len(states)
    assert stream_until(lambda: len(moving_steps(states, n)) >= 10)
    assert all(resolved_with(LONG, m) for m in moving_steps(states, n)[3:])  # the first may be in flight


def test_never_refuses_an_update_and_reports_it(harness, arm):
    node, states, description, stream_until = arm("never")
    original = node.robot
    assert stream_until(lambda: len(moving_steps(states, 0)) >= 5)
    description.publish(String(data=LONGER))
    assert stream_until(lambda: node.drops["robot_description_refused"] == 1)
    assert harness.spin_until(lambda: not node.command_live())  # idle now: still refused
    description.publish(String(data=LONGER))
    assert harness.spin_until(lambda: node.drops["robot_description_refused"] == 2)
    assert node.robot is original and node.counters["robot_description_deferred"] == 0
    n = len(states)
    assert stream_until(lambda: len(moving_steps(states, n)) >= 10)
    assert all(resolved_with(ORIGINAL, m) for m in moving_steps(states, n))


def test_always_applies_at_once_but_defers_a_new_joint_set(harness, arm):
    node, states, description, stream_until = arm("always")
    original = node.robot
    assert stream_until(lambda: len(moving_steps(states, 0)) >= 5)
    description.publish(String(data=LONGER))
    assert stream_until(lambda: node.robot is not original)  # while the arm moves
    longer = node.robot
    n = len(states)
    assert stream_until(lambda: len(moving_steps(states, n)) >= 10)
    assert all(resolved_with(LONG, m) for m in moving_steps(states, n)[3:])
    description.publish(String(data=RENAMED))
    assert stream_until(lambda: node.counters["robot_description_deferred"] == 1)
    assert node.robot is longer and "wrist_3_joint" in node.robot.joint_names
    assert harness.spin_until(lambda: "wrist_3_joint_b" in node.robot.joint_names, 30.0)  # once the arm is idle
    assert not node.command_live()
