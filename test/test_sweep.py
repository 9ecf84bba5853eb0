"""The frequency characterisation sweep: its limits against theory, its table, its mistakes."""
import csv

import pytest
import yaml

from pneumatic_suspension.cli import main as cli
from pneumatic_suspension.configuration import find_config_file, read_config, validate
from pneumatic_suspension.studies.sweep import (CIRCUIT, Settling, grid, run_sweep,
                                                static_stiffness_limits)

CAR = str(find_config_file().parent / 'car.yaml')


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
    (['--frequencies', '0.01', '--vary', 'pipe.diameter_m=0.01:0.03:300', '--max-cycles', '5',
      '--vary', 'tank.volume_m3=0.01:0.05:100'], '30000 points'),
    (['--frequencies', '0.01'], 'fewer --max-cycles'),
    (['--cycles', '8', '--max-cycles', '4'], '--max-cycles 4: fewer than --cycles 8'),
    (['--airspring', '1L'], '--airspring and --gain: for a circuit configuration'),
    (['--config', CAR, '--airspring', '9X'], '--airspring 9X: not an airspring of this circuit'),
    (['--config', CAR, '--airspring', ','], "--airspring ',': expected airspring names"),
    (['--config', CAR, '--gain', '1R'], "--gain '1R': expected NAME=G"),
    (['--config', CAR, '--gain', '1R=nan'], "--gain '1R=nan'"),
    (['--config', CAR, '--airspring', '1L', '--gain', '1L=2'], '1L is characterised'),
    (['--config', CAR, *(f'--gain={a}=1' for a in ('1L', '1R', '2L', '2R'))],
     'every airspring has a gain'),
    (['--config', CAR, '--vary', 'pipe.length_m=1,2'], '--vary: for a one-airspring'),
    (['--config', CAR, '--set', 'pipe.length_m=2'], '--set: for a one-airspring'),
    (['--config', CAR, '--amplitudes', '0.05', '--gain', '1R=2'], '--amplitude 0.1 m'),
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


def _table1_with_heat_exchange():
    raw = read_config(find_config_file())
    for chamber, h in (('bellow', 100.0), ('tank', 50.0)):
        raw.setdefault(chamber, {})['heat_transfer_coefficient_W_m2K'] = h
    return raw


def test_a_point_cycles_until_its_last_two_cycles_agree():
    """With heat exchange, a 20 mm point at 3 Hz warms for tens of cycles; it is reported
    from the first cycle that agrees with the one before, and the same number of cycles
    run at a fixed count gives that very row, whatever points share its batch."""
    raw = _table1_with_heat_exchange()
    settling = Settling(min_cycles=2, max_cycles=200, tolerance=1e-3)
    alone = run_sweep(raw, grid(['fanno_differential'], [3.0], [0.02]), settling, 1e-3)[0].row
    assert alone['settled'] and alone['cycle_change'] <= 1e-3
    assert alone['cycles'] > 5
    fixed = run_sweep(raw, grid(['fanno_differential'], [3.0], [0.02]), alone['cycles'],
                      1e-3)[0].row
    assert fixed == alone
    # Beside a point that settles sooner (1 mm) and leaves the batch first.
    together = run_sweep(raw, grid(['fanno_differential'], [3.0], [0.001, 0.02]), settling,
                         1e-3)
    small, large = (r.row for r in together)
    assert large == alone and small['cycles'] < large['cycles']
    # Stopped at 5 cycles, the point was still 1 % of its stiffness away.
    early = run_sweep(raw, grid(['fanno_differential'], [3.0], [0.02]), 5, 1e-3)[0].row
    assert not early['settled'] and early['cycle_change'] > 1e-3
    assert abs(early['dynamic_stiffness_N_m'] / alone['dynamic_stiffness_N_m'] - 1) > 0.005


def test_an_adiabatic_point_that_never_settles_is_marked_and_warned(tmp_path, capsys):
    """Table 1's adiabatic chambers heat without bound at 20 mm, 10 Hz."""
    status = cli(['sweep', '--frequencies', '10', '--amplitudes', '0.001,0.02',
                  '--max-cycles', '8', '--quiet', '--no-plots', '--out-dir', str(tmp_path)])
    err = capsys.readouterr().err
    assert status == 0, err
    with open(tmp_path / 'sweep.csv', newline='') as stream:
        rows = {float(r['amplitude_m']): r for r in csv.DictReader(stream)}
    assert rows[0.001]['settled'] == 'True' and rows[0.02]['settled'] == 'False'
    assert rows[0.02]['cycles'] == '8'
    warning = [line for line in err.splitlines() if line.startswith('warning:')]
    assert len(warning) == 1 and '1 of 2 points did not settle in 8 cycles' in warning[0]
    assert 'adiabatic' in warning[0]


def test_the_pipe_length_option_reaches_the_sweep(tmp_path, capsys):
    loss = {}
    for length in ('1', '3'):
        assert cli(['sweep', '--frequencies', '3', '--pipe-length', length, '--quiet',
                    '--no-plots', '--out-dir', str(tmp_path / length)]) == 0
        with open(tmp_path / length / 'sweep.csv', newline='') as stream:
            loss[length] = float(next(csv.DictReader(stream))['loss_angle_deg'])
    assert loss['3'] != pytest.approx(loss['1'], rel=0.05)


def test_a_cars_airsprings_each_characterised(tmp_path, capsys):
    """config/car.yaml: bogie 1 damps through pipes, bogie 2 through orifices; left and right
    alike."""
    status = cli(['sweep', '--config', CAR, '--frequencies', '0.5,3', '--amplitudes', '0.01',
                  '--quiet', '--out-dir', str(tmp_path)])
    assert status == 0, capsys.readouterr().err
    with open(tmp_path / 'sweep.csv', newline='') as stream:
        rows = {(r['airspring'], float(r['frequency_Hz'])): r for r in csv.DictReader(stream)}
    assert {a for a, _ in rows} == {'1L', '1R', '2L', '2R'}
    for (airspring, f), row in rows.items():
        assert row['model'] == CIRCUIT and row['settled'] == 'True'
        mirror = rows[(airspring[0] + {'L': 'R', 'R': 'L'}[airspring[1]], f)]
        assert float(row['dynamic_stiffness_N_m']) == pytest.approx(
            float(mirror['dynamic_stiffness_N_m']), rel=1e-6)
        assert float(row['p_tank_max_Pa']) > 5e5 and float(row['peak_mass_flow_kg_s']) > 0
    assert abs(float(rows[('1L', 3.0)]['loss_angle_deg'])
               - float(rows[('2L', 3.0)]['loss_angle_deg'])) > 1.0
    assert (tmp_path / 'sweep.png').stat().st_size > 10_000


SHARED_TANK = """
circuit:
  initial_pressure_Pa: 500000.0
  initial_temperature_K: 293.0
  chambers:
    bellow_a: {kind: bellow, volume_m3: 0.02, volume_gradient_m2: 0.1, effective_area_m2: 0.1}
    bellow_b: {kind: bellow, volume_m3: 0.02, volume_gradient_m2: 0.1, effective_area_m2: 0.1}
    tank: {kind: tank, volume_m3: 0.02}
  connectors:
    pipe_a: {kind: incompressible_algebraic, from: tank, to: bellow_a, length_m: 0.5,
             diameter_m: 0.025}
    pipe_b: {kind: incompressible_algebraic, from: tank, to: bellow_b, length_m: 0.5,
             diameter_m: 0.025}
  airsprings: {a: bellow_a, b: bellow_b}
"""


def test_the_other_airsprings_are_held_or_driven_by_their_gains(tmp_path):
    """Two bellows on one tank: with b driven in phase the tank takes no air from a, which
    is stiffer than with b held; in opposite phase b takes a's air, and a is softer."""
    raw = yaml.safe_load(SHARED_TANK)
    points = grid([CIRCUIT], [0.2], [0.01], airsprings=['a'])
    stiffness = {gain: run_sweep(raw, points, 3, 1e-3, gains={'b': gain})[0].row[
        'dynamic_stiffness_N_m'] for gain in (-1.0, 0.0, 1.0)}
    assert stiffness[1.0] > 1.1 * stiffness[0.0] > 1.1 * stiffness[-1.0]
