"""
One controller step: reference sample, control law, muscle force allocation, pressures.

    core = ControllerCore(ShoulderModel.load(), config)
    core.set_reference(trajectory, start_time=None)     # None: starts at the next step
    command = core.step(t, q, qd)

`step` never raises on bad input: a state that cannot be used (wrong size, NaN/inf, beyond
physical bounds) gives back the last safe command or, before any, the pretension. Rejected inputs
are counted in `rejections`, held steps in `holds` (both by reason). The pressures of every
command lie in [0, p_max] per muscle. A step at a time before the last tracking step's (the clock
started again: a restarted simulator under use_sim_time) restarts the pressures' lead filter at
the current command and the integral, counted in `stats["clock_jumps_back"]`; a repeated time
repeats the filter's last output.

The step computes on Python floats (lists) between Pinocchio's calls and the Command's arrays:
with six joints and ten muscles a numpy call (about 2 us on the project's machine) costs more
than the arithmetic it would vectorize. Its forms (bench.py times them): the fuzzy gains from
the fuzzy system's table (FuzzyTable: the inference's closed form, to rounding), the torque
M(q) u + h(q, qd) from one call of Pinocchio's RNEA, the muscles and the allocation's sums in
one pass (MuscleEvaluator.evaluate_step), the allocation's all-free solve first
(ActiveSetQP), the lead filter and the clamp in one pass (LagCompensator.apply_clamped), loops
rather than comprehensions, and the command's arrays in few numpy calls. test_fast_step.py
keeps them equal to the plain forms (the exact inference, crba + nonLinearEffects, ...).
"""

from collections import Counter
from dataclasses import dataclass, field, replace
import math
from operator import sub
from typing import Optional

import numpy as np

from .allocation import MuscleAllocator
from .approach import Approach
from .config_file import ControllerConfig
from .disturbance import DisturbanceObserver
from .excitation import angular_frequencies, co_contraction_target
from .fuzzy import PaperFuzzySystem
from .laws import ctc_acceleration, FuzzyTuner, LagCompensator
from .muscles import MuscleEvaluator
from .prediction import predict
from .reference import Trajectory
from .scheduler import ReferenceScheduler

#: Joint states beyond these are rejected as physically impossible (the shoulder's box is ~12 deg).
MAX_ABS_ANGLE_RAD = math.pi
MAX_ABS_RATE_RAD_S = 50.0
_ANGLE_OK = MAX_ABS_ANGLE_RAD.__ge__        # False for NaN, inf and out-of-range values
_RATE_OK = MAX_ABS_RATE_RAD_S.__ge__
LAWS = ('ctc', 'fuzzy')


@dataclass
class Command:
    t: float                   # the step's time (s)
    status: str                # "track", "pretension" or "hold"
    torque: np.ndarray         # (6,) demanded joint torque (N m); for pretension: produced
    tensions: np.ndarray       # (10,) N
    pressures: np.ndarray      # (10,) Pa, in [0, p_max], lead-filtered against the valve lag
    kp: np.ndarray             # (6,) gains in use
    kd: np.ndarray
    residual: np.ndarray = field(default_factory=lambda: np.zeros(6))   # unreached torque, N m
    saturated: tuple = (False, False)    # per hinge: the torque was beyond the muscles' reach
    allocation: Optional[object] = None    # the Allocation (bound flags on demand)
    reason: str = ''           # why a hold happened

    @property
    def at_max(self) -> np.ndarray:
        """(10,) bool: tensions at F_max(L)."""
        if self.allocation is None:
            return np.zeros(len(self.tensions), dtype=bool)
        return self.allocation.at_max


class ControllerCore:
    def __init__(self, model, config: ControllerConfig):
        self.model = model
        self.muscles = MuscleEvaluator(model)
        self.p_max = self.muscles.p_max
        self._p_max = self.p_max.tolist()
        self.fuzzy = PaperFuzzySystem()
        self._pin_model, self._pin_data = model.pinocchio
        import pinocchio
        # tau = M(q) u + h(q, qd) (Eq. 20 / 25) in one call: the recursive Newton-Euler
        # algorithm gives it without forming M (crba + nonLinearEffects' torque, to rounding)
        self._rnea = pinocchio.rnea
        self._nle = pinocchio.nonLinearEffects
        self.stats = Counter()                  # steps, saturated steps per hinge, holds
        self.scheduler = ReferenceScheduler(self.stats)
        self._t_last: Optional[float] = None   # time of the last tracking step (any reference)
        self.rejections = Counter()             # inputs refused, by reason
        self.holds = Counter()                  # steps that held the last safe command
        self.last_safe: Optional[Command] = None
        self.reset_integral()
        self.configure(config)

    # --------------------------------------------------------------------------- configuration
    def configure(self, config: ControllerConfig) -> None:
        """Apply a (new) configuration; raises ValueError, leaving the old one, if invalid."""
        config = config.validated()
        pre = config.pretension_n if config.pretension_n > 0 else self.model.params.pretension_n
        old_scale, old_threshold = self.muscles.force_scale, self.muscles.threshold
        self.muscles.set_force_scale(config.muscle_force_scale)   # raises before changing anything
        try:
            self.muscles.set_threshold(config.muscle_threshold_rest_pa,
                                       config.muscle_threshold_per_contraction_pa)
            allocator = MuscleAllocator(self.muscles.hinge_slices,
                                        self.model.params.min_tension_n,
                                        np.full(self.model.n_muscles, float(pre)),
                                        self.muscles.evaluate(np.zeros(6)),
                                        config.allocation_solver)
            compensator = LagCompensator(config.lag_compensation_valve_lag_s,
                                         config.lag_compensation_filter_s)
            observer = DisturbanceObserver(config.disturbance_observer_bandwidth_hz,
                                           config.disturbance_observer_delay_s,
                                           config.disturbance_observer_limit_nm.tolist())
        except ValueError:
            self.muscles.set_threshold(*old_threshold)
            self.muscles.force_scale = old_scale
            raise
        self._friction = config.friction if config.friction.active else None
        self.config = config
        self.scheduler.config = config
        self._kp, self._kd, self._ki = config.kp.tolist(), config.kd.tolist(), config.ki.tolist()
        self.compensator = compensator
        self.observer = observer
        self._observing = observer.active
        self.pretension = float(pre)
        self.tuner = FuzzyTuner(config.factors, self.fuzzy)
        self.allocator = allocator
        self._swing = angular_frequencies([s.stop - s.start for s in self.muscles.hinge_slices],
                                          config.excitation_period_s)

    def set_reference(self, trajectory: Trajectory, start_time: Optional[float] = None) -> None:
        """Take a new reference; start_time None: it starts at the next step's time."""
        if trajectory.positions.shape[1] != 6:
            raise ValueError('the reference must have 6 joints')
        self.scheduler.set(trajectory, start_time)
        self.compensator.reset()
        self.reset_integral()

    @property
    def reference(self) -> Optional[Trajectory]:
        return self.scheduler.reference

    @property
    def approach(self) -> Optional[Approach]:
        """The approach in progress or last made for this reference (None: none)."""
        return self.scheduler.approach

    def reset_integral(self) -> None:
        self._integral = [0.0] * 6
        self._t_prev: Optional[float] = None
        self._saturated_last = False

    @property
    def integral(self) -> np.ndarray:
        """The integral of e per joint (rad s)."""
        return np.array(self._integral)

    def approach_time_left(self, t: float) -> float:
        """Seconds until the approach in progress ends (0: none)."""
        return self.scheduler.approach_time_left(t)

    @property
    def has_reference(self) -> bool:
        return self.reference is not None

    def reference_time(self, t: float) -> Optional[float]:
        return self.scheduler.reference_time(t)

    # ---------------------------------------------------------------------------------- steps
    def check_state(self, q, qd) -> Optional[str]:
        """None if (q, qd) can be used, else the rejection reason."""
        if q.shape != (6,) or qd.shape != (6,):
            return 'wrong_size'
        # one comparison each catches NaN (compares False), inf and out-of-range values
        if all(map(_ANGLE_OK, map(abs, q.tolist()))) and all(map(_RATE_OK, map(abs, qd.tolist()))):
            return None
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            return 'non_finite'
        return 'out_of_range'

    def step(self, t: float, q, qd, pressure=None, stamp=None) -> Command:
        """
        Compute the command for state (q, qd) at time t (s): tracking, pretension or hold.

        stamp: when (q, qd) was measured (s, t's clock), or None (at t). An older state is
        carried forward to t (state_prediction_max_age_s).

        pressure: the measured pressures (Pa, the muscles' order) for the pressure feedback,
        or None (none fresh: no feedback this step); NaN for a muscle without a reading; one
        that cannot be used is counted in `rejections` (pressure_wrong_size,
        pressure_non_finite) and left out.
        """
        try:
            q = np.asarray(q, dtype=float)
            qd = np.asarray(qd, dtype=float)
            reason = None if math.isfinite(t) else 'non_finite_time'
        except (TypeError, ValueError):
            reason = 'wrong_type'
        if reason is None:
            if q.shape != (6,) or qd.shape != (6,):
                reason = 'wrong_size'
            else:
                ql, qdl = q.tolist(), qd.tolist()
                # check_state's test, on the lists the step goes on with
                if not (all(map(_ANGLE_OK, map(abs, ql))) and all(map(_RATE_OK, map(abs, qdl)))):
                    reason = self.check_state(q, qd)
        if reason is not None:
            self.rejections[reason] += 1
            return self.hold(t, reason)
        sched = self.scheduler
        if sched.reference is None:
            return self.pretension_command(t, q)
        if self._t_last is not None and t < self._t_last:
            # The clock started again (a restarted simulator under use_sim_time, a stepped
            # clock): the integral starts afresh, as the lead filter does at the current command.
            self.stats['clock_jumps_back'] += 1
            self.reset_integral()
        self._t_last = t
        if not sched.begun:
            if sched.waits(t, qdl):                     # the arm still moves: hold on
                return self.pretension_command(t, q)
            sched.begin(t, q, qd)
        q_d, qd_d, qdd_d = sched.desired(t)
        cfg = self.config
        if stamp is not None and cfg.state_prediction_max_age_s > 0.0 and stamp < t:
            ql, qdl = predict(ql, qdl, qdd_d, t - stamp, cfg.state_prediction_max_age_s)
            q, qd = np.array(ql), np.array(qdl)
        e = list(map(sub, q_d, ql))
        if max(map(abs, e)) > cfg.approach_recover_error_rad:
            sched.recover(t, q, qd)
            self.reset_integral()
            q_d, qd_d, qdd_d = sched.desired(t)
            e = list(map(sub, q_d, ql))
        e_dot = list(map(sub, qd_d, qdl))
        kp, kd = self._kp, self._kd
        approaching = sched.approaching(t)
        if approaching:
            # softer during an approach: it is slow, and its error is large (valves saturate)
            g = cfg.approach_gain_scale
            kp, kd = [k * (g * g) for k in kp], [k * g for k in kd]
        fuzzy = cfg.law == 'fuzzy'
        if fuzzy:                                   # Eq. 23-24: the tuned gains
            kp, kd = self.tuner.gain_pair(e, e_dot, kp, kd)
        # Eq. 20 / Eq. 25, plus the integral term (zero with ki = 0: the paper's laws): the
        # acceleration u (laws.ctc_acceleration), then M(q) u + h(q, qd) by Pinocchio's RNEA.
        # The integral of e over the step just ended comes first (held at its bound, frozen
        # while saturated and during an approach: a transition, whose gains are not the ones
        # the integral suits). Loops, not comprehensions: cheaper on six joints.
        dt = 0.0 if self._t_prev is None else min(t - self._t_prev, 0.05)
        self._t_prev = t
        if dt > 0.0 and not self._saturated_last and not approaching:
            lim = cfg.integral_limit
            integral = []
            for i, x in zip(self._integral, e):
                i += x * dt
                integral.append(-lim if i < -lim else lim if i > lim else i)
            self._integral = integral
        u = ctc_acceleration(qdd_d, e, e_dot, kp, kd, self._ki, self._integral)
        torque = self._rnea(self._pin_model, self._pin_data, q, qd, np.array(u)).tolist()
        if self._friction is not None:
            gain = cfg.friction_reference_gain
            torque = [a + b for a, b in zip(torque, self._friction.torque_list(
                ql, [v + gain * x for v, x in zip(qd_d, e)]))]
        observer = self.observer
        if self._observing:                         # less what the rig adds, estimated
            pm, pd = self._pin_model, self._pin_data
            accel = np.array(observer.acceleration(t, qdl))
            bias = self._nle(pm, pd, q, qd).tolist()
            w = observer.estimate(t, list(map(sub, self._rnea(pm, pd, q, qd, accel).tolist(),
                                              bias)), bias)
            torque = list(map(sub, torque, w))
        if not math.isfinite(sum(torque)):          # NaN or inf (or a sum beyond 1e308)
            return self.hold(t, 'non_finite_torque')
        allocator = self.allocator
        target = allocator._f_pre if cfg.excitation_co_contraction == 0.0 else \
            co_contraction_target(allocator._f_pre, t, cfg.excitation_co_contraction,
                                  self._swing)
        blocks, eps, f_max, shape, grams = self.muscles.evaluate_step(ql, target)
        alloc = allocator.allocate_lists(torque, blocks, f_max, grams, target)
        if self._observing:
            observer.record(t, list(map(sub, torque, alloc.residual.tolist())))
        # the valves' lag is cancelled on what they receive: the pressures
        pressures = self.compensator.apply_clamped(
            t, self.muscles.pressure_list(alloc.tensions.tolist(), eps, shape), self._p_max)
        pressures = self._clamp(pressures) if not math.isfinite(sum(pressures)) else \
            np.array(pressures)
        if cfg.pressure_feedback_gain > 0.0 and pressure is not None:
            pressures = self._pressure_feedback(pressures, pressure)
        if fuzzy or approaching:          # the gains in use, for the command: one numpy call
            arrays = np.array(torque + kp + kd)
            torque, kp, kd = arrays[:6], arrays[6:12], arrays[12:]
        else:
            torque, kp, kd = np.array(torque), cfg.kp, cfg.kd
        stats = self.stats
        stats['steps'] += 1
        sat1, sat2 = saturated = alloc.saturated
        self._saturated_last = sat1 or sat2
        if sat1:
            stats['saturated_hinge1'] += 1
        if sat2:
            stats['saturated_hinge2'] += 1
        if not alloc.converged:
            stats['allocation_not_converged'] += 1
        cmd = Command(t, 'track', torque, alloc.tensions, pressures, kp, kd, alloc.residual,
                      saturated, alloc)
        self.last_safe = cmd
        return cmd

    def pretension_command(self, t: float, q=None) -> Command:
        """Every muscle at the pretension (within its reach) at configuration q (home if None)."""
        q = np.zeros(6) if q is None else np.asarray(q, dtype=float)
        state = self.muscles.evaluate(q)
        lower, upper = self.allocator.bounds(state.f_max)
        tensions = np.minimum(np.maximum(self.allocator.f_pre, lower), upper)
        torque = state.torque_map @ tensions
        pressures = self._clamp(self.muscles.pressures(tensions, state.contractions,
                                                       state.shape))
        cmd = Command(t, 'pretension', torque, tensions, pressures, self.config.kp,
                      self.config.kd)
        self.last_safe = cmd
        return cmd

    def hold(self, t: float, reason: str) -> Command:
        """Repeat the last safe command (or the pretension at home), re-stamped; counted."""
        self.holds[reason] += 1
        self.stats['holds'] += 1
        if self.last_safe is None:
            self.pretension_command(t)
        return replace(self.last_safe, t=t, status='hold', reason=reason)

    def count_rejection(self, reason: str) -> None:
        """Count a rejection found outside the core (names, stale stamps, bad references)."""
        self.rejections[reason] += 1

    def _pressure_feedback(self, pressures: np.ndarray, measured) -> np.ndarray:
        """
        Return p + g (p - measured), clamped.

        A muscle without a reading (NaN: a valve without feedback) keeps p; a wrong size, or an
        infinite reading, leaves every p as it is (counted in `rejections`).
        """
        measured = np.asarray(measured, dtype=float)
        if measured.shape != pressures.shape:
            self.rejections['pressure_wrong_size'] += 1
            return pressures
        if np.isinf(measured).any():
            self.rejections['pressure_non_finite'] += 1
            return pressures
        g = self.config.pressure_feedback_gain
        return self._clamp(np.where(np.isnan(measured), pressures,
                                    pressures + g * (pressures - measured)))

    def _clamp(self, pressures) -> np.ndarray:
        """
        Clamp to [0, p_max] per muscle (pressures: a sequence of floats).

        NaN (which cannot happen on validated input) becomes 0: never send it.
        """
        # conditionals, not min/max: a builtin call costs ~0.2 us here, per element
        p = [0.0 if x < 0.0 else top if x > top else x for x, top in zip(pressures, self._p_max)]
        if not math.isfinite(sum(p)):
            p = [x if math.isfinite(x) else 0.0 for x in p]
        return np.array(p)
