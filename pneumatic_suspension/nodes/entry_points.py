"""The nodes' console scripts (what ``ros2 run`` starts): quiet if stopped while starting.

Importing a node takes most of a second (rclpy, numba). A Ctrl-C or SIGTERM
in that time would end in a KeyboardInterrupt traceback, or a bare status
143. These entry points first make both signals end the process quietly
with status 0, then import the node, whose ``main``
(:func:`~.ros_common.spin_node`) installs the handlers that stop it cleanly
between callbacks. ``python -m pneumatic_suspension.nodes.<node>`` does the
same through :func:`quiet_start` at the top of each node module.
"""
import importlib
import os
import signal
import sys

from ..extras import missing_extra


def _quit(number, frame):
    os._exit(0)     # nothing to finalise yet: the node does not exist


def quiet_start() -> None:
    """Until the node's own handlers are in place, Ctrl-C and SIGTERM end the process, status 0."""
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, _quit)


def _run(module: str) -> int:
    quiet_start()
    try:
        node = importlib.import_module(f'pneumatic_suspension.nodes.{module}')
    except ModuleNotFoundError as error:      # a pip install without the 'ros' extra
        sentence = missing_extra(error)
        if sentence is None:
            raise
        print(f'{module}: {sentence}', file=sys.stderr)
        return 2
    return node.main()


def pneumatic_model_node() -> int:
    return _run('pneumatic_model_node')


def excitation_node() -> int:
    return _run('excitation_node')


def recorder_node() -> int:
    return _run('recorder_node')


def vehicle_node() -> int:
    return _run('vehicle_node')
