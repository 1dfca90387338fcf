"""velkin demo: the node suite on the built-in UR5e, no hardware, recorded to bags/demo/."""

import time


def add_parser(sub):
    p = sub.add_parser(
        "demo",
        help="run every node on a simulated UR5e, drive it through a wrist singularity, record a bag, print a summary",
        description="Starts sim_arm (a MuJoCo UR5e behind ros2_control's controller topics: mass, gravity, effort "
        "limits), twist_resolver (feedback mode, its velocity commands to the simulated arm), jacobian_server (URDF "
        "from /robot_description), wrench_to_torque (gravity compensation), trajectory_generator (its plan to the "
        "arm's trajectory interface) and bag_recorder in one process; sends a scripted teleop twist sequence through "
        "the UR5e wrist singularity, a trajectory goal and a wrench (the simulated tool is pushed back by it); "
        "records every topic and prints a summary, the commanded and the achieved tool twist among it. Takes about 15 s.",
        epilog="The bag opens in Foxglove, `ros2 bag info`, rosbags and `velkin analyze`.",
    )
    p.add_argument("--output", default="bags/demo", metavar="DIR",
                   help="bag directory to write; a previous demo bag there is replaced (default: %(default)s)")
    p.add_argument("--time-scale", type=float, default=1.0, metavar="S",
                   help="scale the script's durations (speeds scale inversely; default: %(default)s)")
    p.add_argument("--integrate", action="store_true",
                   help="no physics: twist_resolver integrates its own commands (integrate mode) instead of sim_arm")
    p.set_defaults(run=run)


def run(args):
    from velkin_core.errors import VelkinError

    if not 0.2 <= args.time_scale <= 5.0:
        raise VelkinError(f"--time-scale: expected a value in [0.2, 5], got {args.time_scale}")
    from velkin_nodes import demo

    t0 = time.monotonic()
    summary, topics, robot = demo.run(args.output, args.time_scale, integrate=args.integrate)
    demo.print_summary(summary, topics, robot, args.output)
    print(f"done in {time.monotonic() - t0:.1f} s")
    return 0
