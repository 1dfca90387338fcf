"""twist_resolver: commanded tool twists, target poses and joint jogs -> joint velocity commands, safe to point at a real arm.

Sub ``~/twist_cmd`` (geometry_msgs/TwistStamped; frame_id = any frame of the chain, with or without tf2's
leading "/", empty = the base link: the
velocity of the tool origin with components in that frame's axes) and ``~/twist_cmd_unstamped``
(geometry_msgs/Twist, in ``unstamped_frame``, for teleop_twist_keyboard's /cmd_vel by remapping); ``~/pose_cmd``
(geometry_msgs/PoseStamped: the tool pose to servo to, in any frame of the chain, converted to the base frame on
receipt) and ``~/joint_jog`` (sensor_msgs/JointState: names and velocities of any subset of the chain's joints);
the newest command of any mode wins (velkin_nodes.command_modes), and of a backlog only the newest is acted on
(node.newest_command). Feedback from ``joint_states``, or with ``integrate: true`` the node integrates its own
commands (a simulated arm that reaches each joint_command's position: one period per step) and publishes
``joint_states`` itself.

Each step (at once for each command when ``publish_on_command``, at most one per period on average, bursts of
EVENT_BURST; and at ``rate`` whenever commands do not step it: node.control_timer) resolves the command with the
core's ``Resolver`` (adaptive damped least squares; velocity and position limits by saturation in the null
space; task selection) for the control period dt = 1 / rate, and publishes ``~/joint_command``
(sensor_msgs/JointState: position = current + qdot dt, velocity = qdot), optionally ``~/velocity_command``
(std_msgs/Float64MultiArray for a JointGroupVelocityController) and ``~/joint_trajectory`` (a one-point-ahead
trajectory_msgs/JointTrajectory for joint_trajectory_controller), and ``~/status`` (DiagnosticArray).

Safety: ``command_timeout`` is measured on receipt time (a monotonic clock, so sim-time or bogus stamps cannot
defeat it), for every mode alike, except that a pose target does not expire while the tool approaches it (its
timeout counts from the last step that brought the tool closer: one message is a bounded motion that ends at the
target; a target reached, or one the arm cannot get closer to, expires as a twist does); after it the command
ramps to zero over ``stop_time`` (0: at once). Speeds are capped at
``max_linear_speed`` / ``max_angular_speed`` twice, each time by scaling as a whole (direction kept): the
commanded twist (of any finite size: velkin_core.speed), and the twist the arm achieves, J q_dot in the command
frame, since damping and limit redistribution mix angular into linear motion. The last line of defence before
publishing: a non-finite result becomes zero and |qdot| is clipped to the (scaled) velocity limits. With
``max_joint_acceleration`` / ``max_joint_jerk``, what is published changes by at most a dt (and its change by at
most j dt^2) from one command to the next, stops included, direction kept where the limits allow it, braking at the
acceleration limit before the position limits (velkin_core.smoothing); unset, q_dot is published as resolved.
"""

import array
import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from velkin_core.errors import VelkinError
from velkin_core.kinematics import fk
from velkin_core.resolver import Resolver
from velkin_core.singularity import ROWS
from velkin_core.speed import cap_twist  # noqa: F401 - re-exported (tests import it from here)
from velkin_msgs_adapters.arrays import velocities_to_multiarray
from velkin_msgs_adapters.diagnostics import diagnostic_array, diagnostic_status
from velkin_msgs_adapters.geometry import pose_stamped_to_matrix, twist_stamped_to_array, twist_to_array
from velkin_msgs_adapters.joint_state import joint_jog_to_velocities
from velkin_msgs_adapters.trajectory import samples_to_joint_trajectory

from .command_modes import CommandModes, JointJog, PoseTarget, Smoother
from .node.base import VelkinNode
from .node.control_timer import ControlTimer
from .node.executable import run_node
from .node.input_accounting import frame_name
from .node.newest_command import NewestCommand
from .node.qos import DEFAULT_QOS

# status -> (diagnostic level, message); "timed_out" (no fresh command: stopped) is the normal idle state.
STATUSES = {
    "ok": ("OK", "resolving"), "damped": ("WARN", "damped near a singularity"),
    "limited": ("WARN", "joints saturated at their limits (full twist achieved)"),
    "scaled": ("WARN", "twist scaled down to respect the limits"), "timed_out": ("OK", "no fresh command: stopped"),
    "stopping": ("OK", "command timed out: ramping to zero"), "no_feedback": ("ERROR", "joint_states are stale: stopped"),
    "waiting": ("WARN", "waiting for the robot model and joint_states"),
    "reached": ("OK", "at the target pose, within the tolerances"),
}
DEFAULT_INTEGRATE_RANGE = math.pi  # initial positions clipped into the limits
COMMAND_QOS = 1000  # commands queued for the node: half a second at 2 kHz (a backlog is skipped to its newest)
EVENT_BURST = 3.0  # commands resolved on receipt: one per control period on average, bursts of 3; more coalesce


class TwistResolver(VelkinNode):
    NODE_NAME = "twist_resolver"
    KERNELS = ("kinematics", "resolver", "smoothing")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        decl = self.declare
        decl("rate", 100.0, "control rate (Hz): the timer period and the dt of position = current + qdot dt", range=(1.0, 5000.0),
             apply=lambda _: self._restart_timer())
        decl("integrate", False, "simulate the arm: integrate the commands and publish joint_states (no joint_states input)",
             read_only=True)
        decl("initial_positions", [], "integrate mode: the start configuration in chain order (default: zeros clipped into the limits)",
             list_of=float, read_only=True, validate=self._check_per_joint)
        decl("command_timeout", 0.1, "a command older than this (s, measured on receipt) is stale: the arm stops", range=(0.001, 60.0))
        decl("stop_time", 0.0, "after the timeout, ramp the command to zero over this time (s); 0 = stop at once", range=(0.0, 10.0))
        decl("joint_state_timeout", 0.5, "feedback older than this (s) stops the arm (status no_feedback); 0 = never", range=(0.0, 60.0))
        decl("max_linear_speed", 0.5, "cap on the tool's linear speed |v|, commanded and achieved (m/s)", range=(1e-6, 100.0))
        decl("max_angular_speed", 1.5, "cap on the tool's angular speed |w|, commanded and achieved (rad/s)", range=(1e-6, 100.0))
        decl("velocity_scale", 1.0, "fraction of the joint velocity limits used", range=(0.01, 1.0), apply=self._rebuild)
        decl("max_joint_velocity", [], "per-joint velocity limits (rad/s or m/s, chain order) overriding the model's; empty = the model's",
             list_of=float, validate=self._check_per_joint_positive, apply=self._rebuild)
        decl("default_joint_velocity", 1.0, "velocity limit for joints whose model has none (rad/s or m/s)", range=(1e-6, 100.0),
             apply=self._rebuild)
        decl("position_margin", 0.02, "stay this far inside the position limits (rad or m)", range=(0.0, 1.0),
             validate=self._check_margin, apply=self._rebuild)
        decl("damping", "auto", "auto (adaptive damping near singularities), none (pseudo-inverse), or a fixed lambda as a number",
             validate=self._check_damping, apply=self._rebuild, numbers_as_text=True)
        decl("damping_threshold", 0.05, "adaptive damping starts when sigma_min falls below this (epsilon)", range=(1e-6, 10.0),
             apply=self._rebuild)
        decl("max_damping", 0.05, "adaptive damping factor lambda reached at sigma_min = 0", range=(0.0, 10.0), apply=self._rebuild)
        decl("task", [], "task rows to achieve for arms with fewer than 6 joints, from vx vy vz wx wy wz (empty = the arm's natural task)",
             list_of=str, validate=self._check_task, apply=self._rebuild)
        decl("centring_gain", 0.0, "redundant arms: null-space joint-centring gain (1/s)", range=(0.0, 100.0), apply=self._rebuild)
        decl("max_joint_acceleration", [], "acceleration limits (rad/s^2 or m/s^2): one for every joint or one per joint in "
             "chain order; the published qdot changes by at most a dt per command, stops included; empty = none",
             list_of=float, validate=self._check_one_or_per_joint, apply=self._rebuild)
        decl("max_joint_jerk", [], "jerk limits (rad/s^3 or m/s^3), one or one per joint: the change of qdot changes by at "
             "most j dt^2 per command; empty = none", list_of=float, validate=self._check_one_or_per_joint, apply=self._rebuild)
        decl("pose_linear_gain", 10.0, "~/pose_cmd: gain on the position error (1/s; at most rate is used)", range=(0.01, 1000.0))
        decl("pose_angular_gain", 10.0, "~/pose_cmd: gain on the orientation error (1/s; at most rate is used)", range=(0.01, 1000.0))
        decl("pose_linear_tolerance", 0.001, "~/pose_cmd: status reached within this position error (m)", range=(1e-6, 1.0))
        decl("pose_angular_tolerance", 0.01, "~/pose_cmd: status reached within this orientation error (rad)", range=(1e-6, 3.2))
        decl("unstamped_frame", "", "frame of ~/twist_cmd_unstamped (a frame of the chain; empty = base link)",
             validate=lambda v: self._check_frame_name(v))
        decl("publish_on_command", True, "resolve and publish at once for each command (lowest latency), besides the timer")
        decl("publish_velocity_command", False, "also publish ~/velocity_command (Float64MultiArray)", read_only=True)
        decl("publish_joint_trajectory", False, "also publish ~/joint_trajectory (one point, dt ahead)", read_only=True)
        decl("status_period", 0.1, "period of ~/status (s); a status change is published at once", range=(0.001, 60.0))
        self.resolver = None
        self.q = None  # current configuration (feedback or integrated)
        self.q_time = None
        self.qdot = None
        self._qdot_before = None  # the command before self.qdot (the jerk limit's memory)
        self.command = None  # (twist, frame), a PoseTarget or a JointJog: the newest of any mode
        self.command_time = None
        self.status = "waiting"
        self.modes = None
        self._step_stamp = None
        self._tokens = EVENT_BURST
        self._token_time = time.monotonic()
        self._last_status_pub = -math.inf
        self._published_status = None
        self.pub_command = self.create_publisher(JointState, "~/joint_command", DEFAULT_QOS)
        self.pub_velocity = self.create_publisher(Float64MultiArray, "~/velocity_command", DEFAULT_QOS) if self.p.publish_velocity_command else None
        self.pub_trajectory = self.create_publisher(JointTrajectory, "~/joint_trajectory", DEFAULT_QOS) if self.p.publish_joint_trajectory else None
        self.pub_status = self.create_publisher(DiagnosticArray, "~/status", DEFAULT_QOS)
        if self.p.integrate:
            self.pub_joint_states = self.create_publisher(JointState, "joint_states", DEFAULT_QOS)
        else:
            self.create_subscription(JointState, "joint_states", self.safe(self.on_joint_state), DEFAULT_QOS)
        # A deep queue: a command stream at 1-2 kHz must survive a scheduling hiccup of tens of ms without loss
        # (every command is counted); the newest waiting command is the one acted on (node.newest_command).
        commands = NewestCommand(self, COMMAND_QOS)
        commands.subscribe(TwistStamped, "~/twist_cmd", self.on_twist, "bad_twist")
        commands.subscribe(Twist, "~/twist_cmd_unstamped", self.on_twist_unstamped, "bad_twist")
        commands.subscribe(PoseStamped, "~/pose_cmd", self.on_pose, "bad_pose")
        commands.subscribe(JointState, "~/joint_jog", self.on_jog, "bad_jog")
        self.timer = None
        self.start_model()
        self._restart_timer()

    # ------------------------------------------------------------------ parameters and model

    def _check_per_joint(self, values):
        if values and self.robot is not None and len(values) != self.robot.n:
            return f"expected {self.robot.n} values for joints {list(self.robot.joint_names)}, got {len(values)}"
        return None

    def _check_one_or_per_joint(self, values):
        if any(not v > 0 for v in values):
            return "values must be > 0"
        if len(values) > 1 and self.robot is not None and len(values) != self.robot.n:
            return f"expected 1 value or {self.robot.n} values for joints {list(self.robot.joint_names)}, got {len(values)}"
        return None

    def _check_per_joint_positive(self, values):
        if values and any(not v > 0 for v in values):
            return "values must be > 0"
        return self._check_per_joint(values)

    def _check_margin(self, margin):
        if self.robot is None:
            return None
        span = self.robot.upper - self.robot.lower
        if np.any(span < 2 * margin):
            return f"{margin} leaves no range for some joints of {self.robot.name!r}"
        return None

    def _check_damping(self, value):
        if value in ("auto", "none"):
            return None
        try:
            lam = float(value)
        except ValueError:
            return f"expected auto, none or a number >= 0, got {value!r}"
        return None if math.isfinite(lam) and lam >= 0 else f"expected a finite number >= 0, got {value!r}"

    def _check_task(self, rows):
        if not rows:
            return None
        bad = [r for r in rows if r not in ROWS]
        if bad or len(set(rows)) != len(rows):
            return f"expected distinct names from {list(ROWS)}, got {rows}"
        return None

    def _check_frame_name(self, frame):
        if not frame or self.robot is None or frame_name(frame) in self.robot.frames:
            return None
        return f"{frame!r} is not a frame of {self.robot.name!r}: {sorted(self.robot.frames)}"

    def _velocity_limits(self, robot):
        if self.p.max_joint_velocity:
            return np.array(self.p.max_joint_velocity, dtype=float)
        v = robot.velocity_limits
        return np.where(np.isfinite(v), v, self.p.default_joint_velocity)

    def _rebuild(self, _=None):
        if self.robot is not None:
            self.on_robot(self.robot)

    def on_robot(self, robot):
        # max_joint_velocity, initial_positions: their length was checked against this model before it was taken.
        damping = self.p.damping if self.p.damping in ("auto", "none") else float(self.p.damping)
        self.vmax = self._velocity_limits(robot) * self.p.velocity_scale
        self.resolver = Resolver(
            robot,
            task=self.p.task or None,
            damping=damping,
            epsilon=self.p.damping_threshold,
            lambda_max=self.p.max_damping,
            velocity_limits=self._velocity_limits(robot),
            velocity_scale=self.p.velocity_scale,
            position_margin=self.p.position_margin,
            centring_gain=self.p.centring_gain,
        )
        self.lower = robot.lower + self.p.position_margin
        self.upper = robot.upper - self.p.position_margin
        self.smoother = Smoother(robot.n, self.p.max_joint_acceleration, self.p.max_joint_jerk, self.vmax, self.lower, self.upper)
        self.modes = CommandModes(robot, self.resolver, self.vmax, self.lower, self.upper, self.p, self.smoother.amax,
                                  self.smoother.jmax)
        if self.p.integrate:
            if self.q is None or len(self.q) != robot.n:
                self.q = self._initial_positions(robot)
                self.qdot = np.zeros(robot.n)
                self.q_time = time.monotonic()
        elif self.q is not None and len(self.q) != robot.n:
            self.q = None
        if self.qdot is not None and len(self.qdot) != robot.n:
            self.qdot = None
        if self._qdot_before is None or self.qdot is None or len(self._qdot_before) != robot.n:
            self._qdot_before = self.qdot
        self.names = list(robot.joint_names)
        self._vmin = -self.vmax
        # Built once per model, refilled in place each step through numpy views of their position / velocity arrays
        # (what is published is checked finite before).
        self._command_msg, self._command_views = self._joint_state_msg(robot.n)
        self._state_msg, self._state_views = self._joint_state_msg(robot.n)

    def _joint_state_msg(self, n):
        """A JointState with the chain's names and (position, velocity) as numpy views of its own arrays."""
        msg = JointState(name=self.names, position=array.array("d", bytes(8 * n)), velocity=array.array("d", bytes(8 * n)))
        return msg, (np.frombuffer(msg.position, dtype=float), np.frombuffer(msg.velocity, dtype=float))

    def _initial_positions(self, robot):
        if self.p.initial_positions:
            return np.array(self.p.initial_positions, dtype=float)
        lo = np.where(np.isfinite(robot.lower), robot.lower, -DEFAULT_INTEGRATE_RANGE)
        hi = np.where(np.isfinite(robot.upper), robot.upper, DEFAULT_INTEGRATE_RANGE)
        return np.clip(np.zeros(robot.n), lo, hi)

    def _restart_timer(self):
        if self.timer is not None:
            self.timer.destroy()
        self.dt = 1.0 / self.p.rate
        self.timer = ControlTimer(self, self.dt, self.on_timer)  # quiet while commands step the loop

    # ------------------------------------------------------------------ inputs

    def on_joint_state(self, msg):
        state = self.read_joint_state(msg)
        if state is None:
            return
        self.q = state[0]
        self.q_time = time.monotonic()

    def on_twist(self, msg):
        try:
            xi, frame = twist_stamped_to_array(msg)
        except VelkinError as e:
            self.drop("bad_twist", str(e))
            return None
        return self._command(xi, frame)

    def on_twist_unstamped(self, msg):
        try:
            xi = twist_to_array(msg)
        except VelkinError as e:
            self.drop("bad_twist", str(e))
            return None
        return self._command(xi, self.p.unstamped_frame)

    def on_pose(self, msg):
        try:
            pose, frame = pose_stamped_to_matrix(msg)
        except VelkinError as e:
            self.drop("bad_pose", str(e))
            return None
        frame = self._chain_frame(frame, "pose")
        if frame is None:
            return None
        if frame != self.robot.base:
            if self.q is None:
                self.drop("no_joint_states", f"pose in frame {frame!r} before joint_states: its pose in the base frame is not known")
                return None
            pose = fk(self.robot, self.q, frame) @ pose  # where that frame is now: the target stays put from here
        return self._accept(PoseTarget(pose, frame))

    def on_jog(self, msg):
        if self.robot is None:
            self.drop("no_model", "joint jog before the robot model is known")
            return None
        try:
            velocity, _ = joint_jog_to_velocities(msg, self.robot.joint_names)
        except VelkinError as e:
            self.drop("bad_jog", str(e))
            return None
        return self._accept(JointJog(velocity))

    def _chain_frame(self, frame, what):
        """The frame name of a frame_id ("" = the base link), or None (dropped, counted) when it is not on the chain."""
        if self.robot is None:
            self.drop("no_model", f"{what} before the robot model is known")
            return None
        frame = frame_name(frame) or self.robot.base
        if frame not in self.robot.frames:
            self.drop("unknown_frame", f"frame_id {frame!r} is not a frame of {self.robot.name!r}: {sorted(self.robot.frames)}")
            return None
        return frame

    def _command(self, xi, frame):
        frame = self._chain_frame(frame, "twist")
        return None if frame is None else self._accept((xi, frame))

    def _accept(self, command):
        """The newest command of any mode replaces the one before; resolved at once when publish_on_command. True."""
        self.command = command
        self.command_time = time.monotonic()
        self.counters["commands"] += 1
        if self.p.publish_on_command and self.q is not None:
            # A token bucket (one token per control period, at most EVENT_BURST saved) bounds the steps that
            # commands trigger, whatever the timer's lateness: a steady stream up to the rate is resolved on receipt.
            now = self.command_time
            self._tokens = min(EVENT_BURST, self._tokens + (now - self._token_time) / self.dt)
            self._token_time = now
            if self._tokens >= 1.0:
                self._tokens -= 1.0
                self.step()
                self.timer.stepped()
            else:
                # Faster than the rate: a later command or the next tick resolves the newest; this one is
                # superseded instead of costing a step, so the node keeps pace instead of falling behind.
                self.counters["coalesced"] += 1
        return True

    # ------------------------------------------------------------------ the control step

    def on_timer(self):
        """A period without a command-driven step (ControlTimer): resolve the newest command (or stop) now."""
        if self.resolver is None or self.q is None:
            self._publish_status(time.monotonic())
            return
        self.step()

    def _integrate(self):
        """The simulated arm, one period per step: joint_states at q (with the velocity it moves at), then q advances
        by qdot dt, to the position the joint_command just published names."""
        if self.pub_joint_states.get_subscription_count():  # volatile: with no subscriber nobody would get it
            position, velocity = self._state_views
            position[:] = self.q
            velocity[:] = self.qdot
            self.pub_joint_states.publish(self._stamped(self._state_msg))
        self.q = np.minimum(np.maximum(self.q + self.qdot * self.dt, self.robot.lower), self.robot.upper)  # clipped
        self.q_time = time.monotonic()

    def command_live(self):
        """A command moves the arm: fresh, or ramping down after its timeout (model updates wait, node.model_source)."""
        return self.current_command(time.monotonic())[0] is not None

    def current_command(self, now):
        """(command, ramp, status) to resolve now: the fresh command (ramp 1), one ramping to zero (its factor), or
        None (stopped). The same for every mode (a pose target's time is renewed while the tool approaches it)."""
        if self.command is None:
            return None, 0.0, "timed_out"
        age = now - self.command_time
        timeout = self.p.command_timeout
        if age <= timeout:
            return self.command, 1.0, None
        if self.p.stop_time > 0 and age < timeout + self.p.stop_time:
            return self.command, 1.0 - (age - timeout) / self.p.stop_time, "stopping"
        return None, 0.0, "timed_out"

    def step(self):
        now = time.monotonic()
        robot = self.robot
        status = None
        qdot = None
        if not self.p.integrate and self.p.joint_state_timeout > 0 and now - self.q_time > self.p.joint_state_timeout:
            status = "no_feedback"
        else:
            command, ramp, status = self.current_command(now)
            if command is not None:
                qdot, resolved = self.modes.velocity(command, ramp, self.q, self.dt)
                if status is None and isinstance(command, PoseTarget) and self.modes.progressed:
                    self.command_time = now  # approaching the target: it does not expire
                status = status or resolved
                self.counters["resolved"] += 1
        if qdot is None:
            qdot = np.zeros(robot.n)
        elif not (math.isfinite(np.add.reduce(qdot)) or np.isfinite(qdot).all()):  # a finite sum: all finite
            self.drop("non_finite", "the resolver returned a non-finite velocity; commanding zero")
            qdot = np.zeros(robot.n)
        else:
            # Safety net (the resolver already keeps these): np.clip's two ufuncs without its wrapper's cost.
            qdot = np.minimum(np.maximum(qdot, self._vmin), self.vmax)
        if self.smoother.active:
            last = self.qdot if self.qdot is not None else np.zeros(robot.n)
            qdot = self.smoother(qdot, last, last if self._qdot_before is None else self._qdot_before, self.q, self.dt)
            if status == "timed_out" and qdot.any():
                status = "stopping"  # decelerating within the limits
        self._qdot_before = self.qdot
        self.qdot = qdot
        self.status = status
        self._publish(qdot)
        if self.p.integrate:
            self._integrate()
        self._publish_status(now)

    def _stamp(self):
        """The node-clock time of this step (one clock read per step for all its messages), as (sec, nanosec)."""
        if self._step_stamp is None:
            clock = self.get_clock().handle
            with clock:
                self._step_stamp = divmod(clock.get_now().nanoseconds, 1_000_000_000)
        return self._step_stamp

    def _stamped(self, msg):
        stamp = msg.header.stamp
        stamp.sec, stamp.nanosec = self._stamp()
        return msg

    def _publish(self, qdot):
        position, velocity = self._command_views
        np.multiply(qdot, self.dt, out=position)
        np.add(self.q, position, out=position)  # target = q + qdot dt
        velocity[:] = qdot
        self._step_stamp = None
        self.pub_command.publish(self._stamped(self._command_msg))
        self.counters["published"] += 1
        if self.pub_velocity is not None and self.pub_velocity.get_subscription_count():
            self.pub_velocity.publish(velocities_to_multiarray(qdot))
        if self.pub_trajectory is not None and self.pub_trajectory.get_subscription_count():
            # Stamp zero: joint_trajectory_controller starts it on receipt.
            self.pub_trajectory.publish(samples_to_joint_trajectory(self.names, [self.dt], [position], [qdot]))

    def _publish_status(self, now):
        if self.status == self._published_status and now - self._last_status_pub < self.p.status_period:
            return
        self._last_status_pub = now
        self._published_status = self.status
        values = {"status": self.status, "commands": self.counters["commands"], "published": self.counters["published"],
                  "dropped": self.dropped}
        if self.modes is not None:
            values.update(self.modes.status_values(self.command))
        if self.qdot is not None:
            values["peak_velocity_ratio"] = float(np.max(np.abs(self.qdot) / self.vmax))
        level, message = STATUSES[self.status]
        st = diagnostic_status(f"{self.get_fully_qualified_name()}: status", level, message, values,
                               hardware_id=self.robot.name if self.robot else "")
        self.pub_status.publish(diagnostic_array([st], self.get_clock().now().to_msg()))

    def extra_diagnostics(self):
        return []


def main(args=None):
    return run_node(TwistResolver, args)


if __name__ == "__main__":
    raise SystemExit(main())
