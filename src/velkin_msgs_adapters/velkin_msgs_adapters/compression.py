"""MCAP chunk compression: "zstd", "lz4" (LZ4 frame format) or "" (none).

Decompression is bounded by the size the chunk declares: a frame whose header declares another
content size, or that would produce more, is refused before anything that large is allocated
(a corrupt frame header would otherwise make the decompressor allocate whatever it claims).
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


def _check_declared(name, declared, size):
    if declared and declared != size:
        raise ValueError(f"{name} frame header declares {declared} bytes, the chunk {size}")


def decompress(name, data, size):
    """Decompress a chunk's records of ``size`` bytes; unknown names and bad data raise ValueError."""
    if name == "":
        return bytes(data)
    try:
        if name == "zstd":
            _check_declared(name, zstandard.get_frame_parameters(data).content_size, size)
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        if name == "lz4":
            _check_declared(name, lz4.frame.get_frame_info(data)["content_size"], size)
            return lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=size + 1)
    except (zstandard.ZstdError, RuntimeError) as e:
        raise ValueError(f"{name} decompression failed: {e}") from None
    raise ValueError(f"unknown chunk compression {name!r} (supported: zstd, lz4, none)")
