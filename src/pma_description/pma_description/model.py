"""ShoulderModel: kinematics (Eq. 1-3), muscle Jacobian (Eq. 7), dynamics (Eq. 4-6).

Kinematics and the muscle Jacobian are closed form over the parameters; the rigid-body dynamics
come from Pinocchio built from the generated URDF, so there is one model of the inertias.

    from pma_description import ShoulderModel
    model = ShoulderModel.load()
    model.end_point(np.zeros(6))

Joint order: scapula_x, scapula_y, scapula_z, humerus_x, humerus_y, humerus_z
(q = alpha1 beta1 gamma1 alpha2 beta2 gamma2). Muscles: pma_1 .. pma_10.
"""

from typing import Sequence

import math

import numpy as np

from .muscle_force import TonduLopez
from .params import JOINT_NAMES, ParameterError, ShoulderParams, load_params
from .rotations import euler_xyz_to_matrix
from .urdf import build_urdf


def _euler_terms(a: float, b: float, c: float) -> list:
    """The 36 entries of R = Rx(a) Ry(b) Rz(c) followed by dR/da, dR/db, dR/dc (row-major).
    Scalar math into one flat list: this is on the control loop's path."""
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), \
        math.sin(c)
    return [
        cb * cc, -cb * sc, sb,
        ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb,
        sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb,
        0.0, 0.0, 0.0,
        -sa * sc + ca * sb * cc, -sa * cc - ca * sb * sc, -ca * cb,
        ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb,
        -sb * cc, sb * sc, cb,
        sa * cb * cc, -sa * cb * sc, sa * sb,
        -ca * cb * cc, ca * cb * sc, -ca * sb,
        -cb * sc, -cb * cc, 0.0,
        ca * cc - sa * sb * sc, -ca * sc - sa * sb * cc, 0.0,
        sa * cc + ca * sb * sc, -sa * sc + ca * sb * cc, 0.0]


def euler_and_derivatives(q):
    """For both hinges: array (2, 4, 3, 3) = [hinge][R, dR/da, dR/db, dR/dc]."""
    return np.array(_euler_terms(q[0], q[1], q[2]) + _euler_terms(q[3], q[4], q[5])
                    ).reshape(2, 4, 3, 3)


class ShoulderModel:
    """The shoulder of the parameters file, with Pinocchio for M, h and G."""

    joint_names = JOINT_NAMES

    def __init__(self, params: ShoulderParams):
        self.params = params
        self.muscle_names = params.muscle_names
        self.n_muscles = len(params.muscles)
        ms = params.muscles
        n1 = sum(m.hinge == 1 for m in ms)      # params guarantee: hinge-1 muscles come first
        self._rows1, self._rows2 = slice(0, n1), slice(n1, len(ms))
        self._origin = np.array([m.origin_m for m in ms])
        self._insertion = np.array([m.insertion_m for m in ms])
        # Per hinge: (moving attachments x_i, x_i^T, fixed part of the muscle vector).
        self._hinge_terms = [
            (self._insertion[rows], np.ascontiguousarray(self._insertion[rows].T),
             offset - self._origin[rows], rows, cols)
            for rows, offset, cols in ((self._rows1, params.hinge1_m, slice(0, 3)),
                                       (self._rows2, params.hinge2_m, slice(3, 6)))]
        self.nominal_length = np.array([m.type.nominal_length_m for m in ms])
        self.connector_length = np.array([m.connector_length_m for m in ms])
        self.max_contraction = np.array([m.type.max_contraction for m in ms])
        self.max_stretch = np.array([m.type.max_stretch for m in ms])
        self.p_max = params.p_max_pa
        fms = [m.type.force_model for m in ms]
        self.force_model = TonduLopez(radius_m=np.array([f.radius_m for f in fms]),
                                      a=np.array([f.a for f in fms]),
                                      b=np.array([f.b for f in fms]),
                                      k=np.array([f.k for f in fms]))
        self.urdf = build_urdf(params)
        self._pin = None
        self._check_home()

    def _check_home(self):
        """Every muscle must be within its working range at the home pose (else: name it)."""
        eps = self.contractions(np.zeros(6))
        for m, e in zip(self.params.muscles, eps):
            if not -m.type.max_stretch <= e <= m.type.max_contraction:
                raise ParameterError(
                    f"{self.params.source}: muscle {m.name} is out of its working range at the "
                    f"home pose: contraction {e:.3f} not in [{-m.type.max_stretch}, "
                    f"{m.type.max_contraction}] (check its attachment points and connector "
                    "length)")

    @classmethod
    def load(cls, path: str = None) -> "ShoulderModel":
        return cls(load_params(path))

    # ------------------------------------------------------------------ kinematics (Eq. 1-3)
    @staticmethod
    def _q(q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (6,):
            raise ValueError(f"q must have 6 elements {JOINT_NAMES}, got shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"q must be finite, got {q}")
        return q

    def hinge_rotations(self, q):
        """(R12, R23): scapula in trunk, humerus in scapula."""
        q = self._q(q)
        return euler_xyz_to_matrix(q[:3]), euler_xyz_to_matrix(q[3:])

    def end_point(self, q) -> np.ndarray:
        """O4 in the trunk frame (m), Eq. 1."""
        r12, r23 = self.hinge_rotations(q)
        p = self.params
        return p.hinge1_m + r12 @ (p.hinge2_m + r23 @ p.end_point_m)

    def end_points(self, qs) -> np.ndarray:
        """end_point over a batch of configurations, shape (N, 6) -> (N, 3). Vectorized."""
        qs = np.asarray(qs, dtype=float)
        r12 = _batch_euler(qs[:, :3])
        r23 = _batch_euler(qs[:, 3:])
        p = self.params
        inner = p.hinge2_m + r23 @ p.end_point_m
        return p.hinge1_m + np.einsum("nij,nj->ni", r12, inner)

    def muscle_state(self, q):
        """(lengths (10,), J = dL/dq (10, 6)) in one pass: what the control loop needs.

        Eq. 2: L_i = |R12 B_i + O2 - A_i| (i = 1-4); Eq. 3: L_i = |R23 C_i + O3 - B_i| (5-10).
        J (Eq. 7) in closed form: dL_i/dq_k = u_i . (dR/dq_k) x_i, u_i the unit muscle vector and
        x_i its moving attachment; block diagonal by hinge.
        """
        q = self._q(q)
        jac = np.zeros((self.n_muscles, 6))
        lengths = np.empty(self.n_muscles)
        for (x, xt, fixed, rows, cols), terms in zip(self._hinge_terms,
                                                      euler_and_derivatives(q)):
            rot, drot = terms[0], terms[1:]
            vec = x @ rot.T + fixed                              # (n, 3) muscle vectors
            length = np.sqrt(np.einsum("ij,ij->i", vec, vec))
            # (drot @ x^T): (3 [k], 3 [xyz], n); contract xyz with the unit vectors.
            jac[rows, cols] = np.einsum("kjn,nj->nk", drot @ xt, vec / length[:, None])
            lengths[rows] = length
        return lengths, jac

    def muscle_lengths(self, q) -> np.ndarray:
        """Distances between each muscle's attachment points (m), Eq. 2-3."""
        return self.muscle_state(q)[0]

    def contractions_from_lengths(self, lengths) -> np.ndarray:
        """Contraction ratio of each muscle's active part: (L0 - (L - connectors)) / L0."""
        active = np.asarray(lengths, dtype=float) - self.connector_length
        return (self.nominal_length - active) / self.nominal_length

    def contractions(self, q) -> np.ndarray:
        return self.contractions_from_lengths(self.muscle_lengths(q))

    def muscle_jacobian(self, q) -> np.ndarray:
        """J = dL/dq (10 x 6, m/rad), closed form (Eq. 7); block diagonal by hinge."""
        return self.muscle_state(q)[1]

    def muscle_torque(self, q, tensions) -> np.ndarray:
        """Joint torques (N m) from muscle tensions (N, pulling > 0): tau = -J^T F."""
        f = np.asarray(tensions, dtype=float)
        if f.shape != (self.n_muscles,):
            raise ValueError(f"tensions must have {self.n_muscles} elements, got {f.shape}")
        return -self.muscle_jacobian(q).T @ f

    def muscle_force(self, pressures_pa, q) -> np.ndarray:
        """Static tension (N) of every muscle at the given pressures and configuration."""
        return self.force_model.force(pressures_pa, self.contractions(q))

    def max_tensions(self, q) -> np.ndarray:
        """F_max(L): each muscle's force at its P_max at its current length."""
        return self.force_model.force(self.p_max, self.contractions(q))

    def muscle_pressure(self, tensions, q) -> np.ndarray:
        """Inverse static model P(F, L) clamped to [0, P_max] per muscle (Pa)."""
        return self.force_model.pressure(tensions, self.contractions(q), self.p_max)

    # ------------------------------------------------------------------ dynamics (Eq. 4-6)
    @property
    def pinocchio(self):
        """(model, data) of Pinocchio built from the generated URDF (built on first use)."""
        if self._pin is None:
            import pinocchio as pin
            model = pin.buildModelFromXML(self.urdf)
            model.gravity.linear = self.params.gravity_m_s2
            names = [model.names[i] for i in range(1, model.njoints)]
            if tuple(names) != JOINT_NAMES:
                raise RuntimeError(f"URDF joint order {names} != {JOINT_NAMES}")
            self._pin = (model, model.createData())
        return self._pin

    def mass_matrix(self, q) -> np.ndarray:
        import pinocchio as pin
        model, data = self.pinocchio
        return pin.crba(model, data, self._q(q)).copy()

    def nonlinear_effects(self, q, qd) -> np.ndarray:
        """h(q, qd) = V(q, qd) qd + G(q) (N m)."""
        import pinocchio as pin
        model, data = self.pinocchio
        return pin.nonLinearEffects(model, data, self._q(q), self._q(qd)).copy()

    def gravity(self, q) -> np.ndarray:
        import pinocchio as pin
        model, data = self.pinocchio
        return pin.computeGeneralizedGravity(model, data, self._q(q)).copy()

    def frame_names(self) -> Sequence[str]:
        model, _ = self.pinocchio
        return [f.name for f in model.frames]

    def frame_pose(self, name: str, q) -> np.ndarray:
        """4x4 pose of a URDF frame in the trunk frame."""
        import pinocchio as pin
        model, data = self.pinocchio
        if not model.existFrame(name):
            raise KeyError(f"unknown frame {name!r}; frames: {', '.join(self.frame_names())}")
        fid = model.getFrameId(name)
        pin.framesForwardKinematics(model, data, self._q(q))
        return data.oMf[fid].homogeneous.copy()


def _batch_euler(angles: np.ndarray) -> np.ndarray:
    """Rx Ry Rz for a batch (N, 3) -> (N, 3, 3)."""
    a, b, c = angles[:, 0], angles[:, 1], angles[:, 2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    r = np.empty((angles.shape[0], 3, 3))
    r[:, 0, 0] = cb * cc
    r[:, 0, 1] = -cb * sc
    r[:, 0, 2] = sb
    r[:, 1, 0] = ca * sc + sa * sb * cc
    r[:, 1, 1] = ca * cc - sa * sb * sc
    r[:, 1, 2] = -sa * cb
    r[:, 2, 0] = sa * sc - ca * sb * cc
    r[:, 2, 1] = sa * cc + ca * sb * sc
    r[:, 2, 2] = ca * cb
    return r
