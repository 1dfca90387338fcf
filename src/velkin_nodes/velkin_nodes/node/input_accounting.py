"""Malformed-input accounting: what a node gets from ``drop()``, ``safe()``, ``read_joint_state()``, ``read_wrench()``, ``frame_name()``,
``self.counters`` / ``self.drops`` and its input status on ``/diagnostics``.

Malformed input (NaN, wrong lengths, missing or unknown joints, unknown frame_id) goes through ``drop()``:
counted per reason, warned about at most once per ``warn_period`` per reason, and reported on ``/diagnostics``
every ``diagnostics_period`` (with the node's own ``counters``, and its ``extra_diagnostics()``).
"""

import time
from collections import Counter

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from velkin_core.errors import VelkinError

from .qos import DEFAULT_QOS


class InputAccounting:
    """The input part of VelkinNode (a mixin over rclpy's Node, after TypedParameters)."""

    def _init_input_accounting(self):
        """The counters, and the warn_period and diagnostics_period parameters (the report starts in
        _start_diagnostics)."""
        self.counters = Counter()
        self.drops = Counter()
        self._warned = {}
        self._since_warn = Counter()
        self._diag_timer = None
        self._last_drop_total = 0
        self.declare("warn_period", 2.0, "minimum time between two warnings about the same kind of dropped input (s)", range=(0.0, 3600.0))
        self.declare(
            "diagnostics_period",
            1.0,
            "period of the input counters on /diagnostics (s); 0 disables",
            range=(0.0, 3600.0),
            apply=lambda _: self._restart_diagnostics(),
        )

    def _start_diagnostics(self):
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DEFAULT_QOS)
        self._restart_diagnostics()

    def drop(self, reason, message):
        """Count a dropped input under ``reason`` and warn, at most once per warn_period per reason."""
        self.drops[reason] += 1
        self._since_warn[reason] += 1
        now = time.monotonic()
        last = self._warned.get(reason)
        if last is None or now - last >= self.p.warn_period:
            n = self._since_warn.pop(reason)
            extra = f" ({n} dropped since the last warning)" if n > 1 else ""
            self.get_logger().warning(f"dropped input [{reason}]: {message}{extra}")
            self._warned[reason] = now

    def safe(self, callback, what=None):
        """callback wrapped so that an unexpected exception drops the input (counted, logged) instead of killing
        the node: the last line of defence behind the explicit checks."""
        name = what or getattr(callback, "__name__", "callback")

        def guarded(*args):
            try:
                return callback(*args)
            except Exception as e:  # noqa: BLE001 - a node must not die on one message
                self.drop("internal_error", f"{name}: {type(e).__name__}: {e}")
                return None

        return guarded

    @property
    def dropped(self):
        return sum(self.drops.values())

    def read_joint_state(self, msg, need_position=True):
        """(q, qdot, effort) in chain order from a JointState, or None (dropped, counted) if it is malformed.

        Joints not on the chain are ignored; missing chain joints, mismatched lengths and NaN/inf are malformed.
        qdot/effort are None when the message has none.
        """
        if self.robot is None:
            self.drop("no_model", "joint_states before the robot model is known")
            return None
        from velkin_msgs_adapters.joint_state import joint_state_to_arrays

        try:
            q, qd, tau = joint_state_to_arrays(msg, self.robot.joint_names)
        except (ValueError, TypeError, KeyError, IndexError) as e:
            self.drop("bad_joint_state", str(e))
            return None
        q = None if q is None or len(q) == 0 else np.asarray(q, dtype=float)
        qd = None if qd is None or len(qd) == 0 else np.asarray(qd, dtype=float)
        tau = None if tau is None or len(tau) == 0 else np.asarray(tau, dtype=float)
        if need_position and q is None:
            self.drop("bad_joint_state", "JointState without positions")
            return None
        for arr, what in ((q, "position"), (qd, "velocity"), (tau, "effort")):
            if arr is not None and not np.all(np.isfinite(arr)):
                self.drop("non_finite", f"JointState {what} contains NaN/inf")
                return None
        return q, qd, tau

    def read_wrench(self, msg):
        """(F, frame) of a WrenchStamped: F = [f; n] in the axes of ``frame``, a frame of the chain (its frame_id
        without tf2's leading "/"; "" = the base link), or None (dropped, counted) before a model, when malformed or
        in an unknown frame."""
        if self.robot is None:
            self.drop("no_model", "wrench before the robot model is known")
            return None
        from velkin_msgs_adapters.geometry import wrench_stamped_to_array

        try:
            F, frame_id = wrench_stamped_to_array(msg)
            frame = frame_name(frame_id) or self.robot.base
            self.robot.frame(frame)  # unknown frame_id -> VelkinError naming the known ones
        except VelkinError as e:
            self.drop("bad_wrench", str(e))
            return None
        return F, frame

    # ------------------------------------------------------------------ the report on /diagnostics

    def _restart_diagnostics(self):
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
            self._diag_timer = None
        if self.p.diagnostics_period > 0:
            self._diag_timer = self.create_timer(self.p.diagnostics_period, self._publish_diagnostics)
        self._last_drop_total = self.dropped

    def input_status(self):
        """DiagnosticStatus with the input counters: WARN when inputs were dropped since the last report."""
        total = self.dropped
        st = DiagnosticStatus()
        st.name = f"{self.get_fully_qualified_name()}: input"
        st.hardware_id = self.robot.name if self.robot is not None else ""
        new = total - getattr(self, "_last_drop_total", 0)
        self._last_drop_total = total
        if self._needs_model and self.robot is None:
            st.level, st.message = DiagnosticStatus.WARN, "waiting for the robot model"
        elif new:
            st.level, st.message = DiagnosticStatus.WARN, f"{new} malformed input message(s) dropped"
        else:
            st.level, st.message = DiagnosticStatus.OK, "ok"
        values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counters.items())]
        values.append(KeyValue(key="dropped", value=str(total)))
        values += [KeyValue(key=f"dropped.{k}", value=str(v)) for k, v in sorted(self.drops.items())]
        st.values = values
        return st

    def extra_diagnostics(self):
        """Further DiagnosticStatus entries for /diagnostics (subclasses)."""
        return []

    def _publish_diagnostics(self):
        if not self.context.ok():
            return  # shutting down
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [self.input_status()] + list(self.extra_diagnostics())
        self._diag_pub.publish(msg)


def frame_name(frame_id):
    """A frame_id as a frame name: one leading "/" dropped, as tf2 does ("/tool0" is "tool0")."""
    return frame_id[1:] if frame_id.startswith("/") else frame_id
