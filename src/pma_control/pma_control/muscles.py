"""
Per-step muscle quantities for the control loop, from ShoulderModel's definitions.

ShoulderModel (pma_description) computes the muscle lengths (Eq. 2-3) and the torque map -J^T
(Eq. 7) on Python floats (`muscle_geometry_lists`, the unchecked loop form of `muscle_state`),
the contractions (`contractions_from_lengths`) and holds the force law (TonduLopez). This module
bundles what allocation and pressure conversion need at one configuration, on Python floats:
for ten muscles numpy's calls cost more than the arithmetic.

The force law is evaluated once per step: its shape F/P at the step's contractions gives F_max
and, again, the pressures of the allocated tensions (P = F / shape). `shape` is TonduLopez.shape
with the law's derived constants (its area and zero-force contraction, from its own methods)
taken once instead of at every call, on Python floats (ten muscles: cheaper than numpy's calls):
the same operations, equal to the last bit. The pressures of finite tensions where every muscle
can pull are F / shape clamped to [0, p_max], as TonduLopez.pressure computes them; anything else
goes through TonduLopez.pressure itself.
test_muscles.py checks every output against ShoulderModel's methods and the law, bit for bit
where the operations are the same.

The control step calls `evaluate_step`: the same geometry (ShoulderModel.muscle_geometry_lists'
operations, on constants taken once from the same parameters), contractions, shape and F_max in
one pass per hinge, with what the allocation then needs of the torque map A_h: its Gram matrix
A_h A_h^T and the torque A_h F_target of the allocation's target tensions, summed in the muscles'
order as sum() does (so the allocation's results are the same to the last bit). One pass saves
the interpreter's overhead of a dozen list passes and builtin calls per hinge.

A rig's muscles pull somewhat more or less than the published law (the benchmark plant's by
10 % less): `set_force_scale` multiplies each muscle's law by its calibrated scale (pma_control
calibration.py), so F_max, the allocation's bounds and the pressures of a tension all follow.

A muscle's bladder and braid take some pressure before they pull, and more the shorter the
muscle is (the measured DMSP-10 map: about 30 kPa at rest, 260 kPa at 6.4 % contraction): the
published law, fitted at 650 kPa, has no such threshold, so at the pretension's 100 kPa it
promises forces a rig does not give. `set_threshold` takes a calibrated threshold per muscle,
p_th = t0 + t1 eps (Pa, Pa per unit contraction): F = k shape(eps) (p - p_th), so
P(F) = F / (k shape) + p_th and F_max = k shape (p_max - p_th). Zero (the default): the law.
"""

from dataclasses import dataclass
import math

import numpy as np

_sqrt, _cos, _sin = math.sqrt, math.cos, math.sin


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
        self._p_max = self.p_max.tolist()
        # Muscles sharing one force law (equal TonduLopez parameters) go to its pressure together.
        groups = {}
        for i, m in enumerate(params.muscles):
            groups.setdefault(m.type.force_model, []).append(i)
        self._groups = [(law, np.array(idx)) for law, idx in groups.items()]
        # per muscle: (a, k, b, area, zero-force contraction), derived by its law itself
        self._constants = [tuple(float(c) for c in (law.a, law.k, law.b, law.area_m2,
                                                    law.zero_force_contraction()))
                           for law in (m.type.force_model for m in params.muscles)]
        # ShoulderModel.contractions_from_lengths' constants, by its own operations
        inv_l0 = 1.0 / model.nominal_length
        self._contraction = list(zip(((model.nominal_length + model.connector_length)
                                      * inv_l0).tolist(), inv_l0.tolist()))
        # ShoulderModel._build_attachments' constants from the same parameters: (x, k) per
        # muscle, d = R x + k the attachment vector (x the moving attachment, k the hinge centre
        # minus the fixed one)
        self._attachments = [
            (*m.insertion_m.tolist(), *(centre - m.origin_m).tolist())
            for sl, centre in zip(self.hinge_slices, (params.hinge1_m, params.hinge2_m))
            for m in params.muscles[sl]]
        self._threshold = ([0.0] * self.n, [0.0] * self.n)    # (t0, t1) per muscle
        self.force_scale = None           # None: the published law; else (n,) per muscle

    @property
    def force_scale(self):
        """None (the published law) or (n,) per-muscle multipliers; set_force_scale checks."""
        return self._force_scale

    @force_scale.setter
    def force_scale(self, scale) -> None:
        # evaluate_step's constants follow whatever sets it (ControllerCore restores it)
        self._force_scale = scale
        self._build_step_constants()

    def set_force_scale(self, scale) -> None:
        """Per-muscle multiplier of the force law (n values > 0, finite); all ones: None."""
        scale = np.asarray(scale, dtype=float)
        if scale.shape != (self.n,) or not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise ValueError(f'muscle force scale must be {self.n} finite values > 0, got '
                             f'{scale.tolist()!r}')
        self.force_scale = None if np.all(scale == 1.0) else scale

    @property
    def threshold(self) -> tuple:
        """(t0, t1): each muscle's threshold pressure p_th = t0 + t1 eps (Pa), as lists."""
        return self._threshold

    def set_threshold(self, t0, t1) -> None:
        """Each muscle's threshold pressure at rest t0 (Pa) and its rise per contraction t1."""
        t0, t1 = (np.asarray(t, dtype=float) for t in (t0, t1))
        for name, t in (('threshold', t0), ('threshold slope', t1)):
            if t.shape != (self.n,) or not np.all(np.isfinite(t)) or np.any(t < 0):
                raise ValueError(f'muscle {name} must be {self.n} finite values >= 0, got '
                                 f'{t.tolist()!r}')
        if np.any(t0 >= self.p_max):
            raise ValueError(f'muscle threshold must be below p_max, got {t0.tolist()!r}')
        self._threshold = (t0.tolist(), t1.tolist())
        self._build_step_constants()

    def thresholds(self, eps) -> list:
        """Each muscle's threshold pressure at contractions eps (Pa, >= 0), as a list."""
        t0, t1 = self._threshold
        return [max(a + b * e, 0.0) for a, b, e in zip(t0, t1, eps)]

    def _build_step_constants(self) -> None:
        """Per hinge, per muscle: evaluate_step's constants (geometry, contraction, law)."""
        scale = [1.0] * self.n if self._force_scale is None else \
            np.asarray(self._force_scale, dtype=float).tolist()
        t0, t1 = self._threshold
        # per muscle: x (3), k (3), base, 1 / L0, the law's a k b area zero, scale, p_max,
        # threshold t0 t1
        rows = [(*att, base, inv, *law, sc, p, a, b) for att, (base, inv), law, sc, p, a, b in zip(
            self._attachments, self._contraction, self._constants, scale, self._p_max, t0, t1)]
        # a scale of 1.0 multiplies exactly: the unscaled law's values to the last bit
        self._step_constants = [rows[sl] for sl in self.hinge_slices]

    def evaluate(self, q) -> MuscleState:
        """q: 6 finite joint angles (rad), validated by the caller."""
        lengths, (a1, a2), eps, f_max, shape = self.evaluate_lists(q)
        k = self._split
        full = np.zeros((6, self.n))
        full[:3, :k], full[3:, k:] = a1, a2
        return MuscleState(np.array(lengths), np.array(eps), full, np.array(f_max),
                           np.array(shape), k)

    def evaluate_lists(self, q):
        """
        Evaluate in the loop form, on lists of floats.

        Returns lengths, (A_1, A_2) as rows, contractions, F_max, shape.
        """
        lengths, blocks = self.geometry(q)
        eps = [base - length * inv for length, (base, inv) in zip(lengths, self._contraction)]
        shape = self.shape_list(eps)
        return lengths, blocks, eps, self.max_force_list(eps, shape), shape

    def evaluate_step(self, q, target):
        """
        Evaluate the control step's quantities in one pass per hinge, on lists of floats.

        q: 6 joint angles; target: the allocation's target tensions (10). Returns (A_1, A_2)
        as rows, contractions, F_max and shape (the values of evaluate_lists), and per hinge
        (G00, G01, G02, G11, G12, G22, T0, T1, T2): G = A_h A_h^T (upper triangle), T = A_h
        target_h, each sum in the muscles' order.
        """
        a1, b1, c1, a2, b2, c2 = q
        k = self._split
        rows1, eps1, fmax1, shape1, gram1 = self._hinge_step(a1, b1, c1, self._step_constants[0],
                                                             target[:k])
        rows2, eps2, fmax2, shape2, gram2 = self._hinge_step(a2, b2, c2, self._step_constants[1],
                                                             target[k:])
        return (rows1, rows2), eps1 + eps2, fmax1 + fmax2, shape1 + shape2, (gram1, gram2)

    @staticmethod
    def _hinge_step(a, b, c, constants, target):
        """evaluate_step for one hinge at Euler angles a, b, c (X-Y-Z)."""
        # pma_description.model._rotation_and_axes: R = Rx(a) Ry(b) Rz(c) and the joint axes
        ca, sa, cb, sb, cc, sc = _cos(a), _sin(a), _cos(b), _sin(b), _cos(c), _sin(c)
        r00, r01, r02 = cb * cc, -cb * sc, sb
        r10, r11, r12 = ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb
        r20, r21, r22 = sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb
        wb1, wb2, wc0, wc1, wc2 = ca, sa, sb, -sa * cb, ca * cb
        alpha, beta, gamma, eps, f_max, shape = [], [], [], [], [], []
        g00 = g01 = g02 = g11 = g12 = g22 = t0 = t1 = t2 = 0.0
        for (x0, x1, x2, k0, k1, k2, base, inv, la, lk, lb, area, zero, scale, p_max, th0,
             th1), f in zip(constants, target):
            # ShoulderModel.muscle_geometry_lists, operation for operation
            p0 = r00 * x0 + r01 * x1 + r02 * x2
            p1 = r10 * x0 + r11 * x1 + r12 * x2
            p2 = r20 * x0 + r21 * x1 + r22 * x2
            d0, d1, d2 = p0 + k0, p1 + k1, p2 + k2
            length = _sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            m0 = (k1 * p2 - k2 * p1) / length
            m1 = (k2 * p0 - k0 * p2) / length
            m2 = (k0 * p1 - k1 * p0) / length
            v1 = wb1 * m1 + wb2 * m2
            v2 = wc0 * m0 + wc1 * m1 + wc2 * m2
            alpha.append(m0)
            beta.append(v1)
            gamma.append(v2)
            # contraction (contractions_from_lengths) and the law's shape (shape_list)
            e = base - length * inv
            eps.append(e)
            if e < zero:
                w = 1.0 - lk * e
                bracket = la * (w * w) - lb
                s = area * (bracket if bracket > 0.0 else 0.0) * scale
            else:
                s = 0.0
            shape.append(s)
            th = th0 + th1 * e                 # the threshold (max_force_list's operations)
            top = p_max - th if th > 0.0 else p_max
            f_max.append(top * s if top > 0.0 else 0.0)
            # the allocation's sums (ActiveSetQP._dual_free)
            g00 += m0 * m0
            g01 += m0 * v1
            g02 += m0 * v2
            g11 += v1 * v1
            g12 += v1 * v2
            g22 += v2 * v2
            t0 += m0 * f
            t1 += v1 * f
            t2 += v2 * f
        return ((alpha, beta, gamma), eps, f_max, shape,
                (g00, g01, g02, g11, g12, g22, t0, t1, t2))

    def geometry(self, q):
        """ShoulderModel.muscle_geometry_lists: (lengths, (A_1, A_2)) as floats."""
        return self.model.muscle_geometry_lists(q)

    def shape(self, eps) -> np.ndarray:
        """TonduLopez.shape of every muscle's law at contractions eps (N/Pa)."""
        return np.array(self.shape_list(np.asarray(eps, dtype=float).tolist()))

    def shape_list(self, eps) -> list:
        """Shape on a list of floats, as a list."""
        out = []
        for e, (a, k, b, area, zero) in zip(eps, self._constants):
            if e < zero:                    # NaN too gives 0, as the law's np.where does
                w = 1.0 - k * e
                bracket = a * (w * w) - b
                out.append(area * (bracket if bracket > 0.0 else 0.0))
            else:
                out.append(0.0)
        scale = self.force_scale
        return out if scale is None else [f * k for f, k in zip(out, scale.tolist())]

    def max_force_list(self, eps, shape) -> list:
        """F_max at contractions eps, the shape there given: shape (p_max - p_th), as a list."""
        return [max(p - th, 0.0) * s for p, th, s in zip(self._p_max, self.thresholds(eps), shape)]

    def max_forces(self, eps) -> np.ndarray:
        eps = np.asarray(eps, dtype=float).tolist()
        return np.array(self.max_force_list(eps, self.shape_list(eps)))

    def pressures(self, tensions, eps, shape=None) -> np.ndarray:
        """
        Return P(F, L) of the model's force law, clamped to [0, p_max] per muscle (Pa).

        shape: the law's shape at eps if known (MuscleState.shape).
        """
        eps = np.asarray(eps, dtype=float).tolist()
        return np.array(self.pressure_list(
            np.asarray(tensions, dtype=float).tolist(), eps,
            self.shape_list(eps) if shape is None else np.asarray(shape, dtype=float).tolist()))

    def pressure_list(self, tensions, eps, shape) -> list:
        """Pressures on lists of floats (the shape at eps given), as a list."""
        # every muscle can pull and every tension is finite (NaN fails either; or sums beyond
        # 1e308)
        if min(shape) > 0.0 and math.isfinite(sum(shape) + sum(tensions)):
            out = []                        # (a loop: cheaper than a comprehension here)
            for f, s, p, t0, t1, e in zip(tensions, shape, self._p_max, *self._threshold, eps):
                th = t0 + t1 * e
                x = f / s + (th if th > 0.0 else 0.0)
                out.append(0.0 if x < 0.0 else p if x > p else x)
            return out
        tensions = np.array(tensions)
        eps = np.array(eps)
        if self.force_scale is not None:           # the law's pressure of the unscaled force
            tensions = tensions / self.force_scale
        out = np.empty(self.n)
        for law, idx in self._groups:
            out[idx] = law.pressure(tensions[idx], eps[idx], self.p_max[idx])
        # above the threshold where the muscle can pull (a slack one's stays the law's)
        th = np.array(self.thresholds(eps.tolist()))
        out = np.where(np.array(shape) > 0.0, np.minimum(out + th, self.p_max), out)
        return out.tolist()

    def jacobian(self, state: MuscleState) -> np.ndarray:
        """Return the full 10x6 dL/dq (for tests and diagnostics; the loop uses torque_maps)."""
        return -state.torque_map.T
