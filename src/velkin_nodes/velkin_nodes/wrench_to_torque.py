"""wrench_to_torque: joint efforts tau = J^T F (+ g(q)) for a tip wrench, and the tip wrench from measured efforts.

Sub ``~/wrench`` (geometry_msgs/WrenchStamped: the wrench the end effector exerts, at the origin of the frame
``header.frame_id`` in its axes — any frame of the chain, e.g. a force-torque sensor, with or without tf2's
leading "/"; empty = the base link) and
``joint_states``. The wrench is moved to the tool (Craig's force-moment transform) and ``~/joint_efforts``
(sensor_msgs/JointState: name, position, effort = J_tool^T F_tool, plus g(q) with ``gravity_compensation``) is
published for each wrench, and for each joint_states message when gravity compensation is on (a wrench older
than ``wrench_timeout`` then counts as zero). Bodies off the chain (a gripper's fingers) weigh at the positions
joint_states gives for their joints (``Robot.branch_joint_names``), else at zero. When joint_states carry efforts, ``~/estimated_wrench``
(WrenchStamped in the tool frame) is F = J^-T (tau - g(q)), damped near singularities. With
``publish_effort_command`` the same efforts also go out on ``~/effort_command`` (std_msgs/Float64MultiArray, chain
order) for ros2_control's JointGroupEffortController: ``-r ~/effort_command:=/forward_effort_controller/commands``.
"""

import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from velkin_core.errors import VelkinError
from velkin_core import statics
from velkin_msgs_adapters.arrays import velocities_to_multiarray
from velkin_msgs_adapters.geometry import array_to_wrench_stamped
from velkin_msgs_adapters.joint_state import arrays_to_joint_state

from .node.base import VelkinNode
from .node.executable import run_node
from .node.qos import DEFAULT_QOS


class WrenchToTorque(VelkinNode):
    NODE_NAME = "wrench_to_torque"
    KERNELS = ("kinematics", "dynamics")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare("gravity_compensation", False, "add g(q), the torques holding the arm against gravity (needs inertial parameters)",
                     validate=self._check_gravity_possible, apply=lambda _: self._gravity_workspace())
        self.declare("gravity", [0.0, 0.0, -9.81], "gravity vector in the base frame (m/s^2)", list_of=float,
                     validate=lambda v: None if len(v) == 3 else f"expected 3 values, got {len(v)}")
        self.declare("wrench_timeout", 0.5, "a wrench older than this (s, receipt time) no longer counts on joint_states updates; 0 = never expires",
                     range=(0.0, 3600.0))
        self.declare("estimate_wrench", True, "publish ~/estimated_wrench when joint_states carry efforts")
        self.declare("damping_threshold", 0.05, "sigma_min below which the wrench estimate is damped (adaptive damping)",
                     range=(1e-6, 100.0))
        self.declare("max_damping", 0.05, "damping factor lambda reached at a singularity", range=(0.0, 100.0))
        self.declare("publish_effort_command", False, "also publish the efforts on ~/effort_command (Float64MultiArray, "
                     "chain order) for a JointGroupEffortController", read_only=True)
        self.q = None
        self.branch_positions = {}  # positions of the movable joints off the chain, from joint_states
        self.wrench = None  # (F at the tool, tool axes; receipt time)
        self.gravity_workspace = None
        self.pub_efforts = self.create_publisher(JointState, "~/joint_efforts", DEFAULT_QOS)
        self.pub_estimate = self.create_publisher(WrenchStamped, "~/estimated_wrench", DEFAULT_QOS)
        self.pub_command = (self.create_publisher(Float64MultiArray, "~/effort_command", DEFAULT_QOS)
                            if self.p.publish_effort_command else None)
        self.create_subscription(WrenchStamped, "~/wrench", self.safe(self.on_wrench), DEFAULT_QOS)
        self.create_subscription(JointState, "joint_states", self.safe(self.on_joint_state), DEFAULT_QOS)
        self.start_model()

    def _check_gravity_possible(self, on):
        """gravity_compensation needs the model's inertial parameters (checked at start, on a change of either)."""
        if on and self.robot is not None:
            from velkin_core.dynamics import DynamicsWorkspace

            try:
                DynamicsWorkspace(self.robot)
            except VelkinError as e:
                return str(e)
        return None

    def _gravity_workspace(self):
        from velkin_core.dynamics import DynamicsWorkspace

        # Checked before the model or the parameter was accepted: a model without inertia never gets here with it on.
        on = self.p.gravity_compensation and self.robot is not None
        self.gravity_workspace = DynamicsWorkspace(self.robot.with_branch_positions(self.branch_positions)) if on else None

    def on_robot(self, robot):
        self.q = None
        self.branch_positions = {}
        self.wrench = None
        self._gravity_workspace()

    def gravity_torques(self, q):
        if not self.p.gravity_compensation or self.gravity_workspace is None:
            return np.zeros(self.robot.n)
        from velkin_core.dynamics import gravity_torques

        robot = self.robot.with_branch_positions(self.branch_positions)  # the same object while they do not move
        if robot is not self.gravity_workspace.robot:
            self._gravity_workspace()
        return gravity_torques(robot, q, gravity=np.array(self.p.gravity), workspace=self.gravity_workspace)

    def read_branch_positions(self, msg):
        """Positions joint_states gives for the movable joints off the chain (finite values only)."""
        names = self.robot.branch_joint_names
        if names:
            self.branch_positions = {
                n: float(p) for n, p in zip(msg.name, msg.position) if n in names and np.isfinite(p)
            }

    def on_wrench(self, msg):
        wrench = self.read_wrench(msg)
        if wrench is None:
            return
        F, source = wrench
        if self.q is None:
            self.drop("no_joint_states", "wrench before any joint_states: the configuration is unknown")
            return
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                F_tool = statics.transform_wrench(self.robot, self.q, F, source)
                tau = statics.joint_torques(self.robot, self.q, F_tool, frame="tool")
            if not np.all(np.isfinite(tau)):
                raise VelkinError("its joint torques are not finite")
        except VelkinError as e:  # finite but huge (~1e308): moved to the tool or mapped to the joints it overflows
            self.drop("bad_wrench", f"wrench {F.tolist()} in {source!r} is too large: {e}")
            return
        self.wrench = (F_tool, time.monotonic())
        self.counters["wrenches"] += 1
        self.publish_efforts(msg.header.stamp)

    def command_live(self):
        """Efforts that hold the arm are being published: gravity compensation, or a wrench that has not expired (model
        updates wait, node.model_source)."""
        return self.p.gravity_compensation or (self.wrench is not None and bool(self.current_wrench().any()))

    def current_wrench(self):
        if self.wrench is None:
            return np.zeros(6)
        F, t = self.wrench
        if self.p.wrench_timeout > 0 and time.monotonic() - t > self.p.wrench_timeout:
            return np.zeros(6)
        return F

    def publish_efforts(self, stamp):
        q = self.q
        tau = statics.joint_torques(self.robot, q, self.current_wrench(), frame="tool") + self.gravity_torques(q)
        if not np.all(np.isfinite(tau)):
            self.drop("non_finite", "efforts are not finite")
            return
        self.pub_efforts.publish(arrays_to_joint_state(self.robot.joint_names, q, effort=tau, stamp=stamp))
        self.counters["efforts_published"] += 1
        if self.pub_command is not None and self.pub_command.get_subscription_count():
            self.pub_command.publish(velocities_to_multiarray(tau, what="efforts"))

    def on_joint_state(self, msg):
        state = self.read_joint_state(msg)
        if state is None:
            return
        self.q, _, measured = state
        self.read_branch_positions(msg)
        self.counters["joint_states"] += 1
        if self.p.gravity_compensation:
            self.publish_efforts(msg.header.stamp)
        if measured is not None and self.p.estimate_wrench:
            self.publish_estimate(measured - self.gravity_torques(self.q), msg.header.stamp)

    def publish_estimate(self, tau, stamp):
        F = statics.tip_wrench(self.robot, self.q, tau, frame="tool", damping="auto", epsilon=self.p.damping_threshold,
                               lambda_max=self.p.max_damping)
        if not np.all(np.isfinite(F)):
            self.drop("non_finite", "estimated wrench is not finite")
            return
        self.pub_estimate.publish(array_to_wrench_stamped(F, self.robot.tip, stamp))
        self.counters["estimates_published"] += 1


def main(args=None):
    return run_node(WrenchToTorque, args)


if __name__ == "__main__":
    raise SystemExit(main())
