"""The pneumatic-suspension command line, run in-process."""
import csv
import json
import re

import numpy as np
import pytest

from pneumatic_suspension.cli import main
from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.model import SUSPENSION_OUTPUTS
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS
from pneumatic_suspension.studies.simulation import simulate

SUMMARY_KEYS = {'pressure_ratio_min', 'mach_exit_max', 'mass_flow_abs_max_kg_s',
                'p_bellow_min_Pa', 'p_bellow_max_Pa', 'p_tank_min_Pa', 'p_tank_max_Pa',
                'force_amplitude_N'}


def test_simulate_all_writes_csv_figures_and_summary(tmp_path, capsys):
    summary_path = tmp_path / 'summary.json'
    code = main(['simulate', '--model', 'all', '--frequency', '10', '--cycles', '2',
                 '--out-dir', str(tmp_path), '--summary-json', str(summary_path), '--quiet'])
    assert code == 0
    summary = json.loads(summary_path.read_text())
    assert set(summary['models']) == set(PIPE_MODELS)
    for name, entry in summary['models'].items():
        assert SUMMARY_KEYS <= set(entry)
        # The paper's 10 Hz, 20 mm case, as the solve_ivp reference (rtol 1e-10) has it.
        signal = Sine(0.02, 10.0)
        reference = simulate(load_model(model=name), signal, 0.2, 1e-3,
                             method='reference').summary(signal.period_s)
        swing = reference['p_bellow_max_Pa'] - reference['p_bellow_min_Pa']
        for key in ('p_bellow_min_Pa', 'p_bellow_max_Pa'):
            assert entry[key] == pytest.approx(reference[key], abs=0.005 * swing), (name, key)
        assert entry['mass_flow_abs_max_kg_s'] == pytest.approx(
            reference['mass_flow_abs_max_kg_s'], rel=0.02)
        assert entry['force_amplitude_N'] == pytest.approx(reference['force_amplitude_N'],
                                                           rel=0.005)
    for name in PIPE_MODELS:
        assert (tmp_path / f'{name}.png').stat().st_size > 10_000
    assert (tmp_path / 'comparison.png').stat().st_size > 10_000
    with open(tmp_path / 'timeseries.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert set(rows[0]) == {'model', 'time_s', 'crushing_m', 'crushing_rate_m_s',
                            *SUSPENSION_OUTPUTS}
    assert len(rows) == 4 * 201
    table = capsys.readouterr().out
    for name in PIPE_MODELS:
        assert name in table


def test_simulate_pipe_length_and_set_override_the_configuration(tmp_path):
    summaries = {}
    for length in ('1.0', '0.5'):
        path = tmp_path / f'{length}.json'
        assert main(['simulate', '--model', 'oscillating_air_mass', '--frequency', '10',
                     '--cycles', '2', '--pipe-length', length, '--no-plots', '--quiet',
                     '--out-dir', str(tmp_path), '--summary-json', str(path)]) == 0
        summaries[length] = json.loads(path.read_text())['models']['oscillating_air_mass']
    # A shorter pipe carries more flow at 10 Hz (less inertia and friction).
    assert summaries['0.5']['mass_flow_abs_max_kg_s'] > summaries['1.0']['mass_flow_abs_max_kg_s']


def test_steady_writes_the_characteristic(tmp_path):
    path = tmp_path / 'steady.json'
    assert main(['steady', '--pipe-length', '1', '0.5', '--points', '21', '--json', str(path),
                 '--out-dir', str(tmp_path)]) == 0
    pipes = json.loads(path.read_text())['pipes']
    assert [p['pipe_length_m'] for p in pipes] == [1.0, 0.5]
    assert pipes[0]['critical_pressure_ratio'] < pipes[1]['critical_pressure_ratio']
    for pipe in pipes:
        points = pipe['points']
        assert len(points) == 21
        assert points[0]['pressure_ratio'] == 1.0 and points[0]['mass_flow_fanno_kg_s'] == 0.0
        for point in points:
            assert point['choked'] == (point['pressure_ratio'] <= pipe['critical_pressure_ratio'])
            assert set(point) == {'pressure_ratio', 'mass_flow_incompressible_kg_s',
                                  'mass_flow_fanno_kg_s', 'mach_exit_fanno', 'choked'}
    assert (tmp_path / 'steady.png').stat().st_size > 10_000


def test_bad_input_exits_2_with_a_message(tmp_path, capsys):
    assert main(['simulate', '--model', 'magic', '--no-plots', '--out-dir', str(tmp_path)]) == 2
    assert "--model 'magic'" in capsys.readouterr().err
    assert main(['simulate', '--set', 'tank.volume_m3=-1', '--no-plots',
                 '--out-dir', str(tmp_path)]) == 2
    assert 'tank.volume_m3 = -1.0' in capsys.readouterr().err
    assert main(['simulate', '--config', str(tmp_path / 'missing.yaml')]) == 2
    assert 'missing.yaml' in capsys.readouterr().err


#: Every option that takes a quantity, by command, and the unit its help must give.
UNITS = {
    'simulate': {'--pipe-length': '[m]', '--frequency': '[Hz]', '--amplitude': '[m]',
                 '--step': '[s]'},
    'steady': {'--pipe-length': '[m]'},
    'graph': {'--pipe-length': '[m]', '--frequency': '[Hz]', '--amplitude': '[m]',
              '--duration': '[s]', '--rate': '[Hz]'},
}


def _option_help(text: str) -> dict:
    """``{'--frequency': its help text}`` from an argparse help page."""
    blocks, current = {}, None
    for line in text.splitlines():
        match = re.match(r'\s{2}(-\S+)', line)
        if match:
            current = match.group(1).split(',')[0]
            blocks[current] = ''
        if current:
            blocks[current] += ' ' + line.strip()
    return blocks


@pytest.mark.parametrize('command', sorted(UNITS))
def test_help_explains_every_option_with_its_unit(command, capsys):
    with pytest.raises(SystemExit) as done:
        main([command, '--help'])
    assert done.value.code == 0
    blocks = _option_help(capsys.readouterr().out)
    for option, unit in UNITS[command].items():
        assert unit in ' '.join(blocks[option].split()), (option, blocks[option])
    assert 'Table 1' in blocks['--config']


def test_keys_lists_the_schema(capsys):
    assert main(['keys']) == 0
    text = capsys.readouterr().out
    assert 'pipe.length_m' in text and 'required' in text and '[m]' in text


def test_graph_command_writes_the_bag_and_its_figure(tmp_path, capsys, monkeypatch):
    from conftest import _domain_id
    monkeypatch.setenv('ROS_DOMAIN_ID', str(_domain_id()))
    bag = tmp_path / 'bag'
    assert main(['graph', '--duration', '0.2', '--frequency', '5', '--bag', str(bag),
                 '--namespace', f'/cli_{_domain_id()}', '--quiet',
                 '--model', 'oscillating_air_mass']) == 0
    out = capsys.readouterr().out
    assert 'bellow_force (geometry_msgs/msg/WrenchStamped)' in out
    assert (bag / 'metadata.yaml').is_file()
    assert (tmp_path / 'bag.png').stat().st_size > 10_000
    assert main(['graph', '--bag', str(bag)]) == 2          # never overwrites a bag
    assert 'exists' in capsys.readouterr().err
    assert main(['replay', str(bag), '--out', str(tmp_path / 'again'), '--quiet']) == 0
    assert 'x real time' in capsys.readouterr().out


def test_a_missing_extra_is_one_line_naming_it(tmp_path, capsys, monkeypatch):
    # pip install without [plots]: the figures' import fails, named, no traceback.
    import sys
    monkeypatch.setitem(sys.modules, 'matplotlib', None)
    assert main(['steady', '--out-dir', str(tmp_path)]) == 2
    assert ("needs matplotlib, which the extra 'plots' installs: "
            "pip install 'pneumatic_suspension[plots]'") in capsys.readouterr().err


def test_a_node_without_the_ros_extra_is_one_line_naming_it():
    import subprocess
    import sys
    run = subprocess.run([sys.executable, '-c',
                          "import sys; sys.modules['rclpy'] = None\n"
                          'from pneumatic_suspension.nodes.entry_points import recorder_node\n'
                          'sys.exit(recorder_node())'], capture_output=True, text=True)
    assert run.returncode == 2 and 'Traceback' not in run.stderr, run.stderr
    assert "recorder_node: needs rclpy, which the extra 'ros' installs" in run.stderr


def test_replay_draws_a_hole_in_the_samples_as_a_hole(tmp_path, capsys):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from pneumatic_suspension.figures import _broken_at_gaps, _gap_indices
    from pneumatic_suspension.recording.writer import BagWriter
    kept = [k for k in range(400) if not 200 <= k < 250]         # 50 samples lost
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/r/bellow_displacement', 'sensor_msgs/msg/JointState')
        for k in kept:
            message = JointState(name=['airspring'], position=[0.001 * (k % 7)], velocity=[0.0])
            message.header.stamp.sec, message.header.stamp.nanosec = 5, k * 10**6
            bag.write('/r/bellow_displacement', serialize_message(message), 5 * 10**9 + k * 10**6)
    times = [k * 1e-3 for k in kept]
    assert list(_gap_indices(times)) == [199]
    broken_times, broken_values = _broken_at_gaps(times, times)
    assert len(broken_times) == len(times) + 1 and np.isnan(broken_values[200])
    assert main(['replay', str(tmp_path / 'bag'), '--out', str(tmp_path / 'out'),
                 '--png', str(tmp_path / 'replayed'), '--quiet']) == 0     # .png added
    assert (tmp_path / 'replayed.png').stat().st_size > 10_000
    # Checked before the replay: a directory, or a place no file can be written.
    for png, message in ((tmp_path, 'a directory'), ('/proc/x.png', 'cannot write in /proc')):
        assert main(['replay', str(tmp_path / 'bag'), '--out', str(tmp_path / 'again'),
                     '--png', str(png), '--quiet']) == 2
        assert message in capsys.readouterr().err and not (tmp_path / 'again').exists()
