"""velkin_msgs_adapters: standard ROS 2 messages <-> velkin_core's numpy types, and rosbag2 MCAP bags.

Conversions live in joint_state, geometry, arrays, trajectory, markers, diagnostics and time; bags
in bag_writer, bag_reader and joint_state_fast. The most used names are re-exported here; they load on first
use (PEP 562), so that importing one light module (bag_metadata, say) loads neither rclpy nor numba.
"""

from velkin_core import lazy

_MODULES = {
    "BagError": "bag_errors",
    "BagReader": "bag_reader",
    "TopicInfo": "bag_reader",
    "iter_joint_state_chunks": "bag_reader",
    "read_joint_states": "bag_reader",
    "BagWriter": "bag_writer",
    "arrays_to_joint_state": "joint_state",
    "joint_state_to_arrays": "joint_state",
}

__all__ = sorted(_MODULES)  # noqa: F822 (defined lazily by __getattr__)
__getattr__, __dir__ = lazy.exports(__name__, _MODULES)
