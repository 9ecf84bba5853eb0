"""A circuit's right-hand side and Jacobian written out for its topology.

:func:`~.circuit.circuit_rhs_into` and :func:`~.circuit.circuit_jacobian_into`
serve every circuit: they loop over its chambers and connectors, read each
connector's kind and ports from an array, dispatch on the kind, and keep
pressures and inflows in scratch arrays. For a circuit of a few chambers that
bookkeeping costs as much as the physics (Table 1's right-hand side 61 ns,
about half of it the loops, measured). Here the same functions are written
out, as Python source, for one topology: a statement per chamber and
connector, their kinds and ports literal (numba folds the dispatch away),
pressures and inflows local variables. The physics are the very kernels the
generic functions call (:func:`~.connectors.connector_flow`,
:func:`~.circuit.connector_gradient`, :func:`~.circuit.chamber_derivative`,
...), so the numbers are theirs, to round-off (``test/test_unrolled.py``).

The source is compiled like the steppers' (:func:`~._jit.cached_module`: cached on
disk, one module per topology). :class:`~.circuit.PneumaticCircuit` takes these
kernels for circuits of at most :data:`MAX_UNROLLED_CONNECTORS` connectors: the
paper's airspring (measured, Table 1: right-hand side 61 -> 30 ns, Jacobian 149
-> 84, the step 500 -> 375, its first compilation 14.6 -> 10.3 s; the Jacobian 74 ns
since the chambers' own partials are exact). A bigger
circuit keeps the generic kernels, compiled once for every circuit: each
topology written out is compiled anew, some 7 s a connector (the car's eleven,
79 s), and the car stepped only 3 % faster for it. What is
the same between two instances of one topology is what the source holds;
every value (volumes, pipe sizes, valve settings) stays in the parameter
arrays, so one compiled kernel serves a batch of instances.
"""
from functools import lru_cache
from typing import NamedTuple

from .._jit import cached_module
from ..components.connectors import LEVELLING_VALVE

#: The largest circuit (in connectors) whose kernels are written out (module docstring).
MAX_UNROLLED_CONNECTORS = 1


class Topology(NamedTuple):
    """What the written-out kernels depend on: per chamber, whether it is a boundary (a
    fixed pressure); per connector, its kind, ports a, b, c (-1: none), the offset of its
    state in x (-1: none) and whether it is a weak coupling (:data:`~.circuit.PORTS`)."""
    is_boundary: tuple
    connectors: tuple


class UnrolledKernels(NamedTuple):
    """``rhs_into`` and ``jacobian_into`` of one topology, the signatures of
    :func:`~.circuit.circuit_rhs_into` and :func:`~.circuit.circuit_jacobian_into`."""
    rhs_into: object
    jacobian_into: object


@lru_cache(maxsize=None)
def unrolled_kernels(topology: Topology) -> UnrolledKernels:
    """The kernels of ``topology``, compiled (on first call) and cached on disk."""
    # One module per topology: circuits of one topology share its kernels (a batch of
    # them, its step). Its name is the digest of its source and of the physics' files
    # (cached_module), which is all it depends on: 'unrolled' only marks it cacheable.
    module = cached_module(_source(topology), 'unrolled')
    return UnrolledKernels(module.rhs_into, module.jacobian_into)


def _source(topology: Topology) -> str:
    return '\n'.join([_HEADER, *_rhs_lines(topology), '', '', *_jacobian_lines(topology), ''])


_HEADER = '''# A circuit's kernels written out for its topology: written by physics.unrolled
from numba import njit

from pneumatic_suspension.physics.assembly.circuit import (chamber_derivative,
                                                           chamber_own_partials,
                                                           connector_gradient)
from pneumatic_suspension.physics.components.chamber import (BOUNDARY_PRESSURE,
                                                             WALL_CONDUCTANCE,
                                                             WALL_TEMPERATURE, chamber_volume)
from pneumatic_suspension.physics.components.connectors import (connector_flow,
                                                                levelling_valve_rates)

'''


def _rhs_lines(topology: Topology) -> list:
    """:func:`~.circuit.circuit_rhs_into` written out."""
    offsets = sorted(c[4] for c in topology.connectors if c[4] >= 0)
    chambers = len(topology.is_boundary)
    # Every derivative is written below (the generic kernel zeroes them first): one state
    # a connector at most, right after the chambers'.
    assert offsets == list(range(2 * chambers, 2 * chambers + len(offsets))), offsets
    lines = ['@njit(cache=True, _nrt=False)',
             'def rhs_into(t, x, inputs, parameters, scratch, derivative):',
             *_indent(_chambers_and_inflows(topology))]
    for k, (kind, a, b, c, offset, weak) in enumerate(topology.connectors):
        lines += _indent(_flows(topology, k, gradient=False))
        if offset >= 0:
            lines.append(f'    derivative[{offset}] = rate_{k}')
    for i, boundary in enumerate(topology.is_boundary):
        if boundary:                                   # the net inflow; T stays
            lines.append(f'    derivative[{2 * i}], derivative[{2 * i + 1}] = m_{i}, 0.0')
        else:                                          # Eqs. 4, 5
            lines.append(f'    derivative[{2 * i}], derivative[{2 * i + 1}] = chamber_derivative('
                         f'chambers, {i}, cv, x[{2 * i}], x[{2 * i + 1}], p_{i}, dV_{i}, m_{i}, '
                         f'e_{i})')
    return lines


def _chambers_and_inflows(topology: Topology) -> list:
    """Eq. 6 per chamber (a boundary's own pressure), and its inflows, zero."""
    lines = ['chambers, connectors, rows, knots, coefficients, gas = parameters',
             'R, cp, cv = gas[0], gas[1], gas[2]']
    for i, boundary in enumerate(topology.is_boundary):
        if boundary:
            lines.append(f'p_{i}, V_{i}, dV_{i} = chambers[{i}, BOUNDARY_PRESSURE], 1.0, 0.0')
        else:
            lines += [f'V_{i}, dV_{i} = chamber_volume(chambers[{i}], inputs)',
                      f'p_{i} = x[{2 * i}] * R * x[{2 * i + 1}] / V_{i}']
        lines.append(f'm_{i} = e_{i} = 0.0')
    return lines


def _flows(topology: Topology, k: int, gradient: bool) -> list:
    """Connector k's flows (with their partials into ``d_ab``, ``d_bc``, ``d_rate`` if
    ``gradient``: the arrays of :func:`~.circuit.connector_gradient`) booked into the
    inflows of its ports, as :func:`~.circuit.book_flows` does."""
    kind, a, b, c, offset, weak = topology.connectors[k]
    state = f'x[{offset}]' if offset >= 0 else '0.0'
    lines = [f'# connector {k}: kind {kind}, {a} -> {b}' + (f' -> {c}' if c >= 0 else '')]
    if gradient:
        lines.append(f'q_ab_{k}, q_bc_{k}, rate_{k} = connector_gradient({kind}, {a}, {b}, {c}, '
                     f'{offset}, rows[{k}], knots[{k}], coefficients[{k}], t, x, inputs, '
                     f'pressures, d_ab, d_bc, d_rate)')
    elif kind == LEVELLING_VALVE:
        lines.append(f'q_ab_{k}, q_bc_{k}, rate_{k} = levelling_valve_rates(rows[{k}], {state}, '
                     f'inputs, p_{a}, x[{2 * a + 1}], p_{b}, x[{2 * b + 1}], p_{c})')
    else:                              # two ports: no flow b -> c (connector_flows' 0)
        lines += [f'q_ab_{k}, rate_{k} = connector_flow({kind}, rows[{k}], knots[{k}], '
                  f'coefficients[{k}], t, p_{a}, x[{2 * a + 1}], p_{b}, x[{2 * b + 1}], '
                  f'{state})', f'q_bc_{k} = 0.0']
    lines += _transfer(f'q_ab_{k}', a, b)
    if c >= 0:
        lines += _transfer(f'q_bc_{k}', b, c)
    return lines


def _transfer(q: str, a: int, b: int) -> list:
    """:func:`~.circuit.transfer`: the flow ``q`` from chamber a to b, with the enthalpy of
    the one it leaves."""
    return [f'enthalpy = {q} * cp * (x[{2 * a + 1}] if {q} >= 0.0 else x[{2 * b + 1}])',
            f'm_{a} -= {q}', f'm_{b} += {q}', f'e_{a} -= enthalpy', f'e_{b} += enthalpy']


def _jacobian_lines(topology: Topology) -> list:
    """:func:`~.circuit.circuit_jacobian_into` written out: the same chain rule, its
    sensitivities of the inflows local variables (``dm_i_j``, ``de_i_j``: of chamber i's
    mass and enthalpy inflows to state j) where the generic one keeps arrays."""
    n = len(topology.is_boundary)
    lines = ['@njit(cache=True, _nrt=False)',
             'def jacobian_into(t, x, inputs, parameters, columns, jacobian, floats, integers):',
             *_indent(_chambers_and_inflows(topology)),
             f'    pressures = floats[:{n}]']
    lines += [f'    pressures[{i}] = p_{i}' for i in range(n)]
    lines += [f'    d_ab, d_bc, d_rate = floats[{n}:{n + 7}], floats[{n + 7}:{n + 14}], '
              f'floats[{n + 14}:{n + 21}]',
              '    jacobian[:, :] = 0.0']
    sensitivities = _Sensitivities()
    for k, connector in enumerate(topology.connectors):
        lines += _indent(_flows(topology, k, gradient=True))
        lines += _indent(_connector_partials(topology, k, connector, sensitivities))
    for i, boundary in enumerate(topology.is_boundary):
        lines += _indent(_chamber_rows(i, boundary, sensitivities))
    return lines


class _Sensitivities:
    """The inflows' sensitivities written so far, as (chamber, state) pairs in order."""

    def __init__(self):
        self.written = []

    def add(self, i: int, j: int, sign: str, d_q: str, d_h: str) -> list:
        """Lines adding ``sign`` (``'+'`` or ``'-'``) ``d_q`` and ``d_h`` to chamber i's
        sensitivities to state j."""
        lines = []
        if (i, j) not in self.written:
            self.written.append((i, j))
            lines.append(f'dm_{i}_{j} = de_{i}_{j} = 0.0')
        return lines + [f'dm_{i}_{j} {sign}= {d_q}', f'de_{i}_{j} {sign}= {d_h}']

    def of_chamber(self, i: int) -> list:
        """The states chamber i's inflows move, in the order they were first written."""
        return [j for (row, j) in self.written if row == i]


def _connector_partials(topology: Topology, k: int, connector: tuple,
                        sensitivities: _Sensitivities) -> list:
    """Connector k's partials booked through Eq. 6 into the inflows' sensitivities and its
    own state's row (the generic Jacobian's loop over ports, written out)."""
    kind, a, b, c, offset, weak = connector
    q_ab, q_bc, d_ab, d_bc, d_rate = f'q_ab_{k}', f'q_bc_{k}', 'd_ab', 'd_bc', 'd_rate'
    if weak:                           # its flows, not its partials; its state's own only
        return [f'jacobian[{offset}, columns[{offset}]] = {d_rate}[6]'] if offset >= 0 else []
    lines = []
    for port, i in enumerate((a, b, c)):
        if i < 0 or topology.is_boundary[i]:
            continue
        # p = M R T / V (Eq. 6): the partials in the chamber's mass and temperature.
        lines.append(f'dp_dm, dp_dT = R * x[{2 * i + 1}] / V_{i}, R * x[{2 * i}] / V_{i}')
        for own in range(2):
            j, moves_T = 2 * i + own, own == 1
            scale = 'dp_dT' if moves_T else 'dp_dm'

            def partial(d):
                return f'{d}[{2 * port}] * {scale}' + (f' + {d}[{2 * port + 1}]' if moves_T
                                                       else '')
            lines += _flow_sensitivities(q_ab, partial(d_ab), a, b, moves_T and i == a,
                                         moves_T and i == b, j, sensitivities)
            if c >= 0:
                lines += _flow_sensitivities(q_bc, partial(d_bc), b, c, moves_T and i == b,
                                             moves_T and i == c, j, sensitivities)
            if offset >= 0:            # the state's rate (a pipe's flow moves with p, T)
                lines.append(f'jacobian[{offset}, columns[{j}]] += {partial(d_rate)}')
    if offset >= 0:                    # the state (an opening, a flow): its flows, its rate
        lines += _flow_sensitivities(q_ab, f'{d_ab}[6]', a, b, False, False, offset,
                                     sensitivities)
        if c >= 0:
            lines += _flow_sensitivities(q_bc, f'{d_bc}[6]', b, c, False, False, offset,
                                         sensitivities)
        lines.append(f'jacobian[{offset}, columns[{offset}]] = {d_rate}[6]')
    return lines


def _flow_sensitivities(q: str, d_q: str, i_from: int, i_to: int, from_temperature: bool,
                        to_temperature: bool, j: int, sensitivities: _Sensitivities) -> list:
    """:func:`~.circuit.flow_sensitivities` written out: ``d q / d x_j`` of a flow from
    chamber ``i_from`` to ``i_to``, and of its enthalpy, that of the chamber it leaves."""
    T_from, T_to = f'x[{2 * i_from + 1}]', f'x[{2 * i_to + 1}]'
    moved = (f' + (cp * {q} if {q} >= 0.0 else 0.0)' if from_temperature else
             f' + (0.0 if {q} >= 0.0 else cp * {q})' if to_temperature else '')
    lines = [f'd_q = {d_q}', f'd_h = cp * ({T_from} if {q} >= 0.0 else {T_to}) * d_q{moved}']
    return (lines + sensitivities.add(i_from, j, '-', 'd_q', 'd_h')
            + sensitivities.add(i_to, j, '+', 'd_q', 'd_h'))


def _chamber_rows(i: int, boundary: bool, sensitivities: _Sensitivities) -> list:
    """Chamber i's rows: Eqs. 4-5 through its inflows' sensitivities, then in its own state
    at fixed inflows (:func:`~.circuit.chamber_own_partials`)."""
    depends_on = sensitivities.of_chamber(i)
    if boundary:                       # its net inflow; its T is fixed
        return [f'jacobian[{2 * i}, columns[{j}]] = dm_{i}_{j}' for j in depends_on]
    # Eq. 5 is linear in the inflows: dT/dt = (H_in - c_v T M_in + ...) / (M c_v).
    lines = [f'per_heat_capacity, cv_temperature = 1.0 / (x[{2 * i}] * cv), cv * x[{2 * i + 1}]']
    for j in depends_on:
        lines += [f'jacobian[{2 * i}, columns[{j}]] = dm_{i}_{j}',
                  f'jacobian[{2 * i + 1}, columns[{j}]] = (de_{i}_{j} - cv_temperature * '
                  f'dm_{i}_{j}) * per_heat_capacity']
    lines += [f'd_mass_own, d_temperature_own = chamber_own_partials(chambers[{i}, '
              f'WALL_CONDUCTANCE], chambers[{i}, WALL_TEMPERATURE], R, cv, x[{2 * i}], '
              f'x[{2 * i + 1}], V_{i}, dV_{i}, m_{i}, e_{i})',
              f'jacobian[{2 * i + 1}, columns[{2 * i}]] += d_mass_own',
              f'jacobian[{2 * i + 1}, columns[{2 * i + 1}]] += d_temperature_own']
    return lines


def _indent(lines: list) -> list:
    return ['    ' + line for line in lines]
