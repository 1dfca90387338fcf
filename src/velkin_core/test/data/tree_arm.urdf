<?xml version="1.0"?>
<!-- Test data: a tree-shaped 6-DoF arm (velkin's Pinocchio cross-checks, test_pinocchio.py).
     The chain base_link -> tool runs through six revolute joints with rotated origins and tilted axes,
     a fixed flange (gripper_base) and a fixed tool frame between the fingers. Off the chain: a camera
     fixed to link4 and two prismatic fingers on gripper_base. Made-up but physically valid inertias. -->
<robot name="tree_arm">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="4.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.15" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="2.0" effort="150"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.01 -0.02 0.06" rpy="0.1 0 0.2"/><mass value="3.2"/><inertia ixx="0.015" ixy="0.001" ixz="0" iyy="0.014" iyz="0.0005" izz="0.009"/></inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.05 0 0.12" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.0" upper="2.0" velocity="2.0" effort="150"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.18 0.01 0.0"/><mass value="5.5"/><inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.08" iyz="0" izz="0.08"/></inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.4 0.0 0.0" rpy="0 0 -0.2"/><axis xyz="0 0.1 1"/>
    <limit lower="-2.5" upper="2.5" velocity="2.5" effort="100"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.15 0 0.02"/><mass value="2.6"/><inertia ixx="0.006" ixy="0" ixz="0" iyy="0.03" iyz="0.0002" izz="0.03"/></inertial>
  </link>

  <joint name="joint4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.35 0 0.02" rpy="0 1.5707963267948966 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="40"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 0.01 0.04"/><mass value="1.2"/><inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial>
  </link>

  <joint name="joint5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 0 0.09" rpy="-1.5707963267948966 0 0.4"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="40"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0 0.03"/><mass value="1.0"/><inertia ixx="0.0015" ixy="0" ixz="0" iyy="0.0015" iyz="0" izz="0.0008"/></inertial>
  </link>

  <joint name="joint6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0.02 0.08" rpy="1.5707963267948966 0 0"/><axis xyz="0.2 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3.0" effort="20"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.4"/><inertia ixx="0.0003" ixy="0" ixz="0" iyy="0.0003" iyz="0" izz="0.0004"/></inertial>
  </link>

  <!-- off the chain: a camera on the wrist -->
  <joint name="camera_joint" type="fixed">
    <parent link="link4"/><child link="camera_link"/>
    <origin xyz="0.05 0.04 0.02" rpy="0 -0.5 0"/>
  </joint>
  <link name="camera_link">
    <inertial><origin xyz="0.01 0 0"/><mass value="0.25"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0002"/></inertial>
  </link>

  <!-- on the chain: the gripper body and the tool frame between the fingers -->
  <joint name="flange_joint" type="fixed">
    <parent link="link6"/><child link="gripper_base"/>
    <origin xyz="0 0 0.03" rpy="0 0 0.785"/>
  </joint>
  <link name="gripper_base">
    <inertial><origin xyz="0 0 0.03"/><mass value="0.6"/><inertia ixx="0.0008" ixy="0" ixz="0" iyy="0.0008" iyz="0" izz="0.0005"/></inertial>
  </link>
  <joint name="tool_joint" type="fixed">
    <parent link="gripper_base"/><child link="tool"/>
    <origin xyz="0 0 0.11" rpy="0 0 0"/>
  </joint>
  <link name="tool"/>

  <!-- off the chain: two prismatic fingers -->
  <joint name="finger_left_joint" type="prismatic">
    <parent link="gripper_base"/><child link="finger_left"/>
    <origin xyz="0 0.01 0.07"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
  </joint>
  <link name="finger_left">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/></inertial>
  </link>
  <joint name="finger_right_joint" type="prismatic">
    <parent link="gripper_base"/><child link="finger_right"/>
    <origin xyz="0 -0.01 0.07"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="20"/>
  </joint>
  <link name="finger_right">
    <inertial><origin xyz="0 0 0.02"/><mass value="0.05"/><inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.00001" iyz="0" izz="0.000005"/></inertial>
  </link>
</robot>
