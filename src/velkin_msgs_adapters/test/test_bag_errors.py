"""Bad bags and bad writer input: clear errors naming file, topic and offset, or counted skips."""

import os

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as McapLibraryWriter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from velkin_msgs_adapters.bag_errors import BagError
from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.mcap_schema import message_definition

encode = encoder(JointState)


def write_joint_bag(path, msgs, compression="zstd", chunk_size=4096, raw=None):
    """A JointState bag with small chunks; ``raw`` maps message index -> bytes written instead."""
    with BagWriter(path, compression=compression, chunk_interval=None, chunk_size=chunk_size) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for k, m in enumerate(msgs):
            bag.write("/joint_states", (raw or {}).get(k, m), 1_000 + k)
    (mcap_file,) = path.glob("*.mcap")
    return mcap_file


def chunk_indexes(mcap_file):
    with open(mcap_file, "rb") as f:
        return make_reader(f).get_summary().chunk_indexes


def messages_in_chunk(mcap_file, ci):
    with open(mcap_file, "rb") as f:
        return sum(1 for _, _, m in make_reader(f).iter_messages()
                   if ci.message_start_time <= m.log_time <= ci.message_end_time)


def test_truncated_recording_is_recovered_up_to_the_cut(bag_dir, tmp_path, make_joint_states):
    msgs, _, _ = make_joint_states(400)
    mcap_file = write_joint_bag(bag_dir, msgs)
    indexes = chunk_indexes(mcap_file)
    cut_chunk = indexes[5]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap_file.read_bytes()[:cut_chunk.chunk_start_offset + 100])
    kept = sum(messages_in_chunk(mcap_file, ci) for ci in indexes[:5])
    with BagReader(cut) as bag:
        (rec,) = bag.recovered
        assert rec.file == str(cut) and not rec.complete and rec.messages == kept
        assert rec.readable_bytes == cut_chunk.chunk_start_offset
        assert f"at offset {cut_chunk.chunk_start_offset}" in rec.stopped_by and "runs past the end" in rec.stopped_by
        assert f"recovered {kept} messages" in str(rec)
        assert bag.topics == {"/joint_states": ("sensor_msgs/msg/JointState", kept)}
        assert [m for _, _, m in bag.messages()] == msgs[:kept]
    data = read_joint_states(cut)
    assert len(data["t"]) == kept and data["recovered"][0].messages == kept


def test_a_file_cut_inside_its_header_is_an_error(bag_dir, tmp_path, make_joint_states):
    mcap_file = write_joint_bag(bag_dir, make_joint_states(5)[0])
    cut = tmp_path / "header.mcap"
    cut.write_bytes(mcap_file.read_bytes()[:14])
    with pytest.raises(BagError, match=r"header.mcap: offset 8: unreadable MCAP header: record header cut off"):
        BagReader(cut)


def test_garbage_bytes_are_not_an_mcap_file(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(np.random.default_rng(0).bytes(5000))
    with pytest.raises(BagError, match=r"junk.mcap: offset 0: not an MCAP file \(bad magic bytes\)") as err:
        BagReader(junk)
    assert err.value.file == str(junk) and err.value.offset == 0


def corrupt(mcap_file, offset, data):
    raw = bytearray(mcap_file.read_bytes())
    raw[offset:offset + len(data)] = data
    mcap_file.write_bytes(bytes(raw))


def test_a_chunk_whose_crc_fails(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(300)
    mcap_file = write_joint_bag(bag_dir, msgs, compression="none")
    bad = chunk_indexes(mcap_file)[2]
    corrupt(mcap_file, bad.chunk_start_offset + bad.chunk_length - 20, b"\xff")  # inside a message's doubles
    lost = messages_in_chunk(mcap_file, bad)
    with BagReader(bag_dir) as bag:
        with pytest.raises(BagError, match=rf"topic '/joint_states': offset {bad.chunk_start_offset}: chunk CRC mismatch"):
            list(bag.messages())
        got = [m for _, _, m in bag.messages(skip_errors=True)]
        assert bag.skipped_messages == lost and len(got) == len(msgs) - lost
        assert got == [m for k, m in enumerate(msgs) if not bad.message_start_time <= 1_000 + k <= bad.message_end_time]
        assert bag.skipped[0].offset == bad.chunk_start_offset and "CRC" in bag.skipped[0].reason
    data = read_joint_states(bag_dir, skip_errors=True)
    assert data["skipped"] == lost and len(data["q"]) == len(msgs) - lost
    with pytest.raises(BagError, match="chunk CRC mismatch"):
        read_joint_states(bag_dir)


def test_garbage_over_a_chunk_header_resumes_at_the_next_indexed_chunk(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(300)
    mcap_file = write_joint_bag(bag_dir, msgs)
    indexes = chunk_indexes(mcap_file)
    bad = indexes[3]
    corrupt(mcap_file, bad.chunk_start_offset, b"\x00" + b"\xff" * 8)
    with BagReader(bag_dir) as bag:
        with pytest.raises(BagError, match=rf"offset {bad.chunk_start_offset}: opcode 0x00"):
            list(bag.raw_messages())
        got = list(bag.raw_messages(skip_errors=True))
        assert len(got) == len(msgs) - messages_in_chunk(mcap_file, bad) == len(msgs) - bag.skipped_messages


def test_unknown_schema_encoding(tmp_path, make_joint_states):
    path = tmp_path / "mixed.mcap"
    msgs, _, _ = make_joint_states(10)
    with open(path, "wb") as f:  # written by the mcap library, not by us
        w = McapLibraryWriter(f)
        w.start(profile="ros2", library="test")
        proto = w.register_schema("x/msg/Thing", "protobuf", b"opaque")
        ros = w.register_schema("sensor_msgs/msg/JointState", "ros2msg",
                                message_definition("sensor_msgs/msg/JointState").encode())
        c_proto = w.register_channel("/thing", "cdr", proto)
        c_ros = w.register_channel("/joint_states", "cdr", ros)
        for k, m in enumerate(msgs):
            w.add_message(c_ros, log_time=2 * k, data=encode(m), publish_time=2 * k)
            w.add_message(c_proto, log_time=2 * k + 1, data=b"\x08\x01", publish_time=2 * k + 1)
        w.finish()
    with BagReader(path) as bag:
        assert bag.topics["/thing"] == ("x/msg/Thing", 10)
        with pytest.raises(BagError, match=r"mixed.mcap: topic '/thing': unknown schema encoding 'protobuf'"):
            list(bag.messages())
        assert [m for _, _, m in bag.messages(skip_errors=True)] == msgs
        assert bag.skipped_messages == 10 and bag.skipped[0].topic == "/thing"
        assert len(list(bag.raw_messages())) == 20
        assert [m for _, _, m in bag.messages("/joint_states")] == msgs


def test_a_message_whose_cdr_does_not_parse(bag_dir, make_joint_states):
    msgs, q, _ = make_joint_states(50)
    write_joint_bag(bag_dir, msgs, raw={20: b"\x00\x01\x00\x00\x05"})
    with BagReader(bag_dir) as bag:
        with pytest.raises(BagError, match=r"topic '/joint_states': offset \d+ \(chunk; message record at byte \d+ "
                                           r"of its uncompressed data\): CDR does not parse"):
            list(bag.messages())
        got = [m for _, _, m in bag.messages(skip_errors=True)]
        assert got == msgs[:20] + msgs[21:] and bag.skipped_messages == 1
    with pytest.raises(BagError, match="topic '/joint_states': offset .*CDR does not parse"):
        read_joint_states(bag_dir)
    data = read_joint_states(bag_dir, skip_errors=True)
    assert data["skipped"] == 1
    np.testing.assert_array_equal(data["q"], np.delete(q, 20, axis=0))


@pytest.mark.parametrize("bad, pattern", [
    (JointState(name=["a", "b"], position=[1.0]), "position has 1 values for 2 names"),
    (JointState(name=["a", "b"], position=[1.0, 2.0], velocity=[1.0]), "velocity has 1 values for 2 names"),
    (JointState(name=["a", "b"], position=[1.0, float("nan")]), "position of joint 'b' is nan"),
])
def test_joint_states_with_mismatched_lengths_or_nan(bag_dir, bad, pattern):
    good = [JointState(name=["a", "b"], position=[float(k), 0.0]) for k in range(30)]
    write_joint_bag(bag_dir, good, raw={7: encode(bad)})
    with pytest.raises(BagError, match=rf"bag_0.mcap: topic '/joint_states': offset .*: JointState: {pattern}"):
        read_joint_states(bag_dir)
    data = read_joint_states(bag_dir, skip_errors=True)
    assert data["skipped"] == 1
    np.testing.assert_array_equal(data["q"][:, 0], [k for k in range(30) if k != 7])


def test_bad_writer_input_raises_and_loses_nothing_already_written(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(20)
    bag = BagWriter(bag_dir)
    bag.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    for k, m in enumerate(msgs[:10]):
        bag.write("/joint_states", m, k)
    with pytest.raises(BagError, match=r"topic '/nope': topic not added \(known: \['/joint_states'\]\)"):
        bag.write("/nope", msgs[0], 10)
    with pytest.raises(BagError, match="expected a sensor_msgs/msg/JointState message or CDR bytes, got String"):
        bag.write("/joint_states", String(), 10)
    with pytest.raises(BagError, match=r"log time must be integer nanoseconds in \[0, 2\^64\), got -1"):
        bag.write("/joint_states", msgs[0], -1)
    with pytest.raises(BagError, match="log time must be integer"):
        bag.write("/joint_states", msgs[0], 1.5)
    overflow = JointState()
    overflow.header.stamp.sec = 2**40
    with pytest.raises(BagError, match="cannot serialize the sensor_msgs/msg/JointState"):
        bag.write("/joint_states", overflow, 10)
    with pytest.raises(BagError, match="absolute ROS name"):
        bag.add_topic("joint_states", "sensor_msgs/msg/JointState")
    with pytest.raises(BagError, match="already added with type sensor_msgs/msg/JointState, not std_msgs/msg/String"):
        bag.add_topic("/joint_states", "std_msgs/msg/String")
    with pytest.raises(BagError, match="not installed"):
        bag.add_topic("/thing", "nonexistent_msgs/msg/Thing")
    for k, m in enumerate(msgs[10:], start=10):
        bag.write("/joint_states", m, k)
    bag.close()
    with pytest.raises(BagError, match="closed"):
        bag.write("/joint_states", msgs[0], 99)
    with BagReader(bag_dir) as reader:
        assert [m for _, _, m in reader.messages()] == msgs


@pytest.mark.parametrize("kwargs, pattern", [
    ({"compression": "gzip"}, "compression: expected 'zstd', 'lz4' or 'none', got 'gzip'"),
    ({"chunk_interval": 0}, "chunk_interval must be a positive number"),
    ({"max_bag_size": -5}, "max_bag_size must be a positive number"),
])
def test_bad_writer_options(bag_dir, kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        BagWriter(bag_dir, **kwargs)


def test_existing_output_is_not_overwritten(bag_dir, make_joint_states):
    write_joint_bag(bag_dir, make_joint_states(3)[0])
    with pytest.raises(BagError, match="output already exists"):
        BagWriter(bag_dir)


def test_bad_bag_directories(bag_dir, tmp_path, make_joint_states):
    with pytest.raises(BagError, match="no such bag directory or file"):
        BagReader(tmp_path / "missing")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagError, match="neither metadata.yaml nor any .mcap file"):
        BagReader(empty)
    mcap_file = write_joint_bag(bag_dir, make_joint_states(3)[0])
    meta = bag_dir / "metadata.yaml"
    text = meta.read_text()
    meta.write_text(text.replace("storage_identifier: mcap", "storage_identifier: sqlite3"))
    with pytest.raises(BagError, match=r"metadata.yaml: storage_identifier is 'sqlite3'; only 'mcap' bags"):
        BagReader(bag_dir)
    meta.write_bytes(text.encode()[:40] + b"\xff\xfe" + text.encode()[40:])
    with pytest.raises(BagError, match=r"metadata.yaml: not valid YAML: UnicodeDecodeError"):
        BagReader(bag_dir)
    meta.write_text(text.replace("relative_file_paths:\n  - bag_0.mcap", "relative_file_paths: 5"))
    with pytest.raises(BagError, match=r"metadata.yaml: relative_file_paths is 5, expected a list of file names"):
        BagReader(bag_dir)
    meta.write_text(text)
    os.remove(mcap_file)
    with pytest.raises(BagError, match="listed storage file 'bag_0.mcap' does not exist"):
        BagReader(bag_dir)


def test_a_recording_directory_without_metadata_is_read_from_its_files(bag_dir, tmp_path, make_joint_states):
    msgs, _, _ = make_joint_states(30)
    write_joint_bag(bag_dir, msgs)
    os.remove(bag_dir / "metadata.yaml")
    with BagReader(bag_dir) as bag:
        assert [m for _, _, m in bag.messages()] == msgs and bag.recovered == []
        with pytest.raises(BagError, match=r"no topic\(s\) \['/x'\] in the bag; it has \['/joint_states'\]"):
            list(bag.messages("/x"))


def test_a_wrong_message_index_falls_back_to_walking_the_chunk(bag_dir, make_joint_states):
    msgs, q, _ = make_joint_states(200)
    mcap_file = write_joint_bag(bag_dir, msgs, compression="none")
    ci = chunk_indexes(mcap_file)[1]
    (index_offset,) = ci.message_index_offsets.values()
    corrupt(mcap_file, index_offset + 9 + 6 + 16 + 8, (3).to_bytes(8, "little"))  # entry 1 -> a bogus offset
    with BagReader(bag_dir) as bag:
        assert [m for _, _, m in bag.messages()] == msgs
    np.testing.assert_array_equal(read_joint_states(bag_dir)["q"], q)


@pytest.mark.parametrize("chunked", [True, False])
def test_files_without_message_indexes_or_chunks_from_another_writer(tmp_path, make_joint_states, chunked):
    from mcap.writer import IndexType

    msgs, q, stamps = make_joint_states(120)
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = McapLibraryWriter(f, chunk_size=2000, use_chunking=chunked, index_types=IndexType.NONE)
        w.start(profile="ros2", library="test")
        schema = w.register_schema("sensor_msgs/msg/JointState", "ros2msg",
                                   message_definition("sensor_msgs/msg/JointState").encode())
        channel = w.register_channel("/joint_states", "cdr", schema)
        for m, t in zip(msgs, stamps):
            w.add_message(channel, log_time=int(t), data=encode(m), publish_time=int(t))
        w.finish()
    no_footer = tmp_path / "no_footer.mcap"  # a scan must find the channel records, wherever they are
    no_footer.write_bytes(path.read_bytes()[:-40])
    for source in (path, no_footer):
        with BagReader(source) as bag:
            assert bag.topics == {"/joint_states": ("sensor_msgs/msg/JointState", 120)}
            assert [m for _, _, m in bag.messages(start_ns=int(stamps[10]), end_ns=int(stamps[20]))] == msgs[10:20]
        np.testing.assert_array_equal(read_joint_states(source)["q"], q)
    with BagReader(no_footer) as bag:
        assert bag.recovered[0].complete  # its Data End record is intact


def test_choosing_the_joint_state_topic(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(5)
    with BagWriter(bag_dir) as bag:
        for topic in ("/left/joint_states", "/right/joint_states"):
            bag.add_topic(topic, "sensor_msgs/msg/JointState")
            for k, m in enumerate(msgs):
                bag.write(topic, m, k)
        bag.add_topic("/wrench", "geometry_msgs/msg/WrenchStamped")
    with pytest.raises(BagError, match=r"several sensor_msgs/msg/JointState topics \['/left/joint_states', "
                                       r"'/right/joint_states'\]; choose one"):
        read_joint_states(bag_dir)
    assert len(read_joint_states(bag_dir, "/right/joint_states")["q"]) == 5
    with pytest.raises(BagError, match="topic '/wrench': type is geometry_msgs/msg/WrenchStamped, not sensor_msgs"):
        read_joint_states(bag_dir, "/wrench")
    with pytest.raises(BagError, match=r"no topic '/joint_states'; the bag has \["):
        read_joint_states(bag_dir, "/joint_states")


def test_a_bag_without_joint_states_lists_what_it_has(bag_dir):
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/wrench", "geometry_msgs/msg/WrenchStamped")
    with pytest.raises(BagError, match=r"no sensor_msgs/msg/JointState topic; the bag has "
                                       r"\{'/wrench': 'geometry_msgs/msg/WrenchStamped'\}"):
        read_joint_states(bag_dir)
