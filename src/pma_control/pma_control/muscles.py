"""Per-step muscle quantities for the control loop: a thin adapter over ShoulderModel.

ShoulderModel (pma_description) computes the muscle lengths (Eq. 2-3) and the torque map -J^T
(Eq. 7) in one fused pass (`muscle_geometry`, the unchecked form of `muscle_state`), the
contractions (`contractions_from_lengths`) and holds the force law (TonduLopez). This module
bundles what allocation and pressure conversion need at one configuration.

The force law is evaluated once per step: its shape F/P at the step's contractions gives F_max
and, again, the pressures of the allocated tensions (P = F / shape). `shape` is TonduLopez.shape
with the law's derived constants (its area and zero-force contraction, from its own methods)
taken once instead of at every call: the same operations, equal to the last bit. The pressures
of finite tensions where every muscle can pull are F / shape clamped to [0, p_max], as
TonduLopez.pressure computes them; anything else goes through TonduLopez.pressure itself.
test_muscles.py checks every output against ShoulderModel's methods and the law, bit for bit
where the operations are the same.

A rig's muscles pull somewhat more or less than the published law (the benchmark plant's by
10 % less): `set_force_scale` multiplies each muscle's law by its calibrated scale (pma_control
calibration.py), so F_max, the allocation's bounds and the pressures of a tension all follow.
"""

from dataclasses import dataclass

import math

import numpy as np


@dataclass
class MuscleState:
    """Everything allocation and pressure conversion need at one configuration."""

    lengths: np.ndarray        # (10,) attachment distances, m
    contractions: np.ndarray   # (10,) contraction ratio of the active part
    torque_map: np.ndarray     # (6, 10) A with joint torque = A @ F (= -J^T), block diagonal
    f_max: np.ndarray          # (10,) force at p_max at the current length, N
    shape: np.ndarray          # (10,) the force law's F / P at the current length, N/Pa
    split: int                 # muscles of hinge 1 (the first block of the torque map)

    @property
    def torque_maps(self) -> tuple:
        """The torque map's two diagonal blocks A_h (3, n_h) (views)."""
        k = self.split
        return self.torque_map[:3, :k], self.torque_map[3:, k:]


class MuscleEvaluator:
    """Lengths, contractions, torque maps, F_max and P(F) of a ShoulderModel, per step."""

    def __init__(self, model):
        self.model = model
        params = model.params
        self.n = model.n_muscles
        self.hinge_slices = model.hinge_slices
        self._split = self.hinge_slices[0].stop
        self.p_max = np.array([m.p_max_pa for m in params.muscles], dtype=float)
        # Muscles sharing one force law (equal TonduLopez parameters) are evaluated together.
        groups = {}
        for i, m in enumerate(params.muscles):
            groups.setdefault(m.type.force_model, []).append(i)
        self._groups = [(law, np.array(idx)) for law, idx in groups.items()]
        self._single_law = self._groups[0][0] if len(self._groups) == 1 else None
        # per group: (a, k, b, area, zero-force contraction, index), derived by the law itself
        self._constants = [(law.a, law.k, law.b, law.area_m2, law.zero_force_contraction(), idx)
                           for law, idx in self._groups]
        self.force_scale = None           # None: the published law; else (n,) per muscle

    def set_force_scale(self, scale) -> None:
        """Per-muscle multiplier of the force law (n values > 0, finite); all ones: None."""
        scale = np.asarray(scale, dtype=float)
        if scale.shape != (self.n,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ValueError(f"muscle force scale must be {self.n} finite values > 0, got "
                             f"{scale.tolist()!r}")
        self.force_scale = None if np.all(scale == 1.0) else scale

    def evaluate(self, q) -> MuscleState:
        """q: 6 finite joint angles (rad), validated by the caller."""
        lengths, full = self.model.muscle_geometry(q)
        eps = self.model.contractions_from_lengths(lengths)
        shape = self.shape(eps)
        return MuscleState(lengths, eps, full, self.p_max * shape, shape, self._split)

    def shape(self, eps) -> np.ndarray:
        """TonduLopez.shape of every muscle's law at contractions eps (N/Pa)."""
        if self._single_law is not None:
            a, k, b, area, zero, _ = self._constants[0]
            out = area * np.where(eps < zero, np.maximum(a * (1.0 - k * eps) ** 2 - b, 0.0),
                                  0.0)
        else:
            out = np.empty(self.n)
            for a, k, b, area, zero, idx in self._constants:
                e = eps[idx]
                out[idx] = area * np.where(e < zero, np.maximum(a * (1.0 - k * e) ** 2 - b, 0.0),
                                           0.0)
        return out if self.force_scale is None else out * self.force_scale

    def max_forces(self, eps) -> np.ndarray:
        return self.p_max * self.shape(eps)

    def pressures(self, tensions, eps, shape=None) -> np.ndarray:
        """P(F, L) of the model's force law, clamped to [0, p_max] per muscle (Pa); shape: the
        law's shape at eps if known (MuscleState.shape)."""
        if shape is None:
            shape = self.shape(eps)
        # every muscle can pull (NaN fails too) and every tension is finite (or sums beyond 1e308)
        if np.minimum.reduce(shape) > 0.0 and math.isfinite(np.add.reduce(tensions)):
            return np.minimum(np.maximum(tensions / shape, 0.0), self.p_max)
        if self.force_scale is not None:           # the law's pressure of the unscaled force
            tensions = np.asarray(tensions, dtype=float) / self.force_scale
        if self._single_law is not None:
            return self._single_law.pressure(tensions, eps, self.p_max)
        out = np.empty(self.n)
        for law, idx in self._groups:
            out[idx] = law.pressure(tensions[idx], eps[idx], self.p_max[idx])
        return out

    def jacobian(self, state: MuscleState) -> np.ndarray:
        """The full 10x6 dL/dq (for tests and diagnostics; the loop uses torque_maps)."""
        return -state.torque_map.T
