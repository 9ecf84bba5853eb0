"""The FMU under hostile call sequences, each in a process of its own (fmus/call_sequence.py,
FMPy the master): the host never dies, a refused call is fmi2Error (never fmi2Fatal) with
one sentence logged whatever loggingOn says, and the instance goes on after it.

Each case is the calls and the status each returns (0 OK, 1 warning, 3 error; -1 FMPy's
own refusal, which has no status: a null instance)."""
import json
from pathlib import Path
import subprocess
import sys

import pytest

from pneumatic_suspension.configuration import find_config_file

SEQUENCES = Path(__file__).parent / 'fmus' / 'call_sequence.py'
FORCE = 'airspring.force_N'
START = [['start']]
STEP = ['doStep', 0.0, 1e-3]
READ = ['getReal', FORCE]

#: name -> (calls, the status of each). A refused call is followed by one that works.
CASES = {
    # The two sequences that crashed PythonFMU's binary (SIGSEGV).
    'reset, two refused steps, a read': (
        START + [['reset'], STEP, STEP, READ, ['setupExperiment'],
                 ['enterInitializationMode'], ['exitInitializationMode'], STEP, READ],
        [0, 0, 3, 3, 3, 0, 0, 0, 0, 0]),
    'three wrong-type reads of a Real': (
        START + [['getBoolean', FORCE], ['getInteger', FORCE], ['getString', FORCE], READ],
        [0, 3, 3, 3, 0]),
    'value references beyond the last': (
        START + [['getReal', 4294967295], ['getReal', 4294967294], ['setReal', [4294967295],
                                                                     [1.0]], READ],
        [0, 3, 3, 3, 0]),
    'a fixed parameter set in step mode': (
        START + [['setReal', ['pipe.length_m'], [-1.0]], ['getReal', 'pipe.length_m'], STEP],
        [0, 3, 0, 0]),
    'a step of 1e6 s at the 1 ms internal step': (
        START + [['doStep', 0.0, 1e6], STEP], [0, 3, 0]),
    'steps of no length, a negative one, NaN': (
        START + [['doStep', 0.0, 0.0], ['doStep', 0.0, -1e-3], ['doStep', float('nan'), 1e-3],
                 STEP], [0, 3, 3, 3, 0]),
    'a step that does not start where the last ended': (
        START + [['doStep', 5.0, 1e-3], STEP, ['doStep', 1e-3, 1e-3]], [0, 3, 0, 0]),
    'a state of another FMU': (
        START + [['other_state', 'theirs'], ['deserialize', 'theirs', 'x'], STEP, READ],
        [0, 0, 3, 0, 0]),
    'a freed state set again': (
        START + [['getFMUstate', 'a'], ['freeFMUstate', 'a'], ['setFMUstate', 'a'], STEP],
        [0, 0, 0, 3, 0]),
    'a step after terminate': (
        START + [STEP, ['terminate'], ['doStep', 1e-3, 1e-3], READ,
                 ['setReal', ['airspring.crushing_m'], [0.01]]], [0, 0, 0, 3, 0, 3]),
    'values read before initialisation': (
        [['instantiate'], READ, ['getReal', 'pipe.length_m'], ['setupExperiment'],
         ['enterInitializationMode'], READ],
        [None, 3, 3, 0, 0, 0]),
    'out of turn: initialisation twice, exit before enter, a state before the start': (
        [['instantiate'], ['exitInitializationMode'], ['getFMUstate', 'a'], ['setupExperiment'],
         ['enterInitializationMode'], ['enterInitializationMode'], ['exitInitializationMode'],
         STEP], [None, 3, 3, 0, 0, 3, 0, 0]),
    'inputs and parameters not finite or out of range, an output set': (
        [['instantiate'], ['setupExperiment'], ['enterInitializationMode'],
         ['setReal', ['pipe.length_m'], [-1.0]], ['setReal', ['airspring.crushing_m'],
                                                  [float('nan')]],
         ['setReal', ['internal_step_s'], [float('inf')]], ['setReal', [FORCE], [1.0]],
         ['getReal', 'pipe.length_m'], ['exitInitializationMode'], STEP],
        [None, 0, 0, 3, 3, 3, 3, 0, 0, 0]),
    'a crushing beyond the stroke': (
        START + [['setReal', ['airspring.crushing_m'], [5.0]], STEP,
                 ['setReal', ['airspring.crushing_m'], [0.0]], STEP, READ],
        [0, 0, 3, 0, 0, 0]),
    'functions the FMU does not provide': (
        START + [['getDirectionalDerivative'], ['getRealStatus', 2], ['cancelStep'], STEP],
        [0, 3, 0, 3, 0]),
    'a wrong GUID, and model exchange': (
        [['instantiate', {'guid': '{00000000-0000-0000-0000-000000000000}'}],
         ['instantiate', {'kind': 'me'}]], [-1, -1]),
}


@pytest.fixture(scope='module')
def fmus(tmp_path_factory):
    """Table 1's FMU and another (the car's), whose state is not Table 1's."""
    from pneumatic_suspension.fmi.build import build_fmu
    directory = tmp_path_factory.mktemp('fmus')
    return (build_fmu(find_config_file('paper_table1.yaml'), directory / 'table1.fmu'),
            build_fmu(find_config_file('car.yaml'), directory / 'car.fmu'))


def run_sequence(fmu: Path, calls: list, other: Path) -> tuple:
    """The calls in a process of their own: its exit code, and a line per call made."""
    run = subprocess.run([sys.executable, str(SEQUENCES), str(fmu), json.dumps(calls),
                          str(other)], capture_output=True, text=True, timeout=300)
    return run, [json.loads(line) for line in run.stdout.splitlines()]


@pytest.mark.parametrize('case', sorted(CASES))
def test_a_hostile_call_sequence_is_refused_and_the_host_lives(case, fmus):
    calls, statuses = CASES[case]
    run, lines = run_sequence(*fmus[:1], calls, fmus[1])
    assert run.returncode == 0, f'the host died ({run.returncode}): {run.stderr[-2000:]}'
    assert len(lines) == len(calls)
    got = [line['status'] if expected is not None else None
           for line, expected in zip(lines, statuses)]
    assert got == statuses, '\n'.join(json.dumps(line) for line in lines)
    for line in lines:
        errors = [message for status, message in line['log'] if status >= 3]
        if line['status'] in (3, -1):
            # One sentence, logged with logging off: never a traceback; fatal only for an
            # instance that could not be made.
            assert len(errors) == 1, line
            assert 'Traceback' not in errors[0] and len(errors[0]) > 20, line
            fatal = [status for status, _ in line['log'] if status == 4]
            assert not fatal or line['call'][0] == 'instantiate', line
        else:
            assert not errors, line


def test_a_refused_value_is_not_written_and_a_refused_set_changes_nothing(fmus):
    """An array is read or written whole or not at all: a good reference beside a bad one
    leaves the master's array as it was, and the good one's value unset."""
    calls = START + [['setReal', ['airspring.crushing_m', FORCE], [0.01, 1.0]],
                     ['getReal', 'airspring.crushing_m'],
                     ['getReal', 'airspring.crushing_m', 4294967295]]
    run, lines = run_sequence(fmus[0], calls, fmus[1])
    assert [line['status'] for line in lines] == [0, 3, 0, 3]
    assert lines[2]['value'] == [0.0]               # the crushing not set by the refused call


def test_the_refusal_sentences_name_what_was_wrong(fmus):
    calls = START + [['getReal', 4294967295], ['setReal', ['pipe.length_m'], [2.0]],
                     ['doStep', 0.0, 1e6], ['getBoolean', FORCE]]
    run, lines = run_sequence(fmus[0], calls, fmus[1])
    logs = [line['log'][0][1] for line in lines[1:]]
    assert 'value reference 4294967295' in logs[0] and 'value references 0 to' in logs[0]
    assert 'pipe.length_m is a fixed parameter' in logs[1]
    assert 'internal steps' in logs[2] and '100000' in logs[2]
    assert f'{FORCE}, a Real, not a Boolean' in logs[3]
