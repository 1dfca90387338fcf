"""velkin_core.smoothing: acceleration- and jerk-limited joint velocity commands, direction kept, stops inside the
position limits."""
import numpy as np
import pytest

from velkin_core.errors import VelkinError
from velkin_core.smoothing import approach_scale, per_joint_limits, ramp_start, smooth_velocity

N, DT = 6, 0.01
VMAX = np.full(N, 1.0)
INF = np.full(N, np.inf)
FAR = np.full(N, 1e3)  # position limits out of reach
TOL = 1e-9


def run(targets, amax, jmax=INF, lower=-FAR, upper=FAR, q0=None, v0=None):
    """Commands for a stream of wanted velocities (one per period), integrating q; (x (k, n), q (k, n), codes)."""
    q = np.zeros(N) if q0 is None else np.array(q0, dtype=float)
    v = np.zeros(N) if v0 is None else np.array(v0, dtype=float)
    before = v.copy()
    xs, qs, codes = [], [], []
    for t in targets:
        x, code = smooth_velocity(t, v, before, q, DT, VMAX, lower, upper, amax, jmax)
        q = q + x * DT
        before, v = v, x
        xs.append(x), qs.append(q), codes.append(code)
    return np.array(xs), np.array(qs), codes


def test_ramp_start_is_the_inverse_of_the_ramp_sum():
    rng = np.random.default_rng(0)
    for _ in range(500):
        total, step = rng.uniform(0, 40), rng.uniform(0.01, 3)
        x = ramp_start(total, step)
        terms = [x - m * step for m in range(int(x / step) + 2) if x - m * step > 0]
        assert sum(terms) == pytest.approx(total, rel=1e-12, abs=1e-12)
    assert ramp_start(0.0, 1.0) == 0.0 and ramp_start(-1.0, 1.0) == 0.0
    assert ramp_start(2.5, np.inf) == 2.5 and ramp_start(np.inf, 1.0) == np.inf


def test_without_limits_the_command_passes_unchanged():
    rng = np.random.default_rng(1)
    targets = rng.uniform(-1, 1, (50, N))
    x, _, codes = run(targets, INF)
    np.testing.assert_array_equal(x, targets)
    assert set(codes) == {"passed"}


def test_acceleration_bound_and_direction_from_rest_and_on_a_stop():
    amax = np.full(N, 2.0)
    t = np.array([0.8, -0.4, 0.2, 0.0, 0.1, -0.6])
    x, _, codes = run([t] * 60 + [np.zeros(N)] * 60, amax)
    steps = np.abs(np.diff(np.vstack([np.zeros(N), x]), axis=0))
    assert steps.max() <= 2.0 * DT * (1 + TOL)
    ramp = x[:5]
    assert all(np.allclose(r / np.linalg.norm(r), t / np.linalg.norm(t), atol=1e-12) for r in ramp)  # along the command
    assert codes[0] == "scaled" and codes[59] == "passed"
    np.testing.assert_array_equal(x[59], t)  # reached: then exactly the command
    stop = x[60:]
    moving = [s for s in stop if s.any()]
    assert all(np.allclose(s / np.linalg.norm(s), t / np.linalg.norm(t), atol=1e-12) for s in moving)  # decelerates along itself
    assert not stop[-1].any()
    assert len(moving) == int(np.ceil(0.8 / (2.0 * DT))) - 1  # the critical joint at a_max, all joints end together


def test_per_joint_acceleration_limits_scale_the_whole_vector():
    amax = np.array([1.0, 4.0, 4.0, 4.0, 4.0, 4.0])
    t = np.array([0.5, 0.5, 0.0, 0.0, 0.0, 0.0])
    x, _, _ = run([t], amax)
    np.testing.assert_allclose(x[0], [0.01, 0.01, 0, 0, 0, 0], atol=1e-15)  # joint 1's a_max dt sets the pace


def test_a_turn_blends_along_the_line_between_the_commands():
    amax = np.full(N, 2.0)
    a, b = np.array([0.5, 0, 0, 0, 0, 0]), np.array([0, 0.5, 0, 0, 0, 0])
    x, _, codes = run([a] * 40 + [b] * 40, amax)
    assert "blended" in codes[40:]
    turning = x[40:60]
    np.testing.assert_allclose(turning[:, 0] + turning[:, 1], 0.5, atol=1e-12)  # on the segment from a to b
    np.testing.assert_array_equal(x[-1], b)


def test_random_streams_keep_every_bound():
    rng = np.random.default_rng(2)
    amax, lower, upper = rng.uniform(1.0, 5.0, N), np.full(N, -0.6), np.full(N, 0.6)
    targets, t = [], np.zeros(N)
    for k in range(3000):
        if k % 37 == 0:
            t = rng.normal(size=N) * rng.choice([0.0, 0.3, 3.0])
        targets.append(t)
    x, q, codes = run(targets, amax, lower=lower, upper=upper)
    steps = np.abs(np.diff(np.vstack([np.zeros(N), x]), axis=0))
    assert np.all(steps <= amax * DT * (1 + TOL))
    assert np.abs(x).max() <= 1.0
    assert q.min() >= -0.6 - TOL and q.max() <= 0.6 + TOL  # braking at a_max ends inside the position limits
    assert np.abs(q).max() > 0.55  # and the stream did reach them
    assert {"passed", "scaled", "blended"} <= set(codes)


def test_jerk_bound_away_from_the_position_limits():
    rng = np.random.default_rng(3)
    amax, jmax = np.full(N, 3.0), np.full(N, 40.0)
    targets, t = [], np.zeros(N)
    for k in range(3000):
        if k % 53 == 0:
            t = rng.normal(size=N) * rng.choice([0.0, 0.3, 3.0])
        targets.append(t)
    targets += [np.zeros(N)] * 200  # and a stop
    x, _, _ = run(targets, amax, jmax)
    v = np.vstack([np.zeros((2, N)), x])
    assert np.all(np.abs(np.diff(v, axis=0)) <= amax * DT * (1 + TOL))
    assert np.all(np.abs(np.diff(v, 2, axis=0)) <= jmax * DT * DT * (1 + TOL))
    assert np.abs(x).max() <= 1.0 and not x[-1].any()


def test_jerk_limited_velocity_settles_on_the_command_without_overshoot():
    amax, jmax = np.full(N, 2.0), np.full(N, 20.0)
    t = np.array([0.6, 0.3, 0, 0, 0, 0])
    x, _, _ = run([t] * 200, amax, jmax)
    assert x[:, 0].max() <= 0.6 + 1e-12 and x[:, 1].max() <= 0.3 + 1e-12
    np.testing.assert_allclose(x[-1], t, atol=1e-12)
    ramp = [r for r in x if 0 < r[0] < 0.6]
    assert all(abs(r[0] - 2 * r[1]) < 1e-12 for r in ramp)  # along the command on the way
    accel = np.diff(x[:, 0]) / DT
    assert accel.max() == pytest.approx(2.0)  # reaches a_max in the middle


def test_per_joint_limits():
    np.testing.assert_array_equal(per_joint_limits([], 3, "a"), [np.inf] * 3)
    np.testing.assert_array_equal(per_joint_limits([2.0], 3, "a"), [2.0] * 3)
    np.testing.assert_array_equal(per_joint_limits([1, 2, 3], 3, "a"), [1.0, 2.0, 3.0])
    for bad in ([1.0, 2.0], [0.0], [-1.0, 1.0, 1.0], [np.nan]):
        with pytest.raises(VelkinError, match="max_joint_acceleration"):
            per_joint_limits(bad, 3, "max_joint_acceleration")


def test_approach_scale_brakes_into_a_target_without_overshoot():
    """A joint-space P loop (gain 10/s, scaled as a whole into the velocity limits, as the node's pose mode is)
    through the smoother: scaled by approach_scale, no joint passes its goal."""
    rng = np.random.default_rng(4)
    for jerk in (np.inf, 10.0, 40.0, 200.0):
        amax, jmax = np.full(N, 2.0), np.full(N, jerk)
        for _ in range(5):
            goal = rng.uniform(-0.8, 0.8, N)
            q, v, before = np.zeros(N), np.zeros(N), np.zeros(N)
            for _ in range(600):
                want = 10.0 * (goal - q)
                want = want * min(1.0, 1.0 / np.abs(want).max())
                want = want * approach_scale(want, goal - q, amax, jmax, DT)
                x, _ = smooth_velocity(want, v, before, q, DT, VMAX, -FAR, FAR, amax, jmax)
                q = q + x * DT
                before, v = v, x
                assert np.all(np.sign(goal) * (goal - q) >= -1e-9), (jerk, goal - q)  # never beyond the goal
            np.testing.assert_allclose(q, goal, atol=1e-6)
    assert approach_scale(np.zeros(N), np.ones(N), np.ones(N), INF, DT) == 1.0
    assert approach_scale(np.ones(N), np.zeros(N), np.ones(N), INF, DT) == 0.0  # at the target: no speed left
