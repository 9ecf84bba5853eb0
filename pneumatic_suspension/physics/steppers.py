"""Two ways to integrate the same right-hand side.

* :class:`FixedStepStepper` -- for real time: one call, one step of fixed
  size, with the inputs of that step. By default the L-stable two-stage
  Rosenbrock method ROS2 of Verwer et al. (1999), second order whatever the
  Jacobian approximation (a W-method): stiff models are the rule here (the
  algebraic pipes' pressure equalisation near rest, the air column's
  damping in short pipes, both far faster than a real-time step). The
  Jacobian is the model's ``jacobian_factors`` where it has them, else
  finite differences of ``rhs``. Classical explicit Runge-Kutta (RK4) is
  there for non-stiff configurations.
* :func:`solve_reference` -- the reference path through
  :func:`scipy.integrate.solve_ivp` (LSODA) at tight tolerance, for validation.

Neither knows which model it steps. The imposed motion inside a step is
interpolated from the inputs given: a first-order hold ``z + z_dot tau``
from the inputs at the start of the step or, when the inputs at its end are
given too (offline runs, lockstep co-simulation), the cubic Hermite
interpolant of both, exact for the position and rate at both ends.

References: J. G. Verwer, E. J. Spee, J. G. Blom, W. Hundsdorfer, "A
second-order Rosenbrock method applied to photochemical dispersion
problems", SIAM J. Sci. Comput. 20(4), 1999.
"""
import math
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from .model import Model

METHODS = ('rk4', 'ros2')

_ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


def interpolate_inputs(inputs: Sequence[float], inputs_next: Optional[Sequence[float]],
                       dt: float, tau: float) -> list[float]:
    """The ``(z, z_dot)`` pairs at ``tau`` [s] into a step of ``dt`` [s].

    Without ``inputs_next`` a first-order hold; with it, the cubic Hermite
    interpolant of position and rate at both ends.
    """
    out = []
    if inputs_next is None:
        for k in range(0, len(inputs), 2):
            out += [inputs[k] + inputs[k + 1] * tau, inputs[k + 1]]
        return out
    u = tau / dt
    h00, h10 = (1 + 2 * u) * (1 - u) ** 2, u * (1 - u) ** 2
    h01, h11 = u * u * (3 - 2 * u), u * u * (u - 1)
    # Derivatives of the basis with respect to tau.
    d00, d10 = 6 * u * (u - 1) / dt, (1 - u) * (1 - 3 * u)
    d01, d11 = -d00, u * (3 * u - 2)
    for k in range(0, len(inputs), 2):
        z0, v0, z1, v1 = inputs[k], inputs[k + 1], inputs_next[k], inputs_next[k + 1]
        out += [h00 * z0 + h10 * dt * v0 + h01 * z1 + h11 * dt * v1,
                d00 * z0 + d10 * v0 + d01 * z1 + d11 * v1]
    return out


class FixedStepStepper:
    """Advance a model with fixed steps, holding its state between calls.

    Parameters
    ----------
    model : Model
    x0 : sequence of float, optional
        Initial state; the model's rest state by default.
    t0 : float
        Initial time, [s].
    method : str
        ``'rk4'``, ``'ros2'`` or ``'auto'`` (ROS2 for stiff models, RK4 otherwise).

    Examples
    --------
    >>> from pneumatic_suspension.config import load_model
    >>> stepper = FixedStepStepper(load_model(model='fanno_differential'))
    >>> for _ in range(10):
    ...     x = stepper.step(1e-3, 0.01, 0.0)
    >>> round(stepper.t, 6)
    0.01
    """

    def __init__(self, model: Model, x0: Optional[Sequence[float]] = None, t0: float = 0.0,
                 method: str = 'auto'):
        if method == 'auto':
            method = 'ros2' if model.stiff else 'rk4'
        if method not in METHODS:
            raise ValueError(f'method {method!r}: choose one of {", ".join(METHODS)} or auto')
        self.model = model
        self.method = method
        self.t = float(t0)
        self.x = list(model.initial_state() if x0 is None else x0)
        self.steps = 0
        self._advance = self._rk4 if method == 'rk4' else self._ros2

    def step(self, dt: float, z: float, z_dot: float, z_next: Optional[float] = None,
             z_dot_next: Optional[float] = None) -> list[float]:
        """One step of ``dt`` [s] of a single-bellow model driven by crushing ``z`` [m], rate ``z_dot`` [m/s].

        ``z_next``, ``z_dot_next``: the motion at the end of the step, if known.
        """
        inputs_next = None if z_next is None else (z_next, z_dot_next)
        return self.advance(dt, (z, z_dot), inputs_next)

    def advance(self, dt: float, inputs: Sequence[float],
                inputs_next: Optional[Sequence[float]] = None) -> list[float]:
        """One step of ``dt`` [s] with the input pairs of every bellow; returns the new state."""
        if not dt > 0.0:
            raise ValueError(f'step dt={dt!r} s must be > 0')
        self.x = self._advance(dt, inputs, inputs_next)
        self.t += dt
        self.steps += 1
        return self.x

    def _rk4(self, h, inputs, inputs_next):
        f, t, x = self.model.rhs, self.t, self.x
        u_mid = interpolate_inputs(inputs, inputs_next, h, 0.5 * h)
        u_end = interpolate_inputs(inputs, inputs_next, h, h)
        k1 = f(t, x, inputs)
        k2 = f(t + 0.5 * h, [a + 0.5 * h * b for a, b in zip(x, k1)], u_mid)
        k3 = f(t + 0.5 * h, [a + 0.5 * h * b for a, b in zip(x, k2)], u_mid)
        k4 = f(t + h, [a + h * b for a, b in zip(x, k3)], u_end)
        h6 = h / 6.0
        return [a + h6 * (b + 2.0 * (c + d) + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]

    def _ros2(self, h, inputs, inputs_next):
        """ROS2 for ``x' = f(t, x)`` with ``W = I - gamma h J``:

        ``W k1 = f(t, x) + gamma h f_t``,
        ``W k2 = f(t + h, x + h k1) - 2 k1 - gamma h f_t``,
        ``x' = x + h (3 k1 + k2) / 2``.

        The time derivative ``f_t`` (here: through the moving bellow) keeps
        the method second order on stiff, driven problems; without it the
        stiff modes lag their forcing by O(h). A model that offers
        ``jacobian_factors`` (the stiff part of ``J`` as a few rank-one
        terms) is solved in O(n) by the Woodbury identity; any other by a
        dense finite-difference Jacobian.
        """
        f, t, x = self.model.rhs, self.t, self.x
        f0 = f(t, x, inputs)
        gamma_h = _ROS2_GAMMA * h
        delta = 1e-7 * h
        f_delta = f(t + delta, x, interpolate_inputs(inputs, inputs_next, h, delta))
        forcing = [gamma_h * (a - b) / delta for a, b in zip(f_delta, f0)]   # gamma h f_t
        factors = getattr(self.model, 'jacobian_factors', None)
        if factors is not None:
            solve = _low_rank_solver(factors(t, x, inputs), gamma_h)
        else:
            lu = _lu_factor(_shifted_jacobian(f, t, x, inputs, f0, gamma_h))
            solve = lambda b: _lu_solve(lu, b)  # noqa: E731
        k1 = solve([a + b for a, b in zip(f0, forcing)])
        f1 = f(t + h, [a + h * b for a, b in zip(x, k1)],
               interpolate_inputs(inputs, inputs_next, h, h))
        k2 = solve([a - 2.0 * b - c for a, b, c in zip(f1, k1, forcing)])
        return [a + h * (1.5 * b + 0.5 * c) for a, b, c in zip(x, k1, k2)]


def _low_rank_solver(factors, gamma_h):
    """Solve ``(I - gamma h sum_k u_k v_k^T) y = b`` by the Woodbury identity.

    ``y = b + gamma h U S^-1 V^T b`` with the small ``S = I - gamma h V^T U``.
    """
    if not factors:
        return lambda b: list(b)
    if len(factors) == 1:  # Sherman-Morrison, the single-pipe case
        u, v = factors[0]
        denominator = 1.0 - gamma_h * sum(a * b for a, b in zip(v, u))

        def solve_rank_one(b):
            scale = gamma_h * sum(a * c for a, c in zip(v, b)) / denominator
            return [c + scale * a for a, c in zip(u, b)]
        return solve_rank_one
    m = len(factors)
    small = [[(1.0 if i == j else 0.0) - gamma_h * sum(
        a * b for a, b in zip(factors[i][1], factors[j][0])) for j in range(m)] for i in range(m)]
    lu = _lu_factor(small)

    def solve(b):
        weights = _lu_solve(lu, [sum(a * c for a, c in zip(v, b)) for _, v in factors])
        y = list(b)
        for (u, _), weight in zip(factors, weights):
            scale = gamma_h * weight
            for i, a in enumerate(u):
                y[i] += scale * a
        return y
    return solve


def _shifted_jacobian(f, t, x, inputs, f0, gamma_h):
    """``W = I - gamma h J`` with ``J`` by forward differences, as a list of rows."""
    n = len(x)
    w = [[0.0] * n for _ in range(n)]
    for j in range(n):
        delta = 1e-7 * max(abs(x[j]), 1e-6)
        xj = list(x)
        xj[j] += delta
        fj = f(t, xj, inputs)
        scale = gamma_h / delta
        for i in range(n):
            w[i][j] = -scale * (fj[i] - f0[i])
        w[j][j] += 1.0
    return w


def _lu_factor(a):
    """In-place LU with partial pivoting of a small dense matrix (lists): ``(lu, pivots)``."""
    n = len(a)
    pivots = list(range(n))
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(a[i][k]))
        if a[p][k] == 0.0:
            raise ZeroDivisionError('singular iteration matrix')
        if p != k:
            a[k], a[p] = a[p], a[k]
            pivots[k], pivots[p] = pivots[p], pivots[k]
        pivot_row = a[k]
        inv = 1.0 / pivot_row[k]
        for i in range(k + 1, n):
            row = a[i]
            factor = row[k] * inv
            if factor != 0.0:
                row[k] = factor
                for j in range(k + 1, n):
                    row[j] -= factor * pivot_row[j]
    return a, pivots


def _lu_solve(factored, b):
    """Solve with the output of :func:`_lu_factor`."""
    lu, pivots = factored
    n = len(lu)
    y = [b[p] for p in pivots]
    for i in range(n):
        row = lu[i]
        y[i] -= sum(row[j] * y[j] for j in range(i))
    for i in range(n - 1, -1, -1):
        row = lu[i]
        y[i] = (y[i] - sum(row[j] * y[j] for j in range(i + 1, n))) / row[i]
    return y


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

    def fun(t, x):
        return model.rhs(t, x.tolist(), motion(t))

    # LSODA switches between Adams and BDF as the stiffness comes and goes
    # (near every flow reversal): at rtol 1e-10 it agrees with Radau to 2e-9
    # at a tenth of the cost, where DOP853 drifts by 1e-7 on the algebraic pipes.
    result = solve_ivp(fun, (t_eval[0], t_eval[-1]), x0, method='LSODA', t_eval=t_eval,
                       rtol=rtol, atol=atol)
    if not result.success:
        raise RuntimeError(f'reference integration of {model.name} failed: {result.message}')
    return result.y.T
