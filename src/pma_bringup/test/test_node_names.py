"""
Every node under another name and in a namespace, as `ros2 run` users rename them.

Renamed with `--ros-args -r __node:=... -r __ns:=...`, it starts, declares its package's
defaults, and a parameters file section for the name it runs under still overrides them.
"""

import signal
import subprocess

import numpy as np
from pma_bringup.launch_runner import executable_path
from pma_bringup.realtime_graph import Listener, write_yaml
from pma_description.param_schema import load_schema
from test_graph import installed_graph, NODES


def _defaults(pkg, exe):
    """Return the defaults of a node's schema (each executable runs the node of its name)."""
    return load_schema(pkg, exe).defaults()


def _start(pkg, exe, args, env, cwd, log):
    return subprocess.Popen([executable_path(pkg, exe), '--ros-args', *args], env=env, cwd=cwd,
                            stdout=log, stderr=subprocess.STDOUT)


def _stop(procs):
    """SIGINT every process; their exit codes (a clean shutdown is 0)."""
    for p in procs.values():
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    codes = {}
    for name, p in procs.items():
        try:
            codes[name] = p.wait(15)
        except subprocess.TimeoutExpired:
            p.kill()
            codes[name] = p.wait()
    return codes


def _parameters(listener, node, names, alive, timeout=30.0):
    """
    {name: python value} of a remote node's parameters, or None if it never answered.

    None too if its process ended (alive() false).
    """
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(listener.node, node)
    if not listener.spin_until(lambda: client.services_are_ready() or not alive(), timeout) \
            or not alive():
        return None
    future = client.get_parameters(list(names))
    if not listener.spin_until(future.done, timeout):
        return None
    return {n: parameter_value_to_python(v) for n, v in zip(names, future.result().values)}


def _same(value, default):
    """
    Return whether a declared value equals its YAML default.

    Arrays come back as array('d') / lists.
    """
    if isinstance(default, list) and default and not isinstance(default[0], str):
        return len(value) == len(default) and np.allclose(np.asarray(value, float), default)
    return (list(value) if isinstance(default, list) else value) == default


def test_every_node_runs_renamed_in_a_namespace_with_its_defaults(tmp_path):
    _, env = installed_graph('sim.launch.yaml')
    # The planner plans a quick DLS circle (a ROS argument overrides one default); the others
    # run as they are.
    extra = {'planner': ['-p', 'method:=dls']}
    procs, logs = {}, {}
    for pkg, exe in NODES:
        logs[exe] = open(tmp_path / f'{exe}.log', 'w')
        procs[exe] = _start(pkg, exe, ['-r', f'__node:=other_{exe}', '-r', '__ns:=/rig2',
                                       *extra.get(exe, [])], env, str(tmp_path), logs[exe])
    listener = Listener(int(env['ROS_DOMAIN_ID']), {}, name='rename_listener')

    def log_tails():
        return {e: (tmp_path / f'{e}.log').read_text()[-1500:] for e in procs}

    try:
        for pkg, exe in NODES:
            expected = _defaults(pkg, exe)
            if exe == 'planner':
                expected['method'] = 'dls'
            got = _parameters(listener, f'/rig2/other_{exe}', list(expected),
                              lambda: procs[exe].poll() is None)
            assert got is not None, (exe, {e: p.poll() for e, p in procs.items()}, log_tails())
            wrong = {n: (got[n], v) for n, v in expected.items() if not _same(got[n], v)}
            assert not wrong, (exe, wrong)
        graph = set(listener.node.get_node_names_and_namespaces())
        assert {(f'other_{exe}', '/rig2') for _, exe in NODES} <= graph, graph
    finally:
        listener.close()
        codes = _stop(procs)
        for f in logs.values():
            f.close()
    assert set(codes.values()) == {0}, (codes, log_tails())


def test_two_controllers_side_by_side_in_two_namespaces(tmp_path):
    """
    /left/controller and /right/controller: each its own topics, both the package's defaults.

    A parameters file section for /left/controller reaches only that one.
    """
    from sensor_msgs.msg import JointState
    _, env = installed_graph('sim.launch.yaml')
    params = write_yaml(str(tmp_path / 'left.yaml'),
                        {'/left/controller': {'ros__parameters': {'law': 'ctc'}}})
    procs, logs = {}, {}
    for ns in ('left', 'right'):
        logs[ns] = open(tmp_path / f'{ns}.log', 'w')
        procs[ns] = _start('pma_control', 'controller',
                           ['-r', f'__ns:=/{ns}', '--params-file', params], env, str(tmp_path),
                           logs[ns])
    topics = {f'/{ns}/pma/pressure_command': JointState for ns in procs}
    listener = Listener(int(env['ROS_DOMAIN_ID']), topics, name='two_controllers')
    defaults = _defaults('pma_control', 'controller')
    try:
        # Before a reference each holds the pretension on its own command topic.
        assert listener.spin_until(lambda: all(len(m) >= 5 for m in listener.msgs.values()),
                                   30.0), {ns: (tmp_path / f'{ns}.log').read_text()[-1500:]
                                           for ns in procs}
        for ns in procs:
            topic = f'/{ns}/pma/pressure_command'
            assert listener.node.count_publishers(topic) == 1, topic
            got = _parameters(listener, f'/{ns}/controller', ['law', 'kp', 'ki', 'rate_hz'],
                              lambda: procs[ns].poll() is None)
            assert got['law'] == ('ctc' if ns == 'left' else defaults['law']), (ns, got)
            for name in ('kp', 'ki', 'rate_hz'):
                assert _same(got[name], defaults[name]), (ns, name, got[name])
        assert listener.node.count_publishers('/pma/pressure_command') == 0
        # Their diagnostics on the shared /diagnostics tell them apart.
        assert listener.spin_until(lambda: {st.hardware_id for _, st in
                                            listener.diagnostics_history} >= {
            '/left/controller', '/right/controller'}, 10.0)
    finally:
        listener.close()
        codes = _stop(procs)
        for f in logs.values():
            f.close()
    assert codes == {'left': 0, 'right': 0}, codes
