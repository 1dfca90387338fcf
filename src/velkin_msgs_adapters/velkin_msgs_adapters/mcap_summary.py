"""The summary section of an MCAP file, found through its footer: schemas, channels, chunk indexes
and statistics, CRC-checked when the writer stored a CRC.

Bytes inserted into or deleted from a file before its summary move the summary away from where the
footer says it begins. The Summary Offset records that end at the footer show by how much, so the
summary's schemas and channels are still found; its chunk and message index offsets, which
point into the moved data, are not used then.
"""

import zlib
from dataclasses import dataclass

from . import mcap_records as rec
from .mcap_records import MAGIC, RECORD_HEADER, McapFormatError, Op

NO_FOOTER = "no footer (file truncated or still being written)"
_SUMMARY_OFFSET = RECORD_HEADER.size + 17  # a Summary Offset record: group opcode, start, length
_DATA_RECORDS = frozenset((Op.HEADER, Op.FOOTER, Op.MESSAGE, Op.CHUNK, Op.MESSAGE_INDEX, Op.ATTACHMENT, Op.METADATA,
                           Op.DATA_END))


@dataclass
class Summary:
    start: int  # file offset of the summary section
    crc_checked: bool  # whether the writer stored a CRC of it (which matched)
    schemas: list
    channels: list
    chunk_indexes: list
    statistics: rec.Statistics


def read_summary(read, size, data_start):
    """(why the summary cannot be used or '', Summary or None) of the file of ``size`` bytes whose
    data section begins at ``data_start``; ``read(offset, n)`` returns its bytes. A summary that was
    moved is returned with the reason that its offsets cannot be used."""
    tail = rec.FOOTER_SIZE + len(MAGIC)
    if size < data_start + tail:
        return NO_FOOTER, None
    footer = read(size - tail, tail)
    op, length = RECORD_HEADER.unpack_from(footer)
    if footer[-8:] != MAGIC or op != Op.FOOTER or length != rec.FOOTER_CONTENT.size:
        return NO_FOOTER, None
    summary_start, offsets_start, _ = rec.parse_footer(footer[RECORD_HEADER.size:])
    if summary_start == 0:
        return "no summary section", None
    reason, summary = _summary_at(read, summary_start, footer, size, data_start)
    if not reason:
        return "", summary
    shift = _shift(read, size - tail, offsets_start, data_start)
    moved = _summary_at(read, summary_start + shift, footer, size, data_start)[1] if shift else None
    if moved is None:
        return reason, None
    return (f"the summary begins {shift:+d} bytes from where the footer says (bytes inserted or deleted before "
            f"it moved every offset it holds)"), moved


def _summary_at(read, summary_start, footer, size, data_start):
    """('', Summary) of a summary section beginning at ``summary_start``, or (why not, None)."""
    footer_start = size - len(footer)
    if not data_start <= summary_start <= footer_start:
        return f"the footer points to a summary at {summary_start}, outside the file", None
    summary = read(summary_start, footer_start - summary_start)
    summary_crc = rec.parse_footer(footer[RECORD_HEADER.size:])[2]
    if summary_crc and zlib.crc32(footer[:RECORD_HEADER.size + 16], zlib.crc32(summary)) != summary_crc:
        return "summary CRC mismatch", None
    found = Summary(summary_start, summary_crc != 0, [], [], [], None)
    pos = 0
    try:
        while pos < len(summary):
            if pos + RECORD_HEADER.size > len(summary):
                raise McapFormatError("record header cut off")
            op, length = RECORD_HEADER.unpack_from(summary, pos)
            content = summary[pos + RECORD_HEADER.size:pos + RECORD_HEADER.size + length]
            if len(content) < length:
                raise McapFormatError("record runs into the footer")
            if op in _DATA_RECORDS:  # where the footer points is not the summary
                raise McapFormatError(f"a {Op(op).name} record, which belongs to the data section")
            if op == Op.SCHEMA:
                found.schemas.append(rec.parse_schema(content))
            elif op == Op.CHANNEL:
                found.channels.append(rec.parse_channel(content))
            elif op == Op.CHUNK_INDEX:
                found.chunk_indexes.append(rec.parse_chunk_index(content))
            elif op == Op.STATISTICS:
                found.statistics = rec.parse_statistics(content)
            pos += RECORD_HEADER.size + length
    except McapFormatError as e:
        return f"unreadable summary record at offset {summary_start + pos}: {e}", None
    if found.statistics is None:
        return "the summary has no statistics", None
    if found.statistics.message_count and not found.statistics.channel_message_counts:
        return "the statistics have no per-channel message counts", None
    return "", found


def _shift(read, footer_start, offsets_start, data_start):
    """How far from ``offsets_start`` (where the footer says) the Summary Offset records that end at
    the footer begin; 0 if there are none."""
    pos = footer_start
    while pos - _SUMMARY_OFFSET >= data_start:
        op, length = RECORD_HEADER.unpack(read(pos - _SUMMARY_OFFSET, RECORD_HEADER.size))
        if op != Op.SUMMARY_OFFSET or length != _SUMMARY_OFFSET - RECORD_HEADER.size:
            break
        pos -= _SUMMARY_OFFSET
    return pos - offsets_start if offsets_start and pos < footer_start else 0
