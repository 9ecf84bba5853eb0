"""Where does the airspring model matter? The paper's question asked across designs, speeds,
tracks and a failure, and answered with confidence intervals.

Two studies of the shipped coach (config/vehicle.yaml, its circuit config/car.yaml:
pipes at bogie 1, orifices at bogie 2), each every model on the same seeds:

* comfort: 120 to 250 km/h, ERRI low and high, the shipped pipe (1 m x 20 mm) and a
  long narrow one (3 m x 12 mm), the ride's layout (straights, a curve entered and
  left by transitions, a twist), all six models;
* deflation: airspring 1L bursts before the curve (``--event burst:1L@400``), at 160
  and 250 km/h on ERRI low, both pipes, the four pipe models (the monolithic ones
  take the place of 1L, and have no leak).

Then it says, per criterion, in how many points each model's paired difference from
the Fanno differential pipe is beyond both its 95 % interval and a ride test's
resolution, and how the pipe's geometry moves the criteria beside the model.

    python examples/design_study.py                       # 3.5 min on two workers here
    python examples/design_study.py --seeds 2 --length-m 1000 --out-dir out/quick_study

Each study resumes where it stopped (its runs.jsonl): run it again after an
interruption and only what is missing is computed.
"""
import argparse
import json
from pathlib import Path
import sys
import time

from pneumatic_suspension.cli import main as cli
from pneumatic_suspension.files import write_text_whole
from pneumatic_suspension.vehicle.study import BEYOND_A_TEST

PIPES = 'circuit.pipes.length_m,circuit.pipes.diameter_m=1:0.02,3:0.012'
#: The criteria the answer counts, with their labels.
CRITERIA = {'sperling_wz_vertical_front': 'Wz above bogie 1',
            'sperling_wz_vertical_centre': 'Wz at the centre',
            'cc_z_max_front': 'C_Cz above bogie 1', 'cc_z_max_centre': 'C_Cz at the centre',
            'dq_over_q_max': 'dQ/Q0', 'dq_over_q_q99_curve': 'dQ/Q0 in the curve (q99)'}
EVENT_CRITERIA = {'event_time_to_emergency_spring_s': 'time to the emergency spring',
                  'event_body_roll_max_rad': "the body's largest roll",
                  'event_dq_over_q_max': 'dQ/Q0 after the burst',
                  'event_opposite_pressure_min_Pa': "1R's lowest pressure"}


def arguments(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seeds', type=int, default=5, help='seeds per point (default 5)')
    parser.add_argument('--length-m', type=float, default=2000.0,
                        help='track length [m] (default 2000)')
    parser.add_argument('--workers', type=int, default=2, help='local processes (default 2)')
    parser.add_argument('--out-dir', type=Path, default=Path('out/design_study'))
    return parser.parse_args(argv)


def studies(args) -> dict:
    """The two studies' command lines."""
    common = ['--seeds', str(args.seeds), '--length-m', f'{args.length_m:g}', '--workers',
              str(args.workers), '--vary', PIPES]
    return {
        'comfort': ['ride', '--models', 'all', '--speeds-kmh', '120,160,200,250', '--tracks',
                    'erri_low,erri_high', *common],
        'deflation': ['ride', '--models', 'incompressible_algebraic,incompressible_differential,'
                      'fanno_algebraic,fanno_differential', '--speeds-kmh', '160,250',
                      '--tracks', 'erri_low', '--event', f'burst:1L@{0.2 * args.length_m:g}',
                      *common]}


def answer(result: dict, criteria: dict) -> list:
    """Lines of the answer from a study's ride.json."""
    points = result['points']
    lines = [f'{len(points)} points x {result["seeds"]} seeds, reference '
             f'{result["reference_model"]}; per criterion, the points where a model\'s paired '
             'difference is beyond both its 95 % interval and a ride test\'s resolution:']
    for name, label in criteria.items():
        beyond = {}
        largest = 0.0
        for point in points:
            for model, values in point['paired_differences'].items():
                interval = values.get(name)
                if interval and interval['mean'] is not None:
                    largest = max(largest, abs(interval['mean']))
                    if interval['verdict'] == BEYOND_A_TEST:
                        beyond.setdefault(model, []).append(_point_label(point['point']))
        said = '; '.join(f'{m} in {len(p)} ({", ".join(p[:3])}{", ..." if len(p) > 3 else ""})'
                         for m, p in beyond.items()) or 'none'
        lines.append(f'- {label}: {said}; the largest model difference {largest:.4g}')
    lines.append('the pipe\'s geometry (3 m x 12 mm less 1 m x 20 mm), same model, same seeds: '
                 'its largest effect beside the largest model difference')
    for name, label in criteria.items():
        design = [abs(d['criteria'][name]['mean']) for d in result['design_differences']
                  if d['criteria'].get(name, {}).get('mean') is not None]
        model = [abs(v[name]['mean']) for p in points for v in p['paired_differences'].values()
                 if v.get(name, {}).get('mean') is not None]
        if design and model:
            lines.append(f'- {label}: the design {max(design):.4g}, the model {max(model):.4g}')
    return lines


def _point_label(point: dict) -> str:
    pipe = 'long pipe' if point.get('circuit.pipes.length_m') == 3.0 else 'shipped pipe'
    return f'{point["speed_kmh"]:g} km/h {point["track"]} {pipe}'


def main(argv=None) -> int:
    args = arguments(argv)
    report = []
    for name, command in studies(args).items():
        out = args.out_dir / name
        started = time.perf_counter()
        print(f'design study: {name}: pneumatic-suspension {" ".join(command)}', file=sys.stderr)
        status = cli([*command, '--out-dir', str(out)])
        if status:
            return status
        result = json.loads((out / 'ride.json').read_text())
        report += [f'## {name} ({time.perf_counter() - started:.0f} s here, '
                   f'{result["runs_computed"]} runs computed, {args.workers} workers)', '',
                   *answer(result, {**CRITERIA, **(EVENT_CRITERIA if result['events'] else {})}),
                   '']
    text = '\n'.join(report)
    write_text_whole(args.out_dir / 'answer.md', text + '\n')   # whole or absent
    print(text)
    print(f'wrote {args.out_dir / "answer.md"}; the figures (study.png) in each study\'s folder')
    return 0


if __name__ == '__main__':
    sys.exit(main())
