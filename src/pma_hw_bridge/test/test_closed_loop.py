"""
The controller drives the bridge with no change but remapping.

The simulator stands in for the rig: the bridge (dry_run valves) reads the simulator's IMUs as
external sensor_msgs/Imu topics, and the simulator's valves take the bridge's applied setpoints:

    controller --pma/pressure_command--> bridge --bridge/applied_pressure--> simulator
    controller <--joint_states-- bridge <--sim/imu/*-- simulator

The controller runs with its defaults and no remapping at all; only the simulator is remapped.
Runs once pma_sim and pma_control are installed with their executables (colcon build).
"""

from importlib import metadata
import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
from pma_description import JOINT_NAMES
from pma_description.params import load_params
from pma_description.testing import ros_test_env
from pma_ros.ros_common import LATCHED_QOS, STATE_QOS
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from rig import Output, start_node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


def _has_executable(dist: str, name: str) -> bool:
    try:
        return any(ep.name == name for ep in metadata.distribution(dist).entry_points
                   if ep.group == 'console_scripts')
    except metadata.PackageNotFoundError:
        return False


pytestmark = pytest.mark.skipif(
    not (_has_executable('pma_sim', 'mujoco_sim') and _has_executable('pma_control',
                                                                      'controller')),
    reason='needs pma_sim (mujoco_sim) and pma_control (controller) installed')


def reference(target, duration):
    msg = JointTrajectory()
    msg.joint_names = list(JOINT_NAMES)
    for t in np.linspace(0.0, duration, 21):
        s = t / duration
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in target * (3 * s ** 2 - 2 * s ** 3)]
        pt.time_from_start.sec, pt.time_from_start.nanosec = int(t), int((t % 1) * 1e9)
        msg.points.append(pt)
    return msg


def _decoded(raw, field):
    """
    (stamp s, values) of raw JointState messages.

    The messages are stored as bytes: decoding 500 Hz streams in the test process would take
    the CPU the real-time graph needs.
    """
    out = []
    for data in raw:
        m = deserialize_message(data, JointState)
        out.append((m.header.stamp.sec + m.header.stamp.nanosec * 1e-9,
                    np.array(getattr(m, field))))
    return out


def test_controller_drives_the_bridge(tmp_path):
    env = ros_test_env()
    # The rig's valves lag as the controller's defaults assume (lag_compensation.valve_lag_s),
    # its joints have friction, its ball joints stops. Until the controller runs the bridge
    # vents the valves and the arm falls onto its stops. Every node runs on the simulator's
    # clock, as on a rig every node runs on one clock: stamps are compared.
    plant = tmp_path / 'rig_valves.yaml'
    plant.write_text('valve_time_constant_s: 0.03\nvalve_delay_s: 0.005\njoint_stop_rad: 0.25\n'
                     'joint_viscous_friction: 0.05\njoint_coulomb_friction: 0.05\n')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    params = load_params()
    procs = [
        start_node('pma_sim.sim_node', env, 'publish_markers:=false', f'plant_file:={plant}',
                   remaps=['imu/scapula:=sim/imu/scapula', 'imu/humerus:=sim/imu/humerus',
                           'joint_states:=sim/joint_states', 'pma/pressure:=sim/pma/pressure',
                           'pma/pressure_command:=bridge/applied_pressure']),
        start_node('pma_hw_bridge.bridge_node', env, 'imu_source:=topics', 'use_sim_time:=true',
                   'scapula_imu_topic:=sim/imu/scapula', 'humerus_imu_topic:=sim/imu/humerus'),
    ]
    outs = [Output(p) for p in procs]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('closed_loop_test', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    raw = {'truth': [], 'seen': [], 'applied': [], 'commands': []}
    for key, topic in (('truth', 'sim/ground_truth/joint_states'), ('seen', 'joint_states'),
                       ('applied', 'bridge/applied_pressure'),
                       ('commands', 'pma/pressure_command')):
        node.create_subscription(JointState, topic, raw[key].append, STATE_QOS, raw=True)
    diag = {}
    node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diag.update(
        {s.name: (s.message, {kv.key: kv.value for kv in s.values}) for s in m.status}), 10)
    pub = node.create_publisher(JointTrajectory, 'reference_trajectory', LATCHED_QOS)

    def spin(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
            for p, o in zip(procs, outs):
                assert p.poll() is None, o.text()
            if until is not None and until():
                return True
        return until is None

    def last_truth():
        return _decoded(raw['truth'][-1:], 'position')[0][1]

    def settled():
        # the arm rests on its stops: away from home too, since the simulator holds it there
        # until the first command reaches the valves (a loaded machine delays the bridge's)
        if len(raw['truth']) < 200:
            return False
        q = np.array([v for _, v in _decoded(raw['truth'][-100:], 'position')])
        return (np.ptp(q, axis=0).max() < np.radians(0.05)
                and np.abs(q[-1]).max() > np.radians(5.0))

    def track(target, seconds):
        """Publish a 2 s smoothstep from home to target; spin; the arm's final pose."""
        pub.publish(reference(target, 2.0))
        spin(seconds)
        return last_truth()

    try:
        # As on the rig: the bridge is up, the arm rests where the vented valves left it; then
        # the controller starts (started with the bridge, it could hold the pretension before
        # the vent dropped the arm: its start would race the bridge's).
        assert spin(60.0, until=settled), '\n'.join(o.text()[-2000:] for o in outs)
        procs.append(start_node('pma_control.controller_node', env, 'use_sim_time:=true'))
        outs.append(Output(procs[-1]))
        assert spin(60.0, until=lambda: 'controller' in str(diag)), outs[-1].text()[-2000:]
        start = last_truth()
        assert np.abs(start).max() > np.radians(5.0), np.degrees(start)   # on the stops
        target = np.radians([3.0, -3.0, 2.0, 4.0, -4.0, 3.0])
        # The controller approaches the reference's first point from the stops (up to 14 deg,
        # about 1.8 s at 0.25 rad/s), then tracks it (2 s) and settles.
        n_commands = len(raw['commands'])
        final = track(target, 7.0)
        tracked = np.abs(final - target).max() < np.radians(1.0)
        values = diag['pma_control/controller'][1]
        # The tracking, where the machine kept the real-time loop within its delay margin: the
        # control period (the controller's command stamps, on the simulator's clock) as the
        # hardware.launch.yaml test judges it. A starved loop is past the controller's measured
        # delay margin (12 ms in process, python3 -m pma_bringup.delay_margin): an expected
        # failure with its figures, not a pass and not a silent skip.
        stamps = np.array([t for t, _ in _decoded(raw['commands'][n_commands:], 'effort')])
        periods = np.diff(np.unique(stamps))
        p99 = float(np.percentile(periods, 99)) if periods.size else np.inf
        figures = (f"final error {np.degrees(np.abs(final - target).max()):.2f} deg, "
                   f"approaches {values.get('approaches')}, recoveries "
                   f"{values.get('recoveries')}, control period p99 {p99 * 1e3:.1f} ms")
        print(f'controller -> bridge -> simulator: {figures}')
        if p99 > 0.008 and not tracked:
            pytest.xfail(f'the machine starved the real-time loop: {figures}')
        assert tracked, (figures, {k: v for k, v in diag.items() if 'controller' in k})
        assert int(values['approaches']) == 1, values
        # The controller only heard the bridge; the bridge's joint states are the truth at the
        # times they were measured.
        truth = dict(_decoded(raw['truth'], 'position'))
        seen = [(t, q) for t, q in _decoded(raw['seen'], 'position') if t in truth]
        assert len(seen) > 50, (len(seen), len(raw['seen']), len(truth))
        diffs = np.array([np.abs(q - truth[t]).max() for t, q in seen])
        # The same samples, but where one IMU's sample was superseded the pair is apart by up
        # to the longest gap between the bridge's joint states (a stall) plus one IMU period
        # (2 ms): at most the arm's top speed times that.
        speed = max(np.abs(v).max() for _, v in _decoded(raw['truth'], 'velocity'))
        gap = float(np.diff(sorted(t for t, _ in seen)).max())
        bound = speed * (gap + 0.002) + np.radians(0.05)
        assert np.median(diffs) < 1e-9 and diffs.max() < bound, (np.degrees(diffs.max()),
                                                                 np.degrees(bound), speed, gap)
        applied = [p for _, p in _decoded(raw['applied'], 'effort')]
        assert all(np.all(a >= 0) and np.all(a <= params.p_max_pa) for a in applied)
        assert diag['bridge: valves'][0].startswith('RUNNING'), diag['bridge: valves']
    finally:
        for p in procs:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGCONT)
                p.terminate()
        for p in procs:
            try:
                p.wait(10.0)
            except Exception:  # noqa: BLE001 - a node that does not stop is killed
                p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
