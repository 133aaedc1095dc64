"""
Node loss in the whole graph (issue 8), with the real installed nodes in real time.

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
from pma_bringup.launch_runner import LaunchRunner
from pma_bringup.realtime_graph import diag_values, Listener, realtime_overrides, write_yaml
from test_graph import installed_graph, read_topics

CONTROLLER = 'pma_control/controller'
TIMEOUT_S = 0.1          # the controller's joint_state_timeout_s (its default)
AMPLITUDE_DEG = 10.0     # the planner's joint_sine amplitude (its default)
#: The nominal plant has ideal valves: the controller's lead filter against a valve lag is off.
NOMINAL_VALVES = {'lag_compensation.valve_lag_s': 0.0}


def logs_of(tmp_path):
    d = tmp_path / 'logs'
    return {f: open(d / f).read()[-3000:] for f in os.listdir(d)} if d.exists() else {}


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def efforts(msg, names):
    order = {n: i for i, n in enumerate(msg.name)}
    return np.array([msg.effort[order[n]] for n in names])


def read_in_write_order(bag_dir, topics=None):
    """
    {topic: [message, ...]} in the order the recorder wrote them; all topics or those given.

    The log times are sim time, which starts again with the restarted simulator.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from pma_bringup.bag import _file_index
    out = {}
    for name in sorted((n for n in os.listdir(bag_dir) if n.endswith('.mcap')), key=_file_index):
        with open(os.path.join(bag_dir, name), 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=topics,
                                                                   log_time_order=False):
                out.setdefault(channel.topic, []).append(msg)
    return out


def in_completed_files(bag_dir, topic):
    """Whether a file the recorder has completed (listed in metadata.yaml) holds `topic`."""
    try:
        return bool(read_topics(bag_dir).get(topic))
    except Exception:  # no metadata.yaml yet, or it is being rewritten
        return False


def every(period_s, cond):
    """cond, evaluated at most once per period_s (False in between)."""
    last = [-1e9]

    def throttled():
        if time.monotonic() - last[0] < period_s:
            return False
        last[0] = time.monotonic()
        return cond()
    return throttled


def bag_states(bag_dir):
    """Read the stamps of the ground-truth states in the bag's completed files, in write order."""
    try:
        gt = '/sim/ground_truth/joint_states'
        msgs = read_in_write_order(bag_dir, [gt]).get(gt, [])
    except (OSError, ValueError):        # no file yet, or one being completed
        return []
    return [ns(m.header.stamp) for m in msgs]


def restarts(stamps):
    """Find indices in ground-truth stamps (write order) where the simulated time went back."""
    return [i for i in range(1, len(stamps)) if stamps[i] < stamps[i - 1]]


def no_new_holds(listener, window_s):
    """Tracking, and the controller's timeout-hold count unchanged over the last window_s."""
    hist = [(a, diag_values(st)) for a, st in listener.diagnostics_history
            if st.name == CONTROLLER]
    if not hist or hist[-1][1].get('status') != 'track' or \
            hist[-1][0] - hist[0][0] < window_s:
        return False
    recent = [v.get('held.joint_state_timeout') for a, v in hist if a >= hist[-1][0] - window_s]
    return len(set(recent)) == 1


def settled(listener, truth, window=200, bound_deg=AMPLITUDE_DEG + 3.0):
    """Tracking, and the last `window` ground-truth samples within the reference's box."""
    if listener.diag(CONTROLLER).get('status') != 'track' or len(truth) < window:
        return False
    q = np.array([m.position for m in truth[-window:]])
    return float(np.degrees(np.abs(q).max())) < bound_deg


def test_simulator_killed_and_restarted_in_real_time(tmp_path):
    from pma_description import ShoulderModel
    from sensor_msgs.msg import JointState
    launch, env = installed_graph('sim.launch.yaml')
    # The recorder records the control path and the truth this test reads: the graph's 14
    # topics at 500 Hz are more than a recorder gets of a 2-core machine that also runs the
    # real-time graph (measured on a slow one: a quarter of the states lost to its queue).
    overrides = realtime_overrides(str(tmp_path), controller=dict(
        NOMINAL_VALVES, joint_state_timeout_s=TIMEOUT_S), planner={'duration_s': 60.0},
        recorder={'topics': ['/sim/ground_truth/joint_states', '/joint_states',
                             '/pma/pressure_command', '/diagnostics']})
    bag = tmp_path / 'bag'
    runner = LaunchRunner(launch, {'bag': str(bag), 'overrides': overrides,
                                   'description': 'false'},
                          env=env, log_dir=str(tmp_path / 'logs'), echo=lambda line: None)
    listener = Listener(int(env['ROS_DOMAIN_ID']), {
        'pma/pressure_command': JointState, 'sim/ground_truth/joint_states': JointState})
    model = ShoulderModel.load()
    cmds = listener.msgs['pma/pressure_command']
    truth = listener.msgs['sim/ground_truth/joint_states']
    runner.start()
    t_start = time.monotonic()
    try:
        # The simulator starts before the controller: the arm sags onto its stops, then the loop
        # settles (how fast depends on the machine's load; the faults below do not need it).
        assert listener.spin_until(lambda: listener.diag(CONTROLLER).get('status') == 'track'
                                   and len(truth) > 200, 60), (listener.diag(CONTROLLER),
                                                               logs_of(tmp_path))
        was_settled = listener.spin_until(lambda: settled(listener, truth), 30)
        print(f"tracking {time.monotonic() - t_start:.1f} s after the start "
              f"({'settled' if was_settled else 'not settled'} in the reference's box)")

        # in real time nothing waits for the recorder: wait for its first states in the bag
        assert listener.spin_until(every(0.5, lambda: len(bag_states(str(bag))) > 100), 20)
        listener.spin_for(0.5)          # and let this process catch up after reading it

        # --- the simulator dies
        t_kill = time.monotonic()
        runner.kill('mujoco_sim')
        assert listener.spin_until(lambda: runner.failures, 5)
        died = runner.failures[0]
        assert (died.name, died.code, died.during_shutdown) == (
            'mujoco_sim', -signal.SIGKILL, False)
        assert runner.alive() == {n: n != 'mujoco_sim' for n in runner.alive()}

        # Held commands keep coming (the steady-clock watchdog: the node clock stopped with
        # the simulator's /clock, so they all carry its last time), and the diagnostics say so.
        def frozen():
            """
            Return the commands stamped with the latest time.

            The held ones (and the last step).
            """
            last = max(ns(c.header.stamp) for c in cmds)
            return [c for c in cmds if ns(c.header.stamp) == last]
        assert listener.spin_until(lambda: len(frozen()) >= 4
                                   and listener.diag(CONTROLLER).get('status') == 'hold', 5.0), \
            (len(frozen()), listener.diag(CONTROLLER))
        # When: the first diagnostics saying so (published every 0.1 s on the steady clock).
        # Arrival times are this process's: if it was stalled itself, it cannot tell.
        t_hold = next(a for a, st in listener.diagnostics_history
                      if a > t_kill and st.name == CONTROLLER
                      and st.message.startswith('holding: joint_state_timeout')) - t_kill
        arrivals_diag = [a - t_kill for a, _ in listener.diagnostics_history]
        own_stall = max(np.diff([0.0] + [a for a in arrivals_diag if 0 < a <= t_hold]))
        held = listener.diag(CONTROLLER)
        print(f"controller: holding {t_hold:.3f} s after the kill by its diagnostics "
              f"(joint_state_timeout_s {TIMEOUT_S:g}; this process's longest wait for any "
              f"diagnostics meanwhile {own_stall:.3f} s)")
        if own_stall < 0.3:
            assert t_hold < TIMEOUT_S + 0.4    # timeout + watchdog + diagnostics periods, slack
        assert int(held['held.joint_state_timeout']) > 0
        # the same held command again and again (the last one computed), inside [0, p_max]
        p = np.array([efforts(c, model.muscle_names) for c in frozen()[-3:]])
        assert np.all(p == p[-1]) and np.all(p >= 0) and np.all(p <= model.p_max)

        # --- and comes back: fresh states, tracking again (no more timeout holds)
        seen_before_kill = {ns(m.header.stamp) for m in truth}
        listener.clear()
        runner.restart('mujoco_sim')
        assert listener.spin_until(lambda: listener.diag(CONTROLLER).get('status') == 'track'
                                   and len(truth) > 200, 60), \
            (listener.diag(CONTROLLER), logs_of(tmp_path))
        # the restarted arm starts from home under the held command: a transient, then no
        # more timeout holds for a second
        assert listener.spin_until(lambda: no_new_holds(listener, 1.0), 30), \
            listener.diag(CONTROLLER)
        after = listener.diag(CONTROLLER)
        p = np.array([efforts(c, model.muscle_names) for c in cmds[-200:]])
        assert np.ptp(p, axis=0).max() > 1.0, 'the commands are frozen, not tracking'
        assert np.all(p >= 0) and np.all(p <= model.p_max)
        was_settled = listener.spin_until(lambda: settled(listener, truth), 30)
        q = np.degrees(np.abs([m.position for m in truth[-200:]])).max()
        print(f"after the restart: tracking, max |q| {q:.1f} deg over the last 200 states "
              f"({'settled' if was_settled else 'not settled'}); rejected "
              f"{ {k: v for k, v in after.items() if k.startswith('rejected.')} }")
        assert all(runner.alive().values()), runner.alive()

        # the recorder discovers the new simulator on its own time: wait for the restarted
        # run's states in the bag's completed files
        def recorded_after_restart():
            stamps = bag_states(str(bag))
            back = restarts(stamps)
            return len(back) == 1 and len(stamps) - back[0] >= 100
        assert listener.spin_until(every(0.5, recorded_after_restart), 20)
    finally:
        code = runner.stop()
        listener.close()
    assert code == 1                                   # the death stays reported
    topics = read_in_write_order(str(bag))
    stamps = [ns(m.header.stamp) for m in topics['/sim/ground_truth/joint_states']]
    back = restarts(stamps)
    assert len(back) == 1, "the restarted simulator's time starts again"
    after = len(stamps) - back[0]
    # In real time the recorder starts recording when it has matched the simulator; what it
    # had not received yet when the simulator died (its lag on a busy machine) died with it.
    # In between it keeps recording. Its subscription is reliable, but the simulator's
    # history holds 10 states (20 ms): whenever a starved recorder falls further behind,
    # DDS drops the oldest (the CI machine: 472 of 7850). That is a throughput figure,
    # printed; the assertion is that the recording never stopped.
    recorded = set(stamps[:back[0]])
    seen = {t for t in seen_before_kill if t >= min(recorded)}
    lost = sorted(seen - recorded)
    tail = [t for t in lost if t > max(recorded)]
    gap = np.diff(sorted(recorded)).max() * 1e-9
    print(f'bag: {back[0]} ground-truth states before the kill, {after} after the restart; '
          f'of the {len(seen)} this test received before the kill (once the recorder had '
          f'matched), {len(lost) - len(tail)} are missing in between (longest gap '
          f'{gap:.3f} s) and the last {len(tail)} '
          f'({(tail[-1] - tail[0]) * 1e-9 if tail else 0.0:.3f} s) were in flight when the '
          'simulator died')
    assert gap < 2.0, gap                               # it never stopped recording
    assert not tail or (tail[-1] - tail[0]) * 1e-9 < 2.0   # nor before the kill
    assert len(lost) - len(tail) < 0.5 * len(seen), (len(lost), len(seen))
    assert after >= 100                                 # recorded after the restart too
    # and while it was away: the controller's holding diagnostics
    holding = [st for arr in topics['/diagnostics'] for st in arr.status
               if st.name == CONTROLLER and 'joint_state_timeout' in st.message]
    assert len(holding) >= 3


def test_controller_killed_the_bridge_vents_within_its_timeout(tmp_path):
    from pma_description import ShoulderModel
    from pma_hw_bridge.emulators import make_fake_iio, read_iio
    from sensor_msgs.msg import JointState
    launch, env = installed_graph('hardware.launch.yaml')
    iio = make_fake_iio(str(tmp_path / 'iio'))
    timeout = 0.1                                      # the bridge's command_timeout_s
    overrides = write_yaml(str(tmp_path / 'rig.yaml'), {
        'bridge': {'ros__parameters': {'backend': 'iio', 'iio_device_path': iio,
                                       'imu_source': 'none', 'command_timeout_s': timeout}},
        'planner': {'ros__parameters': {'scenario': 'joint_sine', 'method': 'dls'}}})
    runner = LaunchRunner(launch, {'overrides': overrides, 'record': 'false',
                                   'description': 'false'},
                          env=env, log_dir=str(tmp_path / 'logs'), echo=lambda line: None)
    listener = Listener(int(env['ROS_DOMAIN_ID']), {'bridge/applied_pressure': JointState})
    dac = lambda: [int(read_iio(iio, f'out_voltage{i}_raw')) for i in range(10)]  # noqa: E731
    valves = lambda: listener.diag('bridge: valves')  # noqa: E731
    runner.start()
    try:
        # no gyroscopes: the controller holds the pretension, the bridge passes it on
        steady = []                  # the DAC 50 ms apart (the bridge ramps at its slew rate)

        def ramped():
            steady.append(dac())
            listener.spin_for(0.05)
            return steady[-1] == dac() and min(steady[-1]) > 0
        assert listener.spin_until(lambda: valves().get('state') == 'RUNNING' and ramped(),
                                   60), (valves(), logs_of(tmp_path))
        pretension = steady[-1]
        t_kill = time.monotonic()
        runner.kill('controller')
        while max(dac()) > 0 and time.monotonic() - t_kill < 5.0:
            time.sleep(0.001)
        t_safe = time.monotonic() - t_kill
        print(f"valves vented {t_safe * 1e3:.0f} ms after the controller's SIGKILL "
              f"(command_timeout_s {timeout:g})")
        assert dac() == [0] * 10
        assert t_safe < timeout + 0.1, f'{t_safe:.3f} s'
        assert listener.spin_until(lambda: valves().get('state') == 'SAFE', 3.0), valves()
        assert 'command timeout' in valves()['reason']
        assert [f.name for f in runner.failures] == ['controller']

        runner.restart('controller')                   # auto_resume: a fresh command resumes
        assert listener.spin_until(lambda: valves().get('state') == 'RUNNING'
                                   and dac() == pretension, 60), (dac(), pretension, valves())
        assert all(runner.alive().values())
    finally:
        runner.stop()
        listener.close()
    for msg in listener.msgs['bridge/applied_pressure']:
        p = np.asarray(msg.effort)
        assert np.all(p >= 0) and np.all(p <= ShoulderModel.load().p_max)


def test_recorder_killed_the_loop_does_not_notice(tmp_path):
    """
    A node off the control path dies (the recorder, SIGKILL, on the rig graph).

    The commands keep coming without a gap the bridge's watchdog would see, the valves stay
    RUNNING, and the bag reads back what was recorded.
    """
    from pma_hw_bridge.emulators import make_fake_iio
    from sensor_msgs.msg import JointState
    launch, env = installed_graph('hardware.launch.yaml')
    iio = make_fake_iio(str(tmp_path / 'iio'))
    timeout = 0.1                                      # the bridge's command_timeout_s
    overrides = write_yaml(str(tmp_path / 'rig.yaml'), {
        'bridge': {'ros__parameters': {'backend': 'iio', 'iio_device_path': iio,
                                       'imu_source': 'none', 'command_timeout_s': timeout}},
        'planner': {'ros__parameters': {'scenario': 'joint_sine', 'method': 'dls'}},
        'recorder': {'ros__parameters': {'flush_period_s': 0.5}}})
    bag = tmp_path / 'bag'
    runner = LaunchRunner(launch, {'overrides': overrides, 'bag': str(bag),
                                   'description': 'false'},
                          env=env, log_dir=str(tmp_path / 'logs'), echo=lambda line: None)
    listener = Listener(int(env['ROS_DOMAIN_ID']), {'pma/pressure_command': JointState})
    valves = lambda: listener.diag('bridge: valves')  # noqa: E731
    runner.start()
    try:
        # ... and the listener hears the commands (its subscription matched), so the gaps it
        # prints are the commands', not its discovery's; and the commands are in a file the
        # recorder completed, since a SIGKILL loses the open one
        assert listener.spin_until(lambda: valves().get('state') == 'RUNNING'
                                   and len(listener.arrivals['pma/pressure_command']) > 10
                                   and in_completed_files(bag, '/pma/pressure_command'),
                                   60), (valves(), logs_of(tmp_path))
        transitions = int(valves()['transitions'])
        t_kill = time.monotonic()
        runner.kill('recorder')
        listener.spin_for(2.0)
        assert [f.name for f in runner.failures] == ['recorder']
        arrivals = np.array(listener.arrivals['pma/pressure_command']) - t_kill
        gaps = np.diff(arrivals[arrivals > -0.5])
        print(f"recorder SIGKILLed: {gaps.size + 1} commands heard around it, the longest gap "
              f"{gaps.max() * 1e3 if gaps.size else float('nan'):.0f} ms (the bridge's "
              f"watchdog: {timeout * 1e3:.0f} ms)")
        # the judge is the bridge's own watchdog: no transition at all
        assert valves()['state'] == 'RUNNING' and int(valves()['transitions']) == transitions
    finally:
        runner.stop()
        listener.close()
    assert read_in_write_order(str(bag)).get('/pma/pressure_command')
