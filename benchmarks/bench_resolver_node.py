"""twist_resolver at 1 and 2 kHz on the 7-DoF Panda against a bare rclpy echo node, both as separate processes.

10,000 TwistStamped are sent at each rate (`--rate`: 1 and 2 kHz) from this process to each node in turn (same run, same machine):
- echo: a minimal rclpy node (EventsExecutor) that receives TwistStamped and publishes a JointState;
- twist_resolver (its console script): integrate mode, rate = the command rate, resolving each command on receipt.
Reported: p50 / p99 latency twist -> output: each output is matched to the twist it realises (the echo copies the
twist's values; for the resolver the twist J(q) qdot that its JointState achieves, with q = position - qdot dt,
equals the command), and a twist's latency is the receipt of its first output minus its send time; the achieved
output rate, lost commands (sent - received, from the resolver's own counter / the echo's outputs), and
the node's CPU use (utime + stime from /proc over the stream); "stamp p50" is send -> the output's header stamp
(taken by the node just before publishing), i.e. without the way back to this process. Targets (issue 10), at 1 kHz:
resolver CPU <= 1.5x the echo's, p99 <= 1.3x the echo's, no lost commands; at 2 kHz: sustained (output rate ~ the
command rate, no lost commands). Each rate is a separate pair of runs (echo, then twist_resolver with rate = the
command rate), repeated (median of 3 by default). CPU per command: the node's CPU time over the stream
divided by the commands it received. Not a timed test: `make bench` runs it.

Usage: bench_resolver_node.py [--count N] [--rate HZ [HZ ...]] [--repeat K]   (default: --rate 1000 2000 --repeat 3)
"""

import argparse
import os
import shutil
import subprocess
import sys
import time

import numpy as np

PANDA_Q0 = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8]
ECHO_NAMES = [f"panda_joint{i}" for i in range(1, 8)]


def echo_main():
    """The baseline node: TwistStamped in, JointState out, nothing else."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    rclpy.init()
    node = rclpy.create_node("echo")
    pub = node.create_publisher(JointState, "~/joint_command", 10)
    count = [0]

    def on_twist(msg):
        out = JointState()
        out.header.stamp = node.get_clock().now().to_msg()
        out.name = ECHO_NAMES
        t = msg.twist
        out.position = [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z, 0.0]
        out.velocity = out.position
        pub.publish(out)
        count[0] += 1

    node.create_subscription(TwistStamped, "~/twist_cmd", on_twist, 10)
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    print(f"echo received {count[0]}", flush=True)


def cpu_seconds(pid):
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure(name, cmd, env, count, rate, input_topic, output_topic, status_topic=None):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import TwistStamped
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    from velkin_msgs_adapters.geometry import array_to_twist_stamped

    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node(f"bench_{name}", context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    received = []
    node.create_subscription(JointState, output_topic,
                             lambda m: received.append((time.monotonic_ns(), m.position.tolist(), m.velocity.tolist(),
                                                        m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)), 1000)
    counters = {}

    def on_status(m):
        counters.update({kv.key: kv.value for kv in m.status[0].values})

    if status_topic:
        node.create_subscription(DiagnosticArray, status_topic, on_status, 10)
    pub = node.create_publisher(TwistStamped, input_topic, 1000)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 or node.count_publishers(output_topic) < 1:
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError(f"{name} did not come up: {proc.stdout.read() if proc.poll() is not None else ''}")
            executor.spin_once(timeout_sec=0.01)
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.01)
        received.clear()
        period_ns = int(1e9 / rate)
        sent = np.empty(count, dtype=np.int64)
        sent_wall = np.empty(count, dtype=np.int64)
        twists = np.empty((count, 6))
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        start = time.monotonic_ns()
        for k in range(count):
            target = start + k * period_ns
            while True:
                now = time.monotonic_ns()
                if now >= target:
                    break
                executor.spin_once(timeout_sec=min(0.0005, (target - now) * 1e-9))
            ph = 2 * np.pi * k / rate / 2.0  # a 2 s oscillation: bounded motion, never a limit
            xi = [0.05 * np.sin(ph), 0.05 * np.cos(ph), 0.03 * np.sin(2 * ph), 0.0, 0.1 * np.sin(ph), 0.2 * np.cos(ph)]
            msg = array_to_twist_stamped(xi, "")
            twists[k] = xi
            sent[k] = time.monotonic_ns()
            sent_wall[k] = time.time_ns()
            pub.publish(msg)
        stream_s = (time.monotonic_ns() - start) * 1e-9
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.01)
        cpu_s = cpu_seconds(proc.pid) - cpu0
        cpu = cpu_s / (time.monotonic() - wall0)
        if status_topic:  # the resolver's own command counter, published on ~/status
            t_end = time.monotonic() + 1.5
            while time.monotonic() < t_end:
                executor.spin_once(timeout_sec=0.01)
    finally:
        proc.send_signal(2)
        try:
            out = proc.communicate(timeout=10)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            out = proc.communicate()[0]
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    r = np.array([t for t, _, _, _ in received], dtype=np.int64)
    keep = r >= sent[0]
    r = r[keep]
    positions = np.array([p for (_, p, _, _), k in zip(received, keep) if k])
    velocities = np.array([v for (_, _, v, _), k in zip(received, keep) if k])
    stamps = np.array([st for (_, _, _, st), k in zip(received, keep) if k], dtype=np.int64)
    realised = realised_twists(name, positions, velocities, rate)
    # Match each output to the twist it realises among the last 50 sent before it arrived.
    first = np.full(count, -1, dtype=np.int64)
    first_stamp = np.zeros(count, dtype=np.int64)
    last_sent = np.searchsorted(sent, r, side="right") - 1
    unmatched = 0
    for i in range(len(r)):
        hi = last_sent[i]
        if hi < 0:
            continue
        lo = max(0, hi - 50)
        err = np.abs(twists[lo:hi + 1] - realised[i]).max(axis=1)
        j = int(np.argmin(err))
        if err[j] > 1e-7:
            unmatched += 1  # a stopped arm (zero) or a damped/limited step
            continue
        k = lo + j
        if first[k] < 0:
            first[k] = r[i]
            first_stamp[k] = stamps[i]
    ok = first >= 0
    latency_us = (first[ok] - sent[ok]) / 1e3
    to_stamp_us = (first_stamp[ok] - sent_wall[ok]) / 1e3  # send -> the output's header stamp (the node's clock)
    outputs_in_stream = int(np.count_nonzero(r <= sent[-1] + period_ns))
    if status_topic:
        got = int(counters.get("commands", -1))
    else:
        got = int(out.strip().rsplit(" ", 1)[-1]) if "echo received" in out else len(r)
    return {
        "name": name,
        "p50_us": float(np.percentile(latency_us, 50)),
        "p99_us": float(np.percentile(latency_us, 99)),
        "max_us": float(latency_us.max()),
        "stamp_p50_us": float(np.percentile(to_stamp_us, 50)),
        "rate_hz": outputs_in_stream / stream_s,
        "sent": count,
        "received": got,
        "lost": count - got if got >= 0 else None,
        "answered": int(np.count_nonzero(ok)),
        "cpu": cpu,
        "cpu_per_command_us": cpu_s / got * 1e6 if got > 0 else float("nan"),
    }


def realised_twists(name, positions, velocities, rate):
    """The twist each output realises: the echo's copied values; the resolver's J(q) qdot, q = position - qdot dt."""
    if name == "echo":
        return positions[:, :6]
    from velkin_core.kinematics import jacobian
    from velkin_core.loader import load_robot

    q = positions - velocities / rate
    return np.einsum("kij,kj->ki", jacobian(load_robot("panda"), q), velocities)


def main():
    if "--echo" in sys.argv:
        return echo_main()
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--rate", type=float, nargs="+", default=[1000.0, 2000.0], help="command rates (Hz), one run pair each")
    parser.add_argument("--repeat", type=int, default=3, help="run pairs per rate (echo, resolver interleaved); ratios: their median")
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("VELKIN_BENCH_DOMAIN", "87"), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    resolver = shutil.which("twist_resolver", path=os.path.dirname(sys.executable)) or "twist_resolver"
    for rate in args.rate:
        run_rate(env, resolver, args.count, rate, args.repeat)


def run_rate(env, resolver, count, rate, repeat):
    """``repeat`` pairs of runs (echo, then twist_resolver) at ``rate``; prints each run and the median ratios."""
    q0 = "[" + ",".join(str(v) for v in PANDA_Q0) + "]"
    print(f"twist -> joint command, {count} twists at {rate:g} Hz from another process (panda, 7 DoF), {repeat} run pairs")
    print(f"{'node':16s} {'p50 us':>8s} {'p99 us':>8s} {'max us':>8s} {'stamp p50':>9s} {'out Hz':>8s} {'lost':>6s} {'answered':>9s} "
          f"{'CPU':>6s} {'CPU/cmd us':>10s}", flush=True)
    p99_ratios, cpu_ratios, lost = [], [], []
    for _ in range(repeat):
        results = [
            measure("echo", [sys.executable, __file__, "--echo"], env, count, rate, "/echo/twist_cmd", "/echo/joint_command"),
            measure("twist_resolver", [resolver, "--ros-args", "-p", "robot:=panda", "-p", "integrate:=true", "-p", f"initial_positions:={q0}",
                                       "-p", f"rate:={rate}", "-p", "status_period:=0.5"],
                    env, count, rate, "/twist_resolver/twist_cmd", "/twist_resolver/joint_command", "/twist_resolver/status"),
        ]
        for r in results:
            print(f"{r['name']:16s} {r['p50_us']:8.0f} {r['p99_us']:8.0f} {r['max_us']:8.0f} {r['stamp_p50_us']:9.0f} {r['rate_hz']:8.0f} "
                  f"{'?' if r['lost'] is None else r['lost']:>6} {r['answered']:>9d} {r['cpu']:6.0%} {r['cpu_per_command_us']:10.0f}", flush=True)
        echo, res = results
        p99_ratios.append(res["p99_us"] / echo["p99_us"])
        cpu_ratios.append(res["cpu_per_command_us"] / echo["cpu_per_command_us"])
        lost.append(res["lost"])
    print(f"at {rate:g} Hz (median of {repeat}): p99 ratio resolver / echo: {np.median(p99_ratios):.2f} (target <= 1.3); "
          f"CPU per command ratio: {np.median(cpu_ratios):.2f} (target <= 1.5); resolver lost commands: {lost} (target 0)", flush=True)


if __name__ == "__main__":
    main()
