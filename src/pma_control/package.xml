<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_control</name>
  <version>0.1.0</version>
  <description>Computed torque and fuzzy torque control with muscle force allocation.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>pma_description</exec_depend>
  <exec_depend>pma_ros</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>proxsuite</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <!-- python-control: the gain design's margins (laws.py); rosdep installs it with pip -->
  <exec_depend>python-control-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>pma_lint</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>rosgraph_msgs</test_depend>
  <!-- scikit-fuzzy: the reference the fuzzy system is tested against (bench.py, tests); no
       rosdep key: pip, requirements-on-ros.txt -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
