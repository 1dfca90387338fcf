"""End to end: the nodes as separate processes (their console scripts) and a test publisher.

twist_resolver (integrate mode, from a --params-file, its joint_states remapped with -r), jacobian_server (URDF
from the latched /robot_description topic, the same remapping) and bag_recorder (-p) run as processes; this
test publishes twists, checks J qdot = the commanded twist with the server's own Jacobians, stops the nodes with
SIGINT/SIGTERM and reads the recorder's bag back with rosbags.
"""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import TwistStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

import velkin_core
from velkin_core.kinematics import jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.arrays import multiarray_to_jacobian
from velkin_msgs_adapters.geometry import array_to_twist_stamped

NODES = ["jacobian_server", "twist_resolver", "wrench_to_torque", "trajectory_generator", "bag_recorder"]
BIN = Path(sys.executable).parent
UR5E = load_robot("ur5e")
Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
XI = np.array([0.04, -0.03, 0.02, 0.0, 0.1, -0.2])
HANG_LIMIT = 180.0  # s: the longest any wait may take before the test counts it a hang (not a measurement)


def executable(name):
    """The console script beside the interpreter (.venv/bin/<name>)."""
    path = BIN / name
    if not path.exists():
        pytest.fail(f"console script {path} is missing: run `make setup`")
    return [str(path)]


def test_console_scripts_installed():
    for name in NODES + ["velkin"]:
        assert (BIN / name).exists() and os.access(BIN / name, os.X_OK), name


class Processes:
    def __init__(self, env, log_dir, ros_args=()):
        self.env, self.log_dir, self.ros_args, self.procs = env, log_dir, list(ros_args), {}

    def start(self, name, *ros_args):
        log = open(self.log_dir / f"{name}.log", "w")
        self.procs[name] = (subprocess.Popen(executable(name) + ["--ros-args", *self.ros_args, *ros_args], env=self.env, stdout=log,
                                             stderr=subprocess.STDOUT), log)

    def stop(self, name, sig):
        proc, log = self.procs[name]
        proc.send_signal(sig)
        try:
            rc = proc.wait(timeout=60)
        finally:
            log.close()
        return rc

    def log(self, name):
        return (self.log_dir / f"{name}.log").read_text()

    def kill_all(self):
        for proc, log in self.procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            log.close()


def test_nodes_as_processes(tmp_path, ros_context, ros_domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONUNBUFFERED="1")
    params = tmp_path / "resolver.yaml"
    params.write_text(
        "/**/twist_resolver:\n  ros__parameters:\n    robot: ur5e\n    integrate: true\n"
        f"    initial_positions: {Q0}\n    rate: 100\n    command_timeout: 0.2\n"
    )
    bag = tmp_path / "bag"
    # A namespace of its own (the latched /robot_description remapped into it): other ROS traffic on this domain
    # (another run, ros_noise.py on velkin's topic names) never reaches these nodes.
    ns = f"/t{os.getpid()}_e2e"
    isolated = ["-r", f"__ns:={ns}", "-r", f"/robot_description:={ns}/robot_description"]
    procs = Processes(env, tmp_path, isolated)
    node = rclpy.create_node("e2e_probe", namespace=ns, context=ros_context)
    from rclpy.executors import SingleThreadedExecutor

    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)

    def spin(seconds, until=None):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and not (until and until()):
            executor.spin_once(timeout_sec=0.01)
        return bool(until and until())

    try:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
        description = node.create_publisher(String, f"{ns}/robot_description", latched)
        description.publish(String(data=(Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()))
        states, commands, jacobians = [], [], []
        node.create_subscription(JointState, f"{ns}/arm/joint_states", states.append, 1000)
        node.create_subscription(JointState, f"{ns}/twist_resolver/joint_command", commands.append, 1000)
        node.create_subscription(Float64MultiArray, f"{ns}/jacobian_server/jacobian", jacobians.append, 1000)
        twist = node.create_publisher(TwistStamped, f"{ns}/twist_resolver/twist_cmd", 10)

        procs.start("bag_recorder", "-p", f"output:={bag}", "-p", "discovery_period:=0.1",
                    "-p", "topics:=[twist_resolver/twist_cmd,arm/joint_states,twist_resolver/joint_command]")
        procs.start("twist_resolver", "--params-file", str(params), "-r", "joint_states:=arm/joint_states")
        procs.start("jacobian_server", "-r", "joint_states:=arm/joint_states", "-p", "frame:=base")
        # Deadlines are limits against a hang: on a loaded machine three processes may take long to start.
        assert spin(HANG_LIMIT, lambda: states and twist.get_subscription_count() >= 2 and node.count_subscribers(f"{ns}/arm/joint_states") >= 3
                    and node.count_subscribers(f"{ns}/twist_resolver/joint_command") >= 2), (
            procs.log("twist_resolver") + procs.log("jacobian_server") + procs.log("bag_recorder"))
        spin(0.5)  # let the recorder's subscriptions match
        sent = []
        moving = lambda: [m for m in states if any(m.velocity)]  # noqa: E731

        def pairs():
            """How many of the server's Jacobians belong to a published moving state; at each, J qdot is the
            commanded twist."""
            count = 0
            by_q = {tuple(np.round(m.position, 12)): m for m in moving()}
            for jm in list(jacobians):
                J = multiarray_to_jacobian(jm)
                for q, m in by_q.items():
                    if np.abs(jacobian(UR5E, np.array(m.position)) - J).max() < 1e-12:
                        np.testing.assert_allclose(J @ np.array(m.velocity), XI, atol=1e-9)
                        count += 1
                        break
            return count

        # Twists at 100 Hz until the arm has moved 60 steps and the server has answered 50 of them (it keeps the
        # newest joint_states when it falls behind, so on a loaded machine that can take more steps).
        deadline = time.monotonic() + HANG_LIMIT
        enough = False
        while not enough and time.monotonic() < deadline:
            msg = array_to_twist_stamped(XI, "", node.get_clock().now())
            twist.publish(msg)
            sent.append(msg)
            spin(0.01)
            if len(sent) % 25 == 0:
                enough = len(moving()) >= 60 and pairs() >= 50
        # The command times out: the arm stops.
        assert spin(HANG_LIMIT, lambda: commands and not any(commands[-1].velocity)), "the arm did not stop"

        # JointState out: the commands move the simulated arm, position = current + qdot dt.
        assert len(moving()) >= 50
        cmd = next(m for m in commands if any(m.velocity))
        assert list(cmd.name) == list(UR5E.joint_names)
        assert not any(commands[-1].velocity)  # stopped after the timeout
        # The server's Jacobian at each published state times that state's velocity is the commanded twist.
        assert pairs() >= 50, pairs()

        assert procs.stop("jacobian_server", signal.SIGINT) == 0
        assert procs.stop("twist_resolver", signal.SIGINT) == 0
        assert procs.stop("bag_recorder", signal.SIGTERM) == 0, procs.log("bag_recorder")
        assert "closed" in procs.log("bag_recorder")
    finally:
        procs.kill_all()
        executor.shutdown()
        node.destroy_node()

    # The recorder's bag, read by rosbags: the twists exactly as sent, the arm's states, the commands.
    typestore = get_typestore(Stores.ROS2_JAZZY)
    got = {}
    with Reader(bag) as reader:
        assert {c.topic for c in reader.connections} == {f"{ns}/twist_resolver/twist_cmd", f"{ns}/arm/joint_states",
                                                         f"{ns}/twist_resolver/joint_command"}
        for connection, t, raw in reader.messages():
            got.setdefault(connection.topic.removeprefix(ns), []).append(typestore.deserialize_cdr(raw, connection.msgtype))
    recorded = got["/twist_resolver/twist_cmd"]
    assert len(recorded) == len(sent)
    for r, s in zip(recorded, sent):
        assert (r.header.stamp.sec, r.header.stamp.nanosec) == (s.header.stamp.sec, s.header.stamp.nanosec)
        assert [r.twist.linear.x, r.twist.linear.y, r.twist.angular.z] == [s.twist.linear.x, s.twist.linear.y, s.twist.angular.z]
    # Everything the arm did while this test watched is in the bag (the recorder subscribed before the first twist).
    assert len(got["/arm/joint_states"]) >= len(moving()) and len(got["/twist_resolver/joint_command"]) >= len(moving())
    assert any(np.any(m.velocity) for m in got["/arm/joint_states"])
