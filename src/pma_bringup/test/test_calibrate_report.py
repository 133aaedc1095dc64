"""pma-calibrate's report and file of a per-muscle calibration (the fit: pma_control)."""

import numpy as np
from pma_bringup.calibrate import (
    format_calibration,
    load_calibration_params,
    RigCalibration,
    write_calibration,
)
from pma_control.calibration import Calibration
from pma_control.friction import JointFriction
from pma_description import JOINT_NAMES


def _per_muscle():
    k = np.linspace(0.82, 0.98, 10)
    return Calibration(force_scale=np.array([0.9, 0.9]),
                       friction=JointFriction(np.full(6, 0.03), np.full(6, 0.02), 0.01),
                       offsets_nm=np.zeros(6), rms_residual_nm=np.full(6, 0.01),
                       rms_uncalibrated_nm=np.full(6, 0.1), samples=4000,
                       muscle_hinge=np.r_[np.zeros(4, int), np.ones(6, int)],
                       muscle_scale=k, muscle_scale_std=np.full(10, 0.004),
                       muscle_scale_inflation=np.full(10, 2000.0))


def test_a_per_muscle_calibration_is_reported_and_written_per_muscle(tmp_path):
    rig = RigCalibration(_per_muscle(), None, 'no commands recorded')
    text = format_calibration(rig, JOINT_NAMES)
    assert 'muscle force scale per muscle (standard error): 0.820 (0.004), ' in text
    path = write_calibration(str(tmp_path / 'cal.yaml'), rig, 'run')
    params = load_calibration_params(path, n_muscles=10)
    np.testing.assert_allclose(params['muscle_force_scale'], np.linspace(0.82, 0.98, 10))


def test_a_threshold_calibration_is_reported_and_written_per_muscle(tmp_path):
    cal = _per_muscle()
    cal = Calibration(**{**cal.__dict__, 'muscle_scale': None, 'muscle_scale_std': None,
                         'muscle_scale_inflation': None,
                         'threshold_rest_pa': np.array([31000.0, 42000.0]),
                         'threshold_per_contraction_pa': np.array([2.3e6, 1.5e6])})
    rig = RigCalibration(cal, None, 'no commands recorded')
    text = format_calibration(rig, JOINT_NAMES)
    assert ('threshold pressure per hinge: scapula 31.0 kPa + 23.0 kPa per % of contraction, '
            'humerus 42.0 kPa + 15.0 kPa per %') in text
    path = write_calibration(str(tmp_path / 'cal.yaml'), rig, 'run')
    params = load_calibration_params(path, n_muscles=10)
    assert params['muscle_threshold.rest_pa'] == [31000.0] * 4 + [42000.0] * 6
    assert params['muscle_threshold.per_contraction_pa'] == [2.3e6] * 4 + [1.5e6] * 6
