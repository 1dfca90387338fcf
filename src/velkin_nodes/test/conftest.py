"""Headless, in-process harness for the node tests: real rclpy, one EventsExecutor, a probe node.

The root conftest.py gives each test module its own ROS_DOMAIN_ID and each test its own Context. Each test's
nodes and probe also live in a namespace of their own (/t<pid>_<k>), and the nodes' global topics
(/robot_description, /diagnostics) are remapped into it, so that other ROS traffic on the same domain — another
test run, a robot, ros_noise.py publishing on velkin's topic names — never reaches them. Tests name topics as
the nodes would see them un-namespaced ("/joint_states"); ``topic()`` maps them into the test's namespace.
"""
import itertools
import os
import time
from dataclasses import dataclass, field

import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter


_NAMESPACES = (f"/t{os.getpid()}_{k}" for k in itertools.count())
GLOBAL_TOPICS = ("/robot_description", "/diagnostics")  # absolute names the nodes use
# The least time a wait gives its condition, whatever timeout a test names: deadlines are limits against a hang, not
# measurements, and on a loaded machine (both cores busy, other ROS traffic) discovery and callbacks can take seconds.
HANG_LIMIT = 60.0


class Harness:
    """Nodes under test and a probe node (publishers, recording subscriptions) spun by one executor."""

    def __init__(self, context):
        from velkin_nodes.node.executable import make_executor

        self.context = context
        self.ns = next(_NAMESPACES)
        self.executor = make_executor(context)
        self.probe = rclpy.create_node("test_probe", namespace=self.ns, context=context)
        self.executor.add_node(self.probe)
        self.nodes = []

    def topic(self, name):
        """An absolute topic name inside the test's namespace ("/joint_states" -> "/t123_4/joint_states")."""
        return self.ns + name if name.startswith("/") else name

    def ros_args(self):
        """Command-line remappings that put a node process in this test's namespace, global topics included."""
        args = ["-r", f"__ns:={self.ns}"]
        for name in GLOBAL_TOPICS:
            args += ["-r", f"{name}:={self.topic(name)}"]
        return args

    def start(self, node_class, name=None, remap=None, **params):
        """A node of node_class in the test's namespace with these parameters; remap: {from: to} topic names."""
        extra = [a for old, new in (remap or {}).items() for a in ("-r", f"{old}:={new}")]
        kwargs = {"context": self.context, "parameter_overrides": [Parameter(k, value=v) for k, v in params.items()],
                  "namespace": self.ns, "cli_args": ["--ros-args", *self.ros_args()[2:], *extra]}
        if name:
            kwargs["node_name"] = name
        node = node_class(**kwargs)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def record(self, msg_type, topic, qos=10, timed=False):
        """A list that fills with the messages arriving on topic ((monotonic receipt time, msg) pairs if timed)."""
        received = []
        callback = (lambda m: received.append((time.monotonic(), m))) if timed else received.append
        self.probe.create_subscription(msg_type, self.topic(topic), callback, qos)
        return received

    def publisher(self, msg_type, topic, qos=10):
        return self.probe.create_publisher(msg_type, self.topic(topic), qos)

    def spin_until(self, predicate, timeout=5.0):
        """Spin until predicate() holds; False if it still does not after max(timeout, HANG_LIMIT) s."""
        return self._spin_until(predicate, time.monotonic() + max(timeout, HANG_LIMIT))

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.01, max(0.0, deadline - time.monotonic())))

    def connect(self, publisher, subscribers=1, timeout=5.0):
        """Wait until publisher has matched `subscribers` subscriptions (discovery), spinning meanwhile."""
        assert self.spin_until(lambda: publisher.get_subscription_count() >= subscribers, timeout), (
            f"{publisher.topic_name}: no subscriber after {max(timeout, HANG_LIMIT)} s"
        )

    def wait_publisher(self, topic, timeout=5.0):
        topic = self.topic(topic)
        assert self.spin_until(lambda: self.probe.count_publishers(topic) >= 1, timeout), f"no publisher on {topic}"

    def publish_until(self, publisher, msg, predicate, timeout=5.0, period=0.02):
        """Publish msg every period until predicate() (covers discovery), return whether it held (within
        max(timeout, HANG_LIMIT) s)."""
        deadline = time.monotonic() + max(timeout, HANG_LIMIT)
        while time.monotonic() < deadline:
            publisher.publish(msg)
            if self._spin_until(predicate, time.monotonic() + period):
                return True
        return bool(predicate())

    def _spin_until(self, predicate, deadline):
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return bool(predicate())

    def close(self):
        for node in self.nodes:
            node.close()
        self.executor.shutdown()
        for node in self.nodes:
            node.destroy_node()
        self.probe.destroy_node()


@pytest.fixture
def harness(ros_context):
    h = Harness(ros_context)
    yield h
    h.close()


# ---------------------------------------------------------------------- sim_arm in a Harness

UR5E_Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]
# A wall-clock limit for hangs only: every wait of SimRun is for a condition in simulated time, which a loaded machine
# slows down (the simulation falls behind) but never stops; seconds of simulated time may take long at a low rate.
SIM_HANG = 2 * HANG_LIMIT


@dataclass
class States:
    """joint_states as they arrive: stamps (simulated seconds), positions, velocities, efforts."""

    messages: list = field(default_factory=list)

    def __call__(self, msg):
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.messages.append((stamp, np.array(msg.position), np.array(msg.velocity), np.array(msg.effort)))

    def arrays(self, since=-np.inf, until=np.inf):
        """(stamps, positions, velocities, efforts) of the messages stamped in [since, until]."""
        rows = [m for m in self.messages if since <= m[0] <= until]
        return tuple(np.array([r[k] for r in rows]) for k in range(4))


class SimRun:
    """sim_arm nodes in a Harness: start one, wait in simulated time."""

    q0 = UR5E_Q0

    def __init__(self, harness):
        self.harness = harness

    def start(self, **params):
        """sim_arm on the UR5e at q0 (use_sim_time: stamps in simulated time, /clock inside the test's namespace) and
        a recorder of its joint_states, once the first one is in."""
        from sensor_msgs.msg import JointState
        from velkin_nodes.sim_arm import SimArm

        h = self.harness
        params = {"robot": "ur5e", "initial_positions": UR5E_Q0, "use_sim_time": True, **params}
        sim = h.start(SimArm, remap={"/clock": h.topic("/clock")}, **params)
        states = States()
        h.probe.create_subscription(JointState, h.topic("/joint_states"), states, 1000)
        assert h.spin_until(lambda: states.messages, SIM_HANG), "no joint_states from sim_arm"
        return sim, states

    def spin(self, sim, seconds, until=None, each=None, period=0.01):
        """Spin until the simulation has advanced by ``seconds`` (or until ``until()``), calling ``each()`` (a
        command to stream) every ``period`` of wall-clock time; returns the simulated time reached."""
        end = sim.sim.time + seconds
        deadline = time.monotonic() + SIM_HANG
        due = 0.0
        while sim.sim.time < end and not (until is not None and until()):
            now = time.monotonic()
            assert now < deadline, f"the simulation did not advance {seconds} s within {SIM_HANG} s"
            if each is not None and now >= due:
                each()
                due = now + period
            self.harness.executor.spin_once(timeout_sec=0.002)
        return sim.sim.time


@pytest.fixture
def sim_run(harness):
    return SimRun(harness)


@pytest.fixture
def ur5e_without_wrist_3_limits(tmp_path):
    """tmp_path/ur5e_without_wrist_3_limits.urdf: ur5e.urdf with wrist_3_joint's <limit> without lower/upper,
    [0, 0] to velkin (the URDF specification), unlimited to MuJoCo's URDF compiler: a model the two disagree on."""
    from pathlib import Path

    import velkin_core

    text = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()
    head, _, tail = text.rpartition('lower="-6.283185307179586" upper="6.283185307179586" velocity="3.141592653589793" effort="28"')
    path = tmp_path / "ur5e_without_wrist_3_limits.urdf"
    path.write_text(head + 'velocity="3.141592653589793" effort="28"' + tail)
    return path
