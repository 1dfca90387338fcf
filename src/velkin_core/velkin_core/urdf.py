"""URDF -> Robot: the serial chain between two links of a URDF link tree.

A URDF joint places its child link at T_parent,child(q) = T_origin exp([S] q), with T_origin from
``<origin xyz rpy>`` and S the unit ``<axis>`` in the child frame (ROS wiki, urdf/XML/joint), so
A = T_origin and B = I in the model's A exp([S] q) B. The chain is the path from ``base`` (default:
the root link) down to ``tip`` (default: the only leaf below base). Fixed joints on the chain are
merged into the next actuated joint's A, or into the tool transform after the last one; every chain
link stays reachable as a named frame. DTDs and entities are refused (no billion laughs).

Inertia of the whole tree: each moving link's inertial also holds every body it carries (inertia.py):
the chain links fixed to it, and the subtrees off the chain below it, through fixed joints and through
movable joints off the chain (revolute, continuous, prismatic; at 0, a <mimic> one at its offset plus
its multiplier times its leader's position; floating and planar ones at their origin). Those movable
joints are the Robot's ``branch_joint_names``; ``Robot.with_branch_positions`` lumps again at others.
Bodies hanging from the base, or from links fixed to it, move with no joint and are left out.
"""

import math
import xml.etree.ElementTree as ET

import numpy as np

from .errors import VelkinError
from .inertia import BranchJoint, Branches, CarriedBody, rotate_inertia
from .model import PRISMATIC, REVOLUTE, Inertial, Joint, Limits, Robot
from .se3 import xyz_rpy

_ACTUATED = {"revolute": REVOLUTE, "continuous": REVOLUTE, "prismatic": PRISMATIC}


def robot_from_urdf(xml, base=None, tip=None, source="URDF string"):
    """Robot of the chain from link ``base`` to link ``tip`` of a URDF document (XML text)."""
    root = _parse(xml, source)
    links = _named(root, "link", source)
    joints = _named(root, "joint", source)
    parent_joint = _tree(links, joints, source)  # child link -> the joint element above it
    base, tip = _ends(links, parent_joint, base, tip, source)
    path = _path(parent_joint, base, tip, source)

    actuated, frames, k, T = [], {base: (0, np.eye(4))}, 0, np.eye(4)
    for j in path:
        name, child = j.get("name"), j.find("child").get("link")
        where = f"{source}: joint {name!r}"
        jtype = j.get("type")
        if jtype != "fixed" and jtype not in _ACTUATED:
            raise VelkinError(f"{where}: type {jtype!r} is not supported on the chain (revolute, continuous, prismatic, fixed)")
        if j.find("mimic") is not None:
            raise VelkinError(f"{where}: mimic joints are not supported on the chain {base!r} -> {tip!r}")
        T = T @ _origin(j, where)
        if jtype != "fixed":
            axis = _floats(_attr(j, "axis", "xyz", "1 0 0"), 3, f"{where} <axis xyz>")  # Robot normalises it, refuses zero
            actuated.append((name, _ACTUATED[jtype], T, axis, child, _limits(j, jtype, where)))
            k, T = k + 1, np.eye(4)
        frames[child] = (k, T)
    if not actuated:
        raise VelkinError(f"{source}: the chain {base!r} -> {tip!r} has no actuated joint")

    children = _children(joints, set(path))
    branches = _branches(links, children, frames, len(actuated), source)
    inertials = branches.inertials(branches.positions)
    model_joints = [
        Joint(name, jtype, origin=A, axis=axis, link=child, limits=limits, inertial=inertial)
        for (name, jtype, A, axis, child, limits), inertial in zip(actuated, inertials)
    ]
    frames = {**_fixed_frames(children, frames, source), **frames}
    return Robot(root.get("name", "robot"), model_joints, tool=frames[tip][1], base=base, tip=tip, frames=frames, branches=branches)


def _children(joints, on_chain):
    """parent link -> the joint elements off the chain below it, in document order."""
    children = {}
    for j in joints.values():
        if j not in on_chain:
            children.setdefault(j.find("parent").get("link"), []).append(j)
    return children


def _fixed_frames(children, frames, source):
    """Links off the chain held by fixed joints alone to a chain link or the base (a camera, a sensor, a flange beside
    the tool), as named frames: name -> (k, T_k,link), like the chain's own (``frames``)."""
    found = {}

    def walk(link, k, T):
        for j in children.get(link, []):
            if j.get("type") == "fixed":
                child = j.find("child").get("link")
                found[child] = (k, T @ _origin(j, f"{source}: joint {j.get('name')!r}"))
                walk(child, *found[child])

    for link, (k, T) in frames.items():
        walk(link, k, T)
    return found


def _branches(links, children, frames, n, source):
    """The Branches of the chain: every link's body carried by chain link k >= 1 (``frames``: chain link ->
    (k, T_k,link); ``children``: the joints off the chain below each link) with the movable joints off the chain
    it hangs from, walked depth first in document order."""
    branch_joints, bodies = [], []

    def carry(link, k, moving, T):
        inertial = _inertial(links[link], f"{source}: link {link!r}")
        if inertial is not None:
            bodies.append(CarriedBody(k, moving, T, inertial))
        for j in children.get(link, []):
            name, child = j.get("name"), j.find("child").get("link")
            where = f"{source}: joint {name!r}"
            T_child = T @ _origin(j, where)
            if j.get("type") in _ACTUATED:
                axis = _floats(_attr(j, "axis", "xyz", "1 0 0"), 3, f"{where} <axis xyz>")
                norm = np.linalg.norm(axis)
                if norm < 1e-12:
                    raise VelkinError(f"{where} <axis xyz>: expected a non-zero 3-vector, got {axis.tolist()}")
                branch_joints.append(BranchJoint(name, _ACTUATED[j.get("type")], moving, T_child, axis / norm, _mimic(j, where)))
                carry(child, k, len(branch_joints) - 1, np.eye(4))
            else:  # fixed; floating and planar held at their origin
                carry(child, k, moving, T_child)

    for link, (k, T) in frames.items():
        if k > 0:
            carry(link, k, None, T)
    return Branches(n, branch_joints, bodies)


def _mimic(j, where):
    """<mimic joint multiplier offset> as (leader, multiplier, offset) (defaults 1, 0), or None."""
    e = j.find("mimic")
    if e is None:
        return None
    leader = e.get("joint")
    if not leader:
        raise VelkinError(f"{where} <mimic>: missing attribute 'joint'")
    return leader, _number(e, "multiplier", f"{where} <mimic>", 1.0), _number(e, "offset", f"{where} <mimic>", 0.0)


def _parse(xml, source):
    """The <robot> element; documents with a DTD or entity declarations are refused before parsing."""
    if not isinstance(xml, str):
        raise VelkinError(f"{source}: expected URDF XML text, got {type(xml).__name__}")
    upper = xml.upper()  # DOCTYPE is case-sensitive in XML; refusing any case costs nothing
    if "<!DOCTYPE" in upper or "<!ENTITY" in upper:
        raise VelkinError(f"{source}: DTDs and entity declarations (<!DOCTYPE, <!ENTITY) are refused")
    try:
        root = ET.fromstring(xml.lstrip())  # expat refuses blank lines before <?xml ...?>
    except ET.ParseError as e:
        raise VelkinError(f"{source}: malformed XML: {e}") from None
    if root.tag != "robot":
        raise VelkinError(f"{source}: the root element is <{root.tag}>, expected <robot>")
    return root


def _named(root, tag, source):
    """Direct <link>/<joint> children by name; a missing or repeated name is an error."""
    out = {}
    for e in root.findall(tag):
        name = e.get("name")
        if not name:
            raise VelkinError(f"{source}: a <{tag}> has no name attribute")
        if name in out:
            raise VelkinError(f"{source}: {tag} {name!r} is defined twice")
        out[name] = e
    return out


def _tree(links, joints, source):
    """Check the link graph is one tree (one root, no loop); return child link -> parent joint."""
    if not links:
        raise VelkinError(f"{source}: the URDF has no <link>")
    parent_joint = {}
    for name, j in joints.items():
        for end in ("parent", "child"):
            e = j.find(end)
            link = None if e is None else e.get("link")
            if link is None:
                raise VelkinError(f"{source}: joint {name!r} has no <{end} link=...>")
            if link not in links:
                raise VelkinError(f"{source}: joint {name!r}: {end} link {link!r} is not defined")
        child = j.find("child").get("link")
        if child in parent_joint:
            raise VelkinError(f"{source}: link {child!r} is the child of two joints, {parent_joint[child].get('name')!r} and {name!r}")
        parent_joint[child] = j
    roots = sorted(set(links) - set(parent_joint))
    if len(roots) > 1:
        raise VelkinError(f"{source}: several root links {roots}; a URDF must be one tree")
    reached = set(roots)
    frontier = list(roots)
    children = {}
    for child, j in parent_joint.items():
        children.setdefault(j.find("parent").get("link"), []).append(child)
    while frontier:
        new = children.get(frontier.pop(), [])
        reached.update(new)
        frontier.extend(new)
    if reached != set(links):
        raise VelkinError(f"{source}: the joints form a loop through links {sorted(set(links) - reached)}")
    return parent_joint


def _ancestors(parent_joint, link):
    """[link, its parent, ..., the root]."""
    out = [link]
    while out[-1] in parent_joint:
        out.append(parent_joint[out[-1]].find("parent").get("link"))
    return out


def _ends(links, parent_joint, base, tip, source):
    """base (default: the root) and tip (default: the only leaf below base), checked to exist."""
    for what, name in (("base", base), ("tip", tip)):
        if name is not None and name not in links:
            raise VelkinError(f"{source}: {what} link {name!r} is not in the URDF; links: {sorted(links)}")
    if base is None:
        base = next(L for L in links if L not in parent_joint)
    if tip is None:
        parents = {j.find("parent").get("link") for j in parent_joint.values()}
        leaves = sorted(L for L in links if L not in parents and L != base and base in _ancestors(parent_joint, L))
        if len(leaves) != 1:
            raise VelkinError(f"{source}: cannot choose the tip: the links below {base!r} have leaves {leaves}; pass tip=")
        tip = leaves[0]
    return base, tip


def _path(parent_joint, base, tip, source):
    """The joints from base down to tip."""
    if base == tip:
        raise VelkinError(f"{source}: base and tip are the same link {base!r}")
    up = _ancestors(parent_joint, tip)
    if base not in up:
        if tip in _ancestors(parent_joint, base):
            raise VelkinError(f"{source}: tip {tip!r} is above base {base!r}; chains that go up the tree are not supported")
        raise VelkinError(f"{source}: base {base!r} and tip {tip!r} are not connected by a chain down the tree ({tip!r} descends from {up[1:]})")
    return [parent_joint[L] for L in reversed(up[: up.index(base)])]


def _attr(elem, child, attr, default):
    e = elem.find(child)
    return default if e is None else e.get(attr, default)


def _floats(text, n, what):
    """n finite numbers from a whitespace-separated attribute."""
    try:
        v = np.array([float(x) for x in text.split()])
    except ValueError:
        v = None
    if v is None or v.shape != (n,) or not np.all(np.isfinite(v)):
        raise VelkinError(f"{what}: expected {n} finite numbers, got {text!r}")
    return v


def _number(elem, attr, what, default=None):
    """One finite number from an attribute; absent -> default (an error if there is none)."""
    text = elem.get(attr)
    if text is None:
        if default is None:
            raise VelkinError(f"{what}: missing attribute {attr!r}")
        return default
    return float(_floats(text, 1, f"{what} {attr}")[0])


def _origin(elem, where):
    """<origin xyz rpy> (defaults zero) as a 4x4 transform."""
    return xyz_rpy(
        _floats(_attr(elem, "origin", "xyz", "0 0 0"), 3, f"{where} <origin xyz>"),
        _floats(_attr(elem, "origin", "rpy", "0 0 0"), 3, f"{where} <origin rpy>"),
    )


def _limits(j, jtype, where):
    """<limit lower upper velocity effort>: lower and upper default to 0 (URDF); an absent <limit>,
    velocity or effort is unbounded; continuous joints have no position limits."""
    e = j.find("limit")
    if e is None:
        return Limits()
    what = f"{where} <limit>"
    if jtype == "continuous":
        lower, upper = -math.inf, math.inf
    else:
        lower, upper = _number(e, "lower", what, 0.0), _number(e, "upper", what, 0.0)
    return Limits(lower, upper, _number(e, "velocity", what, math.inf), _number(e, "effort", what, math.inf))


def _inertial(link, where):
    """<inertial> of a link: mass, COM and inertia about the COM, both in the link frame.

    The <inertia> tensor is given in the axes of the inertial <origin> (rotation R): I_link = R I R^T.
    """
    e = link.find("inertial")
    if e is None:
        return None
    mass_e, inertia_e = e.find("mass"), e.find("inertia")
    if mass_e is None or inertia_e is None:
        raise VelkinError(f"{where}: <inertial> needs <mass> and <inertia>")
    mass = _number(mass_e, "value", f"{where} <mass>")
    if mass < 0:
        raise VelkinError(f"{where} <mass>: value must be >= 0, got {mass}")
    c = {k: _number(inertia_e, k, f"{where} <inertia>") for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    I = np.array([[c["ixx"], c["ixy"], c["ixz"]], [c["ixy"], c["iyy"], c["iyz"]], [c["ixz"], c["iyz"], c["izz"]]])
    T = _origin(e, where + " <inertial>")
    return Inertial(mass=mass, com=T[:3, 3], inertia=rotate_inertia(T[:3, :3], I))

