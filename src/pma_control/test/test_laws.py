"""Control laws against hand computations, and the documented derivation of the defaults."""

import math

import numpy as np
from pma_control.laws import (
    ctc_acceleration,
    ctc_torque,
    delayed_margins,
    derive_fuzzy_factors,
    design_gains,
    fuzzy_torque,
    FuzzyFactors,
    FuzzyTuner,
    LagCompensator,
    loop_margins,
    modal_real_part,
    paper_gains,
    worst_phase_margin,
)
import pytest
import yaml

CONFIG = __file__.rsplit('/test/', 1)[0] + '/config/controller.yaml'


@pytest.fixture(scope='module')
def defaults():
    with open(CONFIG, encoding='utf-8') as f:
        return yaml.safe_load(f)['controller']['ros__parameters']


def test_ctc_matches_a_hand_computation():
    mass = np.array([[2.0, 0.5, 0, 0, 0, 0], [0.5, 1.0, 0, 0, 0, 0], [0, 0, 3.0, 0, 0, 0],
                     [0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 1.0, 0.2], [0, 0, 0, 0, 0.2, 1.0]])
    bias = np.array([0.1, -0.2, 0.3, 0.0, 0.5, -0.5])
    qdd_d = np.array([1.0, 0, 0, 0, 0, 2.0])
    e = np.array([0.01, -0.02, 0, 0, 0.03, 0])
    e_dot = np.array([0.0, 0.1, 0, -0.1, 0, 0])
    kp = np.full(6, 100.0)
    kd = np.full(6, 20.0)
    # u = qdd_d + kd e' + kp e, by hand: [2, 0, 0, -2, 3, 2]
    u = [1 + 0 + 1, 0 + 2 - 2, 0, -2, 3, 2]
    expected = [2 * u[0] + 0.5 * u[1] + 0.1, 0.5 * u[0] + u[1] - 0.2, 3 * u[2] + 0.3,
                u[3] + 0.0, u[4] + 0.2 * u[5] + 0.5, 0.2 * u[4] + u[5] - 0.5]
    np.testing.assert_allclose(ctc_torque(mass, bias, qdd_d, e, e_dot, kp, kd), expected,
                               atol=1e-12)


def test_ctc_integral_term_joins_the_acceleration(rng):
    mass = rng.normal(size=(6, 6))
    bias, qdd_d, e, e_dot = (rng.normal(size=6) for _ in range(4))
    kp, kd, ki, integral = np.full(6, 800.0), np.full(6, 68.0), np.full(6, 1e4), rng.normal(
        size=6) * 1e-3
    tau = ctc_torque(mass, bias, qdd_d, e, e_dot, kp, kd, ki, integral)
    np.testing.assert_allclose(tau, mass @ (qdd_d + kd * e_dot + kp * e + ki * integral) + bias,
                               rtol=1e-12, atol=1e-12)
    assert ctc_torque(mass.tolist(), bias.tolist(), qdd_d.tolist(), e.tolist(), e_dot.tolist(),
                      kp.tolist(), kd.tolist()) == ctc_torque(mass, bias, qdd_d, e, e_dot, kp, kd)


def test_ctc_linearizes_the_pinocchio_model(model, rng):
    """With Eq. 20 the model's acceleration is exactly qdd_d + Kd e' + Kp e (Eq. 17-19)."""
    import pinocchio as pin
    pm, pd = model.pinocchio
    kp, kd = paper_gains()
    for _ in range(5):
        q, qd = rng.uniform(-0.2, 0.2, 6), rng.uniform(-1, 1, 6)
        qdd_d, e, e_dot = rng.normal(size=6), rng.normal(size=6) * 0.01, rng.normal(size=6) * 0.1
        tau = ctc_torque(model.mass_matrix(q), model.nonlinear_effects(q, qd), qdd_d, e, e_dot,
                         kp, kd)
        qdd = pin.aba(pm, pd, q, qd, np.array(tau))
        np.testing.assert_allclose(qdd, qdd_d + kd * e_dot + kp * e, rtol=1e-9, atol=1e-9)


def test_paper_gains_are_mapped_to_a_stable_sign():
    kp, kd = paper_gains()
    assert np.all(kp > 0) and np.all(kd > 0)
    np.testing.assert_array_equal(kp, [3750, 3750, 3750, 3600, 1350, 1350])
    np.testing.assert_array_equal(kd, [35, 35, 35, 90, 15, 15])
    # e'' + Kd e' + Kp e = 0 is stable: both roots in the left half plane
    for p, d in zip(kp, kd):
        assert np.all(np.roots([1.0, d, p]).real < 0)


def test_fuzzy_tuner_adds_scaled_fuzzy_outputs():
    f = FuzzyFactors(ke=np.full(6, 600.0), kec=np.full(6, 60.0), sp=np.full(6, 10.0),
                     sd=np.full(6, 2.0))
    tuner = FuzzyTuner(f)
    # E = 600 * -0.01 = -6 (NB), EC = 60 * -0.1 = -6 (NB): dKp = PB, dKd = PS (Tables 2-3)
    e = np.full(6, -0.01)
    kmp, kmd, u_p, u_d = tuner.gains(e, np.full(6, -0.1), np.full(6, 100.0), np.full(6, 20.0))
    np.testing.assert_allclose(u_p, 3 - 1 / 3)
    np.testing.assert_allclose(u_d, 1.0)
    np.testing.assert_allclose(kmp, 100 + 10 * (3 - 1 / 3))
    np.testing.assert_allclose(kmd, 20 + 2.0)


def test_fuzzy_gains_never_go_negative():
    f = FuzzyFactors(ke=np.ones(6), kec=np.ones(6), sp=np.full(6, 1000.0), sd=np.full(6, 1000.0))
    kmp, kmd, _, _ = FuzzyTuner(f).gains(np.full(6, 6.0), np.full(6, 6.0), np.ones(6),
                                         np.ones(6))
    assert np.all(kmp >= 0) and np.all(kmd >= 0) and np.any(kmp == 0)


def test_fuzzy_tuner_reads_the_table_within_its_bound_of_the_exact_inference(rng):
    """
    By default the tuner reads the table; exact=True infers exactly.

    Their fuzzy outputs differ by at most TABLE_ERROR_BOUND (1e-12) fuzzy units, their gains by
    that times the output scale: rounding. gain_pair (the control step's) gives gain_lists'
    gains in either mode, to the last bit.
    """
    from pma_control.fuzzy import TABLE_ERROR_BOUND
    kp, kd = np.full(6, 800.0), np.full(6, 68.0)
    f = derive_fuzzy_factors(kp, kd)
    table, exact = FuzzyTuner(f), FuzzyTuner(f, exact=True)
    assert table.table is not None and exact.table is None
    for _ in range(300):
        e, e_dot = rng.normal(scale=0.01, size=6), rng.normal(scale=0.3, size=6)
        a, b = table.gains(e, e_dot, kp, kd), exact.gains(e, e_dot, kp, kd)
        np.testing.assert_allclose(a[2:], b[2:], rtol=0, atol=TABLE_ERROR_BOUND)
        assert np.all(np.abs(a[0] - b[0]) <= TABLE_ERROR_BOUND * f.sp * (1 + 1e-9))
        assert np.all(np.abs(a[1] - b[1]) <= TABLE_ERROR_BOUND * f.sd * (1 + 1e-9))
        args = (e.tolist(), e_dot.tolist(), kp.tolist(), kd.tolist())
        for tuner in (table, exact):
            assert tuner.gain_pair(*args) == tuple(tuner.gain_lists(*args)[:2])


def test_ctc_acceleration_is_the_laws_acceleration(model, rng):
    """M(q) ctc_acceleration + h(q, qd) (Pinocchio's RNEA, the control step's) is ctc_torque."""
    import pinocchio as pin
    pm, pd = model.pinocchio
    for _ in range(50):
        q, qd = rng.uniform(-0.2, 0.2, 6), rng.normal(scale=0.3, size=6)
        qdd_d, e, e_dot = rng.normal(size=6), rng.normal(scale=0.01, size=6), rng.normal(size=6)
        kp, kd, ki, integral = (rng.uniform(0, 1000, 6), rng.uniform(0, 100, 6),
                                rng.uniform(0, 1e4, 6), rng.normal(scale=0.01, size=6))
        u = ctc_acceleration(qdd_d, e, e_dot, kp, kd, ki, integral)
        tau = ctc_torque(pin.crba(pm, pd, q).copy(), pin.nonLinearEffects(pm, pd, q, qd).copy(),
                         qdd_d, e, e_dot, kp, kd, ki, integral)
        np.testing.assert_allclose(pin.rnea(pm, pd, q, qd, np.array(u)), tau, rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(tau)))
        assert ctc_acceleration(qdd_d, e, e_dot, kp, kd) == ctc_acceleration(
            qdd_d, e, e_dot, kp, kd, np.zeros(6), integral)


def test_fuzzy_torque_is_ctc_with_the_tuned_gains():
    f = derive_fuzzy_factors(np.full(6, 800.0), np.full(6, 68.0))
    tuner = FuzzyTuner(f)
    mass, bias = np.eye(6) * 0.01, np.full(6, 0.1)
    e, e_dot = np.linspace(-0.01, 0.01, 6), np.linspace(0.05, -0.05, 6)
    tau, kmp, kmd = fuzzy_torque(mass, bias, np.zeros(6), e, e_dot, np.full(6, 800.0),
                                 np.full(6, 68.0), tuner)
    np.testing.assert_allclose(tau, ctc_torque(mass, bias, np.zeros(6), e, e_dot, kmp, kmd))
    assert not np.allclose(kmp, 800.0)


def test_default_gains_follow_the_documented_design(defaults):
    kp, kd = np.array(defaults['kp']), np.array(defaults['kd'])
    wn, kp_design, kd_design = design_gains()
    # rounded down from the design: same zeta, wn within 5 % below the largest admissible one
    wn_yaml = np.sqrt(kp)
    assert np.all(wn_yaml <= wn) and np.all(wn_yaml >= 0.95 * wn)
    np.testing.assert_allclose(kd / (2 * wn_yaml), 1.2, rtol=0.01)
    for p, d in zip(kp, kd):
        assert worst_phase_margin(p, d, 0.005, 0.006, 0.3) >= 30.0
        # without the lag compensation the 30 ms valve leaves almost no margin
        assert loop_margins(p, d, 0.03, 0.006)[0] < 10.0


def test_paper_gains_have_no_phase_margin_behind_the_valve_lag():
    for p, d in zip(*paper_gains()):
        assert loop_margins(p, d, 0.03, 0.006)[0] < 0
        assert loop_margins(p, d, 0.0, 0.001)[0] > 0


@pytest.mark.parametrize('kp,kd,delay', [(800.0, 68.0, 0.0), (3750.0, 35.0, 0.0),
                                           (100.0, 20.0, 0.004), (800.0, 68.0, 0.006)])
def test_loop_margins_match_the_closed_form_of_a_pd_double_integrator(kp, kd, delay):
    """
    Check L = (kp + kd s) e^(-sT) / s^2 (no lag) against its margins by hand.

    |L(jw)| = 1 at w^2 = (kd^2 + sqrt(kd^4 + 4 kp^2)) / 2 (a quadratic in w^2; the delay
    changes no magnitude), and the phase margin there is atan(kd wc / kp) - wc T.
    """
    wc = math.sqrt((kd ** 2 + math.sqrt(kd ** 4 + 4 * kp ** 2)) / 2)
    pm, gm, w = loop_margins(kp, kd, 0.0, delay)
    assert w == pytest.approx(wc, rel=1e-12)
    assert pm == pytest.approx(math.degrees(math.atan(kd * wc / kp) - wc * delay), abs=1e-9)
    # without a delay the phase stays above -180 deg: no gain margin to speak of
    assert (gm == math.inf) == (delay == 0.0)


def test_loop_margins_match_the_closed_form_with_a_lag():
    """With the lag, |L| = 1 is a cubic in w^2: lag^2 x^3 + x^2 - kd^2 x - kp^2 = 0."""
    kp, kd, lag, delay = 800.0, 68.0, 0.005, 0.006
    x = max(r.real for r in np.roots([lag ** 2, 1.0, -kd ** 2, -kp ** 2]) if abs(r.imag) < 1e-9)
    wc = math.sqrt(x)
    pm, _, w = loop_margins(kp, kd, lag, delay)
    assert w == pytest.approx(wc, rel=1e-12)
    assert pm == pytest.approx(math.degrees(math.atan(kd * wc / kp) - math.atan(lag * wc)
                                            - wc * delay), abs=1e-9)


@pytest.mark.parametrize('kp,kd,lag,delay', [(800.0, 68.0, 0.005, 0.006),
                                             (560.0, 47.6, 0.005, 0.006),
                                             (800.0, 68.0, 0.03, 0.006),
                                             (3750.0, 35.0, 0.0, 0.001)])
def test_delay_and_gain_margins_are_where_the_loop_loses_its_stability(kp, kd, lag, delay):
    """
    Check the delay margin pm / wc and the gain margin on the loop they describe.

    That much more delay leaves a phase margin of 0; the gains times the gain margin bring the
    crossover onto the phase crossover, also a phase margin of 0.
    """
    import control
    m = delayed_margins(control.tf([kd, kp], [lag, 1.0, 0.0, 0.0]), delay)
    assert (m.phase_margin_deg, m.gain_margin_db, m.crossover_rad_s) == \
        loop_margins(kp, kd, lag, delay)
    assert m.delay_margin_s == pytest.approx(math.radians(m.phase_margin_deg)
                                             / m.crossover_rad_s, rel=1e-12)
    assert m.delay_margin_s > 0
    assert loop_margins(kp, kd, lag, delay + m.delay_margin_s)[0] == pytest.approx(0, abs=1e-9)
    assert loop_margins(kp, kd, lag, delay + 1.1 * m.delay_margin_s)[0] < 0
    k = 10 ** (m.gain_margin_db / 20)
    pm, _, wc = loop_margins(k * kp, k * kd, lag, delay)
    assert pm == pytest.approx(0, abs=1e-6)
    assert wc == pytest.approx(m.phase_crossover_rad_s, rel=1e-9)


@pytest.mark.parametrize('lag,delay', [(0.005, 0.006), (0.03, 0.006), (0.02, 0.013)])
def test_delayed_margins_match_python_controls_own_on_a_pade_approximant(lag, delay):
    """
    Check the exact delay against python-control's stability_margins on a Pade approximant.

    An order-8 approximant is exact to far below the tolerance over these crossovers
    (w T < 2); the lead C(s) of the lag compensation in the loop as well.
    """
    import control
    for kp, kd in ((800.0, 68.0), (1040.0, 88.4), (560.0, 47.6)):
        rational = (control.tf([0.03, 1.0], [0.005, 1.0]) * control.tf([kd, kp], [1.0, 0.0, 0.0])
                    * control.tf([1.0], [lag, 1.0]))
        m = delayed_margins(rational, delay)
        gm, pm, _, wpc, wgc, _ = control.stability_margins(rational * control.tf(
            *control.pade(delay, 8)))
        assert m.phase_margin_deg == pytest.approx(pm, abs=1e-6)
        assert m.crossover_rad_s == pytest.approx(wgc, rel=1e-9)
        assert m.gain_margin_db == pytest.approx(20 * math.log10(gm), abs=1e-6)
        assert m.phase_crossover_rad_s == pytest.approx(wpc, rel=1e-6)


def test_default_fuzzy_factors_follow_the_documented_derivation(defaults):
    kp, kd = np.array(defaults['kp']), np.array(defaults['kd'])
    derived = derive_fuzzy_factors(kp, kd)
    fz = defaults['fuzzy']
    for name in ('ke', 'kec', 'sp', 'sd'):
        np.testing.assert_allclose(fz[name], getattr(derived, name), rtol=1e-4, err_msg=name)
    # E saturates at 1 deg of error; the gains move by at most 30 %
    np.testing.assert_allclose(np.array(fz['ke']) * math.radians(1.0), 6.0, rtol=1e-4)
    np.testing.assert_allclose(np.array(fz['sp']) * 3 / kp, 0.3)


def test_lag_compensator_cancels_a_first_order_lag():
    """
    Check a step through the lead filter and then the 30 ms lag it compensates.

    It rises with the filter's 5 ms time constant instead.
    """
    comp = LagCompensator(0.03, 0.005)
    dt, lag, y = 0.002, 0.03, 0.0
    out = []
    for k in range(60):
        u = comp.apply(k * dt, np.array([1.0 if k > 0 else 0.0]))
        y += (1 - math.exp(-dt / lag)) * (u[0] - y)       # the valve: exact lag of a held u
        out.append(y)
    t = dt * np.arange(60)                                # the step starts at k = 1
    np.testing.assert_allclose(out[1:], 1 - np.exp(-t[1:] / 0.005), atol=1e-12)


def test_lag_compensator_repeats_on_equal_time_and_restarts_after_a_gap():
    comp = LagCompensator(0.03, 0.005)
    a = comp.apply(0.0, np.array([1.0]))
    b = comp.apply(0.002, np.array([2.0]))
    assert a[0] == 1.0 and b[0] > 2.0                   # a lead overshoots a step
    np.testing.assert_array_equal(comp.apply(0.002, np.array([5.0])), b)
    assert comp.apply(1.0, np.array([3.0]))[0] == 3.0    # restarted: no kick
    assert LagCompensator(0.0, 0.0).apply(0.0, np.array([4.0]))[0] == 4.0
    with pytest.raises(ValueError):
        LagCompensator(0.03, 0.0)


def test_lag_compensator_clamped_form_is_apply_then_the_clamp(rng):
    """
    apply_clamped (the control step's one pass) is apply, then a clamp to [0, top].

    The same values to the last bit and the same filter state, over steps, repeated stamps,
    gaps, a clock that goes back, a new start; NaN passes through as the clamp leaves it.
    """
    top = rng.uniform(3e5, 6e5, 10).tolist()
    one, two = LagCompensator(0.03, 0.005), LagCompensator(0.03, 0.005)
    times = np.cumsum(rng.choice([0.002, 0.002, 0.0021, 0.0, 0.5], 400))
    times[200:] -= 0.3                                  # the clock goes back once
    for k, t in enumerate(times):
        x = rng.uniform(-1e5, 7e5, 10).tolist()
        if k == 77:
            x[3] = math.nan
        if k == 300:
            one.reset()
            two.reset()
        want = [0.0 if v < 0.0 else hi if v > hi else v for v, hi in zip(one.apply(t, x), top)]
        got = two.apply_clamped(t, x, top)
        assert np.array_equal(got, want, equal_nan=True)
        assert np.array_equal(two._y, one._y, equal_nan=True) and two._t == one._t
    none = LagCompensator(0.0, 0.0)
    assert none.apply_clamped(0.0, [-1.0, 5.0, 2.0], [3.0] * 3) == [0.0, 3.0, 2.0]


def test_lag_compensator_restarts_when_the_clock_goes_back():
    """
    Check that a clock that starts again restarts the filter at the current command.

    A clock that starts again (a restarted simulator under use_sim_time): from then on the
    filter gives what a fresh filter gives, not its last output until the new time passes the
    old one.
    """
    comp, fresh = LagCompensator(0.03, 0.005), LagCompensator(0.03, 0.005)
    for k in range(50):                                   # 0.1 s of a ramp from t = 10 s
        comp.apply(10.0 + 0.002 * k, np.array([float(k)]))
    u = [np.array([3.0 + np.sin(k)]) for k in range(20)]
    out = [comp.apply(0.002 * k, u[k]) for k in range(20)]
    assert out[0][0] == u[0][0]                           # restarted at the command: no kick
    np.testing.assert_array_equal(out, [fresh.apply(0.002 * k, u[k]) for k in range(20)])
    np.testing.assert_array_equal(comp.apply(0.038, np.array([9.0])), out[-1])  # same stamp


def _gravity_modes(model):
    """Eigenvalues of M^-1 dG/dq at home and at the corners of the paper's motion (1/s^2)."""
    modes = []
    a = math.radians(10)
    for q0 in (np.zeros(6), np.array([0, a, a, 0, a, a]), np.array([0, -a, a, 0, -a, -a])):
        jac = np.column_stack([(model.gravity(q0 + 1e-6 * e) - model.gravity(q0 - 1e-6 * e))
                               / 2e-6 for e in np.eye(6)])
        modes.extend(np.linalg.eigvals(np.linalg.solve(model.mass_matrix(q0), jac)).real)
    return modes


def test_modal_analysis_matches_the_documented_design(model, defaults):
    modes = _gravity_modes(model)
    assert min(modes) < -500                 # the light mode's anti-stiffness that forces it
    kp, kd = defaults['kp'][0], defaults['kd'][0]
    comp = (defaults['lag_compensation']['valve_lag_s'], defaults['lag_compensation']['filter_s'])
    for lag in (0.015, 0.02, 0.03, 0.04):    # a misidentified valve lag too
        for a in (0.7, 1.3):                 # the fuzzy gain range
            for b in (0.7, 1.3):
                assert max(modal_real_part(kp * a, kd * b, k, lag, 0.006, comp)
                           for k in modes) < 0, (lag, a, b)
    # without the compensation the defaults, a zeta-rule design for the raw lag (120/26) and the
    # paper's gains are unstable; only heavily damped, slow gains (300/80) survive, barely
    for p, d in ((kp, kd), (120.0, 26.0), (3750.0, 35.0), (1350.0, 15.0)):
        assert max(modal_real_part(p, d, k, 0.03, 0.006) for k in modes) > 0
    assert -3.0 < max(modal_real_part(300.0, 80.0, k, 0.03, 0.006) for k in modes) < 0
    # and with no lag the plain loop is stable
    assert max(modal_real_part(kp, kd, k, 0.0, 0.0) for k in modes) < 0
