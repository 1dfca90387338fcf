"""Rigid-body inertia, and the lumping of every body a chain link carries into that link.

An ``Inertial`` (model.py) is a mass m, a centre of mass c and the inertia I about c, in the axes of
one frame. A link of the chain carries more than its own body: links fixed to it on the chain, and
off the chain whole subtrees of links (sensors, flanges, cameras by fixed joints; grippers and
fingers by movable joints). Held at given positions of the movable joints off the chain, a subtree is
one rigid body with the link, so its mass and inertia add to the link's (``combine_inertials``); the
dynamics then need only one Inertial per chain link. ``Branches`` keeps the subtrees so that they
can be lumped again at other positions (``Robot.with_branch_positions``).
"""

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from .errors import VelkinError
from .model import REVOLUTE, Inertial, Robot
from .se3 import se3_exp

CACHE_SIZE = 64  # lumped models kept per Branches, the least recently made dropped first


def rotate_inertia(R, inertia):
    """The inertia tensor in other axes: I_a = R_ab I_b R_ab^T, R_ab the rotation of axes b in axes a
    (Lynch & Park, Modern Robotics, sec. 8.2.1, "rotated" inertia; same point, the centre of mass)."""
    return R @ inertia @ R.T


def parallel_axis(mass, inertia, d):
    """The inertia about a point P from the inertia about the centre of mass C, d = C - P (either sign):
    I_P = I_C + m (d^T d E - d d^T) (Steiner's theorem; Lynch & Park sec. 8.2.1)."""
    d = np.asarray(d, dtype=float)
    return inertia + mass * ((d @ d) * np.eye(3) - np.outer(d, d))


def transform_inertial(inertial, T):
    """The Inertial given in frame F expressed in frame A, T = T_AF: c_A = R c_F + p, I_A = R I_F R^T (about the
    centre of mass, which does not move)."""
    R, p = T[:3, :3], T[:3, 3]
    return Inertial(mass=inertial.mass, com=R @ inertial.com + p, inertia=rotate_inertia(R, inertial.inertia))


def combine_inertials(inertials):
    """One rigid body from several given in one frame; None for none.

    M = sum m_k, c = sum m_k c_k / M (c_1 if M = 0), I = sum parallel_axis(m_k, I_k, c_k - c): each inertia
    moved from its own centre of mass to the common one (Lynch & Park sec. 8.2.1).
    """
    inertials = list(inertials)
    if not inertials:
        return None
    masses = np.array([b.mass for b in inertials])
    coms = np.array([b.com for b in inertials])
    M = float(masses.sum())
    com = masses @ coms / M if M > 0 else coms[0]
    inertia = sum(parallel_axis(b.mass, b.inertia, c - com) for b, c in zip(inertials, coms))
    return Inertial(mass=M, com=com, inertia=inertia)


@dataclass(frozen=True, eq=False)
class BranchJoint:
    """A movable joint off the chain: its child frame is ``origin`` exp([S] q) in the frame of ``parent``.

    ``parent``: the index in ``Branches.joints`` of the movable joint above it, or None when only fixed
    joints lie between it and its chain link. ``origin`` (4x4) includes those fixed joints. S: rotation
    about the unit ``axis`` (revolute) or translation along it (prismatic), in the joint frame. ``mimic``:
    (leader joint name, multiplier, offset), q = multiplier q_leader + offset (URDF <mimic>), or None.
    """

    name: str
    type: str
    parent: int | None
    origin: np.ndarray
    axis: np.ndarray
    mimic: tuple | None = None

    def motion(self, q):
        """exp([S] q) (4x4): the screw [0; axis] (revolute) or [axis; 0] (prismatic) of the model's convention."""
        zero = np.zeros(3)
        return se3_exp(np.concatenate([zero, self.axis] if self.type == REVOLUTE else [self.axis, zero]), q)


@dataclass(frozen=True, eq=False)
class CarriedBody:
    """A body chain link ``link`` (1..n) carries: its ``inertial`` in its own frame, placed at ``pose`` (4x4) in
    the child frame of the movable joint ``joint`` (an index in ``Branches.joints``), or in the link frame when
    ``joint`` is None (a body fixed to the link, on the chain or off it)."""

    link: int
    joint: int | None
    pose: np.ndarray
    inertial: Inertial


class Branches:
    """Every body the links of an n-joint chain carry, and the movable joints off the chain they hang from.

    ``joint_names``: the movable joints off the chain (base to leaves); ``positions``: the positions (rad or m,
    in that order) the owning Robot's inertials were lumped at. Immutable but for the cache of lumped Robots,
    which ``at`` shares.
    """

    def __init__(self, n, joints, bodies):
        self.n = n
        self.joints = tuple(joints)
        self.bodies = tuple(bodies)
        self.joint_names = tuple(j.name for j in self.joints)
        self._index = {name: k for k, name in enumerate(self.joint_names)}
        self._check_mimic_loops()
        self._cache = {}
        self.positions = self.resolve({})

    def _check_mimic_loops(self):
        """VelkinError naming the joints when mimic joints follow each other around a loop (no position would do)."""
        for j in self.joints:
            seen, leader = [j.name], j.mimic
            while leader is not None and leader[0] in self._index:
                if leader[0] in seen:
                    raise VelkinError(f"mimic joints {seen} follow each other in a loop")
                seen.append(leader[0])
                leader = self.joints[self._index[leader[0]]].mimic

    def resolve(self, given):
        """Positions of every joint of ``joint_names`` from {name: position}: a given one as given, else a mimic
        joint at multiplier q_leader + offset (q_leader = 0 when its leader is not a movable joint off the
        chain), else 0. Unknown names and non-finite values raise VelkinError naming them."""
        if not isinstance(given, Mapping):
            raise VelkinError(f"branch positions: expected a mapping of joint name to position, got {given!r}")
        unknown = sorted(str(k) for k in given if k not in self._index)
        if unknown:
            raise VelkinError(f"branch positions: {unknown} are not movable joints off the chain; known: {list(self.joint_names)}")
        values = {}
        for name, value in given.items():
            try:
                values[name] = float(value)
            except (TypeError, ValueError):
                values[name] = math.nan
            if not math.isfinite(values[name]):
                raise VelkinError(f"branch positions: joint {name!r}: expected a finite number, got {value!r}")

        def position(name):
            if name not in values:
                mimic = self.joints[self._index[name]].mimic
                leader = 0.0 if mimic is None or mimic[0] not in self._index else position(mimic[0])
                values[name] = 0.0 if mimic is None else mimic[1] * leader + mimic[2]
            return values[name]

        return tuple(position(name) for name in self.joint_names)

    def inertials(self, positions):
        """The lumped Inertial of each chain link (n; None for a link that carries no inertia) at ``positions``
        (a tuple in ``joint_names`` order): each body placed in its link's frame, then ``combine_inertials``."""
        frames = []
        for j, q in zip(self.joints, positions):
            parent = np.eye(4) if j.parent is None else frames[j.parent]
            frames.append(parent @ j.origin @ j.motion(q))
        parts = [[] for _ in range(self.n)]
        for b in self.bodies:
            T = b.pose if b.joint is None else frames[b.joint] @ b.pose
            parts[b.link - 1].append(transform_inertial(b.inertial, T))
        return [combine_inertials(p) for p in parts]

    def at(self, positions):
        """These branches, lumped at ``positions`` (a resolved tuple); the cache is shared."""
        out = copy.copy(self)
        out.positions = positions
        return out

    def relump(self, robot, given):
        """``robot`` (which owns these branches) with every link's inertial lumped at the positions ``given``
        ({joint name: rad or m}, see ``resolve``). The same positions give the same Robot object (cached)."""
        key = self.resolve(given)
        if key == self.positions:
            return robot
        out = self._cache.pop(key, None)  # re-inserted: the dict's order is the order of use
        if out is None:
            joints = [replace(j, inertial=inertial) for j, inertial in zip(robot.joints, self.inertials(key))]
            out = Robot(robot.name, joints, tool=robot.tool, base=robot.base, tip=robot.tip, frames=robot.frames, branches=self.at(key))
            if len(self._cache) >= CACHE_SIZE:
                self._cache.pop(next(iter(self._cache)))
        self._cache[key] = out
        return out
