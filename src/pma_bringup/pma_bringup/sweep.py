"""
pma-sweep: the experiment's runs on many rigs of a plant family, in process.

    pma-sweep --family FILE --plants N [--seed S] [--plant FILE ...]
              --scenario joint_sine|circle|all --controller ctc|fuzzy|all
              --calibration run|none [--workers K] [--scheduler ADDRESS] --out DIR

Each plant gets the steps of pma-experiment (the calibration run and its fit when asked, then
the runs) with the lockstep graph's semantics in process (inprocess.py: the cores the nodes
use, one controller step per 2 ms state), so that 20 plants take minutes. The tasks run on a
Dask cluster: local worker processes on 127.0.0.1 by default, or the scheduler at ADDRESS (its
workers need this workspace installed); --workers 0 runs them one after the other in this
process. A plant that diverges, refuses its calibration or raises is a row with its status and
the reason; the others go on.

Writes DIR/sweep.json (every run's figures, the aggregate per scenario and law), DIR/sweep.md
(the aggregate against the paper's figures), DIR/sweep.png (per joint, the distribution over
the plants against the paper's line), DIR/plant_NNN.yaml (the sampled plants) and
DIR/sweep_timing.json (wall times: the only part that differs between two runs).
"""

import argparse
from dataclasses import dataclass
import json
import math
import os
import sys
import time
from typing import Dict, List, Optional, Sequence

import numpy as np
import yaml

from .metrics import (
    meets_paper,
    PAPER,
    paper_circle_key,
    paper_joint_bar,
    tracking_metrics,
    whole_run_key,
)

SCENARIOS = ('joint_sine', 'circle')
CONTROLLERS = ('ctc', 'fuzzy')
STATUSES = ('ok', 'recovered', 'diverged', 'refused', 'error')
#: a run whose error ever exceeds this lost the arm (the ball joints' stops are about 14 deg
#: away): diverged, not merely inaccurate
DIVERGED_ERROR_DEG = 10.0
#: the controller's counters that say it re-timed the reference (the arm was not on it)
RETIMINGS = ('approaches', 'recoveries', 'start_waits')
QUANTILES = (('median', 50.0), ('p90', 90.0), ('worst', 100.0))


class SweepError(RuntimeError):
    pass


@dataclass(frozen=True)
class Reference:
    """A planned reference as the controller receives it (the planner's CSV, message times)."""

    name: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    lead_in_s: float
    sim_time_s: float

    def trajectory(self):
        from pma_control.reference import Trajectory
        return Trajectory.from_arrays(message_times(self.t), self.q, self.qd, self.qdd)


def message_times(t: np.ndarray) -> np.ndarray:
    """
    Return times as the controller reads them back from a JointTrajectory.

    A JointTrajectory carries them as whole ns.
    """
    sec = np.floor(t)
    nsec = np.round((t - sec) * 1e9)
    sec, nsec = np.where(nsec >= 1e9, sec + 1, sec), np.where(nsec >= 1e9, nsec - 1e9, nsec)
    return sec + nsec * 1e-9


# ------------------------------------------------------------------------------ worker tasks
def calibrate_plant(plant: dict, name: str, ref: Reference, physics_rate_hz: float,
                    controller_params: Optional[dict] = None) -> dict:
    """
    Calibrate one plant: the calibration run and its fit.

    The run's controller: the defaults, CALIBRATION_CONTROLLER, then controller_params.

    Returns {"status": "ok", "params": ...} or the status (refused, error) and the reason.
    """
    from pma_control.calibration import CalibrationError
    from pma_control.config_file import default_config

    from .calibrate import calibrate_series, CalibrationInputError, uniform_series
    from .experiment import CALIBRATION_CONTROLLER, CALIBRATION_LAW
    from .inprocess import run_lockstep, shoulder
    try:
        model = shoulder()
        params = {**CALIBRATION_CONTROLLER, **(controller_params or {}), 'law': CALIBRATION_LAW}
        rec = run_lockstep(model, _plant_config(plant, name), ref.trajectory(),
                           default_config(**params), ref.sim_time_s, physics_rate_hz)
        lost = _lost_the_arm(rec.stats)
        if lost:
            return {'status': 'refused', 'simulated_s': ref.sim_time_s,
                'reason': f"the excitation run was not tracked ({lost}): nothing to fit a rig's "
                "dynamics from"}
        q, qd, p, dt, u = uniform_series(rec.t, rec.q_measured, rec.qd_measured, rec.t,
                                         rec.p_measured, name, rec.t[:-1], rec.commands)
        cal = calibrate_series(model, q, qd, p, dt, u, per_muscle=True)
    except (CalibrationError, CalibrationInputError) as exc:
        return {'status': 'refused', 'reason': str(exc), 'simulated_s': ref.sim_time_s}
    except Exception as exc:                        # noqa: BLE001 - a row, never a crash
        return {'status': 'error', 'reason': f'{type(exc).__name__}: {exc}',
                'simulated_s': 0.0}
    summary = cal.summary()
    valves = summary['valves']
    return {'status': 'ok', 'params': cal.controller_params(), 'simulated_s': ref.sim_time_s,
            'force_scale_per_hinge': [float(v) for v in summary['force_scale_per_hinge']],
            'valves': _valve_summary(valves),
            'retimings': {k: int(rec.stats.get(k, 0)) for k in RETIMINGS}}


def _valve_summary(valves: dict) -> dict:
    """Summarize a calibration's valve fit: the lead filter's lag, the delay, each muscle's."""
    if 'lag_s' not in valves:
        return valves
    keys = ('fill_time_constant_s', 'exhaust_time_constant_s', 'delay_s')
    return {'lag_s': valves['lag_s'], 'delay_s': valves['delay_s'],
            'muscles': {n: {k: m[k] for k in keys} for n, m in valves['muscles'].items()},
            'not_identified': valves['not_identified']}


def run_plant(plant: dict, name: str, ref: Reference, law: str, calibration: Optional[dict],
              physics_rate_hz: float, controller_params: Optional[dict] = None) -> dict:
    """
    One scenario under one law on one plant: the run's row of sweep.json.

    The controller's defaults, then controller_params, then the calibration's.
    """
    row = {'scenario': ref.name, 'controller': law, 'simulated_s': 0.0}
    if calibration is not None and calibration['status'] != 'ok':
        return {**row, 'status': 'refused',
                'reason': f"calibration {calibration['status']}: {calibration['reason']}"}
    from pma_control.config_file import default_config

    from .inprocess import run_lockstep, shoulder
    try:
        model = shoulder()
        params = {**(controller_params or {}), **(calibration['params'] if calibration else {}),
                  'law': law}
        traj = ref.trajectory()
        rec = run_lockstep(model, _plant_config(plant, name), traj,
                           default_config(**params), ref.sim_time_s, physics_rate_hz)
        keep = rec.t <= traj.duration + 1e-9
        metrics, _ = tracking_metrics(model, traj, rec.t[keep], rec.ground_truth()[keep],
                                      rec.end_point[keep], ref.lead_in_s, rec.commands)
    except Exception as exc:                        # noqa: BLE001 - a row, never a crash
        return {**row, 'status': 'error', 'reason': f'{type(exc).__name__}: {exc}'}
    status, reason = classify(metrics, rec.stats)
    row.update({'status': status, **({'reason': reason} if reason else {}),
                'simulated_s': ref.sim_time_s})
    for key in ('joint_max_abs_error_deg', 'joint_rms_error_deg', 'end_error_range_mm',
                'end_max_abs_error_mm'):
        row[key] = metrics[key]
        row[whole_run_key(key)] = metrics[whole_run_key(key)]
    row.update({k: int(rec.stats.get(k, 0)) for k in RETIMINGS})
    row['pressure_max_pa'] = metrics['pressure_max_pa']
    row['saturation_fraction'] = metrics['saturation_fraction']
    return row


def _lost_the_arm(stats: dict) -> str:
    """Why a run lost the arm by the plant's and the controller's counters, or ""."""
    rejected = sum(v for k, v in stats.items() if k.startswith('rejected_'))
    if stats.get('physics_instabilities', 0):
        return 'the physics diverged: MuJoCo reset the state'
    if rejected:
        return f'the controller rejected {rejected} joint states: out of range'
    return ''


def classify(metrics: dict, stats: dict):
    """(status, reason) of a run from its figures and the controller's and plant's counters."""
    worst = max(metrics['joint_max_abs_error_whole_run_deg'].values())
    lost = _lost_the_arm(stats)
    if lost:
        return 'diverged', lost
    if not math.isfinite(worst) or worst > DIVERGED_ERROR_DEG:
        return 'diverged', f'joint error reached {worst:.1f} deg (> {DIVERGED_ERROR_DEG:g})'
    retimed = {k: int(stats.get(k, 0)) for k in RETIMINGS if stats.get(k, 0)}
    if retimed:
        return 'recovered', 'the controller re-timed the reference: ' + ', '.join(
            f'{k} {v}' for k, v in retimed.items())
    return 'ok', ''


def _plant_config(plant: dict, name: str):
    from pma_sim.plant_file import parse_plant
    return parse_plant(plant, name)


# ------------------------------------------------------------------------------- scheduling
class SerialRunner:
    """
    The tasks one after the other in this process (--workers 0), each when it is waited for.

    A task's arguments that are tasks run first.
    """

    def submit(self, fn, *args):
        return _Deferred(fn, args)

    def wait(self, tasks, progress):
        values = []
        for task in tasks:
            values.append(task.result())
            progress.update(1)
        return values

    def close(self):
        pass


class _Deferred:
    def __init__(self, fn, args):
        self.fn, self.args, self.done, self.value = fn, args, False, None

    def result(self):
        if not self.done:
            self.value = self.fn(*(a.result() if isinstance(a, _Deferred) else a
                                   for a in self.args))
            self.done = True
        return self.value


class DaskRunner:
    """The tasks on a Dask cluster: LocalCluster on 127.0.0.1, or a scheduler's address."""

    def __init__(self, workers: int, scheduler: Optional[str]):
        import logging

        from dask.distributed import Client, LocalCluster
        if scheduler:
            self.cluster = None
            self.client = Client(scheduler, timeout='30s')
        else:
            self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                        host='127.0.0.1', dashboard_address=None,
                                        silence_logs=logging.ERROR)
            self.client = Client(self.cluster)

    def submit(self, fn, *args):
        return self.client.submit(fn, *args, pure=False)

    def wait(self, futures, progress):
        from dask.distributed import as_completed
        for _ in as_completed(futures):
            progress.update(1)
        return self.client.gather(futures)

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


class _Progress:
    """tqdm's bar on a terminal; a line every few tasks otherwise."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.done, self.enabled = total, 0, enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit='run', file=sys.stderr)

    def update(self, n: int):
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
        elif self.enabled and (self.done == self.total or self.done % 10 == 0):
            print(f'  sweep: {self.done}/{self.total} runs', file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_sweep(plants: Sequence, refs: Dict[str, Reference], scenarios: Sequence[str],
              controllers: Sequence[str], calibrate: bool, runner, progress=False,
              physics_rate_hz: float = 1000.0,
              controller_params: Optional[dict] = None) -> List[dict]:
    """
    Return one row per plant, in the given order.

    plants: (name, plant mapping) pairs; controller_params: over the controller's defaults in
    every run, the calibration run included (flat names).
    """
    cal_tasks, run_tasks = {}, []
    for name, plant in plants:
        cal = (runner.submit(calibrate_plant, plant, name, refs['calibration'],
                             physics_rate_hz, controller_params) if calibrate else None)
        cal_tasks[name] = cal
        for scenario in scenarios:
            for law in controllers:
                run_tasks.append((name, runner.submit(run_plant, plant, name, refs[scenario],
                                                      law, cal, physics_rate_hz,
                                                      controller_params)))
    bar = _Progress(len(run_tasks) + (len(plants) if calibrate else 0), progress)
    try:
        cals = runner.wait([c for c in cal_tasks.values() if c is not None], bar)
        results = runner.wait([t for _, t in run_tasks], bar)
    finally:
        bar.close()
    cal_by_name = dict(zip([n for n, c in cal_tasks.items() if c is not None], cals))
    rows = []
    for name, _ in plants:
        cal = cal_by_name.get(name)
        rows.append({'plant': name,
                     'calibration': 'none' if cal is None else cal['status'],
                     **({'calibration_simulated_s': cal['simulated_s']} if cal else {}),
                     **({'calibration_reason': cal['reason']} if cal and 'reason' in cal else {}),
                     **({'calibration_force_scale_per_hinge': cal['force_scale_per_hinge'],
                         'calibration_valves': cal['valves']}
                        if cal and cal['status'] == 'ok' else {}),
                     'runs': [r for (n, _), r in zip(run_tasks, results) if n == name]})
    return rows


# ------------------------------------------------------------------------------- aggregation
def _quantiles(values: List[float]) -> Dict[str, float]:
    return {label: float(np.percentile(values, q)) for label, q in QUANTILES}


def aggregate(rows: List[dict], scenarios, controllers) -> dict:
    """
    Aggregate the runs per scenario/law.

    Status counts and, over the runs with figures (whatever their status), the median, p90 and
    worst of every figure; how many plants met the paper's figures.
    """
    out = {}
    for scenario in scenarios:
        for law in controllers:
            runs = [r for row in rows for r in row['runs']
                    if r['scenario'] == scenario and r['controller'] == law]
            counts = {s: sum(r['status'] == s for r in runs) for s in STATUSES}
            agg = {'plants': len(runs), 'ok': counts['ok'], 'status': counts}
            figured = [r for r in runs if 'joint_max_abs_error_deg' in r]
            agg['with_figures'] = len(figured)
            if figured:
                for key in ('joint_max_abs_error_deg', 'joint_max_abs_error_whole_run_deg'):
                    names = list(figured[0][key])
                    per = {n: _quantiles([r[key][n] for r in figured]) for n in names}
                    agg[key] = {label: {n: per[n][label] for n in names}
                                for label, _ in QUANTILES}
                for key in ('end_max_abs_error_mm', 'end_max_abs_error_whole_run_mm'):
                    agg[key] = _quantiles([r[key] for r in figured])
                for key in ('end_error_range_mm', 'end_error_range_whole_run_mm'):
                    agg[key] = {'worst': {ax: [min(r[key][ax][0] for r in figured),
                                               max(r[key][ax][1] for r in figured)]
                                          for ax in 'xyz'}}
                agg['within_paper'] = sum(meets_paper(r) for r in figured)
            out[f'{scenario}/{law}'] = agg
    return out


# ---------------------------------------------------------------------------------- reports
def _f3(v) -> str:
    return f'{v:.3f}'


def markdown(result: dict) -> str:
    from .report import markdown_table
    agg = result['aggregate']
    lines = [f"# Sweep over `{result['family'] or 'the given plants'}`", '',
             f"{len(result['plants'])} plants (family seed {result['seed']}), calibration "
             f"`{result['calibration']}`, in process with the lockstep graph's semantics. "
             "'After the lead-in' is what the paper's figures compare with; 'whole run' is "
             "every sample from the first command, the start transient included. Figures are "
             "over every run that has them, whatever its status.", '']
    if result.get('controller_params'):
        given = sorted(result['controller_params'].items())
        lines += ['Controller parameters over the defaults (--controller-params): '
                  + ', '.join(f'`{k}: {v}`' for k, v in given), '']
    lines += ['## Status', '']
    rows = [[key, str(a['plants']), *(str(a['status'][s]) for s in STATUSES),
             str(a.get('within_paper', 0))] for key, a in agg.items()]
    lines += [markdown_table(['scenario/law', 'plants', *STATUSES, 'within the paper'], rows), '']
    for key, a in agg.items():
        if not a.get('with_figures'):
            continue
        scenario, law = key.split('/')
        lines += [f'## {key}', '']
        if scenario == 'joint_sine':
            bar = paper_joint_bar(law)
            m, w = a['joint_max_abs_error_deg'], a['joint_max_abs_error_whole_run_deg']
            rows = [[n, _f3(m['median'][n]), _f3(m['p90'][n]), _f3(m['worst'][n]),
                     _f3(w['median'][n]), _f3(w['worst'][n]), _f3(bar[n])] for n in bar]
            lines += ['Max |e| per joint (deg)', '',
                      markdown_table(['joint', 'median', 'p90', 'worst', 'whole run median',
                                      'whole run worst', 'paper'], rows), '']
        else:
            paper = PAPER['circle'][paper_circle_key(law)]
            rng, whole = a['end_error_range_mm']['worst'], a['end_error_range_whole_run_mm']
            rows = [[ax, f'{rng[ax][0]:.3f} .. {rng[ax][1]:.3f}',
                     f"{whole['worst'][ax][0]:.3f} .. {whole['worst'][ax][1]:.3f}",
                     f'{paper[ax][0]:.3f} .. {paper[ax][1]:.3f}'] for ax in 'xyz']
            lines += ['End-point error range over every plant (mm)', '',
                      markdown_table(['axis', 'worst plant', 'whole run, worst plant',
                                      f"paper ({paper_circle_key(law).replace('_', ' ')})"],
                                     rows), '']
        e, ew = a['end_max_abs_error_mm'], a['end_max_abs_error_whole_run_mm']
        lines += [f"End-point max |e| (mm): median {e['median']:.3f}, p90 {e['p90']:.3f}, worst "
                  f"{e['worst']:.3f}; whole run: median {ew['median']:.3f}, worst "
                  f"{ew['worst']:.3f}", '']
    lines += ['## Plants', '']
    rows = []
    for row in result['plants']:
        cells = [row['plant'], row['calibration']]
        for r in row['runs']:
            worst = (max(r['joint_max_abs_error_deg'].values())
                     if 'joint_max_abs_error_deg' in r else float('nan'))
            cells.append(f"{r['scenario']}/{r['controller']}: {r['status']}"
                         + ('' if math.isnan(worst) else f' ({worst:.3f} deg)'))
        rows.append([cells[0], cells[1], '; '.join(cells[2:])])
    lines += [markdown_table(['plant', 'calibration', 'runs (status, worst joint max |e| after '
                                                      'the lead-in)'], rows), '']
    reasons = []
    for row in result['plants']:
        if row.get('calibration_reason'):       # its runs were refused for it (run_plant)
            reasons.append(f"- {row['plant']}: calibration {row['calibration']} (so are its "
                           f"runs): {row['calibration_reason']}")
            continue
        reasons += [f"- {row['plant']} {r['scenario']}/{r['controller']}: {r['status']}: "
                    f"{r['reason']}" for r in row['runs'] if r.get('reason')]
    if reasons:
        lines += ['## Why not ok', ''] + reasons + ['']
    return '\n'.join(lines)


def plot(result: dict, path: str) -> Optional[str]:
    """
    Plot the sweep's max |e| against the paper's figures.

    Per joint, the joint sine's max |e| over the plants (one column per law) against the
    paper's figure; and the circle's end-point max |e| per law.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    runs = [r for row in result['plants'] for r in row['runs']
            if 'joint_max_abs_error_deg' in r]
    if not runs:
        return None
    joints = list(paper_joint_bar('fuzzy'))
    fig, axes = plt.subplots(1, 7, figsize=(18, 4.2), gridspec_kw={'width_ratios': [1] * 7})
    colours = {'ctc': 'tab:orange', 'fuzzy': 'tab:blue'}
    for j, name in enumerate(joints):
        ax = axes[j]
        for i, law in enumerate(CONTROLLERS):
            vals = [r['joint_max_abs_error_deg'][name] for r in runs
                    if r['scenario'] == 'joint_sine' and r['controller'] == law]
            if vals:
                x = i + 0.08 * np.linspace(-1, 1, len(vals))
                ax.plot(x, vals, 'o', ms=4, alpha=0.7, color=colours[law])
            ax.hlines(paper_joint_bar(law)[name], i - 0.3, i + 0.3, colors=colours[law],
                      linestyles='--', lw=1.5)
        ax.set_xticks(range(len(CONTROLLERS)), CONTROLLERS)
        ax.set_xlim(-0.5, len(CONTROLLERS) - 0.5)
        ax.set_title(name, fontsize=10)
        ax.set_yscale('log')
        if j == 0:
            ax.set_ylabel('joint sine max |e| after the lead-in (deg)\n(dashed: the paper)')
    ax = axes[6]
    for i, law in enumerate(CONTROLLERS):
        vals = [r['end_max_abs_error_mm'] for r in runs
                if r['scenario'] == 'circle' and r['controller'] == law]
        if vals:
            ax.plot(i + 0.08 * np.linspace(-1, 1, len(vals)), vals, 'o', ms=4, alpha=0.7,
                    color=colours[law])
    ax.set_xticks(range(len(CONTROLLERS)), CONTROLLERS)
    ax.set_xlim(-0.5, len(CONTROLLERS) - 0.5)
    ax.set_title('circle end max |e| (mm)', fontsize=10)
    fig.suptitle(f"{len(result['plants'])} plants of {result['family'] or 'the given plants'}: "
                 "one dot per plant")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------- main
def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='pma-sweep', description=__doc__.strip().splitlines()[0])
    p.add_argument('--family', default=None, help='plant family file (YAML)')
    p.add_argument('--plants', type=int, default=20, help='plants drawn from the family')
    p.add_argument('--seed', type=int, default=0, help='seed of the first plant drawn')
    p.add_argument('--plant', action='append', default=[], metavar='FILE',
                   help='a plant file to sweep too (repeatable)')
    p.add_argument('--scenario', choices=SCENARIOS + ('all',), default='all')
    p.add_argument('--controller', choices=CONTROLLERS + ('all',), default='all')
    p.add_argument('--calibration', choices=('run', 'none'), default='run')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                   help='local worker processes (0: every run in this process, one after the '
                        'other); ignored with --scheduler')
    p.add_argument('--scheduler', default=None,
                   help='address of a Dask scheduler (tcp://host:8786) whose workers run the '
                        'tasks; default: a local cluster on 127.0.0.1')
    p.add_argument('--out', required=True, help='output directory')
    p.add_argument('--duration-s', type=float, default=None,
                   help="steady part of each run after the lead-in (s); default: the "
                        "experiment's")
    p.add_argument('--calibration-duration-s', type=float, default=None,
                   help="steady part of the calibration's excitation run (s)")
    p.add_argument('--controller-params', default=None, metavar='FILE',
                   help='controller parameters (a ROS parameters file, controller: '
                   'ros__parameters:) over the defaults in every run, the calibration run '
                   "included; a calibration's own values come on top")
    p.add_argument('--quiet', action='store_true', help='no progress display')
    return p


def _plan_references(args, model, out: str, scenarios, calibrate: bool) -> Dict[str, Reference]:
    """Plan every scenario once (the experiment's settings), as the planner would publish it."""
    from pma_planner.config import load_config
    from pma_planner.output import read_csv

    from .experiment import CALIBRATION_RUN, ExperimentError, plan_run, planner_settings
    plans = {s: planner_settings(_experiment_args(args), s) for s in scenarios}
    if calibrate:
        duration = (args.calibration_duration_s if args.calibration_duration_s is not None
                    else CALIBRATION_RUN['duration_s'])
        plans['calibration'] = load_config().with_(
            **{**CALIBRATION_RUN, 'duration_s': duration}).validate()
    refs = {}
    for name, cfg in plans.items():
        try:
            result, csv, sim_time = plan_run(cfg, model, out, name)
        except ExperimentError as exc:
            raise SweepError(str(exc)) from None
        t, q, qd, qdd = read_csv(csv, list(model.joint_names))
        refs[name] = Reference(name if name != 'calibration' else 'excitation', t, q, qd, qdd,
                               float(result.steady_start_s), sim_time)
    return refs


def _experiment_args(args):
    return argparse.Namespace(duration_s=args.duration_s, circle_radius_mm=None, period_s=None,
                              amplitude_deg=None, method=None)


def _plants(args, out: str) -> List[tuple]:
    """(file name, plant mapping) of every plant: the family's draws, then the given files."""
    from pma_sim.plant_file import load_plant, PlantFileError
    plants = []
    if args.family:
        from pma_sim.family import FamilyError, load_family, sample_plant, write_plant
        try:
            family = load_family(args.family)
            for i in range(args.plants):
                seed = args.seed + i
                plant = sample_plant(family, seed)
                name = f'plant_{i:03d}.yaml'
                write_plant(plant, os.path.join(out, name),
                            f'sampled by pma-sweep from {os.path.basename(args.family)}, '
                            f'seed {seed}')
                plants.append((name, plant))
        except (FamilyError, OSError) as exc:
            raise SweepError(f'family: {exc}') from None
    for path in args.plant:
        try:
            load_plant(path)                        # every problem named before any run
            with open(path, encoding='utf-8') as f:
                plants.append((os.path.basename(path), yaml.safe_load(f) or {}))
        except (PlantFileError, OSError) as exc:
            raise SweepError(f'plant file: {exc}') from None
    if not plants:
        raise SweepError('no plants: give --family (with --plants N >= 1) or --plant FILE')
    return plants


def sweep_main(args) -> dict:
    from .experiment import ExperimentError, prepare_out_dir
    from .inprocess import shoulder
    if args.plants < 0 or args.workers < 0:
        raise SweepError('--plants and --workers must be >= 0')
    controller_params = {}
    if args.controller_params:
        from .calibrate import CalibrationInputError, load_controller_params
        try:
            controller_params = load_controller_params(args.controller_params)
        except CalibrationInputError as exc:
            raise SweepError(str(exc)) from None
        if 'law' in controller_params:
            raise SweepError(f'{args.controller_params}: law is chosen by --controller, not by '
                             'the controller parameters')
    try:
        out = prepare_out_dir(args.out)
    except ExperimentError as exc:
        raise SweepError(str(exc)) from None
    started = time.monotonic()
    plants = _plants(args, out)
    scenarios = SCENARIOS if args.scenario == 'all' else (args.scenario,)
    controllers = CONTROLLERS if args.controller == 'all' else (args.controller,)
    calibrate = args.calibration == 'run'
    refs = _plan_references(args, shoulder(), out, scenarios, calibrate)
    planned = time.monotonic()
    runner = (SerialRunner() if args.workers == 0 and not args.scheduler
              else DaskRunner(args.workers, args.scheduler))
    try:
        rows = run_sweep(plants, refs, scenarios, controllers, calibrate, runner,
                         progress=not args.quiet, controller_params=controller_params)
    finally:
        runner.close()
    result = {'family': os.path.basename(args.family) if args.family else None,
              'seed': args.seed, 'calibration': args.calibration,
              'controller_params': controller_params,
              'scenarios': list(scenarios), 'controllers': list(controllers),
              'plants': rows, 'aggregate': aggregate(rows, scenarios, controllers)}
    with open(os.path.join(out, 'sweep.json'), 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=1)
    with open(os.path.join(out, 'sweep.md'), 'w', encoding='utf-8') as f:
        f.write(markdown(result))
    plot(result, os.path.join(out, 'sweep.png'))
    done = time.monotonic()
    simulated = sum(row.get('calibration_simulated_s', 0.0)
                    + sum(r['simulated_s'] for r in row['runs']) for row in rows)
    timing = {'wall_time_s': done - started, 'planning_s': planned - started,
              'runs_s': done - planned, 'simulated_s': simulated,
              'workers': 0 if isinstance(runner, SerialRunner) else args.workers,
              'real_time_factor': simulated / max(done - planned, 1e-9)}
    with open(os.path.join(out, 'sweep_timing.json'), 'w', encoding='utf-8') as f:
        json.dump(timing, f, indent=1)
    result['timing'] = timing
    return result


def summary_table(result: dict) -> str:
    """
    Return the console's aggregate.

    Status counts and the worst and median figures against the paper's.
    """
    from .report import markdown_table
    rows = []
    for key, a in result['aggregate'].items():
        scenario, law = key.split('/')
        statuses = ', '.join(f'{s} {n}' for s, n in a['status'].items() if n)
        if not a.get('with_figures'):
            rows.append([key, statuses, '-', '-', '-'])
        elif scenario == 'joint_sine':
            bar = paper_joint_bar(law)
            med = a['joint_max_abs_error_deg']['median']
            worst = a['joint_max_abs_error_deg']['worst']
            rows.append([key, statuses, ', '.join(_f3(med[n]) for n in bar),
                         ', '.join(_f3(worst[n]) for n in bar),
                         ', '.join(_f3(v) for v in bar.values())])
        else:
            w = a['end_error_range_mm']['worst']
            paper = PAPER['circle'][paper_circle_key(law)]
            rows.append([key, statuses, f"end max |e| {a['end_max_abs_error_mm']['median']:.3f} "
                         "mm", ' '.join(f'{ax} {w[ax][0]:.2f}..{w[ax][1]:.2f}' for ax in 'xyz'),
                         ' '.join(f'{ax} {paper[ax][0]:.2f}..{paper[ax][1]:.2f}'
                                  for ax in 'xyz')])
    return markdown_table(['scenario/law', 'status', 'median (after the lead-in)',
                           'worst plant (after the lead-in)', 'paper'], rows)


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        result = sweep_main(args)
    except SweepError as exc:
        print(f'pma-sweep: error: {exc}', file=sys.stderr)
        return 2
    print(summary_table(result))
    t = result['timing']
    print(f"\nsweep: {os.path.join(os.path.abspath(args.out), 'sweep.md')}")
    print(f"wall time {t['wall_time_s']:.1f} s (planning {t['planning_s']:.1f} s, runs "
          f"{t['runs_s']:.1f} s: {t['simulated_s']:.0f} s simulated, {t['real_time_factor']:.1f}x "
          "real time)")
    return 0


if __name__ == '__main__':
    sys.exit(main())
