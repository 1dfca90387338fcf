"""MCAP record layouts (https://mcap.dev/spec, major version 0), parsed for velkin's reader.

Every record is ``<opcode u8><content length u64><content>``, little-endian; a String is a uint32
byte length then UTF-8, a Map a uint32 byte length then key/value pairs, Bytes in Schema a uint32
length, the records of a Chunk a uint64 length. Parsers take a record's content and raise
McapFormatError when it is too short or inconsistent. (Files are written by the mcap library's
Writer; see bag_writer.)
"""

import struct
from dataclasses import dataclass, field
from enum import IntEnum

MAGIC = b"\x89MCAP0\r\n"
RECORD_HEADER = struct.Struct("<BQ")
MESSAGE_FIELDS = struct.Struct("<HIQQ")
MESSAGE_INDEX_FIELDS = struct.Struct("<HI")  # channel_id, byte length of the (log_time, offset) entries
CHUNK_FIELDS = struct.Struct("<QQQI")  # message_start_time, message_end_time, uncompressed_size, crc
FOOTER_CONTENT = struct.Struct("<QQI")
FOOTER_SIZE = RECORD_HEADER.size + FOOTER_CONTENT.size  # 29; then the 8 magic bytes


class Op(IntEnum):
    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    ATTACHMENT = 0x09
    ATTACHMENT_INDEX = 0x0A
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


OPCODES = frozenset(op.value for op in Op)


class McapFormatError(ValueError):
    """A record whose content does not match its layout."""


class CorruptRecord(Exception):
    """A record that cannot be read, at file offset ``offset``."""

    def __init__(self, what, offset):
        super().__init__(what)
        self.offset = offset


# --- parsing --------------------------------------------------------------------------------------


class Cursor:
    """Sequential reads from a record's content."""

    def __init__(self, buf, pos=0, end=None):
        self.buf, self.pos = buf, pos
        self.end = len(buf) if end is None else end

    def take(self, n, what):
        if n < 0 or self.pos + n > self.end:
            raise McapFormatError(f"{what} needs {n} bytes, the record has {self.end - self.pos} left")
        start = self.pos
        self.pos += n
        return start

    def unpack(self, st, what):
        return st.unpack_from(self.buf, self.take(st.size, what))

    def u16(self, what):
        return self.unpack(_U16, what)[0]

    def u32(self, what):
        return self.unpack(_U32, what)[0]

    def u64(self, what):
        return self.unpack(_U64, what)[0]

    def raw(self, n, what):
        start = self.take(n, what)
        return bytes(self.buf[start:start + n])

    def string(self, what):
        try:
            return self.raw(self.u32(what), what).decode("utf-8")
        except UnicodeDecodeError:
            raise McapFormatError(f"{what} is not UTF-8") from None

    def string_map(self, what):
        n = self.u32(what)
        start = self.take(n, what)
        sub = Cursor(self.buf, start, start + n)
        out = {}
        while sub.pos < sub.end:
            k = sub.string(f"{what} key")
            out[k] = sub.string(f"{what} value")
        return out

    def u16_u64_map(self, what):
        n = self.u32(what)
        if n % 10:
            raise McapFormatError(f"{what}: {n} bytes is not a whole number of (uint16, uint64) entries")
        start = self.take(n, what)
        return dict(_U16_U64.iter_unpack(self.buf[start:start + n]))


_U16, _U32, _U64, _U16_U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q"), struct.Struct("<HQ")


@dataclass
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


@dataclass
class ChunkIndex:
    start: int
    end: int
    offset: int
    length: int
    message_index_offsets: dict
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass
class Statistics:
    message_count: int = 0
    schema_count: int = 0
    channel_count: int = 0
    attachment_count: int = 0
    metadata_count: int = 0
    chunk_count: int = 0
    start: int = 0
    end: int = 0
    channel_message_counts: dict = field(default_factory=dict)


@dataclass
class ChunkHeader:
    start: int
    end: int
    uncompressed_size: int
    crc: int
    compression: str
    records_offset: int  # of the compressed records, from the start of the record content
    records_size: int


def parse_header(buf):
    c = Cursor(buf)
    return c.string("header profile"), c.string("header library")


def parse_footer(buf):
    if len(buf) < FOOTER_CONTENT.size:
        raise McapFormatError(f"footer content is {len(buf)} bytes, expected {FOOTER_CONTENT.size}")
    return FOOTER_CONTENT.unpack_from(buf)


def parse_schema(buf):
    c = Cursor(buf)
    schema_id = c.u16("schema id")
    name, encoding = c.string("schema name"), c.string("schema encoding")
    return Schema(schema_id, name, encoding, c.raw(c.u32("schema data"), "schema data"))


def parse_channel(buf):
    c = Cursor(buf)
    channel_id, schema_id = c.u16("channel id"), c.u16("channel schema_id")
    topic, encoding = c.string("channel topic"), c.string("channel message_encoding")
    return Channel(channel_id, schema_id, topic, encoding, c.string_map("channel metadata"))


def parse_chunk_header(buf):
    """The fields of a Chunk record's content before its (compressed) records."""
    c = Cursor(buf)
    start, end, usize, crc = c.unpack(CHUNK_FIELDS, "chunk fields")
    compression = c.string("chunk compression")
    size = c.u64("chunk records length")
    return ChunkHeader(start, end, usize, crc, compression, c.pos, size)


def parse_chunk_index(buf):
    c = Cursor(buf)
    start, end, offset, length = (c.u64("chunk index field") for _ in range(4))
    offsets = c.u16_u64_map("chunk index message_index_offsets")
    mi_length = c.u64("chunk index message_index_length")
    compression = c.string("chunk index compression")
    return ChunkIndex(start, end, offset, length, offsets, mi_length, compression,
                      c.u64("chunk index compressed_size"), c.u64("chunk index uncompressed_size"))


def parse_statistics(buf):
    c = Cursor(buf)
    fields = c.unpack(struct.Struct("<QHIIIIQQ"), "statistics fields")
    return Statistics(*fields, c.u16_u64_map("statistics channel_message_counts"))


def parse_message_index(buf):
    """(channel_id, number of entries) of a Message Index record, whose entries fill the rest of it."""
    c = Cursor(buf)
    channel_id, n = c.unpack(MESSAGE_INDEX_FIELDS, "message index fields")
    if n % 16 or n != c.end - c.pos:
        raise McapFormatError(f"message index records: {n} bytes are not the (u64, u64) entries filling the "
                              f"{c.end - c.pos} bytes left in the record")
    return channel_id, n // 16
