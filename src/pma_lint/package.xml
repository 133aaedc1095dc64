<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pma_lint</name>
  <version>0.1.0</version>
  <description>The workspace's code style test, as ament_flake8 and ament_pep257 check a ROS 2 package: ruff with the rules of pma_lint/ruff_rules.toml, called from each package's test/test_lint.py.</description>
  <maintainer email="maintainers@pma-shoulder.invalid">PMA shoulder maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- rosdep keys of every import (pma_bringup test_package_manifests.py checks them) -->
  <!-- the linter ruff_check runs (`python -m ruff`; pinned in requirements-on-ros.txt) -->
  <exec_depend>python3-ruff-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
