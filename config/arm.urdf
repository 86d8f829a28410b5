<?xml version="1.0"?>
<!--
  The 3-DOF planar arm of Gertz, Kim, Khosla, "Exploiting Redundancy to Reduce Impact Force",
  Table 1. Three revolute joints about z; each link lies along its frame's x axis with its
  centre of mass at the midpoint. Inertias are about the centre of mass, principal axes along
  the link frame (x along the link). The end-effector body (0.96 kg, 0.08 m) continues link 3,
  and the `tip` frame sits at its far end, 0.92 + 0.08 = 1.00 m from joint 3.
  Joint limits are not given by the paper: +-pi on every joint; effort limits are generous
  (the controller's torque_limit parameter is what saturates).
-->
<robot name="gkk_planar_3r">
  <link name="world"/>

  <joint name="joint1" type="revolute">
    <parent link="world"/>
    <child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="10"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0054" ixy="0" ixz="0" iyy="1.0027" iyz="0" izz="1.0027"/>
    </inertial>
  </link>

  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.5 0 0" rpy="0 0 0"/>
      <mass value="12.0"/>
      <inertia ixx="0.0054" ixy="0" ixz="0" iyy="1.0027" iyz="0" izz="1.0027"/>
    </inertial>
  </link>

  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14159265" upper="3.14159265" effort="1000" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.46 0 0" rpy="0 0 0"/>
      <mass value="11.04"/>
      <inertia ixx="0.00497" ixy="0" ixz="0" iyy="0.78117" iyz="0" izz="0.78117"/>
    </inertial>
  </link>

  <joint name="ee_joint" type="fixed">
    <parent link="link3"/>
    <child link="end_effector"/>
    <origin xyz="0.92 0 0" rpy="0 0 0"/>
  </joint>
  <link name="end_effector">
    <inertial>
      <origin xyz="0.04 0 0" rpy="0 0 0"/>
      <mass value="0.96"/>
      <inertia ixx="0.00019" ixy="0" ixz="0" iyy="0.00061" iyz="0" izz="0.00061"/>
    </inertial>
  </link>

  <joint name="tip_joint" type="fixed">
    <parent link="end_effector"/>
    <child link="tip"/>
    <origin xyz="0.08 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
