"""Test oracle only: the numpy resolver as it was before the compiled kernels (velkin_core.resolver at commit cddbddf).

test_resolver.py compares the compiled Resolver with it on random robots, twists and limits (saturated
and singular cases too). Not part of the product: the formulas are documented in velkin_core.resolver.
"""

import math
from dataclasses import dataclass

import numpy as np

from velkin_core.checks import finite_vector, positive, rigid_transform
from velkin_core.errors import VelkinError
from velkin_core.jdot import jacobian_dot
from velkin_core.kinematics import fk, jacobian
from velkin_core.se3 import rotate_twist, so3_log
from velkin_core.singularity import ROWS, arm_structure, manipulability_gradient, rank_tolerance

STATUSES = ("ok", "damped", "limited", "scaled")
DAMPING_EPSILON = 0.05
DAMPING_LAMBDA_MAX = 0.05
CLIK_GAIN = 10.0
_FEASIBILITY_TOL = 1e-12


def adaptive_damping(sigma_min, epsilon, lambda_max):
    """lambda^2 = (1 - (s / eps)^2) lambda_max^2 for s < eps, else 0 (Nakamura & Hanafusa 1986; Chiaverini 1997)."""
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2


def damped_gains(s, lambda2, tol):
    """G_i = s_i / (s_i^2 + lambda^2), 0 for s_i <= tol: the damped least-squares inverse V G U^T (1 / s_i undamped)."""
    if s[-1] <= tol:
        return s / np.where(s > tol, s * s + lambda2, np.inf)
    return s / (s * s + lambda2) if lambda2 else 1.0 / s


def task_scaling_factor(a, b, lo, hi):
    """Largest s in [0, 1] with lo <= s a + b <= hi, and the most critical joint (the first bound s a + b meets as s
    grows): Flacco, De Luca & Khatib 2012, getTaskScalingFactor. s = 0 when no s >= 0 is feasible."""
    rising, moving = a > 0, a != 0
    up = np.divide(np.where(rising, hi, lo) - b, a, out=np.full(a.shape, np.inf), where=moving)
    down = np.divide(np.where(rising, lo, hi) - b, a, out=np.full(a.shape, -np.inf), where=moving)
    if not moving.all():  # a joint the task does not move must already be within its bounds
        up[~moving & ((b < lo - _FEASIBILITY_TOL) | (b > hi + _FEASIBILITY_TOL))] = -np.inf
    j = int(up.argmin())
    s_max, s_min = up[j], down.max()
    return (min(1.0, float(s_max)) if s_max >= max(s_min, 0.0) else 0.0), j


def max_task_scale(a, n, lo, hi):
    """The exact largest s in [0, 1] with lo <= s a + y n <= hi for some y: the task scaling of SNS when one
    null-space direction n is left (the linear program over (s, y), by Fourier-Motzkin elimination of y).

    Joint i with n_i != 0 bounds y from below by l_i(s) and from above by u_i(s) (lines in s, sides by the sign
    of n_i); a y exists iff l_i(s) <= u_j(s) for every pair (i, j), each pair a bound on s; joints with n_i = 0
    bound s directly. Returns (s, q_dot) with y nearest 0: the least-norm solution when a is orthogonal to n.
    """
    m = n != 0
    fixed = ~m
    s_max = task_scaling_factor(a[fixed], np.zeros(int(fixed.sum())), lo[fixed], hi[fixed])[0] if fixed.any() else 1.0
    rising = n[m] > 0
    L = np.where(rising, lo[m], hi[m]) / n[m]  # l_i(s) = L_i - s An_i
    H = np.where(rising, hi[m], lo[m]) / n[m]  # u_j(s) = H_j - s An_j
    An = a[m] / n[m]
    slope = An[None, :] - An[:, None]  # l_i(s) - u_j(s) = (L_i - H_j) + s slope_ij <= 0
    bound = np.divide(H[None, :] - L[:, None], slope, out=np.full(slope.shape, np.inf), where=slope > 0)
    s_max = max(0.0, min(s_max, float(bound.min())))
    y = min(max(0.0, float((L - s_max * An).max())), float((H - s_max * An).min()))
    return s_max, np.clip(s_max * a + y * n, lo, hi)


def pose_error(T, T_desired):
    """e = [p_d - p; log(R_d R^T)] (6,), base axes: the twist that moves T to T_d in unit time, to first order."""
    return np.concatenate([T_desired[:3, 3] - T[:3, 3], so3_log(T_desired[:3, :3] @ T[:3, :3].T)])


def joint_limit_gradient(q, lower, upper):
    """dH/dq of H = 1/2 sum ((q_i - mid_i) / (upper_i - lower_i))^2 (Liegeois 1977): 0 for joints without finite limits."""
    span = upper - lower
    with np.errstate(invalid="ignore"):
        g = (q - 0.5 * (lower + upper)) / (span * span)
    return np.where(np.isfinite(span), g, 0.0)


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
        self._all_rows = self.rows == list(range(6))
        self.weights = np.ones(n) if weights is None else _per_joint(weights, robot, "weights")
        self._unit_weights = bool(np.all(self.weights == 1.0))
        self._d = 1.0 / np.sqrt(self.weights)
        self.damping = check_damping(damping)
        self.epsilon = positive(epsilon, "epsilon")
        self.lambda_max = positive(lambda_max, "lambda_max", allow_zero=True)
        self.limits = bool(limits)
        vmax = robot.velocity_limits if velocity_limits is None else _per_joint(velocity_limits, robot, "velocity_limits")
        self._vmax = vmax * positive(velocity_scale, "velocity_scale", upper=1.0)
        margin = positive(position_margin, "position_margin", allow_zero=True)
        self._position = np.array([robot.upper - margin, robot.lower + margin])  # (2, n): upper; lower
        self._clip_low = np.array([np.zeros(n), -self._vmax])
        self._clip_high = np.array([self._vmax, np.zeros(n)])
        narrow = self._position[0] < self._position[1]
        if narrow.any():
            names = [robot.joint_names[i] for i in np.flatnonzero(narrow)]
            raise VelkinError(f"position_margin: {margin} leaves no range for joint(s) {names}")
        self.centring_gain = positive(centring_gain, "centring_gain", allow_zero=True)
        self.manipulability_gain = positive(manipulability_gain, "manipulability_gain", allow_zero=True)
        m, k = len(self.rows), min(len(self.rows), n)
        # Workspace: everything the step writes, allocated once.
        self._A = np.empty((m, n))
        self._bounds_buffer = np.empty((2, n))
        self._hi, self._lo = self._bounds_buffer
        self._free, self._fixed, self._dfree, self._saturated, self._dirty = np.ones(n, bool), np.zeros(n), self._d.copy(), 0, False
        self._tol_factor = max(m, n) * np.finfo(float).eps  # rank_tolerance
        self._a, self._c = np.empty(n), np.zeros(n)
        self._best_a, self._best_c, self._best_free = np.empty(n), np.empty(n), np.ones(n, bool)
        self._eye = np.eye(n)
        self.result = Result(np.zeros(n), np.zeros(6), 1.0, "ok", np.zeros(k), 0.0, np.zeros(n, bool))

    # -- frames -------------------------------------------------------------------------------------

    def _check_frame(self, frame):
        if frame not in ("base", "tool") and frame not in self.robot.frames:
            raise VelkinError(f"frame: {frame!r} is not 'base', 'tool' or a frame of {self.robot.name!r}: {sorted(self.robot.frames)}")

    def command_jacobian(self, q, frame="base"):
        """J (6, n): the tool origin's Jacobian in the command frame's axes, for one configuration."""
        self._check_frame(frame)
        if frame == "base" or frame == self.robot.base:
            return jacobian(self.robot, q)
        if frame == "tool" or frame == self.robot.tip:
            return jacobian(self.robot, q, frame="tool")
        R = fk(self.robot, q, frame)[:3, :3]
        J = jacobian(self.robot, q)
        return np.concatenate([R.T @ J[:3], R.T @ J[3:]])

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
        q = self._check_q(q)
        xi = check_twist(twist)
        dt = positive(dt, "dt")
        return self._resolve(q, self.command_jacobian(q, frame), xi, dt)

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
        J, T = jacobian(self.robot, q, with_pose=True)
        command = rotate_twist(self._frame_rotation(q, frame, T), xi) + K * pose_error(T, T_d)
        return self._resolve(q, J, command, dt)

    def acceleration(self, q, qdot, accel, frame="base"):
        """q_ddot (n,) = J^#(x_ddot - J_dot q_dot), x_ddot = d/dt of the twist's components in ``frame`` (base or tool),
        with the step's task rows, weights and damping; no limits."""
        q, qdot = self._check_q(q), self._check_q(qdot, "qdot")
        xdd = check_twist(accel, "accel")
        if frame not in ("base", "tool"):
            raise VelkinError(f"frame: {frame!r} is not 'base' or 'tool' for accelerations")
        J = jacobian(self.robot, q, frame=frame)
        rhs = xdd - jacobian_dot(self.robot, q, qdot, frame=frame) @ qdot
        A = J[self.rows] * self._d
        U, s, Vt = np.linalg.svd(A, full_matrices=False)
        g = damped_gains(s, self._lambda2(s), rank_tolerance(s, A.shape))
        return self._d * (Vt.T @ (g * (U.T @ rhs[self.rows])))

    def _check_q(self, q, field_name="q"):
        q = self.robot.check_q(q, field_name)
        if q.ndim != 1:
            raise VelkinError(f"{field_name}: expected one configuration ({self.robot.n},), got shape {q.shape}")
        return q

    def _lambda2(self, s):
        if self.damping == "auto":
            return adaptive_damping(s[self.structure.rank - 1], self.epsilon, self.lambda_max)
        return 0.0 if self.damping == "none" else self.damping**2

    def _bounds(self, q, dt):
        """hi, lo: |q_dot| <= v_max and q + q_dot dt inside [lower, upper] (margins applied); beyond a bound only
        motion back is allowed: hi = clip((upper - q) / dt, 0, v_max), lo = clip((lower - q) / dt, -v_max, 0)."""
        B = self._bounds_buffer
        np.subtract(self._position, q, out=B)
        B /= dt
        np.maximum(B, self._clip_low, out=B)
        np.minimum(B, self._clip_high, out=B)

    def _solve_free(self, J, b, lambda2=None):
        """Over the free joints (saturated columns zeroed): a = D A_f^# b, the part that scales with the task, and
        c = fixed + D A_f^#(-J fixed), the rest (0 while nothing is saturated). Returns the SVD (U, s, Vt) of A_f
        (V square: its last rows span the null space), lambda^2 (from this s unless given: the whole arm's damping
        is kept while joints saturate) and the rank tolerance."""
        d = self._dfree
        plain = self._unit_weights and not self._saturated  # A = J: skip the scaling
        A = J if plain else np.multiply(J, d, out=self._A)
        U, s, Vt = np.linalg.svd(A)
        k = s.size
        if lambda2 is None:
            lambda2 = self._lambda2(s)
        tol = s[0] * self._tol_factor
        DVG = Vt[:k].T * damped_gains(s, lambda2, tol)
        if not plain:
            DVG *= d[:, None]
        Uk = U[:, :k]
        np.matmul(DVG, Uk.T @ b, out=self._a)
        if self._saturated:
            np.matmul(DVG, Uk.T @ (J @ self._fixed), out=self._c)
            np.subtract(self._fixed, self._c, out=self._c)
        return U, s, Vt, lambda2, tol

    def _saturate(self, j, value):
        self._fixed[j] = value
        self._free[j] = False
        self._dfree[j] = 0.0
        self._saturated += 1

    def _resolve(self, q, J6, xi, dt):
        """The step for the command-frame Jacobian J6 (6, n) and twist xi (6,) (module docstring)."""
        res = self.result
        J = J6 if self._all_rows else J6[self.rows]
        b = xi if self._all_rows else xi[self.rows]
        free, qdot = self._free, res.qdot
        if self._dirty:  # reset what the previous step's limits changed
            free.fill(True)
            res.saturated.fill(False)
            self._fixed.fill(0.0)
            self._c.fill(0.0)
            self._dfree[:] = self._d
            self._saturated, self._dirty = 0, False
        if self.limits:
            self._bounds(q, dt)
        U, s, Vt, lambda2, tol = self._solve_free(J, b)
        res.singular_values[:] = s
        res.damping = math.sqrt(lambda2)
        scale, rank = 1.0, int(np.count_nonzero(s > tol))
        np.copyto(qdot, self._a)
        if self.limits and not self._within(qdot):
            self._dirty = True
            redundancy = self.robot.n - rank
            if redundancy == 0:  # no joint can take over: scale by the factor of the most critical joint
                scale = task_scaling_factor(self._a, self._c, self._lo, self._hi)[0]
                self._hold(scale * self._a)
            elif redundancy == 1 and np.isfinite(self._bounds_buffer).all():
                scale, exact = max_task_scale(self._a, self._d * Vt[rank], self._lo, self._hi)
                self._hold(exact)
            else:
                scale, (U, s, Vt, tol) = self._saturate_in_null_space(J, b, lambda2, rank)
                rank = int(np.count_nonzero(s > tol))
        if (self.centring_gain or self.manipulability_gain) and self.robot.n - self._saturated > rank:
            self._add_secondary(q, Vt[:rank], qdot)
        np.matmul(J6, qdot, out=res.achieved_twist)
        if self._saturated:
            np.logical_not(free, out=res.saturated)
        res.scale = scale
        res.status = "scaled" if scale < 1.0 else "limited" if self._saturated else "damped" if lambda2 > 0 else "ok"
        return res

    def _hold(self, qdot):
        """Take q_dot (within the bounds) as the result; the joints at a bound count as saturated."""
        out = self.result.qdot
        np.clip(qdot, self._lo, self._hi, out=out)
        self._free[:] = (out < self._hi - _FEASIBILITY_TOL) & (out > self._lo + _FEASIBILITY_TOL)
        self._saturated = int(np.count_nonzero(~self._free))

    def _saturate_in_null_space(self, J, b, lambda2, full_rank):
        """SNS (Flacco, De Luca & Khatib 2012, Algorithm 1) for two or more redundant joints: saturate the most
        critical joint and redistribute the task over the others until q_dot is within the bounds; if the free
        joints lose the task's rank first, scale the task of the best saturation set seen. Leaves q_dot in
        result.qdot; returns (scale, (U, s, Vt, tol) of the final free set)."""
        qdot, free = self.result.qdot, self._free
        best_scale = -1.0
        for _ in range(self.robot.n):
            factor, j = task_scaling_factor(self._a, self._c, self._lo, self._hi)
            if factor > best_scale:
                best_scale = factor
                self._best_a[:], self._best_c[:], self._best_free[:] = self._a, self._c, free
            self._saturate(j, self._hi[j] if qdot[j] > self._hi[j] else self._lo[j])
            U, s, Vt, _, tol = self._solve_free(J, b, lambda2)
            if np.count_nonzero(s > tol) < full_rank:
                break  # the other joints cannot carry the task
            np.add(self._a, self._c, out=qdot)
            if self._within(qdot):
                return 1.0, (U, s, Vt, tol)
        free[:] = self._best_free
        self._fixed *= ~free
        np.multiply(self._d, free, out=self._dfree)
        self._saturated = int(np.count_nonzero(~free))
        np.multiply(self._best_a, best_scale, out=qdot)
        qdot += self._best_c
        np.minimum(qdot, self._hi, out=qdot)  # rounding only: the scaled set is feasible
        np.maximum(qdot, self._lo, out=qdot)
        if self.centring_gain or self.manipulability_gain:  # the null space of the best set, for the secondary
            U, s, Vt, _, tol = self._solve_free(J, b, lambda2)
        return best_scale, (U, s, Vt, tol)

    def _within(self, qdot):
        return not ((qdot > self._hi).any() or (qdot < self._lo).any())

    def _add_secondary(self, q, Vr, qdot):
        """qdot += beta D N z, z = D^-1 qdot_0 on the free joints, N = I - V_r^T V_r (exact null space of A_f),
        beta in [0, 1] the largest that keeps the limits."""
        robot = self.robot
        q0 = np.zeros(robot.n)
        if self.centring_gain:
            q0 -= self.centring_gain * joint_limit_gradient(q, robot.lower, robot.upper)
        if self.manipulability_gain:
            dJ = jacobian_dot(robot, np.tile(q, (robot.n, 1)), self._eye)[:, self.rows]
            q0 += self.manipulability_gain * manipulability_gradient(jacobian(robot, q)[self.rows], dJ, self.structure.rank)
        z = q0 / self._d * self._free
        secondary = self._d * (z - Vr.T @ (Vr @ z))
        beta = task_scaling_factor(secondary, qdot, self._lo, self._hi)[0] if self.limits else 1.0
        qdot += beta * secondary
