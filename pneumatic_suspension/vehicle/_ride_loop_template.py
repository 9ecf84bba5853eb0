"""The offline ride's inner loop compiled as one: the source that :func:`.fused.fused_loop`
compiles for each set of steps.

Not used as it stands: ``circuit_step``, ``member_step`` and ``member_force`` below are
placeholders. ``fused_loop`` writes this file again, under a name of its own per set of
kernels, into the cache directory (:func:`~..physics._jit.cached_module`), binds them to
the circuit's compiled ROS2 step and, for the monolithic models, theirs and their force
kernel, so that numba caches these loops on disk like the steps themselves.

One step ``k`` of :func:`ride_circuit` (and :func:`ride_members`) is what
:func:`.ride.ride` does in Python with :meth:`.ride.CircuitLink.answer` (and
:meth:`.ride.MonolithicLink.answer`) and :meth:`.ride.CoachOnTrack.take`: the
airsprings' crushings and rates from the coach's state, the circuit (and each monolithic
model) stepped from the previous step's motion to this one's (the lockstep's protocol),
the bellows' forces (Eq. 3), the stops' forces beside them, the record of step ``k``, and
the coach's exact step to ``k + 1`` with those forces held (:meth:`.coach.Coach.fast_step`).
The same arithmetic, in loops instead of numpy's products: the same numbers to round-off.

A step it cannot take as it stands (a crushing outside the stroke, a model's step that
is not physical, or that raises: numba's division by zero) it does not take: it returns
that step's index with nothing of it applied (or leaves it in ``position`` as it
raises), and Python takes that one step as before (its retry in substeps, or its
sentence), so that a refusal says what it always said.
"""
from numba import njit

from pneumatic_suspension.physics.components.chamber import chamber_volume

#: The circuit's ROS2 step (:attr:`~..physics.numerics.steppers.FixedStepStepper.compiled_step`):
#: bound by fused_loop.
circuit_step = None
#: The monolithic model's ROS2 step and its force kernel
#: (``force(parameters_row, force_row, x, crushing)``): bound by fused_loop for the models
#: that have members.
member_step = None
member_force = None

#: What a call returns beside the step it stopped at: every step taken, or the first that
#: was not (Python takes it).
DONE, NOT_TAKEN = 0, 1


@njit(cache=True, _nrt=False, inline='always')
def airspring_motion(rows, state, crushing, rate):
    """Each airspring's crushing [m] and rate [m/s] from the coach's state (rows 4 x 10)."""
    dofs = rows.shape[1]
    for i in range(rows.shape[0]):
        z, z_dot = 0.0, 0.0
        for j in range(dofs):
            z += rows[i, j] * state[j]
            z_dot += rows[i, j] * state[dofs + j]
        crushing[i], rate[i] = z, z_dot


@njit(cache=True, _nrt=False, inline='always')
def within_stroke(crushing, stroke):
    """Whether every crushing is inside ``stroke`` ``[lowest, highest]`` [m] (False for NaN)."""
    for i in range(crushing.shape[0]):
        if not (stroke[0] <= crushing[i] <= stroke[1]):
            return False
    return True


@njit(cache=True, _nrt=False, inline='always')
def circuit_answer(first, t, h, crushing, rate, circuit, forces):
    """The circuit stepped to this motion into its next state (not yet its state) and the
    airsprings' forces [N] there; False if its step is not physical."""
    (x, x_new, previous, motion, pairs, force_chambers, areas, atmospheric, parameters,
     positive, colours, pattern, order, starts, columns, floats, integers) = circuit
    for i in range(pairs.shape[0]):
        motion[2 * pairs[i]], motion[2 * pairs[i] + 1] = crushing[i], rate[i]
    if first:
        for i in range(x.shape[0]):
            x_new[i] = x[i]
    elif not circuit_step(t, x, previous, motion, h, parameters, positive, colours, pattern,
                          order, starts, columns, floats, integers, x_new):
        return False
    chambers, R = parameters[0], parameters[5][0]
    for i in range(force_chambers.shape[0]):
        c = force_chambers[i]
        volume, _ = chamber_volume(chambers[c], motion)
        pressure = x_new[2 * c] * R * x_new[2 * c + 1] / volume          # Eq. 6
        forces[i] = areas[i] * (pressure - atmospheric)                  # Eq. 3
    return True


@njit(cache=True, _nrt=False, inline='always')
def members_answer(first, t, h, crushing, rate, members, forces):
    """Each monolithic model stepped to its airspring's motion into its next state, its force
    [N] in place of the circuit's; False if a step is not physical."""
    (places, x, x_new, previous, motion, parameters, force_rows, positive, colours, pattern,
     order, starts, columns, floats, integers) = members
    # One set of work arrays for all: a step's are scratch, nothing in them outlives it.
    for m in range(places.shape[0]):
        i = places[m]
        motion[m, 0], motion[m, 1] = crushing[i], rate[i]
        if first:
            x_new[m, 0], x_new[m, 1] = x[m, 0], x[m, 1]
        elif not member_step(t, x[m], previous[m], motion[m], h, (parameters[m],), positive,
                             colours, pattern, order, starts, columns, floats, integers,
                             x_new[m]):
            return False
        forces[i] = member_force(parameters[m], force_rows[m], x_new[m], crushing[i])
    return True


@njit(cache=True, _nrt=False, inline='always')
def commit(x, x_new, previous, motion):
    """The step taken: its next state and motion become the model's."""
    for i in range(x.shape[0]):
        x[i] = x_new[i]
    for i in range(previous.shape[0]):
        previous[i] = motion[i]


@njit(cache=True, _nrt=False, inline='always')
def coach_take(k, steps, first_drive, coach, drive, crushing, pneumatic, records, total,
               scratch):
    """Step ``k`` recorded (the stops' forces added to the pneumatic ones), and the coach
    stepped on to ``k + 1`` with them held: :meth:`.coach.Coach.fast_step`."""
    state, phi, airspring_drive, _, stops = coach
    states, forces, pneumatic_forces = records
    touch, extension, stiffness = stops[0], stops[1], stops[2]
    beyond = False
    for i in range(crushing.shape[0]):
        total[i] = pneumatic[i]
        beyond = beyond or crushing[i] > touch or crushing[i] < -extension
    if beyond:                             # the emergency springs' and extension stops'
        for i in range(crushing.shape[0]):
            z = crushing[i]
            total[i] += stiffness * (max(z - touch, 0.0) + min(z + extension, 0.0))
    for j in range(state.shape[0]):
        states[k, j] = state[j]
    for i in range(total.shape[0]):
        forces[k, i], pneumatic_forces[k, i] = total[i], pneumatic[i]
    if k + 1 < steps:
        coach_step(state, phi, airspring_drive, drive[k - first_drive], total, scratch)


@njit(cache=True, _nrt=False, inline='always')
def coach_step(state, phi, airspring_drive, drive, total, scratch):
    """The coach's exact step in place, its track's ``drive`` (a row of
    :meth:`.coach.Coach.track_drive`) and the airsprings' forces ``total`` [N] held:
    :meth:`.coach.Coach.fast_step`."""
    for i in range(state.shape[0]):
        free, held = 0.0, 0.0
        for j in range(state.shape[0]):
            free += phi[i, j] * state[j]
        for j in range(total.shape[0]):
            held += airspring_drive[i, j] * total[j]
        scratch[i] = free + drive[i] + held
    for i in range(state.shape[0]):
        state[i] = scratch[i]


@njit(cache=True, _nrt=False)
def ride_circuit(first_step, last_step, steps, first_drive, clock, position, stroke, coach,
                 drive, circuit, records, work):
    """Steps ``first_step`` to ``last_step - 1`` of a ride of ``steps``, the airsprings
    answered by the circuit; ``clock``: ``[t, h]`` of its stepper [s], ``t`` advanced with
    each step; ``position[0]``: the step under way (where an exception leaves it: a model's
    kernel dividing by zero); ``stroke``: ``[lowest, highest]`` crushing [m] every bellow
    takes. Returns ``(the step it stopped at, DONE or NOT_TAKEN)``."""
    crushing, rate, pneumatic, total, scratch = work
    for k in range(first_step, last_step):
        position[0] = k                    # nothing of step k is applied before the end
        airspring_motion(coach[3], coach[0], crushing, rate)
        if not (within_stroke(crushing, stroke)
                and circuit_answer(k == 0, clock[0], clock[1], crushing, rate, circuit,
                                   pneumatic)):
            return k, NOT_TAKEN
        commit(circuit[0], circuit[1], circuit[2], circuit[3])
        if k > 0:
            clock[0] += clock[1]
        coach_take(k, steps, first_drive, coach, drive, crushing, pneumatic, records, total,
                   scratch)
    return last_step, DONE


@njit(cache=True, _nrt=False)
def ride_members(first_step, last_step, steps, first_drive, clock, position, stroke, coach,
                 drive, circuit, members, records, work):
    """:func:`ride_circuit` with monolithic models (``members``) in place of some of the
    circuit's airsprings, stepped beside it (the circuit's forces for the others)."""
    crushing, rate, pneumatic, total, scratch = work
    for k in range(first_step, last_step):
        position[0] = k
        airspring_motion(coach[3], coach[0], crushing, rate)
        if not (within_stroke(crushing, stroke)
                and circuit_answer(k == 0, clock[0], clock[1], crushing, rate, circuit,
                                   pneumatic)
                and members_answer(k == 0, clock[0], clock[1], crushing, rate, members,
                                   pneumatic)):
            return k, NOT_TAKEN
        commit(circuit[0], circuit[1], circuit[2], circuit[3])
        for m in range(members[0].shape[0]):
            commit(members[1][m], members[2][m], members[3][m], members[4][m])
        if k > 0:
            clock[0] += clock[1]
        coach_take(k, steps, first_drive, coach, drive, crushing, pneumatic, records, total,
                   scratch)
    return last_step, DONE


# -- the parts alone, for the benchmark ---------------------------------------------------

@njit(cache=True, _nrt=False)
def replay_coach(first_step, last_step, first_drive, coach, drive, forces, scratch):
    """The coach's exact step alone over steps ``first_step`` to ``last_step - 1``, the
    airsprings' forces those a ride recorded (``forces``, steps x 4 [N])."""
    state, phi, airspring_drive = coach[0], coach[1], coach[2]
    for k in range(first_step, last_step):
        coach_step(state, phi, airspring_drive, drive[k - first_drive], forces[k], scratch)


@njit(cache=True, _nrt=False)
def replay_circuit(motions, clock, circuit):
    """The circuit's ROS2 step alone from each motion (steps x inputs) to the next; returns
    the steps taken (fewer: one was not physical)."""
    (x, x_new, _, _, _, _, _, _, parameters, positive, colours, pattern, order, starts,
     columns, floats, integers) = circuit
    for k in range(1, motions.shape[0]):
        if not circuit_step(clock[0], x, motions[k - 1], motions[k], clock[1], parameters,
                            positive, colours, pattern, order, starts, columns, floats,
                            integers, x_new):
            return k - 1
        for i in range(x.shape[0]):
            x[i] = x_new[i]
        clock[0] += clock[1]
    return motions.shape[0] - 1


@njit(cache=True, _nrt=False)
def replay_members(motions, clock, members):
    """Each monolithic model's ROS2 step alone over its airspring's motions (steps x
    members x 2); returns the steps taken."""
    (_, x, x_new, _, _, parameters, _, positive, colours, pattern, order, starts, columns,
     floats, integers) = members
    for k in range(1, motions.shape[0]):
        for m in range(x.shape[0]):
            if not member_step(clock[0], x[m], motions[k - 1, m], motions[k, m], clock[1],
                               (parameters[m],), positive, colours, pattern, order, starts,
                               columns, floats, integers, x_new[m]):
                return k - 1
            x[m, 0], x[m, 1] = x_new[m, 0], x_new[m, 1]
        clock[0] += clock[1]
    return motions.shape[0] - 1
