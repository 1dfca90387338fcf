"""Singularity classes (Spong sec. 4.9, seeds 000 and 003): the arm/wrist decoupling of a model and the class
measures, geometric conditions tested on its joint axes.

The structure (``ArmStructure``, computed once from the Jacobian at a few fixed sample configurations):
the task rows (``ROWS``; all six for n >= 6, else the rows the arm's motion spans, e.g. vx, vy for
planar2r, vx, vy, vz, wz for the SCARA; ``natural_task``), the generic ranks of the task Jacobian,
of J_v and of J_w, and the split of the joints: the arm joints are the first r_v (generic rank of
J_v), the wrist joints the rest. W is the wrist point: the centre of a spherical wrist; otherwise,
for the elbow test, the point of the first wrist axis nearest the second (UR: on axis 4) and, for the
shoulder test, the point where the last two axes meet (UR: wrist 2 and 3); the tool origin for arms
without a wrist.

Classes (public names, ``CLASSES``):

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
axes). The test runs at the nearest singular configuration (``singularity.SingularityAnalyzer.kind``).

The measures are compiled kernels over one base-frame Jacobian (``class_measures_into``; the joint
axes as lines from its columns, Spong eq. 4.53), looped over batches in compiled code.
"""

import math
from dataclasses import dataclass

import numpy as np

from .chain import cross
from .conventions import ROWS
from .errors import VelkinError
from .jit import kernel
from .kinematics import jacobian
from .manipulability import numerical_rank

CLASSES = ("wrist", "elbow", "shoulder")
KINDS = ("boundary", "interior")
CLASS_THRESHOLD = 0.01
_SAMPLES = 6
_PARALLEL = 1e-9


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
        zv = cross(z[i], (J[0, i], J[1, i], J[2, i]))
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
            u[0], u[1], u[2] = cross(z[wrist[1]], z[wrist[2]])
            out[0] = abs(_dot3(z[wrist[0]], u))
        else:
            u[0], u[1], u[2] = cross(z[wrist[0]], z[wrist[1]])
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
        u[0], u[1], u[2] = cross(a, b)
        out[1] = abs(_dot3(z[i], u)) / max(na * nb, 1e-300)
    if shoulder:
        u[0], u[1], u[2] = cross(z[0], z[1])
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
def class_measures_rows(J, P, wrist, elbow, shoulder, reach, applies, singular, threshold, measures, classes):
    """class_measures_into and classes_into for each configuration of J (N, 6, n), P (N, 3), singular (N,):
    measures (N, 3), classes (N, 3)."""
    n = J.shape[2]
    z, o, scratch = np.empty((n, 3)), np.empty((n, 3)), np.empty((5, 3))
    for k in range(J.shape[0]):
        class_measures_into(J[k], P[k], wrist, elbow, shoulder, reach, z, o, scratch, measures[k])
        classes_into(measures[k], applies, singular[k], threshold, classes[k])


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
