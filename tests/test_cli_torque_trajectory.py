"""`velkin torque` and `velkin trajectory`: the public contract of their options, JSON keys, units and exit codes."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from velkin_core import load_robot
from velkin_core.dynamics import gravity_torques
from velkin_core.statics import joint_torques
from velkin_nodes.cli import main

UR5E_Q = "0.3,-1.2,1.4,-0.5,1.1,0.4"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_torque_json_effort_is_jacobian_transpose_wrench(capsys, frame):
    code, out, err = run_cli(capsys, "torque", "--robot", "ur5e", "--q", UR5E_Q, "--wrench", "1,-2,3,0.1,0.2,-0.3", "--frame", frame, "--json")
    assert code == 0, err
    doc = json.loads(out)
    q = [float(x) for x in UR5E_Q.split(",")]
    expected = joint_torques(load_robot("ur5e"), q, [1, -2, 3, 0.1, 0.2, -0.3], frame)
    assert len(doc["effort"]) == 6
    np.testing.assert_allclose(doc["effort"], expected, atol=1e-12)
    assert doc["joint_names"] == list(load_robot("ur5e").joint_names)


def test_torque_with_gravity_adds_the_gravity_compensation(capsys):
    code, out, _ = run_cli(capsys, "torque", "--robot", "panda", "--q", "0.1,-0.4,0.2,-1.9,0.3,1.6,0.5", "--wrench", "0,0,-5,0,0,0", "--gravity", "--json")
    assert code == 0
    robot, q = load_robot("panda"), [0.1, -0.4, 0.2, -1.9, 0.3, 1.6, 0.5]
    doc = json.loads(out)
    np.testing.assert_allclose(doc["gravity"], gravity_torques(robot, q), atol=1e-12)
    np.testing.assert_allclose(doc["effort"], joint_torques(robot, q, [0, 0, -5, 0, 0, 0]) + gravity_torques(robot, q), atol=1e-12)


def test_torque_gravity_carries_the_gripper_camera_and_sensor_off_the_chain(capsys):
    # Pinocchio's full-tree gravity, the fingers held at 0 (their mimic joint at its offset), is the oracle
    import pinocchio as pin

    path = Path(__file__).parents[1] / "src" / "velkin_core" / "test" / "data" / "arm_with_gripper.urdf"
    q = [0.3, -1.0, 1.2, 0.4, 0.8, -0.5]
    code, out, err = run_cli(capsys, "torque", "--robot", str(path), "--tip", "tool0", "--q", ",".join(map(str, q)), "--gravity", "--json")
    assert code == 0, err
    model = pin.buildModelFromXML(path.read_text())
    Q = np.zeros(model.nq)
    rows = [model.joints[model.getJointId(f"j{i}")].idx_q for i in range(1, 7)]
    Q[rows] = q
    Q[model.joints[model.getJointId("left_finger_inner_joint")].idx_q] = 0.004
    np.testing.assert_allclose(json.loads(out)["gravity"], pin.computeGeneralizedGravity(model, model.createData(), Q)[rows], rtol=0, atol=1e-10)


def test_torque_table_lists_every_joint(capsys):
    code, out, _ = run_cli(capsys, "torque", "--robot", "planar2r", "--q", "0.3,-0.8", "--wrench", "1,2,0,0,0,0")
    assert code == 0
    assert "joint1" in out and "joint2" in out and "effort" in out


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--robot", "scara", "--q", "0.1,0.2,0.05,0.3", "--gravity"], "link1"),  # no inertia in the model
        (["--robot", "ur5e", "--q", UR5E_Q, "--wrench", "1,2,3"], "--wrench"),
        (["--robot", "ur5e", "--q", UR5E_Q, "--wrench", "1,2,3,nan,0,0"], "--wrench"),
        (["--robot", "ur5e", "--q", "0.1,0.2"], "--q"),
    ],
)
def test_torque_bad_input_exits_2_naming_the_field(capsys, argv, field):
    code, _, err = run_cli(capsys, "torque", *argv)
    assert code == 2
    assert field in err


def test_trajectory_reproduces_craigs_example_7_1_in_degrees(capsys):
    code, out, err = run_cli(capsys, "trajectory", "--q0", "15", "--qf", "75", "--duration", "3", "--dt", "0.5", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert {"t", "positions", "velocities", "accelerations"} <= set(doc)
    t = np.array(doc["t"])
    np.testing.assert_allclose(t, np.arange(7) * 0.5)
    q, qd, qdd = (np.array(doc[k])[:, 0] for k in ("positions", "velocities", "accelerations"))
    np.testing.assert_allclose(q, 15 + 20 * t**2 - 40 / 9 * t**3, atol=1e-12)
    np.testing.assert_allclose(qd, 40 * t - 40 / 3 * t**2, atol=1e-12)  # deg/s
    np.testing.assert_allclose(qdd, 40 - 80 / 3 * t, atol=1e-12)  # deg/s^2


@pytest.mark.parametrize("profile", ["cubic", "quintic", "lspb"])
def test_trajectory_profiles_start_and_end_at_rest_on_the_given_points(capsys, profile):
    code, out, _ = run_cli(capsys, "trajectory", "--q0", "10,-20", "--qf", "40,5", "--duration", "2", "--profile", profile, "--json")
    assert code == 0
    doc = json.loads(out)
    np.testing.assert_allclose(doc["positions"][0], [10, -20])
    np.testing.assert_allclose(doc["positions"][-1], [40, 5], atol=1e-12)
    np.testing.assert_allclose(doc["velocities"][0], 0.0, atol=1e-12)
    np.testing.assert_allclose(doc["velocities"][-1], 0.0, atol=1e-9)
    assert doc["t"][-1] == 2.0


def test_trajectory_duration_from_the_robots_velocity_limits(capsys):
    """UR5e: 180 deg/s on every joint; a cubic peaks at 1.5 d / T, so the 90 deg joint sets T = 0.75 s."""
    code, out, _ = run_cli(capsys, "trajectory", "--robot", "ur5e", "--q0", "0,0,0,0,0,0", "--qf", "90,-45,30,0,45,0", "--dt", "0.001", "--json")
    assert code == 0
    doc = json.loads(out)
    assert doc["duration"] == pytest.approx(0.75, rel=1e-9)
    assert doc["joint_names"] == list(load_robot("ur5e").joint_names)
    peak = np.abs(np.array(doc["velocities"])).max(axis=0)
    assert peak.max() <= 180.0 * (1 + 1e-9)
    assert peak[0] == pytest.approx(180.0, rel=1e-5)


def test_trajectory_lspb_from_limits_with_an_acceleration_limit(capsys):
    code, out, _ = run_cli(capsys, "trajectory", "--q0", "0", "--qf", "90", "--profile", "lspb", "--max-velocity", "30", "--max-acceleration", "60", "--json")
    assert code == 0
    assert json.loads(out)["duration"] == pytest.approx(90 / 30 + 30 / 60, rel=1e-12)


def test_trajectory_too_short_names_the_joint(capsys):
    # UR5e at 180 deg/s: 90 deg on wrist_2_joint in 0.5 s peaks at 270 deg/s
    code, _, err = run_cli(capsys, "trajectory", "--robot", "ur5e", "--q0", "0,0,0,0,0,0", "--qf", "0,0,0,0,90,0", "--duration", "0.5")
    assert code == 2 and "too short" in err and "joint 'wrist_2_joint'" in err, err
    code, _, err = run_cli(capsys, "trajectory", "--q0", "0,0", "--qf", "0,90", "--duration", "0.5", "--max-velocity", "100")
    assert code == 2 and "joint 'q2'" in err, err  # the table's column name


def test_trajectory_table_output(capsys):
    code, out, _ = run_cli(capsys, "trajectory", "--q0", "0,0", "--qf", "1,2", "--duration", "1", "--dt", "0.25")
    assert code == 0
    assert len([line for line in out.splitlines() if line.strip().startswith(("0.", "1."))]) == 5
    assert "peak |velocity|" in out


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--q0", "0", "--qf", "1", "--duration", "0"], "duration"),
        (["--q0", "0", "--qf", "1", "--duration", "-1"], "duration"),
        (["--q0", "0", "--qf", "1"], "--duration"),  # no duration and nothing to derive it from
        (["--q0", "0", "--qf", "1", "--duration", "1", "--dt", "0"], "dt"),
        (["--q0", "0,1", "--qf", "1", "--duration", "1"], "--qf"),
        (["--q0", "0,nan", "--qf", "1,1", "--duration", "1"], "--q0"),
        (["--q0", "0", "--qf", "1", "--max-velocity", "-3"], "--max-velocity"),
        (["--q0", "0", "--qf", "90", "--profile", "lspb", "--max-velocity", "30"], "acceleration_limits"),
        (["--robot", "ur5e", "--q0", "0,0", "--qf", "1,1", "--duration", "1"], "--q0"),
        (["--robot", "puma560", "--q0", "0,0,0,0,0,0", "--qf", "1,1,1,1,1,1"], "--duration"),  # no velocity limits published
    ],
)
def test_trajectory_bad_input_exits_2_naming_the_field(capsys, argv, field):
    code, _, err = run_cli(capsys, "trajectory", *argv)
    assert code == 2
    assert field in err and "error" in err


def test_negative_values_parse_as_values(capsys):
    code, out, _ = run_cli(capsys, "trajectory", "--q0", "-10", "--qf", "-40", "--duration", "1", "--json")
    assert code == 0
    assert json.loads(out)["positions"][-1] == [pytest.approx(-40.0)]
    assert math.isclose(json.loads(out)["positions"][0][0], -10.0)


def test_trajectory_jerk_limited_keeps_every_limit_and_ends_exactly_at_rest(capsys):
    limits = ["--max-velocity", "60", "--max-acceleration", "120", "--max-jerk", "600"]
    code, out, err = run_cli(capsys, "trajectory", "--q0", "10,-20", "--qf", "100,5", "--profile", "jerk_limited", "--dt", "0.001",
                             *limits, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert {"profile", "duration", "t", "positions", "velocities", "accelerations"} == set(doc) and doc["profile"] == "jerk_limited"
    t, q, qd, qdd = (np.array(doc[k]) for k in ("t", "positions", "velocities", "accelerations"))
    assert q[-1].tolist() == [100.0, 5.0] and not qd[-1].any() and not qdd[-1].any()  # exactly, at rest
    np.testing.assert_array_equal(q[0], [10.0, -20.0])
    # within ruckig's rounding (velkin_core's test_jerk_limited): 1e-9 relative; jerk from q̈'s change per step
    assert np.abs(qd).max() <= 60 * (1 + 1e-9) and np.abs(qdd).max() <= 120 * (1 + 1e-9)
    assert np.all(np.abs(np.diff(qdd, axis=0)) <= 600 * np.diff(t)[:, None] + 1e-9)
    # time-optimal, all limits reached on the 90 deg joint: T = d / v + v / a + a / j
    assert doc["duration"] == pytest.approx(90 / 60 + 60 / 120 + 120 / 600, rel=1e-12)
    code, out, _ = run_cli(capsys, "trajectory", "--q0", "10,-20", "--qf", "100,5", "--profile", "quintic", *limits[:4], "--json")
    assert code == 0 and doc["duration"] < json.loads(out)["duration"]  # shorter than a quintic within the same v, a


def test_trajectory_jerk_limited_with_a_robots_limits_and_a_table(capsys):
    argv = ["trajectory", "--robot", "ur5e", "--q0", "0,0,0,0,0,0", "--qf", "90,-45,30,0,45,0", "--profile", "jerk_limited",
            "--max-acceleration", "120", "--max-jerk", "600"]
    code, out, err = run_cli(capsys, *argv, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["joint_names"] == list(load_robot("ur5e").joint_names)
    assert np.abs(np.array(doc["velocities"])).max() <= 180.0 * (1 + 1e-9)
    code, out, _ = run_cli(capsys, *argv, "--dt", "0.5")
    assert code == 0 and out.startswith(f"jerk_limited: {doc['duration']:.6g} s") and "peak |acceleration|" in out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--profile", "jerk_limited"], "--max-jerk: required with --profile jerk_limited"),
        (["--profile", "quintic", "--max-jerk", "100", "--duration", "1"], "--max-jerk: only --profile jerk_limited"),
        (["--profile", "jerk_limited", "--max-jerk", "0"], "--max-jerk: limits must be > 0"),
        (["--profile", "jerk_limited", "--max-jerk", "1,2,3"], "--max-jerk: expected 1 or 2 values"),
        (["--profile", "jerk_limited", "--max-jerk", "100", "--duration", "0.1"], "duration: 0.1 s is too short"),
    ],
)
def test_trajectory_jerk_limited_bad_input_exits_2_naming_the_field(capsys, argv, message):
    code, _, err = run_cli(capsys, "trajectory", "--q0", "0,0", "--qf", "90,10", *argv)
    assert code == 2 and message in err, err
