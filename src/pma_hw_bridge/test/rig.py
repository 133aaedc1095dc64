"""
Test helpers: an in-process rig and node subprocesses with collected output.

The rig: the bridge node plus a peer node that commands, listens and calls.
"""

import subprocess
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from pma_hw_bridge.bridge_node import BridgeNode
from pma_ros.ros_common import joint_state_msg, STATE_QOS
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger


class Rig:
    def __init__(self, **params):
        self.bridge = BridgeNode(parameter_overrides=[Parameter(k, value=v)
                                                      for k, v in params.items()])
        self.peer = rclpy.create_node('bridge_test_peer')
        self.ex = SingleThreadedExecutor()
        self.ex.add_node(self.bridge)
        self.ex.add_node(self.peer)
        self.cmd = self.peer.create_publisher(JointState, 'pma/pressure_command', STATE_QOS)
        self.got = {k: [] for k in ('joint_states', 'pma/pressure', 'bridge/applied_pressure',
                                    'imu/scapula', 'imu/humerus', 'diag')}
        for topic in ('joint_states', 'pma/pressure', 'bridge/applied_pressure'):
            self.peer.create_subscription(JointState, topic,
                                          lambda m, k=topic: self.got[k].append(m), STATE_QOS)
        for topic in ('imu/scapula', 'imu/humerus'):
            self.peer.create_subscription(Imu, topic,
                                          lambda m, k=topic: self.got[k].append(m), STATE_QOS)
        self.peer.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.got['diag'].append(m), 10)
        self.clients = {s: self.peer.create_client(Trigger, f'bridge/{s}')
                        for s in ('emergency_stop', 'reset', 'zero_imus')}

    @property
    def sup(self):
        return self.bridge.out.sup

    @property
    def names(self):
        """Return the bridge's muscle names (known once it is configured)."""
        return list(self.bridge.muscles)

    def spin(self, seconds: float, every=None, period: float = 0.01, until=None) -> bool:
        """Spin both nodes; call every() each period; stop early when until() is true."""
        end = time.monotonic() + seconds
        next_call = time.monotonic()
        while time.monotonic() < end:
            if every is not None and time.monotonic() >= next_call:
                every()
                next_call += period
            self.ex.spin_once(timeout_sec=0.002)
            if until is not None and until():
                return True
        return until is None

    def command(self, pressures, names=None):
        self.cmd.publish(joint_state_msg(names or self.names, self.peer.get_clock().now()
                                         .to_msg(), effort=pressures))

    def call(self, service: str):
        client = self.clients[service]
        assert client.wait_for_service(timeout_sec=5.0)
        fut = client.call_async(Trigger.Request())
        self.spin(5.0, until=fut.done)
        return fut.result()

    def diag_value(self, key: str, status: str = 'bridge: valves'):
        for arr in reversed(self.got['diag']):
            for st in arr.status:
                if st.name == status:
                    for kv in st.values:
                        if kv.key == key:
                            return kv.value
        return None

    def close(self):
        self.ex.remove_node(self.bridge)
        self.bridge.destroy_node()
        self.peer.destroy_node()
        self.ex.shutdown()


def wait_connected(rig: Rig, timeout: float = 5.0) -> None:
    """Until the bridge's command subscription sees the peer's publisher."""
    assert rig.spin(timeout, until=lambda: rig.cmd.get_subscription_count() > 0)


def raw_codes(pressures, p_max, scale_mv=10000.0 / 65536, volts_per_pa=1e-5):
    """Return what a correct bridge writes to a 16-bit 0-10 V DAC behind a VPPM calibration."""
    p = np.clip(np.asarray(pressures, dtype=float), 0, p_max)
    codes = np.rint(p * volts_per_pa * 1000 / scale_mv)
    return list(np.minimum(codes, np.floor(p_max * volts_per_pa * 1000 / scale_mv)).astype(int))


def start_node(module: str, env: dict, *params, remaps=()):
    """`python -m module --ros-args -p ... -r ...`: as `ros2 run` starts a node's main()."""
    args = [sys.executable, '-m', module, '--ros-args']
    for p in params:
        args += ['-p', p]
    for r in remaps:
        args += ['-r', r]
    return subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


class Output:
    """Collects a process's output lines in a thread (so the test can wait for one)."""

    def __init__(self, proc):
        self.lines = []
        self._t = threading.Thread(target=lambda: self.lines.extend(iter(proc.stdout.readline,
                                                                          '')), daemon=True)
        self._t.start()

    def wait_for(self, text, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if any(text in line for line in list(self.lines)):
                return True
            time.sleep(0.01)
        return False

    def text(self):
        self._t.join(5.0)
        return ''.join(self.lines)
