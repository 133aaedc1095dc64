"""sim.launch.yaml with the real, installed nodes: the whole graph in lockstep, recorded."""

import os

from conftest import installed_env
from pma_bringup.launch_file import LaunchFileError
from pma_bringup.launch_runner import executable_path, find_launch_file, LaunchRunner
import pytest

NODES = [('pma_bringup', 'recorder'), ('pma_ros', 'description_publisher'),
         ('pma_planner', 'planner'), ('pma_control', 'controller'), ('pma_sim', 'mujoco_sim'),
         ('pma_hw_bridge', 'bridge')]


def installed_graph(launch_file):
    """Return the installed launch file and an env running the installed nodes, or skip."""
    pytest.importorskip('rclpy')
    try:
        for pkg, exe in NODES:
            executable_path(pkg, exe)
        launch = find_launch_file(launch_file)
    except LaunchFileError as exc:
        pytest.skip(f'workspace not fully built: {exc}')
    return launch, installed_env([p for p, _ in NODES] + ['pma_description'])


def read_topics(bag_dir):
    from pma_bringup.bag import typestore
    from rosbags.rosbag2 import Reader
    ts = typestore()
    out = {}
    with Reader(str(bag_dir)) as r:
        for c, _, raw in r.messages():
            out.setdefault(c.topic, []).append(ts.deserialize_cdr(raw, c.msgtype))
    return out


def test_sim_launch_runs_the_whole_graph_in_lockstep(tmp_path):
    launch, env = installed_graph('sim.launch.yaml')
    overrides = tmp_path / 'run.yaml'
    overrides.write_text("""
mujoco_sim:
  ros__parameters:
    max_sim_time_s: 0.4
planner:
  ros__parameters:
    scenario: joint_sine
    method: dls
    duration_s: 2.0
""")
    out = tmp_path / 'bag'
    runner = LaunchRunner(launch, {'bag': str(out), 'overrides': str(overrides)}, env=env,
                          log_dir=str(tmp_path / 'logs'), echo=lambda line: None)
    code = runner.run(timeout=120.0)
    logs = {f: open(tmp_path / 'logs' / f).read()[-2000:] for f in os.listdir(tmp_path / 'logs')}
    assert code == 0, logs
    assert runner.shutdown_reason == "'mujoco_sim' exited (exit code 0)"

    topics = read_topics(out)
    stamps = {t: [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs]
              for t, msgs in topics.items() if hasattr(msgs[0], 'header')}
    truth = stamps['/sim/ground_truth/joint_states']
    # every lockstep step from t = 0 to max_sim_time_s, 2 ms apart, none lost
    assert truth == [2_000_000 * k for k in range(201)]
    assert set(stamps['/pma/pressure_command']) <= set(truth)
    assert len(topics['/reference_trajectory']) == 1
    assert len(topics['/robot_description']) == 1


def test_twin_launch_shadows_the_rig_under_twin(tmp_path):
    """
    The rig with the simulator under /twin driven by the same pressure commands.

    The rig: bridge, dry-run valves, no gyroscopes. Nothing of the twin leaks into the rig's
    topics.
    """
    import time
    launch, env = installed_graph('twin.launch.yaml')
    overrides = tmp_path / 'rig.yaml'
    overrides.write_text("""
bridge:
  ros__parameters:
    backend: dry_run
    imu_source: none
planner:
  ros__parameters:
    scenario: joint_sine
    method: dls
    duration_s: 2.0
""")
    out = tmp_path / 'bag'
    runner = LaunchRunner(launch, {'bag': str(out), 'overrides': str(overrides)}, env=env,
                          log_dir=str(tmp_path / 'logs'), echo=lambda line: None)
    runner.start()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not runner.finished:
            log = os.path.join(tmp_path, 'logs', 'twin__mujoco_sim.log')
            if os.path.exists(log) and os.path.getsize(log) > 0:
                break
            time.sleep(0.2)
        # The twin runs in real time: wait until its states and the commands reach a completed
        # chunk of the bag (the recorder closes one each flush_period_s), not for a fixed time.
        while time.monotonic() < deadline and not runner.finished:
            try:
                got = read_topics(out)
                if got.get('/twin/joint_states') and got.get('/pma/pressure_command'):
                    break
            except Exception:  # no metadata.yaml yet
                pass
            time.sleep(0.3)
        assert all(runner.alive().values()), runner.alive()
    finally:
        code = runner.stop()
    assert code == 0, {f: open(tmp_path / 'logs' / f).read()[-2000:]
                       for f in os.listdir(tmp_path / 'logs')}
    topics = read_topics(out)
    assert topics['/pma/pressure_command']
    assert topics['/twin/joint_states'] and topics['/twin/sim/ground_truth/joint_states']
    assert '/joint_states' not in topics          # the rig has no gyroscopes here
    assert '/sim/ground_truth/joint_states' not in topics
