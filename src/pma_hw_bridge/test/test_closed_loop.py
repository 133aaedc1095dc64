"""The controller drives the bridge with no change but remapping.

The simulator stands in for the rig: the bridge (dry_run valves) reads the simulator's IMUs as
external sensor_msgs/Imu topics, and the simulator's valves take the bridge's applied setpoints:

    controller --pma/pressure_command--> bridge --bridge/applied_pressure--> simulator
    controller <--joint_states-- bridge <--sim/imu/*-- simulator

The controller runs with its defaults and no remapping at all; only the simulator is remapped.
Runs once pma_sim and pma_control are installed with their executables (colcon build).
"""

import os
import time
from importlib import metadata

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from pma_description import JOINT_NAMES
from pma_description.params import load_params
from pma_description.ros_common import LATCHED_QOS, STATE_QOS
from pma_description.testing import ros_test_env
from rig import Output, start_node


def _has_executable(dist: str, name: str) -> bool:
    try:
        return any(ep.name == name for ep in metadata.distribution(dist).entry_points
                   if ep.group == "console_scripts")
    except metadata.PackageNotFoundError:
        return False


pytestmark = pytest.mark.skipif(
    not (_has_executable("pma_sim", "mujoco_sim") and _has_executable("pma_control",
                                                                      "controller")),
    reason="needs pma_sim (mujoco_sim) and pma_control (controller) installed")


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


@pytest.mark.xfail(strict=True, reason=(
    "known defect: the loop controller -> bridge -> simulator oscillates between the stops "
    "(the simulator-only loop is stable in real time and in lockstep); see issue 6's note"))
def test_controller_drives_the_bridge(tmp_path):
    env = ros_test_env()
    # The rig's valves lag as the controller's defaults assume (lag_compensation.valve_lag_s):
    # its lead filter on a lag-free plant would only amplify. Until the controller runs the
    # bridge vents the valves and the arm rests on its stops. Every node runs on the
    # simulator's clock, as on a rig every node runs on one clock: stamps are compared.
    plant = tmp_path / "rig_valves.yaml"
    plant.write_text("valve_time_constant_s: 0.03\nvalve_delay_s: 0.005\njoint_stop_rad: 0.25\n")
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    params = load_params()
    procs = [
        start_node("pma_sim.sim_node", env, "publish_markers:=false", f"plant_file:={plant}",
                   remaps=["imu/scapula:=sim/imu/scapula", "imu/humerus:=sim/imu/humerus",
                           "joint_states:=sim/joint_states", "pma/pressure:=sim/pma/pressure",
                           "pma/pressure_command:=bridge/applied_pressure"]),
        start_node("pma_hw_bridge.bridge_node", env, "imu_source:=topics", "use_sim_time:=true",
                   "scapula_imu_topic:=sim/imu/scapula", "humerus_imu_topic:=sim/imu/humerus"),
        start_node("pma_control.controller_node", env, "use_sim_time:=true"),
    ]
    outs = [Output(p) for p in procs]
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("closed_loop_test", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    truth, seen, applied, states = [], [], [], []
    node.create_subscription(JointState, "sim/ground_truth/joint_states",
                             lambda m: truth.append(np.array(m.position)), STATE_QOS)
    node.create_subscription(JointState, "joint_states",
                             lambda m: seen.append(np.array(m.position)), STATE_QOS)
    node.create_subscription(JointState, "bridge/applied_pressure",
                             lambda m: applied.append(np.array(m.effort)), STATE_QOS)
    node.create_subscription(DiagnosticArray, "/diagnostics", lambda m: states.extend(
        s.message for s in m.status if s.name == "bridge: valves"), 10)
    pub = node.create_publisher(JointTrajectory, "reference_trajectory", LATCHED_QOS)

    def spin(seconds, until=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            ex.spin_once(timeout_sec=0.01)
            for p, o in zip(procs, outs):
                assert p.poll() is None, o.text()
            if until is not None and until():
                return True
        return until is None

    try:
        assert spin(30.0, until=lambda: len(seen) > 20 and len(applied) > 20), \
            "\n".join(o.text()[-2000:] for o in outs)
        target = np.radians([3.0, -3.0, 2.0, 4.0, -4.0, 3.0])
        pub.publish(reference(target, 2.0))
        spin(5.0)
        # The controller only heard the bridge; the bridge's joint states are the truth.
        assert np.abs(seen[-1] - truth[-1]).max() < np.radians(0.2), (
            np.degrees(np.array(truth[::max(1, len(truth) // 12)])).round(1))
        assert np.abs(truth[-1] - target).max() < np.radians(1.0), np.degrees(truth[-1])
        assert all(np.all(a >= 0) and np.all(a <= params.p_max_pa) for a in applied)
        assert states and states[-1].startswith("RUNNING"), states[-5:]
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            try:
                p.wait(10.0)
            except Exception:  # noqa: BLE001 - a node that does not stop is killed
                p.kill()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
