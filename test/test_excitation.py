"""Excitation signals: their rate is the exact derivative, finite ones end, random is seeded."""
import numpy as np
import pytest

from pneumatic_suspension.excitation import Chirp, MultiSine, Sine, Step, band_limited_random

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
