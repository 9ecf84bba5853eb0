"""The offline ride's inner loop in one compiled call: the coach and its circuit stepped
together, a chunk of the track at a time.

:func:`.ride.ride` steps the coach and its airsprings' model in turn, a step at a
time, as the model node's lockstep does. In Python that costs more than the two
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

A circuit whose bellows' areas are tabulated keeps the Python loop (:func:`fused_loop`
returns None): its area's PCHIP is scipy's, not a kernel.
"""
from functools import lru_cache
from pathlib import Path
from typing import Optional

import numpy as np

from ..physics._jit import cached_module, kernel_identity, kernel_name

_TEMPLATE = Path(__file__).with_name('_ride_loop_template.py')
#: The loop's status of a step it did not take (``_ride_loop_template.NOT_TAKEN``).
NOT_TAKEN = 1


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
        self.link, self.circuit_link, self._members = link, circuit_link, members
        stepper = circuit_link.stepper
        chambers, areas = circuit_link.circuit._constant_areas
        index = circuit_link.force_index
        self._circuit_fixed = (
            circuit_link.pairs.astype(np.int64), chambers[index], areas[index],
            float(circuit_link.circuit.atmospheric_pressure_Pa), *stepper.step_arguments)
        self._x_new, self._motion = np.empty_like(stepper.x), np.empty(
            circuit_link.circuit.input_size)
        self._stroke = np.array(circuit_link.stroke, dtype=float)
        airsprings = len(circuit_link.names)
        self._work = tuple(np.zeros(airsprings) for _ in range(4))
        if members:
            steppers = [s for _, _, _, s in members]
            first = steppers[0]
            self._module = _loop_module(stepper.compiled_step, first.compiled_step,
                                        members[0][2].force_kernel)
            self._member_fixed = (
                np.stack([m.parameters[0] for _, _, m, _ in members]),
                np.stack([m.force_row for _, _, m, _ in members]), *first.step_arguments[1:])
            self._places = np.array([k for k, _, _, _ in members], dtype=np.int64)
        else:
            self._module = _loop_module(stepper.compiled_step)

    def advance(self, run) -> bool:
        """Step ``run`` (a :class:`.ride.CoachOnTrack`) and the link from its step
        ``run.k`` to the end of that step's chunk of track drive; returns True if it
        stopped at a step it could not take (``run.k``, for Python to take)."""
        first_drive, drive = run.drive_rows(run.k)
        last = run.chunk_end
        link, stepper = self.circuit_link, self.circuit_link.stepper
        coach = run.coach
        state = np.array(run.state)                   # the loop steps it in place
        coach_arrays = (state, coach._phi, coach._airspring_drive, coach.airspring_rows,
                        run.stop_constants)
        previous = np.array(link._motion)
        circuit = (stepper.x, self._x_new, previous, self._motion, *self._circuit_fixed)
        clock = np.array([stepper.t, link.step_s])
        records = (run.states, run.forces, run.pneumatic)
        work = (*self._work, np.empty_like(state))
        begin, position = run.k, np.array([run.k])
        arguments = (begin, last, run.steps, first_drive, clock, position, self._stroke,
                     coach_arrays, drive, circuit)
        members = previous_members = None
        if self._members:
            members, previous_members = self._member_state()
            arguments += (members,)
        try:
            stopped_at, status = (self._module.ride_members if members else
                                  self._module.ride_circuit)(*arguments, records, work)
        except ArithmeticError:            # a kernel divided by zero: Python takes the step
            stopped_at, status = int(position[0]), NOT_TAKEN
        if members:
            self._put_members(members, previous_members, clock[0])
        # Every step taken but the first of the run (k = 0) is a step of the models.
        stepped = stopped_at - begin - (1 if begin == 0 < stopped_at else 0)
        stepper.t, stepper.steps = float(clock[0]), stepper.steps + stepped
        link._motion = previous
        run.state, run.k = state, int(stopped_at)
        return bool(status)

    def _member_state(self) -> tuple:
        """The monolithic models' states and motions, stacked for the loop."""
        x = np.array([s.x for _, _, _, s in self._members])
        previous = np.array([self.link._motion[name] for _, name, _, _ in self._members])
        members = (self._places, x, np.empty_like(x), previous, np.empty_like(previous),
                   *self._member_fixed)
        return members, previous

    def _put_members(self, members, previous, t: float) -> None:
        """The loop's states and motions back into the models' steppers and the link."""
        x = members[1]
        for m, (_, name, _, stepper) in enumerate(self._members):
            stepper.x, stepper.t = x[m].copy(), t
            self.link._motion[name] = previous[m].copy()


    # -- the parts alone, for the benchmark (bench/bench_ride.py) --------------------------
    def replay_models(self, crushing, rate) -> int:
        """The link's models' compiled steps alone (no coach, no forces), from copies of
        their states, over a ride's airspring crushings and rates (steps x airsprings,
        [m], [m/s]); returns the steps taken."""
        link, stepper = self.circuit_link, self.circuit_link.stepper
        motions = np.zeros((len(crushing), link.circuit.input_size))
        motions[:, 2 * link.pairs], motions[:, 2 * link.pairs + 1] = crushing, rate
        circuit = (stepper.x.copy(), self._x_new, None, None, *self._circuit_fixed)
        steps = self._module.replay_circuit(motions, np.array([0.0, link.step_s]), circuit)
        if self._members:
            members, _ = self._member_state()
            ends = np.stack([crushing[:, self._places], rate[:, self._places]], axis=-1)
            steps = min(steps, self._module.replay_members(
                np.ascontiguousarray(ends), np.array([0.0, link.step_s]), members))
        return int(steps)

    def replay_coach(self, run, forces) -> None:
        """The coach's compiled exact step alone over ``run`` (a fresh
        :class:`.ride.CoachOnTrack`), the airsprings' forces ``forces`` (steps x
        airsprings [N], a ride's record) held over each step."""
        coach = run.coach
        state = np.array(run.state)
        arrays = (state, coach._phi, coach._airspring_drive)
        forces = np.ascontiguousarray(forces, dtype=float)
        scratch = np.empty_like(state)
        k = 0
        while k < run.steps - 1:
            first, drive = run.drive_rows(k)
            last = min(run.chunk_end, run.steps - 1)
            self._module.replay_coach(k, last, first, arrays, drive, forces, scratch)
            k = last


def fused_loop(link) -> Optional[FusedLoop]:
    """The compiled loop for ``link`` (a :class:`.ride.CircuitLink` or
    :class:`.ride.MonolithicLink`), or None where it cannot stand in for the Python loop:
    a tabulated bellow's area, a model not stepped by ROS2."""
    circuit_link = getattr(link, 'circuit_link', link)
    members = list(getattr(link, '_members', ()))
    steppers = [circuit_link.stepper] + [s for _, _, _, s in members]
    if circuit_link.circuit._constant_areas is None or any(
            s.compiled_step is None for s in steppers):
        return None
    if members and len({(type(m), s.compiled_step) for _, _, m, s in members}) > 1:
        return None                        # one kind of model beside the circuit
    return FusedLoop(link, circuit_link, members)
