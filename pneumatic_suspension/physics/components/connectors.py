"""Connectors of the circuit: what passes air between two chambers, as a kind and a row.

A connector joins chamber ``upstream`` (port a) to chamber ``downstream``
(port b) and returns the mass flow from a to b. For the compiled circuit
each connector is a *kind* code and a row of :data:`ROW_SIZE` parameters,
whose meaning the kind's layout names (:data:`PIPE_ROW`,
:data:`ORIFICE_ROW`, :data:`LEVELLING_ROW`); :func:`connector_flow` is the
one dispatch of the two-port kinds, called by the circuit's compiled
right-hand side and by the classes' :meth:`~Connector.flow`; the levelling
valve, three ports and a state, has :func:`levelling_valve_rates`.

=========================  =======================================  =============
kind                       law                                      module
=========================  =======================================  =============
the paper's four pipes     Eqs. 7, 8, 10-16, 17                     :mod:`.pipe_models`
``orifice``                ISO 6358, both directions                here
``check_valve``            ISO 6358 from a to b above a cracking    here
                           pressure difference
``differential_valve``     two opposed check valves                 here
``leak``                   an orifice that opens at a time          here
``levelling_valve``        fills below a dead band, vents above,    here
                           through a lagged opening
=========================  =======================================  =============
"""
import numpy as np

from .._jit import kernel
from ..laws.fanno import DEFAULT_KNOTS
from ..laws.orifice import (DEFAULT_LAMINAR_RATIO, ISO6358_REFERENCE_DENSITY,
                            ISO6358_REFERENCE_TEMPERATURE, check_valve_flow,
                            check_valve_gradient, differential_valve_flow,
                            differential_valve_gradient, iso6358_flow,
                            iso6358_forward_gradient, iso6358_gradient, levelling_command,
                            levelling_command_slope, levelling_valve_flows, ramp)
from .pipe import (fanno_algebraic_flow, fanno_algebraic_gradient, fanno_differential_rate,
                   incompressible_algebraic_flow, incompressible_algebraic_gradient,
                   incompressible_flow_rate, incompressible_flow_rate_gradient)

# Kind codes of the compiled circuit.
INCOMPRESSIBLE_ALGEBRAIC = 0
INCOMPRESSIBLE_DIFFERENTIAL = 1
FANNO_ALGEBRAIC = 2
FANNO_DIFFERENTIAL = 3
ORIFICE = 4
CHECK_VALVE = 5
DIFFERENTIAL_VALVE = 6
LEAK = 7
LEVELLING_VALVE = 8

#: A pipe's parameter row, in order.
PIPE_ROW = ('gas_constant', 'area', 'area_over_length', 'laminar', 'distributed', 'lumped',
            'fanno_exit_loss', 'delay_per_kg')
#: An orifice's or a valve's row: ISO 6358's C [m^3/(s Pa)] and b, the reference
#: density [kg/m^3] and temperature [K], the laminar ratio, and what opens it: the
#: cracking pressure difference [Pa] and its band [Pa], or the leak's time [s] and rise [s].
ORIFICE_ROW = ('sonic_conductance', 'critical_ratio', 'reference_density',
               'reference_temperature', 'laminar_ratio', 'opening_start', 'opening_width',
               'unused')
#: A levelling valve's row: its ISO 6358 law at full opening, its dead band [m] and the
#: span [m] over which it opens fully beyond it, the opening's time constant [s], the set
#: crushing [m], the input pairs of its sensing point (the second -1, or the mean of two),
#: and its hysteresis [m] (how far inside the dead band an open valve closes).
LEVELLING_ROW = ('sonic_conductance', 'critical_ratio', 'reference_density',
                 'reference_temperature', 'laminar_ratio', 'dead_band', 'span', 'time_constant',
                 'set_crushing', 'sensor', 'second_sensor', 'hysteresis')
DEAD_BAND, SPAN, TIME_CONSTANT, SET_CRUSHING, SENSOR, SECOND_SENSOR, HYSTERESIS = range(5, 12)
#: Floats per connector row (the longest layout).
ROW_SIZE = max(len(PIPE_ROW), len(ORIFICE_ROW), len(LEVELLING_ROW))

#: Fanno table intervals of every connector (zero tables for the others).
TABLE_KNOTS = DEFAULT_KNOTS


@kernel(inline=True)
def connector_flow(kind, row, knots, coefficients, t, p_a, T_a, p_b, T_b, q):
    """``(flow a to b [kg/s], dq/dt [kg/s^2])`` of a connector of any kind at time ``t`` [s].

    ``q`` is the connector's state (its flow) for the differential pipes,
    ignored by the algebraic kinds, whose rate is 0.
    """
    if kind >= ORIFICE:
        C, b, rho_ref, T_ref, r_lam = row[0], row[1], row[2], row[3], row[4]
        start, width = row[5], row[6]
        if kind == ORIFICE:
            return iso6358_flow(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b, T_b), 0.0
        if kind == CHECK_VALVE:
            return check_valve_flow(C, b, rho_ref, T_ref, r_lam, start, width,
                                    p_a, T_a, p_b, T_b), 0.0
        if kind == DIFFERENTIAL_VALVE:
            return differential_valve_flow(C, b, rho_ref, T_ref, r_lam, start, width,
                                           p_a, T_a, p_b, T_b), 0.0
        opening = ramp(t, start, width)                                     # LEAK
        if opening == 0.0:
            return 0.0, 0.0
        return opening * iso6358_flow(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b, T_b), 0.0
    R, area, area_over_length = row[0], row[1], row[2]
    laminar, distributed, lumped, exit_loss, delay = row[3], row[4], row[5], row[6], row[7]
    if kind == INCOMPRESSIBLE_ALGEBRAIC:
        return incompressible_algebraic_flow(R, laminar, distributed, lumped,
                                             p_a, T_a, p_b, T_b), 0.0
    if kind == INCOMPRESSIBLE_DIFFERENTIAL:
        return q, incompressible_flow_rate(R, laminar, distributed, lumped, area_over_length,
                                           p_a, T_a, p_b, T_b, q)
    q_fanno = fanno_algebraic_flow(R, area, laminar, distributed, exit_loss, knots, coefficients,
                                   p_a, T_a, p_b, T_b)
    if kind == FANNO_ALGEBRAIC:
        return q_fanno, 0.0
    return q, fanno_differential_rate(delay, q_fanno, q)


@kernel(inline=True)
def sensed_crushing(row, inputs):
    """The crushing [m] a levelling valve senses: one bellow's, or the mean of two."""
    first = inputs[2 * int(row[SENSOR])]
    second = int(row[SECOND_SENSOR])
    return first if second < 0 else 0.5 * (first + inputs[2 * second])


@kernel(inline=True)
def levelling_valve_rates(row, opening, inputs, p_res, T_res, p_bel, T_bel, p_atm):
    """``(fill [kg/s], vent [kg/s], d opening/dt [1/s])`` of a levelling valve.

    The opening follows the command of the sensed height (its dead band,
    :func:`.orifice.levelling_command`) through a first-order lag, the
    valve's damping of ride motion: ``d opening/dt = (command - opening)/tau``.
    With hysteresis the command depends on the opening too: an open valve
    closes only well inside its dead band.
    """
    error = sensed_crushing(row, inputs) - row[SET_CRUSHING]
    command = levelling_command(error, row[DEAD_BAND], row[SPAN], row[HYSTERESIS], opening)
    fill, vent = levelling_valve_flows(row[0], row[1], row[2], row[3], row[4], opening,
                                       p_res, T_res, p_bel, T_bel, p_atm)
    return fill, vent, (command - opening) / row[TIME_CONSTANT]


@kernel(inline=True)
def orifice_family_gradient(kind, row, t, p_a, T_a, p_b, T_b):
    """``(q, dq/dp_a, dq/dT_a, dq/dp_b, dq/dT_b)`` of an orifice, check or differential
    pressure valve or leak (``kind >= ORIFICE``, not a levelling valve): exact partials."""
    C, b, rho_ref, T_ref, r_lam = row[0], row[1], row[2], row[3], row[4]
    start, width = row[5], row[6]
    if kind == CHECK_VALVE:
        return check_valve_gradient(C, b, rho_ref, T_ref, r_lam, start, width, p_a, T_a, p_b,
                                    T_b)
    if kind == DIFFERENTIAL_VALVE:
        return differential_valve_gradient(C, b, rho_ref, T_ref, r_lam, start, width, p_a, T_a,
                                           p_b, T_b)
    q, d_pa, d_Ta, d_pb, d_Tb = iso6358_gradient(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b,
                                                 T_b)
    opening = 1.0 if kind == ORIFICE else ramp(t, start, width)          # LEAK
    return opening * q, opening * d_pa, opening * d_Ta, opening * d_pb, opening * d_Tb


@kernel(inline=True)
def pipe_gradient(kind, row, knots, coefficients, p_a, T_a, p_b, T_b, q):
    """One of the paper's four pipes' (``kind < ORIFICE``) flow and rate and their exact
    partials: ``(flow, its partials in (p_a, T_a, p_b, T_b, q), rate, its partials in the
    same)``, ``q`` a differential pipe's state (its flow).

    The algebraic pipes' flows are Eq. 7's and Eq. 16's; a differential pipe's rate is
    Eq. 8, or Eq. 17, ``alpha (q_F |q_F| - q |q|)``, which moves as ``2 alpha |q_F|``
    times ``q_F`` and as ``-2 alpha |q|`` in ``q``.
    """
    R, area, area_over_length = row[0], row[1], row[2]
    laminar, distributed, lumped, exit_loss = row[3], row[4], row[5], row[6]
    if kind == INCOMPRESSIBLE_ALGEBRAIC:
        flow, d_pa, d_Ta, d_pb, d_Tb = incompressible_algebraic_gradient(
            R, laminar, distributed, lumped, p_a, T_a, p_b, T_b)
        return flow, d_pa, d_Ta, d_pb, d_Tb, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if kind == INCOMPRESSIBLE_DIFFERENTIAL:
        rate, r_pa, r_Ta, r_pb, r_Tb, r_q = incompressible_flow_rate_gradient(
            R, laminar, distributed, lumped, area_over_length, p_a, T_a, p_b, T_b, q)
        return q, 0.0, 0.0, 0.0, 0.0, 1.0, rate, r_pa, r_Ta, r_pb, r_Tb, r_q
    q_fanno, d_pa, d_Ta, d_pb, d_Tb = fanno_algebraic_gradient(
        R, area, laminar, distributed, exit_loss, knots, coefficients, p_a, T_a, p_b, T_b)
    if kind == FANNO_ALGEBRAIC:
        return q_fanno, d_pa, d_Ta, d_pb, d_Tb, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    delay = row[7]
    gain = 2.0 * delay * abs(q_fanno)
    return (q, 0.0, 0.0, 0.0, 0.0, 1.0, fanno_differential_rate(delay, q_fanno, q),
            gain * d_pa, gain * d_Ta, gain * d_pb, gain * d_Tb, -2.0 * delay * abs(q))


@kernel(inline=True)
def levelling_valve_gradient(row, opening, inputs, p_res, T_res, p_bel, T_bel, p_atm):
    """:func:`levelling_valve_rates` and their exact partials: ``(fill, its partials in
    (p_res, T_res, p_bel, opening), vent, its partials in (p_bel, T_bel, p_atm, opening),
    rate, d rate / d opening)``."""
    C, b, rho_ref, T_ref, r_lam = row[0], row[1], row[2], row[3], row[4]
    fill = f_pr = f_Tr = f_pb = f_o = 0.0
    vent = v_pb = v_Tb = v_pa = v_o = 0.0
    if opening > 0.0 and p_res > p_bel:
        q, d_in, d_T, d_out = iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_res,
                                                       T_res, p_bel)
        fill, f_pr, f_Tr, f_pb, f_o = opening * q, opening * d_in, opening * d_T, \
            opening * d_out, q
    elif opening < 0.0 and p_bel > p_atm:
        q, d_in, d_T, d_out = iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_bel,
                                                       T_bel, p_atm)
        vent, v_pb, v_Tb, v_pa, v_o = (-opening * q, -opening * d_in, -opening * d_T,
                                       -opening * d_out, -q)
    error = sensed_crushing(row, inputs) - row[SET_CRUSHING]
    tau = row[TIME_CONSTANT]
    command = levelling_command(error, row[DEAD_BAND], row[SPAN], row[HYSTERESIS], opening)
    command_slope = levelling_command_slope(error, row[DEAD_BAND], row[SPAN], row[HYSTERESIS],
                                            opening)
    return (fill, f_pr, f_Tr, f_pb, f_o, vent, v_pb, v_Tb, v_pa, v_o,
            (command - opening) / tau, (command_slope - 1.0) / tau)


def _check_iso6358(name: str, critical_ratio: float, laminar_ratio: float) -> None:
    if not 0.0 <= critical_ratio < laminar_ratio < 1.0:
        raise ValueError(f'{name}: critical_ratio {critical_ratio!r} and laminar_ratio '
                         f'{laminar_ratio!r}: need 0 <= b < r_lam < 1')


class Connector:
    """What every connector offers the circuit: its ports, kind, row and state.

    Parameters
    ----------
    name : str
        Used in output names (``<name>_mass_flow_kg_s``).
    upstream, downstream : int
        Indices of the chambers at ports a and b (flow positive from a to b).
    """

    #: Kind code in the compiled circuit.
    kind = -1
    #: Whether ROS2's Jacobian leaves this connector out (a slow link between two systems,
    #: a train's main pipe between cars): each side's block of W is then factorised alone.
    weak_coupling = False
    #: Number of state variables the connector adds.
    state_size = 0
    #: A third port (a levelling valve's vent), -1: none.
    vent = -1

    def __init__(self, name: str, upstream: int, downstream: int):
        self.name = name
        self.upstream = upstream
        self.downstream = downstream
        self.parameters = np.zeros(ROW_SIZE)
        self.knots = np.zeros(TABLE_KNOTS + 1)
        self.coefficients = np.zeros((TABLE_KNOTS + 1, 4))

    def state_names(self) -> tuple[str, ...]:
        return (f'{self.name}_mass_flow_kg_s',) if self.state_size else ()

    def initial_states(self) -> list[float]:
        return [0.0] * self.state_size

    def flow(self, p_a: float, T_a: float, p_b: float, T_b: float, q: float = 0.0,
             t: float = 0.0) -> tuple[float, float]:
        """``(q, dq/dt)``: the flow [kg/s] from a to b at time ``t`` [s] and, if a state, its rate."""
        return connector_flow(self.kind, self.parameters, self.knots, self.coefficients, t,
                              p_a, T_a, p_b, T_b, q)

    def outputs(self, p_a: float, T_a: float, p_b: float, T_b: float, q: float,
                t: float = 0.0) -> dict:
        """Named outputs besides the mass flow (a pipe's exit Mach number, a valve's opening)."""
        return {}

    def circuit_outputs(self, pressures, temperatures, state: float, t: float, q_ab: float,
                        q_bc: float = 0.0) -> dict:
        """``{'mass_flow_kg_s': ..., ...}`` in the circuit, from its chambers' states and its
        flows from port a to b and b to c (:func:`.circuit.circuit_flows`)."""
        a, b = self.upstream, self.downstream
        args = (pressures[a], temperatures[a], pressures[b], temperatures[b])
        return {'mass_flow_kg_s': q_ab, **self.outputs(*args, q_ab, t)}


class Orifice(Connector):
    """An ISO 6358 restriction (a damping orifice, a pipe fitting, a cock), both directions.

    Parameters
    ----------
    sonic_conductance_m3_sPa : float
        ``C``, [m^3/(s Pa)], > 0 (:func:`.orifice.sonic_conductance_of_nozzle`
        converts a diameter and a discharge coefficient).
    critical_ratio : float
        ``b``, [-], in [0, 1).
    laminar_ratio : float
        ``r_lam``, [-], in (b, 1): where the laminar branch begins.
    reference_density_kg_m3, reference_temperature_K : float
        ISO 6358's reference conditions.
    """

    kind = ORIFICE

    def __init__(self, name: str, upstream: int, downstream: int,
                 sonic_conductance_m3_sPa: float, critical_ratio: float,
                 laminar_ratio: float = DEFAULT_LAMINAR_RATIO,
                 reference_density_kg_m3: float = ISO6358_REFERENCE_DENSITY,
                 reference_temperature_K: float = ISO6358_REFERENCE_TEMPERATURE,
                 opening_start: float = 0.0, opening_width: float = 0.0):
        super().__init__(name, upstream, downstream)
        _check_iso6358(name, critical_ratio, laminar_ratio)
        self.parameters[:7] = (sonic_conductance_m3_sPa, critical_ratio, reference_density_kg_m3,
                               reference_temperature_K, laminar_ratio, opening_start,
                               opening_width)

    def __repr__(self):
        return (f'{type(self).__name__}({self.name!r}, {self.upstream} -> {self.downstream}, '
                f'C={self.parameters[0]:.4g} m^3/(s Pa), b={self.parameters[1]:g})')


class CheckValve(Orifice):
    """One way, from a to b, once ``p_a - p_b`` exceeds ``cracking_pressure_Pa``.

    The opening ramps (:func:`.orifice.ramp`) from 0 at the cracking
    pressure difference to 1 at ``cracking + opening_band_Pa``.
    """

    kind = CHECK_VALVE

    def opening(self, pressure_difference: float) -> float:
        """The opening in [0, 1] at ``p_a - p_b`` [Pa]."""
        return ramp(pressure_difference, self.parameters[5], self.parameters[6])

    def outputs(self, p_a, T_a, p_b, T_b, q, t=0.0):
        return {'opening': self.opening(p_a - p_b)}

    def __init__(self, name: str, upstream: int, downstream: int,
                 sonic_conductance_m3_sPa: float, critical_ratio: float,
                 cracking_pressure_Pa: float, opening_band_Pa: float, **iso6358):
        if not (cracking_pressure_Pa >= 0.0 and opening_band_Pa > 0.0):
            raise ValueError(f'{name}: cracking_pressure_Pa {cracking_pressure_Pa!r} >= 0 and '
                             f'opening_band_Pa {opening_band_Pa!r} > 0 expected')
        super().__init__(name, upstream, downstream, sonic_conductance_m3_sPa, critical_ratio,
                         opening_start=cracking_pressure_Pa, opening_width=opening_band_Pa,
                         **iso6358)


class DifferentialPressureValve(CheckValve):
    """Two opposed check valves between two bellows: nothing passes below the cracking difference.

    It limits the pressure difference between the left and right bellows of
    a bogie (the body's tilt) when one of them loses air.
    """

    kind = DIFFERENTIAL_VALVE

    def outputs(self, p_a, T_a, p_b, T_b, q, t=0.0):
        return {'opening': max(self.opening(p_a - p_b), self.opening(p_b - p_a))}


class Leak(Orifice):
    """An orifice that opens at ``open_time_s`` over ``rise_time_s``: a burst bellow, a failed seal."""

    kind = LEAK

    def __init__(self, name: str, upstream: int, downstream: int,
                 sonic_conductance_m3_sPa: float, critical_ratio: float, open_time_s: float,
                 rise_time_s: float, **iso6358):
        if not rise_time_s > 0.0:
            raise ValueError(f'{name}: rise_time_s {rise_time_s!r}: expected > 0')
        super().__init__(name, upstream, downstream, sonic_conductance_m3_sPa, critical_ratio,
                         opening_start=open_time_s, opening_width=rise_time_s, **iso6358)

    def outputs(self, p_a, T_a, p_b, T_b, q, t=0.0):
        return {'opening': ramp(t, self.parameters[5], self.parameters[6])}


class LevellingValve(Connector):
    """Keeps the car at its height: fills the bellow from a reservoir when low, vents when high.

    Three ports: ``upstream`` the reservoir (or the supply), ``downstream``
    the bellow, ``vent`` the atmosphere. It reads the crushing of its sensing
    point, input pair ``sensor`` (the mean with ``second_sensor`` for
    three-point levelling), against ``set_crushing_m``; inside
    ``dead_band_m`` it is closed, beyond it it opens smoothly to full over
    ``span_m``; its opening (its state, in [-1, 1], positive filling) lags
    that command by ``time_constant_s``, so that ride motions, faster than
    the lag, do not open it; with ``hysteresis_m``, an open valve closes
    that far inside the dead band (:func:`levelling_valve_rates`). At full
    opening it is an ISO 6358 restriction of ``sonic_conductance_m3_sPa``
    and ``critical_ratio``.
    """

    kind = LEVELLING_VALVE
    state_size = 1

    def __init__(self, name: str, upstream: int, downstream: int, vent: int,
                 sonic_conductance_m3_sPa: float, critical_ratio: float, dead_band_m: float,
                 span_m: float, time_constant_s: float, sensor: int, second_sensor: int = -1,
                 set_crushing_m: float = 0.0, laminar_ratio: float = DEFAULT_LAMINAR_RATIO,
                 reference_density_kg_m3: float = ISO6358_REFERENCE_DENSITY,
                 reference_temperature_K: float = ISO6358_REFERENCE_TEMPERATURE,
                 hysteresis_m: float = 0.0):
        super().__init__(name, upstream, downstream)
        if not (dead_band_m >= 0.0 and span_m > 0.0 and time_constant_s > 0.0):
            raise ValueError(f'{name}: dead_band_m {dead_band_m!r} >= 0, span_m {span_m!r} > 0 '
                             f'and time_constant_s {time_constant_s!r} > 0 expected')
        if not 0.0 <= hysteresis_m <= dead_band_m:
            raise ValueError(f'{name}: hysteresis_m {hysteresis_m!r} in [0, dead_band_m = '
                             f'{dead_band_m!r}] expected')
        _check_iso6358(name, critical_ratio, laminar_ratio)
        self.vent = vent
        self.sensors = (sensor,) if second_sensor < 0 else (sensor, second_sensor)
        self.parameters[:len(LEVELLING_ROW)] = (
            sonic_conductance_m3_sPa, critical_ratio, reference_density_kg_m3,
            reference_temperature_K, laminar_ratio, dead_band_m, span_m, time_constant_s,
            set_crushing_m, sensor, second_sensor, hysteresis_m)

    def state_names(self) -> tuple[str, ...]:
        return (f'{self.name}_opening',)

    def rates(self, opening: float, inputs, p_res, T_res, p_bel, T_bel, p_atm) -> tuple:
        """``(fill [kg/s], vent [kg/s], d opening/dt [1/s])`` (:func:`levelling_valve_rates`)."""
        return levelling_valve_rates(self.parameters, opening, np.asarray(inputs, dtype=float),
                                     p_res, T_res, p_bel, T_bel, p_atm)

    def circuit_outputs(self, pressures, temperatures, state, t, q_ab, q_bc=0.0):
        fill, vent = q_ab, q_bc
        return {'mass_flow_kg_s': fill - vent, 'fill_mass_flow_kg_s': fill,
                'vent_mass_flow_kg_s': vent, 'opening': state}
