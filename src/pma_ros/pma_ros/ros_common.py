"""
The thin ROS shell every node of the workspace shares (this module imports rclpy).

- Parameters: each node's schema (pma_description.param_schema: `<package>/<node>_parameters.yaml`,
  generate_parameter_library's model) holds every parameter's type, default, description and
  validation; the node declares them from it whatever name or namespace it runs under.
- Named arrays: every array on a topic carries its element order as names. Joint quantities and
  muscle quantities travel as sensor_msgs/JointState: `name` holds joint names (scapula_x ...) or
  muscle names (pma_1 ... pma_10). For muscles, `effort` holds the pressure (Pa; pressure is the
  effort variable of a pneumatic port) or the tension (N), as the topic's table in the README says.
- QoS profiles shared by publishers and subscribers of the same topic (which topic uses which:
  topics.py).
- `main_for(NodeClass)`: ros2/examples-style main with clean shutdown on SIGINT/SIGTERM.
"""

from enum import Enum
import os
import signal
from typing import Iterable, List, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from pma_description.param_schema import Schema
from pma_description.param_spec import check_param, ParamSpec
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

# ---------------------------------------------------------------------------------------- QoS
#: Joint states, IMU, pressures, commands: reliable so lockstep never loses a step.
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: The same topics for lossy links (issue: best-effort operation).
BEST_EFFORT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.BEST_EFFORT,
                             durability=DurabilityPolicy.VOLATILE)
#: Sensor inputs of a control loop (the bridge's gyroscope topics): only the newest sample
#: counts. A deeper queue lets a reader that falls behind for a moment work through a backlog
#: of old samples, each stamped as new (10 samples at 500 Hz: 20 ms of added dead time).
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
#: Latched data: robot_description, reference_trajectory.
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Everything else (/diagnostics): what rclpy makes of a plain depth of 10.
DEFAULT_QOS = QoSProfile(depth=10)


def state_qos(best_effort: bool) -> QoSProfile:
    return BEST_EFFORT_QOS if best_effort else STATE_QOS


def control_sub_qos(best_effort: bool) -> QoSProfile:
    """
    Subscriptions on the control path: keep last 1.

    The control path: joint_states at the controller, pma/pressure_command at the bridge and
    the simulator. A reader that stalls once behind a queue of 10 and then keeps pace with the
    writer never catches up: every sample it reads is 10 periods old (measured: 20 ms of dead
    time between the controller and the bridge, which made the loop oscillate). Only the newest
    state or command matters; lockstep has one in flight at a time.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE),
                      durability=DurabilityPolicy.VOLATILE)


def state_pub_qos(best_effort: bool) -> QoSProfile:
    """
    Return the state topics' publisher QoS: the same QoS with a deeper history.

    A reliable writer drops what a reader has not acknowledged beyond its depth, so a recorder
    that stalls for a moment (closing a bag file on a loaded machine) must not cost samples:
    1000 is 2 s at 500 Hz (200, 0.4 s, lost 4 samples once under `make test`'s load). Readers
    keep a short queue (control_sub_qos on the control path) so that none works through a
    backlog.
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=(ReliabilityPolicy.BEST_EFFORT if best_effort
                                   else ReliabilityPolicy.RELIABLE),
                      durability=DurabilityPolicy.VOLATILE)


# ---------------------------------------------------------------------------------- parameters
def declare_parameters(node, schema: Schema,
                       specs: Optional[Iterable[ParamSpec]] = None) -> List[str]:
    """
    Declare every parameter of a node's schema with its description, range and default.

    The defaults are the schema's whatever the node's name and namespace; a --params-file or
    launch file section for the node's actual name overrides them as usual. `specs` replaces
    some of the schema's contracts by name (sizes known only at run time: the model's muscles).
    Returns the overrides given for this node that name no parameter of it (a typo, a
    parameter that no longer exists), which ROS would ignore silently: they are logged.
    """
    by_name = {s.name: s for s in schema.specs()}
    for spec in specs or ():
        if spec.name not in by_name:
            raise KeyError(f"{schema.node}: no parameter '{spec.name}' in {schema.source}")
        by_name[spec.name] = spec
    defaults = schema.defaults()
    for spec in by_name.values():
        value = defaults[spec.name]
        desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only)
        if spec.choices:
            desc.additional_constraints = 'one of: ' + ', '.join(spec.choices)
        if isinstance(value, list):
            desc.additional_constraints = spec.array_contract()    # "" if it has no contract
        elif spec.range is not None and not isinstance(value, bool):
            lo, hi = spec.range
            if isinstance(value, int):
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            elif isinstance(value, float):
                desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                to_value=float(hi), step=0.0)]
        node.declare_parameter(spec.name, value, desc)
        check_param(spec, node.get_parameter(spec.name).value)
    stray = sorted(name for name in getattr(node, '_parameter_overrides', {})
                   if not node.has_parameter(name))
    if stray:
        node.get_logger().warning(
            f"ignored, not parameters of this node: {', '.join(stray)} (a typo, or a parameter "
            'that no longer exists?)')
    return stray


def parameter_values(node, schema: Schema) -> dict:
    """Return the node's current value of every parameter of its schema (flat names)."""
    return {p.name: node.get_parameter(p.name).value for p in schema.parameters}


def make_param_validator(specs: Iterable[ParamSpec]):
    """on_set_parameters callback that rejects values outside the specs (arrays element-wise)."""
    by_name = {s.name: s for s in specs}

    def validate(params) -> SetParametersResult:
        for p in params:
            spec = by_name.get(p.name)
            if spec is None:
                continue
            try:
                check_param(spec, p.value)
            except ValueError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)
    return validate


def integers_as_floats(node):
    """
    Return a pre-set-parameters callback (Node.add_pre_set_parameters_callback).

    With it an integer or integer array given for a float or float array parameter becomes
    floats. YAML reads `ros2 param set /controller kp "[800, 800, 800, 800, 800, 800]"` as
    integers, and rclpy refuses the type before the node's validator could say what the value
    needs.
    """
    to_float = {Parameter.Type.INTEGER: (Parameter.Type.DOUBLE, float),
                Parameter.Type.INTEGER_ARRAY: (Parameter.Type.DOUBLE_ARRAY,
                                               lambda v: [float(x) for x in v])}

    def coerce(params):
        out = []
        for p in params:
            want, convert = to_float.get(p.type_, (None, None))
            if want is not None and node.has_parameter(p.name) \
                    and node.get_parameter(p.name).type_ == want:
                p = Parameter(p.name, want, convert(p.value))
            out.append(p)
        return out
    return coerce


# -------------------------------------------------------------------------------- named arrays
class MessageFault(Enum):
    """
    Why a message's named array cannot be used.

    A value is the key the controller counts it under (diagnostics
    `rejected.joint_state_<value>`): renaming one renames a published key.
    """

    WRONG_SIZE = 'wrong_size'                   # not one value per name
    DUPLICATE_NAMES = 'duplicate_names'
    UNKNOWN_NAME = 'unknown_name'
    NON_FINITE = 'non_finite'
    MISSING_NAME = 'missing_name'


class MessageError(ValueError):
    """
    A message that cannot be used.

    `fault` says why for counters, the text for logs and diagnostics.
    """

    def __init__(self, fault: MessageFault, text: str):
        super().__init__(text)
        self.fault = fault


def named_values(msg: JointState, field: str, expected: Sequence[str],
                 allow_subset: bool = False) -> np.ndarray:
    """
    Values of `field` of a JointState, reordered to `expected`. Validates names, sizes, NaN.

    With allow_subset, names missing from the message come back as NaN (for partial updates).
    """
    names = list(msg.name)
    values = np.asarray(getattr(msg, field), dtype=float)
    if len(values) != len(names):
        raise MessageError(MessageFault.WRONG_SIZE,
                           f'{len(names)} names but {len(values)} {field} values')
    if len(set(names)) != len(names):
        raise MessageError(MessageFault.DUPLICATE_NAMES, 'duplicate names')
    unknown = [n for n in names if n not in expected]
    if unknown:
        raise MessageError(MessageFault.UNKNOWN_NAME, f'unknown name {unknown[0]!r}')
    if not np.all(np.isfinite(values)):
        raise MessageError(MessageFault.NON_FINITE, f'non-finite {field} value')
    index = {n: i for i, n in enumerate(names)}
    missing = [n for n in expected if n not in index]
    if missing and not allow_subset:
        raise MessageError(MessageFault.MISSING_NAME, f'missing name {missing[0]!r}')
    return np.array([values[index[n]] if n in index else np.nan for n in expected])


def joint_state_msg(names: Sequence[str], stamp, position=None, velocity=None,
                    effort=None, frame_id: str = '') -> JointState:
    msg = JointState()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.name = list(names)
    if position is not None:
        msg.position = [float(x) for x in position]
    if velocity is not None:
        msg.velocity = [float(x) for x in velocity]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg


# -------------------------------------------------------------------------------- diagnostics
def diagnostic(name: str, hardware_id: str, level: int, message: str, values: dict
               ) -> DiagnosticStatus:
    st = DiagnosticStatus()
    st.name = name
    st.hardware_id = hardware_id
    st.level = bytes([level]) if isinstance(level, int) else level
    st.message = message
    st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    return st


def diagnostic_array(stamp, statuses: List[DiagnosticStatus]) -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = statuses
    return arr


def _fmt(v) -> str:
    if isinstance(v, float):
        return f'{v:.6g}'
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_fmt(float(x)) if not isinstance(x, str) else x for x in v) + ']'
    return str(v)


class ThrottledLogger:
    """Log a repeated error at most once per period (wall time), counting what was suppressed."""

    def __init__(self, logger, period_s: float = 1.0):
        import time
        self._time = time.monotonic
        self._logger = logger
        self._period = period_s
        self._last = {}
        self._suppressed = {}

    def error(self, key: str, text: str) -> None:
        now = self._time()
        if now - self._last.get(key, -1e9) >= self._period:
            extra = self._suppressed.pop(key, 0)
            self._logger.error(text + (f' ({extra} more suppressed)' if extra else ''))
            self._last[key] = now
        else:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1


# ------------------------------------------------------------------------------------- main()
def make_executor():
    """
    Return the executor every node spins.

    rclpy's EventsExecutor (about 1.6x faster round trips and a fraction of the CPU of
    SingleThreadedExecutor here), or SingleThreadedExecutor with PMA_EXECUTOR=single. Always
    spun with spin_once(timeout): without a timeout the EventsExecutor of these wheels
    busy-waits and ignores SIGTERM.
    """
    kind = os.environ.get('PMA_EXECUTOR', 'events')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
            return EventsExecutor()
        except ImportError:  # older rclpy
            pass
    elif kind != 'single':
        raise ValueError(f"PMA_EXECUTOR={kind!r}: must be 'events' or 'single'")
    return rclpy.executors.SingleThreadedExecutor()


def main_for(node_factory, args=None) -> int:
    """
    Spin a node until SIGINT/SIGTERM, then destroy it cleanly (ros2/examples style).

    The node may define `on_shutdown()`, called before destruction (e.g. to write a safe state).
    DDS discovery stays on loopback unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise (two
    machines of a lab network: docs/faults.md).
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(args=args)
    node = None
    stop = {'flag': False}

    def _stop(signum, frame):
        stop['flag'] = True

    try:
        try:
            node = node_factory()
        except Exception:
            if not rclpy.ok():
                # SIGINT/SIGTERM while the node was being built: rclpy's handler shut the
                # context down under it, and the next rcl call failed. A clean stop.
                return 0
            raise
        signal.signal(signal.SIGTERM, _stop)
        signal.signal(signal.SIGINT, _stop)
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok() and not stop['flag'] and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.05)
        return int(getattr(node, 'exit_code', 0))
    except KeyboardInterrupt:
        return 0
    finally:
        if node is not None:
            if hasattr(node, 'on_shutdown'):
                node.on_shutdown()
            node.destroy_node()
        if rclpy.ok():
            rclpy.try_shutdown()
