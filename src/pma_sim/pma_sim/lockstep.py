"""
The simulator's two clocks as state machines without ROS (docs/interfaces.md).

Lockstep: wait for the graph, publish t = 0, then advance exactly one control period per command
stamped with the last published state time; re-publish the state if no command comes within
`resend_s` (wall); finish at max_time. RealTimePacer: how many physics steps keep simulated time
on the wall clock, with a bounded catch-up after a stall. Times are integer nanoseconds so that
stamps compare exactly. No rclpy import.
"""

WAITING, RUNNING, FINISHED = 'waiting', 'running', 'finished'


class Lockstep:
    def __init__(self, period_ns: int, resend_s: float, max_time_ns: int = 0,
                 wait_subscribers: int = 1, settle_s: float = 0.0,
                 wait_command_subscribers: int = 0):
        self.period_ns = int(period_ns)
        self.resend_s = float(resend_s)
        self.max_time_ns = int(max_time_ns)
        self.wait_subscribers = int(wait_subscribers)
        self.wait_command_subscribers = int(wait_command_subscribers)
        self.settle_s = float(settle_s)
        self._ready_since = None
        self.state = WAITING
        self.state_time_ns = None      # stamp of the last published state
        self._last_publish_wall = None
        self.stale = 0                 # commands whose stamp is not the last state time
        self.resends = 0
        self.steps = 0

    def ready(self, command_publishers: int, state_subscribers: int, wall_s: float = 0.0,
              command_subscribers: int = 0) -> bool:
        """
        While waiting: True once the graph has been there for settle_s.

        Then publish t = 0 and call published. The settle time lets a subscriber's other topics
        match too, so that a recorder sees the first state on every topic. A recorder
        subscribes to the commands only once it has seen their publisher: waiting for it there
        too (wait_command_subscribers) keeps the bag from missing the first commands.
        """
        if not (self.state == WAITING and command_publishers >= 1
                and state_subscribers >= self.wait_subscribers
                and command_subscribers >= self.wait_command_subscribers):
            self._ready_since = None
            return False
        if self._ready_since is None:
            self._ready_since = wall_s
        return wall_s - self._ready_since >= self.settle_s

    def published(self, t_ns: int, wall_s: float) -> None:
        """Record that the state for time t_ns has been published."""
        if self.state == WAITING:
            self.state = RUNNING
        self.state_time_ns = int(t_ns)
        self._last_publish_wall = wall_s
        if self.max_time_ns > 0 and t_ns >= self.max_time_ns:
            self.state = FINISHED

    def on_command(self, stamp_ns: int) -> bool:
        """Tell whether to apply this command and advance one period (False: stale, ignored)."""
        if self.state == RUNNING and int(stamp_ns) == self.state_time_ns:
            self.steps += 1
            return True
        self.stale += 1
        return False

    def resend_due(self, wall_s: float) -> bool:
        """Tell whether the last state should be published again (no command for resend_s)."""
        if self.state != RUNNING or wall_s - self._last_publish_wall < self.resend_s:
            return False
        self._last_publish_wall = wall_s
        self.resends += 1
        return True


class RealTimePacer:
    """Physics steps due to keep simulated time on the wall clock."""

    def __init__(self, dt_ns: int, max_catch_up_s: float = 0.1):
        self.dt_ns = int(dt_ns)
        self.max_catch_up_steps = max(1, int(max_catch_up_s * 1e9 / dt_ns))
        self._wall0 = None
        self._step0 = 0
        self.dropped_steps = 0         # simulated time given up after stalls
        self.stalls = 0

    def steps_due(self, wall_ns: int, step: int) -> int:
        """Count the steps to run now so `step` reaches the wall time (the first call anchors)."""
        if self._wall0 is None:
            self._wall0, self._step0 = int(wall_ns), int(step)
            return 0
        target = self._step0 + (int(wall_ns) - self._wall0) // self.dt_ns
        due = target - int(step)
        if due > self.max_catch_up_steps:
            # Stalled (machine busy, process paused): give the lost time up, keep real time.
            self.stalls += 1
            self.dropped_steps += due - self.max_catch_up_steps
            self._step0 -= due - self.max_catch_up_steps
            due = self.max_catch_up_steps
        return max(0, due)
