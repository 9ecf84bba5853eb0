"""The model's outputs as the contract's messages: one place for the field mapping.

Used by pneumatic_model_node to publish and by ``pneumatic-suspension replay``
to write bags, so both fill the same fields with the same units.
"""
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
