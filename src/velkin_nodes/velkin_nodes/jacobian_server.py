"""jacobian_server: the Jacobian, manipulability, singularity report and ellipsoids of the arm at its joint_states.

Sub ``joint_states`` (sensor_msgs/JointState, by name). Per message: ``~/jacobian`` (std_msgs/Float64MultiArray,
rows vx vy vz wx wy wz, the adapters' layout, frame ``frame``) and ``~/manipulability`` (std_msgs/Float64,
Yoshikawa's sqrt(det(J J^T)) over the arm's task rows). Every ``visualization_period``: ``~/singularity``
(diagnostic_msgs/DiagnosticArray: OK / WARN / ERROR from the thresholds on sigma_min and the condition number,
with the singularity class and the lost directions) and ``~/ellipsoid`` (visualization_msgs/MarkerArray, base
frame, at the tool); ``~/singularity`` also at once whenever its level changes.
"""

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from visualization_msgs.msg import MarkerArray

from velkin_core.errors import VelkinError
from velkin_core.kinematics import FRAMES, fk, jacobian
from velkin_core.singularity import SingularityAnalyzer, condition_number, manipulability
from velkin_msgs_adapters.arrays import jacobian_to_multiarray
from velkin_msgs_adapters.diagnostics import SingularityMetrics, singularity_diagnostics
from velkin_msgs_adapters.markers import manipulability_markers

from .node.base import VelkinNode
from .node.executable import run_node
from .node.qos import DEFAULT_QOS

LEVELS = ("OK", "WARN", "ERROR")


def singularity_level(sigma_min, cond, p):
    """'OK', 'WARN' or 'ERROR' from the node's thresholds (either measure may raise the level)."""
    if sigma_min <= p.sigma_min_error or cond >= p.condition_error:
        return "ERROR"
    if sigma_min <= p.sigma_min_warn or cond >= p.condition_warn:
        return "WARN"
    return "OK"


def format_directions(U):
    """Lost directions (6, k) as '[vx, vy, vz, wx, wy, wz]; ...' with 3 decimals."""
    return "; ".join("[" + ", ".join(f"{v:.3f}" for v in u) + "]" for u in np.asarray(U).T) or "none"


class JacobianServer(VelkinNode):
    NODE_NAME = "jacobian_server"
    KERNELS = ("kinematics", "singularity")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.declare("frame", "base", "frame of ~/jacobian: base (tool origin, base axes), tool (tool origin, tool axes), "
                     "space (base origin, base axes)", choices=FRAMES)
        self.declare("visualization_period", 0.1, "period of ~/singularity and ~/ellipsoid (s); 0 = every joint_states message",
                     range=(0.0, 3600.0))
        self.declare("sigma_min_warn", 0.05, "WARN when the smallest task singular value is at or below this (m/s or rad/s per unit joint rate)",
                     range=(0.0, 100.0), validate=lambda v: self._check_pair("sigma_min", warn=v),
                     apply=lambda _: self.robot is not None and self.on_robot(self.robot))
        self.declare("sigma_min_error", 0.01, "ERROR when the smallest task singular value is at or below this",
                     range=(0.0, 100.0), validate=lambda v: self._check_pair("sigma_min", error=v))
        self.declare("condition_warn", 30.0, "WARN when the condition number sigma_max / sigma_min is at or above this",
                     range=(1.0, 1e12), validate=lambda v: self._check_pair("condition", warn=v))
        self.declare("condition_error", 100.0, "ERROR when the condition number is at or above this",
                     range=(1.0, 1e12), validate=lambda v: self._check_pair("condition", error=v))
        self.declare("angular_scale", 0.2, "length (m) drawn per rad/s of the angular ellipsoid", range=(0.0, 100.0))
        self.analyzer = None
        self._last_viz = -np.inf
        self._last_level = None
        self.pub_jacobian = self.create_publisher(Float64MultiArray, "~/jacobian", DEFAULT_QOS)
        self.pub_manipulability = self.create_publisher(Float64, "~/manipulability", DEFAULT_QOS)
        self.pub_singularity = self.create_publisher(DiagnosticArray, "~/singularity", DEFAULT_QOS)
        self.pub_ellipsoid = self.create_publisher(MarkerArray, "~/ellipsoid", DEFAULT_QOS)
        self.create_subscription(JointState, "joint_states", self.safe(self.on_joint_state), DEFAULT_QOS)
        self.start_model()

    def _check_pair(self, name, warn=None, error=None):
        warn = self.param_value(f"{name}_warn") if warn is None else warn
        error = self.param_value(f"{name}_error") if error is None else error
        if warn is None or error is None:
            return None  # the other one is not declared yet
        if name == "sigma_min" and error > warn:
            return f"sigma_min_error ({error}) must be <= sigma_min_warn ({warn})"
        if name == "condition" and error < warn:
            return f"condition_error ({error}) must be >= condition_warn ({warn})"
        return None

    def param_value(self, name):
        try:
            return super().param_value(name)
        except AttributeError:
            return None

    def on_robot(self, robot):
        # The analyzer's singularity threshold is the WARN one: below it the report names the classes and the
        # directions being lost (left singular vectors with sigma <= sigma_min_warn).
        self.analyzer = SingularityAnalyzer(robot, sigma_threshold=self.p.sigma_min_warn)
        self._last_level = None

    def on_joint_state(self, msg):
        state = self.read_joint_state(msg)
        if state is None:
            return
        q = state[0]
        self.counters["joint_states"] += 1
        robot, st = self.robot, self.analyzer.structure
        try:
            J = jacobian(robot, q, frame=self.p.frame)
            J_base = J if self.p.frame == "base" else jacobian(robot, q)
        except VelkinError as e:
            self.drop("bad_joint_state", str(e))
            return
        s = np.linalg.svd(J_base[list(st.task)], compute_uv=False)
        w = float(manipulability(s, st.rank))
        if not np.all(np.isfinite(J)) or not np.isfinite(w):
            self.drop("non_finite", "the Jacobian is not finite at this configuration")
            return
        self.pub_jacobian.publish(jacobian_to_multiarray(J))
        self.pub_manipulability.publish(Float64(data=w))
        self.counters["published"] += 1
        sigma_min = float(s[st.rank - 1])
        level = singularity_level(sigma_min, float(condition_number(s, st.rank)), self.p)
        now = time.monotonic()
        if level != self._last_level or now - self._last_viz >= self.p.visualization_period:
            self._last_viz = now
            self._last_level = level
            self.publish_analysis(q, msg.header.stamp)

    def publish_analysis(self, q, stamp):
        """~/singularity and ~/ellipsoid from the core's full analysis at q."""
        robot = self.robot
        a = self.analyzer.analyze(q)
        m = a.metrics
        sigma_min, cond = float(m.sigma_min), float(m.condition_number)
        level = singularity_level(sigma_min, cond, self.p)
        extra = {
            "rank": int(m.rank),
            "singular_values": ", ".join(f"{v:.6g}" for v in m.singular_values),
            "task": ",".join(a.task),
            "kind": a.kind or "none",
            "lost_directions": format_directions(a.lost_directions),
        }
        extra.update({f"measure.{k}": float(v) for k, v in a.measures.items()})
        self.pub_singularity.publish(
            singularity_diagnostics(
                SingularityMetrics(float(m.manipulability), sigma_min, cond, tuple(a.classes), level),
                name=f"{self.get_fully_qualified_name()}: singularity",
                hardware_id=robot.name,
                stamp=stamp,
                extra=extra,
            )
        )
        E = a.ellipsoids
        try:
            markers = manipulability_markers(
                fk(robot, q)[:3, 3],
                robot.base,
                (E["linear"].axes, E["linear"].semi_axes),
                (E["angular"].axes, E["angular"].semi_axes),
                lost_directions=a.lost_directions.T,
                stamp=stamp,
                ns=self.get_name(),
                angular_scale=self.p.angular_scale,
            )
        except VelkinError as e:
            self.drop("non_finite", f"ellipsoid not drawn: {e}")
            return
        self.pub_ellipsoid.publish(markers)


def main(args=None):
    return run_node(JacobianServer, args)


if __name__ == "__main__":
    raise SystemExit(main())
