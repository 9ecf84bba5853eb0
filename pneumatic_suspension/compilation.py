"""Compilation before the first sample: the real-time loop's compiled paths, run once.

numba compiles a kernel at its first call and caches it on disk
(:mod:`.physics._jit`). Where the cache is empty (a fresh clone, a new
``NUMBA_CACHE_DIR``) a model's kernels take 10-20 s to compile. Inside a
node's first callback that would stall the co-simulation: a wall-clock
paced excitation would be over before the model answered its first sample.
So every node and command that steps a model first runs every compiled path
of the real-time loop on a throw-away copy (:func:`exercise`), before it
subscribes or starts its clock, and :func:`announced` says so when that
takes long. ``pneumatic-suspension compile`` does the same for the shipped
configurations, so that a fresh machine's first run finds the cache warm
(``make`` runs it).
"""
from contextlib import contextmanager
import threading
import time
from typing import Callable, Optional

import numpy as np

from .physics.model import Model
from .realtime.model import RealTimeModel

#: How long a compilation may take before it is announced [s].
ANNOUNCE_AFTER_S = 1.0


def exercise(model: Model, step_s: float,
             outputs: Optional[Callable[[RealTimeModel], object]] = None) -> None:
    """Run every compiled path of :class:`~.realtime.RealTimeModel` once, on a copy of ``model``.

    The stepper compiles its step when it is built; then a lockstep sample
    interpolated over three steps (Hermite), a timer-mode advance with its
    prediction, and the outputs (``outputs(realtime)``, the node's own way of
    computing them; default :meth:`~.realtime.RealTimeModel.checked_outputs`).
    The bellows stay at rest, where every model is valid. ``model`` itself is
    not stepped: the copy has a state of its own.
    """
    realtime = RealTimeModel(model, step_s)
    ranges = np.array(model.crushing_ranges, dtype=float).reshape(-1, 2)
    rest = np.clip(0.0, ranges[:, 0], ranges[:, 1])
    still = np.zeros(len(ranges))
    realtime.lockstep(0.0, rest, still)
    realtime.lockstep(2.5 * step_s, rest, still)
    realtime.set_input(3.0 * step_s, rest, still)
    realtime.advance_to(5.0 * step_s)
    (outputs or RealTimeModel.checked_outputs)(realtime)


@contextmanager
def announced(say: Callable[[str], None], what: str, after_s: float = ANNOUNCE_AFTER_S):
    """Say ``what`` if the block is still running after ``after_s`` [s], then how long it took.

    For a compilation that takes 10-20 s on a machine's first start and
    milliseconds after: silent when it is quick, a line before and a line
    after when it is not (``say`` is called from a timer thread for the
    first).
    """
    start = time.monotonic()
    timer = threading.Timer(after_s, say, [
        f'{what}: a first start on this machine (numba compiles the kernels and caches them '
        'for the next start)...'])
    timer.daemon = True
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        elapsed = time.monotonic() - start
        if elapsed >= after_s:
            say(f'{what}: done in {elapsed:.1f} s')


def shipped_models():
    """``(label, model)`` of every model the shipped configurations make: Table 1 with each
    of the six models, the car and the train (what the demo, the nodes and the examples
    run), and the car with Fanno algebraic pipes, the one circuit ``ride --models all``
    would otherwise compile in its run (its other pipe models and the monolithic ones
    share these kernels: measured, a cold cache's first ride compiled only it, 3 s)."""
    from .configuration import build_circuit, circuit_section, with_pipe_model
    from .configuration import MODEL_NAMES, find_config_file, load_model, read_config
    for name in MODEL_NAMES:
        yield f'paper_table1.yaml, {name}', load_model(model=name)
    for file in ('car.yaml', 'train.yaml'):
        yield file, build_circuit(circuit_section(read_config(find_config_file(file)))).circuit
    car = circuit_section(read_config(find_config_file('car.yaml')))
    yield ('car.yaml, fanno_algebraic pipes',
           build_circuit(with_pipe_model(car, 'fanno_algebraic')).circuit)


def _every_output(realtime: RealTimeModel) -> None:
    """The outputs by name (offline runs), and a circuit's as arrays, checked as its node
    checks them (its message at every step), and its bellows' forces alone (a ride's)."""
    realtime.checked_outputs()
    model = realtime.model
    if hasattr(model, 'state_arrays'):
        model.arrays_problem(model.state_arrays(realtime.t, realtime.stepper.x, realtime.inputs))
        model.bellow_forces(realtime.stepper.x, realtime.inputs)


def compile_models(models, step_s: float = 1e-3, say: Callable[[str], None] = print) -> float:
    """Compile ``(label, model)`` pairs into numba's cache (:func:`exercise`); returns the
    seconds taken. Says each model and its time."""
    start = time.monotonic()
    for label, model in models:
        began = time.monotonic()
        exercise(model, step_s, _every_output)
        say(f'  {label}: {time.monotonic() - began:.1f} s')
    return time.monotonic() - start


def compile_rides(step_s: float = 1e-3, say: Callable[[str], None] = print) -> float:
    """Compile the ride's loop (:mod:`.vehicle.fused`) of the shipped vehicle with each
    model ``ride`` runs into numba's cache: a ride of some fifty steps each (one loop
    for the circuit's pipe models of each state size, one per monolithic model); returns
    the seconds taken. Says each model and its time."""
    from .configuration import circuit_section, find_config_file, read_config
    from .vehicle.configuration import load_vehicle
    from .vehicle.ride import RIDE_MODELS, coach_reach, link_of, ride
    from .vehicle.track import ERRI_LOW, Layout, Segment, Track, generate_irregularities
    vehicle = load_vehicle(find_config_file('vehicle.yaml'))
    raw = circuit_section(read_config(vehicle.circuit_path))
    speed_m_s = 20.0
    length_m = 2 * coach_reach(vehicle) + 50 * step_s * speed_m_s
    track = Track(Layout([Segment('straight', length_m)]),          # the rails' kernel too
                  generate_irregularities(ERRI_LOW, length_m, seed=0))
    start = time.monotonic()
    for model in RIDE_MODELS:
        began = time.monotonic()
        ride(vehicle, link_of(model, raw, vehicle.airspring_names, step_s), track, speed_m_s,
             step_s)
        say(f'  vehicle.yaml ride, {model}: {time.monotonic() - began:.1f} s')
    return time.monotonic() - start
