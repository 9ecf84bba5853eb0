"""Air properties and the friction laws (Eq. 18, Colebrook-White)."""
import math

import pytest

from pneumatic_suspension.physics.laws.friction import (colebrook_fully_rough, colebrook_white,
                                                        reynolds_number)
from pneumatic_suspension.physics.laws.gas import PerfectGas, air_viscosity


def test_eq18_gives_the_papers_lambda_for_table1_roughness():
    assert colebrook_fully_rough(0.15 / 18) == pytest.approx(0.03567, abs=5e-6)


def test_colebrook_white_tends_to_the_fully_rough_limit_at_high_reynolds():
    relative_roughness = 0.15 / 18
    assert colebrook_white(1e9, relative_roughness) == pytest.approx(
        colebrook_fully_rough(relative_roughness), rel=1e-4)


def test_colebrook_white_satisfies_its_equation():
    lam = colebrook_white(5e4, 1e-3)
    residual = 1 / math.sqrt(lam) + 2 * math.log10(1e-3 / 3.7 + 2.51 / (5e4 * math.sqrt(lam)))
    assert abs(residual) < 1e-10


def test_colebrook_white_is_laminar_below_transition():
    assert colebrook_white(1000.0, 1e-3) == pytest.approx(0.064)


@pytest.mark.parametrize('bad', [0.0, -1e-3, 0.2])
def test_fully_rough_rejects_roughness_out_of_range(bad):
    with pytest.raises(ValueError, match='relative roughness'):
        colebrook_fully_rough(bad)


def test_reynolds_number_of_a_mass_flow():
    # 4 q / (pi d mu) with q = rho V A: Re = rho V d / mu.
    rho, velocity, d, mu = 4.76, 10.0, 0.018, 1.8e-5
    q = rho * velocity * math.pi * d * d / 4
    assert reynolds_number(q, d, mu) == pytest.approx(rho * velocity * d / mu)


def test_air_against_published_values():
    # Dry air at 20 degC and 101.325 kPa: 1.2041 kg/m^3 and 343.2 m/s (ISO 2533
    # standard atmosphere tables); c_p 1.007 kJ/(kg K) at 300 K (Incropera,
    # Table A.4: the perfect gas with gamma 1.4 is 0.3 % under it).
    gas = PerfectGas()
    assert gas.density(101325.0, 293.15) == pytest.approx(1.2041, abs=2e-4)
    assert gas.speed_of_sound(293.15) == pytest.approx(343.2, abs=0.2)
    assert gas.cp == pytest.approx(1007.0, rel=5e-3)
    # Table 1's bellow at rest holds 55.2 g of air (Eq. 6: M = p V / (R T)).
    assert gas.mass(4e5, 293.0, 11.6e-3) == pytest.approx(0.4e6 * 11.6e-3 / (287.058 * 293.0))
    assert gas.mass(4e5, 293.0, 11.6e-3) == pytest.approx(0.05517, abs=1e-5)


def test_air_viscosity_against_tabulated_values():
    # Incropera, Table A.4; Sutherland's law holds to about 1 % there.
    assert air_viscosity(300.0) == pytest.approx(1.846e-5, rel=1e-2)
    assert air_viscosity(400.0) == pytest.approx(2.301e-5, rel=1e-2)
