"""excitation_node: publishes the imposed bellow displacement at a fixed rate.

    ros2 run pneumatic_suspension excitation_node --ros-args -p signal:=chirp \\
        -p start_frequency_Hz:=0.5 -p end_frequency_Hz:=20.0 -p sweep_duration_s:=30.0

Signals (``signal``): sine (the paper's 20 mm at 1 Hz by default), chirp,
step, multisine, random (seeded, band-limited, track-like), each with its
exact velocity, and bag: a recorded displacement replayed (``bag_path``,
``bag_topic``, ``time_scale``, ``loop``), interpolated between its samples
with their recorded rates (module :mod:`pneumatic_suspension.realtime.excitation`). Finite
signals (a chirp, a step, or any with ``duration_s`` > 0) publish their last
sample and end: the node stops, and its process exits with status 0.

Sample ``k`` is the signal at ``k / rate_hz`` and is stamped so: the stamps
are a fixed grid, whatever the load, and a receiver can count a lost sample
from the gap it leaves. Two ways to send them:

* paced (default): each tick of a timer at ``rate_hz`` publishes every
  sample whose time has come, so a late tick sends the samples it owed
  (more than a second behind, the rest is skipped, counted and said);
* closed-loop (``lockstep: true``): the next sample goes out as soon as the
  model's answer to the previous one arrives on ``answer_topic``, as fast
  as the model answers: a replay through a live graph is then exact at any
  load. An answer that does not come within ``answer_timeout_s`` is counted
  as missing and the replay goes on.

With an ``answer_topic`` the node counts the answers in both ways, and its
summary says how many samples were not answered. Until the first answer,
the latest sample then goes out again (discovery may match the two ends of
a topic at different times, and what is sent in between is lost:
:class:`~pneumatic_suspension.nodes.ros_common.ResendUntilAnswered`); paced,
the clock begins at that first answer (or once it is late). An answer at a
stamp already answered (to a sample sent again), or stamped outside this
run's samples (another run's), is not counted as an answer.
"""
if __name__ == '__main__':      # python -m: a signal during the imports below ends it quietly
    from pneumatic_suspension.nodes.entry_points import quiet_start
    quiet_start()

import math
import sys
import time

from rclpy.time import Time

from ..interfaces import stamp_nanoseconds
from ..realtime.excitation import SIGNAL_KINDS, PerAirspring, make_signal, per_airspring
from .ros_common import (CONTRACT, ResendUntilAnswered, SuiteNode,
                         create_contract_publisher, create_contract_subscription,
                         declare_parameters, publish, spin_node)

#: How far behind its clock the paced excitation catches up, [s]; beyond, it skips.
MAX_CATCH_UP_S = 1.0
#: The topics a model answers on: one airspring's force, or a circuit's forces.
ANSWER_TOPICS = ('bellow_force', 'airspring_forces')
#: How often a closed-loop excitation looks for a start or a late answer, [s].
WATCH_PERIOD_S = 0.05
#: How long the excitation waits for its listeners before it says what it waits for, [s].
WAIT_NOTICE_S = 2.0

#: The longest lag of an airspring's signal [s] (a rear bogie at 1 km/h is 70 s behind).
MAX_DELAY_S = 3600.0
#: Parameters: name -> (default, description with unit[, (min, max)]).
PARAMETERS = {
    'signal': ('sine', 'signal kind: ' + ', '.join(SIGNAL_KINDS)),
    'rate_hz': (1000.0, 'publishing rate [Hz]', (0.001, 20000.0)),
    'duration_s': (0.0, 'how long to publish [s]; 0: the signal\'s own duration, or endless',
                   (0.0, 1e7)),
    'airspring_names': (['airspring'], 'JointState names: one entry per airspring (signal bag: '
                                       'each replayed from its own entry of the bag; if the bag '
                                       'has none of them, every entry of the bag by its name)'),
    'gains': ([1.0], 'per airspring, the factor on the signal (e.g. [1.0, -1.0]: left and '
                     'right in opposite phase); one value: the same for all'),
    'delays_s': ([0.0], 'per airspring, how long its signal lags the signal [s] (a rear '
                        'bogie: its distance behind the front one over the speed; a sine\'s '
                        'phase lag: delay x 2 pi f), held at the signal\'s start until then; '
                        'one value: the same for all'),
    'frame_id': ('', 'frame_id of the messages'),
    'wait_for_subscribers': (0, 'start the signal (t = 0) only once this many subscriptions '
                                'listen, so that none misses its beginning', (0, 10000)),
    'lockstep': (False, 'closed loop: publish the next sample as soon as the model has '
                        'answered the previous one on answer_topic (stamps still rate_hz '
                        'apart); false: paced by the clock at rate_hz'),
    'answer_topic': ('', 'where the model answers each sample: ' + ' or '.join(ANSWER_TOPICS)
                         + ' (a circuit); empty: not listened to, or in lockstep '
                         + ANSWER_TOPICS[0] + ' for one airspring name, ' + ANSWER_TOPICS[1]
                         + ' for several'),
    'answer_timeout_s': (5.0, 'how long an answer may take before its sample counts as '
                              'unanswered [s]', (0.001, 3600.0)),
    'amplitude_m': (0.02, 'sine and chirp semi-amplitude [m]'),
    'frequency_Hz': (1.0, 'sine frequency [Hz]'),
    'offset_m': (0.0, 'constant crushing added to every signal [m]'),
    'phase_rad': (0.0, 'sine phase [rad]'),
    'start_frequency_Hz': (0.5, 'chirp start frequency [Hz]'),
    'end_frequency_Hz': (20.0, 'chirp end frequency [Hz]'),
    'sweep_duration_s': (10.0, 'chirp duration [s]'),
    'sweep': ('linear', 'chirp sweep: linear or logarithmic'),
    'step_height_m': (0.01, 'step height [m]'),
    'step_start_s': (0.1, 'step time [s]'),
    'rise_time_s': (0.01, 'step rise time (half cosine) [s]'),
    'amplitudes_m': ([0.01, 0.005], 'multisine amplitudes [m]'),
    'frequencies_Hz': ([1.0, 5.0], 'multisine frequencies [Hz]'),
    'phases_rad': ([0.0, 0.0], 'multisine phases [rad]'),
    'rms_m': (0.005, 'random signal RMS [m]'),
    'band_min_Hz': (0.5, 'random signal lowest frequency [Hz]'),
    'band_max_Hz': (20.0, 'random signal highest frequency [Hz]'),
    'seed': (0, 'random signal seed'),
    'components': (200, 'random signal number of sines'),
    'bag_path': ('', 'signal bag: the bag directory or .mcap file to replay [path]'),
    'bag_topic': ('', 'signal bag: its JointState topic; empty: the only one'),
    'bag_airspring_name': ('', 'signal bag: one JointState entry replayed to every airspring; '
                               'empty: each airspring its own (airspring_names)'),
    'time_scale': (1.0, 'signal bag: playback speed (2.0: twice as fast)'),
    'loop': (False, 'signal bag: start again after the last sample'),
}


def _check_finite(values: dict) -> None:
    """Every number finite (the ranges are the descriptors'): a NaN must never reach a JointState."""
    for name, value in values.items():
        numbers = [value] if isinstance(value, (str, bytes)) or not hasattr(value, '__iter__') \
            else list(value)      # a double array parameter comes as an array.array
        if any(isinstance(v, float) and not math.isfinite(v) for v in numbers):
            raise ValueError(f'{name} = {value!r}: expected finite numbers')
    if not values['airspring_names']:
        raise ValueError('airspring_names: give at least one name')


def _answer_topic(values: dict, airsprings: int) -> str:
    """The topic of the model's answers, or '' (none listened to)."""
    topic = values['answer_topic']
    if not topic and values['lockstep']:
        topic = ANSWER_TOPICS[airsprings > 1]
    if topic and topic not in ANSWER_TOPICS:
        raise ValueError(f'answer_topic {topic!r}: expected ' + ' or '.join(ANSWER_TOPICS))
    return topic


class ExcitationNode(SuiteNode):
    """Publishes ``signal(k / rate_hz)`` as a JointState, paced by the clock or closed-loop."""

    #: What ``--help`` lists.
    PARAMETERS = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__('excitation', **kwargs)
        values = declare_parameters(self, PARAMETERS)
        self.refuse_undeclared()
        _check_finite(values)
        self.signal = make_signal(values['signal'], values)
        own_duration = getattr(self.signal, 'duration_s', 0.0)
        self.duration_s = values['duration_s'] or own_duration
        # A bag's airsprings come with their names; a signal's go to every airspring name.
        self._per_airspring = isinstance(self.signal, PerAirspring)
        self.names = list(self.signal.names if self._per_airspring
                          else values['airspring_names'])
        self.gains = per_airspring(values['gains'], 'gains', len(self.names))
        self.delays_s = per_airspring(values['delays_s'], 'delays_s', len(self.names))
        if not all(0.0 <= d <= MAX_DELAY_S for d in self.delays_s):
            raise ValueError(f'delays_s: {self.delays_s!r} s, expected delays in [0, '
                             f'{MAX_DELAY_S:g}] s')
        if not values['duration_s'] and own_duration:   # the last airspring's to its end
            self.duration_s = own_duration + max(self.delays_s)
        self.frame_id = values['frame_id']
        self.rate_hz = values['rate_hz']
        self.lockstep = values['lockstep']
        #: Samples published; answers received (each stamp once); answers again to a sample
        #: sent again; answers stamped outside this run's samples (another run's); samples
        #: skipped (paced, far behind its clock) or given up on (no answer in
        #: answer_timeout_s).
        self.published = self.answers = self.repeated = self.stray = 0
        self.skipped = self.timed_out = 0
        self.done = False
        self.failure = None     # why the signal had to stop, if it did (the process exits 2)
        self._publisher = create_contract_publisher(self, 'bellow_displacement')
        self._message = self._publisher.msg_type()
        self._message.name = self.names
        self.answer_topic = _answer_topic(values, len(self.names))
        # As deep as the model's input: answers are lost no more than samples are.
        self._answers = None if not self.answer_topic else create_contract_subscription(
            self, self.answer_topic, self._on_answer,
            depth=CONTRACT.topics['bellow_displacement'].qos.depth)
        self._answer_timeout_s = values['answer_timeout_s']
        self._resend = None if self._answers is None else ResendUntilAnswered(self,
                                                                              self._publisher)
        self._latest_answer_ns = None   # the stamp [ns] of the latest answer counted
        self.wait_for_subscribers = max(values['wait_for_subscribers'], int(self.lockstep))
        self._start_ns = None if self.wait_for_subscribers else self.get_clock().now().nanoseconds
        # Paced: the clock's time [ns] from which sample k is due k / rate_hz later (the
        # start, or with an answer topic the first answer).
        self._pace_ns = None
        self._next = 0                  # the index of the next sample
        self._ended = False             # the last sample is out
        self._awaiting = None           # closed-loop: the stamp [ns] of the sample unanswered
        self._sent_at = 0.0             # when the latest sample went out (monotonic) [s]
        self._created, self._waiting_said = time.monotonic(), False
        self._timer = self.create_timer(WATCH_PERIOD_S if self.lockstep else 1.0 / self.rate_hz,
                                        self._on_tick)
        self.get_logger().info(
            f'{values["signal"]} to {len(self.names)} airspring(s) at {self.rate_hz:g} Hz'
            + (f' for {self.duration_s:g} s' if self.duration_s else '')
            + (f', closed-loop on {self._answers.topic_name}' if self.lockstep else ''))

    @property
    def started(self) -> bool:
        return self._start_ns is not None

    def signal_time(self, stamp) -> float:
        """The signal time [s] of a published sample's stamp (``builtin_interfaces/Time``)."""
        return (stamp.sec * 1_000_000_000 + stamp.nanosec - self._start_ns) * 1e-9

    def elapsed_s(self) -> float:
        """Signal time sent so far [s] (closed-loop), or of the clock since the pacing began
        (paced); 0 before."""
        if self.lockstep:
            return self._next / self.rate_hz if self.started else 0.0
        if self._pace_ns is None:
            return 0.0
        return (self.get_clock().now().nanoseconds - self._pace_ns) * 1e-9

    @property
    def resent(self) -> int:
        """Samples sent again while the first answer was awaited."""
        return self._resend.resent if self._resend is not None else 0

    @property
    def unanswered(self) -> int:
        """Samples published that no answer came for (with an answer topic; a model in timer
        mode answers more often than it is sent samples: none unanswered then)."""
        return max(self.published - self.answers, 0) if self._answers is not None else 0

    # -- the start ---------------------------------------------------------------------
    def _say_what_it_waits_for(self):
        """Once, after :data:`WAIT_NOTICE_S` of waiting to start: for what."""
        if self._waiting_said or time.monotonic() - self._created < WAIT_NOTICE_S:
            return
        self._waiting_said = True
        wanted = [f'{self.wait_for_subscribers} subscriptions on {self._publisher.topic_name} '
                  f'(now {self._publisher.get_subscription_count()})']
        if self.lockstep:
            wanted.append(f'the model\'s answers on {self._answers.topic_name} (publishers '
                          f'now {self._answers.get_publisher_count()})')
        self.get_logger().info('waiting to start for ' + ' and '.join(wanted))

    def _ready(self) -> bool:
        """Whether the listeners are there: the subscriptions asked for, and in closed loop
        the model's answers matched (its first answer must not be lost to discovery)."""
        if self._publisher.get_subscription_count() < self.wait_for_subscribers:
            return False
        return not self.lockstep or self._answers.get_publisher_count() > 0

    def _on_tick(self):
        if self._start_ns is None:
            if not self._ready():
                self._say_what_it_waits_for()
                return
            self._start_ns = self.get_clock().now().nanoseconds
        if self._next == 0:
            self._publish_first()
        elif self._ended:
            self._finish_when_answered()
        elif self.lockstep:
            self._give_up_on_a_late_answer()
        elif self._pace_ns is None:
            self._wait_for_the_first_answer()
        else:
            self._publish_due()
        if self._resend is not None:
            self._resend.watch()

    def _publish_first(self):
        """Sample 0; paced without answers, the clock starts with it (else at its answer)."""
        self._publish_next()
        if not self.lockstep and self._answers is None:
            self._pace_ns = self._start_ns

    def _wait_for_the_first_answer(self):
        """Paced: the clock starts at the first answer, or without it once it is late."""
        if self._late():
            self.timed_out += 1
            self.get_logger().warning(
                f'no answer on {self._answers.topic_name} within {self._answer_timeout_s:g} s '
                'to the first sample: pacing without it (is a model answering there?)')
            self._start_pacing()

    def _start_pacing(self):
        """Paced with an answer topic: the clock begins once sample 0 is answered (or late)."""
        self._resend.stop()
        # Sample 1 is due one period from now: the stamps lag the clock by the wait.
        self._pace_ns = self.get_clock().now().nanoseconds

    # -- paced ----------------------------------------------------------------------------
    def _publish_due(self):
        """Every sample whose time has come; more than MAX_CATCH_UP_S behind, skip to now."""
        due = int((self.get_clock().now().nanoseconds - self._pace_ns) * self.rate_hz // 1e9)
        behind = due - self._next
        if behind > MAX_CATCH_UP_S * self.rate_hz:
            self.skipped += behind
            self._next = due
            self.get_logger().warning(
                f'{behind / self.rate_hz:.3g} s behind the clock: skipped {behind} samples '
                f'({self.skipped} so far); the machine is too loaded for {self.rate_hz:g} Hz, '
                'or replay closed-loop (lockstep)')
        while self._next <= due and not self._ended:
            self._publish_next()

    # -- closed-loop ----------------------------------------------------------------------
    def _on_answer(self, message):
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        half_period_ns = 500e6 / self.rate_hz
        if self._start_ns is None or not (self._start_ns - half_period_ns <= stamp_ns
                                          <= self._latest_sent_ns() + half_period_ns):
            self.stray += 1             # outside this run's samples' stamps: another run's
            return
        if self._latest_answer_ns is not None and stamp_ns <= self._latest_answer_ns:
            self.repeated += 1          # the answer again to a sample sent again
            return
        self._latest_answer_ns = stamp_ns
        self.answers += 1
        if not self._resend.answered:
            if self.lockstep:
                self._resend.stop()
            else:
                self._start_pacing()
        # The model stamps its answer with the sample's stamp (to the nanosecond's rounding).
        if self._awaiting is not None and stamp_ns >= self._awaiting - half_period_ns:
            self._awaiting = None
            if not self._ended:
                self._publish_next()
        if self._ended and not self.done:
            self._finish_when_answered()

    def _latest_sent_ns(self) -> float:
        """Closed-loop: the stamp [ns] of the latest sample sent; paced: no bound (a model in
        timer mode answers at its own clock, ahead of the samples)."""
        if not self.lockstep:
            return math.inf
        return self._start_ns + round(max(self._next - 1, 0) / self.rate_hz * 1e9)

    def _give_up_on_a_late_answer(self):
        if self._awaiting is not None and self._late():
            # No answer even to what was sent again: the model refuses it, or is not there;
            # resending more would only add refusals.
            self._resend.stop()
            self.timed_out += 1
            self.get_logger().warning(
                f'no answer on {self._answers.topic_name} within {self._answer_timeout_s:g} s '
                f'to the sample at {(self._next - 1) / self.rate_hz:.6f} s ({self.timed_out} so '
                'far): going on with the next (a refused sample has no answer)')
            self._publish_next()

    def _late(self) -> bool:
        """Whether the latest sample went out longer than ``answer_timeout_s`` ago."""
        return time.monotonic() - self._sent_at > self._answer_timeout_s

    def _finish_when_answered(self):
        """After the last sample: done when its answer came (closed-loop) or every answer did
        (paced), or when the last is late."""
        answered = self.unanswered <= 0 or (self.lockstep and self._awaiting is None)
        if self._answers is None or answered or self._late():
            self.done = True
            self._timer.cancel()
            if self.unanswered > 0:
                self.get_logger().warning(f'{self.unanswered} of {self.published} samples '
                                          f'unanswered on {self._answers.topic_name}')

    # -- a sample -------------------------------------------------------------------------
    def _publish_next(self):
        """Publish sample ``k`` (the signal at ``k / rate_hz``, stamped so), or the signal's end."""
        t = self._next / self.rate_hz
        if self.duration_s and t >= self.duration_s:
            t = self.duration_s         # the last sample: the signal at its end
            self._ended = True
        stamp_ns = self._start_ns + int(round(t * 1e9))
        positions, velocities = self._motion(t)
        if not all(map(math.isfinite, positions + velocities)):
            # Finite parameters can still overflow (1e308 m at 10 Hz): stop, never publish it.
            self.failure = (f'the signal gave crushings {positions} m, rates {velocities} m/s '
                            f'at {t:g} s (times the gains): not finite; check its amplitude, '
                            'frequency, offset and gains')
            self.done = self._ended = True
            self._timer.cancel()
            return
        message = self._message
        message.header.stamp = Time(nanoseconds=stamp_ns).to_msg()
        message.header.frame_id = self.frame_id
        message.position, message.velocity = positions, velocities
        publish(self, self._publisher, message)
        if self._resend is not None:
            self._resend.sent(message)
        self.published += 1
        self._next += 1
        self._sent_at = time.monotonic()
        if self.lockstep:
            self._awaiting = stamp_ns
        if self._ended:
            self.get_logger().info(f'signal ended after {t:g} s')
            self._finish_when_answered()

    def _motion(self, t: float) -> tuple:
        """``(positions, velocities)`` of every airspring at signal time ``t`` [s], gains
        applied."""
        crushings, rates = [], []
        at = {}                          # the signal at each airspring's own time
        for k, delay in enumerate(self.delays_s):
            own = t - delay
            if own not in at:
                at[own] = self.signal(max(own, 0.0))
            values = at[own]
            pair = values[2 * k:2 * k + 2] if self._per_airspring else values[:2]
            crushings.append(pair[0])
            rates.append(pair[1] if own >= 0.0 else 0.0)   # held at the start until then
        return ([g * z for g, z in zip(self.gains, crushings)],
                [g * z_dot for g, z_dot in zip(self.gains, rates)])

    def summary(self) -> str:
        parts = [f'{self.published} samples published']
        if self._answers is not None:
            parts.append(f'{self.answers} answered, {self.unanswered} unanswered')
            if self.resent:
                parts.append(f'{self.resent} sent again before the first answer')
            if self.repeated:
                parts.append(f'{self.repeated} answers again to a sample ignored')
            if self.stray:
                parts.append(f'{self.stray} answers stamped outside this run ignored')
        if self.skipped:
            parts.append(f'{self.skipped} skipped (behind the clock)')
        return ', '.join(parts)


def main(args=None):
    return spin_node(ExcitationNode, args)


if __name__ == '__main__':
    sys.exit(main())
