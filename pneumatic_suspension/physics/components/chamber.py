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
from typing import Optional

import numpy as np
from scipy.interpolate import PchipInterpolator

from .._jit import kernel
from ..laws.gas import PerfectGas  # noqa: F401 -- the doctests use it

#: Default inner-wall heat transfer coefficients [W/(m^2 K)] of the bellow and of the tank.
#: The pipe's jet stirs the air: forced convection, not free (about 10 W/(m^2 K),
#: which lets the paper's 10 Hz test run away thermally). No measurement for an
#: airspring was found; Woodfield, Monde and Mitsutake (J. Thermal Sci. Tech.
#: 2(2), 2007) measured 10-600 W/(m^2 K) in vessels charged through a jet,
#: Nu_H = 0.56 Re_d^0.67 + 0.104 Ra_H^0.352 (h falling like 1/H with the
#: chamber's height: the tank, taller, takes half the bellow's value). The
#: values sit between the no-flow limits (free convection, and conduction
#: through the oscillating boundary layer: 20-70 W/(m^2 K) at 1-10 Hz) and the
#: jet correlation's hundreds. docs/models.md, Modelling choices.
DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT = 100.0
DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT = 50.0

#: The default highest crushing of a linear bellow, as a fraction of ``V_b0 / (dV_b/dz)``:
#: the volume down to 10 % of nominal (the pressure up to 25 times, isentropically).
MAX_CRUSHING_OF_VOLUME_LIMIT = 0.9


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


@kernel(inline=True)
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
    A closed chamber, 50 g of air at 4 bar, compressed at 1 l/s heats up as
    ``p dV`` says, ``dT/dt = p |dV/dt| / (M c_v)`` with ``c_v = R/(gamma - 1)
    = 287.058 / 0.4 = 717.6 J/(kg K)``: 400 W into 35.88 J/K, 11.15 K/s.

    >>> dM, dT = chamber_rates(PerfectGas().cv, 0.05, 293.0, 4e5, -1e-3, 0.0, 0.0, 0.0)
    >>> dM, round(dT, 2)
    (0.0, 11.15)

    A flow of 1 g/s from a chamber at 350 K into one at 293 K, rigid and
    adiabatic, heats it by ``q (c_p T_in - c_v T) / (M c_v)``: with
    ``c_p = 1004.7 J/(kg K)``, ``(351.6 - 210.3) W / 35.88 J/K = 3.94 K/s``.

    >>> cv = PerfectGas().cv
    >>> round(chamber_rates(cv, 0.05, 293.0, 4e5, 0.0, 1e-3, 1e-3 * PerfectGas().cp * 350.0,
    ...                     0.0)[1], 2)
    3.94
    """
    temperature_rate = (enthalpy_inflow - cv * temperature * mass_inflow + heat_inflow
                        - pressure * volume_rate) / (mass * cv)
    return mass_inflow, temperature_rate


#: A chamber for the compiled circuit (:attr:`Chamber.row`), in order: volume at rest
#: [m^3], dV/dz [m^2], the input pair that moves it (-1: none), the wall's h A [W/K], the
#: wall temperature [K], and the fixed pressure of a boundary [Pa] (0: not a boundary).
CHAMBER_ROW = ('volume', 'volume_gradient', 'input_index', 'wall_conductance',
               'wall_temperature', 'boundary_pressure', 'table_points')
(VOLUME, VOLUME_GRADIENT, INPUT_INDEX, WALL_CONDUCTANCE, WALL_TEMPERATURE, BOUNDARY_PRESSURE,
 TABLE_POINTS) = range(len(CHAMBER_ROW))
#: The most points a bellow's volume table may have.
MAX_TABLE_POINTS = 64
#: Where a row's volume table begins (the table follows the named fields, in the same row:
#: one array fewer for the compiled step to take, 0.2 us a call).
TABLE_START = len(CHAMBER_ROW)
ROW_LENGTH = TABLE_START + 5 * MAX_TABLE_POINTS


@kernel(inline=True)
def table_volume(table, start, points, z):
    """``(V, dV/dz)`` [m^3, m^2] at crushing ``z`` [m] of a volume table (:class:`BellowTable`).

    From ``table[start]`` on, five floats an interval, ``[z_k, c3, c2, c1,
    c0]``: on ``[z_k, z_k+1]`` the cubic ``c0 + c1 u + c2 u^2 + c3 u^3`` of
    ``u = z - z_k``, whose derivative is the ``dV/dz`` of Eqs. 4-5; outside
    the table, its end cubic. (Flat, not reshaped: the compiled circuit
    keeps it in the chamber's row.)
    """
    k = 0
    while k < points - 2 and z >= table[start + 5 * (k + 1)]:
        k += 1
    at = start + 5 * k
    u = z - table[at]
    c3, c2, c1, c0 = table[at + 1], table[at + 2], table[at + 3], table[at + 4]
    return c0 + u * (c1 + u * (c2 + u * c3)), c1 + u * (2.0 * c2 + 3.0 * u * c3)


@kernel(inline=True)
def chamber_volume(row, inputs):
    """``(V, dV/dt)`` [m^3, m^3/s] of a chamber row (:data:`CHAMBER_ROW`, then its table)
    under the inputs.

    A bellow moved by the input pair ``(z, z_dot)`` at ``row[INPUT_INDEX]``
    follows its table (:func:`table_volume`) or the linear law
    ``V = V0 - (dV/dz) z``; a tank (index < 0) is constant.
    """
    index = int(row[INPUT_INDEX])
    if index < 0:
        return row[VOLUME], 0.0
    z, z_dot = inputs[2 * index], inputs[2 * index + 1]
    if row[TABLE_POINTS] > 0.0:
        volume, gradient = table_volume(row, TABLE_START, int(row[TABLE_POINTS]), z)
        return volume, gradient * z_dot
    return row[VOLUME] - row[VOLUME_GRADIENT] * z, -row[VOLUME_GRADIENT] * z_dot


@dataclass(frozen=True)
class BellowTable:
    """A bellow's measured characteristic: volume and effective area against crushing.

    Interpolated monotone (PCHIP, :class:`scipy.interpolate.PchipInterpolator`:
    no overshoot between points, so a falling volume stays falling); ``dV/dz``
    of Eqs. 4-5 is the derivative of the same curve, so the ``p dV`` work
    and the volume agree. The bellow's stroke is the table's range.

    Parameters
    ----------
    crushing_m : tuple of float
        Increasing crushing [m], 2 to :data:`MAX_TABLE_POINTS` points.
    volume_m3 : tuple of float
        The volume at each [m^3], > 0, falling as the crushing rises.
    effective_area_m2 : tuple of float
        ``A_e`` at each [m^2], > 0 (Eq. 3's, now of ``z``).

    Examples
    --------
    The linear law as a table is the linear law:

    >>> table = BellowTable((-0.05, 0.0, 0.05), (0.0181, 0.0116, 0.0051), (0.13, 0.13, 0.13))
    >>> cubics = table.volume_cubics().ravel()
    >>> [round(float(v), 6) for v in table_volume(cubics, 0, 3, 0.02)]
    [0.009, -0.13]
    """

    crushing_m: tuple
    volume_m3: tuple
    effective_area_m2: tuple

    def __post_init__(self):
        z, v, a = (np.asarray(values, dtype=float) for values in (
            self.crushing_m, self.volume_m3, self.effective_area_m2))
        if not (z.ndim == 1 and 2 <= z.size <= MAX_TABLE_POINTS and v.shape == a.shape == z.shape):
            raise ValueError(f'a bellow table: 2 to {MAX_TABLE_POINTS} points of crushing, volume '
                             f'and effective area, as many of each (got {z.size}, {v.size}, '
                             f'{a.size})')
        if not (np.all(np.isfinite(z)) and np.all(np.diff(z) > 0.0)):
            raise ValueError(f'bellow table crushing_m {z.tolist()}: expected finite, increasing')
        if not (np.all(v > 0.0) and np.all(np.diff(v) < 0.0) and np.all(np.isfinite(v))):
            raise ValueError(f'bellow table volume_m3 {v.tolist()}: expected > 0 and falling as the '
                             'crushing rises')
        if not (np.all(a > 0.0) and np.all(np.isfinite(a))):
            raise ValueError(f'bellow table effective_area_m2 {a.tolist()}: expected > 0')

    def volume_cubics(self) -> np.ndarray:
        """The table for :func:`table_volume`: ``[z_k, c3, c2, c1, c0]`` per interval."""
        curve = PchipInterpolator(self.crushing_m, self.volume_m3)
        table = np.zeros((MAX_TABLE_POINTS, 5))
        table[:len(self.crushing_m), 0] = self.crushing_m
        table[:len(self.crushing_m) - 1, 1:] = curve.c.T
        return table

    @cached_property
    def _area_curve(self) -> PchipInterpolator:
        # Built once: the force asks for A_e(z) at every output of every step.
        return PchipInterpolator(self.crushing_m, self.effective_area_m2, extrapolate=False)

    def effective_area(self, z: float) -> float:
        """``A_e(z)`` [m^2], monotone between the points, the end values beyond."""
        return float(self._area_curve(min(max(z, self.crushing_m[0]), self.crushing_m[-1])))

    def area_spline(self) -> tuple:
        """``(breaks, coefficients)`` of :meth:`effective_area`'s curve (scipy's ``PPoly``
        ``x`` and ``c``) padded to :data:`MAX_TABLE_POINTS`: for a compiled loop that
        evaluates it as scipy does (:func:`~..numerics.splines.ppoly_value`, its first
        ``len(crushing_m)`` breaks, ``z`` clamped to them)."""
        curve, n = self._area_curve, len(self.crushing_m)
        breaks, coefficients = np.zeros(MAX_TABLE_POINTS), np.zeros((4, MAX_TABLE_POINTS - 1))
        breaks[:n], coefficients[:, :n - 1] = curve.x, curve.c
        return breaks, coefficients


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
    initial_pressure_Pa : float, optional
        Its absolute pressure at rest, [Pa]; the circuit's by default (a
        bellow can start from its static load, ``p_a + F / A_e``).
    """

    name: str
    volume_m3: float
    heat_exchange: WallHeatExchange
    initial_pressure_Pa: Optional[float] = None

    #: Which input pair moves the chamber's wall; -1: none.
    input_index = -1
    #: ``dV/dz`` [m^2]; 0: rigid.
    volume_gradient_m2 = 0.0
    #: A boundary's fixed pressure [Pa]; 0: the chamber's pressure is its state's (Eq. 6).
    boundary_pressure_Pa = 0.0

    #: A bellow's measured characteristic, or None: the linear law.
    table = None

    @cached_property
    def row(self) -> np.ndarray:
        """The chamber for the compiled circuit: :data:`CHAMBER_ROW`, then its volume table."""
        exchange = self.heat_exchange
        points = 0 if self.table is None else len(self.table.crushing_m)
        row = np.zeros(ROW_LENGTH)
        row[:TABLE_START] = (self.volume_m3, self.volume_gradient_m2, float(self.input_index),
                             exchange.coefficient_W_m2K * exchange.area_m2,
                             exchange.wall_temperature_K, self.boundary_pressure_Pa, points)
        if self.table is not None:
            row[TABLE_START:] = self.table.volume_cubics().ravel()
        return row

    def state_names(self) -> tuple[str, str]:
        """Its two states: ``<name>_mass_kg`` and ``<name>_temperature_K``."""
        return f'{self.name}_mass_kg', f'{self.name}_temperature_K'

    def initial_state(self, gas: PerfectGas, pressure_Pa: float, temperature_K: float,
                      inputs) -> list:
        """``[M, T]`` at rest at ``pressure_Pa``, ``temperature_K`` (Eq. 6) under the inputs."""
        return [gas.mass(pressure_Pa, temperature_K, self.volume(inputs)[0]), temperature_K]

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
    crushing_min_m, crushing_max_m : float, optional
        The stroke, [m]: lowest (extension, < 0) and highest crushing
        (< ``V_b0 / (dV_b/dz)``); see :attr:`crushing_range_m`.
    """

    volume_gradient_m2: float = 0.13
    effective_area_m2: float = 0.13
    input_index: int = 0
    crushing_min_m: Optional[float] = None
    crushing_max_m: Optional[float] = None
    table: Optional[BellowTable] = None

    @property
    def volume_limit_m(self) -> float:
        """``V_b0 / (dV_b/dz)``, the crushing at which the linear law's volume ends, [m]."""
        return self.volume_m3 / self.volume_gradient_m2

    @property
    def crushing_range_m(self) -> tuple[float, float]:
        """``(lowest, highest)`` crushing [m] the bellow takes: its stroke.

        Given by ``crushing_min_m`` and ``crushing_max_m``; by default the
        range where the volume stays between 10 % and 200 % of nominal,
        ``[-V_b0, 0.9 V_b0] / (dV_b/dz)`` (the linear law has no end stop of
        its own; a real bellow's bump stops are narrower: set them).

        Examples
        --------
        Table 1's bellow, 11.6 l and 0.13 m^2: 89 mm of volume.

        >>> bellow = Bellow('bellow', 11.6e-3, WallHeatExchange(0.0, 1.0, 293.0))
        >>> [round(z, 4) for z in bellow.crushing_range_m]
        [-0.0892, 0.0803]
        """
        if self.table is not None:     # the table's ends, within the stroke if given
            low, high = self.table.crushing_m[0], self.table.crushing_m[-1]
            return (max(low, self.crushing_min_m if self.crushing_min_m is not None else low),
                    min(high, self.crushing_max_m if self.crushing_max_m is not None else high))
        low = -self.volume_limit_m if self.crushing_min_m is None else self.crushing_min_m
        high = (MAX_CRUSHING_OF_VOLUME_LIMIT * self.volume_limit_m
                if self.crushing_max_m is None else self.crushing_max_m)
        return low, high

    def force(self, pressure: float, atmospheric_pressure: float, z: float = 0.0) -> float:
        """Eq. 3: ``F = A_e (p_b - p_a)`` [N], ``A_e`` of the crushing ``z`` [m] if tabulated."""
        area = self.effective_area_m2 if self.table is None else self.table.effective_area(z)
        return area * (pressure - atmospheric_pressure)


@dataclass(frozen=True)
class Boundary(Chamber):
    """A chamber of fixed pressure and temperature: the train's supply pipe, the atmosphere.

    It gives or takes any mass at ``pressure_Pa`` and ``temperature_K``; its
    first state is not a mass but the net mass that flowed in since the start
    [kg] (negative for the air a supply gave: the air consumption), its
    second its fixed temperature. ``volume_m3`` and the wall are unused.

    Examples
    --------
    >>> supply = Boundary.at('supply', 8e5, 293.15)
    >>> float(supply.row[BOUNDARY_PRESSURE]), supply.state_names()
    (800000.0, ('supply_net_inflow_kg', 'supply_temperature_K'))
    """

    pressure_Pa: float = 101325.0
    temperature_K: float = 293.15

    @classmethod
    def at(cls, name: str, pressure_Pa: float, temperature_K: float) -> 'Boundary':
        if not (pressure_Pa > 0.0 and temperature_K > 0.0):
            raise ValueError(f'{name}: pressure_Pa {pressure_Pa!r} and temperature_K '
                             f'{temperature_K!r}: expected > 0')
        return cls(name, 1.0, WallHeatExchange(0.0, 1.0, temperature_K),
                   pressure_Pa=pressure_Pa, temperature_K=temperature_K)

    @property
    def boundary_pressure_Pa(self) -> float:
        return self.pressure_Pa

    def state_names(self) -> tuple[str, str]:
        return f'{self.name}_net_inflow_kg', f'{self.name}_temperature_K'

    def initial_state(self, gas, pressure_Pa, temperature_K, inputs) -> list:
        return [0.0, self.temperature_K]
