"""The plain rosbags read loop, the baseline of `velkin analyze`: rosbags' Reader, deserialize_cdr per message, the
JointState positions picked by name into a numpy array; no kinematics at all.

Imported by bench_analyze (``read_loop``, in process) and run as a script by bench_cli (start-up included, as a user's
script would be: ``python rosbags_loop.py BAG JOINT...``). Imports only numpy and rosbags.
"""

import sys
import time

import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore


def read_loop(bag, names):
    """(wall s, CPU s, messages, positions (N, len(names))) of reading every message of ``bag``."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    names = list(names)
    t0, c0 = time.perf_counter(), time.process_time()
    with Reader(bag) as reader:
        q = np.empty((reader.message_count, len(names)))
        count, idx = 0, None
        for conn, _, raw in reader.messages():
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            if idx is None:
                idx = [msg.name.index(n) for n in names]
            q[count] = msg.position[idx]
            count += 1
    return time.perf_counter() - t0, time.process_time() - c0, count, q[:count]


if __name__ == "__main__":
    print(read_loop(sys.argv[1], sys.argv[2:])[2])
