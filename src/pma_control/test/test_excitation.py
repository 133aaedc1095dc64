"""
excitation.py and the core's co-contraction excitation: the muscles swing, the torque stays.

The per-muscle calibration needs the muscles of a hinge to pull in ratios that joint motion
alone does not vary (test_calibration.py); the excitation moves the allocation's target.
"""

import math

import numpy as np
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.excitation import angular_frequencies, co_contraction_target, periods, STEP
from pma_control.reference import Trajectory
import pytest


def test_each_muscle_of_a_hinge_swings_at_its_own_period():
    T = periods(6, 1.3)
    assert T[0] == pytest.approx(1.3) and T[5] == pytest.approx(1.3 * (1 + 5 * STEP))
    # over the 12 s calibration run no two of a hinge swing together (measured: 0.2 at most)
    t = np.arange(0.0, 12.0, 0.002)
    for n in (4, 6):
        c = np.corrcoef([np.sin(2 * np.pi * t / x) for x in periods(n, 1.3)])
        np.fill_diagonal(c, 0.0)
        assert np.max(np.abs(c)) < 0.4
    w = angular_frequencies((4, 6), 1.3)
    assert len(w) == 10 and w[0] == w[4] == pytest.approx(2 * np.pi / 1.3)
    f_pre = [60.0] * 10
    assert co_contraction_target(f_pre, 0.0, 0.5, w) == f_pre
    quarter = co_contraction_target(f_pre, 1.3 / 4, 0.5, w)
    assert quarter[0] == pytest.approx(90.0)                 # the first at its crest
    assert all(60.0 < f < 90.0 for f in quarter[1:4])
    with pytest.raises(ValueError, match='amplitude'):
        co_contraction_target(f_pre, 0.0, -0.1, w)
    with pytest.raises(ValueError, match='period'):
        periods(6, 0.0)


def _hold_reference():
    t = np.linspace(0.0, 30.0, 301)
    zeros = np.zeros((t.size, 6))
    return Trajectory.from_arrays(t, zeros, zeros, zeros)


def test_the_excitation_moves_the_tensions_not_the_torque(model):
    """At one state: the same torque with and without it, other tensions over time."""
    plain = ControllerCore(model, default_config(law='ctc'))
    swung = ControllerCore(model, default_config(**{'law': 'ctc',
                                                    'excitation.co_contraction': 0.5}))
    q = np.radians([1.0, -2.0, 0.5, 0.3, 2.0, -1.0])
    qd = np.zeros(6)
    tensions = []
    for core in (plain, swung):
        core.set_reference(_hold_reference(), start_time=0.0)
    for t in np.arange(0.0, 4.0, 0.1):
        a = plain.step(float(t), q, qd)
        b = swung.step(float(t), q, qd)
        np.testing.assert_allclose(b.torque, a.torque, atol=1e-9)
        # the allocation meets the torque exactly in both
        np.testing.assert_allclose(b.residual, 0.0, atol=1e-6)
        np.testing.assert_allclose(a.residual, 0.0, atol=1e-6)
        assert np.all(b.pressures <= plain.p_max) and np.all(b.pressures >= 0.0)
        tensions.append(b.tensions - a.tensions)
    swing = np.ptp(np.array(tensions), axis=0)
    # every muscle's tension swings by tens of newtons (60 N pretension, +-50 %)
    assert np.all(swing > 5.0), swing
    assert math.isclose(float(np.max(np.abs(tensions[0]))), 0.0, abs_tol=1e-6)   # t = 0


def test_the_excitation_off_is_the_plain_step(model):
    off = ControllerCore(model, default_config(**{'excitation.co_contraction': 0.0,
                                                  'excitation.period_s': 7.0}))
    plain = ControllerCore(model, default_config())
    q = np.radians([1.0, -2.0, 0.5, 0.3, 2.0, -1.0])
    for core in (off, plain):
        core.set_reference(_hold_reference(), start_time=0.0)
    for t in (0.0, 0.002, 0.5):
        assert np.array_equal(off.step(t, q, np.zeros(6)).pressures,
                              plain.step(t, q, np.zeros(6)).pressures)
    with pytest.raises(ValueError, match='excitation.co_contraction'):
        default_config(**{'excitation.co_contraction': 1.5})
