"""Where reading resumes after a damaged range of an MCAP file: the next offset at which a Chunk
record, or in a file without chunks a Message record, plausibly begins.

A Chunk record is recognised by its layout (https://mcap.dev/spec): opcode 0x06, then a content
length that is exactly its fixed fields, a compression name velkin reads and the records length
the record declares, ending inside the data. A Message record: opcode 0x05, a length of at least
its 22 bytes of fields, a known channel, and right after it the opcode of another record or the end
of the data. Candidates are tested with numpy, a window of the file at a time; only damaged files
are ever searched.
"""

import numpy as np

from .compression import NAMES
from .mcap_records import CHUNK_FIELDS, MESSAGE_FIELDS, OPCODES, RECORD_HEADER, Op

_WINDOW = 1 << 20
_NAME_AT = RECORD_HEADER.size + CHUNK_FIELDS.size + 4  # the compression name, after its uint32 length
_CHUNK_PREFIX = max(_NAME_AT + len(name) + 8 for name in NAMES)  # up to the records length


def _uint(arr, at, nbytes):
    """The little-endian unsigned integers of ``nbytes`` bytes at the offsets ``at`` of arr."""
    return arr[at[:, None] + np.arange(nbytes)].copy().view(f"<u{nbytes}")[:, 0]


def _room(base, at, end):
    """(uint64) content bytes that fit between the record headers at window offsets ``at`` and ``end``."""
    return np.maximum(end - base - RECORD_HEADER.size - at, 0).astype(np.uint64)


def _chunks(arr, base, end):
    """Window offsets of the plausible Chunk records in arr, the file's bytes from offset ``base``."""
    found = []
    for name in NAMES:
        fixed = _NAME_AT + len(name) + 8 - RECORD_HEADER.size  # content bytes before the records
        at = np.flatnonzero(arr[:max(len(arr) - _CHUNK_PREFIX + 1, 0)] == Op.CHUNK)
        at = at[_uint(arr, at + _NAME_AT - 4, 4) == len(name)]
        if name:
            at = at[np.all(arr[at[:, None] + _NAME_AT + np.arange(len(name))] == np.frombuffer(name.encode(), np.uint8),
                           axis=1)]
        length = _uint(arr, at + 1, 8)
        records = _uint(arr, at + _NAME_AT + len(name), 8)
        found.append(at[(length >= fixed) & (length - fixed == records) & (length <= _room(base, at, end))])
    return np.sort(np.concatenate(found))


def _messages(arr, base, end, channels, read):
    """Window offsets of the plausible Message records on ``channels`` in arr (see _chunks)."""
    at = np.flatnonzero(arr[:max(len(arr) - RECORD_HEADER.size - 2 + 1, 0)] == Op.MESSAGE)
    length = _uint(arr, at + 1, 8)
    ok = (length >= MESSAGE_FIELDS.size) & (length <= _room(base, at, end))
    ok &= np.isin(_uint(arr, at + RECORD_HEADER.size, 2), np.fromiter(channels, np.uint16))
    for k, n in zip(at[ok].tolist(), length[ok].tolist()):
        after = base + k + RECORD_HEADER.size + n
        if after == end or read(after, 1)[0] in OPCODES:
            return np.array([k])
    return at[:0]


def find_record(read, start, end, channels=None, before=None):
    """File offset of the first plausible Chunk record (or, given channel ids, Message record on one
    of them) at or after ``start`` and before ``before`` (default: ``end``) that ends by ``end``;
    None if there is none. ``read(offset, n)`` returns the file's bytes."""
    pos, before = start, end if before is None else min(before, end)
    while pos < before:
        arr = np.frombuffer(read(pos, min(_WINDOW + _CHUNK_PREFIX, end - pos)), np.uint8)
        hits = [_chunks(arr, pos, end)]
        if channels:
            hits.append(_messages(arr, pos, end, channels, read))
        first = min((int(h[0]) for h in hits if len(h)), default=None)
        if first is not None and first < _WINDOW:
            return pos + first if pos + first < before else None
        pos += _WINDOW
    return None


def is_chunk(read, pos, end):
    """Whether a plausible Chunk record begins at file offset ``pos`` (and ends by ``end``)."""
    hits = _chunks(np.frombuffer(read(pos, min(_CHUNK_PREFIX, end - pos)), np.uint8), pos, end)
    return len(hits) > 0 and hits[0] == 0
