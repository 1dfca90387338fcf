"""Reindex a bag: rebuild ``metadata.yaml`` from its ``.mcap`` files, as ``ros2 bag reindex`` does,
and first rewrite every file without a usable summary (a killed recording, a truncated copy)
into a complete one, keeping each message of its readable part.

A rewritten file is written by the mcap library's Writer (BagWriter's StorageFile) with the
original's schemas, channels (QoS and type hash metadata included), log and publish times and
sequence numbers, then its own ``rosbag2`` Metadata record and summary; the original is kept
next to it as ``<file>.orig``. Files that are already complete are read, never changed.
"""

import os
from dataclasses import dataclass

import yaml

from . import bag_metadata
from .bag_errors import BagError
from .bag_writer import StorageFile
from .mcap_file_reader import McapFile
from .mcap_records import MESSAGE_FIELDS

BACKUP_SUFFIX = ".orig"
_CHUNK_SIZE = 1 << 20


@dataclass
class ReindexedFile:
    """What reindexing did to one storage file."""

    path: str
    rewritten: bool  # it had no usable summary and was rewritten (original kept as backup);
    # a file with nothing recoverable is neither rewritten nor listed in metadata.yaml
    backup: object  # path of the original, None when not rewritten
    messages: int  # messages in the file now
    lost_bytes: int  # bytes of the original after its last readable record
    skipped: int  # messages in chunks that could not be read (known counts)
    reason: str  # why it was rewritten or left out ('' when complete)


def _qos(channel):
    text = channel.metadata.get("offered_qos_profiles", "")
    try:
        profiles = bag_metadata.load_yaml(text) if text else []
    except yaml.YAMLError:
        profiles = []
    return profiles if isinstance(profiles, list) else []


def _topic_records(mcap, counts):
    """TopicRecord per channel of an open McapFile, with ``counts`` (channel id -> messages)."""
    out = []
    for channel_id, channel in sorted(mcap.channels.items()):
        schema = mcap.schemas.get(channel.schema_id)
        out.append(bag_metadata.TopicRecord(channel.topic, schema.name if schema else "", _qos(channel),
                                            channel.metadata.get("topic_type_hash", ""), counts.get(channel_id, 0)))
    return out


def _rewrite(mcap, target, compression, progress):
    """Copy every readable message of ``mcap`` into a new complete file ``target``; returns
    (messages written, messages skipped)."""
    out = StorageFile(target, compression, _CHUNK_SIZE, fsync=True)
    try:
        schemas, ids, new_channels, skipped = set(), {}, {}, []

        def channel_id(old):
            if old not in ids:
                channel = mcap.channels.get(old)
                schema = mcap.schemas.get(channel.schema_id) if channel else None
                if schema is None:
                    ids[old] = None
                    return None
                if (schema.name, schema.encoding) not in schemas:
                    out.add_schema(schema.name, schema.data, schema.encoding)
                    schemas.add((schema.name, schema.encoding))
                ids[old] = out.add_channel(channel.topic, schema.name, channel.metadata, channel.message_encoding)
                new_channels[ids[old]] = channel
            return ids[old]

        for block in mcap.blocks(skip_errors=True, on_skip=skipped.append):
            buf = block.buf
            for channel, _, start, end in block.entries():
                new = channel_id(channel)
                if new is None:
                    continue
                _, sequence, log_time, publish_time = MESSAGE_FIELDS.unpack_from(buf, start - MESSAGE_FIELDS.size)
                out.add_message(new, sequence, log_time, bytes(buf[start:end]), publish_time)
            if progress is not None:
                progress(block.origin)
        record = bag_metadata.FileRecord(os.path.basename(target), out.start, out.end, out.count)
        topics = [bag_metadata.TopicRecord(ch.topic, mcap.schemas[ch.schema_id].name, _qos(ch),
                                           ch.metadata.get("topic_type_hash", ""), out.channel_counts.get(new, 0))
                  for new, ch in new_channels.items()]
        count = out.count
    except BaseException:
        out.close("")
        os.remove(target)
        raise
    out.close(bag_metadata.serialized_metadata(bag_metadata.bag_information(topics, [record])))
    return count, sum(s.messages or 0 for s in skipped)


def reindex(path, compression="zstd", progress=None):
    """Reindex a bag directory (or repair one .mcap file); returns [ReindexedFile].

    A bag whose only file has no complete chunk raises BagError ("no complete chunk before ...").

    ``progress(file, offset, size)`` is called while a file is rewritten. For a directory,
    ``metadata.yaml`` is then written (atomically) from the files' summaries.
    """
    path = os.fspath(path)
    if os.path.isfile(os.path.join(path, bag_metadata.FILE_NAME)) and bag_metadata.storage_files(path)[1]:
        raise BagError("reindexing bags in rosbag2's file or message compression mode is not supported "
                       "(their files are complete; velkin reads them as they are)", file=path)
    files = bag_metadata.mcap_files(path)
    results, topics, records = [], {}, []
    for file in files:
        mcap = McapFile(file)
        recovery, rewritten = mcap.recovery, None
        if recovery is not None and not recovery.complete and not recovery.messages:
            mcap.close()
            nothing = BagError(f"no complete chunk before byte {recovery.file_bytes} of {file} (nothing is "
                               f"recoverable; the scan stopped: {recovery.stopped_by})", file=path)
            if len(files) == 1:
                raise nothing
            results.append(ReindexedFile(file, False, None, 0, recovery.file_bytes, 0, nothing.what))
            continue  # left out of metadata.yaml
        try:
            if recovery is not None:
                backup = file + BACKUP_SUFFIX
                if os.path.exists(backup):
                    raise BagError(f"{backup} exists (a previous reindex's backup); move it away first", file=file)
                target = file + ".reindex.tmp"
                report = None if progress is None else (lambda offset: progress(file, offset, mcap.size))
                rewritten = _rewrite(mcap, target, compression, report)
        finally:
            mcap.close()
        if rewritten is not None:
            os.replace(file, backup)
            os.replace(target, file)
        mcap = McapFile(file)
        try:
            st = mcap.statistics
            counts = st.channel_message_counts
            records.append(bag_metadata.FileRecord(os.path.basename(file), st.start, st.end, st.message_count))
            for t in _topic_records(mcap, counts):
                known = topics.setdefault(t.name, t)
                if known is not t:
                    known.count += t.count
        finally:
            mcap.close()
        results.append(ReindexedFile(
            file, rewritten is not None, backup if rewritten is not None else None, st.message_count,
            recovery.file_bytes - recovery.readable_bytes if recovery is not None else 0,
            rewritten[1] if rewritten is not None else 0, recovery.reason if recovery is not None else ""))
    if os.path.isdir(path):
        bag_metadata.write(path, bag_metadata.bag_information(list(topics.values()), records))
    return results
