"""velkin fk: forward kinematics, the pose of one frame of an arm in its base frame at one configuration."""

from velkin_core.errors import VelkinError

from .options import add_q_option, add_robot_options


def add_parser(sub):
    p = sub.add_parser(
        "fk",
        help="forward kinematics: the pose of the tool (or of a named frame) in the base frame at a configuration",
        description="Print the pose T (4x4, homogeneous; metres) of a frame of the chain in the base frame at joint "
        "values Q: the tool by default, or --link, any link of the chain or a frame fixed to one (a URDF's fixed "
        "links). Its columns are the frame's axes x, y, z and its origin, in base coordinates.",
        epilog="Example: velkin fk --robot ur5e --q -0.5,1.2,0.3,0,1,0 --json",
    )
    add_robot_options(p)
    add_q_option(p)
    p.add_argument("--link", metavar="NAME", help="the frame whose pose is printed (default: the tool, --tip)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(run=run)


def run(args):
    from velkin_core.kinematics import fk

    from ..json_output import print_json
    from .common import format_matrix, parse_q, robot_from_args

    robot = robot_from_args(args)
    q = parse_q(args.q, robot)
    link = robot.tip if args.link is None else args.link
    if link not in robot.frames:
        raise VelkinError(f"--link: {link!r} is not a frame of {robot.name}; its frames: {sorted(robot.frames)}")
    pose = fk(robot, q, link)
    if args.json:
        print_json({"robot": robot.name, "joint_names": list(robot.joint_names), "q": q, "link": link, "pose": pose})
        return 0
    print(f"{robot.name}: pose of '{link}' in the base frame '{robot.base}'")
    print(format_matrix(pose, ("", "", "", ""), ("x", "y", "z", "origin")))
    print("origin (m): " + ", ".join(f"{v:.6g}" for v in pose[:3, 3]))
    return 0
