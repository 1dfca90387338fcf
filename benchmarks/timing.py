"""Timing shared by the benchmarks that compare velkin with a baseline in the same run."""

import time

import numpy as np


def per_call(*fns, seconds, rounds=3):
    """Mean time per call (s) of each function: medians over ``rounds`` rounds that alternate between them, so that
    each ratio compares timings taken under the same machine load."""
    counts = []
    for fn in fns:
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds / (10 * len(fns)):
            fn()
            n += 1
        counts.append(n)
    times = [[] for _ in fns]
    for _ in range(rounds):
        for fn, n, out in zip(fns, counts, times):
            t0 = time.perf_counter()
            for _ in range(n):
                fn()
            out.append((time.perf_counter() - t0) / n)
    return [float(np.median(t)) for t in times]
