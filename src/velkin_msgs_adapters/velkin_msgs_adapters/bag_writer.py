"""BagWriter: rosbag2-compatible (Jazzy) MCAP bag directories, crash-safe and optionally split.

A bag is a directory ``<name>/`` holding ``<name>_0.mcap`` (then ``_1``, ... when split) and, after
a clean close, ``metadata.yaml``. Each file is written by the ``mcap`` library's Writer (profile
``ros2``, chunked, zstd/lz4/no compression); velkin adds what rosbag2 records: the CDR payloads,
the ``ros2msg`` schema text, each channel's offered QoS and type hash, and at close the per-file
``rosbag2`` Metadata record (``serialized_metadata``: the file's own bag information, the mapping
that ``ros2 bag info`` reads from a bare ``.mcap``; ``ROS_DISTRO``), as rosbag2_storage_mcap does.

The open chunk is written (Writer.flush) when it exceeds ``chunk_size`` bytes or when its first
message is ``chunk_interval`` seconds old (a background thread sees to the latter while no
messages arrive), so a recorder killed with SIGKILL loses at most the last ``chunk_interval``
seconds; BagReader recovers the rest and ``velkin bag reindex`` makes such a file whole again.
With ``fsync=True`` every flush also waits for the disk (os.fsync), so a power loss loses no more.
"""

import os
import threading
import time

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from velkin_core.errors import VelkinError

from . import bag_metadata
from .bag_errors import BagError
from .cdr_encode import encoder
from .cdr_types import CdrError
from .compression import check_name
from .mcap_schema import (
    MESSAGE_ENCODING,
    SCHEMA_ENCODING,
    full_type_name,
    message_class,
    message_definition,
    qos_profiles,
    qos_yaml,
    type_hash,
)

PROFILE = "ros2"
LIBRARY = "velkin_msgs_adapters (mcap Writer)"
_RAW = (bytes, bytearray, memoryview)
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}
_MESSAGE_RECORD = 9 + 22  # opcode, length; channel_id, sequence, log_time, publish_time


class _Topic:
    def __init__(self, record, cls, schema_name, metadata):
        self.record, self.cls, self.schema_name, self.metadata = record, cls, schema_name, metadata
        self.encode = encoder(cls)
        self.channel_id = None  # of the current file
        self.sequence = 0


class StorageFile:
    """One .mcap file written by mcap's Writer as rosbag2 lays it out, and the counts rosbag2's
    records need. Not thread-safe (BagWriter serialises access)."""

    def __init__(self, path, compression, chunk_size, fsync):
        self.path = path
        self._stream = open(path, "xb")
        self._writer = McapWriter(self._stream, chunk_size=chunk_size, compression=_COMPRESSION[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._fsync = fsync
        self.schema_ids = {}  # type name -> schema id
        self.count, self.start, self.end, self.first_log_time = 0, 0, 0, None
        self.channel_counts = {}
        self.pending_since = None  # time.monotonic() of the oldest message not yet written out
        self._pending_bytes = 0
        self.flush()

    @property
    def size(self):
        """Bytes written so far plus (about) those of the open chunk."""
        return self._stream.tell() + self._pending_bytes

    def add_schema(self, type_name, definition, encoding=SCHEMA_ENCODING):
        self.schema_ids[type_name] = self._writer.register_schema(type_name, encoding, definition)

    def add_channel(self, topic, type_name, metadata, message_encoding=MESSAGE_ENCODING):
        """The channel id of a new topic of an added schema's type."""
        return self._writer.register_channel(topic, message_encoding, self.schema_ids[type_name], metadata)

    def add_message(self, channel_id, sequence, t_ns, data, publish_ns=None):
        """A message logged at ``t_ns`` (published then too unless ``publish_ns`` says otherwise)."""
        written = self._stream.tell()
        self._writer.add_message(channel_id, t_ns, data, t_ns if publish_ns is None else publish_ns, sequence)
        if self._stream.tell() != written:  # the Writer closed the chunk (past chunk_size)
            self.pending_since, self._pending_bytes = None, 0
            if self._fsync:
                self._stream.flush()
                os.fsync(self._stream.fileno())
        else:
            if self.pending_since is None:
                self.pending_since = time.monotonic()
            self._pending_bytes += _MESSAGE_RECORD + len(data)
        if self.first_log_time is None:
            self.first_log_time = self.start = self.end = t_ns
        self.start, self.end = min(self.start, t_ns), max(self.end, t_ns)
        self.count += 1
        self.channel_counts[channel_id] = self.channel_counts.get(channel_id, 0) + 1

    def flush(self):
        """Write the open chunk with its message indexes and hand the bytes to the OS (and the
        disk, with fsync)."""
        self._writer.flush()
        if self._fsync:
            os.fsync(self._stream.fileno())
        self.pending_since, self._pending_bytes = None, 0

    def close(self, serialized_metadata):
        """Flush, add the ``rosbag2`` Metadata record, then the summary and footer (Writer.finish)."""
        try:
            self._writer.flush()
            self._writer.add_metadata("rosbag2", {"serialized_metadata": serialized_metadata,
                                                  "ROS_DISTRO": bag_metadata.ROS_DISTRO})
            self._writer.finish()
            self._stream.flush()
            if self._fsync:
                os.fsync(self._stream.fileno())
        finally:
            self._stream.close()


def _positive(value, what, kind=float):
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 or value != value:
        raise BagError(f"{what} must be a positive number or None, got {value!r}")
    return kind(value)


class BagWriter:
    """Write a rosbag2 MCAP bag directory; use as a context manager or call close().

    ``compression``: 'zstd', 'lz4' or 'none' (MCAP chunk compression). ``chunk_interval``: the
    longest time (s) a message waits in memory (None: only ``chunk_size`` flushes, for offline
    conversions). ``max_bag_size`` (bytes) and ``max_bag_duration`` (s of log time) start a new
    file when reached. ``fsync``: also os.fsync each written chunk. Thread-safe.
    """

    def __init__(self, path, compression="zstd", chunk_interval=1.0, max_bag_size=None, max_bag_duration=None,
                 chunk_size=1 << 20, fsync=False):
        self.path = os.fspath(path)
        self._compression = check_name(compression)
        self._interval = _positive(chunk_interval, "chunk_interval")
        self._max_size = _positive(max_bag_size, "max_bag_size", int)
        duration = _positive(max_bag_duration, "max_bag_duration")
        self._max_duration_ns = None if duration is None else int(duration * 1e9)
        self._chunk_size = _positive(chunk_size, "chunk_size", int)
        self._fsync = bool(fsync)
        if os.path.exists(self.path) and (not os.path.isdir(self.path) or os.listdir(self.path)):
            raise BagError("output already exists (choose a new bag directory)", file=self.path)
        os.makedirs(self.path, exist_ok=True)
        self._name = os.path.basename(os.path.normpath(self.path))
        self._topics = {}
        self._schemas = {}  # type name -> ros2msg definition
        self._files = []  # FileRecord per file written
        self._file = None
        self._lock = threading.Lock()
        self._closed = False
        self._error = None  # an exception of the flush thread, raised by the next call
        self._open_file()
        self._stop = threading.Event()
        self._flusher = None
        if self._interval is not None:
            self._flusher = threading.Thread(target=self._flush_loop, name="velkin-bag-flush", daemon=True)
            self._flusher.start()

    # --- files ------------------------------------------------------------------------------

    def _open_file(self):
        rel = f"{self._name}_{len(self._files)}.mcap"
        self._file = StorageFile(os.path.join(self.path, rel), self._compression, self._chunk_size, self._fsync)
        self._files.append(bag_metadata.FileRecord(rel))
        for type_name, definition in self._schemas.items():
            self._file.add_schema(type_name, definition)
        for topic in self._topics.values():
            topic.channel_id = self._file.add_channel(topic.record.name, topic.schema_name, topic.metadata)

    def _close_file(self):
        """Close the current file with its own rosbag2 metadata record (its topics and counts)."""
        f = self._file
        record = self._files[-1]
        record.start_ns, record.end_ns, record.count = f.start, f.end, f.count
        topics = [bag_metadata.TopicRecord(name, t.record.type, t.record.qos, t.record.type_hash,
                                           f.channel_counts.get(t.channel_id, 0))
                  for name, t in self._topics.items()]
        f.close(bag_metadata.serialized_metadata(bag_metadata.bag_information(topics, [record])))

    def _split_if_due(self, t_ns):
        f = self._file
        if not f.count:
            return
        too_big = self._max_size is not None and f.size >= self._max_size
        too_long = self._max_duration_ns is not None and t_ns - f.first_log_time >= self._max_duration_ns
        if too_big or too_long:
            self._close_file()
            self._open_file()

    def _flush_loop(self):
        period = self._interval / 10
        while not self._stop.wait(period):
            with self._lock:
                f = self._file
                if self._closed or f.pending_since is None or time.monotonic() - f.pending_since < self._interval - period:
                    continue
                try:
                    f.flush()
                except Exception as e:  # reported to the caller by the next write/close
                    self._error = e
                    return

    def _check_usable(self):
        if self._error is not None:
            raise BagError(f"writing a chunk failed: {self._error}", file=self._file.path) from self._error
        if self._closed:
            raise BagError("bag writer is closed", file=self.path)

    # --- public API -----------------------------------------------------------------------------

    def add_topic(self, name, type_name, qos=None):
        """Declare a topic before writing to it.

        ``type_name``: 'pkg/msg/Type'. ``qos``: the offered QoS recorded for playback — an rclpy
        QoSProfile, a list of them (one per publisher), or None for reliable/volatile/keep_last 10.
        Adding a topic again with the same type does nothing; with another type it raises.
        """
        if not isinstance(name, str) or not name.startswith("/") or any(c.isspace() for c in name):
            raise BagError(f"topic name must be an absolute ROS name like '/joint_states', got {name!r}")
        try:
            type_name = full_type_name(type_name)
            cls = message_class(type_name)
            definition = message_definition(type_name).encode("utf-8")
            profiles = qos_profiles(qos)
            metadata = {"offered_qos_profiles": qos_yaml(profiles), "topic_type_hash": type_hash(type_name)}
        except VelkinError as e:
            raise BagError(str(e), file=self.path, topic=name) from None
        with self._lock:
            self._check_usable()
            if name in self._topics:
                if self._topics[name].record.type != type_name:
                    raise BagError(f"already added with type {self._topics[name].record.type}, not {type_name}",
                                   file=self.path, topic=name)
                return
            if len(self._topics) >= 65535:
                raise BagError("an MCAP file holds at most 65535 channels", file=self.path, topic=name)
            if type_name not in self._schemas:
                self._schemas[type_name] = definition
                self._file.add_schema(type_name, definition)
            record = bag_metadata.TopicRecord(name, type_name, profiles, metadata["topic_type_hash"])
            topic = _Topic(record, cls, type_name, metadata)
            topic.channel_id = self._file.add_channel(name, type_name, topic.metadata)
            self._topics[name] = topic

    def write(self, topic, msg, t_ns):
        """Record ``msg`` at log time ``t_ns`` (int ns): a message of the topic's type, or CDR bytes
        stored as given (a raw subscription's payload; not serialize_message output, whose trailing
        padding strict readers such as rosbags reject)."""
        entry = self._topics.get(topic)
        if entry is None:
            raise BagError(f"topic not added (known: {sorted(self._topics)})", file=self.path, topic=topic)
        if isinstance(msg, _RAW):
            data = msg
        elif type(msg) is entry.cls:
            try:
                data = entry.encode(msg)
            except (CdrError, TypeError, ValueError, AssertionError, OverflowError, RuntimeError) as e:
                raise BagError(f"cannot serialize the {entry.record.type}: {e}", file=self.path, topic=topic) from None
        else:
            raise BagError(f"expected a {entry.record.type} message or CDR bytes, got {type(msg).__name__}",
                           file=self.path, topic=topic)
        if isinstance(t_ns, bool) or not isinstance(t_ns, int) or not 0 <= t_ns < 2**64:
            raise BagError(f"log time must be integer nanoseconds in [0, 2^64), got {t_ns!r}", file=self.path, topic=topic)
        with self._lock:
            self._check_usable()
            self._split_if_due(t_ns)
            f = self._file
            f.add_message(entry.channel_id, entry.sequence, t_ns, data)
            entry.sequence = (entry.sequence + 1) & 0xFFFFFFFF
            entry.record.count += 1
            if self._interval is not None and f.pending_since is not None \
                    and time.monotonic() - f.pending_since >= self._interval:
                f.flush()

    def close(self):
        """Flush, write each file's summary and then metadata.yaml. Safe to call twice."""
        if self._flusher is not None:
            self._stop.set()
            self._flusher.join()
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._close_file()
            topics = [t.record for t in self._topics.values()]
            bag_metadata.write(self.path, bag_metadata.bag_information(topics, self._files))
        if self._error is not None:
            raise BagError(f"writing a chunk failed: {self._error}", file=self.path) from self._error

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
