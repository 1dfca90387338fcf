"""Smooth joint velocity commands: the change of q_dot per control period bounded by an acceleration and a jerk limit,
the direction of q_dot kept wherever the limits allow it, stops that end inside the position limits.

One call per control period dt turns the wanted joint velocity t (n,) (rad/s or m/s, e.g. a resolver's output, zeros
for a stop) into the one to command, x, given the two previous commands v (the last) and v_1 (the one before), the
configuration q and per-joint limits: |x| <= v_max, a_max (per joint, inf = none) and j_max (inf = none).

Per joint, an interval [L, U] for x, from bounds in this order of priority (each clipped into those before it, so it is
never empty; a bound yields only to one before it):

1. hard, never exceeded: |x| <= v_max, and the position limits (margins applied) not crossed even while braking at
   a_max: x <= b(upper - q), -x <= b(q - lower), where b(d) is the largest speed from which the braking commands
   b, b - a_max dt, b - 2 a_max dt, ... (each held for dt) cover at most d. Without a_max, b(d) = d / dt: the
   resolver's own bound (velocity_bounds_into). t is first scaled as a whole into these (direction kept).
2. acceleration: |x - v| <= a_max dt.
3. jerk: |x - 2 v + v_1| <= j_max dt^2 (the acceleration (x - v) / dt changes by at most j_max dt).
4. with a jerk limit, no overshoot: the acceleration a = (x - v) / dt is at most the largest from which ramping it
   down by j_max dt per period still ends at or before t (above v; before the hard bound when t is below v), and
   likewise from below; without it the velocity would ring around t and could overshoot v_max.

Bounds 1 and 4 are both r(T, u): the largest x >= 0 whose ramp x, x - u, x - 2u, ... (its positive terms) sums to at
most T; with E = T / u and M = floor((sqrt(8E + 1) - 1) / 2) (the last whole term of the ramp), r = u (E / (M + 1) +
M / 2), since sum_{m=0}^{M} (x - m u) = (M + 1)(x - M u / 2) (an arithmetic series). b(d) = r(d / dt, a_max dt);
the overshoot bound is a <= r(e / dt, j_max dt) for a velocity gap e. Both keep themselves feasible from one
period to the next (a command on the ramp leaves the rest of the ramp for the next period): braking at a_max from a
speed <= b(d) stays <= b(d') at the next position.

Then x is, in this order, the first that fits in every joint's [L, U]:

1. s t with the largest s in [0, 1]: along the command (a filtered twist is a twist along the command, scaled);
2. v + s (t - v) with the largest s in [0, 1]: the straight line from the last command to t (a turn, or a stop,
   which decelerates v along its own direction: all joints end together);
3. t clipped into [L, U] per joint (the limits conflict, e.g. a jerk limit cannot follow a reversal in one period).

With no limit that binds, x = t exactly. The braking curve of bound 1 is the acceleration-limited one also when a
jerk limit is set: close to a position limit the jerk bound can yield to it (the acceleration bound does not). The bounds and the choice follow the acceleration-limited smoothing that
MoveIt Servo applies (keep the displacement along the command where the acceleration limits allow it; facts, not its
code); the ramp formulas are the arithmetic series above.
"""

import math

import numba
import numpy as np

from .errors import VelkinError
from .jit import any_layout, kernel, specialization
from .resolver import joint_scale_range

SMOOTHING_CODES = ("passed", "scaled", "blended", "clipped")  # which of the choices above made x (0: x = t)
_TOLERANCE = 1e-12  # a line whose feasible scales overlap to rounding counts as feasible


@kernel(inline=True)
def ramp_start(total, step):
    """r(T, u) of the module docstring: the largest x >= 0 whose ramp x, x - u, ... sums to at most T (0 for T <= 0)."""
    if not total > 0.0:
        return 0.0
    if math.isinf(total) or math.isinf(step):
        return total  # no bound, or a single term (no limit on how fast the ramp falls)
    e = total / step
    m = math.floor((math.sqrt(8.0 * e + 1.0) - 1.0) * 0.5)
    return step * (e / (m + 1.0) + 0.5 * m)


@kernel(inline=True)
def _clip(x, lo, hi):
    return min(max(x, lo), hi)


@kernel(inline=True)
def _line_range(a, b, lo, hi):
    """(feasible, up): lo <= s a + b <= hi for every joint exactly when down <= s <= up within [0, 1]; feasible when
    down <= up to rounding (then s = up, the largest, is used)."""
    down, up = 0.0, 1.0
    for i in range(a.shape[0]):
        u, d = joint_scale_range(a[i], b[i], lo[i], hi[i])
        up, down = min(up, u), max(down, d)
    return down <= up + _TOLERANCE, up


@kernel
def smooth_velocity_into(target, last, before, q, dt, vmax, lower, upper, amax, jmax, work, out):
    """x (module docstring) into out (n,): target t, the last two commands v and v_1, configuration q, period dt (s),
    limits vmax, lower, upper (margins applied), amax, jmax (inf: none), all (n,); work (4, n) scratch.
    Returns the index in SMOOTHING_CODES of the choice that made x."""
    n = target.shape[0]
    lo, hi, t, zero = work[0], work[1], work[2], work[3]
    for i in range(n):  # 1. hard bounds
        brake = amax[i] * dt
        hi[i] = min(vmax[i], ramp_start((upper[i] - q[i]) / dt, brake))
        lo[i] = -min(vmax[i], ramp_start((q[i] - lower[i]) / dt, brake))
        zero[i] = 0.0
    _, scale = _line_range(target, zero, lo, hi)  # s = 0 is always feasible: 0 is inside every hard interval
    passed = scale == 1.0
    for i in range(n):
        ti, v = scale * target[i], last[i]
        t[i] = ti
        step = amax[i] * dt  # 2. acceleration
        low, high = _clip(v - step, lo[i], hi[i]), _clip(v + step, lo[i], hi[i])
        if not math.isinf(jmax[i]):
            jerk = jmax[i] * dt
            accel = v - before[i]  # (v - v_1) / dt, times dt
            low, high = _clip(v + accel - jerk * dt, low, high), _clip(v + accel + jerk * dt, low, high)  # 3. jerk
            ceiling = ti if ti >= v else hi[i]  # 4. no overshoot of t, nor of the hard bounds
            floor = ti if ti <= v else lo[i]
            up = v + dt * ramp_start((ceiling - v) / dt, jerk)
            down = v - dt * ramp_start((v - floor) / dt, jerk)
            low, high = _clip(down, low, high), _clip(up, low, high)
        lo[i], hi[i] = low, high
    feasible, up = _line_range(t, zero, lo, hi)
    if feasible:
        for i in range(n):
            out[i] = _clip(up * t[i], lo[i], hi[i])
        return 0 if passed and up == 1.0 else 1
    for i in range(n):
        zero[i] = t[i] - last[i]  # the line from v to t (zero is free now)
    feasible, up = _line_range(zero, last, lo, hi)
    if feasible:
        for i in range(n):
            out[i] = _clip(last[i] + up * zero[i], lo[i], hi[i])
        return 2
    for i in range(n):
        out[i] = _clip(t[i], lo[i], hi[i])
    return 3


@kernel
def approach_scale(velocity, distance, amax, jmax, dt):
    """The largest s in [0, 1] with |s velocity_i| <= b_i for every joint: a speed from which braking still stops within
    the distance d_i left to a target. Without a jerk limit b = r(d / dt, a dt) (bound 1's braking curve); with one,
    the acceleration may first have to turn from +a to -a, which takes 2 a / j at the jerk limit, and b is the v with
    v t + v^2 / (2 a) = d, t = 2 a / j + dt (at most v meanwhile, and one period of delay: conservative; no joint
    passed its goal in the jerk-limited P loops of test_smoothing), b = a (sqrt(t^2 + 2 d / a) - t)."""
    s = 1.0
    for i in range(velocity.shape[0]):
        v = abs(velocity[i])
        if v > 0.0:
            d, a = abs(distance[i]), amax[i]
            if math.isinf(jmax[i]) or math.isinf(a):
                b = ramp_start(d / dt, a * dt)
            else:
                t = 2.0 * a / jmax[i] + dt
                b = a * (math.sqrt(t * t + 2.0 * d / a) - t)
            s = min(s, b / v)
    return s


def compiled_smoother():
    """``smooth_velocity_into`` compiled for float vectors of any layout, without numba's per-call type dispatch
    (jit.specialization): call it with float64 arrays only (vectors (n,), work (4, n)) and a float dt."""
    vector = any_layout(np.zeros(1))
    return specialization(smooth_velocity_into, *[vector] * 4, numba.float64, *[vector] * 5, any_layout(np.zeros((4, 1))), vector)


def per_joint_limits(values, n, field):
    """(n,) limits from ``values``: [] (none: inf), one value for every joint, or one per joint; each finite and > 0."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        return np.full(n, np.inf)
    if v.size not in (1, n) or not np.all(np.isfinite(v) & (v > 0)):
        raise VelkinError(f"{field}: expected none, one value or {n} values, each finite and > 0, got {list(values)}")
    return np.broadcast_to(v, (n,)).copy()


def smooth_velocity(target, last, before, q, dt, vmax, lower, upper, amax, jmax):
    """(x (n,), code) of ``smooth_velocity_into`` for float vectors (a new array; the node calls the kernel in place)."""
    args = [np.ascontiguousarray(a, dtype=float) for a in (target, last, before, q)]
    limits = [np.ascontiguousarray(a, dtype=float) for a in (vmax, lower, upper, amax, jmax)]
    out = np.empty(args[0].shape)
    code = smooth_velocity_into(*args, float(dt), *limits, np.empty((4, out.shape[0])), out)
    return out, SMOOTHING_CODES[code]
