"""The robot model source: what a node gets from ``start_model()``, ``self.robot``, ``self.robot_source`` and ``on_robot()``.

The model comes from, in this order (README, "Node reference"):

1. the ``robot_description`` parameter (URDF XML, as robot_state_publisher takes it);
2. the ``robot`` parameter (a built-in name, a ``.urdf`` or a DH ``.yaml`` path);
3. else the ``/robot_description`` topic (std_msgs/String, transient local, as robot_state_publisher publishes
   it in Jazzy), waited for with a log line.

``base_link`` and ``tip_link`` select the chain. Changing any of these four at run time reloads the model; a
value that does not load is rejected by the parameter callback, and the node keeps its current model.

Anyone on the network can publish on ``/robot_description``, and a model with other link lengths changes every
velocity a node commands. Once a model is in place, ``robot_description_updates`` says what a new one on the topic
does: ``when_idle`` (the default) applies it only while no command is live (``command_live()``, which the nodes that
move the arm override) and defers it with a warning otherwise, applying the newest deferred one as soon as the node is
idle; ``never`` refuses it; ``always`` applies it at once, except that the joint set never changes under a live
command (that update is deferred too). Deferred and refused updates are counted on ``/diagnostics``
(``robot_description_deferred``, ``dropped.robot_description_refused``).

A new model arrives in one of three places: ``start_model`` (the parameters given at start),
``_load_model_from_params`` (a run-time change of the model parameters) and ``_on_robot_description`` (a message on
the topic). Each is first checked against every other parameter (``_check_with_model``: the node's limits must fit
it), then put in place by ``_set_robot``, which logs it and calls the node's ``on_robot``.
"""

from std_msgs.msg import String

from velkin_core.errors import VelkinError
from velkin_core.loader import load_robot

from .parameters import ParameterError
from .qos import ROBOT_DESCRIPTION_QOS

MODEL_PARAMS = ("robot_description", "robot", "base_link", "tip_link")
UPDATE_POLICIES = ("when_idle", "never", "always")
IDLE_CHECK_PERIOD = 0.05  # s between two looks, while an update is deferred, at whether a command is still live


class ModelSource:
    """The model part of VelkinNode (a mixin over rclpy's Node, after TypedParameters and InputAccounting)."""

    def _init_model_source(self, needs_model):
        """State, and the four model parameters when the node needs a model (bag_recorder does not)."""
        self.robot = None
        self.robot_source = None
        self._model_candidates = {}
        self._robot_sub = None
        self._deferred_model = None
        self._idle_timer = None
        self._needs_model = needs_model
        if needs_model:
            self.declare(
                "robot_description_updates",
                "when_idle",
                "what a new URDF on /robot_description does once a model is in place: when_idle = applied only while "
                "no command is live (deferred with a warning otherwise), never = refused, always = applied at once "
                "(a new joint set still waits until no command is live)",
                choices=UPDATE_POLICIES,
            )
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

    def _check_with_model(self, robot):
        """Every parameter's check (but the model's own) with ``robot`` as the model: (name, error) or None.

        Run when a model is about to replace the current one: at start, at a run-time change of a model
        parameter, on /robot_description.
        """
        current, self.robot = self.robot, robot
        try:
            return self._first_refusal(skip=MODEL_PARAMS)
        finally:
            self.robot = current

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

    def _parameters_changed(self, names):
        super()._parameters_changed(names)
        if self._needs_model and not names.isdisjoint(MODEL_PARAMS):
            self._load_model_from_params()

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
        policy = self.p.robot_description_updates
        if self.robot is not None and policy == "never":
            self.drop("robot_description_refused", f"a new URDF on /robot_description is refused (robot_description_updates: "
                      f"never): the model stays {self.robot.name!r}")
            return
        new_joints = list(robot.joint_names) != list(self.robot.joint_names) if self.robot is not None else False
        if self.robot is not None and (policy == "when_idle" or new_joints) and self.command_live():
            self._defer_model(robot, "its joints differ from the current ones" if new_joints else "robot_description_updates: when_idle")
            return
        self._set_robot(robot, "/robot_description topic")

    def command_live(self):
        """Whether a command is moving the arm now (the nodes that command motion override this); a deferred model
        update waits until it is not."""
        return False

    def _defer_model(self, robot, why):
        """Keep ``robot`` (the newest deferred update replaces an older one) until no command is live."""
        self._deferred_model = robot
        self.counters["robot_description_deferred"] += 1
        self.get_logger().warning(f"a new URDF on /robot_description is deferred while a command is live ({why}): "
                                  f"the model stays {self.robot.name!r} until the arm is idle")
        if self._idle_timer is None:
            self._idle_timer = self.create_timer(IDLE_CHECK_PERIOD, self._apply_deferred_model)

    def _apply_deferred_model(self):
        if self.command_live():
            return
        self.destroy_timer(self._idle_timer)
        self._idle_timer = None
        robot, self._deferred_model = self._deferred_model, None
        failed = self._check_with_model(robot)  # the parameters may have changed meanwhile
        if failed:
            self.drop("bad_robot_description", f"deferred URDF from /robot_description not used: with it, {failed[0]}: {failed[1]}")
            return
        self._set_robot(robot, "/robot_description topic (deferred until no command was live)")

    def _set_robot(self, robot, source):
        self.robot = robot
        self.robot_source = source
        self.get_logger().info(
            f"robot {robot.name!r} from the {source}: {robot.n} joints {list(robot.joint_names)}, {robot.base} -> {robot.tip}"
        )
        self.on_robot(robot)

    def on_robot(self, robot):
        """Called with each new model (after start, after a model parameter change, per /robot_description)."""


def _load(values):
    spec = values["robot_description"] or values["robot"]
    if not spec:
        raise VelkinError("robot: neither robot_description nor robot is set")
    return load_robot(spec, base=values["base_link"] or None, tip=values["tip_link"] or None)


def _abridged(text, limit=60):
    return text if len(text) <= limit else text[: limit - 3] + "..."
