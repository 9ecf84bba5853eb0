"""Excitation signals: their rate is the exact derivative, finite ones end, random is seeded."""
import numpy as np
import pytest

from pneumatic_suspension.realtime.excitation import (Chirp, MultiSine, Sine, Step,
                                                      band_limited_random)

SIGNALS = {
    'sine': Sine(0.02, 10.0, offset_m=0.001, phase_rad=0.3),
    'chirp linear': Chirp(0.01, 0.5, 15.0, 4.0),
    'chirp logarithmic': Chirp(0.01, 0.5, 15.0, 4.0, sweep='logarithmic'),
    'step': Step(0.01, 0.5, 0.05),
    'multisine': MultiSine((0.01, 0.003), (1.0, 7.0), (0.0, 1.0)),
    'random': band_limited_random(0.004, 0.5, 20.0, seed=11),
}


@pytest.mark.parametrize('name', SIGNALS)
def test_rate_is_the_derivative_of_the_position(name):
    signal = SIGNALS[name]
    h = 1e-6
    for t in np.linspace(0.01, 3.9, 157):
        numeric = (signal(t + h)[0] - signal(t - h)[0]) / (2 * h)
        assert signal(t)[1] == pytest.approx(numeric, rel=1e-5, abs=1e-7)


def test_finite_signals_end_and_hold():
    chirp, step = SIGNALS['chirp linear'], SIGNALS['step']
    assert chirp(4.0) == (0.0, 0.0) and chirp(100.0) == (0.0, 0.0)
    assert step.duration_s == pytest.approx(0.55)
    assert step(0.55) == (0.01, 0.0) and step(0.0) == (0.0, 0.0)
    positions = [step(t)[0] for t in np.linspace(0.4, 0.7, 301)]
    assert positions == sorted(positions)


def test_chirp_sweeps_its_frequency_band():
    chirp = Chirp(0.01, 1.0, 9.0, 2.0)
    t = np.linspace(0.0, 2.0, 200001)[:-1]
    z = np.array([chirp(tk)[0] for tk in t])
    crossings = np.sum(np.diff(np.sign(z)) != 0)
    # Mean frequency 5 Hz over 2 s: 10 cycles, 20 zero crossings.
    assert crossings == pytest.approx(20, abs=1)


def test_random_is_seeded_with_the_requested_rms():
    same = band_limited_random(0.004, 0.5, 20.0, seed=11)
    other = band_limited_random(0.004, 0.5, 20.0, seed=12)
    t = np.arange(0.0, 200.0, 0.01)     # 100 Hz sampling of a band up to 20 Hz
    z = np.array([SIGNALS['random'](tk)[0] for tk in t])
    assert SIGNALS['random'](1.23) == same(1.23) != other(1.23)
    assert np.sqrt(np.mean(z ** 2)) == pytest.approx(0.004, rel=0.05)


@pytest.mark.parametrize('make', [lambda: Sine(0.02, 0.0), lambda: Chirp(0.01, 1.0, 2.0, -1.0),
                                  lambda: MultiSine((0.01,), (1.0, 2.0)),
                                  lambda: band_limited_random(0.01, 5.0, 1.0)])
def test_invalid_signals_are_refused(make):
    with pytest.raises(ValueError):
        make()


def _sine_bag(directory, signal, duration=0.5, step=1e-3, repeated=()):
    """A car's two channels of ``signal``; the samples ``repeated`` recorded twice (sent
    again until answered), the repeat's position 1 m off."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from pneumatic_suspension.recording.writer import BagWriter
    with BagWriter(directory) as bag:
        bag.add_topic('/car/bellow_displacement', 'sensor_msgs/msg/JointState')
        samples, seen = range(int(round(duration / step)) + 1), set()
        for k in sorted([*samples, *repeated]):
            t = k * step
            message = JointState(name=['right', 'left'])
            message.header.stamp.sec, message.header.stamp.nanosec = 50, int(t * 1e9)
            z, z_dot = signal(t)
            if k in seen:
                z += 1.0
            seen.add(k)
            message.position, message.velocity = [-z, z], [-z_dot, z_dot]
            bag.write('/car/bellow_displacement', serialize_message(message),
                      50 * 10**9 + int(t * 1e9))


def test_recorded_signal_replays_the_bag_with_time_scale_and_loop(tmp_path):
    from pneumatic_suspension.realtime.excitation import recorded_signal
    sine = Sine(0.02, 4.0)
    _sine_bag(tmp_path / 'bag', sine)
    replayed = recorded_signal(tmp_path / 'bag', airspring_name='left')
    assert replayed.duration_s == pytest.approx(0.5)
    for t in np.linspace(0.0, 0.4999, 97):
        # Cubic Hermite through 1 ms samples: errors of order h^4 and h^3.
        assert replayed(t)[0] == pytest.approx(sine(t)[0], abs=1e-9)
        assert replayed(t)[1] == pytest.approx(sine(t)[1], abs=1e-7)
    assert replayed(0.7) == (pytest.approx(sine(0.5)[0]), 0.0)
    fast = recorded_signal(tmp_path / 'bag', airspring_name='right', time_scale=2.0, loop=True)
    assert fast.duration_s == 0.0
    z, z_dot = fast(0.1)
    assert z == pytest.approx(-sine(0.2)[0], abs=1e-9)
    assert z_dot == pytest.approx(-2.0 * sine(0.2)[1], abs=1e-6)
    assert fast(0.1 + 0.25) == pytest.approx(fast(0.1), abs=1e-9)     # looped


def test_a_sample_recorded_twice_is_replayed_once_its_first(tmp_path):
    """A lockstep's first sample sent again until answered is in the bag twice."""
    from pneumatic_suspension.realtime.excitation import recorded_signal
    sine = Sine(0.02, 4.0)
    _sine_bag(tmp_path / 'once', sine)
    _sine_bag(tmp_path / 'twice', sine, repeated=(0, 0))
    once, twice = (recorded_signal(tmp_path / name, airspring_name='left')
                   for name in ('once', 'twice'))
    assert np.array_equal(twice.times, once.times)
    assert np.array_equal(twice.positions, once.positions)


def test_a_bag_with_two_joint_state_topics_needs_the_topic_named(tmp_path):
    from pneumatic_suspension.realtime.excitation import recorded_signal
    from pneumatic_suspension.recording import BagError
    from pneumatic_suspension.recording.writer import BagWriter
    with BagWriter(tmp_path / 'bag') as bag:
        bag.add_topic('/a', 'sensor_msgs/msg/JointState')
        bag.add_topic('/b', 'sensor_msgs/msg/JointState')
    with pytest.raises(BagError, match='2 JointState topics'):
        recorded_signal(tmp_path / 'bag')


@pytest.mark.parametrize('names, positions, velocities, problem', [
    (['1L', '1R', '1L'], [0.0] * 3, [0.0] * 3, "naming '1L' more than once"),
    (['1L', '1R'], [0.0, 0.0], [0.0], '2 names and 1 velocities: one per name, or none'),
    (['1L'], [0.0, 0.0], [0.0], '1 names and 2 positions: one position per name'),
    (['1L', '1R'], [0.0, 0.01], [], None),                    # no rates: 0
])
def test_a_malformed_joint_state_is_refused_saying_why(names, positions, velocities, problem):
    from types import SimpleNamespace
    from pneumatic_suspension.interfaces import (SelectionError, joint_state_problem,
                                                 joint_state_sample)
    message = SimpleNamespace(name=names, position=positions, velocity=velocities)
    if problem is None:
        assert joint_state_problem(message) is None
        assert joint_state_sample(message, '1R') == (0.01, 0.0)
    else:
        assert problem in joint_state_problem(message)
        with pytest.raises(SelectionError, match=problem.split(':')[0]):
            joint_state_sample(message, '1L')
