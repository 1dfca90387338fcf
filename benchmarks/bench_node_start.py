"""Start-up of twist_resolver: process start to its first published joint command, warm and cold kernel cache,
and the copy a clean ``colcon build`` installs.

    python benchmarks/bench_node_start.py [--rounds 3]

Each round starts a process and waits, in this process, for the first sensor_msgs/JointState on its
``~/joint_command`` (integrate mode, UR5e: a command is published on every control step from the start):
- baseline: a bare rclpy node (bench_resolver_node.py --echo) up to the first message it publishes for a twist;
- twist_resolver with the kernel cache that ``make setup`` filled (warm);
- twist_resolver with NUMBA_CACHE_DIR pointing at an empty directory (cold: every kernel it needs compiles);
- the installed twist_resolver of a clean ``colcon build`` of ros2_ws (into a temporary directory), started as
  ``ros2 run`` would after ``source install/setup.bash``: its package carries the kernel cache made at build time.
Median of the rounds. Targets: warm <= 2 s (issue 10), installed by colcon <= 2 s (issue 19); cold: reported, and
visible in the node's log.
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


def colcon_install(root):
    """A clean ``colcon build`` of ros2_ws with its build, install and log bases under root; the install base."""
    colcon = os.path.join(os.path.dirname(sys.executable), "colcon")
    src = os.path.join(HERE, "..", "ros2_ws", "src")
    start = time.monotonic()
    subprocess.run([colcon, "--log-base", os.path.join(root, "log"), "build", "--base-paths", src,
                    "--build-base", os.path.join(root, "build"), "--install-base", os.path.join(root, "install")],
                   cwd=root, check=True, capture_output=True)
    print(f"colcon build (clean): {time.monotonic() - start:.1f} s")
    return os.path.join(root, "install")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    env = dict(os.environ, ROS_DOMAIN_ID=os.environ.get("VELKIN_BENCH_DOMAIN", "88"), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    resolver = shutil.which("twist_resolver", path=os.path.dirname(sys.executable)) or "twist_resolver"
    node_cmd = [resolver, "--ros-args", "-r", "__ns:=/bench_start", "-p", "robot:=ur5e", "-p", "integrate:=true"]
    echo = [sys.executable, os.path.join(HERE, "bench_resolver_node.py"), "--echo", "--ros-args", "-r", "__ns:=/bench_start"]
    build = tempfile.TemporaryDirectory()
    install = colcon_install(build.name)
    installed = os.path.join(install, "velkin_nodes", "lib", "velkin_nodes", "twist_resolver")
    installed_cmd = ["bash", "-c", f'source "{install}/setup.bash" && exec "{installed}" "$@"', "twist_resolver", *node_cmd[1:]]
    times = {"baseline (bare rclpy node)": [], "twist_resolver, warm cache": [], "twist_resolver, cold cache": [],
             "twist_resolver, colcon install": []}
    logs = {}
    for _ in range(args.rounds):
        times["baseline (bare rclpy node)"].append(first_output(echo, env, "/bench_start/echo/joint_command", "/bench_start/echo/twist_cmd")[0])
        t, logs["warm"] = first_output(node_cmd, env, "/bench_start/twist_resolver/joint_command")
        times["twist_resolver, warm cache"].append(t)
        with tempfile.TemporaryDirectory() as empty:
            t, logs["cold"] = first_output(node_cmd, dict(env, NUMBA_CACHE_DIR=empty), "/bench_start/twist_resolver/joint_command")
        times["twist_resolver, cold cache"].append(t)
        t, logs["colcon"] = first_output(installed_cmd, env, "/bench_start/twist_resolver/joint_command")
        times["twist_resolver, colcon install"].append(t)
    build.cleanup()
    base = float(np.median(times["baseline (bare rclpy node)"]))
    print(f"process start -> first published output, median of {args.rounds}")
    for case, values in times.items():
        m = float(np.median(values))
        print(f"{case:30s} {m:7.2f} s   {m / base:5.2f}x the baseline")
    warm = float(np.median(times["twist_resolver, warm cache"]))
    print(f"warm cache: {warm:.2f} s (target <= 2 s)")
    first = times["twist_resolver, colcon install"][0]  # the very first start of the installed copy: nothing ran it before
    print(f"first start after a clean colcon build: {first:.2f} s (target <= 2 s)")
    for case in ("warm", "cold", "colcon"):
        lines = [line for line in logs[case].splitlines() if "kernel" in line]
        print(f"{case} log: {lines[0] if lines else '(no kernel line)'}")


if __name__ == "__main__":
    main()
