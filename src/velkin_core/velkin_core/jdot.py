"""Analytic time derivative of the geometric Jacobian, J_dot(q, q_dot), for one (n,) or a batch (N, n).

Space frame (the Lie-bracket derivative of Lynch & Park's space Jacobian, ch. 5 exercises): column i
of J_s depends on q_1..q_i-1 only, with dJ_si/dq_j = ad_{J_sj} J_si for j < i, hence
J_dot_si = ad_{V_i-1} J_si where V_i-1 = sum_{j<i} J_sj q_dot_j is the twist of link i-1 (base origin,
base axes). Its angular rows are Spong's z_dot_i = w_i-1 x z_i.

Base frame (reference point p, base axes): J_i = [v_si + w_i x p; w_i] (the space column shifted
from the base origin to p, Spong sec. 4.7), so J_dot_i = [v_dot_si + w_dot_i x p + w_i x p_dot; w_dot_i].
Tool frame: J_t = blockdiag(R^T, R^T) J and R_dot = [w] R give J_dot_t = blockdiag(R^T, R^T)(J_dot - w x J).

The arithmetic is compiled (``rigid_body.jacobian_dot_into``); this module checks the arguments.
"""

import numpy as np

from .errors import VelkinError
from .kinematics import frame_code, reference_target
from .rigid_body import jacobian_dot_batch, jacobian_dot_into, scratch


def jacobian_dot(robot, q, qd, frame="base", link=None, point=None):
    """J_dot (6, n) or (N, 6, n) in the frame of ``kinematics.jacobian`` (same frame, link and point arguments).

    q, qd: (n,) or (N, n) of the same shape. J_dot q_dot is the part of the reference point's
    acceleration [a; alpha] not due to q_ddot: [a; alpha] = J q_ddot + J_dot q_dot.
    Compiled: ``rigid_body.jacobian_dot_into`` (the formulas of the module docstring).
    """
    code = frame_code(frame)
    q, qd = robot.check_q(q), robot.check_q(qd, "qd")
    if qd.shape != q.shape:
        raise VelkinError(f"qd: shape {qd.shape} does not match q's shape {q.shape}")
    q, qd = np.ascontiguousarray(q), np.ascontiguousarray(qd)
    k, target = reference_target(robot, link, point)
    dJ = np.empty(q.shape[:-1] + (6, robot.n))
    if q.ndim == 1:
        poses, work, _ = scratch(robot.n)
        jacobian_dot_into(robot.chain, q, qd, k, target, code, poses, work, dJ)
    else:
        jacobian_dot_batch(robot.chain, q, qd, k, target, code, dJ)
    return dJ
