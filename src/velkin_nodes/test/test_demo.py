"""velkin demo (what `make demo` runs), shortened: every node on the simulated arm, through the wrist singularity, a
bag rosbags reads."""
import os

import numpy as np
from rosbags.rosbag2 import Reader

from velkin_nodes import demo


def test_demo_runs_and_records(tmp_path, ros_domain_id):
    output = tmp_path / "bags" / "demo"
    lines = []
    ns = f"/t{os.getpid()}_demo"  # away from other ROS traffic on the domain
    s, topics, robot = demo.run(str(output), time_scale=0.5, echo=lines.append, domain_id=ros_domain_id, namespace=ns)
    demo.print_summary(s, topics, robot, str(output), echo=lines.append)
    text = "\n".join(lines)
    assert "summary" in text and "through the singularity" in text
    # The scripted teleop passed the UR5e wrist singularity (theta5 changes sign) without halting or exceeding limits.
    assert max(s.q5) > 0.2 and min(s.q5) < -0.2
    v = np.abs(np.array(s.commands))
    assert np.all(np.isfinite(v)) and np.all(v <= robot.velocity_limits * (1 + 1e-9))
    assert "damped" in s.statuses and "timed_out" in s.statuses
    assert "wrist" in s.classes and min(s.manipulability) < 1e-2
    assert s.setpoints > 10 and s.plan_duration > 0
    assert s.efforts and s.efforts_under_wrench
    assert not np.allclose(s.efforts[-1], s.efforts_under_wrench[-1])
    # The physical arm: it achieved the commanded tool twists, and the tool pushed back by the wrench feels it.
    assert s.simulated and len(s.tracking) > 50
    assert np.median([np.linalg.norm(a - c) / np.linalg.norm(c) for c, a in s.tracking]) < 0.05
    assert s.estimates and np.abs(s.estimates[-1] - np.array(demo.WRENCH)).max() < 0.3  # undamped: far from singularities
    assert "tool twist, commanded vs achieved (the simulated arm" in text
    # Every node's output is in the bag, and the bag opens in rosbags with the same counts.
    for topic in ["/joint_states", "/twist_resolver/joint_command", "/twist_resolver/twist_cmd", "/jacobian_server/jacobian",
                  "/jacobian_server/singularity", "/wrench_to_torque/joint_efforts", "/robot_description",
                  "/forward_velocity_controller/commands", "/joint_trajectory_controller/joint_trajectory",
                  "/sim_arm/external_wrench"]:
        assert topics.get(ns + topic, 0) > 0, topic
    with Reader(output) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert {k: v for k, v in counts.items() if v} == {k: v for k, v in topics.items() if v}
