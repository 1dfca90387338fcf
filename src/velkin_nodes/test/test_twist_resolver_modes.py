"""twist_resolver's pose and jog modes: a target pose reached from random starts in every frame, a jog that moves only
the joints it names, the newest command of any mode winning, malformed commands counted and dropped."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_core.resolver import pose_error
from velkin_core.se3 import inv_transform, transform
from velkin_core.speed import cap_twist
from velkin_msgs_adapters.geometry import array_to_twist_stamped, matrix_to_pose_stamped
from velkin_nodes.command_modes import JointJog, PoseTarget
from velkin_nodes.twist_resolver import TwistResolver

UR5E = load_robot("ur5e")
Q0 = np.array([0.0, -1.2, 1.5, -0.5, 1.2, 0.0])
POSE, JOG, CMD = "/twist_resolver/pose_cmd", "/twist_resolver/joint_jog", "/twist_resolver/twist_cmd"
OUT, STATUS = "/twist_resolver/joint_command", "/twist_resolver/status"
FRAMES = ["", "base_link", "tool0", "shoulder_link", "forearm_link", "wrist_2_link", "/wrist_3_link"]
LONG = 60.0  # s: deadlines only against a hang (conditions are waited for, not timed)
TIMEOUT = 2.0  # s: command_timeout where a test needs a command to last (a loaded machine can stall a timer for 0.5 s)


def statuses(msgs):
    return [kv.value for m in msgs for kv in m.status[0].values if kv.key == "status"]


def errors(q, target):
    e = pose_error(fk(UR5E, q), target)
    return np.linalg.norm(e[:3]), np.linalg.norm(e[3:])


def start(harness, **params):
    node = harness.start(TwistResolver, **{"robot": "ur5e", "integrate": True, "initial_positions": list(Q0), **params})
    out = harness.record(JointState, OUT, qos=5000)
    states = harness.record(JointState, "/joint_states", qos=5000)
    status = harness.record(DiagnosticArray, STATUS, qos=1000)
    assert harness.spin_until(lambda: states, LONG)
    return node, out, states, status


def send(harness, pub, node, msg):
    """Publish one command and wait until the node has taken it."""
    count = node.counters["commands"]
    pub.publish(msg)
    assert harness.spin_until(lambda: node.counters["commands"] > count, LONG)


def assert_within_limits(out, states, caps):
    qd = np.array([m.velocity for m in out])
    assert np.all(np.isfinite(qd)) and np.abs(qd).max() <= math.pi * (1 + 1e-9)
    for m in states:
        v, w = (np.linalg.norm(x) for x in np.split(jacobian(UR5E, np.array(m.position)) @ np.array(m.velocity), 2))
        assert v <= caps[0] + 1e-9 and w <= caps[1] + 1e-9


def test_pose_reached_from_20_random_starts_in_every_frame(harness):
    caps = (1.0, 3.0)
    node, out, states, status = start(harness, max_linear_speed=caps[0], max_angular_speed=caps[1], pose_linear_gain=30.0,
                                      pose_angular_gain=30.0, command_timeout=TIMEOUT)
    pub = harness.publisher(PoseStamped, POSE)
    harness.connect(pub)
    rng = np.random.default_rng(11)
    for k in range(20):
        frame = FRAMES[k % len(FRAMES)]
        goal = fk(UR5E, Q0 + rng.uniform(-0.4, 0.4, 6))  # each start is where the last target left the arm
        where = fk(UR5E, node.q, frame.lstrip("/") or "base_link")  # the frame now: the node converts on receipt
        seen = len(status)
        send(harness, pub, node, matrix_to_pose_stamped(inv_transform(where) @ goal, frame))  # one message per target
        target = node.command.pose
        np.testing.assert_allclose(target, goal, atol=2e-3)  # to the arm's motion between reading q and the receipt
        assert harness.spin_until(lambda: "reached" in statuses(status[seen:]), LONG), (k, frame, errors(node.q, target))
        linear, angular = errors(node.q, target)
        assert linear <= 1e-3 and angular <= 1e-2, (k, frame, linear, angular)
    assert_within_limits(out, states, caps)
    assert np.abs(np.array([m.velocity for m in out])).max() > 1.0  # the targets were far enough to need speed


def test_pose_in_a_moving_frame_is_taken_where_that_frame_is_on_receipt(harness):
    """Feedback mode at a fixed q: the target is fk(q, frame) @ pose, and the first command is the CLIK twist K e."""
    node = harness.start(TwistResolver, robot="ur5e", joint_state_timeout=0.0, pose_linear_gain=4.0, pose_angular_gain=2.0)
    out = harness.record(JointState, OUT, qos=100)
    fb, pub = harness.publisher(JointState, "joint_states"), harness.publisher(PoseStamped, POSE)
    harness.connect(fb), harness.connect(pub)
    q = np.array([0.3, -1.0, 1.2, -0.8, 1.0, 0.5])
    fb.publish(JointState(name=list(UR5E.joint_names), position=list(q)))
    assert harness.spin_until(lambda: node.q is not None, LONG)
    local = transform(np.eye(3), [0.0, 0.0, 0.05]) @ np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    send(harness, pub, node, matrix_to_pose_stamped(local, "forearm_link"))
    np.testing.assert_allclose(node.command.pose, fk(UR5E, q, "forearm_link") @ local, atol=1e-12)
    assert node.command.frame == "forearm_link"
    assert harness.spin_until(lambda: any(any(m.velocity) for m in out), LONG)
    qd = np.array(next(m.velocity for m in out if any(m.velocity)))
    twist, _ = cap_twist(np.repeat([4.0, 2.0], 3) * pose_error(fk(UR5E, q), node.command.pose), 0.5, 1.5)
    np.testing.assert_allclose(jacobian(UR5E, q) @ qd, twist, atol=1e-9)  # what the arm does: the capped K e


def test_one_pose_message_is_followed_to_the_target_then_expires(harness):
    """A pose target does not expire while the tool approaches it; once reached it expires as a twist does."""
    node, out, states, status = start(harness, command_timeout=TIMEOUT)
    pub = harness.publisher(PoseStamped, POSE)
    harness.connect(pub)
    send(harness, pub, node, matrix_to_pose_stamped(transform(np.eye(3), [0.0, 0.0, 0.15]), "tool0"))  # 15 cm along z
    target = node.command.pose
    assert harness.spin_until(lambda: "reached" in statuses(status), LONG)
    assert harness.spin_until(lambda: node.status == "timed_out" and not any(out[-1].velocity), LONG)
    linear, angular = errors(node.q, target)
    assert linear <= 1e-3 and angular <= 1e-2
    # One the arm cannot reach (3 m further out from the base axis): it stretches towards it, then the target expires
    # (creeping closer by less than a hundredth of a tolerance per step does not count as approaching it).
    assert node.set_parameters([Parameter("pose_linear_tolerance", value=0.02)])[0].successful
    far = fk(UR5E, node.q)
    outward = far[:3, 3] * [1.0, 1.0, 0.0]
    far[:3, 3] += 3.0 * outward / np.linalg.norm(outward)
    start_distance = errors(node.q, far)[0]
    seen = len(status)
    send(harness, pub, node, matrix_to_pose_stamped(far, ""))
    assert node.status != "timed_out"
    assert harness.spin_until(lambda: node.status == "timed_out" and not any(out[-1].velocity), LONG)
    assert "reached" not in statuses(status[seen:])
    assert errors(node.q, far)[0] < start_distance - 0.1  # it did go towards it


def test_a_jog_moves_only_the_named_joints(harness):
    node, out, states, status = start(harness, command_timeout=TIMEOUT)
    pub = harness.publisher(JointState, JOG)
    harness.connect(pub)
    names = list(UR5E.joint_names)
    seen = len(out)
    jog = JointState(name=[names[4], names[2]], velocity=[-0.3, 0.2])
    assert harness.publish_until(pub, jog, lambda: sum(any(m.velocity) for m in out[seen:]) >= 10, LONG)
    assert harness.spin_until(lambda: node.status == "timed_out" and not any(out[-1].velocity), LONG)  # then it stops
    moved = np.array([m.velocity for m in out[seen:]])
    assert moved[:, [0, 1, 3, 5]].max() == 0.0 and moved[:, [0, 1, 3, 5]].min() == 0.0
    jogging = moved[moved.any(axis=1)]
    assert len(jogging) >= 5
    np.testing.assert_allclose(jogging[:, [2, 4]], np.tile([0.2, -0.3], (len(jogging), 1)), atol=1e-15)
    q = node.q
    np.testing.assert_array_equal(q[[0, 1, 3, 5]], Q0[[0, 1, 3, 5]])
    assert q[2] > Q0[2] + 0.05 and q[4] < Q0[4] - 0.05
    # Beyond the velocity limits and the tool's speed caps: scaled as a whole, direction kept.
    send(harness, pub, node, JointState(name=[names[0], names[1]], velocity=[10.0, -5.0]))
    assert harness.spin_until(lambda: any(out[-1].velocity), LONG)
    qd = np.array(out[-1].velocity)
    assert qd[0] == -2.0 * qd[1] and not qd[2:].any() and 0 < qd[0] <= math.pi
    q = np.array(out[-1].position) - qd / node.p.rate  # where it was computed: position = q + qdot dt
    v, w = np.split(jacobian(UR5E, q) @ qd, 2)
    assert np.linalg.norm(v) == pytest.approx(0.5) or qd[0] == math.pi  # a cap binds
    assert node.status == "scaled"


def test_a_jog_stops_at_a_position_limit(harness):
    node, out, states, status = start(harness, command_timeout=TIMEOUT, initial_positions=[0.0, -1.2, 1.5, -0.5, 1.2, 6.0])
    pub = harness.publisher(JointState, JOG)
    harness.connect(pub)
    send(harness, pub, node, JointState(name=[UR5E.joint_names[5]], velocity=[1.0]))
    upper = UR5E.upper[5] - 0.02  # the default position margin
    assert harness.spin_until(lambda: node.q[5] >= upper - 1e-9 and not any(out[-1].velocity), LONG)
    assert max(m.position[5] for m in states) <= upper + 1e-9
    assert node.status == "scaled"


def test_the_newest_command_of_any_mode_wins(harness):
    node, out, states, status = start(harness, command_timeout=TIMEOUT)
    twist_pub, jog_pub = harness.publisher(TwistStamped, CMD), harness.publisher(JointState, JOG)
    pose_pub = harness.publisher(PoseStamped, POSE)
    for pub in (twist_pub, jog_pub, pose_pub):
        harness.connect(pub)
    send(harness, twist_pub, node, array_to_twist_stamped([0.05, 0, 0, 0, 0, 0], ""))
    assert isinstance(node.command, tuple) and not isinstance(node.command, (JointJog, PoseTarget))
    send(harness, jog_pub, node, JointState(name=[UR5E.joint_names[0]], velocity=[0.1]))
    assert isinstance(node.command, JointJog)
    assert harness.spin_until(lambda: list(out[-1].velocity) == [0.1, 0, 0, 0, 0, 0], LONG)
    send(harness, pose_pub, node, matrix_to_pose_stamped(fk(UR5E, node.q), ""))
    assert isinstance(node.command, PoseTarget)
    assert harness.spin_until(lambda: "reached" in statuses(status), LONG)
    reached = next(m for m in status if "reached" in statuses([m]))
    values = {kv.key: kv.value for kv in reached.status[0].values}
    assert values["mode"] == "pose" and float(values["pose_error_linear"]) <= 1e-3
    send(harness, twist_pub, node, array_to_twist_stamped([0.0, 0.05, 0, 0, 0, 0], ""))
    assert harness.spin_until(lambda: node.status == "ok", LONG)


def test_malformed_poses_and_jogs_are_counted_and_dropped(harness):
    node, out, states, status = start(harness)
    pose_pub, jog_pub = harness.publisher(PoseStamped, POSE), harness.publisher(JointState, JOG)
    harness.connect(pose_pub), harness.connect(jog_pub)
    bad_quaternion = PoseStamped()
    bad_quaternion.pose.orientation.w = 0.0  # all zeros: not a unit quaternion
    nan_position = matrix_to_pose_stamped(np.eye(4), "")
    nan_position.pose.position.x = math.nan
    for msg in (bad_quaternion, nan_position, matrix_to_pose_stamped(np.eye(4), "no_such_frame")):
        pose_pub.publish(msg)
    names = list(UR5E.joint_names)
    for msg in (JointState(name=["gripper"], velocity=[1.0]), JointState(name=[names[0]], velocity=[math.inf]),
                JointState(name=[names[0], names[1]], velocity=[1.0]), JointState()):
        jog_pub.publish(msg)
    assert harness.spin_until(lambda: node.dropped == 7, LONG), node.drops
    assert node.drops["bad_pose"] == 2 and node.drops["unknown_frame"] == 1 and node.drops["bad_jog"] == 4
    harness.spin_for(0.1)
    assert node.command is None and not any(any(m.velocity) for m in out)
