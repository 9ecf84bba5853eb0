"""The two monolithic bellow-pipe-tank models: oscillating air mass and equivalent mechanical.

Both describe the whole airspring with one mechanical degree of freedom and
serve as the fast, classical baselines the component models are compared with.
"""
from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np

from .._jit import kernel
from ..laws.gas import P_ATMOSPHERIC, PerfectGas, air_viscosity
from ..model import Model
from .chamber import Bellow, Chamber
from .pipe import LossLaw, PipeGeometry, loss_pressure_drop


@dataclass(frozen=True)
class AirspringGeometry:
    """What both monolithic models need of the bellow-pipe-tank system.

    Parameters
    ----------
    bellow : Bellow
    tank : Chamber
    pipe : PipeGeometry
    gas : PerfectGas
    initial_pressure_Pa : float
        Absolute pressure at rest, [Pa].
    initial_temperature_K : float
        [K]
    atmospheric_pressure_Pa : float
        [Pa]
    """

    bellow: Bellow
    tank: Chamber
    pipe: PipeGeometry
    gas: PerfectGas
    initial_pressure_Pa: float
    initial_temperature_K: float
    atmospheric_pressure_Pa: float = P_ATMOSPHERIC

    @property
    def initial_density(self) -> float:
        """``rho_p`` of Eq. 1, the air density at rest, [kg/m^3]."""
        return self.gas.density(self.initial_pressure_Pa, self.initial_temperature_K)

    @property
    def initial_viscosity(self) -> float:
        """Air viscosity at rest, [Pa s]."""
        return air_viscosity(self.initial_temperature_K)


@kernel
def oscillating_air_mass_pressures(row, column_displacement, crushing):
    """Eq. 2 for the bellow's and the tank's air: ``(p_b, p_t, V_b, V_t)`` [Pa, Pa, m^3, m^3].

    ``row``: ``[p0, gamma, V_b0, dV_b/dz, V_t, A_p, ...]`` of :class:`OscillatingAirMass`.
    """
    p0, gamma, v_bellow0, gradient, v_tank0, area = row[0], row[1], row[2], row[3], row[4], row[5]
    v_bellow = v_bellow0 - gradient * crushing - area * column_displacement
    v_tank = v_tank0 + area * column_displacement
    return (p0 * (v_bellow0 / v_bellow) ** gamma, p0 * (v_tank0 / v_tank) ** gamma,
            v_bellow, v_tank)


@kernel
def oscillating_air_mass_rhs(t, x, inputs, parameters):
    """Eq. 1: ``(y', y'')`` with the regularised loss law for the column's friction."""
    derivative = np.empty(2)
    oscillating_air_mass_rhs_into(t, x, inputs, parameters, derivative[:0], derivative)
    return derivative


@kernel(nrt=False)
def oscillating_air_mass_rhs_into(t, x, inputs, parameters, scratch, derivative):
    """:func:`oscillating_air_mass_rhs` into ``derivative`` (no scratch needed)."""
    row = parameters[0]
    p_bellow, p_tank, _, _ = oscillating_air_mass_pressures(row, x[0], inputs[0])
    loss = loss_pressure_drop(row[7] * x[1], row[11], row[12], row[8], row[9], row[10])
    derivative[0] = x[1]
    derivative[1] = ((p_tank - p_bellow) - loss) / row[6]


@kernel(inline=True)
def oscillating_air_mass_force(row, force_row, x, crushing):
    """Eq. 3's force [N] at the column's state ``x`` and the bellow's ``crushing`` [m]:
    ``A_e (p_b - p_a)``, ``p_b`` of Eq. 2 (:func:`oscillating_air_mass_pressures` of
    ``row``); ``force_row``: ``[A_e, p_a]`` (:attr:`OscillatingAirMass.force_row`).

    The column 1 mm into the bellow (``A_p`` 1e-3 m^2: 1e-6 m^3 of its 0.01 m^3), a
    compression of 1e-4, gamma 1.4: ``p_b = p0 (1 - 1e-4)^-1.4``, 14 Pa above 1 bar.

    >>> row = np.array([1e5, 1.4, 0.01, 0.1, 0.02, 1e-3])
    >>> round(oscillating_air_mass_force(row, np.array([0.1, 1e5]), np.array([1e-3, 0.0]),
    ...                                  0.0), 3)   # 0.1 m^2 x 14.0 Pa
    1.4
    """
    p_bellow = oscillating_air_mass_pressures(row, x[0], crushing)[0]
    return force_row[0] * (p_bellow - force_row[1])


class OscillatingAirMass(Model):
    r"""Eqs. 1-3: the air column of the pipe as a rigid mass between two isentropic chambers.

    State ``(y, y')``: displacement [m] and velocity [m/s] of the air column,
    positive from the tank towards the bellow (the direction of ``q_tb``).

    .. math::
        m_p y'' + \Delta p_{loss}(\rho_p A_p y') A_p + (p_b - p_t) A_p = 0 \quad (1)

        p V^\gamma = p_0 V_0^\gamma \quad (2) \qquad F = A_e (p_b - p_a) \quad (3)

    with ``m_p = rho_p A_p L_p``, the bellow's air in ``V_b(z) - A_p y``, the
    tank's in ``V_t + A_p y``, and ``dp_loss`` the regularised loss law whose
    turbulent branch is the paper's ``(rho_p/2)(lambda L_p/d_p + zeta) y'^2 sign(y')``.
    """

    name = 'oscillating_air_mass'
    state_names = ('column_displacement_m', 'column_velocity_m_s')
    kernel = staticmethod(oscillating_air_mass_rhs)
    kernel_into = staticmethod(oscillating_air_mass_rhs_into)

    def __init__(self, geometry: AirspringGeometry):
        self.geometry = geometry
        g, pipe = geometry, geometry.pipe
        loss = LossLaw(pipe, pipe.lumped_loss)
        density = g.initial_density
        self.parameters = (np.array([
            g.initial_pressure_Pa, g.gas.gamma, g.bellow.volume_m3, g.bellow.volume_gradient_m2,
            g.tank.volume_m3, pipe.area,
            density * pipe.length_m,           # m_p / A_p
            density * pipe.area,               # q / y'
            loss.laminar, loss.distributed, loss.lumped, density, g.initial_viscosity]),)

    @property
    def crushing_ranges(self) -> tuple:
        """The bellow's stroke (:attr:`Bellow.crushing_range_m`)."""
        return (self.geometry.bellow.crushing_range_m,)

    def initial_state(self, inputs=(0.0, 0.0)):
        return [0.0, 0.0]

    #: The force's kernel, ``force(parameters[0], force_row, x, crushing)`` [N].
    force_kernel = staticmethod(oscillating_air_mass_force)

    @cached_property
    def force_row(self) -> np.ndarray:
        """``[A_e, p_a]`` of :func:`oscillating_air_mass_force` (a tabulated bellow's area at
        rest, as :meth:`outputs` has it)."""
        g = self.geometry
        table = g.bellow.table
        area = g.bellow.effective_area_m2 if table is None else table.effective_area(0.0)
        return np.array([area, g.atmospheric_pressure_Pa])

    def bellow_force(self, x, inputs) -> float:
        """Eq. 3's force [N] alone, as :meth:`outputs` has it (a co-simulation's next step)."""
        return float(oscillating_air_mass_force(self.parameters[0], self.force_row,
                                                np.asarray(x, dtype=float), float(inputs[0])))

    def outputs(self, t, x, inputs):
        g = self.geometry
        p_bellow, p_tank, v_bellow, v_tank = oscillating_air_mass_pressures(
            self.parameters[0], float(x[0]), float(inputs[0]))
        exponent = g.gas.gamma - 1.0
        T0 = g.initial_temperature_K
        return {
            'bellow_pressure_Pa': p_bellow,
            'tank_pressure_Pa': p_tank,
            # Isentropic: T V^(gamma - 1) constant.
            'bellow_temperature_K': T0 * (g.bellow.volume_m3 / v_bellow) ** exponent,
            'tank_temperature_K': T0 * (g.tank.volume_m3 / v_tank) ** exponent,
            'pipe_mass_flow_kg_s': self.parameters[0][7] * float(x[1]),
            'pipe_exit_mach': abs(float(x[1])) / g.gas.speed_of_sound(g.initial_temperature_K),
            'bellow_force_N': g.bellow.force(p_bellow, g.atmospheric_pressure_Pa),   # Eq. 3
        }


@dataclass(frozen=True)
class BergParameters:
    """The elements of the equivalent mechanical model.

    Parameters
    ----------
    parallel_stiffness_N_m : float
        ``k1``, the spring in parallel, [N/m].
    series_stiffness_N_m : float
        ``k2``, the spring in series with the mass, [N/m].
    mass_kg : float
        ``M``, [kg].
    damping_coefficient : float
        ``c`` of the damper force ``c |w'|^beta sign(w')``, [N (s/m)^beta].
    damping_exponent : float
        ``beta``, [-], in [1, 2].
    """

    parallel_stiffness_N_m: float
    series_stiffness_N_m: float
    mass_kg: float
    damping_coefficient: float
    damping_exponent: float = 2.0

    @classmethod
    def from_geometry(cls, g: AirspringGeometry) -> 'BergParameters':
        """Parameters that reproduce the oscillating air mass model at small amplitude.

        Linearising Eqs. 1-2 about rest (isentropic chambers, as the paper's
        test), with ``S = dV_b/dz``, ``k_b = gamma p0 S^2 / V_b`` and
        ``k_t = gamma p0 S^2 / V_t`` the stiffnesses of the closed bellow and
        tank, and ``s = k_b / (k_b + k_t) = V_t / (V_b + V_t)``:

        * ``k1 = k_b k_t / (k_b + k_t)``: bellow and tank in series, the
          low-frequency stiffness;
        * ``k2 = s k_b``, so that ``k1 + k2 = k_b``: the high-frequency
          stiffness of the bellow with the pipe blocked;
        * ``M = s^2 m_p (S / A_p)^2``: the air column's mass seen through
          the area ratio;
        * ``c = s^3 (rho_p/2)(lambda L/d + zeta) S^3 / A_p^2``, ``beta = 2``:
          the turbulent pipe loss (the paper's ``beta`` between 1 and 2).

        The rubber friction element of Berg's original is not modelled:
        the paper's comparison concerns the air only.
        """
        S = g.bellow.volume_gradient_m2
        A_p = g.pipe.area
        stiffness_scale = g.gas.gamma * g.initial_pressure_Pa * S * S
        k_b = stiffness_scale / g.bellow.volume_m3
        k_t = stiffness_scale / g.tank.volume_m3
        share = k_b / (k_b + k_t)
        rho = g.initial_density
        column_mass = rho * A_p * g.pipe.length_m
        loss = g.pipe.friction_parameter + g.pipe.lumped_loss
        return cls(
            parallel_stiffness_N_m=k_b * k_t / (k_b + k_t),
            series_stiffness_N_m=share * k_b,
            mass_kg=share ** 2 * column_mass * (S / A_p) ** 2,
            damping_coefficient=share ** 3 * 0.5 * rho * loss * S ** 3 / A_p ** 2,
            damping_exponent=2.0)


@kernel
def equivalent_mechanical_rhs(t, x, inputs, parameters):
    """Berg's mass: ``M w'' = k2 (z - w) - c |w'|^beta sign(w')``.

    ``parameters[0]``: ``[k2, c, beta, 1/M]``.
    """
    derivative = np.empty(2)
    equivalent_mechanical_rhs_into(t, x, inputs, parameters, derivative[:0], derivative)
    return derivative


@kernel(nrt=False)
def equivalent_mechanical_rhs_into(t, x, inputs, parameters, scratch, derivative):
    """:func:`equivalent_mechanical_rhs` into ``derivative`` (no scratch needed)."""
    row = parameters[0]
    k2, c, beta, inverse_mass = row[0], row[1], row[2], row[3]
    w, w_dot = x[0], x[1]
    damper = c * abs(w_dot) ** beta
    derivative[0] = w_dot
    derivative[1] = (k2 * (inputs[0] - w) - math.copysign(damper, w_dot)) * inverse_mass


@kernel(inline=True)
def equivalent_mechanical_force(row, force_row, x, crushing):
    """The carbody force [N] at the mass's state ``x`` and the bellow's ``crushing`` [m]:
    ``F0 + (A_e / S) (k1 z + k2 (z - w))``; ``force_row``: ``[F0, A_e / S, k1, k2]``
    (:attr:`EquivalentMechanical.force_row`; ``row``, the right-hand side's, unused).

    >>> z, w = 0.01, 0.004          # 1000 N + 1 x (100 N/m x 0.01 m + 50 N/m x 0.006 m)
    >>> round(equivalent_mechanical_force(None, np.array([1000.0, 1.0, 100.0, 50.0]),
    ...                                   np.array([w, 0.0]), z), 9)
    1001.3
    """
    return force_row[0] + force_row[1] * (force_row[2] * crushing
                                          + force_row[3] * (crushing - x[0]))


class EquivalentMechanical(Model):
    r"""Berg-type equivalent mechanical model (the paper's Ref. 3).

    A spring ``k1`` in parallel with a spring ``k2`` in series with a mass
    ``M`` held by a non-linear damper. State ``(w, w')``, the mass displacement
    [m] and velocity [m/s] in bellow crushing coordinates::

        M w'' = k2 (z - w) - c |w'|^beta sign(w')
        F = A_e (p0 - p_a) + (A_e / S) (k1 z + k2 (z - w))

    The ``A_e/S`` factor maps the forces of the volume coordinate ``S z`` to
    the force on the carbody; it is 1 for Table 1. The bellow pressure output
    is ``p_a + F/A_e``; its tank pressure and flow outputs are those of the
    linear air-column equivalent (``w`` maps to a displaced air volume
    ``S s w``); the model has no energy balance, so its temperatures are
    those of the isentropic air it linearises, ``T0 (p/p0)^((gamma-1)/gamma)``
    of each pressure (the paper's Eq. 2 in temperature form).
    """

    name = 'equivalent_mechanical'
    state_names = ('mass_displacement_m', 'mass_velocity_m_s')
    kernel = staticmethod(equivalent_mechanical_rhs)
    kernel_into = staticmethod(equivalent_mechanical_rhs_into)

    def __init__(self, geometry: AirspringGeometry, parameters: BergParameters = None):
        self.geometry = geometry
        self.berg = parameters or BergParameters.from_geometry(geometry)
        p = self.berg
        g = geometry
        self.parameters = (np.array([p.series_stiffness_N_m, p.damping_coefficient,
                                     p.damping_exponent, 1.0 / p.mass_kg]),)
        self._force_scale = g.bellow.effective_area_m2 / g.bellow.volume_gradient_m2
        self._static_force = g.bellow.force(g.initial_pressure_Pa, g.atmospheric_pressure_Pa)
        # The air-column equivalent: the mass position w in Berg coordinates
        # is the displaced volume S s w, s = V_t / (V_b + V_t).
        share = g.tank.volume_m3 / (g.bellow.volume_m3 + g.tank.volume_m3)
        self._displaced_volume_per_w = g.bellow.volume_gradient_m2 * share

    @property
    def crushing_ranges(self) -> tuple:
        """The bellow's stroke, and no further extension than ``0.9 V_b0 / (gamma dV_b/dz)``.

        There the linear force, ``k1 + k2 = k_b`` at high frequency, leaves a
        tenth of the bellow's absolute pressure at rest (``p0 (1 + gamma S z
        / V_b0)``, the linearised Eq. 2); beyond it the model would soon
        report a negative absolute pressure.
        """
        g = self.geometry
        low, high = g.bellow.crushing_range_m
        linear_limit = -0.9 * g.bellow.volume_limit_m / g.gas.gamma
        return ((max(low, linear_limit), high),)

    def initial_state(self, inputs=(0.0, 0.0)):
        return [inputs[0], 0.0]

    def _isentropic_temperature(self, pressure: float) -> float:
        """``T0 (p/p0)^((gamma - 1)/gamma)`` [K]: the isentropic air the model linearises."""
        g = self.geometry
        ratio = max(pressure, 0.0) / g.initial_pressure_Pa
        return g.initial_temperature_K * ratio ** ((g.gas.gamma - 1.0) / g.gas.gamma)

    #: The force's kernel, ``force(parameters[0], force_row, x, crushing)`` [N].
    force_kernel = staticmethod(equivalent_mechanical_force)

    @cached_property
    def force_row(self) -> np.ndarray:
        """``[F0, A_e / S, k1, k2]`` of :func:`equivalent_mechanical_force`."""
        return np.array([self._static_force, self._force_scale,
                         self.berg.parallel_stiffness_N_m, self.berg.series_stiffness_N_m])

    def bellow_force(self, x, inputs) -> float:
        """The carbody force [N] alone, as :meth:`outputs` has it."""
        return float(equivalent_mechanical_force(self.parameters[0], self.force_row,
                                                 np.asarray(x, dtype=float), float(inputs[0])))

    def outputs(self, t, x, inputs):
        g, p = self.geometry, self.berg
        force = self.bellow_force(x, inputs)
        displaced = self._displaced_volume_per_w * float(x[0])
        # The air-column equivalent has no tank pressure once w displaces the whole tank
        # (a trial of a fit can take it there): NaN, not a complex power of a negative.
        remaining = g.tank.volume_m3 - displaced
        tank_pressure = (g.initial_pressure_Pa * (g.tank.volume_m3 / remaining) ** g.gas.gamma
                         if remaining > 0.0 else math.nan)
        bellow_pressure = g.atmospheric_pressure_Pa + force / g.bellow.effective_area_m2
        rho = g.initial_density
        return {
            'bellow_pressure_Pa': bellow_pressure,
            'tank_pressure_Pa': tank_pressure,
            'bellow_temperature_K': self._isentropic_temperature(bellow_pressure),
            'tank_temperature_K': self._isentropic_temperature(tank_pressure),
            'pipe_mass_flow_kg_s': -rho * self._displaced_volume_per_w * float(x[1]),
            'pipe_exit_mach': abs(self._displaced_volume_per_w * float(x[1]) / g.pipe.area)
            / g.gas.speed_of_sound(g.initial_temperature_K),
            'bellow_force_N': force,
        }
