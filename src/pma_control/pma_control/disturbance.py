"""
A disturbance observer per joint: the torque the rig adds to the command, estimated.

What the model misses (a muscle's force curve, its scale, friction, a link's mass) shows as
a lumped torque w = M(q) qdd + h(q, qd) - tau_applied. The observer estimates it through a
first-order filter Q(s) = 1 / (T s + 1), T = 1 / (2 pi bandwidth), without differentiating
noise twice: Q applied to qdd is the rate of change of qd_f, the filtered rate, so

    w_hat = M(q) d(qd_f)/dt + Q[h(q, qd) - tau_applied(t - delay)]

(h filtered too: the gravity it holds swings with the arm, as the torque that holds it). The
torque it subtracts is the allocation's achieved torque, the command `delay_s` ago: what the
valves are still to deliver is not counted as a disturbance, and a saturated step does not
wind it up. w_hat is clipped to +-limit per joint.

The estimate belongs to the rig, not to a reference: a new reference or a recovery keeps it;
a gap in the steps (a hold, a pause) or a clock that starts again restarts it from zero.
Lists of floats: six joints, cheaper than numpy's calls. No rclpy import.
"""

from collections import deque
import math
from operator import sub
from typing import List, Sequence


class DisturbanceObserver:
    """w_hat per joint; bandwidth_hz 0: off (estimate() returns zeros)."""

    def __init__(self, bandwidth_hz: float, delay_s: float, limit_nm: Sequence[float],
                 reset_after_s: float = 0.2):
        if not bandwidth_hz >= 0.0 or not delay_s >= 0.0:
            raise ValueError(f'disturbance observer: bandwidth {bandwidth_hz} Hz and delay '
                             f'{delay_s} s must be >= 0')
        self.limit = [float(x) for x in limit_nm]
        if not all(x >= 0.0 for x in self.limit):
            raise ValueError(f'disturbance observer: limits {self.limit} N m must be >= 0')
        self.n = len(self.limit)
        self.bandwidth_hz = float(bandwidth_hz)
        self.time_constant = 1.0 / (2.0 * math.pi * bandwidth_hz) if bandwidth_hz > 0 else 0.0
        self.delay_s = float(delay_s)
        self.reset_after_s = reset_after_s
        self.reset()

    @property
    def active(self) -> bool:
        return self.bandwidth_hz > 0.0

    def reset(self) -> None:
        self._t = self._tau_t = None
        self._qd_f: List[float] = []
        self._rest_f: List[float] = []
        self._applied = deque()          # (t, achieved torque), oldest first
        self.estimate_nm = [0.0] * self.n

    def acceleration(self, t: float, qd: Sequence[float]) -> List[float]:
        """Return Q applied to qdd at t (rad/s^2): the filtered rate moves on, first."""
        dt = None if self._t is None else t - self._t
        if dt is None or dt < 0.0 or dt > self.reset_after_s:
            self.reset()
            self._qd_f = list(qd)
            self._accel = [0.0] * self.n
            self._t = t
            return self._accel
        if dt > 0.0:
            # the filtered rate's own difference: Q[qdd] in the filter's exact discrete form,
            # the same filter the applied torque goes through (so a constant w comes out whole)
            a = 1.0 - math.exp(-dt / self.time_constant)
            g = a / dt
            self._accel = [g * (v - f) for v, f in zip(qd, self._qd_f)]
            self._qd_f = [f + a * (v - f) for f, v in zip(self._qd_f, qd)]
            self._t = t
        return self._accel

    def estimate(self, t: float, inertial: Sequence[float], bias: Sequence[float]) -> List[float]:
        """
        Return w_hat at t (N m), given M(q) a at a = acceleration(t, qd) and h(q, qd).

        Before any torque is recorded (the first step after a start): zeros.
        """
        applied = self._applied
        if not applied:
            return self.estimate_nm
        # the torque applied delay_s ago (the oldest one if the record is shorter)
        edge = t - self.delay_s
        while len(applied) > 1 and applied[1][0] <= edge:
            applied.popleft()
        rest = list(map(sub, bias, applied[0][1]))       # h - tau: filtered as qdd is
        dt = t - self._tau_t
        if not self._rest_f:
            self._rest_f = rest
        elif dt > 0.0:
            a = 1.0 - math.exp(-dt / self.time_constant)
            self._rest_f = [f + a * (x - f) for f, x in zip(self._rest_f, rest)]
        self._tau_t = t
        w = []
        for m, f, lim in zip(inertial, self._rest_f, self.limit):
            x = m + f
            w.append(-lim if x < -lim else lim if x > lim else x)
        if not math.isfinite(sum(w)):      # a NaN would stay in the filters: start afresh
            self.reset()
            return self.estimate_nm
        self.estimate_nm = w
        return w

    def record(self, t: float, achieved: Sequence[float]) -> None:
        """Record the torque the step's allocation achieved (N m), applied from t on."""
        if not self._applied:
            self._tau_t = t
        self._applied.append((t, list(achieved)))
