"""The monolithic models against each other and against the component models."""
import numpy as np
import pytest

from pneumatic_suspension.config import load_model
from pneumatic_suspension.excitation import Sine
from pneumatic_suspension.physics.monolithic import BergParameters
from pneumatic_suspension.simulation import simulate


def _force_of(name, signal, cycles=4):
    result = simulate(load_model(model=name), signal, cycles * signal.period_s, 1e-3)
    mask = result.last_cycle(signal.period_s)
    return result.outputs['bellow_force_N'][mask], result.summary(signal.period_s)


def test_berg_parameters_from_the_geometry_are_the_linearised_air_system():
    model = load_model(model='equivalent_mechanical')
    p = model.berg
    gamma, p0, S = 1.4, 4e5, 0.13
    k_bellow = gamma * p0 * S * S / 11.6e-3
    assert p.parallel_stiffness_N_m == pytest.approx(gamma * p0 * S * S / (11.6e-3 + 27e-3))
    assert p.parallel_stiffness_N_m + p.series_stiffness_N_m == pytest.approx(k_bellow)
    assert p.damping_exponent == 2.0
    assert isinstance(p, BergParameters)


@pytest.mark.parametrize('frequency', [2.0, 10.0])
def test_equivalent_mechanical_matches_the_oscillating_air_mass_at_small_amplitude(frequency):
    signal = Sine(0.001, frequency)
    f_oam, _ = _force_of('oscillating_air_mass', signal)
    f_em, _ = _force_of('equivalent_mechanical', signal)
    amplitude = 0.5 * np.ptp(f_oam)
    assert np.max(np.abs(f_em - f_oam)) < 0.02 * amplitude


def test_oscillating_air_mass_matches_the_incompressible_differential_pipe_at_small_amplitude():
    signal = Sine(0.001, 10.0)
    f_oam, _ = _force_of('oscillating_air_mass', signal)
    f_pipe, _ = _force_of('incompressible_differential', signal)
    assert np.max(np.abs(f_pipe - f_oam)) < 0.02 * 0.5 * np.ptp(f_oam)


@pytest.mark.parametrize('name', ['oscillating_air_mass', 'equivalent_mechanical',
                                  'fanno_differential', 'incompressible_algebraic'])
def test_slow_excitation_sees_bellow_and_tank_in_series(name):
    _, summary = _force_of(name, Sine(0.005, 0.1), cycles=2)
    k_series = 1.4 * 4e5 * 0.13 ** 2 / (11.6e-3 + 27e-3)
    assert summary['dynamic_stiffness_N_m'] == pytest.approx(k_series, rel=0.02)
    assert abs(summary['loss_angle_deg']) < 2.0
