<?xml version="1.0"?>
<!--
  A 6-joint arm carrying bodies off its chain, written for velkin's tests (the numbers are invented,
  physically valid: positive masses, inertia tensors satisfying the triangle inequality).

  Chain base_link -> tool0: joints j1..j6, then the fixed flange and tool0.
  Off the chain, each carried by the chain link it hangs from:
  - fixed:   cable_guide on link2, camera (+ its massless optical frame) on link4, ft_sensor then
             gripper_body below the flange;
  - movable: left_finger (prismatic) and right_jaw (revolute, with a fixed pad) on gripper_body,
             left_finger_inner mimicking left_finger;
  - on the base (carried by no joint of the chain): a pedestal lamp.
-->
<robot name="arm_with_gripper">
  <link name="base_link">
    <inertial><origin xyz="0 0 0.05"/><mass value="4.0"/><inertia ixx="0.02" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.03"/></inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0.16" rpy="0 0 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="150"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.01 -0.02 0.03" rpy="0.2 -0.1 0.4"/><mass value="3.7"/>
      <inertia ixx="0.010" ixy="0.0005" ixz="-0.0002" iyy="0.012" iyz="0.0003" izz="0.009"/></inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0.02 0.11 0.05" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="150"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.21 0.0 0.09" rpy="0 0.05 0"/><mass value="8.1"/>
      <inertia ixx="0.015" ixy="-0.0001" ixz="0.0002" iyy="0.33" iyz="0.0001" izz="0.33"/></inertial>
  </link>
  <joint name="cable_guide_fixed" type="fixed">
    <parent link="link2"/><child link="cable_guide"/>
    <origin xyz="0.25 0.04 0.12" rpy="0.3 0.2 -0.7"/>
  </joint>
  <link name="cable_guide">
    <inertial><origin xyz="0.01 0 0.005"/><mass value="0.45"/>
      <inertia ixx="0.0004" ixy="0.00002" ixz="0" iyy="0.0006" iyz="0" izz="0.0007"/></inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="0.425 0 0.01" rpy="0 0 0.1"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="150"/>
  </joint>
  <link name="link3">
    <inertial><origin xyz="0.18 0.01 0.02" rpy="0.1 0 0"/><mass value="2.8"/>
      <inertia ixx="0.004" ixy="0.0001" ixz="0.0013" iyy="0.079" iyz="0" izz="0.078"/></inertial>
  </link>

  <joint name="j4" type="revolute">
    <parent link="link3"/><child link="link4"/>
    <origin xyz="0.39 0 0.13" rpy="0 0 0"/><axis xyz="0 0.2 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="28"/>
  </joint>
  <link name="link4">
    <inertial><origin xyz="0 -0.01 0.016" rpy="1.5707963267948966 0 0"/><mass value="1.37"/>
      <inertia ixx="0.0017" ixy="0" ixz="0" iyy="0.0014" iyz="0.0001" izz="0.0013"/></inertial>
  </link>
  <joint name="camera_fixed" type="fixed">
    <parent link="link4"/><child link="camera"/>
    <origin xyz="0.05 0.07 0.02" rpy="-1.2 0.4 0.9"/>
  </joint>
  <link name="camera">
    <inertial><origin xyz="0.0 0.02 0.01" rpy="0 0.3 0"/><mass value="0.32"/>
      <inertia ixx="0.0003" ixy="0.00001" ixz="0" iyy="0.00021" iyz="0.00002" izz="0.00025"/></inertial>
  </link>
  <joint name="camera_optical_fixed" type="fixed">
    <parent link="camera"/><child link="camera_optical_frame"/>
    <origin xyz="0 0.01 0" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>
  <link name="camera_optical_frame"/>

  <joint name="j5" type="revolute">
    <parent link="link4"/><child link="link5"/>
    <origin xyz="0 -0.1 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="28"/>
  </joint>
  <link name="link5">
    <inertial><origin xyz="0 0.016 -0.002" rpy="-1.5707963267948966 0 0"/><mass value="1.3"/>
      <inertia ixx="0.0014" ixy="0" ixz="0" iyy="0.0013" iyz="-0.00005" izz="0.001"/></inertial>
  </link>

  <joint name="j6" type="revolute">
    <parent link="link5"/><child link="link6"/>
    <origin xyz="0 0.1 0" rpy="-1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.1" upper="3.1" velocity="3" effort="28"/>
  </joint>
  <link name="link6">
    <inertial><origin xyz="0 0 -0.001"/><mass value="0.37"/>
      <inertia ixx="0.00019" ixy="0" ixz="0" iyy="0.00019" iyz="0" izz="0.00026"/></inertial>
  </link>
  <joint name="flange_fixed" type="fixed">
    <parent link="link6"/><child link="flange"/>
    <origin xyz="0 0 0.01" rpy="0 0 0.7853981633974483"/>
  </joint>
  <link name="flange">
    <inertial><origin xyz="0 0 0.004"/><mass value="0.12"/>
      <inertia ixx="0.00002" ixy="0" ixz="0" iyy="0.00002" iyz="0" izz="0.00003"/></inertial>
  </link>
  <joint name="tool0_fixed" type="fixed">
    <parent link="flange"/><child link="tool0"/>
    <origin xyz="0 0 0.16" rpy="0 0 0"/>
  </joint>
  <link name="tool0"/>

  <joint name="ft_sensor_fixed" type="fixed">
    <parent link="flange"/><child link="ft_sensor"/>
    <origin xyz="0 0 0.002" rpy="0 0 -0.5"/>
  </joint>
  <link name="ft_sensor">
    <inertial><origin xyz="0.001 0 0.018"/><mass value="0.3"/>
      <inertia ixx="0.00012" ixy="0" ixz="0" iyy="0.00012" iyz="0" izz="0.00018"/></inertial>
  </link>
  <joint name="gripper_fixed" type="fixed">
    <parent link="ft_sensor"/><child link="gripper_body"/>
    <origin xyz="0.003 -0.002 0.038" rpy="0.05 0 0.2"/>
  </joint>
  <link name="gripper_body">
    <inertial><origin xyz="0.004 0.002 0.045" rpy="0 0 0.3"/><mass value="0.9"/>
      <inertia ixx="0.0011" ixy="0.00003" ixz="0.00002" iyy="0.0009" iyz="-0.00001" izz="0.0006"/></inertial>
  </link>

  <joint name="left_finger_joint" type="prismatic">
    <parent link="gripper_body"/><child link="left_finger"/>
    <origin xyz="0 0.02 0.09" rpy="0 0 0.1"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" velocity="0.1" effort="40"/>
  </joint>
  <link name="left_finger">
    <inertial><origin xyz="0 0.008 0.025" rpy="0.2 0 0"/><mass value="0.11"/>
      <inertia ixx="0.00003" ixy="0" ixz="0" iyy="0.00002" iyz="0.000003" izz="0.000015"/></inertial>
  </link>
  <joint name="left_finger_inner_joint" type="prismatic">
    <parent link="gripper_body"/><child link="left_finger_inner"/>
    <origin xyz="0 -0.01 0.08"/><axis xyz="0 1 0.3"/>
    <mimic joint="left_finger_joint" multiplier="-0.5" offset="0.004"/>
    <limit lower="-0.02" upper="0.02" velocity="0.1" effort="40"/>
  </joint>
  <link name="left_finger_inner">
    <inertial><origin xyz="0 0.004 0.012"/><mass value="0.06"/>
      <inertia ixx="0.00001" ixy="0" ixz="0" iyy="0.000008" iyz="0" izz="0.000006"/></inertial>
  </link>

  <joint name="right_jaw_joint" type="revolute">
    <parent link="gripper_body"/><child link="right_jaw"/>
    <origin xyz="0.01 -0.025 0.085" rpy="0 0.1 0"/><axis xyz="1 0 0.2"/>
    <limit lower="-0.8" upper="0.8" velocity="1" effort="10"/>
  </joint>
  <link name="right_jaw">
    <inertial><origin xyz="0 -0.01 0.03" rpy="0 0 -0.3"/><mass value="0.14"/>
      <inertia ixx="0.00004" ixy="0.000002" ixz="0" iyy="0.00003" iyz="0" izz="0.00002"/></inertial>
  </link>
  <joint name="right_pad_fixed" type="fixed">
    <parent link="right_jaw"/><child link="right_pad"/>
    <origin xyz="0 -0.004 0.055" rpy="0.4 0 0"/>
  </joint>
  <link name="right_pad">
    <inertial><origin xyz="0 0 0.004"/><mass value="0.05"/>
      <inertia ixx="0.000004" ixy="0" ixz="0" iyy="0.000004" iyz="0" izz="0.000002"/></inertial>
  </link>

  <joint name="lamp_fixed" type="fixed">
    <parent link="base_link"/><child link="lamp"/>
    <origin xyz="0.2 0 0.1"/>
  </joint>
  <link name="lamp">
    <inertial><mass value="2.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
