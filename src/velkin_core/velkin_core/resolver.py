"""Inverse velocity: joint velocities for a commanded twist, exact where the arm can follow, graceful where it cannot.

Twists are [v; w]: the velocity of the tool origin and the angular velocity of the tool, relative to
the base, with components in the axes of the command frame: ``"base"``, ``"tool"`` or any link or
named frame of the chain (``Robot.frames``). Only the task rows count (``singularity.ArmStructure``:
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

Compiled: the whole step is one numba kernel (``resolve_step``: command-frame Jacobian, SVD by
one-sided Jacobi (velkin_core.linalg), damping, weights, SNS, position limits, null-space terms)
over buffers the Resolver allocates once (Pinocchio's Data); a step allocates nothing. With
U S = A V = W, the damped inverse is applied as D V diag(1 / (s_i^2 + lambda^2)) W^T b, which is
D V G U^T b without dividing by a small s_i. Only the manipulability gradient (manipulability_gain > 0)
is computed before the kernel, in numpy (jdot, singularity.manipulability_gradient).
"""

import math
from dataclasses import dataclass

import numba
import numpy as np

from .chain import BASE, TOOL, all_finite, jacobian_into, reference_pose_into
from .checks import finite_vector, positive, rigid_transform
from .errors import VelkinError
from .jdot import jacobian_dot
from .jit import any_layout, kernel, specialization
from .kinematics import fk, jacobian, reference_target
from .linalg import svd_jacobi
from .se3 import rotate_twist, so3_log
from .singularity import ROWS, arm_structure, manipulability_gradient

STATUSES = ("ok", "damped", "limited", "scaled")
DAMPING_EPSILON = 0.05
DAMPING_LAMBDA_MAX = 0.05
CLIK_GAIN = 10.0
_FEASIBILITY_TOL = 1e-12
_NULL_NOISE = 1e-12  # null-direction entries below this fraction of its largest are rounding noise
_EPS = float(np.finfo(float).eps)
_OK, _DAMPED, _LIMITED, _SCALED, _BAD_INPUT = 0, 1, 2, 3, -1
_AUTO, _NONE, _FIXED = 0, 1, 2  # damping modes
_FRAME_BASE, _FRAME_TOOL, _FRAME_OTHER = 0, 1, 2  # command frames: base axes, tool axes, a named frame's axes

# The workspace buffers (Resolver.__init__), one row each of ``vecs`` (width max(n, 6)):
_D, _DFREE, _UPPER, _LOWER, _VMAX, _HI, _LO, _A, _C, _FIXED_Q, _BEST_A, _BEST_C = range(12)
_QDOT, _TWIST, _SV, _S, _B, _W, _JF, _MANIP, _SECONDARY, _LIMIT_LOWER, _LIMIT_UPPER, _PARAMS = range(12, 24)
_ROWS = 24
_EPSILON, _LAMBDA_MAX, _LAMBDA2_FIXED, _CENTRING = range(4)  # in vecs[_PARAMS]
# ``mats`` (5, max(6, n), n): the command-frame Jacobian J6, its task rows J, A = J D_f, W = A V and V.
_J6, _JT, _AM, _WM, _VM = range(5)
# ``index`` (int64): a header, then the task rows, then (mode, link) per command frame slot.
_MODE, _LIMITS, _RANK, _SECONDARY_ON, _M, _TIP_LINK = range(6)
_HEADER = 6
# ``flags`` (3, n) bool: Result.saturated, the free joints, the best free set of the greedy SNS.
_SATURATED, _FREE, _BEST_FREE = range(3)
# ``poses`` (n + 3 + frames, 3, 4): link poses 0..n-1, the tool pose n, the tool's target n + 1 (tip link -> tool;
# chain.jacobian_into's layout), the command frame's pose n + 2, then each command frame slot's target.


@kernel
def adaptive_damping(sigma_min, epsilon, lambda_max):
    """lambda^2 = (1 - (s / eps)^2) lambda_max^2 for s < eps, else 0 (Nakamura & Hanafusa 1986; Chiaverini 1997)."""
    if sigma_min >= epsilon:
        return 0.0
    return (1.0 - (sigma_min / epsilon) ** 2) * lambda_max**2


def damped_gains(s, lambda2, tol):
    """G_i = s_i / (s_i^2 + lambda^2), 0 for s_i <= tol: the damped least-squares inverse V G U^T (1 / s_i undamped).
    numpy, for statics.tip_wrench's U G V^T; the step applies the same inverse in compiled code (``damped_apply``)."""
    if s[-1] <= tol:
        return s / np.where(s > tol, s * s + lambda2, np.inf)
    return s / (s * s + lambda2) if lambda2 else 1.0 / s


@kernel
def joint_scale_range(a, b, lo, hi):
    """(up, down): lo <= s a + b <= hi holds for down <= s <= up (one joint of Flacco's getTaskScalingFactor);
    a joint the task does not move (a = 0) allows every s if b is within its bounds (to 1e-12), none otherwise."""
    if a > 0.0:
        return (hi - b) / a, (lo - b) / a
    if a < 0.0:
        return (lo - b) / a, (hi - b) / a
    if b < lo - _FEASIBILITY_TOL or b > hi + _FEASIBILITY_TOL:
        return -np.inf, -np.inf
    return np.inf, -np.inf


@kernel
def task_scaling_factor(a, b, lo, hi):
    """Largest s in [0, 1] with lo <= s a + b <= hi, and the most critical joint (the first bound s a + b meets as s
    grows): Flacco, De Luca & Khatib 2012, getTaskScalingFactor. s = 0 when no s >= 0 is feasible."""
    up_min, down_max, critical = np.inf, -np.inf, 0
    for i in range(a.shape[0]):
        up, down = joint_scale_range(a[i], b[i], lo[i], hi[i])
        if up < up_min:
            up_min, critical = up, i
        down_max = max(down_max, down)
    return (min(1.0, up_min) if up_min >= max(down_max, 0.0) else 0.0), critical


@kernel
def _null_line(a, n, lo, hi):
    """(L, H, An) of a joint with n != 0: lo <= s a + y n <= hi reads L - s An <= y <= H - s An."""
    if n > 0.0:
        return lo / n, hi / n, a / n
    return hi / n, lo / n, a / n


@kernel
def max_task_scale_into(a, n, lo, hi, out):
    """The exact largest s in [0, 1] with lo <= s a + y n <= hi for some y: the task scaling of SNS when one
    null-space direction n is left (the linear program over (s, y), by Fourier-Motzkin elimination of y).

    Joint i with n_i != 0 bounds y from below by l_i(s) = L_i - s An_i and from above by u_i(s) = H_i - s An_i;
    a y exists iff l_i(s) <= u_j(s) for every pair (i, j), each pair a bound on s; joints with n_i = 0 bound s
    directly. Writes q_dot = s a + y n with y nearest 0 (the least-norm solution when a is orthogonal to n) into
    out and returns s.
    """
    count = a.shape[0]
    s_max, up_min, down_max, fixed = 1.0, np.inf, -np.inf, False
    for i in range(count):
        if n[i] == 0.0:
            fixed = True
            up, down = joint_scale_range(a[i], 0.0, lo[i], hi[i])
            up_min, down_max = min(up_min, up), max(down_max, down)
    if fixed:
        s_max = min(1.0, up_min) if up_min >= max(down_max, 0.0) else 0.0
    bound = np.inf
    for i in range(count):
        if n[i] != 0.0:
            L_i, _, An_i = _null_line(a[i], n[i], lo[i], hi[i])
            for j in range(count):
                if n[j] != 0.0:
                    _, H_j, An_j = _null_line(a[j], n[j], lo[j], hi[j])
                    slope = An_j - An_i  # l_i(s) - u_j(s) = (L_i - H_j) + s slope <= 0
                    if slope > 0.0:
                        bound = min(bound, (H_j - L_i) / slope)
    s_max = max(0.0, min(s_max, bound))
    y_low, y_high = -np.inf, np.inf
    for i in range(count):
        if n[i] != 0.0:
            L_i, H_i, An_i = _null_line(a[i], n[i], lo[i], hi[i])
            y_low, y_high = max(y_low, L_i - s_max * An_i), min(y_high, H_i - s_max * An_i)
    y = min(max(0.0, y_low), y_high)
    for i in range(count):
        out[i] = min(max(s_max * a[i] + y * n[i], lo[i]), hi[i])
    return s_max


def max_task_scale(a, n, lo, hi):
    """(s, q_dot (n,)) of ``max_task_scale_into`` for float vectors a, n, lo, hi."""
    a, n, lo, hi = (np.ascontiguousarray(x, dtype=float) for x in (a, n, lo, hi))
    out = np.empty(a.shape)
    return max_task_scale_into(a, n, lo, hi, out), out


@kernel
def joint_limit_gradient_into(q, lower, upper, out):
    """dH/dq of H = 1/2 sum ((q_i - mid_i) / (upper_i - lower_i))^2 (Liegeois 1977): 0 for joints without finite limits."""
    for i in range(q.shape[0]):
        span = upper[i] - lower[i]
        out[i] = (q[i] - 0.5 * (lower[i] + upper[i])) / (span * span) if math.isfinite(span) else 0.0


def joint_limit_gradient(q, lower, upper):
    """``joint_limit_gradient_into`` as a new array (n,)."""
    q, lower, upper = (np.ascontiguousarray(x, dtype=float) for x in (q, lower, upper))
    out = np.empty(q.shape)
    joint_limit_gradient_into(q, lower, upper, out)
    return out


@kernel
def velocity_bounds_into(q, dt, upper, lower, vmax, hi, lo):
    """hi, lo: |q_dot| <= v_max and q + q_dot dt inside [lower, upper] (margins applied); beyond a bound only motion
    back is allowed: hi = clip((upper - q) / dt, 0, v_max), lo = clip((lower - q) / dt, -v_max, 0)."""
    for i in range(q.shape[0]):
        hi[i] = min(max((upper[i] - q[i]) / dt, 0.0), vmax[i])
        lo[i] = min(max((lower[i] - q[i]) / dt, -vmax[i]), 0.0)


@kernel
def _lambda2(s, vecs, index):
    """lambda^2 of the damping mode: adaptive from s_r (r: the arm's task rank), none (0) or fixed."""
    mode = index[_MODE]
    if mode == _AUTO:
        return adaptive_damping(s[index[_RANK] - 1], vecs[_PARAMS, _EPSILON], vecs[_PARAMS, _LAMBDA_MAX])
    return 0.0 if mode == _NONE else vecs[_PARAMS, _LAMBDA2_FIXED]


@kernel
def damped_apply(W, V, s, k, tol, lambda2, d, rhs, w, out):
    """out = D V G U^T rhs with G_i = s_i / (s_i^2 + lambda^2) (0 for s_i <= tol), computed as
    D V diag(1 / (s_i^2 + lambda^2)) W^T rhs from W = A V = U S (damped least squares, Nakamura & Hanafusa 1986;
    Chiaverini 1997; the pseudo-inverse for lambda = 0). w (k,) is scratch."""
    m, n = W.shape
    for j in range(k):
        x = 0.0
        if s[j] > tol:
            for i in range(m):
                x += W[i, j] * rhs[i]
            x /= s[j] * s[j] + lambda2
        w[j] = x
    for i in range(n):
        x = 0.0
        for j in range(k):
            x += V[i, j] * w[j]
        out[i] = d[i] * x


@kernel
def _solve_free(J, b, saturated, lambda2, vecs, index, mats):
    """Over the free joints (saturated columns zeroed by D_f = dfree): a = D_f A_f^# b, the part that scales with
    the task, and c = fixed + D_f A_f^#(-J fixed), the rest (0 while nothing is saturated). Leaves the SVD of
    A_f = J D_f in mats (W, V) and vecs[_S]; returns lambda^2 (from this s when the given one is < 0: the whole
    arm's damping is kept while joints saturate) and the rank tolerance s_1 max(m, n) eps."""
    m, n = J.shape
    k = min(m, n)
    d, A, W, V, s = vecs[_DFREE], mats[_AM, :m], mats[_WM, :m], mats[_VM, :n], vecs[_S]
    for i in range(m):
        for j in range(n):
            A[i, j] = J[i, j] * d[j]
    svd_jacobi(A, W, s, V)
    if lambda2 < 0.0:
        lambda2 = _lambda2(s, vecs, index)
    tol = s[0] * max(m, n) * _EPS
    damped_apply(W, V, s, k, tol, lambda2, d, b, vecs[_W], vecs[_A])
    if saturated:
        fixed, jf, c = vecs[_FIXED_Q], vecs[_JF], vecs[_C]
        for i in range(m):
            x = 0.0
            for j in range(n):
                x += J[i, j] * fixed[j]
            jf[i] = x
        damped_apply(W, V, s, k, tol, lambda2, d, jf, vecs[_W], c)
        for i in range(n):
            c[i] = fixed[i] - c[i]
    return lambda2, tol


@kernel
def _count_above(s, k, tol):
    r = 0
    for j in range(k):
        if s[j] > tol:
            r += 1
    return r


@kernel
def _within(x, lo, hi):
    for i in range(x.shape[0]):
        if x[i] > hi[i] or x[i] < lo[i]:
            return False
    return True


@kernel
def _hold(x, lo, hi, out, free):
    """out = clip(x, lo, hi) (x may be out); the joints at a bound (to 1e-12) are not free. Returns their number."""
    held = 0
    for i in range(x.shape[0]):
        v = min(max(x[i], lo[i]), hi[i])
        out[i] = v
        free[i] = v < hi[i] - _FEASIBILITY_TOL and v > lo[i] + _FEASIBILITY_TOL
        held += not free[i]
    return held


@kernel
def _saturate_in_null_space(J, b, lambda2, full_rank, vecs, index, mats, flags):
    """SNS (Flacco, De Luca & Khatib 2012, Algorithm 1) for two or more redundant joints: saturate the most
    critical joint and redistribute the task over the others until q_dot is within the bounds; if the free
    joints lose the task's rank first, scale the task of the best saturation set seen. Leaves q_dot in
    vecs[_QDOT] and the final free set's SVD in the workspace; returns (scale, saturated joints, its rank)."""
    m, n = J.shape
    k = min(m, n)
    qdot, a, c, hi, lo = vecs[_QDOT, :n], vecs[_A, :n], vecs[_C, :n], vecs[_HI, :n], vecs[_LO, :n]
    fixed, dfree, d = vecs[_FIXED_Q], vecs[_DFREE], vecs[_D]
    free, best_free = flags[_FREE], flags[_BEST_FREE]
    best_a, best_c = vecs[_BEST_A], vecs[_BEST_C]
    best_scale, saturated, tol = -1.0, 0, 0.0
    for _ in range(n):
        factor, j = task_scaling_factor(a, c, lo, hi)
        if factor > best_scale:
            best_scale = factor
            for i in range(n):
                best_a[i], best_c[i], best_free[i] = a[i], c[i], free[i]
        fixed[j] = hi[j] if qdot[j] > hi[j] else lo[j]
        free[j], dfree[j] = False, 0.0
        saturated += 1
        _, tol = _solve_free(J, b, True, lambda2, vecs, index, mats)
        if _count_above(vecs[_S], k, tol) < full_rank:
            break  # the other joints cannot carry the task
        for i in range(n):
            qdot[i] = a[i] + c[i]
        if _within(qdot, lo, hi):
            return 1.0, saturated, _count_above(vecs[_S], k, tol)
    saturated = 0
    for i in range(n):
        free[i] = best_free[i]
        if free[i]:
            fixed[i], dfree[i] = 0.0, d[i]
        else:
            saturated += 1
            dfree[i] = 0.0
        qdot[i] = max(min(best_a[i] * best_scale + best_c[i], hi[i]), lo[i])  # rounding only: the set is feasible
    if index[_SECONDARY_ON]:  # the null space of the best set, for the secondary objective
        _, tol = _solve_free(J, b, saturated > 0, lambda2, vecs, index, mats)
    return best_scale, saturated, _count_above(vecs[_S], k, tol)


@kernel
def _add_secondary(q, rank, vecs, index, mats, flags):
    """q_dot += beta D N z, z = D^-1 q_dot_0 on the free joints, N = I - V_r V_r^T (the exact null space of A_f; V of
    the last solve), beta in [0, 1] the largest that keeps the limits. q_dot_0 = -k_c dH/dq (joint centring,
    Liegeois 1977) plus the manipulability term the Resolver left in vecs[_MANIP] (Yoshikawa 1985)."""
    n = q.shape[0]
    V, d, free = mats[_VM, :n], vecs[_D], flags[_FREE]
    z, t, secondary = vecs[_SECONDARY, :n], vecs[_W], vecs[_JF]
    centring = vecs[_PARAMS, _CENTRING]
    if centring:
        joint_limit_gradient_into(q, vecs[_LIMIT_LOWER, :n], vecs[_LIMIT_UPPER, :n], z)
    for i in range(n):
        q0 = -(centring * z[i]) if centring else 0.0
        z[i] = (q0 + vecs[_MANIP, i]) / d[i] if free[i] else 0.0
    for r in range(rank):  # t = V_r^T z
        x = 0.0
        for i in range(n):
            x += V[i, r] * z[i]
        t[r] = x
    for i in range(n):
        x = 0.0
        for r in range(rank):
            x += V[i, r] * t[r]
        secondary[i] = d[i] * (z[i] - x)
    qdot = vecs[_QDOT, :n]
    beta = task_scaling_factor(secondary[:n], qdot, vecs[_LO, :n], vecs[_HI, :n])[0] if index[_LIMITS] else 1.0
    for i in range(n):
        qdot[i] += beta * secondary[i]


@kernel
def command_jacobian_into(chain, q, frame, poses, index, J6):
    """J6 (6, n): the tool origin's Jacobian in the axes of command frame slot ``frame``: base axes (Spong's J),
    tool axes (Craig's ^N J) or a named frame F's, [R_0F^T v; R_0F^T w]. False (nothing computed) unless q is valid."""
    n = chain.shape[0]
    slot = _HEADER + index[_M] + 2 * frame
    mode, link = index[slot], index[slot + 1]
    code = TOOL if mode == _FRAME_TOOL else BASE
    if not jacobian_into(chain, q, index[_TIP_LINK], code, poses, J6):
        return False
    if mode == _FRAME_OTHER:
        R = poses[n + 2]
        reference_pose_into(poses, link, poses[n + 3 + frame], R)
        for c in range(n):
            for h in (0, 3):
                x, y, z = J6[h, c], J6[h + 1, c], J6[h + 2, c]
                J6[h, c] = R[0, 0] * x + R[1, 0] * y + R[2, 0] * z
                J6[h + 1, c] = R[0, 1] * x + R[1, 1] * y + R[2, 1] * z
                J6[h + 2, c] = R[0, 2] * x + R[1, 2] * y + R[2, 2] * z
    return True


@kernel
def _task_rows(J6, xi, index, J, b):
    """J = the task rows of J6, b = those of xi."""
    for r in range(J.shape[0]):
        row = index[_HEADER + r]
        b[r] = xi[row]
        for c in range(J.shape[1]):
            J[r, c] = J6[row, c]


@kernel
def _reset(vecs, flags, n):
    """Every joint free, nothing fixed: what the previous step's limits changed."""
    for i in range(n):
        flags[_FREE, i] = True
        vecs[_FIXED_Q, i] = 0.0
        vecs[_C, i] = 0.0
        vecs[_DFREE, i] = vecs[_D, i]


@kernel
def resolve_step(chain, q, xi, dt, frame, poses, mats, vecs, index, flags):
    """One step (module docstring) for q (n,), twist xi (6,) in command frame slot ``frame`` and period dt.

    Writes the Result's buffers (vecs[_QDOT], vecs[_TWIST], vecs[_SV], flags[_SATURATED]) and returns
    (status code, scale, damping lambda); the status is -1 (and nothing is written) for a q, xi or dt that is
    not finite or of the wrong length.
    """
    n, m = chain.shape[0], index[_M]
    k = min(m, n)
    if not (xi.shape[0] == 6 and math.isfinite(dt) and dt > 0.0):
        return _BAD_INPUT, 1.0, 0.0
    for v in xi:
        if not math.isfinite(v):
            return _BAD_INPUT, 1.0, 0.0
    J6 = mats[_J6, :6]
    if not command_jacobian_into(chain, q, frame, poses, index, J6):
        return _BAD_INPUT, 1.0, 0.0
    J, b = mats[_JT, :m], vecs[_B, :m]
    _task_rows(J6, xi, index, J, b)
    _reset(vecs, flags, n)
    limits = index[_LIMITS] != 0
    hi, lo, qdot, a, free = vecs[_HI, :n], vecs[_LO, :n], vecs[_QDOT, :n], vecs[_A, :n], flags[_FREE]
    if limits:
        velocity_bounds_into(q, dt, vecs[_UPPER], vecs[_LOWER], vecs[_VMAX], hi, lo)
    lambda2, tol = _solve_free(J, b, False, -1.0, vecs, index, mats)
    s = vecs[_S]
    for j in range(k):
        vecs[_SV, j] = s[j]
    scale, saturated, rank = 1.0, 0, _count_above(s, k, tol)
    for i in range(n):
        qdot[i] = a[i]
    if limits and not _within(qdot, lo, hi):
        redundancy = n - rank
        if redundancy == 0:  # no joint can take over: scale by the factor of the most critical joint
            scale = task_scaling_factor(a, vecs[_C, :n], lo, hi)[0]
            for i in range(n):
                qdot[i] = scale * a[i]
            saturated = _hold(qdot, lo, hi, qdot, free)
        elif redundancy == 1 and all_finite(hi) and all_finite(lo):
            null = vecs[_SECONDARY, :n]  # D v_r, the one null-space direction
            largest = 0.0
            for i in range(n):
                null[i] = vecs[_D, i] * mats[_VM, i, rank]
                largest = max(largest, abs(null[i]))
            for i in range(n):  # rounding noise, not motion: a joint the direction does not move (see max_task_scale)
                if abs(null[i]) <= _NULL_NOISE * largest:
                    null[i] = 0.0
            scale = max_task_scale_into(a, null, lo, hi, qdot)
            saturated = _hold(qdot, lo, hi, qdot, free)
        else:
            scale, saturated, rank = _saturate_in_null_space(J, b, lambda2, rank, vecs, index, mats, flags)
    if index[_SECONDARY_ON] and n - saturated > rank:
        _add_secondary(q, rank, vecs, index, mats, flags)
    for r in range(6):  # the achieved twist J q_dot, all six rows
        x = 0.0
        for c in range(n):
            x += J6[r, c] * qdot[c]
        vecs[_TWIST, r] = x
    for i in range(n):
        flags[_SATURATED, i] = not free[i]
    status = _SCALED if scale < 1.0 else _LIMITED if saturated else _DAMPED if lambda2 > 0.0 else _OK
    return status, scale, math.sqrt(lambda2)


@kernel
def acceleration_into(J6, rhs, vecs, index, mats, out):
    """q_ddot = D A^#_lambda rhs over the task rows of J6 (6, n) and rhs (6,), with the Resolver's weights and
    damping (no limits): the weighted damped least-squares solve of the step, into out (n,)."""
    n, m = J6.shape[1], index[_M]
    J, b = mats[_JT, :m], vecs[_B, :m]
    _task_rows(J6, rhs, index, J, b)
    for i in range(n):
        vecs[_DFREE, i] = vecs[_D, i]
    _solve_free(J, b, False, -1.0, vecs, index, mats)
    for i in range(n):
        out[i] = vecs[_A, i]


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


_FLOAT = np.dtype(np.float64)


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
