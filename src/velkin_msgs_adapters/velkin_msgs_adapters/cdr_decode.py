"""CDR bytes -> rclpy message objects, faster than rclpy's deserialize_message (format: cdr_types).

Objects are built as rclpy's setters build them (numpy arrays for fixed numeric arrays,
array.array for numeric sequences, lists otherwise), stored straight into the classes' slots
(``_<field>``) by a function generated per type; the tests compare every result with
deserialize_message, which ``decoder(cls)`` falls back to for types, encapsulations or (big-endian)
hosts this module does not cover.
"""

import array
import os
import struct

import numpy as np
from rosidl_parser import definition as idl

from .cdr_types import (
    BASIC,
    CDR_LE,
    LITTLE_ENDIAN_HOST,
    NUMPY,
    SEQUENCES,
    STRINGS,
    U32,
    CdrError,
    Unsupported,
    attributes,
    nested_class,
    plan,
    run_struct,
    slots_and_types,
)

_CHECK_FIELDS = os.environ.get("ROS_PYTHON_CHECK_FIELDS", "") == "1"  # rclpy's default for new messages
_unpack_u32 = U32.unpack_from


def _string(buf, pos):
    """A CDR string at ``pos``: uint32 length including the NUL, then the bytes."""
    pos = (pos + 3) & -4
    (n,) = _unpack_u32(buf, pos)
    pos += 4
    end = pos + n
    if end > len(buf):
        raise CdrError(f"string of {n} bytes at body offset {pos} runs past the end ({len(buf)} bytes)")
    if n == 0:
        return "", pos
    try:
        return str(buf[pos:end - 1], "utf-8"), end
    except UnicodeDecodeError as e:
        raise CdrError(f"string at body offset {pos} is not UTF-8: {e}") from None


def _count(buf, pos, size):
    """(n, start, end) of a sequence of n elements of ``size`` bytes whose count is at ``pos``."""
    pos = (pos + 3) & -4
    (n,) = _unpack_u32(buf, pos)
    pos += 4
    if n and size > 1:
        pos = (pos + size - 1) & -size
    end = pos + n * size
    if end > len(buf):
        raise CdrError(f"sequence of {n} x {size} bytes at body offset {pos} runs past the end ({len(buf)} bytes)")
    return n, pos, end


def _basic_reader(typename, count=None):
    """Reader of one basic value, or of a fixed array of ``count`` (numpy if numeric, else a list)."""
    if typename not in BASIC:
        raise Unsupported(typename)
    code, size, _ = BASIC[typename]
    fmt = struct.Struct(f"<{count or 1}{code}")
    unpack, mask = fmt.unpack_from, -size
    if count is None:
        def read(buf, pos):
            pos = (pos + size - 1) & mask
            return unpack(buf, pos)[0], pos + size

        return read
    if typename in NUMPY:
        dtype = np.dtype(NUMPY[typename])

        def read(buf, pos):
            pos = (pos + size - 1) & mask
            if pos + fmt.size > len(buf):
                raise CdrError(f"{typename}[{count}] at body offset {pos} runs past the end ({len(buf)} bytes)")
            return np.frombuffer(buf, dtype, count, pos).copy(), pos + fmt.size

        return read

    def read(buf, pos):
        pos = (pos + size - 1) & mask
        return list(unpack(buf, pos)), pos + fmt.size

    return read


def _string_sequence_reader():
    """Reader of a string[]; the previous encoding and value are kept, as joint names repeat."""
    last = [b"", []]

    def read(buf, pos):
        pos = (pos + 3) & -4
        raw, values = last
        end = pos + len(raw)
        if raw and buf[pos:end] == raw:
            return list(values), end
        n, p, _ = _count(buf, pos, 1)
        out = []
        for _ in range(n):
            value, p = _string(buf, p)
            out.append(value)
        last[:] = [bytes(buf[pos:p]), out]
        return list(out), p

    return read


def _basic_sequence_reader(typename):
    if typename not in BASIC:
        raise Unsupported(typename)
    code, size, typecode = BASIC[typename]
    if typecode is None:  # bool, octet: lists of bool / 1-byte bytes
        def read(buf, pos):
            n, pos, end = _count(buf, pos, size)
            return list(struct.unpack_from(f"<{n}{code}", buf, pos)), end

        return read
    mask = -size

    def read(buf, pos):  # _count inlined: the hot path of float64[] fields
        pos = (pos + 3) & -4
        (n,) = _unpack_u32(buf, pos)
        pos = (pos + 4 + size - 1) & mask if n else pos + 4
        end = pos + n * size
        if end > len(buf):
            raise CdrError(f"sequence of {n} x {size} bytes at body offset {pos} runs past the end ({len(buf)} bytes)")
        values = array.array(typecode)
        values.frombytes(buf[pos:end])
        return values, end

    return read


def _repeat(element, count_at):
    """Reader of elements read one by one: count_at(buf, pos) -> (n, pos)."""
    def read(buf, pos):
        n, pos = count_at(buf, pos)
        out = []
        for _ in range(n):
            value, pos = element(buf, pos)
            out.append(value)
        return out, pos

    return read


def _sequence_count(buf, pos):
    n, pos, _ = _count(buf, pos, 1)
    if n > len(buf) - pos:  # every element takes at least one byte
        raise CdrError(f"sequence count {n} at body offset {pos} exceeds the {len(buf) - pos} bytes left")
    return n, pos


def _element_reader(t):
    """Reader (buf, pos) -> (value, pos) of one value of IDL type ``t`` (no arrays of arrays in ROS 2)."""
    if isinstance(t, idl.BasicType):
        return _basic_reader(t.typename)
    if isinstance(t, STRINGS):
        return _string
    if isinstance(t, idl.NamespacedType):
        return _struct_reader(nested_class(t))
    if isinstance(t, idl.Array):
        if isinstance(t.value_type, idl.BasicType):
            return _basic_reader(t.value_type.typename, t.size)
        return _repeat(_element_reader(t.value_type), lambda buf, pos: (t.size, pos))
    if isinstance(t, SEQUENCES):
        if isinstance(t.value_type, STRINGS):
            return _string_sequence_reader()
        if isinstance(t.value_type, idl.BasicType):
            return _basic_sequence_reader(t.value_type.typename)
        return _repeat(_element_reader(t.value_type), _sequence_count)
    raise Unsupported(type(t).__name__)


def _run_reader(types):
    """Reader of consecutive same-size basic fields: one aligned unpack for all of them."""
    fmt, size = run_struct(types)
    unpack, total = fmt.unpack_from, fmt.size

    def read(buf, pos):
        pos = (pos + size - 1) & -size
        return unpack(buf, pos), pos + total

    return read


_STRUCTS = {}


def _struct_reader(cls):
    """Reader of a whole message of class ``cls`` (memoised; raises Unsupported)."""
    if cls in _STRUCTS:
        return _STRUCTS[cls]
    slots, types = slots_and_types(cls)
    env = {"new": cls.__new__, "cls": cls, "check": _CHECK_FIELDS}
    lines = ["def read(buf, pos):", "    obj = new(cls)", "    obj._check_fields = check"]
    if not slots:  # an empty message is encoded as one placeholder byte
        lines.append("    pos += 1")
    # Straight-line slot assignments: a loop over the plan would cost twice as much per message.
    for k, (targets, reader) in enumerate(plan(slots, types, _run_reader, _element_reader)):
        env[f"r{k}"] = reader
        lines.append(f"    {attributes('obj', targets)}, pos = r{k}(buf, pos)")
    lines.append("    return obj, pos")
    exec("\n".join(lines), env)
    _STRUCTS[cls] = env["read"]
    return env["read"]


def _rclpy_decode(data, cls):
    from rclpy.serialization import deserialize_message  # imported on the first fallback: the covered types need no rclpy

    try:
        return deserialize_message(bytes(data), cls)
    except Exception as e:  # rclpy raises RMWError (a RuntimeError) or TypeError on bad input
        raise CdrError(f"deserialize_message failed: {e}") from None


def decoder(cls):
    """A function CDR bytes -> message of ``cls`` that raises CdrError on bytes that do not parse.

    Little-endian plain CDR of covered types is decoded here; anything else by deserialize_message.
    """
    try:
        if not LITTLE_ENDIAN_HOST:
            raise Unsupported("a big-endian host")
        reader = _struct_reader(cls)
    except Unsupported:
        return lambda data: _rclpy_decode(data, cls)

    def decode(data):
        view = memoryview(data)
        if len(view) < 4:
            raise CdrError(f"{len(view)} bytes is shorter than the 4-byte CDR encapsulation header")
        if view[:2] != CDR_LE:
            return _rclpy_decode(view, cls)
        try:
            return reader(view[4:], 0)[0]
        except struct.error as e:
            raise CdrError(f"truncated: {e}") from None

    return decode
