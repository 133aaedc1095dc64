"""sim.launch.yaml with the real, installed nodes: the whole graph in lockstep, recorded."""

import os

import pytest

from conftest import installed_env
from pma_bringup.launch_file import LaunchFileError
from pma_bringup.launch_runner import LaunchRunner, executable_path, find_launch_file

NODES = [("pma_bringup", "recorder"), ("pma_description", "description_publisher"),
         ("pma_planner", "planner"), ("pma_control", "controller"), ("pma_sim", "mujoco_sim")]


def test_sim_launch_runs_the_whole_graph_in_lockstep(tmp_path):
    pytest.importorskip("rclpy")
    try:
        for pkg, exe in NODES:
            executable_path(pkg, exe)
        launch = find_launch_file("sim.launch.yaml")
    except LaunchFileError as exc:
        pytest.skip(f"workspace not fully built: {exc}")
    env = installed_env([p for p, _ in NODES])
    overrides = tmp_path / "run.yaml"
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
    out = tmp_path / "bag"
    runner = LaunchRunner(launch, {"bag": str(out), "overrides": str(overrides)}, env=env,
                          log_dir=str(tmp_path / "logs"), echo=lambda line: None)
    code = runner.run(timeout=120.0)
    logs = {f: open(tmp_path / "logs" / f).read()[-2000:] for f in os.listdir(tmp_path / "logs")}
    assert code == 0, logs
    assert runner.shutdown_reason == "'mujoco_sim' exited (exit code 0)"

    from rosbags.rosbag2 import Reader

    from pma_bringup.bag import typestore
    ts = typestore()
    stamps = {}
    with Reader(str(out)) as r:
        for c, _, raw in r.messages():
            msg = ts.deserialize_cdr(raw, c.msgtype)
            if hasattr(msg, "header"):
                stamps.setdefault(c.topic, []).append(msg.header.stamp.sec * 10**9
                                                      + msg.header.stamp.nanosec)
            else:
                stamps.setdefault(c.topic, []).append(None)
    truth = stamps["/sim/ground_truth/joint_states"]
    # every lockstep step from t = 0 to max_sim_time_s, 2 ms apart, none lost
    assert truth == [2_000_000 * k for k in range(201)]
    assert set(stamps["/pma/pressure_command"]) <= set(truth)
    assert len(stamps["/reference_trajectory"]) == 1
    assert len(stamps["/robot_description"]) == 1
