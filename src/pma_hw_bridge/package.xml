<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_hw_bridge</name>
  <version>0.1.0</version>
  <description>Hardware bridge: proportional valves through D/A outputs, gyroscope feedback, safety.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>pma_description</exec_depend>
  <exec_depend>pma_ros</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- the lifecycle services (rclpy.lifecycle); the tests call them -->
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-serial</exec_depend>
  <exec_depend>python3-pymodbus</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>pma_lint</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>trajectory_msgs</test_depend>
  <!-- test_closed_loop.py: the controller driving the bridge, the simulator as the rig -->
  <test_depend>pma_sim</test_depend>
  <test_depend>pma_control</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
