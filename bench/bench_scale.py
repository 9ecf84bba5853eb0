"""Benchmark of scale: many airsprings in one compiled call, and a train's cost against its cars.

* Batch: ``--instances`` Table 1 airsprings (Fanno differential pipe, pipe
  lengths from 0.5 to 3 m, each its own 10 mm sine from 0.5 to 10 Hz) stepped
  together by :class:`~pneumatic_suspension.physics.numerics.batch.BatchStepper` at
  1 ms, the whole motion in one call (``run``: in vector lanes, on every
  thread and on one, and one instance at a time, ``lanes=False``) and a call a step
  (``advance``), beside the same instances each stepped by its own
  ``FixedStepStepper`` in a Python loop: airspring-seconds simulated per wall
  second.
* The train node: config/train.yaml (eight cars joined by the main pipe, 32
  airsprings) in the model node at 1 kHz, timer mode, beside an empty timer;
  its lockstep round trip (32 crushings in, the forces out, the node in its
  own process) beside a bare echo node.
* Sweep: 200 points (``pneumatic-suspension sweep``'s engine) here and on a local
  Dask cluster of two worker processes, wall time with compilation.
* Train: 1, 2, 4, 8 and 16 cars of config/car.yaml in one circuit
  (``cars_in_one_circuit``, consecutive cars joined by config/train.yaml's
  main pipe, a weak coupling: each car's block of W factorised alone), one
  ``FixedStepStepper`` at 1 ms under a 10 mm bounce of every airspring:
  microseconds per step against the number of cars.

    python bench/bench_scale.py [--instances 256] [--repeats 3] [--json out/bench_scale.json]

The issue's keys: ``batch_airspring_s_per_s`` (the whole motion in one call,
``BatchStepper.run``; before ``run`` existed, a call a step: that is now
``batch_advance_airspring_s_per_s``), ``single_loop_airspring_s_per_s``,
``train_cost_per_step_us`` (keys: number of cars).
"""
import argparse
from pathlib import Path
import sys
import time

import numba
import numpy as np

from bench_physics import best_of, machine, write_results
from pneumatic_suspension.configuration import (build_circuit, cars_in_one_circuit,
                                                find_config_file, load_model, read_config,
                                                with_main_pipe)
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.numerics.batch import BatchStepper
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper

STEP_S = 1e-3
CARS = (1, 2, 4, 8, 16)
#: config/train.yaml's main pipe: consecutive cars' main reservoirs joined, a weak coupling.
MAIN_PIPE = {'chamber': 'main_reservoir', 'kind': 'fanno_differential', 'length_m': 26.0,
             'diameter_m': 0.025}


def airsprings(count: int):
    """Table 1 airsprings of other pipe lengths, and their sines."""
    models = [load_model(model='fanno_differential',
                         overrides={'pipe.length_m': 0.5 + 2.5 * k / max(count - 1, 1)})
              for k in range(count)]
    signals = [Sine(0.01, 0.5 + 9.5 * k / max(count - 1, 1)) for k in range(count)]
    return models, signals


def input_table(signals, steps: int) -> np.ndarray:
    """``(steps + 1) x instances x 2``: every instance's (z, z_dot) on the step grid."""
    return np.array([[signal(k * STEP_S) for signal in signals] for k in range(steps + 1)])


def bench_batch(count: int, seconds: float, repeats: int) -> dict:
    models, signals = airsprings(count)
    steps = int(round(seconds / STEP_S))
    table = input_table(signals, steps)

    def batch_run(lanes=True):                    # the whole motion in one call
        batch = BatchStepper(models, lanes=lanes)
        started = time.perf_counter()
        batch.run(STEP_S, table)
        return batch, time.perf_counter() - started

    def batch_advance():                          # a call a step, as a real-time loop
        batch = BatchStepper(models)
        started = time.perf_counter()
        for k in range(steps):
            batch.advance(STEP_S, table[k], table[k + 1])
        return batch, time.perf_counter() - started

    def single_run():
        # The loop in Python over fewer steps: the same cost per step, measured shorter.
        singles = [FixedStepStepper(m, m.initial_state((0.0, 0.0))) for m in models]
        started = time.perf_counter()
        for k in range(steps // 10):
            for i, single in enumerate(singles):
                single.advance(STEP_S, table[k, i], table[k + 1, i])
        return singles, time.perf_counter() - started

    batch_run(), batch_run(lanes=False), batch_advance()      # compile outside the timing
    _, batch_wall = best_of(repeats, batch_run)
    threads = numba.get_num_threads()
    numba.set_num_threads(1)               # the same on one core: what the second one adds
    try:
        _, one_thread_wall = best_of(repeats, batch_run)
    finally:
        numba.set_num_threads(threads)
    _, one_at_a_time_wall = best_of(repeats, lambda: batch_run(lanes=False))
    _, advance_wall = best_of(repeats, batch_advance)
    _, single_wall = best_of(repeats, single_run)
    return {'instances': count, 'simulated_s': seconds,
            'batch_airspring_s_per_s': count * seconds / batch_wall,
            'batch_one_thread_airspring_s_per_s': count * seconds / one_thread_wall,
            'batch_one_at_a_time_airspring_s_per_s': count * seconds / one_at_a_time_wall,
            'batch_advance_airspring_s_per_s': count * seconds / advance_wall,
            'single_loop_airspring_s_per_s': count * (steps // 10) * STEP_S / single_wall}


def bench_train(repeats: int, steps: int = 500) -> dict:
    car = read_config(find_config_file('car.yaml'))['circuit']
    costs = {}
    for cars in CARS:
        names = [f'car{k + 1}' for k in range(cars)]
        circuit = build_circuit(with_main_pipe(
            cars_in_one_circuit({name: car for name in names}), names, MAIN_PIPE)).circuit
        signal = Sine(0.01, 2.0)
        table = [np.tile(signal(k * STEP_S), circuit.input_size // 2) for k in range(steps + 1)]

        def run():
            stepper = FixedStepStepper(circuit, circuit.initial_state(table[0]))
            started = time.perf_counter()
            for k in range(steps):
                stepper.advance(STEP_S, table[k], table[k + 1])
            return stepper, time.perf_counter() - started
        _, wall = best_of(repeats, run)
        costs[str(cars)] = 1e6 * wall / steps
        print(f'train of {cars:2d} cars ({len(circuit.state_names):3d} states): '
              f'{costs[str(cars)]:8.1f} us/step, {costs[str(cars)] / cars:6.1f} us per car',
              flush=True)
    return costs


def bench_sweep(points_wanted: int = 200) -> dict:
    """A sweep of 200 points (10 frequencies x 4 amplitudes x 5 pipe diameters), here and on a
    local Dask cluster of two worker processes: wall time. Here, this process's steppers
    are compiled already (by the batch benchmark); a fresh cluster's workers compile their
    own, so the cluster runs the sweep twice: fresh, then warm."""
    from distributed import Client, LocalCluster
    from pneumatic_suspension.studies.sweep import grid, run_sweep
    raw = read_config(find_config_file())
    frequencies = list(np.geomspace(0.3, 30.0, 10))
    points = grid(['fanno_differential'], frequencies, [0.002, 0.005, 0.01, 0.02],
                  {'pipe.diameter_m': [0.012, 0.015, 0.018, 0.022, 0.025]})
    assert len(points) == points_wanted
    started = time.perf_counter()
    here = run_sweep(raw, points, 3, STEP_S)
    local_s = time.perf_counter() - started
    started = time.perf_counter()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        there = run_sweep(raw, points, 3, STEP_S, client=client)
        dask_s = time.perf_counter() - started
        started = time.perf_counter()
        run_sweep(raw, points, 3, STEP_S, client=client)
        warm_s = time.perf_counter() - started
    same = [r.row for r in here] == [r.row for r in there]
    return {'points': len(points), 'local_s': local_s, 'dask_local_2_workers_s': dask_s,
            'dask_local_2_workers_warm_s': warm_s, 'same_results': same}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--instances', type=int, default=256, help='airsprings in the batch')
    parser.add_argument('--seconds', type=float, default=1.0, help='simulated time [s]')
    parser.add_argument('--repeats', type=int, default=3, help='runs per timing; the best kept')
    parser.add_argument('--round-trips', type=int, default=1000,
                        help='lockstep round trips of the train node')
    parser.add_argument('--seconds-node', type=float, default=5.0,
                        help='the train node\'s timer run [s]')
    parser.add_argument('--json', type=Path, default=Path('out/bench_scale.json'))
    args = parser.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}")
    batch = bench_batch(args.instances, args.seconds, args.repeats)
    print(f'batch of {batch["instances"]} airsprings at 1 ms: '
          f'{batch["batch_airspring_s_per_s"]:.0f} airspring-s per s in one run (vector '
          f'lanes; {batch["batch_one_thread_airspring_s_per_s"]:.0f} on one thread), '
          f'{batch["batch_one_at_a_time_airspring_s_per_s"]:.0f} one instance at a '
          f'time, {batch["batch_advance_airspring_s_per_s"]:.0f} a call a step; the same '
          f'stepped one by one in Python: {batch["single_loop_airspring_s_per_s"]:.0f}',
          flush=True)
    train = bench_train(args.repeats)
    from bench_nodes import bench_timers
    node = bench_timers(args.seconds_node, {'config_file': str(find_config_file('train.yaml'))})
    for name, r in node.items():
        print(f'{name + (" (train.yaml)" if name == "model_node" else ""):24s} '
              f'{r["ticks_per_s"]:7.1f} ticks/s'
              + (f', {r["steps_per_s"]:.0f} steps/s' if r['steps_per_s'] else '')
              + f', p50 {r["jitter_ms"]["p50"]:.3f} ms, p99 {r["jitter_ms"]["p99"]:.3f} ms, max '
              f'{r["jitter_ms"]["max"]:.3f} ms, CPU {r["cpu_percent"]:.0f} %'
              + (f', overruns {r["overruns"]}' if 'overruns' in r else ''), flush=True)
    from bench_nodes import bench_round_trips
    names = [f'car{car}.{a}' for car in range(1, 9) for a in ('1L', '1R', '2L', '2R')]
    trips = bench_round_trips(args.round_trips, find_config_file('train.yaml'), names)
    for name, r in trips.items():
        rt = r['round_trip_us']
        print(f'{name + (" (train.yaml)" if name.startswith("model") else ""):24s} round trip '
              f'p50 {rt["p50"]:.0f} us, p99 {rt["p99"]:.0f} us, max {rt["max"]:.0f} us',
              flush=True)
    sweep = bench_sweep()
    print(f'sweep of {sweep["points"]} points: {sweep["local_s"]:.1f} s here (compiled), '
          f'{sweep["dask_local_2_workers_s"]:.1f} s on a fresh local Dask cluster of 2 workers, '
          f'{sweep["dask_local_2_workers_warm_s"]:.1f} s on it again '
          f'(the same results: {sweep["same_results"]})')
    result = {'machine': info, **batch, 'train_cost_per_step_us': train,
              'train_node_1kHz': node, 'train_round_trips': trips, 'sweep': sweep}
    write_results(args.json, result)
    return 0


if __name__ == '__main__':
    sys.exit(main())
