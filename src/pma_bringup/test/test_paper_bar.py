"""
The paper's bar on the joint sine, in process: missed uncalibrated, met calibrated.

In process (the lockstep experiment's semantics: one controller step on each 2 ms state), the
joint sine of `make experiment` (10 deg, 0.25 Hz, after a 2 s lead-in) under the fuzzy law on
the benchmark plant. Uncalibrated, the scapula's max errors stay above the paper's Table figures
(0.109, 0.260, 0.481 deg); with the plant's Coulomb friction alone removed all three are within
them: the friction, not the controller's structure, sets that floor. With the calibration
fitted from an excitation run on the same plant (pma_control calibration.py: friction
compensated at the reference velocity, each muscle's force scale), every one of the six
figures is within the paper's (README, Results).
"""

from dataclasses import replace

import numpy as np
from pma_bringup.experiment import CALIBRATION_CONTROLLER
from pma_control.calibration import fit_calibration
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.reference import Trajectory
from pma_description import ShoulderModel
from pma_description.paths import package_file
from pma_planner.references import ExcitationReference, JointSineReference
from pma_sim.plant import Plant
from pma_sim.plant_file import load_plant
import pytest

PAPER_FUZZY_SCAPULA_DEG = np.array([0.109, 0.260, 0.481])
PAPER_FUZZY_DEG = np.r_[PAPER_FUZZY_SCAPULA_DEG, 0.390, 0.398, 0.486]
BENCHMARK = package_file('pma_bringup', 'config', 'plant_benchmark.yaml')
AMPLITUDE, FREQUENCY, LEAD_IN, DURATION = 0.1745, 0.25, 2.0, 12.0


def _loop(model, controller_params, plant_config, ref, seconds, each_step):
    """Run the controller (defaults + params) on the plant along ref, each_step(plant, core)."""
    core = ControllerCore(model, default_config(law='fuzzy', **controller_params))
    p0 = model.muscle_pressure(np.full(model.n_muscles, model.params.pretension_n), np.zeros(6))
    plant = Plant(model.params, plant_config, 1000.0, p0)
    t = np.arange(0.0, seconds + 1e-9, 0.01)
    core.set_reference(Trajectory.from_arrays(t, *ref.sample(t)))
    for _ in range(int(seconds / 0.002)):
        cmd = core.step(plant.time, *plant.joint_states())
        each_step(plant, core)
        plant.step(cmd.pressures, 2)
    return core


def joint_sine_errors(controller_params=None, **plant_changes):
    """Max |e| per joint (deg) after the lead-in, on the benchmark plant with changes."""
    ref = JointSineReference(AMPLITUDE, FREQUENCY, LEAD_IN, DURATION)
    worst = np.zeros(6)

    def track(plant, core):
        if plant.time >= LEAD_IN:
            q_ref = ref.sample(np.array([plant.time]))[0][0]
            worst[:] = np.maximum(worst, np.abs(plant.ground_truth()[0] - q_ref))
    core = _loop(ShoulderModel.load(), controller_params or {},
                 replace(load_plant(BENCHMARK), **plant_changes), ref, LEAD_IN + DURATION, track)
    assert core.stats['recoveries'] == 0 and core.stats['approaches'] == 0
    return np.degrees(worst)


def calibrate_in_process(**plant_changes):
    """
    Do the experiment's calibration run in process.

    The excitation, the measured joint states and pressures, the fit.
    """
    model = ShoulderModel.load()
    rows = []
    _loop(model, CALIBRATION_CONTROLLER, replace(load_plant(BENCHMARK), **plant_changes),
          ExcitationReference(np.radians(6.0), 0.25, 2.0, 12.0), 14.0,
          lambda plant, core: rows.append((*plant.joint_states(), plant.pressure.copy())))
    q, qd, p = (np.array(x) for x in zip(*rows[500:]))
    return fit_calibration(model, q, qd, p, 0.002, per_muscle=True)


@pytest.mark.parametrize('friction_nm', [0.05, 0.0])
def test_the_scapula_figures_are_set_by_coulomb_friction(friction_nm):
    err = joint_sine_errors(joint_coulomb_friction=friction_nm)
    print(f'Coulomb friction {friction_nm} N m: max |e| (deg) {np.round(err, 3)}')
    if friction_nm > 0:
        assert err[0] > 3 * PAPER_FUZZY_SCAPULA_DEG[0]          # the miss of the benchmark
    else:
        assert np.all(err[:3] <= PAPER_FUZZY_SCAPULA_DEG), err[:3]


def test_calibrated_the_fuzzy_joint_sine_meets_the_paper_on_every_joint():
    cal = calibrate_in_process()
    # the plant's muscles x 0.9 and links x 1.15: 0.78 in the model's units; friction 0.05 N m
    # -> 0.043 (the fit: about 0.72 and 0.037, the centre of mass offset and the IMU's sampling
    # take the rest)
    assert np.all(np.abs(cal.force_scale - 0.9 / 1.15) < 0.12), cal.force_scale
    assert np.all(np.abs(cal.friction.coulomb_nm - 0.05 / 1.15) < 0.015), cal.friction
    err = joint_sine_errors(cal.controller_params())
    print(f'calibrated: max |e| (deg) {np.round(err, 3)} (paper {PAPER_FUZZY_DEG})')
    assert np.all(err <= PAPER_FUZZY_DEG), err


def test_the_calibration_finds_a_sharper_friction_than_the_benchmarks():
    """
    A rig's friction need not have the simulator's shape.

    With the Coulomb term's smoothing velocity 0.004 rad/s instead of 0.01 the fit finds a
    sharper one, and the bar holds on five joints (humerus x: 0.373 deg, paper 0.390). Not on
    scapula x: 0.175 deg (paper 0.109). It held (0.09) when the calibration run recovered at
    3 deg errors and fitted one scale per hinge, by chance: that run's lower scapula scale
    (0.698 against 0.732) suited the scapula's twist and cost its other joints (0.25 deg);
    without recovery the fit is the one the benchmark plant's figures gain by (README, Results).
    """
    cal = calibrate_in_process(joint_coulomb_velocity_rad_s=0.004)
    assert cal.friction.velocity_rad_s < 0.01
    err = joint_sine_errors(cal.controller_params(), joint_coulomb_velocity_rad_s=0.004)
    print(f'sharper friction, calibrated: max |e| (deg) {np.round(err, 3)}')
    assert np.all(err[1:] <= PAPER_FUZZY_DEG[1:]), err
    assert err[0] < 0.25, err                                       # measured 0.175
