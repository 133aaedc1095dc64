"""
The plant file: how the simulated rig differs from pma_description's nominal model.

YAML mapping, every key optional; an absent key takes its nominal value (an empty mapping is the
nominal model: the plant equals the controller's model, ideal valves and sensors, except for the
12-bit D/A quantization that the real valve drive has anyway). An unknown key, a value of the
wrong type, shape or out of its range is a PlantFileError naming the file and the key.

Every key's contract (shape, range, nominal value, meaning) is written once, in SCHEMA; the
parser, its error messages, KEYS, PlantConfig's fields and defaults, key_shapes() and the
documentation block of config/plant_nominal.yaml (nominal_doc()) all come from it.

Shapes: () a number; (n,) a list of n numbers; (n, 3) n [x, y, z] triples; (10, 2, 3) ten
[[origin xyz], [insertion xyz]] pairs. A key may accept smaller shapes (`also`) that stand for
every element (numpy broadcasting: one number for every muscle, one triple for both IMUs); a
value is kept as given (a number as a float, lists as tuples). Orders: muscles pma_1 .. pma_10
(pma_description's muscle_names), joint axes scapula x, y, z, humerus x, y, z (each ball
joint's body axes), IMUs scapula, humerus.

No rclpy import.
"""

from dataclasses import dataclass, field, make_dataclass
import math
import os
from typing import Optional, Tuple

from pma_description.paths import package_file
import yaml

N_MUSCLES = 10
N_AXES = 6
N_IMUS = 2


class PlantFileError(ValueError):
    """A plant file is missing, malformed, or has an unknown or out-of-range key."""


@dataclass(frozen=True)
class Key:
    """One plant-file key: its nominal value, meaning and contract."""

    name: str
    default: object
    doc: str                            # meaning and unit, one line
    low: float = None                   # element range [low, high] (ends per `ends`)
    high: float = None
    ends: str = '[]'                    # "[]", "(]", "[)": which range ends are allowed
    shape: tuple = ()                   # the full shape
    also: tuple = ()                    # smaller shapes that broadcast to it
    kind: str = 'number'                # number | integer | choice
    choices: tuple = ()
    nullable: bool = False              # null is a value (meaning in doc)

    def shapes(self) -> tuple:
        """Return the accepted shapes, smallest first: e.g. ((), (10,)) for one number or ten."""
        return self.also + (self.shape,)

    def describe(self) -> str:
        """Describe what a value must be, for error messages."""
        if self.kind == 'choice':
            return 'one of ' + ', '.join(self.choices)
        if self.kind == 'integer':
            return f'an integer in [{_num(self.low)}, {_num(self.high)})'
        return ' or '.join(_describe_shape(s) for s in self.shapes())


def _num(v) -> str:
    """Format a bound as written: whole numbers in full (2^32, 1e5), others short."""
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e12 else f'{v:g}'


def _describe_shape(shape) -> str:
    if shape == ():
        return 'a number'
    if len(shape) == 1:
        return f'a list of {shape[0]} numbers'
    if shape[1:] == (3,):
        return f'a list of {shape[0]} [x, y, z] triples'
    return f'a list of {shape[0]} [[ox, oy, oz], [ix, iy, iz]] pairs'


def _zeros(shape):
    if not shape:
        return 0.0
    return tuple(_zeros(shape[1:]) for _ in range(shape[0]))


# Ranges are generous bounds of a physical rig: they catch unit mistakes (ms for s, kPa for Pa,
# mm for m), not plausible perturbations.
SCHEMA = {k.name: k for k in (
    # links
    Key('mass_scale', 1.0, 'every link mass (factor)', 0.0, 10.0, '(]'),
    Key('inertia_scale', 1.0, 'every link inertia about its COM (factor)', 0.0, 10.0, '(]'),
    Key('com_offset_m', (0.0, 0.0, 0.0), "added to every link's centre of mass (m, link frame)",
        -0.1, 0.1, shape=(3,)),
    # muscles
    Key('pma_force_model', 'tondu_lopez', "force law: the controller's, or the measured "
        'DMSP-10 map (pma_sim/data/dmsp10_force.yaml)', kind='choice',
        choices=('tondu_lopez', 'measured')),
    Key('pma_force_scale', 1.0, "each muscle's force (factor; one for all or one per muscle)",
        0.0, 2.0, '(]', shape=(N_MUSCLES,), also=((),)),
    Key('pma_force_hysteresis', 0.0, 'fraction of force lost while shortening against '
        'lengthening (smoothed over 1 mm/s)', 0.0, 0.5, '[)'),
    Key('pma_length_offset_m', _zeros((N_MUSCLES,)), 'as-built rest length minus the '
        "model's nominal length, per muscle (m)", -0.02, 0.02, shape=(N_MUSCLES,)),
    Key('attachment_offset_m', _zeros((N_MUSCLES, 2, 3)), 'origin and insertion site offsets '
        'per muscle (m, in the frames of the bodies they are on)', -0.02, 0.02,
        shape=(N_MUSCLES, 2, 3)),
    Key('attachment_offset_std_m', 0.0, 'or: offsets drawn from N(0, std) per coordinate '
        'with `seed` (m)', 0.0, 0.01),
    Key('pma_damping_n_s_m', 0.0, 'muscle force per unit length rate (N s/m)', 0.0, 1e4),
    # valves
    Key('valve_time_constant_s', 0.0, 'first-order pressure lag, filling and venting (s); '
        '0 = none', 0.0, 1.0),
    Key('valve_fill_time_constant_s', None, 'lag while filling (s); null = '
        'valve_time_constant_s', 0.0, 1.0, nullable=True),
    Key('valve_exhaust_time_constant_s', None, 'lag while venting (s); null = '
        'valve_time_constant_s', 0.0, 1.0, nullable=True),
    Key('valve_flow_limit_pa_s', 0.0, 'largest |dP/dt| the flow allows (Pa/s); 0 = none',
        0.0, 1e9),
    Key('valve_delay_s', 0.0, 'transport delay, rounded to physics steps (s; one or per '
        'muscle)', 0.0, 0.5, shape=(N_MUSCLES,), also=((),)),
    Key('pressure_resolution_pa', None, 'D/A step (Pa); null = 12-bit over [0, P_max], '
        '0 = none', 0.0, 1e5, nullable=True),
    Key('valve_hysteresis_pa', 0.0, 'play width of the valve on its setpoint (Pa)', 0.0, 2e5),
    # pressure sensors (what pma/pressure reports)
    Key('pressure_sensor_noise_pa', 0.0, "std of the sensor's white noise per physics step "
        '(Pa)', 0.0, 1e5),
    Key('pressure_sensor_time_constant_s', 0.0, 'first-order lag of the sensor (s); 0 = none',
        0.0, 1.0),
    Key('pressure_sensor_offset_pa', 0.0, 'added to the reading (Pa; one or per muscle)',
        -1e5, 1e5, shape=(N_MUSCLES,), also=((),)),
    # joints
    Key('joint_viscous_friction', 0.0, 'N m s/rad (one or per axis)', 0.0, 10.0,
        shape=(N_AXES,), also=((),)),
    Key('joint_coulomb_friction', 0.0, 'N m, tanh-smoothed (one or per axis)', 0.0, 10.0,
        shape=(N_AXES,), also=((),)),
    Key('joint_coulomb_velocity_rad_s', 0.01, 'tanh smoothing velocity of the Coulomb and '
        'Stribeck terms (rad/s)', 1e-4, 1.0),
    Key('joint_stribeck_friction', 0.0, 'extra breakaway friction at low speed (N m; one or '
        'per axis)', 0.0, 10.0, shape=(N_AXES,), also=((),)),
    Key('joint_stribeck_velocity_rad_s', 0.1, 'Stribeck velocity: the breakaway part decays '
        'as exp(-(w / this)^2) (rad/s)', 1e-4, 10.0),
    # a real ball joint has its stops: 0.4 rad clears the 12 deg joint box (plant_rig.yaml)
    Key('joint_stop_rad', 0.4, "mechanical stop of each ball joint's rotation angle (rad); "
        '0 = none', 0.0, 3.0),
    # IMUs
    Key('imu_rate_hz', 500.0, 'sample rate (Hz)', 0.0, 10000.0, '(]'),
    Key('imu_angle_noise_rad', 0.0, 'std of the attitude error, per axis (rad)', 0.0, 0.1),
    Key('imu_rate_noise_rad_s', 0.0, 'std of the gyro error, per axis (rad/s)', 0.0, 1.0),
    Key('imu_bias_rad_s', _zeros((N_IMUS, 3)), "gyro bias added to the rates in the IMU's frame "
        '(rad/s; one xyz for both, or one per IMU)', -1.0, 1.0, shape=(N_IMUS, 3),
        also=((3,),)),
    Key('imu_mounting_error_rad', _zeros((N_IMUS, 3)), "rotation vector of each IMU's frame "
        'against its segment (rad)', -0.5, 0.5, shape=(N_IMUS, 3)),
    Key('imu_latency_s', 0.0, 'a sample is reported this long after it was measured (s, '
        'rounded to physics steps)', 0.0, 0.5),
    Key('seed', 0, 'random streams: IMU noise, pressure noise, drawn attachments (each its '
        'own)', 0, 2 ** 32, kind='integer'),
)}
KEYS = tuple(SCHEMA)


def key_shapes() -> dict:
    """
    Map each key to its accepted shapes.

    () a number, (n,) n numbers, (n, 3) n triples, ...; a scalar-or-list key has both. Choice
    and integer keys are ().
    """
    return {name: key.shapes() for name, key in SCHEMA.items()}


def _field_type(key: Key):
    base = {'choice': str, 'integer': int}.get(key.kind, float if key.shape == () else tuple)
    if key.also:
        base = object                  # float or tuple
    return Optional[base] if key.nullable else base


PlantConfig = make_dataclass(
    'PlantConfig',
    [(k.name, _field_type(k), field(default=k.default)) for k in SCHEMA.values()]
    + [('source', str, field(default=''))],      # the file it came from ("" = defaults)
    frozen=True)
PlantConfig.__module__ = __name__
PlantConfig.__doc__ = ('A validated plant: one field per plant-file key (SCHEMA), lists as '
                       'tuples, and the source file.')


# ---------------------------------------------------------------------------------- parsing
def _in_range(key: Key, v: float) -> bool:
    lo_ok = v > key.low or (v == key.low and key.ends[0] == '[')
    hi_ok = v < key.high or (v == key.high and key.ends[1] == ']')
    return math.isfinite(v) and lo_ok and hi_ok


def _element(path: str, key: Key, value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlantFileError(f"{path}: '{key.name}'{where} must be a number, got {value!r} "
                             f"('{key.name}' is {key.describe()})")
    v = float(value)
    if not _in_range(key, v):
        raise PlantFileError(f"{path}: '{key.name}'{where} = {value!r} is out of range "
                             f'{key.ends[0]}{_num(key.low)}, {_num(key.high)}{key.ends[1]}')
    return v


def _array(path: str, key: Key, value, shape, where: str = ''):
    """Nested tuples of checked floats of exactly `shape`."""
    if not shape:
        return _element(path, key, value, where)
    if not isinstance(value, (list, tuple)) or len(value) != shape[0]:
        size = len(value) if isinstance(value, (list, tuple)) else type(value).__name__
        raise PlantFileError(f"{path}: '{key.name}'{where} must be "
                             f'{_describe_shape(shape)}, got {size}: {value!r} '
                             f"('{key.name}' is {key.describe()})")
    return tuple(_array(path, key, v, shape[1:], f'{where}[{i}]') for i, v in enumerate(value))


def _value(path: str, key: Key, value):
    if value is None and key.nullable:
        return None
    if key.kind == 'choice':
        if value not in key.choices:
            raise PlantFileError(f"{path}: '{key.name}' must be {key.describe()}, got "
                                 f'{value!r}')
        return value
    if key.kind == 'integer':
        if (isinstance(value, bool) or not isinstance(value, int)
                or not key.low <= value < key.high):
            raise PlantFileError(f"{path}: '{key.name}' must be {key.describe()}, got "
                                 f'{value!r}')
        return int(value)
    for shape in key.also:                    # a smaller shape, if the value has its size
        if _matches(value, shape):
            return _array(path, key, value, shape)
    return _array(path, key, value, key.shape)


def _matches(value, shape) -> bool:
    """Whether a value's outer size is that of `shape` (its elements are checked after)."""
    if not shape:
        return not isinstance(value, (list, tuple))
    return isinstance(value, (list, tuple)) and len(value) == shape[0] and (
        len(shape) == 1 or all(_matches(v, shape[1:]) for v in value))


def _check_combinations(path: str, data: dict) -> None:
    """Keys that contradict each other."""
    tau = data.get('valve_time_constant_s')
    for split in ('valve_fill_time_constant_s', 'valve_exhaust_time_constant_s'):
        if tau is not None and data.get(split) is not None and data[split] != tau:
            raise PlantFileError(f"{path}: '{split}' = {data[split]!r} disagrees with "
                                 f"'valve_time_constant_s' = {tau!r}: give one or the other")
    if 'attachment_offset_m' in data and 'attachment_offset_std_m' in data:
        raise PlantFileError(f"{path}: 'attachment_offset_m' and 'attachment_offset_std_m' "
                             'are alternatives: give one')


def parse_plant(data, path: str = '<plant>') -> PlantConfig:
    """Parse a PlantConfig from an already-loaded YAML document (None = empty = nominal)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise PlantFileError(f'{path}: the plant file must be a mapping of keys, got '
                             f'{type(data).__name__}')
    unknown = sorted(str(k) for k in data if k not in SCHEMA)
    if unknown:
        raise PlantFileError(f"{path}: unknown key '{unknown[0]}' (known keys: "
                             f"{', '.join(KEYS)})")
    out = {key: _value(path, SCHEMA[key], value) for key, value in data.items()}
    _check_combinations(path, out)
    return PlantConfig(source=path, **out)


def load_plant(path: str) -> PlantConfig:
    """Read and validate a plant file; every problem is a PlantFileError naming the file."""
    if not path or not os.path.isfile(path):
        raise PlantFileError(f'plant file not found: {path!r}')
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise PlantFileError(f'{path}: not valid YAML: {exc}') from None
    except OSError as exc:
        raise PlantFileError(f'{path}: cannot be read: {exc}') from None
    return parse_plant(data, os.path.abspath(path))


def default_plant_path() -> str:
    """pma_sim's config/plant_nominal.yaml, installed or in the source tree."""
    return package_file('pma_sim', 'config', 'plant_nominal.yaml')


def rig_plant_path() -> str:
    """
    Path of pma_sim's config/plant_rig.yaml (mujoco_sim's default plant).

    Installed or in the source tree.
    """
    return package_file('pma_sim', 'config', 'plant_rig.yaml')


# ---------------------------------------------------------------------------- resolution
def valve_time_constants(config) -> Tuple[float, float]:
    """Return (filling, venting) time constants (s): the split keys, else valve_time_constant_s."""
    tau = config.valve_time_constant_s
    fill, vent = config.valve_fill_time_constant_s, config.valve_exhaust_time_constant_s
    return (tau if fill is None else fill), (tau if vent is None else vent)


def per_element(value, n: int) -> tuple:
    """Return a scalar-or-list value as a tuple of n floats."""
    if isinstance(value, tuple):
        return value
    return (float(value),) * n


# ---------------------------------------------------------------------------- documentation
def _nominal_text(key: Key) -> str:
    if key.default is None:
        return 'null'
    if isinstance(key.default, tuple):
        return 'zeros' if not any(_flatten(key.default)) else str(list(key.default))
    return str(key.default)


def _flatten(value):
    if isinstance(value, tuple):
        for v in value:
            yield from _flatten(v)
    else:
        yield value


def _contract(key: Key) -> str:
    if key.kind == 'choice':
        return ' | '.join(key.choices)
    if key.kind == 'integer':
        return f'integer in [{_num(key.low)}, {_num(key.high)})'
    bounds = f'{key.ends[0]}{_num(key.low)}, {_num(key.high)}{key.ends[1]}'
    if key.shape == ():
        return f'number in {bounds}'
    shapes = ['number' if not s else 'list of ' + 'x'.join(str(n) for n in s)
              for s in key.shapes()]
    return f"{' or '.join(shapes)}, each in {bounds}"


def nominal_doc() -> str:
    """
    Return the key table of config/plant_nominal.yaml's comment block.

    Every key with its nominal value, its shape and range, and its meaning (a test keeps the
    file equal to this).
    """
    lines = []
    for key in SCHEMA.values():
        lines.append(f'#   {key.name}: {_nominal_text(key)}   [{_contract(key)}]')
        lines.append(f'#       {key.doc}')
    return '\n'.join(lines) + '\n'
