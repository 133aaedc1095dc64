"""Helpers for tests that start ROS nodes: an isolated DDS environment per test.

No rclpy import. Every test that starts nodes (in-process or as subprocesses) takes its
environment from `ros_test_env()`: discovery stays on loopback, and the domain id is one that no
other test process of this run is using (an exclusive lock file per domain id).
"""

import fcntl
import os
import tempfile

_held = []  # lock files kept open for the life of the test process


def free_domain_id(lo: int = 10, hi: int = 200) -> int:
    """A ROS_DOMAIN_ID in [lo, hi) that no other process on this machine holds a lock on."""
    start = os.getpid() % (hi - lo)
    for k in range(hi - lo):
        dom = lo + (start + k) % (hi - lo)
        path = os.path.join(tempfile.gettempdir(), f"pma_ros_domain_{dom}.lock")
        f = open(path, "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _held.append(f)
        return dom
    raise RuntimeError("no free ROS domain id")


def ros_test_env(extra: dict = None) -> dict:
    """os.environ plus LOCALHOST discovery and a fresh exclusive ROS_DOMAIN_ID."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(free_domain_id())
    env.setdefault("PYTHONUNBUFFERED", "1")
    if extra:
        env.update(extra)
    return env


def isolate_this_process() -> int:
    """Put this process (for in-process rclpy tests) on loopback and a fresh domain."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    dom = free_domain_id()
    os.environ["ROS_DOMAIN_ID"] = str(dom)
    return dom
