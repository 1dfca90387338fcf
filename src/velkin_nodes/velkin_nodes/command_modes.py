"""twist_resolver's three command modes, each turned into the joint velocity of one control period on one safety path.

- a tool twist ``(twist (6,), frame)``: the speed caps on the command, the core's ``Resolver`` step (damping, limits,
  task rows), the caps again on what the arm achieves, J q_dot (q_dot scaled as a whole);
- a ``PoseTarget``: the CLIK law of ``Resolver.track`` without feed-forward, twist = K e with the core's
  ``pose_error`` e = [p_d - p; log(R_d R^T)] (base axes), K = diag(k_lin I3, k_ang I3), each gain at most 1/dt (one
  period removes the whole error; more would overshoot), then the twist path above in the base frame. ``track``
  itself is not called because it resolves without the command's speed caps: far from the target the tool moves at
  the capped speed along the error, near it the error decays as exp(-K t). A target that moves is followed with
  the lag (target velocity) / K. The distance to the target, in tolerances, is d = max(|e_lin| / tol_lin,
  |e_ang| / tol_ang) over the task rows: ``reached`` for d <= 1; a step ``progressed`` when d fell by at least
  PROGRESS below its smallest value so far while d > 1 (the node keeps such a target from expiring). With
  acceleration limits, q_dot is also scaled as a whole so that every joint can still brake (within the acceleration
  and jerk limits) within its share of the way left, dq = the resolved velocity of the twist e (unit gain: e to
  first order): ``approach_scale``; else the limited output would lag the loop and overshoot the target;
- a ``JointJog`` (n,): joint velocities scaled as a whole (direction kept) into the velocity limits and the position
  limits within dt (``velocity_bounds_into``, the resolver's own bound), then by the achieved-twist caps.

``ramp`` in [0, 1] scales the command while it ramps to zero after the timeout (stop_time). The node then checks the
result (finite, |q_dot| <= limits) and, with acceleration or jerk limits, passes it through the ``Smoother``
(velkin_core.smoothing), for every mode and for the stops alike.
"""

from typing import NamedTuple

import numpy as np

from velkin_core.kinematics import fk
from velkin_core.resolver import pose_error, task_scaling_factor, velocity_bounds_into
from velkin_core.smoothing import approach_scale, compiled_smoother, per_joint_limits
from velkin_core.speed import cap_twist


PROGRESS = 0.01  # of a tolerance: a pose step that brings the tool closer by this counts as approaching the target


class PoseTarget(NamedTuple):
    """A pose command: the tool pose to reach, (4, 4) in the base frame (a pose given in another frame of the chain
    is converted on receipt, at the configuration of that moment), and the frame it was given in."""

    pose: np.ndarray
    frame: str


class JointJog(NamedTuple):
    """A jog command: joint velocities (n,) in chain order, zero for the joints the message did not name."""

    velocity: np.ndarray


class CommandModes:
    """The command modes for one model and Resolver. ``p`` is the node's parameter namespace: caps, gains and
    tolerances are read at each step, so run-time changes apply at once."""

    def __init__(self, robot, resolver, vmax, lower, upper, p, amax, jmax):
        self.robot, self.resolver, self.p = robot, resolver, p
        self.braking = (amax, jmax) if np.isfinite(amax).any() else None  # the approach to a pose brakes within these
        self.vmax, self.lower, self.upper = vmax, lower, upper
        free = [i for i in range(6) if i not in resolver.rows]
        self.free_rows = free or None
        self.task_rows = np.array(resolver.rows)
        self.last_result = None  # (scale, damping, sigma_min, twist error, saturated) of the last resolved twist
        self.pose_errors = None  # (linear, angular) error norms of the last pose step, task rows only
        self.progressed = False  # whether the last pose step brought the tool closer (PROGRESS)
        self._closest = (None, np.inf)  # (target, its smallest distance in tolerances so far)
        self._bounds = np.empty((3, robot.n))  # hi, lo, zeros for the jog

    def status_values(self, command):
        """~/status values of the last step for ``command``: its mode, the pose errors, the last twist's resolution."""
        values = {}
        if command is not None:
            values["mode"] = "pose" if isinstance(command, PoseTarget) else "jog" if isinstance(command, JointJog) else "twist"
        if isinstance(command, PoseTarget) and self.pose_errors is not None:
            values["pose_error_linear"], values["pose_error_angular"] = self.pose_errors
        if self.last_result is not None:
            scale, damping, sigma_min, error, saturated = self.last_result
            values.update({"scale": float(scale), "damping": float(damping), "sigma_min": float(sigma_min),
                           "twist_error": float(np.linalg.norm(error)), "saturated": int(np.count_nonzero(saturated))})
        return values

    def velocity(self, command, ramp, q, dt):
        """(q_dot (n,), status) for ``command`` scaled by ``ramp``, at configuration q, for the period dt (s)."""
        if isinstance(command, JointJog):
            return self.jog(command.velocity if ramp == 1.0 else command.velocity * ramp, q, dt)
        if isinstance(command, PoseTarget):
            return self.pose(command.pose, ramp, q, dt)
        xi, frame = command
        return self.twist(xi if ramp == 1.0 else xi * ramp, frame, q, dt)

    def twist(self, xi, frame, q, dt):
        self.pose_errors = None
        if self.free_rows is not None:
            xi = xi.copy()
            xi[self.free_rows] = 0.0  # not in the task: free, and not counted by the speed caps
        caps = self.p.max_linear_speed, self.p.max_angular_speed
        xi, cap = cap_twist(xi, *caps)
        r = self.resolver.step(q, xi, dt, frame)
        # Damping and limit redistribution mix rows: cap what the arm does, J q_dot in the command frame,
        # too (all six rows), by scaling q_dot as a whole.
        achieved, achieved_cap = cap_twist(r.achieved_twist, *caps)
        qdot = r.qdot * achieved_cap if achieved_cap < 1.0 else r.qdot
        self.last_result = (r.scale * cap * achieved_cap, r.damping, r.singular_values[-1], achieved - xi, r.saturated)
        return qdot, ("scaled" if achieved_cap < 1.0 else r.status)

    def pose(self, target, ramp, q, dt):
        e = pose_error(fk(self.robot, q), target)
        rows = self.task_rows
        linear, angular = rows[rows < 3], rows[rows >= 3]
        errors = (float(np.linalg.norm(e[linear])), float(np.linalg.norm(e[angular])))
        gain = np.repeat([min(self.p.pose_linear_gain, 1.0 / dt), min(self.p.pose_angular_gain, 1.0 / dt)], 3)
        way = self.resolver.step(q, e, dt, self.robot.base).qdot.copy() if self.braking is not None else None
        qdot, status = self.twist(gain * ramp * e, self.robot.base, q, dt)
        if way is not None:
            qdot = qdot * approach_scale(qdot, way, *self.braking, dt)
        self.pose_errors = errors
        distance = max(errors[0] / self.p.pose_linear_tolerance, errors[1] / self.p.pose_angular_tolerance)
        seen, closest = self._closest
        if seen is not target:
            closest = np.inf
        self.progressed = 1.0 < distance <= closest - PROGRESS
        self._closest = (target, min(closest, distance))
        return qdot, ("reached" if distance <= 1.0 else status)

    def jog(self, velocity, q, dt):
        self.pose_errors = self.last_result = None
        hi, lo, zero = self._bounds
        zero[:] = 0.0
        velocity_bounds_into(q, dt, self.upper, self.lower, self.vmax, hi, lo)
        scale, _ = task_scaling_factor(velocity, zero, lo, hi)  # 0 is within the bounds: a scale is always found
        _, cap = cap_twist(self.resolver.command_jacobian(q) @ (scale * velocity), self.p.max_linear_speed, self.p.max_angular_speed)
        scale *= cap
        return scale * velocity, ("scaled" if scale < 1.0 else "ok")


class Smoother:
    """max_joint_acceleration / max_joint_jerk on what is published (velkin_core.smoothing): ``active`` when either
    is set; then called with the wanted q_dot, the last two published, q and dt, it returns the one to publish."""

    def __init__(self, n, acceleration, jerk, vmax, lower, upper):
        self.amax = per_joint_limits(acceleration, n, "max_joint_acceleration")
        self.jmax = per_joint_limits(jerk, n, "max_joint_jerk")
        self.active = bool(np.isfinite(self.amax).any() or np.isfinite(self.jmax).any())
        self.vmax, self.lower, self.upper = vmax, lower, upper
        self._kernel = compiled_smoother() if self.active else None
        self._work = np.empty((4, n))

    def __call__(self, target, last, before, q, dt):
        out = np.empty(target.shape[0])
        self._kernel(target, last, before, q, dt, self.vmax, self.lower, self.upper, self.amax, self.jmax, self._work, out)
        return out
