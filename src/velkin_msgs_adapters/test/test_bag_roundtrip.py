import io
import os
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message, MessageIndex
from mcap.stream_reader import StreamReader, breakup_chunk, get_chunk_data_stream
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.mcap_schema import message_class, message_definition

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/wrench": "geometry_msgs/msg/WrenchStamped",
    "/ellipsoid": "visualization_msgs/msg/MarkerArray",
    "/singularity": "diagnostic_msgs/msg/DiagnosticArray",
    "/plan": "trajectory_msgs/msg/JointTrajectory",
    "/jacobian": "std_msgs/msg/Float64MultiArray",
    "/twist_cmd": "geometry_msgs/msg/TwistStamped",
    "/pose": "geometry_msgs/msg/PoseStamped",
}
SAMPLE = Path(__file__).resolve().parents[3] / "bags" / "sample_ur5e"


def write_mixed_bag(path, make_random_message, n=400, seed=0, **writer_options):
    """A bag of random messages on TOPICS at increasing log times; returns [(topic, t, msg)]."""
    rng = np.random.default_rng(seed)
    names = list(TOPICS)
    written = []
    with BagWriter(path, **writer_options) as bag:
        for topic, type_name in TOPICS.items():
            bag.add_topic(topic, type_name)
        for k in range(n):
            topic = names[int(rng.integers(len(names)))]
            msg = make_random_message(message_class(TOPICS[topic]), rng)
            t = 1_000_000_000 + 1_000_000 * k
            bag.write(topic, msg, t)
            written.append((topic, t, msg))
    return written


def test_our_reader_returns_what_was_written(bag_dir, make_random_message):
    written = write_mixed_bag(bag_dir, make_random_message)
    with BagReader(bag_dir) as bag:
        assert {t: (i.type, i.count) for t, i in bag.topics.items()} == {
            t: (TOPICS[t], sum(1 for w in written if w[0] == t)) for t in TOPICS}
        assert (bag.start_ns, bag.end_ns, bag.message_count) == (written[0][1], written[-1][1], len(written))
        assert list(bag.messages()) == written
        assert bag.recovered == [] and bag.skipped == []
        raw = list(bag.raw_messages(["/wrench", "/pose"], start_ns=1_100_000_000, end_ns=1_300_000_000))
        want = [w for w in written if w[0] in ("/wrench", "/pose") and 1_100_000_000 <= w[1] < 1_300_000_000]
        assert [(t, ts) for t, ts, _ in raw] == [(t, ts) for t, ts, _ in want]
        assert all(data == encoder(type(m))(m) for (_, _, data), (_, _, m) in zip(raw, want))


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_rosbags_reads_our_bag_and_gets_the_same_values(bag_dir, make_random_message, compression):
    written = write_mixed_bag(bag_dir, make_random_message, compression=compression)
    with AnyReader([bag_dir], default_typestore=TYPESTORE) as reader:
        assert {c.topic: (c.msgtype, c.msgcount) for c in reader.connections} == {
            t: (TOPICS[t], sum(1 for w in written if w[0] == t)) for t in TOPICS}
        got = []
        for connection, t, raw in reader.messages():
            theirs = reader.deserialize(raw, connection.msgtype)
            cls = message_class(connection.msgtype)
            got.append((connection.topic, t, deserialize_message(bytes(TYPESTORE.serialize_cdr(theirs, connection.msgtype)), cls)))
        assert got == written
        qos = reader.connections[0].ext.offered_qos_profiles[0]
        assert qos.depth == 10 and qos.durability == QosDurability.VOLATILE


def test_we_read_bags_rosbags_writes(tmp_path, make_joint_states):
    msgs, q, stamps = make_joint_states(300, names=["j0", "j1", "j2"])
    path = tmp_path / "by_rosbags"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=TYPESTORE)
        for m, t in zip(msgs, stamps):
            theirs = TYPESTORE.deserialize_cdr(encoder(JointState)(m), "sensor_msgs/msg/JointState")
            writer.write(conn, int(t), TYPESTORE.serialize_cdr(theirs, "sensor_msgs/msg/JointState"))
    (mcap_file,) = path.glob("*.mcap")
    for source in (path, mcap_file):
        with BagReader(source) as bag:
            assert bag.topics == {"/joint_states": ("sensor_msgs/msg/JointState", 300)}
            assert [m for _, _, m in bag.messages()] == msgs
            assert [t for _, t, _ in bag.messages()] == stamps.tolist()
        data = read_joint_states(source)
        np.testing.assert_array_equal(data["q"], q)
        np.testing.assert_array_equal(data["t_ns"], stamps)
        assert data["names"] == ("j0", "j1", "j2")


def _record_at(f, offset, cls):
    f.seek(offset + 9)
    return cls.read(ReadDataStream(f))


def test_mcap_validating_reader_accepts_our_file_and_its_indexes(bag_dir, make_random_message):
    written = write_mixed_bag(bag_dir, make_random_message, n=3000, chunk_size=64 * 1024)
    (path,) = bag_dir.glob("*.mcap")
    with open(path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)  # chunk and data-section CRCs
        assert sum(isinstance(r, Message) for r in records) == len(written)
        f.seek(0)
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary.statistics.message_count == len(written)
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count > 5
        assert [(c.topic, m.log_time) for _, c, m in reader.iter_messages()] == [(w[0], w[1]) for w in written]
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert yaml.safe_load(channel.metadata["offered_qos_profiles"])[0]["history"] == "keep_last"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg" and schema.name in TOPICS.values()
        for ci in summary.chunk_indexes:  # every index entry points at a message of its channel and time
            chunk = _record_at(f, ci.chunk_start_offset, Chunk)
            assert (chunk.message_start_time, chunk.message_end_time) == (ci.message_start_time, ci.message_end_time)
            data = get_chunk_data_stream(chunk, validate_crc=True)[0].read(chunk.uncompressed_size)
            for channel_id, offset in ci.message_index_offsets.items():
                index = _record_at(f, offset, MessageIndex)
                assert index.channel_id == channel_id
                for log_time, pos in index.records:
                    message = Message.read(ReadDataStream(io.BytesIO(data[pos + 9:])), int.from_bytes(data[pos + 1:pos + 9], "little"))
                    assert data[pos] == 0x05 and (message.channel_id, message.log_time) == (channel_id, log_time)
            assert sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True)) == sum(
                len(_record_at(f, o, MessageIndex).records) for o in ci.message_index_offsets.values())
        (meta,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        inner = yaml.safe_load(meta.metadata["serialized_metadata"])  # the mapping itself, as rosbag2 stores it
        assert inner["version"] == 9 and inner["message_count"] == len(written)


def test_metadata_yaml_has_every_field_rosbag2_requires(bag_dir, make_random_message):
    written = write_mixed_bag(bag_dir, make_random_message, n=50)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["bag_0.mcap"] and info["custom_data"] == {}
    assert info["message_count"] == 50
    assert info["starting_time"]["nanoseconds_since_epoch"] == written[0][1]
    assert info["duration"]["nanoseconds"] == written[-1][1] - written[0][1]
    (f,) = info["files"]
    assert (f["path"], f["message_count"]) == ("bag_0.mcap", 50)
    for entry in info["topics_with_message_count"]:
        meta = entry["topic_metadata"]
        assert meta["type"] == TOPICS[meta["name"]] and meta["serialization_format"] == "cdr"
        assert meta["type_description_hash"] == TYPESTORE.hash_rihs01(meta["type"])
        assert isinstance(meta["offered_qos_profiles"], list)  # version 9: a YAML list, not a string


def test_recorded_qos_is_what_the_publisher_offered(bag_dir):
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/robot_description", "std_msgs/msg/String", qos=latched)
    with AnyReader([bag_dir], default_typestore=TYPESTORE) as reader:
        (qos,) = reader.connections[0].ext.offered_qos_profiles
        assert qos.durability == QosDurability.TRANSIENT_LOCAL and qos.depth == 1


@pytest.mark.parametrize("option", [{"max_bag_size": 60_000}, {"max_bag_duration": 0.1}])
def test_split_bags_are_read_in_order_by_us_and_rosbags(bag_dir, make_random_message, option):
    written = write_mixed_bag(bag_dir, make_random_message, n=1200, chunk_size=4096, **option)
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = [bag_dir / p for p in info["relative_file_paths"]]
    assert len(files) > 2 and sorted(files) == sorted(bag_dir.glob("*.mcap"))
    assert [f.name for f in files] == [f"bag_{k}.mcap" for k in range(len(files))]
    assert sum(f["message_count"] for f in info["files"]) == 1200
    if "max_bag_size" in option:
        # a file closes once its bytes plus the open chunk's reach the limit; only that chunk's
        # compression can make it smaller, and the summary (repeating the schemas), the rosbag2
        # metadata record and the indexes add to it
        schemas = sum(len(message_definition(t)) for t in TOPICS.values())
        sizes = [os.path.getsize(f) for f in files]
        assert all(60_000 - 4096 <= size < 60_000 + 2 * schemas + 20_000 for size in sizes[:-1])
    else:
        assert all(f["duration"]["nanoseconds"] < 100_000_000 for f in info["files"])
    with BagReader(bag_dir) as bag:
        assert list(bag.messages()) == written
    with AnyReader([bag_dir], default_typestore=TYPESTORE) as reader:
        assert [t for _, t, _ in reader.messages()] == [w[1] for w in written]


def test_a_chunk_reaches_the_file_within_the_chunk_interval(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(3)
    bag = BagWriter(bag_dir, chunk_interval=0.2)
    bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for k, m in enumerate(msgs):
        bag.write("/joint_states", m, k)
    time.sleep(0.5)  # no more writes: the flush thread must write the chunk
    with BagReader(bag_dir) as reader:  # the file of a live recording: no footer yet
        assert reader.recovered[0].messages == 3
        assert [m for _, _, m in reader.messages()] == msgs
    bag.close()
    with BagReader(bag_dir) as reader:
        assert reader.recovered == [] and reader.message_count == 3


def test_sample_bag_is_small_and_readable_by_rosbags():
    size = sum(f.stat().st_size for f in SAMPLE.iterdir())
    assert size < 200_000
    data = read_joint_states(SAMPLE)
    assert data["names"][0] == "shoulder_pan_joint" and data["q"].shape == (300, 6)
    assert data["t"][0] == 0.0 and data["t0_ns"] == data["t_ns"][0]
    np.testing.assert_allclose(np.diff(data["t"]), 0.01, rtol=1e-12)
    with AnyReader([SAMPLE], default_typestore=TYPESTORE) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {"/joint_states": 300, "/wrench": 150}
        t = [t for _, t, _ in reader.messages()]
        assert t == sorted(t)
