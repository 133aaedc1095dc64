"""
The runner starts real processes: stand-ins and the installed description_publisher.

The stand-ins: executables installed in a temporary ament prefix (found the way `ros2 run`
finds them).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

from conftest import python_path_env
from pma_bringup.launch_file import LaunchFileError
from pma_bringup.launch_runner import LaunchRunner
import pytest

STUB = r'''#!{python}
"""A stand-in node: logs its argv and the signals it gets; behaviour from -p mode:=..."""
import os, signal, sys, time
argv = sys.argv[1:]
params, name = {{}}, "unnamed"
for i, a in enumerate(argv[:-1]):
    if a == "-p":
        k, v = argv[i + 1].split(":=", 1)
        params[k] = v
    if a == "-r" and argv[i + 1].startswith("__node:="):
        name = argv[i + 1].split(":=", 1)[1]
log = open(os.path.join(os.environ["STUB_OUT"], name + ".log"), "a")
def note(text):
    log.write(text + "\n")
    log.flush()
note("argv " + repr(sys.argv))
mode = params.get("mode", "spin")
def on_signal(signum, frame):
    note("signal " + signal.Signals(signum).name)
    if mode == "stubborn" or (mode == "ignore_int" and signum == signal.SIGINT):
        return
    sys.exit(0)
signal.signal(signal.SIGINT, on_signal)
signal.signal(signal.SIGTERM, on_signal)
# the pid line says the handlers are in place: a signal before them would kill it unlogged
note("pid %d" % os.getpid())
print("hello from " + name, flush=True)
if mode.startswith("exit"):
    _, code, delay = mode.split(":")
    time.sleep(float(delay))
    sys.exit(int(code))
while True:
    time.sleep(0.02)
'''


@pytest.fixture
def prefix(tmp_path, monkeypatch):
    """Make an ament prefix with package stub_pkg (executable `stub`) and a launch dir."""
    root = tmp_path / 'prefix'
    (root / 'share/ament_index/resource_index/packages').mkdir(parents=True)
    (root / 'share/ament_index/resource_index/packages/stub_pkg').write_text('')
    (root / 'share/stub_pkg/launch').mkdir(parents=True)
    (root / 'share/stub_pkg/config').mkdir(parents=True)
    (root / 'share/stub_pkg/config/p.yaml').write_text('/**:\n  ros__parameters: {x: 1}\n')
    exe = root / 'lib/stub_pkg/stub'
    exe.parent.mkdir(parents=True)
    exe.write_text(STUB.format(python=sys.executable))
    exe.chmod(0o755)
    out = tmp_path / 'out'
    out.mkdir()
    monkeypatch.setenv('AMENT_PREFIX_PATH',
                       f"{root}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}")
    monkeypatch.setenv('STUB_OUT', str(out))
    return root, out


def launch_file(prefix, nodes: str, name='t.launch.yaml'):
    root, _ = prefix
    path = root / 'share/stub_pkg/launch' / name
    path.write_text('launch:\n- arg: {name: tail_mode, default: spin}\n'
                    + textwrap.dedent(nodes))
    return str(path)


def node(name, mode='spin', extra=''):
    return (f'- node:\n    pkg: stub_pkg\n    exec: stub\n    name: {name}\n'
            f'    param: [{{name: mode, value: \"{mode}\"}}]\n{extra}')


def stub_log(prefix, name):
    path = prefix[1] / f'{name}.log'
    return path.read_text() if path.exists() else ''


def wait_for(cond, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return False


def quiet_runner(*a, **kw):
    lines = []
    kw.setdefault('echo', lines.append)
    r = LaunchRunner(*a, **kw)
    r.lines = lines
    return r


def test_starts_each_node_as_ros2_run_would(prefix):
    root, _ = prefix
    f = launch_file(prefix, """
        - node:
            pkg: stub_pkg
            exec: stub
            name: alpha
            namespace: ns
            remap: [{from: a, to: b}]
            param:
            - from: "$(find-pkg-share stub_pkg)/config/p.yaml"
            - {name: mode, value: spin}
        """)
    r = quiet_runner(f)
    r.start()
    assert wait_for(lambda: 'pid' in stub_log(prefix, 'alpha'))
    argv = eval(stub_log(prefix, 'alpha').splitlines()[0][5:])
    assert argv == [str(root / 'lib/stub_pkg/stub'), '--ros-args', '-r', '__node:=alpha',
                    '-r', '__ns:=/ns', '-r', 'a:=b', '--params-file',
                    str(root / 'share/stub_pkg/config/p.yaml'), '-p', 'mode:=spin']
    assert r.alive() == {'ns/alpha': True}
    assert wait_for(lambda: '[ns/alpha] hello from alpha' in r.lines)
    assert r.stop() == 0
    assert 'signal SIGINT' in stub_log(prefix, 'alpha')
    assert r.alive() == {'ns/alpha': False} and r.failures == []


def test_on_exit_shutdown_with_code_0_ends_the_launch_normally(prefix):
    f = launch_file(prefix, node('a') + node('b') + node('sim', 'exit:0:0.3',
                                                          '    on_exit: shutdown\n'))
    r = quiet_runner(f).start()
    assert r.wait(10.0)
    assert r.returncode == 0 and r.failures == []
    assert r.shutdown_reason == "'sim' exited (exit code 0)"
    for name in 'ab':
        assert 'signal SIGINT' in stub_log(prefix, name)


def test_on_exit_shutdown_with_failure_fails_the_launch(prefix, capfd):
    f = launch_file(prefix, node('a') + node('sim', 'exit:4:0.2', '    on_exit: shutdown\n'))
    r = quiet_runner(f).start()
    assert r.wait(10.0) and r.returncode == 1
    assert [(x.name, x.code) for x in r.failures] == [('sim', 4)]
    assert "node 'sim' exited unexpectedly: exit code 4" in capfd.readouterr().err


def test_a_dead_node_is_reported_and_the_others_keep_running(prefix, capfd):
    f = launch_file(prefix, node('a') + node('controller', 'exit:3:0.2') + node('sim'))
    r = quiet_runner(f).start()
    assert wait_for(lambda: r.failures)
    assert [(x.name, x.code, x.during_shutdown) for x in r.failures] == [('controller', 3, False)]
    err = capfd.readouterr().err
    assert "node 'controller' exited unexpectedly: exit code 3" in err
    time.sleep(0.2)
    assert r.alive() == {'a': True, 'controller': False, 'sim': True}
    assert r.stop() == 1


def test_sigkilled_node_is_named_and_can_be_restarted(prefix, capfd):
    # fault injection does not end the launch, even for an on_exit: shutdown node
    f = launch_file(prefix, node('a') + node('sim', extra='    on_exit: shutdown\n'))
    r = quiet_runner(f).start()
    assert wait_for(lambda: 'pid' in stub_log(prefix, 'sim'))
    old = r.pids()['sim']
    r.kill('sim')
    assert wait_for(lambda: r.failures)
    assert "node 'sim' exited unexpectedly: killed by SIGKILL (-9)" in capfd.readouterr().err
    assert r.alive() == {'a': True, 'sim': False} and not r.finished
    r.restart('sim')
    assert r.alive()['sim'] and r.pids()['sim'] != old
    assert r.stop() == 1  # the death is still reported


def test_shutdown_on_death(prefix):
    f = launch_file(prefix, node('a') + node('b', 'exit:2:0.2'))
    r = quiet_runner(f, shutdown_on_death=True).start()
    assert r.wait(10.0) and r.returncode == 1
    assert 'signal SIGINT' in stub_log(prefix, 'a')


def test_run_with_a_timeout_stops_and_fails(prefix):
    f = launch_file(prefix, node('a') + node('b', 'exit:0:0.1'))
    r = quiet_runner(f)
    assert r.run(timeout=0.5) == 1 and r.timed_out
    assert r.alive() == {'a': False, 'b': False} and 'signal SIGINT' in stub_log(prefix, 'a')
    f = launch_file(prefix, node('sim', 'exit:0:0.2', '    on_exit: shutdown\n') + node('a'),
                    name='u.launch.yaml')
    r = quiet_runner(f)
    assert r.run(timeout=10.0) == 0 and not r.timed_out


def test_escalates_to_sigterm_then_sigkill(prefix):
    f = launch_file(prefix, node('polite') + node('deaf', 'ignore_int') + node('rock',
                                                                            'stubborn'))
    r = quiet_runner(f, sigterm_timeout=0.4, sigkill_timeout=0.4).start()
    assert wait_for(lambda: all('pid' in stub_log(prefix, n) for n in ('polite', 'deaf',
                                                                        'rock')))
    t0 = time.monotonic()
    assert r.stop() == 0
    assert 0.75 < time.monotonic() - t0 < 3.0
    assert stub_log(prefix, 'polite').count('signal') == 1
    assert 'signal SIGINT' in stub_log(prefix, 'deaf') and \
        'signal SIGTERM' in stub_log(prefix, 'deaf')
    assert 'signal SIGTERM' in stub_log(prefix, 'rock')
    assert r.process('rock').returncode == -signal.SIGKILL
    assert r.escalated == ['deaf', 'rock']


def test_unknown_executable_is_a_clear_error(prefix):
    f = launch_file(prefix, '- node: {pkg: stub_pkg, exec: nope, name: x}\n')
    with pytest.raises(LaunchFileError, match="executable 'nope' of package 'stub_pkg' not "
                                              "found"):
        quiet_runner(f).start()
    f = launch_file(prefix, '- node: {pkg: no_such_pkg, exec: nope}\n')
    with pytest.raises(LaunchFileError, match="package 'no_such_pkg' not found"):
        quiet_runner(f).start()


def _cli(prefix, *args):
    env = python_path_env(os.environ)
    return subprocess.Popen([sys.executable, '-m', 'pma_bringup.launch_runner', *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_cli_forwards_signals_and_exits_0(prefix, sig):
    launch_file(prefix, node('a') + node('b'))
    p = _cli(prefix, 'stub_pkg', 't.launch.yaml')
    assert wait_for(lambda: all('pid' in stub_log(prefix, n) for n in 'ab'))
    p.send_signal(sig)
    out, err = p.communicate(timeout=15)
    assert p.returncode == 0, err
    for n in 'ab':
        assert f'signal {signal.Signals(sig).name}' in stub_log(prefix, n)
    assert '[a] hello from a' in out


def test_cli_exit_code_and_message_when_a_node_dies(prefix):
    launch_file(prefix, node('a') + node('plant', 'exit:7:0.2', '    on_exit: shutdown\n'))
    p = _cli(prefix, 'stub_pkg', 't.launch.yaml')
    out, err = p.communicate(timeout=15)
    assert p.returncode == 1
    assert "node 'plant' exited unexpectedly: exit code 7" in err
    p = _cli(prefix, 'stub_pkg', 't.launch.yaml', 'oops:=1')
    out, err = p.communicate(timeout=15)
    assert p.returncode == 2 and "unknown launch argument 'oops'" in err


def test_nodes_do_not_outlive_a_sigkilled_runner(prefix):
    launch_file(prefix, node('a') + node('b'))
    p = _cli(prefix, 'stub_pkg', 't.launch.yaml')
    assert wait_for(lambda: all('pid' in stub_log(prefix, n) for n in 'ab'))
    pids = [int(stub_log(prefix, n).split('pid ')[1].split()[0]) for n in 'ab']
    p.kill()
    p.communicate(timeout=5)

    def gone(pid):
        try:
            os.kill(pid, 0)
            return False
        except ProcessLookupError:
            return True
    assert wait_for(lambda: all(gone(x) for x in pids), 5.0)
    for n in 'ab':
        assert 'signal SIGTERM' in stub_log(prefix, n)


def test_runs_the_real_description_publisher(tmp_path):
    """A real rclpy node from the installed workspace: starts, publishes, stops cleanly."""
    pytest.importorskip('rclpy')
    from conftest import installed_env
    from pma_bringup.launch_runner import executable_path
    env = installed_env(['pma_ros', 'pma_description'])
    try:
        executable_path('pma_ros', 'description_publisher')
    except LaunchFileError:
        env = None
    if env is None:
        pytest.skip('pma_ros is not installed (colcon build)')
    f = tmp_path / 'd.launch.yaml'
    f.write_text('launch:\n- node: {pkg: pma_ros, exec: description_publisher, '
                 'name: description_publisher, output: screen}\n')
    r = quiet_runner(str(f), env=env)
    r.start()
    assert wait_for(lambda: any('published robot_description' in x for x in r.lines), 20)
    assert r.stop() == 0
    assert r.process('description_publisher').returncode == 0
