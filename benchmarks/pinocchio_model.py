"""Pinocchio's model of a velkin robot, for the benchmarks' baselines (Pinocchio is an oracle, never a dependency)."""

import numpy as np
import pinocchio as pin


def pinocchio_model(robot):
    """Pinocchio's model of velkin's chain: joint i at B_i-1 A_i in its parent joint's frame (model.py's A, B), the link
    inertia (when the robot has one) moved by B_i into the joint frame, the tool an operational frame ``tool`` at B_n tool."""
    model = pin.Model()
    parent, previous = 0, np.eye(4)
    for j in robot.joints:
        placement = previous @ j.origin
        motion = pin.JointModelRevoluteUnaligned(j.axis) if j.type == "revolute" else pin.JointModelPrismaticUnaligned(j.axis)
        parent = model.addJoint(parent, motion, pin.SE3(placement[:3, :3], placement[:3, 3]), j.name)
        if j.inertial is not None:
            B = pin.SE3(j.offset[:3, :3], j.offset[:3, 3])
            model.appendBodyToJoint(parent, B.act(pin.Inertia(j.inertial.mass, j.inertial.com, j.inertial.inertia)), pin.SE3.Identity())
        previous = j.offset
    tool = previous @ robot.tool
    model.addFrame(pin.Frame("tool", parent, pin.SE3(tool[:3, :3], tool[:3, 3]), pin.FrameType.OP_FRAME))
    return model
