"""Singularity analysis: metrics against their definitions, ellipsoids, lost directions, classification, batches."""

import numpy as np
import pytest

from velkin_core import VelkinError, jacobian, load_robot
from velkin_core.jdot import jacobian_dot
from velkin_core.singularity import (
    CLASSES,
    KINDS,
    SingularityAnalyzer,
    arm_structure,
    force_ellipsoid,
    manipulability,
    manipulability_ellipsoid,
    manipulability_gradient,
    symmetric_eigenvalues_3,
    task_rows,
)

PI = np.pi
RNG = np.random.default_rng(7)


def analyzer(name):
    return SingularityAnalyzer(load_robot(name))


def regular_configuration(a, rng, sigma=0.05):
    """A random configuration with s_r >= sigma (resampled until it is)."""
    robot = a.robot
    lo, hi = np.maximum(robot.lower, -PI), np.minimum(robot.upper, PI)
    while True:
        q = rng.uniform(lo, hi)
        if a.analyze(q).metrics.sigma_min >= sigma:
            return q


def root_of_measure(a, q0, joint, name):
    """Configuration where class measure ``name`` vanishes, moving one joint (scan, then golden-section search)."""

    def measure(x):
        q = np.array(q0, dtype=float)
        q[joint] = x
        J, T = jacobian(a.robot, q, with_pose=True)
        return float(a.measures(J, T[:3, 3])[name]), q

    xs = np.linspace(-PI, PI, 721)
    k = int(np.argmin([measure(x)[0] for x in xs]))
    lo, hi = xs[max(k - 1, 0)], xs[min(k + 1, len(xs) - 1)]
    for _ in range(120):
        m1, m2 = lo + 0.382 * (hi - lo), lo + 0.618 * (hi - lo)
        lo, hi = (lo, m2) if measure(m1)[0] < measure(m2)[0] else (m1, hi)
    return measure(0.5 * (lo + hi))[1]


# -- metrics ------------------------------------------------------------------------------------------


def test_planar_2r_manipulability_is_a1_a2_sin_theta2():
    """Spong / Lynch & Park: the 2R arm's task (vx, vy) has w = |a1 a2 sin q2| (a1 = a2 = 1 m)."""
    a = analyzer("planar2r")
    for q2 in (0.3, 1.0, 2.5, -0.7):
        m = a.analyze([0.4, q2]).metrics
        assert m.manipulability == pytest.approx(abs(np.sin(q2)), rel=1e-12)
        s = m.singular_values
        assert m.condition_number == pytest.approx(s[0] / s[1], rel=1e-12)
        assert m.inverse_condition == pytest.approx(s[1] / s[0], rel=1e-12)
        assert m.sigma_min == s[1] and m.rank == 2


@pytest.mark.parametrize("name", ["ur5e", "panda", "puma560", "stanford"])
def test_metrics_match_their_definitions(name):
    a = analyzer(name)
    q = regular_configuration(a, RNG)
    an = a.analyze(q)
    J = jacobian(a.robot, q)
    np.testing.assert_allclose(an.metrics.singular_values, np.linalg.svd(J, compute_uv=False), rtol=1e-12)
    assert an.metrics.manipulability == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-9)
    Jv, Jw = J[:3], J[3:]
    assert an.linear.manipulability == pytest.approx(np.sqrt(np.linalg.det(Jv @ Jv.T)), rel=1e-9)
    assert an.angular.manipulability == pytest.approx(np.sqrt(np.linalg.det(Jw @ Jw.T)), rel=1e-9)
    sv = np.linalg.svd(Jv, compute_uv=False)
    assert an.linear.condition_number == pytest.approx(sv[0] / sv[2], rel=1e-12)
    assert an.linear.sigma_min == pytest.approx(sv[2], rel=1e-12)
    assert not an.singular and an.kind is None and an.classes == ()


def test_rank_drops_by_one_at_a_singularity():
    a = analyzer("ur5e")
    assert a.analyze([0.1, -1.0, 1.2, 0.2, 0.8, 0.3]).metrics.rank == 6
    singular = a.analyze([0.1, -1.0, 1.2, 0.2, 0.0, 0.3])
    assert singular.metrics.rank == 5 and singular.metrics.manipulability < 1e-15
    assert singular.metrics.condition_number > 1e12 and singular.metrics.inverse_condition < 1e-12


def test_ellipsoids_reproduce_the_2r_example_of_lynch_and_park():
    """Seed 004: the 2R arm (L1 = L2 = 1) at theta = (0, pi/4) and (0, 3pi/4), J = [[-0.71, -0.71], [1.71, 0.71]] and
    [[-0.71, -0.71], [0.29, -0.71]]; the closer l_max / l_min is to 1, the more evenly the tip can move."""
    a = analyzer("planar2r")
    seed = {PI / 4: [[-0.71, -0.71], [1.71, 0.71]], 3 * PI / 4: [[-0.71, -0.71], [0.29, -0.71]]}
    ratio = {}
    for q2, J_seed in seed.items():
        J = jacobian(a.robot, [0.0, q2])
        np.testing.assert_allclose(J[:2], J_seed, atol=0.006)
        E = a.analyze([0.0, q2]).ellipsoids["linear"]
        np.testing.assert_allclose(E.axes.T @ E.axes, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(E.axes @ np.diag(E.semi_axes**2) @ E.axes.T, J[:3] @ J[:3].T, atol=1e-12)
        assert E.semi_axes[2] == 0.0  # no vz: a flat ellipse in the xy plane
        assert E.semi_axes[0] * E.semi_axes[1] == pytest.approx(np.sin(PI / 4), rel=1e-12)  # the area: w = |sin q2|
        ratio[q2] = E.semi_axes[0] / E.semi_axes[1]
    # equal areas, but the folded posture is the rounder one (l_max / l_min nearer 1)
    assert ratio[3 * PI / 4] < 0.5 * ratio[PI / 4]


def test_force_ellipsoid_is_the_inverse_of_the_velocity_ellipsoid():
    robot = load_robot("ur5e")
    J = jacobian(robot, [0.3, -1.0, 1.3, 0.2, 0.9, 0.1])
    V, F = manipulability_ellipsoid(J[:3]), force_ellipsoid(J[:3])
    np.testing.assert_allclose(F.axes, V.axes)
    np.testing.assert_allclose(F.semi_axes * V.semi_axes, 1.0, rtol=1e-12)
    # |J^T f| = 1 on the force ellipsoid's principal points
    for axis, length in zip(F.axes.T, F.semi_axes):
        assert np.linalg.norm(J[:3].T @ (length * axis)) == pytest.approx(1.0, rel=1e-9)


def test_lost_direction_and_null_space_at_the_2r_stretched_elbow():
    a = analyzer("planar2r")
    q1 = 0.4
    an = a.analyze([q1, 0.0])
    assert an.lost_directions.shape == (6, 1)
    radial = np.array([np.cos(q1), np.sin(q1), 0, 0, 0, 0])
    assert abs(an.lost_directions[:, 0] @ radial) == pytest.approx(1.0, abs=1e-12)
    J = jacobian(a.robot, [q1, 0.0])
    assert an.null_space.shape == (2, 1)
    np.testing.assert_allclose(J[:2] @ an.null_space, 0.0, atol=1e-12)  # the tip does not move
    np.testing.assert_allclose(np.abs(an.null_space[:, 0]), np.array([1, 2]) / np.sqrt(5), atol=1e-12)


def test_wrist_singularity_lost_direction_is_outside_the_range():
    a = analyzer("ur5e")
    q = [0.1, -1.0, 1.2, 0.2, 0.0, 0.3]
    an = a.analyze(q)
    J = jacobian(a.robot, q)
    assert an.lost_directions.shape == (6, 1)
    np.testing.assert_allclose(an.lost_directions[:, 0] @ J, 0.0, atol=1e-12)
    np.testing.assert_allclose(J @ an.null_space, 0.0, atol=1e-12)


def test_redundant_arm_has_a_self_motion_null_space_away_from_singularities():
    a = analyzer("panda")
    q = regular_configuration(a, RNG)
    an = a.analyze(q)
    assert not an.singular and an.lost_directions.shape == (6, 0) and an.null_space.shape == (7, 1)
    np.testing.assert_allclose(jacobian(a.robot, q) @ an.null_space, 0.0, atol=1e-12)


# -- structure and classification ----------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, task, classes, spherical",
    [
        ("planar2r", ("vx", "vy"), ("elbow",), False),
        ("planar3r", ("vx", "vy", "wz"), ("elbow",), False),
        ("scara", ("vx", "vy", "vz", "wz"), ("elbow",), False),
        ("elbow", ("vx", "vy", "vz"), ("elbow", "shoulder"), False),
        ("stanford", ("vx", "vy", "vz", "wx", "wy", "wz"), ("wrist", "shoulder"), True),
        ("puma560", ("vx", "vy", "vz", "wx", "wy", "wz"), ("wrist", "elbow", "shoulder"), True),
        ("ur5e", ("vx", "vy", "vz", "wx", "wy", "wz"), ("wrist", "elbow", "shoulder"), False),
        ("panda", ("vx", "vy", "vz", "wx", "wy", "wz"), (), False),
    ],
)
def test_structure_is_detected_from_the_model(name, task, classes, spherical):
    st = arm_structure(load_robot(name))
    assert tuple(task_rows(task)) == st.task
    assert st.classes == classes
    assert st.spherical_wrist is spherical
    assert st.rank == len(task)


KNOWN_SINGULARITIES = [
    # Spong sec. 4.9 and seeds 000/003: elbow stretched (boundary) or folded; aligned wrist axes (interior).
    ("planar2r", [0.3, 0.0], ("elbow",), "boundary"),
    ("planar2r", [0.3, PI], ("elbow",), "interior"),  # a1 = a2: folded onto the base, inside the disc
    ("planar3r", [0.2, 0.0, 0.5], ("elbow",), "boundary"),
    ("planar3r", [0.2, PI, 0.5], ("elbow",), "interior"),
    ("scara", [0.2, 0.0, 0.1, 0.3], ("elbow",), "boundary"),
    ("scara", [0.2, PI, 0.1, 0.3], ("elbow",), "boundary"),  # a1 != a2: the inner boundary
    ("elbow", [0.1, 0.5, 0.0], ("elbow",), "boundary"),
    ("elbow", [0.1, PI / 4, PI / 2], ("shoulder",), "interior"),  # a2 c2 + a3 c23 = 0: wrist on z0
    ("elbow", [0.1, 0.5, PI], ("elbow", "shoulder"), "interior"),  # folded onto the shoulder, on z0
    ("stanford", [0.1, 0.5, 0.4, 0.2, 0.0, 0.3], ("wrist",), "interior"),
    ("stanford", [0.1, 0.0, 0.4, 0.2, 0.8, 0.3], ("shoulder",), "boundary"),  # d2 offset: a cylinder it cannot enter
    ("puma560", [0.1, 0.5, 0.4, 0.2, 0.0, 0.3], ("wrist",), "interior"),
    ("ur5e", [0.1, -1.0, 1.2, 0.2, 0.0, 0.3], ("wrist",), "interior"),
    ("ur5e", [0.1, -1.0, 1.2, 0.2, PI, 0.3], ("wrist",), "interior"),
    ("ur5e", [0.1, -1.0, 0.0, 0.2, 0.8, 0.3], ("elbow",), "boundary"),
    ("panda", [0.0] * 7, (), "interior"),  # axes 1, 3, 5, 7 in a line
]


@pytest.mark.parametrize("name, q, classes, kind", KNOWN_SINGULARITIES)
def test_classification_at_known_singular_configurations(name, q, classes, kind):
    an = analyzer(name).analyze(q)
    assert an.singular and an.metrics.sigma_min < 1e-12
    assert an.classes == classes
    assert an.kind == kind
    assert set(an.classes) <= set(CLASSES) and an.kind in KINDS


@pytest.mark.parametrize(
    "name, joint, cls",
    [("ur5e", 1, "shoulder"), ("puma560", 2, "elbow"), ("puma560", 1, "shoulder"), ("stanford", 1, "shoulder"), ("elbow", 1, "shoulder")],
)
def test_each_class_condition_is_an_exact_factor_of_the_singularity(name, joint, cls):
    """Where a class measure vanishes (found by moving one joint) the Jacobian is singular, classified as that class."""
    a = analyzer(name)
    q = root_of_measure(a, [0.1, 0.5, 0.4, 0.2, 0.8, 0.3][: a.robot.n], joint, cls)
    an = a.analyze(q)
    assert an.metrics.sigma_min < 1e-9
    assert an.classes == (cls,)


@pytest.mark.parametrize("name", ["puma560", "stanford"])
def test_spherical_wrist_determinant_splits_into_arm_and_wrist(name):
    a = analyzer(name)
    for _ in range(5):
        q = RNG.uniform(-PI, PI, 6)
        det11, det22 = a.analyze(q).decoupled
        assert det11 * det22 == pytest.approx(np.linalg.det(jacobian(a.robot, q)), rel=1e-9, abs=1e-14)
    q[4] = 0.0
    assert abs(a.analyze(q).decoupled[1]) < 1e-15  # theta5 = 0: det J22 = 0


def test_kind_near_but_not_at_a_singularity_comes_from_the_nearest_singular_configuration():
    a = analyzer("ur5e")
    near_wrist = a.analyze([0.1, -1.0, 1.2, 0.2, 2e-4, 0.3])
    near_elbow = a.analyze([0.1, -1.0, 2e-4, 0.2, 0.8, 0.3])
    assert near_wrist.singular and 0 < near_wrist.metrics.sigma_min < 1e-3
    assert (near_wrist.kind, near_wrist.classes) == ("interior", ("wrist",))
    assert (near_elbow.kind, near_elbow.classes) == ("boundary", ("elbow",))
    qs = a.nearest_singular([0.1, -1.0, 1.2, 0.2, 2e-4, 0.3])
    assert abs(qs[4]) < 1e-8 and np.allclose(np.delete(qs, 4), [0.1, -1.0, 1.2, 0.2, 0.3], atol=1e-3)


def test_thresholds_decide_what_counts_as_singular():
    q = [0.1, -1.0, 1.2, 0.2, 0.02, 0.3]
    assert not analyzer("ur5e").analyze(q).singular
    loose = SingularityAnalyzer(load_robot("ur5e"), sigma_threshold=0.05).analyze(q)
    assert loose.singular and loose.classes == ("wrist",)


# -- batches -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["ur5e", "planar2r", "scara", "panda", "stanford"])
def test_batch_matches_the_single_configuration_analysis(name):
    a = analyzer(name)
    known = [q for n, q, *_ in KNOWN_SINGULARITIES if n == name]  # singular samples too
    Q = np.vstack([RNG.uniform(-PI, PI, (30, a.robot.n))] + [np.array(known)] * bool(known))
    B = a.metrics(Q)
    for k, q in enumerate(Q):
        an = a.analyze(q)
        np.testing.assert_allclose(B.metrics.singular_values[k], an.metrics.singular_values, rtol=1e-7, atol=1e-7)
        np.testing.assert_allclose(B.linear.singular_values[k], an.linear.singular_values, atol=1e-7)
        assert B.metrics.manipulability[k] == pytest.approx(an.metrics.manipulability, rel=1e-7, abs=1e-7)
        assert B.singular[k] == an.singular
        for c, value in an.measures.items():
            assert B.measures[c][k] == pytest.approx(value, rel=1e-9, abs=1e-12)
        assert tuple(c for c, mask in B.classes.items() if mask[k]) == an.classes


def test_batch_labels_name_the_class_per_sample():
    a = analyzer("ur5e")
    Q = np.array([[0.1, -1.0, 1.2, 0.2, 0.8, 0.3], [0.1, -1.0, 1.2, 0.2, 0.0, 0.3],
                  [0.1, -1.0, 0.0, 0.2, 0.8, 0.3], [0.1, -1.0, 0.0, 0.2, 0.0, 0.3]])
    assert list(a.metrics(Q).labels()) == ["", "wrist", "elbow", "wrist+elbow"]


def test_large_batches_run_in_chunks_with_the_same_result():
    a = analyzer("ur5e")
    Q = RNG.uniform(-PI, PI, (10_000, 6))
    whole = a.metrics(Q)
    part = a.metrics(Q[7000:7100])
    np.testing.assert_array_equal(whole.metrics.singular_values[7000:7100], part.metrics.singular_values)
    np.testing.assert_array_equal(whole.measures["wrist"][7000:7100], part.measures["wrist"])
    assert whole.singular.shape == (10_000,)


@pytest.mark.parametrize("name", ["ur5e", "panda", "planar2r", "stanford"])
def test_task_only_metrics_leave_out_nothing_the_task_needs(name):
    """metrics_and_jacobians(q, task_only=True), as the recording analysis calls it, skips J_v's and J_w's
    eigenvalues and the class measures of regular configurations: the task metrics, singular flags, classes,
    Jacobians and poses are the same bytes, and so are the measures of the singular configurations."""
    a = analyzer(name)
    known = [q for n, q, *_ in KNOWN_SINGULARITIES if n == name]
    Q = np.vstack([RNG.uniform(-PI, PI, (300, a.robot.n))] + [np.array(known)] * bool(known))
    full, J, T = a.metrics_and_jacobians(Q)
    task, J2, T2 = a.metrics_and_jacobians(Q, task_only=True)
    assert full.linear is not None and task.linear is None and task.angular is None
    for field in ("singular_values", "manipulability", "sigma_min", "condition_number"):
        assert getattr(task.metrics, field).tobytes() == getattr(full.metrics, field).tobytes(), field
    assert J2.tobytes() == J.tobytes() and T2.tobytes() == T.tobytes()
    assert np.array_equal(task.singular, full.singular) and (not known or task.singular.any())
    for c in full.classes:
        assert np.array_equal(task.classes[c], full.classes[c])
        assert task.measures[c][full.singular].tobytes() == full.measures[c][full.singular].tobytes()
        assert np.isnan(task.measures[c][~full.singular]).all()


@pytest.mark.parametrize("seed", range(8))
def test_random_chains_are_analysed_consistently(random_robot, seed):
    robot = random_robot(seed)
    a = SingularityAnalyzer(robot)
    Q = RNG.uniform(-PI, PI, (5, robot.n))
    B = a.metrics(Q)
    for k in range(5):
        an = a.analyze(Q[k])
        assert np.all(np.isfinite(an.metrics.singular_values))
        np.testing.assert_allclose(B.metrics.singular_values[k], an.metrics.singular_values, rtol=1e-6, atol=1e-7)


# -- formulas ------------------------------------------------------------------------------------------


def test_closed_form_3x3_eigenvalues():
    for A in [np.eye(3), np.diag([1.0, 1.0, 2.0]), np.diag([3.0, 0.0, 0.0]), np.zeros((3, 3))]:
        np.testing.assert_allclose(symmetric_eigenvalues_3(A), np.sort(np.linalg.eigvalsh(A))[::-1], atol=1e-14)
    M = RNG.normal(size=(200, 3, 3))
    S = M + np.swapaxes(M, 1, 2)
    np.testing.assert_allclose(symmetric_eigenvalues_3(S), np.linalg.eigvalsh(S)[:, ::-1], atol=1e-12)


def test_manipulability_gradient_matches_finite_differences():
    robot = load_robot("panda")
    q = np.array([0.1, -0.3, 0.2, -1.8, 0.1, 1.6, 0.4])
    dJ = jacobian_dot(robot, np.tile(q, (7, 1)), np.eye(7))
    g = manipulability_gradient(jacobian(robot, q), dJ, 6)
    h = 1e-6
    w = lambda x: manipulability(np.linalg.svd(jacobian(robot, x), compute_uv=False), 6)  # noqa: E731
    fd = np.array([(w(q + h * e) - w(q - h * e)) / (2 * h) for e in np.eye(7)])
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-9)


# -- bad input -----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"sigma_threshold": -1.0}, "sigma_threshold"),
        ({"class_threshold": np.nan}, "class_threshold"),
        ({"task": "vx,vq"}, "task"),
        ({"task": ["vx", "vx"]}, "task"),
    ],
)
def test_bad_options_raise_the_core_error_naming_them(kwargs, needle):
    with pytest.raises(VelkinError, match=needle):
        SingularityAnalyzer(load_robot("ur5e"), **kwargs)


def test_bad_configurations_raise_the_core_error_naming_q():
    a = analyzer("ur5e")
    with pytest.raises(VelkinError, match="q"):
        a.analyze([0.1] * 5)
    with pytest.raises(VelkinError, match="q"):
        a.analyze([0.1, np.nan, 0, 0, 0, 0])
    with pytest.raises(VelkinError, match="batch"):
        a.metrics([0.1] * 6)
    with pytest.raises(VelkinError, match="metrics"):
        a.analyze(np.zeros((2, 6)))


@pytest.mark.parametrize("name", ["ur5e", "panda", "puma560", "stanford", "scara", "planar2r"])
def test_batch_singular_values_match_the_svd_to_1e_12(name):
    """The batched Gram-matrix eigenvalues (Jacobi over blocks) against numpy's SVD of the task Jacobian, wherever
    s_r >= 1e-3 s_1 (below, the Gram matrix's rounding grows as eps s_1^2 / s_r)."""
    a = analyzer(name)
    Q = np.random.default_rng(3).uniform(-PI, PI, (3000, a.robot.n))
    B = a.metrics(Q)
    S = np.linalg.svd(jacobian(a.robot, Q)[:, list(a.structure.task)], compute_uv=False)
    ok = S[:, a.structure.rank - 1] >= 1e-3 * S[:, 0]
    assert ok.sum() > 1000
    np.testing.assert_allclose(B.metrics.singular_values[ok], S[ok], rtol=0, atol=1e-12)
    r = a.structure.rank
    np.testing.assert_allclose(B.metrics.manipulability[ok], np.prod(S[ok, :r], axis=1), rtol=1e-9)
    np.testing.assert_allclose(B.metrics.condition_number[ok], S[ok, 0] / S[ok, r - 1], rtol=1e-9)
