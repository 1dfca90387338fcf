"""The fleet plots of `velkin analyze BAG BAG ... --out DIR` (Matplotlib Figure objects, Agg renderer):

- ``sigma_min_per_bag.png``: each bag's smallest σmin, worst first, the near-singular threshold dashed;
- ``sigma_min_distribution.png``: the histogram of σmin over every sample of the fleet, in the fixed
  bins the workers count in (fleet_rows.SIGMA_BINS, logarithmic);
- ``near_singular_time.png``: time spent near-singular per bag (the summed near-singular intervals).
"""

import os

import numpy as np
from matplotlib.figure import Figure

PLOTS = ("sigma_min_per_bag.png", "sigma_min_distribution.png", "near_singular_time.png")
_EVENT = "#d62728"


def _short_names(paths):
    """Bag paths relative to their common directory (the whole path for a single bag)."""
    if len(paths) < 2:
        return list(paths)
    root = os.path.commonpath([os.path.abspath(p) for p in paths])
    return [os.path.relpath(os.path.abspath(p), root) for p in paths]


def _bars(path, labels, values, xlabel, title, threshold=None, log=False):
    fig = Figure(figsize=(9, min(max(2.5, 0.28 * len(labels) + 1.2), 40)), layout="constrained")
    ax = fig.subplots()
    y = np.arange(len(labels))
    ax.barh(y, values, color="#1f77b4")
    ax.set_yticks(y, labels, fontsize=7 if len(labels) > 30 else 9)
    ax.invert_yaxis()  # the worst at the top
    if log:
        ax.set_xscale("log")
    if threshold is not None:
        ax.axvline(threshold, color=_EVENT, linestyle="--", linewidth=1, label=f"threshold {threshold:g}")
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel(xlabel)
    ax.grid(alpha=0.3, axis="x")
    fig.suptitle(title)
    fig.savefig(path, dpi=100)


def write_plots(out_dir, result, entries):
    """The three PNGs into out_dir; ``entries`` the analysed and failed bags worst first. Returns their paths."""
    ok = [e for e in entries if "error" not in e]
    labels = _short_names([e["path"] for e in ok])
    paths = [os.path.join(out_dir, name) for name in PLOTS]
    threshold = result["sigma_threshold"]
    sigma = [max(e["sigma_min_min"], 1e-12) if e["sigma_min_min"] is not None else np.nan for e in ok]
    _bars(paths[0], labels, sigma, "σmin minimum", "smallest σmin per bag (worst first)", threshold, log=True)

    hist = result["sigma_min_histogram"]
    edges, counts = np.asarray(hist["edges"]), np.asarray(hist["counts"])
    fig = Figure(figsize=(9, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.bar(edges[:-1], counts, width=np.diff(edges), align="edge", color="#2ca02c", edgecolor="white", linewidth=0.3)
    ax.set_xscale("log")
    if counts.any():
        ax.set_yscale("log")
    ax.axvline(threshold, color=_EVENT, linestyle="--", linewidth=1, label=f"threshold {threshold:g}")
    ax.set_xlabel(f"σmin (end bins hold values beyond {edges[0]:g} and {edges[-1]:g})")
    ax.set_ylabel("samples")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f"σmin over all {int(counts.sum())} samples of {len(ok)} bags")
    fig.savefig(paths[1], dpi=100)

    _bars(
        paths[2],
        labels,
        [e["near_singular_time"] for e in ok],
        f"time near-singular (s), σmin < {threshold:g}",
        "time near-singular per bag (bags in the order of σmin)",
    )
    return paths
