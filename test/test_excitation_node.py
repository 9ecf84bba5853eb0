"""excitation_node on real rclpy: samples are the signal at their stamps; finite ones end."""
import pytest
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from pneumatic_suspension.realtime.excitation import Step, band_limited_random
from pneumatic_suspension.nodes.excitation_node import ExcitationNode
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)


def _listen(ros, received):
    probe = ros.probe()
    probe.create_subscription(JointState, f'{ros.namespace}/bellow_displacement',
                              received.append, qos_of(CONTRACT.topics['bellow_displacement']))
    return probe


def _signal_time(node, message):
    return node.signal_time(message.header.stamp)


def test_finite_step_publishes_the_signal_and_ends(ros):
    received = []
    probe = _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='step'), Parameter('step_start_s', value=0.05),
        Parameter('rise_time_s', value=0.05), Parameter('step_height_m', value=0.012),
        Parameter('airspring_names', value=['left', 'right'])])
    ros.spin_until(lambda: node.done, 'the step to end')
    ros.spin_until(lambda: len(received) == node.published, 'every sample to arrive')
    step = Step(0.012, 0.05, 0.05)
    for message in received:
        t = _signal_time(node, message)
        assert t <= step.duration_s + 1e-9
        z, z_dot = step(t)
        assert list(message.name) == ['left', 'right']
        assert list(message.position) == pytest.approx([z, z], abs=1e-9)
        assert list(message.velocity) == pytest.approx([z_dot, z_dot], abs=1e-6)
    assert received[-1].position[0] == pytest.approx(0.012)
    assert probe.count_publishers(f'{ros.namespace}/bellow_displacement') == 1


def test_random_signal_is_the_seeded_one(ros):
    received = []
    _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='random'), Parameter('seed', value=5),
        Parameter('duration_s', value=0.05)])
    ros.spin_until(lambda: node.done and len(received) == node.published, 'the signal to end')
    expected = band_limited_random(0.005, 0.5, 20.0, seed=5)
    for message in received:
        assert message.position[0] == pytest.approx(
            expected(_signal_time(node, message))[0], abs=1e-12)


def test_per_airspring_delays_lag_each_signal_and_extend_a_finite_one(ros):
    """A rear bogie sees the front's step 0.03 s later: held at the start until then."""
    received = []
    _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='step'), Parameter('step_start_s', value=0.01),
        Parameter('rise_time_s', value=0.02), Parameter('step_height_m', value=0.01),
        Parameter('airspring_names', value=['front', 'rear']),
        Parameter('delays_s', value=[0.0, 0.03])])
    step = Step(0.01, 0.01, 0.02)
    assert node.duration_s == pytest.approx(step.duration_s + 0.03)
    ros.spin_until(lambda: node.done and len(received) == node.published, 'the step to end')
    for message in received:
        t = _signal_time(node, message)
        rear = step(max(t - 0.03, 0.0))
        assert list(message.position) == pytest.approx([step(t)[0], rear[0]], abs=1e-12)
        assert message.velocity[1] == pytest.approx(rear[1] if t >= 0.03 else 0.0, abs=1e-9)
    assert received[-1].position[1] == pytest.approx(0.01)
    with pytest.raises(ValueError, match='delays_s: 3 values for 2 airsprings'):
        ros.add(ExcitationNode, parameter_overrides=[
            Parameter('airspring_names', value=['front', 'rear']),
            Parameter('delays_s', value=[0.0, 0.1, 0.2])])
    for delays in ([-0.1], [1e308]):
        with pytest.raises(ValueError, match=r'expected delays in \[0, 3600\] s'):
            ros.add(ExcitationNode, parameter_overrides=[Parameter('delays_s', value=delays)])


def test_invalid_signal_is_refused(ros):
    with pytest.raises(ValueError, match="signal 'noise'"):
        ros.add(ExcitationNode, parameter_overrides=[Parameter('signal', value='noise')])


def test_bag_signal_replays_a_recording_faster(ros, tmp_path):
    from test_excitation import _sine_bag
    from pneumatic_suspension.realtime.excitation import Sine, recorded_signal
    _sine_bag(tmp_path / 'bag', Sine(0.02, 4.0), duration=0.4)
    received = []
    _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='bag'), Parameter('bag_path', value=str(tmp_path / 'bag')),
        Parameter('bag_airspring_name', value='left'), Parameter('time_scale', value=4.0)])
    ros.spin_until(lambda: node.done and len(received) == node.published, 'the replay to end')
    assert node.duration_s == pytest.approx(0.1)
    expected = recorded_signal(tmp_path / 'bag', airspring_name='left', time_scale=4.0)
    for message in received:
        assert message.position[0] == pytest.approx(
            expected(_signal_time(node, message))[0], abs=1e-12)
    assert received[-1].position[0] == pytest.approx(Sine(0.02, 4.0)(0.4)[0], abs=1e-9)


def test_samples_are_stamped_on_the_rate_s_grid_with_none_skipped(ros):
    # Paced by a timer whose ticks come late on a loaded machine: a late tick
    # sends the samples it owes, so the stamps are k / rate_hz, k = 0, 1, 2 ...
    received = []
    _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('rate_hz', value=2000.0), Parameter('duration_s', value=0.3)])
    ros.spin_until(lambda: node.done and len(received) == node.published, 'the signal to end')
    times = [_signal_time(node, m) for m in received]
    assert node.published == 601 and node.skipped == 0
    assert times == pytest.approx([k / 2000.0 for k in range(601)], abs=1e-9)


def _distinct_times(node, messages) -> list:
    """The signal times [s] of ``messages`` in their order, a repeated stamp once."""
    return list(dict.fromkeys(_signal_time(node, m) for m in messages))


def _stand_in_model(ros, answers_to, stray=False):
    """A stand-in model on bellow_force; returns the samples it receives. It answers the
    ``n``-th of them (from 1) ``answers_to(n)`` times; ``stray``: each time followed by
    another run's answers, one stamped in 1970 and one 1000 s after the sample."""
    from geometry_msgs.msg import WrenchStamped
    probe = ros.probe('stand_in_model')
    answers = probe.create_publisher(WrenchStamped, f'{ros.namespace}/bellow_force',
                                     qos_of(CONTRACT.topics['bellow_force']))
    received = []

    def on_sample(message):
        received.append(message)
        for _ in range(answers_to(len(received))):
            answers.publish(WrenchStamped(header=message.header))
            if stray:
                answers.publish(WrenchStamped())
                ahead = WrenchStamped()     # not message.header, which it would change
                ahead.header.stamp.sec = message.header.stamp.sec + 1000
                ahead.header.stamp.nanosec = message.header.stamp.nanosec
                answers.publish(ahead)
    probe.create_subscription(JointState, f'{ros.namespace}/bellow_displacement', on_sample,
                              qos_of(CONTRACT.topics['bellow_displacement']))
    return received


def test_closed_loop_waits_for_each_answer_and_gives_up_on_a_missing_one(ros):
    received = _stand_in_model(ros, lambda n: int(n != 3))    # all but the third
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('lockstep', value=True), Parameter('rate_hz', value=100.0),
        Parameter('duration_s', value=0.1), Parameter('answer_timeout_s', value=0.2)])
    assert node.answer_topic == 'bellow_force'
    ros.spin_until(lambda: node.done, 'the closed loop to end')
    assert node.published == 11 and len(received) == 11 + node.resent
    assert (node.answers, node.unanswered, node.timed_out) == (10, 1, 1)
    assert _distinct_times(node, received) == pytest.approx([k / 100.0 for k in range(11)],
                                                            abs=1e-9)
    assert node.summary().startswith('11 samples published, 10 answered, 1 unanswered')


@pytest.mark.parametrize('lockstep', [True, False])
def test_a_first_sample_lost_to_discovery_is_sent_again_until_answered(ros, lockstep):
    """A model that never got the first sample, or whose answer went nowhere (the two ends
    of a topic matched at different times), is sent it again; paced, the clock waits."""
    received = _stand_in_model(ros, lambda n: int(n > 1))   # loses the first
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('lockstep', value=lockstep), Parameter('answer_topic', value='bellow_force'),
        Parameter('rate_hz', value=100.0), Parameter('duration_s', value=0.1),
        Parameter('wait_for_subscribers', value=1)])
    ros.spin_until(lambda: node.done and len(received) == node.published + node.resent,
                   'the signal to end')
    assert node.resent >= 1 and node.timed_out == 0
    assert (node.published, node.answers, node.unanswered) == (11, 11, 0)
    # Sample 0 again and again until answered, and only then the others.
    times = [_signal_time(node, m) for m in received]
    assert times[:node.resent + 1] == [0.0] * (node.resent + 1)
    assert times[node.resent + 1:] == pytest.approx([k / 100.0 for k in range(1, 11)], abs=1e-9)
    assert f'{node.resent} sent again before the first answer' in node.summary()


def test_the_resending_stops_at_the_first_timeout(ros):
    """A model that answers nothing (it refuses every sample, say) is sent each sample once
    after the first timed out: resending would only add refusals."""
    received = _stand_in_model(ros, lambda n: 0)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('lockstep', value=True), Parameter('rate_hz', value=100.0),
        Parameter('duration_s', value=0.02), Parameter('answer_timeout_s', value=0.6)])
    ros.spin_until(lambda: node.done and len(received) == node.published + node.resent,
                   'the signal to end', timeout_s=30.0)
    assert (node.published, node.answers, node.unanswered) == (3, 0, 3)
    assert node.resent <= 1                 # sample 0's, before its timeout; none after


def test_answers_again_to_a_sample_or_another_run_s_are_not_counted_as_answers(ros):
    received = _stand_in_model(ros, lambda n: 2, stray=True)    # every answer twice
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('lockstep', value=True), Parameter('rate_hz', value=100.0),
        Parameter('duration_s', value=0.1)])
    # Each sample received is answered twice (sample 0 once more for each time it was
    # sent again), each answer followed by two of other runs.
    ros.spin_until(lambda: node.done and node.repeated == node.answers + 2 * node.resent
                   and node.stray == 4 * (node.answers + node.resent), 'the repeats to come')
    assert (node.published, node.answers, node.unanswered) == (11, 11, 0)
    assert _distinct_times(node, received) == pytest.approx([k / 100.0 for k in range(11)],
                                                            abs=1e-9)


def test_an_unknown_answer_topic_is_refused(ros):
    with pytest.raises(ValueError, match="answer_topic 'bellow_pressure'"):
        ros.add(ExcitationNode, parameter_overrides=[
            Parameter('answer_topic', value='bellow_pressure')])


def test_a_car_s_recorded_bag_is_replayed_by_airspring_names(ros, tmp_path):
    # A bag of a car's two recorded channels, 'right' and 'left' in opposite phase.
    from test_excitation import _sine_bag
    from pneumatic_suspension.realtime.excitation import Sine
    sine = Sine(0.02, 4.0)
    _sine_bag(tmp_path / 'bag', sine, duration=0.2)
    received = []
    _listen(ros, received)
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='bag'), Parameter('bag_path', value=str(tmp_path / 'bag'))])
    ros.spin_until(lambda: node.done and len(received) == node.published, 'the replay to end')
    assert node.names == ['right', 'left'] and node.answer_topic == ''
    for message in received[:-1]:        # the last is the end, held: at rest
        z, z_dot = sine(_signal_time(node, message))
        assert list(message.name) == ['right', 'left']
        assert list(message.position) == pytest.approx([-z, z], abs=1e-9)
        assert list(message.velocity) == pytest.approx([-z_dot, z_dot], abs=1e-6)
    # Names it has, in another order, with gains; names it lacks are refused by name.
    node = ros.add(ExcitationNode, parameter_overrides=[
        Parameter('signal', value='bag'), Parameter('bag_path', value=str(tmp_path / 'bag')),
        Parameter('airspring_names', value=['left', 'right']), Parameter('gains', value=[2.0, 1.0]),
        Parameter('lockstep', value=True)])
    assert node.names == ['left', 'right'] and node.answer_topic == 'airspring_forces'
    (z, z_dot), (positions, velocities) = sine(0.05), node._motion(0.05)
    assert positions == pytest.approx([2 * z, -z], abs=1e-9)
    assert velocities == pytest.approx([2 * z_dot, -z_dot], abs=1e-6)
    from pneumatic_suspension.recording import BagError
    with pytest.raises(BagError, match="has no entry '2L'"):
        ros.add(ExcitationNode, parameter_overrides=[
            Parameter('signal', value='bag'), Parameter('bag_path', value=str(tmp_path / 'bag')),
            Parameter('airspring_names', value=['left', '2L'])])
