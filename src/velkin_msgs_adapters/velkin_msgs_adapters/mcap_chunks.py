"""One MCAP Chunk record: its header, its decompressed and CRC-checked records, and the messages in
them, walked record by record or located through the chunk's Message Index records (checked
against every record they point at).

``read(offset, n)`` is the file's bytes; ``pos`` the file offset of the chunk record, which errors
name (CorruptRecord).
"""

import zlib
from dataclasses import dataclass

import numpy as np

from . import mcap_records as rec
from .byte_rows import byte_rows
from .compression import decompress
from .mcap_records import MESSAGE_FIELDS, RECORD_HEADER, CorruptRecord, McapFormatError, Op

MESSAGE_PREFIX = MESSAGE_FIELDS.size  # channel_id, sequence, log_time, publish_time
_MESSAGE_HEAD = RECORD_HEADER.size + MESSAGE_PREFIX
_CHUNK_HEAD = rec.CHUNK_FIELDS.size + 4  # fixed fields and the compression string's length


@dataclass
class Block:
    """Decompressed bytes and, per selected message k, its channel ``channels[k]``, log time ``times[k]`` (ns),
    payload ``buf[starts[k]:ends[k]]`` and the offset ``records[k]`` of its record (in ``buf`` for a chunk; 0 for a
    lone message at file offset ``origin``): arrays (int64; uint64 log times), as the vectorised decoders take them."""

    buf: bytes
    origin: int
    in_chunk: bool
    channels: np.ndarray
    times: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    records: np.ndarray

    @classmethod
    def of(cls, buf, origin, in_chunk, messages):
        """The Block of ``messages``: (channel id, log time, payload start, payload end, record offset) each."""
        columns = tuple(zip(*messages)) or ((),) * 5
        return cls(buf, origin, in_chunk, *(np.array(c, dtype=t) for c, t in zip(columns, _COLUMN_TYPES)))

    def __len__(self):
        return len(self.starts)

    def entries(self):
        """(channel id, log time ns, payload start, payload end) of each message, as Python ints."""
        return zip(self.channels.tolist(), self.times.tolist(), self.starts.tolist(), self.ends.tolist())


_COLUMN_TYPES = (np.int64, np.uint64, np.int64, np.int64, np.int64)  # of Block.of's message tuples


def chunk_header(read, pos, length):
    """The ChunkHeader of the chunk record at ``pos`` with ``length`` content bytes, which its fields
    and records must fill exactly (a damaged length would misplace every record after it)."""
    try:
        head = rec.parse_chunk_header(read(pos + RECORD_HEADER.size, min(length, _CHUNK_HEAD + 64)))
    except McapFormatError:  # a compression name longer than 64 bytes, or a bad record
        head = rec.parse_chunk_header(read(pos + RECORD_HEADER.size, length))
    if head.records_offset + head.records_size != length:
        raise CorruptRecord(f"chunk records of {head.records_size} bytes do not fill the chunk record of "
                            f"{length} bytes", pos)
    return head


def chunk_records(read, pos, head, trusted):
    """The decompressed, CRC-checked records of the chunk at ``pos``; its declared uncompressed size
    is allocated at once only up to ``trusted`` bytes (see compression.decompress)."""
    data = read(pos + RECORD_HEADER.size + head.records_offset, head.records_size)
    try:
        records = decompress(head.compression, data, head.uncompressed_size, trusted)
    except ValueError as e:
        raise CorruptRecord(f"chunk: {e}", pos) from None
    if len(records) != head.uncompressed_size:
        raise CorruptRecord(f"chunk decompresses to {len(records)} bytes, its header says {head.uncompressed_size}", pos)
    if head.crc and zlib.crc32(records) != head.crc:
        raise CorruptRecord(f"chunk CRC mismatch (stored {head.crc:#010x}, computed {zlib.crc32(records):#010x})", pos)
    return records


def chunk_messages(records, pos, register):
    """(channel id, log time, payload start, payload end, record offset) of each message in a
    chunk's records; Schema and Channel records met on the way are given to register(op, content)."""
    i, n = 0, len(records)
    unpack_head, unpack_msg = RECORD_HEADER.unpack_from, MESSAGE_FIELDS.unpack_from
    while i < n:
        if i + 9 > n:
            raise CorruptRecord(f"chunk: record header cut off at byte {i} of its {n} bytes", pos)
        op, length = unpack_head(records, i)
        end = i + 9 + length
        if end > n:
            raise CorruptRecord(f"chunk: the record at byte {i} of its data runs past its end", pos)
        if op == Op.MESSAGE:
            if length < MESSAGE_PREFIX:
                raise CorruptRecord(f"chunk: message record at byte {i} is too short ({length} bytes)", pos)
            channel_id, _, log_time, _ = unpack_msg(records, i + 9)
            yield channel_id, log_time, i + 9 + MESSAGE_PREFIX, end, i
        elif op in (Op.SCHEMA, Op.CHANNEL):
            register(op, records[i + 9:end])
        i = end


def walked_block(records, pos, register, channel_ids, lo, hi):
    """The Block of the selected messages of a chunk, found by walking its records."""
    return Block.of(records, pos, True, [m for m in chunk_messages(records, pos, register)
                                         if (channel_ids is None or m[0] in channel_ids) and lo <= m[1] < hi])


def _no_message_in(records, start, end):
    """Whether records[start:end] holds whole records, none of them a Message."""
    i = start
    while i < end:
        if i + RECORD_HEADER.size > end:
            return False
        op, length = RECORD_HEADER.unpack_from(records, i)
        if op == Op.MESSAGE:
            return False
        i += RECORD_HEADER.size + length
    return i == end


def indexed_block(records, pos, indexes, every, channel_ids, lo, hi):
    """The Block of the selected messages of a chunk, located through its Message Index records
    ({channel id: (k, 2) uint64 (log time, record offset) entries}; ``every``: of every channel the
    chunk's index names), with numpy instead of a walk over every record; None unless every entry
    points inside the records at a message of its channel and log time, in increasing offsets of
    records that do not overlap, and, given every channel's, the records between them are no
    messages (an index that left one out is damaged): the caller then walks the chunk, which
    reports what is wrong."""
    channels = np.concatenate([np.full(len(e), c, dtype=np.int64) for c, e in indexes.items()])
    entries = np.concatenate(list(indexes.values()))
    order = np.argsort(entries[:, 1], kind="stable")  # file order
    channels, times, offsets = channels[order], entries[order, 0], entries[order, 1]
    n = len(records)
    if len(offsets) and (n < _MESSAGE_HEAD or offsets[-1] > n - _MESSAGE_HEAD):  # compared as uint64
        return None
    offsets = offsets.astype(np.int64)
    buf = np.frombuffer(records, np.uint8)
    head = byte_rows(buf, offsets, _MESSAGE_HEAD)
    lengths = head[:, 1:9].copy().view("<u8")[:, 0]
    if np.any(lengths > n):
        return None
    ends = offsets + RECORD_HEADER.size + lengths.astype(np.int64)
    if not (np.all(head[:, 0] == Op.MESSAGE) and np.all(lengths >= MESSAGE_PREFIX) and np.all(ends <= n)
            and np.all(ends[:-1] <= offsets[1:])
            and np.array_equal(head[:, 9:11].copy().view("<u2")[:, 0], channels)
            and np.array_equal(head[:, 15:23].copy().view("<u8")[:, 0], times)):
        return None
    after, before = np.concatenate([[0], ends]), np.concatenate([offsets, [n]])
    between = after != before
    if every and not all(_no_message_in(records, a, b) for a, b in zip(after[between].tolist(),
                                                                       before[between].tolist())):
        return None
    keep = (times >= lo) & (times < hi)
    if channel_ids is not None:
        keep &= np.isin(channels, list(channel_ids))
    channels, times, offsets, ends = channels[keep], times[keep], offsets[keep], ends[keep]
    return Block(records, pos, True, channels, times, offsets + _MESSAGE_HEAD, ends, offsets)
