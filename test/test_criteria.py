"""Comfort and safety criteria against tabulated weights and pure sines worked by hand."""
import math

import numpy as np
import pytest

from pneumatic_suspension.criteria import (
    WEIGHTINGS, continuous_comfort, sperling_weight, sperling_wz, weighted, weighted_rms,
    wheel_unloading)

FREQUENCIES = [0.5, 1, 2, 4, 6.3, 8, 10, 16, 31.5, 80]
#: ISO 2631-1's weights as public transcriptions give them (vehicle-notes 2.2: Wk and Wd
#: match them to 0.001); Wb's row is the notes' own, from the formula (unverified against
#: a printed EN 12299 table).
TABLES = {
    'Wk': [0.418, 0.482, 0.531, 0.967, 1.054, 1.036, 0.988, 0.769, 0.405, 0.132],
    'Wd': [0.853, 1.011, 0.890, 0.512, 0.323, 0.253, 0.202, 0.125, 0.063, 0.021],
    'Wb': [0.335, 0.391, 0.437, 0.822, 1.031, 1.056, 1.048, 0.918, 0.531, 0.174],
}
FS = 1000.0


def _sine(amplitude, frequency, duration_s=40.0):
    t = np.arange(0.0, duration_s, 1 / FS)
    return amplitude * np.sin(2 * math.pi * frequency * t)


@pytest.mark.parametrize('name', sorted(TABLES))
def test_the_weightings_are_the_tabulated_ones(name):
    weights = np.abs(WEIGHTINGS[name].response(FREQUENCIES))
    assert weights == pytest.approx(TABLES[name], abs=1.5e-3)


@pytest.mark.parametrize('frequency', [0.7, 4.0, 12.0, 60.0])
def test_a_weighted_sine_is_the_sine_times_its_weight(frequency):
    """Past the filter's start from rest (10 s), a sine comes out scaled by |W(f)|."""
    weight = abs(WEIGHTINGS['Wb'].response(frequency))
    out = weighted(_sine(1.0, frequency), FS, WEIGHTINGS['Wb'])[int(10 * FS):]
    assert np.sqrt(2 * np.mean(out ** 2)) == pytest.approx(weight, rel=2e-3)


def test_the_continuous_comfort_of_a_sine_is_its_weighted_rms_in_every_window():
    a, f = 0.3, 5.0
    values = continuous_comfort(_sine(a, f, 30.0), FS)
    assert len(values) == 26                 # 5 s windows, a second apart, in 30 s
    expected = a / math.sqrt(2) * abs(WEIGHTINGS['Wb'].response(f))
    assert values[5:] == pytest.approx(expected, rel=2e-3)    # past the start from rest
    assert len(continuous_comfort(_sine(a, f, 4.0), FS)) == 0


def test_the_iso_weighted_rms_of_a_sine():
    a, f = 0.5, 8.0
    assert weighted_rms(_sine(a, f, 200.0), FS) == pytest.approx(
        a / math.sqrt(2) * abs(WEIGHTINGS['Wk'].response(f)), rel=5e-3)


@pytest.mark.parametrize('frequency', [1.0, 4.0, 10.0])
def test_sperling_of_a_sine_is_the_per_harmonic_formula(frequency):
    """``Wz = (B(f) A)^0.3``, ``A`` the amplitude in cm/s^2 (0.5 m/s^2: 50 cm/s^2)."""
    a = 0.5
    expected = (sperling_weight(frequency) * 100 * a) ** 0.3
    assert sperling_wz(_sine(a, frequency, 82.0), FS) == pytest.approx(expected, rel=5e-3)
    # Ten times the amplitude: ten to the 0.3 times the index.
    assert sperling_wz(_sine(10 * a, frequency, 82.0), FS) == pytest.approx(
        10 ** 0.3 * expected, rel=5e-3)


def test_sperling_weights_lateral_a_quarter_more():
    assert sperling_weight(3.0, 'lateral') == pytest.approx(1.25 * sperling_weight(3.0))
    # B_z peaks near 5-6 Hz, where the body is most sensitive to vertical motion.
    f = np.linspace(0.5, 30, 600)
    assert 4.0 < f[np.argmax(sperling_weight(f))] < 7.0


def test_wheel_unloading():
    assert list(wheel_unloading([50e3, 100e3, 0.0], 100e3)) == [0.5, 0.0, 1.0]
