"""`velkin analyze` on bags written by rosbags (not by velkin): ground truth, the contract's keys, report files,
and bad bags."""

import io
import json
import os
import struct

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from velkin_core import jacobian, load_robot
from velkin_core.statics import joint_torques
from velkin_nodes.cli import main
from velkin_nodes.analysis.bag import prefetched

TS = get_typestore(Stores.ROS2_JAZZY)
JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH = "geometry_msgs/msg/WrenchStamped"
UR5E = load_robot("ur5e")
NAMES = list(UR5E.joint_names)
T0_NS = 1_700_000_123_456_789_000  # first header stamp: times in the output are relative to it
LATENCY_NS = 3_000_000  # log time = header stamp + 3 to 3.6 ms (jitter): the output must follow the stamps
JSON_KEYS = {
    "samples",
    "duration",
    "manipulability_min",
    "t_manipulability_min",
    "condition_number_max",
    "near_singular_intervals",
    "joint_velocity_max",
}


def wrist_trajectory(N=1500, T=3.0):
    """UR5e with q5 (wrist_2) crossing 0 off-sample (-0.35 .. 0.45 rad) while the shoulder turns a little."""
    t_ns = T0_NS + np.round(np.linspace(0.0, T, N) * 1e9).astype(np.int64)
    t = (t_ns - T0_NS) / 1e9
    q = np.tile([0.3, -1.2, 1.1, -0.6, 0.0, 0.4], (N, 1))
    q[:, 4] = np.linspace(-0.35, 0.45, N)
    q[:, 0] += 0.1 * np.sin(t)
    qdot = np.zeros_like(q)
    qdot[:, 4] = 0.8 / T
    qdot[:, 0] = 0.1 * np.cos(t)
    return t_ns, t, q, qdot


def stamp(ns):
    return TS.types["builtin_interfaces/msg/Time"](sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def joint_state(ns, names, position, velocity=(), effort=()):
    header = TS.types["std_msgs/msg/Header"](stamp=stamp(ns), frame_id="")
    arr = lambda v: np.asarray(v, dtype=np.float64)  # noqa: E731
    return TS.types[JOINT_STATE](
        header=header, name=list(names), position=arr(position), velocity=arr(velocity), effort=arr(effort)
    )


def write_bag(path, topics):
    """A rosbags MCAP bag; topics: {name: (type, [(header stamp ns, message), ...])}, log time = stamp + latency."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for name, (msgtype, messages) in topics.items():
            conn = w.add_connection(name, msgtype, typestore=TS)
            for k, (ns, msg) in enumerate(messages):
                w.write(conn, int(ns) + LATENCY_NS + (k % 7) * 100_000, TS.serialize_cdr(msg, msgtype))
    return path


def wrist_bag(path, names=NAMES, with_velocity=True, extra=None, N=1500):
    """The wrist trajectory as JointStates listing ``names`` (robot joints in any order, plus ``extra`` joints)."""
    t_ns, _, q, qdot = wrist_trajectory(N)
    cols = [NAMES.index(n) if n in NAMES else None for n in names]

    def row(x, i):
        return [x[i, c] if c is not None else 0.05 * i for c in cols]

    messages = [
        (t_ns[i], joint_state(t_ns[i], names, row(q, i), row(qdot, i) if with_velocity else ())) for i in range(N)
    ]
    topics = {"/joint_states": (JOINT_STATE, messages)}
    topics.update(extra or {})
    return write_bag(path, topics)


def run(capsys, *argv):
    code = main(["analyze", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def analyse_json(capsys, bag, *extra):
    code, out, err = run(capsys, bag, "--robot", "ur5e", "--json", *extra)
    assert code == 0, err
    return json.loads(out)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {"wrist": wrist_bag(root / "wrist"), "root": root}


def ground_truth(threshold=0.05):
    _, t, q, _ = wrist_trajectory()
    s = np.array([np.linalg.svd(jacobian(UR5E, qi), compute_uv=False) for qi in q])
    below = np.flatnonzero(s[:, -1] < threshold)
    return t, q, s, below


def test_wrist_singularity_matches_ground_truth(capsys, bags):
    d = analyse_json(capsys, bags["wrist"])
    assert JSON_KEYS <= set(d)
    t, q, s, below = ground_truth()
    w = np.prod(s, axis=1)
    k = int(np.argmin(w))
    assert k == int(np.argmin(np.abs(q[:, 4])))  # the minimum is at the sample nearest q5 = 0
    assert d["t_manipulability_min"] == pytest.approx(t[k], abs=1e-9)
    assert d["manipulability_min"] == pytest.approx(w[k], rel=1e-6)
    assert d["condition_number_max"] == pytest.approx((s[:, 0] / s[:, -1]).max(), rel=1e-6)
    assert np.all(np.diff(below) == 1)
    np.testing.assert_allclose(d["near_singular_intervals"], [[t[below[0]], t[below[-1]]]], atol=1e-9)
    assert d["near_singular_events"][0]["class"] == "wrist"
    assert d["samples"] == len(t) and d["duration"] == pytest.approx(3.0, abs=1e-9)
    assert d["joint_velocity_max"] == pytest.approx(dict(zip(NAMES, [0.1, 0, 0, 0, 0.8 / 3.0, 0])), abs=1e-9)
    assert d["velocity_source"] == {"messages": len(t), "differentiated": 0}
    assert d["time_base"] == "header stamp"


def test_sigma_threshold_option_moves_the_interval(capsys, bags):
    d = analyse_json(capsys, bags["wrist"], "--sigma-threshold", "0.02")
    t, _, _, below = ground_truth(0.02)
    np.testing.assert_allclose(d["near_singular_intervals"], [[t[below[0]], t[below[-1]]]], atol=1e-9)


def test_extra_joints_in_another_order(capsys, bags):
    names = ["gripper_finger", *reversed(NAMES), "other_arm_joint"]
    d = analyse_json(capsys, wrist_bag(bags["root"] / "shuffled", names=names))
    reference = analyse_json(capsys, bags["wrist"])
    for key in (
        "samples",
        "t_manipulability_min",
        "manipulability_min",
        "near_singular_intervals",
        "joint_velocity_max",
        "joint_position_max",
    ):
        assert d[key] == reference[key], key


def test_bag_without_velocities_differentiates(capsys, bags):
    d = analyse_json(capsys, wrist_bag(bags["root"] / "novel", with_velocity=False))
    assert d["velocity_source"] == {"messages": 0, "differentiated": 1500}
    assert d["joint_velocity_max"]["wrist_2_joint"] == pytest.approx(0.8 / 3.0, rel=1e-6)
    assert d["joint_velocity_max"]["shoulder_pan_joint"] == pytest.approx(0.1, rel=1e-4)
    t, _, _, below = ground_truth()
    np.testing.assert_allclose(d["near_singular_intervals"], [[t[below[0]], t[below[-1]]]], atol=1e-9)


def test_truncated_bag_analyses_what_is_readable_and_says_what_was_lost(capsys, tmp_path):
    bag = wrist_bag(tmp_path / "cut", N=20000)
    mcap = next(p for p in bag.iterdir() if p.suffix == ".mcap")
    size = mcap.stat().st_size
    os.truncate(mcap, int(size * 0.6))
    d = analyse_json(capsys, bag)
    assert 0 < d["samples"] < 20000
    assert d["recovered"] and "recovered" in d["recovered"][0]
    assert 0 < d["lost_bytes"] <= size * 0.4
    code, out, _ = run(capsys, bag, "--robot", "ur5e")
    assert code == 0 and "recovered:" in out and f"{d['samples']} samples" in out


def test_zero_header_stamps_fall_back_to_log_times(capsys, tmp_path):
    t_ns, _, q, qdot = wrist_trajectory(300)
    messages = [(ns, joint_state(0, NAMES, qi, qdi)) for ns, qi, qdi in zip(t_ns, q, qdot)]
    d = analyse_json(capsys, write_bag(tmp_path / "nostamp", {"/joint_states": (JOINT_STATE, messages)}))
    assert d["time_base"].startswith("log time") and d["samples"] == 300
    assert d["duration"] == pytest.approx(3.0, abs=1e-3)  # log times carry up to 0.6 ms of jitter


def test_no_joint_state_topic_lists_topics_and_types(capsys, tmp_path):
    msg = TS.types["std_msgs/msg/String"](data="hello")
    bag = write_bag(tmp_path / "nojs", {"/chatter": ("std_msgs/msg/String", [(T0_NS, msg)])})
    code, _, err = run(capsys, bag, "--robot", "ur5e")
    assert code == 2
    assert "no sensor_msgs/msg/JointState topic" in err and "/chatter" in err and "std_msgs/msg/String" in err


def test_joint_names_that_do_not_match_list_both(capsys, tmp_path):
    names = ["j1", "j2", "j3", "j4", "j5", "j6"]
    bag = write_bag(
        tmp_path / "names", {"/joint_states": (JOINT_STATE, [(T0_NS, joint_state(T0_NS, names, np.zeros(6)))])}
    )
    code, _, err = run(capsys, bag, "--robot", "ur5e")
    assert code == 2
    assert all(n in err for n in names) and all(n in err for n in NAMES)


def test_several_joint_state_topics_need_joint_topic(capsys, bags):
    t_ns, _, q, _ = wrist_trajectory(200)
    other = [(ns, joint_state(ns, ["finger"], [0.01])) for ns in t_ns]
    bag = wrist_bag(bags["root"] / "two", extra={"/gripper/joint_states": (JOINT_STATE, other)})
    code, _, err = run(capsys, bag, "--robot", "ur5e")
    assert code == 2 and "/joint_states" in err and "/gripper/joint_states" in err
    d = analyse_json(capsys, bag, "--joint-topic", "/joint_states")
    assert d["samples"] == 1500 and d["joint_topic"] == "/joint_states"


def test_wrench_topic_gives_joint_torques(capsys, tmp_path):
    t_ns, _, q, _ = wrist_trajectory(300)
    F = np.array([5.0, -2.0, 12.0, 0.3, -0.1, 0.2])
    Header, Wrench, Vector3 = (
        TS.types["std_msgs/msg/Header"],
        TS.types["geometry_msgs/msg/Wrench"],
        TS.types["geometry_msgs/msg/Vector3"],
    )
    wrenches = [
        (
            ns,
            TS.types[WRENCH](
                header=Header(stamp=stamp(ns), frame_id="tool0"),
                wrench=Wrench(force=Vector3(x=F[0], y=F[1], z=F[2]), torque=Vector3(x=F[3], y=F[4], z=F[5])),
            ),
        )
        for ns in t_ns[::10]
    ]
    bag = wrist_bag(tmp_path / "wrench", N=300, extra={"/ft": (WRENCH, wrenches)})
    d = analyse_json(capsys, bag)
    assert d["wrench_topic"] == "/ft" and d["wrench_frame"] == "tool" and d["wrench_samples"] == 300
    expected = np.abs([joint_torques(UR5E, qi, F, frame="tool") for qi in q]).max(axis=0)
    np.testing.assert_allclose(list(d["wrench_torque_max"].values()), expected, rtol=1e-9)


def read_png_size(path):
    """(width, height) from a PNG's signature and IHDR chunk; fails on anything else."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_out_writes_report_and_valid_pngs(capsys, bags, tmp_path):
    out_dir = tmp_path / "report"
    code, out, err = run(capsys, bags["wrist"], "--robot", "ur5e", "--out", out_dir)
    assert code == 0, err
    report = (out_dir / "report.md").read_text()
    assert (
        "## Singularities" in report
        and "wrist" in report
        and "![manipulability and σmin over time](singularity.png)" in report
    )
    for name in ("singularity.png", "joints.png", "tool_path.png"):
        w, h = read_png_size(out_dir / name)
        assert w > 300 and h > 300
        assert f"({name})" in report
    assert "report:" in out


def test_progress_bar_only_on_a_terminal(capsys, bags, monkeypatch):
    _, _, err = run(capsys, bags["wrist"], "--robot", "ur5e")
    assert err == ""  # stderr is not a terminal under pytest

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for quiet, expect in ((False, True), (True, False)):
        fake = Terminal()
        monkeypatch.setattr("sys.stderr", fake)
        assert main(["analyze", str(bags["wrist"]), "--robot", "ur5e", *(["--quiet"] if quiet else [])]) == 0
        assert ("analyze [" in fake.getvalue() and "1500/1500" in fake.getvalue()) == expect
    capsys.readouterr()


def test_readable_summary(capsys, bags):
    code, out, _ = run(capsys, bags["wrist"], "--robot", "ur5e")
    assert code == 0
    assert (
        "1500 samples over 3.000 s" in out
        and "near-singular intervals (sigma_min < 0.05): 1" in out
        and "(wrist)" in out
    )


BAGS = os.path.join(os.path.dirname(__file__), "..", "bags")


def test_sample_bag_with_wrenches(capsys):
    """bags/sample_ur5e (velkin's BagWriter): 3 s at 100 Hz with efforts, and a WrenchStamped topic in tool0."""
    d = analyse_json(capsys, os.path.join(BAGS, "sample_ur5e"))
    assert d["samples"] == 300 and d["duration"] == pytest.approx(2.99, abs=1e-9)
    # the first wrench is stamped 0.5 ms after the first JointState: that sample has none to hold
    assert d["wrench_topic"] == "/wrench" and d["wrench_frame"] == "tool" and d["wrench_samples"] == 299
    assert d["effort_samples"] == 300 and set(d["joint_effort_max"]) == set(NAMES)
    assert d["near_singular_intervals"] == [] and d["manipulability_min"] > 0


def test_demo_bag(capsys):
    demo = os.path.join(BAGS, "demo")
    if not os.path.isdir(demo) or not os.listdir(demo):
        pytest.skip("bags/demo/ is written by `make demo`")
    d = analyse_json(capsys, demo, "--joint-topic", "/joint_states")  # the demo bag has five JointState topics
    assert d["samples"] > 0 and JSON_KEYS <= set(d)


def test_bad_bag_path_and_bad_option(capsys, tmp_path, bags):
    code, _, err = run(capsys, tmp_path / "missing", "--robot", "ur5e")
    assert code == 2 and "missing" in err
    code, _, err = run(capsys, bags["wrist"], "--robot", "ur5e", "--sigma-threshold", "-1")
    assert code == 2 and "sigma_threshold" in err


def test_prefetched_keeps_order_raises_the_producers_error_and_stops_early():
    assert list(prefetched(iter(range(10)))) == list(range(10))

    def failing():
        yield 1
        raise ValueError("bad chunk")

    with pytest.raises(ValueError, match="bad chunk"):
        list(prefetched(failing()))
    produced = []

    def endless():
        k = 0
        while True:
            produced.append(k)
            yield k
            k += 1

    for item in prefetched(endless(), depth=2):
        if item == 3:
            break
    assert len(produced) <= 3 + 1 + 2 + 1  # at most depth items ahead, plus one being put
