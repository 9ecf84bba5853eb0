"""Comfort and safety criteria against tabulated weights and pure sines worked by hand."""
import math

import numpy as np
import pytest

from pneumatic_suspension.vehicle.criteria import (
    WEIGHTINGS, continuous_comfort, sperling_weight, sperling_wz, weighted, weighted_rms,
    wheel_unloading)

FREQUENCIES = [0.5, 1, 2, 4, 6.3, 8, 10, 16, 31.5, 80]
#: ISO 2631-1's tabulated weights (its Table 3) as public transcriptions give them.
TABLES = {
    'Wk': [0.418, 0.482, 0.531, 0.967, 1.054, 1.036, 0.988, 0.769, 0.405, 0.132],
    'Wd': [0.853, 1.011, 0.890, 0.512, 0.323, 0.253, 0.202, 0.125, 0.063, 0.021],
}
#: ISO 8041's parameters of Wb (Larson Davis HVM200 manual, Table 3.1, "source: ISO 8041";
#: the same f, Q and gain in a public implementation of BS 6841:1987): f1, f2, f3, f4, Q4,
#: f5, Q5, f6, Q6 [Hz, -] and K, the gain of the standard's form, whose upward step is 1 at
#: high frequency.
ISO_8041_WB = dict(f1=0.4, f2=100.0, f3=16.0, f4=16.0, q4=0.55, f5=2.5, q5=0.9, f6=4.0,
                   q6=0.95, k=1.024)
FS = 1000.0


def _sine(amplitude, frequency, duration_s=40.0):
    t = np.arange(0.0, duration_s, 1 / FS)
    return amplitude * np.sin(2 * math.pi * frequency * t)


@pytest.mark.parametrize('name', sorted(TABLES))
def test_the_weightings_are_the_tabulated_ones(name):
    weights = np.abs(WEIGHTINGS[name].response(FREQUENCIES))
    assert weights == pytest.approx(TABLES[name], abs=1.5e-3)


def _iso_8041_weight(f, f1, f2, f3, f4, q4, f5, q5, f6, q6, k):
    """|W(j 2 pi f)| in ISO 8041's form, as polynomials in s (descending powers): the band
    limit's two Butterworth sections, the a-v transition, the step (s^2 + s w5/Q5 +
    w5^2) / (s^2 + s w6/Q6 + w6^2), all times K."""
    s = 2j * math.pi * np.asarray(f, dtype=float)
    w = {name: 2 * math.pi * value for name, value in
         dict(w1=f1, w2=f2, w3=f3, w4=f4, w5=f5, w6=f6).items()}
    q1 = 1 / math.sqrt(2)
    high_pass = np.polyval([1, 0, 0], s) / np.polyval([1, w['w1'] / q1, w['w1'] ** 2], s)
    low_pass = w['w2'] ** 2 / np.polyval([1, w['w2'] / q1, w['w2'] ** 2], s)
    transition = (np.polyval([1 / w['w3'], 1], s)
                  / np.polyval([1 / w['w4'] ** 2, 1 / (q4 * w['w4']), 1], s))
    step = (np.polyval([1, w['w5'] / q5, w['w5'] ** 2], s)
            / np.polyval([1, w['w6'] / q6, w['w6'] ** 2], s))
    return np.abs(k * high_pass * low_pass * transition * step)


def test_wb_is_iso_8041_s():
    """Wb with ISO 8041's parameters, evaluated in the standard's own form: the set used
    before (Q4 0.63, Q5 = Q6 0.8, from a public code) was 13 % above it at 16 and 20 Hz,
    the difference found against ISO 8041-1's tabulated Wb; no printed Wb table was at
    hand here, so the parameters are what this test pins."""
    bands = [0.5, 0.63, 0.8, 1, 1.25, 1.6, 2, 2.5, 3.15, 4, 5, 6.3, 8, 10, 12.5, 16, 20,
             25, 31.5, 40, 50, 63, 80]
    expected = _iso_8041_weight(bands, **ISO_8041_WB)
    assert np.abs(WEIGHTINGS['Wb'].response(bands)) == pytest.approx(expected, rel=1e-12)
    # Where the two sets differ most, and the step's low-frequency gain, K (f5/f6)^2.
    assert expected[bands.index(16)] == pytest.approx(0.810, abs=1e-3)
    assert expected[bands.index(20)] == pytest.approx(0.708, abs=1e-3)
    assert _iso_8041_weight(0.01, **{**ISO_8041_WB, 'f1': 1e-6}) == pytest.approx(0.4,
                                                                                 rel=1e-3)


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


def test_sperling_s_weighting_is_his_frequency_correction_s():
    """The smooth B_z the codes use (its coefficients 0.588, 1.911, 0.25, 0.277, 1.563,
    0.0368) against Sperling's own frequency correction F(f), as the railway literature
    gives it (e.g. Garg and Dukkipati, Dynamics of Railway Vehicle Systems, 1984): Wz =
    0.896 (b^3 F(f) / f)^(1/10), b in cm/s^2, F = 0.325 f^2 to 5.9 Hz and 400 / f^2 to
    20 Hz. A sine's Wz is the same by both where B_z^3 = 0.896^10 F(f) / f: within 4 %
    of B_z from 1 to 10 Hz, 8 % at F's corner (5.9 Hz), whose kink B_z smooths."""
    def classical(f):
        correction = 0.325 * f ** 2 if f <= 5.9 else 400.0 / f ** 2
        return (0.896 ** 10 * correction / f) ** (1 / 3)
    for f in (1.0, 2.0, 3.0, 4.0, 5.0, 8.0, 10.0):
        assert sperling_weight(f) == pytest.approx(classical(f), rel=0.04), f
    for f in (5.9, 6.5):
        assert sperling_weight(f) == pytest.approx(classical(f), rel=0.08), f
