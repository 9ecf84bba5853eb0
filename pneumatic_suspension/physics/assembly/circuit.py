"""A pneumatic circuit: chambers joined by connectors through mass flows.

The paper's argument for component models: each chamber balances the mass
and energy that its ports carry (Eqs. 4-6), each connector (a pipe today;
orifices and valves later) computes the flow between two chambers from their
states. The circuit only adds up flows; it knows no particular component.

State layout: ``[M_0, T_0, M_1, T_1, ..., connector states...]``, masses in
kg and temperatures in K for each chamber in order, then each connector's
own state (the flow of a differential pipe) in order.

The components are described by the Python classes of :mod:`.chamber` and
:mod:`.pipe_models`; :class:`PneumaticCircuit` packs them once into arrays
(:attr:`PneumaticCircuit.parameters`) for the compiled right-hand side
:func:`circuit_rhs`, which the steppers call.
"""
from dataclasses import dataclass
from functools import cached_property
import math
from typing import NamedTuple, Optional, Sequence

import numpy as np

from .._jit import kernel
from ..components.chamber import (BOUNDARY_PRESSURE, MAX_TABLE_POINTS, ROW_LENGTH,
                                  WALL_CONDUCTANCE, WALL_TEMPERATURE, Bellow, Chamber,
                                  chamber_rates, chamber_volume)
from ..components.connectors import (CHECK_VALVE, DIFFERENTIAL_VALVE, LEAK, LEVELLING_VALVE,
                                     ORIFICE, ROW_SIZE, TABLE_KNOTS, Connector, connector_flow,
                                     levelling_valve_gradient, levelling_valve_rates,
                                     orifice_family_gradient, pipe_gradient)
from ..laws.gas import P_ATMOSPHERIC, PerfectGas
from ..laws.orifice import ramp
from ..model import Model
from .unrolled import MAX_UNROLLED_CONNECTORS, Topology, UnrolledKernels, unrolled_kernels


#: A connector's ports in the compiled circuit: kind, chambers a, b and c (-1: none), the
#: offset of its state in x (-1: none).
PORTS = ('kind', 'port_a', 'port_b', 'port_c', 'state', 'weak_coupling')
KIND, PORT_A, PORT_B, PORT_C, STATE, WEAK = range(len(PORTS))


@kernel(inline=True)
def transfer(q, cp, a, b, T_a, T_b, mass_in, enthalpy_in):
    """Book a flow ``q`` [kg/s] from chamber a to b, with the total enthalpy of the one it leaves."""
    enthalpy = q * cp * (T_a if q >= 0.0 else T_b)
    mass_in[a] -= q
    mass_in[b] += q
    enthalpy_in[a] -= enthalpy
    enthalpy_in[b] += enthalpy


@kernel(inline=True)
def connector_flows(kind, a, b, c, offset, row, knots, coefficients, t, x, inputs, pressures):
    """A connector's ``(q_ab, q_bc, rate)``: its flow from port a to b [kg/s], from b to c
    [kg/s] (a levelling valve's vent; 0 for two ports) and the rate of its own state.

    ``kind``, ports ``a, b, c`` and state ``offset`` as in :data:`PORTS`; ``row``,
    ``knots``, ``coefficients``: its rows of :attr:`PneumaticCircuit.parameters`.
    """
    T_a, T_b = x[2 * a + 1], x[2 * b + 1]
    state = x[offset] if offset >= 0 else 0.0
    if kind == LEVELLING_VALVE:            # three ports: reservoir -> bellow -> atmosphere
        return levelling_valve_rates(row, state, inputs, pressures[a], T_a, pressures[b], T_b,
                                     pressures[c])
    q, rate = connector_flow(kind, row, knots, coefficients, t, pressures[a], T_a,
                             pressures[b], T_b, state)
    return q, 0.0, rate


@kernel(inline=True)
def book_flows(q_ab, q_bc, cp, T_a, T_b, T_c, a, b, c, mass_in, enthalpy_in):
    """Book a connector's :func:`connector_flows` into the inflows of its ports ``a, b, c``."""
    transfer(q_ab, cp, a, b, T_a, T_b, mass_in, enthalpy_in)
    if c >= 0:
        transfer(q_bc, cp, b, c, T_b, T_c, mass_in, enthalpy_in)


@kernel(inline=True)
def chamber_pressures(chambers, x, inputs, R):
    """``(p, V, dV/dt)`` per chamber [Pa, m^3, m^3/s] (Eq. 6; a boundary's own pressure),
    in arrays of their own (the outputs'; the steps' :func:`chamber_pressures_into`)."""
    table = np.empty((3, chambers.shape[0]))
    chamber_pressures_into(chambers, x, inputs, R, table[0], table[1], table[2])
    return table[0], table[1], table[2]


@kernel(inline=True)
def chamber_pressures_into(chambers, x, inputs, R, pressures, volumes, volume_rates):
    """:func:`chamber_pressures` into the arrays given."""
    for i in range(chambers.shape[0]):
        if chambers[i, BOUNDARY_PRESSURE] > 0.0:      # supply, atmosphere: fixed
            pressures[i], volumes[i], volume_rates[i] = chambers[i, BOUNDARY_PRESSURE], 1.0, 0.0
            continue
        volumes[i], volume_rates[i] = chamber_volume(chambers[i], inputs)
        pressures[i] = x[2 * i] * R * x[2 * i + 1] / volumes[i]               # Eq. 6


@kernel(inline=True)
def chamber_derivative(chambers, i, cv, mass, temperature, pressure, volume_rate, mass_in,
                       enthalpy_in):
    """Eqs. 4 and 5 of chamber ``i`` with its wall's heat exchange."""
    heat = chambers[i, WALL_CONDUCTANCE] * (chambers[i, WALL_TEMPERATURE] - temperature)
    return chamber_rates(cv, mass, temperature, pressure, volume_rate, mass_in, enthalpy_in,
                         heat)


@kernel(inline=True)
def chamber_own_partials(conductance, wall_temperature, R, cv, mass, temperature, volume,
                         volume_rate, mass_in, enthalpy_in):
    """``(d(dT/dt)/dM, d(dT/dt)/dT)`` of a chamber's Eq. 5 at fixed inflows (its wall's
    ``h A`` [W/K] and temperature [K] given), through
    Eq. 6 (``p = M R T / V``) and its wall: with ``N = H_in - c_v T M_in + h A (T_w - T)
    - p dV/dt`` and ``dT/dt = N / (M c_v)``, ``dN/dM = -R T dV/dt / V``, ``dN/dT = -c_v
    M_in - h A - M R dV/dt / V``. (Eq. 4's ``dM/dt``, the net inflow, moves with neither.)
    """
    # Two divisions, not five (a division costs some ten multiplications' time).
    per_volume, per_heat_capacity = 1.0 / volume, 1.0 / (mass * cv)
    pressure = mass * R * temperature * per_volume
    numerator = (enthalpy_in - cv * temperature * mass_in
                 + conductance * (wall_temperature - temperature)
                 - pressure * volume_rate)
    d_numerator_d_mass = -R * temperature * volume_rate * per_volume
    d_numerator_d_temperature = -cv * mass_in - conductance - mass * R * volume_rate * per_volume
    per_mass = cv * per_heat_capacity
    return ((d_numerator_d_mass - numerator * per_mass) * per_heat_capacity,
            d_numerator_d_temperature * per_heat_capacity)


#: Floats of scratch :func:`circuit_rhs_into` needs per chamber: its pressure, volume and
#: volume rate, its mass and enthalpy inflows.
SCRATCH_PER_CHAMBER = 5


@kernel
def circuit_rhs(t, x, inputs, parameters):
    """``dx/dt`` of a circuit: Eq. 6 per chamber, each connector's flow, then Eqs. 4 and 5
    (:func:`circuit_rhs_into`, into arrays of its own).

    ``parameters`` is :attr:`PneumaticCircuit.parameters`: chamber rows (with
    their volume tables), connector ports (:data:`PORTS`), connector parameter rows,
    Fanno knots and coefficients per connector, and ``(R, c_p, c_v)``.
    """
    derivative = np.empty(x.shape[0])
    circuit_rhs_into(t, x, inputs, parameters,
                     np.empty(SCRATCH_PER_CHAMBER * parameters[0].shape[0]), derivative)
    return derivative


@kernel(nrt=False)
def circuit_rhs_into(t, x, inputs, parameters, scratch, derivative):
    """:func:`circuit_rhs` into ``derivative``, with ``scratch`` (:data:`SCRATCH_PER_CHAMBER`
    floats a chamber): it allocates nothing, so that it compiles without reference counts
    (module :mod:`._jit`): ROS2's steps call it. Module :mod:`.unrolled` writes it out
    for one small topology, statement for statement: a change here is made there too
    (``test/test_unrolled.py`` compares them)."""
    chambers, connectors, rows, knots, coefficients, gas = parameters
    R, cp, cv = gas[0], gas[1], gas[2]
    n = chambers.shape[0]
    # Slices, not a reshape (which calls into numba's C helpers at every call).
    pressures, volumes, volume_rates = scratch[:n], scratch[n:2 * n], scratch[2 * n:3 * n]
    chamber_pressures_into(chambers, x, inputs, R, pressures, volumes, volume_rates)
    mass_in, enthalpy_in = scratch[3 * n:4 * n], scratch[4 * n:5 * n]
    mass_in[:], enthalpy_in[:], derivative[:] = 0.0, 0.0, 0.0
    for k in range(connectors.shape[0]):
        kind, a, b = connectors[k, KIND], connectors[k, PORT_A], connectors[k, PORT_B]
        c, offset = connectors[k, PORT_C], connectors[k, STATE]
        q_ab, q_bc, rate = connector_flows(kind, a, b, c, offset, rows[k], knots[k],
                                           coefficients[k], t, x, inputs, pressures)
        book_flows(q_ab, q_bc, cp, x[2 * a + 1], x[2 * b + 1], x[2 * c + 1] if c >= 0 else 0.0,
                   a, b, c, mass_in, enthalpy_in)
        if offset >= 0:
            derivative[offset] = rate
    for i in range(n):
        if chambers[i, BOUNDARY_PRESSURE] > 0.0:      # the net inflow; T stays
            derivative[2 * i], derivative[2 * i + 1] = mass_in[i], 0.0
            continue
        derivative[2 * i], derivative[2 * i + 1] = chamber_derivative(
            chambers, i, cv, x[2 * i], x[2 * i + 1], pressures[i], volume_rates[i],
            mass_in[i], enthalpy_in[i])                                        # Eqs. 4, 5


@kernel
def circuit_flows(t, x, inputs, parameters):
    """``(pressures, q_ab, q_bc)``: every chamber's pressure [Pa] (Eq. 6) and every
    connector's :func:`connector_flows` [kg/s], in one call (the outputs' compiled part)."""
    chambers, connectors, rows, knots, coefficients, gas = parameters
    pressures, _, _ = chamber_pressures(chambers, x, inputs, gas[0])
    m = connectors.shape[0]
    q_ab, q_bc = np.empty(m), np.empty(m)
    for k in range(m):
        q_ab[k], q_bc[k], _ = connector_flows(
            connectors[k, KIND], connectors[k, PORT_A], connectors[k, PORT_B],
            connectors[k, PORT_C], connectors[k, STATE], rows[k], knots[k], coefficients[k], t,
            x, inputs, pressures)
    return pressures, q_ab, q_bc


@kernel
def connector_openings(t, x, pressures, parameters):
    """Every connector's opening [-]: a valve's (its ramp of the pressure difference, a
    leak's of time, a levelling valve's state), 1 for a pipe or an orifice."""
    _, connectors, rows, _, _, _ = parameters
    m = connectors.shape[0]
    openings = np.ones(m)
    for k in range(m):
        kind, row = connectors[k, KIND], rows[k]
        difference = pressures[connectors[k, PORT_A]] - pressures[connectors[k, PORT_B]]
        if kind == CHECK_VALVE:
            openings[k] = ramp(difference, row[5], row[6])
        elif kind == DIFFERENTIAL_VALVE:
            openings[k] = max(ramp(difference, row[5], row[6]),
                              ramp(-difference, row[5], row[6]))
        elif kind == LEAK:
            openings[k] = ramp(t, row[5], row[6])
        elif kind == LEVELLING_VALVE:
            openings[k] = x[connectors[k, STATE]]
    return openings


#: The variables of one connector whose partials :func:`connector_gradient` gives, in order.
GRADIENT_VARIABLES = ('p_a', 'T_a', 'p_b', 'T_b', 'p_c', 'T_c', 'state')


@kernel(inline=True)
def connector_gradient(kind, a, b, c, offset, row, knots, coefficients, t, x, inputs, pressures,
                       d_ab, d_bc, d_rate):
    """A connector's :func:`connector_flows` ``(q_ab, q_bc, rate)`` (the same numbers) and,
    into ``d_ab``, ``d_bc``, ``d_rate``, their exact partials in
    :data:`GRADIENT_VARIABLES`."""
    d_ab[:], d_bc[:], d_rate[:] = 0.0, 0.0, 0.0
    state = x[offset] if offset >= 0 else 0.0
    p_a, T_a, p_b, T_b = pressures[a], x[2 * a + 1], pressures[b], x[2 * b + 1]
    if kind < ORIFICE:                 # the paper's pipes
        (q, d_ab[0], d_ab[1], d_ab[2], d_ab[3], d_ab[6], rate, d_rate[0], d_rate[1], d_rate[2],
         d_rate[3], d_rate[6]) = pipe_gradient(kind, row, knots, coefficients, p_a, T_a, p_b,
                                               T_b, state)
        return q, 0.0, rate
    if kind == LEVELLING_VALVE:
        (fill, d_ab[0], d_ab[1], d_ab[2], d_ab[6], vent, d_bc[2], d_bc[3], d_bc[4], d_bc[6],
         rate, d_rate[6]) = levelling_valve_gradient(row, state, inputs, p_a, T_a, p_b, T_b,
                                                     pressures[c])
        return fill, vent, rate
    q, d_ab[0], d_ab[1], d_ab[2], d_ab[3] = orifice_family_gradient(kind, row, t, p_a, T_a,
                                                                     p_b, T_b)
    return q, 0.0, 0.0


@kernel(inline=True)
def flow_sensitivities(q, d_q, cp, T_from, T_to, from_temperature, to_temperature, column,
                       i_from, i_to, d_mass, d_enthalpy):
    """Book ``d q / d x_column`` of a flow from chamber ``i_from`` to ``i_to`` into the
    inflows' sensitivities, with its enthalpy's: that of the chamber it leaves
    (``from_temperature``, ``to_temperature``: whether ``x_column`` is that chamber's T)."""
    upstream_T, moves_upstream_T = (T_from, from_temperature) if q >= 0.0 else (
        T_to, to_temperature)
    d_h = cp * upstream_T * d_q + (cp * q if moves_upstream_T else 0.0)
    d_mass[i_from, column] -= d_q
    d_enthalpy[i_from, column] -= d_h
    d_mass[i_to, column] += d_q
    d_enthalpy[i_to, column] += d_h


@kernel
def circuit_jacobian(t, x, inputs, parameters, columns, jacobian):
    """``d(dx/dt)/dx`` of :func:`circuit_rhs` into ``jacobian``, by blocks
    (:func:`circuit_jacobian_into`, on work arrays of its own)."""
    floats, integers = jacobian_work_sizes(parameters[0].shape[0], jacobian.shape[1])
    circuit_jacobian_into(t, x, inputs, parameters, columns, jacobian, np.empty(floats),
                          np.empty(integers, dtype=np.int64))


@kernel(inline=True)
def jacobian_work_sizes(chambers, width):
    """``(floats, integers)`` of work :func:`circuit_jacobian_into` needs for a circuit of so
    many chambers, its Jacobian ``width`` columns wide."""
    return 5 * chambers + 3 * len(GRADIENT_VARIABLES) + 2 * chambers * width, 0


@kernel(nrt=False)
def circuit_jacobian_into(t, x, inputs, parameters, columns, jacobian, floats, integers):
    """``d(dx/dt)/dx`` of :func:`circuit_rhs` into ``jacobian``, by blocks, on the work
    arrays ``floats`` and ``integers`` (:func:`jacobian_work_sizes`): allocating nothing.

    ``jacobian[i, columns[j]]`` is ``d(dx_i/dt)/dx_j`` (the stepper's storage by
    blocks, :func:`~.steppers.block_layout`: ``columns`` is ``arange(n)`` for an
    n x n matrix); only states of one block of :attr:`PneumaticCircuit.jacobian_blocks`
    meet, so every entry has its place.

    Each connector's flows have exact partials in the pressures and
    temperatures at its ports and its own state (:func:`connector_gradient`,
    one evaluation a connector), and each chamber's Eqs. 4-5 in its own state
    (:func:`chamber_own_partials`); the chain rule through Eq. 6 and the chambers' inflows
    (Eq. 5 is linear in them) joins them. The cost grows with the number of
    connectors, not with the square of the states. A boundary's states are
    no column (see :attr:`PneumaticCircuit.jacobian_sparsity`). ``integers``:
    none needed (the model interface's).

    Written out for one small topology by module :mod:`.unrolled`, statement for
    statement: a change here is made there too (``test/test_unrolled.py``).

    One function on purpose: split into a kernel for the connectors' partials
    and one for the chambers' rows, the car's step cost 21.3 us instead of
    17.5 (numba's calls with many array arguments, measured), and the speed
    is this function's reason to be.
    """
    chambers, connectors, rows, knots, coefficients, gas = parameters
    R, cp, cv = gas[0], gas[1], gas[2]
    n, width = chambers.shape[0], jacobian.shape[1]
    pressures, volumes, volume_rates = floats[:n], floats[n:2 * n], floats[2 * n:3 * n]
    chamber_pressures_into(chambers, x, inputs, R, pressures, volumes, volume_rates)
    at = 3 * n
    # The sensitivities of every chamber's mass and enthalpy inflows to every state.
    mass_in, enthalpy_in = floats[at:at + n], floats[at + n:at + 2 * n]
    mass_in[:], enthalpy_in[:] = 0.0, 0.0
    at += 2 * n
    variables = len(GRADIENT_VARIABLES)
    d_ab, d_bc = floats[at:at + variables], floats[at + variables:at + 2 * variables]
    d_rate = floats[at + 2 * variables:at + 3 * variables]
    at += 3 * variables
    sensitivities = floats[at:at + 2 * n * width].reshape((2, n, width))
    d_mass, d_enthalpy = sensitivities[0], sensitivities[1]
    d_mass[:, :], d_enthalpy[:, :] = 0.0, 0.0
    jacobian[:, :] = 0.0
    for k in range(connectors.shape[0]):
        kind, a, b = connectors[k, KIND], connectors[k, PORT_A], connectors[k, PORT_B]
        c, offset = connectors[k, PORT_C], connectors[k, STATE]
        row, row_knots, row_coefficients = rows[k], knots[k], coefficients[k]
        q_ab, q_bc, _ = connector_gradient(kind, a, b, c, offset, row, row_knots,
                                           row_coefficients, t, x, inputs, pressures, d_ab,
                                           d_bc, d_rate)
        book_flows(q_ab, q_bc, cp, x[2 * a + 1], x[2 * b + 1], x[2 * c + 1] if c >= 0 else 0.0,
                   a, b, c, mass_in, enthalpy_in)
        if connectors[k, WEAK]:        # its flows, not its partials; its state's own only
            if offset >= 0:
                jacobian[offset, columns[offset]] = d_rate[6]
            continue
        for port in range(3):
            i = connectors[k, PORT_A + port]
            if i < 0 or chambers[i, BOUNDARY_PRESSURE] > 0.0:
                continue
            # p = M R T / V (Eq. 6): the partials in the chamber's mass and temperature.
            dp_dm, dp_dT = R * x[2 * i + 1] / volumes[i], R * x[2 * i] / volumes[i]
            for own in range(2):
                j = 2 * i + own
                moves_T = own == 1
                scale = dp_dT if moves_T else dp_dm
                d_q_ab = d_ab[2 * port] * scale + (d_ab[2 * port + 1] if moves_T else 0.0)
                d_q_bc = d_bc[2 * port] * scale + (d_bc[2 * port + 1] if moves_T else 0.0)
                flow_sensitivities(q_ab, d_q_ab, cp, x[2 * a + 1], x[2 * b + 1],
                                   moves_T and i == a, moves_T and i == b, columns[j],
                                   a, b, d_mass, d_enthalpy)
                if c >= 0:
                    flow_sensitivities(q_bc, d_q_bc, cp, x[2 * b + 1], x[2 * c + 1],
                                       moves_T and i == b, moves_T and i == c,
                                       columns[j], b, c, d_mass, d_enthalpy)
                if offset >= 0:    # the state's rate (a pipe's flow moves with p, T)
                    jacobian[offset, columns[j]] += (
                        d_rate[2 * port] * scale + (d_rate[2 * port + 1] if moves_T else 0.0))
        if offset >= 0:            # the state (an opening, a flow): its flows, its rate
            flow_sensitivities(q_ab, d_ab[6], cp, x[2 * a + 1], x[2 * b + 1], False,
                               False, columns[offset], a, b, d_mass, d_enthalpy)
            if c >= 0:
                flow_sensitivities(q_bc, d_bc[6], cp, x[2 * b + 1], x[2 * c + 1], False,
                                   False, columns[offset], b, c, d_mass, d_enthalpy)
            jacobian[offset, columns[offset]] = d_rate[6]
    for i in range(n):
        if chambers[i, BOUNDARY_PRESSURE] > 0.0:      # its net inflow; its T is fixed
            for column in range(width):
                jacobian[2 * i, column] = d_mass[i, column]
            continue
        mass, temperature = x[2 * i], x[2 * i + 1]
        # Eq. 5 is linear in the inflows: dT/dt = (H_in - c_v T M_in + ...) / (M c_v).
        per_heat_capacity, cv_temperature = 1.0 / (mass * cv), cv * temperature
        for column in range(width):
            jacobian[2 * i, column] = d_mass[i, column]
            jacobian[2 * i + 1, column] = (
                d_enthalpy[i, column] - cv_temperature * d_mass[i, column]) * per_heat_capacity
        # The chamber's own state, at fixed inflows (through Eq. 6 and the wall too).
        d_mass_own, d_temperature_own = chamber_own_partials(
            chambers[i, WALL_CONDUCTANCE], chambers[i, WALL_TEMPERATURE], R, cv, mass,
            temperature, volumes[i], volume_rates[i], mass_in[i], enthalpy_in[i])
        jacobian[2 * i + 1, columns[2 * i]] += d_mass_own
        jacobian[2 * i + 1, columns[2 * i + 1]] += d_temperature_own


@kernel
def arrays_physical(pressures, temperatures, masses, q_ab, q_bc, forces, boundaries) -> bool:
    """Whether a circuit's outputs are finite, and each chamber's (not a boundary's) pressure
    [Pa], temperature [K] and mass [kg] positive: :meth:`PneumaticCircuit.arrays_problem`'s
    test, without a sentence."""
    for i in range(pressures.shape[0]):
        p, T, m = pressures[i], temperatures[i], masses[i]
        if not (math.isfinite(p) and math.isfinite(T) and math.isfinite(m)):
            return False
        if not boundaries[i] and (p <= 0.0 or T <= 0.0 or m <= 0.0):
            return False
    for values in (q_ab, q_bc, forces):
        for value in values:
            if not math.isfinite(value):
                return False
    return True


class BellowAreas(NamedTuple):
    """Per bellow, its effective area (Eq. 3): a constant, or its table's curve."""
    chambers: np.ndarray         # its chamber
    pairs: np.ndarray            # the input pair that moves it
    areas: np.ndarray            # [m^2], 0 if tabulated
    points: np.ndarray           # its table's points, 0 if constant
    breaks: np.ndarray           # its table's curve (BellowTable.area_spline), bellows x ...
    coefficients: np.ndarray


@dataclass
class CircuitArrays:
    """A circuit's outputs at one time, as arrays in the order of its chambers, its
    connectors (flows a to b and b to c, the state: a valve's opening) and its bellows."""

    pressures: np.ndarray        # [Pa]
    temperatures: np.ndarray     # [K]
    masses: np.ndarray           # [kg]; a boundary's: the net mass it took in
    q_ab: np.ndarray             # [kg/s]
    q_bc: np.ndarray             # [kg/s]
    openings: np.ndarray         # [-] per connector (connector_openings)
    forces: np.ndarray           # [N], per bellow
    crushings: np.ndarray        # [m], per input pair


class PneumaticCircuit(Model):
    """Chambers and connectors, integrated together.

    Parameters
    ----------
    chambers : sequence of Chamber
        Bellows and tanks; a bellow's volume follows its input pair.
    connectors : sequence of Connector
        Each joins two chambers by index.
    gas : PerfectGas
    initial_pressure_Pa : float
        Absolute pressure of every chamber at rest, [Pa].
    initial_temperature_K : float
        Temperature of every chamber at rest, [K].
    atmospheric_pressure_Pa : float
        ``p_a`` of Eq. 3, [Pa].
    name : str
    """

    kernel = staticmethod(circuit_rhs)

    @property
    def kernel_into(self):
        """:func:`circuit_rhs_into`, written out for this circuit's topology if it is small
        (module :mod:`.unrolled`)."""
        unrolled = self._unrolled_kernels()
        return circuit_rhs_into if unrolled is None else unrolled.rhs_into

    @property
    def jacobian_into(self):
        """:func:`circuit_jacobian_into`, written out like :attr:`kernel_into`."""
        unrolled = self._unrolled_kernels()
        return circuit_jacobian_into if unrolled is None else unrolled.jacobian_into

    @cached_property
    def topology(self) -> Topology:
        """What this circuit's kernels written out depend on (:class:`.unrolled.Topology`)."""
        return Topology(tuple(bool(b) for b in self._boundaries),
                        tuple(tuple(int(v) for v in row) for row in self.parameters[1]))

    def _unrolled_kernels(self) -> Optional[UnrolledKernels]:
        """This topology's kernels written out (compiled and cached on first use, module
        :mod:`.unrolled`), or None for a circuit too big for it."""
        if len(self.connectors) > MAX_UNROLLED_CONNECTORS:
            return None
        return unrolled_kernels(self.topology)

    def __init__(self, chambers: Sequence[Chamber], connectors: Sequence[Connector],
                 gas: PerfectGas, initial_pressure_Pa: float, initial_temperature_K: float,
                 atmospheric_pressure_Pa: float = P_ATMOSPHERIC, name: str = 'circuit'):
        self.chambers = tuple(chambers)
        self.connectors = tuple(connectors)
        self.gas = gas
        self.initial_pressure_Pa = initial_pressure_Pa
        self.initial_temperature_K = initial_temperature_K
        self.atmospheric_pressure_Pa = atmospheric_pressure_Pa
        self.name = name
        offset = 2 * len(self.chambers)
        self._state_offsets = []
        for connector in self.connectors:
            ports = (connector.upstream, connector.downstream) + (
                (connector.vent,) if connector.vent >= 0 else ())
            for index in ports:
                if not 0 <= index < len(self.chambers):
                    raise ValueError(f'connector {connector.name!r} names chamber {index}, '
                                     f'the circuit has {len(self.chambers)}')
            self._state_offsets.append(offset if connector.state_size else -1)
            offset += connector.state_size
        self.parameters = self._pack()
        bellows = [c.input_index for c in self.chambers if c.input_index >= 0]
        self.input_size = 2 * (max(bellows) + 1) if bellows else 0

    @property
    def scratch_size(self) -> int:
        """Floats of scratch :func:`circuit_rhs_into` needs."""
        return SCRATCH_PER_CHAMBER * len(self.chambers)

    def jacobian_work(self, width: int) -> tuple[int, int]:
        return jacobian_work_sizes(len(self.chambers), width)

    def _pack(self) -> tuple:
        """The arrays of :func:`circuit_rhs`."""
        m = len(self.connectors)
        chambers = np.array([c.row for c in self.chambers]).reshape(len(self.chambers),
                                                                    ROW_LENGTH)
        connectors = np.array([[c.kind, c.upstream, c.downstream, c.vent, offset,
                                int(c.weak_coupling)]
                               for c, offset in zip(self.connectors, self._state_offsets)],
                              dtype=np.int64).reshape(m, len(PORTS))
        rows = np.array([c.parameters for c in self.connectors]).reshape(m, ROW_SIZE)
        knots = np.array([c.knots for c in self.connectors]).reshape(m, TABLE_KNOTS + 1)
        coefficients = np.array([c.coefficients for c in self.connectors]).reshape(
            m, TABLE_KNOTS + 1, 4)
        gas = np.array([self.gas.R, self.gas.cp, self.gas.cv])
        return chambers, connectors, rows, knots, coefficients, gas

    @property
    def state_names(self) -> tuple[str, ...]:
        names = []
        for chamber in self.chambers:
            names += chamber.state_names()
        for connector in self.connectors:
            names += connector.state_names()
        return tuple(names)

    def initial_state(self, inputs: Sequence[float] = (0.0, 0.0)) -> list[float]:
        """Every chamber at its (or the circuit's) initial pressure; bellows placed by ``inputs``."""
        state = []
        for chamber in self.chambers:
            pressure = chamber.initial_pressure_Pa or self.initial_pressure_Pa
            state += chamber.initial_state(self.gas, pressure, self.initial_temperature_K, inputs)
        for connector in self.connectors:
            state += connector.initial_states()
        return state

    def pressures(self, x, inputs) -> list:
        """Every chamber's pressure [Pa] (Eq. 6; a boundary's own)."""
        return [float(chamber.boundary_pressure_Pa or
                      x[2 * i] * self.gas.R * x[2 * i + 1] / chamber.volume(inputs)[0])
                for i, chamber in enumerate(self.chambers)]

    @cached_property
    def _bellows(self) -> tuple:
        """``(chamber index, input pair, area [m^2] or 0 if tabulated, bellow)`` per bellow."""
        return tuple((i, c.input_index, c.effective_area_m2 if c.table is None else 0.0, c)
                     for i, c in enumerate(self.chambers) if isinstance(c, Bellow))

    @cached_property
    def _constant_areas(self) -> Optional[tuple]:
        """``(chamber indices, areas [m^2])`` if every bellow's effective area is constant
        (no table), else None."""
        areas = self.bellow_areas
        return None if areas.points.any() else (areas.chambers, areas.areas)

    @cached_property
    def bellow_areas(self) -> 'BellowAreas':
        """Per bellow (:attr:`_bellows`' order), what Eq. 3's area is: for a compiled loop
        that computes the bellows' forces itself (the ride's)."""
        tabulated = [b.table for _, _, _, b in self._bellows]
        splines = [t.area_spline() if t is not None else (
            np.zeros(MAX_TABLE_POINTS), np.zeros((4, MAX_TABLE_POINTS - 1))) for t in tabulated]
        return BellowAreas(
            np.array([i for i, _, _, _ in self._bellows], dtype=np.int64),
            np.array([pair for _, pair, _, _ in self._bellows], dtype=np.int64),
            np.array([area for _, _, area, _ in self._bellows], dtype=float),
            np.array([0 if t is None else len(t.crushing_m) for t in tabulated],
                     dtype=np.int64),
            np.array([b for b, _ in splines]).reshape(-1, MAX_TABLE_POINTS),
            np.array([c for _, c in splines]).reshape(-1, 4, MAX_TABLE_POINTS - 1))

    def _forces_of(self, pressures, inputs) -> np.ndarray:
        """Each bellow's force [N] (Eq. 3) at its chamber's pressure."""
        constant = self._constant_areas
        if constant is not None:         # one product, not a loop (a co-simulation's step)
            chambers, areas = constant
            return areas * (pressures[chambers] - self.atmospheric_pressure_Pa)
        forces = np.empty(len(self._bellows))
        for k, (i, pair, area, bellow) in enumerate(self._bellows):
            gauge = pressures[i] - self.atmospheric_pressure_Pa
            forces[k] = area * gauge if area else bellow.force(
                pressures[i], self.atmospheric_pressure_Pa, float(inputs[2 * pair]))
        return forces

    def bellow_forces(self, x, inputs) -> np.ndarray:
        """The bellows' forces [N] alone, as :meth:`state_arrays` has them (the pressures
        without the flows: what a co-simulation's next step needs)."""
        gas = self.parameters[5]
        pressures, _, _ = chamber_pressures(self.parameters[0], x, inputs, gas[0])
        return self._forces_of(pressures, inputs)

    def state_arrays(self, t, x, inputs) -> 'CircuitArrays':
        """The circuit's outputs as arrays (:class:`CircuitArrays`), for a message at every
        step: one compiled call, no names."""
        x, inputs = np.asarray(x, dtype=float), np.asarray(inputs, dtype=float)
        pressures, q_ab, q_bc = circuit_flows(t, x, inputs, self.parameters)
        n = len(self.chambers)
        forces = self._forces_of(pressures, inputs)
        return CircuitArrays(pressures, x[1:2 * n:2].copy(), x[0:2 * n:2].copy(), q_ab, q_bc,
                             connector_openings(t, x, pressures, self.parameters), forces,
                             inputs[0::2].copy())

    def arrays_problem(self, arrays: 'CircuitArrays') -> Optional[str]:
        """What :meth:`~.model.Model.output_problem` would say of the same outputs, or None.

        Checked compiled first (a message at every step: numpy's checks took 60 us of a
        car's step); the sentence is made only for outputs that fail.
        """
        if arrays_physical(arrays.pressures, arrays.temperatures, arrays.masses, arrays.q_ab,
                           arrays.q_bc, arrays.forces, self._boundaries):
            return None
        for name, values in (('pressure', arrays.pressures), ('temperature', arrays.temperatures),
                             ('flow', arrays.q_ab), ('flow', arrays.q_bc),
                             ('force', arrays.forces), ('mass', arrays.masses)):
            if not np.all(np.isfinite(values)):
                return f'a {name} is not finite'
        chambers = ~self._boundaries
        for name, values in (('pressure', arrays.pressures), ('temperature', arrays.temperatures),
                             ('mass', arrays.masses)):
            if np.any(values[chambers] <= 0.0):
                i = int(np.flatnonzero(chambers & (values <= 0.0))[0])
                return f'{self.chambers[i].name}\'s {name} {float(values[i])!r}, expected > 0'
        return None

    @cached_property
    def _boundaries(self) -> np.ndarray:
        return np.array([bool(c.boundary_pressure_Pa) for c in self.chambers])

    @cached_property
    def _output_names(self) -> tuple:
        """Per chamber its outputs' names (the force's None but for a bellow); per connector
        the prefix of its outputs' names: made once, not at every output."""
        chambers = [(f'{c.name}_pressure_Pa', *c.state_names(),
                     f'{c.name}_force_N' if isinstance(c, Bellow) else None)
                    for c in self.chambers]
        return chambers, [f'{c.name}_' for c in self.connectors]

    def outputs(self, t, x, inputs):
        x, inputs = np.asarray(x, dtype=float), np.asarray(inputs, dtype=float)
        pressures, q_ab, q_bc = circuit_flows(t, x, inputs, self.parameters)
        pressures, q_ab, q_bc, states = (pressures.tolist(), q_ab.tolist(), q_bc.tolist(),
                                         x.tolist())
        chamber_names, connector_prefixes = self._output_names
        values = {}
        for i, (chamber, (pressure, mass, temperature, force)) in enumerate(
                zip(self.chambers, chamber_names)):
            values[pressure] = pressures[i]
            values[temperature] = states[2 * i + 1]
            values[mass] = states[2 * i]
            if force is not None:
                values[force] = float(chamber.force(pressures[i], self.atmospheric_pressure_Pa,
                                                    float(inputs[2 * chamber.input_index])))
        temperatures = states[1:2 * len(self.chambers):2]
        for k, (connector, offset, prefix) in enumerate(zip(
                self.connectors, self._state_offsets, connector_prefixes)):
            state = states[offset] if offset >= 0 else 0.0
            for name, value in connector.circuit_outputs(pressures, temperatures, state, t,
                                                         q_ab[k], q_bc[k]).items():
                values[prefix + name] = value
        return values

    @cached_property
    def jacobian_sparsity(self) -> np.ndarray:
        """Which states each rate depends on: a chamber's own two, and through each
        connector the states of the chambers at its ports and the connector's own state.

        A boundary's states (the net mass it gave, its fixed temperature) are no
        column: nothing depends on its net mass, and its temperature, which the
        flows do depend on, never changes (its rate is 0, its row of W the
        identity's, so its increment is 0 in any step, and its column of W
        multiplies that zero): the column is irrelevant to the step.
        """
        n = len(self.state_names)
        pattern = np.zeros((n, n), dtype=np.bool_)
        for i in range(len(self.chambers)):
            pattern[2 * i:2 * i + 2, 2 * i:2 * i + 2] = True
        for connector, offset in zip(self.connectors, self._state_offsets):
            ports = [connector.upstream, connector.downstream] + (
                [connector.vent] if connector.vent >= 0 else [])
            states = [k for i in ports for k in (2 * i, 2 * i + 1)]
            states += [offset] if offset >= 0 else []
            pattern[np.ix_(states, states)] = True
        for i, chamber in enumerate(self.chambers):
            if chamber.boundary_pressure_Pa:
                pattern[:, 2 * i:2 * i + 2] = False
        return pattern

    @cached_property
    def jacobian_blocks(self) -> np.ndarray:
        """Per state, its block of W: the chambers joined by connectors that are not weak
        couplings (:attr:`~.connectors.Connector.weak_coupling`), each with the states of
        its connectors and boundaries; empty if that is one block.

        A weak connector is left out of :func:`circuit_jacobian` entirely (but for its own
        state's diagonal), on both sides: the dropped part of J has the column sums of a
        flow, zero, so the blocks' W keeps every linear invariant (the total air mass,
        the supplies' and atmospheres' accounts) to round-off.
        """
        n = len(self.chambers)
        parent = list(range(n))

        def root(i):
            while parent[i] != i:
                parent[i] = parent[parent[i]]
                i = parent[i]
            return i
        for connector in self.connectors:
            if connector.weak_coupling:
                continue
            ports = [connector.upstream, connector.downstream] + (
                [connector.vent] if connector.vent >= 0 else [])
            for other in ports[1:]:
                parent[root(other)] = root(ports[0])
        numbers = {}
        chamber_block = [numbers.setdefault(root(i), len(numbers)) for i in range(n)]
        if len(numbers) == 1:
            return np.zeros(0, dtype=np.int64)
        blocks = np.repeat(chamber_block, 2)
        states = [chamber_block[c.upstream] for c, offset in
                  zip(self.connectors, self._state_offsets) if offset >= 0]
        return np.concatenate([blocks, np.array(states, dtype=np.int64)]).astype(np.int64)

    @cached_property
    def input_names(self) -> tuple:
        """Per input pair, the bellows it moves (``bellow_1L``; joined by ``+`` if several);
        ``''`` for a circuit of one pair (its bellow needs no name)."""
        names = [[] for _ in range(self.input_size // 2)]
        if len(names) == 1:
            return ('',)
        for chamber in self.chambers:
            if isinstance(chamber, Bellow):
                names[chamber.input_index].append(chamber.name)
        return tuple('+'.join(moved) for moved in names)

    @cached_property
    def crushing_ranges(self) -> tuple:
        """Per input pair, the crushing range [m] that every bellow it moves accepts."""
        ranges = [[-math.inf, math.inf] for _ in range(self.input_size // 2)]
        for chamber in self.chambers:
            if isinstance(chamber, Bellow):
                low, high = chamber.crushing_range_m
                bounds = ranges[chamber.input_index]
                bounds[0], bounds[1] = max(bounds[0], low), min(bounds[1], high)
        return tuple(tuple(bounds) for bounds in ranges)
