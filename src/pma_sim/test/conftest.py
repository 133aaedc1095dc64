"""One rclpy context for the node tests, on loopback and a domain id of this run's own."""

import pytest


@pytest.fixture(scope="session")
def ros():
    from pma_description.testing import isolate_this_process
    isolate_this_process()            # subprocesses inherit the domain through os.environ
    import rclpy
    rclpy.init()
    yield rclpy
    rclpy.try_shutdown()
