"""The FMU's doStep through FMPy, beside the same steps called in the process.

For Table 1 (config/paper_table1.yaml) and the car (config/car.yaml): the
cost of a 1 ms ``doStep`` of the FMU (``pneumatic-suspension fmu``) driven by
FMPy, inputs set and the forces read each step as a multibody master does
(the other outputs are computed when read); beside,
in the same run, the same model's step without FMI (``FmuModel.do_step``,
what the FMU calls) and the bare lockstep (``RealTimeModel.lockstep``). The
FMI layer's cost is the difference; the issue's target: below the model's
own step for the car.

    python bench/bench_fmu.py [--steps 5000] [--repeats 5] [--json out/bench_fmu.json]
"""
import argparse
import math
from pathlib import Path
import sys
import tempfile
import time

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_physics import machine, write_results  # noqa: E402

from pneumatic_suspension.configuration import find_config_file, read_config  # noqa: E402
from pneumatic_suspension.fmi.build import build_fmu  # noqa: E402
from pneumatic_suspension.fmi.model import FmuModel  # noqa: E402
from pneumatic_suspension.realtime.model import RealTimeModel  # noqa: E402

STEP_S = 1e-3


def motion(k: int, airsprings: int) -> tuple:
    """A 5 Hz, 10 mm sine at step ``k``, the same on every airspring."""
    t = k * STEP_S
    w = 2 * math.pi * 5.0
    return ([0.01 * math.sin(w * t)] * airsprings, [0.01 * w * math.cos(w * t)] * airsprings)


def through_fmpy(path: Path, steps: int, directory: Path) -> float:
    """Microseconds a step: set the inputs, doStep, get the forces, through FMPy."""
    description = read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    inputs = [v.valueReference for v in description.modelVariables if v.causality == 'input']
    forces = [refs[v.name] for v in description.modelVariables if v.name.endswith('.force_N')]
    slave = FMU2Slave(guid=description.guid,
                      unzipDirectory=extract(str(path), unzipdir=str(directory)),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName='bench')
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    airsprings = len(inputs) // 2
    started = time.perf_counter()
    for k in range(1, steps + 1):
        z, z_dot = motion(k, airsprings)
        values = [v for pair in zip(z, z_dot) for v in pair]
        slave.setReal(inputs, values)
        slave.doStep((k - 1) * STEP_S, STEP_S)
        slave.getReal(forces)
    cost = (time.perf_counter() - started) / steps * 1e6
    slave.terminate()
    slave.freeInstance()
    return cost


def in_process(config: Path, steps: int) -> dict:
    """Microseconds a step of FmuModel.do_step (inputs set, the forces read, as the FMPy
    master does) and of the bare lockstep of the same model."""
    fmu = FmuModel(read_config(config))
    fmu.start(0.0)
    names = fmu.airspring_names
    started = time.perf_counter()
    for k in range(1, steps + 1):
        z, z_dot = motion(k, len(names))
        for name, a, b in zip(names, z, z_dot):
            fmu.inputs[f'{name}.crushing_m'], fmu.inputs[f'{name}.crushing_rate_m_s'] = a, b
        problem = fmu.do_step((k - 1) * STEP_S, STEP_S)
        assert problem is None, problem
        fmu.force_values()
    model_step = (time.perf_counter() - started) / steps * 1e6
    realtime = RealTimeModel(fmu.model, STEP_S)
    realtime.restart(0.0)
    started = time.perf_counter()
    for k in range(1, steps + 1):
        z, z_dot = motion(k, len(names))
        realtime.lockstep(k * STEP_S, np.array(z), np.array(z_dot))
    lockstep = (time.perf_counter() - started) / steps * 1e6
    return {'fmu_model_do_step_us': model_step, 'lockstep_us': lockstep}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--steps', type=int, default=5000)
    parser.add_argument('--repeats', type=int, default=5,
                        help='each measured this many times, the fastest kept (this shared '
                             'VM\'s noise is larger than the differences)')
    parser.add_argument('--json', type=Path, default=Path('out/bench_fmu.json'))
    args = parser.parse_args(argv)
    info = machine()
    print(f"machine: {info['cpu']}, {info['cores']} cores, Python {info['python']}")
    results = {'machine': info}
    with tempfile.TemporaryDirectory() as directory:
        for name in ('paper_table1.yaml', 'car.yaml'):
            config = find_config_file(name)
            path = build_fmu(config, Path(directory) / f'{Path(name).stem}.fmu')
            in_process(config, 100)                                 # compiles
            runs = [in_process(config, args.steps) for _ in range(args.repeats)]
            steps = {key: min(r[key] for r in runs) for key in runs[0]}
            steps['fmpy_do_step_us'] = min(
                through_fmpy(path, args.steps, Path(directory) / f'{Path(name).stem}_{k}')
                for k in range(args.repeats))
            steps['fmi_layer_us'] = steps['fmpy_do_step_us'] - steps['fmu_model_do_step_us']
            results[name] = steps
            print(f"{name:18s} doStep through FMPy {steps['fmpy_do_step_us']:6.1f} us; "
                  f"FmuModel.do_step {steps['fmu_model_do_step_us']:6.1f} us; bare lockstep "
                  f"{steps['lockstep_us']:6.1f} us; the FMI layer {steps['fmi_layer_us']:6.1f} "
                  'us', flush=True)
    write_results(args.json, results)
    return 0


if __name__ == '__main__':
    sys.exit(main())
