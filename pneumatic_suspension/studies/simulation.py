"""Offline runs: a model driven by an excitation, by the fixed-step stepper or the reference path.

The same stepper the ROS node uses advances the model here; each step is
given the excitation at both of its ends (cubic Hermite inputs), as in
lockstep co-simulation. ``method='reference'`` integrates with
``solve_ivp`` at tight tolerance instead, on the same output times.
"""
from dataclasses import dataclass, field
import math
import time
from typing import Callable, Optional

import numpy as np

from ..physics.model import InputError, Model, StateError
from ..physics.numerics.steppers import (METHODS as STEPPER_METHODS, FixedStepStepper,
                                         solve_reference)
from ..realtime.monitoring import ThermalRunawayMonitor

#: Integration choices of :func:`simulate`.
METHODS = ('auto',) + STEPPER_METHODS + ('reference',)


@dataclass
class SimulationResult:
    """Time series of one model under one excitation.

    Attributes
    ----------
    model : str
    method : str
        The integration method actually used.
    step_s : float
        Output interval, and the fixed step of the stepper, [s].
    time_s, crushing_m, crushing_rate_m_s : numpy.ndarray
        The output times [s] and the first airspring's motion [m, m/s].
    outputs : dict of numpy.ndarray
        Every output of the model at every output time (a one-airspring
        model's include :data:`SUSPENSION_OUTPUTS`).
    wall_time_s : float
        Wall-clock time of the integration alone, [s].
    """

    model: str
    method: str
    step_s: float
    time_s: np.ndarray
    crushing_m: np.ndarray
    crushing_rate_m_s: np.ndarray
    outputs: dict = field(default_factory=dict)
    wall_time_s: float = math.nan
    #: Every input pair ``(z, z_dot)`` of every airspring at every output time [m, m/s].
    inputs: Optional[np.ndarray] = None

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return float(self.time_s[-1] - self.time_s[0]) / self.wall_time_s

    def thermal_warning(self) -> Optional[str]:
        """The first runaway warning of :class:`ThermalRunawayMonitor` over the run, or None."""
        monitor = ThermalRunawayMonitor()
        bellow, tank = self.outputs['bellow_temperature_K'], self.outputs['tank_temperature_K']
        for k, t in enumerate(self.time_s):
            warning = monitor.update(float(t), {'bellow': bellow[k], 'tank': tank[k]})
            if warning:
                return f'{self.model} at {t:.1f} s: {warning}'
        return None

    def last_cycle(self, period_s: float) -> np.ndarray:
        """Boolean mask of the samples in the last excitation period."""
        return self.time_s >= self.time_s[-1] - period_s * (1.0 - 1e-9)

    def summary(self, period_s: float) -> dict:
        """The last excitation cycle in numbers (the ``--summary-json`` entries).

        ``pressure_ratio_min`` is the smallest ratio of the lower to the
        higher chamber pressure; ``dynamic_stiffness_N_m`` and
        ``loss_angle_deg`` are the modulus and argument of the first
        harmonic of the force over that of the crushing.
        ``None`` stands for what the run does not define (the stiffness of a
        motion without a first harmonic, the temperature of no sample), so
        that the summary is valid JSON.
        """
        return _finite_or_none(self._summary_values(period_s))

    def _summary_values(self, period_s: float) -> dict:
        mask = self.last_cycle(period_s)
        out = {name: values[mask] for name, values in self.outputs.items()}
        p_b, p_t = out['bellow_pressure_Pa'], out['tank_pressure_Pa']
        force = out['bellow_force_N']
        stiffness, loss_angle = first_harmonic_ratio(
            self.time_s[mask], self.crushing_m[mask], force, period_s)
        return {
            'pressure_ratio_min': float(np.min(np.minimum(p_b, p_t) / np.maximum(p_b, p_t))),
            'mach_exit_max': float(np.max(out['pipe_exit_mach'])),
            'mass_flow_abs_max_kg_s': float(np.max(np.abs(out['pipe_mass_flow_kg_s']))),
            'p_bellow_min_Pa': float(np.min(p_b)),
            'p_bellow_max_Pa': float(np.max(p_b)),
            'p_tank_min_Pa': float(np.min(p_t)),
            'p_tank_max_Pa': float(np.max(p_t)),
            'force_amplitude_N': float(0.5 * (np.max(force) - np.min(force))),
            'force_mean_N': float(np.mean(force)),
            'dynamic_stiffness_N_m': stiffness,
            'loss_angle_deg': loss_angle,
            'bellow_temperature_max_K': float(np.max(out['bellow_temperature_K'])),
            'thermal_runaway': self.thermal_warning(),
            'method': self.method,
            'step_s': self.step_s,
            'real_time_factor': self.real_time_factor,
        }


#: Air at DIN 1343's normal conditions, 0 degC and 101.325 kPa [kg/m^3]: a normal litre
#: of air is 1.2923 g (p / (R T) with R = 287.058 J/(kg K)).
NORMAL_AIR_DENSITY = 101325.0 / (287.058 * 273.15)


def _finite_or_none(values: dict) -> dict:
    return {name: None if isinstance(value, float) and not math.isfinite(value) else value
            for name, value in values.items()}


def circuit_summary(result: SimulationResult, vehicle, period_s: float) -> dict:
    """A circuit's last cycle per airspring, and the air it drew and vented over the run.

    ``vehicle`` is a :class:`~pneumatic_suspension.configuration.VehicleCircuit`.
    ``mass_balance_error_kg`` is the change of the air in the chambers minus
    what the supplies gave plus what went to the atmosphere: zero but for
    round-off.
    """
    mask = result.last_cycle(period_s)
    out = result.outputs
    airsprings = {}
    for k, (name, bellow) in enumerate(vehicle.bellows.items()):
        force = out[f'{bellow.name}_force_N'][mask]
        pressure = out[f'{bellow.name}_pressure_Pa'][mask]
        stiffness, loss_angle = first_harmonic_ratio(
            result.time_s[mask], result.inputs[mask, 2 * k], force, period_s)
        airsprings[name] = _finite_or_none({
            'force_amplitude_N': float(0.5 * np.ptp(force)),
            'force_mean_N': float(np.mean(force)),
            'p_bellow_min_Pa': float(np.min(pressure)),
            'p_bellow_max_Pa': float(np.max(pressure)),
            'dynamic_stiffness_N_m': stiffness, 'loss_angle_deg': loss_angle,
            'bellow_temperature_max_K': float(np.max(out[f'{bellow.name}_temperature_K']))})
    drawn = 0.0 - sum(float(out[f'{name}_net_inflow_kg'][-1]) for name in vehicle.supplies)
    vented = sum(float(out[f'{name}_net_inflow_kg'][-1]) for name in vehicle.atmospheres)
    masses = [values for name, values in out.items() if name.endswith('_mass_kg')]
    change = float(sum(m[-1] - m[0] for m in masses))
    return {'airsprings': airsprings, 'air_drawn_kg': drawn, 'air_vented_kg': vented,
            'air_drawn_normal_litres': drawn / NORMAL_AIR_DENSITY * 1e3,
            'air_vented_normal_litres': vented / NORMAL_AIR_DENSITY * 1e3,
            'mass_balance_error_kg': change - drawn + vented, 'method': result.method,
            'step_s': result.step_s, 'real_time_factor': result.real_time_factor}


def first_harmonic_ratio(time_s, crushing_m, force_N, period_s) -> tuple[float, float]:
    """``(|F1/z1|, arg(F1/z1))`` in [N/m] and [deg] over one period sampled uniformly."""
    # Drop the duplicated end point of a closed period before the projection.
    if len(time_s) > 1 and time_s[-1] - time_s[0] >= period_s * (1.0 - 1e-9):
        time_s, crushing_m, force_N = time_s[:-1], crushing_m[:-1], force_N[:-1]
    phasor = np.exp(-2j * np.pi * time_s / period_s)
    z1 = np.sum(crushing_m * phasor)
    f1 = np.sum(force_N * phasor)
    with np.errstate(all='ignore'):    # a motion without a first harmonic has no ratio
        ratio = f1 / z1 if abs(z1) > 0.0 else complex(math.nan, math.nan)
    if not np.isfinite(ratio):
        return math.nan, math.nan
    return float(abs(ratio)), float(np.degrees(np.angle(ratio)))


def check_motion(model: Model, time_s: np.ndarray, motion: list) -> None:
    """Raise :class:`InputError` at the first sample of ``motion`` the model does not accept."""
    values = np.asarray(motion, dtype=float).reshape(len(motion), -1)
    accepted = np.all(np.isfinite(values), axis=1)
    for k, (low, high) in enumerate(model.crushing_ranges):
        accepted &= (values[:, 2 * k] >= low) & (values[:, 2 * k] <= high)
    if not np.all(accepted):
        first = int(np.argmin(accepted))
        raise InputError(f'{model.name} at t = {time_s[first]:.6f} s: '
                         f'{model.input_problem(motion[first])}')


def simulate(model: Model, signal: Callable[[float], tuple], duration_s: float,
             step_s: float = 1e-3, method: str = 'auto',
             progress: Optional[Callable[[float], None]] = None) -> SimulationResult:
    """Drive ``model`` by ``signal(t) -> (z, z_dot)`` for ``duration_s`` [s].

    Parameters
    ----------
    model : Model
    signal : callable
        The imposed crushing [m] and its rate [m/s].
    duration_s : float
        [s], > 0.
    step_s : float
        Fixed step and output interval, [s], > 0.
    method : str
        One of :data:`METHODS`.
    progress : callable, optional
        Called with the completed fraction (0 to 1) from time to time.
    """
    if method not in METHODS:
        raise ValueError(f'method {method!r}: choose one of {", ".join(METHODS)}')
    if not (duration_s > 0.0 and step_s > 0.0):
        raise ValueError(f'duration {duration_s!r} s and step {step_s!r} s must be > 0')
    n = int(round(duration_s / step_s))
    time_s = np.arange(n + 1) * step_s
    motion = [signal(float(t)) for t in time_s]
    check_motion(model, time_s, motion)
    x0 = model.initial_state(motion[0])
    # The stepper compiles when it is built: outside the timed integration.
    stepper = None if method == 'reference' else FixedStepStepper(model, x0, method=method)
    started = time.perf_counter()
    if stepper is None:
        states = solve_reference(model, signal, time_s, x0).tolist()
        used = 'reference'
    else:
        used = stepper.method
        states = [list(x0)]
        report_every = max(n // 20, 1)
        if progress is not None:
            progress(0.0)
        for k in range(n):
            states.append(stepper.advance(step_s, motion[k], motion[k + 1]))
            if progress is not None and (k + 1) % report_every == 0:
                progress((k + 1) / n)
    wall = time.perf_counter() - started
    columns = {}
    for k, (t, x, u) in enumerate(zip(time_s, states, motion)):
        values = model.outputs(float(t), x, u)
        problem = model.state_problem(x) or model.output_problem(values)
        if problem is not None:     # the reference path, which no check steps
            raise StateError(f'{model.name} ({used}) at t = {t:.6f} s: {problem}')
        for name, value in values.items():
            columns.setdefault(name, np.empty(n + 1))[k] = value
    inputs = np.asarray(motion, dtype=float).reshape(n + 1, -1)
    return SimulationResult(model.name, used, step_s, time_s, inputs[:, 0].copy(),
                            inputs[:, 1].copy(), columns, wall, inputs)
