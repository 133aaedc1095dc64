"""
When the reference is followed: wait for rest, approach, track, recover.

    sched = ReferenceScheduler(stats)               # stats: a Counter the events are counted in
    sched.set(trajectory, start_time)               # None: it starts at the first step
    if sched.waits(t, qd): ...                      # the arm still moves: hold the pretension
    q_d, qd_d, qdd_d = sched.desired(t)             # begun at the first step that does not wait

A reference begins once the arm rests (every joint rate below start_rate_rad_s, or after
start_wait_s). If its first point is away from the arm, it begins after an approach (a quintic
move from the arm's pose and velocity, approach.py) and is re-timed after it, never cut. A
tracking error beyond recover_error_rad pauses the reference and approaches, from where the arm
is, the point it paused at. The control law asks `approaching(t)` (softer gains then).
"""

from collections import Counter
import math
from typing import Optional

from .approach import Approach, needs_approach
from .reference import Trajectory


class ReferenceScheduler:
    def __init__(self, stats: Counter, config=None):
        self.stats = stats              # approaches, recoveries, start_waits are counted here
        self.config = config            # the ControllerConfig's approach and start fields
        self.reference: Optional[Trajectory] = None
        self.start: Optional[float] = None     # the reference's time origin (s)
        self.approach: Optional[Approach] = None
        self.approach_end = -math.inf
        self.begun = False
        self._first_step: Optional[float] = None

    def set(self, trajectory: Trajectory, start_time: Optional[float] = None) -> None:
        """Take a new reference; start_time None: it starts at its first step."""
        self.reference = trajectory
        self.start = start_time
        self.approach = None           # decided at its first step (the arm's pose)
        self.approach_end = -math.inf
        self.begun = False
        self._first_step = None

    def waits(self, t: float, qd_list) -> bool:
        """
        Return True while the reference must wait for the arm to rest (counted).

        At most start_wait_s from the reference's first step (an earlier time, a clock that
        started again, starts the wait afresh).
        """
        if self.begun:
            return False
        if self._first_step is None or t < self._first_step:
            self._first_step = t
        cfg = self.config
        if max(map(abs, qd_list)) > cfg.approach_start_rate_rad_s and \
                t - self._first_step < cfg.approach_start_wait_s:
            self.stats['start_waits'] += 1
            return True
        return False

    def begin(self, t: float, q, qd) -> None:
        """
        Begin the reference at t, after an approach if the arm is away from its first point.

        The approach ends at the reference's first point, and the reference begins there (at
        its own start time if that is later).
        """
        self.begun = True
        start = t if self.start is None else self.start
        if needs_approach(q, self.reference.sample(max(t - start, 0.0))[0],
                          self.config.approach_threshold_rad):
            self._approach_to(t, q, qd, 0.0, not_before=start)
            self.stats['approaches'] += 1
        else:
            self.start = start

    def recover(self, t: float, q, qd) -> None:
        """Pause the reference, the arm far off, and approach the point it paused at."""
        if self.approaching(t):
            t_ref = self.approach_end - self.start       # where the approach was heading
        else:
            t_ref = min(max(t - self.start, 0.0), self.reference.duration)
        self._approach_to(t, q, qd, t_ref)
        self.stats['recoveries'] += 1

    def _approach_to(self, t: float, q, qd, t_ref: float,
                     not_before: float = -math.inf) -> None:
        """
        Approach from (q, qd) to the reference's point at t_ref.

        The reference goes on from t_ref where the approach ends (not before not_before, the
        approach then waits at q).
        """
        target, speed = self.reference.sample(t_ref)[0], self.config.approach_speed_rad_s
        self.approach = Approach(q, target, speed)
        self.approach_end = max(t + self.approach.duration, not_before)
        if self.approach_end == t + self.approach.duration:     # it begins now: from qd
            self.approach = Approach(q, target, speed, v_from=qd)
        self.start = self.approach_end - t_ref

    def approaching(self, t: float) -> bool:
        return self.approach is not None and t < self.approach_end

    def desired(self, t: float):
        """(q_d, qd_d, qdd_d) at t as lists of floats."""
        if self.approaching(t):
            return [x.tolist() for x in self.approach.sample(
                t - self.approach_end + self.approach.duration)]
        return self.reference.sample_lists(t - self.start)

    def approach_time_left(self, t: float) -> float:
        """Seconds until the approach in progress ends (0: none)."""
        return max(self.approach_end - t, 0.0) if self.approach is not None else 0.0

    def reference_time(self, t: float) -> Optional[float]:
        """Return the reference's own time at t (None before it has a start)."""
        return None if self.start is None else t - self.start
