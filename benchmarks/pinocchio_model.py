"""Pinocchio models of velkin robots, for the benchmarks' baselines (Pinocchio is an oracle, never a dependency).

Pinocchio's joint i sits at B_{i-1} A_i in its parent joint's frame (velkin_core.model's A, B); the
tool is an operational frame at B_n tool. Link inertias, when the robot has them, are appended to
their joints (expressed at B_i, the link frame seen from the moved joint frame).
"""

import numpy as np


def pinocchio_model(robot):
    """(pin module, model, data, tool frame id) for ``robot``, or None when pinocchio is not importable."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.Model()
    parent, previous = 0, np.eye(4)
    for j in robot.joints:
        placement = previous @ j.origin
        motion = pin.JointModelRevoluteUnaligned(j.axis) if j.type == "revolute" else pin.JointModelPrismaticUnaligned(j.axis)
        parent = model.addJoint(parent, motion, pin.SE3(placement[:3, :3], placement[:3, 3]), j.name)
        if j.inertial is not None:
            link = pin.SE3(j.offset[:3, :3], j.offset[:3, 3])
            body = pin.Inertia(j.inertial.mass, np.asarray(j.inertial.com, float), np.asarray(j.inertial.inertia, float))
            model.appendBodyToJoint(parent, link.act(body), pin.SE3.Identity())
        previous = j.offset
    tool = previous @ robot.tool
    frame = model.addFrame(pin.Frame("tool", parent, pin.SE3(tool[:3, :3], tool[:3, 3]), pin.FrameType.OP_FRAME))
    return pin, model, model.createData(), frame
