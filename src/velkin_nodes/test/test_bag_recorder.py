"""bag_recorder in process: discovers topics, records them with matching QoS, and the bag reads back in rosbags."""
import pytest
from rclpy.parameter import Parameter
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from velkin_core.errors import VelkinError
from velkin_nodes.bag_recorder import BagRecorder
from velkin_nodes.node.qos import ROBOT_DESCRIPTION_QOS


def read_bag(path):
    typestore = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with Reader(path) as reader:
        topics = {c.topic: c for c in reader.connections}
        for connection, t, raw in reader.messages():
            out.setdefault(connection.topic, []).append((t, typestore.deserialize_cdr(raw, connection.msgtype)))
    return topics, out


def test_records_all_discovered_topics(harness, tmp_path):
    JS, RD = harness.topic("/joint_states"), harness.topic("/robot_description")
    latched = harness.publisher(String, "/robot_description", ROBOT_DESCRIPTION_QOS)
    latched.publish(String(data="<robot name='r'/>"))  # before the recorder exists: transient local catches it
    output = tmp_path / "bag"
    node = harness.start(BagRecorder, output=str(output), discovery_period=0.05)
    js = harness.publisher(JointState, "/joint_states")
    assert harness.spin_until(lambda: JS in node.subscriptions_by_topic and js.get_subscription_count(), 10.0)
    sent = []
    for k in range(20):
        msg = JointState(name=["a", "b"], position=[0.1 * k, -0.2 * k], velocity=[1.0, 2.0])
        msg.header.stamp.sec = 100 + k
        js.publish(msg)
        sent.append(msg)
        harness.spin_for(0.005)
    assert harness.spin_until(lambda: node.message_counts.get(JS) == 20 and node.message_counts.get(RD) == 1, 10.0), node.message_counts
    node.close()
    topics, messages = read_bag(output)
    assert topics[JS].msgtype == "sensor_msgs/msg/JointState"
    assert [list(m.position) for _, m in messages[JS]] == [list(m.position) for m in sent]
    assert [m.header.stamp.sec for _, m in messages[JS]] == list(range(100, 120))
    assert messages[RD][0][1].data == "<robot name='r'/>"
    # The latched topic is recorded with the publisher's durability, for playback to latch again.
    (qos,) = topics[RD].ext.offered_qos_profiles
    assert "TRANSIENT_LOCAL" in str(qos.durability).upper() or int(qos.durability) == 1, qos
    times = [t for t, _ in messages[JS]]
    assert times == sorted(times)


def test_records_only_the_listed_topics(harness, tmp_path):
    JS = harness.topic("/joint_states")
    output = tmp_path / "bag"
    node = harness.start(BagRecorder, output=str(output), topics=["joint_states"], discovery_period=0.05)
    js = harness.publisher(JointState, "/joint_states")
    other = harness.publisher(String, "/chatter")
    assert harness.spin_until(lambda: js.get_subscription_count() >= 1, 10.0)
    harness.spin_for(0.3)
    js.publish(JointState(name=["a"], position=[1.0]))
    other.publish(String(data="x"))
    assert harness.spin_until(lambda: node.message_counts.get(JS) == 1, 5.0)
    harness.spin_for(0.2)
    assert set(node.message_counts) == {JS}
    node.close()
    topics, messages = read_bag(output)
    assert set(topics) == {JS} and messages[JS][0][1].position.tolist() == [1.0]


def test_refuses_to_overwrite(harness, tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "old.mcap").write_bytes(b"x")
    with pytest.raises(VelkinError, match="already exists"):
        harness.start(BagRecorder, output=str(tmp_path / "bag"))


def test_read_only_parameters(harness, tmp_path):
    node = harness.start(BagRecorder, output=str(tmp_path / "bag"))
    assert not node.set_parameters([Parameter("output", value=str(tmp_path / "other"))])[0].successful
    assert not node.set_parameters([Parameter("compression", value="lz4")])[0].successful
    assert node.describe_parameter("max_bag_size").integer_range[0].from_value == 0


def test_splits_by_size(harness, tmp_path):
    output = tmp_path / "bag"
    JS = harness.topic("/joint_states")
    node = harness.start(BagRecorder, output=str(output), topics=[JS], max_bag_size=4096, compression="none",
                         discovery_period=0.05)
    js = harness.publisher(JointState, "/joint_states")
    assert harness.spin_until(lambda: js.get_subscription_count() >= 1, 10.0)
    harness.spin_for(0.2)
    for k in range(300):
        js.publish(JointState(name=["a", "b", "c"], position=[float(k), 0.0, 1.0]))
        harness.spin_for(0.001)
    assert harness.spin_until(lambda: node.message_counts.get(JS) == 300, 10.0), node.message_counts
    node.close()
    assert len(list(output.glob("*.mcap"))) >= 2
    _, messages = read_bag(output)
    assert [m.position[0] for _, m in messages[JS]] == [float(k) for k in range(300)]


def test_sigint_closes_the_bag(tmp_path, ros_domain_id):
    """As a process: SIGINT ends the recording with a complete bag (metadata.yaml, summary)."""
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = Path(sys.executable).with_name("bag_recorder")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "velkin_nodes.bag_recorder"]
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    output = tmp_path / "bag"
    proc = subprocess.Popen(cmd + ["--ros-args", "-p", f"output:={output}"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120  # against a hang only
    while not list(output.glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(1.0)  # it records its own /rosout and /parameter_events
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 0, proc.stdout.read()
    assert (output / "metadata.yaml").is_file()
    topics, _ = read_bag(output)
    assert "/rosout" in topics or "/parameter_events" in topics
