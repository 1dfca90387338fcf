"""Forward kinematics and geometric Jacobians, for one configuration (n,) or a batch (N, n).

Jacobian rows are [vx vy vz wx wy wz]. Frames (README, "Jacobian frames"):

- ``base``:  velocity of the reference point (tool origin by default), base axes (Spong's J, eq. 4.60).
- ``tool``:  the same velocity in the tool (or chosen link) axes (Craig's ^N J).
- ``space``: velocity of the body point at the base origin, base axes (Lynch & Park J_s, rows [v; w]).

Column i of the base-frame Jacobian (Spong eqs. 4.53, 4.58): revolute [z_i x (p - o_i); z_i],
prismatic [z_i; 0], with z_i the joint axis and o_i a point on it, both in the base frame.

The arithmetic is compiled (velkin_core.chain); this module checks arguments and owns buffers.
``KinematicsWorkspace`` is the allocation-free form for hot loops (Pinocchio's Data): it binds one
reference frame and returns its own buffers. ``jacobian(robot, q)`` and ``fk(robot, q)`` of one configuration
(tool point, no link or point given) compute in the calling thread's workspace of the robot (``thread_workspaces``)
into a new array.
"""

import numpy as np

from . import chain
from .conventions import FRAMES
from .errors import VelkinError
from .jit import any_layout, specialization
from .thread_workspaces import mine

_FRAME_CODES = {"base": chain.BASE, "tool": chain.TOOL, "space": chain.SPACE}
_NEXT = np.array([1, 2, 0])
_FLOAT = np.dtype(np.float64)


def cross(a, b, axis=-1):
    """a x b along ``axis``; with u_k = a_k b_{k+1} - a_{k+1} b_k, (a x b)_k = u_{k+1}.

    Several times cheaper than numpy.cross for the small stacks of the Jacobian.
    """
    u = a * b.take(_NEXT, axis=axis) - a.take(_NEXT, axis=axis) * b
    return u.take(_NEXT, axis=axis)


def frame_code(frame):
    """The chain kernels' code of a Jacobian frame name (FRAMES); anything else raises VelkinError."""
    try:
        return _FRAME_CODES[frame]
    except (KeyError, TypeError):
        raise VelkinError(f"frame: {frame!r} is not one of {list(FRAMES)}") from None


def reference_target(robot, link=None, point=None):
    """(link index, target 4x4) of a reference frame: the named frame ``link`` (default: the tip), moved to ``point``.

    point: coordinates in that frame (Spong sec. 4.7, "velocity of an arbitrary point"); the frame's
    axes are kept, so the target is offset @ Trans(point).
    """
    k, offset = robot.frame(robot.tip if link is None else link)
    if point is None:
        return k, np.ascontiguousarray(offset, dtype=float)
    point = np.asarray(point, dtype=float)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise VelkinError(f"point: expected a finite 3-vector, got {point!r}")
    target = np.array(offset, dtype=float)
    target[:3, 3] += offset[:3, :3] @ point
    return k, target


def _homogeneous(P3):
    """(..., 3, 4) -> (..., 4, 4) with the row [0 0 0 1]."""
    T = np.zeros(P3.shape[:-2] + (4, 4))
    T[..., :3, :] = P3
    T[..., 3, 3] = 1.0
    return T


def _checked(robot, q):
    """q as a C-contiguous float array (n,) or (N, n), checked by Robot.check_q; a float (n,) array is left to the
    single-configuration kernels, which check its length and values themselves (``chain.valid_q``)."""
    if type(q) is np.ndarray and q.dtype is _FLOAT and q.ndim == 1:
        return np.ascontiguousarray(q)
    return np.ascontiguousarray(robot.check_q(q))


def frames_buffer(robot, target):
    """The chain kernels' scratch (n + 2, 3, 4) for one configuration, with ``target`` in its last slot."""
    frames = np.empty((robot.n + 2, 3, 4))  # the kernels write each slot before they read it
    frames[robot.n + 1] = target[:3]
    return frames


class KinematicsWorkspace:
    """Buffers and the bound reference frame for one configuration at a time (Pinocchio's Data).

    ``jacobian(q)`` and ``pose(q)`` return the workspace's own arrays (overwritten by the next call):
    the hot path allocates nothing. ``new_jacobian(q)`` and ``new_pose(q)`` are the same into a new array
    each call (what ``jacobian(robot, q)`` and ``fk(robot, q)`` use). link, point, frame: as in ``jacobian``.
    The methods are bound per workspace (``_bound_jacobian``, ``_bound_pose``), the kernel's arguments held in
    closures. Like Pinocchio's Data, a workspace serves one thread at a time.
    """

    def __init__(self, robot, frame="base", link=None, point=None):
        self.robot = robot
        self.frame = frame
        self._code = frame_code(frame)
        self.link, target = reference_target(robot, link, point)
        self._frames = frames_buffer(robot, target)
        self.J = np.zeros((6, robot.n))
        self.T = np.eye(4)
        q_type = any_layout(np.zeros(robot.n))
        self._jacobian = specialization(chain.jacobian_into, robot.chain, q_type, self.link, self._code, self._frames, self.J)
        self._pose = specialization(chain.pose_kernel, robot.chain, q_type, self.link, self._frames, self.T)
        self.jacobian, self.new_jacobian = self._bound_jacobian(fresh=False), self._bound_jacobian(fresh=True)
        self._pose_into, self.new_pose = self._bound_pose(fresh=False), self._bound_pose(fresh=True)

    def _bound_jacobian(self, fresh):
        """``jacobian`` (into ``J``) or, ``fresh``, ``new_jacobian`` (into a new array) as a closure over the kernel's
        arguments: no attribute look-ups per call (~0.06 us of ~0.7)."""
        entry, chain_, link, code, frames, J, check = self._jacobian, self.robot.chain, self.link, self._code, self._frames, self.J, self._q
        ndarray, float64, empty, shape = np.ndarray, _FLOAT, np.empty, J.shape

        def jacobian(q):
            """J (6, n) of the bound frame at q (n,); a wrong length or non-finite q raises VelkinError."""
            if type(q) is not ndarray or q.dtype is not float64 or q.ndim != 1:
                q = check(q)
            out = empty(shape) if fresh else J
            if not entry(chain_, q, link, code, frames, out):
                check(q)
            return out

        return jacobian

    def _bound_pose(self, fresh):
        """The pose at q into ``T`` or, ``fresh``, into a new array (``new_pose``), as a closure like ``_bound_jacobian``."""
        entry, chain_, link, frames, T, check = self._pose, self.robot.chain, self.link, self._frames, self.T, self._q
        ndarray, float64, empty = np.ndarray, _FLOAT, np.empty

        def pose(q):
            """T_0,ref (4, 4) of the reference point at q (n,); a wrong length or non-finite q raises VelkinError."""
            if type(q) is not ndarray or q.dtype is not float64 or q.ndim != 1:
                q = check(q)
            out = empty((4, 4)) if fresh else T
            if not entry(chain_, q, link, frames, out):
                check(q)
            return out

        return pose

    def _q(self, q):
        """q checked and converted for the compiled kernels (a 1-D float array; they check its length and values)."""
        q = self.robot.check_q(q)
        if q.ndim != 1:
            raise VelkinError(f"q: expected one configuration of {self.robot.n} values, got shape {q.shape}")
        return q

    def pose(self, q=None):
        """T_0,ref (4, 4) of the reference point at q, or as left by the last ``jacobian`` call when q is None."""
        if q is not None:
            return self._pose_into(q)
        self.T[:3] = self._frames[self.robot.n]
        return self.T


def link_poses(robot, q):
    """Poses of the base (identity) and every link frame 1..n in the base frame: (n+1, 4, 4) or (N, n+1, 4, 4)."""
    q = _checked(robot, q)
    P = np.zeros(q.shape[:-1] + (robot.n + 1, 4, 4))
    P[..., :, 3, 3] = 1.0
    P[..., 0, :3, :3] = np.eye(3)
    links = np.empty(q.shape[:-1] + (robot.n, 3, 4))
    if q.ndim == 1:
        if not chain.link_poses_kernel(robot.chain, q, links):
            robot.check_q(q)  # raises, naming what is wrong
    else:
        chain.link_poses_batch(robot.chain, q, links)
    P[..., 1:, :3, :] = links
    return P


def fk(robot, q, frame=None):
    """Pose of a named frame (default: the tip/tool) in the base frame: (4, 4) or (N, 4, 4)."""
    if frame is None and type(q) is np.ndarray and q.ndim == 1:  # the tool pose of one configuration: this thread's workspace
        return mine(robot, "base", KinematicsWorkspace).new_pose(q)
    q = _checked(robot, q)
    k, target = reference_target(robot, frame)
    if q.ndim == 1:
        frames = frames_buffer(robot, target)
        if not chain.reference_pose_kernel(robot.chain, q, k, frames):
            robot.check_q(q)  # raises, naming what is wrong
        return _homogeneous(frames[robot.n])
    T = np.empty((q.shape[0], 3, 4))
    chain.reference_pose_batch(robot.chain, q, k, target, T)
    return _homogeneous(T)


def jacobian(robot, q, frame="base", link=None, point=None, with_pose=False):
    """Geometric Jacobian (6, n) or (N, 6, n) of a point fixed to a link.

    link: a named frame of the chain (default: the tip). point: the reference point in that frame's
    coordinates (default: its origin) -- Spong sec. 4.7, "velocity of an arbitrary point".
    frame: base | tool | space (module docstring); ``tool`` uses the axes of ``link``.
    With ``with_pose`` also returns the link frame's pose (4, 4) / (N, 4, 4) in the base frame
    (its origin, not the point).
    """
    if link is None and point is None and not with_pose and type(q) is np.ndarray and q.ndim == 1 and frame in FRAMES:
        return mine(robot, frame, KinematicsWorkspace, frame).new_jacobian(q)  # at the tool: this thread's workspace
    code = frame_code(frame)
    q = _checked(robot, q)
    k, target = reference_target(robot, link, point)
    if q.ndim == 1:
        frames = frames_buffer(robot, target)
        J = np.empty((6, robot.n))
        if not chain.jacobian_into(robot.chain, q, k, code, frames, J):
            robot.check_q(q)  # raises, naming what is wrong
        if not with_pose:
            return J
        T = _homogeneous(frames[robot.n])
    else:
        J = np.empty((q.shape[0], 6, robot.n))
        T = np.empty((q.shape[0], 3, 4))
        chain.jacobian_batch(robot.chain, q, k, target, code, J, T)
        if not with_pose:
            return J
        T = _homogeneous(T)
    if with_pose and point is not None:
        T[..., :3, 3] -= T[..., :3, :3] @ np.asarray(point, dtype=float)  # the frame's origin, as documented
    return (J, T) if with_pose else J
