"""Frequency characterisation: a grid of excitations and configurations, as test benches report.

A sweep is a grid over the excitation frequency, its amplitude and any
configuration keys (``pipe.diameter_m = 0.012, 0.018, 0.025``), for one or
several of the paper's models. Each point is the airspring driven by
``z = A sin(2 pi f t)`` for some cycles; its last cycle gives the dynamic
stiffness and the loss angle (the first harmonic of the force over the
crushing, :func:`~.simulation.first_harmonic_ratio`), the force amplitude,
the peak pressures and flow, and the force-displacement loop.

The points of one model and one frequency share a duration and a step:
they are stepped together (:class:`~.physics.batch.BatchStepper`, both
cores), each with its own configuration and amplitude. The last cycle is
sampled at :data:`LOOP_SAMPLES` points for the outputs.
"""
from dataclasses import dataclass, field
import itertools
import math
from typing import Callable, Optional, Sequence

import numpy as np

from .config import build_model, validate
from .physics.batch import BatchStepper
from .simulation import first_harmonic_ratio

#: Points of the last cycle at which the outputs are computed (the loop and its harmonic),
#: evenly; a period is a whole multiple of them in steps.
LOOP_SAMPLES = 200
#: Steps of a group's motion given to its batch in one call (its states kept meanwhile:
#: 8 bytes x states x points a step, 8 MB for 200 Table 1 airsprings).
CHUNK_STEPS = 1000


@dataclass(frozen=True)
class SweepPoint:
    """One point of the grid: a model, an excitation, the varied keys' values."""

    model: str
    frequency_Hz: float
    amplitude_m: float
    values: tuple = ()          # (key, value) of every varied key


@dataclass
class PointResult:
    """A point's last cycle: the table's row and the loop."""

    point: SweepPoint
    row: dict
    crushing_m: np.ndarray = field(repr=False)
    force_N: np.ndarray = field(repr=False)


def grid(models: Sequence[str], frequencies: Sequence[float], amplitudes: Sequence[float],
         varied: Optional[dict] = None) -> list:
    """Every combination, models outermost: a list of :class:`SweepPoint`."""
    varied = varied or {}
    keys = list(varied)
    combinations = list(itertools.product(*(varied[k] for k in keys))) or [()]
    return [SweepPoint(model, float(f), float(a), tuple(zip(keys, values)))
            for model in models for f in frequencies for a in amplitudes
            for values in combinations]


def steps_per_period(frequency_Hz: float, step_s: float) -> int:
    """Steps a period at ``frequency_Hz``: a multiple of :data:`LOOP_SAMPLES`, none longer
    than ``step_s`` [s].

    >>> steps_per_period(0.3, 1e-3), steps_per_period(10.0, 1e-3), steps_per_period(200.0, 1e-3)
    (3400, 200, 200)
    """
    return LOOP_SAMPLES * max(math.ceil(1.0 / (frequency_Hz * step_s * LOOP_SAMPLES) - 1e-9), 1)


def _groups(points: Sequence[SweepPoint]) -> dict:
    """The points of one model and one frequency, which step together."""
    groups = {}
    for index, point in enumerate(points):
        groups.setdefault((point.model, point.frequency_Hz), []).append(index)
    return groups


def run_sweep(raw: dict, points: Sequence[SweepPoint], cycles: int, step_s: float,
              overrides: Optional[dict] = None,
              progress: Optional[Callable[[float], None]] = None, client=None) -> list:
    """Every point's :class:`PointResult`, in the order of ``points``.

    ``raw`` is the configuration (Table 1 style) and ``overrides`` its flat
    changes common to every point (``{'pipe.length_m': 2.0}``); each point's
    values change them further. With a Dask ``client``
    (``distributed.Client``), each group of points (one model, one
    frequency) is a task on its cluster; the numbers are the same.
    """
    results = [None] * len(points)
    groups = _groups(points)
    total_steps = sum(cycles * steps_per_period(f, step_s) for _, f in groups)
    done = 0

    def collect(indices, group_results):
        nonlocal done
        for i, result in zip(indices, group_results):
            results[i] = result
        done += cycles * steps_per_period(points[indices[0]].frequency_Hz, step_s)
        if progress:
            progress(done / total_steps)

    if client is None:
        for indices in groups.values():
            collect(indices, group_results(raw, overrides, [points[i] for i in indices],
                                           cycles, step_s))
        return results
    from distributed import as_completed
    futures = {client.submit(_group_on_worker, raw, overrides, [points[i] for i in indices],
                             cycles, step_s, pure=False): indices
               for indices in groups.values()}
    for future in as_completed(futures):
        collect(futures[future], future.result())
    return results


def group_results(raw: dict, overrides: Optional[dict], points: Sequence[SweepPoint],
                  cycles: int, step_s: float) -> list:
    """The results of points of one model and one frequency (a task of the sweep)."""
    models = [build_model(validate(raw, {**(overrides or {}), 'model': p.model,
                                         **dict(p.values)})) for p in points]
    return _run_group(models, points, cycles, step_s)


def _group_on_worker(raw: dict, overrides: Optional[dict], points: Sequence[SweepPoint],
                     cycles: int, step_s: float) -> list:
    """:func:`group_results` as a Dask task: on one numba thread, the cluster's workers being
    the parallelism. (Measured here: two workers each spreading their batch over the
    machine's two cores ran a warm 200-point sweep in 16.5 s, on one thread each in 1.2.)"""
    import numba
    numba.set_num_threads(1)          # this task's thread only
    return group_results(raw, overrides, points, cycles, step_s)


def _run_group(models, points, cycles: int, step_s: float) -> list:
    """Points of one frequency stepped together; their last cycles sampled and summarised.

    The motion is computed for every step at once, and goes to the batch
    :data:`CHUNK_STEPS` steps at a time, each chunk one compiled call
    (:meth:`~.physics.batch.BatchStepper.run`, the same steps as one call a step, bit
    for bit): a call a step, and the motion computed a sample and a point at a time,
    cost more in Python than the steps themselves (measured, the 200-point sweep of
    ``bench/bench_scale.py``: 1.6 -> 0.47 s; numpy's sine for math's, the same table to
    the last digit here, on 400 points of two models).
    """
    frequency = points[0].frequency_Hz
    per_period = steps_per_period(frequency, step_s)
    h = 1.0 / (frequency * per_period)
    amplitudes = np.array([p.amplitude_m for p in points])
    omega = 2.0 * math.pi * frequency

    def motion(times):
        """``(z, z_dot)`` of every point at each of ``times`` [s]: times x points x 2."""
        phase = omega * np.asarray(times, dtype=float)[:, None]
        return np.stack([amplitudes * np.sin(phase), amplitudes * omega * np.cos(phase)],
                        axis=-1)

    batch = BatchStepper(models)
    total = cycles * per_period
    last_cycle = total - per_period
    every = per_period // LOOP_SAMPLES
    sampled = range(last_cycle, total + 1, every)     # the steps after which it is sampled
    samples = []                                     # (t, states) over the last cycle
    for start in range(0, total, CHUNK_STEPS):
        stop = min(start + CHUNK_STEPS, total)
        history = batch.run(h, motion(np.arange(start, stop + 1) * h))  # after start + 1 ...
        samples += [(k * h, history[k - start - 1].copy()) for k in sampled
                    if start < k <= stop]
    times = np.array([t for t, _ in samples])
    inputs = motion(times)                           # sample x point x (z, z_dot)
    return [_summary(model, point, times, [states[i] for _, states in samples], inputs[:, i],
                     1.0 / frequency, h)
            for i, (model, point) in enumerate(zip(models, points))]


def _summary(model, point: SweepPoint, times: np.ndarray, states: list, inputs: np.ndarray,
             period_s: float, step_s: float) -> PointResult:
    """A point's row and loop from its states at the sample ``times`` [s] over its last
    cycle and its motion then (``inputs``: sample x (z [m], z_dot [m/s]))."""
    outputs = [model.outputs(t, x, u) for t, x, u in zip(times, states, inputs)]
    crushing = inputs[:, 0]
    force = np.array([out['bellow_force_N'] for out in outputs])
    stiffness, loss_angle = first_harmonic_ratio(times, crushing, force, period_s)
    flow_key = next((k for k in outputs[0] if k.endswith('mass_flow_kg_s')), None)
    row = {'model': point.model, 'frequency_Hz': point.frequency_Hz,
           'amplitude_m': point.amplitude_m, **dict(point.values),
           'dynamic_stiffness_N_m': stiffness, 'loss_angle_deg': loss_angle,
           'force_amplitude_N': float(0.5 * np.ptp(force)),
           'p_bellow_max_Pa': float(max(out['bellow_pressure_Pa'] for out in outputs)),
           'p_tank_max_Pa': (float(max(out['tank_pressure_Pa'] for out in outputs))
                             if 'tank_pressure_Pa' in outputs[0] else None),
           'peak_mass_flow_kg_s': (float(max(abs(out[flow_key]) for out in outputs))
                                   if flow_key else None),
           'step_s': step_s}
    return PointResult(point, row, crushing, force)


def static_stiffness_limits(c: dict) -> tuple:
    """``(low, high)`` [N/m]: ``n p A_e dV_b/dz / (V_b + V_t)`` and ``n p A_e dV_b/dz / V_b``.

    The small-amplitude stiffness of the airspring with the tank fully
    connected (slow excitation) and cut off (fast), ``n = gamma`` for
    adiabatic chambers; ``c`` is a validated configuration (:func:`validate`).
    """
    gamma = c['gas.gamma']
    p0 = c['initial_pressure_Pa']
    a_e, gradient = c['bellow.effective_area_m2'], c['bellow.volume_gradient_m2']
    v_b, v_t = c['bellow.volume_m3'], c['tank.volume_m3']
    product = gamma * p0 * a_e * gradient
    return product / (v_b + v_t), product / v_b
