"""bag_reindex: metadata.yaml rebuilt from the files, truncated files rewritten whole, so that
rosbags and the mcap library open what a killed recorder left."""

import os

import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import String

from velkin_msgs_adapters import bag_writer
from velkin_msgs_adapters.bag_errors import BagError
from velkin_msgs_adapters.bag_reader import BagReader
from velkin_msgs_adapters.bag_reindex import reindex
from velkin_msgs_adapters.bag_writer import BagWriter

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
JS = "sensor_msgs/msg/JointState"


def write_bag(path, msgs, **options):
    with BagWriter(path, chunk_interval=None, chunk_size=3000, **options) as bag:
        bag.add_topic("/joint_states", JS)
        bag.add_topic("/names", "std_msgs/msg/String")
        for k, m in enumerate(msgs):
            bag.write("/joint_states", m, 1_000 + 2 * k)
            if k % 3 == 0:
                bag.write("/names", String(data=f"message {k}"), 1_001 + 2 * k)


def raw_messages(path):
    with BagReader(path) as bag:
        return [(topic, t, bytes(data)) for topic, t, data in bag.raw_messages()]


def rosbags_messages(path):
    with Reader(path) as reader:
        got = [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages()]
        assert reader.message_count == len(got)
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        assert [(c.topic, t) for c, t, raw in reader.messages() if reader.deserialize(raw, c.msgtype)] == \
            [(topic, t) for topic, t, _ in got]
    return got


@pytest.mark.parametrize("cut_fraction", [0.3, 0.55, 0.8, 0.97])
def test_a_truncated_recording_opens_in_rosbags_after_reindex(bag_dir, make_joint_states, cut_fraction):
    msgs, _, _ = make_joint_states(400)
    write_bag(bag_dir, msgs)
    (mcap_file,) = bag_dir.glob("*.mcap")
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:int(len(data) * cut_fraction)])  # as SIGKILL leaves it: no summary
    os.remove(bag_dir / "metadata.yaml")
    recovered = raw_messages(bag_dir)
    assert 0 < len(recovered) <= 400 + 134  # all of them when the cut is in the summary
    (result,) = reindex(bag_dir)
    assert result.rewritten and result.messages == len(recovered) and result.reason.startswith("no footer")
    assert os.path.getsize(result.backup) == int(len(data) * cut_fraction)
    with BagReader(bag_dir) as bag:
        assert bag.recovered == []  # a complete file now
    assert raw_messages(bag_dir) == recovered
    assert rosbags_messages(bag_dir) == recovered
    with open(mcap_file, "rb") as f:  # the mcap library validates it too
        assert sum(1 for _ in StreamReader(f, validate_crcs=True).records) > 0
        f.seek(0)
        reader = make_reader(f, validate_crcs=True)
        assert reader.get_summary().statistics.message_count == len(recovered)
        (meta,) = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert yaml.safe_load(meta.metadata["serialized_metadata"])["message_count"] == len(recovered)
        channels = {c.topic: c for c in reader.get_summary().channels.values()}
        assert yaml.safe_load(channels["/joint_states"].metadata["offered_qos_profiles"])[0]["depth"] == 10
    again = reindex(bag_dir)  # complete now: read, not rewritten
    assert not again[0].rewritten and again[0].messages == len(recovered)


def test_reindex_rebuilds_the_metadata_of_a_split_bag(bag_dir, make_joint_states):
    msgs, _, _ = make_joint_states(500)
    write_bag(bag_dir, msgs, max_bag_size=20_000)
    original = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert len(original["relative_file_paths"]) > 2
    os.remove(bag_dir / "metadata.yaml")
    results = reindex(bag_dir)
    assert [r.rewritten for r in results] == [False] * len(original["relative_file_paths"])
    rebuilt = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert rebuilt == original


def test_a_split_file_with_nothing_recoverable_is_left_out(bag_dir, tmp_path, make_joint_states):
    msgs, _, _ = make_joint_states(500)
    write_bag(bag_dir, msgs, max_bag_size=20_000)
    files = sorted(bag_dir.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    files[-1].write_bytes(files[-1].read_bytes()[:200])  # killed right after opening the last file
    os.remove(bag_dir / "metadata.yaml")
    *_, last = reindex(bag_dir)
    assert not last.rewritten and last.messages == 0 and "no complete chunk before byte 200" in last.reason
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert files[-1].name not in info["relative_file_paths"]
    assert len(rosbags_messages(bag_dir)) == info["message_count"] > 0
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "x_0.mcap").write_bytes(files[-1].read_bytes())
    with pytest.raises(BagError, match=r"no complete chunk before byte 200 of .*x_0\.mcap"):
        reindex(alone)
    assert not (alone / "metadata.yaml").exists()


def test_fsync_after_every_written_chunk(bag_dir, make_joint_states, monkeypatch):
    calls = []
    real = os.fsync
    monkeypatch.setattr(bag_writer.os, "fsync", lambda fd: calls.append(fd) or real(fd))
    msgs, _, _ = make_joint_states(300)
    with BagWriter(bag_dir, chunk_interval=None, chunk_size=3000, fsync=True) as bag:
        bag.add_topic("/joint_states", JS)
        for k, m in enumerate(msgs):
            bag.write("/joint_states", m, k)
        during = len(calls)
    with open(next(bag_dir.glob("*.mcap")), "rb") as f:
        chunks = make_reader(f).get_summary().statistics.chunk_count
    assert during >= chunks - 1 > 3  # every chunk closed while writing (the last one at close)
    assert len(calls) > during  # and the closed file
    calls.clear()
    write_bag(bag_dir.parent / "no_fsync", msgs)
    assert calls == []
    assert len(raw_messages(bag_dir)) == 300


def test_a_single_truncated_file_is_repaired_in_place(bag_dir, tmp_path, make_joint_states):
    msgs, _, _ = make_joint_states(300)
    write_bag(bag_dir, msgs)
    (mcap_file,) = bag_dir.glob("*.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(mcap_file.read_bytes()[:len(mcap_file.read_bytes()) // 2])
    recovered = raw_messages(cut)
    (result,) = reindex(cut)
    assert result.rewritten and result.backup == str(cut) + ".orig" and result.messages == len(recovered)
    assert raw_messages(cut) == recovered and not (tmp_path / "metadata.yaml").exists()
    with open(cut, "rb") as f:
        assert make_reader(f, validate_crcs=True).get_summary().statistics.message_count == len(recovered)
    with pytest.raises(BagError, match="cut.mcap.orig exists"):  # a second repair never overwrites the backup
        cut.write_bytes(open(str(cut) + ".orig", "rb").read())
        reindex(cut)
