"""
The `controller` node: a thin ROS shell around ControllerCore (docs/interfaces.md).

Subscribes `joint_states` and `reference_trajectory`; publishes `joint_torque_command`,
`pma/tension_command`, `pma/pressure_command` (JointState, names declared) and `/diagnostics`.

- trigger `timer`: steps at `rate_hz` on the node clock (use_sim_time works) with the latest joint
  state; before a reference it holds the pretension pressures; when the joint states are stale
  (older than `joint_state_timeout_s`) it holds the last safe command. A steady-clock watchdog
  does the same if the node clock stops (a simulator that died with /clock).
- trigger `joint_states` (lockstep): answers each joint state with exactly one command stamped
  with that state's stamp (a state it rejects gets the held command); nothing before a reference.

A reference is read off the control thread: its subscription hands the serialized bytes to a
parser thread (trajectory_cdr: a 20 000-point reference in milliseconds, without a Python object
per point), and the control thread takes the parsed Trajectory at its next step (timer or joint
state) or diagnostics tick, so a long reference never holds up the commands (the hardware
bridge's command watchdog is 0.1 s). A reference that arrives while an older one still waits to
be parsed replaces it (counted: `rejected.reference_superseded`).

Bad input (NaN/inf, unknown/missing names, wrong sizes, stale or future stamps, a reference with
wrong joint names) never kills the node: it is counted in diagnostics, logged (throttled), and
the command holds its last safe value or the pretension.
"""

from collections import deque
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from pma_description import JOINT_NAMES, ParameterError, ShoulderModel
from pma_ros.ros_common import (
    check_param,
    declare_parameters,
    diagnostic,
    diagnostic_array,
    integers_as_floats,
    joint_state_msg,
    main_for,
    make_param_validator,
    MessageError,
    named_values,
    parameter_values,
    ThrottledLogger,
)
from pma_ros.topics import (
    DIAGNOSTICS,
    JOINT_STATES,
    JOINT_TORQUE_COMMAND,
    PRESSURE,
    PRESSURE_COMMAND,
    publisher_qos,
    REFERENCE_TRAJECTORY,
    subscription_qos,
    TENSION_COMMAND,
)
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from .config_file import config_from_params, ControllerConfig, SCHEMA
from .controller_core import ControllerCore
from .reference import trajectory_from_columns, trajectory_from_points, TrajectoryError
from .trajectory_cdr import CdrLayoutError, parse_joint_trajectory


def _guarded(callback):
    """
    Wrap a callback in the last line of defence.

    An unexpected error in the callback is counted and logged, and the node keeps running (the
    next step holds or recovers).
    """
    def run(self, *args):
        try:
            callback(self, *args)
        except Exception as exc:  # noqa: BLE001 - a control loop must not die
            self.core.count_rejection('internal_error')
            self.log.error('internal', f'{callback.__name__}: {type(exc).__name__}: {exc}')
    run.__name__ = callback.__name__
    return run


class ControllerNode(Node):
    def __init__(self, **kwargs):
        super().__init__('controller', **kwargs)
        self.ignored_parameters = declare_parameters(self, SCHEMA)
        p = parameter_values(self, SCHEMA)
        self.model = ShoulderModel.load(p['params_file'] or None)
        # the muscles (their number and order) come with the shoulder model
        per_muscle = {q.name for q in SCHEMA.parameters if q.per_element == 'muscle'}
        self._specs = {s.name: s.with_elements(self.model.muscle_names)
                       if s.name in per_muscle else s for s in SCHEMA.specs()}
        self._validate = make_param_validator(self._specs.values())
        self.add_pre_set_parameters_callback(integers_as_floats(self))
        self.core = ControllerCore(self.model, self._config(p))
        self.trigger = p['trigger']
        self.timeout_ns = int(p['joint_state_timeout_s'] * 1e9)
        self.log = ThrottledLogger(self.get_logger(), 1.0)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set)
        self.muscle_names = list(self.model.muscle_names)

        best_effort = bool(p['best_effort_qos'])
        self.pub_torque = self.create_publisher(
            JointState, JOINT_TORQUE_COMMAND, publisher_qos(JOINT_TORQUE_COMMAND, best_effort))
        self.pub_tension = self.create_publisher(
            JointState, TENSION_COMMAND, publisher_qos(TENSION_COMMAND, best_effort))
        self.pub_pressure = self.create_publisher(
            JointState, PRESSURE_COMMAND, publisher_qos(PRESSURE_COMMAND, best_effort))
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                              publisher_qos(DIAGNOSTICS))
        self.create_subscription(JointState, JOINT_STATES, self._on_joint_state,
                                 subscription_qos(JOINT_STATES, best_effort))
        self._pressure = None        # (measured pressures, steady time of receipt)
        self._pressure_timeout = p['pressure_feedback.timeout_s']
        # pma/pressure is heard only while fed back: at 500 Hz its callbacks take CPU from the
        # loop (a subscription once the gain is set above 0, live too)
        self._pressure_qos = subscription_qos(PRESSURE, best_effort)
        self._pressure_sub = None
        self._hear_pressure(p['pressure_feedback.gain'])
        self._parser = ReferenceParser(parse_reference)
        self._reference_parse_s = None
        self.create_subscription(JointTrajectory, REFERENCE_TRAJECTORY,
                                 self._on_reference_bytes, subscription_qos(REFERENCE_TRAJECTORY),
                                 raw=True)

        self.state = None            # (q, qd, stamp_ns) of the latest valid joint state
        self._state_wall = None      # steady time of its receipt
        self._last_pub_wall = time.monotonic()
        self._last = None            # the last published command
        self._step_us = deque(maxlen=2000)
        self._state_age_ms = deque(maxlen=2000)      # t of each step - its state's stamp
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.trigger == 'timer':
            self.create_timer(1.0 / p['rate_hz'], self._on_timer)
            watch = min(max(p['joint_state_timeout_s'] / 2.0, 0.005), 0.5)
            self.create_timer(watch, self._on_watchdog, clock=steady)
        self.create_timer(p['diagnostics_period_s'], self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"controller: law {p['law']}, trigger {self.trigger}, shoulder "
            f"{self.model.params.source}, pretension {self.core.pretension:g} N")

    # ------------------------------------------------------------------------- parameters
    def _config(self, p) -> ControllerConfig:
        for spec in self._specs.values():
            check_param(spec, p[spec.name])
        return config_from_params(p)

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate a change, all of it or none (applied by _after_set)."""
        result = self._validate(params)
        if not result.successful:
            return result
        values = parameter_values(self, SCHEMA)
        values.update({param.name: param.value for param in params})
        try:
            self._config(values)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return result

    def _after_set(self, params) -> None:
        """Apply a change the validator accepted."""
        values = parameter_values(self, SCHEMA)
        self.core.configure(self._config(values))
        self.timeout_ns = int(values['joint_state_timeout_s'] * 1e9)
        self._pressure_timeout = values['pressure_feedback.timeout_s']
        self._hear_pressure(values['pressure_feedback.gain'])

    def _hear_pressure(self, gain: float) -> None:
        if gain > 0.0 and self._pressure_sub is None:
            self._pressure_sub = self.create_subscription(
                JointState, PRESSURE, self._on_pressure, self._pressure_qos)

    # -------------------------------------------------------------------------- callbacks
    def _reject(self, reason: str, text: str) -> None:
        self.core.count_rejection(reason)
        self.log.error(reason, f'rejected: {text}')

    @_guarded
    def _on_joint_state(self, msg: JointState) -> None:
        if self._parser.results:
            self._take_parsed_references()
        stamp_ns = _stamp_ns(msg.header.stamp)
        state = self._parse_state(msg, stamp_ns)
        if state is not None:
            self.state = state
            self._state_wall = time.monotonic()
        if self.trigger != 'joint_states' or not self.core.has_reference:
            return
        if state is None:
            cmd = self.core.hold(stamp_ns * 1e-9, 'rejected_joint_state')
        else:
            cmd = self._timed_step(stamp_ns * 1e-9, *state)
        self._publish(cmd, msg.header.stamp)

    def _parse_state(self, msg: JointState, stamp_ns: int):
        """(q, qd, stamp_ns), or None after counting and logging why not."""
        try:
            q = named_values(msg, 'position', JOINT_NAMES)
            qd = named_values(msg, 'velocity', JOINT_NAMES)
        except MessageError as exc:
            self._reject('joint_state_' + exc.fault.value, f'joint_states: {exc}')
            return None
        now_ns = self.get_clock().now().nanoseconds
        age = (now_ns - stamp_ns) * 1e-9
        if stamp_ns < now_ns - self.timeout_ns:
            self._reject('joint_state_stale', f'joint_states stamped {age:.3f} s in the past '
                         f'(joint_state_timeout_s {self.timeout_ns * 1e-9:g})')
            return None
        if stamp_ns > now_ns + self.timeout_ns:
            self._reject('joint_state_future', f'joint_states stamped {-age:.3f} s in the future')
            return None
        reason = self.core.check_state(q, qd)
        if reason is not None:
            self._reject('joint_state_' + reason, f"joint_states: {reason.replace('_', ' ')}")
            return None
        return q, qd, stamp_ns

    @_guarded
    def _on_reference_bytes(self, data: bytes) -> None:
        """Hand a serialized reference to the parser thread (the newest one waiting wins)."""
        if self._parser.submit(data):
            self._reject('reference_superseded', 'reference_trajectory: a newer reference '
                         'arrived before this one was parsed; it is dropped')

    @_guarded
    def _on_reference(self, msg: JointTrajectory) -> None:
        """Parse and take a reference message in the calling thread (tests, tools)."""
        self._take_reference(reference_from_message(msg))

    def _take_parsed_references(self) -> None:
        """Take what the parser thread finished (called in the executor's thread)."""
        while self._parser.results:
            self._take_reference(self._parser.results.popleft())

    def _take_reference(self, parsed) -> None:
        if parsed[0] == 'rejected':
            _, reason, text = parsed
            self._reject(reason, f'reference_trajectory: {text}; keeping the previous '
                         'reference')
            return
        _, traj, stamp_ns, n_points, parse_s = parsed
        self.core.set_reference(traj, None if stamp_ns == 0 else stamp_ns * 1e-9)
        self._reference_parse_s = parse_s
        self.get_logger().info(f'reference: {n_points} points, {traj.duration:.3f} s, '
                               + ('starts at the next step' if stamp_ns == 0 else
                                  f'starts at t = {stamp_ns * 1e-9:.3f} s')
                               + f' (parsed in {parse_s * 1e3:.1f} ms)')

    @_guarded
    def _on_timer(self) -> None:
        if self._parser.results:
            self._take_parsed_references()
        now = self.get_clock().now()
        t = now.nanoseconds * 1e-9
        if self.state is None:
            cmd = self.core.pretension_command(t)
        elif now.nanoseconds - self.state[2] > self.timeout_ns:
            cmd = self.core.hold(t, 'joint_state_timeout')
            self.log.error('timeout', 'joint states stale: holding the last safe command')
        else:
            cmd = self._timed_step(t, *self.state)
        self._publish(cmd, now.to_msg())

    @_guarded
    def _on_watchdog(self) -> None:
        """Hold when neither joint states nor the node clock move (steady time)."""
        wall = time.monotonic()
        timeout = self.timeout_ns * 1e-9
        if wall - self._last_pub_wall < timeout:
            return
        if self._state_wall is not None and wall - self._state_wall < timeout:
            return
        now = self.get_clock().now()
        cmd = self.core.hold(now.nanoseconds * 1e-9, 'joint_state_timeout')
        self.log.error('watchdog', 'no joint states and no control steps: holding')
        self._publish(cmd, now.to_msg())

    @_guarded
    def _on_pressure(self, msg: JointState) -> None:
        try:
            # a valve without feedback is missing from the message: NaN, no feedback for it
            self._pressure = (named_values(msg, 'effort', self.muscle_names, allow_subset=True),
                              time.monotonic())
        except MessageError as exc:
            self._reject('pressure_' + exc.fault.value, f'pma/pressure: {exc}')

    def _fresh_pressure(self):
        """Return the latest measured pressures if received within the timeout, else None."""
        if self._pressure is None or \
                time.monotonic() - self._pressure[1] > self._pressure_timeout:
            return None
        return self._pressure[0]

    def _timed_step(self, t, q, qd, stamp_ns):
        t0 = time.perf_counter()
        stamp = stamp_ns * 1e-9
        cmd = self.core.step(t, q, qd, self._fresh_pressure(), stamp)
        self._step_us.append((time.perf_counter() - t0) * 1e6)
        self._state_age_ms.append((t - stamp) * 1e3)
        return cmd

    def _publish(self, cmd, stamp) -> None:
        self.pub_torque.publish(joint_state_msg(JOINT_NAMES, stamp, effort=cmd.torque))
        self.pub_tension.publish(joint_state_msg(self.muscle_names, stamp, effort=cmd.tensions))
        self.pub_pressure.publish(joint_state_msg(self.muscle_names, stamp,
                                                  effort=cmd.pressures))
        self._last = cmd
        self._last_pub_wall = time.monotonic()

    # ------------------------------------------------------------------------ diagnostics
    def diagnostics_values(self) -> dict:
        core, cmd = self.core, self._last
        values = {'law': core.config.law, 'trigger': self.trigger,
                  'reference': 'none' if core.reference is None else
                  f'{core.reference.duration:.3f} s',
                  'status': 'none' if cmd is None else cmd.status,
                  'steps': core.stats['steps'], 'holds': core.stats['holds'],
                  'saturated_steps_hinge1': core.stats['saturated_hinge1'],
                  'saturated_steps_hinge2': core.stats['saturated_hinge2'],
                  'allocation_not_converged': core.stats['allocation_not_converged'],
                  'clock_jumps_back': core.stats['clock_jumps_back'],
                  'approaches': core.stats['approaches'],
                  'recoveries': core.stats['recoveries'],
                  'start_waits': core.stats['start_waits'],
                  'rejected_total': sum(core.rejections.values())}
        for reason, count in sorted(core.rejections.items()):
            values[f'rejected.{reason}'] = count
        for reason, count in sorted(core.holds.items()):
            values[f'held.{reason}'] = count
        if cmd is not None:
            values.update({
                'kp_in_use': cmd.kp, 'kd_in_use': cmd.kd,
                'allocation_residual_nm': float(np.linalg.norm(cmd.residual)),
                'saturated_hinges': [int(x) for x in cmd.saturated],
                'muscles_at_max': [n for n, a in zip(self.muscle_names, cmd.at_max) if a],
                'pressure_min_pa': float(np.min(cmd.pressures)),
                'pressure_max_pa': float(np.max(cmd.pressures))})
        if core.observer.active:      # joint order: the joint_names parameter's
            values['disturbance_estimate_nm'] = [float(x) for x in core.observer.estimate_nm]
        if cmd is not None and core.approach_time_left(cmd.t) > 0:
            values['approach_s_left'] = core.approach_time_left(cmd.t)
        if self._reference_parse_s is not None:
            values['reference_parse_ms'] = self._reference_parse_s * 1e3
        if self._step_us:
            steps = np.array(self._step_us)
            values['step_us_p50'] = float(np.median(steps))
            values['step_us_max'] = float(np.max(steps))
            ages = np.array(self._state_age_ms)
            values['state_age_ms_p50'] = float(np.median(ages))
            values['state_age_ms_p99'] = float(np.percentile(ages, 99))
            values['state_age_ms_max'] = float(np.max(ages))
        return values

    @_guarded
    def _publish_diagnostics(self) -> None:
        self._take_parsed_references()
        values = self.diagnostics_values()
        cmd = self._last
        if cmd is not None and cmd.status == 'hold':
            level, text = DiagnosticStatus.ERROR, f'holding: {cmd.reason}'
        elif cmd is not None and any(cmd.saturated):
            level, text = DiagnosticStatus.WARN, "torque beyond the muscles' reach (saturated)"
        else:
            level, text = DiagnosticStatus.OK, 'ok' if cmd is not None else 'waiting'
        self.pub_diag.publish(diagnostic_array(self.get_clock().now().to_msg(), [
            diagnostic('pma_control/controller', self.get_fully_qualified_name(), level,
                       text, values)]))

    def destroy_node(self):
        self._parser.close()
        return super().destroy_node()


class ReferenceParser:
    """
    A thread that parses serialized references.

    `submit` puts the bytes in a one-place slot (a newer reference replaces one still waiting),
    `results` (a deque) receives what `parse` returned, in order, for the control thread to
    take.
    """

    def __init__(self, parse):
        self._parse = parse
        self._cond = threading.Condition()
        self._data = None
        self._closed = False
        self.results = deque()
        self._thread = threading.Thread(target=self._run, name='reference_parser', daemon=True)
        self._thread.start()

    def submit(self, data) -> bool:
        """Queue data; True if it replaced a reference that was still waiting."""
        with self._cond:
            replaced = self._data is not None
            self._data = data
            self._cond.notify()
        return replaced

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._data is None and not self._closed:
                    self._cond.wait()
                if self._closed:
                    return
                data, self._data = self._data, None
            self.results.append(self._parse(data))

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(timeout=2.0)


def parse_reference(data) -> tuple:
    """
    Parse serialized JointTrajectory bytes into a result tuple.

    The result: ("ok", Trajectory, stamp_ns, n_points, parse_s) or ("rejected", reason, text).
    Never raises: it runs in the parser thread. XCDR1 bytes (every usual rmw) are read by
    trajectory_cdr; others go through rclpy's deserialization.
    """
    t0 = time.perf_counter()
    try:
        try:
            raw = parse_joint_trajectory(data)
        except CdrLayoutError:
            try:
                msg = deserialize_message(data, JointTrajectory)
            except Exception as exc:  # noqa: BLE001 - whatever the rmw raises
                return ('rejected', 'reference_malformed',
                        f'cannot deserialize: {type(exc).__name__}: {exc}')
            return reference_from_message(msg, t0)
        stamp_ns = raw.stamp_sec * 1_000_000_000 + raw.stamp_nanosec
        if raw.columns is not None:
            traj = trajectory_from_columns(raw.joint_names, *raw.columns, JOINT_NAMES)
        else:
            traj = trajectory_from_points(raw.joint_names, raw.points, JOINT_NAMES)
        return _checked_reference(traj, stamp_ns, raw.n_points, t0)
    except TrajectoryError as exc:
        return ('rejected', 'reference_' + exc.fault.value, str(exc))
    except Exception as exc:  # noqa: BLE001 - the parser thread must not die
        return ('rejected', 'internal_error', f'parsing: {type(exc).__name__}: {exc}')


def reference_from_message(msg: JointTrajectory, t0: float = None) -> tuple:
    """parse_reference for a deserialized message."""
    t0 = time.perf_counter() if t0 is None else t0
    try:
        points = [(pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9, pt.positions,
                   pt.velocities, pt.accelerations) for pt in msg.points]
        traj = trajectory_from_points(msg.joint_names, points, JOINT_NAMES)
    except TrajectoryError as exc:
        return ('rejected', 'reference_' + exc.fault.value, str(exc))
    return _checked_reference(traj, _stamp_ns(msg.header.stamp), len(points), t0)


def _checked_reference(traj, stamp_ns: int, n_points: int, t0: float) -> tuple:
    if stamp_ns < 0:
        return ('rejected', 'reference_negative_stamp', 'negative start stamp')
    return ('ok', traj, stamp_ns, n_points, time.perf_counter() - t0)


def _stamp_ns(stamp) -> int:
    """Convert a header stamp to ns; unlike rclpy's Time.from_msg, a negative one is no error."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def main(args=None):
    try:
        return main_for(ControllerNode, args)
    except (ParameterError, ParameterException, ValueError, KeyError, OSError) as exc:
        # a bad parameter or shoulder file: one clear line, not a traceback
        print(f'controller: cannot start: {exc}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    raise SystemExit(main())
