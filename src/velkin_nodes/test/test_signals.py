"""SIGINT / SIGTERM under load: 100 signals, every one a clean exit (status 0, no traceback, the bag closed).

The five nodes run as processes (forked from node_forker.py, which has imported them once), with both executors
(VELKIN_EXECUTOR=single and the default), while this process publishes their inputs at 1 kHz: joint_states
(every node), twists (twist_resolver, which also publishes on each) and wrenches (wrench_to_torque). Each process
gets its signal after a random delay once it has started; ten run at a time.
"""
import json
import os
import random
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import rclpy
from geometry_msgs.msg import TwistStamped, WrenchStamped
from rosbags.rosbag2 import Reader
from sensor_msgs.msg import JointState

NODES = ["jacobian_server", "twist_resolver", "wrench_to_torque", "trajectory_generator", "bag_recorder"]
BATCHES = 10  # x 5 nodes x (SIGINT, SIGTERM) = 100 signals
UR5E_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
STARTED = {"bag_recorder": "recording "}  # the log line a node writes once it is constructed
STARTED_DEFAULT = "robot 'ur5e' from"
# Limits against a hang, not measurements: ten processes start at once beside 1 kHz traffic, on a machine that may be
# busy with other work. A process hung in its shutdown ends itself after SHUTDOWN_TIMEOUT (30 s, velkin_nodes.node.executable).
START_LIMIT = 300.0
EXIT_LIMIT = 120.0


class Forker:
    """node_forker.py as a subprocess: start node processes, learn their exit statuses."""

    def __init__(self, env):
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).with_name("node_forker.py"))], env=env,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.exited = {}
        assert "ready" in json.loads(self.proc.stdout.readline())

    def start(self, module, argv, log, env):
        self.proc.stdin.write(json.dumps({"module": module, "argv": argv, "log": str(log), "env": env}) + "\n")
        self.proc.stdin.flush()
        while True:
            reply = json.loads(self.proc.stdout.readline())
            if "started" in reply:
                return reply["started"]
            self.exited[reply["exited"]] = reply["status"]

    def wait(self, pid, timeout):
        """pid's exit status, or None if it is still running after timeout (then it is killed)."""
        deadline = time.monotonic() + timeout
        while pid not in self.exited:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.proc.stdout], [], [], left)[0]:
                os.kill(pid, signal.SIGKILL)
                return None
            reply = json.loads(self.proc.stdout.readline())
            self.exited[reply["exited"]] = reply["status"]
        return self.exited[pid]

    def close(self):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


class Traffic(threading.Thread):
    """joint_states, twists and wrenches at 1 kHz (a busy-wait-free schedule: sleep to the next millisecond)."""

    def __init__(self, node, ns):
        super().__init__(daemon=True)
        self.pubs = [(node.create_publisher(JointState, f"{ns}/joint_states", 10), self.joint_state),
                     (node.create_publisher(TwistStamped, f"{ns}/twist_cmd", 10), self.twist),
                     (node.create_publisher(WrenchStamped, f"{ns}/wrench", 10), self.wrench)]
        self.running = True
        self.sent = 0

    def joint_state(self, k):
        q = [0.1, -1.2, 1.5, -0.5, 1.2, 0.01 * (k % 100)]
        return JointState(name=UR5E_JOINTS, position=q, velocity=[0.0] * 6, effort=[0.5] * 6)

    @staticmethod
    def twist(k):
        msg = TwistStamped()
        msg.header.frame_id = "tool0"
        msg.twist.linear.x, msg.twist.angular.z = 0.05, 0.1 * (-1) ** k
        return msg

    @staticmethod
    def wrench(k):
        msg = WrenchStamped()
        msg.wrench.force.z = -5.0 - k % 3
        return msg

    def run(self):
        next_time = time.monotonic()
        k = 0
        while self.running:
            for pub, make in self.pubs:
                pub.publish(make(k))
            k += 1
            self.sent += 1
            next_time += 1e-3
            delay = next_time - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                next_time = time.monotonic()  # behind (a loaded machine): no catch-up burst


def node_argv(node, ns, tmp_path, tag):
    args = ["-r", f"__ns:={ns}/{tag}", "-r", f"__node:={node}", "-r", f"joint_states:={ns}/joint_states",
            "-p", "diagnostics_period:=0.05"]
    if node == "bag_recorder":
        args += ["-p", f"output:={tmp_path / tag}", "-p", f"topics:=[{ns}/joint_states]", "-p", "compression:=none",
                 "-p", "discovery_period:=0.05"]
    else:
        args += ["-p", "robot:=ur5e"]
    if node == "twist_resolver":
        args += ["-r", f"~/twist_cmd:={ns}/twist_cmd", "-p", "rate:=500.0"]
    if node == "wrench_to_torque":
        args += ["-r", f"~/wrench:={ns}/wrench", "-p", "gravity_compensation:=true"]
    if node == "jacobian_server":
        args += ["-p", "visualization_period:=0.0"]
    return [node, "--ros-args", *args]


def wait_started(node, log, timeout):
    text = STARTED.get(node, STARTED_DEFAULT)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and text in log.read_text():
            return True
        time.sleep(0.01)
    return False


def test_100_signals_under_load_all_clean(tmp_path, ros_context, ros_domain_id):
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    ns = f"/t{os.getpid()}_signals"
    probe = rclpy.create_node("signal_test_traffic", context=ros_context)
    traffic = Traffic(probe, ns)
    traffic.start()
    forker = Forker(env)
    rng = random.Random(11)
    results, problems = [], []
    recorded = 0
    try:
        for batch in range(BATCHES):
            executor = "single" if batch % 2 else "events"
            runs = []
            for node in NODES:
                for sig in (signal.SIGINT, signal.SIGTERM):
                    tag = f"b{batch}_{node}_{sig.name}"
                    log = tmp_path / f"{tag}.log"
                    pid = forker.start(f"velkin_nodes.{node}", node_argv(node, ns, tmp_path, tag), log,
                                       {"VELKIN_EXECUTOR": executor})
                    runs.append((node, sig, tag, log, pid))
            for node, sig, tag, log, pid in runs:
                if not wait_started(node, log, START_LIMIT):
                    problems.append(f"{tag}: did not start: {log.read_text() if log.exists() else ''}")
            # One exit at a time: Fast DDS 2.14 can livelock in a participant's destruction when a remote endpoint
            # disappears at the same moment (seen once in 100 with ten processes exiting together; not velkin's).
            for node, sig, tag, log, pid in rng.sample(runs, len(runs)):
                time.sleep(rng.uniform(0.0, 0.1))
                os.kill(pid, sig)
                status = forker.wait(pid, EXIT_LIMIT)
                text = log.read_text()
                results.append((tag, status))
                if status != 0 or "Traceback" in text or "context is invalid" in text:
                    problems.append(f"{tag} ({executor}): status {status}\n{text[-3000:]}")
                if node == "bag_recorder" and status == 0:
                    assert (tmp_path / tag / "metadata.yaml").is_file(), tag
                    with Reader(tmp_path / tag) as reader:  # its metadata and summary are complete
                        recorded += reader.message_count
    finally:
        traffic.running = False
        traffic.join(5.0)
        forker.close()
        probe.destroy_node()
    assert len(results) == 100
    assert traffic.sent > 1000 and recorded > 0  # the load was there
    assert not problems, "\n\n".join(problems)
