"""Bags from other writers and rosbag2's own records: what rosbag2 tools expect of ours, and
bags of every layout a user may bring (rosbags, the mcap library, channels only in chunks,
truncated anywhere, corrupt chunks, types that are not installed)."""

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapLibraryWriter
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from sensor_msgs.msg import JointState

from velkin_msgs_adapters.bag_errors import BagError
from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_reindex import reindex
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.mcap_schema import message_definition

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
JS = "sensor_msgs/msg/JointState"
encode = encoder(JointState)


def rosbags_cdr(msg):
    """The CDR bytes rosbags' serializer makes of an rclpy JointState."""
    theirs = TYPESTORE.deserialize_cdr(encode(msg), JS)
    return bytes(TYPESTORE.serialize_cdr(theirs, JS))


def rosbag2_record(mcap_file):
    with open(mcap_file, "rb") as f:
        (meta,) = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    return meta.metadata


def key_paths(obj, prefix=""):
    """The paths of the keys of nested mappings (a list stands for its first element)."""
    if isinstance(obj, list):
        return key_paths(obj[0], prefix + "[]") if obj else set()
    if not isinstance(obj, dict):
        return set()
    return {p for k, v in obj.items() for p in {prefix + "/" + k} | key_paths(v, prefix + "/" + k)}


def test_the_rosbag2_record_has_the_structure_rosbags_and_rosbag2_write(tmp_path, make_joint_states):
    msgs, _, stamps = make_joint_states(20)
    theirs = tmp_path / "theirs"
    with Writer(theirs, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/joint_states", JS, typestore=TYPESTORE)
        for m, t in zip(msgs, stamps):
            writer.write(conn, int(t), rosbags_cdr(m))
    ours = tmp_path / "ours"
    with BagWriter(ours, max_bag_size=4000, chunk_size=1000) as bag:
        bag.add_topic("/joint_states", JS)
        for m, t in zip(msgs, stamps):
            bag.write("/joint_states", m, int(t))
    their_record = rosbag2_record(next(theirs.glob("*.mcap")))
    files = sorted(ours.glob("*.mcap"))
    assert len(files) > 1
    total = 0
    for path in files:
        record = rosbag2_record(path)
        # rosbag2_storage_mcap writes these two keys; rosbags only the first
        assert set(record) == {"serialized_metadata", "ROS_DISTRO"} and record["ROS_DISTRO"] == "jazzy"
        assert set(their_record) <= set(record)
        text = record["serialized_metadata"]
        assert text.startswith("version: 9\n")  # the mapping itself: rosbag2 reads node["version"]
        info = yaml.safe_load(text)
        their_info = yaml.safe_load(their_record["serialized_metadata"])
        # the same fields at every level (rosbags leaves the QoS list and custom_data empty)
        assert key_paths(info) - key_paths(their_info) == {
            p for p in key_paths(info) if "offered_qos_profiles[]/" in p or p.startswith("/custom_data/")}
        assert key_paths(their_info) <= key_paths(info)
        assert info["relative_file_paths"] == [path.name] and info["files"][0]["path"] == path.name
        with BagReader(path) as one:
            assert info["message_count"] == one.message_count
            assert info["topics_with_message_count"][0]["message_count"] == one.message_count
        total += info["message_count"]
    assert total == len(msgs)


@pytest.mark.parametrize("mode", [CompressionMode.NONE, CompressionMode.STORAGE, CompressionMode.FILE,
                                  CompressionMode.MESSAGE])
def test_we_read_rosbags_bags_in_each_compression_mode(tmp_path, make_joint_states, mode):
    msgs, q, stamps = make_joint_states(200)
    path = tmp_path / "rosbags"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/joint_states", JS, typestore=TYPESTORE)
        for m, t in zip(msgs, stamps):
            writer.write(conn, int(t), rosbags_cdr(m))
    with BagReader(path) as bag:
        assert bag.topics == {"/joint_states": (JS, 200)}
        assert [m for _, _, m in bag.messages()] == msgs
        assert [t for _, t, _ in bag.raw_messages(start_ns=int(stamps[5]), end_ns=int(stamps[9]))] == stamps[5:9].tolist()
    np.testing.assert_array_equal(read_joint_states(path)["q"], q)
    if mode in (CompressionMode.FILE, CompressionMode.MESSAGE):
        with pytest.raises(BagError, match="file or message compression mode is not supported"):
            reindex(path)


def test_a_corrupt_message_of_a_message_compressed_bag_is_skipped(tmp_path, make_joint_states):
    msgs, _, stamps = make_joint_states(50)
    path = tmp_path / "rosbags"
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with writer:
        conn = writer.add_connection("/joint_states", JS, typestore=TYPESTORE)
        for m, t in zip(msgs, stamps):
            writer.write(conn, int(t), rosbags_cdr(m))
    (mcap_file,) = path.glob("*.mcap")
    raw = bytearray(mcap_file.read_bytes())
    frame = -1
    for _ in range(8):  # the zstd frame of message 7 (the chunks are not compressed)
        frame = raw.index(b"\x28\xb5\x2f\xfd", frame + 1)
    raw[frame + 4:frame + 12] = b"\xff" * 8
    mcap_file.write_bytes(bytes(raw))
    with BagReader(path) as bag:
        with pytest.raises(BagError, match="zstd decompression of the message failed"):
            list(bag.messages())
        got = [m for _, _, m in bag.messages(skip_errors=True)]
        assert got == msgs[:7] + msgs[8:] and bag.skipped_messages == 1


def write_with_mcap_library(path, msgs, stamps, **options):
    """A ros2-profile file written by mcap's Writer with rosbags' CDR serializer (what mcap_ros2 does)."""
    with open(path, "wb") as f:
        w = McapLibraryWriter(f, **options)
        w.start(profile="ros2", library="test")
        schema = w.register_schema(JS, "ros2msg", message_definition(JS).encode())
        channel = w.register_channel("/joint_states", "cdr", schema)
        for m, t in zip(msgs, stamps):
            w.add_message(channel, log_time=int(t), data=rosbags_cdr(m), publish_time=int(t))
        w.finish()


@pytest.mark.parametrize("options", [
    {"chunk_size": 3000, "compression": CompressionType.LZ4},
    {"use_chunking": False},
    {"use_chunking": False, "index_types": IndexType.NONE, "use_summary_offsets": False},
    # rosbag2's noRepeatedChannels / noRepeatedSchemas: channels and schemas only inside the chunks
    {"chunk_size": 3000, "repeat_channels": False, "repeat_schemas": False},
    {"chunk_size": 3000, "repeat_channels": False, "repeat_schemas": False, "index_types": IndexType.NONE},
])
def test_we_read_what_the_mcap_library_writes(tmp_path, make_joint_states, options):
    msgs, q, stamps = make_joint_states(150)
    path = tmp_path / "lib.mcap"
    write_with_mcap_library(path, msgs, stamps, **options)
    with BagReader(path) as bag:
        assert bag.recovered == []
        assert bag.topics == {"/joint_states": (JS, 150)}
        assert [m for _, _, m in bag.messages()] == msgs
        assert [t for _, t, _ in bag.messages(start_ns=int(stamps[40]), end_ns=int(stamps[50]))] == stamps[40:50].tolist()
    np.testing.assert_array_equal(read_joint_states(path)["q"], q)


def complete_chunk_messages(mcap_file, cut):
    """Messages of the chunks that lie wholly before byte ``cut`` (what a reader can recover)."""
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        ends = [(ci.chunk_start_offset + ci.chunk_length, ci.message_start_time, ci.message_end_time)
                for ci in reader.get_summary().chunk_indexes]
        times = [m.log_time for _, _, m in reader.iter_messages()]
    return sum(1 for t in times if any(end <= cut and lo <= t <= hi for end, lo, hi in ends))


def test_files_cut_at_random_offsets_give_every_complete_chunk(bag_dir, tmp_path, make_joint_states):
    msgs, _, _ = make_joint_states(600)
    with BagWriter(bag_dir, chunk_interval=None, chunk_size=3000) as bag:
        bag.add_topic("/joint_states", JS)
        for k, m in enumerate(msgs):
            bag.write("/joint_states", m, 1_000 + k)
    (mcap_file,) = bag_dir.glob("*.mcap")
    data = mcap_file.read_bytes()
    with open(mcap_file, "rb") as f:
        first_chunk_end = min(ci.chunk_start_offset + ci.chunk_length for ci in make_reader(f).get_summary().chunk_indexes)
    rng = np.random.default_rng(7)
    cuts = sorted({int(c) for c in rng.integers(30, len(data), 40)} | {first_chunk_end - 1, first_chunk_end})
    for cut in cuts:
        path = tmp_path / f"cut_{cut}.mcap"
        path.write_bytes(data[:cut])
        want = complete_chunk_messages(mcap_file, cut)
        if want == 0:
            with pytest.raises(BagError, match=rf"no complete chunk before byte {cut} of .*cut_{cut}\.mcap"):
                BagReader(path)
            continue
        with BagReader(path) as bag:
            got = [m for _, _, m in bag.messages()]
        assert got == msgs[:len(got)], cut  # a clean prefix
        assert len(got) >= want, cut  # every complete chunk (a cut in the summary loses nothing)
        assert len(got) == want or cut > first_chunk_end, cut


def test_a_corrupt_zstd_frame_is_a_bag_error_and_skip_errors_goes_on(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(300)
    with BagWriter(bag_dir, chunk_interval=None, chunk_size=4000) as bag:
        bag.add_topic("/joint_states", JS)
        for k, m in enumerate(msgs):
            bag.write("/joint_states", m, 1_000 + k)
    (mcap_file,) = bag_dir.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        indexes = make_reader(f).get_summary().chunk_indexes
    bad = indexes[2]
    frame = bad.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len("zstd") + 8  # the compressed records
    raw = bytearray(mcap_file.read_bytes())
    assert raw[frame:frame + 4] == b"\x28\xb5\x2f\xfd"  # zstd magic: the frame header follows
    raw[frame + 4:frame + 12] = b"\xff" * 8  # 8 bytes flipped in the frame header
    mcap_file.write_bytes(bytes(raw))
    with BagReader(bag_dir) as bag:
        with pytest.raises(BagError, match=rf"bag_0\.mcap: topic '/joint_states': offset {bad.chunk_start_offset}: "
                                           r"chunk: zstd decompression failed"):
            list(bag.messages())
        got = [t for _, t, _ in bag.messages(skip_errors=True)]
        lost = [1_000 + k for k in range(300) if bad.message_start_time <= 1_000 + k <= bad.message_end_time]
        assert got == [1_000 + k for k in range(300) if 1_000 + k not in lost]
        assert bag.skipped_messages == len(lost) and bag.skipped[0].offset == bad.chunk_start_offset
    assert len(read_joint_states(bag_dir, skip_errors=True)["q"]) == 300 - len(lost)


THING = """std_msgs/Header header
float64[] values
string label
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""


def test_types_that_are_not_installed_decode_from_the_embedded_schema(tmp_path):
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(THING, "velkin_test_msgs/msg/Thing"))
    Thing, Header, Time = (store.types[t] for t in ("velkin_test_msgs/msg/Thing", "std_msgs/msg/Header",
                                                     "builtin_interfaces/msg/Time"))
    path = tmp_path / "thing.mcap"
    with open(path, "wb") as f:
        w = McapLibraryWriter(f, chunk_size=500)
        w.start(profile="ros2", library="test")
        channel = w.register_channel("/things", "cdr", w.register_schema("velkin_test_msgs/msg/Thing", "ros2msg",
                                                                        THING.encode()))
        for k in range(10):
            msg = Thing(Header(Time(k, 5), "base"), np.arange(k, dtype=np.float64), f"thing {k}")
            w.add_message(channel, log_time=k, data=bytes(store.serialize_cdr(msg, "velkin_test_msgs/msg/Thing")),
                          publish_time=k)
        w.finish()
    with BagReader(path) as bag:
        got = list(bag.messages())
    assert len(got) == 10
    for k, (topic, t, msg) in enumerate(got):
        assert (topic, t, msg.header.stamp.sec, msg.header.frame_id, msg.label) == ("/things", k, k, "base", f"thing {k}")
        np.testing.assert_array_equal(msg.values, np.arange(k))
