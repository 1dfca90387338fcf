"""trajectory_generator in process: the published plan equals the core's, streams to the goal, replaces smoothly;
the jerk_limited profile keeps its limits and replaces continuously in q, q̇ and q̈."""
import math

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from velkin_core import trajectory as core_traj
from velkin_core.jerk_limited import jerk_limited, jerk_limited_via_points
from velkin_core.loader import load_robot
from velkin_msgs_adapters.trajectory import joint_trajectory_to_samples
from velkin_nodes.trajectory_generator import TrajectoryGenerator

UR5E = load_robot("ur5e")
NAMES = list(UR5E.joint_names)
Q0 = np.array([0.0, -1.2, 1.5, -0.5, 1.2, 0.0])


@pytest.fixture
def gen(harness):
    def make(**params):
        node = harness.start(TrajectoryGenerator, robot="ur5e", **params)
        plans = harness.record(JointTrajectory, "/trajectory_generator/joint_trajectory", qos=100)
        stream = harness.record(JointState, "/trajectory_generator/joint_command", qos=2000, timed=True)
        js = harness.publisher(JointState, "joint_states")
        goal = harness.publisher(JointState, "/trajectory_generator/goal")
        via = harness.publisher(JointTrajectory, "/trajectory_generator/via_points")
        for pub in (js, goal, via):
            harness.connect(pub)
        js.publish(JointState(name=NAMES, position=list(Q0)))
        assert harness.spin_until(lambda: node.q is not None, 5.0)
        return node, goal, via, plans, stream

    return make


def finished(node, stream, plans=1):
    """The node completed `plans` plans and their final (zero-velocity) setpoint has arrived."""
    return node.counters["plans_completed"] == plans and stream and not any(stream[-1][1].velocity)


def goal_msg(q, names=NAMES):
    return JointState(name=list(names), position=[float(v) for v in q])


def test_goal_plan_equals_the_core_and_streams_to_the_goal(harness, gen):
    node, goal, via, plans, stream = gen(profile="quintic", duration=0.6, rate=100.0, sample_period=0.05, max_acceleration=100.0)
    qf = Q0 + np.array([0.3, -0.2, 0.1, 0.0, 0.25, -0.4])
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: plans and finished(node, stream), 5.0)
    t, q, qd, qdd = joint_trajectory_to_samples(plans[0], NAMES)
    expected = core_traj.quintic(Q0, qf, 0.6)
    te, qe, qde, qdde = expected.sample(0.05)
    np.testing.assert_allclose(t, te[1:], atol=1e-9)
    np.testing.assert_allclose(q, qe[1:], atol=1e-12)
    np.testing.assert_allclose(qd, qde[1:], atol=1e-12)
    np.testing.assert_allclose(qdd, qdde[1:], atol=1e-12)
    assert plans[0].header.stamp.sec == 0 and plans[0].header.stamp.nanosec == 0  # start on receipt
    setpoints = [m for _, m in stream]
    assert 40 <= len(setpoints) <= 90  # ~0.6 s at 100 Hz
    np.testing.assert_allclose(setpoints[-1].position, qf, atol=1e-12)
    assert not any(setpoints[-1].velocity)
    # Each setpoint lies on the plan: position and velocity of the same instant.
    for m in setpoints[5:-5:7]:
        p = np.array(m.position)
        k = np.argmin(np.abs(qe[:, 5] - p[5]))  # joint 6 is monotonic along this plan
        tt = np.linspace(te[max(k - 1, 0)], te[min(k + 1, len(te) - 1)], 2001)
        qs, qds, _ = expected.evaluate(tt)
        i = np.argmin(np.linalg.norm(qs - p, axis=1))
        np.testing.assert_allclose(qs[i], p, atol=1e-3)
        np.testing.assert_allclose(qds[i], m.velocity, atol=1e-2)


def test_duration_from_limits_respects_them(harness, gen):
    node, goal, via, plans, stream = gen(profile="lspb", velocity_scale=0.5, max_acceleration=3.0, sample_period=0.01)
    qf = Q0 + np.array([1.0, 0.2, -0.5, 0.0, 0.0, 0.1])
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: plans, 5.0)
    t, q, qd, qdd = joint_trajectory_to_samples(plans[0], NAMES)
    vmax = UR5E.velocity_limits * 0.5
    assert np.all(np.abs(qd) <= vmax * (1 + 1e-9)) and np.abs(qdd).max() <= 3.0 * (1 + 1e-9)
    assert np.abs(qd[:, 0]).max() == pytest.approx(vmax[0], rel=1e-6) or np.abs(qdd).max() == pytest.approx(3.0, rel=1e-6)
    np.testing.assert_allclose(q[-1], qf, atol=1e-12)


@pytest.mark.parametrize("profile", ["cubic", "spline"])
def test_other_profiles_reach_the_goal(harness, gen, profile):
    node, goal, via, plans, stream = gen(profile=profile, duration=0.3, max_acceleration=100.0)
    qf = Q0 + 0.2
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: finished(node, stream), 5.0)
    np.testing.assert_allclose(stream[-1][1].position, qf, atol=1e-12)
    t, q, qd, _ = joint_trajectory_to_samples(plans[0], NAMES)
    assert t[-1] == pytest.approx(0.3) and np.allclose(qd[-1], 0.0, atol=1e-12)


def test_new_goal_replaces_the_running_one_smoothly(harness, gen):
    # The full velocity limits: the new goal must be reachable in 1 s from wherever the first plan is when it arrives,
    # which on a loaded machine is anywhere from 0.3 s in to its end (at most 0.56 of the limits, at half of them
    # 1.12: rejected as infeasible from 0.45 s in).
    node, goal, via, plans, stream = gen(profile="quintic", duration=1.0, rate=200.0, max_acceleration=100.0, velocity_scale=1.0)
    goal.publish(goal_msg(Q0 + 0.6))
    assert harness.spin_until(lambda: len(stream) > 60, 5.0)  # ~0.3 s in: moving fast
    qf = Q0 + np.array([-0.3, 0.1, 0.0, 0.2, -0.1, 0.3])
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: finished(node, stream), 5.0)
    assert node.counters["goals"] == 2
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for _, m in stream])  # when each was computed
    q = np.array([m.position for _, m in stream])
    qd = np.array([m.velocity for _, m in stream])
    np.testing.assert_allclose(q[-1], qf, atol=1e-12)
    # Continuity across the switch: no position jump beyond what the velocities explain, no velocity step.
    dq = np.abs(np.diff(q, axis=0))
    vmax = np.maximum(np.abs(qd[1:]), np.abs(qd[:-1]))
    assert np.all(dq <= (vmax + 0.2) * np.diff(t)[:, None] * 1.5 + 1e-6)
    # per control period (5 ms at 200 Hz): a late timer tick on a loaded machine is a longer period, not a step
    periods = np.maximum(1.0, np.diff(t) / 0.005)[:, None]
    assert (np.abs(np.diff(qd, axis=0)) / periods).max() < 0.15
    second = joint_trajectory_to_samples(plans[1], NAMES)
    assert np.abs(second[2][0]).max() > 0.1  # the replacement starts moving, not from rest


def test_via_points_with_times(harness, gen):
    node, goal, via, plans, stream = gen(profile="quintic", sample_period=0.05, max_acceleration=100.0, velocity_scale=1.0)
    msg = JointTrajectory(joint_names=NAMES[::-1])  # by name, any order
    p1, p2 = Q0 + 0.1, Q0 + np.array([0.2, -0.1, 0.0, 0.1, 0.0, 0.3])
    for p, sec in ((p1, 0.2), (p2, 0.5)):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in p[::-1]],
                                               time_from_start=Duration(sec=0, nanosec=int(sec * 1e9))))
    via.publish(msg)
    assert harness.spin_until(lambda: finished(node, stream), 5.0)
    t, q, qd, _ = joint_trajectory_to_samples(plans[0], NAMES)
    k1, k2 = np.argmin(np.abs(t - 0.2)), np.argmin(np.abs(t - 0.5))
    np.testing.assert_allclose(q[k1], p1, atol=1e-9)
    np.testing.assert_allclose(q[k2], p2, atol=1e-9)
    np.testing.assert_allclose(stream[-1][1].position, p2, atol=1e-12)
    expected = core_traj.via_points(np.vstack([Q0, p1, p2]), [0.0, 0.2, 0.5], method="heuristic")
    np.testing.assert_allclose(q, expected.evaluate(t)[0], atol=1e-12)


def test_malformed_goals_dropped(harness, gen):
    node, goal, via, plans, stream = gen()
    bad = [
        goal_msg(Q0 + 0.1, NAMES[:-1] + ["not_a_joint"]),  # unknown joint (and one missing)
        goal_msg(list(Q0 + 0.1) + [0.0], NAMES + ["not_a_joint"]),  # unknown extra joint
        goal_msg([math.nan] + list(Q0[1:])),
        goal_msg(Q0 + np.array([0, 0, 0, 0, 0, 100.0])),  # beyond the joint limits
        JointState(name=NAMES, position=[0.0]),
    ]
    for msg in bad:
        goal.publish(msg)
    via.publish(JointTrajectory(joint_names=NAMES))  # no points
    assert harness.spin_until(lambda: node.dropped == len(bad) + 1, 5.0), node.drops
    harness.spin_for(0.1)
    assert not plans and not stream and node.plan is None
    assert node.set_parameters([Parameter("duration", value=0.001)])[0].successful
    goal.publish(goal_msg(Q0 + 1.0))  # too short for the limits: rejected with a reason
    assert harness.spin_until(lambda: node.drops["infeasible_goal"] == 1, 5.0)
    assert not node.set_parameters([Parameter("profile", value="bang-bang")])[0].successful


# jerk_limited (ruckig). Limits are checked within ruckig's rounding, as in velkin_core's test_jerk_limited: 1e-9
# relative for velocity and acceleration; jerk as q̈'s change between points dt apart, within J dt + 1e-11.
REL = 1e-9


def stamps(stream):
    """Each setpoint's stamp (the instant it was evaluated for), in s from the first, exact to the ns."""
    ns = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, m in stream]
    return np.array([k - ns[0] for k in ns]) * 1e-9


def test_jerk_limited_plan_equals_the_core_keeps_the_limits_and_arrives_exactly(harness, gen):
    node, goal, via, plans, stream = gen(profile="jerk_limited", velocity_scale=0.5, max_acceleration=3.0, max_jerk=20.0,
                                         sample_period=0.01)
    qf = Q0 + np.array([1.0, 0.2, -0.5, 0.0, 0.0, 0.1])
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: plans and finished(node, stream), 60.0)
    vmax = UR5E.velocity_limits * 0.5
    expected = jerk_limited(Q0, qf, velocity_limits=vmax, acceleration_limits=3.0, jerk_limits=20.0)
    t, q, qd, qdd = joint_trajectory_to_samples(plans[0], NAMES)
    te, qe, qde, qdde = expected.sample(0.01)
    np.testing.assert_allclose(t, te[1:], atol=1e-9)
    for got, want in ((q, qe), (qd, qde), (qdd, qdde)):
        np.testing.assert_allclose(got, want[1:], atol=1e-12)
    assert np.all(np.abs(qd) <= vmax * (1 + REL)) and np.all(np.abs(qdd) <= 3.0 * (1 + REL))
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= 20.0 * np.diff(t)[:, None] + 1e-11)
    assert np.abs(qdd).max() == pytest.approx(3.0, rel=1e-6)  # time-optimal: on a limit
    np.testing.assert_array_equal(stream[-1][1].position, qf)  # exactly, at rest
    assert not any(stream[-1][1].velocity)


def test_jerk_limited_replacement_is_continuous_in_position_velocity_and_acceleration(harness, gen):
    """A goal replaced while the arm accelerates: the setpoints (q, q̇ stamped with the instant they were evaluated
    for) stay on one curve whose jerk is within max_jerk across the switch, and the new plan starts in the running
    plan's state (q, q̇, q̈) at the switch instant."""
    jmax, amax = 1.0, 0.5
    node, goal, via, plans, stream = gen(profile="jerk_limited", velocity_scale=1.0, max_acceleration=amax, max_jerk=jmax,
                                         rate=100.0)
    goal.publish(goal_msg(Q0 + np.array([3.0, -2.0, 1.5, 2.5, -3.0, 3.0])))  # 5.4 s; |q̈| >= 0.3 over [0.3, 2.2] s
    assert harness.spin_until(lambda: plans and node.plan is not None, 60.0)
    first, first_start = node.plan, node.plan_start
    assert harness.spin_until(lambda: stream and stamps(stream)[-1] >= 0.3, 60.0)
    qf = Q0 + np.array([-0.5, 0.5, -0.5, -0.5, 0.5, -0.5])  # back the other way
    goal.publish(goal_msg(qf))
    assert harness.spin_until(lambda: len(plans) == 2, 60.0)
    second, second_start = node.plan, node.plan_start
    assert harness.spin_until(lambda: finished(node, stream), 60.0)
    assert node.counters["goals"] == 2 and node.counters["plans_completed"] == 1
    # The new plan starts in the running plan's state at the switch, and that was mid-motion, accelerating.
    switch = (second_start - first_start) * 1e-9
    assert 0.3 <= switch < first.duration
    at_switch = first.evaluate(switch)
    np.testing.assert_allclose(np.stack(second.evaluate(0.0)), np.stack(at_switch), rtol=0, atol=1e-12)
    assert np.abs(at_switch[2]).max() > 0.05 and np.abs(at_switch[1]).max() > 0.05
    # The setpoints as published: one curve with |q̇| <= v, |q̈| <= a, |q'''| <= j, the switch included.
    t = stamps(stream)
    q = np.array([m.position for _, m in stream])
    qd = np.array([m.velocity for _, m in stream])
    keep = np.concatenate([[True], np.diff(t) > 0])  # a setpoint evaluated twice for one instant counts once
    t, q, qd = t[keep], q[keep], qd[keep]
    assert t[0] < switch < t[-1]
    dt = np.diff(t)[:, None]
    # trapezoid rule on q̇: its error is at most j dt^3 / 12 (plus ruckig's 1e-8 arrival before the goal is held)
    assert np.all(np.abs(np.diff(q, axis=0) - 0.5 * (qd[1:] + qd[:-1]) * dt) <= jmax * dt**3 / 12 * (1 + REL) + 1e-8)
    mean_acc = np.diff(qd, axis=0) / dt  # q̈ at some instant inside each interval
    assert np.all(np.abs(mean_acc) <= amax * (1 + REL) + 1e-9 / dt)
    span = t[2:] - t[:-2]  # two such instants are at most this far apart
    assert np.all(np.abs(np.diff(mean_acc, axis=0)) <= jmax * span[:, None] * (1 + REL) + 1e-9 / dt[1:] + 1e-9 / dt[:-1])
    np.testing.assert_array_equal(q[-1], qf)


def test_jerk_limited_via_points_are_reached_at_their_times(harness, gen):
    node, goal, via, plans, stream = gen(profile="jerk_limited", sample_period=0.01, max_acceleration=5.0, max_jerk=50.0)
    p1, p2 = Q0 + 0.3, Q0 + np.array([0.5, -0.1, 0.0, 0.4, 0.0, 0.6])
    msg = JointTrajectory(joint_names=NAMES)
    for p, sec in ((p1, 1.0), (p2, 2.0)):
        msg.points.append(JointTrajectoryPoint(positions=[float(v) for v in p], time_from_start=Duration(sec=int(sec))))
    via.publish(msg)
    assert harness.spin_until(lambda: finished(node, stream), 60.0)
    assert node.counters["via_point_plans"] == 1
    t, q, qd, qdd = joint_trajectory_to_samples(plans[0], NAMES)
    expected = jerk_limited_via_points(np.vstack([Q0, p1, p2]), [0.0, 1.0, 2.0], velocity_limits=UR5E.velocity_limits * 0.5,
                                       acceleration_limits=5.0, jerk_limits=50.0)
    np.testing.assert_allclose(q, expected.evaluate(t)[0], atol=1e-12)
    np.testing.assert_allclose(q[np.argmin(np.abs(t - 1.0))], p1, atol=1e-8)
    assert t[-1] == pytest.approx(2.0) and np.abs(qd[np.argmin(np.abs(t - 1.0))]).max() > 0.05  # moving through p1
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= 50.0 * np.diff(t)[:, None] + 1e-11)
    np.testing.assert_array_equal(stream[-1][1].position, p2)


def test_max_jerk_is_a_typed_parameter_with_a_range(harness, gen):
    node, goal, via, plans, stream = gen(profile="jerk_limited")
    descriptor = node.describe_parameter("max_jerk")
    assert descriptor.type == Parameter.Type.DOUBLE.value and "jerk" in descriptor.description
    assert descriptor.floating_point_range[0].from_value > 0.0
    for bad in (0.0, -5.0, 1e9):
        assert not node.set_parameters([Parameter("max_jerk", value=bad)])[0].successful
    assert not node.set_parameters([Parameter("max_jerk", value="fast")])[0].successful
    assert node.set_parameters([Parameter("max_jerk", value=0.001)])[0].successful  # too low to reach in 1 s
    assert node.set_parameters([Parameter("duration", value=1.0)])[0].successful
    goal.publish(goal_msg(Q0 + 0.5))
    assert harness.spin_until(lambda: node.drops["infeasible_goal"] == 1, 30.0)
    assert node.plan is None and not plans
