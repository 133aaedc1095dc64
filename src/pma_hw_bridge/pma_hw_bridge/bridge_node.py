"""
The hardware bridge node: pressure commands -> proportional valves, gyroscopes -> joint states.

Thin shell over the core (calibration, safety, valves, backends, ahrs, sensors, attitude):
it holds parameters, converts messages, and runs two timers: the main loop at rate_hz (serial
polling, slew, feedback, publishing) and the command watchdog, re-armed by every valid command so
it fires command_timeout_s after the last one. Safety times use the monotonic wall clock, never
ROS time, so use_sim_time or clock jumps cannot stretch a timeout.

A managed (lifecycle) node; the safety supervisor (safety.py: WAITING, RUNNING, SAFE, ESTOP,
SHUTDOWN) works inside ACTIVE, and the valves are written only while ACTIVE, apart from the safe
state a deactivate, a shutdown or an error writes and an emergency stop's vent:
- UNCONFIGURED: parameters declared, topics and services exist; no backend, no serial port is
  open and the valves are not touched.
- configure: loads the shoulder parameters and the calibration, opens the backend and the serial
  gyroscopes, and writes nothing -> INACTIVE. A failure (no device, a bad calibration) is logged
  and returns FAILURE: the node stays UNCONFIGURED, with nothing open.
- INACTIVE: commands are ignored (counted); the gyroscopes are read (~/zero_imus works); the
  valves hold what they had (before the first activate: whatever the device held).
- activate: the supervisor's output (the safe state, or the vent of a latched ESTOP) is written
  to every channel first, then commands pass -> ACTIVE. A supervisor in the safe state of a
  deactivate starts over WAITING for a new command; any other SAFE or ESTOP stays latched.
- deactivate: the safe state (`safe_state`; ESTOP keeps venting) is written, the writing stops
  -> INACTIVE.
- cleanup: closes the backend and the serial ports -> UNCONFIGURED.
- shutdown, from any state (`ros2 lifecycle set /bridge shutdown`, SIGINT/SIGTERM/SIGHUP through
  main_for, destroy_node): the safe state is written and read back, then the backend closes ->
  FINALIZED, and main() ends the process (the launch files end with it).
- on_error (a transition that raised or could not write the safe state): the safe state, the
  backend closed -> UNCONFIGURED.
`autostart` (default true) configures and activates at start-up: the node starts as a plain node
did; a failure there ends it with "cannot start" (exit code 2).

Subscribes pma/pressure_command (used while ACTIVE). Publishes while ACTIVE only (lifecycle
publishers): imu/scapula, imu/humerus, joint_states, pma/pressure (valve feedback, where the
backend has inputs), ~/applied_pressure (the setpoints written to the valves, Pa; the last one
is the safe state a deactivate wrote). /diagnostics in every state, its `lifecycle` value the
lifecycle state: every second while INACTIVE or ACTIVE, and at every transition. Services
~/emergency_stop (INACTIVE or ACTIVE: vents every valve), ~/reset (ACTIVE), ~/zero_imus (INACTIVE
or ACTIVE), and rclpy's lifecycle services ~/change_state, ~/get_state, ~/get_available_states,
~/get_available_transitions, ~/get_transition_graph (`ros2 lifecycle get/set /bridge`).
"""

import math
import os
import signal
import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from pma_description.param_schema import load_schema
from pma_description.params import JOINT_NAMES, load_params, ParameterError
from pma_description.rotations import matrix_to_quat
from pma_ros.ros_common import (
    declare_parameters,
    diagnostic,
    diagnostic_array,
    joint_state_msg,
    main_for,
    MessageError,
    named_values,
    SENSOR_QOS,
    ThrottledLogger,
)
from pma_ros.topics import (
    APPLIED_PRESSURE,
    DIAGNOSTICS,
    IMU,
    JOINT_STATES,
    PRESSURE,
    PRESSURE_COMMAND,
    publisher_qos,
    subscription_qos,
)
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from .attitude import Attitude
from .backends import BackendError, make_backend
from .calibration import CalibrationError, load_calibration
from .safety import safe_pressures, State, Supervisor
from .sensors import SensorTracker, SerialSensor
from .valves import SafeStateWrite, ValveOutput

PACKAGE = 'pma_hw_bridge'
SEGMENTS = ('scapula', 'humerus')
#: The supervisor's reason for the safe state a deactivate writes (the next activate resets it).
DEACTIVATED = 'lifecycle: deactivated'
#: The lifecycle states with an open backend.
CONFIGURED = ('inactive', 'active')
SUCCESS, FAILURE, ERROR = (TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE,
                           TransitionCallbackReturn.ERROR)
#: Every parameter's type, default, description and validation.
SCHEMA = load_schema(PACKAGE, 'bridge')


class BridgeNode(LifecycleNode):
    def __init__(self, **kwargs):
        super().__init__('bridge', **kwargs)
        self._lc = 'unconfigured'        # the lifecycle state the last transition reached
        self._active = False             # the valves are written (ACTIVE)
        self._finalized = False          # the hardware is shut down (terminal)
        self._transition_error = None    # what made the last transition fail
        self._shutdown_reason = 'lifecycle shutdown'
        self._exit_at = None             # when main_for ends the process (FINALIZED)
        self._warned_inactive = False
        self.out = None                  # ValveOutput, from configure (kept after shutdown)
        self.muscles = self.p_max = self.cal = self.attitude = self.trackers = None
        self.serial = {}
        self.loop = self.watchdog = None
        declare_parameters(self, SCHEMA)
        g = self._param = lambda name: self.get_parameter(name).value
        self.log = self.get_logger()
        self.errors = ThrottledLogger(self.log, 1.0)
        self.safe_state = g('safe_state')
        self.imu_source = g('imu_source')
        self.imu_timeout = g('imu_timeout_s')
        self.commands_rejected = 0
        self.commands_ignored = 0        # received while not ACTIVE
        self.last_rejection = ''
        self.feedback_errors = 0
        self.internal_errors = 0
        self._t_diag = -math.inf
        self._applied_last, self._t_applied = None, -math.inf
        self._interfaces(g)
        if g('autostart'):
            self._autostart()
        else:
            self.log.info('autostart false: unconfigured, the valves untouched; '
                          '`ros2 lifecycle set /bridge configure`, then `activate`')

    # ----------------------------------------------------------------------------- set-up
    def _interfaces(self, g) -> None:
        """Topics and services, in every lifecycle state; the callbacks look at the state."""
        best_effort = g('best_effort_qos')

        def publisher(msg_type, topic):      # publishes only while ACTIVE
            return self.create_lifecycle_publisher(msg_type, topic,
                                                   publisher_qos(topic, best_effort))

        self.pub_imu = {s: publisher(Imu, IMU[s]) for s in SEGMENTS}
        self.pub_joints = publisher(JointState, JOINT_STATES)
        self.pub_pressure = publisher(JointState, PRESSURE)
        self.pub_applied = publisher(JointState, APPLIED_PRESSURE)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                              publisher_qos(DIAGNOSTICS, best_effort))
        if self.imu_source == 'topics':
            for s in SEGMENTS:
                self.create_subscription(Imu, g(f'{s}_imu_topic'),
                                         lambda msg, s=s: self._on_imu(s, msg), SENSOR_QOS)
        self.create_subscription(JointState, PRESSURE_COMMAND, self._on_command,
                                 subscription_qos(PRESSURE_COMMAND, best_effort))
        self.create_service(Trigger, '~/emergency_stop', self._srv_estop)
        self.create_service(Trigger, '~/reset', self._srv_reset)
        self.create_service(Trigger, '~/zero_imus', self._srv_zero)

    def _autostart(self) -> None:
        """Configure and activate now; a failure raises its cause (main(): cannot start)."""
        if self.trigger_configure() != SUCCESS:
            raise self._start_error('configure')
        if self.trigger_activate() != SUCCESS:
            error = self._start_error('activate')
            if self._lc == 'inactive':
                self.trigger_cleanup()
            raise error

    def _start_error(self, transition: str) -> Exception:
        return self._transition_error or BackendError(f'{transition} failed (see the log)')

    def _release(self, forget: bool) -> None:
        """Timers off, serial ports and backend closed; forget: drop them (cleanup)."""
        self._active = False
        for timer in (self.loop, self.watchdog):
            if timer is not None:
                try:
                    self.destroy_timer(timer)
                except Exception:  # noqa: BLE001 - the node may be half destroyed
                    pass
        self.loop = self.watchdog = None
        if self.out is not None:
            try:
                self.out.backend.close()
            except Exception:  # noqa: BLE001 - closing a dead device
                pass
        for sensor in self.serial.values():
            sensor.close()
        if forget:
            self.out = self.attitude = self.trackers = None
            self.serial = {}

    # ----------------------------------------------------------------------------- lifecycle
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Load the shoulder parameters and the calibration, open the devices; write nothing."""
        g = self._param
        self._transition_error = None
        try:
            shoulder = load_params(g('params_file') or None)
            muscles, p_max = shoulder.muscle_names, shoulder.p_max_pa
            cal = load_calibration(g('calibration_file') or None, muscles)
            safe = safe_pressures(self.safe_state, g('pretension_pa'), p_max)
            sup = Supervisor(p_max, g('slew_rate_pa_s'), safe, g('command_timeout_s'),
                             g('auto_resume'), t0=time.monotonic(),
                             max_dt_s=2.0 / g('rate_hz'))
            v_lo, v_hi = cal.volt_limits(p_max)
            backend = make_backend(g('backend'), cal, v_lo, v_hi,
                                   iio_device_path=g('iio_device_path'),
                                   iio_feedback_device_path=g('iio_feedback_device_path'),
                                   host=g('modbus_host'), port=g('modbus_port'),
                                   unit=g('modbus_unit'), timeout_s=g('modbus_timeout_s'))
            self.out = ValveOutput(sup, cal, backend, p_max)
            self.muscles, self.p_max, self.cal = muscles, p_max, cal
            self.attitude = Attitude(g('scapula_mounting_euler_xyz'),
                                     g('humerus_mounting_euler_xyz'))
            self.trackers = {s: SensorTracker(s) for s in SEGMENTS}
            self.serial = {}
            if self.imu_source == 'serial':
                t = time.monotonic()
                for s in SEGMENTS:
                    self.serial[s] = SerialSensor(self.trackers[s], g(f'{s}_serial_port'),
                                                  g(f'{s}_serial_baud'))
                    self.serial[s].poll(t)   # opens it; a port that fails is retried, a fault
            self.watchdog = self.create_timer(g('command_timeout_s'), self._on_watchdog)
            self.watchdog.cancel()           # armed while ACTIVE
            self.loop = self.create_timer(1.0 / g('rate_hz'), self._tick)
        except Exception as exc:  # noqa: BLE001 - whatever it is: nothing open, UNCONFIGURED
            self._release(forget=True)
            self._transition_error = exc
            self.log.error(f'configure failed, still unconfigured (nothing open, nothing '
                           f'written): {exc}')
            self._publish_diagnostics()
            return FAILURE
        self._t_diag = -math.inf
        self._applied_last, self._t_applied = None, -math.inf
        self._warned_inactive = False
        self._lc = 'inactive'
        self.log.info(f'configured: {backend.describe()}, calibration {cal.source}, imu '
                      f'{self.imu_source}; the valves are written from activate on')
        self._publish_diagnostics()
        return super().on_configure(state)

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Write the safe state first (every channel), then let commands reach the valves."""
        try:
            t = time.monotonic()
            sup = self.out.sup
            if sup.state == State.SAFE and sup.reason == DEACTIVATED:
                sup.reset(t)                 # as at start: WAITING for a new command
            # The safe state is the first thing any valve sees.
            if not self.out.write(sup.output, force=True):
                self._transition_error = BackendError(
                    f'cannot write the safe state at start: {self.out.backend_error}')
                self.log.error(f'activate failed, still inactive: {self._transition_error}')
                self._after_write(sup.pop_transitions())
                return FAILURE
            for tracker in self.trackers.values():
                tracker.new = False          # joint states from samples after this on
            self._active, self._lc, self._warned_inactive = True, 'active', False
            self.watchdog.reset()
            ret = super().on_activate(state)     # the lifecycle publishers publish from now on
            self._after_write(sup.pop_transitions())
            self._publish_applied(t)
            self._publish_diagnostics()
            self.log.info(f'bridge up: {self.out.backend.describe()}, calibration '
                          f'{self.cal.source}, imu {self.imu_source}, safe state '
                          f'{self.safe_state} ({self._fmt(sup.safe)} Pa), p_max '
                          f'{self._fmt(self.p_max)} Pa')
            return ret
        except Exception as exc:  # noqa: BLE001 - on_error puts the valves in the safe state
            return self._transition_raised('activate', exc)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Write the safe state, then nothing more until activate."""
        try:
            self._active, self._lc, self._warned_inactive = False, 'inactive', False
            self.watchdog.cancel()
            t = time.monotonic()
            sup = self.out.sup
            out = sup.trip(t, DEACTIVATED, latch=False)     # ESTOP stays ESTOP (vent)
            ok = self.out.write(out, force=True) or self.out.write(out, force=True)
            self._publish_applied(t)             # the last setpoints: the safe state
            ret = super().on_deactivate(state)
            self._after_write(sup.pop_transitions())
            if not ok:
                self._transition_error = BackendError(
                    f'deactivate: the safe state was NOT written: {self.out.backend_error}')
                self.log.error(str(self._transition_error))
                return ERROR
            self.log.info(f'deactivated: valves at {self._fmt(out)} Pa ({sup.state.value}: '
                          f'{sup.reason}); commands are ignored until activate')
            self._publish_diagnostics()
            return ret
        except Exception as exc:  # noqa: BLE001
            return self._transition_raised('deactivate', exc)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the backend and the serial ports (the valves keep the deactivate's safe state)."""
        try:
            self._release(forget=True)
            self._lc = 'unconfigured'
            self._warned_inactive = False
            self.log.info('cleaned up: backend and serial ports closed; unconfigured')
            self._publish_diagnostics()
            return super().on_cleanup(state)
        except Exception as exc:  # noqa: BLE001
            return self._transition_raised('cleanup', exc)

    def on_shutdown(self, state: LifecycleState = None):
        """
        Safe state to the valves first (written and read back), then everything else.

        With a state: the lifecycle's shutdown transition. Without (main_for at SIGINT/SIGTERM,
        destroy_node): the node ends, through the shutdown transition where the lifecycle
        allows it, directly where not (a context already shut down).
        """
        if state is None:
            if not getattr(self, '_finalized', True) and self._lc != 'finalized':
                try:
                    self._shutdown_reason = 'node shutdown'
                    self.trigger_shutdown()
                except Exception:  # noqa: BLE001 - the safe state is written below instead
                    pass
                self._shutdown_hardware('node shutdown')     # nothing if already done
            return None
        try:
            self._shutdown_hardware(self._shutdown_reason)
        except Exception as exc:  # noqa: BLE001 - FINALIZED whatever happens
            self.log.error(f'shutdown: {type(exc).__name__}: {exc}')
        self._exit_at = time.monotonic() + 0.5   # main_for ends once the reply has gone out
        return super().on_shutdown(state)

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Handle a failed transition: the safe state, the backend closed -> UNCONFIGURED."""
        try:
            self._active = False
            self.log.error(f'lifecycle error (from {state.label}): {self._transition_error}; '
                           'safe state, then the backend closes')
            if self.out is not None:
                sup = self.out.sup
                out = sup.trip(time.monotonic(), f'lifecycle error: {self._transition_error}')
                if self.out.write(out, force=True) or self.out.write(out, force=True):
                    self.log.warning(f'on_error: valves at {self._fmt(out)} Pa; unconfigured')
                else:
                    self.log.error(f'on_error: the safe state was NOT written: '
                                   f'{self.out.backend_error}')
                self._after_write(sup.pop_transitions())
        except Exception as exc:  # noqa: BLE001 - release the hardware whatever happens
            self.log.error(f'on_error: {type(exc).__name__}: {exc}')
        self._release(forget=True)
        self._lc = 'unconfigured'
        self._publish_diagnostics()
        super().on_error(state)
        return SUCCESS

    def _transition_raised(self, transition: str, exc: Exception) -> TransitionCallbackReturn:
        """Log an unforeseen exception of a transition: ERROR, so on_error makes valves safe."""
        self._transition_error = exc
        self.log.error(f'{transition} failed: {type(exc).__name__}: {exc}')
        return ERROR

    def _shutdown_hardware(self, reason: str) -> None:
        if self._finalized:
            return
        self._finalized, self._active, self._lc = True, False, 'finalized'
        if self.out is None:
            self._release(forget=True)
            try:
                self.log.info('shutdown: unconfigured, no backend open: the valves untouched')
                self._publish_diagnostics()
            except Exception:  # noqa: BLE001 - the context may already be gone
                pass
            return
        out, trs, outcome, text = self.out.shutdown(time.monotonic(), reason)
        self._release(forget=False)          # the objects stay, for a look afterwards
        try:
            line = f'shutdown: safe state {self.safe_state} ({self._fmt(out)} Pa) {text}'
            (self.log.error if outcome is SafeStateWrite.NOT_WRITTEN else self.log.warning)(line)
            self._after_write(trs)
        except Exception:  # noqa: BLE001 - the context may already be gone
            pass

    @property
    def done(self) -> bool:
        """Whether main_for should end the process: FINALIZED, the transition's reply sent."""
        return self._exit_at is not None and time.monotonic() >= self._exit_at

    # ----------------------------------------------------------------------------- faults
    def _imu_fault(self, t: float):
        if self.imu_source == 'none' or self.imu_timeout <= 0:
            return None
        for s in SEGMENTS:
            f = self.trackers[s].fault(t, self.imu_timeout)
            if f:
                return f
        return None

    def _after_write(self, transitions) -> None:
        """Everything that follows a write: log and publish the transitions it made."""
        for tr in transitions:
            text = f'safety: {tr}'
            if tr.new in (State.SAFE, State.ESTOP) and tr.reason != DEACTIVATED:
                self.log.error(text)
            elif tr.new == State.SHUTDOWN:
                self.log.warning(text)
            else:
                self.log.info(text)
        if transitions:
            self._publish_diagnostics()

    # ----------------------------------------------------------------------------- callbacks
    def _on_command(self, msg: JointState) -> None:
        if not self._active:
            self.commands_ignored += 1
            if not self._warned_inactive:
                self._warned_inactive = True
                self.log.warning(f'pma/pressure_command ignored: the bridge is {self._lc}; the '
                                 'valves are written only while active (ros2 lifecycle set '
                                 '/bridge activate)')
            return
        try:
            p = named_values(msg, 'effort', self.muscles)
        except MessageError as exc:
            self.commands_rejected += 1
            self.last_rejection = str(exc)
            self.errors.error('command', f'pma/pressure_command rejected: {exc}')
            return
        try:
            t = time.monotonic()
            _, trs = self.out.command(p, t, self._imu_fault(t))
            self.watchdog.reset()
            self._publish_applied(t)
            self._after_write(trs)
        except Exception as exc:  # noqa: BLE001 - a node that drives valves must not die
            self._internal_error('command', exc)

    def _on_watchdog(self) -> None:
        if not self._active:
            return
        try:
            t = time.monotonic()
            _, trs = self.out.apply(t, self._imu_fault(t))
            self._after_write(trs)
        except Exception as exc:  # noqa: BLE001
            self._internal_error('watchdog', exc)

    def _on_imu(self, segment: str, msg: Imu) -> None:
        if self.trackers is None:           # unconfigured
            return
        try:
            o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
            ok = self.trackers[segment].on_imu(
                (o.x, o.y, o.z, o.w), (w.x, w.y, w.z), (a.x, a.y, a.z), time.monotonic(),
                has_orientation=msg.orientation_covariance[0] != -1.0,
                has_acceleration=msg.linear_acceleration_covariance[0] != -1.0,
                stamp_ns=msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
            if not ok:
                self.errors.error(f'imu_{segment}', f'imu {segment} message rejected: '
                                  f'{self.trackers[segment].last_rejection}')
            elif self._active:
                self._publish_attitude()    # at once: no loop period added to the latency
        except Exception as exc:  # noqa: BLE001
            self._internal_error('imu', exc)

    def _tick(self) -> None:
        if not self._active:
            self._tick_inactive()
            return
        try:
            t = time.monotonic()
            for sensor in self.serial.values():
                sensor.poll(t)
            _, trs = self.out.apply(t, self._imu_fault(t))
            self._publish_applied(t)
            self._after_write(trs)
            self._publish_attitude()
            self._publish_feedback()
            if t - self._t_diag >= 1.0:
                self._publish_diagnostics()
        except Exception as exc:  # noqa: BLE001
            self._internal_error('loop', exc)

    def _tick_inactive(self) -> None:
        """INACTIVE: read the gyroscopes (for ~/zero_imus and diagnostics); write nothing."""
        try:
            t = time.monotonic()
            for sensor in self.serial.values():
                sensor.poll(t)
            if t - self._t_diag >= 1.0:
                self._publish_diagnostics()
        except Exception as exc:  # noqa: BLE001
            self._internal_error('inactive loop', exc)

    def _internal_error(self, where: str, exc: Exception) -> None:
        """
        Handle a bug or unforeseen device state.

        Count it, and put the valves in the safe state (while ACTIVE: only then are they written).
        """
        self.internal_errors += 1
        try:
            if self._active:
                self.out.write(self.out.sup.trip(time.monotonic(), f'internal error in {where}: '
                                                 f'{type(exc).__name__}: {exc}'))
            self.errors.error(f'internal_{where}', f'{where}: {type(exc).__name__}: {exc}')
            if self._active:
                self._after_write(self.out.sup.pop_transitions())
        except Exception:  # noqa: BLE001 - nothing more can be done here
            pass

    # ----------------------------------------------------------------------------- services
    def _srv_estop(self, request, response):
        if self._lc not in CONFIGURED:
            response.success = False
            response.message = f'the bridge is {self._lc}: no backend open, nothing written'
            return response
        out, trs = self.out.emergency_stop(time.monotonic(), 'emergency stop service')
        self._after_write(trs)
        response.success = not self.out.backend_error
        response.message = ('all valves vented (0 Pa); ~/reset to leave ESTOP'
                            if response.success else
                            f'ESTOP entered but the write failed: {self.out.backend_error}')
        return response

    def _srv_reset(self, request, response):
        if not self._active:
            response.success = False
            response.message = (f'the bridge is {self._lc}: ~/reset works while active '
                                '(ros2 lifecycle set /bridge activate)')
            return response
        response.success, response.message = self.out.sup.reset(time.monotonic())
        self._after_write(self.out.sup.pop_transitions())
        return response

    def _srv_zero(self, request, response):
        t = time.monotonic()
        if self.imu_source == 'none':
            response.success, response.message = False, 'imu_source is none'
            return response
        if self._lc not in CONFIGURED:
            response.success = False
            response.message = f'the bridge is {self._lc}: the gyroscopes are not read'
            return response
        fault = next((f for f in (self.trackers[s].fault(t, max(self.imu_timeout, 0.5))
                                  for s in SEGMENTS) if f), None)
        if fault:
            response.success, response.message = False, f'cannot zero: {fault}'
            return response
        sc, hu = self.trackers['scapula'], self.trackers['humerus']
        self.attitude.zero(sc.r, hu.r)
        zs = [self._fmt(matrix_to_quat(x.zero), 6) for x in (self.attitude.scapula,
                                                             self.attitude.humerus)]
        response.success = True
        response.message = (f'current attitudes are the home pose now (zero quaternions '
                            f'w,x,y,z: scapula {zs[0]}, humerus {zs[1]})')
        self.log.info(f'zero_imus: {response.message}')
        return response

    # ----------------------------------------------------------------------------- publishing
    def _publish_attitude(self) -> None:
        sc, hu = self.trackers['scapula'], self.trackers['humerus']
        if not (sc.new and hu.new):      # one joint state per pair of new sensor samples
            return
        sc.new = hu.new = False
        segs, q, qd = self.attitude.solve((sc.r, sc.w, sc.acc), (hu.r, hu.w, hu.acc))
        stamp = self._measurement_stamp(sc, hu)
        for s, (r, w, acc) in segs.items():
            self.pub_imu[s].publish(self._imu_msg(s, stamp, r, w, acc))
        self.pub_joints.publish(joint_state_msg(JOINT_NAMES, stamp, position=q, velocity=qd))

    def _measurement_stamp(self, sc, hu):
        """
        When the attitude was measured.

        The older of the two IMU messages' stamps (topics mode), so the controller judges the
        true age of the data; the bridge's clock where a sensor gives none (serial, or a driver
        that leaves the stamp 0).
        """
        if sc.stamp_ns > 0 and hu.stamp_ns > 0:
            ns = min(sc.stamp_ns, hu.stamp_ns)
            return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        return self.get_clock().now().to_msg()

    @staticmethod
    def _imu_msg(segment, stamp, r, w, acc) -> Imu:
        msg = Imu()
        msg.header.stamp = stamp
        msg.header.frame_id = segment
        qw, qx, qy, qz = matrix_to_quat(r)
        msg.orientation.w, msg.orientation.x = float(qw), float(qx)
        msg.orientation.y, msg.orientation.z = float(qy), float(qz)
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = \
            (float(x) for x in w)
        if acc is None:
            msg.linear_acceleration_covariance[0] = -1.0   # REP-145: not provided
        else:
            msg.linear_acceleration.x, msg.linear_acceleration.y, msg.linear_acceleration.z = \
                (float(x) for x in acc)
        return msg

    def _publish_applied(self, t: float) -> None:
        """Publish the setpoints the valves were given (Pa): on every change, else every 50 ms."""
        w = self.out.written
        if w is None or (self._applied_last is not None and np.array_equal(w, self._applied_last)
                         and t - self._t_applied < 0.05):
            return
        self._applied_last, self._t_applied = w.copy(), t
        self.pub_applied.publish(joint_state_msg(self.muscles, self.get_clock().now().to_msg(),
                                                 effort=w))

    def _publish_feedback(self) -> None:
        if not self.out.backend.has_feedback:
            return
        try:
            fb = self.out.feedback()
        except BackendError as exc:
            self.feedback_errors += 1
            self.errors.error('feedback', f'valve feedback: {exc}')
            return
        have = np.isfinite(fb)
        self.pub_pressure.publish(joint_state_msg(
            [n for n, h in zip(self.muscles, have) if h], self.get_clock().now().to_msg(),
            effort=fb[have]))

    def _publish_diagnostics(self) -> None:
        self._t_diag = time.monotonic()
        t, lc = self._t_diag, self._lc
        error = '' if self._transition_error is None else str(self._transition_error)
        if self.out is None:                 # unconfigured: nothing open
            backend = self._param('backend')
            statuses = [diagnostic('bridge: valves', backend, DiagnosticStatus.WARN,
                                   f'{lc}: no backend open, the valves are not driven'
                                   + (f' (last transition error: {error})' if error else ''),
                                   {'lifecycle': lc, 'backend': backend,
                                    'safe_state': self.safe_state,
                                    'commands_ignored': self.commands_ignored,
                                    'last_transition_error': error})]
        else:
            statuses = [self._valves_status(t, lc, error)] + self._imu_statuses(t)
        try:
            self.pub_diag.publish(diagnostic_array(self.get_clock().now().to_msg(), statuses))
        except Exception:  # noqa: BLE001 - diagnostics during shutdown are best effort
            pass

    def _valves_status(self, t: float, lc: str, error: str):
        sup = self.out.sup
        level = {State.RUNNING: DiagnosticStatus.OK, State.WAITING: DiagnosticStatus.WARN}.get(
            sup.state, DiagnosticStatus.ERROR)
        message = f'{sup.state.value}: {sup.reason}'
        if lc == 'inactive':                 # not driving: a warning, unless an ESTOP is latched
            level = DiagnosticStatus.ERROR if sup.state == State.ESTOP else DiagnosticStatus.WARN
            message = f'inactive, commands ignored; {message}'
        recent = list(sup.transitions)[-5:]
        values = {
            'lifecycle': lc,
            'state': sup.state.value, 'reason': sup.reason, 'backend': self.out.backend.describe(),
            'safe_state': self.safe_state, 'safe_pa': sup.safe, 'p_max_pa': self.p_max,
            'written_pa': self.out.written if self.out.written is not None else [],
            'transitions': sup.transition_count,
            'commands_accepted': sup.commands, 'commands_clamped': sup.clamped,
            'commands_rejected': self.commands_rejected, 'last_rejection': self.last_rejection,
            'commands_ignored': self.commands_ignored,
            'command_age_s': sup.command_age(t) if sup.commands else -1.0,
            'backend_errors': self.out.backend_errors,
            'last_backend_error': self.out.backend_error,
            'feedback_errors': self.feedback_errors, 'internal_errors': self.internal_errors,
            'last_transition_error': error,
        }
        for k, tr in enumerate(reversed(recent)):
            values[f'transition_{k}'] = f'{tr.time_s - t:+.3f} s {tr}'
        return diagnostic('bridge: valves', self.out.backend.describe(), level, message, values)

    def _imu_statuses(self, t: float):
        statuses = []
        for s, tr in (self.trackers or {}).items():
            fault = None if self.imu_source == 'none' else tr.fault(t, self.imu_timeout)
            vals = {'source': self.imu_source, 'samples': tr.samples, 'rejected': tr.rejected,
                    'last_rejection': tr.last_rejection,
                    'age_s': tr.age(t) if tr.valid else -1.0}
            if s in self.serial:
                vals.update(self.serial[s].stats())
            statuses.append(diagnostic(f'bridge: imu {s}', s,
                                       DiagnosticStatus.ERROR if fault else DiagnosticStatus.OK,
                                       fault or 'ok', vals))
        return statuses

    @staticmethod
    def _fmt(a, digits: int = 0) -> str:
        return '[' + ', '.join(f'{x:.{digits}f}' for x in np.asarray(a, dtype=float)) + ']'

    # ----------------------------------------------------------------------------- shutdown
    def destroy_node(self):
        self.on_shutdown()
        return super().destroy_node()


def main(args=None) -> int:
    # Loopback only unless the operator opens it up (two machines: README, DDS settings).
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    # A closed terminal (SIGHUP) ends the node like SIGTERM: main_for's handler only sets a flag,
    # so no write is interrupted half-way, and on_shutdown writes the safe state. The lifecycle
    # shutdown (`ros2 lifecycle set /bridge shutdown`) ends it too (BridgeNode.done).
    signal.signal(signal.SIGHUP, lambda signum, frame: os.kill(os.getpid(), signal.SIGTERM))
    try:
        return main_for(BridgeNode, args)
    except (CalibrationError, ParameterError, BackendError, ValueError, KeyError,
            FileNotFoundError) as exc:
        print(f'bridge: cannot start: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
