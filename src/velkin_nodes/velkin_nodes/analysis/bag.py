"""One bag -> its analysis: singularities, conditioning, limits, spikes, gaps and torques of a recorded arm.

``analyse_bag`` reads the bag's sensor_msgs/JointState topic in chunks (the adapters' fast path, decoded in a
thread ahead of the analysis: ``prefetched``) and feeds velkin_core.recording.RecordingAnalyzer, so memory stays
bounded however long the recording. Times are seconds from the first JointState's header stamp (its log time when
the header stamps are all zero, as some drivers leave them). Torques J^T F come from a
geometry_msgs/WrenchStamped topic in the base or the tool frame (``WrenchStream``), held between its stamps.

The robot is the caller's, else the URDF recorded on the bag's /robot_description topic (std_msgs/String, as
robot_state_publisher publishes it), with the options' base/tip applied (``recorded_robot``).
"""

import queue
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np

from velkin_core.errors import VelkinError
from velkin_core.loader import load_robot
from velkin_core.recording import (
    LIMIT_MARGIN,
    SIGMA_THRESHOLD,
    RecordingAnalyzer,
    hold_previous,
)
from velkin_msgs_adapters.bag_reader import BagReader, iter_joint_state_chunks, joint_state_topic
from velkin_msgs_adapters.geometry import wrench_stamped_to_array
from velkin_msgs_adapters.time import NS_PER_S, time_to_ns

WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
STRING = "std_msgs/msg/String"
ROBOT_DESCRIPTION = "/robot_description"
# JointStates per batch: bounds the memory of the analysis. Batches of 10,000 (0.5 MB per array of a 6-joint arm)
# reuse their memory from batch to batch; batches of 50,000 took fresh pages each time (on bench_cli's 300,000-message
# bag, 100,000 page faults instead of 35,000), and the first batch, decoded before the analysis can start, took 5 times
# as long.
CHUNK = 10_000


@dataclass(frozen=True)
class BagOptions:
    """What the analysis of each bag needs besides the bag: the chain (``base``/``tip``, applied to a recorded
    description), topic choices and thresholds. Small and picklable: the fleet sends it to its workers."""

    base: str = None
    tip: str = None
    joint_topic: str = None
    wrench_topic: str = None
    sigma_threshold: float = SIGMA_THRESHOLD
    limit_margin: float = LIMIT_MARGIN

    @classmethod
    def from_args(cls, args):
        return cls(args.base, args.tip, args.joint_topic, args.wrench_topic, args.sigma_threshold, args.limit_margin)


class Progress:
    """A one-line progress bar on stderr, drawn only when stderr is a terminal."""

    def __init__(self, total, enabled):
        self.total, self.enabled, self.done, self.t0 = total, enabled and sys.stderr.isatty(), 0, time.perf_counter()

    def advance(self, k):
        self.done += k
        if not self.enabled:
            return
        rate = self.done / max(time.perf_counter() - self.t0, 1e-9)
        if self.total:
            frac = min(self.done / self.total, 1.0)
            bar = "#" * int(30 * frac)
            sys.stderr.write(
                f"\ranalyze [{bar:<30}] {100 * frac:5.1f}% {self.done}/{self.total} messages, {rate:,.0f}/s"
            )
        else:
            sys.stderr.write(f"\ranalyze {self.done} messages, {rate:,.0f}/s")
        sys.stderr.flush()

    def close(self):
        if self.enabled:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def prefetched(iterable, depth=2):
    """Iterate ``iterable`` in a background thread up to ``depth`` items ahead, so that decoding the bag
    overlaps the analysis (numpy releases the GIL); its exceptions are raised here."""
    items, stop = queue.Queue(depth), threading.Event()

    def put(entry):
        while not stop.is_set():
            try:
                items.put(entry, timeout=0.1)
                return True
            except queue.Full:
                pass
        return False

    def work():
        try:
            for item in iterable:
                if not put(("item", item)):
                    return
            put(("end", None))
        except BaseException as e:  # handed to the consumer
            put(("end", e))

    thread = threading.Thread(target=work, name="velkin-analyze-decode", daemon=True)
    thread.start()
    try:
        while True:
            kind, value = items.get()
            if kind == "end":
                if value is not None:
                    raise value
                return
            yield value
    finally:
        stop.set()
        thread.join()


class WrenchStream:
    """The wrenches of one WrenchStamped topic, consumed in step with the JointState chunks, through a
    reader of its own (the JointState reader is busy in the decoding thread)."""

    def __init__(self, path, topic):
        self.reader = BagReader(path)
        self._messages = self.reader.messages(topic, skip_errors=True)
        self._next = None
        self.t_ns = np.zeros(0, np.int64)
        self.F = np.zeros((0, 6))

    def upto(self, t_ns_max, log_time=False):
        """The latest wrench stamped before the chunk plus all stamped up to t_ns_max: (stamps ns, (k, 6)).
        Stamps are header stamps, or log times with ``log_time`` (as for the JointStates)."""
        stamps, values = list(self.t_ns[-1:]), list(self.F[-1:])
        while True:
            if self._next is None:
                self._next = next(self._messages, False)
            if self._next is False:
                break
            _, log_ns, msg = self._next
            stamp = log_ns if log_time else time_to_ns(msg.header.stamp)
            if stamp > t_ns_max:
                break
            stamps.append(stamp)
            values.append(wrench_stamped_to_array(msg)[0])
            self._next = None
        order = np.argsort(stamps, kind="stable")
        self.t_ns = np.array(stamps, dtype=np.int64)[order]
        self.F = np.array(values, dtype=float).reshape(-1, 6)[order]
        return self.t_ns, self.F


def wrench_source(reader, robot, topic):
    """(topic, frame 'base'|'tool', note) of the wrench topic to use, or (None, None, note) when none fits."""
    found = sorted(t for t, info in reader.topics.items() if info.type == WRENCH_STAMPED)
    if topic is None:
        if not found:
            return None, None, ""
        if len(found) > 1:
            return None, None, f"several {WRENCH_STAMPED} topics {found}: choose one with --wrench-topic for torques"
        topic = found[0]
    elif topic not in found:
        raise VelkinError(f"--wrench-topic: {topic!r} is not a {WRENCH_STAMPED} topic of the bag; it has {found}")
    first = next(reader.messages(topic, skip_errors=True), None)
    if first is None:
        return None, None, f"{topic}: no readable message"
    frame_id = first[2].header.frame_id
    frames = {robot.base: "base", robot.tip: "tool"}
    if frame_id not in frames:
        return (
            None,
            None,
            f"{topic}: frame_id {frame_id!r} is neither the base {robot.base!r} nor the tip {robot.tip!r}; no torques",
        )
    return topic, frames[frame_id], ""


def check_joint_names(reader, topic, robot):
    """The robot's joints must all be in the topic's JointStates; else an error listing both."""
    first = next(iter_joint_state_chunks(reader, topic, None, batch_size=1, skip_errors=True), None)
    if first is None:
        raise VelkinError(f"{topic}: no readable JointState message in {reader.path}")
    names = list(first["names"])
    missing = [j for j in robot.joint_names if j not in names]
    if missing:
        raise VelkinError(
            f"{topic}: the JointState joints {names} do not include the joints of robot {robot.name!r} "
            f"{list(robot.joint_names)} (missing {missing}); choose the chain with --robot/--base/--tip"
        )


def recorded_robot(reader, options):
    """(Robot, note) from the first message of the bag's /robot_description topic (URDF XML in a
    std_msgs/String), with options.base/options.tip; VelkinError when the bag has none."""
    info = reader.topics.get(ROBOT_DESCRIPTION)
    if info is None or info.type != STRING:
        found = f"a {ROBOT_DESCRIPTION} topic of type {info.type}" if info else f"no {ROBOT_DESCRIPTION} topic"
        raise VelkinError(
            f"robot: no --robot given and the bag has {found} (expected {STRING} with the URDF); give --robot SPEC"
        )
    first = next(reader.messages(ROBOT_DESCRIPTION), None)
    if first is None:
        raise VelkinError(f"robot: no --robot given and the bag's {ROBOT_DESCRIPTION} topic has no message; give --robot SPEC")
    try:
        robot = load_robot(first[2].data, base=options.base, tip=options.tip)
    except VelkinError as e:
        raise VelkinError(f"the robot description recorded on {ROBOT_DESCRIPTION}: {e}") from None
    note = f"{ROBOT_DESCRIPTION}: {info.count} descriptions recorded, the first used" if info.count > 1 else ""
    return robot, note


def analyse_bag(path, robot, options, progress=False, on_metrics=None):
    """Run the analysis of the bag at ``path``: (RecordingSummary, info dict about the bag and what could not be
    read, Robot). ``robot`` None: the bag's recorded description (recorded_robot). ``progress``: draw the bar on
    a terminal; ``on_metrics``: RecordingAnalyzer's hook, given the singularity metrics of every sample."""
    with BagReader(path) as reader:
        notes, robot_source = [], "--robot"
        if robot is None:
            robot, note = recorded_robot(reader, options)
            notes, robot_source = [note] if note else [], f"{ROBOT_DESCRIPTION} topic"
        topic = joint_state_topic(reader, options.joint_topic)
        check_joint_names(reader, topic, robot)
        w_topic, w_frame, w_note = wrench_source(reader, robot, options.wrench_topic)
        analyzer = RecordingAnalyzer(
            robot,
            sigma_threshold=options.sigma_threshold,
            limit_margin=options.limit_margin,
            wrench_frame=w_frame or "base",
            on_metrics=on_metrics,
        )
        wrenches = WrenchStream(path, w_topic) if w_topic else None
        progress = Progress(reader.topics[topic].count, progress)
        t0_ns, key = None, "t_ns"
        try:
            for chunk in prefetched(
                iter_joint_state_chunks(reader, topic, robot.joint_names, batch_size=CHUNK, skip_errors=True)
            ):
                if t0_ns is None:
                    key = "t_ns" if chunk["t_ns"].any() else "log_ns"
                    t0_ns = int(chunk[key][0])
                stamps = chunk[key]
                t = (stamps - t0_ns) / NS_PER_S
                wrench = None
                if wrenches is not None:
                    w_ns, F = wrenches.upto(int(stamps.max()), log_time=key == "log_ns")
                    wrench = hold_previous(t, (w_ns - t0_ns) / NS_PER_S, F)
                analyzer.add(t, chunk["q"], chunk["qdot"], chunk["effort"], wrench)
                progress.advance(len(t))
        finally:
            progress.close()
            if wrenches is not None:
                wrenches.reader.close()
        summary = analyzer.finish()
        skipped = reader.skipped + (wrenches.reader.skipped if wrenches is not None else [])
        info = {
            "bag": str(path),
            "robot_source": robot_source,
            "joint_topic": topic,
            "time_base": "header stamp" if key == "t_ns" else "log time (the header stamps are zero)",
            "wrench_topic": w_topic,
            "wrench_frame": w_frame,
            "notes": notes + ([w_note] if w_note else []),
            "messages_in_bag": reader.topics[topic].count,
            "recovered": [str(r) for r in reader.recovered],
            "lost_bytes": sum(r.lost_bytes for r in reader.recovered),
            "skipped_messages": sum(s.messages or 0 for s in skipped),
            "skipped": [f"{s.file}: {s.topic or ''} offset {s.offset}: {s.reason}" for s in skipped[:20]],
        }
    return summary, info, robot
