"""The circuit kernels written out for a topology (physics/assembly/unrolled.py) are the
generic ones."""
import numpy as np
import pytest

from pneumatic_suspension.configuration import (build_circuit, find_config_file, load_model,
                                                read_config)
from pneumatic_suspension.physics.assembly.circuit import circuit_jacobian_into, circuit_rhs_into
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS
from pneumatic_suspension.physics.assembly.unrolled import (MAX_UNROLLED_CONNECTORS,
                                                            unrolled_kernels)


def _a_valve_circuit():
    """Four connectors of the kinds the paper's airspring has not, around two bellows: a
    check valve from a supply, a levelling valve venting into the atmosphere (three ports,
    two boundaries), a differential valve and a weak coupling (car.yaml's, cut down)."""
    car = read_config(find_config_file('car.yaml'))['circuit']
    keep = ('supply', 'atmosphere', 'main_reservoir', 'bellow_1L', 'bellow_1R',
            'reservoir_1L')
    circuit = {**car, 'chambers': {k: car['chambers'][k] for k in keep},
               'airsprings': {'1L': 'bellow_1L', '1R': 'bellow_1R'}}
    circuit['connectors'] = {k: car['connectors'][k] for k in ('feed', 'levelling_1L', 'dpv_1')}
    circuit['connectors']['main_pipe'] = {'kind': 'fanno_differential', 'from': 'main_reservoir',
                                          'to': 'reservoir_1L', 'length_m': 5.0,
                                          'diameter_m': 0.02, 'weak_coupling': True}
    return build_circuit(circuit).circuit


def _states_and_inputs(model, rng, count=12):
    """States about the rest state (masses and temperatures 10 % off, flows either way) and
    crushings either way: every branch of the flows (direction, laminar or not, a valve
    open, closed or venting)."""
    n = len(model.state_names)
    rest = np.array(model.initial_state(np.zeros(model.input_size)))
    for _ in range(count):
        x = rest * (1.0 + 0.1 * rng.standard_normal(n)) + 1e-3 * rng.standard_normal(n)
        inputs = np.tile([0.0, 0.0], model.input_size // 2)
        inputs[0::2] = 0.02 * rng.standard_normal(model.input_size // 2)
        inputs[1::2] = 0.2 * rng.standard_normal(model.input_size // 2)
        yield x, inputs


def _assert_the_generic_kernels(model, kernels, rng):
    n = len(model.state_names)
    floats, integers = model.jacobian_work(n)
    columns = np.arange(n)
    for x, inputs in _states_and_inputs(model, rng):
        generic, written_out = np.empty(n), np.empty(n)
        circuit_rhs_into(0.4, x, inputs, model.parameters, np.empty(model.scratch_size), generic)
        kernels.rhs_into(0.4, x, inputs, model.parameters, np.empty(model.scratch_size),
                         written_out)
        np.testing.assert_allclose(written_out, generic, rtol=1e-14, atol=0.0)
        generic_j, written_out_j = np.empty((n, n)), np.empty((n, n))
        for function, out in ((circuit_jacobian_into, generic_j),
                              (kernels.jacobian_into, written_out_j)):
            function(0.4, x, inputs, model.parameters, columns, out, np.empty(floats),
                     np.empty(integers, dtype=np.int64))
        np.testing.assert_allclose(written_out_j, generic_j, rtol=1e-13,
                                   atol=1e-13 * np.abs(generic_j).max())


@pytest.mark.parametrize('name', sorted(PIPE_MODELS))
def test_the_paper_s_airspring_takes_its_kernels_written_out_and_they_are_the_generic_ones(
        name):
    model = load_model(model=name)
    assert len(model.connectors) <= MAX_UNROLLED_CONNECTORS
    assert model.kernel_into is not circuit_rhs_into
    assert model.jacobian_into is not circuit_jacobian_into
    _assert_the_generic_kernels(model, unrolled_kernels(model.topology),
                                np.random.default_rng(7))


def test_valves_boundaries_and_a_weak_coupling_written_out_are_the_generic_kernels():
    model = _a_valve_circuit()
    assert model.kernel_into is circuit_rhs_into            # more connectors: the generic ones
    _assert_the_generic_kernels(model, unrolled_kernels(model.topology),
                                np.random.default_rng(8))


def test_one_topology_shares_its_kernels_and_values_stay_parameters():
    short, long = (load_model(model='fanno_differential', overrides={'pipe.length_m': L})
                   for L in (0.5, 3.0))
    assert short.kernel_into is long.kernel_into             # one compiled kernel for both
    x = np.array(short.initial_state((0.0, 0.0)))
    x[0] *= 1.2                                              # the bellow above the tank
    rates = []
    for model in (short, long):
        out = np.empty(len(x))
        model.kernel_into(0.0, x, np.zeros(2), model.parameters, np.empty(model.scratch_size),
                          out)
        rates.append(out[4])
    # The flow out of the bellow grows, in the short pipe faster (Eq. 17's alpha ~ 1 / L).
    assert np.sign(rates[0]) == np.sign(rates[1]) != 0.0
    assert abs(rates[0]) > 1.5 * abs(rates[1])
