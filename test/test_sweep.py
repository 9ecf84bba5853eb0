"""The frequency characterisation sweep: its limits against theory, its table, its mistakes."""
import csv

import pytest

from pneumatic_suspension.cli import main as cli
from pneumatic_suspension.config import find_config_file, read_config, validate
from pneumatic_suspension.sweep import grid, run_sweep, static_stiffness_limits


def _adiabatic_table1():
    raw = read_config(find_config_file())
    for chamber in ('bellow', 'tank'):
        raw.setdefault(chamber, {})['heat_transfer_coefficient_W_m2K'] = 0.0
    return raw


@pytest.mark.parametrize('model', ['fanno_differential', 'incompressible_differential'])
def test_small_amplitude_stiffness_tends_to_the_isentropic_limits(model):
    """Slow: the tank joins the bellow, gamma p A^2 / (V_b + V_t); fast: it is cut off,
    gamma p A^2 / V_b; the loss angle peaks between (Table 1, adiabatic, 1 mm)."""
    raw = _adiabatic_table1()
    low, high = static_stiffness_limits(validate(raw, {'model': model}))
    assert high / low == pytest.approx((11.6e-3 + 27e-3) / 11.6e-3)
    results = run_sweep(raw, grid([model], [0.05, 10.0, 200.0], [0.001]), cycles=3,
                        step_s=1e-3)
    slow, middle, fast = (r.row for r in results)
    assert slow['dynamic_stiffness_N_m'] == pytest.approx(low, rel=5e-3)
    assert fast['dynamic_stiffness_N_m'] == pytest.approx(high, rel=1e-2)
    assert middle['loss_angle_deg'] > 10.0 > max(abs(slow['loss_angle_deg']),
                                                  abs(fast['loss_angle_deg']))
    # The loop of the last cycle, sampled evenly: 200 points and the closing one.
    assert len(results[0].crushing_m) == 201
    assert results[0].crushing_m.max() == pytest.approx(0.001, rel=1e-3)


def test_sweep_writes_a_row_per_point_and_the_figures(tmp_path, capsys):
    status = cli(['sweep', '--frequencies', '0.5,2', '--amplitudes', '0.002,0.01',
                  '--vary', 'pipe.diameter_m=0.012,0.025', '--cycles', '2', '--quiet',
                  '--out-dir', str(tmp_path)])
    assert status == 0, capsys.readouterr().err
    with open(tmp_path / 'sweep.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 2 * 2 * 2
    assert {'model', 'frequency_Hz', 'amplitude_m', 'pipe.diameter_m',
            'dynamic_stiffness_N_m', 'loss_angle_deg', 'force_amplitude_N'} <= set(rows[0])
    assert {(float(r['frequency_Hz']), float(r['amplitude_m']), float(r['pipe.diameter_m']))
            for r in rows} == {(f, a, d) for f in (0.5, 2.0) for a in (0.002, 0.01)
                               for d in (0.012, 0.025)}
    # A wider pipe damps less at 2 Hz: the varied key reaches the model.
    loss = {float(r['pipe.diameter_m']): float(r['loss_angle_deg']) for r in rows
            if r['frequency_Hz'] == '2.0' and r['amplitude_m'] == '0.002'}
    assert loss[0.012] > 2.0 * loss[0.025]
    for figure in ('sweep.png', 'loops.png'):
        assert (tmp_path / figure).stat().st_size > 10_000


@pytest.mark.parametrize('arguments, message', [
    (['--vary', 'pipe.colour=1,2'], "'pipe.colour' is not a configuration key"),
    (['--vary', 'pipe.diameter_m=0.01,nan'], '--vary pipe.diameter_m'),
    (['--frequencies', '0,1'], '--frequencies'),
    (['--frequencies', '1:10:0'], 'first:last:count'),
    (['--amplitudes', '0.5'], '--amplitude 0.5 m: the crushing must stay inside'),
    (['--vary', 'pipe.diameter_m=-1'], 'pipe.diameter_m = -1.0'),
    (['--frequencies', '1e-4'], 'steps: more than'),
    (['--frequencies', '0.01', '--vary', 'pipe.diameter_m=0.01:0.03:300',
      '--vary', 'tank.volume_m3=0.01:0.05:100'], '30000 points'),
    (['--vary', 'pipe.diameter_m=0.01:0.03:5000', '--vary', 'tank.volume_m3=0.01:0.05:5000'],
     '25000000 points: more than 100000'),
    (['--frequencies', '1:10:1000000000'], 'at most 10000'),
])
def test_sweep_mistakes_are_one_line(arguments, message, tmp_path, capsys):
    status = cli(['sweep', '--quiet', '--out-dir', str(tmp_path), *arguments])
    err = capsys.readouterr().err
    assert status == 2 and message in err and 'Traceback' not in err
    assert len(err.strip().splitlines()) == 1


def test_a_sweep_on_a_local_dask_cluster_gives_the_same_numbers():
    """Two worker processes on this machine, the groups of points their tasks."""
    from distributed import Client, LocalCluster
    raw = read_config(find_config_file())
    points = grid(['fanno_differential'], [0.5, 3.0], [0.002],
                  {'pipe.diameter_m': [0.012, 0.025]})
    here = run_sweep(raw, points, cycles=2, step_s=1e-3)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        fractions = []
        there = run_sweep(raw, points, cycles=2, step_s=1e-3, client=client,
                          progress=fractions.append)
    assert [r.row for r in there] == [r.row for r in here]
    assert sorted(fractions) == fractions and fractions[-1] == 1.0
