"""Bag directories in rosbag2's MCAP layout, readable by ``ros2 bag``, Foxglove and ``mcap``.

A bag is a directory ``NAME/`` holding ``NAME_0.mcap``, ``NAME_1.mcap``, ...
(one per split) and ``metadata.yaml``. Each MCAP file has the ``ros2``
profile; one schema per message type, encoding ``ros2msg``, with the full
definition text (:mod:`.definitions`); one channel per topic, message
encoding ``cdr``, with the ``offered_qos_profiles`` and ``topic_type_hash``
metadata; zstd-compressed chunks; and, when it is closed, the ``rosbag2``
metadata record (the bag's metadata as YAML under ``serialized_metadata``).
Messages are the serialized CDR bytes as received: nothing is decoded.
"""
from contextlib import contextmanager
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import time
from typing import Optional

from mcap.writer import CompressionType, Writer
import yaml

from .. import __version__
from .definitions import full_definition, type_hash
from .errors import BagError

METADATA_VERSION = 9            # rosbag2's metadata.yaml of ROS 2 Jazzy
#: A chunk goes to the file when it holds this many message bytes (mcap's default; in
#: bench/bench_nodes.py 256 KiB chunks lost messages at 20 000 a second in a run where
#: 1 MiB did not, on a VM noisy at that rate) ...
DEFAULT_CHUNK_BYTES = 1024 * 1024
#: ... or when its first message is this old [s]: what a kill -9 may lose.
DEFAULT_CHUNK_DURATION_S = 0.5
_INFINITE = {'sec': 9223372036, 'nsec': 854775807}      # RMW_DURATION_INFINITE


def _check_limit(name: str, value, minimum, integer: bool = False) -> None:
    """A writer option: a finite number (an integer if asked) of at least ``minimum``."""
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds) or not (
            math.isfinite(value) and value >= minimum):
        kind = 'an integer' if integer else 'a number'
        raise BagError(f'{name} = {value!r}: expected {kind} >= {minimum:g}')


def qos_profile(history: str = 'keep_last', depth: int = 10, reliability: str = 'reliable',
                durability: str = 'volatile', deadline=None, lifespan=None,
                liveliness: str = 'automatic', liveliness_lease_duration=None,
                avoid_ros_namespace_conventions: bool = False) -> dict:
    """One offered QoS profile as rosbag2 (metadata version 9) writes it."""
    return {'history': history, 'depth': depth, 'reliability': reliability,
            'durability': durability, 'deadline': deadline or dict(_INFINITE),
            'lifespan': lifespan or dict(_INFINITE), 'liveliness': liveliness,
            'liveliness_lease_duration': liveliness_lease_duration or dict(_INFINITE),
            'avoid_ros_namespace_conventions': avoid_ros_namespace_conventions}


@dataclass
class TopicRecord:
    """A recorded topic and what was written of it."""

    name: str
    type: str
    offered_qos_profiles: list
    type_hash: str
    message_count: int = 0

    def metadata(self) -> dict:
        return {'topic_metadata': {'name': self.name, 'type': self.type,
                                   'serialization_format': 'cdr',
                                   'offered_qos_profiles': self.offered_qos_profiles,
                                   'type_description_hash': self.type_hash},
                'message_count': self.message_count}


@dataclass
class FileRecord:
    """One MCAP file of a bag and what it holds: its entry in the metadata."""

    path: Path
    first_ns: Optional[int] = None
    last_ns: Optional[int] = None
    message_count: int = 0

    def information(self) -> dict:
        start = self.first_ns or 0
        return {'path': self.path.name, 'starting_time': {'nanoseconds_since_epoch': start},
                'duration': {'nanoseconds': (self.last_ns or start) - start},
                'message_count': self.message_count}


@dataclass
class _OpenFile(FileRecord):
    """The file being written: its stream, writer, channels and what is in its open chunk."""

    stream: object = None
    writer: Optional[Writer] = None
    channels: dict = field(default_factory=dict)
    bytes_written: int = 0
    chunk_opened_s: Optional[float] = None    # monotonic time of the open chunk's first message
    chunk_bytes: int = 0                      # message bytes in the open chunk


def bag_metadata(topics, files, ros_distro: str) -> dict:
    """A bag's metadata, as ``metadata.yaml`` holds it (rosbag2 version 9).

    ``topics``: :class:`TopicRecord` s; ``files``: :class:`FileRecord` s in order.
    """
    written = [f for f in files if f.message_count]
    start = min((f.first_ns for f in written), default=0)
    end = max((f.last_ns for f in written), default=start)
    return {
        'version': METADATA_VERSION,
        'storage_identifier': 'mcap',
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.message_count for f in files),
        'topics_with_message_count': [r.metadata() for r in topics],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path.name for f in files],
        'files': [f.information() for f in files],
        'custom_data': {},
        'ros_distro': ros_distro,
    }


def write_metadata_file(directory: Path, metadata: dict) -> Path:
    """``metadata.yaml`` of a bag directory."""
    path = Path(directory) / 'metadata.yaml'
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump({'rosbag2_bagfile_information': metadata}, stream, sort_keys=False)
    return path


class BagWriter:
    """Write a bag directory; a context manager that always finalises what it wrote.

    Parameters
    ----------
    directory : path
        The bag directory; it must not exist yet (as with ``ros2 bag record``).
    split_size_bytes : int
        Start a new file once this many message bytes went into the current
        one; 0: never.
    split_duration_s : float
        Start a new file once its messages span this long, [s]; 0: never.
    compression : str
        ``'zstd'`` (rosbag2's default for MCAP here), ``'lz4'`` or ``'none'``.
    ros_distro : str
        Written to the metadata.
    chunk_size_bytes : int
        A chunk is written out once it holds this many bytes, > 0.
    chunk_duration_s : float
        ... or once its first message is this old (wall-clock time), [s], > 0.

    Crash safety: a chunk reaches the file (the operating system's cache)
    when it is full or ``chunk_duration_s`` old (:meth:`write`, or
    :meth:`flush_due` from a timer when messages stop), so a process killed
    with ``kill -9`` loses at most its open chunk, under a second of data;
    ``pneumatic-suspension reindex`` (:mod:`.reindex`) makes a bag of the
    rest. An error of the file system (a full disk) raises :class:`BagError`
    once, saying what was kept; the writer is then closed.
    """

    def __init__(self, directory: os.PathLike, split_size_bytes: int = 0,
                 split_duration_s: float = 0.0, compression: str = 'zstd',
                 ros_distro: str = 'jazzy', chunk_size_bytes: int = DEFAULT_CHUNK_BYTES,
                 chunk_duration_s: float = DEFAULT_CHUNK_DURATION_S):
        self.directory = Path(directory)
        if self.directory.exists():
            raise BagError(f'{self.directory} exists: a bag needs a new directory')
        try:
            self._compression = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4,
                                 'none': CompressionType.NONE}[compression]
        except (KeyError, TypeError):
            raise BagError(f'compression {compression!r}: expected zstd, lz4 or none') from None
        _check_limit('split_size_bytes', split_size_bytes, 0, integer=True)
        _check_limit('split_duration_s', split_duration_s, 0.0)
        _check_limit('chunk_size_bytes', chunk_size_bytes, 1, integer=True)
        _check_limit('chunk_duration_s', chunk_duration_s, 1e-3)
        self.split_size_bytes = int(split_size_bytes)
        self.split_duration_ns = int(split_duration_s * 1e9)
        self.chunk_size_bytes = int(chunk_size_bytes)
        self.chunk_duration_s = float(chunk_duration_s)
        self.ros_distro = ros_distro
        self.topics: dict = {}
        self._schemas: dict = {}
        self._closed_files: list = []
        self._file: Optional[_OpenFile] = None
        with self._file_system('create the bag'):
            self.directory.mkdir(parents=True)
            self._open_file()

    # -- topics and messages ----------------------------------------------
    def add_topic(self, name: str, type_name: str, offered_qos_profiles=None) -> TopicRecord:
        """Declare a topic (``/ns/bellow_force``, ``geometry_msgs/msg/WrenchStamped``)."""
        if self._file is None:
            raise BagError(f'{self.directory}: the bag is closed')
        if name in self.topics:
            return self.topics[name]
        record = TopicRecord(name, type_name, list(offered_qos_profiles or [qos_profile()]),
                             type_hash(type_name))
        with self._file_system('add a topic'):
            self._register_channel(self._file, record)
        self.topics[name] = record
        return record

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: Optional[int] = None) -> None:
        """One serialized (CDR) message of a declared topic, at ``log_time_ns`` [ns since 1970]."""
        if self._file is None:
            raise BagError(f'{self.directory}: the bag is closed')
        if topic not in self.topics:
            raise BagError(f'topic {topic!r} was not added to {self.directory}')
        current = self._file
        if current.message_count and self._split_due(current, len(data), log_time_ns):
            self.split()
            current = self._file
        record = self.topics[topic]
        try:    # not the context manager: this runs for every message, 20 000 a second
            current.writer.add_message(current.channels[topic], log_time=log_time_ns, data=data,
                                       publish_time=publish_time_ns or log_time_ns,
                                       sequence=record.message_count)
            current.chunk_bytes += len(data)
            if current.chunk_opened_s is None:
                current.chunk_opened_s = time.monotonic()
            if current.chunk_bytes >= self.chunk_size_bytes:
                self._write_chunk(current)
            else:
                self._flush_if_due(current)
        except OSError as error:
            self._fail('write a message', error)
        record.message_count += 1
        current.message_count += 1
        current.bytes_written += len(data)
        if current.first_ns is None or log_time_ns < current.first_ns:
            current.first_ns = log_time_ns
        if current.last_ns is None or log_time_ns > current.last_ns:
            current.last_ns = log_time_ns

    def _split_due(self, current: _OpenFile, size: int, log_time_ns: int) -> bool:
        too_big = self.split_size_bytes and current.bytes_written + size > self.split_size_bytes
        too_long = (self.split_duration_ns and current.first_ns is not None
                    and log_time_ns - current.first_ns >= self.split_duration_ns)
        return bool(too_big or too_long)

    # -- crash safety --------------------------------------------------------
    def _write_chunk(self, current: _OpenFile) -> None:
        """The open chunk to the file (the operating system's cache: safe from kill -9)."""
        current.writer.flush()
        current.chunk_opened_s, current.chunk_bytes = None, 0

    def _flush_if_due(self, current: _OpenFile) -> None:
        """Write the open chunk out if it is old enough."""
        if current.chunk_opened_s is not None and \
                time.monotonic() - current.chunk_opened_s >= self.chunk_duration_s:
            self._write_chunk(current)

    def flush_due(self) -> None:
        """Write the open chunk out if it is ``chunk_duration_s`` old: call it from a timer."""
        if self._file is not None:
            with self._file_system('write a chunk'):
                self._flush_if_due(self._file)

    @contextmanager
    def _file_system(self, what: str):
        """Turn an error of the file system into one BagError, the bag closed as far as it goes."""
        try:
            yield
        except OSError as error:
            self._fail(what, error)

    def _fail(self, what: str, error: OSError):
        self._abandon()
        recovery = (' The bag keeps what reached the disk: once there is room (free some, or '
                    f'copy {self.directory} to a disk with room), `pneumatic-suspension reindex '
                    'BAG` makes it readable.' if self._closed_files else '')
        raise BagError(f'{self.directory}: could not {what} ({error.strerror or error}); '
                       f'recording stopped.{recovery}') from error

    def _abandon(self) -> None:
        """Close the current file's stream without finishing it (the disk refuses more)."""
        current, self._file = self._file, None
        if current is not None:
            self._closed_files.append(current)      # what it holds counts in the summary
            try:
                current.stream.close()
            except OSError:
                pass

    # -- files -------------------------------------------------------------
    def _open_file(self):
        index = len(self._closed_files)
        path = self.directory / f'{self.directory.name}_{index}.mcap'
        stream = open(path, 'wb')
        # The writer never closes a chunk by itself: _write_chunk does, by size or age.
        writer = Writer(stream, chunk_size=2**62, compression=self._compression)
        writer.start(profile='ros2', library=f'pneumatic_suspension {__version__}')
        self._file = _OpenFile(path, stream=stream, writer=writer)
        self._schemas = {}
        for record in self.topics.values():
            self._register_channel(self._file, record)
        # The header reaches the disk now: a bag killed before its first
        # chunk is still an MCAP file that reindex recognises.
        stream.flush()

    def _register_channel(self, current: _OpenFile, record: TopicRecord):
        if record.type not in self._schemas:
            self._schemas[record.type] = current.writer.register_schema(
                name=record.type, encoding='ros2msg',
                data=full_definition(record.type).encode('utf-8'))
        current.channels[record.name] = current.writer.register_channel(
            topic=record.name, message_encoding='cdr', schema_id=self._schemas[record.type],
            metadata={'offered_qos_profiles': yaml.safe_dump(record.offered_qos_profiles,
                                                              sort_keys=False),
                      'topic_type_hash': record.type_hash})

    def _close_file(self):
        current = self._file
        self._file = None
        self._closed_files.append(current)
        try:
            current.writer.add_metadata('rosbag2', {
                'serialized_metadata': yaml.safe_dump(self.metadata(), sort_keys=False)})
            current.writer.finish()
        finally:
            current.stream.close()

    def split(self) -> Path:
        """Close the current file and start the next; returns the closed file's path."""
        if self._file is None:
            raise BagError(f'{self.directory}: the bag is closed')
        closed = self._file.path
        with self._file_system('split the bag'):
            self._close_file()
            self._open_file()
        return closed

    def close(self) -> None:
        """Finalise the last file and write ``metadata.yaml`` (idempotent)."""
        if self._file is None:
            return
        with self._file_system('close the bag'):
            self._close_file()
            write_metadata_file(self.directory, self.metadata())

    @property
    def closed(self) -> bool:
        return self._file is None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # -- metadata ----------------------------------------------------------
    def files(self) -> list:
        return self._closed_files + ([self._file] if self._file is not None else [])

    def metadata(self) -> dict:
        """The bag's metadata, as ``metadata.yaml`` holds it (rosbag2 version 9)."""
        return bag_metadata(self.topics.values(), self.files(), self.ros_distro)

    def summary(self) -> str:
        """What was recorded: topics, counts, duration (printed when a recorder stops)."""
        meta = self.metadata()
        lines = [f'{self.directory}: {meta["message_count"]} messages in '
                 f'{len(meta["files"])} file(s), {meta["duration"]["nanoseconds"] * 1e-9:.3f} s']
        for record in self.topics.values():
            lines.append(f'  {record.name} ({record.type}): {record.message_count}')
        return '\n'.join(lines)
