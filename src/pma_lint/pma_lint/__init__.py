"""
The workspace's code style test, as ament_flake8 and ament_pep257 check a ROS 2 package.

- `ruff_rules.toml`: the rules, with ruff standing in for flake8 and pydocstyle (it says which
  ament rule each selection stands for). The workspace's root ruff.toml extends it; its name is
  none that ruff looks for itself, so ruff finds one configuration in the workspace, the root's.
- `ruff_check`: runs ruff with them; each package's test/test_lint.py is
  `check(__file__)` (pma_lint is its <test_depend>), as ament_flake8's `main_with_errors`.
"""
