"""recorder_node: records topics, raw, into a rosbag2-compatible MCAP bag directory.

    ros2 run pneumatic_suspension recorder_node --ros-args -p bag:=run1 \\
        -p topic_regex:='/car1/.*' -p split_duration_s:=60.0

Topics by name (``topics``, relative names resolved in the node's namespace;
default: the suite's own topics) or by regular expression (``topic_regex``),
discovered as they appear. Messages go to the file as received, without
deserialisation (:mod:`pneumatic_suspension.recording`). Services ``~/pause``,
``~/resume``, ``~/split``; Ctrl-C or SIGTERM closes a valid bag and prints
what was recorded. A chunk reaches the disk at least every half second, so
``kill -9`` loses at most that; ``pneumatic-suspension reindex BAG`` then
makes a bag of the rest. A full disk stops the recording with one message.
"""
if __name__ == '__main__':      # python -m: a signal during the imports below ends it quietly
    from pneumatic_suspension.nodes.entry_points import quiet_start
    quiet_start()

from datetime import datetime
from pathlib import Path
import re
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..interfaces import import_type
from ..recording import BagError
from ..recording.writer import BagWriter, qos_profile
from .ros_common import (CONTRACT, HEARS_KEY, RECEIVED_KEY, SuiteNode,
                         create_contract_publisher, declare_parameters, publish, spin_node)

#: How often the recorder reports on /diagnostics what it hears [s] (and at once on a change).
STATUS_PERIOD_S = 1.0

PARAMETERS = {
    'bag': ('', 'bag directory to create [path]; empty: rosbag2_<date>_<time>'),
    'topics': (CONTRACT.signal_topics(), 'topics to record (relative names resolve in the node '
                                         'namespace); ignored if topic_regex is set'),
    'topic_regex': ('', 'record every topic whose full name matches this regular expression'),
    'split_size_bytes': (0, 'start a new file after this many message bytes; 0: never',
                         (0, 2**62)),
    'split_duration_s': (0.0, 'start a new file after this long [s]; 0: never', (0.0, 1e9)),
    'compression': ('zstd', 'chunk compression: zstd, lz4 or none'),
    'discovery_period_s': (0.1, 'how often to look for new topics, and write out a waiting '
                                'chunk [s]', (0.001, 60.0)),
    'queue_depth': (10000, 'messages each subscription may hold before the oldest is dropped',
                    (1, 10**7)),
}

def _duration(duration) -> dict:
    nanoseconds = duration.nanoseconds
    return {'sec': nanoseconds // 10**9, 'nsec': nanoseconds % 10**9}


def offered_profile(qos) -> dict:
    """An rclpy QoSProfile as rosbag2 writes an offered profile."""
    return qos_profile(
        history=qos.history.name.lower(), depth=qos.depth,
        # rclpy's names are rosbag2's, upper case (RELIABLE, TRANSIENT_LOCAL). Never key one
        # table by both kinds: they are IntEnums, RELIABLE == TRANSIENT_LOCAL == 1.
        reliability=qos.reliability.name.lower(), durability=qos.durability.name.lower(),
        deadline=_duration(qos.deadline), lifespan=_duration(qos.lifespan),
        liveliness=qos.liveliness.name.lower(),
        liveliness_lease_duration=_duration(qos.liveliness_lease_duration),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions)


def request_for(offers, depth: int) -> QoSProfile:
    """The subscription QoS that connects to every offer (rosbag2's adaptation)."""
    reliable = offers and all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = offers and all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable or not offers
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _topic_pattern(text: str):
    """The compiled ``topic_regex``, or None if empty."""
    if not text:
        return None
    try:
        return re.compile(text)
    except re.error as error:
        raise ValueError(f'topic_regex {text!r}: not a regular expression ({error})') from None


class RecorderNode(SuiteNode):
    """Subscribes raw to the chosen topics and writes every message to a bag."""

    #: What ``--help`` lists.
    PARAMETERS = PARAMETERS

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        value = declare_parameters(self, PARAMETERS)
        self.refuse_undeclared()
        self._regex = _topic_pattern(value['topic_regex'])
        self._wanted = set() if self._regex else self._resolved(value['topics'])
        directory = value['bag'] or datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        self.bag = BagWriter(directory, value['split_size_bytes'], value['split_duration_s'],
                             value['compression'])
        self.get_logger().info(f'recording to {self.bag.directory}' + ('' if value['bag'] else (
            f' in {Path.cwd()} (no bag given: named by the date, as ros2 bag record does; '
            '-p bag:=DIR names it)')))
        self.paused = False
        #: Messages received, written or not (paused).
        self.received = 0
        #: Set when the bag cannot be written any more: the node stops (``done``) and says why.
        self.failure, self.done = None, False
        self._queue_depth = value['queue_depth']
        self._use_sim_time = self.get_parameter('use_sim_time').value
        self._subscriptions_by_topic = {}
        self._subscribed_at = {}        # topic -> when it was subscribed (monotonic) [s]
        self._received_by_topic = {}    # topic -> messages received
        self._heard = None              # {topic: publishers matched} last reported
        self._diagnostics = create_contract_publisher(self, '/diagnostics')
        self._timer = self.create_timer(value['discovery_period_s'], self._on_timer)
        self._status = self.create_timer(STATUS_PERIOD_S, self._report_status,
                                         clock=Clock(clock_type=ClockType.STEADY_TIME))
        services = {'~/pause': self._on_pause, '~/resume': self._on_resume,
                    '~/split': self._on_split}
        for name, callback in services.items():
            self.create_service(CONTRACT.services[name].service_class(), name, callback)
        self.discover()

    def _resolved(self, topics) -> set:
        names = set()
        for topic in topics:
            try:
                names.add(self.resolve_topic_name(topic))
            except (NameValidationException, RuntimeError) as error:   # RuntimeError: rcl's
                reason = str(error).splitlines()[0].split(', at /')[0]
                raise ValueError(f'topics: {topic!r} is not a topic name ({reason})') from None
        return names

    @property
    def recording(self) -> set:
        """Full names of the topics subscribed so far."""
        return set(self._subscriptions_by_topic)

    def wants(self, topic: str) -> bool:
        return bool(self._regex.fullmatch(topic)) if self._regex else topic in self._wanted

    def _on_timer(self):
        """Write out a chunk that waited long enough (crash safety), then look for new topics."""
        if self.done:
            return
        try:
            self.bag.flush_due()
            self.discover()
        except BagError as error:
            self.failure, self.done = str(error), True
        heard = self.hears()
        if heard != self._heard:
            for topic in sorted(t for t, (_, got) in heard.items()
                                if got and not (self._heard or {}).get(t, (0, False))[1]):
                waited = time.monotonic() - self._subscribed_at[topic]
                self.get_logger().info(
                    f'hears {topic}: its first message came {waited:.2f} s after the '
                    'subscription; what was published before is not in the bag')
            self._report_status()

    def hears(self) -> dict:
        """``{topic: (publishers matched, whether a message came)}`` of every topic
        subscribed so far. Both ends matched is not enough: a reliable reader of Fast DDS
        that missed its writer's first heartbeat gets nothing until the next one (up to the
        writer's heartbeat period, 3 s by default), so only a message received says that
        the topic is heard."""
        return {topic: (subscription.get_publisher_count(),
                        self._received_by_topic.get(topic, 0) > 0)
                for topic, subscription in sorted(self._subscriptions_by_topic.items())}

    def _report_status(self):
        """What the recorder hears, on /diagnostics: a graph in several processes waits for
        it before it starts (vehicle_node's wait_for_recorder)."""
        self._heard = heard = self.hears()
        if self.failure:
            level, sentence = DiagnosticStatus.ERROR, self.failure
        else:
            deaf = [topic for topic, (_, got) in heard.items() if not got]
            level = DiagnosticStatus.OK
            sentence = (f'recording {len(heard)} topics to {self.bag.directory}'
                        + (f'; nothing received yet on {", ".join(deaf)}' if deaf else ''))
        values = [KeyValue(key=f'{HEARS_KEY}{topic}', value=str(count))
                  for topic, (count, _) in heard.items()]
        values += [KeyValue(key=f'{RECEIVED_KEY}{topic}',
                            value=str(self._received_by_topic.get(topic, 0)))
                   for topic in heard]
        values.append(KeyValue(key='messages_received', value=str(self.received)))
        report = DiagnosticArray(status=[DiagnosticStatus(
            level=level, name=self.get_fully_qualified_name(), message=sentence,
            hardware_id='', values=values)])
        report.header.stamp = self.get_clock().now().to_msg()
        publish(self, self._diagnostics, report)

    def discover(self):
        """Subscribe to every wanted topic that now appears in the graph."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or not self.wants(topic) or not types:
                continue
            offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            self.bag.add_topic(topic, types[0], [offered_profile(q) for q in offers] or None)
            message_class = import_type(types[0])
            self._subscriptions_by_topic[topic] = self.create_subscription(
                message_class, topic, lambda data, topic=topic: self._on_message(topic, data),
                request_for(offers, self._queue_depth), raw=True)
            self._subscribed_at[topic] = time.monotonic()
            self.get_logger().info(f'subscribed to {topic} ({types[0]})')

    def _on_message(self, topic, data: bytes):
        self.received += 1
        self._received_by_topic[topic] = self._received_by_topic.get(topic, 0) + 1
        if not self.paused and not self.bag.closed:
            try:
                self.bag.write(topic, data, self._receive_time_ns())
            except BagError as error:     # the disk is full: stop, say so once, exit 2
                self.failure, self.done = str(error), True

    def _receive_time_ns(self) -> int:
        """The receive time: the node's clock under use_sim_time, the system clock otherwise."""
        if self._use_sim_time:
            return self.get_clock().now().nanoseconds
        return time.time_ns()      # the same clock, without building a Time object

    def _on_pause(self, request, response):
        self.paused, response.success, response.message = True, True, 'paused'
        return response

    def _on_resume(self, request, response):
        self.paused, response.success, response.message = False, True, 'recording'
        return response

    def _on_split(self, request, response):
        try:
            closed = self.bag.split()
        except BagError as error:
            self.failure, self.done = str(error), True
            response.success, response.message = False, str(error)
            return response
        response.success, response.message = True, f'closed {closed.name}'
        return response

    def close(self):
        """Finalise the bag (idempotent)."""
        self.bag.close()

    def summary(self) -> str:
        self.close()
        return self.bag.summary()


def main(args=None):
    return spin_node(RecorderNode, args)


if __name__ == '__main__':
    sys.exit(main())
