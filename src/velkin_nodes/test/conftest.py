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
        from velkin_nodes.node_common import make_executor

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

    def start(self, node_class, name=None, **params):
        kwargs = {"context": self.context, "parameter_overrides": [Parameter(k, value=v) for k, v in params.items()],
                  "namespace": self.ns, "cli_args": ["--ros-args", *self.ros_args()[2:]]}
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
