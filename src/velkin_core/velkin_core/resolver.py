"""Inverse velocity: joint velocities for a commanded twist, exact where the arm can follow, graceful where it cannot.

Twists are [v; w]: the velocity of the tool origin and the angular velocity of the tool, relative to
the base, with components in the axes of the command frame: ``"base"``, ``"tool"`` or any link or
named frame of the chain (``Robot.frames``). Only the task rows count (``singularity_classes.ArmStructure``:
all six for n >= 6, e.g. vx, vy for planar2r; ``task=`` selects others); the rest are free.

One step (``Resolver.step``), with J the task rows of the Jacobian in the command frame, W = diag(w)
the joint weights, D = W^-1/2 and A = J D = U S V^T (one SVD, also the analysis):

- q_dot = D V G U^T xi with G = diag(s_i / (s_i^2 + lambda^2)): for lambda = 0 the exact solution
  of a square J (a solve with the factors; no inverse is formed), the weighted minimum-norm
  solution of a redundant one (Whitney 1969; seed 000) and least squares for fewer joints than
  task rows. Adaptive damping (Nakamura & Hanafusa 1986; Chiaverini 1997; KDL's
  ChainIkSolverVel_wdls): lambda^2 = (1 - (s_r / eps)^2) lambda_max^2 only while s_r < eps.
- Limits: per control period dt, lo <= q_dot <= hi with the velocity limits and the position limits
  (minus a margin) not crossed within dt. Saturation in the null space (SNS; Flacco, De Luca &
  Khatib 2012): joints that would exceed a bound are held at it and the task is redistributed over
  the others; only when no such set keeps the task feasible is it scaled down, keeping its direction.
  Without redundancy that is the scaling factor of the most critical joint; with one redundant joint
  (7 joints, a 6-row task) the exact answer of SNS's linear program (``max_task_scale``: the full twist
  whenever one is feasible, else the largest scale; entries of the null direction below 1e-12 of its
  largest are rounding noise of the SVD and count as 0, else 1 / noise would steer the solution at an
  exact singularity and break the task's direction); with more, Flacco's greedy Algorithm 1 (saturate
  the most critical joint, re-solve), which in rare cases scales a twist another saturation order
  would have achieved.
- Secondary objective in the exact null space of the final task Jacobian, N = I - V_r V_r^T, so it
  never changes J q_dot: joint centring (Liegeois 1977) and/or the manipulability gradient
  (Yoshikawa 1985), scaled to stay within the limits.

Public status strings (``STATUSES``), the most severe that applies: ``"ok"`` (solved as asked),
``"damped"`` (damping active near a singularity: the achieved twist differs from the command
along the weak directions), ``"limited"`` (joints saturated, full twist still achieved),
``"scaled"`` (the twist scaled down by ``Result.scale`` < 1 to respect the limits, direction kept).

``track`` closes the loop (CLIK, seed 000): xi = xi_d + K e with the pose error e = [p_d - p;
log(R_d R^T)] (base axes; Lynch & Park sec. 3.2.3.3 for the logarithm). ``acceleration`` inverts
x_ddot = J q_ddot + J_dot q_dot: q_ddot = J^#(x_ddot - J_dot q_dot) (Siciliano et al. 2009, ch. 3).

Compiled: the whole step is one numba kernel (``resolver_kernels.resolve_step``: command-frame Jacobian,
SVD by one-sided Jacobi (velkin_core.linalg), damping, weights, SNS, position limits, null-space terms)
over buffers the Resolver (this module: the workspace, its checks and the public helpers) allocates once
(Pinocchio's Data); a step allocates nothing. Only the manipulability gradient (manipulability_gain > 0)
is computed before the kernel, in numpy (jdot, manipulability.manipulability_gradient).
"""

from dataclasses import dataclass

import numba
import numpy as np

from .checks import finite_vector, positive, rigid_transform
from .conventions import DAMPING_EPSILON, DAMPING_LAMBDA_MAX
from .errors import VelkinError
from .jdot import jacobian_dot
from .jit import any_layout, specialization
from .kinematics import fk, jacobian, reference_target
from .manipulability import manipulability_gradient
from .resolver_kernels import (  # the kernels, and the layout of the buffers they share with the Resolver
    _AUTO,
    _D,
    _FIXED,
    _FRAME_BASE,
    _FRAME_OTHER,
    _FRAME_TOOL,
    _J6,
    _LIMIT_LOWER,
    _LIMIT_UPPER,
    _LOWER,
    _MANIP,
    _NONE,
    _PARAMS,
    _QDOT,
    _ROWS,
    _SATURATED,
    _SV,
    _TWIST,
    _UPPER,
    _VMAX,
    STATUSES,
    acceleration_into,
    adaptive_damping,
    command_jacobian_into,
    damped_apply,
    joint_limit_gradient_into,
    joint_scale_range,
    max_task_scale_into,
    resolve_step,
    task_scaling_factor,
    velocity_bounds_into,
)
from .se3 import rotate_twist, so3_log
from .singularity_classes import ROWS, arm_structure

# This module's names and, re-exported, the compiled step's (the names velkin_core.resolver has always had).
__all__ = [
    "CLIK_GAIN", "DAMPING_EPSILON", "DAMPING_LAMBDA_MAX", "STATUSES", "Resolver", "Result", "check_damping", "check_twist",
    "damped_gains", "joint_limit_gradient", "max_task_scale", "pose_error",
    # resolver_kernels
    "acceleration_into", "adaptive_damping", "command_jacobian_into", "damped_apply", "joint_limit_gradient_into",
    "joint_scale_range", "max_task_scale_into", "resolve_step", "task_scaling_factor", "velocity_bounds_into",
]

CLIK_GAIN = 10.0
_FLOAT = np.dtype(np.float64)


def damped_gains(s, lambda2, tol):
    """G_i = s_i / (s_i^2 + lambda^2), 0 for s_i <= tol: the damped least-squares inverse V G U^T (1 / s_i undamped).
    numpy, for statics.tip_wrench's U G V^T; the step applies the same inverse in compiled code (``resolver_kernels.damped_apply``)."""
    if s[-1] <= tol:
        return s / np.where(s > tol, s * s + lambda2, np.inf)
    return s / (s * s + lambda2) if lambda2 else 1.0 / s


def max_task_scale(a, n, lo, hi):
    """(s, q_dot (n,)) of ``max_task_scale_into`` for float vectors a, n, lo, hi."""
    a, n, lo, hi = (np.ascontiguousarray(x, dtype=float) for x in (a, n, lo, hi))
    out = np.empty(a.shape)
    return max_task_scale_into(a, n, lo, hi, out), out


def joint_limit_gradient(q, lower, upper):
    """``joint_limit_gradient_into`` as a new array (n,)."""
    q, lower, upper = (np.ascontiguousarray(x, dtype=float) for x in (q, lower, upper))
    out = np.empty(q.shape)
    joint_limit_gradient_into(q, lower, upper, out)
    return out


def check_twist(twist, field_name="twist"):
    """A finite 6-vector [vx, vy, vz, wx, wy, wz]; anything else raises VelkinError naming the field."""
    return finite_vector(twist, field_name, ROWS)


def check_damping(damping):
    """'auto' (adaptive), 'none' or a fixed lambda >= 0 (float); anything else raises VelkinError naming ``damping``."""
    if isinstance(damping, str) and damping in ("auto", "none"):
        return damping
    if isinstance(damping, str):
        raise VelkinError(f"damping: expected 'auto', 'none' or a finite number >= 0, got {damping!r}")
    return positive(damping, "damping", allow_zero=True)


def pose_error(T, T_desired):
    """e = [p_d - p; log(R_d R^T)] (6,), base axes: the twist that moves T to T_d in unit time, to first order."""
    return np.concatenate([T_desired[:3, 3] - T[:3, 3], so3_log(T_desired[:3, :3] @ T[:3, :3].T)])


def _per_joint(values, robot, name):
    """(n,) finite values > 0, one per joint; anything else raises VelkinError naming the field and the joints."""
    v = np.asarray(values, dtype=float)
    if v.shape != (robot.n,):
        raise VelkinError(f"{name}: expected {robot.n} values for joints {list(robot.joint_names)}, got shape {v.shape}")
    bad = ~(np.isfinite(v) & (v > 0))
    if bad.any():
        raise VelkinError(f"{name}: values must be finite and > 0; bad for joint(s) {[robot.joint_names[i] for i in np.flatnonzero(bad)]}")
    return v


@dataclass(eq=False)
class Result:
    """Output of one step, owned by the Resolver and overwritten by its next call (copy what you keep).

    qdot (n,) rad/s or m/s; achieved_twist (6,) = J q_dot in the command frame, all six rows; scale
    in [0, 1] (1 unless the twist had to be scaled); status (STATUSES); singular_values of the
    weighted task Jacobian A = J D (those of J when the weights are 1); damping lambda; saturated
    (n,) bool, the joints held at a bound.
    """

    qdot: np.ndarray
    achieved_twist: np.ndarray
    scale: float
    status: str
    singular_values: np.ndarray
    damping: float
    saturated: np.ndarray


class Resolver:
    """The reusable workspace of the inverse-velocity loop (Pinocchio's Data): one per robot and control loop.

    task: rows to achieve (names 'vx'..'wz' or indices; default: the arm's natural task). weights
    (n,) > 0: joint weights, a heavier joint moves less. damping: 'auto' (adaptive, ``epsilon``,
    ``lambda_max``), 'none' (pseudo-inverse, ranks below numpy's tolerance dropped) or a fixed
    lambda >= 0. limits: apply velocity and position limits; ``velocity_limits`` (n,) overrides the
    model's, ``velocity_scale`` in (0, 1] scales them, ``position_margin`` (rad or m) keeps away from
    the position limits. centring_gain, manipulability_gain >= 0: the null-space objectives (1/s).
    """

    def __init__(
        self,
        robot,
        task=None,
        weights=None,
        damping="auto",
        epsilon=DAMPING_EPSILON,
        lambda_max=DAMPING_LAMBDA_MAX,
        limits=True,
        velocity_limits=None,
        velocity_scale=1.0,
        position_margin=0.0,
        centring_gain=0.0,
        manipulability_gain=0.0,
    ):
        n = robot.n
        self.robot = robot
        self.structure = arm_structure(robot, task)
        self.rows = list(self.structure.task)
        self.weights = np.ones(n) if weights is None else _per_joint(weights, robot, "weights")
        self.damping = check_damping(damping)
        self.epsilon = positive(epsilon, "epsilon")
        self.lambda_max = positive(lambda_max, "lambda_max", allow_zero=True)
        self.limits = bool(limits)
        vmax = robot.velocity_limits if velocity_limits is None else _per_joint(velocity_limits, robot, "velocity_limits")
        vmax = vmax * positive(velocity_scale, "velocity_scale", upper=1.0)
        margin = positive(position_margin, "position_margin", allow_zero=True)
        upper, lower = robot.upper - margin, robot.lower + margin
        narrow = upper < lower
        if narrow.any():
            names = [robot.joint_names[i] for i in np.flatnonzero(narrow)]
            raise VelkinError(f"position_margin: {margin} leaves no range for joint(s) {names}")
        self.centring_gain = positive(centring_gain, "centring_gain", allow_zero=True)
        self.manipulability_gain = positive(manipulability_gain, "manipulability_gain", allow_zero=True)
        m, k = len(self.rows), min(len(self.rows), n)
        # The workspace: everything a step reads and writes, allocated once (module constants name the rows).
        self._vecs = vecs = np.zeros((_ROWS, max(n, 6)))
        vecs[_D, :n] = 1.0 / np.sqrt(self.weights)
        vecs[_UPPER, :n], vecs[_LOWER, :n], vecs[_VMAX, :n] = upper, lower, vmax
        vecs[_LIMIT_LOWER, :n], vecs[_LIMIT_UPPER, :n] = robot.lower, robot.upper
        lambda2 = 0.0 if isinstance(self.damping, str) else self.damping**2
        vecs[_PARAMS, :4] = self.epsilon, self.lambda_max, lambda2, self.centring_gain
        mode = {"auto": _AUTO, "none": _NONE}.get(self.damping, _FIXED) if isinstance(self.damping, str) else _FIXED
        secondary = bool(self.centring_gain or self.manipulability_gain)
        self._slots = self._frame_slots()
        tip_link, tip_target = reference_target(robot)
        header = [mode, self.limits, self.structure.rank, secondary, m, tip_link]
        self._index = np.array(header + self.rows + [x for mode_link, _ in self._slots.values() for x in mode_link], dtype=np.int64)
        targets = [target for _, target in self._slots.values()]
        self._poses = np.zeros((n + 3 + len(targets), 3, 4))
        self._poses[n + 1] = tip_target[:3]
        for slot, target in enumerate(targets):
            self._poses[n + 3 + slot] = target[:3]
        self._slot = {name: slot for slot, name in enumerate(self._slots)}
        self._mats = np.zeros((5, max(6, n), n))
        self._flags = np.zeros((3, n), dtype=bool)
        self.result = Result(vecs[_QDOT, :n], vecs[_TWIST, :6], 1.0, "ok", vecs[_SV, :k], 0.0, self._flags[_SATURATED])
        vector = any_layout(np.zeros(n))
        buffers = (self._poses, self._mats, vecs, self._index, self._flags)
        self._step = specialization(resolve_step, robot.chain, vector, vector, numba.float64, numba.int64, *buffers)
        self._jacobian = specialization(command_jacobian_into, robot.chain, vector, numba.int64, self._poses, self._index, self._mats[_J6, :6])

    def _frame_slots(self):
        """name -> ((mode, link), target 4x4) for every command frame: 'base' and the base link (base axes), 'tool'
        and the tip (tool axes), every other named frame of the chain (its axes)."""
        robot = self.robot
        slots = {name: ((_FRAME_OTHER, link), offset) for name, (link, offset) in robot.frames.items()}
        for name in (robot.tip, "tool"):
            slots[name] = ((_FRAME_TOOL, robot.n), np.eye(4))
        for name in (robot.base, "base"):
            slots[name] = ((_FRAME_BASE, 0), np.eye(4))
        return slots

    # -- frames -------------------------------------------------------------------------------------

    def _check_frame(self, frame):
        if frame not in ("base", "tool") and frame not in self.robot.frames:
            raise VelkinError(f"frame: {frame!r} is not 'base', 'tool' or a frame of {self.robot.name!r}: {sorted(self.robot.frames)}")
        return self._slot[frame]

    def command_jacobian(self, q, frame="base"):
        """J (6, n): the tool origin's Jacobian in the command frame's axes, for one configuration."""
        slot = self._check_frame(frame)
        q = self._check_q(q)
        J6 = self._mats[_J6, :6]
        self._jacobian(self.robot.chain, q, slot, self._poses, self._index, J6)
        return J6.copy()

    def _frame_rotation(self, q, frame, T):
        """R_0F: the command frame's axes in the base frame (T: the tool pose)."""
        if frame == "base" or frame == self.robot.base:
            return np.eye(3)
        if frame == "tool" or frame == self.robot.tip:
            return T[:3, :3]
        return fk(self.robot, q, frame)[:3, :3]

    # -- the step -----------------------------------------------------------------------------------

    def step(self, q, twist, dt, frame="base"):
        """Result (the workspace's) for configuration q (n,), twist (6,) in ``frame``, control period dt (s)."""
        slot = self._slot.get(frame) if isinstance(frame, str) else None
        if not (
            type(q) is np.ndarray and q.dtype is _FLOAT and q.ndim == 1
            and type(twist) is np.ndarray and twist.dtype is _FLOAT and twist.ndim == 1
            and type(dt) is float and slot is not None
        ):  # the checked path: converts, or raises naming the field
            q, twist, dt = self._check_q(q), check_twist(twist), positive(dt, "dt")
            slot = self._check_frame(frame)
        return self._resolve(q, twist, dt, slot)

    def _resolve(self, q, xi, dt, slot):
        """Run the compiled step and fill the Result; bad input (found by the kernel) raises VelkinError."""
        if self.manipulability_gain:
            self._manipulability_term(self._check_q(q))
        status, scale, damping = self._step(self.robot.chain, q, xi, dt, slot, self._poses, self._mats, self._vecs, self._index, self._flags)
        if status < 0:
            self._check_q(q), check_twist(xi), positive(dt, "dt")  # raise the error that names the field
            raise VelkinError(f"q, twist, dt: rejected by the resolver: {q!r}, {xi!r}, {dt!r}")
        res = self.result
        res.status, res.scale, res.damping = STATUSES[status], scale, damping
        return res

    def _manipulability_term(self, q):
        """vecs[_MANIP] = k_m dw/dq (Yoshikawa 1985), of the base-frame task Jacobian: the kernel adds it to q_dot_0."""
        robot = self.robot
        dJ = jacobian_dot(robot, np.tile(q, (robot.n, 1)), np.eye(robot.n))[:, self.rows]
        gradient = manipulability_gradient(jacobian(robot, q)[self.rows], dJ, self.structure.rank)
        self._vecs[_MANIP, : robot.n] = self.manipulability_gain * gradient

    def track(self, q, pose, twist, dt, gain=CLIK_GAIN, frame="base"):
        """CLIK step: the desired tool pose T_d (4, 4, base frame) and its twist xi_d (6,) in ``frame``;
        commands xi_d + K e (base axes) with gain K (1/s, scalar or 6 values) to remove integration drift."""
        q = self._check_q(q)
        T_d = rigid_transform(pose, "pose")
        xi = check_twist(twist)
        dt = positive(dt, "dt")
        K = np.asarray(gain, dtype=float)
        K = np.full(6, K) if K.ndim == 0 else K
        if K.shape != (6,) or not np.all(np.isfinite(K) & (K >= 0)):
            raise VelkinError(f"gain: expected a finite number >= 0 or 6 of them (1/s), got {gain!r}")
        self._check_frame(frame)
        T = fk(self.robot, q)
        command = rotate_twist(self._frame_rotation(q, frame, T), xi) + K * pose_error(T, T_d)
        return self._resolve(q, command, dt, self._slot["base"])

    def acceleration(self, q, qdot, accel, frame="base"):
        """q_ddot (n,) = J^#(x_ddot - J_dot q_dot), x_ddot = d/dt of the twist's components in ``frame`` (base or tool),
        with the step's task rows, weights and damping; no limits."""
        q, qdot = self._check_q(q), self._check_q(qdot, "qdot")
        xdd = check_twist(accel, "accel")
        if frame not in ("base", "tool"):
            raise VelkinError(f"frame: {frame!r} is not 'base' or 'tool' for accelerations")
        J = jacobian(self.robot, q, frame=frame)
        rhs = xdd - jacobian_dot(self.robot, q, qdot, frame=frame) @ qdot
        out = np.empty(self.robot.n)
        acceleration_into(J, rhs, self._vecs, self._index, self._mats, out)
        return out

    def _check_q(self, q, field_name="q"):
        q = self.robot.check_q(q, field_name)
        if q.ndim != 1:
            raise VelkinError(f"{field_name}: expected one configuration ({self.robot.n},), got shape {q.shape}")
        return q
