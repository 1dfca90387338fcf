"""The names that lived here before velkin_nodes.node was split by subject, re-exported for existing imports.

New code imports from the module that holds a name: ``velkin_nodes.node.base`` (VelkinNode, NAME_CHECK_DELAY),
``.parameters`` (ParameterError, ParamSpec, T), ``.model_source`` (MODEL_PARAMS), ``.input_accounting``
(frame_name), ``.kernel_warmup`` (COMPILE_POLL), ``.executable`` (run_node, make_executor, SHUTDOWN_TIMEOUT) and
``.qos`` (DEFAULT_QOS, ROBOT_DESCRIPTION_QOS).
"""

from .node.base import NAME_CHECK_DELAY, VelkinNode
from .node.executable import SHUTDOWN_TIMEOUT, make_executor, run_node
from .node.input_accounting import frame_name
from .node.kernel_warmup import COMPILE_POLL
from .node.model_source import MODEL_PARAMS
from .node.parameters import ParameterError, ParamSpec, T
from .node.qos import DEFAULT_QOS, ROBOT_DESCRIPTION_QOS

__all__ = [
    "COMPILE_POLL",
    "DEFAULT_QOS",
    "MODEL_PARAMS",
    "NAME_CHECK_DELAY",
    "ROBOT_DESCRIPTION_QOS",
    "SHUTDOWN_TIMEOUT",
    "T",
    "ParamSpec",
    "ParameterError",
    "VelkinNode",
    "frame_name",
    "make_executor",
    "run_node",
]
