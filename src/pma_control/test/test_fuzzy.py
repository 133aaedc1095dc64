"""The fuzzy system against scikit-fuzzy, the paper's tables, and its definition."""

import csv
import time

import numpy as np
from pma_control import surface
from pma_control.fuzzy import FuzzyTable, PaperFuzzySystem, TABLE_ERROR_BOUND, TABLE_KP
import pytest

NAMES = ['NB', 'NM', 'NS', 'ZO', 'PS', 'PM', 'PB']
# Tables 2 and 3 of the paper, typed again here (rows E, columns EC) so the test does not read
# the module's own copy.
PAPER_KP = """PB PB PM PM PS ZO ZO / PB PB PM PS PS ZO NS / PM PM PM PS ZO NS NS /
PM PM PS ZO NS NM NM / PS PS ZO NS NS NM NM / PS ZO NS NM NM NM NB / ZO ZO NM NM NM NB NB"""
PAPER_KD = """PS NS NB NB NB NM PS / PS NS NB NM NM NS ZO / ZO NS NM NM NS NS ZO /
ZO NS NS NS NS NS ZO / ZO ZO ZO ZO ZO ZO ZO / PB NS PS PS PS PS PB / PB PM PM PM PS PS PB"""


def _table(text):
    return [row.split() for row in text.replace('\n', ' ').split('/')]


@pytest.fixture(scope='module')
def fis():
    return PaperFuzzySystem()


def _skfuzzy_system():
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    # The input universes hold every peak (interpolating a triangle between them is exact); the
    # outputs' (step 0.025) also the midpoints between peaks. scikit-fuzzy adds the clip points
    # and integrates the sampled aggregate piecewise linearly: its own error is about 2e-4.
    e = ctrl.Antecedent(np.linspace(-6, 6, 13), 'E')
    ec = ctrl.Antecedent(np.linspace(-6, 6, 13), 'EC')
    kp = ctrl.Consequent(np.linspace(-3, 3, 241), 'dKp', defuzzify_method='centroid')
    kd = ctrl.Consequent(np.linspace(-3, 3, 241), 'dKd', defuzzify_method='centroid')
    for var, lo, step in ((e, -6, 2), (ec, -6, 2), (kp, -3, 1), (kd, -3, 1)):
        for i, name in enumerate(NAMES):
            peak = lo + i * step
            var[name] = fuzz.trimf(var.universe, [max(peak - step, lo), peak,
                                                  min(peak + step, -lo)])
    rules = []
    for out, table in ((kp, _table(PAPER_KP)), (kd, _table(PAPER_KD))):
        for i, row in enumerate(table):
            for j, cons in enumerate(row):
                rules.append(ctrl.Rule(e[NAMES[i]] & ec[NAMES[j]], out[cons]))
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


@pytest.mark.filterwarnings('ignore::DeprecationWarning')
def test_matches_scikit_fuzzy_at_10000_random_points(fis):
    rng = np.random.default_rng(7)
    x = rng.uniform(-6, 6, 10031)       # + 169 grid points: 6 equal batches of 1700
    y = rng.uniform(-6, 6, 10031)
    # include the corners of the rule grid and the universe's ends
    grid = np.linspace(-6, 6, 13)
    x = np.concatenate([x, np.repeat(grid, 13)])
    y = np.concatenate([y, np.tile(grid, 13)])
    sim = _skfuzzy_system()
    ref_kp, ref_kd = [], []
    for part in np.array_split(np.arange(x.size), 6):    # its array mode is superlinear in n
        sim.input['E'] = x[part]
        sim.input['EC'] = y[part]
        sim.compute()
        ref_kp.append(sim.output['dKp'])
        ref_kd.append(sim.output['dKd'])
    dkp, dkd = fis.infer(x, y)
    assert np.max(np.abs(dkp - np.concatenate(ref_kp))) <= 1e-3
    assert np.max(np.abs(dkd - np.concatenate(ref_kd))) <= 1e-3


@pytest.mark.parametrize('i', range(7))
@pytest.mark.parametrize('j', [0, 2, 3, 5, 6])
def test_rule_table_cells(fis, i, j):
    """
    At the peaks E_i, EC_j only rule (i, j) fires, fully.

    The output is its consequent's centroid (a peak; the half-triangle end sets: -3 + 1/3 and
    3 - 1/3).
    """
    centroid = {n: float(k - 3) for k, n in enumerate(NAMES)}
    centroid['NB'], centroid['PB'] = -3 + 1 / 3, 3 - 1 / 3
    dkp, dkd = fis.infer(np.array([-6.0 + 2 * i]), np.array([-6.0 + 2 * j]))
    assert dkp[0] == pytest.approx(centroid[_table(PAPER_KP)[i][j]], abs=1e-12)
    assert dkd[0] == pytest.approx(centroid[_table(PAPER_KD)[i][j]], abs=1e-12)


def test_between_two_rules_the_output_is_the_two_sets_centroid(fis):
    """
    Check E = ZO, EC halfway between ZO and PS.

    Rules (ZO, ZO) -> dKp ZO and (ZO, PS) -> dKp NS fire at 1/2; the union of ZO and NS
    clipped at 1/2 is symmetric about -1/2.
    """
    dkp, _ = fis.infer(np.array([0.0]), np.array([1.0]))
    assert dkp[0] == pytest.approx(-0.5, abs=1e-12)


def test_inputs_saturate_at_the_universe_ends(fis):
    big = np.array([100.0, -1e9, 7.0, -6.5])
    ends = np.clip(big, -6, 6)
    for a, b in ((big, big[::-1]), (big, ends[::-1])):
        np.testing.assert_array_equal(np.stack(fis.infer(a, b)),
                                      np.stack(fis.infer(ends, ends[::-1])))


def test_memberships_are_a_partition_of_unity(fis):
    x = np.linspace(-6, 6, 1201)
    mu = fis.memberships(x)
    np.testing.assert_allclose(mu.sum(axis=1), 1.0, atol=1e-12)
    assert np.all((mu > 0).sum(axis=1) <= 2)


def test_outputs_stay_in_the_output_universe_and_keep_shape(fis):
    e = np.random.default_rng(1).uniform(-8, 8, (4, 5))
    dkp, dkd = fis.infer(e, e.T.copy().reshape(4, 5))
    assert dkp.shape == (4, 5) and dkd.shape == (4, 5)
    assert np.all(np.abs(dkp) <= 3) and np.all(np.abs(dkd) <= 3)


def test_six_joint_inference_is_fast(fis):
    """Not a benchmark (bench.py is): a loose guard against an accidental O(grid) path."""
    e = np.linspace(-5, 5, 6)
    fis.infer_flat(e, -e)
    t0 = time.perf_counter()
    for _ in range(200):
        fis.infer_flat(e, -e)
    assert (time.perf_counter() - t0) / 200 < 2e-3


def test_surface_cli_writes_csv_and_png(tmp_path):
    assert surface.main(['--out', str(tmp_path)]) == 0
    with open(tmp_path / 'fuzzy_surface.csv', newline='') as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ['e', 'ec', 'dkp', 'dkd']
    assert len(rows) == 121 * 121
    grid = {(round(float(r['e']), 1), round(float(r['ec']), 1)) for r in rows}
    assert len(grid) == 121 * 121 and (-6.0, -6.0) in grid and (6.0, 6.0) in grid
    fis = PaperFuzzySystem()
    for r in rows[::997]:
        dkp, dkd = fis.infer(np.array([float(r['e'])]), np.array([float(r['ec'])]))
        assert float(r['dkp']) == pytest.approx(dkp[0], abs=1e-9)
        assert float(r['dkd']) == pytest.approx(dkd[0], abs=1e-9)
    for name in ('fuzzy_surface_dkp.png', 'fuzzy_surface_dkd.png'):
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10000


def test_surface_cli_reports_an_unwritable_directory(tmp_path, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    assert surface.main(['--out', str(blocker / 'sub')]) != 0
    assert 'cannot' in capsys.readouterr().err


# ------------------------------------------------------------------------------ lookup table
def _off_grid_points(rng):
    """
    Return E, EC all over the universe, at its kinks and beyond it.

    Random; near the unit lines E, EC = -6, -5, ..., 6 (the sets' peaks and half-way lines,
    the table's cell edges) and near the unit squares' diagonals (E - EC or E + EC an integer:
    the kinks inside the squares, the table's triangle edges), on both sides; a grid of 8 x 8
    points in every unit square (the centroids of both triangles among them); dense along the
    universe's edges, where the clip levels are small; at and beyond the edges.
    """
    offsets = np.array([0.0, 1e-12, 1e-9, 1e-6, 1e-3, 0.0123, 0.25])
    lines = np.concatenate([k + s * offsets for k in np.arange(-6.0, 7.0) for s in (-1, 1)])
    other = rng.uniform(-6.5, 6.5, lines.size)
    e = [rng.uniform(-6.5, 6.5, 60000), lines, other]
    ec = [rng.uniform(-6.5, 6.5, 60000), other, lines]
    # diagonals: E - EC or E + EC an integer, off by a little
    t = rng.uniform(-6.0, 6.0, 8000)
    k = rng.integers(-11, 12, 8000).astype(float)
    d = rng.choice(offsets, 8000) * rng.choice([-1.0, 1.0], 8000)
    e += [t, t]
    ec += [t - k + d, k - t + d]
    # 8 x 8 points in every unit square, and the centroids of its two triangles
    corner = np.arange(12) - 6.0
    ci, cj = np.meshgrid(corner, corner, indexing='ij')
    for a, b in [(1 / 3, 2 / 3), (2 / 3, 1 / 3), (1 / 3, 1 / 3), (2 / 3, 2 / 3)] + \
            [((i + 0.5) / 8, (j + 0.5) / 8) for i in range(8) for j in range(8)]:
        e.append((ci + a).ravel())
        ec.append((cj + b).ravel())
    # along each edge of the universe, across its first unit
    along = rng.uniform(-6.0, 6.0, 4000)
    across = np.concatenate([-6.0 + np.geomspace(1e-9, 1.0, 2000), 6.0 - np.geomspace(1e-9, 1.0,
                                                                                         2000)])
    e += [along, across]
    ec += [across, along]
    edges = np.array([-np.inf, -1e9, -7.0, -6.0 - 1e-9, -6.0, -6.0 + 1e-9, 6.0 - 1e-9, 6.0,
                      6.0 + 1e-9, 7.0, 1e9, np.inf])
    ee, ecc = np.meshgrid(edges, np.concatenate([edges, rng.uniform(-6, 6, 10)]))
    e += [ee.ravel(), ecc.ravel()]
    ec += [ecc.ravel(), ee.ravel()]
    return np.concatenate(e), np.concatenate(ec)


def test_lookup_table_is_the_inference_to_rounding(fis, rng):
    """
    Check the table against the exact inference over the whole (E, EC) plane and beyond it.

    The table evaluates the inference's own closed form per triangle (FuzzyTable): both outputs
    are within TABLE_ERROR_BOUND = 1e-12 fuzzy units of it (about 1e-13 measured) at about
    95,000 points, random and at every kind of kink; 1e-12 units is 1e-11 % of a base gain.
    """
    table = fis.table()
    e, ec = _off_grid_points(rng)
    assert e.size > 90000
    dkp, dkd = table.infer(e, ec)
    ref_kp, ref_kd = fis.infer(e, ec)
    assert np.max(np.abs(dkp - ref_kp)) <= TABLE_ERROR_BOUND
    assert np.max(np.abs(dkd - ref_kd)) <= TABLE_ERROR_BOUND
    # and at the unit grid's nodes (every corner of every triangle)
    nodes = np.linspace(-6, 6, 13)
    ne, nec = np.meshgrid(nodes, nodes)
    np.testing.assert_allclose(np.stack(table.infer(ne, nec)), np.stack(fis.infer(ne, nec)),
                               rtol=0, atol=TABLE_ERROR_BOUND)


def test_lookup_table_keeps_the_rule_cells_and_the_saturation(fis):
    """
    At the rule grid's points (table nodes) the table gives the rules' consequents.

    Beyond the universe it saturates as the inference does.
    """
    table = fis.table()
    peaks = np.linspace(-6, 6, 7)
    pe, pec = np.meshgrid(peaks, peaks, indexing='ij')
    np.testing.assert_allclose(np.stack(table.infer(pe, pec)), np.stack(fis.infer(pe, pec)),
                               rtol=0, atol=1e-12)
    big = np.array([100.0, -1e9, 7.0, -6.5])
    np.testing.assert_array_equal(np.stack(table.infer(big, big[::-1])),
                                  np.stack(table.infer(np.clip(big, -6, 6),
                                                       np.clip(big[::-1], -6, 6))))


def test_the_tables_gains_are_its_lookup_through_the_tuners_formula(fis, rng):
    """FuzzyTable.gains (the control loop's one pass) equals lookup, then k + s u, >= 0."""
    table = fis.table()
    for _ in range(200):
        e, ec = rng.normal(scale=0.02, size=6).tolist(), rng.normal(scale=0.5, size=6).tolist()
        ke, kec = rng.uniform(0, 400, 6).tolist(), rng.uniform(0, 20, 6).tolist()
        kp, kd = rng.uniform(0, 1000, 6).tolist(), rng.uniform(0, 100, 6).tolist()
        sp, sd = rng.uniform(0, 500, 6).tolist(), rng.uniform(0, 50, 6).tolist()
        up, ud = table.lookup(e, ec, ke, kec)
        kmp = [max(k + s * u, 0.0) for k, s, u in zip(kp, sp, up)]
        kmd = [max(k + s * u, 0.0) for k, s, u in zip(kd, sd, ud)]
        assert table.gains(e, ec, ke, kec, kp, sp, kd, sd) == (kmp, kmd)


def test_the_table_is_built_once_per_rule_base(fis):
    assert PaperFuzzySystem().table() is fis.table()
    assert PaperFuzzySystem(table_kd=TABLE_KP).table() is not fis.table()


def test_the_table_refuses_a_surface_not_of_its_closed_form(fis, monkeypatch):
    """A surface with a product of E and EC inside a triangle (not this system's) is refused."""
    exact = fis.aggregate

    def bent(e, ec):
        am = exact(e, ec)
        return am + 1e-3 * np.repeat(np.sin(3 * np.asarray(e)) * np.asarray(ec), 2)[:, None]

    monkeypatch.setattr(fis, 'aggregate', bent)
    with pytest.raises(ValueError, match='closed form'):
        FuzzyTable(fis)
