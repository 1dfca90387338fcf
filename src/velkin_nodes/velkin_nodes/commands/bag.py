"""velkin bag: inspect and repair rosbag2 MCAP bags without the ros2 CLI.

``info`` prints what ``ros2 bag info`` prints (files, size, duration, start and end, messages, and
per topic its type, count, serialization format and offered QoS), or one JSON object; it reads a
bag directory with or without metadata.yaml, or a single .mcap, from any writer. ``reindex``
rebuilds metadata.yaml from the .mcap files, as ``ros2 bag reindex`` does, after rewriting each
file without a usable summary (a SIGKILLed recording, a truncated copy) into a complete one that
keeps every complete message (velkin_msgs_adapters.bag_reindex). The bag modules (and PyYAML) are imported by the
functions that use them, so that `velkin bag --help` and `velkin --help` load none of them.
"""

import os
import sys
import time
from datetime import datetime, timezone

from velkin_core.errors import VelkinError


def add_parser(sub):
    p = sub.add_parser(
        "bag",
        help="inspect (info) or repair and reindex (reindex) a rosbag2 MCAP bag",
        description="Inspect or repair a rosbag2 MCAP bag without the ros2 CLI. BAG is a bag directory (with or "
        "without metadata.yaml) or a single .mcap file, from any writer (velkin, rosbag2, rosbags, mcap).",
        epilog="Examples: velkin bag info bags/sample_ur5e ; velkin bag info run_0.mcap --json ; "
        "velkin bag reindex rosbag2_2026_01_01-12_00_00   (after a recorder was killed)",
    )
    bag_sub = p.add_subparsers(dest="bag_command", required=True, metavar="SUBCOMMAND")
    info = bag_sub.add_parser(
        "info",
        help="files, size, duration, start/end, message counts, topics with type, count, format and QoS",
        description="Print what `ros2 bag info` prints: storage files and their sizes, duration, start and end "
        "(UTC and the stamp in seconds), message count, and per topic its type, message count, serialization "
        "format and offered QoS. A file without a usable summary (a killed recording) is scanned, and what "
        "was recovered is reported. Reads only the summaries of complete files, so it is fast on large bags.",
        epilog="Examples: velkin bag info bags/sample_ur5e ; velkin bag info run_0.mcap --json",
    )
    info.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    info.set_defaults(run=run_info)
    rx = bag_sub.add_parser(
        "reindex",
        help="rebuild metadata.yaml; rewrite truncated files (e.g. after SIGKILL) into valid ones",
        description="Rebuild BAG/metadata.yaml from the .mcap files in the directory, as `ros2 bag reindex` does. "
        "First, every file without a usable summary (a killed recording, a truncated copy) is rewritten into a "
        "complete file holding every complete message (schemas, channels, QoS, times kept); the original is "
        "kept as FILE.orig. Complete files are not changed. Afterwards rosbag2, rosbags and mcap "
        "tools open the bag. Given a single .mcap, repairs that file only.",
        epilog="Example: velkin bag reindex rosbag2_2026_01_01-12_00_00 ; velkin bag info rosbag2_2026_01_01-12_00_00",
    )
    rx.add_argument("bag", metavar="BAG", help="bag directory (or one .mcap file to repair)")
    rx.add_argument("--compression", choices=("zstd", "lz4", "none"), default="zstd",
                    help="chunk compression of rewritten files (default: %(default)s)")
    rx.add_argument("--quiet", action="store_true", help="no progress on stderr")
    rx.add_argument("--json", action="store_true", help="print one JSON object instead of the summary")
    rx.set_defaults(run=run_reindex)


# --- info ----------------------------------------------------------------------------------------


def _size(n):
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024


def _stamp(ns):
    """{'ns', 'sec', 'utc'} of a log time."""
    from velkin_msgs_adapters.time import NS_PER_S

    if ns is None:
        return None
    utc = datetime.fromtimestamp(ns / NS_PER_S, tz=timezone.utc)
    return {"ns": ns, "sec": ns / NS_PER_S, "utc": utc.strftime("%Y-%m-%dT%H:%M:%S.") + f"{ns % NS_PER_S:09d}Z"}


def _qos_list(channel):
    import yaml

    from velkin_msgs_adapters import bag_metadata

    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        qos = bag_metadata.load_yaml(text) if text else []
    except yaml.YAMLError:
        return text  # shown as stored
    return qos if isinstance(qos, list) else text


def bag_info(path):
    """The information `velkin bag info` prints, as a plain dict."""
    from velkin_msgs_adapters import bag_metadata
    from velkin_msgs_adapters.bag_reader import BagReader
    from velkin_msgs_adapters.time import NS_PER_S

    with BagReader(path) as reader:
        files, topics = [], {}
        for f in reader.files:
            files.append({"path": f.path, "size": f.size, "message_count": f.statistics.message_count,
                          "profile": f.profile, "library": f.library,
                          "recovered": None if f.recovery is None else str(f.recovery)})
            for channel_id, channel in sorted(f.channels.items()):
                schema = f.schemas.get(channel.schema_id)
                entry = topics.setdefault(channel.topic, {
                    "name": channel.topic, "type": schema.name if schema else "", "count": 0,
                    "serialization_format": channel.message_encoding, "offered_qos_profiles": _qos_list(channel),
                    "type_description_hash": channel.metadata.get("topic_type_hash", "")})
                entry["count"] += f.statistics.channel_message_counts.get(channel_id, 0)
        directory = os.path.isdir(path)
        return {
            "path": os.fspath(path),
            "storage_identifier": bag_metadata.STORAGE_IDENTIFIER,
            "metadata_yaml": directory and os.path.isfile(os.path.join(path, bag_metadata.FILE_NAME)),
            "files": files,
            "size": sum(f["size"] for f in files),
            "duration_s": 0.0 if reader.start_ns is None else (reader.end_ns - reader.start_ns) / NS_PER_S,
            "start": _stamp(reader.start_ns),
            "end": _stamp(reader.end_ns),
            "message_count": reader.message_count,
            "topics": sorted(topics.values(), key=lambda t: t["name"]),
        }


def _qos_text(profiles):
    if not isinstance(profiles, list):
        return str(profiles)
    parts = []
    for q in profiles:
        if isinstance(q, dict):
            depth = f" {q['depth']}" if q.get("history") == "keep_last" else ""
            parts.append(f"{q.get('reliability', '?')}/{q.get('durability', '?')}/{q.get('history', '?')}{depth}")
    return ", ".join(parts) or "none recorded"


def run_info(args):
    from ..json_output import print_json

    info = bag_info(args.bag)
    if args.json:
        print_json(info)
        return 0
    label = "{:<19}".format
    names = [os.path.basename(f["path"]) for f in info["files"]]
    print(label("Files:") + names[0])
    for name in names[1:]:
        print(label("") + name)
    print(label("Bag size:") + _size(info["size"]))
    print(label("Storage id:") + info["storage_identifier"])
    print(label("Duration:") + f"{info['duration_s']:.9f}s")
    for key in ("start", "end"):
        s = info[key]
        print(label(key.capitalize() + ":") + ("-" if s is None else f"{s['utc']} ({s['sec']:.9f})"))
    print(label("Messages:") + str(info["message_count"]))
    lines = [f"Topic: {t['name']} | Type: {t['type']} | Count: {t['count']} | Serialization Format: "
             f"{t['serialization_format']} | QoS: {_qos_text(t['offered_qos_profiles'])}" for t in info["topics"]]
    print(label("Topic information:") + (lines[0] if lines else ""))
    for line in lines[1:]:
        print(label("") + line)
    if not info["metadata_yaml"] and os.path.isdir(args.bag):
        print("note: no metadata.yaml (a recording that was not closed?); `velkin bag reindex` writes it")
    for f in info["files"]:
        if f["recovered"]:
            print(f"recovered: {f['recovered']}; `velkin bag reindex` rewrites it into a complete file")
    return 0


# --- reindex -------------------------------------------------------------------------------------


class _Progress:
    """'reindex FILE: 42% of 1.2 GiB' on stderr, when it is a terminal, at most 10 times a second."""

    def __init__(self, enabled):
        self.enabled, self.last = enabled and sys.stderr.isatty(), 0.0

    def __call__(self, file, offset, size):
        now = time.monotonic()
        if self.enabled and now - self.last >= 0.1:
            self.last = now
            sys.stderr.write(f"\rreindex {os.path.basename(file)}: {100 * offset / max(size, 1):5.1f}% of {_size(size)}")
            sys.stderr.flush()

    def close(self):
        if self.enabled and self.last:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def run_reindex(args):
    from velkin_msgs_adapters import bag_metadata
    from velkin_msgs_adapters.bag_reindex import reindex

    from ..json_output import print_json

    progress = _Progress(not args.quiet)
    try:
        results = reindex(args.bag, compression=args.compression, progress=progress)
    except OSError as e:  # renaming or writing the files
        raise VelkinError(f"{e.filename}: {e.strerror}") from None
    finally:
        progress.close()
    if args.json:
        print_json({"path": args.bag, "files": [vars(r) for r in results],
                    "metadata_yaml": os.path.join(args.bag, bag_metadata.FILE_NAME) if os.path.isdir(args.bag) else None})
        return 0
    for r in results:
        name = os.path.basename(r.path)
        if r.rewritten:
            lost = f", {r.skipped} in unreadable chunks" if r.skipped else ""
            print(f"{name}: rewritten with {r.messages} messages ({r.reason}; {r.lost_bytes} bytes after the last "
                  f"complete record dropped{lost}); original kept as {os.path.basename(r.backup)}")
        elif r.reason:
            print(f"{name}: left out of metadata.yaml: {r.reason}")
        else:
            print(f"{name}: complete, {r.messages} messages")
    if os.path.isdir(args.bag):
        print(f"wrote {os.path.join(args.bag, bag_metadata.FILE_NAME)}")
    return 0
