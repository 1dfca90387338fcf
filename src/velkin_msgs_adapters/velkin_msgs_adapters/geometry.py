"""geometry_msgs <-> numpy: twists and wrenches as 6-vectors, poses and transforms as 4x4 matrices.

A twist is [vx vy vz wx wy wz] (linear; angular) and a wrench [fx fy fz tx ty tz] (force; torque),
the velkin_core order. Incoming values must be finite; quaternions must have unit length within
1% (squared norm in [0.99, 1.01]) and are then normalised.
"""

import math

import numpy as np
from geometry_msgs.msg import (
    Point,
    Pose,
    PoseStamped,
    Quaternion,
    Transform,
    Twist,
    TwistStamped,
    Vector3,
    Wrench,
    WrenchStamped,
)
from velkin_core.errors import VelkinError
from velkin_core.checks import rigid_transform
from velkin_core.se3 import rot_to_quat, transform

from .time import as_time_msg


def _finite(values, labels):
    """values as a float array; the first non-finite one raises VelkinError naming its label."""
    v = np.array(values, dtype=float)
    bad = ~np.isfinite(v)
    if bad.any():
        k = int(np.argmax(bad))
        raise VelkinError(f"{labels[k]} is {v[k]}")
    return v


def _pair_to_array(a, b, labels):
    values = (a.x, a.y, a.z, b.x, b.y, b.z)
    if math.isfinite(sum(values)):  # a finite sum has finite terms; else _finite finds the culprit (or an overflow)
        return np.array(values)
    return _finite(values, labels)


def _six(xi, what):
    v = np.asarray(xi, dtype=float)
    if v.shape != (6,):
        raise VelkinError(f"{what}: expected a 6-vector, got shape {v.shape}")
    return _finite(v, [f"{what}[{i}]" for i in range(6)])


_TWIST = tuple(f"twist.{a}.{c}" for a in ("linear", "angular") for c in "xyz")
_WRENCH = tuple(f"wrench.{a}.{c}" for a in ("force", "torque") for c in "xyz")


def twist_to_array(msg):
    """[linear; angular] of a geometry_msgs/Twist."""
    return _pair_to_array(msg.linear, msg.angular, _TWIST)


def twist_stamped_to_array(msg):
    """(6-vector, header.frame_id) of a geometry_msgs/TwistStamped."""
    return _pair_to_array(msg.twist.linear, msg.twist.angular, _TWIST), msg.header.frame_id


def array_to_twist(xi):
    """geometry_msgs/Twist of a 6-vector [linear; angular]."""
    v = _six(xi, "twist").tolist()
    return Twist(linear=Vector3(x=v[0], y=v[1], z=v[2]), angular=Vector3(x=v[3], y=v[4], z=v[5]))


def array_to_twist_stamped(xi, frame_id, stamp=None):
    """geometry_msgs/TwistStamped of a 6-vector in ``frame_id`` (stamp: see time.as_time_msg)."""
    msg = TwistStamped(twist=array_to_twist(xi))
    msg.header.frame_id = frame_id
    msg.header.stamp = as_time_msg(stamp)
    return msg


def wrench_to_array(msg):
    """[force; torque] of a geometry_msgs/Wrench."""
    return _pair_to_array(msg.force, msg.torque, _WRENCH)


def wrench_stamped_to_array(msg):
    """(6-vector, header.frame_id) of a geometry_msgs/WrenchStamped."""
    return _pair_to_array(msg.wrench.force, msg.wrench.torque, _WRENCH), msg.header.frame_id


def array_to_wrench(F):
    """geometry_msgs/Wrench of a 6-vector [force; torque]."""
    v = _six(F, "wrench").tolist()
    return Wrench(force=Vector3(x=v[0], y=v[1], z=v[2]), torque=Vector3(x=v[3], y=v[4], z=v[5]))


def array_to_wrench_stamped(F, frame_id, stamp=None):
    """geometry_msgs/WrenchStamped of a 6-vector in ``frame_id``."""
    msg = WrenchStamped(wrench=array_to_wrench(F))
    msg.header.frame_id = frame_id
    msg.header.stamp = as_time_msg(stamp)
    return msg


def quaternion_to_rotation(q, what="orientation"):
    """3x3 rotation of a geometry_msgs/Quaternion (x, y, z, w); non-unit ones (beyond 1%) raise."""
    x, y, z, w = _finite((q.x, q.y, q.z, q.w), [f"{what}.{c}" for c in "xyzw"])
    n2 = x * x + y * y + z * z + w * w
    if abs(n2 - 1.0) > 0.01:
        raise VelkinError(f"{what}: quaternion ({x}, {y}, {z}, {w}) is not unit length (norm {math.sqrt(n2):.6g})")
    s = 2.0 / n2
    return np.array(
        [
            [1.0 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1.0 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1.0 - s * (x * x + y * y)],
        ]
    )


def _rigid(T, what):
    """T checked as a rigid transform (to float32-ish message precision) and its rotation as a Quaternion."""
    T = rigid_transform(T, what, atol=1e-6)
    return T, Quaternion(**dict(zip("xyzw", rot_to_quat(T[:3, :3]).tolist())))


def pose_to_matrix(msg):
    """4x4 of a geometry_msgs/Pose."""
    p = msg.position
    return transform(quaternion_to_rotation(msg.orientation, "pose.orientation"),
                     _finite((p.x, p.y, p.z), ["pose.position.x", "pose.position.y", "pose.position.z"]))


def pose_stamped_to_matrix(msg):
    """(4x4, header.frame_id) of a geometry_msgs/PoseStamped."""
    return pose_to_matrix(msg.pose), msg.header.frame_id


def matrix_to_pose(T):
    """geometry_msgs/Pose of a 4x4 rigid transform."""
    T, q = _rigid(T, "pose")
    x, y, z = T[:3, 3].tolist()
    return Pose(position=Point(x=x, y=y, z=z), orientation=q)


def matrix_to_pose_stamped(T, frame_id, stamp=None):
    """geometry_msgs/PoseStamped of a 4x4 in ``frame_id``."""
    msg = PoseStamped(pose=matrix_to_pose(T))
    msg.header.frame_id = frame_id
    msg.header.stamp = as_time_msg(stamp)
    return msg


def transform_to_matrix(msg):
    """4x4 of a geometry_msgs/Transform."""
    t = msg.translation
    return transform(quaternion_to_rotation(msg.rotation, "transform.rotation"),
                     _finite((t.x, t.y, t.z), [f"transform.translation.{c}" for c in "xyz"]))


def matrix_to_transform(T):
    """geometry_msgs/Transform of a 4x4 rigid transform."""
    T, q = _rigid(T, "transform")
    x, y, z = T[:3, 3].tolist()
    return Transform(translation=Vector3(x=x, y=y, z=z), rotation=q)
