<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>impact_bringup</name>
  <version>0.1.0</version>
  <description>Main job: starts the suite's nodes, plans, runs impacts, records and plots.</description>
  <maintainer email="dev@impact-suite.invalid">Impact suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>impact_common</exec_depend>
  <exec_depend>impact_dynamics</exec_depend>
  <exec_depend>impact_interfaces</exec_depend>
  <exec_depend>impact_sim</exec_depend>
  <exec_depend>impact_control</exec_depend>
  <exec_depend>impact_planner</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
