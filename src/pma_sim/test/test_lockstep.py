"""The lockstep protocol and the real-time pacer as plain state machines."""

from pma_sim.lockstep import FINISHED, Lockstep, RealTimePacer, RUNNING, WAITING

P = 2_000_000   # 2 ms


def test_waits_for_the_graph_then_runs():
    ls = Lockstep(P, resend_s=1.0, wait_subscribers=2)
    assert ls.state == WAITING
    assert not ls.ready(0, 5)                 # no command publisher yet
    assert not ls.ready(1, 1)                 # not enough joint_states subscribers
    assert not ls.on_command(0)               # commands before t = 0 are stale
    assert ls.ready(1, 2)
    ls.published(0, wall_s=10.0)
    assert ls.state == RUNNING and ls.state_time_ns == 0


def test_waits_for_the_recorder_on_the_commands_too():
    """A recorder subscribes to the commands once it has seen their publisher: wait for it."""
    ls = Lockstep(P, resend_s=1.0, wait_subscribers=2, wait_command_subscribers=2)
    assert not ls.ready(1, 2, 0.0, command_subscribers=1)    # the simulator's own only
    assert ls.ready(1, 2, 0.0, command_subscribers=2)
    assert Lockstep(P, resend_s=1.0).ready(1, 1)               # by default: no wait


def test_one_period_per_command_with_the_matching_stamp():
    ls = Lockstep(P, resend_s=1.0)
    ls.published(0, 0.0)
    assert not ls.on_command(P)               # a stamp from the future
    assert ls.on_command(0)
    ls.published(P, 0.001)
    assert not ls.on_command(0)               # the old stamp again: stale
    assert ls.on_command(P)
    assert (ls.steps, ls.stale) == (2, 2)


def test_resend_after_silence_only():
    ls = Lockstep(P, resend_s=0.5)
    assert not ls.resend_due(100.0)           # not running yet
    ls.published(0, 10.0)
    assert not ls.resend_due(10.4)
    assert ls.resend_due(10.6)
    assert not ls.resend_due(10.7)            # the resend restarts the wait
    assert ls.resend_due(11.2)
    assert ls.resends == 2


def test_finishes_at_max_time():
    ls = Lockstep(P, resend_s=1.0, max_time_ns=2 * P)
    ls.published(0, 0.0)
    ls.on_command(0)
    ls.published(P, 0.0)
    assert ls.state == RUNNING
    ls.on_command(P)
    ls.published(2 * P, 0.0)
    assert ls.state == FINISHED
    assert not ls.on_command(2 * P)
    assert not ls.resend_due(1e9)


def test_pacer_follows_the_wall_clock_and_drops_stalls():
    dt = 1_000_000
    pacer = RealTimePacer(dt, max_catch_up_s=0.05)
    assert pacer.steps_due(5_000_000_000, 0) == 0          # anchors
    assert pacer.steps_due(5_003_500_000, 0) == 3          # 3.5 ms later: 3 whole steps
    assert pacer.steps_due(5_003_900_000, 3) == 0
    assert pacer.steps_due(6_003_000_000, 3) == 50         # 1 s stall: 50 ms caught up
    assert pacer.stalls == 1 and pacer.dropped_steps == 1000 - 50
    assert pacer.steps_due(6_004_000_000, 53) == 1         # then real time again


def test_the_graph_must_stay_ready_for_the_settle_time():
    ls = Lockstep(P, resend_s=1.0, settle_s=0.25)
    assert not ls.ready(1, 1, 10.0)
    assert not ls.ready(1, 1, 10.2)
    assert not ls.ready(1, 0, 10.3)           # a subscriber left: start over
    assert not ls.ready(1, 1, 10.4)
    assert ls.ready(1, 1, 10.66)
