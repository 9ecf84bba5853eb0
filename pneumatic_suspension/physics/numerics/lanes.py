"""Table 1's airspring, many instances at once in the processor's vector lanes.

A batch of the paper's airspring (a bellow with a linear volume, a tank, a
Fanno differential pipe between them: ``load_model(model='fanno_differential')``
with other values) is the common case of a parameter study. Stepped one
instance at a time (:mod:`.batch`), each ROS2 step costs some 450 ns a core,
three right-hand sides of 30 ns among them: scalar code, every division and
square root one at a time. Here the instances are the lanes of a structure of
arrays (a state's component ``x[j, lane]``), each part of the step a loop over
the lanes that LLVM vectorises (numba's ``error_model='numpy'``, which drops
the division-by-zero branches that keep it from vectorising anything; 4 lanes
wide, AVX2's registers, on this CPU). The loops call the package's own kernels
(inlined: :func:`~.pipe.fanno_laminar_flow`, :func:`~.pipe.fanno_turbulent_flow`,
:func:`~.chamber.chamber_rates`, ...): the laws are theirs. What does not
vectorise is taken out of the loops or made a select: the Fanno table's lookup
(each lane's table is its own pipe's, a gather, which LLVM does not emit for
every CPU: a scalar loop of its own, each lane's search started from its last
interval) and the laminar or turbulent branch (both laws evaluated, one taken).
The batch of 256 on two cores: 20503-23227 airspring-s/s in two runs, beside
3731-4423 one at a time (``bench/bench_scale.py``, docs/speed.md).

The step is ROS2 as :mod:`._method_template` writes it, with the same
Jacobian (:mod:`.unrolled`'s for this topology: the pipe's exact partials, the
chambers' own, the chain rule through the inflows), but two of its parts
written for this topology (``test/test_lanes.py``):

* ``f_t``, the right-hand side's derivative in time, exactly
  (:func:`_time_derivative`), where the scalar step takes it by a forward
  difference of ``1e-7 h``: one right-hand side of three fewer. That difference
  is ~1e-7 of ``f_t`` off (its truncation), so the lanes agree with the single
  stepper to ~1e-8 of each state's largest magnitude over a run (its own error
  at 1 ms is ~1e-4 to 1e-2 of it; measured, the two errors against a run at a
  16th of the step are the same to 6 digits);
* W's LU without row exchanges (:func:`_factor`), the same solution to
  round-off, where partial pivoting would exchange rows 1.6 times a step here,
  each exchange a select in every lane.

A lane whose step is not physical, or whose W has a small pivot, is flagged;
the batch steps it again by the scalar step, and then by its single stepper's
retries.
"""
import math

from numba import njit
import numpy as np

from ..assembly.circuit import chamber_own_partials
from ..components.chamber import (BOUNDARY_PRESSURE, INPUT_INDEX, TABLE_POINTS, VOLUME,
                                  VOLUME_GRADIENT, WALL_CONDUCTANCE, WALL_TEMPERATURE,
                                  chamber_rates)
from ..components.connectors import FANNO_DIFFERENTIAL
from ..components.pipe import (fanno_differential_rate, fanno_laminar_flow,
                               fanno_laminar_gradient, fanno_oriented_gradient,
                               fanno_turbulent_flow, fanno_turbulent_gradient)
from ..laws.fanno import table_cubic, table_interval_from
from .steppers import ROS2_GAMMA, hermite_acceleration_at_start

#: The topology the lanes step: a bellow (chamber 0) and a tank (chamber 1), a Fanno
#: differential pipe from the tank to the bellow, its flow the fifth state.
LANE_TOPOLOGY = ((False, False), ((FANNO_DIFFERENTIAL, 1, 0, -1, 4, 0),))
#: Per lane, the values the step reads, in order (units: the circuit's rows').
FIELDS = ('bellow_volume', 'bellow_volume_gradient', 'bellow_wall_conductance',
          'bellow_wall_temperature', 'tank_volume', 'tank_wall_conductance',
          'tank_wall_temperature', 'pipe_area', 'pipe_laminar', 'pipe_distributed',
          'pipe_exit_loss', 'pipe_delay', 'gas_constant', 'cp', 'cv', 'pipe_gas_constant')
(BELLOW_VOLUME, BELLOW_GRADIENT, BELLOW_CONDUCTANCE, BELLOW_WALL_T, TANK_VOLUME,
 TANK_CONDUCTANCE, TANK_WALL_T, AREA, LAMINAR, DISTRIBUTED, EXIT_LOSS, DELAY, R_GAS, CP, CV,
 R_PIPE) = range(len(FIELDS))
#: Rows of a right-hand side's work (:func:`_pressures`, :func:`_table_lookups`): the
#: bellow's and the tank's pressures [Pa], the bellow's volume [m^3] and its rate [m^3/s],
#: the pipe's ``s = sqrt(dp / p_up)`` [-], the flow table's value and slope there.
P_BELLOW, P_TANK, V_BELLOW, V_RATE, S, PHI, SLOPE = range(7)
RHS_ROWS = SLOPE + 1
#: The airspring's states: the bellow's and the tank's mass [kg] and temperature [K], the
#: pipe's flow [kg/s] (its model's state_names).
STATES = 5


def fits_lanes(model) -> bool:
    """Whether ``model`` is the airspring the lanes step: its topology, a bellow of a linear
    volume moved by the first input pair, a tank."""
    topology = getattr(model, 'topology', None)
    if topology is None or tuple(topology) != LANE_TOPOLOGY:
        return False
    chambers = model.parameters[0]
    return (chambers[0, INPUT_INDEX] == 0 and chambers[0, TABLE_POINTS] == 0
            and chambers[1, INPUT_INDEX] < 0 and chambers[:, BOUNDARY_PRESSURE].max() <= 0)


def lane_parameters(stacked: tuple) -> tuple:
    """``(values, knots, coefficients)`` of the lanes from a batch's stacked parameter
    arrays (:func:`~.batch._stacked`): ``values`` :data:`FIELDS` x lanes, each lane's
    flow table (lanes x knots, lanes x knots x 4)."""
    chambers, _, rows, knots, coefficients, gas = stacked
    values = np.array([chambers[:, 0, VOLUME], chambers[:, 0, VOLUME_GRADIENT],
                       chambers[:, 0, WALL_CONDUCTANCE], chambers[:, 0, WALL_TEMPERATURE],
                       chambers[:, 1, VOLUME], chambers[:, 1, WALL_CONDUCTANCE],
                       chambers[:, 1, WALL_TEMPERATURE], rows[:, 0, 1], rows[:, 0, 3],
                       rows[:, 0, 4], rows[:, 0, 6], rows[:, 0, 7], gas[:, 0], gas[:, 1],
                       gas[:, 2], rows[:, 0, 0]])
    return (np.ascontiguousarray(values), np.ascontiguousarray(knots[:, 0]),
            np.ascontiguousarray(coefficients[:, 0]))


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _upstream(p_bellow, T_bellow, p_tank, T_tank):
    """``(forward, p_up, T_up, dp)``: whether the tank (the pipe's port a) is upstream, the
    upstream air's pressure [Pa] and temperature [K], and the pressure drop [Pa] >= 0
    (:func:`~.pipe.fanno_algebraic_flow`'s, the same numbers)."""
    forward = p_tank >= p_bellow
    if forward:
        return forward, p_tank, T_tank, p_tank - p_bellow
    return forward, p_bellow, T_bellow, p_bellow - p_tank


@njit(cache=True, _nrt=False, error_model='numpy')
def _pressures(x, inputs, values, work):
    """Eq. 6 per chamber (the bellow's volume linear in its crushing) and the pipe's
    ``s = sqrt(dp / p_up)`` into ``work`` (rows :data:`P_BELLOW` to :data:`S`)."""
    for lane in range(x.shape[1]):
        volume = values[BELLOW_VOLUME, lane] - values[BELLOW_GRADIENT, lane] * inputs[0, lane]
        R = values[R_GAS, lane]
        p_bellow = x[0, lane] * R * x[1, lane] / volume
        p_tank = x[2, lane] * R * x[3, lane] / values[TANK_VOLUME, lane]
        _, p_up, _, drop = _upstream(p_bellow, x[1, lane], p_tank, x[3, lane])
        work[P_BELLOW, lane], work[P_TANK, lane] = p_bellow, p_tank
        work[V_BELLOW, lane] = volume
        work[V_RATE, lane] = -values[BELLOW_GRADIENT, lane] * inputs[1, lane]
        work[S, lane] = math.sqrt(drop / p_up)


@njit(cache=True, _nrt=False)
def _table_lookups(knots, coefficients, work, intervals):
    """The flow table of each lane at its ``s`` (``work`` row :data:`S`): value and slope
    into rows :data:`PHI` and :data:`SLOPE` (a scalar loop: each lane's table is its
    own), each lane's interval tried from its last (``intervals``, kept from call to
    call: ``s`` moves little in a step; measured, the batch of 256 on two cores 7438 ->
    9187 airspring-s/s)."""
    for lane in range(work.shape[1]):
        i, t = table_interval_from(knots[lane], work[S, lane], intervals[lane])
        intervals[lane] = i
        work[PHI, lane], work[SLOPE, lane] = table_cubic(coefficients[lane], i, t)


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _pipe_flow(x, values, work, lane):
    """The Fanno flow from the tank to the bellow and its partials in (p_tank, T_tank,
    p_bellow, T_bellow) (:func:`~.pipe.fanno_algebraic_gradient`, the table looked up
    already), laminar or turbulent without a branch."""
    forward, p_up, T_up, drop = _upstream(work[P_BELLOW, lane], x[1, lane],
                                          work[P_TANK, lane], x[3, lane])
    R = values[R_PIPE, lane]
    below, q_l, p_l, T_l, dp_l = fanno_laminar_gradient(
        R, values[LAMINAR, lane], values[DISTRIBUTED, lane], values[EXIT_LOSS, lane], p_up,
        T_up, drop)
    q_t, p_t, T_t, dp_t = fanno_turbulent_gradient(
        R, values[AREA, lane], work[PHI, lane], work[SLOPE, lane], work[S, lane], p_up, T_up)
    return fanno_oriented_gradient(forward, q_l if below else q_t, p_l if below else p_t,
                                   T_l if below else T_t, dp_l if below else dp_t)


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _pipe_flow_only(x, values, work, lane):
    """:func:`_pipe_flow`'s flow alone (:func:`~.pipe.fanno_algebraic_flow`, the same
    number), for the right-hand side."""
    forward, p_up, T_up, drop = _upstream(work[P_BELLOW, lane], x[1, lane],
                                          work[P_TANK, lane], x[3, lane])
    R = values[R_PIPE, lane]
    below, q_laminar = fanno_laminar_flow(R, values[LAMINAR, lane], values[DISTRIBUTED, lane],
                                          values[EXIT_LOSS, lane], p_up, T_up, drop)
    q = q_laminar if below else fanno_turbulent_flow(R, values[AREA, lane], work[PHI, lane],
                                                     p_up, T_up)
    return q if forward else -q


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _inflows(x, values, lane):
    """The pipe's flow q (its state) into the bellow, from the tank, with the enthalpy of
    the chamber it leaves (:func:`~.circuit.transfer`): the bellow's and the tank's
    ``(mass, enthalpy)`` inflows."""
    q, cp = x[4, lane], values[CP, lane]
    enthalpy = q * cp * (x[3, lane] if q >= 0.0 else x[1, lane])
    return q, enthalpy, -q, -enthalpy


@njit(cache=True, _nrt=False, error_model='numpy')
def _rates(x, values, work, out):
    """Eqs. 4, 5 and 17 of each lane into ``out`` (:func:`~.circuit.circuit_rhs_into`).

    Two loops, not one: LLVM vectorised neither half joined in one loop (measured)."""
    for lane in range(x.shape[1]):
        q_fanno = _pipe_flow_only(x, values, work, lane)
        out[4, lane] = fanno_differential_rate(values[DELAY, lane], q_fanno, x[4, lane])
        m_bellow, e_bellow, _, _ = _inflows(x, values, lane)
        _bellow_rates(x, values, work, lane, m_bellow, e_bellow, out)
    for lane in range(x.shape[1]):
        _, _, m_tank, e_tank = _inflows(x, values, lane)
        _tank_rates(x, values, work, lane, m_tank, e_tank, out)


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _bellow_rates(x, values, work, lane, m_in, e_in, out):
    """Eqs. 4-5 of the bellow (:func:`~.chamber.chamber_rates`) into ``out`` rows 0, 1,
    its inflows given, its wall's heat its own."""
    heat = values[BELLOW_CONDUCTANCE, lane] * (values[BELLOW_WALL_T, lane] - x[1, lane])
    out[0, lane], out[1, lane] = chamber_rates(
        values[CV, lane], x[0, lane], x[1, lane], work[P_BELLOW, lane], work[V_RATE, lane],
        m_in, e_in, heat)


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _tank_rates(x, values, work, lane, m_in, e_in, out):
    """Eqs. 4-5 of the tank (rigid) into ``out`` rows 2, 3, as :func:`_bellow_rates`."""
    heat = values[TANK_CONDUCTANCE, lane] * (values[TANK_WALL_T, lane] - x[3, lane])
    out[2, lane], out[3, lane] = chamber_rates(
        values[CV, lane], x[2, lane], x[3, lane], work[P_TANK, lane], 0.0, m_in, e_in, heat)


@njit(cache=True, _nrt=False)
def rhs_lanes(x, inputs, values, knots, coefficients, work, intervals, out):
    """``dx/dt`` of every lane into ``out`` (states x lanes), on ``work`` (at least
    :data:`RHS_ROWS` x lanes) and each lane's last interval of its flow table (``intervals``)."""
    _pressures(x, inputs, values, work)
    _table_lookups(knots, coefficients, work, intervals)
    _rates(x, values, work, out)


@njit(cache=True, _nrt=False, error_model='numpy')
def _rates_and_jacobian(x, values, work, out, jacobian):
    """:func:`_rates` into ``out`` and ``d(dx/dt)/dx`` into ``jacobian`` (states x states x
    lanes) at once, each flow computed once for both (``work``: :func:`_pressures`' and
    :func:`_table_lookups`' rows). The Jacobian is :mod:`.unrolled`'s
    :func:`~.circuit.circuit_jacobian_into` for this topology: the pipe's state its flow
    (d flow / d state = 1), Eq. 17's rate through the Fanno flow's exact partials, the
    chambers' rows through their inflows and their own partials (the same numbers:
    ``test/test_lanes.py``). Only J's non-zeros are written (:func:`_factor` reads no
    other; zeroing the rest took 2.4 ns a lane). In small loops, which LLVM vectorises."""
    lanes = x.shape[1]
    for lane in range(lanes):
        R, delay = values[R_GAS, lane], values[DELAY, lane]
        q_fanno, d_pa, d_Ta, d_pb, d_Tb = _pipe_flow(x, values, work, lane)
        out[4, lane] = fanno_differential_rate(delay, q_fanno, x[4, lane])
        gain = 2.0 * delay * abs(q_fanno)                      # Eq. 17 in q_fanno
        # p = M R T / V (Eq. 6): the pressures' partials in each chamber's M and T.
        per_bellow, per_tank = R / work[V_BELLOW, lane], R / values[TANK_VOLUME, lane]
        jacobian[4, 2, lane] = gain * d_pa * (x[3, lane] * per_tank)
        jacobian[4, 3, lane] = gain * d_pa * (x[2, lane] * per_tank) + gain * d_Ta
        jacobian[4, 0, lane] = gain * d_pb * (x[1, lane] * per_bellow)
        jacobian[4, 1, lane] = gain * d_pb * (x[0, lane] * per_bellow) + gain * d_Tb
        jacobian[4, 4, lane] = -2.0 * delay * abs(x[4, lane])
    for lane in range(lanes):
        m_in, e_in, _, _ = _inflows(x, values, lane)
        _bellow_rates(x, values, work, lane, m_in, e_in, out)
        _chamber_rows(x, values, lane, 0, 1.0, work[V_BELLOW, lane], work[V_RATE, lane], m_in,
                      e_in, jacobian)
    for lane in range(lanes):
        _, _, m_in, e_in = _inflows(x, values, lane)
        _tank_rates(x, values, work, lane, m_in, e_in, out)
        _chamber_rows(x, values, lane, 1, -1.0, values[TANK_VOLUME, lane], 0.0, m_in, e_in,
                      jacobian)


@njit(cache=True, _nrt=False, error_model='numpy', inline='always')
def _chamber_rows(x, values, lane, chamber, sign, volume, volume_rate, m_in, e_in, jacobian):
    """Chamber ``chamber``'s rows (0: the bellow, the flow's ``sign`` +1 into it; 1: the
    tank, -1): Eqs. 4-5 through the flow's inflow and the enthalpy it carries, that of
    the chamber it leaves (it moves with the flow, column 4, and with that chamber's
    temperature, column 3 from the tank, else 1), then the chamber's own partials."""
    cp, cv, q = values[CP, lane], values[CV, lane], x[4, lane]
    mass, temperature = x[2 * chamber, lane], x[2 * chamber + 1, lane]
    upstream_T = x[3, lane] if q >= 0.0 else x[1, lane]
    d_h_flow = cp * upstream_T                         # the enthalpy flow q cp T_upstream
    d_h_tank_T = cp * q if q >= 0.0 else 0.0
    d_h_bellow_T = 0.0 if q >= 0.0 else cp * q
    per_heat_capacity, cv_temperature = 1.0 / (mass * cv), cv * temperature
    rows = 2 * chamber
    conductance = values[BELLOW_CONDUCTANCE if chamber == 0 else TANK_CONDUCTANCE, lane]
    wall_temperature = values[BELLOW_WALL_T if chamber == 0 else TANK_WALL_T, lane]
    jacobian[rows, 4, lane] = sign
    jacobian[rows + 1, 4, lane] = (sign * d_h_flow - cv_temperature * sign) * per_heat_capacity
    jacobian[rows + 1, 3, lane] = (sign * d_h_tank_T) * per_heat_capacity
    jacobian[rows + 1, 1, lane] = (sign * d_h_bellow_T) * per_heat_capacity
    d_mass_own, d_temperature_own = chamber_own_partials(
        conductance, wall_temperature, values[R_GAS, lane], cv, mass, temperature, volume,
        volume_rate, m_in, e_in)
    jacobian[rows + 1, rows, lane] = d_mass_own               # its first term
    jacobian[rows + 1, rows + 1, lane] += d_temperature_own


#: The smallest pivot W's LU takes without exchanging rows (:func:`_factor`); a lane with a
#: smaller one is stepped by the scalar step, which pivots.
SMALLEST_PIVOT = 0.5


@njit(cache=True, _nrt=False, error_model='numpy')
def _factor(w, gamma_h, good):
    """``W = I - gamma h J`` (``w`` J on entry) and its LU in place, per lane, without row
    exchanges, the pivots' reciprocals on the diagonal (as :func:`~.steppers._lu_factor_into`
    stores them); ``good[lane]`` made False where a pivot is under :data:`SMALLEST_PIVOT`
    or not finite.

    Written out for this topology's J: the chambers' masses move with the flow alone
    (rows 0 and 2: W's diagonal 1 and column 4), the bellow's temperature not with the
    tank's mass nor the tank's with the bellow's, and nothing fills in. W's diagonal is
    ``1 - gamma h J_ii``, J's diagonal Eq. 17's ``-2 delta |q| <= 0`` and the chambers' own
    partials (~1/s at these motions, beside ``1 / (gamma h)`` = 590/s at 1 ms): its pivots
    stay near 1 or above, and the multipliers (the temperatures' rows in the masses, ~3 at
    1 ms) grow nothing. Partial pivoting, which the scalar LU does, exchanges rows there
    for the states' units (a kilogram against a kelvin), 1.6 times a step (measured), for
    the same solution to round-off; here each exchange would cost its selects in every
    lane (26 ns a lane of a step of 143, measured, when the lanes pivoted)."""
    for lane in range(w.shape[2]):
        g = -gamma_h
        w04, w24 = g * w[0, 4, lane], g * w[2, 4, lane]
        w10, w11, w13, w14 = (g * w[1, 0, lane], 1.0 + g * w[1, 1, lane], g * w[1, 3, lane],
                              g * w[1, 4, lane])
        w31, w32, w33, w34 = (g * w[3, 1, lane], g * w[3, 2, lane], 1.0 + g * w[3, 3, lane],
                              g * w[3, 4, lane])
        w40, w41, w42, w43, w44 = (g * w[4, 0, lane], g * w[4, 1, lane], g * w[4, 2, lane],
                                   g * w[4, 3, lane], 1.0 + g * w[4, 4, lane])
        # Column 0 (pivot 1): rows 1 and 4, through row 0's column 4.
        w14 -= w10 * w04
        w44 -= w40 * w04
        # Column 1: rows 3 and 4, through row 1's columns 3 and 4.
        r1 = 1.0 / w11
        l31, l41 = w31 * r1, w41 * r1
        w33, w34 = w33 - l31 * w13, w34 - l31 * w14
        w43, w44 = w43 - l41 * w13, w44 - l41 * w14
        # Column 2 (pivot 1): rows 3 and 4, through row 2's column 4.
        w34 -= w32 * w24
        w44 -= w42 * w24
        # Column 3: row 4.
        r3 = 1.0 / w33
        l43 = w43 * r3
        w44 -= l43 * w34
        r4 = 1.0 / w44
        # Each pivot finite and not small (False for a NaN: its comparisons are False).
        good[lane] &= ((SMALLEST_PIVOT <= abs(w11) < math.inf)
                       & (SMALLEST_PIVOT <= abs(w33) < math.inf)
                       & (SMALLEST_PIVOT <= abs(w44) < math.inf))
        w[0, 4, lane] = w04                      # rows 0 and 2: pivots of 1, not stored
        w[1, 0, lane], w[1, 1, lane], w[1, 3, lane], w[1, 4, lane] = w10, r1, w13, w14
        w[2, 4, lane] = w24
        w[3, 1, lane], w[3, 2, lane], w[3, 3, lane], w[3, 4, lane] = l31, w32, r3, w34
        w[4, 0, lane], w[4, 1, lane], w[4, 2, lane], w[4, 3, lane], w[4, 4, lane] = (
            w40, l41, w42, l43, r4)


@njit(cache=True, _nrt=False, error_model='numpy')
def _solve(lu, b, y):
    """``W y = b`` per lane with :func:`_factor`'s LU: forward through L's non-zeros, back
    through U's, multiplied by the pivots' reciprocals."""
    for lane in range(b.shape[1]):
        y0, y2 = b[0, lane], b[2, lane]
        y1 = b[1, lane] - lu[1, 0, lane] * y0
        y3 = b[3, lane] - lu[3, 1, lane] * y1 - lu[3, 2, lane] * y2
        y4 = (b[4, lane] - lu[4, 0, lane] * y0 - lu[4, 1, lane] * y1 - lu[4, 2, lane] * y2
              - lu[4, 3, lane] * y3)
        y4 *= lu[4, 4, lane]
        y3 = (y3 - lu[3, 4, lane] * y4) * lu[3, 3, lane]
        y2 = y2 - lu[2, 4, lane] * y4
        y1 = (y1 - lu[1, 3, lane] * y3 - lu[1, 4, lane] * y4) * lu[1, 1, lane]
        y0 = y0 - lu[0, 4, lane] * y4
        y[0, lane], y[1, lane], y[2, lane], y[3, lane], y[4, lane] = y0, y1, y2, y3, y4


#: Rows of :func:`step_lanes`' work array (its lanes wide).
WORK_ROWS = RHS_ROWS + 4 * STATES + STATES * STATES


@njit(cache=True, _nrt=False)
def step_lanes(t, x, inputs, inputs_next, h, values, knots, coefficients, work, intervals,
               out, good):
    """ROS2's step (:func:`~._method_template.step_ros2`, its W the model's Jacobian, its
    ``f_t`` exact) of every lane into ``out`` (states x lanes), on ``work``
    (:data:`WORK_ROWS` x lanes, and ``intervals``, each lane's last interval of its flow
    table, kept between steps); ``good[lane]`` False where the result is not physical or
    W's pivots small (the scalar step's retry takes that lane over). ``t`` [s], the scalar
    step's argument, is not read: the airspring's rates see time through its inputs."""
    # Rows reused once read for the last time (a block of 128 lanes' work, values and
    # states, some 85 kB, is past L1 already): the pressures and lookups at the state
    # (x, then the second stage's), f0 (then the second stage's right-hand side), f_t
    # (then k2).
    at_state, f0, f_t, shifted, k1 = (
        work[0:RHS_ROWS], work[RHS_ROWS:RHS_ROWS + STATES],
        work[RHS_ROWS + STATES:RHS_ROWS + 2 * STATES],
        work[RHS_ROWS + 2 * STATES:RHS_ROWS + 3 * STATES],
        work[RHS_ROWS + 3 * STATES:RHS_ROWS + 4 * STATES])
    at = RHS_ROWS + 4 * STATES
    w = work[at:at + STATES * STATES].reshape((STATES, STATES, work.shape[1]))
    gamma_h = ROS2_GAMMA * h
    for lane in range(x.shape[1]):
        good[lane] = True                          # until a part of the step says otherwise
    _pressures(x, inputs, values, at_state)
    _table_lookups(knots, coefficients, at_state, intervals)
    _rates_and_jacobian(x, values, at_state, f0, w)
    _time_derivative(x, inputs, inputs_next, h, values, at_state, w, f_t)
    for i in range(STATES):
        for lane in range(x.shape[1]):
            shifted[i, lane] = f0[i, lane] + gamma_h * f_t[i, lane]
    _factor(w, gamma_h, good)
    _solve(w, shifted, k1)
    for i in range(STATES):
        for lane in range(x.shape[1]):
            shifted[i, lane] = x[i, lane] + h * k1[i, lane]
    derivative, k2 = f0, f_t
    rhs_lanes(shifted, inputs_next, values, knots, coefficients, at_state, intervals,
              derivative)
    for i in range(STATES):
        for lane in range(x.shape[1]):
            shifted[i, lane] = derivative[i, lane] - 2.0 * k1[i, lane] - gamma_h * f_t[i, lane]
    _solve(w, shifted, k2)
    _update(x, h, k1, k2, out, good)


@njit(cache=True, _nrt=False, error_model='numpy')
def _time_derivative(x, inputs, inputs_next, h, values, work, jacobian, f_t):
    """``df/dt`` at fixed state [state units / s^2] of each lane, ROS2's ``f_t``, exactly:
    time moves the bellow alone, its volume ``V`` at ``dV/dt`` and ``dV/dt`` at ``d2V/dt2``
    (the Hermite cubic's second derivative at the step's start, the motion
    :func:`~.steppers.interpolate_inputs` gives the scalar step). Of the rates only two
    move (the masses' are the flow, the tank's temperature sees the state alone):

    * Eq. 17's, through the Fanno flow's pressure drop: the bellow's pressure at fixed
      mass moves as ``dp/dt = -p dV/dt / V``, which its mass would move by
      ``-M dV/dt / V``: ``jacobian[4, 0] (-M dV/dt / V)``;
    * the bellow's temperature (Eq. 5, ``dT/dt = N / (M c_v)``, ``N`` holding
      ``-p dV/dt``): ``(p (dV/dt)^2 / V - p d2V/dt2) / (M c_v)``.

    The scalar step takes ``f_t`` by a forward difference of ``1e-7 h``, ~1e-7 of it
    off (its truncation, ``test/test_lanes.py``): a step of the two agrees to ~1e-8."""
    per_h = 1.0 / h
    for lane in range(x.shape[1]):
        gradient = values[BELLOW_GRADIENT, lane]
        acceleration = hermite_acceleration_at_start(inputs[0, lane], inputs[1, lane],
                                                     inputs_next[0, lane], inputs_next[1, lane],
                                                     per_h)
        volume, volume_rate = work[V_BELLOW, lane], work[V_RATE, lane]
        volume_acceleration = -gradient * acceleration
        pressure = work[P_BELLOW, lane]
        f_t[0, lane], f_t[2, lane], f_t[3, lane] = 0.0, 0.0, 0.0
        f_t[4, lane] = jacobian[4, 0, lane] * (-x[0, lane] * volume_rate / volume)
        f_t[1, lane] = ((pressure * volume_rate * volume_rate / volume
                         - pressure * volume_acceleration) / (x[0, lane] * values[CV, lane]))


@njit(cache=True, _nrt=False, error_model='numpy')
def _update(x, h, k1, k2, out, good):
    """``x + h (3 k1 + k2) / 2`` and whether it is physical (every value finite, the masses
    and temperatures, the first four states, > 0: :func:`~.model.is_physical`)."""
    for i in range(STATES):
        lowest = 0.0 if i < 4 else -math.inf          # each value above it, and finite
        for lane in range(x.shape[1]):
            value = x[i, lane] + h * (1.5 * k1[i, lane] + 0.5 * k2[i, lane])
            out[i, lane] = value
            good[lane] &= lowest < value < math.inf     # False for a NaN too
