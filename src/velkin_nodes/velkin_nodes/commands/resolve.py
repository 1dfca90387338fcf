"""velkin resolve: the joint velocities that produce a tool twist at one configuration (velkin_core.resolver)."""

from velkin_core.conventions import ROWS, STATUSES
from velkin_core.errors import VelkinError

from .options import add_q_option, add_robot_options


def add_parser(sub):
    p = sub.add_parser(
        "resolve",
        help="joint velocities for a tool twist: exact, damped near singularities, within the joint limits",
        description="Resolve a twist [vx, vy, vz, wx, wy, wz] of the tool (m/s, rad/s; the velocity of the tool origin, "
        "components in the --frame axes) into joint velocities at joint values Q. Near a singularity the solution is "
        "damped; joints that would exceed their velocity limits (or cross a position limit within --dt) are saturated "
        "and the twist redistributed over the others, and only if that fails the whole twist is scaled down, keeping "
        f"its direction. Status: {', '.join(STATUSES)} (README, 'Resolving twists').",
        epilog="Example: velkin resolve --robot ur5e --q 0,-1.2,1.1,0,1,0 --twist 0.05,0,0,0,0,0.1 --json",
    )
    add_robot_options(p)
    add_q_option(p)
    p.add_argument("--twist", required=True, metavar="V", help="vx,vy,vz,wx,wy,wz (m/s, rad/s)")
    p.add_argument("--frame", default="base", metavar="FRAME", help="axes of the twist: base, tool, or a link of the chain (default: base)")
    p.add_argument(
        "--damping",
        default="auto",
        metavar="D",
        help="auto: adaptive damped least squares near singularities; none: plain pseudo-inverse; "
        "or a fixed damping factor lambda >= 0 (default: auto)",
    )
    p.add_argument(
        "--task",
        metavar="ROWS",
        help=f"twist components to achieve, e.g. vx,vy,wz; the others are free (from {','.join(ROWS)}; "
        "default: all six, or the rows a shorter arm spans, e.g. vx,vy for planar2r)",
    )
    p.add_argument("--dt", default="0.01", metavar="S", help="control period for the position limits, s (default: 0.01)")
    p.add_argument("--no-limits", action="store_true", help="ignore the model's velocity and position limits")
    p.add_argument("--json", action="store_true", help="print one JSON object: qdot, achieved_twist, scale, status, singular_values")
    p.set_defaults(run=run)


def parse_damping(text):
    """'auto' | 'none' | a number >= 0 -> the Resolver's damping argument."""
    from .common import parse_vector

    if text in ("auto", "none"):
        return text
    value = parse_vector(text, "--damping", 1)[0]
    if value < 0:
        raise VelkinError(f"--damping: expected auto, none or a number >= 0, got {text!r}")
    return value


def run(args):
    """The resolver (and its kernels) is imported here: `--help` does not load it."""
    from velkin_core.resolver import Resolver

    from ..json_output import print_json
    from .common import parse_q, parse_vector, robot_from_args

    robot = robot_from_args(args)
    q = parse_q(args.q, robot)
    twist = parse_vector(args.twist, "--twist", 6)
    dt = parse_vector(args.dt, "--dt", 1)[0]
    resolver = Resolver(robot, task=args.task, damping=parse_damping(args.damping), limits=not args.no_limits)
    res = resolver.step(q, twist, dt, frame=args.frame)
    if args.json:
        print_json(
            {
                "qdot": res.qdot,
                "achieved_twist": res.achieved_twist,
                "scale": res.scale,
                "status": res.status,
                "singular_values": res.singular_values,
            }
        )
        return 0
    task = ",".join(ROWS[i] for i in resolver.rows)
    print(f"{robot.name}: twist in frame '{args.frame}' (task {task}): status {res.status}, scale {res.scale:.6g}")
    width = max(len(name) for name in robot.joint_names)
    for name, value, held in zip(robot.joint_names, res.qdot, res.saturated):
        print(f"  {name:<{width}}  {value:>12.6g}" + ("  (at its limit)" if held else ""))
    print("achieved twist: " + ", ".join(f"{r} {v:.6g}" for r, v in zip(ROWS, res.achieved_twist)))
    print("singular values: " + ", ".join(f"{v:.6g}" for v in res.singular_values))
    return 0
