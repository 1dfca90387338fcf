"""Parsing and printing shared by the subcommands' run functions (their shared options: velkin_nodes.commands.options)."""

import numpy as np

from velkin_core.errors import VelkinError
from velkin_core.loader import load_robot


def robot_from_args(args):
    return load_robot(args.robot, base=args.base, tip=args.tip)


def parse_vector(text, field, n=None):
    """'a,b,c' -> float array; wrong count or a non-number raises VelkinError naming the field."""
    parts = [s for s in (text or "").replace(" ", "").split(",") if s != ""]
    try:
        values = np.array([float(s) for s in parts])
    except ValueError:
        raise VelkinError(f"{field}: {text!r} is not a comma-separated list of numbers") from None
    if n is not None and values.size != n:
        raise VelkinError(f"{field}: expected {n} values, got {values.size} ({text!r})")
    if not np.all(np.isfinite(values)):
        raise VelkinError(f"{field}: values must be finite, got {text!r}")
    return values


def parse_q(text, robot):
    """Joint values in chain order; the message lists the joint names when the count is wrong."""
    values = parse_vector(text, "--q")
    if values.size != robot.n:
        raise VelkinError(
            f"--q: expected {robot.n} values for {robot.name} joints {list(robot.joint_names)}, got {values.size} ({text!r})"
        )
    return values


def format_matrix(M, row_labels, col_labels, width=10, digits=4):
    """A fixed-width table for the terminal; columns widen to fit the longest label."""
    width = max([width] + [len(c) for c in col_labels])
    head = " " * 6 + "".join(f"{c:>{width + 1}}" for c in col_labels)
    rows = [f"{r:<6}" + "".join(f"{v:>{width + 1}.{digits}f}" for v in row) for r, row in zip(row_labels, np.atleast_2d(M))]
    return "\n".join([head] + rows)
