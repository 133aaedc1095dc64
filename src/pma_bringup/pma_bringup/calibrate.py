"""
pma-calibrate: the controller's rig calibration from a recorded run (a rosbag2 bag).

    pma-calibrate BAG [--out calibration.yaml] [--per-axis] [--velocity-rad-s V]

Reads the measured joint states (`/joint_states`) and muscle pressures (`/pma/pressure`) of the
bag, as the rig's gyroscopes and valves report them, and the commanded pressures
(`/pma/pressure_command`), resamples them onto one time grid, fits each hinge's muscle force
scale and each ball joint's friction (pma_control calibration.py) and each valve's filling and
venting lag and delay (pma_control valve_identification.py: the lead filter's
`lag_compensation.valve_lag_s` from them), and writes a parameters file for the controller
node, to pass after config/controller.yaml:

    ros2 run pma_control controller --ros-args --params-file calibration.yaml

Record the `excitation` scenario of the planner for it (pma-experiment does, before its runs).
"""

import argparse
from dataclasses import dataclass
import os
import sys
from typing import Dict, List, Optional

import numpy as np
from pma_description import ShoulderModel
from pma_description.topic_names import JOINT_STATES, PRESSURE, PRESSURE_COMMAND, recorded
import yaml

TOPICS = (recorded(JOINT_STATES), recorded(PRESSURE))
COMMAND_TOPIC = recorded(PRESSURE_COMMAND)   # optional: without it the valves are not fitted


class CalibrationInputError(ValueError):
    pass


@dataclass
class RigCalibration:
    """
    What one recorded run tells.

    The dynamics' fit and, where the run holds the commands and they excite the valves, the
    valves' (else why not).
    """

    dynamics: object                        # pma_control.calibration.Calibration
    valves: Optional[object] = None         # pma_control.valve_identification.ValveFit
    valves_not_fitted: str = ''

    def controller_params(self) -> Dict[str, object]:
        out = self.dynamics.controller_params()
        if self.valves is not None:
            out.update(self.valves.controller_params())
        return out

    def summary(self) -> Dict[str, object]:
        out = {**self.dynamics.summary(), **self.controller_params()}
        out['valves'] = (self.valves.summary() if self.valves is not None
                         else {'not_fitted': self.valves_not_fitted})
        return out


def calibrate_series(model, q, qd, p, dt: float, commands=None, per_axis: bool = False,
                     velocity_rad_s: Optional[float] = None,
                     per_muscle: bool = False, threshold: bool = False) -> RigCalibration:
    """Fit a rig calibration to uniform series (q, qd, measured pressures p, commands or None)."""
    from pma_control.calibration import fit_calibration
    from pma_control.valve_identification import fit_valves, ValveIdentificationError
    dynamics = fit_calibration(model, q, qd, p, dt, velocity_rad_s=velocity_rad_s,
                               per_axis=per_axis, per_muscle=per_muscle,
                               threshold=threshold)
    if commands is None:
        return RigCalibration(dynamics, None, f'no {COMMAND_TOPIC} recorded')
    try:
        return RigCalibration(dynamics, fit_valves(commands, p, dt, partial=True,
                                                   muscle_names=list(model.muscle_names)))
    except ValveIdentificationError as exc:
        return RigCalibration(dynamics, None, str(exc))


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def read_calibration_series(bag_dir: str, joint_names: List[str], muscle_names: List[str]):
    """
    Return (q, qd, pressures, dt, commands) of a bag on one uniform grid.

    The bag's measured joint states and pressures and its commanded pressures (None if it has
    none) on one uniform grid (the joint states' median period), over the time the measurements
    are recorded.
    """
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores

    if not os.path.isdir(bag_dir):
        raise CalibrationInputError(f'bag not found: {bag_dir}')
    store = get_typestore(Stores.ROS2_JAZZY)
    tj, qj, vj, tp, pp, tu, uu = [], [], [], [], [], [], []
    with Reader(bag_dir) as reader:
        conns = [c for c in reader.connections if c.topic in TOPICS + (COMMAND_TOPIC,)]
        for conn, _, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            names = list(msg.name)
            if conn.topic == TOPICS[0]:
                if sorted(names) != sorted(joint_names) or len(msg.position) != len(names) \
                        or len(msg.velocity) != len(names):
                    continue
                idx = [names.index(n) for n in joint_names]
                tj.append(_stamp(msg.header))
                qj.append(np.asarray(msg.position)[idx])
                vj.append(np.asarray(msg.velocity)[idx])
            else:
                if sorted(names) != sorted(muscle_names) or len(msg.effort) != len(names):
                    continue
                t_out, p_out = (tp, pp) if conn.topic == TOPICS[1] else (tu, uu)
                t_out.append(_stamp(msg.header))
                p_out.append(np.asarray(msg.effort)[[names.index(n) for n in muscle_names]])
    return uniform_series(tj, qj, vj, tp, pp, bag_dir, tu, uu)


def uniform_series(tj, qj, vj, tp, pp, source: str, tu=(), uu=()):
    """
    Return (q, qd, pressures, dt, commands) on one uniform grid, from the series as they came.

    The grid: the joint states' median period, over the time both measurements are recorded.
    The series: joint states (tj, qj, vj), pressures (tp, pp) and commands (tu, uu: each held
    until the next; None without any).
    """
    for topic, got in zip(TOPICS, (tj, tp)):
        if len(got) < 2:
            raise CalibrationInputError(f"{source}: {len(got)} usable {topic} messages; record "
                                        f"{' and '.join(TOPICS)}")
    tj, qj, vj = _sorted_unique(np.array(tj), np.array(qj), np.array(vj))
    tp, pp = _sorted_unique(np.array(tp), np.array(pp))
    dt = float(np.median(np.diff(tj)))
    start, end = max(tj[0], tp[0]), min(tj[-1], tp[-1])
    if not end - start > 100 * dt:
        raise CalibrationInputError(f'{source}: joint states and pressures overlap for only '
                                    f'{max(end - start, 0.0):.3f} s')
    grid = np.arange(start, end, dt)

    def resample(t, x):
        return np.column_stack([np.interp(grid, t, col) for col in x.T])
    commands = None
    if len(tu) >= 2:
        tu, uu = _sorted_unique(np.array(tu), np.array(uu))
        held = np.clip(np.searchsorted(tu, grid + 1e-9 * dt, side='right') - 1, 0, None)
        commands = uu[held]
    return resample(tj, qj), resample(tj, vj), resample(tp, pp), dt, commands


def _sorted_unique(t, *series):
    order = np.argsort(t, kind='stable')
    t = t[order]
    keep = np.r_[True, np.diff(t) > 0]
    return (t[keep],) + tuple(s[order][keep] for s in series)


def nest(flat: Dict[str, object]) -> dict:
    """{"friction.coulomb_nm": x} -> {"friction": {"coulomb_nm": x}} (a parameters file's form)."""
    out: dict = {}
    for name, value in flat.items():
        node = out
        *parents, leaf = name.split('.')
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def write_calibration(path: str, cal, source: str) -> str:
    """Write a controller parameters file of the calibration, with what it was fitted from."""
    s = cal.summary()
    header = [f'# Rig calibration of the controller, fitted by pma-calibrate from {source}',
              f"# ({s['samples']} samples; per joint RMS torque residual (N m): "
              f"{', '.join(f'{v:.4f}' for v in s['rms_residual_nm'])},",
              '#  uncalibrated: ' + ', '.join(f'{v:.4f}' for v in s['rms_uncalibrated_nm'])
              + ')', '# Pass it after config/controller.yaml: --params-file ' +
              os.path.basename(path), '']
    data = {'controller': {'ros__parameters': nest(cal.controller_params())}}
    with open(path, 'w', encoding='utf-8') as f:
        f.write('\n'.join(header))
        yaml.safe_dump(data, f, sort_keys=False)
    return path


#: what a calibration file may set: what pma-calibrate identifies
CALIBRATION_KEYS = frozenset({
    'friction.coulomb_nm', 'friction.viscous_nm_s_rad', 'friction.velocity_rad_s',
    'friction.reference_gain', 'muscle_force_scale', 'lag_compensation.valve_lag_s',
    'muscle_threshold.rest_pa', 'muscle_threshold.per_contraction_pa'})


def load_controller_params(path: str, allowed=None, n_muscles: Optional[int] = None,
                           what: str = 'controller parameters file') -> Dict[str, object]:
    """
    Return the controller parameters (flat names) of a ROS parameters file.

    Its `controller: ros__parameters:` section, each value checked as the controller would
    check it (allowed: the names it may set, None: any of the controller's; n_muscles: the
    muscle_force_scale's length); errors name the file.
    """
    from pma_control.config_file import config_from_params, SCHEMA
    from pma_description.nested import flatten
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
        flat = flatten(data['controller']['ros__parameters'])
    except OSError as exc:
        raise CalibrationInputError(f'{what}: {exc}') from None
    except (yaml.YAMLError, KeyError, TypeError, AttributeError):
        raise CalibrationInputError(f'{what} {path}: not a controller parameters '
                                    'file (controller: ros__parameters: ...)') from None
    allowed = set(SCHEMA.defaults()) if allowed is None else set(allowed)
    unknown = set(flat) - allowed
    if unknown:
        raise CalibrationInputError(f'{what} {path}: unknown keys {sorted(unknown)} '
                                    f'(allowed: {sorted(allowed)})')
    try:
        params = SCHEMA.check({**SCHEMA.defaults(), **flat})   # the node's contracts
        config_from_params(params)
        scale = params['muscle_force_scale']
        if n_muscles is not None and len(scale) != n_muscles:
            raise ValueError(f'muscle_force_scale has {len(scale)} values, the shoulder '
                             f'{n_muscles} muscles')
    except (ValueError, TypeError) as exc:
        raise CalibrationInputError(f'{what} {path}: {exc}') from None
    return flat


def load_calibration_params(path: str, n_muscles: Optional[int] = None) -> Dict[str, object]:
    """Return the controller parameters (flat names) of a calibration file, checked."""
    return load_controller_params(path, CALIBRATION_KEYS, n_muscles, 'calibration file')


def calibrate_bag(bag_dir: str, model: ShoulderModel, per_axis: bool = False,
                  velocity_rad_s: Optional[float] = None,
                  per_muscle: bool = False, threshold: bool = False) -> RigCalibration:
    q, qd, p, dt, commands = read_calibration_series(bag_dir, list(model.joint_names),
                                                     list(model.muscle_names))
    return calibrate_series(model, q, qd, p, dt, commands, per_axis, velocity_rad_s, per_muscle,
                            threshold)


def format_calibration(cal, joint_names) -> str:
    s = cal.summary()
    lines = [f"muscle force scale per hinge: scapula {s['force_scale_per_hinge'][0]:.3f}, "
             f"humerus {s['force_scale_per_hinge'][1]:.3f}",
             f"Coulomb smoothing velocity: {s['friction.velocity_rad_s']:.4g} rad/s",
             'friction per body axis: ' + ', '.join(
                 f'{n} c {c:.4f} N m b {b:.4f} N m s/rad' for n, c, b in zip(
                     joint_names, s['friction.coulomb_nm'], s['friction.viscous_nm_s_rad'])),
             'RMS torque residual (N m): ' + ', '.join(
                 f'{n} {a:.4f} (uncalibrated {b:.4f})' for n, a, b in zip(
                     joint_names, s['rms_residual_nm'], s['rms_uncalibrated_nm']))]
    if s.get('muscle_force_scale_std') is not None:
        lines.insert(1, 'muscle force scale per muscle (standard error): ' + ', '.join(
            f'{k:.3f} ({e:.3f})' for k, e in zip(s['muscle_force_scale'],
                                                s['muscle_force_scale_std'])))
    if s.get('threshold_per_hinge_pa') is not None:
        (r1, r2), (c1, c2) = s['threshold_per_hinge_pa']
        lines.insert(1, f'threshold pressure per hinge: scapula {r1 / 1e3:.1f} kPa + '
                        f'{c1 / 1e5:.1f} kPa per % of contraction, humerus {r2 / 1e3:.1f} kPa + '
                        f'{c2 / 1e5:.1f} kPa per %')
    lines.append(format_valves(s['valves']))
    return '\n'.join(lines)


def format_valves(valves: dict) -> str:
    """One line per valve of a calibration summary's valve fit (or why there is none)."""
    if 'not_fitted' in valves:
        return f"valves: not fitted ({valves['not_fitted']}); the lead filter keeps its lag"
    lines = [f"valves: lead filter lag {valves['lag_s'] * 1e3:.1f} ms (median), delay "
             f"{valves['delay_s'] * 1e3:.1f} ms (median)"]
    lines += [f'  {name}: not identified: {why}'
              for name, why in valves.get('not_identified', {}).items()]
    for name, m in valves['muscles'].items():
        lines.append(f"  {name}: fill {m['fill_time_constant_s'] * 1e3:.1f} +- "
                     f"{m['fill_time_constant_std_s'] * 1e3:.1f} ms, exhaust "
                     f"{m['exhaust_time_constant_s'] * 1e3:.1f} +- "
                     f"{m['exhaust_time_constant_std_s'] * 1e3:.1f} ms, delay "
                     f"{m['delay_s'] * 1e3:.1f} +- {m['delay_std_s'] * 1e3:.1f} ms, "
                     f"r2 {m['r2']:.2f}")
    return '\n'.join(lines)


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(prog='pma-calibrate', description=__doc__.strip().splitlines()[0])
    p.add_argument('bag', help='rosbag2 directory with /joint_states and /pma/pressure')
    p.add_argument('--out', default='calibration.yaml', help='parameters file to write')
    p.add_argument('--per-axis', action='store_true',
                   help='fit the friction of each body axis (the run must turn all six joints)')
    p.add_argument('--velocity-rad-s', type=float, default=None,
                   help='smoothing velocity of the Coulomb friction model (rad/s); default: '
                        'fitted (the least residual on a log grid from 0.002 to 0.064)')
    p.add_argument('--per-muscle', action='store_true',
                   help='one force scale per muscle, each with its standard error (the run must '
                        'vary the co-contraction; refused, naming the muscles, if it cannot '
                        'tell them apart); default: one per hinge')
    p.add_argument('--threshold', action='store_true',
                   help="also fit each hinge's threshold pressure (at rest and its rise with "
                        'contraction), below which its muscles pull nothing; per hinge only')
    p.add_argument('--params-file', default='', help='shoulder parameters YAML')
    args = p.parse_args(argv)
    from pma_control.calibration import CalibrationError
    try:
        model = ShoulderModel.load(args.params_file or None)
        cal = calibrate_bag(args.bag, model, args.per_axis, args.velocity_rad_s,
                            args.per_muscle, args.threshold)
        write_calibration(args.out, cal, os.path.basename(os.path.normpath(args.bag)))
    except (CalibrationInputError, CalibrationError, OSError) as exc:
        print(f'pma-calibrate: error: {exc}', file=sys.stderr)
        return 2
    print(format_calibration(cal, model.joint_names))
    print(f'written: {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
