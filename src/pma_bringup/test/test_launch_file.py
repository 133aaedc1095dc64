"""The launch files and the parser of the YAML launch subset (no processes)."""

import os
import textwrap

from conftest import CONFIG_DIR, LAUNCH_DIR, PKG_DIR, source_share
from pma_bringup.launch_file import LaunchFileError, load_launch_file, parse_cli_args
import pytest
import yaml

GRAPH = ['recorder', 'description_publisher', 'planner', 'controller']


def plan(name, **args):
    return load_launch_file(os.path.join(LAUNCH_DIR, name), args, find_share=source_share)


def write(tmp_path, text, name='t.launch.yaml'):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def load(tmp_path, text, args=None):
    return load_launch_file(write(tmp_path, text), args or {}, find_share=source_share)


# ----------------------------------------------------------------------------- the files
def test_sim_graph():
    p = plan('sim.launch.yaml', bag='/tmp/b')
    assert [n.label for n in p.nodes] == GRAPH + ['mujoco_sim']
    exe = {n.label: (n.package, n.executable) for n in p.nodes}
    assert exe == {'recorder': ('pma_bringup', 'recorder'),
                   'description_publisher': ('pma_ros', 'description_publisher'),
                   'planner': ('pma_planner', 'planner'),
                   'controller': ('pma_control', 'controller'),
                   'mujoco_sim': ('pma_sim', 'mujoco_sim')}
    sim = p.nodes[-1]
    assert sim.on_exit_shutdown and not any(n.on_exit_shutdown for n in p.nodes[:-1])
    cfg = os.path.join(CONFIG_DIR, 'sim.yaml')
    for n in p.nodes:
        files = [x[1] for x in n.params if x[0] == 'file']
        assert files == [cfg, os.path.join(CONFIG_DIR, 'no_overrides.yaml')]
    assert ('value', 'output_dir', '/tmp/b') in p.nodes[0].params
    assert ('value', 'lockstep_wait_subscribers', '2') in sim.params
    assert ('value', 'lockstep_wait_command_subscribers', '2') in sim.params


def test_sim_and_hardware_differ_only_in_the_plant_node():
    sim, hw = plan('sim.launch.yaml'), plan('hardware.launch.yaml')
    assert [n.label for n in hw.nodes] == GRAPH + ['bridge']
    assert (hw.nodes[-1].package, hw.nodes[-1].executable) == ('pma_hw_bridge', 'bridge')
    assert hw.nodes[-1].on_exit_shutdown
    strip = lambda n: (n.package, n.executable, n.name, n.namespace, n.remaps,  # noqa: E731
                       [x if x[0] == 'value' else ('file', os.path.basename(x[1]))
                        for x in n.params])
    for a, b in zip(sim.nodes[:-1], hw.nodes[:-1]):
        sa, sb = strip(a), strip(b)
        assert sa[:5] == sb[:5]
        assert [x for x in sa[5] if x != ('file', 'sim.yaml')] == \
            [x for x in sb[5] if x != ('file', 'hardware.yaml')]


def test_twin_is_hardware_plus_a_shadow_simulator():
    hw, twin = plan('hardware.launch.yaml'), plan('twin.launch.yaml')
    assert [n.label for n in twin.nodes] == [n.label for n in hw.nodes] + ['twin/mujoco_sim']
    shadow = twin.nodes[-1]
    assert shadow.namespace == '/twin' and not shadow.on_exit_shutdown
    # same commands as the rig, everything else (incl. its clock) under /twin
    assert ('pma/pressure_command', '/pma/pressure_command') in shadow.remaps
    assert ('/clock', '/twin/clock') in shadow.remaps
    args = shadow.ros_args()
    assert args[:5] == ['--ros-args', '-r', '__node:=mujoco_sim', '-r', '__ns:=/twin']
    topics = yaml.safe_load(open(os.path.join(CONFIG_DIR, 'twin.yaml')))[
        'recorder']['ros__parameters']['topics']
    assert 'twin/joint_states' in topics and 'joint_states' in topics


@pytest.mark.parametrize('name, cfg', [('sim.launch.yaml', 'sim.yaml'),
                                       ('hardware.launch.yaml', 'hardware.yaml'),
                                       ('twin.launch.yaml', 'twin.yaml')])
def test_each_graph_config_has_a_section_per_node(name, cfg):
    sections = {k.strip('/') for k in yaml.safe_load(open(os.path.join(CONFIG_DIR, cfg)))}
    assert {n.label for n in plan(name).nodes} | {'**'} == sections


def test_switches_remove_nodes():
    p = plan('sim.launch.yaml', record='false', description='0')
    assert [n.label for n in p.nodes] == ['planner', 'controller', 'mujoco_sim']
    with pytest.raises(LaunchFileError, match="'if' must evaluate to true/false"):
        plan('sim.launch.yaml', record='yes')


def test_every_config_file_is_a_valid_ros_params_file():
    """Parse each file with rcl itself (what every node does with --params-file)."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.context import Context
    for name in sorted(os.listdir(CONFIG_DIR)):
        path = os.path.join(CONFIG_DIR, name)
        data = yaml.safe_load(open(path))
        if name.startswith('plant_'):
            continue  # a plant file (pma_sim's format), not a ROS parameters file
        for key, section in data.items():
            assert set(section) == {'ros__parameters'}, (name, key)
        ctx = Context()
        rclpy.init(args=['x', '--ros-args', '--params-file', path], context=ctx)
        rclpy.shutdown(context=ctx)


# ----------------------------------------------------------------------------- the parser
def test_command_line_as_ros2_run(tmp_path):
    p = load(tmp_path, """
        launch:
        - arg: {name: ns, default: "robot"}
        - node:
            pkg: pma_bringup
            exec: recorder
            name: rec
            namespace: "$(var ns)"
            remap:
            - {from: a, to: /b}
            param:
            - from: "$(find-pkg-share pma_bringup)/config/sim.yaml"
            - {name: rate_hz, value: "500"}
            - {name: law, value: fuzzy}
            - {name: enabled, value: "true"}
            - {name: gain, value: 0.5}
            - {name: list, value: "[1, 2]"}
            - {name: path, value: "$(find-pkg-share pma_bringup)/x y"}
        """)
    (n,) = p.nodes
    assert n.label == 'robot/rec'
    cfg = os.path.join(CONFIG_DIR, 'sim.yaml')
    assert n.ros_args() == [
        '--ros-args', '-r', '__node:=rec', '-r', '__ns:=/robot', '-r', 'a:=/b',
        '--params-file', cfg, '-p', 'rate_hz:=500', '-p', 'law:=fuzzy', '-p', 'enabled:=true',
        '-p', 'gain:=0.5', '-p', 'list:=[1, 2]', '-p', f'path:={PKG_DIR}/x y']


def test_args_defaults_required_and_cli(tmp_path):
    text = """
        launch:
        - arg: {name: must}
        - arg: {name: opt, default: "d-$(var must)"}
        - let: {name: both, value: "$(var must)+$(var opt)"}
        - node: {pkg: p, exec: e, name: "n_$(var both)"}
        """
    with pytest.raises(LaunchFileError, match="required launch argument 'must'"):
        load(tmp_path, text)
    p = load(tmp_path, text, {'must': 'x'})
    assert p.args == {'must': 'x', 'opt': 'd-x'} and p.nodes[0].name == 'n_x+d-x'
    p = load(tmp_path, text, {'must': 'x', 'opt': 'y'})
    assert p.nodes[0].name == 'n_x+y'
    with pytest.raises(LaunchFileError, match="unknown launch argument 'typo'"):
        load(tmp_path, text, {'must': 'x', 'typo': '1'})
    assert parse_cli_args(['a:=1', 'b:=x:=y', 'c:=']) == {'a': '1', 'b': 'x:=y', 'c': ''}
    with pytest.raises(LaunchFileError, match='NAME:=VALUE'):
        parse_cli_args(['a=1'])


def test_nested_substitution_and_unless(tmp_path):
    p = load(tmp_path, """
        launch:
        - arg: {name: pkg, default: pma_bringup}
        - arg: {name: skip, default: "1"}
        - node: {pkg: p, exec: e, name: a, unless: "$(var skip)"}
        - node:
            pkg: p
            exec: e
            name: b
            param: [{from: "$(find-pkg-share $(var pkg))/config/recorder.yaml"}]
        """)
    assert [n.name for n in p.nodes] == ['b']
    assert p.nodes[0].params == [('file', os.path.join(CONFIG_DIR, 'recorder.yaml'))]


@pytest.mark.parametrize('body, match', [
    ('- include: {file: x}', "unsupported entity 'include'"),
    ("- node: {pkg: p, exec: e, respawn: 'true'}", "unsupported key 'respawn'"),
    ('- node: {pkg: p, exec: e, output: log}', "unsupported output 'log'"),
    ('- node: {pkg: p, exec: e, on_exit: restart}', "unsupported on_exit 'restart'"),
    ('- node: {pkg: p, exec: e, param: [{name: a, value: b, type: str}]}',
     "unsupported key 'type'"),
    ('- node: {pkg: p, exec: e, param: [{from: /nonexistent.yaml}]}', 'does not exist'),
    ('- node: {pkg: p, exec: e, remap: [{from: a}]}', "missing required key 'to'"),
    ('- node: {exec: e}', "missing required key 'pkg'"),
    ('- arg: {name: a, default: true}', 'expected a string, got bool'),
    ('- arg: {name: a, choices: [x]}', "unsupported key 'choices'"),
    ("- node: {pkg: '$(env HOME)', exec: e}", r"unsupported substitution '\$\(env"),
    ("- node: {pkg: '$(var nope)', exec: e}", "no launch argument or let named 'nope'"),
    ("- node: {pkg: '$(var x', exec: e}", 'unterminated substitution'),
    ("- node: {pkg: p, exec: e, param: [{name: a, value: ''}]}", 'YAML null'),
    ("- node: {pkg: p, exec: e, param: [{name: a, value: 'k: v'}]}", 'scalar or a list'),
    ('- node: {pkg: p, exec: e, name: a}\n- node: {pkg: q, exec: f, name: a}',
     "two nodes named 'a'"),
])
def test_rejects_what_it_does_not_support(tmp_path, body, match):
    path = write(tmp_path, 'launch:\n' + body + '\n')
    with pytest.raises(LaunchFileError, match=match) as err:
        load_launch_file(path, {}, find_share=source_share)
    assert path in str(err.value)  # always names the file


def test_rejects_bad_documents(tmp_path):
    with pytest.raises(LaunchFileError, match="single top-level key 'launch'"):
        load(tmp_path, 'nodes: []\n')
    with pytest.raises(LaunchFileError, match='invalid YAML'):
        load(tmp_path, 'launch: [\n')
    with pytest.raises(LaunchFileError, match='cannot read'):
        load_launch_file(str(tmp_path / 'missing.yaml'))
    with pytest.raises(LaunchFileError, match='find-pkg-share nopkg'):
        load_launch_file(write(tmp_path, "launch:\n- arg: {name: a, default: "
                                         "'$(find-pkg-share nopkg)'}\n"))
