"""Compile (or load from the cache) every kernel of velkin_core's hot paths, before they are needed.

``make setup`` runs ``python -m velkin_core.warmup`` so that no user meets a compiling kernel, and
the nodes call ``warm_up(robot)`` before they create their subscriptions. Kernels are compiled per
argument types, not per robot, so warming up on one built-in robot serves every robot.

``python -m velkin_core.warmup --jobs N`` compiles the pieces of the parts (``_BY_COST``) in a pool of N processes
(a cold cache on N cores in a fraction of the time): each process takes the next piece as it finishes one, in an
order that compiles the kernels several parts share (the Jacobians, the dynamics workspace) once, before the pieces
that load them. numba rewrites a kernel's cache index without a lock, so an overload that two processes save at the
same moment can drop out of the index: a last pass in a fresh process (this one) loads every part and compiles
whatever is missing, so the cache ends complete either way.
"""

import argparse
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed

import numpy as np


def warm_up(robot=None, parts=None):
    """Run each hot path of ``parts`` (names of PARTS, default: all) once on ``robot`` (default: the built-in
    ur5e); returns the seconds it took."""
    return _warm_pieces([piece for name in (PARTS if parts is None else parts) for piece in PARTS[name]], robot)


def _warm_pieces(pieces, robot=None):
    """Run each warm-up function of ``pieces`` once on ``robot`` (default: the built-in ur5e); returns the seconds."""
    from .loader import load_robot

    start = time.perf_counter()
    robot = load_robot("ur5e") if robot is None else robot
    q = np.zeros(robot.n)
    Q = np.zeros((2, robot.n))
    for piece in pieces:
        piece(robot, q, Q)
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


def _warm_jacobian_dot_and_statics(robot, q, Q):
    """J_dot and J^T F (single and batch paths)."""
    from .jdot import jacobian_dot
    from .statics import joint_torques

    F = np.zeros(6)
    jacobian_dot(robot, q, q), jacobian_dot(robot, Q, Q), joint_torques(robot, q, F), joint_torques(robot, Q, F)


def _has_inertia(robot):
    """Whether every link has an inertia, as RNEA, g, M and C need."""
    return all(j.inertial is not None for j in robot.joints)


def _warm_rigid_body(robot, q, Q):
    """If every link has inertia, RNEA, g, M and C of one configuration: the workspace entry points (compiled when a
    DynamicsWorkspace is made, as every batch call makes one too) and the checked (non-specialized) single path."""
    from .dynamics import DynamicsWorkspace, coriolis_matrix, coriolis_torques, gravity_torques, mass_matrix, rnea

    if not _has_inertia(robot):
        return
    ws = DynamicsWorkspace(robot)
    ws.rnea(q, q, q), ws.gravity_torques(q), ws.mass_matrix(q), coriolis_torques(robot, q, q, ws)
    x = list(q)
    rnea(robot, x, x, x, wrench=np.zeros(6)), gravity_torques(robot, x), mass_matrix(robot, x), coriolis_matrix(robot, x, x)


def _warm_rigid_body_batches(robot, q, Q):
    """If every link has inertia, the batches of RNEA, g, M and C."""
    from .dynamics import coriolis_matrix, gravity_torques, mass_matrix, rnea

    if not _has_inertia(robot):
        return
    rnea(robot, Q, Q, Q, wrench=np.zeros(6)), gravity_torques(robot, Q), mass_matrix(robot, Q), coriolis_matrix(robot, Q, Q)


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


#: The hot paths by area, as the nodes name the ones they use: each the pieces that warm it.
PARTS = {"kinematics": (_warm_kinematics,),
         "dynamics": (_warm_jacobian_dot_and_statics, _warm_rigid_body, _warm_rigid_body_batches),
         "singularity": (_warm_singularity,), "resolver": (_warm_resolver,), "smoothing": (_warm_smoothing,)}


#: Every piece of PARTS once, in the order the processes of ``--jobs`` take them: the longest first (seconds of each in
#: a pool of 2 on a cold cache: resolver 29 with the kernels it shares cached, rigid body 24, batches 17, singularity
#: 15, kinematics 12, J_dot and J^T F 6, smoothing 3), except that kinematics (the Jacobians nearly every other piece
#: calls) and the rigid body (its DynamicsWorkspace, which the batches make too) come before the pieces that load their
#: kernels, so that no two processes compile those at once.
_BY_COST = (_warm_kinematics, _warm_rigid_body, _warm_resolver, _warm_rigid_body_batches, _warm_singularity,
            _warm_jacobian_dot_and_statics, _warm_smoothing)


def _piece_name(piece):
    """The part a piece belongs to and, if the part has several, which piece it is: "dynamics: rigid_body_batches"."""
    part = next(name for name, pieces in PARTS.items() if piece in pieces)
    return part if len(PARTS[part]) == 1 else f"{part}: {piece.__name__.removeprefix('_warm_')}"


def _warm_piece(index):
    """In a pool process: warm ``_BY_COST[index]``; returns the line that says how long it took."""
    seconds = _warm_pieces([_BY_COST[index]])
    return f"velkin_core: kernels ({_piece_name(_BY_COST[index])}) compiled and cached in {seconds:.1f} s"


def main(argv=None):
    """``python -m velkin_core.warmup [--jobs N]``: warm the kernel cache and say how long it took."""
    ap = argparse.ArgumentParser(prog="python -m velkin_core.warmup", description=main.__doc__)
    ap.add_argument("--jobs", type=int, default=1, help="processes that compile the parts at once (default: 1)")
    ap.add_argument("--parts", help="comma-separated names of PARTS to warm (default: all)")
    args = ap.parse_args(argv)
    if args.jobs < 1:
        ap.error(f"--jobs: expected a number >= 1, got {args.jobs}")
    start = time.perf_counter()
    if args.jobs > 1:  # forked before this process imports numba; a process that dies fails the warm-up
        with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("fork")) as pool:
            for done in as_completed([pool.submit(_warm_piece, k) for k in range(len(_BY_COST))]):
                print(done.result(), file=sys.stderr)
    from .jit import compilations

    parts = None if args.parts is None else args.parts.split(",")
    warm_up(parts=parts)
    what = "" if parts is None else f" ({args.parts})"
    late = f"; {args.jobs} processes, then {compilations()} compiled by the last pass" if args.jobs > 1 else ""
    print(f"velkin_core: kernels{what} compiled and cached in {time.perf_counter() - start:.1f} s{late}", file=sys.stderr)


if __name__ == "__main__":
    main()
