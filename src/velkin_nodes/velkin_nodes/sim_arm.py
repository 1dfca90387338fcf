"""sim_arm: a MuJoCo-simulated arm behind the topics of ros2_control's standard controllers.

What works against this node works against a real ros2_control arm with no change but remapping:

- pub ``joint_states`` (sensor_msgs/JointState: position, velocity, effort of the chain joints, by name), as
  joint_state_broadcaster publishes it, at ``publish_rate``;
- sub, by ``command_interface``, the topic of the controller it stands for (std_msgs/Float64MultiArray, chain
  order): ``forward_velocity_controller/commands``, ``forward_position_controller/commands``,
  ``forward_effort_controller/commands``, or ``joint_trajectory_controller/joint_trajectory``
  (trajectory_msgs/JointTrajectory, interpolated between its points by ``time_from_start``; header stamp zero =
  start on receipt, as joint_trajectory_controller does);
- sub ``~/external_wrench`` (geometry_msgs/WrenchStamped: a wrench the environment exerts on the arm, in the
  axes of a chain frame and at its origin; ``""`` = the base link), held until ``wrench_timeout``.

Velocity, position and trajectory commands are tracked by a joint servo (PID on each joint, torque saturated at
the URDF effort limits; ``sim_control``); effort commands are applied as they come (gravity compensation is
wrench_to_torque's job). A velocity, position or effort command older than ``command_timeout`` (simulated time)
means hold, as a hardware interface would. The arm starts at ``initial_positions`` at rest, the servo holding it.

The physics (``sim_model``) runs at ``physics_rate``, paced to the wall clock; each tick (``publish_rate``) runs
the steps that are due and publishes one joint state. With ``use_sim_time`` the node publishes ``/clock``
(simulated time from 0) and runs at ``real_time_factor``; its stamps are simulated time. Without, stamps are
wall-clock time. A machine too loaded to keep up makes the simulation fall behind (it never runs more than two
ticks' worth at once): the lost time is counted on ``/diagnostics`` as ``slip``.
"""

import array
import math
import os
import time
from pathlib import Path

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock, ClockType
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from velkin_core.errors import VelkinError
from velkin_msgs_adapters.arrays import multiarray_to_velocities
from velkin_msgs_adapters.diagnostics import diagnostic_status
from velkin_msgs_adapters.time import NS_PER_S, time_to_ns
from velkin_msgs_adapters.trajectory import joint_trajectory_to_samples

from .node.base import VelkinNode
from .node.executable import run_node
from .node.parameters import ParameterError
from .node.qos import DEFAULT_QOS
from .sim_control import JointServo, servo_gains
from .sim_model import SimModel, check_configurations, disagreement, mujoco_version

COMMAND_TOPICS = {
    "velocity": "forward_velocity_controller/commands",
    "position": "forward_position_controller/commands",
    "effort": "forward_effort_controller/commands",
    "trajectory": "joint_trajectory_controller/joint_trajectory",
}
MAX_COMMAND = 1e6  # |value| of a command or wrench component beyond which it is refused (SI units)
CATCH_UP_TICKS = 2  # at most this many ticks' worth of physics in one tick; beyond, the simulation falls behind
STABLE_STEPS = 20.0  # physics_rate >= this x servo_bandwidth (w dt <= 0.31: the servo integrates stably)


class SimArm(VelkinNode):
    NODE_NAME = "sim_arm"
    KERNELS = ("kinematics",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        decl = self.declare
        decl("command_interface", "velocity", "the ros2_control controller stood for: which command topic moves the arm",
             choices=tuple(COMMAND_TOPICS), apply=self._switch_interface)
        decl("publish_rate", 500.0, "rate of joint_states (Hz): each tick runs the physics steps due and publishes one",
             range=(1.0, 10000.0), apply=lambda _: self._restart_timer())
        decl("real_time_factor", 1.0, "with use_sim_time: simulated seconds per wall-clock second", range=(0.01, 100.0),
             apply=lambda _: self._restart_pacing())
        decl("command_timeout", 0.1, "a velocity, position or effort command older than this (s, simulated time) "
             "means hold", range=(0.001, 60.0))
        decl("wrench_timeout", 0.5, "an external wrench older than this (s, simulated time) stops pushing; 0 = never",
             range=(0.0, 3600.0))
        decl("initial_positions", [], "the start configuration in chain order, at rest (default: zeros clipped into the "
             "limits)", list_of=float, read_only=True, validate=self._check_initial)
        decl("servo_bandwidth", 50.0, "default servo gains: the joints' PD poles at this frequency (Hz) for their own "
             "inertia at the start", range=(0.1, 1000.0), validate=self._check_stability, apply=self._apply_gains)
        decl("physics_rate", 1000.0, "physics steps per second of simulated time (Hz)", range=(10.0, 100000.0),
             validate=self._check_stability, apply=lambda rate: self.sim and self.sim.set_rate(rate))
        for name, unit in (("p_gains", "N m/rad"), ("i_gains", "N m/(rad s)"), ("d_gains", "N m s/rad")):
            decl(name, [], f"servo gains per joint ({unit}, N/m for prismatic joints; chain order); empty = from "
                 "servo_bandwidth", list_of=float, validate=self._check_gains, apply=self._apply_gains)
        decl("gravity", [0.0, 0.0, -9.81], "gravity vector in the base frame (m/s^2)", list_of=float,
             validate=lambda v: None if len(v) == 3 else f"expected 3 values, got {len(v)}",
             apply=lambda g: self.sim and self.sim.set_gravity(g))
        self.sim_time_mode = bool(self.get_parameter("use_sim_time").value)
        self.sim = self.servo = None
        self._candidates = {}  # id(robot) -> (robot, SimModel) built while the robot was checked (the newest two)
        self._topic_urdf = None
        self.command_sub = None
        self.command_time = None  # simulated time of the last streamed command
        self.wrench = None  # (F, frame, simulated time received)
        self.slip = 0.0  # simulated seconds the simulation fell behind the wall clock
        self._last_diag = None
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.pub_joint_states = self.create_publisher(JointState, "joint_states", DEFAULT_QOS)
        self.pub_clock = self.create_publisher(ClockMessage, "/clock", DEFAULT_QOS) if self.sim_time_mode else None
        self.create_subscription(WrenchStamped, "~/external_wrench", self.safe(self.on_wrench), DEFAULT_QOS)
        self.timer = None
        self._starting = True
        try:
            self.start_model()
        finally:
            self._starting = False
        self._switch_interface()
        self._restart_timer()

    # ------------------------------------------------------------------ parameters

    def _check_initial(self, values):
        robot = self.robot
        if not values or robot is None:
            return None
        if len(values) != robot.n:
            return f"expected {robot.n} values for joints {list(robot.joint_names)}, got {len(values)}"
        q = np.array(values)
        bad = np.flatnonzero((q < robot.lower) | (q > robot.upper))
        if bad.size:
            j = int(bad[0])
            return f"joint {robot.joint_names[j]!r} at {q[j]} is beyond its limits [{robot.lower[j]:.6g}, {robot.upper[j]:.6g}]"
        return None

    def _check_gains(self, values):
        if values and any(not v >= 0 for v in values):
            return "gains must be >= 0"
        if values and self.robot is not None and len(values) != self.robot.n:
            return f"expected {self.robot.n} values for joints {list(self.robot.joint_names)}, got {len(values)}"
        return None

    def _check_stability(self, _value):
        if not hasattr(self.p, "servo_bandwidth"):
            return None  # declaring servo_bandwidth: physics_rate, declared next, checks the two
        rate, bandwidth = self.param_value("physics_rate"), self.param_value("servo_bandwidth")
        if rate < STABLE_STEPS * bandwidth:
            return (f"servo_bandwidth {bandwidth} Hz needs physics_rate >= {STABLE_STEPS * bandwidth:g} Hz "
                    f"({STABLE_STEPS:g} steps per servo period) to integrate stably; physics_rate is {rate}")
        return None

    def _apply_gains(self, _=None):
        if self.servo is not None:
            self.servo.set_gains(*self._gains())

    def _gains(self):
        derived = servo_gains(self._inertia, self.p.servo_bandwidth)
        given = (self.p.p_gains, self.p.i_gains, self.p.d_gains)
        return [np.array(g, dtype=float) if g else d for g, d in zip(given, derived)]

    def _switch_interface(self, _=None):
        if self.servo is not None:
            self.servo.hold()
        self.command_time = None
        if self.command_sub is not None:
            self.destroy_subscription(self.command_sub)
        interface = self.p.command_interface
        msg_type = JointTrajectory if interface == "trajectory" else Float64MultiArray
        self.command_sub = self.create_subscription(msg_type, COMMAND_TOPICS[interface],
                                                    self.safe(lambda msg: self.on_command(msg, interface), "on_command"), DEFAULT_QOS)

    # ------------------------------------------------------------------ the model

    def _urdf_source(self):
        """(URDF text or None for a model built from velkin's chain, its directory or None) of the model being loaded."""
        description, spec = self.param_value("robot_description"), self.param_value("robot")
        if description:
            return description, None
        if not spec:
            return self._topic_urdf, None
        if spec.strip().startswith("<"):
            return spec, None
        if os.path.splitext(spec)[1].lower() in (".urdf", ".xml"):
            try:
                return Path(spec).read_text(encoding="utf-8"), str(Path(spec).resolve().parent)
            except OSError as e:
                raise VelkinError(f"robot: cannot read {spec!r}: {e.strerror}") from None
        return None, None  # a built-in or a DH YAML: MjSpec from the chain

    def _initial(self, robot):
        given = self.param_value("initial_positions")
        return np.array(given, dtype=float) if given else np.clip(np.zeros(robot.n), robot.lower, robot.upper)

    def _build(self, robot):
        urdf, where = self._urdf_source()
        sim = SimModel(robot, urdf=urdf, urdf_dir=where, physics_rate=self.param_value("physics_rate"),
                       gravity=self.param_value("gravity"), log=self.get_logger().info)
        problem = disagreement(sim, robot, check_configurations(robot, self._initial(robot)))
        if problem:
            raise VelkinError(f"MuJoCo's model of {robot.name!r} and velkin's disagree: {problem}")
        return sim

    def _check_with_model(self, robot):
        """The parameters' checks, then MuJoCo's model of ``robot`` built and compared with velkin's. A model that
        cannot be simulated is refused like a value no parameter fits: at start the node stops (one line naming the
        parameter the model came from), later the current model is kept."""
        failed = super()._check_with_model(robot)
        if failed or id(robot) in self._candidates:  # checked again (a deferred update): built from its own URDF
            return failed
        try:
            self._candidates = {**dict(list(self._candidates.items())[-1:]), id(robot): (robot, self._build(robot))}
        except VelkinError as e:
            name = "robot" if self.param_value("robot") and not self.param_value("robot_description") else "robot_description"
            if not self._starting:
                return name, str(e)
            value = repr(self.p.robot) if name == "robot" else f"<URDF of {robot.name!r}>" if self.p.robot_description else "<URDF on /robot_description>"
            raise ParameterError(name, getattr(self.p, name), f"parameter {name}={value}: cannot simulate the robot: {e}") from None
        return None

    def _on_robot_description(self, msg):
        self._topic_urdf = msg.data  # MuJoCo compiles the same URDF
        super()._on_robot_description(msg)

    def on_robot(self, robot):
        candidate = self._candidates.pop(id(robot), None)
        self.sim = sim = candidate[1] if candidate is not None and candidate[0] is robot else self._build(robot)
        q0 = self._initial(robot)
        sim.reset(q0)
        self._inertia = np.diag(sim.mass_matrix(q0))
        self.servo = JointServo(sim, self._gains(), robot.lower, robot.upper, robot.velocity_limits)
        self.command_time = self.wrench = None
        n = robot.n
        self._state_msg = JointState(name=list(robot.joint_names), position=array.array("d", bytes(8 * n)),
                                     velocity=array.array("d", bytes(8 * n)), effort=array.array("d", bytes(8 * n)))
        self._state_views = [np.frombuffer(getattr(self._state_msg, f), dtype=float) for f in ("position", "velocity", "effort")]
        self._paced = False  # the pacing starts at the first tick (the node may be spun a while after it is built)
        self.get_logger().info(
            f"simulating {robot.name!r} in MuJoCo {mujoco_version()}: {n} joints at {np.round(q0, 4).tolist()}, physics "
            f"{self.p.physics_rate:g} Hz, {self.p.command_interface} interface on {self.resolve_topic_name(COMMAND_TOPICS[self.p.command_interface])}, "
            f"effort limits {sim.effort_limits.tolist()}")

    def command_live(self):
        """A command moves the arm: a streamed one not yet stale, or a trajectory before its end (a new URDF on
        /robot_description, which would rebuild the arm, waits: node.model_source)."""
        if self.servo is None:
            return False
        if self.servo.trajectory is not None:
            plan, start = self.servo.trajectory
            return self.sim.time - start < plan.duration
        return self.command_time is not None

    # ------------------------------------------------------------------ inputs

    def on_command(self, msg, interface):
        if interface != self.p.command_interface:
            return  # taken before a switch of the interface, handled after it: that controller is gone
        if self.servo is None:
            self.drop("no_model", "command before the robot model is known")
            return
        try:
            if interface == "trajectory":
                t, P, V, A = joint_trajectory_to_samples(msg, self.robot.joint_names)
                self._within_limits(P)
                self.servo.command_trajectory(t, P, V, A, self._simulated_seconds(msg.header.stamp))
            else:
                values = multiarray_to_velocities(msg, self.robot.n, what=f"{interface} command")
                if np.abs(values).max() > MAX_COMMAND:
                    raise VelkinError(f"{interface} command {values.tolist()}: values beyond {MAX_COMMAND:g} are refused")
                command = {"velocity": self.servo.command_velocity, "position": self.servo.command_position,
                           "effort": self.servo.command_effort}[interface]
                if command(values):
                    self.counters["commands_clipped"] += 1
        except VelkinError as e:
            self.drop(f"bad_{interface}_command", str(e))
            return
        self.command_time = self.sim.time
        self.counters["commands"] += 1

    def _within_limits(self, P):
        robot = self.robot
        bad = np.argwhere((P < robot.lower) | (P > robot.upper))
        if bad.size:
            k, j = bad[0]
            raise VelkinError(f"trajectory point {k}: joint {robot.joint_names[j]!r} at {P[k, j]:.6g} is beyond its limits "
                              f"[{robot.lower[j]:.6g}, {robot.upper[j]:.6g}]")

    def on_wrench(self, msg):
        wrench = self.read_wrench(msg)
        if wrench is None:
            return
        F, frame = wrench
        if np.abs(F).max() > MAX_COMMAND:
            self.drop("bad_wrench", f"wrench {F.tolist()}: components beyond {MAX_COMMAND:g} N (N m) are refused")
            return
        self.wrench = (F, frame, self.sim.time)
        self.counters["wrenches"] += 1

    # ------------------------------------------------------------------ time

    def _restart_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.p.publish_rate, self.safe(self.on_tick, "physics tick"), clock=self._steady)

    def _restart_pacing(self):
        """Simulated time runs from its current value at real_time_factor (1 without use_sim_time) from now on."""
        self._wall0 = time.monotonic()
        self._sim0 = self.sim.time if self.sim is not None else 0.0
        self._epoch_ns = time.time_ns() - round(self._sim0 * NS_PER_S)  # wall-clock stamp of simulated time 0

    @property
    def rate_factor(self):
        return self.p.real_time_factor if self.sim_time_mode else 1.0

    def _simulated_seconds(self, stamp):
        """A header stamp (simulated time with use_sim_time, else wall-clock) in simulated seconds; zero = now."""
        ns = time_to_ns(stamp)
        if ns == 0:
            return self.sim.time
        return ns / NS_PER_S if self.sim_time_mode else (ns - self._epoch_ns) / NS_PER_S

    def stamp_ns(self):
        """The stamp of the current state: simulated time with use_sim_time, else the wall-clock time it stands for."""
        ns = round(self.sim.time * NS_PER_S)
        return ns if self.sim_time_mode else self._epoch_ns + ns

    # ------------------------------------------------------------------ the physics tick

    def on_tick(self):
        sim = self.sim
        if sim is None:
            return
        if not self._paced:
            self._restart_pacing()
            self._paced = True
            self._publish()
            return
        rate, dt = self.rate_factor, sim.dt
        due = math.floor((self._sim0 + (time.monotonic() - self._wall0) * rate - sim.time) / dt + 1e-6)
        cap = CATCH_UP_TICKS * max(1, math.ceil(rate * self.p.physics_rate / self.p.publish_rate))
        if due > cap:  # too loaded to keep up: fall behind instead of rushing through stale commands
            lost = (due - cap) * dt
            self.slip += lost
            self._wall0 += lost / rate
            self._epoch_ns += round(lost * NS_PER_S)
            due = cap
        if due <= 0:
            return
        self._expire(sim.time)
        saved = sim.snapshot()
        self.servo.advance(due)
        if sim.diverged():
            sim.restore(saved)
            self.servo.hold(at_rest=True)
            self.command_time = self.wrench = None
            self.drop("diverged", "the simulation diverged (a command or wrench too large for the model): restored the "
                      "state before it and holding")
        self.counters["steps"] += due
        self._publish()

    def _expire(self, now):
        if (self.command_time is not None and self.p.command_interface != "trajectory"
                and now - self.command_time > self.p.command_timeout):
            self.servo.hold()
            self.command_time = None
            self.counters["timeouts"] += 1
        if self.wrench is not None and self.p.wrench_timeout > 0 and now - self.wrench[2] > self.p.wrench_timeout:
            self.wrench = None
        self.sim.apply_wrench(*(self.wrench[:2] if self.wrench is not None else (None, None)), self.sim.qpos)

    def _publish(self):
        sim = self.sim
        position, velocity, effort = self._state_views
        position[:], velocity[:], effort[:] = sim.qpos, sim.qvel, sim.effort
        sec, nanosec = divmod(self.stamp_ns(), NS_PER_S)
        stamp = self._state_msg.header.stamp
        stamp.sec, stamp.nanosec = sec, nanosec
        self.pub_joint_states.publish(self._state_msg)
        if self.pub_clock is not None:
            clock = ClockMessage()
            clock.clock.sec, clock.clock.nanosec = sec, nanosec
            self.pub_clock.publish(clock)

    def extra_diagnostics(self):
        if self.sim is None:
            return []
        now = (time.monotonic(), self.sim.time)
        factor = float("nan")
        if self._last_diag is not None and now[0] > self._last_diag[0]:
            factor = (now[1] - self._last_diag[1]) / (now[0] - self._last_diag[0])
        self._last_diag = now
        saturated = [name for name, s in zip(self.robot.joint_names, self.servo.saturated()) if s]
        values = {"command_interface": self.p.command_interface, "simulated_time": self.sim.time,
                  "real_time_factor": factor, "slip": self.slip, "saturated": ", ".join(saturated) or "none",
                  "mode": "holding" if self.command_time is None and self.servo.trajectory is None else "commanded"}
        level = "WARN" if saturated or (math.isfinite(factor) and factor < 0.9 * self.rate_factor) else "OK"
        message = "effort limit reached" if saturated else "falling behind the wall clock" if level == "WARN" else "simulating"
        return [diagnostic_status(f"{self.get_fully_qualified_name()}: simulation", level, message, values,
                                  hardware_id=self.robot.name)]


def main(args=None):
    return run_node(SimArm, args)


if __name__ == "__main__":
    raise SystemExit(main())
