"""MCAP chunk compression: "zstd", "lz4" (LZ4 frame format) or "" (none); and the zstd of
rosbag2's per-message and per-file compression modes (read only).

Decompression is bounded by the size the chunk declares: a frame whose header declares another
content size, or that would produce more, is refused before anything that large is allocated
(a corrupt frame header would otherwise make the decompressor allocate whatever it claims). A
declared size is trusted for one allocation only up to a limit the caller gives (the file's size):
beyond it the output grows as decompression actually produces it.
"""

import lz4.frame
import zstandard

from velkin_core.errors import VelkinError

NAMES = ("zstd", "lz4", "")


def check_name(name):
    """The MCAP compression string for a user choice: 'zstd', 'lz4', or None/'none'/'' for none."""
    value = "" if name in (None, "none") else name
    if value not in NAMES:
        raise VelkinError(f"compression: expected 'zstd', 'lz4' or 'none', got {name!r}")
    return value


_UNKNOWN_SIZE = (0, 2**64 - 1)  # how lz4 and zstd frame headers say that they do not record the content size


def _check_declared(name, declared, size):
    if declared not in _UNKNOWN_SIZE and declared != size:
        raise ValueError(f"{name} frame header declares {declared} bytes, the chunk {size}")


def _grown(read, size, step):
    """The output of read(n) calls (at most n bytes each, b'' at the end) up to size + 1 bytes,
    asking for at most ``step`` bytes at a time."""
    out = bytearray()
    while len(out) <= size:
        piece = read(min(step, size + 1 - len(out)))
        if not piece:
            break
        out += piece
    return bytes(out)


def _lz4_reader(data):
    """read(n) over the LZ4 frame ``data``: at most n decompressed bytes a call, b'' at the end."""
    decompressor, pending = lz4.frame.LZ4FrameDecompressor(), [data]

    def read(n):
        if decompressor.eof or (decompressor.needs_input and not pending):
            return b""
        return decompressor.decompress(pending.pop() if pending else b"", max_length=n)
    return read


def decompress_message(data):
    """A message payload of a bag in rosbag2's per-message compression mode (one zstd frame each),
    decompressed as a stream (a corrupt frame header cannot make it allocate what it claims)."""
    try:
        return zstandard.ZstdDecompressor().stream_reader(bytes(data)).read()
    except zstandard.ZstdError as e:
        raise ValueError(f"zstd decompression of the message failed: {e}") from None


def decompress_file(src, dst):
    """Decompress a whole zstd-compressed storage file (rosbag2's file compression mode) from the
    open file ``src`` into the open file ``dst``, streaming."""
    try:
        zstandard.ZstdDecompressor().copy_stream(src, dst)
    except zstandard.ZstdError as e:
        raise ValueError(f"zstd decompression of the file failed: {e}") from None


def decompress(name, data, size, trusted):
    """Decompress a chunk's records of ``size`` bytes; unknown names and bad data raise ValueError.
    A ``size`` above ``trusted`` bytes is not allocated at once: the output grows as it is produced
    (by at most ``trusted`` bytes a step) and stops one byte past ``size``."""
    if name == "":
        return bytes(data)
    try:
        if name == "zstd":
            _check_declared(name, zstandard.get_frame_parameters(data).content_size, size)
            if size <= trusted:
                return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
            return _grown(zstandard.ZstdDecompressor().stream_reader(data).read, size, trusted)
        if name == "lz4":
            _check_declared(name, lz4.frame.get_frame_info(data)["content_size"], size)
            if size <= trusted:
                return lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
            return _grown(_lz4_reader(data), size, trusted)
    except (zstandard.ZstdError, RuntimeError) as e:
        raise ValueError(f"{name} decompression failed: {e}") from None
    raise ValueError(f"unknown chunk compression {name!r} (supported: zstd, lz4, none)")
