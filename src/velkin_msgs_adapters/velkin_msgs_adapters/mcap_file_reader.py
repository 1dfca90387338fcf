"""One MCAP file from any writer, read record by record in bounded memory.

Opening reads the footer and summary (schemas, channels, statistics, chunk indexes). A file
without a usable summary (a killed recording, a truncated copy, a writer that skips it, or bytes
inserted or deleted before it, which move every offset it holds) is scanned from the start
instead; what was found is described by ``recovery``. A damaged range met by the scan is passed
over to the next record that plausibly begins after it (mcap_resync) and listed in
``recovery.gaps``; the scan ends at a record cut off by the end of the file.

``blocks()`` walks the data section in file order and yields, per chunk (or per message outside
chunks), the decompressed bytes and where each selected message's payload lies in them
(mcap_chunks). Chunks outside the time range or without a wanted channel are skipped unread when
the index says so; inside a chunk, messages are located through its Message Index records when
they are there (checked against the records they point at), else by walking its records.
A record that cannot be read raises BagError with the file and offset, or, with skip_errors, is
reported to ``on_skip`` and passed over: to the end of a chunk whose extent is sound, else to the
next chunk that is indexed, found by the scan or found by the resync search, whichever is first.
Messages that a chunk's index lists but its records do not hold (damage that no CRC covers) are
reported the same way.

No declared length is trusted for an allocation larger than the file: a record must end inside
the file, and a chunk's uncompressed size is allocated at once only up to the file's size.
"""

import bisect
import os
import tempfile
from dataclasses import dataclass

import numpy as np

from . import mcap_records as rec
from .bag_errors import BagError
from .compression import decompress_file
from .mcap_chunks import (
    MESSAGE_PREFIX,
    Block,
    chunk_header,
    chunk_messages,
    chunk_records,
    indexed_block,
    walked_block,
)
from .mcap_records import (
    MAGIC,
    MESSAGE_FIELDS,
    MESSAGE_INDEX_FIELDS,
    OPCODES,
    RECORD_HEADER,
    CorruptRecord,
    McapFormatError,
    Op,
)
from .mcap_resync import find_record, is_chunk
from .mcap_summary import read_summary
from .mcap_losses import Recovery, Skipped

__all__ = ["Block", "McapFile", "Recovery", "Skipped", "ZSTD_FILE_SUFFIX"]  # Block, Recovery, Skipped: re-exported

ZSTD_FILE_SUFFIX = ".mcap.zstd"  # a storage file compressed whole (rosbag2's compression_mode 'file')
_ERRORS = (CorruptRecord, McapFormatError)


@dataclass
class _ChunkInfo:
    end: int  # file offset after the chunk record
    channel_set: object  # ids of the channels in it, None if unknown
    index_offsets: dict  # channel id -> file offset of its Message Index record
    counts: object = None  # channel id -> message count, None until known
    checked: bool = False  # channel_set and index_offsets come from a CRC-checked summary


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
        if offset >= self.size:  # where a damaged index may point: nothing
            return b""
        self._f.seek(offset)
        return self._f.read(n)

    def _open(self):
        self.size = os.fstat(self._f.fileno()).st_size
        if self._read(0, 8) != MAGIC:
            raise BagError("not an MCAP file (bad magic bytes)", file=self.path, offset=0)
        self.profile = self.library = ""
        self.data_start, header_error = 8, None
        try:
            op, length, end = self._extent(8, self.size)
            if op != Op.HEADER:
                raise CorruptRecord(f"first record has opcode {op:#04x}, not a Header", 8)
            self.profile, self.library = rec.parse_header(self._read(8 + RECORD_HEADER.size, length))
            self.data_start = end
        except _ERRORS as e:  # read what follows it; blocks() reports the damaged record
            header_error = e
        self.data_end = self.size
        self.schemas, self.channels = {}, {}
        self.statistics = rec.Statistics()
        self._chunks = {}  # file offset -> _ChunkInfo
        self._gaps = {}  # file offset of a damaged range -> (offset after it, why), found by the scan
        self.recovery = None
        reason = self._read_summary()
        if reason:
            self._scan(reason)
        if header_error is not None and not self._chunks and not self.statistics.message_count:
            raise BagError(f"unreadable MCAP header: {header_error}", file=self.path, offset=8)
        self._chunk_offsets = sorted(self._chunks)

    def _extent(self, offset, limit):
        """(opcode, content length, end offset) of the record at ``offset``; it must end by ``limit``."""
        head = self._read(offset, RECORD_HEADER.size + MESSAGE_INDEX_FIELDS.size)
        if len(head) < RECORD_HEADER.size:
            raise CorruptRecord(f"record header cut off ({len(head)} of {RECORD_HEADER.size} bytes)", offset)
        op, length = RECORD_HEADER.unpack_from(head)
        end = offset + RECORD_HEADER.size + length
        if op == 0:
            raise CorruptRecord("opcode 0x00 is not an MCAP record", offset)
        if end > limit:
            name = Op(op).name if op in OPCODES else f"opcode {op:#04x}"
            raise CorruptRecord(f"{name} record of {length} bytes runs past the end of the data ({limit})", offset)
        if op == Op.MESSAGE_INDEX and (length < MESSAGE_INDEX_FIELDS.size or MESSAGE_INDEX_FIELDS.unpack_from(
                head, RECORD_HEADER.size)[1] != length - MESSAGE_INDEX_FIELDS.size):
            raise CorruptRecord(f"the entries of a MESSAGE_INDEX record of {length} bytes do not fill it", offset)
        return op, length, end

    def _register(self, op, content):
        if op == Op.SCHEMA:
            s = rec.parse_schema(content)
            self.schemas.setdefault(s.id, s)
        else:
            c = rec.parse_channel(content)
            self.channels.setdefault(c.id, c)

    def _resync(self, walked, pos, limit):
        """(offset of the damaged record, offset to resume at or None) after the unreadable record
        at ``pos``: the first plausible record (mcap_resync) that begins before ``limit``. ``walked``: offsets
        of the records read since the last chunk (or the last resume), in order. A chunk is looked
        for from right after the first of them (a damaged length misplaces every record after it,
        and a chunk's layout does not occur by chance inside another record); one found inside
        a walked record's extent shows that record is the damaged one. In a file without chunks,
        a message is looked for from right after ``pos``."""
        if self._chunks or not self.channels:
            found = find_record(self._read, walked[0] + 1 if walked else pos + 1, self.data_end, before=limit)
        else:
            found = find_record(self._read, pos + 1, self.data_end, set(self.channels), before=limit)
        if found is None or found > pos:
            return pos, found
        return walked[bisect.bisect_left(walked, found) - 1], found

    def _check_unknown(self, op, walked, pos, limit):
        """A record of an opcode that MCAP does not define (which readers skip) is what a misplaced
        read meets: CorruptRecord if a chunk begins after the last one read (``walked[0]``) but
        not after ``pos``."""
        if op not in OPCODES and walked and self._chunks:
            found = find_record(self._read, walked[0] + 1, limit)
            if found is not None and found <= pos:
                raise CorruptRecord(f"a record of opcode {op:#04x} inside the chunk at {found}", pos)

    # --- summary ---------------------------------------------------------------------------------

    def _read_summary(self):
        """Load the summary; returns '' on success, else why it cannot be used."""
        reason, summary = read_summary(self._read, self.size, self.data_start)
        if summary is None:
            return reason
        for s in summary.schemas:
            self.schemas.setdefault(s.id, s)
        for c in summary.channels:
            self.channels.setdefault(c.id, c)
        if reason:  # a moved summary: its schemas and channels only
            return reason
        self.statistics = summary.statistics
        self.data_end = summary.start
        for ci in summary.chunk_indexes:
            offsets = ci.message_index_offsets
            self._chunks[ci.offset] = _ChunkInfo(ci.offset + ci.length, set(offsets) or None, offsets,
                                                 checked=summary.crc_checked)
        if self._unregistered():  # rosbag2's noRepeatedChannels / noRepeatedSchemas: only in the chunks
            if not self._chunks:
                self._find_chunks()
            self._register_from_chunks()
        for info in self._chunks.values():  # an index naming a channel that does not exist is damaged:
            if info.channel_set is not None and not info.channel_set <= self.channels.keys():
                info.channel_set = None  # the chunk is walked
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
        except _ERRORS:
            return  # blocks() reports it when it gets there

    # --- scan ------------------------------------------------------------------------------------

    def _scan(self, reason):
        """Find schemas, channels, chunks and message counts by reading the data section."""
        st = self.statistics
        counts = st.channel_message_counts
        lo, hi = None, None
        pos, walked, stopped_by, complete = self.data_start, [], "end of file", False
        while pos < self.size:
            try:
                op, length, end = self._extent(pos, self.size)
                self._check_unknown(op, walked, pos, self.size)
                if op in (Op.DATA_END, Op.FOOTER):
                    complete, stopped_by = True, "Data End record"
                    break
                found, records = {}, [pos]
                if op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, self._read(pos + RECORD_HEADER.size, length))
                elif op == Op.MESSAGE:
                    if length < MESSAGE_PREFIX:
                        raise CorruptRecord(f"message record too short ({length} bytes)", pos)
                    channel_id, _, t, _ = MESSAGE_FIELDS.unpack(self._read(pos + RECORD_HEADER.size, MESSAGE_PREFIX))
                    found = {channel_id: 1}
                    t_lo = t_hi = t
                elif op == Op.CHUNK:
                    found, end, t_lo, t_hi, records = self._scan_chunk(pos, length, end)
                    walked = []
                for channel_id, n in found.items():
                    counts[channel_id] = counts.get(channel_id, 0) + n
                if found:
                    lo = t_lo if lo is None else min(lo, t_lo)
                    hi = t_hi if hi is None else max(hi, t_hi)
            except _ERRORS as e:
                damaged, resume = self._resync(walked, pos, self.size)
                if resume is None:
                    stopped_by = f"{e} at offset {pos}"
                    break
                self._gaps[damaged] = (resume, str(e))
                walked, pos = [], resume
                continue
            walked += records
            pos = end
        if self._unregistered():
            self._register_from_chunks()
        st.message_count = sum(counts.values())
        st.start, st.end = lo or 0, hi or 0
        self.data_end = pos
        gaps = [(offset, resume, why) for offset, (resume, why) in sorted(self._gaps.items())]
        self.recovery = Recovery(self.path, reason, st.message_count, pos, self.size, complete, stopped_by, gaps)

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
                head = chunk_header(self._read, offset, info.end - offset - RECORD_HEADER.size)
                for _ in chunk_messages(chunk_records(self._read, offset, head, self.size), offset, self._register):
                    pass
            except _ERRORS:
                continue

    def _scan_chunk(self, pos, length, end):
        """(channel id -> count, offset after its indexes, first, last log time, offsets of the chunk
        record and the index records read) of a chunk.

        Counts come from the Message Index records after it when they are whole and name known
        channels; otherwise the chunk is decompressed and walked (unknown if it cannot be read:
        blocks() reports it).
        """
        head = chunk_header(self._read, pos, length)
        counts, offsets, index_end, whole = {}, {}, end, False
        while index_end + RECORD_HEADER.size <= self.size:
            op, n = RECORD_HEADER.unpack(self._read(index_end, RECORD_HEADER.size))
            if op != Op.MESSAGE_INDEX:  # whole when another record follows them
                whole = op in OPCODES and index_end + RECORD_HEADER.size + n <= self.size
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
            counts, index_end, offsets = {}, end, {}
            try:
                for channel_id, *_ in chunk_messages(chunk_records(self._read, pos, head, self.size), pos,
                                                     self._register):
                    counts[channel_id] = counts.get(channel_id, 0) + 1
            except _ERRORS:
                self._chunks[pos] = _ChunkInfo(end, None, {})
                return {}, end, head.start, head.end, [pos]
        self._chunks[pos] = _ChunkInfo(end, set(counts), offsets, counts)
        return counts, index_end, head.start, head.end, [pos] + sorted(offsets.values())

    # --- chunks ----------------------------------------------------------------------------------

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
                except _ERRORS:
                    return None
            info.counts = counts
        return sum(n for c, n in info.counts.items() if channel_ids is None or c in channel_ids)

    def chunk_topics(self, offset):
        """Comma-separated topics of the chunk at ``offset``, None if unknown."""
        info = self._chunks.get(offset)
        if info is None or not info.channel_set:
            return None
        return ", ".join(sorted(self.channels[c].topic for c in info.channel_set if c in self.channels)) or None

    def _message_indexes(self, info, channel_ids):
        """{channel id: (k, 2) uint64 (log time, offset)} of a chunk's Message Index records, of the
        selected channels when a CRC-checked summary lists the chunk's channels, else of them all;
        None if one cannot be read or names another channel."""
        out = {}
        for channel_id, offset in info.index_offsets.items():
            if info.checked and channel_ids is not None and channel_id not in channel_ids:
                continue
            try:
                op, length, _ = self._extent(offset, self.size)
                content = self._read(offset + RECORD_HEADER.size, length)
                indexed_channel, count = rec.parse_message_index(content)
            except _ERRORS:
                return None
            if op != Op.MESSAGE_INDEX or indexed_channel != channel_id:
                return None
            out[channel_id] = np.frombuffer(content, "<u8", 2 * count, 6).reshape(-1, 2)
        return out

    def _chunk_block(self, pos, head, channel_ids, lo, hi):
        """(Block of the selected messages of the chunk at ``pos`` or None, how many fewer its records
        hold than its message index lists)."""
        if head.uncompressed_size and (head.end < lo or head.start >= hi):
            return None, 0
        info = self._chunks.get(pos)
        if channel_ids is not None and info is not None and info.channel_set is not None \
                and not (info.channel_set & channel_ids):
            return None, 0
        records = chunk_records(self._read, pos, head, self.size)
        block, indexes, missing = None, None, 0
        if info is not None and info.index_offsets and info.channel_set is not None:  # a sound index
            indexes = self._message_indexes(info, channel_ids)
            every = indexes is not None and len(indexes) == len(info.index_offsets)
            block = None if indexes is None else indexed_block(records, pos, indexes, every, channel_ids, lo, hi)
        if block is None:
            block = walked_block(records, pos, self._register, channel_ids, lo, hi)
            if indexes:  # records that the index points at but that are no messages (where no CRC tells)
                listed = sum(int(np.count_nonzero((e[:, 0] >= lo) & (e[:, 0] < hi))) for c, e in indexes.items()
                             if channel_ids is None or c in channel_ids)
                missing = max(listed - len(block), 0)
        return block if len(block) else None, missing

    # --- iteration -------------------------------------------------------------------------------

    def _next_chunk(self, pos):
        """The offset of the first known chunk at or after ``pos``, None if there is none."""
        k = bisect.bisect_left(self._chunk_offsets, pos)
        return self._chunk_offsets[k] if k < len(self._chunk_offsets) else None

    def blocks(self, channel_ids=None, start_ns=None, end_ns=None, skip_errors=False, on_skip=None):
        """Yield a Block per chunk / lone message holding selected messages, in file order.

        ``channel_ids``: a set, or None for all; times select start_ns <= log time < end_ns.
        """
        lo = 0 if start_ns is None else start_ns
        hi = 2**64 if end_ns is None else end_ns
        pos, walked = self.data_start, []
        while pos < self.data_end:
            sound_end, gap = None, self._gaps.get(pos)
            try:
                if gap is not None:
                    raise CorruptRecord(gap[1], pos)
                op, length, end = self._extent(pos, self.data_end)
                self._check_unknown(op, walked, pos, self.data_end)
                next_chunk = self._next_chunk(pos)
                if next_chunk == pos and op != Op.CHUNK:
                    raise CorruptRecord(f"the chunk index points here, but the record has opcode {op:#04x}", pos)
                while next_chunk is not None and pos < next_chunk < end:
                    if is_chunk(self._read, next_chunk, self.data_end):
                        raise CorruptRecord(f"a record of {length} bytes overlaps the chunk at {next_chunk}", pos)
                    self._chunk_offsets.remove(next_chunk)  # the index is damaged, not the record
                    next_chunk = self._next_chunk(pos)
                if op == Op.DATA_END:
                    return
                if op == Op.CHUNK:
                    walked = []
                    head = chunk_header(self._read, pos, length)
                    sound_end = end
                    block, missing = self._chunk_block(pos, head, channel_ids, lo, hi)
                    if missing:
                        damage = BagError(f"chunk: its records hold {missing} fewer messages than its message "
                                          f"index lists", file=self.path, topic=self.chunk_topics(pos), offset=pos)
                        if not skip_errors:
                            raise damage
                        on_skip(Skipped(self.path, pos, damage.topic, missing, damage.what))
                    if block is not None:
                        yield block
                elif op == Op.MESSAGE:
                    content = self._read(pos + RECORD_HEADER.size, length)
                    if length < MESSAGE_PREFIX:
                        raise CorruptRecord(f"message record too short ({length} bytes)", pos)
                    channel_id, _, log_time, _ = MESSAGE_FIELDS.unpack_from(content)
                    if (channel_ids is None or channel_id in channel_ids) and lo <= log_time < hi:
                        yield Block.of(content, pos, False, [(channel_id, log_time, MESSAGE_PREFIX, length, 0)])
                elif op in (Op.SCHEMA, Op.CHANNEL):
                    self._register(op, self._read(pos + RECORD_HEADER.size, length))
            except _ERRORS as e:
                topic = self.chunk_topics(pos)
                if not skip_errors:
                    raise BagError(str(e), file=self.path, topic=topic, offset=pos) from None
                if sound_end is not None:  # what follows may still show that its length is damaged
                    resume, walked = sound_end, [pos]
                elif gap is not None:
                    resume, walked = gap[0], []
                else:
                    limit = self._next_chunk(pos + 1)
                    resume = self._resync(walked, pos, self.data_end if limit is None else limit)[1]
                    resume, walked = limit if resume is None else resume, []
                on_skip(Skipped(self.path, pos, topic, self.chunk_message_count(pos, channel_ids), str(e)))
                if resume is None:
                    return
                pos = resume
                continue
            walked.append(pos)
            pos = end
