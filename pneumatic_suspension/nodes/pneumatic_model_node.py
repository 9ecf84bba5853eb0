"""pneumatic_model_node: subscribes to the bellow displacement, publishes pressures, flow, force.

    ros2 run pneumatic_suspension pneumatic_model_node --ros-args \\
        --params-file config/pneumatic_model_node.yaml -r __ns:=/car1/bogie1/left
    ros2 run pneumatic_suspension pneumatic_model_node --ros-args \\
        -p config_file:=config/car.yaml -r __ns:=/car1

With a one-airspring configuration (Table 1) it publishes that airspring's
topics; with a circuit configuration (``circuit:``, a car) all airsprings
come in one JointState and the circuit goes out in one ``circuit_state``
message a step, the forces as a JointState (:mod:`.model_bindings`).

Parameters: the configuration keys of ``pneumatic-suspension keys`` (the same
meaning, unit and range as in the YAML configuration, e.g. ``pipe.length_m``,
or a circuit's ``connectors.<name>.<key>``) plus the node's own
(:data:`NODE_PARAMETERS`). A rejected value leaves the node running with its
previous value; an accepted physical value rebuilds the model at the current
simulation time, if the new model is valid there: at rest for one airspring,
from the circuit's current state for a circuit.

What the node cannot use it refuses and says why, at most every 5 s: a
displacement sample that is not finite, outside the bellow's stroke, stamped
backwards or too far ahead (one at the latest stamp again is a sample sent
again: ignored, counted); outputs that are not finite are never
published. Its health goes to ``/diagnostics`` once a second
(:func:`diagnostic_status`).
"""
if __name__ == '__main__':      # python -m: a signal during the imports below ends it quietly
    from pneumatic_suspension.nodes.entry_points import quiet_start
    quiet_start()

import math
from pathlib import Path
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.time import Time

from ..compilation import announced, exercise
from ..configuration import ConfigError, find_config_file, read_config
from ..interfaces import SelectionError, stamp_nanoseconds
from ..physics.numerics.steppers import FixedStepStepper
from ..realtime.model import RealTimeModel
from ..realtime.monitoring import ThermalRunawayMonitor
from .model_bindings import binding_for
from .ros_common import (CONTRACT, SuiteNode, create_contract_publisher,
                         create_contract_subscription, declare_parameters, publish,
                         spin_node)

#: The node's own parameters: name -> (default, description with unit[, (min, max)]).
NODE_PARAMETERS = {
    'rate_hz': (1000.0, 'fixed integration rate of the timer mode [Hz]', (1.0, 20000.0)),
    'lockstep': (False, 'true: each displacement message advances the model to its stamp and '
                        'is answered with the outputs at that stamp (co-simulation)'),
    'airspring_name': ('', 'which JointState entry is this airspring; empty: the first (a '
                           'circuit reads its airsprings by their names)'),
    'config_file': ('', 'YAML configuration read at start-up, one airspring or a circuit '
                        '[path]; empty: Table 1'),
    'frame_id': ('airspring', 'frame_id of the published messages'),
    'hold_horizon_s': (0.02, 'how long a displacement sample is extrapolated by its rate and '
                             'acceleration before it is held; in lockstep, the gap beyond which '
                             'the interpolation is monotone [s]', (0.0, 10.0)),
    'max_sample_gap_s': (1.0, 'how far ahead of the model a displacement stamp may be; further '
                              'ones are refused [s]', (0.001, 3600.0)),
}

#: How often the node reports its health [s], and repeats a warning at most.
STATUS_PERIOD_S = 1.0
WARNING_PERIOD_S = 5.0


def diagnostic_status(name: str, airspring: RealTimeModel, withheld: int,
                      worst=None) -> DiagnosticStatus:
    """The node's health: the level, the latest worst problem, and the counters.

    ``worst`` is the ``(level, sentence)`` of the worst problem since the last
    report, or None: the node is running.
    """
    counters = {'simulation_time_s': f'{airspring.t:.6f}', 'steps': airspring.steps,
                'overruns': airspring.overruns, 'substepped_steps': airspring.substepped,
                'failed_steps': airspring.failed_steps, 'withheld_outputs': withheld,
                'samples': airspring.samples, 'samples_missing': airspring.gaps.missing,
                'samples_repeated': airspring.repeated,
                'holding_input': airspring.holding,
                'restarts_on_a_new_timeline': airspring.resynchronised}
    for reason, count in airspring.rejected.items():
        counters[f'refused_samples_{reason.replace(" ", "_")}'] = count
    level, message = worst or (DiagnosticStatus.OK, 'running')
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id='',
                            values=[KeyValue(key=k, value=str(v)) for k, v in counters.items()])


class PneumaticModelNode(SuiteNode):
    """An airspring (bellow, pipe, tank) or a circuit, integrated at a fixed rate or in lockstep."""

    #: What ``--help`` lists.
    PARAMETERS = NODE_PARAMETERS

    def __init__(self, **kwargs):
        super().__init__('pneumatic_model', **kwargs)
        declare_parameters(self, NODE_PARAMETERS)
        config_file = self.get_parameter('config_file').value or None
        self.config_path = find_config_file() if config_file is None else Path(config_file)
        # Simulation time runs in seconds from an origin, the time of the first
        # tick or input (a float of seconds since 1970 would round every step
        # to 0.2 us; with use_sim_time the clock may still read 0 here).
        self._origin_ns = None
        self.binding = binding_for(self, read_config(config_file))    # declares the model's
        self.refuse_undeclared()
        # Compiled before the node subscribes: never inside its first callback.
        with announced(self.get_logger().info, 'compiling the model\'s kernels'):
            self.airspring = self._new_airspring(self.binding.model)
            exercise(self.binding.model, self.airspring.step_s, self.binding.checked_outputs)
        self._output_publishers = {name: create_contract_publisher(self, name)
                                   for name in self.binding.output_topics}
        self._subscription = create_contract_subscription(self, 'bellow_displacement',
                                                          self._on_displacement)
        self._timer = None
        reset = CONTRACT.services['reset']
        self._reset_service = self.create_service(reset.service_class(), reset.name,
                                                  self._on_reset)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._lockstep = self._frame_id = self._airspring_name = None
        self._apply_node_parameters({name: self.get_parameter(name).value for name in (
            'lockstep', 'frame_id', 'airspring_name', 'rate_hz')})      # starts the timer
        #: Displacement messages received, and output sets published (one per topic).
        self.handled_samples = self.published = 0
        # Health: once a second of wall-clock time, whatever the simulation's clock.
        self.withheld_outputs = 0
        self._worst = None                  # (level, sentence) since the last status
        self._reported = (0, 0)             # failed steps, restarts on a new timeline
        self._last_logged = {}
        self._thermal = ThermalRunawayMonitor()
        self._diagnostics = create_contract_publisher(self, '/diagnostics')
        self._status_timer = self.create_timer(STATUS_PERIOD_S, self._report_status,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f'{self.config_path}: {self.binding.description} at '
            f'{self.get_parameter("rate_hz").value:g} Hz'
            f'{", lockstep" if self.get_parameter("lockstep").value else ""}')
        for warning in self.binding.warnings():
            self.get_logger().warning(warning)

    # -- parameters --------------------------------------------------------
    def _new_airspring(self, model) -> RealTimeModel:
        return RealTimeModel(model, self._step_s(),
                                 hold_horizon_s=self.get_parameter('hold_horizon_s').value,
                                 max_sample_gap_s=self.get_parameter('max_sample_gap_s').value)

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        # Ranges in the descriptors (rate_hz, hold_horizon_s, ...) rclpy checks before this.
        if any(p.name == 'config_file' for p in parameters):
            return SetParametersResult(successful=False,
                                       reason='config_file is read at start-up only')
        model_changes = [p for p in parameters if self.binding.owns(p.name)]
        if model_changes:
            try:
                config, model = self.binding.rebuilt(model_changes)
                self._check_valid_here(model)
            except (ConfigError, ValueError) as error:
                return SetParametersResult(successful=False, reason=str(error))
            except ArithmeticError as error:     # StepError, a division by zero
                return SetParametersResult(
                    successful=False, reason=f'the new model fails at rest where the bellow is '
                                             f'({error}); the node goes on with the old one')
            if self._origin_ns is None:
                self._origin_ns = self.get_clock().now().nanoseconds
            self.binding.use(config, model)
            self.airspring.use_model(model, keep_state=self.binding.keeps_state)
        self._apply_node_parameters({p.name: p.value for p in parameters})
        return SetParametersResult(successful=True)

    def _check_valid_here(self, model) -> None:
        """Raise ValueError (or StepError) unless ``model`` steps where the bellows are now
        (from rest, or from the current state if the binding keeps it)."""
        position = self.airspring.inputs
        model.check_inputs(position)
        state = (self.airspring.stepper.x if self.binding.keeps_state
                 else model.initial_state(position))
        trial = FixedStepStepper(model, state, t0=self.airspring.t)
        trial.advance(self.airspring.step_s, position, position)   # StepError if it cannot
        problem = model.output_problem(model.outputs(trial.t, trial.x, position))
        if problem is not None:
            raise ValueError(f'the new model at rest: {problem}')

    def _apply_node_parameters(self, values: dict):
        """Rate, mode, hold, gap and names take effect at once."""
        if 'hold_horizon_s' in values:
            self.airspring.hold_horizon_s = values['hold_horizon_s']
        if 'max_sample_gap_s' in values:
            self.airspring.max_sample_gap_s = values['max_sample_gap_s']
        if 'rate_hz' in values:
            self.airspring.step_s = 1.0 / values['rate_hz']
        # Read for every message and tick: kept as attributes, not looked up each time.
        self._lockstep = values.get('lockstep', self._lockstep)
        self._frame_id = values.get('frame_id', self._frame_id)
        self._airspring_name = values.get('airspring_name', self._airspring_name)
        if 'rate_hz' in values or 'lockstep' in values:
            if self._timer is not None:
                self.destroy_timer(self._timer)
                self._timer = None
            if not self._lockstep:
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


    # -- callbacks ---------------------------------------------------------
    def _on_displacement(self, message):
        self.handled_samples += 1
        stamp_ns = stamp_nanoseconds(message.header.stamp)
        if stamp_ns < 0:
            self._warn(DiagnosticStatus.WARN, 'displacement refused: ' + self.airspring.refuse(
                'invalid', f'stamp {stamp_ns} ns is before 1970'), 'refused')
            return
        lockstep = self._lockstep
        if lockstep and not self.airspring.started:
            self._origin_ns = stamp_ns      # the co-simulation's time, from its first sample
        t = self._seconds(stamp_ns)
        missing = self.airspring.gaps.missing
        # The sample arrived, whether it can be read or not: no gap after it.
        self.airspring.gaps.observe(t, self.airspring.max_sample_gap_s)
        sample = self._select(message)
        if sample is not None:
            self._take(t, sample, lockstep)
        if self.airspring.gaps.missing > missing:
            self._warn(DiagnosticStatus.WARN, (
                f'displacement samples lost on the way: {self.airspring.gaps.last_gap} '
                f'({self.airspring.gaps.missing} so far); the sender must publish reliable '
                '(docs/ros.md: which QoS), or replay closed-loop (excitation_node lockstep)'),
                'missing')

    def _take(self, t: float, sample, lockstep: bool):
        """Step to the sample (lockstep: and answer it) or keep it for the timer."""
        if lockstep:
            refusal = self.airspring.lockstep(t, *sample)
            if refusal is None:
                self._publish()
        else:
            refusal = self.airspring.set_input(t, *sample)
        if refusal is not None:
            self._warn(DiagnosticStatus.WARN, f'displacement refused: {refusal}', 'refused')

    def _select(self, message):
        """``(z, z_dot)`` of this airspring (arrays of a circuit's) in a JointState, or None."""
        try:
            return self.binding.select(message, self._airspring_name)
        except SelectionError as error:
            self._warn(DiagnosticStatus.WARN, 'displacement refused: '
                       + self.airspring.refuse('malformed', str(error)), 'selection')
            return None

    def _on_tick(self):
        now = self._now_s()
        if not self.airspring.started:      # at rest, bellow at 0, from the first tick
            self.airspring.restart(now)
        # Every step's state, stamped with its time: a late tick's several steps each.
        self.airspring.advance_to(now, self._publish)

    def _on_reset(self, request, response):
        self.airspring.restart(self.airspring.t, *self.airspring.motion())
        response.success = True
        response.message = f'at rest at {self.airspring.t:.6f} s from the start'
        return response

    def _publish(self):
        outputs, problem = self.binding.checked_outputs(self.airspring)
        if problem is not None:
            self.withheld_outputs += 1
            self._warn(DiagnosticStatus.ERROR, f'outputs withheld: {problem}', 'withheld')
            return
        # Each message goes out as soon as it is made: a circuit's forces, which a
        # co-simulation waits for, before its larger circuit_state.
        for name, message in self.binding.messages(outputs, self.airspring.inputs,
                                                   self._stamp(self.airspring.t),
                                                   self._frame_id):
            publish(self, self._output_publishers[name], message)
        self.published += 1
        runaway = self._thermal.update(self.airspring.t, self.binding.temperatures(outputs))
        if runaway:
            self._warn(DiagnosticStatus.WARN, runaway, 'thermal')

    # -- health ------------------------------------------------------------
    def _warn(self, level, sentence: str, kind: str):
        """Log a problem, each ``kind`` at most every 5 s, and keep the worst for the status."""
        if self._worst is None or level >= self._worst[0]:
            self._worst = (level, sentence)
        now = time.monotonic()
        if now - self._last_logged.get(kind, -math.inf) >= WARNING_PERIOD_S:
            self._last_logged[kind] = now
            # Two call sites: rclpy's logger keeps one severity per call site.
            if level == DiagnosticStatus.ERROR:
                self.get_logger().error(sentence)
            else:
                self.get_logger().warning(sentence)

    def conflicts(self) -> list:
        """Other nodes with this node's full name, or publishing its outputs: a corrupt vehicle."""
        found = []
        same_name = sum(1 for name, namespace in self.get_node_names_and_namespaces()
                        if name == self.get_name() and namespace == self.get_namespace())
        if same_name > 1:
            found.append(f'{same_name} nodes are named {self.get_fully_qualified_name()}')
        force = self._output_publishers[self.binding.conflict_topic]
        publishers = self.count_publishers(force.topic_name)
        if publishers > 1:
            found.append(f'{publishers} publishers on {force.topic_name}: two airsprings '
                         'publish on one topic; give each its namespace')
        return found

    def _report_status(self):
        conflicts = self.conflicts()
        if conflicts:
            self._warn(DiagnosticStatus.ERROR, '; '.join(conflicts), 'conflict')
        airspring = self.airspring
        if airspring.holding and not self._lockstep:
            self._warn(DiagnosticStatus.WARN,
                       f'no displacement since {airspring.latest_sample_s:.3f} s of simulated '
                       f'time: holding the crushing at '
                       f'{", ".join(f"{z:.6g}" for z in airspring.motion()[0])} m', 'holding')
        if airspring.resynchronised > self._reported[1]:
            self._warn(DiagnosticStatus.WARN, airspring.last_problem, 'resynchronised')
        failed = airspring.failed_steps - self._reported[0]
        if failed > 0:
            self._warn(DiagnosticStatus.ERROR, f'{failed} steps failed, the state kept: '
                       f'{airspring.last_problem}', 'failed')
        self._reported = (airspring.failed_steps, airspring.resynchronised)
        status = diagnostic_status(self.get_fully_qualified_name(), airspring,
                                   self.withheld_outputs, self._worst)
        self._worst = None
        report = DiagnosticArray(status=[status])
        report.header.stamp = self.get_clock().now().to_msg()
        publish(self, self._diagnostics, report)

    def outputs_reach(self, subscriptions: int = 1) -> bool:
        """Whether every output publisher has at least this many matched subscriptions."""
        return all(p.get_subscription_count() >= subscriptions
                   for p in self._output_publishers.values())

    def summary(self) -> str:
        """What the node did, printed when it stops."""
        refused = sum(self.airspring.rejected.values())
        return (f'{self.airspring.steps} steps to {self.airspring.t:.3f} s of simulated time, '
                f'{self.airspring.overruns} overruns, {refused} samples refused, '
                f'{self.airspring.gaps.missing} samples missing, '
                f'{self.airspring.repeated} samples repeated (the first kept), '
                f'{self.airspring.failed_steps} failed steps, {self.withheld_outputs} outputs '
                'withheld')


def main(args=None):
    return spin_node(PneumaticModelNode, args)


if __name__ == '__main__':
    sys.exit(main())
