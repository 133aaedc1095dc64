"""Per-step muscle quantities for the control loop: a thin adapter over ShoulderModel.

ShoulderModel (pma_description) computes the muscle lengths (Eq. 2-3) and the torque map -J^T
(Eq. 7) in one fused pass (`muscle_geometry`, the unchecked form of `muscle_state`), the
contractions (`contractions_from_lengths`) and holds the force law (TonduLopez). This module
bundles what allocation and pressure conversion need at one configuration and evaluates the
force law once per muscle type, so nothing of the muscle model is computed here.
test_muscles.py checks every output against ShoulderModel's methods at random configurations.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class MuscleState:
    """Everything allocation and pressure conversion need at one configuration."""

    lengths: np.ndarray        # (10,) attachment distances, m
    contractions: np.ndarray   # (10,) contraction ratio of the active part
    torque_map: np.ndarray     # (6, 10) A with joint torque = A @ F (= -J^T), block diagonal
    torque_maps: tuple         # its two diagonal blocks A_h (3, n_h) (views)
    f_max: np.ndarray          # (10,) force at p_max at the current length, N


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

    def evaluate(self, q) -> MuscleState:
        """q: 6 finite joint angles (rad), validated by the caller."""
        lengths, full = self.model.muscle_geometry(q)
        eps = self.model.contractions_from_lengths(lengths)
        k = self._split
        return MuscleState(lengths, eps, full, (full[:3, :k], full[3:, k:]),
                           self.max_forces(eps))

    def max_forces(self, eps) -> np.ndarray:
        if self._single_law is not None:
            return self.p_max * self._single_law.shape(eps)
        out = np.empty(self.n)
        for law, idx in self._groups:
            out[idx] = self.p_max[idx] * law.shape(eps[idx])
        return out

    def pressures(self, tensions, eps) -> np.ndarray:
        """P(F, L) of the model's force law, clamped to [0, p_max] per muscle (Pa)."""
        if self._single_law is not None:
            return self._single_law.pressure(tensions, eps, self.p_max)
        out = np.empty(self.n)
        for law, idx in self._groups:
            out[idx] = law.pressure(tensions[idx], eps[idx], self.p_max[idx])
        return out

    def jacobian(self, state: MuscleState) -> np.ndarray:
        """The full 10x6 dL/dq (for tests and diagnostics; the loop uses torque_maps)."""
        return -state.torque_map.T
