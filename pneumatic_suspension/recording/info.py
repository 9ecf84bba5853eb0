"""What a bag holds, as ``ros2 bag info`` says it: files, size, duration, topics and counts.

rosbag2 has no PyPI wheel, so ``ros2 bag info`` is not to be had without a
ROS installation; ``pneumatic-suspension info BAG`` prints the same facts,
read from each MCAP file's summary (the records a complete file ends with).
"""
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from mcap.reader import make_reader

from .errors import BagError
from .reader import _reading, bag_files


@dataclass
class TopicInfo:
    name: str
    type: str
    count: int = 0
    serialization: str = 'cdr'


@dataclass
class BagInfo:
    """The facts of a bag: its files, their size, its time span and its topics."""

    path: Path
    files: list
    size_bytes: int = 0
    messages: int = 0
    start_ns: int = 0
    end_ns: int = 0
    topics: dict = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) * 1e-9 if self.messages else 0.0

    def describe(self) -> str:
        """The facts in ``ros2 bag info``'s layout."""
        def when(ns):
            moment = datetime.fromtimestamp(ns * 1e-9, tz=timezone.utc)
            return f'{moment:%b %d %Y %H:%M:%S}.{ns % 10**9 // 10**6:03d} UTC ({ns * 1e-9:.9f})'
        lines = [f'Files:             {", ".join(f.name for f in self.files)}',
                 f'Bag size:          {_size(self.size_bytes)}',
                 'Storage id:        mcap',
                 f'Duration:          {self.duration_s:.9f}s']
        if self.messages:
            lines += [f'Start:             {when(self.start_ns)}',
                      f'End:               {when(self.end_ns)}']
        lines.append(f'Messages:          {self.messages}')
        width = max((len(t.name) for t in self.topics.values()), default=0)
        for k, topic in enumerate(sorted(self.topics.values(), key=lambda t: t.name)):
            lines.append(f'{"Topic information: " if k == 0 else " " * 19}Topic: '
                         f'{topic.name:{width}s} | Type: {topic.type} | Count: {topic.count} | '
                         f'Serialization Format: {topic.serialization}')
        if not self.topics:
            lines.append('Topic information: none')
        return '\n'.join(lines)


def _size(size: int) -> str:
    for unit in ('B', 'KiB', 'MiB', 'GiB'):
        if size < 1024 or unit == 'GiB':
            return f'{size:.1f} {unit}' if unit != 'B' else f'{size} B'
        size /= 1024


def bag_info(path) -> BagInfo:
    """The facts of a bag directory or .mcap file; BagError if a file has no summary (its
    recorder was killed: ``reindex`` mends it)."""
    path = Path(path)
    files = bag_files(path)
    info = BagInfo(path, files)
    starts, ends = [], []
    for file in files:
        info.size_bytes += file.stat().st_size
        with _reading(file) as stream:
            summary = make_reader(stream).get_summary()
        if summary is None or summary.statistics is None:
            raise BagError(f'{file}: no summary (its recorder was stopped before it closed the '
                           f'file): `pneumatic-suspension reindex {file.parent}` mends it')
        statistics = summary.statistics
        info.messages += statistics.message_count
        if statistics.message_count:
            starts.append(statistics.message_start_time)
            ends.append(statistics.message_end_time)
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            topic = info.topics.setdefault(channel.topic, TopicInfo(
                channel.topic, schema.name if schema else '', 0, channel.message_encoding))
            topic.count += statistics.channel_message_counts.get(channel_id, 0)
    if starts:
        info.start_ns, info.end_ns = min(starts), max(ends)
    return info
