"""
Robust margins of the default gains and lead over the benchmark family's valves (a figure).

    python3 -m pma_bringup.robust_margins --out DIR [--points 21] [--state-delay-ms 0]

With python-control (pma_control.laws.delayed_margins: the rational part with python-control,
the delay's phase exactly), for one feedback-linearized joint with the controller's default
gains and lead filter (config/controller.yaml):

    L(s) = C(s) (kp + kd s) e^(-s T) / (s^2 (tau s + 1)),  C(s) = (Ta s + 1) / (Tf s + 1),
    T = valve delay + joint-state delay + sample-and-hold (half the control period),

over a grid of the valve time constant tau and the valve delay spanning the benchmark family's
ranges (config/plant_family_benchmark.yaml), each point's margins being the worst over the
corners of the fuzzy tuning's gain range (+-30 %, laws.worst_phase_margin's). Writes
DIR/robust_margins.png (phase margin and delay margin over tau x delay, the design point
marked) and DIR/robust_margins.json (the grid and its figures); prints a summary table.
The delay margin is pm (rad) / crossover: the further loop delay the point still holds.
"""

import argparse
import json
import math
import os
import sys

import numpy as np

#: The benchmark family's ranges if its file names them otherwise (issue 13's family file:
#: fill and exhaust time constants uniform 20-60 ms, the delay uniform 2-12 ms per valve).
FALLBACK_TAU_S = (0.020, 0.060)
FALLBACK_DELAY_S = (0.002, 0.012)
#: The design point: the valve lag the lead is set for (its Ta) and the headline's delay.
DESIGN_DELAY_S = 0.005
TAU_KEYS = ('valve_time_constant_s', 'valve_fill_time_constant_s',
            'valve_exhaust_time_constant_s')


def _support(entry):
    """(lo, hi) of a family entry: a distribution's support, or a fixed value (or list)."""
    if hasattr(entry, 'support'):
        return entry.support()
    values = np.atleast_1d(np.asarray(entry.value, dtype=float))
    return float(values.min()), float(values.max())


def family_ranges(path=None):
    """
    Return ((tau lo, hi), (delay lo, hi), note) of the benchmark family's valves (s).

    The valve time constant spans every one of TAU_KEYS the file has (the family draws the
    fill and the exhaust lag on their own); the fallbacks, if a key is missing, say so in the
    note.
    """
    from pma_description.paths import package_file
    from pma_sim.family import load_family
    path = path or package_file('pma_bringup', 'config', 'plant_family_benchmark.yaml')
    entries = load_family(path).entries
    notes = []
    taus = [_support(entries[k]) for k in TAU_KEYS if k in entries]
    if taus:
        tau = (min(lo for lo, _ in taus), max(hi for _, hi in taus))
    else:
        tau = FALLBACK_TAU_S
        notes.append(f'no {"/".join(TAU_KEYS)} in {path}: tau {FALLBACK_TAU_S} s assumed')
    if 'valve_delay_s' in entries:
        delay = _support(entries['valve_delay_s'])
    else:
        delay = FALLBACK_DELAY_S
        notes.append(f'no valve_delay_s in {path}: delay {FALLBACK_DELAY_S} s assumed')
    return tau, delay, '; '.join(notes)


def loop(kp, kd, tau_s, lead):
    """Return the rational part of L(s), a python-control transfer function; lead = (Ta, Tf)."""
    import control
    plant = control.tf([kd, kp], [1.0, 0.0, 0.0]) * control.tf([1.0], [tau_s, 1.0])
    ta, tf = lead
    return control.tf([ta, 1.0], [tf, 1.0]) * plant if ta > 0 else plant


def point_margins(gains, tau_s, delay_s, lead, gain_change):
    """
    Worst margins over the joints' gains and the fuzzy range's corners at one point.

    Returns a dict: phase margin (deg), gain margin (dB), delay margin (s), crossover (rad/s).
    """
    from pma_control.laws import delayed_margins
    worst = None
    for kp, kd in gains:
        for a in (1 - gain_change, 1 + gain_change):
            for b in (1 - gain_change, 1 + gain_change):
                m = delayed_margins(loop(kp * a, kd * b, tau_s, lead), delay_s)
                if worst is None:
                    worst = {'phase_margin_deg': m.phase_margin_deg,
                             'gain_margin_db': m.gain_margin_db,
                             'delay_margin_s': m.delay_margin_s,
                             'crossover_rad_s': m.crossover_rad_s}
                    continue
                if m.phase_margin_deg < worst['phase_margin_deg']:
                    worst['phase_margin_deg'] = m.phase_margin_deg
                    worst['crossover_rad_s'] = m.crossover_rad_s
                worst['gain_margin_db'] = min(worst['gain_margin_db'], m.gain_margin_db)
                worst['delay_margin_s'] = min(worst['delay_margin_s'], m.delay_margin_s)
    return worst


def _finite(x):
    """JSON has no infinity: None for a margin that does not exist (no crossing)."""
    return float(x) if math.isfinite(x) else None


def compute(points: int, state_delay_s: float = 0.0, family=None) -> dict:
    """Compute the grid and its figures: what robust_margins.json holds."""
    from pma_control.config_file import default_config, default_params
    cfg = default_config()
    gains = sorted({(float(p), float(d)) for p, d in zip(cfg.kp, cfg.kd)})
    lead = (cfg.lag_compensation_valve_lag_s, cfg.lag_compensation_filter_s)
    gain_change = 0.3                        # the fuzzy tuning's range (laws.design_gains)
    hold_s = 0.5 / float(default_params()['rate_hz'])   # sample-and-hold: half a period
    (tau_lo, tau_hi), (d_lo, d_hi), note = family_ranges(family)
    taus = np.linspace(tau_lo, tau_hi, points)
    delays = np.linspace(d_lo, d_hi, points)
    extra_s = state_delay_s + hold_s
    names = ('phase_margin_deg', 'gain_margin_db', 'delay_margin_s', 'crossover_rad_s')
    grid = {n: np.empty((points, points)) for n in names}       # [delay index, tau index]
    for i, d in enumerate(delays):
        for j, tau in enumerate(taus):
            m = point_margins(gains, tau, d + extra_s, lead, gain_change)
            for n in names:
                grid[n][i, j] = m[n]
    design_tau = lead[0] if lead[0] > 0 else 0.5 * (tau_lo + tau_hi)
    design = point_margins(gains, design_tau, DESIGN_DELAY_S + extra_s, lead, gain_change)
    pm, dm = grid['phase_margin_deg'], grid['delay_margin_s']
    return {
        'description': __doc__.strip().splitlines()[0],
        'gains': [{'kp': kp, 'kd': kd} for kp, kd in gains],
        'lead': {'valve_lag_s': lead[0], 'filter_s': lead[1]},
        'gain_change': gain_change,
        'sample_hold_s': hold_s,
        'state_delay_s': state_delay_s,
        'family_note': note,
        'tau_valve_s': taus.tolist(),
        'valve_delay_s': delays.tolist(),
        'grid_axes': '[valve delay index][tau index]; each value the worst over the gain '
                     'corners and the joints',
        **{n: [[_finite(x) for x in row] for row in grid[n]] for n in names},
        'design_point': {'tau_valve_s': design_tau, 'valve_delay_s': DESIGN_DELAY_S,
                         **{n: _finite(v) for n, v in design.items()}},
        'summary': {
            'points': int(pm.size),
            'unstable_points': int(np.count_nonzero(pm <= 0.0)),
            'worst_phase_margin_deg': float(pm.min()),
            'median_phase_margin_deg': float(np.median(pm)),
            'worst_delay_margin_s': float(dm.min()),
            'median_delay_margin_s': float(np.median(dm)),
            'worst_gain_margin_db': _finite(float(grid['gain_margin_db'].min())),
        },
    }


def plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    taus = np.array(result['tau_valve_s']) * 1e3
    delays = np.array(result['valve_delay_s']) * 1e3
    pm = np.array(result['phase_margin_deg'], dtype=float)
    dm = np.array(result['delay_margin_s'], dtype=float) * 1e3
    dp = result['design_point']
    fig, axes = plt.subplots(1, 2, figsize=(12, 5), sharey=True)
    panels = ((axes[0], pm, 'phase margin (deg)', (0.0, 30.0)),
              (axes[1], dm, 'delay margin (ms)', (0.0,)))
    for ax, z, label, levels in panels:
        mesh = ax.pcolormesh(taus, delays, z, shading='nearest', cmap='viridis')
        fig.colorbar(mesh, ax=ax, label=label)
        lines = [v for v in levels if z.min() < v < z.max()]
        if lines:
            cs = ax.contour(taus, delays, z, levels=lines, colors='w', linewidths=1.2)
            ax.clabel(cs, fmt='%g')
        ax.plot(dp['tau_valve_s'] * 1e3, dp['valve_delay_s'] * 1e3, 'r*', ms=14, mec='k',
                label=f"design point ({dp['tau_valve_s'] * 1e3:g} ms, "
                      f"{dp['valve_delay_s'] * 1e3:g} ms)")
        ax.set_xlabel('valve time constant tau (ms)')
        ax.set_title(label + ', worst over the gain range')
        ax.legend(loc='upper right', fontsize=8)
    axes[0].set_ylabel('valve delay (ms)')
    gains = ', '.join(f"Kp {g['kp']:g} / Kd {g['kd']:g}" for g in result['gains'])
    lead = result['lead']
    extra = (result['sample_hold_s'] + result['state_delay_s']) * 1e3
    fig.suptitle(f'Benchmark family valves: margins of {gains} (+-{result["gain_change"]:.0%}) '
                 f'behind the lead ({lead["valve_lag_s"] * 1e3:g} ms s + 1)/'
                 f'({lead["filter_s"] * 1e3:g} ms s + 1), {extra:g} ms more delay')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 2:
        raise argparse.ArgumentTypeError(f'must be an integer >= 2 (points per axis), got '
                                         f'{text!r}')
    return n


def _delay_ms(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = math.nan
    if not (math.isfinite(x) and x >= 0):
        raise argparse.ArgumentTypeError(f'must be a delay >= 0 in ms, got {text!r}')
    return x


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument('--out', required=True, help='directory for robust_margins.png and .json')
    p.add_argument('--points', type=_positive_int, default=21,
                   help='grid points per axis (tau and delay; default 21)')
    p.add_argument('--state-delay-ms', type=_delay_ms, default=0.0,
                   help="the joint states' delay to the controller (ms; default 0, the "
                        "simulator's)")
    p.add_argument('--family', default=None,
                   help="family file (default: pma_bringup's plant_family_benchmark.yaml)")
    args = p.parse_args(argv)
    result = compute(args.points, args.state_delay_ms * 1e-3, args.family)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, 'robust_margins.json'), 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=1)
    plot(result, os.path.join(args.out, 'robust_margins.png'))
    s, dp = result['summary'], result['design_point']
    if result['family_note']:
        print(f"note: {result['family_note']}")
    taus, delays = result['tau_valve_s'], result['valve_delay_s']
    print(f"valve tau {taus[0] * 1e3:g}-{taus[-1] * 1e3:g} ms x delay "
          f"{delays[0] * 1e3:g}-{delays[-1] * 1e3:g} ms, {s['points']} points, gains "
          f"+-{result['gain_change']:.0%}, plus {result['sample_hold_s'] * 1e3:g} ms hold and "
          f"{result['state_delay_s'] * 1e3:g} ms state delay")
    print('| figure | worst | median | design point |')
    print('|---|---|---|---|')
    print(f"| phase margin (deg) | {s['worst_phase_margin_deg']:.1f} | "
          f"{s['median_phase_margin_deg']:.1f} | {dp['phase_margin_deg']:.1f} |")
    print(f"| delay margin (ms) | {s['worst_delay_margin_s'] * 1e3:.2f} | "
          f"{s['median_delay_margin_s'] * 1e3:.2f} | {dp['delay_margin_s'] * 1e3:.2f} |")
    print(f"unstable points (phase margin <= 0): {s['unstable_points']} of {s['points']}")
    print(f"wrote {os.path.join(args.out, 'robust_margins.png')} and robust_margins.json")
    return 0


if __name__ == '__main__':
    sys.exit(main())
