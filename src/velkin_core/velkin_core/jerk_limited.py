"""Jerk-limited, time-optimal joint trajectories from any state, by ruckig (Berscheid & Kröger, "Jerk-limited
Real-time Trajectory Generation with Arbitrary Target States", RSS 2021).

``jerk_limited`` plans from (q0, q̇0, q̈0) to rest at the goal, ``jerk_limited_via_points`` through via points, within
per-joint velocity, acceleration and jerk limits, all joints time-synchronised (they start and arrive together).
Each joint of a ruckig plan is a sequence of phases of constant jerk, so the result is an exact velkin
``Trajectory`` of cubic pieces (q''' = the phase's jerk); a last, empty piece holds the goal exactly, at rest
(ruckig itself arrives within its position precision, 1e-8). Units are the caller's, as in velkin_core.trajectory
(rad or m; s): positions and limits only need to agree. Limits hold within ruckig's rounding (``ROUNDING``).

Via points: ruckig's community edition computes intermediate waypoints through a cloud service only (a network
call; offline in ruckig Pro), so velkin plans segment by segment: each segment is one ruckig plan from the state
where the previous one ended to the next point, which the arm crosses with zero acceleration and the velocity of
Craig's heuristic (``heuristic_via_velocities``: the mean of the neighbouring segments' mean velocities, 0 where a
joint turns back) over each segment's own rest-to-rest jerk-limited time (or over the given ``times``, the velocities
then clipped to the limits). The arm so moves through a via point in the direction it goes on in, without stopping;
each segment is time-optimal from its boundary states, the path as a whole is not.

Durations: without ``duration`` / ``times`` each plan is time-optimal; a given one is ruckig's minimum duration, and
one too short for the limits raises VelkinError. Velocity and acceleration limits may be inf (unlimited), jerk
limits must be finite. Start states are checked: |q̇0| and |q̈0| within the limits, and q̈0 brought to 0 at the jerk
limit must not carry q̇ beyond its limit (no plan within the limits starts there).

ruckig is imported when a plan is made, not with this module: velkin_core needs only numpy, numba and PyYAML, and a
clear VelkinError says how to install ruckig when it is missing.
"""

import functools

import numpy as np

from .checks import positive
from .errors import VelkinError
from .trajectory import Trajectory, _check_boundary, _joint, _limits, _names, _vector, _via_input, heuristic_via_velocities

PIECES = 9  # per joint and plan: ruckig's 2 brake phases and 7 phases, each of constant jerk
ROUNDING = 1e-9  # relative: ruckig's plans reach their limits within this (seen: 2e-16)


def _ruckig():
    try:
        import ruckig
    except ImportError:
        raise VelkinError("profile jerk_limited: needs the ruckig package, which is not installed "
                          "(pip install ruckig; velkin's requirements.txt pins the version)") from None
    return ruckig


@functools.lru_cache(maxsize=None)
def _planner(n):
    """One ruckig planner per joint count (its calculate() keeps no state between plans)."""
    return _ruckig().Ruckig(n)


def _jerk_limits(x, n):
    j = _limits(x, "jerk_limits", n)
    if not np.all(np.isfinite(j)):
        raise VelkinError(f"jerk_limits: expected {n} finite values > 0, got {np.asarray(x).tolist()!r}")
    return j


def _start_rate(x, limit, field, names):
    """A start velocity or acceleration (n,), None = 0: VelkinError beyond its limit; within ruckig's rounding
    beyond it (a state taken from a plan at its limit), put onto the limit."""
    if x is None:
        return np.zeros(limit.size)
    x = _vector(x, field, limit.size)
    _check_boundary(x, limit * (1.0 + ROUNDING), field, names)
    return np.clip(x, -limit, limit)


def _plan(start, target, target_velocity, limits, minimum_duration):
    """One time-synchronised ruckig plan (a ruckig.Trajectory) from start (q, q̇, q̈) to (target, target_velocity, 0)."""
    rk = _ruckig()
    n = len(target)
    inp = rk.InputParameter(n)
    inp.current_position, inp.current_velocity, inp.current_acceleration = (x.tolist() for x in start)
    inp.target_position, inp.target_velocity = target.tolist(), target_velocity.tolist()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = (x.tolist() for x in limits)
    if minimum_duration is not None:
        inp.minimum_duration = float(minimum_duration)
    out = rk.Trajectory(n)
    try:
        _planner(n).calculate(inp, out)
    except rk.RuckigError as e:
        reason = next((line for line in str(e).splitlines() if line.strip()), "no reason given")
        raise VelkinError(f"jerk_limited: ruckig found no plan ({reason.strip()})") from None
    return out


def _check_stoppable(start, limits, names):
    """VelkinError when a joint's start acceleration, brought to 0 at its jerk limit, carries its velocity beyond
    the limit (it reaches q̇0 + q̈0 |q̈0| / (2 j_max) then): no plan within the limits exists from there."""
    (_, v, a), (v_max, _, j_max) = start, limits
    reached = v + a * np.abs(a) / (2.0 * j_max)
    over = np.abs(reached) > v_max * (1.0 + ROUNDING)
    if np.any(over):
        j = int(np.argmax(over))
        raise VelkinError(f"qd0, qdd0: {_joint(j, names)} starts at velocity {v[j]:.6g} with acceleration {a[j]:.6g}: "
                          f"within its jerk limit {j_max[j]:.6g} it reaches {reached[j]:.6g} before its acceleration is "
                          f"0, beyond its velocity limit {v_max[j]:.6g}")


def _pieces(profiles, t0, duration):
    """The cubic pieces of one plan from t0: piece starts (9, n), Taylor coefficients (9, 4, n) and the state
    (q, q̇, q̈) it ends in. Per joint ruckig's brake (2 phases, empty unless a start within rounding of a limit
    needs them) and its 7 phases."""
    # per joint and piece (n, 5, 9): duration, and position, velocity, acceleration at its start, jerk
    rows = [(b.t + x.t, b.p + x.p[:-1], b.v + x.v[:-1], b.a + x.a[:-1], b.j + x.j) for x in profiles for b in (x.brake,)]
    h, p, v, a, j = np.array(rows).transpose(1, 2, 0)
    starts = np.zeros_like(h)
    np.cumsum(h[:-1], axis=0, out=starts[1:])
    end = tuple(np.array([(x.p[-1], x.v[-1], x.a[-1]) for x in profiles]).T)
    return t0 + np.minimum(starts, duration), np.stack([p, v, 0.5 * a, j / 6.0], axis=1), end


def jerk_limited_via_points(points, times=None, qd0=None, qdd0=None, velocity_limits=None, acceleration_limits=None,
                            jerk_limits=None, joint_names=None):
    """Jerk-limited plan from (points[0], qd0, qdd0) through points (P, n) to rest at points[-1] (module docstring):
    time-optimal segments, or segments of ``times`` (P,), from 0, when given."""
    pts, times = _via_input(points, times)
    n = pts.shape[1]
    names = _names(joint_names, n)
    limits = (_limits(velocity_limits, "velocity_limits", n), _limits(acceleration_limits, "acceleration_limits", n),
              _jerk_limits(jerk_limits, n))
    zero = np.zeros(n)
    start = (pts[0], _start_rate(qd0, limits[0], "qd0", names), _start_rate(qdd0, limits[1], "qdd0", names))
    _check_stoppable(start, limits, names)
    velocity = np.zeros((len(pts), n))  # at each point: 0 at the goal (and unused at the start, whose is qd0)
    if len(pts) > 2:
        nominal = times
        if nominal is None:  # each segment's rest-to-rest time (1 ns for a segment that does not move)
            h = [max(_plan((a, zero, zero), b, zero, limits, None).duration, 1e-9) for a, b in zip(pts[:-1], pts[1:])]
            nominal = np.concatenate([[0.0], np.cumsum(h)])
        velocity[1:-1] = np.clip(heuristic_via_velocities(pts, nominal)[1:-1], -limits[0], limits[0])
    starts, coefs, t0 = [], [], 0.0
    for k in range(1, len(pts)):
        wanted = None if times is None else times[k] - times[k - 1]
        plan = _plan(start, pts[k], velocity[k], limits, wanted)
        duration = plan.duration
        if wanted is not None and duration > wanted * (1.0 + 1e-9):
            field, segment = ("duration", "") if len(pts) == 2 else ("times", f" for segment {k} (points {k - 1} to {k})")
            slowest = int(np.argmax(plan.independent_min_durations))
            raise VelkinError(f"{field}: {wanted:.6g} s is too short{segment}: within the limits it takes at least "
                              f"{duration:.6g} s ({_joint(slowest, names)} alone {plan.independent_min_durations[slowest]:.6g} s)")
        s, c, start = _pieces(plan.profiles[0], t0, duration)  # the next segment starts where this one ends
        starts.append(s)
        coefs.append(c)
        t0 += duration
    hold = np.zeros((1, 4, n))
    hold[0, 0] = pts[-1]
    end = np.full((1, n), t0)
    return Trajectory(np.vstack(starts + [end, end]), np.concatenate(coefs + [hold]))


def jerk_limited(q0, qf, duration=None, qd0=None, qdd0=None, velocity_limits=None, acceleration_limits=None,
                 jerk_limits=None, joint_names=None):
    """Jerk-limited, time-optimal plan from (q0, qd0, qdd0) to rest at qf (n,) (module docstring); ``duration``
    given: exactly that long, or VelkinError when it is too short."""
    q0 = _vector(q0, "q0")
    qf = _vector(qf, "qf", q0.size)
    return jerk_limited_via_points(np.stack([q0, qf]), None if duration is None else [0.0, positive(duration, "duration")], qd0, qdd0,
                                   velocity_limits, acceleration_limits, jerk_limits, joint_names)
