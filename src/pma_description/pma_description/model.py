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

import numpy as np

from .params import JOINT_NAMES, ParameterError, ShoulderParams, load_params
from .rotations import euler_xyz_to_matrix, rot_x, rot_y, rot_z
from .urdf import build_urdf


def _euler_derivatives(angles):
    """R and dR/d(alpha, beta, gamma) for R = Rx Ry Rz."""
    a, b, c = angles
    rx, ry, rz = rot_x(a), rot_y(b), rot_z(c)
    # d/dt Rk(t) = Rk(t) [axis]x
    hx = np.array([[0, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=float)
    hy = np.array([[0, 0, 1], [0, 0, 0], [-1, 0, 0]], dtype=float)
    hz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 0]], dtype=float)
    r = rx @ ry @ rz
    return r, (rx @ hx @ ry @ rz, rx @ ry @ hy @ rz, r @ hz)


class ShoulderModel:
    """The shoulder of the parameters file, with Pinocchio for M, h and G."""

    joint_names = JOINT_NAMES

    def __init__(self, params: ShoulderParams):
        self.params = params
        self.muscle_names = params.muscle_names
        self.n_muscles = len(params.muscles)
        ms = params.muscles
        self._h1 = np.array([m.hinge == 1 for m in ms])
        self._origin = np.array([m.origin_m for m in ms])
        self._insertion = np.array([m.insertion_m for m in ms])
        self.nominal_length = np.array([m.type.nominal_length_m for m in ms])
        self.connector_length = np.array([m.connector_length_m for m in ms])
        self.max_contraction = np.array([m.type.max_contraction for m in ms])
        self.max_stretch = np.array([m.type.max_stretch for m in ms])
        self.p_max = params.p_max_pa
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
        inner = p.hinge2_m + np.einsum("nij,j->ni", r23, p.end_point_m)
        return p.hinge1_m + np.einsum("nij,nj->ni", r12, inner)

    def _muscle_vectors(self, q):
        """Attachment-to-attachment vectors (hinge 1 in frame 1, hinge 2 in frame 2)."""
        r12, r23 = self.hinge_rotations(q)
        p = self.params
        d = np.empty((self.n_muscles, 3))
        h1 = self._h1
        d[h1] = self._insertion[h1] @ r12.T + p.hinge1_m - self._origin[h1]          # Eq. 2
        d[~h1] = self._insertion[~h1] @ r23.T + p.hinge2_m - self._origin[~h1]       # Eq. 3
        return d

    def muscle_lengths(self, q) -> np.ndarray:
        """Distances between each muscle's attachment points (m), Eq. 2-3."""
        return np.linalg.norm(self._muscle_vectors(q), axis=1)

    def contractions(self, q) -> np.ndarray:
        """Contraction ratio of each muscle's active part: (L0 - (L - connectors)) / L0."""
        active = self.muscle_lengths(q) - self.connector_length
        return (self.nominal_length - active) / self.nominal_length

    def muscle_jacobian(self, q) -> np.ndarray:
        """J = dL/dq (10 x 6, m/rad), closed form (Eq. 7); block diagonal by hinge."""
        q = self._q(q)
        d = self._muscle_vectors(q)
        u = d / np.linalg.norm(d, axis=1, keepdims=True)
        _, d1 = _euler_derivatives(q[:3])
        _, d2 = _euler_derivatives(q[3:])
        jac = np.zeros((self.n_muscles, 6))
        h1 = self._h1
        for k in range(3):
            jac[h1, k] = np.einsum("ij,ij->i", u[h1], self._insertion[h1] @ d1[k].T)
            jac[~h1, 3 + k] = np.einsum("ij,ij->i", u[~h1], self._insertion[~h1] @ d2[k].T)
        return jac

    def muscle_torque(self, q, tensions) -> np.ndarray:
        """Joint torques (N m) from muscle tensions (N, pulling > 0): tau = -J^T F."""
        f = np.asarray(tensions, dtype=float)
        if f.shape != (self.n_muscles,):
            raise ValueError(f"tensions must have {self.n_muscles} elements, got {f.shape}")
        return -self.muscle_jacobian(q).T @ f

    def muscle_force(self, pressures_pa, q) -> np.ndarray:
        """Static tension (N) of every muscle at the given pressures and configuration."""
        eps = self.contractions(q)
        return np.array([m.type.force_model.force(p, e)
                         for m, p, e in zip(self.params.muscles, pressures_pa, eps)])

    def max_tensions(self, q) -> np.ndarray:
        """F_max(L): each muscle's force at its P_max at its current length."""
        return self.muscle_force(self.p_max, q)

    def muscle_pressure(self, tensions, q) -> np.ndarray:
        """Inverse static model P(F, L) clamped to [0, P_max] per muscle (Pa)."""
        eps = self.contractions(q)
        return np.array([m.type.force_model.pressure(f, e, m.p_max_pa)
                         for m, f, e in zip(self.params.muscles, tensions, eps)])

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
