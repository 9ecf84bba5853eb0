"""Chambers: air volumes with ports, the bellow and the auxiliary tank (Eqs. 4-6).

A chamber's state is its air mass ``M`` [kg] and temperature ``T`` [K]; its
pressure follows from the perfect gas law (Eq. 6). The flows through its
ports change the mass (Eq. 4) and, with the enthalpy they carry, the
temperature (Eq. 5), as does the work of a moving wall and the heat through
the wall.

Enthalpy carried by a flow: a flow entering a chamber brings the total
enthalpy ``c_p T`` of the chamber it comes from (the kinetic energy of the
jet is dissipated in the receiving chamber and so stays in the gas); a flow
leaving takes the chamber's own ``c_p T``.
"""
from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np

from ._jit import kernel
from .gas import PerfectGas  # noqa: F401 -- the doctests use it

#: Default inner-wall heat transfer coefficient [W/(m^2 K)]: free to mildly
#: forced convection of air, the range reported for airsprings and reservoirs
#: (5-30 W/(m^2 K)); it gives thermal time constants of 10-20 s for Table 1.
DEFAULT_HEAT_TRANSFER_COEFFICIENT = 10.0


def equivalent_wall_area(volume: float) -> float:
    """Inner wall area [m^2] of a cylinder twice as long as wide holding ``volume`` [m^3].

    The default when a chamber's wall area is not given: ``V = pi D^3/2`` and
    ``A = 2.5 pi D^2``.

    Examples
    --------
    >>> round(equivalent_wall_area(0.027), 3)
    0.523
    """
    diameter = (2.0 * volume / math.pi) ** (1.0 / 3.0)
    return 2.5 * math.pi * diameter ** 2


@dataclass(frozen=True)
class WallHeatExchange:
    """Heat flow through a chamber wall, ``dQ/dt = h A (T_wall - T)``.

    Parameters
    ----------
    coefficient_W_m2K : float
        ``h``, [W/(m^2 K)], >= 0; 0 makes the chamber adiabatic (the paper's test).
    area_m2 : float
        ``A``, inner wall area, [m^2], > 0.
    wall_temperature_K : float
        ``T_wall``, [K], > 0.
    """

    coefficient_W_m2K: float
    area_m2: float
    wall_temperature_K: float


@kernel
def chamber_rates(cv: float, mass: float, temperature: float, pressure: float,
                  volume_rate: float, mass_inflow: float, enthalpy_inflow: float,
                  heat_inflow: float) -> tuple[float, float]:
    r"""Eqs. 4 and 5: ``(dM/dt, dT/dt)`` of a chamber.

    .. math::
        \frac{dM}{dt} = \sum_i q_i \qquad
        \frac{dT}{dt} = \frac{\gamma - 1}{R M}\left(\sum_i q_i h_i
            - \frac{R T}{\gamma - 1}\sum_i q_i + \frac{dQ}{dt} - p\frac{dV}{dt}\right)

    Parameters
    ----------
    cv : float
        Specific heat at constant volume ``R/(gamma - 1)``, [J/(kg K)].
    mass : float
        ``M``, [kg].
    temperature : float
        ``T``, [K].
    pressure : float
        ``p`` (Eq. 6), [Pa].
    volume_rate : float
        ``dV/dt``, [m^3/s].
    mass_inflow : float
        ``sum q_i``, net entering mass flow, [kg/s].
    enthalpy_inflow : float
        ``sum q_i h_i``, net entering enthalpy flow, [W].
    heat_inflow : float
        ``dQ/dt``, [W].

    Examples
    --------
    A closed chamber compressed at 1 l/s heats up as ``p dV`` says:

    >>> dM, dT = chamber_rates(PerfectGas().cv, 0.05, 293.0, 4e5, -1e-3, 0.0, 0.0, 0.0)
    >>> dM, round(dT, 3)
    (0.0, 11.148)
    """
    temperature_rate = (enthalpy_inflow - cv * temperature * mass_inflow + heat_inflow
                        - pressure * volume_rate) / (mass * cv)
    return mass_inflow, temperature_rate


@kernel
def chamber_volume(row, inputs):
    """``(V, dV/dt)`` [m^3, m^3/s] of a chamber row (:meth:`Chamber.row`) under the inputs.

    ``V = V0 - (dV/dz) z`` for a bellow moved by the input pair
    ``(z, z_dot)`` at ``row[2]``; constant for a tank (``row[2] < 0``).
    """
    index = int(row[2])
    if index < 0:
        return row[0], 0.0
    return row[0] - row[1] * inputs[2 * index], -row[1] * inputs[2 * index + 1]


@dataclass(frozen=True)
class Chamber:
    """A rigid air volume: the auxiliary tank.

    Parameters
    ----------
    name : str
        Used in output names (``<name>_pressure_Pa``).
    volume_m3 : float
        ``V`` (``V_r`` in Table 1), [m^3], > 0.
    heat_exchange : WallHeatExchange
    """

    name: str
    volume_m3: float
    heat_exchange: WallHeatExchange

    #: Which input pair moves the chamber's wall; -1: none.
    input_index = -1
    #: ``dV/dz`` [m^2]; 0: rigid.
    volume_gradient_m2 = 0.0

    @cached_property
    def row(self) -> np.ndarray:
        """The chamber for the compiled circuit: ``[V0, dV/dz, input index, h A, T_wall]``."""
        exchange = self.heat_exchange
        return np.array([self.volume_m3, self.volume_gradient_m2, float(self.input_index),
                         exchange.coefficient_W_m2K * exchange.area_m2,
                         exchange.wall_temperature_K])

    def volume(self, inputs) -> tuple[float, float]:
        """``(V, dV/dt)`` [m^3, m^3/s] under the imposed motion ``inputs``."""
        return chamber_volume(self.row, np.asarray(inputs, dtype=float))


@dataclass(frozen=True)
class Bellow(Chamber):
    """The airspring bellow: its volume follows the crushing ``z`` (Table 1).

    ``V_b = V_b0 - (dV_b/dz) z``, positive ``z`` compressing; the force on the
    carbody is Eq. 3, ``F = A_e (p_b - p_a)``.

    Parameters
    ----------
    volume_gradient_m2 : float
        ``dV_b/dz``, [m^2], > 0.
    effective_area_m2 : float
        ``A_e``, [m^2], > 0.
    input_index : int
        Which ``(z, z_dot)`` pair of the inputs moves this bellow.
    """

    volume_gradient_m2: float = 0.13
    effective_area_m2: float = 0.13
    input_index: int = 0

    def force(self, pressure: float, atmospheric_pressure: float) -> float:
        """Eq. 3: ``F = A_e (p_b - p_a)`` [N]."""
        return self.effective_area_m2 * (pressure - atmospheric_pressure)
