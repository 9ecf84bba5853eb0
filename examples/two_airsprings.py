"""A launch-free graph written out: one excitation, the two airsprings of a bogie, a recorder.

    python examples/two_airsprings.py [BAG_DIRECTORY]

Plain Python composes the nodes in one process; they talk over real DDS,
exactly as launched nodes would. The excitation publishes one JointState for
both airsprings, left and right in opposite phase (a roll); each model node,
in its own namespace, picks its entry by name; the recorder writes all of
/bogie1. Use it as the template of your own test scripts.
"""
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from pneumatic_suspension.nodes.excitation_node import ExcitationNode
from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.recorder_node import RecorderNode

SIDES = ('left', 'right')


def main(bag: str) -> None:
    rclpy.init()
    executor = SingleThreadedExecutor()
    shared_input = ['--ros-args', '-r', 'bellow_displacement:=/bogie1/bellow_displacement']
    models = [PneumaticModelNode(namespace=f'/bogie1/{side}', cli_args=shared_input,
                                 parameter_overrides=[Parameter('airspring_name', value=side),
                                                      Parameter('lockstep', value=True)])
              for side in SIDES]
    recorder = RecorderNode(parameter_overrides=[Parameter('bag', value=bag),
                                                 Parameter('topic_regex', value='/bogie1/.*')])
    for node in (*models, recorder):
        executor.add_node(node)

    def spin_until(condition):
        while not condition():
            executor.spin_once(timeout_sec=0.1)

    # The recorder has found all outputs (6 per airspring) and the input, and every
    # output publisher reaches it: nothing published from now on is missed.
    spin_until(lambda: len(recorder.recording) == 13 and all(m.outputs_reach() for m in models))
    excitation = ExcitationNode(namespace='/bogie1', parameter_overrides=[
        Parameter('airspring_names', value=list(SIDES)), Parameter('gains', value=[1.0, -1.0]),
        Parameter('frequency_Hz', value=1.5), Parameter('duration_s', value=2.0),
        Parameter('wait_for_subscribers', value=3)])    # both models and the recorder
    executor.add_node(excitation)
    # Done when every sample and every answer to it is in the bag.
    spin_until(lambda: excitation.done and all(
        topic.message_count == excitation.published for topic in recorder.bag.topics.values()))
    print(recorder.summary())
    for node in (excitation, *models, recorder):
        node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else 'out/two_airsprings_bag')
