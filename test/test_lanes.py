"""Table 1's airspring in vector lanes (physics/lanes.py): the scalar kernels' and steps'
numbers, many instances at once."""
import numpy as np
import pytest

from pneumatic_suspension.circuit_config import load_circuit
from pneumatic_suspension.config import find_config_file, load_model
from pneumatic_suspension.physics import lanes
from pneumatic_suspension.physics.batch import BatchStepper, _stacked
from pneumatic_suspension.physics.steppers import FixedStepStepper

LANES = 24


def _airsprings(count=LANES):
    """Table 1 airsprings of other pipes (short to long: laminar to choked) and tanks."""
    return [load_model(model='fanno_differential',
                       overrides={'pipe.length_m': 0.3 + 3.0 * k / count,
                                  'tank.volume_m3': 0.01 + 0.002 * k}) for k in range(count)]


def _states_and_inputs(models, rng):
    """States about rest: the bellow from a third below the tank's pressure to a third
    above it (flows either way, laminar near equality, choked far from it), flows of
    either sign, crushings and their rates either way."""
    x = np.array([m.initial_state((0.0, 0.0)) for m in models]).T.copy()
    x[0] *= np.linspace(0.67, 1.33, len(models))
    x[0, :3] = x[2, :3] * (x[0, :3] / x[2, :3]).mean() * (1.0 + np.array([0.0, 1e-7, -1e-7]))
    x[1] *= 1.0 + 0.03 * rng.standard_normal(len(models))
    x[4] = 0.05 * rng.standard_normal(len(models))
    inputs = np.array([0.02 * rng.standard_normal(len(models)),
                       0.2 * rng.standard_normal(len(models))])
    return x, inputs


def test_only_table_1_s_airspring_takes_the_lanes():
    assert lanes.fits_lanes(load_model(model='fanno_differential'))
    for other in (load_model(model='fanno_algebraic'),
                  load_model(model='incompressible_differential'),
                  load_model(model='equivalent_mechanical'),
                  load_circuit(find_config_file('car.yaml')).circuit):
        assert not lanes.fits_lanes(other)
    assert BatchStepper(_airsprings(3)).lanes
    assert not BatchStepper([load_model(model='fanno_algebraic')] * 2).lanes


def test_the_lanes_right_hand_side_and_jacobian_are_the_scalar_kernels():
    models = _airsprings()
    values, knots, coefficients = lanes.lane_parameters(_stacked(models))
    work, out = np.empty((lanes.WORK_ROWS, LANES)), np.empty((5, LANES))
    jacobian = np.empty((5, 5, LANES))
    rng = np.random.default_rng(11)
    for _ in range(4):
        x, inputs = _states_and_inputs(models, rng)
        lanes.rhs_lanes(x, inputs, values, knots, coefficients, work,
                        np.zeros(LANES, dtype=np.int64), out)
        lanes._jacobian(x, values, work, jacobian)      # at the right-hand side's pressures
        for lane, model in enumerate(models):
            rate, partials = np.empty(5), np.empty((5, 5))
            model.kernel_into(0.0, x[:, lane].copy(), inputs[:, lane].copy(), model.parameters,
                              np.empty(model.scratch_size), rate)
            floats, integers = model.jacobian_work(5)
            model.jacobian_into(0.0, x[:, lane].copy(), inputs[:, lane].copy(),
                                model.parameters, np.arange(5), partials, np.empty(floats),
                                np.empty(integers, dtype=np.int64))
            np.testing.assert_allclose(out[:, lane], rate, rtol=1e-14, atol=0.0)
            np.testing.assert_allclose(jacobian[:, :, lane], partials, rtol=1e-13,
                                       atol=1e-13 * np.abs(partials).max())


def test_a_lane_step_is_the_single_stepper_s_step():
    """Every lane whose step the single stepper takes without substeps: its numbers (the
    others are flagged, for the scalar step to take over)."""
    models = _airsprings()
    values, knots, coefficients = lanes.lane_parameters(_stacked(models))
    work = np.empty((lanes.WORK_ROWS, LANES))
    exchanges, out = np.empty((5, LANES), dtype=np.int64), np.empty((5, LANES))
    good = np.empty(LANES, dtype=np.bool_)
    x, inputs = _states_and_inputs(models, np.random.default_rng(12))
    inputs_next = inputs + np.array([[2e-4], [0.01]])
    lanes.step_lanes(0.0, x, inputs, inputs_next, 1e-3, values, knots, coefficients, work,
                     exchanges, np.zeros(LANES, dtype=np.int64), out, good)
    compared = 0
    for lane, model in enumerate(models):
        single = FixedStepStepper(model, x[:, lane].copy())
        expected = single.advance(1e-3, inputs[:, lane].copy(), inputs_next[:, lane].copy())
        if single.substepped:
            assert not good[lane]
            continue
        assert good[lane]
        np.testing.assert_allclose(out[:, lane], expected, rtol=1e-12, atol=0.0)
        compared += 1
    assert compared >= LANES - 4
    assert np.any(exchanges != np.arange(5)[:, None])   # W's rows exchanged in some lane


def test_a_batch_in_lanes_is_its_instances_stepped_one_at_a_time():
    """A run of 70 instances (a block and a padded one) from states off rest, two of them
    with the tank at 20 times its pressure and the bellow at a twentieth of its air (their
    first step of 5 ms empties the bellow unless substepped): each instance's states, step
    by step, the single stepper's, the two retried as it retries them."""
    models = _airsprings(70)
    x, _ = _states_and_inputs(models, np.random.default_rng(13))
    x[2, [5, 40]] *= 20.0
    x[0, [5, 40]] *= 0.05
    batch = BatchStepper(models, states=x.T)
    assert batch.lanes
    rng = np.random.default_rng(14)
    motion = np.cumsum(rng.normal(0.0, 2e-4, (31, 70, 2)), axis=0)
    motion[..., 1] = np.gradient(motion[..., 0], 5e-3, axis=0)
    history = batch.run(5e-3, motion)
    substepped = []
    for i, model in enumerate(models):
        single = FixedStepStepper(model, x[:, i].copy())
        expected = [single.advance(5e-3, motion[k, i], motion[k + 1, i]).copy()
                    for k in range(30)]
        np.testing.assert_allclose(history[:, i], expected, rtol=1e-12, atol=0.0)
        if single.substepped:
            substepped.append(i)
    assert substepped == [5, 40] and batch.substepped == 2
