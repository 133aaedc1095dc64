"""
calibration.py: the rig's muscle force scale and joint friction, fitted from a run.

Synthetic runs are built from known parameters with the model itself (the torque a trajectory
needs, plus the friction, minus the offsets, divided by the force scale, allocated to the
muscles and turned into pressures): the fit must give the parameters back. The closed loop on
the benchmark plant is in pma_bringup's test_paper_bar.py.
"""

import numpy as np
import pinocchio
from pma_control.allocation import MuscleAllocator
from pma_control.calibration import CalibrationError, fit_calibration
from pma_control.friction import JointFriction
from pma_control.muscles import MuscleEvaluator
import pytest

DT = 0.002


def excitation(t):
    """Two sines on each y and z joint (as pma_planner's excitation), the x joints still."""
    w = 2 * np.pi * 0.25 * np.array([[1.0, 1.2, 1.4, 1.6], [2.3, 2.9, 3.1, 2.5]])
    a, tt = np.radians(3.0), t[:, None]
    q, qd, qdd = (np.zeros((t.size, 6)) for _ in range(3))
    cols = [1, 2, 4, 5]
    q[:, cols] = a * (np.sin(w[0] * tt) + np.sin(w[1] * tt))
    qd[:, cols] = a * (w[0] * np.cos(w[0] * tt) + w[1] * np.cos(w[1] * tt))
    qdd[:, cols] = -a * (w[0] ** 2 * np.sin(w[0] * tt) + w[1] ** 2 * np.sin(w[1] * tt))
    return q, qd, qdd


def synthetic_run(model, k, friction, offsets, seconds=8.0):
    t = np.arange(0.0, seconds, DT)
    q, qd, qdd = excitation(t)
    pm, pd = model.pinocchio
    muscles = MuscleEvaluator(model)
    home = muscles.evaluate(np.zeros(6))
    alloc = MuscleAllocator(model.hinge_slices, model.params.min_tension_n,
                            np.full(model.n_muscles, model.params.pretension_n), home)
    p = np.empty((t.size, model.n_muscles))
    for i in range(t.size):
        need = pinocchio.rnea(pm, pd, q[i], qd[i], qdd[i])
        need = need + friction.torque(q[i], qd[i]) - offsets       # what the muscles give
        state = muscles.evaluate(q[i])
        tensions = alloc.allocate(need / np.repeat(k, 3), state).tensions   # A F = need / k
        p[i] = tensions / state.shape                                 # the law: F = P shape
    return q, qd, p


@pytest.fixture(scope='module')
def truth():
    return (np.array([0.8, 0.9]), JointFriction(np.r_[np.full(3, 0.04), np.full(3, 0.03)],
                                                np.r_[np.full(3, 0.05), np.full(3, 0.02)],
                                                0.016), np.r_[0.01, -0.02, 0.0, 0.005, 0.01, 0.0])


def test_the_fit_gives_back_the_parameters_of_a_synthetic_run(model, truth):
    k, friction, offsets = truth
    q, qd, p = synthetic_run(model, k, friction, offsets)
    cal = fit_calibration(model, q, qd, p, DT)
    assert cal.friction.velocity_rad_s == pytest.approx(0.016)     # found on the grid
    np.testing.assert_allclose(cal.force_scale, k, rtol=0.01)
    np.testing.assert_allclose(cal.friction.coulomb_nm, friction.coulomb_nm, rtol=0.05)
    np.testing.assert_allclose(cal.friction.viscous_nm_s_rad, friction.viscous_nm_s_rad,
                               rtol=0.1, atol=0.002)
    np.testing.assert_allclose(cal.offsets_nm, offsets, atol=0.002)
    assert np.all(cal.rms_residual_nm < 0.1 * cal.rms_uncalibrated_nm)
    params = cal.controller_params()
    assert params['muscle_force_scale'] == pytest.approx(
        [cal.force_scale[0]] * 4 + [cal.force_scale[1]] * 6)
    assert set(params) == {'friction.coulomb_nm', 'friction.viscous_nm_s_rad',
                           'friction.velocity_rad_s', 'muscle_force_scale'}


def test_a_run_without_friction_fits_none(model):
    k = np.array([1.1, 0.95])
    none = JointFriction(np.zeros(6), np.zeros(6), 0.01)
    q, qd, p = synthetic_run(model, k, none, np.zeros(6), seconds=4.0)
    cal = fit_calibration(model, q, qd, p, DT, velocity_rad_s=0.01)
    np.testing.assert_allclose(cal.force_scale, k, rtol=0.01)
    assert np.all(cal.friction.coulomb_nm < 0.003)
    assert cal.friction.velocity_rad_s == 0.01


def test_bad_runs_are_refused_with_the_reason(model):
    n = 1000
    q, qd, p = np.zeros((n, 6)), np.zeros((n, 6)), np.full((n, model.n_muscles), 1e5)
    with pytest.raises(CalibrationError, match='hardly moved'):
        fit_calibration(model, q, qd, p, DT)
    with pytest.raises(CalibrationError, match='at least'):
        fit_calibration(model, q[:50], qd[:50], p[:50], DT)
    with pytest.raises(CalibrationError, match='pressures'):
        fit_calibration(model, q, qd, p[:, :9], DT)
    bad = qd.copy()
    bad[10, 2] = np.nan
    with pytest.raises(CalibrationError, match='NaN'):
        fit_calibration(model, q, bad, p, DT)
    with pytest.raises(CalibrationError, match='period'):
        fit_calibration(model, q, qd, p, 0.0)
    with pytest.raises(CalibrationError, match='velocity_rad_s'):
        fit_calibration(model, q, qd, p, DT, velocity_rad_s=-1.0)


# ------------------------------------------------------------------ one force scale per muscle
#: per-muscle truth off any grid: the family's 0.81-0.99 spread
MUSCLE_K = np.array([0.83, 0.95, 0.88, 0.91, 0.86, 0.97, 0.89, 0.84, 0.93, 0.9])


def muscle_run(model, k, friction, offsets, cocontraction_n, noise_pa, seconds=8.0, seed=3):
    """
    Return a synthetic run of per-muscle scales k with co-contraction and sensor noise.

    The allocation's tensions plus, per hinge, sines of cocontraction_n (N) along the null
    space of its torque map (one frequency per direction): the same torque, other forces.
    Pressures p = F / (k shape), read with white noise of noise_pa (Pa).
    """
    from scipy.linalg import null_space
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, seconds, DT)
    q, qd, qdd = excitation(t)
    pm, pd = model.pinocchio
    muscles = MuscleEvaluator(model)
    alloc = MuscleAllocator(model.hinge_slices, model.params.min_tension_n,
                            np.full(model.n_muscles, model.params.pretension_n),
                            muscles.evaluate(np.zeros(6)))
    freqs = 0.37 * (1.0 + np.arange(model.n_muscles))
    p = np.empty((t.size, model.n_muscles))
    for i in range(t.size):
        need = pinocchio.rnea(pm, pd, q[i], qd[i], qdd[i]) + friction.torque(q[i], qd[i]) \
            - offsets
        state = muscles.evaluate(q[i])
        tensions = alloc.allocate(need, state).tensions.copy()
        for h, sl in enumerate(model.hinge_slices):
            null = null_space(state.torque_maps[h])
            tensions[sl] += null @ (cocontraction_n
                                    * np.sin(2 * np.pi * freqs[sl][:null.shape[1]] * t[i]))
        p[i] = tensions / (k * state.shape) + noise_pa * rng.standard_normal(model.n_muscles)
    return q, qd, p


def test_co_contraction_tells_the_muscles_of_a_hinge_apart(model, truth):
    """
    Check each muscle's scale is fitted within 2.5 % from a noisy run with co-contraction.

    Without it, the same noise leaves the humerus muscles off by several percent and their
    inflation (confusion with the other unknowns) is several times larger.
    """
    _, friction, offsets = truth
    q, qd, p = muscle_run(model, MUSCLE_K, friction, offsets, 20.0, 500.0)
    cal = fit_calibration(model, q, qd, p, DT, per_muscle=True)
    np.testing.assert_allclose(cal.muscle_scale, MUSCLE_K, rtol=0.025)
    assert np.all(cal.muscle_scale_std < 0.01 * cal.muscle_scale)
    assert cal.controller_params()['muscle_force_scale'] == pytest.approx(cal.muscle_scale)
    summary = cal.summary()
    assert len(summary['muscle_force_scale_std']) == model.n_muscles
    q, qd, p = muscle_run(model, MUSCLE_K, friction, offsets, 0.0, 500.0)
    plain = fit_calibration(model, q, qd, p, DT, per_muscle=True, max_scale_std=1.0)
    humerus = model.hinge_slices[1]
    worst = np.max(np.abs(plain.muscle_scale[humerus] / MUSCLE_K[humerus] - 1))
    assert worst > 2 * np.max(np.abs(cal.muscle_scale[humerus] / MUSCLE_K[humerus] - 1))
    # measured: median inflation 11300 without, 2600 with co-contraction
    assert np.median(plain.muscle_scale_inflation[humerus]) > \
        2 * np.median(cal.muscle_scale_inflation[humerus])
    with pytest.raises(CalibrationError, match=r'cannot tell the muscles of a hinge apart: '
                                               r'force scales of pma_\d+ \('):
        fit_calibration(model, q, qd, p, DT, per_muscle=True, max_scale_std=0.005)


def test_sensor_noise_does_not_bias_the_hinge_scales(model, truth):
    """Check 500 Pa of pressure noise leaves the per-hinge scales within 2 % (smoothed)."""
    k, friction, offsets = truth
    q, qd, p = synthetic_run(model, k, friction, offsets)
    rng = np.random.default_rng(5)
    cal = fit_calibration(model, q, qd, p + 500.0 * rng.standard_normal(p.shape), DT)
    np.testing.assert_allclose(cal.force_scale, k, rtol=0.02)


# ------------------------------------------------------------------ the threshold pressure
def test_the_threshold_pressure_is_fitted_per_hinge(model, truth):
    """
    Check a synthetic rig whose muscles pull k shape (p - t0 - t1 eps) gives k, t0, t1 back.

    Values off any grid; 500 Pa of sensor noise. Measured: k within 1.3 %, t0 within 2.5 %, t1
    within 0.1 %.
    """
    _, friction, offsets = truth
    k = np.array([0.9] * 4 + [0.85] * 6)
    q, qd, p = muscle_run(model, k, friction, offsets, 20.0, 500.0)
    muscles = MuscleEvaluator(model)
    eps = np.array([muscles.evaluate(x).contractions for x in q])
    t0, t1 = 31000.0, 2.3e6
    cal = fit_calibration(model, q, qd, p + t0 + t1 * eps, DT, threshold=True)
    np.testing.assert_allclose(cal.force_scale, [0.9, 0.85], rtol=0.03)
    np.testing.assert_allclose(cal.threshold_rest_pa, t0, rtol=0.05)
    np.testing.assert_allclose(cal.threshold_per_contraction_pa, t1, rtol=0.01)
    params = cal.controller_params()
    assert params['muscle_threshold.rest_pa'] == pytest.approx(
        [cal.threshold_rest_pa[0]] * 4 + [cal.threshold_rest_pa[1]] * 6)
    assert len(params['muscle_threshold.per_contraction_pa']) == model.n_muscles
    assert np.all(cal.rms_residual_nm < 0.1 * cal.rms_uncalibrated_nm)
    # the law without a threshold cannot describe them: refused, naming the remedy
    with pytest.raises(CalibrationError, match='pma-calibrate --threshold'):
        fit_calibration(model, q, qd, p + t0 + t1 * eps, DT)
    with pytest.raises(CalibrationError, match='per hinge'):
        fit_calibration(model, q, qd, p, DT, threshold=True, per_muscle=True)


def test_an_implausible_fit_is_refused_by_name(model, truth):
    """
    Check scales beyond the plausible range are refused, naming the muscles.

    Pressures 100x the law's give scales of 0.01 (below the controller's 0.05), 3x 0.3 (below
    the plausible 0.4); 1.5x (0.6) is a rig's.
    """
    k, friction, offsets = truth
    q, qd, p = synthetic_run(model, k, friction, offsets, seconds=4.0)
    for factor in (100.0, 3.0):
        with pytest.raises(CalibrationError, match=r'muscle_force_scale is outside the plausible '
                                                   r'range \[0.4, 2.5\] \(pma_1 0\.'):
            fit_calibration(model, q, qd, factor * p, DT, velocity_rad_s=0.016)
    cal = fit_calibration(model, q, qd, 1.5 * p, DT, velocity_rad_s=0.016)
    np.testing.assert_allclose(cal.force_scale, k / 1.5, rtol=0.02)
