"""sim_arm: what a physics step costs, and how long a twist takes to move the simulated arm.

1. Physics (in process, no ROS): MuJoCo's mj_step alone on the UR5e (ur5e.urdf through MuJoCo's URDF compiler), and
   the simulated arm as sim_arm runs it by default (physics 1 kHz, ticks 500 Hz: each tick sets the joint servo's
   reference for a velocity command, runs two mj_steps and updates the servo's integral): us per physics step, and
   the real-time factor at 1 kHz (1 ms of simulated time / the wall-clock time of its step).
2. Closed loop (processes, as deployed): sim_arm (physics 1 kHz, joint_states 500 Hz, velocity interface) and
   twist_resolver (feedback mode, 500 Hz, ~/velocity_command remapped to forward_velocity_controller/commands). With
   the arm at rest, this process sends one TwistStamped (0.05 m/s, alternately +x and -x) and times, from the send:
   the resolver's first non-zero velocity command (the resolver alone: twist -> joint command) and the first
   joint_states of sim_arm moving (|q_dot| > 1e-4 rad/s: twist -> measured joint motion). Between trials the resolver
   times out and the arm comes to rest.

Each figure is the median of --repeat blocks (default 3) in one run; the latency percentiles are over each block's
--trials (default 40). Not a timed test: `make bench` runs it.

Usage: bench_sim_arm.py [--quick] [--steps N] [--trials N] [--repeat K]
"""

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

Q0 = [0.0, -1.2, 1.5, -0.5, 1.2, 0.0]


def step_costs(steps):
    """(us per mj_step, us per simulated-arm step) on the UR5e."""
    import velkin_core
    from velkin_core.loader import load_robot
    from velkin_nodes.sim_control import JointServo, servo_gains
    from velkin_nodes.sim_model import SimModel

    urdf = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()
    robot = load_robot(urdf)
    sim = SimModel(robot, urdf=urdf)
    sim.reset(Q0)
    t = time.perf_counter()
    for _ in range(steps):
        sim.step()
    bare = (time.perf_counter() - t) / steps * 1e6
    sim.reset(Q0)
    servo = JointServo(sim, servo_gains(np.diag(sim.mass_matrix(np.array(Q0))), 50.0), robot.lower, robot.upper,
                       robot.velocity_limits)
    v = np.array([0.05, -0.05, 0.05, 0.05, -0.05, 0.05])
    t = time.perf_counter()
    for k in range(steps // 2):
        servo.command_velocity(v if (k // 250) % 2 == 0 else -v)  # a command a tick, back and forth: near Q0
        servo.advance(2)
    arm = (time.perf_counter() - t) / steps * 1e6
    return bare, arm


def latencies(trials, env, ns):
    """(resolver-alone latencies, closed-loop latencies) in s for ``trials`` single twists."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from velkin_msgs_adapters.geometry import array_to_twist_stamped

    rclpy.init(domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("bench_sim_arm", namespace=ns)
    executor = EventsExecutor()
    executor.add_node(node)
    events = {"command": [], "motion": [], "rest": []}

    def on_command(msg):
        if any(msg.data):
            events["command"].append(time.monotonic())

    def on_state(msg):
        speed = max(abs(v) for v in msg.velocity) if len(msg.velocity) else 0.0
        events["motion" if speed > 1e-4 else "rest"].append(time.monotonic())

    node.create_subscription(Float64MultiArray, "forward_velocity_controller/commands", on_command, 1000)
    node.create_subscription(JointState, "joint_states", on_state, 1000)
    pub = node.create_publisher(TwistStamped, "twist_resolver/twist_cmd", 10)

    def spin(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            executor.spin_once(timeout_sec=0.001)

    spin(60.0, until=lambda: pub.get_subscription_count() and events["rest"])
    spin(1.0)
    resolver, loop = [], []
    for k in range(trials):
        for name in events:
            events[name].clear()
        sign = 1.0 if k % 2 == 0 else -1.0
        sent = time.monotonic()
        pub.publish(array_to_twist_stamped([sign * 0.05, 0, 0, 0, 0, 0], ""))
        spin(2.0, until=lambda: events["command"] and events["motion"])
        if events["command"] and events["motion"]:
            resolver.append(events["command"][0] - sent)
            loop.append(events["motion"][0] - sent)
        # The resolver times out (0.1 s) and the arm comes to rest before the next twist.
        spin(0.6)
    node.destroy_node()
    rclpy.shutdown()
    return np.array(resolver), np.array(loop)


def start_nodes(env, ns, logs):
    import subprocess

    common = ["--ros-args", "-r", f"__ns:={ns}", "-p", "robot:=ur5e"]
    sim = [sys.executable, "-m", "velkin_nodes.sim_arm", *common, "-p", f"initial_positions:={Q0}".replace(" ", "")]
    res = [sys.executable, "-m", "velkin_nodes.twist_resolver", *common, "-p", "rate:=500.0", "-p",
           "publish_velocity_command:=true", "-r", "~/velocity_command:=forward_velocity_controller/commands"]
    return [subprocess.Popen(cmd, env=env, stdout=open(log, "w"), stderr=subprocess.STDOUT) for cmd, log in zip((sim, res), logs)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="a smoke run: 2,000 steps, 6 twists, one block")
    args = parser.parse_args()
    if args.quick:
        args.steps, args.trials, args.repeat = 2000, 6, 1

    costs = np.array([step_costs(args.steps) for _ in range(args.repeat)])
    bare, arm = np.median(costs, axis=0)
    from velkin_nodes.sim_model import mujoco_version

    print(f"physics, UR5e (MuJoCo {mujoco_version()}), median of {args.repeat} x {args.steps} steps:")
    print(f"  mj_step alone                   {bare:6.2f} us/step   real-time factor at 1 kHz {1000.0 / bare:7.1f}")
    print(f"  sim_arm (servo, 2 steps a tick) {arm:6.2f} us/step   real-time factor at 1 kHz {1000.0 / arm:7.1f}")

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 101))
    ns = f"/bench_sim_{os.getpid()}"
    logs = [f"/tmp/bench_sim_arm_{os.getpid()}_{name}.log" for name in ("sim_arm", "twist_resolver")]
    procs = start_nodes(env, ns, logs)
    blocks = []
    try:
        from multiprocessing import get_context

        # Each block in a fresh process of its own: rclpy is initialised once per process.
        with get_context("spawn").Pool(1) as pool:
            for _ in range(args.repeat):
                blocks.append(pool.apply(latencies, (args.trials, env, ns)))
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=30)
    rows = []
    for resolver, loop in blocks:
        rows.append([np.median(resolver), np.percentile(resolver, 99), np.median(loop), np.percentile(loop, 99), len(loop)])
    r50, r99, l50, l99, n = np.median(np.array(rows), axis=0) * [1e3, 1e3, 1e3, 1e3, 1]
    print(f"closed loop, processes (sim_arm 1 kHz physics / 500 Hz joint_states, twist_resolver 500 Hz feedback), "
          f"median of {args.repeat} blocks of {args.trials} twists ({n:.0f} timed per block):")
    print(f"  twist -> velocity command (resolver alone)   p50 {r50:6.2f} ms   p99 {r99:6.2f} ms")
    print(f"  twist -> first measured joint motion         p50 {l50:6.2f} ms   p99 {l99:6.2f} ms   "
          f"({l50 / r50:.2f}x / {l99 / r99:.2f}x the resolver alone)")


if __name__ == "__main__":
    main()
