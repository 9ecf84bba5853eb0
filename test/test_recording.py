"""Bags in rosbag2's MCAP layout: schemas, channels, splits, metadata, reading back."""
from mcap.reader import make_reader
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
import yaml

from pneumatic_suspension.recording import BagError, DefinitionNotFoundError
from pneumatic_suspension.recording.definitions import (SEPARATOR, definition_from_class,
                                                        full_definition, type_hash)
from pneumatic_suspension.recording.reader import bag_files, read_messages
from pneumatic_suspension.recording.writer import BagWriter, qos_profile

TOPIC = '/car/bellow_displacement'


def _joint_state(i):
    message = JointState()
    message.header.stamp.sec = i
    message.name = ['left']
    message.position = [0.001 * i]
    message.velocity = [0.1]
    # Not empty: rclpy's serialize_message pads a message that ends with an
    # empty float64 sequence with 4 bytes the wire does not carry.
    message.effort = [0.0]
    return serialize_message(message)


def _write(directory, count=50, **options):
    with BagWriter(directory, **options) as bag:
        bag.add_topic(TOPIC, 'sensor_msgs/msg/JointState', [qos_profile(depth=100)])
        for i in range(count):
            bag.write(TOPIC, _joint_state(i), 1_000_000_000 + i * 10_000_000)
    return bag


def test_schema_is_the_msg_text_with_each_dependency_once():
    text = full_definition('geometry_msgs/msg/WrenchStamped')
    assert text.startswith('# A wrench with reference coordinate frame and timestamp')
    for dependency in ('geometry_msgs/Wrench', 'geometry_msgs/Vector3', 'std_msgs/Header',
                       'builtin_interfaces/Time'):
        assert text.count(f'{SEPARATOR}\nMSG: {dependency}\n') == 1
    assert type_hash('geometry_msgs/msg/WrenchStamped').startswith('RIHS01_')


def test_files_have_the_ros2_profile_schemas_and_channel_metadata(tmp_path):
    _write(tmp_path / 'bag')
    [path] = bag_files(tmp_path / 'bag')
    assert path.name == 'bag_0.mcap'
    with open(path, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        metadata = dict((m.name, m.metadata) for m in reader.iter_metadata())
    assert header.profile == 'ros2'
    [schema] = summary.schemas.values()
    assert (schema.name, schema.encoding) == ('sensor_msgs/msg/JointState', 'ros2msg')
    assert schema.data.decode() == full_definition('sensor_msgs/msg/JointState')
    [channel] = summary.channels.values()
    assert channel.topic == TOPIC and channel.message_encoding == 'cdr'
    assert yaml.safe_load(channel.metadata['offered_qos_profiles'])[0]['depth'] == 100
    assert channel.metadata['topic_type_hash'] == type_hash('sensor_msgs/msg/JointState')
    assert summary.statistics.message_count == 50
    assert {chunk.compression for chunk in summary.chunk_indexes} == {'zstd'}
    serialized = yaml.safe_load(metadata['rosbag2']['serialized_metadata'])
    assert serialized['message_count'] == 50 and serialized['storage_identifier'] == 'mcap'


def test_messages_read_back_decoded(tmp_path):
    _write(tmp_path / 'bag')
    messages = list(read_messages(tmp_path / 'bag'))
    assert [m.header.stamp.sec for _, _, m in messages] == list(range(50))
    assert messages[7][2].position == pytest.approx([0.007])
    assert messages[7][1] == 1_070_000_000


@pytest.mark.parametrize('options, files', [({'split_size_bytes': 1000}, 5),
                                             ({'split_duration_s': 0.1}, 5)])
def test_splits_keep_every_message_and_the_metadata_true(tmp_path, options, files):
    _write(tmp_path / 'bag', **options)
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']
    assert info['version'] == 9 and info['ros_distro'] == 'jazzy'
    assert len(info['relative_file_paths']) == files
    assert sum(f['message_count'] for f in info['files']) == info['message_count'] == 50
    assert info['topics_with_message_count'][0]['message_count'] == 50
    assert info['duration']['nanoseconds'] == 490_000_000
    assert len(list(read_messages(tmp_path / 'bag'))) == 50


def test_without_msg_files_the_generated_classes_give_a_decodable_schema(tmp_path, monkeypatch):
    from pneumatic_suspension.recording import definitions
    text = definition_from_class('sensor_msgs/msg/JointState')
    assert text.splitlines()[:2] == ['std_msgs/Header header', 'string[] name']

    def missing(type_name):
        raise DefinitionNotFoundError(type_name)

    monkeypatch.setattr(definitions, 'msg_text', missing)
    definitions.full_definition.cache_clear()
    try:
        _write(tmp_path / 'bag', count=3)
        assert 'MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec' in \
            definitions.full_definition('sensor_msgs/msg/JointState')
    finally:
        definitions.full_definition.cache_clear()
    messages = list(read_messages(tmp_path / 'bag'))
    assert [m.position[0] for _, _, m in messages] == pytest.approx([0.0, 0.001, 0.002])


def test_misuse_is_reported(tmp_path):
    bag = _write(tmp_path / 'bag', count=1)
    with pytest.raises(BagError, match='exists'):
        BagWriter(tmp_path / 'bag')
    with pytest.raises(BagError, match='closed'):
        bag.write(TOPIC, b'', 0)
    with pytest.raises(BagError, match='no such bag'):
        bag_files(tmp_path / 'nothing')


def test_an_independent_rosbag2_reader_opens_the_bag(tmp_path):
    """rosbags, a conformant rosbag2 implementation, reads metadata, QoS and messages."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    _write(tmp_path / 'bag', split_size_bytes=1000)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == 50
        assert reader.ros_distro == 'jazzy'
        assert reader.duration == 490_000_000 + 1     # rosbags counts the last nanosecond
        [connection] = reader.connections
        assert (connection.topic, connection.msgtype) == (TOPIC, 'sensor_msgs/msg/JointState')
        assert connection.ext.offered_qos_profiles[0].depth == 100
        stamps = [store.deserialize_cdr(raw, connection.msgtype).header.stamp.sec
                  for _, _, raw in reader.messages()]
    assert stamps == list(range(50))


def test_info_says_what_a_bag_holds_as_ros2_bag_info_does(tmp_path, capsys):
    from pneumatic_suspension.cli import main
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic(TOPIC, 'sensor_msgs/msg/JointState', [qos_profile(depth=100)])
        for k in range(3):
            bag.write(TOPIC, serialize_message(JointState(name=['a'])), (10 + k) * 10**9)
    assert main(['info', str(tmp_path / 'bag')]) == 0
    out = capsys.readouterr().out
    assert 'Duration:          2.000000000s' in out and 'Messages:          3' in out
    assert f'Topic: {TOPIC} | Type: sensor_msgs/msg/JointState | Count: 3' in out
    path = tmp_path / 'bag' / 'bag_0.mcap'
    path.write_bytes(path.read_bytes()[:-200])         # its recorder killed: no summary
    assert main(['info', str(tmp_path / 'bag')]) == 2
    assert 'reindex' in capsys.readouterr().err


@pytest.mark.parametrize('content, message', [
    (b'hello\n', "not an MCAP file (its first bytes are b'hello\\n')"),
    (b'', 'empty, not an MCAP file yet'),
    (b'\x89MCAP0\r\nxx', 'not a complete MCAP file'),     # cut short after its magic
])
def test_info_says_in_one_line_what_a_file_that_is_no_bag_is(tmp_path, capsys, content, message):
    from pneumatic_suspension.cli import main
    path = tmp_path / 'x.mcap'
    path.write_bytes(content)
    assert main(['info', str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and 'Errno' not in err


def test_a_fifo_in_a_bag_is_refused_not_waited_on(tmp_path):
    """info, replay and reindex of a bag whose .mcap is a FIFO blocked for ever."""
    import os
    from pneumatic_suspension.cli import main
    bag = tmp_path / 'bag'
    bag.mkdir()
    os.mkfifo(bag / 'bag_0.mcap')
    for arguments in (['info', str(bag)], ['info', str(bag / 'bag_0.mcap')],
                      ['replay', str(bag), '--out', str(tmp_path / 'out')],
                      ['reindex', str(bag)]):
        assert main(arguments) == 2, arguments
    with pytest.raises(BagError, match='not a regular file'):
        bag_files(bag)
