"""The track: irregularities with their target PSDs, the designed geometry, the rails."""
import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.signal import welch

from pneumatic_suspension.vehicle.track import (
    ERRI_HIGH, ERRI_LOW, GRAVITY_M_S2, RAIL_SPACING_M, SPECTRA, Layout, Segment, Track,
    generate_irregularities, measured_irregularities, spectral_components)


@pytest.mark.parametrize('name', ['erri_low', 'erri_high', 'fra_4'])
def test_the_components_carry_the_spectrum_integral_over_the_band(name):
    """``sum a_k^2 / 2`` is ``int S dOmega`` over 1-150 m waves, to the grid's rectangle rule
    (the band's edges fall between its components, 1e-3 rad/m apart: within 1 %)."""
    spectrum = SPECTRA[name]
    _, _, profile, cross = spectral_components(spectrum, 5000.0, 0.025, (1.0, 150.0))
    band = (2 * math.pi / 150.0, 2 * math.pi / 1.0)
    assert np.sum(profile ** 2) / 2 == pytest.approx(quad(spectrum.vertical, *band,
                                                          limit=200)[0], rel=1e-2)
    if name.startswith('erri'):
        assert np.sum(cross ** 2) / 2 == pytest.approx(quad(spectrum.cross_level, *band,
                                                            limit=200)[0], rel=1e-2)


@pytest.mark.parametrize('spectrum', [ERRI_LOW, ERRI_HIGH], ids=['low', 'high'])
def test_a_generated_profile_has_its_target_psd(spectrum):
    """Welch's estimate of a 20 km profile against ``2 pi S(2 pi n)`` per cycle/m, in bands of
    wavelengths from 2 to 50 m (each within the estimate's scatter of its 48 segments)."""
    track = generate_irregularities(spectrum, 20_000.0, seed=3)
    fs = 1.0 / track.spacing_m
    for values, target in ((track.profile_m, spectrum.vertical),
                           (track.cross_level_rad, spectrum.cross_level)):
        n, psd = welch(values, fs=fs, nperseg=2 ** 14, scaling='density')
        expected = 2 * math.pi * target(2 * math.pi * n)
        edges = np.geomspace(1 / 50.0, 1 / 2.0, 9)
        for low, high in zip(edges[:-1], edges[1:]):
            inside = (n >= low) & (n < high)
            assert np.mean(psd[inside]) / np.mean(expected[inside]) == pytest.approx(1.0,
                                                                                     abs=0.15)


def test_irregularities_are_seeded_and_their_slopes_are_their_derivatives():
    a, b = (generate_irregularities(ERRI_LOW, 500.0, seed=s) for s in (7, 7))
    c = generate_irregularities(ERRI_LOW, 500.0, seed=8)
    x = np.linspace(0.0, 500.0, 2001)
    assert np.array_equal(a.rails(x)[0], b.rails(x)[0])
    assert not np.allclose(a.rails(x)[0], c.rails(x)[0])
    assert a.length_m >= 500.0
    left, right, left_slope, right_slope = a.rails(x)
    h = 1e-4
    for k, slope in ((0, left_slope), (1, right_slope)):
        numeric = (a.rails(x + h)[k] - a.rails(x - h)[k]) / (2 * h)
        assert numeric[1:-1] == pytest.approx(slope[1:-1], abs=1e-6 * np.max(np.abs(slope)))
    # The cross level separates the rails about the profile: b theta each way.
    assert np.allclose((left - right) / 2, 0.75 * a._cross_level(x))


def test_a_measured_track_is_read_and_refused_in_one_line(tmp_path):
    path = tmp_path / 'track.csv'
    x = np.arange(0.0, 100.01, 0.5)
    left, right = 1e-3 * np.sin(x / 5), -1e-3 * np.sin(x / 5)
    np.savetxt(path, np.column_stack([x + 10.0, left, right]), delimiter=',',
               header='distance_m,left_m,right_m', comments='')
    measured = measured_irregularities(path)
    got_left, got_right, _, _ = measured.rails(np.array([0.0, 50.0, 100.0]))
    assert got_left == pytest.approx(1e-3 * np.sin(np.array([0.0, 10.0, 20.0])), abs=1e-6)
    assert got_right == pytest.approx(-got_left, abs=1e-12)
    path.write_text('distance_m,left_m,right_m\n0,0,0\n0,0,0\n')
    with pytest.raises(ValueError, match='its distances must increase'):
        measured_irregularities(path)
    path.write_text('distance_m,left_m\n0,0\n1,0\n')
    with pytest.raises(ValueError, match='expected finite distance_m,left_m,right_m'):
        measured_irregularities(path)


def test_a_curve_is_entered_by_its_transition_and_its_cant_balances_a_speed():
    layout = Layout([Segment('straight', 100.0), Segment('transition', 100.0, 1200.0, 0.12),
                     Segment('curve', 300.0, 1200.0, 0.12), Segment('transition', 100.0),
                     Segment('straight', 100.0)])
    assert layout.length_m == 700.0
    assert float(layout.curvature(150.0)) == pytest.approx(0.5 / 1200.0)
    assert float(layout.cant_slope(150.0)) == pytest.approx(0.12 / 100.0)
    assert float(layout.cant_slope(400.0)) == 0.0
    track = Track(layout)
    balanced = math.sqrt(GRAVITY_M_S2 * 0.12 / RAIL_SPACING_M * 1200.0)   # 30.7 m/s
    assert float(track.unbalanced_lateral_acceleration(300.0, balanced)) == pytest.approx(
        0.0, abs=1e-12)
    assert float(track.unbalanced_lateral_acceleration(300.0, 160 / 3.6)) > 0.6
    left, right, left_slope, right_slope = track.rails(np.array([50.0, 150.0, 300.0]))
    assert list(left) == pytest.approx([0.0, 0.06, 0.12]) and list(right) == [0.0] * 3
    assert list(left_slope) == pytest.approx([0.0, 0.0012, 0.0])


@pytest.mark.parametrize('segments, message', [
    ([Segment('curve', 100.0, 1000.0, 0.1)], 'a transition must lead to it'),
    ([Segment('transition', 100.0, 1000.0), Segment('straight', 10.0)],
     'a transition must lead to it'),
    ([Segment('bend', 100.0)], 'expected one of straight'),
    ([Segment('straight', -1.0)], 'expected > 0'),
    ([Segment('transition', 10.0, 20.0)], 'at least 50 m'),
    ([Segment('transition', 10.0, math.nan)], 'must be finite'),
    ([], 'at least one segment'),
    ([Segment('transition', 100.0, 1000.0, 150.0)], 'a height in metres: 150 mm is 0.15'),
])
def test_a_layout_that_jumps_is_refused(segments, message):
    with pytest.raises(ValueError, match=message):
        Layout(segments)


def test_a_twist_ramps_the_cant_alone():
    """The running-safety twist: a cant gradient over a length, no curvature."""
    layout = Layout([Segment('straight', 10.0), Segment('twist', 6.0, cant_m=0.018),
                     Segment('twist', 6.0, cant_m=0.0)])
    assert float(layout.cant_slope(12.0)) == pytest.approx(0.003)      # 3 per mille
    assert float(layout.cant_slope(18.0)) == pytest.approx(-0.003)
    assert float(layout.curvature(12.0)) == 0.0


@pytest.mark.parametrize('arguments, message', [
    ({'length_m': -5.0}, 'expected > 0'),
    ({'wavelengths_m': (3.0,)}, 'expected the shortest and the longest'),
    ({'spacing_m': 0.0}, 'below half the shortest wavelength'),
])
def test_an_irregularity_that_cannot_be_drawn_is_refused(arguments, message):
    with pytest.raises(ValueError, match=message):
        generate_irregularities(ERRI_LOW, **{'length_m': 100.0, **arguments})


def test_the_example_track_file_is_a_layout_and_a_seeded_spectrum():
    from pneumatic_suspension.configuration import find_config_file
    from pneumatic_suspension.vehicle.configuration import load_track
    spec = load_track(find_config_file('track_example.yaml'))
    assert spec.name == 'erri_high' and spec.seeded and spec.layout.length_m == 2000.0
    # The left-hand curve: negative curvature, the right rail raised (negative cant).
    assert spec.layout.curvature(800.0) == pytest.approx(-1 / 1200.0)
    assert spec.layout.cant(800.0) == pytest.approx(-0.12)
    one, other = (spec.track(seed).rails(np.array([100.0]))[0] for seed in (0, 1))
    assert one != other


@pytest.mark.parametrize('text, message', [
    ('layout: []', 'a track file has one top-level key, track'),
    ('track: {layout: []}', 'track.layout: expected a list of segments'),
    ('track: {layout: [{kind: straight, length_m: 10}], rails: x}', 'track.rails: unknown key'),
    ('track: {layout: [{kind: bend, length_m: 10}]}', "track.layout[0].kind = 'bend': expected"),
    ('track: {layout: [{kind: straight}]}', 'track.layout[0].length_m: missing'),
    ('track: {layout: [{kind: straight, length_m: ten}]}', "length_m = 'ten': expected a number"),
    ('track: {layout: [{kind: straight, length_m: 10, radius: 5}]}',
     'track.layout[0].radius: unknown key'),
    ('track: {layout: [{kind: curve, length_m: 10, radius_m: 500}]}',
     'a transition must lead to it'),
    ('track: {layout: [{kind: straight, length_m: 10}], irregularities: bumpy}',
     "track.irregularities = 'bumpy': expected none, a spectrum"),
    ('track: {layout: [{kind: straight, length_m: 10}], irregularities: {csv: no.csv}}',
     'no.csv: expected a CSV of distance_m,left_m,right_m'),
    ('track: {layout: [{kind: straight, length_m: 10, radius_m: 500}]}',
     'track.layout[0].radius_m: a straight has no radius_m'),
    ('track: {layout: [{kind: straight, length_m: 10}, {kind: curve, length_m: 5, '
     'radius_m: 500}]}', 'track.layout[1] (curve): the track comes with'),
    ('track: {layout: [{kind: straight, length_m: 10}], irregularities: {csv: short.csv}}',
     "short.csv covers 5 m of the layout's 10 m"),
])
def test_a_track_file_s_mistake_is_one_sentence_naming_the_key(tmp_path, text, message):
    from pneumatic_suspension.configuration import ConfigError
    from pneumatic_suspension.vehicle.configuration import load_track
    path = tmp_path / 'line.yaml'
    path.write_text(text + '\n')
    (tmp_path / 'short.csv').write_text('distance_m,left_m,right_m\n0,0,0\n5,0.001,0\n')
    with pytest.raises(ConfigError) as error:
        load_track(path)
    assert str(error.value).startswith(str(path)) and message in str(error.value)


def test_a_measured_track_too_long_or_not_a_file_is_refused_before_it_is_read(tmp_path):
    """Rows 1e9 m apart made a grid of 4e10 points (MemoryError); a FIFO blocked for ever."""
    import os
    far = tmp_path / 'far.csv'
    far.write_text('distance_m,left_m,right_m\n0,0,0\n1e9,0,0\n')
    with pytest.raises(ValueError, match='more than the 8388608 a track may have'):
        measured_irregularities(far)
    fifo = tmp_path / 'fifo.csv'
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match=r'not a regular file \(a FIFO\)'):
        measured_irregularities(fifo)


def test_a_drawn_track_too_long_is_refused_before_its_arrays_are_made():
    from pneumatic_suspension.vehicle.track import SPECTRA
    with pytest.raises(ValueError, match='a track of 1e\\+09 m'):
        generate_irregularities(SPECTRA['erri_low'], 1e9)


def test_the_rails_are_scipy_s_splines_to_the_last_bit():
    """The rails' heights, slopes and curvatures by the grid's own evaluation
    (track.cubic_on_grid): scipy's CubicHermiteSpline at the same points, bit for bit, at
    random places, on every grid point (where the curvature jumps) and beyond the ends."""
    from pneumatic_suspension.vehicle.track import ERRI_HIGH
    irregularities = generate_irregularities(ERRI_HIGH, 500.0, seed=4)
    grid = np.arange(len(irregularities.profile_m)) * irregularities.spacing_m
    x = np.concatenate([np.random.default_rng(0).uniform(-3.0, 505.0, 20000), grid,
                        np.nextafter(grid, -np.inf), [irregularities.length_m]])
    clipped = np.clip(x, 0.0, irregularities.length_m)
    for spline in (irregularities._profile, irregularities._cross_level):
        for derivative in (0, 1, 2):
            assert np.array_equal(irregularities._spline(spline, clipped, derivative),
                                  spline(clipped, derivative))
