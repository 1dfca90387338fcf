"""sim_arm in process: joint_states and /clock, the four command interfaces of ros2_control's standard controllers,
the hold on a stale command, the external wrench, malformed input, run-time changes and the model sources (its
refusals at start-up are in test_startup_parameters.py); and SIGINT to the process. Times are simulated time."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

import velkin_core
from velkin_core.dynamics import gravity_torques
from velkin_core.kinematics import jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_wrench_stamped
from velkin_msgs_adapters.time import seconds_to_duration
from velkin_nodes.node.qos import ROBOT_DESCRIPTION_QOS


UR5E = load_robot("ur5e")
Q0 = np.array([0.0, -1.2, 1.5, -0.5, 1.2, 0.0])  # conftest's SimRun.q0
UR5E_URDF = Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf"


def commands(harness, interface):
    topic = {"velocity": "/forward_velocity_controller/commands", "position": "/forward_position_controller/commands",
             "effort": "/forward_effort_controller/commands"}[interface]
    pub = harness.publisher(Float64MultiArray, topic)
    harness.connect(pub)
    return pub


def test_joint_states_and_clock_hold_the_arm_at_rest(harness, sim_run):
    sim, states = sim_run.start()
    clocks = harness.record(Clock, "/clock", qos=1000)
    end = sim_run.spin(sim, 0.5)
    t, Q, V, E = states.arrays()
    assert len(t) > 50 and np.all(np.diff(t) > 0) and t[-1] <= end < 100.0  # simulated time from 0, not wall time
    np.testing.assert_allclose(Q, np.broadcast_to(Q0, Q.shape), rtol=0, atol=1e-9)  # the servo holds it, no sag
    np.testing.assert_allclose(V, 0.0, atol=1e-9)
    np.testing.assert_allclose(E[-1], gravity_torques(UR5E, Q0), rtol=0, atol=1e-6)  # it holds the arm's weight
    msg = sim._state_msg
    assert list(msg.name) == list(UR5E.joint_names)
    assert clocks and abs(clocks[-1].clock.sec + clocks[-1].clock.nanosec * 1e-9 - end) < 0.05


def test_velocity_commands_move_the_arm_and_a_stale_one_holds(harness, sim_run):
    sim, states = sim_run.start(command_interface="velocity", command_timeout=0.05)
    pub = commands(harness, "velocity")
    v = np.array([0.1, -0.1, 0.15, 0.2, -0.2, 0.3])
    end = sim_run.spin(sim, 0.5, each=lambda: pub.publish(Float64MultiArray(data=v.tolist())))
    t, Q, V, E = states.arrays(since=end - 0.2, until=end)
    np.testing.assert_allclose(V, np.broadcast_to(v, V.shape), rtol=0, atol=0.01 * np.abs(v).max())
    assert sim.command_live()  # a new URDF on /robot_description would wait
    stopped = sim_run.spin(sim, 0.4)  # no command: after command_timeout the arm holds
    t, Q, V, E = states.arrays(since=stopped - 0.1)
    assert sim.counters["timeouts"] == 1 and np.abs(V).max() < 1e-3 and not sim.command_live()
    assert np.abs(Q[-1] - Q[0]).max() < 1e-4
    # A velocity beyond a joint's limit is clipped to it.
    fast = np.array([10.0, 0, 0, 0, 0, 0])
    end = sim_run.spin(sim, 0.5, each=lambda: pub.publish(Float64MultiArray(data=fast.tolist())))
    t, Q, V, E = states.arrays(since=end - 0.2, until=end)
    assert sim.counters["commands_clipped"] > 0
    np.testing.assert_allclose(V[:, 0], UR5E.velocity_limits[0], rtol=0.01)


def test_position_commands_are_servoed_to(harness, sim_run):
    sim, states = sim_run.start(command_interface="position")
    pub = commands(harness, "position")
    target = Q0 + np.array([0.2, -0.1, 0.1, 0.3, -0.2, 0.5])
    pub.publish(Float64MultiArray(data=target.tolist()))
    sim_run.spin(sim, 3.0, until=lambda: states.messages and np.abs(states.messages[-1][1] - target).max() < 1e-4)
    assert np.abs(states.messages[-1][1] - target).max() < 1e-4
    assert sim.counters["commands"] == 1


def test_effort_commands_apply_as_they_come_saturated_at_the_limits(harness, sim_run):
    sim, states = sim_run.start(command_interface="effort", command_timeout=0.05)
    pub = commands(harness, "effort")
    tau = gravity_torques(UR5E, Q0) + np.array([200.0, 0, 0, 0, 0, 0])  # the shoulder pan past its 150 N m
    end = sim_run.spin(sim, 0.03, each=lambda: pub.publish(Float64MultiArray(data=tau.tolist())))
    t, Q, V, E = states.arrays(since=end - 0.02, until=end)
    assert np.all(E[:, 0] == 150.0) and V[-1, 0] > V[0, 0] > 0  # saturated, and it accelerates the joint
    np.testing.assert_allclose(E[:, 1:], np.broadcast_to(tau[1:], E[:, 1:].shape))  # the others as commanded
    assert {kv.key: kv.value for kv in sim.extra_diagnostics()[0].values}["saturated"] == "shoulder_pan_joint"
    resting = lambda: np.abs(states.messages[-1][2]).max() < 1e-3  # noqa: E731
    sim_run.spin(sim, 2.0, until=lambda: sim.counters["timeouts"] and resting())  # stale: the hardware holds
    assert sim.counters["timeouts"] == 1 and resting()


def trajectory(points, names=UR5E.joint_names):
    msg = JointTrajectory(joint_names=list(names))
    msg.points = [JointTrajectoryPoint(positions=list(p), velocities=list(v), time_from_start=seconds_to_duration(t))
                  for t, p, v in points]
    return msg


def test_trajectories_are_interpolated_between_their_points(harness, sim_run):
    sim, states = sim_run.start(command_interface="trajectory")
    pub = harness.publisher(JointTrajectory, "/joint_trajectory_controller/joint_trajectory")
    harness.connect(pub)
    mid, goal = Q0 + 0.1, Q0 + np.array([0.3, -0.2, 0.2, 0.3, 0.3, -0.4])
    start = sim.sim.time
    pub.publish(trajectory([(0.5, mid, (goal - Q0) / 1.0), (1.0, goal, np.zeros(6))]))
    sim_run.spin(sim, 2.0)
    t, Q, V, E = states.arrays(since=start)
    k = int(np.argmin(np.abs(t - (t[0] + 0.5))))  # ~0.5 s after receipt: at the via point (servo lag ~ 1 ms)
    assert np.abs(Q[k] - mid).max() < 5e-3
    assert np.abs(Q[-1] - goal).max() < 1e-4 and np.abs(V[-1]).max() < 1e-3
    # Malformed: a point beyond a limit, times not increasing, a joint missing. The arm stays at the goal.
    beyond = goal.copy()
    beyond[0] = 7.0
    bad = [trajectory([(1.0, beyond, np.zeros(6))]), trajectory([(1.0, goal, np.zeros(6)), (0.5, Q0, np.zeros(6))]),
           trajectory([(1.0, goal[:5], np.zeros(5))], names=UR5E.joint_names[:5])]
    for msg in bad:
        pub.publish(msg)
    sim_run.spin(sim, 0.3, until=lambda: sim.drops["bad_trajectory_command"] == 3)
    assert sim.drops["bad_trajectory_command"] == 3 and sim.counters["commands"] == 1
    assert np.abs(states.messages[-1][1] - goal).max() < 1e-4


def test_malformed_commands_and_wrenches_are_dropped_and_the_arm_holds(harness, sim_run):
    sim, states = sim_run.start(command_interface="velocity")
    pub = commands(harness, "velocity")
    wrench = harness.publisher(WrenchStamped, "/sim_arm/external_wrench")
    harness.connect(wrench)
    for data in ([0.1] * 5, [float("nan")] * 6, [1e300] * 6):
        pub.publish(Float64MultiArray(data=data))
    wrench.publish(array_to_wrench_stamped([1.0, 0, 0, 0, 0, 0], "nowhere"))
    wrench.publish(array_to_wrench_stamped([1e9, 0, 0, 0, 0, 0], "tool0"))
    sim_run.spin(sim, 0.5, until=lambda: sim.dropped == 5)
    assert sim.drops == {"bad_velocity_command": 3, "bad_wrench": 2}
    assert sim.counters["commands"] == 0 and sim.counters["wrenches"] == 0
    sim_run.spin(sim, 0.1)
    t, Q, V, E = states.arrays()
    assert np.all(np.isfinite(Q)) and np.abs(Q - Q0).max() < 1e-9


def test_an_external_wrench_pushes_the_arm(harness, sim_run):
    sim, states = sim_run.start(command_interface="position", wrench_timeout=0.2)
    wrench = harness.publisher(WrenchStamped, "/sim_arm/external_wrench")
    harness.connect(wrench)
    F = np.array([0.0, 15.0, -20.0, 0.5, 0.0, 0.0])  # at the tool, in its axes
    msg = array_to_wrench_stamped(F, "tool0")
    pushed = sim_run.spin(sim, 2.0, each=lambda: wrench.publish(msg))
    t, Q, V, E = states.arrays(since=pushed - 0.05)
    # The servo holds the arm where it was against the push: its efforts are g(q) - J^T F.
    np.testing.assert_allclose(Q[-1], Q0, rtol=0, atol=1e-5)
    np.testing.assert_allclose(E[-1], gravity_torques(UR5E, Q[-1]) - jacobian(UR5E, Q[-1], frame="tool").T @ F, rtol=0, atol=1e-3)
    released = sim_run.spin(sim, 1.5)  # after wrench_timeout it stops pushing
    t, Q, V, E = states.arrays(since=released - 0.05)
    np.testing.assert_allclose(E[-1], gravity_torques(UR5E, Q[-1]), rtol=0, atol=1e-3)


def test_run_time_changes_switch_the_interface_and_refuse_a_disagreeing_model(harness, sim_run, ur5e_without_wrist_3_limits):
    sim, states = sim_run.start(command_interface="velocity")
    assert sim.set_parameters([Parameter("command_interface", value="effort")])[0].successful
    assert sim.command_sub.topic_name == harness.topic("/forward_effort_controller/commands")
    result = sim.set_parameters([Parameter("robot", value=str(ur5e_without_wrist_3_limits))])[0]
    assert not result.successful and "disagree" in result.reason and "wrist_3_joint" in result.reason, result.reason
    assert sim.robot.name == "ur5e" and sim.p.robot == "ur5e"
    result = sim.set_parameters([Parameter("servo_bandwidth", value=80.0)])[0]
    assert not result.successful and "physics_rate >= 1600" in result.reason
    assert sim.set_parameters([Parameter("robot", value=str(UR5E_URDF))])[0].successful
    assert sim.sim.body_of_link_frame and sim.robot.tip == "tool0"  # MuJoCo's URDF compiler now


def test_the_model_from_the_robot_description_topic(harness, sim_run):
    urdf = (Path(velkin_core.__file__).parents[1] / "test" / "data" / "arm_with_gripper.urdf").read_text()
    latched = harness.publisher(String, "/robot_description", ROBOT_DESCRIPTION_QOS)
    latched.publish(String(data=urdf))
    sim, states = sim_run.start(robot="", tip_link="tool0", initial_positions=[])
    assert sim.robot_source == "/robot_description topic" and sim.sim.body_of_link_frame
    assert sim._state_msg.name == ["j1", "j2", "j3", "j4", "j5", "j6"]  # the fingers are not simulated joints
    sim_run.spin(sim, 0.2)
    assert np.abs(states.messages[-1][1]).max() < 1e-9


def test_sigint_ends_the_process_with_status_0(tmp_path, ros_domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    argv = [sys.executable, "-m", "velkin_nodes.sim_arm", "--ros-args", "-r", f"__ns:=/t{os.getpid()}_sigint", "-p", "robot:=ur5e"]
    proc = subprocess.Popen(argv, env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines, deadline = [], time.monotonic() + 90  # a limit for hangs: a start takes ~2 s
        while time.monotonic() < deadline and not (lines and ("simulating 'ur5e'" in lines[-1] or not lines[-1])):
            lines.append(proc.stdout.readline())
        assert "simulating 'ur5e' in MuJoCo" in lines[-1], "".join(lines)
        time.sleep(0.3)  # ticking
        proc.send_signal(signal.SIGINT)
        out = "".join(lines) + proc.communicate(timeout=60)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "Traceback" not in out, out
