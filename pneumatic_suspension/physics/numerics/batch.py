"""Many instances of one model stepped together: one compiled call, every core.

A parameter study, a Monte Carlo over tolerances, a sweep of excitation
frequencies: many airsprings (or circuits) of one topology, each with its own
parameters and its own inputs, none coupled to another. :class:`BatchStepper`
stacks their parameter arrays and states and advances them all by one step
in one call into machine code, the instances spread over the cores (numba's
``prange``); each instance's step is the very step of
:class:`~.steppers.FixedStepStepper`, so the results are the single
stepper's bit for bit (``test/test_batch.py``). A step that leaves the
physical domain is retried for that instance alone, in substeps, exactly as
the single stepper does. Table 1's airspring (the paper's Fanno differential
model, other values) is stepped by :meth:`BatchStepper.run` and
:meth:`BatchStepper.advance` in vector lanes instead, blocks of up to
:data:`LANE_BLOCK` instances at once (module :mod:`.lanes`), five times as fast:
ROS2 to round-off with its ``f_t`` exact, where the single stepper takes it by a
finite difference (the two agree to ~1e-8 of each state's largest value, the
method's own error ~1e-4 to 1e-2 of it: ``test/test_lanes.py``).
"""
from functools import lru_cache
import math
from typing import Optional, Sequence

import numba
import numpy as np

from .._jit import cached_module, kernel, kernel_identity, kernel_name
from ..model import Model
from .lanes import fits_lanes, lane_parameters
from .steppers import (FixedStepStepper, compiled_methods, compiled_w_size,
                       default_jacobian, jacobian_pattern, ros2_work_sizes, step_layout)


@lru_cache(maxsize=None)
def compiled_batch(kernels: tuple, arity: int, w_size: int):
    """ROS2 over a batch (:func:`~.steppers.compiled_methods`' step of these ``kernels``):
    a module of three compiled functions,

    * ``batch(t, states, inputs, inputs_next, h, stacked, positive, colours, pattern,
      order, starts, columns, float_size, integer_size, threads) -> (states,
      physical)``: one step of every instance;
    * ``run(times, states, inputs, h, ..., threads, history) -> (history, reached)``:
      every instance through every step of ``inputs`` (steps + 1 x instances x inputs),
      starting at ``times``, each until its first step that is not physical
      (``reached``: the steps it made), into the caller's ``history`` (steps x instances
      x states);
    * ``run_lanes(times, states, inputs, h, ..., values, knots, coefficients, intervals,
      history)``: the same in vector lanes (:mod:`.lanes`, :func:`lane_blocks`' blocks),
      a lane the scalar step cannot take stopped as in ``run``.

    ``w_size``: W's size if the step is compiled for it (:func:`~.steppers.compiled_w_size`),
    else 0. Each of ``threads`` threads steps its share of the instances on work arrays
    of its own, with no synchronisation between them (they are independent). ``stacked``
    holds the instances' parameter arrays (``arity`` of them), each with the instance
    as its first axis: the loop is written out for this arity (numba cannot build a
    tuple of another length in a loop), as source that numba caches on disk
    (:func:`~._jit.cached_module`: 9 s of compilation per process otherwise, measured).
    """
    step = compiled_methods(*kernels, w_size=w_size)['ros2']
    parameters = '(' + ''.join(f'stacked[{k}][i], ' for k in range(arity)) + ')'
    layout = 'positive, colours, pattern, order, starts, columns'
    source = f'''# The batch of {', '.join(map(str, map(kernel_name, kernels)))}: written by batch.compiled_batch
from numba import njit, prange
import numpy as np

from {getattr(step, 'py_func', step).__module__} import step_ros2 as step
from pneumatic_suspension.physics._jit import store_streaming, streaming_fence
from pneumatic_suspension.physics.numerics.lanes import STATES, WORK_ROWS, step_lanes


@njit(cache=True)
def work_arrays(threads, float_size, integer_size):
    # A row per thread, rows 256 bytes apart at least: two threads writing one cache line
    # (their small arrays side by side on the heap) each wait for the other's writes
    # (measured: two threads stepped the batch hardly faster than one).
    pad = 32
    return (np.empty((threads, float_size + pad)),
            np.empty((threads, integer_size + pad), dtype=np.int64))


@njit(cache=True, _nrt=False)
def share(first, last, t, states, inputs, inputs_next, h, stacked, {layout}, floats, integers,
          out, physical):
    for i in range(first, last):
        physical[i] = step(t, states[i], inputs[i], inputs_next[i], h, {parameters}, {layout},
                           floats, integers, out[i])


@njit(parallel=True, cache=True)
def batch(t, states, inputs, inputs_next, h, stacked, {layout}, float_size, integer_size,
          threads):
    count = states.shape[0]
    out = np.empty_like(states)
    physical = np.empty(count, dtype=np.bool_)
    size = (count + threads - 1) // threads
    floats, integers = work_arrays(threads, float_size, integer_size)
    for thread in prange(threads):
        share(thread * size, min(count, (thread + 1) * size), t, states, inputs, inputs_next, h,
              stacked, {layout}, floats[thread, :float_size], integers[thread, :integer_size],
              out, physical)
    return out, physical


@njit(cache=True, _nrt=False)
def share_run(first, last, times, states, inputs, h, stacked, {layout}, floats, integers,
              history, reached):
    steps = inputs.shape[0] - 1
    for i in range(first, last):
        reached[i] = steps
    # Step by step over the share (not instance by instance): each step's rows are
    # contiguous, where an instance's steps are a stride apart (measured: 1400
    # airspring-s/s that way, 256 instances, 1000 steps).
    for k in range(steps):
        for i in range(first, last):
            if reached[i] < steps:                # stopped: the caller takes over
                continue
            x = states[i] if k == 0 else history[k - 1, i]
            if not step(times[k], x, inputs[k, i], inputs[k + 1, i], h, {parameters}, {layout},
                        floats, integers, history[k, i]):
                reached[i] = k


@njit(parallel=True, cache=True)
def run(times, states, inputs, h, stacked, {layout}, float_size, integer_size, threads,
        history):
    count, steps = states.shape[0], inputs.shape[0] - 1
    reached = np.empty(count, dtype=np.int64)
    size = (count + threads - 1) // threads
    floats, integers = work_arrays(threads, float_size, integer_size)
    for thread in prange(threads):
        share_run(thread * size, min(count, (thread + 1) * size), times, states, inputs, h,
                  stacked, {layout}, floats[thread, :float_size],
                  integers[thread, :integer_size], history, reached)
    return history, reached


@njit(cache=True, _nrt=False)
def share_lanes(block, times, states, inputs, h, stacked, {layout}, floats, integers, values,
                knots, coefficients, x, u0, u1, out, work, intervals, good, single,
                single_out, history, reached):
    # One block of instances in the lanes (module lanes), each step at once; a lane whose
    # step is not physical is stepped again by the scalar step, and if that is not
    # physical either, it stops (reached) and the caller takes over, as in share_run. The
    # buffers of a step's start and end (x and out, u0 and u1) trade places after it.
    lanes, count, steps, n = x.shape[1], states.shape[0], inputs.shape[0] - 1, x.shape[0]
    first = block * lanes
    used = min(lanes, count - first)          # the last block padded with the last one
    for lane in range(lanes):
        i = min(first + lane, count - 1)
        for j in range(n):
            x[j, lane] = states[i, j]
        u1[0, lane], u1[1, lane] = inputs[0, i, 0], inputs[0, i, 1]
    for k in range(steps):
        u0, u1 = u1, u0                          # the last step's end is this one's start
        for lane in range(lanes):                # the bellow's (z, z_dot): the lanes' inputs
            i = min(first + lane, count - 1)
            u1[0, lane], u1[1, lane] = inputs[k + 1, i, 0], inputs[k + 1, i, 1]
        step_lanes(times[k], x, u0, u1, h, values, knots, coefficients, work, intervals, out,
                   good)
        for lane in range(used):
            i = first + lane
            if not good[lane] and reached[i] == steps:
                for j in range(n):
                    single[j] = x[j, lane]
                if step(times[k], single, inputs[k, i], inputs[k + 1, i], h, {parameters},
                        {layout}, floats, integers, single_out):
                    for j in range(n):
                        out[j, lane] = single_out[j]
                else:
                    reached[i] = k
        # Every lane's states, a stopped one's too (the caller writes its own over them),
        # past the caches (module _jit).
        for lane in range(used):
            for j in range(STATES):
                store_streaming(history, (k, first + lane, j), out[j, lane])
        x, out = out, x
    streaming_fence()


@njit(parallel=True, cache=True)
def run_lanes(times, states, inputs, h, stacked, {layout}, float_size, integer_size, values,
              knots, coefficients, intervals, history):
    # run's steps in the lanes, blocks of them spread over the threads; ``intervals``: each
    # lane's last interval of its flow table, kept by the caller from call to call. The
    # history (steps x instances x states) is the caller's too (numpy's, see run).
    count, n, steps = states.shape[0], states.shape[1], inputs.shape[0] - 1
    blocks, lanes = values.shape[0], values.shape[2]
    reached = np.empty(count, dtype=np.int64)
    for i in range(count):
        reached[i] = steps
    for block in prange(blocks):
        # Each block's buffers its own allocation, apart from the others' (written every
        # step: blocks of one array on two threads would share cache lines at their edges).
        floats, integers = np.empty(float_size), np.empty(integer_size, dtype=np.int64)
        x, u0, u1, out = (np.empty((n, lanes)), np.empty((2, lanes)), np.empty((2, lanes)),
                          np.empty((n, lanes)))
        work, good = np.empty((WORK_ROWS, lanes)), np.empty(lanes, dtype=np.bool_)
        single, single_out = np.empty(n), np.empty(n)
        own_intervals = intervals[block].copy()
        share_lanes(block, times, states, inputs, h, stacked, {layout}, floats, integers,
                    values[block], knots[block], coefficients[block], x, u0, u1, out, work,
                    own_intervals, good, single, single_out, history, reached)
        intervals[block] = own_intervals
    return history, reached
'''
    return cached_module(source, kernel_identity(*kernels))


#: The most instances a block of lanes holds (:func:`lane_blocks`), a thread's share at a
#: time (measured, 256 instances on one core: blocks of 32 lanes 119 ns a step, 64 104,
#: 128 99, 256 95; a block of 128 is some 85 kB of work, past L1, but each loop's
#: overhead is shared by more lanes).
LANE_BLOCK = 128


def lane_block_width(count: int, threads: int) -> int:
    """The lanes of a block for ``count`` instances on ``threads`` threads: a block a
    thread at least, at most :data:`LANE_BLOCK` lanes, a multiple of 8 (the padding of
    the last block stepped for nothing: 20 instances in one block of 64 made a sweep's
    groups 40 % slower)."""
    blocks = max(threads, -(-count // LANE_BLOCK))
    return min(LANE_BLOCK, 8 * -(-count // (8 * blocks)))


def lane_blocks(stacked: tuple, width: int) -> tuple:
    """:func:`~.lanes.lane_parameters` of the instances in blocks of ``width`` lanes:
    ``(values, knots, coefficients)``, each with the block as its first axis, the last
    block padded with copies of the last instance (stepped, never read)."""
    values, knots, coefficients = lane_parameters(stacked)
    count = values.shape[1]
    blocks = -(-count // width)
    padded = np.concatenate([np.arange(count), np.full(blocks * width - count, count - 1)])
    return (np.ascontiguousarray(values[:, padded].reshape(values.shape[0], blocks, width)
                                 .transpose(1, 0, 2)),
            np.ascontiguousarray(knots[padded].reshape(blocks, width, knots.shape[1])),
            np.ascontiguousarray(coefficients[padded].reshape(blocks, width,
                                                              *coefficients.shape[1:])))


#: The most memory [bytes] a :meth:`BatchStepper.run` keeps for its states.
MAX_HISTORY_BYTES = 2e9


def _stacked(models: Sequence[Model]) -> tuple:
    """The models' parameter arrays stacked along a new first axis; ValueError if they differ
    in layout (another topology)."""
    first = models[0]
    for model in models[1:]:
        # One set of kernels: a circuit's written out for its topology (module .unrolled)
        # holds its connectors' kinds and ports, which another's arrays cannot change.
        if (any(getattr(model, k) is not getattr(first, k)
                for k in ('kernel', 'kernel_into', 'jacobian_into'))
                or len(model.parameters) != len(first.parameters)
                or len(model.state_names) != len(first.state_names) or any(
                    np.shape(a) != np.shape(b)
                    for a, b in zip(model.parameters, first.parameters))):
            raise ValueError(f'{model.name}: not of the first model\'s topology ({first.name}); '
                             'a batch steps instances of one circuit with other values')
    return tuple(np.ascontiguousarray(np.stack([m.parameters[k] for m in models]))
                 for k in range(len(first.parameters)))


class BatchStepper:
    """Instances of one topology, each its own parameters, inputs and state, stepped together.

    Parameters
    ----------
    models : sequence of Model
        One per instance: the same kernels and array shapes (a circuit built
        from one configuration with other values), stiff (ROS2).
    states : array (instances x states), optional
        Initial states; each model's rest state at zero inputs by default.
    t0 : float
        Initial time, [s].
    lanes : bool
        Whether to step Table 1's airsprings in vector lanes where they fit
        (:mod:`.lanes`: five times as fast, equal to the single stepper to its
        finite difference of ``f_t``, ~1e-8 of each state's largest value); False:
        one at a time, the single stepper's steps bit for bit.

    Attributes
    ----------
    jacobian : str
        The Jacobian of the single stepper whose steps the batch's are, bit for
        bit (``FixedStepStepper(model, jacobian=...)``), its default: the model's
        own if it has one (``'model'``, W by its blocks), else coloured
        differences (``'sparse'``).
    lanes : bool
        Whether :meth:`run` and :meth:`advance` step the instances in vector lanes.

    Examples
    --------
    >>> from pneumatic_suspension.configuration import load_model
    >>> models = [load_model(overrides={'pipe.length_m': L}) for L in (0.5, 1.0, 2.0)]
    >>> batch = BatchStepper(models)
    >>> inputs = np.array([[0.01, 0.0]] * 3)
    >>> for _ in range(10):
    ...     states = batch.advance(1e-3, inputs, inputs)
    >>> states.shape, round(batch.t, 6)
    ((3, 5), 0.01)
    """

    def __init__(self, models: Sequence[Model], states: Optional[np.ndarray] = None,
                 t0: float = 0.0, lanes: bool = True):
        if not models:
            raise ValueError('a batch needs at least one model')
        self.models = tuple(models)
        first = self.models[0]
        if not first.stiff:
            raise ValueError(f'{first.name}: a batch steps stiff models (ROS2) only')
        self._stacked = _stacked(self.models)
        rest = np.zeros(first.input_size)
        self.states = (np.array([m.initial_state(rest) for m in self.models], dtype=float)
                       if states is None else np.array(states, dtype=float))
        if self.states.shape != (len(self.models), len(first.state_names)):
            raise ValueError(f'states of shape {self.states.shape}, expected '
                             f'{(len(self.models), len(first.state_names))}')
        self.t = float(t0)
        self.steps = 0
        #: Instance steps retried in substeps.
        self.substepped = 0
        # The single stepper's Jacobian (its default) and W's blocks: its very step.
        self.jacobian = default_jacobian(first)
        pattern, colours = jacobian_pattern(first, self.jacobian)
        order, starts, columns = step_layout(first, self.jacobian)
        self._compiled = compiled_batch((first.kernel, first.kernel_into, first.jacobian_into),
                                        len(self._stacked), compiled_w_size(starts))
        self.lanes = lanes and self.jacobian == 'model' and all(fits_lanes(m)
                                                                for m in self.models)
        self._lane_blocks = (lane_blocks(self._stacked, lane_block_width(
            len(self.models), numba.get_num_threads())) if self.lanes else None)
        # Each lane's last interval of its flow table, from one call to the next.
        self._lane_intervals = (np.zeros(self._lane_blocks[0].shape[::2], dtype=np.int64)
                                if self.lanes else None)
        # Per instance and input, the range its model takes: a crushing's [m] (each pair's
        # first), any finite rate [m/s].
        largest = np.finfo(float).max
        ranges = np.clip(np.array([m.crushing_ranges for m in self.models], dtype=float),
                         -largest, largest)
        low, high = np.full((2, len(self.models), 2 * ranges.shape[1]), largest)
        low *= -1.0
        low[:, 0::2], high[:, 0::2] = ranges[..., 0], ranges[..., 1]
        self._input_low, self._input_high = low.ravel(), high.ravel()
        #: What every compiled call takes after the states and inputs.
        self._step_arguments = (self._stacked, first.positive_states, colours, pattern, order,
                                starts, columns, *ros2_work_sizes(first, self.jacobian, starts))

    def advance(self, dt: float, inputs: np.ndarray,
                inputs_next: Optional[np.ndarray] = None) -> np.ndarray:
        """One step of ``dt`` [s] of every instance, inputs ``(instances x inputs)``, the
        motion at the end of the step too if known; returns the states."""
        _check_step(dt)
        inputs = np.ascontiguousarray(inputs, dtype=float)
        if inputs_next is None:           # the single stepper's first-order hold, every row
            inputs_next = inputs.copy()
            inputs_next[:, 0::2] += inputs[:, 1::2] * dt
        inputs_next = np.ascontiguousarray(inputs_next, dtype=float)
        expected = self._input_shape
        if inputs.shape != expected or inputs_next.shape != expected:
            raise ValueError(f'inputs of shapes {inputs.shape} and {inputs_next.shape}, '
                             f'expected {expected} (instances x inputs)')
        both = np.stack([inputs, inputs_next])
        self._check_inputs(both)
        if self.lanes:                            # run's lanes, for one step
            history, reached = self._compiled.run_lanes(
                np.array([self.t]), self.states, both, dt,
                *self._step_arguments, *self._lane_blocks, self._lane_intervals,
                np.empty((1, *self.states.shape)))
            states, physical = history[0], reached == 1
        else:
            states, physical = self._compiled.batch(self.t, self.states, inputs, inputs_next,
                                                    dt, *self._step_arguments,
                                                    numba.get_num_threads())
        retried = np.flatnonzero(~physical)
        for i in retried:                         # that instance again, as the single stepper
            states[i] = self._single(i, self.states[i], self.t).advance(dt, inputs[i],
                                                                        inputs_next[i])
        self.states = states
        self.t += dt
        self.steps += 1
        self.substepped += len(retried)
        return self.states

    def run(self, dt: float, inputs: np.ndarray) -> np.ndarray:
        """Steps of ``dt`` [s] of every instance through a whole motion, ``inputs`` ``(steps +
        1) x instances x inputs`` (the motion at each step's start and end); returns the
        states after every step, ``steps x instances x states`` (memory: 8 bytes each).

        The same steps as :meth:`advance` over the rows of ``inputs``, in one compiled call
        (bit for bit, in vector lanes or not: :attr:`lanes`): each core steps its
        instances to the end without waiting for the others. An instance whose step is
        not physical goes on from there as its single stepper (its retry in substeps; if
        that fails, :class:`~.steppers.StepError`, and the batch is left as it was), where
        :meth:`advance` takes it back into the lanes at the next step: from there the two
        agree to the single stepper's difference for ``f_t`` (~1e-8).
        """
        _check_step(dt)
        shape = np.shape(inputs)                  # checked before any copy is made
        count, size = self._input_shape
        if len(shape) != 3 or shape[0] < 2 or shape[1:] != self._input_shape:
            raise ValueError(f'inputs of shape {shape}, expected ((steps + 1) x '
                             f'{count} instances x {size} inputs), at least 2 x {count} x '
                             f'{size}')
        steps = shape[0] - 1
        history_bytes = 8 * steps * count * len(self.models[0].state_names)
        if history_bytes > MAX_HISTORY_BYTES:
            raise ValueError(f'a run of {steps} steps of {count} instances keeps '
                             f'{history_bytes / 1e9:.1f} GB of states, at most '
                             f'{MAX_HISTORY_BYTES / 1e9:.0f} GB: run it in parts')
        inputs = np.ascontiguousarray(inputs, dtype=float)
        self._check_inputs(inputs)
        # The clock as advance keeps it, dt added step by step (accumulate adds in order).
        times = np.add.accumulate(np.concatenate([[self.t], np.full(steps, dt)]))
        # numpy's memory, not the compiled code's: numpy asks the kernel for huge pages for
        # a large array, where each of its 4 kB pages would cost a fault when first written
        # (measured, 128 instances on one core: 133 -> 119 ns a step, with the history
        # allocated in the compiled call and here).
        history = np.empty((steps, count, len(self.models[0].state_names)))
        if self.lanes:
            history, reached = self._compiled.run_lanes(times, self.states, inputs, dt,
                                                        *self._step_arguments,
                                                        *self._lane_blocks,
                                                        self._lane_intervals, history)
        else:
            history, reached = self._compiled.run(times, self.states, inputs, dt,
                                                  *self._step_arguments,
                                                  numba.get_num_threads(), history)
        substepped = 0
        for i in np.flatnonzero(reached < steps):
            k = int(reached[i])
            single = self._single(i, history[k - 1, i] if k else self.states[i], times[k])
            for j in range(k, steps):
                history[j, i] = single.advance(dt, inputs[j, i], inputs[j + 1, i])
            substepped += single.substepped
        self.states = history[-1].copy()
        self.t = float(times[-1])
        self.steps += steps
        self.substepped += substepped
        return history

    def _check_inputs(self, inputs: np.ndarray) -> None:
        """:class:`~.model.InputError` in the model's words for the first sample of
        ``inputs`` (steps x instances x inputs) that is not finite or out of its range."""
        step, column = first_bad_sample(inputs.reshape(inputs.shape[0], -1), self._input_low,
                                        self._input_high)
        if step >= 0:                     # column: of instances x inputs, flattened
            instance = column // inputs.shape[2]
            self.models[instance].check_inputs(inputs[step, instance])

    @property
    def _input_shape(self) -> tuple[int, int]:
        return len(self.models), self.models[0].input_size

    def _single(self, i: int, x: np.ndarray, t: float) -> FixedStepStepper:
        """Instance ``i`` as a single stepper at state ``x``, time ``t`` [s] (its retry,
        StepError)."""
        return FixedStepStepper(self.models[i], x, t0=t, jacobian=self.jacobian)


@kernel(nrt=False)
def first_bad_sample(inputs, low, high):
    """The step and the index of the first value of ``inputs`` (steps x values) outside
    ``[low, high]`` (a bound per value; NaN is outside any), or ``(-1, -1)``. A count a
    step, which LLVM vectorises (the same test in numpy took 4-7 ms of a 25 ms run of 256
    instances; this 0.24, measured)."""
    for step in range(inputs.shape[0]):
        bad = 0
        for j in range(inputs.shape[1]):
            bad += not low[j] <= inputs[step, j] <= high[j]
        if bad:
            for j in range(inputs.shape[1]):
                if not low[j] <= inputs[step, j] <= high[j]:
                    return step, j
    return -1, -1


def _check_step(dt: float) -> None:
    if not 0.0 < dt < math.inf:
        raise ValueError(f'step dt={dt!r} s must be > 0 and finite')
