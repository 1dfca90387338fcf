"""Jerk-limited plans (ruckig): limits at every sample, the goal exactly at rest, time-optimal and synchronised
(closed form, per-joint optimum), from moving states continuous in q, q̇, q̈, via points, durations, bad input.

Tolerances, for ruckig's numerics: velocity and acceleration within 1e-9 of their limits (relative; ruckig's
plans are seen within 5e-16); jerk, as q̈'s change between samples dt apart, within J dt + 1e-11 (rounding of q̈
across a piece boundary); each piece's own jerk within 1e-9 of J; ruckig's arrival within its position
precision, 1e-8, of the goal, which the plan's last setpoint then holds exactly.
"""

import subprocess
import sys

import numpy as np
import pytest

from velkin_core import VelkinError
from velkin_core.jerk_limited import PIECES, jerk_limited, jerk_limited_via_points
from velkin_core.trajectory import heuristic_via_velocities, quintic

REL = 1e-9
V = np.array([1.0, 2.0, 0.5, 1.5, 3.0, 1.0])
A = np.array([2.0, 1.0, 3.0, 4.0, 10.0, 2.0])
J = np.array([10.0, 5.0, 30.0, 8.0, 100.0, 20.0])
LIMITS = dict(velocity_limits=V, acceleration_limits=A, jerk_limits=J)
POINTS = np.array([[0.0, 0.0, 1.0], [1.0, 0.5, 1.0], [0.4, 1.5, 0.2], [1.2, 2.0, -0.5], [1.0, 1.0, 0.0]])


def assert_within_limits(traj, v, a, j, dt=1e-3):
    t, q, qd, qdd = traj.sample(dt)
    assert np.all(np.abs(qd) <= v * (1 + REL)), np.max(np.abs(qd) / v)
    assert np.all(np.abs(qdd) <= a * (1 + REL)), np.max(np.abs(qdd) / a)
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= j * np.diff(t)[:, None] + 1e-11)
    moving = np.diff(traj.breaks, axis=0) > 0  # each piece's constant jerk 6 c3
    assert np.all(np.abs(6.0 * traj.coefs[:, 3]) * moving <= j * (1 + REL))
    return t, q, qd, qdd


def moving_state(rng, q, limits=LIMITS):
    """A state a plan from elsewhere passes through at q's neighbourhood: (q, q̇, q̈) within the limits."""
    prev = jerk_limited(q + rng.uniform(-2, 2, q.size), q, **limits)
    return prev, prev.evaluate(rng.uniform(0.0, prev.duration))


def test_limits_hold_at_every_sample_and_the_goal_is_reached_exactly_at_rest():
    rng = np.random.default_rng(18)
    for _ in range(40):
        _, (q0, qd0, qdd0) = moving_state(rng, rng.uniform(-3, 3, 6))
        qf = rng.uniform(-3, 3, 6)
        traj = jerk_limited(q0, qf, qd0=qd0, qdd0=qdd0, **LIMITS)
        t, q, qd, qdd = assert_within_limits(traj, V, A, J)
        np.testing.assert_allclose(np.stack([q[0], qd[0], qdd[0]]), np.stack([q0, qd0, qdd0]), rtol=0, atol=1e-12)
        assert np.array_equal(q[-1], qf) and not qd[-1].any() and not qdd[-1].any()  # exactly, at rest
        arrival = traj.evaluate(traj.duration * (1 - 1e-12))
        np.testing.assert_allclose(arrival[0], qf, atol=1e-8)  # ruckig's own arrival
        np.testing.assert_allclose(arrival[1:], 0.0, atol=1e-8)


def test_time_optimal_rest_to_rest_matches_the_closed_form():
    """All three limits reached (v >= a^2 / j, d >= v (v / a + a / j)): T = d / v + v / a + a / j."""
    for d, v, a, j in ((10.0, 1.0, 2.0, 10.0), (3.0, 0.5, 4.0, 100.0), (-7.0, 2.0, 1.0, 1.0)):
        traj = jerk_limited([1.0], [1.0 + d], velocity_limits=v, acceleration_limits=a, jerk_limits=j)
        assert traj.duration == pytest.approx(abs(d) / v + v / a + a / j, rel=1e-12)
        t, q, qd, qdd = assert_within_limits(traj, v, a, j)
        assert np.abs(qd).max() == pytest.approx(v, rel=1e-9) and np.abs(qdd).max() == pytest.approx(a, rel=1e-9)


def test_joints_are_synchronised_to_the_slowest_joints_own_time_optimum():
    rng = np.random.default_rng(7)
    for _ in range(10):
        q0, qf = rng.uniform(-2, 2, (2, 6))
        traj = jerk_limited(q0, qf, **LIMITS)
        alone = [jerk_limited(q0[[k]], qf[[k]], velocity_limits=V[k], acceleration_limits=A[k], jerk_limits=J[k]).duration
                 for k in range(6)]
        assert traj.duration == pytest.approx(max(alone), rel=1e-9)
        # every joint still moving until the end: none arrives early and waits
        q = traj.evaluate(np.linspace(0.0, traj.duration, 50)[1:-1])[0]
        assert np.all(np.abs(q - qf) > 1e-9)


def test_shorter_than_a_quintic_under_the_same_velocity_and_acceleration_limits():
    q0, qf = np.zeros(6), np.array([1.0, -2.0, 0.3, 0.8, 2.5, -1.0])
    fast = jerk_limited(q0, qf, **LIMITS).duration
    assert fast < 0.95 * quintic(q0, qf, velocity_limits=V, acceleration_limits=A).duration


def test_replanning_from_any_state_of_a_running_plan_is_continuous_in_q_qd_qdd():
    rng = np.random.default_rng(3)
    for _ in range(40):
        prev, _ = moving_state(rng, rng.uniform(-3, 3, 6))
        ts = rng.uniform(0.0, prev.duration)
        state = prev.evaluate(ts)
        nxt = jerk_limited(state[0], rng.uniform(-3, 3, 6), qd0=state[1], qdd0=state[2], **LIMITS)
        assert_within_limits(nxt, V, A, J)
        # the two plans joined at ts: no step in q, q̇ or q̈ (q̈ changes by at most J dt over dt = 1 µs)
        before, after = prev.evaluate(ts - 1e-6), nxt.evaluate(1e-6)
        np.testing.assert_allclose(np.stack(nxt.evaluate(0.0)), np.stack(state), rtol=0, atol=1e-12)
        assert np.all(np.abs(after[2] - before[2]) <= J * 2e-6 * (1 + REL) + 1e-11)
        assert np.all(np.abs(after[1] - before[1]) <= A * 2e-6 * (1 + REL) + 1e-11)


def test_a_start_at_the_velocity_limit_still_accelerating_within_rounding_is_planned():
    """States a plan passes through as it reaches its cruise velocity: v + a|a|/(2j) = v_max up to rounding."""
    traj = jerk_limited([0.0], [10.0], velocity_limits=1.0, acceleration_limits=2.0, jerk_limits=10.0)
    for ts in np.linspace(0.45, 0.75, 61):  # the approach to cruise: a from 2 down to 0 over [0.5, 0.7]
        q, qd, qdd = traj.evaluate(ts)
        nxt = jerk_limited(q, [5.0], qd0=qd, qdd0=qdd, velocity_limits=1.0, acceleration_limits=2.0, jerk_limits=10.0)
        assert_within_limits(nxt, 1.0, 2.0, 10.0)


def test_a_given_duration_is_kept_and_one_too_short_is_refused():
    traj = jerk_limited([0.0, 1.0], [1.0, 0.5], 5.0, **{k: v[:2] for k, v in LIMITS.items()})
    assert traj.duration == pytest.approx(5.0, rel=1e-12)
    assert_within_limits(traj, V[:2], A[:2], J[:2])
    with pytest.raises(VelkinError, match=r"duration: 0.5 s is too short: within the limits it takes at least 1\.7 s \(joint 0 alone 1\.7 s\)"):
        jerk_limited([0.0], [1.0], 0.5, velocity_limits=1.0, acceleration_limits=2.0, jerk_limits=10.0)


def test_via_points_are_crossed_moving_with_the_heuristic_velocity_and_no_acceleration():
    limits = {k: v[:3] for k, v in LIMITS.items()}
    traj = jerk_limited_via_points(POINTS, **limits)
    assert_within_limits(traj, V[:3], A[:3], J[:3])
    ends = traj.breaks[::PIECES, 0]  # segment k starts at break 9k
    q, qd, qdd = traj.evaluate(ends)
    np.testing.assert_allclose(q, POINTS, atol=1e-8)
    np.testing.assert_allclose(qdd[1:-1], 0.0, atol=1e-9)
    rest_to_rest = [jerk_limited(a, b, **limits).duration for a, b in zip(POINTS[:-1], POINTS[1:])]
    expected = heuristic_via_velocities(POINTS, np.concatenate([[0.0], np.cumsum(rest_to_rest)]))
    np.testing.assert_allclose(qd[1:-1], expected[1:-1], atol=1e-9)
    assert np.abs(qd[1:-1]).max() > 0.1  # it does not stop at every via point
    # across each segment boundary: continuous in q, q̇, q̈
    before, after = traj.evaluate(ends[1:-1] - 1e-7), traj.evaluate(ends[1:-1] + 1e-7)
    for x, y, bound in zip(before, after, (V, A, J)):
        assert np.all(np.abs(y - x) <= bound[:3] * 2e-7 * (1 + REL) + 1e-8)
    assert traj.duration < sum(rest_to_rest)  # faster than stopping at each point


def test_via_points_at_given_times():
    times = np.array([0.0, 2.5, 5.0, 7.0, 10.0])
    traj = jerk_limited_via_points(POINTS, times, **{k: v[:3] for k, v in LIMITS.items()})
    assert traj.duration == pytest.approx(10.0, rel=1e-12)
    np.testing.assert_allclose(traj.evaluate(times)[0], POINTS, atol=1e-8)
    with pytest.raises(VelkinError, match="times: .* too short for segment 1 "):
        jerk_limited_via_points(POINTS, [0.0, 2.5, 2.6, 7.0, 10.0], **{k: v[:3] for k, v in LIMITS.items()})


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(jerk_limits=None), "jerk_limits: expected 2 finite values > 0"),
        (dict(jerk_limits=np.inf), "jerk_limits: expected 2 finite values > 0"),
        (dict(jerk_limits=[1.0, -1.0]), "jerk_limits: expected 2 values > 0"),
        (dict(jerk_limits=[1.0, 2.0, 3.0]), "jerk_limits: expected 2 values"),
        (dict(qd0=[0.0, 1.5]), "qd0: joint 'b' starts or ends at 1.5, beyond its limit 1"),
        (dict(qdd0=[3.0, 0.0]), "qdd0: joint 'a' starts or ends at 3, beyond its limit 2"),
        (dict(qd0=[0.9, 0.0], qdd0=[2.0, 0.0]), "qd0, qdd0: joint 'a' .* reaches 1.1 .* beyond its velocity limit 1"),
        (dict(qd0=[0.0, np.nan]), "qd0: values must be finite"),
        (dict(duration=-1.0), "duration"),
    ],
)
def test_bad_input_names_the_field_and_the_joint(kwargs, message):
    args = dict(velocity_limits=1.0, acceleration_limits=2.0, jerk_limits=10.0, joint_names=["a", "b"])
    args.update(kwargs)
    with pytest.raises(VelkinError, match=message):
        jerk_limited([0.0, 0.0], [1.0, 1.0], **args)


def test_without_ruckig_a_clear_error_says_how_to_install_it():
    code = (
        "import sys; sys.modules['ruckig'] = None\n"  # as if not installed: import ruckig raises ImportError
        "from velkin_core import VelkinError\n"
        "from velkin_core.jerk_limited import jerk_limited\n"
        "try:\n    jerk_limited([0.0], [1.0], jerk_limits=1.0)\n"
        "except VelkinError as e:\n    print(e)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "jerk_limited: needs the ruckig package" in done.stdout and "pip install ruckig" in done.stdout
