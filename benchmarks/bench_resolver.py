"""Resolver speed: velkin_core against plain numpy and Pinocchio measured in the same run.

    python benchmarks/bench_resolver.py [--quick]

One resolver step on the 7-DoF Panda, ``Resolver.step`` (one compiled kernel: Jacobian, Jacobi SVD,
   adaptive damped least squares, the SNS velocity/position limits), against
   - the plain pseudo-inverse step a user writes without a library, ``numpy.linalg.pinv(jacobian(robot,
     q)) @ twist`` (no damping, no limits);
   - the Pinocchio step (issue 10's baseline): ``pinocchio.computeFrameJacobian`` (LOCAL_WORLD_ALIGNED, the
     tool frame of pinocchio_model.py), ``numpy.linalg.svd``, the same adaptive damped least squares and
     ``numpy.clip`` to the velocity limits (a clip, not SNS: less than velkin does).
   Three twists: one the arm follows as asked (status ok), one near a singularity (damped) and one beyond
   the velocity limits (SNS saturates joints, then scales the twist). Times are CPU times per call, medians of 3
   rounds that alternate between velkin and its baselines.
Target (issue 10): one step <= 0.3x the Pinocchio step. The batched singularity metrics are in bench_analyze.py.
"""

import argparse
import time

import numpy as np
import pinocchio as pin
from pinocchio_model import pinocchio_model

from velkin_core import jacobian, load_robot
from velkin_core.resolver import DAMPING_EPSILON, DAMPING_LAMBDA_MAX, Resolver, adaptive_damping


def per_call(*fns, seconds, rounds=3):
    """CPU time per call (s) of each function: medians over ``rounds`` rounds that alternate between them, so that
    each ratio compares timings taken under the same machine load. Process CPU time, not wall time: on a shared
    machine the time this process spends descheduled is not its cost."""
    n, t0 = 0, time.process_time()
    while time.process_time() - t0 < seconds / (3 * rounds):  # each round then takes about seconds / 3
        for fn in fns:
            fn()
        n += 1
    times = [[] for _ in fns]
    for _ in range(rounds):
        for fn, out in zip(fns, times):
            t0 = time.process_time()
            for _ in range(n):
                fn()
            out.append((time.process_time() - t0) / n)
    return [float(np.median(t)) for t in times]


def pinocchio_step(robot):
    """step(q, xi) -> q_dot: Pinocchio's tool Jacobian, numpy's SVD, adaptive damped least squares, a velocity clip."""
    model = pinocchio_model(robot)
    data, tool = model.createData(), model.getFrameId("tool")
    ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    vmax = robot.velocity_limits

    def step(q, xi):
        J = pin.computeFrameJacobian(model, data, q, tool, ref)
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        lambda2 = adaptive_damping(s[-1], DAMPING_EPSILON, DAMPING_LAMBDA_MAX)
        return np.clip(Vt.T @ (s / (s * s + lambda2) * (U.T @ xi)), -vmax, vmax)

    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4])
    xi = np.array([0.05, -0.03, 0.02, 0.1, 0.05, -0.1])
    assert np.allclose(pin.computeFrameJacobian(model, data, q, tool, ref), jacobian(robot, q), atol=1e-12)
    assert np.allclose(step(q, xi), Resolver(robot).step(q, xi, 0.001).qdot, atol=1e-12)  # the same step when no limit binds
    return step


def bench_step(seconds):
    robot = load_robot("panda")
    R = Resolver(robot)
    pin_step = pinocchio_step(robot)
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4])
    q_near = np.array([0.0, 0.2, 0.0, -0.37, 0.0, 0.3, 0.0])  # elbow nearly stretched: s_min = 0.014 < eps
    cases = [
        ("ok", q, np.array([0.05, -0.03, 0.02, 0.1, 0.05, -0.1])),
        ("damped", q_near, np.array([0.05, -0.03, 0.02, 0.1, 0.05, -0.1])),
        ("SNS", q, np.array([1.5, -1.0, 0.5, 2.5, 1.0, -2.0])),
    ]
    dt = 0.001
    print(f"{'resolver step, panda (7-DoF), us/call':44} {'velkin':>8} {'pinv step':>10} {'ratio':>7} {'pinocchio':>10} {'ratio':>7}")
    for label, qc, xi in cases:
        status = R.step(qc, xi, dt).status
        assert np.all(np.isfinite(R.result.qdot)) and np.all(np.isfinite(np.linalg.pinv(jacobian(robot, qc)) @ xi))
        ours, pinv, pin = per_call(
            lambda: R.step(qc, xi, dt), lambda: np.linalg.pinv(jacobian(robot, qc)) @ xi, lambda: pin_step(qc, xi), seconds=seconds
        )
        name = f"{label} twist (status {status})"
        print(f"{name:44} {ours * 1e6:8.2f} {pinv * 1e6:10.2f} {ours / pinv:6.2f}x {pin * 1e6:10.2f} {ours / pin:6.2f}x")
        if label == "ok":
            ok_ratio = ours / pin
    print(f"{'':44} target: one step <= 0.3x the Pinocchio step (here {ok_ratio:.2f}x, status ok)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run (smoke test)")
    args = ap.parse_args()
    bench_step(0.3 if args.quick else 2.0)


if __name__ == "__main__":
    main()
