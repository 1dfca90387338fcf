"""The written report of `velkin analyze BAG --out DIR`: report.md (``markdown``) and the three PNG plots of
plots.py, written together by ``write_report`` (also on the fleet's workers, for each bag of a fleet job)."""

import os

from .formatting import markdown_table, number
from .plots import PLOTS, plot_joints, plot_singularity, plot_tool_path

_ROWS = 50  # table rows per event kind in report.md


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
    out += markdown_table(
        ["measure", "value", "at t (s)"],
        [
            ["manipulability min", number(d["manipulability_min"]), number(d["t_manipulability_min"], ".3f")],
            ["σmin min", number(d["sigma_min_min"]), number(d["t_sigma_min_min"], ".3f")],
            ["condition number max", number(d["condition_number_max"]), number(d["t_condition_number_max"], ".3f")],
        ],
    )
    out += [
        "",
        f"Near-singular intervals (σmin < {d['sigma_threshold']:g}): **{d['near_singular_interval_count']}**.",
        "",
    ]
    rows = [
        [
            number(e["t_start"], ".3f"),
            number(e["t_end"], ".3f"),
            number(e["sigma_min"]),
            number(e["t_sigma_min"], ".3f"),
            e["class"] or "–",
        ]
        for e in d["near_singular_events"][:_ROWS]
    ]
    if rows:
        out += (
            markdown_table(["t start (s)", "t end (s)", "σmin", "at t (s)", "class"], rows)
            + _more(len(rows), d["near_singular_interval_count"])
            + [""]
        )
    out += ["![manipulability and σmin over time](singularity.png)", "", "## Joints", ""]
    out += markdown_table(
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
                number(d["joint_position_min"][j]),
                number(d["joint_position_max"][j]),
                number(robot.lower[k]),
                number(robot.upper[k]),
                number(d["joint_limit_distance_min"][j]),
                number(d["joint_velocity_max"][j]),
                number(robot.velocity_limits[k]),
                number(d["joint_acceleration_max"][j]),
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
                number(e["t_start"], ".3f"),
                number(e["t_end"], ".3f"),
                number(e["extreme"]),
                number(e["t_extreme"], ".3f"),
            ]
            for e in d[key][:_ROWS]
        ]
        if rows:
            out += (
                markdown_table(["joint", "kind", "t start (s)", "t end (s)", "closest / peak", "at t (s)"], rows)
                + _more(len(rows), total)
                + [""]
            )
    gaps = d["timestamp_gaps"]
    out += [
        "## Timestamps",
        "",
        f"Median sample interval {number(d['median_sample_interval'])} s; gaps longer than {number(summary.gaps.threshold)} s: **{len(gaps)}**"
        + (" (list truncated)" if d["timestamp_gaps_truncated"] else "")
        + ".",
        "",
    ]
    if gaps:
        out += markdown_table(
            ["after t (s)", "before t (s)", "length (s)"],
            [[number(a, ".3f"), number(b, ".3f"), number(b - a)] for a, b in gaps[:_ROWS]],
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
        f"Path length {number(d['tool_path_length'])} m; speed max {number(d['tool_speed_max'])} m/s at t = {number(d['t_tool_speed_max'], '.3f')} s; "
        f"angular speed max {number(d['tool_angular_speed_max'])} rad/s; bounding box x [{number(lo[0])}, {number(hi[0])}], "
        f"y [{number(lo[1])}, {number(hi[1])}], z [{number(lo[2])}, {number(hi[2])}] m (base frame).",
        "",
        "![tool path](tool_path.png)",
        "",
    ]
    if d["joint_effort_max"] or d["wrench_torque_max"]:
        out += ["## Efforts and torques", ""]
        rows = [
            [f"`{j}`", number(d["joint_effort_max"].get(j)), number(d["wrench_torque_max"].get(j)), number(robot.effort_limits[k])]
            for k, j in enumerate(d["joint_names"])
        ]
        out += markdown_table(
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
            out += [f"- {info['lost_bytes']} bytes could not be read (damaged ranges passed over, and any unreadable end)"]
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
