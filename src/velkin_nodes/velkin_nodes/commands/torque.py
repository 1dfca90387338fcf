"""velkin torque: joint torques tau = J^T F for a tool wrench, plus gravity compensation g(q)."""

from .options import add_q_option, add_robot_options


def add_parser(sub):
    p = sub.add_parser(
        "torque",
        help="joint torques J^T F for a wrench at the tool, optionally plus gravity compensation g(q)",
        description="Print the joint torques (N m, N for prismatic joints) that hold the wrench F = [f; n] the end "
        "effector exerts on its environment, at the tool origin: tau = J^T F, with J the Jacobian of the wrench's "
        "frame. With --gravity also the torques g(q) that hold the arm up against gravity (0, 0, -9.81) m/s^2 in "
        "the base frame (needs the model's inertial parameters).",
        epilog="Example: velkin torque --robot ur5e --q 0,-1.57,1.57,0,1.57,0 --wrench 0,0,-10,0,0,0 --gravity --json",
    )
    add_robot_options(p)
    add_q_option(p)
    p.add_argument(
        "--wrench",
        default="0,0,0,0,0,0",
        metavar="F",
        help="fx,fy,fz,nx,ny,nz (N, N m) exerted by the end effector, at the tool origin (default: zero)",
    )
    p.add_argument("--frame", choices=("base", "tool"), default="base", help="axes of the wrench: base or tool (default: base)")
    p.add_argument("--gravity", action="store_true", help="add g(q), the gravity-compensation torques")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(run=run)


def run(args):
    """The statics and, with --gravity only, the dynamics are imported here: `--help` loads neither."""
    from velkin_core.statics import joint_torques

    from ..json_output import print_json
    from .common import format_matrix, parse_q, parse_vector, robot_from_args

    robot = robot_from_args(args)
    q = parse_q(args.q, robot)
    wrench = parse_vector(args.wrench, "--wrench", 6)
    effort = joint_torques(robot, q, wrench, frame=args.frame)
    gravity = None
    if args.gravity:
        from velkin_core.dynamics import gravity_torques

        gravity = gravity_torques(robot, q)
        effort = effort + gravity
    if args.json:
        print_json(
            {
                "robot": robot.name,
                "joint_names": list(robot.joint_names),
                "q": q,
                "frame": args.frame,
                "wrench": wrench,
                "gravity": gravity,
                "effort": effort,
            }
        )
        return 0
    rows = [effort] if gravity is None else [effort - gravity, gravity, effort]
    labels = ["effort"] if gravity is None else ["J^T F", "g(q)", "effort"]
    print(f"{robot.name}: joint torques for wrench {wrench.tolist()} ({args.frame} axes, at the tool origin)")
    print(format_matrix(rows, labels, robot.joint_names))
    return 0
