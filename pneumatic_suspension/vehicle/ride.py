"""A coach running on its track, its airsprings' pneumatic circuit in co-simulation, offline.

The same protocol as the ROS graph's lockstep: at each step's time the coach
gives its airsprings' crushings and rates, the pneumatic model integrates to
that stamp (:meth:`~..realtime.RealTimeModel.lockstep`, as the model node
does) and answers their forces, and the coach steps to the next time with
those forces held (:meth:`.coach.Coach.step`, exact for the rest). What is
recorded at each step: the body floor's vertical acceleration above each
bogie and at the centre, each wheel's vertical force, the airsprings'
crushings and forces; at the end, the air the circuit drew from its supply.
:func:`ride_criteria` scores it (:mod:`.criteria`).
"""
from dataclasses import dataclass
import math
import time
from typing import Callable, Mapping, Optional

import numpy as np

from .criteria import continuous_comfort, sperling_wz, weighted_rms, wheel_unloading
from ..configuration import with_pipe_model
from ..physics.components.pipe_models import PIPE_MODELS
from ..physics.numerics.steppers import FixedStepStepper
from .coach import DOF, Coach, rail_inputs
from .configuration import VehicleConfiguration
from .fused import fused_loop
from .track import GRAVITY_M_S2, RAIL_SPACING_M, SPECTRA, Layout, Segment, Track, TrackSpec

#: The longest run, in steps (1000 s at 1 ms): its records, states and inputs of every
#: step, take RECORDED_BYTES_PER_STEP each.
MAX_RIDE_STEPS = 1_000_000
RECORDED_BYTES_PER_STEP = 8 * (20 + 4 + 16 + 8 + 3 + 3 + 8 + 4 + 4 + 4 + 20 + 1 + 1 + 4 + 4 + 4)
#: The body floor's places, in the order of :meth:`.coach.Coach.floor_rows`.
FLOOR_POSITIONS = ('front', 'centre', 'rear')
#: Steps of inputs computed at once (24 numbers each).
CHUNK_STEPS = 20_000


@dataclass
class RideRun:
    """What one run recorded, a row a step (SI)."""

    speed_m_s: float
    step_s: float
    time_s: np.ndarray
    distance_m: np.ndarray                  # the body centre's place on the track
    floor_acceleration_m_s2: np.ndarray     # steps x FLOOR_POSITIONS
    wheel_forces_N: np.ndarray              # steps x 8 (coach.WHEEL_NAMES)
    crushing_m: np.ndarray                  # steps x 4 airsprings
    airspring_force_N: np.ndarray           # steps x 4
    static_wheel_forces_N: np.ndarray
    airspring_names: tuple
    air_drawn_kg: float = 0.0
    wall_s: float = 0.0
    #: The body centre's distances [m] where the whole coach is on the straight after the
    #: last curve (what the levelling valves left of the curve's roll), or None.
    after_curve_m: Optional[tuple] = None
    #: Per step and wheel, the kind of track under it (an index in track.SEGMENT_KINDS).
    wheel_sections: Optional[np.ndarray] = None
    body_roll_rad: Optional[np.ndarray] = None          # per step
    #: Per step and airspring, the pneumatic model's force alone (the stops' left out) [N].
    pneumatic_force_N: Optional[np.ndarray] = None
    #: Per airspring, the dead band [m] of the levelling valve that senses it (None: none).
    dead_bands_m: Optional[tuple] = None
    crushing_rate_m_s: Optional[np.ndarray] = None      # steps x 4 airsprings

    @property
    def step_cost_us(self) -> float:
        """Wall time a step, the coach and its circuit together [us]."""
        return 1e6 * self.wall_s / max(len(self.time_s) - 1, 1)


class RideError(ArithmeticError):
    """The run cannot go on: the pneumatic model refused the coach's motion or failed."""


def airspring_strokes(circuit, names) -> tuple:
    """``(lowest, highest)`` crushing [m] of each of the airsprings ``names`` of ``circuit``
    (a :class:`~..configuration.VehicleCircuit`): its bellow's stroke, two arrays."""
    pairs = [circuit.airspring_names.index(n) for n in names]
    ranges = np.array(circuit.circuit.crushing_ranges, dtype=float)[pairs]
    return ranges[:, 0], ranges[:, 1]


def stroke_problem(t: float, crushing, names, low, high) -> Optional[str]:
    """A sentence if an airspring's crushing [m] at ``t`` [s] is outside its bellow's stroke
    (``low``, ``high`` [m]: :func:`airspring_strokes`), where the model refuses it; or None."""
    outside = (crushing < low) | (crushing > high)
    if not outside.any():
        return None
    k = int(np.argmax(outside))
    return (f'at {t:.3f} s airspring {names[k]} is crushed {crushing[k]:.4g} m, outside its '
            f'bellow\'s stroke [{low[k]:g}, {high[k]:g}] m: the coach left its stops')


class CircuitLink:
    """The pneumatic circuit as the model node steps it in lockstep, a sample a step: one
    step from the previous sample's motion to this one's (what
    :meth:`~..realtime.RealTimeModel.lockstep` does for samples one step apart), then the
    bellows' forces; without the node's bookkeeping of refusals and gaps, which a run
    that steps its own samples has no use for (a sample the model cannot take stops the
    run, :class:`RideError`)."""

    def __init__(self, circuit, names, step_s: float):
        self.circuit, self.step_s = circuit.circuit, step_s
        self.pairs = np.array([circuit.airspring_names.index(n) for n in names])
        self.force_index = circuit.force_indices(names)
        self.names = tuple(names)
        self.stepper = FixedStepStepper(self.circuit, self.circuit.initial_state(
            np.zeros(self.circuit.input_size)))
        self._low, self._high = airspring_strokes(circuit, names)
        # Checked at every step against the narrowest stroke: two reductions, not four
        # comparisons (the airspring at fault is found only when one is).
        self._lowest, self._highest = float(self._low.max()), float(self._high.min())
        #: The motion of the last sample answered: where the next step starts.
        self.previous_motion = np.zeros(self.circuit.input_size)
        self._z_index, self._rate_index = 2 * self.pairs, 2 * self.pairs + 1
        self._supplies = [i for i, c in enumerate(self.circuit.chambers)
                          if c.name in circuit.supplies]

    @property
    def stroke(self) -> tuple:
        """``(lowest, highest)`` crushing [m] every bellow takes."""
        return self._lowest, self._highest

    @property
    def strokes(self) -> tuple:
        """``(lowest, highest)``: per airspring, its bellow's stroke [m] (two arrays)."""
        return self._low, self._high

    @property
    def dead_bands_m(self) -> tuple:
        """Per airspring, how far from its set height [m] the levelling valve that senses it
        counts as closed, or None without one: its dead band, and
        :data:`LEVELLING_TOLERANCE` of its span (it opens smoothly from the band's edge, so
        that an airspring comes back to the edge only asymptotically)."""
        from ..physics.components.connectors import DEAD_BAND, SPAN, LevellingValve
        bands = {}
        for valve in self.circuit.connectors:
            if isinstance(valve, LevellingValve):
                for sensor in valve.sensors:
                    bands.setdefault(int(sensor), float(
                        valve.parameters[DEAD_BAND]
                        + LEVELLING_TOLERANCE * valve.parameters[SPAN]))
        return tuple(bands.get(int(pair)) for pair in self.pairs)

    def answer(self, t: float, crushing, rate, first: bool) -> np.ndarray:
        """The airsprings' forces [N] at ``t`` [s], the model stepped there with this motion."""
        # On four numbers Python's min and max are several times faster than numpy's.
        values = crushing.tolist()
        if not (self._lowest <= min(values) and max(values) <= self._highest):
            problem = stroke_problem(t, crushing, self.names, self._low, self._high)
            if problem is not None:
                raise RideError(problem)
        motion = self.previous_motion.copy()
        motion[self._z_index], motion[self._rate_index] = crushing, rate
        if not first:
            try:
                self.stepper.advance(self.step_s, self.previous_motion, motion)
            except ArithmeticError as error:
                raise RideError(f'at {t:.3f} s the pneumatic model failed: {error}') from None
        self.previous_motion = motion
        return self.circuit.bellow_forces(self.stepper.x, motion)[self.force_index]

    @property
    def air_drawn_kg(self) -> float:
        """The air its supplies gave since the start [kg]."""
        masses = self.stepper.x[0:2 * len(self.circuit.chambers):2]
        return -float(masses[self._supplies].sum())


#: The share of a levelling valve's span beyond its dead band within which an airspring
#: counts as back (the valve then nearly closed: a tenth of its opening).
LEVELLING_TOLERANCE = 0.1


class MonolithicLink:
    """Airsprings modelled each on its own by a monolithic model (the paper's equivalent
    mechanical or oscillating air mass), those the circuit joins to their reservoir by one
    pipe, built on that bellow, reservoir and pipe
    (:func:`~..configuration.airspring_configuration`); the others keep the circuit
    (:class:`CircuitLink`, all of it: its valves, its supply). Each is stepped as the
    circuit is, a sample a step. ``overrides``: Table 1 keys for the monolithic models
    (``{'equivalent_mechanical.damping_exponent': 1.0}``: a linear damper)."""

    def __init__(self, circuit, names, step_s: float, model: str,
                 overrides: Optional[Mapping] = None):
        from ..configuration import airspring_configuration, build_model, pipe_to_reservoir
        from ..configuration import validate
        self.step_s, self.names = step_s, tuple(names)
        piped = [n for n in names if pipe_to_reservoir(circuit, n) is not None]
        if not piped:
            raise ValueError(f'{model}: none of the airsprings is joined to its reservoir by '
                             'one pipe, which the monolithic models take the place of')
        self.models = {n: build_model(validate(airspring_configuration(circuit, n),
                                               {'model': model, **(overrides or {})}))
                       for n in piped}
        self.steppers = {n: FixedStepStepper(m, m.initial_state((0.0, 0.0)))
                         for n, m in self.models.items()}
        #: Per monolithic airspring, the motion of the last sample it answered.
        self.previous_motions = {n: np.zeros(2) for n in piped}
        #: Per monolithic airspring: its place in the coach's order, name, model, stepper.
        self.members = [(names.index(n), n, self.models[n], self.steppers[n]) for n in piped]
        self.circuit_link = CircuitLink(circuit, names, step_s)

    def answer(self, t: float, crushing, rate, first: bool) -> np.ndarray:
        forces = self.circuit_link.answer(t, crushing, rate, first)
        crushings, rates = crushing.tolist(), rate.tolist()
        for k, name, model, stepper in self.members:
            motion = np.array((crushings[k], rates[k]))
            if not first:
                try:
                    stepper.advance(self.step_s, self.previous_motions[name], motion)
                except ArithmeticError as error:
                    raise RideError(f'at {t:.3f} s the {name} model failed: {error}') from None
            self.previous_motions[name] = motion
            forces[k] = model.bellow_force(stepper.x, motion)
        return forces

    @property
    def air_drawn_kg(self) -> float:
        return self.circuit_link.air_drawn_kg

    @property
    def dead_bands_m(self) -> tuple:
        return self.circuit_link.dead_bands_m

    @property
    def stroke(self) -> tuple:
        return self.circuit_link.stroke


#: The models a ride compares: the four pipe models in the circuit, then the monolithic two.
RIDE_MODELS = tuple(PIPE_MODELS) + ('equivalent_mechanical', 'oscillating_air_mass')


def link_of(model: str, raw_circuit: Mapping, names, step_s: float,
            overrides: Optional[Mapping] = None):
    """What answers the coach's airsprings for ``model`` (one of :data:`RIDE_MODELS`): the
    circuit with every pipe so modelled, or the monolithic models beside it."""
    from ..configuration import build_circuit
    if model in PIPE_MODELS:
        circuit = build_circuit(with_pipe_model(raw_circuit, model))
        return CircuitLink(circuit, circuit.airsprings_named(names), step_s)
    if model not in RIDE_MODELS:
        raise ValueError(f'{model!r}: expected one of {", ".join(RIDE_MODELS)}')
    circuit = build_circuit(raw_circuit)
    return MonolithicLink(circuit, circuit.airsprings_named(names), step_s, model, overrides)


def check_ride_size(length_m: float, speed_m_s: float, step_s: float) -> int:
    """The steps of a run over ``length_m`` [m] at ``speed_m_s`` [m/s], or a ValueError in a
    sentence beyond :data:`MAX_RIDE_STEPS` (before anything is allocated)."""
    steps = int(math.floor(length_m / (speed_m_s * step_s)))
    if steps > MAX_RIDE_STEPS:
        raise ValueError(f'{steps} steps ({length_m:g} m at {speed_m_s * 3.6:g} km/h): more '
                         f'than {MAX_RIDE_STEPS}, whose records would take '
                         f'{steps * RECORDED_BYTES_PER_STEP / 1e9:.1f} GB; a shorter track or '
                         'a higher speed')
    return steps


def coach_reach(vehicle: VehicleConfiguration) -> float:
    """How far the outermost wheelsets are from the body centre [m]."""
    p = vehicle.parameters
    return p.bogie_pivot_half_distance_m + p.half_wheelbase_m


def ride_steps(vehicle: VehicleConfiguration, track: Track, speed_m_s: float,
               step_s: float) -> int:
    """The steps of a ride over ``track`` (from the coach's rear wheels at its start to its
    front wheels at its end, or the irregularities' end if sooner), or a ValueError in a
    sentence: a track shorter than the coach, a run over :data:`MAX_RIDE_STEPS`."""
    if not speed_m_s > 0.0:
        raise ValueError(f'speed {speed_m_s!r} m/s: expected > 0')
    reach = coach_reach(vehicle)
    length = track.layout.length_m
    if track.irregularities is not None:
        length = min(length, track.irregularities.length_m)
    if length <= 2 * reach:
        raise ValueError(f'a track of {length:g} m: the coach needs more than {2 * reach:g} m')
    return check_ride_size(length - 2 * reach, speed_m_s, step_s)


def planned_ride_steps(vehicle: VehicleConfiguration, spec: TrackSpec, speed_m_s: float,
                       step_s: float) -> int:
    """:func:`ride_steps` of a track's spec before its irregularities are drawn (its layout,
    and a measured track's), so that a track too long is refused before its arrays are
    made."""
    return ride_steps(vehicle, Track(spec.layout, spec.measured), speed_m_s, step_s)


def _check_stops(parameters, stroke: tuple) -> None:
    """The emergency spring and the extension stop act inside every bellow's stroke
    (``(lowest, highest)`` crushing [m]), or a ValueError naming the clearance: beyond the
    stroke the model cannot follow."""
    low, high = stroke
    for key, clearance, end in (('emergency_clearance_m', parameters.emergency_clearance_m,
                                 high),
                                ('extension_clearance_m', parameters.extension_clearance_m,
                                 -low)):
        if not clearance < end:
            raise ValueError(f'vehicle.secondary.{key} {clearance:g} m: at or beyond the '
                             f'bellows\' stroke ({low:g} to {high:g} m), where the stop could '
                             'never act; give a clearance inside it')


class CoachOnTrack:
    """The coach's side of a ride, a step at a time: what the model node's lockstep partner
    does. :meth:`motion` gives step ``k``'s crushings and rates, :meth:`take` the
    airsprings' forces at that step (the stops' added here), which steps the coach on to
    ``k + 1``; :meth:`result` is the run once every step is taken. :func:`ride` drives it
    with a link offline, the vehicle node with the model node's answers, so both step
    the coach by the same arithmetic.

    The run goes from the coach's rear wheels at the track's start to its front wheels at
    its end, at ``speed_m_s`` [m/s], a step ``step_s`` [s]; ``stroke`` is
    ``(lowest, highest)`` crushing [m] every bellow takes (the stops must act inside it).
    Per step only what the next step needs is computed (the crushings, the coach's two
    products: :meth:`.coach.Coach.fast_step`); the floor's accelerations and the wheel
    forces come from the recorded states, all steps at once (:meth:`result`) or one
    (:meth:`measured`).
    """

    def __init__(self, vehicle: VehicleConfiguration, track: Track, speed_m_s: float,
                 step_s: float, stroke: tuple):
        self.coach = coach = Coach(vehicle.parameters, step_s)
        self.track, self.speed_m_s, self.step_s = track, speed_m_s, step_s
        reach = coach_reach(vehicle)
        steps = ride_steps(vehicle, track, speed_m_s, step_s)
        self.times = np.arange(steps + 1) * step_s
        self.distance = reach + speed_m_s * self.times
        n = len(self.times)
        self.states = np.empty((n, 2 * len(coach.mass_matrix)))
        self.forces, self.pneumatic = np.empty((n, 4)), np.empty((n, 4))
        self.seats, self.rail_accelerations = np.empty((n, 16)), np.empty((n, 8))
        p = vehicle.parameters
        _check_stops(p, stroke)
        # The centripetal acceleration where the body and each bogie are (the cant's share
        # of the unbalanced acceleration is gravity on the coach rolled with its rails).
        self.lateral = np.stack([speed_m_s ** 2 * track.layout.curvature(self.distance + x)
                                 for x in (0.0, p.bogie_pivot_half_distance_m,
                                           -p.bogie_pivot_half_distance_m)], axis=-1)
        # The unbalanced acceleration at each wheelset, the designed cant's gravity taken
        # off: the lateral load it transfers at the rails (Coach.lateral_wheel_transfer).
        wheelsets = self.distance[:, None] + coach.wheel_offsets_m[0::2][None, :]
        self.unbalanced = (speed_m_s ** 2 * track.layout.curvature(wheelsets) - GRAVITY_M_S2
                           * track.layout.cant(wheelsets) / RAIL_SPACING_M)
        self._rows, self._stop = coach.airspring_rows, coach.stop_forces
        # Crushings and rates from the whole state in one product: (rows 0; 0 rows).
        airsprings, dofs = self._rows.shape
        self._motion_rows = np.zeros((2 * airsprings, 2 * dofs))
        self._motion_rows[:airsprings, :dofs] = self._motion_rows[airsprings:, dofs:] = self._rows
        # The stops' forces only where a bellow is beyond a clearance (most steps, none).
        self._touch, self._stretch = p.emergency_clearance_m, -p.extension_clearance_m
        self._dofs = self._rows.shape[1]
        self._floor_rows = coach.floor_rows().T
        self.state = np.zeros(2 * self._dofs)
        self.k = 0                       # the step whose forces are awaited
        self._chunk = (0, 0)             # the steps whose track drive is computed
        self._drive = None

    @property
    def steps(self) -> int:
        """Steps of the run, its first (at rest) and last included."""
        return len(self.times)

    @property
    def done(self) -> bool:
        """Every step's forces taken."""
        return self.k >= len(self.times)

    def motion(self) -> tuple:
        """``(crushings, rates)`` [m, m/s] of the airsprings at step :attr:`k`."""
        both = self._motion_rows @ self.state
        half = len(both) // 2
        return both[:half], both[half:]

    def take(self, airspring_N) -> np.ndarray:
        """The airsprings' forces [N] at step :attr:`k`: recorded with the stops' forces
        (returned), and the coach stepped on to the next step with them held."""
        k = self.k
        crushing = self._rows @ self.state[:self._dofs]
        total = airspring_N
        values = crushing.tolist()           # four numbers: Python's min and max are faster
        if max(values) > self._touch or min(values) < self._stretch:
            total = total + self._stop(crushing)
        self.states[k], self.forces[k], self.pneumatic[k] = self.state, total, airspring_N
        if k + 1 < len(self.times):
            first, drive = self.drive_rows(k)
            self.state = self.coach.fast_step(self.state, drive[k - first], total)
        self.k = k + 1
        return total

    def drive_rows(self, k: int) -> tuple:
        """``(first, rows)``: the track's drive (:meth:`.coach.Coach.track_drive`) of the
        chunk of steps that holds step ``k``, its rows from step ``first``, computed if
        need be (:data:`CHUNK_STEPS` at a time)."""
        first, last = self._chunk
        if not first <= k < last:
            self._drive_from(k)
        return self._chunk[0], self._drive

    @property
    def chunk_end(self) -> int:
        """The step after the last of the chunk whose drive is computed."""
        return self._chunk[1]

    @property
    def stop_constants(self) -> np.ndarray:
        """``[emergency clearance, extension clearance, stiffness]`` [m, m, N/m] of the
        stops (:meth:`.coach.Coach.stop_forces`)."""
        return np.array([self._touch, -self._stretch,
                         self.coach.parameters.stop_stiffness_N_m])

    def _drive_from(self, first: int) -> None:
        """The track's inputs of :data:`CHUNK_STEPS` steps from ``first`` (and the end of
        its last step)."""
        n = len(self.times)
        last = min(first + CHUNK_STEPS, n)
        ahead = min(last + 1, n)
        self.seats[first:ahead], self.rail_accelerations[first:ahead] = rail_inputs(
            self.coach, self.track, self.distance[first:ahead], self.speed_m_s)
        self._drive = self.coach.track_drive(self.seats[first:ahead],
                                             self.lateral[first:ahead])
        self._chunk = (first, last)

    def measured(self, k: int) -> tuple:
        """``(floor accelerations (FLOOR_POSITIONS) [m/s^2], wheel forces (WHEEL_NAMES)
        [N])`` of a taken step ``k``: what :meth:`result` records there."""
        if not 0 <= k < self.k:
            raise IndexError(f'step {k}: taken are 0 to {self.k - 1}')
        if k == len(self.times) - 1 and self._chunk[1] <= k:
            self._drive_from(k)           # the last step's track inputs
        rows = slice(k, k + 1)
        accelerations = self.coach.accelerations(self.states[rows], self.seats[rows],
                                                 self.forces[rows], self.lateral[rows])
        wheels = self.coach.wheel_forces(self.states[rows], self.seats[rows],
                                         self.rail_accelerations[rows], self.unbalanced[rows])
        return (accelerations @ self._floor_rows)[0], wheels[0]

    def result(self, names, air_drawn_kg: float, wall_s: float,
               dead_bands_m: Optional[tuple] = None) -> RideRun:
        """The run of every step taken (all of them, or those before a stop)."""
        n = self.k
        if n and self._chunk[1] < n:
            self._drive_from(n - 1)       # the last step's track inputs
        coach, states = self.coach, self.states[:n]
        accelerations = coach.accelerations(states, self.seats[:n], self.forces[:n],
                                            self.lateral[:n])
        return RideRun(self.speed_m_s, self.step_s, self.times[:n], self.distance[:n],
                       accelerations @ self._floor_rows,
                       coach.wheel_forces(states, self.seats[:n], self.rail_accelerations[:n],
                                          self.unbalanced[:n]),
                       states[:, :self._dofs] @ self._rows.T, self.forces[:n],
                       coach.static_wheel_forces_N, tuple(names), air_drawn_kg, wall_s,
                       self._after_curve(), self.track.layout.kind_index(
                           self.distance[:n, None] + coach.wheel_offsets_m[None, :]),
                       states[:, DOF['body_roll_rad']], self.pneumatic[:n].copy(), dead_bands_m,
                       states[:, self._dofs:] @ self._rows.T)

    def _after_curve(self) -> Optional[tuple]:
        """The body centre's distances [m] where every wheel is on the straight after the
        last curve, or None (no curve, or that straight shorter than the coach)."""
        stretch = self.track.layout.straight_after_last_curve()
        reach = float(np.max(np.abs(self.coach.wheel_offsets_m)))
        if stretch is None or stretch[1] - stretch[0] <= 2 * reach:
            return None
        return stretch[0] + reach, stretch[1] - reach


def ride(vehicle: VehicleConfiguration, circuit, track: Track, speed_m_s: float,
         step_s: float = 1e-3, progress: Optional[Callable[[float], None]] = None,
         compiled: bool = True) -> RideRun:
    """Run the coach of ``vehicle`` over the whole of ``track`` at ``speed_m_s`` [m/s], its
    airsprings the circuit ``circuit`` (a :class:`~..configuration.VehicleCircuit`, or what
    :func:`link_of` makes: a :class:`CircuitLink` or :class:`MonolithicLink`), stepped as
    the model node's lockstep steps it (:class:`CoachOnTrack`): a chunk of steps at a time
    in one compiled call (:mod:`.fused`), or, with ``compiled=False`` (and for a model the
    loop cannot step: :func:`.fused.fused_loop`), a step at a time in Python, the same
    numbers to round-off.
    """
    if isinstance(circuit, (CircuitLink, MonolithicLink)):
        link, names = circuit, circuit.names
    else:
        names = circuit.airsprings_named(vehicle.airspring_names)
        link = CircuitLink(circuit, names, step_s)
    run = CoachOnTrack(vehicle, track, speed_m_s, step_s, link.stroke)
    times, n = run.times, run.steps
    loop = fused_loop(link) if compiled else None
    if loop is not None:
        loop.prepare(run)                  # loaded from numba's cache before it is timed
    started = time.perf_counter()
    reported = 0
    while run.k < n:
        # A chunk in one compiled call, up to a step it cannot take; that step (or every
        # step, without the loop) as the model node's lockstep takes it.
        if loop is None or loop.advance(run):
            k = run.k
            run.take(link.answer(times[k], *run.motion(), k == 0))
        if progress and (run.k - reported >= CHUNK_STEPS or run.k == n):
            reported = run.k
            progress(run.k / n)
    return run.result(names, link.air_drawn_kg, time.perf_counter() - started,
                      link.dead_bands_m)


#: The start of a run left unscored [s]: the coach starts at rest on a track that is not.
SETTLE_S = 2.0


def ride_criteria(run: RideRun, settle_s: float = SETTLE_S) -> dict:
    """The run's comfort and safety, after its first ``settle_s`` [s] (the coach starts at
    rest on a track that is not): per floor position Sperling's ``Wz`` (vertical), EN
    12299's largest 5 s ``C_Cz`` and ISO 2631-1's ``Wk``-weighted rms [m/s^2]; the
    largest wheel unloading ``dQ/Q0``; the air drawn per 100 km [kg]."""
    fs = 1.0 / run.step_s
    begin = min(int(round(settle_s * fs)), len(run.time_s) - 1)
    values = {}
    for k, place in enumerate(FLOOR_POSITIONS):
        a = run.floor_acceleration_m_s2[:, k]      # weighted from the start, scored after
        comfort = continuous_comfort(a, fs, skip_s=begin / fs)
        values[f'sperling_wz_vertical_{place}'] = sperling_wz(a[begin:], fs)
        values[f'cc_z_max_{place}'] = float(comfort.max()) if len(comfort) else math.nan
        values[f'iso_wk_rms_{place}'] = weighted_rms(a, fs, 'Wk', skip_s=begin / fs)
    unloading = wheel_unloading(run.wheel_forces_N[begin:], run.static_wheel_forces_N)
    values['dq_over_q_max'] = float(unloading.max())
    if run.wheel_sections is not None:
        values.update(unloading_by_section(unloading, run.wheel_sections[begin:]))
    travelled = run.distance_m[-1] - run.distance_m[0]
    values['air_drawn_kg'] = run.air_drawn_kg
    values['air_drawn_kg_per_100km'] = run.air_drawn_kg / travelled * 1e5
    values['crushing_max_m'] = float(np.abs(run.crushing_m).max())
    values.update(heights_after_curve(run))
    values['step_cost_us'] = run.step_cost_us
    values['real_time_factor'] = run.time_s[-1] / run.wall_s if run.wall_s else math.inf
    return values


#: The high quantile of the wheel unloading reported per section, beside its maximum.
UNLOADING_QUANTILE = 0.99


def unloading_by_section(unloading, sections) -> dict:
    """``{dq_over_q_max_<kind>, dq_over_q_q99_<kind>}``: the wheel unloading's largest and
    :data:`UNLOADING_QUANTILE` over the wheels on each kind of track (straight, transition,
    curve, twist: each wheel scored where it is), NaN for a kind the run does not cross;
    ``unloading`` and ``sections`` are steps x wheels."""
    from .track import SEGMENT_KINDS
    values = {}
    for k, kind in enumerate(SEGMENT_KINDS):
        here = unloading[sections == k]
        values[f'dq_over_q_max_{kind}'] = float(here.max()) if here.size else math.nan
        values[f'dq_over_q_q99_{kind}'] = (float(np.quantile(here, UNLOADING_QUANTILE))
                                           if here.size else math.nan)
    return values


def not_computed(criteria: dict, scored_s: float, settle_s: float = SETTLE_S) -> dict:
    """``{criterion: why}`` for each of a run's criteria (:func:`ride_criteria`) that is
    not a finite number: what the run was too short to score (``scored_s`` [s] after its
    first ``settle_s``).

    >>> print(not_computed({'cc_z_max_front': float('nan'), 'dq_over_q_max': 0.1}, 3.0)
    ...       ['cc_z_max_front'])         # doctest: +NORMALIZE_WHITESPACE
    EN 12299's C_Cz is the largest 5 s window: this run scores 3.0 s (after its first
    2 s); ride a longer track
    """
    reasons = {}
    for name, value in criteria.items():
        if isinstance(value, float) and not math.isfinite(value):
            if name.startswith('dq_over_q_'):
                kind = name.rsplit('_', 1)[-1]
                reasons[name] = f'the track has no {kind} where this run scores it'
                continue
            if name.startswith('height_after_curve_max_m_'):
                reasons[name] = (f'the straight after the last curve, the whole coach on it, is '
                                 f'shorter than the {LEVELLING_MEAN_S:g} s its height is '
                                 'averaged over; ride a longer track')
                continue
            if name.startswith('levelling_time_s_'):
                reasons[name] = ('its levelling valve did not bring it back within its dead '
                                 'band before the straight after the last curve ended')
                continue
            if name.startswith('event') and 'emergency_spring' in name:
                reasons[name] = 'the burst bellow did not come down to its emergency spring'
                continue
            what = ("EN 12299's C_Cz is the largest 5 s window" if name.startswith('cc_z')
                    else 'not computed')
            reasons[name] = (f'{what}: this run scores {scored_s:.1f} s (after its first '
                             f'{settle_s:g} s); ride a longer track')
    return reasons


#: How long before the straight after the last curve ends its heights are averaged [s].
AFTER_CURVE_WINDOW_S = 2.0


def heights_after_curve(run: RideRun) -> dict:
    """``{height_after_curve_m_<airspring>: h}``: each airspring's height from its set
    height [m] (the crushing's opposite) averaged over the last
    :data:`AFTER_CURVE_WINDOW_S` of the straight after the last curve, the whole coach on
    it: the roll the levelling valves left of the curve's, within their dead band; and
    ``{levelling_time_s_<airspring>: t}``, how long after the coach is all on that
    straight its levelling valve takes to bring it back within its dead band for good
    (:func:`levelling_time`). An empty mapping without such a straight, or if the run ends
    before it."""
    if run.after_curve_m is None:
        return {}
    start, end = run.after_curve_m
    window = (run.distance_m >= max(start, end - AFTER_CURVE_WINDOW_S * run.speed_m_s)) & (
        run.distance_m <= end)
    if not window.any():
        return {}
    heights = -run.crushing_m[window].mean(axis=0)
    values = {f'height_after_curve_m_{name}': float(h)
              for name, h in zip(run.airspring_names, heights)}
    straight = (run.distance_m >= start) & (run.distance_m <= end)
    for k, name in enumerate(run.airspring_names):
        values[f'height_after_curve_max_m_{name}'] = largest_mean(
            run.time_s[straight], -run.crushing_m[straight, k])
        band = (run.dead_bands_m or (None,) * len(run.airspring_names))[k]
        if band is not None:
            values[f'levelling_time_s_{name}'] = levelling_time(
                run.time_s[straight], run.crushing_m[straight, k], band)
    return values


#: The running mean over which a crushing counts as back in its dead band [s]: the track's
#: irregularities move an airspring by millimetres at the body's frequencies, which the
#: levelling valve's own lag lets pass.
LEVELLING_MEAN_S = 1.0


def _running_mean(time_s, values) -> Optional[np.ndarray]:
    """The :data:`LEVELLING_MEAN_S` running mean of ``values`` sampled at ``time_s`` [s]
    (None if the stretch is shorter than the mean)."""
    step = float(time_s[1] - time_s[0]) if len(time_s) > 1 else 0.0
    width = int(round(LEVELLING_MEAN_S / step)) if step > 0.0 else 0
    if width < 1 or len(values) < width:
        return None
    return np.convolve(values, np.ones(width) / width, mode='valid')


def largest_mean(time_s, height_m) -> float:
    """The largest deviation [m] of a height's :data:`LEVELLING_MEAN_S` running mean (NaN on
    a stretch shorter than it)."""
    mean = _running_mean(time_s, height_m)
    return math.nan if mean is None else float(mean[np.argmax(np.abs(mean))])


def levelling_time(time_s, crushing_m, dead_band_m: float) -> float:
    """From ``time_s[0]`` [s], the time the crushing's :data:`LEVELLING_MEAN_S` running mean
    takes to come within ``dead_band_m`` [m] and stay there to the end, or NaN if it does
    not (or the stretch is shorter than the mean).

    >>> t = np.arange(0.0, 10.0, 0.01)
    >>> round(levelling_time(t, 0.02 * np.exp(-t), 0.005), 1)   # within from 1.39 s; the mean
    1.9
    """
    mean = _running_mean(time_s, crushing_m)
    if mean is None:
        return math.nan
    outside = np.flatnonzero(np.abs(mean) > dead_band_m)
    if not len(outside):
        return 0.0
    if outside[-1] == len(mean) - 1:
        return math.nan                        # still outside at the end
    return float(time_s[outside[-1] + len(time_s) - len(mean) + 1] - time_s[0])


#: The speed the ride's curve is laid out for by default [km/h], its radius there [m], and
#: the smallest it takes at a lower speed [m] (a main line's).
DESIGN_SPEED_KMH, DESIGN_RADIUS_M, SMALLEST_RADIUS_M = 160.0, 2000.0, 500.0


def curve_radius_for(speed_kmh: float) -> float:
    """The ride's curve radius [m] for ``speed_kmh``: the same unbalanced acceleration as
    2000 m and 100 mm of cant at 160 km/h (0.33 m/s^2), ``R = 2000 m (v / 160 km/h)^2``
    (4883 m at 250 km/h, as high-speed lines are laid out), at least 500 m: a line is built
    for its speed, and a 160 km/h curve taken at 250 km/h (1.8 m/s^2 unbalanced) lifts the
    coach's wheels.

    >>> round(curve_radius_for(250.0)), round(curve_radius_for(120.0)), curve_radius_for(40.0)
    (4883, 1125, 500.0)
    """
    return max(DESIGN_RADIUS_M * (speed_kmh / DESIGN_SPEED_KMH) ** 2, SMALLEST_RADIUS_M)


def ride_layout(length_m: float, radius_m: float = DESIGN_RADIUS_M, cant_m: float = 0.1,
                twist_per_mille: float = 3.0) -> Layout:
    """The ride's designed track over ``length_m`` [m]: a straight, a transition of 150 m
    into a right-hand curve (``radius_m``, ``cant_m``), the curve, a transition out, and a
    straight with a twist in it (the cant up and down again at ``twist_per_mille`` over 6 m
    each way, 80 % of the way along): curve entry and exit load the airsprings of the two
    sides differently, the twist unloads wheels. *Assumption*: a layout for the
    comparison, not a line's; 2000 m and 100 mm are usual for 160 km/h (0.33 m/s^2
    unbalanced; :func:`curve_radius_for` another speed)."""
    transition = 150.0
    if length_m < 1000.0:
        raise ValueError(f'a ride of {length_m:g} m: at least 1000 m (two transitions of '
                         f'{transition:g} m, a curve, straights and a twist)')
    twist_cant = twist_per_mille * 1e-3 * 6.0
    entry, exit_ = 0.25 * length_m, 0.60 * length_m
    twist = 0.80 * length_m
    return Layout([
        Segment('straight', entry),
        Segment('transition', transition, radius_m, cant_m),
        Segment('curve', exit_ - entry - transition, radius_m, cant_m),
        Segment('transition', transition),
        Segment('straight', twist - exit_ - transition),
        Segment('twist', 6.0, cant_m=twist_cant), Segment('twist', 6.0, cant_m=0.0),
        Segment('straight', length_m - twist - 12.0)])


#: The name of perfect rails, beside the spectra's.
SMOOTH = 'none'


def named_track(name: str, length_m: float,
                speed_kmh: float = DESIGN_SPEED_KMH) -> TrackSpec:
    """The ride's layout of ``length_m`` [m] for ``speed_kmh`` (:func:`ride_layout`, its
    curve :func:`curve_radius_for` the speed) with the irregularities of the spectrum
    ``name`` (a :data:`~.track.SPECTRA` key), or none (:data:`SMOOTH`); a ValueError in a
    sentence for another name."""
    if name != SMOOTH and name not in SPECTRA:
        raise ValueError(f'track {name!r}: expected one of ' + ', '.join([*SPECTRA, SMOOTH]))
    return TrackSpec(ride_layout(length_m, curve_radius_for(speed_kmh)), SPECTRA.get(name),
                     name=name)


def ride_track(spectrum, length_m: float, seed: int = 0,
               speed_kmh: float = DESIGN_SPEED_KMH) -> Track:
    """The ride's track of ``length_m`` [m] for ``speed_kmh``: :func:`ride_layout`, with the
    irregularities of ``spectrum`` (a :data:`~.track.SPECTRA` value; None: the designed
    geometry alone) of this ``seed``."""
    return TrackSpec(ride_layout(length_m, curve_radius_for(speed_kmh)), spectrum).track(seed)


@dataclass
class ModelRides:
    """A model's runs over the seeds, and their criteria."""

    model: str
    runs: list                 # RideRun per seed (the first kept whole, others scored only)
    criteria: list             # ride_criteria per seed

    def summary(self) -> dict:
        """The model, its seeds, and :func:`seed_summary` of their criteria."""
        return {'model': self.model, 'seeds': len(self.criteria),
                **seed_summary(self.criteria)}


def seed_summary(per_seed) -> dict:
    """Each criterion's mean over the seeds (a list of :func:`ride_criteria`), and its spread
    (sample standard deviation, ``_seed_std``) where there are several."""
    row = {}
    for name, value in per_seed[0].items():
        if not isinstance(value, (int, float)):
            continue
        values = np.array([c[name] for c in per_seed], dtype=float)
        row[name] = float(values.mean())
        if len(values) > 1:
            row[f'{name}_seed_std'] = float(values.std(ddof=1))
    return row
