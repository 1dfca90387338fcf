"""The `velkin` command line: velocity kinematics of robot arms from the shell.

Each subcommand lives in velkin_nodes.commands.<name> with add_parser(subparsers) and run(args).
Errors in the input (VelkinError) print one line on stderr and exit with status 2.
"""

import argparse
import importlib
import re
import sys

from velkin_core.errors import VelkinError

COMMANDS = ("jacobian", "resolve", "torque", "trajectory", "analyze", "teleop", "demo", "bag")

_NEGATIVE_VALUE = re.compile(r"^-[\d.]")


def join_negative_values(argv):
    """Let `--q -0.5,1.2` work as typed: argparse would take '-0.5,1.2' for an option."""
    out = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_VALUE.match(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def build_parser():
    parser = argparse.ArgumentParser(
        prog="velkin",
        description="Velocity kinematics of robot arms: Jacobians, singularities, resolved rates, statics, trajectories.",
        epilog="Run `velkin COMMAND --help` for the options of each command. "
        "Robots: a built-in name (planar2r, planar3r, scara, stanford, elbow, puma560, ur5e, panda), "
        "a .urdf file or a DH .yaml file (schema in the README).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"velkin_nodes.commands.{name}").add_parser(sub)
    return parser


def main(argv=None):
    argv = join_negative_values(sys.argv[1:] if argv is None else list(argv))
    args = build_parser().parse_args(argv)
    try:
        return args.run(args) or 0
    except VelkinError as e:
        print(f"velkin {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
