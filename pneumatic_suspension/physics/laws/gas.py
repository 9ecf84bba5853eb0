"""Air as a calorically perfect gas (the paper's Eq. 6, ``p V = M R T``).

All quantities are SI: Pa, K, kg, m^3, J/(kg K), Pa s.
"""
from dataclasses import dataclass
import math

from .._jit import kernel

#: Specific gas constant of dry air [J/(kg K)].
R_AIR = 287.058
#: Ratio of specific heats of air [-].
GAMMA_AIR = 1.4
#: Standard atmospheric pressure [Pa].
P_ATMOSPHERIC = 101325.0

# Sutherland's law for air (White, Viscous Fluid Flow, Table 1-2).
_SUTHERLAND_MU_REF = 1.716e-5   # [Pa s] at _SUTHERLAND_T_REF
_SUTHERLAND_T_REF = 273.15      # [K]
_SUTHERLAND_S = 110.4           # [K]
_PER_SUTHERLAND_T_REF = 1.0 / _SUTHERLAND_T_REF   # [1/K]


@dataclass(frozen=True)
class PerfectGas:
    """A calorically perfect gas.

    Parameters
    ----------
    R : float
        Specific gas constant, [J/(kg K)].
    gamma : float
        Ratio of specific heats c_p/c_v, [-].

    Examples
    --------
    >>> air = PerfectGas()
    >>> round(air.cp, 1), round(air.cv, 1)
    (1004.7, 717.6)
    >>> round(air.density(4e5, 293.0), 4)
    4.7558
    """

    R: float = R_AIR
    gamma: float = GAMMA_AIR

    @property
    def cp(self) -> float:
        """Specific heat at constant pressure, [J/(kg K)]."""
        return self.gamma * self.R / (self.gamma - 1.0)

    @property
    def cv(self) -> float:
        """Specific heat at constant volume, [J/(kg K)]."""
        return self.R / (self.gamma - 1.0)

    def pressure(self, mass: float, temperature: float, volume: float) -> float:
        """Eq. 6: ``p = M R T / V`` [Pa] from mass [kg], temperature [K], volume [m^3]."""
        return mass * self.R * temperature / volume

    def mass(self, pressure: float, temperature: float, volume: float) -> float:
        """Eq. 6 solved for the mass ``M = p V / (R T)`` [kg]."""
        return pressure * volume / (self.R * temperature)

    def density(self, pressure: float, temperature: float) -> float:
        """``rho = p / (R T)`` [kg/m^3]."""
        return pressure / (self.R * temperature)

    def speed_of_sound(self, temperature: float) -> float:
        """``c = sqrt(gamma R T)`` [m/s]."""
        return math.sqrt(self.gamma * self.R * temperature)


@kernel(inline=True)
def air_viscosity(temperature: float) -> float:
    """Dynamic viscosity of air by Sutherland's law, [Pa s].

    ``mu = mu_ref (T/T_ref)^1.5 (T_ref + S)/(T + S)``, valid from about 100 K
    to 1900 K.

    Examples
    --------
    >>> round(air_viscosity(293.0) * 1e5, 3)
    1.813
    """
    ratio = temperature * _PER_SUTHERLAND_T_REF   # a product: a tenth of a division's time
    return (_SUTHERLAND_MU_REF * ratio * math.sqrt(ratio)
            * (_SUTHERLAND_T_REF + _SUTHERLAND_S) / (temperature + _SUTHERLAND_S))


@kernel(inline=True)
def air_viscosity_slope(temperature: float) -> float:
    """``d mu / dT`` of :func:`air_viscosity`, [Pa s / K]: ``mu (1.5 / T - 1 / (T + S))``.

    Examples
    --------
    >>> h = 1e-3
    >>> slope = (air_viscosity(293.0 + h) - air_viscosity(293.0 - h)) / (2 * h)
    >>> abs(air_viscosity_slope(293.0) / slope - 1.0) < 1e-8
    True
    """
    # 1.5 / T - 1 / (T + S) over one denominator: a division, not two.
    return air_viscosity(temperature) * ((0.5 * temperature + 1.5 * _SUTHERLAND_S)
                                         / (temperature * (temperature + _SUTHERLAND_S)))
