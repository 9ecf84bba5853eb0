"""Benchmark of a car's circuit (config/car.yaml), each number beside its baseline in the same run.

* Offline: the fixed-step ROS2 stepper at 1 ms on the car (28 states: four
  airsprings with reservoirs, pipes and orifices, four levelling valves, two
  differential pressure valves, the main reservoir, supply and atmosphere),
  driven by a 10 mm, 2 Hz bounce-pitch-roll motion: microseconds per step and
  real-time factor, with ROS2's Jacobian by blocks (the default), by
  coloured and by dense finite differences of the whole right-hand side (the
  one before); its pressure error against a tight reference; and scipy's
  ``solve_ivp`` (LSODA, then BDF) on the same compiled right-hand side, at
  the loosest tolerance as accurate as the stepper.
* The model node with the car at 1 kHz (timer mode, the bellows at rest):
  achieved rate, tick jitter and CPU, beside an empty 1 kHz rclpy timer
  (bench_nodes.py's measurement).

    python bench/bench_circuit.py [--repeats 5] [--seconds 5] [--json out/bench_circuit.json]
"""
import argparse
from pathlib import Path
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from bench_nodes import bench_timers
from bench_physics import best_of, machine, write_results
from pneumatic_suspension.configuration import find_config_file, load_circuit
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper, solve_reference

STEP_S, DURATION_S = 1e-3, 5.0
GAINS, PHASES = (1.0, 0.5, -0.5, 0.8), (0.0, 0.3, 1.0, 2.0)
SIGNALS = [Sine(0.01 * g, 2.0, phase_rad=p) for g, p in zip(GAINS, PHASES)]


def motion(t: float) -> np.ndarray:
    """The input pairs (z, z_dot) of the four airsprings at ``t`` [s]."""
    inputs = np.empty(2 * len(SIGNALS))
    for k, signal in enumerate(SIGNALS):
        inputs[2 * k], inputs[2 * k + 1] = signal(t)
    return inputs


def stepper_run(circuit, jacobian: str, duration: float):
    """States on the 1 ms grid, and the wall time of the stepping alone."""
    n = int(round(duration / STEP_S))
    inputs = [motion(k * STEP_S) for k in range(n + 1)]
    stepper = FixedStepStepper(circuit, circuit.initial_state(inputs[0]), jacobian=jacobian)
    states = [stepper.x.copy()]
    started = time.perf_counter()
    for k in range(n):
        states.append(stepper.advance(STEP_S, inputs[k], inputs[k + 1]).copy())
    return np.array(states), time.perf_counter() - started


def pressure_error(circuit, times, states, reference) -> float:
    """The largest pressure error of a non-boundary chamber over its swing (the last second)."""
    mask = times >= times[-1] - 1.0
    worst = 0.0
    for i, chamber in enumerate(circuit.chambers):
        if chamber.boundary_pressure_Pa:
            continue
        def pressure(x):
            return np.array([circuit.pressures(row, motion(t))[i]
                             for t, row in zip(times[mask], x[mask])])
        exact = pressure(reference)
        worst = max(worst, float(np.max(np.abs(pressure(states) - exact)) / np.ptp(exact)))
    return worst


def bench_offline(circuit, repeats: int) -> dict:
    times = np.arange(int(round(DURATION_S / STEP_S)) + 1) * STEP_S
    reference = solve_reference(circuit, motion, times)
    rows = {}
    for jacobian in ('model', 'sparse', 'dense'):
        states, _ = stepper_run(circuit, jacobian, DURATION_S)
        _, wall = best_of(repeats, lambda: stepper_run(circuit, jacobian, DURATION_S))
        rows[jacobian] = {'us_per_step': 1e6 * wall / (len(times) - 1),
                          'real_time_factor': DURATION_S / wall,
                          'pressure_error': pressure_error(circuit, times, states, reference)}
    target = rows['model']['pressure_error']
    return {'ros2_1ms': rows, 'solve_ivp': {method: bench_solve_ivp(
        circuit, method, times, reference, target, repeats) for method in ('LSODA', 'BDF')}}


def bench_solve_ivp(circuit, method, times, reference, target, repeats):
    """``solve_ivp`` at the loosest rtol as accurate as the stepper, timed over the same run."""
    x0 = np.asarray(circuit.initial_state(motion(0.0)))
    rhs, parameters = circuit.kernel, circuit.parameters

    def fun(t, x):
        return rhs(t, x, motion(t), parameters)

    for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        atol = rtol * 1e-2 * np.maximum(np.abs(x0), 1e-3)

        def run():
            started = time.perf_counter()
            result = solve_ivp(fun, (0.0, times[-1]), x0, method=method, t_eval=times,
                               rtol=rtol, atol=atol)
            return result, time.perf_counter() - started

        result, _ = run()
        if not result.success:
            continue
        error = pressure_error(circuit, times, result.y.T, reference)
        if error <= target:
            _, wall = best_of(repeats, run)
            return {'rtol': rtol, 'real_time_factor': times[-1] / wall,
                    'pressure_error': error, 'rhs_evaluations': int(result.nfev)}
    return None


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=5, help='runs per timing; the best is kept')
    parser.add_argument('--seconds', type=float, default=5.0, help='node timer runs [s]')
    parser.add_argument('--json', type=Path, default=Path('out/bench_circuit.json'))
    args = parser.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}")
    config = find_config_file('car.yaml')
    circuit = load_circuit(config).circuit
    print(f'case: {config.name}, {len(circuit.state_names)} states, 10 mm at 2 Hz per airspring '
          f'(gains {GAINS}), {DURATION_S:g} s; best of {args.repeats}\n')
    offline = bench_offline(circuit, args.repeats)
    for name, r in offline['ros2_1ms'].items():
        print(f'ROS2 at 1 ms, Jacobian {name:7s} {r["us_per_step"]:7.1f} us/step '
              f'{r["real_time_factor"]:7.1f} x real time, pressure error '
              f'{100 * r["pressure_error"]:.3f} % of the swing')
    for method, r in offline['solve_ivp'].items():
        print(f'solve_ivp {method:5s} ' + (
            f'rtol {r["rtol"]:.0e}: {r["real_time_factor"]:7.1f} x real time, pressure error '
            f'{100 * r["pressure_error"]:.3f} %, {r["rhs_evaluations"]} rhs evaluations'
            if r else 'not as accurate at any tolerance tried'))
    timers = bench_timers(args.seconds, {'config_file': str(config)})
    for name, r in timers.items():
        steps = f', {r["steps_per_s"]:.0f} steps/s' if r['steps_per_s'] else ''
        print(f'{name + (" (car)" if name == "model_node" else ""):24s} '
              f'{r["ticks_per_s"]:7.1f} ticks/s{steps}, tick-to-tick p50 '
              f'{r["jitter_ms"]["p50"]:.3f} ms, p99 {r["jitter_ms"]["p99"]:.3f} ms, max '
              f'{r["jitter_ms"]["max"]:.3f} ms, CPU {r["cpu_percent"]:.0f} %'
              + (f', overruns {r["overruns"]}' if 'overruns' in r else ''))
    write_results(args.json, {'machine': info, 'offline': offline, 'node_1kHz': timers})
    return 0


if __name__ == '__main__':
    sys.exit(main())
