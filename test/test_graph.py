"""The launch-free graph (excitation -> model -> recorder) against the offline simulation."""
import numpy as np
import pytest

from conftest import _domain_id
from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.nodes.graph import run_graph
from pneumatic_suspension.physics.numerics.steppers import interpolate_inputs, solve_reference
from pneumatic_suspension.realtime.model import RealTimeModel, monotone_rates
from pneumatic_suspension.studies.replay import replay
from pneumatic_suspension.recording.reader import read_messages

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)


def _ns(stamp) -> int:
    return stamp.sec * 10**9 + stamp.nanosec


def _motion_between_samples(times, positions, rates):
    """The bellow motion the lockstep driver integrates: cubic Hermite between samples,
    monotone across a gap over twice the interval before (realtime.py)."""
    segments, previous_interval = [], np.inf
    for k in range(len(times) - 1):
        span = times[k + 1] - times[k]
        v0, v1 = rates[k], rates[k + 1]
        if span > 2.0 * previous_interval:
            v0, v1 = (float(v) for v in monotone_rates(positions[k], v0, positions[k + 1], v1,
                                                         span))
        segments.append((np.array([positions[k], v0]), np.array([positions[k + 1], v1])))
        previous_interval = span

    def motion(t):
        k = min(max(int(np.searchsorted(times, t, side='right')) - 1, 0), len(segments) - 1)
        begin, end = segments[k]
        return interpolate_inputs(begin, end, times[k + 1] - times[k], t - times[k])
    return motion


def test_recorded_graph_agrees_with_the_offline_simulation(tmp_path):
    namespace = f'/graph_{_domain_id()}'
    result = run_graph(tmp_path / 'bag', 0.3, excitation_parameters={'frequency_Hz': 10.0},
                       namespace=namespace, domain_id=_domain_id())
    assert result.samples > 50 and result.answers == result.samples
    by_topic = {}
    for topic, _, message in read_messages(tmp_path / 'bag'):
        by_topic.setdefault(topic.rsplit('/', 1)[1], []).append(message)
    samples = by_topic['bellow_displacement']
    assert len(samples) == result.samples
    for name in ('bellow_force', 'bellow_pressure', 'tank_pressure', 'pipe_flow'):
        assert [_ns(m.header.stamp) for m in by_topic[name]] == [_ns(s.header.stamp)
                                                                   for s in samples]
    t0 = _ns(samples[0].header.stamp)
    times = np.array([(_ns(s.header.stamp) - t0) * 1e-9 for s in samples])

    # The same samples through the same core, offline: the same numbers.
    airspring = RealTimeModel(load_model(), 1e-3)
    forces = []
    for t, sample in zip(times, samples):
        airspring.lockstep(float(t), sample.position[0], sample.velocity[0])
        forces.append(airspring.outputs()['bellow_force_N'])
    recorded_force = np.array([m.wrench.force.z for m in by_topic['bellow_force']])
    assert recorded_force == pytest.approx(forces, rel=1e-12)

    # The samples are the excitation's sine at their stamps; the reference solution
    # (solve_ivp, tight) of the motion the node integrated between them (a machine
    # too busy to sample at 1 kHz leaves holes: the motion is then not the sine).
    signal = Sine(0.02, 10.0)
    for t, sample in zip(times, samples):
        assert sample.position[0] == pytest.approx(signal(t)[0], abs=1e-12)
    model = load_model()
    motion = _motion_between_samples(times, [s.position[0] for s in samples],
                                     [s.velocity[0] for s in samples])
    states = solve_reference(model, motion, times)
    reference = [model.outputs(t, x, motion(t)) for t, x in zip(times, states)]
    for name, key in (('bellow_pressure', 'bellow_pressure_Pa'),
                      ('tank_pressure', 'tank_pressure_Pa'), ('bellow_force', 'bellow_force_N')):
        recorded = (recorded_force if name == 'bellow_force' else
                    np.array([m.fluid_pressure for m in by_topic[name]]))
        expected = np.array([out[key] for out in reference])
        assert np.max(np.abs(recorded - expected)) < 0.005 * np.ptp(expected)     # of the swing

    # Replaying the bag reproduces its input, and the same model the same outputs.
    replayed = replay(tmp_path / 'bag', tmp_path / 'replayed', load_model())
    assert replayed.samples == len(samples)
    again = {}
    for topic, _, message in read_messages(tmp_path / 'replayed'):
        again.setdefault(topic.rsplit('/', 1)[1], []).append(message)
    assert [(_ns(m.header.stamp), m.position[0], m.velocity[0])
            for m in again['bellow_displacement']] == \
        [(_ns(m.header.stamp), m.position[0], m.velocity[0]) for m in samples]
    assert [m.wrench.force.z for m in again['bellow_force']] == pytest.approx(
        recorded_force.tolist(), rel=1e-12)

    # And rosbags, an independent rosbag2 reader, deserialises every recorded message.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / 'bag') as reader:
        decoded = [store.deserialize_cdr(raw, c.msgtype) for c, _, raw in reader.messages()]
        connections = reader.connections
    assert len(decoded) == 7 * len(samples)
    # The publishers' QoS as rosbag2 writes it: the contract's, reliable and volatile.
    for connection in connections:
        offered = connection.ext.offered_qos_profiles
        assert [(q.reliability.name, q.durability.name) for q in offered] == [
            ('RELIABLE', 'VOLATILE')], connection.topic


def test_a_graph_on_a_cold_numba_cache_answers_every_sample(tmp_path):
    # A fresh machine: nothing compiled. The model compiles before it
    # subscribes, so the wall-clock paced excitation starts only when the
    # model can answer at once, and says so.
    import os
    import subprocess
    import sys
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / 'numba'),
               ROS_DOMAIN_ID=str(_domain_id()))
    run = subprocess.run(
        [sys.executable, '-m', 'pneumatic_suspension.cli', 'graph', '--duration', '0.5',
         '--bag', str(tmp_path / 'bag'), '--no-plots', '--namespace', f'/cold_{_domain_id()}'],
        env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert '501 samples, 501 answers' in run.stdout
    assert "compiling the model's kernels: done in" in run.stderr


def test_a_car_s_graph_and_the_replay_of_its_bag_agree_bit_for_bit(tmp_path, monkeypatch):
    # graph --config car.yaml composes the car (its four airsprings in one JointState),
    # closed-loop on its forces;
    # replay --config car.yaml replays the car's bag, every airspring by name.
    from pneumatic_suspension.cli import main
    from pneumatic_suspension.configuration import find_config_file
    monkeypatch.setenv('ROS_DOMAIN_ID', str(_domain_id()))
    car = str(find_config_file('car.yaml'))
    assert main(['graph', '--config', car, '--duration', '0.2', '--frequency', '2',
                 '--amplitude', '0.01', '--bag', str(tmp_path / 'bag'), '--quiet',
                 '--closed-loop', '--namespace', f'/car_{_domain_id()}']) == 0
    assert (tmp_path / 'bag.png').is_file()
    assert main(['replay', str(tmp_path / 'bag'), '--config', car,
                 '--out', str(tmp_path / 'replayed'), '--quiet']) == 0

    def forces(bag):
        return [list(m.effort) for topic, _, m in read_messages(bag)
                if topic.endswith('airspring_forces')]
    live = forces(tmp_path / 'bag')
    assert len(live) == 201 and all(len(f) == 4 for f in live)
    assert forces(tmp_path / 'replayed') == live
