"""The disturbance observer: on a known unit-mass joint, then in the controller's loop."""

import math

import numpy as np
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.disturbance import DisturbanceObserver
import pytest
from rigid_plant import DEG, paper_trajectory, simulate, tracking_error

DT = 0.002


def run_unit_mass(observer, disturbance, torque, delay_s, seconds, dt=DT):
    """
    Observe a unit mass per joint, qdd = tau(t - delay_s) + w(t); return (t, w_hat) arrays.

    torque(t) and disturbance(t): lists of the joints' values. Semi-implicit steps of dt / 10.
    """
    n = observer.n
    qd = [0.0] * n
    sub = 10
    h = dt / sub
    history = []                              # (t, torque) as commanded
    out_t, out_w = [], []
    t = 0.0
    for _ in range(int(round(seconds / dt))):
        accel = observer.acceleration(t, qd)
        w_hat = observer.estimate(t, accel, [0.0] * n)        # M = 1, h = 0
        tau = torque(t)
        observer.record(t, tau)
        history.append((t, tau))
        out_t.append(t)
        out_w.append(list(w_hat))
        for k in range(sub):
            s = t + k * h
            applied = [0.0] * n
            for tc, x in history:
                if tc <= s - delay_s + 1e-12:
                    applied = x
            qd = [v + h * (a + d) for v, a, d in zip(qd, applied, disturbance(s))]
        t += dt
    return np.array(out_t), np.array(out_w)


def test_estimates_a_constant_disturbance_through_its_filter():
    """Off every grid: 0.37 N m on one joint, -1.13 on the other, at 3.3 Hz."""
    obs = DisturbanceObserver(3.3, 0.0, [5.0, 5.0])
    w = [0.37, -1.13]
    t, w_hat = run_unit_mass(obs, lambda t: w, lambda t: [0.2, -0.1], 0.0, 1.0)
    T = 1.0 / (2 * math.pi * 3.3)
    settled = t > 6 * T
    assert np.allclose(w_hat[settled], w, atol=0.01 * 1.13)
    # a first-order filter from its start, which takes the first torque as applied already
    # (an arm at rest under it): w - (w + tau) e^(-t / T), within a step
    tau = np.array([0.2, -0.1])
    for k in (1, 2):
        i = np.searchsorted(t, k * T)
        expected = w - (w + tau) * math.exp(-t[i] / T)
        assert np.allclose(w_hat[i], expected, atol=0.04 * 1.23), (k, w_hat[i], expected)


def test_a_torque_on_its_way_is_not_a_disturbance():
    """A commanded torque step reaches the mass 17 ms later: the matched delay sees none."""
    step = lambda t: [0.0] if t < 0.2 else [1.5]             # noqa: E731
    none = lambda t: [0.0]                                   # noqa: E731
    _, matched = run_unit_mass(DisturbanceObserver(4.0, 0.017, [5.0]), none, step, 0.017, 0.6)
    _, blind = run_unit_mass(DisturbanceObserver(4.0, 0.0, [5.0]), none, step, 0.017, 0.6)
    assert np.abs(matched).max() < 0.03 * 1.5
    assert np.abs(blind).max() > 0.1 * 1.5                  # the delay is what it waits for


def test_the_estimate_is_bounded_and_restarts_after_a_gap():
    obs = DisturbanceObserver(5.0, 0.0, [0.25])
    _, w_hat = run_unit_mass(obs, lambda t: [1.0], lambda t: [0.0], 0.0, 0.5)
    assert w_hat[-1][0] == pytest.approx(0.25)              # held at its limit
    obs.acceleration(10.0, [0.0])                           # 9.5 s later: a new start
    assert obs.estimate(10.0, [3.0], [1.0]) == [0.0]
    assert DisturbanceObserver(0.0, 0.0, [1.0]).active is False


def test_a_non_finite_input_restarts_it_and_is_not_passed_on():
    obs = DisturbanceObserver(5.0, 0.0, [1.0, 1.0])
    run_unit_mass(obs, lambda t: [0.5, -0.5], lambda t: [0.0, 0.0], 0.0, 0.2)
    assert obs.estimate(0.202, [float('nan'), 0.0], [0.0, 0.0]) == [0.0, 0.0]
    obs.record(0.202, [0.0, 0.0])
    obs.acceleration(0.204, [0.0, 0.0])
    assert obs.estimate(0.204, [0.1, 0.0], [0.0, 0.0]) == [0.0, 0.0]   # no record kept


@pytest.mark.parametrize('bad', [{'bandwidth_hz': -1.0}, {'delay_s': float('nan')},
                                 {'limit_nm': [1.0, -0.5]}])
def test_refuses_bad_settings(bad):
    args = {'bandwidth_hz': 2.0, 'delay_s': 0.01, 'limit_nm': [1.0, 1.0]}
    args.update(bad)
    with pytest.raises(ValueError, match='disturbance observer'):
        DisturbanceObserver(**args)


def _track_weaker_muscles(model, bandwidth_hz, seconds=4.0):
    """
    Return the worst joint error (rad) after 1.5 s on the paper's sines.

    Muscles 25 % weaker than the model, behind 30 ms + 5 ms valves; the PD law (no integral),
    no recovery.
    """
    trajectory = paper_trajectory(duration=seconds)
    cfg = default_config(law='ctc').with_(ki=np.zeros(6), approach_recover_error_rad=1.0,
                                          disturbance_observer_bandwidth_hz=bandwidth_hz,
                                          disturbance_observer_delay_s=0.01)
    core = ControllerCore(model, cfg)
    core.set_reference(trajectory, 0.0)
    first = core.step(0.0, np.zeros(6), np.zeros(6)).pressures
    ts, qs, _, diverged = simulate(
        model, lambda t, q, qd: core.step(t, q, qd).pressures, seconds,
        actuate=lambda q, p: 0.75 * model.muscle_torque(q, model.muscle_force(p, q)),
        start=first, lag_s=0.03, delay_s=0.005, trajectory=trajectory)
    assert not diverged and core.stats['steps'] == 2001 and not core.stats['holds']
    return tracking_error(trajectory, ts, qs, 1.5).max()


def test_the_observer_holds_what_the_model_misses(model):
    """
    Cut the PD law's error on muscles 25 % weaker to about a third, at 8 Hz.

    The worst joint after the lead-in, measured: 2.44 -> 0.85 deg.

    The default integral action does better on this plant (0.12 deg), and the two together
    worse (2.7 deg at 4 Hz): why the observer is off by default (README).
    """
    pd_error = _track_weaker_muscles(model, 0.0)
    dob_error = _track_weaker_muscles(model, 8.0)
    print(f'worst joint after 1.5 s: {pd_error / DEG:.3f} deg without the observer, '
          f'{dob_error / DEG:.3f} deg with it (8 Hz)')
    assert dob_error < 0.5 * pd_error
