"""velkin jacobian: the Jacobian, tool pose and conditioning of an arm at one configuration.

The options import nothing heavy (so `--help` is quick); what a run needs, the kinematics and the singularity
analysis, is imported by the functions that use it. As its own program the command interprets the kernels
(velkin_nodes.cli, INTERPRETED).
"""

from velkin_core.conventions import FRAMES, ROWS

from .options import add_q_option, add_robot_options


def add_parser(sub):
    p = sub.add_parser(
        "jacobian",
        help="Jacobian, tool pose, singular values, manipulability and singularity class at a configuration",
        description="Print the geometric Jacobian (rows vx vy vz wx wy wz, SI units) of the tool at joint values Q, "
        "with the tool pose, singular values, rank, manipulability sqrt(det(J J^T)), condition number and, near a "
        "singularity, its kind (boundary, interior) and class (wrist, elbow, shoulder; README, 'Resolving twists').",
        epilog="Example: velkin jacobian --robot ur5e --q -0.5,1.2,0.3,0,1,0 --frame tool --json",
    )
    add_robot_options(p)
    add_q_option(p)
    p.add_argument(
        "--frame",
        choices=FRAMES,
        default="base",
        help="base: tool origin, base axes; tool: tool origin, tool axes; space: base origin, base axes (default: base)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    p.set_defaults(run=run)


def conditioning(J):
    """Metrics of the printed Jacobian (velkin_core.singularity): singular values (descending), numerical rank,
    manipulability and condition number over all min(6, n) singular values.

    Manipulability is Yoshikawa's sqrt(det(J J^T)) = prod(sigma_i) (Yoshikawa 1985; Lynch & Park sec. 5.4, mu_3); for arms
    with fewer joints than 6 it is the same product over their n singular values, sqrt(det(J^T J)).
    """
    import numpy as np

    from velkin_core.singularity import metrics_from_singular_values, rank_tolerance

    s = np.linalg.svd(J, compute_uv=False)
    return metrics_from_singular_values(s, s.size, rank_tolerance(s, J.shape))


def singularity(robot, q):
    """The 'singularity' object: task rows, their rank and s_r, and near a singularity its kind and classes."""
    from velkin_core.singularity import SingularityAnalyzer

    a = SingularityAnalyzer(robot).analyze(q)
    return {
        "task": list(a.task),
        "rank": int(a.metrics.rank),
        "sigma_min": float(a.metrics.sigma_min),
        "singular": a.singular,
        "kind": a.kind,
        "classes": list(a.classes),
    }


def run(args):
    from velkin_core.kinematics import jacobian

    from ..json_output import print_json
    from .common import format_matrix, parse_q, robot_from_args

    robot = robot_from_args(args)
    q = parse_q(args.q, robot)
    J, pose = jacobian(robot, q, frame=args.frame, with_pose=True)
    m = conditioning(J)
    s, w, cond = m.singular_values, float(m.manipulability), float(m.condition_number)
    near = singularity(robot, q)
    if args.json:
        print_json(
            {
                "robot": robot.name,
                "joint_names": list(robot.joint_names),
                "q": q,
                "frame": args.frame,
                "jacobian": J,
                "pose": pose,
                "singular_values": s,
                "manipulability": w,
                "condition_number": cond,
                "rank": int(m.rank),
                "singularity": near,
            }
        )
        return 0
    print(f"{robot.name}: {robot.n} joints, {robot.base} -> {robot.tip}, Jacobian in frame '{args.frame}'")
    print(format_matrix(J, ROWS, robot.joint_names))
    print("\ntool pose in the base frame:")
    print(format_matrix(pose, ("", "", "", ""), ("", "", "", "")))
    print("\nsingular values: " + ", ".join(f"{v:.6g}" for v in s))
    print(f"manipulability sqrt(det(J J^T)): {w:.6g}")
    print(f"condition number: {cond:.6g}")
    print(f"rank: {int(m.rank)}")
    rows = ",".join(near["task"])
    if near["singular"]:
        classes = ", ".join(near["classes"]) or "no class for this arm"
        print(f"singular (task {rows}: rank {near['rank']}, sigma_min {near['sigma_min']:.3g}): {near['kind']}; {classes}")
    else:
        print(f"not singular (task {rows}: sigma_min {near['sigma_min']:.6g})")
    return 0
