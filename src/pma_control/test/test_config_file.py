"""config_file: the controller's schema as one ControllerConfig, the same for every user."""

from dataclasses import fields

import numpy as np
from pma_control.config_file import (
    config_from_params,
    ControllerConfig,
    default_config,
    default_params,
    PARAM_OF_FIELD,
    SCHEMA,
)
from pma_description.nested import flatten
import pytest
import yaml

CONFIG = __file__.rsplit('/test/', 1)[0] + '/config/controller.yaml'


def test_flatten_names_nested_parameters_as_ros_does():
    assert flatten({'a': 1, 'b': {'c': 2, 'd': {'e': 3}}}) == {'a': 1, 'b.c': 2, 'b.d.e': 3}


def test_defaults_are_the_schema_and_the_generated_file_holds_them():
    p = default_params()
    assert p == SCHEMA.defaults()
    with open(CONFIG, encoding='utf-8') as f:
        raw = yaml.safe_load(f)['controller']['ros__parameters']
    assert flatten(raw) == p
    cfg = default_config()
    np.testing.assert_allclose(cfg.kp, raw['kp'])
    assert cfg.approach_gain_scale == raw['approach']['gain_scale']
    assert cfg.approach_recover_error_rad == raw['approach']['recover_error_rad']


def test_every_field_is_a_parameter_by_one_naming_rule():
    assert {f.name for f in fields(ControllerConfig)} == set(PARAM_OF_FIELD)
    for field_name, param in PARAM_OF_FIELD.items():
        assert param.replace('.', '_') == field_name
    cfg = default_config()
    for field_name, param in PARAM_OF_FIELD.items():
        np.testing.assert_array_equal(getattr(cfg, field_name), SCHEMA.defaults()[param])


def test_overrides_by_name_and_unknown_names_refused():
    assert default_config(**{'approach.gain_scale': 1.0}).approach_gain_scale == 1.0
    assert default_config(law='ctc').law == 'ctc'
    with pytest.raises(KeyError, match='approach.gain'):
        default_config(**{'approach.gain': 1.0})
    with pytest.raises(ValueError, match=r"'approach.gain_scale' = 0.0: out of range"):
        default_config(**{'approach.gain_scale': 0.0})


def test_a_parameters_file_overrides_the_defaults(tmp_path):
    path = tmp_path / 'rig.yaml'
    path.write_text('controller:\n  ros__parameters:\n    approach: {gain_scale: 0.5}\n')
    p = default_params(str(path))
    assert p['approach.gain_scale'] == 0.5 and p['kp'] == SCHEMA.defaults()['kp']
    path.write_text('controller:\n  ros__parameters:\n    approach: {gain_scale: 5.0}\n')
    with pytest.raises(ValueError, match='gain_scale'):
        default_params(str(path))


def test_with_checks_the_change_and_unpacks_factors_and_friction():
    from pma_control.friction import JointFriction
    from pma_control.laws import derive_fuzzy_factors
    cfg = default_config()
    kp, kd = np.full(6, 400.0), np.full(6, 40.0)
    factors = derive_fuzzy_factors(kp, kd)
    changed = cfg.with_(kp=kp, kd=kd, factors=factors,
                        friction=JointFriction(np.full(6, 0.1), np.zeros(6), 0.02))
    np.testing.assert_array_equal(changed.factors.sp, factors.sp)
    assert changed.friction.active and changed.friction_velocity_rad_s == 0.02
    with pytest.raises(ValueError, match="'kp' needs 6 values"):
        cfg.with_(kp=np.ones(5))
    with pytest.raises(ValueError, match="'lag_compensation.filter_s' = 0.0: out of range"):
        cfg.with_(lag_compensation_filter_s=0.0)
    params = default_params()
    params['law'] = 'pid'
    with pytest.raises(ValueError, match="'law' = 'pid': must be one of"):
        config_from_params(params)
