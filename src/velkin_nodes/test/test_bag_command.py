"""`velkin bag info | reindex`: ros2 bag info's facts for any bag, and a SIGKILLed bag_recorder's
bag opened by rosbags after `velkin bag reindex`."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from velkin_msgs_adapters.bag_reader import BagReader
from velkin_nodes.cli import main

SAMPLE = Path(__file__).resolve().parents[3] / "bags" / "sample_ur5e"
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def velkin(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_info_prints_what_ros2_bag_info_prints(capsys):
    code, out, _ = velkin(capsys, "bag", "info", str(SAMPLE))
    assert code == 0
    lines = out.splitlines()
    assert lines[0] == "Files:             sample_ur5e_0.mcap"
    assert "Duration:          2.990000000s" in lines
    assert "Start:             2023-11-14T22:13:20.000000000Z (1700000000.000000000)" in lines
    assert "Messages:          450" in lines
    assert ("Topic information: Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 300 | "
            "Serialization Format: cdr | QoS: reliable/volatile/keep_last 10") in lines


def test_info_json_on_a_directory_and_on_a_single_file(capsys, tmp_path):
    code, out, _ = velkin(capsys, "bag", "info", str(SAMPLE), "--json")
    assert code == 0
    info = json.loads(out)
    assert info["metadata_yaml"] is True and info["message_count"] == 450
    assert info["end"]["ns"] - info["start"]["ns"] == 2_990_000_000
    assert {t["name"]: (t["type"], t["count"]) for t in info["topics"]} == {
        "/joint_states": ("sensor_msgs/msg/JointState", 300), "/wrench": ("geometry_msgs/msg/WrenchStamped", 150)}
    wrench = next(t for t in info["topics"] if t["name"] == "/wrench")
    assert wrench["serialization_format"] == "cdr" and wrench["offered_qos_profiles"][0]["history"] == "keep_last"
    assert wrench["type_description_hash"].startswith("RIHS01_")
    (mcap_file,) = SAMPLE.glob("*.mcap")
    bare = tmp_path / "bare"
    bare.mkdir()
    (bare / mcap_file.name).write_bytes(mcap_file.read_bytes())  # a directory without metadata.yaml
    for source in (mcap_file, bare):
        code, out, _ = velkin(capsys, "bag", "info", str(source), "--json")
        other = json.loads(out)
        assert code == 0 and other["metadata_yaml"] is False
        assert (other["topics"], other["message_count"], other["start"]) == (info["topics"], 450, info["start"])


@pytest.mark.parametrize("argv, pattern", [
    (["info", "/nonexistent/bag"], r"velkin bag: error: /nonexistent/bag: no such bag directory or file"),
    (["reindex", "/nonexistent/bag"], r"velkin bag: error: /nonexistent/bag: no such bag directory or file"),
])
def test_errors_are_one_line_and_exit_2(capsys, argv, pattern):
    code, out, err = velkin(capsys, "bag", *argv)
    assert code == 2 and out == "" and len(err.splitlines()) == 1
    assert err.startswith(pattern.replace("\\", ""))


def test_a_garbage_file_is_one_line_too(capsys, tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\x01" + (5).to_bytes(8, "little"))
    for command in ("info", "reindex"):
        code, _, err = velkin(capsys, "bag", command, str(junk))
        assert code == 2 and len(err.splitlines()) == 1 and "junk.mcap" in err


PUBLISHER = """
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("counter")
pub = node.create_publisher(String, "/counter", 10)
k = 0
while True:
    pub.publish(String(data=str(k)))
    k += 1
    time.sleep(0.005)
"""


def test_a_sigkilled_recorder_bag_opens_in_rosbags_after_reindex(tmp_path, ros_domain_id, capsys):
    exe = Path(sys.executable).with_name("bag_recorder")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "velkin_nodes.bag_recorder"]
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))
    output = tmp_path / "bag"
    publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER], env=env)
    recorder = subprocess.Popen(cmd + ["--ros-args", "-p", f"output:={output}", "-p", "topics:=[/counter]",
                                       "-p", "fsync:=true"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120  # against a hang only
        while time.monotonic() < deadline:  # until a chunk of /counter messages is in the file
            time.sleep(0.5)
            try:
                with BagReader(output) as bag:
                    if bag.topics.get("/counter", (None, 0))[1] > 50:
                        break
            except Exception:  # not created yet, or no complete chunk yet
                continue
        time.sleep(0.7)
    finally:
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=60)
        publisher.kill()
        publisher.wait(timeout=60)
    assert recorder.returncode == -9 and not (output / "metadata.yaml").exists()
    with pytest.raises(FileNotFoundError, match="metadata"):  # what rosbags says of the killed recording
        with Reader(output):
            pass
    with BagReader(output) as bag:
        recovered = [(t, bytes(d)) for _, t, d in bag.raw_messages("/counter")]
    assert len(recovered) > 50
    code, out, _ = velkin(capsys, "bag", "reindex", str(output))
    assert code == 0 and "rewritten with" in out and f"wrote {output / 'metadata.yaml'}" in out
    info = yaml.safe_load((output / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == len(recovered)
    with Reader(output) as reader:
        got = [(t, bytes(raw)) for c, t, raw in reader.messages() if c.topic == "/counter"]
    assert got == recovered
    with AnyReader([output], default_typestore=TYPESTORE) as reader:
        values = [int(reader.deserialize(raw, c.msgtype).data) for c, _, raw in reader.messages() if c.topic == "/counter"]
    assert len(values) == len(recovered) and values == sorted(values)


def test_analyze_goes_on_past_a_corrupt_zstd_frame(capsys, tmp_path):
    from mcap.reader import make_reader

    from velkin_msgs_adapters.bag_writer import BagWriter

    bag = tmp_path / "bag"
    with BagReader(SAMPLE) as sample, BagWriter(bag, chunk_interval=None, chunk_size=4000) as out:
        out.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for topic, t, msg in sample.messages("/joint_states"):
            out.write(topic, msg, t)
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        bad = make_reader(f).get_summary().chunk_indexes[3]
    raw = bytearray(mcap_file.read_bytes())
    frame = bad.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len("zstd") + 8
    assert raw[frame:frame + 4] == b"\x28\xb5\x2f\xfd"
    raw[frame + 4:frame + 12] = b"\xff" * 8  # 8 bytes flipped in the frame header
    mcap_file.write_bytes(bytes(raw))
    code, out, err = velkin(capsys, "analyze", str(bag), "--robot", "ur5e", "--json", "--quiet")
    assert code == 0, err
    info = json.loads(out)
    assert 0 < info["skipped_messages"] < 300 and info["samples"] == 300 - info["skipped_messages"]
    assert f"offset {bad.chunk_start_offset}: chunk: zstd decompression failed" in info["skipped"][0]
