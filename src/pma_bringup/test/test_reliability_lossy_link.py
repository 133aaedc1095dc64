"""Message loss and delay (issue 8): the controller's joint states go through a relay
(lossy_relay.py, a process of its own) that drops 10 % of them and delays the rest by up to
5 ms, every state and command topic best effort, the graph in real time, the nominal plant
under the paper's fuzzy PD law. The closed loop stays stable: the simulator's ground truth
follows a joint-sine reference within a few degrees, and the figures are printed.

On a loaded machine a run may not be the link under test: a starved real-time simulator runs its
physics in one go when it gets the CPU back (a stall of the plant itself), and a starved relay
delivers states tens of ms late. The relay measures the link it really was and the simulator's
ground truth shows its stalls; such a run measures the machine, not the link, and is reported and
repeated (ATTEMPTS in all). With no run that delivered the link under test, the test is skipped,
saying why.
"""

import json
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from pma_bringup.launch_runner import LaunchRunner
from pma_bringup.realtime_graph import Listener, realtime_overrides, write_yaml
from test_graph import installed_graph
from test_reliability_node_loss import CONTROLLER, NOMINAL_VALVES, logs_of, ns

DROP = 0.10
MAX_DELAY_S = 0.005
BOUND_DEG = 3.0
RELAYED = "relayed/joint_states"
ATTEMPTS = 2
#: a run whose simulated time advanced more than this at once had a starved simulator
PLANT_STALL_S = 0.02
#: ... and one whose states were older than this (p99) when the relay sent them, a starved relay
LINK_SLACK_S = 0.005
RELAY = os.path.join(os.path.dirname(os.path.abspath(__file__)), "lossy_relay.py")
#: The paper's fuzzy PD law: the nominal plant is the controller's own model, so it needs neither
#: the integral action nor the gravity adaptation of the defaults. (With them this link gave up
#: to 5.7 deg and diverged in some runs, against 0.2-0.6 deg without: docs/faults.md.)
PAPER_LAW = {"ki": [0.0] * 6, "gravity_adaptation_rate": 0.0}


def graph_file(directory, overrides):
    """Controller and simulator of sim.launch.yaml, the controller's joint states remapped to
    the relay's output."""
    config = "$(find-pkg-share pma_bringup)/config/sim.yaml"
    node = lambda pkg, exe, name, **extra: {"node": dict(  # noqa: E731
        {"pkg": pkg, "exec": exe, "name": name, "output": "screen",
         "param": [{"from": config}, {"from": overrides}]}, **extra)}
    return write_yaml(f"{directory}/lossy.launch.yaml", {"launch": [
        node("pma_control", "controller", "controller",
             remap=[{"from": "joint_states", "to": RELAYED}]),
        node("pma_sim", "mujoco_sim", "mujoco_sim"),
    ]})


class Relay:
    """lossy_relay.py as a process: start() it, stop() it for its figures (a dict)."""

    def __init__(self, env, seed=8):
        self.cmd = [sys.executable, RELAY, "joint_states", RELAYED, str(DROP), str(MAX_DELAY_S),
                    str(seed)]
        self.env = env
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen(self.cmd, env=self.env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)

    def stop(self):
        self.proc.send_signal(signal.SIGINT)
        try:
            out, err = self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            out, err = self.proc.communicate()
        assert self.proc.returncode == 0, err[-2000:]
        return json.loads(out.strip().splitlines()[-1])


def home_reference():
    """Hold the home pose, starting at the controller's next step."""
    from builtin_interfaces.msg import Duration
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from pma_description import JOINT_NAMES
    msg = JointTrajectory(joint_names=list(JOINT_NAMES))
    msg.points = [JointTrajectoryPoint(positions=[0.0] * 6, velocities=[0.0] * 6,
                                       time_from_start=Duration(sec=s)) for s in (0, 1)]
    return msg


def sine_reference(start_ns):
    """The planner's joint sine (its own code), starting at start_ns of simulated time."""
    from pma_planner.config import load_config
    from pma_planner.plan import plan
    from pma_planner.planner_node import trajectory_msg
    result = plan(load_config(scenario="joint_sine", method="dls", duration_s=4.0,
                              lead_in_s=1.0))
    msg = trajectory_msg(result)
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start_ns, 1_000_000_000)
    return msg, result


def run_once(tmp_path, launch, env):
    """One run of the graph through the relay; returns the figures (dict)."""
    from sensor_msgs.msg import JointState
    from trajectory_msgs.msg import JointTrajectory

    from pma_description import JOINT_NAMES
    from pma_description.ros_common import LATCHED_QOS
    tmp_path.mkdir(parents=True, exist_ok=True)
    overrides = realtime_overrides(
        str(tmp_path), controller=dict(NOMINAL_VALVES, **PAPER_LAW, best_effort_qos=True),
        sim={"best_effort_qos": True})
    runner = LaunchRunner(graph_file(str(tmp_path), overrides), env=env,
                          log_dir=str(tmp_path / "logs"), echo=lambda line: None)
    listener = Listener(int(env["ROS_DOMAIN_ID"]),
                        {"sim/ground_truth/joint_states": JointState}, best_effort=True)
    relay = Relay(env)
    ref_pub = listener.node.create_publisher(JointTrajectory, "reference_trajectory",
                                             LATCHED_QOS)
    truth = listener.msgs["sim/ground_truth/joint_states"]
    relay.start()
    runner.start()
    try:
        # The simulator starts before the controller, and the pretension does not hold the arm
        # up: first bring it home and let it settle there, then the sine.
        assert listener.spin_until(lambda: len(truth) > 0 and listener.diag(CONTROLLER), 60), \
            logs_of(tmp_path)
        ref_pub.publish(home_reference())
        at_home = lambda: len(truth) > 200 and np.degrees(np.abs(  # noqa: E731
            [m.position for m in truth[-200:]])).max() < 1.0
        settled = listener.spin_until(at_home, 30)
        if settled:
            start_ns = ns(truth[-1].header.stamp) + 1_000_000_000
            msg, planned = sine_reference(start_ns)
            ref_pub.publish(msg)
            end_ns = start_ns + int(planned.t[-1] * 1e9)
            assert listener.spin_until(lambda: ns(truth[-1].header.stamp) > end_ns, 60), \
                (listener.diag(CONTROLLER), logs_of(tmp_path))
        diag = listener.diag(CONTROLLER)
        sim = listener.diag("mujoco_sim: plant")
        alive = runner.alive()
    finally:
        runner.stop()
        link = relay.stop()
        listener.close()
    assert all(alive.values()), alive                 # no node died of the link
    t = np.array([ns(m.header.stamp) for m in truth])
    out = {"relay": link, "link_p99_s": float(np.percentile(link["ages"], 99)),
           "diag": diag, "sim": sim,
           "plant_stall_s": float(np.diff(t).max()) * 1e-9}
    if not settled:
        out["error"] = "never settled at home"
        return out
    keep = (t >= start_ns) & (t <= end_ns)
    out["plant_stall_s"] = float(np.diff(t[keep]).max()) * 1e-9
    order = [list(truth[0].name).index(n) for n in JOINT_NAMES]
    q = np.array([m.position for m in truth])[keep][:, order]
    ref = np.stack([np.interp((t[keep] - start_ns) * 1e-9, planned.t, planned.q[:, j])
                    for j in range(6)], axis=1)
    err = np.degrees(np.abs(q - ref))
    out.update(samples=int(keep.sum()), window_s=(end_ns - start_ns) * 1e-9,
               max_deg=dict(zip(JOINT_NAMES, err.max(axis=0).round(3).tolist())),
               rms_deg=dict(zip(JOINT_NAMES, np.sqrt((err ** 2).mean(axis=0)).round(3)
                                .tolist())),
               worst_deg=float(err.max()))
    return out


def describe(r):
    relay = r["relay"]
    ages = np.array(relay["ages"]) * 1e3
    text = (f"relay: {relay['received']} joint states, {relay['dropped']} dropped "
            f"({relay['dropped'] / max(relay['received'], 1):.1%}), the rest delayed by "
            f"{np.mean(relay['delays']) * 1e3:.2f} ms on average (max "
            f"{np.max(relay['delays']) * 1e3:.2f}); age of the states sent p50/p99/max "
            f"{np.median(ages):.1f}/{np.percentile(ages, 99):.1f}/{ages.max():.1f} ms; "
            f"longest plant stall "
            f"{r['plant_stall_s'] * 1e3:.0f} ms; controller rejected "
            f"{r['diag'].get('rejected_total')}, held {r['diag'].get('holds')}, step max "
            f"{r['diag'].get('step_us_max')} us; simulator: "
            f"{r['sim'].get('physics_instabilities')} physics instabilities, "
            f"{r['sim'].get('realtime_stalls')} stalls")
    if "error" in r:
        return text + "; " + r["error"]
    return (text + f"; {r['samples']} ground-truth samples over {r['window_s']:.1f} s; joint "
            f"error max (deg) {r['max_deg']}, rms (deg) {r['rms_deg']}")


def test_closed_loop_through_a_lossy_delaying_link(tmp_path):
    launch, env = installed_graph("sim.launch.yaml")
    starved = []
    for attempt in range(ATTEMPTS):
        r = run_once(tmp_path / f"run{attempt}", launch, env)
        print(describe(r))
        relay = r["relay"]
        assert 0.05 < relay["dropped"] / relay["received"] < 0.15, describe(r)
        if r["plant_stall_s"] > PLANT_STALL_S:
            starved.append(f"run {attempt}: the simulator stalled "
                           f"{r['plant_stall_s'] * 1e3:.0f} ms")
            continue
        if r["link_p99_s"] > MAX_DELAY_S + LINK_SLACK_S:
            starved.append(f"run {attempt}: the relay delivered states "
                           f"{r['link_p99_s'] * 1e3:.0f} ms old (p99)")
            continue
        assert "error" not in r, describe(r)
        assert r["samples"] > 500, describe(r)
        assert r["worst_deg"] < BOUND_DEG, describe(r)
        return
    pytest.skip("the machine starved the real-time graph in every run: "
                + "; ".join(starved))
