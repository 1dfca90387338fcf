"""Rigid-body dynamics of the serial chain in compiled code: RNEA, g(q), CRBA, C(q, q_dot), J_dot and J^T F.

Every function is a numba ``kernel`` (velkin_core.jit) over the packed chain (``Robot.chain``), the
packed link inertias (``INERTIA_DTYPE``, built once by ``dynamics.DynamicsWorkspace``) and buffers
the caller owns; the batched forms loop over configurations in compiled code and allocate their
scratch once per batch. Link poses come from ``chain.link_poses_into`` and the joint screws from
``chain.jacobian_columns_into`` (one implementation of each formula).

Spatial vectors are in base coordinates about the base origin (Featherstone 2008, ch. 2, in
velkin's row order): motions [v; w] (v: the velocity of the body point at the base origin), forces
[f; n] (n: the moment about the base origin). The screw of joint i is column i of the space Jacobian,
S_i. Per-link vectors are rows of ``work`` (4, n + 1, 6); spatial 6x6 matrices live in ``mats``
(4, 6, 6). 3-vectors inside the arithmetic are tuples (no allocation).
"""

import numpy as np

from .chain import (
    SPACE,
    TOOL,
    compose_into,
    cross,
    jacobian_columns_into,
    jacobian_into,
    link_poses_into,
    matrix_times,
    reference_pose_into,
    rotate,
    rotate_back,
    valid_q,
)
from .jit import kernel

#: Inertial parameters of one link: mass (kg), centre of mass c (m) and inertia I_c about it (kg m^2), link frame.
INERTIA_DTYPE = np.dtype([("mass", "f8"), ("com", "f8", 3), ("inertia", "f8", (3, 3))], align=True)

#: The boundary conditions of the recursions (one record, float64 only): the base's gravity (m/s^2, base frame),
#: the tool's fixed transform T_n,tool (3, 4) and the tip wrench [f; n] the tool exerts at its origin (N, N m),
#: given in base axes (``wrench_base``) and/or in tool axes (``wrench_tool``); the two add.
BOUNDARY_DTYPE = np.dtype([("gravity", "f8", 3), ("tool", "f8", (3, 4)), ("wrench_base", "f8", 6), ("wrench_tool", "f8", 6)], align=True)

#: ``work`` rows: joint screws S_i, link twists V_i, spatial accelerations A_i (or S_dot_i), net forces F_i.
SCREW, TWIST, ACCEL, FORCE = 0, 1, 2, 3


@kernel(inline=True)
def dot6(a, b):
    """a . b of two 6-vectors (a motion and a force: the power; tau_i = S_i . F_i)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@kernel(inline=True)
def screws_into(chain, poses, count, S):
    """S (n, 6): joint screws S_i = column i of the space Jacobian (chain.jacobian_columns_into), zero for i >= count."""
    jacobian_columns_into(chain, poses, count, poses[0], SPACE, S.T)


@kernel(inline=True)
def row(X, i):
    """Row i of a (k, 6) array as a 6-tuple."""
    return (X[i, 0], X[i, 1], X[i, 2], X[i, 3], X[i, 4], X[i, 5])


@kernel(inline=True)
def add_scaled(X, Y, y):
    """X + y Y for 6-vectors (tuples or arrays), as a tuple."""
    return (X[0] + y * Y[0], X[1] + y * Y[1], X[2] + y * Y[2], X[3] + y * Y[3], X[4] + y * Y[4], X[5] + y * Y[5])


@kernel(inline=True)
def motion_cross(V, M):
    """V x M for motions V = [v; w], M = [v_M; w_M]: [w x v_M + v x w_M; w x w_M], a 6-tuple
    (crm(V) M, Featherstone 2008 eq. 2.31; Lynch & Park's ad_V M, sec. 8.2)."""
    w = (V[3], V[4], V[5])
    a, b, c = cross(w, (M[0], M[1], M[2])), cross((V[0], V[1], V[2]), (M[3], M[4], M[5])), cross(w, (M[3], M[4], M[5]))
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], c[0], c[1], c[2])


@kernel(inline=True)
def force_cross(V, h):
    """V x* h for a motion V = [v; w] and a force h = [f; n]: [w x f; w x n + v x f], a 6-tuple (crf(V) h, Featherstone 2008 eq. 2.32)."""
    w, f = (V[3], V[4], V[5]), (h[0], h[1], h[2])
    a, b, c = cross(w, f), cross(w, (h[3], h[4], h[5])), cross((V[0], V[1], V[2]), f)
    return (a[0], a[1], a[2], b[0] + c[0], b[1] + c[1], b[2] + c[2])


@kernel(inline=True)
def com_in_base(body, P):
    """The centre of mass c = R c_i + o of a link at pose P = T_0i = [R | o], base frame."""
    Rc = rotate(P, body.com)
    return (Rc[0] + P[0, 3], Rc[1] + P[1, 3], Rc[2] + P[2, 3])


@kernel(inline=True)
def body_in_base(body, P):
    """(m, c, I) of a link at pose P = T_0i = [R | o]: mass, centre of mass (``com_in_base``) and the inertia about
    it in base axes, I = R I_i R^T (Featherstone 2008 sec. 2.13), as the tuple (xx, xy, xz, yy, yz, zz).

    Column s of R I_i R^T is R I_i r_s, r_s = row s of R.
    """
    x = rotate(P, matrix_times(body.inertia, (P[0, 0], P[0, 1], P[0, 2])))
    y = rotate(P, matrix_times(body.inertia, (P[1, 0], P[1, 1], P[1, 2])))
    z = rotate(P, matrix_times(body.inertia, (P[2, 0], P[2, 1], P[2, 2])))
    return body.mass, com_in_base(body, P), (x[0], x[1], x[2], y[1], y[2], z[2])


@kernel(inline=True)
def inertia_times(m, c, I, V):
    """Phi V: the momentum [p; L] (6-tuple, base origin, base axes) of a body (m, c, I of ``body_in_base``) moving with V = [v; w].

    p = m (v + w x c) (the velocity of the centre of mass), L = I w + c x p (Featherstone 2008 eq. 2.63).
    """
    w = (V[3], V[4], V[5])
    wc = cross(w, c)
    p = (m * (V[0] + wc[0]), m * (V[1] + wc[1]), m * (V[2] + wc[2]))
    cp = cross(c, p)
    return (
        p[0], p[1], p[2],
        I[0] * w[0] + I[1] * w[1] + I[2] * w[2] + cp[0],
        I[1] * w[0] + I[3] * w[1] + I[4] * w[2] + cp[1],
        I[2] * w[0] + I[4] * w[1] + I[5] * w[2] + cp[2],
    )


@kernel(inline=True)
def add_spatial_inertia(body, P, X):
    """X (6, 6) += Phi, the spatial inertia of a link in base coordinates about the base origin (Featherstone 2008
    eq. 2.63, rows [f; n]): [[m 1, -[h]], [[h], I + m (|c|^2 1 - c c^T)]] with h = m c (``body_in_base``: m, c, I).

    Only Phi's structural non-zeros are added (adding +0.0 leaves a sum as it is), each entry as one value.
    """
    m, c, I = body_in_base(body, P)
    h = (m * c[0], m * c[1], m * c[2])
    cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2]
    for r in range(3):
        X[r, r] += m
    X[0, 4] += h[2]  # -[h] above, [h] = -(-[h]) below
    X[0, 5] += -h[1]
    X[1, 3] += -h[2]
    X[1, 5] += h[0]
    X[2, 3] += h[1]
    X[2, 4] += -h[0]
    X[3, 1] += -h[2]
    X[3, 2] += h[1]
    X[4, 0] += h[2]
    X[4, 2] += -h[0]
    X[5, 0] += -h[1]
    X[5, 1] += h[0]
    upper = ((0, 0, 0), (0, 1, 1), (0, 2, 2), (1, 1, 3), (1, 2, 4), (2, 2, 5))
    for r, k, e in upper:
        value = I[e] - m * c[r] * c[k]
        if r == k:
            X[3 + r, 3 + r] += m * cc + value
        else:
            X[3 + r, 3 + k] += value
            X[3 + k, 3 + r] += value


@kernel(inline=True)
def spatial_inertia_into(body, P, Phi):
    """Phi (6, 6) of a link (``add_spatial_inertia``), in base coordinates about the base origin."""
    Phi[:, :] = 0.0
    add_spatial_inertia(body, P, Phi)


@kernel(inline=True)
def nonzero(x):
    """True if any entry of x is not 0."""
    for v in x:
        if v != 0.0:
            return True
    return False


@kernel(inline=True)
def tip_force(T, base, tool):
    """The tip wrench at the tool origin, ``base`` [f_b; n_b] in base axes plus ``tool`` [f_t; n_t] in tool axes, as a
    force about the base origin, base axes: f = f_b + R f_t, n = n_b + R n_t + p x f with T_0,tool = [R | p]
    (moving a wrench, Lynch & Park sec. 3.4)."""
    ft, nt = rotate(T, (tool[0], tool[1], tool[2])), rotate(T, (tool[3], tool[4], tool[5]))
    f = (base[0] + ft[0], base[1] + ft[1], base[2] + ft[2])
    pf = cross((T[0, 3], T[1, 3], T[2, 3]), f)
    return (f[0], f[1], f[2], base[3] + nt[0] + pf[0], base[4] + nt[1] + pf[1], base[5] + nt[2] + pf[2])


@kernel
def rnea_into(chain, bodies, q, qd, qdd, boundary, poses, work, tau):
    """Inverse dynamics tau (n,) by recursive Newton-Euler (Luh, Walker & Paul 1980; Featherstone 2008 sec. 5.3, Table 5.1).

    Outward: V_i = V_i-1 + S_i qd_i, A_i = A_i-1 + S_i qdd_i + V_i x S_i qd_i, A_0 = [-gravity; 0]
    (gravity as an upward acceleration of the base, Craig sec. 6.5). Per link: f_i = Phi_i A_i +
    V_i x* Phi_i V_i (Newton-Euler equations, Craig eqs. 6.49-6.50). Inward: F_i = f_i + F_i+1 with
    F_n+1 the tip wrench (``tip_force``; Craig's f_n+1, n_n+1), tau_i = S_i . F_i.
    boundary: (1,) of ``BOUNDARY_DTYPE``; poses (n + 1, 3, 4), work (4, n + 1, 6): scratch. False unless q, qd, qdd are valid.
    """
    if not (valid_q(chain, q) and valid_q(chain, qd) and valid_q(chain, qdd)):
        return False
    rnea_body(chain, bodies, q, qd, qdd, boundary, poses, work, tau)
    return True


@kernel(inline=True)
def rnea_body(chain, bodies, q, qd, qdd, boundary, poses, work, tau):
    """``rnea_into`` of valid q, qd, qdd (inlined into it and into the batch loop)."""
    n = chain.shape[0]
    ends = boundary[0]
    gravity = ends.gravity
    link_poses_into(chain, q, n, poses)
    S, f = work[SCREW], work[FORCE]
    screws_into(chain, poses, n, S)
    V = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # the base: at rest, accelerating against gravity
    A = (-gravity[0], -gravity[1], -gravity[2], 0.0, 0.0, 0.0)
    for i in range(n):
        s = row(S, i)
        V = add_scaled(V, s, qd[i])
        A = add_scaled(add_scaled(A, s, qdd[i]), motion_cross(V, s), qd[i])
        m, c, I = body_in_base(bodies[i], poses[i])
        fi = add_scaled(force_cross(V, inertia_times(m, c, I, V)), inertia_times(m, c, I, A), 1.0)
        for r in range(6):
            f[i, r] = fi[r]
    F = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    if nonzero(ends.wrench_base) or nonzero(ends.wrench_tool):
        compose_into(poses[n - 1], ends.tool, poses[n])
        F = tip_force(poses[n], ends.wrench_base, ends.wrench_tool)
    for i in range(n - 1, -1, -1):
        F = add_scaled(F, row(f, i), 1.0)
        tau[i] = dot6(row(S, i), F)


@kernel(inline=True)
def velocities_into(S, qd, V, Sd):
    """Link twists V_i = sum_{j<=i} S_j qd_j and screw rates S_dot_i = V_i x S_i (= V_i-1 x S_i, S_i x S_i = 0), rows of (n, 6)."""
    twist = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(qd.shape[0]):
        s = row(S, i)
        twist = add_scaled(twist, s, qd[i])
        rate = motion_cross(twist, s)
        for r in range(6):
            V[i, r] = twist[r]
            Sd[i, r] = rate[r]


@kernel
def gravity_into(chain, bodies, q, boundary, poses, tau):
    """g(q) (n,): RNEA at rest (Featherstone 2008 sec. 5.3 with V = 0, A = [-gravity; 0]), in one inward pass.

    Link j's weight held up is the force w_j = -m_j gravity at its centre of mass c_j (base frame);
    links i..n together need F_i = sum_{j>=i} w_j and the moment N_i = sum_{j>=i} c_j x w_j about the
    base origin. tau_i = S_i . [F_i; N_i]: with S_i = [o_i x z_i; z_i] (revolute, z_i the axis and o_i
    a point on it, base frame) that is z_i . (N_i - o_i x F_i), the moment about the joint axis
    (Craig eq. 6.52); prismatic, S_i = [z_i; 0]: z_i . F_i. False unless q is valid.
    """
    if not valid_q(chain, q):
        return False
    gravity_body(chain, bodies, q, boundary, poses, tau)
    return True


@kernel(inline=True)
def gravity_body(chain, bodies, q, boundary, poses, tau):
    """``gravity_into`` of a valid q (inlined into it and into the batch loop)."""
    n = chain.shape[0]
    gravity = boundary[0].gravity
    link_poses_into(chain, q, n, poses)
    F, N = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for i in range(n - 1, -1, -1):
        joint, P = chain[i], poses[i]
        m, c = bodies[i].mass, com_in_base(bodies[i], P)
        weight = (-m * gravity[0], -m * gravity[1], -m * gravity[2])
        moment = cross(c, weight)
        F = (F[0] + weight[0], F[1] + weight[1], F[2] + weight[2])
        N = (N[0] + moment[0], N[1] + moment[1], N[2] + moment[2])
        z = rotate(P, joint.axis)
        if joint.revolute:
            o = rotate(P, joint.point)
            oF = cross((o[0] + P[0, 3], o[1] + P[1, 3], o[2] + P[2, 3]), F)
            tau[i] = z[0] * (N[0] - oF[0]) + z[1] * (N[1] - oF[1]) + z[2] * (N[2] - oF[2])
        else:
            tau[i] = z[0] * F[0] + z[1] * F[1] + z[2] * F[2]


@kernel
def mass_matrix_into(chain, bodies, q, poses, work, mats, M):
    """M(q) (n, n) by the composite-rigid-body algorithm (Walker & Orin 1982; Featherstone 2008 sec. 6.2, Table 6.2).

    Inward: Phi^c_i = Phi^c_i+1 + Phi_i (links i..n as one rigid body), F = Phi^c_i S_i,
    M_ii = S_i . F and M_ij = M_ji = S_j . F for j < i. mats (4, 6, 6): scratch. False unless q is valid.
    """
    if not valid_q(chain, q):
        return False
    mass_matrix_body(chain, bodies, q, poses, work, mats, M)
    return True


@kernel(inline=True)
def mass_matrix_body(chain, bodies, q, poses, work, mats, M):
    """``mass_matrix_into`` of a valid q (inlined into it and into the batch loop)."""
    n = chain.shape[0]
    link_poses_into(chain, q, n, poses)
    S, F = work[SCREW], work[FORCE]
    screws_into(chain, poses, n, S)
    composite = mats[1]
    composite[:, :] = 0.0
    for i in range(n - 1, -1, -1):
        add_spatial_inertia(bodies[i], poses[i], composite)
        for r in range(6):
            F[i, r] = dot6(composite[r], S[i])
        for j in range(i + 1):
            M[i, j] = M[j, i] = dot6(S[j], F[i])


@kernel
def coriolis_matrix_into(chain, bodies, q, qd, poses, work, mats, C):
    """C(q, q_dot) (n, n) with C q_dot the Coriolis and centrifugal torques and M_dot - 2C skew-symmetric.

    C_ij = S_i . (Phi^c_k S_dot_j + B^c_k S_j), k = max(i, j), with S_dot_j = V_j x S_j, Phi^c_k =
    sum_{m>=k} Phi_m and B^c_k = sum_{m>=k} crf(V_m) Phi_m (Echeandia & Wensing 2021; the module
    docstring of ``dynamics.coriolis_matrix``). Inward over k: row k left of the diagonal is
    (Phi^c_k S_k) . S_dot_j + (B^c_k^T S_k) . S_j, column k down to the diagonal S_i . u_k with
    u_k = Phi^c_k S_dot_k + B^c_k S_k. False unless q and qd are valid.
    """
    if not (valid_q(chain, q) and valid_q(chain, qd)):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, n, poses)
    S, V, Sd = work[SCREW], work[TWIST], work[ACCEL]
    screws_into(chain, poses, n, S)
    velocities_into(S, qd, V, Sd)
    Phi, composite, Bc, vectors = mats[0], mats[1], mats[2], mats[3]
    composite[:, :] = 0.0
    Bc[:, :] = 0.0
    a, b, u = vectors[0], vectors[1], vectors[2]
    for k in range(n - 1, -1, -1):
        spatial_inertia_into(bodies[k], poses[k], Phi)
        for c in range(6):
            crf_column = force_cross(row(V, k), Phi[:, c])
            for r in range(6):
                Bc[r, c] += crf_column[r]
                composite[r, c] += Phi[r, c]
        for r in range(6):
            a[r] = dot6(composite[r], S[k])
            b[r] = dot6(Bc[:, r], S[k])
            u[r] = dot6(composite[r], Sd[k]) + dot6(Bc[r], S[k])
        for i in range(k + 1):
            C[i, k] = dot6(S[i], u)
        for j in range(k):
            C[k, j] = dot6(a, Sd[j]) + dot6(b, S[j])
    return True


@kernel
def jacobian_dot_into(chain, q, qd, link, target, frame, poses, work, dJ):
    """J_dot (6, n) of the Jacobian of ``chain.jacobian_into`` (same link, target, frame) at (q, q_dot).

    Space (Lynch & Park ch. 5, the Lie-bracket derivative of J_s): J_dot_si = ad_{V_i-1} J_si with
    V_i-1 = sum_{j<i} J_sj qd_j. Base (reference point p, base axes): J_i = [v_si + w_i x p; w_i],
    so J_dot_i = [v_dot_si + w_dot_i x p + w_i x p_dot; w_dot_i] (Spong sec. 4.7). Tool: with
    R_dot = [w] R, J_dot_t = blockdiag(R^T, R^T)(J_dot - w x J) (both halves). False unless q, qd are valid.
    """
    if not (valid_q(chain, q) and valid_q(chain, qd)):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, link, poses)
    reference_pose_into(poses, link, target, poses[n])
    S, V, Sd, J = work[SCREW], work[TWIST], work[ACCEL], work[FORCE]
    screws_into(chain, poses, link, S)
    velocities_into(S, qd, V, Sd)
    if frame == SPACE:
        for i in range(n):
            for r in range(6):
                dJ[r, i] = Sd[i, r]
        return True
    T = poses[n]
    p = (T[0, 3], T[1, 3], T[2, 3])
    twist = V[n]  # [p_dot; w] of the reference point (row n of the twists is free)
    twist[:] = 0.0
    for i in range(n):
        wp = cross((S[i, 3], S[i, 4], S[i, 5]), p)
        for r in range(3):
            J[i, r] = S[i, r] + wp[r]
            J[i, 3 + r] = S[i, 3 + r]
        for r in range(6):
            twist[r] += J[i, r] * qd[i]
    for i in range(n):
        a = cross((Sd[i, 3], Sd[i, 4], Sd[i, 5]), p)
        b = cross((S[i, 3], S[i, 4], S[i, 5]), twist)
        for r in range(3):
            dJ[r, i] = Sd[i, r] + a[r] + b[r]
            dJ[3 + r, i] = Sd[i, 3 + r]
        if frame == TOOL:
            w = (twist[3], twist[4], twist[5])
            wv, ww = cross(w, (J[i, 0], J[i, 1], J[i, 2])), cross(w, (J[i, 3], J[i, 4], J[i, 5]))
            v_t = rotate_back(T, (dJ[0, i] - wv[0], dJ[1, i] - wv[1], dJ[2, i] - wv[2]))
            w_t = rotate_back(T, (dJ[3, i] - ww[0], dJ[4, i] - ww[1], dJ[5, i] - ww[2]))
            for r in range(3):
                dJ[r, i] = v_t[r]
                dJ[3 + r, i] = w_t[r]
    return True


@kernel
def joint_torques_into(chain, q, link, frame, wrench, frames, J, tau):
    """tau = J^T F (n,): the joint torques balancing the wrench F in ``frame`` (Craig sec. 5.10; virtual work).

    frames (n + 2, 3, 4): the scratch of ``chain.jacobian_into``, target in its last slot. False unless q is valid.
    """
    if not jacobian_into(chain, q, link, frame, frames, J):
        return False
    for i in range(chain.shape[0]):
        tau[i] = J[0, i] * wrench[0] + J[1, i] * wrench[1] + J[2, i] * wrench[2] + J[3, i] * wrench[3] + J[4, i] * wrench[4] + J[5, i] * wrench[5]
    return True


# Batches (N, n): scratch allocated once per batch, the single-configuration kernels (their inlined bodies, where
# they have one) in a compiled loop.


@kernel
def scratch(n):
    """Buffers for one configuration at a time: poses (n + 1, 3, 4), work (4, n + 1, 6), mats (4, 6, 6)."""
    return np.empty((n + 1, 3, 4)), np.empty((4, n + 1, 6)), np.empty((4, 6, 6))


@kernel
def rnea_batch(chain, bodies, Q, Qd, Qdd, boundary, tau):
    """tau (N, n) of ``rnea_into`` for each row of Q, Qd, Qdd (checked by the caller)."""
    poses, work, _ = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        rnea_body(chain, bodies, Q[k], Qd[k], Qdd[k], boundary, poses, work, tau[k])


@kernel
def gravity_batch(chain, bodies, Q, boundary, tau):
    """g (N, n) of ``gravity_into`` for each row of Q (checked by the caller)."""
    poses, _, _ = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        gravity_body(chain, bodies, Q[k], boundary, poses, tau[k])


@kernel
def mass_matrix_batch(chain, bodies, Q, M):
    """M (N, n, n) of ``mass_matrix_into`` for each row of Q (checked by the caller)."""
    poses, work, mats = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        mass_matrix_body(chain, bodies, Q[k], poses, work, mats, M[k])


@kernel
def coriolis_matrix_batch(chain, bodies, Q, Qd, C):
    """C (N, n, n) of ``coriolis_matrix_into`` for each row of Q, Qd."""
    poses, work, mats = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        coriolis_matrix_into(chain, bodies, Q[k], Qd[k], poses, work, mats, C[k])


@kernel
def jacobian_dot_batch(chain, Q, Qd, link, target, frame, dJ):
    """J_dot (N, 6, n) of ``jacobian_dot_into`` for each row of Q, Qd."""
    poses, work, _ = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        jacobian_dot_into(chain, Q[k], Qd[k], link, target, frame, poses, work, dJ[k])


@kernel
def joint_torques_batch(chain, Q, link, target, frame, wrench, tau):
    """tau (N, n) of ``joint_torques_into`` for each row of Q."""
    n = chain.shape[0]
    frames, J = np.empty((n + 2, 3, 4)), np.empty((6, n))
    frames[n + 1] = target[:3]
    for k in range(Q.shape[0]):
        joint_torques_into(chain, Q[k], link, frame, wrench, frames, J, tau[k])

