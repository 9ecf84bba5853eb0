"""A second FMU, as a user's multibody side would be one: a sine crushing and its rate.

Built with PythonFMU by test_fmu.py, then coupled to the suite's FMU by a
co-simulation master (libcosim). Its outputs are right from the start of
the initialisation, where a master reads them to set the connected inputs.
"""
import math

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class SineSource(Fmi2Slave):
    """``z = amplitude_m sin(2 pi frequency_Hz t)`` [m] and ``z_dot`` [m/s]."""

    author = 'pneumatic_suspension tests'
    description = 'A sine crushing and its rate'

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.amplitude_m, self.frequency_Hz = 0.02, 5.0
        self.z = self.z_dot = 0.0
        for name in ('amplitude_m', 'frequency_Hz'):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                        variability=Fmi2Variability.tunable))
        for name in ('z', 'z_dot'):
            self.register_variable(Real(name, causality=Fmi2Causality.output))
        self._at(0.0)

    def _at(self, t: float) -> None:
        omega = 2.0 * math.pi * self.frequency_Hz
        self.z = self.amplitude_m * math.sin(omega * t)
        self.z_dot = self.amplitude_m * omega * math.cos(omega * t)

    def enter_initialization_mode(self):
        self._at(0.0)

    def exit_initialization_mode(self):
        self._at(0.0)           # the parameters as the master set them

    def do_step(self, current_time, step_size):
        self._at(current_time + step_size)
        return True
