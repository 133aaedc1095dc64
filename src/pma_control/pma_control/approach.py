"""The move from where the arm is to where a new reference starts.

A reference begins at its first point. When the arm is elsewhere (on its stops after the valves
were vented, where a real rig always starts, or where the last reference left it), tracking from
the first step would be a step of the error: every valve saturates at 0 or P_max and, behind the
valves' lag, the arm bangs between its stops. The controller first follows an approach instead:
a quintic from the measured pose at rest to the first point at rest, slow enough to be tracked
(its peak speed is at most `speed_rad_s`), and the reference then starts where the approach ends.
No rclpy import.
"""

import numpy as np

#: Peak speed of a quintic rest-to-rest move over T: 15/8 of its mean speed.
QUINTIC_PEAK_SPEED = 1.875
#: No approach is shorter (a short one is a step to the valves).
MIN_APPROACH_S = 0.5


class Approach:
    """Quintic rest-to-rest move q_from -> q_to; sample(t) like Trajectory.sample."""

    def __init__(self, q_from, q_to, speed_rad_s: float, min_time_s: float = MIN_APPROACH_S):
        q_from = np.asarray(q_from, dtype=float)
        q_to = np.asarray(q_to, dtype=float)
        if q_from.shape != q_to.shape or not (np.all(np.isfinite(q_from))
                                              and np.all(np.isfinite(q_to))):
            raise ValueError("approach: start and end must be finite and of one size")
        if not speed_rad_s > 0:
            raise ValueError(f"approach speed {speed_rad_s} rad/s must be > 0")
        self.q_from = q_from
        self.delta = q_to - q_from
        distance = float(np.abs(self.delta).max())
        self.duration = max(float(min_time_s), QUINTIC_PEAK_SPEED * distance / speed_rad_s)

    def sample(self, t: float):
        """(q, qd, qdd) at t s after the approach began (held at its ends outside [0, T])."""
        T = self.duration
        s = min(max(t / T, 0.0), 1.0)
        s2 = s * s
        shape = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
        rate = 30.0 * s2 * (1.0 - s) ** 2 / T
        accel = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (T * T)
        return self.q_from + shape * self.delta, rate * self.delta, accel * self.delta


def needs_approach(q, q_start, threshold_rad: float) -> bool:
    """True when the arm is farther than threshold_rad (any joint) from the reference's start."""
    return float(np.abs(np.asarray(q_start, dtype=float) - np.asarray(q, dtype=float)).max()) \
        > threshold_rad
