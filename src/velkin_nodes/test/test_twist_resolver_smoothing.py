"""twist_resolver's max_joint_acceleration / max_joint_jerk: every published q_dot within a dt (and j dt^2) of the ones
before, over random twist, jog and pose streams with stops between them; the stop after a timeout decelerates within
the limits and takes at least stop_time."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from velkin_core.kinematics import fk
from velkin_core.loader import load_robot
from velkin_core.resolver import pose_error
from velkin_core.se3 import rot_z, transform
from velkin_msgs_adapters.geometry import array_to_twist_stamped, matrix_to_pose_stamped
from velkin_nodes.twist_resolver import TwistResolver

UR5E = load_robot("ur5e")
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
OUT, STATUS = "/twist_resolver/joint_command", "/twist_resolver/status"
RATE = 200.0
DT = 1.0 / RATE
AMAX = np.array([2.0, 2.0, 3.0, 4.0, 4.0, 4.0])
LONG = 60.0  # s: deadlines only against a hang
TOL = 1e-9


def start(harness, **params):
    node = harness.start(TwistResolver, robot="ur5e", integrate=True, initial_positions=Q0, rate=RATE, **params)
    out = harness.record(JointState, OUT, qos=10000)
    states = harness.record(JointState, "/joint_states", qos=10000)
    status = harness.record(DiagnosticArray, STATUS, qos=10000)
    pubs = {kind: harness.publisher(t, f"/twist_resolver/{kind}") for kind, t in
            [("twist_cmd", TwistStamped), ("joint_jog", JointState), ("pose_cmd", PoseStamped)]}
    for pub in pubs.values():
        harness.connect(pub)
    assert harness.spin_until(lambda: states, LONG)
    return node, out, states, status, pubs


def random_streams(harness, node, states, pubs, rng, segments):
    """Segments of twists (random frames), jogs (random joints) or pose targets near the arm, each followed by a pause
    (longer than the timeout: the arm decelerates to a stop), each a number of simulated steps long, one command per
    step."""
    names = list(UR5E.joint_names)
    for k in range(segments):
        kinds = ["twist_cmd", "joint_jog", "pose_cmd"]
        kind = "pause" if k % 2 else kinds[k // 2] if k < 6 else rng.choice(kinds)
        if kind == "twist_cmd":
            msg = array_to_twist_stamped(rng.normal(0.0, [0.3] * 3 + [1.0] * 3), rng.choice(["", "tool0", "forearm_link"]))
        elif kind == "joint_jog":
            joints = sorted(rng.choice(6, size=rng.integers(1, 4), replace=False))
            msg = JointState(name=[names[j] for j in joints], velocity=list(rng.normal(0.0, 1.5, len(joints))))
        elif kind == "pose_cmd":
            msg = matrix_to_pose_stamped(transform(rot_z(rng.normal(0, 0.5)), rng.normal(0, 0.1, 3)), "tool0")
        steps = int(rng.integers(15, 40))
        for _ in range(steps):
            if kind in pubs:
                pubs[kind].publish(msg)
                if kind == "pose_cmd":
                    kind = "pose_sent"  # one message: the target stands while the arm approaches it
            count = len(states)
            assert harness.spin_until(lambda: len(states) > count, LONG)


def published(harness, node, out):
    """The q_dot of every published command, in order, once the arm has stopped and all have arrived (a lost one
    would fake a jump)."""
    assert harness.spin_until(lambda: node.status == "timed_out" and not node.qdot.any(), LONG)
    assert harness.spin_until(lambda: len(out) == node.counters["published"], LONG), (len(out), node.counters["published"])
    return np.array([m.velocity for m in out])


def test_acceleration_limits_hold_over_random_twist_jog_and_pose_streams_stops_included(harness):
    node, out, states, status, pubs = start(harness, max_joint_acceleration=list(AMAX), command_timeout=0.1)
    random_streams(harness, node, states, pubs, np.random.default_rng(21), segments=14)
    qd = published(harness, node, out)
    steps = np.abs(np.diff(np.vstack([np.zeros(6), qd]), axis=0))
    assert np.all(steps <= AMAX * DT * (1 + TOL)), (steps / (AMAX * DT)).max()
    assert (steps / (AMAX * DT)).max() > 0.99  # the limits did bind
    assert np.all(np.isfinite(qd)) and np.abs(qd).max() <= np.pi * (1 + TOL)
    seen = [kv.value for m in status for kv in m.status[0].values if kv.key == "status"]
    stops = [k for k in range(1, len(seen)) if seen[k] == "stopping" != seen[k - 1]]
    assert len(stops) >= 3 and not qd[-1].any()  # it decelerated after a timeout in the pauses, and ends at rest


def test_jerk_limits_hold_too(harness):
    jmax = np.full(6, 60.0)
    node, out, states, status, pubs = start(harness, max_joint_acceleration=list(AMAX), max_joint_jerk=list(jmax),
                                            command_timeout=0.1)
    random_streams(harness, node, states, pubs, np.random.default_rng(22), segments=8)
    qd = np.vstack([np.zeros((2, 6)), published(harness, node, out)])
    assert np.all(np.abs(np.diff(qd, axis=0)) <= AMAX * DT * (1 + TOL))
    jerk = np.abs(np.diff(qd, 2, axis=0)) / (jmax * DT * DT)
    assert jerk.max() <= 1 + TOL and jerk.max() > 0.99
    assert not qd[-1].any()


def test_the_stop_after_a_timeout_decelerates_within_the_limits_and_takes_at_least_stop_time(harness):
    node, out, states, status, pubs = start(harness, max_joint_acceleration=[1.0], command_timeout=0.05, stop_time=0.3,
                                            max_linear_speed=5.0)
    msg = JointState(name=[UR5E.joint_names[0]], velocity=[1.0])  # the base joint at 1 rad/s
    assert harness.publish_until(pubs["joint_jog"], msg, lambda: out and out[-1].velocity[0] == 1.0, LONG, period=0.005)
    first = len(out)
    assert harness.spin_until(lambda: node.status == "timed_out" and len(out) > first and not any(out[-1].velocity), LONG)
    qd = published(harness, node, out)
    tail = qd[first - 1:]
    assert np.all(np.abs(np.diff(tail, axis=0)) <= 1.0 * DT * (1 + TOL))
    moving = int(np.count_nonzero(tail[:, 0] > 0))
    assert moving >= 1.0 / (1.0 * DT) - 1  # from 1 rad/s at 1 rad/s^2: at least a second of control periods

    def stamp(m):
        return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec

    # stop_time as a minimum: with a_max out of the way, the ramp still takes 0.3 s from the timeout.
    assert node.set_parameters([Parameter("max_joint_acceleration", value=[100.0])])[0].successful
    assert harness.publish_until(pubs["joint_jog"], msg, lambda: out[-1].velocity[0] == 1.0, LONG, period=0.005)
    first = len(out)
    assert harness.spin_until(lambda: node.status == "timed_out" and len(out) > first and not any(out[-1].velocity), LONG)
    tail = out[first - 1:]
    full = max(k for k, m in enumerate(tail) if m.velocity[0] == 1.0)
    zero = next(k for k, m in enumerate(tail) if not any(m.velocity))
    assert stamp(tail[zero]) - stamp(tail[full]) >= 0.3 - DT


def test_a_pose_target_is_approached_without_overshoot_within_the_limits(harness):
    """With acceleration and jerk limits the approach brakes in time: the tool's distance to the target never grows,
    and one message gets there (the target does not expire on the way)."""
    jmax = np.full(6, 60.0)
    node, out, states, status, pubs = start(harness, max_joint_acceleration=list(AMAX), max_joint_jerk=list(jmax),
                                            command_timeout=2.0)  # long: a loaded machine can stall the timer
    target = fk(UR5E, np.array(Q0)) @ transform(rot_z(0.3), [0.05, -0.1, 0.08])
    seen = len(states)
    count = node.counters["commands"]
    pubs["pose_cmd"].publish(matrix_to_pose_stamped(target, ""))
    assert harness.spin_until(lambda: node.counters["commands"] > count, LONG)
    assert harness.spin_until(lambda: node.status == "reached", LONG)
    qd = published(harness, node, out)  # and expired, stopped
    distance = [np.linalg.norm(pose_error(fk(UR5E, np.array(m.position)), target)[:3]) for m in states[seen:]]
    assert distance[-1] <= 1e-3 and np.all(np.diff(distance) <= 1e-9), max(np.diff(distance))
    v = np.vstack([np.zeros((2, 6)), qd])
    assert np.all(np.abs(np.diff(v, axis=0)) <= AMAX * DT * (1 + TOL))
    assert np.all(np.abs(np.diff(v, 2, axis=0)) <= jmax * DT * DT * (1 + TOL))


def test_smoothing_parameters_are_validated_and_switch_off(harness):
    node = harness.start(TwistResolver, robot="ur5e")
    assert not node.smoother.active  # unset: what is resolved is published
    for name, value in [("max_joint_acceleration", [1.0, 2.0]), ("max_joint_acceleration", [0.0]), ("max_joint_jerk", [-1.0]),
                        ("max_joint_jerk", [1.0] * 7), ("pose_linear_gain", 0.0), ("pose_angular_tolerance", 4.0)]:
        result = node.set_parameters([Parameter(name, value=value)])[0]
        assert not result.successful and name in result.reason, (name, value)
    assert node.set_parameters([Parameter("max_joint_acceleration", value=[2.0])])[0].successful
    assert node.smoother.active and list(node.smoother.amax) == [2.0] * 6 and np.isinf(node.smoother.jmax).all()
    assert node.set_parameters([Parameter("max_joint_jerk", value=[1, 2, 3, 4, 5, 6])])[0].successful
    assert list(node.smoother.jmax) == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]
    assert node.set_parameters([Parameter("max_joint_acceleration", value=[]), Parameter("max_joint_jerk", value=[])])[0].successful
    assert not node.smoother.active
