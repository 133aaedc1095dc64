"""
`ros2 run pma_bringup recorder`: record topics as serialized CDR into a rosbag2 bag (mcap).

The thin ROS shell over bag.py: raw subscriptions hand over the CDR bytes, which go to the bag
unchanged, stamped with the node clock's receive time (sim time under use_sim_time, as
`ros2 bag record --use-sim-time`). The bag is written as one complete .mcap file per
`flush_period_s`, so a SIGKILL loses at most that much; SIGINT/SIGTERM finalize it.

QoS per topic follows the contract (docs/interfaces.md: latched topics transient local, /clock
best effort) and is lowered when a publisher offers less (best effort, volatile), so that the
recorder always matches. The output directory is checked (created, writable, free space) before
anything is subscribed: a bad directory fails at start with exit code 2.
"""

import importlib
import os
import signal
import sys
import time
from typing import Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from pma_description.param_schema import load_schema
from pma_ros.ros_common import (
    declare_parameters,
    diagnostic,
    diagnostic_array,
    make_executor,
    parameter_values,
)
from pma_ros.topics import contract_entry, DIAGNOSTICS, publisher_qos, QOS_KINDS
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidTopicNameException, ParameterException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from . import bag
from .topics import parse_topic_entry, TopicRequest

SCHEMA = load_schema('pma_bringup', 'recorder')
RELIABILITY = {ReliabilityPolicy.RELIABLE: bag.QosReliability.RELIABLE,
               ReliabilityPolicy.BEST_EFFORT: bag.QosReliability.BEST_EFFORT}
DURABILITY = {DurabilityPolicy.TRANSIENT_LOCAL: bag.QosDurability.TRANSIENT_LOCAL,
              DurabilityPolicy.VOLATILE: bag.QosDurability.VOLATILE}


def message_class(msgtype: str):
    pkg, sub, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


class _Topic:
    def __init__(self, request: TopicRequest, name: str):
        self.request = request
        self.name = name                 # fully qualified
        self.msgtype = request.msgtype
        self.id: Optional[int] = None    # bag topic id once subscribed
        self.sub = None
        self.reliability = None
        self.durability = None


class Recorder(Node):
    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        declare_parameters(self, SCHEMA)
        p = parameter_values(self, SCHEMA)
        self.depth = int(p['queue_depth'])
        self.min_free = int(p['min_free_space_mb'] * 1e6)
        self.max_duration = float(p['max_duration_s'])
        requests = [parse_topic_entry(t, contract_entry)         # ValueError: bad entry
                    for t in p['topics']]
        if not requests:
            raise ValueError("parameter 'topics' is empty: nothing to record")
        self.topics: Dict[str, _Topic] = {}
        for req in requests:
            try:
                name = self.resolve_topic_name(req.name)
            except Exception as exc:  # rcl's RCLError: an invalid name
                raise ValueError(f'topic {req.name!r}: {exc}') from None
            if req.msgtype is not None:  # a bad type fails now, before the bag exists
                bag.ensure_type(req.msgtype)
                try:
                    message_class(req.msgtype)
                except (ImportError, AttributeError):
                    raise ValueError(f'topic {req.name!r}: message type {req.msgtype} is not '
                                     'installed') from None
            if name not in self.topics:
                self.topics[name] = _Topic(req, name)
        self.path = bag.expand_output_dir(p['output_dir'])
        bag.prepare_output_dir(self.path, self.min_free)         # BagError: fails at start
        self.writer = bag.ChunkedBagWriter(self.path, float(p['flush_period_s']))
        self.received = 0
        self.last_receive = time.monotonic()
        self.started = time.monotonic()
        self.done = False
        self.exit_code = 0
        self.error: Optional[str] = None
        for t in self.topics.values():
            if t.msgtype is not None:
                # the readers' reliability and durability of the topic's QoS kind
                qos = QOS_KINDS[t.request.qos].subscription(False)
                self._subscribe(t, qos.reliability, qos.durability)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(min(0.1, self.writer.period_s / 4), self._tick, clock=steady)
        self.create_timer(0.5, self._match_publishers, clock=steady)
        self.create_timer(1.0, self._publish_diagnostics, clock=steady)
        self.diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                              publisher_qos(DIAGNOSTICS))
        self._match_publishers()
        waiting = [t.name for t in self.topics.values() if t.sub is None]
        self.get_logger().info(
            f'recording {len(self.topics)} topics to {self.path}'
            + (f" ({len(waiting)} waiting for a publisher: {', '.join(waiting)})"
               if waiting else ''))

    # ------------------------------------------------------------------ subscriptions
    def _subscribe(self, t: _Topic, reliability, durability, offered=None) -> None:
        if t.id is None:
            qos = offered or [bag.make_qos(10 if durability == DurabilityPolicy.VOLATILE else 1,
                                           RELIABILITY[reliability], DURABILITY[durability])]
            t.id = self.writer.add_topic(t.name, t.msgtype, qos)
        if t.sub is not None:
            self.destroy_subscription(t.sub)
        profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.depth,
                             reliability=reliability, durability=durability)
        tid = t.id
        t.sub = self.create_subscription(message_class(t.msgtype), t.name,
                                         lambda data, tid=tid: self._on_message(tid, data),
                                         profile, raw=True)
        t.reliability, t.durability = reliability, durability

    def _match_publishers(self) -> None:
        """Subscribe topics whose type comes from the graph; lower QoS to match publishers."""
        if self.done:
            return
        types = None
        for t in self.topics.values():
            if t.msgtype is None:
                if types is None:
                    types = dict(self.get_topic_names_and_types())
                if t.name not in types or not types[t.name]:
                    continue
                t.msgtype = types[t.name][0]
            pubs = self.get_publishers_info_by_topic(t.name)
            if not pubs and t.sub is not None:
                continue
            best_effort = any(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
                              for p in pubs)
            volatile = any(p.qos_profile.durability == DurabilityPolicy.VOLATILE for p in pubs)
            if t.sub is None:
                if not pubs:
                    continue
                rel = ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE
                dur = DurabilityPolicy.VOLATILE if volatile else DurabilityPolicy.TRANSIENT_LOCAL
                offered = [bag.make_qos(p.qos_profile.depth or 1,
                                        RELIABILITY.get(p.qos_profile.reliability,
                                                        bag.QosReliability.RELIABLE),
                                        DURABILITY.get(p.qos_profile.durability,
                                                       bag.QosDurability.VOLATILE))
                           for p in pubs[:1]]
                try:
                    self._subscribe(t, rel, dur, offered)
                except (bag.BagError, ImportError, AttributeError, ValueError) as exc:
                    self.get_logger().error(f'cannot record {t.name} ({t.msgtype}): {exc}')
                    t.msgtype = None
                    continue
                self.get_logger().info(f'recording {t.name} ({t.msgtype}) found in the graph')
                continue
            rel, dur = t.reliability, t.durability
            if best_effort and rel == ReliabilityPolicy.RELIABLE:
                rel = ReliabilityPolicy.BEST_EFFORT
            if volatile and dur == DurabilityPolicy.TRANSIENT_LOCAL:
                dur = DurabilityPolicy.VOLATILE
            if (rel, dur) != (t.reliability, t.durability):
                self.get_logger().warn(f'{t.name}: a publisher offers {rel.name.lower()}/'
                                       f'{dur.name.lower()}: resubscribing to match')
                self._subscribe(t, rel, dur)

    # ---------------------------------------------------------------------- writing
    def _on_message(self, tid: int, data: bytes) -> None:
        if self.done:
            return
        try:
            self.writer.write(tid, self.get_clock().now().nanoseconds, data)
            self.received += 1
            self.last_receive = time.monotonic()
            if self.writer.due():
                self._roll()
        except (OSError, bag.BagError) as exc:
            self._fail(f'writing the bag failed: {exc}')

    def _roll(self) -> None:
        try:
            self.writer.roll()
            bag.check_free_space(self.path, self.min_free)
        except (OSError, bag.BagError) as exc:
            self._fail(f'writing the bag failed: {exc}')

    def _tick(self) -> None:
        if self.done:
            return
        if self.writer.due():
            self._roll()
        if self.max_duration > 0 and time.monotonic() - self.started >= self.max_duration:
            self.get_logger().info(f'max_duration_s = {self.max_duration:g} s reached')
            self.done = True

    def _fail(self, text: str) -> None:
        """Never silently: log, stop recording, exit non-zero (what was written stays valid)."""
        if self.error is None:
            self.error = text
            self.get_logger().error(text + ' -- recording stopped')
        self.exit_code = 1
        self.done = True

    def _publish_diagnostics(self) -> None:
        waiting = [t.name for t in self.topics.values() if t.sub is None]
        level = DiagnosticStatus.ERROR if self.error else (
            DiagnosticStatus.WARN if waiting else DiagnosticStatus.OK)
        msg = self.error or ('waiting for ' + ', '.join(waiting) if waiting else 'recording')
        status = diagnostic('recorder', self.path, level, msg,
                            {'bag': self.path, 'messages': self.writer.message_count,
                             'files': len(self.writer.files),
                             'topics_recording': len(self.topics) - len(waiting),
                             'topics_waiting': len(waiting)})
        self.diag_pub.publish(diagnostic_array(self.get_clock().now().to_msg(), [status]))

    def finalize(self) -> None:
        try:
            self.writer.close()
        except (OSError, bag.BagError) as exc:
            self._fail(f'finalizing the bag failed: {exc}')
            return
        per_topic = ', '.join(f'{t.name} {t.count}' for t in self.writer.topics)
        self.get_logger().info(f'bag {self.path}: {self.writer.message_count} messages in '
                               f'{len(self.writer.files)} files ({per_topic})')


def main(args=None) -> int:
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = {'flag': False}

    def _stop(signum, frame):
        stop['flag'] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        try:
            node = Recorder()
        except (bag.BagError, ValueError, KeyError, ParameterException,
                InvalidTopicNameException) as exc:
            print(f'recorder: error: {exc}', file=sys.stderr, flush=True)
            return 2
        executor = make_executor()     # EventsExecutor: a fraction of the CPU per message
        executor.add_node(node)
        while not stop['flag'] and not node.done:
            executor.spin_once(timeout_sec=0.05)
        # Take what DDS has already delivered (the other nodes stop at the same time), including
        # a backlog a loaded machine left in the subscription queues.
        deadline = time.monotonic() + 2.0
        while not node.done and time.monotonic() < deadline \
                and time.monotonic() - node.last_receive < 0.1:
            executor.spin_once(timeout_sec=0.02)
        node.finalize()
        code = node.exit_code
        node.destroy_node()
        return code
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
