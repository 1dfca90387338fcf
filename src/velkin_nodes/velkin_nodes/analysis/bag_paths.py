"""The bags named on `velkin analyze`'s command line: bag directories, .mcap files, directories holding
many (searched recursively) and globs, expanded into one ordered list of bag paths.

A directory is one bag when it holds a rosbag2 ``metadata.yaml``, or when its .mcap files are all the
splits ``NAME_<k>.mcap`` of the directory NAME (a recording that was never closed); it is then not
searched further. Any other .mcap file is a bag of its own. Paths that do not exist, and directories
without any bag, are kept as given so that reading them reports what is wrong.
"""

import glob
import os
import re

from velkin_core.errors import VelkinError

METADATA = "metadata.yaml"
_GLOB_CHARS = re.compile(r"[*?\[]")


def is_bag_directory(path, files):
    """Whether the directory ``path`` (its file names ``files``) is one bag rather than a folder of bags."""
    if METADATA in files:
        return True
    mcaps = [f for f in files if f.endswith(".mcap")]
    split = re.compile(re.escape(os.path.basename(os.path.normpath(path))) + r"_\d+\.mcap$")
    return bool(mcaps) and all(split.match(f) for f in mcaps)


def bags_under(directory):
    """The bags in ``directory`` and below, sorted by path: [directory] itself when it is one bag."""
    found = []
    for root, dirs, files in os.walk(directory):
        dirs.sort()
        if is_bag_directory(root, files):
            found.append(root)
            dirs.clear()
            continue
        found += [os.path.join(root, f) for f in sorted(files) if f.endswith(".mcap")]
    return found


def expand_bag_arguments(arguments):
    """Bag paths for the BAG arguments, in argument order, each once (by real path; a .mcap inside a bag
    directory also listed, or matched by a glob, stands for that bag). A glob matching nothing is a VelkinError."""
    paths = []
    for arg in arguments:
        arg = os.fspath(arg)
        if not os.path.exists(arg) and _GLOB_CHARS.search(arg):
            matches = sorted(glob.glob(arg, recursive=True))
            if not matches:
                raise VelkinError(f"BAG: the pattern {arg!r} matches no file or directory")
            paths += [b for m in matches if os.path.isdir(m) or m.endswith(".mcap") for b in _expand_one(_bag_of(m))]
        else:
            paths += _expand_one(arg)
    seen, unique = set(), []
    for p in paths:
        real = os.path.realpath(p)
        if real not in seen:
            seen.add(real)
            unique.append(p)
    return [p for p in unique if not (p.endswith(".mcap") and os.path.dirname(os.path.realpath(p)) in seen)]


def _bag_of(path):
    """The bag directory holding the .mcap file ``path`` (one of its splits), else ``path``."""
    if os.path.isfile(path):
        parent = os.path.dirname(path) or "."
        if is_bag_directory(parent, os.listdir(parent)):
            return parent
    return path


def _expand_one(path):
    if os.path.isdir(path):
        return bags_under(path) or [path]
    return [path]
