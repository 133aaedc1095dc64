import os
import sys

import pytest

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAUNCH_DIR = os.path.join(PKG_DIR, "launch")
CONFIG_DIR = os.path.join(PKG_DIR, "config")


def source_share(pkg):
    """find-pkg-share for the source tree: pma_bringup's own files, others a stand-in path."""
    if pkg == "pma_bringup":
        return PKG_DIR
    return f"/share/{pkg}"


def python_path_env(env):
    """env with PYTHONPATH so a child process imports the same pma_* modules as this one."""
    import pma_bringup
    import pma_description
    roots = [os.path.dirname(os.path.dirname(os.path.abspath(m.__file__)))
             for m in (pma_bringup, pma_description)]
    env = dict(env)
    env["PYTHONPATH"] = os.pathsep.join(roots + [p for p in sys.path if p])
    return env


@pytest.fixture
def ros_env():
    from pma_description.testing import ros_test_env
    return python_path_env(ros_test_env())
