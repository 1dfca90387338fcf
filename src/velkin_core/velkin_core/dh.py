"""Denavit-Hartenberg tables (standard and modified) and the DH YAML schema (README, "DH YAML").

Standard (Spong eq. 3.10): T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
Modified (Craig eq. 3.6):  T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i); row i holds
(alpha_{i-1}, a_{i-1}, d_i, theta_i). Revolute: theta_i = q_i + theta; prismatic: d_i = q_i + d.
"""

import math

import numpy as np

from .errors import VelkinError
from .model import PRISMATIC, REVOLUTE, Inertial, Joint, Limits, Robot
from .se3 import rot_x, rot_z, transform, xyz_rpy

CONVENTIONS = ("standard", "modified")
_DH_FIELDS = ("a", "alpha", "d", "theta")


def dh_standard(a, alpha, d, theta):
    """Spong eq. 3.10: A_i = Rz(theta) Tz(d) Tx(a) Rx(alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0.0, sa, ca, d], [0, 0, 0, 1.0]])


def dh_modified(alpha, a, d, theta):
    """Craig eq. 3.6: T_{i-1,i} = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)."""
    return transform(rot_x(alpha), [a, 0.0, 0.0]) @ transform(rot_z(theta), [0.0, 0.0, d])


def dh_joint(row, convention, index=0):
    """One DH row (dict with name, type, a, alpha, d, theta; optional limits, mass, com, inertia) -> Joint.

    The fixed part is the row evaluated at q = 0; the motion is about/along the z axis of the joint
    frame, which comes first (standard: A = I) or last (modified: B = I).
    """
    if not isinstance(row, dict):
        raise VelkinError(f"joints[{index}]: expected a mapping, got {row!r}")
    name = row.get("name", f"joint{index + 1}")
    where = f"joint {name!r} (joints[{index}])"
    jtype = row.get("type", REVOLUTE)
    if jtype not in (REVOLUTE, PRISMATIC):
        raise VelkinError(f"{where}: type {jtype!r} is not revolute or prismatic")
    p = {}
    for f in _DH_FIELDS:
        if f not in row:
            raise VelkinError(f"{where}: missing field {f!r}")
        p[f] = _number(row[f], f"{where} field {f!r}")
    if convention == "standard":
        origin, offset = np.eye(4), dh_standard(p["a"], p["alpha"], p["d"], p["theta"])
    elif convention == "modified":
        origin, offset = dh_modified(p["alpha"], p["a"], p["d"], p["theta"]), np.eye(4)
    else:
        raise VelkinError(f"convention: {convention!r} is not one of {list(CONVENTIONS)}")
    return Joint(
        name=name,
        type=jtype,
        origin=origin,
        axis=np.array([0.0, 0.0, 1.0]),
        offset=offset,
        link=row.get("link", f"link{index + 1}"),
        limits=_limits(row.get("limits"), where),
        inertial=_inertial(row, where),
    )


def robot_from_dh(doc, source="DH table"):
    """Robot from a parsed DH YAML document (a dict; schema in the README)."""
    if not isinstance(doc, dict):
        raise VelkinError(f"{source}: expected a mapping at the top level, got {type(doc).__name__}")
    rows = doc.get("joints")
    if not isinstance(rows, list) or not rows:
        raise VelkinError(f"{source}: field 'joints' must be a non-empty list")
    convention = doc.get("convention", "standard")
    if convention not in CONVENTIONS:
        raise VelkinError(f"{source}: convention {convention!r} is not one of {list(CONVENTIONS)}")
    joints = [dh_joint(r, convention, i) for i, r in enumerate(rows)]
    tool = None
    if doc.get("tool") is not None:
        t = doc["tool"]
        if not isinstance(t, dict):
            raise VelkinError(f"{source}: field 'tool' must be a mapping with xyz and rpy")
        tool = xyz_rpy(_vector(t.get("xyz", [0, 0, 0]), 3, "tool.xyz"), _vector(t.get("rpy", [0, 0, 0]), 3, "tool.rpy"))
    base, tip = doc.get("base", "base_link"), doc.get("tip", "tool0")
    links = {base: 0, **{j.link: i for i, j in enumerate(joints, start=1)}}
    frames = _frames(doc.get("frames"), links, tip, source)
    return Robot(doc.get("name", "robot"), joints, tool=tool, base=base, tip=tip, frames=frames)


def _frames(spec, links, tip, source):
    """The optional ``frames`` mapping, name -> {link, xyz, rpy}: a frame fixed to a link frame (``links``: name ->
    index; the base is 0) at the transform xyz_rpy(xyz, rpy) from it. Robot.frames entries (index, 4x4)."""
    if spec is None:
        return {}
    if not isinstance(spec, dict):
        raise VelkinError(f"{source}: field 'frames' must be a mapping of frame name to {{link, xyz, rpy}}, got {spec!r}")
    out = {}
    for name, f in spec.items():
        where = f"{source}: frames.{name}"
        if name in links or name == tip:
            raise VelkinError(f"{where}: the name is already a link of the chain or its tip")
        if not isinstance(f, dict) or f.get("link") not in links or set(f) - {"link", "xyz", "rpy"}:
            raise VelkinError(f"{where}: expected {{link: one of {sorted(links)}, xyz: [3 numbers], rpy: [3 numbers]}}, got {f!r}")
        T = xyz_rpy(_vector(f.get("xyz", [0, 0, 0]), 3, f"{where}.xyz"), _vector(f.get("rpy", [0, 0, 0]), 3, f"{where}.rpy"))
        out[name] = (links[f["link"]], T)
    return out


def _number(x, what):
    """A finite float. Strings that read as numbers are accepted: YAML 1.1 reads ``1e-3`` as a string."""
    if isinstance(x, str):
        try:
            x = float(x)
        except ValueError:
            raise VelkinError(f"{what}: expected a number, got {x!r}") from None
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise VelkinError(f"{what}: expected a number, got {x!r}")
    if not math.isfinite(x):
        raise VelkinError(f"{what}: expected a finite number, got {x!r}")
    return float(x)


def _vector(x, n, what):
    if not isinstance(x, (list, tuple)) or len(x) != n:
        raise VelkinError(f"{what}: expected a list of {n} numbers, got {x!r}")
    return np.array([_number(v, what) for v in x])


def _limits(lim, where):
    if lim is None:
        return Limits()
    if not isinstance(lim, dict):
        raise VelkinError(f"{where} field 'limits': expected a mapping, got {lim!r}")
    unknown = set(lim) - {"lower", "upper", "velocity", "effort"}
    if unknown:
        raise VelkinError(f"{where} field 'limits': unknown keys {sorted(unknown)}")
    kw = {k: float(v) if isinstance(v, (int, float)) and math.isinf(v) else _number(v, f"{where} limits.{k}") for k, v in lim.items()}
    return Limits(**kw)


def _inertial(row, where):
    if "mass" not in row:
        return None
    mass = _number(row["mass"], f"{where} field 'mass'")
    if mass < 0:
        raise VelkinError(f"{where} field 'mass': must be >= 0, got {mass}")
    com = _vector(row.get("com", [0, 0, 0]), 3, f"{where} field 'com'")
    ixx, iyy, izz, ixy, ixz, iyz = _vector(row.get("inertia", [0] * 6), 6, f"{where} field 'inertia'")
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return Inertial(mass=mass, com=com, inertia=inertia)
