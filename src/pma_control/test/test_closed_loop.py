"""
Closed loop on the rigid Pinocchio model.

The laws track the paper's trajectory, the paper's gains fail behind the valve lag, the
defaults (with the lag compensation) hold it.
"""

import numpy as np
import pinocchio as pin
from pma_control.config_file import default_config, default_params
from pma_control.controller_core import ControllerCore
from pma_control.laws import (
    ctc_torque,
    derive_fuzzy_factors,
    FuzzyTuner,
    LagCompensator,
    paper_gains,
)
import pytest
from rigid_plant import DEG, paper_trajectory, simulate, tracking_error

LAG, DELAY = 0.03, 0.005          # the benchmark plant's valves


def _paper_config(law, kp, kd, lag_s, filter_s, ki=np.zeros(6), **fields):
    """Return the defaults with these gains and lead filter, and no integral (PD)."""
    return default_config(law=law).with_(
        kp=kp, kd=kd, factors=derive_fuzzy_factors(kp, kd), pretension_n=0.0,
        lag_compensation_valve_lag_s=lag_s, lag_compensation_filter_s=filter_s, ki=ki, **fields)


@pytest.fixture(scope='module')
def defaults():
    p = default_params()
    return (np.array(p['kp']), np.array(p['kd']), p['lag_compensation.valve_lag_s'],
            p['lag_compensation.filter_s'])


@pytest.fixture(scope='module')
def trajectory():
    return paper_trajectory()


def _law(model, trajectory, kp, kd, fuzzy, compensation=(0.0, 0.0), exact=True):
    pm, pd = model.pinocchio
    tuner = FuzzyTuner(derive_fuzzy_factors(kp, kd), exact=exact)
    comp = LagCompensator(*compensation)

    def law(t, q, qd):
        q_d, qd_d, qdd_d = trajectory.sample(t)
        e, e_dot = q_d - q, qd_d - qd
        kmp, kmd = tuner.gains(e, e_dot, kp, kd)[:2] if fuzzy else (kp, kd)
        tau = ctc_torque(pin.crba(pm, pd, q).copy(), pin.nonLinearEffects(pm, pd, q, qd).copy(),
                         qdd_d, e, e_dot, kmp, kmd)
        return comp.apply(t, tau)
    return law


@pytest.mark.parametrize('fuzzy', [False, True], ids=['ctc', 'fuzzy'])
def test_without_lag_both_gain_sets_track(model, trajectory, defaults, fuzzy):
    for kp, kd in (paper_gains(), defaults[:2]):
        ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, fuzzy), 4.0)
        assert not diverged
        assert np.all(tracking_error(trajectory, ts, qs) < 0.5 * DEG)
        assert np.all(tracking_error(trajectory, ts, qs, 1.0) < 0.05 * DEG)


@pytest.mark.parametrize('fuzzy', [False, True], ids=['ctc', 'fuzzy'])
def test_paper_gains_diverge_behind_the_valve_lag(model, trajectory, fuzzy):
    kp, kd = paper_gains()
    for comp in ((0.0, 0.0), (LAG, 0.005)):
        ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, fuzzy, comp), 2.0,
                                       lag_s=LAG, delay_s=DELAY)
        assert diverged


def test_defaults_diverge_without_the_lag_compensation(model, trajectory, defaults):
    kp, kd, _, _ = defaults
    ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, False), 2.0,
                                   lag_s=LAG, delay_s=DELAY)
    assert diverged


@pytest.mark.parametrize('fuzzy', [False, True], ids=['ctc', 'fuzzy'])
def test_defaults_track_behind_the_valve_lag(model, trajectory, defaults, fuzzy):
    kp, kd, ta, tf = defaults
    ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, fuzzy, (ta, tf)), 4.0,
                                   lag_s=LAG, delay_s=DELAY)
    assert not diverged
    assert np.all(tracking_error(trajectory, ts, qs) < 0.8 * DEG)
    assert np.all(tracking_error(trajectory, ts, qs, 1.0) < 0.5 * DEG)


def test_the_lookup_table_tracks_as_the_exact_inference(model, trajectory, defaults):
    """
    Check the fuzzy law behind the valve lag with the lookup table and the exact inference.

    The tuner's lookup table and the exact inference give the same tracking, to 1e-4 degree
    (about 2e-5 measured).
    """
    kp, kd, ta, tf = defaults
    errors = []
    for exact in (False, True):
        ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, True, (ta, tf),
                                                   exact=exact), 4.0, lag_s=LAG, delay_s=DELAY)
        assert not diverged
        errors.append(np.abs(np.array([trajectory.sample(t)[0] for t in ts]) - qs))
    assert np.max(errors[0]) < 0.8 * DEG
    assert np.max(np.abs(errors[0] - errors[1])) < 1e-4 * DEG


@pytest.mark.parametrize('true_lag', [0.02, 0.045])
def test_defaults_tolerate_a_misidentified_lag(model, trajectory, defaults, true_lag):
    kp, kd, ta, tf = defaults
    ts, qs, _, diverged = simulate(model, _law(model, trajectory, kp, kd, True, (ta, tf)), 4.0,
                                   lag_s=true_lag, delay_s=DELAY)
    assert not diverged                     # stable, less accurate: about 1.2 deg at 45 ms
    assert np.all(tracking_error(trajectory, ts, qs, 1.0) < 1.5 * DEG)


def test_full_controller_drives_the_muscles_behind_lagging_valves(model, trajectory, defaults):
    """
    Drive ControllerCore's pressures through a 30 ms + 5 ms valve into the muscles.

    Into the muscles' static force (pma_description's model): the shoulder tracks, within the
    muscles' reach.
    """
    kp, kd, ta, tf = defaults
    core = ControllerCore(model, _paper_config('fuzzy', kp, kd, ta, tf))
    core.set_reference(trajectory, 0.0)
    first = core.step(0.0, np.zeros(6), np.zeros(6)).pressures
    commands = []

    def controller(t, q, qd):
        commands.append(core.step(t, q, qd))
        return commands[-1].pressures

    def muscles(q, pressures):
        return model.muscle_torque(q, model.muscle_force(pressures, q))

    ts, qs, _, diverged = simulate(model, controller, 3.0, actuate=muscles, start=first,
                                   lag_s=LAG, delay_s=DELAY)
    assert not diverged
    assert all(c.status == 'track' for c in commands)
    assert not any(any(c.saturated) for c in commands)
    assert np.all(tracking_error(trajectory, ts, qs, 1.0) < 1.0 * DEG)
    pressures = np.array([c.pressures for c in commands])
    assert np.all(pressures >= 0) and np.all(pressures <= model.p_max)


@pytest.fixture(scope='module')
def default_ki():
    p = default_params()
    return np.array(p['ki']), p['integral_limit']


def test_integral_action_removes_the_error_of_weaker_muscles(model, defaults, default_ki):
    """
    Check muscles 15 % weaker than the model behind the valve lag.

    The PD laws leave a steady error at a held pose; the default integral action removes it
    (and stays stable).
    """
    kp, kd, ta, tf = defaults
    ki, limit = default_ki
    hold = np.array([0.0, 0.1, -0.1, 0.0, 0.1, 0.05])
    traj = paper_trajectory().from_arrays([0.0, 1.0], [hold, hold])

    def muscles(q, pressures):
        return 0.85 * model.muscle_torque(q, model.muscle_force(pressures, q))

    errors = {}
    for name, gain in (('pd', np.zeros(6)), ('pid', ki)):
        core = ControllerCore(model, _paper_config('ctc', kp, kd, ta, tf, ki=gain,
                                                   integral_limit=limit))
        core.set_reference(traj, 0.0)
        first = core.step(0.0, np.zeros(6), np.zeros(6)).pressures
        ts, qs, _, diverged = simulate(model, lambda t, q, qd: core.step(t, q, qd).pressures,
                                       3.0, actuate=muscles, start=first, lag_s=LAG,
                                       delay_s=DELAY)
        assert not diverged, name
        errors[name] = np.abs(qs[ts >= 2.5] - hold).max(axis=0)
    assert errors['pd'].max() > 0.1 * DEG, errors          # the mismatch is felt without it
    assert np.all(errors['pid'] < 0.2 * errors['pd'] + 0.01 * DEG), errors


def test_integral_gain_has_a_stability_margin(model, defaults, default_ki):
    """1.2 times the default integral gain still holds the weaker-muscle case without diverging."""
    kp, kd, ta, tf = defaults
    ki, limit = default_ki
    hold = np.array([0.0, 0.1, -0.1, 0.0, 0.1, 0.05])
    traj = paper_trajectory().from_arrays([0.0, 1.0], [hold, hold])
    core = ControllerCore(model, _paper_config('ctc', kp, kd, ta, tf, ki=1.2 * ki,
                                               integral_limit=limit))
    core.set_reference(traj, 0.0)
    first = core.step(0.0, np.zeros(6), np.zeros(6)).pressures
    _, _, _, diverged = simulate(
        model, lambda t, q, qd: core.step(t, q, qd).pressures, 3.0,
        actuate=lambda q, p: 0.85 * model.muscle_torque(q, model.muscle_force(p, q)),
        start=first, lag_s=LAG, delay_s=DELAY)
    assert not diverged
