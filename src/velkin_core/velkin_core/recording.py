"""Analysis of a recorded joint trajectory, fed in chunks with bounded memory.

Input: sample times t (s, strictly increasing; samples whose time does not advance are dropped and
counted), positions q (N, n) in chain order, and optionally measured velocities q̇, joint efforts
and tip wrenches (NaN where a sample lacks them). Per sample, with the batched core:

- q̇ from the messages, else differentiated, and q̈ = d q̇ / dt: second-order central differences on
  the non-uniform grid, first order at the ends (numpy.gradient; Fornberg 1988);
- tool pose and base-frame Jacobian J, manipulability, σmin, condition number and singularity class
  (singularity.SingularityAnalyzer.metrics_and_jacobians, compiled); tool twist J q̇; torques τ = Jᵀ F for a
  tip wrench F (statics convention: the wrench the tool exerts, at the tool origin; Craig eq. 5.93), both in
  the compiled ``tool_motion_into``;
- distance to the position limits, min(q - lower, upper - q).

Events (runs of consecutive samples, [t_start, t_end]):

- near-singular: σmin < ``sigma_threshold``;
- limit approach: q within ``limit_margin`` x (upper - lower) of a limit, or |q̇| above
  (1 - ``limit_margin``) x the velocity limit;
- spike: a sample off the straight line through its two neighbours, x_i - x̂_i with
  x̂_i = x_{i-1} + (x_{i+1} - x_{i-1}) (t_i - t_{i-1}) / (t_{i+1} - t_{i-1}), by more than ``spike_fraction``
  of the velocity limit v (1 rad/s or m/s where the model has none) for q̇; for q̈ by more than
  ``spike_fraction`` v / Δt_i, Δt_i = (t_{i+1} - t_{i-1}) / 2 (a velocity change of that size within one sample);
- timestamp gap: t_i - t_{i-1} > ``gap_factor`` x the median interval.

Chunking does not change the result: a sample is finalised once the three samples after it are
known (q̈ and its spike test need q_{i-3} .. q_{i+3}), samples are finalised in whole blocks of JACOBI_BLOCK
counted from the first (the batched metrics iterate each block's Jacobi rotations until its last matrix has
converged, so that a σ near zero depends on its block-mates in its last digits), and every accumulator depends only
on the finalised samples in order (``recording_streams``); only the path length, a sum, is added up per chunk.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from .chain import rotate
from .checks import positive
from .conventions import RECORDING_LIMIT_MARGIN, RECORDING_SIGMA_THRESHOLD
from .errors import VelkinError
from .jit import kernel
from .linalg import JACOBI_BLOCK
from .recording_streams import Envelope, GapFinder, Peak, Runs
from .singularity import SingularityAnalyzer

SIGMA_THRESHOLD = RECORDING_SIGMA_THRESHOLD
LIMIT_MARGIN = RECORDING_LIMIT_MARGIN
SPIKE_FRACTION = 0.25
GAP_FACTOR = 3.0
_LAG = 3  # samples held back (and kept as context) around each finalised block


@kernel
def gradient_into(t, x, out):
    """out = dx/dt along axis 0 on the grid t (N,), as numpy.gradient(x, t, axis=0) computes it (zeros for N < 2).

    Interior, second order on the non-uniform grid (Fornberg 1988), h1 = t_i - t_(i-1), h2 = t_(i+1) - t_i:
    a x_(i-1) + b x_i + c x_(i+1) with a = -h2 / (h1 (h1 + h2)), b = (h2 - h1) / (h1 h2), c = h1 / (h2 (h1 + h2));
    (x_(i+1) - x_(i-1)) / (2 h) when every step equals h. Ends: first-order one-sided differences.
    """
    N, k = x.shape
    if N < 2:
        out[:] = 0.0
        return
    h = t[1] - t[0]
    uniform = True
    for i in range(1, N - 1):
        if t[i + 1] - t[i] != h:
            uniform = False
            break
    last = t[N - 1] - t[N - 2]
    for j in range(k):
        out[0, j] = (x[1, j] - x[0, j]) / h
        out[N - 1, j] = (x[N - 1, j] - x[N - 2, j]) / last
    for i in range(1, N - 1):
        if uniform:
            for j in range(k):
                out[i, j] = (x[i + 1, j] - x[i - 1, j]) / (2.0 * h)
        else:
            h1, h2 = t[i] - t[i - 1], t[i + 1] - t[i]
            a, b, c = -h2 / (h1 * (h1 + h2)), (h2 - h1) / (h1 * h2), h1 / (h2 * (h1 + h2))
            for j in range(k):
                out[i, j] = a * x[i - 1, j] + b * x[i, j] + c * x[i + 1, j]


@kernel
def off_line_into(t, x, r, dt):
    """r = x_i - x̂_i (module docstring) for interior samples, 0 at both ends; dt_i = (t_(i+1) - t_(i-1)) / 2
    (inf at the ends)."""
    N, k = x.shape
    for i in range(N):
        if i == 0 or i == N - 1:
            dt[i] = np.inf
            for j in range(k):
                r[i, j] = 0.0
            continue
        w = (t[i] - t[i - 1]) / (t[i + 1] - t[i - 1])
        dt[i] = 0.5 * (t[i + 1] - t[i - 1])
        for j in range(k):
            r[i, j] = x[i, j] - (x[i - 1, j] + (x[i + 1, j] - x[i - 1, j]) * w)


def _gradient(t, x):
    """gradient_into into a new array."""
    x = np.ascontiguousarray(x, dtype=float)
    out = np.empty_like(x)
    gradient_into(np.ascontiguousarray(t, dtype=float), x, out)
    return out


def _off_line(t, x):
    """off_line_into into new arrays: (r, dt)."""
    x = np.ascontiguousarray(x, dtype=float)
    r, dt = np.empty_like(x), np.empty(t.shape)
    off_line_into(np.ascontiguousarray(t, dtype=float), x, r, dt)
    return r, dt


@kernel
def tool_motion_into(J, T, qd, F, tool_axes, speed, angular_speed, tau):
    """Per sample k, from the base-frame Jacobian J[k] (6, n) at the tool origin and the tool pose T[k] (3, 4):
    the tool twist J q̇ = [v; w] (base axes), speed[k] = |v|, angular_speed[k] = |w|; and the joint torques
    tau[k] = J^T F (Craig eq. 5.93) for the tip wrench F[k] = [f; m] (at the tool origin; NaN rows give NaN),
    first turned to base axes, [R f; R m], when ``tool_axes``."""
    n = J.shape[2]
    for k in range(J.shape[0]):
        Jk = J[k]
        v0 = v1 = v2 = w0 = w1 = w2 = 0.0
        for j in range(n):
            x = qd[k, j]
            v0 += Jk[0, j] * x
            v1 += Jk[1, j] * x
            v2 += Jk[2, j] * x
            w0 += Jk[3, j] * x
            w1 += Jk[4, j] * x
            w2 += Jk[5, j] * x
        speed[k] = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        angular_speed[k] = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
        f0, f1, f2, m0, m1, m2 = F[k, 0], F[k, 1], F[k, 2], F[k, 3], F[k, 4], F[k, 5]
        if tool_axes:
            f0, f1, f2 = rotate(T[k], (f0, f1, f2))
            m0, m1, m2 = rotate(T[k], (m0, m1, m2))
        for j in range(n):
            tau[k, j] = Jk[0, j] * f0 + Jk[1, j] * f1 + Jk[2, j] * f2 + Jk[3, j] * m0 + Jk[4, j] * m1 + Jk[5, j] * m2


# The per-joint quantities of each finalised sample that the peaks and the events watch (joint_watch_into).
WATCHED = ("above_lower", "below_upper", "limit_distance", "speed", "acceleration", "effort", "torque",
           "velocity_jump", "acceleration_jump", "acceleration_jump_step")


@kernel
def joint_watch_into(q, qd, qdd, effort, tau, jump_v, jump_a, dt, lower, upper, out):
    """The quantities of WATCHED, out[k] (N, n), from samples i and joints j of q, q̇, q̈, the efforts, τ = J^T F,
    the jumps off the line of q̇ and of q̈ (module docstring) and dt (N,) = (t_(i+1) - t_(i-1)) / 2:
    q - lower and upper - q (the distances to the position limits, q finite), their minimum, |q̇|, |q̈|,
    |effort|, |τ|, |q̇ jump|, |q̈ jump| and |q̈ jump| dt (the change of velocity it makes within a sample)."""
    for i in range(q.shape[0]):
        for j in range(q.shape[1]):
            d_low, d_up = q[i, j] - lower[j], upper[j] - q[i, j]
            jump = abs(jump_a[i, j])
            out[0, i, j], out[1, i, j] = d_low, d_up
            out[2, i, j] = d_low if d_low < d_up else d_up
            out[3, i, j], out[4, i, j] = abs(qd[i, j]), abs(qdd[i, j])
            out[5, i, j], out[6, i, j] = abs(effort[i, j]), abs(tau[i, j])
            out[7, i, j], out[8, i, j], out[9, i, j] = abs(jump_v[i, j]), jump, jump * dt[i]


def hold_previous(t, t_src, values):
    """Sample and hold: at each time t (N,) the latest row of ``values`` (M, k) with t_src <= t (t_src sorted);
    NaN before the first."""
    i = np.searchsorted(t_src, t, side="right") - 1
    out = np.full((t.size, values.shape[1]), np.nan)
    out[i >= 0] = values[i[i >= 0]]
    return out


@dataclass(frozen=True, eq=False)
class JointEvent:
    """A Run (recording_streams) of one joint: ``kind`` position_lower | position_upper | velocity |
    velocity_spike | acceleration_spike; ``extreme`` the closest distance, peak |q̇| or largest jump."""

    joint: str
    kind: str
    t_start: float
    t_end: float
    extreme: float
    t_extreme: float


@dataclass(frozen=True, eq=False)
class RecordingSummary:
    """What ``RecordingAnalyzer.finish`` returns: ``values`` (the JSON-ready scalars and per-joint dicts,
    keys in ``to_dict``), the events, and decimated ``series`` for plots (recording_streams.Series)."""

    values: dict
    near_singular: list
    joint_events: list
    gaps: object
    series: object

    def to_dict(self):
        """One JSON-ready dict: ``values`` plus the event lists."""
        out = dict(self.values)
        out["near_singular_intervals"] = [[r.t_start, r.t_end] for r in self.near_singular]
        out["near_singular_events"] = [
            {
                "t_start": r.t_start,
                "t_end": r.t_end,
                "sigma_min": r.extreme,
                "t_sigma_min": r.t_extreme,
                "class": r.label,
            }
            for r in self.near_singular
        ]
        for kinds, key in (
            (("position_lower", "position_upper", "velocity"), "limit_approaches"),
            (("velocity_spike",), "velocity_spikes"),
            (("acceleration_spike",), "acceleration_spikes"),
        ):
            out[key] = [asdict(e) for e in self.joint_events if e.kind in kinds]
        out["timestamp_gaps"] = [list(g) for g in self.gaps.intervals]
        out["timestamp_gaps_truncated"] = self.gaps.truncated
        out["median_sample_interval"] = self.gaps.median_dt
        return out


class RecordingAnalyzer:
    """Accumulates a recording chunk by chunk: ``add(...)`` any number of times, then ``finish()``.

    wrench_frame: the axes of the wrenches fed to ``add``, 'base' or 'tool' (always at the tool origin).
    keep_events: events stored per kind (all are counted); plot_points: the most plot buckets kept.
    on_metrics: called with the ``manipulability.Metrics`` of each batch of samples as it is finalised (every
    sample exactly once, in time order), e.g. to histogram σmin without a second evaluation.
    """

    def __init__(
        self,
        robot,
        sigma_threshold=SIGMA_THRESHOLD,
        limit_margin=LIMIT_MARGIN,
        spike_fraction=SPIKE_FRACTION,
        gap_factor=GAP_FACTOR,
        wrench_frame="base",
        keep_events=1000,
        plot_points=2000,
        on_metrics=None,
    ):
        if wrench_frame not in ("base", "tool"):
            raise VelkinError(f"wrench_frame: {wrench_frame!r} is not one of ['base', 'tool']")
        self.robot = robot
        self.sigma_threshold = positive(sigma_threshold, "sigma_threshold", allow_zero=True)
        self.limit_margin = positive(limit_margin, "limit_margin", allow_zero=True)
        if self.limit_margin >= 1.0:
            raise VelkinError(f"limit_margin: expected a fraction in [0, 1), got {self.limit_margin!r}")
        self.spike_fraction = positive(spike_fraction, "spike_fraction")
        self.wrench_frame = wrench_frame
        self._on_metrics = on_metrics
        self._analyzer = SingularityAnalyzer(robot, sigma_threshold=self.sigma_threshold)
        n, names = robot.n, robot.joint_names
        span = robot.upper - robot.lower
        self._band = self.limit_margin * np.where(np.isfinite(span), span, 0.0)  # no band beside a missing limit
        self._vscale = np.where(np.isfinite(robot.velocity_limits), robot.velocity_limits, 1.0)
        self._pending = None
        self._watched = np.empty(0)  # joint_watch_into's output, kept for the next chunks (_finalise)
        self._ctx = 0
        self._count = 0
        self._t_first = self._t_last = float("nan")
        self._dropped = {"non_increasing_stamp": 0, "non_finite_position": 0}
        self._measured = 0
        self._singular = Runs("min", keep_events)
        self._joint_runs = [
            (names[j], kind, Runs(mode, keep_events))
            for kind, mode in (
                ("position_lower", "min"),
                ("position_upper", "min"),
                ("velocity", "max"),
                ("velocity_spike", "max"),
                ("acceleration_spike", "max"),
            )
            for j in range(n)
        ]
        self._gaps = GapFinder(positive(gap_factor, "gap_factor"), keep_events)
        self._peaks = {
            key: Peak(k, mode)
            for key, k, mode in (
                ("manipulability", 1, "min"),
                ("sigma_min", 1, "min"),
                ("condition_number", 1, "max"),
                ("position_min", n, "min"),
                ("position_max", n, "max"),
                ("limit_distance", n, "min"),
                ("velocity", n, "max"),
                ("acceleration", n, "max"),
                ("effort", n, "max"),
                ("wrench_torque", n, "max"),
                ("tool_speed", 1, "max"),
                ("tool_angular_speed", 1, "max"),
                ("tool_min", 3, "min"),
                ("tool_max", 3, "max"),
            )
        }
        self._class_samples = dict.fromkeys(self._analyzer.structure.classes, 0)
        self._wrench_samples = 0
        self._effort_samples = 0
        self._path_length = 0.0
        self._last_p = None
        self._envelope = Envelope(
            ("manipulability", "sigma_min")
            + tuple(f"q/{j}" for j in names)
            + tuple(f"qdot/{j}" for j in names)
            + ("x", "y", "z"),
            plot_points // 2,
        )

    def add(self, t, q, qdot=None, effort=None, wrench=None):
        """Feed samples: t (N,) s, q (N, n); optional qdot, effort (N, n) and wrench (N, 6), NaN where a sample
        lacks them."""
        n = self.robot.n
        t = np.asarray(t, dtype=float).reshape(-1)
        N = t.size
        q = np.ascontiguousarray(q, dtype=float)  # the kernels take C-ordered rows (and are compiled for them)
        if q.shape != (N, n):
            raise VelkinError(f"q: expected shape ({N}, {n}) for joints {list(self.robot.joint_names)}, got {q.shape}")
        cols = {"t": t, "q": q}
        for name, x, width in (("qdot", qdot, n), ("effort", effort, n), ("wrench", wrench, 6)):
            x = np.full((N, width), np.nan) if x is None else np.ascontiguousarray(x, dtype=float)
            if x.shape != (N, width):
                raise VelkinError(f"{name}: expected shape ({N}, {width}), got {x.shape}")
            cols[name] = x
        finite = np.isfinite(q).all(axis=1) & np.isfinite(t)
        self._dropped["non_finite_position"] += int(N - finite.sum())
        last = self._pending["t"][-1] if self._pending is not None and self._pending["t"].size else -np.inf
        before = np.maximum.accumulate(np.concatenate([[last], np.where(finite, t, -np.inf)]))[:-1]
        advancing = t > before
        self._dropped["non_increasing_stamp"] += int((finite & ~advancing).sum())
        keep = finite & advancing
        if not keep.all():
            cols = {k: v[keep] for k, v in cols.items()}
        W = cols if self._pending is None else {k: np.concatenate([self._pending[k], cols[k]]) for k in cols}
        end = W["t"].size - _LAG
        end -= (self._count + end - self._ctx) % JACOBI_BLOCK  # whole blocks (module docstring)
        if end > self._ctx:
            self._finalise(W, self._ctx, end)
            start = max(0, end - _LAG)
            self._pending = {k: v[start:] for k, v in W.items()}
            self._ctx = end - start
        else:
            self._pending = W

    def finish(self):
        """Finalise the held-back samples and return the RecordingSummary."""
        if self._pending is not None and self._pending["t"].size > self._ctx:
            self._finalise(self._pending, self._ctx, self._pending["t"].size)
        self._pending = None
        return self._summary()

    def _finalise(self, W, a, b):
        """Accumulate samples a..b-1 of the window W (its samples before a are context, already counted)."""
        robot, tW = self.robot, W["t"]
        measured = np.isfinite(W["qdot"])
        qd_all = np.where(measured, W["qdot"], _gradient(tW, W["q"]))
        qdd_all = _gradient(tW, qd_all)
        jump_v, _ = _off_line(tW, qd_all)
        jump_a, dt_c = _off_line(tW, qdd_all)
        s = slice(a, b)
        t, q, qd, qdd = tW[s], W["q"][s], qd_all[s], qdd_all[s]
        self._measured += int(measured[s].all(axis=1).sum())
        batch, J, T = self._analyzer.metrics_and_jacobians(q, task_only=True)
        p = np.ascontiguousarray(T[:, :, 3])
        m = batch.metrics
        if self._on_metrics is not None:
            self._on_metrics(m)
        near = m.sigma_min < self.sigma_threshold
        labels = batch.labels() if near.any() else None
        self._singular.add(t, near, m.sigma_min, labels)
        for c, mask in batch.classes.items():
            self._class_samples[c] += int(mask.sum())
        F = np.ascontiguousarray(W["wrench"][s])
        self._wrench_samples += int(np.isfinite(F).all(axis=1).sum())
        speed, angular_speed, tau = np.empty(len(t)), np.empty(len(t)), np.empty_like(q)
        tool_motion_into(J, T, np.ascontiguousarray(qd), F, self.wrench_frame == "tool", speed, angular_speed, tau)
        effort = W["effort"][s]
        self._effort_samples += int(np.isfinite(effort).all(axis=1).sum())
        size = len(WATCHED) * len(t) * robot.n
        if self._watched.size < size:  # else reused: fresh memory for every chunk costs a page fault per 4 KiB
            self._watched = np.empty(size)
        watched = self._watched[:size].reshape(len(WATCHED), len(t), robot.n)
        joint_watch_into(q, qd, qdd, effort, tau, jump_v[s], jump_a[s], dt_c[s], robot.lower, robot.upper, watched)
        w = dict(zip(WATCHED, watched))
        pk = self._peaks
        for key, V in (
            ("manipulability", m.manipulability[:, None]),
            ("sigma_min", m.sigma_min[:, None]),
            ("condition_number", m.condition_number[:, None]),
            ("position_min", q),
            ("position_max", q),
            ("limit_distance", w["limit_distance"]),
            ("velocity", w["speed"]),
            ("acceleration", w["acceleration"]),
            ("effort", w["effort"]),
            ("wrench_torque", w["torque"]),
            ("tool_speed", speed[:, None]),
            ("tool_angular_speed", angular_speed[:, None]),
            ("tool_min", p),
            ("tool_max", p),
        ):
            pk[key].add(t, V)
        spike = self.spike_fraction * self._vscale
        with np.errstate(invalid="ignore"):
            masks = {
                "position_lower": (w["above_lower"] < self._band, w["above_lower"]),
                "position_upper": (w["below_upper"] < self._band, w["below_upper"]),
                "velocity": (w["speed"] > (1.0 - self.limit_margin) * robot.velocity_limits, w["speed"]),
                "velocity_spike": (w["velocity_jump"] > spike, w["velocity_jump"]),
                "acceleration_spike": (w["acceleration_jump_step"] > spike, w["acceleration_jump"]),
            }
        for j, (_, kind, runs) in enumerate(self._joint_runs):
            mask, value = masks[kind]
            k = j % robot.n
            runs.add(t, mask[:, k], value[:, k])
        lo = max(a, 1)
        self._gaps.add(tW[lo - 1 : b - 1], np.diff(tW[lo - 1 : b]))
        path = p if self._last_p is None else np.concatenate([self._last_p[None], p])
        self._path_length += float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        self._last_p = p[-1]
        self._envelope.add(t, np.concatenate([m.manipulability[:, None], m.sigma_min[:, None], q, qd, p], axis=1))
        if self._count == 0:
            self._t_first = float(t[0])
        self._t_last = float(t[-1])
        self._count += t.size

    def _summary(self):
        robot, names, pk = self.robot, self.robot.joint_names, self._peaks
        if self._count == 0:
            raise VelkinError("recording: no sample with finite positions and advancing time stamps to analyse")

        def per_joint(key, only_if=True):
            return dict(zip(names, pk[key].value.tolist())) if only_if else {}

        def scalar(key):
            return float(pk[key].value[0]), float(pk[key].t[0])

        w, t_w = scalar("manipulability")
        smin, t_smin = scalar("sigma_min")
        cond, t_cond = scalar("condition_number")
        speed, t_speed = scalar("tool_speed")
        near = self._singular.finish()
        events = [
            JointEvent(j, kind, r.t_start, r.t_end, r.extreme, r.t_extreme)
            for j, kind, runs in self._joint_runs
            for r in runs.finish()
        ]
        events.sort(key=lambda e: (e.t_start, e.joint))
        values = {
            "robot": robot.name,
            "joint_names": list(names),
            "samples": self._count,
            "dropped_samples": dict(self._dropped),
            "duration": self._t_last - self._t_first,
            "velocity_source": {"messages": self._measured, "differentiated": self._count - self._measured},
            "sigma_threshold": self.sigma_threshold,
            "manipulability_min": w,
            "t_manipulability_min": t_w,
            "sigma_min_min": smin,
            "t_sigma_min_min": t_smin,
            "condition_number_max": cond,
            "t_condition_number_max": t_cond,
            "near_singular_interval_count": self._singular.count,
            "singular_class_samples": dict(self._class_samples),
            "joint_position_min": per_joint("position_min"),
            "joint_position_max": per_joint("position_max"),
            "joint_limit_distance_min": per_joint("limit_distance"),
            "joint_velocity_max": per_joint("velocity"),
            "t_joint_velocity_max": dict(zip(names, pk["velocity"].t.tolist())),
            "joint_acceleration_max": per_joint("acceleration"),
            "effort_samples": self._effort_samples,
            "joint_effort_max": per_joint("effort", self._effort_samples > 0),
            "wrench_samples": self._wrench_samples,
            "wrench_torque_max": per_joint("wrench_torque", self._wrench_samples > 0),
            "tool_path_length": self._path_length,
            "tool_speed_max": speed,
            "t_tool_speed_max": t_speed,
            "tool_angular_speed_max": scalar("tool_angular_speed")[0],
            "tool_position_min": pk["tool_min"].value.tolist(),
            "tool_position_max": pk["tool_max"].value.tolist(),
            "event_counts": {
                kind: sum(runs.count for _, k, runs in self._joint_runs if k == kind)
                for kind in dict.fromkeys(k for _, k, _ in self._joint_runs)
            },
        }
        return RecordingSummary(values, near, events, self._gaps.finish(), self._envelope.series())
