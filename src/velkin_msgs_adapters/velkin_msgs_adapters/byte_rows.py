"""Equal-length byte records of a buffer as one (K, length) uint8 matrix, for vectorised parsing."""

import numpy as np


def byte_rows(arr, starts, length):
    """(len(starts), length) bytes of the uint8 array ``arr`` at the offsets ``starts`` (each record inside ``arr``):
    a read-only view when the offsets are evenly spaced at least ``length`` apart (records of one size back to
    back, as one topic's messages in a chunk), else a gathered copy."""
    if len(starts) > 1:
        stride = int(starts[1] - starts[0])
        if stride >= length and np.all(np.diff(starts) == stride):
            return np.lib.stride_tricks.as_strided(arr[starts[0]:], (len(starts), length), (stride, 1), writeable=False)
    return arr[starts[:, None] + np.arange(length)]
