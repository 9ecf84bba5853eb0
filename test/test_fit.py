"""The equivalent mechanical model fitted to a sweep of the nonlinear one."""
import numpy as np
import pytest
import yaml

from pneumatic_suspension.cli import main as cli
from pneumatic_suspension.configuration import find_config_file, load_model, read_config
from pneumatic_suspension.studies.fit import FITTED, _curves, _residuals, fit_equivalent_mechanical
from pneumatic_suspension.studies.sweep import CIRCUIT, grid, run_sweep

CAR = str(find_config_file().parent / 'car.yaml')


def test_the_fit_reproduces_the_sweep_better_than_the_linearisation():
    """At 20 mm the pipe's quadratic loss is far from small-amplitude: the fit moves."""
    raw = read_config(find_config_file())
    sweep = run_sweep(raw, grid(['fanno_differential'], [0.5, 2.0, 8.0], [0.02]), 2, 1e-3)
    targets = [(r.row['frequency_Hz'], r.row['amplitude_m'], r.row['dynamic_stiffness_N_m'],
                r.row['loss_angle_deg']) for r in sweep]
    fit = fit_equivalent_mechanical(raw, targets, cycles=2)
    start = _residuals(_curves(raw, {}, [np.log([fit.start[k] for k in FITTED])], targets, 2,
                               1e-3)[0], targets)
    fitted = _residuals(_curves(raw, {}, [np.log([fit.parameters[k] for k in FITTED])],
                                targets, 2, 1e-3)[0], targets)
    assert np.linalg.norm(fitted) < 0.5 * np.linalg.norm(start)
    assert fit.stiffness_rms_error < 0.02 and fit.loss_angle_rms_error_deg < 1.0
    for f, a, k, fitted_k, loss, fitted_loss in fit.points:
        assert fitted_k == pytest.approx(k, rel=0.03)
        assert fitted_loss == pytest.approx(loss, abs=1.5)


def test_fit_writes_a_configuration_the_package_takes(tmp_path, capsys):
    out = tmp_path / 'em.yaml'
    status = cli(['fit', '--frequencies', '0.5,4', '--amplitudes', '0.005', '--cycles', '2',
                  '--quiet', '--out', str(out), '--png', str(tmp_path / 'fit.png')])
    assert status == 0, capsys.readouterr().err
    assert (tmp_path / 'fit.png').stat().st_size > 10_000
    text = out.read_text()
    assert text.startswith('# The equivalent mechanical model fitted')
    assert 'Fit error: stiffness' in text
    model = load_model(out)
    assert model.name == 'equivalent_mechanical'
    fitted = yaml.safe_load(text)['equivalent_mechanical']
    assert model.berg.series_stiffness_N_m == fitted['series_stiffness_N_m']


def test_fit_carries_away_an_airspring_of_a_car(tmp_path, capsys):
    """config/car.yaml's airspring 1L (its pipe, its reservoir, the circuit's pressure), its
    neighbours held: a one-airspring configuration whose model reproduces the car's."""
    out = tmp_path / '1L.yaml'
    status = cli(['fit', '--config', CAR, '--airspring', '1L', '--frequencies', '0.5,3',
                  '--amplitudes', '0.01', '--quiet', '--out', str(out)])
    assert status == 0, capsys.readouterr().err
    text = out.read_text()
    assert 'airspring 1L of' in text
    model = load_model(out)
    fitted = yaml.safe_load(text)
    assert model.name == 'equivalent_mechanical'
    assert fitted['initial_pressure_Pa'] == 591825.0 and fitted['tank']['volume_m3'] == 0.04
    sweep = run_sweep(read_config(CAR), grid([CIRCUIT], [0.5, 3.0], [0.01], airsprings=['1L']),
                      3, 1e-3)
    again = run_sweep(fitted, grid(['equivalent_mechanical'], [0.5, 3.0], [0.01]), 3, 1e-3)
    for car, equivalent in zip(sweep, again):
        assert equivalent.row['dynamic_stiffness_N_m'] == pytest.approx(
            car.row['dynamic_stiffness_N_m'], rel=0.05)


@pytest.mark.parametrize('arguments, message', [
    (['--config', CAR, '--airspring', '2L'], 'airspring 2L: its bellow has an orifice'),
    (['--config', CAR], '--airspring: fit characterises one airspring'),
    (['--model', 'equivalent_mechanical'], 'the nonlinear model to fit to'),
    (['--amplitudes', '0.5'], '--amplitude 0.5 m'),
    (['--frequencies', 'fast'], '--frequencies'),
])
def test_fit_mistakes_are_one_line(arguments, message, tmp_path, capsys):
    status = cli(['fit', '--quiet', '--out', str(tmp_path / 'x.yaml'), *arguments])
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1
