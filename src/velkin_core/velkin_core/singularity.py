"""Singularity analysis from the SVD of the Jacobian, for one configuration (n,) or a batch (N, n).

The Jacobian is ``kinematics.jacobian`` in the ``base`` frame: velocity of the tool origin, base
axes. Only the rows of the arm's task count (``ArmStructure.task``): all six for n >= 6; for
shorter arms the rows their motion spans, e.g. vx, vy for planar2r, vx, vy, vz, wz for the SCARA.
r is the generic rank of the task Jacobian (its rank at a regular configuration).

Where the parts live (every public name of them is also importable from here):

- ``manipulability``: the metrics of singular values (rank, Yoshikawa's w, condition number, s_r) and
  the manipulability and force ellipsoids (Lynch & Park sec. 5.4, seed 004);
- ``singularity_classes``: the arm/wrist decoupling of the model (``ArmStructure``) and the class
  measures wrist, elbow, shoulder (Spong sec. 4.9, seeds 000 and 003);
- ``linalg``: the factorisations in compiled code, the Jacobi SVD and the block Jacobi eigen-solver;
- this module: the analysis that puts them together, ``SingularityAnalyzer``, and its batches.

A configuration is singular when s_r <= ``sigma_threshold``; then the lost directions are the
left singular vectors u_i (i <= r) with s_i <= threshold and the null space the right singular
vectors of those and of the always-free directions (i > number of rows). Its kind (boundary or
interior) comes from the second-order term at the nearest singular configuration
(``SingularityAnalyzer.nearest_singular``, ``SingularityAnalyzer.kind``).

Batches (``SingularityAnalyzer.metrics``) run in compiled code (``batch_metrics``), allocation-free:
the singular values come from the eigenvalues of the Gram matrices J J^T (of the task rows and of
the 3x3 blocks of J_v, J_w; Jacobi rotations over blocks of 64 configurations,
``linalg.jacobi_eigenvalues_block``): values below ~1e-7 s1 are not resolved, far below any useful
threshold (above 1e-3 s1 they equal the SVD's to 1e-12). Chunks of the batch run on a small thread
pool (``batches``; the kernels release the GIL). One configuration (``analyze``) uses numpy's SVD, which also gives
the singular vectors.
"""

import math
from dataclasses import dataclass

import numpy as np

from .batches import in_chunks
from .chain import BASE, jacobian_columns_into, link_poses_into, reference_pose_into
from .errors import VelkinError
from .jdot import jacobian_dot
from .jit import kernel
from .kinematics import cross, jacobian, reference_target
from .linalg import (
    JACOBI_BLOCK,
    descending_diagonal_into,
    diagonal_is_converged,
    jacobi_eigenvalues_block,
    symmetric_eigenvalues_3,
    symmetric_eigenvalues_block,
)
from .manipulability import (
    Ellipsoid,
    Metrics,
    condition_number,
    force_ellipsoid,
    force_ellipsoid_of,
    inverse_condition,
    manipulability,
    manipulability_ellipsoid,
    manipulability_gradient,
    metrics_from_singular_values,
    metrics_from_table,
    metrics_into,
    metrics_rows,
    numerical_rank,
    rank_tolerance,
)
from .singularity_classes import (
    CLASS_THRESHOLD,
    CLASSES,
    KINDS,
    ROWS,
    ArmStructure,
    arm_structure,
    axis_lines,
    axis_lines_into,
    class_measures_into,
    class_measures_rows,
    classes_into,
    closest_point,
    closest_point_into,
    natural_task,
    task_rows,
)

# This module's names and, re-exported, those of its parts (the names velkin_core.singularity has always had).
__all__ = [
    "Analysis", "BatchAnalysis", "GRAM_RANK_RTOL", "SIGMA_THRESHOLD", "SingularityAnalyzer", "batch_metrics", "gram_into",
    "task_gram_into",
    # linalg
    "descending_diagonal_into", "diagonal_is_converged", "jacobi_eigenvalues_block", "symmetric_eigenvalues_3",
    "symmetric_eigenvalues_block",
    # manipulability
    "Ellipsoid", "Metrics", "condition_number", "force_ellipsoid", "inverse_condition", "manipulability",
    "manipulability_ellipsoid", "manipulability_gradient", "metrics_from_singular_values", "metrics_into", "metrics_rows",
    "numerical_rank", "rank_tolerance",
    # singularity_classes
    "CLASSES", "CLASS_THRESHOLD", "KINDS", "ROWS", "ArmStructure", "arm_structure", "axis_lines", "axis_lines_into",
    "class_measures_into", "class_measures_rows", "classes_into", "closest_point", "closest_point_into", "natural_task",
    "task_rows",
]

SIGMA_THRESHOLD = 1e-3
GRAM_RANK_RTOL = 1e-7  # rank tolerance relative to s1 for Gram-matrix singular values (batches)


@kernel
def _roots_into(x, k):
    """x[:k] <- sqrt(max(x, 0)): singular values from the eigenvalues of a Gram matrix."""
    for i in range(k):
        x[i] = math.sqrt(max(x[i], 0.0))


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
                  task_only, J, T, S, Sv, Sw, M, measures, classes, singular):
    """Singularity metrics of a batch Q (N, n) (SingularityAnalyzer.metrics), in blocks of JACOBI_BLOCK configurations.

    Per configuration i: base-frame Jacobian J[i] (6, n) and tool pose T[i] (3, 4) (chain.jacobian_batch's
    arithmetic); G = J J^T; the task singular values S[i] from the eigenvalues of its Gram matrix (task_gram_into)
    and those of J_v, J_w, Sv[i], Sw[i], from the eigenvalues of G's diagonal 3x3 blocks, all by
    jacobi_eigenvalues_block over the block of configurations; M[i] (3, 5) their metrics_into (task, linear, angular;
    generic ranks ``ranks``, rank tolerance GRAM_RANK_RTOL s_1); singular[i]: the task's s_r <= thresholds[0];
    measures[i] (3,), classes[i] (3,) as class_measures_into, classes_into (thresholds[1]). With ``task_only``, Sv, Sw
    and M[:, 1:] are not written, nor the measures of a configuration that is not singular (its classes hold there
    only).
    """
    n, N, k, kb = chain.shape[0], Q.shape[0], S.shape[1], Sv.shape[1]
    poses, G, e = np.empty((n, 3, 4)), np.empty((6, 6)), np.empty(3)
    z, o, scratch, p = np.empty((n, 3)), np.empty((n, 3)), np.empty((5, 3)), np.empty(3)
    A, rotation = np.empty((k, k, JACOBI_BLOCK)), np.empty((2, JACOBI_BLOCK))
    B, rotation_b = np.empty((3, 3, 2 * JACOBI_BLOCK)), np.empty((2, 2 * JACOBI_BLOCK))  # J_v J_v^T, then J_w J_w^T
    any_class = applies[0] or applies[1] or applies[2]
    for start in range(0, N, JACOBI_BLOCK):
        size = min(JACOBI_BLOCK, N - start)
        for c in range(JACOBI_BLOCK):
            if c >= size:  # pad the block with identity matrices (no rotations)
                for a in range(k):
                    for b in range(a, k):
                        A[a, b, c] = 1.0 if a == b else 0.0
                for a in range(3):
                    for b in range(a, 3):
                        B[a, b, c] = B[a, b, JACOBI_BLOCK + c] = 1.0 if a == b else 0.0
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
                    B[a, b, c], B[a, b, JACOBI_BLOCK + c] = G[a, b], G[3 + a, 3 + b]
        jacobi_eigenvalues_block(A, k, rotation)
        if not task_only:
            jacobi_eigenvalues_block(B, 3, rotation_b)
        for c in range(size):
            i = start + c
            descending_diagonal_into(A, k, c, S[i])
            _roots_into(S[i], k)
            for X, lane, row in ((Sv, c, 1), (Sw, JACOBI_BLOCK + c, 2)):
                if task_only:
                    break
                descending_diagonal_into(B, 3, lane, e)
                _roots_into(e, kb)
                for a in range(kb):
                    X[i, a] = e[a]
                metrics_into(X[i], ranks[row], GRAM_RANK_RTOL * X[i, 0], M[i, row])
            metrics_into(S[i], ranks[0], GRAM_RANK_RTOL * S[i, 0], M[i, 0])
            singular[i] = S[i, ranks[0] - 1] <= thresholds[0]
            if any_class and (singular[i] or not task_only):
                p[0], p[1], p[2] = T[i, 0, 3], T[i, 1, 3], T[i, 2, 3]
                class_measures_into(J[i], p, wrist, elbow, shoulder, reach, z, o, scratch, measures[i])
                classes_into(measures[i], applies, singular[i], thresholds[1], classes[i])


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
    """A batch (N, n): metrics, linear, angular with (N, ...) arrays (linear and angular None when they were left out:
    ``metrics_and_jacobians(task_only=True)``); singular (N,) bool; measures and classes:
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
        ellipsoids = {"linear": Ev, "angular": Ew, "force": force_ellipsoid_of(Ev), "moment": force_ellipsoid_of(Ew)}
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

    def metrics_and_jacobians(self, q, task_only=False):
        """(BatchAnalysis, J, T) of configurations (N, n): ``metrics`` and the base-frame Jacobians J (N, 6, n) at the
        tool origin and the tool poses T (N, 3, 4) (top rows [R | p]) it computed them from. ``task_only`` leaves
        out what the task's singularities do not need, a fifth of the work: the metrics of J_v and J_w
        (BatchAnalysis.linear and .angular None) and the class measures of configurations that are not singular
        (NaN); the rest, the classes included, is the same to the bit."""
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
                shoulder, reach, applies, self._thresholds, bool(task_only), J[part], T[part], S[part], Sv[part],
                Sw[part], M[part], measures[part], classes[part], singular[part],
            )

        in_chunks(run, N)
        batch = BatchAnalysis(
            tuple(ROWS[i] for i in st.task),
            metrics_from_table(S, M[:, 0]),
            None if task_only else metrics_from_table(Sv, M[:, 1]),
            None if task_only else metrics_from_table(Sw, M[:, 2]),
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
        """'boundary' or 'interior' (singularity_classes' docstring) from the second-order term u^T Jdot(q*, v) v on the null space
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
