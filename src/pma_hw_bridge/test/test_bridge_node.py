"""
The bridge node in-process with emulated devices.

DAC values, clamping, watchdog, services, serial gyroscopes on pseudo-terminals, external IMU
topics, Modbus feedback.
"""

import time

from builtin_interfaces.msg import Time
import numpy as np
from pma_description.rotations import euler_xyz_to_matrix, imus_from_joint_states, matrix_to_quat
from pma_description.testing import isolate_this_process
from pma_hw_bridge import ahrs
from pma_hw_bridge.emulators import make_fake_iio, ModbusServer, PtySensor, read_iio
from pma_hw_bridge.safety import State
import pytest
import rclpy
from rig import raw_codes, Rig, wait_connected
from sensor_msgs.msg import Imu

TIMEOUT = 0.1


@pytest.fixture(scope='module', autouse=True)
def ros():
    isolate_this_process()
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def iio(tmp_path):
    return make_fake_iio(str(tmp_path / 'iio:device0'))


def dac(root):
    return [int(read_iio(root, f'out_voltage{i}_raw')) for i in range(10)]


@pytest.fixture
def rig_iio(iio):
    rig = Rig(backend='iio', iio_device_path=iio, imu_source='none',
              command_timeout_s=TIMEOUT, safe_state='hold_pretension', pretension_pa=[5.0e4])
    rig.iio = iio
    wait_connected(rig)
    yield rig
    rig.close()


def test_starts_in_the_safe_state(rig_iio):
    p_max = rig_iio.bridge.p_max
    assert dac(rig_iio.iio) == raw_codes(np.full(10, 5.0e4), p_max)
    assert rig_iio.sup.state == State.WAITING


def test_commands_reach_the_dac_exactly_and_clamped(rig_iio):
    rig = rig_iio
    p_max = rig.bridge.p_max
    target = p_max * np.linspace(0.05, 0.95, 10)
    target[3] = 5.0e6            # far above any muscle's limit
    target[7] = -2.0e5           # below zero
    want = raw_codes(target, p_max)
    rig.spin(5.0, every=lambda: rig.command(target), until=lambda: dac(rig.iio) == want)
    assert rig.sup.state == State.RUNNING
    assert dac(rig.iio) == want
    # the applied setpoints published after that write (one published before it may still be
    # on its way: the DAC is read directly, the topic through DDS)
    seen = len(rig.got['bridge/applied_pressure'])
    rig.spin(2.0, every=lambda: rig.command(target),
             until=lambda: len(rig.got['bridge/applied_pressure']) > seen + 1)
    applied = np.array(rig.got['bridge/applied_pressure'][-1].effort)
    assert np.all(applied <= p_max) and applied[3] <= p_max[3] and applied[7] == 0.0
    assert int(rig.bridge.out.sup.clamped) > 0


def test_bad_commands_are_rejected_and_counted(rig_iio):
    rig = rig_iio
    good = rig.bridge.p_max * 0.3
    want = raw_codes(good, rig.bridge.p_max)
    rig.spin(5.0, every=lambda: rig.command(good), until=lambda: dac(rig.iio) == want)
    before = dac(rig.iio)
    assert before == want
    bad = [(list(good[:-1]) + [float('nan')], None),                 # NaN
           (list(good), rig.names[:-1] + ['pma_11']),                  # unknown name
           (list(good[:5]), rig.names[:5]),                            # missing names
           (list(good) + [1.0], None)]                                 # wrong size
    for k, (p, names) in enumerate(bad):
        # one at a time: the bridge reads the newest command only (keep last 1)
        rig.command(p, names)
        rig.spin(3.0, until=lambda: rig.bridge.commands_rejected == k + 1)
        rig.command(good)                                              # keep the watchdog fed
    assert dac(rig.iio) == before
    assert rig.bridge.commands_rejected == 4
    rig.spin(3.0, every=lambda: rig.command(good),
             until=lambda: rig.diag_value('commands_rejected') == '4')
    assert rig.diag_value('commands_rejected') == '4'


def test_watchdog_fires_within_its_timeout(rig_iio):
    rig = rig_iio
    p = rig.bridge.p_max * 0.6
    want = raw_codes(p, rig.bridge.p_max)
    rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)
    assert rig.sup.state == State.RUNNING and dac(rig.iio) == want
    assert rig.spin(1.0, until=lambda: rig.sup.state == State.SAFE)
    trip = rig.sup.transitions[-1]
    delay = trip.time_s - (rig.sup._t_cmd)
    assert TIMEOUT <= delay <= TIMEOUT + 0.05, delay    # + executor latency (bench: p50, p99)
    assert 'command timeout' in trip.reason
    assert dac(rig.iio) == raw_codes(np.full(10, 5.0e4), rig.bridge.p_max)
    # Diagnostics announced it; and commands coming back resume, ramping from the safe state.
    assert rig.spin(0.5, until=lambda: any('command timeout' in s.message for a in rig.got['diag']
                                           for s in a.status))
    rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)
    assert rig.sup.state == State.RUNNING and dac(rig.iio) == want


def test_emergency_stop_and_reset(rig_iio):
    rig = rig_iio
    p = rig.bridge.p_max * 0.5
    want = raw_codes(p, rig.bridge.p_max)
    rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)
    res = rig.call('emergency_stop')
    assert res.success and 'vented' in res.message
    assert dac(rig.iio) == [0] * 10                 # vents, although safe_state holds pretension
    rig.spin(0.3, every=lambda: rig.command(p))     # commands do not leave ESTOP
    assert rig.sup.state == State.ESTOP and dac(rig.iio) == [0] * 10
    res = rig.call('reset')
    assert res.success and 'ESTOP' in res.message
    rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)
    assert rig.sup.state == State.RUNNING and dac(rig.iio) == want
    states = [tr.new for tr in rig.sup.transitions]
    assert states[-3:] == [State.ESTOP, State.WAITING, State.RUNNING]
    assert any(s.message.startswith('ESTOP') for a in rig.got['diag'] for s in a.status)


def test_modbus_registers_and_pressure_feedback(model):
    server = ModbusServer(unit=2)
    try:
        rig = Rig(backend='modbus', modbus_port=server.port, modbus_unit=2, imu_source='none')
        wait_connected(rig)
        p = model.p_max * np.linspace(0.1, 0.9, 10)
        server.set_input(0, [round(x / 100.0) for x in p[::-1]])      # 1 count = 100 Pa
        want = [int(round(x / 100.0)) for x in p]
        rig.spin(5.0, every=lambda: rig.command(p), until=lambda: server.holding(0, 10) == want)
        assert server.holding(0, 10) == want
        # A reading stamped well after the registers were set (messages published before may
        # still be queued on a loaded machine): stamps are this process's clock.
        t_read = rig.bridge.get_clock().now().nanoseconds + 50_000_000

        def fresh():
            return [m for m in rig.got['pma/pressure']
                    if m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec > t_read]
        assert rig.spin(5.0, until=fresh)
        fb = fresh()[0]
        assert list(fb.name) == rig.names
        np.testing.assert_allclose(fb.effort, p[::-1], atol=50.0)
        rig.close()
    finally:
        server.stop()


# ------------------------------------------------------------------------------- gyroscopes
class TwoSensors:
    """Two WitMotion sensors on pseudo-terminals, streaming the attitude of joint states q."""

    def __init__(self, z_s=np.eye(3), z_h=np.eye(3), m_s=np.eye(3), m_h=np.eye(3)):
        self.ptys = PtySensor(), PtySensor()
        self.z, self.m = (z_s, z_h), (m_s, m_h)
        self.q, self.qd = np.zeros(6), np.zeros(6)
        self.corrupt = False

    def send(self):
        r1, w1, r2, w2 = imus_from_joint_states(self.q, self.qd)
        for pty, z, m, r, w in zip(self.ptys, self.z, self.m, (r1, r2), (w1, w2)):
            data = bytearray(ahrs.frames_for(z @ r @ m, m.T @ w))
            if self.corrupt:
                for k in range(10, len(data), 11):
                    data[k] ^= 0xFF            # every checksum wrong
            pty.send(bytes(data))

    def close(self):
        for p in self.ptys:
            p.close()


def test_serial_gyroscopes_to_joint_states(model, rng):
    sensors = TwoSensors()
    rig = Rig(imu_source='serial', scapula_serial_port=sensors.ptys[0].port,
              humerus_serial_port=sensors.ptys[1].port, imu_timeout_s=0.1)
    try:
        lim = model.params.joint_limit_rad
        sensors.q, sensors.qd = rng.uniform(-lim, lim, 6), rng.uniform(-0.5, 0.5, 6)
        assert rig.spin(3.0, every=sensors.send, until=lambda: len(rig.got['joint_states']) > 5)
        js = rig.got['joint_states'][-1]
        assert list(js.name) == list(model.joint_names)
        np.testing.assert_allclose(js.position, sensors.q, atol=3e-4)
        np.testing.assert_allclose(js.velocity, sensors.qd, atol=5e-3)
        imu = rig.got['imu/humerus'][-1]
        assert imu.header.frame_id == 'humerus'
        r1, w1, r2, w2 = imus_from_joint_states(sensors.q, sensors.qd)
        q = matrix_to_quat(r2)
        got = np.array([imu.orientation.w, imu.orientation.x, imu.orientation.y,
                        imu.orientation.z])
        assert min(np.abs(got - q).max(), np.abs(got + q).max()) < 3e-4

        # Valves follow commands while the gyroscopes are good ...
        p = model.p_max * 0.4
        rig.spin(3.0, every=lambda: (sensors.send(), rig.command(p)),
                 until=lambda: rig.sup.state == State.RUNNING)
        assert rig.sup.state == State.RUNNING
        # ... and a corrupted stream (every checksum wrong) is the safe state within the timeout.
        sensors.corrupt = True
        t0 = time.monotonic()
        assert rig.spin(1.0, every=lambda: (sensors.send(), rig.command(p)),
                        until=lambda: rig.sup.state == State.SAFE)
        assert time.monotonic() - t0 < 0.1 + 0.15      # imu_timeout_s + loop and load
        assert 'imu' in rig.sup.reason and 'stale or corrupt' in rig.sup.reason
        assert rig.bridge.serial['humerus'].parser.checksum_errors > 0
        assert np.all(rig.bridge.out.written == 0)          # default safe state: vent
        sensors.corrupt = False
        rig.spin(3.0, every=lambda: (sensors.send(), rig.command(p)),
                 until=lambda: rig.sup.state == State.RUNNING)
        assert rig.sup.state == State.RUNNING
    finally:
        rig.close()
        sensors.close()


def test_mounting_and_zero_service(model, rng):
    m_s, m_h = rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.6, 0.6, 3)
    sensors = TwoSensors(z_s=euler_xyz_to_matrix([0.0, 0.0, 1.2]),     # yaw at power-up
                         z_h=euler_xyz_to_matrix([0.1, -0.1, -0.7]),
                         m_s=euler_xyz_to_matrix(m_s), m_h=euler_xyz_to_matrix(m_h))
    rig = Rig(imu_source='serial', scapula_serial_port=sensors.ptys[0].port,
              humerus_serial_port=sensors.ptys[1].port,
              scapula_mounting_euler_xyz=list(m_s), humerus_mounting_euler_xyz=list(m_h))
    try:
        assert rig.spin(3.0, every=sensors.send, until=lambda: len(rig.got['joint_states']) > 3)
        assert np.abs(rig.got['joint_states'][-1].position).max() > 0.05   # not zeroed yet
        res = rig.call('zero_imus')
        assert res.success, res.message
        lim = model.params.joint_limit_rad
        sensors.q = rng.uniform(-lim, lim, 6)
        rig.spin(3.0, every=sensors.send, until=lambda: np.allclose(
            rig.got['joint_states'][-1].position, sensors.q, atol=5e-4))
        np.testing.assert_allclose(rig.got['joint_states'][-1].position, sensors.q, atol=5e-4)
    finally:
        rig.close()
        sensors.close()


def imu_msg(r, w, stamp):
    m = Imu()
    m.header.stamp = stamp
    qw, qx, qy, qz = matrix_to_quat(r)
    m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z = qw, qx, qy, qz
    m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = (float(x) for x in w)
    return m


def test_external_imu_topics(model, rng):
    rig = Rig(imu_source='topics', scapula_imu_topic='drv/scapula/imu',
              humerus_imu_topic='drv/humerus/imu')
    pubs = [rig.peer.create_publisher(Imu, f'drv/{s}/imu', 10) for s in ('scapula', 'humerus')]
    try:
        lim = model.params.joint_limit_rad
        q, qd = rng.uniform(-lim, lim, 6), rng.uniform(-0.5, 0.5, 6)
        r1, w1, r2, w2 = imus_from_joint_states(q, qd)

        def send():
            stamp = rig.peer.get_clock().now().to_msg()
            pubs[0].publish(imu_msg(r1, w1, stamp))
            pubs[1].publish(imu_msg(r2, w2, stamp))
        assert rig.spin(3.0, every=send, until=lambda: len(rig.got['joint_states']) > 3)
        np.testing.assert_allclose(rig.got['joint_states'][-1].position, q, atol=1e-9)
        np.testing.assert_allclose(rig.got['joint_states'][-1].velocity, qd, atol=1e-9)
        hostile = imu_msg(r1, w1, rig.peer.get_clock().now().to_msg())
        hostile.orientation.x = float('nan')
        pubs[0].publish(hostile)
        rig.spin(0.2)
        assert rig.bridge.trackers['scapula'].rejected == 1
    finally:
        rig.close()


def test_a_bridge_that_fell_behind_publishes_the_newest_sample_not_a_backlog(model, rng):
    # While the bridge is busy (here: not spun) its gyroscopes go on sending. Afterwards it
    # must publish the newest attitude, not work through old samples each stamped as new
    # (a queue of 10 at 500 Hz put 20-30 ms of dead time into the closed loop, issue 6).
    rig = Rig(imu_source='topics', scapula_imu_topic='drv/scapula/imu',
              humerus_imu_topic='drv/humerus/imu')
    pubs = [rig.peer.create_publisher(Imu, f'drv/{s}/imu', 10) for s in ('scapula', 'humerus')]
    try:
        assert rig.spin(5.0, until=lambda: all(p.get_subscription_count() for p in pubs))
        lim = model.params.joint_limit_rad
        poses = [rng.uniform(-lim, lim, 6) for _ in range(20)]
        for q in poses:                       # a burst while the bridge does not run
            r1, w1, r2, w2 = imus_from_joint_states(q, np.zeros(6))
            stamp = rig.peer.get_clock().now().to_msg()
            pubs[0].publish(imu_msg(r1, w1, stamp))
            pubs[1].publish(imu_msg(r2, w2, stamp))
        time.sleep(0.2)                       # every sample has reached the bridge's reader
        rig.spin(0.5)
        got = rig.got['joint_states']
        assert got, 'no joint state after the burst'
        np.testing.assert_allclose(got[-1].position, poses[-1], atol=1e-9)
        assert len(got) <= 2, f'{len(got)} joint states from a backlog of old samples'
    finally:
        rig.close()


def test_joint_states_carry_the_time_the_gyroscopes_measured(model):
    # The controller judges the age of a state by its stamp: it must be the measurement's, not
    # the moment the bridge came round to it. The older of the two sensors' stamps is used.
    rig = Rig(imu_source='topics', scapula_imu_topic='drv/scapula/imu',
              humerus_imu_topic='drv/humerus/imu')
    pubs = [rig.peer.create_publisher(Imu, f'drv/{s}/imu', 10) for s in ('scapula', 'humerus')]
    try:
        assert rig.spin(5.0, until=lambda: all(p.get_subscription_count() for p in pubs))
        r1, w1, r2, w2 = imus_from_joint_states(np.full(6, 0.01), np.zeros(6))
        older, newer = (Time(sec=1000, nanosec=250_000_000), Time(sec=1000, nanosec=252_000_000))
        pubs[0].publish(imu_msg(r1, w1, newer))
        pubs[1].publish(imu_msg(r2, w2, older))
        assert rig.spin(3.0, until=lambda: rig.got['joint_states'])
        stamp = rig.got['joint_states'][-1].header.stamp
        assert (stamp.sec, stamp.nanosec) == (1000, 250_000_000)
    finally:
        rig.close()


def test_a_bridge_that_fell_behind_applies_the_newest_command():
    # A queue of commands behind a stall is 10 control periods of dead time (measured: 20 ms,
    # and the loop oscillated): after a stall the newest command counts, not the backlog.
    rig = Rig(imu_source='none', slew_rate_pa_s=1e9)
    try:
        wait_connected(rig)
        rig.command(np.full(10, 1e5))
        assert rig.spin(3.0, until=lambda: rig.sup.state == State.RUNNING)
        rig.got['bridge/applied_pressure'].clear()
        for k in range(20):                   # a burst while the bridge does not run
            rig.command(np.full(10, 1e5 + 1e3 * (k + 1)))
        time.sleep(0.2)
        newest = 1e5 + 2e4

        def applied_list():
            return [float(m.effort[0]) for m in rig.got['bridge/applied_pressure']]
        # until the newest is applied (a loaded machine may run the bridge's timer, with the
        # command it had, before the burst is delivered): whatever comes first must not be old
        rig.spin(1.0, until=lambda: any(abs(p - newest) < 1.0 for p in applied_list()))
        applied = applied_list()
        backlog = [p for p in applied if 1e5 < p < 1e5 + 2e4]
        assert applied and applied[-1] == pytest.approx(1e5 + 2e4), applied
        assert not backlog, f'old commands from the backlog were applied: {backlog}'
    finally:
        rig.close()


def test_an_internal_error_is_the_safe_state_not_a_dead_node(rig_iio):
    rig = rig_iio
    p = rig.bridge.p_max * 0.5
    want = raw_codes(p, rig.bridge.p_max)
    rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)

    def boom():
        raise RuntimeError('device in an unforeseen state')
    real = rig.bridge.out.backend.read_feedback_volts
    rig.bridge.out.backend.read_feedback_volts = boom
    assert rig.spin(2.0, every=lambda: rig.command(p), until=lambda: rig.sup.state == State.SAFE)
    assert 'internal error' in rig.sup.reason and rig.bridge.internal_errors >= 1
    assert dac(rig.iio) == raw_codes(np.full(10, 5.0e4), rig.bridge.p_max)
    rig.spin(0.3, every=lambda: rig.command(p))
    assert rig.sup.state == State.SAFE             # latched: no chatter while the bug persists
    rig.bridge.out.backend.read_feedback_volts = real
    assert rig.call('reset').success
    assert rig.spin(5.0, every=lambda: rig.command(p), until=lambda: dac(rig.iio) == want)


def test_the_schema_offers_every_backend_and_no_other():
    from pma_hw_bridge.backends import BACKENDS
    from pma_hw_bridge.bridge_node import SCHEMA
    assert SCHEMA.spec('backend').choices == BACKENDS
    assert SCHEMA.defaults()['backend'] == 'dry_run'      # no device without asking for one
