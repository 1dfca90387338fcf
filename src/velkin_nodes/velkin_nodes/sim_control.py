"""The simulated arm's joint servo and its trajectory interpolation: what a ros2_control hardware interface and its
controllers do between a command and the motors.

``JointServo`` drives MuJoCo's joint actuators (``sim_model``: one per joint, an integrator activation, gain and
affine bias) in one of two ways:

- **servo** (velocity, position and trajectory commands, and holding): a PID per joint on the position error
  e = q_ref - q, tau = kp e + ki int(e) + kd (v_ref - q_dot), saturated at the joint's effort limit by MuJoCo's
  actuator force range. The reference q_ref is the actuator's activation, which MuJoCo integrates from ctrl = the
  reference velocity every step; kp is its gain, -kp and -kd the bias on q and q_dot (so MuJoCo's implicit
  integrator takes the damping implicitly) and kd v_ref + I the constant bias. A tick of the node (several physics
  steps) is one ``mj_step`` call with these set; the integral I (in N m) is updated once a tick, only while the
  joint is not saturated, and never exceeds the effort limit (anti-windup). It starts at g(q), the torque that
  holds the arm at rest where it is, so a servo engages without a jolt. Gravity and the arm's inertia act on it
  like on any other load: no model-based feed-forward.
- **effort**: the commanded efforts, as they come (saturated at the limits): gain 0, the efforts as the bias.

Velocity commands move the reference at the commanded velocity, inside the position limits (the activation's
range) and within one effort limit's worth of following error of q at each tick (so a blocked joint does not wind
up a reference it then chases). Trajectories are interpolated between their points by ``time_from_start`` as
joint_trajectory_controller does: linear with positions only, cubic with velocities, quintic with accelerations
(Craig eqs. 7.11, 7.19, ``velkin_core.trajectory``), from the servo's own reference at receipt; within a tick the
reference runs on the chord between the plan's values at its ends.

Default gains (``servo_gains``) put each joint's PD at a critically damped pair of poles at the servo bandwidth
for that joint's own inertia M_ii (from mj_fullM at the start configuration), kp = M_ii w^2, kd = 2 M_ii w, and the
integral at w / 50: ki = kp w / 50.
"""

import math

import numpy as np

from velkin_core.errors import VelkinError
from velkin_core.trajectory import Trajectory, cubic_coefficients, quintic_coefficients

INTEGRAL_RATIO = 50.0  # the integral's corner frequency: the servo bandwidth / this
SERVO, EFFORT = "servo", "effort"


def servo_gains(inertia_diagonal, bandwidth):
    """(kp, ki, kd) per joint for joint inertias M_ii (kg m^2 or kg) and a bandwidth in Hz (module docstring)."""
    w = 2.0 * math.pi * bandwidth
    M = np.asarray(inertia_diagonal, dtype=float)
    kp = M * w * w
    return kp, kp * w / INTEGRAL_RATIO, 2.0 * M * w


class JointServo:
    """The per-joint servo of ``sim`` (a ``sim_model.SimModel``); position limits ``lower``/``upper`` and velocity
    limits (chain order, inf where none). ``mode``: SERVO or EFFORT; ``q_ref``, ``v_ref`` the servo's reference."""

    def __init__(self, sim, gains, lower, upper, velocity_limits):
        self.sim = sim
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.velocity_limits = np.asarray(velocity_limits, dtype=float)
        self.limits = sim.effort_limits
        model = sim.model
        self._gain, self._bias, self._ctrl, self._act = model.actuator_gainprm, model.actuator_biasprm, sim.data.ctrl, sim.data.act
        self.mode = SERVO
        self.set_gains(*gains)
        self.velocity = None  # a velocity command (moves q_ref), else None
        self.trajectory = None  # (Trajectory, its start in sim time), else None
        self.effort = np.zeros(sim.robot.n)
        self.v_ref = np.zeros(sim.robot.n)
        self.hold(at_rest=True)

    @property
    def q_ref(self):
        return self._act.copy()

    @q_ref.setter
    def q_ref(self, q):
        self._act[:] = q

    def set_gains(self, kp, ki, kd):
        self.kp, self.ki, self.kd = (np.array(g, dtype=float) for g in (kp, ki, kd))
        with np.errstate(divide="ignore"):
            self._max_error = np.where(self.kp > 0, self.limits / self.kp, np.inf)
        self._set_actuators()

    def _set_actuators(self):
        servo = self.mode == SERVO
        self._gain[:, 0] = self.kp if servo else 0.0
        self._bias[:, 1] = -self.kp if servo else 0.0
        self._bias[:, 2] = -self.kd if servo else 0.0

    def _engage(self):
        if self.mode != SERVO:
            self.mode = SERVO
            self._set_actuators()

    # ------------------------------------------------------------------ commands

    def hold(self, at_rest=False):
        """Hold where the reference is (velocity commands stop there; a trajectory ends there). From effort mode
        (or ``at_rest``: at start, after a reset) hold the measured position, the integral at the torques that hold
        the arm at rest there, g(q): the servo engages without a jolt."""
        sim = self.sim
        if self.mode == EFFORT or at_rest:
            self.q_ref = sim.qpos
            self.integral = np.clip(sim.gravity_torques(sim.qpos), -self.limits, self.limits)
        self.v_ref = np.zeros(sim.robot.n)
        self.velocity = self.trajectory = None
        self._engage()

    def command_velocity(self, v):
        """Joint velocities (chain order), clipped to the velocity limits; returns whether any was clipped."""
        clipped = np.minimum(np.maximum(v, -self.velocity_limits), self.velocity_limits)  # ufuncs: np.clip costs ~4x
        if self.mode == EFFORT:
            self.hold()
        self.trajectory = None
        self.velocity = clipped
        self._engage()
        return bool((clipped != v).any())

    def command_position(self, q):
        """Joint positions to servo to, clipped into the position limits; returns whether any was clipped."""
        clipped = np.clip(q, self.lower, self.upper)
        if self.mode == EFFORT:
            self.hold()
        self.velocity = self.trajectory = None
        self.q_ref, self.v_ref = clipped, np.zeros_like(clipped)
        self._engage()
        return bool(np.any(clipped != q))

    def command_effort(self, tau):
        self.velocity = self.trajectory = None
        self.effort = np.asarray(tau, dtype=float)
        if self.mode != EFFORT:
            self.mode = EFFORT
            self._set_actuators()

    def command_trajectory(self, times, positions, velocities, accelerations, start):
        """Follow the points (times from ``start``, sim time) from the current reference."""
        if self.mode == EFFORT:
            self.hold()
        plan = interpolate(times, positions, velocities, accelerations, self.q_ref, self.v_ref)
        self.velocity = None
        self.trajectory = (plan, start)
        self._engage()

    # ------------------------------------------------------------------ physics

    def advance(self, steps):
        """Run ``steps`` physics steps of the servo and the arm: one mj_step call with the tick's reference."""
        sim = self.sim
        if self.mode == EFFORT:
            self._bias[:, 0] = self.effort
            sim.step(steps)
            return
        span = steps * sim.dt
        q, act = sim.qpos, self._act
        if self.trajectory is not None:  # on the chord of the plan over the tick
            plan, start = self.trajectory
            t = sim.time - start + np.array([0.0, span])
            (q0, q1), (v0, v1), _ = plan.evaluate(t)
            q0, q1 = (np.minimum(np.maximum(x, self.lower), self.upper) for x in (q0, q1))
            act[:] = q0
            self._ctrl[:] = (q1 - q0) / span
            self.v_ref = 0.5 * (v0 + v1) if t[1] < plan.duration else np.zeros_like(v0)  # after the last point: hold it
        elif self.velocity is not None:
            np.minimum(np.maximum(act, q - self._max_error), q + self._max_error, out=act)
            self.v_ref = self.velocity
            if ((act >= self.upper) | (act <= self.lower)).any():  # no push past a limit
                blocked = ((act >= self.upper) & (self.velocity > 0)) | ((act <= self.lower) & (self.velocity < 0))
                self.v_ref = np.where(blocked, 0.0, self.velocity)
            self._ctrl[:] = self.v_ref
        else:
            self._ctrl[:] = 0.0
        self._bias[:, 0] = self.kd * self.v_ref + self.integral
        sim.step(steps)
        # The integral, only while not saturated, within the effort limits (ufuncs: a tick costs a few us beside MuJoCo's).
        gain = (np.abs(sim.effort) < self.limits) * (self.ki * span)
        self.integral = np.minimum(np.maximum(self.integral + gain * (act - q), -self.limits), self.limits)

    def saturated(self):
        """Joints whose actuator is at its effort limit now (bool, chain order)."""
        return np.abs(self.sim.effort) >= self.limits


def interpolate(times, positions, velocities, accelerations, q0, v0):
    """A ``Trajectory`` through the points from (q0, v0) at t = 0 (a first point at t = 0 replaces the start).

    times (K,) strictly increasing and >= 0; positions (K, n); velocities / accelerations (K, n) or None. The
    degree follows what the points give: 1 (positions), 3 (+ velocities), 5 (+ accelerations).
    """
    t = np.asarray(times, dtype=float)
    if t.size == 0 or t[0] < 0 or np.any(np.diff(t) <= 0):
        raise VelkinError(f"trajectory: time_from_start must be >= 0 and strictly increasing, got {t.tolist()}")
    n = len(q0)
    P = np.asarray(positions, dtype=float)
    V = None if velocities is None else np.asarray(velocities, dtype=float)
    A = None if accelerations is None else np.asarray(accelerations, dtype=float)
    if t[0] > 0:  # the start state is the first knot
        t = np.concatenate([[0.0], t])
        P = np.vstack([q0, P])
        V = None if V is None else np.vstack([v0, V])
        A = None if A is None else np.vstack([np.zeros(n), A])
    if t.size == 1:  # one point at t = 0: go there at once
        return Trajectory(np.zeros((2, n)), np.stack([P[0], np.zeros(n)])[None])
    T = np.diff(t)[:, None]
    if A is not None and V is not None:
        coefs = quintic_coefficients(P[:-1], P[1:], T, V[:-1], V[1:], A[:-1], A[1:])
    elif V is not None:
        coefs = cubic_coefficients(P[:-1], P[1:], T, V[:-1], V[1:])
    else:
        coefs = np.array([P[:-1], (P[1:] - P[:-1]) / T])
    breaks = np.repeat(t[:, None], n, axis=1)
    return Trajectory(breaks, np.swapaxes(coefs, 0, 1))
