"""A property-based fuzz of the command line and the configuration.

Random values for every option and every configuration key (NaN, inf, null,
huge, negative, wrong types, text), on the command line and in a YAML file:
each case either runs and writes only finite numbers, or exits with status
2 and one line naming what was wrong; never an exception, never a hang.
``pytest --hypothesis-show-statistics`` shows how the cases ended;
``PNEUMATIC_FUZZ_EXAMPLES=2000`` tries more cases than the suite's 60.
"""
import contextlib
import csv
import io
import json
import math
import os
from pathlib import Path
import tempfile

from hypothesis import HealthCheck, event, given, settings, strategies as st
import yaml

from pneumatic_suspension.cli import main
from pneumatic_suspension.configuration import MODEL_NAMES, SCHEMA, read_config

TABLE1 = read_config()
EXAMPLES = int(os.environ.get('PNEUMATIC_FUZZ_EXAMPLES', '60'))

#: Values a hostile or careless user types: numbers of every size and sign, the
#: IEEE specials, nulls, booleans, text, empty strings.
ANY_VALUE = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
    st.sampled_from(['nan', 'inf', '-inf', '~', 'null', 'true', '', 'abc', '1e400', '-0',
                     '0x10', '1,5']),
    st.none(), st.booleans(), st.text(max_size=8))


def _text(value) -> str:
    return 'null' if value is None else str(value)


@st.composite
def _overrides(draw, count=st.integers(0, 3)):
    """``--set KEY=VALUE`` pairs: real keys with hostile values, or a wrong key."""
    keys = st.sampled_from([key.path for key in SCHEMA] + ['pipe.colour', 'bellow'])
    arguments = []
    for _ in range(draw(count)):
        arguments += ['--set', f'{draw(keys)}={_text(draw(ANY_VALUE))}']
    return arguments


@st.composite
def _options(draw, sensible: dict):
    """Every option sensible or left out, but one (or none) with a hostile value."""
    names = list(sensible)
    hostile = draw(st.sampled_from(names + [None]))
    line = []
    for name in names:
        if name == hostile:
            line += [name, _text(draw(ANY_VALUE))]
        elif draw(st.booleans()):
            line += [name, str(draw(sensible[name]))]
    return line


SIMULATE_OPTIONS = {
    '--model': st.sampled_from(list(MODEL_NAMES) + ['all']), '--frequency': st.floats(1.0, 40.0),
    '--amplitude': st.floats(0.0, 0.1), '--cycles': st.integers(1, 2),
    '--step': st.sampled_from([1e-3, 2e-3, 5e-4]), '--pipe-length': st.floats(0.05, 5.0),
    '--method': st.sampled_from(['auto', 'ros2', 'rk4', 'reference'])}
STEADY_OPTIONS = {'--points': st.integers(2, 20), '--pipe-length': st.floats(0.05, 20.0)}


@st.composite
def _command_line(draw):
    command = draw(st.sampled_from(['simulate', 'steady']))
    options = SIMULATE_OPTIONS if command == 'simulate' else STEADY_OPTIONS
    line = [command, '--no-plots'] + (['--quiet'] if command == 'simulate' else [])
    return line + draw(_options(options)) + draw(_overrides(st.integers(0, 1)))


def _run(arguments) -> tuple:
    """``(status, stdout, stderr)`` of the command line run in-process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(arguments)
        except SystemExit as exit_:           # argparse refuses an option
            status = exit_.code
    return status, out.getvalue(), err.getvalue()


def _refuse_nan(constant):
    raise AssertionError(f'{constant} written to JSON')


def _assert_finite_outputs(directory: Path):
    for path in directory.glob('*.json'):
        json.loads(path.read_text(), parse_constant=_refuse_nan)
    csv_path = directory / 'timeseries.csv'
    if csv_path.exists():
        with open(csv_path, newline='') as stream:
            for row in csv.DictReader(stream):
                assert all(math.isfinite(float(v)) for k, v in row.items() if k != 'model'), row


def _assert_ran_or_said_why(arguments, directory: Path):
    status, _, stderr = _run(arguments)
    event(f'{arguments[0]}: exit {status}')
    if status == 0:
        _assert_finite_outputs(directory)
    else:
        assert status == 2, (arguments, stderr)
        lines = stderr.strip().splitlines()
        assert lines and 'error: ' in lines[-1], (arguments, stderr)
        event(f'{arguments[0]}: refused by ' + ('argparse' if 'argument ' in lines[-1]
                                                 else 'validation'))


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(line=_command_line())
def test_every_command_line_runs_finite_or_says_what_is_wrong(line):
    with tempfile.TemporaryDirectory() as directory:
        summary = ['--summary-json', f'{directory}/summary.json'] if line[0] == 'simulate' \
            else ['--json', f'{directory}/steady.json']
        _assert_ran_or_said_why(line + ['--out-dir', directory] + summary, Path(directory))


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from([key.path for key in SCHEMA]), value=ANY_VALUE,
       model=st.sampled_from(MODEL_NAMES))
def test_every_configuration_value_runs_finite_or_is_named(key, value, model):
    raw = yaml.safe_load(yaml.safe_dump(TABLE1))
    section, _, name = key.rpartition('.')
    (raw.setdefault(section, {}) if section else raw)[name] = value
    with tempfile.TemporaryDirectory() as directory:
        config = Path(directory) / 'config.yaml'
        config.write_text(yaml.safe_dump(raw))
        _assert_ran_or_said_why(
            ['simulate', '--config', str(config), '--model', model, '--frequency', '10',
             '--cycles', '1', '--no-plots', '--quiet', '--out-dir', directory,
             '--summary-json', f'{directory}/summary.json'], Path(directory))
