"""A recorded chirp through the live model node, on a loaded machine.

A CPU burner runs beside the graph, as on a shared machine. Replayed
closed-loop (the excitation waits for each answer), the live node's answers
are the offline replay's bit for bit; paced by the clock, every sample that
is not answered has been counted by the model (refused, or missing from the
gaps in the stamps).
"""
import copy
import re

import pytest
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from conftest import node_process, stop
from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Chirp
from pneumatic_suspension.interfaces import stamp_nanoseconds
from pneumatic_suspension.nodes.excitation_node import ExcitationNode
from pneumatic_suspension.recording.reader import read_messages
from pneumatic_suspension.recording.writer import BagWriter
from pneumatic_suspension.studies.replay import replay

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

TOPIC = '/recorded/bellow_displacement'
CHIRP = Chirp(0.01, 0.5, 20.0, 1.5)


def _write_samples(directory, messages):
    with BagWriter(directory) as bag:
        bag.add_topic(TOPIC, 'sensor_msgs/msg/JointState')
        for message in messages:
            stamp = message.header.stamp
            bag.write(TOPIC, serialize_message(message), stamp.sec * 10**9 + stamp.nanosec)


def _recorded_chirp(directory):
    """The chirp as a car's recorder would have it: 1 kHz JointStates."""
    messages = []
    for k in range(1501):
        z, z_dot = CHIRP(k * 1e-3)
        message = JointState(name=['airspring'], position=[z], velocity=[z_dot])
        message.header.stamp.sec, message.header.stamp.nanosec = 1000 + k // 1000, \
            (k % 1000) * 10**6
        messages.append(message)
    _write_samples(directory, messages)



class ListeningExcitation(ExcitationNode):
    """The excitation, keeping each sample it sends (once: not its repeats) and every
    answer it hears: what the model was sent and gave, whatever the discovery's timing
    (a probe of its own could miss the first sample or answer)."""

    def __init__(self, **kwargs):
        self.sent, self.heard = [], []
        super().__init__(**kwargs)

    def _publish_next(self):
        published = self.published
        super()._publish_next()
        if self.published > published:
            self.sent.append(copy.deepcopy(self._message))

    def _on_answer(self, message):
        self.heard.append(message)
        super()._on_answer(message)


def _by_stamp(answers) -> list:
    """The forces of ``answers`` [N], each stamp's first (a repeated sample's answer again)."""
    forces = {}
    for answer in answers:
        forces.setdefault(stamp_nanoseconds(answer.header.stamp), answer.wrench.force.z)
    return list(forces.values())


def _live_graph(ros, tmp_path, lockstep: bool):
    """The recorded chirp from excitation_node into a model node in its own process;
    returns (the excitation, the model's summary)."""
    namespace = f'{ros.namespace}/{"closed" if lockstep else "paced"}'
    model = node_process('pneumatic_model_node', namespace, '-p', 'lockstep:=true')
    try:
        excitation = ros.add(ListeningExcitation, namespace=namespace, parameter_overrides=[
            Parameter('signal', value='bag'), Parameter('bag_path', value=str(tmp_path / 'bag')),
            Parameter('lockstep', value=lockstep), Parameter('answer_topic', value='bellow_force'),
            Parameter('wait_for_subscribers', value=1)])    # the model
        ros.spin_until(lambda: excitation.done or model.poll() is not None,
                       'the replay to end', timeout_s=120.0)
    finally:
        model.send_signal(2)
        summary = stop(model)
    return excitation, summary


def _offline(tmp_path, sent):
    """The offline replay of the samples sent: its forces."""
    _write_samples(tmp_path / 'sent', sent)
    replay(tmp_path / 'sent', tmp_path / 'replayed', load_model())
    return [m.wrench.force.z for topic, _, m in read_messages(tmp_path / 'replayed')
            if topic.endswith('bellow_force')]


def test_a_closed_loop_replay_beside_a_cpu_burner_is_the_offline_one_bit_for_bit(
        ros, tmp_path, cpu_burner):
    _recorded_chirp(tmp_path / 'bag')
    excitation, summary = _live_graph(ros, tmp_path, lockstep=True)
    assert excitation.published == 1501, summary
    assert (excitation.answers, excitation.unanswered, excitation.timed_out) == (1501, 0, 0)
    assert '0 samples refused, 0 samples missing' in summary
    assert _by_stamp(excitation.heard) == _offline(tmp_path, excitation.sent)


def test_a_paced_replay_beside_a_cpu_burner_counts_every_sample_it_loses(
        ros, tmp_path, cpu_burner):
    _recorded_chirp(tmp_path / 'bag')
    excitation, summary = _live_graph(ros, tmp_path, lockstep=False)
    assert excitation.published == 1501 and excitation.skipped == 0, summary
    refused, missing = (int(n) for n in re.search(
        r'(\d+) samples refused, (\d+) samples missing', summary).groups())
    # Every sample the model did not answer it refused or counted as missing.
    assert excitation.unanswered == refused + missing, summary
    if excitation.unanswered == 0:
        assert _by_stamp(excitation.heard) == _offline(tmp_path, excitation.sent)
