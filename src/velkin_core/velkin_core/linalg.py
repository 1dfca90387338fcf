"""Small dense factorisations in compiled code: the singular value decomposition of a Jacobian-sized matrix.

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

Every function writes into caller-owned buffers and allocates nothing; W may be A itself when A may
be overwritten. For m < n the last n - m columns of W are (numerically) zero and the matching
columns of V span the null space of A.
"""

import math

from .jit import kernel

_EPS = 2.220446049250313e-16
MAX_SWEEPS = 60


@kernel
def _rotate_columns(X, p, q, c, s):
    """[x_p, x_q] <- [c x_p - s x_q, s x_p + c x_q] (X J_pq with J_pq = [[c, s], [-s, c]], GVL sec. 8.5.2)."""
    for i in range(X.shape[0]):
        xp, xq = X[i, p], X[i, q]
        X[i, p] = c * xp - s * xq
        X[i, q] = s * xp + c * xq


@kernel
def jacobi_orthogonalize(W, V, accumulate):
    """Rotate the columns of W (m, n) in place until they are mutually orthogonal (one-sided Jacobi, GVL sec. 8.6.3).

    With ``accumulate``, V (n, n) is set to the product of the rotations (W_out = W_in V); otherwise V is
    not touched (any array, e.g. (0, 0)). Returns the number of sweeps.
    """
    m, n = W.shape
    if accumulate:
        for i in range(n):
            for j in range(n):
                V[i, j] = 1.0 if i == j else 0.0
    tol = math.sqrt(m) * _EPS
    frobenius2 = 0.0
    for i in range(m):
        for j in range(n):
            frobenius2 += W[i, j] * W[i, j]
    negligible = _EPS * _EPS * frobenius2  # a column this short is zero to working precision
    for sweep in range(1, MAX_SWEEPS + 1):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha = beta = gamma = 0.0
                for i in range(m):
                    alpha += W[i, p] * W[i, p]
                    beta += W[i, q] * W[i, q]
                    gamma += W[i, p] * W[i, q]
                if alpha <= negligible or beta <= negligible or abs(gamma) <= tol * math.sqrt(alpha) * math.sqrt(beta):
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)  # symmetric Schur rotation, GVL Algorithm 8.5.1
                if abs(zeta) > 1e150:
                    t = 0.5 / zeta
                else:
                    t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                _rotate_columns(W, p, q, c, t * c)
                if accumulate:
                    _rotate_columns(V, p, q, c, t * c)
        if not rotated:
            return sweep
    return MAX_SWEEPS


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
def svd_jacobi(A, W, s, V):
    """A (m, n) = U diag(s) V^T by one-sided Jacobi (module docstring); A is read only (unless W is A).

    Writes W (m, n) = A V = U diag(s) (column j is s_j u_j: divide by s_j for the unit left singular
    vector), s (n,) the column norms of W in descending order (the singular values; for m < n the last
    n - m are ~0) and V (n, n) orthogonal, the right singular vectors (for m < n its last n - m columns
    span the null space of A). Returns the number of sweeps.
    """
    m, n = A.shape
    for i in range(m):
        for j in range(n):
            W[i, j] = A[i, j]
    sweeps = jacobi_orthogonalize(W, V, True)
    _column_norms_sorted(W, s, V, True)
    return sweeps


@kernel
def singular_values(A, s, W):
    """The min(m, n) singular values of A (m, n) into s, descending; W (m, n) is scratch (may be A itself).

    The same one-sided Jacobi as ``svd_jacobi`` without accumulating V (cheaper); returns the sweeps.
    """
    m, n = A.shape
    for i in range(m):
        for j in range(n):
            W[i, j] = A[i, j]
    sweeps = jacobi_orthogonalize(W, W[:0, :0], False)
    norms = W[0]  # W is spent: its first row takes the column norms
    for j in range(n):
        x = 0.0
        for i in range(m):
            x += W[i, j] * W[i, j]
        norms[j] = math.sqrt(x)
    _sort_descending(norms, n)
    for j in range(min(m, n)):  # for m < n the other n - m are ~0
        s[j] = norms[j]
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
