"""Inverse velocity: exactness, minimum norm, least squares, damping through singularities, SNS limits, CLIK;
the compiled step against the numpy resolver it replaced (oracle_resolver.py), and the Jacobi SVD against numpy."""

import importlib.util
import pathlib

import numpy as np
import pytest

from velkin_core import VelkinError, fk, jacobian, load_robot
from velkin_core.jdot import jacobian_dot
from velkin_core.linalg import singular_values, svd_jacobi
from velkin_core.resolver import (
    STATUSES,
    Resolver,
    adaptive_damping,
    joint_limit_gradient,
    max_task_scale,
    task_scaling_factor,
)
from velkin_core.se3 import so3_exp, so3_log
from velkin_core.singularity import manipulability

PI = np.pi
RNG = np.random.default_rng(3)


def regular(robot, rng, sigma=0.08):
    """A random configuration inside the limits whose Jacobian has s_min >= sigma."""
    lo, hi = np.maximum(robot.lower, -2.5), np.minimum(robot.upper, 2.5)
    while True:
        q = rng.uniform(lo, hi)
        if np.linalg.svd(jacobian(robot, q), compute_uv=False)[min(6, robot.n) - 1] >= sigma:
            return q


# -- exact, minimum-norm, least-squares ----------------------------------------------------------------


@pytest.mark.parametrize("name", ["ur5e", "puma560", "stanford", "panda"])
def test_twist_is_achieved_exactly_away_from_singularities(name):
    robot = load_robot(name)
    R = Resolver(robot, limits=False)
    for _ in range(10):
        q, xi = regular(robot, RNG), RNG.normal(size=6)
        res = R.step(q, xi, 0.01)
        assert res.status == "ok" and res.scale == 1.0
        np.testing.assert_allclose(jacobian(robot, q) @ res.qdot, xi, atol=1e-9)
        np.testing.assert_allclose(res.achieved_twist, xi, atol=1e-9)


def test_redundant_solution_has_the_minimum_norm():
    robot = load_robot("panda")
    R = Resolver(robot, limits=False)
    q, xi = regular(robot, RNG), RNG.normal(size=6)
    qdot = R.step(q, xi, 0.01).qdot.copy()
    J = jacobian(robot, q)
    np.testing.assert_allclose(qdot, np.linalg.pinv(J) @ xi, atol=1e-10)
    null = np.linalg.svd(J)[2][6]
    for t in (-0.3, 0.1, 0.5):  # every other solution is longer
        assert np.linalg.norm(qdot + t * null) > np.linalg.norm(qdot)


def test_joint_weights_give_the_weighted_minimum_norm_solution():
    robot = load_robot("panda")
    w = np.array([1.0, 4.0, 1.0, 9.0, 1.0, 0.25, 1.0])
    q, xi = regular(robot, RNG), RNG.normal(size=6)
    qdot = Resolver(robot, weights=w, limits=False).step(q, xi, 0.01).qdot
    J = jacobian(robot, q)
    Winv = np.diag(1.0 / w)
    np.testing.assert_allclose(qdot, Winv @ J.T @ np.linalg.solve(J @ Winv @ J.T, xi), atol=1e-10)
    plain = Resolver(robot, limits=False).step(q, xi, 0.01).qdot
    assert abs(qdot[3]) < abs(plain[3])  # the heavy joint moves less


def test_fewer_joints_than_task_rows_is_least_squares():
    """planar2r asked for all six rows: the residual is orthogonal to the range of J (J^T r = 0)."""
    robot = load_robot("planar2r")
    R = Resolver(robot, task="vx,vy,vz,wx,wy,wz", limits=False)
    q, xi = np.array([0.3, 1.1]), np.array([0.2, -0.1, 0.3, 0.1, 0.0, 0.4])
    res = R.step(q, xi, 0.01)
    J = jacobian(robot, q)
    np.testing.assert_allclose(J.T @ (J @ res.qdot - xi), 0.0, atol=1e-12)
    np.testing.assert_allclose(res.qdot, np.linalg.lstsq(J, xi, rcond=None)[0], atol=1e-12)


@pytest.mark.parametrize(
    "name, task, rows",
    [
        ("planar2r", None, [0, 1]),
        ("planar3r", "vx,vy,wz", [0, 1, 5]),
        ("scara", None, [0, 1, 2, 5]),
        ("elbow", None, [0, 1, 2]),
        ("planar3r", ["vx", "vy"], [0, 1]),
    ],
)
def test_task_selection_achieves_the_chosen_rows_and_frees_the_rest(name, task, rows):
    robot = load_robot(name)
    R = Resolver(robot, task=task, limits=False)
    assert R.rows == rows
    q = RNG.uniform(0.3, 1.2, robot.n)
    xi = RNG.normal(size=6)
    res = R.step(q, xi, 0.01)
    np.testing.assert_allclose((jacobian(robot, q) @ res.qdot)[rows], xi[rows], atol=1e-9)
    other = xi.copy()
    other[[i for i in range(6) if i not in rows]] += 5.0  # the free rows do not matter
    np.testing.assert_allclose(R.step(q, other, 0.01).qdot, res.qdot, atol=1e-12)


@pytest.mark.parametrize("frame", ["tool", "link3", "link5"])
def test_twist_in_a_link_frame_is_rotated_into_the_base(frame):
    robot = load_robot("ur5e")
    R = Resolver(robot, limits=False)
    q, xi = regular(robot, RNG), RNG.normal(size=6)
    Rot = fk(robot, q, None if frame == "tool" else frame)[:3, :3]
    in_frame = R.step(q, xi, 0.01, frame=frame)
    np.testing.assert_allclose(in_frame.achieved_twist, xi, atol=1e-9)
    qdot = in_frame.qdot.copy()
    base = R.step(q, np.concatenate([Rot @ xi[:3], Rot @ xi[3:]]), 0.01)
    np.testing.assert_allclose(qdot, base.qdot, atol=1e-10)


# -- through singularities -------------------------------------------------------------------------------

PATHS = [
    # (robot, configuration at the singularity, joint swept through it, twist)
    ("ur5e", [0.1, -1.0, 1.2, 0.2, 0.0, 0.3], 4, [0.05, 0.02, -0.03, 0.1, -0.2, 0.15]),
    ("ur5e", [0.1, -1.0, 0.0, 0.2, 0.8, 0.3], 2, [0.05, 0.02, -0.03, 0.1, -0.2, 0.15]),
    ("planar2r", [0.4, 0.0], 1, [0.1, 0.05, 0, 0, 0, 0]),
    ("stanford", [0.1, 0.5, 0.4, 0.2, 0.0, 0.3], 4, [0.05, 0.02, -0.03, 0.1, -0.2, 0.15]),
]


@pytest.mark.parametrize("name, q_singular, joint, twist", PATHS)
def test_damped_solution_stays_bounded_and_continuous_through_a_singularity(name, q_singular, joint, twist):
    robot = load_robot(name)
    R, plain = Resolver(robot, limits=False), Resolver(robot, limits=False, damping="none")
    xi = np.array(twist)
    offsets = np.linspace(-0.2, 0.2, 201)  # crosses the singularity at offset 0
    qdots, errors, sigmas, plain_norms = [], [], [], []
    for t in offsets:
        q = np.array(q_singular, dtype=float)
        q[joint] += t
        res = R.step(q, xi, 0.01)
        qdots.append(res.qdot.copy())
        errors.append(np.linalg.norm((res.achieved_twist - xi)[R.rows]))
        sigmas.append(res.singular_values[R.structure.rank - 1])
        plain_norms.append(np.linalg.norm(plain.step(q, xi, 0.01).qdot))
    qdots, errors, sigmas = np.array(qdots), np.array(errors), np.array(sigmas)
    assert np.all(np.isfinite(qdots))
    # Bounded: |q_dot| <= |xi| max_s s / (s^2 + lambda(s)^2) <= |xi| / eps (eps = lambda_max = 0.05).
    assert np.linalg.norm(qdots, axis=1).max() <= np.linalg.norm(xi[R.rows]) / 0.05 * (1 + 1e-9)
    assert max(plain_norms) > 20 * np.linalg.norm(qdots, axis=1).max()  # the undamped inverse blows up
    # Continuous: no step between neighbouring samples is a spike.
    jumps = np.linalg.norm(np.diff(qdots, axis=0), axis=1)
    assert jumps.max() < 10 * np.median(jumps) + 1e-12
    # Exact where s_min >= eps; below, the error is within the damped residual lambda^2 / (s^2 + lambda^2) |xi|,
    # a bound that shrinks as s_min grows.
    lam2 = np.array([adaptive_damping(s, 0.05, 0.05) for s in sigmas])
    assert np.all(errors[sigmas >= 0.05] < 1e-9)
    assert np.all(errors <= lam2 / (sigmas**2 + lam2 + 1e-300) * np.linalg.norm(xi[R.rows]) + 1e-12)
    assert errors[np.argmin(sigmas)] > 1.2 * errors[[0, -1]].max()


def test_at_a_singularity_the_arm_keeps_moving_along_the_directions_it_has():
    robot = load_robot("ur5e")
    q = np.array([0.1, -1.0, 1.2, 0.2, 0.0, 0.3])
    J = jacobian(robot, q)
    U, s, Vt = np.linalg.svd(J)
    feasible = J @ RNG.normal(size=6)
    xi = feasible + 0.3 * U[:, 5]  # plus a component along the lost direction
    res = Resolver(robot, limits=False).step(q, xi, 0.01)
    assert res.status == "damped" and res.damping == pytest.approx(0.05)
    achieved = res.achieved_twist
    assert np.linalg.norm(U[:, :5].T @ (achieved - xi)) < 0.05 * np.linalg.norm(feasible)
    assert abs(U[:, 5] @ achieved) < 1e-12  # the lost direction is lost, and nothing blows up


def test_adaptive_damping_grows_only_below_epsilon():
    assert adaptive_damping(0.06, 0.05, 0.1) == 0.0
    assert adaptive_damping(0.05, 0.05, 0.1) == 0.0
    assert adaptive_damping(0.0, 0.05, 0.1) == pytest.approx(0.01)
    values = [adaptive_damping(s, 0.05, 0.1) for s in np.linspace(0.0, 0.05, 11)]
    assert np.all(np.diff(values) < 0)


def test_fixed_damping_and_none():
    robot = load_robot("ur5e")
    q, xi = regular(robot, RNG), RNG.normal(size=6)
    fixed = Resolver(robot, damping=0.1, limits=False).step(q, xi, 0.01)
    assert fixed.status == "damped" and fixed.damping == pytest.approx(0.1)
    J = jacobian(robot, q)
    np.testing.assert_allclose(fixed.qdot, J.T @ np.linalg.solve(J @ J.T + 0.01 * np.eye(6), xi), atol=1e-10)
    singular = np.array([0.1, -1.0, 1.2, 0.2, 0.0, 0.3])
    none = Resolver(robot, damping="none", limits=False).step(singular, xi, 0.01)
    assert none.status == "ok" and np.all(np.isfinite(none.qdot))  # rank-truncated pseudo-inverse
    np.testing.assert_allclose(none.qdot, np.linalg.pinv(jacobian(robot, singular)) @ xi, atol=1e-8)


# -- limits (SNS) -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, task",
    [("panda", None), ("ur5e", None), ("panda", "vx,vy,vz,wx,wy")],  # redundancy 1, 0 and 2 (greedy SNS)
)
def test_limits_are_never_exceeded(name, task):
    robot = load_robot(name)
    R = Resolver(robot, task=task, position_margin=0.01)
    dt = 0.01
    statuses = set()
    for _ in range(300):
        q = RNG.uniform(robot.lower + 0.01, robot.upper - 0.01)
        xi = RNG.normal(size=6) * RNG.choice([0.05, 0.5, 5.0])
        res = R.step(q, xi, dt)
        statuses.add(res.status)
        assert np.all(np.abs(res.qdot) <= robot.velocity_limits * (1 + 1e-12))
        q_next = q + res.qdot * dt
        assert np.all(q_next <= robot.upper - 0.01 + 1e-12) and np.all(q_next >= robot.lower + 0.01 - 1e-12)
        if res.scale < 1.0 and res.damping == 0.0:  # scaled: direction kept
            np.testing.assert_allclose(res.achieved_twist[R.rows], res.scale * xi[R.rows], atol=1e-9 * (1 + np.abs(xi).max()))
    assert statuses <= set(STATUSES) and {"ok", "scaled"} <= statuses


def test_full_twist_whenever_it_is_feasible():
    """xi = J q_ref with q_ref inside the bounds: a solution within the limits exists, so SNS must achieve all of xi,
    even when the minimum-norm solution breaks a limit."""
    robot = load_robot("panda")
    R = Resolver(robot)
    limited = 0
    for _ in range(300):
        q = regular(robot, RNG)
        q_ref = RNG.choice([-0.97, 0.97], 7) * RNG.uniform(0.8, 1.0, 7) * robot.velocity_limits  # near the corners
        xi = jacobian(robot, q) @ q_ref
        hi = np.clip((robot.upper - q) / 0.01, 0.0, robot.velocity_limits)  # the step's bounds (no margin)
        lo = np.clip((robot.lower - q) / 0.01, -robot.velocity_limits, 0.0)
        if np.any(q_ref > hi) or np.any(q_ref < lo):
            continue  # q_ref would cross a position limit within dt
        res = R.step(q, xi, 0.01)
        assert res.scale == 1.0, res.status
        np.testing.assert_allclose(res.achieved_twist, xi, atol=1e-9)
        assert np.all(np.abs(res.qdot) <= robot.velocity_limits * (1 + 1e-12))
        limited += res.status == "limited"
    assert limited >= 20  # the case that matters: saturation, then redistribution


def test_greedy_sns_redistributes_with_two_redundant_joints():
    """A 5-row task on the 7-joint Panda: Flacco's Algorithm 1 saturates joints and still achieves the twist."""
    robot = load_robot("panda")
    R = Resolver(robot, task="vx,vy,vz,wx,wy")
    limited = 0
    for _ in range(100):
        q = regular(robot, RNG)
        J = jacobian(robot, q)[R.rows]
        xi = np.zeros(6)
        xi[R.rows] = J @ (RNG.choice([-0.97, 0.97], 7) * robot.velocity_limits)
        res = R.step(q, xi, 0.01)
        assert np.all(np.abs(res.qdot) <= robot.velocity_limits * (1 + 1e-12))
        if res.status == "limited":
            limited += 1
            assert res.saturated.any()
            np.testing.assert_allclose(res.achieved_twist[R.rows], xi[R.rows], atol=1e-9)
    assert limited >= 50


def test_infeasible_twist_is_scaled_keeping_its_direction():
    robot = load_robot("ur5e")
    R = Resolver(robot)
    q = regular(robot, RNG)
    xi = np.array([2.0, -1.0, 1.5, 3.0, 1.0, -2.0])
    res = R.step(q, xi, 0.01)
    assert res.status == "scaled" and 0 < res.scale < 1
    np.testing.assert_allclose(res.achieved_twist, res.scale * xi, atol=1e-9)
    assert np.abs(res.qdot / robot.velocity_limits).max() == pytest.approx(1.0)  # scaled as little as possible


def test_position_limit_is_not_crossed_within_the_period():
    robot = load_robot("panda")
    R = Resolver(robot, position_margin=0.02)
    q = regular(robot, RNG)
    q[0] = robot.upper[0] - 0.021  # 1 mm from the margin
    J = jacobian(robot, q)
    push = J[:, 0] * 0.5  # a twist joint 1 alone would make at 0.5 rad/s
    res = R.step(q, push, 0.01)
    assert q[0] + res.qdot[0] * 0.01 <= robot.upper[0] - 0.02 + 1e-12
    assert res.saturated[0] and res.scale == 1.0 and res.status == "limited"  # the others take over
    np.testing.assert_allclose(res.achieved_twist, push, atol=1e-9)
    q[0] = robot.upper[0] - 0.01  # already inside the margin: it may only move back
    assert R.step(q, push, 0.01).qdot[0] <= 0.0


def test_saturation_of_one_step_does_not_leak_into_the_next():
    robot = load_robot("panda")
    R = Resolver(robot)
    q = regular(robot, RNG)
    big = R.step(q, np.array([3.0, 0, 0, 0, 0, 3.0]), 0.01)
    assert big.status in ("limited", "scaled")
    small = R.step(q, np.array([0.01, 0, 0, 0, 0, 0.01]), 0.01)
    assert small.status == "ok" and not small.saturated.any()
    np.testing.assert_allclose(small.qdot, Resolver(robot).step(q, np.array([0.01, 0, 0, 0, 0, 0.01]), 0.01).qdot, atol=1e-14)


def test_task_scaling_factor_and_the_exact_scale():
    lo, hi = -np.ones(3), np.ones(3)
    assert task_scaling_factor(np.array([2.0, 0.5, 0.0]), np.zeros(3), lo, hi) == (0.5, 0)
    assert task_scaling_factor(np.array([0.5, 0.2, 0.1]), np.zeros(3), lo, hi)[0] == 1.0
    assert task_scaling_factor(np.array([1.0, 0.0, 0.0]), np.array([0.0, 2.0, 0.0]), lo, hi)[0] == 0.0  # infeasible anyway
    # The LP against a brute-force search over the one null-space coordinate y: q_dot = s a + y N.
    ys = np.linspace(-20, 20, 40001)[:, None]
    for k in range(20):
        a, N = RNG.normal(size=5) * 3, RNG.normal(size=(5, 1))
        N[2] *= k % 2  # half the cases: a joint the null direction does not move
        lo, hi = -RNG.uniform(0.5, 1.5, 5), RNG.uniform(0.5, 1.5, 5)
        s, qdot = max_task_scale(a, N[:, 0], lo, hi)
        b = ys * N[:, 0]
        up = np.where(a > 0, (hi - b) / a, (lo - b) / a).min(axis=1)  # a_i != 0 here
        down = np.where(a > 0, (lo - b) / a, (hi - b) / a).max(axis=1)
        grid = np.where(up >= np.maximum(down, 0.0), np.minimum(up, 1.0), 0.0).max()
        assert grid - 1e-12 <= s <= grid + 2e-3
        assert np.all(qdot <= hi + 1e-12) and np.all(qdot >= lo - 1e-12)


# -- null-space objectives -----------------------------------------------------------------------------


def test_null_space_objectives_never_disturb_the_task():
    robot = load_robot("panda")
    q, xi = regular(robot, RNG), RNG.normal(size=6) * 0.05
    primary = Resolver(robot).step(q, xi, 0.01).qdot.copy()
    J = jacobian(robot, q)
    centred = Resolver(robot, centring_gain=2.0).step(q, xi, 0.01)
    np.testing.assert_allclose(centred.achieved_twist, xi, atol=1e-10)
    extra = centred.qdot - primary
    assert np.linalg.norm(extra) > 1e-4 and extra @ joint_limit_gradient(q, robot.lower, robot.upper) < 0  # towards the middle
    grown = Resolver(robot, manipulability_gain=2.0).step(q, xi, 0.01)
    np.testing.assert_allclose(J @ grown.qdot, xi, atol=1e-10)
    w = lambda x: manipulability(np.linalg.svd(jacobian(robot, x), compute_uv=False), 6)  # noqa: E731
    assert w(q + 0.05 * grown.qdot) > w(q + 0.05 * primary)  # the self-motion climbs the manipulability gradient


def test_null_space_objective_respects_the_limits():
    robot = load_robot("panda")
    R = Resolver(robot, centring_gain=500.0)
    q = regular(robot, RNG)
    res = R.step(q, np.zeros(6), 0.01)
    assert np.all(np.abs(res.qdot) <= robot.velocity_limits * (1 + 1e-12))
    np.testing.assert_allclose(res.achieved_twist, 0.0, atol=1e-10)


# -- CLIK and accelerations ----------------------------------------------------------------------------


def constant_twist_pose(T0, xi, t):
    """The tool pose after moving with the constant twist xi (tool-origin velocity, base axes) for t seconds."""
    T = np.eye(4)
    T[:3, 3] = T0[:3, 3] + xi[:3] * t
    w = np.linalg.norm(xi[3:])
    T[:3, :3] = so3_exp(xi[3:] / w, w * t) @ T0[:3, :3]
    return T


@pytest.mark.parametrize("name", ["ur5e", "panda"])
def test_clik_removes_the_drift_of_open_loop_integration(name):
    robot = load_robot(name)
    q0 = regular(robot, np.random.default_rng(11))
    T0 = fk(robot, q0)
    xi = np.array([0.02, -0.01, 0.015, 0.03, -0.02, 0.04])
    dt, steps = 0.01, 1000  # 10 s at 100 Hz
    final = {}
    for mode in ("open", "clik"):
        R = Resolver(robot, limits=False, damping="none")
        q = q0.copy()
        for k in range(steps):
            res = R.step(q, xi, dt) if mode == "open" else R.track(q, constant_twist_pose(T0, xi, k * dt), xi, dt, gain=50.0)
            q = q + res.qdot * dt
        T, Td = fk(robot, q), constant_twist_pose(T0, xi, steps * dt)
        final[mode] = (np.linalg.norm(T[:3, 3] - Td[:3, 3]), np.linalg.norm(so3_log(Td[:3, :3] @ T[:3, :3].T)))
    assert final["clik"][0] < 1e-6 and final["clik"][1] < 1e-6
    assert final["open"][0] > 1e-5 and final["open"][0] > 30 * final["clik"][0]
    assert final["open"][1] > 1e-5 and final["open"][1] > 30 * final["clik"][1]


def test_clik_twist_in_the_tool_frame():
    robot = load_robot("ur5e")
    q = regular(robot, RNG)
    T = fk(robot, q)
    xi_tool = np.array([0.01, 0.0, 0.02, 0.0, 0.05, 0.0])
    res = Resolver(robot, limits=False).track(q, T, xi_tool, 0.01, frame="tool")  # on target: only the feedforward
    R = T[:3, :3]
    np.testing.assert_allclose(res.achieved_twist, np.concatenate([R @ xi_tool[:3], R @ xi_tool[3:]]), atol=1e-9)


@pytest.mark.parametrize("name, frame", [("panda", "base"), ("panda", "tool"), ("ur5e", "base"), ("ur5e", "tool")])
def test_inverse_acceleration(name, frame):
    robot = load_robot(name)
    R = Resolver(robot, limits=False)
    q, qd, xdd = regular(robot, RNG), RNG.normal(size=robot.n) * 0.5, RNG.normal(size=6)
    qdd = R.acceleration(q, qd, xdd, frame=frame)
    J, dJ = jacobian(robot, q, frame=frame), jacobian_dot(robot, q, qd, frame=frame)
    np.testing.assert_allclose(J @ qdd + dJ @ qd, xdd, atol=1e-9)
    # the same as differentiating the resolved velocity along the motion: d/dt (J q_dot) = x_ddot
    h = 1e-6
    v = lambda x, y: jacobian(robot, x, frame=frame) @ y  # noqa: E731
    np.testing.assert_allclose((v(q + h * qd, qd + h * qdd) - v(q - h * qd, qd - h * qdd)) / (2 * h), xdd, atol=1e-6)


# -- bad input -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"weights": [1.0] * 5}, "weights"),
        ({"weights": [1, 1, 1, -1, 1, 1]}, "weights"),
        ({"velocity_limits": [1, 1, 1, np.nan, 1, 1]}, "velocity_limits"),
        ({"velocity_limits": [1, 1, 1, np.inf, 1, 1]}, "velocity_limits"),
        ({"velocity_limits": [1, 1, -1, 1, 1, 1]}, "velocity_limits"),
        ({"velocity_limits": [1, 1, 1]}, "velocity_limits"),
        ({"damping": -0.1}, "damping"),
        ({"damping": "sometimes"}, "damping"),
        ({"damping": np.nan}, "damping"),
        ({"epsilon": 0.0}, "epsilon"),
        ({"velocity_scale": 1.5}, "velocity_scale"),
        ({"position_margin": 100.0}, "position_margin"),
        ({"centring_gain": -1.0}, "centring_gain"),
        ({"task": "vx,yaw"}, "task"),
    ],
)
def test_bad_options_raise_the_core_error_naming_the_field(kwargs, needle):
    with pytest.raises(VelkinError, match=needle):
        Resolver(load_robot("ur5e"), **kwargs)


@pytest.mark.parametrize(
    "args, needle",
    [
        ((np.zeros(6), [0.1, 0, 0, np.nan, 0, 0], 0.01), "twist"),
        ((np.zeros(6), [0.1, 0, 0, np.inf, 0, 0], 0.01), "twist"),
        ((np.zeros(6), [0.1, 0, 0, 0, 0], 0.01), "twist"),
        ((np.zeros(5), np.zeros(6), 0.01), "q"),
        ((np.full(6, np.nan), np.zeros(6), 0.01), "q"),
        ((np.zeros(6), np.zeros(6), 0.0), "dt"),
        ((np.zeros(6), np.zeros(6), np.nan), "dt"),
    ],
)
def test_bad_step_input_raises_the_core_error_naming_the_field(args, needle):
    with pytest.raises(VelkinError, match=needle):
        Resolver(load_robot("ur5e")).step(*args)


def test_unknown_frame_is_named():
    R = Resolver(load_robot("ur5e"))
    with pytest.raises(VelkinError, match="frame: 'camera'"):
        R.step(np.zeros(6), np.zeros(6), 0.01, frame="camera")
    with pytest.raises(VelkinError, match="frame"):
        R.acceleration(np.zeros(6), np.zeros(6), np.zeros(6), frame="link3")
    with pytest.raises(VelkinError, match="pose"):
        R.track(np.zeros(6), np.ones((4, 4)), np.zeros(6), 0.01)
    with pytest.raises(VelkinError, match="gain"):
        R.track(np.zeros(6), np.eye(4), np.zeros(6), 0.01, gain=-1.0)


# -- the compiled step against the numpy resolver it replaced ---------------------------------------------

_spec = importlib.util.spec_from_file_location("oracle_resolver", pathlib.Path(__file__).with_name("oracle_resolver.py"))
oracle = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(oracle)


def assert_same_result(new, old, context, kappa=1.0):
    """Equal to 1e-12 relative to the values' size, times the condition number kappa of the problem solved beyond 5
    (two backward-stable SVDs agree to eps kappa, not better); the same status and saturated joints, except a joint
    within rounding (1e-10) of its bound, which either may count as held (the 1e-12 test of ``_hold``)."""
    for field in ("qdot", "achieved_twist"):
        a, b = getattr(new, field), getattr(old, field)
        tol = 1e-12 * (1 + np.abs(b).max()) * max(1.0, kappa / 5)
        np.testing.assert_allclose(a, b, rtol=0, atol=tol, err_msg=f"{field} {context}")
    s = old.singular_values
    np.testing.assert_allclose(new.singular_values, s, rtol=0, atol=1e-14 * (1 + s[0]), err_msg=str(context))
    assert abs(new.scale - old.scale) <= 1e-12 and abs(new.damping - old.damping) <= 1e-12, context
    differ = new.saturated != old.saturated
    if differ.any():
        vmax = np.abs(old.qdot[differ])  # held joints sit at a velocity or position bound: compare with the other step
        assert np.all(np.abs(new.qdot[differ] - old.qdot[differ]) <= 1e-10 * (1 + vmax)), context
        assert {new.status, old.status} <= {"ok", "damped", "limited"} or new.status == old.status, context
    else:
        assert new.status == old.status, context


def condition(old, J, lambda_):
    """s_1 / max(s_r, lambda) of J (the task rows, weighted), r its numerical rank."""
    s = np.linalg.svd(J, compute_uv=False)
    r = max(1, int(np.count_nonzero(s > s[0] * max(J.shape) * np.finfo(float).eps)))
    return s[0] / max(s[r - 1], lambda_, 1e-300)


def comparable(old, q, xi, dt, frame, rng, perturb=True):
    """kappa of the step of the numpy resolver at q (the larger of the whole arm's and the final free joints'
    condition numbers), or None where that step is determined by LAPACK's rounding rather than by its input: where
    (1) it moves by more than 1e-10 when q moves by 1e-13 (a near tie between two joints in the greedy SNS order, a
    null-space term cut or not by the sign of a 1e-13 entry at a bound); (2) it saturated joints and the null vector
    it used (one redundant joint) has entries of rounding size, 0 < |n_i| <= 1e-12 max |n| (it divided by them: the
    compiled step counts them as 0, test_exact_singularity_at_a_limit_keeps_the_direction_of_the_scaled_twist);
    (3) it saturated joints and the rank of the final free joints' A_f differs between LAPACK's and the Jacobi
    singular values (a rank decided by rounding). No other SVD can reproduce those steps: they are not compared."""
    res = old.step(q, xi, dt, frame)
    J = old.command_jacobian(q, frame)[old.rows]
    A = J * old._d
    kappa = condition(old, A, res.damping)
    if res.status in ("limited", "scaled"):
        s, Vt = np.linalg.svd(A)[1:]
        tol = s[0] * max(A.shape) * np.finfo(float).eps
        rank = int(np.count_nonzero(s > tol))
        if old.robot.n - rank == 1:
            null = np.abs(old._d * Vt[rank])
            if np.any((null > 0) & (null <= 1e-12 * null.max())):
                return None
        A_free = J * (old._d * old._free)
        s_free, s_jacobi = np.linalg.svd(A_free, compute_uv=False), np.empty(min(A.shape))
        singular_values(A_free, s_jacobi, np.empty(A.shape))
        tol_free = s_free[0] * max(A.shape) * np.finfo(float).eps
        if np.count_nonzero(s_free > tol_free) != np.count_nonzero(s_jacobi > tol_free):
            return None
        kappa = max(kappa, condition(old, A_free, res.damping))
    if perturb and not continuous(old, q, xi, dt, frame, rng):
        return None
    return kappa


def continuous(resolver, q, xi, dt, frame, rng):
    """Whether the step moves by at most 1e-10 when q moves by 1e-13 (four tries)."""
    expected = resolver.step(q, xi, dt, frame).qdot.copy()
    for _ in range(4):
        moved = resolver.step(q + 1e-13 * rng.normal(size=q.size), xi, dt, frame).qdot
        if np.abs(moved - expected).max() > 1e-10 * (1 + np.abs(expected).max()):
            return False
    return True


def compare_steps(new, old, q, xi, dt, frame, rng, context, perturb=True):
    """True if compared (``comparable``, and the compiled step is continuous there too), after asserting that the two
    steps agree."""
    kappa = comparable(old, q, xi, dt, frame, rng, perturb)
    if kappa is None or (perturb and not continuous(new, q, xi, dt, frame, rng)):
        return False
    assert_same_result(new.step(q, xi, dt, frame), old.step(q, xi, dt, frame), (*context, q.tolist(), xi.tolist(), dt), kappa)
    return True


def random_twist(rng):
    return rng.normal(size=6) * rng.choice([0.05, 0.5, 5.0])  # small (ok), large (limits), huge (scaled)


ORACLE_CASES = [
    ("panda", {}),
    ("panda", {"position_margin": 0.05, "velocity_scale": 0.5}),
    ("panda", {"task": "vx,vy,vz,wx,wy"}),  # greedy SNS
    ("panda", {"task": "vx,vy,vz,wz"}),
    ("panda", {"weights": [1.0, 4.0, 1.0, 9.0, 1.0, 0.25, 1.0], "damping": 0.1}),
    ("panda", {"centring_gain": 2.0, "manipulability_gain": 0.5}),
    ("panda", {"centring_gain": 500.0, "task": "vx,vy,vz,wx,wy"}),
    ("panda", {"damping": "none", "limits": False}),
    ("ur5e", {}),
    ("ur5e", {"damping": "none"}),
    ("ur5e", {"epsilon": 0.2, "lambda_max": 0.1}),
    ("puma560", {}),
    ("stanford", {"weights": [1, 2, 1, 1, 3, 1]}),
    ("planar2r", {}),
    ("planar2r", {"task": "vx,vy,vz,wx,wy,wz"}),  # fewer joints than rows: least squares
    ("planar3r", {"task": "vx,vy,wz", "centring_gain": 1.0}),
    ("scara", {}),
    ("elbow", {}),
]


@pytest.mark.parametrize("name, options", ORACLE_CASES)
def test_step_equals_the_numpy_resolver(name, options):
    robot = load_robot(name)
    new, old = Resolver(robot, **options), oracle.Resolver(robot, **options)
    rng = np.random.default_rng(sum(map(ord, name)))
    frames = ["base", "tool", robot.base, robot.tip, *list(robot.frames)[1 : robot.n]]
    statuses, compared = set(), 0
    for trial in range(150):
        q = rng.uniform(np.maximum(robot.lower, -3.0), np.minimum(robot.upper, 3.0))
        if trial % 5 == 0:  # at a position limit: only motion back is allowed
            k = rng.integers(robot.n)
            q[k] = robot.upper[k] if np.isfinite(robot.upper[k]) else q[k]
        xi, frame, dt = random_twist(rng), frames[trial % len(frames)], rng.choice([0.001, 0.01])
        compared += compare_steps(new, old, q, xi, dt, frame, rng, (name, options, trial, frame))
        statuses.add(new.result.status)
    assert compared >= 120, compared  # the rare discontinuities of the old step aside, every step agrees
    if options.get("limits", True) and np.isfinite(robot.velocity_limits).all():
        assert {"ok", "damped"} & statuses and {"limited", "scaled"} & statuses  # the plain and the saturated paths


SINGULAR = [
    ("ur5e", [0.1, -1.0, 1.2, 0.2, 0.0, 0.3]),  # wrist
    ("ur5e", [0.1, -1.0, 0.0, 0.2, 0.8, 0.3]),  # elbow stretched
    ("panda", [0.0, 0.0, 0.0, -0.07, 0.0, 0.3, 0.0]),  # elbow nearly stretched (upper limit -0.0698)
    ("stanford", [0.1, 0.5, 0.4, 0.2, 0.0, 0.3]),
    ("planar2r", [0.4, 0.0]),
]


@pytest.mark.parametrize("name, q_singular", SINGULAR)
@pytest.mark.parametrize("options", [{}, {"damping": "none"}, {"damping": 0.02}, {"task": "vx,vy,vz", "centring_gain": 1.0}])
def test_step_equals_the_numpy_resolver_at_and_near_singularities(name, q_singular, options):
    robot = load_robot(name)
    if "task" in options and robot.n < 6:
        options = {}
    new, old = Resolver(robot, **options), oracle.Resolver(robot, **options)
    rng = np.random.default_rng(7)
    compared = 0
    for offset in (0.0, 1e-9, 1e-6, 1e-3, 0.02):
        q = np.array(q_singular) + offset * rng.normal(size=robot.n)
        q = np.clip(q, robot.lower, robot.upper)
        for xi in (random_twist(rng), 0.01 * random_twist(rng)):
            if options.get("damping") == "none":  # the undamped inverse amplifies rounding by 1 / s_min^2
                new_res, old_res = new.step(q, xi, 0.01), old.step(q, xi, 0.01)
                if offset == 0:  # s_min below the rank tolerance in both: the same truncated pseudo-inverse
                    compared += compare_steps(new, old, q, xi, 0.01, "base", rng, (name, options), perturb=False)
                    continue
                if old_res.status in ("ok", "damped"):  # saturated near a singularity undamped: ill-posed, not compared
                    s_min = old_res.singular_values[-1]
                    np.testing.assert_allclose(new_res.qdot, old_res.qdot, rtol=0, atol=1e-12 * np.abs(old_res.qdot).max() / min(1.0, s_min) ** 2)
                    compared += 1
                continue
            compared += compare_steps(new, old, q, xi, 0.01, "base", rng, (name, options, offset))
    assert compared >= 1


@pytest.mark.parametrize("seed", range(12))
def test_step_equals_the_numpy_resolver_on_random_chains(random_robot, seed):
    """Random chains (prismatic and revolute, axes anywhere, 1-7 joints) with velocity limits: every step path."""
    robot = random_robot(seed)
    rng = np.random.default_rng(seed)
    options = {"velocity_limits": rng.uniform(0.2, 2.0, robot.n), "centring_gain": float(rng.choice([0.0, 1.0]))}
    new, old = Resolver(robot, **options), oracle.Resolver(robot, **options)
    compared = 0
    for trial in range(40):
        q, xi, frame = rng.uniform(-2.0, 2.0, robot.n), random_twist(rng), "tool" if trial % 2 else "base"
        compared += compare_steps(new, old, q, xi, 0.01, frame, rng, (seed, trial))
    assert compared >= 10  # chains with fewer than six joints are all exactly rank-deficient: often case (2)


@pytest.mark.parametrize("name", ["panda", "ur5e", "planar3r"])
def test_track_acceleration_and_command_jacobian_equal_the_numpy_resolver(name):
    robot = load_robot(name)
    new, old = Resolver(robot), oracle.Resolver(robot)
    rng = np.random.default_rng(5)
    for frame in ("base", "tool", list(robot.frames)[2]):
        q = regular(robot, rng, sigma=0.01) if robot.n >= 6 else rng.uniform(0.3, 1.2, robot.n)
        np.testing.assert_allclose(new.command_jacobian(q, frame), old.command_jacobian(q, frame), rtol=0, atol=1e-14)
        pose, xi = fk(robot, q + 0.01), random_twist(rng)
        assert_same_result(new.track(q, pose, xi, 0.01, frame=frame), old.track(q, pose, xi, 0.01, frame=frame), frame)
        if frame != "base" and frame != "tool":
            continue
        qd, xdd = rng.normal(size=robot.n), rng.normal(size=6)
        expected = old.acceleration(q, qd, xdd, frame)
        np.testing.assert_allclose(new.acceleration(q, qd, xdd, frame), expected, rtol=0, atol=1e-12 * (1 + np.abs(expected).max()))


def test_exact_singularity_at_a_limit_keeps_the_direction_of_the_scaled_twist():
    """UR5e stretched (q3 = 2 pi: rank 5, one null direction) with joint 3 at its upper limit: the twist is scaled and
    its direction kept. (The numpy resolver divided by the ~1e-17 entries of LAPACK's null vector here and its clip
    then turned the achieved twist away from the command.)"""
    robot = load_robot("ur5e")
    R = Resolver(robot)
    q = np.array([-2.72552629, 2.62943018, 2 * PI, 1.36251867, -2.98143935, -0.31634475])
    xi = np.array([-0.13126927, 4.40527839, 1.34507664, 2.73628595, -2.2167089, 1.5021138])
    res = R.step(q, xi, 0.01)
    assert res.status == "scaled" and 0 < res.scale < 1 and res.singular_values[-1] < 1e-15
    J = jacobian(robot, q)
    U = np.linalg.svd(J)[0][:, :5]  # the directions the arm has: there the damped step keeps the scaled command
    reference = Resolver(robot, limits=False).step(q, res.scale * xi, 0.01).achieved_twist.copy()
    np.testing.assert_allclose(U.T @ res.achieved_twist, U.T @ reference, atol=1e-9)
    assert np.all(res.qdot <= robot.velocity_limits) and q[2] + res.qdot[2] * 0.01 <= robot.upper[2] + 1e-12


def test_a_step_reuses_the_workspace_result():
    """The Result is the workspace's: the same arrays every step, overwritten in place."""
    robot = load_robot("panda")
    R = Resolver(robot, centring_gain=1.0)
    q, xi = regular(robot, RNG), np.array([1.5, -1.0, 0.5, 2.5, 1.0, -2.0])
    first = R.step(q, xi, 0.01)
    arrays = (first.qdot, first.achieved_twist, first.singular_values, first.saturated)
    second = R.step(q, 0.01 * xi, 0.01)
    assert second is first and all(a is b for a, b in zip(arrays, (second.qdot, second.achieved_twist, second.singular_values, second.saturated)))


# -- the Jacobi SVD ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("shape", [(6, 7), (6, 6), (5, 7), (3, 7), (6, 2), (6, 1), (1, 6), (2, 2), (7, 7), (4, 9)])
@pytest.mark.parametrize("rank_drop", [0, 1, 2])
def test_svd_jacobi_against_numpy(shape, rank_drop):
    """A V = W = U diag(s), V orthogonal, s descending and equal to LAPACK's; rank-deficient matrices give s = 0
    to working precision (relative to s_1), where the rank decisions need it."""
    rng = np.random.default_rng(shape[0] * 10 + shape[1] + 100 * rank_drop)
    m, n = shape
    k = min(m, n)
    for _ in range(20):
        A = rng.normal(size=shape) * rng.choice([1e-3, 1.0, 1e3])
        if rank_drop and k > rank_drop:
            U, s, Vt = np.linalg.svd(A, full_matrices=False)
            s[k - rank_drop :] = 0.0
            A = (U * s) @ Vt
        W, s, V = np.empty((m, n)), np.empty(n), np.empty((n, n))
        svd_jacobi(A, W, s, V)
        reference = np.linalg.svd(A, compute_uv=False)
        scale = reference[0]
        np.testing.assert_allclose(s[:k], reference, rtol=0, atol=1e-14 * scale)
        assert np.all(np.diff(s) <= 0) and np.all(s[k:] <= 1e-14 * scale)
        np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-14)
        np.testing.assert_allclose(A @ V, W, atol=1e-14 * scale)
        np.testing.assert_allclose(np.linalg.norm(W, axis=0), s, atol=1e-14 * scale)
        G = W.T @ W  # the columns of W are orthogonal
        np.testing.assert_allclose(G - np.diag(np.diag(G)), 0.0, atol=1e-14 * scale**2)
        if rank_drop and k > rank_drop:
            assert np.all(s[k - rank_drop :] <= 2 * n * np.finfo(float).eps * scale)  # below the rank tolerance
        only, alone = np.empty(k), np.empty(k)
        singular_values(A, only, np.empty((m, n)))
        singular_values(A, alone)  # with its own scratch
        np.testing.assert_allclose(only, reference, rtol=0, atol=1e-14 * scale)
        np.testing.assert_array_equal(alone, only)


def test_svd_jacobi_of_zero_and_of_a_jacobian_at_a_singularity():
    W, s, V = np.empty((6, 7)), np.empty(7), np.empty((7, 7))
    svd_jacobi(np.zeros((6, 7)), W, s, V)
    assert np.all(s == 0.0) and np.all(W == 0.0) and np.allclose(V, np.eye(7))
    J = jacobian(load_robot("ur5e"), np.array([0.1, -1.0, 1.2, 0.2, 0.0, 0.3]))  # wrist singular: s_6 = 0
    W, s, V = np.empty((6, 6)), np.empty(6), np.empty((6, 6))
    svd_jacobi(J, W, s, V)
    assert s[5] < 6 * np.finfo(float).eps * s[0]
    np.testing.assert_allclose(J @ V[:, 5], 0.0, atol=1e-15)  # the lost joint motion
