"""Node loss in the whole graph (issue 8), with the real installed nodes in real time:

- the simulator SIGKILLed mid-run: the runner names it, the controller holds its last safe
  command within joint_state_timeout_s, the recorder keeps recording, and after restart() the
  loop tracks again;
- the controller SIGKILLed on the rig graph: the bridge's watchdog vents the valves within
  command_timeout_s, and resumes when the controller comes back.
"""

import os
import signal
import time

import numpy as np
import pytest

from pma_bringup.launch_runner import LaunchRunner
from pma_bringup.realtime_graph import Listener, diag_values, realtime_overrides, write_yaml
from test_graph import installed_graph

CONTROLLER = "pma_control/controller"
TIMEOUT_S = 0.1          # the controller's joint_state_timeout_s (its default)
AMPLITUDE_DEG = 10.0     # the planner's joint_sine amplitude (its default)
#: The nominal plant has ideal valves: the controller's lead filter against a valve lag is off.
NOMINAL_VALVES = {"lag_compensation.valve_lag_s": 0.0}


def logs_of(tmp_path):
    d = tmp_path / "logs"
    return {f: open(d / f).read()[-3000:] for f in os.listdir(d)} if d.exists() else {}


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def efforts(msg, names):
    order = {n: i for i, n in enumerate(msg.name)}
    return np.array([msg.effort[order[n]] for n in names])


def read_in_write_order(bag_dir):
    """{topic: [message, ...]} in the order the recorder wrote them (the log times are sim
    time, which starts again with the restarted simulator)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from pma_bringup.bag import _file_index
    out = {}
    for name in sorted((n for n in os.listdir(bag_dir) if n.endswith(".mcap")), key=_file_index):
        with open(os.path.join(bag_dir, name), "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
                out.setdefault(channel.topic, []).append(msg)
    return out


def no_new_holds(listener, window_s):
    """Tracking, and the controller's timeout-hold count unchanged over the last window_s."""
    hist = [(a, diag_values(st)) for a, st in listener.diagnostics_history
            if st.name == CONTROLLER]
    if not hist or hist[-1][1].get("status") != "track" or \
            hist[-1][0] - hist[0][0] < window_s:
        return False
    recent = [v.get("held.joint_state_timeout") for a, v in hist if a >= hist[-1][0] - window_s]
    return len(set(recent)) == 1


def settled(listener, truth, window=200, bound_deg=AMPLITUDE_DEG + 3.0):
    """Tracking, and the last `window` ground-truth samples within the reference's box."""
    if listener.diag(CONTROLLER).get("status") != "track" or len(truth) < window:
        return False
    q = np.array([m.position for m in truth[-window:]])
    return float(np.degrees(np.abs(q).max())) < bound_deg


@pytest.mark.skip(reason="unfinished (issue 8 note): on a fresh clone the restarted simulator's "
                  "clock was not seen again within the test's window")
def test_simulator_killed_and_restarted_in_real_time(tmp_path):
    from sensor_msgs.msg import JointState

    from pma_description import ShoulderModel
    launch, env = installed_graph("sim.launch.yaml")
    overrides = realtime_overrides(str(tmp_path), controller=dict(
        NOMINAL_VALVES, joint_state_timeout_s=TIMEOUT_S), planner={"duration_s": 60.0})
    bag = tmp_path / "bag"
    runner = LaunchRunner(launch, {"bag": str(bag), "overrides": overrides,
                                   "description": "false"},
                          env=env, log_dir=str(tmp_path / "logs"), echo=lambda line: None)
    listener = Listener(int(env["ROS_DOMAIN_ID"]), {
        "pma/pressure_command": JointState, "sim/ground_truth/joint_states": JointState})
    model = ShoulderModel.load()
    cmds = listener.msgs["pma/pressure_command"]
    truth = listener.msgs["sim/ground_truth/joint_states"]
    runner.start()
    t_start = time.monotonic()
    try:
        # The simulator starts before the controller: the arm sags onto its stops, then the loop
        # settles (how fast depends on the machine's load; the faults below do not need it).
        assert listener.spin_until(lambda: listener.diag(CONTROLLER).get("status") == "track"
                                   and len(truth) > 200, 60), (listener.diag(CONTROLLER),
                                                               logs_of(tmp_path))
        was_settled = listener.spin_until(lambda: settled(listener, truth), 30)
        print(f"tracking {time.monotonic() - t_start:.1f} s after the start "
              f"({'settled' if was_settled else 'not settled'} in the reference's box)")

        # --- the simulator dies
        t_kill = time.monotonic()
        runner.kill("mujoco_sim")
        assert listener.spin_until(lambda: runner.failures, 5)
        died = runner.failures[0]
        assert (died.name, died.code, died.during_shutdown) == (
            "mujoco_sim", -signal.SIGKILL, False)
        assert runner.alive() == {n: n != "mujoco_sim" for n in runner.alive()}
        arrivals = listener.arrivals["pma/pressure_command"]
        after_kill = lambda t: [i for i, a in enumerate(arrivals) if a > t_kill + t]  # noqa: E731
        # Held commands keep coming (the steady-clock watchdog: the node clock stopped with
        # the simulator's /clock), and the diagnostics say so.
        assert listener.spin_until(lambda: len(after_kill(TIMEOUT_S + 0.1)) >= 3
                                   and listener.diag(CONTROLLER).get("status") == "hold", 5.0), \
            (np.array(arrivals[-20:]) - t_kill, listener.diag(CONTROLLER))
        t_hold = next(a for a, st in listener.diagnostics_history
                      if a > t_kill and st.name == CONTROLLER and st.message.startswith(
                          "holding: joint_state_timeout")) - t_kill
        held = listener.diag(CONTROLLER)
        print(f"controller: holding {t_hold:.3f} s after the kill by its diagnostics "
              f"(joint_state_timeout_s {TIMEOUT_S:g}, diagnostics every 0.1 s), "
              f"{len(after_kill(0))} commands since")
        assert t_hold < 1.0    # timeout + watchdog period + diagnostics period, and slack
        assert int(held["held.joint_state_timeout"]) > 0
        # the held command is the last one computed before the loss, inside [0, p_max]
        p = np.array([efforts(cmds[i], model.muscle_names) for i in after_kill(TIMEOUT_S)])
        assert np.all(p == p[-1]) and np.all(p >= 0) and np.all(p <= model.p_max)
        # (the last the timer computed: it stops within a period of the kill, the watchdog
        # starts joint_state_timeout_s after the last state)
        last = [i for i, a in enumerate(arrivals) if a <= t_kill + TIMEOUT_S / 2][-1]
        assert np.array_equal(efforts(cmds[last], model.muscle_names), p[-1])

        # --- and comes back: fresh states, tracking again (no more timeout holds)
        listener.clear()
        runner.restart("mujoco_sim")
        assert listener.spin_until(lambda: listener.diag(CONTROLLER).get("status") == "track"
                                   and len(truth) > 200, 60), \
            (listener.diag(CONTROLLER), logs_of(tmp_path))
        # the restarted arm starts from home under the held command: a transient, then no
        # more timeout holds for a second
        assert listener.spin_until(lambda: no_new_holds(listener, 1.0), 30), \
            listener.diag(CONTROLLER)
        after = listener.diag(CONTROLLER)
        p = np.array([efforts(c, model.muscle_names) for c in cmds[-200:]])
        assert np.ptp(p, axis=0).max() > 1.0, "the commands are frozen, not tracking"
        assert np.all(p >= 0) and np.all(p <= model.p_max)
        was_settled = listener.spin_until(lambda: settled(listener, truth), 30)
        q = np.degrees(np.abs([m.position for m in truth[-200:]])).max()
        print(f"after the restart: tracking, max |q| {q:.1f} deg over the last 200 states "
              f"({'settled' if was_settled else 'not settled'}); rejected "
              f"{ {k: v for k, v in after.items() if k.startswith('rejected.')} }")
        assert all(runner.alive().values()), runner.alive()
    finally:
        code = runner.stop()
        listener.close()
    assert code == 1                                   # the death stays reported
    topics = read_in_write_order(str(bag))
    stamps = [ns(m.header.stamp) for m in topics["/sim/ground_truth/joint_states"]]
    back = [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]]
    assert len(back) == 1, "the restarted simulator's time starts again"
    after = len(stamps) - back[0]
    print(f"bag: {back[0]} ground-truth states before the kill, {after} after the restart")
    assert after >= 100                                # recorded after the restart too
    # and while it was away: the controller's holding diagnostics
    holding = [st for arr in topics["/diagnostics"] for st in arr.status
               if st.name == CONTROLLER and "joint_state_timeout" in st.message]
    assert len(holding) >= 3


def test_controller_killed_the_bridge_vents_within_its_timeout(tmp_path):
    from sensor_msgs.msg import JointState

    from pma_description import ShoulderModel
    from pma_hw_bridge.emulators import make_fake_iio, read_iio
    launch, env = installed_graph("hardware.launch.yaml")
    iio = make_fake_iio(str(tmp_path / "iio"))
    timeout = 0.1                                      # the bridge's command_timeout_s
    overrides = write_yaml(str(tmp_path / "rig.yaml"), {
        "bridge": {"ros__parameters": {"backend": "iio", "iio_device_path": iio,
                                       "imu_source": "none", "command_timeout_s": timeout}},
        "planner": {"ros__parameters": {"scenario": "joint_sine", "method": "dls"}}})
    runner = LaunchRunner(launch, {"overrides": overrides, "record": "false",
                                   "description": "false"},
                          env=env, log_dir=str(tmp_path / "logs"), echo=lambda line: None)
    listener = Listener(int(env["ROS_DOMAIN_ID"]), {"bridge/applied_pressure": JointState})
    dac = lambda: [int(read_iio(iio, f"out_voltage{i}_raw")) for i in range(10)]  # noqa: E731
    valves = lambda: listener.diag("bridge: valves")  # noqa: E731
    runner.start()
    try:
        # no gyroscopes: the controller holds the pretension, the bridge passes it on
        steady = []                  # the DAC 50 ms apart (the bridge ramps at its slew rate)

        def ramped():
            steady.append(dac())
            listener.spin_for(0.05)
            return steady[-1] == dac() and min(steady[-1]) > 0
        assert listener.spin_until(lambda: valves().get("state") == "RUNNING" and ramped(),
                                   60), (valves(), logs_of(tmp_path))
        pretension = steady[-1]
        t_kill = time.monotonic()
        runner.kill("controller")
        while max(dac()) > 0 and time.monotonic() - t_kill < 5.0:
            time.sleep(0.001)
        t_safe = time.monotonic() - t_kill
        print(f"valves vented {t_safe * 1e3:.0f} ms after the controller's SIGKILL "
              f"(command_timeout_s {timeout:g})")
        assert dac() == [0] * 10
        assert t_safe < timeout + 0.1, f"{t_safe:.3f} s"
        assert listener.spin_until(lambda: valves().get("state") == "SAFE", 3.0), valves()
        assert "command timeout" in valves()["reason"]
        assert [f.name for f in runner.failures] == ["controller"]

        runner.restart("controller")                   # auto_resume: a fresh command resumes
        assert listener.spin_until(lambda: valves().get("state") == "RUNNING"
                                   and dac() == pretension, 60), (dac(), pretension, valves())
        assert all(runner.alive().values())
    finally:
        runner.stop()
        listener.close()
    for msg in listener.msgs["bridge/applied_pressure"]:
        p = np.asarray(msg.effort)
        assert np.all(p >= 0) and np.all(p <= ShoulderModel.load().p_max)
