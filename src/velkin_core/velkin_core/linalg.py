"""Small dense factorisations in compiled code: the singular value decomposition of a Jacobian-sized matrix, and
the eigenvalues of a block of small symmetric matrices.

numba compiles ``np.linalg`` only through SciPy's LAPACK, which velkin does not depend on; the
matrices here are at most a few dozen entries (6 x n), where a plain loop beats a LAPACK call anyway.

One-sided Jacobi SVD (Hestenes 1958; Golub & Van Loan, Matrix Computations, 4th ed., sec. 8.6.3):
plane rotations J_pq applied to the columns of W = A (W <- W J_pq, V <- V J_pq) make every pair of
columns orthogonal; at convergence W = A V = U S with V orthogonal (n, n), so the column norms of W
are the singular values, W's columns divided by them the left singular vectors, and V's columns the
right singular vectors. Each rotation is the symmetric Schur rotation (GVL Algorithm 8.5.1) that
diagonalises the 2 x 2 Gram block [[a_p.a_p, a_p.a_q], [a_p.a_q, a_q.a_q]]. It works on A itself,
never on A^T A, so small singular values keep their relative accuracy (Demmel & Veselic 1992) --
the reason it is used here rather than a Jacobi eigen-decomposition of J J^T or J^T J, which squares
the condition number and puts a singular value of 0 at ~1e-8 instead of ~1e-16 (rank decisions and
the pseudo-inverse at a singularity need the latter). Convergence: a pair counts as orthogonal when
|a_p.a_q| <= sqrt(m) eps |a_p||a_q| (LAPACK dgesvj's test, Drmac & Veselic 2008); cyclic-by-row
sweeps converge quadratically, 4-7 sweeps for a 6 x 7 Jacobian. A column shorter than eps |A|_F is
zero to working precision and is no longer rotated (else a null column of a wide A would be
rotated on until it underflows).

The SVD kernels write into caller-owned buffers and allocate nothing. For m < n the last n - m columns of W are
(numerically) zero and the matching columns of V span the null space of A.

Symmetric eigenvalues (``jacobi_eigenvalues_block``): two-sided cyclic Jacobi (GVL Algorithm 8.5.3) on
JACOBI_BLOCK matrices at once, stored (k, k, B) so that every rotation's loop over the block runs as
vector instructions. The batched singularity metrics (velkin_core.singularity.batch_metrics) take the
singular values from the eigenvalues of the Gram matrices J J^T with it: the speed of a batch matters
there, and singular values below ~1e-7 s1 (the squared condition number above) are far below any
useful threshold. ``symmetric_eigenvalues_3`` is the same solver for stacks of 3 x 3 matrices.
"""

import math

import numpy as np

from .jit import kernel

_EPS = 2.220446049250313e-16
MAX_SWEEPS = 60
JACOBI_BLOCK = 64  # matrices per block of jacobi_eigenvalues_block: the lanes its vector loops run over


@kernel
def _rotate_columns(X, p, q, c, s):
    """[x_p, x_q] <- [c x_p - s x_q, s x_p + c x_q] (X J_pq with J_pq = [[c, s], [-s, c]], GVL sec. 8.5.2)."""
    for i in range(X.shape[0]):
        xp, xq = X[i, p], X[i, q]
        X[i, p] = c * xp - s * xq
        X[i, q] = s * xp + c * xq


@kernel
def _schur_rotation(alpha, beta, gamma):
    """(c, s) of the rotation [[c, s], [-s, c]] that diagonalises [[alpha, gamma], [gamma, beta]] (GVL Algorithm
    8.5.1, the smaller angle): with d = beta - alpha, r = sqrt(d^2 + 4 gamma^2) and u = |d| + r,
    t = tan(theta) = 2 gamma sgn(d) / u and 1 + t^2 = 2 r / u, so c = u / sqrt(2 r u), s = 2 gamma sgn(d) / sqrt(2 r u):
    two square roots and one division on the critical path instead of three divisions and two roots.
    (Squares the column norms: for entries below ~1e75, as Jacobians are.)"""
    d = beta - alpha
    r = math.sqrt(d * d + 4.0 * gamma * gamma)
    u = abs(d) + r
    inverse = 1.0 / math.sqrt(2.0 * r * u)
    return u * inverse, (2.0 * gamma if d >= 0.0 else -2.0 * gamma) * inverse


@kernel
def jacobi_orthogonalize(W, cols, V, accumulate):
    """Rotate the first ``cols`` columns of W (m, n) in place until they are mutually orthogonal (one-sided Jacobi,
    GVL sec. 8.6.3, cyclic by rows). With ``accumulate`` the same rotations are applied to the columns of V
    (V <- V J_pq: starting from I, W_out = W_in V); otherwise V is not touched (any array, e.g. (0, 0)).
    Returns the number of sweeps.
    """
    m = W.shape[0]
    tol2 = m * _EPS * _EPS  # (sqrt(m) eps)^2: the orthogonality test squared, no square roots per pair
    frobenius2 = 0.0
    for i in range(m):
        for j in range(cols):
            frobenius2 += W[i, j] * W[i, j]
    negligible = _EPS * _EPS * frobenius2  # a column this short is zero to working precision
    for sweep in range(1, MAX_SWEEPS + 1):
        rotated = False
        for p in range(cols - 1):
            for q in range(p + 1, cols):
                alpha = beta = gamma = 0.0
                for i in range(m):
                    alpha += W[i, p] * W[i, p]
                    beta += W[i, q] * W[i, q]
                    gamma += W[i, p] * W[i, q]
                if alpha <= negligible or beta <= negligible or gamma * gamma <= tol2 * alpha * beta:
                    continue
                rotated = True
                c, s = _schur_rotation(alpha, beta, gamma)
                _rotate_columns(W, p, q, c, s)
                if accumulate:
                    _rotate_columns(V, p, q, c, s)
        if not rotated:
            return sweep
    return MAX_SWEEPS


@kernel
def lq_householder(W, tau):
    """W (m, n), m <= n, in place: W = [L 0] H_{m-1} ... H_0 with L lower triangular (LQ, the transposed
    Householder QR of GVL Algorithm 5.2.1; reflectors by GVL Algorithm 5.1.1). Row j keeps L[j, :j+1] and,
    right of the diagonal, the reflector H_j = I - tau_j v v^T (v_j = 1 implied); tau (m,)."""
    m, n = W.shape
    for j in range(m):
        sigma = 0.0
        for c in range(j + 1, n):
            sigma += W[j, c] * W[j, c]
        x0 = W[j, j]
        if sigma == 0.0:
            tau[j] = 0.0
            continue
        mu = math.sqrt(x0 * x0 + sigma)
        v0 = x0 - mu if x0 <= 0.0 else -sigma / (x0 + mu)
        tau[j] = 2.0 * v0 * v0 / (sigma + v0 * v0)
        W[j, j] = mu
        for c in range(j + 1, n):
            W[j, c] /= v0
        for r in range(j + 1, m):  # W[r, j:] <- W[r, j:] H_j
            w = W[r, j]
            for c in range(j + 1, n):
                w += W[r, c] * W[j, c]
            w *= tau[j]
            W[r, j] -= w
            for c in range(j + 1, n):
                W[r, c] -= w * W[j, c]


@kernel
def _lq_basis(W, tau, V):
    """V (n, n) = H_0 H_1 ... H_{m-1} from the reflectors ``lq_householder`` left in W (backward accumulation,
    GVL sec. 5.1.6), so that A V = [L 0]; then clears the reflectors from W, leaving [L 0]."""
    m, n = W.shape
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    for j in range(m - 1, -1, -1):
        if tau[j] == 0.0:
            continue
        for c in range(j, n):  # V[j:, c] <- H_j V[j:, c]
            w = V[j, c]
            for r in range(j + 1, n):
                w += W[j, r] * V[r, c]
            w *= tau[j]
            V[j, c] -= w
            for r in range(j + 1, n):
                V[r, c] -= w * W[j, r]
    for j in range(m):
        for c in range(j + 1, n):
            W[j, c] = 0.0


@kernel
def _column_norms_sorted(W, s, V, accumulate):
    """s[j] = |w_j| for every column of W (n,), sorted descending, W's and V's columns permuted alike."""
    m, n = W.shape
    for j in range(n):
        x = 0.0
        for i in range(m):
            x += W[i, j] * W[i, j]
        s[j] = math.sqrt(x)
    for j in range(n - 1):  # selection sort: n is a handful
        k = j
        for i in range(j + 1, n):
            if s[i] > s[k]:
                k = i
        if k == j:
            continue
        s[j], s[k] = s[k], s[j]
        for i in range(m):
            W[i, j], W[i, k] = W[i, k], W[i, j]
        if accumulate:
            for i in range(n):
                V[i, j], V[i, k] = V[i, k], V[i, j]


@kernel
def _row_order(A, order):
    """order[j] = k_j (as a float): swapping rows j and k_j for j = 0..m-1 sorts A's rows by decreasing norm
    (a selection sort; order (>= m) holds the squared norms of the rows not yet placed while it runs)."""
    m, n = A.shape
    for i in range(m):
        x = 0.0
        for c in range(n):
            x += A[i, c] * A[i, c]
        order[i] = x
    for j in range(m):
        k = j
        for i in range(j + 1, m):
            if order[i] > order[k]:
                k = i
        order[k] = order[j]  # the norm of the row now at k; position j is placed
        order[j] = k


@kernel
def _swap_rows(W, j, k):
    if j != k:
        for c in range(W.shape[1]):
            W[j, c], W[k, c] = W[k, c], W[j, c]


@kernel
def _precondition(A, W, s, V, accumulate):
    """W = P A, reduced for Jacobi. For m <= n: P sorts the rows by decreasing norm and W becomes the LQ factor
    [L 0] of P A (V = the orthogonal factor when accumulating): Jacobi on the m columns of L converges in fewer
    sweeps than on A's n columns, the more so with the rows ordered (the row-pivoted QR of A^T preconditioning of
    Drmac & Veselic 2008). For m > n, W = A (V = I). Returns the number of columns left to orthogonalise.
    s (>= m) is scratch."""
    m, n = A.shape
    for i in range(m):
        for j in range(n):
            W[i, j] = A[i, j]
    if m > n:
        if accumulate:
            for i in range(n):
                for j in range(n):
                    V[i, j] = 1.0 if i == j else 0.0
        return n
    _row_order(A, s)
    for j in range(m):
        _swap_rows(W, j, int(s[j]))
    lq_householder(W, s)
    if accumulate:
        _lq_basis(W, s, V)
    else:
        for j in range(m):
            for c in range(j + 1, n):
                W[j, c] = 0.0
    return m


@kernel
def svd_jacobi(A, W, s, V):
    """A (m, n) = U diag(s) V^T by one-sided Jacobi (module docstring); A is read only and must not be W.

    Writes W (m, n) = A V = U diag(s) (column j is s_j u_j: divide by s_j for the unit left singular
    vector), s (n,) the column norms of W in descending order (the singular values; for m < n the last
    n - m are 0) and V (n, n) orthogonal, the right singular vectors (for m < n its last n - m columns
    span the null space of A). Returns the number of sweeps.
    """
    m, n = A.shape
    cols = _precondition(A, W, s, V, True)
    sweeps = jacobi_orthogonalize(W, cols, V, True)
    if m <= n:  # W = P A V: undo the row order (recomputed from A, the swaps in reverse)
        _row_order(A, s)
        for j in range(m - 1, -1, -1):
            _swap_rows(W, j, int(s[j]))
    _column_norms_sorted(W, s, V, True)
    return sweeps


@kernel
def singular_values(A, s, W=None):
    """The min(m, n) singular values of A (m, n) into s, descending. W (m, n) is scratch (may be A itself: the
    row order is not undone, singular values do not depend on it); without it one is allocated (pass it in loops).

    The same one-sided Jacobi as ``svd_jacobi`` without accumulating V (cheaper); returns the sweeps.
    """
    m, n = A.shape
    k = min(m, n)
    if W is None:
        W = np.empty((m, n))
    cols = _precondition(A, W, s, W[:0, :0], False)
    sweeps = jacobi_orthogonalize(W, cols, W[:0, :0], False)
    for j in range(k):
        x = 0.0
        for i in range(m):
            x += W[i, j] * W[i, j]
        s[j] = math.sqrt(x)
    _sort_descending(s, k)
    return sweeps


@kernel
def _sort_descending(s, k):
    """Insertion sort of s[0:k], descending."""
    for j in range(1, k):
        x = s[j]
        i = j - 1
        while i >= 0 and s[i] < x:
            s[i + 1] = s[i]
            i -= 1
        s[i + 1] = x


# --- eigenvalues of symmetric matrices: cyclic Jacobi over a block of matrices at once ------------------------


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
def symmetric_eigenvalues_block(A, out):
    """Eigenvalues (descending) of symmetric 3x3 matrices A (N, 3, 3) into out (N, 3), by jacobi_eigenvalues_block
    over blocks of JACOBI_BLOCK matrices."""
    B, rotation = np.empty((3, 3, JACOBI_BLOCK)), np.empty((2, JACOBI_BLOCK))
    N = A.shape[0]
    for start in range(0, N, JACOBI_BLOCK):
        size = min(JACOBI_BLOCK, N - start)
        for c in range(JACOBI_BLOCK):
            for a in range(3):
                for b in range(a, 3):
                    B[a, b, c] = A[start + c, a, b] if c < size else (1.0 if a == b else 0.0)
        jacobi_eigenvalues_block(B, 3, rotation)
        for c in range(size):
            descending_diagonal_into(B, 3, c, out[start + c])


def symmetric_eigenvalues_3(A):
    """Eigenvalues (descending) of symmetric 3x3 matrices (..., 3, 3), absolute accuracy ~ eps |A| (Jacobi rotations,
    symmetric_eigenvalues_block)."""
    A = np.asarray(A, dtype=float)
    out = np.empty(A.shape[:-2] + (3,))
    symmetric_eigenvalues_block(np.ascontiguousarray(A.reshape(-1, 3, 3)), out.reshape(-1, 3))
    return out
