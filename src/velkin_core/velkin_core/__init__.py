"""velkin_core: velocity kinematics of serial robot arms (numpy and numba-compiled kernels, no ROS).

The names below are the everyday entry points; every module (kinematics, singularity, manipulability,
singularity_classes, linalg, resolver, resolver_kernels, statics, dynamics, trajectory, cartesian_path,
poe, propagation, analytic, jdot, recording, se3) holds more, one small function per formula.
"""

from . import lazy

# Each entry point and the module that defines it. They load on first use (PEP 562), so that importing
# one light module (velkin_core.errors, say) does not load numba and every kernel.
_MODULES = {
    "VelkinError": "errors",
    "Robot": "model",
    "Joint": "model",
    "Limits": "model",
    "Inertial": "model",
    "load_robot": "loader",
    "fk": "kinematics",
    "jacobian": "kinematics",
    "link_poses": "kinematics",
    "screw_axes": "poe",
    "SingularityAnalyzer": "singularity",
    "Resolver": "resolver",
    "joint_torques": "statics",
    "tip_wrench": "statics",
    "transform_wrench": "statics",
    "DynamicsWorkspace": "dynamics",
    "rnea": "dynamics",
    "gravity_torques": "dynamics",
    "mass_matrix": "dynamics",
    "Trajectory": "trajectory",
    "cubic": "trajectory",
    "quintic": "trajectory",
    "lspb": "trajectory",
    "via_points": "trajectory",
    "straight_line": "cartesian_path",
    "RecordingAnalyzer": "recording",
}


__getattr__, __dir__ = lazy.exports(__name__, _MODULES)

__all__ = [  # noqa: F822 (defined lazily by __getattr__)
    "VelkinError",
    "Robot",
    "Joint",
    "Limits",
    "Inertial",
    "load_robot",
    "fk",
    "jacobian",
    "link_poses",
    "screw_axes",
    "SingularityAnalyzer",
    "Resolver",
    "joint_torques",
    "tip_wrench",
    "transform_wrench",
    "DynamicsWorkspace",
    "rnea",
    "gravity_torques",
    "mass_matrix",
    "Trajectory",
    "cubic",
    "quintic",
    "lspb",
    "via_points",
    "straight_line",
    "RecordingAnalyzer",
]
