"""
Rig calibration: each hinge's muscle force scale and every joint axis's friction, from a run.

The paper's laws cancel the model's dynamics exactly; a rig's muscles pull some percent off the
published force law and its ball joints rub. Both stay in the loop as a torque the feedback must
answer, and the valves' lag caps how stiffly it can (laws.py): on the benchmark plant the light
x joints then miss the paper's figures by up to eight times (pma_bringup test_paper_bar.py). A
calibration measures what the model leaves out, from a recorded run of the `excitation`
reference (the beta and gamma joints of both hinges at once, pma_planner):

    M(q) qdd + h(q, qd) = k_h A(q) F(p, q) - Y(q, qd) [c; b] + o      per hinge h, every sample

with the model's mass matrix and bias (Pinocchio), its muscle torque map A and force law F at
the measured pressures p, the friction regressor Y of friction.py (Coulomb c and viscous b per
ball-joint body axis) and a constant offset o per joint (what is left, e.g. a centre of mass a
few millimetres off; not used by the controller, whose integral action takes it). qdd comes
from the measured joint rates by a Savitzky-Golay derivative. A linear least-squares fit with
k > 0, c >= 0, b >= 0 (scipy's lsq_linear) gives the parameters; the Coulomb term's smoothing
velocity is the one of a log grid whose fit leaves the least residual.

Units of the model: a rig whose links are heavier than the model's by s needs s times the
torque; the fit then finds k / s and c / s, b / s, which is what the controller must use to
cancel it (the product k A F is the torque the model's dynamics will get).

    cal = fit_calibration(model, q, qd, pressures, dt)   # samples at a constant period dt
    params = cal.controller_params()          # {"friction.coulomb_nm": [...], ...}
No rclpy import.
"""

from dataclasses import dataclass
from typing import Dict, List, Optional

import numpy as np

from .friction import friction_regressor, JointFriction
from .muscles import MuscleEvaluator

MIN_SAMPLES = 200
#: the pressures' smoothing window (s): the excitation's motion is below 1 Hz
PRESSURE_WINDOW_S = 0.1


class CalibrationError(ValueError):
    """The run cannot calibrate: too short, not finite, or the joints did not move."""


@dataclass
class Calibration:
    force_scale: np.ndarray          # (2,) per hinge (per_muscle: their force-weighted mean)
    friction: JointFriction          # per body axis, in the model's units (see above)
    offsets_nm: np.ndarray           # (6,) constant torque the fit needed besides (N m)
    rms_residual_nm: np.ndarray      # (6,) per joint, after the fit
    rms_uncalibrated_nm: np.ndarray  # (6,) per joint, with k = 1, no friction, no offset
    samples: int
    muscle_hinge: np.ndarray         # (n_muscles,) hinge index of each muscle
    # per_muscle: one scale per muscle and its standard error (None: one per hinge)
    muscle_scale: Optional[np.ndarray] = None
    muscle_scale_std: Optional[np.ndarray] = None
    # each scale's variance inflation: how much the run confuses it with the other unknowns
    muscle_scale_inflation: Optional[np.ndarray] = None
    # threshold: per hinge, the threshold pressure at rest and its rise per contraction (Pa)
    threshold_rest_pa: Optional[np.ndarray] = None
    threshold_per_contraction_pa: Optional[np.ndarray] = None

    def muscle_force_scale(self) -> List[float]:
        if self.muscle_scale is not None:
            return [float(k) for k in self.muscle_scale]
        return [float(self.force_scale[h]) for h in self.muscle_hinge]

    def controller_params(self) -> Dict[str, object]:
        """Return this calibration's controller parameters (flat names of controller.yaml)."""
        out = {'friction.coulomb_nm': self.friction.coulomb_nm.tolist(),
               'friction.viscous_nm_s_rad': self.friction.viscous_nm_s_rad.tolist(),
               'friction.velocity_rad_s': float(self.friction.velocity_rad_s),
               'muscle_force_scale': self.muscle_force_scale()}
        if self.threshold_rest_pa is not None:
            out['muscle_threshold.rest_pa'] = [float(self.threshold_rest_pa[h])
                                               for h in self.muscle_hinge]
            out['muscle_threshold.per_contraction_pa'] = [
                float(self.threshold_per_contraction_pa[h]) for h in self.muscle_hinge]
        return out

    def summary(self) -> Dict[str, object]:
        return {**self.controller_params(), 'force_scale_per_hinge': self.force_scale.tolist(),
                'offsets_nm': self.offsets_nm.tolist(),
                'rms_residual_nm': self.rms_residual_nm.tolist(),
                'rms_uncalibrated_nm': self.rms_uncalibrated_nm.tolist(),
                'samples': int(self.samples),
                'muscle_force_scale_std': (None if self.muscle_scale_std is None
                                           else self.muscle_scale_std.tolist()),
                'muscle_force_scale_inflation': (None if self.muscle_scale_inflation is None
                                                 else self.muscle_scale_inflation.tolist()),
                'threshold_per_hinge_pa': (None if self.threshold_rest_pa is None else
                                           [self.threshold_rest_pa.tolist(),
                                            self.threshold_per_contraction_pa.tolist()])}


def savgol_derivative(x: np.ndarray, dt: float, window_s: float) -> np.ndarray:
    """d/dt of the rows of x (N, m) at a constant period dt: a quadratic fitted over window_s."""
    from scipy.signal import savgol_filter
    n = max(5, int(round(window_s / dt)) | 1)
    if x.shape[0] < n:
        raise CalibrationError(f'{x.shape[0]} samples: fewer than one derivative window ({n})')
    return savgol_filter(x, n, 2, deriv=1, delta=dt, axis=0)


def savgol_smooth(x: np.ndarray, dt: float, window_s: float) -> np.ndarray:
    """
    Return the rows of x (N, m) smoothed by a quadratic fitted over window_s.

    The pressures are regressors of the fit: their sensors' noise, left in, biases every scale
    low (errors in variables: 500 Pa of white noise cost the light humerus 21 %).
    """
    from scipy.signal import savgol_filter
    n = max(5, int(round(window_s / dt)) | 1)
    if x.shape[0] < n:
        raise CalibrationError(f'{x.shape[0]} samples: fewer than one smoothing window ({n})')
    return savgol_filter(x, n, 2, axis=0)


#: the smoothing velocities of the Coulomb term tried when none is given (rad/s, log-spaced)
VELOCITY_GRID_RAD_S = tuple(float(v) for v in 0.002 * np.sqrt(2.0) ** np.arange(11))
#: a fitted force scale outside this is the law failing, not a muscle off its datasheet: the
#: benchmark family's rigs need 0.62-1.1 (muscles 0.81-0.99, links 0.9-1.3 times the model's)
PLAUSIBLE_FORCE_SCALE = (0.4, 2.5)
#: the threshold fit's passes at most: each drops the samples where a muscle is below it
THRESHOLD_PASSES = 6
#: a joint whose 90th percentile of |qd| stays below this did not move enough to fit (rad/s)
MOVING_RAD_S = 0.05


def fit_calibration(model, q, qd, pressures, dt: float, velocity_rad_s: Optional[float] = None,
                    per_axis: bool = False, window_s: float = 0.05,
                    trim_s: float = 0.1, per_muscle: bool = False,
                    max_scale_std: float = 0.05, threshold: bool = False) -> Calibration:
    """
    Fit the calibration to samples q, qd (N, 6) and measured pressures (N, n_muscles) (Pa).

    The samples are taken every dt seconds (joint order of the model; muscle order of its
    parameters).

    velocity_rad_s: the Coulomb term's smoothing velocity v0; None: the one of
    VELOCITY_GRID_RAD_S whose fit leaves the least squared residual (a rig's friction need not
    have the simulator's shape: the fit finds it). per_axis False: one Coulomb and one viscous
    moment per ball joint, the same about its three body axes (one bearing; the excitation then
    need not twist the x joints, which an uncalibrated controller moves poorly); True: one per
    body axis (a run that moves all six).

    per_muscle: one force scale per muscle instead of one per hinge, each with its standard
    error and variance inflation. The muscles of a hinge are told apart only where their forces
    vary independently of the torque, e.g. by co-contraction in the allocation's null space; a
    muscle whose scale's standard error exceeds max_scale_std (relative) is a CalibrationError
    naming it. The standard error does not hold the bias where the muscles co-vary: on a
    synthetic run with 500 Pa of sensor noise and no co-contraction the humerus scales were off
    by 3-8 % at 0.6-1.5 % standard error (inflation 5000-30000), with 20 N of co-contraction by
    1.5 % (inflation 2000-3500; test_calibration.py).

    threshold: also fit each hinge's threshold pressure p_th = t0 + t1 eps (muscles.py), the
    muscles' force then k shape(eps) (p - p_th): two more unknowns per hinge, k t0 and k t1
    (>= 0), whose columns are the torques of shape and of shape eps. Per hinge only.
    """
    q, qd, p = (np.asarray(a, dtype=float) for a in (q, qd, pressures))
    n_m = model.n_muscles
    if q.ndim != 2 or q.shape[1] != 6 or qd.shape != q.shape or p.shape != (q.shape[0], n_m):
        raise CalibrationError(f'need q, qd (N, 6) and pressures (N, {n_m}); got '
                               f'{q.shape}, {qd.shape}, {p.shape}')
    if not (np.isfinite(dt) and dt > 0):
        raise CalibrationError(f'sample period must be > 0, got {dt}')
    if velocity_rad_s is not None and not (np.isfinite(velocity_rad_s) and velocity_rad_s > 0):
        raise CalibrationError(f'velocity_rad_s must be > 0, got {velocity_rad_s}')
    if q.shape[0] < MIN_SAMPLES:
        raise CalibrationError(f'{q.shape[0]} samples: need at least {MIN_SAMPLES}')
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(p))):
        raise CalibrationError('the samples hold NaN or inf values')
    qdd = savgol_derivative(qd, dt, window_s)
    p = savgol_smooth(p, dt, PRESSURE_WINDOW_S)
    trim = max(int(round(trim_s / dt)), 0)          # the filter's edges
    keep = slice(trim, q.shape[0] - trim)
    q, qd, qdd, p = q[keep], qd[keep], qdd[keep], p[keep]
    moving = np.percentile(np.abs(qd), 90, axis=0) >= MOVING_RAD_S
    # each ball joint must turn (all its axes if they are fitted one by one)
    need_moving = np.ones(6, bool) if per_axis else np.array([0, 1, 1, 0, 1, 1], bool)
    if np.any(need_moving & ~moving):
        idle = [n for n, i, m in zip(model.joint_names, need_moving, moving) if i and not m]
        raise CalibrationError(f'joints {idle} hardly moved (90th percentile of |qd| < '
                               f'{MOVING_RAD_S:g} rad/s): record the excitation reference')

    import pinocchio
    pm, pd = model.pinocchio
    need = np.array([pinocchio.rnea(pm, pd, a, b, c) for a, b, c in zip(q, qd, qdd)])
    muscles = MuscleEvaluator(model)
    if threshold and per_muscle:
        raise CalibrationError('the threshold is fitted per hinge: per_muscle and threshold '
                               'exclude each other')
    unit_torque = np.empty((q.shape[0], 6, n_m))       # each muscle's torque per Pa
    eps = np.empty((q.shape[0], n_m))
    for i in range(q.shape[0]):
        state = muscles.evaluate(q[i])
        unit_torque[i] = state.torque_map * state.shape
        eps[i] = state.contractions
    uncalibrated = (unit_torque * p[:, None, :]).sum(axis=2)     # the published law's torque
    hinge = np.zeros(n_m, dtype=int)
    hinge[model.hinge_slices[1]] = 1
    velocities = VELOCITY_GRID_RAD_S if velocity_rad_s is None else (float(velocity_rad_s),)
    pulls = np.ones_like(p, dtype=bool)       # the muscles above their threshold, per sample
    for _ in range(THRESHOLD_PASSES if threshold else 1):
        per_muscle_torque = unit_torque * (p * pulls)[:, None, :]
        muscle_torque = per_muscle_torque.sum(axis=2)
        thr = _threshold_columns(unit_torque * pulls[:, None, :], eps, model.hinge_slices) \
            if threshold else None
        columns = per_muscle_torque if per_muscle else None
        fits = [_fit(need, muscle_torque, friction_regressor(q, qd, v0), per_axis,
                     columns, model.hinge_slices, thr) + (v0,) for v0 in velocities]
        force_scale, coulomb, viscous, offsets, residual, scales, std, vif, kth, v0 = min(
            fits, key=lambda f: float(np.sum(f[4] ** 2)))
        if not threshold:
            break
        # a muscle below its threshold pulls nothing: its columns are zero where it is
        t0, t1 = (kth[hinge, j] / force_scale[hinge] for j in (0, 1))
        now = p > t0 + t1 * eps
        if np.array_equal(now, pulls):
            break
        pulls, velocities = now, (v0,)
    if per_muscle:
        mean_p = np.mean(p, axis=0)              # the muscles' weights in the hinge's scale
        force_scale = np.array([np.average(scales[s], weights=mean_p[s])
                                for s in model.hinge_slices])
    cal = Calibration(
        force_scale=force_scale, friction=JointFriction(coulomb, viscous, v0),
        offsets_nm=offsets, rms_residual_nm=np.sqrt(np.mean(residual ** 2, axis=0)),
        rms_uncalibrated_nm=np.sqrt(np.mean((uncalibrated - need) ** 2, axis=0)),
        samples=int(q.shape[0]), muscle_hinge=hinge,
        muscle_scale=scales if per_muscle else None,
        muscle_scale_std=std if per_muscle else None,
        muscle_scale_inflation=vif if per_muscle else None,
        threshold_rest_pa=None if kth is None else kth[:, 0] / force_scale,
        threshold_per_contraction_pa=None if kth is None else kth[:, 1] / force_scale)
    _check_in_range(cal, model.muscle_names, threshold)
    if per_muscle:
        loose = [f'{model.muscle_names[i]} ({std[i] / scales[i]:.0%})' for i in range(n_m)
                 if not std[i] <= max_scale_std * scales[i]]
        if loose:
            raise CalibrationError(
                f'the run cannot tell the muscles of a hinge apart: force scales of '
                f"{', '.join(loose)} uncertain beyond {max_scale_std:.0%} (standard error): "
                "record an excitation that varies the co-contraction (the allocation's null "
                'space), or fit one scale per hinge')
    return cal


def _check_in_range(cal: Calibration, muscle_names, threshold: bool) -> None:
    """
    Raise CalibrationError naming a fitted value the controller would refuse (its schema).

    A force scale must also be plausible (PLAUSIBLE_FORCE_SCALE).
    """
    from .config_file import SCHEMA
    for name, values in cal.controller_params().items():
        if not name.startswith('muscle_'):
            continue
        lo, hi = SCHEMA.spec(name).range or (-np.inf, np.inf)
        which = "the controller's"
        if name == 'muscle_force_scale':
            lo, hi, which = max(lo, PLAUSIBLE_FORCE_SCALE[0]), min(hi, PLAUSIBLE_FORCE_SCALE[1]), \
                'the plausible'
        bad = [f'{m} {v:.4g}' for m, v in zip(muscle_names, values) if not lo <= v <= hi]
        if bad:
            raise CalibrationError(
                f"the fit's {name} is outside {which} range [{lo:g}, {hi:g}] "
                f"({', '.join(bad[:4])}{', ...' if len(bad) > 4 else ''}): the force law"
                + (' with a threshold' if threshold else '')
                + " does not describe these muscles at the run's pressures"
                + ('' if threshold else ' (muscles that pull nothing below a threshold '
                   'pressure: fit it, pma-calibrate --threshold)'))


def _threshold_columns(unit_torque, eps, hinge_slices) -> np.ndarray:
    """Return the threshold's columns (N, 6, hinge, 2): -sum(A shape), -sum(A shape eps)."""
    return np.stack([
        -np.stack([unit_torque[:, :, s].sum(axis=2) for s in hinge_slices], 2),
        -np.stack([(unit_torque[:, :, s] * eps[:, None, s]).sum(axis=2) for s in hinge_slices],
                  2)], axis=3)


def _fit(need, muscle_torque, y, per_axis: bool, columns=None, hinge_slices=None,
         threshold=None):
    """
    Bounded least squares per hinge.

    Returns force scale per hinge (2,), c (6,), b (6,), o (6,), the residual, with
    `columns` (each muscle's torque, (N, 6, n_muscles)) one scale per muscle, its standard
    error and inflation (else None, None, None), and with `threshold` (its columns, (N, 6, 2,
    2)) k t0 and k t1 per hinge (2, 2) (else None).
    """
    from scipy.optimize import lsq_linear
    force_scale, coulomb, viscous = np.ones(2), np.zeros(6), np.zeros(6)
    offsets, residual = np.zeros(6), np.zeros_like(need)
    n = need.shape[0]
    scales = std = vif = kth = None
    if threshold is not None:
        kth = np.zeros((2, 2))
    if columns is not None:
        scales, std = np.ones(columns.shape[2]), np.full(columns.shape[2], np.inf)
        vif = np.full(columns.shape[2], np.inf)
    for h, rows in enumerate((slice(0, 3), slice(3, 6))):
        axes = np.arange(rows.start, rows.stop)
        yc, yb = y[:, rows][:, :, axes], y[:, rows][:, :, 6 + axes]       # (N, 3, 3) each
        if not per_axis:                # one Coulomb and one viscous moment per ball joint
            yc, yb = yc.sum(axis=2, keepdims=True), yb.sum(axis=2, keepdims=True)
        m = yc.shape[2]
        # unknowns: k_h (or k of each of the hinge's muscles), c (m), b (m), o (3 joints)
        k_cols = (muscle_torque[:, rows, None] if columns is None
                  else columns[:, rows, hinge_slices[h]])
        nk = k_cols.shape[2]
        t_cols = (np.zeros((n, 3, 0)) if threshold is None else threshold[:, rows, h, :])
        nt = t_cols.shape[2]
        a = np.concatenate([k_cols, -yc, -yb, np.broadcast_to(np.eye(3), (n, 3, 3)), t_cols],
                           axis=2).reshape(-1, nk + 2 * m + 3 + nt)
        rhs = need[:, rows].reshape(-1)
        lo = np.r_[np.full(nk, 1e-3), np.zeros(2 * m), np.full(3, -np.inf), np.zeros(nt)]
        x = lsq_linear(a, rhs, bounds=(lo, np.full(lo.size, np.inf)), method='bvls').x
        coulomb[axes], viscous[axes] = x[nk:nk + m], x[nk + m:nk + 2 * m]
        offsets[axes] = x[nk + 2 * m:nk + 2 * m + 3]
        if nt:
            kth[h] = x[nk + 2 * m + 3:]
        res = a @ x - rhs
        residual[:, rows] = res.reshape(-1, 3)
        if columns is None:
            force_scale[h] = x[0]
        else:
            scales[hinge_slices[h]] = x[:nk]
            std[hinge_slices[h]] = _standard_errors(a, res)[:nk]
            vif[hinge_slices[h]] = _inflation(a)[:nk]
    return force_scale, coulomb, viscous, offsets, residual, scales, std, vif, kth


def _inflation(a: np.ndarray) -> np.ndarray:
    """
    Return each unknown's variance inflation factor 1 / (1 - R^2) in the regressor a.

    R^2: how well the other columns reproduce its column. 1: independent; large: the run
    cannot tell that unknown from the others, whatever the noise.
    """
    norm = np.linalg.norm(a, axis=0)
    x = a / np.where(norm > 0, norm, 1.0)
    return np.diag(np.linalg.pinv(x.T @ x))


def _standard_errors(a: np.ndarray, residual: np.ndarray, per_sample: int = 3) -> np.ndarray:
    """
    Return the least-squares standard errors of the unknowns: sqrt(diag(s^2 (A^T A)^-1)).

    s^2 is the residual's variance. A run's residual is correlated in time (a 500 Hz record of
    motion of a few Hz), so the variance is scaled by its correlation length in samples (the
    first lag where its autocorrelation falls below 1/e, the largest of the joints'): with white
    noise assumed the errors would be understated by about its root.
    """
    dof = max(a.shape[0] - a.shape[1], 1)
    s2 = float(residual @ residual) / dof
    length = 1
    for r in residual.reshape(-1, per_sample).T:
        r = r[:4000] - r[:4000].mean()
        power = float(r @ r)
        if power <= 0:
            continue
        rho = np.correlate(r, r, 'full')[r.size - 1:] / power
        below = np.nonzero(rho < 1.0 / np.e)[0]
        length = max(length, int(below[0]) if below.size else r.size)
    cov = np.linalg.pinv(a.T @ a) * s2 * length
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))
