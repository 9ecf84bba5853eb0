"""``pneumatic-suspension simulate``: the paper's excitation test: a sinusoidal crushing of the
bellow."""
import csv
from pathlib import Path
import sys

from ..configuration import MODEL_NAMES, ConfigError, build_model, read_config, validate
from ..files import strict_json, write_text_whole, written_whole
from ..physics.model import SUSPENSION_OUTPUTS
from ..realtime.excitation import Sine, per_airspring
from ..studies.simulation import METHODS, simulate
from .options import (MAX_STEPS, add_config_options, add_output_options, add_sine_options,
                      check_amplitude, configuration_of, make_directory, model_names_argument,
                      number_type, path_argument, progress_printer,
                      refuse_one_airspring_options, table_cell)


HELP = ("the paper's excitation test: a sinusoidal crushing of the bellow")
DESCRIPTION = ('Drive the bellow with z(t) = A sin(2 pi f t) and integrate the selected '
               'models with the real-time fixed-step stepper (or the solve_ivp reference). '
               'Writes timeseries.csv, one PNG per model and comparison.png into --out-dir '
               'and prints a summary of the last cycle.')


def add_arguments(parser) -> None:
    """The options of ``simulate``."""
    add_config_options(parser)
    parser.add_argument('--model', metavar='NAME|all',
                        help='model(s) to run, comma-separated: ' + ', '.join(MODEL_NAMES)
                             + '; all = the four pipe models (default: the configuration\'s model)')
    add_sine_options(parser)
    parser.add_argument('--gains', type=number_type(-10.0, 10.0), nargs='+', metavar='G',
                        help='a circuit configuration: per airspring, the factor on the sine '
                             '(one value: the same for all; 1 -1: left and right in opposite '
                             'phase)')
    parser.add_argument('--phases', type=number_type(-100.0, 100.0, 'rad'), nargs='+', metavar='RAD',
                        help='a circuit configuration: per airspring, the sine\'s phase [rad]')
    parser.add_argument('--cycles', type=number_type(1, 1_000_000, integer=True), default=5,
                        metavar='N',
                        help='number of excitation periods to simulate (default 5); the summary '
                             'evaluates the last one')
    parser.add_argument('--step', type=number_type(0.0, 0.1, 's', low_open=True), default=1e-3,
                        metavar='S',
                        help='fixed integration step and output interval [s] (default 0.001, 1 kHz)')
    parser.add_argument('--method', choices=METHODS, default='auto',
                        help='auto: the L-stable ROS2 for models that can be stiff (all of them '
                             'today), RK4 otherwise; rk4: explicit 4th order, for non-stiff cases; '
                             'reference: scipy solve_ivp at rtol 1e-10')
    parser.add_argument('--out-dir', type=path_argument, default=Path('out/simulate'), metavar='DIR',
                        help='directory for the CSV and the figures (default out/simulate)')
    parser.add_argument('--summary-json', type=path_argument, metavar='PATH',
                        help='write the last-cycle summary per model as JSON')
    add_output_options(parser, 'the PNG figures')


def _write_csv(path: Path, results) -> None:
    with written_whole(path, newline='') as stream:
        writer = csv.writer(stream)
        writer.writerow(['model', 'time_s', 'crushing_m', 'crushing_rate_m_s', *SUSPENSION_OUTPUTS])
        for result in results:
            columns = [result.outputs[name] for name in SUSPENSION_OUTPUTS]
            for k, t in enumerate(result.time_s):
                writer.writerow([result.model, f'{t:.6f}', f'{result.crushing_m[k]:.9g}',
                                 f'{result.crushing_rate_m_s[k]:.9g}',
                                 *(f'{column[k]:.9g}' for column in columns)])


def _print_summary_table(summaries: dict) -> None:
    header = (f'{"model":28s} {"method":9s} {"p_b min..max [bar]":>19s} '
              f'{"p_t min..max [bar]":>19s} {"|q| max [kg/s]":>14s} {"M2 max":>7s} '
              f'{"F ampl. [kN]":>12s} {"k_dyn [kN/m]":>12s} {"loss [deg]":>10s} '
              f'{"x real time":>11s}')
    print(header)
    print('-' * len(header))
    for name, s in summaries.items():
        print(f'{name:28s} {s["method"]:9s} '
              f'{s["p_bellow_min_Pa"] / 1e5:8.4f}..{s["p_bellow_max_Pa"] / 1e5:8.4f} '
              f'{s["p_tank_min_Pa"] / 1e5:8.4f}..{s["p_tank_max_Pa"] / 1e5:8.4f} '
              f'{s["mass_flow_abs_max_kg_s"]:14.5f} {s["mach_exit_max"]:7.4f} '
              f'{s["force_amplitude_N"] / 1e3:12.3f} '
              f'{table_cell(s["dynamic_stiffness_N_m"], 1e3, 12, 1)} '
              f'{table_cell(s["loss_angle_deg"], 1.0, 10, 2)} {s["real_time_factor"]:11.1f}')


def _check_sampling(args) -> None:
    """At least ten steps per period, and a run of at most MAX_STEPS steps."""
    if args.frequency > 0.1 / args.step:
        raise ConfigError(f'--frequency {args.frequency:g} Hz: expected at most '
                          f'{0.1 / args.step:g} Hz at --step {args.step:g} s (ten steps a '
                          'period)')
    steps = args.cycles / args.frequency / args.step
    if steps > MAX_STEPS:
        raise ConfigError(f'--cycles {args.cycles} at {args.frequency:g} Hz and --step '
                          f'{args.step:g} s: {steps:.3g} steps, expected at most {MAX_STEPS:.0e}')


def _write_summary(path, summary: dict, written: list) -> None:
    if path:
        write_text_whole(path, strict_json(summary))
        written.append(path)


def _simulate_circuit(args, raw) -> int:
    """``simulate`` of a circuit configuration: one sine per airspring, gains and phases."""
    from ..configuration import build_circuit, circuit_section
    from ..realtime.excitation import PerAirspring
    from ..studies.simulation import circuit_summary
    refuse_one_airspring_options(args)
    vehicle = build_circuit(circuit_section(raw))
    count = len(vehicle.airspring_names)
    gains = per_airspring(args.gains or [1.0], '--gains', count)
    phases = per_airspring(args.phases or [0.0], '--phases', count)
    signal = PerAirspring(tuple(Sine(args.amplitude * g, args.frequency, phase_rad=p)
                                for g, p in zip(gains, phases)))
    for gain in gains:
        check_amplitude(vehicle.circuit, abs(gain) * args.amplitude)
    make_directory(args.out_dir, '--out-dir')
    if args.summary_json:
        make_directory(args.summary_json.parent, '--summary-json')
    period = 1.0 / args.frequency
    result = simulate(vehicle.circuit, signal, args.cycles * period, args.step, args.method,
                      progress=progress_printer('circuit', args.quiet))
    summary = circuit_summary(result, vehicle, period)
    csv_path = args.out_dir / 'timeseries.csv'
    _write_circuit_csv(csv_path, result, vehicle.airspring_names)
    written = [csv_path]
    if not args.no_plots:
        from ..figures import plot_circuit
        shown = (f'gain {gains[0]:g} for all {len(gains)} airsprings' if len(set(gains)) == 1
                 else f'gains {", ".join(f"{g:g}" for g in gains)}' if len(gains) <= 8 else
                 f'gains from {min(gains):g} to {max(gains):g} over {len(gains)} airsprings')
        written.append(plot_circuit(result, vehicle, args.out_dir / 'circuit.png',
                                    f'{args.amplitude * 1e3:g} mm at {args.frequency:g} Hz, '
                                    + shown))
    _write_summary(args.summary_json, {
        'excitation': {'amplitude_m': args.amplitude, 'frequency_Hz': args.frequency,
                       'cycles': args.cycles, 'step_s': args.step, 'gains': gains,
                       'phases_rad': phases},
        'models': {'circuit': summary}}, written)
    print(f'{"airspring":10s} {"p_b min..max [bar]":>19s} {"F ampl. [kN]":>12s} '
          f'{"k_dyn [kN/m]":>12s}')
    for name, s in summary['airsprings'].items():
        print(f'{name:10s} {s["p_bellow_min_Pa"] / 1e5:8.4f}..{s["p_bellow_max_Pa"] / 1e5:8.4f} '
              f'{s["force_amplitude_N"] / 1e3:12.3f} '
              f'{table_cell(s["dynamic_stiffness_N_m"], 1e3, 12, 1)}')
    print(f'air drawn {summary["air_drawn_kg"]:.6g} kg, vented {summary["air_vented_kg"]:.6g} kg, '
          f'mass balance error {summary["mass_balance_error_kg"]:.3g} kg')
    print('wrote ' + ', '.join(map(str, written)))
    return 0


def _write_circuit_csv(path: Path, result, airspring_names) -> None:
    names = list(result.outputs)
    with written_whole(path, newline='') as stream:
        writer = csv.writer(stream)
        motion = [f'{a}_{q}' for a in airspring_names for q in ('crushing_m',
                                                                 'crushing_rate_m_s')]
        writer.writerow(['time_s', *motion, *names])
        for k, t in enumerate(result.time_s):
            writer.writerow([f'{t:.6f}', *(f'{v:.9g}' for v in result.inputs[k]),
                             *(f'{result.outputs[n][k]:.9g}' for n in names)])


def main(args) -> int:
    if args.config is not None:
        raw = read_config(args.config)
        if 'circuit' in raw:
            _check_sampling(args)
            return _simulate_circuit(args, raw)
    raw, overrides, base = configuration_of(args, args.pipe_length)
    names = model_names_argument(args.model) if args.model else [base['model']]
    _check_sampling(args)
    signal = Sine(args.amplitude, args.frequency)
    duration = args.cycles * signal.period_s
    models = [build_model(validate(raw, {**overrides, 'model': name})) for name in names]
    for model in models:
        check_amplitude(model, args.amplitude)
    make_directory(args.out_dir, '--out-dir')
    if args.summary_json:
        make_directory(args.summary_json.parent, '--summary-json')
    results, summaries = [], {}
    for name, model in zip(names, models):
        result = simulate(model, signal, duration, args.step, args.method,
                          progress=progress_printer(name, args.quiet))
        results.append(result)
        summaries[name] = result.summary(signal.period_s)
        if summaries[name]['thermal_runaway']:
            print(f'warning: {summaries[name]["thermal_runaway"]}', file=sys.stderr)
    csv_path = args.out_dir / 'timeseries.csv'
    _write_csv(csv_path, results)
    written = [csv_path]
    if not args.no_plots:
        from ..figures import plot_comparison, plot_simulation
        title = (f'{args.amplitude * 1e3:g} mm at {args.frequency:g} Hz, '
                 f'L_p = {base["pipe.length_m"]:g} m')
        for result in results:
            written.append(plot_simulation(result, args.out_dir / f'{result.model}.png',
                                           f'{result.model}: {title}'))
        written.append(plot_comparison(results, args.out_dir / 'comparison.png',
                                       f'Last cycle, {title}', signal.period_s))
    _write_summary(args.summary_json, {
        'excitation': {'amplitude_m': args.amplitude, 'frequency_Hz': args.frequency,
                       'cycles': args.cycles, 'step_s': args.step},
        'models': summaries}, written)
    _print_summary_table(summaries)
    print('wrote ' + ', '.join(map(str, written)))
    return 0
