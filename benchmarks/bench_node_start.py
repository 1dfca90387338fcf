"""Start-up of twist_resolver: process start to its first published joint command, warm and cold kernel cache.

    python benchmarks/bench_node_start.py [--rounds 3]

Each round starts a process and waits, in this process, for the first sensor_msgs/JointState on its
``~/joint_command`` (integrate mode, UR5e: a command is published on every control step from the start):
- baseline: a bare rclpy node (bench_resolver_node.py --echo) up to the first message it publishes for a twist;
- twist_resolver with the kernel cache that ``make setup`` filled (warm);
- twist_resolver with NUMBA_CACHE_DIR pointing at an empty directory (cold: every kernel it needs compiles).
Median of the rounds. Target (issue 10): warm <= 2 s; cold: reported, and visible in the node's log.
"""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def first_output(cmd, env, topic, twist_topic=None):
    """Seconds from Popen to the first JointState on ``topic`` (sending a twist on twist_topic meanwhile), and the log."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bench_start", context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    got = []
    node.create_subscription(JointState, topic, lambda m: got.append(time.monotonic()), 10)
    pub = node.create_publisher(TwistStamped, twist_topic, 10) if twist_topic else None
    start = time.monotonic()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        while not got:
            if proc.poll() is not None or time.monotonic() - start > 300:
                raise RuntimeError(f"{cmd[0]} published nothing: {proc.stdout.read() if proc.poll() is not None else 'timeout'}")
            if pub is not None:
                pub.publish(TwistStamped())
            executor.spin_once(timeout_sec=0.005)
        elapsed = got[0] - start
    finally:
        proc.send_signal(2)
        try:
            log = proc.communicate(timeout=20)[0]
        except subprocess.TimeoutExpired:
            proc.kill()
            log = proc.communicate()[0]
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return elapsed, log


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("VELKIN_BENCH_DOMAIN", "88"), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    resolver = shutil.which("twist_resolver", path=os.path.dirname(sys.executable)) or "twist_resolver"
    node_cmd = [resolver, "--ros-args", "-r", "__ns:=/bench_start", "-p", "robot:=ur5e", "-p", "integrate:=true"]
    echo = [sys.executable, os.path.join(HERE, "bench_resolver_node.py"), "--echo", "--ros-args", "-r", "__ns:=/bench_start"]
    times = {"baseline (bare rclpy node)": [], "twist_resolver, warm cache": [], "twist_resolver, cold cache": []}
    logs = {}
    for _ in range(args.rounds):
        times["baseline (bare rclpy node)"].append(first_output(echo, env, "/bench_start/echo/joint_command", "/bench_start/echo/twist_cmd")[0])
        t, logs["warm"] = first_output(node_cmd, env, "/bench_start/twist_resolver/joint_command")
        times["twist_resolver, warm cache"].append(t)
        with tempfile.TemporaryDirectory() as empty:
            t, logs["cold"] = first_output(node_cmd, dict(env, NUMBA_CACHE_DIR=empty), "/bench_start/twist_resolver/joint_command")
        times["twist_resolver, cold cache"].append(t)
    base = float(np.median(times["baseline (bare rclpy node)"]))
    print(f"process start -> first published output, median of {args.rounds}")
    for case, values in times.items():
        m = float(np.median(values))
        print(f"{case:30s} {m:7.2f} s   {m / base:5.2f}x the baseline")
    warm = float(np.median(times["twist_resolver, warm cache"]))
    print(f"warm cache: {warm:.2f} s (target <= 2 s)")
    for case in ("warm", "cold"):
        lines = [line for line in logs[case].splitlines() if "kernel" in line]
        print(f"{case} log: {lines[0] if lines else '(no kernel line)'}")


if __name__ == "__main__":
    main()
