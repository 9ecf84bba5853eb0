"""Frequency characterisation: a grid of excitations and configurations, as test benches report.

A sweep is a grid over the excitation frequency, its amplitude and any
configuration keys (``pipe.diameter_m = 0.012, 0.018, 0.025``), for one or
several of the paper's models, or for named airsprings of a circuit (a car:
``1L`` driven, the others held or driven in proportion). Each point is the
airspring driven by ``z = A sin(2 pi f t)`` until it reaches its periodic
steady state (:class:`Settling`: its last two cycles agree); its last cycle
gives the dynamic stiffness and the loss angle (the first harmonic of the
force over the crushing, :func:`~.simulation.first_harmonic_ratio`), the force
amplitude, the peak pressures and flow, and the force-displacement loop.

The points of one model and one frequency share a step: they are stepped
together (:class:`~.physics.batch.BatchStepper`, both cores), each with its
own configuration and amplitude, a point leaving the batch as it settles. The
last cycle is sampled at :data:`LOOP_SAMPLES` points for the outputs.
"""
from dataclasses import dataclass, field
import itertools
import math
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from ..configuration import build_model, validate
from ..physics.numerics.batch import BatchStepper
from .simulation import first_harmonic_ratio

#: Points of the last cycle at which the outputs are computed (the loop and its harmonic),
#: evenly; a period is a whole multiple of them in steps.
LOOP_SAMPLES = 200
#: Of those, every CHECK_STRIDE-th gives the first harmonic that decides whether a cycle
#: agrees with the one before (20 a cycle: exact for the harmonics below the 19th; the
#: outputs of every sample, at every cycle, cost twenty times the steps at 10 Hz).
CHECK_STRIDE = 10
#: Steps of a group's motion given to its batch in one call (its states kept meanwhile:
#: 8 bytes x states x points a step, 8 MB for 200 Table 1 airsprings).
CHUNK_STEPS = 1000
#: The model name of a circuit's points (their airspring says which).
CIRCUIT = 'circuit'


@dataclass(frozen=True)
class Settling:
    """How long a point is driven: at least ``min_cycles`` periods, then until its last two
    cycles agree, ``max_cycles`` at most.

    Two cycles agree when their first harmonics ``H = F1 / z1`` (stiffness and loss angle
    together) differ by at most ``tolerance`` of ``|H|``: 1e-3 is 0.1 % of the stiffness
    and 0.06 deg of the loss angle. A point that reaches ``max_cycles`` first is reported
    from its last cycle, as not settled.
    """

    min_cycles: int = 5
    max_cycles: int = 50
    tolerance: float = 1e-3

    def __post_init__(self):
        if not 2 <= self.min_cycles <= self.max_cycles:
            raise ValueError(f'min_cycles {self.min_cycles}, max_cycles {self.max_cycles}: '
                             'expected 2 <= min_cycles <= max_cycles')
        if not self.tolerance >= 0.0:
            raise ValueError(f'tolerance {self.tolerance!r}: expected >= 0')

    @classmethod
    def fixed(cls, cycles: int, tolerance: float = 1e-3) -> 'Settling':
        """Exactly ``cycles`` periods (whether the last two agree is still reported)."""
        return cls(cycles, cycles, tolerance)


def _settling(cycles) -> Settling:
    """A :class:`Settling`, or an int: that many cycles exactly."""
    return cycles if isinstance(cycles, Settling) else Settling.fixed(int(cycles))


@dataclass(frozen=True)
class SweepPoint:
    """One point of the grid: a model, an excitation, the varied keys' values; in a
    circuit, the airspring characterised."""

    model: str
    frequency_Hz: float
    amplitude_m: float
    values: tuple = ()          # (key, value) of every varied key
    airspring: str = ''         # a circuit's airspring (model: CIRCUIT)


@dataclass
class PointResult:
    """A point's last cycle: the table's row and the loop."""

    point: SweepPoint
    row: dict
    crushing_m: np.ndarray = field(repr=False)
    force_N: np.ndarray = field(repr=False)


@dataclass(frozen=True)
class Probe:
    """What a point drives and reads of its model: per input pair the sine's factor, which
    pair is the characterised airspring's, and the names of its outputs (None: the model
    has none)."""

    gains: tuple
    pair: int = 0
    force: str = 'bellow_force_N'
    bellow_pressure: str = 'bellow_pressure_Pa'
    tank_pressure: Optional[str] = 'tank_pressure_Pa'
    mass_flow: Optional[str] = None


def grid(models: Sequence[str], frequencies: Sequence[float], amplitudes: Sequence[float],
         varied: Optional[dict] = None, airsprings: Sequence[str] = ('',)) -> list:
    """Every combination, models (or a circuit's airsprings) outermost: a list of
    :class:`SweepPoint`."""
    varied = varied or {}
    keys = list(varied)
    combinations = list(itertools.product(*(varied[k] for k in keys))) or [()]
    return [SweepPoint(model, float(f), float(a), tuple(zip(keys, values)), airspring)
            for model in models for airspring in airsprings for f in frequencies
            for a in amplitudes for values in combinations]


def steps_per_period(frequency_Hz: float, step_s: float) -> int:
    """Steps a period at ``frequency_Hz``: a multiple of :data:`LOOP_SAMPLES`, none longer
    than ``step_s`` [s].

    >>> steps_per_period(0.3, 1e-3), steps_per_period(10.0, 1e-3), steps_per_period(200.0, 1e-3)
    (3400, 200, 200)
    """
    return LOOP_SAMPLES * max(math.ceil(1.0 / (frequency_Hz * step_s * LOOP_SAMPLES) - 1e-9), 1)


def _groups(points: Sequence[SweepPoint]) -> dict:
    """The points of one model and one frequency, which step together (a circuit's
    airsprings too: one circuit, other inputs)."""
    groups = {}
    for index, point in enumerate(points):
        groups.setdefault((point.model, point.frequency_Hz), []).append(index)
    return groups


def run_sweep(raw: dict, points: Sequence[SweepPoint], cycles, step_s: float,
              overrides: Optional[dict] = None,
              progress: Optional[Callable[[float], None]] = None, client=None,
              gains: Optional[Mapping[str, float]] = None) -> list:
    """Every point's :class:`PointResult`, in the order of ``points``.

    ``raw`` is the configuration (Table 1 style, or a circuit's) and ``overrides``
    its flat changes common to every point (``{'pipe.length_m': 2.0}``); each
    point's values change them further. ``cycles`` is a :class:`Settling` or a
    number of cycles. In a circuit, ``gains`` drives other airsprings by name
    with that factor on the characterised one's sine (the rest held at rest).
    With a Dask ``client`` (``distributed.Client``), each group of points (one
    model, one frequency) is a task on its cluster; the numbers are the same.
    """
    settling = _settling(cycles)
    task = (raw, overrides, settling, step_s, dict(gains or {}))
    results = [None] * len(points)
    groups = _groups(points)
    # Progress counts every group's least work; a group that cycles longer adds its own.
    total = sum(settling.min_cycles * steps_per_period(f, step_s) for _, f in groups)
    done = 0

    def collect(indices, group_results):
        nonlocal done, total
        for i, result in zip(indices, group_results):
            results[i] = result
        steps = steps_per_period(points[indices[0]].frequency_Hz, step_s)
        total += (max(r.row['cycles'] for r in group_results) - settling.min_cycles) * steps
        done += max(r.row['cycles'] for r in group_results) * steps
        if progress:
            progress(done / total)

    if client is None:
        for indices in groups.values():
            collect(indices, group_results([points[i] for i in indices], *task))
        return results
    from distributed import as_completed
    futures = {client.submit(_group_on_worker, [points[i] for i in indices], *task,
                             pure=False): indices
               for indices in groups.values()}
    for future in as_completed(futures):
        collect(futures[future], future.result())
    return results


def group_results(points: Sequence[SweepPoint], raw: dict, overrides: Optional[dict],
                  settling: Settling, step_s: float, gains: Mapping[str, float]) -> list:
    """The results of points of one model and one frequency (a task of the sweep)."""
    if points[0].model == CIRCUIT:
        models, probes = _circuit_subjects(raw, points, gains)
    else:
        models = [build_model(validate(raw, {**(overrides or {}), 'model': p.model,
                                             **dict(p.values)})) for p in points]
        probes = [_airspring_probe(model) for model in models]
    return _run_group(models, probes, points, settling, step_s)


def _group_on_worker(*task) -> list:
    """:func:`group_results` as a Dask task: on one numba thread, the cluster's workers being
    the parallelism. (Measured here: two workers each spreading their batch over the
    machine's two cores ran a warm 200-point sweep in 16.5 s, on one thread each in 1.2.)"""
    import numba
    numba.set_num_threads(1)          # this task's thread only
    return group_results(*task)


def _airspring_probe(model) -> Probe:
    """The one airspring of a Table 1 model: its outputs by their own names."""
    x = model.initial_state((0.0, 0.0))
    names = model.outputs(0.0, x, np.zeros(model.input_size))
    flow = next((k for k in names if k.endswith('mass_flow_kg_s')), None)
    return Probe((1.0,), tank_pressure='tank_pressure_Pa' if 'tank_pressure_Pa' in names
                 else None, mass_flow=flow)


def _circuit_subjects(raw: dict, points: Sequence[SweepPoint], gains: Mapping[str, float]):
    """One circuit for every point, and each point's probe of its airspring."""
    from ..configuration import build_circuit, circuit_section
    vehicle = build_circuit(circuit_section(raw))
    return [vehicle.circuit] * len(points), [circuit_probe(vehicle, p.airspring, gains)
                                             for p in points]


def circuit_probe(vehicle, airspring: str, gains: Mapping[str, float]) -> Probe:
    """``airspring`` of a :class:`~..configuration.VehicleCircuit` driven by the sine, the
    airsprings of ``gains`` by that factor on it, the others held; its bellow's force and
    pressure, and those of its reservoir and damping path if it has one
    (:func:`~..configuration.damping_path`)."""
    from ..configuration import damping_path
    factors = [1.0 if name == airspring else float(gains.get(name, 0.0))
               for name in vehicle.airspring_names]
    bellow = vehicle.bellows[airspring]
    path = damping_path(vehicle, airspring)
    tank, flow = ((f'{path[1].name}_pressure_Pa', f'{path[0].name}_mass_flow_kg_s') if path
                  else (None, None))
    return Probe(tuple(factors), vehicle.airspring_names.index(airspring),
                 f'{bellow.name}_force_N', f'{bellow.name}_pressure_Pa', tank, flow)


def _run_group(models, probes, points, settling: Settling, step_s: float) -> list:
    """Points of one frequency stepped together, cycle by cycle, each until it settles;
    its last cycle sampled and summarised.

    The motion is computed for every step of a cycle at once, and goes to the batch
    :data:`CHUNK_STEPS` steps at a time, each chunk one compiled call
    (:meth:`~.physics.batch.BatchStepper.run`, the same steps as one call a step, bit
    for bit): a call a step, and the motion computed a sample and a point at a time,
    cost more in Python than the steps themselves (measured, the 200-point sweep of
    ``bench/bench_scale.py``: 1.6 -> 0.47 s). A settled point leaves the batch: the
    others go on from their states, as they would have (each instance's steps are its
    own), so a point's numbers do not depend on the points beside it.
    """
    frequency = points[0].frequency_Hz
    per_period = steps_per_period(frequency, step_s)
    h = 1.0 / (frequency * per_period)
    every = per_period // LOOP_SAMPLES
    omega = 2.0 * math.pi * frequency
    # Per point and input pair, the sine's amplitude [m].
    amplitudes = np.array([p.amplitude_m * np.array(probe.gains)
                           for p, probe in zip(points, probes)])

    def motion(times, which):
        """The inputs of points ``which`` at ``times`` [s]: times x points x (z, z_dot) per
        pair."""
        phase = omega * np.asarray(times, dtype=float)[:, None, None]
        both = np.stack([amplitudes[which] * np.sin(phase),
                         amplitudes[which] * omega * np.cos(phase)], axis=-1)
        return both.reshape(len(times), len(which), -1)

    results = [None] * len(points)
    previous = {}                                    # point -> last cycle's harmonic
    active = list(range(len(points)))
    batch = BatchStepper(models)
    cycle = 0
    while active:
        cycle += 1
        times, states = _one_cycle(batch, cycle, per_period, every, h,
                                   lambda t: motion(t, active))
        inputs = motion(times, active)
        leaving = []
        for j, i in enumerate(active):
            if cycle < settling.min_cycles - 1:
                continue
            harmonic = _harmonic(models[i], probes[i], times[:-1:CHECK_STRIDE],
                                 states[:-1:CHECK_STRIDE, j], inputs[:-1:CHECK_STRIDE, j],
                                 1.0 / frequency)
            change = (abs(harmonic - previous[i]) / abs(harmonic) if i in previous
                      else math.inf)
            previous[i] = harmonic
            settled = change <= settling.tolerance
            if cycle >= settling.min_cycles and (settled or cycle >= settling.max_cycles):
                results[i] = _summary(models[i], probes[i], points[i], times, states[:, j],
                                      inputs[:, j], 1.0 / frequency, h)
                results[i].row.update(cycles=cycle, settled=bool(settled),
                                      cycle_change=float(change))
                leaving.append(j)
        if leaving:
            kept = [j for j in range(len(active)) if j not in leaving]
            active = [active[j] for j in kept]
            if active:
                batch = BatchStepper([models[i] for i in active], states=batch.states[kept],
                                     t0=batch.t)
    return results


def _one_cycle(batch: BatchStepper, cycle: int, per_period: int, every: int, h: float,
               motion) -> tuple:
    """Cycle number ``cycle`` (from 1) of the batch: its sample times [s], and the states at
    them (samples x instances x states), the cycle's start and end included."""
    first, last = (cycle - 1) * per_period, cycle * per_period
    sampled = range(first, last + 1, every)          # the steps after which it is sampled
    samples = [batch.states.copy()]                  # the state after step `first`
    for start in range(first, last, CHUNK_STEPS):
        stop = min(start + CHUNK_STEPS, last)
        history = batch.run(h, motion(np.arange(start, stop + 1) * h))  # after start + 1 ...
        samples += [history[k - start - 1].copy() for k in sampled if start < k <= stop]
    return np.array(sampled) * h, np.array(samples)


def _harmonic(model, probe: Probe, times, states, inputs, period_s: float) -> complex:
    """``F1 / z1`` of the probed airspring over the samples of one cycle (uniform, the end
    left out), as a complex number [N/m]."""
    force = [model.outputs(t, x, u)[probe.force] for t, x, u in zip(times, states, inputs)]
    stiffness, angle = first_harmonic_ratio(times, inputs[:, 2 * probe.pair], np.array(force),
                                            period_s)
    return stiffness * complex(math.cos(math.radians(angle)), math.sin(math.radians(angle)))


def _summary(model, probe: Probe, point: SweepPoint, times: np.ndarray, states, inputs,
             period_s: float, step_s: float) -> PointResult:
    """A point's row and loop from its states at the sample ``times`` [s] over its last
    cycle and its motion then (``inputs``: sample x (z [m], z_dot [m/s]) per pair)."""
    outputs = [model.outputs(t, x, u) for t, x, u in zip(times, states, inputs)]
    crushing = inputs[:, 2 * probe.pair]
    force = np.array([out[probe.force] for out in outputs])
    stiffness, loss_angle = first_harmonic_ratio(times, crushing, force, period_s)

    def largest(name, magnitude=False):
        if name is None:
            return None
        return float(max(abs(out[name]) if magnitude else out[name] for out in outputs))

    row = {'model': point.model, **({'airspring': point.airspring} if point.airspring else {}),
           'frequency_Hz': point.frequency_Hz, 'amplitude_m': point.amplitude_m,
           **dict(point.values),
           'dynamic_stiffness_N_m': stiffness, 'loss_angle_deg': loss_angle,
           'force_amplitude_N': float(0.5 * np.ptp(force)),
           'p_bellow_max_Pa': largest(probe.bellow_pressure),
           'p_tank_max_Pa': largest(probe.tank_pressure),
           'peak_mass_flow_kg_s': largest(probe.mass_flow, magnitude=True),
           'step_s': step_s}
    return PointResult(point, row, crushing, force)


def unsettled(results: Sequence[PointResult]) -> list:
    """The results whose last two cycles did not agree within the tolerance."""
    return [r for r in results if not r.row['settled']]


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
