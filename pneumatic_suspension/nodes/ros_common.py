"""What every node of the suite shares: contract endpoints, QoS, time conversions, main()."""
import difflib
import inspect
import io
from pathlib import Path
import signal
import sys
import time
from typing import Optional

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.signals import SignalHandlerOptions
from rclpy.time import Time

from ..interfaces import load_contract
from ..recording import BagError

CONTRACT = load_contract()

_HISTORY = {'keep_last': HistoryPolicy.KEEP_LAST, 'keep_all': HistoryPolicy.KEEP_ALL}
_RELIABILITY = {'reliable': ReliabilityPolicy.RELIABLE,
                'best_effort': ReliabilityPolicy.BEST_EFFORT}
_DURABILITY = {'volatile': DurabilityPolicy.VOLATILE,
               'transient_local': DurabilityPolicy.TRANSIENT_LOCAL}


def parameter_descriptor(description: str, value_range=None) -> ParameterDescriptor:
    """A parameter's descriptor: its description (with its unit) and its accepted range.

    rclpy refuses a value outside the range, or NaN, before any callback and
    at start-up; tools (``ros2 param describe``) show it. Integer bounds make
    an integer range.
    """
    descriptor = ParameterDescriptor(description=description)
    if value_range is not None:
        low, high = value_range
        if isinstance(low, int) and isinstance(high, int):
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=0)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low), to_value=float(high), step=0.0)]
    return descriptor


def declare_parameters(node, table: dict) -> dict:
    """Declare ``{name: (default, description[, (low, high)])}``; returns the values given."""
    for name, (default, description, *value_range) in table.items():
        node.declare_parameter(name, default,
                               parameter_descriptor(description, *value_range))
    return {name: node.get_parameter(name).value for name in table}


class SuiteNode(Node):
    """A node of the suite: it refuses a parameter it does not declare, naming the nearest.

    rclpy keeps a parameter given at start-up (``-p``, ``--params-file``, a
    constructor's ``parameter_overrides``) that the node never declares
    without a word, so a misspelt one (``-p lockstp:=true``) leaves the
    default in force; and it refuses a set of an undeclared name at run time
    with "Invalid access to undeclared parameter(s): []". Each node calls
    :meth:`refuse_undeclared` once it has declared its parameters (before
    any long work), and a set at run time names what it refuses.
    """

    def refuse_undeclared(self) -> None:
        """ValueError naming the parameters given at start-up that this node does not declare."""
        # rclpy's overrides of this node: -p, --params-file and parameter_overrides together
        # (Node._parameter_overrides, rclpy's own since Dashing; no public accessor).
        unknown = sorted(name for name in getattr(self, '_parameter_overrides', {})
                         if not self.has_parameter(name))
        if unknown:
            raise ValueError(self._undeclared(unknown))

    def set_parameters_atomically(self, parameter_list):
        """rclpy's, but an undeclared name is refused with its name and the nearest ones."""
        unknown = [p.name for p in parameter_list if not self.has_parameter(p.name)]
        if unknown:
            return SetParametersResult(successful=False, reason=self._undeclared(unknown))
        return super().set_parameters_atomically(parameter_list)

    def _undeclared(self, names) -> str:
        declared = self.list_parameters([], 0).names
        described = []
        for name in names:
            nearest = difflib.get_close_matches(name, declared, n=3, cutoff=0.6)
            described.append(name + (f' (did you mean {" or ".join(nearest)}?)' if nearest
                                     else ''))
        return (f'{self.get_name()} has no parameter {", ".join(described)}; '
                f'{executable_of(type(self))} --help lists its parameters')


def executable_of(node_class) -> str:
    """The executable of a node class (``ros2 run pneumatic_suspension <it>``): its module's
    file name (the module is ``__main__`` under ``python -m``)."""
    return Path(inspect.getfile(node_class)).stem


def qos_of(topic, depth: Optional[int] = None) -> QoSProfile:
    """The rclpy QoS of a contract topic (``depth``: a deeper queue, for a subscription that
    must lose nothing while its process is held up)."""
    q = topic.qos
    return QoSProfile(history=_HISTORY[q.history], depth=depth or q.depth,
                      reliability=_RELIABILITY[q.reliability], durability=_DURABILITY[q.durability])


def create_contract_publisher(node, topic_name: str):
    """A publisher for a contract topic, with its type and QoS."""
    topic = CONTRACT.topics[topic_name]
    return node.create_publisher(topic.message_class(), topic.name, qos_of(topic))


#: The keys of a recorded topic in recorder_node's /diagnostics status, which vehicle_node's
#: wait_for_recorder reads: the publishers its reader has matched (``publishers
#: /ns/airspring_forces``: ``1``), and the messages it has received (``messages ...``).
HEARS_KEY = 'publishers '
RECEIVED_KEY = 'messages '


def create_contract_subscription(node, topic_name: str, callback, raw: bool = False,
                                 depth: Optional[int] = None):
    """A subscription to a contract topic, with its type and QoS (``depth``: see :func:`qos_of`)."""
    topic = CONTRACT.topics[topic_name]
    return node.create_subscription(topic.message_class(), topic.name, callback,
                                    qos_of(topic, depth), raw=raw)


def publish(node, publisher, message) -> None:
    """Publish, unless the node's context is shutting down (Ctrl-C, SIGTERM).

    A publish that races the shutdown fails with rclpy's RCLError (a
    RuntimeError: "publisher's context is invalid"); then it is no error, and
    the executor must not see it (it would print it as a fatal one).
    """
    try:
        publisher.publish(message)
    except RuntimeError:
        if node.context.ok():
            raise


#: Until its first answer, a sender in lockstep sends its latest sample again this often [s].
RESEND_UNTIL_ANSWERED_S = 0.5


class ResendUntilAnswered:
    """The start of a lockstep: the latest sample sent again until the first answer comes.

    Discovery matches the two ends of a topic each in its own time. The
    sender can count the model's subscription before the model's side knows
    the sender (Fast DDS drops what an unmatched writer sends), and the
    model's first answer can leave before its publisher knows the sender's
    subscription. A message sent in between reaches no one, and DDS never
    sends it again (volatile durability): a lockstep would wait for an answer
    that never comes. So until the first answer, the latest sample goes out
    again every :data:`RESEND_UNTIL_ANSWERED_S`. A model answers a repeated
    stamp with the outputs it gave there (``RealTimeModel.lockstep``); the
    sender takes the first answer and drops the repeats (their stamps are
    not new). After the first answer the two ends are matched both ways, and
    reliable QoS loses nothing more.
    """

    def __init__(self, node, publisher):
        self._node, self._publisher = node, publisher
        self.answered = False
        #: Samples sent again.
        self.resent = 0
        self._message, self._sent_at = None, 0.0

    def sent(self, message) -> None:
        """``message`` was just published: kept, to send again, until :meth:`stop`. The
        sender must not change it till then (it changes it for its next sample only)."""
        if not self.answered:
            self._message, self._sent_at = message, time.monotonic()

    def stop(self) -> None:
        """The first answer came, or the sender waits for it no longer: no more resending."""
        self.answered, self._message = True, None

    def watch(self) -> None:
        """Send the kept sample again if it has waited its period for an answer."""
        if self._message is not None and (time.monotonic() - self._sent_at
                                          >= RESEND_UNTIL_ANSWERED_S):
            publish(self._node, self._publisher, self._message)
            self.resent += 1
            self._sent_at = time.monotonic()


def stamp_to_seconds(stamp) -> float:
    """``builtin_interfaces/Time`` -> seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def seconds_to_stamp(seconds: float):
    """Seconds -> ``builtin_interfaces/Time`` (rounded to the nanosecond)."""
    return Time(nanoseconds=int(round(seconds * 1e9))).to_msg()


def fast_executor(context=None):
    """rclpy's events executor where the distribution has it (Jazzy, Kilted), else the default.

    It dispatches callbacks several times faster than SingleThreadedExecutor,
    which the recorder needs to keep up with a graph at 1 kHz. It enables
    faulthandler on the process's stderr, so it cannot start where stderr is
    not a file (a captured test, a notebook): the default executor serves there.
    """
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    except (ImportError, io.UnsupportedOperation):
        from rclpy.executors import SingleThreadedExecutor
        return SingleThreadedExecutor(context=context)


#: What a node's start-up can foresee, and says in one line: a rejected configuration or
#: parameter (ValueError, ConfigError; rclpy's ParameterException for a value of the wrong
#: type or range), a file (OSError), a bag (BagError).
STARTUP_ERRORS = (ValueError, ParameterException, OSError, BagError)


def node_help(node_class) -> str:
    """A node's ``--help``: its module's docstring and its parameters, default, unit, range."""
    module = sys.modules[node_class.__module__]
    lines = [module.__doc__.strip(), '', 'Parameters (after --ros-args: -p NAME:=VALUE):']
    for name, (default, description, *bounds) in node_class.PARAMETERS.items():
        accepted = f', in [{bounds[0][0]:g}, {bounds[0][1]:g}]' if bounds else ''
        lines.append(f'  {name} (default {default!r}{accepted})\n      {description}')
    return '\n'.join(lines)


def spin_node(node_class, args=None) -> int:
    """The ``main`` of every node: init (parsing ``--ros-args``), spin, clean shutdown.

    Exit status 0 when the node ends by itself or by Ctrl-C or SIGTERM (the
    callback in progress finishes, the node prints its summary), 2 with one
    line on stderr for a foreseeable error at start-up or while running
    (:data:`STARTUP_ERRORS`, or a node's ``failure``).
    """
    # Ctrl-C and SIGTERM ask the loop below to stop, between callbacks. (rclpy's own
    # handlers shut the context down at once: a callback then running fails, and the
    # events executor prints that as a fatal error.) A second one ends the process.
    own = (sys.argv if args is None else args)[1:]
    if any(a in ('-h', '--help') for a in own[:own.index('--ros-args')
                                                if '--ros-args' in own else None]):
        print(node_help(node_class))
        return 0
    stop_requests = []

    def request_stop(number, frame):
        stop_requests.append(number)
        signal.signal(number, signal.SIG_DFL)

    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as error:       # rclpy's RCLError: --ros-args that rcl cannot parse
        reason = str(error).split(', at /')[0].removeprefix('failed to initialize rcl: ')
        print(f'{node_class.__name__}: --ros-args: {reason}', file=sys.stderr)
        return 2
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, request_stop)
    node = None
    status = 0
    try:
        node = node_class()
        executor = fast_executor()
        executor.add_node(node)
        # A node that ends by itself (a finite excitation) sets ``done``; one that
        # cannot go on (a recorder on a full disk) also sets ``failure``.
        while not stop_requests and rclpy.ok() and not getattr(node, 'done', False):
            executor.spin_once(timeout_sec=0.1)
        if getattr(node, 'failure', None):
            print(f'{node_class.__name__}: {node.failure}', file=sys.stderr)
            status = 2
    except ExternalShutdownException:      # another part of the process shut rclpy down
        pass
    except STARTUP_ERRORS as error:
        print(f'{node_class.__name__}: {error}', file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            # summary() also finalises what the node owns (the recorder's bag).
            try:
                print(f'{node.get_name()}: {node.summary()}', file=sys.stderr)
            except STARTUP_ERRORS as error:
                print(f'{node_class.__name__}: {error}', file=sys.stderr)
                status = 2
            node.destroy_node()
        rclpy.try_shutdown()
    return status
