"""Chambers and circuits: conservation of mass and energy, isentropic limits, heat exchange.

Heating under sustained excitation, and the wall exchange that bounds it: test_thermal.py.
"""
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from pneumatic_suspension.configuration import MODEL_NAMES, load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.components.chamber import Bellow, Chamber, WallHeatExchange
from pneumatic_suspension.physics.assembly.circuit import PneumaticCircuit
from pneumatic_suspension.physics.laws.gas import PerfectGas
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper, solve_reference

ADIABATIC = WallHeatExchange(0.0, 1.0, 293.0)


def _closed_bellow_and_tank():
    """Table 1's bellow and tank with no pipe between them: every port closed."""
    bellow = Bellow('bellow', 11.6e-3, ADIABATIC, volume_gradient_m2=0.13, effective_area_m2=0.13)
    tank = Chamber('tank', 27e-3, ADIABATIC)
    return PneumaticCircuit([bellow, tank], [], PerfectGas(), 4e5, 293.0)


def _run(model, signal, duration, step=1e-3):
    stepper = FixedStepStepper(model, model.initial_state(signal(0.0)))
    states = [list(stepper.x)]
    n = int(round(duration / step))
    for k in range(n):
        states.append(stepper.advance(step, signal(k * step), signal((k + 1) * step)))
    return np.arange(n + 1) * step, np.array(states)


def test_closed_ports_conserve_every_chamber_mass_exactly():
    model = _closed_bellow_and_tank()
    _, states = _run(model, Sine(0.02, 5.0), 0.6)
    assert np.all(states[:, 0] == states[0, 0])
    assert np.all(states[:, 2] == states[0, 2])


def test_closed_bellow_follows_the_isentrope():
    model = _closed_bellow_and_tank()
    signal = Sine(0.02, 5.0)
    t = np.linspace(0.0, 0.4, 41)
    gamma = model.gas.gamma
    # The reference to its tolerance; the second-order ROS2 at 1 ms to 1e-4
    # (its entropy drifts by about 3e-7 per cycle, far below any wall heat flow).
    for states, tolerance in ((solve_reference(model, signal, t), 1e-8),
                              (_run(model, signal, 0.4)[1][::10], 1e-4)):
        invariants = [model.outputs(0.0, x, signal(tk))['bellow_pressure_Pa']
                      * model.chambers[0].volume(signal(tk))[0] ** gamma
                      for tk, x in zip(t, states)]
        assert np.ptp(invariants) / invariants[0] < tolerance       # p V^gamma constant


@pytest.mark.parametrize('name', list(PIPE_MODELS))
def test_open_pipe_conserves_the_total_mass_to_round_off(name):
    model = load_model(model=name)
    _, states = _run(model, Sine(0.02, 10.0), 0.3)
    total = states[:, 0] + states[:, 2]
    assert np.max(np.abs(total / total[0] - 1)) < 1e-13


@settings(max_examples=100, deadline=None)
@given(name=st.sampled_from(list(PIPE_MODELS)),
       p_bellow=st.floats(1.5e5, 8e5), p_tank=st.floats(1.5e5, 8e5),
       T_bellow=st.floats(250.0, 400.0), T_tank=st.floats(250.0, 400.0),
       q=st.floats(-0.3, 0.3), z=st.floats(-0.03, 0.03), z_dot=st.floats(-2.0, 2.0))
def test_internal_energy_changes_only_by_the_bellow_work(name, p_bellow, p_tank, T_bellow,
                                                         T_tank, q, z, z_dot):
    """Eq. 5 bookkeeping: enthalpy leaving one chamber enters the other; only p dV remains."""
    model = load_model(model=name)
    gas = model.gas
    volume_b, volume_rate_b = model.chambers[0].volume((z, z_dot))
    x = [gas.mass(p_bellow, T_bellow, volume_b), T_bellow,
         gas.mass(p_tank, T_tank, 27e-3), T_tank] + [q] * model.connectors[0].state_size
    dx = model.rhs(0.0, x, (z, z_dot))
    energy_rate = gas.cv * (dx[0] * x[1] + x[0] * dx[1] + dx[2] * x[3] + x[2] * dx[3])
    assert energy_rate == pytest.approx(-p_bellow * volume_rate_b,
                                        rel=1e-9, abs=1e-9 * p_bellow * abs(volume_rate_b) + 1e-9)


def test_wall_heat_exchange_relaxes_a_closed_tank_exponentially():
    exchange = WallHeatExchange(10.0, 0.5, 293.0)
    tank = Chamber('tank', 27e-3, exchange)
    model = PneumaticCircuit([tank], [], PerfectGas(), 4e5, 350.0)
    stepper = FixedStepStepper(model)
    mass = stepper.x[0]
    tau = mass * model.gas.cv / (10.0 * 0.5)
    for _ in range(20000):
        stepper.advance(1e-3, ())
    expected = 293.0 + (350.0 - 293.0) * math.exp(-20.0 / tau)
    assert stepper.x[1] == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_rest_is_an_equilibrium(name):
    model = load_model(model=name)
    x = model.initial_state()
    derivative = model.rhs(0.0, x, (0.0, 0.0))
    # Only the round-off of p = M R T / V: each state changes by less than
    # 1e-12 of itself per second (1e-12 absolute for states that are zero).
    for value, rate in zip(x, derivative):
        assert abs(rate) < 1e-12 * max(abs(value), 1.0)


def test_connector_must_name_existing_chambers():
    from pneumatic_suspension.physics.components.pipe import PipeGeometry
    from pneumatic_suspension.physics.components.pipe_models import FannoAlgebraicPipe
    pipe = FannoAlgebraicPipe('pipe', PipeGeometry(1.0, 0.018, 0.03), PerfectGas(), 0, 3)
    with pytest.raises(ValueError, match="connector 'pipe' names chamber 3"):
        PneumaticCircuit([Chamber('tank', 0.01, ADIABATIC)], [pipe], PerfectGas(), 4e5, 293.0)


# -- the Jacobian ROS2 steps with ----------------------------------------------
def _car_with_a_burst_in_motion():
    """config/car.yaml plus an open leak, after 0.2 s of a 20 mm roll-and-pitch motion; one
    levelling valve vents into a reservoir (not a boundary), and the main reservoir is 10 %
    short of air: the supply feeds it (a boundary's temperature moves the flows)."""
    import yaml
    from pneumatic_suspension.configuration import build_circuit
    from pneumatic_suspension.configuration import find_config_file
    from pneumatic_suspension.realtime.model import RealTimeModel
    raw = yaml.safe_load(find_config_file('car.yaml').read_text())
    raw['circuit']['connectors']['burst'] = {'kind': 'leak', 'from': 'bellow_1L',
                                             'to': 'atmosphere', 'diameter_m': 0.01,
                                             'open_time_s': 0.0}
    raw['circuit']['connectors']['levelling_2L']['vent'] = 'reservoir_1R'
    raw['circuit']['chambers']['main_reservoir']['initial_pressure_Pa'] = 0.9 * 801325.0
    circuit = build_circuit(raw['circuit']).circuit
    signals = [Sine(0.02 * g, 2.0, phase_rad=p) for g, p in zip((1, .5, -.5, .8), (0, .3, 1, 2))]

    def motion(t):
        return [s(t)[0] for s in signals], [s(t)[1] for s in signals]
    driver = RealTimeModel(circuit, 1e-3)
    for k in range(201):
        driver.lockstep(k * 1e-3, *motion(k * 1e-3))
    return circuit, driver


def _jacobian_by_differences(model, t, x, inputs):
    """Central differences of the whole right-hand side: second order, one column at a time."""
    jacobian = np.empty((len(x), len(x)))
    for j in range(len(x)):
        delta = 1e-6 * max(abs(x[j]), 1e-6)
        up, down = x.copy(), x.copy()
        up[j] += delta
        down[j] -= delta
        jacobian[:, j] = (model.rhs(t, up, inputs) - model.rhs(t, down, inputs)) / (2 * delta)
    return jacobian


def test_circuit_jacobian_by_blocks_is_the_jacobian_of_the_rhs():
    from pneumatic_suspension.physics.assembly.circuit import circuit_jacobian
    circuit, driver = _car_with_a_burst_in_motion()
    x, inputs = driver.stepper.x, driver.inputs
    expected = _jacobian_by_differences(circuit, driver.t, x, inputs)
    # A boundary's columns are left out (they change nothing): see jacobian_sparsity.
    expected[:, ~circuit.jacobian_sparsity.any(axis=0)] = 0.0
    blocks = np.empty_like(expected)
    circuit_jacobian(driver.t, x, inputs, circuit.parameters, np.arange(len(x)), blocks)
    row_scale = np.abs(expected).max(axis=1, keepdims=True) + 1e-300
    # Every connector's partials exact, the chambers' own forward differences.
    assert np.max(np.abs(blocks - expected) / row_scale) < 3e-7
    assert np.count_nonzero(blocks) > 60                            # not trivially zero
    # Nothing outside the declared sparsity.
    assert not np.any(blocks[~circuit.jacobian_sparsity])


@pytest.mark.parametrize('name', ['incompressible_algebraic', 'incompressible_differential',
                                  'fanno_algebraic', 'fanno_differential'])
@pytest.mark.parametrize('pressure_step_Pa', [0.5, 3e3, -5e4])
def test_each_pipe_s_exact_partials_make_the_jacobian_of_the_rhs(name, pressure_step_Pa):
    """Table 1 with each of the paper's pipes, the bellow above or below the tank (the
    laminar, turbulent and choked branches), a flow on the way: the circuit's Jacobian
    against central differences of its right-hand side."""
    from pneumatic_suspension.configuration import load_model
    from pneumatic_suspension.physics.assembly.circuit import circuit_jacobian
    model = load_model(model=name)
    x = np.array(model.initial_state((0.0, 0.0)))
    x[0] *= 1.0 + pressure_step_Pa / 4e5                # the bellow's pressure moved
    x[3] += 7.0                                         # the tank warmer
    if len(x) == 5:
        x[4] = 2e-3                                     # the pipe's flow
    inputs = np.array([0.004, 0.05])
    expected = _jacobian_by_differences(model, 0.0, x, inputs)
    exact = np.empty_like(expected)
    circuit_jacobian(0.0, x, inputs, model.parameters, np.arange(len(x)), exact)
    row_scale = np.abs(expected).max(axis=1, keepdims=True) + 1e-300
    assert np.max(np.abs(exact - expected) / row_scale) < 1e-5


def test_coloured_differences_give_the_dense_jacobian_steps_bit_for_bit():
    from pneumatic_suspension.physics.numerics.steppers import column_colours
    circuit, driver = _car_with_a_burst_in_motion()
    assert column_colours(circuit.jacobian_sparsity).max() + 1 < len(circuit.state_names) / 1.5
    inputs = driver.inputs
    runs = {}
    for jacobian in ('dense', 'sparse', 'model'):
        stepper = FixedStepStepper(circuit, driver.stepper.x, t0=driver.t, jacobian=jacobian)
        for _ in range(50):
            stepper.advance(1e-3, inputs, inputs)
        runs[jacobian] = stepper.x
    assert np.array_equal(runs['sparse'], runs['dense'])
    # The model's: every partial exact, where the differences' J is off by ~1e-7 of its
    # entries (forward differences of 1e-7 of a state): after 50 steps of the burst the same
    # states to 2e-8 (the method's own error is ~1e-3, README), not to round-off.
    assert runs['model'] == pytest.approx(runs['dense'], rel=1e-7)


@pytest.mark.parametrize('field, index, value, problem', [
    ('q_bc', 0, float('nan'), 'a flow is not finite'),
    ('forces', 3, float('inf'), 'a force is not finite'),
    ('pressures', 3, -1.0, "bellow_1L's pressure -1.0, expected > 0"),
    ('masses', 0, -0.5, None),            # the supply's net mass given: a boundary's, any sign
])
def test_a_circuit_s_outputs_are_checked_compiled_and_said_in_words(field, index, value,
                                                                     problem):
    from pneumatic_suspension.configuration import build_circuit
    from pneumatic_suspension.configuration import find_config_file, read_config
    circuit = build_circuit(read_config(find_config_file('car.yaml'))['circuit']).circuit
    rest = np.zeros(circuit.input_size)
    arrays = circuit.state_arrays(0.0, circuit.initial_state(rest), rest)
    assert circuit.arrays_problem(arrays) is None
    getattr(arrays, field)[index] = value
    assert circuit.arrays_problem(arrays) == problem
