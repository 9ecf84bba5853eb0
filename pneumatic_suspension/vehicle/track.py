"""The track: its designed geometry along the distance, and the irregularities of its rails.

A vehicle's wheels see the rails' vertical positions at their own distances
along the track; the wheelbase and bogie-pitch delays between them fall out
of that. This module gives, at any distance ``x`` [m]:

* the designed geometry (:class:`Layout`): straights, transitions (curvature
  and cant ramped linearly, a clothoid), circular curves, and twists (a cant
  ramp on its own, the running-safety test's twisted track);
* the irregularities (:class:`RailIrregularities`): the vertical profile and
  the cross level drawn from a published PSD (:data:`SPECTRA`: ERRI/ORE B176's
  low and high levels, the FRA classes 1-6), seeded, or measured (a CSV);
* both together as each rail's height and slope (:class:`Track`).

Conventions (this module's, said once): a positive curvature is a curve to
the right; its positive cant raises the left, outer, rail by ``cant_m``
while the inner rail keeps the designed level; the cross level ``theta``
[rad] of the irregularities lifts the left rail by ``b theta`` and lowers
the right by as much, about the vertical profile.

Sources are those docs/vehicle.md names (its Sources); what no source gave is
marked *assumption*.
"""
from dataclasses import dataclass
import math
from typing import Optional, Sequence

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from ..files import NotARegularFile, open_regular
from ..physics._jit import kernel
from ..physics.numerics.splines import ppoly_value

#: Standard gravity [m/s^2].
GRAVITY_M_S2 = 9.80665
#: The distance between the two rails' running circles [m] that turns a cant (a height)
#: into an angle, standard gauge. *Assumption*: 1.5 m, the usual figure for 1435 mm gauge.
RAIL_SPACING_M = 1.5


# -- the PSDs -----------------------------------------------------------------------------
@dataclass(frozen=True)
class GermanSpectrum:
    """ERRI/ORE B176's "German" spectra, Omega in rad/m (docs/vehicle.md, Sources):

    * vertical profile ``S_v = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))``
      [m^2/(rad/m)];
    * cross level ``S_c = (A_v / b^2) Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2)(Omega^2 +
      Omega_c^2)(Omega^2 + Omega_s^2))`` [rad^2/(rad/m)], the angle whose ``b`` times is
      each rail's height about the profile (*assumption*: the sources do not name its
      unit; ``A_v / b^2`` makes it an angle).

    Both one-sided in Omega (*assumption*, as the published generators take them: the
    sources do not say).

    Examples
    --------
    >>> round(float(ERRI_LOW.vertical(2 * math.pi / 10.0)) * 1e6, 3)   # 10 m waves, mm^2/(rad/m)
    0.645
    """

    vertical_coefficient: float      # A_v [m^2 rad/m]
    omega_c: float = 0.8246          # [rad/m]
    omega_r: float = 0.0206          # [rad/m]
    omega_s: float = 0.438           # [rad/m]
    half_spacing_m: float = 0.75     # b [m]; 0.7465 in another source

    def vertical(self, omega):
        """``S_v(Omega)`` [m^2/(rad/m)] of the vertical profile."""
        w2 = np.square(omega)
        return (self.vertical_coefficient * self.omega_c ** 2
                / ((w2 + self.omega_r ** 2) * (w2 + self.omega_c ** 2)))

    def cross_level(self, omega):
        """``S_c(Omega)`` [rad^2/(rad/m)] of the cross level angle."""
        w2 = np.square(omega)
        return (self.vertical_coefficient / self.half_spacing_m ** 2 * self.omega_c ** 2 * w2
                / ((w2 + self.omega_r ** 2) * (w2 + self.omega_c ** 2)
                   * (w2 + self.omega_s ** 2)))


@dataclass(frozen=True)
class FraSpectrum:
    """An FRA track class's vertical profile, ``S_v = k A_v Omega_c^2 / (Omega^2 (Omega^2 +
    Omega_c^2))``, ``k = 0.25``, ``A_v`` in cm^2 rad/m (docs/vehicle.md, Sources: TTB-2D after
    Berawi), here in m^2/(rad/m). No cross level: none of the sources gives FRA's (the
    rails move together).

    Examples
    --------
    >>> round(float(SPECTRA['fra_6'].vertical(2 * math.pi / 10.0)) * 1e6, 3)
    1.358
    """

    vertical_coefficient_cm2: float  # A_v [cm^2 rad/m]
    omega_c: float = 0.8245          # [rad/m]

    def vertical(self, omega):
        w2 = np.square(omega)
        with np.errstate(divide='ignore'):
            return (0.25 * self.vertical_coefficient_cm2 * 1e-4 * self.omega_c ** 2
                    / (w2 * (w2 + self.omega_c ** 2)))

    def cross_level(self, omega):
        return np.zeros_like(np.asarray(omega, dtype=float))


#: The published spectra by name: ERRI/ORE B176 low and high levels (A_v 4.032e-7 and
#: 1.080e-6 m^2 rad/m), FRA classes 1 (worst) to 6 (best).
SPECTRA = {
    'erri_low': GermanSpectrum(4.032e-7),
    'erri_high': GermanSpectrum(1.080e-6),
    **{f'fra_{k}': FraSpectrum(a) for k, a in zip(
        range(1, 7), (1.2107, 1.0181, 0.6816, 0.5376, 0.2095, 0.0339))},
}
ERRI_LOW, ERRI_HIGH = SPECTRA['erri_low'], SPECTRA['erri_high']

#: The largest cant a layout takes [m]: 250 mm, above any line's (*assumption*: usual
#: maxima are 150-180 mm); more is a height given in millimetres.
MAX_CANT_M = 0.25
#: The wavelengths [m] an irregularity is drawn over by default. *Assumption*: 1-150 m,
#: between the sources' 0.5-80 m and 3-150 m; 1 m at 44 m/s (160 km/h) is 44 Hz, above
#: the comfort weightings' range, and 150 m the slowest a car body follows.
DEFAULT_WAVELENGTHS_M = (1.0, 150.0)
#: The spacing [m] of the grid an irregularity is drawn on (then interpolated, cubic with
#: its exact slopes): 40 points a shortest wave.
DEFAULT_SPACING_M = 0.025


# -- the irregularities -------------------------------------------------------------------
@dataclass
class RailIrregularities:
    """The vertical profile ``z`` [m] and the cross level ``theta`` [rad] along the distance,
    on a uniform grid from 0, with their slopes, interpolated between the grid points
    (cubic Hermite: position and slope exact at the points)."""

    spacing_m: float
    profile_m: np.ndarray
    profile_slope: np.ndarray
    cross_level_rad: np.ndarray
    cross_level_slope: np.ndarray
    half_spacing_m: float = RAIL_SPACING_M / 2

    def __post_init__(self):
        x = np.arange(len(self.profile_m)) * self.spacing_m
        self._profile = CubicHermiteSpline(x, self.profile_m, self.profile_slope)
        self._cross_level = CubicHermiteSpline(x, self.cross_level_rad, self.cross_level_slope)

    @property
    def length_m(self) -> float:
        return (len(self.profile_m) - 1) * self.spacing_m

    def rails(self, x) -> tuple:
        """``(left, right, left slope, right slope)`` [m, m/m] of the rails at ``x`` [m]."""
        x = np.clip(x, 0.0, self.length_m)
        z, dz = self._spline(self._profile, x, 0), self._spline(self._profile, x, 1)
        lift, dlift = (self.half_spacing_m * self._spline(self._cross_level, x, 0),
                       self.half_spacing_m * self._spline(self._cross_level, x, 1))
        return z + lift, z - lift, dz + dlift, dz - dlift

    def curvatures(self, x) -> tuple:
        """``(left, right)`` second derivatives [1/m] of the rails' heights along the track at
        ``x`` [m] (the cubic's: piecewise linear between the grid points)."""
        x = np.clip(x, 0.0, self.length_m)
        z = self._spline(self._profile, x, 2)
        lift = self.half_spacing_m * self._spline(self._cross_level, x, 2)
        return z + lift, z - lift

    @staticmethod
    def _spline(spline: CubicHermiteSpline, x, derivative: int) -> np.ndarray:
        """``spline(x, derivative)``, by :func:`cubic_on_grid` (scipy's own arithmetic, so
        its very numbers, a ride's chunk in a tenth of the time)."""
        x = np.asarray(x, dtype=float)
        out = np.empty(x.size)
        cubic_on_grid(spline.x, spline.c, np.ascontiguousarray(x).ravel(), derivative, out)
        return out.reshape(x.shape)


@kernel
def cubic_on_grid(breaks, coefficients, x, derivative, out):
    """A cubic spline's ``derivative`` (0, 1 or 2) at each ``x`` into ``out``, its
    ``breaks`` on a uniform grid and its ``coefficients`` scipy's (``PPoly.c``, 4 x
    intervals): scipy's own arithmetic (:func:`~..physics.numerics.splines.ppoly_value`),
    so the same numbers, the interval found from the grid's spacing instead of by a
    binary search (scipy's evaluation took half of a ride's track inputs: 48 ns a point).

    >>> from scipy.interpolate import CubicHermiteSpline
    >>> spline = CubicHermiteSpline(np.arange(5) * 0.25, [0, 1, 0, 2, 1], [1, 0, -1, 0, 2])
    >>> x = np.array([0.0, 0.1, 0.25, 0.6, 1.0])
    >>> out = np.empty(5)
    >>> all(bool(np.all(cubic_on_grid(spline.x, spline.c, x, d, out) == spline(x, d)))
    ...     for d in (0, 1, 2))
    True
    """
    points = breaks.shape[0]
    for p in range(x.shape[0]):
        out[p] = ppoly_value(breaks, coefficients, points, x[p], derivative)
    return out


#: The most points a track's irregularities may have on their grid (210 km at 25 mm): the
#: longest ride, 1000 s, covers 111 km at 400 km/h. Checked before any array is made.
MAX_TRACK_POINTS = 1 << 23


def check_track_points(length_m: float, spacing_m: float, what: str = 'a track') -> int:
    """The grid points of ``length_m`` [m] at ``spacing_m`` [m], or a ValueError in a
    sentence beyond :data:`MAX_TRACK_POINTS`."""
    points = length_m / spacing_m + 1.0
    if points > MAX_TRACK_POINTS:
        raise ValueError(f'{what} of {length_m:g} m at a spacing of {spacing_m:g} m: '
                         f'{points:.3g} points, more than the {MAX_TRACK_POINTS} a track may '
                         f'have ({MAX_TRACK_POINTS * spacing_m / 1e3:g} km; a ride is at most '
                         '1000 s): a shorter track')
    return int(points)


def spectral_components(spectrum, length_m: float, spacing_m: float,
                        wavelengths_m: Sequence[float]) -> tuple:
    """``(n, omegas, amplitudes of the profile, of the cross level)``: the sum-of-cosines
    components ``a_k = sqrt(2 S(Omega_k) dOmega)`` (docs/vehicle.md, Sources) at ``Omega_k = k
    dOmega``, ``dOmega = 2 pi / (n spacing)``, inside the band of ``wavelengths_m``, on a
    grid of ``n`` points (a power of two) that covers ``length_m``."""
    if not (math.isfinite(length_m) and length_m > 0.0):
        raise ValueError(f'length {length_m!r} m: expected > 0')
    if len(wavelengths_m) != 2 or not all(math.isfinite(w) and w > 0.0 for w in wavelengths_m):
        raise ValueError(f'wavelengths {wavelengths_m!r}: expected the shortest and the '
                         'longest, two lengths > 0 [m]')
    shortest, longest = sorted(wavelengths_m)
    if not (math.isfinite(spacing_m) and 0.0 < 2.0 * spacing_m < shortest):
        raise ValueError(f'spacing {spacing_m:g} m: expected below half the shortest '
                         f'wavelength, {shortest:g} m')
    check_track_points(max(length_m, longest), spacing_m)
    n = 1 << max(int(math.ceil(math.log2(max(length_m, longest) / spacing_m + 1.0))), 4)
    d_omega = 2.0 * math.pi / (n * spacing_m)
    omegas = np.arange(n // 2 + 1) * d_omega
    inside = (omegas >= 2.0 * math.pi / longest) & (omegas <= 2.0 * math.pi / shortest)
    inside[[0, -1]] = False                     # no mean, no Nyquist component
    amplitudes = [np.where(inside, np.sqrt(2.0 * np.where(inside, S(omegas), 0.0) * d_omega),
                           0.0) for S in (spectrum.vertical, spectrum.cross_level)]
    return n, omegas, *amplitudes


def generate_irregularities(spectrum, length_m: float, seed: int = 0,
                            spacing_m: float = DEFAULT_SPACING_M,
                            wavelengths_m: Sequence[float] = DEFAULT_WAVELENGTHS_M
                            ) -> RailIrregularities:
    """A seeded realisation of ``spectrum``'s profile and cross level over ``length_m`` [m].

    The sum of cosines ``z(x) = sum a_k cos(Omega_k x + phi_k)``, phases uniform in
    ``[0, 2 pi)`` from ``numpy.random.default_rng(seed)`` (the profile's, then the cross
    level's), evaluated exactly on the grid by an inverse real FFT (the components are
    the grid's own harmonics), slopes likewise. Its variance over the grid is ``sum a_k^2
    / 2``, the target PSD's integral over the band (by Parseval, to round-off).
    """
    n, omegas, profile_amplitudes, cross_amplitudes = spectral_components(
        spectrum, length_m, spacing_m, wavelengths_m)
    rng = np.random.default_rng(seed)
    channels = []
    for amplitudes in (profile_amplitudes, cross_amplitudes):
        phases = rng.uniform(0.0, 2.0 * math.pi, len(omegas))
        coefficients = 0.5 * n * amplitudes * np.exp(1j * phases)
        channels += [np.fft.irfft(coefficients, n), np.fft.irfft(1j * omegas * coefficients, n)]
    points = int(math.floor(length_m / spacing_m + 1e-9)) + 2     # the grid past the end
    return RailIrregularities(spacing_m, *(c[:points] for c in channels),
                              half_spacing_m=getattr(spectrum, 'half_spacing_m',
                                                     RAIL_SPACING_M / 2))


def measured_irregularities(path, spacing_m: float = DEFAULT_SPACING_M,
                            half_spacing_m: float = RAIL_SPACING_M / 2) -> RailIrregularities:
    """A measured track from a CSV of ``distance_m, left_m, right_m`` (a header line, the
    distances increasing), resampled on a uniform grid (slopes by finite differences).

    The heights are the irregularities alone, about the designed geometry: a
    :class:`Track` adds its layout's cant to them."""
    if not (math.isfinite(spacing_m) and spacing_m > 0.0):
        raise ValueError(f'spacing {spacing_m!r} m: expected > 0')
    try:
        with open_regular(path, 'a CSV of distance_m,left_m,right_m') as stream:
            data = np.loadtxt(stream, delimiter=',', skiprows=1, ndmin=2)
    except NotARegularFile as error:
        raise ValueError(str(error)) from None
    except (OSError, ValueError) as error:
        raise ValueError(f'{path}: expected a CSV of distance_m,left_m,right_m with a header '
                         f'line ({error})') from None
    if data.shape[1] != 3 or len(data) < 2 or not np.all(np.isfinite(data)):
        raise ValueError(f'{path}: expected finite distance_m,left_m,right_m rows, two at least')
    distance, left, right = data.T
    if np.any(np.diff(distance) <= 0.0):
        raise ValueError(f'{path}: its distances must increase')
    if distance[-1] - distance[0] < 2 * spacing_m:
        raise ValueError(f'{path}: {distance[-1] - distance[0]:g} m of track, shorter than two '
                         f'grid spacings of {spacing_m:g} m')
    check_track_points(distance[-1] - distance[0], spacing_m, f'{path}: a measured track')
    grid = np.arange(0.0, distance[-1] - distance[0] + 0.5 * spacing_m, spacing_m)
    profile = np.interp(grid, distance - distance[0], 0.5 * (left + right))
    cross = np.interp(grid, distance - distance[0], 0.5 * (left - right) / half_spacing_m)
    return RailIrregularities(spacing_m, profile, np.gradient(profile, spacing_m), cross,
                              np.gradient(cross, spacing_m), half_spacing_m)


# -- the designed geometry ----------------------------------------------------------------
@dataclass(frozen=True)
class Segment:
    """A stretch of designed track: ``kind`` one of :data:`SEGMENT_KINDS`, its length [m],
    and the curvature radius [m] (0: straight) and cant [m] it ends with."""

    kind: str
    length_m: float
    radius_m: float = 0.0
    cant_m: float = 0.0


#: straight: no curvature, no cant; transition: curvature and cant ramped linearly from
#: where the track was to the segment's; curve: the segment's radius and cant held (the
#: track must be there already); twist: the cant ramped to the segment's, the curvature
#: held (a cant gradient ``cant / length``, the twisted track of the running-safety test).
SEGMENT_KINDS = ('straight', 'transition', 'curve', 'twist')


class Layout:
    """The designed track: curvature [1/m] and cant [m] piecewise linear along the distance.

    Examples
    --------
    >>> layout = Layout([Segment('straight', 100.0), Segment('transition', 50.0, 1000.0, 0.1),
    ...                  Segment('curve', 200.0, 1000.0, 0.1)])
    >>> layout.length_m, float(layout.curvature(125.0)), float(layout.cant(125.0))
    (350.0, 0.0005, 0.05)
    """

    def __init__(self, segments: Sequence[Segment]):
        if not segments:
            raise ValueError('a layout needs at least one segment')
        x, curvature, cant = [0.0], [0.0], [0.0]
        for k, segment in enumerate(segments):
            where = f'segment {k + 1} ({segment.kind})'
            if segment.kind not in SEGMENT_KINDS:
                raise ValueError(f'{where}: expected one of {", ".join(SEGMENT_KINDS)}')
            if not (math.isfinite(segment.length_m) and segment.length_m > 0.0):
                raise ValueError(f'{where}: length {segment.length_m!r} m, expected > 0')
            if not (math.isfinite(segment.radius_m) and math.isfinite(segment.cant_m)):
                raise ValueError(f'{where}: radius and cant must be finite')
            if abs(segment.cant_m) > MAX_CANT_M:
                raise ValueError(f'{where}: cant {segment.cant_m:g} m, expected at most '
                                 f'{MAX_CANT_M:g} m in magnitude (a height in metres: 150 mm '
                                 'is 0.15)')
            if segment.radius_m and abs(segment.radius_m) < 50.0:
                raise ValueError(f'{where}: radius {segment.radius_m:g} m, expected 0 (none) '
                                 'or at least 50 m in magnitude')
            ends = (1.0 / segment.radius_m if segment.radius_m else 0.0, segment.cant_m)
            if segment.kind == 'straight':
                ends = (0.0, 0.0)
            elif segment.kind == 'twist':
                ends = (curvature[-1], segment.cant_m)
            if segment.kind in ('straight', 'curve') and not np.allclose(
                    ends, (curvature[-1], cant[-1]), rtol=0.0, atol=1e-12):
                raise ValueError(f'{where}: the track comes with curvature {curvature[-1]:g} '
                                 f'1/m and cant {cant[-1]:g} m; a transition must lead to it')
            x.append(x[-1] + segment.length_m)
            curvature.append(ends[0])
            cant.append(ends[1])
        self.segments = tuple(segments)
        self._x, self._curvature, self._cant = map(np.array, (x, curvature, cant))

    @property
    def length_m(self) -> float:
        return float(self._x[-1])

    def curvature(self, x):
        """``1/R`` [1/m] at ``x`` [m] (positive: to the right); beyond the ends, as at them."""
        return np.interp(x, self._x, self._curvature)

    def cant(self, x):
        """The cant [m] at ``x`` (positive: the left rail raised)."""
        return np.interp(x, self._x, self._cant)

    def straight_after_last_curve(self) -> Optional[tuple]:
        """``(start, end)`` [m] of the stretch after the last curve where the track is
        straight and level (up to the next twist or the end), or None: no curve, or nothing
        straight after it.

        >>> Layout([Segment('straight', 100.0), Segment('transition', 50.0, 1000.0, 0.1),
        ...         Segment('transition', 50.0), Segment('straight', 300.0),
        ...         Segment('twist', 6.0, cant_m=0.018)]).straight_after_last_curve()
        (200.0, 500.0)
        """
        curved = np.flatnonzero(self._curvature != 0.0)
        if not len(curved):
            return None
        start = curved[-1] + 1                 # the curvature is back to 0 at _x[start]
        end = start
        while end + 1 < len(self._x) and self._curvature[end + 1] == 0.0 \
                and self._cant[end + 1] == 0.0:
            end += 1
        if start >= len(self._x) or end == start:
            return None
        return float(self._x[start]), float(self._x[end])

    def kind_index(self, x) -> np.ndarray:
        """The index in :data:`SEGMENT_KINDS` of the segment's kind at ``x`` [m] (beyond the
        ends, the first's or the last's).

        >>> layout = Layout([Segment('straight', 100.0), Segment('twist', 6.0, cant_m=0.018)])
        >>> [SEGMENT_KINDS[k] for k in layout.kind_index([50.0, 103.0, 200.0])]
        ['straight', 'twist', 'twist']
        """
        kinds = np.array([SEGMENT_KINDS.index(s.kind) for s in self.segments], dtype=np.int8)
        k = np.clip(np.searchsorted(self._x, x, side='right') - 1, 0, len(kinds) - 1)
        return kinds[k]

    def cant_slope(self, x):
        """``d cant / dx`` [m/m] at ``x``: the twist of the designed track."""
        k = np.clip(np.searchsorted(self._x, x, side='right') - 1, 0, len(self._x) - 2)
        return np.where((x >= 0.0) & (x < self._x[-1]),
                        np.diff(self._cant)[k] / np.diff(self._x)[k], 0.0)


# -- the track ----------------------------------------------------------------------------
@dataclass
class Track:
    """A layout and the irregularities of its rails (None: perfect rails)."""

    layout: Layout
    irregularities: Optional[RailIrregularities] = None

    def rails(self, x) -> tuple:
        """``(left, right, left slope, right slope)`` [m, m/m]: each rail's height at ``x``
        [m], the designed cant (on the outer rail) and the irregularities together."""
        x = np.asarray(x, dtype=float)
        cant, slope = self.layout.cant(x), self.layout.cant_slope(x)
        left, right = np.maximum(cant, 0.0), np.maximum(-cant, 0.0)
        left_slope, right_slope = np.where(cant > 0.0, slope, 0.0), np.where(cant < 0.0,
                                                                             -slope, 0.0)
        if self.irregularities is not None:
            zl, zr, dzl, dzr = self.irregularities.rails(x)
            left, right = left + zl, right + zr
            left_slope, right_slope = left_slope + dzl, right_slope + dzr
        return left, right, left_slope, right_slope

    def rail_curvatures(self, x) -> tuple:
        """``(left, right)`` second derivatives [1/m] of the rails' heights at ``x`` [m]: the
        irregularities'. The designed geometry's ramps are straight lines meeting at kinks
        whose second derivative is an impulse; real track rounds them over metres
        (*assumption*: left out, as a vertical transition curve would smooth them)."""
        x = np.asarray(x, dtype=float)
        if self.irregularities is None:
            return np.zeros_like(x), np.zeros_like(x)
        return self.irregularities.curvatures(x)

    def unbalanced_lateral_acceleration(self, x, speed_m_s: float):
        """``v^2 / R - g cant / s`` [m/s^2] at ``x``: what the curve leaves of the lateral
        acceleration in the track plane, outwards (to the left in a right-hand curve);
        ``s`` is :data:`RAIL_SPACING_M`."""
        return (speed_m_s ** 2 * self.layout.curvature(x)
                - GRAVITY_M_S2 * self.layout.cant(x) / RAIL_SPACING_M)


@dataclass(frozen=True)
class TrackSpec:
    """A ride's track before its seed: the designed layout, and its irregularities drawn
    from ``spectrum`` (a :data:`SPECTRA` value) per seed, or ``measured`` (one realisation),
    or none (perfect rails). ``name`` says which, in titles and summaries."""

    layout: Layout
    spectrum: Optional[object] = None
    measured: Optional[RailIrregularities] = None
    name: str = 'none'

    @property
    def seeded(self) -> bool:
        """Whether another seed draws another track."""
        return self.spectrum is not None

    def track(self, seed: int = 0) -> Track:
        """The track of this seed (a measured or perfect track is the same for every seed)."""
        if self.measured is not None:
            return Track(self.layout, self.measured)
        return Track(self.layout, None if self.spectrum is None else generate_irregularities(
            self.spectrum, self.layout.length_m, seed=seed))
