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

A step it cannot take as it stands (a crushing outside its bellow's stroke, a model's
step that is not physical, or that raises: numba's division by zero) it does not take:
nothing of step ``k`` is applied before its end, so it returns that step's index (or
leaves it in ``position`` as it raises), and Python takes that one step as before (its
retry in substeps, or its sentence), so that a refusal says what it always said.

The arguments are the named tuples of :mod:`.fused` (``LoopCoach``, ``LoopCircuit``,
``LoopMembers``, ``LoopRecords``, ``LoopWork``).
"""
from numba import njit

from pneumatic_suspension.physics.components.chamber import chamber_volume
from pneumatic_suspension.physics.numerics.splines import ppoly_value

#: The circuit's ROS2 step (:attr:`~..physics.numerics.steppers.FixedStepStepper.compiled_step`):
#: bound by fused_loop.
circuit_step = None
#: The monolithic model's ROS2 step and its force kernel
#: (``force(parameters_row, force_row, x, crushing)``): bound by fused_loop for the links
#: that have monolithic members.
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
def within_strokes(crushing, lowest, highest):
    """Whether each crushing is inside its bellow's stroke [m] (False for NaN)."""
    for i in range(crushing.shape[0]):
        if not (lowest[i] <= crushing[i] <= highest[i]):
            return False
    return True


@njit(cache=True, _nrt=False, inline='always')
def ros2_step(step, t, x, inputs, inputs_next, h, parameters, arguments, out):
    """``step``, a model's compiled ROS2 step, with its :class:`~..physics.numerics.steppers.StepArguments`
    (``parameters`` apart: a monolithic member's own); whether ``out`` is physical."""
    a = arguments
    return step(t, x, inputs, inputs_next, h, parameters, a.positive, a.colours, a.pattern,
                a.order, a.starts, a.columns, a.floats, a.integers, out)


@njit(cache=True, _nrt=False, inline='always')
def circuit_answer(first, t, h, crushing, rate, circuit, forces):
    """The circuit stepped to this motion into its next state (not yet its state) and the
    airsprings' forces [N] there; False if its step is not physical."""
    c = circuit
    for i in range(c.motion.shape[0]):        # the bellows the coach does not move: held
        c.motion[i] = c.previous[i]
    for i in range(c.pairs.shape[0]):
        c.motion[2 * c.pairs[i]], c.motion[2 * c.pairs[i] + 1] = crushing[i], rate[i]
    if first:
        for i in range(c.x.shape[0]):
            c.x_new[i] = c.x[i]
    elif not ros2_step(circuit_step, t, c.x, c.previous, c.motion, h, c.step.parameters,
                       c.step, c.x_new):
        return False
    for i in range(c.force_chambers.shape[0]):
        chamber = c.force_chambers[i]
        volume, _ = chamber_volume(c.chambers[chamber], c.motion)
        pressure = c.x_new[2 * chamber] * c.gas_constant * c.x_new[2 * chamber + 1] / volume
        forces[i] = bellow_area(c, i) * (pressure - c.atmospheric_Pa)          # Eqs. 6, 3
    return True


@njit(cache=True, _nrt=False, inline='always')
def bellow_area(circuit, i):
    """Airspring ``i``'s effective area [m^2]: its constant, or its table's curve at its
    crushing, clamped to the table (:meth:`~..physics.components.chamber.BellowTable.effective_area`)."""
    c, points = circuit, circuit.area_points[i]
    if points == 0:
        return c.areas[i]
    breaks = c.area_breaks[i]
    z = min(max(c.motion[2 * c.area_pairs[i]], breaks[0]), breaks[points - 1])
    return ppoly_value(breaks, c.area_coefficients[i], points, z, 0)


@njit(cache=True, _nrt=False, inline='always')
def members_answer(first, t, h, crushing, rate, members, forces):
    """Each monolithic model stepped to its airspring's motion into its next state, its force
    [N] in place of the circuit's; False if a step is not physical."""
    g = members
    # One set of work arrays for all: a step's are scratch, nothing in them outlives it.
    for m in range(g.places.shape[0]):
        i = g.places[m]
        g.motion[m, 0], g.motion[m, 1] = crushing[i], rate[i]
        if first:
            for j in range(g.x.shape[1]):
                g.x_new[m, j] = g.x[m, j]
        elif not ros2_step(member_step, t, g.x[m], g.previous[m], g.motion[m], h,
                           (g.parameters[m],), g.step, g.x_new[m]):
            return False
        forces[i] = member_force(g.parameters[m], g.force_rows[m], g.x_new[m], crushing[i])
    return True


@njit(cache=True, _nrt=False, inline='always')
def commit(x, x_new, previous, motion):
    """The step taken: its next state and motion become the model's."""
    for i in range(x.shape[0]):
        x[i] = x_new[i]
    for i in range(previous.shape[0]):
        previous[i] = motion[i]


@njit(cache=True, _nrt=False, inline='always')
def coach_take(k, steps, first_drive, coach, drive, crushing, records, work):
    """Step ``k`` recorded (the stops' forces added to the pneumatic ones,
    ``work.pneumatic``), and the coach stepped on to ``k + 1`` with them held."""
    touch, extension, stiffness = coach.stops[0], coach.stops[1], coach.stops[2]
    total, pneumatic = work.total, work.pneumatic
    beyond = False
    for i in range(crushing.shape[0]):
        total[i] = pneumatic[i]
        beyond = beyond or crushing[i] > touch or crushing[i] < -extension
    if beyond:                             # the emergency springs' and extension stops'
        for i in range(crushing.shape[0]):
            z = crushing[i]
            total[i] += stiffness * (max(z - touch, 0.0) + min(z + extension, 0.0))
    for j in range(coach.state.shape[0]):
        records.states[k, j] = coach.state[j]
    for i in range(total.shape[0]):
        records.forces[k, i], records.pneumatic[k, i] = total[i], pneumatic[i]
    if k + 1 < steps:
        coach_step(coach, drive[k - first_drive], total, work.scratch)


@njit(cache=True, _nrt=False, inline='always')
def coach_step(coach, drive, total, scratch):
    """The coach's exact step in place, its track's ``drive`` (a row of
    :meth:`.coach.Coach.track_drive`) and the airsprings' forces ``total`` [N] held:
    :meth:`.coach.Coach.fast_step`."""
    state, phi, airspring_drive = coach.state, coach.transition, coach.airspring_drive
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
def ride_circuit(first_step, last_step, steps, first_drive, clock, position, coach, drive,
                 circuit, records, work):
    """Steps ``first_step`` to ``last_step - 1`` of a ride of ``steps``, the airsprings
    answered by the circuit; ``clock``: ``[t, h]`` of its stepper [s], ``t`` advanced with
    each step; ``position[0]``: the step under way (where an exception leaves it).
    Returns ``(the step it stopped at, DONE or NOT_TAKEN)``."""
    crushing, rate, c = work.crushing, work.rate, circuit
    for k in range(first_step, last_step):
        position[0] = k
        airspring_motion(coach.airspring_rows, coach.state, crushing, rate)
        if not (within_strokes(crushing, c.lowest, c.highest)
                and circuit_answer(k == 0, clock[0], clock[1], crushing, rate, c,
                                   work.pneumatic)):
            return k, NOT_TAKEN
        commit(c.x, c.x_new, c.previous, c.motion)
        if k > 0:
            clock[0] += clock[1]
        coach_take(k, steps, first_drive, coach, drive, crushing, records, work)
    return last_step, DONE


@njit(cache=True, _nrt=False)
def ride_members(first_step, last_step, steps, first_drive, clock, position, coach, drive,
                 circuit, members, records, work):
    """:func:`ride_circuit` with monolithic models (``members``) in place of some of the
    circuit's airsprings, stepped beside it (the circuit's forces for the others)."""
    crushing, rate, c, g = work.crushing, work.rate, circuit, members
    for k in range(first_step, last_step):
        position[0] = k
        airspring_motion(coach.airspring_rows, coach.state, crushing, rate)
        if not (within_strokes(crushing, c.lowest, c.highest)
                and circuit_answer(k == 0, clock[0], clock[1], crushing, rate, c,
                                   work.pneumatic)
                and members_answer(k == 0, clock[0], clock[1], crushing, rate, g,
                                   work.pneumatic)):
            return k, NOT_TAKEN
        commit(c.x, c.x_new, c.previous, c.motion)
        for m in range(g.places.shape[0]):
            commit(g.x[m], g.x_new[m], g.previous[m], g.motion[m])
        if k > 0:
            clock[0] += clock[1]
        coach_take(k, steps, first_drive, coach, drive, crushing, records, work)
    return last_step, DONE


# -- the parts alone, for the benchmark ---------------------------------------------------

@njit(cache=True, _nrt=False)
def replay_coach(first_step, last_step, first_drive, coach, drive, forces, scratch):
    """The coach's exact step alone over steps ``first_step`` to ``last_step - 1``, the
    airsprings' forces those a ride recorded (``forces``, steps x 4 [N])."""
    for k in range(first_step, last_step):
        coach_step(coach, drive[k - first_drive], forces[k], scratch)


@njit(cache=True, _nrt=False)
def replay_circuit(motions, clock, circuit):
    """The circuit's ROS2 step alone from each motion (steps x inputs) to the next; returns
    the steps taken (fewer: one was not physical)."""
    c = circuit
    for k in range(1, motions.shape[0]):
        if not ros2_step(circuit_step, clock[0], c.x, motions[k - 1], motions[k], clock[1],
                         c.step.parameters, c.step, c.x_new):
            return k - 1
        for i in range(c.x.shape[0]):
            c.x[i] = c.x_new[i]
        clock[0] += clock[1]
    return motions.shape[0] - 1


@njit(cache=True, _nrt=False)
def replay_members(motions, clock, members):
    """Each monolithic model's ROS2 step alone over its airspring's motions (steps x
    members x 2); returns the steps taken."""
    g = members
    for k in range(1, motions.shape[0]):
        for m in range(g.x.shape[0]):
            if not ros2_step(member_step, clock[0], g.x[m], motions[k - 1, m], motions[k, m],
                             clock[1], (g.parameters[m],), g.step, g.x_new[m]):
                return k - 1
            for j in range(g.x.shape[1]):
                g.x[m, j] = g.x_new[m, j]
        clock[0] += clock[1]
    return motions.shape[0] - 1
