"""metadata.yaml of a rosbag2 bag directory (``rosbag2_bagfile_information``, version 9, Jazzy).

The fields are those rosbag2_storage's YAML decoder requires for version 9 (include/rosbag2_storage/
yaml.hpp). MCAP chunk compression is internal to the storage file, so compression_format and
compression_mode stay empty, as rosbag2 writes them for MCAP's own compression.
"""

import glob
import os
import re
from dataclasses import dataclass

import yaml

from .bag_errors import BagError

VERSION = 9
ROS_DISTRO = "jazzy"
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml's parser when PyYAML has it: ~10x faster
STORAGE_IDENTIFIER = "mcap"
FILE_NAME = "metadata.yaml"


@dataclass
class TopicRecord:
    """A recorded topic: name, type ('pkg/msg/Type'), offered QoS dicts, RIHS01 hash, message count."""

    name: str
    type: str
    qos: list
    type_hash: str
    count: int = 0


@dataclass
class FileRecord:
    """One storage file of the bag: relative path, first and last log time, message count."""

    path: str
    start_ns: int = 0
    end_ns: int = 0
    count: int = 0


def bag_information(topics, files):
    """The ``rosbag2_bagfile_information`` mapping for TopicRecords and FileRecords."""
    with_messages = [f for f in files if f.count]
    start = min((f.start_ns for f in with_messages), default=0)
    end = max((f.end_ns for f in with_messages), default=0)
    return {
        "version": VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": t.qos,
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns},
                "duration": {"nanoseconds": f.end_ns - f.start_ns},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": {},
        "ros_distro": ROS_DISTRO,
    }


class _PlainDumper(yaml.SafeDumper):
    """Block-style YAML without anchors/aliases (shared sub-dicts are written out each time)."""

    def ignore_aliases(self, data):
        return True


def yaml_text(obj):
    """YAML text of plain data, keys in insertion order, as rosbag2's yaml-cpp output reads."""
    return yaml.dump(obj, Dumper=_PlainDumper, sort_keys=False, default_flow_style=False)


def dump(information):
    """YAML text of a bag information mapping under its ``rosbag2_bagfile_information`` key."""
    return yaml_text({"rosbag2_bagfile_information": information})


def serialized_metadata(information):
    """The ``serialized_metadata`` of an MCAP file's ``rosbag2`` Metadata record: the bag information
    mapping itself (text starting ``version: 9``), as rosbag2_storage_mcap writes it and its reader
    expects (it reads ``node["version"]``)."""
    return yaml_text(information)


def write(directory, information):
    """Write ``directory/metadata.yaml`` atomically (a temporary file renamed over it)."""
    path = os.path.join(directory, FILE_NAME)
    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(dump(information))
    os.replace(tmp, path)


def load_yaml(stream):
    """yaml.safe_load of a text or stream, with libyaml's parser when PyYAML was built with it; what
    does not load (text that is not UTF-8, a date that does not exist, nesting deeper than Python
    recurses) is a YAMLError."""
    try:
        return yaml.load(stream, Loader=_LOADER)
    except (ValueError, TypeError, RecursionError) as e:
        raise yaml.YAMLError(f"{type(e).__name__}: {e}") from None


def storage_files(directory):
    """(paths of the storage files a bag directory's metadata.yaml lists, which must exist and be
    MCAP; compression mode: '' for none or MCAP chunk compression, 'file' or 'message' for
    rosbag2's zstd compression of whole files or of each message)."""
    path = os.path.join(directory, FILE_NAME)
    try:
        with open(path, encoding="utf-8") as f:
            doc = load_yaml(f)
    except yaml.YAMLError as e:
        raise BagError(f"not valid YAML: {e}", file=path) from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError("no 'rosbag2_bagfile_information' mapping", file=path)
    for key in ("storage_identifier", "relative_file_paths"):
        if key not in info:
            raise BagError(f"missing field {key!r}", file=path)
    if info["storage_identifier"] != STORAGE_IDENTIFIER:
        raise BagError(f"storage_identifier is {info['storage_identifier']!r}; only 'mcap' bags are supported", file=path)
    mode = str(info.get("compression_mode") or "").lower()
    mode = "" if mode == "none" else mode
    if mode not in ("", "file", "message"):
        raise BagError(f"compression_mode {info['compression_mode']!r}: expected '', 'file' or 'message'", file=path)
    if mode and info.get("compression_format") != "zstd":
        raise BagError(f"compression_format {info.get('compression_format')!r}: only 'zstd' is supported", file=path)
    relative = info["relative_file_paths"]
    if not isinstance(relative, list) or not all(isinstance(rel, str) for rel in relative):
        raise BagError(f"relative_file_paths is {relative!r}, expected a list of file names", file=path)
    files = []
    for rel in relative:
        candidates = [os.path.join(directory, rel), os.path.join(directory, os.path.basename(rel))]
        found = next((c for c in candidates if os.path.isfile(c)), None)
        if found is None:
            raise BagError(f"listed storage file {rel!r} does not exist", file=path)
        files.append(found)
    return files, mode


def storage_file_order(path):
    """Sort key of a bag's storage files: the split index of ``<name>_<k>.mcap``, then the name."""
    m = re.search(r"_(\d+)\.mcap$", path)
    return (int(m.group(1)) if m else -1, path)


def mcap_files(path):
    """The .mcap files of a bag directory in split order (whatever metadata.yaml says), or [path]."""
    path = os.fspath(path)
    if os.path.isfile(path):
        return [path]
    if not os.path.isdir(path):
        raise BagError("no such bag directory or file", file=path)
    files = sorted(glob.glob(os.path.join(glob.escape(path), "*.mcap")), key=storage_file_order)
    if not files:
        raise BagError("neither metadata.yaml nor any .mcap file in the directory", file=path)
    return files
