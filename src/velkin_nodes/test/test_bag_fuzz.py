"""Fuzzed bags: every velkin entry point reads a damaged bag or refuses it with a VelkinError, and with
skip_errors loses only the chunks that the damage touched.

Seeded mutations (bit flips, zeroed ranges, truncation, huge length fields, inserted, deleted and
duplicated bytes; a damaged metadata.yaml) of small bags written by velkin (zstd, lz4 and no chunk
compression) and by rosbags (no compression, zstd chunks, rosbag2's whole-file and per-message zstd).
Each mutated copy goes through BagReader, read_joint_states, `velkin bag info`, `velkin analyze` and
`velkin bag reindex`. A case fails on any other exception, on running past a deadline (a hang), on an
allocation of more than ALLOCATION_LIMIT (traced in the cases that write huge length fields), and when,
with skip_errors, a message of a chunk that the mutation did not touch is missing. Messages of a
damaged chunk may be missing, or changed where no CRC covers them (rosbags writes none).
"""

import contextlib
import io
import json
import signal
import tracemalloc
from dataclasses import dataclass

import numpy as np
import pytest
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from velkin_core import load_robot
from velkin_core.errors import VelkinError
from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.joint_state import arrays_to_joint_state
from velkin_nodes.cli import build_parser

SEED = 19
CASES = 42  # mutated copies of each of the 7 source bags
SLOW_EVERY = 3  # `velkin analyze` (the slowest entry point) runs on every third case, so does
# read_joint_states without joint names, one case later
DEADLINE_S = 120.0  # per case, for hangs: generous on a loaded machine, not a measurement
ALLOCATION_LIMIT = 64 << 20  # bytes; a normal read of these 15-40 KB bags peaks near 1 MB
JS, WRENCH = "sensor_msgs/msg/JointState", "geometry_msgs/msg/WrenchStamped"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
UR5E = load_robot("ur5e")
KINDS = ("flip", "zero", "truncate", "huge", "insert", "delete", "duplicate")


def source_messages():
    """(topic, log time ns, CDR) of a UR5e moving for 0.8 s: JointStates at 100 Hz, a wrench every third."""
    encode_js, encode_wrench = encoder(JointState), encoder(WrenchStamped)
    out = []
    for k in range(80):
        t = 1_700_000_000_000_000_000 + k * 10_000_000
        phase = 0.01 * k + np.arange(6)
        out.append(("/joint_states", t, encode_js(arrays_to_joint_state(UR5E.joint_names, 0.5 * np.sin(phase),
                                                                       0.005 * np.cos(phase), None, stamp=t))))
        if k % 3 == 0:
            w = WrenchStamped()
            w.header.stamp.sec, w.header.stamp.nanosec = divmod(t + 1, 1_000_000_000)
            w.header.frame_id = UR5E.base
            w.wrench.force.x = float(k)
            out.append(("/wrench", t + 1, encode_wrench(w)))
    return out


def write_velkin(path, compression, messages):
    with BagWriter(path, compression=compression, chunk_interval=None, chunk_size=2000) as bag:
        bag.add_topic("/joint_states", JS)
        bag.add_topic("/wrench", WRENCH)
        for topic, t, data in messages:
            bag.write(topic, data, t)


def write_rosbags(path, mode, messages):
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.set_compression(mode, CompressionFormat.ZSTD)
    with writer:
        connections = {topic: writer.add_connection(topic, kind, typestore=TYPESTORE)
                       for topic, kind in (("/joint_states", JS), ("/wrench", WRENCH))}
        for k, (topic, t, data) in enumerate(messages):
            writer.write(connections[topic], t, data)
            if k % 12 == 11:
                writer.storage.close_chunk()  # rosbags' own chunk, closed before its 1 MiB: many chunks


WRITERS = {
    "velkin-zstd": lambda p, m: write_velkin(p, "zstd", m),
    "velkin-lz4": lambda p, m: write_velkin(p, "lz4", m),
    "velkin-none": lambda p, m: write_velkin(p, "none", m),
    "rosbags-none": lambda p, m: write_rosbags(p, CompressionMode.NONE, m),
    "rosbags-zstd-chunks": lambda p, m: write_rosbags(p, CompressionMode.STORAGE, m),
    "rosbags-zstd-file": lambda p, m: write_rosbags(p, CompressionMode.FILE, m),
    "rosbags-zstd-messages": lambda p, m: write_rosbags(p, CompressionMode.MESSAGE, m),
}


@dataclass
class Source:
    directory: object  # the bag as written
    storage: str  # its storage file's name
    metadata: bool  # whether readers need its metadata.yaml (rosbag2's file and message compression)
    data: bytes  # the storage file
    chunks: object  # [(start, end, {(log time, payload)})] per chunk, None when the file is compressed whole
    fields: list  # (offset, width) of the length fields of its records


def chunk_contents(storage, messages):
    """(start, end, {(log time, payload)}) of each chunk record of a storage file (times are unique)."""
    with open(storage, "rb") as f:
        indexes = make_reader(f).get_summary().chunk_indexes
    return [(ci.chunk_start_offset, ci.chunk_start_offset + ci.chunk_length,
             {(t, data) for _, t, data in messages if ci.message_start_time <= t <= ci.message_end_time})
            for ci in indexes]


def length_fields(data):
    """(offset, width) of the length fields of the records of an MCAP file, and of the records inside its
    uncompressed chunks: where a huge value is most telling."""
    fields, pos = [], 8
    while pos + 9 <= len(data):
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        fields.append((pos + 1, 8))
        if op == 0x06:  # chunk: uncompressed size, compression name, records
            name = int.from_bytes(data[pos + 37:pos + 41], "little")
            fields += [(pos + 25, 8), (pos + 37, 4), (pos + 41 + name, 8)]
            if name == 0:
                inner = pos + 49
                while inner + 9 <= pos + 9 + length:
                    fields.append((inner + 1, 8))
                    inner += 9 + int.from_bytes(data[inner + 1:inner + 9], "little")
        elif op == 0x07:  # message index: its entries
            fields.append((pos + 11, 4))
        pos += 9 + length
    return fields


@pytest.fixture(scope="module")
def sources(tmp_path_factory):
    messages = source_messages()
    out = {}
    for name, write in WRITERS.items():
        directory = tmp_path_factory.mktemp("sources") / name
        write(directory, messages)
        (storage,) = [p for p in directory.iterdir() if p.name != "metadata.yaml"]
        data = storage.read_bytes()
        compressed_whole = storage.name.endswith(".zstd")
        out[name] = Source(directory, storage.name, "messages" in name or compressed_whole, data,
                           None if compressed_whole else chunk_contents(storage, messages),
                           [] if compressed_whole else length_fields(data))
    return out


def mutate(data, fields, rng):
    """(mutated bytes, what was done, damaged byte range (a, b) of the original; a == b: bytes inserted at a)."""
    n, kind = len(data), KINDS[int(rng.integers(len(KINDS)))]
    out, o = bytearray(data), int(rng.integers(n))
    if kind == "flip":
        out[o] ^= 1 << int(rng.integers(8))
        return bytes(out), f"flip a bit at {o}", (o, o + 1)
    if kind == "zero":
        size = 4096 if rng.random() < 0.3 else int(rng.integers(1, 4096))
        out[o:o + size] = bytes(len(out[o:o + size]))
        return bytes(out), f"zero {size} bytes at {o}", (o, o + size)
    if kind == "truncate":
        return bytes(out[:o]), f"truncate at {o}", (o, n + 1)
    if kind == "huge":
        if fields and rng.random() < 0.8:
            o, width = fields[int(rng.integers(len(fields)))]
        else:
            width = 8 if rng.random() < 0.5 else 4
        value = (2**64 - 1, 2**63, 2**40, 2**32 - 1, int(rng.integers(2**32, 2**62)))[int(rng.integers(5))]
        out[o:o + width] = (value % 2 ** (8 * width)).to_bytes(width, "little")[:n - o]
        return bytes(out), f"write {value} as {width} bytes at {o}", (o, o + width)
    size = int(rng.integers(1, 65))
    if kind == "insert":
        out[o:o] = rng.bytes(size)
        return bytes(out), f"insert {size} random bytes at {o}", (o, o)
    if kind == "delete":
        del out[o:o + size]
        return bytes(out), f"delete {size} bytes at {o}", (o, o + size)
    size = int(rng.integers(1, 4097))
    out[o + size:o + size] = out[o:o + size]
    return bytes(out), f"duplicate {size} bytes at {o}", (o + size, o + size)


def intact(chunks, region):
    """The (log time, payload) of the messages in chunks that the damaged range does not touch."""
    a, b = region
    keep = set()
    for start, end, contents in chunks:
        touched = start < a < end if a == b else a < end and b > start
        if not touched:
            keep |= contents
    return keep


class Hang(Exception):
    pass


@contextlib.contextmanager
def deadline(seconds):
    def expired(*_):
        raise Hang(f"still running after {seconds} s")
    previous = signal.signal(signal.SIGALRM, expired)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


PARSER = build_parser()


def velkin(*argv):
    """(exit status, stdout) of `velkin ARGV` in this process, as velkin_nodes.cli.main runs it (2: a VelkinError)."""
    args = PARSER.parse_args(list(argv))
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            return args.run(args) or 0, out.getvalue()
        except VelkinError:
            return 2, out.getvalue()


def refused(call, *args, **kwargs):
    """call(...)'s result, or None when it raises a VelkinError (a BagError)."""
    try:
        return call(*args, **kwargs)
    except VelkinError:
        return None


def lost(want, path, skip_errors=True):
    """The log times of the messages of ``want`` that BagReader(path).raw_messages() does not read."""
    with BagReader(path) as bag:
        got = {(t, bytes(data)) for _, t, data in bag.raw_messages(skip_errors=skip_errors)}
    return sorted(t for t, _ in want - got)


def check(path, want, joint_states, case):
    """What is wrong with the entry points on the bag at ``path``: [] when all is well. ``want``: the
    (log time, payload) that must be read with skip_errors (None: anything may be lost); ``case``: its
    number (which of the slow checks run)."""
    problems = []
    bag = refused(BagReader, path)
    if bag is None and want:
        problems.append(f"BagReader refused a bag with {len(want)} intact messages")
    if bag is not None:
        with bag:
            for _ in bag.messages(skip_errors=True):
                pass
            refused(lambda: [m for m in bag.raw_messages()])
        missing = lost(want or set(), path)
        if missing:
            problems.append(f"raw_messages(skip_errors=True) lost {len(missing)} intact messages, the first at "
                            f"{missing[0]}")
    # the robot's joints, as velkin analyze reads them (without joint_names the first message's names are the
    # columns, and a damaged first message that still parses would leave out every intact one)
    data = refused(read_joint_states, path, joint_names=UR5E.joint_names, skip_errors=True)
    wanted = {t for t, _ in want or ()} & joint_states
    if data is not None and wanted - set(data["log_ns"].tolist()):
        problems.append(f"read_joint_states(skip_errors=True) lost {len(wanted - set(data['log_ns'].tolist()))} "
                        f"intact JointStates")
    if case % SLOW_EVERY == 1:
        refused(read_joint_states, path)
    velkin("bag", "info", str(path), "--json")
    analyze = case % SLOW_EVERY == 0
    code, out = velkin("analyze", str(path), "--robot", "ur5e", "--json", "--quiet") if analyze else (None, "")
    if code == 0:
        info = json.loads(out)
        read = info["samples"] + sum(info["dropped_samples"].values())
        if read < len(joint_states) and not (info["skipped"] or info["recovered"]):
            problems.append(f"velkin analyze read {read} of {len(joint_states)} JointStates and says nothing of the rest")
    code, out = velkin("bag", "reindex", str(path), "--quiet", "--json")
    if code == 0 and json.loads(out)["files"][0]["rewritten"]:
        with BagReader(path) as bag:
            if bag.recovered:
                problems.append(f"velkin bag reindex left a file without a usable summary: {bag.recovered}")
        missing = lost(want or set(), path, skip_errors=False)  # all it kept is read without skip_errors
        if missing:
            problems.append(f"velkin bag reindex lost {len(missing)} intact messages, the first at {missing[0]}")
    return problems


@pytest.mark.parametrize("name", list(WRITERS))
def test_fuzzed_bags_are_read_or_refused_and_lose_only_damaged_chunks(sources, tmp_path, name):
    source = sources[name]
    rng = np.random.default_rng([SEED, list(WRITERS).index(name)])
    joint_states = {t for topic, t, _ in source_messages() if topic == "/joint_states"}
    failures = []
    for case in range(CASES):
        bag = tmp_path / f"case_{case}"
        bag.mkdir()
        for f in source.directory.iterdir():
            (bag / f.name).write_bytes(f.read_bytes())
        target = bag / source.storage
        if source.metadata and rng.random() < 0.15:
            target = bag / "metadata.yaml"
            data, what, _ = mutate(target.read_bytes(), [], rng)
            what, want = f"metadata.yaml: {what}", None
        else:
            data, what, region = mutate(source.data, source.fields, rng)
            want = None if source.chunks is None or region[0] < 8 else intact(source.chunks, region)
        target.write_bytes(data)
        traced = what.startswith("write")
        if traced:
            tracemalloc.start()
        try:
            with deadline(DEADLINE_S):
                problems = check(bag if source.metadata else bag / source.storage, want, joint_states, case)
            if traced and tracemalloc.get_traced_memory()[1] > ALLOCATION_LIMIT:
                problems.append(f"allocated {tracemalloc.get_traced_memory()[1]} bytes")
        except Exception as e:  # anything but a VelkinError, or a hang
            problems = [f"{type(e).__name__}: {e}"]
        finally:
            if traced:
                tracemalloc.stop()
        failures += [f"case {case} ({what}): {p}" for p in problems]
    assert not failures, f"{len(failures)} problems in {CASES} mutated copies of the {name} bag:\n" + "\n".join(failures)
