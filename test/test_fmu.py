"""The FMU of a configuration (``pneumatic-suspension fmu``), simulated by FMPy, an independent
FMI importer: the offline simulation's numbers, FMPy's validation clean, refusals as FMI
errors with their sentence logged, the FMU's state taken and restored; and run by libcosim,
a co-simulation master, beside a second FMU."""
import json
import math
from pathlib import Path
import shutil

import numpy as np
import pytest

from pneumatic_suspension.configuration import build_model, find_config_file, read_config, validate
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.studies.simulation import simulate

from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
from fmpy.validation import validate_fmu

STEP_S = 1e-3
#: One FMI call sequence in a process of its own (test_fmu_call_sequences.py).
SEQUENCES = Path(__file__).parent / 'fmus' / 'call_sequence.py'


@pytest.fixture(scope='module')
def table1_fmu(tmp_path_factory):
    from pneumatic_suspension.fmi.build import build_fmu
    return build_fmu(find_config_file('paper_table1.yaml'),
                     tmp_path_factory.mktemp('fmu') / 'table1.fmu')


@pytest.fixture(scope='module')
def car_fmu(tmp_path_factory):
    from pneumatic_suspension.fmi.build import build_fmu
    return build_fmu(find_config_file('car.yaml'), tmp_path_factory.mktemp('fmu') / 'car.fmu')


class Slave:
    """An FMU instantiated by FMPy, stepped by hand (the master), its log kept."""

    def __init__(self, path, tmp_path, parameters=None):
        self.description = read_model_description(str(path))
        self.refs = {v.name: v.valueReference for v in self.description.modelVariables}
        self.directory = extract(str(path), unzipdir=str(tmp_path / 'unzipped'))
        self.log = []

        def logger(component, instance, status, category, message):
            self.log.append(message.decode())
        from ctypes import byref
        from fmpy.fmi2 import calloc, free
        from fmpy.logging import addLoggerProxy
        self.callbacks = fmi2CallbackFunctions()     # kept: the FMU calls them later
        self.callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self.callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self.callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self.callbacks))        # formats the FMU's variadic messages
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=self.directory,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName='test')
        self.slave.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.slave.setupExperiment(startTime=0.0)
        self.slave.enterInitializationMode()
        for name, value in (parameters or {}).items():
            self.set(name, value)
        self.slave.exitInitializationMode()

    def set(self, name, value):
        if isinstance(value, bool):
            self.slave.setBoolean([self.refs[name]], [value])
        else:
            self.slave.setReal([self.refs[name]], [float(value)])

    def get(self, name) -> float:
        return self.slave.getReal([self.refs[name]])[0]

    def close(self):
        self.slave.terminate()
        self.slave.freeInstance()


def test_fmpy_steps_the_fmu_to_simulate_s_numbers(table1_fmu, tmp_path):
    """A sine of 20 mm at 5 Hz through FMPy, a 1 ms communication step: each step's
    inputs are the motion at its end (the lockstep's convention, inputs_at_step_end), and
    the force and pressures are ``simulate``'s at the same steps, to round-off."""
    sine = Sine(amplitude_m=0.02, frequency_Hz=5.0)
    model = build_model(validate(read_config()))
    expected = simulate(model, sine, 0.4, STEP_S, method='ros2')
    z0, z_dot0 = sine(0.0)          # where simulate starts: at rest there, at that rate
    slave = Slave(table1_fmu, tmp_path, {'airspring.crushing_m': z0,
                                         'airspring.crushing_rate_m_s': z_dot0,
                                         'inputs_at_step_end': True})
    forces, pressures = [], []
    try:
        for t in expected.time_s[1:]:
            z, z_dot = sine(t)
            slave.set('airspring.crushing_m', z)
            slave.set('airspring.crushing_rate_m_s', z_dot)
            slave.slave.doStep(currentCommunicationPoint=t - STEP_S,
                               communicationStepSize=STEP_S)
            forces.append(slave.get('airspring.force_N'))
            pressures.append(slave.get('bellow_pressure_Pa'))
    finally:
        slave.close()
    assert np.allclose(forces, expected.outputs['bellow_force_N'][1:], rtol=1e-10, atol=1e-6)
    assert np.allclose(pressures, expected.outputs['bellow_pressure_Pa'][1:], rtol=1e-10)
    assert np.ptp(forces) > 1e3                 # the sine moved it


def test_the_model_description_is_clean_and_says_units_and_ranges(car_fmu):
    assert validate_fmu(str(car_fmu)) == []
    description = read_model_description(str(car_fmu))
    variables = {v.name: v for v in description.modelVariables}
    assert variables['1L.crushing_m'].causality == 'input'
    assert variables['1L.crushing_m'].unit == 'm'
    assert variables['2R.force_N'].causality == 'output'
    assert variables['bellow_1L_pressure_Pa'].unit == 'Pa'
    assert variables['air_drawn_kg'].unit == 'kg'
    parameter = variables['connectors.pipe_1L.length_m']
    assert parameter.causality == 'parameter' and float(parameter.start) > 0.0
    assert parameter.unit == 'm'
    assert {u.name for u in description.unitDefinitions} >= {'m', 'Pa', 'N', 'kg/s'}
    assert description.coSimulation.canGetAndSetFMUstate


def test_a_parameter_set_before_the_start_is_the_configuration_s(table1_fmu, tmp_path):
    """pipe.length_m of 5 m through the FMU gives simulate's numbers with --set
    pipe.length_m=5."""
    sine = Sine(amplitude_m=0.02, frequency_Hz=5.0)
    model = build_model(validate(read_config(), {'pipe.length_m': 5.0}))
    expected = simulate(model, sine, 0.05, STEP_S, method='ros2')
    z0, z_dot0 = sine(0.0)
    slave = Slave(table1_fmu, tmp_path, {'pipe.length_m': 5.0, 'airspring.crushing_m': z0,
                                         'airspring.crushing_rate_m_s': z_dot0,
                                         'inputs_at_step_end': True})
    try:
        for t in expected.time_s[1:]:
            z, z_dot = sine(t)
            slave.set('airspring.crushing_m', z)
            slave.set('airspring.crushing_rate_m_s', z_dot)
            slave.slave.doStep(t - STEP_S, STEP_S)
        assert slave.get('pipe.length_m') == 5.0
        assert slave.get('airspring.force_N') == pytest.approx(
            expected.outputs['bellow_force_N'][-1], rel=1e-10)
    finally:
        slave.close()


def test_a_crushing_beyond_the_stroke_is_an_fmi_error_with_its_sentence(car_fmu, tmp_path):
    from fmpy.fmi1 import FMICallException
    slave = Slave(car_fmu, tmp_path)
    try:
        slave.slave.doStep(0.0, STEP_S)
        before = slave.get('1L.force_N')
        slave.set('1L.crushing_m', 5.0)               # 5 m: beyond any bellow's stroke
        with pytest.raises(FMICallException):
            slave.slave.doStep(STEP_S, STEP_S)
        assert any('crushing' in line or 'stroke' in line for line in slave.log), slave.log
        assert math.isfinite(slave.get('1L.force_N')) and slave.get('1L.force_N') == before
    finally:
        slave.close()


def test_the_fmu_state_is_taken_and_restored(car_fmu, tmp_path):
    """A master that iterates a step: get the state, step, set it back, step again: the same
    outputs; and a serialised state does the same (the crushings the motion at each step's
    end, their rate set to 0: their jumps are neither carried over the step nor derived)."""
    slave = Slave(car_fmu, tmp_path, {'inputs_at_step_end': True, '1L.crushing_rate_m_s': 0.0})
    try:
        for k in range(20):
            slave.set('1L.crushing_m', 0.01 * math.sin(0.3 * k))
            slave.slave.doStep(k * STEP_S, STEP_S)
        state = slave.slave.getFMUstate()
        slave.set('1L.crushing_m', 0.02)
        slave.slave.doStep(20 * STEP_S, STEP_S)
        first = slave.get('bellow_1L_pressure_Pa')
        serialised = slave.slave.serializeFMUstate(state)
        slave.set('1L.crushing_m', -0.02)
        slave.slave.doStep(21 * STEP_S, STEP_S)
        slave.slave.setFMUstate(state)
        slave.set('1L.crushing_m', 0.02)
        slave.slave.doStep(20 * STEP_S, STEP_S)
        assert slave.get('bellow_1L_pressure_Pa') == first
        slave.slave.setFMUstate(slave.slave.deSerializeFMUstate(serialised))
        slave.set('1L.crushing_m', 0.02)
        slave.slave.doStep(20 * STEP_S, STEP_S)
        assert slave.get('bellow_1L_pressure_Pa') == first
    finally:
        slave.close()


def test_the_fmu_command_writes_the_fmu_and_refuses_what_it_cannot(tmp_path, capsys):
    from pneumatic_suspension.cli import main
    out = tmp_path / 'car.fmu'
    assert main(['fmu', '--config', str(find_config_file('car.yaml')), '--out', str(out)]) == 0
    assert out.is_file() and 'car.fmu' in capsys.readouterr().out
    assert main(['fmu', '--config', str(find_config_file('car.yaml')), '--out',
                 str(tmp_path / 'x.fmu'), '--model', 'fanno_algebraic']) == 2
    assert "--model chooses a one-airspring configuration's model" in capsys.readouterr().err
    assert main(['fmu', '--out', str(tmp_path / 'y.fmu'), '--fmi', '3']) == 2
    assert 'FMI 3' in capsys.readouterr().err
    assert not (tmp_path / 'x.fmu').exists() and not (tmp_path / 'y.fmu').exists()
    shutil.rmtree(tmp_path)


def test_without_the_package_the_fmu_says_what_to_install(table1_fmu):
    """The FMU in a Python that cannot import this package (here: blocked) fails to
    instantiate with one sentence, logged with logging off, naming where to get it."""
    import subprocess
    import sys
    script = ('import runpy, sys\n'
              'sys.modules["pneumatic_suspension"] = None\n'
              f'sys.argv = ["call_sequence", {str(table1_fmu)!r}, \'[["instantiate"]]\']\n'
              f'runpy.run_path({str(SEQUENCES)!r}, run_name="__main__")\n')
    run = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    (line,) = [json.loads(line) for line in run.stdout.splitlines()]
    assert line['status'] == -1                 # no instance: FMPy's own refusal
    ((status, message),) = line['log']
    assert status == 4                          # fmi2Fatal: there is no instance
    source = Path(__file__).resolve().parents[1]
    assert 'cannot import it' in message and f'pip install "{source}[fmu]"' in message, message


def test_a_train_exports_with_its_cars_names_and_steps(tmp_path):
    """config/train.yaml (eight cars, the main pipe): its FMU validates, names each car's
    airsprings and connectors (dots of their own), and steps with every force finite."""
    from pneumatic_suspension.fmi.build import build_fmu
    path = build_fmu(find_config_file('train.yaml'), tmp_path / 'train.fmu')
    assert validate_fmu(str(path)) == []
    slave = Slave(path, tmp_path, {'connectors.car1.pipe_1L.length_m': 2.0})
    try:
        for k in range(10):
            slave.set('car3.2R.crushing_m', 0.002 * k)
            slave.slave.doStep(k * STEP_S, STEP_S)
        forces = [slave.get(f'car{c}.{a}.force_N') for c in range(1, 9)
                  for a in ('1L', '1R', '2L', '2R')]
        assert all(math.isfinite(f) and f > 5e4 for f in forces)
        assert slave.get('connectors.car1.pipe_1L.length_m') == 2.0
        assert slave.get('car3.2R.force_N') > slave.get('car3.2L.force_N')   # crushed more
    finally:
        slave.close()


def test_fmpy_simulate_fmu_with_fmi_s_usual_convention(table1_fmu):
    """``fmpy.simulate_fmu`` sets each input at t before doStep(t, h): with
    inputs_at_step_end false (the default) the FMU carries that motion to the step's end
    (its rate, and the acceleration of the rates' change) and follows simulate to the
    extrapolation's error (1e-4 here); taken as the motion at the end instead (the
    lockstep's option), the same table lags a step (1e-2)."""
    from fmpy import simulate_fmu
    sine = Sine(amplitude_m=0.02, frequency_Hz=5.0)
    expected = simulate(build_model(validate(read_config())), sine, 0.2, STEP_S,
                        method='ros2').outputs['bellow_force_N']
    times = np.arange(0.0, 0.2 + STEP_S / 2, STEP_S)
    table = np.array([(t, *sine(t)) for t in times],
                     dtype=[('time', float), ('airspring.crushing_m', float),
                            ('airspring.crushing_rate_m_s', float)])

    def error(at_end: bool) -> float:
        result = simulate_fmu(str(table1_fmu), start_time=0.0, stop_time=0.2,
                              step_size=STEP_S, output_interval=STEP_S, input=table,
                              output=['airspring.force_N'],
                              start_values={'inputs_at_step_end': at_end})
        n = min(len(result), len(expected))
        return float(np.max(np.abs(result['airspring.force_N'][:n] - expected[:n]))
                     / np.max(np.abs(expected)))
    assert error(False) < 5e-4 and error(True) > 5e-3


def _libcosim_forces(fmu, source, duration_s: float = 0.2) -> dict:
    """The airspring's force [N] at each 1 ms step of libcosim's master, two instances of
    the FMU (inputs_at_step_end false and true) fed by one sine source FMU's outputs:
    ``{inputs_at_step_end: forces}``."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(step_size=int(round(STEP_S * 1e9)))
    names = {False: 'airspring_set_at_start', True: 'airspring_set_at_end'}
    slaves = {name: execution.add_local_slave(CosimLocalSlave(fmu_path=str(path),
                                                              instance_name=name))
              for name, path in (('source', source), *((n, fmu) for n in names.values()))}
    refs = {(name, v.name.decode()): v.reference for name, index in slaves.items()
            for v in execution.slave_variables(index)}
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    for at_end, name in names.items():
        for output, fmu_input in (('z', 'airspring.crushing_m'),
                                  ('z_dot', 'airspring.crushing_rate_m_s')):
            execution.connect_real_variables(slaves['source'], refs['source', output],
                                             slaves[name], refs[name, fmu_input])
        execution.boolean_initial_value(slaves[name], refs[name, 'inputs_at_step_end'], at_end)
        observer.start_time_series(slaves[name], refs[name, 'airspring.force_N'],
                                   CosimVariableType.REAL)
    assert execution.simulate_until(target_time=int(round(duration_s * 1e9)))
    steps = int(round(duration_s / STEP_S))
    return {at_end: np.array(observer.time_series_real_samples(
                slaves[name], refs[name, 'airspring.force_N'], from_step=0,
                sample_count=steps)[2]) for at_end, name in names.items()}


def test_libcosim_couples_the_fmu_to_a_second_fmu_as_a_user_would(table1_fmu, tmp_path):
    """Open Simulation Platform's libcosim, a master independent of FMPy, runs the FMU with
    a second FMU (a sine source: what a user's multibody side would be) at 1 ms: the
    force follows simulate's to the extrapolation's error, as through fmpy.simulate_fmu,
    with FMI's usual convention (inputs set at the step's start, the default); taken as the
    motion at the step's end (inputs_at_step_end true), it lags a step."""
    from pythonfmu import FmuBuilder
    source = FmuBuilder.build_FMU(Path(__file__).parent / 'fmus' / 'sine_source.py',
                                  dest=tmp_path)
    expected = simulate(build_model(validate(read_config())),
                        Sine(amplitude_m=0.02, frequency_Hz=5.0), 0.2, STEP_S,
                        method='ros2').outputs['bellow_force_N']
    errors = {at_end: float(np.max(np.abs(forces - expected[:len(forces)]))
                            / np.max(np.abs(expected)))
              for at_end, forces in _libcosim_forces(table1_fmu, source).items()}
    assert errors[False] < 5e-4 and errors[True] > 5e-3, errors


def test_outputs_read_during_initialisation_are_at_rest(car_fmu, tmp_path):
    """A master may read the outputs between enter- and exitInitializationMode (they are
    initial unknowns): at rest where the inputs put the bellows, never an error."""
    description = read_model_description(str(car_fmu))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid,
                      unzipDirectory=extract(str(car_fmu), unzipdir=str(tmp_path / 'u')),
                      modelIdentifier=description.coSimulation.modelIdentifier,
                      instanceName='init')
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    try:
        at_rest = slave.getReal([refs['1L.force_N'], refs['bellow_1L_mass_kg']])
        slave.setReal([refs['1L.crushing_m']], [0.01])
        crushed = slave.getReal([refs['1L.force_N'], refs['bellow_1L_mass_kg']])
        slave.exitInitializationMode()
        assert at_rest[0] > 5e4 and at_rest[1] > 0.0
        # At rest at 10 mm: the initial pressure in a smaller volume, less air.
        assert crushed[0] == at_rest[0] and crushed[1] < at_rest[1]
        assert slave.getReal([refs['bellow_1L_mass_kg']])[0] == pytest.approx(crushed[1])
        with pytest.raises(Exception):
            slave.getReal([refs['inputs_at_step_end']])       # a Boolean, not a Real
    finally:
        slave.terminate()
        slave.freeInstance()


def test_a_longer_step_keeps_the_master_s_rates(table1_fmu, tmp_path):
    """A master that lengthens its step (1, 1, then 5 ms): the model follows the rates it is
    given (the lockstep would take a long gap for a hole and its own rates)."""
    from pneumatic_suspension.fmi.model import FmuModel
    fmu = FmuModel(read_config())
    fmu.start(0.0)
    t = 0.0
    for h, rate in ((1e-3, -0.5), (1e-3, -0.5), (5e-3, -0.5)):
        fmu.inputs['airspring.crushing_m'] += rate * h
        fmu.inputs['airspring.crushing_rate_m_s'] = rate
        assert fmu.do_step(t, h) is None
        t += h
    assert fmu._realtime.motion()[1][0] == -0.5


def test_a_configuration_named_as_a_keyword_builds(tmp_path):
    from pneumatic_suspension.fmi.build import build_fmu
    config = tmp_path / 'class.yaml'
    shutil.copy(find_config_file('paper_table1.yaml'), config)
    path = build_fmu(config, tmp_path / 'class.fmu')
    assert read_model_description(str(path)).coSimulation.modelIdentifier == 'fmu_class'


@pytest.mark.parametrize('change, message', [
    (lambda c: c['connectors']['pipe_1L'].pop('kind'), 'pipe_1L'),
    (lambda c: c.update(connectors=list(c['connectors'])), 'connectors'),
    (lambda c: c['connectors']['pipe_1L'].update(kind='wormhole'), 'wormhole'),
])
def test_the_fmu_command_refuses_a_malformed_circuit_in_one_line(tmp_path, capsys, change,
                                                                  message):
    """What simulate refuses in one line, fmu does too: no traceback, no FMU."""
    from pneumatic_suspension.cli import main
    import yaml
    raw = read_config(find_config_file('car.yaml'))
    change(raw['circuit'])
    config = tmp_path / 'bad.yaml'
    config.write_text(yaml.safe_dump(raw))
    assert main(['fmu', '--config', str(config), '--out', str(tmp_path / 'bad.fmu')]) == 2
    err = capsys.readouterr().err
    assert message in err and 'Traceback' not in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / 'bad.fmu').exists()


def _force_error(fmu, columns, rate_given: float = 1.0) -> float:
    """fmpy.simulate_fmu of Table 1's FMU with the motion of a 20 mm, 5 Hz cosine from rest
    (FMI's usual convention) given as ``columns`` (the crushing, with or without its rate,
    the rate times ``rate_given``): the largest force error against simulate, a fraction
    of the force's range."""
    from fmpy import simulate_fmu
    amplitude, omega = 0.02, 2 * math.pi * 5.0

    def motion(t):
        return amplitude * (1 - math.cos(omega * t)), amplitude * omega * math.sin(omega * t)
    expected = simulate(build_model(validate(read_config())), motion, 0.2, STEP_S,
                        method='ros2').outputs['bellow_force_N']
    times = np.arange(0.0, 0.2 + STEP_S / 2, STEP_S)
    table = np.array([(t, *(np.array(motion(t)) * (1.0, rate_given))[:len(columns)])
                      for t in times],
                     dtype=[('time', float)] + [(name, float) for name in columns])
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=0.2, step_size=STEP_S,
                          output_interval=STEP_S, input=table, output=['airspring.force_N'])
    n = min(len(result), len(expected))
    return float(np.max(np.abs(result['airspring.force_N'][:n] - expected[:n]))
                 / np.ptp(expected))


def test_a_crushing_without_its_rate_has_its_rate_derived(table1_fmu):
    """A master that connects the crushing and not its rate (a multibody tool that exports
    positions) gets the force to the same order as one that gives the rate: the rate is
    derived from the crushings. A rate of 0 instead (what an unconnected rate was) is a
    quarter of the force's range off."""
    both = ['airspring.crushing_m', 'airspring.crushing_rate_m_s']
    with_rate = _force_error(table1_fmu, both)
    derived = _force_error(table1_fmu, ['airspring.crushing_m'])
    zero_rate = _force_error(table1_fmu, both, rate_given=0.0)
    assert with_rate < 5e-4 and derived < 1e-3 and zero_rate > 0.1, (with_rate, derived,
                                                                      zero_rate)


def test_derived_rates_are_warned_of_once(table1_fmu):
    import subprocess
    import sys
    calls = [['start']] + [c for k in range(3) for c in (
        ['setReal', ['airspring.crushing_m'], [1e-3 * k]], ['doStep', k * STEP_S, STEP_S])]
    run = subprocess.run([sys.executable, str(SEQUENCES), str(table1_fmu), json.dumps(calls)],
                         capture_output=True, text=True, timeout=300)
    warnings = [m for line in run.stdout.splitlines() for s, m in json.loads(line)['log']
                if s == 1]
    assert len(warnings) == 1 and 'airspring.crushing_rate_m_s never set' in warnings[0]


def test_an_fmu_exported_with_model_steps_that_model(tmp_path):
    """fmu --model incompressible_algebraic: the FMU of Table 1 with that pipe model gives
    simulate's numbers with that model, not the file's (fanno_differential)."""
    from fmpy import simulate_fmu
    from pneumatic_suspension.fmi.build import build_fmu
    path = build_fmu(find_config_file('paper_table1.yaml'), tmp_path / 'algebraic.fmu',
                     model='incompressible_algebraic')
    description = read_model_description(str(path))
    assert 'incompressible_algebraic' in description.description
    sine = Sine(amplitude_m=0.02, frequency_Hz=5.0)
    times = np.arange(0.0, 0.1 + STEP_S / 2, STEP_S)
    table = np.array([(t, *sine(t)) for t in times],
                     dtype=[('time', float), ('airspring.crushing_m', float),
                            ('airspring.crushing_rate_m_s', float)])
    forces = {}
    for model in ('incompressible_algebraic', 'fanno_differential'):
        forces[model] = simulate(build_model(validate(read_config(), {'model': model})), sine,
                                 0.1, STEP_S, method='ros2').outputs['bellow_force_N']
    result = simulate_fmu(str(path), start_time=0.0, stop_time=0.1, step_size=STEP_S,
                          output_interval=STEP_S, input=table,
                          output=['airspring.force_N'])['airspring.force_N']
    n = min(len(result), len(forces['fanno_differential']))
    errors = {model: np.max(np.abs(result[:n] - f[:n])) for model, f in forces.items()}
    assert errors['incompressible_algebraic'] < 1e-3 * np.ptp(result)
    assert errors['fanno_differential'] > 10 * errors['incompressible_algebraic']
