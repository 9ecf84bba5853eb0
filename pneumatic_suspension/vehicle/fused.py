"""The offline ride's inner loop in one compiled call: the coach and its circuit stepped
together, a chunk of the track at a time.

:func:`.ride.ride` steps the coach and its airsprings' model in turn, a step at a
time, as the model node's lockstep does. In Python that cost more than the two
compiled steps it calls (measured on the car, Fanno differential pipes: about 15 us
for the circuit's step, 8 for the coach's, and as much again of Python between them:
the motion's products, the stepper's checks, the forces, the records). Here the same
step, the coach's exact step, the crushings and rates handed to the circuit, the
circuit's ROS2 step and its bellows' forces (Eq. 3), the monolithic models' beside it,
the stops' forces and the records, is one compiled loop
(``_ride_loop_template.py``), called once per :data:`.ride.CHUNK_STEPS` steps.

It shares its state with the Python objects it stands in for (the coach's state and
records in :class:`.ride.CoachOnTrack`, each model's in its stepper and link), so that
a step it cannot take (a crushing outside the stroke, a step that is not physical) is
handed back to Python whole: :func:`.ride.ride` takes that one step as before (a retry
in substeps, or the sentence that stops the run) and the loop goes on after it.

A tabulated bellow's area is its table's PCHIP evaluated in the loop as scipy evaluates
it (:func:`~..physics.numerics.splines.ppoly_value`): the same numbers.
"""
from functools import lru_cache
from pathlib import Path
from typing import NamedTuple, Optional

import numpy as np

from ..physics._jit import cached_module, kernel_identity, kernel_name
from ..physics.numerics.steppers import StepArguments

_TEMPLATE = Path(__file__).with_name('_ride_loop_template.py')


# -- what the loop takes: named, as the compiled code reads it ---------------------------

class LoopCoach(NamedTuple):
    """The coach's side (:class:`.ride.CoachOnTrack`, :class:`.coach.Coach`)."""
    state: np.ndarray              # (x, x'), stepped in place
    transition: np.ndarray         # Phi of the exact step (states x states)
    airspring_drive: np.ndarray    # what each airspring's force adds to a step (states x 4)
    airspring_rows: np.ndarray     # crushings from the displacements (4 x dofs)
    stops: np.ndarray              # [emergency clearance, extension clearance, stiffness]


class LoopCircuit(NamedTuple):
    """The circuit's side (:class:`.ride.CircuitLink`): its state and motions, where the
    coach's airsprings are in its inputs and forces, and its step's arguments."""
    x: np.ndarray                  # its stepper's state, stepped in place
    x_new: np.ndarray              # a step's result, until the step is taken
    previous: np.ndarray           # the motion the next step starts from
    motion: np.ndarray             # the motion it steps to
    pairs: np.ndarray              # per airspring, its input pair
    lowest: np.ndarray             # per airspring, its bellow's stroke [m]
    highest: np.ndarray
    force_chambers: np.ndarray     # per airspring, its bellow's chamber
    areas: np.ndarray              # per airspring, its bellow's effective area [m^2] (or 0:)
    area_points: np.ndarray        # its table's points (0: the constant area)
    area_pairs: np.ndarray         # the input pair whose crushing the table reads
    area_breaks: np.ndarray        # the table's curve (BellowTable.area_spline)
    area_coefficients: np.ndarray
    chambers: np.ndarray           # the circuit's chamber rows (parameters[0])
    gas_constant: float            # R [J/(kg K)]
    atmospheric_Pa: float
    step: StepArguments


class LoopMembers(NamedTuple):
    """The monolithic models beside the circuit (:class:`.ride.MonolithicLink`), one row
    each: one kind of model, so one compiled step and one force kernel for all."""
    places: np.ndarray             # each one's airspring in the coach's order
    x: np.ndarray                  # states (members x 2), stepped in place
    x_new: np.ndarray
    previous: np.ndarray           # motions (members x 2)
    motion: np.ndarray
    parameters: np.ndarray         # each one's parameters[0] (members x its length)
    force_rows: np.ndarray         # each one's force_row
    step: StepArguments            # the first one's; its parameters unused


class LoopRecords(NamedTuple):
    """What a step records (:class:`.ride.CoachOnTrack`'s arrays, steps x ...)."""
    states: np.ndarray
    forces: np.ndarray             # the airsprings' with the stops' [N]
    pneumatic: np.ndarray          # the models' alone [N]


class LoopWork(NamedTuple):
    """Scratch of a step: per airspring its crushing, rate, pneumatic and total force; per
    coach state one float."""
    crushing: np.ndarray
    rate: np.ndarray
    pneumatic: np.ndarray
    total: np.ndarray
    scratch: np.ndarray


@lru_cache(maxsize=None)
def _loop_module(circuit_step, member_step=None, member_force=None):
    """A module of ``_ride_loop_template.py``'s source bound to these steps (cached on
    disk: :func:`~..physics._jit.cached_module`)."""
    kernels = (circuit_step, member_step, member_force)
    names = ', '.join(str(kernel_name(k)) for k in kernels)
    module = cached_module(f'# {names}: written by vehicle.fused from _ride_loop_template.py\n'
                           + _TEMPLATE.read_text(), kernel_identity(*kernels))
    module.circuit_step, module.member_step, module.member_force = kernels
    return module


class FusedLoop:
    """The compiled loop of one ride's link (a :class:`.ride.CircuitLink` or
    :class:`.ride.MonolithicLink`): :meth:`advance` steps a :class:`.ride.CoachOnTrack`
    and the link together. Build it with :func:`fused_loop`."""

    def __init__(self, link, circuit_link, members):
        self.link, self.circuit_link, self.members = link, circuit_link, members
        stepper, circuit = circuit_link.stepper, circuit_link.circuit
        bellows, index = circuit.bellow_areas, circuit_link.force_index
        low, high = circuit_link.strokes
        # What the circuit's side holds from one call to the next (its state and motion are
        # the link's, read anew each call: Python may have stepped them).
        self._circuit = dict(
            x_new=np.empty_like(stepper.x), motion=np.empty(circuit.input_size),
            pairs=circuit_link.pairs.astype(np.int64), lowest=low, highest=high,
            force_chambers=bellows.chambers[index], areas=bellows.areas[index],
            area_points=bellows.points[index], area_pairs=bellows.pairs[index],
            area_breaks=bellows.breaks[index], area_coefficients=bellows.coefficients[index],
            chambers=circuit.parameters[0], gas_constant=float(circuit.parameters[5][0]),
            atmospheric_Pa=float(circuit.atmospheric_pressure_Pa))
        self._work = LoopWork(*(np.zeros(len(circuit_link.names)) for _ in range(4)),
                              scratch=np.empty(0))          # sized to the coach's state
        kernels = (stepper.compiled_step,)
        if members:
            kernels += (members[0][3].compiled_step, members[0][2].force_kernel)
            self._places = np.array([k for k, _, _, _ in members], dtype=np.int64)
        self._module = _loop_module(*kernels)

    def prepare(self, run) -> None:
        """Load (or compile) the loop before a run is timed: a call that takes no step."""
        self.advance(run, last=run.k)

    def advance(self, run, last: Optional[int] = None) -> bool:
        """Step ``run`` (a :class:`.ride.CoachOnTrack`) and the link from its step
        ``run.k`` to ``last`` (by default the end of that step's chunk of track drive);
        returns True if it stopped at a step it could not take (``run.k``, for Python to
        take)."""
        first_drive, drive = run.drive_rows(run.k)
        last = run.chunk_end if last is None else last
        circuit_link, stepper = self.circuit_link, self.circuit_link.stepper
        coach = LoopCoach(np.array(run.state), run.coach.transition_matrix,
                          run.coach.airspring_drive, run.coach.airspring_rows,
                          run.stop_constants)
        circuit = LoopCircuit(stepper.x, previous=np.array(circuit_link.previous_motion),
                              step=stepper.step_arguments, **self._circuit)
        clock = np.array([stepper.t, circuit_link.step_s])
        records = LoopRecords(run.states, run.forces, run.pneumatic)
        work = self._work._replace(scratch=np.empty_like(coach.state))
        begin, position = run.k, np.array([run.k])
        head = (begin, last, run.steps, first_drive, clock, position, coach, drive, circuit)
        members = self._member_state() if self.members else None
        try:
            if members is None:
                stopped_at, status = self._module.ride_circuit(*head, records, work)
            else:
                stopped_at, status = self._module.ride_members(*head, members, records, work)
        except ArithmeticError:            # a kernel divided by zero: Python takes the step
            stopped_at, status = int(position[0]), self._module.NOT_TAKEN
        # Every step taken but the first of the run (k = 0) is a step of the models.
        stepped = stopped_at - begin - (1 if begin == 0 < stopped_at else 0)
        stepper.t, stepper.steps = float(clock[0]), stepper.steps + stepped
        circuit_link.previous_motion = circuit.previous
        if members is not None:
            self._put_members(members, float(clock[0]), stepped)
        run.state, run.k = coach.state, int(stopped_at)
        return status == self._module.NOT_TAKEN

    def _member_state(self) -> LoopMembers:
        """The monolithic models' states, motions and parameters, stacked for the loop (read
        anew each call, as Python reads them)."""
        x = np.array([s.x for _, _, _, s in self.members])
        previous = np.array([self.link.previous_motions[name]
                             for _, name, _, _ in self.members])
        return LoopMembers(self._places, x, np.empty_like(x), previous,
                           np.empty_like(previous),
                           np.stack([m.parameters[0] for _, _, m, _ in self.members]),
                           np.stack([m.force_row for _, _, m, _ in self.members]),
                           self.members[0][3].step_arguments)

    def _put_members(self, members: LoopMembers, t: float, stepped: int) -> None:
        """The loop's states and motions back into the models' steppers and the link."""
        for m, (_, name, _, stepper) in enumerate(self.members):
            stepper.x, stepper.t = members.x[m].copy(), t
            stepper.steps += stepped
            self.link.previous_motions[name] = members.previous[m].copy()

    # -- the parts alone, for the benchmark (bench/bench_ride.py) --------------------------
    def replay_models(self, crushing, rate) -> int:
        """The link's models' compiled steps alone (no coach, no forces), from copies of
        their states, over a ride's airspring crushings and rates (steps x airsprings,
        [m], [m/s]); returns the steps taken."""
        link, stepper = self.circuit_link, self.circuit_link.stepper
        motions = np.zeros((len(crushing), link.circuit.input_size))
        motions[:, 2 * link.pairs], motions[:, 2 * link.pairs + 1] = crushing, rate
        circuit = LoopCircuit(stepper.x.copy(), previous=motions[0], step=stepper.step_arguments,
                              **self._circuit)
        steps = self._module.replay_circuit(motions, np.array([0.0, link.step_s]), circuit)
        if self.members:
            members = self._member_state()._replace(x=np.array(
                [s.x for _, _, _, s in self.members]))
            ends = np.stack([crushing[:, self._places], rate[:, self._places]], axis=-1)
            steps = min(steps, self._module.replay_members(
                np.ascontiguousarray(ends), np.array([0.0, link.step_s]), members))
        return int(steps)

    def replay_coach(self, run, forces, drives) -> None:
        """The coach's compiled exact step alone over ``run`` (a fresh
        :class:`.ride.CoachOnTrack`), the airsprings' forces ``forces`` (steps x
        airsprings [N], a ride's record) held over each step; ``drives``: the track's
        drive of each chunk, ``(first, last, rows)`` (:func:`track_drives`)."""
        coach = LoopCoach(np.array(run.state), run.coach.transition_matrix,
                          run.coach.airspring_drive, run.coach.airspring_rows,
                          run.stop_constants)
        forces = np.ascontiguousarray(forces, dtype=float)
        scratch = np.empty_like(coach.state)
        for first, last, rows in drives:
            self._module.replay_coach(first, last, first, coach, rows, forces, scratch)


def track_drives(run) -> list:
    """``(first, last, rows)`` of each chunk of ``run``'s track drive (a fresh
    :class:`.ride.CoachOnTrack`), computed before a benchmark times the coach's steps."""
    drives, k = [], 0
    while k < run.steps - 1:
        first, rows = run.drive_rows(k)
        last = min(run.chunk_end, run.steps - 1)
        drives.append((first, last, rows))
        k = last
    return drives


def fused_loop(link) -> Optional[FusedLoop]:
    """The compiled loop for ``link`` (a :class:`.ride.CircuitLink` or
    :class:`.ride.MonolithicLink`), or None where it cannot stand in for the Python loop:
    a model not stepped by ROS2."""
    circuit_link = getattr(link, 'circuit_link', link)
    members = list(getattr(link, 'members', ()))
    steppers = [circuit_link.stepper] + [s for _, _, _, s in members]
    if any(s.compiled_step is None for s in steppers):
        return None
    if members and len({(type(m), s.compiled_step) for _, _, m, s in members}) > 1:
        return None                        # one kind of model beside the circuit
    return FusedLoop(link, circuit_link, members)
