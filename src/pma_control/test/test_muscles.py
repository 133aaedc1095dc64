"""
The per-step muscle evaluation equals ShoulderModel's checked methods.

The evaluation is an adapter over ShoulderModel.muscle_geometry; pma_description checks
ShoulderModel's methods against MuJoCo and finite differences.
"""

import numpy as np
from pma_control.muscles import MuscleEvaluator
import pytest


def test_matches_shoulder_model_over_the_joint_box(model, rng):
    ev = MuscleEvaluator(model)
    lim = model.params.joint_limit_rad
    for q in rng.uniform(-1.5 * lim, 1.5 * lim, size=(40, 6)):
        st = ev.evaluate(q)
        np.testing.assert_allclose(st.lengths, model.muscle_lengths(q), rtol=0, atol=1e-14)
        np.testing.assert_allclose(st.contractions, model.contractions(q), atol=1e-13)
        np.testing.assert_allclose(ev.jacobian(st), model.muscle_jacobian(q), atol=1e-14)
        np.testing.assert_allclose(st.f_max, model.max_tensions(q), rtol=1e-12)
        tensions = rng.uniform(-50, 900, model.n_muscles)
        np.testing.assert_allclose(ev.pressures(tensions, st.contractions),
                                   model.muscle_pressure(tensions, q), rtol=1e-12, atol=1e-6)
        f = rng.uniform(0, 300, model.n_muscles)
        np.testing.assert_allclose(st.torque_map @ f, model.muscle_torque(q, f), atol=1e-13)


def test_torque_map_blocks_are_views_of_the_hinges(model):
    st = MuscleEvaluator(model).evaluate(np.full(6, 0.05))
    a1, a2 = st.torque_maps
    assert a1.shape == (3, 4) and a2.shape == (3, 6)
    assert np.all(st.torque_map[:3, 4:] == 0) and np.all(st.torque_map[3:, :4] == 0)
    np.testing.assert_array_equal(st.torque_map[:3, :4], a1)


def test_force_law_is_the_models_to_the_last_bit(model, rng):
    """
    Shape and pressures evaluate the shoulder's TonduLopez law with its constants taken once.

    The same operations, the same bits, over and beyond the working range and for tensions
    the law must clamp (negative, NaN, inf, beyond reach).
    """
    ev = MuscleEvaluator(model)
    law = model.params.muscles[0].type.force_model
    zero = law.zero_force_contraction()
    for _ in range(200):
        eps = rng.uniform(-0.1, 0.35, model.n_muscles)
        eps[rng.integers(model.n_muscles)] = zero          # exactly at the zero-force point
        np.testing.assert_array_equal(ev.shape(eps), law.shape(eps))
        f = rng.uniform(-100, 2000, model.n_muscles)
        for bad in (np.nan, np.inf, -np.inf):
            if rng.random() < 0.2:
                f[rng.integers(model.n_muscles)] = bad
        np.testing.assert_array_equal(ev.pressures(f, eps, ev.shape(eps)),
                                      law.pressure(f, eps, ev.p_max))
        np.testing.assert_array_equal(ev.pressures(f, eps), law.pressure(f, eps, ev.p_max))


def test_state_carries_the_law_at_its_length(model):
    ev = MuscleEvaluator(model)
    q = np.full(6, 0.05)
    st = ev.evaluate(q)
    np.testing.assert_array_equal(st.shape, ev.shape(st.contractions))
    np.testing.assert_array_equal(st.f_max, ev.p_max * st.shape)
    lengths, a = model.muscle_geometry(q)
    np.testing.assert_array_equal(st.lengths, lengths)
    np.testing.assert_array_equal(st.torque_map, a)


def test_a_force_scale_scales_the_law_and_its_pressures(model):
    from pma_control.muscles import MuscleEvaluator
    plain, scaled = MuscleEvaluator(model), MuscleEvaluator(model)
    k = np.linspace(0.7, 1.2, model.n_muscles)
    scaled.set_force_scale(k)
    q = np.full(6, 0.05)
    a, b = plain.evaluate(q), scaled.evaluate(q)
    np.testing.assert_allclose(b.f_max, k * a.f_max, rtol=1e-14)
    tensions = np.full(model.n_muscles, 80.0)
    # the pressure that gives a tension from a k-times stronger muscle is 1/k of the law's
    np.testing.assert_allclose(scaled.pressures(tensions, b.contractions, b.shape),
                               plain.pressures(tensions / k, a.contractions, a.shape),
                               rtol=1e-13)
    scaled.set_force_scale(np.ones(model.n_muscles))
    assert scaled.force_scale is None
    for bad in (np.ones(3), np.r_[np.zeros(1), np.ones(model.n_muscles - 1)],
                np.full(model.n_muscles, np.nan)):
        with pytest.raises(ValueError, match='force scale'):
            scaled.set_force_scale(bad)


def test_a_threshold_raises_every_pressure_and_lowers_f_max(model):
    """F = shape (p - p_th): P(F) is the law's plus p_th, F_max is shape (p_max - p_th)."""
    plain, raised = MuscleEvaluator(model), MuscleEvaluator(model)
    t0 = np.linspace(1e4, 5e4, model.n_muscles)
    t1 = np.linspace(1e6, 3e6, model.n_muscles)
    raised.set_threshold(t0, t1)
    q = np.full(6, 0.05)
    a, b = plain.evaluate(q), raised.evaluate(q)
    th = np.maximum(t0 + t1 * a.contractions, 0.0)
    np.testing.assert_array_equal(b.shape, a.shape)
    np.testing.assert_allclose(b.f_max, a.shape * (plain.p_max - th), rtol=1e-12)
    tensions = np.full(model.n_muscles, 80.0)
    np.testing.assert_allclose(raised.pressures(tensions, b.contractions, b.shape),
                               plain.pressures(tensions, a.contractions, a.shape) + th,
                               rtol=1e-12)
    # the slow path (a muscle that cannot pull) adds it where the muscle can pull
    shape = b.shape.copy()
    shape[0] = 0.0
    slow = raised.pressures(tensions, b.contractions, shape)
    np.testing.assert_allclose(slow[1:], plain.pressures(tensions, a.contractions,
                                                         a.shape)[1:] + th[1:], rtol=1e-12)
    assert raised.max_forces(b.contractions) == pytest.approx(b.f_max)
    for bad in ((np.ones(3), t1), (t0, -t1), (np.full(model.n_muscles, np.nan), t1),
                (np.full(model.n_muscles, 9e5), t1)):
        with pytest.raises(ValueError, match='threshold'):
            raised.set_threshold(*bad)
    raised.set_threshold(np.zeros(model.n_muscles), np.zeros(model.n_muscles))
    assert raised.evaluate_step(q.tolist(), tensions.tolist()) == \
        plain.evaluate_step(q.tolist(), tensions.tolist())


def _sums(rows, target):
    """ActiveSetQP._dual_free's sums: A A^T (upper triangle) and A target, by sum()."""
    a0, a1, a2 = rows

    def dot(u, v):
        return sum(x * y for x, y in zip(u, v))

    return (dot(a0, a0), dot(a0, a1), dot(a0, a2), dot(a1, a1), dot(a1, a2), dot(a2, a2),
            dot(a0, target), dot(a1, target), dot(a2, target))


@pytest.mark.parametrize('scaled, threshold', [(False, False), (True, False), (True, True)])
def test_the_steps_one_pass_is_evaluate_lists_to_the_last_bit(model, rng, scaled, threshold):
    """
    evaluate_step (the control step's) gives evaluate_lists' values, bit for bit.

    Rows, contractions, F_max, shape; and per hinge the allocation's sums (A A^T, A target)
    as sum() adds them, over and beyond the joint box, with and without a force scale and a
    threshold pressure.
    """
    ev = MuscleEvaluator(model)
    if scaled:
        ev.set_force_scale(rng.uniform(0.6, 1.3, model.n_muscles))
    if threshold:
        ev.set_threshold(rng.uniform(0.0, 5e4, model.n_muscles),
                         rng.uniform(0.0, 4e6, model.n_muscles))
    lim = model.params.joint_limit_rad
    k = ev.hinge_slices[0].stop
    for q in rng.uniform(-1.5 * lim, 1.5 * lim, size=(200, 6)):
        q = q.tolist()
        target = rng.uniform(0, 200, model.n_muscles).tolist()
        blocks, eps, f_max, shape, grams = ev.evaluate_step(q, target)
        _, blocks0, eps0, f_max0, shape0 = ev.evaluate_lists(q)
        assert (blocks, eps, f_max, shape) == (blocks0, eps0, f_max0, shape0)
        assert grams == (_sums(blocks0[0], target[:k]), _sums(blocks0[1], target[k:]))


def test_a_restored_force_scale_restores_the_step_constants(model):
    """ControllerCore.configure puts force_scale back on a refused config: evaluate_step too."""
    ev, plain = MuscleEvaluator(model), MuscleEvaluator(model)
    q, target = [0.05] * 6, [60.0] * model.n_muscles
    old = ev.force_scale
    ev.set_force_scale(np.full(model.n_muscles, 0.7))
    assert ev.evaluate_step(q, target)[2] != plain.evaluate_step(q, target)[2]
    ev.force_scale = old
    assert ev.evaluate_step(q, target) == plain.evaluate_step(q, target)
