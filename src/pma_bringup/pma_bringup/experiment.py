"""
pma-experiment: the paper's experiments end to end, on the simulator in lockstep.

First, unless --calibration says otherwise, the rig calibration: the planner's excitation run
through the same graph, recorded, and pma-calibrate's fit of its bag (each hinge's muscle force
scale and each ball joint's friction, from the measured joint states and pressures), written to
calibration.yaml and given to the controller of every run after it. Then for each scenario:
plan once (the planner's core, the same settings the planner node gets), then for each
controller: launch sim.launch.yaml in lockstep on the given plant with a per-run parameters
file, record a bag, stop; compute every metric from the bag alone (ground truth against the
recorded reference), write results.json, report.md and figures.
"""

import argparse
import json
import os
import shutil
import sys
import tempfile
import threading
import time
from typing import Dict, List, Optional

import numpy as np
from pma_description import ShoulderModel
from pma_description.isolation import isolated_env
from pma_description.topic_names import (
    DIAGNOSTICS,
    GROUND_TRUTH_END_POINT,
    GROUND_TRUTH_JOINT_STATES,
    JOINT_STATES,
    JOINT_TORQUE_COMMAND,
    PRESSURE,
    PRESSURE_COMMAND,
    recorded,
    REFERENCE_TRAJECTORY,
    TENSION_COMMAND,
)
import yaml

from .bag_series import read_run
from .metrics import tracking_metrics
from .report import (
    COMPARISON_HEADER,
    comparison_rows,
    markdown_table,
    plot_circle_run,
    plot_joint_run,
    write_report,
)

SCENARIOS = ('joint_sine', 'circle')
RECORDED_TOPICS = tuple(map(recorded, (
    REFERENCE_TRAJECTORY, JOINT_STATES, GROUND_TRUTH_JOINT_STATES, GROUND_TRUTH_END_POINT,
    PRESSURE_COMMAND, PRESSURE, TENSION_COMMAND, JOINT_TORQUE_COMMAND, DIAGNOSTICS)))
CONTROLLERS = ('ctc', 'fuzzy')
#: the calibration run: the excitation of every beta and gamma joint (pma_planner), peak 6 deg
CALIBRATION_RUN = {'scenario': 'excitation', 'amplitude_rad': float(np.deg2rad(6.0)),
                   'frequency_hz': 0.25, 'duration_s': 12.0}
CALIBRATION_LAW = 'fuzzy'
#: The calibration run's controller settings over the defaults. It needs motion and pressures,
#: not tracking: no recovery (beyond 20 deg, the stops; its re-timings held the family's arms on
#: their stops, and cost the benchmark plant's fit), and the co-contraction swing that tells
#: the muscles of a hinge apart (pma-calibrate --per-muscle).
CALIBRATION_CONTROLLER = {'approach.recover_error_rad': 0.35, 'excitation.co_contraction': 0.5}


class ExperimentError(RuntimeError):
    pass


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='pma-experiment', description=__doc__.strip().splitlines()[0])
    p.add_argument('--scenario', choices=SCENARIOS + ('all',), default='all')
    p.add_argument('--controller', choices=CONTROLLERS + ('all',), default='all')
    p.add_argument('--plant', default=None,
                   help="plant file (YAML); default: pma_bringup's config/plant_benchmark.yaml")
    p.add_argument('--out', required=True, help='output directory')
    p.add_argument('--duration-s', type=float, default=None,
                   help='steady part of each run after the lead-in (s); default: one circle '
                        'period / three joint-sine periods (12 s)')
    p.add_argument('--circle-radius-mm', type=float, default=None)
    p.add_argument('--period-s', type=float, default=None, help='circle period (s)')
    p.add_argument('--amplitude-deg', type=float, default=None, help='joint-sine amplitude')
    p.add_argument('--method', choices=('ga', 'dls'), default=None,
                   help="inverse kinematics of the circle (default: the planner's, ga)")
    p.add_argument('--calibration', default='run',
                   help="run: calibrate the controller on the plant first (an excitation run "
                        "and pma-calibrate's fit; default); none: the uncalibrated laws; or "
                        "a calibration file pma-calibrate wrote")
    p.add_argument('--calibration-duration-s', type=float,
                   default=CALIBRATION_RUN['duration_s'],
                   help="steady part of the calibration's excitation run (s)")
    p.add_argument('--timeout-s', type=float, default=600.0,
                   help='wall-clock limit of one run')
    p.add_argument('--quiet', action='store_true', help='no progress display')
    p.add_argument('--verbose', action='store_true',
                   help="echo the nodes' output (always in OUT/logs/<run>/)")
    return p


def _share(pkg: str) -> str:
    from ament_index_python.packages import get_package_share_directory
    return get_package_share_directory(pkg)


def prepare_out_dir(path: str) -> str:
    path = os.path.abspath(path)
    try:
        os.makedirs(path, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix='.write_test_'):
            pass
    except OSError as exc:
        raise ExperimentError(f'output directory {path} is not writable: {exc}') from None
    free = shutil.disk_usage(path).free
    if free < 200 * 2 ** 20:
        raise ExperimentError(f'output directory {path}: only {free / 2 ** 20:.0f} MiB free, '
                              'need at least 200 MiB for the bags')
    return path


def planner_settings(args, scenario: str) -> Dict[str, object]:
    """Return the planner settings of a run: its defaults (config/planner.yaml) plus the CLI's."""
    from pma_planner.config import load_config
    over: Dict[str, object] = {'scenario': scenario}
    if args.duration_s is not None:
        over['duration_s'] = float(args.duration_s)
    if args.circle_radius_mm is not None:
        over['circle_radius_m'] = args.circle_radius_mm * 1e-3
    if args.period_s is not None:
        over['period_s'] = float(args.period_s)
        if args.duration_s is None and scenario == 'circle':
            over['duration_s'] = float(args.period_s)
    if args.amplitude_deg is not None:
        over['amplitude_rad'] = float(np.deg2rad(args.amplitude_deg))
    if args.method is not None:
        over['method'] = args.method
    cfg = load_config().with_(**over).validate()
    return cfg


class Progress:
    """A one-line progress display fed by the simulator's /clock (in its own DDS context)."""

    def __init__(self, domain_id: int, label: str, total_s: float, enabled: bool):
        self.label, self.total, self.enabled = label, total_s, enabled
        self.sim_time = 0.0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(domain_id,), daemon=True)

    def start(self):
        if self.enabled:
            self._thread.start()
        return self

    def _run(self, domain_id: int):
        # This node joins the run's graph from the script's own process: on loopback like the
        # graph's nodes, unless the caller chose a discovery range (docs/faults.md).
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        from pma_ros.topics import CLOCK, subscription_qos
        import rclpy
        from rosgraph_msgs.msg import Clock
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        node = rclpy.create_node('experiment_progress', context=ctx)
        node.create_subscription(Clock, CLOCK, self._on_clock, subscription_qos(CLOCK))
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        t0, last = time.monotonic(), 0.0
        tty = sys.stderr.isatty()
        end = '\r' if tty else '\n'
        while not self._stop.is_set():
            ex.spin_once(timeout_sec=0.1)
            now = time.monotonic()
            if now - last > (0.5 if tty else 5.0):
                last = now
                frac = min(self.sim_time / self.total, 1.0) if self.total > 0 else 0.0
                bar = '#' * int(30 * frac)
                rate = self.sim_time / max(now - t0, 1e-9)
                sys.stderr.write(f'  {self.label:<18} [{bar:<30}] {self.sim_time:5.1f}/'
                                 f'{self.total:.1f} s sim ({rate:.1f}x real time){end}')
                sys.stderr.flush()
        node.destroy_node()
        ex.shutdown()
        ctx.try_shutdown()

    def _on_clock(self, msg):
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec

    def stop(self):
        if self.enabled and self._thread.is_alive():
            self._stop.set()
            self._thread.join(timeout=5)
            sys.stderr.write('\n')


def write_run_params(path: str, cfg, law: str, plant: str, sim_time_s: float,
                     trajectory_csv: str, controller: Optional[dict] = None) -> str:
    """
    Write the per-run parameters file.

    controller: more controller parameters (flat names, e.g. a calibration's).
    """
    from .calibrate import nest
    planner = {k: getattr(cfg, k) for k in cfg.__dataclass_fields__}
    planner['trajectory_file'] = trajectory_csv
    data = {
        'planner': {'ros__parameters': planner},
        'controller': {'ros__parameters': {'law': law, **nest(controller or {})}},
        'mujoco_sim': {'ros__parameters': {'plant_file': plant, 'max_sim_time_s': sim_time_s}},
        # What the metrics and a later look need; the simulator builds no topic nobody hears.
        'recorder': {'ros__parameters': {'topics': list(RECORDED_TOPICS)}},
    }
    with open(path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return path


def run_graph(out_dir: str, name: str, params_file: str, sim_time_s: float, timeout_s: float,
              quiet: bool, verbose: bool = False) -> str:
    """Launch sim.launch.yaml for one run; returns the bag directory."""
    from .launch_runner import LaunchRunner
    bag = os.path.join(out_dir, name)
    if os.path.exists(bag):
        shutil.rmtree(bag)
    env = isolated_env()
    domain = int(env['ROS_DOMAIN_ID'])
    log_dir = os.path.join(out_dir, 'logs', name)
    os.makedirs(log_dir, exist_ok=True)
    runner = LaunchRunner('sim.launch.yaml', {'bag': bag, 'overrides': params_file},
                          package='pma_bringup', env=env, log_dir=log_dir,
                          echo=None if verbose else (lambda line: None))
    progress = Progress(domain, name, sim_time_s, not quiet).start()
    try:
        code = runner.run(timeout=timeout_s)
    finally:
        progress.stop()
    if runner.timed_out:
        raise ExperimentError(f'run {name} did not finish within {timeout_s:.0f} s (logs: '
                              f'{log_dir})')
    if code != 0:
        died = ', '.join(str(f) for f in runner.failures) or f'exit code {code}'
        raise ExperimentError(f'run {name} failed: {died} (logs: {log_dir})')
    return bag


def retimings(diagnostics: dict) -> dict:
    """How often the controller re-timed its reference, from its last diagnostics values."""
    ctrl = diagnostics.get('pma_control/controller', {})
    return {k: int(ctrl.get(k, 0)) for k in ('approaches', 'recoveries', 'start_waits')}


def evaluate(bag: str, model: ShoulderModel, lead_in_s: float) -> (dict, dict):
    """Metrics and plotted series of one run, from its bag alone."""
    from pma_control.reference import trajectory_from_points
    s = read_run(bag, model.muscle_names, list(model.joint_names))
    ref = s.reference
    traj = trajectory_from_points(
        ref.joint_names,
        [(p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec, p.positions, p.velocities,
          p.accelerations) for p in ref.points], list(model.joint_names))
    if len(s.t_cmd) == 0:
        raise ExperimentError(f'{bag}: no pressure commands recorded')
    t0 = float(s.t_cmd[0])          # lockstep: the controller's first step starts the reference
    if len(s.t_truth) and t0 > float(s.t_truth[0]) + 0.01:
        # lockstep answers the first state (t = 0): a later first command is a recorder that
        # joined late, and the reference's start is not in the bag
        raise ExperimentError(f'{bag}: the first pressure command recorded is at {t0:.3f} s, '
                              f'the first state at {float(s.t_truth[0]):.3f} s: the recorder '
                              'missed the start of the run')
    # ... unless the controller re-timed it (an approach to its start, a recovery): then the
    # reference's times are not the run's, and no figure may be computed from them.
    retimed = retimings(s.diagnostics)
    if any(retimed.values()):
        raise ExperimentError(f'{bag}: the controller re-timed the reference ({retimed}): the '
                              'arm was not at the reference (diagnostics of the run)')
    # Ground-truth joints and end point are published with the same stamp each step: pair them
    # by stamp, so a sample missing from the bag is skipped, never paired with another time.
    end_by_stamp = {round(tt * 1e9): p for tt, p in zip(s.t_end, s.p_end)}
    keep = [i for i, tt in enumerate(s.t_truth)
            if t0 <= tt <= t0 + traj.duration and round(tt * 1e9) in end_by_stamp]
    t = s.t_truth[keep] - t0
    p_act = np.array([end_by_stamp[round(tt * 1e9)] for tt in s.t_truth[keep]])
    # Samples the run should have (one per control step) that the bag does not hold.
    steps = np.diff(np.unique(np.round(s.t_truth * 1e9)))
    period = float(np.median(steps)) * 1e-9 if steps.size else 0.0
    expected = int(round(traj.duration / period)) + 1 if period > 0 else len(keep)
    metrics, series = tracking_metrics(model, traj, t, s.q_truth[keep], p_act, lead_in_s,
                                       s.pressures)
    metrics['samples_missing'] = max(0, expected - len(keep))
    return metrics, series


def analysis_notes(model: ShoulderModel, plant, runs: List[dict],
                   calibration: Optional[dict] = None) -> List[str]:
    """
    Return the notes on what bounds the joint errors on this plant.

    The valve lag caps the loop's bandwidth, so a torque the model does not know (Coulomb
    friction, the plant's heavier links and weaker muscles) leaves an error of about
    d / (M_jj kp_j) on a joint of inertia M_jj, unless a calibration tells the controller what
    it is.
    """
    from pma_description.paths import package_file
    import yaml as _yaml
    with open(package_file('pma_control', 'config', 'controller.yaml'), encoding='utf-8') as f:
        ctl = _yaml.safe_load(f)['controller']['ros__parameters']
    kp = np.asarray(ctl['kp'], dtype=float)
    m_diag = np.diag(model.mass_matrix(np.zeros(6)))
    fc = float(plant.joint_coulomb_friction)
    floor = np.rad2deg(fc / (m_diag * kp))
    notes = [
        "The paper's gains (Kp = 3750, Kd = 35) diverge behind the benchmark plant's 30 ms + 5 ms "
        "valves (pma_control test_closed_loop.py). Both controllers here cancel the valves' lag "
        "with a lead filter on the pressure commands, run Kp = %g, Kd = %g (the largest "
        "bandwidth with 30 deg phase margin behind what the filter leaves) and add integral "
        "action (ki = %g) against the plant's heavier links and weaker muscles."
        % (kp[0], ctl['kd'][0], ctl['ki'][0]),
        'Uncalibrated, Coulomb friction alone (%g N m on every joint axis) leaves an error of '
        'the scale F_c / (M_jj Kp) at that bandwidth without integral action, at home: ' % fc
        + ', '.join(f'{n} {v:.2f} deg' for n, v in zip(model.joint_names, floor))
        + ". The x joints (twist of the scapula and of the humerus about the arm) have inertias "
        "of %.4f and %.5f kg m^2, several times below the y and z joints', so the same friction "
        "costs them several times the error; the integral action removes the steady part, not "
        "the part that flips at every velocity reversal. Uncalibrated, the joint sine's fuzzy "
        "figures miss the paper's on scapula x and y and humerus x (pma_bringup "
        "test_paper_bar.py); the paper simulated neither friction nor valves."
        % (m_diag[0], m_diag[3]),
    ]
    if calibration and 'force_scale_per_hinge' in calibration:
        k = calibration['force_scale_per_hinge']
        c, b = calibration['friction.coulomb_nm'], calibration['friction.viscous_nm_s_rad']
        s = float(plant.mass_scale)
        notes.append(
            "Calibration (the excitation run, pma-calibrate): muscle force scale %.3f (scapula) "
            "and %.3f (humerus); Coulomb friction %.4f and %.4f N m, viscous %.4f and %.4f "
            "N m s/rad (scapula, humerus ball joint). The plant file has muscles x %g and links "
            "x %g, friction %g N m and %g N m s/rad: in the model's units (a torque the model's "
            "dynamics asks for) that is a force scale of %.3f and friction of %.4f and %.4f. "
            "Every run after it cancels that friction at the reference velocity qd_d + %g e and "
            "divides each muscle's tension by its scale."
            % (k[0], k[1], c[0], c[3], b[0], b[3], plant.pma_force_scale, s, fc,
               plant.joint_viscous_friction, plant.pma_force_scale / s, fc / s,
               plant.joint_viscous_friction / s, ctl['friction']['reference_gain']))
    elif calibration:
        notes.append(f"Calibration from {calibration.get('file')} given to every run.")
    else:
        notes.append("Uncalibrated runs (--calibration none): the paper's laws with the lag "
                     "compensation and integral action only.")
    by = {(r['scenario'], r['controller']): r for r in runs}
    if ('joint_sine', 'ctc') in by and ('joint_sine', 'fuzzy') in by:
        a = by[('joint_sine', 'ctc')]['joint_rms_error_deg']
        b = by[('joint_sine', 'fuzzy')]['joint_rms_error_deg']
        better = [n for n in a if b[n] < a[n]]
        am = by[('joint_sine', 'ctc')]['joint_max_abs_error_deg']
        bm = by[('joint_sine', 'fuzzy')]['joint_max_abs_error_deg']
        worse = [n for n in am if bm[n] > am[n]]
        gap = max([bm[n] - am[n] for n in worse], default=0.0)
        notes.append(
            "Fuzzy against computed torque on the joint sines: fuzzy's RMS error is lower on "
            f"{len(better)} of 6 joints ({', '.join(better) or 'none'}); its max error is "
            + (f"higher on {len(worse)} ({', '.join(worse)}), by at most {gap:.3f} deg, so on "
               "those figures fuzzy does not beat computed torque here. " if worse else
               'lower or equal on every joint. ')
            + "The fuzzy tuning moves "
            "Kp and Kd by at most 30 % (more would break the phase margin the valve lag leaves), "
            "so on this plant it refines computed torque rather than beating it by the paper's "
            "margins; the paper's computed torque had no lag compensation, no integral action "
            "and no calibration, which is where its larger errors came from.")
    return notes


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _main(args)
    except ExperimentError as exc:
        print(f'pma-experiment: error: {exc}', file=sys.stderr)
        return 2


def plan_run(cfg, model: ShoulderModel, out: str, name: str):
    """Plan one scenario into OUT/plan_<name>/; returns (plan, trajectory CSV, simulated time)."""
    from pma_planner.output import write_csv, write_outputs
    from pma_planner.plan import plan, PlanningError
    print(f"planning {name} ({cfg.method if cfg.scenario == 'circle' else 'analytic'})...",
          flush=True)
    try:
        result = plan(cfg, model)
    except PlanningError as exc:
        raise ExperimentError(f'planning {name}: {exc}') from None
    plan_dir = os.path.join(out, f'plan_{name}')
    os.makedirs(plan_dir, exist_ok=True)
    write_outputs(result, plan_dir)
    csv = write_csv(result, os.path.join(plan_dir, 'trajectory.csv'))
    return result, csv, float(result.t[-1]) + 0.2   # the reference, then a short hold at its end


def calibration_params(args, out: str, plant: str, model: ShoulderModel):
    """Return (controller parameters, summary for results.json) of --calibration."""
    from pma_control.calibration import CalibrationError
    from pma_planner.config import load_config

    from .calibrate import (
        calibrate_bag,
        CalibrationInputError,
        format_calibration,
        load_calibration_params,
        write_calibration,
    )
    if args.calibration == 'none':
        return {}, None
    if args.calibration != 'run':
        try:
            flat = load_calibration_params(args.calibration, model.n_muscles)
            return flat, {'file': os.path.abspath(args.calibration)}
        except CalibrationInputError as exc:
            raise ExperimentError(str(exc)) from None
    try:
        cfg = load_config().with_(**{**CALIBRATION_RUN,
                                     'duration_s': args.calibration_duration_s}).validate()
    except ValueError as exc:
        raise ExperimentError(f'calibration run: {exc}') from None
    _, csv, sim_time = plan_run(cfg, model, out, 'calibration')
    params = write_run_params(os.path.join(out, 'calibration_run_params.yaml'), cfg,
                              CALIBRATION_LAW, plant, sim_time, csv, CALIBRATION_CONTROLLER)
    print(f'running calibration ({sim_time:.1f} s simulated, lockstep)', flush=True)
    bag = run_graph(out, 'calibration', params, sim_time, args.timeout_s, args.quiet,
                    args.verbose)
    try:
        cal = calibrate_bag(bag, model, per_muscle=True)
    except (CalibrationError, CalibrationInputError) as exc:
        raise ExperimentError(f'calibration: {exc}') from None
    write_calibration(os.path.join(out, 'calibration.yaml'), cal, 'the bag calibration/')
    print(format_calibration(cal, model.joint_names), flush=True)
    return cal.controller_params(), {**cal.summary(), 'bag': 'calibration',
                                     'file': 'calibration.yaml', 'law': CALIBRATION_LAW,
                                     'controller': dict(CALIBRATION_CONTROLLER),
                                     'reference': {**CALIBRATION_RUN,
                                                   'duration_s': cfg.duration_s}}


def _main(args) -> int:
    from pma_sim.plant_file import load_plant

    out = prepare_out_dir(args.out)
    plant = os.path.abspath(args.plant or os.path.join(_share('pma_bringup'), 'config',
                                                       'plant_benchmark.yaml'))
    try:
        plant_cfg = load_plant(plant)
    except (OSError, ValueError) as exc:
        raise ExperimentError(f'plant file: {exc}') from None
    scenarios = SCENARIOS if args.scenario == 'all' else (args.scenario,)
    controllers = CONTROLLERS if args.controller == 'all' else (args.controller,)
    model = ShoulderModel.load()
    runs: List[dict] = []
    started = time.monotonic()
    calibrated, calibration = calibration_params(args, out, plant, model)
    for scenario in scenarios:
        cfg = planner_settings(args, scenario)
        result, csv, sim_time = plan_run(cfg, model, out, scenario)
        print(result.error_table(), flush=True)
        for law in controllers:
            name = f'{scenario}_{law}'
            params = write_run_params(os.path.join(out, f'{name}_params.yaml'), cfg, law,
                                      plant, sim_time, csv, calibrated)
            print(f'running {name} ({sim_time:.1f} s simulated, lockstep)', flush=True)
            bag = run_graph(out, name, params, sim_time, args.timeout_s, args.quiet,
                            args.verbose)
            metrics, series = evaluate(bag, model, result.steady_start_s)
            fig = f'{name}.png'
            if scenario == 'joint_sine':
                plot_joint_run(os.path.join(out, fig), f'{scenario} / {law}', series,
                               model.joint_names)
            else:
                plot_circle_run(os.path.join(out, fig), f'{scenario} / {law}', series)
            runs.append({'scenario': scenario, 'controller': law,
                         'plant': os.path.basename(plant),
                         'duration_s': float(series['t'][-1]) if len(series['t']) else 0.0,
                         'bag': name, **metrics, 'figure': fig,
                         'calibrated': bool(calibrated),
                         'planning': result.summary()})
    results = {'runs': runs, 'calibration': calibration,
               'wall_time_s': time.monotonic() - started}
    with open(os.path.join(out, 'results.json'), 'w', encoding='utf-8') as f:
        json.dump(results, f, indent=2)
    report = write_report(out, results, notes=analysis_notes(model, plant_cfg, runs, calibration))
    print()
    print(markdown_table(COMPARISON_HEADER, comparison_rows(runs)))
    print(f"\nresults: {os.path.join(out, 'results.json')}\nreport:  {report}")
    print(f"wall time: {results['wall_time_s']:.1f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
