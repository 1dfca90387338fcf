"""The Resolver's step in compiled code: one fused numba kernel (``resolve_step``) over the buffers the
``resolver.Resolver`` allocates once (Pinocchio's Data), and the kernels it is made of.

The step, for the method and its sources see velkin_core.resolver's docstring: the command-frame
Jacobian (``command_jacobian_into``) and its task rows, the SVD of A = J D by one-sided Jacobi
(velkin_core.linalg), adaptive damping (Nakamura & Hanafusa 1986; Chiaverini 1997), the velocity and
position bounds, saturation in the null space (Flacco, De Luca & Khatib 2012: ``task_scaling_factor``,
``max_task_scale_into``, their Algorithm 1) and the null-space objectives (joint centring, Liegeois 1977;
the manipulability term, Yoshikawa 1985). A step allocates nothing. With U S = A V = W, the damped inverse
is applied as D V diag(1 / (s_i^2 + lambda^2)) W^T b, which is D V G U^T b without dividing by a small s_i.
``acceleration_into`` is the same weighted damped solve without limits.

The layout below (the rows of ``vecs``, the planes of ``mats``, the header of ``index``, ``flags`` and
``poses``) is the contract between these kernels and the Resolver, which allocates and fills the buffers.
"""

import math

import numpy as np

from .chain import BASE, TOOL, all_finite, jacobian_into, reference_pose_into
from .conventions import STATUSES  # indexed by the status codes below
from .jit import kernel
from .linalg import svd_jacobi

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


@kernel
def joint_limit_gradient_into(q, lower, upper, out):
    """dH/dq of H = 1/2 sum ((q_i - mid_i) / (upper_i - lower_i))^2 (Liegeois 1977): 0 for joints without finite limits."""
    for i in range(q.shape[0]):
        span = upper[i] - lower[i]
        out[i] = (q[i] - 0.5 * (lower[i] + upper[i])) / (span * span) if math.isfinite(span) else 0.0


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
    """One step (velkin_core.resolver's docstring) for q (n,), twist xi (6,) in command frame slot ``frame`` and period dt.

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
            for i in range(n):  # rounding noise, not motion: a joint the direction does not move (resolver's docstring)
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
