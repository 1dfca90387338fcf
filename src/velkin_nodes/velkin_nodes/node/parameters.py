"""Typed parameters: what a node gets from ``declare()``, ``self.p``, ``param_value()`` and ParameterError.

Every parameter is declared statically typed (rclpy refuses a value of another type), with a description and,
where numeric, a range (rclpy enforces descriptor ranges); choices, finiteness and node-specific checks are
validated in one on-set callback, and applied in one post-set callback. Integers given for floating-point
parameters (``-p rate:=100``, ``-p initial_positions:=[0,-1,1,0,1,0]``) are taken as floats. The same checks run
on the values given at start (``-p``, ``--params-file``) as on run-time changes, the model-dependent ones once
the model is loaded; a value refused at start raises ParameterError (run_node: one line on stderr, exit status 2).
A list parameter whose default is empty starts uninitialised (rclpy cannot hold a typed empty list through a
declaration) and reads as ``[]``.
"""

import math
from dataclasses import dataclass
from types import SimpleNamespace

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.parameter import Parameter

from velkin_core.errors import VelkinError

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


class TypedParameters:
    """The parameter layer of VelkinNode (a mixin over rclpy's Node): declared specs, their checks, ``self.p``.

    Until ``_started`` (set by start_model, once the node has declared everything) values are only kept; from
    then on a change also runs its spec's ``apply`` and, once per change, ``_parameters_changed``.
    """

    def _init_parameters(self):
        self._specs = {}
        self._pending_values = {}
        self._started = False
        self.p = SimpleNamespace()
        self.add_pre_set_parameters_callback(self._pre_set)
        self.add_on_set_parameters_callback(self._on_set)
        self.add_post_set_parameters_callback(self._post_set)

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

    def _first_refusal(self, skip=()):
        """(name, error) of the first declared parameter whose current value its checks refuse, or None; the
        parameters named in ``skip`` are not checked."""
        for name, spec in self._specs.items():
            if name not in skip:
                error = self._check(spec, self.param_value(name))
                if error:
                    return name, error
        return None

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

    def _post_set(self, params):
        changed = set()
        for p in params:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = self._typed(spec, p.value)
            setattr(self.p, p.name, value)
            if self._started:
                changed.add(p.name)
                if spec.apply is not None:
                    spec.apply(value)
        if changed:
            self._parameters_changed(changed)

    def _parameters_changed(self, names):
        """Runs once per run-time change, after the new values of the parameters ``names`` are applied."""

    def param_value(self, name):
        """The value being validated (inside the on-set callback), else the current one."""
        if name in self._pending_values:
            return self._typed(self._specs[name], self._pending_values[name])
        return getattr(self.p, name)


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
