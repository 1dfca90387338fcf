<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>velkin_nodes</name>
  <version>0.1.0</version>
  <description>ROS 2 nodes for velocity kinematics, a MuJoCo-simulated arm behind ros2_control's topics, and the velkin command line.</description>
  <maintainer email="velkin@example.com">velkin developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>velkin_core</exec_depend>
  <exec_depend>velkin_msgs_adapters</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- sim_arm also needs MuJoCo's headless Python bindings, the mujoco-core wheel of requirements.txt
       (pip install mujoco-core==4.2.0): rosdep has no key for it. -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
