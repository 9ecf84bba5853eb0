"""A recorder killed with kill -9, or stopped by a full disk: at most the open chunk is lost.

The recorder runs in its own process; the test publishes numbered samples,
synchronises on what has reached the file (read as a stream, as reindex
reads it), kills the process, reindexes the bag and opens it with the mcap
reader, rosbags (an independent rosbag2 implementation) and ``replay``'s
reader. Every message that was on disk at the kill must come back, in order.
"""
import resource
import signal
import subprocess
import sys
from pathlib import Path

from mcap.reader import make_reader
from mcap.records import Message
import pytest
from rclpy.qos import HistoryPolicy
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from conftest import node_process, stop
from pneumatic_suspension.cli import main as cli
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
from pneumatic_suspension.recording import BagError
from pneumatic_suspension.recording.reader import read_messages
from pneumatic_suspension.recording.reindex import readable_records

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)


def _sample(k: int) -> JointState:
    message = JointState(name=['airspring'], position=[float(k)], velocity=[0.0])
    message.header.stamp.sec = k
    return message


def _on_disk(bag: Path) -> int:
    """Messages that a stream reader finds in the bag's first file now."""
    path = bag / f'{bag.name}_0.mcap'
    if not path.exists():
        return 0
    return sum(isinstance(r, Message) for r in readable_records(path))


def _open_everywhere(bag: Path) -> list:
    """The positions recorded in ``bag``, read by three readers that must agree."""
    ours = [m.position[0] for _, _, m in read_messages(bag)]
    with AnyReader([bag]) as reader:
        theirs = [reader.deserialize(raw, connection.msgtype).position[0]
                  for connection, _, raw in reader.messages()]
    with open(bag / f'{bag.name}_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert ours == theirs
    assert summary.statistics.message_count == len(ours)
    return ours


class _Recording:
    """A recorder process and a publisher of numbered samples to it."""

    def __init__(self, ros, bag: Path, *ros_args, preexec_fn=None):
        self.ros, self.bag, self.sent = ros, bag, 0
        probe = ros.probe()
        spec = CONTRACT.topics['bellow_displacement']
        # Keep all: bursts of samples must reach the recorder, whatever its pace, so
        # that a gap in the bag can only be the recorder's.
        qos = qos_of(spec)
        qos.history = HistoryPolicy.KEEP_ALL
        self.publisher = probe.create_publisher(JointState, f'{ros.namespace}/{spec.name}', qos)
        self.process = node_process('recorder_node', ros.namespace, '-p', f'bag:={bag}',
                                    *ros_args, preexec_fn=preexec_fn)
        ros.spin_until(lambda: self.publisher.get_subscription_count() == 1 or
                       self.process.poll() is not None,
                       'the recorder process to subscribe', timeout_s=60.0)

    def publish(self, count: int):
        for _ in range(count):
            self.publisher.publish(_sample(self.sent))
            self.sent += 1

    def kill(self) -> str:
        self.process.send_signal(signal.SIGKILL)
        return stop(self.process)


@pytest.mark.parametrize('moment', ['before any message', 'after a chunk',
                                    'while messages stream in'])
def test_kill_9_then_reindex_keeps_every_message_on_disk(ros, tmp_path, moment):
    bag = tmp_path / 'bag'
    recording = _Recording(ros, bag)
    on_disk = 0
    if moment != 'before any message':
        recording.publish(300)
        # A chunk reaches the file within half a second of its first message.
        ros.spin_until(lambda: _on_disk(bag) >= 300, 'the first chunk on disk')
    if moment == 'while messages stream in':
        for _ in range(10):
            recording.publish(100)
            ros.executor.spin_once(timeout_sec=0.01)
    on_disk = _on_disk(bag)
    recording.kill()
    with pytest.raises(BagError, match='reindex'):      # unreadable until reindexed
        list(read_messages(bag))
    # A bag that holds no message says so, and its status says it too.
    assert cli(['reindex', str(bag)]) == (1 if moment == 'before any message' else 0)
    positions = _open_everywhere(bag)
    assert len(positions) >= on_disk
    assert positions == [float(k) for k in range(len(positions))]   # a prefix, in order
    assert (bag / 'metadata.yaml').is_file()


def _limit_file_size(limit: int = 3_000_000):
    """A disk that takes ``limit`` bytes per file: writes beyond fail with EFBIG, as on a full
    disk."""
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))


def test_a_full_disk_stops_the_recorder_with_one_message_and_a_recoverable_bag(ros, tmp_path):
    bag = tmp_path / 'bag'
    # Uncompressed, so that at least two chunks (1 MiB at most) fit before the limit.
    recording = _Recording(ros, bag, '-p', 'compression:=none', preexec_fn=_limit_file_size)
    while recording.process.poll() is None and recording.sent < 200_000:
        recording.publish(200)
        ros.executor.spin_once(timeout_sec=0.01)
    stderr = stop(recording.process)
    assert recording.process.returncode == 2, stderr
    assert 'Traceback' not in stderr
    [error] = [line for line in stderr.splitlines() if line.startswith('RecorderNode:')]
    assert 'could not write' in error and 'File too large' in error and 'reindex' in error
    assert 'once there is room' in error
    # reindex on the same full disk: one line naming the file, and nothing left behind.
    full = subprocess.run([sys.executable, '-m', 'pneumatic_suspension.cli', 'reindex', str(bag)],
                          preexec_fn=lambda: _limit_file_size(10_000), capture_output=True,
                          text=True)
    assert full.returncode == 2 and 'Traceback' not in full.stderr, full.stderr
    assert f'{bag}/bag_0.mcap.reindex: could not write the repaired file' in full.stderr
    assert 'free space on that disk, or copy the bag' in full.stderr
    assert not list(bag.glob('*.reindex')) and not list(bag.glob('*.orig'))
    assert cli(['reindex', str(bag)]) == 0
    positions = _open_everywhere(bag)
    assert len(positions) > 10_000
    assert positions == [float(k) for k in range(len(positions))]


def test_reindex_keeps_the_damaged_file_and_refuses_what_is_not_mcap(tmp_path):
    from pneumatic_suspension.recording.writer import BagWriter
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/t', 'sensor_msgs/msg/JointState')
    path = tmp_path / 'bag' / 'bag_0.mcap'
    original = path.read_bytes()
    path.write_bytes(original[:-30])                  # its footer cut
    assert cli(['reindex', str(tmp_path / 'bag')]) == 1     # repaired, and it holds nothing
    assert (tmp_path / 'bag' / 'bag_0.mcap.orig').read_bytes() == original[:-30]
    other = tmp_path / 'other'
    other.mkdir()
    (other / 'notes_0.mcap').write_text('not a bag, but named like one')
    with pytest.raises(BagError, match='not an MCAP file'):
        from pneumatic_suspension.recording.reindex import reindex
        reindex(other)
    assert (other / 'notes_0.mcap').read_text() == 'not a bag, but named like one'


def test_replay_never_removes_a_directory_it_did_not_create(tmp_path):
    from pneumatic_suspension.configuration import load_model
    from pneumatic_suspension.studies.replay import replay
    from pneumatic_suspension.recording.writer import BagWriter
    from rclpy.serialization import serialize_message
    with BagWriter(tmp_path / 'input') as bag:
        bag.add_topic('/bellow_displacement', 'sensor_msgs/msg/JointState')
        for k in range(2):
            sample = _sample(k)
            sample.effort = [0.0]
            bag.write('/bellow_displacement', serialize_message(sample), 10**9 * (k + 1))
    existing = tmp_path / 'results'
    existing.mkdir()
    (existing / 'keep.txt').write_text('mine')
    with pytest.raises(BagError, match='exists'):
        replay(tmp_path / 'input', existing, load_model())
    assert (existing / 'keep.txt').read_text() == 'mine'
