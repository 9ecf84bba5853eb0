"""What the FMU of a configuration computes, without FMI: its variables and its steps.

An FMU of one airspring (Table 1) or of a circuit (a car, a train) has

* inputs: each airspring's crushing and rate, ``<name>.crushing_m`` and
  ``<name>.crushing_rate_m_s`` (``airspring`` for one airspring);
* outputs: every named output of the model (``bellow_1L_pressure_Pa``,
  ``pipe_1L_mass_flow_kg_s``, ``levelling_1L_opening``, ...), each airspring's
  force ``<name>.force_N``, and for a circuit the air drawn and vented;
* parameters: the configuration's numeric keys by their dotted names (a
  circuit's connectors' as ``connectors.<name>.<key>``, those the model node
  tunes), with the configuration's values as start values, the internal
  step ``internal_step_s``, and ``inputs_at_step_end``.

:meth:`FmuModel.do_step` is the model node's lockstep
(:meth:`~..realtime.RealTimeModel.lockstep`). By default the inputs set
before ``doStep(t, h)`` are the motion at ``t``, FMI's usual convention (a
master sets its inputs at the communication point, then steps): the model
carries them to the step's end to the second order (the rate, and the
acceleration of the rates' change) and integrates to there at its internal
step, the motion interpolated (cubic Hermite on the crushings and their
rates). With ``inputs_at_step_end`` true (the lockstep's convention) they are
the motion at ``t + h``, so the outputs after a step belong to the same
instant as the inputs before it, as the lockstep's answer belongs to its
sample's stamp.

A master that connects a crushing and never sets its rate (a multibody tool
that exports positions) gets the rate derived from the crushings it sets:
the derivative, at the latest, of the quadratic through the last three
(:func:`derived_rate`). What the model refuses (a crushing beyond a stroke,
a step that fails even in substeps, a force not finite) is a sentence,
never a NaN output.
"""
from dataclasses import dataclass
import math
import re
from typing import Optional

import numpy as np

from ..configuration import (CONNECTOR_KEYS, SCHEMA, STRUCTURE_KEYS, build_circuit,
                             build_model, circuit_section, validate)
from ..realtime.model import RealTimeModel, interleaved

#: The default internal step [s]: the model sub-steps a longer communication interval.
INTERNAL_STEP_S = 1e-3
#: The SI base units FMI 2 knows (``<BaseUnit kg= m= s= A= K= mol= cd= rad=>``), and the
#: derived units the configuration's keys use, as powers of them.
BASE_UNITS = ('kg', 'm', 's', 'A', 'K', 'mol', 'cd', 'rad')
DERIVED = {'N': {'kg': 1, 'm': 1, 's': -2}, 'Pa': {'kg': 1, 'm': -1, 's': -2},
           'J': {'kg': 1, 'm': 2, 's': -2}, 'W': {'kg': 1, 'm': 2, 's': -3},
           'Hz': {'s': -1}}
#: Output names' unit suffixes (the model's own naming) -> unit.
OUTPUT_SUFFIXES = (('_kg_s', 'kg/s'), ('_Pa', 'Pa'), ('_K', 'K'), ('_kg', 'kg'),
                   ('_N', 'N'), ('_opening', ''), ('_mach', ''))


@dataclass(frozen=True)
class Variable:
    """A scalar variable of the FMU: its name, causality, unit ('' none), start value,
    description and accepted range (None: unbounded)."""

    name: str
    causality: str            # 'input', 'output' or 'parameter'
    unit: str
    start: object             # a float, or a switch's bool
    description: str
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    #: 'real', or 'boolean' (a switch: its start value True or False).
    type: str = 'real'


#: The parameter that says which instant a step's inputs belong to.
INPUTS_AT_STEP_END = 'inputs_at_step_end'


def unit_powers(unit: str) -> Optional[dict]:
    """``{'kg': 1, 'm': -1, 's': -2}`` of a unit written as the keys' descriptions write
    them (``Pa``, ``W/(m^2 K)``, ``m^3/(s Pa)``), or None if it is not a product of powers
    of known units (``N (s/m)^beta``); ``{}`` for a dimensionless ``-``.

    >>> unit_powers('W/(m^2 K)'), unit_powers('1/kg'), unit_powers('N (s/m)^beta')
    ({'kg': 1, 's': -3, 'K': -1}, {'kg': -1}, None)
    """
    if unit in ('-', ''):
        return {}
    numerator, _, denominator = unit.partition('/')
    powers = {}
    for part, sign in ((numerator, 1), (denominator, -1)):
        for factor in part.strip().strip('()').split():
            match = re.fullmatch(r'([A-Za-z]+|1)(?:\^(-?\d+))?', factor)
            if match is None:
                return None
            symbol, exponent = match.group(1), sign * int(match.group(2) or 1)
            if symbol == '1':
                continue
            base = DERIVED.get(symbol, {symbol: 1} if symbol in BASE_UNITS else None)
            if base is None:
                return None
            for name, power in base.items():
                powers[name] = powers.get(name, 0) + power * exponent
    return {name: power for name, power in powers.items() if power}


def _described_unit(description: str) -> str:
    """The unit of a key from its description's last ``[...]``, if FMI can define it."""
    found = re.findall(r'\[([^\]]+)\]', description)
    if not found or unit_powers(found[-1]) is None or found[-1] == '-':
        return ''
    return found[-1]


def output_unit(name: str) -> str:
    """The unit of a model's output from its name's suffix ('' dimensionless)."""
    for suffix, unit in OUTPUT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return ''


def _bounds(key) -> tuple:
    """A key's closed bounds (an open lower bound is not FMI's ``min``: left out)."""
    low = None if key.minimum is None or key.exclusive_minimum else float(key.minimum)
    high = None if key.maximum is None else float(key.maximum)
    return low, high


class FmuModel:
    """A configuration (its YAML, ``raw``) as the FMU steps it; ``model``: another model
    for a one-airspring configuration (one of
    :data:`~..configuration.MODEL_NAMES`)."""

    def __init__(self, raw: dict, model: Optional[str] = None):
        self.raw = raw
        self.is_circuit = 'circuit' in raw
        if model is not None and self.is_circuit:
            raise ValueError('--model chooses a one-airspring configuration\'s model; a '
                             'circuit\'s pipes say their own (kind)')
        self._model_name = model
        if self.is_circuit:             # its mistakes first, each a sentence
            build_circuit(circuit_section(raw))
        self._tunable = {}              # a circuit's parameter -> (connector, key)
        self.parameters = self._parameter_variables()
        self.values = {v.name: v.start for v in self.parameters}
        self._build()
        self.inputs = {v.name: 0.0 for v in self.input_variables()}
        self._force_names = [f'{n}.force_N' for n in self.airspring_names]
        self._input_names = ([f'{n}.crushing_m' for n in self.airspring_names],
                             [f'{n}.crushing_rate_m_s' for n in self.airspring_names])
        self._realtime = None
        self._outputs = None            # the named outputs, once computed at this instant
        self._force_values = {}
        self.rates_set = set()          # the airsprings whose rate the master has set,
        self.crushings_set = set()      # and whose crushing
        self._crushings = []            # (instant [s], crushings [m]) of the last two steps

    # -- values by name (the FMU's getters and setters) ------------------------------------
    def variables(self) -> list:
        """Every variable, in the order of their value references: parameters, inputs,
        outputs."""
        return self.parameters + self.input_variables() + self.output_variables()

    def value(self, name: str):
        """A variable's value now: a parameter's, an input's, or an output's at the state's
        time (before the start, at rest where the inputs put the bellows)."""
        if name in self.values:
            return self.values[name]
        if name in self.inputs:
            return self.inputs[name]
        if name in self._force_values and self._realtime is not None:
            return self._force_values[name]
        return self.output_values()[name]

    def set_value(self, name: str, value) -> None:
        """A parameter (used when the model starts: :meth:`start`) or an input (the motion
        of the next step), its value checked by the caller."""
        if name in self.values:
            self.values[name] = bool(value) if isinstance(value, bool) else float(value)
            return
        self.inputs[name] = float(value)
        airspring, _, quantity = name.rpartition('.')
        if quantity == 'crushing_rate_m_s':
            self.rates_set.add(airspring)
        else:
            self.crushings_set.add(airspring)

    def derived_rates(self) -> list:
        """The airsprings whose crushing the master sets and whose rate it never set: their
        rates are derived from the crushings."""
        return [n for n in self.airspring_names
                if n in self.crushings_set and n not in self.rates_set]

    def time(self) -> float:
        """The model's time [s] (the last step's end; the start time before a step)."""
        return self._realtime.t if self._realtime is not None else math.nan

    # -- variables -------------------------------------------------------------------------
    def _parameter_variables(self) -> list:
        variables = [Variable('internal_step_s', 'parameter', 's', INTERNAL_STEP_S,
                              'the fixed integration step inside a communication step [s]',
                              1e-6, 1.0),
                     Variable(INPUTS_AT_STEP_END, 'parameter', '', False,
                              'false (FMI\'s usual convention): the inputs set before '
                              'doStep(t, h) are the motion at t, carried over the step to the '
                              'second order; true: at t + h (the lockstep: outputs and inputs '
                              'of one instant)', type='boolean')]
        if not self.is_circuit:
            config = validate(self.raw, {} if self._model_name is None
                              else {'model': self._model_name})
            for key in SCHEMA:
                value = config[key.path]
                if isinstance(value, (int, float)) and not isinstance(value, bool):
                    variables.append(Variable(key.path, 'parameter',
                                              _described_unit(key.description), float(value),
                                              key.description, *_bounds(key)))
            return variables
        for name, values in circuit_section(self.raw)['connectors'].items():
            for key in CONNECTOR_KEYS[values['kind']]:
                value = values.get(key.path, key.default)
                if key.path in STRUCTURE_KEYS or isinstance(value, bool) or not isinstance(
                        value, (int, float)):
                    continue
                # A train's connector names have dots of their own (car1.pipe_1L).
                self._tunable[f'connectors.{name}.{key.path}'] = (name, key.path)
                variables.append(Variable(f'connectors.{name}.{key.path}', 'parameter',
                                          _described_unit(key.description), float(value),
                                          f'{values["kind"]} {name}: {key.description}',
                                          *_bounds(key)))
        return variables

    def _build(self) -> None:
        """The model of the configuration with the parameters' current values."""
        if self.is_circuit:
            raw = circuit_section(self.raw)
            raw = {**raw, 'connectors': {name: dict(values) for name, values in
                                         raw['connectors'].items()}}
            for name, (connector, key) in self._tunable.items():
                raw['connectors'][connector][key] = self.values[name]
            vehicle = build_circuit(raw)
            self.model, self.airspring_names = vehicle.circuit, tuple(vehicle.airspring_names)
            self._force_order = vehicle.force_indices(self.airspring_names)
            self._supplies = [f'{n}_net_inflow_kg' for n in vehicle.supplies]
            self._atmospheres = [f'{n}_net_inflow_kg' for n in vehicle.atmospheres]
        else:
            overrides = {k: v for k, v in self.values.items()
                         if k not in ('internal_step_s', INPUTS_AT_STEP_END)}
            if self._model_name is not None:
                overrides['model'] = self._model_name
            self.model = build_model(validate(self.raw, overrides))
            self.airspring_names = ('airspring',)
            self._force_order = np.array([0])
            self._supplies = self._atmospheres = []

    def input_variables(self) -> list:
        variables = []
        for name in self.airspring_names:
            which = 'the airspring' if name == 'airspring' else f'airspring {name}'
            variables.append(Variable(f'{name}.crushing_m', 'input', 'm', 0.0,
                                      f'{which}: bellow crushing z, positive compresses [m]'))
            variables.append(Variable(f'{name}.crushing_rate_m_s', 'input', 'm/s', 0.0,
                                      f'{which}: crushing rate dz/dt [m/s]'))
        return variables

    def output_variables(self) -> list:
        """The outputs, their start values at rest (:meth:`_rest_values`, its order)."""
        described = {f'{name}.force_N': ('N', f'airspring {name}: force A_e (p_b - p_a) on '
                                              'the carbody, positive pushing it away [N]')
                     for name in self.airspring_names}
        if self.is_circuit:
            described['air_drawn_kg'] = ('kg', 'air given by the supplies since the start [kg]')
            described['air_vented_kg'] = ('kg', 'air taken by the atmospheres since the start '
                                                '[kg]')
        variables = []
        for name, value in self._rest_values().items():
            unit, description = described.get(name, (output_unit(name),
                                                     f'the model\'s output {name}'))
            variables.append(Variable(name, 'output', unit, value, description))
        return variables

    # -- steps -----------------------------------------------------------------------------
    def _motion(self) -> tuple:
        inputs, (crushings, rates) = self.inputs, self._input_names
        return (np.array([inputs[n] for n in crushings]),
                np.array([inputs[n] for n in rates]))

    def start(self, t0: float) -> Optional[str]:
        """At rest at ``t0`` [s] with the bellows at the inputs' crushings (the model built
        with the parameters set so far); a sentence if it cannot start there."""
        step = self.values['internal_step_s']
        low, high = self.parameters[0].minimum, self.parameters[0].maximum
        if not (math.isfinite(step) and low <= step <= high):
            return f'internal_step_s = {step!r}: expected a step in [{low:g}, {high:g}] s'
        try:
            self._build()
        except ValueError as error:          # a ConfigError: a parameter refused
            return str(error)
        z, z_dot = self._motion()
        problem = self.model.input_problem(interleaved(z, z_dot))
        if problem is not None:
            return f'the inputs at the start: {problem}'
        # At rest at t0 where the inputs put the bellows; the first step's inputs are then
        # the first sample, reached from there.
        self._realtime = RealTimeModel(self.model, step, t0=t0, max_sample_gap_s=math.inf)
        self._realtime.restart(t0, z, z_dot)
        self._previous_rates = None     # (time, rates) set before the last step: FMI's usual
        #                                 convention extrapolates with their change
        self._crushings = [(t0, z)]
        return self._take_outputs()

    def do_step(self, t: float, h: float) -> Optional[str]:
        """Integrate from ``t`` to ``t + h`` [s] to the inputs set (the motion at the step's
        end); a sentence if the model refused or failed (its state then is the step's
        start), else None."""
        realtime = self._realtime
        if abs(t - realtime.t) > 1e-9 * max(1.0, abs(t)):
            return (f'a step from {t:.9g} s; the model is at {realtime.t:.9g} s: a co-'
                    'simulation step starts where the last one ended')
        failed = realtime.failed_steps
        snapshot = realtime.snapshot()
        z, z_dot = self._motion()
        instant = t + h if self.values[INPUTS_AT_STEP_END] else t
        # The crushings set at the last steps' instants and this one's, as set (not carried).
        crushings = [c for c in self._crushings if c[0] < instant][-2:] + [(instant, z)]
        z_dot = self._with_derived_rates(crushings, z_dot)
        rates = z_dot
        if not self.values[INPUTS_AT_STEP_END]:
            z, z_dot = self._carried(z, z_dot, h)
        # A master's rates are its motion's, whatever its step (no hole to cross).
        refusal = realtime.lockstep(t + h, z, z_dot, trust_rates=True)
        if refusal is None and realtime.failed_steps > failed:
            refusal = f'the step to {t + h:.9g} s failed: {realtime.last_problem}'
        if refusal is None:
            refusal = self._take_outputs()
        if refusal is not None:
            realtime.restore(snapshot)
        else:
            self._previous_rates = (t, rates)
            self._crushings = crushings
        return refusal

    def _with_derived_rates(self, points: list, z_dot):
        """``z_dot`` [m/s] with the rates the master never set derived from the crushings
        (:func:`derived_rate` through ``points``, the last steps' ``(instant, crushings)``
        and this one's, at the last)."""
        derived = [self.airspring_names.index(n) for n in self.derived_rates()]
        if not derived:
            return z_dot
        z_dot = z_dot.copy()
        for k in derived:
            z_dot[k] = derived_rate([p[0] for p in points], [p[1][k] for p in points])
        return z_dot

    def _carried(self, z, z_dot, h: float) -> tuple:
        """The motion set at a step's start ``(z, z_dot)`` carried to its end, ``h`` [s]
        later: by the rate, and by the acceleration the last step's rates give (a Taylor
        polynomial of the second order; the first step, of the first)."""
        previous = self._previous_rates
        if previous is None or not previous[0] < self._realtime.t:
            return z + z_dot * h, z_dot
        acceleration = (z_dot - previous[1]) / (self._realtime.t - previous[0])
        return z + z_dot * h + 0.5 * acceleration * h * h, z_dot + acceleration * h

    def _take_outputs(self) -> Optional[str]:
        """The forces at the state's time, checked (a sentence if not finite); the named
        outputs are computed when first read (:meth:`output_values`): a master that reads
        the forces alone does not pay for the 65 outputs of a car every step."""
        realtime = self._realtime
        try:
            forces = self._forces(realtime.stepper.x, realtime.inputs)
        except (ValueError, ArithmeticError) as error:
            return f'at {realtime.t:.9g} s: the forces not computed: {error}'
        values = forces.tolist()        # a few numbers: Python's checks are the faster
        if not all(map(math.isfinite, values)):
            return (f'at {realtime.t:.9g} s: forces {values} N: not finite, the state left '
                    'the model\'s domain')
        self._force_values = dict(zip(self._force_names, values))
        self._outputs = None
        return None

    def _forces(self, x, inputs) -> np.ndarray:
        """The bellows' forces [N] alone (:meth:`~..physics.circuit.PneumaticCircuit.
        bellow_forces`, a monolithic model's ``bellow_force``), the airsprings' order."""
        if hasattr(self.model, 'bellow_forces'):
            return self.model.bellow_forces(x, inputs)[self._force_order]
        return np.array([self.model.bellow_force(x, inputs)])

    def force_values(self) -> dict:
        """Each airspring's force [N] at the state's time, by variable name."""
        return dict(self._force_values)

    def _rest_values(self) -> dict:
        """The outputs at rest with the inputs set so far: what a master reads during
        initialisation, before the model starts."""
        z, z_dot = self._motion()
        inputs = interleaved(z, z_dot)
        x = np.array(self.model.initial_state(inputs))
        outputs = self.model.outputs(0.0, x, inputs)
        values = {n: float(f) for n, f in zip(self._force_names, self._forces(x, inputs))}
        values.update(self._named(outputs))
        return values

    def _named(self, outputs: dict) -> dict:
        """The model's outputs as the FMU's variables (and a circuit's air drawn, vented)."""
        values = {}
        if self.is_circuit:
            values['air_drawn_kg'] = 0.0 - float(sum(outputs[k] for k in self._supplies))
            values['air_vented_kg'] = float(sum(outputs[k] for k in self._atmospheres))
        values.update((name, float(value)) for name, value in outputs.items())
        return values

    def output_values(self) -> dict:
        """Every output's value at the state's time, by variable name (the named outputs
        computed once a step, when first asked for)."""
        if self._realtime is None:
            return self._rest_values()
        if self._outputs is None:
            realtime = self._realtime
            outputs = self.model.outputs(realtime.t, realtime.stepper.x, realtime.inputs)
            self._outputs = {**self._force_values, **self._named(outputs)}
        return self._outputs

    # -- the FMU's state -------------------------------------------------------------------
    def snapshot(self) -> dict:
        """The state of the model and the inputs (FMI's GetFMUstate), JSON-serialisable."""
        previous = self._previous_rates
        return {'realtime': _listed(self._realtime.snapshot()), 'inputs': dict(self.inputs),
                'forces': dict(self._force_values),
                'previous_rates': None if previous is None else [previous[0],
                                                                 previous[1].tolist()],
                'crushings': [[t, z.tolist()] for t, z in self._crushings],
                'rates_set': sorted(self.rates_set),
                'crushings_set': sorted(self.crushings_set), 'parameters': dict(self.values)}

    def check_snapshot(self, state: dict) -> None:
        """A ValueError, KeyError or TypeError if ``state`` (a deserialised snapshot) is not
        one of this model's: its keys, inputs, parameters and sizes."""
        if set(state['inputs']) != set(self.inputs) or set(state['parameters']) != set(
                self.values) or set(state['forces']) != set(self._force_names):
            raise ValueError('its variables are another FMU\'s')
        mine = self._realtime.snapshot() if self._realtime is not None else None
        if mine is not None:
            for key, value in mine.items():
                theirs = state['realtime'][key]
                if np.shape(theirs) != np.shape(value):
                    raise ValueError(f'{key}: shape {np.shape(theirs)}, expected '
                                     f'{np.shape(value)}')

    def restore(self, state: dict) -> None:
        """Back to a :meth:`snapshot` (FMI's SetFMUstate)."""
        self.check_snapshot(state)
        self._realtime.restore(_arrays(state['realtime']))
        self.inputs = dict(state['inputs'])
        self.values = dict(state['parameters'])
        self._force_values, self._outputs = dict(state['forces']), None
        previous = state['previous_rates']
        self._previous_rates = None if previous is None else (previous[0],
                                                              np.array(previous[1]))
        self._crushings = [(t, np.array(z)) for t, z in state['crushings']]
        self.rates_set, self.crushings_set = set(state['rates_set']), set(state['crushings_set'])


def derived_rate(times, values) -> float:
    """The rate [1/s] at the last of up to three samples: the derivative there of the
    polynomial through them (a quadratic: second-order exact on any spacing; one sample:
    0, at rest).

    >>> derived_rate([0.0, 1.0, 3.0], [0.0, 1.0, 9.0])      # t^2 at t = 3
    6.0
    """
    if len(times) == 1:
        return 0.0
    if len(times) == 2:
        return (values[1] - values[0]) / (times[1] - times[0])
    (t0, t1, t2), (z0, z1, z2) = times, values
    # d/dt of Lagrange's quadratic at t2.
    return (z0 * (t2 - t1) / ((t0 - t1) * (t0 - t2))
            + z1 * (t2 - t0) / ((t1 - t0) * (t1 - t2))
            + z2 * (2 * t2 - t0 - t1) / ((t2 - t0) * (t2 - t1)))


def _listed(snapshot: dict) -> dict:
    return {k: v.tolist() if isinstance(v, np.ndarray) else v for k, v in snapshot.items()}


def _arrays(snapshot: dict) -> dict:
    return {k: np.array(v) if isinstance(v, list) else v for k, v in snapshot.items()}
