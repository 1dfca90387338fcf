"""`velkin fk`: the pose of the tool or of a named frame, its JSON keys and its errors."""

import json

import numpy as np

from velkin_core import fk, load_robot
from velkin_nodes.cli import main

Q = "-0.5,1.2,0.3,0,1,0"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_is_the_core_pose_of_the_tool(capsys):
    code, out, err = run_cli(capsys, "fk", "--robot", "ur5e", "--q", Q, "--json")
    assert code == 0, err
    doc = json.loads(out)
    robot = load_robot("ur5e")
    assert set(doc) == {"robot", "joint_names", "q", "link", "pose"}
    assert doc["robot"] == robot.name and doc["joint_names"] == list(robot.joint_names) and doc["link"] == robot.tip
    assert np.array_equal(doc["pose"], fk(robot, np.array([-0.5, 1.2, 0.3, 0, 1, 0])))


def test_link_selects_the_frame_and_tip_the_chain(capsys):
    q = [0.1, -0.4, 0.2, -1.9, 0.3, 1.6, 0.5]
    robot = load_robot("panda")
    link = robot.joints[3].link
    _, out, _ = run_cli(capsys, "fk", "--robot", "panda", "--q", ",".join(map(str, q)), "--link", link, "--json")
    assert np.array_equal(json.loads(out)["pose"], fk(robot, q, link))
    short = load_robot("ur5e", tip="wrist_1_link")
    code, out, _ = run_cli(capsys, "fk", "--robot", "ur5e", "--tip", "wrist_1_link", "--q", "0.1,0.2,0.3,0.4", "--json")
    assert code == 0 and np.array_equal(json.loads(out)["pose"], fk(short, [0.1, 0.2, 0.3, 0.4]))


def test_the_table_shows_the_pose_and_its_origin(capsys):
    code, out, _ = run_cli(capsys, "fk", "--robot", "ur5e", "--q", Q)
    T = fk(load_robot("ur5e"), np.array([-0.5, 1.2, 0.3, 0, 1, 0]))
    assert code == 0 and "pose of 'tool0'" in out
    assert ("origin (m): " + ", ".join(f"{v:.6g}" for v in T[:3, 3])) in out


def test_a_bad_link_or_q_exits_2_naming_the_option(capsys):
    code, out, err = run_cli(capsys, "fk", "--robot", "ur5e", "--q", Q, "--link", "no_such_link")
    assert code == 2 and out == "" and err.startswith("velkin fk: error: --link: 'no_such_link'") and "tool0" in err
    code, out, err = run_cli(capsys, "fk", "--robot", "ur5e", "--q", "1,2")
    assert code == 2 and out == "" and "--q: expected 6 values" in err
