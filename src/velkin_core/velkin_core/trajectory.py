"""Joint-space trajectories (Craig ch. 7): cubic, quintic, LSPB and paths through via points.

Every builder returns a ``Trajectory``: for each of the n joints a piecewise polynomial on
[0, duration], all joints starting and arriving together. Units are the caller's (rad or deg, m;
seconds): positions, velocity limits and acceleration limits only need to agree.

Durations. When ``duration`` (or a via point's ``times``) is not given it is the shortest one whose
velocities and accelerations stay within ``velocity_limits`` and ``acceleration_limits`` (per
joint; inf = unlimited): the slowest joint sets it and the others are stretched to it. Peaks are
found exactly (extrema of the polynomials), so sampled values never exceed the limits. When the
duration is given and limits are too, a duration too short for them raises VelkinError.

Errors name the joint: by ``joint_names`` (n names, e.g. ``robot.joint_names``) when given, else by its index from 0.
"""

import math

import numpy as np
from numpy.polynomial import polynomial as P

from .checks import positive
from .errors import VelkinError


class Trajectory:
    """Piecewise polynomials q_j(t), one per joint, on [0, duration]; immutable.

    ``breaks`` (K+1, n): piece boundaries per joint, from 0 to ``duration`` (pieces may be empty);
    ``coefs`` (K, d+1, n): Taylor coefficients about each piece's start, q = sum_k c_k (t - t_piece)^k.
    """

    def __init__(self, breaks, coefs):
        self.breaks = np.array(breaks, dtype=float)
        coefs = np.asarray(coefs, dtype=float)
        pad = np.zeros((coefs.shape[0], max(0, 4 - coefs.shape[1]), coefs.shape[2]))  # at least cubic: jerk is defined
        self.coefs = np.concatenate([coefs, pad], axis=1)
        self.breaks.flags.writeable = self.coefs.flags.writeable = False
        self.duration = float(self.breaks[-1, 0])
        self.n = self.breaks.shape[1]
        self._shared = bool(np.all(self.breaks == self.breaks[:, :1]))
        self._joints = np.arange(self.n)

    def evaluate(self, t):
        """(q, q_dot, q_ddot) at times t: scalar t -> each (n,), t of shape (N,) -> each (N, n).

        t outside [0, duration] is clamped to it (the trajectory holds its end states).
        """
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise VelkinError(f"t: times must be finite, got {t!r}")
        scalar = t.ndim == 0
        t = np.clip(np.atleast_1d(t), 0.0, self.duration)
        inner = self.breaks[1:-1]
        if self._shared:  # one time grid for all joints: products with the power table [t^k; (t^k)'; (t^k)'']
            piece = np.searchsorted(inner[:, 0], t, side="right")
            W = _powers(t - self.breaks[piece, 0], self.coefs.shape[1])  # (N, 3, d+1)
            if len(self.coefs) == 1:
                out = (W.reshape(-1, W.shape[-1]) @ self.coefs[0]).reshape(len(t), 3, self.n)
            else:
                out = W @ self.coefs[piece]
            out = (out[:, 0], out[:, 1], out[:, 2])
        else:
            piece = np.stack([np.searchsorted(inner[:, j], t, side="right") for j in range(self.n)], axis=-1)
            tau = t[:, None] - self.breaks[piece, self._joints]
            out = _horner(np.swapaxes(self.coefs[piece, :, self._joints], 1, 2), tau)
        return tuple(x[0] for x in out) if scalar else out

    def sample(self, dt):
        """(t (N,), q, q_dot, q_ddot (N, n)) every dt from 0, ending exactly at ``duration``."""
        dt = positive(dt, "dt")
        steps = math.floor(self.duration / dt + 1e-9)
        t = np.arange(steps + 1) * dt
        if self.duration - t[-1] > 1e-9 * max(1.0, self.duration):
            t = np.append(t, self.duration)
        t[-1] = self.duration
        return (t,) + self.evaluate(t)

    def peaks(self):
        """(max |q_dot|, max |q_ddot|) per joint over the whole trajectory, (n,) each, from the polynomials' extrema."""
        c = self.coefs.transpose(0, 2, 1)  # (K, n, d+1)
        dc = c[..., 1:] * np.arange(1.0, c.shape[-1])
        ddc = dc[..., 1:] * np.arange(1.0, dc.shape[-1])
        h = np.diff(self.breaks, axis=0)
        return _abs_max(dc, ddc, h), _abs_max(ddc, ddc[..., 1:] * np.arange(1.0, ddc.shape[-1]), h)


def _powers(tau, m):
    """(N, 3, m): tau^k, k tau^(k-1) and k (k-1) tau^(k-2) for k = 0 .. m-1, the rows that give p, p', p''."""
    W = np.zeros(tau.shape + (3, m))
    W[:, 0, 0] = 1.0
    np.cumprod(np.broadcast_to(tau[:, None], tau.shape + (m - 1,)), axis=-1, out=W[:, 0, 1:])
    k = np.arange(m, dtype=float)
    W[:, 1, 1:] = W[:, 0, :-1] * k[1:]
    W[:, 2, 2:] = W[:, 0, :-2] * (k[2:] * k[1:-1])
    return W


def _horner(c, tau):
    """p, p', p'' at tau (N, n) of p = sum_k c[:, k] tau^k, c (N, m, n): Horner's rule with derivatives."""
    p, dp, ddp = c[:, -1], np.zeros_like(tau), np.zeros_like(tau)
    for k in range(c.shape[1] - 2, -1, -1):
        ddp = ddp * tau + 2.0 * dp
        dp = dp * tau + p
        p = p * tau + c[:, k]
    return p, dp, ddp


def _abs_max(c, dc, h):
    """Per joint, the max over all pieces [0, h] of |p|, p with coefficients c (K, n, m) and p' with dc: at the
    piece ends and at the real roots of p' inside."""
    out = np.zeros(c.shape[1])
    for k in range(c.shape[0]):
        for j in range(c.shape[1]):
            r = P.polyroots(dc[k, j])
            r = r.real[(np.abs(r.imag) <= 1e-6 * h[k, j]) & (r.real > 0.0) & (r.real < h[k, j])]  # near-double roots too
            t = np.concatenate([[0.0, h[k, j]], r])
            out[j] = max(out[j], float(np.max(np.abs(P.polyval(t, c[k, j])))))
    return out


# Input


def _vector(x, field, n=None):
    """A finite float vector (n,), else VelkinError naming the field."""
    v = np.atleast_1d(np.asarray(x, dtype=float))
    if v.ndim != 1 or (n is not None and v.size != n):
        raise VelkinError(f"{field}: expected {n if n is not None else 'a vector of'} values, got shape {np.shape(x)}")
    if not np.all(np.isfinite(v)):
        raise VelkinError(f"{field}: values must be finite, got {v.tolist()}")
    return v


def _boundary(x, field, n):
    """A boundary velocity/acceleration (n,): None = 0."""
    return np.zeros(n) if x is None else _vector(x, field, n)


def _limits(x, field, n):
    """Per-joint limits (n,) from None (unlimited), a scalar or n values; each > 0, inf allowed."""
    if x is None:
        return np.full(n, np.inf)
    v = np.broadcast_to(np.asarray(x, dtype=float), (n,)) if np.ndim(x) == 0 else np.asarray(x, dtype=float)
    if v.shape != (n,) or np.isnan(v).any() or (v <= 0).any():
        raise VelkinError(f"{field}: expected {n} values > 0 (inf = unlimited), got {np.asarray(x).tolist()!r}")
    return v.astype(float)


# Polynomials


def cubic_coefficients(q0, qf, duration, qd0=0.0, qdf=0.0):
    """[a0, a1, a2, a3] of q(t) = a0 + a1 t + a2 t^2 + a3 t^3 from q0 (velocity qd0) to qf (qdf) in ``duration``.

    Craig eq. 7.11: a0 = q0, a1 = qd0, a2 = 3 (qf - q0) / T^2 - (2 qd0 + qdf) / T,
    a3 = -2 (qf - q0) / T^3 + (qd0 + qdf) / T^2; at rest (Craig eq. 7.6) a2 = 3 (qf - q0) / T^2,
    a3 = -2 (qf - q0) / T^3. Arguments broadcast; the result stacks them on a new first axis.
    """
    T, d = duration, np.subtract(qf, q0)
    return np.array(np.broadcast_arrays(q0, qd0, 3.0 * d / T**2 - (2.0 * qd0 + qdf) / T, -2.0 * d / T**3 + (qd0 + qdf) / T**2))


def quintic_coefficients(q0, qf, duration, qd0=0.0, qdf=0.0, qdd0=0.0, qddf=0.0):
    """[a0 .. a5] of the quintic from (q0, qd0, qdd0) to (qf, qdf, qddf) in ``duration`` (Craig eq. 7.19).

    a0 = q0, a1 = qd0, a2 = qdd0 / 2,
    a3 = (20 d - (8 qdf + 12 qd0) T - (3 qdd0 - qddf) T^2) / (2 T^3),
    a4 = (-30 d + (14 qdf + 16 qd0) T + (3 qdd0 - 2 qddf) T^2) / (2 T^4),
    a5 = (12 d - 6 (qdf + qd0) T + (qddf - qdd0) T^2) / (2 T^5), with d = qf - q0.
    """
    T, d = duration, np.subtract(qf, q0)
    a3 = (20.0 * d - (8.0 * qdf + 12.0 * qd0) * T - (3.0 * qdd0 - qddf) * T**2) / (2.0 * T**3)
    a4 = (-30.0 * d + (14.0 * qdf + 16.0 * qd0) * T + (3.0 * qdd0 - 2.0 * qddf) * T**2) / (2.0 * T**4)
    a5 = (12.0 * d - 6.0 * (qdf + qd0) * T + (qddf - qdd0) * T**2) / (2.0 * T**5)
    return np.array(np.broadcast_arrays(q0, qd0, np.multiply(qdd0, 0.5), a3, a4, a5))


def lspb_blend_time(q0, qf, duration, acceleration, joint_names=None):
    """Blend time t_b (n,) of a linear segment with parabolic blends of acceleration |a| (Craig sec. 7.3, "linear function with parabolic blends").

    t_b = T/2 - sqrt(a^2 T^2 - 4 a |qf - q0|) / (2 a), which needs a >= 4 |qf - q0| / T^2.
    """
    d = np.abs(np.subtract(qf, q0))
    a = np.asarray(acceleration, dtype=float)
    short = a * duration**2 < 4.0 * d * (1.0 - 1e-12)
    if np.any(short):
        j = int(np.argmax(short))
        need = 4.0 * d[j] / duration**2
        raise VelkinError(f"acceleration: {_joint(j, _names(joint_names, d.size))} needs at least {need:.6g} to move {d[j]:.6g} in {duration:.6g} s, got {float(np.broadcast_to(a, d.shape)[j]):.6g}")
    return duration / 2.0 - np.sqrt(np.maximum(a**2 * duration**2 - 4.0 * a * d, 0.0)) / (2.0 * a)


# Durations


def _names(joint_names, n):
    """joint_names as a tuple of n names, or None; another count raises VelkinError."""
    if joint_names is None:
        return None
    names = tuple(str(x) for x in joint_names)
    if len(names) != n:
        raise VelkinError(f"joint_names: expected {n} names, one per joint, got {len(names)}: {list(names)}")
    return names


def _joint(j, names):
    """How an error names joint j: ``joint 'name'``, or ``joint j`` (index from 0) without names."""
    return f"joint {j}" if names is None else f"joint {names[j]!r}"


def _single(coefs, duration):
    """One polynomial piece per joint on [0, duration] from coefficients (m, n)."""
    n = coefs.shape[1]
    return Trajectory([np.zeros(n), np.full(n, float(duration))], coefs[None])


def _hold(q):
    """Standing still at q: duration 0."""
    return _single(np.array([q, np.zeros_like(q)]), 0.0)


def _excess(traj, v, a):
    """The time scale factor that brings the worst joint exactly onto its limits (1 = on them, > 1 = over)."""
    pv, pa = traj.peaks()
    with np.errstate(divide="ignore", invalid="ignore"):
        return max(float(np.max(np.where(np.isinf(v), 0.0, pv / v))), math.sqrt(float(np.max(np.where(np.isinf(a), 0.0, pa / a)))))


def _within(traj, v, a):
    return _excess(traj, v, a) <= 1.0 + 1e-12


def _fit(build, v, a):
    """build(s) for the smallest time scale s found that keeps the limits v, a; None if nothing moves.

    Time scaling t -> s t divides velocities by s and accelerations by s^2, so when both ends are at
    rest the first estimate s = excess of build(1) is exact. Otherwise (given boundary velocities) the
    estimate is bracketed by factors of 1.5 and refined by bisection.
    """
    need = _excess(build(1.0), v, a)
    if need == 0.0:
        return None
    lo = hi = need
    if _within(build(hi), v, a):
        if not _within(build(hi * (1.0 - 1e-6)), v, a):
            return build(hi)  # on the limits: exact
        while lo > 1e-9 * hi and _within(build(lo), v, a):
            hi, lo = lo, lo / 1.5
    else:
        for _ in range(60):
            lo, hi = hi, hi * 1.5
            if _within(build(hi), v, a):
                break
        else:
            raise VelkinError("duration: no duration keeps every joint within its limits (a boundary velocity or acceleration exceeds them)")
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if _within(build(mid), v, a) else (mid, hi)
    return build(hi)


def _timed(build, duration, v, a, start, names=None):
    """build(duration), or with duration None the shortest duration within the limits (module docstring)."""
    if duration is None:
        if np.all(np.isinf(v)) and np.all(np.isinf(a)):
            raise VelkinError("duration: not given, and no finite velocity_limits or acceleration_limits to derive it from")
        traj = _fit(build, v, a)
        return _hold(start) if traj is None else traj
    traj = build(positive(duration, "duration"))
    _check_limits(traj, v, a, lambda: _fit(build, v, a), names)
    return traj


def _check_limits(traj, v, a, shortest=None, names=None):
    """VelkinError naming the joint and the limit when the trajectory exceeds it; ``shortest()`` gives the hint."""
    pv, pa = traj.peaks()
    for peak, limit, what in ((pv, v, "velocity"), (pa, a, "acceleration")):
        over = peak > limit * (1.0 + 1e-9)
        if np.any(over):
            j = int(np.argmax(peak / limit))
            hint = "" if shortest is None else f"; the shortest duration within the limits is {shortest().duration:.6g} s"
            raise VelkinError(
                f"duration: {traj.duration:.6g} s is too short: {_joint(j, names)} reaches |{what}| {peak[j]:.6g} > its limit {limit[j]:.6g}{hint}"
            )


# Profiles


def _check_boundary(x, limit, field, names=None):
    """VelkinError when a boundary velocity or acceleration already exceeds its joint's limit."""
    over = np.abs(x) > limit
    if np.any(over):
        j = int(np.argmax(over))
        raise VelkinError(f"{field}: {_joint(j, names)} starts or ends at {x[j]:.6g}, beyond its limit {limit[j]:.6g}")


def _endpoints(q0, qf):
    q0 = _vector(q0, "q0")
    return q0, _vector(qf, "qf", q0.size)


def cubic(q0, qf, duration=None, qd0=None, qdf=None, velocity_limits=None, acceleration_limits=None, joint_names=None):
    """Cubic from q0 to qf (Craig sec. 7.3), at rest or with boundary velocities qd0, qdf (n,)."""
    q0, qf = _endpoints(q0, qf)
    n = q0.size
    names = _names(joint_names, n)
    qd0, qdf = _boundary(qd0, "qd0", n), _boundary(qdf, "qdf", n)
    v, a = _limits(velocity_limits, "velocity_limits", n), _limits(acceleration_limits, "acceleration_limits", n)
    _check_boundary(qd0, v, "qd0", names)
    _check_boundary(qdf, v, "qdf", names)
    return _timed(lambda T: _single(cubic_coefficients(q0, qf, T, qd0, qdf), T), duration, v, a, q0, names)


def quintic(q0, qf, duration=None, qd0=None, qdf=None, qdd0=None, qddf=None, velocity_limits=None, acceleration_limits=None, joint_names=None):
    """Quintic from (q0, qd0, qdd0) to (qf, qdf, qddf) (Craig sec. 7.3, eq. 7.19); boundary rates default to 0."""
    q0, qf = _endpoints(q0, qf)
    n = q0.size
    names = _names(joint_names, n)
    b = [_boundary(x, f, n) for x, f in ((qd0, "qd0"), (qdf, "qdf"), (qdd0, "qdd0"), (qddf, "qddf"))]
    v, a = _limits(velocity_limits, "velocity_limits", n), _limits(acceleration_limits, "acceleration_limits", n)
    for x, limit, f in zip(b, (v, v, a, a), ("qd0", "qdf", "qdd0", "qddf")):
        _check_boundary(x, limit, f, names)
    return _timed(lambda T: _single(quintic_coefficients(q0, qf, T, *b), T), duration, v, a, q0, names)


def _lspb_pieces(q0, qf, T, tb):
    """Per joint: blend [0, tb] at +a, line [tb, T - tb] at V, blend [T - tb, T] at -a (Craig sec. 7.3)."""
    d = qf - q0
    V = d / (T - tb)
    acc = np.divide(V, tb, out=np.zeros_like(V), where=tb > 0.0)
    zero = np.zeros_like(d)
    half = 0.5 * acc * tb**2
    coefs = [[q0, zero, 0.5 * acc], [q0 + half, V, zero], [qf - half, V, -0.5 * acc]]
    return Trajectory([np.zeros_like(d), tb, T - tb, np.full_like(d, T)], np.array(coefs))


def _lspb_minimum_time(d, v, a):
    """Per joint, the time-optimal trapezoid (T_j, t_b,j) for |d| with limits v, a (triangular when v is not reached)."""
    d = np.abs(d)
    with np.errstate(divide="ignore", invalid="ignore"):
        cruise = d > v**2 / a
        T = np.where(cruise, d / v + v / a, 2.0 * np.sqrt(d / a))
        tb = np.where(cruise, v / a, T / 2.0)
    return np.nan_to_num(T), np.nan_to_num(tb)


def lspb(q0, qf, duration=None, blend_time=None, acceleration=None, velocity_limits=None, acceleration_limits=None, joint_names=None):
    """Linear segment with parabolic blends (trapezoidal velocity) from rest at q0 to rest at qf (Craig sec. 7.3).

    With ``duration``: give ``blend_time`` (0 < t_b <= T/2, the same for all joints) or ``acceleration``
    (|a| per joint, or one value; ``lspb_blend_time``); neither gives t_b = T/3. Without ``duration`` the
    limits set it: the slowest joint runs its time-optimal trapezoid, and the others share its blend
    time when that keeps them within their limits (a straight line in joint space), else each blends
    at its own acceleration limit.
    """
    q0, qf = _endpoints(q0, qf)
    n = q0.size
    names = _names(joint_names, n)
    v, a = _limits(velocity_limits, "velocity_limits", n), _limits(acceleration_limits, "acceleration_limits", n)
    if blend_time is not None and acceleration is not None:
        raise VelkinError("blend_time, acceleration: give one of them, not both")
    d = np.abs(qf - q0)
    if duration is None:
        moving = d > 0.0
        if np.any(moving & np.isinf(a)):
            raise VelkinError(f"acceleration_limits: an LSPB duration from limits needs a finite acceleration limit for every moving joint, got {a.tolist()}")
        T_j, tb_j = _lspb_minimum_time(d, v, a)
        if not np.any(moving):
            return _hold(q0)
        slowest = int(np.argmax(T_j))
        T, tb = float(T_j[slowest]), np.full(n, tb_j[slowest])
        shared_ok = (d / (tb * (T - tb)) <= a * (1.0 + 1e-12)) & (d / (T - tb) <= v * (1.0 + 1e-12))
        tb = np.where(shared_ok, tb, lspb_blend_time(q0, qf, T, np.where(np.isinf(a), 1.0, a), names))
        return _lspb_pieces(q0, qf, T, tb)
    T = positive(duration, "duration")
    if acceleration is not None:
        acc = _limits(acceleration, "acceleration", n)
        tb = lspb_blend_time(q0, qf, T, acc, names)
    else:
        tb = T / 3.0 if blend_time is None else positive(blend_time, "blend_time")
        if tb > T / 2.0:
            raise VelkinError(f"blend_time: must be <= duration / 2 = {T / 2.0:.6g} s, got {tb:.6g}")
        tb = np.full(n, tb)
    traj = _lspb_pieces(q0, qf, T, tb)
    _check_limits(traj, v, a, names=names)
    return traj


# Via points


def _via_input(points, times):
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] < 2:
        raise VelkinError(f"points: need at least 2 points (start and goal), each with n joint values; got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise VelkinError("points: values must be finite")
    if times is None:
        return pts, None
    t = _vector(times, "times", pts.shape[0])
    if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise VelkinError(f"times: must start at 0 and increase strictly, one per point, got {t.tolist()}")
    return pts, t


def heuristic_via_velocities(points, times, qd0=None, qdf=None):
    """Velocities (P, n) at the points (Craig sec. 7.3): at a via point the average of the two neighbouring
    segment slopes, or 0 where the slope changes sign; qd0, qdf at the ends (default 0)."""
    pts, t = _via_input(points, times)
    n = pts.shape[1]
    slope = np.diff(pts, axis=0) / np.diff(t)[:, None]
    inner = np.where(slope[:-1] * slope[1:] > 0.0, 0.5 * (slope[:-1] + slope[1:]), 0.0)
    return np.vstack([_boundary(qd0, "qd0", n), inner, _boundary(qdf, "qdf", n)])


def spline_via_velocities(points, times, qd0=None, qdf=None):
    """Velocities (P, n) at the points that make the cubic segments continuous in acceleration (the clamped
    cubic spline; Craig sec. 7.3). With h_k, d_k the duration and displacement of segment k, at every via point
    v_{k-1} / h_{k-1} + 2 v_k (1 / h_{k-1} + 1 / h_k) + v_{k+1} / h_k = 3 (d_{k-1} / h_{k-1}^2 + d_k / h_k^2)."""
    pts, t = _via_input(points, times)
    n = pts.shape[1]
    h, d = np.diff(t), np.diff(pts, axis=0)
    v = np.vstack([_boundary(qd0, "qd0", n), np.zeros((len(t) - 2, n)), _boundary(qdf, "qdf", n)])
    if len(t) > 2:
        m = len(t) - 2
        A = np.zeros((m, m))
        k = np.arange(m)
        A[k, k] = 2.0 * (1.0 / h[:-1] + 1.0 / h[1:])
        A[k[1:], k[:-1]] = 1.0 / h[1:-1]
        A[k[:-1], k[1:]] = 1.0 / h[1:-1]
        rhs = 3.0 * (d[:-1] / h[:-1, None] ** 2 + d[1:] / h[1:, None] ** 2)
        rhs[0] -= v[0] / h[0]
        rhs[-1] -= v[-1] / h[-1]
        v[1:-1] = np.linalg.solve(A, rhs)
    return v


_VIA_METHODS = {"heuristic": heuristic_via_velocities, "spline": spline_via_velocities}


def via_points(points, times=None, method="heuristic", qd0=None, qdf=None, velocity_limits=None, acceleration_limits=None, joint_names=None):
    """Cubic segments through points (P, n) at ``times`` (P,), from 0, with via velocities by ``method``:
    ``heuristic`` (Craig's rule, continuous velocity) or ``spline`` (continuous acceleration).

    Without times the limits set them: segment durations in proportion to each segment's rest-to-rest
    cubic time, then scaled together to the shortest within the limits.
    """
    pts, t = _via_input(points, times)
    if method not in _VIA_METHODS:
        raise VelkinError(f"method: {method!r} is not one of {list(_VIA_METHODS)}")
    n = pts.shape[1]
    names = _names(joint_names, n)
    qd0, qdf = _boundary(qd0, "qd0", n), _boundary(qdf, "qdf", n)
    v, a = _limits(velocity_limits, "velocity_limits", n), _limits(acceleration_limits, "acceleration_limits", n)
    _check_boundary(qd0, v, "qd0", names)
    _check_boundary(qdf, v, "qdf", names)

    def build(times):
        vel = _VIA_METHODS[method](pts, times, qd0, qdf)
        coefs = cubic_coefficients(pts[:-1], pts[1:], np.diff(times)[:, None], vel[:-1], vel[1:])
        return Trajectory(np.repeat(times[:, None], n, axis=1), coefs.transpose(1, 0, 2))

    if t is not None:
        traj = build(t)
        _check_limits(traj, v, a, names=names)
        return traj
    if np.all(np.isinf(v)) and np.all(np.isinf(a)):
        raise VelkinError("times: not given, and no finite velocity_limits or acceleration_limits to derive them from")
    d = np.abs(np.diff(pts, axis=0))
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.max(np.nan_to_num(np.maximum(1.5 * d / v, np.sqrt(6.0 * d / a))), axis=1)
    if not np.any(h > 0.0):
        raise VelkinError("points: all points are equal; there is nothing to move")
    nominal = np.concatenate([[0.0], np.cumsum(np.maximum(h, 1e-3 * h.max()))])
    return _fit(lambda s: build(nominal * s), v, a)
