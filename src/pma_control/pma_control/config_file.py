"""The controller's configuration from its parameters: one mapping for the node, the benchmark and
in-process closed loops, so that they all run exactly the defaults in config/controller.yaml.

    cfg = default_config(law="ctc")            # controller.yaml, with overrides
    cfg = config_from_params(flat)             # flat: {"kp": [...], "fuzzy.ke": [...], ...}
No rclpy import.
"""

from typing import Optional

import numpy as np
import yaml

from pma_description.nested import flatten
from pma_description.paths import package_file

from .controller_core import ControllerConfig
from .friction import JointFriction
from .laws import FuzzyFactors

_FUZZY = ("fuzzy.ke", "fuzzy.kec", "fuzzy.sp", "fuzzy.sd")


def default_params(path: Optional[str] = None) -> dict:
    """The controller node's parameters in controller.yaml (installed, else the source tree)."""
    path = path or package_file("pma_control", "config", "controller.yaml")
    with open(path, encoding="utf-8") as f:
        return flatten(yaml.safe_load(f)["controller"]["ros__parameters"])


def config_from_params(p: dict) -> ControllerConfig:
    """ControllerConfig of flat parameters (the node's names); raises ValueError if invalid."""
    return ControllerConfig(
        law=p["law"], kp=np.array(p["kp"], float), kd=np.array(p["kd"], float),
        factors=FuzzyFactors(*(np.array(p[n], float) for n in _FUZZY)),
        pretension_n=float(p["pretension_n"]),
        valve_lag_s=float(p["lag_compensation.valve_lag_s"]),
        lag_filter_s=float(p["lag_compensation.filter_s"]),
        allocation_solver=p["allocation_solver"],
        ki=np.array(p["ki"], float), integral_limit=float(p["integral_limit"]),
        approach_speed_rad_s=float(p["approach.speed_rad_s"]),
        approach_threshold_rad=float(p["approach.threshold_rad"]),
        recover_error_rad=float(p["approach.recover_error_rad"]),
        approach_gain_scale=float(p["approach.gain_scale"]),
        start_rate_rad_s=float(p["approach.start_rate_rad_s"]),
        start_wait_s=float(p["approach.start_wait_s"]),
        friction=JointFriction(np.array(p["friction.coulomb_nm"], float),
                               np.array(p["friction.viscous_nm_s_rad"], float),
                               float(p["friction.velocity_rad_s"])),
        friction_reference_gain=float(p["friction.reference_gain"]),
        muscle_force_scale=np.array(p["muscle_force_scale"], float)).validated()


def default_config(**overrides) -> ControllerConfig:
    """The defaults of config/controller.yaml, with parameters overridden by their flat names
    (dots as underscores are not accepted: pass {"approach.gain_scale": 1.0} via **{...})."""
    p = default_params()
    unknown = set(overrides) - set(p)
    if unknown:
        raise KeyError(f"unknown controller parameters: {sorted(unknown)}")
    p.update(overrides)
    return config_from_params(p)
