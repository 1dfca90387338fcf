"""Built-in robots as DH documents in the DH YAML schema (README, "DH YAML"). Angles in radians.

Sources:
- planar2r, planar3r: Spong, Hutchinson & Vidyasagar, Robot Modeling and Control (2006), Example 3.1
  (two-link planar arm), link lengths chosen as 1 m.
- scara: Spong Example 3.5 / Table 3.3 (a1 = 0.4 m, a2 = 0.3 m, d4 = 0.1 m chosen; Spong gives no numbers).
- stanford: Spong Example 3.6 / Table 3.4; d2 = 0.154 m, d6 = 0.263 m as in Paul (1981).
- elbow: Spong Example 3.4 (the three-link articulated / anthropomorphic arm); d1 = 0.5 m, a2 = a3 = 0.5 m chosen.
- puma560: standard DH of the PUMA 560 (Corke, Robotics, Vision and Control, after Armstrong, Khatib &
  Burdick 1986): a2 = 0.4318, a3 = 0.0203, d3 = 0.15005, d4 = 0.4318 m; joint ranges as listed there
  (no velocity or effort limits are given).
- ur5e: Universal Robots, "DH parameters for calculations of kinematics and dynamics" (UR5e);
  limits from the UR5e technical specification (+-360 deg, 180 deg/s; 150/150/150/28/28/28 N m). Besides
  its DH link frames link1..link6 it names the URDF's link frames (shoulder_link .. wrist_3_link, as in
  robots/ur5e.urdf); base_link and tool0 are the same frames in both.
- panda: Franka Emika, "Robot and interface specifications" (Craig convention, flange d = 0.107 m);
  joint, velocity and torque limits from the same page.

Inertial data (``mass`` kg, ``com`` m in the link frame, ``inertia`` [ixx, iyy, izz, ixy, ixz, iyz] kg m^2
about the centre of mass in link-frame axes; link frame i = the DH frame i of the table):
- planar2r: uniform thin rods, 1 kg and 1 m each: com at the middle of the link, [-0.5, 0, 0] in the
  (distal) DH frame; inertia m l^2 / 12 about the two axes across the rod, 0 along it. The arm moves in
  the base x-y plane: with the default gravity (-z) it carries no gravity load; pass gravity
  [0, -9.81, 0] for the vertical-plane arm of the textbook closed form (Spong sec. 7.4).
- puma560: Armstrong, Khatib & Burdick (1986), "The explicit dynamic model and inertial parameters of
  the PUMA 560 arm", as tabulated for these standard DH frames by Corke (Robotics Toolbox mdl_puma560).
  Only link 1's inertia about the joint-1 axis (y1) is identifiable and published (iyy = 0.35); its mass
  is given as 0 (its COM is on that axis) and ixx = izz = 0.175 satisfy the triangle inequality without
  changing any joint torque. Link 3's published tensor breaks the triangle inequality (0.066 + 0.0125
  < 0.086); it is kept as published. Motor inertias are not included.
- ur5e: masses and COMs from Universal Robots, "DH parameters for calculations of kinematics and
  dynamics" (UR5e); inertia tensors about the COM from Universal Robots' own ROS 2 description
  (Universal_Robots_ROS2_Description, config/ur5e/physical_parameters.yaml, "use full inertia
  matrix", 2024), in axes aligned with the DH frames (that file's ``rotation`` entries turn the URDF
  link frames onto them).
- panda: the feasible identified parameters of Gaz, Cognetti, Oliva, Robuffo Giordano & De Luca,
  "Dynamic identification of the Franka Emika Panda robot with retrieval of feasible parameters using
  penalty-based optimization", IEEE RA-L 4(4), 2019, as published in franka_ros
  (franka_description/robots/common/inertial.yaml); its link frames are the Craig DH frames.
"""

import math

PI = math.pi
H = PI / 2


def _rows(names, table, types=None, limits=None, inertials=None):
    rows = []
    for i, (a, alpha, d, theta) in enumerate(table):
        row = {"name": names[i], "type": (types or {}).get(i, "revolute"), "a": a, "alpha": alpha, "d": d, "theta": theta}
        if limits is not None:
            row["limits"] = limits[i]
        if inertials is not None:
            row["mass"], row["com"], row["inertia"] = inertials[i]
        rows.append(row)
    return rows


def _lim(lower, upper, velocity=math.inf, effort=math.inf):
    return {"lower": lower, "upper": upper, "velocity": velocity, "effort": effort}


def _deg_limits(ranges, velocity_deg, effort):
    r = math.radians
    return [_lim(r(lo), r(hi), r(v), e) for (lo, hi), v, e in zip(ranges, velocity_deg, effort)]


_UR5E_DH = [(0.0, H, 0.1625, 0.0), (-0.425, 0.0, 0.0, 0.0), (-0.3922, 0.0, 0.0, 0.0), (0.0, H, 0.1333, 0.0), (0.0, -H, 0.0997, 0.0), (0.0, 0.0, 0.0996, 0.0)]
_UR_LINKS = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]


def _ur_link_frames(table):
    """The UR description's link frames (robots/ur5e.urdf; a UR driver's frame_ids) on the DH links: URDF link i =
    DH frame i Rx(-alpha_i) Tx(-a_i), the inverse of the URDF's DH frame i = link i Tx(a_i) Rx(alpha_i)."""
    return {name: {"link": f"link{i}", "xyz": [-a, 0.0, 0.0], "rpy": [-alpha, 0.0, 0.0]} for i, (name, (a, alpha, _, _)) in enumerate(zip(_UR_LINKS, table), start=1)}


# (mass, com, [ixx, iyy, izz, ixy, ixz, iyz]) per link; sources in the module docstring.
_ROD = (1.0, [-0.5, 0.0, 0.0], [0.0, 1.0 / 12.0, 1.0 / 12.0, 0.0, 0.0, 0.0])
_PUMA560_INERTIALS = [
    (0.0, [0.0, 0.0, 0.0], [0.175, 0.35, 0.175, 0.0, 0.0, 0.0]),
    (17.4, [-0.3638, 0.006, 0.2275], [0.13, 0.524, 0.539, 0.0, 0.0, 0.0]),
    (4.8, [-0.0203, -0.0141, 0.070], [0.066, 0.086, 0.0125, 0.0, 0.0, 0.0]),
    (0.82, [0.0, 0.019, 0.0], [1.8e-3, 1.3e-3, 1.8e-3, 0.0, 0.0, 0.0]),
    (0.34, [0.0, 0.0, 0.0], [0.3e-3, 0.4e-3, 0.3e-3, 0.0, 0.0, 0.0]),
    (0.09, [0.0, 0.0, 0.032], [0.15e-3, 0.15e-3, 0.04e-3, 0.0, 0.0, 0.0]),
]
_UR5E_INERTIALS = [
    (3.761, [0.0, -0.02561, 0.00193], [0.00700210, 0.00648091, 0.00657286, 0.00000073, -0.00001053, 0.00049994]),
    (8.058, [0.2125, 0.0, 0.11336], [0.01505885, 0.33388086, 0.33247207, -0.00005400, 0.00000563, -0.00000181]),
    (2.846, [0.15, 0.0, 0.0265], [0.00399632, 0.07879254, 0.07848510, -0.00001365, 0.00137272, -0.00000660]),
    (1.37, [0.0, -0.0018, 0.01634], [0.00165491, 0.00135962, 0.00126279, -0.00000282, -0.00000438, 0.00010157]),
    (1.3, [0.0, 0.0018, 0.01634], [0.00135617, 0.00127827, 0.00096614, -0.00000274, 0.00000444, -0.00005048]),
    (0.365, [0.0, 0.0, -0.001159], [0.00018694, 0.00018908, 0.00025756, 0.00000006, -0.00000017, -0.00000092]),
]
_PANDA_INERTIALS = [
    (4.970684, [0.003875, 0.002081, -0.04762], [0.70337, 0.70661, 0.009117, -0.000139, 0.006772, 0.019169]),
    (0.646926, [-0.003141, -0.02872, 0.003495], [0.007962, 0.02811, 0.025995, -0.003925, 0.010254, 0.000704]),
    (3.228604, [0.027518, 0.039252, -0.066502], [0.037242, 0.036155, 0.01083, -0.004761, -0.011396, -0.012805]),
    (3.587895, [-0.05317, 0.104419, 0.027454], [0.025853, 0.019552, 0.028323, 0.007796, -0.001332, 0.008641]),
    (1.225946, [-0.011953, 0.041065, -0.038437], [0.035549, 0.029474, 0.008627, -0.002117, -0.004037, 0.000229]),
    (1.666555, [0.060149, -0.014117, -0.010517], [0.001964, 0.004354, 0.005433, 0.000109, -0.001158, 0.000341]),
    (0.735522, [0.010517, -0.004252, 0.061597], [0.012516, 0.010027, 0.004815, -0.000428, -0.001196, -0.000741]),
]

BUILTINS = {
    "planar2r": {
        "name": "planar2r",
        "convention": "standard",
        "joints": _rows(["joint1", "joint2"], [(1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)], inertials=[_ROD, _ROD]),
    },
    "planar3r": {
        "name": "planar3r",
        "convention": "standard",
        "joints": _rows(["joint1", "joint2", "joint3"], [(1.0, 0.0, 0.0, 0.0)] * 3),
    },
    "scara": {
        "name": "scara",
        "convention": "standard",
        "joints": _rows(
            ["joint1", "joint2", "joint3", "joint4"],
            [(0.4, 0.0, 0.0, 0.0), (0.3, PI, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.1, 0.0)],
            types={2: "prismatic"},
        ),
    },
    "stanford": {
        "name": "stanford",
        "convention": "standard",
        "joints": _rows(
            ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"],
            [(0.0, -H, 0.0, 0.0), (0.0, H, 0.154, 0.0), (0.0, 0.0, 0.0, 0.0), (0.0, -H, 0.0, 0.0), (0.0, H, 0.0, 0.0), (0.0, 0.0, 0.263, 0.0)],
            types={2: "prismatic"},
        ),
    },
    "elbow": {
        "name": "elbow",
        "convention": "standard",
        "joints": _rows(["joint1", "joint2", "joint3"], [(0.0, H, 0.5, 0.0), (0.5, 0.0, 0.0, 0.0), (0.5, 0.0, 0.0, 0.0)]),
    },
    "puma560": {
        "name": "puma560",
        "convention": "standard",
        "joints": _rows(
            ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"],
            [(0.0, H, 0.0, 0.0), (0.4318, 0.0, 0.0, 0.0), (0.0203, -H, 0.15005, 0.0), (0.0, H, 0.4318, 0.0), (0.0, -H, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)],
            limits=[_lim(math.radians(lo), math.radians(hi)) for lo, hi in [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]],
            inertials=_PUMA560_INERTIALS,
        ),
    },
    "ur5e": {
        "name": "ur5e",
        "convention": "standard",
        "joints": _rows(
            ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"],
            _UR5E_DH,
            limits=_deg_limits([(-360, 360)] * 6, [180.0] * 6, [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]),
            inertials=_UR5E_INERTIALS,
        ),
        "frames": _ur_link_frames(_UR5E_DH),
    },
    "panda": {
        "name": "panda",
        "convention": "modified",
        "joints": _rows(
            [f"panda_joint{i}" for i in range(1, 8)],
            [(0.0, 0.0, 0.333, 0.0), (0.0, -H, 0.0, 0.0), (0.0, H, 0.316, 0.0), (0.0825, H, 0.0, 0.0), (-0.0825, -H, 0.384, 0.0), (0.0, H, 0.0, 0.0), (0.088, H, 0.0, 0.0)],
            limits=[
                _lim(-2.8973, 2.8973, 2.1750, 87.0),
                _lim(-1.7628, 1.7628, 2.1750, 87.0),
                _lim(-2.8973, 2.8973, 2.1750, 87.0),
                _lim(-3.0718, -0.0698, 2.1750, 87.0),
                _lim(-2.8973, 2.8973, 2.6100, 12.0),
                _lim(-0.0175, 3.7525, 2.6100, 12.0),
                _lim(-2.8973, 2.8973, 2.6100, 12.0),
            ],
            inertials=_PANDA_INERTIALS,
        ),
        "tool": {"xyz": [0.0, 0.0, 0.107], "rpy": [0.0, 0.0, 0.0]},
    },
}
