"""Benchmark of the ROS 2 nodes on this machine, each beside its baseline measured in the same run.

* pneumatic_model_node at 1 kHz (timer mode): achieved integration rate,
  tick-to-tick jitter (p50/p99/max) and CPU, beside an empty rclpy timer at
  1 kHz, both on the executor the nodes' ``main`` uses;
* lockstep round trip (displacement in, force out, the node in its own
  process), beside a bare rclpy echo node (JointState in, WrenchStamped out);
* recorder_node throughput: messages offered per second at paced rates and
  flat out, and whether every one is in the bag, in order (reliable QoS); the
  best rate without loss.

    python bench/bench_nodes.py [--seconds 5] [--round-trips 2000] [--messages 20000]

Everything runs on real DDS (Fast DDS) on this machine, in domain
``ROS_DOMAIN_ID`` (default 42), discovery kept on localhost.
"""
import argparse
import os
from pathlib import Path
import platform
import resource
import signal
import subprocess
import sys
import tempfile
import time

from bench_physics import write_results

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '42')

import rclpy  # noqa: E402
import rclpy.parameter  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402


def _cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _spin_for(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def _tick_statistics(ticks, seconds, cpu, steps=None) -> dict:
    intervals = np.diff(np.array(ticks)) * 1e3
    return {'ticks_per_s': len(ticks) / seconds,
            'steps_per_s': (steps / seconds) if steps is not None else None,
            'jitter_ms': {'p50': float(np.percentile(intervals, 50)),
                          'p99': float(np.percentile(intervals, 99)),
                          'max': float(np.max(intervals))},
            'cpu_percent': 100.0 * cpu / seconds}


def bench_timers(seconds: float, model_parameters=None) -> dict:
    """The model node at 1 kHz, and an empty 1 kHz timer, one after the other.

    ``model_parameters``: the node's parameters (a circuit's ``config_file``).
    """
    from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
    from pneumatic_suspension.nodes.ros_common import fast_executor
    results = {}
    for name in ('empty_timer', 'model_node'):
        rclpy.init()
        executor = fast_executor()      # the executor the nodes' main() uses
        ticks = []
        if name == 'empty_timer':
            node = Node('empty_timer')
            node.create_timer(1e-3, lambda: ticks.append(time.perf_counter()))
        else:
            node = PneumaticModelNode(namespace='/bench', parameter_overrides=[
                rclpy.parameter.Parameter(name, value=value)
                for name, value in (model_parameters or {}).items()])
            original = node._on_tick

            def timed_tick(original=original):
                ticks.append(time.perf_counter())
                original()
            node._timer.callback = timed_tick
        executor.add_node(node)
        _spin_for(executor, 0.5)            # warm up
        ticks.clear()
        steps_before = getattr(getattr(node, 'airspring', None), 'steps', 0)
        cpu_before, wall_before = _cpu_seconds(), time.perf_counter()
        _spin_for(executor, seconds)
        wall = time.perf_counter() - wall_before
        cpu = _cpu_seconds() - cpu_before
        steps = node.airspring.steps - steps_before if name == 'model_node' else None
        results[name] = _tick_statistics(ticks, wall, cpu, steps)
        if name == 'model_node':
            results[name]['overruns'] = node.airspring.overruns
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown()
    return results


def echo_main(joint_state: bool = False):
    """A bare echo node: every JointState answered with a WrenchStamped of the same stamp
    (one airspring's answer), or with ``joint_state`` a JointState of the same names and an
    effort each on airspring_forces (a circuit's: names in, forces out)."""
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
    rclpy.init()
    node = Node('echo', namespace='/echo')
    qos = qos_of(CONTRACT.topics['bellow_force'])
    if joint_state:
        publisher = node.create_publisher(JointState, 'airspring_forces', qos)

        def answer(message):
            out = JointState(name=list(message.name), position=list(message.position),
                             velocity=list(message.velocity),
                             effort=[1.0e5] * len(message.name))
            out.header.stamp = message.header.stamp
            publisher.publish(out)
    else:
        publisher = node.create_publisher(WrenchStamped, 'bellow_force', qos)

        def answer(message):
            out = WrenchStamped()
            out.header.stamp = message.header.stamp
            publisher.publish(out)
    node.create_subscription(JointState, 'bellow_displacement', answer,
                             qos_of(CONTRACT.topics['bellow_displacement']))
    try:
        rclpy.spin(node)
    except Exception:  # noqa: BLE001 -- stopped by the benchmark
        pass


def bench_round_trips(count: int, config_file=None, names=('airspring',),
                      burner: bool = False) -> dict:
    """Lockstep model node vs echo node, each in its own process; this process sends and waits.

    With a circuit's ``config_file``, the displacement carries ``names`` and the model
    node's answer is its ``airspring_forces``; the echo answers the same message types (a
    JointState of the names in, a JointState of their forces out). ``burner``: a process
    spinning a core beside them, as on a shared machine.
    """
    from geometry_msgs.msg import WrenchStamped
    from sensor_msgs.msg import JointState
    model = [sys.executable, '-m', 'pneumatic_suspension.nodes.pneumatic_model_node',
             '--ros-args', '-r', '__ns:=/lockstep', '-p', 'lockstep:=true']
    model_answer = ('bellow_force', WrenchStamped)
    if config_file:
        model += ['-p', f'config_file:={config_file}']
        model_answer = ('airspring_forces', JointState)
    echo = [sys.executable, __file__, '--echo'] + (['--echo-joint-state'] if config_file else [])
    servers = {
        'echo_node': (echo, '/echo', model_answer),
        'model_node_lockstep': (model, '/lockstep', model_answer),
    }
    results = {}
    spinning = subprocess.Popen([sys.executable, '-c', 'while True: pass']) if burner else None
    try:
        for name, server in servers.items():
            results[name] = _round_trips(count, names, *server)
    finally:
        if spinning is not None:
            spinning.kill()
            spinning.wait()
    return results


def _round_trips(count: int, names, command, namespace, answer) -> dict:
    """``count`` round trips to the server ``command`` (started here, stopped after)."""
    from sensor_msgs.msg import JointState
    from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of, seconds_to_stamp
    answer_topic, answer_type = answer
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('client')
    qos = qos_of(CONTRACT.topics['bellow_displacement'])
    publisher = node.create_publisher(JointState, f'{namespace}/bellow_displacement', qos)
    answers = []
    node.create_subscription(answer_type, f'{namespace}/{answer_topic}',
                             lambda m: answers.append(time.perf_counter()), qos)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    while publisher.get_subscription_count() == 0 or node.count_publishers(
            f'{namespace}/{answer_topic}') == 0:
        executor.spin_once(timeout_sec=0.05)
    latencies = []
    for k in range(count + 50):
        message = JointState(name=list(names), position=[0.0] * len(names),
                             velocity=[0.0] * len(names))
        message.header.stamp = seconds_to_stamp(1.0 + k * 1e-3)
        sent = time.perf_counter()
        publisher.publish(message)
        while len(answers) <= k:
            executor.spin_once(timeout_sec=1.0)
        if k >= 50:                 # the first ones include discovery and warm-up
            latencies.append((answers[k] - sent) * 1e6)
    process.send_signal(signal.SIGINT)
    process.wait(timeout=30)
    node.destroy_node()
    executor.shutdown()
    rclpy.shutdown()
    lat = np.array(latencies)
    return {'round_trip_us': {'p50': float(np.percentile(lat, 50)),
                              'p99': float(np.percentile(lat, 99)),
                              'max': float(np.max(lat))}, 'count': len(lat)}


def _record_at(rate_hz: float, messages: int) -> dict:
    """Publish ``messages`` at ``rate_hz`` (0: as fast as possible) to a recorder process."""
    from rclpy.duration import Duration
    from sensor_msgs.msg import FluidPressure
    from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
    from pneumatic_suspension.recording.reader import read_messages
    bag = Path(tempfile.mkdtemp()) / 'bag'
    process = subprocess.Popen(
        [sys.executable, '-m', 'pneumatic_suspension.nodes.recorder_node', '--ros-args',
         '-r', '__ns:=/rec', '-p', f'bag:={bag}'], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node('source')
    publisher = node.create_publisher(FluidPressure, '/rec/bellow_pressure',
                                      qos_of(CONTRACT.topics['bellow_pressure']))
    while publisher.get_subscription_count() == 0:
        rclpy.spin_once(node, timeout_sec=0.05)
    # One warm-up message acknowledged: the recorder's reader has matched too
    # (a writer can match a reader before the reader matches it).
    publisher.publish(FluidPressure(fluid_pressure=-1.0))
    publisher.wait_for_all_acked(Duration(seconds=30))
    message = FluidPressure()
    started = time.perf_counter()
    for k in range(messages):
        if rate_hz:
            while time.perf_counter() < started + k / rate_hz:
                pass
        message.fluid_pressure = float(k)
        publisher.publish(message)
    # The rate offered (publishing only); the acknowledgement wait that follows
    # includes a DDS heartbeat period, not the recorder's work.
    elapsed = time.perf_counter() - started
    acked = publisher.wait_for_all_acked(Duration(seconds=120))
    process.send_signal(signal.SIGINT)
    process.wait(timeout=60)
    node.destroy_node()
    rclpy.shutdown()
    recorded = [m.fluid_pressure for _, _, m in read_messages(bag) if m.fluid_pressure >= 0.0]
    return {'rate_hz': rate_hz, 'published': messages, 'recorded': len(recorded),
            'all_acked': acked, 'messages_per_s': messages / elapsed,
            'without_loss': recorded == [float(k) for k in range(messages)]}


def bench_recorder(messages: int) -> dict:
    """Recorder throughput: paced rates up, then flat out; the best rate without loss."""
    runs = [_record_at(rate, min(messages, int(rate * 3) if rate else messages))
            for rate in (1000.0, 5000.0, 10000.0, 20000.0, 0.0)]
    clean = [r['messages_per_s'] for r in runs if r['without_loss']]
    return {'runs': runs, 'best_without_loss_per_s': max(clean) if clean else 0.0}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=5.0, help='timer runs [s]')
    parser.add_argument('--round-trips', type=int, default=2000)
    parser.add_argument('--messages', type=int, default=20000, help='recorder load')
    parser.add_argument('--json', type=Path, default=Path('out/bench_nodes.json'))
    parser.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    parser.add_argument('--echo-joint-state', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.echo:
        return echo_main(args.echo_joint_state)
    print(f'machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, '
          f'Python {platform.python_version()}, ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}')
    timers = bench_timers(args.seconds)
    for name, r in timers.items():
        steps = f', {r["steps_per_s"]:.0f} steps/s' if r['steps_per_s'] else ''
        print(f'{name:24s} {r["ticks_per_s"]:7.1f} ticks/s{steps}, tick-to-tick '
              f'p50 {r["jitter_ms"]["p50"]:.3f} ms, p99 {r["jitter_ms"]["p99"]:.3f} ms, '
              f'max {r["jitter_ms"]["max"]:.3f} ms, CPU {r["cpu_percent"]:.0f} %'
              + (f', overruns {r["overruns"]}' if 'overruns' in r else ''))
    trips = bench_round_trips(args.round_trips)
    for name, r in trips.items():
        rt = r['round_trip_us']
        print(f'{name:24s} round trip p50 {rt["p50"]:.0f} us, p99 {rt["p99"]:.0f} us, '
              f'max {rt["max"]:.0f} us ({r["count"]} trips)')
    recorder = bench_recorder(args.messages)
    for r in recorder['runs']:
        rate = f'{r["rate_hz"]:.0f}/s' if r['rate_hz'] else 'flat out'
        print(f'{"recorder_node":24s} offered {rate:>9s}: {r["messages_per_s"]:7.0f} messages/s, '
              f'{r["recorded"]} of {r["published"]} recorded'
              + (' (no loss)' if r['without_loss'] else ' (LOSS)'))
    print(f'{"recorder_node":24s} best rate without loss: '
          f'{recorder["best_without_loss_per_s"]:.0f} messages/s')
    write_results(args.json, {'timers': timers, 'round_trips': trips, 'recorder': recorder})
    return 0


if __name__ == '__main__':
    sys.exit(main())
