"""Bounded-memory accumulators over a stream of samples fed in chunks (used by ``recording``).

Each gives the same result whatever the chunking, because its state depends only on the samples
seen so far in order:

- ``Runs``: maximal runs of consecutive samples where a condition holds, as events
  [t_start, t_end] with the extreme value inside each run and its time.
- ``Envelope``: a decimated copy of several series for plots: the samples grouped into at most
  2 ``capacity`` buckets of 2^k consecutive samples (k grows with the count), each bucket keeping
  the first value and the min/max, so dips and peaks survive decimation.
- ``Peak``: the running min or max of several columns and when it first occurred.
- ``GapFinder``: sample intervals dt far above the typical one, gap if dt > factor x median(dt),
  the median from a histogram of log10(dt) in bins of 1/1000 decade (0.23 % wide), the candidates the
  ``keep`` longest intervals.
"""

from dataclasses import dataclass

import numpy as np

from .jit import kernel


@dataclass(frozen=True)
class Run:
    """Samples t_start..t_end (s) where a condition held; ``extreme`` (the min or max of the watched value
    over the run) at ``t_extreme``; ``label`` the caller's tag at that sample."""

    t_start: float
    t_end: float
    extreme: float
    t_extreme: float
    label: str = ""


class Runs:
    """Runs of a condition over a stream; ``mode`` 'min' or 'max' says which extreme to keep.

    At most ``keep`` runs are stored (the first ones in time); ``count`` counts them all.
    """

    def __init__(self, mode="min", keep=1000):
        self._sign = 1.0 if mode == "min" else -1.0
        self.keep = keep
        self.runs = []
        self.count = 0
        self._open = None  # [t_start, t_end, extreme, t_extreme, label] of a run that may go on

    def add(self, t, mask, value, labels=None):
        """Feed samples t (N,) with the condition mask (N,) bool, the watched value (N,) and optional labels (N,)."""
        N = t.size
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            if N:
                self._close()
            return
        new = np.diff(idx, prepend=-2) > 1
        seg_start, seg_id = np.flatnonzero(new), np.cumsum(new) - 1
        order = np.lexsort((np.arange(idx.size), self._sign * value[idx], seg_id))
        best = idx[order[seg_start]]
        first, last = idx[seg_start], idx[np.r_[seg_start[1:], idx.size] - 1]
        nseg = seg_start.size

        def run(k):
            return [
                float(t[first[k]]),
                float(t[last[k]]),
                float(value[best[k]]),
                float(t[best[k]]),
                "" if labels is None else str(labels[best[k]]),
            ]

        k0 = 0
        if self._open is not None:
            if first[0] == 0:  # the open run goes on
                head = run(0)
                if self._sign * head[2] < self._sign * self._open[2]:
                    self._open[2:] = head[2:]
                self._open[1] = head[1]
                k0 = 1
                if nseg > 1 or last[0] < N - 1:
                    self._close()
            else:
                self._close()
        tail_open = last[-1] == N - 1 and nseg - 1 >= k0
        k1 = nseg - 1 if tail_open else nseg
        for k in range(k0, min(k1, k0 + max(self.keep - len(self.runs), 0))):
            self.runs.append(Run(*run(k)))
        self.count += k1 - k0
        if tail_open:
            self._open = run(nseg - 1)

    def _close(self):
        if self._open is not None:
            if len(self.runs) < self.keep:
                self.runs.append(Run(*self._open))
            self.count += 1
            self._open = None

    def finish(self):
        """Close a run still open at the end of the stream; returns the stored runs."""
        self._close()
        return self.runs


@dataclass(frozen=True, eq=False)
class Series:
    """Decimated series for plots: bucket times t_first/t_last (B,), and first/low/high values (B, k) of ``columns``."""

    columns: tuple
    t_first: np.ndarray
    t_last: np.ndarray
    first: np.ndarray
    low: np.ndarray
    high: np.ndarray

    def column(self, name):
        """(first, low, high) of one column, each (B,)."""
        k = self.columns.index(name)
        return self.first[:, k], self.low[:, k], self.high[:, k]


class Envelope:
    """Buckets of 2^k consecutive samples, at most 2 ``capacity`` of them (module docstring)."""

    def __init__(self, columns, capacity=2000):
        self.columns = tuple(columns)
        self.capacity = capacity
        self.size = 1
        self.count = 0
        k = len(self.columns)
        self._t = np.empty((0, 2))
        self._v = np.empty((0, 3, k))  # first, low, high

    def add(self, t, V):
        """Feed times t (N,) and values V (N, k) in the column order."""
        if t.size == 0:
            return
        while -(-(self.count + t.size) // self.size) > 2 * self.capacity:
            self._halve()
        b = (self.count + np.arange(t.size)) // self.size
        starts = np.flatnonzero(np.diff(b, prepend=-1))
        ends = np.r_[starts[1:], t.size] - 1
        tt = np.stack([t[starts], t[ends]], axis=1)
        vv = np.stack([V[starts], np.minimum.reduceat(V, starts), np.maximum.reduceat(V, starts)], axis=1)
        if self.count % self.size:  # the first new bucket continues the last stored one
            self._t[-1, 1] = tt[0, 1]
            self._v[-1, 1] = np.minimum(self._v[-1, 1], vv[0, 1])
            self._v[-1, 2] = np.maximum(self._v[-1, 2], vv[0, 2])
            tt, vv = tt[1:], vv[1:]
        self._t = np.concatenate([self._t, tt])
        self._v = np.concatenate([self._v, vv])
        self.count += t.size

    def _halve(self):
        """Merge buckets pairwise (2j, 2j + 1) -> j and double the bucket size."""
        m = len(self._t)
        if m == 0:
            self.size *= 2
            return
        lead, tail = np.arange(0, m, 2), np.minimum(np.arange(1, m + 1, 2), m - 1)
        self._t = np.stack([self._t[lead, 0], self._t[tail, 1]], axis=1)
        v = self._v
        self._v = np.stack([v[lead, 0], np.minimum(v[lead, 1], v[tail, 1]), np.maximum(v[lead, 2], v[tail, 2])], axis=1)
        self.size *= 2

    def series(self):
        return Series(self.columns, self._t[:, 0], self._t[:, 1], self._v[:, 0], self._v[:, 1], self._v[:, 2])


@dataclass(frozen=True)
class Gaps:
    """Sample intervals longer than ``threshold`` = factor x ``median_dt`` (s): (t_before, t_after) pairs in time
    order, at most the ``keep`` longest; ``truncated`` when there may be more than were kept."""

    median_dt: float
    threshold: float
    intervals: list
    truncated: bool


class GapFinder:
    """Timestamp gaps over a stream of intervals dt > 0 (module docstring)."""

    _LOG_MIN, _LOG_MAX, _PER_DECADE = -9, 6, 1000  # dt from 1 ns to 1e6 s (clipped beyond)

    def __init__(self, factor=3.0, keep=1000):
        self.factor = factor
        self.keep = keep
        self._bins = (self._LOG_MAX - self._LOG_MIN) * self._PER_DECADE
        self._hist = np.zeros(self._bins, dtype=np.int64)
        self._dt = np.empty(0)
        self._t0 = np.empty(0)

    def add(self, t_before, dt):
        """Feed intervals dt (M,) that start at the sample times t_before (M,)."""
        if dt.size == 0:
            return
        k = np.floor((np.log10(dt) - self._LOG_MIN) * self._PER_DECADE)
        self._hist += np.bincount(np.clip(k, 0, self._bins - 1).astype(np.intp), minlength=self._bins)
        dts, t0s = np.concatenate([self._dt, dt]), np.concatenate([self._t0, t_before])
        top = np.lexsort((t0s, -dts))[: self.keep]
        self._dt, self._t0 = dts[top], t0s[top]

    def finish(self):
        total = int(self._hist.sum())
        if total == 0:
            return Gaps(float("nan"), float("nan"), [], False)
        k = int(np.searchsorted(np.cumsum(self._hist), (total + 1) / 2))
        median = float(10.0 ** (self._LOG_MIN + (k + 0.5) / self._PER_DECADE))  # the bin's geometric centre
        threshold = self.factor * median
        big = self._dt > threshold
        order = np.argsort(self._t0[big], kind="stable")
        intervals = [(float(a), float(a + d)) for a, d in zip(self._t0[big][order], self._dt[big][order])]
        return Gaps(median, threshold, intervals, bool(big.all() and total > self.keep))


@kernel
def running_extreme(t, V, sign, value, when):
    """Peak's update: for each column c of V (N, k), the first row i where sign V[i, c] is smallest, NaN ignored;
    it replaces value[c], when[c] (the time t[i]) unless sign value[c] <= sign V[i, c] already."""
    for c in range(V.shape[1]):
        best, row = np.inf, -1
        for i in range(V.shape[0]):
            x = sign * V[i, c]
            if x < best or (row < 0 and x == best):  # NaN never compares true
                best, row = x, i
        if row >= 0 and not sign * value[c] <= best:
            value[c], when[c] = V[row, c], t[row]


class Peak:
    """Running extreme (``mode`` 'min' or 'max') of k columns and the time of its first occurrence; NaN is ignored."""

    def __init__(self, k, mode="max"):
        self._sign = -1.0 if mode == "max" else 1.0
        self.value = np.full(k, np.nan)
        self.t = np.full(k, np.nan)

    def add(self, t, V):
        """Feed times t (N,) and values V (N, k)."""
        running_extreme(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(V, dtype=float), self._sign, self.value, self.t)
