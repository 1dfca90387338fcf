"""trajectory_generator: joint-space plans to a goal or through via points, published whole and streamed.

Sub ``~/goal`` (sensor_msgs/JointState: target positions by name, every chain joint) and ``~/via_points``
(trajectory_msgs/JointTrajectory whose points are via points; times from ``time_from_start`` when every point has
one, increasing, else from the limits), and ``joint_states`` for the start. Pub ``~/joint_trajectory`` (the whole
plan sampled every ``sample_period``, header stamp zero = start on receipt, for joint_trajectory_controller) and,
while executing, ``~/joint_command`` (sensor_msgs/JointState setpoints: position, velocity) at ``rate``.

Profiles (velkin_core.trajectory): ``cubic``, ``quintic``, ``lspb`` (trapezoidal velocity), ``spline``
(continuous-acceleration cubic spline; via points use Craig's heuristic velocities for the other profiles), and
``jerk_limited`` (velkin_core.jerk_limited, by ruckig: time-optimal within ``max_jerk`` too, through via points
segment by segment). ``duration`` 0 = the shortest within the limits (velocity limits of the model x
``velocity_scale``, ``max_acceleration``, ``max_jerk``); the slowest joint sets it, all joints arrive together.

A new goal while executing replaces the running plan smoothly: it starts from the current setpoint with its
velocity (and acceleration, for quintic and jerk_limited: continuous in q, q̇ and q̈, via points included), at the
instant that setpoint was evaluated for. LSPB starts at rest, so a replacement while moving uses a quintic.
"""

import numpy as np
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from velkin_core import trajectory as traj
from velkin_core.errors import VelkinError
from velkin_core.jerk_limited import jerk_limited, jerk_limited_via_points
from velkin_msgs_adapters.joint_state import arrays_to_joint_state, joint_state_to_arrays
from velkin_msgs_adapters.trajectory import joint_trajectory_to_samples, samples_to_joint_trajectory

from .node.base import VelkinNode
from .node.executable import run_node
from .node.qos import DEFAULT_QOS

PROFILES = ("cubic", "quintic", "lspb", "spline", "jerk_limited")


class TrajectoryGenerator(VelkinNode):
    NODE_NAME = "trajectory_generator"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare("profile", "quintic", "time profile of a plan", choices=PROFILES)
        self.declare("duration", 0.0, "duration of a goal's plan (s); 0 = the shortest within the limits", range=(0.0, 3600.0))
        self.declare("velocity_scale", 0.5, "fraction of the model's joint velocity limits a plan may use", range=(0.01, 1.0))
        self.declare("default_joint_velocity", 1.0, "velocity limit for joints whose model has none (rad/s or m/s)", range=(1e-6, 100.0))
        self.declare("max_acceleration", 2.0, "joint acceleration limit of a plan (rad/s^2 or m/s^2)", range=(1e-6, 1000.0))
        self.declare("max_jerk", 10.0, "joint jerk limit of a jerk_limited plan (rad/s^3 or m/s^3)", range=(1e-3, 1e5))
        self.declare("rate", 100.0, "rate of ~/joint_command while executing (Hz)", range=(1.0, 2000.0),
                     apply=lambda _: self._restart_timer())
        self.declare("sample_period", 0.02, "time between the points of ~/joint_trajectory (s)", range=(0.001, 10.0))
        self.plan = None  # the running Trajectory
        self.plan_start = None  # node-clock ns at t = 0
        self.q = None
        self.pub_trajectory = self.create_publisher(JointTrajectory, "~/joint_trajectory", DEFAULT_QOS)
        self.pub_command = self.create_publisher(JointState, "~/joint_command", DEFAULT_QOS)
        self.create_subscription(JointState, "~/goal", self.safe(self.on_goal), DEFAULT_QOS)
        self.create_subscription(JointTrajectory, "~/via_points", self.safe(self.on_via_points), DEFAULT_QOS)
        self.create_subscription(JointState, "joint_states", self.safe(self.on_joint_state), DEFAULT_QOS)
        self.timer = None
        self.start_model()
        self._restart_timer()

    def on_robot(self, robot):
        self.plan = None
        self.q = None

    def _restart_timer(self):
        if self.timer is not None:
            self.destroy_timer(self.timer)
        self.timer = self.create_timer(1.0 / self.p.rate, self.safe(self.on_timer, "stream"))

    # ------------------------------------------------------------------ inputs

    def on_joint_state(self, msg):
        state = self.read_joint_state(msg)
        if state is not None:
            self.q = state[0]

    def _limits(self):
        """Per joint: the velocity, acceleration and jerk limits of a plan."""
        v = self.robot.velocity_limits
        v = np.where(np.isfinite(v), v, self.p.default_joint_velocity) * self.p.velocity_scale
        return v, np.full(self.robot.n, self.p.max_acceleration), np.full(self.robot.n, self.p.max_jerk)

    def _start_state(self, now):
        """(q, qdot, qddot) to plan from: the running plan's setpoint at node-clock time now, else the measured
        position at rest."""
        if self.plan is not None:
            q, qd, qdd = self.plan.evaluate(self._elapsed(now))
            return np.asarray(q), np.asarray(qd), np.asarray(qdd)
        if self.q is None:
            return None
        zero = np.zeros(self.robot.n)
        return self.q.copy(), zero, zero.copy()

    def _check_targets(self, names, points, what):
        robot = self.robot
        unknown = sorted(set(names) - set(robot.joint_names))
        if unknown:
            raise VelkinError(f"{what}: joint(s) {unknown} are not on the chain {list(robot.joint_names)}")
        points = np.atleast_2d(points)
        low, high = points < robot.lower, points > robot.upper
        if low.any() or high.any():
            j = int(np.flatnonzero((low | high).any(axis=0))[0])
            raise VelkinError(f"{what}: joint {robot.joint_names[j]!r} target beyond its limits [{robot.lower[j]:.6g}, {robot.upper[j]:.6g}]")

    def on_goal(self, msg):
        if self.robot is None:
            self.drop("no_model", "goal before the robot model is known")
            return
        try:
            qf = joint_state_to_arrays(msg, self.robot.joint_names)[0]
            self._check_targets(msg.name, qf, "goal")
        except VelkinError as e:
            self.drop("bad_goal", str(e))
            return
        now = self.get_clock().now()  # the new plan starts at the instant its start state is taken for
        start = self._start_state(now)
        if start is None:
            self.drop("no_joint_states", "goal before any joint_states: the start is unknown")
            return
        q0, qd0, qdd0 = start
        v, a, j = self._limits()
        duration = self.p.duration or None
        profile = self.p.profile
        moving = bool(np.any(qd0 != 0) or np.any(qdd0 != 0))
        try:
            if profile == "jerk_limited":
                plan = jerk_limited(q0, qf, duration, qd0=qd0, qdd0=qdd0, velocity_limits=v, acceleration_limits=a,
                                    jerk_limits=j, joint_names=self.robot.joint_names)
            elif profile == "cubic":
                plan = traj.cubic(q0, qf, duration, qd0=qd0, velocity_limits=v, acceleration_limits=a, joint_names=self.robot.joint_names)
            elif profile == "quintic" or (profile == "lspb" and moving):
                plan = traj.quintic(q0, qf, duration, qd0=qd0, qdd0=qdd0, velocity_limits=v, acceleration_limits=a, joint_names=self.robot.joint_names)
            elif profile == "lspb":
                plan = traj.lspb(q0, qf, duration, velocity_limits=v, acceleration_limits=a, joint_names=self.robot.joint_names)
            else:
                plan = traj.via_points(np.stack([q0, qf]), None if duration is None else [0.0, duration], method="spline",
                                       qd0=qd0, velocity_limits=v, acceleration_limits=a, joint_names=self.robot.joint_names)
        except VelkinError as e:
            self.drop("infeasible_goal", f"goal rejected: {e}")
            return
        self.counters["goals"] += 1
        self._start(plan, now)

    def on_via_points(self, msg):
        if self.robot is None:
            self.drop("no_model", "via points before the robot model is known")
            return
        try:
            t, points, _, _ = joint_trajectory_to_samples(msg, self.robot.joint_names)
            self._check_targets(msg.joint_names, points, "via_points")
        except VelkinError as e:
            self.drop("bad_via_points", str(e))
            return
        now = self.get_clock().now()
        start = self._start_state(now)
        if start is None:
            self.drop("no_joint_states", "via points before any joint_states: the start is unknown")
            return
        q0, qd0, qdd0 = start
        path = np.vstack([q0, points])
        times = None
        if np.all(t > 0) and np.all(np.diff(t) > 0):
            times = np.concatenate([[0.0], t])
        v, a, j = self._limits()
        try:
            if self.p.profile == "jerk_limited":
                plan = jerk_limited_via_points(path, times, qd0=qd0, qdd0=qdd0, velocity_limits=v, acceleration_limits=a,
                                               jerk_limits=j, joint_names=self.robot.joint_names)
            else:
                plan = traj.via_points(path, times, method="spline" if self.p.profile == "spline" else "heuristic", qd0=qd0,
                                       velocity_limits=v, acceleration_limits=a, joint_names=self.robot.joint_names)
        except VelkinError as e:
            self.drop("infeasible_goal", f"via points rejected: {e}")
            return
        self.counters["via_point_plans"] += 1
        self._start(plan, now)

    # ------------------------------------------------------------------ execution

    def _elapsed(self, now):
        """Seconds into the running plan at node-clock time now."""
        return (now.nanoseconds - self.plan_start) * 1e-9

    def _start(self, plan, now):
        """Execute plan from node-clock time now (t = 0)."""
        self.plan = plan
        self.plan_start = now.nanoseconds
        t, q, qd, qdd = plan.sample(min(self.p.sample_period, max(plan.duration, 1e-3)))
        if t[0] == 0.0 and len(t) > 1:  # point 0 is the current state; controllers expect the first point ahead
            t, q, qd, qdd = t[1:], q[1:], qd[1:], qdd[1:]
        elif t[0] == 0.0:
            t = np.array([1e-3])
        self.pub_trajectory.publish(samples_to_joint_trajectory(self.robot.joint_names, t, q, qd, qdd))
        self.get_logger().info(f"executing a {plan.duration:.3f} s plan ({len(t)} points)")
        self.on_timer()

    def command_live(self):
        """A plan is being executed (model updates wait until it ends, node.model_source)."""
        return self.plan is not None

    def on_timer(self):
        if self.plan is None:
            return
        now = self.get_clock().now()  # one reading: the setpoint's stamp is the time it was evaluated for
        elapsed = self._elapsed(now)
        q, qd, _ = self.plan.evaluate(min(elapsed, self.plan.duration))
        done = elapsed >= self.plan.duration
        if done:
            qd = np.zeros(self.robot.n)
        self.pub_command.publish(arrays_to_joint_state(self.robot.joint_names, q, qd, stamp=now.to_msg()))
        self.counters["setpoints"] += 1
        if done:
            self.plan = None
            self.counters["plans_completed"] += 1


def main(args=None):
    return run_node(TrajectoryGenerator, args)


if __name__ == "__main__":
    raise SystemExit(main())
