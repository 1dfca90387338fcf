"""The written report of `velkin analyze --out DIR`: report.md and three PNG plots.

- ``singularity.png``: manipulability and σmin over time, near-singular intervals and timestamp gaps shaded;
- ``joints.png``: each joint's position and velocity against its limits, limit approaches shaded;
- ``tool_path.png``: the tool origin seen from above (x-y) and from the side (x-z), near-singular samples marked.

Plots draw the decimated series of the analysis (velkin_core.recording_streams.Series): each bucket's
min-max band and its first sample, so a dip or a peak of any length stays visible. Matplotlib is
used through Figure objects with its Agg renderer: no display is needed.
"""

import math
import os

import numpy as np
from matplotlib.figure import Figure

PLOTS = ("singularity.png", "joints.png", "tool_path.png")
_ROWS = 50  # table rows per event kind in report.md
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


def _g(x, spec=".4g"):
    return "–" if x is None or not math.isfinite(x) else format(x, spec)


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def _more(shown, total):
    """A note under a table that shows only the first ``shown`` of ``total`` rows."""
    return ["", f"(first {shown} of {total})"] if total > shown else []


def markdown(summary, robot, info):
    """The text of report.md."""
    d = summary.to_dict()
    src = d["velocity_source"]
    out = [
        f"# velkin analysis of `{info['bag']}`",
        "",
        f"Robot `{robot.name}` ({robot.n} joints, `{robot.base}` → `{robot.tip}`), topic `{info['joint_topic']}`: "
        f"**{d['samples']} samples over {d['duration']:.3f} s**; times in seconds from the first JointState's {info['time_base']}. "
        f"Velocities: {src['messages']} samples from the messages, {src['differentiated']} differentiated.",
        "",
        "## Singularities",
        "",
    ]
    out += _table(
        ["measure", "value", "at t (s)"],
        [
            ["manipulability min", _g(d["manipulability_min"]), _g(d["t_manipulability_min"], ".3f")],
            ["σmin min", _g(d["sigma_min_min"]), _g(d["t_sigma_min_min"], ".3f")],
            ["condition number max", _g(d["condition_number_max"]), _g(d["t_condition_number_max"], ".3f")],
        ],
    )
    out += [
        "",
        f"Near-singular intervals (σmin < {d['sigma_threshold']:g}): **{d['near_singular_interval_count']}**.",
        "",
    ]
    rows = [
        [
            _g(e["t_start"], ".3f"),
            _g(e["t_end"], ".3f"),
            _g(e["sigma_min"]),
            _g(e["t_sigma_min"], ".3f"),
            e["class"] or "–",
        ]
        for e in d["near_singular_events"][:_ROWS]
    ]
    if rows:
        out += (
            _table(["t start (s)", "t end (s)", "σmin", "at t (s)", "class"], rows)
            + _more(len(rows), d["near_singular_interval_count"])
            + [""]
        )
    out += ["![manipulability and σmin over time](singularity.png)", "", "## Joints", ""]
    out += _table(
        [
            "joint",
            "q min",
            "q max",
            "lower",
            "upper",
            "closest to a limit",
            "\\|q̇\\| max",
            "velocity limit",
            "\\|q̈\\| max",
        ],
        [
            [
                f"`{j}`",
                _g(d["joint_position_min"][j]),
                _g(d["joint_position_max"][j]),
                _g(robot.lower[k]),
                _g(robot.upper[k]),
                _g(d["joint_limit_distance_min"][j]),
                _g(d["joint_velocity_max"][j]),
                _g(robot.velocity_limits[k]),
                _g(d["joint_acceleration_max"][j]),
            ]
            for k, j in enumerate(d["joint_names"])
        ],
    )
    out += [
        "",
        "Units: rad, rad/s, rad/s² (m, m/s, m/s² for prismatic joints).",
        "",
        "![joint positions and velocities against their limits](joints.png)",
        "",
    ]
    counts = d["event_counts"]
    for key, title, total in (
        (
            "limit_approaches",
            "Limit approaches",
            counts["position_lower"] + counts["position_upper"] + counts["velocity"],
        ),
        ("velocity_spikes", "Velocity spikes", counts["velocity_spike"]),
        ("acceleration_spikes", "Acceleration spikes", counts["acceleration_spike"]),
    ):
        out += [f"### {title}: {total}", ""]
        rows = [
            [
                f"`{e['joint']}`",
                e["kind"],
                _g(e["t_start"], ".3f"),
                _g(e["t_end"], ".3f"),
                _g(e["extreme"]),
                _g(e["t_extreme"], ".3f"),
            ]
            for e in d[key][:_ROWS]
        ]
        if rows:
            out += (
                _table(["joint", "kind", "t start (s)", "t end (s)", "closest / peak", "at t (s)"], rows)
                + _more(len(rows), total)
                + [""]
            )
    gaps = d["timestamp_gaps"]
    out += [
        "## Timestamps",
        "",
        f"Median sample interval {_g(d['median_sample_interval'])} s; gaps longer than {_g(summary.gaps.threshold)} s: **{len(gaps)}**"
        + (" (list truncated)" if d["timestamp_gaps_truncated"] else "")
        + ".",
        "",
    ]
    if gaps:
        out += _table(
            ["after t (s)", "before t (s)", "length (s)"],
            [[_g(a, ".3f"), _g(b, ".3f"), _g(b - a)] for a, b in gaps[:_ROWS]],
        ) + [""]
    dropped = d["dropped_samples"]
    if sum(dropped.values()):
        out += [
            f"Dropped samples: {dropped['non_increasing_stamp']} whose stamp did not advance, {dropped['non_finite_position']} with non-finite positions.",
            "",
        ]
    lo, hi = d["tool_position_min"], d["tool_position_max"]
    out += [
        "## Tool",
        "",
        f"Path length {_g(d['tool_path_length'])} m; speed max {_g(d['tool_speed_max'])} m/s at t = {_g(d['t_tool_speed_max'], '.3f')} s; "
        f"angular speed max {_g(d['tool_angular_speed_max'])} rad/s; bounding box x [{_g(lo[0])}, {_g(hi[0])}], "
        f"y [{_g(lo[1])}, {_g(hi[1])}], z [{_g(lo[2])}, {_g(hi[2])}] m (base frame).",
        "",
        "![tool path](tool_path.png)",
        "",
    ]
    if d["joint_effort_max"] or d["wrench_torque_max"]:
        out += ["## Efforts and torques", ""]
        rows = [
            [f"`{j}`", _g(d["joint_effort_max"].get(j)), _g(d["wrench_torque_max"].get(j)), _g(robot.effort_limits[k])]
            for k, j in enumerate(d["joint_names"])
        ]
        out += _table(
            [
                "joint",
                "\\|effort\\| max (messages)",
                f"\\|Jᵀ F\\| max ({info['wrench_topic'] or 'no wrench'})",
                "effort limit",
            ],
            rows,
        ) + [""]
    lost = info["recovered"] + info["skipped"] + info["notes"]
    if lost or info["skipped_messages"]:
        out += ["## What could not be read", ""]
        out += [f"- recovered: {r}" for r in info["recovered"]]
        if info["lost_bytes"]:
            out += [f"- {info['lost_bytes']} bytes at the end of the recording could not be read"]
        if info["skipped_messages"]:
            out += [f"- {info['skipped_messages']} messages skipped"]
        out += [f"- skipped: {s}" for s in info["skipped"]] + [f"- note: {n}" for n in info["notes"]] + [""]
    return "\n".join(out)


def write_report(out_dir, summary, robot, info):
    """Write report.md and the plots into out_dir (created if needed); returns the paths written."""
    os.makedirs(out_dir, exist_ok=True)
    paths = [os.path.join(out_dir, name) for name in ("report.md",) + PLOTS]
    with open(paths[0], "w", encoding="utf-8") as f:
        f.write(markdown(summary, robot, info))
    plot_singularity(paths[1], summary)
    plot_joints(paths[2], summary, robot)
    plot_tool_path(paths[3], summary)
    return paths
