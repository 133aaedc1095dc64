"""
mujoco_sim: the MuJoCo plant as a ROS 2 node, interchangeable with the hardware bridge.

Thin shell: parameters, message conversion and timing; the plant, valves, IMUs and the lockstep
protocol are the plain modules of this package. Topics and the lockstep protocol follow
docs/interfaces.md. Timers run on the steady clock, so the node never waits for the /clock it
publishes itself, even when a launch file sets use_sim_time for every node.

What the rig's sensors report goes on the rig's topics: pma/pressure is the pressure sensors'
reading (Plant.pressure: their lag, offset and noise), joint_states and imu/* the latest IMU
sample reported (its latency, mounting error, bias and noise; the Imu messages stamped with the
sample's measurement time, joint_states with the state's time, as the lockstep protocol wants).
The truth goes on sim/ground_truth/*: joint_states, end_point and pma/pressure (the muscles'
pressure, Pa, one effort per muscle name). With plant_file empty the plant is
config/plant_rig.yaml (valve lag and delay, joint friction, ball-joint stops).
"""

from array import array
import sys
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Point, PointStamped
import numpy as np
from pma_description import JOINT_NAMES, load_params, ParameterError
from pma_description.param_schema import load_schema
from pma_ros.ros_common import (
    declare_parameters,
    diagnostic,
    diagnostic_array,
    main_for,
    make_param_validator,
    MessageError,
    MessageFault,
    named_values,
    ThrottledLogger,
)
from pma_ros.topics import (
    CLOCK,
    DIAGNOSTICS,
    GROUND_TRUTH_END_POINT,
    GROUND_TRUTH_JOINT_STATES,
    GROUND_TRUTH_PRESSURE,
    IMU,
    JOINT_STATES,
    MARKERS,
    PRESSURE,
    PRESSURE_COMMAND,
    publisher_qos,
    subscription_qos,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .imu import SEGMENTS
from .lockstep import FINISHED, Lockstep, RealTimePacer, RUNNING, WAITING
from .plant import Plant
from .plant_file import load_plant, PlantFileError, rig_plant_path

NODE_NAME = 'mujoco_sim'
EXIT_LINGER_S = 0.5        # keep the last messages flowing before the process exits
POLL_PERIOD_S = 0.02       # lockstep: graph checks and resends
LOCKSTEP_SETTLE_S = 0.5    # lockstep: the graph stays ready this long before t = 0, so that a
#                            recorder's other topics match too, even on a loaded machine

SCHEMA = load_schema('pma_sim', NODE_NAME)

# MessageError fault -> diagnostics counter
_REJECT_KINDS = {MessageFault.NON_FINITE: 'rejected_non_finite',
                 MessageFault.WRONG_SIZE: 'rejected_wrong_length',
                 MessageFault.MISSING_NAME: 'rejected_wrong_length',
                 MessageFault.UNKNOWN_NAME: 'rejected_unknown_name',
                 MessageFault.DUPLICATE_NAMES: 'rejected_duplicate_name'}


def _stamp(t_ns: int) -> Time:
    return Time(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class MujocoSim(Node):
    def __init__(self):
        super().__init__(NODE_NAME)
        declare_parameters(self, SCHEMA)
        self.add_on_set_parameters_callback(make_param_validator(SCHEMA.specs()))
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        self.exit_code = 0
        self.done = False
        self._log = ThrottledLogger(self.get_logger(), 1.0)

        params = load_params(get('params_file') or None)
        plant_file = get('plant_file') or rig_plant_path()
        config = load_plant(plant_file)
        rate = float(get('physics_rate_hz'))
        self.plant = Plant(params, config, rate, self._initial_pressure(params, get))
        dt = self.plant.dt
        self.period_steps = int(round(get('control_period_s') / dt))
        if self.period_steps < 1 or abs(self.period_steps * dt - get('control_period_s')) > 1e-9:
            raise ValueError(f"control_period_s {get('control_period_s')} is not a whole number "
                             f'of physics steps of {dt} s')
        self.muscles = self.plant.muscle_names
        self.max_time_ns = int(round(get('max_sim_time_s') * 1e9))
        self.lockstep_mode = get('clock_mode') == 'lockstep'
        self._marker_period_ns = int(round(1e9 / get('marker_rate_hz')))
        self._next_marker_ns = 0
        self._last_imu_ns = None
        self._last_state_ns = None
        self._js_cache = None                      # (IMU sample, q, qd) of the last conversion
        self._msg_js = JointState(name=list(JOINT_NAMES))
        self._msg_gt = JointState(name=list(JOINT_NAMES))
        self._msg_pressure = JointState(name=list(self.plant.muscle_names))
        self._msg_gt_pressure = JointState(name=list(self.plant.muscle_names))
        self._msg_end = PointStamped()
        self._msg_end.header.frame_id = 'trunk'
        self._finish_wall = None
        self.counts = {'commands': 0, 'applied': 0, 'rejected': 0, 'rejected_non_finite': 0,
                       'rejected_wrong_length': 0, 'rejected_unknown_name': 0,
                       'rejected_duplicate_name': 0, 'clamped_high_values': 0,
                       'clamped_low_values': 0, 'clamped_commands': 0}
        self._reported = dict(self.counts)
        self._wall_start = time.monotonic()
        self._busy_sum = 0.0                        # lockstep: wall s stepping and publishing
        self._busy_max = 0.0
        self._busy_cpu = 0.0                        # ... and CPU s (the rest is waiting)

        best_effort = get('best_effort_qos')

        def publisher(msg_type, topic):
            return self.create_publisher(msg_type, topic, publisher_qos(topic, best_effort))

        self.pub_clock = publisher(ClockMsg, CLOCK)
        self.pub_imu = {s: publisher(Imu, IMU[s]) for s in SEGMENTS}
        self.pub_joints = publisher(JointState, JOINT_STATES)
        self.pub_pressure = publisher(JointState, PRESSURE)
        self.pub_gt_joints = publisher(JointState, GROUND_TRUTH_JOINT_STATES)
        self.pub_gt_end = publisher(PointStamped, GROUND_TRUTH_END_POINT)
        self.pub_gt_pressure = publisher(JointState, GROUND_TRUTH_PRESSURE)
        self.pub_markers = publisher(MarkerArray, MARKERS)
        self.pub_diag = publisher(DiagnosticArray, DIAGNOSTICS)
        self.create_subscription(JointState, PRESSURE_COMMAND, self._on_command,
                                 subscription_qos(PRESSURE_COMMAND, best_effort))

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / get('diagnostics_rate_hz'), self._publish_diagnostics,
                          clock=steady)
        if self.lockstep_mode:
            self.lockstep = Lockstep(self.period_steps * self.plant.dt_ns,
                                     get('lockstep_resend_s'), self.max_time_ns,
                                     get('lockstep_wait_subscribers'), LOCKSTEP_SETTLE_S,
                                     get('lockstep_wait_command_subscribers'))
            self.create_timer(POLL_PERIOD_S, self._lockstep_poll, clock=steady)
        else:
            self.lockstep = None
            self.pacer = RealTimePacer(self.plant.dt_ns, get('max_catch_up_s'))
            self.create_timer(1.0 / config.imu_rate_hz, self._realtime_tick, clock=steady)
        self.get_logger().info(
            f"mujoco_sim: {get('clock_mode')}, physics {rate:g} Hz, control period "
            f'{self.period_steps * dt:g} s, IMU {config.imu_rate_hz:g} Hz, plant {plant_file}')

    @staticmethod
    def _initial_pressure(params, get):
        p0 = get('initial_pressure_pa')
        if p0 >= 0:
            return p0
        from pma_description import ShoulderModel
        model = ShoulderModel(params)
        q0 = np.zeros(len(JOINT_NAMES))
        return model.muscle_pressure(np.full(model.n_muscles, params.pretension_n), q0)

    # --------------------------------------------------------------------------- commands
    def _on_command(self, msg: JointState) -> None:
        self.counts['commands'] += 1
        if self.lockstep_mode and not self.lockstep.on_command(_ns(msg.header.stamp)):
            self._log.error('stale', f'lockstep: ignored a command stamped {_ns(msg.header.stamp)}'
                            f' ns (waiting for {self.lockstep.state_time_ns} ns, '
                            f'state {self.lockstep.state})')
            return
        command = self._validate(msg)
        if not self.lockstep_mode:
            self._catch_up()                        # the command takes effect from now
        if command is not None:
            high, low = self.plant.set_command(command)
            self.counts['applied'] += 1
            if high or low:
                self.counts['clamped_high_values'] += high
                self.counts['clamped_low_values'] += low
                self.counts['clamped_commands'] += 1
                self._log.error('clamp', f'pressure command out of [0, P_max]: {high} above, '
                                f'{low} below; clamped')
        if self.lockstep_mode:
            start, cpu = time.perf_counter(), time.thread_time()
            self.plant.step(None, self.period_steps)
            self._publish_state()
            self._after_lockstep_publish()
            busy = time.perf_counter() - start
            self._busy_sum += busy
            self._busy_cpu += time.thread_time() - cpu
            self._busy_max = max(self._busy_max, busy)

    def _validate(self, msg: JointState):
        """Return the command: pressures in muscle order, or None (counted, logged; last holds)."""
        try:
            return named_values(msg, 'effort', self.muscles)
        except (MessageError, ValueError, TypeError) as exc:
            text = str(exc)
            self.counts['rejected'] += 1
            kind = _REJECT_KINDS[exc.fault] if isinstance(exc, MessageError) else None
            if kind:
                self.counts[kind] += 1
            self._log.error(kind or 'rejected', f'rejected pma/pressure_command: {text}; '
                            'holding the last valid command')
            return None

    # --------------------------------------------------------------------------- clocks
    def _catch_up(self) -> None:
        """Realtime: run the physics steps due by the wall clock."""
        n = self.pacer.steps_due(time.monotonic_ns(), self.plant.step_count)
        if self.max_time_ns > 0:
            n = min(n, max(0, (self.max_time_ns - self.plant.time_ns) // self.plant.dt_ns))
        if n > 0:
            self.plant.step(None, n)
            if self.counts['applied'] == 0:
                # Until a controller commands the valves the arm rests at home, as on the rig's
                # stops: a shoulder left to its pretension pressures falls (its home pose is
                # unstable), and a controller that starts late would find it far off.
                self.plant.set_state(np.zeros(len(JOINT_NAMES)))

    def _realtime_tick(self) -> None:
        if self._finishing():
            return
        self._catch_up()
        if self.plant.time_ns != self._last_state_ns:
            self._publish_state()                   # only states the wall clock has reached
        if self.max_time_ns > 0 and self.plant.time_ns >= self.max_time_ns:
            self._finish(f'reached max_sim_time_s at {self.plant.time:.3f} s')

    def _lockstep_poll(self) -> None:
        if self._finishing():
            return
        ls = self.lockstep
        if ls.state == WAITING:
            if ls.ready(self.count_publishers(PRESSURE_COMMAND),
                        self.count_subscribers(JOINT_STATES), time.monotonic(),
                        self.count_subscribers(PRESSURE_COMMAND)):
                self.get_logger().info('lockstep: graph ready, publishing t = 0')
                self._publish_state()
                self._after_lockstep_publish()
        elif ls.state == RUNNING and ls.resend_due(time.monotonic()):
            self.get_logger().warning(f'lockstep: no command for {ls.resend_s} s; publishing '
                                      f'the state at t = {ls.state_time_ns * 1e-9:.6f} s again')
            self.pub_clock.publish(ClockMsg(clock=_stamp(ls.state_time_ns)))
            self.pub_joints.publish(self._joint_states_msg())

    def _after_lockstep_publish(self) -> None:
        self.lockstep.published(self.plant.time_ns, time.monotonic())
        if self.lockstep.state == FINISHED:
            self._finish(f'reached max_sim_time_s at {self.plant.time:.3f} s')

    def _finish(self, why: str) -> None:
        if self._finish_wall is None:
            self.get_logger().info(f'mujoco_sim: {why}; exiting')
            self._finish_wall = time.monotonic()

    def _finishing(self) -> bool:
        if self._finish_wall is None:
            return False
        if time.monotonic() - self._finish_wall >= EXIT_LINGER_S:
            self.done = True
        return True

    # --------------------------------------------------------------------------- publishing
    def _joint_states_msg(self) -> JointState:
        sample = self.plant.imu_sample
        if self._js_cache is None or self._js_cache[0] is not sample:
            self._js_cache = (sample, *self.plant.joint_states())   # sample and hold
        _, q, qd = self._js_cache
        return self._fill(self._msg_js, _stamp(self.plant.time_ns), q, qd)

    @staticmethod
    def _fill(msg: JointState, stamp, position=None, velocity=None, effort=None):
        """
        Refill a reused JointState (its names set once).

        array.array skips the per-element type checks of a list (publish serializes at once, so
        reuse is safe).
        """
        msg.header.stamp = stamp
        if position is not None:
            msg.position = array('d', np.asarray(position, dtype=float).tobytes())
        if velocity is not None:
            msg.velocity = array('d', np.asarray(velocity, dtype=float).tobytes())
        if effort is not None:
            msg.effort = array('d', np.asarray(effort, dtype=float).tobytes())
        return msg

    def _publish_state(self) -> None:
        """
        Publish /clock and joint_states first, then the other topics.

        A lockstep controller starts on its answer while the other topics go out. A topic
        nobody subscribes to is not even built.
        """
        plant = self.plant
        t_ns = plant.time_ns
        self._last_state_ns = t_ns
        stamp = _stamp(t_ns)
        listened = lambda pub: pub.get_subscription_count() > 0  # noqa: E731
        if listened(self.pub_clock):
            self.pub_clock.publish(ClockMsg(clock=stamp))
        # the pressures before the joint states: a lockstep controller steps on the joint
        # states, with the pressures of the same state for its pressure feedback
        if listened(self.pub_pressure):
            self.pub_pressure.publish(self._fill(self._msg_pressure, stamp,
                                                 effort=plant.pressure))
        if listened(self.pub_joints):
            self.pub_joints.publish(self._joint_states_msg())
        sample = plant.imu_sample
        if sample.time_ns != self._last_imu_ns:
            self._last_imu_ns = sample.time_ns
            for i, seg in enumerate(SEGMENTS):
                if listened(self.pub_imu[seg]):
                    self.pub_imu[seg].publish(self._imu_msg(sample, i, seg))
        if listened(self.pub_gt_pressure):           # the muscles' true pressure (Pa)
            self.pub_gt_pressure.publish(self._fill(self._msg_gt_pressure, stamp,
                                                    effort=plant.true_pressure))
        if listened(self.pub_gt_joints):
            q, qd = plant.ground_truth()
            self.pub_gt_joints.publish(self._fill(self._msg_gt, stamp, q, qd))
        if listened(self.pub_gt_end):
            end = plant.end_point()
            pt = self._msg_end
            pt.header.stamp = stamp
            pt.point.x, pt.point.y, pt.point.z = float(end[0]), float(end[1]), float(end[2])
            self.pub_gt_end.publish(pt)
        if t_ns >= self._next_marker_ns:
            self._next_marker_ns = t_ns + self._marker_period_ns
            if self.get_parameter('publish_markers').value and listened(self.pub_markers):
                self.pub_markers.publish(self._markers(stamp))

    def _imu_msg(self, sample, i: int, segment: str) -> Imu:
        cfg = self.plant.config
        msg = Imu()
        msg.header.stamp = _stamp(sample.time_ns)
        msg.header.frame_id = segment
        w, x, y, z = (float(v) for v in sample.quat[i])
        msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = w, x, y, z
        r = sample.rate[i]
        msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = (
            float(r[0]), float(r[1]), float(r[2]))
        va, vr = cfg.imu_angle_noise_rad ** 2, cfg.imu_rate_noise_rad_s ** 2
        msg.orientation_covariance = [va, 0.0, 0.0, 0.0, va, 0.0, 0.0, 0.0, va]
        msg.angular_velocity_covariance = [vr, 0.0, 0.0, 0.0, vr, 0.0, 0.0, 0.0, vr]
        msg.linear_acceleration_covariance = [-1.0] + [0.0] * 8   # not measured
        return msg

    def _markers(self, stamp) -> MarkerArray:
        plant = self.plant
        paths = plant.muscle_paths()
        frac = np.clip(plant.true_pressure / plant.p_max, 0.0, 1.0)
        arr = MarkerArray()
        for i, name in enumerate(self.muscles):
            m = Marker()
            m.header.stamp = stamp
            m.header.frame_id = 'trunk'
            m.ns = 'pma_muscles'
            m.id = i
            m.type = Marker.LINE_STRIP
            m.action = Marker.ADD
            m.pose.orientation.w = 1.0
            m.scale.x = 0.006
            m.color = ColorRGBA(r=float(frac[i]), g=0.2, b=float(1.0 - frac[i]), a=1.0)
            m.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in paths[i]]
            m.text = name
            arr.markers.append(m)
        bones = Marker()
        bones.header.stamp = stamp
        bones.header.frame_id = 'trunk'
        bones.ns = 'pma_links'
        bones.id = 0
        bones.type = Marker.LINE_STRIP
        bones.action = Marker.ADD
        bones.pose.orientation.w = 1.0
        bones.scale.x = 0.01
        bones.color = ColorRGBA(r=0.7, g=0.7, b=0.75, a=1.0)
        pts = [np.zeros(3), *plant.link_origins(), plant.end_point()]
        bones.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts]
        arr.markers.append(bones)
        return arr

    def _publish_diagnostics(self) -> None:
        plant = self.plant
        wall = time.monotonic() - self._wall_start
        fresh = {k: self.counts[k] - self._reported[k] for k in self.counts}
        self._reported = dict(self.counts)
        level = DiagnosticStatus.OK
        message = 'running'
        if fresh['rejected'] or fresh['clamped_commands']:
            level, message = DiagnosticStatus.WARN, 'bad or out-of-range pressure commands'
        if plant.instabilities:
            level, message = DiagnosticStatus.WARN, 'physics diverged and was reset'
        values = dict(self.counts)
        values.update({'sim_time_s': plant.time, 'wall_time_s': wall,
                       'real_time_factor': plant.time / wall if wall > 0 else 0.0,
                       'clock_mode': 'lockstep' if self.lockstep_mode else 'realtime',
                       'physics_steps': plant.step_count,
                       'physics_instabilities': plant.instabilities})
        if self.lockstep_mode:
            ls = self.lockstep
            values.update({'lockstep_state': ls.state, 'lockstep_steps': ls.steps,
                           'lockstep_stale_commands': ls.stale,
                           'lockstep_resends': ls.resends,
                           'lockstep_step_ms_mean': 1e3 * self._busy_sum / max(ls.steps, 1),
                           'lockstep_step_ms_max': 1e3 * self._busy_max,
                           'lockstep_step_cpu_ms_mean': 1e3 * self._busy_cpu / max(ls.steps, 1)})
            if ls.state == WAITING:
                message = 'lockstep: waiting for the controller'
        else:
            values.update({'realtime_stalls': self.pacer.stalls,
                           'realtime_dropped_s': self.pacer.dropped_steps * plant.dt})
        status = diagnostic(f'{NODE_NAME}: plant', NODE_NAME, level, message, values)
        self.pub_diag.publish(diagnostic_array(self.get_clock().now().to_msg(), [status]))


def main(args=None) -> None:
    try:
        code = main_for(MujocoSim, args)
    except (PlantFileError, ParameterError, ValueError, KeyError, OSError) as exc:
        print(f'{NODE_NAME}: error: {exc}', file=sys.stderr)
        code = 1
    sys.exit(code)


if __name__ == '__main__':
    main()
