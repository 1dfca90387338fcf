"""One MCAP file from any writer, read record by record in bounded memory.

Opening reads the footer and summary (schemas, channels, statistics, chunk indexes). A file
without a usable summary (a killed recording, a truncated copy, or a writer that skips it) is
scanned once from the start instead, up to the first record that is incomplete or corrupt; what
was found is described by ``recovery``.

``blocks()`` walks the data section in file order and yields, per chunk (or per message outside
chunks), the decompressed bytes and where each selected message's payload lies in them. Chunks
outside the time range or without a wanted channel are skipped unread when the index says so;
inside a chunk, messages are located through its Message Index records when they are there
(checked against the records they point at), else by walking its records.
A record that cannot be read raises BagError with the file and offset, or, with skip_errors, is
reported to ``on_skip`` and passed over: to the end of a chunk whose extent is known, else to the
next indexed chunk.
"""

import bisect
import os
import tempfile
import zlib
from dataclasses import dataclass, field

import numpy as np

from . import mcap_records as rec
from .bag_errors import BagError
from .compression import decompress, decompress_file
from .mcap_losses import Recovery, Skipped
from .mcap_records import MAGIC, MESSAGE_FIELDS, RECORD_HEADER, McapFormatError, Op

_MESSAGE_PREFIX = MESSAGE_FIELDS.size  # channel_id, sequence, log_time, publish_time
_CHUNK_HEAD = rec.CHUNK_FIELDS.size + 4  # fixed fields and the compression string's length
_NO_FOOTER = "no footer (file truncated or still being written)"
ZSTD_FILE_SUFFIX = ".mcap.zstd"  # a storage file compressed whole (rosbag2's compression_mode 'file')


@dataclass
class Block:
    """Decompressed bytes and, per selected message, its channel, log time, payload span and the
    offset of its record (in ``buf`` for a chunk; 0 for a lone message at file offset ``origin``)."""

    buf: bytes
    origin: int
    in_chunk: bool
    channels: list = field(default_factory=list)
    times: list = field(default_factory=list)
    starts: list = field(default_factory=list)
    ends: list = field(default_factory=list)
    records: list = field(default_factory=list)


@dataclass
class _ChunkInfo:
    end: int  # file offset after the chunk record
    channel_set: object  # ids of the channels in it, None if unknown
    index_offsets: dict  # channel id -> file offset of its Message Index record
    counts: object = None  # channel id -> message count, None until known


class _Corrupt(Exception):
    """A record that cannot be read, at file offset ``offset``."""

    def __init__(self, what, offset):
        super().__init__(what)
        self.offset = offset


class McapFile:
    """An open MCAP file: ``schemas``, ``channels``, ``statistics``, ``recovery`` (or None)."""

    def __init__(self, path):
        self.path = os.fspath(path)
        try:
            self._f = open(self.path, "rb")
        except OSError as e:
            raise BagError(f"cannot open: {e.strerror}", file=self.path) from None
        try:
            if self.path.endswith(ZSTD_FILE_SUFFIX):  # rosbag2's file compression: read a decompressed copy
                compressed, self._f = self._f, tempfile.TemporaryFile()
                try:
                    decompress_file(compressed, self._f)
                except ValueError as e:
                    raise BagError(str(e), file=self.path) from None
                finally:
                    compressed.close()
            self._open()
        except BaseException:
            self._f.close()
            raise

    def close(self):
        self._f.close()

    def _read(self, offset, n):
        self._f.seek(offset)
        return self._f.read(n)

    def _open(self):
        self.size = os.fstat(self._f.fileno()).st_size
        if self._read(0, 8) != MAGIC:
            raise BagError("not an MCAP file (bad magic bytes)", file=self.path, offset=0)
        try:
            op, length, end = self._extent(8, self.size)
            if op != Op.HEADER:
                raise _Corrupt(f"first record has opcode {op:#04x}, not a Header", 8)
            self.profile, self.library = rec.parse_header(self._read(8 + RECORD_HEADER.size, length))
        except (_Corrupt, McapFormatError) as e:
            raise BagError(f"unreadable MCAP header: {e}", file=self.path, offset=8) from None
        self.data_start = end
        self.data_end = self.size
        self.schemas, self.channels = {}, {}
        self.statistics = rec.Statistics()
        self._chunks = {}  # file offset -> _ChunkInfo
        self.recovery = None
        reason = self._read_summary()
        if reason:
            self._scan(reason)
        self._chunk_offsets = sorted(self._chunks)

    def _extent(self, offset, limit):
        """(opcode, content length, end offset) of the record at ``offset``; it must end by ``limit``."""
        head = self._read(offset, RECORD_HEADER.size)
        if len(head) < RECORD_HEADER.size:
            raise _Corrupt(f"record header cut off ({len(head)} of {RECORD_HEADER.size} bytes)", offset)
        op, length = RECORD_HEADER.unpack(head)
        end = offset + RECORD_HEADER.size + length
        if op == 0:
            raise _Corrupt("opcode 0x00 is not an MCAP record", offset)
        if end > limit:
            name = Op(op).name if op in Op._value2member_map_ else f"opcode {op:#04x}"
            raise _Corrupt(f"{name} record of {length} bytes runs past the end of the data ({limit})", offset)
        return op, length, end

    def _register(self, op, content):
        if op == Op.SCHEMA:
            s = rec.parse_schema(content)
            self.schemas.setdefault(s.id, s)
        else:
            c = rec.parse_channel(content)
            self.channels.setdefault(c.id, c)

    # --- summary ---------------------------------------------------------------------------------

    def _read_summary(self):
        """Load the summary; returns '' on success, else why it cannot be used."""
        tail = rec.FOOTER_SIZE + len(MAGIC)
        if self.size < self.data_start + tail:
            return _NO_FOOTER
        footer = self._read(self.size - tail, tail)
        op, length = RECORD_HEADER.unpack_from(footer)
        if footer[-8:] != MAGIC or op != Op.FOOTER or length != rec.FOOTER_CONTENT.size:
            return _NO_FOOTER
        summary_start, _, summary_crc = rec.parse_footer(footer[RECORD_HEADER.size:])
        footer_start = self.size - tail
        if summary_start == 0:
            return "no summary section"
        if not self.data_start <= summary_start <= footer_start:
            return f"the footer points to a summary at {summary_start}, outside the file"
        summary = self._read(summary_start, footer_start - summary_start)
        if summary_crc and zlib.crc32(footer[:RECORD_HEADER.size + 16], zlib.crc32(summary)) != summary_crc:
            return "summary CRC mismatch"
        pos, indexes, stats = 0, [], None
        try:
            while pos < len(summary):
                if pos + RECORD_HEADER.size > len(summary):
                    raise McapFormatError("record header cut off")
                op, length = RECORD_HEADER.unpack_from(summary, pos)
                content = summary[pos + RECORD_HEADER.size:pos + RECORD_HEADER.size + length]
                if len(content) < length:
                    raise McapFormatError("record runs into the footer")
                if op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, content)
                elif op == Op.CHUNK_INDEX:
                    indexes.append(rec.parse_chunk_index(content))
                elif op == Op.STATISTICS:
                    stats = rec.parse_statistics(content)
                pos += RECORD_HEADER.size + length
        except McapFormatError as e:
            return f"unreadable summary record at offset {summary_start + pos}: {e}"
        if stats is None:
            return "the summary has no statistics"
        if stats.message_count and not stats.channel_message_counts:
            return "the statistics have no per-channel message counts"
        self.statistics = stats
        self.data_end = summary_start
        for ci in indexes:
            offsets = ci.message_index_offsets
            self._chunks[ci.offset] = _ChunkInfo(ci.offset + ci.length, set(offsets) or None, offsets)
        if self._unregistered():  # rosbag2's noRepeatedChannels / noRepeatedSchemas: only in the chunks
            if not self._chunks:
                self._find_chunks()
            self._register_from_chunks()
        return ""

    def _find_chunks(self):
        """Note the chunks of the data section (no chunk indexes), reading record headers only."""
        pos = self.data_start
        try:
            while pos < self.data_end:
                op, length, end = self._extent(pos, self.data_end)
                if op == Op.DATA_END:
                    return
                if op == Op.CHUNK:
                    self._chunks[pos] = _ChunkInfo(end, None, {})
                elif op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, self._read(pos + RECORD_HEADER.size, length))
                pos = end
        except (_Corrupt, McapFormatError):
            return  # blocks() reports it when it gets there

    # --- scan ------------------------------------------------------------------------------------

    def _scan(self, reason):
        """Find schemas, channels, chunks and message counts by reading the data section."""
        st = self.statistics
        counts = st.channel_message_counts
        lo, hi = None, None
        pos, stopped_by, complete = self.data_start, "end of file", False
        while pos < self.size:
            try:
                op, length, end = self._extent(pos, self.size)
                if op in (Op.DATA_END, Op.FOOTER):
                    complete, stopped_by = True, "Data End record"
                    break
                found = {}
                if op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, self._read(pos + RECORD_HEADER.size, length))
                elif op == Op.MESSAGE:
                    if length < _MESSAGE_PREFIX:
                        raise _Corrupt(f"message record too short ({length} bytes)", pos)
                    channel_id, _, t, _ = MESSAGE_FIELDS.unpack(self._read(pos + RECORD_HEADER.size, _MESSAGE_PREFIX))
                    found = {channel_id: 1}
                    t_lo = t_hi = t
                elif op == Op.CHUNK:
                    found, end, t_lo, t_hi = self._scan_chunk(pos, length, end)
                for channel_id, n in found.items():
                    counts[channel_id] = counts.get(channel_id, 0) + n
                if found:
                    lo = t_lo if lo is None else min(lo, t_lo)
                    hi = t_hi if hi is None else max(hi, t_hi)
            except (_Corrupt, McapFormatError) as e:
                stopped_by = f"{e} at offset {pos}"
                break
            pos = end
        if self._unregistered():
            self._register_from_chunks()
        st.message_count = sum(counts.values())
        st.start, st.end = lo or 0, hi or 0
        self.data_end = pos
        self.recovery = Recovery(self.path, reason, st.message_count, pos, self.size, complete, stopped_by)

    def _unregistered(self):
        """Whether a channel with messages, or the schema of a known channel, has no record yet."""
        return (any(c not in self.channels for c in self.statistics.channel_message_counts)
                or any(c.schema_id and c.schema_id not in self.schemas for c in self.channels.values()))

    def _register_from_chunks(self):
        """Walk chunks for Schema/Channel records until every channel with messages and its schema
        is known (writers may put a channel's record only in a chunk, even one that holds none of
        its messages, which message-index counting does not open)."""
        for offset, info in sorted(self._chunks.items()):
            if not self._unregistered():
                return
            try:
                for _ in self._chunk_messages(offset, self._chunk_header(offset, info.end - offset - RECORD_HEADER.size)):
                    pass
            except (_Corrupt, McapFormatError):
                continue

    def _scan_chunk(self, pos, length, end):
        """(channel id -> count, offset after its indexes, first, last log time) of a chunk.

        Counts come from the Message Index records after it when they are whole and name known
        channels; otherwise the chunk is decompressed and walked.
        """
        head = self._chunk_header(pos, length)
        counts, offsets, index_end, whole = {}, {}, end, False
        while index_end + RECORD_HEADER.size <= self.size:
            op, n = RECORD_HEADER.unpack(self._read(index_end, RECORD_HEADER.size))
            if op != Op.MESSAGE_INDEX:
                whole = True
                break
            if index_end + RECORD_HEADER.size + n > self.size:
                break
            try:
                channel_id, entries = rec.parse_message_index(self._read(index_end + RECORD_HEADER.size, n))
            except McapFormatError:
                break
            counts[channel_id] = entries
            offsets[channel_id] = index_end
            index_end += RECORD_HEADER.size + n
        if not (whole and counts and all(c in self.channels for c in counts)):
            counts = {}
            for channel_id, *_ in self._chunk_messages(pos, head):
                counts[channel_id] = counts.get(channel_id, 0) + 1
            index_end, offsets = end, {}
        self._chunks[pos] = _ChunkInfo(end, set(counts), offsets, counts)
        return counts, index_end, head.start, head.end

    # --- chunks ----------------------------------------------------------------------------------

    def _chunk_header(self, pos, length):
        try:
            head = rec.parse_chunk_header(self._read(pos + RECORD_HEADER.size, min(length, _CHUNK_HEAD + 64)))
        except McapFormatError:  # a compression name longer than 64 bytes, or a bad record
            head = rec.parse_chunk_header(self._read(pos + RECORD_HEADER.size, length))
        if head.records_offset + head.records_size > length:
            raise _Corrupt(f"chunk records ({head.records_size} bytes) run past the chunk record", pos)
        return head

    def _chunk_records(self, pos, head):
        """The decompressed, CRC-checked records of the chunk at ``pos``."""
        data = self._read(pos + RECORD_HEADER.size + head.records_offset, head.records_size)
        try:
            records = decompress(head.compression, data, head.uncompressed_size)
        except ValueError as e:
            raise _Corrupt(f"chunk: {e}", pos) from None
        if len(records) != head.uncompressed_size:
            raise _Corrupt(f"chunk decompresses to {len(records)} bytes, its header says {head.uncompressed_size}", pos)
        if head.crc and zlib.crc32(records) != head.crc:
            raise _Corrupt(f"chunk CRC mismatch (stored {head.crc:#010x}, computed {zlib.crc32(records):#010x})", pos)
        return records

    def _chunk_messages(self, pos, head, records=None):
        """(channel id, log time, payload start, payload end, record offset) of each message in a
        chunk; Schema and Channel records met on the way are registered."""
        records = self._chunk_records(pos, head) if records is None else records
        i, n = 0, len(records)
        unpack_head, unpack_msg = RECORD_HEADER.unpack_from, MESSAGE_FIELDS.unpack_from
        while i < n:
            if i + 9 > n:
                raise _Corrupt(f"chunk: record header cut off at byte {i} of its {n} bytes", pos)
            op, length = unpack_head(records, i)
            end = i + 9 + length
            if end > n:
                raise _Corrupt(f"chunk: the record at byte {i} of its data runs past its end", pos)
            if op == Op.MESSAGE:
                if length < _MESSAGE_PREFIX:
                    raise _Corrupt(f"chunk: message record at byte {i} is too short ({length} bytes)", pos)
                channel_id, _, log_time, _ = unpack_msg(records, i + 9)
                yield channel_id, log_time, i + 9 + _MESSAGE_PREFIX, end, i
            elif op in (Op.SCHEMA, Op.CHANNEL):
                self._register(op, records[i + 9:end])
            i = end

    def chunk_message_count(self, offset, channel_ids=None):
        """Messages (on ``channel_ids``, or all) in the chunk at ``offset``; None if unknown."""
        info = self._chunks.get(offset)
        if info is None:
            return None
        if info.counts is None:
            if not info.index_offsets:
                return None
            counts = {}
            for channel_id, index_offset in info.index_offsets.items():
                try:
                    _, length, _ = self._extent(index_offset, self.size)
                    counts[channel_id] = rec.parse_message_index(self._read(index_offset + RECORD_HEADER.size, length))[1]
                except (_Corrupt, McapFormatError):
                    return None
            info.counts = counts
        return sum(n for c, n in info.counts.items() if channel_ids is None or c in channel_ids)

    def chunk_topics(self, offset):
        """Comma-separated topics of the chunk at ``offset``, None if unknown."""
        info = self._chunks.get(offset)
        if info is None or not info.channel_set:
            return None
        return ", ".join(sorted(self.channels[c].topic for c in info.channel_set if c in self.channels)) or None

    # --- iteration -------------------------------------------------------------------------------

    def blocks(self, channel_ids=None, start_ns=None, end_ns=None, skip_errors=False, on_skip=None):
        """Yield a Block per chunk / lone message holding selected messages, in file order.

        ``channel_ids``: a set, or None for all; times select start_ns <= log time < end_ns.
        """
        lo = 0 if start_ns is None else start_ns
        hi = 2**64 if end_ns is None else end_ns
        pos = self.data_start
        while pos < self.data_end:
            k = bisect.bisect_left(self._chunk_offsets, pos)
            next_chunk = self._chunk_offsets[k] if k < len(self._chunk_offsets) else None
            extent_end = None
            try:
                op, length, end = self._extent(pos, self.data_end)
                if next_chunk == pos and op != Op.CHUNK:
                    raise _Corrupt(f"the chunk index points here, but the record has opcode {op:#04x}", pos)
                if next_chunk is not None and pos < next_chunk < end:
                    raise _Corrupt(f"a record of {length} bytes overlaps the indexed chunk at {next_chunk}", pos)
                extent_end = end
                if op == Op.DATA_END:
                    return
                if op == Op.CHUNK:
                    block = self._chunk_block(pos, length, channel_ids, lo, hi)
                    if block is not None:
                        yield block
                elif op == Op.MESSAGE:
                    content = self._read(pos + RECORD_HEADER.size, length)
                    if length < _MESSAGE_PREFIX:
                        raise _Corrupt(f"message record too short ({length} bytes)", pos)
                    channel_id, _, log_time, _ = MESSAGE_FIELDS.unpack_from(content)
                    if (channel_ids is None or channel_id in channel_ids) and lo <= log_time < hi:
                        yield Block(content, pos, False, [channel_id], [log_time], [_MESSAGE_PREFIX], [length], [0])
                elif op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, self._read(pos + RECORD_HEADER.size, length))
            except (_Corrupt, McapFormatError) as e:
                topic = self.chunk_topics(pos)
                if not skip_errors:
                    raise BagError(str(e), file=self.path, topic=topic, offset=pos) from None
                resume = extent_end if extent_end is not None else next((o for o in self._chunk_offsets if o > pos), None)
                on_skip(Skipped(self.path, pos, topic, self.chunk_message_count(pos, channel_ids), str(e)))
                if resume is None:
                    return
                end = resume
            pos = end

    def _chunk_block(self, pos, length, channel_ids, lo, hi):
        head = self._chunk_header(pos, length)
        if head.uncompressed_size and (head.end < lo or head.start >= hi):
            return None
        info = self._chunks.get(pos)
        if channel_ids is not None and info is not None and info.channel_set is not None \
                and not (info.channel_set & channel_ids):
            return None
        records = self._chunk_records(pos, head)
        if info is not None and info.index_offsets:
            block = self._indexed_block(pos, info, records, channel_ids, lo, hi)
            if block is not None:
                return block if block.channels else None
        block = Block(records, pos, True)
        for channel_id, log_time, start, stop, offset in self._chunk_messages(pos, head, records):
            if (channel_ids is None or channel_id in channel_ids) and lo <= log_time < hi:
                block.channels.append(channel_id)
                block.times.append(log_time)
                block.starts.append(start)
                block.ends.append(stop)
                block.records.append(offset)
        return block if block.channels else None

    def _indexed_block(self, pos, info, records, channel_ids, lo, hi):
        """The Block of a chunk located through its Message Index records, with numpy instead of a
        walk over every record; None when an index entry does not point at a matching message
        (the caller then walks the chunk, which reports what is wrong)."""
        parts = []
        for channel_id, offset in info.index_offsets.items():
            if channel_ids is not None and channel_id not in channel_ids:
                continue
            try:
                _, length, _ = self._extent(offset, self.size)
                content = self._read(offset + RECORD_HEADER.size, length)
                indexed_channel, count = rec.parse_message_index(content)
                if indexed_channel != channel_id:
                    return None
            except (_Corrupt, McapFormatError):
                return None
            entries = np.frombuffer(content, "<u8", 2 * count, 6).reshape(-1, 2)  # (log_time, offset)
            parts.append((np.full(len(entries), channel_id, dtype=np.int64), entries))
        if not parts:
            return Block(records, pos, True)
        channels = np.concatenate([p[0] for p in parts])
        entries = np.concatenate([p[1] for p in parts])
        order = np.argsort(entries[:, 1], kind="stable")  # file order
        channels, times, offsets = channels[order], entries[order, 0], entries[order, 1].astype(np.int64)
        keep = (times >= lo) & (times < hi)
        channels, times, offsets = channels[keep], times[keep], offsets[keep]
        buf = np.frombuffer(records, np.uint8)
        if len(offsets) and offsets.max() + RECORD_HEADER.size + _MESSAGE_PREFIX > len(buf):
            return None
        head = buf[offsets[:, None] + np.arange(RECORD_HEADER.size + _MESSAGE_PREFIX)]
        lengths = head[:, 1:9].copy().view("<u8")[:, 0].astype(np.int64)
        ends = offsets + RECORD_HEADER.size + lengths
        if not (np.all(head[:, 0] == Op.MESSAGE) and np.all(lengths >= _MESSAGE_PREFIX) and np.all(ends <= len(buf))
                and np.array_equal(head[:, 9:11].copy().view("<u2")[:, 0], channels)
                and np.array_equal(head[:, 15:23].copy().view("<u8")[:, 0], times)):
            return None
        starts = offsets + RECORD_HEADER.size + _MESSAGE_PREFIX
        return Block(records, pos, True, channels.tolist(), times.tolist(), starts.tolist(), ends.tolist(),
                     offsets.tolist())
