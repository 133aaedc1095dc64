"""
Muscle force allocation against independent solvers.

Proxsuite with the hard equality when the torque is reachable, scipy's bounded least squares
for the closest reachable torque.
"""

import numpy as np
from pma_control.allocation import ActiveSetQP, MuscleAllocator, penalty_eps, ProxsuiteHinge
from pma_control.muscles import MuscleEvaluator
import proxsuite
import pytest
from scipy.optimize import lsq_linear

F_PRE = 60.0


@pytest.fixture(scope='module')
def evaluator(model):
    return MuscleEvaluator(model)


def _allocator(model, evaluator, solver):
    return MuscleAllocator(evaluator.hinge_slices, model.params.min_tension_n,
                           np.full(model.n_muscles, F_PRE), evaluator.evaluate(np.zeros(6)),
                           solver)


def _hard_equality(a, tau, lower, upper):
    """Min 1/2 |F - F_pre|^2 s.t. A F = tau, bounds (proxsuite, no penalty)."""
    n = a.shape[1]
    qp = proxsuite.proxqp.dense.QP(n, 3, 0, True)
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    qp.init(np.eye(n), -np.full(n, F_PRE), a, tau, None, None, None, lower, upper)
    qp.solve()
    return np.array(qp.results.x)


def _cases(model, evaluator, rng, n, scale):
    lim = model.params.joint_limit_rad
    for _ in range(n):
        q = rng.uniform(-lim, lim, 6)
        yield q, evaluator.evaluate(q), rng.normal(size=6) * scale


@pytest.mark.parametrize('solver', MuscleAllocator.SOLVERS)
def test_reachable_torque_is_met_closest_to_the_pretension(model, evaluator, rng, solver):
    alloc = _allocator(model, evaluator, solver)
    met = 0
    for q, st, tau in _cases(model, evaluator, rng, 60, 0.5):
        lower, upper = alloc.bounds(st.f_max)
        res = alloc.allocate(tau, st)
        for h, sl in enumerate(evaluator.hinge_slices):
            a, t = st.torque_maps[h], tau[3 * h:3 * h + 3]
            if lsq_linear(a, t, bounds=(lower[sl], upper[sl]), tol=1e-12).cost > 1e-16:
                continue                                  # not reachable: other test
            met += 1
            assert not res.saturated[h]
            assert np.linalg.norm(res.residual[3 * h:3 * h + 3]) < 1e-6
            np.testing.assert_allclose(res.tensions[sl], _hard_equality(a, t, lower[sl],
                                                                        upper[sl]), atol=1e-4)
    assert met >= 80                                      # most of the 120 hinge cases


@pytest.mark.parametrize('solver', MuscleAllocator.SOLVERS)
def test_unreachable_torque_gives_the_closest_reachable_one(model, evaluator, rng, solver):
    alloc = _allocator(model, evaluator, solver)
    flagged = 0
    for q, st, tau in _cases(model, evaluator, rng, 40, 6.0):
        lower, upper = alloc.bounds(st.f_max)
        res = alloc.allocate(tau, st)
        for h, sl in enumerate(evaluator.hinge_slices):
            a, t = st.torque_maps[h], tau[3 * h:3 * h + 3]
            best = lsq_linear(a, t, bounds=(lower[sl], upper[sl]), tol=1e-12)
            closest = np.linalg.norm(a @ best.x - t)
            got = np.linalg.norm(res.residual[3 * h:3 * h + 3])
            assert got <= closest + 1e-6
            if closest > 1e-3:
                flagged += 1
                assert res.saturated[h]
                # among the tensions giving that torque, the ones closest to the pretension
                reached = a @ res.tensions[sl]
                np.testing.assert_allclose(res.tensions[sl],
                                           _hard_equality(a, reached, lower[sl], upper[sl]),
                                           atol=1e-3)
    assert flagged >= 20


@pytest.mark.parametrize('solver', MuscleAllocator.SOLVERS)
def test_bounds_always_hold_and_nothing_raises(model, evaluator, rng, solver):
    alloc = _allocator(model, evaluator, solver)
    for scale in (0.0, 0.1, 1.0, 10.0, 1e3, 1e8):
        for q, st, tau in _cases(model, evaluator, rng, 10, scale):
            lower, upper = alloc.bounds(st.f_max)
            res = alloc.allocate(tau, st)
            assert np.all(res.tensions >= lower) and np.all(res.tensions <= upper)
            np.testing.assert_allclose(res.torque(tau), st.torque_map @ res.tensions, atol=1e-9)
            assert not (res.at_max & res.at_min & (upper > lower)).any()


def test_both_solvers_agree(model, evaluator, rng):
    a1, a2 = (_allocator(model, evaluator, s) for s in MuscleAllocator.SOLVERS)
    for q, st, tau in _cases(model, evaluator, rng, 40, 2.0):
        np.testing.assert_allclose(a1.allocate(tau, st).tensions, a2.allocate(tau, st).tensions,
                                   atol=1e-6)


def test_warm_started_steps_equal_cold_solves(model, evaluator, rng):
    """Along a smooth motion the warm path (previous working sets) gives the cold result."""
    alloc = _allocator(model, evaluator, 'active_set')
    home = evaluator.evaluate(np.zeros(6))
    eps = [penalty_eps(b) for b in home.torque_maps]
    t = np.linspace(0, 2, 200)
    for k, tk in enumerate(t):
        q = 0.15 * np.sin(tk * np.array([1.0, 2.0, 3.0, 1.5, 2.5, 0.5]))
        tau = np.array([0.3, -1.5, 1.0, 0.2, -0.8, 0.6]) * np.sin(2 * tk + 0.3)
        st = evaluator.evaluate(q)
        res = alloc.allocate(tau, st)
        lower, upper = alloc.bounds(st.f_max)
        for h, sl in enumerate(evaluator.hinge_slices):
            cold = ActiveSetQP(sl.stop - sl.start, [eps[h]] * 3).solve(
                st.torque_maps[h], tau[3 * h:3 * h + 3], lower[sl], upper[sl],
                np.full(sl.stop - sl.start, F_PRE))
            assert cold.converged
            np.testing.assert_allclose(res.tensions[sl], cold.tensions, atol=1e-7)


def test_a_muscle_without_reach_is_pinned_at_its_maximum(model, evaluator):
    alloc = _allocator(model, evaluator, 'active_set')
    st = evaluator.evaluate(np.zeros(6))
    st.f_max[2] = 5.0                         # below F_min: as if nearly fully contracted
    res = alloc.allocate(np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]), st)
    assert res.tensions[2] == pytest.approx(5.0)
    assert res.converged


def test_one_hinge_alone_and_through_proxsuite(model, evaluator, rng):
    """
    Check the per-hinge problem against the two-hinge allocation.

    Solved alone (active set, cold) and by proxsuite + polish, it agrees with the two-hinge
    allocation.
    """
    alloc = _allocator(model, evaluator, 'active_set')
    eps = [penalty_eps(b) for b in evaluator.evaluate(np.zeros(6)).torque_maps]
    for q, st, tau in _cases(model, evaluator, rng, 20, 3.0):
        both = alloc.allocate(tau, st)
        lower, upper = alloc.bounds(st.f_max)
        for h, sl in enumerate(evaluator.hinge_slices):
            args = (st.torque_maps[h], tau[3 * h:3 * h + 3], lower[sl], upper[sl],
                    np.full(sl.stop - sl.start, F_PRE))
            alone = ActiveSetQP(sl.stop - sl.start, [eps[h]] * 3).solve(*args)
            prox = ProxsuiteHinge(sl.stop - sl.start, eps[h]).solve(*args)
            # (1e-4 N: a saturated hinge with two free muscles solves a nearly singular block)
            np.testing.assert_allclose(alone.tensions, both.tensions[sl], atol=1e-4)
            np.testing.assert_allclose(prox.tensions, both.tensions[sl], atol=1e-4)
            assert alone.saturated == both.saturated[h]


def test_unknown_solver_is_named(model, evaluator):
    with pytest.raises(ValueError, match='osqp'):
        _allocator(model, evaluator, 'osqp')


def _step_inputs(model, evaluator, alloc, q, tau):
    """allocate_lists' arguments as the control step makes them (MuscleEvaluator.evaluate_step)."""
    blocks, _, f_max, _, grams = evaluator.evaluate_step(q.tolist(), alloc._f_pre)
    return tau.tolist(), blocks, f_max, grams


@pytest.mark.parametrize('solver', MuscleAllocator.SOLVERS)
def test_the_steps_sums_give_the_same_allocation_to_the_last_bit(model, evaluator, rng, solver):
    """
    With evaluate_step's sums (grams) the allocation is the one without, bit for bit.

    Along random steps (reachable, saturated, pinned muscles), each allocator warm-started from
    its own previous working sets.
    """
    with_sums, without = (_allocator(model, evaluator, solver) for _ in range(2))
    lim = model.params.joint_limit_rad
    for k in range(300):
        q = rng.uniform(-lim, lim, 6)
        tau = rng.normal(size=6) * (0.3 if k % 3 else 4.0)
        args = _step_inputs(model, evaluator, with_sums, q, tau)
        if k % 50 == 7:
            args[2][1] = 5.0                    # below F_min: pinned at its F_max
        a = with_sums.allocate_lists(*args)
        b = without.allocate_lists(*args[:3])
        np.testing.assert_array_equal(a.tensions, b.tensions)
        np.testing.assert_array_equal(a.residual, b.residual)
        assert a.saturated == b.saturated and a.converged == b.converged
        assert [q.state for q in with_sums.qps] == [q.state for q in without.qps]


def test_any_previous_working_set_gives_the_cold_solution(model, evaluator, rng):
    """
    Warm starts from any working set (the previous step's) end at the cold solve's solution.

    Random working sets before each solve, with and without the step's sums: the exact QP's
    solution (to rounding of the sums' order: 1e-9 N, 1e-7 N where a saturated hinge solves a
    nearly singular block), and a residual tau - A F.
    """
    alloc = _allocator(model, evaluator, 'active_set')
    eps = [penalty_eps(b) for b in evaluator.evaluate(np.zeros(6)).torque_maps]
    lim = model.params.joint_limit_rad
    for k in range(300):
        q = rng.uniform(-lim, lim, 6)
        tau = rng.normal(size=6) * (0.3 if k % 2 else 3.0)
        st = evaluator.evaluate(q)
        lower, upper = alloc.bounds(st.f_max)
        for qp in alloc.qps:
            qp.state = rng.integers(-1, 2, qp.n).tolist()
        args = _step_inputs(model, evaluator, alloc, q, tau)
        res = alloc.allocate_lists(*(args if k % 2 else args[:3]))
        for h, sl in enumerate(evaluator.hinge_slices):
            cold = ActiveSetQP(sl.stop - sl.start, [eps[h]] * 3).solve(
                st.torque_maps[h], tau[3 * h:3 * h + 3], lower[sl], upper[sl],
                np.full(sl.stop - sl.start, F_PRE))
            assert cold.converged
            np.testing.assert_allclose(res.tensions[sl], cold.tensions,
                                       atol=1e-7 if res.saturated[h] else 1e-9)
        np.testing.assert_allclose(res.residual, tau - st.torque_map @ res.tensions,
                                   rtol=0, atol=1e-12)
