<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_ros</name>
  <version>0.1.0</version>
  <description>The ROS shell shared by the nodes: topics and their QoS, parameters, message helpers, diagnostics, the spin loop; description_publisher.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys of every import (pma_bringup test_package_manifests.py checks them) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>pma_description</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- the message types named in topics.py -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>pma_lint</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
