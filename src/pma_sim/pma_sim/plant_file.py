"""The plant file: how the simulated rig differs from pma_description's nominal model.

YAML mapping, every key optional; an absent key takes its nominal value below (an empty mapping is
the nominal model: the plant equals the controller's model, ideal valves and sensors, except for
the 12-bit D/A quantization that the real valve drive has anyway). An unknown key, a value of the
wrong type or out of its range is a PlantFileError naming the file and the key.

No rclpy import.
"""

import math
import os
from dataclasses import dataclass, fields
from typing import Optional, Tuple

import yaml

from pma_description.paths import package_file


class PlantFileError(ValueError):
    """A plant file is missing, malformed, or has an unknown or out-of-range key."""


@dataclass(frozen=True)
class PlantConfig:
    mass_scale: float = 1.0                       # every link mass
    inertia_scale: float = 1.0                    # every link inertia (about its centre of mass)
    com_offset_m: Tuple[float, float, float] = (0.0, 0.0, 0.0)   # added to every link's COM
    pma_force_scale: float = 1.0                  # every muscle's force
    valve_time_constant_s: float = 0.0            # first-order lag; 0 = none
    valve_delay_s: float = 0.0                    # transport delay (rounded to physics steps)
    pressure_resolution_pa: Optional[float] = None  # None = 12-bit D/A over [0, P_max]; 0 = none
    valve_hysteresis_pa: float = 0.0              # play width of the valve on its setpoint
    pma_damping_n_s_m: float = 0.0                # muscle force per unit length rate (N s/m)
    joint_viscous_friction: float = 0.0           # N m s / rad, every ball-joint axis
    joint_coulomb_friction: float = 0.0           # N m, every ball-joint axis (tanh-smoothed)
    joint_coulomb_velocity_rad_s: float = 0.01    # tanh smoothing velocity of the Coulomb term
    joint_stop_rad: float = 0.0                   # mechanical stop of each ball joint's total
                                                  # rotation angle (rad); 0 = none
    imu_rate_hz: float = 500.0
    imu_angle_noise_rad: float = 0.0              # std of the attitude error, per axis
    imu_rate_noise_rad_s: float = 0.0             # std of the gyro error, per axis
    seed: int = 0
    source: str = ""                              # the file it came from ("" = defaults)


# key: (lowest, highest, lowest inclusive). Ranges are generous bounds of a physical rig: they
# catch unit mistakes (ms for s, kPa for Pa), not plausible perturbations.
_RANGES = {
    "mass_scale": (0.0, 10.0, False),
    "inertia_scale": (0.0, 10.0, False),
    "pma_force_scale": (0.0, 2.0, False),
    "valve_time_constant_s": (0.0, 1.0, True),
    "valve_delay_s": (0.0, 0.5, True),
    "pressure_resolution_pa": (0.0, 1e5, True),
    "valve_hysteresis_pa": (0.0, 2e5, True),
    "pma_damping_n_s_m": (0.0, 1e4, True),
    "joint_viscous_friction": (0.0, 10.0, True),
    "joint_coulomb_friction": (0.0, 10.0, True),
    "joint_coulomb_velocity_rad_s": (1e-4, 1.0, True),
    "joint_stop_rad": (0.0, 3.0, True),
    "imu_rate_hz": (0.0, 10000.0, False),
    "imu_angle_noise_rad": (0.0, 0.1, True),
    "imu_rate_noise_rad_s": (0.0, 1.0, True),
}
_COM_OFFSET_MAX_M = 0.1
KEYS = tuple(f.name for f in fields(PlantConfig) if f.name != "source")


def _number(path: str, key: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlantFileError(f"{path}: '{key}' must be a number, got {value!r}")
    v = float(value)
    lo, hi, lo_incl = _RANGES[key]
    if not math.isfinite(v) or v > hi or v < lo or (v == lo and not lo_incl):
        bracket = "[" if lo_incl else "("
        raise PlantFileError(f"{path}: '{key}' = {value!r} is out of range {bracket}{lo}, {hi}]")
    return v


def parse_plant(data, path: str = "<plant>") -> PlantConfig:
    """A PlantConfig from an already-loaded YAML document (None = empty = nominal)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise PlantFileError(f"{path}: the plant file must be a mapping of keys, got "
                             f"{type(data).__name__}")
    unknown = sorted(str(k) for k in data if k not in KEYS)
    if unknown:
        raise PlantFileError(f"{path}: unknown key '{unknown[0]}' (known keys: "
                             f"{', '.join(KEYS)})")
    out = {}
    for key, value in data.items():
        if key == "com_offset_m":
            if (not isinstance(value, (list, tuple)) or len(value) != 3
                    or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)):
                raise PlantFileError(f"{path}: 'com_offset_m' must be 3 numbers (m), got {value!r}")
            vec = tuple(float(v) for v in value)
            if not all(math.isfinite(v) and abs(v) <= _COM_OFFSET_MAX_M for v in vec):
                raise PlantFileError(f"{path}: 'com_offset_m' = {value!r}: each element must be "
                                     f"finite and within +-{_COM_OFFSET_MAX_M} m")
            out[key] = vec
        elif key == "seed":
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2 ** 32:
                raise PlantFileError(f"{path}: 'seed' must be an integer in [0, 2^32), got "
                                     f"{value!r}")
            out[key] = int(value)
        elif key == "pressure_resolution_pa" and value is None:
            out[key] = None
        else:
            out[key] = _number(path, key, value)
    return PlantConfig(source=path, **out)


def load_plant(path: str) -> PlantConfig:
    """Read and validate a plant file; every problem is a PlantFileError naming the file."""
    if not path or not os.path.isfile(path):
        raise PlantFileError(f"plant file not found: {path!r}")
    try:
        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f)
    except yaml.YAMLError as exc:
        raise PlantFileError(f"{path}: not valid YAML: {exc}") from None
    except OSError as exc:
        raise PlantFileError(f"{path}: cannot be read: {exc}") from None
    return parse_plant(data, os.path.abspath(path))


def default_plant_path() -> str:
    """pma_sim's config/plant_nominal.yaml, installed or in the source tree."""
    return package_file("pma_sim", "config", "plant_nominal.yaml")
