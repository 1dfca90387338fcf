"""bag_recorder: record topics to a rosbag2-compatible MCAP bag (the adapters' BagWriter), no rosbag2 needed.

Parameters: ``topics`` (empty = every topic it discovers), ``exclude``, ``output`` (bag directory), ``max_bag_size``
(bytes, 0 = one file), ``compression``, ``discovery_period``, ``fsync``. Topics are found by polling the graph; each is
subscribed raw (CDR bytes are written as they arrive, stamped with the node clock at receipt, as ros2 bag
record does), with a QoS that matches its publishers (reliable / transient local only when all of them are).
SIGINT / SIGTERM end the spin and close the bag cleanly (summary, statistics, metadata.yaml).
"""

import time

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from velkin_core.errors import VelkinError
from velkin_msgs_adapters.mcap_schema import message_class

from .node.base import VelkinNode
from .node.executable import run_node


def default_output():
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


def adapted_qos(publishers):
    """rosbag2's adaptive QoS: reliable / transient local only if every publisher offers it."""
    reliable = bool(publishers) and all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(10, len(publishers)) if not latched else max(1, len(publishers)),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class BagRecorder(VelkinNode):
    NODE_NAME = "bag_recorder"

    def __init__(self, **kwargs):
        super().__init__(needs_model=False, **kwargs)
        self.declare("topics", [], "topics to record (names as given, remapping applies); empty = every topic discovered", list_of=str,
                     read_only=True)
        self.declare("exclude", [], "topics never recorded (e.g. /rosout)", list_of=str, read_only=True)
        self.declare("output", "", "bag directory to create; empty = rosbag2_YYYY_MM_DD-HH_MM_SS in the working directory", read_only=True)
        self.declare("max_bag_size", 0, "split the bag into a new .mcap file past this many bytes; 0 = never", range=(0, 2**62), read_only=True)
        self.declare("compression", "zstd", "chunk compression", choices=("zstd", "lz4", "none"), read_only=True)
        self.declare("discovery_period", 0.5, "how often the graph is polled for new topics (s)", range=(0.01, 60.0))
        self.declare("fsync", False, "fsync each chunk written (every 1 s): a power loss then loses at most 1 s", read_only=True)
        self.start_model()
        from velkin_msgs_adapters.bag_writer import BagWriter

        self.output = self.p.output or default_output()
        # BagWriter refuses an existing non-empty directory (BagError, a VelkinError: exit status 2).
        self.writer = BagWriter(self.output, compression=self.p.compression, max_bag_size=self.p.max_bag_size or None,
                                fsync=self.p.fsync)
        self.subscriptions_by_topic = {}
        self.message_counts = {}
        self._closed = False
        self._wanted = {self.resolve_topic_name(t) for t in self.p.topics}
        self._excluded = {self.resolve_topic_name(t) for t in self.p.exclude}
        self._discover()
        self._timer = self.create_timer(self.p.discovery_period, self.safe(self._discover))
        what = ", ".join(sorted(self._wanted)) if self._wanted else "every topic"
        self.get_logger().info(f"recording {what} to {self.output}")

    def _discover(self):
        if self._closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self.subscriptions_by_topic or topic in self._excluded:
                continue
            if self._wanted and topic not in self._wanted:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # only subscribers so far: wait for a publisher to learn its QoS
            type_name = types[0]
            if len(types) > 1:
                self.drop("several_types", f"{topic} has several types {types}; recording {type_name}")
            try:
                cls = message_class(type_name)
            except VelkinError:
                self.drop("unknown_type", f"{topic}: type {type_name} is not installed; not recorded")
                self.subscriptions_by_topic[topic] = None
                continue
            qos = adapted_qos(publishers)
            try:
                self.writer.add_topic(topic, type_name, qos=[p.qos_profile for p in publishers])
            except VelkinError as e:  # e.g. no .msg definition installed for the schema
                self.drop("unknown_type", f"{topic}: {e}; not recorded")
                self.subscriptions_by_topic[topic] = None
                continue
            self.message_counts[topic] = 0
            self.subscriptions_by_topic[topic] = self.create_subscription(
                cls, topic, self.safe(self._callback(topic), f"record {topic}"), qos, raw=True
            )
            self.get_logger().info(f"subscribed to {topic} ({type_name})")

    def _callback(self, topic):
        def on_message(data):
            if self._closed:
                return
            self.writer.write(topic, data, self.get_clock().now().nanoseconds)
            self.message_counts[topic] += 1
            self.counters["messages"] += 1

        return on_message

    def close(self):
        if self._closed or not hasattr(self, "writer"):
            return
        self._closed = True
        self.writer.close()
        total = sum(self.message_counts.values())
        self.get_logger().info(f"closed {self.output}: {total} messages on {len(self.message_counts)} topics")


def main(args=None):
    return run_node(BagRecorder, args)


if __name__ == "__main__":
    raise SystemExit(main())
