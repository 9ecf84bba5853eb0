"""Driving a model from timestamped displacement samples: the pneumatic-model node without ROS.

Two ways to follow the samples, as the node offers them:

* **timer mode** (:meth:`RealTimeAirspring.set_input` then
  :meth:`~RealTimeAirspring.advance_to`): the node's timer asks to reach the
  clock's time; the integrator takes as many whole fixed steps as fit, so no
  simulated time is lost when a tick comes late, and counts the ticks that
  needed more than one step (overruns). Between samples the latest one is
  extrapolated by its rate, ``z + z_dot (t - t_s)``, for at most
  ``hold_horizon_s``, then held.
* **lockstep** (:meth:`~RealTimeAirspring.lockstep`): each sample advances the
  model exactly to its stamp, the motion interpolated (cubic Hermite) between
  the previous sample and this one, in equal steps no longer than the fixed
  step. The outputs depend on the samples only, never on the wall clock.
  The first sample puts the model at rest at its stamp and position.
"""
import math

import numpy as np

from .physics.model import Model
from .physics.steppers import FixedStepStepper, interpolate_inputs


class RealTimeAirspring:
    """A one-bellow model, its fixed-step stepper and the latest input sample.

    Parameters
    ----------
    model : Model
    step_s : float
        Fixed integration step, [s] (the node's 1/rate).
    t0 : float
        Time of the initial rest state, [s].
    hold_horizon_s : float
        How long after its stamp a sample is extrapolated by its rate, [s].
    """

    def __init__(self, model: Model, step_s: float, t0: float = 0.0, hold_horizon_s: float = 0.1):
        if not step_s > 0.0:
            raise ValueError(f'step_s={step_s!r}: must be > 0')
        self.model = model
        self.step_s = step_s
        self.hold_horizon_s = hold_horizon_s
        self.overruns = 0
        self.restart(t0)
        self.started = False   # no sample yet

    @property
    def t(self) -> float:
        """Simulation time of the state, [s]."""
        return self.stepper.t

    @property
    def steps(self) -> int:
        return self.stepper.steps

    def restart(self, t: float, z: float = 0.0, z_dot: float = 0.0) -> None:
        """Rest state at time ``t`` [s] with the bellow at ``z`` [m]."""
        inputs = (z, z_dot)
        self.stepper = FixedStepStepper(self.model, self.model.initial_state(inputs), t0=t)
        self._sample = (t, z, z_dot)
        self.started = True

    def set_input(self, t: float, z: float, z_dot: float) -> None:
        """The latest displacement sample: stamp [s], crushing [m], rate [m/s].

        The first sample, if it comes before any tick, puts the model at rest
        at its stamp and position.
        """
        if not self.started:
            self.restart(t, z, z_dot)
            return
        self._sample = (t, z, z_dot)

    def motion(self, t: float) -> tuple:
        """``(z, z_dot)`` at ``t`` [s] by the hold of the latest sample."""
        t_s, z, z_dot = self._sample
        elapsed = min(max(t - t_s, 0.0), self.hold_horizon_s)
        if t - t_s > self.hold_horizon_s:
            return z + z_dot * elapsed, 0.0
        return z + z_dot * elapsed, z_dot

    def advance_to(self, t: float) -> int:
        """Whole steps up to ``t`` [s] (timer mode); returns how many were taken."""
        n = int(math.floor((t - self.t) / self.step_s + 1e-9))
        for _ in range(n):
            start = self.t
            self.stepper.advance(self.step_s, self.motion(start), self.motion(start + self.step_s))
        if n > 1:
            self.overruns += 1
        return n

    def lockstep(self, t: float, z: float, z_dot: float) -> int:
        """Advance exactly to the sample's stamp ``t`` [s]; returns the number of steps."""
        if not self.started:
            self.set_input(t, z, z_dot)
            return 0
        previous = np.array(self.motion(self.t))
        span = t - self.t
        if span <= 0.0:
            self.set_input(t, z, z_dot)
            return 0
        current = np.array([z, z_dot])
        n = max(int(math.ceil(span / self.step_s - 1e-9)), 1)
        h = span / n
        start_time = self.t
        for k in range(n):
            begin = interpolate_inputs(previous, current, span, k * h)
            end = interpolate_inputs(previous, current, span, (k + 1) * h) if k < n - 1 else current
            self.stepper.advance(h, begin, end)
        # Land on the stamp exactly, free of the round-off of n additions.
        self.stepper.t = start_time + span
        self.set_input(t, z, z_dot)
        return n

    def outputs(self) -> dict:
        """The model's outputs at the state's time, with the input that produced them."""
        return self.model.outputs(self.t, self.stepper.x, self.motion(self.t))
