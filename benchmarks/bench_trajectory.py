"""Jerk-limited plans (profile jerk_limited, ruckig) against quintics: duration and planning cost per goal.

    python benchmarks/bench_trajectory.py [--quick]

Goals: random start and goal pairs inside the joint limits of the UR5e and the Panda (seeded), from rest, under the
model's velocity limits and one acceleration limit for every joint; the jerk-limited plan adds a jerk limit (two are
shown, as the duration depends on it). Durations: jerk_limited (time-optimal within v, a, j) against ``quintic``
with the same v and a, its duration the shortest within them (issue 18: the jerk-limited one should be shorter);
ratios are per goal, their median shown with the range. Planning cost per goal: ``jerk_limited`` (ruckig's plan
and its conversion into a velkin Trajectory), the same from a moving start (a replaced goal), through 3 via
points, and ``quintic`` with its duration from the limits, against ruckig's own ``calculate`` alone (the baseline,
measured in the same run); per-call times are medians of 3 rounds that alternate between the cases.
"""

import argparse

import numpy as np
import ruckig
from bench_dynamics import per_call

from velkin_core import load_robot
from velkin_core.jerk_limited import jerk_limited, jerk_limited_via_points
from velkin_core.trajectory import quintic

ACCELERATION = 5.0  # rad/s^2, every joint
JERKS = (50.0, 500.0)  # rad/s^3


def goals(robot, count, rng):
    """count (start, goal) pairs inside the joint limits (a finite stand-in of +-pi where a joint has none)."""
    low, high = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    return rng.uniform(low, high, (count, 2, robot.n))


def durations(robot, pairs):
    print(f"{'robot':7} {'jerk (rad/s^3)':>14} {'jerk_limited (s)':>17} {'quintic (s)':>12} {'ratio, median [min, max]':>26}")
    v = robot.velocity_limits
    for jerk in JERKS:
        ours = np.array([jerk_limited(q0, qf, velocity_limits=v, acceleration_limits=ACCELERATION, jerk_limits=jerk).duration
                         for q0, qf in pairs])
        base = np.array([quintic(q0, qf, velocity_limits=v, acceleration_limits=ACCELERATION).duration for q0, qf in pairs])
        r = ours / base
        print(f"{robot.name:7} {jerk:14.0f} {np.mean(ours):17.3f} {np.mean(base):12.3f} "
              f"{np.median(r):9.3f}x [{r.min():.3f}, {r.max():.3f}]")


def ruckig_alone(robot, q0, qf, jerk):
    """The baseline: ruckig's calculate, input set up from numpy arrays, no conversion."""
    planner, n = ruckig.Ruckig(robot.n), robot.n

    def plan():
        inp = ruckig.InputParameter(n)
        inp.current_position, inp.target_position = q0.tolist(), qf.tolist()
        inp.max_velocity, inp.max_acceleration, inp.max_jerk = robot.velocity_limits.tolist(), [ACCELERATION] * n, [jerk] * n
        planner.calculate(inp, ruckig.Trajectory(n))

    return plan


def costs(robot, pairs, seconds, rng):
    jerk = JERKS[0]
    limits = dict(velocity_limits=robot.velocity_limits, acceleration_limits=ACCELERATION, jerk_limits=jerk)
    q0, qf = pairs[0]
    running = jerk_limited(q0, qf, **limits)
    moving = running.evaluate(0.3 * running.duration)
    path = np.vstack([q0, rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi), (3, robot.n)), qf])
    cases = {
        "jerk_limited, from rest": lambda: jerk_limited(q0, qf, **limits),
        "jerk_limited, from a moving state": lambda: jerk_limited(moving[0], qf, qd0=moving[1], qdd0=moving[2], **limits),
        "jerk_limited, 3 via points": lambda: jerk_limited_via_points(path, **limits),
        "quintic, duration from the limits": lambda: quintic(q0, qf, velocity_limits=robot.velocity_limits,
                                                             acceleration_limits=ACCELERATION),
        "ruckig calculate alone (baseline)": ruckig_alone(robot, q0, qf, jerk),
    }
    times = dict(zip(cases, per_call(*cases.values(), seconds=seconds)))
    base = times["ruckig calculate alone (baseline)"]
    print(f"{'planning cost per goal, ' + robot.name:44} {'us':>9} {'x ruckig alone':>15}")
    for name, t in times.items():
        print(f"{name:44} {t * 1e6:9.1f} {t / base:14.2f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run (smoke test)")
    args = ap.parse_args()
    count, seconds = (20, 0.3) if args.quick else (200, 2.0)
    rng = np.random.default_rng(18)
    print(f"ruckig {ruckig.__version__}; acceleration limit {ACCELERATION} rad/s^2, the models' velocity limits; "
          f"{count} random goals per robot, from rest")
    for name in ("ur5e", "panda"):
        robot = load_robot(name)
        pairs = goals(robot, count, rng)
        durations(robot, pairs)
        costs(robot, pairs, seconds, rng)


if __name__ == "__main__":
    main()
