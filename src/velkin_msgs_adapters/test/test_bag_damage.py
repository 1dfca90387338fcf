"""Damage inside a file: a damaged chunk or record costs that chunk or record only, and no length a
damaged file declares is trusted for an allocation (test_bag_fuzz runs seeded mutations of the same
kinds over every writer and compression mode)."""

import tracemalloc

import lz4.frame
import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapLibraryWriter
from sensor_msgs.msg import JointState

from velkin_msgs_adapters.bag_errors import BagError
from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.compression import decompress
from velkin_msgs_adapters.mcap_schema import message_definition

encode = encoder(JointState)
JS = "sensor_msgs/msg/JointState"


def write_bag(path, msgs, compression="zstd"):
    """A JointState bag of small chunks (log time 1000 + k); returns its storage file."""
    with BagWriter(path, compression=compression, chunk_interval=None, chunk_size=3000) as bag:
        bag.add_topic("/joint_states", JS)
        for k, m in enumerate(msgs):
            bag.write("/joint_states", m, 1_000 + k)
    (mcap_file,) = path.glob("*.mcap")
    return mcap_file


def bag_with_chunks(bag_dir, make_joint_states):
    """(storage file, its chunk_times, its bytes) of a bag of 300 JointStates."""
    mcap_file = write_bag(bag_dir, make_joint_states(300)[0])
    return mcap_file, chunk_times(mcap_file), bytearray(mcap_file.read_bytes())


def all_but(lost):
    return [1_000 + k for k in range(300) if 1_000 + k not in lost]


def chunk_times(mcap_file):
    """(start offset, end offset, set of log times) per chunk."""
    with open(mcap_file, "rb") as f:
        reader = make_reader(f)
        indexes = reader.get_summary().chunk_indexes
        times = [m.log_time for _, _, m in reader.iter_messages()]
    return [(ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length,
             {t for t in times if ci.message_start_time <= t <= ci.message_end_time}) for ci in indexes]


def message_record(raw, log_time):
    """The offset of the Message record logged at ``log_time`` in a file's bytes (chunks not compressed)."""
    stamp = int(log_time).to_bytes(8, "little")
    at = raw.index(stamp)
    while raw[at - 15] != 0x05 or raw[at + 8:at + 16] != stamp:  # opcode, length, channel, sequence; publish time
        at = raw.index(stamp, at + 1)
    return at - 15


def log_times(path, **kwargs):
    with BagReader(path) as bag:
        return [t for _, t, _ in bag.raw_messages(**kwargs)], bag.skipped


@pytest.mark.parametrize("entry_offset", [2**63 + 5, 2**64 - 31, 10**9])
def test_a_message_index_entry_pointing_outside_its_chunk(bag_dir, make_joint_states, entry_offset):
    msgs, q, _ = make_joint_states(200)
    mcap_file = write_bag(bag_dir, msgs, compression="none")
    with open(mcap_file, "rb") as f:
        (index_offset,) = make_reader(f).get_summary().chunk_indexes[2].message_index_offsets.values()
    raw = bytearray(mcap_file.read_bytes())
    raw[index_offset + 9 + 6 + 8:index_offset + 9 + 6 + 16] = entry_offset.to_bytes(8, "little")  # entry 0's offset
    mcap_file.write_bytes(bytes(raw))
    with BagReader(bag_dir) as bag:  # the chunk is walked instead
        assert [m for _, _, m in bag.messages()] == msgs
    np.testing.assert_array_equal(read_joint_states(bag_dir)["q"], q)


@pytest.mark.parametrize("change", ["insert", "delete"])
def test_bytes_inserted_or_deleted_in_a_chunk_cost_that_chunk_only(bag_dir, make_joint_states, change):
    mcap_file, chunks, raw = bag_with_chunks(bag_dir, make_joint_states)
    start, end, lost = chunks[3]
    middle = (start + end) // 2
    if change == "insert":
        raw[middle:middle] = b"\x00\x01\x02"
    else:
        del raw[middle:middle + 3]
    mcap_file.write_bytes(bytes(raw))
    with BagReader(mcap_file) as bag:
        (rec,) = bag.recovered  # every offset after the change moved: the summary is not used
        assert "bytes inserted or deleted" in rec.reason and start < rec.gaps[0][0] < chunks[4][0]
        assert rec.complete and rec.lost_bytes == rec.gaps[0][1] - rec.gaps[0][0] and "passed over" in str(rec)
        with pytest.raises(BagError, match=rf"offset {start}: "):
            list(bag.raw_messages())
    got, skipped = log_times(mcap_file, skip_errors=True)
    assert got == all_but(lost) and skipped[0].offset == start
    assert len(read_joint_states(mcap_file, skip_errors=True)["q"]) == 300 - len(lost)


def test_a_damaged_chunk_length_costs_that_chunk_only_without_a_summary(bag_dir, tmp_path, make_joint_states):
    mcap_file, chunks, raw = bag_with_chunks(bag_dir, make_joint_states)
    start, _, lost = chunks[2]
    cut = tmp_path / "killed.mcap"  # as a killed recording leaves it: no summary, so nothing indexes the chunks
    raw = raw[:chunks[-1][1]]
    raw[start + 1:start + 9] = (2**40).to_bytes(8, "little")  # its length
    cut.write_bytes(bytes(raw))
    got, skipped = log_times(cut, skip_errors=True)
    assert got == all_but(lost) and [s.offset for s in skipped] == [start]
    with BagReader(cut) as bag:
        (rec,) = bag.recovered
        (gap,) = rec.gaps
        assert not rec.complete and gap[:2] == (start, chunks[3][0]) and rec.lost_bytes == gap[1] - gap[0]


def test_a_damaged_message_outside_chunks_costs_that_message_only(tmp_path, make_joint_states):
    msgs, _, stamps = make_joint_states(60)
    path = tmp_path / "unchunked.mcap"
    write_with_mcap_library(path, msgs, stamps, use_chunking=False)
    raw = bytearray(path.read_bytes())
    at = message_record(raw, stamps[20])
    raw[at:at + 9] = b"\x00" * 9
    path.write_bytes(bytes(raw))
    got, skipped = log_times(path, skip_errors=True)
    assert got == [int(t) for k, t in enumerate(stamps) if k != 20]
    assert [s.offset for s in skipped] == [at]


def write_with_mcap_library(path, msgs, log_times, **options):
    with open(path, "wb") as f:
        w = McapLibraryWriter(f, **options)
        w.start(profile="ros2", library="test")
        channel = w.register_channel("/joint_states", "cdr", w.register_schema(JS, "ros2msg",
                                                                              message_definition(JS).encode()))
        for m, t in zip(msgs, log_times):
            w.add_message(channel, log_time=int(t), data=encode(m), publish_time=int(t))
        w.finish()


def test_a_message_record_damaged_where_no_crc_tells_is_counted_from_the_index(tmp_path, make_joint_states):
    msgs, _, stamps = make_joint_states(40)
    path = tmp_path / "no_crc.mcap"
    write_with_mcap_library(path, msgs, stamps, chunk_size=2000, compression=CompressionType.NONE, enable_crcs=False)
    raw = bytearray(path.read_bytes())
    at = message_record(raw, stamps[7])  # inside a chunk
    raw[at] = 0x85  # a private opcode: walking the chunk passes over the record
    path.write_bytes(bytes(raw))
    with BagReader(path) as bag:
        with pytest.raises(BagError, match="chunk: its records hold 1 fewer messages than its message index lists"):
            list(bag.messages())
        assert [m for _, _, m in bag.messages(skip_errors=True)] == msgs[:7] + msgs[8:]
        assert bag.skipped_messages == 1


def test_a_joint_state_logged_past_int64_nanoseconds_is_skipped(tmp_path, make_joint_states):
    msgs, q, stamps = make_joint_states(20)
    path = tmp_path / "late.mcap"
    log_times = [int(t) for t in stamps]
    log_times[5] = 2**63 + 5
    write_with_mcap_library(path, msgs, log_times)
    with pytest.raises(BagError, match=r"offset .*: log time 9223372036854775813 ns is beyond int64 nanoseconds"):
        read_joint_states(path)
    data = read_joint_states(path, skip_errors=True)
    assert data["skipped"] == 1 and data["log_ns"].tolist() == log_times[:5] + log_times[6:]
    np.testing.assert_array_equal(data["q"], np.delete(q, 5, axis=0))


def test_a_damaged_header_record_loses_nothing(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(100)
    mcap_file = write_bag(bag_dir, msgs)
    raw = bytearray(mcap_file.read_bytes())
    raw[9:17] = (2**62).to_bytes(8, "little")  # the Header record's length
    mcap_file.write_bytes(bytes(raw))
    with BagReader(bag_dir) as bag:
        assert bag.files[0].profile == ""
        with pytest.raises(BagError, match="offset 8: "):
            list(bag.messages())
        assert [m for _, _, m in bag.messages(skip_errors=True)] == msgs
        assert bag.skipped_messages == 0


@pytest.mark.parametrize("name, frame", [
    ("zstd", lambda data: zstandard.ZstdCompressor(write_content_size=False).compress(data)),
    ("lz4", lambda data: lz4.frame.compress(data, store_size=False)),
])
def test_a_declared_size_is_not_allocated_beyond_what_is_trusted(name, frame):
    data = bytes(range(256)) * 400
    for declared in (2**40, 2**62):  # a chunk header declaring far more than its frame holds
        tracemalloc.start()
        try:
            out = decompress(name, frame(data), declared, trusted=1 << 20)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert out == data and peak < 8 * len(data) + (4 << 20)
    assert decompress(name, frame(data), len(data), trusted=1 << 20) == data  # no content size in the frame
