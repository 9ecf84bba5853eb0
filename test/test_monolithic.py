"""The monolithic models against each other and against the component models."""
import math

import numpy as np
import pytest

from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.studies.simulation import simulate


def _force_of(name, signal, cycles=4):
    result = simulate(load_model(model=name), signal, cycles * signal.period_s, 1e-3)
    mask = result.last_cycle(signal.period_s)
    return result.outputs['bellow_force_N'][mask], result.summary(signal.period_s)


def test_berg_parameters_from_the_geometry_are_the_linearised_air_system():
    # Table 1 by hand: the air at rest, rho = p0 / (R T0); the pipe's section
    # and its air column; the paper's lambda = 0.03567 and the exit loss 1.
    p = load_model(model='equivalent_mechanical').berg
    gamma, p0, S, V_b, V_t = 1.4, 4e5, 0.13, 11.6e-3, 27e-3
    rho = p0 / (287.058 * 293.0)                                  # 4.756 kg/m^3
    A_p = math.pi * 0.018 ** 2 / 4                                # 2.545e-4 m^2
    share = V_t / (V_b + V_t)                                     # 0.6995
    k_bellow = gamma * p0 * S * S / V_b                           # 816 kN/m
    assert p.parallel_stiffness_N_m == pytest.approx(gamma * p0 * S * S / (V_b + V_t))
    assert p.series_stiffness_N_m == pytest.approx(share * k_bellow)
    assert p.parallel_stiffness_N_m + p.series_stiffness_N_m == pytest.approx(k_bellow)
    # The 1.21 g column seen through (S / A_p)^2 = 2.61e5, times share^2 = 0.489: 154.5 kg.
    assert p.mass_kg == pytest.approx(share ** 2 * rho * A_p * 1.0 * (S / A_p) ** 2, rel=1e-9)
    assert p.mass_kg == pytest.approx(154.5, abs=0.1)
    # The turbulent loss, (rho / 2)(lambda L / d + zeta) through (S / A_p)^2 S: [N s^2/m^2].
    lam = 0.03567
    c = share ** 3 * 0.5 * rho * (lam * 1.0 / 0.018 + 1.0) * S ** 3 / A_p ** 2
    assert p.damping_coefficient == pytest.approx(c, rel=1e-4)
    assert p.damping_exponent == 2.0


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


def test_equivalent_mechanical_has_no_tank_pressure_once_its_mass_displaces_the_tank():
    """A fit's trial can swing w beyond the tank: NaN, not a complex number or an error."""
    model = load_model(overrides={'model': 'equivalent_mechanical'})
    share = model._displaced_volume_per_w
    beyond = 1.1 * model.geometry.tank.volume_m3 / share
    outputs = model.outputs(0.0, [beyond, 0.0], [0.0, 0.0])
    assert math.isnan(outputs['tank_pressure_Pa'])
    assert math.isfinite(outputs['bellow_force_N'])
