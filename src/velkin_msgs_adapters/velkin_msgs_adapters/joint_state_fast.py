"""Many serialized sensor_msgs/JointState straight into numpy arrays, without message objects.

A JointState in little-endian CDR is: stamp (int32 sec, uint32 nanosec), frame_id (string), name
(string[]), then position, velocity, effort (float64[]: uint32 count, 8-byte aligned doubles).
Messages of a recording nearly always share one layout (same frame_id length, names and counts),
so the bytes that fix the layout are parsed once per distinct layout (a "template") and every
message matching it is decoded by vectorised gathers. Messages in another encapsulation fall back
to the general decoder. The tests check the result against deserialize_message.
"""

import struct
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import JointState
from velkin_core.errors import VelkinError

from .byte_rows import byte_rows
from .cdr_decode import decoder
from .cdr_types import CDR_LE, CdrError
from .joint_state import FIELDS, joint_state_to_arrays, name_index

_U32 = struct.Struct("<I")
_MAX_TEMPLATES = 64  # distinct layouts per call before the rest is decoded one by one
_decode_message = decoder(JointState)


@dataclass
class JointStateArrays:
    """Decoded messages ``kept`` (indices into the input) and those rejected (``errors``).

    ``stamp_ns`` (K,) header stamps; ``position`` (K, n); ``velocity``/``effort`` (K, n) or None
    when no message has them (NaN rows for messages without them); ``names`` the n joint names.
    """

    names: tuple
    kept: np.ndarray
    stamp_ns: np.ndarray
    position: np.ndarray
    velocity: object
    effort: object
    errors: list  # (input index, reason)


@dataclass
class _Layout:
    names: tuple
    counts: tuple  # position, velocity, effort
    offsets: tuple  # of each array's first double, from the message start
    signature: tuple  # (begin, end) byte ranges, from the message start, that fix the layout


def _layout(buf, start, end):
    """Parse the layout of the JointState encoded in buf[start:end] (CdrError when it does not parse)."""
    body = start + 4
    size = end - body
    sig = []

    def u32(p):
        p = (p + 3) & -4
        if p + 4 > size:
            raise CdrError(f"cut off at body offset {p} of {size} bytes")
        sig.extend(range(body + p - start, body + p - start + 4))
        return _U32.unpack_from(buf, body + p)[0], p + 4

    frame_len, p = u32(8)
    p += frame_len
    n, p = u32(p)
    if n > size:
        raise CdrError(f"name count {n} exceeds the message size")
    names = []
    for _ in range(n):
        length, p = u32(p)
        if length == 0 or p + length > size:
            raise CdrError(f"joint name of {length} bytes at body offset {p} does not fit")
        sig.extend(range(body + p - start, body + p - start + length))
        try:
            names.append(bytes(buf[body + p:body + p + length - 1]).decode("utf-8"))
        except UnicodeDecodeError:
            raise CdrError(f"joint name at body offset {p} is not UTF-8") from None
        p += length
    counts, offsets = [], []
    for field in FIELDS:
        count, p = u32(p)
        if count:
            p = (p + 7) & -8
        if p + 8 * count > size:
            raise CdrError(f"{field} of {count} values at body offset {p} runs past the end")
        counts.append(count)
        offsets.append(body + p - start)
        p += 8 * count
    return _Layout(tuple(names), tuple(counts), tuple(offsets), _ranges(sig))


def _ranges(offsets):
    """Increasing byte offsets as (begin, end) ranges, joined across gaps of up to 3 bytes: the alignment padding
    before a CDR u32, which writers fill with zeros (a message padded otherwise only gets a template of its own)."""
    ranges = []
    for o in offsets:
        if ranges and o - ranges[-1][1] <= 3:
            ranges[-1][1] = o + 1
        else:
            ranges.append([o, o + 1])
    return tuple((b, e) for b, e in ranges)


def _matching(rows, template, signature):
    """(K,) bool: the rows (K, length) that equal the template bytes (length,) on every signature range."""
    out = np.ones(len(rows), dtype=bool)
    for b, e in signature:
        out &= np.all(rows[:, b:e] == template[b:e], axis=1)
    return out


def _doubles(rows, offset, count):
    return np.ascontiguousarray(rows[:, offset:offset + 8 * count]).view("<f8")


def _check(layout, out_names):
    """Column indices of ``out_names`` in the layout's order, after validating its counts."""
    n = len(layout.names)
    if layout.counts[0] != n:
        raise VelkinError(f"JointState: position has {layout.counts[0]} values for {n} names")
    for field, count in zip(FIELDS[1:], layout.counts[1:]):
        if count not in (0, n):
            raise VelkinError(f"JointState: {field} has {count} values for {n} names (one per name or none)")
    return name_index(layout.names, out_names)


def decode_joint_states(buf, starts, ends, joint_names=None):
    """Decode the JointStates at buf[starts[i]:ends[i]] into JointStateArrays.

    ``joint_names`` selects and orders the columns by name (extra joints ignored); None takes the
    first message's names. A message that does not parse, has mismatched lengths, lacks a joint
    or carries a non-finite value is left out and listed in ``errors`` with the reason.
    """
    arr = np.frombuffer(buf, np.uint8)
    starts = np.asarray(starts, dtype=np.int64)
    ends = np.asarray(ends, dtype=np.int64)
    total = len(starts)
    names = None if joint_names is None else tuple(joint_names)
    pieces, errors = [], []
    pending = np.arange(total)
    little = np.zeros(total, dtype=bool)
    ok_len = ends - starts >= 4
    little[ok_len] = (arr[starts[ok_len]] == CDR_LE[0]) & (arr[starts[ok_len] + 1] == CDR_LE[1])
    others = pending[~little]
    pending = pending[little]
    templates = 0
    while len(pending) and templates < _MAX_TEMPLATES:
        i0 = pending[0]
        templates += 1
        try:
            layout = _layout(buf, starts[i0], ends[i0])
        except CdrError as e:
            errors.append((int(i0), f"CDR does not parse: {e}"))
            pending = pending[1:]
            continue
        length = ends[i0] - starts[i0]
        same = np.flatnonzero(ends[pending] - starts[pending] == length)  # positions in pending
        rows = byte_rows(arr, starts[pending[same]], length)
        matches = _matching(rows, arr[starts[i0]:ends[i0]], layout.signature)
        if not matches.all():
            rows, same = rows[matches], same[matches]
        match = pending[same]
        rest = np.ones(len(pending), dtype=bool)
        rest[same] = False
        pending = pending[rest]
        if names is None:
            names = layout.names
        try:
            cols = _check(layout, names)
        except VelkinError as e:
            errors.extend((int(i), str(e)) for i in match)
            continue
        sec = np.ascontiguousarray(rows[:, 4:8]).view("<i4")[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(rows[:, 8:12]).view("<u4")[:, 0].astype(np.int64)
        values = [_doubles(rows, offset, count)[:, cols] if count else None
                  for count, offset in zip(layout.counts, layout.offsets)]
        pieces.append((match, sec * 1_000_000_000 + nsec, values))
    for i in np.concatenate([others, pending]).astype(np.int64):
        try:  # another encapsulation, or beyond the template limit: one at a time
            msg = _decode_message(bytes(buf[starts[i]:ends[i]]))
            if names is None:
                names = tuple(msg.name)
            values = list(joint_state_to_arrays(msg, names))
        except (CdrError, VelkinError) as e:
            errors.append((int(i), str(e)))
            continue
        stamp_ns = np.array([msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec])
        pieces.append((np.array([i]), stamp_ns, [None if v is None else v[None, :] for v in values]))
    return _assemble(pieces, errors, names or ())


def _assemble(pieces, errors, names):
    """Stack the decoded pieces in input order; drop (and list) messages with non-finite values."""
    n = len(names)
    if not pieces:
        errors.sort()
        return JointStateArrays(tuple(names), np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, n)),
                                None, None, errors)
    if len(pieces) == 1:  # one layout: in input order already, every message has the fields it has
        kept, stamp_ns, fields = pieces[0]
        present = [None if v is None else np.ones(len(kept), dtype=bool) for v in fields]
    else:
        kept, stamp_ns, fields, present = _stack(pieces, n)
    bad = np.zeros(len(kept), dtype=bool)
    for field, values, has in zip(FIELDS, fields, present):
        if values is None:
            continue
        rows = np.nonzero(has & ~np.isfinite(values).all(axis=1) & ~bad)[0]
        for row in rows:
            j = int(np.argmax(~np.isfinite(values[row])))
            errors.append((int(kept[row]), f"JointState: {field} of joint {names[j]!r} is {values[row, j]}"))
        bad[rows] = True
    if bad.any():
        good = ~bad
        kept, stamp_ns = kept[good], stamp_ns[good]
        fields = [None if v is None else v[good] for v in fields]
    errors.sort()
    return JointStateArrays(tuple(names), kept, stamp_ns, fields[0], fields[1], fields[2], errors)


def _stack(pieces, n):
    """(kept, stamp_ns, fields, present) of several pieces, in input order: a field's rows are NaN (and not
    present) for the pieces without it; a field no piece has is None."""
    kept = np.concatenate([p[0] for p in pieces])
    order = np.argsort(kept, kind="stable")
    kept = kept[order]
    stamp_ns = np.concatenate([p[1] for p in pieces])[order]
    fields, present = [], []
    for f in range(3):
        has = [p[2][f] is not None for p in pieces]
        if f and not any(has):
            fields.append(None)
            present.append(None)
            continue
        fields.append(np.concatenate([v if v is not None else np.full((len(p[0]), n), np.nan)
                                      for p, v in ((p, p[2][f]) for p in pieces)])[order])
        present.append(np.concatenate([np.full(len(p[0]), h) for p, h in zip(pieces, has)])[order])
    return kept, stamp_ns, fields, present


def joint_states_from_bytes(messages, joint_names=None):
    """decode_joint_states over a list of serialized JointStates."""
    lengths = np.array([len(m) for m in messages], dtype=np.int64)
    ends = np.cumsum(lengths)
    return decode_joint_states(b"".join(messages), ends - lengths, ends, joint_names)
