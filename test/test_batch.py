"""Batch stepping: many instances of one topology in one compiled call, equal to one at a time."""
import math

import numpy as np
import pytest

from pneumatic_suspension.configuration import find_config_file, load_circuit, load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics._jit import kernel
from pneumatic_suspension.physics.numerics.batch import BatchStepper
from pneumatic_suspension.physics.model import Model
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper, StepError


def _inputs(signals, t):
    return np.array([signal(t) for signal in signals])


def test_a_batch_equals_its_instances_stepped_one_at_a_time():
    """Six Table 1 airsprings, other pipes and tanks, other amplitudes and frequencies."""
    values = [(0.5, 0.027), (1.0, 0.027), (2.0, 0.027), (1.0, 0.01), (1.0, 0.05), (3.0, 0.04)]
    models = [load_model(model='fanno_differential',
                         overrides={'pipe.length_m': L, 'tank.volume_m3': V}) for L, V in values]
    signals = [Sine(0.005 * (k + 1), 1.0 + 3.0 * k) for k in range(len(models))]
    batch, in_lanes = BatchStepper(models, lanes=False), BatchStepper(models)
    # The single stepper's steps bit for bit, with its default Jacobian, the circuit's own;
    # in lanes, to the single stepper's difference for f_t (test_lanes.py).
    assert batch.jacobian == 'model' and not batch.lanes and in_lanes.lanes
    singles = [FixedStepStepper(m, m.initial_state((0.0, 0.0))) for m in models]
    for k in range(300):
        now, later = _inputs(signals, k * 1e-3), _inputs(signals, (k + 1) * 1e-3)
        batch.advance(1e-3, now, later)
        in_lanes.advance(1e-3, now, later)
        for i, single in enumerate(singles):
            single.advance(1e-3, now[i], later[i])
    expected = np.array([single.x for single in singles])
    np.testing.assert_array_equal(batch.states, expected)
    # Each state to ~1e-8 of its largest value (the flow crosses zero: no relative test).
    largest = np.abs(expected).max(axis=0)
    assert np.all(np.abs(in_lanes.states - expected) <= 1e-7 * largest)
    # Different instances, different answers: the batch did not step one six times.
    assert len({round(float(x[0]), 9) for x in batch.states}) == len(models)
    assert batch.t == pytest.approx(0.3) and batch.steps == 300 and batch.substepped == 0


def _stepped_beside_their_single_steppers(models, inputs, steps):
    """A batch of ``models`` and each one's single stepper, from the rest state of the held
    ``inputs`` (instances x inputs), both ``steps`` steps of 1 ms: the batch."""
    batch = BatchStepper(models)
    singles = [FixedStepStepper(m, m.initial_state(inputs[i]), jacobian=batch.jacobian)
               for i, m in enumerate(models)]
    batch.states = np.array([s.x for s in singles])
    for _ in range(steps):
        batch.advance(1e-3, inputs, inputs)
        for i, single in enumerate(singles):
            single.advance(1e-3, inputs[i], inputs[i])
    np.testing.assert_array_equal(batch.states, np.array([s.x for s in singles]))
    return batch


def test_a_batch_of_cars_with_other_valves():
    path = find_config_file('car.yaml')
    cars = [load_circuit(path).circuit for _ in range(3)]
    import yaml
    from pneumatic_suspension.configuration import build_circuit
    raw = yaml.safe_load(path.read_text())
    raw['circuit']['connectors']['levelling_1L']['dead_band_m'] = 0.001
    cars[2] = build_circuit(raw['circuit']).circuit
    inputs = np.tile([0.004, 0.0] * 4, (3, 1))           # 4 mm low: only car 2 relevels
    batch = _stepped_beside_their_single_steppers(cars, inputs, 200)
    opening = cars[0].state_names.index('levelling_1L_opening')
    assert batch.states[0, opening] == 0.0 < batch.states[2, opening]


def test_a_batch_of_trains_keeps_their_jacobian_by_blocks(two_car_train):
    """Two cars joined by the main pipe (a weak coupling, W by blocks): the single stepper's
    steps, W's blocks factorised apart."""
    trains = [two_car_train(d) for d in (0.02, 0.03)]
    batch = _stepped_beside_their_single_steppers(trains, np.tile([0.004, 0.0] * 8, (2, 1)), 50)
    assert batch.jacobian == 'model' and len(trains[0].jacobian_blocks) > 0


def _table_1_batch_with_a_step_to_retry():
    """Three Table 1 airsprings; the second's tank at 20 times its pressure, its bellow at a
    twentieth of its air: its first step of 5 ms empties the bellow unless substepped."""
    batch = BatchStepper([load_model(model='fanno_differential',
                                     overrides={'pipe.length_m': L}) for L in (0.5, 1.0, 2.0)])
    batch.states[1, 2] *= 20.0
    batch.states[1, 0] *= 0.05
    return batch


def test_a_run_makes_the_steps_of_advance_in_one_call_retries_included():
    signals = [Sine(0.01, f) for f in (1.0, 4.0, 9.0)]
    table = np.array([_inputs(signals, k * 5e-3) for k in range(41)])
    stepped, run = _table_1_batch_with_a_step_to_retry(), _table_1_batch_with_a_step_to_retry()
    expected = np.array([stepped.advance(5e-3, table[k], table[k + 1]).copy()
                         for k in range(40)])
    history = run.run(5e-3, table)
    assert run.lanes and stepped.lanes               # both in vector lanes
    assert stepped.substepped == 1                   # the case is the one it says
    # The others bit for bit; the one retried goes on as its single stepper in run, back
    # to the lanes in advance: the two agree to the single stepper's f_t difference.
    np.testing.assert_array_equal(history[:, [0, 2]], expected[:, [0, 2]])
    np.testing.assert_array_equal(history[0, 1], expected[0, 1])
    largest = np.abs(expected[:, 1]).max(axis=0)
    assert np.all(np.abs(history[:, 1] - expected[:, 1]) <= 1e-7 * largest)
    assert (run.t, run.steps, run.substepped) == (stepped.t, stepped.steps, 1)
    np.testing.assert_array_equal(run.states, history[-1])


@kernel
def _relaxation_with_a_glitch_rhs(t, x, inputs, parameters):
    """``y' = -rate (y - 1)``, but not a number for ``start <= t < start + width`` [s]."""
    rate, start, width = parameters[0][0], parameters[0][1], parameters[0][2]
    derivative = np.empty(1)
    derivative[0] = math.nan if start <= t < start + width else -rate * (x[0] - 1.0)
    return derivative


class _RelaxationWithAGlitch(Model):
    """A model of its own kernel only (no ``kernel_into``), whose right-hand side fails in a
    window of time: a window that only a whole step's derivative in time (at ``t + 1e-7
    h``) falls into is a step that substeps take; a longer one, a step nothing takes."""

    name = 'relaxation_with_a_glitch'
    state_names = ('y',)
    kernel = staticmethod(_relaxation_with_a_glitch_rhs)
    input_size = 2

    def __init__(self, start_s=-1.0, width_s=0.0):
        self.parameters = (np.array([50.0, start_s, width_s]),)

    def initial_state(self, inputs=(0.0, 0.0)):
        return [2.0]

    def outputs(self, t, x, inputs):
        return {'y': x[0]}


def _clock(dt, steps):
    """The batch's and the single stepper's clock: ``dt`` added ``steps`` times."""
    t = 0.0
    for _ in range(steps):
        t += dt
    return t


def test_a_run_hands_an_instance_to_its_single_stepper_at_the_step_it_failed():
    dt, failing = 1e-3, 7
    start = _clock(dt, failing) + 0.75e-7 * dt           # the whole step's f_t only
    models = [_RelaxationWithAGlitch(), _RelaxationWithAGlitch(start, 0.5e-7 * dt),
              _RelaxationWithAGlitch()]
    table = np.zeros((21, 3, 2))
    stepped, run = BatchStepper(models), BatchStepper(models)
    assert run.jacobian == 'sparse'                 # no Jacobian kernel: differences
    expected = [stepped.advance(dt, table[k], table[k + 1]).copy() for k in range(20)]
    history = run.run(dt, table)
    assert stepped.substepped == run.substepped == 1
    np.testing.assert_array_equal(history, np.array(expected))
    assert np.all(np.isfinite(history)) and run.t == stepped.t
    # The batch's steps are the single stepper's, the failing one retried as it is.
    single = FixedStepStepper(models[1], models[1].initial_state())
    for k in range(20):
        single.advance(dt, table[k, 1], table[k + 1, 1])
    np.testing.assert_array_equal(run.states[1], single.x)
    assert single.substepped == 1


@pytest.mark.parametrize('way', ['advance', 'run'])
def test_a_step_that_nothing_takes_leaves_the_batch_as_it_was(way):
    dt = 1e-3
    models = [_RelaxationWithAGlitch(), _RelaxationWithAGlitch(0.5e-7 * dt, dt)]
    batch = BatchStepper(models)
    before = (batch.states.copy(), batch.t, batch.steps, batch.substepped)
    with pytest.raises(StepError):
        if way == 'advance':
            batch.advance(dt, np.zeros((2, 2)), np.zeros((2, 2)))
        else:
            batch.run(dt, np.zeros((5, 2, 2)))
    np.testing.assert_array_equal(batch.states, before[0])
    assert (batch.t, batch.steps, batch.substepped) == before[1:]


def test_a_run_refuses_a_motion_of_the_wrong_shape():
    batch = BatchStepper([load_model(), load_model()])
    with pytest.raises(ValueError, match=r'\(\(steps \+ 1\) x 2 instances x 2 inputs\)'):
        batch.run(1e-3, np.zeros((5, 3, 2)))
    with pytest.raises(ValueError, match=r'at least 2 x 2 x 2'):
        batch.run(1e-3, np.zeros((1, 2, 2)))
    for bad in (math.nan, math.inf, -1e-3, 0.0):
        with pytest.raises(ValueError, match='must be > 0 and finite'):
            batch.run(bad, np.zeros((3, 2, 2)))
        with pytest.raises(ValueError, match='must be > 0 and finite'):
            batch.advance(bad, np.zeros((2, 2)))
    # 2.5e8 steps of 2 instances of 5 states: 20 GB of states, refused before any is kept
    # (the motion itself a broadcast view of one row).
    huge = np.broadcast_to(np.zeros((1, 2, 2)), (250_000_001, 2, 2))
    with pytest.raises(ValueError, match='GB of states, at most 2 GB: run it in parts'):
        batch.run(1e-3, huge)
    assert batch.steps == 0


@pytest.mark.parametrize('value, column, message', [
    (math.nan, 0, 'expected finite numbers'), (math.inf, 0, 'expected finite numbers'),
    (-1.0, 0, 'outside the range'), (1e300, 0, 'outside the range'),
    (math.nan, 1, 'expected finite numbers'), (-math.inf, 1, 'expected finite numbers')])
def test_a_batch_refuses_a_motion_its_models_do_not_take(value, column, message):
    """One sample of one instance, its crushing (column 0) or its rate (1), in a run and
    in a step: the model's own sentence (InputError), before anything is stepped."""
    from pneumatic_suspension.physics.model import InputError
    batch = BatchStepper([load_model(), load_model()])
    motion = np.zeros((4, 2, 2))
    motion[2, 1, column] = value
    with pytest.raises(InputError, match=message):
        batch.run(1e-3, motion)
    with pytest.raises(InputError, match=message):
        batch.advance(1e-3, motion[2], motion[3])
    assert batch.steps == 0 and np.all(np.isfinite(batch.states))


def test_a_batch_refuses_mixed_topologies_and_wrong_inputs():
    with pytest.raises(ValueError, match='topology'):
        BatchStepper([load_model(), load_circuit(find_config_file('car.yaml')).circuit])
    # Arrays of one shape, pipes of two kinds: the kernels written out for the first pipe's
    # kind would step the second as the first.
    with pytest.raises(ValueError, match='topology'):
        BatchStepper([load_model(model='fanno_algebraic'),
                      load_model(model='incompressible_algebraic')])
    batch = BatchStepper([load_model(), load_model()])
    with pytest.raises(ValueError, match='instances x inputs'):
        batch.advance(1e-3, np.zeros((3, 2)))
    with pytest.raises(ValueError, match='must be > 0'):
        batch.advance(0.0, np.zeros((2, 2)))


def test_a_store_past_the_caches_stores_the_value():
    """The history's stores (physics/_jit.py): non-temporal, the same values."""
    from numba import njit
    from pneumatic_suspension.physics._jit import store_streaming, streaming_fence

    @njit
    def copy_into(source, target):
        for i in range(source.shape[0]):
            for j in range(source.shape[1]):
                store_streaming(target, (i, j), source[i, j])
        streaming_fence()

    source, target = np.random.default_rng(3).normal(size=(7, 5)), np.zeros((7, 5))
    copy_into(source, target)
    np.testing.assert_array_equal(target, source)
    assert 'movnti' in next(iter(copy_into.inspect_asm().values())) or not _x86()


def _x86():
    import platform
    return platform.machine() in ('x86_64', 'AMD64')
