<?xml version="1.0"?>
<!--
  A planar 4R arm (four revolute joints about z), the suite's test case for a two-dimensional
  self-motion: a point of the plane is reached by a two-parameter family of configurations.
  Links are uniform rods along their frame's x axis: lengths 0.8, 0.8, 0.6 and 0.4 m (joint 4
  to the `tip` frame), masses 8, 8, 6 and 4 kg, centre of mass at the midpoint, izz = iyy =
  m L^2 / 12 about it (ixx small). Joints 2-4 are limited to +-2.6 rad (about 149 deg) so the
  limits cut the self-motion; joint 1 turns +-pi.
-->
<robot name="planar_4r">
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
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.426667" iyz="0" izz="0.426667"/>
    </inertial>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="10"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.4 0 0" rpy="0 0 0"/>
      <mass value="8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.426667" iyz="0" izz="0.426667"/>
    </inertial>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.8 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="10"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.3 0 0" rpy="0 0 0"/>
      <mass value="6"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.18" iyz="0" izz="0.18"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.6 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="1000" velocity="10"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.2 0 0" rpy="0 0 0"/>
      <mass value="4"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0533333" iyz="0" izz="0.0533333"/>
    </inertial>
  </link>
  <joint name="tip_joint" type="fixed">
    <parent link="link4"/>
    <child link="tip"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
