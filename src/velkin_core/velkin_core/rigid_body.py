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

from .chain import SPACE, TOOL, compose_into, jacobian_columns_into, jacobian_into, link_poses_into, reference_pose_into, valid_q
from .jit import kernel

#: Inertial parameters of one link: mass (kg), centre of mass c (m) and inertia I_c about it (kg m^2), link frame.
INERTIA_DTYPE = np.dtype([("mass", "f8"), ("com", "f8", 3), ("inertia", "f8", (3, 3))], align=True)

#: ``work`` rows: joint screws S_i, link twists V_i, spatial accelerations A_i (or S_dot_i), net forces F_i.
SCREW, TWIST, ACCEL, FORCE = 0, 1, 2, 3


@kernel
def cross(a, b):
    """a x b of two 3-vectors (arrays or tuples), as a tuple."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def rotate(P, x):
    """R x for the rotation R of a (3, 4) pose P = [R | p]."""
    return (
        P[0, 0] * x[0] + P[0, 1] * x[1] + P[0, 2] * x[2],
        P[1, 0] * x[0] + P[1, 1] * x[1] + P[1, 2] * x[2],
        P[2, 0] * x[0] + P[2, 1] * x[1] + P[2, 2] * x[2],
    )


@kernel
def rotate_back(P, x):
    """R^T x for the rotation R of a (3, 4) pose P = [R | p]."""
    return (
        P[0, 0] * x[0] + P[1, 0] * x[1] + P[2, 0] * x[2],
        P[0, 1] * x[0] + P[1, 1] * x[1] + P[2, 1] * x[2],
        P[0, 2] * x[0] + P[1, 2] * x[1] + P[2, 2] * x[2],
    )


@kernel
def dot6(a, b):
    """a . b of two 6-vectors (a motion and a force: the power; tau_i = S_i . F_i)."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@kernel
def screws_into(chain, poses, count, S):
    """S (n, 6): joint screws S_i = column i of the space Jacobian (chain.jacobian_columns_into), zero for i >= count."""
    jacobian_columns_into(chain, poses, count, poses[0], SPACE, S.T)


@kernel
def motion_cross_into(V, M, scale, out):
    """out += scale (V x M) for motions V = [v; w], M = [v_M; w_M]: [w x v_M + v x w_M; w x w_M]
    (crm(V) M, Featherstone 2008 eq. 2.31; Lynch & Park's ad_V M, sec. 8.2)."""
    w = (V[3], V[4], V[5])
    a, b, c = cross(w, (M[0], M[1], M[2])), cross((V[0], V[1], V[2]), (M[3], M[4], M[5])), cross(w, (M[3], M[4], M[5]))
    for r in range(3):
        out[r] += scale * (a[r] + b[r])
        out[3 + r] += scale * c[r]


@kernel
def force_cross_into(V, h, out):
    """out = V x* h for a motion V = [v; w] and a force h = [f; n]: [w x f; w x n + v x f] (crf(V) h, Featherstone 2008 eq. 2.32)."""
    w, f = (V[3], V[4], V[5]), (h[0], h[1], h[2])
    a, b, c = cross(w, f), cross(w, (h[3], h[4], h[5])), cross((V[0], V[1], V[2]), f)
    for r in range(3):
        out[r] = a[r]
        out[3 + r] = b[r] + c[r]


@kernel
def inertia_times(body, P, V):
    """Phi V: momentum [p; L] (6-tuple, base origin, base axes) of a link with inertia ``body`` at pose P = T_0i moving with V.

    In link coordinates (Featherstone 2008 eqs. 2.62-2.63): w' = R^T w, v' = R^T (v + w x o) (the
    velocity at the link origin o), p' = m (v' + w' x c), L' = I_c w' + c x p'; back in the base:
    p = R p', L = R L' + o x p.
    """
    o = (P[0, 3], P[1, 3], P[2, 3])
    wo = cross((V[3], V[4], V[5]), o)
    w = rotate_back(P, (V[3], V[4], V[5]))
    v = rotate_back(P, (V[0] + wo[0], V[1] + wo[1], V[2] + wo[2]))
    m, c, I = body.mass, body.com, body.inertia
    wc = cross(w, c)
    p = (m * (v[0] + wc[0]), m * (v[1] + wc[1]), m * (v[2] + wc[2]))
    cp = cross(c, p)
    L = (
        I[0, 0] * w[0] + I[0, 1] * w[1] + I[0, 2] * w[2] + cp[0],
        I[1, 0] * w[0] + I[1, 1] * w[1] + I[1, 2] * w[2] + cp[1],
        I[2, 0] * w[0] + I[2, 1] * w[1] + I[2, 2] * w[2] + cp[2],
    )
    pb, Lb = rotate(P, p), rotate(P, L)
    op = cross(o, pb)
    return (pb[0], pb[1], pb[2], Lb[0] + op[0], Lb[1] + op[1], Lb[2] + op[2])


@kernel
def spatial_inertia_into(body, P, Phi):
    """Phi (6, 6) of a link in base coordinates: column k = Phi e_k (``inertia_times``), Featherstone 2008 eq. 2.63."""
    for k in range(6):
        unit = (1.0 if k == 0 else 0.0, 1.0 if k == 1 else 0.0, 1.0 if k == 2 else 0.0,
                1.0 if k == 3 else 0.0, 1.0 if k == 4 else 0.0, 1.0 if k == 5 else 0.0)
        column = inertia_times(body, P, unit)
        for r in range(6):
            Phi[r, k] = column[r]


@kernel
def tip_force_into(T, wrench, frame, out):
    """The tip wrench [f; n] at the tool origin (BASE: base axes, TOOL: tool axes) as a force about the base origin, base axes.

    f_0 = R f, n_0 = R n + p x f_0 (TOOL) or f_0 = f, n_0 = n + p x f (BASE), with T_0,tool = [R | p].
    """
    f, n = (wrench[0], wrench[1], wrench[2]), (wrench[3], wrench[4], wrench[5])
    if frame == TOOL:
        f, n = rotate(T, f), rotate(T, n)
    pf = cross((T[0, 3], T[1, 3], T[2, 3]), f)
    for r in range(3):
        out[r] = f[r]
        out[3 + r] = n[r] + pf[r]


@kernel
def rnea_into(chain, bodies, q, qd, qdd, gravity, wrench, frame, tool, poses, work, tau):
    """Inverse dynamics tau (n,) by recursive Newton-Euler (Luh, Walker & Paul 1980; Featherstone 2008 sec. 5.3, Table 5.1).

    Outward: V_i = V_i-1 + S_i qd_i, A_i = A_i-1 + S_i qdd_i + V_i x S_i qd_i, A_0 = [-gravity; 0]
    (gravity as an upward acceleration of the base, Craig sec. 6.5). Per link: f_i = Phi_i A_i +
    V_i x* Phi_i V_i (Newton-Euler equations, Craig eqs. 6.49-6.50). Inward: F_i = f_i + F_i+1 with
    F_n+1 the tip wrench (``tip_force_into``; Craig's f_n+1, n_n+1), tau_i = S_i . F_i.
    tool: T_n,tool (3, 4); poses (n + 1, 3, 4), work (4, n + 1, 6): scratch. False unless q, qd, qdd are valid.
    """
    if not (valid_q(chain, q) and valid_q(chain, qd) and valid_q(chain, qdd)):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, n, poses)
    compose_into(poses[n - 1], tool, poses[n])
    S, V, A, F = work[SCREW], work[TWIST], work[ACCEL], work[FORCE]
    screws_into(chain, poses, n, S)
    for r in range(6):  # the base: at rest, accelerating against gravity
        V[n, r] = 0.0
        A[n, r] = -gravity[r] if r < 3 else 0.0
    for i in range(n):
        previous = i - 1 if i > 0 else n  # row n stands for the base here
        for r in range(6):
            V[i, r] = V[previous, r] + S[i, r] * qd[i]
            A[i, r] = A[previous, r] + S[i, r] * qdd[i]
        motion_cross_into(V[i], S[i], qd[i], A[i])
        force_cross_into(V[i], inertia_times(bodies[i], poses[i], V[i]), F[i])
        h = inertia_times(bodies[i], poses[i], A[i])
        for r in range(6):
            F[i, r] += h[r]
    tip_force_into(poses[n], wrench, frame, F[n])
    for i in range(n - 1, -1, -1):
        for r in range(6):
            F[i, r] += F[i + 1, r]
        tau[i] = dot6(S[i], F[i])
    return True


@kernel
def gravity_into(chain, bodies, q, gravity, poses, work, tau):
    """g(q) (n,): RNEA at rest (Featherstone 2008 sec. 5.3 with V = 0, A = [-gravity; 0]).

    The force of link j is its weight held up, f_j = [-m_j gravity; c_j x (-m_j gravity)] (c_j its
    centre of mass in the base frame); F_i = sum_{j>=i} f_j, tau_i = S_i . F_i. False unless q is valid.
    """
    if not valid_q(chain, q):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, n, poses)
    S, F = work[SCREW], work[FORCE]
    screws_into(chain, poses, n, S)
    for r in range(6):
        F[n, r] = 0.0
    for i in range(n - 1, -1, -1):
        body, P = bodies[i], poses[i]
        m = body.mass
        Rc = rotate(P, body.com)
        c = (Rc[0] + P[0, 3], Rc[1] + P[1, 3], Rc[2] + P[2, 3])
        weight = (-m * gravity[0], -m * gravity[1], -m * gravity[2])
        moment = cross(c, weight)
        for r in range(3):
            F[i, r] = F[i + 1, r] + weight[r]
            F[i, 3 + r] = F[i + 1, 3 + r] + moment[r]
        tau[i] = dot6(S[i], F[i])
    return True


@kernel
def mass_matrix_into(chain, bodies, q, poses, work, mats, M):
    """M(q) (n, n) by the composite-rigid-body algorithm (Walker & Orin 1982; Featherstone 2008 sec. 6.2, Table 6.2).

    Inward: Phi^c_i = Phi^c_i+1 + Phi_i (links i..n as one rigid body), F = Phi^c_i S_i,
    M_ii = S_i . F and M_ij = M_ji = S_j . F for j < i. mats (4, 6, 6): scratch. False unless q is valid.
    """
    if not valid_q(chain, q):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, n, poses)
    S, F = work[SCREW], work[FORCE]
    screws_into(chain, poses, n, S)
    Phi, composite = mats[0], mats[1]
    composite[:, :] = 0.0
    for i in range(n - 1, -1, -1):
        spatial_inertia_into(bodies[i], poses[i], Phi)
        for r in range(6):
            for c in range(6):
                composite[r, c] += Phi[r, c]
        for r in range(6):
            F[i, r] = dot6(composite[r], S[i])
        for j in range(i + 1):
            M[i, j] = M[j, i] = dot6(S[j], F[i])
    return True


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
    for i in range(n):
        for r in range(6):
            V[i, r] = (V[i - 1, r] if i > 0 else 0.0) + S[i, r] * qd[i]
            Sd[i, r] = 0.0
        motion_cross_into(V[i], S[i], 1.0, Sd[i])
    Phi, composite, Bc, vectors = mats[0], mats[1], mats[2], mats[3]
    composite[:, :] = 0.0
    Bc[:, :] = 0.0
    a, b, u = vectors[0], vectors[1], vectors[2]
    for k in range(n - 1, -1, -1):
        spatial_inertia_into(bodies[k], poses[k], Phi)
        for c in range(6):
            force_cross_into(V[k], Phi[:, c], a)  # a: scratch for crf(V_k) Phi_k e_c
            for r in range(6):
                Bc[r, c] += a[r]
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
    for i in range(n):  # S_dot_i = V_i-1 x S_i (V_i x S_i, the same: S_i x S_i = 0)
        for r in range(6):
            V[i, r] = (V[i - 1, r] if i > 0 else 0.0) + S[i, r] * qd[i]
            Sd[i, r] = 0.0
        motion_cross_into(V[i], S[i], 1.0, Sd[i])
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
def joint_torques_into(chain, q, link, target, frame, wrench, poses, J, tau):
    """tau = J^T F (n,): the joint torques balancing the wrench F in ``frame`` (Craig sec. 5.10; virtual work). False unless q is valid."""
    if not jacobian_into(chain, q, link, target, frame, poses, J):
        return False
    for i in range(chain.shape[0]):
        tau[i] = J[0, i] * wrench[0] + J[1, i] * wrench[1] + J[2, i] * wrench[2] + J[3, i] * wrench[3] + J[4, i] * wrench[4] + J[5, i] * wrench[5]
    return True


# Batches (N, n): scratch allocated once per batch, the single-configuration kernels in a compiled loop.


@kernel
def scratch(n):
    """Buffers for one configuration at a time: poses (n + 1, 3, 4), work (4, n + 1, 6), mats (4, 6, 6)."""
    return np.empty((n + 1, 3, 4)), np.empty((4, n + 1, 6)), np.empty((4, 6, 6))


@kernel
def rnea_batch(chain, bodies, Q, Qd, Qdd, gravity, wrench, frame, tool, tau):
    """tau (N, n) of ``rnea_into`` for each row of Q, Qd, Qdd (checked by the caller)."""
    poses, work, _ = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        rnea_into(chain, bodies, Q[k], Qd[k], Qdd[k], gravity, wrench, frame, tool, poses, work, tau[k])


@kernel
def gravity_batch(chain, bodies, Q, gravity, tau):
    """g (N, n) of ``gravity_into`` for each row of Q."""
    poses, work, _ = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        gravity_into(chain, bodies, Q[k], gravity, poses, work, tau[k])


@kernel
def mass_matrix_batch(chain, bodies, Q, M):
    """M (N, n, n) of ``mass_matrix_into`` for each row of Q."""
    poses, work, mats = scratch(chain.shape[0])
    for k in range(Q.shape[0]):
        mass_matrix_into(chain, bodies, Q[k], poses, work, mats, M[k])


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
    poses, J = np.empty((n + 1, 3, 4)), np.empty((6, n))
    for k in range(Q.shape[0]):
        joint_torques_into(chain, Q[k], link, target, frame, wrench, poses, J, tau[k])

