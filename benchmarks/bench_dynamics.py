"""Dynamics and trajectory speed: velkin_core against Pinocchio and a plain baseline, measured in the same run.

    python benchmarks/bench_dynamics.py [--quick]

Dynamics: velkin's compiled kernels (velkin_core.rigid_body) against Pinocchio 4 called from Python,
on the UR5e (velkin and Pinocchio both load the built-in ur5e.urdf) and the 7-DoF Panda (Pinocchio's
model built here from velkin's chain: joint placements, axes and inertias, checked to agree first).
Single calls use the workspace's entry points (``DynamicsWorkspace.rnea`` etc., buffers owned by the
workspace, as Pinocchio's Data), the public functions given that workspace and the one-line calls without one
(``rnea(robot, q, qd, qdd)``: a new array each call); a batch is one call over N = 100,000 configurations (its
chunks on the ``velkin_core.batches`` threads; its CPU time is printed too) against a Python loop of Pinocchio
calls. Targets: RNEA and g(q) <= 1.0x Pinocchio's ``rnea`` / ``computeGeneralizedGravity`` per call through the
workspace (issue 10); the one-line rnea, gravity_torques and mass_matrix <= 1.5x Pinocchio's ``rnea``,
``computeGeneralizedGravity`` and ``crba`` per call; batched RNEA, g(q) and M(q) >= 3x a Pinocchio loop's
throughput (issue 20).
Trajectory sampling: ``Trajectory.sample`` of 1,000 points x 7 joints against a loop that evaluates
each joint's polynomial and its derivatives with numpy.polyval, sample by sample (issue 4: <= 1 ms).
Timings alternate between the functions compared, so each ratio is taken under one machine load
(median of 3 rounds); the "speed-up" column is baseline time / velkin time (>= 1: velkin is faster).
"""

import argparse
import os
import time

import numpy as np
import pinocchio as pin
from pinocchio_model import pinocchio_model
from timing import per_call

from velkin_core import load_robot
from velkin_core.batches import THREADS
from velkin_core.dynamics import DynamicsWorkspace, gravity_torques, mass_matrix, rnea
from velkin_core.trajectory import quintic, via_points

UR5E_URDF = os.path.join(os.path.dirname(__file__), "..", "src", "velkin_core", "velkin_core", "robots", "ur5e.urdf")


def naive_sample(traj, t):
    """Sample by sample, joint by joint: find the piece, then numpy.polyval of q and of its two derivatives."""
    out = np.empty((3, len(t), traj.n))
    for k, tk in enumerate(t):
        for j in range(traj.n):
            piece = int(np.searchsorted(traj.breaks[1:-1, j], tk, side="right"))
            c = traj.coefs[piece, ::-1, j]  # highest power first
            tau = tk - traj.breaks[piece, j]
            out[:, k, j] = np.polyval(c, tau), np.polyval(np.polyder(c), tau), np.polyval(np.polyder(c, 2), tau)
    return out


def row(name, ours, base, unit=1e6, fmt="12.2f"):
    print(f"{name:56} {ours * unit:{fmt}} {base * unit:{fmt}} {base / ours:8.2f}x")


def batch_cpu(fn, N, rounds=3):
    """Median process CPU time per configuration (s) of one batch call: all the batch's threads together."""
    times = []
    for _ in range(rounds):
        t0 = time.process_time()
        fn()
        times.append((time.process_time() - t0) / N)
    return float(np.median(times))


def dynamics_rows(name, robot, model, seconds, N, rng):
    """The single-call and batch lines of one robot; returns the time ratios velkin / Pinocchio (workspace and one-line
    calls) and the batches' throughput ratios."""
    data, ws = model.createData(), DynamicsWorkspace(robot)
    q, qd, qdd = rng.uniform(-2, 2, (3, robot.n))
    F = rng.normal(size=6)
    tool = model.getFrameId("tool" if model.existFrame("tool") else robot.tip)
    pin_rnea, pin_gravity, pin_crba = (lambda: pin.rnea(model, data, q, qd, qdd)), (lambda: pin.computeGeneralizedGravity(model, data, q)), (lambda: pin.crba(model, data, q))
    assert np.allclose(ws.rnea(q, qd, qdd), pin_rnea(), atol=1e-9), "the models disagree"
    assert np.allclose(ws.gravity_torques(q), pin_gravity(), atol=1e-9) and np.allclose(ws.mass_matrix(q), pin_crba(), atol=1e-9)
    ratios = {}

    def timed(label, key, ours, base):
        t_ours, t_base = per_call(ours, base, seconds=seconds)
        row(f"{name} {label} (us)", t_ours, t_base)
        ratios[key] = t_ours / t_base

    timed("RNEA single call, workspace", "rnea ws", lambda: ws.rnea(q, qd, qdd), pin_rnea)
    timed("RNEA, rnea(..., workspace=ws)", "rnea fn ws", lambda: rnea(robot, q, qd, qdd, workspace=ws), pin_rnea)
    timed("RNEA, one-line rnea(robot, q, qd, qdd)", "rnea", lambda: rnea(robot, q, qd, qdd), pin_rnea)

    def pin_rnea_wrench():
        return pin.rnea(model, data, q, qd, qdd) + pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL).T @ F

    assert np.allclose(rnea(robot, q, qd, qdd, wrench=F, frame="tool", workspace=ws), pin_rnea_wrench(), atol=1e-9)
    timed("RNEA + tool wrench (vs rnea + J^T F)", "rnea wrench", lambda: rnea(robot, q, qd, qdd, wrench=F, frame="tool", workspace=ws), pin_rnea_wrench)
    timed("g(q) single call, workspace", "g ws", lambda: ws.gravity_torques(q), pin_gravity)
    timed("g(q), gravity_torques(..., workspace=ws)", "g fn ws", lambda: gravity_torques(robot, q, workspace=ws), pin_gravity)
    timed("g(q), one-line gravity_torques(robot, q)", "g", lambda: gravity_torques(robot, q), pin_gravity)
    timed("M(q) CRBA single call, workspace", "M ws", lambda: ws.mass_matrix(q), pin_crba)
    timed("M(q), mass_matrix(robot, q, ws)", "M fn ws", lambda: mass_matrix(robot, q, ws), pin_crba)
    timed("M(q), one-line mass_matrix(robot, q)", "M", lambda: mass_matrix(robot, q), pin_crba)
    Q, Qd, Qdd = rng.uniform(-2, 2, (3, N, robot.n))

    def pin_loop(call, shape):
        def loop():
            out = np.empty((N,) + shape)
            for k in range(N):
                out[k] = call(k)
            return out
        return loop

    for label, key, ours, base in (
        ("RNEA", "rnea batch", lambda: rnea(robot, Q, Qd, Qdd), pin_loop(lambda k: pin.rnea(model, data, Q[k], Qd[k], Qdd[k]), (robot.n,))),
        ("g(q)", "g batch", lambda: gravity_torques(robot, Q), pin_loop(lambda k: pin.computeGeneralizedGravity(model, data, Q[k]), (robot.n,))),
        ("M(q)", "M batch", lambda: mass_matrix(robot, Q), pin_loop(lambda k: pin.crba(model, data, Q[k]), (robot.n, robot.n))),
    ):
        assert np.allclose(ours(), base(), atol=1e-9)
        t_ours, t_base = per_call(ours, base, seconds=4 * seconds)
        row(f"{name} {label} batched N={N:,} (us/config)", t_ours / N, t_base / N, fmt="12.3f")
        print(f"{'':56} (velkin's batch: {batch_cpu(ours, N) * 1e6:.3f} us/config of CPU on {THREADS} threads)")
        ratios[key] = t_base / t_ours
    return ratios


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run (smoke test)")
    args = ap.parse_args()
    seconds = 0.3 if args.quick else 2.0
    N = 10_000 if args.quick else 100_000
    rng = np.random.default_rng(0)
    print(f"{'case':56} {'velkin':>12} {'pinocchio':>12} {'speed-up':>9}")
    for name, robot, model in (
        ("ur5e", load_robot(UR5E_URDF), pin.buildModelFromUrdf(UR5E_URDF)),
        ("panda", load_robot("panda"), pinocchio_model(load_robot("panda"))),
    ):
        r = dynamics_rows(name, robot, model, seconds, N, rng)
        print(f"{'':56} targets: workspace RNEA {r['rnea ws']:.2f}x and g(q) {r['g ws']:.2f}x Pinocchio's time (<= 1.0x)")
        print(f"{'':56}          one-line rnea / gravity_torques / mass_matrix {r['rnea']:.2f}x / {r['g']:.2f}x / {r['M']:.2f}x Pinocchio's time (<= 1.5x)")
        print(f"{'':56}          batched RNEA / g / M {r['rnea batch']:.1f}x / {r['g batch']:.1f}x / {r['M batch']:.1f}x a Pinocchio loop's throughput (>= 3x)")

    print(f"{'case':56} {'velkin':>12} {'baseline':>12} {'speed-up':>9}")
    timings = []
    for name, traj in (
        ("quintic", quintic(np.zeros(7), rng.uniform(-2, 2, 7), 2.0)),
        ("spline (10 points)", via_points(rng.uniform(-2, 2, (10, 7)), method="spline", velocity_limits=np.full(7, 2.0), acceleration_limits=np.full(7, 5.0))),
    ):
        dt = traj.duration / 999  # 1,000 samples from 0 to the duration
        t, *ours_out = traj.sample(dt)
        assert len(t) == 1000 and np.allclose(ours_out, naive_sample(traj, t), atol=1e-9)
        ours_t, base_t = per_call(lambda: traj.sample(dt), lambda: naive_sample(traj, t), seconds=seconds)
        timings.append(ours_t)
        row(f"{name} sample 1,000 x 7 (ms)", ours_t, base_t, unit=1e3, fmt="12.3f")
    print(f"{'':56} target: sampling <= 1 ms (" + " / ".join(f"{x * 1e3:.2f}x" for x in timings) + " the target here)")


if __name__ == "__main__":
    main()
