"""A passenger coach on its two bogies: the equations of motion of this one topology.

Ten degrees of freedom, in this order (:data:`DOF_NAMES`): the car body's
bounce ``z_c`` [m], pitch ``theta_c`` [rad], roll ``phi_c`` [rad] and first
vertical bending ``q`` (the free-free beam's mode, its amplitude at the body's
ends [m]); each bogie's bounce, pitch and roll. The four wheelsets follow the
rails (each a rigid axle on two contact points ``RAIL_SPACING_M`` apart). The
elements:

* primary suspension: a spring and a damper at each axle box;
* secondary suspension: the airsprings (their forces an input, from the
  pneumatic model), a vertical damper beside each, an anti-roll bar per bogie
  (a torsional spring between body and bogie), and the emergency spring and
  the extension stop of each bellow (stiff one-sided springs beyond their
  clearances, as ``examples/car_levelling.py`` has them);
* in curves, the lateral forces of the unbalanced acceleration carried down to
  the rails through the suspensions' heights (the overturning moment at rail
  level, quasi-statically: the lateral dynamics are not modelled): the roll
  moment of the centripetal acceleration at the body's centre of gravity about
  its airsprings' seats, at each bogie's about its primary springs and of the
  body's half at the seats' height above them, and at the rails the wheelsets'
  load transfer of what the primary springs carry at their height and of the
  wheelset's own mass at its axle (:meth:`Coach.lateral_wheel_transfer`);
  gravity on each body rolled with the rails (the cant's share).

Coordinates: ``x`` forward (bogie 1 at ``+l``), ``y`` to the left, ``z`` up;
a pitch raises the front, a roll the left side. The displacements are from the
design's static equilibrium: every spring carries its static load there, and
the airsprings theirs (:attr:`Coach.design_airspring_forces_N`), so that a
model answering other forces moves the body from its set height (as levelling
valves then correct).

The linear part is ``M x'' + C x' + K x = F_rails(u, u') + F(forces)``; it is
stepped exactly for inputs that are linear over a step (the rails' seats and
rates) or held (the forces, the curve's acceleration): :meth:`Coach.step`, the
matrix exponential of its state space with its input ramps (Van Loan, IEEE
TAC 23(3), 1978). Within a step, the approximations are those: the rails
between their samples, and the pneumatic forces held as the ROS lockstep
holds them.

A rigid coach in a steady curve so unloads its wheels by the quasi-static
formula ``dQ/Q0 = 2 a_u H / (g s)`` (``a_u`` the unbalanced acceleration, ``H``
the centre of gravity's height above the rails: tested).

Not modelled (*assumption*): the lateral and yaw dynamics (the curve's lateral
forces are quasi-static, the body's half on each bogie), the lateral shift of
the centres of gravity as the suspensions roll other than through each body's
own weight, the carbody's torsion, the wheel-rail contact's compliance.
"""
from dataclasses import dataclass, fields
import math

import numpy as np
from scipy.linalg import expm

from .track import GRAVITY_M_S2, RAIL_SPACING_M, Track

DOF_NAMES = ('body_bounce_m', 'body_pitch_rad', 'body_roll_rad', 'body_bending_m',
             'bogie1_bounce_m', 'bogie1_pitch_rad', 'bogie1_roll_rad',
             'bogie2_bounce_m', 'bogie2_pitch_rad', 'bogie2_roll_rad')
#: Where each degree of freedom is in the state's first half (its rate in the second).
DOF = {name: k for k, name in enumerate(DOF_NAMES)}
#: Each bogie's first degree of freedom (its bounce; pitch and roll follow).
BOGIE_START = {'1': DOF['bogie1_bounce_m'], '2': DOF['bogie2_bounce_m']}
#: The inputs of a step: the 8 axle boxes' seats, then their rates, then the 10 generalised
#: forces.
SEATS, SEAT_RATES, FORCES = slice(0, 8), slice(8, 16), slice(16, 26)
RAILS = slice(0, 16)
#: The airsprings in the order of the coach's inputs: bogie 1 (front) left and right,
#: then bogie 2.
AIRSPRING_POSITIONS = (('1', +1), ('1', -1), ('2', +1), ('2', -1))
#: The wheels: per wheelset (bogie 1 leading, its trailing, bogie 2 leading, trailing),
#: left then right.
WHEEL_NAMES = tuple(f'{axle}{side}' for axle in ('1', '2', '3', '4') for side in 'LR')
#: A free-free uniform beam's first bending mode: ``beta L`` and the shape's constant.
_BETA_L, _SIGMA = 4.730040745, 0.982502215


@dataclass(frozen=True)
class CoachParameters:
    """A coach's masses, geometry and suspension, SI (``config/vehicle.yaml`` says where
    each value comes from)."""

    body_mass_kg: float
    body_pitch_inertia_kg_m2: float
    body_roll_inertia_kg_m2: float
    body_length_m: float
    body_bending_frequency_Hz: float
    body_bending_damping_ratio: float
    body_cg_height_m: float                 # above the airsprings' seats
    bogie_mass_kg: float
    bogie_pitch_inertia_kg_m2: float
    bogie_roll_inertia_kg_m2: float
    bogie_cg_height_m: float                # above the axle boxes' springs
    wheelset_mass_kg: float
    bogie_pivot_half_distance_m: float      # l: body centre to each bogie centre
    half_wheelbase_m: float                 # a
    primary_half_spacing_m: float           # b1: bogie centre to each axle box, laterally
    secondary_half_spacing_m: float         # b2: to each airspring
    primary_stiffness_N_m: float            # per axle box
    primary_damping_N_s_m: float            # per axle box
    secondary_damping_N_s_m: float          # per damper, one beside each airspring
    anti_roll_stiffness_N_m_rad: float      # per bogie
    emergency_clearance_m: float            # crushing where the emergency spring touches
    extension_clearance_m: float            # extension where the stop holds the bellow
    stop_stiffness_N_m: float               # of both
    # The heights that carry the curve's lateral forces down to the rails.
    secondary_height_m: float = 0.35        # the airsprings' seats above the primary springs
    primary_height_m: float = 0.60          # the primary springs above the rails
    wheel_radius_m: float = 0.4575          # the axle (the wheelset's centre) above them

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{f.name} = {value!r}: expected a finite number >= 0')
        for name in ('body_mass_kg', 'bogie_mass_kg', 'body_pitch_inertia_kg_m2',
                     'body_roll_inertia_kg_m2', 'bogie_pitch_inertia_kg_m2',
                     'bogie_roll_inertia_kg_m2', 'body_length_m', 'body_bending_frequency_Hz'):
            if getattr(self, name) <= 0.0:
                raise ValueError(f'{name} = {getattr(self, name)!r}: expected > 0')
        if not self.half_wheelbase_m < self.bogie_pivot_half_distance_m:
            raise ValueError('half_wheelbase_m: the two bogies\' wheelsets would overlap (it must '
                             f'be below bogie_pivot_half_distance_m, '
                             f'{self.bogie_pivot_half_distance_m:g} m)')
        if not self.bogie_pivot_half_distance_m < 0.5 * self.body_length_m:
            raise ValueError('bogie_pivot_half_distance_m: the bogies must be under the body '
                             f'(half its length, {0.5 * self.body_length_m:g} m)')


def bending_shape(x, length_m: float):
    """The free-free beam's first bending mode at ``x`` [m] from the body's centre, 1 at its
    ends (uniform beam: *assumption*, a coach body is not one)."""
    xi = _BETA_L * (np.asarray(x, dtype=float) / length_m + 0.5)

    def raw(u):
        return np.cosh(u) + np.cos(u) - _SIGMA * (np.sinh(u) + np.sin(u))
    return raw(xi) / raw(0.0)


class Coach:
    """The coach's matrices, its exact step, and what it feels.

    Parameters
    ----------
    parameters : CoachParameters
    step_s : float
        The fixed step [s] of :meth:`step`.
    flexible : bool
        Whether the body's bending mode is a degree of freedom (False: held at 0).
    """

    def __init__(self, parameters: CoachParameters, step_s: float = 1e-3,
                 flexible: bool = True):
        self.parameters = p = parameters
        self.step_s = step_s
        self.flexible = flexible
        n = len(DOF_NAMES)
        self.mass_matrix = np.diag([
            p.body_mass_kg, p.body_pitch_inertia_kg_m2, p.body_roll_inertia_kg_m2,
            self.bending_modal_mass_kg,
            *[p.bogie_mass_kg, p.bogie_pitch_inertia_kg_m2, p.bogie_roll_inertia_kg_m2] * 2])
        #: Per airspring, the row that gives its crushing from the displacements (positive
        #: compressing: the bogie's seat up, the body's down).
        self.airspring_rows = np.array([self._bogie_point(b, 0.0, side * p.secondary_half_spacing_m)
                                        - self.body_point(self._bogie_x(b),
                                                           side * p.secondary_half_spacing_m)
                                        for b, side in AIRSPRING_POSITIONS])
        #: Per axle box (wheel order), the row of the bogie's seat above it.
        self.axle_box_rows = np.array([self._bogie_point(b, xi, side * p.primary_half_spacing_m)
                                       for b, xi, side in self._axle_boxes()])
        stiffness, damping = np.zeros((n, n)), np.zeros((n, n))
        for row in self.axle_box_rows:
            stiffness += p.primary_stiffness_N_m * np.outer(row, row)
            damping += p.primary_damping_N_s_m * np.outer(row, row)
        for row in self.airspring_rows:
            damping += p.secondary_damping_N_s_m * np.outer(row, row)
        body_roll, bending = DOF['body_roll_rad'], DOF['body_bending_m']
        for bogie in ('1', '2'):
            roll = np.zeros(n)
            roll[body_roll], roll[BOGIE_START[bogie] + 2] = 1.0, -1.0
            stiffness += p.anti_roll_stiffness_N_m_rad * np.outer(roll, roll)
            # Gravity on a bogie rolled about its springs' plane: its weight's moment.
            bogie_roll = BOGIE_START[bogie] + 2
            stiffness[bogie_roll, bogie_roll] -= (p.bogie_mass_kg * GRAVITY_M_S2
                                                  * p.bogie_cg_height_m)
            # ... and the body's half it carries at its seats, h_s above the springs: rolled
            # with the bogie, its weight's line moves out by h_s phi.
            stiffness[bogie_roll, bogie_roll] -= (0.5 * p.body_mass_kg * GRAVITY_M_S2
                                                  * p.secondary_height_m)
        # ... and on the body rolled about its airsprings' seats (the pendulum's -m g h).
        stiffness[body_roll, body_roll] -= p.body_mass_kg * GRAVITY_M_S2 * p.body_cg_height_m
        omega = 2 * math.pi * p.body_bending_frequency_Hz
        stiffness[bending, bending] += self.bending_modal_mass_kg * omega ** 2
        damping[bending, bending] += (2 * p.body_bending_damping_ratio
                                      * self.bending_modal_mass_kg * omega)
        #: Per centripetal acceleration [m/s^2] at the body's and each bogie's place, the roll
        #: moments (10 x 3): the body's at its centre of gravity about its seats; each
        #: bogie's at its own about its primary springs, and its half of the body's lateral
        #: force, which it takes at the seats, h_s above them.
        self.lateral_moments = np.zeros((n, 3))
        self.lateral_moments[body_roll, 0] = -p.body_mass_kg * p.body_cg_height_m
        for k, bogie in enumerate(('1', '2')):
            self.lateral_moments[BOGIE_START[bogie] + 2, k + 1] = -(
                p.bogie_mass_kg * p.bogie_cg_height_m
                + 0.5 * p.body_mass_kg * p.secondary_height_m)
        self.stiffness_matrix, self.damping_matrix = stiffness, damping
        self._discretise()

    # -- geometry -------------------------------------------------------------------------
    def _bogie_x(self, bogie: str) -> float:
        return self.parameters.bogie_pivot_half_distance_m * (1.0 if bogie == '1' else -1.0)

    def body_point(self, x: float, y: float) -> np.ndarray:
        """The row that gives the body's vertical displacement at ``(x, y)`` [m] (x towards
        bogie 1, y to the left): also, by virtual work, the generalised forces of a unit
        vertical force there."""
        row = np.zeros(len(DOF_NAMES))
        row[:4] = 1.0, x, y, bending_shape(x, self.parameters.body_length_m)
        return row

    @staticmethod
    def _bogie_point(bogie: str, xi: float, y: float) -> np.ndarray:
        """The row of bogie ``bogie``'s vertical displacement at ``(xi, y)`` from its centre."""
        row = np.zeros(len(DOF_NAMES))
        start = BOGIE_START[bogie]
        row[start:start + 3] = 1.0, xi, y
        return row

    def _axle_boxes(self):
        """``(bogie, xi, side)`` of each axle box, in the wheels' order."""
        a = self.parameters.half_wheelbase_m
        return [(bogie, xi, side) for bogie in ('1', '2') for xi in (a, -a) for side in (1, -1)]

    @property
    def wheel_offsets_m(self) -> np.ndarray:
        """Per wheel (:data:`WHEEL_NAMES`), its distance ahead of the body's centre [m]."""
        return np.array([self._bogie_x(b) + xi for b, xi, _ in self._axle_boxes()])

    @property
    def bending_modal_mass_kg(self) -> float:
        """The bending mode's modal mass: the body's mass times its shape's mean square (a
        uniform beam, the shape 1 at its ends)."""
        p = self.parameters
        x = np.linspace(-0.5, 0.5, 2001) * p.body_length_m
        squares = bending_shape(x, p.body_length_m) ** 2
        mean_square = (np.sum(squares) - 0.5 * (squares[0] + squares[-1])) / (len(x) - 1)
        return float(p.body_mass_kg * mean_square)

    # -- static loads ---------------------------------------------------------------------
    @property
    def design_airspring_forces_N(self) -> np.ndarray:
        """Each airspring's static force at the design height: a quarter of the body's weight
        (its centre of gravity midway)."""
        return np.full(4, self.parameters.body_mass_kg * GRAVITY_M_S2 / 4.0)

    @property
    def static_wheel_forces_N(self) -> np.ndarray:
        """``Q0`` of each wheel [N]: an eighth of the coach's weight."""
        p = self.parameters
        weight = (p.body_mass_kg + 2 * p.bogie_mass_kg + 4 * p.wheelset_mass_kg) * GRAVITY_M_S2
        return np.full(8, weight / 8.0)

    # -- the inputs -----------------------------------------------------------------------
    def axle_box_inputs(self, left, right):
        """The heights of the axle boxes' seats on the wheelsets [m] from each wheel's rails
        (``left``, ``right``: per wheel pair, the rails under it): the axle's mean plus its
        cant, ``(left - right) / s``, times the box's lateral place ``b1``."""
        left, right = np.asarray(left, dtype=float), np.asarray(right, dtype=float)
        mean, cant = 0.5 * (left + right), (left - right) / RAIL_SPACING_M
        b1 = self.parameters.primary_half_spacing_m
        out = np.empty(left.shape[:-1] + (8,))
        out[..., 0::2], out[..., 1::2] = mean + b1 * cant, mean - b1 * cant
        return out

    def generalised_forces(self, airspring_N, centripetal_acceleration_m_s2=0.0):
        """The generalised forces [N, N m] of the airsprings' forces (per airspring, positive
        pushing body and bogie apart; the stops' too) less their design share, and of the
        curve's centripetal acceleration ``v^2 / R`` [m/s^2] (positive: a curve to the
        right, the bodies pushed out to the left) at the body's and each bogie's place
        (three values, or one for all): its roll moments at the centres of gravity. The
        cant's share of the unbalanced acceleration (``- g cant / s``) is gravity on the
        bodies rolled with the rails: the stiffness matrix's ``- m g h`` terms."""
        forces = -self.airspring_rows.T @ (np.asarray(airspring_N, dtype=float)
                                           - self.design_airspring_forces_N)
        return forces + self.lateral_moments @ np.broadcast_to(
            np.asarray(centripetal_acceleration_m_s2, dtype=float), (3,))

    def stop_forces(self, crushing_m) -> np.ndarray:
        """The emergency springs' and extension stops' forces [N] at each airspring's
        crushing (positive pushing apart)."""
        p = self.parameters
        z = np.asarray(crushing_m, dtype=float)
        return p.stop_stiffness_N_m * (np.maximum(z - p.emergency_clearance_m, 0.0)
                                       + np.minimum(z + p.extension_clearance_m, 0.0))

    # -- the exact step -------------------------------------------------------------------
    def _discretise(self) -> None:
        """``s' = A s + B v``, ``s = (x, x')``, ``v = (u, u', g)``: the axle boxes' seats
        (8), their rates (8) and the generalised forces (10); stepped exactly over ``h``
        with ``u`` and ``u'`` linear across the step and ``g`` held."""
        n = len(DOF_NAMES)
        inverse = np.linalg.inv(self.mass_matrix)
        k, c = self.stiffness_matrix.copy(), self.damping_matrix.copy()
        rails_k = self.parameters.primary_stiffness_N_m * self.axle_box_rows.T
        rails_c = self.parameters.primary_damping_N_s_m * self.axle_box_rows.T
        inputs = np.hstack([rails_k, rails_c, np.eye(n)])
        if not self.flexible:            # the bending held at 0: no force reaches it
            q = DOF['body_bending_m']
            k[q, :], k[:, q], c[q, :], c[:, q], inputs[q, :] = 0.0, 0.0, 0.0, 0.0, 0.0
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.eye(n)
        a[n:, :n], a[n:, n:] = -inverse @ k, -inverse @ c
        b = np.vstack([np.zeros((n, inputs.shape[1])), inverse @ inputs])
        self.state_matrix, self.input_matrix = a, b
        m = b.shape[1]
        # expm of [[A, B, 0], [0, 0, I/h], [0, 0, 0]] h: Phi, its integral and the ramp's.
        block = np.zeros((2 * n + 2 * m, 2 * n + 2 * m))
        block[:2 * n, :2 * n] = a * self.step_s
        block[:2 * n, 2 * n:2 * n + m] = b * self.step_s
        block[2 * n:2 * n + m, 2 * n + m:] = np.eye(m)
        e = expm(block)
        self._phi = e[:2 * n, :2 * n]
        held = e[:2 * n, 2 * n:2 * n + m]            # int_0^h e^{A s} ds B
        ramp = e[:2 * n, 2 * n + m:]                 # int_0^h e^{A s} (h - s)/h ds B
        self._from_start, self._from_change = held, ramp
        self._airspring_drive = self.airspring_drive

    def step(self, state, rails_start, rails_end, forces) -> np.ndarray:
        """The state ``(x, x')`` one step later, from ``state``: the axle boxes' seats and
        their rates ``(u, u')`` (16) at the step's start and end, the generalised forces
        (10, :meth:`generalised_forces`) held over it."""
        v0 = np.concatenate([rails_start, forces])
        change = np.concatenate([np.asarray(rails_end) - rails_start, np.zeros(len(forces))])
        return self._phi @ state + self._from_start @ v0 + self._from_change @ change

    # -- the same step, a run at a time ---------------------------------------------------
    def track_drive(self, seats, centripetal_acceleration_m_s2) -> np.ndarray:
        """What the rails and the curve add to each step of a run (steps x states): the
        axle boxes' seats and rates ``seats`` (steps + 1 x 16) linear over each step, the
        centripetal acceleration at the body's and the bogies' places (steps + 1 x 3, or
        steps + 1: the same for all) held, less the airsprings' design share. With
        :meth:`airspring_drive`, the terms of :meth:`step` that do not depend on the state,
        for a whole run at once."""
        seats = np.asarray(seats, dtype=float)
        lateral = self._lateral(centripetal_acceleration_m_s2, len(seats))[:-1]
        start, change = self._from_start[:, RAILS], self._from_change[:, RAILS]
        forces = self._from_start[:, FORCES]
        return (seats[:-1] @ start.T + (seats[1:] - seats[:-1]) @ change.T
                + lateral @ (forces @ self.lateral_moments).T
                - self._airspring_drive @ self.design_airspring_forces_N)

    @staticmethod
    def _lateral(values, steps: int) -> np.ndarray:
        """Centripetal accelerations as steps x 3 (one value a step: the same for all)."""
        values = np.asarray(values, dtype=float)
        return np.broadcast_to(values[:, None] if values.ndim == 1 else values, (steps, 3))

    @property
    def transition_matrix(self) -> np.ndarray:
        """``Phi = e^(A h)``: what the state alone becomes over a step (:meth:`fast_step`)."""
        return self._phi

    @property
    def airspring_drive(self) -> np.ndarray:
        """``(states x 4)``: what each airspring's force above its design share adds to a
        step (the forces held over it)."""
        return self._from_start[:, FORCES] @ -self.airspring_rows.T

    def fast_step(self, state, drive, airspring_N) -> np.ndarray:
        """:meth:`step` with the rails' and the curve's part given (a row of
        :meth:`track_drive`, the airsprings' design share taken off there) and the
        airsprings' (and stops') forces [N]: two products."""
        return self._phi @ state + drive + self._airspring_drive @ airspring_N

    def derivative(self, state, rails, forces) -> np.ndarray:
        """``s' = A s + B v``, at a state and its inputs (the accelerations: its second half)."""
        return self.state_matrix @ state + self.input_matrix @ np.concatenate([rails, forces])

    # -- what it feels --------------------------------------------------------------------
    def crushings(self, state):
        """``(crushing [m], rate [m/s])`` of each airspring."""
        n = len(DOF_NAMES)
        return self.airspring_rows @ state[:n], self.airspring_rows @ state[n:]

    def floor_rows(self) -> np.ndarray:
        """The rows of the body floor's vertical displacement above bogie 1, at the centre and
        above bogie 2 (on the centre line)."""
        l = self.parameters.bogie_pivot_half_distance_m
        return np.array([self.body_point(x, 0.0) for x in (l, 0.0, -l)])

    def accelerations(self, states, seats, airspring_N, centripetal_acceleration_m_s2) -> np.ndarray:
        """The degrees of freedom's accelerations (steps x 10) at each step's state (steps x
        20), seats and rates (steps x 16), airspring and stop forces (steps x 4) and
        centripetal accelerations (steps x 3, or steps): :meth:`derivative`, a run at
        once."""
        n = len(DOF_NAMES)
        lateral = self._lateral(centripetal_acceleration_m_s2, len(states))
        forces = ((np.asarray(airspring_N) - self.design_airspring_forces_N)
                  @ -self.airspring_rows + lateral @ self.lateral_moments.T)
        a, b = self.state_matrix[n:], self.input_matrix[n:]
        return states @ a.T + seats @ b[:, RAILS].T + forces @ b[:, FORCES].T

    @property
    def centre_of_gravity_height_m(self) -> float:
        """``H``: the whole coach's centre of gravity above the rails [m]."""
        p = self.parameters
        masses = (p.body_mass_kg, 2 * p.bogie_mass_kg, 4 * p.wheelset_mass_kg)
        heights = (p.body_cg_height_m + p.secondary_height_m + p.primary_height_m,
                   p.bogie_cg_height_m + p.primary_height_m, p.wheel_radius_m)
        return sum(m * h for m, h in zip(masses, heights)) / sum(masses)

    def lateral_wheel_transfer(self, unbalanced_m_s2) -> np.ndarray:
        """Each wheel's load [N] from the unbalanced lateral acceleration ``a_u = v^2/R - g
        cant / s`` [m/s^2] at each wheelset (steps x 4): what the wheelset's primary springs
        carry laterally (a quarter of the body, half its bogie) at their height ``h_p`` and
        its own mass at its axle's ``r``, over the contacts' spacing ``s``; positive
        ``a_u`` (a curve to the right) loads the left wheels."""
        p = self.parameters
        carried = 0.25 * p.body_mass_kg + 0.5 * p.bogie_mass_kg
        moment = (carried * p.primary_height_m + p.wheelset_mass_kg * p.wheel_radius_m) * \
            np.asarray(unbalanced_m_s2, dtype=float)
        out = np.empty(moment.shape[:-1] + (8,))
        out[..., 0::2], out[..., 1::2] = moment / RAIL_SPACING_M, -moment / RAIL_SPACING_M
        return out

    def wheel_forces(self, states, seats, rail_accelerations, unbalanced_m_s2=None) -> np.ndarray:
        """``Q`` [N] of each wheel (steps x 8, or 8 for one state): its static load, the
        primary springs' and dampers' forces carried through the wheelset to its two
        contacts (a lever ``b1 / (s/2)``), half the wheelset's mass accelerated with its
        rails (``rail_accelerations`` [m/s^2] per wheel: the rails' heights' second
        derivatives in time), and the curve's lateral load transfer at the wheelset
        (``unbalanced_m_s2`` per wheelset, :meth:`lateral_wheel_transfer`; None: none)."""
        p = self.parameters
        n = len(DOF_NAMES)
        states, seats = np.asarray(states, dtype=float), np.asarray(seats, dtype=float)
        rows = self.axle_box_rows.T
        spring = (p.primary_stiffness_N_m * (seats[..., SEATS] - states[..., :n] @ rows)
                  + p.primary_damping_N_s_m * (seats[..., SEAT_RATES] - states[..., n:] @ rows))
        left, right = spring[..., 0::2], spring[..., 1::2]
        lever = p.primary_half_spacing_m / (0.5 * RAIL_SPACING_M)
        total, moment = left + right, (left - right) * lever
        q = np.empty(spring.shape)
        q[..., 0::2], q[..., 1::2] = 0.5 * (total + moment), 0.5 * (total - moment)
        q = q + 0.5 * p.wheelset_mass_kg * np.asarray(rail_accelerations)
        if unbalanced_m_s2 is not None:
            q = q + self.lateral_wheel_transfer(unbalanced_m_s2)
        return self.static_wheel_forces_N + q


def rail_inputs(coach: Coach, track: Track, distance_m, speed_m_s: float) -> tuple:
    """``(seats, accelerations)``: per time of the run, the axle boxes' seats and rates (16)
    and each wheel's rails' vertical acceleration [m/s^2] (8: ``v^2`` times their
    curvature along the track, :meth:`.track.Track.rail_curvatures`), the coach's centre at
    ``distance_m`` [m] (an array of its positions) at ``speed_m_s``."""
    distance_m = np.asarray(distance_m, dtype=float)
    wheels = distance_m[:, None] + coach.wheel_offsets_m[0::2][None, :]     # per wheelset
    left, right, left_slope, right_slope = track.rails(wheels)
    seats = coach.axle_box_inputs(left, right)
    rates = coach.axle_box_inputs(left_slope, right_slope) * speed_m_s
    curvature = track.rail_curvatures(wheels)
    accelerations = np.empty(wheels.shape[:-1] + (8,))
    accelerations[..., 0::2] = curvature[0] * speed_m_s ** 2
    accelerations[..., 1::2] = curvature[1] * speed_m_s ** 2
    return np.concatenate([seats, rates], axis=-1), accelerations
