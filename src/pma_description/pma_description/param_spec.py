"""
A node parameter's contract (ParamSpec) and its check, without rclpy.

The nodes declare their parameters with these contracts
(pma_ros.ros_common.declare_parameters); offline tools check a parameters file against the same
ones (pma-calibrate), so a value a tool accepts is one the node accepts.
"""

from array import array
from dataclasses import dataclass, replace
import math
from typing import Optional, Sequence, Tuple

import numpy as np


@dataclass(frozen=True)
class ParamSpec:
    """
    A parameter's contract; its default comes from the package's config YAML.

    An array parameter names its elements in order (`elements`, their number is its size) and
    what each is (`element`: "joint"), so that a refused value says what it needs: `ros2 param
    set` users see neither the YAML's comments nor the code.
    """

    name: str
    description: str
    range: Optional[Tuple[float, float]] = None    # inclusive, per element; ints: IntegerRange
    choices: Optional[Sequence[str]] = None
    read_only: bool = False
    elements: Optional[Sequence[str]] = None       # an array's element names, in order
    element: str = 'element'                       # what one element is: "one per joint"
    type: Optional[str] = None                     # noqa: A003 - the schema's: double, ...

    def with_elements(self, elements: Sequence[str]) -> 'ParamSpec':
        """Return the same contract with a size known only at run time (the model's muscles)."""
        return replace(self, elements=tuple(elements))

    def array_contract(self) -> str:
        """
        Say what an array value needs.

        E.g. '6 values, one per joint in the order scapula_x, ..., humerus_z, each in
        [0.0, 100000.0]'.
        """
        parts = []
        if self.elements is not None:
            parts.append(f'{len(self.elements)} values, one per {self.element} in the order '
                         + ', '.join(self.elements))
        if self.range is not None:
            parts.append(f"each {'' if parts else 'element '}in [{self.range[0]}, "
                         f"{self.range[1]}]")
        return ', '.join(parts)


#: What array parameters arrive as: lists from YAML and code, array('d') / array('q') from the
#: parameter services (`ros2 param set`), which float() would read as a string buffer.
_ARRAYS = (list, tuple, np.ndarray, array)


def check_param(spec: ParamSpec, value) -> None:
    """
    Raise ValueError if value breaks the spec (choices, size, element-wise range, finiteness).

    An array's refusal says what the array needs.
    """
    if spec.type is not None:
        _check_type(spec, value)
    if spec.choices and value not in spec.choices:
        raise ValueError(f"parameter '{spec.name}' = {value!r}: must be one of "
                         f"{list(spec.choices)}")
    if isinstance(value, _ARRAYS):
        _check_array(spec, list(value))
    elif spec.range is not None and not isinstance(value, (str, bool)):
        lo, hi = spec.range
        if not math.isfinite(float(value)) or not lo <= float(value) <= hi:
            raise ValueError(f"parameter '{spec.name}' = {value!r}: out of range [{lo}, {hi}]")


_SCALAR = {'bool': (bool,), 'int': (int, np.integer), 'double': (int, float, np.number),
           'string': (str,)}
_TYPE_WORD = {'bool': 'true or false', 'int': 'an integer', 'double': 'a number',
              'string': 'a string'}


def _check_type(spec: ParamSpec, value) -> None:
    kind = spec.type
    base = kind[:-len('_array')] if kind.endswith('_array') else kind
    items = value if kind.endswith('_array') else [value]
    if kind.endswith('_array') and not isinstance(value, _ARRAYS):
        raise ValueError(f"parameter '{spec.name}' = {value!r}: must be a list of "
                         f"{_TYPE_WORD[base].replace('an ', '').replace('a ', '')}s")
    for v in items:
        if not isinstance(v, _SCALAR[base]) or (base != 'bool' and isinstance(v, bool)):
            what = _TYPE_WORD[base] if v is value else f'a list of {base} values'
            raise ValueError(f"parameter '{spec.name}' = {value!r}: must be {what}")


def _check_array(spec: ParamSpec, values: list) -> None:
    if spec.elements is not None and len(values) != len(spec.elements):
        raise ValueError(f"parameter '{spec.name}' needs {spec.array_contract()}; got "
                         f"{len(values)}: {values}")
    if spec.range is None:
        return
    lo, hi = spec.range
    for i, v in enumerate(values):
        if isinstance(v, str) or not math.isfinite(float(v)) or not lo <= float(v) <= hi:
            which = f' ({spec.elements[i]})' if spec.elements is not None else ''
            raise ValueError(f"parameter '{spec.name}': value {i}{which} = {v!r} is out of "
                             f"range [{lo}, {hi}]; it needs {spec.array_contract()}")
