"""Imposed bellow crushing signals, each with its exact rate.

A signal is a callable ``signal(t) -> (z, z_dot)``: crushing [m] (positive =
compression) and crushing rate [m/s] at time ``t`` [s]. The rate is the
analytic derivative, never a finite difference, so that the bellow's
``p dV/dt`` work is exact. Finite signals (chirp, step) have a
``duration_s`` after which they hold still.

=============  ===========================================================
``sine``       :class:`Sine`, the paper's excitation
``chirp``      :class:`Chirp`, linear or logarithmic sweep
``step``       :class:`Step`, with a half-cosine rise
``multisine``  :class:`MultiSine`, a sum of sines
``random``     :func:`band_limited_random`, seeded, track-like spectrum
``bag``        :func:`recorded_signal`, a recorded displacement replayed
=============  ===========================================================
"""
from dataclasses import dataclass
import math

import numpy as np


def _require_finite(signal) -> None:
    """Every number of a signal's fields is finite (a NaN amplitude would be published as such)."""
    for name, value in vars(signal).items():
        values = value if isinstance(value, tuple) else (value,)
        for number in values:
            if isinstance(number, (int, float)) and not isinstance(number, bool) and \
                    not math.isfinite(number):
                raise ValueError(f'{name}={value!r}: expected finite numbers')


@dataclass(frozen=True)
class Sine:
    """``z(t) = offset + amplitude sin(2 pi f t + phase)``.

    Parameters
    ----------
    amplitude_m : float
        Semi-amplitude, [m] (the paper: 0.02).
    frequency_Hz : float
        [Hz], > 0.
    offset_m : float
        [m]
    phase_rad : float
        [rad]

    Examples
    --------
    >>> z, z_dot = Sine(0.02, 1.0)(0.0)
    >>> z, round(z_dot, 6)
    (0.0, 0.125664)
    """

    amplitude_m: float = 0.02
    frequency_Hz: float = 1.0
    offset_m: float = 0.0
    phase_rad: float = 0.0

    def __post_init__(self):
        _require_finite(self)
        if not self.frequency_Hz > 0.0:
            raise ValueError(f'frequency_Hz={self.frequency_Hz!r}: must be > 0')

    @property
    def period_s(self) -> float:
        return 1.0 / self.frequency_Hz

    def __call__(self, t: float) -> tuple[float, float]:
        omega = 2.0 * math.pi * self.frequency_Hz
        angle = omega * t + self.phase_rad
        return (self.offset_m + self.amplitude_m * math.sin(angle),
                self.amplitude_m * omega * math.cos(angle))


@dataclass(frozen=True)
class MultiSine:
    """``z(t) = offset + sum_k a_k sin(2 pi f_k t + phi_k)``.

    Parameters
    ----------
    amplitudes_m : tuple of float
        [m]
    frequencies_Hz : tuple of float
        [Hz], > 0, as many as amplitudes.
    phases_rad : tuple of float, optional
        [rad]; zeros by default.
    offset_m : float
        [m]
    """

    amplitudes_m: tuple
    frequencies_Hz: tuple
    phases_rad: tuple = ()
    offset_m: float = 0.0

    def __post_init__(self):
        _require_finite(self)
        if len(self.amplitudes_m) != len(self.frequencies_Hz) or not self.amplitudes_m:
            raise ValueError('amplitudes_m and frequencies_Hz: give as many of each, at least one')
        if self.phases_rad and len(self.phases_rad) != len(self.amplitudes_m):
            raise ValueError('phases_rad: one per amplitude, or none')
        if any(not f > 0.0 for f in self.frequencies_Hz):
            raise ValueError(f'frequencies_Hz={self.frequencies_Hz!r}: each must be > 0')

    def __call__(self, t: float) -> tuple[float, float]:
        phases = self.phases_rad or (0.0,) * len(self.amplitudes_m)
        z, z_dot = self.offset_m, 0.0
        for a, f, phase in zip(self.amplitudes_m, self.frequencies_Hz, phases):
            omega = 2.0 * math.pi * f
            z += a * math.sin(omega * t + phase)
            z_dot += a * omega * math.cos(omega * t + phase)
        return z, z_dot


@dataclass(frozen=True)
class Chirp:
    """A sine sweep from ``start_frequency_Hz`` to ``end_frequency_Hz`` over ``duration_s``.

    Linear sweep: phase ``2 pi (f0 t + (f1 - f0) t^2 / (2 T))``; logarithmic:
    ``2 pi f0 T (k^(t/T) - 1) / ln k`` with ``k = f1/f0``. After ``duration_s``
    the signal has ended (:attr:`duration_s`) and holds its offset.

    Examples
    --------
    >>> sweep = Chirp(0.01, 0.5, 10.0, 20.0)
    >>> sweep(0.0)[0], round(sweep(0.0)[1], 6)
    (0.0, 0.031416)
    """

    amplitude_m: float
    start_frequency_Hz: float
    end_frequency_Hz: float
    duration_s: float
    sweep: str = 'linear'
    offset_m: float = 0.0

    def __post_init__(self):
        _require_finite(self)
        if not (self.start_frequency_Hz > 0.0 and self.end_frequency_Hz > 0.0
                and self.duration_s > 0.0):
            raise ValueError('start_frequency_Hz, end_frequency_Hz and duration_s must be > 0')
        if self.sweep not in ('linear', 'logarithmic'):
            raise ValueError(f'sweep={self.sweep!r}: linear or logarithmic')

    def __call__(self, t: float) -> tuple[float, float]:
        if t >= self.duration_s or t < 0.0:
            return self.offset_m, 0.0
        f0, f1, T = self.start_frequency_Hz, self.end_frequency_Hz, self.duration_s
        if self.sweep == 'linear' or f0 == f1:
            phase = 2.0 * math.pi * (f0 * t + 0.5 * (f1 - f0) * t * t / T)
            frequency = f0 + (f1 - f0) * t / T
        else:
            k = f1 / f0
            phase = 2.0 * math.pi * f0 * T * (k ** (t / T) - 1.0) / math.log(k)
            frequency = f0 * k ** (t / T)
        return (self.offset_m + self.amplitude_m * math.sin(phase),
                self.amplitude_m * 2.0 * math.pi * frequency * math.cos(phase))


@dataclass(frozen=True)
class Step:
    """A step of ``height_m`` at ``start_s``, rising as a half cosine over ``rise_time_s``.

    A true step has no velocity; the half-cosine ramp has a finite one, given
    exactly. The signal has ended (:attr:`duration_s`) once the ramp is done.
    """

    height_m: float = 0.01
    start_s: float = 0.1
    rise_time_s: float = 0.01
    offset_m: float = 0.0

    def __post_init__(self):
        _require_finite(self)
        if not self.rise_time_s > 0.0:
            raise ValueError(f'rise_time_s={self.rise_time_s!r}: must be > 0')

    @property
    def duration_s(self) -> float:
        return self.start_s + self.rise_time_s

    def __call__(self, t: float) -> tuple[float, float]:
        u = (t - self.start_s) / self.rise_time_s
        if u <= 0.0:
            return self.offset_m, 0.0
        if u >= 1.0:
            return self.offset_m + self.height_m, 0.0
        return (self.offset_m + 0.5 * self.height_m * (1.0 - math.cos(math.pi * u)),
                0.5 * self.height_m * math.pi / self.rise_time_s * math.sin(math.pi * u))


def band_limited_random(rms_m: float, band_min_Hz: float, band_max_Hz: float,
                        seed: int = 0, components: int = 200, offset_m: float = 0.0) -> MultiSine:
    """A seeded, band-limited random crushing with a track-like spectrum.

    ``components`` sines at frequencies spread logarithmically over the band,
    with random phases, and amplitudes falling like ``1/f`` (a displacement
    spectral density in ``1/f^2``, the shape of track irregularities seen by a
    suspension), scaled to the requested RMS. The same seed gives the same
    signal, with an exact velocity.

    Parameters
    ----------
    rms_m : float
        Root mean square of ``z - offset``, [m].
    band_min_Hz, band_max_Hz : float
        [Hz], 0 < min < max.
    seed : int
    components : int
        Number of sines, >= 1.
    offset_m : float
        [m]

    Examples
    --------
    >>> track = band_limited_random(0.005, 0.5, 20.0, seed=3)
    >>> track(1.0) == band_limited_random(0.005, 0.5, 20.0, seed=3)(1.0)
    True
    """
    if not 0.0 < band_min_Hz < band_max_Hz < math.inf:
        raise ValueError(f'band [{band_min_Hz!r}, {band_max_Hz!r}] Hz: need 0 < min < max')
    if not (1 <= components <= 100_000 and 0.0 <= rms_m < math.inf):
        raise ValueError(f'components = {components!r}, rms_m = {rms_m!r}: expected 1 to '
                         '100000 components and a finite rms_m >= 0')
    rng = np.random.default_rng(seed)
    frequencies = np.geomspace(band_min_Hz, band_max_Hz, components)
    amplitudes = 1.0 / frequencies
    amplitudes *= rms_m / math.sqrt(0.5 * float(np.sum(amplitudes ** 2)))
    phases = rng.uniform(0.0, 2.0 * math.pi, components)
    return MultiSine(tuple(amplitudes.tolist()), tuple(frequencies.tolist()),
                     tuple(phases.tolist()), offset_m)


@dataclass(frozen=True)
class PerAirspring:
    """One signal per airspring, as one: ``(z_0, z_dot_0, z_1, z_dot_1, ...)`` [m, m/s].

    Examples
    --------
    >>> both = PerAirspring((Sine(0.02, 1.0), Sine(-0.02, 1.0)))
    >>> [round(v, 6) for v in both(0.25)]
    [0.02, 0.0, -0.02, -0.0]
    """

    signals: tuple
    #: The JointState names of the airsprings, where the signals come with theirs (a bag's).
    names: tuple = ()

    @property
    def duration_s(self) -> float:
        """The longest of the signals' durations [s]; 0 (endless) if any does not end."""
        durations = [getattr(signal, 'duration_s', 0.0) for signal in self.signals]
        return 0.0 if 0.0 in durations else max(durations)

    def __call__(self, t: float) -> tuple:
        values = []
        for signal in self.signals:
            values += signal(t)
        return tuple(values)


def per_airspring(values, name: str, count: int) -> list:
    """One value per airspring of a list option or parameter (``gains``, ``phases``,
    ``delays_s``): ``count`` values, or one for all; a ValueError naming ``name`` otherwise."""
    values = list(values)
    if len(values) not in (1, count):
        raise ValueError(f'{name}: {len(values)} values for {count} airsprings; give one, or '
                         'one per airspring')
    return values * count if len(values) == 1 else values


#: Signal kinds by name, as the excitation node's ``signal`` parameter selects them.
SIGNAL_KINDS = ('sine', 'chirp', 'step', 'multisine', 'random', 'bag')


def make_signal(kind: str, p: dict):
    """The signal ``kind`` (:data:`SIGNAL_KINDS`) from the excitation node's parameters ``p``."""
    if kind == 'sine':
        return Sine(p['amplitude_m'], p['frequency_Hz'], p['offset_m'], p['phase_rad'])
    if kind == 'chirp':
        return Chirp(p['amplitude_m'], p['start_frequency_Hz'], p['end_frequency_Hz'],
                     p['sweep_duration_s'], p['sweep'], p['offset_m'])
    if kind == 'step':
        return Step(p['step_height_m'], p['step_start_s'], p['rise_time_s'], p['offset_m'])
    if kind == 'multisine':
        return MultiSine(tuple(p['amplitudes_m']), tuple(p['frequencies_Hz']),
                         tuple(p['phases_rad']), p['offset_m'])
    if kind == 'random':
        return band_limited_random(p['rms_m'], p['band_min_Hz'], p['band_max_Hz'], p['seed'],
                                   p['components'], p['offset_m'])
    if kind == 'bag':
        if not p['bag_path']:
            raise ValueError('signal bag: set bag_path to a bag directory or .mcap file')
        if p['bag_airspring_name']:     # that entry, for every airspring
            return recorded_signal(p['bag_path'], p['bag_topic'], p['bag_airspring_name'],
                                   p['time_scale'], p['loop'])
        return recorded_airsprings(p['bag_path'], p['bag_topic'], p['airspring_names'],
                                   p['time_scale'], p['loop'])
    raise ValueError(f'signal {kind!r}: expected one of {", ".join(SIGNAL_KINDS)}')


class RecordedSignal:
    """A recorded displacement replayed as a signal: cubic Hermite between the samples.

    The recorded positions and velocities fix the interpolant (exact for
    the rate at each sample). ``time_scale`` > 1 plays faster (the rate is
    scaled with it); ``loop`` starts again after the last sample, otherwise
    the signal ends there (:attr:`duration_s`) and holds the last position.

    Parameters
    ----------
    times_s : sequence of float
        Sample times from the first, [s], increasing.
    positions_m, velocities_m_s : sequence of float
        The recorded crushing [m] and rate [m/s].
    time_scale : float
        Playback speed, > 0.
    loop : bool

    Examples
    --------
    >>> replayed = RecordedSignal([0.0, 1.0], [0.0, 1.0], [1.0, 1.0])
    >>> replayed(0.5)
    (0.5, 1.0)
    """

    def __init__(self, times_s, positions_m, velocities_m_s, time_scale: float = 1.0,
                 loop: bool = False):
        self.times = np.asarray(times_s, dtype=float)
        self.positions = np.asarray(positions_m, dtype=float)
        self.velocities = np.asarray(velocities_m_s, dtype=float)
        if len(self.times) < 2:
            raise ValueError(f'a recorded signal needs two or more samples, got {len(self.times)}')
        steps = np.diff(self.times)
        if not np.all(steps > 0.0):
            k = int(np.argmin(steps > 0.0)) + 1
            raise ValueError(f'sample {k} at {self.times[k]!r} s does not come after sample '
                             f'{k - 1} at {self.times[k - 1]!r} s: stamps must increase')
        for name, values in (('time', self.times), ('position', self.positions),
                             ('velocity', self.velocities)):
            if not np.all(np.isfinite(values)):
                k = int(np.argmin(np.isfinite(values)))
                raise ValueError(f'sample {k}: {name} {values[k]!r}: expected a finite number')
        if not 0.0 < time_scale < math.inf:
            raise ValueError(f'time_scale={time_scale!r}: must be > 0 and finite')
        self.time_scale = time_scale
        self.loop = loop
        self.recorded_duration_s = float(self.times[-1])

    @property
    def duration_s(self) -> float:
        """Playback duration [s]; 0 (endless) when looping."""
        return 0.0 if self.loop else self.recorded_duration_s / self.time_scale

    def __call__(self, t: float) -> tuple[float, float]:
        tau = t * self.time_scale
        if self.loop:
            tau %= self.recorded_duration_s
        if tau >= self.recorded_duration_s:
            return float(self.positions[-1]), 0.0
        tau = max(tau, 0.0)
        i = int(np.searchsorted(self.times, tau, side='right')) - 1
        h = self.times[i + 1] - self.times[i]
        u = (tau - self.times[i]) / h
        z0, z1 = self.positions[i], self.positions[i + 1]
        v0, v1 = self.velocities[i] * h, self.velocities[i + 1] * h
        z = ((1 + 2 * u) * (1 - u) ** 2 * z0 + u * (1 - u) ** 2 * v0
             + u * u * (3 - 2 * u) * z1 + u * u * (u - 1) * v1)
        dz_du = 6 * u * (u - 1) * (z0 - z1) + (1 - u) * (1 - 3 * u) * v0 + u * (3 * u - 2) * v1
        return float(z), float(dz_du / h * self.time_scale)


def _recorded_samples(bag, topic: str, names) -> tuple:
    """``(topic, stamps [ns], {name: (positions, velocities)})`` of a bag's JointStates;
    ``names`` None: every entry of the first message."""
    from ..interfaces import SelectionError, joint_state_sample, stamp_nanoseconds
    from ..recording import BagError
    from ..recording.reader import joint_state_topic, read_messages
    topic = joint_state_topic(bag, topic)
    times, channels = [], None
    for k, (_, _, message) in enumerate(read_messages(bag, topics=[topic])):
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        if times and stamp_ns == times[-1]:
            continue    # a sample sent again until answered (ResendUntilAnswered): the first's
        if channels is None:
            channels = {name: ([], []) for name in (list(message.name) if names is None
                                                     else names)}
        try:
            for name, (positions, velocities) in channels.items():
                z, z_dot = joint_state_sample(message, name)
                positions.append(z)
                velocities.append(z_dot)
        except SelectionError as error:
            raise BagError(f'{bag}: {topic} sample {k}: {error}') from None
        times.append(stamp_ns)
    if len(times) < 2:
        raise BagError(f'{bag}: {len(times)} samples on {topic}, need two or more')
    return topic, times, channels


def _replayed(bag, topic: str, times, positions, velocities, time_scale, loop):
    from ..recording import BagError
    try:
        return RecordedSignal([(t - times[0]) * 1e-9 for t in times], positions, velocities,
                              time_scale, loop)
    except ValueError as error:
        raise BagError(f'{bag}: {topic}: {error}') from None


def recorded_airsprings(bag, topic: str = '', airspring_names=('airspring',),
                        time_scale: float = 1.0, loop: bool = False) -> PerAirspring:
    """Every airspring of a recorded JointState replayed by name (a car's four channels).

    The airsprings ``airspring_names`` from their own entries. Where the bag
    has none of those names: every entry of the bag, by its own names (the
    excitation node's default ``['airspring']`` replays a car's bag whole), or
    its one entry for every airspring. A bag that has some of the names but
    not all is refused, naming those missing.
    """
    from ..recording import BagError
    from ..recording.reader import joint_state_topic, read_messages
    topic = joint_state_topic(bag, topic)
    first = next(iter(read_messages(bag, topics=[topic])), None)
    recorded = list(first[2].name) if first is not None else []
    wanted = list(airspring_names)
    missing = [name for name in wanted if name not in recorded]
    if missing and len(missing) < len(wanted):
        raise BagError(f'{bag}: {topic} has no entry {", ".join(map(repr, missing))} (it names '
                       f'{", ".join(map(repr, recorded))}): give airspring_names that it has, '
                       'or bag_airspring_name to replay one entry for all')
    topic, times, channels = _recorded_samples(bag, topic, wanted if not missing else None)
    signals = [_replayed(bag, topic, times, *channel, time_scale, loop)
               for channel in channels.values()]
    if missing and len(channels) == 1:                # one entry, for every airspring
        return PerAirspring(tuple(signals) * len(wanted), tuple(wanted))
    return PerAirspring(tuple(signals), tuple(channels))


def recorded_signal(bag, topic: str = '', airspring_name: str = '', time_scale: float = 1.0,
                    loop: bool = False) -> RecordedSignal:
    """The displacement of one airspring recorded in a bag (JointState samples) as a signal.

    Parameters
    ----------
    bag : path
        A bag directory or .mcap file.
    topic : str
        The JointState topic; empty: the only one in the bag.
    airspring_name : str
        The JointState entry; empty: the first.
    """
    topic, times, channels = _recorded_samples(bag, topic, [airspring_name])
    return _replayed(bag, topic, times, *channels[airspring_name], time_scale, loop)
