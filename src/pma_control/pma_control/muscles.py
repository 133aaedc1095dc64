"""Per-step muscle quantities for the control loop, in one fused pass over ShoulderModel's data.

ShoulderModel (pma_description) is the reference: lengths (Eq. 2-3), contractions, the muscle
Jacobian (Eq. 7) and the static force model with its inverse. Its methods are written for clarity
and cost 30-150 us each in Python; the controller needs all of them every 2 ms. This module
evaluates the same quantities once per step from the model's own parameters, and calls the
model's force law (TonduLopez.shape / .pressure) itself, so the muscle model is not duplicated.
test_muscles.py checks every output against ShoulderModel at random configurations.

Why the fused form is exact: with R = Rx(a) Ry(b) Rz(c), dR/dq_k = [w_k]x R for the axes
w = (e_x, Rx e_y, R e_z) expressed in the parent frame. With r = R C (the rotated insertion) and
d = r + k (k = hinge centre - origin, constant), L = |d| and

    dL/dq_k = (d / L) . (w_k x r) = w_k . (r x d) / L = w_k . (r x k) / L

and both d and r x k are linear in the nine entries of R: one constant matrix maps vec(R) to
both, for every muscle of a hinge at once.
"""

import math
from dataclasses import dataclass

import numpy as np

_ONES3 = np.ones(3)


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _rotation_and_axes(a: float, b: float, c: float):
    """vec(Rx Ry Rz) (row major, 9) and the rows w_alpha, w_beta, w_gamma (3x3)."""
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), \
        math.cos(c), math.sin(c)
    r = (cb * cc, -cb * sc, sb,
         ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb,
         sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb)
    axes = ((1.0, 0.0, 0.0), (0.0, ca, sa), (sb, -sa * cb, ca * cb))
    return r, axes


@dataclass
class MuscleState:
    """Everything allocation and pressure conversion need at one configuration."""

    lengths: np.ndarray        # (10,) attachment distances, m
    contractions: np.ndarray   # (10,) contraction ratio of the active part
    torque_map: np.ndarray     # (6, 10) A with joint torque = A @ F (= -J^T), block diagonal
    torque_maps: tuple         # its two diagonal blocks A_h (3, n_h) (views)
    f_max: np.ndarray          # (10,) force at p_max at the current length, N


class MuscleEvaluator:
    """Fast lengths, contractions, torque maps, F_max and P(F) for a ShoulderModel."""

    def __init__(self, model):
        self.model = model
        params = model.params
        self.n = model.n_muscles
        self.hinge_rows = []          # muscle indices of hinge 1 and hinge 2
        blocks_d, blocks_x, offsets = [], [], []
        for hinge in (1, 2):
            rows = np.array([i for i, m in enumerate(params.muscles) if m.hinge == hinge])
            centre = params.hinge1_m if hinge == 1 else params.hinge2_m
            for i in rows:
                ins = params.muscles[i].insertion_m
                k = centre - params.muscles[i].origin_m
                # (R ins)_j = sum_l R_jl ins_l: row j of a (3, 9) map of vec(R); hinge 2 uses
                # columns 9..17 (vec(R23)) of the stacked rotation vector.
                rot_ins = np.zeros((3, 18))
                rot_ins[:, 9 * (hinge - 1):9 * hinge] = np.kron(np.eye(3), ins[None, :])
                blocks_d.append(rot_ins)
                blocks_x.append(_skew(k) @ rot_ins)             # -(r x k) = [k]x r
                offsets.append(k)
            self.hinge_rows.append(rows)
        order = np.concatenate(self.hinge_rows)
        if not np.array_equal(order, np.arange(model.n_muscles)):
            raise ValueError("muscles must be ordered by hinge (pma_1..4 hinge 1, then hinge 2)")
        # One (60, 18) map: vec(R12), vec(R23) -> [d of all muscles; -(r x k) of all muscles].
        self._map = np.vstack(blocks_d + blocks_x)
        self._offset = np.concatenate(offsets).reshape(-1, 3)
        self._split = len(self.hinge_rows[0])
        self.hinge_slices = (slice(0, self._split), slice(self._split, self.n))
        # contraction = (L0 + connectors - L) / L0 = base - L * inv_l0
        self._inv_l0 = 1.0 / model.nominal_length
        self._base = (model.nominal_length + model.connector_length) * self._inv_l0
        self.p_max = np.array([m.p_max_pa for m in params.muscles], dtype=float)
        # Muscles sharing one force law (equal TonduLopez parameters) are evaluated together.
        groups = {}
        for i, m in enumerate(params.muscles):
            groups.setdefault(m.type.force_model, []).append(i)
        self._groups = [(law, np.array(idx)) for law, idx in groups.items()]
        self._single_law = self._groups[0][0] if len(self._groups) == 1 else None

    def evaluate(self, q) -> MuscleState:
        """q: 6 finite joint angles (rad), validated by the caller."""
        r1, w1 = _rotation_and_axes(float(q[0]), float(q[1]), float(q[2]))
        r2, w2 = _rotation_and_axes(float(q[3]), float(q[4]), float(q[5]))
        both = (self._map @ np.array(r1 + r2)).reshape(2 * self.n, 3)
        d = both[:self.n] + self._offset
        lengths = np.sqrt((d * d) @ _ONES3)
        moment = both[self.n:] / lengths[:, None]               # -(r x k) / L
        k = self._split
        # dL/dq = (r x k) / L @ W^T per hinge; the joint torque of tensions F is -J^T F.
        full = np.zeros((6, self.n))
        w = np.array(w1 + w2)
        np.matmul(w[:3], moment[:k].T, out=full[:3, :k])
        np.matmul(w[3:], moment[k:].T, out=full[3:, k:])
        eps = self._base - lengths * self._inv_l0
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
