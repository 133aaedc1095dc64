"""
pma-experiment end to end (short); bad arguments fail early.

Plan, the lockstep graph on the benchmark plant, a readable bag, results.json of the issue's
schema, report.md and figures.
"""

import json
import os
import subprocess
import sys

import pytest
from test_graph import installed_graph, read_topics

SCHEMA = {'scenario', 'controller', 'plant', 'duration_s', 'bag', 'joint_max_abs_error_deg',
          'joint_rms_error_deg', 'end_error_range_mm', 'end_max_abs_error_mm',
          'pressure_max_pa', 'saturation_fraction'}
JOINTS = {'scapula_x', 'scapula_y', 'scapula_z', 'humerus_x', 'humerus_y', 'humerus_z'}


def _run(args, env, timeout=300):
    return subprocess.run([sys.executable, '-m', 'pma_bringup.experiment'] + args, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope='module')
def short_experiment(tmp_path_factory):
    """
    Run the main job, short.

    The calibration run (4 s of excitation), its fit, one joint sine.
    """
    _, env = installed_graph('sim.launch.yaml')
    out = tmp_path_factory.mktemp('experiment') / 'out'
    res = _run(['--scenario', 'joint_sine', '--controller', 'fuzzy', '--duration-s', '0.6',
                '--calibration-duration-s', '4', '--out', str(out), '--quiet'], env)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out, res, env


def test_short_experiment_writes_a_bag_results_and_a_report(short_experiment):
    out, res, _ = short_experiment
    results = json.loads((out / 'results.json').read_text())
    (run,) = results['runs']
    assert SCHEMA <= set(run)
    assert run['scenario'] == 'joint_sine' and run['controller'] == 'fuzzy'
    assert run['plant'] == 'plant_benchmark.yaml'
    assert set(run['joint_max_abs_error_deg']) == JOINTS
    assert set(run['end_error_range_mm']) == {'x', 'y', 'z'}
    for lo, hi in run['end_error_range_mm'].values():
        assert lo <= hi
    assert 0.0 < run['pressure_max_pa'] <= 0.8e6
    assert 0.0 <= run['saturation_fraction'] <= 1.0
    # The lead-in (2 s) plus the 0.6 s steady part were simulated; errors are those of a
    # tracking arm, not of a fallen one.
    assert run['duration_s'] == pytest.approx(2.6, abs=0.05)
    assert max(run['joint_max_abs_error_deg'].values()) < 5.0
    topics = read_topics(out / run['bag'])          # the bag reads back with rosbags
    assert topics['/reference_trajectory'] and topics['/sim/ground_truth/end_point']
    assert len(topics['/pma/pressure_command']) >= 1300      # one command per 2 ms step
    assert (out / 'report.md').read_text().count('joint_sine / fuzzy') >= 1
    assert (out / run['figure']).stat().st_size > 10_000
    assert 'at least as good' in res.stdout


def test_the_experiment_calibrates_first_and_every_run_uses_it(short_experiment):
    from pma_bringup.calibrate import load_calibration_params
    out, res, _ = short_experiment
    results = json.loads((out / 'results.json').read_text())
    cal = results['calibration']
    # the benchmark plant: muscles x 0.9, links x 1.15 -> 0.78 in the model's units; friction
    # 0.05 N m -> 0.043 (a 4 s excitation; the 12 s of make experiment fit closer)
    assert all(0.6 < k < 0.95 for k in cal['force_scale_per_hinge']), cal
    assert all(0.02 < c < 0.07 for c in cal['friction.coulomb_nm']), cal
    assert all(a < 0.3 * b for a, b in zip(cal['rms_residual_nm'], cal['rms_uncalibrated_nm']))
    flat = load_calibration_params(str(out / cal['file']), 10)
    # one scale per muscle, each told apart by the calibration run's co-contraction swing
    assert flat['muscle_force_scale'] == pytest.approx(cal['muscle_force_scale'])
    assert len(cal['muscle_force_scale_std']) == 10
    assert all(e < 0.05 * k for e, k in zip(cal['muscle_force_scale_std'],
                                             cal['muscle_force_scale']))
    for h, muscles in enumerate((slice(0, 4), slice(4, 10))):
        scales = flat['muscle_force_scale'][muscles]
        assert min(scales) <= cal['force_scale_per_hinge'][h] <= max(scales)
    (run,) = results['runs']
    assert run['calibrated']
    import yaml
    params = yaml.safe_load((out / 'joint_sine_fuzzy_params.yaml').read_text())
    ctl = params['controller']['ros__parameters']
    assert ctl['friction']['coulomb_nm'] == pytest.approx(cal['friction.coulomb_nm'])
    assert ctl['muscle_force_scale'] == pytest.approx(flat['muscle_force_scale'])
    assert '## Rig calibration' in (out / 'report.md').read_text()
    assert read_topics(out / cal['bag'])['/pma/pressure']          # the bag it was fitted from


def test_pma_calibrate_fits_a_bag_and_refuses_what_it_cannot_use(short_experiment, tmp_path):
    out, _, env = short_experiment
    target = tmp_path / 'cal.yaml'
    res = subprocess.run([sys.executable, '-m', 'pma_bringup.calibrate', str(out / 'calibration'),
                          '--per-muscle', '--out', str(target)], env=env, capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert 'muscle force scale per hinge' in res.stdout
    assert 'muscle force scale per muscle (standard error)' in res.stdout
    from pma_bringup.calibrate import load_calibration_params
    again = load_calibration_params(str(target), 10)
    first = json.loads((out / 'results.json').read_text())['calibration']
    assert again['friction.coulomb_nm'] == pytest.approx(first['friction.coulomb_nm'])
    assert again['muscle_force_scale'] == pytest.approx(first['muscle_force_scale'])
    still = _still_arm_bag(tmp_path / 'still')
    for args, message in ((['--out', str(tmp_path / 'x.yaml'), str(tmp_path / 'nothing')],
                           'bag not found'),
                          ([still, '--out', str(tmp_path / 'y.yaml')], 'hardly moved'),
                          ([str(out / 'joint_sine_fuzzy' / 'metadata.yaml')], 'bag not found')):
        res = subprocess.run([sys.executable, '-m', 'pma_bringup.calibrate'] + args, env=env,
                             capture_output=True, text=True, timeout=120)
        assert res.returncode == 2 and message in res.stderr, res.stderr


def _still_arm_bag(path):
    """Write a bag of 2 s of an arm at rest under constant pressures (nothing to fit)."""
    import numpy as np
    from pma_bringup import bag
    from pma_description import JOINT_NAMES, ShoulderModel
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = bag.typestore()
    T, H = ts.types['builtin_interfaces/msg/Time'], ts.types['std_msgs/msg/Header']
    JS = ts.types['sensor_msgs/msg/JointState']
    muscles = list(ShoulderModel.load().muscle_names)
    with Writer(str(path), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        cp = w.add_connection('/pma/pressure', 'sensor_msgs/msg/JointState', typestore=ts)
        for i in range(1000):
            head = H(T(i // 500, (i % 500) * 2000000), '')
            w.write(cj, i * 2000000, ts.serialize_cdr(JS(
                head, list(JOINT_NAMES), np.zeros(6), np.zeros(6), np.zeros(6)), JS.__msgtype__))
            w.write(cp, i * 2000000, ts.serialize_cdr(JS(
                head, muscles, np.zeros(0), np.zeros(0), np.full(10, 1e5)), JS.__msgtype__))
    return str(path)


def test_uncalibrated_and_from_a_file(short_experiment, tmp_path):
    """
    --calibration none runs the laws without one; --calibration FILE runs them with one.

    --calibration FILE gives every run the file's parameters (here the short experiment's own
    calibration).
    """
    out, _, env = short_experiment
    for mode, calibrated in (('none', False), (str(out / 'calibration.yaml'), True)):
        res = _run(['--scenario', 'joint_sine', '--controller', 'ctc', '--duration-s', '0.2',
                    '--calibration', mode, '--out', str(tmp_path / 'o'), '--quiet'], env)
        assert res.returncode == 0, res.stderr[-3000:]
        results = json.loads((tmp_path / 'o' / 'results.json').read_text())
        assert results['runs'][0]['calibrated'] is calibrated
        assert (results['calibration'] is None) is (not calibrated)
        assert not (tmp_path / 'o' / 'calibration').exists()        # no calibration run
        import yaml
        ctl = yaml.safe_load((tmp_path / 'o' / 'joint_sine_ctc_params.yaml').read_text())[
            'controller']['ros__parameters']
        assert ('muscle_force_scale' in ctl) is calibrated


def test_a_bag_that_misses_the_first_commands_is_refused_by_name(short_experiment, tmp_path):
    """
    Fixed bug: a recorder that joined late (1.1 s) left a bag whose figures had no samples.

    The simulator now waits for it; a bag that still misses them says so.
    """
    from pma_bringup.experiment import evaluate, ExperimentError
    from pma_description import ShoulderModel
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    out, _, _ = short_experiment
    late = tmp_path / 'late'
    with Reader(str(out / 'joint_sine_fuzzy')) as r, \
            Writer(str(late), version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {c.id: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                        rihs01=c.digest) for c in r.connections}
        for c, t, raw in r.messages():
            if c.topic != '/pma/pressure_command' or t >= 1_000_000_000:
                w.write(conns[c.id], t, raw)
    with pytest.raises(ExperimentError, match='missed the start of the run'):
        evaluate(str(late), ShoulderModel.load(), 2.0)


def test_a_calibration_file_is_checked_before_anything_runs(tmp_path):
    _, env = installed_graph('sim.launch.yaml')
    cases = {'unknown.yaml': ('controller:\n  ros__parameters:\n    kp: [1, 1, 1, 1, 1, 1]\n',
                              'unknown keys'),
             'short.yaml': ('controller:\n  ros__parameters:\n    muscle_force_scale: [1.0]\n',
                            'muscle_force_scale has 1 values'),
             'negative.yaml': ('controller:\n  ros__parameters:\n    friction:\n'
                               '      coulomb_nm: [-1, 0, 0, 0, 0, 0]\n', 'coulomb_nm'),
             'notyaml.yaml': ('[[[', 'not a controller parameters file'),
             # within what the core accepts (>= 0), beyond the node's declared range
             'huge.yaml': ('controller:\n  ros__parameters:\n    friction:\n'
                           '      coulomb_nm: [50, 0, 0, 0, 0, 0]\n', 'out of range')}
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        res = _run(['--calibration', str(tmp_path / name), '--out', str(tmp_path / 'o')], env)
        assert res.returncode == 2 and message in res.stderr, (name, res.stderr)
    res = _run(['--calibration', str(tmp_path / 'absent.yaml'), '--out', str(tmp_path / 'o')],
               env)
    assert res.returncode == 2 and 'absent.yaml' in res.stderr
    assert not os.path.exists(tmp_path / 'o' / 'results.json')


def test_bad_arguments_fail_before_anything_runs(tmp_path):
    _, env = installed_graph('sim.launch.yaml')
    res = _run(['--plant', str(tmp_path / 'missing.yaml'), '--out', str(tmp_path / 'o')], env)
    assert res.returncode == 2 and 'plant file' in res.stderr and 'missing.yaml' in res.stderr
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass_scale: 1.1\nwarp_drive: true\n')
    res = _run(['--plant', str(bad), '--out', str(tmp_path / 'o')], env)
    assert res.returncode == 2 and 'warp_drive' in res.stderr
    ro = tmp_path / 'file'
    ro.write_text('')
    res = _run(['--out', str(ro / 'sub')], env)
    assert res.returncode == 2 and 'not writable' in res.stderr
    assert not os.path.exists(tmp_path / 'o' / 'results.json')


def test_a_re_timed_reference_is_seen_in_the_diagnostics():
    from pma_bringup.experiment import retimings
    assert retimings({}) == {'approaches': 0, 'recoveries': 0, 'start_waits': 0}
    diag = {'pma_control/controller': {'approaches': '0', 'recoveries': '2', 'steps': '9',
                                       'start_waits': '3'}}
    assert retimings(diag) == {'approaches': 0, 'recoveries': 2, 'start_waits': 3}


def test_the_report_says_where_fuzzy_does_not_beat_computed_torque():
    from pma_bringup.experiment import analysis_notes
    from pma_description import ShoulderModel
    from pma_description.paths import package_file
    from pma_sim.plant_file import load_plant
    names = sorted(JOINTS)

    def run(law, rms, mx):
        return {'scenario': 'joint_sine', 'controller': law,
                'joint_rms_error_deg': dict(zip(names, rms)),
                'joint_max_abs_error_deg': dict(zip(names, mx))}
    plant = load_plant(package_file('pma_bringup', 'config', 'plant_benchmark.yaml'))
    model = ShoulderModel.load()
    ctc = run('ctc', [0.1] * 6, [0.2] * 6)
    fuzzy = run('fuzzy', [0.09] * 5 + [0.11], [0.19] * 4 + [0.25, 0.21])
    note = analysis_notes(model, plant, [ctc, fuzzy])[-1]
    assert 'lower on 5 of 6' in note and 'higher on 2' in note and '0.050 deg' in note
    assert 'does not beat computed torque' in note
    note = analysis_notes(model, plant, [ctc, run('fuzzy', [0.05] * 6, [0.1] * 6)])[-1]
    assert 'lower or equal on every joint' in note and 'does not beat' not in note
    assert 'Uncalibrated runs' in analysis_notes(model, plant, [ctc, fuzzy])[-2]


def test_the_in_process_sweep_gives_the_dds_lockstep_figures(short_experiment, tmp_path):
    """
    pma-sweep's in-process run of the short experiment's plant, calibration and reference.

    The experiment: the graph through DDS in lockstep, figures from its bags. The run gives the
    same calibration and the same figures, within 0.01 deg and 0.01 mm (round-off and the bag's
    float stamps).
    """
    from pma_bringup import sweep
    out, _, _ = short_experiment
    dds = json.loads((out / 'results.json').read_text())
    (ddr,) = dds['runs']
    from pma_description.paths import package_file
    plant = package_file('pma_bringup', 'config', 'plant_benchmark.yaml')
    assert sweep.main(['--plant', plant, '--scenario', 'joint_sine', '--controller', 'fuzzy',
                       '--duration-s', '0.6', '--calibration-duration-s', '4', '--workers', '0',
                       '--quiet', '--out', str(tmp_path)]) == 0
    (row,) = json.loads((tmp_path / 'sweep.json').read_text())['plants']
    assert row['calibration'] == 'ok'
    assert row['calibration_force_scale_per_hinge'] == pytest.approx(
        dds['calibration']['force_scale_per_hinge'], abs=1e-3)
    (run,) = row['runs']
    assert run['status'] == 'ok'
    for key in ('joint_max_abs_error_deg', 'joint_max_abs_error_whole_run_deg',
                'joint_rms_error_deg'):
        for joint, value in ddr[key].items():
            assert run[key][joint] == pytest.approx(value, abs=0.01), (key, joint)
    for key in ('end_error_range_mm', 'end_error_range_whole_run_mm'):
        for ax, (lo, hi) in ddr[key].items():
            assert run[key][ax] == pytest.approx([lo, hi], abs=0.01), (key, ax)
