"""
Speed of the controller: one full step, its parts, and the fuzzy inference vs scikit-fuzzy.

    python -m pma_control.bench            (or bench() from `make bench`)

- Controller step (reference sample + fuzzy tuning + computed torque + allocation + pressures),
  in process, along the paper's trajectory with a perturbed state: median and p99 per step for
  the fuzzy and the ctc law and both allocation solvers, the fuzzy step with the exact
  inference in place of the table, and with the disturbance observer on (off by default).
  Goal: median < 100 us and at most 15x the bare computed-torque law below.
  Baselines of the same run: a bare computed-torque law (Pinocchio crba + nonLinearEffects and
  the matrix product, the issue's yardstick), the same torque by Pinocchio's RNEA alone (one
  call: what the step itself uses) and one small numpy ufunc call (the unit of Python overhead
  on this machine).
- Breakdown of the fuzzy step: each part called on its own, in the step's own forms, on the
  same states (reference sample, fuzzy tuning, the torque M(q) u + h(q, qd) by RNEA, muscle
  kinematics, force law and the allocation's sums, allocation, pressures with the lead filter);
  the rest of the step (input checks, errors, integral, acceleration, the command's arrays) is
  the difference to the whole.
- Fuzzy inference for six joints against scikit-fuzzy's ControlSystemSimulation.compute on the
  same inputs (one compute per joint, the same two-output rule base). Goal: >= 1000x. And the
  table the controller reads instead (fuzzy.FuzzyTable, the inference's closed form) on the
  same inputs.

Benchmarks measure and print; they never fail on a slow machine.
"""

import math
import time

import numpy as np

#: a calibration like make experiment's on the benchmark plant (friction on, muscles x 0.72)
CALIBRATION = {'friction.coulomb_nm': [0.037] * 6, 'friction.viscous_nm_s_rad': [0.048] * 6,
               'muscle_force_scale': [0.72] * 10}
#: the disturbance observer on (off by default), as test_disturbance.py runs it
OBSERVER = {'disturbance_observer.bandwidth_hz': 8.0, 'ki': [0.0] * 6}


def _core(model, law: str, solver: str, calibrated: bool = False, observer: bool = False):
    """
    Build a core with the node's defaults (config/controller.yaml), law and solver given.

    It has a rig calibration if calibrated, and the disturbance observer on if observer.
    """
    from .config_file import default_config
    from .controller_core import ControllerCore
    # The timed states move along the reference from its first step (0.27 rad/s): the start
    # wait for an arm at rest is off, every timed step tracks.
    return ControllerCore(model, default_config(law=law, allocation_solver=solver,
                                                **{'approach.start_rate_rad_s': 10.0},
                                                **(CALIBRATION if calibrated else {}),
                                                **(OBSERVER if observer else {})))


def _trajectory():
    from .reference import Trajectory
    t = np.linspace(0.0, 4.0, 401)
    w, a = math.pi / 2, math.radians(10.0)
    pos, vel, acc = (np.zeros((t.size, 6)) for _ in range(3))
    for j in (1, 2, 4, 5):
        pos[:, j], vel[:, j], acc[:, j] = a * np.sin(w * t), a * w * np.cos(w * t), \
            -a * w * w * np.sin(w * t)
    return Trajectory.from_arrays(t, pos, vel, acc)


def _percentiles(samples_s):
    us = np.asarray(samples_s) * 1e6
    return float(np.median(us)), float(np.percentile(us, 99))


def step_timing(model, law='fuzzy', solver='active_set', steps=4000, seed=0, calibrated=False,
                exact=False, observer=False):
    """(median, p99, thread CPU mean) of a step in us; exact: the exact fuzzy inference."""
    return _timed_steps(model, law, solver, steps, seed, calibrated, exact, observer=observer)[:3]


def step_against_bare_law(model, steps=4000, seed=0, block=250):
    """
    Time the fuzzy step in blocks of `block` steps, each followed by 3 x block bare laws.

    Returns (step median, p99, thread CPU mean, bare law median, ratio), times in us: the
    ratio is the median over the blocks of each block's step median over the bare law's median
    right after it (the same moment of this machine, whose speed drifts within seconds).
    """
    return _timed_steps(model, 'fuzzy', 'active_set', steps, seed, False, False, block)


def _timed_steps(model, law, solver, steps, seed, calibrated, exact, block=None,
                 observer=False):
    core = _core(model, law, solver, calibrated, observer)
    if exact:
        from .laws import FuzzyTuner
        core.tuner = FuzzyTuner(core.config.factors, core.fuzzy, exact=True)
    traj = _trajectory()
    core.set_reference(traj, 0.0)
    rng = np.random.default_rng(seed)
    noise = rng.normal(scale=math.radians(0.3), size=(steps, 6))
    states = [(k * 0.002, traj.sample(k * 0.002)[0] + noise[k], traj.sample(k * 0.002)[1])
              for k in range(steps)]
    for t, q, qd in states[:200]:          # warm up (caches, first allocations)
        core.step(t, q, qd)
    core.set_reference(traj, 0.0)
    times = np.empty(steps)
    # The thread's CPU time over the blocks' steps, not per step: time.thread_time is a system
    # call here (no vDSO clock), and one per step made the steps measure 25-35 % slower (the
    # kernel's entry and exit evict what the step keeps in the caches and TLB).
    cpu = 0.0
    clock, thread = time.perf_counter, time.thread_time
    block = block or steps
    bare, ratios = [], []
    for start in range(0, steps, block):
        c0 = thread()
        for k in range(start, min(start + block, steps)):
            t, q, qd = states[k]
            t0 = clock()
            cmd = core.step(t, q, qd)
            times[k] = clock() - t0
        cpu += thread() - c0
        if block < steps:
            law_us = _bare_law_us(model, 3 * block)
            bare.append(law_us)
            ratios.append(np.median(times[start:start + block]) * 1e6 / law_us)
    assert cmd.status == 'track'
    out = _percentiles(times) + (cpu / steps * 1e6,)
    return out + ((float(np.median(bare)), float(np.median(ratios))) if bare else ())


def _bare_law_us(model, n):
    """Median (us) of n bare computed-torque laws (as `baselines`)."""
    import pinocchio as pin
    pm, pd = model.pinocchio
    q, qd, u = np.full(6, 0.05), np.zeros(6), np.ones(6)
    crba, nle, clock = pin.crba, pin.nonLinearEffects, time.perf_counter
    times = np.empty(n)
    for k in range(n):
        t0 = clock()
        _ = crba(pm, pd, q) @ u + nle(pm, pd, q, qd)
        times[k] = clock() - t0
    return float(np.median(times)) * 1e6


def step_parts(model, steps=2000, seed=0) -> dict:
    """
    Time each part of a fuzzy step: the median (us) of each.

    Each part is called on its own, in the form the step calls it (ControllerCore.step), on
    the lists a step passes, along the bench's states, interleaved with whole steps (of a
    second core) so that both see the same load; the rest of the step (input checks, errors,
    integral, acceleration, the command's arrays) is the whole minus the parts.
    """
    core, whole = _core(model, 'fuzzy', 'active_set'), _core(model, 'fuzzy', 'active_set')
    traj = _trajectory()
    whole.set_reference(traj, 0.0)
    rng = np.random.default_rng(seed)
    noise = rng.normal(scale=math.radians(0.3), size=(steps, 6))
    ts = [k * 0.002 for k in range(steps)]
    desired = [traj.sample_lists(t) for t in ts]
    qs = [np.array(d[0]) + n for d, n in zip(desired, noise)]
    qds = [np.array(d[1]) for d in desired]
    qls = [q.tolist() for q in qs]
    errors = [([a - b for a, b in zip(d[0], ql)], [0.0] * 6) for d, ql in zip(desired, qls)]
    kp, kd, ki = core._kp, core._kd, core._ki
    pm, pd, rnea = core._pin_model, core._pin_data, core._rnea
    f_pre = core.allocator._f_pre
    states = [core.muscles.evaluate_step(ql, f_pre) for ql in qls]
    accelerations = []
    for (_, _, qdd_d), (e, e_dot) in zip(desired, errors):
        kmp, kmd = core.tuner.gain_pair(e, e_dot, kp, kd)
        accelerations.append([a + b * c + d * f + g * 0.0 for a, b, c, d, f, g in
                              zip(qdd_d, kmd, e_dot, kmp, e, ki)])
    torques = [rnea(pm, pd, q, qd, np.array(u)).tolist()
               for q, qd, u in zip(qs, qds, accelerations)]
    allocs = [core.allocator.allocate_lists(tau, st[0], st[2], st[4])
              for tau, st in zip(torques, states)]

    def pressures(k):
        _, eps, _, shape, _ = states[k]
        return np.array(core.compensator.apply_clamped(ts[k], core.muscles.pressure_list(
            allocs[k].tensions.tolist(), eps, shape), core._p_max))

    parts = {
        'reference_sample': lambda k: traj.sample_lists(ts[k]),
        'fuzzy_tuning': lambda k: core.tuner.gain_pair(*errors[k], kp, kd),
        'torque_rnea': lambda k: rnea(pm, pd, qs[k], qds[k],
                                      np.array(accelerations[k])).tolist(),
        'muscles_evaluate': lambda k: core.muscles.evaluate_step(qls[k], f_pre),
        'allocation': lambda k: core.allocator.allocate_lists(torques[k], states[k][0],
                                                              states[k][2], states[k][4]),
        'pressures_lead_filter': pressures,
        'step': lambda k: whole.step(ts[k], qs[k], qds[k]),
    }
    clock = time.perf_counter
    times = np.empty((steps, len(parts)))
    for k in range(steps):
        for j, part in enumerate(parts.values()):
            t0 = clock()
            part(k)
            times[k, j] = clock() - t0
    med = dict(zip(parts, np.median(times[steps // 10:], axis=0) * 1e6))   # after a warm-up
    step = med.pop('step')
    med['rest_of_step'] = step - sum(med.values())
    med['step'] = step
    return {k: float(v) for k, v in med.items()}


def baselines(model, n=20000):
    """Medians (us): the bare computed-torque law, the same torque by RNEA, one numpy ufunc."""
    import pinocchio as pin
    pm, pd = model.pinocchio
    q, qd, u = np.full(6, 0.05), np.zeros(6), np.ones(6)
    clock = time.perf_counter
    times = np.empty(n)
    for k in range(n):
        t0 = clock()
        _ = pin.crba(pm, pd, q) @ u + pin.nonLinearEffects(pm, pd, q, qd)
        times[k] = clock() - t0
    rnea = np.empty(n)
    for k in range(n):
        t0 = clock()
        pin.rnea(pm, pd, q, qd, u)
        rnea[k] = clock() - t0
    small = np.ones((12, 7))
    ufunc = np.empty(n)
    for k in range(n):
        t0 = clock()
        np.add(small, small)
        ufunc[k] = clock() - t0
    return _percentiles(times)[0], _percentiles(rnea)[0], _percentiles(ufunc)[0]


def _skfuzzy_simulation(n_out=241):
    """scikit-fuzzy built from this package's definitions (the test's reference settings)."""
    import warnings
    warnings.filterwarnings('ignore', category=DeprecationWarning, module='skfuzzy')
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    from .fuzzy import SET_NAMES, TABLE_KD, TABLE_KP
    e = ctrl.Antecedent(np.linspace(-6, 6, 13), 'E')
    ec = ctrl.Antecedent(np.linspace(-6, 6, 13), 'EC')
    kp = ctrl.Consequent(np.linspace(-3, 3, n_out), 'dKp')
    kd = ctrl.Consequent(np.linspace(-3, 3, n_out), 'dKd')
    for var, lo, step in ((e, -6, 2), (ec, -6, 2), (kp, -3, 1), (kd, -3, 1)):
        for i, name in enumerate(SET_NAMES):
            peak = lo + i * step
            var[name] = fuzz.trimf(var.universe, [max(peak - step, lo), peak,
                                                  min(peak + step, -lo)])
    rules = [ctrl.Rule(e[SET_NAMES[i]] & ec[SET_NAMES[j]], out[c])
             for out, table in ((kp, TABLE_KP), (kd, TABLE_KD))
             for i, row in enumerate(table) for j, c in enumerate(row.split())]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def fuzzy_vs_skfuzzy(sets=40, seed=1):
    from .fuzzy import PaperFuzzySystem
    rng = np.random.default_rng(seed)
    inputs = rng.uniform(-6, 6, size=(sets, 2, 6))
    fis = PaperFuzzySystem()
    table, ones = fis.table(), [1.0] * 6
    lists = [(e.tolist(), ec.tolist()) for e, ec in inputs]
    ours = np.empty(sets * 200)
    looked_up = np.empty(sets * 200)
    clock = time.perf_counter
    for k in range(ours.size):
        e, ec = inputs[k % sets]
        t0 = clock()
        fis.infer_flat(e, ec)
        t1 = clock()
        table.lookup(*lists[k % sets], ones, ones)
        ours[k], looked_up[k] = t1 - t0, clock() - t1
    table_us = _percentiles(looked_up)[0]
    # the table's error: at random points over the universe and a little beyond
    e, ec = rng.uniform(-6.5, 6.5, size=(2, 20000))
    table_diff = float(np.max(np.abs(np.stack(table.infer(e, ec)) - np.stack(fis.infer(e, ec)))))
    try:
        sim = _skfuzzy_simulation()
    except ImportError:
        return {'fuzzy_6joint_us_median': _percentiles(ours)[0],
                'fuzzy_table_6joint_us_median': table_us, 'fuzzy_table_max_abs_diff': table_diff,
                'skfuzzy': 'not installed'}
    theirs = np.empty(sets)
    diff = 0.0
    for k in range(sets):
        e, ec = inputs[k]
        t0 = clock()
        out = []
        for j in range(6):                 # scikit-fuzzy computes one point at a time
            sim.input['E'] = e[j]
            sim.input['EC'] = ec[j]
            sim.compute()
            out.append((sim.output['dKp'], sim.output['dKd']))
        theirs[k] = clock() - t0
        diff = max(diff, float(np.max(np.abs(np.array(out).ravel() - fis.infer_flat(e, ec)))))
    ours_med, theirs_med = _percentiles(ours)[0], _percentiles(theirs)[0]
    return {'fuzzy_6joint_us_median': ours_med, 'fuzzy_table_6joint_us_median': table_us,
            'fuzzy_table_max_abs_diff': table_diff,
            'skfuzzy_6joint_us_median': theirs_med,
            'fuzzy_speedup_vs_skfuzzy': theirs_med / ours_med,
            'fuzzy_max_abs_diff_vs_skfuzzy': diff}


REPEATS = 5
#: the step's goal against the bare computed-torque law of the same run
RATIO_GOAL = 15.0


def bench() -> dict:
    from pma_description import ShoulderModel
    model = ShoulderModel.load()
    out = {}
    # The fuzzy step, the goal's figure, is timed REPEATS times, in blocks each followed by the
    # bare law: this shared machine's speed drifts by tens of percent within seconds (every part
    # in proportion), so each block's step is compared with the bare law right after it, and a
    # repetition's ratio is the median over its blocks. As timeit does, the best step is the
    # code's figure (other processes only add time), and the worst says what a slow moment
    # costs; the goal's ratio is the median of the repetitions'.
    reps = [step_against_bare_law(model, seed=k) for k in range(REPEATS)]
    ratios = [r[4] for r in reps]
    ctc_law_us, rnea_us, ufunc_us = baselines(model)
    out['baseline_bare_ctc_law_us'] = ctc_law_us
    out['baseline_rnea_us'] = rnea_us
    out['baseline_numpy_ufunc_us'] = ufunc_us
    out['baseline_bare_ctc_law_us_of_repeats'] = [r[3] for r in reps]
    best = min(r[:3] for r in reps)
    out['step_fuzzy_active_set_us_median'], out['step_fuzzy_active_set_us_p99'], \
        out['step_fuzzy_active_set_cpu_us_mean'] = best
    out['step_fuzzy_active_set_us_median_of_repeats'] = [r[0] for r in reps]
    out['step_over_bare_ctc_law_of_repeats'] = ratios
    ratio = out['step_over_bare_ctc_law'] = float(np.median(ratios))
    variants = (('ctc', 'active_set', False, False, False),
                ('fuzzy', 'proxsuite', False, False, False),
                ('fuzzy', 'active_set', True, False, False),
                ('fuzzy', 'active_set', False, True, False),
                ('fuzzy', 'active_set', False, False, True))
    for law, solver, cal, exact, obs in variants:
        med, p99, cpu = step_timing(model, law, solver, calibrated=cal, exact=exact,
                                    observer=obs)
        key = _key(law, solver, cal, exact, obs)
        out[key + '_us_median'], out[key + '_us_p99'], out[key + '_cpu_us_mean'] = \
            med, p99, cpu
    parts = step_parts(model)
    out.update({f'part_{k}_us_median': v for k, v in parts.items()})
    out.update(fuzzy_vs_skfuzzy())
    med = out['step_fuzzy_active_set_us_median']
    out['step_in_ufunc_calls'] = med / ufunc_us
    print('pma_control benchmark (in process, one controller step = reference + fuzzy tuning + '
          'computed torque + allocation + pressures):')
    for law, solver, cal, exact, obs in (('fuzzy', 'active_set', False, False, False),) + \
            variants:
        key = _key(law, solver, cal, exact, obs)
        label = ' calibrated' if cal else ' exact inference' if exact else ' observer' if obs \
            else ''
        print(f"  step {law:5s} / {solver:10s}{label:16s}: median "
              f"{out[key + '_us_median']:7.1f} us, "
              f"p99 {out[key + '_us_p99']:7.1f} us (thread CPU mean "
              f"{out[key + '_cpu_us_mean']:.1f} us)")
    meds = out['step_fuzzy_active_set_us_median_of_repeats']
    print(f'  fuzzy / active_set medians of {REPEATS} repetitions: best {min(meds):.1f}, '
          f'median {float(np.median(meds)):.1f}, worst {max(meds):.1f} us; the bare CTC law '
          f"between their blocks: {', '.join(f'{r[3]:.1f}' for r in reps)} us")
    print(f"  goal median < 100 us: {'met' if med < 100 else 'NOT met'} by the best repetition "
          f"({med:.1f} us); {'met' if max(meds) < 100 else 'not met'} by the worst "
          f"({max(meds):.1f} us)")
    print(f"  goal median <= {RATIO_GOAL:g}x the bare CTC law: "
          f"{'met' if ratio <= RATIO_GOAL else 'NOT met'} ({ratio:.1f}x, the median of the "
          f"repetitions' {', '.join(f'{r:.1f}' for r in ratios)}: each the median over its "
          f"blocks of the step over the bare law right after it; the best step over the bare "
          f"law's own run below: {med / ctc_law_us:.1f}x)")
    step = parts['step']
    print(f'  fuzzy step part by part (medians, each called on its own, interleaved with whole '
          f'steps; whole step {step:.1f} us):')
    for k, v in parts.items():
        if k != 'step':
            print(f"    {k.replace('_', ' '):22s} {v:7.1f} us  {100 * v / step:5.1f} %")
    print(f'  baselines: bare CTC law (Pinocchio crba + nonLinearEffects + matrix product) '
          f'{ctc_law_us:.1f} us, the same torque by RNEA (what the step uses) {rnea_us:.1f} us '
          f'(best step = {med / rnea_us:.1f}x), one numpy ufunc {ufunc_us:.2f} us (best step = '
          f'{med / ufunc_us:.0f} ufunc calls)')
    print(f"  fuzzy outputs, 6 joints: table {out['fuzzy_table_6joint_us_median']:.1f} us "
          f"(the controller's; max |table - inference| "
          f"{out['fuzzy_table_max_abs_diff']:.1e} fuzzy units), exact inference "
          f"{out['fuzzy_6joint_us_median']:.1f} us")
    if 'skfuzzy_6joint_us_median' in out:
        print(f"  fuzzy inference, 6 joints: {out['fuzzy_6joint_us_median']:.1f} us vs "
              f"scikit-fuzzy {out['skfuzzy_6joint_us_median'] / 1e3:.2f} ms: "
              f"{out['fuzzy_speedup_vs_skfuzzy']:.0f}x faster (goal >= 1000x), "
              f"max |diff| {out['fuzzy_max_abs_diff_vs_skfuzzy']:.1e}")
    return out


def _key(law, solver, calibrated, exact, observer=False):
    return f'step_{law}_{solver}' + ('_calibrated' if calibrated else '') + \
        ('_exact_inference' if exact else '') + ('_observer' if observer else '')


if __name__ == '__main__':
    bench()
