"""The robot model every velkin algorithm consumes: an immutable serial chain.

Each joint i moves link i relative to link i-1 (link 0 is the base):

    T_{i-1,i}(q_i) = A_i exp([S_i] q_i) B_i

where A_i (``origin``) is the fixed transform from link frame i-1 to the joint frame, S_i the unit
``axis`` in the joint frame (rotation about it for revolute joints, translation along it for
prismatic ones) and B_i (``offset``) a fixed transform from the moved joint frame to link frame i.
URDF joints have B = I; standard DH (Spong: Rz(theta) Tz(d) Tx(a) Rx(alpha)) has A = I and
B = Rz(theta) Tz(d) Tx(a) Rx(alpha) at q = 0; modified DH (Craig) has A = Rx(alpha) Tx(a) Rz(theta)
Tz(d) and B = I. The tool frame is fixed to the last link: T_0,tool = T_0n ``tool``.

Named frames (``Robot.frames``): every link on the chain, including fixed links merged away by the
URDF loader, and every link fixed beside it (a camera or a sensor held by fixed joints alone to a chain
link or the base), maps to (index of the moving link it is rigidly attached to, fixed transform from
that link's frame).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .checks import rigid_transform
from .errors import VelkinError
from .jit import records
from .se3 import inv_transform, skew

REVOLUTE = "revolute"
PRISMATIC = "prismatic"

#: One joint of the packed chain (Robot._precompute): rigid transforms as their top three rows.
CHAIN_DTYPE = np.dtype(
    [("AB", "f8", (3, 4)), ("C1", "f8", (3, 4)), ("C2", "f8", (3, 4)), ("axis", "f8", 3), ("point", "f8", 3), ("revolute", "?")],
    align=True,
)


@dataclass(frozen=True)
class Limits:
    """Joint limits in SI units (rad or m; rad/s or m/s; N m or N). Absent limits are infinite."""

    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    effort: float = np.inf


@dataclass(frozen=True, eq=False)
class Inertial:
    """Rigid-body inertia of a link: mass (kg), centre of mass (m, link frame), inertia (kg m^2,
    about the centre of mass, link-frame axes)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, eq=False)
class Joint:
    """One actuated joint and the link it moves (see the module docstring for A, S, B)."""

    name: str
    type: str
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    offset: np.ndarray = field(default_factory=lambda: np.eye(4))
    link: str = ""
    limits: Limits = Limits()
    inertial: Inertial | None = None

    @property
    def screw(self):
        """Unit screw [v; w] of the motion in the joint frame: [0; axis] (revolute) or [axis; 0] (prismatic)."""
        zero = np.zeros(3)
        return np.concatenate([zero, self.axis] if self.type == REVOLUTE else [self.axis, zero])


class Robot:
    """An immutable serial-chain model (the Pinocchio 'Model'; per-call scratch lives elsewhere).

    Attributes: ``name``, ``joints`` (tuple of Joint, base to tip), ``n``, ``joint_names``,
    ``base`` and ``tip`` (link names), ``tool`` (4x4, last link -> tip), ``frames`` (name ->
    (link index, 4x4)), limit arrays ``lower``, ``upper``, ``velocity_limits``, ``effort_limits``,
    and ``is_revolute`` (bool array). ``branches`` (an ``inertia.Branches`` or None): the bodies the links
    carry off the chain, and ``branch_joint_names``, the movable joints they hang from (``with_branch_positions``).
    ``thread_workspaces``: the workspaces of the one-line functions, per thread (``thread_workspaces``); scratch,
    not model: it is left out when a Robot is pickled or copied.
    """

    def __init__(self, name, joints, tool=None, base="base_link", tip="tool0", frames=None, branches=None):
        joints = tuple(joints)
        if not joints:
            raise VelkinError(f"robot {name!r}: the chain has no actuated joint")
        names = [j.name for j in joints]
        dupes = sorted({x for x in names if names.count(x) > 1})
        if dupes:
            raise VelkinError(f"robot {name!r}: duplicate joint names {dupes}")
        clean = []
        for i, j in enumerate(joints):
            if j.type not in (REVOLUTE, PRISMATIC):
                raise VelkinError(f"joint {j.name!r}: type {j.type!r} is not revolute or prismatic")
            axis = np.asarray(j.axis, dtype=float)
            norm = np.linalg.norm(axis) if axis.shape == (3,) else 0.0
            if not np.isfinite(norm) or norm < 1e-12:
                raise VelkinError(f"joint {j.name!r}: axis {j.axis!r} is not a non-zero 3-vector")
            lim = j.limits
            if np.isnan([lim.lower, lim.upper, lim.velocity, lim.effort]).any():
                raise VelkinError(f"joint {j.name!r}: limits contain NaN: {lim}")
            if lim.lower > lim.upper:
                raise VelkinError(f"joint {j.name!r}: lower limit {lim.lower} > upper limit {lim.upper}")
            if lim.velocity <= 0 or lim.effort <= 0:
                raise VelkinError(f"joint {j.name!r}: velocity/effort limits must be > 0, got {lim}")
            clean.append(
                Joint(
                    name=j.name,
                    type=j.type,
                    origin=rigid_transform(j.origin, f"joint {j.name!r} origin"),
                    axis=axis / norm,
                    offset=rigid_transform(j.offset, f"joint {j.name!r} offset"),
                    link=j.link or f"link{i + 1}",
                    limits=lim,
                    inertial=j.inertial,
                )
            )
        self.name = name
        self.joints = tuple(clean)
        self.n = len(clean)
        self.joint_names = tuple(names)
        self.base = base
        self.tip = tip
        self.tool = rigid_transform(np.eye(4) if tool is None else tool, f"robot {name!r} tool")
        self.is_revolute = np.array([j.type == REVOLUTE for j in self.joints])
        self.lower = np.array([j.limits.lower for j in self.joints])
        self.upper = np.array([j.limits.upper for j in self.joints])
        self.velocity_limits = np.array([j.limits.velocity for j in self.joints])
        self.effort_limits = np.array([j.limits.effort for j in self.joints])
        all_frames = {base: (0, np.eye(4))}
        all_frames.update({j.link: (i + 1, np.eye(4)) for i, j in enumerate(self.joints)})
        all_frames.update(frames or {})
        all_frames[tip] = (self.n, self.tool)
        self.frames = all_frames
        self.branches = branches
        self.branch_joint_names = () if branches is None else branches.joint_names
        self._precompute()
        self.thread_workspaces = {}

    def __getstate__(self):
        """The model without its workspaces (compiled entry points and buffers: scratch, not picklable)."""
        state = self.__dict__.copy()
        state["thread_workspaces"] = {}
        return state

    def __setstate__(self, state):
        """A pickled model back, its packed chain read-only again (as made, and as the cached kernels were compiled for)."""
        self.__dict__.update(state)
        self.chain.flags.writeable = False

    def _precompute(self):
        """Pack the chain once for the compiled kernels (velkin_core.chain): ``chain`` (n records of
        ``CHAIN_DTYPE``) and ``link_screws`` (n, 6).

        The local transform is linear in two functions of q_i: T_{i-1,i} = A exp([S]q) B = AB + a AKB + b AK^2B
        with K = [axis] (revolute; a = sin q, b = 1 - cos q, Rodrigues, Lynch & Park eq. 3.51) or K putting
        the axis in the translation column (prismatic; a = q, b = 0). Each record holds AB, C1 = AKB and
        C2 = AK^2B as their top three rows, the joint axis and a point on it in link frame i (B^-1 applied),
        and the joint type. ``link_screws[i]`` is the joint's unit screw [v; w] in link frame i (about its origin).
        """
        self.chain = np.zeros(self.n, dtype=CHAIN_DTYPE)
        self.link_screws = np.zeros((self.n, 6))
        for i, j in enumerate(self.joints):
            A, B = j.origin, j.offset
            K = np.zeros((4, 4))
            if j.type == REVOLUTE:
                K[:3, :3] = skew(j.axis)
            else:
                K[:3, 3] = j.axis
            record = self.chain[i]
            record["AB"] = (A @ B)[:3]
            record["C1"] = (A @ K @ B)[:3]
            record["C2"] = (A @ K @ K @ B)[:3] if j.type == REVOLUTE else 0.0
            Binv = inv_transform(B)
            axis, point = Binv[:3, :3] @ j.axis, Binv[:3, 3]
            record["axis"], record["point"], record["revolute"] = axis, point, j.type == REVOLUTE
            self.link_screws[i] = np.concatenate([np.cross(point, axis), axis] if j.type == REVOLUTE else [axis, np.zeros(3)])
        self.chain.flags.writeable = False
        self.chain = records(self.chain)

    def frame(self, name):
        """(link index, 4x4 offset) of a named frame; unknown names raise VelkinError listing the known ones."""
        try:
            return self.frames[name]
        except KeyError:
            raise VelkinError(f"unknown frame/link {name!r} on robot {self.name!r}; known: {sorted(self.frames)}") from None

    def with_branch_positions(self, positions):
        """This robot with the bodies off the chain lumped into the links at ``positions`` ({joint name: rad or m})
        of the movable joints off the chain (``branch_joint_names``; absent ones at 0, mimic joints following
        their leader); ``self`` when nothing changes. Cached: the same positions give the same Robot object."""
        if self.branches is not None:
            return self.branches.relump(self, positions)
        if positions:
            raise VelkinError(f"branch positions: {sorted(positions)} are not movable joints off the chain of robot {self.name!r}; it has none")
        return self

    def check_q(self, q, field_name="q"):
        """q as a float array of shape (n,) or (N, n); wrong length or NaN/inf raise VelkinError."""
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (self.n,) and math.isfinite(q @ q):
            return q  # fast path for the hot loop; q @ q is finite iff every value is (short of overflow)
        q = np.asarray(q, dtype=float)
        if q.ndim not in (1, 2) or q.shape[-1] != self.n:
            raise VelkinError(
                f"{field_name}: expected {self.n} values for joints {list(self.joint_names)}, got shape {q.shape}"
            )
        bad = ~np.isfinite(q)
        if bad.any():
            names = [self.joint_names[k] for k in sorted(set(np.nonzero(bad)[-1]))]
            raise VelkinError(f"{field_name}: non-finite value for joint(s) {names}")
        return q

    def __repr__(self):
        return f"Robot({self.name!r}, {self.n} joints {list(self.joint_names)}, base={self.base!r}, tip={self.tip!r})"
