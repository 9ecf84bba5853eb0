"""Two ways to integrate the same right-hand side.

* :class:`FixedStepStepper` -- for real time: one call, one step of fixed
  size, with the inputs of that step. By default the L-stable two-stage
  Rosenbrock method ROS2 of Verwer et al. (1999): stiff models are the rule
  here (the algebraic pipes' pressure equalisation near rest, the air
  column's damping in short pipes, both far faster than a real-time step).
  Classical explicit Runge-Kutta (RK4) is there for non-stiff
  configurations. Both are compiled together with the model's own compiled
  right-hand side (module _jit): one step is a single call into machine code.
* :func:`solve_reference` -- the reference path through
  :func:`scipy.integrate.solve_ivp` (LSODA) at tight tolerance, for validation.

Neither knows which model it steps: a model is its ``kernel(t, x, inputs,
parameters)`` (and, for ROS2's step that allocates nothing, the same into arrays
it is given, ``kernel_into``, with its Jacobian's ``jacobian_into``: module
:mod:`.model`). The imposed motion inside a step is the cubic Hermite
interpolant of the position and rate at both ends of the step (the real-time
driver, :mod:`pneumatic_suspension.realtime.model`, always gives both ends); when
only the start is given, a first-order hold ``z + z_dot tau``.

References: J. G. Verwer, E. J. Spee, J. G. Blom, W. Hundsdorfer, "A
second-order Rosenbrock method applied to photochemical dispersion
problems", SIAM J. Sci. Comput. 20(4), 1999.
"""
from functools import lru_cache
import math
from pathlib import Path
from typing import Callable, NamedTuple, Optional, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from .._jit import cached_module, kernel, kernel_identity, kernel_name
from ..model import Model, StateError, is_physical

METHODS = ('rk4', 'ros2')
JACOBIANS = ('model', 'sparse', 'dense')

#: ROS2's gamma (Verwer et al.): L-stable.
ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


@kernel
def interpolate_inputs(inputs, inputs_next, dt, tau):
    """The ``(z, z_dot)`` pairs at ``tau`` [s] into a step of ``dt`` [s] (arrays).

    The cubic Hermite interpolant of position and rate at both ends: exact
    for a cubic motion, and a first-order hold when ``inputs_next`` is the
    hold's own end point (:func:`hold`).
    """
    out = np.empty(inputs.shape[0])
    interpolate_inputs_into(inputs, inputs_next, dt, tau, out)
    return out


@kernel(nrt=False)
def interpolate_inputs_into(inputs, inputs_next, dt, tau, out):
    """:func:`interpolate_inputs` into ``out``."""
    u = tau / dt
    h00, h10 = (1 + 2 * u) * (1 - u) ** 2, u * (1 - u) ** 2
    h01, h11 = u * u * (3 - 2 * u), u * u * (u - 1)
    # Derivatives of the basis with respect to tau.
    d00, d10 = 6 * u * (u - 1) / dt, (1 - u) * (1 - 3 * u)
    d01, d11 = -d00, u * (3 * u - 2)
    for k in range(0, inputs.shape[0], 2):
        z0, v0, z1, v1 = inputs[k], inputs[k + 1], inputs_next[k], inputs_next[k + 1]
        out[k] = h00 * z0 + h10 * dt * v0 + h01 * z1 + h11 * dt * v1
        out[k + 1] = d00 * z0 + d10 * v0 + d01 * z1 + d11 * v1


@kernel(inline=True)
def hermite_acceleration_at_start(z0, v0, z1, v1, per_dt):
    """The second derivative [m/s^2] at the start of :func:`interpolate_inputs`' cubic
    through ``(z0, v0)`` and ``(z1, v1)`` a step ``1 / per_dt`` [s] apart:
    ``(6 (z1 - z0) / dt - 4 v0 - 2 v1) / dt``."""
    return (6.0 * (z1 - z0) * per_dt - 4.0 * v0 - 2.0 * v1) * per_dt


@kernel
def hold(inputs, dt):
    """The end of a step of ``dt`` [s] under a first-order hold: ``(z + z_dot dt, z_dot)``."""
    end = inputs.copy()
    for k in range(0, inputs.shape[0], 2):
        end[k] += inputs[k + 1] * dt
    return end


@kernel(inline=True, nrt=False)
def _lu_factor_into(a, pivots, nonzero, n):
    """In-place LU with partial pivoting of the small dense matrix ``a`` (``n x n``), its
    pivots into ``pivots`` (``nonzero``: as many integers of scratch); the diagonal keeps
    the reciprocals of the pivots, so that a solve multiplies instead of dividing (a
    division's latency, some fifteen cycles, ten times a step in a chain: measured on
    their own, Table 1's LU and two solves 158 -> 137 ns).

    Inlined into its caller, with ``n`` a constant there (ROS2's step of a small model,
    :data:`MAX_COMPILED_W_SIZE`) its loops have known lengths and are unrolled: Table 1's
    LU and two solves, measured within its step, 311 -> ~60 ns.

    Rows with nothing to eliminate are skipped, and each elimination runs over
    the pivot row's non-zeros only: a circuit's W is mostly zeros (a train's,
    blocks of cars), and its elimination costs what its non-zeros do, not
    n^3 / 3.
    """
    for k in range(n):
        pivots[k] = k
    for k in range(n):
        p, largest = k, abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > largest:
                p, largest = i, abs(a[i, k])
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
            pivots[k], pivots[p] = pivots[p], pivots[k]
        inverse = 1.0 / a[k, k]
        count = 0
        for j in range(k + 1, n):
            if a[k, j] != 0.0:
                nonzero[count] = j
                count += 1
        for i in range(k + 1, n):
            if a[i, k] == 0.0:
                continue
            factor = a[i, k] * inverse
            a[i, k] = factor
            for c in range(count):
                a[i, nonzero[c]] -= factor * a[k, nonzero[c]]
        a[k, k] = inverse                  # no later elimination reads it


@kernel(inline=True, nrt=False)
def _lu_solve_into(lu, pivots, b, y, n):
    """Solve ``a x = b`` into ``y`` (not ``b`` itself) with :func:`_lu_factor_into`'s LU,
    pivots and reciprocal diagonal (``n x n``)."""
    for i in range(n):
        y[i] = b[pivots[i]]
        for j in range(i):
            y[i] -= lu[i, j] * y[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            y[i] -= lu[i, j] * y[j]
        y[i] *= lu[i, i]


def column_colours(pattern: np.ndarray) -> np.ndarray:
    """A colour per column of a sparsity ``pattern`` (rows x columns, booleans), greedily:
    columns of one colour share no row, so one right-hand side perturbed along all of
    them gives each its Jacobian column (Curtis, Powell & Reid, 1974). An empty column
    (a state left out of the Jacobian) has colour -1: it is never perturbed, for it may
    still move the others' rows.

    Examples
    --------
    A chain ``x0 - x1 - x2 - x3`` (tridiagonal) needs three evaluations, not four:

    >>> chain = np.eye(4, dtype=bool) | np.eye(4, k=1, dtype=bool) | np.eye(4, k=-1, dtype=bool)
    >>> column_colours(chain)
    array([0, 1, 2, 0])
    >>> chain[:, 3] = False
    >>> column_colours(chain)
    array([ 0,  1,  2, -1])
    """
    pattern = np.asarray(pattern, dtype=bool)
    colours = np.full(pattern.shape[1], -1, dtype=np.int64)
    rows_taken = []                      # per colour, the rows its columns reach
    for j in range(pattern.shape[1]):
        if not pattern[:, j].any():
            continue
        for colour, taken in enumerate(rows_taken):
            if not np.any(taken & pattern[:, j]):
                break
        else:
            colour = len(rows_taken)
            rows_taken.append(np.zeros(pattern.shape[0], dtype=bool))
        colours[j] = colour
        rows_taken[colour] |= pattern[:, j]
    return colours


@kernel
def difference_step(value):
    """The forward-difference step of a state of this magnitude [its unit]."""
    return 1e-7 * max(abs(value), 1e-6)


@kernel
def block_layout(blocks):
    """W's storage by blocks, from each state's block number (:attr:`~.model.Model.jacobian_blocks`).

    Returns the states in block order, where each block starts in that order
    (one entry more than blocks), and each state's column: its place among
    its block's states. A block's rows of W hold its own columns only, so W
    takes n times the largest block, not n^2: a train's cost stays linear in
    its cars.
    """
    n = blocks.shape[0]
    starts = np.zeros(blocks.max() + 2, dtype=np.int64)
    for state in range(n):
        starts[blocks[state] + 1] += 1
    for block in range(1, starts.shape[0]):
        starts[block] += starts[block - 1]
    placed = starts[:-1].copy()
    order, columns = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
    for state in range(n):
        block = blocks[state]
        order[placed[block]] = state
        columns[state] = placed[block] - starts[block]
        placed[block] += 1
    return order, starts, columns


@lru_cache(maxsize=None)
def compiled_methods(rhs, rhs_into=None, jacobian_into=None, w_size: int = 0) -> dict:
    """RK4 and ROS2 compiled around one model's kernels (:attr:`~.model.Model.kernel`,
    :attr:`~.model.Model.kernel_into`, :attr:`~.model.Model.jacobian_into`):

    * ``'rk4'``: ``step(t, x, inputs, inputs_next, h, parameters, positive) -> (x_new,
      physical)``;
    * ``'ros2'``: ``step(t, x, inputs, inputs_next, h, parameters, positive, colours,
      pattern, order, starts, columns, floats, integers, out) -> physical``, into
      ``out``, on work arrays (:func:`ros2_work_sizes`), W stored by the blocks of
      ``order, starts, columns`` (:func:`step_layout`). Its Jacobian is
      ``jacobian_into`` if given, else forward differences of the right-hand side
      (its columns coloured by ``colours`` and ``pattern``, :func:`jacobian_pattern`).
      ``w_size``: W's size if it is whole and compiled in (:func:`compiled_w_size`),
      else 0.
      Without ``rhs_into``, ``rhs``'s result is copied, and the step is compiled with
      numba's reference counts (a model of its own kernel only).

    The methods are module ``_method_template``'s, in a copy of it per set of
    kernels (:func:`_method_module`): numba caches them on disk, and a process
    that has stepped this model before loads them instead of compiling them
    (measured here: 0.2 s instead of 5).
    """
    kernels = (rhs, rhs_into, jacobian_into)
    # numba compiles a kernel that does not say otherwise under the flags of the first
    # function that calls it: a step without reference counts cannot call a kernel
    # that allocates its result. For a model of ``rhs`` only, the same source is
    # compiled with them.
    module = _method_module(kernels, counted=rhs_into is None, w_size=w_size)
    module.rhs, module.jacobian_into = rhs, jacobian_into
    module.rhs_into = module.rhs_into_by_kernel if rhs_into is None else rhs_into
    module.w_into = module.w_by_differences if jacobian_into is None else module.w_by_model
    return {'rk4': module.step_rk4, 'ros2': module.step_ros2}


def step_layout(model: Model, jacobian: str) -> tuple:
    """``(order, starts, columns)`` of ROS2's W (:func:`block_layout`): by the model's
    :attr:`~.model.Model.jacobian_blocks` with its own Jacobian (``'model'``), else whole."""
    blocks = model.jacobian_blocks if jacobian == 'model' else np.zeros(0, dtype=np.int64)
    if blocks.shape[0]:
        return block_layout(blocks)
    n = len(model.state_names)
    return np.arange(n), np.array([0, n]), np.arange(n)


#: The largest W compiled in as a constant size (:func:`compiled_w_size`).
MAX_COMPILED_W_SIZE = 32


def compiled_w_size(starts: np.ndarray) -> int:
    """W's size, for ROS2's step to be compiled for it, if W is whole (one block of
    :func:`step_layout`'s ``starts``) and of at most :data:`MAX_COMPILED_W_SIZE` states, else
    0: loops of known lengths, unrolled (Table 1's step 725 -> 500 ns, measured)."""
    size = int(starts[-1])
    return size if starts.shape[0] == 2 and size <= MAX_COMPILED_W_SIZE else 0


def ros2_work_sizes(model: Model, jacobian: str, starts: np.ndarray) -> tuple[int, int]:
    """``(floats, integers)``: the sizes of the work arrays of ROS2's step
    (:func:`compiled_methods`) for ``model``, its W by the model's
    :attr:`~.model.Model.jacobian_into` (``jacobian='model'``) or by differences,
    stored by the blocks that start at ``starts`` (:func:`step_layout`)."""
    n, width = len(model.state_names), int(np.max(np.diff(starts)))
    if jacobian == 'model':
        floats, integers = model.jacobian_work(width)
        rest = max(model.scratch_size, floats)
    else:
        rest, integers = 3 * n + model.scratch_size, 0
    # f0, f_t and three more vectors, the inputs mid-step, W and its factors, a block's
    # right-hand side and solution; pivots and a row's non-zeros.
    return 5 * n + model.input_size + 2 * n * width + 2 * width + rest, n + width + integers


_METHOD_TEMPLATE = Path(__file__).with_name('_method_template.py')


def _method_module(kernels, counted: bool, w_size: int):
    """A fresh module of ``_method_template``'s source for these kernels
    (:func:`~._jit.cached_module`: cached on disk if the kernels are importable by name),
    compiled with reference counts if ``counted``, for W whole of ``w_size`` if
    not 0."""
    names = ', '.join(str(kernel_name(k)) for k in kernels)
    source = _METHOD_TEMPLATE.read_text()
    for name, default, value in (('REFERENCE_COUNTED', False, counted),
                                 ('W_SIZE', 0, w_size)):
        switch = f'\n{name} = {default!r}\n'
        assert switch in source, f'_method_template.py lost its {name} line'
        source = source.replace(switch, f'\n{name} = {value!r}\n')
    return cached_module(f'# {names}: written by steppers.compiled_methods from '
                         '_method_template.py\n' + source, kernel_identity(*kernels))


def default_jacobian(model: Model) -> str:
    """ROS2's Jacobian unless told otherwise: the model's own (``'model'``) if it has one,
    else coloured differences (``'sparse'``)."""
    return 'model' if model.jacobian_into is not None else 'sparse'


def jacobian_pattern(model: Model, jacobian: str) -> tuple:
    """``(pattern, colours)`` a step passes its Jacobian's finite differences: the model's
    sparsity for ``'sparse'``, dense otherwise (unused by ``'model'``: one colour a column)."""
    n = len(model.state_names)
    if jacobian == 'sparse':
        pattern = model.jacobian_sparsity
        return pattern, column_colours(pattern)
    return np.ones((n, n), dtype=np.bool_), np.arange(n, dtype=np.int64)


class StepArguments(NamedTuple):
    """What ROS2's compiled step (:func:`compiled_methods`' ``'ros2'``) takes between ``h``
    and ``out``: the model's parameters, its positive states, its Jacobian's colours and
    pattern (:func:`jacobian_pattern`), W's blocks (:func:`step_layout`) and the work
    arrays (:func:`ros2_work_sizes`)."""
    parameters: tuple
    positive: np.ndarray
    colours: np.ndarray
    pattern: np.ndarray
    order: np.ndarray
    starts: np.ndarray
    columns: np.ndarray
    floats: np.ndarray
    integers: np.ndarray


#: Substeps a failed step is retried with, in turn, before it is given up.
RETRY_SUBSTEPS = (4, 32)


class StepError(StateError):
    """A step left the physical domain even when retried in substeps; the state is unchanged."""


class FixedStepStepper:
    """Advance a model with fixed steps, holding its state between calls.

    Every step is checked (:func:`~.model.is_physical`: a finite state,
    positive masses and temperatures). A step that fails is retried from the
    same state in :data:`RETRY_SUBSTEPS` substeps of the same motion, counted
    in :attr:`substepped`; if none succeeds, :class:`StepError` says why and
    the state stays the last good one, as ``scipy``'s solvers keep theirs.

    Parameters
    ----------
    model : Model
    x0 : sequence of float, optional
        Initial state; the model's rest state by default.
    t0 : float
        Initial time, [s].
    method : str
        ``'rk4'``, ``'ros2'`` or ``'auto'`` (ROS2 for models that can be
        stiff, which is all of this package's; RK4 otherwise).
    jacobian : str
        ROS2's Jacobian: ``'model'`` (the model's
        :attr:`~.model.Model.jacobian_into`, a circuit's by blocks), or
        finite differences of the whole right-hand side, ``'sparse'`` (the
        columns coloured by :attr:`~.model.Model.jacobian_sparsity`) or
        ``'dense'`` (one column at a time); ``'auto'``: the model's if it has
        one, else sparse.

    A stepper keeps its step's work arrays: one thread steps it at a time.

    Examples
    --------
    >>> from pneumatic_suspension.configuration import load_model
    >>> stepper = FixedStepStepper(load_model(model='fanno_differential'))
    >>> for _ in range(10):
    ...     x = stepper.step(1e-3, 0.01, 0.0)
    >>> round(stepper.t, 6), stepper.steps
    (0.01, 10)
    """

    def __init__(self, model: Model, x0: Optional[Sequence[float]] = None, t0: float = 0.0,
                 method: str = 'auto', jacobian: str = 'auto'):
        if method == 'auto':
            method = 'ros2' if model.stiff else 'rk4'
        if method not in METHODS:
            raise ValueError(f'method {method!r}: choose one of {", ".join(METHODS)} or auto')
        self.model = model
        self.method = method
        self.t = float(t0)
        self.x = np.array(model.initial_state() if x0 is None else x0, dtype=float)
        if self.x.shape != (len(model.state_names),):    # the compiled step checks no bounds
            raise ValueError(f'{model.name}: an initial state of shape {self.x.shape}, expected '
                             f'{len(model.state_names)} values ({", ".join(model.state_names)})')
        self.steps = 0
        #: Steps that needed substeps to stay physical.
        self.substepped = 0
        if jacobian == 'auto':
            jacobian = default_jacobian(model)
        if jacobian not in JACOBIANS:
            raise ValueError(f'jacobian {jacobian!r}: choose one of {", ".join(JACOBIANS)} '
                             'or auto')
        if jacobian == 'model' and model.jacobian_into is None:
            raise ValueError(f'jacobian \'model\': {model.name} has no Jacobian kernel')
        self.jacobian = jacobian
        # W's blocks with the model's own Jacobian only (it leaves the weak couplings out).
        order, starts, columns = step_layout(model, jacobian)
        methods = compiled_methods(model.kernel, model.kernel_into,
                                   model.jacobian_into if jacobian == 'model' else None,
                                   compiled_w_size(starts) if method == 'ros2' else 0)
        positive = model.positive_states
        #: Diagonal blocks of W factorised apart (model.jacobian_blocks), or 1.
        self.blocks = 1
        self.compiled_step, self.step_arguments = None, ()      # ROS2's only, below
        if method == 'rk4':
            rk4 = methods['rk4']

            def advance(t, x, inputs, inputs_next, h):
                return rk4(t, x, inputs, inputs_next, h, model.parameters, positive)
        else:
            ros2 = methods['ros2']
            pattern, colours = jacobian_pattern(model, jacobian)
            self.blocks = starts.shape[0] - 1
            floats, integers = ros2_work_sizes(model, jacobian, starts)
            floats, integers = np.empty(floats), np.empty(integers, dtype=np.int64)
            #: ROS2's compiled step and what it takes after ``(t, x, inputs, inputs_next,
            #: h)`` and before ``out``: for a compiled loop that steps this model itself
            #: (:mod:`~pneumatic_suspension.vehicle.fused`).
            self.compiled_step = ros2
            self.step_arguments = StepArguments(model.parameters, positive, colours, pattern,
                                                order, starts, columns, floats, integers)

            def advance(t, x, inputs, inputs_next, h):
                out = np.empty_like(x)
                return out, ros2(t, x, inputs, inputs_next, h, model.parameters, positive,
                                 colours, pattern, order, starts, columns, floats, integers,
                                 out)
        self._advance = advance
        self._compile()

    def _compile(self):
        """One throw-away step: compile now, not in the first real-time callback."""
        rest = np.zeros(self.model.input_size)
        self._advance(self.t, self.x.copy(), rest, rest, 1e-6)

    def step(self, dt: float, z: float, z_dot: float, z_next: Optional[float] = None,
             z_dot_next: Optional[float] = None) -> np.ndarray:
        """One step of ``dt`` [s] of a one-bellow model: crushing ``z`` [m], rate ``z_dot`` [m/s].

        ``z_next``, ``z_dot_next``: the motion at the end of the step, if known.
        """
        inputs_next = None if z_next is None else (z_next, z_dot_next)
        return self.advance(dt, (z, z_dot), inputs_next)

    def advance(self, dt: float, inputs: Sequence[float],
                inputs_next: Optional[Sequence[float]] = None) -> np.ndarray:
        """One step of ``dt`` [s] with the input pairs of every bellow; returns the new state."""
        if not dt > 0.0:
            raise ValueError(f'step dt={dt!r} s must be > 0')
        inputs = np.asarray(inputs, dtype=float)
        inputs_next = hold(inputs, dt) if inputs_next is None else np.asarray(inputs_next,
                                                                              dtype=float)
        # The compiled code does not check bounds: check the sizes here.
        if inputs.shape != (self.model.input_size,) or inputs_next.shape != inputs.shape:
            raise ValueError(f'{self.model.name} takes {self.model.input_size} inputs '
                             f'(z, z_dot per bellow), got {inputs.shape[0]} and '
                             f'{inputs_next.shape[0]}')
        x, physical = self._advance(self.t, self.x, inputs, inputs_next, dt)
        if not physical:
            x = self._retry_in_substeps(dt, inputs, inputs_next)
            self.substepped += 1
        self.x = x
        self.t += dt
        self.steps += 1
        return self.x

    def _retry_in_substeps(self, dt, inputs, inputs_next) -> np.ndarray:
        """The step of ``dt`` [s] again in substeps of the same motion; StepError if none holds."""
        problem = self.model.input_problem(inputs) or self.model.input_problem(inputs_next)
        if problem is None:
            for n in RETRY_SUBSTEPS:
                h = dt / n
                x = self.x
                for k in range(n):
                    begin = interpolate_inputs(inputs, inputs_next, dt, k * h)
                    end = interpolate_inputs(inputs, inputs_next, dt, (k + 1) * h)
                    x, physical = self._advance(self.t + k * h, x, begin, end, h)
                    if not physical:
                        break
                else:
                    return x
            problem = (f'{self.model.state_problem(x)} even in {RETRY_SUBSTEPS[-1]} '
                       'substeps')
        raise StepError(f'{self.model.name}: the step of {dt:g} s from t = {self.t:.6f} s '
                        f'failed: {problem}')


def solve_reference(model: Model, motion: Callable[[float], Sequence[float]],
                    t_eval: np.ndarray, x0: Optional[Sequence[float]] = None,
                    rtol: float = 1e-10, atol_scale: float = 1e-12):
    """The reference solution at times ``t_eval`` [s] by ``solve_ivp`` at tight tolerance.

    Parameters
    ----------
    model : Model
    motion : callable
        ``motion(t)`` -> the input pairs ``(z, z_dot, ...)`` at time ``t``.
    t_eval : array
        Increasing output times, [s]; the first is the initial time.
    x0 : optional initial state (rest state by default).
    rtol : float
        Relative tolerance.
    atol_scale : float
        Absolute tolerance relative to each state's initial magnitude.

    Returns
    -------
    numpy.ndarray
        States, shape ``(len(t_eval), n_states)``.
    """
    x0 = np.asarray(model.initial_state(motion(t_eval[0])) if x0 is None else x0, dtype=float)
    atol = atol_scale * np.maximum(np.abs(x0), 1e-3)
    rhs, parameters = model.kernel, model.parameters

    def fun(t, x):
        return rhs(t, x, np.asarray(motion(t), dtype=float), parameters)

    # LSODA switches between Adams and BDF as the stiffness comes and goes
    # (near every flow reversal): at rtol 1e-10 it agrees with Radau to 2e-9
    # at a tenth of the cost, where DOP853 drifts by 1e-7 on the algebraic pipes.
    result = solve_ivp(fun, (t_eval[0], t_eval[-1]), x0, method='LSODA', t_eval=t_eval,
                       rtol=rtol, atol=atol)
    if not result.success:
        raise StateError(f'reference integration of {model.name} failed: {result.message}')
    return result.y.T
