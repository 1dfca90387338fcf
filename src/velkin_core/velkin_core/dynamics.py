"""Rigid-body dynamics of a serial chain: tau = M(q) q_ddot + C(q, q_dot) q_dot + g(q) + J^T F.

Conventions (README, "Dynamics"):
- ``gravity``: a vector in the base frame, default ``GRAVITY`` = [0, 0, -9.81] m/s^2. It enters as an
  acceleration -gravity of the base (Craig sec. 6.5, "inclusion of gravity forces"), so g(q) holds the arm up against it.
- ``wrench`` F: the wrench [f; n] the end effector exerts on the environment, at the tool origin, in
  base or tool axes (``frame``); the joints supply J^T F on top of the motion torques (Craig's
  f_{n+1}, n_{n+1}).
- Inertial parameters: ``Joint.inertial`` (URDF <inertial>, or mass/com/inertia in the DH YAML):
  the mass, the centre of mass in link frame i, the inertia about the centre of mass in link axes.

The algorithms are compiled kernels (velkin_core.rigid_body: RNEA, g(q), CRBA, C(q, q_dot)) in
spatial vectors about the base origin (Featherstone 2008, ch. 2, in velkin's row order); this module
checks arguments and owns buffers. q, q_dot, q_ddot are (n,) or a batch (N, n); a batch runs in chunks on every
core (``batches``).
``DynamicsWorkspace`` is Pinocchio's Data: the packed inertias, the scratch and compiled entry
points of one robot. A call without ``workspace=`` computes in the calling thread's workspace of the robot
(``thread_workspaces``: made once per thread) and returns a new array; ``rnea``, ``gravity_torques`` (default
gravity, no tip wrench) and ``mass_matrix`` of one configuration go straight to the workspace's ``new_*`` entry points.
"""

import numpy as np

from . import rigid_body
from .batches import in_chunks
from .errors import VelkinError
from .jdot import jacobian_dot
from .jit import any_layout, records, specialization
from .kinematics import jacobian
from .statics import check_wrench
from .thread_workspaces import mine

GRAVITY = np.array([0.0, 0.0, -9.81])
GRAVITY.flags.writeable = False
_FLOAT = np.dtype(np.float64)
_WRENCH_FRAMES = ("base", "tool")
# Each field of a boundary record as a slice of its float64 view (fast writes).
_BOUNDARY = {name: slice(offset // 8, offset // 8 + dtype.itemsize // 8) for name, (dtype, offset) in rigid_body.BOUNDARY_DTYPE.fields.items()}


def require_inertia(robot):
    """VelkinError naming every link (and its joint) that has no inertial parameters; None if all have them."""
    missing = [f"{j.link!r} (joint {j.name!r})" for j in robot.joints if j.inertial is None]
    if missing:
        raise VelkinError(
            f"robot {robot.name!r}: no inertial parameters (mass, com, inertia) for link(s) {', '.join(missing)}; "
            "dynamics needs <inertial> in the URDF or mass/com/inertia in the DH YAML"
        )


def pack_inertias(robot):
    """The link inertias of ``robot`` as one read-only record array (n,) of ``rigid_body.INERTIA_DTYPE`` (link frames)."""
    bodies = np.zeros(robot.n, dtype=rigid_body.INERTIA_DTYPE)
    for record, joint in zip(bodies, robot.joints):
        record["mass"], record["com"], record["inertia"] = joint.inertial.mass, joint.inertial.com, joint.inertial.inertia
    bodies.flags.writeable = False
    return records(bodies)


class DynamicsWorkspace:
    """The per-robot constants and buffers of the dynamics (Pinocchio's Data): build once, pass to every hot call.

    Holds the packed inertias (``bodies``), the boundary conditions of the recursions (``boundary``:
    the default gravity, the tool transform, no tip wrench), the kernels' scratch and their compiled
    entry points for one configuration. The module's functions given this workspace return new
    arrays; its own methods ``rnea``, ``gravity_torques`` and ``mass_matrix`` (default gravity, no tip
    wrench; bound per workspace, ``_bound_methods``) return the workspace's buffers, overwritten by the next call,
    as Pinocchio's Data does; ``new_rnea``, ``new_gravity_torques`` and ``new_mass_matrix`` are the same into a new
    array each call. Like Pinocchio's Data, a workspace serves one thread at a time.
    Raises VelkinError (``require_inertia``) if a link has no inertial parameters.
    """

    def __init__(self, robot):
        require_inertia(robot)
        self.robot, self.chain = robot, robot.chain
        n = robot.n
        self.shape = (n,)
        self.bodies = pack_inertias(robot)
        self.boundary = records(np.zeros(1, dtype=rigid_body.BOUNDARY_DTYPE))
        self.boundary["gravity"], self.boundary["tool"] = GRAVITY, robot.tool[:3]
        self.still = self.boundary.copy()  # no gravity: the Coriolis and centrifugal torques alone (neither is written to)
        self.still["gravity"] = 0.0
        self.zeros = np.zeros(n)  # q_ddot = 0
        self.buffers = rigid_body.scratch(n)  # poses (n + 1, 3, 4), work (4, n + 1, 6), mats (4, 6, 6)
        self.poses, self.work, self.mats = poses, work, mats = self.buffers
        self.tau, self.M = np.zeros(n), np.zeros((n, n))
        vec, chain, bodies = any_layout(self.zeros), robot.chain, self.bodies
        self.rnea_into = specialization(rigid_body.rnea_into, chain, bodies, vec, vec, vec, self.boundary, poses, work, self.tau)
        self.gravity_into = specialization(rigid_body.gravity_into, chain, bodies, vec, self.boundary, poses, self.tau)
        self.mass_matrix_into = specialization(rigid_body.mass_matrix_into, chain, bodies, vec, poses, work, mats, self.M)
        self.rnea, self.gravity_torques, self.mass_matrix = self._bound_methods(fresh=False)
        self.new_rnea, self.new_gravity_torques, self.new_mass_matrix = self._bound_methods(fresh=True)

    def _bound_methods(self, fresh):
        """The methods ``rnea``, ``gravity_torques`` and ``mass_matrix`` (into the workspace's buffers) or, ``fresh``,
        ``new_rnea``, ``new_gravity_torques`` and ``new_mass_matrix`` (into a new array each call, batches and the
        public functions' other arguments left to them), bound per workspace as closures over the kernels' arguments
        (no attribute look-ups per call: ~0.05 us of ~0.8)."""
        robot, chain, bodies, boundary, poses, work, mats, tau, M = (
            self.robot, self.chain, self.bodies, self.boundary, self.poses, self.work, self.mats, self.tau, self.M)
        rnea_into, gravity_into, mass_matrix_into = self.rnea_into, self.gravity_into, self.mass_matrix_into
        ndarray, float64, empty, n = np.ndarray, _FLOAT, np.empty, robot.n

        def rnea_method(q, qd, qdd):
            """tau (n,) of ``rnea`` at the default gravity without a tip wrench, into ``tau`` (or a new array)."""
            out = empty(n) if fresh else tau
            if (type(q) is type(qd) is type(qdd) is ndarray and q.dtype is qd.dtype is qdd.dtype is float64 and q.ndim == qd.ndim == qdd.ndim == 1
                    and rnea_into(chain, bodies, q, qd, qdd, boundary, poses, work, out)):
                return out  # the kernel checked the lengths and values
            if fresh:
                return _rnea_at(robot, self, q, qd, qdd, GRAVITY, None, "base")  # converts, or raises naming the field
            tau[:] = _rnea_at(robot, self, *_single(robot, q, qd, qdd), GRAVITY, None, "base")
            return tau

        def gravity_torques_method(q):
            """g(q) (n,) of ``gravity_torques`` at the default gravity, into ``tau`` (or a new array)."""
            out = empty(n) if fresh else tau
            if type(q) is ndarray and q.dtype is float64 and q.ndim == 1 and gravity_into(chain, bodies, q, boundary, poses, out):
                return out
            if fresh:
                return _gravity_at(robot, self, q, GRAVITY)
            tau[:] = _gravity_at(robot, self, *_single(robot, q), GRAVITY)
            return tau

        def mass_matrix_method(q):
            """M(q) (n, n) of ``mass_matrix``, into ``M`` (or a new array)."""
            out = empty((n, n)) if fresh else M
            if type(q) is ndarray and q.dtype is float64 and q.ndim == 1 and mass_matrix_into(chain, bodies, q, poses, work, mats, out):
                return out
            if fresh:
                return _mass_matrix_at(robot, self, q)
            M[:] = _mass_matrix_at(robot, self, *_single(robot, q))
            return M

        return rnea_method, gravity_torques_method, mass_matrix_method


def _single(robot, *vectors):
    """The vectors (q, qd, qdd), each checked to be one configuration (n,); else VelkinError naming it (no batches here)."""
    for name, x in zip(("q", "qd", "qdd"), vectors):
        if np.ndim(x) != 1:
            raise VelkinError(f"{name}: the workspace's methods take one configuration ({robot.n},), got shape {np.shape(x)}")
    return vectors


def _ready(q):
    """True if q can go to a compiled entry point as it is: a float ndarray of one dimension (the kernels check its
    length and values, and return False for the checked path to name what is wrong)."""
    return type(q) is np.ndarray and q.dtype is _FLOAT and q.ndim == 1


def _workspace_of(robot, workspace):
    """The caller's workspace (refused if it is another robot's) or, without one, the calling thread's workspace of the
    robot (``thread_workspaces``: no per-call scratch)."""
    if workspace is None:
        return mine(robot, "dynamics", DynamicsWorkspace)
    if workspace.robot is not robot:
        raise VelkinError(f"workspace: built for robot {workspace.robot.name!r}, not for {robot.name!r}")
    return workspace


def _in_workspace(robot, workspace, compute, *args):
    """compute(robot, ws, *args) in ``_workspace_of(robot, workspace)``."""
    return compute(robot, _workspace_of(robot, workspace), *args)


def _states(robot, q, *rates):
    """q and each (value, name) of rates as C-contiguous float arrays of q's shape, (n,) or (N, n); else VelkinError naming the field."""
    out = [np.ascontiguousarray(robot.check_q(q))]
    for value, name in rates:
        value = robot.check_q(value, name)
        if value.shape != out[0].shape:
            raise VelkinError(f"{name}: shape {value.shape} does not match q's shape {out[0].shape}")
        out.append(np.ascontiguousarray(value))
    return out


def _boundary(ws, gravity, wrench=None, frame="base"):
    """The boundary record of a call: the workspace's own for the default gravity and no wrench, else a new one."""
    if gravity is GRAVITY and wrench is None:
        return ws.boundary
    floats = ws.boundary.view(np.float64).copy()
    if gravity is not GRAVITY:
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise VelkinError(f"gravity: expected a finite 3-vector in the base frame, got {gravity!r}")
        floats[_BOUNDARY["gravity"]] = g
    if wrench is not None:
        F = check_wrench(wrench)
        if frame not in _WRENCH_FRAMES:
            raise VelkinError(f"frame: {frame!r} is not one of {list(_WRENCH_FRAMES)}")
        floats[_BOUNDARY["wrench_" + frame]] = F
    return records(floats.view(rigid_body.BOUNDARY_DTYPE))


def _rnea(robot, ws, q, qd, qdd, boundary):
    """tau of ``rigid_body.rnea_into`` (one configuration: the compiled entry point) or of ``rnea_batch``."""
    if type(q) is type(qd) is type(qdd) is np.ndarray and q.dtype is qd.dtype is qdd.dtype is _FLOAT and q.ndim == qd.ndim == qdd.ndim == 1:
        tau = np.empty(ws.shape)  # the kernel checks the lengths and values (``_ready``)
        if ws.rnea_into(robot.chain, ws.bodies, q, qd, qdd, boundary, ws.poses, ws.work, tau):
            return tau
    q, qd, qdd = _states(robot, q, (qd, "qd"), (qdd, "qdd"))
    tau = np.empty(q.shape)
    if q.ndim == 1:
        ws.rnea_into(robot.chain, ws.bodies, q, qd, qdd, boundary, ws.poses, ws.work, tau)
    else:
        in_chunks(lambda part: rigid_body.rnea_batch(robot.chain, ws.bodies, q[part], qd[part], qdd[part], boundary, tau[part]), len(q))
    return tau


def _rnea_at(robot, ws, q, qd, qdd, gravity, wrench, frame):
    """``rnea`` in the workspace ws."""
    return _rnea(robot, ws, q, qd, qdd, _boundary(ws, gravity, wrench, frame))


def rnea(robot, q, qd, qdd, gravity=GRAVITY, wrench=None, frame="base", workspace=None):
    """Inverse dynamics tau (n,) or (N, n) by recursive Newton-Euler (Luh, Walker & Paul 1980; Featherstone 2008 ch. 5).

    Outward: V_i = V_i-1 + S_i qd_i, A_i = A_i-1 + S_i qdd_i + V_i x S_i qd_i, A_0 = [-gravity; 0].
    Per link: f_i = Phi_i A_i + V_i x* Phi_i V_i (Newton and Euler's equations, Craig eqs. 6.49, 6.50).
    Inward: F_i = f_i + F_i+1, F_n+1 = the tip wrench; tau_i = S_i . F_i (``rigid_body.rnea_into``).
    ``wrench`` (optional) is the tip wrench in ``frame`` (module docstring), ``workspace`` a
    ``DynamicsWorkspace`` of this robot.
    """
    if gravity is GRAVITY and wrench is None:  # the compiled entry point, into a new array
        ws = mine(robot, "dynamics", DynamicsWorkspace) if workspace is None else _workspace_of(robot, workspace)
        return ws.new_rnea(q, qd, qdd)
    return _in_workspace(robot, workspace, _rnea_at, q, qd, qdd, gravity, wrench, frame)


def _gravity_at(robot, ws, q, gravity):
    """``gravity_torques`` in the workspace ws."""
    boundary = _boundary(ws, gravity)
    if _ready(q):
        tau = np.empty(ws.shape)
        if ws.gravity_into(robot.chain, ws.bodies, q, boundary, ws.poses, tau):
            return tau
    q = np.ascontiguousarray(robot.check_q(q))
    tau = np.empty(q.shape)
    if q.ndim == 1:
        ws.gravity_into(robot.chain, ws.bodies, q, boundary, ws.poses, tau)
    else:
        in_chunks(lambda part: rigid_body.gravity_batch(robot.chain, ws.bodies, q[part], boundary, tau[part]), len(q))
    return tau


def gravity_torques(robot, q, gravity=GRAVITY, workspace=None):
    """g(q) (n,) or (N, n): the torques that hold the arm still against gravity (gravity compensation).

    RNEA at rest, tau_i = S_i . sum_{j>=i} [-m_j gravity; c_j x (-m_j gravity)], the weights' moment about joint i's
    axis (``rigid_body.gravity_into``).
    """
    if gravity is GRAVITY:
        ws = mine(robot, "dynamics", DynamicsWorkspace) if workspace is None else _workspace_of(robot, workspace)
        return ws.new_gravity_torques(q)
    return _in_workspace(robot, workspace, _gravity_at, q, gravity)


def _coriolis_at(robot, ws, q, qd):
    """``coriolis_torques`` in the workspace ws."""
    q = robot.check_q(q)
    qdd = ws.zeros if q.ndim == 1 else np.zeros(q.shape)
    return _rnea(robot, ws, q, qd, qdd, ws.still)


def coriolis_torques(robot, q, qd, workspace=None):
    """C(q, q_dot) q_dot (n,) or (N, n): Coriolis and centrifugal torques (RNEA without gravity and q_ddot)."""
    return _in_workspace(robot, workspace, _coriolis_at, q, qd)


def _mass_matrix_at(robot, ws, q):
    """``mass_matrix`` in the workspace ws."""
    n = robot.n
    if _ready(q):
        M = np.empty((n, n))
        if ws.mass_matrix_into(robot.chain, ws.bodies, q, *ws.buffers, M):
            return M
    q = np.ascontiguousarray(robot.check_q(q))
    M = np.empty(q.shape + (n,))
    if q.ndim == 1:
        ws.mass_matrix_into(robot.chain, ws.bodies, q, *ws.buffers, M)
    else:
        in_chunks(lambda part: rigid_body.mass_matrix_batch(robot.chain, ws.bodies, q[part], M[part]), len(q))
    return M


def mass_matrix(robot, q, workspace=None):
    """M(q) (n, n) or (N, n, n) by the composite-rigid-body algorithm (Walker & Orin 1982; Featherstone 2008 ch. 6).

    M_ij = S_i^T Phi^c_k S_j with k = max(i, j) and Phi^c_k the inertia of links k..n as one rigid body
    (``rigid_body.mass_matrix_into``).
    """
    ws = mine(robot, "dynamics", DynamicsWorkspace) if workspace is None else _workspace_of(robot, workspace)
    return ws.new_mass_matrix(q)


def _coriolis_matrix_at(robot, ws, q, qd):
    """``coriolis_matrix`` in the workspace ws."""
    q, qd = _states(robot, q, (qd, "qd"))
    C = np.empty(q.shape + (robot.n,))
    if q.ndim == 1:
        rigid_body.coriolis_matrix_into(robot.chain, ws.bodies, q, qd, *ws.buffers, C)
    else:
        in_chunks(lambda part: rigid_body.coriolis_matrix_batch(robot.chain, ws.bodies, q[part], qd[part], C[part]), len(q))
    return C


def coriolis_matrix(robot, q, qd, workspace=None):
    """C(q, q_dot) (n, n) or (N, n, n) with C q_dot = ``coriolis_torques`` and M_dot - 2C skew-symmetric.

    C = sum_k J_k^T (Phi_k J_dot_k + crf(V_k) Phi_k J_k), J_k the space Jacobian of link k (columns
    S_1..S_k, zero beyond) and J_dot_k its derivative, columns S_dot_j = V_j x S_j (``jdot``). With
    M = sum_k J_k^T Phi_k J_k and Phi_dot = crf(V) Phi - Phi crm(V) (Featherstone 2008 ch. 2),
    M_dot - 2C = sum_k (J_dot_k^T Phi_k J_k - J_k^T Phi_k J_dot_k) - J_k^T (Phi_k crm(V_k) - (Phi_k crm(V_k))^T) J_k,
    skew-symmetric (one of the factorisations of Echeandia & Wensing 2021). Entry ij:
    S_i^T (Phi^c_k S_dot_j + B^c_k S_j) at k = max(i, j), with B^c_k = sum_{m>=k} crf(V_m) Phi_m
    (``rigid_body.coriolis_matrix_into``).
    """
    return _in_workspace(robot, workspace, _coriolis_matrix_at, q, qd)


def _cartesian_at(robot, ws, q, qd, gravity):
    """``cartesian_dynamics`` in the workspace ws."""
    q, qd = _states(robot, q, (qd, "qd"))
    if robot.n != 6 or q.ndim != 1:
        raise VelkinError(f"q: Cartesian dynamics needs one configuration of a 6-joint arm; {robot.name!r} has {robot.n}, got shape {q.shape}")
    J = jacobian(robot, q)
    s = np.linalg.svd(J, compute_uv=False)
    if s[-1] < 1e-9 * s[0]:
        raise VelkinError(f"q: the Jacobian is singular at {q.tolist()} (sigma_min = {s[-1]:.3g}); Cartesian dynamics needs J^-1")
    M_Jinv = np.linalg.solve(J.T, _mass_matrix_at(robot, ws, q).T).T  # M J^-1 (M symmetric)
    Mx = np.linalg.solve(J.T, M_Jinv)
    Vx = np.linalg.solve(J.T, _coriolis_at(robot, ws, q, qd) - M_Jinv @ (jacobian_dot(robot, q, qd) @ qd))
    Gx = np.linalg.solve(J.T, _gravity_at(robot, ws, q, gravity))
    return Mx, Vx, Gx


def cartesian_dynamics(robot, q, qd, gravity=GRAVITY, workspace=None):
    """Mx, Vx, Gx of F = Mx x_ddot + Vx + Gx at the tool origin, base axes (Craig ch. 6, "dynamics in Cartesian space", seed 002; Khatib 1987).

    Mx = J^-T M J^-1, Vx = J^-T (C q_dot - M J^-1 J_dot q_dot), Gx = J^-T g, with x_ddot = J q_ddot +
    J_dot q_dot the tool's acceleration [a; alpha] and F the tool wrench equivalent to the joint torques
    (tau = J^T F). Only for 6 joints away from singularities: otherwise VelkinError.
    """
    return _in_workspace(robot, workspace, _cartesian_at, q, qd, gravity)
