"""The approach from the arm's pose to a new reference's first point, and the re-timing."""

from collections import Counter

import numpy as np
from pma_control.approach import Approach, MIN_APPROACH_S, needs_approach
from pma_control.config_file import default_config
from pma_control.controller_core import ControllerCore
from pma_control.laws import derive_fuzzy_factors
from pma_control.reference import Trajectory
from pma_control.scheduler import ReferenceScheduler
import pytest

KP, KD = np.full(6, 800.0), np.full(6, 68.0)
STOPS = np.array([-0.17, 0.19, 0.06, 0.0, 0.25, 0.05])     # where a vented arm rests (rad)


def _core(model, **kw):
    base = {'kp': KP, 'kd': KD, 'factors': derive_fuzzy_factors(KP, KD), 'ki': np.zeros(6),
            'pretension_n': 0.0, 'lag_compensation_valve_lag_s': 0.03,
            'lag_compensation_filter_s': 0.005}
    base.update(kw)
    return ControllerCore(model, default_config(law='fuzzy').with_(**base))


def _reference(target):
    t = np.linspace(0.0, 2.0, 41)
    s = t / 2.0
    return Trajectory.from_arrays(t, np.outer(3 * s ** 2 - 2 * s ** 3, target))


def test_quintic_rest_to_rest_within_the_speed():
    a = Approach(STOPS, np.zeros(6), speed_rad_s=0.25)
    assert a.duration == pytest.approx(1.875 * 0.25 / 0.25)
    t = np.linspace(-0.1, a.duration + 0.1, 2001)
    q, qd, qdd = (np.array(x) for x in zip(*(a.sample(x) for x in t)))
    np.testing.assert_allclose(q[0], STOPS)
    np.testing.assert_allclose(q[-1], 0.0, atol=1e-15)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-15)
    assert np.abs(qd).max() <= 0.25 + 1e-12
    assert np.abs(qd).max() >= 0.25 * 0.999            # the speed is used, not undercut
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], qd[5:-5], atol=2e-3)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[5:-5], qdd[5:-5], atol=2e-2)


def test_a_short_approach_lasts_its_minimum():
    assert Approach(np.zeros(6), np.full(6, 1e-3), 0.25).duration == MIN_APPROACH_S


def test_bad_approaches_are_refused():
    with pytest.raises(ValueError, match='finite'):
        Approach(np.full(6, np.nan), np.zeros(6), 0.25)
    with pytest.raises(ValueError, match='size'):
        Approach(np.zeros(5), np.zeros(6), 0.25)
    with pytest.raises(ValueError, match='speed'):
        Approach(np.zeros(6), np.ones(6), 0.0)


def test_threshold():
    assert not needs_approach(np.zeros(6), np.full(6, 0.01), 0.0175)
    assert needs_approach(np.zeros(6), np.r_[np.zeros(5), 0.02], 0.0175)


def test_a_reference_away_from_the_arm_begins_after_the_approach(model):
    core = _core(model)
    target = np.radians([3.0, -3.0, 2.0, 4.0, -4.0, 3.0])
    ref = _reference(target)
    core.set_reference(ref)
    t0 = 10.0
    first = core.step(t0, STOPS, np.zeros(6))
    assert first.status == 'track' and core.stats['approaches'] == 1
    T = core.approach.duration
    assert core.reference_time(t0) == pytest.approx(-T)
    # The law's target at the first step is the arm's own pose: no step of the error.
    np.testing.assert_allclose(core.approach.sample(0.0)[0], STOPS)
    # Halfway the desired pose is halfway; at the end the reference starts from its first point.
    mid = core.approach.sample(T / 2)[0]
    np.testing.assert_allclose(mid, STOPS / 2, atol=1e-12)
    core.step(t0 + T, np.zeros(6), np.zeros(6))
    assert core.reference_time(t0 + T) == pytest.approx(0.0)
    assert core.reference_time(t0 + T + 2.0) == pytest.approx(ref.duration)


def test_no_approach_when_the_arm_is_at_the_start(model):
    core = _core(model)
    core.set_reference(_reference(np.full(6, 0.05)))
    core.step(3.0, np.full(6, 0.005), np.zeros(6))
    assert core.approach is None and core.stats['approaches'] == 0
    assert core.reference_time(3.0) == 0.0


def test_an_absolute_start_later_than_the_approach_is_kept(model):
    core = _core(model)
    core.set_reference(_reference(np.full(6, 0.05)), start_time=20.0)
    core.step(10.0, STOPS, np.zeros(6))
    assert core.approach is not None and core.reference_time(10.0) == pytest.approx(-10.0)


def test_every_new_reference_is_checked_again(model):
    core = _core(model)
    core.set_reference(_reference(np.full(6, 0.05)))
    core.step(0.0, np.zeros(6), np.zeros(6))
    assert core.approach is None
    core.set_reference(_reference(np.full(6, 0.05)))
    core.step(5.0, STOPS, np.zeros(6))                  # the arm was pushed away meanwhile
    assert core.approach is not None and core.stats['approaches'] == 1


def test_bad_approach_settings_are_refused(model):
    with pytest.raises(ValueError, match='approach.speed'):
        _core(model, approach_speed_rad_s=0.0)
    with pytest.raises(ValueError, match='approach.threshold'):
        _core(model, approach_threshold_rad=float('nan'))


def test_an_arm_far_off_its_reference_pauses_it_and_approaches_from_where_it_is(model):
    core = _core(model, law='ctc')
    ref = _reference(np.full(6, 0.05))
    core.set_reference(ref)
    core.step(0.0, np.zeros(6), np.zeros(6))             # at the start: tracking at once
    assert core.approach is None
    q_ref = ref.sample(1.0)[0]
    assert core.step(1.0, q_ref, np.zeros(6)).kp[0] == pytest.approx(800.0)
    pushed = q_ref + np.r_[0.0, 0.0, 0.0, 0.0, np.radians(5.0), 0.0]   # vented, pushed
    cmd = core.step(1.002, pushed, np.zeros(6))
    assert core.stats['recoveries'] == 1
    # the law aims at where the arm is (no step of the error) with softer gains
    np.testing.assert_allclose(core.approach.sample(0.0)[0], pushed)
    assert (cmd.kp[0] == pytest.approx(800.0 * 0.85 ** 2)
            and cmd.kd[0] == pytest.approx(68.0 * 0.85))
    # the reference resumes where it paused once the approach has brought the arm back
    T = core.approach.duration
    np.testing.assert_allclose(core.approach.sample(T)[0], ref.sample(1.002)[0])
    assert core.reference_time(1.002 + T) == pytest.approx(1.002)
    assert core.approach_time_left(1.002) == pytest.approx(T)
    assert core.step(1.002 + T + 0.01, ref.sample(1.012)[0], np.zeros(6)).kp[0] == \
        pytest.approx(800.0)
    assert core.approach_time_left(1.002 + T + 0.01) == 0.0


def test_errors_within_the_bound_do_not_recover(model):
    core = _core(model)
    ref = _reference(np.full(6, 0.05))
    core.set_reference(ref)
    core.step(0.0, ref.sample(0.0)[0], np.zeros(6))
    for k in range(1, 100):
        t = 0.02 * k
        core.step(t, ref.sample(t)[0] + np.radians(2.5), np.zeros(6))   # 2.5 deg off
    assert core.stats['recoveries'] == 0 and core.approach is None


def test_bad_recovery_settings_are_refused(model):
    with pytest.raises(ValueError, match='recover_error_rad'):
        _core(model, approach_recover_error_rad=0.0)
    with pytest.raises(ValueError, match='approach.gain_scale'):
        _core(model, approach_gain_scale=1.5)


def test_an_approach_from_a_moving_arm_starts_at_its_velocity():
    v = np.array([0.1, -0.2, 0.0, 0.05, 0.3, -0.1])       # 0.3 is clipped to the speed 0.25
    a = Approach(STOPS, np.zeros(6), speed_rad_s=0.25, v_from=v)
    q0, qd0, qdd0 = a.sample(0.0)
    np.testing.assert_allclose(q0, STOPS)
    np.testing.assert_allclose(qd0, np.clip(v, -0.25, 0.25))
    np.testing.assert_allclose(qdd0, 0.0, atol=1e-12)
    q1, qd1, qdd1 = a.sample(a.duration)
    np.testing.assert_allclose(q1, 0.0, atol=1e-12)
    np.testing.assert_allclose(qd1, 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd1, 0.0, atol=1e-9)
    t = np.linspace(0.0, a.duration, 4001)
    q, qd, qdd = (np.array(x) for x in zip(*(a.sample(x) for x in t)))
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[5:-5], qd[5:-5], atol=1e-3)
    np.testing.assert_allclose(np.gradient(qd, t, axis=0)[5:-5], qdd[5:-5], atol=1e-2)
    with pytest.raises(ValueError, match='velocity'):
        Approach(STOPS, np.zeros(6), 0.25, v_from=np.full(6, np.nan))


def test_a_recovery_starts_from_the_arms_velocity(model):
    core = _core(model)
    ref = _reference(np.full(6, 0.05))
    core.set_reference(ref)
    core.step(0.0, np.zeros(6), np.zeros(6))
    falling = np.r_[0.0, 0.0, 0.0, 0.0, -0.2, 0.0]
    core.step(1.0, ref.sample(1.0)[0] + np.radians([0, 0, 0, 0, 5.0, 0]), falling)
    assert core.stats['recoveries'] == 1
    np.testing.assert_allclose(core.approach.sample(0.0)[1], falling)


def test_a_reference_begins_once_the_arm_rests(model):
    """
    A reference begins once the arm rests, or after start_wait_s.

    While any joint moves faster than start_rate_rad_s the pretension holds (counted); the
    reference begins, re-timed, at the first step the arm rests, or after start_wait_s.
    """
    core = ControllerCore(model, default_config(**{'approach.start_rate_rad_s': 0.2,
                                                   'approach.start_wait_s': 1.0}))
    traj = Trajectory.from_arrays(np.array([0.0, 1.0]), np.zeros((2, 6)))
    core.set_reference(traj)
    falling = np.r_[-3.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    for k in range(10):
        cmd = core.step(0.002 * k, np.full(6, -0.05), falling)
        assert cmd.status == 'pretension'
    assert core.stats['start_waits'] == 10 and core.reference_time(0.02) is None
    cmd = core.step(0.02, np.full(6, -0.05), np.full(6, 0.01))       # at rest now
    assert cmd.status == 'track' and core.stats['approaches'] == 1   # from where it lies
    # an arm that never comes to rest: the reference begins after start_wait_s
    core.set_reference(traj)
    t = 0.0
    while core.step(t, np.zeros(6), falling).status == 'pretension':
        t += 0.002
    assert t == pytest.approx(1.0, abs=0.003)


def test_the_scheduler_alone_waits_approaches_tracks_and_recovers():
    # the reference's schedule without a law or a plant: ReferenceScheduler on its own
    stats = Counter()
    sched = ReferenceScheduler(stats, default_config())
    ref = _reference(np.full(6, 0.05))
    sched.set(ref, start_time=1.0)
    assert sched.waits(0.0, [0.5] * 6) and stats['start_waits'] == 1      # still moving
    assert not sched.waits(0.01, [0.0] * 6)                               # at rest
    sched.begin(0.01, STOPS, np.zeros(6))           # away from the first point: approach
    assert stats['approaches'] == 1 and sched.approaching(0.02)
    end = sched.approach_end
    assert end >= 1.0 and sched.reference_time(end) == pytest.approx(0.0)
    np.testing.assert_allclose(sched.desired(end + 1.0)[0], ref.sample(1.0)[0])
    assert not sched.waits(end + 1.0, [9.0] * 6)                          # begun: no wait
    sched.recover(end + 1.0, np.zeros(6), np.zeros(6))   # pushed off: back to where it paused
    assert stats['recoveries'] == 1 and sched.approaching(end + 1.001)
    np.testing.assert_allclose(sched.desired(sched.approach_end)[0], ref.sample(1.0)[0],
                               atol=1e-12)
