"""
Computed torque (Eq. 14-20) and fuzzy torque (Eq. 23-25) control laws, and their default gains.

Sign convention. The paper defines e = q_d - q (Eq. 18-19) and the closed loop
e'' + Kd e' + Kp e = 0, which is stable iff Kp > 0 and Kd > 0; its printed gains (Eq. 21-22,
Sec. 4.2) are negative, which with that e would be unstable: they correspond to the opposite error
sign of its simulation blocks. Here e = q_d - q and the gains are positive: the paper's
diag(-3750, ...) means Kp = 3750 here (`paper_gains`). The fuzzy increments are added as in
Eq. 24, Kmp = Kp + dKp, with E = ke e and EC = kec e' of this same e (the rule tables are the
classic fuzzy-PID tables, written for e = reference - output and positive gains); the adapted
gains are kept >= 0 so that Eq. 19 stays a stable loop whatever the factors.

Default gains and lag compensation. The valves lag: a first-order 30 ms lag plus about 5 ms of
transport delay on the torque, and 1 ms more from the 500 Hz sample-and-hold. After feedback
linearization a joint is a double integrator behind that lag, but computed torque also feeds the
model's h(q, qd) back through it, and this shoulder has a light mode (the two hinges' x rotations,
inertia ~1e-4 kg m^2) with a strong gravitational anti-stiffness (eigenvalues of M^-1 dG/dq down
to about -1700 s^-2 while the arm is held out): behind a 30 ms lag its delayed compensation makes
the paper's 3750/35 (zeta = 0.29) unstable, and a damping-ratio rule on the raw lag (120/26)
too (`modal_real_part`, and test_closed_loop.py); only heavily damped, slow gains survive
(300/80: 3-4 deg errors, diverging at a 45 ms lag). So what the
actuators receive goes through `LagCompensator`, a lead (Ta s + 1)/(Tf s + 1) with Ta = 30 ms
(the valve lag) and Tf = 5 ms, which leaves an effective lag of 5 ms + 6 ms delay: the controller
filters the pressure commands (the valves lag on pressure; filtering there tracked better than
filtering the torque on the muscle-driven plant), the rigid-model test the torque.
`design_gains` then writes Kp = wn^2, Kd = 2 zeta wn with zeta = 1.2 and takes the largest wn
whose phase margin behind that residual lag stays >= 30 deg over the whole range the fuzzy tuning
moves the gains to (+-30 %): wn = 29 rad/s, rounded down to Kp = 800 s^-2, Kd = 68 s^-1 for every
joint (wn = 28.3 rad/s, zeta = 1.2); the margins come from python-control with the delay exact
(`delayed_margins`). `modal_real_part` keeps every gravity mode stable with these
gains for a true valve lag of 15 to 40 ms under the 30 ms compensation (test_laws.py), and
test_closed_loop.py shows it in simulation, rigid and muscle-driven.

Fuzzy factors (`derive_fuzzy_factors`), per joint:
- ke = 6 / e_max: E reaches the universe's end at e_max = 1 deg, about the paper's largest
  computed-torque error (0.48-1.11 deg, Sec. 3.1.2), so the rules act over the errors that occur.
- kec = ke / wn: an error of e_max in the closed loop (natural frequency wn = sqrt(Kp)) changes at
  about wn e_max, so EC spans its universe over the same motions as E.
- sp = r Kp / 3, sd = r Kd / 3: the fuzzy outputs (+-3) move the gains by at most r = 30 % of
  their base values, the range over which the phase margin above was checked.
"""

from dataclasses import dataclass
import math

import numpy as np

from .fuzzy import INPUT_RANGE, OUTPUT_RANGE, PaperFuzzySystem

#: Eq. 21-22 (scapula x y z, humerus x y z), sign mapped to e = q_d - q.
PAPER_KP = (3750.0, 3750.0, 3750.0, 3600.0, 1350.0, 1350.0)
PAPER_KD = (35.0, 35.0, 35.0, 90.0, 15.0, 15.0)


def paper_gains():
    """Return the paper's gains as positive Kp, Kd for e = q_d - q."""
    return np.array(PAPER_KP), np.array(PAPER_KD)


def _floats(x):
    return x.tolist() if isinstance(x, np.ndarray) else x


def ctc_acceleration(qdd_d, e, e_dot, kp, kd, ki=None, integral=None) -> list:
    """
    Eq. 20's acceleration u = qdd_d + Kd e' + Kp e (+ Ki int(e)): tau = M(q) u + h(q, qd).

    Lists of floats in and out (arrays are taken too). The control step gives u to Pinocchio's
    RNEA, which returns M(q) u + h(q, qd) in one call.
    """
    if ki is None:
        return [a + b * c + d * f for a, b, c, d, f in zip(*map(_floats, (qdd_d, kd, e_dot, kp,
                                                                           e)))]
    return [a + b * c + d * f + g * h for a, b, c, d, f, g, h in zip(
        *map(_floats, (qdd_d, kd, e_dot, kp, e, ki, integral)))]


def ctc_torque(mass, bias, qdd_d, e, e_dot, kp, kd, ki=None, integral=None) -> list:
    """
    Eq. 20: tau = M(q) (qdd_d + Kd e' + Kp e) + h(q, qd), e = q_d - q, gains per joint.

    With ki and integral, Ki int(e) joins the acceleration (the integral action, beyond the
    paper). Arrays or lists of floats in, a list of floats out: the control loop's form (a numpy
    call costs more than this arithmetic on six joints).
    """
    u0, u1, u2, u3, u4, u5 = ctc_acceleration(qdd_d, e, e_dot, kp, kd, ki, integral)
    return [m0 * u0 + m1 * u1 + m2 * u2 + m3 * u3 + m4 * u4 + m5 * u5 + b
            for (m0, m1, m2, m3, m4, m5), b in zip(_floats(mass), _floats(bias))]


@dataclass(frozen=True)
class FuzzyFactors:
    """Per-joint quantization (error -> E, error rate -> EC) and output scale factors."""

    ke: np.ndarray     # 1/rad
    kec: np.ndarray    # s/rad
    sp: np.ndarray     # (1/s^2) per fuzzy unit of dKp
    sd: np.ndarray     # (1/s) per fuzzy unit of dKd


def derive_fuzzy_factors(kp, kd, e_max_rad: float = math.radians(1.0),
                         gain_change: float = 0.3) -> FuzzyFactors:
    """Return the default factors (see the module docstring) for base gains kp, kd."""
    kp = np.asarray(kp, dtype=float)
    kd = np.asarray(kd, dtype=float)
    ke = np.full(kp.shape, INPUT_RANGE / e_max_rad)
    return FuzzyFactors(ke=ke, kec=ke / np.sqrt(kp),
                        sp=gain_change * kp / OUTPUT_RANGE, sd=gain_change * kd / OUTPUT_RANGE)


class FuzzyTuner:
    """
    Eq. 23-24 for all joints at once: (e, e') -> (Kmp, Kmd).

    The fuzzy outputs come from the system's table (fuzzy.FuzzyTable, the default: the
    inference in closed form per triangle of the (E, EC) plane, within TABLE_ERROR_BOUND =
    1e-12 fuzzy units of it, rounding), or with exact=True from the inference itself (numpy,
    about ten times slower on six joints). An earlier table that interpolated linearly (errors
    up to 0.025 fuzzy units) moved the calibrated benchmark plant's worst joint from 0.279 to
    0.496 deg (pma_bringup test_paper_bar.py); this one gives the same figures as the inference.
    """

    def __init__(self, factors: FuzzyFactors, system: PaperFuzzySystem = None,
                 exact: bool = False):
        self.factors = factors
        self.system = system or PaperFuzzySystem()
        self.table = None if exact else self.system.table()
        self._ke, self._kec, self._sp, self._sd = (
            np.asarray(v, dtype=float).tolist()
            for v in (factors.ke, factors.kec, factors.sp, factors.sd))

    def outputs(self, e, e_dot):
        """(dKp, dKd) in fuzzy units, lists, for the errors e and rates e' (lists of floats)."""
        if self.table is not None:
            return self.table.lookup(e, e_dot, self._ke, self._kec)
        u = self.system.infer_flat(np.multiply(e, self._ke), np.multiply(e_dot, self._kec))
        return u[0::2].tolist(), u[1::2].tolist()

    def gain_lists(self, e, e_dot, kp, kd):
        """Gains on lists of floats, the control loop's form: lists Kmp, Kmd, dKp, dKd."""
        up, ud = self.outputs(e, e_dot)
        # kept >= 0: Eq. 19 stays a stable loop whatever the factors
        kmp = [g if (g := k + s * u) > 0.0 else 0.0 for k, s, u in zip(kp, self._sp, up)]
        kmd = [g if (g := k + s * u) > 0.0 else 0.0 for k, s, u in zip(kd, self._sd, ud)]
        return kmp, kmd, up, ud

    def gain_pair(self, e, e_dot, kp, kd):
        """Return gain_lists' Kmp, Kmd (the same values): in one pass with the table."""
        if self.table is not None:
            return self.table.gains(e, e_dot, self._ke, self._kec, kp, self._sp, kd, self._sd)
        return self.gain_lists(e, e_dot, kp, kd)[:2]

    def gains(self, e, e_dot, kp, kd):
        """
        Adapted gains and the fuzzy outputs that gave them, as arrays.

        The fuzzy outputs: dKp, dKd in fuzzy units.
        """
        lists = self.gain_lists(*(np.asarray(v, dtype=float).tolist()
                                  for v in (e, e_dot, kp, kd)))
        return tuple(np.array(v) for v in lists)


def fuzzy_torque(mass, bias, qdd_d, e, e_dot, kp, kd, tuner: FuzzyTuner, ki=None,
                 integral=None):
    """Eq. 25 with Eq. 23-24: returns (tau, Kmp, Kmd), lists of floats."""
    e, e_dot, kp, kd = map(_floats, (e, e_dot, kp, kd))
    kmp, kmd = tuner.gain_pair(e, e_dot, kp, kd)
    return ctc_torque(mass, bias, qdd_d, e, e_dot, kmp, kmd, ki, integral), kmp, kmd


# ------------------------------------------------------------------------ gain design (lag)
@dataclass(frozen=True)
class Margins:
    """Stability margins of a loop L(s) = G(s) e^(-s T), G rational (`delayed_margins`)."""

    phase_margin_deg: float       # < 0: unstable
    gain_margin_db: float         # inf: the phase never crosses -180 deg from above
    crossover_rad_s: float        # gain crossover |L| = 1 (of the worst phase margin)
    phase_crossover_rad_s: float  # where the gain margin is read (nan: none)
    delay_margin_s: float         # the further delay that brings the phase margin to 0


def _phase_deg(zeros, poles, gain_deg: float, w):
    """
    Continuous phase (deg) of a rational G at s = jw: the sum of its factors' angles.

    Each factor's angle is continuous over w > 0 (no pole or zero on the imaginary axis but at
    the origin, whose angle is 90 deg), so the sum needs no unwrapping: 1/s^2 is -180 deg
    exactly, not +180, as np.angle of the response would say.
    """
    s = 1j * np.asarray(w, dtype=float)[..., None]
    return (gain_deg + np.degrees(np.angle(s - zeros)).sum(axis=-1)
            - np.degrees(np.angle(s - poles)).sum(axis=-1))


def delayed_margins(rational, delay_s: float) -> Margins:
    """
    Margins of L(s) = rational(s) e^(-s delay_s); `rational` a SISO control.TransferFunction.

    python-control's stability_margins finds the margins of a rational loop exactly (roots of
    polynomials in w), but no delay: a Pade approximant would add poles and zeros and be
    exact only below about 1/T. The delay changes no magnitude, so the gain crossovers are
    the rational part's, exactly as stability_margins finds them; at any w the delay adds the
    phase -w T exactly. The phase margin is the rational part's phase (its poles and zeros
    from python-control, `_phase_deg`) minus wc T, plus 180 deg (the worst over the
    crossovers if there are several); the phase crossover, where 180 + phase - w T first falls
    through 0 from above, is bracketed on a coarse grid and solved to machine precision
    (brentq); the gain margin is |L| there (python-control's response of the rational part).
    """
    import control
    from scipy.optimize import brentq
    num, den = (np.trim_zeros(np.atleast_1d(np.squeeze(c)).astype(float), 'f')
                for c in (rational.num[0][0], rational.den[0][0]))
    zeros, poles = rational.zeros(), rational.poles()
    gain_deg = 0.0 if num[0] / den[0] > 0 else 180.0

    def lead(w):                                  # 180 deg + the phase of L (deg)
        return 180.0 + _phase_deg(zeros, poles, gain_deg, w) - np.degrees(delay_s * w)

    _, _, _, _, wcs, _ = control.stability_margins(rational, returnall=True)
    wcs = np.asarray(wcs, dtype=float)
    if wcs.size == 0:                             # |L| never 1: no phase margin to have
        pm, wc = math.inf, math.nan
    else:
        pms = lead(wcs)
        i = int(np.argmin(pms))
        pm, wc = float(pms[i]), float(wcs[i])
    # the phase crossover: bracket where the lead first falls through 0, then solve for it
    w_hi = max(1e4, 20.0 * math.pi / delay_s) if delay_s > 0 else 1e4
    w = np.logspace(-2, math.log10(w_hi), 2000)
    ld = lead(w)
    down = np.flatnonzero((ld[:-1] >= 0.0) & (ld[1:] < 0.0))
    if down.size:
        k = down[0]
        w180 = brentq(lead, w[k], w[k + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps)
        gm = -20.0 * math.log10(abs(complex(rational(1j * w180))))
    else:
        w180, gm = math.nan, math.inf
    dm = math.radians(pm) / wc if math.isfinite(pm) else math.inf
    return Margins(pm, gm, wc, float(w180), dm)


def loop_margins(kp: float, kd: float, lag_s: float, delay_s: float):
    """
    Return (phase margin deg, gain margin dB, crossover rad/s) of one feedback-linearized joint.

    L(s) = (kp + kd s) e^(-s T) / (s^2 (lag s + 1)), computed with python-control and the
    delay exactly (`delayed_margins`). A negative phase margin: unstable.
    """
    import control
    m = delayed_margins(control.tf([kd, kp], [lag_s, 1.0, 0.0, 0.0]), delay_s)
    return m.phase_margin_deg, m.gain_margin_db, m.crossover_rad_s


def worst_phase_margin(kp, kd, lag_s, delay_s, gain_change: float) -> float:
    """Smallest phase margin over the corners of the fuzzy gain range."""
    return min(loop_margins(kp * a, kd * b, lag_s, delay_s)[0]
               for a in (1 - gain_change, 1 + gain_change)
               for b in (1 - gain_change, 1 + gain_change))


def design_gains(lag_s: float = 0.005, delay_s: float = 0.006, zeta: float = 1.2,
                 min_phase_margin_deg: float = 30.0, gain_change: float = 0.3):
    """
    Find the largest natural frequency wn (and Kp = wn^2, Kd = 2 zeta wn) with enough margin.

    Its worst-case phase margin over the fuzzy gain range is at least min_phase_margin_deg,
    behind a first-order lag lag_s (by default the 5 ms the lag compensation leaves) and
    delay_s. Returns (wn, kp, kd).
    """
    lo, hi = 0.1, 1000.0
    for _ in range(60):
        wn = math.sqrt(lo * hi)
        ok = worst_phase_margin(wn * wn, 2 * zeta * wn, lag_s, delay_s,
                                gain_change) >= min_phase_margin_deg
        lo, hi = (wn, hi) if ok else (lo, wn)
    return lo, lo * lo, 2 * zeta * lo


def modal_real_part(kp: float, kd: float, k: float, lag_s: float, delay_s: float,
                    compensation=(0.0, 0.0), pade_order: int = 3) -> float:
    """
    Largest real part of the closed-loop poles of one gravity mode.

    With equal gains on all joints, computed torque behind an actuator L(s) decouples along the
    eigenvectors of M^-1 dG/dq (eigenvalue k): s^2 + L(s)(Kd s + Kp) + (1 - L(s)) k = 0, where
    L = e^(-sT) / (lag s + 1), times the lead (Ta s + 1) / (Tf s + 1) of `compensation` = (Ta, Tf)
    if any; the delay as a Pade approximant. > 0: that mode is unstable.
    """
    from numpy.polynomial import polynomial as P
    n = pade_order
    c = [math.factorial(2 * n - j) * math.factorial(n)
         / (math.factorial(2 * n) * math.factorial(j) * math.factorial(n - j))
         for j in range(n + 1)]
    num = np.array([c[j] * (-delay_s) ** j for j in range(n + 1)])       # ascending powers
    den = P.polymul(np.array([c[j] * delay_s ** j for j in range(n + 1)]), [1.0, lag_s])
    ta, tf = compensation
    if ta > 0:
        num, den = P.polymul(num, [1.0, ta]), P.polymul(den, [1.0, tf])
    char = P.polyadd(P.polyadd(P.polymul([0.0, 0.0, 1.0], den), P.polymul(num, [kp, kd])),
                     P.polymul(P.polysub(den, num), [k]))
    return float(np.max(P.polyroots(char).real))


# ------------------------------------------------------------------------ lag compensation
class LagCompensator:
    """
    Lead filter C(s) = (Ta s + 1) / (Tf s + 1) on an actuator command, element-wise.

    Ta is the actuators' first-order lag (the valves): C cancels it, leaving a lag of Tf. With
    Ta = 0 it passes the command through. Discretized so that it cancels the lag exactly for a
    command held over each step (zero-order hold): with z the target filtered by Tf, the output
    is z + (a_f / a_l)(x - z), a = 1 - exp(-dt / T), which drives the lagged actuator along z.
    dt is the time since the previous step, so jittery or lockstep periods are handled; dt == 0
    (a repeated stamp) repeats the last output, and a gap longer than `reset_after_s` (a hold, a
    new start) or a time before the last step's (a clock that started again: a restarted
    simulator under use_sim_time, a stepped clock) restarts the filter at the current command.
    Commands and outputs are lists of floats (ten valves: cheaper than numpy's calls); without
    a lag the command passes through as it is.
    """

    def __init__(self, lag_s: float, filter_s: float, reset_after_s: float = 0.2):
        if lag_s < 0 or filter_s < 0 or (lag_s > 0 and filter_s <= 0):
            raise ValueError(f'lag compensation: lag {lag_s} s and filter {filter_s} s must be '
                             '>= 0, the filter > 0 when the lag is')
        self.lag_s = float(lag_s)
        self.filter_s = float(filter_s)
        self.reset_after_s = reset_after_s
        self._z = None
        self._t = None
        self._y = None
        self._dt = None

    def reset(self) -> None:
        self._z = self._t = self._y = None

    def apply(self, t: float, x):
        if self.lag_s == 0.0:
            return x
        if t == self._t:                            # a repeated stamp
            return self._y
        x = x.tolist() if isinstance(x, np.ndarray) else list(x)     # (a copy: held below)
        if self._t is None or t < self._t or t - self._t > self.reset_after_s:
            self._z = x
            self._y = x
        else:
            dt = t - self._t
            if dt != self._dt:                      # the period is usually constant
                self._dt = dt
                self._a_f = -math.expm1(-dt / self.filter_s)
                self._gain = self._a_f / -math.expm1(-dt / self.lag_s)
            gain, a_f = self._gain, self._a_f
            steps = [xi - zi for xi, zi in zip(x, self._z)]
            self._y = [zi + gain * d for zi, d in zip(self._z, steps)]
            self._z = [zi + a_f * d for zi, d in zip(self._z, steps)]
        self._t = t
        return self._y

    def apply_clamped(self, t: float, x, top) -> list:
        """
        Return apply(t, x) clamped to [0, top] per element (NaN stays NaN), as a new list.

        The filter's state is apply's. One pass over the elements on a step of the usual
        kind (the same operations as apply's, then the clamp's).
        """
        if self.lag_s == 0.0 or t == self._t or self._t is None or t < self._t \
                or t - self._t > self.reset_after_s:
            return [0.0 if v < 0.0 else hi if v > hi else v
                    for v, hi in zip(self.apply(t, x), top)]
        dt = t - self._t
        if dt != self._dt:
            self._dt = dt
            self._a_f = -math.expm1(-dt / self.filter_s)
            self._gain = self._a_f / -math.expm1(-dt / self.lag_s)
        gain, a_f = self._gain, self._a_f
        if isinstance(x, np.ndarray):
            x = x.tolist()
        y, z, out = [], [], []
        for xi, zi, hi in zip(x, self._z, top):
            d = xi - zi
            v = zi + gain * d
            y.append(v)
            z.append(zi + a_f * d)
            out.append(0.0 if v < 0.0 else hi if v > hi else v)
        self._y, self._z, self._t = y, z, t
        return out
