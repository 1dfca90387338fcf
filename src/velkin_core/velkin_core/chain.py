"""The serial chain in compiled code: link poses, reference frames and geometric Jacobian columns.

Every function here is a numba ``kernel`` (velkin_core.jit) over the packed chain of a Robot
(``Robot.chain``, one record per joint, see ``model.CHAIN_DTYPE``) and caller-owned buffers; none
allocates, and the batched forms loop over configurations inside compiled code. Rigid transforms
are stored as their top three rows (3, 4): [R | p].

Notation: link i is moved by joint i (1-based in the books, 0-based here); T_0i is its pose in the
base frame; the reference frame of a Jacobian is fixed to one link ``link`` (0 = the base) at the
transform ``target`` from that link's frame (a named frame's offset, with the reference point
folded into its translation). ``frame`` selects the Jacobian's frame: BASE, TOOL or SPACE
(kinematics.py's module docstring).
"""

import math

import numpy as np

from .jit import kernel

BASE, TOOL, SPACE = 0, 1, 2


@kernel(inline=True)
def cross(a, b):
    """a x b of two 3-vectors (arrays or tuples), as a tuple (Spong eq. 4.8)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel(inline=True)
def matrix_times(A, x):
    """A x for the 3x3 block A[:3, :3] of an array (an inertia, a rotation) and a 3-vector x, as a tuple."""
    return (
        A[0, 0] * x[0] + A[0, 1] * x[1] + A[0, 2] * x[2],
        A[1, 0] * x[0] + A[1, 1] * x[1] + A[1, 2] * x[2],
        A[2, 0] * x[0] + A[2, 1] * x[1] + A[2, 2] * x[2],
    )


@kernel(inline=True)
def rotate(P, x):
    """R x for the rotation R of a (3, 4) pose P = [R | p]."""
    return matrix_times(P, x)


@kernel(inline=True)
def rotate_back(P, x):
    """R^T x for the rotation R of a (3, 4) pose P = [R | p]."""
    return (
        P[0, 0] * x[0] + P[1, 0] * x[1] + P[2, 0] * x[2],
        P[0, 1] * x[0] + P[1, 1] * x[1] + P[2, 1] * x[2],
        P[0, 2] * x[0] + P[1, 2] * x[1] + P[2, 2] * x[2],
    )


@kernel(inline=True)
def joint_motion(joint, qi):
    """(a, b) with T_{i-1,i}(q_i) = AB + a AKB + b AK^2B (model docstring).

    Revolute: exp([w] q) = I + sin q [w] + (1 - cos q) [w]^2 (Rodrigues, Lynch & Park eq. 3.51);
    prismatic: exp([S] q) = I + q [S] (translation q along the axis).
    """
    if joint.revolute:
        return math.sin(qi), 1.0 - math.cos(qi)
    return qi, 0.0


@kernel(inline=True)
def link_poses_into(chain, q, count, poses):
    """T_0i (3, 4) of links 1..count into poses[0:count]: T_0i = T_0,i-1 T_i-1,i(q_i) (Spong eq. 3.13).

    Column c of the product needs only column c of the local transform L = AB + a C1 + b C2
    (``joint_motion``), so each column of L is formed in registers and multiplied at once.
    """
    for i in range(count):
        joint = chain[i]
        a, b = joint_motion(joint, q[i])
        AB, C1, C2, out = joint.AB, joint.C1, joint.C2, poses[i]
        if i == 0:
            for r in range(3):
                for c in range(4):
                    out[r, c] = AB[r, c] + a * C1[r, c] + b * C2[r, c]
            continue
        P = poses[i - 1]
        R00, R01, R02, R10, R11, R12, R20, R21, R22 = P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2], P[2, 0], P[2, 1], P[2, 2]
        for c in range(4):
            l0 = AB[0, c] + a * C1[0, c] + b * C2[0, c]
            l1 = AB[1, c] + a * C1[1, c] + b * C2[1, c]
            l2 = AB[2, c] + a * C1[2, c] + b * C2[2, c]
            x0, x1, x2 = R00 * l0 + R01 * l1 + R02 * l2, R10 * l0 + R11 * l1 + R12 * l2, R20 * l0 + R21 * l1 + R22 * l2
            if c == 3:
                x0, x1, x2 = x0 + P[0, 3], x1 + P[1, 3], x2 + P[2, 3]
            out[0, c], out[1, c], out[2, c] = x0, x1, x2


@kernel(inline=True)
def compose_into(A, B, out):
    """out = A B for rigid transforms as (3, 4) top rows: [R_A R_B | R_A p_B + p_A] (Spong eq. 2.65). out aliases neither."""
    for r in range(3):
        for c in range(4):
            x = A[r, 3] if c == 3 else 0.0
            for m in range(3):
                x += A[r, m] * B[m, c]
            out[r, c] = x


@kernel(inline=True)
def reference_pose_into(poses, link, target, out):
    """T_0,ref = T_0,link target (3, 4); the base (link 0) is the identity, so T_0,ref = target there."""
    if link == 0:
        for r in range(3):
            for c in range(4):
                out[r, c] = target[r, c]
    else:
        compose_into(poses[link - 1], target, out)


@kernel(inline=True)
def jacobian_columns_into(chain, poses, link, ref, frame, J):
    """Geometric Jacobian (6, n) about the origin of ref = T_0,ref (3, 4), from link poses T_0i.

    Column i (Spong eqs. 4.53, 4.58), with z_i = R_0i a_i the joint axis and o_i = T_0i p_i a point
    on it (a_i, p_i: ``Joint.axis``/``point`` in link frame i), in base axes:
    revolute [z_i x (p - o_i); z_i], prismatic [z_i; 0], where p is the reference point (BASE,
    TOOL) or the base origin (SPACE: Lynch & Park's J_s). TOOL rotates both halves into the reference
    frame's axes: [R^T v; R^T w] (Craig's ^N J). Joints outboard of ``link`` do not move it: zero columns.
    """
    n = chain.shape[0]
    px, py, pz = (0.0, 0.0, 0.0) if frame == SPACE else (ref[0, 3], ref[1, 3], ref[2, 3])
    for i in range(n):
        if i >= link:
            for r in range(6):
                J[r, i] = 0.0
            continue
        joint, P = chain[i], poses[i]
        z = rotate(P, joint.axis)
        if joint.revolute:
            o = rotate(P, joint.point)
            v = cross(z, (px - (o[0] + P[0, 3]), py - (o[1] + P[1, 3]), pz - (o[2] + P[2, 3])))
            w = z
        else:
            v, w = z, (0.0, 0.0, 0.0)
        if frame == TOOL:
            v, w = rotate_back(ref, v), rotate_back(ref, w)
        J[0, i], J[1, i], J[2, i] = v
        J[3, i], J[4, i], J[5, i] = w


@kernel(inline=True)
def all_finite(x):
    """True if every value of the 1-D array x is finite."""
    for v in x:
        if not math.isfinite(v):
            return False
    return True


@kernel(inline=True)
def valid_q(chain, q):
    """True if q holds one finite value per joint of the chain."""
    return q.shape[0] == chain.shape[0] and all_finite(q)


@kernel
def jacobian_into(chain, q, link, frame, frames, J):
    """One configuration's Jacobian into J (6, n), in the caller's scratch ``frames`` (n + 2, 3, 4).

    frames[0:n] receive the link poses and frames[n] the reference pose T_0,ref; frames[n + 1] holds
    the target (input). Returns False (and computes nothing) unless q is valid (``valid_q``).
    """
    if not valid_q(chain, q):
        return False
    n = chain.shape[0]
    link_poses_into(chain, q, link, frames)
    reference_pose_into(frames, link, frames[n + 1], frames[n])
    jacobian_columns_into(chain, frames, link, frames[n], frame, J)
    return True


@kernel
def reference_pose_kernel(chain, q, link, frames):
    """FK of one configuration: T_0,ref into frames[n] (``frames`` as in jacobian_into). False unless q is valid."""
    if not valid_q(chain, q):
        return False
    link_poses_into(chain, q, link, frames)
    n = chain.shape[0]
    reference_pose_into(frames, link, frames[n + 1], frames[n])
    return True


@kernel
def pose_kernel(chain, q, link, frames, T):
    """FK of one configuration as a 4x4: T_0,ref of ``reference_pose_kernel`` in T[:3], [0 0 0 1] in T[3]. False unless q is valid."""
    if not reference_pose_kernel(chain, q, link, frames):
        return False
    n = chain.shape[0]
    for r in range(3):
        for c in range(4):
            T[r, c] = frames[n, r, c]
    T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0
    return True


@kernel
def link_poses_kernel(chain, q, poses):
    """Poses of every link 1..n of one configuration into poses[0:n] (3, 4). False unless q is valid."""
    if not valid_q(chain, q):
        return False
    link_poses_into(chain, q, chain.shape[0], poses)
    return True


@kernel
def jacobian_batch(chain, Q, link, target, frame, J, T):
    """Batch (N, n) -> J (N, 6, n) and the reference poses T (N, 3, 4); one scratch chain for all configurations."""
    n = chain.shape[0]
    poses = np.empty((n, 3, 4))
    for k in range(Q.shape[0]):
        link_poses_into(chain, Q[k], link, poses)
        reference_pose_into(poses, link, target, T[k])
        jacobian_columns_into(chain, poses, link, T[k], frame, J[k])


@kernel
def reference_pose_batch(chain, Q, link, target, T):
    """Batch (N, n) -> T_0,ref (N, 3, 4)."""
    poses = np.empty((chain.shape[0], 3, 4))
    for k in range(Q.shape[0]):
        link_poses_into(chain, Q[k], link, poses)
        reference_pose_into(poses, link, target, T[k])


@kernel
def link_poses_batch(chain, Q, poses):
    """Batch (N, n) -> poses of links 1..n (N, n, 3, 4)."""
    for k in range(Q.shape[0]):
        link_poses_into(chain, Q[k], chain.shape[0], poses[k])
