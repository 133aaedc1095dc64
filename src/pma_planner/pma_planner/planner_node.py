"""
Planner node: publishes the planned reference and re-plans when a parameter changes.

It publishes the reference on `reference_trajectory` (latched) and the plan's quality on
/diagnostics; it re-plans whenever one of its parameters changes.

Planning runs in a worker thread (a GA plan takes seconds), so the node keeps answering its
parameter services meanwhile; a change during a plan queues one more plan with the newest values.
A failed plan is logged and reported in diagnostics; nothing new is published and the last
good trajectory stays latched.
"""

import math
import threading

from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from pma_ros.ros_common import (
    declare_parameters,
    diagnostic,
    diagnostic_array,
    main_for,
    make_param_validator,
)
from pma_ros.topics import DIAGNOSTICS, publisher_qos, REFERENCE_TRAJECTORY
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .config import NODE_NAME, PlanConfig, SCHEMA, SETTINGS
from .output import read_csv
from .plan import Plan, plan

_NAMES = {s.name for s in SETTINGS}
DIAG_NAME = 'planner: reference_trajectory'


def trajectory_msg(result: Plan) -> JointTrajectory:
    """Return the fitted trajectory; header.stamp zero = start at the controller's first step."""
    return _msg(result.joint_names, result.t, result.q, result.qd, result.qdd)


def _msg(joint_names, times, qs, qds, qdds) -> JointTrajectory:
    msg = JointTrajectory()
    msg.joint_names = list(joint_names)
    points = []
    for t, q, qd, qdd in zip(np.asarray(times).tolist(), np.asarray(qs).tolist(),
                             np.asarray(qds).tolist(), np.asarray(qdds).tolist()):
        sec = int(math.floor(t))
        nsec = int(round((t - sec) * 1e9))
        if nsec >= 1_000_000_000:
            sec, nsec = sec + 1, nsec - 1_000_000_000
        points.append(JointTrajectoryPoint(positions=q, velocities=qd, accelerations=qdd,
                                           time_from_start=Duration(sec=sec, nanosec=nsec)))
    msg.points = points
    return msg


class PlannerNode(Node):
    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        declare_parameters(self, SCHEMA)
        self.pub = self.create_publisher(JointTrajectory, REFERENCE_TRAJECTORY,
                                         publisher_qos(REFERENCE_TRAJECTORY))
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                              publisher_qos(DIAGNOSTICS))
        self._validate = make_param_validator(SETTINGS)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._after_set)
        self.plans_published = 0
        self.plans_failed = 0
        self.last_error = ''
        self._status = diagnostic(DIAG_NAME, 'pma_planner', DiagnosticStatus.OK, 'planning', {})
        self._cv = threading.Condition()
        self._request = self._config()
        self._stop = False
        self._busy = False
        self._worker = threading.Thread(target=self._run, name='planner', daemon=True)
        self._worker.start()
        self.create_timer(1.0, self._publish_diagnostics)

    # ------------------------------------------------------------------ parameters
    def _config(self) -> PlanConfig:
        return PlanConfig(**{name: self.get_parameter(name).value for name in _NAMES})

    def _after_set(self, params) -> None:
        if any(p.name in _NAMES for p in params):
            with self._cv:
                self._request = self._config()
                self._cv.notify()

    @property
    def idle(self) -> bool:
        """No plan running or queued (tests wait on this)."""
        with self._cv:
            return self._request is None and not self._busy

    # ------------------------------------------------------------------ planning
    def _run(self) -> None:
        while True:
            with self._cv:
                while self._request is None and not self._stop:
                    self._cv.wait(0.2)
                if self._stop:
                    return
                cfg, self._request, self._busy = self._request, None, True
            try:
                self._plan_and_publish(cfg)
            finally:
                with self._cv:
                    self._busy = False

    def _replay(self, cfg: PlanConfig) -> None:
        """Publish a trajectory CSV as it is (planned offline, e.g. by pma-plan)."""
        from pma_description import JOINT_NAMES
        t, q, qd, qdd = read_csv(cfg.trajectory_file, JOINT_NAMES)
        self.pub.publish(_msg(JOINT_NAMES, t, q, qd, qdd))
        self.plans_published += 1
        text = f'{len(t)} points replayed from {cfg.trajectory_file}'
        self._status = diagnostic(DIAG_NAME, 'pma_planner', DiagnosticStatus.OK, text,
                                  {'trajectory_file': cfg.trajectory_file,
                                   'duration_s': float(t[-1]),
                                   'plans_published': self.plans_published,
                                   'plans_failed': self.plans_failed})
        self.get_logger().info(f'published {text}')
        self._publish_diagnostics()

    def _plan_and_publish(self, cfg: PlanConfig) -> None:
        try:
            if cfg.trajectory_file:
                return self._replay(cfg)
            result = plan(cfg)
            msg = trajectory_msg(result)
        except Exception as exc:  # a bad plan must never kill the node: report, keep the last
            self.plans_failed += 1
            self.last_error = str(exc)
            self.get_logger().error(f'planning failed, nothing new published: {exc}')
            self._status = diagnostic(DIAG_NAME, 'pma_planner', DiagnosticStatus.ERROR,
                                      str(exc), {'scenario': cfg.scenario,
                                                 'plans_published': self.plans_published,
                                                 'plans_failed': self.plans_failed})
            self._publish_diagnostics()
            return
        self.pub.publish(msg)
        self.plans_published += 1
        s = result.summary()
        s.update(plans_published=self.plans_published, plans_failed=self.plans_failed)
        worst = max(result.fit_error_m) * 1e3
        level = DiagnosticStatus.OK if max(result.fit_error_m) <= cfg.fit_tolerance_m \
            else DiagnosticStatus.WARN
        text = (f'{len(msg.points)} points, fitted end-point error max {worst:.4f} mm'
                + ('' if level == DiagnosticStatus.OK else ' (above fit_tolerance_m)'))
        self._status = diagnostic(DIAG_NAME, 'pma_planner', level, text, s)
        self.get_logger().info(f'published {cfg.scenario} reference: {text}, planned in '
                               f'{result.planning_time_s:.2f} s')
        self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        self.diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(), [self._status]))

    def on_shutdown(self) -> None:
        with self._cv:
            self._stop = True
            self._cv.notify()
        self._worker.join(timeout=1.0)


def main(args=None):
    return main_for(PlannerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
