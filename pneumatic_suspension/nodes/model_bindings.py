"""What pneumatic_model_node simulates: the paper's airspring, or a vehicle's circuit.

The node's shell (time, lockstep, refusals, diagnostics) is the same for
both; a binding says what differs:

* :class:`AirspringBinding` -- one airspring of the paper's models (a Table 1
  style configuration): its keys as parameters (``pipe.length_m``), the
  displacement of one JointState entry, the one-airspring topics
  (``bellow_pressure``, ``bellow_force``, ...). A parameter change rebuilds
  the model at rest.
* :class:`CircuitBinding` -- a circuit configuration (``circuit:``, see
  :mod:`..configuration.circuit`): the displacements of all its airsprings from one
  JointState, by name; one ``circuit_state`` message per step and the forces
  as a JointState's efforts. Its connectors' numeric keys are parameters by
  dotted names (``connectors.levelling_1L.dead_band_m``); a change keeps the
  circuit's state (pressures, masses, valve openings): a valve retuned
  while the car runs does not empty its bellows.
"""
import copy

from rclpy.parameter import Parameter

from ..configuration import (CONNECTOR_KEYS, MONOLITHIC_MODELS, SCHEMA, STRUCTURE_KEYS,
                             build_circuit, build_model, circuit_section, validate)
from ..interfaces import joint_state_sample
from .messages import OUTPUT_TOPICS, AirspringOutputs, CircuitOutputs
from .ros_common import parameter_descriptor


def _declare(node, name: str, value, description: str, value_range) -> None:
    """One configuration key as a parameter: typed without a value if derived (None)."""
    descriptor = parameter_descriptor(description, value_range)
    if value is None:
        node.declare_parameter(name, Parameter.Type.DOUBLE, descriptor)
    else:
        node.declare_parameter(name, value, descriptor)


def _range(key):
    """A key's closed range for the descriptor (open ones the configuration checks)."""
    if key.minimum is not None and key.maximum is not None:
        return key.minimum, key.maximum
    return None


class AirspringBinding:
    """One airspring of the paper's models, configured by :data:`~..configuration.SCHEMA` keys."""

    output_topics = OUTPUT_TOPICS
    #: The topic whose second publisher means two airsprings share a namespace.
    conflict_topic = 'bellow_force'
    #: The answer a co-simulation waits for (a closed-loop excitation's answer_topic).
    answer_topic = 'bellow_force'
    #: A parameter change restarts the model at rest (another model may have other states).
    keeps_state = False

    def __init__(self, node, raw: dict):
        self._node, self._raw = node, raw
        config = validate(raw)
        for key in SCHEMA:
            _declare(node, key.path, config[key.path],
                     f'{key.description}; accepted: {key.accepted()}', _range(key))
        self.config = validate(raw, self._values())
        self.model = build_model(self.config)

    def owns(self, name: str) -> bool:
        return name in {key.path for key in SCHEMA}

    def _values(self, changes=()) -> dict:
        values = {}
        for key in SCHEMA:
            parameter = self._node.get_parameter_or(key.path)
            if parameter.type_ != Parameter.Type.NOT_SET:
                values[key.path] = parameter.value
        values.update((p.name, p.value) for p in changes)
        return values

    def rebuilt(self, changes):
        """``(config, model)`` with ``changes`` applied; ConfigError or ValueError if refused."""
        config = validate(self._raw, self._values(changes))
        return config, build_model(config)

    def use(self, config, model) -> None:
        self.config, self.model = config, model

    @property
    def description(self) -> str:
        return self.config['model']

    def warnings(self) -> list:
        """Start-up warnings: adiabatic chambers heat up without bound under excitation."""
        adiabatic = [c for c in ('bellow', 'tank')
                     if self.config[f'{c}.heat_transfer_coefficient_W_m2K'] == 0.0]
        if not adiabatic or self.config['model'] in MONOLITHIC_MODELS:
            return []
        return [f'{" and ".join(adiabatic)} adiabatic (as the paper\'s test): under sustained '
                'excitation the air heats up without bound (over 2 K per cycle at 10 Hz); for '
                'long runs leave <chamber>.heat_transfer_coefficient_W_m2K out (defaults '
                '100 and 50, docs/models.md) or set it']

    def select(self, message, airspring_name: str) -> tuple:
        """``(z, z_dot)`` of this airspring; SelectionError if the message lacks it."""
        return joint_state_sample(message, airspring_name)

    checked_outputs = staticmethod(AirspringOutputs.checked_outputs)
    messages = staticmethod(AirspringOutputs.messages)

    def temperatures(self, outputs: dict) -> dict:
        return {'bellow': outputs['bellow_temperature_K'], 'tank': outputs['tank_temperature_K']}


class CircuitBinding:
    """A vehicle's circuit (``circuit:`` configuration), all its airsprings in one message."""

    output_topics = CircuitOutputs.output_topics
    conflict_topic = 'circuit_state'
    answer_topic = 'airspring_forces'
    #: A connector's new parameters keep the state: same chambers, same connectors.
    keeps_state = True

    def __init__(self, node, raw: dict):
        self._node, self._raw = node, raw
        build_circuit(raw['circuit'])        # the file's mistakes first, naming their keys
        self._tunable = {}                 # parameter name -> (connector, key)
        for name, values in raw['circuit']['connectors'].items():
            for key in CONNECTOR_KEYS[values['kind']]:
                if key.path in STRUCTURE_KEYS:
                    continue
                parameter = f'connectors.{name}.{key.path}'
                self._tunable[parameter] = (name, key.path)
                value = values.get(key.path, key.default)
                if isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)     # a DOUBLE parameter, though the YAML says 0
                _declare(node, parameter, value,
                         f'{values["kind"]} {name}: {key.description}; accepted: '
                         f'{key.accepted()}', _range(key))
        # With the values given at start-up (--ros-args -p, a parameter file).
        given = [node.get_parameter_or(name) for name in self._tunable]
        (self._raw, self.vehicle), self.model = self.rebuilt(
            [p for p in given if p.type_ != Parameter.Type.NOT_SET])
        self._io = CircuitOutputs(self.vehicle)
        # The chambers the thermal monitor watches (supplies and atmospheres are fixed).
        self._chamber_names = [c.name for c in self.model.chambers]
        self._chambers = [i for i, c in enumerate(self.model.chambers)
                          if not c.boundary_pressure_Pa]

    def owns(self, name: str) -> bool:
        return name in self._tunable

    def rebuilt(self, changes):
        """``(raw, circuit)`` with the connectors' keys changed; ConfigError if refused."""
        raw = copy.deepcopy(self._raw)
        for parameter in changes:
            connector, key = self._tunable[parameter.name]
            raw['circuit']['connectors'][connector][key] = parameter.value
        vehicle = build_circuit(raw['circuit'])
        return (raw, vehicle), vehicle.circuit

    def use(self, config, model) -> None:
        self._raw, self.vehicle = config
        self.model = model
        self._io = CircuitOutputs(self.vehicle)

    @property
    def description(self) -> str:
        circuit = self.model
        return (f'circuit of {len(self.vehicle.airspring_names)} airsprings '
                f'({", ".join(self.vehicle.airspring_names)}), {len(circuit.chambers)} chambers, '
                f'{len(circuit.connectors)} connectors')

    def warnings(self) -> list:
        return []

    def select(self, message, airspring_name: str = '') -> tuple:
        """``(z, z_dot)`` lists of every airspring, by name (``airspring_name`` is the one
        airspring's parameter: a circuit has them all)."""
        return self._io.select(message)

    def checked_outputs(self, realtime) -> tuple:
        return self._io.checked_outputs(realtime)

    def messages(self, outputs, inputs, stamp, frame_id: str) -> dict:
        return self._io.messages(outputs, inputs, stamp, frame_id)

    def temperatures(self, outputs) -> dict:
        temperatures = outputs.temperatures.tolist()
        return {self._chamber_names[i]: temperatures[i] for i in self._chambers}


def binding_for(node, raw: dict):
    """The binding of a configuration: a circuit if it has ``circuit:``, else one airspring."""
    if 'circuit' not in raw:
        return AirspringBinding(node, raw)
    circuit_section(raw)                # refuses a key beside circuit:
    return CircuitBinding(node, raw)
