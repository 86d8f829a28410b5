<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>impact_common</name>
  <version>0.1.0</version>
  <description>rclpy plumbing shared by the impact suite's nodes: parameter tables, message checks, the node main loop.</description>
  <maintainer email="dev@impact-suite.invalid">Impact suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>impact_dynamics</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
