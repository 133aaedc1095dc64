"""mujoco_sim as a process: lockstep (exact, deterministic under load), real time, bad input."""

import os
import subprocess
import sys

from builtin_interfaces.msg import Time
import numpy as np
import pytest
from sim_harness import Harness, MUSCLES, ns, start_sim, stop

HERE = os.path.dirname(os.path.abspath(__file__))
BENCHMARK = os.path.abspath(os.path.join(HERE, '..', '..', 'pma_bringup', 'config',
                                         'plant_benchmark.yaml'))
PERIOD_NS = 2_000_000


def controller(q, qd):
    """Answer like a controller whose command depends on the state it answers (closed loop)."""
    return 1.5e5 + 2e5 * np.tanh(5 * np.r_[q, q[:4]]) + 1e4 * np.tanh(np.r_[qd, qd[:4]])


def lockstep_run(name, plant_file, max_time_s):
    h = Harness(name, answer=controller)
    proc = start_sim({'clock_mode': 'lockstep', 'plant_file': plant_file,
                      'max_sim_time_s': max_time_s, 'lockstep_resend_s': 10.0,
                      'marker_rate_hz': 50.0})
    try:
        assert h.spin_until(lambda: proc.poll() is not None, 60), 'simulator did not finish'
        h.spin_for(0.2)
        return proc.returncode, h.msgs, h.raw
    finally:
        stop(proc)
        h.close()


def test_lockstep_one_period_per_command_and_bit_identical_under_load(ros):
    code, first, first_raw = lockstep_run('lockstep_a', BENCHMARK, 0.2)
    msgs = first
    assert code == 0                                          # max_sim_time_s ends the process
    stamps = [ns(m.header.stamp) for m in msgs['joint_states']]
    assert stamps == [k * PERIOD_NS for k in range(101)]      # t = 0 .. 0.2 s, one per command
    assert [ns(m.clock) for m in msgs['/clock']] == stamps
    imu = [ns(m.header.stamp) for m in msgs['imu/humerus']]
    assert imu == [k * 5_000_000 for k in range(41)]          # 200 Hz in the benchmark plant
    moved = np.array(msgs['sim/ground_truth/joint_states'][-1].position)
    assert np.abs(moved).max() > 1e-3                         # the loop really drove the arm

    hog = subprocess.Popen([sys.executable, '-c', 'while True: pass'])   # a busy core
    try:
        code, second, second_raw = lockstep_run('lockstep_b', BENCHMARK, 0.2)
    finally:
        hog.kill()
        hog.wait()
    assert code == 0
    # Field by field, and the CDR bytes off the wire as a recorder stores them. (Not
    # rclpy's serialize_message of a received message: it leaves padding bytes uninitialized.)
    for topic in first:
        for a, b in ((first[topic], second[topic]), (first_raw[topic], second_raw[topic])):
            diff = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
            assert len(a) == len(b) and diff is None, (
                f'{topic} differs between identical runs: {len(a)} vs {len(b)} messages, '
                f'first difference at {diff}')


def test_lockstep_waits_resends_and_ignores_stale_stamps(ros):
    h = Harness('lockstep_resend')
    proc = start_sim({'clock_mode': 'lockstep', 'lockstep_resend_s': 0.3,
                      'diagnostics_rate_hz': 10.0})
    js = h.msgs['joint_states']
    try:
        assert h.spin_until(lambda: len(js) >= 1, 30)
        assert h.spin_until(lambda: len(js) >= 3, 5)          # resent while nobody answers
        assert {ns(m.header.stamp) for m in js} == {0}
        h.send(np.full(10, 2e5), stamp=Time(sec=0, nanosec=PERIOD_NS))    # not the state time
        h.spin_for(0.2)
        assert {ns(m.header.stamp) for m in js} == {0}
        h.send(np.full(10, 2e5), stamp=Time(sec=0, nanosec=0))
        assert h.spin_until(lambda: ns(js[-1].header.stamp) == PERIOD_NS, 5)
        assert h.spin_until(lambda: int(h.diag_values().get('lockstep_resends', 0)) >= 2
                            and int(h.diag_values().get('lockstep_stale_commands', 0)) >= 1, 5)
        assert {ns(m.header.stamp) for m in js} == {0, PERIOD_NS}
        assert proc.poll() is None
    finally:
        stop(proc)
        h.close()


def last_pressure(h):
    msg = h.msgs['pma/pressure'][-1]
    order = {n: i for i, n in enumerate(msg.name)}
    return np.array([msg.effort[order[m]] for m in MUSCLES])


def test_realtime_follows_the_wall_clock_and_survives_bad_commands(ros, tmp_path):
    h = Harness('realtime')
    err = str(tmp_path / 'sim.err')
    proc = start_sim({'clock_mode': 'realtime', 'diagnostics_rate_hz': 10.0,
                      'initial_pressure_pa': 1e5, 'plant_file': BENCHMARK}, err)
    clock = h.msgs['/clock']
    try:
        assert h.spin_until(lambda: len(clock) > 0, 30)
        assert h.spin_until(lambda: h.diag_values(), 5)
        first, d0 = len(clock), h.diag_values()
        h.spin_for(1.5)
        d1 = h.diag_values()
        # the simulator's own pacing, from its diagnostics (simulated and wall time of one
        # snapshot each): a starved listener here receives /clock late, which would read as
        # a slow simulator
        delta = {k: float(d1[k]) - float(d0[k])
                 for k in ('sim_time_s', 'wall_time_s', 'realtime_dropped_s')}
        own = delta['sim_time_s'] / delta['wall_time_s']
        dropped = delta['realtime_dropped_s'] / delta['wall_time_s']
        # never ahead of the wall clock; behind only by the stalls it reports (busy machine)
        assert own < 1.05, f'simulated s per wall s: {own} ({delta})'
        assert own + dropped > 0.85, f'simulated s per wall s: {own} ({delta})'
        arrivals = h.arrivals['/clock']
        rate = (ns(clock[-1].clock) - ns(clock[first].clock)) * 1e-9 / (arrivals[-1]
                                                                         - arrivals[first])
        assert rate > 0.5
        js = h.arrivals['joint_states']
        # One joint state per tick of the simulator's IMU-rate timer, with that tick's /clock
        # stamp, never two of one stamp: so at most the IMU rate per simulated second. How
        # many ticks a loaded machine allows is its own (a late tick publishes the newest
        # state only); the rate is printed, not asserted from below.
        hz = (len(js) - 1) / (js[-1] - js[0]) / rate
        print(f'joint_states at {hz:.1f} Hz of simulated time (the IMU rate: 200 Hz)')
        assert hz < 1.1 * 200, f'joint_states at {hz} Hz of simulated time'
        stamps = [ns(m.header.stamp) for m in h.msgs['joint_states']]
        assert len(set(stamps)) == len(stamps), 'a joint state published twice'
        ticks = [ns(c.clock) for c in clock[first:-1]]
        assert len(ticks) > 50 and set(ticks) <= set(stamps), \
            'a tick of the simulator without its joint state'

        lsb = 250.0                                 # the benchmark plant's resolution
        good = np.linspace(1e5, 3e5, 10)
        h.send(good)
        assert h.spin_until(lambda: np.allclose(last_pressure(h), good, atol=lsb), 5)
        nan = good.copy()
        nan[2] = np.nan
        inf = good.copy()
        inf[5] = np.inf
        h.spin_for(0.25)                            # a diagnostics snapshot after `good`
        taken = {'n': int(h.diag_values()['commands'])}

        def send_taken(values, names=MUSCLES):
            # the simulator reads the newest command only (keep last 1, docs/interfaces.md):
            # the next one goes once its diagnostics count this one (a loaded machine)
            taken['n'] += 1
            h.send(values, names=names)
            assert h.spin_until(
                lambda: int(h.diag_values().get('commands', 0)) >= taken['n'], 5), taken

        for values, names in ((nan, MUSCLES), (inf, MUSCLES),
                              (good[:9], MUSCLES[:9]),          # one muscle short
                              (good[:9], MUSCLES),              # names and values differ
                              (good, MUSCLES[:9] + ['pma_11']),  # unknown muscle
                              ([], MUSCLES)):                   # empty
            send_taken(values, names)
        h.spin_for(0.3)
        assert np.allclose(last_pressure(h), good, atol=lsb)    # the last valid one holds

        high = good.copy()
        high[3] = 5e6
        send_taken(high)
        assert h.spin_until(lambda: abs(last_pressure(h)[3] - 8e5) < 1.0, 5)   # 30 ms lag
        for _ in range(30):
            send_taken(nan)
        assert h.spin_until(lambda: int(h.diag_values().get('rejected', 0)) >= 36, 5), \
            h.diag_values()
        d = h.diag_values()
        assert int(d['rejected_non_finite']) >= 32
        assert int(d['rejected_wrong_length']) >= 3
        assert int(d['rejected_unknown_name']) == 1
        assert int(d['clamped_high_values']) == 1 and int(d['clamped_commands']) == 1
        assert proc.poll() is None                              # never dies
    finally:
        stop(proc)
        h.close()
    with open(err) as f:
        logged = sum('rejected pma/pressure_command' in line for line in f)
    assert 1 <= logged <= 8                                     # throttled, not one per message


@pytest.mark.parametrize('param, text', [
    ({'plant_file': '/nonexistent/plant.yaml'}, 'plant file not found'),
    ({'clock_mode': 'sometimes'}, 'clock_mode'),
])
def test_bad_configuration_fails_at_start_with_a_clear_error(ros, tmp_path, param, text):
    err = str(tmp_path / 'sim.err')
    proc = start_sim(param, err)
    try:
        assert proc.wait(30) == 1
    finally:
        stop(proc)
    with open(err) as f:
        assert text in f.read()
