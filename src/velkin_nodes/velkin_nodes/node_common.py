"""What every velkin node shares: the robot model, declared parameters, dropped-input accounting, main().

Robot model, in this order (README, "Node reference"):

1. the ``robot_description`` parameter (URDF XML, as robot_state_publisher takes it);
2. the ``robot`` parameter (a built-in name, a ``.urdf`` or a DH ``.yaml`` path);
3. else the ``/robot_description`` topic (std_msgs/String, transient local, as robot_state_publisher publishes
   it in Jazzy), waited for with a log line.

``base_link`` and ``tip_link`` select the chain. Changing any of these four at run time reloads the model; a
value that does not load is rejected by the parameter callback, and the node keeps its current model.

Every parameter is declared statically typed (rclpy refuses a value of another type), with a description and,
where numeric, a range (rclpy enforces descriptor ranges); choices, finiteness and node-specific checks are
validated in one on-set callback, and applied in one post-set callback. Integers given for floating-point
parameters (``-p rate:=100``, ``-p initial_positions:=[0,-1,1,0,1,0]``) are taken as floats. The same checks run
on the values given at start (``-p``, ``--params-file``) as on run-time changes, the model-dependent ones once
the model is loaded; a value refused at start raises ParameterError (run_node: one line on stderr, exit status 2).
A list parameter whose default is empty starts uninitialised (rclpy cannot hold a typed empty list through a
declaration) and reads as ``[]``.

Malformed input (NaN, wrong lengths, missing or unknown joints, unknown frame_id) goes through ``drop()``:
counted per reason, warned about at most once per ``warn_period`` per reason, and reported on ``/diagnostics``.
"""

import faulthandler
import gc
import math
import os
import signal
import sys
import threading
import time
from collections import Counter
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException, ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from velkin_core.errors import VelkinError
from velkin_core.loader import load_robot
from velkin_core.jit import compilations
from velkin_core.warmup import warm_up

# As robot_state_publisher offers /robot_description in Jazzy: reliable, transient local, depth 1.
ROBOT_DESCRIPTION_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
# joint_states and commands: the rclpy default (reliable, volatile, depth 10), which is what
# joint_state_broadcaster, joint_state_publisher and teleop_twist_keyboard use.
DEFAULT_QOS = 10

MODEL_PARAMS = ("robot_description", "robot", "base_link", "tip_link")
NAME_CHECK_DELAY = 1.0  # s after start: the graph is checked for another node of the same name
SHUTDOWN_TIMEOUT = 30.0  # s for close + destroy + shutdown before the watchdog ends a hung process (see run_node)
COMPILE_POLL = 0.2  # s between two looks at whether the kernel warm-up is compiling (a cold cache)


T = Parameter.Type
_PARAM_TYPES = {bool: T.BOOL, int: T.INTEGER, float: T.DOUBLE, str: T.STRING}
_LIST_TYPES = {float: T.DOUBLE_ARRAY, str: T.STRING_ARRAY}
_TYPE_WORDS = {T.BOOL: "true or false", T.INTEGER: "an integer", T.DOUBLE: "a number", T.STRING: "a string",
               T.DOUBLE_ARRAY: "a list of numbers", T.STRING_ARRAY: "a list of strings"}


class ParameterError(VelkinError, InvalidParameterValueException):
    """A parameter value the node cannot start with; str() is one line naming the parameter, the value given and
    what is expected."""

    def __init__(self, name, value, message):
        Exception.__init__(self, message)
        self.name, self.value = name, value


@dataclass
class ParamSpec:
    name: str
    default: object
    description: str
    type_: Parameter.Type
    expected: str  # what a valid value is, for error messages: "a number in [1.0, 5000.0]"
    choices: tuple | None = None
    validate: object = None  # callable(value) -> error string or None
    apply: object = None  # callable(value), after a successful run-time change
    list_of: type | None = None  # float or str for list parameters
    numbers_as_text: bool = False  # a string parameter that also takes a number (given as an int or a double)


class VelkinNode(Node):
    """A rclpy Node with velkin's parameter handling, robot model loading and input accounting.

    Subclasses call ``super().__init__(name, **kwargs)``, declare their parameters with ``declare()``, then call
    ``self.start_model()``; ``on_robot(robot)`` runs whenever a (new) model is in place. ``NODE_NAME`` is the
    default node name.
    """

    NODE_NAME = "velkin_node"
    #: velkin_core.warmup.PARTS whose compiled kernels the node runs: loaded (or compiled) before it subscribes.
    KERNELS = ()

    def __init__(self, node_name=None, *, needs_model=True, **kwargs):
        kwargs.setdefault("automatically_declare_parameters_from_overrides", False)
        super().__init__(node_name or self.NODE_NAME, **kwargs)
        self._specs = {}
        self._pending_values = {}
        self._started = False
        self.p = SimpleNamespace()
        self.counters = Counter()
        self.drops = Counter()
        self._warned = {}
        self._since_warn = Counter()
        self.robot = None
        self.robot_source = None
        self._model_candidates = {}
        self._robot_sub = None
        self._needs_model = needs_model
        self._diag_timer = None
        self._last_drop_total = 0
        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)
        self.declare("warn_period", 2.0, "minimum time between two warnings about the same kind of dropped input (s)", range=(0.0, 3600.0))
        self.declare(
            "diagnostics_period",
            1.0,
            "period of the input counters on /diagnostics (s); 0 disables",
            range=(0.0, 3600.0),
            apply=lambda _: self._restart_diagnostics(),
        )
        if needs_model:
            self.declare("base_link", "", "first link of the chain (default: the model's base / the URDF root)", validate=self._check_model)
            self.declare("tip_link", "", "last link of the chain (default: the model's tool / the URDF's single leaf)", validate=self._check_model)
            self.declare(
                "robot_description",
                "",
                "URDF XML of the robot (as robot_state_publisher takes it); takes precedence over `robot`",
                validate=self._check_model,
            )
            self.declare(
                "robot",
                "",
                "built-in robot name (planar2r, planar3r, scara, stanford, elbow, puma560, ur5e, panda) or a .urdf / "
                "DH .yaml path; used when robot_description is empty; if both are empty the URDF is read from the "
                "/robot_description topic",
                validate=self._check_model,
            )
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DEFAULT_QOS)
        self._restart_diagnostics()
        self._kernels_warm = False
        # Discovery takes a moment: look for a namesake once the graph has had time to fill.
        self._name_check = self.create_timer(NAME_CHECK_DELAY, self._warn_if_name_taken)

    def create_subscription(self, *args, **kwargs):
        """rclpy's create_subscription, once the node's kernels are warm: no input meets a compiling kernel."""
        self._warm_kernels()
        return super().create_subscription(*args, **kwargs)

    def _warm_kernels(self):
        """Load the node's compiled kernels (KERNELS) from the cache, once: silent when they are all there. Where the
        cache is cold they compile, and one line says so while it happens, another how long it took."""
        if self._kernels_warm or not self.KERNELS:
            return
        self._kernels_warm = True
        parts = ", ".join(self.KERNELS)
        before, done = compilations(), threading.Event()

        def notice():  # a thread: the warm-up below holds the GIL only in slices
            while not done.wait(COMPILE_POLL):
                if compilations() > before:
                    self.get_logger().info(f"velkin_core kernels ({parts}) are not in the cache: compiling them (up to a "
                                           "minute; the next start loads them)")
                    return

        watcher = threading.Thread(target=notice, daemon=True)
        watcher.start()
        seconds = warm_up(parts=self.KERNELS)
        done.set()
        watcher.join()
        compiled = compilations() - before
        if compiled:
            self.get_logger().info(f"velkin_core kernels ({parts}): {compiled} compiled in {seconds:.1f} s and cached")

    def _warn_if_name_taken(self):
        """Warn (once) when another node on the graph has this node's fully qualified name."""
        self.destroy_timer(self._name_check)
        key = (self.get_name(), self.get_namespace())
        if self.get_node_names_and_namespaces().count(key) > 1:
            self.get_logger().warning(
                f"another node is named {self.get_fully_qualified_name()} on this ROS domain: parameter services, "
                "private topics and diagnostics of the two are mixed up; give one of them another name (-r __node:=...)"
            )

    # ------------------------------------------------------------------ parameters

    def declare(self, name, default, description, *, range=None, step=0.0, choices=None, validate=None, apply=None,
                read_only=False, list_of=None, numbers_as_text=False):
        """Declare a statically typed parameter with a descriptor; returns its value, also kept as ``self.p.<name>``.

        The type is the default's (``list_of``: float or str for list parameters). range: (low, high), in the
        descriptor and enforced by rclpy; choices: allowed values; validate(value) -> an error message or None
        (it may use ``self.robot``: at start it runs again once the model is loaded); apply(value) runs after a
        run-time change. A value given at start that is refused raises ParameterError.
        """
        if isinstance(default, list) and list_of is None:
            raise TypeError(f"{name}: list parameters need list_of=float or str")
        type_ = _LIST_TYPES[list_of] if list_of is not None else _PARAM_TYPES[type(default)]
        d = ParameterDescriptor(description=description, read_only=read_only)
        constraints = []
        if range is not None:
            lo, hi = range
            if type_ == T.INTEGER:
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=int(step))]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=float(step))]
            constraints.append(f"in [{lo}, {hi}]")
        if choices:
            constraints.append("one of: " + ", ".join(str(c) for c in choices))
        if constraints:
            d.additional_constraints = "; ".join(constraints)
        # What a valid value is, for the messages: "a number in [1.0, 5000.0]", "a string, one of: base, tool, space".
        expected = _TYPE_WORDS[type_] + (" (or a number)" if numbers_as_text else "")
        if range is not None:
            expected += f" in [{lo}, {hi}]"
        if choices:
            expected += ", " + constraints[-1]
        spec = ParamSpec(name, default, description, type_, expected, tuple(choices) if choices else None, validate, apply,
                         list_of, numbers_as_text)
        self._specs[name] = spec
        overrides = self._parameter_overrides  # -p and --params-file values, as rclpy parsed them
        given = overrides.get(name)
        if given is not None:
            given = overrides[name] = self._converted(spec, given, declaring=True)
        try:
            # A typed empty list cannot be a declaration default in rclpy: declare by type (uninitialised = []).
            self.declare_parameter(name, type_ if default == [] else default, d)
        except InvalidParameterTypeException:
            raise ParameterError(name, given.value, f"parameter {name}={_shown(given)}: expected {expected}") from None
        except InvalidParameterValueException as e:
            raise ParameterError(name, given.value if given else default, self._rejection(spec, given.value if given else default,
                                                                                        str(e))) from None
        return getattr(self.p, name)

    @staticmethod
    def _rejection(spec, value, reason):
        """One line: the parameter, the value and what was wrong / expected (reason: rclpy's or a check's)."""
        detail = reason.split("Reason: ", 1)[-1].removesuffix(f": {spec.name}")
        if detail.startswith(f"{spec.name}: "):
            detail = detail[len(spec.name) + 2:]
        elif detail.startswith("Parameter ") and "out of range" in detail:
            detail = f"out of range, expected {spec.expected}"
        return f"parameter {spec.name}={_plain(value)!r}: {detail}"

    def _converted(self, spec, param, declaring=False):
        """param as the declared type where the value means the same: an integer (list) given for a double
        (list), a number for a parameter that takes text or a number; an empty list (rclpy: not set / bytes) is
        the declared list type at run time and not set at declaration."""
        t, value = param.type_, param.value
        if spec.type_ == T.DOUBLE and t == T.INTEGER:
            return Parameter(param.name, T.DOUBLE, float(value))
        if spec.type_ == T.DOUBLE_ARRAY and t == T.INTEGER_ARRAY:
            return Parameter(param.name, T.DOUBLE_ARRAY, [float(v) for v in value])
        if spec.numbers_as_text and t in (T.INTEGER, T.DOUBLE):
            return Parameter(param.name, T.STRING, str(value))
        if spec.list_of is not None and (t == T.NOT_SET or (t == T.BYTE_ARRAY and len(value) == 0)):
            return Parameter(param.name, T.NOT_SET) if declaring else Parameter(param.name, spec.type_, [])
        return param

    @staticmethod
    def _typed(spec, value):
        value = _plain(value)
        if spec.list_of is not None:
            return [] if value is None else [spec.list_of(v) for v in value]
        return value

    def _pre_set(self, params):
        return [self._converted(self._specs[p.name], p) if p.name in self._specs else p for p in params]

    def _check(self, spec, value):
        """The error message of value for spec (finiteness, choices, the node's check), or None."""
        value = self._typed(spec, value)
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be finite, got {value}"
        if isinstance(value, list) and any(isinstance(v, float) and not math.isfinite(v) for v in value):
            return f"values must be finite, got {value}"
        if spec.choices and value not in spec.choices:
            return f"{value!r} is not one of {list(spec.choices)}"
        return spec.validate(value) if spec.validate is not None else None

    def _on_set(self, params):
        self._pending_values = {p.name: _plain(p.value) for p in params}
        try:
            for p in params:
                spec = self._specs.get(p.name)
                error = None if spec is None else self._check(spec, p.value)
                if error:
                    reason = error if error.startswith(f"{p.name}:") else f"{p.name}: {error}"
                    return SetParametersResult(successful=False, reason=reason)
            return SetParametersResult(successful=True)
        finally:
            self._pending_values = {}

    def _check_with_model(self, robot):
        """Every parameter's check (but the model's own) with ``robot`` as the model: (name, error) or None.

        Run when a model is about to replace the current one: at start, at a run-time change of a model
        parameter, on /robot_description.
        """
        current, self.robot = self.robot, robot
        try:
            for name, spec in self._specs.items():
                if name not in MODEL_PARAMS:
                    error = self._check(spec, self.param_value(name))
                    if error:
                        return name, error
            return None
        finally:
            self.robot = current

    def _post_set(self, params):
        model_changed = False
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = self._typed(spec, p.value)
            setattr(self.p, p.name, value)
            if self._started:
                model_changed |= p.name in MODEL_PARAMS
                if spec.apply is not None:
                    spec.apply(value)
        if model_changed and self._needs_model:
            self._load_model_from_params()

    def param_value(self, name):
        """The value being validated (inside the on-set callback), else the current one."""
        if name in self._pending_values:
            return self._typed(self._specs[name], self._pending_values[name])
        return getattr(self.p, name)

    # ------------------------------------------------------------------ the robot model

    def _check_model(self, _value):
        """Validator of the four model parameters after start: the new combination must load."""
        if not self._started:
            return None  # at declaration; start_model() loads (and raises) once all four are declared
        values = {k: self.param_value(k) for k in MODEL_PARAMS}
        if not (values["robot_description"] or values["robot"]):
            return None  # back to the /robot_description topic
        try:
            robot = _load(values)
        except VelkinError as e:
            return str(e)
        failed = self._check_with_model(robot)
        if failed:
            return f"with {robot.name!r}, {failed[0]}: {failed[1]}"
        self._model_candidates[tuple(values.values())] = robot
        return None

    def start_model(self):
        """Load the model from the parameters, or subscribe to /robot_description; call after declaring parameters.

        A model parameter that does not load raises VelkinError (the node cannot start with it).
        """
        self._started = True
        if not self._needs_model:
            return
        if self.p.robot_description or self.p.robot:
            try:
                robot = _load({k: getattr(self.p, k) for k in MODEL_PARAMS})
            except VelkinError as e:
                given = [k for k in MODEL_PARAMS if getattr(self.p, k)]
                shown = ", ".join(f"{k}={_abridged(getattr(self.p, k))!r}" for k in given)
                raise ParameterError(given[0], getattr(self.p, given[0]), f"parameter {shown}: {e}") from None
            failed = self._check_with_model(robot)
            if failed:
                name, error = failed
                value = getattr(self.p, name)
                raise ParameterError(name, value, self._rejection(self._specs[name], value, f"{name}: {error}"))
            self._set_robot(robot, "robot_description parameter" if self.p.robot_description else f"robot parameter {self.p.robot!r}")
        else:
            self._subscribe_robot_description()

    def _load_model_from_params(self):
        values = {k: getattr(self.p, k) for k in MODEL_PARAMS}
        if not (values["robot_description"] or values["robot"]):
            self._subscribe_robot_description()
            return
        key = tuple(values.values())
        robot = self._model_candidates.pop(key, None)
        self._model_candidates.clear()
        if robot is None:
            try:
                robot = _load(values)
            except VelkinError as e:  # already validated; keep the current model if it fails anyway
                self.get_logger().error(f"model not reloaded: {e}")
                return
        if self._robot_sub is not None:
            self.destroy_subscription(self._robot_sub)
            self._robot_sub = None
        self._set_robot(robot, "robot_description parameter" if values["robot_description"] else f"robot parameter {values['robot']!r}")

    def _subscribe_robot_description(self):
        if self._robot_sub is not None:
            return
        self._robot_sub = self.create_subscription(
            String, "/robot_description", self.safe(self._on_robot_description), ROBOT_DESCRIPTION_QOS
        )
        topic = self.resolve_topic_name("/robot_description")
        self.get_logger().info(f"robot_description and robot parameters are empty: waiting for the URDF on {topic}")

    def _on_robot_description(self, msg):
        try:
            robot = load_robot(msg.data, base=self.p.base_link or None, tip=self.p.tip_link or None)
        except (VelkinError, TypeError) as e:
            self.drop("bad_robot_description", f"URDF on /robot_description not loaded: {e}")
            return
        failed = self._check_with_model(robot)
        if failed:
            self.drop("bad_robot_description", f"URDF on /robot_description not used: with it, {failed[0]}: {failed[1]}")
            return
        self._set_robot(robot, "/robot_description topic")

    def _set_robot(self, robot, source):
        self.robot = robot
        self.robot_source = source
        self.get_logger().info(
            f"robot {robot.name!r} from the {source}: {robot.n} joints {list(robot.joint_names)}, {robot.base} -> {robot.tip}"
        )
        self.on_robot(robot)

    def on_robot(self, robot):
        """Called with each new model (after start, after a model parameter change, per /robot_description)."""

    def close(self):
        """Release what the node holds (files, bags); run_node calls it once before destroy_node."""

    # ------------------------------------------------------------------ malformed input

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

    # ------------------------------------------------------------------ joint states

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


def frame_name(frame_id):
    """A frame_id as a frame name: one leading "/" dropped, as tf2 does ("/tool0" is "tool0")."""
    return frame_id[1:] if frame_id.startswith("/") else frame_id


def _load(values):
    spec = values["robot_description"] or values["robot"]
    if not spec:
        raise VelkinError("robot: neither robot_description nor robot is set")
    return load_robot(spec, base=values["base_link"] or None, tip=values["tip_link"] or None)


def _abridged(text, limit=60):
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _shown(param):
    """A parameter's value and its type in words: "'abc' (a string)"."""
    words = _TYPE_WORDS.get(param.type_, param.type_.name.lower().replace("_", " "))
    return f"{_plain(param.value)!r} ({words})"


def _plain(value):
    """Parameter values as plain Python (rclpy gives array('d') / numpy for arrays)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if hasattr(value, "tolist"):
        return value.tolist()
    return list(value)


# ---------------------------------------------------------------------- executors and main()


def make_executor(context=None):
    """rclpy.experimental.EventsExecutor (measured ~4x less time per message); VELKIN_EXECUTOR=single falls back."""
    if os.environ.get("VELKIN_EXECUTOR", "events").lower() != "single":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except ImportError:  # older rclpy
            pass
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


def run_node(node_class, args=None):
    """Entry point of a node executable: init, construct, spin until SIGINT/SIGTERM, close, shut down; exit status.

    A model or parameter that cannot be used at start prints one line on stderr and returns 2. SIGINT and SIGTERM
    only set a flag (Python handlers installed before rclpy.init, rclpy's own disabled): the spin loop ends
    between two callbacks, then the node is closed (the recorder's bag finalised) and destroyed while the context
    is still valid, and only then is the context shut down — so a signal at any moment, under any input load and
    with either executor, ends in status 0 without a traceback. Fast DDS can deadlock while it destroys a
    participant when several processes leave at once (its discovery thread against the destructor): after
    SHUTDOWN_TIMEOUT a watchdog outside the GIL (faulthandler) ends the process with status 1 and the stacks on
    stderr, instead of a hang. Everything that matters (the bag) is closed before that point.
    """
    from rclpy.impl.implementation_singleton import rclpy_implementation
    from rclpy.signals import SignalHandlerOptions

    stop = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: stop.append(signum)) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = executor = None
    try:
        try:
            rclpy.init(args=sys.argv if args is None else args, signal_handler_options=SignalHandlerOptions.NO)
        except rclpy_implementation.RCLError as e:  # e.g. a -p value rcl cannot parse, a missing --params-file
            print(f"{node_class.NODE_NAME}: error: {_one_line(e)}", file=sys.stderr)
            return 2
        try:
            node = node_class()
        except (VelkinError, ParameterException, ValueError) as e:
            print(f"{node_class.NODE_NAME}: error: {_one_line(e)}", file=sys.stderr)
            return 2
        executor = make_executor()
        executor.add_node(node)
        gc.freeze()  # the model, node and executor live for the whole run: keep them out of the GC's scans
        while not stop and node.context.ok():
            executor.spin_once(timeout_sec=0.1)
        return 0
    finally:
        if executor is not None:
            executor.shutdown()
        faulthandler.dump_traceback_later(SHUTDOWN_TIMEOUT, exit=True)
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _one_line(error):
    return " ".join(str(error).split())
