"""Replay: a model run offline over the displacement recorded in a bag, results written as a bag.

Each recorded ``JointState`` sample advances the model to its stamp, as the
pneumatic-model node does in lockstep, as fast as the machine goes; the
output bag holds the input samples and the outputs on the contract's topics,
in the input topic's namespace, stamped as the samples.
"""
from dataclasses import dataclass
from pathlib import Path
import time
from typing import Optional

from rclpy.serialization import serialize_message
from rclpy.time import Time

from .nodes.messages import OUTPUT_TOPICS, output_messages
from .nodes.ros_common import CONTRACT
from .physics.model import Model
from .realtime import RealTimeAirspring
from .recording import BagError
from .recording.reader import joint_state_topic, read_records
from .recording.writer import BagWriter

JOINT_STATE = 'sensor_msgs/msg/JointState'


@dataclass
class ReplayResult:
    samples: int
    simulated_s: float
    wall_s: float
    summary: str

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s else float('inf')


def replay(bag: Path, out: Path, model: Model, topic: Optional[str] = None,
           airspring_name: str = '', step_s: float = 1e-3, frame_id: str = 'airspring',
           progress=None) -> ReplayResult:
    """Run ``model`` over the displacement samples of ``bag``; write ``out``."""
    bag, out = Path(bag), Path(out)
    topic = topic or joint_state_topic(bag)
    namespace = topic.rsplit('/', 1)[0]
    # The samples' own bytes go to the output bag: the input is reproduced exactly.
    records = [(data, message) for _, _, data, message in read_records(bag, topics=[topic])]
    samples = [message for _, message in records]
    if not samples:
        raise BagError(f'{bag}: no message on {topic}')
    airspring = RealTimeAirspring(model, step_s)
    started = time.perf_counter()
    first_ns = None
    with BagWriter(out) as writer:
        writer.add_topic(topic, JOINT_STATE)
        for name in OUTPUT_TOPICS:
            writer.add_topic(f'{namespace}/{name}', CONTRACT.topics[name].type)
        for k, sample in enumerate(samples):
            stamp_ns = sample.header.stamp.sec * 10**9 + sample.header.stamp.nanosec
            first_ns = stamp_ns if first_ns is None else first_ns
            index = list(sample.name).index(airspring_name) if airspring_name else 0
            velocity = sample.velocity[index] if len(sample.velocity) > index else 0.0
            airspring.lockstep((stamp_ns - first_ns) * 1e-9, sample.position[index], velocity)
            stamp = Time(nanoseconds=stamp_ns).to_msg()
            writer.write(topic, records[k][0], stamp_ns)
            for name, message in output_messages(airspring.outputs(), stamp, frame_id).items():
                writer.write(f'{namespace}/{name}', serialize_message(message), stamp_ns)
            if progress and k % 1000 == 0:
                progress(k / len(samples))
    return ReplayResult(len(samples), airspring.t, time.perf_counter() - started,
                        writer.summary())
