"""The two gyroscopes (AHRS) of the rig: sampling schedule, seeded noise, joint states.

Each sample holds, per segment (scapula, humerus), the attitude in the trunk frame as a unit
quaternion (w, x, y, z) and the angular velocity in the segment's own frame, with noise: the
attitude is turned by a random rotation vector (std imu_angle_noise_rad per axis, segment frame),
the rate gets additive noise (std imu_rate_noise_rad_s). The random stream is drawn the same way
whatever the noise levels, so a seed gives the same sequence on every run.

Joint states come from the samples through pma_description.rotations.joint_states_from_imus, the
same conversion the hardware bridge uses. No rclpy import.
"""

import math
from dataclasses import dataclass

import numpy as np

from pma_description.rotations import joint_states_from_imus, quat_to_matrix

SEGMENTS = ("scapula", "humerus")
NOISE_BLOCK = 256               # samples of noise drawn at once


@dataclass(frozen=True)
class ImuSample:
    time_ns: int
    quat: np.ndarray   # (2, 4): scapula, humerus in the trunk frame, (w, x, y, z), w >= 0
    rate: np.ndarray   # (2, 3): body rates in each segment's frame (rad/s)


def quat_exp(v):
    """Unit quaternion (w, x, y, z) of a rotation vector v (rad), as a tuple of floats."""
    x, y, z = v
    angle = math.sqrt(x * x + y * y + z * z)
    half = math.sin(0.5 * angle) / angle if angle > 1e-12 else 0.5   # sin(a/2)/a -> 1/2
    return math.cos(0.5 * angle), half * x, half * y, half * z


def _perturbed(q, noise):
    """q (x) exp(noise), normalized, w >= 0 (a small rotation in the segment frame)."""
    w1, x1, y1, z1 = q
    w2, x2, y2, z2 = quat_exp(noise)
    r = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
         w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
    n = math.sqrt(sum(c * c for c in r))
    if r[0] < 0:
        n = -n
    return [c / n for c in r]


class ImuSampler:
    """When to sample (physics step indices) and what the sensors then report."""

    def __init__(self, rate_hz: float, physics_rate_hz: float, angle_noise_rad: float = 0.0,
                 rate_noise_rad_s: float = 0.0, seed: int = 0):
        if not 0 < rate_hz <= physics_rate_hz:
            raise ValueError(f"imu_rate_hz {rate_hz} must be in (0, physics rate "
                             f"{physics_rate_hz}]")
        self.steps_per_sample = physics_rate_hz / rate_hz
        self.angle_noise = float(angle_noise_rad)
        self.rate_noise = float(rate_noise_rad_s)
        self._rng = np.random.default_rng(seed)
        self._noise = np.empty((0, 4, 3))
        self._count = 0                 # samples taken
        self.next_step = 0              # physics step index of the next sample

    def sample(self, time_ns: int, quat, rate) -> ImuSample:
        """Take the due sample from true attitudes (2, 4) and body rates (2, 3)."""
        k = self._count % NOISE_BLOCK
        if k == 0:                      # drawn in blocks, even without noise: same stream
            self._noise = self._rng.standard_normal((NOISE_BLOCK, 4, 3))
        noise = self._noise[k]
        sa, sr = self.angle_noise, self.rate_noise
        quat = quat.tolist() if isinstance(quat, np.ndarray) else quat
        if sa > 0:
            na = (noise[:2] * sa).tolist()
            quats = np.array([_perturbed(q, n) for q, n in zip(quat, na)])
        else:
            quats = np.array([_perturbed(q, (0.0, 0.0, 0.0)) for q in quat])
        rates = np.array(rate, dtype=float)
        if sr > 0:
            rates += sr * noise[2:]
        self._count += 1
        self.next_step = int(round(self._count * self.steps_per_sample))
        return ImuSample(int(time_ns), quats, rates)


def joint_states(sample: ImuSample):
    """(q[6], qd[6]) from an IMU sample, by the hardware bridge's conversion."""
    return joint_states_from_imus(quat_to_matrix(sample.quat[0]), sample.rate[0],
                                  quat_to_matrix(sample.quat[1]), sample.rate[1])
