"""Benchmark of the coach on its track (issue 17), each number beside its baseline in the same run.

* The coach alone, linear airsprings (430 kN/m), 600 m of ERRI low at 160 km/h:
  its exact step (the matrix exponential, ``Coach.fast_step``) at 1 ms, beside
  scipy's ``solve_ivp`` (LSODA, rtol 1e-6) on the same right-hand side with the
  same rail inputs (linear between the 1 ms samples); the largest difference of
  their body bounce.
* The coupled ride (``vehicle.ride.ride``): the coach and config/car.yaml's circuit
  at 1 ms, per airspring model: microseconds a step and the real-time factor.

    python bench/bench_ride.py [--repeats 3] [--json out/bench_ride.json]
"""
import argparse
from pathlib import Path
import time

import numpy as np
from scipy.integrate import solve_ivp

from bench_physics import machine, write_results
from pneumatic_suspension.configuration import circuit_section, find_config_file, read_config
from pneumatic_suspension.vehicle.coach import Coach, rail_inputs
from pneumatic_suspension.vehicle.configuration import load_vehicle
from pneumatic_suspension.vehicle.ride import RIDE_MODELS, link_of, ride
from pneumatic_suspension.vehicle.track import (ERRI_LOW, Layout, Segment, Track,
                                                generate_irregularities)

SPEED_M_S, STEP_S, K2 = 160 / 3.6, 1e-3, 4.3e5
VEHICLE = load_vehicle(find_config_file().parent / 'vehicle.yaml')


def track(length_m: float) -> Track:
    return Track(Layout([Segment('straight', length_m)]),
                 generate_irregularities(ERRI_LOW, length_m, seed=0))


def coach_alone(repeats: int) -> dict:
    """The exact step against solve_ivp, the coach on linear airsprings."""
    coach = Coach(VEHICLE.parameters, STEP_S)
    rough = track(600.0)
    times = np.arange(0.0, 10.0, STEP_S)
    seats, _ = rail_inputs(coach, rough, 15.0 + SPEED_M_S * times, SPEED_M_S)
    drive = coach.track_drive(seats, np.zeros(len(times)))
    rows = coach.airspring_rows

    def exact():
        state, bounce = np.zeros(20), np.empty(len(times))
        started = time.perf_counter()
        for k in range(len(times) - 1):
            bounce[k] = state[0]
            forces = coach.design_airspring_forces_N + K2 * (rows @ state[:10])
            state = coach.fast_step(state, drive[k], forces)
        bounce[-1] = state[0]
        return time.perf_counter() - started, bounce

    def reference():
        def rhs(t, s):
            k = min(int(t / STEP_S), len(times) - 2)
            u = seats[k] + (t / STEP_S - k) * (seats[k + 1] - seats[k])
            forces = coach.design_airspring_forces_N + K2 * (rows @ s[:10])
            return coach.derivative(s, u, coach.generalised_forces(forces))
        started = time.perf_counter()
        solution = solve_ivp(rhs, (0.0, times[-1]), np.zeros(20), method='LSODA', rtol=1e-6,
                             atol=1e-9, t_eval=times)
        return time.perf_counter() - started, solution.y[0]

    exact_s, bounce = min((exact() for _ in range(repeats)), key=lambda r: r[0])
    reference_s, reference_bounce = min((reference() for _ in range(repeats)),
                                        key=lambda r: r[0])
    seconds = times[-1]
    return {'simulated_s': seconds,
            'exact_us_per_step': 1e6 * exact_s / (len(times) - 1),
            'exact_real_time_factor': seconds / exact_s,
            'solve_ivp_s': reference_s, 'solve_ivp_real_time_factor': seconds / reference_s,
            'largest_bounce_difference_m': float(np.max(np.abs(bounce - reference_bounce))),
            'bounce_rms_m': float(np.sqrt(np.mean(bounce ** 2)))}


def coupled(repeats: int) -> dict:
    """The ride per airspring model, 600 m (13.5 s of track)."""
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    rough = track(600.0)
    results = {}
    for model in RIDE_MODELS:
        link_of(model, raw, VEHICLE.airspring_names, STEP_S)       # compiled already
        best = min((ride(VEHICLE, link_of(model, raw, VEHICLE.airspring_names, STEP_S),
                         rough, SPEED_M_S, STEP_S) for _ in range(repeats)),
                   key=lambda run: run.wall_s)
        results[model] = {'us_per_step': best.step_cost_us,
                          'real_time_factor': best.time_s[-1] / best.wall_s}
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', type=Path, default=Path('out/bench_ride.json'))
    args = parser.parse_args()
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}")
    alone = coach_alone(args.repeats)
    print(f"coach alone, {alone['simulated_s']:.0f} s: exact step {alone['exact_us_per_step']:.1f} "
          f"us/step ({alone['exact_real_time_factor']:.0f}x real time); solve_ivp LSODA "
          f"rtol 1e-6 {alone['solve_ivp_s']:.2f} s ({alone['solve_ivp_real_time_factor']:.1f}x); "
          f"bounce differs by {alone['largest_bounce_difference_m']:.2e} m "
          f"(its rms {alone['bounce_rms_m']:.2e} m)")
    rides = coupled(args.repeats)
    for model, r in rides.items():
        print(f"ride, {model:28s} {r['us_per_step']:6.1f} us/step, "
              f"{r['real_time_factor']:5.1f}x real time")
    write_results(args.json, {'machine': info, 'coach_alone': alone, 'ride': rides})
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
