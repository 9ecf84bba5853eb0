"""What a recorder loses when it is killed, and whether a signal always leaves a valid bag.

    python bench/crash_trials.py [--trials 10] [--json out/crash_trials.json]

Each trial starts ``recorder_node`` in its own process, publishes numbered
``JointState`` samples to it at 1 kHz from this process, and then:

* **kill -9** at a random moment 1 to 4 s into the stream; ``reindex``; the
  loss is the samples published before the kill that the bag does not hold,
  in seconds of the stream (at 1 kHz);
* **SIGINT**, **SIGTERM**: the exit status, and whether the bag opens in
  rosbags with every sample the recorder acknowledged.

Prints a table; docs/robustness.md quotes one run.
"""
import argparse
import json
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import tempfile
import time

import rclpy
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState

from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
from pneumatic_suspension.recording.reindex import reindex

RATE_HZ = 1000.0


class Streamer:
    """A recorder process and this process's 1 kHz publisher of numbered samples."""

    def __init__(self, bag: Path, domain: int, namespace: str):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node('streamer', context=self.context, namespace=namespace)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        spec = CONTRACT.topics['bellow_displacement']
        self.publisher = self.node.create_publisher(JointState, spec.name, qos_of(spec))
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        self.process = subprocess.Popen(
            [sys.executable, '-m', 'pneumatic_suspension.nodes.recorder_node', '--ros-args',
             '-r', f'__ns:={namespace}', '-p', f'bag:={bag}'],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.sent = 0
        self.spin_until(lambda: self.publisher.get_subscription_count() == 1, 60.0)
        self.timer = self.node.create_timer(1.0 / RATE_HZ, self._publish)

    def _publish(self):
        message = JointState(name=['airspring'], position=[float(self.sent)], velocity=[0.0])
        self.publisher.publish(message)
        self.sent += 1

    def spin_until(self, condition, timeout_s: float):
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError('the recorder did not come up')
            self.executor.spin_once(timeout_sec=0.01)

    def stream_for(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        self.node.destroy_timer(self.timer)

    def stop(self, number) -> tuple:
        self.process.send_signal(number)
        _, stderr = self.process.communicate(timeout=60)
        self.node.destroy_node()
        self.executor.shutdown()
        self.context.try_shutdown()
        return self.process.returncode, stderr


def _positions(bag: Path) -> list:
    with AnyReader([bag]) as reader:
        return [reader.deserialize(raw, c.msgtype).position[0] for c, _, raw in reader.messages()]


def kill_trial(directory: Path, domain: int, trial: int, rng) -> dict:
    bag = directory / f'kill{trial}'
    streamer = Streamer(bag, domain, f'/crash_{os.getpid()}_{trial}')
    after_s = rng.uniform(1.0, 4.0)
    streamer.stream_for(after_s)
    sent = streamer.sent
    streamer.stop(signal.SIGKILL)
    repairs = reindex(bag)
    positions = _positions(bag)
    in_order = positions == [float(k) for k in range(len(positions))]
    return {'killed_after_s': after_s, 'sent': sent, 'recovered': len(positions),
            'lost_s': (sent - len(positions)) / RATE_HZ, 'in_order': in_order,
            'rewritten_files': sum(not r.complete for r in repairs)}


def signal_trial(directory: Path, domain: int, trial: int, number) -> dict:
    bag = directory / f'{number.name}{trial}'
    streamer = Streamer(bag, domain, f'/signal_{os.getpid()}_{trial}_{number.name}')
    streamer.stream_for(1.0)
    acknowledged = streamer.publisher.wait_for_all_acked(Duration(seconds=10))
    sent = streamer.sent
    status, stderr = streamer.stop(number)
    try:
        positions = _positions(bag)
        valid = positions == [float(k) for k in range(sent)] and acknowledged
    except Exception:  # noqa: BLE001 -- any failure to open is an invalid bag
        valid = False
    return {'signal': number.name, 'status': status, 'valid_bag': valid,
            'traceback': 'Traceback' in stderr}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=10, help='trials of each kind')
    parser.add_argument('--json', type=Path, help='write the trials as JSON')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    domain = 150 + os.getpid() % 50
    rng = random.Random(args.seed)
    with tempfile.TemporaryDirectory() as directory:
        kills = [kill_trial(Path(directory), domain, k, rng) for k in range(args.trials)]
        signals = [signal_trial(Path(directory), domain, k, number)
                   for number in (signal.SIGINT, signal.SIGTERM) for k in range(args.trials)]
    lost = sorted(k['lost_s'] for k in kills)
    print(f'kill -9, {len(kills)} trials at 1 kHz: lost {lost[0]:.3f} s min, '
          f'{lost[len(lost) // 2]:.3f} s median, {lost[-1]:.3f} s max; every bag reindexed '
          f'and in order: {all(k["in_order"] for k in kills)}')
    for k in kills:
        print(f'  killed after {k["killed_after_s"]:.2f} s: {k["sent"]} sent, '
              f'{k["recovered"]} recovered, {k["lost_s"]:.3f} s lost')
    for name in ('SIGINT', 'SIGTERM'):
        runs = [s for s in signals if s['signal'] == name]
        print(f'{name}: {sum(s["status"] == 0 for s in runs)}/{len(runs)} exit 0, '
              f'{sum(s["valid_bag"] for s in runs)}/{len(runs)} valid bags with every sample, '
              f'{sum(s["traceback"] for s in runs)} tracebacks')
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({'kill': kills, 'signals': signals}, indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
