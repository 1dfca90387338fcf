"""Start-up parameters (-p, --params-file) get the same checks as run-time changes; a refused one stops the node.

Each refused case runs the node's executable as a process: exit status 2, no traceback, and stderr is one line
naming the parameter and the value (and, for a type or range error, what was expected). The accepted
conversions (an integer for a double, an integer list for a list of doubles, a number for `damping`) and the
run-time side of the model-dependent checks run in-process.
"""
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from rclpy.parameter import Parameter

from velkin_nodes.twist_resolver import TwistResolver
from velkin_nodes.wrench_to_torque import WrenchToTorque

UR5E = ["-p", "robot:=ur5e"]
# s: a process still running after this ran instead of refusing (a refusal takes ~1 s; a loaded 2-core machine beside
# other ROS traffic has been seen to need 20)
RUN_LIMIT = 90

# (node, ros arguments, parameter named, text the message must contain)
REFUSED = [
    ("twist_resolver", [*UR5E, "-p", "stop_time:=abc"], "stop_time", ["'abc'", "a number in [0.0, 10.0]"]),
    ("twist_resolver", [*UR5E, "-p", "command_timeout:=abc"], "command_timeout", ["'abc'", "a number"]),
    ("twist_resolver", [*UR5E, "-p", "max_linear_speed:=abc"], "max_linear_speed", ["'abc'", "a number"]),
    ("twist_resolver", [*UR5E, "-p", "rate:=fast"], "rate", ["'fast'", "a number in [1.0, 5000.0]"]),
    ("twist_resolver", [*UR5E, "-p", "velocity_scale:=abc"], "velocity_scale", ["'abc'", "a number in [0.01, 1.0]"]),
    ("twist_resolver", [*UR5E, "-p", "rate:=1e9"], "rate", ["1000000000.0", "out of range", "[1.0, 5000.0]"]),
    ("twist_resolver", [*UR5E, "-p", "velocity_scale:=0"], "velocity_scale", ["0.0", "out of range"]),
    ("twist_resolver", [*UR5E, "-p", "integrate:=maybe"], "integrate", ["'maybe'", "true or false"]),
    ("twist_resolver", [*UR5E, "-p", "publish_on_command:=3"], "publish_on_command", ["3", "true or false"]),
    ("twist_resolver", [*UR5E, "-p", "initial_positions:=[a,b]"], "initial_positions", ["['a', 'b']", "a list of numbers"]),
    ("twist_resolver", [*UR5E, "-p", "max_joint_velocity:=[1,2]"], "max_joint_velocity", ["[1.0, 2.0]", "expected 6 values"]),
    ("twist_resolver", [*UR5E, "-p", "max_joint_velocity:=abc"], "max_joint_velocity", ["'abc'", "a list of numbers"]),
    ("twist_resolver", [*UR5E, "-p", "task:=[vx,foo]"], "task", ["foo"]),
    ("twist_resolver", [*UR5E, "-p", "damping:=-1"], "damping", ["'-1'", "number >= 0"]),
    ("twist_resolver", [*UR5E, "-p", "unstamped_frame:=nowhere"], "unstamped_frame", ["'nowhere'", "not a frame"]),
    ("twist_resolver", ["-p", "robot:=ur6"], "robot", ["'ur6'", "not a built-in robot"]),
    ("jacobian_server", [*UR5E, "-p", "tip_link:=nowhere"], "robot", ["tip_link='nowhere'", "nowhere"]),
    ("jacobian_server", [*UR5E, "-p", "frame:=world"], "frame", ["'world'", "['base', 'tool', 'space']"]),
    ("twist_resolver", [*UR5E, "-p", "robot_description_updates:=sometimes"], "robot_description_updates",
     ["'sometimes'", "when_idle", "never", "always"]),
    ("jacobian_server", [*UR5E, "-p", "sigma_min_warn:=abc"], "sigma_min_warn", ["'abc'", "a number"]),
    ("jacobian_server", [*UR5E, "-p", "sigma_min_error:=0.1"], "sigma_min_error", ["0.1", "sigma_min_warn"]),
    ("jacobian_server", [*UR5E, "-p", "condition_warn:=0.5"], "condition_warn", ["0.5", "out of range"]),
    ("wrench_to_torque", ["-p", "robot:=elbow", "-p", "gravity_compensation:=true"], "gravity_compensation", ["True", "inertial"]),
    ("wrench_to_torque", [*UR5E, "-p", "gravity:=[0.0,9.81]"], "gravity", ["[0.0, 9.81]", "3 values"]),
    ("wrench_to_torque", [*UR5E, "-p", "wrench_timeout:=abc"], "wrench_timeout", ["'abc'", "a number"]),
    ("trajectory_generator", [*UR5E, "-p", "profile:=bang"], "profile", ["'bang'", "cubic"]),
    ("trajectory_generator", [*UR5E, "-p", "duration:=-1"], "duration", ["-1.0", "out of range"]),
    ("trajectory_generator", [*UR5E, "-p", "rate:=[1,2]"], "rate", ["[1, 2]", "a number"]),
    ("trajectory_generator", [*UR5E, "-p", "max_jerk:=0"], "max_jerk", ["0.0", "out of range", "[0.001, 100000.0]"]),
    ("trajectory_generator", [*UR5E, "-p", "max_jerk:=-10"], "max_jerk", ["-10.0", "out of range"]),
    ("trajectory_generator", [*UR5E, "-p", "max_jerk:=abc"], "max_jerk", ["'abc'", "a number in [0.001, 100000.0]"]),
    ("bag_recorder", ["-p", "max_bag_size:=1.5"], "max_bag_size", ["1.5", "an integer"]),
    ("bag_recorder", ["-p", "compression:=gzip"], "compression", ["'gzip'", "zstd"]),
    ("sim_arm", [*UR5E, "-p", "command_interface:=torque"], "command_interface", ["'torque'", "['velocity', 'position', 'effort', 'trajectory']"]),
    ("sim_arm", [*UR5E, "-p", "servo_bandwidth:=100.0"], "physics_rate", ["servo_bandwidth 100.0 Hz needs physics_rate >= 2000"]),
    ("sim_arm", [*UR5E, "-p", "initial_positions:=[0.0,1.0]"], "initial_positions", ["[0.0, 1.0]", "expected 6 values"]),
    ("sim_arm", [*UR5E, "-p", "initial_positions:=[0,0,0,0,0,7]"], "initial_positions", ["'wrist_3_joint' at 7.0 is beyond its limits"]),
    ("sim_arm", [*UR5E, "-p", "p_gains:=[1.0,-1.0,1.0,1.0,1.0,1.0]"], "p_gains", [">= 0"]),
    ("sim_arm", [*UR5E, "-p", "gravity:=[0.0,9.81]"], "gravity", ["3 values"]),
    # Models that cannot be simulated: without inertia; one MuJoCo's URDF compiler reads otherwise than velkin.
    ("sim_arm", ["-p", "robot:=elbow"], "robot", ["'elbow'", "cannot simulate the robot", "no inertial parameters"]),
    ("sim_arm", ["-p", "robot:=ur5e_without_wrist_3_limits.urdf"], "robot",  # the fixture's file, in the cwd
     ["cannot simulate the robot", "disagree: joint 'wrist_3_joint': position limits [0, 0] in velkin's model, none in MuJoCo's"]),
]

# (node, parameters file body, parameter named, text the message must contain)
REFUSED_FROM_FILE = [
    ("twist_resolver", "robot: ur5e\n    stop_time: abc", "stop_time", ["'abc'", "a number"]),
    ("jacobian_server", "robot: ur5e\n    visualization_period: -1.0", "visualization_period", ["-1.0", "out of range"]),
    ("wrench_to_torque", "robot: elbow\n    gravity_compensation: true", "gravity_compensation", ["inertial"]),
    ("trajectory_generator", "robot: ur5e\n    profile: jerk_limited\n    max_jerk: 0.0", "max_jerk", ["0.0", "out of range"]),
    ("twist_resolver", "robot: ur5e\n    integrate: true\n    initial_positions: [0, 1]", "initial_positions", ["expected 6 values"]),
]


def command(node):
    exe = Path(sys.executable).with_name(node)
    return [str(exe)] if exe.exists() else [sys.executable, "-m", f"velkin_nodes.{node}"]


def run_all(cases, tmp_path, ros_domain_id):
    """Run the node processes (a few at a time); [(returncode, stderr)] in case order."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain_id))

    def run(k_case):
        k, (node, args) = k_case
        cmd = command(node) + ["--ros-args", "-r", f"__ns:=/t{os.getpid()}_startup_{k}", *args]
        try:
            proc = subprocess.run(cmd, env=env, cwd=tmp_path, capture_output=True, text=True, timeout=RUN_LIMIT)
        except subprocess.TimeoutExpired as e:  # it ran instead of refusing its parameters
            return None, (e.stderr or b"").decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
        return proc.returncode, proc.stderr

    with ThreadPoolExecutor(4) as pool:
        return list(pool.map(run, enumerate(cases)))


def assert_refused(result, node, name, texts):
    rc, stderr = result
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert rc == 2, (rc, stderr)
    assert "Traceback" not in stderr, stderr
    assert len(lines) == 1, stderr
    assert lines[0].startswith(f"{node}: error: parameter {name}="), lines[0]
    for text in texts:
        assert text in lines[0], (text, lines[0])


def test_refused_at_start_one_line_exit_2(tmp_path, ros_domain_id, ur5e_without_wrist_3_limits):
    results = run_all([(node, args) for node, args, _, _ in REFUSED], tmp_path, ros_domain_id)
    failures = []
    for (node, args, name, texts), result in zip(REFUSED, results):
        try:
            assert_refused(result, node, name, texts)
        except AssertionError as e:
            failures.append(f"{node} {' '.join(args)}: {e}")
    assert not failures, "\n".join(failures)


def test_refused_from_a_params_file(tmp_path, ros_domain_id):
    cases = []
    for k, (node, body, _, _) in enumerate(REFUSED_FROM_FILE):
        path = tmp_path / f"params{k}.yaml"
        path.write_text(f"/**:\n  ros__parameters:\n    {body}\n")
        cases.append((node, ["--params-file", str(path)]))
    results = run_all(cases, tmp_path, ros_domain_id)
    for (node, _, name, texts), result in zip(REFUSED_FROM_FILE, results):
        assert_refused(result, node, name, texts)


def test_unparsable_override_one_line_exit_2(tmp_path, ros_domain_id):
    """A -p value rcl itself cannot parse (a list of mixed types) fails in rclpy.init: the same one line."""
    ((rc, stderr),) = run_all([("twist_resolver", [*UR5E, "-p", "max_joint_velocity:=[1.0,2]"])], tmp_path, ros_domain_id)
    assert rc == 2 and "Traceback" not in stderr, stderr
    assert [line for line in stderr.splitlines() if line.startswith("twist_resolver: error:")], stderr
    assert "max_joint_velocity" in stderr


def test_integers_taken_as_doubles_and_numbers_as_damping(harness):
    node = harness.start(TwistResolver, robot="ur5e", integrate=True, initial_positions=[0, -1, 1, 0, 1, 0], rate=200,
                         max_joint_velocity=[1, 2, 3, 1, 1, 1], damping=0.01)
    assert node.p.initial_positions == [0.0, -1.0, 1.0, 0.0, 1.0, 0.0]
    assert node.get_parameter("initial_positions").type_ == Parameter.Type.DOUBLE_ARRAY
    np.testing.assert_array_equal(node.q, [0.0, -1.0, 1.0, 0.0, 1.0, 0.0])
    assert node.p.rate == 200.0 and node.dt == 1.0 / 200.0
    assert node.p.damping == "0.01" and node.resolver is not None
    # At run time too: ros2 param set gives an integer list / a double.
    assert node.set_parameters([Parameter("max_joint_velocity", value=[2, 2, 2, 2, 2, 2])])[0].successful
    assert node.p.max_joint_velocity == [2.0] * 6
    assert node.set_parameters([Parameter("damping", value=0.02)])[0].successful and node.p.damping == "0.02"
    assert node.set_parameters([Parameter("max_joint_velocity", value=[])])[0].successful
    assert node.p.max_joint_velocity == []
    # A wrong type stays refused by rclpy.
    assert not node.set_parameters([Parameter("stop_time", value="abc")])[0].successful
    assert not node.set_parameters([Parameter("max_joint_velocity", value=["a"] * 6)])[0].successful


def test_empty_list_parameters_read_as_empty(harness):
    node = harness.start(TwistResolver, robot="ur5e")
    assert node.p.initial_positions == [] and node.p.task == [] and node.p.max_joint_velocity == []


def test_gravity_needs_inertia_at_run_time_too(harness):
    node = harness.start(WrenchToTorque, robot="ur5e", gravity_compensation=True)
    result = node.set_parameters([Parameter("robot", value="elbow")])[0]
    assert not result.successful and "gravity_compensation" in result.reason and "inertial" in result.reason
    assert node.robot.name == "ur5e" and node.gravity_workspace is not None
    other = harness.start(WrenchToTorque, name="wrench_to_torque_elbow", robot="elbow")
    result = other.set_parameters([Parameter("gravity_compensation", value=True)])[0]
    assert not result.successful and "inertial" in result.reason
    assert other.p.gravity_compensation is False and other.gravity_workspace is None
    # and on: the workspace is built when it is switched on
    assert node.set_parameters([Parameter("gravity_compensation", value=False)])[0].successful
    assert node.gravity_workspace is None
    assert node.set_parameters([Parameter("gravity_compensation", value=True)])[0].successful
    assert node.gravity_workspace is not None


@pytest.mark.parametrize("value", ["abc", 1e9])
def test_refused_at_start_in_process_raises_a_parameter_error(harness, value):
    from velkin_nodes.node.parameters import ParameterError

    with pytest.raises(ParameterError, match="parameter rate="):
        harness.start(TwistResolver, robot="ur5e", rate=value)
