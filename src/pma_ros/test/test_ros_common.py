"""
ros_common's parameter contract.

A schema declared on a node whatever its name, and refusals of array values that say what the
array needs.
"""

from array import array

from pma_description import JOINT_NAMES
from pma_description.param_schema import parse_schema
import pytest

pytest.importorskip('rclpy')

# after the skip: ros_common imports rclpy (I100: ament's import order sees one block)
from pma_ros import ros_common  # noqa: E402, I100
from pma_ros.ros_common import check_param, ParamSpec  # noqa: E402, I100
from rclpy.parameter import Parameter  # noqa: E402, I100
import yaml  # noqa: E402, I100

KP = ParamSpec('kp', 'gain', range=(0.0, 10.0), elements=tuple(JOINT_NAMES), element='joint')


SCHEMA = """
node:
  gain:
    type: double
    default_value: 2.0
    description: A gain
    validation:
      bounds<>: [0.0, 10.0]
  scale:
    type: double_array
    default_value: [1.0, 1.0]
    description: Per muscle
    per_element: muscle
  rate:
    type: int
    default_value: 5
    description: A rate
    read_only: true
    validation:
      bounds<>: [1, 100]
"""


@pytest.fixture
def node():
    import rclpy
    rclpy.init()
    from rclpy.node import Node
    n = Node('renamed', parameter_overrides=[Parameter('gain', value=3.0),
                                             Parameter('gian', value=1.0)])
    yield n
    n.destroy_node()
    rclpy.shutdown()


def test_a_schema_is_declared_with_its_defaults_ranges_and_run_time_sizes(node):
    schema = parse_schema(yaml.safe_load(SCHEMA), 'pkg', 'pkg/node_parameters.yaml')
    sized = schema.spec('scale').with_elements(['pma_1', 'pma_2'])
    stray = ros_common.declare_parameters(node, schema, [sized])
    assert stray == ['gian']                               # logged, not silently dropped
    assert node.get_parameter('gain').value == 3.0         # the override, under any node name
    assert node.get_parameter('rate').value == 5
    assert ros_common.parameter_values(node, schema) == {'gain': 3.0, 'scale': [1.0, 1.0],
                                                         'rate': 5}
    desc = node.describe_parameter('gain')
    assert desc.description == 'A gain'
    assert desc.floating_point_range[0].to_value == 10.0
    assert node.describe_parameter('rate').read_only
    assert 'one per muscle in the order pma_1, pma_2' in \
        node.describe_parameter('scale').additional_constraints
    with pytest.raises(KeyError, match="no parameter 'other'"):
        ros_common.declare_parameters(node, schema, [ParamSpec('other', 'x')])


@pytest.mark.parametrize('value', [[1.0, 2.0], array('d', [1.0, 2.0]), (1.0, 2.0)])
def test_an_array_of_the_wrong_size_says_what_it_needs(value):
    with pytest.raises(ValueError) as exc:
        check_param(KP, value)
    assert str(exc.value) == (
        "parameter 'kp' needs 6 values, one per joint in the order scapula_x, scapula_y, "
        'scapula_z, humerus_x, humerus_y, humerus_z, each in [0.0, 10.0]; got 2: [1.0, 2.0]')


def test_an_element_out_of_range_is_named_with_the_contract():
    for bad in (11.0, float('nan'), 'a'):
        with pytest.raises(ValueError, match=r'value 1 \(scapula_y\) = .* out of range '
                                             r'\[0.0, 10.0\]; it needs 6 values, one per joint'):
            check_param(KP, array('d', [1.0, bad, 1.0, 1.0, 1.0, 1.0]) if bad != 'a'
                        else [1.0, bad, 1.0, 1.0, 1.0, 1.0])
    check_param(KP, array('d', [0.0, 10.0, 1.0, 1.0, 1.0, 1.0]))


def test_an_array_without_a_known_size_is_checked_per_element():
    spec = ParamSpec('scale', 'per muscle', range=(0.05, 5.0), element='muscle')
    check_param(spec, array('d', [1.0] * 3))
    with pytest.raises(ValueError, match=r'value 2 = 0.0 is out of range.*each element in'):
        check_param(spec, [1.0, 1.0, 0.0])
    sized = spec.with_elements(['pma_1', 'pma_2'])
    with pytest.raises(ValueError, match='needs 2 values, one per muscle in the order pma_1, '
                                         'pma_2, each in'):
        check_param(sized, [1.0])


@pytest.mark.parametrize('sig', ['SIGTERM', 'SIGINT'])
def test_a_stop_while_the_node_is_being_built_is_a_clean_exit(tmp_path, sig):
    """
    Fixed bug: a launch stopped while the planner was still in its constructor exited 1.

    rclpy's SIGTERM handler shut the context down under the constructor, whose next timer
    raised RCLError: a traceback and exit code 1 for a requested stop.
    """
    import subprocess
    import sys
    script = tmp_path / 'slow_start.py'
    script.write_text(
        'import os, signal, time\n'
        'from pma_ros.ros_common import main_for\n'
        'import rclpy.node\n'
        'def factory():\n'
        '    node = rclpy.node.Node("slow_start")\n'
        f'    os.kill(os.getpid(), signal.{sig})   # the launch stops it here\n'
        '    t = time.monotonic()\n'
        '    while time.monotonic() - t < 0.3:   # still building (planning)\n'
        '        sum(range(1000))\n'
        '    node.create_timer(1.0, lambda: None)\n'
        '    return node\n'
        'raise SystemExit(main_for(factory))\n')
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]
    assert 'Traceback' not in res.stderr
