"""Launch-free graphs: excitation or vehicle, pneumatic model and recorder in one process.

The nodes talk over real DDS, as in a launched system, but run in one
executor that this module spins. :func:`run_graph` (an excitation drives
the model) and :func:`run_vehicle_graph` (a coach on its track drives it)
are what ``pneumatic-suspension graph`` and the graph tests run;
``examples/`` shows the same composition written out for users' own scripts.
"""
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
import shutil
import time
from typing import Optional

import rclpy
from rclpy.parameter import Parameter

from .excitation_node import ExcitationNode
from .pneumatic_model_node import PneumaticModelNode
from .recorder_node import RecorderNode
from .ros_common import fast_executor
from .vehicle_node import VehicleNode


@dataclass
class GraphResult:
    """What a graph run produced."""

    bag: Path
    samples: int
    answers: int
    summary: str
    #: Samples the model refused, and the latest problem it met.
    refused: int = 0
    last_problem: Optional[str] = None
    #: Samples the model counted as lost on the way (gaps in the stamps), and the latest gap.
    missing: int = 0
    last_gap: Optional[str] = None

    @property
    def unanswered(self) -> int:
        """Samples published that the model neither answered nor refused."""
        return self.samples - self.answers - self.refused

    def shortfall(self) -> Optional[str]:
        """A sentence if some samples were neither answered nor refused, else None."""
        if self.unanswered <= 0:
            return None
        return (f'the model answered {self.answers} of the {self.samples} samples published '
                f'({self.refused} refused, {self.unanswered} lost; the model counted '
                f'{self.missing} missing from the gaps in the stamps'
                + (f': {self.last_gap}' if self.last_gap else '') + ')')


#: How long a graph whose excitation ended may stay quiet before the run ends [s]: samples
#: lost on the way are never answered.
QUIET_S = 2.0


def _parameters(values: dict) -> list:
    return [Parameter(name, value=value) for name, value in values.items()]


@contextmanager
def _graph(domain_id: Optional[int]):
    """``(context, executor, nodes)`` of a graph: its own context (in ``domain_id``, default
    ``ROS_DOMAIN_ID``) and executor; the nodes the caller appends are destroyed at the end,
    a recorder's bag closed first, or removed if a failed graph recorded nothing."""
    context = rclpy.Context()
    rclpy.init(context=context, **({} if domain_id is None else {'domain_id': domain_id}))
    executor = fast_executor(context)
    nodes = []
    try:
        yield context, executor, nodes
    except BaseException:
        # A graph that failed before anything was recorded leaves no empty bag behind.
        recorders = [node for node in nodes if isinstance(node, RecorderNode)]
        if recorders and sum(t.message_count for t in recorders[0].bag.topics.values()) == 0:
            recorders[0].close()
            shutil.rmtree(recorders[0].bag.directory, ignore_errors=True)
        raise
    finally:
        for node in nodes:
            if isinstance(node, RecorderNode):
                node.close()
            node.destroy_node()
        executor.shutdown()
        context.try_shutdown()


class _Watch:
    """A graph's progress: reported at most once a second, and how long it stood still."""

    def __init__(self, progress, duration_s: float):
        self._progress, self._duration_s = progress, duration_s
        self._reported = None           # when progress was last reported (monotonic) [s]
        self._counts, self._changed = None, time.monotonic()

    def report(self, excitation) -> None:
        if not (self._progress and excitation.started):
            return
        now = time.monotonic()
        if self._reported is None:
            self._progress(0.0)         # the excitation starts now
            self._reported = now
        elif now - self._reported > 1.0:
            self._reported = now
            self._progress(min(excitation.elapsed_s() / self._duration_s, 1.0))

    def quiet_for(self, seconds: float, *counts) -> bool:
        """Whether ``counts`` stood still for ``seconds`` of wall-clock time."""
        now = time.monotonic()
        if counts != self._counts:
            self._counts, self._changed = counts, now
        return now - self._changed > seconds


def run_graph(bag: Path, duration_s: float, model_parameters: Optional[dict] = None,
              excitation_parameters: Optional[dict] = None, namespace: str = '/airspring',
              domain_id: Optional[int] = None, timeout_s: float = 60.0,
              progress=None, closed_loop: bool = False) -> GraphResult:
    """Excitation -> model (lockstep) -> recorder, for ``duration_s`` of excitation.

    The model answers every displacement sample (lockstep), so the bag holds
    one output of each kind per input sample. The model is compiled when it
    is built (:mod:`.compilation`), and the excitation starts once the model
    and the recorder listen; the run ends when every answer is recorded, or
    when the graph has been quiet for :data:`QUIET_S` after the excitation
    ended (samples were lost: :meth:`GraphResult.shortfall` says how many).
    The bag is then closed.

    Parameters
    ----------
    bag : path
        Bag directory to create.
    duration_s : float
        Length of the excitation, [s].
    model_parameters, excitation_parameters : dict, optional
        ROS parameters of the two nodes (``{'pipe.length_m': 0.5}``).
    namespace : str
        Namespace of the three nodes.
    domain_id : int, optional
        ROS domain; default from ``ROS_DOMAIN_ID``.
    timeout_s : float
        Wall-clock limit of each wait, [s]: discovery, and the last answers
        after the excitation's ``duration_s``; a graph that does not finish
        is a TimeoutError.
    progress : callable, optional
        Called with the fraction of the excitation done (0 when it starts).
    closed_loop : bool
        The excitation waits for the model's answer to each sample before it
        sends the next (its ``lockstep``), instead of pacing them by the clock.
    """
    with _graph(domain_id) as (context, executor, nodes):
        common = {'context': context, 'namespace': namespace}
        model = PneumaticModelNode(parameter_overrides=_parameters(
            {**(model_parameters or {}), 'lockstep': True}), **common)
        # What this model publishes (a circuit's topics or one airspring's), and its input.
        topics = ['bellow_displacement', *model.binding.output_topics]
        recorder = RecorderNode(parameter_overrides=_parameters(
            {'bag': str(bag), 'topics': topics}), **common)
        nodes += [model, recorder]
        for node in nodes:
            executor.add_node(node)
        wanted = {recorder.resolve_topic_name(t) for t in recorder.get_parameter('topics').value}
        def spin_until(condition, what, seconds=timeout_s):
            deadline = time.monotonic() + seconds
            while not condition():
                if time.monotonic() > deadline:
                    raise TimeoutError(f'graph: no {what} after {seconds:g} s')
                executor.spin_once(timeout_sec=0.05)

        spin_until(lambda: recorder.recording == wanted, 'subscription of the recorder')
        spin_until(model.outputs_reach, 'connection of the model\'s outputs to the recorder')
        excitation = ExcitationNode(parameter_overrides=_parameters(
            {**(excitation_parameters or {}), 'duration_s': duration_s,
             'wait_for_subscribers': 2, 'lockstep': closed_loop,
             'answer_topic': model.binding.answer_topic if closed_loop else ''}), **common)
        nodes.append(excitation)
        executor.add_node(excitation)
        displacement = recorder.resolve_topic_name('bellow_displacement')

        def recorded() -> bool:
            """Every sample recorded, and every answer (a refused sample has none)."""
            topics = recorder.bag.topics
            # Samples sent again are recorded again, and answered again.
            return all(name in topics and topics[name].message_count >= (
                excitation.published + excitation.resent if name == displacement
                else model.published) for name in wanted)

        watch = _Watch(progress, duration_s)

        def finished():
            watch.report(excitation)
            if not excitation.done:
                return False
            if (model.handled_samples >= excitation.published + excitation.resent
                    and recorded()):
                return True
            # Samples lost on the way never come: quiet for QUIET_S is the end.
            return watch.quiet_for(QUIET_S, model.handled_samples, recorder.received)
        # The excitation runs in real time: its duration, then the limit.
        spin_until(finished, 'answer to every sample recorded', duration_s + timeout_s)
        recorder.close()
        airspring = model.airspring
        return GraphResult(Path(bag), excitation.published,
                           model.published - model.airspring.repeated,
                           recorder.bag.summary(), sum(airspring.rejected.values()),
                           airspring.last_problem, airspring.gaps.missing,
                           airspring.gaps.last_gap)


@dataclass
class VehicleGraphResult:
    """What a vehicle graph run produced."""

    bag: Path
    #: The vehicle's steps taken, of those of its run; the ride's criteria (None if it
    #: stopped); why it stopped before the track's end, or None.
    steps: int
    steps_of_the_run: int
    criteria: Optional[dict]
    failure: Optional[str]
    summary: str
    #: The coach's run (:class:`~.vehicle.ride.CoachOnTrack`), its states step by step.
    run: object = None
    #: Times step 0 went out again before its answer came (each one recorded too).
    resent: int = 0


def run_vehicle_graph(bag: Path, vehicle_parameters: Optional[dict] = None,
                      model_parameters: Optional[dict] = None, namespace: str = '/vehicle',
                      domain_id: Optional[int] = None, timeout_s: float = 60.0,
                      progress=None) -> VehicleGraphResult:
    """Vehicle -> model (lockstep) -> vehicle, and the recorder, over the vehicle's track.

    The model node runs the circuit of the vehicle's configuration
    (``model_parameters['config_file']`` if given: the same circuit with other
    pipe models, say) at the vehicle's step, in lockstep; the recorder keeps
    the displacement, the forces, the circuit's state and the vehicle's. The
    run ends when the vehicle reaches the track's end (or stops: its
    ``failure``) and the recorder holds every message; the bag is then closed.
    ``timeout_s`` bounds each wait of the model's answers as the vehicle's
    ``answer_timeout_s``, and the discovery.
    """
    from ..vehicle.configuration import load_vehicle
    with _graph(domain_id) as (context, executor, nodes):
        common = {'context': context, 'namespace': namespace}
        # The vehicle starts once the model and the recorder listen to it (its first step
        # lost to neither); it spins only once the recorder listens to everything.
        vehicle_values = {'answer_timeout_s': timeout_s, **(vehicle_parameters or {}),
                          'wait_for_subscribers': 2}
        vehicle = VehicleNode(parameter_overrides=_parameters(vehicle_values), **common)
        nodes.append(vehicle)
        model_values = {'config_file': str(load_vehicle(vehicle.vehicle_file).circuit_path),
                        **(model_parameters or {}), 'lockstep': True,
                        'rate_hz': 1.0 / vehicle.step_s}
        model = PneumaticModelNode(parameter_overrides=_parameters(model_values), **common)
        topics = ['bellow_displacement', *model.binding.output_topics, 'vehicle_state']
        recorder = RecorderNode(parameter_overrides=_parameters(
            {'bag': str(bag), 'topics': topics}), **common)
        nodes += [model, recorder]
        for node in (model, recorder):
            executor.add_node(node)
        names = {recorder.resolve_topic_name(t) for t in topics}
        steady = time.monotonic
        deadline = steady() + timeout_s
        while not (recorder.recording == names and model.outputs_reach()):
            if steady() > deadline:
                raise TimeoutError(f'graph: the recorder and the model not connected after '
                                   f'{timeout_s:g} s')
            executor.spin_once(timeout_sec=0.05)
        executor.add_node(vehicle)
        state_topic = recorder.resolve_topic_name('vehicle_state')
        watch = _Watch(None, 1.0)
        reported = steady()

        def recorded() -> bool:
            counts = recorder.bag.topics
            return state_topic in counts and counts[state_topic].message_count >= vehicle.run.k

        while not (vehicle.done and (vehicle.failure or recorded())):
            executor.spin_once(timeout_sec=0.05)
            if progress and steady() - reported > 1.0:
                reported = steady()
                progress(vehicle.run.k / vehicle.run.steps)
            if vehicle.done and watch.quiet_for(QUIET_S, recorder.received):
                break                    # messages lost on the way never come
        recorder.close()
        if progress:
            progress(vehicle.run.k / vehicle.run.steps)
        return VehicleGraphResult(Path(bag), vehicle.run.k, vehicle.run.steps,
                                  vehicle.criteria, vehicle.failure, recorder.bag.summary(),
                                  vehicle.run, vehicle.resent)
