<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>velkin_core</name>
  <version>0.1.0</version>
  <description>Velocity kinematics of serial robot arms (forward kinematics, Jacobians, twists and wrenches) in Python (numpy, numba-compiled kernels), without ROS.</description>
  <maintainer email="velkin@example.com">velkin developers</maintainer>
  <license>Apache-2.0</license>

  <depend>python3-numpy</depend>
  <depend>python3-numba</depend>
  <depend>python3-yaml</depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
