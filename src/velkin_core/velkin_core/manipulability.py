"""Manipulability measures and ellipsoids of a Jacobian from its singular values (Lynch & Park sec. 5.4; seed 004).

A Jacobian (or a block of its rows) has singular values s1 >= s2 >= ... and generic rank r (its rank
at a regular configuration). The measures: numerical rank (s_i > tol, ``rank_tolerance``);
Yoshikawa's manipulability w = s1 ... s_r = sqrt(det(J J^T)) (Yoshikawa 1985; Lynch & Park sec. 5.4,
mu_3); condition number s1 / s_r (Lynch & Park's mu_1; its square mu_2 is that of J J^T) and its
inverse; s_r, the smallest singular value; the gradient dw/dq of w. Ellipsoids (Lynch & Park sec. 5.4,
seed 004): the principal axes of J_v J_v^T (J_w J_w^T) with the singular values of J_v (J_w) as
semi-axes; the force (moment) ellipsoid of (J_v J_v^T)^-1 has the same axes and semi-axes 1 / s_i.

The measures are one compiled kernel (``metrics_into``) over singular values, wherever they come from:
numpy's SVD for one configuration, the Gram matrices' eigenvalues for batches (velkin_core.singularity).
"""

from dataclasses import dataclass

import numpy as np

from .errors import VelkinError
from .jit import kernel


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


@dataclass(frozen=True, eq=False)
class Metrics:
    """Singular values (descending), numerical rank and the measures derived from them; arrays over a batch."""

    singular_values: np.ndarray
    rank: np.ndarray
    manipulability: np.ndarray
    condition_number: np.ndarray
    inverse_condition: np.ndarray
    sigma_min: np.ndarray


def metrics_from_table(s, table):
    """Metrics from singular values s (..., k) and their metric table (..., 5) (metrics_into)."""
    return Metrics(s, table[..., 0].astype(np.intp)[()], table[..., 1][()], table[..., 2][()], table[..., 3][()], table[..., 4][()])


def metrics_from_singular_values(s, r, tol):
    """Metrics of a Jacobian (block) with singular values s, generic rank r and rank tolerance tol."""
    return metrics_from_table(s, _metric_table(s, r, tol))


@dataclass(frozen=True, eq=False)
class Ellipsoid:
    """Principal axes (3, 3), one unit vector per column, and semi-axis lengths (3,), in the Jacobian's axes."""

    axes: np.ndarray
    semi_axes: np.ndarray


def manipulability_ellipsoid(Jb):
    """{Jb qd : |qd| = 1} for a 3-row block: axes = left singular vectors, semi-axes = s_i (Lynch & Park sec. 5.4)."""
    U, s, _ = np.linalg.svd(Jb)
    return Ellipsoid(U, np.concatenate([s, np.zeros(3 - s.size)]))


def force_ellipsoid_of(E):
    """The force ellipsoid of a block from its manipulability ellipsoid E: same axes, semi-axes 1 / s_i."""
    with np.errstate(divide="ignore"):
        return Ellipsoid(E.axes, 1.0 / E.semi_axes)


def force_ellipsoid(Jb):
    """{f : |Jb^T f| = 1}: the ellipsoid of (Jb Jb^T)^-1, same axes, semi-axes 1 / s_i (inf where s_i = 0)."""
    return force_ellipsoid_of(manipulability_ellipsoid(Jb))
