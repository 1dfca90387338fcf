import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from velkin_core import jacobian, load_robot
from velkin_core.errors import VelkinError

from velkin_msgs_adapters.arrays import (
    jacobian_to_multiarray,
    multiarray_to_jacobian,
    multiarray_to_velocities,
    velocities_to_multiarray,
)


def test_jacobian_layout_is_row_major_rows_then_cols():
    robot = load_robot("ur5e")
    J = jacobian(robot, np.linspace(-1, 1, robot.n))
    msg = jacobian_to_multiarray(J)
    dims = [(d.label, d.size, d.stride) for d in msg.layout.dim]
    assert dims == [("rows", 6, 6 * robot.n), ("cols", robot.n, robot.n)]
    assert msg.layout.data_offset == 0
    assert msg.data[robot.n * 2 + 3] == J[2, 3]
    np.testing.assert_array_equal(multiarray_to_jacobian(msg), J)


@given(st.integers(1, 7), st.integers(1, 8), st.integers(0, 3), st.integers(0, 2))
def test_inverse_honours_offset_and_row_padding(m, n, offset, pad):
    J = np.arange(m * n, dtype=float).reshape(m, n) + 0.5
    stride = n + pad
    data = np.full(offset + m * stride, -1.0)
    for i in range(m):
        data[offset + i * stride: offset + i * stride + n] = J[i]
    msg = Float64MultiArray(data=data.tolist())
    msg.layout.dim = [MultiArrayDimension(label="rows", size=m, stride=m * stride),
                      MultiArrayDimension(label="cols", size=n, stride=stride)]
    msg.layout.data_offset = offset
    np.testing.assert_array_equal(multiarray_to_jacobian(msg), J)


def test_bad_layouts_raise():
    msg = jacobian_to_multiarray(np.ones((6, 3)))
    msg.data = msg.data[:-1]
    with pytest.raises(VelkinError, match="needs 18 values, data has 17"):
        multiarray_to_jacobian(msg)
    msg.layout.dim = msg.layout.dim[:1]
    with pytest.raises(VelkinError, match="2 entries"):
        multiarray_to_jacobian(msg)
    with pytest.raises(VelkinError, match=r"element \(1, 2\) is nan"):
        J = np.zeros((6, 3))
        J[1, 2] = np.nan
        jacobian_to_multiarray(J)


def test_velocities_for_a_forward_command_controller():
    msg = velocities_to_multiarray([0.1, -0.2, 0.3])
    assert list(msg.data) == [0.1, -0.2, 0.3] and len(msg.layout.dim) == 0
    np.testing.assert_array_equal(multiarray_to_velocities(msg, 3), [0.1, -0.2, 0.3])
    with pytest.raises(VelkinError, match="expected 4 values, got 3"):
        multiarray_to_velocities(msg, 4)
    with pytest.raises(VelkinError, match="element 1 is nan"):
        velocities_to_multiarray([0.0, np.nan])
    # Positions and efforts for the other forward command controllers: the errors name what they are.
    with pytest.raises(VelkinError, match="^effort command: expected 4 values, got 3"):
        multiarray_to_velocities(msg, 4, what="effort command")
    with pytest.raises(VelkinError, match="^efforts: element 0 is inf"):
        velocities_to_multiarray([np.inf], what="efforts")
