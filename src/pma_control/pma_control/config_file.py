"""
The controller's configuration: its parameter schema and the config object the core takes.

The schema (controller_parameters.yaml) is the one source of every parameter's type, default,
description and range. ControllerConfig holds the parameters the core uses, one field per
parameter, named by one rule: the parameter's name with '_' for '.' (`approach.gain_scale` ->
`approach_gain_scale`); the node keeps the others (its rate, trigger, QoS, timeouts).

    cfg = default_config(law="ctc")                       # the schema's defaults, overridden
    cfg = config_from_params(flat)    # flat: {"kp": [...], "fuzzy.ke": [...], ...}
    cfg = cfg.with_(approach_gain_scale=0.5)              # by field name, checked again
No rclpy import.
"""

from dataclasses import dataclass, fields, replace
from typing import Optional

import numpy as np
from pma_description.param_schema import load_file_values, load_schema
from pma_description.param_spec import check_param

from .friction import JointFriction
from .laws import FuzzyFactors

SCHEMA = load_schema('pma_control', 'controller')
#: The parameters' contracts, in the schema's order (the node declares them; pma-calibrate
#: checks its files against them).
PARAMS = SCHEMA.specs()


@dataclass(frozen=True)
class ControllerConfig:
    law: str                             # "ctc" (Eq. 20) or "fuzzy" (Eq. 23-25)
    kp: np.ndarray                       # (6,) 1/s^2, e = q_d - q
    kd: np.ndarray                       # (6,) 1/s
    ki: np.ndarray                       # (6,) 1/s^3 on the integral of e (0: the paper's PD)
    integral_limit: float                # rad s, anti-windup bound
    fuzzy_ke: np.ndarray                 # (6,) quantization and output scale factors
    fuzzy_kec: np.ndarray
    fuzzy_sp: np.ndarray
    fuzzy_sd: np.ndarray
    lag_compensation_valve_lag_s: float  # valve lag the pressures' lead filter cancels (0: none)
    lag_compensation_filter_s: float     # the lag it leaves instead
    pressure_feedback_gain: float        # valves get p + g (p - p_measured); 0: off
    state_prediction_max_age_s: float    # states carried forward over their age; 0: off
    disturbance_observer_bandwidth_hz: float   # the lumped torque error's filter; 0: off
    disturbance_observer_delay_s: float        # a command counts as applied after this
    disturbance_observer_limit_nm: np.ndarray  # (6,) bound of the estimate
    approach_speed_rad_s: float
    approach_threshold_rad: float
    approach_recover_error_rad: float
    approach_gain_scale: float
    approach_start_rate_rad_s: float
    approach_start_wait_s: float
    friction_coulomb_nm: np.ndarray      # (6,) per ball-joint body axis
    friction_viscous_nm_s_rad: np.ndarray
    friction_velocity_rad_s: float
    friction_reference_gain: float
    muscle_force_scale: np.ndarray       # (n_muscles,) against the published force law
    muscle_threshold_rest_pa: np.ndarray             # (n_muscles,) threshold pressure at rest
    muscle_threshold_per_contraction_pa: np.ndarray  # (n_muscles,) its rise per contraction
    pretension_n: float                  # <= 0: the shoulder model's pretension_n
    excitation_co_contraction: float     # the target tensions' swing, a fraction (0: off)
    excitation_period_s: float           # the first muscle's swing period
    allocation_solver: str

    @property
    def factors(self) -> FuzzyFactors:
        return FuzzyFactors(self.fuzzy_ke, self.fuzzy_kec, self.fuzzy_sp, self.fuzzy_sd)

    @property
    def friction(self) -> JointFriction:
        return JointFriction(self.friction_coulomb_nm, self.friction_viscous_nm_s_rad,
                             self.friction_velocity_rad_s)

    def with_(self, factors: Optional[FuzzyFactors] = None,
              friction: Optional[JointFriction] = None, **changes) -> 'ControllerConfig':
        """Return a copy with fields changed (factors, friction: their fields), validated."""
        if factors is not None:
            changes.update(fuzzy_ke=factors.ke, fuzzy_kec=factors.kec, fuzzy_sp=factors.sp,
                           fuzzy_sd=factors.sd)
        if friction is not None:
            changes.update(friction_coulomb_nm=friction.coulomb_nm,
                           friction_viscous_nm_s_rad=friction.viscous_nm_s_rad,
                           friction_velocity_rad_s=friction.velocity_rad_s)
        return replace(self, **changes).validated()

    def validated(self) -> 'ControllerConfig':
        """
        Return the config with arrays as float arrays.

        Raises ValueError naming a value the schema refuses (type, size, range).
        """
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            plain = value.tolist() if isinstance(value, np.ndarray) else value
            check_param(SCHEMA.spec(PARAM_OF_FIELD[f.name]), plain)
            out[f.name] = (np.array(plain, float) if isinstance(plain, (list, tuple))
                           else float(plain) if isinstance(plain, int) else plain)
        return replace(self, **out)


#: field -> parameter: the one naming rule
PARAM_OF_FIELD = {p.name.replace('.', '_'): p.name for p in SCHEMA.parameters
                  if p.name.replace('.', '_') in {f.name for f in fields(ControllerConfig)}}
if len(PARAM_OF_FIELD) != len(fields(ControllerConfig)):
    raise ImportError('a ControllerConfig field without a parameter in ' + SCHEMA.source)


def default_params(path: Optional[str] = None) -> dict:
    """
    Return the node's flat parameters: the schema's defaults.

    `path`: a controller parameters file whose values override them (any subset).
    """
    p = SCHEMA.defaults()
    if path:
        p.update(load_file_values(SCHEMA, path))
    return p


def config_from_params(p: dict) -> ControllerConfig:
    """Return the ControllerConfig of flat parameters (the node's names); ValueError if invalid."""
    return ControllerConfig(**{f: p[name] for f, name in PARAM_OF_FIELD.items()}).validated()


def default_config(**overrides) -> ControllerConfig:
    """
    Return the schema's defaults, with parameters overridden by flat name.

    Dotted names go through a dict: default_config(**{"approach.gain_scale": 1.0}).
    """
    p = default_params()
    unknown = set(overrides) - set(p)
    if unknown:
        raise KeyError(f'unknown controller parameters: {sorted(unknown)}')
    p.update(overrides)
    return config_from_params(p)
