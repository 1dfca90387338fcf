"""Bag write/read throughput of velkin_msgs_adapters against rosbags, measured in the same run.

Work: N sensor_msgs/JointState messages of a 6-joint arm (names, positions, velocities, efforts)
in a zstd-chunked rosbag2 MCAP bag.

- write: message objects -> bag (ours: BagWriter.write(rclpy msg), i.e. velkin's CDR encoder +
  mcap's Writer; rosbags: serialize_cdr + Writer.write of its own message objects);
- read: bag -> message objects (ours: BagReader.messages(); rosbags: AnyReader.messages() +
  deserialize), both reading the same bag;
- fast path: bag -> numpy arrays t, q, qdot, effort (ours: read_joint_states; baseline: rosbags
  read + deserialize + stacking), and the in-memory CDR decode alone (joint_states_from_bytes).

Each figure is the best of --repeat runs. Targets (issue 5): >= 50,000 msg/s write and read
through the general path, >= 200,000 msg/s for the fast JointState path.

    python benchmarks/bench_bag_io.py [--quick] [-n N] [--repeat R]
"""

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from velkin_msgs_adapters.bag_reader import BagReader, read_joint_states
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_msgs_adapters.cdr_encode import encoder
from velkin_msgs_adapters.joint_state import arrays_to_joint_state
from velkin_msgs_adapters.joint_state_fast import joint_states_from_bytes

TYPE = "sensor_msgs/msg/JointState"
NAMES = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
TARGET_GENERAL = 50_000
TARGET_FAST = 200_000


def best_rate(n, repeat, run):
    """Messages per second of the fastest of ``repeat`` calls of run(k) (k: the repetition)."""
    best = float("inf")
    for k in range(repeat):
        t = time.perf_counter()
        run(k)
        best = min(best, time.perf_counter() - t)
    return n / best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run: 5,000 messages, one repetition")
    parser.add_argument("-n", type=int, default=100_000, help="messages (default 100,000)")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    n, repeat = (5_000, 1) if args.quick else (args.n, args.repeat)
    os.environ.setdefault("AMENT_PREFIX_PATH", os.sys.prefix)

    rng = np.random.default_rng(0)
    q, qd, tau = rng.normal(size=(3, n, len(NAMES)))
    t0 = 1_700_000_000_000_000_000
    stamps = [t0 + k * 1_000_000 for k in range(n)]
    ours = [arrays_to_joint_state(NAMES, q[k], qd[k], tau[k], stamp=stamps[k]) for k in range(n)]
    typestore = get_typestore(Stores.ROS2_JAZZY)
    encode = encoder(JointState)
    theirs = [typestore.deserialize_cdr(encode(m), TYPE) for m in ours]

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)

        def write_ours(k):
            with BagWriter(tmp / f"ours_{k}", chunk_interval=None) as bag:
                bag.add_topic("/joint_states", TYPE)
                for m, t in zip(ours, stamps):
                    bag.write("/joint_states", m, t)

        def write_rosbags(k):
            bag = Writer(tmp / f"rosbags_{k}", version=9, storage_plugin=StoragePlugin.MCAP)
            bag.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)  # zstd chunks, as ours
            with bag:
                conn = bag.add_connection("/joint_states", TYPE, typestore=typestore)
                for m, t in zip(theirs, stamps):
                    bag.write(conn, t, typestore.serialize_cdr(m, TYPE))

        w_ours = best_rate(n, repeat, write_ours)
        w_rosbags = best_rate(n, repeat, write_rosbags)
        bag_path = tmp / "ours_0"

        def read_ours(_):
            with BagReader(bag_path) as bag:
                for _topic, _t, _msg in bag.messages():
                    pass

        def read_rosbags(_):
            with AnyReader([bag_path], default_typestore=typestore) as bag:
                for conn, _t, raw in bag.messages():
                    bag.deserialize(raw, conn.msgtype)

        def arrays_rosbags(_):
            rows = []
            with AnyReader([bag_path], default_typestore=typestore) as bag:
                for conn, _t, raw in bag.messages():
                    m = bag.deserialize(raw, conn.msgtype)
                    rows.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.position, m.velocity, m.effort))
            return np.array([r[0] for r in rows]), np.stack([r[1] for r in rows]), np.stack([r[2] for r in rows])

        r_ours = best_rate(n, repeat, read_ours)
        r_rosbags = best_rate(n, repeat, read_rosbags)
        fast = best_rate(n, repeat, lambda _: read_joint_states(bag_path))
        fast_rosbags = best_rate(n, repeat, arrays_rosbags)
        data = [encode(m) for m in ours]
        decode = best_rate(n, repeat, lambda _: joint_states_from_bytes(data, NAMES))
        check = read_joint_states(bag_path)
        assert np.array_equal(check["q"], q) and np.array_equal(check["effort"], tau)

    def verdict(rate, target):
        if args.quick:
            return "smoke run; the target is for full runs:"
        return "meets" if rate >= target else "BELOW"

    print(f"bench_bag_io: {n:,} {TYPE} ({len(NAMES)} joints), zstd chunks, best of {repeat}")
    print(f"  write   ours {w_ours:11,.0f} msg/s   rosbags {w_rosbags:11,.0f} msg/s   ratio {w_ours / w_rosbags:5.2f}x"
          f"   ({verdict(w_ours, TARGET_GENERAL)} target {TARGET_GENERAL:,})")
    print(f"  read    ours {r_ours:11,.0f} msg/s   rosbags {r_rosbags:11,.0f} msg/s   ratio {r_ours / r_rosbags:5.2f}x"
          f"   ({verdict(r_ours, TARGET_GENERAL)} target {TARGET_GENERAL:,})")
    print(f"  arrays  ours {fast:11,.0f} msg/s   rosbags {fast_rosbags:11,.0f} msg/s   ratio {fast / fast_rosbags:5.2f}x"
          f"   ({verdict(fast, TARGET_FAST)} target {TARGET_FAST:,}; read_joint_states vs read+deserialize+stack)")
    print(f"  fast JointState CDR decode alone (in memory): {decode:,.0f} msg/s"
          f"   ({verdict(decode, TARGET_FAST)} target {TARGET_FAST:,}; {decode / r_ours:.1f}x our general read)")


if __name__ == "__main__":
    main()
