"""twist_resolver under a flood of commands: what it acts on is the newest command received, never a queue's worth
behind; every command is counted, none is acted on out of order, a malformed newest gives way to the one before.

A burst is published while the executor does not run and is in the node's queue (reliable, acknowledged) before the
node sees any of it, so what the node does next is decided by its queue alone, not by timing.
"""
import math

import numpy as np
from geometry_msgs.msg import TwistStamped
from rclpy.duration import Duration
from sensor_msgs.msg import JointState

from velkin_core.kinematics import jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist_stamped
from velkin_nodes.twist_resolver import TwistResolver

UR5E = load_robot("ur5e")
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
CMD, JOG, OUT = "/twist_resolver/twist_cmd", "/twist_resolver/joint_jog", "/twist_resolver/joint_command"
LONG = 60.0  # s: deadlines against a hang only
BURST = 300


def twist(k):
    """The k-th twist of a burst: each one distinct, all well inside the speed caps."""
    return np.array([0.0002 * k, -0.0001 * k, 0.00005 * k, 0.0, 0.0, 0.0005 * k])


def resolver(harness):
    """An integrating resolver that holds a command for the whole test, its joint_command recorder and the twist and
    jog publishers (deep enough for a burst), once it is running."""
    node = harness.start(TwistResolver, robot="ur5e", integrate=True, initial_positions=Q0, rate=100.0,
                         command_timeout=30.0)
    out = harness.record(JointState, OUT, qos=5000)
    pubs = harness.publisher(TwistStamped, CMD, qos=1000), harness.publisher(JointState, JOG, qos=1000)
    for pub in pubs:
        harness.connect(pub)
    assert harness.spin_until(lambda: out, LONG)
    return node, out, pubs


def burst(harness, pub, messages):
    """Publish all messages without spinning the executor, and wait until the node's queue has acknowledged them."""
    for msg in messages:
        pub.publish(msg)
    assert pub.wait_for_all_acked(Duration(seconds=LONG)), "the burst was not acknowledged"


def realised(msg):
    """The twist a joint_command realises, J(q) qdot with q = position - qdot dt (base frame)."""
    qd = np.array(msg.velocity)
    return jacobian(UR5E, np.array(msg.position) - qd * 0.01) @ qd


def test_a_burst_is_acted_on_at_its_newest_twist(harness):
    node, out, (pub, _) = resolver(harness)
    commands, start = node.counters["commands"], len(out)
    burst(harness, pub, [array_to_twist_stamped(twist(k), "") for k in range(BURST)])
    moving = lambda: [m for m in out[start:] if any(m.velocity)]  # noqa: E731
    assert harness.spin_until(lambda: len(moving()) >= 3 and node.counters["commands"] == commands + BURST, LONG)
    # Every output after the burst realises its last twist: none of the 299 before it was acted on.
    for m in moving():
        np.testing.assert_allclose(realised(m), twist(BURST - 1), atol=1e-9)
    assert node.counters["coalesced"] >= BURST - 1


def test_the_newest_command_wins_across_topics(harness):
    node, out, (pub, jog_pub) = resolver(harness)
    jog = JointState(name=["elbow_joint"], velocity=[0.01])
    is_jog = lambda m: np.allclose(m.velocity, [0, 0, 0.01, 0, 0, 0], rtol=0, atol=1e-12)  # noqa: E731
    is_last_twist = lambda m: np.allclose(realised(m), twist(49), rtol=0, atol=1e-9)  # noqa: E731
    twists = [array_to_twist_stamped(twist(k), "") for k in range(1, 50)]
    for first, then, expected, before in ((pub, jog_pub, is_jog, None), (jog_pub, pub, is_last_twist, is_jog)):
        start = len(out)
        burst(harness, first, [jog] if first is jog_pub else twists)
        burst(harness, then, [jog] if then is jog_pub else twists)

        def after_burst():
            """Moving outputs since the burst, less those of the command before it (timer steps that ran first)."""
            moving = [m for m in out[start:] if any(m.velocity)]
            while moving and before is not None and before(moving[0]):
                moving.pop(0)
            return moving

        assert harness.spin_until(lambda: len(after_burst()) >= 3, LONG)
        assert all(expected(m) for m in after_burst()), [list(m.velocity) for m in after_burst()[:3]]


def test_a_malformed_newest_gives_way_to_the_one_before(harness):
    node, out, (pub, _) = resolver(harness)
    commands, start = node.counters["commands"], len(out)
    nan = TwistStamped()
    nan.twist.linear.x = math.nan
    burst(harness, pub, [array_to_twist_stamped(twist(k), "") for k in range(1, 50)] + [nan])
    assert harness.spin_until(lambda: node.drops["bad_twist"] == 1 and sum(1 for m in out[start:] if any(m.velocity)) >= 3,
                              LONG), node.drops
    assert node.counters["commands"] == commands + 49  # the NaN one is dropped, not a command
    for m in out[start:]:
        if any(m.velocity):
            np.testing.assert_allclose(realised(m), twist(49), atol=1e-9)
            assert np.all(np.isfinite(m.position))


def test_the_simulated_arm_reaches_each_command_while_commands_step_it(harness):
    """integrate mode, commands faster than the rate (so they, not the timer, step the loop): each joint_states is
    where the joint_command before it said the arm would be, position + qdot dt, and carries that command's qdot."""
    node, out, (pub, _) = resolver(harness)
    states = harness.record(JointState, "/joint_states", qos=5000)
    assert harness.spin_until(lambda: states, LONG)
    start = len(out)
    for k in range(1, 201):
        pub.publish(array_to_twist_stamped(twist(k), ""))
        harness.spin_for(0.003)
    assert harness.spin_until(lambda: len(out) >= start + 50 and len(states) >= 50, LONG)
    commands = {tuple(m.velocity): np.array(m.position) for m in out}
    pairs = 0
    for before, after in zip(states, states[1:]):
        q, qd = np.array(before.position), np.array(before.velocity)
        np.testing.assert_allclose(after.position, q + qd * 0.01, rtol=0, atol=1e-12)
        if any(qd):  # the command published at q with this velocity named the position the arm then reached
            np.testing.assert_allclose(commands[tuple(before.velocity)], after.position, rtol=0, atol=1e-12)
            pairs += 1
    assert pairs >= 20
