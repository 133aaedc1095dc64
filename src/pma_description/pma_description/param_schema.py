"""
One parameter schema per node: the single source of its parameters' contracts and defaults.

A schema is a YAML file in the model of generate_parameter_library's: the node's default name,
then one entry per parameter (nested maps make dotted names, `approach.gain_scale`):

    controller:
      kp:
        type: double_array
        default_value: [800.0, 800.0, 800.0, 800.0, 800.0, 800.0]
        description: Proportional gain per joint (1/s^2)
        read_only: false
        per_element: joint            # this project's: one value per joint, in JOINT_NAMES order
        validation:
          element_bounds<>: [0.0, 1.0e+5]

Types: bool, int, double, string and their arrays (`double_array`, ...). Validation:
`bounds<>` [lo, hi] (scalars), `element_bounds<>` [lo, hi] (arrays), `one_of<>` [[a, b]],
`fixed_size<>` [n]. `per_element` names an array's elements by a shared, documented order:
`joint` and `axis` (JOINT_NAMES), `muscle` (the shoulder model's muscles, known at run time),
`euler_xyz` (x, y, z).

From a schema come the ParamSpecs a node declares (pma_ros.ros_common.declare_parameters) and
offline tools check files against, the defaults, the node's defaults file config/<node>.yaml and
its table in the README (both generated: `python3 -m pma_description.param_schema --write`; a
test fails when either is stale). No rclpy import.
"""

import argparse
from dataclasses import dataclass
import importlib.resources
from pathlib import Path
import sys
import textwrap
from typing import Dict, List, Optional, Sequence, Tuple

import yaml

from .nested import flatten
from .param_spec import check_param, ParamSpec
from .params import JOINT_NAMES

SCALAR_TYPES = ('bool', 'int', 'double', 'string')
TYPES = SCALAR_TYPES + tuple(t + '_array' for t in SCALAR_TYPES)
#: per_element -> (what one element is, the element names; None: known at run time)
PER_ELEMENT = {'joint': ('joint', tuple(JOINT_NAMES)),
               'axis': ('ball-joint body axis', tuple(JOINT_NAMES)),
               'muscle': ('muscle', None),
               'euler_xyz': ('X-Y-Z Euler angle (rad)', ('x', 'y', 'z'))}
_KEYS = {'type', 'default_value', 'description', 'read_only', 'validation', 'per_element'}
_VALIDATORS = {'bounds<>', 'element_bounds<>', 'one_of<>', 'fixed_size<>'}
SCHEMA_SUFFIX = '_parameters.yaml'


class SchemaError(ValueError):
    """A schema file that breaks the format; the message names the file and the parameter."""


@dataclass(frozen=True)
class Parameter:
    spec: ParamSpec
    type: str                      # noqa: A003 - generate_parameter_library's key
    default: object
    per_element: Optional[str] = None

    @property
    def name(self) -> str:
        return self.spec.name


@dataclass(frozen=True)
class Schema:
    node: str                      # the node's default name
    package: str
    parameters: Tuple[Parameter, ...]
    source: str = ''

    def specs(self) -> List[ParamSpec]:
        return [p.spec for p in self.parameters]

    def spec(self, name: str) -> ParamSpec:
        for p in self.parameters:
            if p.name == name:
                return p.spec
        raise KeyError(f"{self.node}: no parameter '{name}'")

    def defaults(self) -> Dict[str, object]:
        """Return the flat defaults (dotted names), lists copied."""
        return {p.name: list(p.default) if isinstance(p.default, list) else p.default
                for p in self.parameters}

    def check(self, values: dict) -> dict:
        """
        Return flat values checked against the schema: every parameter, nothing unknown.

        Raises ValueError naming the first unknown, missing or invalid parameter.
        """
        names = [p.name for p in self.parameters]
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise ValueError(f"{self.node}: unknown parameter '{unknown[0]}'")
        missing = [n for n in names if n not in values]
        if missing:
            raise ValueError(f"{self.node}: no value for parameter '{missing[0]}'")
        for p in self.parameters:
            check_param(p.spec, values[p.name])
        return values

    def defaults_yaml(self) -> str:
        """Return config/<node>.yaml: the defaults as a ROS parameters file, described."""
        lines = [f'# Defaults of the `{self.node}` node ({self.package}).',
                 f'# Generated from {self.package}/{self.node}{SCHEMA_SUFFIX} by',
                 '# `python3 -m pma_description.param_schema --write`: edit the schema, not this '
                 'file.',
                 '# A parameters file: copy it to override any of them (--params-file).',
                 f'{self.node}:', '  ros__parameters:']
        open_groups: List[str] = []
        for p in self.parameters:
            *groups, leaf = p.name.split('.')
            common = 0
            while common < min(len(groups), len(open_groups)) and \
                    groups[common] == open_groups[common]:
                common += 1
            for depth in range(common, len(groups)):
                lines.append('    ' + '  ' * depth + groups[depth] + ':')
            open_groups = groups
            indent = '    ' + '  ' * len(groups)
            lines += textwrap.wrap(p.spec.description, 99, initial_indent=indent + '# ',
                                   subsequent_indent=indent + '# ')
            lines.append(f'{indent}{leaf}: {_yaml_value(p.default)}')
        return '\n'.join(lines) + '\n'

    def markdown(self) -> str:
        """Return the node's parameter table (markdown), as the README shows it."""
        rows = [f'#### `{self.node}` ({self.package})', '',
                '| parameter | type | default | constraints | description |',
                '|---|---|---|---|---|']
        for p in self.parameters:
            s = p.spec
            flags = ' (read-only)' if s.read_only else ''
            rows.append(f'| `{s.name}` | {p.type}{flags} | {_show(p.default)} | '
                        f'{_constraints(p)} | {_cell(s.description)} |')
        return '\n'.join(rows) + '\n'


def _yaml_value(value) -> str:
    text = yaml.safe_dump(value, default_flow_style=True, width=10 ** 6).strip()
    return text[:-len('...')].strip() if text.endswith('...') else text


def _show(value) -> str:
    if isinstance(value, list):
        if value and all(v == value[0] for v in value) and len(value) > 1:
            return f'[{_show(value[0])} x{len(value)}]'
        return '[' + ', '.join(_show(v) for v in value) + ']'
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, str):
        return f'"{value}"' if value == '' else f'`{value}`'
    return _num(value) if isinstance(value, float) else str(value)


def _num(value) -> str:
    """Return a number as a table shows it: 1000000 and 1e-07, not 1e+06 and 1e-07."""
    if isinstance(value, int) or (float(value).is_integer() and abs(value) < 1e7):
        return str(int(value))
    return f'{value:.6g}'.replace('e+0', 'e').replace('e-0', 'e-')


def _constraints(p: Parameter) -> str:
    s = p.spec
    parts = []
    if s.choices:
        parts.append('one of ' + ', '.join(s.choices))
    if p.per_element:
        noun, names = PER_ELEMENT[p.per_element]
        parts.append(f'one per {noun}' + ('' if names is None else f' ({len(names)})'))
    elif s.elements is not None:
        parts.append(f'{len(s.elements)}: ' + ', '.join(s.elements))
    if s.range is not None:
        parts.append(f'[{_num(s.range[0])}, {_num(s.range[1])}]')
    return '; '.join(parts) or '-'


def _cell(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


# ------------------------------------------------------------------------------------ parsing
def parse_schema(data, package: str, source: str = '') -> Schema:
    """Return the Schema of a parsed schema file; raises SchemaError naming what is wrong."""
    where = source or package
    if not isinstance(data, dict) or len(data) != 1:
        raise SchemaError(f'{where}: a schema holds one top-level key, the node name')
    (node, tree), = data.items()
    if not isinstance(tree, dict) or not tree:
        raise SchemaError(f'{where}: node {node!r} has no parameters')
    params = tuple(_parameter(name, entry, where)
                   for name, entry in _leaves(tree, '', where))
    return Schema(str(node), package, params, source)


def _leaves(tree: dict, prefix: str, where: str):
    for key, value in tree.items():
        if not isinstance(key, str):
            raise SchemaError(f"{where}: key {key!r} under '{prefix or '/'}' is not a name "
                              '(YAML reads on, off, yes, no as booleans: quote it)')
        name = f'{prefix}{key}'
        if not isinstance(value, dict):
            raise SchemaError(f"{where}: '{name}' is neither a parameter nor a group")
        if 'type' in value:
            yield name, value
        else:
            yield from _leaves(value, name + '.', where)


def _parameter(name: str, entry: dict, where: str) -> Parameter:
    def fail(text):
        raise SchemaError(f"{where}: parameter '{name}': {text}")
    extra = set(entry) - _KEYS
    if extra:
        fail(f'unknown keys {sorted(extra)}')
    kind = entry['type']
    if kind not in TYPES:
        fail(f'type {kind!r} is not one of {list(TYPES)}')
    if 'default_value' not in entry:
        fail('no default_value')
    if not str(entry.get('description', '')).strip():
        fail('no description')
    validation = entry.get('validation') or {}
    bad = set(validation) - _VALIDATORS
    if bad:
        fail(f'unknown validation {sorted(bad)} (known: {sorted(_VALIDATORS)})')
    is_array = kind.endswith('_array')
    bounds = validation.get('element_bounds<>' if is_array else 'bounds<>')
    if (validation.get('bounds<>') is not None and is_array) or \
            (validation.get('element_bounds<>') is not None and not is_array):
        fail('bounds<> is for scalars, element_bounds<> for arrays')
    choices = validation.get('one_of<>')
    if choices is not None:
        choices = tuple(choices[0] if len(choices) == 1 and isinstance(choices[0], list)
                        else choices)
    per = entry.get('per_element')
    elements, noun = None, 'element'
    if per is not None:
        if not is_array or per not in PER_ELEMENT:
            fail(f"per_element {per!r}: an array's one of {sorted(PER_ELEMENT)}")
        noun, elements = PER_ELEMENT[per]
    size = validation.get('fixed_size<>')
    if size is not None:
        size = int(size[0] if isinstance(size, list) else size)
        if elements is not None and size != len(elements):
            fail(f'fixed_size<> {size} against {len(elements)} {noun}s')
        elements = elements or tuple(str(i) for i in range(size))
    if bounds is not None:
        if len(bounds) != 2 or not all(isinstance(b, (int, float)) for b in bounds):
            fail(f'bounds {bounds!r}: two numbers [lo, hi]')
        bounds = (bounds[0], bounds[1])
    spec = ParamSpec(name, ' '.join(str(entry['description']).split()), range=bounds,
                     choices=choices, read_only=bool(entry.get('read_only', False)),
                     elements=elements, element=noun, type=kind)
    default = entry['default_value']
    if kind == 'double' and isinstance(default, int) and not isinstance(default, bool):
        default = float(default)
    if kind == 'double_array' and isinstance(default, list):
        default = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                   for v in default]
    try:
        check_param(spec, default)
    except ValueError as exc:
        fail(f'default_value: {exc}')
    return Parameter(spec, kind, default, per)


# ------------------------------------------------------------------------------------ loading
def schema_path(package: str, node: str):
    """Return the schema file of a node: <package>/<node>_parameters.yaml (package data)."""
    return importlib.resources.files(package).joinpath(node + SCHEMA_SUFFIX)


def load_schema(package: str, node: str) -> Schema:
    path = schema_path(package, node)
    try:
        text = path.read_text(encoding='utf-8')
    except FileNotFoundError:
        raise SchemaError(f'no parameter schema {package}/{node}{SCHEMA_SUFFIX} '
                          f'(looked at {path})') from None
    return parse_schema(yaml.safe_load(text), package, f'{package}/{node}{SCHEMA_SUFFIX}')


def load_file_values(schema: Schema, path: str, partial: bool = True) -> dict:
    """
    Return the flat values of a ROS parameters file's section for the schema's node, checked.

    `partial`: the file may give only some parameters (an override file); else all of them.
    The section may be the node's name or `/**`.
    """
    with open(path, encoding='utf-8') as f:
        data = yaml.safe_load(f) or {}
    section = None
    for key in (schema.node, '/' + schema.node, '/**'):
        if isinstance(data, dict) and key in data:
            section = data[key]
            break
    if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
        raise ValueError(f"{path}: no '{schema.node}: ros__parameters' section")
    values = flatten(section['ros__parameters'])
    if partial:
        full = schema.check({**schema.defaults(), **values})
        return {k: full[k] for k in values}
    return schema.check(values)


# ---------------------------------------------------------------------- generated files (dev)
def source_schemas(root: Path) -> List[Tuple[Path, Schema]]:
    """Return every schema of the source tree: src/<pkg>/<pkg>/<node>_parameters.yaml."""
    found = []
    for path in sorted(Path(root, 'src').glob('*/*/*' + SCHEMA_SUFFIX)):
        package = path.parent.name
        if path.parent.parent.name != package:
            continue
        with open(path, encoding='utf-8') as f:
            found.append((path, parse_schema(yaml.safe_load(f), package,
                                             str(path.relative_to(root)))))
    return found


README_BEGIN = ('<!-- parameters: generated by `python3 -m pma_description.param_schema '
                '--write` -->')
README_END = '<!-- parameters: end -->'
#: Node order in the README: the data flow.
README_ORDER = ('description_publisher', 'planner', 'controller', 'mujoco_sim', 'bridge',
                'recorder')


def generated_files(root: Path) -> Dict[Path, str]:
    """Return what every generated file should hold: each config/<node>.yaml and the README."""
    schemas = source_schemas(root)
    files = {path.parent.parent / 'config' / f'{s.node}.yaml': s.defaults_yaml()
             for path, s in schemas}
    order = {n: i for i, n in enumerate(README_ORDER)}
    tables = '\n'.join(s.markdown() for _, s in
                       sorted(schemas, key=lambda ps: (order.get(ps[1].node, 99), ps[1].node)))
    readme = Path(root, 'README.md')
    text = readme.read_text(encoding='utf-8')
    if README_BEGIN not in text or README_END not in text:
        raise SchemaError(f'{readme}: no {README_BEGIN!r} ... {README_END!r} block')
    head, rest = text.split(README_BEGIN, 1)
    _, tail = rest.split(README_END, 1)
    files[readme] = head + README_BEGIN + '\n\n' + tables + '\n' + README_END + tail
    return files


def stale_files(root: Path) -> List[Path]:
    """Return the generated files whose content differs from what their schemas make."""
    return [path for path, text in generated_files(root).items()
            if not path.is_file() or path.read_text(encoding='utf-8') != text]


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description="Generate each node's config/<node>.yaml and the "
                                 "README's parameter tables from the parameter schemas.")
    ap.add_argument('--root', default='.', help='workspace root (default: .)')
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument('--check', action='store_true', help='exit 1 if a file is stale')
    mode.add_argument('--write', action='store_true', help='write the generated files')
    args = ap.parse_args(argv)
    root = Path(args.root)
    if args.check:
        stale = stale_files(root)
        for path in stale:
            print(f'stale: {path} (run python3 -m pma_description.param_schema --write)')
        return 1 if stale else 0
    for path, text in generated_files(root).items():
        if not path.is_file() or path.read_text(encoding='utf-8') != text:
            path.write_text(text, encoding='utf-8')
            print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
