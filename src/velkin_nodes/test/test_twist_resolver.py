"""twist_resolver in process: J qdot = twist in every command frame, feedback and integrate modes, outputs, safety."""
import math
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist, array_to_twist_stamped
from velkin_nodes.twist_resolver import TwistResolver, cap_twist

UR5E = load_robot("ur5e")
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
CMD = "/twist_resolver/twist_cmd"
OUT = "/twist_resolver/joint_command"


def arr(v):
    return np.array(v, dtype=float)


def stream(harness, pub, xi, frame, seconds, period=0.01, until=None):
    """Publish the twist every period for `seconds` (or until until()), spinning in between."""
    msg = array_to_twist_stamped(xi, frame)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not (until and until()):
        pub.publish(msg)
        harness.spin_for(period)


def stream_until(harness, pub, xi, frame, until, timeout=60.0):
    """Publish the twist every 10 ms until until() holds; the timeout is only a limit against a hang."""
    stream(harness, pub, xi, frame, timeout, until=until)
    return until()


def moving(states, since=0, count=1):
    """A condition: at least `count` joint_states since index `since` carry a velocity."""
    return lambda: sum(1 for m in states[since:] if any(m.velocity)) >= count


@pytest.fixture
def sim(harness):
    """An integrating resolver on the UR5e, a twist publisher and recorders."""
    def make(**params):
        params = {"robot": "ur5e", "integrate": True, "initial_positions": Q0, **params}
        node = harness.start(TwistResolver, **params)
        out = harness.record(JointState, OUT, qos=1000)
        states = harness.record(JointState, "/joint_states", qos=1000)
        pub = harness.publisher(TwistStamped, CMD)
        harness.connect(pub)
        assert harness.spin_until(lambda: states, 5.0)
        return node, pub, out, states

    return make


def test_integrate_mode_resolves_twists_in_every_frame(harness, sim):
    node, pub, out, states = sim()
    xi = arr([0.05, -0.02, 0.03, 0.1, -0.05, 0.2])

    def achieved(m, frame):
        """J(q) qdot of a joint_states message (q, qdot of the simulated arm), in the command frame's axes."""
        q, qd = arr(m.position), arr(m.velocity)
        J = jacobian(UR5E, q)
        if frame == "tool0":
            J = jacobian(UR5E, q, frame="tool")
        elif frame == UR5E.joints[2].link:
            R = fk(UR5E, q, frame)[:3, :3]
            J = np.vstack([R.T @ J[:3], R.T @ J[3:]])
        return J @ qd

    for frame in ["", "base_link", "tool0", UR5E.joints[2].link]:
        n0, s0 = len(out), len(states)
        # Until ten simulated steps in a row realise this frame's twist (the first ones after a frame change may
        # still carry the previous command's velocity: they are in flight when the new command is sent).
        done = lambda: len(states) >= s0 + 10 and all(np.allclose(achieved(m, frame), xi, rtol=0, atol=1e-9)  # noqa: E731
                                                      for m in states[-10:])
        stream_until(harness, pub, xi, frame, done)
        assert len(out) > n0 + 5
        for m in states[-10:]:
            np.testing.assert_allclose(achieved(m, frame), xi, atol=1e-9)
    # joint_command: position = current + qdot dt, where the current position is the one joint_states carries with
    # that velocity (the simulated arm publishes it right after the command; a moving arm's velocities differ from
    # step to step, so the pair is unique).
    cmd = next(m for m in reversed(out) if any(m.velocity))
    assert list(cmd.name) == list(UR5E.joint_names)
    paired = lambda: [s for s in states if list(s.velocity) == list(cmd.velocity)]  # noqa: E731
    assert harness.spin_until(paired, 30.0), "no joint_states carries the last joint_command's velocity"
    state = paired()[-1]
    np.testing.assert_allclose(cmd.position, arr(state.position) + arr(cmd.velocity) * 0.01, atol=1e-12)
    assert node.status in ("ok", "timed_out")


def test_feedback_mode_uses_joint_states(harness):
    node = harness.start(TwistResolver, robot="ur5e", publish_velocity_command=True, publish_joint_trajectory=True,
                         joint_state_timeout=0.0)  # one feedback message only
    out = harness.record(JointState, OUT)
    vel = harness.record(Float64MultiArray, "/twist_resolver/velocity_command")
    traj = harness.record(JointTrajectory, "/twist_resolver/joint_trajectory")
    fb = harness.publisher(JointState, "joint_states")
    pub = harness.publisher(TwistStamped, CMD)
    harness.connect(fb)
    harness.connect(pub)
    q = arr([0.3, -1.0, 1.2, -0.8, 1.0, 0.5])
    names = list(UR5E.joint_names)
    fb.publish(JointState(name=["gripper"] + names[::-1], position=[0.0] + list(q[::-1])))  # by name, any order
    assert harness.spin_until(lambda: node.q is not None, 5.0)
    xi = arr([0.0, 0.05, 0.0, 0.0, 0.0, 0.1])
    pub.publish(array_to_twist_stamped(xi, ""))
    moving = lambda msgs, field: any(any(getattr(m, field)) for m in msgs)  # noqa: E731
    assert harness.spin_until(lambda: moving(out, "velocity") and moving(vel, "data") and
                              any(any(t.points[0].velocities) for t in traj), 5.0)
    cmd = next(m for m in out if any(m.velocity))
    qd = arr(cmd.velocity)
    np.testing.assert_allclose(jacobian(UR5E, q) @ qd, xi, atol=1e-9)
    np.testing.assert_allclose(cmd.position, q + qd / node.p.rate, atol=1e-12)
    np.testing.assert_allclose(next(v.data for v in vel if any(v.data)), qd, atol=1e-12)
    point = next(t for t in traj if any(t.points[0].velocities)).points[0]
    assert point.time_from_start.nanosec == 10_000_000 and point.time_from_start.sec == 0
    np.testing.assert_allclose(point.positions, cmd.position, atol=1e-12)


def test_stale_feedback_stops_the_arm(harness):
    node = harness.start(TwistResolver, robot="ur5e", joint_state_timeout=0.2, command_timeout=5.0)
    out = harness.record(JointState, OUT, qos=1000)
    fb = harness.publisher(JointState, "joint_states")
    pub = harness.publisher(TwistStamped, CMD)
    harness.connect(fb)
    harness.connect(pub)
    fb.publish(JointState(name=list(UR5E.joint_names), position=Q0))
    assert harness.spin_until(lambda: node.q is not None, 5.0)
    pub.publish(array_to_twist_stamped([0.05, 0, 0, 0, 0, 0], ""))
    assert harness.spin_until(lambda: out and any(out[-1].velocity), 5.0)
    assert harness.spin_until(lambda: node.status == "no_feedback", 2.0)  # no joint_states for 0.2 s
    harness.spin_for(0.05)
    assert not any(out[-1].velocity)
    np.testing.assert_allclose(out[-1].position, Q0, atol=1e-12)  # holds the last measured position


def test_unstamped_twist_in_the_configured_frame(harness, sim):
    node, pub, out, states = sim(unstamped_frame="tool0")
    upub = harness.publisher(Twist, "/twist_resolver/twist_cmd_unstamped")
    harness.connect(upub)
    xi = arr([0.0, 0.0, 0.04, 0.0, 0.0, 0.0])
    assert harness.publish_until(upub, array_to_twist(xi), moving(states, len(states), 3), timeout=60.0, period=0.01)
    m = next(s for s in reversed(states) if any(s.velocity))
    np.testing.assert_allclose(jacobian(UR5E, arr(m.position), frame="tool") @ arr(m.velocity), xi, atol=1e-9)


def stamp(m):
    return m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec


def after_last_command(node, msgs):
    """(age, msg) of the outputs computed after the node received its last command: age on the node's clock since
    that receipt (the resolver measures command_timeout from receipt, on the monotonic clock; a step stamps its
    messages after reading that clock, so a stamp's age is never less than the step's own)."""
    receipt = node.command_time + (time.time() - time.monotonic())  # the same instant on the ROS (system) clock
    return [(stamp(m) - receipt, m) for m in msgs if stamp(m) > receipt]


def test_stale_command_stops_within_timeout_plus_one_period(harness, sim):
    node, pub, out, states = sim(rate=100.0, command_timeout=0.1)
    stream(harness, pub, arr([0.05, 0, 0, 0, 0, 0]), "", 0.3)
    assert harness.spin_until(lambda: node.status == "timed_out" and out and not any(out[-1].velocity))
    harness.spin_for(0.1)  # the arm stays stopped
    later = after_last_command(node, list(out))
    zero = [k for k, (age, m) in enumerate(later) if not any(m.velocity)]
    assert zero, "never stopped"
    first = zero[0]
    print(f"stopped {1e3 * later[first][0]:.1f} ms after the last twist's receipt (timeout 100 ms, period 10 ms)")
    assert later[first][0] >= 0.1 - 1e-3  # not before the timeout
    assert all(not any(m.velocity) for _, m in later[first:])
    # The first step after the timeout stops the arm: no more moving steps than the one on receipt and one per period
    # of the timeout and one more (fewer if a loaded machine delays the timer).
    assert first <= 1 + round(0.1 * 100) + 1, [round(age, 4) for age, _ in later[:first + 1]]
    assert node.status == "timed_out"


def test_stale_command_ramps_down_with_stop_time(harness, sim):
    node, pub, out, states = sim(rate=100.0, command_timeout=0.05, stop_time=0.2)
    stream(harness, pub, arr([0.05, 0, 0, 0, 0, 0]), "", 0.2)
    assert harness.spin_until(lambda: node.status == "timed_out" and out and not any(out[-1].velocity))
    later = after_last_command(node, list(out))
    full = max(np.abs(m.velocity).max() for _, m in later)
    ramp = [np.abs(m.velocity).max() for age, m in later if 0 < np.abs(m.velocity).max() < full]
    assert len(ramp) >= 2 and all(a >= b for a, b in zip(ramp, ramp[1:])), ramp  # decelerating, not a step
    assert all(not any(m.velocity) for age, m in later if age > 0.05 + 0.2 + 0.03)


def test_nan_and_unknown_frame_dropped(harness, sim):
    node, pub, out, states = sim()
    status = harness.record(DiagnosticArray, "/twist_resolver/status")
    bad = TwistStamped()
    bad.twist.linear.x = math.nan
    for _ in range(3):
        pub.publish(bad)
    pub.publish(array_to_twist_stamped([0.1, 0, 0, 0, 0, 0], "no_such_link"))
    inf = TwistStamped()
    inf.twist.angular.z = math.inf
    pub.publish(inf)
    assert harness.spin_until(lambda: node.dropped == 5, 5.0), node.drops
    assert node.drops["bad_twist"] == 4 and node.drops["unknown_frame"] == 1
    harness.spin_for(0.2)
    assert node.command is None and all(not any(m.velocity) for m in out)
    assert all(np.all(np.isfinite(m.position)) for m in out + states)
    values = {kv.key: kv.value for kv in status[-1].status[0].values}
    assert values["dropped"] == "5" and values["status"] == "timed_out"


def test_speed_caps(harness, sim):
    node, pub, out, states = sim(max_linear_speed=0.1, max_angular_speed=0.2)
    xi = arr([0.3, 0.0, 0.4, 0.0, 0.0, 0.0])  # |v| = 0.5: scaled to 0.1, direction kept
    assert stream_until(harness, pub, xi, "", moving(states, len(states), 3))
    m = next(s for s in reversed(states) if any(s.velocity))
    achieved = jacobian(UR5E, arr(m.position)) @ arr(m.velocity)
    np.testing.assert_allclose(achieved, xi * 0.2, atol=1e-9)
    capped, s = cap_twist(arr([0, 0, 0, 0, 0.5, 0]), 1.0, 0.2)
    assert s == pytest.approx(0.4) and capped[4] == pytest.approx(0.2)


def tight_arm(tmp_path):
    """A planar 3R with tight position (+-0.6 rad) and velocity (0.5 rad/s) limits."""
    path = tmp_path / "tight3r.yaml"
    rows = "\n".join(
        f"  - {{name: j{i}, type: revolute, a: {a}, alpha: 0.0, d: 0.0, theta: 0.0, limits: {{lower: -0.6, upper: 0.6, velocity: 0.5, effort: 10}}}}"
        for i, a in enumerate([0.5, 0.4, 0.3], 1)
    )
    path.write_text(f"name: tight3r\nconvention: standard\njoints:\n{rows}\n")
    return str(path)


def test_limits_never_exceeded_over_a_long_random_twist_stream(harness, tmp_path):
    margin = 0.02
    harness.start(TwistResolver, robot=tight_arm(tmp_path), integrate=True, rate=500.0, position_margin=margin,
                         initial_positions=[0.5, -0.5, 0.3], max_linear_speed=2.0, max_angular_speed=4.0,
                         command_timeout=0.5)
    out = harness.record(JointState, OUT, qos=5000)
    states = harness.record(JointState, "/joint_states", qos=5000)
    pub = harness.publisher(TwistStamped, CMD)
    harness.connect(pub)
    rng = np.random.default_rng(7)
    deadline = time.monotonic() + 60.0  # only against a hang: the length is counted in simulated steps
    xi = np.zeros(6)
    while len(states) < 1500 and time.monotonic() < deadline:  # 3 s of the simulated arm at 500 Hz
        xi = 0.9 * xi + rng.normal(0.0, 0.6, 6)  # a random walk, often beyond what the arm can do
        pub.publish(array_to_twist_stamped(xi, rng.choice(["", "tool0"])))
        steps = len(states)  # one command per simulated step, however fast this machine runs the timer
        harness.spin_until(lambda: len(states) > steps, 1.0)
    harness.spin_for(0.1)
    assert len(states) > 800 and len(out) > 800
    qd = np.array([m.velocity for m in out])
    q = np.array([m.position for m in states])
    assert np.all(np.isfinite(qd)) and np.all(np.isfinite(q))
    assert np.abs(qd).max() <= 0.5 * (1 + 1e-9)
    assert np.abs(qd).max() > 0.45  # the stream did push the arm to its velocity limits
    assert q.min() >= -0.6 + margin - 1e-9 and q.max() <= 0.6 - margin + 1e-9
    assert max(q.max(), -q.min()) > 0.6 - margin - 0.01  # and to its position limits
    targets = np.array([m.position for m in out])
    assert targets.min() >= -0.6 + margin - 1e-9 and targets.max() <= 0.6 - margin + 1e-9


def test_passing_through_a_wrist_singularity_neither_halts_nor_spikes(harness, sim):
    q0 = [0.0, -1.2, 1.5, -0.5, 0.3, 0.0]
    node, pub, out, states = sim(initial_positions=q0, rate=100.0)
    status = harness.record(DiagnosticArray, "/twist_resolver/status", qos=100)
    # The tool twist that turns joint 5 at -0.3 rad/s from q0: it drives theta5 = 0.3 -> -0.4 through 0.
    xi = jacobian(UR5E, arr(q0), frame="tool") @ arr([0, 0, 0, 0, -0.3, 0])
    stream(harness, pub, xi, "tool0", 4.0, until=lambda: states and states[-1].position[4] < -0.3)
    moving = [m for m in states if any(m.velocity)]
    q5 = np.array([m.position[4] for m in moving])
    assert q5.max() > 0.2 and q5.min() < -0.3, "did not pass theta5 = 0"
    qd = np.array([m.velocity for m in moving])
    assert np.abs(qd).max() < 0.35  # no spike (the undamped inverse needs 1 / sigma)
    assert np.abs(np.diff(qd, axis=0)).max() < 0.05  # continuous
    ratio = [np.linalg.norm(jacobian(UR5E, arr(m.position), frame="tool") @ arr(m.velocity)) / np.linalg.norm(xi) for m in moving]
    assert min(ratio) > 0.9  # never halts: keeps moving along what it can still do
    assert any(kv.value == "damped" for m in status for kv in m.status[0].values if kv.key == "status")


def test_task_selection_for_a_short_arm(harness):
    node = harness.start(TwistResolver, robot="planar3r", integrate=True, initial_positions=[0.3, 0.6, -0.4],
                         task=["vx", "vy", "wz"])
    states = harness.record(JointState, "/joint_states", qos=100)
    pub = harness.publisher(TwistStamped, CMD)
    harness.connect(pub)
    xi = arr([0.05, -0.03, 0.5, 0.3, 0.0, 0.1])  # vz, wx cannot be done: free
    assert stream_until(harness, pub, xi, "", moving(states, len(states), 3))
    m = next(s for s in reversed(states) if any(s.velocity))
    achieved = jacobian(load_robot("planar3r"), arr(m.position)) @ arr(m.velocity)
    np.testing.assert_allclose(achieved[[0, 1, 5]], xi[[0, 1, 5]], atol=1e-9)
    assert not node.set_parameters([Parameter("task", value=["vx", "up"])])[0].successful


def test_parameters_validated(harness):
    node = harness.start(TwistResolver, robot="ur5e")
    for name, value in [("rate", 0.0), ("damping", "lots"), ("max_joint_velocity", [1.0, 2.0]), ("unstamped_frame", "nowhere"),
                        ("command_timeout", -1.0), ("velocity_scale", 1.5), ("position_margin", 5.0)]:
        assert not node.set_parameters([Parameter(name, value=value)])[0].successful, name
    assert node.set_parameters([Parameter("rate", value=250)])[0].successful and node.dt == pytest.approx(0.004)
    assert node.set_parameters([Parameter("damping", value="0.02")])[0].successful
    for name in node._specs:
        assert node.describe_parameter(name).description, name


def test_a_burst_of_commands_is_coalesced_not_queued(harness, sim):
    """50 twists at once (a backlog after a hiccup): all are counted, a few resolved on receipt, the rest superseded;
    the next outputs realise the newest twist, so the node never works through stale commands."""
    node, pub, out, states = sim(rate=100.0, command_timeout=5.0)  # no stop however slowly this machine runs the test
    xs = [arr([0.001 * k, 0, 0, 0, 0, 0]) for k in range(1, 51)]
    for xi in xs:
        pub.publish(array_to_twist_stamped(xi, ""))
    assert harness.spin_until(lambda: node.counters["commands"] == 50, 30.0)
    assert harness.spin_until(moving(states, len(states), 3), 30.0)  # steps after the last command arrived
    assert node.counters["coalesced"] > 0
    assert node.counters["resolved"] < 50
    m = next(s for s in reversed(states) if any(s.velocity))
    np.testing.assert_allclose(jacobian(UR5E, arr(m.position)) @ arr(m.velocity), xs[-1], atol=1e-9)
