"""Shared fixtures: Table 1 and its models, a train, and ROS 2 graphs for the node tests."""
import itertools
import os
import subprocess
import sys
import time

import pytest

from pneumatic_suspension.configuration import read_config, validate
from pneumatic_suspension.physics.laws.gas import PerfectGas
from pneumatic_suspension.physics.components.pipe import PipeGeometry

TABLE1_LAMBDA = 0.03567


@pytest.fixture
def table1_raw():
    """The nested Table 1 configuration as read from config/paper_table1.yaml."""
    return read_config()


@pytest.fixture
def table1(table1_raw):
    """Table 1, validated and flat."""
    return validate(table1_raw)


@pytest.fixture
def air():
    return PerfectGas()


@pytest.fixture
def table1_pipe():
    return PipeGeometry(length_m=1.0, diameter_m=0.018, friction_factor=TABLE1_LAMBDA)


@pytest.fixture
def two_car_train():
    """``train(main_pipe_diameter_m=0.025)``: two cars of config/car.yaml joined by
    config/train.yaml's main pipe (a weak coupling: W in a block a car)."""
    from pneumatic_suspension.configuration import (build_circuit, cars_in_one_circuit,
                                                    with_main_pipe)
    from pneumatic_suspension.configuration import find_config_file
    car = read_config(find_config_file('car.yaml'))['circuit']

    def train(main_pipe_diameter_m=0.025):
        main_pipe = {'chamber': 'main_reservoir', 'kind': 'fanno_differential',
                     'length_m': 26.0, 'diameter_m': main_pipe_diameter_m}
        cars = cars_in_one_circuit({'car1': car, 'car2': car})
        return build_circuit(with_main_pipe(cars, ['car1', 'car2'], main_pipe)).circuit
    return train


# -- ROS 2 graphs in the test process ---------------------------------------
# Each test gets its own rclpy context on a domain of this process and its own
# namespace, so that parallel or leftover processes never cross-talk, and
# discovery stays on this machine.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
_graphs = itertools.count()


def _domain_id() -> int:
    return int(os.environ.get('ROS_DOMAIN_ID', 1 + os.getpid() % 100))


class RosGraph:
    """Nodes of one test, one executor, one namespace; spin until a condition holds."""

    def __init__(self):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=_domain_id())
        self.executor = SingleThreadedExecutor(context=self.context)
        self.namespace = f'/test_{os.getpid()}_{next(_graphs)}'
        self.nodes = []

    def add(self, node_class, **kwargs):
        kwargs.setdefault('context', self.context)
        kwargs.setdefault('namespace', self.namespace)
        node = node_class(**kwargs)
        self.executor.add_node(node)
        self.nodes.append(node)
        return node

    def probe(self, name='probe'):
        """A plain node for the test's own publishers and subscriptions."""
        from rclpy.node import Node
        return self.add(Node, node_name=name)

    def spin_until(self, condition, what: str, timeout_s: float = 30.0):
        """Process callbacks until ``condition()``; fail (not wait) past the timeout."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out waiting for {what}')
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()


@pytest.fixture
def ros():
    graph = RosGraph()
    yield graph
    graph.close()


@pytest.fixture
def cpu_burner():
    """A process that keeps a core busy beside the test, as on a shared machine."""
    burner = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
    yield burner
    burner.kill()
    burner.wait()


def node_process(module: str, namespace: str, *ros_args: str, preexec_fn=None):
    """A node of the suite in its own process (``python -m``), on this test's domain.

    Its stdout and stderr are pipes (text); ``ros_args`` follow ``--ros-args``.
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(_domain_id()))
    return subprocess.Popen(
        [sys.executable, '-m', f'pneumatic_suspension.nodes.{module}', '--ros-args',
         '-r', f'__ns:={namespace}', *ros_args],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=preexec_fn)


def stop(process, timeout_s: float = 60.0) -> str:
    """Wait for a node process to end (killing it past the timeout); returns its stderr."""
    try:
        _, stderr = process.communicate(timeout=timeout_s)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return stderr
