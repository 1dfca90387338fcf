import numpy as np
import pytest
from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState
from velkin_core import load_robot
from velkin_core.errors import VelkinError

from velkin_msgs_adapters.joint_state import arrays_to_joint_state, joint_state_to_arrays

CHAIN = ("a", "b", "c")


def msg(names, position, velocity=(), effort=()):
    return JointState(name=list(names), position=list(position), velocity=list(velocity), effort=list(effort))


def test_reorders_by_name_and_ignores_extra_joints():
    m = msg(["gripper", "c", "a", "b"], [9.0, 3.0, 1.0, 2.0], [90.0, 30.0, 10.0, 20.0])
    q, qdot, effort = joint_state_to_arrays(m, CHAIN)
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(qdot, [10.0, 20.0, 30.0])
    assert effort is None


def test_round_trip_with_the_builtin_ur5e_chain():
    robot = load_robot("ur5e")
    rng = np.random.default_rng(0)
    q, qdot, tau = rng.normal(size=(3, robot.n))
    m = arrays_to_joint_state(robot.joint_names, q, qdot, tau, stamp=Time(sec=3, nanosec=4), frame_id="base")
    assert list(m.name) == list(robot.joint_names)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id) == (3, 4, "base")
    for got, want in zip(joint_state_to_arrays(m, robot.joint_names), (q, qdot, tau)):
        np.testing.assert_array_equal(got, want)


def test_missing_chain_joints_are_listed():
    with pytest.raises(VelkinError, match=r"missing chain joint\(s\) \['b', 'c'\]"):
        joint_state_to_arrays(msg(["a", "x"], [1.0, 2.0]), CHAIN)


@pytest.mark.parametrize(
    "fields, pattern",
    [
        (dict(position=[1.0, 2.0]), "position has 2 values for 3 names"),
        (dict(position=[1.0, 2.0, 3.0], velocity=[1.0]), "velocity has 1 values for 3 names"),
        (dict(position=[1.0, 2.0, 3.0], effort=[1.0] * 4), "effort has 4 values for 3 names"),
    ],
)
def test_length_mismatches_raise(fields, pattern):
    with pytest.raises(VelkinError, match=pattern):
        joint_state_to_arrays(msg(CHAIN, **fields), CHAIN)


def test_nan_names_the_joint_and_field_and_extra_joints_do_not_matter():
    with pytest.raises(VelkinError, match="velocity of joint 'b' is nan"):
        joint_state_to_arrays(msg(CHAIN, [1.0, 2.0, 3.0], [0.0, float("nan"), 0.0]), CHAIN)
    q, _, _ = joint_state_to_arrays(msg(list(CHAIN) + ["x"], [1.0, 2.0, 3.0, float("nan")]), CHAIN)
    np.testing.assert_array_equal(q, [1.0, 2.0, 3.0])


def test_duplicate_names_raise():
    with pytest.raises(VelkinError, match="'a' appears more than once"):
        joint_state_to_arrays(msg(["a", "b", "c", "a"], [1.0] * 4), CHAIN)


def test_building_refuses_nan_and_wrong_lengths():
    with pytest.raises(VelkinError, match="position: value of joint 'c' is inf"):
        arrays_to_joint_state(CHAIN, [0.0, 0.0, np.inf])
    with pytest.raises(VelkinError, match="velocity: expected 3 values"):
        arrays_to_joint_state(CHAIN, [0.0] * 3, qdot=[0.0] * 2)


def test_effort_only_message():
    m = arrays_to_joint_state(CHAIN, None, effort=[1.0, 2.0, 3.0])
    assert len(m.position) == 0 and list(m.effort) == [1.0, 2.0, 3.0]


def test_a_joint_jog_names_any_subset_of_the_chain():
    from velkin_msgs_adapters.joint_state import joint_jog_to_velocities

    v, named = joint_jog_to_velocities(JointState(name=["c", "a"], velocity=[0.3, -0.1], position=[9.0]), CHAIN)
    np.testing.assert_array_equal(v, [-0.1, 0.0, 0.3])
    assert named.tolist() == [2, 0]
    for m, text in [(JointState(), "name is empty"), (JointState(name=["a"], velocity=[]), "0 values for 1 names"),
                    (JointState(name=["a", "x"], velocity=[1.0, 2.0]), r"\['x'\] are not on the chain"),
                    (JointState(name=["a", "a"], velocity=[1.0, 2.0]), "more than once"),
                    (JointState(name=["b"], velocity=[float("nan")]), "velocity of joint 'b' is nan")]:
        with pytest.raises(VelkinError, match=text):
            joint_jog_to_velocities(m, CHAIN)
