"""VelkinNode, the one base class of velkin's nodes: a rclpy Node made of the parts in this package.

A node derives from it, declares its parameters, calls ``start_model()`` and handles ``on_robot(robot)``; its
``main()`` is ``run_node(NodeClass, args)`` (executable.py).
"""

from rclpy.node import Node

from .input_accounting import InputAccounting
from .kernel_warmup import KernelWarmUp
from .model_source import ModelSource
from .parameters import TypedParameters

NAME_CHECK_DELAY = 1.0  # s after start: the graph is checked for another node of the same name


class VelkinNode(KernelWarmUp, ModelSource, InputAccounting, TypedParameters, Node):
    """A rclpy Node with velkin's parameter handling, robot model loading and input accounting.

    Subclasses call ``super().__init__(name, **kwargs)``, declare their parameters with ``declare()``, then call
    ``self.start_model()``; ``on_robot(robot)`` runs whenever a (new) model is in place. ``NODE_NAME`` is the
    default node name, ``KERNELS`` the compiled kernels the node runs. The parts: TypedParameters (``declare``,
    ``self.p``, ``param_value``), InputAccounting (``warn_period``, ``diagnostics_period``, ``drop``, ``safe``,
    ``read_joint_state``, ``extra_diagnostics``), ModelSource (``base_link``, ``tip_link``, ``robot_description``,
    ``robot``, ``start_model``, ``self.robot``, ``on_robot``), KernelWarmUp (``KERNELS``).
    """

    NODE_NAME = "velkin_node"

    def __init__(self, node_name=None, *, needs_model=True, **kwargs):
        kwargs.setdefault("automatically_declare_parameters_from_overrides", False)
        super().__init__(node_name or self.NODE_NAME, **kwargs)
        self._init_parameters()
        self._init_input_accounting()
        self._init_model_source(needs_model)
        self._start_diagnostics()
        # Discovery takes a moment: look for a namesake once the graph has had time to fill.
        self._name_check = self.create_timer(NAME_CHECK_DELAY, self._warn_if_name_taken)

    def _warn_if_name_taken(self):
        """Warn (once) when another node on the graph has this node's fully qualified name."""
        self.destroy_timer(self._name_check)
        key = (self.get_name(), self.get_namespace())
        if self.get_node_names_and_namespaces().count(key) > 1:
            self.get_logger().warning(
                f"another node is named {self.get_fully_qualified_name()} on this ROS domain: parameter services, "
                "private topics and diagnostics of the two are mixed up; give one of them another name (-r __node:=...)"
            )

    def close(self):
        """Release what the node holds (files, bags); run_node calls it once before destroy_node."""
