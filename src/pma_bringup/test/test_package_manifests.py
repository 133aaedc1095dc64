"""
Every package.xml declares what its Python code imports, as rosdep keys.

So `rosdep install --from-paths src` on a ROS 2 install brings what the code needs. And the
requirements files split as the README's real-install recipe uses them (no ROS wheel in
requirements.txt, pip on a ROS install only for what no rosdep key gives).

One table maps a module to its key (MODULE_KEYS); ROS packages and messages are their own keys.
The standard library is exempt, and so are a package's own modules and its test helpers.
"""

import ast
import os
import re
import sys
import xml.etree.ElementTree as ET

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(
    os.path.abspath(__file__)))))
SRC = os.path.join(ROOT, 'src')
PACKAGES = sorted(d for d in os.listdir(SRC)
                  if os.path.isfile(os.path.join(SRC, d, 'package.xml')))

#: ROS packages imported from Python (their rosdep key is the package name)
ROS_PACKAGES = {'rclpy', 'ament_index_python', 'rcl_interfaces', 'builtin_interfaces',
                'std_msgs', 'std_srvs', 'sensor_msgs', 'geometry_msgs', 'trajectory_msgs',
                'visualization_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'lifecycle_msgs',
                'launch', 'launch_ros'}
#: Third-party module -> rosdep key; None: no key exists, pip installs it on a ROS install
#: (requirements-on-ros.txt). Keys checked against ros/rosdistro (rosdep/*.yaml and
#: jazzy/distribution.yaml, 2026-08): an unknown key makes `rosdep install` fail as a whole.
MODULE_KEYS = {
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
    'matplotlib': 'python3-matplotlib', 'serial': 'python3-serial',
    'pymodbus': 'python3-pymodbus', 'tqdm': 'python3-tqdm', 'pytest': 'python3-pytest',
    'hypothesis': 'python3-hypothesis',
    # released for Jazzy as ROS packages (ros-jazzy-pinocchio 4.1.0, ros-jazzy-proxsuite)
    'pinocchio': 'pinocchio', 'proxsuite': 'proxsuite',
    # keys that rosdep installs with pip
    'mujoco': 'python3-mujoco-pip', 'rosbags': 'python3-rosbags-pip',
    'yourdfpy': 'python3-yourdfpy-pip', 'mcap_ros2': 'mcap-ros2-support',
    'control': 'python-control-pip',
    'mcap': 'mcap-ros2-support',                 # mcap-ros2-support requires it
    # no key
    'skfuzzy': None, 'dask': None,
}
#: Their PyPI names, where pip installs them on a ROS install
PIP_NAMES = {'skfuzzy': 'scikit-fuzzy', 'mujoco': 'mujoco', 'rosbags': 'rosbags',
             'yourdfpy': 'yourdfpy', 'mcap_ros2': 'mcap-ros2-support', 'mcap': 'mcap',
             'dask': 'dask', 'control': 'control'}
#: Keys declared for what no import shows: launch files, executables, test runner plugins,
#: the linter test_lint.py runs (`python -m ruff`; pinned in requirements-on-ros.txt)
OTHER_KEYS = {'launch_yaml', 'liburdfdom-tools', 'python3-pytest-timeout', 'python3-ruff-pip'}
#: A message or service type named in a string (recorder topics, typestores)
TYPE_NAME = re.compile(r'^([a-z][a-z0-9_]*)/(msg|srv|action)/[A-Z]\w*$')
#: A manifest known to lack something: {package: what}, each an expected failure (strict)
KNOWN_GAPS = {}


def _manifest(pkg):
    """(exec keys, test keys) of a package.xml; depend counts as both."""
    root = ET.parse(os.path.join(SRC, pkg, 'package.xml')).getroot()
    keys = lambda *tags: {e.text.strip() for t in tags for e in root.iter(t)}  # noqa: E731
    run = keys('depend', 'exec_depend', 'build_export_depend')
    return run, run | keys('test_depend', 'build_depend')


def _python_files(pkg):
    for base, dirs, files in os.walk(os.path.join(SRC, pkg)):
        dirs[:] = [d for d in dirs if d not in ('build', 'install', '__pycache__')]
        for f in files:
            if f.endswith('.py') and not (base == os.path.join(SRC, pkg) and f == 'setup.py'):
                yield os.path.join(base, f)


def _local_modules(pkg):
    """Return the package's own Python package and the modules of its test directory."""
    test_dir = os.path.join(SRC, pkg, 'test')
    helpers = {f[:-3] for f in os.listdir(test_dir) if f.endswith('.py')} \
        if os.path.isdir(test_dir) else set()
    return {pkg} | helpers


def _needs(path):
    """Top-level modules imported by a file, and ROS packages named in type strings."""
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split('.')[0], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split('.')[0], node.lineno
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            m = TYPE_NAME.match(node.value)
            if m:
                yield m.group(1), node.lineno


def _key(module):
    if module in ROS_PACKAGES or module.startswith('pma_'):
        return module
    if module not in MODULE_KEYS:
        raise AssertionError(f'third-party module {module!r}: add it to MODULE_KEYS with its '
                             'rosdep key (or None and a pin in requirements-on-ros.txt)')
    return MODULE_KEYS[module]


def _pins(name):
    pins = {}
    with open(os.path.join(ROOT, name), encoding='utf-8') as f:
        for line in f:
            line = line.split('#')[0].strip()
            if line:
                req, _, version = line.partition('==')
                pins[re.sub(r'\[.*\]', '', req).lower()] = version
    return pins


def _packages(check_gaps=True):
    return [pytest.param(p, marks=pytest.mark.xfail(reason=KNOWN_GAPS[p], strict=True))
            if check_gaps and p in KNOWN_GAPS else p for p in PACKAGES]


@pytest.mark.parametrize('pkg', _packages())
def test_every_import_is_declared(pkg):
    run, test = _manifest(pkg)
    local = _local_modules(pkg)
    missing = {}                                 # tag -> the first file that needs it
    for path in sorted(_python_files(pkg)):
        in_test = os.sep + 'test' + os.sep in path
        for module, line in _needs(path):
            if module in sys.stdlib_module_names or module in local:
                continue
            key = _key(module)
            if key is None:
                continue                         # pip only: test_requirements_split
            if key not in (test if in_test else run):
                tag = f"<{'test' if in_test else 'exec'}_depend>{key}"
                missing.setdefault(tag, f'{os.path.relpath(path, SRC)}:{line} ({module})')
    assert not missing, '\n'.join(f'{tag} for {where}' for tag, where in missing.items())


@pytest.mark.parametrize('pkg', _packages())
def test_every_declared_key_is_a_known_rosdep_key(pkg):
    known = ROS_PACKAGES | set(PACKAGES) | OTHER_KEYS | {k for k in MODULE_KEYS.values() if k}
    _, declared = _manifest(pkg)
    assert declared <= known, f'unknown keys (rosdep install would fail): ' \
                              f'{sorted(declared - known)}'


def test_requirements_split():
    wheels, pinned, on_ros = (_pins(f) for f in ('requirements-ros-wheels.txt',
                                                 'requirements.txt', 'requirements-on-ros.txt'))
    # ROS wheels only in their own file, installed only on a machine without ROS (`make`)
    assert wheels and all(n.startswith('ros-jazzy-') for n in wheels), wheels
    assert not [n for n in pinned if n.startswith('ros-')], pinned
    for name, pins in (('requirements-ros-wheels.txt', wheels), ('requirements.txt', pinned),
                       ('requirements-on-ros.txt', on_ros)):
        assert all(re.fullmatch(r'\d[\w.]*', v) for v in pins.values()), (name, pins)
    # what pip adds on a ROS install: the same pins, and nothing apt provides
    assert {n: v for n, v in on_ros.items() if pinned.get(n) != v} == {}
    from_apt = {'numpy', 'scipy', 'pyyaml', 'matplotlib', 'pin', 'proxsuite', 'pyserial',
                'pymodbus', 'tqdm', 'pytest', 'hypothesis'}
    assert not from_apt & set(on_ros), from_apt & set(on_ros)
    pip_only = {PIP_NAMES[m] for m, k in MODULE_KEYS.items() if k is None or k.endswith('-pip')
                or k == 'mcap-ros2-support'}
    assert pip_only <= set(on_ros), sorted(pip_only - set(on_ros))
    assert pip_only <= set(pinned), sorted(pip_only - set(pinned))
