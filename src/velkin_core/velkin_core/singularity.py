"""Singularity analysis from the SVD of the Jacobian, for one configuration (n,) or a batch (N, n).

The Jacobian is ``kinematics.jacobian`` in the ``base`` frame: velocity of the tool origin, base
axes. Only the rows of the arm's task count (``ArmStructure.task``): all six for n >= 6; for
shorter arms the rows their motion spans, e.g. vx, vy for planar2r, vx, vy, vz, wz for the SCARA.
r is the generic rank of the task Jacobian (its rank at a regular configuration).

Metrics: singular values s1 >= s2 >= ...; numerical rank (s_i > tol, ``rank_tolerance``);
Yoshikawa's manipulability w = s1 ... s_r = sqrt(det(J J^T)) (Yoshikawa 1985; Lynch & Park
sec. 5.4, mu_3); condition number s1 / s_r and its inverse; s_r, the smallest singular value. Each
also for the translational rows J_v and the rotational rows J_w alone. Ellipsoids (Lynch & Park
sec. 5.4, seed 004): principal axes of J_v J_v^T (J_w J_w^T) with semi-axes its singular values;
the force (moment) ellipsoid of (J_v J_v^T)^-1 has the same axes and semi-axes 1 / s_i.

A configuration is singular when s_r <= ``sigma_threshold``; then the lost directions are the
left singular vectors u_i (i <= r) with s_i <= threshold and the null space the right singular
vectors of those and of the always-free directions (i > number of rows).

Classes (public names, ``CLASSES``; Spong sec. 4.9, seeds 000 and 003) are geometric conditions
tested on the model's joint axes. The arm joints are the first r_v (generic rank of J_v), the
wrist joints the rest. W is the wrist point: the centre of a spherical wrist; otherwise, for the
elbow test, the point of the first wrist axis nearest the second (UR: on axis 4) and, for the
shoulder test, the point where the last two axes meet (UR: wrist 2 and 3); the tool origin for
arms without a wrist.

- ``"wrist"``: the wrist axes lose a direction, det[z4 z5 z6] = 0 (theta5 = 0 or pi on spherical
  and UR-type wrists): det(J22) = 0 of the decoupled split det(J) = det(J11) det(J22).
- ``"elbow"``: the parallel elbow axes and W are coplanar, the arm stretched or folded (theta3 = 0
  or pi on the elbow arm, PUMA and UR; theta2 = 0 or pi on the SCARA and planar arms).
- ``"shoulder"``: W on the axis of joint 1 (z0), or, with a shoulder offset, in the plane through
  z0 parallel to joint 2's axis: joint 1 no longer moves it independently.

For a spherical wrist these are the factors of det(J11) and det(J22); for the UR family (three
parallel axes, the last two axes meeting) the same three factors divide det(J). Arms with more
than six joints get no class. Kinds (``KINDS``): ``"boundary"`` when, to second order, the tool can
leave only to one side along the lost direction (a fold: stretched, folded, or a shoulder offset's
inner cylinder); ``"interior"`` when it can move both ways or the second-order term vanishes (aligned
axes). The test runs at the nearest singular configuration (``SingularityAnalyzer.nearest_singular``).

Batches (``SingularityAnalyzer.metrics``) run in compiled code (``batch_metrics``), allocation-free:
the singular values come from the eigenvalues of the Gram matrices J J^T (of the task rows and of
the 3x3 blocks of J_v, J_w; Jacobi rotations over blocks of 64 configurations): values below
~1e-7 s1 are not resolved, far below any useful threshold (above 1e-3 s1 they equal the SVD's
to 1e-12). Chunks of the batch run on a small thread pool (the kernels release the GIL). One
configuration (``analyze``) uses numpy's SVD, which also gives the singular vectors.
"""

import math
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from .chain import BASE, jacobian_columns_into, link_poses_into, reference_pose_into
from .chain import cross as cross3  # the compiled tuple form; `cross` below is the numpy one of kinematics
from .errors import VelkinError
from .jdot import jacobian_dot
from .jit import kernel
from .kinematics import cross, jacobian, reference_target

ROWS = ("vx", "vy", "vz", "wx", "wy", "wz")
CLASSES = ("wrist", "elbow", "shoulder")
KINDS = ("boundary", "interior")
SIGMA_THRESHOLD = 1e-3
CLASS_THRESHOLD = 0.01
_SAMPLES = 6
_PARALLEL = 1e-9
_BATCH_CHUNK = 4096  # configurations per thread-pool task
_BLOCK = 64  # configurations per Jacobi block (batch_metrics)
GRAM_RANK_RTOL = 1e-7  # rank tolerance relative to s1 for Gram-matrix singular values (batches)
_POOL = ThreadPoolExecutor(max(1, min(os.cpu_count() or 1, 8)), thread_name_prefix="velkin-singularity")


# --- compiled kernels: one configuration at a time; batches loop inside compiled code ---------------------


@kernel
def _dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def _perpendicular_into(x, z, out):
    """out = x - (x.z) z: the part of x orthogonal to the unit vector z."""
    d = _dot3(x, z)
    for i in range(3):
        out[i] = x[i] - d * z[i]


@kernel
def axis_lines_into(J, p, z, o):
    """Joint axes as lines from a base-frame Jacobian J (6, n) at the tool point p (3,): unit directions z (n, 3) and
    the points o (n, 3) on them nearest p. Revolute columns are [z x (p - o); z] (Spong eq. 4.53), so o = p + z x v."""
    for i in range(J.shape[1]):
        z[i, 0], z[i, 1], z[i, 2] = J[3, i], J[4, i], J[5, i]
        zv = cross3(z[i], (J[0, i], J[1, i], J[2, i]))
        o[i, 0], o[i, 1], o[i, 2] = p[0] + zv[0], p[1] + zv[1], p[2] + zv[2]


@kernel
def closest_point_into(o1, d1, o2, d2, out):
    """Point of line (o1, d1) nearest line (o2, d2), unit directions, not parallel: o1 + s d1 with
    s = (b e - d) / (1 - b^2), b = d1.d2, d = d1.(o1 - o2), e = d2.(o1 - o2)."""
    w0, w1, w2 = o1[0] - o2[0], o1[1] - o2[1], o1[2] - o2[2]
    b = _dot3(d1, d2)
    e = d2[0] * w0 + d2[1] * w1 + d2[2] * w2
    d = d1[0] * w0 + d1[1] * w1 + d1[2] * w2
    s = (b * e - d) / (1.0 - b * b)
    for i in range(3):
        out[i] = o1[i] + s * d1[i]


@kernel
def class_measures_into(J, p, wrist, elbow, shoulder, reach, z, o, scratch, out):
    """Class measures (module docstring) of one configuration into out (3,) in the order of CLASSES, NaN where a
    class does not apply: J (6, n) base frame at the tool point p (3,); wrist: wrist joint indices (0..3 of them);
    elbow: the parallel elbow pair or (-1, -1); shoulder: whether the shoulder class applies; reach: the length
    scale; z, o (n, 3) and scratch (5, 3): caller-owned buffers.

    wrist: |det[z_a z_b z_c]| for three wrist axes, |z_a x z_b| for two. elbow: |sin| of the angle between the
    links o_i -> o_j -> W seen along the elbow axes z_i, |z.(a x b)| / (|a| |b|) with a, b the parts of o_j - o_i and
    W - o_j orthogonal to z_i. shoulder: |n.(W' - o_0)| / (|n| reach), n = z_0 x z_1 (distance of W' from the plane
    through axis 1 parallel to axis 2).
    """
    axis_lines_into(J, p, z, o)
    first, last, u = scratch[0], scratch[1], scratch[2]
    out[0] = out[1] = out[2] = np.nan
    k = wrist.shape[0]
    if k >= 2:
        if k == 3:
            u[0], u[1], u[2] = cross3(z[wrist[1]], z[wrist[2]])
            out[0] = abs(_dot3(z[wrist[0]], u))
        else:
            u[0], u[1], u[2] = cross3(z[wrist[0]], z[wrist[1]])
            out[0] = math.sqrt(_dot3(u, u))
        closest_point_into(o[wrist[0]], z[wrist[0]], o[wrist[1]], z[wrist[1]], first)
        closest_point_into(o[wrist[k - 2]], z[wrist[k - 2]], o[wrist[k - 1]], z[wrist[k - 1]], last)
    else:
        src = o[wrist[0]] if k == 1 else p
        for r in range(3):
            first[r] = last[r] = src[r]
    if elbow[0] >= 0:
        i, j = elbow[0], elbow[1]
        a, b = scratch[3], scratch[4]
        for r in range(3):
            u[r] = o[j, r] - o[i, r]
        _perpendicular_into(u, z[i], a)
        for r in range(3):
            u[r] = first[r] - o[j, r]
        _perpendicular_into(u, z[i], b)
        na, nb = math.sqrt(_dot3(a, a)), math.sqrt(_dot3(b, b))
        u[0], u[1], u[2] = cross3(a, b)
        out[1] = abs(_dot3(z[i], u)) / max(na * nb, 1e-300)
    if shoulder:
        u[0], u[1], u[2] = cross3(z[0], z[1])
        w0, w1, w2 = last[0] - o[0, 0], last[1] - o[0, 1], last[2] - o[0, 2]
        out[2] = abs(u[0] * w0 + u[1] * w1 + u[2] * w2) / (math.sqrt(_dot3(u, u)) * reach)


@kernel
def classes_into(measures, applies, singular, threshold, out):
    """out (3,) bool: an applicable class c (``applies[c]``) holds when the configuration is singular and its measure
    is <= threshold or the smallest of the applicable measures (none is the smallest when one of them is NaN)."""
    low = np.inf
    for c in range(3):
        if applies[c]:
            low = measures[c] if math.isnan(measures[c]) else min(low, measures[c])
            if math.isnan(low):
                break
    for c in range(3):
        m = measures[c]
        out[c] = applies[c] and singular and (m <= threshold or m == low)


@kernel
def diagonal_is_converged(A, k, c):
    """Whether the diagonal of the symmetric A[:k, :k, c] (upper triangle) gives its eigenvalues to 1e-16 |D|
    (D its diagonal): the off-diagonal part E is below 1e-16 |D| (Weyl: |lambda_i - a_ii| <= |E|), or every a_ii
    is isolated from the other diagonal entries by delta_i >= 2 |E| and its row's off-diagonal norm r_i is small
    enough that r_i^2 / (delta_i - |E|) <= 2 r_i^2 / delta_i <= 1e-16 |D| (the quadratic residual bound
    |lambda - theta| <= |r|^2 / gap for the Rayleigh quotient theta = a_ii of e_i, gap >= delta_i - |E| by Weyl;
    Parlett, The Symmetric Eigenvalue Problem, ch. 11). The second test saves the last sweep of a Jacobi
    diagonalisation when the eigenvalues are apart, the first is the one left when they cluster.
    Frobenius norms."""
    off, diag = 0.0, 0.0
    for p in range(k):
        diag += A[p, p, c] * A[p, p, c]
        for q in range(p + 1, k):
            off += A[p, q, c] * A[p, q, c]
    if off <= 1e-32 * diag:
        return True
    scale = 1e-16 * math.sqrt(diag)
    E = math.sqrt(off)
    for i in range(k):
        row, delta = 0.0, np.inf
        for j in range(k):
            if j != i:
                x = A[i, j, c] if i < j else A[j, i, c]
                row += x * x
                delta = min(delta, abs(A[i, i, c] - A[j, j, c]))
        if delta < 2.0 * E or 2.0 * row > scale * delta:
            return False
    return True


@kernel
def jacobi_eigenvalues_block(A, k, rotation):
    """Diagonalise a block of symmetric matrices A (k, k, B), upper triangles, one matrix per last index, by cyclic
    Jacobi rotations (Golub & Van Loan, Matrix Computations, 4th ed., alg. 8.5.3): the eigenvalues are left on the
    diagonals (unsorted). rotation (2, B) is scratch. All B matrices take the same rotations' steps, so the loops
    over the block run as vector instructions; sweeps go on until every diagonal gives its eigenvalues to
    1e-16 times its norm (diagonal_is_converged; quadratic convergence: 4 to 6 sweeps for 6x6), at most 16.

    Each rotation zeroes a_pq: theta = (a_qq - a_pp) / (2 a_pq), t = sign(theta) / (|theta| + sqrt(theta^2 + 1)),
    computed as t = 2 a_pq sign(delta) / (|delta| + sqrt(delta^2 + 4 a_pq^2)), delta = a_qq - a_pp (0 when a_pq = 0);
    h = sqrt(t^2 + 1), c = 1 / h, s = t c; a_pp -= t a_pq, a_qq += t a_pq and, with tau = s / (1 + c) = t / (1 + h),
    for r != p, q: a_rp -= s (a_rq + tau a_rp), a_rq += s (a_rp - tau a_rq) (Rutishauser's form). The divisions
    and square roots bound the speed: two of each per rotation.
    """
    B = A.shape[2]
    for _ in range(16):
        converged = True
        for c in range(B):
            if not diagonal_is_converged(A, k, c):
                converged = False
                break
        if converged:
            return
        for p in range(k - 1):
            for q in range(p + 1, k):
                for c in range(B):
                    apq, app, aqq = A[p, q, c], A[p, p, c], A[q, q, c]
                    delta = aqq - app
                    t = math.copysign(1.0, delta) * 2.0 * apq / (abs(delta) + math.sqrt(delta * delta + 4.0 * apq * apq))
                    t = 0.0 if apq == 0.0 else t
                    h = math.sqrt(t * t + 1.0)
                    inverse = 1.0 / (h * (1.0 + h))
                    A[p, p, c] = app - t * apq
                    A[q, q, c] = aqq + t * apq
                    A[p, q, c] = 0.0
                    rotation[0, c] = t * (1.0 + h) * inverse  # s = t c, c = 1 / h
                    rotation[1, c] = t * h * inverse  # tau = s / (1 + c) = t / (1 + h)
                for r in range(k):
                    if r == p or r == q:
                        continue
                    i1, j1 = (r, p) if r < p else (p, r)
                    i2, j2 = (r, q) if r < q else (q, r)
                    for c in range(B):
                        sn, tau = rotation[0, c], rotation[1, c]
                        arp, arq = A[i1, j1, c], A[i2, j2, c]
                        A[i1, j1, c] = arp - sn * (arq + tau * arp)
                        A[i2, j2, c] = arq + sn * (arp - tau * arq)


@kernel
def descending_diagonal_into(A, k, c, out):
    """out[:k] = the diagonal of A[:k, :k, c], descending (insertion sort)."""
    for i in range(k):
        x = A[i, i, c]
        j = i
        while j > 0 and out[j - 1] < x:
            out[j] = out[j - 1]
            j -= 1
        out[j] = x


@kernel
def _roots_into(x, k):
    """x[:k] <- sqrt(max(x, 0)): singular values from the eigenvalues of a Gram matrix."""
    for i in range(k):
        x[i] = math.sqrt(max(x[i], 0.0))


@kernel
def metrics_into(s, r, tol, out):
    """Measures of singular values s (k,) descending, generic rank r, rank tolerance tol, into out (5,):
    [numerical rank (count of s_i > tol), manipulability w = s_1 ... s_r (Yoshikawa 1985: sqrt(det(J J^T))),
    condition number s_1 / s_r (inf when s_r is not > 0), its inverse s_r / s_1 (0 when s_1 is not > 0), s_r]."""
    rank, w = 0, 1.0
    for i in range(s.shape[0]):
        if s[i] > tol:
            rank += 1
    for i in range(r):
        w *= s[i]
    last = s[r - 1]
    out[0] = rank
    out[1] = w
    out[2] = s[0] / last if last > 0 else np.inf
    out[3] = last / s[0] if s[0] > 0 else 0.0
    out[4] = last


@kernel
def metrics_rows(S, r, tol, out):
    """metrics_into for each row of S (N, k) with tolerances tol (N,): out (N, 5)."""
    for i in range(S.shape[0]):
        metrics_into(S[i], r, tol[i], out[i])


@kernel
def task_gram_into(J, rows, G, A, c):
    """The smaller Gram matrix of the task Jacobian J[rows] (m, n) into the upper triangle of A[:k, :k, c],
    k = min(m, n): J_t J_t^T (from G = J J^T, the caller's) when m <= n, else J_t^T J_t."""
    m, n = rows.shape[0], J.shape[1]
    if m <= n:
        for a in range(m):
            for b in range(a, m):
                A[a, b, c] = G[rows[a], rows[b]]
    else:
        for a in range(n):
            for b in range(a, n):
                x = 0.0
                for i in range(m):
                    x += J[rows[i], a] * J[rows[i], b]
                A[a, b, c] = x


@kernel
def gram_into(J, G):
    """G = J J^T (6, 6) of J (6, n)."""
    for a in range(6):
        for b in range(a, 6):
            x = 0.0
            for i in range(J.shape[1]):
                x += J[a, i] * J[b, i]
            G[a, b] = G[b, a] = x


@kernel
def batch_metrics(chain, Q, link, target, rows, ranks, wrist, elbow, shoulder, reach, applies, thresholds,
                  J, T, S, Sv, Sw, M, measures, classes, singular):
    """Singularity metrics of a batch Q (N, n) (SingularityAnalyzer.metrics), in blocks of _BLOCK configurations.

    Per configuration i: base-frame Jacobian J[i] (6, n) and tool pose T[i] (3, 4) (chain.jacobian_batch's
    arithmetic); G = J J^T; the task singular values S[i] from the eigenvalues of its Gram matrix (task_gram_into)
    and those of J_v, J_w, Sv[i], Sw[i], from the eigenvalues of G's diagonal 3x3 blocks, all by
    jacobi_eigenvalues_block over the block of configurations; M[i] (3, 5) their metrics_into (task, linear,
    angular; generic ranks ``ranks``, rank tolerance GRAM_RANK_RTOL s_1); singular[i]: the task's s_r <=
    thresholds[0]; measures[i] (3,), classes[i] (3,) as class_measures_into, classes_into (thresholds[1]).
    """
    n, N, k, kb = chain.shape[0], Q.shape[0], S.shape[1], Sv.shape[1]
    poses, G, e = np.empty((n, 3, 4)), np.empty((6, 6)), np.empty(3)
    z, o, scratch, p = np.empty((n, 3)), np.empty((n, 3)), np.empty((5, 3)), np.empty(3)
    A, rotation = np.empty((k, k, _BLOCK)), np.empty((2, _BLOCK))
    B, rotation_b = np.empty((3, 3, 2 * _BLOCK)), np.empty((2, 2 * _BLOCK))  # J_v J_v^T, then J_w J_w^T
    any_class = applies[0] or applies[1] or applies[2]
    for start in range(0, N, _BLOCK):
        size = min(_BLOCK, N - start)
        for c in range(_BLOCK):
            if c >= size:  # pad the block with identity matrices (no rotations)
                for a in range(k):
                    for b in range(a, k):
                        A[a, b, c] = 1.0 if a == b else 0.0
                for a in range(3):
                    for b in range(a, 3):
                        B[a, b, c] = B[a, b, _BLOCK + c] = 1.0 if a == b else 0.0
                continue
            i = start + c
            Ji = J[i]
            link_poses_into(chain, Q[i], link, poses)
            reference_pose_into(poses, link, target, T[i])
            jacobian_columns_into(chain, poses, link, T[i], BASE, Ji)
            gram_into(Ji, G)
            task_gram_into(Ji, rows, G, A, c)
            for a in range(3):
                for b in range(a, 3):
                    B[a, b, c], B[a, b, _BLOCK + c] = G[a, b], G[3 + a, 3 + b]
        jacobi_eigenvalues_block(A, k, rotation)
        jacobi_eigenvalues_block(B, 3, rotation_b)
        for c in range(size):
            i = start + c
            descending_diagonal_into(A, k, c, S[i])
            _roots_into(S[i], k)
            for X, lane, row in ((Sv, c, 1), (Sw, _BLOCK + c, 2)):
                descending_diagonal_into(B, 3, lane, e)
                _roots_into(e, kb)
                for a in range(kb):
                    X[i, a] = e[a]
                metrics_into(X[i], ranks[row], GRAM_RANK_RTOL * X[i, 0], M[i, row])
            metrics_into(S[i], ranks[0], GRAM_RANK_RTOL * S[i, 0], M[i, 0])
            singular[i] = S[i, ranks[0] - 1] <= thresholds[0]
            if any_class:
                p[0], p[1], p[2] = T[i, 0, 3], T[i, 1, 3], T[i, 2, 3]
                class_measures_into(J[i], p, wrist, elbow, shoulder, reach, z, o, scratch, measures[i])
                classes_into(measures[i], applies, singular[i], thresholds[1], classes[i])


@kernel
def symmetric_eigenvalues_block(A, out):
    """Eigenvalues (descending) of symmetric 3x3 matrices A (N, 3, 3) into out (N, 3), by jacobi_eigenvalues_block
    over blocks of _BLOCK matrices."""
    B, rotation = np.empty((3, 3, _BLOCK)), np.empty((2, _BLOCK))
    N = A.shape[0]
    for start in range(0, N, _BLOCK):
        size = min(_BLOCK, N - start)
        for c in range(_BLOCK):
            for a in range(3):
                for b in range(a, 3):
                    B[a, b, c] = A[start + c, a, b] if c < size else (1.0 if a == b else 0.0)
        jacobi_eigenvalues_block(B, 3, rotation)
        for c in range(size):
            descending_diagonal_into(B, 3, c, out[start + c])


@kernel
def class_measures_rows(J, P, wrist, elbow, shoulder, reach, applies, singular, threshold, measures, classes):
    """class_measures_into and classes_into for each configuration of J (N, 6, n), P (N, 3), singular (N,):
    measures (N, 3), classes (N, 3)."""
    n = J.shape[2]
    z, o, scratch = np.empty((n, 3)), np.empty((n, 3)), np.empty((5, 3))
    for k in range(J.shape[0]):
        class_measures_into(J[k], P[k], wrist, elbow, shoulder, reach, z, o, scratch, measures[k])
        classes_into(measures[k], applies, singular[k], threshold, classes[k])


# --- the metrics as functions of arrays (over the kernels) --------------------------------------------------


def rank_tolerance(s, shape):
    """s1 max(m, n) eps, per configuration: numpy.linalg.matrix_rank's default tolerance."""
    return s[..., 0] * max(shape[-2:]) * np.finfo(float).eps


def _metric_table(s, r, tol):
    """metrics_into over singular values s (..., k) with tolerances tol (broadcast to (...)): (..., 5)."""
    s = np.asarray(s, dtype=float)
    k = s.shape[-1]
    if not 1 <= r <= k:
        raise VelkinError(f"r: expected a generic rank in [1, {k}] for {k} singular values, got {r!r}")
    if s.ndim == 1:  # one configuration: the kernel itself, no batch bookkeeping
        out = np.empty(5)
        metrics_into(np.ascontiguousarray(s), int(r), float(tol), out)
        return out
    S = np.ascontiguousarray(s.reshape(-1, k))
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(tol, dtype=float), s.shape[:-1]).reshape(-1))
    out = np.empty((S.shape[0], 5))
    metrics_rows(S, int(r), t, out)
    return out.reshape(s.shape[:-1] + (5,))


def numerical_rank(s, tol):
    """Number of singular values above tol (tol per configuration)."""
    return _metric_table(s, 1, tol)[..., 0].astype(np.intp)[()]


def manipulability(s, r):
    """Yoshikawa's w = sqrt(det(J J^T)) = s1 s2 ... s_r over the r generically non-zero singular values."""
    return _metric_table(s, r, 0.0)[..., 1][()]


def condition_number(s, r):
    """kappa = s1 / s_r (inf at a singularity)."""
    return _metric_table(s, r, 0.0)[..., 2][()]


def inverse_condition(s, r):
    """1 / kappa = s_r / s1 in [0, 1] (0 at a singularity or for a zero Jacobian)."""
    return _metric_table(s, r, 0.0)[..., 3][()]


def manipulability_gradient(J, dJ, r):
    """dw/dq_i = w tr(J^+ dJ/dq_i) = sum_k (prod_{j != k} s_j) u_k^T (dJ/dq_i) v_k over the r generic singular values
    (d log det(J J^T) = 2 tr(J^+ dJ); Yoshikawa 1985): J (m, n), dJ (n, m, n) with dJ[i] = dJ/dq_i. Finite at singularities."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    s = s[:r]
    others = np.array([np.prod(np.delete(s, k)) for k in range(r)])
    return np.einsum("k,mk,imn,kn->i", others, U[:, :r], dJ, Vt[:r])


def symmetric_eigenvalues_3(A):
    """Eigenvalues (descending) of symmetric 3x3 matrices (..., 3, 3), absolute accuracy ~ eps |A| (Jacobi rotations,
    symmetric_eigenvalues_block)."""
    A = np.asarray(A, dtype=float)
    out = np.empty(A.shape[:-2] + (3,))
    symmetric_eigenvalues_block(np.ascontiguousarray(A.reshape(-1, 3, 3)), out.reshape(-1, 3))
    return out


@dataclass(frozen=True, eq=False)
class Metrics:
    """Singular values (descending), numerical rank and the measures derived from them; arrays over a batch."""

    singular_values: np.ndarray
    rank: np.ndarray
    manipulability: np.ndarray
    condition_number: np.ndarray
    inverse_condition: np.ndarray
    sigma_min: np.ndarray


def _metrics(s, table):
    """Metrics from singular values s (..., k) and their metric table (..., 5) (metrics_into)."""
    return Metrics(s, table[..., 0].astype(np.intp)[()], table[..., 1][()], table[..., 2][()], table[..., 3][()], table[..., 4][()])


def metrics_from_singular_values(s, r, tol):
    """Metrics of a Jacobian (block) with singular values s, generic rank r and rank tolerance tol."""
    return _metrics(s, _metric_table(s, r, tol))


@dataclass(frozen=True, eq=False)
class Ellipsoid:
    """Principal axes (3, 3), one unit vector per column, and semi-axis lengths (3,), in the Jacobian's axes."""

    axes: np.ndarray
    semi_axes: np.ndarray


def manipulability_ellipsoid(Jb):
    """{Jb qd : |qd| = 1} for a 3-row block: axes = left singular vectors, semi-axes = s_i (Lynch & Park sec. 5.4)."""
    U, s, _ = np.linalg.svd(Jb)
    return Ellipsoid(U, np.concatenate([s, np.zeros(3 - s.size)]))


def _force_ellipsoid_of(E):
    """The force ellipsoid of a block from its manipulability ellipsoid E: same axes, semi-axes 1 / s_i."""
    with np.errstate(divide="ignore"):
        return Ellipsoid(E.axes, 1.0 / E.semi_axes)


def force_ellipsoid(Jb):
    """{f : |Jb^T f| = 1}: the ellipsoid of (Jb Jb^T)^-1, same axes, semi-axes 1 / s_i (inf where s_i = 0)."""
    return _force_ellipsoid_of(manipulability_ellipsoid(Jb))


def task_rows(task):
    """Row indices from a task selection: names from ROWS ('vx', ..., 'wz') or indices 0..5, no repeats."""
    if isinstance(task, str):
        task = task.replace(" ", "").split(",")
    rows = []
    for t in task:
        i = ROWS.index(t) if t in ROWS else t
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) or not 0 <= i < 6:
            raise VelkinError(f"task: {t!r} is not one of {list(ROWS)}")
        rows.append(int(i))
    if not rows or len(set(rows)) != len(rows):
        raise VelkinError(f"task: expected distinct rows from {list(ROWS)}, got {list(task)!r}")
    return tuple(sorted(rows))


def _sample_configurations(robot, k=_SAMPLES, seed=0):
    """k fixed pseudo-random configurations inside the joint limits (+-pi rad, +-1 m where a limit is absent)."""
    default = np.where(robot.is_revolute, np.pi, 1.0)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -default)
    hi = np.where(np.isfinite(robot.upper), robot.upper, default)
    return np.random.default_rng(seed).uniform(lo, hi, (k, robot.n))


def _max_rank(J):
    s = np.linalg.svd(J, compute_uv=False)
    return int(numerical_rank(s, 1e-9 * np.maximum(s[..., 0], 1e-300)).max())


def _span_rows(blocks, offset):
    """Coordinate axes (row indices) inside the span of all columns of the 3-row blocks, and the span's dimension."""
    M = np.concatenate(list(blocks), axis=-1)
    U, s, _ = np.linalg.svd(M)
    basis = U[:, : int(np.count_nonzero(s > 1e-9 * max(s[0], 1e-300)))]
    inside = [offset + i for i in range(3) if np.linalg.norm(basis[i]) > 1.0 - 1e-9]
    return inside, basis.shape[1]


def axis_lines(J, p):
    """Joint axes as lines (axis_lines_into) from base-frame Jacobians (K, 6, n) at tool points p (K, 3): unit
    directions z and the points o on them nearest p, each (K, n, 3)."""
    z, o = np.empty((len(J), J.shape[-1], 3)), np.empty((len(J), J.shape[-1], 3))
    for k in range(len(J)):
        axis_lines_into(J[k], p[k], z[k], o[k])
    return z, o


def closest_point(o1, d1, o2, d2):
    """closest_point_into for lines given as (K, 3) stacks: (K, 3)."""
    out = np.empty(np.shape(o1))
    for k in range(len(out)):
        closest_point_into(o1[k], d1[k], o2[k], d2[k], out[k])
    return out


def _norms(x):
    return np.sqrt(np.sum(x * x, axis=-1))


@dataclass(frozen=True)
class ArmStructure:
    """What the model allows (computed once from the Jacobian at a few fixed sample configurations).

    task: rows of the task Jacobian; rank, rank_linear, rank_angular: generic ranks of it, of J_v
    and of J_w; arm, wrist: joint indices (0-based; both empty when no class applies); elbow: the
    parallel elbow pair or None; shoulder: whether the shoulder class applies; spherical_wrist:
    the last three axes meet in one point; reach: a length scale (m) of the tool's offsets d_i = p - o_i
    from the revolute axes (o_i the axis point nearest the tool p): the largest, over the samples and
    the three coordinates c, of sqrt(sum_i d_ic^2).
    """

    task: tuple
    rank: int
    rank_linear: int
    rank_angular: int
    arm: tuple
    wrist: tuple
    elbow: tuple | None
    shoulder: bool
    spherical_wrist: bool
    reach: float

    @property
    def classes(self):
        """The class names this arm can report."""
        return tuple(c for c, ok in zip(CLASSES, (len(self.wrist) >= 2, self.elbow is not None, self.shoulder)) if ok)


def natural_task(J):
    """Rows of the default task from sample Jacobians (K, 6, n): all six unless the arm moves in fixed coordinate
    subspaces whose dimensions add up to its rank (planar: vx, vy [, wz]; SCARA: vx, vy, vz, wz)."""
    n = J.shape[-1]
    r, r_v = _max_rank(J), _max_rank(J[:, :3])
    lin, d_v = _span_rows(J[:, :3], 0)
    ang, d_w = _span_rows(J[:, 3:], 3)
    if n >= 6 or len(lin) != d_v:
        return tuple(range(6))
    if r_v == r:
        return tuple(lin)
    if len(ang) == d_w and d_v + d_w == r:
        return tuple(lin + ang)
    return tuple(range(6))


def arm_structure(robot, task=None):
    """ArmStructure of a robot; ``task`` (names or row indices) overrides the natural task."""
    J, T = jacobian(robot, _sample_configurations(robot), with_pose=True)
    p = np.ascontiguousarray(T[:, :3, 3])
    rows = natural_task(J) if task is None else task_rows(task)
    rev = robot.is_revolute
    revolute = np.flatnonzero(rev)
    z, o = axis_lines(J, p)  # (K, n, 3) over the samples
    offsets = p[:, None] - o[:, revolute]  # (K, revolute joints, 3)
    reach = max(float(np.sqrt(np.sum(offsets * offsets, axis=1)).max()) if revolute.size else 1.0, 1e-9)
    r_v, n = _max_rank(J[:, :3]), robot.n
    arm, wrist, elbow, shoulder, spherical = (), (), None, False, False
    wrist_pairs = [(k, k + 1) for k in range(r_v, n - 1)]
    if (
        n <= 6
        and 0 < r_v <= n <= r_v + 3
        and _max_rank(J[:, :3, :r_v]) == r_v
        and rev[r_v:].all()
        and all(_norms(np.cross(z[:, a], z[:, b])).min() > 1e-6 for a, b in wrist_pairs)
    ):
        arm, wrist = tuple(range(r_v)), tuple(range(r_v, n))
        for i in range(r_v - 1):
            parallel = _norms(np.cross(z[:, i], z[:, i + 1])).max() < _PARALLEL
            apart = _norms(np.cross(o[:, i + 1] - o[:, i], z[:, i])).min() > 1e-6 * reach  # distance between the axes
            if rev[i] and rev[i + 1] and parallel and apart:
                elbow = (i, i + 1)
        shoulder = bool(r_v == 3 and rev[0] and rev[1] and _norms(np.cross(z[:, 0], z[:, 1])).min() > 1e-6)
        if len(wrist) == 3:
            a, b = wrist[:2]
            centre = closest_point(o[:, a], z[:, a], o[:, b], z[:, b])
            spherical = bool(max(_norms(np.cross(centre - o[:, k], z[:, k])).max() for k in wrist) < 1e-9 * reach)
    task_J = J[:, rows]
    return ArmStructure(rows, _max_rank(task_J), r_v, _max_rank(J[:, 3:]), arm, wrist, elbow, shoulder, spherical, reach)


@dataclass(frozen=True, eq=False)
class Analysis:
    """One configuration. metrics: of the task Jacobian; linear, angular: of J_v, J_w; ellipsoids: 'linear',
    'angular', 'force', 'moment'; lost_directions (6, k): unit twists [v; w] (base axes, tool point) the arm
    cannot produce; null_space (n, k): orthonormal joint motions that do not move the tool (task rows);
    singular, kind (KINDS or None), classes (CLASSES), measures (class -> value, 0 at the condition);
    decoupled: (det J11, det J22) at the wrist centre for a spherical wrist, else None."""

    task: tuple
    metrics: Metrics
    linear: Metrics
    angular: Metrics
    ellipsoids: dict
    lost_directions: np.ndarray
    null_space: np.ndarray
    singular: bool
    kind: str | None
    classes: tuple
    measures: dict
    decoupled: tuple | None


@dataclass(frozen=True, eq=False)
class BatchAnalysis:
    """A batch (N, n): metrics, linear, angular with (N, ...) arrays; singular (N,) bool; measures and classes:
    class name -> (N,) values and (N,) bool (the class holds at a singular configuration)."""

    task: tuple
    metrics: Metrics
    linear: Metrics
    angular: Metrics
    singular: np.ndarray
    measures: dict
    classes: dict

    def labels(self):
        """(N,) strings: '' where regular, else the classes joined by '+', e.g. 'wrist+elbow'."""
        out = np.full(self.singular.shape, "", dtype=object)
        for name, mask in self.classes.items():
            out[mask] = np.where(out[mask] == "", name, out[mask] + "+" + name)
        return out


class SingularityAnalyzer:
    """Singularity analysis of one robot (immutable; safe to share). Thresholds: ``sigma_threshold`` on s_r
    (the task Jacobian's smallest generic singular value), ``class_threshold`` on the class measures.

    A thin workspace over the kernels: the structure and the arguments of ``batch_metrics`` are fixed here once.
    """

    def __init__(self, robot, task=None, sigma_threshold=SIGMA_THRESHOLD, class_threshold=CLASS_THRESHOLD):
        for name, value in (("sigma_threshold", sigma_threshold), ("class_threshold", class_threshold)):
            if not np.isfinite(value) or value < 0:
                raise VelkinError(f"{name}: expected a finite number >= 0, got {value!r}")
        self.robot = robot
        self.structure = st = arm_structure(robot, task)
        self._rows = list(st.task)
        self.sigma_threshold = float(sigma_threshold)
        self.class_threshold = float(class_threshold)
        self._link, self._target = reference_target(robot)
        self._task_rows = np.array(st.task, dtype=np.int64)
        self._ranks = np.array([st.rank, st.rank_linear, st.rank_angular], dtype=np.int64)
        self._class_args = (
            np.array(st.wrist, dtype=np.int64),
            np.array(st.elbow or (-1, -1), dtype=np.int64),
            bool(st.shoulder),
            float(st.reach),
            np.array([c in st.classes for c in CLASSES]),
        )
        self._thresholds = np.array([self.sigma_threshold, self.class_threshold])

    def _class_table(self, J, p, singular):
        """(measures (N, 3), classes (N, 3)) of base-frame Jacobians J (N, 6, n) at tool points p (N, 3)."""
        N = len(J)
        measures, classes = np.empty((N, 3)), np.empty((N, 3), dtype=bool)
        wrist, elbow, shoulder, reach, applies = self._class_args
        class_measures_rows(
            np.ascontiguousarray(J, dtype=float), np.ascontiguousarray(p, dtype=float), wrist, elbow, shoulder, reach,
            applies, np.ascontiguousarray(singular, dtype=bool), self.class_threshold, measures, classes,
        )
        return measures, classes

    def _by_class(self, table):
        """{class: table[..., c]} over the classes this arm can report."""
        return {c: table[..., k] for k, c in enumerate(CLASSES) if self._class_args[4][k]}

    def measures(self, J, p):
        """Class measures {name: () or (N,)} from base-frame Jacobians (6, n) or (N, 6, n) at tool points p (3,) or (N, 3)."""
        J, p = np.asarray(J, dtype=float), np.asarray(p, dtype=float)
        measures, _ = self._class_table(J.reshape(-1, 6, self.robot.n), p.reshape(-1, 3), np.zeros(J.size // (6 * self.robot.n), bool))
        return self._by_class(measures if J.ndim == 3 else measures[0])

    def analyze(self, q):
        """Analysis of one configuration (n,)."""
        q = self.robot.check_q(q)
        if q.ndim != 1:
            raise VelkinError(f"q: expected one configuration ({self.robot.n},), got shape {q.shape}; use metrics() for a batch")
        st = self.structure
        J, T = jacobian(self.robot, q, with_pose=True)
        p, A = T[:3, 3], J[self._rows]
        U, s, Vt = np.linalg.svd(A)
        metrics = metrics_from_singular_values(s, st.rank, rank_tolerance(s, A.shape))
        Jv, Jw = J[:3], J[3:]
        Ev, Ew = manipulability_ellipsoid(Jv), manipulability_ellipsoid(Jw)  # one SVD per block
        sv, sw = Ev.semi_axes[: min(3, self.robot.n)].copy(), Ew.semi_axes[: min(3, self.robot.n)].copy()
        linear = metrics_from_singular_values(sv, st.rank_linear, rank_tolerance(sv, Jv.shape))
        angular = metrics_from_singular_values(sw, st.rank_angular, rank_tolerance(sw, Jw.shape))
        ellipsoids = {"linear": Ev, "angular": Ew, "force": _force_ellipsoid_of(Ev), "moment": _force_ellipsoid_of(Ew)}
        small = s <= self.sigma_threshold
        lost = np.zeros((6, int(np.count_nonzero(small[: st.rank]))))
        lost[self._rows] = U[:, : st.rank][:, small[: st.rank]]
        free = np.concatenate([small, np.ones(self.robot.n - s.size, bool)])
        singular = bool(s[st.rank - 1] <= self.sigma_threshold)
        measures, classes = self._class_table(J[None], p[None], np.array([singular]))
        return Analysis(
            task=tuple(ROWS[i] for i in st.task),
            metrics=metrics,
            linear=linear,
            angular=angular,
            ellipsoids=ellipsoids,
            lost_directions=lost,
            null_space=Vt[free].T,
            singular=singular,
            kind=self.kind(q) if singular else None,
            classes=tuple(c for c, hold in self._by_class(classes[0]).items() if hold),
            measures={c: float(m) for c, m in self._by_class(measures[0]).items()},
            decoupled=self.decoupled_determinants(J, p) if st.spherical_wrist else None,
        )

    def metrics(self, q):
        """BatchAnalysis of configurations (N, n) (``batch_metrics``); chunks of the batch run in parallel threads.
        Singular values come from the Gram matrices: rank tolerance GRAM_RANK_RTOL s1."""
        return self.metrics_and_jacobians(q)[0]

    def metrics_and_jacobians(self, q):
        """(BatchAnalysis, J, T) of configurations (N, n): ``metrics`` and the base-frame Jacobians J (N, 6, n) at the
        tool origin and the tool poses T (N, 3, 4) (top rows [R | p]) it computed them from."""
        q = self.robot.check_q(q)
        if q.ndim != 2:
            raise VelkinError(f"q: expected a batch (N, {self.robot.n}), got shape {q.shape}; use analyze() for one")
        q = np.ascontiguousarray(q)
        st, (N, n) = self.structure, q.shape
        kb = min(3, n)
        J, T = np.empty((N, 6, n)), np.empty((N, 3, 4))
        S, Sv, Sw = np.empty((N, min(len(self._rows), n))), np.empty((N, kb)), np.empty((N, kb))
        M, measures = np.empty((N, 3, 5)), np.full((N, 3), np.nan)
        classes, singular = np.zeros((N, 3), dtype=bool), np.empty(N, dtype=bool)
        wrist, elbow, shoulder, reach, applies = self._class_args

        def run(part):
            batch_metrics(
                self.robot.chain, q[part], self._link, self._target, self._task_rows, self._ranks, wrist, elbow,
                shoulder, reach, applies, self._thresholds, J[part], T[part], S[part], Sv[part], Sw[part], M[part],
                measures[part], classes[part], singular[part],
            )

        parts = [slice(a, min(a + _BATCH_CHUNK, N)) for a in range(0, N, _BATCH_CHUNK)]
        if len(parts) > 1:
            list(_POOL.map(run, parts))
        else:
            run(slice(0, N))
        batch = BatchAnalysis(
            tuple(ROWS[i] for i in st.task),
            _metrics(S, M[:, 0]),
            _metrics(Sv, M[:, 1]),
            _metrics(Sw, M[:, 2]),
            singular,
            self._by_class(measures),
            self._by_class(classes),
        )
        return batch, J, T

    def decoupled_determinants(self, J, p):
        """(det J11, det J22) of a spherical wrist (Spong sec. 4.9) from the base-frame J (6, 6) at the tool point p:
        J11 = arm columns of J_v moved to the wrist centre W (v_W = v_p + w x (W - p)), J22 = [z4 z5 z6]; det J = det J11 det J22."""
        arm, wrist = list(self.structure.arm), list(self.structure.wrist)
        z, o = axis_lines(J[None], p[None])
        W = closest_point(o[:, wrist[0]], z[:, wrist[0]], o[:, wrist[1]], z[:, wrist[1]])[0]
        J11 = J[:3, arm] + cross(J[3:, arm], (W - p)[:, None], axis=0)
        return float(np.linalg.det(J11)), float(np.linalg.det(J[3:, wrist]))

    def nearest_singular(self, q, iterations=12):
        """A singular configuration near q: Newton steps on s_r(q) = 0, q <- q - s_r grad / |grad|^2 with
        ds_r/dq_i = u^T (dJ/dq_i) v (u, v: its singular vectors; the derivative of a simple singular value). None if not found."""
        robot, st = self.robot, self.structure
        eye = np.eye(robot.n)
        q = np.array(q, dtype=float)
        for _ in range(iterations):
            A = jacobian(robot, q)[self._rows]
            U, s, Vt = np.linalg.svd(A)
            if s[st.rank - 1] <= 1e-13 * max(s[0], 1.0):
                return q
            dJ = jacobian_dot(robot, np.tile(q, (robot.n, 1)), eye)[:, self._rows]
            g = np.einsum("m,imn,n->i", U[:, st.rank - 1], dJ, Vt[st.rank - 1])
            gg = g @ g
            if gg < 1e-24:
                return None
            q = q - s[st.rank - 1] * g / gg
        return None

    def kind(self, q):
        """'boundary' or 'interior' (module docstring) from the second-order term u^T Jdot(q*, v) v on the null space
        at the nearest singular configuration q*; None if none is found nearby."""
        robot, st = self.robot, self.structure
        qs = self.nearest_singular(q)
        if qs is None:
            return None
        U, s, Vt = np.linalg.svd(jacobian(robot, qs)[self._rows])
        zero = s <= 1e-8 * max(s[0], 1.0)
        null = Vt[np.concatenate([zero, np.ones(robot.n - s.size, bool)])]
        dJ = jacobian_dot(robot, np.tile(qs, (len(null), 1)), null)[:, self._rows]  # (k, m, n): Jdot along null vector a
        tol = 1e-7 * max(1.0, st.reach)
        for u in U[:, : st.rank][:, zero[: st.rank]].T:
            M = np.einsum("m,amn,bn->ab", u, dJ, null)
            h = np.linalg.eigvalsh(0.5 * (M + M.T))
            if np.abs(h).max() > tol and (h.min() >= -tol or h.max() <= tol):
                return "boundary"
        return "interior"
