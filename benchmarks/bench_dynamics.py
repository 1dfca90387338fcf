"""Dynamics and trajectory speed: velkin_core against Pinocchio and a plain baseline, measured in the same run.

    python benchmarks/bench_dynamics.py [--quick]

Dynamics: velkin's compiled kernels (velkin_core.rigid_body) against Pinocchio 4 called from Python,
on the UR5e (velkin and Pinocchio both load the built-in ur5e.urdf) and the 7-DoF Panda (Pinocchio's
model built here from velkin's chain: joint placements, axes and inertias, checked to agree first).
Single calls use the workspace's entry points (``DynamicsWorkspace.rnea`` etc., buffers owned by the
workspace, as Pinocchio's Data) and the public functions; the batch is one call over N configurations
against a Python loop of Pinocchio calls. Targets (issue 10): RNEA and g(q) <= 1.0x Pinocchio's
``rnea`` / ``computeGeneralizedGravity`` per call; batched RNEA >= 3x a Pinocchio loop's throughput.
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

from velkin_core import load_robot
from velkin_core.dynamics import DynamicsWorkspace, gravity_torques, mass_matrix, rnea
from velkin_core.trajectory import quintic, via_points

UR5E_URDF = os.path.join(os.path.dirname(__file__), "..", "src", "velkin_core", "velkin_core", "robots", "ur5e.urdf")


def per_call(*fns, seconds, rounds=3):
    """Mean time per call (s) of each function: medians over ``rounds`` rounds that alternate between them, so that
    each ratio compares timings taken under the same machine load."""
    counts = []
    for fn in fns:
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / (10 * len(fns)):
            fn()
            n += 1
        counts.append(n)
    times = [[] for _ in fns]
    for _ in range(rounds):
        for fn, n, out in zip(fns, counts, times):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            out.append((time.perf_counter() - t0) / n)
    return [float(np.median(t)) for t in times]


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
    print(f"{name:46} {ours * unit:{fmt}} {base * unit:{fmt}} {base / ours:8.2f}x")


def dynamics_rows(name, robot, model, seconds, N, rng):
    """The single-call and batch lines of one robot; returns the time ratios velkin / Pinocchio of RNEA and g(q)."""
    data, ws = model.createData(), DynamicsWorkspace(robot)
    q, qd, qdd = rng.uniform(-2, 2, (3, robot.n))
    F = rng.normal(size=6)
    tool = model.getFrameId("tool" if model.existFrame("tool") else robot.tip)
    assert np.allclose(ws.rnea(q, qd, qdd), pin.rnea(model, data, q, qd, qdd), atol=1e-9), "the models disagree"
    ours, base = per_call(lambda: ws.rnea(q, qd, qdd), lambda: pin.rnea(model, data, q, qd, qdd), seconds=seconds)
    row(f"{name} RNEA single call (us)", ours, base)
    rnea_ratio = ours / base
    row(f"{name} RNEA, public rnea() (us)", *per_call(lambda: rnea(robot, q, qd, qdd, workspace=ws), lambda: pin.rnea(model, data, q, qd, qdd), seconds=seconds))

    def pin_rnea_wrench():
        return pin.rnea(model, data, q, qd, qdd) + pin.computeFrameJacobian(model, data, q, tool, pin.LOCAL).T @ F

    assert np.allclose(rnea(robot, q, qd, qdd, wrench=F, frame="tool", workspace=ws), pin_rnea_wrench(), atol=1e-9)
    row(f"{name} RNEA + tool wrench (vs rnea + J^T F) (us)", *per_call(
        lambda: rnea(robot, q, qd, qdd, wrench=F, frame="tool", workspace=ws), pin_rnea_wrench, seconds=seconds))
    assert np.allclose(ws.gravity_torques(q), pin.computeGeneralizedGravity(model, data, q), atol=1e-9)
    ours, base = per_call(lambda: ws.gravity_torques(q), lambda: pin.computeGeneralizedGravity(model, data, q), seconds=seconds)
    row(f"{name} g(q) single call (us)", ours, base)
    gravity_ratio = ours / base
    row(f"{name} g(q), public gravity_torques() (us)", *per_call(
        lambda: gravity_torques(robot, q, workspace=ws), lambda: pin.computeGeneralizedGravity(model, data, q), seconds=seconds))
    row(f"{name} M(q) CRBA single call (us)", *per_call(lambda: ws.mass_matrix(q), lambda: pin.crba(model, data, q), seconds=seconds))
    row(f"{name} M(q), public mass_matrix() (us)", *per_call(lambda: mass_matrix(robot, q, ws), lambda: pin.crba(model, data, q), seconds=seconds))
    Q, Qd, Qdd = rng.uniform(-2, 2, (3, N, robot.n))

    def pin_loop():
        tau = np.empty((N, robot.n))
        for k in range(N):
            tau[k] = pin.rnea(model, data, Q[k], Qd[k], Qdd[k])
        return tau

    assert np.allclose(rnea(robot, Q, Qd, Qdd, workspace=ws), pin_loop(), atol=1e-9)
    ours_b, base_b = per_call(lambda: rnea(robot, Q, Qd, Qdd, workspace=ws), pin_loop, seconds=4 * seconds)
    row(f"{name} RNEA batched N={N:,} (us/config)", ours_b / N, base_b / N, fmt="12.3f")
    return rnea_ratio, gravity_ratio, base_b / ours_b


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run (smoke test)")
    args = ap.parse_args()
    seconds = 0.3 if args.quick else 2.0
    N = 1_000 if args.quick else 10_000
    rng = np.random.default_rng(0)
    print(f"{'case':46} {'velkin':>12} {'pinocchio':>12} {'speed-up':>9}")
    for name, robot, model in (
        ("ur5e", load_robot(UR5E_URDF), pin.buildModelFromUrdf(UR5E_URDF)),
        ("panda", load_robot("panda"), pinocchio_model(load_robot("panda"))),
    ):
        rnea_ratio, gravity_ratio, batch = dynamics_rows(name, robot, model, seconds, N, rng)
        print(f"{'':46} targets: RNEA {rnea_ratio:.2f}x and g(q) {gravity_ratio:.2f}x Pinocchio's time (<= 1.0x); "
              f"batched RNEA {batch:.1f}x a Pinocchio loop's throughput (>= 3x)")

    print(f"{'case':46} {'velkin':>12} {'baseline':>12} {'speed-up':>9}")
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
    print(f"{'':46} target: sampling <= 1 ms (" + " / ".join(f"{x * 1e3:.2f}x" for x in timings) + " the target here)")


if __name__ == "__main__":
    main()
