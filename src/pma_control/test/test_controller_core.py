"""ControllerCore: pretension before a reference, tracking, and bad input held and counted."""

import numpy as np
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.laws import derive_fuzzy_factors
import pytest
from rigid_plant import paper_trajectory

KP, KD = np.full(6, 800.0), np.full(6, 68.0)


def _config(law='fuzzy', **kw):
    """Return the paper's PD laws behind the 30 ms lead filter, fields changed by kw."""
    base = {'kp': KP, 'kd': KD, 'factors': derive_fuzzy_factors(KP, KD), 'ki': np.zeros(6),
            'pretension_n': 0.0, 'lag_compensation_valve_lag_s': 0.03,
            'lag_compensation_filter_s': 0.005}
    base.update(kw)
    return default_config(law=law).with_(**base)


@pytest.fixture
def core(model):
    return ControllerCore(model, _config())


def test_pretension_before_a_reference(core, model):
    cmd = core.step(0.0, np.zeros(6), np.zeros(6))
    assert cmd.status == 'pretension'
    np.testing.assert_allclose(cmd.tensions, model.params.pretension_n)
    np.testing.assert_allclose(cmd.pressures, model.muscle_pressure(cmd.tensions, np.zeros(6)))
    np.testing.assert_allclose(cmd.torque, model.muscle_torque(np.zeros(6), cmd.tensions),
                               atol=1e-12)


def test_pretension_parameter_overrides_the_model(model):
    core = ControllerCore(model, _config(pretension_n=80.0))
    assert np.allclose(core.step(0.0, np.zeros(6), np.zeros(6)).tensions, 80.0)


def test_tracking_command_realizes_the_law_torque(core, model):
    core.set_reference(paper_trajectory(), start_time=None)
    q = np.full(6, 0.01)
    first = core.step(5.0, q, np.zeros(6))            # starts the reference at t = 5
    assert first.status == 'track' and core.reference_time(5.5) == pytest.approx(0.5)
    cmd = core.step(5.002, q, np.zeros(6))
    np.testing.assert_allclose(model.muscle_torque(q, cmd.tensions), cmd.torque, atol=1e-6)
    assert not any(cmd.saturated)
    assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
    assert not np.allclose(cmd.kp, KP)                # fuzzy tuning in use


def test_ctc_uses_the_fixed_gains(model):
    core = ControllerCore(model, _config('ctc'))
    core.set_reference(paper_trajectory(), 0.0)
    cmd = core.step(0.1, np.full(6, 0.01), np.zeros(6))
    np.testing.assert_array_equal(cmd.kp, KP)
    np.testing.assert_array_equal(cmd.kd, KD)


def test_a_clock_that_goes_back_restarts_the_filter_and_the_integral(model):
    """
    Check that after the clock starts again the commands are those of a fresh core.

    The lead filter and the integral restart, not the frozen pressures of the filter's old time.
    """
    cfg = _config(ki=np.full(6, 10000.0))
    core, fresh = ControllerCore(model, cfg), ControllerCore(model, cfg)
    core.set_reference(paper_trajectory(), 0.0)
    fresh.set_reference(paper_trajectory(), 0.0)
    for k in range(100):                               # 0.2 s from t = 10 s with an error
        core.step(10.0 + 0.002 * k, np.full(6, 0.01), np.zeros(6))
    assert np.any(core.integral != 0)
    for k in range(1, 30):                             # the clock started again at 0
        q = np.full(6, 0.01 * np.sin(k / 5))
        a, b = core.step(0.002 * k, q, np.zeros(6)), fresh.step(0.002 * k, q, np.zeros(6))
        assert a.status == 'track'
        np.testing.assert_allclose(a.pressures, b.pressures, rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(core.integral, fresh.integral, rtol=1e-12, atol=1e-15)
    assert core.stats['clock_jumps_back'] == 1
    repeated = core.step(a.t, np.full(6, 0.03), np.zeros(6))       # a repeated stamp
    np.testing.assert_array_equal(repeated.pressures, a.pressures)


@pytest.mark.parametrize('q,qd,reason', [
    (np.full(6, np.nan), np.zeros(6), 'non_finite'),
    (np.zeros(6), np.array([0, 0, np.inf, 0, 0, 0]), 'non_finite'),
    (np.full(6, 10.0), np.zeros(6), 'out_of_range'),
    (np.zeros(6), np.full(6, 1e6), 'out_of_range'),
    (np.zeros(5), np.zeros(6), 'wrong_size'),
    (np.zeros((6, 1)), np.zeros(6), 'wrong_size'),
    (['a'] * 6, np.zeros(6), 'wrong_type'),
])
def test_bad_states_hold_the_last_safe_command_and_count(core, q, qd, reason):
    core.set_reference(paper_trajectory(), 0.0)
    good = core.step(0.1, np.full(6, 0.01), np.zeros(6))
    held = core.step(0.102, q, qd)
    assert held.status == 'hold' and held.reason == reason and held.t == 0.102
    np.testing.assert_array_equal(held.pressures, good.pressures)
    assert core.rejections[reason] == 1


def test_a_bad_first_state_holds_the_pretension(core, model):
    held = core.step(0.0, np.full(6, np.nan), np.zeros(6))
    assert held.status == 'hold'
    np.testing.assert_allclose(held.tensions, model.params.pretension_n)


def test_hostile_states_never_leave_the_pressure_bounds(core, model, rng):
    core.set_reference(paper_trajectory(), 0.0)
    values = [np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 3.0, -3.0, 1e-300]
    for k in range(300):
        q = rng.choice(values, 6) if k % 3 else rng.uniform(-0.5, 0.5, 6)
        qd = rng.choice(values, 6) if k % 5 else rng.uniform(-5, 5, 6)
        cmd = core.step(0.002 * k, q, qd)
        assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
        assert np.all(np.isfinite(cmd.pressures))
    assert sum(core.rejections.values()) == sum(core.holds.values()) == core.stats['holds'] > 0


def test_invalid_configuration_is_refused_and_the_old_one_kept(core):
    with pytest.raises(ValueError, match='law'):
        core.configure(_config(law='pid'))
    with pytest.raises(ValueError, match='kp'):
        core.configure(_config(kp=np.full(5, 1.0)))
    with pytest.raises(ValueError, match='lag'):
        core.configure(_config(lag_compensation_filter_s=0.0))
    assert core.config.law == 'fuzzy'


# ------------------------------------------------------------------ property-based bad input
from hypothesis import given, HealthCheck, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402
from pma_control.reference import trajectory_from_points, TrajectoryError  # noqa: E402

HOSTILE = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, 1e-300, 1e300, -1e300, 3.2, -3.2, 49.0]))


@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(q=hnp.arrays(np.float64, st.integers(0, 8), elements=HOSTILE),
       qd=hnp.arrays(np.float64, st.integers(0, 8), elements=HOSTILE),
       t=st.one_of(st.floats(-1e9, 1e9), st.sampled_from([np.nan, np.inf])))
def test_any_state_gives_bounded_finite_pressures(model, q, qd, t):
    core = _CORE.setdefault('core', ControllerCore(model, _config()))
    if core.reference is None:
        core.set_reference(paper_trajectory(), 0.0)
    before = sum(core.rejections.values())
    cmd = core.step(t, q, qd)
    assert np.all(np.isfinite(cmd.pressures))
    assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
    assert (cmd.status == 'hold') == (sum(core.rejections.values()) == before + 1)


_CORE = {}
_NAMES = ('scapula_x', 'scapula_y', 'scapula_z', 'humerus_x', 'humerus_y', 'humerus_z')


@settings(max_examples=300, deadline=None)
@given(names=st.lists(st.sampled_from(_NAMES + ('elbow', '')), max_size=8),
       points=st.lists(st.tuples(st.one_of(st.floats(), st.integers(-5, 5)),
                                 st.lists(HOSTILE, max_size=8), st.lists(HOSTILE, max_size=8),
                                 st.lists(HOSTILE, max_size=8)), max_size=5))
def test_any_reference_is_parsed_or_rejected_with_a_reason(names, points):
    try:
        traj = trajectory_from_points(names, points, _NAMES)
    except TrajectoryError as exc:
        assert str(exc)
        return
    q, qd, qdd = traj.sample(0.5)
    assert q.shape == (6,) and np.all(np.isfinite(q)) and np.all(np.abs(q) <= np.pi)


def test_bench_runs(model):
    """bench.py is not a timed test; this only keeps it runnable."""
    from pma_control import bench
    med, p99, cpu = bench.step_timing(model, steps=20)
    assert 0 < med <= p99 and cpu > 0
    out = bench.fuzzy_vs_skfuzzy(sets=1)
    assert out['fuzzy_max_abs_diff_vs_skfuzzy'] < 1e-3


def test_friction_is_compensated_at_the_reference_velocity(model):
    """
    Check that the calibrated friction adds E^T f(qd_d + g e) to the law's torque.

    A joint whose reference stands still but that is off it gets the friction it must
    overcome to return.
    """
    from pma_control.friction import JointFriction
    friction = JointFriction(np.full(6, 0.05), np.full(6, 0.02), 0.01)
    plain = ControllerCore(model, _config('ctc'))
    comp = ControllerCore(model, _config('ctc', friction=friction, friction_reference_gain=10.0))
    traj = paper_trajectory()
    q = traj.sample(0.5)[0] + np.r_[0.01, -0.01, 0.0, 0.005, 0.0, 0.0]
    for core in (plain, comp):
        core.set_reference(traj, 0.0)
        core.step(0.0, traj.sample(0.0)[0], np.zeros(6))     # on the reference: no approach
    a, b = plain.step(0.5, q, np.zeros(6)), comp.step(0.5, q, np.zeros(6))
    assert comp.stats['approaches'] == comp.stats['recoveries'] == 0
    q_d, qd_d, _ = comp.scheduler.desired(0.5)
    np.testing.assert_allclose(b.torque - a.torque,
                               friction.torque(q, qd_d + 10.0 * (q_d - q)), rtol=1e-9,
                               atol=1e-12)
    assert np.abs(b.torque - a.torque).max() > 0.03
    np.testing.assert_allclose(model.muscle_torque(q, b.tensions), b.torque, atol=1e-6)


def test_a_weaker_muscle_scale_raises_the_pressures(model):
    weak = ControllerCore(model, _config('ctc', muscle_force_scale=np.full(model.n_muscles,
                                                                          0.8)))
    plain = ControllerCore(model, _config('ctc'))
    a = plain.pretension_command(0.0)
    b = weak.pretension_command(0.0)
    np.testing.assert_allclose(b.tensions, a.tensions)
    np.testing.assert_allclose(b.pressures, a.pressures / 0.8, rtol=1e-12)
    with pytest.raises(ValueError, match='force scale'):
        weak.configure(_config('ctc', muscle_force_scale=np.ones(3)))
    np.testing.assert_allclose(weak.pretension_command(0.0).pressures, b.pressures)


def test_pressure_feedback_adds_gain_times_the_pressure_error(model):
    """
    Check that the valves get p + g (p - p_measured), clamped to [0, p_max].

    A muscle without a reading (NaN) keeps p; a reading of the wrong size or infinite is
    counted and left out.
    """
    q = np.full(6, 0.01)
    ref = paper_trajectory()

    def first_two(gain, *measured):
        core = ControllerCore(model, _config(lag_compensation_valve_lag_s=0.0,
                                             pressure_feedback_gain=gain))
        core.set_reference(ref, 0.0)
        return [core.step(0.1 + 0.002 * i, q, np.zeros(6), m).pressures
                for i, m in enumerate(measured)], core
    (_, p_open), _ = first_two(0.0, None, None)        # no feedback
    measured = p_open - 1e4 * np.arange(10)            # the first equal, the others below
    measured[3] = np.nan
    (_, p), core = first_two(0.5, None, measured)
    want = p_open + 0.5 * 1e4 * np.arange(10)
    want[3] = p_open[3]
    np.testing.assert_allclose(p, np.minimum(want, model.p_max), rtol=0, atol=1e-6)
    (_, same), _ = first_two(0.0, None, measured)      # gain 0: the measurement is unused
    np.testing.assert_array_equal(same, p_open)
    (_, p_big), _ = first_two(0.5, None, np.zeros(10))  # far below: clamped at p_max
    assert np.all(p_big <= model.p_max) and np.all(p_big >= 0)
    for bad, key in ((np.zeros(9), 'pressure_wrong_size'),
                     (np.full(10, np.inf), 'pressure_non_finite')):
        (_, p_bad), core = first_two(0.5, None, bad)
        np.testing.assert_allclose(p_bad, p_open, atol=1e-6)
        assert core.rejections[key] == 1


@pytest.mark.parametrize('gain', [-0.1, 1.0, float('nan')])
def test_pressure_feedback_gain_must_be_below_one(model, gain):
    with pytest.raises(ValueError, match='pressure_feedback.gain'):
        ControllerCore(model, _config(pressure_feedback_gain=gain))


def test_state_prediction_carries_the_state_over_its_age():
    from pma_control.prediction import predict
    q, qd, qdd = [0.1, -0.2], [0.5, 1.0], [2.0, -4.0]
    qp, qdp = predict(q, qd, qdd, 0.01, 0.05)
    assert qp == pytest.approx([0.1 + 0.005 + 0.0001, -0.2 + 0.01 - 0.0002])
    assert qdp == pytest.approx([0.52, 0.96])
    assert predict(q, qd, qdd, 0.2, 0.05) == predict(q, qd, qdd, 0.05, 0.05)   # clipped
    for age, cap in ((0.01, 0.0), (-0.01, 0.05), (float('nan'), 0.05)):
        assert predict(q, qd, qdd, age, cap) == (q, qd)                   # unchanged


def test_a_stamped_state_is_stepped_as_its_prediction(model):
    # the state of 20 ms ago at stamp t - 0.02 gives the command of its prediction at t
    from pma_control.prediction import predict
    from pma_control.reference import Trajectory
    t_ref = np.linspace(0.0, 2.0, 21)
    traj = Trajectory.from_arrays(t_ref, np.outer(np.sin(t_ref), np.full(6, 0.05)))
    q, qd = np.full(6, 0.011), np.full(6, 0.04)
    on, off, ref = (ControllerCore(model, _config(state_prediction_max_age_s=cap))
                    for cap in (0.05, 0.0, 0.0))
    for core in (on, off, ref):
        core.set_reference(traj, 0.0)
        core.step(0.0, np.zeros(6), np.zeros(6))
    qdd = on.scheduler.desired(0.5)[2]
    qp, qdp = predict(q.tolist(), qd.tolist(), qdd, 0.02, 0.05)
    a = on.step(0.5, q, qd, stamp=0.48)
    b = ref.step(0.5, np.array(qp), np.array(qdp))
    c = off.step(0.5, q, qd, stamp=0.48)        # off: the state as if it were now
    assert a.status == b.status == c.status == 'track'
    np.testing.assert_allclose(a.torque, b.torque, rtol=1e-9, atol=1e-9)
    assert np.abs(a.torque - c.torque).max() > 1e-3
