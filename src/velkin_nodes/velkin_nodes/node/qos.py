"""The QoS profiles of velkin's topics, as the ROS tools that share those topics use them.

A node gets ``DEFAULT_QOS`` for its inputs and outputs and ``ROBOT_DESCRIPTION_QOS`` for the latched URDF.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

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
