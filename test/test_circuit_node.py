"""pneumatic_model_node with a circuit configuration (config/car.yaml) on real rclpy and DDS.

All airsprings in one JointState in; one CircuitState and one JointState of
forces out per step; the same numbers as the offline real-time driver;
missing airsprings refused; connectors' parameters tuned at run time
without losing the circuit's state.
"""
import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from pneumatic_suspension.configuration import find_config_file, load_circuit
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.interfaces import load_contract, stamp_nanoseconds
from pneumatic_suspension.msg import CircuitState
from pneumatic_suspension.physics.components.connectors import LEVELLING_ROW
from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.ros_common import qos_of, seconds_to_stamp, stamp_to_seconds
from pneumatic_suspension.realtime.model import RealTimeModel

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

CONTRACT = load_contract()
CAR = find_config_file('car.yaml')
AIRSPRINGS = ('1L', '1R', '2L', '2R')
#: Per airspring: the sine's gain and phase (a roll and a pitch on the bounce).
GAINS, PHASES = (1.0, 0.5, -0.5, 0.8), (0.0, 0.3, 1.0, 2.0)


def _motion(t: float) -> tuple:
    """The four crushings and rates [m, m/s] at ``t`` [s]."""
    pairs = [Sine(0.01 * g, 2.0, phase_rad=p)(t) for g, p in zip(GAINS, PHASES)]
    return [z for z, _ in pairs], [v for _, v in pairs]


class CircuitHarness:
    """Feeds the car's displacements to a circuit model node and collects its two outputs."""

    def __init__(self, ros, node):
        self.ros, self.node = ros, node
        probe = ros.probe('probe')
        topic = CONTRACT.topics['bellow_displacement']
        self.publisher = probe.create_publisher(JointState,
                                                f'{ros.namespace}/bellow_displacement',
                                                qos_of(topic))
        self.states, self.forces = [], []
        for name, store in (('circuit_state', self.states), ('airspring_forces', self.forces)):
            spec = CONTRACT.topics[name]
            probe.create_subscription(spec.message_class(), f'{ros.namespace}/{name}',
                                      store.append, qos_of(spec))
        ros.spin_until(lambda: self.publisher.get_subscription_count() > 0
                       and node.outputs_reach(), 'the circuit node to connect')

    def send(self, t: float, names=AIRSPRINGS, motion=None):
        z, z_dot = motion or _motion(t)
        message = JointState(name=list(names), position=z, velocity=z_dot)
        message.header.stamp = seconds_to_stamp(100.0 + t)
        self.publisher.publish(message)

    def drive(self, samples: int, step_s: float = 1e-3, start: int = 0):
        """Samples ``start .. start + samples - 1``, each after the answer to the one before."""
        for k in range(start, start + samples):
            answers = len(self.states) + 1
            self.send(k * step_s)
            self.ros.spin_until(lambda: len(self.states) == len(self.forces) == answers,
                                f'the answer to sample {k}')


def _circuit_node(ros, **parameters):
    overrides = [Parameter('lockstep', value=True), Parameter('config_file', value=str(CAR))]
    overrides += [Parameter(name, value=value) for name, value in parameters.items()]
    return ros.add(PneumaticModelNode, parameter_overrides=overrides)


def test_one_message_per_step_with_the_offline_numbers(ros):
    node = _circuit_node(ros)
    harness = CircuitHarness(ros, node)
    harness.drive(40)
    offline = RealTimeModel(load_circuit(CAR).circuit, 1e-3)
    origin_ns = stamp_nanoseconds(seconds_to_stamp(100.0))
    for k, state in enumerate(harness.states):
        # The node's times: its stamps less the first, in ns (as it computes them).
        t = (stamp_nanoseconds(seconds_to_stamp(100.0 + k * 1e-3)) - origin_ns) * 1e-9
        assert offline.lockstep(t, *_motion(k * 1e-3)) is None
        expected = offline.outputs()
        assert stamp_to_seconds(state.header.stamp) == pytest.approx(100.0 + k * 1e-3, abs=1e-9)
        assert list(state.pressure_pa) == [expected[f'{c}_pressure_Pa']
                                           for c in state.chamber_names]
        assert list(state.force_n) == [expected[f'bellow_{a}_force_N'] for a in AIRSPRINGS]
        assert list(state.mass_flow_kg_s) == [expected[f'{c}_mass_flow_kg_s']
                                              for c in state.connector_names]
    last = harness.states[-1]
    assert list(last.airspring_names) == list(AIRSPRINGS)
    assert list(last.crushing_m) == pytest.approx(_motion(0.039)[0], abs=1e-15)
    assert set(last.valve_names) == {'feed', 'levelling_1L', 'levelling_1R', 'levelling_2L',
                                     'levelling_2R', 'dpv_1', 'dpv_2'}
    assert all(-1.0 <= opening <= 1.0 for opening in last.valve_opening)
    assert len(last.chamber_names) == 11 and len(last.connector_names) == 11
    # The forces for the multibody side: the same numbers as efforts of the same joints.
    forces = harness.forces[-1]
    assert list(forces.name) == list(AIRSPRINGS)
    assert list(forces.effort) == list(last.force_n)
    assert list(forces.velocity) == pytest.approx(_motion(0.039)[1], abs=1e-12)
    assert last.air_drawn_kg >= 0.0 and last.air_vented_kg >= 0.0


def test_a_message_without_every_airspring_is_refused_and_said(ros):
    node = _circuit_node(ros)
    harness = CircuitHarness(ros, node)
    harness.drive(3)
    harness.send(0.003, names=('1L', '1R', '2L'), motion=([0.0] * 3, [0.0] * 3))
    ros.spin_until(lambda: node.handled_samples == 4, 'the incomplete sample')
    assert node.published == 3
    level, sentence = node._worst
    assert "airsprings ['2R']" in sentence
    harness.drive(2, start=4)          # and the node goes on
    assert node.published == 5


def test_a_valve_retuned_at_run_time_keeps_the_circuit_state(ros):
    node = _circuit_node(ros)
    harness = CircuitHarness(ros, node)
    harness.drive(20)
    name = 'connectors.levelling_1L.dead_band_m'
    descriptor = node.describe_parameter(name)
    assert descriptor.type == ParameterType.PARAMETER_DOUBLE
    assert '[m]' in descriptor.description and 'levelling_valve' in descriptor.description
    state, t = node.airspring.stepper.x.copy(), node.airspring.t
    assert node.set_parameters([Parameter(name, value=0.02)])[0].successful
    valve = next(c for c in node.airspring.model.connectors if c.name == 'levelling_1L')
    assert valve.parameters[LEVELLING_ROW.index('dead_band')] == 0.02
    assert np.array_equal(node.airspring.stepper.x, state) and node.airspring.t == t
    refused = node.set_parameters([Parameter(name, value=-1.0)])[0]
    assert not refused.successful and name in refused.reason
    assert not node.has_parameter('connectors.levelling_1L.vent')   # the structure is the file's
    harness.drive(5, start=20)
    assert len(harness.states) == 25


def test_a_recorded_car_decodes_without_this_package(tmp_path):
    """The recorder writes CircuitState's definition into the bag: mcap's ROS 2 decoder and
    rosbags (an independent rosbag2 implementation) decode it from the bag alone."""
    from rosbags.highlevel import AnyReader
    from conftest import _domain_id
    from pneumatic_suspension.nodes.graph import run_graph
    from pneumatic_suspension.recording.reader import read_messages
    result = run_graph(tmp_path / 'bag', 0.1, model_parameters={'config_file': str(CAR)},
                       excitation_parameters={'airspring_names': list(AIRSPRINGS),
                                              'gains': [1.0, -1.0, 1.0, -1.0]},
                       namespace=f'/car_{_domain_id()}', domain_id=_domain_id())
    assert result.samples > 20 and result.answers == result.samples
    ours = [m for _, _, m in read_messages(tmp_path / 'bag') if hasattr(m, 'chamber_names')]
    assert len(ours) == result.answers
    with AnyReader([tmp_path / 'bag']) as reader:
        connection = next(c for c in reader.connections if c.topic.endswith('/circuit_state'))
        assert connection.msgtype == 'pneumatic_suspension/msg/CircuitState'
        theirs = [reader.deserialize(raw, connection.msgtype)
                  for _, _, raw in reader.messages(connections=[connection])]
    assert [list(m.pressure_pa) for m in theirs] == [list(m.pressure_pa) for m in ours]
    last = theirs[-1]
    assert list(last.airspring_names) == list(AIRSPRINGS) and len(last.chamber_names) == 11
    # Opposite gains: the left and right bellows move apart.
    assert last.crushing_m[0] == pytest.approx(-last.crushing_m[1])
    assert last.header.stamp.sec * 10**9 + last.header.stamp.nanosec > 0
    assert CircuitState().__class__.__module__.startswith('pneumatic_suspension.msg')


def test_connector_parameters_given_at_start_up_are_the_circuit_s(ros):
    node = _circuit_node(ros, **{'connectors.levelling_2R.dead_band_m': 0.012,
                                 'connectors.dpv_1.cracking_pressure_Pa': 2.0e5})
    valve = next(c for c in node.airspring.model.connectors if c.name == 'levelling_2R')
    assert valve.parameters[LEVELLING_ROW.index('dead_band')] == 0.012
    dpv = next(c for c in node.airspring.model.connectors if c.name == 'dpv_1')
    assert dpv.parameters[5] == 2.0e5                   # ORIFICE_ROW opening_start


def test_the_train_in_one_node(ros):
    """config/train.yaml: eight cars, 32 airsprings in one JointState, one message out a step."""
    train = find_config_file('train.yaml')
    node = ros.add(PneumaticModelNode, parameter_overrides=[
        Parameter('lockstep', value=True), Parameter('config_file', value=str(train))])
    harness = CircuitHarness(ros, node)
    names = [f'car{car}.{a}' for car in range(1, 9) for a in AIRSPRINGS]
    for k in range(3):
        z = [0.002 * (k + 1) * (1 if i % 2 else -1) for i in range(32)]
        harness.send(k * 1e-3, names=names, motion=(z, [0.0] * 32))
        ros.spin_until(lambda: len(harness.states) == k + 1 and len(harness.forces) == k + 1,
                       f'the answer to sample {k}')
    last = harness.states[-1]
    assert list(last.airspring_names) == names and len(last.force_n) == 32
    assert 'main_pipe_car4_car5' in last.connector_names
    assert list(harness.forces[-1].effort) == list(last.force_n)
    assert node.has_parameter('connectors.car5.levelling_2R.dead_band_m')


def test_the_node_s_array_path_gives_the_message_of_the_named_outputs():
    """state_arrays + message_of_arrays (every step) against the named outputs (offline)."""
    from pneumatic_suspension.nodes.messages import CircuitStateFiller
    vehicle = load_circuit(CAR)
    circuit = vehicle.circuit
    driver = RealTimeModel(circuit, 1e-3)
    for k in range(300):                     # 20 mm: the levelling valves move
        driver.lockstep(k * 1e-3, *[[2.0 * z for z in zs] for zs in _motion(k * 1e-3)])
    filler = CircuitStateFiller(vehicle)
    arrays = circuit.state_arrays(driver.t, driver.stepper.x, driver.inputs)
    assert circuit.arrays_problem(arrays) is None
    outputs = driver.outputs()
    masses, temperatures = zip(*(c.state_names() for c in circuit.chambers))
    named = {
        'pressure_pa': [outputs[f'{name}_pressure_Pa'] for name in filler.chambers],
        'temperature_k': [outputs[key] for key in temperatures],
        'mass_kg': [outputs[key] for key in masses],
        'mass_flow_kg_s': [outputs[f'{name}_mass_flow_kg_s'] for name in filler.connectors],
        'valve_opening': [outputs[f'{name}_opening'] for name in filler.valves],
        'crushing_m': list(driver.inputs[0::2]),
        'force_n': [outputs[f'{vehicle.bellows[a].name}_force_N'] for a in filler.airsprings],
        'air_drawn_kg': -sum(outputs[f'{n}_net_inflow_kg'] for n in vehicle.supplies),
        'air_vented_kg': sum(outputs[f'{n}_net_inflow_kg'] for n in vehicle.atmospheres)}
    fast = filler.message_of_arrays(arrays)
    assert any(o != 0.0 for o in fast.valve_opening) and fast.air_vented_kg > 0.0
    for field, expected in named.items():
        assert getattr(fast, field) == pytest.approx(expected, rel=1e-14, abs=1e-300), field
    arrays.temperatures[3] = float('nan')
    assert 'temperature is not finite' in circuit.arrays_problem(arrays)
    arrays.temperatures[3] = -1.0
    assert circuit.arrays_problem(arrays) == "bellow_1L's temperature -1.0, expected > 0"
