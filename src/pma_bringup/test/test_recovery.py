"""The controller's approach and recovery on the simulated rig, in process (deterministic).

The rig's plant (valve lag and delay, joint friction, ball-joint stops) under the controller's
defaults, with the loop's measured delay added on the joint states. The arm is vented for a
moment mid-task (the bridge's watchdog after a stalled controller) and falls: the controller
must bring it back to the reference, not enter a limit cycle between the stops. With the full
gains during the approach (approach.gain_scale 1) and 16 ms of delay it does enter one: the
reason for the default (0.85). A controller that starts while the vented arm is still falling
(the bridge vents until the controller's first command) and approaches at once enters one too
behind 16-20 ms of delay: the reason it waits for the arm to rest (approach.start_rate_rad_s).
"""

import numpy as np
import pytest

from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.reference import Trajectory
from pma_description import ShoulderModel
from pma_sim.plant import Plant
from pma_sim.plant_file import parse_plant

RIG = {"valve_time_constant_s": 0.03, "valve_delay_s": 0.005, "joint_stop_rad": 0.25,
       "joint_viscous_friction": 0.05, "joint_coulomb_friction": 0.05}
TARGET = np.radians([3.0, -3.0, 2.0, 4.0, -4.0, 3.0])
PERIOD = 0.002                  # 500 Hz, two 1 kHz physics steps per control step


def _reference():
    t = np.linspace(0.0, 2.0, 41)
    s = t / 2.0
    return Trajectory.from_arrays(t, np.outer(3 * s ** 2 - 2 * s ** 3, TARGET))


def run(delay_s, vent_s, gain_scale=None, seconds=9.0, plant_keys=None, falling_s=0.0,
        overrides=None):
    """Track, vent the valves for vent_s at 3 s, go on; (final |q - target| max, core).
    falling_s: the valves vented and the controller not yet running for the first falling_s
    (a graph whose controller starts after the bridge)."""
    model = ShoulderModel.load()
    over = {} if gain_scale is None else {"approach.gain_scale": gain_scale}
    over.update(overrides or {})
    core = ControllerCore(model, default_config(**over))
    p0 = model.muscle_pressure(np.full(model.n_muscles, model.params.pretension_n), np.zeros(6))
    plant = Plant(model.params, parse_plant(RIG if plant_keys is None else plant_keys), 1000.0,
                  p0)
    core.set_reference(_reference())
    lag = int(round(delay_s / PERIOD))
    states = []
    for k in range(int(seconds / PERIOD)):
        states.append(plant.joint_states())
        q, qd = states[max(0, len(states) - 1 - lag)]
        if plant.time < falling_s:
            plant.step(np.zeros(model.n_muscles), 2)
            continue
        cmd = core.step(plant.time, q, qd)
        vented = 3.0 <= plant.time < 3.0 + vent_s
        plant.step(np.zeros(model.n_muscles) if vented else cmd.pressures, 2)
        assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
    return np.abs(plant.ground_truth()[0] - TARGET).max(), core


@pytest.mark.parametrize("delay_s", [0.0, 0.008])
def test_a_vented_arm_comes_back_to_its_reference(delay_s):
    err, core = run(delay_s, vent_s=0.3)
    assert core.stats["recoveries"] >= 1            # it did fall beyond 3 deg
    assert err < np.radians(1.0), (np.degrees(err), dict(core.stats))


def test_full_gains_during_the_approach_enter_a_limit_cycle():
    err, core = run(0.016, vent_s=0.3, gain_scale=1.0)
    assert err > np.radians(5.0), (np.degrees(err), dict(core.stats))
    err, core = run(0.016, vent_s=0.3)
    assert err < np.radians(1.0), (np.degrees(err), dict(core.stats))


def test_delay_margin_of_the_defaults():
    # The README's figures: with the rig's joint friction the default loop holds 12 ms of added
    # delay; without any friction (valve lag only) 8 ms already make it diverge.
    err, core = run(0.012, vent_s=0.0, seconds=5.0)
    assert err < np.radians(1.0) and core.stats["recoveries"] == 0, np.degrees(err)
    frictionless = {"valve_time_constant_s": 0.03, "valve_delay_s": 0.005, "joint_stop_rad": 0.25}
    err, core = run(0.008, vent_s=0.0, seconds=5.0, plant_keys=frictionless)
    assert err > np.radians(5.0) or core.stats["recoveries"] > 10, (np.degrees(err),
                                                                     dict(core.stats))
    err, core = run(0.0, vent_s=0.0, seconds=5.0, plant_keys=frictionless)
    assert err < np.radians(1.0), np.degrees(err)


@pytest.mark.parametrize("delay_s", [0.016, 0.02])
def test_a_reference_begun_on_a_falling_arm_waits_for_it_to_rest(delay_s):
    """The controller starts 0.15 s after the valves were vented: the arm falls at about
    3 rad/s. Approached at once (the wait off), the loop ends in a limit cycle between the stops
    (hundreds of recoveries); waiting for the arm to rest it reaches the reference."""
    at_once, core = run(delay_s, vent_s=0.0, seconds=8.0, falling_s=0.15,
                        overrides={"approach.start_rate_rad_s": 10.0})
    assert at_once > np.radians(5.0) and core.stats["recoveries"] > 100, (
        np.degrees(at_once), dict(core.stats))
    err, core = run(delay_s, vent_s=0.0, seconds=8.0, falling_s=0.15)
    assert core.stats["start_waits"] > 0
    assert err < np.radians(1.0) and core.stats["recoveries"] <= 2, (np.degrees(err),
                                                                     dict(core.stats))
