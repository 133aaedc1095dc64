"""
The co-contraction excitation: target tensions that swing in the allocation's null space.

Joint motion alone cannot tell the muscles of a hinge apart: they pull together, in a fixed
ratio, for every torque (pma_control calibration.py, per_muscle). The allocation aims at target
tensions and meets the torque exactly, so swinging the target moves every muscle's tension (and
pressure) while the torque stays what the law asks for. Each muscle swings at its own period,
T_i = T (1 + STEP i) with an irrational STEP, so no two swing together over a run:

    f_target_i(t) = f_pre_i (1 + a sin(2 pi t / T_i))

The allocation keeps each tension within [F_min, F_max(L)] whatever the target.
No rclpy import.
"""

import math
from typing import List, Sequence

#: the periods' step, (sqrt(5) - 1) / 4: irrational, so no two periods share a multiple
STEP = (math.sqrt(5.0) - 1.0) / 4.0


def periods(n: int, period_s: float) -> List[float]:
    """Return the swing periods (s) of a hinge's n muscles: period_s (1 + STEP j)."""
    if not (math.isfinite(period_s) and period_s > 0.0):
        raise ValueError(f'co-contraction period must be > 0 s, got {period_s}')
    return [period_s * (1.0 + STEP * j) for j in range(n)]


def angular_frequencies(hinge_sizes: Sequence[int], period_s: float) -> List[float]:
    """Return each muscle's swing frequency (rad/s), the hinges' muscles in order."""
    return [2.0 * math.pi / T for n in hinge_sizes for T in periods(n, period_s)]


def co_contraction_target(f_pre: Sequence[float], t: float, amplitude: float,
                          w: Sequence[float]) -> List[float]:
    """Return the target tensions (N) at time t (s): f_pre swung by amplitude at w."""
    if not (math.isfinite(amplitude) and amplitude >= 0.0):
        raise ValueError(f'co-contraction amplitude must be >= 0, got {amplitude}')
    return [f * (1.0 + amplitude * math.sin(wi * t)) for f, wi in zip(f_pre, w)]
