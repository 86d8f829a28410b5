<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>impact_dynamics</name>
  <version>0.1.0</version>
  <description>The mathematics of "Exploiting Redundancy to Reduce Impact Force" on Pinocchio. No ROS imports.</description>
  <maintainer email="dev@impact-suite.invalid">Impact suite developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>  <!-- matrix exponential of sampled_impact.py -->
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-yaml</exec_depend>  <!-- config/body_regions.yaml -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
