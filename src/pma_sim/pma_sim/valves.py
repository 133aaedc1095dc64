"""Proportional pressure valves of the ten muscles, vectorized over the muscles.

Signal chain per muscle:
  command -> clamp to [0, P_max] -> D/A quantization -> valve hysteresis -> transport delay
          -> first-order lag (time constant tau) -> pressure

This module holds everything up to the lag input, timed in physics steps: the D/A quantizes the
setpoint once per command (nearest code; 12-bit over [0, P_max] unless a resolution is given), the
valve's hysteresis is a play operator of width w on that setpoint, and the transport delay is a
queue of setpoints, each taking effect `round(delay / dt)` physics steps after its command.

The lag itself is integrated inside MuJoCo's step as actuator dynamics `filterexact` (see
plant.py), the exact discretization for a setpoint u held over a step of length dt:
P <- P + (1 - exp(-dt / tau)) (u - P); `lag_response` gives the same in closed form for tests.
No rclpy import.
"""

from collections import deque

import numpy as np

DAC_BITS = 12


def lag_response(p0, u, tau: float, t: float):
    """Pressure t seconds after a setpoint step from p0 to u through the first-order lag."""
    if tau <= 0:
        return np.asarray(u, dtype=float)
    return u + (np.asarray(p0, dtype=float) - u) * np.exp(-t / tau)


class Valves:
    def __init__(self, p_max_pa, dt: float, delay_s: float = 0.0, resolution_pa=None,
                 hysteresis_pa: float = 0.0, initial_pa=0.0):
        self.p_max = np.array(p_max_pa, dtype=float)
        n = self.p_max.shape[0]
        if dt <= 0:
            raise ValueError(f"dt must be positive, got {dt}")
        if resolution_pa is None:
            self.resolution = self.p_max / (2 ** DAC_BITS - 1)
        else:
            self.resolution = np.full(n, float(resolution_pa))
        self._quantized = bool(np.all(self.resolution > 0))
        self._partly_quantized = bool(np.any(self.resolution > 0))
        self._inv_resolution = 1.0 / np.where(self.resolution > 0, self.resolution, 1.0)
        self.half_play = 0.5 * float(hysteresis_pa)
        self.delay_steps = int(round(delay_s / dt))
        start, _, _ = self._quantize(np.broadcast_to(np.asarray(initial_pa, float), (n,)))
        self._valve = start                        # hysteresis state: the valve's own setpoint
        self.setpoint = start.copy()               # lag input now (after the delay)
        self._pending = deque()                    # (effective step, setpoint), in step order

    def _quantize(self, command: np.ndarray):
        """Clamp then quantize; also how many values were above P_max / below 0."""
        high = int(np.count_nonzero(command > self.p_max))
        low = int(np.count_nonzero(command < 0.0))
        p = np.minimum(np.maximum(command, 0.0), self.p_max)   # ufuncs: cheaper than np.clip
        if self._quantized:
            p = np.minimum(np.round(p * self._inv_resolution) * self.resolution, self.p_max)
        elif self._partly_quantized:
            q = self.resolution > 0
            codes = np.round(p / np.where(q, self.resolution, 1.0))
            p = np.where(q, np.minimum(codes * self.resolution, self.p_max), p)
        return p, high, low

    def set_command(self, command_pa, step: int):
        """A new commanded pressure vector at physics step `step` (takes effect after the delay).

        Returns (n_clamped_high, n_clamped_low): elements above P_max / below 0, clamped.
        """
        command = np.asarray(command_pa, dtype=float)
        if command.shape != self.p_max.shape or not np.isfinite(command).all():
            raise ValueError(f"command must be {self.p_max.shape[0]} finite pressures, got "
                             f"{command!r}")
        dac, high, low = self._quantize(command)
        if self.half_play > 0:
            dac = np.clip(np.clip(self._valve, dac - self.half_play, dac + self.half_play),
                          0.0, self.p_max)
        self._valve = dac
        due = int(step) + self.delay_steps
        while self._pending and self._pending[-1][0] >= due:
            self._pending.pop()                     # superseded within the same step
        last = self._pending[-1][1] if self._pending else self.setpoint
        if not (dac == last).all():                  # an unchanged setpoint is no change
            self._pending.append((due, dac))
        return high, low

    def setpoint_at(self, step: int) -> np.ndarray:
        """The lag input at physics step `step` (steps must not go backwards)."""
        while self._pending and self._pending[0][0] <= step:
            self.setpoint = self._pending.popleft()[1]
        return self.setpoint

    def next_change(self, step: int):
        """The first step after `step` at which the lag input changes, or None."""
        for due, _ in self._pending:
            if due > step:
                return due
        return None
