"""
The control step's fast forms against the slow forms they replace, along random steps.

The step reads the fuzzy table (FuzzyTable: the inference's closed form), gets M(q) u + h(q, qd)
from Pinocchio's RNEA, evaluates the muscles and the allocation's sums in one pass
(MuscleEvaluator.evaluate_step), solves the allocation from those sums and filters and clamps
the pressures in one pass (LagCompensator.apply_clamped). A second core steps through the slow
forms instead: the exact inference, crba + nonLinearEffects and the matrix product,
evaluate_lists and the allocation's own sums, apply and then the clamp. Their commands agree
to rounding: 1e-9 relative (1e-14 measured) everywhere but in the tensions of saturated
hinges, where the allocation solves a nearly singular block (a torque 1 ulp away moves them by
up to 1e-7 relative, in the slow forms alone), and in what follows them through the pressures'
filter: there 1e-6.
"""

import math

import numpy as np
import pinocchio as pin
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.laws import FuzzyTuner
import pytest
from rigid_plant import paper_trajectory

CALIBRATION = {'friction.coulomb_nm': [0.037] * 6, 'friction.viscous_nm_s_rad': [0.048] * 6,
               'muscle_force_scale': [0.72] * 10}


def _slow(core):
    """Make core step through the slow forms (see the module docstring)."""
    core.tuner = FuzzyTuner(core.config.factors, core.fuzzy, exact=True)
    crba, nle = pin.crba, pin.nonLinearEffects
    core._rnea = lambda pm, pd, q, qd, u: crba(pm, pd, q) @ u + nle(pm, pd, q, qd)
    muscles, comp = core.muscles, core.compensator

    def evaluate_step(q, target):
        _, blocks, eps, f_max, shape = muscles.evaluate_lists(q)
        return blocks, eps, f_max, shape, None

    muscles.evaluate_step = evaluate_step
    comp.apply_clamped = lambda t, x, top: [0.0 if v < 0.0 else hi if v > hi else v
                                            for v, hi in zip(comp.apply(t, x), top)]
    return core


@pytest.mark.parametrize('params', [
    {'law': 'fuzzy'}, {'law': 'ctc'}, {'law': 'fuzzy', **CALIBRATION},  # saturates
    {'law': 'fuzzy', 'state_prediction.max_age_s': 0.01, 'pressure_feedback.gain': 0.5},
    {'law': 'fuzzy', 'allocation_solver': 'proxsuite'}], ids=['fuzzy', 'ctc', 'calibrated',
                                                              'prediction_feedback', 'proxsuite'])
def test_the_fast_step_is_the_slow_one_to_rounding(model, rng, params):
    # the states move from the first step on: no wait for the arm to rest
    params = {'approach.start_rate_rad_s': 10.0, **params}
    fast, slow = (ControllerCore(model, default_config(**params)) for _ in range(2))
    _slow(slow)
    traj = paper_trajectory()
    for core in (fast, slow):
        core.set_reference(traj, 0.0)
    saturated = False
    statuses = set()
    for k in range(1500):
        t = 0.002 * k + (0.5 if k >= 1000 else 0.0)        # a gap: the filter restarts
        q, qd, _ = traj.sample(t)
        noise = (0.2, 0.8, 0.5)[k // 500]                  # deg: recoveries in the middle
        q = q + rng.normal(scale=math.radians(noise), size=6)
        qd = qd + rng.normal(scale=0.3, size=6)
        if k == 700:
            q = q + 0.1                                     # a push: a recovery approach
        p = rng.uniform(1e5, 3e5, 10) if k % 3 else None
        a, b = (core.step(t, q, qd, pressure=p, stamp=t - 0.004) for core in (fast, slow))
        assert a.status == b.status
        statuses.add(a.status)
        np.testing.assert_allclose(a.torque, b.torque, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(a.kp, b.kp, rtol=1e-9)
        np.testing.assert_allclose(a.kd, b.kd, rtol=1e-9)
        assert a.saturated == b.saturated
        saturated = saturated or any(a.saturated)
        # a saturated hinge's tensions, and after one the filtered pressures: the QP's rounding
        rtol = 1e-6 if saturated else 1e-9
        np.testing.assert_allclose(a.tensions, b.tensions, rtol=rtol, atol=1e-9)
        np.testing.assert_allclose(a.pressures, b.pressures, rtol=rtol, atol=1e-6)
        np.testing.assert_allclose(a.residual, b.residual, rtol=0,
                                   atol=1e-12 + rtol * np.max(np.abs(b.torque)))
    assert fast.stats == slow.stats and fast.stats['recoveries'] >= 1
    assert statuses == {'track'}
