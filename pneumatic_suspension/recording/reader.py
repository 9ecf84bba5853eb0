"""Reading bags back: the messages of a bag directory (or one .mcap file), decoded."""
from contextlib import contextmanager
import errno
from pathlib import Path
import re
import struct

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import yaml

from ..files import open_regular
from .errors import BagError

JOINT_STATE = 'sensor_msgs/msg/JointState'


def _split_index(path: Path) -> int:
    """The split number of ``NAME_3.mcap`` (rosbag2's file naming), for ordering."""
    match = re.search(r'_(\d+)\.mcap$', path.name)
    return int(match.group(1)) if match else -1


def bag_mcap_files(directory: Path) -> list:
    """The MCAP files of a bag directory in split order (``NAME_2`` before ``NAME_10``)."""
    files = sorted(Path(directory).glob('*.mcap'), key=lambda p: (_split_index(p), p.name))
    if not files:
        raise BagError(f'{directory}: no .mcap file in it')
    return files


def bag_files(path) -> list:
    """The MCAP files of a bag directory, in order (from metadata.yaml if there is one)."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f'{path}: ' + ('not a regular file or a directory (a FIFO, a device: '
                                      'it would never end); expected a bag'
                                      if path.exists() else 'no such bag directory or .mcap file'))
    metadata = path / 'metadata.yaml'
    if not metadata.is_file():
        return _regular(bag_mcap_files(path))
    try:
        info = yaml.safe_load(metadata.read_text(encoding='utf-8'))
        files = [path / name for name in info['rosbag2_bagfile_information'][
            'relative_file_paths']]
    except (yaml.YAMLError, KeyError, TypeError, UnicodeDecodeError) as error:
        raise BagError(f'{metadata}: not a rosbag2 metadata file ({error}); '
                       f'`pneumatic-suspension reindex {path}` writes it anew') from error
    missing = [f.name for f in files if not f.exists()]
    if missing:
        raise BagError(f'{path}: metadata.yaml lists {", ".join(missing)}, which is not there')
    return _regular(files)


def _regular(files: list) -> list:
    """``files``, each a regular file (a FIFO would block its reader for ever)."""
    for file in files:
        if not file.is_file():
            raise BagError(f'{file}: not a regular file (a FIFO, a device, a directory); a '
                           'bag\'s files are MCAP files')
    return files


#: The first bytes of every MCAP file.
MCAP_MAGIC = b'\x89MCAP0\r\n'


def not_mcap(path: Path):
    """Why ``path`` is no MCAP file at all (it begins as another format does), or None (an
    MCAP file, complete or not, or empty)."""
    with open_regular(path, 'an MCAP file') as stream:
        magic = stream.read(len(MCAP_MAGIC))
    if magic and magic != MCAP_MAGIC[:len(magic)]:
        return f'{path}: not an MCAP file (its first bytes are {magic!r})'
    return None


@contextmanager
def _reading(file: Path):
    """Open an MCAP file of a bag; a file the reader cannot read is a BagError saying what to do."""
    try:
        with open_regular(file, 'an MCAP file') as stream:
            yield stream
    except OSError as error:
        if error.errno != errno.EINVAL:     # a seek before its start: a file cut short
            raise
        raise _unreadable(file, EOFError('it ends before its own summary')) from error
    except (McapError, ValueError, EOFError, struct.error) as error:
        raise _unreadable(file, error) from error


def _unreadable(file: Path, error: Exception) -> BagError:
    """What to say of a file the MCAP reader cannot read: another format's, or one cut short."""
    problem = not_mcap(file)
    if problem:
        return BagError(problem)
    if file.stat().st_size == 0:
        return BagError(f'{file}: empty, not an MCAP file yet (its recorder stopped before it '
                        'wrote anything)')
    return BagError(f'{file}: not a complete MCAP file ({str(error) or type(error).__name__}); if '
                    f'its recorder was killed, `pneumatic-suspension reindex {file.parent}` '
                    'recovers it')


def topic_types(path) -> dict:
    """``{topic: type name}`` of every channel of a bag."""
    types = {}
    for file in bag_files(path):
        with _reading(file) as stream:
            summary = make_reader(stream).get_summary()
            if summary is None:
                raise ValueError('it has no summary')
        for channel in summary.channels.values():
            schema = summary.schemas.get(channel.schema_id)
            types[channel.topic] = schema.name if schema is not None else ''
    return types


#: The contract's topic of the bellow motion (msg_defs/interfaces.yaml).
DISPLACEMENT = 'bellow_displacement'


def joint_state_topic(path, topic: str = '') -> str:
    """``topic`` if the bag has it as a ``sensor_msgs/msg/JointState``, or the bag's only one,
    or its only one named ``.../bellow_displacement`` (a car's graph also records its forces as
    a JointState, ``airspring_forces``).

    A BagError says what the bag has instead.
    """
    types = topic_types(path)
    if topic:
        if topic not in types:
            raise BagError(f'{path}: no topic {topic!r}; it has {", ".join(sorted(types))}')
        if types[topic] != JOINT_STATE:
            raise BagError(f'{path}: {topic} is a {types[topic]}, not a {JOINT_STATE}')
        return topic
    topics = sorted(name for name, kind in types.items() if kind == JOINT_STATE)
    displacements = [name for name in topics if name.rsplit('/', 1)[-1] == DISPLACEMENT]
    if len(topics) > 1 and len(displacements) == 1:
        return displacements[0]
    if len(topics) != 1:
        raise BagError(f'{path}: {len(topics)} JointState topics ({", ".join(topics)}); '
                       'name the one to use')
    return topics[0]


def read_messages(path, topics=None):
    """Yield ``(topic, log_time_ns, message)`` of a bag, decoded with ``mcap_ros2``.

    The messages are plain Python objects with the fields of their type.
    """
    for topic, log_time, _, decoded in read_records(path, topics):
        yield topic, log_time, decoded


def read_records(path, topics=None):
    """Yield ``(topic, log_time_ns, serialized bytes, decoded message)`` of a bag."""
    for file in bag_files(path):
        with _reading(file) as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(topics=topics):
                yield channel.topic, message.log_time, message.data, decoded
