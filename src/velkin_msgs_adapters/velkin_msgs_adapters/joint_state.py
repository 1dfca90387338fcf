"""sensor_msgs/JointState <-> joint vectors in a model's chain order, matched by name.

Real robots publish joints in any order and add joints that are not on the chain (grippers, other
arms): those are ignored. Every chain joint must be present; position must have one value per name,
velocity and effort one per name or none at all.
"""

from functools import lru_cache

import numpy as np
from sensor_msgs.msg import JointState
from velkin_core.errors import VelkinError

from .time import as_time_msg

FIELDS = ("position", "velocity", "effort")


@lru_cache(maxsize=64)
def name_index(msg_names, joint_names):
    """Indices into ``msg_names`` of each of ``joint_names`` (tuples); missing or duplicate names raise."""
    index = {}
    for i, name in enumerate(msg_names):
        if name in index:
            raise VelkinError(f"JointState: joint name {name!r} appears more than once in name {list(msg_names)}")
        index[name] = i
    missing = [j for j in joint_names if j not in index]
    if missing:
        raise VelkinError(f"JointState: missing chain joint(s) {missing}; message has {list(msg_names)}")
    return np.array([index[j] for j in joint_names], dtype=np.intp)


def joint_state_to_arrays(msg, joint_names):
    """(q, qdot or None, effort or None) as float arrays in ``joint_names`` order.

    qdot/effort are None when the message leaves them empty. Wrong lengths, missing joints and
    non-finite values of chain joints raise VelkinError naming the joint and field.
    """
    names = tuple(msg.name)
    idx = name_index(names, tuple(joint_names))
    out = []
    for field in FIELDS:
        values = getattr(msg, field)
        if len(values) == 0 and field != "position":
            out.append(None)
            continue
        if len(values) != len(names):
            raise VelkinError(
                f"JointState: {field} has {len(values)} values for {len(names)} names"
                + ("" if field == "position" else " (it must have one per name or be empty)")
            )
        v = np.asarray(values, dtype=float)[idx]
        bad = ~np.isfinite(v)
        if bad.any():
            k = int(np.argmax(bad))
            raise VelkinError(f"JointState: {field} of joint {joint_names[k]!r} is {v[k]}")
        out.append(v)
    return tuple(out)


def joint_jog_to_velocities(msg, joint_names):
    """(velocity (n,) in ``joint_names`` order, zero for the joints the message does not name; the named chain indices)
    of a jog: a JointState naming any subset of the chain's joints, with one velocity per name (position and
    effort are ignored). No names, names off the chain, duplicates, wrong lengths and NaN/inf raise VelkinError."""
    names = list(msg.name)
    velocities = msg.velocity
    if not names:
        raise VelkinError(f"joint jog: name is empty; expected joints of {list(joint_names)}")
    if len(velocities) != len(names):
        raise VelkinError(f"joint jog: velocity has {len(velocities)} values for {len(names)} names {names}")
    index = {j: i for i, j in enumerate(joint_names)}
    unknown = [j for j in names if j not in index]
    if unknown:
        raise VelkinError(f"joint jog: joint(s) {unknown} are not on the chain {list(joint_names)}")
    if len(set(names)) != len(names):
        raise VelkinError(f"joint jog: a joint name appears more than once in {names}")
    v = np.asarray(velocities, dtype=float)
    bad = ~np.isfinite(v)
    if bad.any():
        k = int(np.argmax(bad))
        raise VelkinError(f"joint jog: velocity of joint {names[k]!r} is {v[k]}")
    named = np.array([index[j] for j in names], dtype=np.intp)
    out = np.zeros(len(joint_names))
    out[named] = v
    return out, named


def _checked(values, field, joint_names):
    v = np.asarray(values, dtype=float)
    if v.shape != (len(joint_names),):
        raise VelkinError(f"{field}: expected {len(joint_names)} values for joints {list(joint_names)}, got shape {v.shape}")
    bad = ~np.isfinite(v)
    if bad.any():
        k = int(np.argmax(bad))
        raise VelkinError(f"{field}: value of joint {joint_names[k]!r} is {v[k]}")
    return v.tolist()


def arrays_to_joint_state(joint_names, q, qdot=None, effort=None, stamp=None, frame_id=""):
    """A JointState with ``joint_names`` and the given vectors (None leaves a field empty).

    Non-finite values raise VelkinError: a JointState built here never carries NaN.
    """
    joint_names = list(joint_names)
    msg = JointState()
    msg.header.stamp = as_time_msg(stamp)
    msg.header.frame_id = frame_id
    msg.name = joint_names
    for field, values in zip(FIELDS, (q, qdot, effort)):
        if values is not None:
            setattr(msg, field, _checked(values, field, joint_names))
    return msg
