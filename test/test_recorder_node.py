"""recorder_node on real DDS: topic selection, pause/resume/split, finalisation on SIGTERM."""
import os
import signal
import subprocess
import sys

from geometry_msgs.msg import WrenchStamped
import pytest
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import FluidPressure
from std_srvs.srv import Trigger
import yaml

from conftest import _domain_id
from pneumatic_suspension.nodes.recorder_node import RecorderNode
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
from pneumatic_suspension.recording.reader import bag_files, read_messages

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

QOS = qos_of(CONTRACT.topics['bellow_pressure'])


def _call(ros, probe, service, what):
    client = probe.create_client(Trigger, service)
    ros.spin_until(client.service_is_ready, f'{service} to be ready')
    future = client.call_async(Trigger.Request())
    ros.spin_until(future.done, what)
    assert future.result().success
    return future.result().message


def test_regex_selection_pause_resume_and_split(ros, tmp_path):
    probe = ros.probe()
    pressure = probe.create_publisher(FluidPressure, f'{ros.namespace}/bellow_pressure', QOS)
    force = probe.create_publisher(WrenchStamped, f'{ros.namespace}/bellow_force', QOS)
    recorder = ros.add(RecorderNode, parameter_overrides=[
        Parameter('bag', value=str(tmp_path / 'bag')),
        Parameter('topic_regex', value=f'{ros.namespace}/.*_pressure')])
    ros.spin_until(lambda: recorder.recording == {f'{ros.namespace}/bellow_pressure'},
                   'the recorder to subscribe to the pressure only')
    ros.spin_until(lambda: pressure.get_subscription_count() == 1, 'the subscription to match')
    topic = recorder.bag.topics[f'{ros.namespace}/bellow_pressure']

    def publish(values):
        for value in values:
            pressure.publish(FluidPressure(fluid_pressure=value))
            force.publish(WrenchStamped())

    publish([1.0, 2.0, 3.0])
    ros.spin_until(lambda: topic.message_count == 3, 'three pressures recorded')
    _call(ros, probe, f'{ros.namespace}/recorder/pause', 'the pause')
    publish([-1.0, -2.0])
    ros.spin_until(lambda: recorder.received == 5, 'the two paused pressures received')
    _call(ros, probe, f'{ros.namespace}/recorder/split', 'the split')
    _call(ros, probe, f'{ros.namespace}/recorder/resume', 'the resume')
    publish([4.0, 5.0])
    ros.spin_until(lambda: topic.message_count == 5, 'five pressures recorded')
    recorder.close()
    values = [m.fluid_pressure for _, _, m in read_messages(tmp_path / 'bag')]
    assert values == [1.0, 2.0, 3.0, 4.0, 5.0]
    assert [p.name for p in bag_files(tmp_path / 'bag')] == ['bag_0.mcap', 'bag_1.mcap']
    assert 'bellow_force' not in str(recorder.bag.topics)


def test_sigterm_finalises_a_valid_bag_and_prints_the_summary(ros, tmp_path):
    probe = ros.probe()
    publisher = probe.create_publisher(FluidPressure, f'{ros.namespace}/tank_pressure', QOS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain_id()))
    process = subprocess.Popen(
        [sys.executable, '-m', 'pneumatic_suspension.nodes.recorder_node', '--ros-args',
         '-r', f'__ns:={ros.namespace}', '-p', f'bag:={tmp_path / "bag"}'],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ros.spin_until(lambda: publisher.get_subscription_count() == 1,
                       'the recorder process to subscribe', timeout_s=60.0)
        for value in range(25):
            publisher.publish(FluidPressure(fluid_pressure=float(value)))
        # Every message acknowledged by the recorder's reliable reader.
        assert publisher.wait_for_all_acked(Duration(seconds=30))
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert f'{ros.namespace}/tank_pressure (sensor_msgs/msg/FluidPressure): 25' in stderr
    values = [m.fluid_pressure for _, _, m in read_messages(tmp_path / 'bag')]
    assert values == [float(v) for v in range(25)]
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    assert info['rosbag2_bagfile_information']['message_count'] == 25


def test_existing_bag_directory_is_refused(ros, tmp_path):
    (tmp_path / 'bag').mkdir()
    from pneumatic_suspension.recording import BagError
    with pytest.raises(BagError, match='exists'):
        ros.add(RecorderNode, parameter_overrides=[Parameter('bag', value=str(tmp_path / 'bag'))])


@pytest.mark.parametrize('reliability, durability', [
    ('reliable', 'volatile'), ('best_effort', 'volatile'), ('reliable', 'transient_local'),
    ('best_effort', 'transient_local')])
def test_offered_qos_is_written_with_rosbag2s_names(reliability, durability):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from pneumatic_suspension.nodes.recorder_node import offered_profile
    qos = QoSProfile(depth=7, reliability=getattr(ReliabilityPolicy, reliability.upper()),
                     durability=getattr(DurabilityPolicy, durability.upper()))
    profile = offered_profile(qos)
    assert (profile['reliability'], profile['durability'], profile['depth']) == (
        reliability, durability, 7)


def test_without_a_bag_it_records_into_a_dated_directory_that_git_ignores(ros, tmp_path,
                                                                          monkeypatch):
    import re
    from pathlib import Path
    monkeypatch.chdir(tmp_path)
    node = ros.add(RecorderNode)
    node.close()
    [bag] = tmp_path.glob('rosbag2_*')
    assert re.fullmatch(r'rosbag2_\d{4}_\d\d_\d\d-\d\d_\d\d_\d\d', bag.name)
    repository = Path(__file__).resolve().parent.parent
    ignored = subprocess.run(['git', 'check-ignore', '-q', f'{bag.name}/{bag.name}_0.mcap'],
                             cwd=repository)
    assert ignored.returncode == 0          # a bag left in the checkout is never committed
