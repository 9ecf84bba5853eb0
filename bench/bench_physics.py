"""Benchmark of the physics core: cost of a fixed step, real-time factor, and the baselines.

For every model, on the paper's 10 Hz case (20 mm, Table 1):

* the fixed-step stepper at 1 ms (the 1 kHz real-time step) and at the
  largest step of a ladder that still meets the accuracy target (0.5 % on
  the chamber pressures' peak-to-peak swing, 2 % on the peak mass flow,
  against a tight reference): microseconds per step and simulated seconds per wall second;
* scipy's ``solve_ivp`` (LSODA, the reference method) at equal accuracy:
  the loosest tolerance whose error is no larger than the stepper's at
  1 ms, timed in the same run;
* the Fanno fast path (tabulated) against the exact solver, per call.

Timings are the best of ``--repeats`` runs of at least 5000 steps (the
least disturbed by the machine); everything is measured in this run, on
this machine, and printed with the machine's description. Usage:

    python bench/bench_physics.py [--repeats 5] [--json out/bench_physics.json]
"""
import argparse
import json
import math
import os
from pathlib import Path
import platform
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from pneumatic_suspension.configuration import MODEL_NAMES, load_model
from pneumatic_suspension.files import write_text_whole
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.laws.fanno import FannoFlowTable, solve_fanno
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper, solve_reference

PRESSURE_TARGET, FLOW_TARGET = 0.005, 0.02
STEP_LADDER_S = (5e-4, 1e-3, 2e-3, 2.5e-3, 4e-3, 5e-3)
FREQUENCY_HZ, AMPLITUDE_M, CYCLES = 10.0, 0.02, 5
TIMED_STEPS = 5000


def write_results(path: Path, results: dict) -> None:
    """A benchmark's results as JSON at ``path`` (its directory made, the file written whole
    or not at all), and a line saying so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_whole(path, json.dumps(results, indent=2) + '\n')   # whole or not at all
    print(f'wrote {path}')


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return {'cpu': cpu, 'cores': os.cpu_count(), 'python': sys.version.split()[0],
            'numpy': np.__version__, 'platform': platform.platform()}


def fixed_step_run(model, signal, step, duration):
    """States on the step grid and the wall time of the stepping alone."""
    n = int(round(duration / step))
    motion = [signal(k * step) for k in range(n + 1)]
    stepper = FixedStepStepper(model, model.initial_state(motion[0]))
    states = [list(stepper.x)]
    started = time.perf_counter()
    for k in range(n):
        states.append(stepper.advance(step, motion[k], motion[k + 1]))
    return np.array(states), time.perf_counter() - started, stepper.method


def errors(model, signal, times, states, reference):
    """(pressure error / peak-to-peak pressure, peak-flow error) over the last cycle."""
    mask = times >= times[-1] - 1.0 / FREQUENCY_HZ * (1 - 1e-9)
    out = [model.outputs(t, x, signal(t)) for t, x in zip(times[mask], states[mask])]
    ref = [model.outputs(t, x, signal(t)) for t, x in zip(times[mask], reference[mask])]
    pressure = max(
        max(abs(a[k] - b[k]) for a, b in zip(out, ref))
        / (max(b[k] for b in ref) - min(b[k] for b in ref))
        for k in ('bellow_pressure_Pa', 'tank_pressure_Pa'))
    peak = max(abs(a['pipe_mass_flow_kg_s']) for a in out)
    peak_ref = max(abs(b['pipe_mass_flow_kg_s']) for b in ref)
    return pressure, abs(peak - peak_ref) / peak_ref


def best_of(repeats, run):
    results = [run() for _ in range(repeats)]
    return min(results, key=lambda r: r[1])


def bench_model(name, repeats):
    model = load_model(model=name)
    signal = Sine(AMPLITUDE_M, FREQUENCY_HZ)
    duration = CYCLES / FREQUENCY_HZ
    rows = []
    for step in STEP_LADDER_S:
        times = np.arange(int(round(duration / step)) + 1) * step
        reference = solve_reference(model, signal, times)
        states, _, method = fixed_step_run(model, signal, step, duration)
        pressure_error, flow_error = map(float, errors(model, signal, times, states, reference))
        # Timed over at least TIMED_STEPS steps: short runs are at the mercy of the machine.
        timed = max(duration, TIMED_STEPS * step)
        _, wall, _ = best_of(repeats, lambda: fixed_step_run(model, signal, step, timed))
        rows.append({'step_s': step, 'method': method,
                     'us_per_step': 1e6 * wall / int(round(timed / step)),
                     'real_time_factor': timed / wall, 'pressure_error': pressure_error,
                     'peak_flow_error': flow_error,
                     'meets_target': bool(pressure_error < PRESSURE_TARGET
                                          and flow_error < FLOW_TARGET)})
    at_1ms = next(r for r in rows if r['step_s'] == 1e-3)
    meeting = [r for r in rows if r['meets_target']]
    largest = max(meeting, key=lambda r: r['step_s']) if meeting else None
    baseline = bench_solve_ivp(model, signal, duration, at_1ms, repeats)
    return {'model': name, 'fixed_step': rows, 'at_1ms': at_1ms, 'largest_accurate_step': largest,
            'solve_ivp_equal_accuracy': baseline}


def bench_solve_ivp(model, signal, duration, target_row, repeats):
    """LSODA at the loosest rtol whose error does not exceed the stepper's at 1 ms."""
    times = np.arange(int(round(duration / 1e-3)) + 1) * 1e-3
    reference = solve_reference(model, signal, times)
    x0 = np.asarray(model.initial_state(signal(0.0)))
    # Timed like the stepper, over the same simulated time (solve_ivp's cost
    # grows with it; its error is checked on the accuracy run).
    timed = max(duration, TIMED_STEPS * 1e-3)
    timed_times = np.arange(int(round(timed / 1e-3)) + 1) * 1e-3

    def fun(t, x):
        return model.rhs(t, x.tolist(), signal(t))

    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        atol = rtol * 1e-2 * np.maximum(np.abs(x0), 1e-3)

        def run(t_end, t_eval):
            started = time.perf_counter()
            result = solve_ivp(fun, (0.0, t_end), x0, method='LSODA', t_eval=t_eval,
                               rtol=rtol, atol=atol)
            return result.y.T, time.perf_counter() - started

        states, _ = run(duration, times)
        pressure_error, flow_error = map(float, errors(model, signal, times, states, reference))
        if (pressure_error <= target_row['pressure_error']
                and flow_error <= max(target_row['peak_flow_error'], 1e-6)):
            _, wall = best_of(repeats, lambda: run(timed, timed_times))
            return {'rtol': rtol, 'real_time_factor': timed / wall,
                    'pressure_error': pressure_error, 'peak_flow_error': flow_error}
    return None


def bench_fanno(repeats):
    K = 0.03567 / 0.018
    ratios = [float(r) for r in np.linspace(0.2, 0.9999, 2000)]
    table = FannoFlowTable(K)
    s_values = [math.sqrt(1 - r) for r in ratios]

    def exact():
        started = time.perf_counter()
        for r in ratios:
            solve_fanno(r, K)
        return None, time.perf_counter() - started

    def fast():
        started = time.perf_counter()
        for s in s_values:
            table.normalized_mass_flow(s)
        return None, time.perf_counter() - started

    exact_s = best_of(repeats, exact)[1] / len(ratios)
    fast_s = best_of(repeats, fast)[1] / len(ratios)
    return {'exact_us_per_call': 1e6 * exact_s, 'fast_us_per_call': 1e6 * fast_s,
            'speed_up': exact_s / fast_s}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=5, help='runs per timing; the best is kept')
    parser.add_argument('--json', type=Path, default=Path('out/bench_physics.json'),
                        help='where to write the results (default out/bench_physics.json)')
    parser.add_argument('--models', default=','.join(MODEL_NAMES), help='comma-separated models')
    args = parser.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}, "
          f"numpy {info['numpy']}")
    print(f'case: {AMPLITUDE_M * 1e3:g} mm at {FREQUENCY_HZ:g} Hz, {CYCLES} cycles, Table 1; '
          f'best of {args.repeats}\n')
    header = (f'{"model":28s} {"1 ms: us/step":>13s} {"x RT":>7s} | {"largest ok step":>15s} '
              f'{"x RT":>7s} {"p err":>8s} {"q err":>7s} | {"solve_ivp rtol":>14s} {"x RT":>7s}')
    print(header)
    print('-' * len(header))
    results = []
    for name in args.models.split(','):
        r = bench_model(name, args.repeats)
        results.append(r)
        a, big, base = r['at_1ms'], r['largest_accurate_step'], r['solve_ivp_equal_accuracy']
        big_text = (f'{big["step_s"] * 1e3:12.1f} ms {big["real_time_factor"]:7.1f} '
                    f'{100 * big["pressure_error"]:7.3f}% {100 * big["peak_flow_error"]:6.3f}%'
                    if big else f'{"none":>15s}')
        base_text = (f'{base["rtol"]:14.0e} {base["real_time_factor"]:7.1f}' if base
                     else f'{"not reached":>14s}')
        print(f'{name:28s} {a["us_per_step"]:13.1f} {a["real_time_factor"]:7.1f} | {big_text} | '
              f'{base_text}', flush=True)
    fanno = bench_fanno(args.repeats)
    print(f'\nFanno flow per call: exact solver {fanno["exact_us_per_call"]:.1f} us, '
          f'fast path {fanno["fast_us_per_call"]:.2f} us: {fanno["speed_up"]:.0f} times cheaper')
    write_results(args.json, {'machine': info, 'models': results, 'fanno': fanno})


if __name__ == '__main__':
    main()
