"""The car's and the train's lockstep round trips, beside an echo of the same message types.

For config/car.yaml (4 airsprings) and config/train.yaml (32): a JointState
of every airspring's crushing sent to pneumatic_model_node in lockstep (its
own process), and the time until its ``airspring_forces`` answer arrives;
beside a bare rclpy echo node that answers the same JointState with a
JointState of the same names and a force each (names in, forces out), in
the same run. Each quiet, then with one CPU burner (a process spinning a
core) beside them, as on a shared machine. The target (issue 16): the
model within 1.2 times the echo at p50, and p99 below 1 ms on a quiet run.

    python bench/bench_round_trips.py [--round-trips 2000] [--json out/bench_round_trips.json]
"""
import argparse
import os
from pathlib import Path
import platform
import sys

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_physics import write_results  # noqa: E402
from bench_nodes import bench_round_trips  # noqa: E402

from pneumatic_suspension.configuration import build_circuit, find_config_file, read_config


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--round-trips', type=int, default=2000, help='trips per measurement')
    parser.add_argument('--json', type=Path, default=Path('out/bench_round_trips.json'))
    args = parser.parse_args(argv)
    print(f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}')
    results = {}
    for file in ('car.yaml', 'train.yaml'):
        path = find_config_file(file)
        names = build_circuit(read_config(path)['circuit']).airspring_names
        for load in ('quiet', 'one CPU burner'):
            trips = bench_round_trips(args.round_trips, path, names, burner=load != 'quiet')
            results[f'{file}, {load}'] = trips
            echo, model = (trips[k]['round_trip_us'] for k in ('echo_node',
                                                               'model_node_lockstep'))
            print(f'{file:10s} {load:15s} {len(names):2d} airsprings: model p50 '
                  f'{model["p50"]:5.0f} us, p99 {model["p99"]:5.0f} us; echo p50 '
                  f'{echo["p50"]:5.0f} us, p99 {echo["p99"]:5.0f} us; model / echo at p50 '
                  f'{model["p50"] / echo["p50"]:.2f}', flush=True)
    write_results(args.json, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
