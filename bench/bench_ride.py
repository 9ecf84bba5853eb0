"""Benchmark of the coach on its track (issues 17 and 26), each beside its baseline in one run.

* The coach alone, linear airsprings (430 kN/m), 600 m of ERRI low at 160 km/h:
  its exact step (the matrix exponential, ``Coach.fast_step``) at 1 ms, beside
  scipy's ``solve_ivp`` (LSODA, rtol 1e-6) on the same right-hand side with the
  same rail inputs (linear between the 1 ms samples); the largest difference of
  their body bounce.
* The coupled ride (``vehicle.ride.ride``): the coach and config/car.yaml's circuit
  at 1 ms over ``ride``'s own 3 km track at 160 km/h (ERRI low, seed 0), per
  airspring model: microseconds a step of the compiled loop (``vehicle.fused``,
  best of ``--repeats``, after a ride not timed), beside the sum of its parts measured alone in the same
  run, each in a compiled loop of its own over the same ride's records (the
  models' compiled steps at the ride's crushings and rates; the coach's compiled
  step with its forces), and beside the Python loop it replaced (``compiled=False``,
  one run).
* ``ride --models all`` on those 3 km, one seed, no figures: the command's wall time,
  its process's start included, as a user waits for it.

    python bench/bench_ride.py [--repeats 3] [--json out/bench_ride.json]

``--json`` has ``{"ride": {MODEL: {"step_us", "parts_us", ...}}}``.
"""
import argparse
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from bench_physics import machine, write_results
from pneumatic_suspension.configuration import circuit_section, find_config_file, read_config
from pneumatic_suspension.vehicle.coach import Coach, rail_inputs
from pneumatic_suspension.vehicle.configuration import load_vehicle
from pneumatic_suspension.vehicle.fused import fused_loop, track_drives
from pneumatic_suspension.vehicle.ride import (RIDE_MODELS, CoachOnTrack, link_of, ride,
                                               ride_track)
from pneumatic_suspension.vehicle.track import (ERRI_LOW, Layout, Segment, Track,
                                                generate_irregularities)

SPEED_M_S, STEP_S, K2 = 160 / 3.6, 1e-3, 4.3e5
RIDE_LENGTH_M = 3000.0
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
    """Per airspring model, the ride's step beside its parts and the Python loop's."""
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    track = ride_track(ERRI_LOW, RIDE_LENGTH_M, seed=0)
    # A process's first ride loads the rails' kernel and grows its heap (measured: 11 us a
    # step, then 6.5-7.6): not timed, as the parts are timed warm. What a user waits for,
    # the first ride of a process included, is ride_command_s.
    ride(VEHICLE, link_of(RIDE_MODELS[0], raw, VEHICLE.airspring_names, STEP_S), track,
         SPEED_M_S, STEP_S)
    results = {}
    for model in RIDE_MODELS:
        def link():
            return link_of(model, raw, VEHICLE.airspring_names, STEP_S)
        best = min((ride(VEHICLE, link(), track, SPEED_M_S, STEP_S) for _ in range(repeats)),
                   key=lambda run: run.wall_s)
        circuit_us, coach_us = parts(link(), track, best, repeats)
        python = ride(VEHICLE, link(), track, SPEED_M_S, STEP_S, compiled=False)
        step_us = best.step_cost_us
        results[model] = {'step_us': step_us, 'parts_us': circuit_us + coach_us,
                          'models_us': circuit_us, 'coach_us': coach_us,
                          'ratio_to_parts': step_us / (circuit_us + coach_us),
                          'python_loop_us': python.step_cost_us,
                          'real_time_factor': best.time_s[-1] / best.wall_s,
                          'steps': len(best.time_s)}
    return results


def parts(link, track, run, repeats: int) -> tuple:
    """``(models, coach)`` [us a step]: the link's models' compiled steps alone at ``run``'s
    crushings and rates, and the coach's compiled step alone with its forces, each best of
    ``repeats``."""
    loop = fused_loop(link)
    steps = len(run.time_s) - 1

    def models():
        started = time.perf_counter()
        taken = loop.replay_models(run.crushing_m, run.crushing_rate_m_s)
        assert taken == steps, f'{taken} of {steps} steps replayed'
        return time.perf_counter() - started

    def coach():
        on_track = CoachOnTrack(VEHICLE, track, SPEED_M_S, STEP_S, link.stroke)
        drives = track_drives(on_track)   # the track's inputs, numpy's: not the step's
        started = time.perf_counter()
        loop.replay_coach(on_track, run.airspring_force_N, drives)
        return time.perf_counter() - started

    models(), coach()                     # loaded (and compiled) before they are timed
    return (1e6 * min(models() for _ in range(repeats)) / steps,
            1e6 * min(coach() for _ in range(repeats)) / steps)


def ride_command_s() -> float:
    """``ride --models all`` on RIDE_LENGTH_M at 160 km/h, one seed, no figures: its wall
    time [s] as a new process."""
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        done = subprocess.run([sys.executable, '-m', 'pneumatic_suspension.cli', 'ride',
                               '--models', 'all', '--length-m', str(RIDE_LENGTH_M),
                               '--speed-kmh', '160', '--no-plots', '--quiet', '--out-dir',
                               out], capture_output=True, text=True)
        wall = time.perf_counter() - started
        if done.returncode:
            raise SystemExit(f'ride --models all failed:\n{done.stderr}')
        return wall


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--repeats', type=int, default=3,
                        help='runs per timing, the best kept (default 3)')
    parser.add_argument('--json', type=Path, default=Path('out/bench_ride.json'))
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f'--repeats {args.repeats}: expected 1 or more')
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
        print(f"ride, {model:28s} {r['step_us']:5.1f} us/step ({r['real_time_factor']:4.0f}x "
              f"real time) = {r['ratio_to_parts']:.2f} x its parts {r['parts_us']:5.1f} "
              f"(models {r['models_us']:5.1f}, coach {r['coach_us']:4.2f}); the Python loop "
              f"{r['python_loop_us']:5.1f}")
    command = ride_command_s()
    print(f'ride --models all, {RIDE_LENGTH_M:g} m at 160 km/h, one seed, no figures: '
          f'{command:.1f} s (a new process)')
    write_results(args.json, {'machine': info, 'coach_alone': alone, 'ride': rides,
                              'ride_command_s': command})
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
