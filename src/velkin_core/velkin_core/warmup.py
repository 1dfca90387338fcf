"""Compile (or load from the cache) every kernel of velkin_core's hot paths, before they are needed.

``make setup`` runs ``python -m velkin_core.warmup`` so that no user meets a compiling kernel, and
the nodes call ``warm_up(robot)`` before they create their subscriptions. Kernels are compiled per
argument types, not per robot, so warming up on one built-in robot serves every robot.

``python -m velkin_core.warmup --jobs N`` compiles the parts in N processes at once (a cold cache on N cores in a
fraction of the time). numba rewrites a kernel's cache index without a lock, so an overload that two processes save
at the same moment can drop out of the index: a last pass in a fresh process (this one) loads every part and compiles
whatever is missing, so the cache ends complete either way.
"""

import argparse
import subprocess
import sys
import time

import numpy as np


def warm_up(robot=None, parts=None):
    """Run each hot path of ``parts`` (names of PARTS, default: all) once on ``robot`` (default: the built-in
    ur5e); returns the seconds it took."""
    from .loader import load_robot

    start = time.perf_counter()
    robot = load_robot("ur5e") if robot is None else robot
    q = np.zeros(robot.n)
    Q = np.zeros((2, robot.n))
    for name in PARTS if parts is None else parts:
        PARTS[name](robot, q, Q)
    return time.perf_counter() - start


def _warm_kinematics(robot, q, Q):
    """FK, link poses and Jacobians in every frame: workspace entry points (behind the one-line calls too), the
    general single path (a named link or frame) and the batches."""
    from .kinematics import KinematicsWorkspace, fk, jacobian, link_poses

    for frame in ("base", "tool", "space"):
        KinematicsWorkspace(robot, frame).jacobian(q)
        jacobian(robot, q, frame, link=robot.tip)
        jacobian(robot, Q, frame)
    KinematicsWorkspace(robot).pose(q)
    fk(robot, q), fk(robot, q, robot.tip), fk(robot, Q), link_poses(robot, q), link_poses(robot, Q)


def _warm_dynamics(robot, q, Q):
    """J_dot, J^T F and, if every link has inertia, RNEA, g, M and C: workspace entry points, compiled single and batch paths."""
    from .dynamics import DynamicsWorkspace, coriolis_matrix, coriolis_torques, gravity_torques, mass_matrix, rnea
    from .jdot import jacobian_dot
    from .statics import joint_torques

    F = np.zeros(6)
    jacobian_dot(robot, q, q), jacobian_dot(robot, Q, Q), joint_torques(robot, q, F), joint_torques(robot, Q, F)
    if any(j.inertial is None for j in robot.joints):
        return
    ws = DynamicsWorkspace(robot)
    ws.rnea(q, q, q), ws.gravity_torques(q), ws.mass_matrix(q), coriolis_torques(robot, q, q, ws)
    for x in (list(q), Q):  # the checked (non-specialized) single path and the batches
        rnea(robot, x, x, x, wrench=F), gravity_torques(robot, x), mass_matrix(robot, x), coriolis_matrix(robot, x, x)


def _warm_singularity(robot, q, Q):
    """Singularity metrics (one configuration and batches) and the recording analysis."""
    from .linalg import symmetric_eigenvalues_3
    from .recording import RecordingAnalyzer
    from .singularity import SingularityAnalyzer

    SingularityAnalyzer(robot).analyze(q + 0.1)
    symmetric_eigenvalues_3(np.eye(3))
    recording = RecordingAnalyzer(robot)
    recording.add(np.arange(8.0), np.tile(q + 0.1, (8, 1)), wrench=np.zeros((8, 6)))
    recording.finish()


def _warm_resolver(robot, q, Q):
    """The resolver's fused step (compiled when a Resolver is made), its acceleration solve and public helpers."""
    from .resolver import Resolver, joint_limit_gradient, max_task_scale
    from .resolver_kernels import task_scaling_factor

    resolver = Resolver(robot)
    resolver.step(q, np.zeros(6), 0.01), resolver.acceleration(q, q, np.zeros(6))
    ones = np.ones(robot.n)
    joint_limit_gradient(q, -ones, ones), task_scaling_factor(ones, q, -ones, ones), max_task_scale(ones, ones, -ones, ones)


def _warm_smoothing(robot, q, Q):
    """The acceleration / jerk limiter of joint velocity commands: its node specialization, the checked entry point and
    the braking scale of an approach."""
    from .smoothing import approach_scale, compiled_smoother, smooth_velocity

    ones = np.ones(robot.n)
    compiled_smoother()(q, q, q, q, 0.01, ones, -ones, ones, ones, ones, np.empty((4, robot.n)), np.empty(robot.n))
    smooth_velocity(q, q, q, q, 0.01, ones, -ones, ones, ones, ones)
    approach_scale(ones, ones, ones, ones, 0.01)


#: The hot paths by area, as the nodes name the ones they use.
PARTS = {"kinematics": _warm_kinematics, "dynamics": _warm_dynamics, "singularity": _warm_singularity, "resolver": _warm_resolver,
         "smoothing": _warm_smoothing}


#: The parts in the order the processes of ``--jobs`` take them, the slowest to compile first.
_BY_COST = ("resolver", "dynamics", "singularity", "kinematics", "smoothing")


def main(argv=None):
    """``python -m velkin_core.warmup [--jobs N]``: warm the kernel cache and say how long it took."""
    ap = argparse.ArgumentParser(prog="python -m velkin_core.warmup", description=main.__doc__)
    ap.add_argument("--jobs", type=int, default=1, help="processes that compile the parts at once (default: 1)")
    ap.add_argument("--parts", help="comma-separated names of PARTS to warm (default: all)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs: expected a number >= 1, got {args.jobs}")
    start = time.perf_counter()
    if args.jobs > 1:
        groups = [",".join(_BY_COST[k :: args.jobs]) for k in range(min(args.jobs, len(_BY_COST)))]
        workers = [subprocess.Popen([sys.executable, "-m", "velkin_core.warmup", "--parts", g]) for g in groups]
        if any(w.wait() != 0 for w in workers):
            sys.exit("velkin_core: a warm-up process failed")
    from .jit import compilations

    parts = None if args.parts is None else args.parts.split(",")
    warm_up(parts=parts)
    what = "" if parts is None else f" ({args.parts})"
    late = f"; {args.jobs} processes, then {compilations()} compiled by the last pass" if args.jobs > 1 else ""
    print(f"velkin_core: kernels{what} compiled and cached in {time.perf_counter() - start:.1f} s{late}", file=sys.stderr)


if __name__ == "__main__":
    main()
