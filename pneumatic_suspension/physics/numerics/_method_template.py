"""The compiled methods around one model's kernels: the source that
:func:`.steppers.compiled_methods` compiles for each model.

Not used as it stands: ``rhs``, ``rhs_into``, ``jacobian_into`` and ``w_into``
below are placeholders. ``compiled_methods`` writes this file again, under a
name of its own per set of kernels, into a cache directory, imports it and
binds them to the model's kernels, so that numba caches the compiled steps on
disk like the kernels themselves. (A closure around the kernels, what this
was, is compiled again in every process: numba keys a captured dispatcher by
a per-process identity. That cost every node, command and Dask worker about
5 s at start.)

ROS2's step allocates nothing: its vectors, W and W's factors live in work
arrays it is given, and it is compiled without numba's reference counting
(module :mod:`._jit`; for a model with no ``kernel_into``, whose kernel
allocates its result, ``compiled_methods`` compiles this source with them:
``REFERENCE_COUNTED``).
That, not the arithmetic, was most of what a step cost (measured: Table 1
from Python 4.45 us a step with arrays of its own, 2.55 this way).
"""
from numba import njit
import numpy as np

from pneumatic_suspension.physics.model import is_physical
from pneumatic_suspension.physics.numerics.steppers import (
    ROS2_GAMMA, _lu_factor_into, _lu_solve_into, difference_step, interpolate_inputs,
    interpolate_inputs_into)

#: The model's right-hand side ``rhs(t, x, inputs, parameters)``: bound by compiled_methods.
rhs = None
#: The same into ``out``, ``rhs_into(t, x, inputs, parameters, scratch, out)``: the model's
#: own, or rhs_into_by_kernel; bound by compiled_methods.
rhs_into = None
#: The model's Jacobian, ``jacobian_into(t, x, inputs, parameters, columns, out, floats,
#: integers)``, or None: bound by compiled_methods.
jacobian_into = None
#: ROS2's W: w_by_model with jacobian_into, else w_by_differences.
w_into = None
#: Whether ROS2 is compiled with numba's reference counts: only for a model without
#: ``rhs_into`` (compiled_methods writes True here, numba passing its callers' setting on
#: to the kernel that allocates its result).
REFERENCE_COUNTED = False
#: W's size when W is whole (one block) and small, a constant (compiled_methods writes it
#: here, :func:`~.steppers.compiled_w_size`): the step's loops then have known lengths and
#: numba unrolls them; 0: W by blocks, every size read from the arrays.
W_SIZE = 0


@njit(cache=True)
def rhs_into_by_kernel(t, x, inputs, parameters, scratch, out):
    """``rhs_into`` of a model that has only ``rhs`` (compiled with reference counts, for
    ``rhs`` allocates its result)."""
    derivative = rhs(t, x, inputs, parameters)
    for i in range(out.shape[0]):
        out[i] = derivative[i]


@njit(cache=True)
def rk4(t, x, inputs, inputs_next, h, parameters):
    """The classical explicit Runge-Kutta step (non-stiff models)."""
    u_mid = interpolate_inputs(inputs, inputs_next, h, 0.5 * h)
    k1 = rhs(t, x, inputs, parameters)
    k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1, u_mid, parameters)
    k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2, u_mid, parameters)
    k4 = rhs(t + h, x + h * k3, inputs_next, parameters)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@njit(cache=True)
def step_rk4(t, x, inputs, inputs_next, h, parameters, positive):
    """RK4's step, and whether its result is physical (one call from Python, not two)."""
    x_new = rk4(t, x, inputs, inputs_next, h, parameters)
    return x_new, is_physical(x_new, positive)


@njit(cache=True, _nrt=REFERENCE_COUNTED)
def w_by_differences(t, x, inputs, parameters, f0, gamma_h, colours, pattern, columns, w,
                     floats, integers):
    """``W = I - gamma h J`` into ``w``, J by forward differences of ``rhs_into``, its
    columns coloured (W whole: ``columns`` the identity)."""
    # The columns of one colour (column_colours) share no row: perturbed
    # together, one evaluation gives them all (the same numbers as one
    # column at a time, where the sparsity pattern holds).
    n = x.shape[0]
    shifted, change, deltas = floats[:n], floats[n:2 * n], floats[2 * n:3 * n]
    scratch = floats[3 * n:]
    w[:, :] = 0.0
    last_colour = -1
    for i in range(n):
        w[i, i] = 1.0
        deltas[i] = difference_step(x[i])
        last_colour = max(last_colour, colours[i])
    for colour in range(last_colour + 1):
        for j in range(n):
            shifted[j] = x[j] + deltas[j] if colours[j] == colour else x[j]
        rhs_into(t, shifted, inputs, parameters, scratch, change)
        for j in range(n):
            if colours[j] == colour:
                scale = gamma_h / deltas[j]
                for i in range(n):
                    if pattern[i, j]:
                        w[i, j] -= (change[i] - f0[i]) * scale


@njit(cache=True, _nrt=REFERENCE_COUNTED)
def w_by_model(t, x, inputs, parameters, f0, gamma_h, colours, pattern, columns, w, floats,
               integers):
    """``W = I - gamma h J`` into ``w`` (stored whole or by blocks,
    :func:`~.steppers.block_layout`), J the model's ``jacobian_into``."""
    n = x.shape[0]
    jacobian_into(t, x, inputs, parameters, columns, w, floats, integers)
    for i in range(n):
        for c in range(w.shape[1]):
            w[i, c] *= -gamma_h
        w[i, columns[i]] += 1.0


@njit(cache=True, _nrt=REFERENCE_COUNTED)
def factor_blocks(w, order, starts, factors, pivots, nonzero):
    """The LU of each diagonal block of ``w`` (stored by :func:`~.steppers.block_layout`)
    into ``factors``, one block's matrix after the other, its pivots from its start."""
    offset = 0
    for block in range(starts.shape[0] - 1):
        first, size = starts[block], starts[block + 1] - starts[block]
        sub = factors[offset:offset + size * size].reshape((size, size))
        for i in range(size):
            for j in range(size):
                sub[i, j] = w[order[first + i], j]
        _lu_factor_into(sub, pivots[first:first + size], nonzero, size)
        offset += size * size


@njit(cache=True, _nrt=REFERENCE_COUNTED)
def solve_blocks(factors, pivots, order, starts, b, out, gathered, solved):
    """Solve ``W out = b`` with :func:`factor_blocks`' factors, block by block."""
    offset = 0
    for block in range(starts.shape[0] - 1):
        first, size = starts[block], starts[block + 1] - starts[block]
        sub = factors[offset:offset + size * size].reshape((size, size))
        for i in range(size):
            gathered[i] = b[order[first + i]]
        _lu_solve_into(sub, pivots[first:first + size], gathered[:size], solved[:size], size)
        for i in range(size):
            out[order[first + i]] = solved[i]
        offset += size * size


@njit(cache=True, _nrt=REFERENCE_COUNTED)
def step_ros2(t, x, inputs, inputs_next, h, parameters, positive, colours, pattern, order,
              starts, columns, floats, integers, out):
    """The two-stage Rosenbrock step of Verwer et al. (module :mod:`.steppers`) into
    ``out``, on the work arrays ``floats`` and ``integers``
    (:func:`~.steppers.ros2_work_sizes`); returns whether ``out`` is physical.

    W is stored by the blocks of ``order``, ``starts`` and ``columns``
    (:func:`~.steppers.block_layout`; one block: W whole), each block factorised
    alone: what joins them is left out of W (the W-method's freedom), kept in f.
    """
    # W k1 = f(t, x) + gamma h f_t
    # W k2 = f(t + h, x + h k1) - 2 k1 - gamma h f_t,   x' = x + h (3 k1 + k2) / 2
    # with W = I - gamma h J. The time derivative f_t (through the moving
    # bellow) keeps the method second order on stiff, driven modes;
    # without it they lag their forcing by O(h). J by the model's kernel or
    # forward differences: ROS2 is a W-method, second order whatever its Jacobian.
    n, m = (W_SIZE if W_SIZE else x.shape[0]), inputs.shape[0]
    width = W_SIZE
    if not W_SIZE:
        for block in range(starts.shape[0] - 1):
            width = max(width, starts[block + 1] - starts[block])
    f0, f_t, shifted, k1, k2 = (floats[0:n], floats[n:2 * n], floats[2 * n:3 * n],
                                floats[3 * n:4 * n], floats[4 * n:5 * n])
    at = 5 * n
    u_mid = floats[at:at + m]
    at += m
    w = floats[at:at + n * width].reshape((n, width))
    factors = floats[at + n * width:at + 2 * n * width]
    at += 2 * n * width
    gathered, solved = floats[at:at + width], floats[at + width:at + 2 * width]
    rest = floats[at + 2 * width:]              # the right-hand side's and W's scratch
    pivots, nonzero, rest_integers = integers[:n], integers[n:n + width], integers[n + width:]
    gamma_h = ROS2_GAMMA * h
    rhs_into(t, x, inputs, parameters, rest, f0)
    delta_t = 1e-7 * h
    interpolate_inputs_into(inputs, inputs_next, h, delta_t, u_mid)
    rhs_into(t + delta_t, x, u_mid, parameters, rest, f_t)
    for i in range(n):
        f_t[i] = (f_t[i] - f0[i]) / delta_t
    w_into(t, x, inputs, parameters, f0, gamma_h, colours, pattern, columns, w, rest,
           rest_integers)
    if W_SIZE:                           # W whole: factorised in place
        _lu_factor_into(w, pivots, nonzero, W_SIZE)
    else:
        factor_blocks(w, order, starts, factors, pivots, nonzero)
    for i in range(n):
        shifted[i] = f0[i] + gamma_h * f_t[i]
    solve_w(w, factors, pivots, order, starts, shifted, k1, gathered, solved)
    for i in range(n):
        shifted[i] = x[i] + h * k1[i]
    rhs_into(t + h, shifted, inputs_next, parameters, rest, k2)
    for i in range(n):
        shifted[i] = k2[i] - 2.0 * k1[i] - gamma_h * f_t[i]
    solve_w(w, factors, pivots, order, starts, shifted, k2, gathered, solved)
    for i in range(n):
        out[i] = x[i] + h * (1.5 * k1[i] + 0.5 * k2[i])
    return is_physical(out, positive)


@njit(cache=True, _nrt=REFERENCE_COUNTED, inline='always')
def solve_w(w, factors, pivots, order, starts, b, out, gathered, solved):
    """Solve ``W out = b``: W whole, factorised in place (``W_SIZE``), or by blocks
    (:func:`factor_blocks`)."""
    if W_SIZE:
        _lu_solve_into(w, pivots, b, out, W_SIZE)
    else:
        solve_blocks(factors, pivots, order, starts, b, out, gathered, solved)
