"""BagReader: rosbag2 MCAP bags (a bag directory or a single .mcap, from any writer).

Lists topics, types, counts and the time range; iterates raw or decoded messages filtered by topic
and log time, streaming chunk by chunk. Files without a usable summary (a killed recording) are
recovered by scanning and described in ``recovered``. With ``skip_errors=True`` unreadable chunks
and messages are passed over and listed in ``skipped``; otherwise they raise BagError naming the
file, topic and offset.

``read_joint_states``/``iter_joint_state_chunks`` decode a sensor_msgs/JointState topic straight
into numpy arrays (joint_state_fast), for analyses of long recordings.
"""

import os
from typing import NamedTuple

import numpy as np
from velkin_core.errors import VelkinError

from . import bag_metadata
from .bag_errors import BagError
from .cdr_decode import decoder
from .cdr_types import CdrError
from .embedded_types import schema_decoder
from .joint_state_fast import decode_joint_states
from .compression import decompress_message
from .mcap_chunks import Block
from .mcap_file_reader import McapFile
from .mcap_losses import Skipped
from .mcap_schema import MESSAGE_ENCODING, message_class
from .time import NS_PER_S

JOINT_STATE = "sensor_msgs/msg/JointState"
_INT64_MAX = np.iinfo(np.int64).max
_SCHEMA_ENCODINGS = ("ros2msg", "ros2idl")


class TopicInfo(NamedTuple):
    """A topic's message type ('pkg/msg/Type') and message count."""

    type: str
    count: int


def _where(block, k):
    """Offset of message k of a block: the file offset, or the chunk's and the record's in it."""
    if block.in_chunk:
        return f"{block.origin} (chunk; message record at byte {block.records[k]} of its uncompressed data)"
    return block.origin


class BagReader:
    """Open a bag: ``topics`` (name -> TopicInfo(type, count)), ``start_ns``/``end_ns`` (log times,
    None for an empty bag), ``message_count``, ``recovered`` (Recovery per scanned file), and
    ``skipped`` (Skipped entries of the latest iteration with skip_errors)."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self._files = []
        try:
            files, mode = self._storage_files()
            self._compressed_messages = mode == "message"  # rosbag2's per-message zstd
            for f in files:
                self._files.append(McapFile(f))
        except BaseException:
            self.close()
            raise
        self.recovered = [f.recovery for f in self._files if f.recovery is not None]
        self.skipped = []
        self.topics = {}
        for f in self._files:
            for channel_id, channel in f.channels.items():
                schema = f.schemas.get(channel.schema_id)
                type_name = schema.name if schema is not None else ""
                count = f.statistics.channel_message_counts.get(channel_id, 0)
                known = self.topics.get(channel.topic)
                self.topics[channel.topic] = TopicInfo(known.type if known else type_name, count + (known.count if known else 0))
        with_messages = [f.statistics for f in self._files if f.statistics.message_count]
        self.start_ns = min((s.start for s in with_messages), default=None)
        self.end_ns = max((s.end for s in with_messages), default=None)
        self.message_count = sum(s.message_count for s in with_messages)
        empty = [r for r in self.recovered if not r.complete and not r.messages]
        if not self.message_count and empty:
            self.close()
            raise BagError(f"no complete chunk before byte {empty[0].file_bytes} of {empty[0].file} "
                           f"(nothing is recoverable; the scan stopped: {empty[0].stopped_by})", file=self.path)
        self._decoders = {}

    def _storage_files(self):
        """(storage files, compression mode of metadata.yaml: '', 'file' or 'message')."""
        if os.path.isdir(self.path) and os.path.isfile(os.path.join(self.path, bag_metadata.FILE_NAME)):
            return bag_metadata.storage_files(self.path)
        # a file, or a recording that was not closed (no metadata.yaml)
        return bag_metadata.mcap_files(self.path), ""

    @property
    def files(self):
        """The open storage files (McapFile: path, size, profile, library, schemas, channels,
        statistics, recovery), in order."""
        return list(self._files)

    def close(self):
        for f in self._files:
            f.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @property
    def skipped_messages(self):
        """Messages known to be passed over by the latest iteration (unknown counts not included)."""
        return sum(s.messages or 0 for s in self.skipped)

    # --- iteration -------------------------------------------------------------------------------

    def _blocks(self, topics, start_ns, end_ns, skip_errors):
        """(file, Block) for the selected topics, clearing ``skipped`` first."""
        if isinstance(topics, str):
            topics = [topics]
        if topics is not None:
            unknown = sorted(set(topics) - set(self.topics))
            if unknown:
                raise BagError(f"no topic(s) {unknown} in the bag; it has {sorted(self.topics)}", file=self.path)
            topics = set(topics)
        self.skipped = []
        for f in self._files:
            ids = None if topics is None else {c for c, ch in f.channels.items() if ch.topic in topics}
            if ids is not None and not ids:
                continue
            for block in f.blocks(ids, start_ns, end_ns, skip_errors, self.skipped.append):
                yield f, (self._decompressed(f, block, skip_errors) if self._compressed_messages else block)

    def _decompressed(self, f, block, skip_errors):
        """The block with each payload zstd-decompressed (rosbag2's per-message compression)."""
        buf, messages = bytearray(), []
        for k, (channel, log_time, s, e) in enumerate(block.entries()):
            try:
                payload = decompress_message(block.buf[s:e])
            except ValueError as err:
                error = BagError(str(err), file=f.path, offset=_where(block, k))
                if not skip_errors:
                    raise error from None
                self.skipped.append(Skipped(f.path, error.offset, None, 1, error.what))
                continue
            messages.append((channel, log_time, len(buf), len(buf) + len(payload), int(block.records[k])))
            buf += payload
        return Block.of(bytes(buf), block.origin, block.in_chunk, messages)

    def _channel(self, f, block, k, channel_id, skip_errors):
        """The Channel ``channel_id`` of message k, or None after recording a skip."""
        channel = f.channels.get(channel_id)
        if channel is None:
            error = BagError(f"message on channel id {channel_id}, which has no Channel record",
                             file=f.path, offset=_where(block, k))
            if not skip_errors:
                raise error
            self.skipped.append(Skipped(f.path, error.offset, None, 1, error.what))
        return channel

    def raw_messages(self, topics=None, start_ns=None, end_ns=None, skip_errors=False):
        """Yield (topic, log time ns, CDR bytes) in file order; start_ns <= log time < end_ns."""
        for f, block in self._blocks(topics, start_ns, end_ns, skip_errors):
            buf = block.buf
            for k, (channel_id, log_time, s, e) in enumerate(block.entries()):
                channel = self._channel(f, block, k, channel_id, skip_errors)
                if channel is not None:
                    yield channel.topic, log_time, buf[s:e]

    def _decoder(self, f, channel):
        """decode function of a channel's messages, or the BagError explaining why there is none."""
        key = (f.path, channel.id)
        if key not in self._decoders:
            schema = f.schemas.get(channel.schema_id)
            if channel.message_encoding != MESSAGE_ENCODING:
                result = f"message encoding {channel.message_encoding!r} is not {MESSAGE_ENCODING!r}"
            elif schema is None:
                result = f"no schema (id {channel.schema_id}) for the channel"
            elif schema.encoding not in _SCHEMA_ENCODINGS:
                result = f"unknown schema encoding {schema.encoding!r} (expected one of {list(_SCHEMA_ENCODINGS)})"
            else:
                try:
                    result = decoder(message_class(schema.name))
                except VelkinError as e:
                    result = str(e)
                    if schema.encoding == "ros2msg":  # not installed: decode from the embedded text
                        try:
                            result = schema_decoder(schema.name, schema.data.decode("utf-8", "replace"))
                        except VelkinError as e2:
                            result = f"{e}, and {e2}"
            self._decoders[key] = result if callable(result) else BagError(result, file=f.path, topic=channel.topic)
        return self._decoders[key]

    def messages(self, topics=None, start_ns=None, end_ns=None, skip_errors=False):
        """Yield (topic, log time ns, message) in file order; start_ns <= log time < end_ns.

        Messages are rclpy messages; those of types not installed are decoded from the schema the
        file embeds, into rosbags message dataclasses (same field names).
        """
        undecodable = {}
        for f, block in self._blocks(topics, start_ns, end_ns, skip_errors):
            buf = block.buf
            for k, (channel_id, log_time, s, e) in enumerate(block.entries()):
                channel = self._channel(f, block, k, channel_id, skip_errors)
                if channel is None:
                    continue
                decode = self._decoder(f, channel)
                if isinstance(decode, BagError):
                    if not skip_errors:
                        raise decode
                    entry = undecodable.get(decode)
                    if entry is None:
                        entry = undecodable[decode] = Skipped(f.path, None, channel.topic, 0, decode.what)
                        self.skipped.append(entry)
                    entry.messages += 1
                    continue
                try:
                    msg = decode(buf[s:e])
                except CdrError as err:
                    error = BagError(f"CDR does not parse: {err}", file=f.path, topic=channel.topic,
                                     offset=_where(block, k))
                    if not skip_errors:
                        raise error from None
                    self.skipped.append(Skipped(f.path, error.offset, channel.topic, 1, error.what))
                    continue
                yield channel.topic, log_time, msg


def joint_state_topic(reader, topic=None):
    """The JointState topic to read: ``topic`` (checked) or the bag's only one."""
    if topic is not None:
        if topic not in reader.topics:
            raise BagError(f"no topic {topic!r}; the bag has {sorted(reader.topics)}", file=reader.path)
        if reader.topics[topic].type != JOINT_STATE:
            raise BagError(f"type is {reader.topics[topic].type}, not {JOINT_STATE}", file=reader.path, topic=topic)
        return topic
    candidates = sorted(t for t, info in reader.topics.items() if info.type == JOINT_STATE)
    if len(candidates) == 1:
        return candidates[0]
    if candidates:
        raise BagError(f"several {JOINT_STATE} topics {candidates}; choose one", file=reader.path)
    found = {t: info.type for t, info in sorted(reader.topics.items())}
    raise BagError(f"no {JOINT_STATE} topic; the bag has {found}", file=reader.path)


def _batch(parts, names, t0_ns):
    """Concatenate decoded blocks into one batch dict."""
    def cat(key):
        if all(p[key] is None for p in parts):
            return None
        return np.concatenate([p[key] if p[key] is not None else np.full((len(p["t_ns"]), len(names)), np.nan)
                               for p in parts])
    t_ns = np.concatenate([p["t_ns"] for p in parts])
    return {"t": (t_ns - t0_ns) / NS_PER_S, "t_ns": t_ns, "t0_ns": t0_ns,
            "log_ns": np.concatenate([p["log_ns"] for p in parts]),
            "names": names, "q": cat("q"), "qdot": cat("qdot"), "effort": cat("effort")}


def iter_joint_state_chunks(bag, topic=None, joint_names=None, batch_size=100_000, start_ns=None, end_ns=None,
                            skip_errors=False):
    """Yield dicts of at most about ``batch_size`` JointStates of a topic, in file order.

    Keys: ``t`` (float s since ``t0_ns``, the header stamp of the first message read), ``t_ns``
    (header stamps, int ns), ``t0_ns``, ``log_ns`` (bag log times), ``names`` (joint_names, or
    the first message's names), ``q`` (k, n), ``qdot`` and ``effort`` (k, n, NaN rows for messages
    without them; None when no message of the batch has them). ``bag`` is a BagReader (whose
    ``skipped``/``recovered`` then tell what was lost) or a path.
    Bad messages (CDR that does not parse, mismatched lengths, missing joints, NaN) raise BagError
    naming file, topic and offset, or are counted in ``skipped`` with skip_errors.
    """
    if not isinstance(bag, BagReader):
        with BagReader(bag) as reader:
            yield from iter_joint_state_chunks(reader, topic, joint_names, batch_size, start_ns, end_ns, skip_errors)
        return
    topic = joint_state_topic(bag, topic)
    names = None if joint_names is None else tuple(joint_names)
    parts, pending, t0_ns = [], 0, None
    for f, block in bag._blocks(topic, start_ns, end_ns, skip_errors):
        decoded = decode_joint_states(block.buf, block.starts, block.ends, names)
        log_ns = block.times[decoded.kept]
        part = {"t_ns": decoded.stamp_ns, "q": decoded.position, "qdot": decoded.velocity, "effort": decoded.effort}
        late = log_ns > _INT64_MAX  # a uint64 log time that int64 nanoseconds cannot hold
        errors = decoded.errors
        if late.any():
            errors = sorted(errors + [(int(k), f"log time {int(t)} ns is beyond int64 nanoseconds (the year 2262)")
                                      for k, t in zip(decoded.kept[late], log_ns[late])])
            part = {key: None if v is None else v[~late] for key, v in part.items()}
            log_ns = log_ns[~late]
        for k, reason in errors:
            error = BagError(reason, file=f.path, topic=topic, offset=_where(block, k))
            if not skip_errors:
                raise error
            bag.skipped.append(Skipped(f.path, error.offset, topic, 1, reason))
        if not len(log_ns):
            continue
        names = decoded.names
        if t0_ns is None:
            t0_ns = int(part["t_ns"][0])
        part["log_ns"] = log_ns.astype(np.int64)
        parts.append(part)
        pending += len(log_ns)
        if pending >= batch_size:
            yield _batch(parts, names, t0_ns)
            parts, pending = [], 0
    if parts:
        yield _batch(parts, names, t0_ns)


def read_joint_states(path, topic=None, joint_names=None, start_ns=None, end_ns=None, skip_errors=False):
    """All JointStates of a topic as one dict (keys of iter_joint_state_chunks), plus ``skipped``
    (messages passed over) and ``recovered`` (Recovery of files read without a summary)."""
    with BagReader(path) as reader:
        batches = list(iter_joint_state_chunks(reader, topic, joint_names, 1 << 62, start_ns, end_ns, skip_errors))
        if batches:
            out = batches[0]
        else:
            n = 0 if joint_names is None else len(joint_names)
            out = {"t": np.zeros(0), "t_ns": np.zeros(0, np.int64), "t0_ns": None, "log_ns": np.zeros(0, np.int64),
                   "names": tuple(joint_names or ()), "q": np.zeros((0, n)), "qdot": None, "effort": None}
        out["skipped"] = reader.skipped_messages
        out["recovered"] = list(reader.recovered)
        return out
