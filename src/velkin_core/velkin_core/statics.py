"""Statics of a serial chain: joint torques from a tip wrench and back, wrench transforms, force ellipsoid.

Convention (README, "Statics"): a wrench is [f; n] (force; moment), and ``wrench`` always means the
wrench the end effector exerts on the environment. Unless a function says otherwise it acts at the
tool origin and is expressed in the axes ``frame`` names: ``base`` (base axes), ``tool`` (tool
axes) or ``space`` (moment about the base origin, base axes). The joint torques that hold it in
static equilibrium are tau = J^T F with the Jacobian of the same frame (Craig sec. 5.10, "Jacobians
in the force domain"; Spong sec. 4.10, seed 000; Lynch & Park sec. 5.2, seed 004): by virtual work
tau^T q_dot = F^T (J q_dot) for every q_dot.
"""

import numpy as np

from .checks import finite_vector
from .conventions import DAMPING_EPSILON, DAMPING_LAMBDA_MAX
from .errors import VelkinError
from .kinematics import FRAMES, fk, frame_code, frames_buffer, jacobian, reference_target
from .manipulability import force_ellipsoid, manipulability, rank_tolerance
from .rigid_body import joint_torques_batch, joint_torques_into
from .se3 import inv_transform, rotate_twist, se3_exp, wrench_transform


def check_wrench(F, field_name="wrench"):
    """A finite 6-vector [fx, fy, fz, nx, ny, nz]; anything else raises VelkinError naming the field."""
    return finite_vector(F, field_name, ("fx", "fy", "fz", "nx", "ny", "nz"))


def _check_frame(frame, allowed=FRAMES):
    if frame not in allowed:
        raise VelkinError(f"frame: {frame!r} is not one of {list(allowed)}")


def joint_torques(robot, q, wrench, frame="base"):
    """tau = J^T F, (n,) or (N, n) for q (n,) or (N, n): joint torques balancing the wrench F the end effector exerts,
    F in ``frame`` (compiled: ``rigid_body.joint_torques_into``, the tool Jacobian of ``chain.jacobian_into``)."""
    code = frame_code(frame)
    q = np.ascontiguousarray(robot.check_q(q))
    F = check_wrench(wrench)
    link, target = reference_target(robot)
    tau = np.empty(q.shape)
    if q.ndim == 1:
        joint_torques_into(robot.chain, q, link, code, F, frames_buffer(robot, target), np.empty((6, robot.n)), tau)
    else:
        joint_torques_batch(robot.chain, q, link, target, code, F, tau)
    return tau


def tip_wrench(robot, q, tau, frame="base", damping="auto", epsilon=DAMPING_EPSILON, lambda_max=DAMPING_LAMBDA_MAX):
    """F = J^-T tau (6,): the wrench at the tool origin (``frame`` axes) that joint torques tau (n,) balance.

    From one SVD J = U S V^T: F = U G V^T tau with G = s / (s^2 + lambda^2), the transpose of the
    resolver's damped inverse (``resolver.damped_gains``). Undamped it solves J^T F = tau exactly
    (square J), in the least-squares sense (n > 6) or with minimum norm (n < 6: the directions the
    arm cannot feel get 0). ``damping``: 'auto' (the resolver's adaptive rule, lambda > 0 only while
    s_min < epsilon, s_min the min(6, n)-th singular value), 'none', or a fixed lambda >= 0.
    Use tau - g(q) (``dynamics.gravity_torques``) for measured torques of an arm under gravity.
    The resolver is imported here, not with this module: joint_torques alone does not load it.
    """
    from .resolver import adaptive_damping, damped_gains

    _check_frame(frame)
    J = jacobian(robot, q, frame=frame)
    if J.ndim != 2:
        raise VelkinError(f"q: expected one configuration ({robot.n},), got shape {np.shape(q)}")
    tau = np.asarray(tau, dtype=float)
    if tau.shape != (robot.n,) or not np.all(np.isfinite(tau)):
        raise VelkinError(f"tau: expected {robot.n} finite values for joints {list(robot.joint_names)}, got {tau.tolist()!r}")
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    if isinstance(damping, str) and damping in ("auto", "none"):
        lambda2 = adaptive_damping(s[min(6, robot.n) - 1], epsilon, lambda_max) if damping == "auto" else 0.0
    elif isinstance(damping, (int, float)) and np.isfinite(damping) and damping >= 0:
        lambda2 = float(damping) ** 2
    else:
        raise VelkinError(f"damping: expected 'auto', 'none' or a finite number >= 0, got {damping!r}")
    return U @ (damped_gains(s, lambda2, rank_tolerance(s, J.shape)) * (Vt @ tau))


def force_manipulability(robot, q):
    """(force, moment, measure) at q: the force ellipsoid {f : |J_v^T f| = 1} and the moment ellipsoid of J_w
    (``manipulability.force_ellipsoid``: axes of J J^T, semi-axes 1 / s_i; tool origin, base axes; Lynch & Park
    sec. 5.4), and the measure 1 / w with w = sqrt(det(J J^T)) over the min(6, n) singular values of J
    (inf at a singularity): the larger, the larger the tip wrench per unit of joint torque.
    """
    J = jacobian(robot, q)
    if J.ndim != 2:
        raise VelkinError(f"q: expected one configuration ({robot.n},), got shape {np.shape(q)}")
    w = float(manipulability(np.linalg.svd(J, compute_uv=False), min(6, robot.n)))
    with np.errstate(divide="ignore"):
        return force_ellipsoid(J[:3]), force_ellipsoid(J[3:]), 1.0 / w if w > 0.0 else np.inf


def transform_wrench(robot, q, wrench, source, target=None):
    """A wrench at the origin of frame ``source`` in its axes -> at the origin of ``target`` (default: the tool) in its axes.

    source/target: any named frame of the chain (``robot.frames``: the base, every link, the tool,
    fixed frames such as a force-torque sensor). F_t = Tf(T_ts) F_s with T_ts the pose of the source
    frame in the target frame: Craig's force-moment transform and his force-sensor example (Craig
    sec. 5.11, seed 002: ^T F_T = ^T_S T_f ^S F_S).
    """
    F = check_wrench(wrench)
    T_0s = fk(robot, q, frame=source)
    T_0t = fk(robot, q, frame=robot.tip if target is None else target)
    return wrench_transform(inv_transform(T_0t) @ T_0s) @ F


def joint_frame_transforms(robot, q):
    """Craig's link-to-link transforms ^{i-1}T_i for velkin's model: (n+1, 4, 4) for one configuration.

    Craig's link frames sit on their joint axis; velkin's link frame i may not (B_i != I), so the
    frames used here are the joint frames J_i = T_{0,i} B_i^-1: origin on joint axis i, with that
    axis along ``joints[i].axis``. Entry i-1 (i = 1..n) is ^{J_{i-1}}T_{J_i} = B_{i-1} A_i exp([S_i] q_i)
    (J_0 = the base, B_0 = I); entry n is ^{J_n}T_tool = B_n T_tool.
    """
    q = robot.check_q(q)
    if q.ndim != 1:
        raise VelkinError(f"q: expected one configuration ({robot.n},), got shape {q.shape}")
    T = np.empty((robot.n + 1, 4, 4))
    previous_offset = np.eye(4)
    for i, joint in enumerate(robot.joints):
        T[i] = previous_offset @ joint.origin @ se3_exp(joint.screw, q[i])
        previous_offset = joint.offset
    T[robot.n] = previous_offset @ robot.tool
    return T


def static_torques_propagation(robot, q, wrench, frame="tool"):
    """tau (n,) by Craig's inward static force propagation (Craig sec. 5.9), independent of the Jacobian.

    Starting from the tip wrench F (``frame`` base or tool) moved to joint frame n, each step
    ^{i-1}f = R ^i f, ^{i-1}n = R ^i n + P x ^{i-1}f (Craig eqs. 5.80, 5.81: the force-moment transform
    of ^{i-1}T_i), and tau_i = n_i . z_i (revolute) or f_i . z_i (prismatic) (Craig eq. 5.82), with
    f_i, n_i the wrench link i-1 exerts on link i about the origin of J_i (``joint_frame_transforms``).
    """
    _check_frame(frame, ("base", "tool"))
    F = check_wrench(wrench)
    T = joint_frame_transforms(robot, q)
    if frame == "base":
        R_0t = np.linalg.multi_dot(list(T))[:3, :3]
        F = rotate_twist(R_0t.T, F)
    F = wrench_transform(T[robot.n]) @ F
    tau = np.empty(robot.n)
    for i in reversed(range(robot.n)):
        axis = robot.joints[i].axis
        tau[i] = F[3:] @ axis if robot.is_revolute[i] else F[:3] @ axis
        F = wrench_transform(T[i]) @ F
    return tau
