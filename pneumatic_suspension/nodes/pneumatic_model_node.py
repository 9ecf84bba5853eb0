"""pneumatic_model_node: subscribes to the bellow displacement, publishes pressures, flow, force.

    ros2 run pneumatic_suspension pneumatic_model_node --ros-args \\
        --params-file config/pneumatic_model_node.yaml -r __ns:=/car1/bogie1/left

Parameters: the configuration keys of ``pneumatic-suspension keys`` (the same
meaning, unit and range as in the YAML configuration, e.g. ``pipe.length_m``)
plus the node's own: ``rate_hz``, ``lockstep``, ``airspring_name``,
``config_file``, ``frame_id``, ``hold_horizon_s``. A rejected value leaves the
node running with its previous value; an accepted physical value rebuilds the
model at rest at the current simulation time.
"""
import sys

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time

from ..config import SCHEMA, ConfigError, build_model, read_config, validate
from ..realtime import RealTimeAirspring
from .messages import OUTPUT_TOPICS, output_messages
from .ros_common import CONTRACT, create_contract_publisher, create_contract_subscription, spin_node

#: The node's own parameters: name -> (default, description with unit, (min, max) or None).
NODE_PARAMETERS = {
    'rate_hz': (1000.0, 'fixed integration rate of the timer mode [Hz]', (1.0, 20000.0)),
    'lockstep': (False, 'true: each displacement message advances the model to its stamp and '
                        'is answered with the outputs at that stamp (co-simulation)', None),
    'airspring_name': ('', 'which JointState entry is this airspring; empty: the first', None),
    'config_file': ('', 'YAML configuration read at start-up [path]; empty: Table 1', None),
    'frame_id': ('airspring', 'frame_id of the published messages', None),
    'hold_horizon_s': (0.1, 'how long a displacement sample is extrapolated by its rate [s]',
                       (0.0, 10.0)),
}


#: The configuration keys, declared as parameters of the same names.
_MODEL_KEYS = {key.path for key in SCHEMA}


def _descriptor(description, value_range=None):
    descriptor = ParameterDescriptor(description=description)
    if value_range is not None:
        low, high = value_range
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=float(low), to_value=float(high), step=0.0)]
    return descriptor


class PneumaticModelNode(Node):
    """One airspring (bellow, pipe, tank) integrated at a fixed rate or in lockstep."""

    def __init__(self, **kwargs):
        super().__init__('pneumatic_model', **kwargs)
        for name, (default, description, value_range) in NODE_PARAMETERS.items():
            self.declare_parameter(name, default, _descriptor(description, value_range))
        config_file = self.get_parameter('config_file').value or None
        self._raw_config = read_config(config_file)
        self._config = validate(self._raw_config)
        self._declare_model_parameters()
        self._config = validate(self._raw_config, self._model_parameter_values())
        # Simulation time runs in seconds from an origin, the time of the first
        # tick or input (a float of seconds since 1970 would round every step
        # to 0.2 us; with use_sim_time the clock may still read 0 here).
        self._origin_ns = None
        self.airspring = RealTimeAirspring(build_model(self._config), self._step_s(),
                                           hold_horizon_s=self.get_parameter('hold_horizon_s').value)
        self._output_publishers = {name: create_contract_publisher(self, name)
                                   for name in OUTPUT_TOPICS}
        self._subscription = create_contract_subscription(self, 'bellow_displacement',
                                                          self._on_displacement)
        self._timer = None
        reset = CONTRACT.services['reset']
        self._reset_service = self.create_service(reset.service_class(), reset.name,
                                                  self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._start_timer()
        self.get_logger().info(
            f'{self._config["model"]} at {self.get_parameter("rate_hz").value:g} Hz'
            f'{", lockstep" if self.get_parameter("lockstep").value else ""}')
        adiabatic = [c for c in ('bellow', 'tank')
                     if self._config[f'{c}.heat_transfer_coefficient_W_m2K'] == 0.0]
        if adiabatic and self._config['model'] not in ('oscillating_air_mass',
                                                       'equivalent_mechanical'):
            self.get_logger().warning(
                f'{" and ".join(adiabatic)} adiabatic (as the paper\'s test): under sustained '
                'excitation the air heats up without bound (over 2 K per cycle at 10 Hz); for '
                'long runs set <chamber>.heat_transfer_coefficient_W_m2K (10 is a plausible '
                'value)')

    # -- parameters --------------------------------------------------------
    def _declare_model_parameters(self):
        for key in SCHEMA:
            value = self._config[key.path]
            # A closed range goes into the descriptor, for tools to show; open
            # ones are checked by the configuration schema, which names them.
            value_range = None
            if key.minimum is not None and key.maximum is not None:
                value_range = (key.minimum, key.maximum)
            description = f'{key.description}; accepted: {key.accepted()}'
            if value is None:       # derived unless given: typed, no value
                self.declare_parameter(key.path, Parameter.Type.DOUBLE,
                                       _descriptor(description, value_range))
            else:
                self.declare_parameter(key.path, value, _descriptor(description, value_range))

    def _model_parameter_values(self, changes=()):
        values = {}
        for key in SCHEMA:
            parameter = self.get_parameter_or(key.path)
            if parameter.type_ != Parameter.Type.NOT_SET:
                values[key.path] = parameter.value
        for parameter in changes:
            values[parameter.name] = parameter.value
        return values

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        model_changes = [p for p in parameters if p.name in _MODEL_KEYS]
        for p in parameters:
            if p.name == 'config_file':
                return SetParametersResult(successful=False,
                                           reason='config_file is read at start-up only')
            if p.name in NODE_PARAMETERS and NODE_PARAMETERS[p.name][2] is not None:
                low, high = NODE_PARAMETERS[p.name][2]
                if not low <= p.value <= high:
                    return SetParametersResult(
                        successful=False,
                        reason=f'{p.name} = {p.value!r}: expected a number in [{low:g}, {high:g}]')
        if model_changes:
            if self._origin_ns is None:
                self._origin_ns = self.get_clock().now().nanoseconds
            try:
                config = validate(self._raw_config, self._model_parameter_values(model_changes))
                model = build_model(config)
            except (ConfigError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
            self._config = config
            position = self.airspring.motion(self.airspring.t)
            self.airspring = RealTimeAirspring(model, self.airspring.step_s, t0=self.airspring.t,
                                               hold_horizon_s=self.airspring.hold_horizon_s)
            self.airspring.restart(self.airspring.t, *position)
        self._apply_node_parameters({p.name: p.value for p in parameters})
        return SetParametersResult(successful=True)

    def _apply_node_parameters(self, values: dict):
        """Rate, mode and hold take effect at once (the others are read where used)."""
        if 'hold_horizon_s' in values:
            self.airspring.hold_horizon_s = values['hold_horizon_s']
        if 'rate_hz' in values:
            self.airspring.step_s = 1.0 / values['rate_hz']
        if 'rate_hz' in values or 'lockstep' in values:
            if self._timer is not None:
                self.destroy_timer(self._timer)
                self._timer = None
            lockstep = values.get('lockstep', self.get_parameter('lockstep').value)
            if not lockstep:
                self._timer = self.create_timer(self.airspring.step_s, self._on_tick)

    # -- time --------------------------------------------------------------
    def _now_s(self) -> float:
        return self._seconds(self.get_clock().now().nanoseconds)

    def _seconds(self, nanoseconds: int) -> float:
        """A ROS time [ns] as simulation time [s] from the node's origin (set by the first)."""
        if self._origin_ns is None:
            self._origin_ns = nanoseconds
        return (nanoseconds - self._origin_ns) * 1e-9

    def _stamp(self, seconds: float):
        return Time(nanoseconds=self._origin_ns + int(round(seconds * 1e9))).to_msg()

    def _step_s(self) -> float:
        return 1.0 / self.get_parameter('rate_hz').value

    def _start_timer(self):
        if not self.get_parameter('lockstep').value:
            self._timer = self.create_timer(self._step_s(), self._on_tick)


    # -- callbacks ---------------------------------------------------------
    def _on_displacement(self, message):
        sample = self._select(message)
        if sample is None:
            return
        stamp = message.header.stamp
        stamp_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
        lockstep = self.get_parameter('lockstep').value
        if lockstep and not self.airspring.started:
            self._origin_ns = stamp_ns      # the co-simulation's time, from its first sample
        t = self._seconds(stamp_ns)
        if lockstep:
            self.airspring.lockstep(t, *sample)
            self._publish()
        else:
            self.airspring.set_input(t, *sample)

    def _select(self, message):
        """``(z, z_dot)`` of this airspring in a JointState, or None if absent."""
        name = self.get_parameter('airspring_name').value
        if name:
            if name not in message.name:
                self.get_logger().warning(
                    f'no JointState entry {name!r} (the message names {list(message.name)}); '
                    'ignored: check airspring_name', throttle_duration_sec=5.0)
                return None
            index = list(message.name).index(name)
        else:
            index = 0
        if index >= len(message.position):
            self.get_logger().warning('a JointState without position: ignored',
                                      throttle_duration_sec=5.0)
            return None
        velocity = message.velocity[index] if index < len(message.velocity) else 0.0
        return float(message.position[index]), float(velocity)

    def _on_tick(self):
        now = self._now_s()
        if not self.airspring.started:      # at rest, bellow at 0, from the first tick
            self.airspring.restart(now)
        if self.airspring.advance_to(now) > 0:
            self._publish()

    def _on_reset(self, request, response):
        self.airspring.restart(self.airspring.t, *self.airspring.motion(self.airspring.t))
        response.success = True
        response.message = f'at rest at {self.airspring.t:.6f} s from the start'
        return response

    def _publish(self):
        messages = output_messages(self.airspring.outputs(), self._stamp(self.airspring.t),
                                   self.get_parameter('frame_id').value)
        for name, message in messages.items():
            self._output_publishers[name].publish(message)

    def outputs_reach(self, subscriptions: int = 1) -> bool:
        """Whether every output publisher has at least this many matched subscriptions."""
        return all(p.get_subscription_count() >= subscriptions
                   for p in self._output_publishers.values())

    def summary(self) -> str:
        """What the node did, printed when it stops."""
        return (f'{self.airspring.steps} steps to {self.airspring.t:.3f} s of simulated time, '
                f'{self.airspring.overruns} overruns')


def main(args=None):
    return spin_node(PneumaticModelNode, args)


if __name__ == '__main__':
    sys.exit(main())
