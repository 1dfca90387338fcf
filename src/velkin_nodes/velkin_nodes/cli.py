"""The `velkin` command line: velocity kinematics of robot arms from the shell.

Each subcommand lives in velkin_nodes.commands.<name> with add_parser(subparsers) and run(args). A command module
imports only what its options need; run() imports the implementation, so `velkin CMD --help` loads no numpy, numba or
rclpy, and a run loads what that command uses (its kernels from numba's cache as they are first called). A run parses
with the parser of its own command only (``build_parser(command)``).
Errors in the input (VelkinError) print one line on stderr and exit with status 2.
"""

import argparse
import gc
import importlib
import os
import re
import sys

from velkin_core.errors import VelkinError

COMMANDS = ("jacobian", "fk", "resolve", "torque", "trajectory", "analyze", "teleop", "demo", "bag")

# Commands that compute one answer, print it and end: start-up (numba and the kernels it loads) is most of their time,
# they make almost no garbage (the cyclic collector stays off while they run) and they leave without a teardown (main).
ONE_SHOT = frozenset({"jacobian", "fk", "resolve", "torque", "trajectory"})
# Commands that load numba while they run and make no cyclic garbage after that: the collector stays off for them too
# (two full collections of numba's objects took 54 ms of `velkin analyze`'s start-up; a 300,000-message analysis left
# no cyclic garbage). A fleet analysis turns it on again (commands.analyze: Dask's client makes cycles).
UNCOLLECTED = ONE_SHOT | {"analyze"}
# One-shot commands that evaluate their formulas at one configuration: as the program, they interpret the kernels
# rather than import numba and load machine code (velkin_core.jit.interpret_kernels), several times quicker.
INTERPRETED = frozenset({"jacobian", "fk", "torque"})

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


def command_of(argv):
    """The subcommand ``argv`` names (its first argument), or None (no command, an option such as --help, a typo)."""
    return argv[0] if argv and argv[0] in COMMANDS else None


def build_parser(command=None):
    """The parser of `velkin`: with every subcommand, or with ``command``'s alone (what a run of it needs)."""
    parser = argparse.ArgumentParser(
        prog="velkin",
        description="Velocity kinematics of robot arms: Jacobians, singularities, resolved rates, statics, trajectories.",
        epilog="Run `velkin COMMAND --help` for the options of each command. "
        "Robots: a built-in name (planar2r, planar3r, scara, stanford, elbow, puma560, ur5e, panda), "
        "a .urdf file or a DH .yaml file (schema in the README).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if command is None else (command,):
        importlib.import_module(f"velkin_nodes.commands.{name}").add_parser(sub)
    return parser


def main(argv=None):
    """Run `velkin ARGV` (default: this program's arguments); the exit status.

    Start-up imports many long-lived objects (numba's) and makes little garbage, so the cyclic collector is off until
    the command runs, and for the commands of UNCOLLECTED until they end (the collector's state is restored on return).
    When ``argv`` is None the process ends after this call: the commands of INTERPRETED interpret the kernels, and a
    one-shot command (or a run that set ``args.nothing_to_close``) ends it here (``leave``).
    """
    program, collecting = argv is None, gc.isenabled()
    gc.disable()
    try:
        argv = join_negative_values(sys.argv[1:] if program else list(argv))
        args = build_parser(command_of(argv)).parse_args(argv)
        if collecting and args.command not in UNCOLLECTED:
            gc.enable()
        if program and args.command in INTERPRETED:
            from velkin_core.jit import interpret_kernels

            interpret_kernels()
        try:
            status = args.run(args) or 0
        except VelkinError as e:
            print(f"velkin {args.command}: error: {e}", file=sys.stderr)
            status = 2
    finally:
        (gc.enable if collecting else gc.disable)()
    if program and (args.command in ONE_SHOT or getattr(args, "nothing_to_close", False)):
        leave(status)
    return status


def leave(status):
    """End this process now with ``status``, its output flushed, without the interpreter's teardown: freeing numba's
    hundreds of thousands of objects one by one costs a one-shot command about 0.3 s of CPU (the analysis of a bag
    0.7 s), and such a run has nothing else to close: it wrote stdout, stderr and closed files only."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except OSError:  # e.g. stdout closed by the reader (| head): Python's own exit reports that as status 120
        status = status or 120
    os._exit(status)


if __name__ == "__main__":
    sys.exit(main())
