"""Joint trajectories: Craig's Example 7.1, exact boundary conditions, via-point continuity, durations from limits
(limits never exceeded, the slowest joint on them), sampling, bad input; Cartesian straight lines through CLIK."""

import math

import numpy as np
import pytest

from velkin_core import VelkinError, fk, load_robot
from velkin_core.cartesian_path import straight_line
from velkin_core.se3 import rot_x, so3_log
from velkin_core.trajectory import (
    Trajectory,
    cubic,
    cubic_coefficients,
    heuristic_via_velocities,
    lspb,
    lspb_blend_time,
    quintic,
    quintic_coefficients,
    spline_via_velocities,
    via_points,
)

Q0 = np.array([0.0, 1.0, -0.5, 2.0])
QF = np.array([1.5, -1.0, -0.5, 0.2])  # joint 2 does not move
V = np.array([1.0, 2.0, 0.5, 1.5])
A = np.array([2.0, 1.0, 3.0, 4.0])
POINTS = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.0], [0.4, 1.5, 0.2], [1.2, 2.0, -0.5], [1.0, 1.0, 0.0]])
TIMES = np.array([0.0, 1.0, 2.5, 3.0, 4.5])


def test_craig_example_7_1_coefficients():
    """15 deg to 75 deg in 3 s at rest: a0 = 15, a1 = 0, a2 = 20, a3 = -4.44; q_dot = 40 t - 13.33 t^2, q_ddot = 40 - 26.67 t."""
    a0, a1, a2, a3 = cubic_coefficients(15.0, 75.0, 3.0)
    assert (a0, a1, a2) == (15.0, 0.0, 20.0)
    assert a3 == pytest.approx(-4.44, abs=5e-3)
    t = np.linspace(0, 3, 7)
    q, qd, qdd = cubic([15.0], [75.0], 3.0).evaluate(t)
    np.testing.assert_allclose(q[:, 0], 15 + 20 * t**2 - 40 / 9 * t**3, atol=1e-12)
    np.testing.assert_allclose(qd[:, 0], 40 * t - 40 / 3 * t**2, atol=1e-12)
    np.testing.assert_allclose(qdd[:, 0], 40 - 80 / 3 * t, atol=1e-12)


def boundary(traj):
    return traj.evaluate(0.0), traj.evaluate(traj.duration)


def test_cubic_with_boundary_velocities_meets_all_four_conditions():
    qd0, qdf = np.array([0.5, -0.2, 0.0, 1.0]), np.array([0.0, 0.3, -0.1, -0.4])
    (q_0, qd_0, _), (q_f, qd_f, _) = boundary(cubic(Q0, QF, 2.0, qd0, qdf))
    for got, want in ((q_0, Q0), (qd_0, qd0), (q_f, QF), (qd_f, qdf)):
        np.testing.assert_allclose(got, want, atol=1e-12)


def test_quintic_meets_all_six_conditions():
    b = np.random.default_rng(0).normal(size=(4, 4))
    (q_0, qd_0, qdd_0), (q_f, qd_f, qdd_f) = boundary(quintic(Q0, QF, 1.7, *b))
    for got, want in ((q_0, Q0), (qd_0, b[0]), (qdd_0, b[2]), (q_f, QF), (qd_f, b[1]), (qdd_f, b[3])):
        np.testing.assert_allclose(got, want, atol=1e-11)
    assert quintic_coefficients(0.0, 1.0, 1.0)[3:].tolist() == [10.0, -15.0, 6.0]  # the classic 10 t^3 - 15 t^4 + 6 t^5


@pytest.mark.parametrize("kind", ["blend", "acceleration", "default"])
def test_lspb_starts_and_ends_at_rest_with_a_constant_velocity_middle(kind):
    T = 3.0
    options = {"blend": {"blend_time": 0.6}, "acceleration": {"acceleration": 2.0}, "default": {}}[kind]
    traj = lspb(Q0, QF, T, **options)
    (q_0, qd_0, _), (q_f, qd_f, _) = boundary(traj)
    for got, want in ((q_0, Q0), (qd_0, 0.0), (q_f, QF), (qd_f, 0.0)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    tb = {"blend": np.full(4, 0.6), "acceleration": lspb_blend_time(Q0, QF, T, 2.0), "default": np.full(4, T / 3)}[kind]
    moving = Q0 != QF
    _, qd_mid, qdd_mid = traj.evaluate(T / 2)
    np.testing.assert_allclose(qd_mid[moving], ((QF - Q0) / (T - tb))[moving], rtol=1e-12)
    np.testing.assert_allclose(qdd_mid, 0.0, atol=1e-12)
    if kind == "acceleration":  # the blends run at the given acceleration
        np.testing.assert_allclose(np.abs(traj.evaluate(tb[moving].min() / 2)[2][moving]), 2.0, rtol=1e-12)


def test_lspb_blend_time_is_craigs_formula():
    """Craig eq. 7.23: t_b = T/2 - sqrt(a^2 T^2 - 4 a d) / (2 a); the blend ends where the line through the midpoint starts."""
    d, T, a = 40.0, 4.0, 15.0
    tb = lspb_blend_time(0.0, d, T, a)
    assert tb == pytest.approx(T / 2 - math.sqrt(a**2 * T**2 - 4 * a * d) / (2 * a), rel=1e-12)
    assert 0.5 * a * tb**2 + a * tb * (T / 2 - tb) == pytest.approx(d / 2, rel=1e-12)


def left_right(traj, t, eps=1e-9):
    return np.array(traj.evaluate(t - eps)), np.array(traj.evaluate(t + eps))


@pytest.mark.parametrize("method", ["heuristic", "spline"])
def test_via_point_paths_pass_through_the_points_with_continuous_velocity(method):
    traj = via_points(POINTS, TIMES, method=method)
    q, qd, qdd = traj.evaluate(TIMES)
    np.testing.assert_allclose(q, POINTS, atol=1e-12)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-12)
    for t in TIMES[1:-1]:
        left, right = left_right(traj, t)
        np.testing.assert_allclose(left[:2], right[:2], atol=1e-7)  # q, q_dot
        if method == "spline":
            np.testing.assert_allclose(left[2], right[2], atol=1e-6)  # q_ddot


def test_heuristic_acceleration_jumps_where_the_spline_does_not():
    t = TIMES[1]
    jump = lambda m: np.abs(np.subtract(*left_right(via_points(POINTS, TIMES, method=m), t))[2]).max()  # noqa: E731
    assert jump("heuristic") > 0.1 and jump("spline") < 1e-6


def test_heuristic_via_velocities_follow_craigs_rule():
    """Average of the neighbouring slopes; 0 where the slope changes sign."""
    v = heuristic_via_velocities(POINTS, TIMES)
    slope = np.diff(POINTS, axis=0) / np.diff(TIMES)[:, None]
    for k in range(1, len(TIMES) - 1):
        for j in range(3):
            a, b = slope[k - 1, j], slope[k, j]
            assert v[k, j] == pytest.approx((a + b) / 2 if a * b > 0 else 0.0, abs=1e-15)


def test_spline_velocities_solve_the_continuity_equations():
    v = spline_via_velocities(POINTS, TIMES, qd0=[0.1, 0.0, -0.2], qdf=[0.0, 0.3, 0.0])
    h, d = np.diff(TIMES), np.diff(POINTS, axis=0)
    for k in range(1, len(TIMES) - 1):
        lhs = v[k - 1] / h[k - 1] + 2 * v[k] * (1 / h[k - 1] + 1 / h[k]) + v[k + 1] / h[k]
        np.testing.assert_allclose(lhs, 3 * (d[k - 1] / h[k - 1] ** 2 + d[k] / h[k] ** 2), atol=1e-12)
    np.testing.assert_allclose(v[[0, -1]], [[0.1, 0.0, -0.2], [0.0, 0.3, 0.0]])


def dense_peaks(traj):
    _, _, qd, qdd = traj.sample(traj.duration / 20000)
    return np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)


FROM_LIMITS = {
    "cubic": lambda v, a: cubic(Q0, QF, velocity_limits=v, acceleration_limits=a),
    "quintic": lambda v, a: quintic(Q0, QF, velocity_limits=v, acceleration_limits=a),
    "lspb": lambda v, a: lspb(Q0, QF, velocity_limits=v, acceleration_limits=a),
    "cubic from rest to motion": lambda v, a: cubic(Q0, QF, qdf=[0.5, -0.3, 0.0, 0.0], velocity_limits=v, acceleration_limits=a),
    "via heuristic": lambda v, a: via_points(POINTS @ np.ones((3, 4)) * [1, -1, 0.5, 2], velocity_limits=v, acceleration_limits=a),
    "via spline": lambda v, a: via_points(POINTS @ np.ones((3, 4)) * [1, -1, 0.5, 2], method="spline", velocity_limits=v, acceleration_limits=a),
}


@pytest.mark.parametrize("name", sorted(FROM_LIMITS))
def test_durations_from_limits_respect_them_and_reach_them(name):
    """Sampled velocities and accelerations stay within the limits; the slowest joint is on one of them."""
    traj = FROM_LIMITS[name](V, A)
    pv, pa = dense_peaks(traj)
    assert np.all(pv <= V * (1 + 1e-9)) and np.all(pa <= A * (1 + 1e-9))
    assert max((pv / V).max(), (pa / A).max()) == pytest.approx(1.0, abs=2e-3)
    exact_v, exact_a = traj.peaks()
    assert np.all(exact_v >= pv - 1e-12) and np.all(exact_a >= pa - 1e-12)


def test_rest_to_rest_durations_have_the_closed_forms():
    """Cubic: peaks 1.5 d / T and 6 d / T^2; LSPB: the slowest joint's time-optimal trapezoid d / v + v / a."""
    d = np.abs(QF - Q0)
    assert cubic(Q0, QF, velocity_limits=V, acceleration_limits=A).duration == pytest.approx(max(np.max(1.5 * d / V), np.max(np.sqrt(6 * d / A))), rel=1e-9)
    T = lspb(Q0, QF, velocity_limits=V, acceleration_limits=A).duration
    T_joint = np.where(d > V**2 / A, d / V + V / A, 2 * np.sqrt(d / A))
    assert T == pytest.approx(T_joint.max(), rel=1e-12)


def test_lspb_from_limits_moves_on_a_straight_line_in_joint_space_when_it_can():
    traj = lspb([0.0, 0.0], [1.0, 2.0], velocity_limits=[1.0, 1.0], acceleration_limits=[2.0, 2.0])
    q = traj.sample(0.01)[1]
    np.testing.assert_allclose(q[:, 1], 2 * q[:, 0], atol=1e-12)


def test_lspb_joints_with_a_low_acceleration_limit_blend_on_their_own():
    """Joint 1 sets the time with a short blend; joint 2's tiny acceleration limit forbids sharing it."""
    traj = lspb([0.0, 0.0], [10.0, 1.0], velocity_limits=[1.0, 10.0], acceleration_limits=[100.0, 0.1])
    pv, pa = dense_peaks(traj)
    assert pa[1] <= 0.1 * (1 + 1e-9) and pv[0] <= 1.0 * (1 + 1e-9)
    assert not np.allclose(traj.breaks[:, 0], traj.breaks[:, 1])


def test_given_duration_too_short_for_the_limits_names_the_duration():
    with pytest.raises(VelkinError, match=r"duration: 0.5 s is too short: joint 0 .*shortest duration within the limits is"):
        cubic(Q0, QF, 0.5, velocity_limits=V, acceleration_limits=A)


NAMES = ("base", "shoulder", "elbow", "wrist")


@pytest.mark.parametrize(
    "build, words",
    [
        (lambda: cubic(Q0, QF, 0.5, velocity_limits=V, acceleration_limits=A, joint_names=NAMES), ["0.5 s is too short", "joint 'base'"]),
        (lambda: quintic(Q0, QF, 0.5, velocity_limits=[9, 0.1, 9, 9], joint_names=NAMES), ["too short", "joint 'shoulder'", "velocity"]),
        (lambda: lspb(Q0, QF, 1.0, acceleration=[9, 9, 9, 0.5], joint_names=NAMES), ["acceleration", "joint 'wrist'"]),
        (lambda: via_points(POINTS, TIMES, velocity_limits=[0.01, 9, 9], joint_names=NAMES[:3]), ["too short", "joint 'base'"]),
        (lambda: cubic(Q0, QF, qd0=[0, 0, 0, 3], velocity_limits=V, joint_names=NAMES), ["qd0", "joint 'wrist'"]),
        (lambda: cubic(Q0, QF, 1.0, joint_names=NAMES[:3]), ["joint_names", "4 names"]),
    ],
)
def test_errors_name_the_joint_by_its_name_when_names_are_given(build, words):
    with pytest.raises(VelkinError) as e:
        build()
    assert all(w in str(e.value) for w in words), str(e.value)
    assert "joint 3 " not in str(e.value) and "joint 0 " not in str(e.value)


def test_sampling_covers_zero_to_the_duration_and_matches_scalar_evaluation():
    traj = quintic(Q0, QF, 1.05)
    t, q, qd, qdd = traj.sample(0.1)
    assert t[0] == 0.0 and t[-1] == 1.05 and len(t) == 12
    np.testing.assert_allclose(np.diff(t[:-1]), 0.1)
    for k in (0, 5, 11):
        for batch, single in zip((q, qd, qdd), traj.evaluate(t[k])):
            np.testing.assert_allclose(batch[k], single, atol=1e-14)
    q_before, qd_before, _ = traj.evaluate(-1.0)
    np.testing.assert_allclose(q_before, Q0)
    np.testing.assert_allclose(traj.evaluate(5.0)[0], QF, atol=1e-12)


@pytest.mark.parametrize("traj", [lspb(Q0, QF, velocity_limits=V, acceleration_limits=A), via_points(POINTS, TIMES, method="spline")])
def test_velocities_and_accelerations_are_the_derivatives_of_the_positions(traj):
    t = np.linspace(0.01, traj.duration - 0.01, 301)
    eps = 1e-6
    q_p, qd_p, _ = traj.evaluate(t + eps)
    q_m, qd_m, _ = traj.evaluate(t - eps)
    _, qd, qdd = traj.evaluate(t)
    np.testing.assert_allclose((q_p - q_m) / (2 * eps), qd, atol=1e-6)
    smooth = np.abs((qd_p - qd_m) / (2 * eps) - qdd).max(axis=1) < 1e-5
    assert smooth.mean() > 0.95  # except at the few samples next to an acceleration step


def test_trajectory_is_immutable():
    traj = cubic([0.0], [1.0], 1.0)
    with pytest.raises(ValueError):
        traj.coefs[0, 0, 0] = 5.0
    assert isinstance(traj, Trajectory)


NAN = float("nan")


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda: cubic([0.0], [1.0], 0.0), "duration"),
        (lambda: cubic([0.0], [1.0], -2.0), "duration"),
        (lambda: quintic([0.0], [1.0], NAN), "duration"),
        (lambda: cubic([0.0], [1.0]), "duration"),
        (lambda: cubic([0.0], [1.0], velocity_limits=[0.0]), "velocity_limits"),
        (lambda: lspb([0.0], [1.0], velocity_limits=[-1.0], acceleration_limits=[1.0]), "velocity_limits"),
        (lambda: quintic([0.0], [1.0], acceleration_limits=[NAN]), "acceleration_limits"),
        (lambda: lspb([0.0], [1.0], velocity_limits=[1.0]), "acceleration_limits"),
        (lambda: via_points([[0.0, 1.0]], [0.0]), "points"),
        (lambda: via_points([[0.0], [1.0], [NAN]], [0, 1, 2]), "points"),
        (lambda: via_points([[0.0], [1.0]], [0.0, 0.0]), "times"),
        (lambda: via_points([[0.0], [1.0]], [0.5, 1.0]), "times"),
        (lambda: via_points([[0.0], [1.0]], [0.0, 1.0], method="bezier"), "method"),
        (lambda: cubic([0.0, NAN], [1.0, 1.0], 1.0), "q0"),
        (lambda: cubic([0.0, 0.0], [1.0], 1.0), "qf"),
        (lambda: cubic([0.0], [1.0], qd0=[3.0], velocity_limits=[1.0]), "qd0"),
        (lambda: lspb([0.0], [1.0], 1.0, blend_time=0.6), "blend_time"),
        (lambda: lspb([0.0], [1.0], 1.0, acceleration=1.0), "acceleration"),
        (lambda: lspb([0.0], [1.0], 1.0, blend_time=0.2, acceleration=8.0), "blend_time, acceleration"),
        (lambda: cubic([0.0], [1.0], 1.0).sample(0.0), "dt"),
        (lambda: cubic([0.0], [1.0], 1.0).evaluate([0.1, NAN]), "t"),
    ],
)
def test_bad_input_raises_velkin_error_naming_the_field(call, field):
    with pytest.raises(VelkinError, match=f"^{field}"):
        call()


def test_nothing_to_move_gives_a_zero_length_trajectory():
    traj = cubic([0.3, 0.3], [0.3, 0.3], velocity_limits=[1.0, 1.0])
    t, q, qd, _ = traj.sample(0.01)
    assert traj.duration == 0.0 and t.tolist() == [0.0]
    np.testing.assert_allclose(q, [[0.3, 0.3]])
    np.testing.assert_allclose(qd, 0.0)


# Cartesian straight lines (cartesian_path: the resolver's CLIK underneath)

UR5E = load_robot("ur5e")
Q_UR = np.array([0.3, -1.2, 1.4, -0.5, 1.1, 0.4])


def goal_from(q, offset, rotation):
    T = fk(UR5E, q)
    G = T.copy()
    G[:3, 3] += offset
    G[:3, :3] = T[:3, :3] @ rotation
    return G


def test_straight_line_keeps_the_tool_on_the_line_with_slerp_orientation():
    offset, G = np.array([0.1, -0.15, 0.05]), goal_from(Q_UR, [0.1, -0.15, 0.05], rot_x(0.4))
    line = straight_line(UR5E, Q_UR, G, duration=2.0)
    assert line.feasible, line.reason
    reached = fk(UR5E, line.q)
    p0 = fk(UR5E, Q_UR)[:3, 3]
    u = offset / np.linalg.norm(offset)
    along = (reached[:, :3, 3] - p0) @ u
    off_line = np.linalg.norm(reached[:, :3, 3] - p0 - along[:, None] * u, axis=1)
    assert off_line.max() < 1e-4 and line.position_error.max() < 1e-4 and line.orientation_error.max() < 1e-3
    np.testing.assert_allclose(reached[-1], G, atol=1e-5)
    # the orientation turns about one fixed axis, in proportion to the distance travelled (SLERP)
    R0 = fk(UR5E, Q_UR)[:3, :3]
    angles = np.array([so3_log(R0.T @ R) for R in reached[:, :3, :3]])
    np.testing.assert_allclose(angles[:, 0], 0.4 * along / np.linalg.norm(offset), atol=2e-3)
    np.testing.assert_allclose(angles[:, 1:], 0.0, atol=2e-3)
    # the quintic time law: peak tool speed 15/8 L / T at mid-time
    mid = len(line.t) // 2
    speed = np.linalg.norm(reached[mid + 1, :3, 3] - reached[mid - 1, :3, 3]) / (line.t[mid + 1] - line.t[mid - 1])
    assert speed == pytest.approx(15 / 8 * np.linalg.norm(offset) / 2.0, rel=1e-2)
    # the joint trajectory interpolates the samples
    np.testing.assert_allclose(line.trajectory.evaluate(line.t)[0], line.q, atol=1e-12)


def test_straight_line_duration_from_the_tool_speed():
    G = goal_from(Q_UR, [0.2, 0.0, 0.0], np.eye(3))
    line = straight_line(UR5E, Q_UR, G, profile="cubic", linear_speed=0.2)
    assert line.t[-1] == pytest.approx(1.5 * 0.2 / 0.2, rel=1e-9)  # a cubic peaks at 1.5 L / T
    assert line.feasible


def test_straight_line_near_a_singularity_is_reported_infeasible():
    q = np.array([0.3, -1.2, 1.4, -0.5, 0.01, 0.4])  # theta5 ~ 0: the UR5e wrist singularity
    line = straight_line(UR5E, q, goal_from(q, [0.05, 0.0, 0.0], np.eye(3)), duration=2.0)
    assert not line.feasible and line.reason.startswith("singularity")
    assert "damped" in line.status


def test_straight_line_too_fast_for_the_joint_limits_is_reported_infeasible():
    line = straight_line(UR5E, Q_UR, goal_from(Q_UR, [0.1, -0.15, 0.05], rot_x(0.4)), duration=0.2)
    assert not line.feasible and line.reason.startswith("limit") and "scaled" in line.status
    assert np.all(np.abs(line.qd) <= UR5E.velocity_limits * (1 + 1e-9))


def test_straight_line_to_where_it_is_stands_still():
    line = straight_line(UR5E, Q_UR, fk(UR5E, Q_UR), linear_speed=0.5)
    assert line.feasible and line.t.tolist() == [0.0] and line.trajectory.duration == 0.0


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"goal": np.eye(3)}, "goal"),
        ({"goal": np.full((4, 4), np.nan)}, "goal"),
        ({"dt": 0.0, "duration": 1.0}, "dt"),
        ({"profile": "sine", "duration": 1.0}, "profile"),
        ({}, "duration"),
        ({"linear_speed": -1.0}, "linear_speed"),
        ({"q0": [0.0] * 5, "duration": 1.0}, "q0"),
    ],
)
def test_straight_line_bad_input_names_the_field(kwargs, field):
    args = {"q0": Q_UR, "goal": goal_from(Q_UR, [0.1, 0, 0], np.eye(3))} | kwargs
    with pytest.raises(VelkinError, match=f"^{field}"):
        straight_line(UR5E, **args)
