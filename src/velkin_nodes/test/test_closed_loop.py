"""Every node in a closed loop with mass, gravity and lag: sim_arm (MuJoCo) behind ros2_control's topics, driven by
twist_resolver, trajectory_generator and wrench_to_torque, all in one executor. Everything is measured from the
simulator's joint_states in simulated time (a loaded machine slows the simulation down; it does not change it).

The figures are printed (``pytest -s``): tracking error, stop time and travel, hold drift, wrench error."""
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from velkin_core.kinematics import fk, jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist_stamped, array_to_wrench_stamped, wrench_stamped_to_array
from velkin_nodes.trajectory_generator import TrajectoryGenerator
from velkin_nodes.twist_resolver import TwistResolver
from velkin_nodes.wrench_to_torque import WrenchToTorque

UR5E = load_robot("ur5e")
V_TOOL = 0.05  # m/s
TO_VELOCITY = {"~/velocity_command": "forward_velocity_controller/commands"}


def tool_twists(Q, V):
    """The tool twists [v; w] (base axes) of joint states: J(q) q_dot from the simulator's positions and velocities."""
    return np.einsum("kij,kj->ki", jacobian(UR5E, Q), V)


def resolver(harness, **params):
    params = {"robot": "ur5e", "rate": 500.0, "publish_velocity_command": True, **params}
    node = harness.start(TwistResolver, remap=TO_VELOCITY, **params)
    pub = harness.publisher(TwistStamped, "/twist_resolver/twist_cmd")
    harness.connect(pub)
    assert harness.spin_until(lambda: node.q is not None, 30.0), "the resolver has no feedback"
    return node, pub


def stream(sim_run, sim, pub, xi, frame, seconds):
    """Stream the twist for ``seconds`` of simulated time (every 10 ms of wall time); the simulated times of the
    first and the last twist."""
    msg = array_to_twist_stamped(xi, frame)
    sent = []

    def send():
        pub.publish(msg)
        sent.append(sim.sim.time)

    sim_run.spin(sim, seconds, each=send)
    return sent[0], sent[-1]


def test_cartesian_tracking_in_feedback_mode(harness, sim_run):
    sim, states = sim_run.start(command_interface="velocity")
    # Timeouts far above a scheduling hiccup of a loaded machine: this test is about tracking, not stopping.
    node, pub = resolver(harness, command_timeout=1.0, joint_state_timeout=2.0)
    xi = np.array([V_TOOL, 0.0, 0.0, 0.0, 0.0, 0.0])
    first, last = stream(sim_run, sim, pub, xi, "", 2.2)
    t, Q, V, E = states.arrays(since=first + 0.2, until=last)
    error = np.linalg.norm(tool_twists(Q, V) - xi, axis=1)
    rms = float(np.sqrt(np.mean(error**2)) / V_TOOL)
    print(f"\ntracking: {len(t)} states over {t[-1] - t[0]:.2f} s, RMS error {rms:.2%} of the command, max {error.max() / V_TOOL:.2%}")
    assert len(t) > 200 and t[-1] - t[0] > 1.9
    assert rms <= 0.05
    moved = fk(UR5E, Q[-1])[:3, 3] - fk(UR5E, Q[0])[:3, 3]
    assert abs(moved[0] - V_TOOL * (t[-1] - t[0])) < 0.05 * V_TOOL * (t[-1] - t[0]) and np.abs(moved[1:]).max() < 1e-3


def test_through_the_wrist_singularity_within_every_limit(harness, sim_run):
    q0 = [0.0, -1.2, 1.5, -0.5, 0.35, 0.0]  # the demo's: theta5 = 0.35, turned through 0 at -0.3 rad/s
    sim, states = sim_run.start(command_interface="velocity", initial_positions=q0)
    node, pub = resolver(harness, command_timeout=1.0, joint_state_timeout=2.0)
    statuses = harness.record(DiagnosticArray, "/twist_resolver/status", qos=1000)
    xi = jacobian(UR5E, np.array(q0), frame="tool") @ np.array([0, 0, 0, 0, -0.3, 0])
    first, last = stream(sim_run, sim, pub, xi, "tool0", 2.5)
    t, Q, V, E = states.arrays(since=first)
    assert Q[:, 4].max() > 0.2 and Q[:, 4].min() < -0.2  # theta5 went through the singularity
    speed, effort = np.abs(V).max(axis=0) / UR5E.velocity_limits, np.abs(E).max(axis=0) / UR5E.effort_limits
    print(f"\nwrist singularity: theta5 {Q[0, 4]:+.3f} -> {Q[-1, 4]:+.3f} rad; peak |q_dot| {speed.max():.0%} of its "
          f"limit, peak |effort| {effort.max():.0%} of its limit")
    assert np.all(speed <= 1.0) and np.all(effort < 1.0)  # the physical arm: no joint at or beyond a limit
    seen = {kv.value for m in statuses for kv in m.status[0].values if kv.key == "status"}
    assert "damped" in seen  # the resolver met the singularity on the way


def test_the_arm_stops_within_the_command_timeout(harness, sim_run):
    sim, states = sim_run.start(command_interface="velocity")
    node, pub = resolver(harness)  # the default command_timeout
    timeout = node.p.command_timeout
    first, last = stream(sim_run, sim, pub, np.array([V_TOOL, 0, 0, 0, 0, 0]), "", 0.5)
    sim_run.spin(sim, timeout + 0.35)
    t, Q, V, E = states.arrays(since=first)
    twists = tool_twists(Q, V)
    moving = (np.linalg.norm(twists[:, :3], axis=1) >= 1e-3) | (np.linalg.norm(twists[:, 3:], axis=1) >= 1e-2)
    rest = t[np.flatnonzero(moving)[-1] + 1]  # at rest from here on: < 1 mm/s, < 0.01 rad/s
    k = int(np.searchsorted(t, last))
    travel = float(np.linalg.norm(fk(UR5E, Q[-1])[:3, 3] - fk(UR5E, Q[k])[:3, 3]))
    print(f"\nstop: at rest {rest - last:.3f} s after the last twist (command_timeout {timeout} s), travel past it "
          f"{travel * 1e3:.2f} mm (limit {V_TOOL * (timeout + 0.05) * 1e3:.1f} mm); the simulation fell behind the wall "
          f"clock by {sim.slip:.2f} s in {sim.sim.time:.2f} s")
    assert np.linalg.norm(twists[k - 5:k, :3], axis=1).min() > 0.9 * V_TOOL  # it was moving at the command
    assert rest - last <= timeout + 0.05
    assert travel <= V_TOOL * (timeout + 0.05)


def test_trajectory_generator_through_the_trajectory_interface(harness, sim_run):
    q0 = np.array([5.9, -1.2, 1.5, -0.5, 1.2, 0.0])
    goal = np.array([6.25, -1.0, 1.2, -0.9, 1.5, 0.6])  # the shoulder pan 0.033 rad short of its limit
    sim, states = sim_run.start(command_interface="trajectory", initial_positions=q0.tolist())
    planner = harness.start(TrajectoryGenerator, robot="ur5e", remap={"~/joint_trajectory": "joint_trajectory_controller/joint_trajectory"})
    goals = harness.publisher(JointState, "/trajectory_generator/goal")
    harness.connect(goals)
    assert harness.spin_until(lambda: planner.q is not None, 30.0)
    goals.publish(JointState(name=list(UR5E.joint_names), position=goal.tolist()))
    assert harness.spin_until(lambda: planner.plan is not None, 30.0)
    duration = planner.plan.duration
    start = sim.sim.time
    error = lambda: np.abs(states.messages[-1][1] - goal).max()  # noqa: E731
    sim_run.spin(sim, duration + 3.0, until=lambda: sim.counters["commands"] and error() <= 1e-3)
    reached = sim.sim.time - start
    sim_run.spin(sim, 0.5)  # and it stays there
    t, Q, V, E = states.arrays()
    print(f"\ntrajectory: a {duration:.2f} s plan, within 1e-3 rad of the goal {reached:.2f} s after it was sent, "
          f"{error():.1e} rad 0.5 s later; the shoulder pan's peak {Q[:, 0].max():.4f} rad (limit {UR5E.upper[0]:.4f})")
    assert sim.counters["commands"] == 1 and error() <= 1e-3 and np.abs(states.arrays(since=start + reached)[1] - goal).max() <= 1e-3
    assert np.all(Q <= UR5E.upper) and np.all(Q >= UR5E.lower)


def test_gravity_compensation_holds_the_arm_and_without_it_the_arm_falls(harness, sim_run):
    rng = np.random.default_rng(11)
    q = rng.uniform(-2.0, 2.0, 6)
    sim, states = sim_run.start(command_interface="effort", initial_positions=q.tolist(), real_time_factor=2.0,
                                command_timeout=1.0)
    w2t = harness.start(WrenchToTorque, robot="ur5e", gravity_compensation=True, publish_effort_command=True,
                        remap={"~/effort_command": "forward_effort_controller/commands"})
    assert harness.spin_until(lambda: sim.counters["commands"] > 0, 30.0), "no effort command reached sim_arm"
    start = sim.sim.time
    sim_run.spin(sim, 5.0)
    t, Q, V, E = states.arrays(since=start)
    p = fk(UR5E, Q)[:, :3, 3]
    drift = float(np.linalg.norm(p - p[0], axis=1).max())
    assert t[-1] - t[0] > 4.9 and sim.counters["timeouts"] == 0
    # The same arm, the efforts now zero: it falls.
    harness.executor.remove_node(w2t)
    zeros = Float64MultiArray(data=[0.0] * 6)
    pub = harness.publisher(Float64MultiArray, "/forward_effort_controller/commands")
    fall_start = sim.sim.time
    sim_run.spin(sim, 0.5, each=lambda: pub.publish(zeros))
    t, Q, V, E = states.arrays(since=fall_start)
    fallen = float(np.linalg.norm(fk(UR5E, Q[-1])[:3, 3] - fk(UR5E, Q[0])[:3, 3]))
    print(f"\ngravity: at q = {np.round(q, 3).tolist()} the tool drifts {drift * 1e3:.2e} mm over 5 s with compensation; "
          f"without, it falls {fallen * 1e3:.0f} mm in 0.5 s")
    assert drift <= 1e-3
    assert fallen > 0.05


def test_wrench_estimated_from_the_measured_efforts(harness, sim_run):
    sim, states = sim_run.start(command_interface="position")  # no command: the arm holds where it starts
    harness.start(WrenchToTorque, robot="ur5e", gravity_compensation=True)
    estimates = harness.record(WrenchStamped, "/wrench_to_torque/estimated_wrench", qos=100)
    push = harness.publisher(WrenchStamped, "/sim_arm/external_wrench")
    harness.connect(push)
    F = np.array([6.0, 0.0, -8.0, 0.0, 0.0, 0.0])  # 10 N on the tool, tool axes
    msg = array_to_wrench_stamped(F, "tool0")

    def error():
        if not estimates:
            return np.inf
        estimate, frame = wrench_stamped_to_array(estimates[-1])
        assert frame == "tool0"
        return float(np.linalg.norm(estimate[:3] + F[:3]))  # the tool exerts -F on what pushes it

    sim_run.spin(sim, 2.0, each=lambda: push.publish(msg))
    estimate = wrench_stamped_to_array(estimates[-1])[0]
    print(f"\nwrench: pushed {F[:3].tolist()} N at the tool; estimated (exerted by the tool) {np.round(estimate, 3).tolist()}, "
          f"force error {error():.3f} N")
    assert error() <= 0.5 and np.abs(estimate[3:]).max() < 0.05
