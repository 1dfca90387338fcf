"""std_msgs/Float64MultiArray: Jacobians (row-major, 2-D layout) and joint velocity commands.

Jacobian layout (std_msgs/MultiArrayLayout convention, element (i, j) at
``data_offset + dim[1].stride * i + j``)::

    dim = [{label: "rows", size: m, stride: m * n}, {label: "cols", size: n, stride: n}]

Joint velocities (positions, efforts) are sent as ros2_control's forward command controllers
(JointGroupVelocityController, JointGroupPositionController, JointGroupEffortController) take them: one
value per joint in ``data``, empty layout.
"""

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from velkin_core.errors import VelkinError


def _finite_matrix(J, what):
    J = np.asarray(J, dtype=float)
    if J.ndim != 2 or 0 in J.shape:
        raise VelkinError(f"{what}: expected a non-empty 2-D matrix, got shape {J.shape}")
    bad = np.argwhere(~np.isfinite(J))
    if len(bad):
        i, j = bad[0]
        raise VelkinError(f"{what}: element ({i}, {j}) is {J[i, j]}")
    return J


def jacobian_to_multiarray(J):
    """Float64MultiArray of an m x n Jacobian, row-major with "rows"/"cols" dimensions."""
    J = _finite_matrix(J, "jacobian")
    m, n = J.shape
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="rows", size=m, stride=m * n),
        MultiArrayDimension(label="cols", size=n, stride=n),
    ]
    msg.layout.data_offset = 0
    msg.data = J.ravel().tolist()
    return msg


def multiarray_to_jacobian(msg):
    """The m x n matrix of a 2-D Float64MultiArray (inverse of jacobian_to_multiarray).

    Honours data_offset and a row stride dim[1].stride >= cols; layouts that do not describe a 2-D
    array inside ``data`` raise VelkinError.
    """
    dims = msg.layout.dim
    if len(dims) != 2:
        raise VelkinError(f"jacobian: layout.dim must have 2 entries (rows, cols), got {len(dims)}")
    m, n = dims[0].size, dims[1].size
    row_stride, offset = dims[1].stride, msg.layout.data_offset
    if m == 0 or n == 0:
        raise VelkinError(f"jacobian: layout sizes must be non-zero, got rows={m} cols={n}")
    if row_stride < n:
        raise VelkinError(f"jacobian: layout.dim[1].stride {row_stride} is smaller than cols {n}")
    data = np.asarray(msg.data, dtype=float)
    needed = offset + row_stride * (m - 1) + n
    if len(data) < needed:
        raise VelkinError(
            f"jacobian: layout rows={m} cols={n} stride={row_stride} offset={offset} needs {needed} values, data has {len(data)}"
        )
    rows = offset + row_stride * np.arange(m)[:, None] + np.arange(n)
    return _finite_matrix(data[rows], "jacobian")


def velocities_to_multiarray(qdot, what="velocities"):
    """Float64MultiArray with one velocity (or, ``what``, position or effort) per joint (chain order) and an
    empty layout."""
    v = np.asarray(qdot, dtype=float)
    if v.ndim != 1 or v.size == 0:
        raise VelkinError(f"{what}: expected a non-empty 1-D vector, got shape {v.shape}")
    bad = ~np.isfinite(v)
    if bad.any():
        k = int(np.argmax(bad))
        raise VelkinError(f"{what}: element {k} is {v[k]}")
    return Float64MultiArray(data=v.tolist())


def multiarray_to_velocities(msg, n, what="velocities"):
    """The n joint velocities (or, ``what``, positions or efforts) in ``msg.data`` (any other length or a
    non-finite value raises)."""
    v = np.asarray(msg.data, dtype=float)
    if v.shape != (n,):
        raise VelkinError(f"{what}: expected {n} values, got {len(v)}")
    bad = ~np.isfinite(v)
    if bad.any():
        k = int(np.argmax(bad))
        raise VelkinError(f"{what}: element {k} is {v[k]}")
    return v
