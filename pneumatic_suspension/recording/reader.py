"""Reading bags back: the messages of a bag directory (or one .mcap file), decoded."""
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import yaml

from .errors import BagError


def bag_files(path) -> list:
    """The MCAP files of a bag directory, in order (from metadata.yaml if there is one)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'{path}: no such bag directory or .mcap file')
    metadata = path / 'metadata.yaml'
    if metadata.is_file():
        info = yaml.safe_load(metadata.read_text())['rosbag2_bagfile_information']
        return [path / name for name in info['relative_file_paths']]
    files = sorted(path.glob('*.mcap'))
    if not files:
        raise BagError(f'{path}: no .mcap file in it')
    return files


def joint_state_topic(path) -> str:
    """The only ``sensor_msgs/msg/JointState`` topic of a bag (an error if none or several)."""
    topics = set()
    for file in bag_files(path):
        with open(file, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        schemas = summary.schemas if summary else {}
        for channel in (summary.channels.values() if summary else ()):
            schema = schemas.get(channel.schema_id)
            if schema is not None and schema.name == 'sensor_msgs/msg/JointState':
                topics.add(channel.topic)
    if len(topics) != 1:
        raise BagError(f'{path}: {len(topics)} JointState topics ({", ".join(sorted(topics))}); '
                       'name the one to use')
    return topics.pop()


def read_messages(path, topics=None):
    """Yield ``(topic, log_time_ns, message)`` of a bag, decoded with ``mcap_ros2``.

    The messages are plain Python objects with the fields of their type.
    """
    for topic, log_time, _, decoded in read_records(path, topics):
        yield topic, log_time, decoded


def read_records(path, topics=None):
    """Yield ``(topic, log_time_ns, serialized bytes, decoded message)`` of a bag."""
    for file in bag_files(path):
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
                yield channel.topic, message.log_time, message.data, decoded
