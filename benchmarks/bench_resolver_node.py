"""twist_resolver at 1 and 2 kHz on the 7-DoF Panda against a bare rclpy echo node, both as separate processes.

10,000 TwistStamped are sent at each rate (`--rate`: 1 and 2 kHz) from this process to each node in turn (same run, same machine):
- echo: a minimal rclpy node (EventsExecutor) that receives TwistStamped and publishes a JointState;
- twist_resolver (its console script): integrate mode, rate = the command rate, resolving each command on receipt.
Reported: p50 / p99 latency twist -> output: each output is matched to the twist it realises (the echo copies the
twist's values; for the resolver the twist J(q) qdot that its JointState achieves, with q = position - qdot dt,
equals the command), and a twist's latency is the receipt of its first output minus its send time; the achieved
output rate, lost commands (sent - received, from the resolver's own counter / the echo's outputs), and
the node's CPU use (utime + stime from /proc over the stream); "stamp p50" is send -> the output's header stamp
(taken by the node just before publishing), i.e. without the way back to this process. Targets at 1 kHz (issue 20;
issue 10 had CPU <= 1.5x): resolver CPU per command <= 1.3x the echo's, p99 <= 1.3x the echo's, no lost commands;
at 2 kHz: sustained (output rate ~ the command rate, no lost commands). Each rate is a separate pair of runs (echo,
then twist_resolver with rate = the command rate), repeated (median of 3 by default). CPU per command: the node's
CPU time over the stream divided by the commands it received.

The flood (`--flood`, default 10 kHz for `--flood-seconds` 10 s, more than rclpy delivers one by one) goes to a
twist_resolver at rate 1 kHz: every output is matched against all twists sent before it (however old), and the p99
of send -> first output realising a twist is printed in control periods (issue 20: <= 2; it was ~110 with the
1000-deep queue worked off in arrival order). A twist superseded by a newer one before any step is in no output.
Not a timed test: `make bench` runs it.

Usage: bench_resolver_node.py [--count N] [--rate HZ ...] [--repeat K] [--flood HZ] [--flood-seconds S] [--quick]
       (default: --rate 1000 2000 --repeat 3 --flood 10000 --flood-seconds 10)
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
FLOOD_CONTROL_RATE = 1000.0  # Hz: the resolver's rate in the flood runs (2 control periods = 2 ms)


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


def twist_at(k, rate):
    """The k-th twist(s) of a stream at ``rate`` ((6,) or (len(k), 6)): a 2 s oscillation (bounded motion, never a
    limit), each one distinct."""
    ph = 2 * np.pi * np.asarray(k, dtype=float) / rate / 2.0
    return np.stack([0.05 * np.sin(ph), 0.05 * np.cos(ph), 0.03 * np.sin(2 * ph), 0 * ph, 0.1 * np.sin(ph), 0.2 * np.cos(ph)],
                    axis=-1)


def twist_index(realised, rate, last_sent):
    """The index k <= last_sent of the twist_at(k, rate) each realised twist is (-1: none within 1e-7): the phase
    atan2(v_x, v_y) gives k modulo the oscillation's 2 s, the newest such k not after the output is checked with its
    neighbours. O(1) per output, so a flood's outputs are matched against everything sent, however old."""
    period = int(round(2 * rate))
    k0 = np.rint(np.arctan2(realised[:, 0], realised[:, 1]) * rate / np.pi).astype(np.int64) % period
    base = last_sent - (last_sent - k0) % period  # the newest k = k0 (mod period) not after last_sent
    found = np.full(len(realised), -1, dtype=np.int64)
    best = np.full(len(realised), np.inf)
    for d in range(-3, 4):
        k = base + d
        ok = (k >= 0) & (k <= last_sent)
        err = np.where(ok, np.abs(twist_at(np.where(ok, k, 0), rate) - realised).max(axis=1), np.inf)
        better = err < best
        best[better], found[better] = err[better], k[better]
    found[best > 1e-7] = -1  # a stopped arm (zero) or a damped/limited step
    return found


def measure(name, cmd, env, count, rate, input_topic, output_topic, status_topic=None, control_rate=None):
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
        messages = [array_to_twist_stamped(twist_at(k, rate), "") for k in range(count)]  # built before the stream
        cpu0, wall0 = cpu_seconds(proc.pid), time.monotonic()
        start = time.monotonic_ns()
        for k in range(count):
            target = start + k * period_ns
            now = time.monotonic_ns()
            if now >= target and k % 4 == 0:
                executor.spin_once(timeout_sec=0)  # behind (a flood): still take the outputs as they come
            while now < target:
                executor.spin_once(timeout_sec=min(0.0005, (target - now) * 1e-9))
                now = time.monotonic_ns()
            sent[k] = time.monotonic_ns()
            sent_wall[k] = time.time_ns()
            pub.publish(messages[k])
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
    realised = realised_twists(name, positions, velocities, control_rate or rate)
    last_sent = np.searchsorted(sent, r, side="right") - 1
    matched = twist_index(realised, rate, last_sent) if len(r) else np.empty(0, dtype=np.int64)
    first = np.full(count, -1, dtype=np.int64)
    first_stamp = np.zeros(count, dtype=np.int64)
    for i in range(len(r) - 1, -1, -1):  # backwards: the earliest output of each twist is written last
        k = matched[i]
        if k >= 0:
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
        "stamp_p99_us": float(np.percentile(to_stamp_us, 99)),
        "rate_hz": outputs_in_stream / stream_s,
        "sent_hz": count / stream_s,
        "sent": count,
        "received": got,
        "lost": count - got if got >= 0 else None,
        "answered": int(np.count_nonzero(ok)),
        "cpu": cpu,
        "cpu_per_command_us": cpu_s / got * 1e6 if got > 0 else float("nan"),
    }


def realised_twists(name, positions, velocities, control_rate):
    """The twist each output realises: the echo's copied values; the resolver's J(q) qdot, q = position - qdot dt
    (dt = 1 / control_rate)."""
    if name == "echo":
        return positions[:, :6]
    from velkin_core.kinematics import jacobian
    from velkin_core.loader import load_robot

    if len(positions) == 0:
        return np.empty((0, 6))
    q = positions - velocities / control_rate
    return np.einsum("kij,kj->ki", jacobian(load_robot("panda"), q), velocities)


def main():
    if "--echo" in sys.argv:
        return echo_main()
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=10_000)
    parser.add_argument("--rate", type=float, nargs="*", default=[1000.0, 2000.0], help="command rates (Hz), one run pair each")
    parser.add_argument("--repeat", type=int, default=3, help="run pairs per rate (echo, resolver interleaved); ratios: their median")
    parser.add_argument("--flood", type=float, default=10_000.0, help="flood rate (Hz) against a 1 kHz resolver; 0: no flood run")
    parser.add_argument("--flood-seconds", type=float, default=10.0)
    parser.add_argument("--quick", action="store_true", help="2,000 twists per run, 1 run per rate, a 2 s flood (smoke test)")
    args = parser.parse_args()
    if args.quick:
        args.count, args.repeat, args.flood_seconds = 2_000, 1, 2.0
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("VELKIN_BENCH_DOMAIN", "87"), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    resolver = shutil.which("twist_resolver", path=os.path.dirname(sys.executable)) or "twist_resolver"
    for rate in args.rate:
        run_rate(env, resolver, args.count, rate, args.repeat)
    if args.flood > 0:
        run_flood(env, resolver, int(args.flood * args.flood_seconds), args.flood, args.repeat)


HEADER = (f"{'node':16s} {'p50 us':>8s} {'p99 us':>8s} {'max us':>8s} {'stamp p50':>9s} {'stamp p99':>9s} {'out Hz':>8s} {'lost':>6s} {'answered':>9s} "
          f"{'CPU':>6s} {'CPU/cmd us':>10s}")


def print_row(r):
    print(f"{r['name']:16s} {r['p50_us']:8.0f} {r['p99_us']:8.0f} {r['max_us']:8.0f} {r['stamp_p50_us']:9.0f} {r['stamp_p99_us']:9.0f} {r['rate_hz']:8.0f} "
          f"{'?' if r['lost'] is None else r['lost']:>6} {r['answered']:>9d} {r['cpu']:6.0%} {r['cpu_per_command_us']:10.0f}", flush=True)


def measure_resolver(env, resolver, count, rate, control_rate):
    """twist_resolver (integrate mode, Panda) at ``control_rate`` fed ``count`` twists at ``rate``."""
    q0 = "[" + ",".join(str(v) for v in PANDA_Q0) + "]"
    cmd = [resolver, "--ros-args", "-p", "robot:=panda", "-p", "integrate:=true", "-p", f"initial_positions:={q0}",
           "-p", f"rate:={control_rate}", "-p", "status_period:=0.5"]
    return measure("twist_resolver", cmd, env, count, rate, "/twist_resolver/twist_cmd", "/twist_resolver/joint_command",
                   "/twist_resolver/status", control_rate=control_rate)


def run_rate(env, resolver, count, rate, repeat):
    """``repeat`` pairs of runs (echo, then twist_resolver) at ``rate``; prints each run and the median ratios."""
    print(f"twist -> joint command, {count} twists at {rate:g} Hz from another process (panda, 7 DoF), {repeat} run pairs")
    print(HEADER, flush=True)
    p99_ratios, cpu_ratios, lost, rates = [], [], [], []
    for _ in range(repeat):
        echo = measure("echo", [sys.executable, __file__, "--echo"], env, count, rate, "/echo/twist_cmd", "/echo/joint_command")
        print_row(echo)
        res = measure_resolver(env, resolver, count, rate, rate)
        print_row(res)
        p99_ratios.append(res["p99_us"] / echo["p99_us"])
        cpu_ratios.append(res["cpu_per_command_us"] / echo["cpu_per_command_us"])
        lost.append(res["lost"])
        rates.append(res["rate_hz"])
    print(f"at {rate:g} Hz (median of {repeat}): resolver sustained {fmt(rates)} outputs/s; p99 ratio resolver / echo: "
          f"{np.median(p99_ratios):.2f} (target <= 1.3; runs {fmt(p99_ratios)}); CPU per command ratio: {np.median(cpu_ratios):.2f} (target <= 1.3; runs {fmt(cpu_ratios)}); "
          f"resolver lost commands: {lost} (target 0)", flush=True)


def run_flood(env, resolver, count, rate, repeat, control_rate=FLOOD_CONTROL_RATE):
    """``repeat`` runs of twist_resolver at ``control_rate`` flooded at ``rate``, each after the echo flooded alike (the
    same run's reference for what the machine adds): the latency of each twist acted on, in control periods (issue
    20: p99 <= 2). By the output's stamp: this process also sends the flood and receives the outputs late under load,
    the stamp is the node's own clock just before it publishes. A twist superseded before any step is in no output."""
    print(f"flood: {count} twists at {rate:g} Hz into twist_resolver at rate {control_rate:g} Hz (panda), {repeat} runs")
    print(HEADER, flush=True)
    periods, echo_periods = [], []
    for _ in range(repeat):
        echo = measure("echo", [sys.executable, __file__, "--echo"], env, count, rate, "/echo/twist_cmd", "/echo/joint_command")
        print_row(echo)
        res = measure_resolver(env, resolver, count, rate, control_rate)
        print_row(res)
        print(f"{'':16s} sent at {echo['sent_hz']:.0f} / {res['sent_hz']:.0f} Hz", flush=True)
        periods.append(res["stamp_p99_us"] * 1e-6 * control_rate)
        echo_periods.append(echo["stamp_p99_us"] * 1e-6 * control_rate)
    print(f"flood at {rate:g} Hz (median of {repeat}): p99 twist -> first joint_command realising it (by its stamp): "
          f"{np.median(periods):.2f} control periods (target <= 2; runs {fmt(periods)}); the echo's: "
          f"{np.median(echo_periods):.2f} (runs {fmt(echo_periods)})", flush=True)


def fmt(values):
    return " ".join(f"{v:.2f}" if v < 100 else f"{v:.0f}" for v in values)


if __name__ == "__main__":
    main()
