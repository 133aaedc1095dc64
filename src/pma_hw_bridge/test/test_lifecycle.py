"""
The bridge as a managed node, driven through its lifecycle services as `ros2 lifecycle` drives it.

autostart false: UNCONFIGURED, nothing open or written; configure: INACTIVE, the backend open,
still nothing written; activate: the safe state first, then commands reach the valves;
deactivate: the safe state, later commands not written; shutdown: the safe state. autostart
(the default): ACTIVE at start. A configure that fails returns FAILURE and leaves the node
UNCONFIGURED, alive, with a log that names the cause. The dry-run backend shows every write
(its write_volts is wrapped); the fake IIO device shows what a DAC would hold.
"""

import time

from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
import numpy as np
from pma_description.params import load_params
from pma_description.testing import isolate_this_process, ros_test_env
from pma_hw_bridge.emulators import make_fake_iio, read_iio
from pma_hw_bridge.safety import State
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rig import Output, raw_codes, Rig, start_node, wait_connected

PRETENSION = 5.0e4
SHOULDER = load_params()
NAMES, P_MAX = list(SHOULDER.muscle_names), SHOULDER.p_max_pa
SAFE = np.full(len(NAMES), PRETENSION)


@pytest.fixture(scope='module', autouse=True)
def ros():
    isolate_this_process()
    rclpy.init()
    yield
    rclpy.shutdown()


class Lifecycle:
    """The bridge's lifecycle services from a peer node, as `ros2 lifecycle get/set` calls them."""

    def __init__(self, node, spin, name='bridge'):
        self.spin = spin
        self.get = node.create_client(GetState, f'{name}/get_state')
        self.change = node.create_client(ChangeState, f'{name}/change_state')
        self.transitions = node.create_client(GetAvailableTransitions,
                                              f'{name}/get_available_transitions')

    def _call(self, client, request, timeout=10.0):
        assert client.wait_for_service(timeout_sec=timeout), f'no service {client.srv_name}'
        fut = client.call_async(request)
        assert self.spin(timeout, fut.done), f'no reply from {client.srv_name}'
        return fut.result()

    def state(self) -> str:
        """`ros2 lifecycle get /bridge`."""
        return self._call(self.get, GetState.Request()).current_state.label

    def available(self):
        reply = self._call(self.transitions, GetAvailableTransitions.Request())
        return {t.transition.label: t.transition for t in reply.available_transitions}

    def set(self, label: str) -> bool:
        """`ros2 lifecycle set /bridge <label>`: the transition of that label, by its id."""
        available = self.available()
        assert label in available, f'{label} not available: {sorted(available)}'
        request = ChangeState.Request()
        request.transition = available[label]
        return self._call(self.change, request).success


def rig_lifecycle(rig):
    return Lifecycle(rig.peer, lambda seconds, until: rig.spin(seconds, until=until))


class Writes:
    """Every write to a backend, in order: (volts, force)."""

    def __init__(self, backend):
        self.log = []
        real = backend.write_volts

        def write(volts, force=False):
            self.log.append((np.array(volts, dtype=float), force))
            real(volts, force)
        backend.write_volts = write

    def __len__(self):
        return len(self.log)


def volts(rig, pressures):
    """Return what the valves hold for these pressures (the dry-run backend keeps the volts)."""
    return rig.bridge.cal.volts(np.asarray(pressures, dtype=float), rig.bridge.p_max)


@pytest.fixture
def managed():
    rig = Rig(autostart=False, imu_source='none', safe_state='hold_pretension',
              pretension_pa=[PRETENSION], command_timeout_s=0.5)
    rig.lc = rig_lifecycle(rig)
    wait_connected(rig)
    yield rig
    rig.close()


def test_the_lifecycle_gates_every_valve_write(managed):
    rig, lc, bridge = managed, managed.lc, managed.bridge
    p = P_MAX * 0.4
    send = lambda: rig.command(p, NAMES)  # noqa: E731

    # UNCONFIGURED: nothing open, commands ignored, the services say why they cannot act
    assert lc.state() == 'unconfigured'
    assert sorted(lc.available()) == ['configure', 'shutdown']
    assert bridge.out is None
    assert rig.spin(3.0, every=send, until=lambda: bridge.commands_ignored > 3)
    res = rig.call('emergency_stop')
    assert not res.success and 'unconfigured' in res.message
    assert not rig.call('zero_imus').success

    # configure -> INACTIVE: the backend is open, and still nothing is written
    assert lc.set('configure')
    assert lc.state() == 'inactive'
    backend = bridge.out.backend
    assert backend.name == 'dry_run' and backend.writes == 0
    writes = Writes(backend)
    rig.spin(0.5, every=send)
    assert len(writes) == 0 and bridge.out.written is None
    assert rig.sup.state == State.WAITING and rig.sup.commands == 0
    res = rig.call('reset')
    assert not res.success and 'inactive' in res.message
    assert rig.spin(3.0, until=lambda: rig.diag_value('lifecycle') == 'inactive')

    # activate -> ACTIVE: the safe state first, on every channel; then the commands
    assert lc.set('activate')
    assert lc.state() == 'active'
    first, force = writes.log[0]
    assert force
    np.testing.assert_allclose(first, volts(rig, SAFE))
    assert rig.spin(5.0, every=send, until=lambda: np.allclose(backend.volts, volts(rig, p)))
    assert rig.sup.state == State.RUNNING
    assert rig.spin(3.0, until=lambda: rig.diag_value('lifecycle') == 'active')

    # deactivate -> INACTIVE: the safe state, and later commands are not written
    assert lc.set('deactivate')
    assert lc.state() == 'inactive'
    np.testing.assert_allclose(backend.volts, volts(rig, SAFE))
    assert writes.log[-1][1]                               # forced: every channel
    n = len(writes)
    rig.spin(0.5, every=send)
    assert len(writes) == n
    np.testing.assert_allclose(backend.volts, volts(rig, SAFE))
    assert rig.sup.state == State.SAFE and rig.sup.reason == 'lifecycle: deactivated'
    # the last applied setpoints published are the safe state
    assert rig.spin(3.0, until=lambda: rig.got['bridge/applied_pressure'] and np.allclose(
        rig.got['bridge/applied_pressure'][-1].effort, SAFE, atol=1.0))

    # activate again: WAITING for a new command (the deactivation is no fault to reset)
    assert lc.set('activate')
    assert rig.sup.state == State.WAITING
    assert rig.spin(5.0, every=send, until=lambda: np.allclose(backend.volts, volts(rig, p)))
    assert rig.sup.state == State.RUNNING

    # shutdown -> FINALIZED: the safe state, nothing written after it
    assert lc.set('shutdown')
    assert lc.state() == 'finalized'
    np.testing.assert_allclose(backend.volts, volts(rig, SAFE))
    assert rig.sup.state == State.SHUTDOWN
    n = len(writes)
    rig.spin(0.3, every=send)
    assert len(writes) == n
    assert bridge.done or rig.spin(2.0, until=lambda: bridge.done)   # main() would end now


def test_autostart_is_active_at_start():
    rig = Rig(imu_source='none')
    try:
        lc = rig_lifecycle(rig)
        assert lc.state() == 'active'
        assert sorted(lc.available()) == ['deactivate', 'shutdown']
        assert rig.bridge.out.backend.writes >= 1                   # the safe state
        wait_connected(rig)
        p = P_MAX * 0.3
        assert rig.spin(5.0, every=lambda: rig.command(p),
                        until=lambda: np.allclose(rig.bridge.out.backend.volts, volts(rig, p)))
        assert rig.spin(3.0, until=lambda: rig.diag_value('lifecycle') == 'active')
    finally:
        rig.close()


def test_a_configure_that_fails_leaves_the_node_unconfigured(capfd):
    rig = Rig(autostart=False, backend='iio', iio_device_path='/nonexistent/iio:device9',
              imu_source='none')
    try:
        lc = rig.lc = rig_lifecycle(rig)
        assert not lc.set('configure')                  # FAILURE, not an exception
        assert lc.state() == 'unconfigured'
        assert rig.bridge.out is None
        err = capfd.readouterr().err
        assert 'configure failed' in err and '/nonexistent/iio:device9' in err, err
        assert 'Traceback' not in err
        assert rig.spin(3.0, until=lambda: 'iio:device9' in (
            rig.diag_value('last_transition_error') or ''))
        # alive: it answers, and still shuts down cleanly
        assert sorted(lc.available()) == ['configure', 'shutdown']
        assert not lc.set('configure')
        assert lc.set('shutdown') and lc.state() == 'finalized'
    finally:
        rig.close()


class FlakyWrites:
    """
    A backend whose next `fail` forced writes raise BackendError, as an unplugged device's.

    Forced writes: those of the lifecycle transitions (every channel), not the loop's.
    """

    def __init__(self, backend):
        from pma_hw_bridge.backends import BackendError
        self.fail = 0
        real = backend.write_volts

        def write(volts, force=False):
            if force and self.fail > 0:
                self.fail -= 1
                raise BackendError('dry run: device unplugged')
            real(volts, force)
        backend.write_volts = write


def test_an_activate_whose_safe_state_write_fails_stays_inactive(managed):
    rig, lc = managed, managed.lc
    assert lc.set('configure')
    flaky = FlakyWrites(rig.bridge.out.backend)
    flaky.fail = 1
    assert not lc.set('activate')                   # FAILURE: nothing was written
    assert lc.state() == 'inactive' and rig.bridge.out.backend.writes == 0
    assert lc.set('activate') and lc.state() == 'active'
    np.testing.assert_allclose(rig.bridge.out.backend.volts, volts(rig, SAFE))


def test_a_deactivate_that_cannot_write_is_an_error_the_safe_state_ends(managed):
    rig, lc = managed, managed.lc
    p = P_MAX * 0.5
    assert lc.set('configure') and lc.set('activate')
    backend = rig.bridge.out.backend
    assert rig.spin(5.0, every=lambda: rig.command(p, NAMES),
                    until=lambda: np.allclose(backend.volts, volts(rig, p)))
    FlakyWrites(backend).fail = 2                   # the deactivate's write and its retry
    assert not lc.set('deactivate')                 # ERROR -> on_error
    assert lc.state() == 'unconfigured' and rig.bridge.out is None
    np.testing.assert_allclose(backend.volts, volts(rig, SAFE))     # on_error's write
    assert rig.spin(3.0, until=lambda: 'NOT written' in (
        rig.diag_value('last_transition_error') or ''))
    assert lc.set('configure') and lc.set('activate')               # and it comes back


def dac(root):
    return [int(read_iio(root, f'out_voltage{i}_raw')) for i in range(10)]


def powered_down(root):
    return [read_iio(root, f'out_voltage{i}_powerdown') for i in range(10)]


def test_a_dac_is_untouched_until_activate_and_safe_after(tmp_path):
    root = make_fake_iio(str(tmp_path / 'iio'))
    rig = Rig(autostart=False, backend='iio', iio_device_path=root, imu_source='none',
              safe_state='hold_pretension', pretension_pa=[PRETENSION])
    safe = raw_codes(SAFE, P_MAX)
    p = P_MAX * 0.6
    try:
        lc = rig_lifecycle(rig)
        wait_connected(rig)
        assert lc.set('configure')
        rig.spin(0.3, every=lambda: rig.command(p))
        assert dac(root) == [0] * 10 and powered_down(root) == ['1'] * 10     # untouched
        assert lc.set('activate')
        assert dac(root) == safe and powered_down(root) == ['0'] * 10
        assert rig.spin(5.0, every=lambda: rig.command(p),
                        until=lambda: dac(root) == raw_codes(p, P_MAX))
        assert lc.set('deactivate') and dac(root) == safe
        # cleanup closes the device; configure opens it again, with a new supervisor
        assert lc.set('cleanup') and lc.state() == 'unconfigured' and rig.bridge.out is None
        assert dac(root) == safe
        assert lc.set('configure') and lc.set('activate')
        assert rig.sup.state == State.WAITING
        assert rig.spin(5.0, every=lambda: rig.command(p),
                        until=lambda: dac(root) == raw_codes(p, P_MAX))
    finally:
        rig.close()                                     # destroy_node: shutdown, the safe state
    assert dac(root) == safe


def test_an_emergency_stop_while_inactive_vents_and_stays_latched():
    rig = Rig(imu_source='none', safe_state='hold_pretension', pretension_pa=[PRETENSION])
    p = P_MAX * 0.5
    try:
        lc = rig_lifecycle(rig)
        wait_connected(rig)
        backend = rig.bridge.out.backend
        assert lc.set('deactivate')
        np.testing.assert_allclose(backend.volts, volts(rig, SAFE))
        res = rig.call('emergency_stop')
        assert res.success
        np.testing.assert_allclose(backend.volts, volts(rig, np.zeros(10)))   # vented
        assert lc.set('activate')
        assert rig.sup.state == State.ESTOP            # activate does not clear an ESTOP
        rig.spin(0.3, every=lambda: rig.command(p))
        np.testing.assert_allclose(backend.volts, volts(rig, np.zeros(10)))
        assert rig.call('reset').success
        assert rig.spin(5.0, every=lambda: rig.command(p),
                        until=lambda: np.allclose(backend.volts, volts(rig, p)))
    finally:
        rig.close()


def test_lifecycle_of_the_bridge_process():
    """As `ros2 run pma_hw_bridge bridge --ros-args -p autostart:=false` and `ros2 lifecycle`."""
    env = ros_test_env()
    proc = start_node('pma_hw_bridge.bridge_node', env, 'autostart:=false', 'imu_source:=none')
    output = Output(proc)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']))
    node = rclpy.create_node('lifecycle_test_client', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)

    def spin(seconds, until):
        end = time.monotonic() + seconds
        while time.monotonic() < end and not until():
            ex.spin_once(timeout_sec=0.01)
        return until()
    try:
        lc = Lifecycle(node, spin)
        assert lc.state() == 'unconfigured', output.text()
        assert 'autostart false' in ''.join(output.lines)
        assert lc.set('configure') and lc.state() == 'inactive'
        assert lc.set('activate') and lc.state() == 'active'
        assert output.wait_for('bridge up', 10.0)
        assert lc.set('shutdown')
        proc.wait(timeout=10.0)                        # FINALIZED: the process ends by itself
        out = output.text()
        assert proc.returncode == 0, out
        assert 'shutdown: safe state vent' in out and '-> SHUTDOWN' in out, out
        assert 'Traceback' not in out, out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
