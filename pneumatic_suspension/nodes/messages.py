"""The model's outputs as the contract's messages: one place for the field mapping.

``output_messages`` fills the one-airspring topics, :class:`CircuitStateFiller`
a circuit's ``circuit_state``; :class:`AirspringOutputs` and
:class:`CircuitOutputs` read a model's samples from a JointState and give
its checked outputs as messages, for one airspring and for a circuit.

Used by pneumatic_model_node to publish and by ``pneumatic-suspension replay``
to write bags, so both fill the same fields with the same units.
"""
import numpy as np
from sensor_msgs.msg import JointState

from ..configuration import ConfigError
from ..interfaces import (SelectionError, entries_named, joint_state_problem,
                          joint_state_sample)
from .ros_common import CONTRACT

ZERO_CELSIUS_K = 273.15

#: The contract topics that carry the model's outputs.
OUTPUT_TOPICS = ('bellow_pressure', 'tank_pressure', 'bellow_temperature', 'tank_temperature',
                 'pipe_flow', 'bellow_force')
_CLASSES = {name: CONTRACT.topics[name].message_class() for name in OUTPUT_TOPICS}


def output_messages(outputs: dict, stamp, frame_id: str) -> dict:
    """``{topic: message}`` for the model outputs (``bellow_pressure_Pa``, ...) at ``stamp``."""
    messages = {}
    for chamber in ('bellow', 'tank'):
        pressure = _CLASSES[f'{chamber}_pressure']()
        pressure.fluid_pressure = float(outputs[f'{chamber}_pressure_Pa'])
        messages[f'{chamber}_pressure'] = pressure
        temperature = _CLASSES[f'{chamber}_temperature']()
        # sensor_msgs/Temperature is in degrees Celsius.
        temperature.temperature = float(outputs[f'{chamber}_temperature_K']) - ZERO_CELSIUS_K
        messages[f'{chamber}_temperature'] = temperature
    flow = _CLASSES['pipe_flow']()
    flow.vector.x = float(outputs['pipe_mass_flow_kg_s'])
    flow.vector.y = float(outputs['pipe_exit_mach'])
    messages['pipe_flow'] = flow
    force = _CLASSES['bellow_force']()
    force.wrench.force.z = float(outputs['bellow_force_N'])
    messages['bellow_force'] = force
    for message in messages.values():
        message.header.stamp = stamp
        message.header.frame_id = frame_id
    return messages


class CircuitStateFiller:
    """A circuit's outputs (:meth:`PneumaticCircuit.outputs`) as one ``CircuitState``.

    The names and their indices are looked up once, for a message at every step.
    ``vehicle`` is a :class:`~pneumatic_suspension.configuration.VehicleCircuit`.
    """

    def __init__(self, vehicle):
        circuit = vehicle.circuit
        try:
            self._class = CONTRACT.topics['circuit_state'].message_class()
        except ImportError as error:          # a pip install: the interface is not built
            raise ConfigError(
                f'a circuit is published as {CONTRACT.topics["circuit_state"].type}, which is '
                f'not built here ({error}): build the package with colcon (a ROS 2 '
                'workspace), or run make (msg_defs/build-into-venv.sh)') from None
        self.chambers = [c.name for c in circuit.chambers]
        self.connectors = [c.name for c in circuit.connectors]
        # Which connectors open and close: those with an opening among their outputs.
        at_rest = np.zeros(circuit.input_size)
        outputs = circuit.outputs(0.0, np.array(circuit.initial_state(at_rest)), at_rest)
        self.valves = [name for name in self.connectors if f'{name}_opening' in outputs]
        self.airsprings = list(vehicle.airspring_names)
        # Indices into the circuit's arrays (CircuitArrays).
        self._valve_index = np.array([self.connectors.index(v) for v in self.valves],
                                     dtype=np.int64)
        self._bellow_index = vehicle.force_indices(self.airsprings)
        self._supplies = np.array([self.chambers.index(n) for n in vehicle.supplies],
                                  dtype=np.int64)
        self._atmospheres = np.array([self.chambers.index(n) for n in vehicle.atmospheres],
                                     dtype=np.int64)

    def airspring_forces(self, arrays) -> list:
        """Each airspring's force [N], in the order of the airspring names."""
        return arrays.forces[self._bellow_index].tolist()

    def message_of_arrays(self, arrays):
        """The message of a circuit's
        :class:`~pneumatic_suspension.physics.assembly.circuit.CircuitArrays` (no names looked up)."""
        flows = arrays.q_ab - arrays.q_bc        # a levelling valve's: fill less vent
        return self._class(
            chamber_names=self.chambers, pressure_pa=arrays.pressures.tolist(),
            temperature_k=arrays.temperatures.tolist(), mass_kg=arrays.masses.tolist(),
            connector_names=self.connectors, mass_flow_kg_s=flows.tolist(),
            valve_names=self.valves, valve_opening=arrays.openings[self._valve_index].tolist(),
            airspring_names=self.airsprings, crushing_m=arrays.crushings.tolist(),
            force_n=self.airspring_forces(arrays),
            air_drawn_kg=-float(arrays.masses[self._supplies].sum()),
            air_vented_kg=float(arrays.masses[self._atmospheres].sum()))



class AirspringOutputs:
    """One airspring of the paper's models: its JointState entry in, its topics out."""

    output_topics = OUTPUT_TOPICS

    def __init__(self, airspring_name: str = ''):
        self.airspring_name = airspring_name

    def select(self, message) -> tuple:
        """``(z, z_dot)`` of this airspring; SelectionError if the message lacks it."""
        return joint_state_sample(message, self.airspring_name)

    @staticmethod
    def checked_outputs(realtime) -> tuple:
        """``(outputs, None)``, or ``(None, why)``: the model's named outputs."""
        return realtime.checked_outputs()

    @staticmethod
    def messages(outputs: dict, inputs, stamp, frame_id: str):
        """``(topic, message)`` pairs of the outputs at ``stamp``."""
        return output_messages(outputs, stamp, frame_id).items()


class CircuitOutputs:
    """A vehicle's circuit: all its airsprings from one JointState by name, one
    ``circuit_state`` and the forces as a JointState out."""

    output_topics = ('circuit_state', 'airspring_forces')

    def __init__(self, vehicle):
        self.vehicle = vehicle
        self._filler = CircuitStateFiller(vehicle)
        self._airspring_names = list(vehicle.airspring_names)

    def select(self, message) -> tuple:
        """``(z, z_dot)`` lists of every airspring, by name; SelectionError if one is missing."""
        problem = joint_state_problem(message)
        if problem is not None:
            raise SelectionError(problem)
        index = entries_named(message, self.vehicle.airspring_names,
                              'one message carries all the circuit\'s airsprings')
        positions, velocities = message.position, message.velocity
        return ([float(positions[i]) for i in index],
                [float(velocities[i]) if velocities else 0.0 for i in index])

    def checked_outputs(self, realtime) -> tuple:
        """``(arrays, None)``, or ``(None, why)``: the circuit's outputs as arrays
        (:meth:`~..physics.circuit.PneumaticCircuit.state_arrays`), checked as named ones are."""
        circuit = realtime.model
        try:
            arrays = circuit.state_arrays(realtime.t, realtime.stepper.x, realtime.inputs)
            problem = circuit.arrays_problem(arrays)
        except (ValueError, ArithmeticError) as error:
            problem = f'outputs not computed: {error}'
        if problem is not None:
            realtime.last_problem = f'at {realtime.t:.6f} s: {problem}'
            return None, realtime.last_problem
        return arrays, None

    def messages(self, outputs, inputs, stamp, frame_id: str):
        """``(topic, message)`` pairs, made one at a time: the forces first (what a
        co-simulation waits for), then the whole circuit's state."""
        forces = JointState(name=self._airspring_names, position=outputs.crushings.tolist(),
                            velocity=inputs[1::2].tolist(),
                            effort=self._filler.airspring_forces(outputs))
        forces.header.stamp, forces.header.frame_id = stamp, frame_id
        yield 'airspring_forces', forces
        state = self._filler.message_of_arrays(outputs)
        state.header.stamp, state.header.frame_id = stamp, frame_id
        yield 'circuit_state', state
