"""The interface every model offers to the steppers, the nodes and the tests.

A model is a pure ODE ``dx/dt = rhs(t, x, inputs)``, compiled (``kernel``):

* ``x`` is a flat array of floats whose meaning ``state_names`` gives;
* ``inputs`` is the imposed motion, a flat sequence ``(z, z_dot)`` per
  bellow: crushing [m] (positive = compression) and crushing rate [m/s];
* ``outputs(t, x, inputs)`` returns named physical quantities, each name
  ending with its unit (``bellow_pressure_Pa``, ``bellow_force_N``, ...).

``stiff`` tells the fixed-step stepper whether an explicit method may be
unstable at real-time steps (see :mod:`pneumatic_suspension.physics.steppers`).
Every model here is, for some valid configurations (short pipes, small
volumes, laminar equalisation near rest), so it defaults to true.
"""
from abc import ABC, abstractmethod
from typing import Sequence

import numpy as np

#: Output names shared by all single-airspring models (bellow-pipe-tank).
SUSPENSION_OUTPUTS = (
    'bellow_pressure_Pa', 'tank_pressure_Pa', 'bellow_temperature_K', 'tank_temperature_K',
    'pipe_mass_flow_kg_s', 'pipe_exit_mach', 'bellow_force_N',
)


class Model(ABC):
    """Base class of all models: a state, a right-hand side and outputs."""

    #: The model's name as configurations spell it.
    name: str = ''
    #: Whether the dynamics can be too stiff for an explicit real-time step.
    stiff: bool = True

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state components, each with its unit."""

    @abstractmethod
    def initial_state(self, inputs: Sequence[float] = (0.0, 0.0)) -> list[float]:
        """The state at rest for the bellow position of ``inputs``.

        Every chamber holds the configured initial pressure and temperature.
        """

    #: The compiled right-hand side ``kernel(t, x, inputs, parameters)`` (module _jit),
    #: arrays in and out; the steppers call it directly.
    kernel = None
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

    def check_state(self, x: Sequence[float]) -> None:
        """Raise :class:`StateError` if ``x`` is not physical (NaN, negative mass, ...)."""
        for name, value in zip(self.state_names, x):
            if value != value:  # NaN
                raise StateError(f'{self.name}: state {name} is NaN')


class StateError(ArithmeticError):
    """The integration left the physical domain (NaN, non-positive mass or temperature)."""
