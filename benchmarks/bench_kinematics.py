"""Jacobian speed: velkin_core against Pinocchio and a hand-written numpy baseline, measured in the same run.

    python benchmarks/bench_kinematics.py [--quick]

Baselines, timed in this run: Pinocchio's ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED, the tool frame)
called from Python, one configuration at a time (a batch is a Python loop over it); and what a user
writes without a library: standard-DH matrices chained with numpy and columns z x (p - o) with
numpy.cross (Spong eq. 4.60). Each figure is the median of 3 rounds.

Targets (issue 10): one Jacobian <= 1.0x Pinocchio's time (velkin's allocation-free
``KinematicsWorkspace.jacobian``); batched N = 100,000 >= 3x the throughput of a Pinocchio loop. Issue 20: the
one-line ``jacobian(robot, q)`` and ``fk(robot, q)`` (a new array each call) <= 1.5x Pinocchio's
``computeFrameJacobian`` and ``forwardKinematics`` + ``updateFramePlacement`` (+ ``homogeneous``, its 4x4).
Timings alternate between the two functions of each row (``timing.per_call``, median of 3 rounds).
"""

import argparse

import numpy as np
import pinocchio as pin
from pinocchio_model import pinocchio_model
from timing import per_call

from velkin_core import fk, jacobian, load_robot
from velkin_core.kinematics import KinematicsWorkspace
from velkin_core.robots.builtins import BUILTINS


def naive_jacobian(dh_rows, q):
    """Spong's construction, written plainly: T_0i by DH matrices, then [z x (p - o); z] per joint."""
    T = np.eye(4)
    zs, os_ = [np.array([0.0, 0.0, 1.0])], [np.zeros(3)]
    for row, qi in zip(dh_rows, q):
        th, d, a, al = row["theta"] + qi, row["d"], row["a"], row["alpha"]
        A = np.array(
            [
                [np.cos(th), -np.sin(th) * np.cos(al), np.sin(th) * np.sin(al), a * np.cos(th)],
                [np.sin(th), np.cos(th) * np.cos(al), -np.cos(th) * np.sin(al), a * np.sin(th)],
                [0.0, np.sin(al), np.cos(al), d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
        zs.append(T[:3, 2])
        os_.append(T[:3, 3])
    p = os_[-1]
    J = np.zeros((6, len(q)))
    for i in range(len(q)):
        J[:3, i] = np.cross(zs[i], p - os_[i])
        J[3:, i] = zs[i]
    return J


def row(case, ours, base, unit="us/call", better="lower"):
    """One line: velkin's time, the baseline's, and velkin / baseline (a time ratio: < 1 is faster)."""
    print(f"{case + f' ({unit})':70} {ours * 1e6:10.3f} {base * 1e6:10.3f} {ours / base:9.2f}x")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="short run (smoke test)")
    args = ap.parse_args()
    seconds = 0.3 if args.quick else 2.0
    N = 10_000 if args.quick else 100_000
    rng = np.random.default_rng(0)
    print(f"{'case':70} {'velkin':>10} {'baseline':>10} {'ratio':>10}   (ratio = velkin time / baseline time)")
    for name in ("ur5e", "panda"):
        robot = load_robot(name)
        q = rng.uniform(-2, 2, robot.n)
        Q = rng.uniform(-2, 2, (N, robot.n))
        model = pinocchio_model(robot)
        data, tool = model.createData(), model.getFrameId("tool")
        ref = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        pin_jacobian_at = lambda x: pin.computeFrameJacobian(model, data, x, tool, ref)  # noqa: E731
        pin_jacobian = lambda: pin_jacobian_at(q)  # noqa: E731
        assert np.allclose(pin_jacobian(), jacobian(robot, q), atol=1e-12)
        workspace = KinematicsWorkspace(robot)

        def pin_fk():
            pin.forwardKinematics(model, data, q)
            return pin.updateFramePlacement(model, data, tool).homogeneous

        assert np.allclose(pin_fk(), fk(robot, q), atol=1e-12)
        t_ws, t_pin = per_call(lambda: workspace.jacobian(q), pin_jacobian, seconds=seconds)
        row(f"{name} one Jacobian, workspace vs pinocchio", t_ws, t_pin)
        t_fn, t_pin_fn = per_call(lambda: jacobian(robot, q), pin_jacobian, seconds=seconds)
        row(f"{name} one Jacobian, one-line jacobian() vs pinocchio", t_fn, t_pin_fn)
        t_fk, t_pin_fk = per_call(lambda: fk(robot, q), pin_fk, seconds=seconds)
        row(f"{name} one tool pose, one-line fk() vs pinocchio FK + frame", t_fk, t_pin_fk)
        print(f"{'':70} one-line: jacobian() {t_fn / t_pin_fn:.2f}x, fk() {t_fk / t_pin_fk:.2f}x Pinocchio's time (target <= 1.5x)")
        t_batch, t_pin_loop = per_call(lambda: jacobian(robot, Q), lambda: [pin_jacobian_at(x) for x in Q[:1000]], seconds=seconds)
        t_batch, t_pin_loop = t_batch / N, t_pin_loop / 1000
        row(f"{name} batched N={N} vs a pinocchio loop", t_batch, t_pin_loop, "us/config")
        print(f"{'':70} throughput {t_pin_loop / t_batch:.1f}x a pinocchio loop (target >= 3x)")
        if name in BUILTINS and "joints" in BUILTINS[name] and BUILTINS[name].get("convention", "standard") == "standard":
            rows = BUILTINS[name]["joints"]
            assert np.allclose(naive_jacobian(rows, q), jacobian(robot, q), atol=1e-12)
            t_ws, t_naive = per_call(lambda: workspace.jacobian(q), lambda: naive_jacobian(rows, q), seconds=seconds)
            row(f"{name} one Jacobian, workspace vs numpy DH", t_ws, t_naive)


if __name__ == "__main__":
    main()
