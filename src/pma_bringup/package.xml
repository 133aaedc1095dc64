<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_bringup</name>
  <version>0.1.0</version>
  <description>Launch files, recorder, and the paper's experiments end to end.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <!-- for `ros2 launch pma_bringup *.launch.yaml` on a real install -->
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>launch_yaml</exec_depend>
  <exec_depend>pma_description</exec_depend>
  <exec_depend>pma_ros</exec_depend>
  <exec_depend>pma_planner</exec_depend>
  <exec_depend>pma_control</exec_depend>
  <exec_depend>pma_sim</exec_depend>
  <exec_depend>pma_hw_bridge</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- python-control (robust_margins.py); rosdep installs it with pip -->
  <exec_depend>python-control-pip</exec_depend>
  <!-- dask[distributed] (pma-sweep): no rosdep key, pip (requirements-on-ros.txt) -->
  <exec_depend>python3-tqdm</exec_depend>

  <!-- tests also read bags with mcap + mcap-ros2-support (rosdep installs it with pip) -->
  <test_depend>mcap-ros2-support</test_depend>
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>pma_lint</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
