"""The ``pneumatic-suspension`` command: offline simulations and steady characteristics.

    pneumatic-suspension simulate --model all --frequency 10 --cycles 5
    pneumatic-suspension steady --pipe-length 1 0.5
    pneumatic-suspension graph --duration 2 --frequency 2 --bag out/graph/bag
    pneumatic-suspension replay out/graph/bag --out out/replayed
    pneumatic-suspension keys

Every command reads the same YAML configuration (Table 1 by default) through
:func:`pneumatic_suspension.config.load_model`.
"""
import argparse
import contextlib
import csv
import math
from pathlib import Path
import signal
import sys
import tempfile
import time

import yaml

from . import __version__
from .config import (MODEL_NAMES, SCHEMA, ConfigError, YamlLoader, build_model,
                     find_config_file, read_config,
                     validate)
from .excitation import SIGNAL_KINDS, Sine, per_airspring
from .extras import missing_extra
from .files import strict_json, write_text_whole, written_whole
from .recording.errors import BagError
from .physics.model import SUSPENSION_OUTPUTS, StateError
from .physics.pipe_models import PIPE_MODELS
from .simulation import METHODS, simulate
from .steady import pressure_ratios, steady_characteristic


def _parse_assignment(text: str):
    """``KEY=VALUE``, the value read as a YAML scalar, as in a configuration file."""
    key, sep, value = text.partition('=')
    if not sep:
        raise argparse.ArgumentTypeError(f'{text!r}: expected KEY=VALUE, e.g. pipe.diameter_m=0.02')
    try:
        parsed = yaml.load(value, Loader=YamlLoader) if value.strip() else value
    except yaml.YAMLError:
        parsed = value
    return key.strip(), value.strip() if isinstance(parsed, (list, dict)) else parsed


def _number(low: float, high: float, unit: str = '', low_open: bool = False,
            integer: bool = False):
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` if ``low_open``)."""
    def parse(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            value = None
        inside = value is not None and math.isfinite(value) and (
            value > low if low_open else value >= low) and value <= high
        if not inside:
            kind = 'an integer' if integer else 'a number'
            bracket = '(' if low_open else '['
            bounds = f'{low}, {high}' if integer else f'{low:g}, {high:g}'
            raise argparse.ArgumentTypeError(
                f'{text!r}: expected {kind} in {bracket}{bounds}]' + (f' {unit}' if unit else ''))
        return value
    return parse


def _model_names(text: str) -> list[str]:
    if text == 'all':
        return list(PIPE_MODELS)
    names = list(dict.fromkeys(name.strip() for name in text.split(',') if name.strip()))
    if not names:
        raise ConfigError(f'--model {text!r}: expected all or one or more of '
                          + ', '.join(MODEL_NAMES))
    for name in names:
        if name not in MODEL_NAMES:
            raise ConfigError(f'--model {name!r}: expected all or one of ' + ', '.join(MODEL_NAMES))
    return names


def _add_config_options(parser, several_pipe_lengths: bool = False):
    parser.add_argument('--config', type=path_argument, metavar='PATH',
                        help='YAML configuration (default: Table 1 of the paper, '
                             'config/paper_table1.yaml); `pneumatic-suspension keys` lists '
                             'its keys')
    parser.add_argument('--pipe-length', type=_number(0.0, 1000.0, 'm', low_open=True),
                        metavar='M',
                        nargs='+' if several_pipe_lengths else None,
                        help='pipe length L_p [m], replacing the configuration\'s'
                             + ('; several values give one curve each' if several_pipe_lengths
                                else ''))
    parser.add_argument('--set', type=_parse_assignment, action='append', default=[],
                        metavar='KEY=VALUE',
                        help='override any configuration key, e.g. --set pipe.diameter_m=0.02 '
                             '(repeatable)')


def _add_sine_options(parser, default_frequency: float = 1.0):
    parser.add_argument('--frequency', type=_number(0.0, 1000.0, 'Hz', low_open=True),
                        default=default_frequency, metavar='HZ',
                        help=f'sine frequency f [Hz] (default {default_frequency:g}; the paper '
                             'runs 1 and 10)')
    parser.add_argument('--amplitude', type=_number(0.0, 1.0, 'm'), default=0.02, metavar='M',
                        help='semi-amplitude A [m] (default 0.02, the paper\'s 20 mm); the '
                             'crushing must stay inside the bellow\'s stroke')


def _add_grid_options(parser, frequencies: str, cycles: int):
    """A sweep's excitations: --frequencies, --amplitudes, --cycles, --step."""
    parser.add_argument('--frequencies', default=frequencies, metavar='HZ,...',
                        help='excitation frequencies [Hz], comma-separated, or first:last:count '
                             f'log-spaced (default {frequencies})')
    parser.add_argument('--amplitudes', default='0.005', metavar='M,...',
                        help='crushing amplitudes [m], comma-separated (default 0.005)')
    parser.add_argument('--cycles', type=_number(2, 10_000, integer=True), default=cycles,
                        metavar='N', help=f'periods per point at least (default {cycles}); then '
                                          'until the last two agree, the last reported')
    parser.add_argument('--max-cycles', type=_number(2, 10_000, integer=True), default=50,
                        metavar='N', help='periods per point at most (default 50): a point '
                                          'still changing then is reported as not settled')
    parser.add_argument('--tolerance', type=_number(0.0, 1.0), default=1e-3, metavar='REL',
                        help='two cycles agree when their first harmonics F1/z1 differ by at '
                             'most this share of |F1/z1| (default 0.001: 0.1 %% of the '
                             'stiffness, 0.06 deg of the loss angle)')
    parser.add_argument('--step', type=_number(0.0, 0.01, 's', low_open=True), default=1e-3,
                        metavar='S', help='largest integration step [s] (default 0.001); a '
                                          'period is at least 200 steps')


def _add_circuit_sweep_options(parser, airspring_help: str):
    """A circuit's sweep: which airspring is characterised, how the others move."""
    parser.add_argument('--airspring', metavar='NAME', help='a circuit configuration: '
                        + airspring_help + '; its force over its crushing is reported')
    parser.add_argument('--gain', action='append', default=[], metavar='NAME=G',
                        help='a circuit configuration: drive airspring NAME with G times the '
                             'characterised one\'s sine (repeatable; 1R=-1: roll of bogie 1, '
                             '1R=1: its bounce); the others are held at rest')


def _add_vehicle_options(parser, vehicle_default: bool):
    """The coach and its track: --vehicle (a path; in ``graph``, optional: without it the
    graph is an excitation's), --speed-kmh, --track, --length-m."""
    default = find_config_file().parent / 'vehicle.yaml'
    if vehicle_default:
        parser.add_argument('--vehicle', type=path_argument, default=default, metavar='PATH',
                            help='the vehicle configuration (default config/vehicle.yaml)')
    else:
        parser.add_argument('--vehicle', type=path_argument, nargs='?', const=default, metavar='PATH',
                            help='a coach on its track drives the model instead of an '
                                 'excitation: the vehicle node in lockstep with the model node '
                                 'running its circuit (PATH default config/vehicle.yaml)')
    parser.add_argument('--speed-kmh', type=_number(1.0, 400.0, 'km/h'), default=160.0,
                        metavar='V', help='running speed [km/h] (default 160)')
    parser.add_argument('--track', default='erri_low', metavar='NAME',
                        help='irregularity spectrum: erri_low, erri_high (ERRI/ORE B176), '
                             'fra_1 ... fra_6 (FRA classes; default erri_low), or none (perfect '
                             'rails), on the ride\'s layout (a straight, a curve entered and '
                             'left by transitions, a twist)')
    parser.add_argument('--length-m', type=_number(1000.0, 100_000.0, 'm'),
                        default=3000.0, metavar='M', help='track length [m] (default 3000)')
    parser.add_argument('--track-file', type=path_argument, metavar='PATH',
                        help='a track of your own instead of --track and --length-m: its '
                             'layout and irregularities (a spectrum, or a measured CSV), as '
                             'config/track_example.yaml shows')


def _track_spec(args):
    """The ride's track of --track-file, or of --track on the ride's layout of --length-m."""
    from .vehicle.configuration import load_track
    from .vehicle.ride import named_track
    if args.track_file:
        _refuse_unused(args, {'track': 'erri_low', 'length_m': 3000.0},
                       'the track file gives the track (its layout and irregularities)')
        return load_track(args.track_file)
    try:
        return named_track(args.track, args.length_m)
    except ValueError as error:
        raise ConfigError(f'--{error}') from None


def _ride_steps(vehicle, track, speed_kmh: float) -> int:
    """The steps of a ride of 1 ms on the track of a TrackSpec (a ConfigError before any
    work if it is shorter than the coach or too long to record)."""
    from .vehicle.ride import planned_ride_steps
    try:
        return planned_ride_steps(vehicle, track, speed_kmh / 3.6, 1e-3)
    except ValueError as error:
        raise ConfigError(str(error)) from None


def _add_output_options(parser, what: str):
    parser.add_argument('--no-plots', action='store_true', help=f'skip {what}')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


def _progress_printer(label: str, quiet: bool):
    """Progress on stderr, at most once a second: runs shorter than that stay silent."""
    if quiet:
        return None
    started = time.perf_counter()
    last = [started]
    interactive = sys.stderr.isatty()

    def report(fraction):
        nonlocal started
        now = time.perf_counter()
        if fraction <= 0.0:         # the work starts now (after a compilation, say)
            started = last[0] = now
            return
        if now - last[0] < 1.0:
            return
        last[0] = now
        elapsed = now - started
        remaining = elapsed * (1.0 - fraction) / fraction
        start_of_line = '\r' if interactive else ''
        print(f'{start_of_line}  {label}: {100 * fraction:5.1f} % '
              f'({elapsed:.0f} s, about {remaining:.0f} s left)',
              end='' if interactive and fraction < 1.0 else '\n', file=sys.stderr, flush=True)
    return report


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
              f'{s["force_amplitude_N"] / 1e3:12.3f} {_cell(s["dynamic_stiffness_N_m"], 1e3, 12, 1)} '
              f'{_cell(s["loss_angle_deg"], 1.0, 10, 2)} {s["real_time_factor"]:11.1f}')


def _cell(value, scale: float, width: int, decimals: int) -> str:
    """A table cell: ``value / scale``, or a dash for what the run does not define (None)."""
    return f'{"-":>{width}s}' if value is None else f'{value / scale:{width}.{decimals}f}'



def _configuration(args, pipe_length=None, raw=None) -> tuple:
    """``(raw YAML, overrides, validated)`` of --config (``raw``, if it was read already),
    --set and a pipe length [m]."""
    raw = read_config(args.config) if raw is None else raw
    overrides = dict(args.set)
    if pipe_length is not None:
        overrides['pipe.length_m'] = pipe_length
    return raw, overrides, validate(raw, overrides)


def _check_amplitude(model, amplitude: float) -> None:
    """The sine's crushing ``[-A, A]`` inside every bellow's range, or a ConfigError naming
    --amplitude."""
    low = max(low for low, _ in model.crushing_ranges)
    high = min(high for _, high in model.crushing_ranges)
    if not (low <= -amplitude and amplitude <= high):
        keys = ('chambers.<bellow>.crushing_min_m and crushing_max_m' if model.input_size > 2
                else 'bellow.crushing_min_m and bellow.crushing_max_m')
        raise ConfigError(f'--amplitude {amplitude:g} m: the crushing must stay inside '
                          f'[{low:.6g}, {high:.6g}] m, where {model.name} is valid (the '
                          f'bellow\'s stroke: {keys})')


#: The longest offline run, in steps (about half a minute of computing; its outputs, kept
#: per step, about 2 GB: ten times more exhausted this machine in a fuzz run).
MAX_STEPS = 1_000_000
#: The most steps of all a sweep's points together (a quarter of an hour on two cores),
#: the most points, and the most values of one list option.
MAX_SWEEP_STEPS = 1_000_000_000
MAX_SWEEP_POINTS = 100_000
MAX_LIST_VALUES = 10_000


def path_argument(text: str) -> Path:
    """A path option's value: refused empty (``--out-dir ''`` would be the current folder,
    which nobody means by it)."""
    if not text.strip():
        raise argparse.ArgumentTypeError('an empty path: name a file or a folder (. for the '
                                         'current one)')
    return Path(text)


def _make_directory(path: Path, option: str) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ConfigError(f'{option} {path}: cannot make this directory '
                          f'({error.strerror or error})') from None


def _checked_png(path: Path, option: str = '--png') -> Path:
    """A figure's path, checked before the work: a file's name (not a directory, not
    empty) in a directory that takes a file; ``.png`` added to a name without a suffix,
    as matplotlib would."""
    if path.is_dir():
        raise ConfigError(f'{option} {path}: a directory; give the figure\'s file, e.g. '
                          'out/run.png')
    if not path.suffix:
        path = path.with_suffix('.png')
    _make_directory(path.parent, option)
    try:
        with tempfile.NamedTemporaryFile(dir=path.parent):
            pass
    except OSError as error:
        raise ConfigError(f'{option} {path}: cannot write in {path.parent} '
                          f'({error.strerror or error})') from None
    return path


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


def _refuse_one_airspring_options(args) -> None:
    """A ConfigError for an option of the paper's one airspring given with a circuit."""
    for option, given in (('--model', args.model), ('--pipe-length', args.pipe_length),
                          ('--set', args.set)):
        if given:
            raise ConfigError(f'{option}: for a one-airspring configuration; a circuit\'s '
                              'values are in its file')


def _simulate_circuit(args, raw) -> int:
    """``simulate`` of a circuit configuration: one sine per airspring, gains and phases."""
    from .circuit_config import build_circuit, circuit_section
    from .excitation import PerAirspring
    from .simulation import circuit_summary
    _refuse_one_airspring_options(args)
    vehicle = build_circuit(circuit_section(raw))
    count = len(vehicle.airspring_names)
    gains = per_airspring(args.gains or [1.0], '--gains', count)
    phases = per_airspring(args.phases or [0.0], '--phases', count)
    signal = PerAirspring(tuple(Sine(args.amplitude * g, args.frequency, phase_rad=p)
                                for g, p in zip(gains, phases)))
    for gain in gains:
        _check_amplitude(vehicle.circuit, abs(gain) * args.amplitude)
    _make_directory(args.out_dir, '--out-dir')
    if args.summary_json:
        _make_directory(args.summary_json.parent, '--summary-json')
    period = 1.0 / args.frequency
    result = simulate(vehicle.circuit, signal, args.cycles * period, args.step, args.method,
                      progress=_progress_printer('circuit', args.quiet))
    summary = circuit_summary(result, vehicle, period)
    csv_path = args.out_dir / 'timeseries.csv'
    _write_circuit_csv(csv_path, result, vehicle.airspring_names)
    written = [csv_path]
    if not args.no_plots:
        from .plotting import plot_circuit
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
              f'{s["force_amplitude_N"] / 1e3:12.3f} {_cell(s["dynamic_stiffness_N_m"], 1e3, 12, 1)}')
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


def command_simulate(args) -> int:
    if args.config is not None:
        raw = read_config(args.config)
        if 'circuit' in raw:
            _check_sampling(args)
            return _simulate_circuit(args, raw)
    raw, overrides, base = _configuration(args, args.pipe_length)
    names = _model_names(args.model) if args.model else [base['model']]
    _check_sampling(args)
    signal = Sine(args.amplitude, args.frequency)
    duration = args.cycles * signal.period_s
    models = [build_model(validate(raw, {**overrides, 'model': name})) for name in names]
    for model in models:
        _check_amplitude(model, args.amplitude)
    _make_directory(args.out_dir, '--out-dir')
    if args.summary_json:
        _make_directory(args.summary_json.parent, '--summary-json')
    results, summaries = [], {}
    for name, model in zip(names, models):
        result = simulate(model, signal, duration, args.step, args.method,
                          progress=_progress_printer(name, args.quiet))
        results.append(result)
        summaries[name] = result.summary(signal.period_s)
        if summaries[name]['thermal_runaway']:
            print(f'warning: {summaries[name]["thermal_runaway"]}', file=sys.stderr)
    csv_path = args.out_dir / 'timeseries.csv'
    _write_csv(csv_path, results)
    written = [csv_path]
    if not args.no_plots:
        from .plotting import plot_comparison, plot_simulation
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


def command_steady(args) -> int:
    raw, overrides, base = _configuration(args)       # each --pipe-length is a curve
    lengths = args.pipe_length or [base['pipe.length_m']]
    pipes = []
    for length in lengths:
        model = build_model(validate(raw, {**overrides, 'pipe.length_m': length,
                                           'model': 'fanno_algebraic'}))
        pipe = model.connectors[0].pipe
        pipes.append(steady_characteristic(pipe, model.gas, model.initial_pressure_Pa,
                                           model.initial_temperature_K,
                                           pressure_ratios(args.points)))
    for pipe in pipes:
        choked = [p for p in pipe['points'] if p['choked']]
        print(f'L_p = {pipe["pipe_length_m"]:g} m: lambda L/d = {pipe["friction_parameter"]:.4f}, '
              f'critical p2/p0 = {pipe["critical_pressure_ratio"]:.6f}, choked flow = '
              f'{choked[0]["mass_flow_fanno_kg_s"] if choked else math.nan:.5f} kg/s')
    written = []
    if args.json:
        _make_directory(args.json.parent, '--json')
        write_text_whole(args.json, strict_json({'pipes': pipes}))
        written.append(args.json)
    if not args.no_plots:
        from .plotting import plot_steady
        _make_directory(args.out_dir, '--out-dir')
        written.append(plot_steady(pipes, args.out_dir / 'steady.png', 'Steady pipe flow from '
                                   f'p0 = {base["initial_pressure_Pa"] / 1e5:g} bar'))
    if written:
        print('wrote ' + ', '.join(map(str, written)))
    return 0


def _model_configuration(args) -> tuple:
    """``(overrides, validated)`` of the configuration options and --model.

    Validated here, with the command line's own messages, before any node starts.
    """
    raw, overrides, _ = _configuration(args, args.pipe_length)
    if args.model:
        overrides['model'] = args.model
    return overrides, validate(raw, overrides)


def _check_namespace(namespace: str) -> None:
    """A ROS namespace, or a ConfigError naming --namespace (rclpy's own message is 3 lines)."""
    from rclpy.exceptions import NameValidationException
    from rclpy.validate_namespace import validate_namespace
    try:
        validate_namespace(namespace)
    except NameValidationException as error:
        reason = str(error).splitlines()[0].split(': ', 1)[-1].rstrip(':')
        raise ConfigError(f'--namespace {namespace!r}: {reason}; expected /name/... of letters, '
                          'digits and underscores') from None


def _graph_circuit(args, raw: dict, excitation: dict) -> tuple:
    """A circuit's graph: its airsprings in the excitation, the amplitude inside every
    stroke; returns the model's parameters and each airspring's bellow name."""
    from .circuit_config import build_circuit, circuit_section
    _refuse_one_airspring_options(args)
    vehicle = build_circuit(circuit_section(raw))
    _check_amplitude(vehicle.circuit, args.amplitude)
    excitation['airspring_names'] = list(vehicle.airspring_names)
    return {}, _bellow_names(vehicle)


def _bellow_names(vehicle) -> dict:
    """Each airspring's bellow chamber name, for a circuit's figures."""
    return {a: bellow.name for a, bellow in vehicle.bellows.items()}


def _signal_title(args) -> str:
    """The excitation's own parameters, as its signal reads them (a chirp's are not a sine's)."""
    if args.signal == 'sine':
        return f'sine, {args.amplitude * 1e3:g} mm, {args.frequency:g} Hz'
    if args.signal == 'chirp':       # the node's chirp: 0.5 to 20 Hz over 10 s by default
        return f'chirp, {args.amplitude * 1e3:g} mm, 0.5 to 20 Hz over 10 s'
    return f'{args.signal} (the excitation node\'s defaults)'


def _check_new_bag(bag: Path) -> None:
    if bag.exists():
        raise ValueError(f'--bag {bag} exists: give a new directory (a bag is never '
                         'overwritten)')


#: graph's options of an excitation, which a vehicle graph has no use for: their defaults.
_EXCITATION_OPTIONS = {'config': None, 'pipe_length': None, 'set': [], 'signal': 'sine',
                       'closed_loop': False, 'duration': 2.0, 'rate': 1000.0,
                       'frequency': 1.0, 'amplitude': 0.02}
#: graph's options of a vehicle, which an excitation's graph has no use for: their defaults.
_VEHICLE_OPTIONS = {'speed_kmh': 160.0, 'track': 'erri_low', 'length_m': 3000.0, 'seed': 0,
                    'summary_json': None, 'track_file': None}


def _refuse_unused(args, options: dict, why: str) -> None:
    """A ConfigError naming the first of ``options`` given (not at its default)."""
    for name, default in options.items():
        if getattr(args, name) != default:
            raise ConfigError(f'--{name.replace("_", "-")}: {why}')


def command_vehicle_graph(args) -> int:
    """``graph --vehicle``: the coach on its track, the model node, the recorder."""
    from .circuit_config import build_circuit, circuit_section
    from .graph import run_vehicle_graph
    from .vehicle.configuration import load_vehicle
    from .vehicle.ride import with_pipe_model
    _refuse_unused(args, _EXCITATION_OPTIONS, 'an excitation\'s option; with --vehicle the '
                                              'coach drives the model (its file names the '
                                              'circuit)')
    if args.model and args.model not in PIPE_MODELS:
        raise ConfigError(f'--model {args.model!r}: with --vehicle, a pipe model for every '
                          'pipe of the circuit: ' + ', '.join(PIPE_MODELS) + ' (the monolithic '
                          'ones: ride --models, offline)')
    track = _track_spec(args)
    if args.seed and not track.seeded:
        raise ConfigError(f'--seed {args.seed}: a {track.name} track has one realisation')
    _check_new_bag(args.bag)
    _check_namespace(args.namespace)
    png = _checked_png(args.png or args.bag.parent / f'{args.bag.name}.png')
    vehicle = load_vehicle(args.vehicle)
    raw = read_config(vehicle.circuit_path)
    bellows = _bellow_names(build_circuit(circuit_section(raw)))
    steps = _ride_steps(vehicle, track, args.speed_kmh)
    model_parameters = {}
    with tempfile.TemporaryDirectory() as directory:
        if args.model:           # the vehicle's circuit, its pipes of that model
            raw['circuit'] = with_pipe_model(circuit_section(raw), args.model)
            model_parameters['config_file'] = str(Path(directory) / 'circuit.yaml')
            Path(model_parameters['config_file']).write_text(yaml.safe_dump(raw),
                                                             encoding='utf-8')
        print(f'graph: vehicle ({args.vehicle}, {args.speed_kmh:g} km/h, '
              f'{track.layout.length_m:g} m of {track.name} track, {steps} steps) <-> '
              'pneumatic model (lockstep'
              + (f', {args.model}' if args.model else '') + ') -> recorder, real DDS',
              file=sys.stderr)
        result = run_vehicle_graph(
            args.bag, {'vehicle_file': str(args.vehicle.resolve()), 'speed_kmh': args.speed_kmh,
                       'seed': args.seed,
                       **({'track_file': str(args.track_file.resolve())} if args.track_file
                          else {'track': args.track, 'length_m': args.length_m})},
            model_parameters, namespace=args.namespace,
            progress=_progress_printer('vehicle', args.quiet))
    print(result.summary)
    written = [args.bag]
    if result.criteria and args.summary_json:
        args.summary_json.parent.mkdir(parents=True, exist_ok=True)
        write_text_whole(args.summary_json, strict_json(result.criteria))
        written.append(args.summary_json)
    if not args.no_plots and result.steps:
        from .plotting import plot_vehicle_bag
        written.append(plot_vehicle_bag(args.bag, png, f'Recorded vehicle graph: '
                                        f'{args.speed_kmh:g} km/h, {track.name} track', bellows))
    print(f'{result.steps} of {result.steps_of_the_run} steps; wrote '
          + ', '.join(map(str, written)))
    if result.failure:
        print(f'pneumatic-suspension graph: the vehicle stopped: {result.failure}',
              file=sys.stderr)
        return 1
    c = result.criteria
    print('Sperling Wz front/centre/rear ' + '/'.join(
        f'{c[f"sperling_wz_vertical_{p}"]:.3f}' for p in ('front', 'centre', 'rear'))
        + f'; Cc_z max {max(c[f"cc_z_max_{p}"] for p in ("front", "centre", "rear")):.3f} '
        f'm/s^2; dQ/Q0 max {c["dq_over_q_max"]:.3f}')
    return 0


def command_graph(args) -> int:
    from .graph import run_graph
    if args.vehicle is not None:
        return command_vehicle_graph(args)
    _refuse_unused(args, _VEHICLE_OPTIONS, 'a vehicle\'s option: give --vehicle')
    _check_new_bag(args.bag)
    if args.model and args.model not in MODEL_NAMES:
        raise ConfigError(f'--model {args.model!r}: expected one of ' + ', '.join(MODEL_NAMES))
    _check_namespace(args.namespace)
    if args.png:
        args.png = _checked_png(args.png)
    excitation = {'signal': args.signal, 'amplitude_m': args.amplitude,
                  'frequency_Hz': args.frequency, 'rate_hz': args.rate}
    raw = read_config(args.config) if args.config else {}
    if 'circuit' in raw:
        model_parameters, bellows = _graph_circuit(args, raw, excitation)
    else:
        overrides, config = _model_configuration(args)
        _check_amplitude(build_model(config), args.amplitude)
        # The validated values: a parameter declared as a double refuses the int 400000.
        model_parameters, bellows = {key: config[key] for key in overrides}, None
    if args.config:
        model_parameters['config_file'] = str(args.config.resolve())
    pacing = 'closed-loop' if args.closed_loop else f'{args.rate:g} Hz'
    print(f'graph: excitation ({args.signal}, {pacing}) -> pneumatic model '
          f'(lockstep) -> recorder, {args.duration:g} s, real DDS', file=sys.stderr)
    result = run_graph(args.bag, args.duration, model_parameters, excitation,
                       namespace=args.namespace,
                       progress=_progress_printer('excitation', args.quiet),
                       closed_loop=args.closed_loop)
    print(result.summary)
    if result.refused:
        print(f'warning: the model refused {result.refused} samples: {result.last_problem}',
              file=sys.stderr)
    written = [args.bag]
    if not args.no_plots:
        from .plotting import plot_bag, plot_circuit_bag
        png = args.png or args.bag.parent / f'{args.bag.name}.png'
        title = f'Recorded graph: {_signal_title(args)}'
        written.append(plot_circuit_bag(args.bag, png, title, bellows) if bellows
                       else plot_bag(args.bag, png, title))
    print(f'{result.samples} samples, {result.answers} answers; wrote '
          + ', '.join(map(str, written)))
    shortfall = result.shortfall()
    if shortfall:
        print(f'pneumatic-suspension graph: {shortfall}; under load, --closed-loop loses none',
              file=sys.stderr)
        return 1
    return 0


def _number_list(text: str, option: str, low: float, high: float, unit: str) -> list:
    """``0.1,0.3,1`` or ``0.1:10:9`` (nine log-spaced values): finite numbers in range."""
    try:
        if text.count(':') == 2:
            first, last, count = text.split(':')
            if int(count) < 1 or float(first) <= 0.0 or float(last) <= 0.0:
                raise ValueError
            first, last, count = float(first), float(last), int(count)
            if count > MAX_LIST_VALUES:
                raise ValueError
            values = [first * (last / first) ** (k / max(count - 1, 1)) for k in range(count)]
        else:
            values = [float(v) for v in text.split(',') if v.strip()]
    except ValueError:
        values = []
    if (not values or len(values) > MAX_LIST_VALUES
            or not all(math.isfinite(v) and low <= v <= high for v in values)):
        raise ConfigError(f'{option} {text!r}: expected numbers in [{low:g}, {high:g}] {unit}, '
                          'comma-separated (0.1,0.3,1) or first:last:count, log-spaced '
                          f'(0.1:10:9), at most {MAX_LIST_VALUES}')
    return [float(v) for v in values]


def _varied(assignments) -> dict:
    """``--vary KEY=V1,V2`` -> ``{key: [values]}``, each key of the schema, each value number."""
    varied = {}
    known = {key.path for key in SCHEMA}
    for text in assignments:
        key, _, values = text.partition('=')
        key = key.strip()
        if key not in known or key == 'model':
            raise ConfigError(f'--vary {text!r}: {key!r} is not a configuration key '
                              '(pneumatic-suspension keys lists them; --model sweeps models)')
        varied[key] = _number_list(values, f'--vary {key}', -math.inf, math.inf, '')
    return varied


@contextlib.contextmanager
def _dask_client(args):
    """A Dask client of --scheduler, of a local cluster of --dask-local-workers processes, or
    None (the sweep runs here)."""
    if not (args.scheduler or args.dask_local_workers):
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ConfigError('--scheduler and --dask-local-workers need Dask: pip install '
                          '"pneumatic_suspension[dask]" (dask[distributed])') from None
    if args.scheduler:
        try:
            client = Client(args.scheduler, timeout=30)
        except (OSError, TimeoutError) as error:
            raise ConfigError(f'--scheduler {args.scheduler}: no Dask scheduler there '
                              f'({error})') from None
        with client:
            yield client
        return
    with LocalCluster(n_workers=args.dask_local_workers, threads_per_worker=1,
                      processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client


def _settling(args):
    """The sweep's :class:`~.sweep.Settling` of --cycles, --max-cycles and --tolerance."""
    from .sweep import Settling
    if args.max_cycles < args.cycles:
        raise ConfigError(f'--max-cycles {args.max_cycles}: fewer than --cycles {args.cycles}')
    return Settling(args.cycles, args.max_cycles, args.tolerance)


def _sweep_grid(args, raw) -> tuple:
    """``(points, overrides, varied, gains, models)`` of a sweep's or a fit's options: the
    grid, the changes to the configuration, the circuit's gains, and the models it builds
    (every point's configuration and amplitude checked before the first step)."""
    from .sweep import grid
    frequencies = _number_list(args.frequencies, '--frequencies', 1e-4, 1e3, 'Hz')
    amplitudes = _number_list(args.amplitudes, '--amplitudes', 1e-6, 1.0, 'm')
    if 'circuit' in raw:
        return _circuit_grid(args, raw, frequencies, amplitudes)
    if args.airspring or args.gain:
        raise ConfigError('--airspring and --gain: for a circuit configuration (--config '
                          'config/car.yaml); Table 1 has one airspring')
    raw, overrides, base = _configuration(args, args.pipe_length, raw)
    names = _model_names(args.model) if args.model else [base['model']]
    varied = _varied(getattr(args, 'vary', []))
    count = len(names) * len(frequencies) * len(amplitudes) * math.prod(
        len(v) for v in varied.values())
    if count > MAX_SWEEP_POINTS:
        raise ConfigError(f'{count} points: more than {MAX_SWEEP_POINTS}; fewer values')
    points = grid(names, frequencies, amplitudes, varied)
    models = []
    for point in points:
        models.append(build_model(validate(raw, {**overrides, 'model': point.model,
                                                 **dict(point.values)})))
        _check_amplitude(models[-1], point.amplitude_m)
    return points, overrides, varied, {}, models


def _circuit_grid(args, raw, frequencies, amplitudes) -> tuple:
    """:func:`_sweep_grid` of a circuit: its airsprings of --airspring (all by default), the
    others held or driven by --gain."""
    from .circuit_config import build_circuit, circuit_section
    from .sweep import CIRCUIT, grid
    _refuse_one_airspring_options(args)
    if getattr(args, 'vary', None):
        raise ConfigError('--vary: for a one-airspring configuration; a circuit\'s values are '
                          'in its file (a file per variant)')
    vehicle = build_circuit(circuit_section(raw))
    known = vehicle.airspring_names
    gains = {}
    for text in args.gain:
        name, _, value = text.partition('=')
        name = name.strip()
        try:
            gain = float(value)
        except ValueError:
            gain = math.nan
        if name not in known or not (math.isfinite(gain) and abs(gain) <= 10.0):
            raise ConfigError(f'--gain {text!r}: expected NAME=G, an airspring of this circuit '
                              f'({", ".join(known)}) and a factor in [-10, 10]')
        gains[name] = gain
    # By default every airspring not driven by a gain, each in turn.
    names = ([n.strip() for n in args.airspring.split(',') if n.strip()] if args.airspring
             else [n for n in known if n not in gains])
    if args.airspring and not names:
        raise ConfigError(f'--airspring {args.airspring!r}: expected airspring names, '
                          f'comma-separated, of {", ".join(known)}')
    for name in names:
        if name not in known:
            raise ConfigError(f'--airspring {name}: not an airspring of this circuit; its '
                              f'airsprings are {", ".join(known)}')
        if name in gains:
            raise ConfigError(f'--gain {name}={gains[name]:g}: {name} is characterised '
                              '(--airspring); a gain drives one of the others')
    if not names:
        raise ConfigError('--gain: every airspring has a gain; leave one to characterise')
    largest = max([1.0, *map(abs, gains.values())])
    for amplitude in amplitudes:
        try:
            _check_amplitude(vehicle.circuit, largest * amplitude)
        except ConfigError as error:
            if largest == 1.0:
                raise
            raise ConfigError(f'{error} (--amplitudes {amplitude:g} m times --gain '
                              f'{largest:g})') from None
    points = grid([CIRCUIT], frequencies, amplitudes, airsprings=names)
    return points, {}, {}, gains, [vehicle.circuit]


def _check_sweep_size(points, models: int, settling, step_s: float) -> float:
    """The sweep's steps at most (every point to --max-cycles), refused beyond the limits."""
    from .sweep import steps_per_period
    frequencies = {p.frequency_Hz for p in points}
    steps = sum(settling.max_cycles * steps_per_period(f, step_s) for f in frequencies) * models
    if steps > MAX_STEPS:
        raise ConfigError(f'{steps:.3g} steps: more than {MAX_STEPS:.0e}; fewer --max-cycles or '
                          'a higher lowest frequency')
    work = sum(settling.max_cycles * steps_per_period(p.frequency_Hz, step_s) for p in points)
    if work > MAX_SWEEP_STEPS:
        raise ConfigError(f'{len(points)} points, {work:.3g} steps in all: more than '
                          f'{MAX_SWEEP_STEPS:.0e} (hours of computing); fewer values, cycles '
                          'or points, or --scheduler a cluster and split the sweep')
    return steps


def _warn_unsettled(results, settling, models, where: str = 'sweep.csv says settled False') -> None:
    """One warning for the points whose last two cycles did not agree, and why it may be."""
    from .sweep import unsettled
    loose = unsettled(results)
    if not loose:
        return
    worst = max(loose, key=lambda r: r.row['cycle_change']).row
    adiabatic = any(c.heat_exchange.coefficient_W_m2K == 0.0 and not c.boundary_pressure_Pa
                    for model in models for c in getattr(model, 'chambers', ()))
    why = ('adiabatic chambers (a heat transfer coefficient of 0, as in Table 1) heat up from '
           'the flow\'s friction cycle after cycle and have no periodic steady state: give '
           'them heat exchange (heat_transfer_coefficient_W_m2K), or read these as transients; '
           if adiabatic else 'more --max-cycles, or a larger --tolerance; ')
    print(f'warning: {len(loose)} of {len(results)} points did not settle in '
          f'{settling.max_cycles} cycles (their last two cycles differ by up to '
          f'{100 * worst["cycle_change"]:.2g} % of |F1/z1|, at {worst["frequency_Hz"]:g} Hz, '
          f'{worst["amplitude_m"] * 1e3:g} mm): {why}{where}',
          file=sys.stderr)


def _row_label(row: dict) -> str:
    return f'airspring {row["airspring"]}' if row.get('airspring') else row['model']


def command_sweep(args) -> int:
    from .sweep import run_sweep
    settling = _settling(args)
    raw = read_config(args.config)
    points, overrides, varied, gains, models = _sweep_grid(args, raw)
    names = {p.model for p in points}
    steps = _check_sweep_size(points, len(names), settling, args.step)
    _make_directory(args.out_dir, '--out-dir')
    print(f'sweep: {len(points)} points, {steps:.3g} steps at most ({settling.min_cycles} to '
          f'{settling.max_cycles} cycles a point)', file=sys.stderr)
    with _dask_client(args) as client:
        results = run_sweep(raw, points, settling, args.step, overrides,
                            progress=_progress_printer('sweep', args.quiet), client=client,
                            gains=gains)
    csv_path = args.out_dir / 'sweep.csv'
    columns = list(results[0].row)
    with written_whole(csv_path, newline='') as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        for result in results:
            writer.writerow({k: ('' if v is None else v) for k, v in result.row.items()})
    written = [csv_path]
    if not args.no_plots:
        from .plotting import plot_sweep
        written += plot_sweep(results, list(varied), args.out_dir)
    print(f'{"model":28s} {"f [Hz]":>8s} {"A [mm]":>7s} {"k_dyn [kN/m]":>12s} '
          f'{"loss [deg]":>10s} {"cycles":>6s}')
    for result in results:
        row = result.row
        print(f'{_row_label(row):28s} {row["frequency_Hz"]:8.3g} {row["amplitude_m"] * 1e3:7.3g} '
              f'{_cell(row["dynamic_stiffness_N_m"], 1e3, 12, 1)} '
              f'{_cell(row["loss_angle_deg"], 1.0, 10, 2)} {row["cycles"]:6d}'
              + ('' if row['settled'] else ' not settled')
              + ''.join(f' {k}={row[k]:g}' for k in varied))
    _warn_unsettled(results, settling, models)
    print('wrote ' + ', '.join(map(str, written)))
    return 0


def command_fit(args) -> int:
    from .fit import fit_equivalent_mechanical
    from .sweep import run_sweep
    settling = _settling(args)
    raw = read_config(args.config)
    points, overrides, _, gains, models = _sweep_grid(args, raw)
    if 'circuit' in raw:               # one airspring of the circuit, carried away
        from .circuit_config import airspring_configuration, build_circuit, circuit_section
        names = sorted({p.airspring for p in points})
        if len(names) != 1:
            raise ConfigError('--airspring: fit characterises one airspring of the circuit; '
                              'give one of ' + ', '.join(names))
        fitted_raw = airspring_configuration(build_circuit(circuit_section(raw)), names[0])
        fitted_overrides, subject = {}, f'airspring {names[0]} of {args.config}'
    else:
        subject = points[0].model
        if len({p.model for p in points}) != 1 or subject == 'equivalent_mechanical':
            raise ConfigError(f'--model {args.model or subject!r}: expected the nonlinear model '
                              'to fit to, one of ' + ', '.join(
                                  n for n in MODEL_NAMES if n != 'equivalent_mechanical'))
        fitted_raw, fitted_overrides = raw, overrides
    _check_sweep_size(points, 1, settling, args.step)
    if args.out.exists() and args.out.is_dir():
        raise ConfigError(f'--out {args.out}: a directory; give the configuration file to write')
    _make_directory(args.out.parent, '--out')
    if args.png:
        args.png = _checked_png(args.png)
    print(f'fit: the sweep of {subject} ({len(points)} points)', file=sys.stderr)
    sweep = run_sweep(raw, points, settling, args.step, overrides,
                      progress=_progress_printer('sweep', args.quiet), gains=gains)
    _warn_unsettled(sweep, settling, models, 'the fit takes their last cycles')
    targets = [(r.row['frequency_Hz'], r.row['amplitude_m'], r.row['dynamic_stiffness_N_m'],
                r.row['loss_angle_deg']) for r in sweep]
    if not all(math.isfinite(t[2]) and math.isfinite(t[3]) for t in targets):
        raise ConfigError('the sweep has points without a first harmonic: give amplitudes > 0')
    # The equivalent model's points cycle as long as the sweep's did at their frequency.
    cycles = {}
    for result in sweep:
        frequency = result.row['frequency_Hz']
        cycles[frequency] = max(cycles.get(frequency, 0), result.row['cycles'])
    print('fit: least squares of the equivalent mechanical model', file=sys.stderr)
    fit = fit_equivalent_mechanical(fitted_raw, targets, cycles, args.step, fitted_overrides)
    _write_fitted_configuration(args.out, fitted_raw, fitted_overrides, fit, subject, args)
    if args.png:
        from .plotting import plot_fit
        print(f'wrote {plot_fit(fit.points, args.png, f"Equivalent mechanical fitted to {subject}")}')
    print(f'{"f [Hz]":>8s} {"A [mm]":>7s} {"k target":>10s} {"k fit":>10s} '
          f'{"loss target":>11s} {"loss fit":>9s}   (kN/m, deg)')
    for f, a, k, fk, loss, fl in fit.points:
        print(f'{f:8.3g} {a * 1e3:7.3g} {k / 1e3:10.1f} {fk / 1e3:10.1f} {loss:11.2f} '
              f'{fl:9.2f}')
    print(f'fit error: stiffness {100 * fit.stiffness_rms_error:.2f} % rms, loss angle '
          f'{fit.loss_angle_rms_error_deg:.2f} deg rms ({fit.evaluations} evaluations)')
    print(f'wrote {args.out}')
    return 0


def _write_fitted_configuration(path: Path, raw: dict, overrides: dict, fit, model: str,
                                args) -> None:
    """The configuration with the fitted equivalent mechanical model, its fit error on top."""
    import copy
    fitted = copy.deepcopy(raw)
    for key, value in overrides.items():          # --set and --pipe-length, kept
        section, _, name = key.rpartition('.')
        (fitted.setdefault(section, {}) if section else fitted)[name] = value
    fitted['model'] = 'equivalent_mechanical'
    section = fitted.setdefault('equivalent_mechanical', {})
    for key, value in fit.parameters.items():
        section[key.split('.', 1)[1]] = float(f'{value:.6g}')
    header = (f'# The equivalent mechanical model fitted (pneumatic-suspension fit) to a sweep of\n'
              f'# {model}: frequencies {args.frequencies} Hz, amplitudes {args.amplitudes} m,\n'
              f'# {args.cycles} to {args.max_cycles} cycles each. Fit error: stiffness '
              f'{100 * fit.stiffness_rms_error:.2f} % rms, loss angle '
              f'{fit.loss_angle_rms_error_deg:.2f} deg rms.\n')
    if args.gain:
        header += f'# The other airsprings driven: {", ".join(args.gain)} (the rest held).\n'
    write_text_whole(path, header + yaml.safe_dump(fitted, sort_keys=False))


def command_ride(args) -> int:
    from .circuit_config import circuit_section
    from .vehicle.configuration import load_vehicle
    from .vehicle.ride import (RIDE_MODELS, SETTLE_S, not_computed, paired_differences,
                               ride_study)
    vehicle = load_vehicle(args.vehicle)
    raw = circuit_section(read_config(vehicle.circuit_path))
    models = list(RIDE_MODELS) if args.models == 'all' else list(dict.fromkeys(
        m.strip() for m in args.models.split(',') if m.strip()))
    for model in models or ['']:
        if model not in RIDE_MODELS:
            raise ConfigError(f'--models {model!r}: expected all or some of '
                              + ', '.join(RIDE_MODELS))
    track = _track_spec(args)                         # checked before the work
    length = track.layout.length_m
    _ride_steps(vehicle, track, args.speed_kmh)
    if args.seeds > 1 and not track.seeded:
        raise ConfigError(f'--seeds {args.seeds}: a {track.name} track has one realisation; '
                          'give --seeds 1')
    _make_directory(args.out_dir, '--out-dir')
    _remove_earlier_ride(args.out_dir)
    speed = args.speed_kmh / 3.6
    seconds = length / speed
    print(f'ride: {len(models)} model(s) x {args.seeds} seed(s), {length:g} m of '
          f'{track.name} track at {args.speed_kmh:g} km/h ({seconds:.0f} s each)',
          file=sys.stderr)
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    studies = ride_study(vehicle, raw, models, track, speed, args.seeds, say=say)
    # What the run ran, in every output: a file or figure names its run.
    ran = {'circuit': str(vehicle.circuit_path), 'track': track.name,
           'speed_kmh': args.speed_kmh, 'length_m': length}
    rows = [{**ran, **study.summary()} for study in studies]
    csv_path = args.out_dir / 'ride.csv'
    with written_whole(csv_path, newline='') as stream:
        writer = csv.DictWriter(stream, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    reference = 'fanno_differential' if 'fanno_differential' in models else models[0]
    differences = paired_differences(studies, reference)
    unscored = not_computed(studies[0].criteria[0], seconds - SETTLE_S)
    json_path = write_text_whole(args.out_dir / 'ride.json', strict_json({
        **ran, 'vehicle': str(args.vehicle),
        'track_file': str(args.track_file) if args.track_file else None,
        'seeds': args.seeds, 'models_ridden': models,
        'not_computed': unscored,
        'paired_differences': {'reference': reference, 'models': differences},
        'models': {study.model: {'summary': row, 'per_seed': study.criteria}
                   for study, row in zip(studies, rows)}}))
    written = [csv_path, json_path]
    if not args.no_plots:
        from .plotting import plot_ride
        written += plot_ride(studies, track.layout, args.out_dir, differences, reference,
                             run_label=f'{vehicle.circuit_path.name}, {track.name} track, '
                             f'{length:g} m at {args.speed_kmh:g} km/h, {args.seeds} seed(s)')
    print(f'{"model":28s} {"Wz front":>8s} {"centre":>7s} {"rear":>7s} {"Cc_z max":>8s} '
          f'{"dQ/Q max":>8s} {"x real time":>11s}')
    for row in rows:
        print(f'{row["model"]:28s} {row["sperling_wz_vertical_front"]:8.3f} '
              f'{row["sperling_wz_vertical_centre"]:7.3f} {row["sperling_wz_vertical_rear"]:7.3f} '
              f'{max(row[f"cc_z_max_{p}"] for p in ("front", "centre", "rear")):8.3f} '
              f'{row["dq_over_q_max"]:8.3f} {row["real_time_factor"]:11.1f}')
    if differences:
        print(f'differences from {reference} on the same seeds (mean, and its spread over the '
              'seeds where there are several):')
        for model, values in differences.items():
            print(f'  {model:26s} ' + ', '.join(
                f'{name} {mean:+.4f}' + (f' ({spread:.4f})' if spread is not None else '')
                for name, (mean, spread) in values.items()
                if name in ('sperling_wz_vertical_front', 'sperling_wz_vertical_centre',
                            'cc_z_max_centre', 'dq_over_q_max')))
    for name, why in unscored.items():
        print(f'{name}: not computed (null in ride.json): {why}', file=sys.stderr)
    print('wrote ' + ', '.join(map(str, written)))
    return 0


def _remove_earlier_ride(directory: Path) -> None:
    """The outputs an earlier ride left in ``directory``: gone before this one writes its
    own, so that none of them sits beside this run's as if it were of it."""
    from .plotting import RIDE_FIGURES
    for name in ('ride.csv', 'ride.json', *RIDE_FIGURES):
        (directory / name).unlink(missing_ok=True)


def command_replay(args) -> int:
    from .replay import replay
    if args.out.exists():
        raise ValueError(f'--out {args.out} exists: give a new directory')
    raw = read_config(args.config) if args.config else {}
    vehicle = None
    if 'circuit' in raw:            # a car's bag: every airspring by name
        from .circuit_config import build_circuit, circuit_section
        _refuse_one_airspring_options(args)
        if args.airspring_name:
            raise ConfigError('--airspring-name: for one airspring; a circuit\'s airsprings '
                              'are read by their names')
        vehicle = build_circuit(circuit_section(raw))
        model = vehicle.circuit
    else:
        model = build_model(_model_configuration(args)[1])
    if args.png:
        args.png = _checked_png(args.png)
    result = replay(args.bag, args.out, model, topic=args.topic,
                    airspring_name=args.airspring_name,
                    progress=_progress_printer('replay', args.quiet), vehicle=vehicle,
                    say=lambda line: print(line, file=sys.stderr))
    print(result.summary)
    print(f'{result.samples} samples, {result.simulated_s:.3f} s simulated in '
          f'{result.wall_s:.3f} s ({result.real_time_factor:.0f} x real time)')
    if args.png:
        from .plotting import plot_bag, plot_circuit_bag
        title = f'Replayed: {args.bag.name}, {model.name}'
        written = (plot_circuit_bag(args.out, args.png, title, _bellow_names(vehicle))
                   if vehicle else plot_bag(args.out, args.png, title))
        print(f'wrote {written}')
    if result.refused:
        print(f'warning: {result.refused} samples refused, without outputs in {args.out} '
              f'(the first: {result.first_refusal})', file=sys.stderr)
    return 0


def command_info(args) -> int:
    from .recording.info import bag_info
    print(bag_info(args.bag).describe())
    return 0


def command_reindex(args) -> int:
    from .recording.reindex import reindex
    repairs = reindex(args.bag)
    for repair in repairs:
        print(repair.describe())
    print(f'wrote {args.bag / "metadata.yaml"}')
    if not any(repair.messages for repair in repairs):
        print(f'pneumatic-suspension reindex: {args.bag} holds no message: nothing was '
              'published to it, or its recorder was stopped before its first chunk reached '
              'the disk (half a second after its first message)', file=sys.stderr)
        return 1
    return 0


def _print_keys(keys, prefix: str = '') -> None:
    for key in keys:
        default = 'required' if key.required else (
            'derived or optional' if key.default is None else f'default {key.default!r}')
        accepted = key.accepted() if key.choices or key.minimum is not None or \
            key.maximum is not None else 'as its description says'
        print(f'{prefix}{key.path:46s} {accepted:32s} {default}\n    {key.description}')


def command_fmu(args) -> int:
    if args.fmi == '3':
        raise ConfigError('--fmi 3: FMI 3 is not built yet; --fmi 2 '
                          'co-simulation FMUs run in every FMI 3 importer that takes FMI 2')
    if args.out.suffix != '.fmu':
        raise ConfigError(f'--out {args.out}: expected a path ending in .fmu')
    if args.out.exists():
        raise ConfigError(f'--out {args.out} exists: give a new path (an FMU is never '
                          'overwritten)')
    if args.model and args.model not in MODEL_NAMES:
        raise ConfigError(f'--model {args.model!r}: expected one of ' + ', '.join(MODEL_NAMES))
    _make_directory(args.out.parent, '--out')
    from .fmi.build import build_fmu
    config = args.config or find_config_file()
    path = build_fmu(config, args.out, args.model)
    print(f'wrote {path} ({path.stat().st_size / 1e3:.0f} kB): FMI 2.0 co-simulation of '
          f'{config}; it runs in a Python host (FMPy, libcosimpy) with this package installed')
    return 0


def command_keys(args) -> int:
    from .circuit_config import CHAMBER_KEYS, CONNECTOR_KEYS
    print('A one-airspring configuration (config/paper_table1.yaml):\n')
    _print_keys(SCHEMA)
    print('\nA circuit configuration (config/car.yaml): circuit: chambers, connectors, '
          'airsprings.\nEach chamber and connector has a kind and the keys of its kind:')
    for section, kinds in (('chambers', CHAMBER_KEYS), ('connectors', CONNECTOR_KEYS)):
        for kind, keys in kinds.items():
            print(f'\n{section}.<name>: kind {kind}')
            _print_keys(keys, '  ')
    print('\nairsprings.<JointState name>: <its bellow>, in the order of the input pairs')
    from .vehicle.configuration import SEGMENT_KEYS, VEHICLE_KEYS
    print('\nA vehicle configuration (config/vehicle.yaml): vehicle:')
    _print_keys(VEHICLE_KEYS, '  ')
    print('\nA track file (config/track_example.yaml): track:\n  layout: a list of segments '
          'from the start, each:')
    for key, description in SEGMENT_KEYS.items():
        print(f'    {key}: {description}')
    print('  irregularities: none, a spectrum (erri_low, erri_high, fra_1 ... fra_6; seeded), '
          'or {csv: PATH} of a measured track (distance_m,left_m,right_m, a header line)')
    return 0


def command_compile(args) -> int:
    from .compilation import compile_models, shipped_models
    models = [(str(path), _model_of_file(path)) for path in args.config] if args.config \
        else shipped_models()
    print('compiling into numba\'s cache (seconds each; a warm cache takes a fraction of one):',
          file=sys.stderr)
    seconds = compile_models(models, say=lambda line: print(line, file=sys.stderr))
    print(f'compiled in {seconds:.1f} s')
    return 0


def _model_of_file(path):
    """The model of a configuration file, one airspring or a circuit, read once; a mistake
    names the file (several may be given)."""
    from .circuit_config import build_circuit, circuit_section
    try:
        raw = read_config(path)
        return (build_circuit(circuit_section(raw)).circuit if 'circuit' in raw
                else build_model(validate(raw)))
    except ConfigError as error:
        message = str(error)
        raise ConfigError(message if message.startswith(str(path)) else f'{path}: {message}') \
            from None


class _Parser(argparse.ArgumentParser):
    """argparse, but a mistake is one line (the usage stays in --help)."""

    def error(self, message):
        self.exit(2, f'{self.prog}: error: {message} (see {self.prog} --help)\n')


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog='pneumatic-suspension',
        description='Railway pneumatic suspension models (bellow, pipe, tank) after Docquier, '
                    'Fisette and Jeanmart. SI units throughout.')
    parser.add_argument('--version', action='version', version=f'%(prog)s {__version__}')
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')

    sim = commands.add_parser(
        'simulate', help='the paper\'s excitation test: a sinusoidal crushing of the bellow',
        description='Drive the bellow with z(t) = A sin(2 pi f t) and integrate the selected '
                    'models with the real-time fixed-step stepper (or the solve_ivp reference). '
                    'Writes timeseries.csv, one PNG per model and comparison.png into --out-dir '
                    'and prints a summary of the last cycle.')
    _add_config_options(sim)
    sim.add_argument('--model', metavar='NAME|all',
                     help='model(s) to run, comma-separated: ' + ', '.join(MODEL_NAMES)
                          + '; all = the four pipe models (default: the configuration\'s model)')
    _add_sine_options(sim)
    sim.add_argument('--gains', type=_number(-10.0, 10.0), nargs='+', metavar='G',
                     help='a circuit configuration: per airspring, the factor on the sine '
                          '(one value: the same for all; 1 -1: left and right in opposite '
                          'phase)')
    sim.add_argument('--phases', type=_number(-100.0, 100.0, 'rad'), nargs='+', metavar='RAD',
                     help='a circuit configuration: per airspring, the sine\'s phase [rad]')
    sim.add_argument('--cycles', type=_number(1, 1_000_000, integer=True), default=5,
                     metavar='N',
                     help='number of excitation periods to simulate (default 5); the summary '
                          'evaluates the last one')
    sim.add_argument('--step', type=_number(0.0, 0.1, 's', low_open=True), default=1e-3,
                     metavar='S',
                     help='fixed integration step and output interval [s] (default 0.001, 1 kHz)')
    sim.add_argument('--method', choices=METHODS, default='auto',
                     help='auto: the L-stable ROS2 for models that can be stiff (all of them '
                          'today), RK4 otherwise; rk4: explicit 4th order, for non-stiff cases; '
                          'reference: scipy solve_ivp at rtol 1e-10')
    sim.add_argument('--out-dir', type=path_argument, default=Path('out/simulate'), metavar='DIR',
                     help='directory for the CSV and the figures (default out/simulate)')
    sim.add_argument('--summary-json', type=path_argument, metavar='PATH',
                     help='write the last-cycle summary per model as JSON')
    _add_output_options(sim, 'the PNG figures')
    sim.set_defaults(run=command_simulate)

    sweep = commands.add_parser(
        'sweep', help='frequency characterisation: dynamic stiffness and loss angle over a grid',
        description='Drive the airspring with A sin(2 pi f t) at every frequency, amplitude '
                    'and combination of --vary values, for --cycles periods, and report the '
                    'last one: dynamic stiffness and loss angle (the first harmonic of the force '
                    'over the crushing), force amplitude, peak pressures and flow, the '
                    'force-displacement loop. The points of one frequency are stepped together '
                    'on both cores. Writes sweep.csv, sweep.png and loops.png into --out-dir.')
    _add_config_options(sweep)
    sweep.add_argument('--model', metavar='NAME|all',
                       help='model(s), comma-separated: ' + ', '.join(MODEL_NAMES)
                            + '; all = the four pipe models (default: the configuration\'s)')
    _add_grid_options(sweep, '0.1,0.3,1,3,10', cycles=5)
    _add_circuit_sweep_options(sweep, 'airspring(s) to characterise, comma-separated '
                                      '(default: each in turn)')
    sweep.add_argument('--vary', action='append', default=[], metavar='KEY=V1,V2,...',
                       help='a configuration key and its values, e.g. '
                            '--vary pipe.diameter_m=0.012,0.018,0.025 (repeatable: the grid '
                            'of all combinations); the key\'s unit is in its name')
    sweep.add_argument('--scheduler', metavar='ADDRESS',
                       help='run the points on this Dask scheduler (tcp://host:8786); '
                            'the same numbers as here')
    sweep.add_argument('--dask-local-workers', type=_number(1, 256, integer=True),
                       metavar='N', help='start a local Dask cluster of N processes for it')
    sweep.add_argument('--out-dir', type=path_argument, default=Path('out/sweep'), metavar='DIR',
                       help='directory for sweep.csv and the figures (default out/sweep)')
    _add_output_options(sweep, 'the figures')
    sweep.set_defaults(run=command_sweep)

    fit = commands.add_parser(
        'fit', help='the equivalent mechanical model fitted to a sweep of a nonlinear one',
        description='Sweep the nonlinear model (a pipe model and its chambers, or the '
                    'oscillating air mass) over --frequencies and --amplitudes, then fit the '
                    'Berg-type equivalent mechanical model (k1, k2, M, c; scipy least squares '
                    'on the dynamic stiffness and loss angle, from its linearisation of the '
                    'geometry) and write it as a configuration (model: equivalent_mechanical) '
                    'with the fit error: the linear element a multibody code takes.')
    _add_config_options(fit)
    fit.add_argument('--model', metavar='NAME',
                     help='the nonlinear model to fit to (default: the configuration\'s)')
    _add_grid_options(fit, '0.3,1,3,10', cycles=3)
    _add_circuit_sweep_options(fit, 'the airspring to fit, one joined to its reservoir by a '
                                    'pipe (the fit starts from its linearisation)')
    fit.add_argument('--out', type=path_argument, default=Path('out/fit/equivalent_mechanical.yaml'),
                     metavar='PATH', help='the fitted configuration to write '
                                          '(default out/fit/equivalent_mechanical.yaml)')
    fit.add_argument('--png', type=path_argument, metavar='PATH',
                     help='also a figure of the fit against the sweep (stiffness and loss '
                          'angle over frequency)')
    fit.add_argument('--quiet', action='store_true', help='no progress output')
    fit.set_defaults(run=command_fit)

    steady = commands.add_parser(
        'steady', help='steady flow of one pipe against the pressure ratio (the paper\'s Fig. 6)',
        description='Mass flow of the incompressible (Eq. 7) and exact Fanno (Eqs. 10-16) '
                    'models and the Fanno exit Mach number against p2/p0, the upstream '
                    'reservoir at the configuration\'s initial pressure and temperature.')
    _add_config_options(steady, several_pipe_lengths=True)
    steady.add_argument('--points', type=_number(2, 100_000, integer=True), default=101,
                        metavar='N',
                        help='number of pressure ratios in (0, 1] (default 101)')
    steady.add_argument('--json', type=path_argument, metavar='PATH', help='write the curves as JSON')
    steady.add_argument('--out-dir', type=path_argument, default=Path('out/steady'), metavar='DIR',
                        help='directory for steady.png (default out/steady)')
    steady.add_argument('--no-plots', action='store_true', help='skip the PNG figure')
    steady.set_defaults(run=command_steady)

    graph = commands.add_parser(
        'graph', help='excitation, model and recorder nodes in one process, over real DDS',
        description='Compose excitation_node -> pneumatic_model_node (lockstep) -> '
                    'recorder_node in one process (no launch), run the excitation for '
                    '--duration seconds, and write the recorded bag (rosbag2 MCAP) and a '
                    'figure of the recorded pressures, flow and force.')
    _add_config_options(graph)
    graph.add_argument('--model', metavar='NAME', help='model: ' + ', '.join(MODEL_NAMES))
    graph.add_argument('--signal', default='sine',
                       choices=[kind for kind in SIGNAL_KINDS if kind != 'bag'],
                       help='excitation signal (default sine; the node has more parameters; a '
                            'recorded one: `replay`)')
    _add_sine_options(graph)
    graph.add_argument('--duration', type=_number(0.0, 3600.0, 's', low_open=True), default=2.0,
                       metavar='S', help='how long the excitation runs [s] (default 2)')
    graph.add_argument('--rate', type=_number(1.0, 10000.0, 'Hz'), default=1000.0, metavar='HZ',
                       help='excitation publishing rate [Hz] (default 1000; one process reaches '
                            'a few kHz)')
    graph.add_argument('--bag', type=path_argument, default=Path('out/graph/bag'), metavar='DIR',
                       help='bag directory to create (default out/graph/bag)')
    graph.add_argument('--png', type=path_argument, metavar='PATH',
                       help='figure of the recording (default: beside the bag, <bag>.png)')
    graph.add_argument('--namespace', default='/airspring', metavar='NS',
                       help='namespace of the three nodes (default /airspring)')
    graph.add_argument('--closed-loop', action='store_true',
                       help='send each sample when the model has answered the one before, as '
                            'fast as it answers, instead of at --rate by the clock (stamps '
                            'still --rate apart): no sample lost at any load')
    _add_vehicle_options(graph, vehicle_default=False)
    graph.add_argument('--seed', type=_number(0, 2 ** 31 - 1, integer=True), default=0,
                       metavar='N', help='with --vehicle: the irregularities\' seed (default 0)')
    graph.add_argument('--summary-json', type=path_argument, metavar='PATH',
                       help='with --vehicle: write the ride\'s criteria here')
    _add_output_options(graph, 'the figure')
    graph.set_defaults(run=command_graph)

    replay_parser = commands.add_parser(
        'replay', help='run a model offline over the displacement recorded in a bag',
        description='Read the JointState displacement samples of BAG, advance the model to '
                    'each sample\'s stamp (as the node does in lockstep), faster than real '
                    'time, and write the samples and the outputs as a new bag.')
    replay_parser.add_argument('bag', type=path_argument, metavar='BAG', help='bag directory to read')
    replay_parser.add_argument('--out', type=path_argument, required=True, metavar='DIR',
                               help='bag directory to write')
    replay_parser.add_argument('--topic', metavar='NAME',
                               help='the displacement topic (default: the only JointState one)')
    replay_parser.add_argument('--airspring-name', default='', metavar='NAME',
                               help='which JointState entry (default: the first)')
    _add_config_options(replay_parser)
    replay_parser.add_argument('--model', metavar='NAME', help='model: ' + ', '.join(MODEL_NAMES))
    replay_parser.add_argument('--png', type=path_argument, metavar='PATH',
                               help='also a figure of the replayed bag (holes in the samples '
                                    'shaded)')
    replay_parser.add_argument('--quiet', action='store_true', help='no progress output')
    replay_parser.set_defaults(run=command_replay)

    info_parser = commands.add_parser(
        'info', help='what a bag holds: files, size, duration, topics and counts',
        description='Print what a bag directory (or .mcap file) holds, as `ros2 bag info` does '
                    '(rosbag2 has no PyPI wheel): its files and size, its first and last '
                    'message, and each topic with its type and message count, from the files\' '
                    'summaries. A bag whose recorder was killed has none: `reindex` mends it.')
    info_parser.add_argument('bag', type=path_argument, metavar='BAG', help='the bag directory or .mcap')
    info_parser.set_defaults(run=command_info)

    reindex_parser = commands.add_parser(
        'reindex', help='make a bag readable again after its recorder was killed',
        description='Recover a bag directory whose recorder was killed (kill -9, a crash) or '
                    'stopped by a full disk: every message up to the last chunk written out '
                    '(at most half a second is lost) is kept, the damaged MCAP files are '
                    'rewritten complete, and metadata.yaml is written anew, as `ros2 bag '
                    'reindex` does. Complete files are left as they are.')
    reindex_parser.add_argument('bag', type=path_argument, metavar='BAG_DIR', help='the bag directory')
    reindex_parser.set_defaults(run=command_reindex)

    compile_parser = commands.add_parser(
        'compile', help='compile the models\' kernels into numba\'s cache (make does)',
        description='Compile every kernel a node or command steps for these configurations '
                    '(default: the shipped ones: Table 1 with each model, the car, the train) '
                    'into numba\'s on-disk cache, so that their first run starts at once. A '
                    'cold cache takes some 20 s a model; nodes and commands compile what they '
                    'need themselves, before their first sample, and say so.')
    compile_parser.add_argument('--config', type=path_argument, action='append', metavar='FILE',
                                help='a configuration file, one airspring or a circuit '
                                     '(repeatable; default: the shipped ones)')
    compile_parser.set_defaults(run=command_compile)

    ride_parser = commands.add_parser(
        'ride', help='a coach on a rough track with its airsprings\' circuit: comfort and '
                     'safety per pipe model',
        description='Run the coach of --vehicle (its circuit, config/car.yaml for the shipped '
                    'one) over --length-m of track (a straight, a curve entered and left by '
                    'transitions, a twist) with irregularities drawn from a published PSD, '
                    'in co-simulation with its circuit, once per pipe model and seed; score '
                    'each run: Sperling Wz and EN 12299 C_Cz at the floor above each bogie '
                    'and at the centre, the wheel unloading dQ/Q0, the air drawn. Writes '
                    'ride.csv (a row per model, the mean over the seeds and their spread), '
                    'ride.json and three figures into --out-dir.')
    _add_vehicle_options(ride_parser, vehicle_default=True)
    ride_parser.add_argument('--models', default='fanno_differential', metavar='NAMES|all',
                             help='comma-separated: a pipe model for every pipe of the circuit ('
                                  + ', '.join(PIPE_MODELS) + '), or equivalent_mechanical or '
                                  'oscillating_air_mass for each airspring the circuit joins to '
                                  'its reservoir by a pipe (the others keep the circuit); all: '
                                  'the six (default fanno_differential)')
    ride_parser.add_argument('--seeds', type=_number(1, 100, integer=True), default=1,
                             metavar='N', help='irregularity realisations, seeds 0 to N-1 '
                                               '(default 1); several give the spread')
    ride_parser.add_argument('--out-dir', type=path_argument, default=Path('out/ride'), metavar='DIR',
                             help='directory for ride.csv, ride.json and the figures '
                                  '(default out/ride)')
    _add_output_options(ride_parser, 'the figures')
    ride_parser.set_defaults(run=command_ride)

    fmu = commands.add_parser(
        'fmu', help='export a configuration as an FMI co-simulation FMU',
        description='Write the FMI 2.0 co-simulation FMU of a configuration (one airspring, a '
                    'car, a train) for the multibody tools that speak FMI: inputs each '
                    'airspring\'s crushing and rate (<name>.crushing_m, '
                    '<name>.crushing_rate_m_s), outputs its force (<name>.force_N) and every '
                    'named output of the model (pressures, temperatures, masses, flows, '
                    'openings, the air drawn and vented), parameters the configuration\'s '
                    'numeric keys and internal_step_s. Each doStep takes the inputs set before '
                    'it as the motion at the step\'s end, as the model node\'s lockstep does. '
                    'The FMU runs this package in the Python that loads it.')
    fmu.add_argument('--config', type=path_argument, metavar='PATH',
                     help='the configuration (default: Table 1 of the paper, '
                          'config/paper_table1.yaml)')
    fmu.add_argument('--out', type=path_argument, required=True, metavar='PATH',
                     help='the FMU to write [path, .fmu]')
    fmu.add_argument('--fmi', choices=('2', '3'), default='2',
                     help='FMI version (default 2; 3 is not built yet)')
    fmu.add_argument('--model', metavar='NAME',
                     help='a one-airspring configuration\'s model: ' + ', '.join(MODEL_NAMES))
    fmu.set_defaults(run=command_fmu)

    keys = commands.add_parser('keys', help='list every configuration key with its unit and range')
    keys.set_defaults(run=command_keys)
    return parser


#: What a command can foresee, and says in one line: a configuration or option (ValueError,
#: ConfigError, InputError), a file (OSError), a bag (BagError), a run that left the physical
#: domain (StateError, or another ArithmeticError of the numbers), a graph that did not
#: finish (TimeoutError, an OSError).
FORESEEN_ERRORS = (ValueError, OSError, BagError, ArithmeticError)


def _sentence(error: Exception) -> str:
    """The error in one line."""
    if isinstance(error, OSError) and error.filename and error.strerror:
        return f'{error.filename}: {error.strerror}'
    if isinstance(error, ArithmeticError) and not isinstance(error, StateError):
        return f'the computation failed ({error}): check the configuration\'s extreme values'
    return ' '.join(str(error).split()) or type(error).__name__


def _interrupt(number, frame):
    raise KeyboardInterrupt(signal.Signals(number).name)


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    # SIGTERM unwinds as Ctrl-C does: a replay removes its partial bag, a graph closes its own.
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        return args.run(args)
    except FORESEEN_ERRORS as error:
        print(f'pneumatic-suspension {args.command}: error: {_sentence(error)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'pneumatic-suspension {args.command}: interrupted', file=sys.stderr)
        return 130
    except ModuleNotFoundError as error:
        sentence = missing_extra(error)
        if sentence is None:
            raise
        print(f'pneumatic-suspension {args.command}: {sentence}', file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


if __name__ == '__main__':
    sys.exit(main())
