<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_description</name>
  <version>0.1.0</version>
  <description>The bionic PMA shoulder as one source of truth: geometry, muscles, URDF/MJCF, Pinocchio dynamics.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys of every import (pma_bringup test_package_manifests.py checks them) -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>pinocchio</exec_depend>
  <exec_depend>python3-mujoco-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-ruff-pip</test_depend>
  <test_depend>pma_lint</test_depend>
  <test_depend>python3-yourdfpy-pip</test_depend>
  <!-- check_urdf -->
  <test_depend>liburdfdom-tools</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
