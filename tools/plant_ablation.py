"""
Which of a rig's departures from the headline plant the controller does not survive.

    python3 tools/plant_ablation.py PLANT.yaml [--base BASE.yaml] [--law fuzzy] [--duration-s 4]
                                    [--groups] [--set NAME=VALUE ...]

Runs the uncalibrated joint sine in process (pma_bringup.inprocess, the lockstep graph's
semantics) on BASE (default: the headline plant, plant_benchmark.yaml), on PLANT, and on BASE
with each of PLANT's keys alone (--groups: each group of keys of GROUPS alone), and prints a row
per run: the worst joint's max |e| after the lead-in and over the whole run, and the
controller's recoveries. Fill and exhaust time constants go together (one without the other is
no valve). --set overrides a controller parameter (flat name, a YAML value) in every run. A
measurement, not a test: the tables in docs/results.md ("Which key breaks it", "Why the
muscles' errors break it") are its output.
"""

import argparse
import os
import sys
import time

import yaml

PAIRED = ('valve_fill_time_constant_s', 'valve_exhaust_time_constant_s')
#: the plant file's keys by what they model (--groups)
GROUPS = {
    'measured force map': ('pma_force_model',),
    'per-muscle force scales': ('pma_force_scale',),
    'force hysteresis': ('pma_force_hysteresis',),
    'geometry (length and attachment offsets)': ('pma_length_offset_m', 'attachment_offset_m'),
    'valves': ('valve_time_constant_s',) + PAIRED + ('valve_delay_s', 'valve_flow_limit_pa_s',
                                                    'valve_hysteresis_pa'),
    'pressure sensors': ('pressure_sensor_offset_pa', 'pressure_sensor_noise_pa',
                         'pressure_sensor_time_constant_s'),
    'links': ('mass_scale', 'inertia_scale', 'com_offset_m'),
    'friction': ('joint_coulomb_friction', 'joint_viscous_friction', 'joint_stribeck_friction',
                 'joint_stribeck_velocity_rad_s'),
    'IMUs': ('imu_angle_noise_rad', 'imu_rate_noise_rad_s', 'imu_bias_rad_s',
             'imu_mounting_error_rad', 'imu_latency_s'),
}


def run(model, ref, plant: dict, label: str, law: str, overrides=None) -> str:
    from pma_bringup.inprocess import run_lockstep
    from pma_bringup.metrics import tracking_metrics
    from pma_control.config_file import default_config
    from pma_sim.plant_file import parse_plant
    start = time.monotonic()
    traj = ref.trajectory()
    rec = run_lockstep(model, parse_plant(plant, label), traj,
                       default_config(**{**(overrides or {}), 'law': law}), ref.sim_time_s)
    keep = rec.t <= traj.duration + 1e-9
    met, _ = tracking_metrics(model, traj, rec.t[keep], rec.ground_truth()[keep],
                              rec.end_point[keep], ref.lead_in_s, rec.commands)
    after = max(met['joint_max_abs_error_deg'].values())
    whole = max(met['joint_max_abs_error_whole_run_deg'].values())
    return (f"| {label} | {after:.3f} | {whole:.3f} | {rec.stats.get('recoveries', 0)} | "
            f'{time.monotonic() - start:.0f} |')


def main() -> int:
    from pma_bringup.inprocess import shoulder
    from pma_bringup.sweep import Reference
    from pma_description.paths import package_file
    from pma_planner.config import load_config
    from pma_planner.plan import plan
    p = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    p.add_argument('plant')
    p.add_argument('--base', default=package_file('pma_bringup', 'config',
                                                  'plant_benchmark.yaml'))
    p.add_argument('--law', choices=('ctc', 'fuzzy'), default='fuzzy')
    p.add_argument('--duration-s', type=float, default=4.0,
                   help='steady part of the joint sine after its 2 s lead-in')
    p.add_argument('--groups', action='store_true', help="PLANT's keys in groups, not one by one")
    p.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                   help='a controller parameter in every run, e.g. integral_limit=0.05')
    args = p.parse_args()
    over = {}
    for item in args.set:
        name, _, value = item.partition('=')
        over[name] = yaml.safe_load(value)
    with open(args.base, encoding='utf-8') as f:
        base = yaml.safe_load(f) or {}
    with open(args.plant, encoding='utf-8') as f:
        full = yaml.safe_load(f) or {}
    model = shoulder()
    result = plan(load_config().with_(scenario='joint_sine',
                                      duration_s=args.duration_s).validate(), model)
    ref = Reference('joint_sine', result.t, result.q, result.qd, result.qdd,
                    float(result.steady_start_s), float(result.t[-1]) + 0.2)
    print(f'uncalibrated {args.law} joint sine, {args.duration_s:g} s after the lead-in'
          + (f', controller {over}' if over else ''))
    print('| plant | max |e| after the lead-in (deg) | whole run (deg) | recoveries | wall s |')
    print('|---|---|---|---|---|')
    print(run(model, ref, base, os.path.basename(args.base), args.law, over), flush=True)
    print(run(model, ref, full, os.path.basename(args.plant), args.law, over), flush=True)
    if args.groups:
        cases = [(label, tuple(k for k in keys if k in full)) for label, keys in GROUPS.items()]
        cases = [(label, keys) for label, keys in cases if keys]
    else:
        cases = [(' + '.join(PAIRED if k in PAIRED else (k,)),
                  PAIRED if k in PAIRED else (k,))
                 for k in full if k != 'seed' and k not in PAIRED[1:]]
    for label, keys in cases:
        plant = dict(base)
        for k in keys:
            plant[k] = full.get(k)
        if any(k in PAIRED for k in keys):
            plant.pop('valve_time_constant_s', None)
        print(run(model, ref, plant, label + ' alone', args.law, over), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
