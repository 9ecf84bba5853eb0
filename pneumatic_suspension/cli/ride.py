"""``pneumatic-suspension ride``: a coach on a rough track with its airsprings' circuit:
comfort and safety per pipe model."""
import csv
from pathlib import Path
import sys

from ..configuration import ConfigError, read_config
from ..files import strict_json, write_text_whole, written_whole
from ..physics.components.pipe_models import PIPE_MODELS
from .options import (add_output_options, add_vehicle_options, checked_ride_steps,
                      make_directory, number_type, path_argument, track_spec_of)


HELP = ("a coach on a rough track with its airsprings' circuit: comfort and safety per pipe "
        'model')
DESCRIPTION = ('Run the coach of --vehicle (its circuit, config/car.yaml for the shipped one)'
               ' over --length-m of track (a straight, a curve entered and left by '
               'transitions, a twist) with irregularities drawn from a published PSD, in '
               'co-simulation with its circuit, once per pipe model and seed; score each run:'
               ' Sperling Wz and EN 12299 C_Cz at the floor above each bogie and at the '
               'centre, the wheel unloading dQ/Q0, the air drawn. Writes ride.csv (a row per '
               'model, the mean over the seeds and their spread), ride.json and three figures'
               ' into --out-dir.')


def add_arguments(parser) -> None:
    """The options of ``ride``."""
    add_vehicle_options(parser, vehicle_default=True)
    parser.add_argument('--models', default='fanno_differential', metavar='NAMES|all',
                        help='comma-separated: a pipe model for every pipe of the circuit ('
                             + ', '.join(PIPE_MODELS) + '), or equivalent_mechanical or '
                             'oscillating_air_mass for each airspring the circuit joins to '
                             'its reservoir by a pipe (the others keep the circuit); all: '
                             'the six (default fanno_differential)')
    parser.add_argument('--seeds', type=number_type(1, 100, integer=True), default=1,
                        metavar='N', help='irregularity realisations, seeds 0 to N-1 '
                                          '(default 1); several give the spread')
    parser.add_argument('--out-dir', type=path_argument, default=Path('out/ride'), metavar='DIR',
                        help='directory for ride.csv, ride.json and the figures '
                             '(default out/ride)')
    add_output_options(parser, 'the figures')


def main(args) -> int:
    from ..configuration import circuit_section
    from ..vehicle.configuration import load_vehicle
    from ..vehicle.ride import (RIDE_MODELS, SETTLE_S, not_computed, paired_differences,
                                ride_study)
    vehicle = load_vehicle(args.vehicle)
    raw = circuit_section(read_config(vehicle.circuit_path))
    models = list(RIDE_MODELS) if args.models == 'all' else list(dict.fromkeys(
        m.strip() for m in args.models.split(',') if m.strip()))
    for model in models or ['']:
        if model not in RIDE_MODELS:
            raise ConfigError(f'--models {model!r}: expected all or some of '
                              + ', '.join(RIDE_MODELS))
    track = track_spec_of(args)                         # checked before the work
    length = track.layout.length_m
    checked_ride_steps(vehicle, track, args.speed_kmh)
    if args.seeds > 1 and not track.seeded:
        raise ConfigError(f'--seeds {args.seeds}: a {track.name} track has one realisation; '
                          'give --seeds 1')
    make_directory(args.out_dir, '--out-dir')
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
        from ..figures import plot_ride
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
    from ..figures import RIDE_FIGURES
    for name in ('ride.csv', 'ride.json', *RIDE_FIGURES):
        (directory / name).unlink(missing_ok=True)
