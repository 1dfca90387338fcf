"""node_common: model sources and their order, parameter descriptors and validation, dropped-input accounting."""
from pathlib import Path

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import String

import velkin_core
from velkin_core.errors import VelkinError
from velkin_nodes.node.base import VelkinNode
from velkin_nodes.node.qos import ROBOT_DESCRIPTION_QOS

UR5E_URDF = (Path(velkin_core.__file__).parent / "robots" / "ur5e.urdf").read_text()


class Probe(VelkinNode):
    NODE_NAME = "probe_node"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare("rate", 100.0, "a rate (Hz)", range=(1.0, 1000.0))
        self.declare("frame", "base", "a frame", choices=("base", "tool", "space"))
        self.declare("gains", [], "a list of numbers", list_of=float)
        self.declare("names", [], "a list of strings", list_of=str)
        self.loaded = []
        self.start_model()
        self.create_subscription(JointState, "joint_states", self.on_joint_state, 10)
        self.states = []

    def on_robot(self, robot):
        self.loaded.append(robot)

    def on_joint_state(self, msg):
        state = self.read_joint_state(msg)
        if state is not None:
            self.states.append(state)


def test_robot_parameter_builtin(harness):
    node = harness.start(Probe, robot="planar2r")
    assert node.robot.joint_names == ("joint1", "joint2")
    assert node.robot_source == "robot parameter 'planar2r'"


def test_robot_description_parameter_takes_precedence(harness):
    node = harness.start(Probe, robot="planar2r", robot_description=UR5E_URDF)
    assert node.robot.n == 6 and node.robot_source == "robot_description parameter"


def test_tip_link_selects_the_chain(harness):
    node = harness.start(Probe, robot_description=UR5E_URDF, tip_link=Probe.__name__ and "wrist_1_link")
    assert node.robot.n == 4 and node.robot.tip == "wrist_1_link"


def test_robot_description_topic_transient_local(harness):
    """Published (latched) before the node exists, as robot_state_publisher does: the node still gets it."""
    pub = harness.publisher(String, "/robot_description", ROBOT_DESCRIPTION_QOS)
    pub.publish(String(data=UR5E_URDF))
    node = harness.start(Probe)
    assert node.robot is None
    assert harness.spin_until(lambda: node.robot is not None, 10.0)
    assert node.robot_source == "/robot_description topic" and node.robot.n == 6
    # A bad description later is dropped and counted; the model stays.
    pub.publish(String(data="<robot name='x'><link name='a'/><joint name='j' type='revolute'></joint></robot>"))
    assert harness.spin_until(lambda: node.drops["bad_robot_description"] == 1, 5.0)
    assert node.robot.n == 6


def test_bad_model_at_start_raises(harness):
    with pytest.raises(VelkinError, match="not a built-in robot"):
        harness.start(Probe, robot="no_such_robot")


def test_model_change_at_run_time_validated(harness):
    node = harness.start(Probe, robot="planar2r")
    result = node.set_parameters([Parameter("robot", value="no_such_robot")])[0]
    assert not result.successful and "no_such_robot" in result.reason
    assert node.robot.name == "planar2r"
    assert node.set_parameters([Parameter("robot", value="panda")])[0].successful
    assert node.robot.n == 7 and [r.name for r in node.loaded] == ["planar2r", "panda"]
    bad_tip = node.set_parameters([Parameter("tip_link", value="nowhere")])[0]
    assert not bad_tip.successful and "nowhere" in bad_tip.reason


def test_parameters_have_descriptions_and_ranges(harness):
    node = harness.start(Probe, robot="planar2r")
    for name in node._specs:
        d = node.describe_parameter(name)
        assert d.description, name
    d = node.describe_parameter("rate")
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (1.0, 1000.0)
    assert "one of" in node.describe_parameter("frame").additional_constraints


def test_parameter_validation(harness):
    node = harness.start(Probe, robot="planar2r", rate=200)  # an int for a double, as `-p rate:=200` gives
    assert node.p.rate == 200.0 and isinstance(node.p.rate, float)
    assert not node.set_parameters([Parameter("rate", value=5000.0)])[0].successful
    assert not node.set_parameters([Parameter("rate", value=float("nan"))])[0].successful
    assert node.set_parameters([Parameter("rate", value=300)])[0].successful and node.p.rate == 300.0
    assert not node.set_parameters([Parameter("frame", value="world")])[0].successful
    assert node.p.frame == "base"
    assert node.set_parameters([Parameter("gains", value=[1, 2])])[0].successful and node.p.gains == [1.0, 2.0]
    assert not node.set_parameters([Parameter("gains", value=["a"])])[0].successful
    assert not node.set_parameters([Parameter("gains", value=[1.0, float("inf")])])[0].successful
    assert node.set_parameters([Parameter("names", value=["a", "b"])])[0].successful and node.p.names == ["a", "b"]
    with pytest.raises(InvalidParameterValueException):
        harness.start(Probe, name="probe_bad", robot="planar2r", frame="world")


def test_joint_states_by_name_and_malformed_dropped(harness):
    node = harness.start(Probe, robot="planar2r")
    pub = harness.publisher(JointState, "joint_states")
    diagnostics = harness.record(DiagnosticArray, "/diagnostics")
    harness.connect(pub)
    good = JointState(name=["gripper", "joint2", "joint1"], position=[9.0, 0.2, 0.1])
    bad = [
        JointState(name=["joint1", "joint2"], position=[0.1, float("nan")]),
        JointState(name=["joint1", "joint2"], position=[0.1]),
        JointState(name=["joint1"], position=[0.1]),
        JointState(name=["joint1", "joint2"], position=[0.1, 0.2], velocity=[0.0]),
    ]
    for msg in bad + [good]:
        pub.publish(msg)
    assert harness.spin_until(lambda: node.states, 5.0)
    q, qd, tau = node.states[0]
    assert list(q) == [0.1, 0.2] and qd is None and tau is None
    assert node.drops["bad_joint_state"] == len(bad) and len(node.states) == 1
    assert harness.spin_until(lambda: any(s.level == DiagnosticStatus.WARN for m in diagnostics for s in m.status), 3.0)
    status = next(s for m in diagnostics for s in m.status if s.level == DiagnosticStatus.WARN)
    values = {kv.key: kv.value for kv in status.values}
    assert values["dropped"] == "4" and values["dropped.bad_joint_state"] == "4"


def test_drop_warnings_are_throttled(harness, caplog):
    node = harness.start(Probe, robot="planar2r", warn_period=60.0)
    warnings = []
    node.get_logger().warning = lambda msg, **kw: warnings.append(msg)
    for _ in range(100):
        node.drop("nan", "x")
    node.drop("other", "y")
    assert node.drops == {"nan": 100, "other": 1}
    assert len(warnings) == 2


NODE_CLASSES = [
    ("velkin_nodes.jacobian_server", "JacobianServer", {"robot": "planar2r"}),
    ("velkin_nodes.twist_resolver", "TwistResolver", {"robot": "planar2r"}),
    ("velkin_nodes.wrench_to_torque", "WrenchToTorque", {"robot": "planar2r"}),
    ("velkin_nodes.trajectory_generator", "TrajectoryGenerator", {"robot": "planar2r"}),
    ("velkin_nodes.bag_recorder", "BagRecorder", {}),
]


@pytest.mark.parametrize("module,name,params", NODE_CLASSES, ids=[n for _, n, _ in NODE_CLASSES])
def test_every_node_parameter_is_described_and_numbers_have_ranges(harness, tmp_path, module, name, params):
    import importlib

    cls = getattr(importlib.import_module(module), name)
    if name == "BagRecorder":
        params = {"output": str(tmp_path / "bag")}
    node = harness.start(cls, **params)
    for pname, spec in node._specs.items():
        d = node.describe_parameter(pname)
        assert len(d.description) > 10, (name, pname)
        if isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool):
            assert d.floating_point_range or d.integer_range, (name, pname)


def test_node_common_still_exports_the_names_that_moved():
    """velkin_nodes.node_common (the module before the split) re-exports every public name it had: the same objects."""
    import velkin_nodes.node_common as old
    from velkin_nodes.node import base, executable, input_accounting, kernel_warmup, model_source, parameters, qos

    homes = {
        base: ("VelkinNode", "NAME_CHECK_DELAY"),
        parameters: ("ParameterError", "ParamSpec", "T"),
        model_source: ("MODEL_PARAMS",),
        input_accounting: ("frame_name",),
        kernel_warmup: ("COMPILE_POLL",),
        executable: ("run_node", "make_executor", "SHUTDOWN_TIMEOUT"),
        qos: ("DEFAULT_QOS", "ROBOT_DESCRIPTION_QOS"),
    }
    moved = sorted(name for names in homes.values() for name in names)
    assert sorted(old.__all__) == moved
    for module, names in homes.items():
        for name in names:
            assert getattr(old, name) is getattr(module, name), name
