"""`velkin analyze BAG` with one bag: analysed in this process (bag.analyse_bag, no Dask), then printed.

``run_single`` prints the readable summary (``print_summary``) or, with --json, one JSON object (the
RecordingSummary's values and the bag's info dict); with --out it first writes report.md and the plots
(report.write_report, imported only then, as Matplotlib is).
"""

from functools import partial

from ..json_output import print_json
from .bag import analyse_bag
from .formatting import number

_number = partial(number, missing="n/a")  # the summary shows a missing value as "n/a"


def run_single(path, robot, options, args):
    """Analyse the bag at ``path`` (``robot`` None: its recorded description) with ``options``; ``args``: the
    command's --out, --json and --quiet. Returns the exit status, 0."""
    summary, info, robot = analyse_bag(path, robot, options, progress=not args.quiet)
    d = summary.to_dict()
    if args.out:
        from .report import write_report

        info["report_files"] = write_report(args.out, summary, robot, info)
    if args.json:
        print_json({**d, **info})
    else:
        print_summary(d, info)
        if args.out:
            print(f"report: {', '.join(info['report_files'])}")
    return 0


def print_summary(d, info):
    """The readable summary on stdout."""
    source = "" if info["robot_source"] == "--robot" else f" from the bag's {info['robot_source']}"
    print(
        f"{info['bag']}: {info['joint_topic']}, {d['samples']} samples over {d['duration']:.3f} s, robot {d['robot']}{source} (times from the {info['time_base']})"
    )
    src = d["velocity_source"]
    print(f"velocities: {src['messages']} from the messages, {src['differentiated']} differentiated")
    print(
        f"manipulability min {_number(d['manipulability_min'])} at t = {d['t_manipulability_min']:.3f} s; "
        f"sigma_min min {_number(d['sigma_min_min'])} at t = {d['t_sigma_min_min']:.3f} s; "
        f"condition number max {_number(d['condition_number_max'])} at t = {d['t_condition_number_max']:.3f} s"
    )
    events = d["near_singular_events"]
    print(f"near-singular intervals (sigma_min < {d['sigma_threshold']:g}): {d['near_singular_interval_count']}")
    for e in events[:10]:
        print(
            f"  {e['t_start']:.3f} - {e['t_end']:.3f} s, sigma_min {_number(e['sigma_min'])} at {e['t_sigma_min']:.3f} s ({e['class'] or 'no class'})"
        )
    if len(events) > 10:
        print(f"  ... and {len(events) - 10} more (--json or --out lists them)")
    width = max(len(j) for j in d["joint_names"])
    print(f"{'joint':<{width}}  {'q min':>9} {'q max':>9} {'to limit':>9} {'|qd| max':>9} {'|qdd| max':>10}")
    for j in d["joint_names"]:
        print(
            f"{j:<{width}}  {_number(d['joint_position_min'][j], '9.4f')} {_number(d['joint_position_max'][j], '9.4f')} "
            f"{_number(d['joint_limit_distance_min'][j], '9.4f')} {_number(d['joint_velocity_max'][j], '9.4f')} {_number(d['joint_acceleration_max'][j], '10.4g')}"
        )
    print(
        f"tool: path {d['tool_path_length']:.4g} m, speed max {_number(d['tool_speed_max'])} m/s at t = {d['t_tool_speed_max']:.3f} s, "
        f"angular speed max {_number(d['tool_angular_speed_max'])} rad/s"
    )
    for key, label in (
        ("joint_effort_max", "effort max"),
        ("wrench_torque_max", f"J^T F max ({info['wrench_topic']})"),
    ):
        if d[key]:
            print(f"{label}: " + ", ".join(f"{j} {_number(v)}" for j, v in d[key].items()))
    c = d["event_counts"]
    print(
        f"events: limit approaches {c['position_lower'] + c['position_upper'] + c['velocity']}, velocity spikes {c['velocity_spike']}, "
        f"acceleration spikes {c['acceleration_spike']}, timestamp gaps {len(d['timestamp_gaps'])}"
    )
    dropped = sum(d["dropped_samples"].values())
    if dropped:
        print(f"dropped samples: {d['dropped_samples']}")
    for line in info["recovered"]:
        print(f"recovered: {line}")
    if info["skipped_messages"] or info["skipped"]:
        print(f"skipped: {info['skipped_messages']} messages" + "".join(f"\n  {s}" for s in info["skipped"]))
    for note in info["notes"]:
        print(f"note: {note}")
