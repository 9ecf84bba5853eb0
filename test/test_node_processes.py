"""The nodes as a user starts them (``python -m``, ``--ros-args``): stops and start-up mistakes.

Ctrl-C and SIGTERM end every node with status 0, no traceback, and a valid
bag for the recorder, every time; a mistake at start-up ends it with status
2 and one line naming what was wrong.
"""
import signal

from geometry_msgs.msg import WrenchStamped
import pytest
from rosbags.highlevel import AnyReader
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import FluidPressure, JointState

from conftest import node_process, stop
from pneumatic_suspension.recording.writer import BagWriter

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

NODES = {'pneumatic_model_node': 'pneumatic_model', 'excitation_node': 'excitation',
         'recorder_node': 'recorder', 'vehicle_node': 'vehicle'}


def _running(probe, module, namespace):
    """A condition: the node process spins (it published, or subscribed from its timer)."""
    if module == 'recorder_node':     # it subscribes to what appears, from its timer
        publisher = probe.create_publisher(FluidPressure, f'{namespace}/bellow_pressure', 10)
        return lambda: publisher.get_subscription_count() > 0
    if module == 'vehicle_node':      # waiting for a model, it reports its health
        reports = []
        probe.create_subscription(DiagnosticArray, '/diagnostics', lambda m: reports.extend(
            s.name for s in m.status), 10)
        return lambda: f'{namespace}/vehicle' in reports
    topic, kind = (('bellow_force', WrenchStamped) if module == 'pneumatic_model_node'
                   else ('bellow_displacement', JointState))
    received = []
    probe.create_subscription(kind, f'{namespace}/{topic}', received.append, 10)
    return lambda: bool(received)


@pytest.mark.parametrize('signal_number', [signal.SIGINT, signal.SIGTERM],
                         ids=['SIGINT', 'SIGTERM'])
@pytest.mark.parametrize('module', sorted(NODES))
def test_ctrl_c_and_sigterm_exit_0_without_a_traceback(ros, tmp_path, module, signal_number):
    probe = ros.probe()
    for trial, moment in enumerate(['while it starts', 'while it runs', 'while it runs']):
        bag = tmp_path / f'bag{trial}'
        namespace = f'{ros.namespace}/trial{trial}'
        bag_parameter = ['-p', f'bag:={bag}'] if module == 'recorder_node' else []
        process = node_process(module, namespace, *bag_parameter)
        if moment == 'while it starts':      # in the graph, its constructor not done
            ready = lambda: (NODES[module], namespace) in probe.get_node_names_and_namespaces()
        else:
            ready = _running(probe, module, namespace)
        ros.spin_until(lambda: ready() or process.poll() is not None,
                       f'{module} to be seen {moment}', timeout_s=60.0)
        process.send_signal(signal_number)
        stderr = stop(process)
        assert process.returncode == 0, (moment, stderr)
        assert 'Traceback' not in stderr and 'Error' not in stderr, (moment, stderr)
        assert f'{NODES[module]}: ' in stderr            # the summary of what it did
        if module == 'recorder_node':
            with AnyReader([bag]) as reader:             # a finished bag
                assert reader.message_count == 0


def _truncated_bag(tmp_path):
    with BagWriter(tmp_path / 'signal') as bag:
        bag.add_topic('/bellow_displacement', 'sensor_msgs/msg/JointState')
    path = tmp_path / 'signal' / 'signal_0.mcap'
    path.write_bytes(path.read_bytes()[:40])
    return tmp_path / 'signal'


@pytest.mark.parametrize('module, parameters, message', [
    ('recorder_node', ['bag:={existing}'], 'exists: a bag needs a new directory'),
    ('recorder_node', ['bag:={file}/bag'], 'could not create the bag (Not a directory)'),
    ('recorder_node', ['bag:={tmp}/b', 'compression:=foo'], "compression 'foo': expected"),
    ('recorder_node', ['bag:={tmp}/b', 'topic_regex:=('], "topic_regex '(': not a regular"),
    ('recorder_node', ['bag:={tmp}/b', 'queue_depth:=0'], 'queue_depth out of range. Min: 1'),
    ('recorder_node', ['bag:={tmp}/b', 'split_size_bytes:=-5'], 'split_size_bytes out of range'),
    ('excitation_node', ['signal:=bag', 'bag_path:={tmp}/none'], 'no such bag directory'),
    ('excitation_node', ['signal:=bag', 'bag_path:={truncated}'], 'not a complete MCAP file'),
    ('excitation_node', ['amplitude_m:=.nan'], 'amplitude_m = nan: expected finite'),
    ('excitation_node', ['rate_hz:=-1.0'], 'rate_hz out of range Min: 0.001'),
    ('excitation_node', ['rate_hz:=.nan'], 'rate_hz out of range'),
    ('pneumatic_model_node', ['config_file:={tmp}/none.yaml'], 'none.yaml: cannot read it'),
    ('pneumatic_model_node', ['bellow.volume_m3:=-1.0'], 'bellow.volume_m3 out of range'),
    ('pneumatic_model_node', ['rate_hz:=500'], "'rate_hz' to '500' of type 'INTEGER'"),
    ('pneumatic_model_node', ['rate_hz:=1e6'], 'rate_hz out of range Min: 1.0, Max: 20000.0'),
    # A misspelt parameter is refused, not ignored, with the names it was near.
    ('pneumatic_model_node', ['lockstp:=true'], 'no parameter lockstp (did you mean lockstep?); '
                                                'pneumatic_model_node --help lists'),
    ('pneumatic_model_node', ['bellow.volum_m3:=0.02'], 'did you mean bellow.volume_m3'),
    ('excitation_node', ['amplitud_m:=0.001'], 'no parameter amplitud_m (did you mean '
                                               'amplitude_m or amplitudes_m?)'),
    ('recorder_node', ['bagg:={tmp}/x'], 'no parameter bagg (did you mean bag?)'),
    ('vehicle_node', ['vehicle_file:={tmp}/none.yaml'], 'none.yaml: cannot read it'),
    ('vehicle_node', ['vehicle_file:={file}'], 'file: expected a mapping of keys, got str'),
    ('vehicle_node', ['track:=erri_medium'], "track 'erri_medium': expected one of erri_low"),
    ('vehicle_node', ['speed_kmh:=0.5'], 'speed_kmh out of range Min: 1.0'),
    ('vehicle_node', ['length_m:=100.0'], 'length_m out of range Min: 1000.0'),
])
def test_a_mistake_at_start_up_is_one_line_and_status_2(ros, tmp_path, module, parameters,
                                                        message):
    (tmp_path / 'existing').mkdir()
    (tmp_path / 'file').write_text('not a directory')
    places = {'existing': tmp_path / 'existing', 'file': tmp_path / 'file', 'tmp': tmp_path,
              'truncated': _truncated_bag(tmp_path) if 'truncated' in str(parameters) else ''}
    arguments = []
    for parameter in parameters:
        arguments += ['-p', parameter.format(**places)]
    process = node_process(module, ros.namespace, *arguments)
    stderr = stop(process)
    assert process.returncode == 2, stderr
    assert 'Traceback' not in stderr, stderr
    lines = [line for line in stderr.splitlines() if not line.startswith('[')]
    assert len(lines) == 1 and message in lines[0], stderr
    assert not (tmp_path / 'x').exists()          # nothing written where it was not asked
