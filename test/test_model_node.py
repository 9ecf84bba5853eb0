"""pneumatic_model_node on real rclpy and DDS.

Lockstep against the offline simulation, determinism, parameter rejection,
namespaced airsprings, the timer mode's whole steps, and the contract.
"""
import math
import re

import numpy as np
import pytest
import yaml
from rclpy.parameter import Parameter
from rclpy.time import Time
from sensor_msgs.msg import JointState

from pneumatic_suspension.configuration import find_config_file, load_model, read_config, validate
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.interfaces import load_contract
from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.ros_common import qos_of, seconds_to_stamp, stamp_to_seconds
from pneumatic_suspension.studies.simulation import simulate

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

CONTRACT = load_contract()
OUTPUTS = ('bellow_pressure', 'tank_pressure', 'bellow_temperature', 'tank_temperature',
           'pipe_flow', 'bellow_force')


class Harness:
    """A probe that feeds displacement samples to a model node and collects its outputs."""

    def __init__(self, ros, namespace, input_topic='bellow_displacement'):
        self.ros = ros
        self.probe = ros.probe(f'probe_{namespace.strip("/").replace("/", "_")}')
        topic = CONTRACT.topics['bellow_displacement']
        name = input_topic if input_topic.startswith('/') else f'{namespace}/{input_topic}'
        self.publisher = self.probe.create_publisher(JointState, name, qos_of(topic))
        self.received = {name: [] for name in OUTPUTS}
        for output in OUTPUTS:
            spec = CONTRACT.topics[output]
            self.probe.create_subscription(
                spec.message_class(), f'{namespace}/{output}',
                lambda message, output=output: self.received[output].append(message),
                qos_of(spec))

    def connected(self):
        return (self.publisher.get_subscription_count() > 0 and all(
            self.probe.count_publishers(f'{self.namespace_of(o)}') > 0 for o in OUTPUTS))

    def namespace_of(self, output):
        return next(s.topic_name for s in self.probe.subscriptions
                    if s.topic_name.endswith('/' + output))

    def wait_connected(self):
        self.ros.spin_until(self.connected, 'the model node to connect')

    def send(self, t, names, positions, velocities):
        message = JointState()
        message.header.stamp = seconds_to_stamp(t)
        message.name = list(names)
        message.position = [float(p) for p in positions]
        message.velocity = [float(v) for v in velocities]
        self.publisher.publish(message)

    def forces(self):
        return [m.wrench.force.z for m in self.received['bellow_force']]


def _lockstep_node(ros, namespace=None, **parameters):
    overrides = [Parameter('lockstep', value=True)] + [
        Parameter(name, value=value) for name, value in parameters.items()]
    return ros.add(PneumaticModelNode, namespace=namespace or ros.namespace,
                   parameter_overrides=overrides)


def _drive_in_lockstep(ros, harness, signal, samples, step=1e-3, t0=100.0):
    """Send samples one at a time, each after the answer to the previous one."""
    harness.wait_connected()
    for k in range(samples):
        t = t0 + k * step
        harness.send(t, ['airspring'], *zip(signal(k * step)))
        ros.spin_until(lambda: all(len(harness.received[o]) > k for o in OUTPUTS),
                       f'the answer to sample {k}')
    return harness


def test_lockstep_outputs_match_the_offline_simulation(ros):
    node = _lockstep_node(ros)
    harness = _drive_in_lockstep(ros, Harness(ros, ros.namespace), Sine(0.02, 10.0), 201)
    offline = simulate(load_model(), Sine(0.02, 10.0), 0.2, 1e-3)
    forces = np.array(harness.forces())
    assert np.max(np.abs(forces - offline.outputs['bellow_force_N'])) < 1e-6 * np.max(forces)
    pressures = np.array([m.fluid_pressure for m in harness.received['bellow_pressure']])
    assert pressures == pytest.approx(offline.outputs['bellow_pressure_Pa'], rel=1e-9)
    flows = np.array([m.vector.x for m in harness.received['pipe_flow']])
    assert flows == pytest.approx(offline.outputs['pipe_mass_flow_kg_s'], rel=1e-6, abs=1e-9)
    celsius = np.array([m.temperature for m in harness.received['bellow_temperature']])
    assert celsius + 273.15 == pytest.approx(offline.outputs['bellow_temperature_K'], rel=1e-9)
    # Answers carry the stamp of the sample that produced them.
    stamps = [stamp_to_seconds(m.header.stamp) for m in harness.received['bellow_force']]
    assert stamps == pytest.approx(100.0 + np.arange(201) * 1e-3, abs=1e-9)
    assert node.airspring.overruns == 0


def test_lockstep_is_deterministic(ros):
    signal = Sine(0.015, 7.0)
    runs = []
    for run in range(2):
        namespace = f'{ros.namespace}/run{run}'
        _lockstep_node(ros, namespace=namespace, model='fanno_algebraic')
        harness = _drive_in_lockstep(ros, Harness(ros, namespace), signal, 60, step=1.7e-3)
        runs.append(harness.forces())
    assert runs[0] == runs[1]


def test_rejected_parameter_names_key_and_range_and_keeps_the_node_running(ros):
    node = _lockstep_node(ros)
    result = node.set_parameters([Parameter('tank.volume_m3', value=-0.01)])[0]
    assert not result.successful
    assert 'tank.volume_m3' in result.reason
    assert node.get_parameter('tank.volume_m3').value == pytest.approx(0.027)
    result = node.set_parameters([Parameter('model', value='magic')])[0]
    assert not result.successful and 'fanno_differential' in result.reason
    result = node.set_parameters([Parameter('rate_hz', value=0.0)])[0]
    assert not result.successful and 'rate_hz' in result.reason
    assert node.set_parameters([Parameter('pipe.length_m', value=0.5)])[0].successful
    assert node.airspring.model.connectors[0].pipe.length_m == 0.5
    harness = _drive_in_lockstep(ros, Harness(ros, ros.namespace), Sine(0.02, 10.0), 3)
    assert len(harness.forces()) == 3


def test_a_set_of_an_undeclared_parameter_is_refused_with_its_name(ros):
    # As `ros2 param set` asks: rclpy's own reason named nothing ("...(s): []").
    from rcl_interfaces.srv import SetParameters
    node = _lockstep_node(ros)
    client = ros.probe().create_client(SetParameters, f'{node.get_fully_qualified_name()}'
                                                      '/set_parameters')
    ros.spin_until(client.service_is_ready, 'the parameter service')
    future = client.call_async(SetParameters.Request(
        parameters=[Parameter('lockstp', value=False).to_parameter_msg()]))
    ros.spin_until(future.done, 'the answer')
    result = future.result().results[0]
    assert not result.successful
    assert 'no parameter lockstp (did you mean lockstep?)' in result.reason
    assert node.get_parameter('lockstep').value is True


def test_two_namespaced_airsprings_share_one_displacement_message(ros):
    shared = f'{ros.namespace}/car/bellow_displacement'
    nodes = {}
    for side in ('left', 'right'):
        nodes[side] = ros.add(
            PneumaticModelNode, namespace=f'{ros.namespace}/car/{side}',
            parameter_overrides=[Parameter('lockstep', value=True),
                                 Parameter('airspring_name', value=side)],
            cli_args=['--ros-args', '-r', f'bellow_displacement:={shared}'])
    harnesses = {side: Harness(ros, f'{ros.namespace}/car/{side}', input_topic=shared)
                 for side in nodes}
    for harness in harnesses.values():
        harness.wait_connected()
    sender = harnesses['left']
    for k in range(50):
        t = 10.0 + k * 1e-3
        z = 0.02 * math.sin(2 * math.pi * 5.0 * k * 1e-3)
        z_dot = 0.02 * 2 * math.pi * 5.0 * math.cos(2 * math.pi * 5.0 * k * 1e-3)
        sender.send(t, ['right', 'left'], [-z, z], [-z_dot, z_dot])
        ros.spin_until(lambda: all(len(h.forces()) > k for h in harnesses.values()),
                       f'both answers to sample {k}')
    static = 0.13 * (4e5 - 101325.0)
    left = np.array(harnesses['left'].forces()) - static
    right = np.array(harnesses['right'].forces()) - static
    assert np.max(left) > 1000.0 and np.min(right) < -1000.0   # opposite crushing, opposite force
    assert nodes['left'].airspring.t == nodes['right'].airspring.t == pytest.approx(0.049)


def test_timer_mode_publishes_whole_steps(ros):
    node = ros.add(PneumaticModelNode, parameter_overrides=[Parameter('rate_hz', value=500.0)])
    harness = Harness(ros, ros.namespace)
    harness.wait_connected()
    ros.spin_until(lambda: len(harness.received['bellow_force']) >= 20, '20 timer ticks')
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                       for m in harness.received['bellow_force']], dtype=np.int64)
    assert np.all(np.diff(stamps) > 0)
    # Whole steps of 2 ms, to the rounding of a stamp to the nanosecond.
    offsets = (stamps - stamps[0]) % 2_000_000
    assert np.all(np.minimum(offsets, 2_000_000 - offsets) <= 1)
    assert node.airspring.steps >= 20


def test_endpoints_follow_the_contract(ros):
    node = ros.add(PneumaticModelNode)
    expected_publishers = {(t.name if t.name.startswith('/') else f'{ros.namespace}/{t.name}',
                            t.type)
                           for t in CONTRACT.topics_of('pneumatic_model_node', 'publisher',
                                                       'airspring')}
    expected_subscriptions = {(f'{ros.namespace}/{t.name}', t.type)
                              for t in CONTRACT.topics_of('pneumatic_model_node', 'subscriber')}

    def endpoints(query):
        return {(name, types[0]) for name, types in query('pneumatic_model', ros.namespace)
                if not name.endswith(('/parameter_events', '/rosout'))}

    ros.spin_until(lambda: endpoints(node.get_publisher_names_and_types_by_node)
                   == expected_publishers, 'the node\'s publishers in the graph')
    assert endpoints(node.get_subscriber_names_and_types_by_node) == expected_subscriptions
    services = {name for name, _ in node.get_service_names_and_types_by_node(
        'pneumatic_model', ros.namespace)}
    assert f'{ros.namespace}/reset' in services


def _field_type(message_class, path: str) -> str:
    """The ROS type of a field path (``header.stamp``, ``status[0].level``) of a message class."""
    from pneumatic_suspension.interfaces import import_type
    kind = None
    for part in path.split('.'):
        name = part.split('[')[0]
        kind = message_class.get_fields_and_field_types()[name]
        kind = re.sub(r'^sequence<(.+?)(, \d+)?>$', r'\1', kind)
        if '/' in kind:
            package, type_name = kind.split('/')
            message_class = import_type(f'{package}/msg/{type_name}')
    return kind


@pytest.mark.parametrize('topic', list(CONTRACT.topics))
def test_every_contract_field_exists_in_its_message_type(topic):
    spec = CONTRACT.topics[topic]
    for field in spec.fields:
        kind = _field_type(spec.message_class(), field.field)
        if field.unit in ('m', 'm/s', 'Pa', 'degC', 'kg/s', 'N'):
            assert kind in ('double', 'float'), (field, kind)   # a quantity is a real number


def test_parameter_file_holds_table1():
    with open(find_config_file('pneumatic_model_node.yaml'), encoding='utf-8') as stream:
        parameters = yaml.safe_load(stream)['/**']['ros__parameters']
    node_keys = ('rate_hz', 'lockstep', 'airspring_name', 'frame_id', 'hold_horizon_s',
                 'max_sample_gap_s')
    physical = {k: v for k, v in parameters.items() if k not in node_keys}
    assert validate(physical) == validate(read_config())


def test_the_docs_show_the_current_contract():
    """Regenerate with python -m pneumatic_suspension.interfaces --update-readme docs/ros.md."""
    from pathlib import Path
    from pneumatic_suspension.interfaces import with_table
    page = (Path(__file__).resolve().parent.parent / 'docs' / 'ros.md').read_text()
    assert page == with_table(page, CONTRACT)


def test_timer_mode_follows_simulated_time(ros):
    from rosgraph_msgs.msg import Clock
    node = ros.add(PneumaticModelNode, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('rate_hz', value=1000.0)])
    harness = Harness(ros, ros.namespace)
    clock = harness.probe.create_publisher(Clock, '/clock', 10)
    harness.wait_connected()
    ros.spin_until(lambda: clock.get_subscription_count() > 0, 'the node to listen to /clock')

    def set_clock(nanoseconds):
        clock.publish(Clock(clock=Time(nanoseconds=nanoseconds).to_msg()))
        ros.spin_until(lambda: node.get_clock().now().nanoseconds == nanoseconds,
                       f'the node clock at {nanoseconds} ns')

    start = 100 * 10**9
    set_clock(start)
    harness.send(100.0, ['airspring'], [0.01], [0.0])
    ros.spin_until(lambda: node.airspring.samples == 1, 'the sample')
    assert node.airspring.prediction(0.001) == ([0.01], [0.0])
    for k in range(1, 21):
        set_clock(start + k * 1_000_000)
        ros.spin_until(lambda: node.airspring.t >= k * 1e-3 - 1e-12, f'simulated time {k} ms')
    ros.spin_until(lambda: len(harness.received['bellow_force']) == 20, 'twenty answers')
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
              for m in harness.received['bellow_force']]
    assert stamps == [start + k * 1_000_000 for k in range(1, 21)]
    assert node.airspring.steps == 20


def test_rate_mode_and_sim_time_changes_take_effect(ros):
    node = ros.add(PneumaticModelNode, parameter_overrides=[Parameter('rate_hz', value=200.0)])
    assert node.set_parameters([Parameter('rate_hz', value=400.0)])[0].successful
    assert node.airspring.step_s == 1.0 / 400.0
    assert node._timer.timer_period_ns == 2_500_000
    assert node.set_parameters([Parameter('lockstep', value=True)])[0].successful
    assert node._timer is None
    assert not node.get_clock().ros_time_is_active
    assert node.set_parameters([Parameter('use_sim_time', value=True)])[0].successful
    assert node.get_clock().ros_time_is_active        # the node now follows /clock
    result = node.set_parameters([Parameter('config_file', value='other.yaml')])[0]
    assert not result.successful and 'start-up' in result.reason


# -- hostile inputs ------------------------------------------------------------
def _hostile_messages(t):
    """JointStates a vehicle graph should never send, each with its stamp ``t`` [s]."""
    def message(names, positions, velocities, stamp=t):
        m = JointState()
        m.header.stamp = seconds_to_stamp(stamp)
        m.name, m.position, m.velocity = names, positions, velocities
        return m
    return [
        message(['airspring'], [math.nan], [0.0]),
        message(['airspring'], [0.0], [math.inf]),
        message(['airspring'], [-math.inf], [0.0]),
        message(['airspring'], [1e300], [1e300]),
        message(['airspring'], [0.0], [1e9]),              # faster than any bellow
        message(['airspring'], [0.5], [0.0]),              # past the bellow's end
        message([], [], []),                               # empty
        message(['airspring', 'other'], [], [0.0, 0.0]),   # mismatched arrays
        message(['airspring'], [0.001], [0.0], stamp=t - 0.5),   # backwards
        message(['airspring'], [0.001], [0.0], stamp=t + 1e6),   # far ahead
    ]


_NUMBERS = {'bellow_pressure': lambda m: [m.fluid_pressure],
            'tank_pressure': lambda m: [m.fluid_pressure],
            'bellow_temperature': lambda m: [m.temperature],
            'tank_temperature': lambda m: [m.temperature],
            'pipe_flow': lambda m: [m.vector.x, m.vector.y, m.vector.z],
            'bellow_force': lambda m: [m.wrench.force.z]}


def _all_finite(harness) -> bool:
    """Whether every number the node published is finite."""
    return all(math.isfinite(value) for output in OUTPUTS
               for message in harness.received[output] for value in _NUMBERS[output](message))


def test_lockstep_refuses_hostile_samples_and_answers_the_good_ones(ros):
    node = _lockstep_node(ros)
    harness = Harness(ros, ros.namespace)
    harness.wait_connected()
    signal = Sine(0.02, 10.0)
    for k in range(20):
        t = 100.0 + k * 1e-3
        for message in _hostile_messages(t) if k % 5 == 4 else []:
            harness.publisher.publish(message)
        harness.send(t, ['airspring'], *zip(signal(k * 1e-3)))
        ros.spin_until(lambda: len(harness.forces()) > k, f'the answer to good sample {k}')
    ros.spin_until(lambda: node.handled_samples == 20 + 4 * 10, 'every message handled')
    assert len(harness.forces()) == 20          # an answer to each good sample, none to the bad
    assert _all_finite(harness)
    offline = simulate(load_model(), signal, 0.019, 1e-3)
    assert harness.forces() == pytest.approx(list(offline.outputs['bellow_force_N']), rel=1e-9)
    rejected = node.airspring.rejected
    # The two malformed messages (no entry, arrays not one per name) are counted too.
    assert rejected == {'invalid': 4 * 6, 'malformed': 4 * 2, 'stale': 4, 'too far ahead': 4}


def test_timer_mode_stays_finite_and_alive_under_hostile_samples(ros):
    node = ros.add(PneumaticModelNode)
    harness = Harness(ros, ros.namespace)
    harness.wait_connected()
    ros.spin_until(lambda: len(harness.forces()) >= 5, 'the first ticks')
    start = stamp_to_seconds(harness.received['bellow_force'][-1].header.stamp)
    for message in _hostile_messages(start):
        harness.publisher.publish(message)
    ros.spin_until(lambda: node.handled_samples == 10, 'every hostile message handled')
    harness.send(start + 0.001, ['airspring'], [0.01], [0.0])
    ros.spin_until(lambda: node.airspring.samples == 1, 'the good sample taken')
    published = len(harness.forces())
    ros.spin_until(lambda: len(harness.forces()) >= published + 20, 'twenty more ticks')
    assert _all_finite(harness)
    # All but the backwards stamp, which is the first sample here: 2 of them malformed.
    assert node.airspring.rejected == {'invalid': 6, 'malformed': 2, 'too far ahead': 1}
    assert node.airspring.failed_steps == 0 and node.withheld_outputs == 0


def test_diagnostics_report_refusals_and_a_second_node_of_the_same_name(ros):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    first = _lockstep_node(ros)
    second = _lockstep_node(ros)      # the same name in the same namespace
    reports = []
    probe = ros.probe('diagnostics_probe')
    probe.create_subscription(DiagnosticArray, '/diagnostics', reports.append,
                              qos_of(CONTRACT.topics['/diagnostics']))
    harness = Harness(ros, ros.namespace)
    harness.wait_connected()
    harness.send(100.0, ['airspring'], [math.nan], [0.0])
    ros.spin_until(lambda: first.airspring.rejected and second.airspring.rejected,
                   'the NaN refused by both')

    def status_of(node):
        return [s for report in reports for s in report.status
                if s.name == node.get_fully_qualified_name()]
    ros.spin_until(lambda: any('2 nodes are named' in s.message for s in status_of(first)),
                   'the conflict reported')
    conflict = next(s for s in status_of(first) if '2 nodes are named' in s.message)
    assert conflict.level == DiagnosticStatus.ERROR
    values = {v.key: v.value for v in conflict.values}
    assert values['refused_samples_invalid'] == '1'
    assert first.conflicts() == [f'2 nodes are named {first.get_fully_qualified_name()}',
                                 f'2 publishers on {ros.namespace}/bellow_force: two airsprings '
                                 'publish on one topic; give each its namespace']


def test_timer_mode_publishes_every_step_s_state_even_from_a_late_tick(ros):
    from geometry_msgs.msg import WrenchStamped
    node = ros.add(PneumaticModelNode)
    forces = []
    # Deep: this test's one executor takes a message a callback, behind the node's ticks.
    ros.probe().create_subscription(WrenchStamped, f'{ros.namespace}/bellow_force',
                                    forces.append, qos_of(CONTRACT.topics['bellow_force'], 5000))
    ros.spin_until(lambda: len(forces) >= 300, 'three hundred steps')
    # A tick the loaded executor takes late steps twice or more: each step is published.
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in forces])
    assert np.all(np.abs(np.diff(stamps) - 1_000_000) <= 1)
    assert node.published == node.airspring.steps


def test_a_malformed_sample_is_refused_once_and_leaves_no_gap(ros):
    # It arrived: refused as malformed, and not counted again as a sample lost on the way.
    node = _lockstep_node(ros)
    harness = Harness(ros, ros.namespace)
    harness.wait_connected()
    for k in range(10):
        positions = [] if k == 5 else [0.0]
        harness.send(100.0 + k * 1e-3, ['airspring'], positions, [0.0] * len(positions))
    ros.spin_until(lambda: node.handled_samples == 10, 'every sample handled')
    assert node.airspring.rejected == {'malformed': 1}
    assert node.airspring.gaps.missing == 0 and node.airspring.samples == 9
