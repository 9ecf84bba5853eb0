"""The interface every model offers to the steppers, the nodes and the tests.

A model is a pure ODE ``dx/dt = rhs(t, x, inputs)``, compiled (``kernel``):

* ``x`` is a flat array of floats whose meaning ``state_names`` gives;
* ``inputs`` is the imposed motion, a flat sequence ``(z, z_dot)`` per
  bellow: crushing [m] (positive = compression) and crushing rate [m/s];
* ``outputs(t, x, inputs)`` returns named physical quantities, each name
  ending with its unit (``bellow_pressure_Pa``, ``bellow_force_N``, ...).

``stiff`` tells the fixed-step stepper whether an explicit method may be
unstable at real-time steps (see :mod:`pneumatic_suspension.physics.numerics.steppers`).
Every model here is, for some valid configurations (short pipes, small
volumes, laminar equalisation near rest), so it defaults to true.

The model also knows where it is valid, as ``scipy.integrate`` checks its
``y0``: :attr:`Model.crushing_ranges` bounds the inputs (the bellow's volume
ends somewhere), :meth:`Model.state_problem` and :meth:`Model.output_problem`
say what is wrong with a state or its outputs (non-finite, a non-positive
mass, temperature or pressure), or None. The steppers and the node check
every step with them, so nothing non-physical is ever published.
"""
from abc import ABC, abstractmethod
import math
from typing import Optional, Sequence

import numpy as np

from ._jit import kernel

#: Output names shared by all single-airspring models (bellow-pipe-tank).
SUSPENSION_OUTPUTS = (
    'bellow_pressure_Pa', 'tank_pressure_Pa', 'bellow_temperature_K', 'tank_temperature_K',
    'pipe_mass_flow_kg_s', 'pipe_exit_mach', 'bellow_force_N',
)

#: Outputs whose names end so are absolute quantities: they must stay > 0.
POSITIVE_OUTPUT_UNITS = ('_pressure_Pa', '_temperature_K', '_mass_kg')


@kernel(inline=True)
def is_physical(x, positive):
    """Whether every component of ``x`` is finite and those marked in ``positive`` are > 0.

    Examples
    --------
    >>> is_physical(np.array([1.0, -2.0]), np.array([True, False]))
    True
    >>> is_physical(np.array([1.0, np.nan]), np.array([True, False]))
    False
    """
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]) or (positive[i] and x[i] <= 0.0):
            return False
    return True


class Model(ABC):
    """Base class of all models: a state, a right-hand side, outputs, and where they are valid."""

    #: The model's name as configurations spell it.
    name: str = ''
    #: Whether the dynamics can be too stiff for an explicit real-time step.
    stiff: bool = True

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components, each with its unit."""

    @property
    def positive_states(self) -> np.ndarray:
        """Which state components must stay > 0 (masses, temperatures): booleans."""
        return np.array([name.endswith(('_mass_kg', '_temperature_K'))
                         for name in self.state_names])

    @property
    def jacobian_sparsity(self) -> np.ndarray:
        """``pattern[i, j]``: whether ``dx_i/dt`` may depend on ``x_j`` (booleans, n x n).

        Dense unless a model knows better (a circuit: each chamber only sees
        the chambers its connectors join); the stepper's finite-difference
        Jacobian perturbs the columns that share no row together.
        """
        n = len(self.state_names)
        return np.ones((n, n), dtype=np.bool_)

    @property
    def jacobian_blocks(self) -> np.ndarray:
        """Per state, the diagonal block of ROS2's W it belongs to, or an empty array: one.

        States of different blocks are factorised apart: W keeps only its
        diagonal blocks (ROS2 is a W-method, second order whatever its W);
        a model that knows it is several loosely joined systems (a train's
        cars) says so here.
        """
        return np.zeros(0, dtype=np.int64)

    @abstractmethod
    def initial_state(self, inputs: Sequence[float] = (0.0, 0.0)) -> list[float]:
        """The state at rest for the bellow position of ``inputs``.

        Every chamber holds the configured initial pressure and temperature.
        """

    #: The compiled right-hand side ``kernel(t, x, inputs, parameters)`` (module _jit),
    #: arrays in and out: RK4, the reference solver and :meth:`rhs` call it.
    kernel = None
    #: The same into ``out``, ``kernel_into(t, x, inputs, parameters, scratch, out)``, with
    #: :attr:`scratch_size` floats of ``scratch``, allocating nothing
    #: (``@kernel(nrt=False)``): ROS2's step calls it (without it, a copy of
    #: :attr:`kernel`'s result).
    kernel_into = None
    #: Floats of scratch :attr:`kernel_into` needs.
    scratch_size: int = 0
    #: Optionally, ``jacobian_into(t, x, inputs, parameters, columns, out, floats,
    #: integers)``: ``d(dx_i/dt)/dx_j`` into ``out[i, columns[j]]`` (n x n with ``columns =
    #: arange(n)``; by :attr:`jacobian_blocks`, n x the largest block,
    #: :func:`~.steppers.block_layout`), on work arrays of :meth:`jacobian_work`'s sizes,
    #: allocating nothing: cheaper than finite differences of the whole right-hand side.
    jacobian_into = None

    def jacobian_work(self, width: int) -> tuple[int, int]:
        """``(floats, integers)``: the work :attr:`jacobian_into` needs for a Jacobian stored
        ``width`` columns wide."""
        return 0, 0

    #: The model's data for :attr:`kernel`: a tuple of arrays.
    parameters: tuple = ()
    #: Number of input floats: ``(z, z_dot)`` per bellow.
    input_size: int = 2

    def rhs(self, t: float, x: Sequence[float], inputs: Sequence[float]) -> np.ndarray:
        """``dx/dt`` at time ``t`` [s], state ``x`` and inputs ``(z, z_dot, ...)``."""
        return self.kernel(t, np.asarray(x, dtype=float), np.asarray(inputs, dtype=float),
                           self.parameters)

    @abstractmethod
    def outputs(self, t: float, x: Sequence[float], inputs: Sequence[float]) -> dict[str, float]:
        """Named physical outputs, SI, the unit at the end of each name."""

    # -- where the model is valid --------------------------------------------
    @property
    def crushing_ranges(self) -> tuple:
        """Per bellow, the crushing ``(lowest, highest)`` [m] inside which the model is valid."""
        return ((-math.inf, math.inf),) * (self.input_size // 2)

    @property
    def input_names(self) -> tuple:
        """Per input pair, what it moves (a circuit's bellows), or ``''`` (the one bellow)."""
        return ('',) * (self.input_size // 2)

    def input_problem(self, inputs: Sequence[float],
                      max_rate_m_s: float = math.inf) -> Optional[str]:
        """What is wrong with ``inputs`` (non-finite, crushing out of range, a crushing rate
        beyond ``max_rate_m_s`` [m/s]), or None."""
        if len(inputs) != self.input_size:
            return (f'{len(inputs)} inputs, expected {self.input_size} '
                    '(crushing and rate per bellow)')
        values = inputs.tolist() if isinstance(inputs, np.ndarray) else [float(v) for v in inputs]
        for k, (low, high) in enumerate(self.crushing_ranges):
            z, z_dot = values[2 * k], values[2 * k + 1]
            if not (math.isfinite(z) and math.isfinite(z_dot)):
                problem = f'crushing {z!r} m, rate {z_dot!r} m/s: expected finite numbers'
            elif not low <= z <= high:
                problem = (f'crushing {z:.6g} m: outside the range [{low:.6g}, {high:.6g}] m '
                           f'where the {self.name} model is valid')
            elif abs(z_dot) > max_rate_m_s:
                problem = (f'crushing rate {z_dot:.6g} m/s: beyond {max_rate_m_s:g} m/s, faster '
                           'than any bellow moves (mm/s for m/s?)')
            else:
                continue
            name = self.input_names[k]
            return f'{name}: {problem}' if name else problem
        return None

    def check_inputs(self, inputs: Sequence[float]) -> None:
        """Raise :class:`InputError` if ``inputs`` are outside the model's range."""
        problem = self.input_problem(inputs)
        if problem is not None:
            raise InputError(f'{self.name}: {problem}')

    def state_problem(self, x: Sequence[float]) -> Optional[str]:
        """What is not physical in ``x`` (NaN, inf, a non-positive mass or temperature), or None."""
        x = np.asarray(x, dtype=float)
        if x.shape != (len(self.state_names),):
            return f'{x.shape[0]} state values, expected {len(self.state_names)}'
        positive = self.positive_states
        if is_physical(x, positive):
            return None
        for name, value, must_be_positive in zip(self.state_names, x, positive):
            if not math.isfinite(value) or (must_be_positive and value <= 0.0):
                return f'state {name} = {value!r}'
        return None     # pragma: no cover -- is_physical and the loop agree

    def check_state(self, x: Sequence[float]) -> None:
        """Raise :class:`StateError` if ``x`` is not physical."""
        problem = self.state_problem(x)
        if problem is not None:
            raise StateError(f'{self.name}: {problem}')

    @staticmethod
    def output_problem(outputs: dict) -> Optional[str]:
        """What is wrong with a set of outputs (non-finite; a pressure, temperature or mass <= 0)."""
        for name, value in outputs.items():
            if not math.isfinite(value):
                return f'output {name} = {value!r}'
            if name.endswith(POSITIVE_OUTPUT_UNITS) and value <= 0.0:
                return f'output {name} = {value!r}, expected > 0'
        return None


class InputError(ValueError):
    """An input is not a number, or the crushing is outside the model's valid range."""


class StateError(ArithmeticError):
    """The integration left the physical domain (NaN, non-positive mass or temperature)."""
