"""The per-step muscle evaluation (an adapter over ShoulderModel.muscle_geometry) equals
ShoulderModel's checked methods, which pma_description checks against MuJoCo and finite
differences."""

import numpy as np

from pma_control.muscles import MuscleEvaluator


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
