"""The plots of one bag's report (`velkin analyze BAG --out DIR`; report.write_report):

- ``singularity.png``: manipulability and σmin over time, near-singular intervals and timestamp gaps shaded;
- ``joints.png``: each joint's position and velocity against its limits, limit approaches shaded;
- ``tool_path.png``: the tool origin seen from above (x-y) and from the side (x-z), near-singular samples marked.

Plots draw the decimated series of the analysis (velkin_core.recording_streams.Series): each bucket's
min-max band and its first sample, so a dip or a peak of any length stays visible. Matplotlib is
used through Figure objects with its Agg renderer: no display is needed.
"""

import math

import numpy as np
from matplotlib.figure import Figure

PLOTS = ("singularity.png", "joints.png", "tool_path.png")
_EVENT = "#d62728"
_GAP = "#7f7f7f"


def _band(ax, series, column, color, label):
    first, low, high = series.column(column)
    t = series.t_first
    ax.fill_between(t, low, high, color=color, alpha=0.3, linewidth=0, step="post")
    ax.plot(t, first, color=color, linewidth=1.0, label=label)


def _shade(ax, spans, color, label):
    for k, (a, b) in enumerate(spans):
        ax.axvspan(a, b if b > a else a + 1e-9, color=color, alpha=0.15, label=label if k == 0 else None)


def plot_singularity(path, summary):
    d, s = summary.values, summary.series
    fig = Figure(figsize=(9, 5.5), layout="constrained")
    ax_w, ax_s = fig.subplots(2, 1, sharex=True)
    _band(ax_w, s, "manipulability", "#1f77b4", "manipulability √det(J Jᵀ)")
    _band(ax_s, s, "sigma_min", "#2ca02c", "σmin")
    ax_s.axhline(
        d["sigma_threshold"], color=_EVENT, linestyle="--", linewidth=1, label=f"threshold {d['sigma_threshold']:g}"
    )
    for ax in (ax_w, ax_s):
        _shade(ax, [(r.t_start, r.t_end) for r in summary.near_singular], _EVENT, "near-singular")
        _shade(ax, summary.gaps.intervals, _GAP, "timestamp gap")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    ax_w.set_ylabel("manipulability")
    ax_s.set_ylabel("σmin")
    ax_s.set_xlabel("t (s)")
    fig.suptitle(f"{d['robot']}: conditioning over time")
    fig.savefig(path, dpi=110)


def plot_joints(path, summary, robot):
    s = summary.series
    n = robot.n
    fig = Figure(figsize=(11, 1.9 * n + 0.8), layout="constrained")
    axes = np.atleast_2d(fig.subplots(n, 2, sharex=True))
    for j, name in enumerate(robot.joint_names):
        ax_q, ax_v = axes[j]
        _band(ax_q, s, f"q/{name}", "#1f77b4", name)
        _band(ax_v, s, f"qdot/{name}", "#ff7f0e", name)
        for ax, limits in (
            (ax_q, (robot.lower[j], robot.upper[j])),
            (ax_v, (-robot.velocity_limits[j], robot.velocity_limits[j])),
        ):
            for x in limits:
                if math.isfinite(x):
                    ax.axhline(x, color=_EVENT, linestyle="--", linewidth=1)
            ax.grid(alpha=0.3)
        spans = {"position": [], "velocity": []}
        for e in summary.joint_events:
            if e.joint == name and e.kind in ("position_lower", "position_upper", "velocity"):
                spans["velocity" if e.kind == "velocity" else "position"].append((e.t_start, e.t_end))
        _shade(ax_q, spans["position"], _EVENT, "limit approach")
        _shade(ax_v, spans["velocity"], _EVENT, "limit approach")
        unit = "rad" if robot.is_revolute[j] else "m"
        ax_q.set_ylabel(f"{name}\n({unit})", fontsize=8)
        ax_v.set_ylabel(f"({unit}/s)", fontsize=8)
    axes[0, 0].set_title("position, limits dashed")
    axes[0, 1].set_title("velocity, limits dashed")
    axes[-1, 0].set_xlabel("t (s)")
    axes[-1, 1].set_xlabel("t (s)")
    fig.savefig(path, dpi=100)


def plot_tool_path(path, summary):
    d, s = summary.values, summary.series
    x, y, z = (s.column(c)[0] for c in "xyz")
    near = s.column("sigma_min")[1] < d["sigma_threshold"]
    fig = Figure(figsize=(10, 4.8), layout="constrained")
    for ax, (u, v, lu, lv) in zip(fig.subplots(1, 2), ((x, y, "x (m)", "y (m)"), (x, z, "x (m)", "z (m)"))):
        points = ax.scatter(u, v, c=s.t_first, s=4, cmap="viridis")
        ax.plot(u, v, color="#999999", linewidth=0.5)
        ax.scatter(u[near], v[near], s=14, facecolors="none", edgecolors=_EVENT, label="near-singular")
        ax.scatter(u[:1], v[:1], marker="o", s=40, color="black", label="start")
        ax.scatter(u[-1:], v[-1:], marker="s", s=40, color="black", label="end")
        ax.set_xlabel(lu)
        ax.set_ylabel(lv)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.colorbar(points, ax=fig.axes, label="t (s)", shrink=0.8)
    fig.suptitle(f"{d['robot']}: tool origin in the base frame (top and side views)")
    fig.savefig(path, dpi=110)
