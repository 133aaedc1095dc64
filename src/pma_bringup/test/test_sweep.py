"""
pma-sweep: many plants in process, the same sweep.json serial and on a local Dask cluster.

Every plant a row whatever happens to it (ok, refused calibration, diverged), clear errors.
"""

import json
import subprocess
import sys

from pma_bringup import sweep
from pma_description.paths import package_file
import pytest

BENCHMARK = package_file('pma_bringup', 'config', 'plant_benchmark.yaml')
SHORT = ['--scenario', 'joint_sine', '--controller', 'fuzzy', '--duration-s', '0.6',
         '--calibration-duration-s', '2', '--quiet']


@pytest.fixture(scope='module')
def plants(tmp_path_factory):
    d = tmp_path_factory.mktemp('plants')
    # valves five times slower and eight times later than the controller's lead filter assumes
    (d / 'slow_valves.yaml').write_text('valve_time_constant_s: 0.15\nvalve_delay_s: 0.04\n'
                                        'joint_stop_rad: 0.35\n')
    (d / 'stuck.yaml').write_text('joint_coulomb_friction: 8.0\n')   # nothing can move it
    return [BENCHMARK, str(d / 'slow_valves.yaml'), str(d / 'stuck.yaml')]


def _sweep(out, plants, *extra):
    args = [a for p in plants for a in ('--plant', p)] + SHORT + list(extra) + ['--out', str(out)]
    assert sweep.main(args) == 0
    return json.loads((out / 'sweep.json').read_text())


@pytest.fixture(scope='module')
def serial(plants, tmp_path_factory):
    out = tmp_path_factory.mktemp('serial')
    return out, _sweep(out, plants, '--workers', '0')


def test_every_plant_is_a_row_with_its_status_and_reason(serial):
    out, result = serial
    rows = {row['plant']: row for row in result['plants']}
    assert list(rows) == ['plant_benchmark.yaml', 'slow_valves.yaml', 'stuck.yaml']
    ok = rows['plant_benchmark.yaml']
    assert ok['calibration'] == 'ok'
    (run,) = ok['runs']
    assert run['status'] == 'ok' and run['recoveries'] == 0
    assert set(run['joint_max_abs_error_deg']) == set(run['joint_max_abs_error_whole_run_deg'])
    assert max(run['joint_max_abs_error_deg'].values()) < 1.0
    for joint, after in run['joint_max_abs_error_deg'].items():
        assert run['joint_max_abs_error_whole_run_deg'][joint] >= after     # it includes it
    for ax in 'xyz':
        lo, hi = run['end_error_range_mm'][ax]
        wlo, whi = run['end_error_range_whole_run_mm'][ax]
        assert wlo <= lo <= hi <= whi
    # the slow valves lose the arm in the excitation run; the stuck arm does not move
    assert rows['slow_valves.yaml']['calibration'] == 'refused'
    assert 'not tracked' in rows['slow_valves.yaml']['calibration_reason']
    assert rows['stuck.yaml']['calibration'] == 'refused'
    assert 'hardly moved' in rows['stuck.yaml']['calibration_reason']
    for name in ('slow_valves.yaml', 'stuck.yaml'):
        (run,) = rows[name]['runs']
        assert run['status'] == 'refused' and run['reason'].startswith('calibration refused')
    agg = result['aggregate']['joint_sine/fuzzy']
    assert agg['plants'] == 3 and agg['ok'] == 1 and agg['status']['refused'] == 2
    assert agg['with_figures'] == 1
    assert agg['joint_max_abs_error_deg']['worst'] == ok['runs'][0]['joint_max_abs_error_deg']
    md = (out / 'sweep.md').read_text()
    assert '| joint_sine/fuzzy | 3 | 1 | 0 | 0 | 2 | 0 |' in md and 'hardly moved' in md
    assert (out / 'sweep.png').stat().st_size > 10_000
    timing = json.loads((out / 'sweep_timing.json').read_text())
    # three calibration runs of 4.2 s; one joint sine of 2.8 s (the refused ones do not run)
    assert timing['simulated_s'] == pytest.approx(3 * 4.2 + 2.8, abs=0.05)


def test_a_local_dask_cluster_gives_the_same_sweep(serial, plants, tmp_path):
    _, expected = serial
    assert _sweep(tmp_path, plants, '--workers', '2') == expected


def test_an_uncalibrated_plant_that_diverges_is_a_row_too(plants, tmp_path):
    result = _sweep(tmp_path, plants[1:2], '--calibration', 'none', '--workers', '0')
    (row,) = result['plants']
    assert row['calibration'] == 'none'
    (run,) = row['runs']
    assert run['status'] == 'diverged', run
    assert run['reason']
    assert max(run['joint_max_abs_error_whole_run_deg'].values()) > 1.0
    assert result['aggregate']['joint_sine/fuzzy']['status']['diverged'] == 1


def test_classify():
    fine = {'joint_max_abs_error_whole_run_deg': {'a': 0.5}}
    assert sweep.classify(fine, {}) == ('ok', '')
    assert sweep.classify(fine, {'recoveries': 2})[0] == 'recovered'
    assert sweep.classify(fine, {'physics_instabilities': 1})[0] == 'diverged'
    assert sweep.classify(fine, {'rejected_out_of_range': 3})[0] == 'diverged'
    assert sweep.classify({'joint_max_abs_error_whole_run_deg': {'a': 12.0}}, {})[0] == \
        'diverged'


def test_aggregate_takes_median_p90_and_worst_over_the_plants():
    def run(v, status='ok'):
        names = list(sweep.paper_joint_bar('fuzzy'))
        return {'scenario': 'joint_sine', 'controller': 'fuzzy', 'status': status,
                **{k: {n: v for n in names} for k in ('joint_max_abs_error_deg',
                                                        'joint_max_abs_error_whole_run_deg')},
                'end_max_abs_error_mm': v, 'end_max_abs_error_whole_run_mm': 2 * v,
                'end_error_range_mm': {ax: [-v, v] for ax in 'xyz'},
                'end_error_range_whole_run_mm': {ax: [-2 * v, 2 * v] for ax in 'xyz'}}
    rows = [{'plant': f'p{i}', 'runs': [run(v)]} for i, v in enumerate([0.01, 0.02, 0.03, 0.5])]
    rows.append({'plant': 'p4', 'runs': [{'scenario': 'joint_sine', 'controller': 'fuzzy',
                                          'status': 'error', 'reason': 'x'}]})
    agg = sweep.aggregate(rows, ['joint_sine'], ['fuzzy'])['joint_sine/fuzzy']
    assert agg['plants'] == 5 and agg['ok'] == 4 and agg['status']['error'] == 1
    assert agg['joint_max_abs_error_deg']['median']['scapula_x'] == pytest.approx(0.025)
    assert agg['joint_max_abs_error_deg']['worst']['scapula_x'] == pytest.approx(0.5)
    assert agg['end_max_abs_error_whole_run_mm']['worst'] == pytest.approx(1.0)
    assert agg['end_error_range_mm']['worst']['x'] == [-0.5, 0.5]
    assert agg['within_paper'] == 3                   # 0.5 deg is beyond scapula_x's 0.109


@pytest.mark.parametrize('args, message', [
    (['--family', '/nonexistent/family.yaml'], 'family'),
    (['--plant', '/nonexistent/plant.yaml'], 'plant file'),
    ([], 'no plants'),
    (['--plant', BENCHMARK, '--workers', '-1'], '>= 0'),
])
def test_bad_arguments_are_clear_errors(tmp_path, args, message):
    res = subprocess.run([sys.executable, '-m', 'pma_bringup.sweep', *args, '--out',
                          str(tmp_path / 'out')], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert res.stderr.startswith('pma-sweep: error:') and message in res.stderr, res.stderr


def test_a_bad_plant_file_is_refused_before_any_run(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass_scale: -1\n')
    res = subprocess.run([sys.executable, '-m', 'pma_bringup.sweep', '--plant', str(bad),
                          '--out', str(tmp_path / 'out')], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2 and 'mass_scale' in res.stderr and 'bad.yaml' in res.stderr
    assert not (tmp_path / 'out' / 'sweep.json').exists()


def test_the_calibration_identifies_the_plants_valves(tmp_path):
    """
    Valves that fill in 41.7 ms and vent in 23.9 ms, each muscle with its own delay.

    None of the delays is on a grid of the fit. The calibration run's fit finds them, muscle by
    muscle, and hands the lead filter their mean rate's time constant.
    """
    import yaml
    plant = yaml.safe_load(open(BENCHMARK))
    plant.pop('valve_time_constant_s')
    delays = [0.0031, 0.0047, 0.0058, 0.0072, 0.0039, 0.0064, 0.0083, 0.0051, 0.0044, 0.0069]
    plant.update(valve_fill_time_constant_s=0.0417, valve_exhaust_time_constant_s=0.0239,
                 valve_delay_s=delays)
    (tmp_path / 'valves.yaml').write_text(yaml.safe_dump(plant))
    result = _sweep(tmp_path / 'out', [str(tmp_path / 'valves.yaml')], '--workers', '0')
    (row,) = result['plants']
    assert row['calibration'] == 'ok', row
    valves = row['calibration_valves']
    assert len(valves['muscles']) >= 3, valves
    names = [f'pma_{i}' for i in range(1, 11)]
    for name, fit in valves['muscles'].items():
        assert fit['fill_time_constant_s'] == pytest.approx(0.0417, rel=0.1), (name, fit)
        assert fit['exhaust_time_constant_s'] == pytest.approx(0.0239, rel=0.1), (name, fit)
        assert fit['delay_s'] == pytest.approx(delays[names.index(name)], abs=0.0015), (name, fit)
    assert valves['lag_s'] == pytest.approx(2 * 0.0417 * 0.0239 / (0.0417 + 0.0239), rel=0.1)
    for name, why in valves['not_identified'].items():
        assert name in why and 'tens of kPa' in why


def test_a_scheduler_given_by_address_gives_the_same_sweep(serial, plants, tmp_path):
    """
    --scheduler: the tasks go to the workers of a running cluster.

    Here one on 127.0.0.1, as another machine's would be reached by its address.
    """
    import logging

    from dask.distributed import LocalCluster
    _, expected = serial
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster:
        assert cluster.scheduler_address.startswith('tcp://127.0.0.1:')
        got = _sweep(tmp_path, plants, '--scheduler', cluster.scheduler_address)
    assert got == expected


def _params_file(path, **params):
    import yaml
    path.write_text(yaml.safe_dump({'controller': {'ros__parameters': params}}))
    return str(path)


def test_controller_params_apply_to_every_run(plants, tmp_path):
    # the lead filter off: the benchmark's 30 ms valves are then tracked worse
    base = _sweep(tmp_path / 'base', plants[:1], '--calibration', 'none', '--workers', '0')
    given = _params_file(tmp_path / 'params.yaml', lag_compensation={'valve_lag_s': 0.0})
    off = _sweep(tmp_path / 'off', plants[:1], '--calibration', 'none', '--workers', '0',
                 '--controller-params', given)
    assert off['controller_params'] == {'lag_compensation.valve_lag_s': 0.0}
    assert base['controller_params'] == {}
    err = lambda r: r['plants'][0]['runs'][0]['joint_max_abs_error_whole_run_deg']  # noqa: E731
    assert err(off) != err(base)
    assert 'lag_compensation.valve_lag_s: 0.0' in (tmp_path / 'off' / 'sweep.md').read_text()


@pytest.mark.parametrize('params, message', [
    ({'no_such_gain': 1.0}, 'unknown keys'),
    ({'pressure_feedback': {'gain': 5.0}}, 'pressure_feedback.gain'),
    ({'law': 'ctc'}, '--controller'),
])
def test_bad_controller_params_are_refused_before_any_run(tmp_path, params, message):
    given = _params_file(tmp_path / 'params.yaml', **params)
    res = subprocess.run([sys.executable, '-m', 'pma_bringup.sweep', '--plant', BENCHMARK,
                          '--controller-params', given, '--out', str(tmp_path / 'out')],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and message in res.stderr and 'params.yaml' in res.stderr, \
        res.stderr
    assert not (tmp_path / 'out').exists()


def test_the_calibration_run_goes_without_recovery_and_swings_the_co_contraction(monkeypatch):
    """Its settings (experiment.CALIBRATION_CONTROLLER) under the given controller parameters."""
    import numpy as np
    from pma_bringup import inprocess
    from pma_bringup.experiment import CALIBRATION_CONTROLLER
    seen = []

    def capture(model, plant, trajectory, config, *args):
        seen.append(config)
        raise RuntimeError('captured')

    monkeypatch.setattr(inprocess, 'run_lockstep', capture)
    t = np.linspace(0.0, 1.0, 11)
    ref = sweep.Reference('excitation', t, *(np.zeros((11, 6)) for _ in range(3)), 0.0, 1.0)
    for given in ({}, {'approach.recover_error_rad': 0.1}):
        row = sweep.calibrate_plant({}, 'plant.yaml', ref, 1000.0, given)
        assert row['status'] == 'error' and 'captured' in row['reason']
    plain, overridden = seen
    assert plain.approach_recover_error_rad == CALIBRATION_CONTROLLER[
        'approach.recover_error_rad'] > 0.3                      # beyond the stops' 20 deg
    assert plain.excitation_co_contraction == CALIBRATION_CONTROLLER[
        'excitation.co_contraction'] > 0
    assert plain.law == 'fuzzy'
    assert overridden.approach_recover_error_rad == 0.1          # the user's parameters win
    assert overridden.excitation_co_contraction == plain.excitation_co_contraction
