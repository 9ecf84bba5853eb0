"""Launch-free graphs: excitation, pneumatic model and recorder composed in one process.

The nodes talk over real DDS, as in a launched system, but run in one
executor that this module spins. :func:`run_graph` is what
``pneumatic-suspension graph`` and the graph test run; ``examples/`` shows
the same composition written out for users' own scripts.
"""
from dataclasses import dataclass
from pathlib import Path
import shutil
import time
from typing import Optional

import rclpy
from rclpy.parameter import Parameter

from .nodes.excitation_node import ExcitationNode
from .nodes.pneumatic_model_node import PneumaticModelNode
from .nodes.recorder_node import RecorderNode
from .nodes.ros_common import fast_executor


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


def _parameters(values: dict) -> list:
    return [Parameter(name, value=value) for name, value in values.items()]


def run_graph(bag: Path, duration_s: float, model_parameters: Optional[dict] = None,
              excitation_parameters: Optional[dict] = None, namespace: str = '/airspring',
              domain_id: Optional[int] = None, timeout_s: float = 60.0,
              progress=None) -> GraphResult:
    """Excitation -> model (lockstep) -> recorder, for ``duration_s`` of excitation.

    The model answers every displacement sample (lockstep), so the bag holds
    one output of each kind per input sample. The excitation starts once the
    model and the recorder listen, and the run ends when every answer is
    recorded; the bag is then closed.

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
        Called with the fraction of the excitation done.
    """
    context = rclpy.Context()
    rclpy.init(context=context, **({} if domain_id is None else {'domain_id': domain_id}))
    executor = fast_executor(context)
    nodes = []
    try:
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
             'wait_for_subscribers': 2}), **common)
        nodes.append(excitation)
        executor.add_node(excitation)
        last_report = [0.0]

        displacement = recorder.resolve_topic_name('bellow_displacement')

        def finished():
            if progress and excitation.started and time.monotonic() - last_report[0] > 1.0:
                last_report[0] = time.monotonic()
                progress(min(excitation.elapsed_s() / duration_s, 1.0))
            if not (excitation.done and model.handled_samples >= excitation.published):
                return False
            # Every sample recorded, and every answer (a refused sample has none).
            topics = recorder.bag.topics
            return all(name in topics and topics[name].message_count >= (
                excitation.published if name == displacement else model.published)
                for name in wanted)
        # The excitation runs in real time: its duration, then the limit.
        spin_until(finished, 'answer to every sample recorded', duration_s + timeout_s)
        recorder.close()
        return GraphResult(Path(bag), excitation.published, model.published,
                           recorder.bag.summary(), sum(model.airspring.rejected.values()),
                           model.airspring.last_problem)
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
