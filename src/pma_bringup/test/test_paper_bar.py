"""Why three joint-sine figures miss the paper's bar: the benchmark plant's Coulomb friction.

In process (the lockstep experiment's semantics: one controller step on each 2 ms state), the
joint sine of `make experiment` (10 deg, 0.25 Hz, after a 2 s lead-in) under the fuzzy law on
the benchmark plant, and on the same plant with its Coulomb friction alone removed. With the
friction the scapula's max errors stay above the paper's Table figures (0.109, 0.260, 0.481 deg);
without it, all three scapula figures are within them: the friction, not the controller's
structure, sets the floor (README, Results).
"""

from dataclasses import replace

import numpy as np
import pytest

from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.reference import Trajectory
from pma_description import ShoulderModel
from pma_description.paths import package_file
from pma_planner.references import JointSineReference
from pma_sim.plant import Plant
from pma_sim.plant_file import load_plant

PAPER_FUZZY_SCAPULA_DEG = np.array([0.109, 0.260, 0.481])
AMPLITUDE, FREQUENCY, LEAD_IN, DURATION = 0.1745, 0.25, 2.0, 12.0


def joint_sine_errors(**plant_changes):
    """Max |e| per joint (deg) after the lead-in, on the benchmark plant with changes."""
    model = ShoulderModel.load()
    core = ControllerCore(model, default_config(law="fuzzy"))
    config = replace(load_plant(package_file("pma_bringup", "config", "plant_benchmark.yaml")),
                     **plant_changes)
    p0 = model.muscle_pressure(np.full(model.n_muscles, model.params.pretension_n), np.zeros(6))
    plant = Plant(model.params, config, 1000.0, p0)
    ref = JointSineReference(AMPLITUDE, FREQUENCY, LEAD_IN, DURATION)
    t = np.arange(0.0, LEAD_IN + DURATION + 1e-9, 0.01)
    core.set_reference(Trajectory.from_arrays(t, *ref.sample(t)))
    worst = np.zeros(6)
    for _ in range(int((LEAD_IN + DURATION) / 0.002)):
        cmd = core.step(plant.time, *plant.joint_states())
        plant.step(cmd.pressures, 2)
        if plant.time >= LEAD_IN:
            q_ref = ref.sample(np.array([plant.time]))[0][0]
            worst = np.maximum(worst, np.abs(plant.ground_truth()[0] - q_ref))
    assert core.stats["recoveries"] == 0 and core.stats["approaches"] == 0
    return np.degrees(worst)


@pytest.mark.parametrize("friction_nm", [0.05, 0.0])
def test_the_scapula_figures_are_set_by_coulomb_friction(friction_nm):
    err = joint_sine_errors(joint_coulomb_friction=friction_nm)
    print(f"Coulomb friction {friction_nm} N m: max |e| (deg) {np.round(err, 3)}")
    if friction_nm > 0:
        assert err[0] > 3 * PAPER_FUZZY_SCAPULA_DEG[0]          # the miss of the benchmark
    else:
        assert np.all(err[:3] <= PAPER_FUZZY_SCAPULA_DEG), err[:3]
