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

import math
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
        # Per-muscle constants as Python floats: for ten values a plain loop beats numpy calls.
        self._limits = list(zip(self.p_max.tolist(), self.resolution.tolist(),
                                (1.0 / np.where(self.resolution > 0, self.resolution, 1.0))
                                .tolist()))
        self.half_play = 0.5 * float(hysteresis_pa)
        self.delay_steps = int(round(delay_s / dt))
        start, _, _ = self._quantize(np.broadcast_to(np.asarray(initial_pa, float), (n,)))

        self._valve = start                        # hysteresis state: the valve's own setpoint
        self._setpoint = list(start)               # lag input now (after the delay)
        self._pending = deque()                    # (effective step, setpoint), in step order

    def _quantize(self, command):
        """Clamp then quantize (nearest code, ties to even as np.round): a list of floats, and
        how many values were above P_max / below 0. Raises ValueError on a bad vector."""
        values = command.tolist() if isinstance(command, np.ndarray) else list(command)
        if len(values) != len(self._limits):
            raise ValueError(f"command must have {len(self._limits)} pressures, got "
                             f"{len(values)}")
        out = []
        high = low = 0
        for c, (top, res, inv) in zip(values, self._limits):
            c = float(c)
            if not math.isfinite(c):
                raise ValueError(f"command pressures must be finite, got {values!r}")
            if c > top:
                c, high = top, high + 1
            elif c < 0.0:
                c, low = 0.0, low + 1
            if res > 0:
                c = min(round(c * inv) * res, top)
            out.append(c)
        return out, high, low

    def set_command(self, command_pa, step: int):
        """A new commanded pressure vector at physics step `step` (takes effect after the delay).

        Returns (n_clamped_high, n_clamped_low): elements above P_max / below 0, clamped.
        """
        dac, high, low = self._quantize(command_pa)
        if self.half_play > 0:
            w = self.half_play
            dac = [min(max(v, d - w, 0.0), d + w, top)
                   for v, d, (top, _, _) in zip(self._valve, dac, self._limits)]
        self._valve = dac
        due = int(step) + self.delay_steps
        while self._pending and self._pending[-1][0] >= due:
            self._pending.pop()                     # superseded within the same step
        last = self._pending[-1][1] if self._pending else self._setpoint
        if dac != last:                             # an unchanged setpoint is no change
            self._pending.append((due, dac))
        return high, low

    @property
    def setpoint(self) -> np.ndarray:
        """The lag input now (after the delay)."""
        return np.array(self._setpoint)

    def setpoint_at(self, step: int) -> list:
        """The lag input at physics step `step`, a list (steps must not go backwards)."""
        while self._pending and self._pending[0][0] <= step:
            self._setpoint = self._pending.popleft()[1]
        return self._setpoint

    def next_change(self, step: int):
        """The first step after `step` at which the lag input changes, or None."""
        for due, _ in self._pending:
            if due > step:
                return due
        return None
