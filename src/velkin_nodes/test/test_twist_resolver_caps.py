"""twist_resolver's speed caps hold on the twist the arm achieves, J q_dot, at any configuration and for any twist."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped, WrenchStamped
from sensor_msgs.msg import JointState

from velkin_core.kinematics import jacobian
from velkin_core.loader import load_robot
from velkin_msgs_adapters.geometry import array_to_twist_stamped
from velkin_nodes.twist_resolver import TwistResolver
from velkin_nodes.wrench_to_torque import WrenchToTorque

UR5E = load_robot("ur5e")
MAX_V, MAX_W = 0.5, 1.5


def achieved_speeds(robot, q, qdot):
    """(|v|, |w|) of the tool origin: norms do not depend on the axes the command frame gives them in."""
    xi = jacobian(robot, q) @ qdot
    return np.linalg.norm(xi[:3]), np.linalg.norm(xi[3:])


def configurations(rng, n):
    """Random ones, and ones near the UR5e's wrist (q5 = 0), elbow (q3 = 0) and both singularities."""
    for k in range(n):
        q = rng.uniform(-np.pi, np.pi, 6)
        kind = k % 4
        if kind in (1, 3):
            q[4] = rng.uniform(-0.02, 0.02)
        if kind in (2, 3):
            q[2] = rng.uniform(-0.02, 0.02)
        yield q


def resolve(node, q, xi, frame):
    node.q = q.copy()
    node.q_time = time.monotonic()
    node.command, node.command_time = (xi, frame or node.robot.base), time.monotonic()
    node.step()
    return node.qdot


def test_caps_hold_on_the_achieved_twist_at_random_and_singular_configurations(harness):
    node = harness.start(TwistResolver, robot="ur5e", max_linear_speed=MAX_V, max_angular_speed=MAX_W)
    rng = np.random.default_rng(5)
    frames = ["", "tool0", UR5E.joints[2].link, UR5E.joints[4].link]
    worst, moved, near_singular = 0.0, 0, 0
    for k, q in enumerate(configurations(rng, 240)):
        size = 10.0 ** rng.uniform(1, 6)
        direction = rng.normal(size=6)
        xi = direction / np.linalg.norm(direction) * size
        qdot = resolve(node, q, xi, frames[k % len(frames)])
        assert np.all(np.isfinite(qdot))
        v, w = achieved_speeds(UR5E, q, qdot)
        assert v <= MAX_V + 1e-9 and w <= MAX_W + 1e-9, (q, xi, v, w)
        worst = max(worst, v / MAX_V, w / MAX_W)
        moved += bool(np.any(qdot))
        near_singular += np.linalg.svd(jacobian(UR5E, q), compute_uv=False)[-1] < 0.05
    assert moved == 240 and near_singular > 50
    assert worst > 0.99  # the caps are reached, not undercut by a blanket slow-down


@pytest.mark.parametrize("size", [1e200, 1.7e308])
def test_huge_finite_twists_are_scaled_not_zeroed(harness, size):
    node = harness.start(TwistResolver, robot="ur5e", integrate=True, initial_positions=[0.0, -1.2, 1.5, -0.5, 1.2, 0.0])
    out = harness.record(JointState, "/twist_resolver/joint_command", qos=100)
    pub = harness.publisher(TwistStamped, "/twist_resolver/twist_cmd")
    harness.connect(pub)
    direction = np.array([1.0, -0.5, 0.25, 0.0, 0.0, 0.0])
    msg = array_to_twist_stamped(direction * size, "")
    assert harness.publish_until(pub, msg, lambda: any(any(m.velocity) for m in out), 5.0)
    m = next(m for m in out if any(m.velocity))
    q = np.array([0.0, -1.2, 1.5, -0.5, 1.2, 0.0])
    xi = jacobian(UR5E, q) @ np.array(m.velocity)
    assert np.linalg.norm(xi[:3]) == pytest.approx(MAX_V, rel=1e-6)  # the linear cap, direction kept
    np.testing.assert_allclose(xi[:3] / np.linalg.norm(xi[:3]), direction[:3] / np.linalg.norm(direction[:3]), atol=1e-6)
    assert node.drops["internal_error"] == 0 and node.drops["non_finite"] == 0


def test_a_huge_wrench_is_a_bad_wrench_not_an_internal_error(harness):
    node = harness.start(WrenchToTorque, robot="ur5e")
    js = harness.publisher(JointState, "joint_states")
    wrench = harness.publisher(WrenchStamped, "/wrench_to_torque/wrench")
    harness.connect(js)
    harness.connect(wrench)
    state = JointState(name=list(UR5E.joint_names), position=[0.0, -1.2, 1.5, -0.5, 1.2, 0.0])
    assert harness.publish_until(js, state, lambda: node.q is not None, 5.0)
    msg = WrenchStamped()
    msg.header.frame_id = UR5E.joints[2].link
    msg.wrench.force.x, msg.wrench.torque.y = 1e308, -1e308
    assert harness.publish_until(wrench, msg, lambda: node.drops["bad_wrench"] > 0, 5.0)
    assert node.drops["internal_error"] == 0
