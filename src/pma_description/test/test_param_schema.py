"""
The parameter schemas: their format, the contracts made of them, and the generated files.

Each node's schema (src/<pkg>/<pkg>/<node>_parameters.yaml) is the one source of its
parameters; config/<node>.yaml and the README's parameter tables are generated from them and
must not be stale.
"""

from pathlib import Path
import shutil

from pma_description import JOINT_NAMES
from pma_description.nested import flatten
from pma_description.param_schema import (
    generated_files,
    load_file_values,
    main,
    parse_schema,
    README_BEGIN,
    README_END,
    SchemaError,
    source_schemas,
    stale_files,
)
from pma_description.param_spec import check_param
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[3]
NODES = {'controller', 'planner', 'mujoco_sim', 'bridge', 'description_publisher', 'recorder'}

SCHEMA = """
node:
  law:
    type: string
    default_value: fuzzy
    description: The law
    validation:
      one_of<>: [[ctc, fuzzy]]
  kp:
    type: double_array
    default_value: [1.0, 1.0, 1.0, 1.0, 1.0, 2.0]
    description: Gain per joint
    per_element: joint
    validation:
      element_bounds<>: [0.0, 10.0]
  group:
    rate_hz:
      type: double
      default_value: 5
      description: A rate
      read_only: true
      validation:
        bounds<>: [1.0, 100.0]
    count:
      type: int
      default_value: 3
      description: A count
    enabled:
      type: bool
      default_value: false
      description: A switch
"""


def _schema(text=SCHEMA):
    return parse_schema(yaml.safe_load(text), 'pkg', 'pkg/node_parameters.yaml')


def test_a_schema_gives_dotted_names_contracts_and_defaults():
    s = _schema()
    assert s.node == 'node'
    assert [p.name for p in s.parameters] == ['law', 'kp', 'group.rate_hz', 'group.count',
                                              'group.enabled']
    assert s.defaults() == {'law': 'fuzzy', 'kp': [1.0] * 5 + [2.0], 'group.rate_hz': 5.0,
                            'group.count': 3, 'group.enabled': False}
    assert isinstance(s.defaults()['group.rate_hz'], float)       # a double written as 5
    kp = s.spec('kp')
    assert kp.elements == tuple(JOINT_NAMES) and kp.element == 'joint'
    assert kp.range == (0.0, 10.0)
    assert s.spec('law').choices == ('ctc', 'fuzzy')
    assert s.spec('group.rate_hz').read_only and not s.spec('law').read_only


@pytest.mark.parametrize('name, value, match', [
    ('law', 'pid', 'must be one of'),
    ('kp', [1.0] * 5, 'needs 6 values, one per joint'),
    ('kp', [1.0] * 5 + [11.0], r'value 5 \(humerus_z\) = 11.0 is out of range'),
    ('kp', 1.0, 'must be a list'),
    ('group.rate_hz', 0.5, r'out of range \[1.0, 100.0\]'),
    ('group.rate_hz', float('nan'), 'out of range'),
    ('group.rate_hz', 'fast', 'must be a number'),
    ('group.count', 2.5, 'must be an integer'),
    ('group.count', True, 'must be an integer'),
    ('group.enabled', 1, 'must be true or false'),
    ('law', 3, 'must be a string'),
])
def test_a_value_the_schema_refuses_is_named(name, value, match):
    s = _schema()
    with pytest.raises(ValueError, match=match):
        check_param(s.spec(name), value)
    with pytest.raises(ValueError, match=match):
        s.check({**s.defaults(), name: value})


def test_check_wants_every_parameter_and_nothing_else():
    s = _schema()
    assert s.check(s.defaults()) == s.defaults()
    with pytest.raises(ValueError, match="unknown parameter 'group.typo'"):
        s.check({**s.defaults(), 'group.typo': 1})
    values = s.defaults()
    del values['group.enabled']
    with pytest.raises(ValueError, match="no value for parameter 'group.enabled'"):
        s.check(values)


@pytest.mark.parametrize('change, match', [
    (('type: bool', 'type: boolean'), "type 'boolean' is not one of"),
    (('description: A count', 'description: ""'), "'group.count': no description"),
    (('default_value: 3', 'default_value: 300\n      validation:\n        bounds<>: [0, 10]'),
     r"'group.count': default_value: .* out of range"),
    (('per_element: joint', 'per_element: finger'), 'per_element'),
    (('element_bounds<>', 'bounds<>'), 'bounds<> is for scalars'),
    (('read_only: true', 'readonly: true'), r"unknown keys \['readonly'\]"),
    (('one_of<>', 'in_set<>'), 'unknown validation'),
    (('default_value: false', 'default_value: 0'),
     "'group.enabled': default_value: .* true or false"),
    (('enabled:', 'on:'), "key True under 'group.' is not a name"),
])
def test_a_broken_schema_is_refused_naming_the_parameter(change, match):
    old, new = change
    assert old in SCHEMA
    with pytest.raises(SchemaError, match=match):
        _schema(SCHEMA.replace(old, new, 1))


def test_the_defaults_file_is_a_parameters_file_of_the_defaults():
    s = _schema()
    data = yaml.safe_load(s.defaults_yaml())
    assert list(data) == ['node']
    assert flatten(data['node']['ros__parameters']) == s.defaults()
    assert 'pkg/node_parameters.yaml' in s.defaults_yaml()


def test_a_parameters_file_is_checked_against_the_schema(tmp_path):
    s = _schema()
    path = tmp_path / 'over.yaml'
    path.write_text('/**:\n  ros__parameters:\n    group: {count: 7}\n')
    assert load_file_values(s, str(path)) == {'group.count': 7}
    path.write_text('node:\n  ros__parameters:\n    group: {count: 7.5}\n')
    with pytest.raises(ValueError, match='must be an integer'):
        load_file_values(s, str(path))
    path.write_text('other:\n  ros__parameters:\n    law: ctc\n')
    with pytest.raises(ValueError, match="no 'node: ros__parameters' section"):
        load_file_values(s, str(path))


def test_the_markdown_table_has_a_row_per_parameter():
    table = _schema().markdown()
    for name in ('law', 'kp', 'group.rate_hz', 'group.count', 'group.enabled'):
        assert f'| `{name}` |' in table
    assert '[1 x5' not in table and '[1, 1, 1, 1, 1, 2]' in table
    assert 'double (read-only)' in table and 'one per joint (6); [0, 10]' in table


# ----------------------------------------------------------------------- the project's schemas
def test_every_node_has_a_schema():
    assert {s.node for _, s in source_schemas(ROOT)} == NODES


def test_no_generated_file_is_stale():
    stale = stale_files(ROOT)
    assert not stale, ('stale generated files (run `python3 -m pma_description.param_schema '
                       f'--write` from the workspace root): {[str(p) for p in stale]}')


def test_a_schema_change_makes_its_files_stale_and_write_mends_them(tmp_path):
    copy = tmp_path / 'ws'
    shutil.copytree(ROOT / 'src', copy / 'src',
                    ignore=shutil.ignore_patterns('test', '.hypothesis', '__pycache__'))
    shutil.copy(ROOT / 'README.md', copy / 'README.md')
    assert stale_files(copy) == []
    schema = copy / 'src/pma_control/pma_control/controller_parameters.yaml'
    text = schema.read_text()
    assert 'default_value: 500.0' in text
    schema.write_text(text.replace('default_value: 500.0', 'default_value: 250.0', 1))
    assert sorted(p.name for p in stale_files(copy)) == ['README.md', 'controller.yaml']
    assert main(['--root', str(copy), '--check']) == 1
    assert main(['--root', str(copy), '--write']) == 0
    assert stale_files(copy) == []
    assert 'rate_hz: 250.0' in (copy / 'src/pma_control/config/controller.yaml').read_text()


def test_the_readme_block_is_required(tmp_path):
    copy = tmp_path / 'ws'
    shutil.copytree(ROOT / 'src', copy / 'src',
                    ignore=shutil.ignore_patterns('test', '.hypothesis', '__pycache__'))
    text = (ROOT / 'README.md').read_text()
    assert README_BEGIN in text and README_END in text
    (copy / 'README.md').write_text(text.replace(README_END, ''))
    with pytest.raises(SchemaError, match='no .* block'):
        generated_files(copy)
