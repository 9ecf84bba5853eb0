"""Imposed bellow crushing signals, each with its exact rate.

A signal is a callable ``signal(t) -> (z, z_dot)``: crushing [m] (positive =
compression) and crushing rate [m/s] at time ``t`` [s]. The rate is the
analytic derivative, never a finite difference, so that the bellow's
``p dV/dt`` work is exact.
"""
from dataclasses import dataclass
import math


@dataclass(frozen=True)
class Sine:
    """``z(t) = offset + amplitude sin(2 pi f t + phase)``.

    Parameters
    ----------
    amplitude_m : float
        Semi-amplitude, [m] (the paper: 0.02).
    frequency_Hz : float
        [Hz], > 0.
    offset_m : float
        [m]
    phase_rad : float
        [rad]

    Examples
    --------
    >>> z, z_dot = Sine(0.02, 1.0)(0.0)
    >>> z, round(z_dot, 6)
    (0.0, 0.125664)
    """

    amplitude_m: float = 0.02
    frequency_Hz: float = 1.0
    offset_m: float = 0.0
    phase_rad: float = 0.0

    def __post_init__(self):
        if not self.frequency_Hz > 0.0:
            raise ValueError(f'frequency_Hz={self.frequency_Hz!r}: must be > 0')

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_Hz

    def __call__(self, t: float) -> tuple[float, float]:
        omega = 2.0 * math.pi * self.frequency_Hz
        angle = omega * t + self.phase_rad
        return (self.offset_m + self.amplitude_m * math.sin(angle),
                self.amplitude_m * omega * math.cos(angle))
