"""Driving a model from timestamped displacement samples: the pneumatic-model node without ROS.

A sample gives the crushing and its rate of every airspring the model has
(one for the paper's models, several for a circuit), as arrays; scalars are
accepted for one airspring.

Two ways to follow the samples, as the node offers them:

* **timer mode** (:meth:`RealTimeModel.set_input` then
  :meth:`~RealTimeModel.advance_to`): the node's timer asks to reach the
  clock's time; the integrator takes as many whole fixed steps as fit, so no
  simulated time is lost when a tick comes late, and counts the ticks that
  needed more than one step (overruns). Each step runs from the motion the
  previous one ended with to the latest sample's prediction at the step's
  end (:meth:`~RealTimeModel.prediction`: extrapolated to second order,
  by its rate and the acceleration since the sample before, for at most
  the hold horizon, then held). The motion is thus continuous across
  samples, and its volume and its rate agree to third order: a new sample
  never makes the bellow's volume move without the ``p dV`` work of that
  move. (A first-order hold restarted at each sample did: the volume jumped
  at every sample, the work missed it, and a long 10 Hz run settled 29 K
  hotter than in lockstep; now within 0.5 K, ``test_realtime.py``.)
* **lockstep** (:meth:`~RealTimeModel.lockstep`): each sample advances the
  model exactly to its stamp, the motion interpolated (cubic Hermite) between
  the previous sample and this one, in equal steps no longer than the fixed
  step. The outputs depend on the samples only, never on the wall clock.
  The first sample puts the model at rest at its stamp and position. Across
  a gap more than twice as long as the interval before it (a hole in the
  data, not the sampling's rhythm) the recorded rates say little of the
  motion between: the interpolation is made monotone there
  (Fritsch-Carlson), so it never overshoots the two samples.

Both refuse what they cannot use and keep the last good state: a sample
that is not finite or whose crushing is outside the model's range
(:attr:`~pneumatic_suspension.physics.model.Model.crushing_ranges`), a stamp
that goes backwards, or one more than ``max_sample_gap_s`` ahead (the
latest stamp again is a sample sent again: ignored, and counted).
One stray stamp is thus ignored; but :data:`RESYNC_SAMPLES` refused samples
in a row that agree among themselves are a new timeline (a co-simulation
restarted, a paused recording replayed), and the model restarts at rest on
it rather than refuse everything after. A clock that jumps in timer mode
does the same. The predicted and interpolated motion is clamped to the
range. A step that fails even in substeps
(:class:`~.physics.steppers.StepError`) leaves the state as it was and is
counted; outputs are checked before they are given out
(:meth:`RealTimeModel.checked_outputs`).
"""
from collections import Counter, deque
import math
from statistics import median_low
from typing import Optional

import numpy as np

from ..physics.model import Model
from ..physics.numerics.steppers import FixedStepStepper, interpolate_inputs

#: The fastest crushing a sample may ask for [m/s]. A car's airspring moves well below
#: 1 m/s in service (the paper's 20 mm at 10 Hz is 1.26 m/s); a rate beyond this is a mistake
#: of units or of the sender, and would make every step fail (1e9 m/s did, measured).
MAX_CRUSHING_RATE_M_S = 50.0

#: Refused samples in a row, each after the one before within ``max_sample_gap_s``,
#: that make a new timeline: the model restarts at rest on the last.
RESYNC_SAMPLES = 3


#: An interval between two samples' stamps longer than this many times the stream's own
#: (the median of its last :data:`STREAM_INTERVALS`) is a gap: samples are missing.
GAP_FACTOR = 1.5
STREAM_INTERVALS = 16


class GapCounter:
    """Samples missing from a stream, counted from the gaps between the stamps that arrive.

    A stream at a fixed rate (the excitation node's, a co-simulation
    master's) has stamps a fixed interval apart; a sample lost on the way
    leaves an interval of two. The stream's interval is the median of its
    last :data:`STREAM_INTERVALS` (so one gap does not move it); an interval
    over :data:`GAP_FACTOR` times that misses ``round(interval / usual) - 1``
    samples (at least one). Stamps that do not move forwards are no
    interval (a repeated stamp, or a stray one counted where it is refused); an
    interval over ``longest_s`` is a jump to another timeline, not a gap.

    Examples
    --------
    >>> gaps = GapCounter()
    >>> [gaps.observe(k * 1e-3) for k in (0, 1, 2, 3, 4, 7, 8)]
    [0, 0, 0, 0, 0, 2, 0]
    >>> gaps.missing
    2
    >>> print(gaps.last_gap)
    2 samples missing before the one at 0.007000 s: 0.003 s after the one before, in a stream of 0.001 s
    """

    def __init__(self):
        #: Samples missing so far, and the latest gap in a sentence.
        self.missing = 0
        self.last_gap: Optional[str] = None
        self.restart()

    def restart(self) -> None:
        """A new timeline: its stamps are not compared with the old one's."""
        self._latest = None
        self._intervals = deque(maxlen=STREAM_INTERVALS)

    def observe(self, t: float, longest_s: float = math.inf) -> int:
        """The stamp ``t`` [s] of a sample that arrived; returns the samples missing before it."""
        latest = self._latest
        if not math.isfinite(t) or (latest is not None and t <= latest):
            return 0
        if latest is not None and t - latest > longest_s:
            self.restart()
        latest, self._latest = self._latest, t
        if latest is None:
            return 0
        interval = t - latest
        missing = 0
        if len(self._intervals) >= 3:
            usual = median_low(self._intervals)
            if interval > GAP_FACTOR * usual:
                missing = max(round(interval / usual) - 1, 1)
                self.missing += missing
                self.last_gap = (f'{missing} samples missing before the one at {t:.6f} s: '
                                 f'{interval:.6g} s after the one before, in a stream of '
                                 f'{usual:.6g} s')
        self._intervals.append(interval)
        return missing


def monotone_rates(z0, v0, z1, v1, span: float) -> tuple:
    """End rates [m/s] that keep the cubic Hermite from ``z0`` to ``z1`` monotone (Fritsch-Carlson).

    A rate against the secant's direction becomes 0; rates too steep for the
    secant are scaled down together until ``alpha^2 + beta^2 <= 9``. Arrays
    (one entry per airspring) or scalars.

    Examples
    --------
    1 m/s at both ends of a 10 mm rise over a 0.3 s gap, and of a drop:

    >>> rates = np.array([1.0, -1.0])
    >>> monotone_rates(np.zeros(2), rates, np.array([0.01, -0.01]), rates, 0.3)
    (array([ 0.07071068, -0.07071068]), array([ 0.07071068, -0.07071068]))
    """
    secant = (np.asarray(z1, dtype=float) - z0) / span
    moving = secant != 0.0
    safe = np.where(moving, secant, 1.0)
    alpha = np.where(moving, np.maximum(v0 / safe, 0.0), 0.0)
    beta = np.where(moving, np.maximum(v1 / safe, 0.0), 0.0)
    scale = np.minimum(1.0, 3.0 / np.maximum(np.hypot(alpha, beta), 1e-300))
    return alpha * scale * secant, beta * scale * secant


def interleaved(z, z_dot) -> np.ndarray:
    """The model's input vector ``(z_0, z_dot_0, z_1, z_dot_1, ...)`` of crushings and rates."""
    inputs = np.empty(2 * len(z))
    inputs[0::2], inputs[1::2] = z, z_dot
    return inputs


class RealTimeModel:
    """A model of one airspring or a circuit of several, its fixed-step stepper, the latest sample.

    Parameters
    ----------
    model : Model
    step_s : float
        Fixed integration step, [s] (the node's 1/rate).
    t0 : float
        Time of the initial rest state, [s].
    hold_horizon_s : float
        How long after its stamp a sample is extrapolated (timer mode), [s],
        at least one and a half sample intervals.
    max_sample_gap_s : float
        How far ahead of the model's time a sample's stamp may be, [s]: a
        lockstep sample further ahead would take that long to integrate in
        one callback. Also the largest clock jump the timer mode integrates.

    Attributes
    ----------
    rejected : collections.Counter
        Refused samples by reason (``'invalid'``, ``'stale'``, ``'too far ahead'``).
    repeated : int
        Samples at the latest sample's stamp again (a sender's sample sent again
        until answered): ignored, the first sample there stands.
    resynchronised : int
        Restarts at rest on a new timeline (samples or clock).
    last_problem : str or None
        The latest refusal or failure, in a sentence.
    failed_steps : int
        Steps that failed even in substeps; the state was kept.
    samples : int
        Samples accepted.
    gaps : GapCounter
        Samples that never arrived, from the gaps in the stamps of those that did.

    The counters run on across restarts (``reset``, a new model).
    """

    def __init__(self, model: Model, step_s: float, t0: float = 0.0,
                 hold_horizon_s: float = 0.02, max_sample_gap_s: float = 1.0):
        if not step_s > 0.0:
            raise ValueError(f'step_s={step_s!r}: must be > 0')
        self.step_s = step_s
        self.hold_horizon_s = hold_horizon_s
        self.max_sample_gap_s = max_sample_gap_s
        self.overruns = self.failed_steps = self.samples = self.resynchronised = 0
        self.repeated = 0
        self.rejected = Counter()
        self.gaps = GapCounter()
        self.last_problem: Optional[str] = None
        self._finished_steps = self._finished_substeps = 0    # of steppers replaced
        self.stepper = None
        self.use_ranges(model)
        self.restart(t0)
        self.started = False   # no sample yet

    @property
    def t(self) -> float:
        """Simulation time of the state, [s]."""
        return self.stepper.t

    @property
    def steps(self) -> int:
        return self._finished_steps + self.stepper.steps

    @property
    def substepped(self) -> int:
        """Steps that needed substeps to stay physical."""
        return self._finished_substeps + self.stepper.substepped

    def use_ranges(self, model: Model) -> None:
        """Take ``model`` and its airsprings' crushing ranges (no new state)."""
        self.model = model
        self.airsprings = model.input_size // 2
        ranges = np.array(model.crushing_ranges, dtype=float).reshape(self.airsprings, 2)
        self._low, self._high = ranges[:, 0], ranges[:, 1]

    def use_model(self, model: Model, keep_state: bool = False) -> None:
        """Another model (new parameters), at rest at the state's time and the bellows' places,
        or, with ``keep_state``, from the current state (a model of the same states).

        A model not started yet (no sample, no tick) stays so.
        """
        if keep_state:
            self.use_ranges(model)
            self._finished_steps, self._finished_substeps = self.steps, self.substepped
            self.stepper = FixedStepStepper(model, self.stepper.x.copy(), t0=self.t)
            return
        started = self.started
        self.use_ranges(model)
        self.restart(self.t, *self.motion())
        self.started = started

    def _pair(self, z, z_dot) -> tuple:
        """``(z, z_dot)`` as arrays of one entry per airspring (a scalar applies to all)."""
        shape = (self.airsprings,)
        z, z_dot = np.array(z, dtype=float), np.array(z_dot, dtype=float)   # copies
        if z.shape != shape:
            z = np.broadcast_to(z, shape).copy()
        if z_dot.shape != shape:
            z_dot = np.broadcast_to(z_dot, shape).copy()
        return z, z_dot

    def restart(self, t: float, z=0.0, z_dot=0.0) -> None:
        """Rest state at time ``t`` [s] with the bellows at ``z`` [m]."""
        if self.stepper is not None:
            self._finished_steps, self._finished_substeps = self.steps, self.substepped
        z, z_dot = self._pair(z, z_dot)
        self._motion = interleaved(z, z_dot)
        self.stepper = FixedStepStepper(self.model, self.model.initial_state(self._motion),
                                        t0=t)
        self._sample = (t, z, z_dot)
        self._interval = math.inf          # between the latest two samples, [s]
        self._acceleration = np.zeros(self.airsprings)
        self._from_sample = False          # _sample is a rest state, not a sample
        self._timeline = []                # refused samples that may be a new timeline
        self.started = True

    def snapshot(self) -> dict:
        """What :meth:`restore` needs to take the model back to this instant: the state, its
        time and motion, the latest sample (a co-simulation master that iterates a step,
        FMI's GetFMUstate). The counters are not part of it."""
        t, z, z_dot = self._sample
        return {'x': self.stepper.x.copy(), 't': self.stepper.t, 'motion': self._motion.copy(),
                'sample_t': t, 'sample_z': np.array(z), 'sample_z_dot': np.array(z_dot),
                'interval': self._interval, 'acceleration': self._acceleration.copy(),
                'from_sample': self._from_sample, 'timeline': list(self._timeline),
                'started': self.started}

    def restore(self, snapshot: dict) -> None:
        """Back to a :meth:`snapshot` of this model (the same states)."""
        self.stepper.x = np.array(snapshot['x'], dtype=float)
        self.stepper.t = snapshot['t']
        self._motion = np.array(snapshot['motion'], dtype=float)
        self._sample = (snapshot['sample_t'], np.array(snapshot['sample_z'], dtype=float),
                        np.array(snapshot['sample_z_dot'], dtype=float))
        self._interval = snapshot['interval']
        self._acceleration = np.array(snapshot['acceleration'], dtype=float)
        self._from_sample = snapshot['from_sample']
        self._timeline = list(snapshot['timeline'])
        self.started = snapshot['started']

    def motion(self) -> tuple:
        """``(z, z_dot)`` [m, m/s] at the state's time, arrays: what the state was integrated with."""
        return self._motion[0::2].copy(), self._motion[1::2].copy()

    @property
    def inputs(self) -> np.ndarray:
        """The model's input vector at the state's time (:func:`interleaved` motion)."""
        return self._motion.copy()

    # -- samples -------------------------------------------------------------
    def _refusal(self, t: float, z, z_dot, lockstep: bool) -> Optional[tuple]:
        """``(reason, sentence)`` if the sample ``(t, z, z_dot)`` cannot be used, else None."""
        problem = self.model.input_problem(interleaved(z, z_dot), MAX_CRUSHING_RATE_M_S)
        if problem is not None:
            return 'invalid', f'sample at {t:.6f} s: {problem}'
        if not math.isfinite(t):
            return 'invalid', f'sample stamp {t!r}: expected a finite time'
        if not self.started or not (lockstep or self._from_sample):
            return None                    # the first sample, or the first after a rest start
        latest = self.t if lockstep else self._sample[0]
        if t < latest:
            return 'stale', (f'sample at {t:.6f} s comes after one at {latest:.6f} s: stamps '
                             'must increase')
        if t - self.t > self.max_sample_gap_s:
            return 'too far ahead', (
                f'sample at {t:.6f} s is {t - self.t:.6g} s ahead of the model ({self.t:.6f} s), '
                f'beyond max_sample_gap_s = {self.max_sample_gap_s:g} s'
                + ('' if lockstep else ': do the samples and this clock agree (use_sim_time)?'))
        return None

    def refuse(self, reason: str, sentence: str) -> str:
        """Count a sample refused for ``reason`` (also one the caller could not read); returns
        ``sentence``, kept as the latest problem."""
        self.rejected[reason] += 1
        self.last_problem = sentence
        return sentence

    def _resynchronise(self, t: float, z: float, z_dot: float, why: str) -> None:
        """Restart at rest on a new timeline at ``t`` [s]; counted and said."""
        self.resynchronised += 1
        self.last_problem = f'{why}: restarted at rest at {t:.6f} s'
        self.restart(t, z, z_dot)
        self.gaps.restart()
        self.gaps.observe(t)

    def _on_new_timeline(self, t: float) -> bool:
        """Whether a sample refused for its stamp completes RESYNC_SAMPLES on a new timeline."""
        timeline = self._timeline
        if timeline and t == timeline[-1]:
            return False        # a refused sample sent again: still one sample of it
        if timeline and not 0.0 < t - timeline[-1] <= self.max_sample_gap_s:
            timeline.clear()
        timeline.append(t)
        return len(timeline) >= RESYNC_SAMPLES

    def set_input(self, t: float, z, z_dot) -> Optional[str]:
        """The latest displacement sample: stamp [s], crushings [m], rates [m/s].

        Returns why it was refused, or None. The first sample, if it comes
        before any tick, puts the model at rest at its stamp and position.
        """
        z, z_dot = self._pair(z, z_dot)
        self.gaps.observe(t, self.max_sample_gap_s)
        refusal = self._refusal(t, z, z_dot, lockstep=False)
        if refusal is not None:
            return self.refuse(*refusal)
        if self._repeats_latest(t):
            return None
        self.samples += 1
        if not self.started:
            self.restart(t, z, z_dot)
        else:
            t_previous, _, z_dot_previous = self._sample
            self._interval = t - t_previous if self._from_sample else math.inf
            recent = self._interval <= self.hold_horizon_s
            self._acceleration = ((z_dot - z_dot_previous) / self._interval if recent
                                  else np.zeros(self.airsprings))
            self._sample = (t, z, z_dot)
        self._from_sample = True
        return None

    def _repeats_latest(self, t: float) -> bool:
        """Whether ``t`` is the latest sample's stamp again, counted in :attr:`repeated`: a
        sender's sample sent again until answered (nodes.ros_common.ResendUntilAnswered). The
        first sample there stands: the outputs at its stamp, and the interval to the next."""
        if self._from_sample and t == self._sample[0]:
            self.repeated += 1
            return True
        return False

    def _clamped(self, z, z_dot) -> tuple:
        """``(z, z_dot)`` inside the model's crushing ranges: at a limit, at rest."""
        outside = (z < self._low) | (z > self._high)
        return np.clip(z, self._low, self._high), np.where(outside, 0.0, z_dot)

    @property
    def horizon_s(self) -> float:
        """How long the latest sample is extrapolated: ``hold_horizon_s``, or 1.5 sample intervals."""
        interval = self._interval if math.isfinite(self._interval) else 0.0
        return max(self.hold_horizon_s, 1.5 * interval)

    def prediction(self, t: float) -> tuple:
        """``(z, z_dot)`` arrays at ``t`` [s] by the hold of the latest sample, inside the range.

        ``z + z_dot tau + a tau^2 / 2`` for ``tau = t - t_s`` up to the hold
        horizon (:attr:`horizon_s`), held beyond; ``a`` is the change of rate
        since the previous sample, if that came within ``hold_horizon_s``.
        """
        t_s, z, z_dot = self._sample
        a, horizon = self._acceleration, self.horizon_s
        tau = min(max(t - t_s, 0.0), horizon)
        position = z + (z_dot + 0.5 * a * tau) * tau
        if t - t_s > horizon:
            return self._clamped(position, np.zeros(self.airsprings))
        return self._clamped(position, z_dot + a * tau)

    @property
    def latest_sample_s(self) -> float:
        """The stamp of the latest accepted sample, [s]."""
        return self._sample[0]

    @property
    def holding(self) -> bool:
        """Whether samples came and stopped: the latest is older than the hold horizon."""
        return self._from_sample and self.t - self._sample[0] > self.horizon_s

    # -- integration ---------------------------------------------------------
    def _step(self, h: float, begin: np.ndarray, end: np.ndarray) -> None:
        """One step of ``h`` [s]; a step that fails keeps the state and the time moves on."""
        try:
            self.stepper.advance(h, begin, end)
        except ArithmeticError as error:    # StepError, or a division by zero in a kernel
            self.failed_steps += 1
            self.last_problem = str(error)
            self.stepper.t += h
        self._motion = end

    def advance_to(self, t: float, after_each_step=None) -> int:
        """Whole steps up to ``t`` [s] (timer mode); returns how many were taken.

        ``after_each_step()`` is called after each (a node publishes every
        step's state, however many a late tick takes). A clock that jumps
        back, or ahead by more than ``max_sample_gap_s``, restarts the model
        at rest at ``t`` instead (counted in :attr:`resynchronised`): no tick
        integrates for hours.
        """
        span = t - self.t
        if span < -self.step_s or span > self.max_sample_gap_s:
            self._resynchronise(t, *self.motion(), why=f'the clock jumped {span:.6g} s')
            return 0
        n = int(math.floor(span / self.step_s + 1e-9))
        for _ in range(n):
            end = interleaved(*self.prediction(self.t + self.step_s))
            self._step(self.step_s, self._motion, end)
            if after_each_step is not None:
                after_each_step()
        if n > 1:
            self.overruns += 1
        return n

    def lockstep(self, t: float, z, z_dot, trust_rates: bool = False) -> Optional[str]:
        """Advance exactly to the sample's stamp ``t`` [s]; returns why it was refused, or None.

        A sample stamped at the model's time is accepted and changes nothing:
        the outputs at that stamp are those of the first sample there (and
        the latest sample's stamp again is a repeat, :attr:`repeated`). A
        sample refused for its stamp that makes the RESYNC_SAMPLES-th in a
        row of a new timeline restarts the model at rest on it, and is
        accepted. ``trust_rates``: the rates are the motion's own, whatever the
        sample's interval (an FMI master's variable step); by default a span
        over twice the last interval is a hole in the data, crossed with
        monotone rates.
        """
        z, z_dot = self._pair(z, z_dot)
        self.gaps.observe(t, self.max_sample_gap_s)
        refusal = self._refusal(t, z, z_dot, lockstep=True)
        if refusal is not None:
            if refusal[0] == 'invalid' or not self._on_new_timeline(t):
                return self.refuse(*refusal)
            self._resynchronise(t, z, z_dot, f'{RESYNC_SAMPLES} samples in a row on another '
                                             f'timeline than the model\'s {self.t:.6f} s')
        self._timeline.clear()
        if self._repeats_latest(t):
            return None
        self.samples += 1
        if not self.started:
            self.restart(t, z, z_dot)
        span = t - self.t
        if span > 0.0:
            self._interpolate_to(t, z, z_dot, span, trust_rates)
        if self._from_sample:
            self._interval = t - self._sample[0]
        self._sample, self._from_sample = (t, z, z_dot), True
        return None

    def _interpolate_to(self, t: float, z, z_dot, span: float,
                        trust_rates: bool = False) -> None:
        """Steps over ``span`` [s] to the sample ``(t, z, z_dot)``, cubic Hermite (monotone
        across a hole in the data, unless the rates are trusted), landing on ``t`` exactly."""
        (z0, v0), v1 = self.motion(), z_dot
        if not trust_rates and span > 2.0 * self._interval:   # rates say little across a hole
            v0, v1 = monotone_rates(z0, v0, z, v1, span)
        previous, current = interleaved(z0, v0), interleaved(z, v1)
        self._motion = previous
        n = max(int(math.ceil(span / self.step_s - 1e-9)), 1)
        h = span / n
        start_time = self.t
        for k in range(1, n + 1):
            if k == n:
                end = current
            else:
                between = interpolate_inputs(previous, current, span, k * h)
                end = interleaved(*self._clamped(between[0::2], between[1::2]))
            self._step(h, self._motion, end)
        # Land on the stamp exactly, free of the round-off of n additions.
        self.stepper.t = start_time + span

    def outputs(self) -> dict:
        """The model's outputs at the state's time, for the motion it was integrated with."""
        return self.model.outputs(self.t, self.stepper.x, self._motion)

    def checked_outputs(self) -> tuple:
        """``(outputs, None)``, or ``(None, why)`` if any output is not finite and physical."""
        try:
            values = self.outputs()
            problem = self.model.output_problem(values)
        except (ValueError, ArithmeticError) as error:   # a math domain error, an overflow
            problem = f'outputs not computed: {error}'
        if problem is not None:
            self.last_problem = f'at {self.t:.6f} s: {problem}'
            return None, self.last_problem
        return values, None
