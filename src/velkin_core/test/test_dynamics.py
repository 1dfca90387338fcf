"""Dynamics: RNEA against the Lagrangian closed form of the two-link arm and against Craig's per-link algorithm;
M q_ddot + C q_dot + g; M from the CRBA against the kinetic energy; passivity; gravity from the potential energy;
Cartesian dynamics; the built-in inertial data; bad input."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from velkin_core import Inertial, VelkinError, jacobian, link_poses, load_robot
from velkin_core.dh import robot_from_dh
from velkin_core.dynamics import (
    GRAVITY,
    DynamicsWorkspace,
    cartesian_dynamics,
    coriolis_matrix,
    coriolis_torques,
    gravity_torques,
    mass_matrix,
    require_inertia,
    rnea,
)
from velkin_core.jdot import jacobian_dot
from velkin_core.kinematics import cross
from velkin_core.propagation import link_twists
from velkin_core.robots.builtins import BUILTINS
from velkin_core.statics import joint_frame_transforms, joint_torques

WITH_INERTIA = ("planar2r", "puma560", "ur5e", "panda")
ROBOTS = {name: load_robot(name) for name in WITH_INERTIA}
WS = {name: DynamicsWorkspace(robot) for name, robot in ROBOTS.items()}
VERTICAL = np.array([0.0, -9.81, 0.0])  # gravity in the plane of the planar arms


def two_link(m1, m2, l1, lc1, lc2, I1, I2, l2=1.0):
    """A planar 2R arm in the DH YAML schema: link i's COM lc_i from joint i along the link, inertia I_i about z."""
    row = lambda name, l, m, lc, I: {  # noqa: E731
        "name": name, "a": l, "alpha": 0.0, "d": 0.0, "theta": 0.0,
        "mass": m, "com": [lc - l, 0.0, 0.0], "inertia": [0.01, 0.02, I, 0.0, 0.0, 0.0],
    }
    return robot_from_dh({"name": "two_link", "joints": [row("j1", l1, m1, lc1, I1), row("j2", l2, m2, lc2, I2)]})


def lagrangian_two_link(p, q, qd, qdd, g=9.81):
    """Spong sec. 7.4.2, from the Euler-Lagrange equations: tau = D(q) q_ddot + C(q, q_dot) q_dot + phi(q) with
    d11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 c2) + I1 + I2, d12 = m2 (lc2^2 + l1 lc2 c2) + I2, d22 = m2 lc2^2 + I2,
    h = -m2 l1 lc2 s2; phi1 = (m1 lc1 + m2 l1) g c1 + m2 lc2 g c12, phi2 = m2 lc2 g c12 (gravity -g y)."""
    m1, m2, l1, lc1, lc2, I1, I2 = p
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    h = -m2 * l1 * lc2 * s2
    phi1 = (m1 * lc1 + m2 * l1) * g * math.cos(q[0]) + m2 * lc2 * g * math.cos(q[0] + q[1])
    phi2 = m2 * lc2 * g * math.cos(q[0] + q[1])
    D = np.array([[d11, d12], [d12, d22]])
    return D, np.array([
        d11 * qdd[0] + d12 * qdd[1] + h * qd[1] ** 2 + 2 * h * qd[0] * qd[1] + phi1,
        d12 * qdd[0] + d22 * qdd[1] - h * qd[0] ** 2 + phi2,
    ])


PARAMS = {
    "planar2r rods": (1.0, 1.0, 1.0, 0.5, 0.5, 1 / 12, 1 / 12),  # the built-in: uniform 1 kg, 1 m rods
    "unequal": (2.0, 0.7, 0.9, 0.3, 0.6, 0.05, 0.02),
    "point masses": (1.5, 0.8, 0.6, 0.6, 1.0, 0.0, 0.0),
}


@pytest.mark.parametrize("name", sorted(PARAMS))
def test_rnea_equals_the_lagrangian_closed_form_of_the_two_link_arm(name):
    p = PARAMS[name]
    robot = ROBOTS["planar2r"] if name == "planar2r rods" else two_link(*p)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q, qd, qdd = rng.uniform(-3, 3, (3, 2))
        D, tau = lagrangian_two_link(p, q, qd, qdd)
        np.testing.assert_allclose(rnea(robot, q, qd, qdd, gravity=VERTICAL), tau, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(mass_matrix(robot, q), D, rtol=1e-12, atol=1e-14)


def test_planar_arm_carries_no_gravity_with_the_default_gravity():
    """The arm moves in the base x-y plane; the default gravity is -z, normal to it."""
    q = [0.4, -1.1]
    np.testing.assert_allclose(gravity_torques(ROBOTS["planar2r"], q), 0.0, atol=1e-14)
    assert np.abs(gravity_torques(ROBOTS["planar2r"], q, VERTICAL)).min() > 1.0


def inertial_random_robot(random_robot, seed):
    """A random chain (conftest) with random physically valid inertia on every link."""
    robot = random_robot(seed)
    rng = np.random.default_rng(seed + 1000)
    joints = []
    for j in robot.joints:
        A = rng.normal(size=(3, 3))
        joints.append(dataclasses.replace(j, inertial=Inertial(rng.uniform(0.2, 3.0), rng.uniform(-0.3, 0.3, 3), A @ A.T * 0.05)))
    return type(robot)(robot.name, joints, tool=robot.tool)


def rnea_craig(robot, q, qd, qdd, gravity=GRAVITY, wrench=None, frame="base"):
    """Craig's iterative Newton-Euler algorithm (Craig sec. 6.5, eqs. 6.45-6.53), one link at a time: tau (n,).

    Frames are the joint frames J_i of ``statics.joint_frame_transforms`` (Craig's link frames:
    origin on joint axis i, which is z_i = ``joints[i].axis``); R, P: rotation and origin of J_i in
    J_{i-1}. Outward, in J_i: w_i = R^T w_{i-1} + qd_i z_i, w_dot_i = R^T w_dot_{i-1} + R^T w_{i-1} x qd_i z_i
    + qdd_i z_i, v_dot_i = R^T (w_dot_{i-1} x P + w_{i-1} x (w_{i-1} x P) + v_dot_{i-1}) (+ 2 w_i x d_dot_i z_i
    + d_ddot_i z_i, prismatic), v_dot_c = w_dot x P_c + w x (w x P_c) + v_dot, F = m v_dot_c,
    N = I w_dot + w x I w. Inward: f_i = R f_{i+1} + F_i, n_i = N_i + R n_{i+1} + P_c x F_i + P x R f_{i+1},
    tau_i = n_i . z_i (f_i . z_i, prismatic). The test oracle for ``rnea``; one configuration only.
    """
    require_inertia(robot)
    q, qd, qdd = (np.asarray(x, dtype=float) for x in (q, qd, qdd))
    T = joint_frame_transforms(robot, q)
    w, wd, vd = np.zeros(3), np.zeros(3), -np.asarray(gravity, dtype=float)
    forces, moments = [], []
    for i, joint in enumerate(robot.joints):
        R, P, z = T[i, :3, :3], T[i, :3, 3], joint.axis
        RB, pB = joint.offset[:3, :3], joint.offset[:3, 3]
        com = RB @ joint.inertial.com + pB  # in J_i
        inertia = RB @ joint.inertial.inertia @ RB.T
        vd = R.T @ (cross(wd, P) + cross(w, cross(w, P)) + vd)
        if robot.is_revolute[i]:
            w_prev = R.T @ w
            w = w_prev + qd[i] * z
            wd = R.T @ wd + cross(w_prev, qd[i] * z) + qdd[i] * z
        else:
            w, wd = R.T @ w, R.T @ wd
            vd = vd + 2.0 * cross(w, qd[i] * z) + qdd[i] * z
        vc = cross(wd, com) + cross(w, cross(w, com)) + vd
        forces.append(joint.inertial.mass * vc)
        moments.append(inertia @ wd + cross(w, inertia @ w))
    if wrench is None:
        tip = np.zeros(6)
    else:
        tip = np.asarray(wrench, dtype=float)
        if frame == "base":
            R_0t = np.linalg.multi_dot(list(T))[:3, :3]
            tip = np.concatenate([R_0t.T @ tip[:3], R_0t.T @ tip[3:]])
    f, n = tip[:3], tip[3:]  # f_{n+1}, n_{n+1}: at the tool origin, tool axes
    tau = np.empty(robot.n)
    for i in reversed(range(robot.n)):
        joint = robot.joints[i]
        RB, pB = joint.offset[:3, :3], joint.offset[:3, 3]
        com = RB @ joint.inertial.com + pB
        R, P = T[i + 1, :3, :3], T[i + 1, :3, 3]  # J_{i+1} in J_i (the tool for the last link)
        Rf = R @ f
        n = moments[i] + R @ n + cross(com, forces[i]) + cross(P, Rf)
        f = Rf + forces[i]
        tau[i] = n @ joint.axis if robot.is_revolute[i] else f @ joint.axis
    return tau


@pytest.mark.parametrize("name", WITH_INERTIA)
def test_rnea_equals_craigs_iterative_newton_euler(name):
    robot, rng = ROBOTS[name], np.random.default_rng(2)
    for frame in ("base", "tool"):
        q, qd, qdd = rng.uniform(-2, 2, (3, robot.n))
        F, g = rng.normal(size=6), rng.normal(size=3) * 5
        tau = rnea(robot, q, qd, qdd, gravity=g, wrench=F, frame=frame, workspace=WS[name])
        np.testing.assert_allclose(tau, rnea_craig(robot, q, qd, qdd, gravity=g, wrench=F, frame=frame), rtol=1e-11, atol=1e-11)


def test_rnea_equals_craig_on_chains_no_dh_table_gives(random_robot):
    """Arbitrary A, B and axes, prismatic joints included."""
    for seed in range(25):
        robot = inertial_random_robot(random_robot, seed)
        rng = np.random.default_rng(seed)
        q, qd, qdd = rng.uniform(-2, 2, (3, robot.n))
        F = rng.normal(size=6)
        np.testing.assert_allclose(rnea(robot, q, qd, qdd, wrench=F, frame="tool"), rnea_craig(robot, q, qd, qdd, wrench=F, frame="tool"), atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(WITH_INERTIA), seed=st.integers(0, 2**32 - 1))
def test_rnea_is_mass_matrix_coriolis_and_gravity(name, seed):
    """tau = M q_ddot + C q_dot + g with M from the composite-rigid-body algorithm (an independent algorithm)."""
    robot, ws, rng = ROBOTS[name], WS[name], np.random.default_rng(seed)
    q, qd, qdd = rng.uniform(-3, 3, (3, robot.n))
    expected = mass_matrix(robot, q, ws) @ qdd + coriolis_torques(robot, q, qd, ws) + gravity_torques(robot, q, workspace=ws)
    np.testing.assert_allclose(rnea(robot, q, qd, qdd, workspace=ws), expected, rtol=1e-10, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(name=st.sampled_from(WITH_INERTIA), seed=st.integers(0, 2**32 - 1))
def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy(name, seed):
    """q_dot^T M q_dot / 2 = sum_i (m_i |v_ci|^2 + w_i^T I_i w_i) / 2, with the link twists from Craig's velocity
    propagation (propagation.py)."""
    robot, rng = ROBOTS[name], np.random.default_rng(seed)
    q, qd = rng.uniform(-3, 3, (2, robot.n))
    M = mass_matrix(robot, q, WS[name])
    np.testing.assert_allclose(M, M.T, atol=1e-14)
    assert np.linalg.eigvalsh(M).min() > 0.0
    kinetic = 0.0
    for j, (v, w) in zip(robot.joints, link_twists(robot, q, qd)[1:].reshape(-1, 2, 3)):
        vc = v + np.cross(w, j.inertial.com)
        kinetic += 0.5 * (j.inertial.mass * vc @ vc + w @ j.inertial.inertia @ w)
    assert 0.5 * qd @ M @ qd == pytest.approx(kinetic, rel=1e-10, abs=1e-14)


@pytest.mark.parametrize("name", WITH_INERTIA)
def test_passivity_mdot_minus_2c_is_skew_symmetric(name):
    robot, ws, rng = ROBOTS[name], WS[name], np.random.default_rng(4)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, (2, robot.n))
        C = coriolis_matrix(robot, q, qd, ws)
        np.testing.assert_allclose(C @ qd, coriolis_torques(robot, q, qd, ws), atol=1e-12)
        eps = 1e-6
        Mdot = (mass_matrix(robot, q + eps * qd, ws) - mass_matrix(robot, q - eps * qd, ws)) / (2 * eps)
        N = Mdot - 2 * C
        assert np.abs(N).max() > 1e-3  # not trivially zero
        np.testing.assert_allclose(N + N.T, 0.0, atol=1e-7 * np.abs(N).max())


def potential_energy(robot, q, gravity=GRAVITY):
    """U = -sum_i m_i gravity . c_i(q), the centres of mass placed by the forward kinematics."""
    T = link_poses(robot, q)[1:]
    return -sum(j.inertial.mass * gravity @ (Ti[:3, :3] @ j.inertial.com + Ti[:3, 3]) for j, Ti in zip(robot.joints, T))


@pytest.mark.parametrize("name", WITH_INERTIA)
def test_gravity_torques_are_the_gradient_of_the_potential_energy(name):
    robot, rng = ROBOTS[name], np.random.default_rng(5)
    gravity = VERTICAL if name == "planar2r" else GRAVITY
    for _ in range(5):
        q, eps = rng.uniform(-2, 2, robot.n), 1e-6
        grad = [(potential_energy(robot, q + eps * e, gravity) - potential_energy(robot, q - eps * e, gravity)) / (2 * eps) for e in np.eye(robot.n)]
        np.testing.assert_allclose(gravity_torques(robot, q, gravity, WS[name]), grad, rtol=1e-6, atol=1e-7)


def test_gravity_compensation_of_the_ur5e_is_known_by_hand():
    """At q = 0 the UR5e is stretched out horizontally: the shoulder-lift joint carries every link outboard of it,
    sum m_i g x_i (x_i: horizontal distance of COM i from the joint-2 axis); the vertical joint 1 carries nothing."""
    robot = ROBOTS["ur5e"]
    g = gravity_torques(robot, np.zeros(6), workspace=WS["ur5e"])
    T = link_poses(robot, np.zeros(6))
    arm = sum(j.inertial.mass * 9.81 * (Ti[:3, :3] @ j.inertial.com + Ti[:3, 3])[0] for j, Ti in zip(robot.joints[1:], T[2:]))
    assert g[0] == pytest.approx(0.0, abs=1e-12)
    assert abs(g[1]) == pytest.approx(abs(arm), rel=1e-12)
    assert abs(g[1]) > 30.0


@pytest.mark.parametrize("frame", ["base", "tool"])
def test_external_wrench_adds_jacobian_transpose(frame):
    robot, rng = ROBOTS["panda"], np.random.default_rng(6)
    q, qd, qdd = rng.uniform(-2, 2, (3, 7))
    F = rng.normal(size=6)
    extra = rnea(robot, q, qd, qdd, wrench=F, frame=frame) - rnea(robot, q, qd, qdd)
    np.testing.assert_allclose(extra, joint_torques(robot, q, F, frame), atol=1e-12)


def test_batches_equal_single_calls():
    robot, ws, rng = ROBOTS["ur5e"], WS["ur5e"], np.random.default_rng(7)
    Q, Qd, Qdd = rng.uniform(-2, 2, (3, 5, 6))
    F = rng.normal(size=6)
    for frame in ("base", "tool"):
        batch = rnea(robot, Q, Qd, Qdd, wrench=F, frame=frame, workspace=ws)
        np.testing.assert_allclose(batch, [rnea(robot, *x, wrench=F, frame=frame, workspace=ws) for x in zip(Q, Qd, Qdd)], atol=1e-12)
    np.testing.assert_allclose(mass_matrix(robot, Q, ws), [mass_matrix(robot, q, ws) for q in Q], atol=1e-12)
    np.testing.assert_allclose(coriolis_matrix(robot, Q, Qd, ws), [coriolis_matrix(robot, *x, ws) for x in zip(Q, Qd)], atol=1e-12)


def test_workspace_methods_equal_the_functions_into_their_own_buffers():
    robot, ws, rng = ROBOTS["panda"], DynamicsWorkspace(ROBOTS["panda"]), np.random.default_rng(9)
    q, qd, qdd = rng.uniform(-2, 2, (3, robot.n))
    tau = ws.rnea(q, qd, qdd)
    assert tau is ws.tau
    np.testing.assert_array_equal(tau, rnea(robot, q, qd, qdd))
    np.testing.assert_array_equal(ws.rnea(list(q), list(qd), list(qdd)), rnea(robot, q, qd, qdd))  # converted
    np.testing.assert_array_equal(ws.gravity_torques(q), gravity_torques(robot, q))
    assert ws.gravity_torques(q) is ws.tau
    M = ws.mass_matrix(q)
    assert M is ws.M
    np.testing.assert_array_equal(M, mass_matrix(robot, q))
    fresh = rnea(robot, q, qd, qdd, workspace=ws)  # the functions return new arrays, even with a workspace
    assert fresh is not ws.tau and not np.shares_memory(fresh, ws.tau)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda ws: ws.rnea(np.zeros((7, 7)), np.zeros(7), np.zeros(7)), "q: the workspace's methods take one configuration"),
        (lambda ws: ws.rnea(np.zeros(7), np.zeros((7, 7)), np.zeros(7)), "qd: the workspace's methods take one configuration"),
        (lambda ws: ws.rnea(np.zeros(7), np.zeros(7), np.full(7, np.nan)), "qdd: non-finite"),
        (lambda ws: ws.gravity_torques(np.zeros((7, 7))), "q: the workspace's methods"),
        (lambda ws: ws.gravity_torques(np.zeros(6)), "q: expected 7 values"),
        (lambda ws: ws.mass_matrix(np.zeros((7, 7))), "q: the workspace's methods"),
        (lambda ws: ws.mass_matrix(np.array([0.0] * 6 + [np.inf])), "q: non-finite"),
    ],
)
def test_workspace_methods_refuse_batches_and_bad_values(call, field):
    """A (7, 7) array must not pass for one configuration of the 7-joint Panda."""
    with pytest.raises(VelkinError, match=field):
        call(WS["panda"])


def test_cartesian_dynamics_reproduce_the_joint_torques():
    """F = Mx x_ddot + Vx + Gx with x_ddot = J q_ddot + J_dot q_dot is the tip wrench J^-T tau of tau = RNEA."""
    robot, rng = ROBOTS["ur5e"], np.random.default_rng(8)
    q = np.array([0.3, -1.2, 1.4, -0.5, 1.1, 0.4])
    qd, qdd = rng.normal(size=(2, 6))
    Mx, Vx, Gx = cartesian_dynamics(robot, q, qd)
    J = jacobian(robot, q)
    xdd = J @ qdd + jacobian_dot(robot, q, qd) @ qd
    np.testing.assert_allclose(J.T @ (Mx @ xdd + Vx + Gx), rnea(robot, q, qd, qdd), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(Mx, Mx.T, rtol=1e-9, atol=1e-9)
    assert np.linalg.eigvalsh(Mx).min() > 0.0
    np.testing.assert_allclose(J.T @ Gx, gravity_torques(robot, q), atol=1e-9)


@pytest.mark.parametrize(
    "name, q, match",
    [
        ("ur5e", [0.3, -1.2, 1.4, -0.5, 0.0, 0.4], "singular"),  # wrist singularity theta5 = 0
        ("panda", [0.1] * 7, "6-joint"),
        ("planar2r", [0.1, 0.2], "6-joint"),
    ],
)
def test_cartesian_dynamics_refuse_singular_or_non_square_arms(name, q, match):
    with pytest.raises(VelkinError, match=match):
        cartesian_dynamics(ROBOTS[name], q, np.zeros(len(q)))


@pytest.mark.parametrize("name", WITH_INERTIA)
def test_builtin_inertial_data_is_physically_valid(name):
    """Mass >= 0; inertia symmetric with principal moments >= 0 obeying the triangle inequality, except where the
    published data does not: Armstrong et al.'s link 3 of the PUMA 560 (0.0125 + 0.066 < 0.086), kept as published."""
    for k, j in enumerate(ROBOTS[name].joints):
        I = j.inertial.inertia
        assert j.inertial.mass >= 0.0
        np.testing.assert_allclose(I, I.T)
        p = np.linalg.eigvalsh(I)
        assert p.min() >= -1e-12
        assert (p[0] + p[1] >= p[2] - 1e-12) != (name == "puma560" and k == 2)


def test_builtin_ur5e_masses_are_the_published_ones():
    assert [j.inertial.mass for j in ROBOTS["ur5e"].joints] == [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]


def test_missing_inertia_names_the_links():
    scara = load_robot("scara")
    with pytest.raises(VelkinError, match=r"'link1' \(joint 'joint1'\).*'link4' \(joint 'joint4'\)"):
        gravity_torques(scara, [0.1, 0.2, 0.05, 0.3])
    with pytest.raises(VelkinError, match="inertial"):
        rnea_craig(scara, [0.0] * 4, [0.0] * 4, [0.0] * 4)
    doc = dict(BUILTINS["planar2r"], joints=[dict(BUILTINS["planar2r"]["joints"][0]), {k: v for k, v in BUILTINS["planar2r"]["joints"][1].items() if k not in ("mass", "com", "inertia")}])
    with pytest.raises(VelkinError, match=r"'link2' \(joint 'joint2'\)") as info:
        DynamicsWorkspace(robot_from_dh(doc))
    assert "link1" not in str(info.value)


@pytest.mark.parametrize(
    "call, field",
    [
        (lambda r, ws: rnea(r, [0.1, 0.2], [0.0, float("nan")], [0.0, 0.0], workspace=ws), "qd"),
        (lambda r, ws: rnea(r, [0.1, 0.2], [0.0, 0.0], [0.0], workspace=ws), "qdd"),
        (lambda r, ws: rnea(r, [0.1, 0.2], np.zeros((3, 2)), [0.0, 0.0], workspace=ws), "qd"),
        (lambda r, ws: rnea(r, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], gravity=[0, float("inf"), 0], workspace=ws), "gravity"),
        (lambda r, ws: rnea(r, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], wrench=[1, 2], workspace=ws), "wrench"),
        (lambda r, ws: rnea(r, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], wrench=[0] * 6, frame="space", workspace=ws), "frame"),
        (lambda r, ws: gravity_torques(r, [0.1, float("nan")], workspace=ws), "q"),
        (lambda r, ws: mass_matrix(r, [0.1, 0.2], workspace=DynamicsWorkspace(ROBOTS["ur5e"])), "workspace"),
    ],
)
def test_bad_input_raises_velkin_error_naming_the_field(call, field):
    with pytest.raises(VelkinError, match=field):
        call(ROBOTS["planar2r"], WS["planar2r"])
