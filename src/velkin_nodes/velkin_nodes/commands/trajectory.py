"""velkin trajectory: a synchronised joint-space trajectory sampled at a fixed step, in the user's units."""

from velkin_core.errors import VelkinError

from .options import add_robot_options

PROFILES = ("cubic", "quintic", "lspb", "jerk_limited")  # functions of velkin_core.trajectory, and jerk_limited's


def add_parser(sub):
    p = sub.add_parser(
        "trajectory",
        help="sample a cubic, quintic, LSPB or jerk-limited joint trajectory from Q0 to QF",
        description="Sample a trajectory from rest at Q0 to rest at QF, all joints arriving together: t, positions, "
        "velocities, accelerations. Units are the user's: degrees in, degrees out (s, deg/s, deg/s^2; metres for a "
        "model's prismatic joints). Without --duration the limits set it: --max-velocity / --max-acceleration, and "
        "with --robot the model's velocity limits (converted to deg/s); the slowest joint sets the time. "
        "--profile jerk_limited (ruckig) is time-optimal within --max-jerk too, which it needs.",
        epilog="Examples: velkin trajectory --q0 15 --qf 75 --duration 3 --json;  "
        "velkin trajectory --robot ur5e --q0 0,0,0,0,0,0 --qf 90,-45,30,0,45,0 --profile lspb --max-acceleration 120;  "
        "velkin trajectory --robot ur5e --q0 0,0,0,0,0,0 --qf 90,-45,30,0,45,0 --profile jerk_limited "
        "--max-acceleration 120 --max-jerk 600",
    )
    add_robot_options(p, required=False)
    p.add_argument("--q0", required=True, metavar="Q", help="start, comma-separated (deg; m for prismatic joints)")
    p.add_argument("--qf", required=True, metavar="Q", help="goal, comma-separated, as many values as --q0")
    p.add_argument("--duration", type=float, metavar="T", help="duration in s (default: from the limits)")
    p.add_argument("--profile", choices=PROFILES, default="cubic",
                   help="cubic, quintic, lspb or jerk_limited (default: cubic)")
    p.add_argument("--dt", type=float, default=0.01, metavar="DT", help="sample step in s (default: 0.01)")
    p.add_argument("--max-velocity", metavar="V", help="velocity limit, one value or one per joint (deg/s)")
    p.add_argument("--max-acceleration", metavar="A", help="acceleration limit, one value or one per joint (deg/s^2)")
    p.add_argument("--max-jerk", metavar="J", help="jerk limit of --profile jerk_limited, one value or one per joint (deg/s^3)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(run=run)


def _profile(name):
    """The velkin_core function that makes a --profile trajectory; ruckig (jerk_limited) is imported only for its own."""
    if name == "jerk_limited":
        from velkin_core.jerk_limited import jerk_limited

        return jerk_limited
    from velkin_core import trajectory

    return getattr(trajectory, name)


def _limit_option(text, field, n):
    import numpy as np

    from .common import parse_vector

    if text is None:
        return np.full(n, np.inf)
    values = parse_vector(text, field)
    if values.size not in (1, n):
        raise VelkinError(f"{field}: expected 1 or {n} values, got {values.size} ({text!r})")
    if np.any(values <= 0):
        raise VelkinError(f"{field}: limits must be > 0, got {text!r}")
    return np.broadcast_to(values, (n,)).copy()


def run(args):
    import numpy as np

    from ..json_output import print_json
    from .common import parse_vector, robot_from_args

    q0 = parse_vector(args.q0, "--q0")
    qf = parse_vector(args.qf, "--qf", q0.size)
    n, names = q0.size, None
    velocity = _limit_option(args.max_velocity, "--max-velocity", n)
    acceleration = _limit_option(args.max_acceleration, "--max-acceleration", n)
    if args.robot is not None:
        robot = robot_from_args(args)
        if n != robot.n:
            raise VelkinError(f"--q0: expected {robot.n} values for {robot.name} joints {list(robot.joint_names)}, got {n}")
        names = list(robot.joint_names)
        model = np.where(robot.is_revolute, np.degrees(robot.velocity_limits), robot.velocity_limits)
        velocity = np.minimum(velocity, model)
    limits = {"velocity_limits": velocity, "acceleration_limits": acceleration}
    if args.profile == "jerk_limited":
        if args.max_jerk is None:
            raise VelkinError("--max-jerk: required with --profile jerk_limited")
        limits["jerk_limits"] = _limit_option(args.max_jerk, "--max-jerk", n)
    elif args.max_jerk is not None:
        raise VelkinError(f"--max-jerk: only --profile jerk_limited has a jerk limit, got --profile {args.profile}")
    elif args.duration is None and np.all(np.isinf(velocity)) and np.all(np.isinf(acceleration)):
        raise VelkinError("--duration: required unless --robot (with velocity limits), --max-velocity or --max-acceleration give limits")
    labels = names or [f"q{k + 1}" for k in range(n)]
    traj = _profile(args.profile)(q0, qf, args.duration, joint_names=labels, **limits)
    t, q, qd, qdd = traj.sample(args.dt)
    if args.json:
        out = {"profile": args.profile, "duration": traj.duration}
        if names is not None:
            out["joint_names"] = names
        out.update({"t": t, "positions": q, "velocities": qd, "accelerations": qdd})
        print_json(out)
        return 0
    peak_v, peak_a = traj.peaks()
    print(f"{args.profile}: {traj.duration:.6g} s, {len(t)} samples every {args.dt:g} s; positions (deg):")
    width = max([10] + [len(s) for s in labels])
    print(f"{'t':>8}" + "".join(f"{s:>{width + 1}}" for s in labels))
    for ti, row in zip(t, q):
        print(f"{ti:>8.3f}" + "".join(f"{v:>{width + 1}.4f}" for v in row))
    print("peak |velocity| (deg/s): " + ", ".join(f"{v:.6g}" for v in peak_v))
    print("peak |acceleration| (deg/s^2): " + ", ".join(f"{v:.6g}" for v in peak_a))
    return 0
