"""Recovering a bag whose recorder was killed or ran out of disk: ``pneumatic-suspension reindex``.

A recorder killed with ``kill -9`` (or stopped by a full disk) leaves its last
MCAP file without summary and footer, and the bag without ``metadata.yaml``:
no seeking reader opens it. Its chunks up to the last complete one are intact
(:class:`~.writer.BagWriter` writes one out when it is half a second old, or
full), so :func:`reindex` reads each damaged file as a stream up to the first
record it cannot read, writes those records again as a complete MCAP file
(the same schemas, channels with their QoS metadata, and messages with their
times; the damaged file kept as ``NAME.mcap.orig``), and writes
``metadata.yaml`` from the files' summaries, as rosbag2's ``ros2 bag
reindex`` does for its bags. Complete files are left as they are.
"""
from dataclasses import dataclass
import itertools
import os
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Channel, Footer, Header, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
import yaml

from ..files import open_regular
from .errors import BagError
from .reader import bag_mcap_files, not_mcap
from .writer import FileRecord, TopicRecord, bag_metadata, qos_profile, write_metadata_file


@dataclass
class FileRepair:
    """What reindex found in one file."""

    name: str
    complete: bool
    messages: int
    original: str = ''      # where the damaged file was kept

    def describe(self) -> str:
        if self.complete:
            return f'{self.name}: complete, {self.messages} messages'
        return (f'{self.name}: recovered {self.messages} messages, up to its last complete '
                f'chunk (the damaged file kept as {self.original})')


def _summary(path: Path):
    """The file's summary, or None if it has none that a seeking reader can find."""
    try:
        with open_regular(path, 'an MCAP file') as stream:
            return make_reader(stream).get_summary()
    except Exception:  # noqa: BLE001 -- any failure to read the summary: the file is damaged
        return None


def readable_records(path: Path):
    """Yield the records of a damaged file up to the damage (``Header``, ``Schema``, ...).

    A chunk is read whole before its records come out, so a chunk cut by the
    kill yields nothing; a record with a bad CRC ends the stream.
    """
    with open_regular(path, 'an MCAP file') as stream:
        reader = StreamReader(stream, validate_crcs=True)
        try:
            for record in reader.records:
                if isinstance(record, Footer):
                    return
                yield record
        except Exception:  # noqa: BLE001 -- truncation, a bad CRC, a cut compressed chunk
            return


def _rewrite(path: Path) -> FileRepair:
    """Write the readable records of ``path`` again as a complete file, in its place.

    The damaged original is kept beside it as ``NAME.mcap.orig``; a file that
    is not MCAP at all is refused and left as it is.
    """
    problem = not_mcap(path)
    if problem:
        raise BagError(f'{problem}; left as it is')
    temporary = path.with_name(path.name + '.reindex')
    try:
        messages = _copy_readable_records(path, temporary)
    except OSError as error:          # a full disk, most often: the bag's own, still full
        temporary.unlink(missing_ok=True)
        raise BagError(f'{temporary}: could not write the repaired file '
                       f'({error.strerror or error}); nothing was changed: free space on '
                       'that disk, or copy the bag to one with room and reindex it there') \
            from error
    original = path.with_name(path.name + '.orig')
    for k in itertools.count(1):     # an earlier reindex's original is kept too
        if not original.exists():
            break
        original = path.with_name(f'{path.name}.orig{k}')
    os.replace(path, original)
    os.replace(temporary, path)
    return FileRepair(path.name, False, messages, original.name)


def _copy_readable_records(path: Path, temporary: Path) -> int:
    """Write the readable records of ``path`` into a complete file ``temporary``; returns
    how many messages it holds."""
    schema_ids, channel_ids, messages = {}, {}, 0
    with open(temporary, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        started = False
        for record in readable_records(path):     # written as read: a large file is no burden
            if isinstance(record, Header):
                writer.start(profile=record.profile, library=record.library)
                started = True
            elif not started:
                break
            elif isinstance(record, Schema) and record.id not in schema_ids:
                schema_ids[record.id] = writer.register_schema(record.name, record.encoding,
                                                               record.data)
            elif isinstance(record, Channel) and record.id not in channel_ids:
                channel_ids[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                    record.metadata)
            elif isinstance(record, Message) and record.channel_id in channel_ids:
                writer.add_message(channel_ids[record.channel_id], record.log_time, record.data,
                                   record.publish_time, record.sequence)
                messages += 1
        if not started:                            # killed before its header: an empty bag
            writer.start(profile='ros2', library='pneumatic_suspension reindex')
        writer.finish()
    return messages


def _file_record(path: Path, summary, topics: dict) -> FileRecord:
    """The file's entry in the metadata, from its summary; its topics' counts added to ``topics``."""
    statistics = summary.statistics
    for channel in summary.channels.values():
        schema = summary.schemas.get(channel.schema_id)
        record = topics.get(channel.topic)
        if record is None:
            offered = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '')) or \
                [qos_profile()]
            record = topics[channel.topic] = TopicRecord(
                channel.topic, schema.name if schema else '', offered,
                channel.metadata.get('topic_type_hash', ''))
        record.message_count += statistics.channel_message_counts.get(channel.id, 0)
    if not statistics.message_count:
        return FileRecord(path)
    return FileRecord(path, statistics.message_start_time, statistics.message_end_time,
                      statistics.message_count)


def reindex(directory, ros_distro: str = '') -> list:
    """Make the bag in ``directory`` readable again; returns a :class:`FileRepair` per file.

    Damaged files are rewritten with every message up to their last complete
    chunk; ``metadata.yaml`` is written anew from all files.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise BagError(f'{directory}: not a bag directory')
    repairs, topics, files = [], {}, []
    for path in bag_mcap_files(directory):
        summary = _summary(path)
        if summary is None:
            repairs.append(_rewrite(path))
            summary = _summary(path)
        else:
            repairs.append(FileRepair(path.name, True, summary.statistics.message_count))
        files.append(_file_record(path, summary, topics))
    distro = ros_distro or os.environ.get('ROS_DISTRO', 'jazzy')
    try:
        write_metadata_file(directory, bag_metadata(topics.values(), files, distro))
    except OSError as error:
        raise BagError(f'{directory / "metadata.yaml"}: could not write it '
                       f'({error.strerror or error}): free space on that disk, or copy the '
                       'bag to one with room and reindex it there') from error
    return repairs
