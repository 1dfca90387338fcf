"""What a fleet task sends back for one bag (fleet.analyse_for_fleet, on a worker): its row of the fleet table
(``bag_row``: the same values as single-bag `velkin analyze --json`), its ``WORST_EVENTS`` lowest-σmin
near-singular events and the counts of σmin over its samples in the fixed bins ``SIGMA_BINS``
(``SigmaHistogram``), which the client sums over the fleet (fleet_report.fleet_result)."""

import numpy as np

SIGMA_BINS = np.logspace(-6, 1, 71)  # σmin histogram edges: 10 bins per decade, 1e-6 .. 10 (outside: end bins)
WORST_EVENTS = 20  # lowest-σmin near-singular events kept per bag and across the fleet


class SigmaHistogram:
    """Counts of σmin over every sample of a bag in the bins SIGMA_BINS.

    ``add_metrics`` is RecordingAnalyzer's ``on_metrics`` hook: the metrics of each finalised sample, computed once
    for the analysis, cost one numpy.histogram per chunk and no second evaluation."""

    def __init__(self):
        self.counts = np.zeros(len(SIGMA_BINS) - 1, dtype=np.int64)

    def add_metrics(self, metrics):
        s = np.asarray(metrics.sigma_min, dtype=float)
        s = np.clip(s[np.isfinite(s)], SIGMA_BINS[0], SIGMA_BINS[-1])
        self.counts += np.histogram(s, SIGMA_BINS)[0]


def bag_row(path, summary, info, histogram):
    """The fleet's summary of one analysed bag (JSON-ready; the same values as single-bag `velkin analyze --json`)."""
    d = summary.to_dict()
    events = sorted(d["near_singular_events"], key=lambda e: e["sigma_min"])[:WORST_EVENTS]
    notes = list(info["notes"]) + [f"recovered: {r}" for r in info["recovered"]]
    if info["skipped_messages"]:
        notes.append(f"{info['skipped_messages']} messages skipped")
    row = {"path": path, "robot": d["robot"], "robot_source": info["robot_source"], "joint_topic": info["joint_topic"]}
    for key in (
        "samples",
        "duration",
        "manipulability_min",
        "t_manipulability_min",
        "sigma_min_min",
        "t_sigma_min_min",
        "condition_number_max",
        "t_condition_number_max",
        "sigma_threshold",
        "near_singular_interval_count",
        "near_singular_intervals",
        "joint_velocity_max",
    ):
        row[key] = d[key]
    row["near_singular_time"] = float(sum(b - a for a, b in d["near_singular_intervals"]))
    for key in ("skipped_messages", "skipped", "lost_bytes"):  # what a damaged bag cost, as single-bag --json says
        row[key] = info[key]
    row["notes"] = notes
    row["worst_events"] = events
    row["sigma_min_histogram"] = histogram.counts.tolist()
    return row
