"""Bag analysis speed: `velkin analyze` end to end against a plain rosbags read loop, and the batched singularity
metrics against Jacobian + numpy SVD; every ratio measured in the same run, median of 3.

    python benchmarks/bench_analyze.py [--quick] [--messages N] [--keep DIR]

Generates a bag of N sensor_msgs/JointState (default 300,000; --quick 50,000) of a UR5e at 500 Hz
(position, velocity and effort of 6 joints, the wrist passing through q5 = 0 every 20 s) with
velkin's BagWriter, then measures:

- velkin: ``velkin analyze BAG --robot ur5e --json --quiet`` in a subprocess (wall time from start to
  exit, imports included; decode + kinematics + metrics + events), and the subprocess's peak RSS;
  also the same analysis in this process (``analyse_bag``: no interpreter start, no imports);
- baseline: a plain rosbags read loop over the same bag, with no kinematics at all: rosbags' Reader,
  deserialize_cdr per message, the positions picked by name into a numpy array;
- batched singularity metrics (issue 10): ``SingularityAnalyzer.metrics`` on N = 100,000 UR5e
  configurations (Jacobians, singular values of J, J_v, J_w, rank, manipulability, condition number,
  class measures) against ``jacobian`` + ``numpy.linalg.svd`` (singular values only).

The analysis is checked once against a per-message computation (core Jacobian + numpy SVD per
message) on the first 5,000 messages, else the comparison would mean nothing.

Targets (issue 10): analyze >= 5x the read loop's messages/s and >= 400,000 messages/s end to end;
batched metrics <= 1 us per configuration.
"""

import argparse
import json
import os
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from velkin_core import jacobian, load_robot
from velkin_core.recording import RecordingAnalyzer
from velkin_core.singularity import SingularityAnalyzer
from velkin_msgs_adapters.bag_writer import BagWriter
from velkin_nodes.analysis.bag import BagOptions, analyse_bag

from rosbags_loop import read_loop

RATE = 500.0
T0_NS = 1_700_000_000_000_000_000
SIGMA = 0.05
REPEATS = 3


def trajectory(k, robot):
    """Joint positions and velocities at sample indices k: sinusoids about a home pose, q5 crossing 0 every 20 s
    between two samples (the phase keeps it off the sample grid)."""
    t = k / RATE
    home = np.array([0.3, -1.2, 1.1, -0.6, 0.0, 0.4])
    amp = np.array([0.8, 0.3, 0.4, 0.5, 0.6, 1.0])
    w = 2 * np.pi / np.array([37.0, 23.0, 29.0, 17.0, 40.0, 11.0])
    phase = np.outer(t, w) + 1e-4
    q = home + amp * np.sin(phase)
    qd = amp * w * np.cos(phase)
    return t, q, qd


def write_bag(path, count, robot):
    """A JointState bag: one message serialized by rclpy as a template, then stamps and values patched in."""
    msg = JointState(
        name=list(robot.joint_names),
        position=[1.0 + i for i in range(6)],
        velocity=[11.0 + i for i in range(6)],
        effort=[21.0 + i for i in range(6)],
    )
    template = bytearray(serialize_message(msg))
    offsets = [template.find(struct.pack("<d", base)) for base in (1.0, 11.0, 21.0)]
    assert all(o > 0 and o % 8 == 4 for o in offsets), offsets  # doubles 8-aligned after the 4-byte CDR header
    pack_stamp, pack6 = struct.Struct("<iI").pack_into, struct.Struct("<6d").pack_into
    with BagWriter(path, compression="zstd", chunk_interval=None) as w:
        w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for start in range(0, count, 100_000):
            k = np.arange(start, min(start + 100_000, count))
            _, q, qd = trajectory(k, robot)
            tau = 5.0 * np.sin(q)
            for i, qi, qdi, taui in zip(k, q, qd, tau):
                ns = T0_NS + int(i * 2_000_000)
                pack_stamp(template, 4, ns // 1_000_000_000, ns % 1_000_000_000)
                for off, values in zip(offsets, (qi, qdi, taui)):
                    pack6(template, off, *values)
                w.write("/joint_states", bytes(template), ns)


def median(runs):
    """The run with the median wall time of a list of (wall, ...) tuples."""
    return sorted(runs, key=lambda r: r[0])[len(runs) // 2]


def run_velkin(bag):
    """(wall seconds, CPU seconds, JSON result, peak RSS bytes) of `velkin analyze` in a subprocess."""
    cmd = [sys.executable, "-m", "velkin_nodes.cli", "analyze", bag, "--robot", "ur5e", "--json", "--quiet"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return wall, cpu, json.loads(out), after.ru_maxrss * 1024


def run_in_process(bag, robot):
    """(wall seconds, CPU seconds, samples) of the analysis of `velkin analyze` in this process (no start-up)."""
    t0, c0 = time.perf_counter(), time.process_time()
    summary, _, _ = analyse_bag(bag, robot, BagOptions(sigma_threshold=SIGMA))
    return time.perf_counter() - t0, time.process_time() - c0, summary.values["samples"]


def bench_metrics(robot, N=100_000):
    """Per configuration, medians of 3 interleaved runs: {'metrics', 'svd'} -> (wall us, CPU us) of
    SingularityAnalyzer.metrics (its thread pool uses every core) and of jacobian + numpy SVD (one thread)."""
    Q = np.random.default_rng(0).uniform(-np.pi, np.pi, (N, robot.n))
    analyzer = SingularityAnalyzer(robot)
    analyzer.metrics(Q[:100])

    def svd():
        return np.linalg.svd(jacobian(robot, Q), compute_uv=False)

    runs = {"metrics": [], "svd": []}
    for _ in range(REPEATS):
        for key, f in (("metrics", lambda: analyzer.metrics(Q)), ("svd", svd)):
            t0, c0 = time.perf_counter(), time.process_time()
            f()
            runs[key].append((time.perf_counter() - t0, time.process_time() - c0))
    return {key: tuple(x / N * 1e6 for x in median(r)) for key, r in runs.items()}


def per_message(bag, robot, limit):
    """The first ``limit`` messages analysed one by one (rosbags + core Jacobian + numpy SVD per message), to check
    the analysis against: (results, t, q, qd)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    names = list(robot.joint_names)
    w_min, t_w, s_min, c_max = np.inf, None, np.inf, 0.0
    v_max = np.zeros(robot.n)
    intervals, open_start, last_t = [], None, None
    t_first = None
    ts, qs, qds = [], [], []
    count = 0
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            if count == limit:
                break
            count += 1
            msg = typestore.deserialize_cdr(raw, conn.msgtype)
            ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            t_first = ns if t_first is None else t_first
            t = (ns - t_first) / 1e9
            idx = [msg.name.index(n) for n in names]
            q, qd = msg.position[idx], msg.velocity[idx]
            J, _pose = jacobian(robot, q, with_pose=True)
            s = np.linalg.svd(J, compute_uv=False)
            w = float(np.prod(s))
            if w < w_min:
                w_min, t_w = w, t
            s_min = min(s_min, s[-1])
            c_max = max(c_max, s[0] / s[-1])
            np.maximum(v_max, np.abs(qd), out=v_max)
            if s[-1] < SIGMA and open_start is None:
                open_start = t
            elif s[-1] >= SIGMA and open_start is not None:
                intervals.append([open_start, last_t])
                open_start = None
            last_t = t
            ts.append(t)
            qs.append(q)
            qds.append(qd)
    if open_start is not None:
        intervals.append([open_start, last_t])
    result = {
        "manipulability_min": w_min,
        "t_manipulability_min": t_w,
        "sigma_min_min": s_min,
        "condition_number_max": c_max,
        "near_singular_intervals": intervals,
        "joint_velocity_max": v_max,
    }
    return result, np.array(ts), np.array(qs), np.array(qds)


def check_agreement(result, robot, t, q, qd):
    """The per-message numbers equal RecordingAnalyzer's on the same samples (else the comparison means nothing)."""
    a = RecordingAnalyzer(robot, sigma_threshold=SIGMA)
    a.add(t, q, qd)
    d = a.finish().to_dict()
    assert d["t_manipulability_min"] == result["t_manipulability_min"]
    assert np.isclose(d["manipulability_min"], result["manipulability_min"], rtol=1e-6)
    assert np.isclose(d["condition_number_max"], result["condition_number_max"], rtol=1e-6)
    assert np.allclose(d["near_singular_intervals"], result["near_singular_intervals"])
    assert np.allclose(list(d["joint_velocity_max"].values()), result["joint_velocity_max"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="50,000 messages, metrics on 20,000 configurations (smoke test)")
    ap.add_argument("--messages", type=int, help="JointState messages in the bag (default 300,000)")
    ap.add_argument("--keep", metavar="DIR", help="write the bag to DIR and keep it")
    args = ap.parse_args()
    count = args.messages or (50_000 if args.quick else 300_000)
    robot = load_robot("ur5e")
    tmp = None if args.keep else tempfile.mkdtemp(prefix="velkin-bench-")
    bag = args.keep or os.path.join(tmp, "bench")
    try:
        t0 = time.perf_counter()
        write_bag(bag, count, robot)
        size = sum(os.path.getsize(os.path.join(bag, f)) for f in os.listdir(bag))
        print(
            f"bag: {count:,} JointState messages (6 joints, position/velocity/effort), {size / 1e6:.1f} MB, written in {time.perf_counter() - t0:.1f} s"
        )
        result, t, q, qd = per_message(bag, robot, min(5_000, count))
        check_agreement(result, robot, t, q, qd)
        runs = {"velkin": [], "in_process": [], "read": []}
        for _ in range(REPEATS):  # interleaved, so that the load hits all alike
            runs["velkin"].append(run_velkin(bag))
            runs["in_process"].append(run_in_process(bag, robot))
            runs["read"].append(read_loop(bag, robot.joint_names))
        wall, cpu, d, peak = median(runs["velkin"])
        assert d["samples"] == count, d["samples"]
        in_wall, in_cpu, in_count = median(runs["in_process"])
        assert in_count == count
        read_wall, read_cpu, read_count, q_read = median(runs["read"])
        assert read_count == count and np.array_equal(q_read[: len(q)], q)
        print(
            f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (wall-clock rates suffer when it exceeds them); median of {REPEATS}"
        )
        print(f"{'':44} {'messages':>10} {'wall s':>8} {'CPU s':>8} {'messages/s':>11} {'per CPU s':>10}")
        for label, k, w, c in (
            ("velkin analyze (end to end, subprocess)", count, wall, cpu),
            ("velkin analysis in process (no start-up)", count, in_wall, in_cpu),
            ("rosbags read loop (no kinematics)", count, read_wall, read_cpu),
        ):
            print(f"{label:44} {k:>10,} {w:>8.2f} {c:>8.2f} {k / w:>11,.0f} {k / c:>10,.0f}")
        print(
            f"analyze vs the read loop: {read_wall / wall:.1f}x end to end ({read_cpu / cpu:.1f}x per CPU s), "
            f"{read_wall / in_wall:.1f}x in process ({read_cpu / in_cpu:.1f}x per CPU s) (target >= 5x); "
            f"{count / wall:,.0f} messages/s end to end (target >= 400,000)"
        )
        print(
            f"peak RSS of velkin analyze: {peak / 2**20:.0f} MiB for a {size / 2**20:.0f} MiB bag ({count * 6 * 3 * 8 / 2**20:.0f} MiB of doubles)"
        )
        print(
            f"result: {d['near_singular_interval_count']} near-singular intervals, manipulability min {d['manipulability_min']:.3g} at t = {d['t_manipulability_min']:.3f} s"
        )
    finally:
        if tmp:
            shutil.rmtree(tmp, ignore_errors=True)
    N = 20_000 if args.quick else 100_000
    m = bench_metrics(robot, N)
    (ours, ours_cpu), (svd, svd_cpu) = m["metrics"], m["svd"]
    print(
        f"batched singularity metrics, UR5e, N = {N:,}: {ours:.2f} us/config wall ({ours_cpu:.2f} us CPU); "
        f"jacobian + numpy SVD {svd:.2f} us/config ({svd_cpu:.2f} us CPU): {svd / ours:.1f}x wall, "
        f"{svd_cpu / ours_cpu:.1f}x CPU (target <= 1 us/config); load average {os.getloadavg()[0]:.2f}"
    )


if __name__ == "__main__":
    main()
