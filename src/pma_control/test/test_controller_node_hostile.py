"""
Hostile and random messages into the controller node's subscription callbacks (issue 8).

joint_states and reference_trajectory with NaN, inf, huge values, empty and oversized arrays,
unknown and duplicate names, stamps from the past, the future and beyond. The callbacks never
fail (no internal error behind the node's guard), every rejection is counted, and every command
stays finite within [0, p_max].
"""

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
from pma_description.testing import isolate_this_process
import pytest

isolate_this_process()          # loopback and an exclusive domain, before rclpy starts

from builtin_interfaces.msg import Duration  # noqa: E402
from pma_control.controller_node import ControllerNode  # noqa: E402
from pma_description import JOINT_NAMES  # noqa: E402
import rclpy  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.floats(-0.2, 0.2), st.sampled_from([0.0, 1e300, -1e300, 5e-324, 3.2]))
names = st.one_of(st.permutations(JOINT_NAMES),
                  st.lists(st.one_of(st.sampled_from(JOINT_NAMES), st.text(max_size=6)),
                           max_size=8))
sizes = st.sampled_from([None, None, 0, 5, 7, 2000])      # None: one value per name
stamp_kinds = st.sampled_from(['now', 'now', 'past', 'future', 'raw'])
raw_stamps = st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1))


@pytest.fixture(scope='module')
def node():
    rclpy.init()
    n = ControllerNode(parameter_overrides=[Parameter('trigger', value='joint_states'),
                                            Parameter('joint_state_timeout_s', value=1.0)])
    sent = []
    n._publish_pressure = n.pub_pressure.publish

    def keep(msg):           # every pressure command the node sends, as it sends it
        sent.append(msg)
        n._publish_pressure(msg)
    n.pub_pressure.publish = keep
    n.sent = sent
    n._on_reference(reference())
    assert n.core.has_reference
    yield n
    n.destroy_node()
    rclpy.shutdown()


def reference(names=JOINT_NAMES, positions=None, n=5):
    msg = JointTrajectory(joint_names=list(names))
    for k in range(n):
        pos = [0.05 * np.sin(k)] * len(names) if positions is None else positions
        msg.points.append(JointTrajectoryPoint(positions=list(pos),
                                               time_from_start=Duration(sec=k)))
    return msg


def stamp_of(node, kind, raw):
    from rclpy.duration import Duration as RosDuration
    now = node.get_clock().now()
    if kind == 'now':
        return now.to_msg()
    if kind == 'past':
        return (now - RosDuration(seconds=5.0)).to_msg()
    if kind == 'future':
        return (now + RosDuration(seconds=5.0)).to_msg()
    from builtin_interfaces.msg import Time
    return Time(sec=raw[0], nanosec=raw[1])


def rejected(node):
    return sum(node.core.rejections.values())


def commands_ok(node):
    p_max = node.core.p_max
    for msg in node.sent:
        p = np.array(msg.effort)
        assert len(p) == len(p_max) and np.all(np.isfinite(p))
        assert np.all(p >= 0) and np.all(p <= p_max)
    node.sent.clear()


@settings(max_examples=120, deadline=None)
@given(st.lists(st.tuples(names, st.lists(floats, max_size=7), st.lists(floats, max_size=7),
                          sizes, stamp_kinds, raw_stamps), min_size=1, max_size=4))
def test_joint_states(node, msgs):
    for nm, q, qd, size, kind, raw in msgs:
        m = JointState(name=list(nm))
        m.header.stamp = stamp_of(node, kind, raw)
        n = len(nm) if size is None else size
        m.position = (q * (n // max(len(q), 1) + 1))[:n] if q else [0.01] * n
        m.velocity = (qd * (n // max(len(qd), 1) + 1))[:n] if qd else [0.0] * n
        before, state = rejected(node), node.state
        node._on_joint_state(m)
        used = node.state is not state
        assert used != (rejected(node) == before + 1), (used, dict(node.core.rejections))
        assert rejected(node) <= before + 1
        assert len(node.sent) == 1            # lockstep: one answer per state, good or bad
        commands_ok(node)
    assert node.core.rejections['internal_error'] == 0


@settings(max_examples=80, deadline=None)
@given(names, st.lists(st.lists(floats, max_size=7), max_size=4),
       st.lists(st.tuples(st.integers(-2 ** 31, 2 ** 31 - 1), st.integers(0, 2 ** 32 - 1)),
                max_size=4),
       st.booleans(), raw_stamps)
def test_references(node, nm, positions, times, with_rates, stamp):
    m = JointTrajectory(joint_names=list(nm))
    m.header.stamp.sec, m.header.stamp.nanosec = stamp
    for k, pos in enumerate(positions):
        sec, nsec = times[k] if k < len(times) else (k, 0)
        pt = JointTrajectoryPoint(positions=list(pos),
                                  time_from_start=Duration(sec=sec, nanosec=nsec))
        if with_rates:
            pt.velocities = list(pos)
            pt.accelerations = list(pos)
        m.points.append(pt)
    before, ref = rejected(node), node.core.reference
    node._on_reference(m)
    accepted = node.core.reference is not ref
    assert accepted != (rejected(node) == before + 1), dict(node.core.rejections)
    # whatever reference it now follows, its commands stay within the bounds
    for _ in range(3):
        s = JointState(name=list(JOINT_NAMES), position=[0.01] * 6, velocity=[0.0] * 6)
        s.header.stamp = node.get_clock().now().to_msg()
        node._on_joint_state(s)
    commands_ok(node)
    assert node.core.rejections['internal_error'] == 0
    node._on_reference(reference())               # back to a sane one for the next example


def test_a_clock_that_starts_again_does_not_freeze_the_commands(node):
    """
    Fixed bug (docs/faults.md): a restarted clock froze the lead filter's output.

    The lead filter repeated its last output until a restarted clock passed its old time.
    """
    from pma_control.reference import trajectory_from_points
    fresh = ControllerNode(parameter_overrides=[Parameter('trigger', value='joint_states')])
    core = fresh.core
    try:
        assert core.config.lag_compensation_valve_lag_s > 0   # the default: the lead filter is on
        t = np.linspace(0.0, 4.0, 41)
        core.set_reference(trajectory_from_points(
            JOINT_NAMES, [(x, [0.1 * np.sin(x)] * 6, [], []) for x in t], JOINT_NAMES))
        for k in range(500):                         # 1 s of simulated time from t = 10 s
            core.step(10.0 + 0.002 * k, np.full(6, 0.001 * k), np.zeros(6))
        out = [core.step(0.002 * k, np.full(6, 0.05 * np.sin(k / 10)), np.zeros(6))
               for k in range(1, 200)]               # the simulator restarted at t = 0
        assert {c.status for c in out} == {'track'}
        p = np.array([c.pressures for c in out])
        assert np.ptp(p, axis=0).max() > 1.0, 'the pressures do not follow the state'
        assert fresh.diagnostics_values()['clock_jumps_back'] == 1
    finally:
        fresh.destroy_node()


def test_diagnostics_give_the_disturbance_estimate_when_the_observer_is_on(node):
    from pma_control.reference import trajectory_from_points
    assert 'disturbance_estimate_nm' not in node.diagnostics_values()      # off by default
    fresh = ControllerNode(parameter_overrides=[
        Parameter('trigger', value='joint_states'),
        Parameter('disturbance_observer.bandwidth_hz', value=4.0)])
    try:
        t = np.linspace(0.0, 4.0, 41)
        fresh.core.set_reference(trajectory_from_points(
            JOINT_NAMES, [(x, [0.1 * np.sin(x)] * 6, [], []) for x in t], JOINT_NAMES))
        for k in range(200):           # the arm does not move: the estimate is the command
            fresh.core.step(0.002 * k, np.zeros(6), np.zeros(6))
        w = fresh.diagnostics_values()['disturbance_estimate_nm']
        assert len(w) == 6 and all(np.isfinite(w)) and max(map(abs, w)) > 0.0
    finally:
        fresh.destroy_node()


def _param_values(spec, current):
    """Hostile values for one parameter, of its own type and of others."""
    from hypothesis import strategies as st
    anything = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8),
                         st.booleans(), st.integers(-2 ** 63, 2 ** 63 - 1))
    if isinstance(current, (list, tuple)) or hasattr(current, '__len__') and \
            not isinstance(current, str):
        return st.one_of(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=8),
                         st.lists(st.floats(-1e6, 1e6), min_size=6, max_size=6), anything)
    if spec.choices:
        return st.one_of(st.sampled_from(list(spec.choices)), anything)
    if spec.range is not None and isinstance(current, float):
        return st.one_of(st.floats(*spec.range), anything)
    return anything


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_parameters(node, data):
    """
    Any value at any writable parameter: refused (nothing changes) or applied.

    Either way the node keeps answering within the bounds.
    """
    from pma_control.config_file import PARAMS
    from rclpy.exceptions import ParameterException
    spec = data.draw(st.sampled_from([s for s in PARAMS if not s.read_only]), label='param')
    before = node.get_parameter(spec.name).value
    value = data.draw(_param_values(spec, before), label='value')
    try:
        ok = node.set_parameters([Parameter(spec.name, value=value)])[0].successful
    except (ParameterException, TypeError, ValueError):      # rclpy refuses the type itself
        ok = False
    try:
        if not ok:
            after = node.get_parameter(spec.name).value
            assert list(np.atleast_1d(after)) == list(np.atleast_1d(before))
        for _ in range(3):
            s = JointState(name=list(JOINT_NAMES), position=[0.02] * 6, velocity=[0.1] * 6)
            s.header.stamp = node.get_clock().now().to_msg()
            node._on_joint_state(s)
        commands_ok(node)
        assert node.core.rejections['internal_error'] == 0
    finally:
        node.set_parameters([Parameter(spec.name, value=before)])


def test_an_override_naming_no_parameter_is_reported_not_silently_lost():
    # ROS ignores an override for an undeclared parameter; a typo'd gain would vanish
    fresh = ControllerNode(parameter_overrides=[Parameter('kp', value=[700.0] * 6),
                                                Parameter('gravity_adaptation_rate', value=0.0),
                                                Parameter('k_p', value=[1.0] * 6)])
    try:
        assert fresh.ignored_parameters == ['gravity_adaptation_rate', 'k_p']
        assert fresh.core.config.kp[0] == 700.0          # the declared one is taken
    finally:
        fresh.destroy_node()
