"""Replay: a model run offline over the displacement recorded in a bag, results written as a bag.

Each recorded ``JointState`` sample advances the model to its stamp, as the
pneumatic-model node does in lockstep, as fast as the machine goes; the
output bag holds the input samples and the outputs on the contract's topics,
in the input topic's namespace, stamped as the samples.
"""
from dataclasses import dataclass
import math
from pathlib import Path
import shutil
import time
from typing import Optional

from rclpy.serialization import serialize_message
from rclpy.time import Time

from ..compilation import announced, exercise
from ..interfaces import SelectionError, stamp_nanoseconds
from ..nodes.messages import AirspringOutputs, CircuitOutputs
from ..nodes.ros_common import CONTRACT
from ..physics.model import Model
from ..realtime.model import RealTimeModel
from ..recording import BagError
from ..recording.reader import JOINT_STATE, joint_state_topic, read_records
from ..recording.writer import BagWriter



@dataclass
class ReplayResult:
    samples: int
    simulated_s: float
    wall_s: float
    summary: str
    #: Samples the model refused (their outputs are not in the bag), and why the first was.
    refused: int = 0
    first_refusal: Optional[str] = None

    @property
    def real_time_factor(self) -> float:
        return self.simulated_s / self.wall_s if self.wall_s else float('inf')


def replay(bag: Path, out: Path, model: Model, topic: Optional[str] = None,
           airspring_name: str = '', step_s: float = 1e-3, frame_id: str = 'airspring',
           progress=None, vehicle=None, say=None) -> ReplayResult:
    """Run ``model`` over the displacement samples of ``bag``; write ``out``.

    One airspring's entry (``airspring_name``, the first if empty) and its
    topics, or with ``vehicle`` (a
    :class:`~pneumatic_suspension.configuration.VehicleCircuit`, whose circuit ``model`` is)
    every airspring of the car by name, and its ``circuit_state`` and
    ``airspring_forces``, as the model node publishes them. Samples the
    model refuses (:meth:`RealTimeModel.lockstep`: outside the stroke,
    stamps not increasing) are copied without outputs, and counted; samples
    with a non-finite number are left out. A replay that fails or is
    interrupted writes nothing: ``out`` is removed. The model is compiled
    first (:mod:`.compilation`; ``say`` hears of it if it takes long), so the
    real-time factor is the replay's own.
    """
    bag, out = Path(bag), Path(out)
    topic = joint_state_topic(bag, topic or '')
    # The samples' own bytes go to the output bag: the input is reproduced exactly.
    records = [(data, message) for _, _, data, message in read_records(bag, topics=[topic])]
    if not records:
        raise BagError(f'{bag}: no message on {topic}')
    io = AirspringOutputs(airspring_name) if vehicle is None else CircuitOutputs(vehicle)
    with announced(say or (lambda line: None), 'compiling the model\'s kernels'):
        exercise(model, step_s, io.checked_outputs)
    started = time.perf_counter()
    writer = BagWriter(out)         # refuses an existing directory: only ours is removed below
    try:
        with writer:
            airspring, refusals = _Replay(writer, topic, model, io, step_s,
                                          frame_id).run(records, bag, progress)
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    return ReplayResult(len(records), airspring.t, time.perf_counter() - started,
                        writer.summary(), len(refusals), refusals[0] if refusals else None)


@dataclass
class _Replay:
    """The lockstep loop of :func:`replay`: samples in, the samples and the outputs out."""

    writer: BagWriter
    topic: str
    model: Model
    #: What the samples are read as and the outputs written as (one airspring, a circuit).
    io: object
    step_s: float
    frame_id: str

    def run(self, records, bag, progress=None) -> tuple:
        """Replay ``records`` (``(bytes, message)``); returns the airspring and the refusals."""
        namespace = self.topic.rsplit('/', 1)[0]
        self.writer.add_topic(self.topic, JOINT_STATE)
        for name in self.io.output_topics:
            self.writer.add_topic(f'{namespace}/{name}', CONTRACT.topics[name].type)
        airspring = RealTimeModel(self.model, self.step_s)
        refusals, first_ns = [], None
        for k, (data, sample) in enumerate(records):
            try:
                z, z_dot = self.io.select(sample)
            except SelectionError as error:
                raise BagError(f'{bag}: {self.topic} sample {k}: {error}') from None
            stamp_ns = stamp_nanoseconds(sample.header.stamp)
            if stamp_ns < 0:
                refusals.append(f'sample {k}: stamp {stamp_ns} ns is before 1970')
                continue
            if not all(math.isfinite(v) for v in (*sample.position, *sample.velocity,
                                                  *sample.effort)):
                refusals.append(f'sample {k}: not finite, left out of the output bag')
                continue        # no NaN is written, not even as a copy of the input
            first_ns = stamp_ns if first_ns is None else first_ns
            self.writer.write(self.topic, data, stamp_ns)
            refusal = airspring.lockstep((stamp_ns - first_ns) * 1e-9, z, z_dot)
            outputs, problem = (None, refusal) if refusal else self.io.checked_outputs(airspring)
            if problem is not None:
                refusals.append(f'sample {k}: {problem}')
                continue
            stamp = Time(nanoseconds=stamp_ns).to_msg()
            for name, message in self.io.messages(outputs, airspring.inputs, stamp,
                                                  self.frame_id):
                self.writer.write(f'{namespace}/{name}', serialize_message(message), stamp_ns)
            if progress and k % 1000 == 0:
                progress(k / len(records))
        return airspring, refusals
