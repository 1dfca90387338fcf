"""What a fleet job prints and writes: the JSON object (``fleet_result``), the table on stdout
(``fleet_table``) and, with --out DIR, each bag's own report (report.md and plots, as single-bag --out) under
DIR/bags/NNN_NAME/ (``write_bag_report``) and ``write_fleet``: fleet.md, fleet.json and the fleet plots (fleet_plots).

"Worst first" orders the bags by their smallest σmin (the distance to a singularity the
near-singular threshold is defined on); bags that could not be analysed follow, with their error.
"""

import math
import os
from functools import partial

import numpy as np

from ..json_output import json_text
from .fleet_rows import SIGMA_BINS, WORST_EVENTS
from .formatting import markdown_table, number

ENTRY_KEYS = (
    "path",
    "robot",
    "robot_source",
    "joint_topic",
    "samples",
    "duration",
    "manipulability_min",
    "t_manipulability_min",
    "sigma_min_min",
    "t_sigma_min_min",
    "condition_number_max",
    "near_singular_interval_count",
    "near_singular_intervals",
    "near_singular_time",
    "joint_velocity_max",
    "skipped_messages",
    "skipped",
    "lost_bytes",
    "notes",
    "bytes",
    "report",
)
_number = partial(number, missing="-")  # the fleet table and fleet.md show a missing value as "-"


def _sigma_key(entry):
    s = entry.get("sigma_min_min")
    return s if s is not None and math.isfinite(s) else math.inf


def worst_first(entries):
    """Analysed bags by increasing σmin minimum, then the failed ones by path."""
    ok = sorted((e for e in entries if "error" not in e), key=_sigma_key)
    return ok + sorted((e for e in entries if "error" in e), key=lambda e: e["path"])


def fleet_result(rows, sigma_threshold):
    """The fleet's JSON object from the task rows (fleet.analyse_fleet, in argument order): ``bags`` (same order),
    ``totals``, ``worst_events`` (the WORST_EVENTS lowest-σmin near-singular events of the fleet) and
    ``sigma_min_histogram`` (fixed ``edges``, ``counts`` over every analysed sample)."""
    ok = [r for r in rows if "error" not in r]
    bags = [
        {"path": r["path"], "bytes": r["bytes"], "error": r["error"]} if "error" in r else {k: r[k] for k in ENTRY_KEYS if k in r}
        for r in rows
    ]
    events = sorted(
        ({"bag": r["path"], **e} for r in ok for e in r["worst_events"]), key=lambda e: (e["sigma_min"], e["bag"])
    )[:WORST_EVENTS]
    counts = np.sum([r["sigma_min_histogram"] for r in ok], axis=0, dtype=np.int64) if ok else np.zeros(len(SIGMA_BINS) - 1, np.int64)
    return {
        "bags": bags,
        "totals": {
            "bags": len(rows),
            "failed": len(rows) - len(ok),
            "samples": sum(r["samples"] for r in ok),
            "duration": float(sum(r["duration"] for r in ok)),
            "near_singular_time": float(sum(r["near_singular_time"] for r in ok)),
            "skipped_messages": sum(r["skipped_messages"] for r in ok),
        },
        "sigma_threshold": sigma_threshold,
        "worst_events": events,
        "sigma_min_histogram": {"edges": SIGMA_BINS.tolist(), "counts": counts.tolist()},
    }


def _totals_line(result):
    t = result["totals"]
    failed = f" ({t['failed']} failed)" if t["failed"] else ""
    skipped = f", {t['skipped_messages']} messages skipped in damaged chunks" if t["skipped_messages"] else ""
    return (
        f"{t['bags']} bags{failed}, {t['samples']} samples over {t['duration']:.3f} s, "
        f"{t['near_singular_time']:.3f} s near-singular (sigma_min < {result['sigma_threshold']:g}){skipped}"
    )


COLUMNS = ("bag", "robot", "samples", "duration s", "sigma_min min", "at t s", "manip. min", "cond. max", "near-sing.", "time s")


def _cells(e):
    return [
        e["path"],
        e["robot"],
        str(e["samples"]),
        _number(e["duration"], ".3f"),
        _number(e["sigma_min_min"]),
        _number(e["t_sigma_min_min"], ".3f"),
        _number(e["manipulability_min"]),
        _number(e["condition_number_max"]),
        str(e["near_singular_interval_count"]),
        _number(e["near_singular_time"], ".3f"),
    ]


def fleet_table(result):
    """The readable fleet table: one row per bag, worst first, then the failed bags with their errors."""
    entries = worst_first(result["bags"])
    rows = [_cells(e) for e in entries if "error" not in e]
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(COLUMNS)]
    lines = [f"fleet: {_totals_line(result)}"]
    if rows:
        fmt = lambda cells: "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))  # noqa: E731
        lines += [fmt(COLUMNS)] + [fmt(r) for r in rows]
    failed = [e for e in entries if "error" in e]
    if failed:
        lines.append("failed:")
        lines += [f"  {e['path']}: {e['error']}" for e in failed]
    return "\n".join(lines)


def fleet_markdown(result):
    """The text of fleet.md."""
    entries = worst_first(result["bags"])
    out = [
        "# velkin fleet analysis",
        "",
        f"**{_totals_line(result)}**. Times in seconds from each bag's first JointState; bags worst first "
        "(smallest σmin).",
        "",
    ]
    rows = []
    for e in entries:
        if "error" in e:
            continue
        cells = _cells(e)
        cells[0] = f"[`{e['path']}`]({e['report']})" if e.get("report") else f"`{e['path']}`"
        rows.append(cells)
    if rows:
        out += markdown_table(["bag", "robot", "samples", "duration (s)", "σmin min", "at t (s)", "manipulability min",
                          "condition number max", "near-singular intervals", "time near-singular (s)"], rows) + [""]
    failed = [e for e in entries if "error" in e]
    if failed:
        out += [f"## Bags that could not be analysed: {len(failed)}", ""]
        out += [f"- `{e['path']}`: {e['error']}" for e in failed] + [""]
    out += [f"## The {WORST_EVENTS} worst near-singular events of the fleet", ""]
    events = result["worst_events"]
    if events:
        out += markdown_table(
            ["bag", "t (s)", "class", "σmin", "interval (s)"],
            [
                [f"`{e['bag']}`", _number(e["t_sigma_min"], ".3f"), e["class"] or "–", _number(e["sigma_min"]),
                 f"{_number(e['t_start'], '.3f')} – {_number(e['t_end'], '.3f')}"]
                for e in events
            ],
        ) + [""]
    else:
        out += [f"None: σmin stayed above {result['sigma_threshold']:g} in every bag.", ""]
    out += [
        "![σmin minimum per bag](sigma_min_per_bag.png)",
        "",
        "![distribution of σmin over all samples](sigma_min_distribution.png)",
        "",
        "![time near-singular per bag](near_singular_time.png)",
        "",
    ]
    return "\n".join(out)


def write_bag_report(out_dir, k, row):
    """Write the report files of bag number ``k`` (its row's ``report_files``, {name: bytes}) into
    out_dir/bags/NNN_NAME/ and replace them in the row by ``report`` (its report.md, relative to out_dir)."""
    name = os.path.basename(os.path.normpath(row["path"]))
    rel = os.path.join("bags", f"{k:03d}_{name[:-5] if name.endswith('.mcap') else name}")
    os.makedirs(os.path.join(out_dir, rel), exist_ok=True)
    for file_name, data in sorted(row.pop("report_files").items()):
        with open(os.path.join(out_dir, rel, file_name), "wb") as f:
            f.write(data)
    row["report"] = os.path.join(rel, "report.md")


def write_fleet(out_dir, result):
    """Write the fleet plots, fleet.md and fleet.json into out_dir (the bags' reports are already there:
    write_bag_report). Returns the paths written."""
    from . import fleet_plots

    os.makedirs(out_dir, exist_ok=True)
    written = fleet_plots.write_plots(out_dir, result, worst_first(result["bags"]))
    for name, text in (("fleet.md", fleet_markdown(result)), ("fleet.json", json_text(result))):
        written.append(os.path.join(out_dir, name))
        with open(written[-1], "w", encoding="utf-8") as f:
            f.write(text)
    return written
