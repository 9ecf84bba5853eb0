"""Heating under sustained excitation: the wall exchange settles it, or the runaway is flagged.

The pipe dissipates the bellow's work in the air; the wall takes heat out at
``h A (T - T_wall)``. Settled, the two balance over a cycle: that is checked
here on the energy, not only on the temperature. Where they cannot balance
(free convection at 10 Hz, adiabatic chambers) the air heats ever faster and
:class:`ThermalRunawayMonitor` must say so; where they do, it must stay quiet.
"""
import numpy as np
import pytest

from pneumatic_suspension.cli import main
from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.components.chamber import (
                                                             DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT,
                                                             DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT)
from pneumatic_suspension.studies.simulation import simulate


def _run(h_bellow, h_tank, frequency, duration_s, amplitude=0.02):
    model = load_model(model='fanno_differential', overrides={
        'bellow.heat_transfer_coefficient_W_m2K': h_bellow,
        'tank.heat_transfer_coefficient_W_m2K': h_tank})
    return model, simulate(model, Sine(amplitude, frequency), duration_s, 1e-3)


def test_the_default_wall_exchange_settles_the_papers_10_Hz_test_on_its_energy():
    model, result = _run(DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT,
                         DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT, 10.0, 20.0)
    last = result.time_s >= 18.0                       # twenty cycles, settled
    out = {name: values[last] for name, values in result.outputs.items()}
    # The bellow's work on the air, -p dV/dt = p (dV/dz) z_dot, and the heat the walls take.
    work_W = np.mean(out['bellow_pressure_Pa'] * 0.13 * result.crushing_rate_m_s[last])
    bellow, tank = model.chambers
    heat_W = np.mean(bellow.row[3] * (out['bellow_temperature_K'] - 293.0)
                     + tank.row[3] * (out['tank_temperature_K'] - 293.0))
    assert work_W > 500.0                              # the 10 Hz test dissipates kilowatts
    assert heat_W == pytest.approx(work_W, rel=0.02)   # balanced: settled
    halves = np.split(out['bellow_temperature_K'][:-1], 2)
    assert abs(np.mean(halves[1]) - np.mean(halves[0])) < 0.05
    assert np.max(result.outputs['bellow_temperature_K']) < 293.0 + 100.0
    assert result.thermal_warning() is None


def test_free_convection_runs_away_at_10_Hz_and_the_warning_says_so():
    _, result = _run(10.0, 10.0, 10.0, 20.0)
    warning = result.thermal_warning()
    assert warning is not None and 'thermal runaway: the bellow air heated' in warning
    means = [np.mean(result.outputs['bellow_temperature_K'][k * 2000:(k + 1) * 2000])
             for k in range(10)]
    rises = np.diff(means)
    assert np.all(rises[3:] > rises[2:-1])             # heating faster and faster
    assert means[-1] > 273.15 + 500.0


@pytest.mark.parametrize('frequency', [1.0, 10.0])
def test_adiabatic_air_heats_every_cycle_and_the_warning_says_so(frequency):
    _, result = _run(0.0, 0.0, frequency, 12.0)
    period = int(round(1e3 / frequency))
    cycles = [np.mean(result.outputs['bellow_temperature_K'][k * period:(k + 1) * period])
              for k in range(1, int(12 * frequency))]
    assert all(b > a for a, b in zip(cycles, cycles[1:]))
    assert result.thermal_warning() is not None


def test_weak_exchange_that_still_settles_raises_no_warning():
    # 3 W/(m^2 K) at 1 Hz: settles some 15 K up, within a minute.
    _, result = _run(3.0, 3.0, 1.0, 30.0)
    assert result.thermal_warning() is None


def test_simulate_prints_the_warning_and_records_it_in_the_summary(tmp_path, capsys):
    assert main(['simulate', '--set', 'bellow.heat_transfer_coefficient_W_m2K=10',
                 '--set', 'tank.heat_transfer_coefficient_W_m2K=10', '--frequency', '10',
                 '--cycles', '150', '--no-plots', '--quiet', '--out-dir', str(tmp_path),
                 '--summary-json', str(tmp_path / 'summary.json')]) == 0
    assert 'warning: fanno_differential at' in capsys.readouterr().err
    summary = (tmp_path / 'summary.json').read_text()
    assert '"thermal_runaway": "fanno_differential at' in summary
