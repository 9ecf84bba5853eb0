"""The compiled methods around one model kernel: the source that
:func:`.steppers.compiled_methods` compiles for each model.

Not used as it stands: ``rhs``, ``jacobian`` and ``w_matrix`` below are
placeholders. ``compiled_methods`` writes this file again, under a name of
its own per kernel, into a cache directory, imports it and binds them to the
model's kernels, so that numba caches the compiled steps on disk like the
kernels themselves. (A closure around the kernels, what this was, is compiled
again in every process: numba keys a captured dispatcher by a per-process
identity. That cost every node, command and Dask worker about 5 s at start.)

Each step returns the new state and whether it is physical
(:func:`~.model.is_physical` against the model's ``positive`` mask).
"""
from numba import njit
import numpy as np

from pneumatic_suspension.physics.model import is_physical
from pneumatic_suspension.physics.steppers import (
    ROS2_GAMMA, _block_factors, _block_solve, _lu_factor, _lu_factor_into, _lu_solve,
    _lu_solve_into, block_layout, difference_step, interpolate_inputs, interpolate_inputs_into)

#: The model's right-hand side ``rhs(t, x, inputs, parameters)``: bound by compiled_methods.
rhs = None
#: Its Jacobian kernel, or None: bound by compiled_methods.
jacobian = None
#: ROS2's W: w_matrix_by_model with a Jacobian kernel, else w_matrix_by_differences.
w_matrix = None
#: The model's right-hand side into arrays it is given, ``rhs_into(t, x, inputs, parameters,
#: scratch, out)``, or None: bound by compiled_methods.
rhs_into = None
#: Its Jacobian into arrays it is given, ``jacobian_into(t, x, inputs, parameters, columns,
#: out, floats, integers)``, or None: bound by compiled_methods.
jacobian_into = None
#: ros2_into's W: w_into_by_model with jacobian_into, else w_into_by_differences.
w_into = None


@njit(cache=True)
def w_matrix_by_differences(t, x, inputs, parameters, f0, gamma_h, colours, pattern, blocks,
                            columns, width):
    """``W = I - gamma h J`` with J by forward differences of ``rhs``, coloured columns,
    stored whole or by blocks (:func:`~.steppers.block_layout`)."""
    # The columns of one colour (column_colours) share no row: perturbed
    # together, one evaluation gives them all (the same numbers as one
    # column at a time, where the sparsity pattern holds).
    n = x.shape[0]
    w = np.zeros((n, width))
    for i in range(n):
        w[i, columns[i]] = 1.0
    deltas = np.empty(n)
    for j in range(n):
        deltas[j] = difference_step(x[j])
    for colour in range(colours.max() + 1):
        shifted = x.copy()
        for j in range(n):
            if colours[j] == colour:
                shifted[j] += deltas[j]
        change = rhs(t, shifted, inputs, parameters) - f0
        for j in range(n):
            if colours[j] == colour:
                scale = gamma_h / deltas[j]
                for i in range(n):
                    if pattern[i, j] and (blocks.shape[0] == 0 or blocks[i] == blocks[j]):
                        w[i, columns[j]] -= change[i] * scale
    return w


@njit(cache=True)
def w_matrix_by_model(t, x, inputs, parameters, f0, gamma_h, colours, pattern, blocks,
                      columns, width):
    """``W = I - gamma h J`` with the model's own Jacobian kernel, written in place."""
    n = x.shape[0]
    w = np.empty((n, width))
    jacobian(t, x, inputs, parameters, columns, w)
    for i in range(n):
        for c in range(width):
            w[i, c] *= -gamma_h
        w[i, columns[i]] += 1.0
    return w


@njit(cache=True)
def rk4(t, x, inputs, inputs_next, h, parameters, colours, pattern, blocks):
    """The classical explicit Runge-Kutta step (non-stiff models)."""
    u_mid = interpolate_inputs(inputs, inputs_next, h, 0.5 * h)
    k1 = rhs(t, x, inputs, parameters)
    k2 = rhs(t + 0.5 * h, x + 0.5 * h * k1, u_mid, parameters)
    k3 = rhs(t + 0.5 * h, x + 0.5 * h * k2, u_mid, parameters)
    k4 = rhs(t + h, x + h * k3, inputs_next, parameters)
    return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)


@njit(cache=True)
def ros2(t, x, inputs, inputs_next, h, parameters, colours, pattern, blocks):
    """The two-stage Rosenbrock step of Verwer et al. (module :mod:`.steppers`)."""
    # W k1 = f(t, x) + gamma h f_t
    # W k2 = f(t + h, x + h k1) - 2 k1 - gamma h f_t,   x' = x + h (3 k1 + k2) / 2
    # with W = I - gamma h J. The time derivative f_t (through the moving
    # bellow) keeps the method second order on stiff, driven modes;
    # without it they lag their forcing by O(h). J and f_t by forward
    # differences (or the model's own kernel): ROS2 is a W-method, second
    # order whatever its Jacobian.
    n = x.shape[0]
    gamma_h = ROS2_GAMMA * h
    f0 = rhs(t, x, inputs, parameters)
    delta_t = 1e-7 * h
    f_t = (rhs(t + delta_t, x, interpolate_inputs(inputs, inputs_next, h, delta_t),
               parameters) - f0) / delta_t
    if blocks.shape[0] == 0:                # one block: W whole
        columns = np.arange(n)
        w = w_matrix(t, x, inputs, parameters, f0, gamma_h, colours, pattern, blocks,
                     columns, n)
        pivots = _lu_factor(w)
        k1 = _lu_solve(w, pivots, f0 + gamma_h * f_t)
        f1 = rhs(t + h, x + h * k1, inputs_next, parameters)
        k2 = _lu_solve(w, pivots, f1 - 2.0 * k1 - gamma_h * f_t)
        return x + h * (1.5 * k1 + 0.5 * k2)
    # W's diagonal blocks only, each factorised alone: what joins them is left
    # out of W (the W-method's freedom), kept in f.
    order, starts, columns = block_layout(blocks)
    width = np.max(starts[1:] - starts[:-1])
    w = w_matrix(t, x, inputs, parameters, f0, gamma_h, colours, pattern, blocks,
                 columns, width)
    factors = _block_factors(w, order, starts)
    k1 = _block_solve(factors, f0 + gamma_h * f_t)
    f1 = rhs(t + h, x + h * k1, inputs_next, parameters)
    k2 = _block_solve(factors, f1 - 2.0 * k1 - gamma_h * f_t)
    return x + h * (1.5 * k1 + 0.5 * k2)


@njit(cache=True)
def step_rk4(t, x, inputs, inputs_next, h, parameters, positive, colours, pattern, blocks):
    """RK4's step, and whether its result is physical (one call from Python, not two)."""
    x_new = rk4(t, x, inputs, inputs_next, h, parameters, colours, pattern, blocks)
    return x_new, is_physical(x_new, positive)


@njit(cache=True)
def step_ros2(t, x, inputs, inputs_next, h, parameters, positive, colours, pattern, blocks):
    """ROS2's step, and whether its result is physical."""
    x_new = ros2(t, x, inputs, inputs_next, h, parameters, colours, pattern, blocks)
    return x_new, is_physical(x_new, positive)


@njit(cache=True, _nrt=False)
def w_into_by_differences(t, x, inputs, parameters, f0, gamma_h, colours, pattern, w, floats,
                          integers):
    """:func:`w_matrix_by_differences` (W whole) into ``w``, on work arrays; the same
    arithmetic in the same order."""
    n = x.shape[0]
    shifted, change, deltas, scratch = floats[:n], floats[n:2 * n], floats[2 * n:3 * n], \
        floats[3 * n:]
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


@njit(cache=True, _nrt=False)
def w_into_by_model(t, x, inputs, parameters, f0, gamma_h, colours, pattern, w, floats,
                    integers):
    """:func:`w_matrix_by_model` (W whole) into ``w``, on work arrays."""
    n = x.shape[0]
    columns = integers[:n]
    for i in range(n):
        columns[i] = i
    jacobian_into(t, x, inputs, parameters, columns, w, floats, integers[n:])
    for i in range(n):
        for c in range(n):
            w[i, c] *= -gamma_h
        w[i, i] += 1.0


@njit(cache=True, _nrt=False)
def ros2_into(t, x, inputs, inputs_next, h, parameters, positive, colours, pattern, floats,
              integers, out):
    """:func:`ros2` with W whole, into ``out``, on the work arrays ``floats`` and
    ``integers`` (sizes: :func:`~.steppers.ros2_work_sizes`); returns whether ``out`` is
    physical.

    The same arithmetic in the same order, so the same numbers bit for bit; but it
    allocates nothing and counts no references (module :mod:`._jit`), which was most
    of what the batch's step cost.
    """
    n, m = x.shape[0], inputs.shape[0]
    f0, f_t, shifted, k1, k2 = (floats[0:n], floats[n:2 * n], floats[2 * n:3 * n],
                                floats[3 * n:4 * n], floats[4 * n:5 * n])
    u_mid = floats[5 * n:5 * n + m]
    w = floats[5 * n + m:5 * n + m + n * n].reshape((n, n))
    rest = floats[5 * n + m + n * n:]           # the right-hand side's and W's scratch
    pivots, nonzero = integers[0:n], integers[n:2 * n]
    gamma_h = ROS2_GAMMA * h
    rhs_into(t, x, inputs, parameters, rest, f0)
    delta_t = 1e-7 * h
    interpolate_inputs_into(inputs, inputs_next, h, delta_t, u_mid)
    rhs_into(t + delta_t, x, u_mid, parameters, rest, f_t)
    for i in range(n):
        f_t[i] = (f_t[i] - f0[i]) / delta_t
    w_into(t, x, inputs, parameters, f0, gamma_h, colours, pattern, w, rest, integers[2 * n:])
    _lu_factor_into(w, pivots, nonzero)
    for i in range(n):
        shifted[i] = f0[i] + gamma_h * f_t[i]
    _lu_solve_into(w, pivots, shifted, k1)
    for i in range(n):
        shifted[i] = x[i] + h * k1[i]
    rhs_into(t + h, shifted, inputs_next, parameters, rest, k2)
    for i in range(n):
        shifted[i] = k2[i] - 2.0 * k1[i] - gamma_h * f_t[i]
    _lu_solve_into(w, pivots, shifted, k2)
    for i in range(n):
        out[i] = x[i] + h * (1.5 * k1[i] + 0.5 * k2[i])
    return is_physical(out, positive)
