"""The coach standing on its airsprings, in lockstep with pneumatic_model_node: levelling and a burst.

    python examples/car_levelling.py [--scenario load_step|burst|both] [--summary-json F]

This script plays the multibody code of a co-simulation. The coach of
config/vehicle.yaml (car body with its first bending mode, two bogies on
their primary springs, wheelsets on the rails: ``vehicle/coach.py``) stands
on a level, perfect track, on its four airsprings (each beside a secondary
vertical damper, an anti-roll bar per bogie, the emergency spring inside
each bellow that carries a deflated one, the extension stop). Every
co-simulation step it sends the four crushings and rates in one JointState
to the model node (lockstep, the vehicle's circuit, config/car.yaml), waits
for the forces at that stamp (``airspring_forces``, efforts) and the
circuit's state (``circuit_state``), and steps the coach with them (exactly,
the forces held over the step: ``Coach.step``).

Scenarios:

* ``load_step``: passengers board at 1 s (``--load-kg``, centred
  ``--load-offset-m`` towards bogie 1). The body sinks, the levelling valves
  open, fill the bellows from the main reservoir, and the heights return
  into the valves' dead band: the relevelling time and the air drawn.
* ``burst``: bellow 1L bursts at 1 s (a leak to atmosphere, added to the
  circuit). The body sits down on its emergency spring; the differential
  pressure valve of bogie 1 bleeds 1R down to its cracking pressure above
  1L, which limits the roll. No NaN, no negative mass; the burst bellow
  ends at atmospheric pressure.

A figure of heights, pressures and valve openings goes to ``--png``.
*Assumption*: the boarding load is a weight on the body at its place (its
0.1 t of inertia beside the body's 40 t is left out).
"""
import argparse
import math
import os
from pathlib import Path
import sys
import tempfile

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.time import Time
import yaml
from sensor_msgs.msg import JointState

from pneumatic_suspension.configuration import ConfigError, find_config_file, load_circuit
from pneumatic_suspension.files import save_figure_whole, strict_json, write_text_whole
from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
from pneumatic_suspension.physics.components.connectors import DEAD_BAND, LevellingValve
from pneumatic_suspension.realtime.model import interleaved
from pneumatic_suspension.vehicle.coach import DOF, Coach
from pneumatic_suspension.vehicle.configuration import load_vehicle
from pneumatic_suspension.vehicle.track import GRAVITY_M_S2

#: The burst: a 30 mm hole in bellow 1L (a leak to atmosphere, Cd 0.8).
BURST = {'kind': 'leak', 'from': 'bellow_1L', 'to': 'atmosphere', 'diameter_m': 0.03,
         'discharge_coefficient': 0.8, 'critical_ratio': 0.3, 'rise_time_s': 0.05}
EVENT_S = 1.0                                   # when the load boards or the bellow bursts


class BodyError(RuntimeError):
    """The body moved where the airsprings are not defined (beyond a bellow's stroke)."""


class StandingCoach:
    """The coach on a level, perfect track, stepped exactly with the airsprings' forces held.

    Its state is the displacement from the static equilibrium of its design airspring
    forces (the body's weight shared out), as in a ride (``vehicle/ride.py``).
    """

    def __init__(self, vehicle, step_s: float):
        self.coach = Coach(vehicle.parameters, step_s)
        dofs = len(self.coach.mass_matrix)
        self.state = np.zeros(2 * dofs)
        self._rails = np.zeros(16)          # every axle box's seat, and its rate: at rest

    def crushing(self) -> tuple:
        """The airsprings' crushings and rates [m, m/s]."""
        dofs = len(self.coach.mass_matrix)
        rows = self.coach.airspring_rows
        return rows @ self.state[:dofs], rows @ self.state[dofs:]

    @property
    def roll_rad(self) -> float:
        return float(self.state[DOF['body_roll_rad']])

    def step(self, airspring_N, load_kg: float, load_x_m: float) -> None:
        """One step with the airsprings' forces [N] (the stops' added) and a load [kg] at
        ``load_x_m`` [m] towards bogie 1 on the body's centre line."""
        coach = self.coach
        z, _ = self.crushing()
        forces = coach.generalised_forces(np.asarray(airspring_N) + coach.stop_forces(z))
        forces = forces - load_kg * GRAVITY_M_S2 * coach.body_point(load_x_m, 0.0)
        self.state = coach.step(self.state, self._rails, self._rails, forces)


class LockstepModel:
    """The model node of one circuit file and the script's endpoints, in one executor."""

    def __init__(self, context, namespace: str, config: Path, rate_hz: float, names):
        self.executor = SingleThreadedExecutor(context=context)
        try:
            self.model = PneumaticModelNode(namespace=namespace, context=context,
                                            parameter_overrides=[
                                                Parameter('lockstep', value=True),
                                                Parameter('config_file', value=str(config)),
                                                Parameter('rate_hz', value=rate_hz)])
        except BaseException:
            self.executor.shutdown()
            raise
        self.names = list(names)
        self.master = rclpy.create_node('coach', namespace=namespace, context=context)
        qos = qos_of(CONTRACT.topics['bellow_displacement'])
        self.displacement = self.master.create_publisher(JointState, 'bellow_displacement', qos)
        self.forces, self.states = [], []
        self.master.create_subscription(JointState, 'airspring_forces', self.forces.append, qos)
        self.master.create_subscription(CONTRACT.topics['circuit_state'].message_class(),
                                        'circuit_state', self.states.append, qos)
        for node in (self.model, self.master):
            self.executor.add_node(node)
        self.spin_until(lambda: self.displacement.get_subscription_count() > 0 and
                        self.model.outputs_reach(), 'the model node to connect')

    def spin_until(self, condition, what: str, timeout_s: float = 60.0):
        spins = int(timeout_s / 0.05)
        for _ in range(spins):
            if condition():
                return
            self.executor.spin_once(timeout_sec=0.05)
        raise TimeoutError(f'no {what} in {timeout_s:g} s')

    def exchange(self, k: int, t: float, z, z_dot):
        """Send the crushings at ``t``; the forces [N] and the circuit state at that stamp."""
        problem = self.model.airspring.model.input_problem(interleaved(z, z_dot))
        if problem is not None:            # the node would refuse it, and never answer
            raise BodyError(f'at {t:.3f} s the body left the airsprings\' range: {problem}')
        sample = JointState(name=self.names, position=[float(v) for v in z],
                            velocity=[float(v) for v in z_dot])
        sample.header.stamp = Time(nanoseconds=int(round(t * 1e9))).to_msg()
        self.displacement.publish(sample)
        self.spin_until(lambda: len(self.forces) > k and len(self.states) > k,
                        f'answer at {t:.3f} s')
        answer = self.forces[k]            # the model's own order of names: the coach's here
        names = list(answer.name)
        return np.array([answer.effort[names.index(n)] for n in self.names]), self.states[k]

    def close(self):
        for node in (self.model, self.master):
            node.destroy_node()
        self.executor.shutdown()


def burst_config(directory: Path, base: Path) -> Path:
    """``base`` with a leak from bellow 1L to atmosphere that opens at EVENT_S."""
    raw = yaml.safe_load(base.read_text(encoding='utf-8'))
    raw['circuit']['connectors']['burst_1L'] = {**BURST, 'open_time_s': EVENT_S}
    path = directory / 'car_burst.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    return path


def checked_vehicle(config: Path, vehicle):
    """The circuit of ``config``: the vehicle's four airsprings, levelling valves."""
    circuit = load_circuit(config)
    missing = [n for n in vehicle.airspring_names if n not in circuit.airspring_names]
    if missing:
        raise ConfigError(f'{config}: airsprings {list(circuit.airspring_names)}; the coach '
                          f'stands on {list(vehicle.airspring_names)}')
    if not any(isinstance(c, LevellingValve) for c in circuit.circuit.connectors):
        raise ConfigError(f'{config}: no levelling valve to relevel the car')
    return circuit


def run(context, name: str, config: Path, vehicle, args) -> dict:
    """One scenario: the coach and the circuit over ``args.duration_s``; the time series."""
    circuit = checked_vehicle(config, vehicle)
    names = vehicle.airspring_names
    coach = StandingCoach(vehicle, args.step_s)
    loop = LockstepModel(context, f'{args.namespace}/{name}', config, args.rate_hz, names)
    series = {'t': [], 'height': [], 'pressure': [], 'opening': [], 'roll': []}
    last = None
    try:
        steps = int(round(args.duration_s / args.step_s))
        for k in range(steps + 1):
            t = k * args.step_s
            z, z_dot = coach.crushing()
            forces, last = loop.exchange(k, t, z, z_dot)
            load = args.load_kg if name == 'load_step' and t >= EVENT_S else 0.0
            coach.step(forces, load, args.load_offset_m)
            series['t'].append(t)
            series['height'].append(-z)
            series['pressure'].append(list(last.pressure_pa))
            series['opening'].append(list(last.valve_opening))
            series['roll'].append(coach.roll_rad)
            if not args.quiet and k % int(round(2.0 / args.step_s)) == 0:
                print(f'{name}: {t:5.1f} s of {args.duration_s:g}', file=sys.stderr)
    finally:
        loop.close()
    series = {key: np.array(value) for key, value in series.items()}
    series.update(chambers=list(last.chamber_names), valves=list(last.valve_names),
                  last=last, vehicle=circuit, airsprings=names)
    return series


def relevelling_time(t, heights, dead_band_m: float):
    """Time after EVENT_S from which every height error stays inside the dead band [s]."""
    outside = np.any(np.abs(heights) > dead_band_m, axis=1) & (t >= EVENT_S)
    if outside[-1]:
        return None
    last_outside = np.flatnonzero(outside)
    return float(t[last_outside[-1] + 1] - EVENT_S) if len(last_outside) else 0.0


def nonfinite_count(series) -> int:
    arrays = (series['height'], series['pressure'], series['opening'], series['roll'])
    return int(sum(np.count_nonzero(~np.isfinite(a)) for a in arrays))


def load_step_summary(series) -> dict:
    valves = [c for c in series['vehicle'].circuit.connectors if isinstance(c, LevellingValve)]
    dead_band = max(float(v.parameters[DEAD_BAND]) for v in valves)
    last = series['last']
    return {'relevelling_time_s': relevelling_time(series['t'], series['height'], dead_band),
            'dead_band_m': dead_band,
            'final_height_error_m': {a: float(h) for a, h in zip(series['airsprings'],
                                                                  series['height'][-1])},
            'air_drawn_kg': float(last.air_drawn_kg), 'air_vented_kg': float(last.air_vented_kg),
            'nonfinite_count': nonfinite_count(series)}


def burst_summary(series) -> dict:
    last = series['last']
    pressures = dict(zip(last.chamber_names, last.pressure_pa))
    masses = np.array([m for name, m in zip(last.chamber_names, last.mass_kg)
                       if name not in ('supply', 'atmosphere')])
    return {'nonfinite_count': nonfinite_count(series),
            'roll_max_rad': float(np.max(np.abs(series['roll']))),
            'burst_bellow_final_pressure_Pa': float(pressures['bellow_1L']),
            'atmospheric_pressure_Pa': float(pressures['atmosphere']),
            'mass_min_kg': float(masses.min()),
            'height_final_m': {a: float(h) for a, h in zip(series['airsprings'],
                                                              series['height'][-1])},
            'air_drawn_kg': float(last.air_drawn_kg), 'air_vented_kg': float(last.air_vented_kg)}


def plot(results: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pneumatic_suspension.figures import line_styles
    figure, axes = plt.subplots(3, len(results), figsize=(6 * len(results), 9), sharex='col',
                                squeeze=False)
    # One style per airspring, chamber and valve in both columns: a colour means one thing.
    chambers = line_styles(sorted({c for s in results.values() for c in s['chambers']
                                   if c.startswith(('bellow', 'main'))}))
    valves = line_styles(sorted({v for s in results.values() for v in s['valves']
                                 if v.startswith(('levelling', 'dpv'))}))
    names = next(iter(results.values()))['airsprings']
    airsprings = line_styles(names)
    for column, (name, s) in enumerate(results.items()):
        top, middle, bottom = axes[:, column]
        for k, airspring in enumerate(names):
            top.plot(s['t'], 1e3 * s['height'][:, k], label=airspring, **airsprings[airspring])
        top.set_title(name)
        top.set_ylabel('height error [mm]')
        top.legend(ncol=4, fontsize='small')
        for k, chamber in enumerate(s['chambers']):
            if chamber in chambers:
                middle.plot(s['t'], s['pressure'][:, k] / 1e5, label=chamber,
                            **chambers[chamber])
        middle.set_ylabel('pressure [bar abs]')
        middle.legend(ncol=2, fontsize='small')
        for k, valve in enumerate(s['valves']):
            if valve in valves:
                bottom.plot(s['t'], s['opening'][:, k], label=valve, **valves[valve])
        bottom.set_ylabel('opening [-]')
        bottom.set_xlabel('time [s]')
        bottom.legend(ncol=3, fontsize='small')
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    save_figure_whole(figure, path, dpi=110)
    plt.close(figure)
    return path


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', choices=('load_step', 'burst', 'both'), default='both')
    parser.add_argument('--vehicle', type=Path, default=None,
                        help='the coach [path]; default config/vehicle.yaml')
    parser.add_argument('--config', type=Path, default=None,
                        help='the circuit of its airsprings [path]; default the vehicle\'s '
                             '(config/car.yaml)')
    parser.add_argument('--duration-s', type=float, default=20.0,
                        help='simulated time of each scenario [s] (default 20)')
    parser.add_argument('--step-s', type=float, default=0.005,
                        help='co-simulation step of the body [s] (default 0.005); the model '
                             'integrates at --rate-hz inside it')
    parser.add_argument('--rate-hz', type=float, default=1000.0,
                        help='the model node\'s integration rate [Hz] (default 1000)')
    parser.add_argument('--load-kg', type=float, default=4000.0,
                        help='passenger load boarding at 1 s [kg] (default 4000, ~50 people)')
    parser.add_argument('--load-offset-m', type=float, default=2.0,
                        help='the load\'s centre towards bogie 1 [m] (default 2)')
    parser.add_argument('--namespace', default=f'/car_levelling_{os.getpid()}',
                        help='namespace of the graph (default: one of this process)')
    parser.add_argument('--summary-json', type=Path, help='write the summary here [path]')
    parser.add_argument('--png', type=Path, default=Path('out/car_levelling.png'),
                        help='the figure [path] (default out/car_levelling.png)')
    parser.add_argument('--quiet', action='store_true', help='no progress on stderr')
    args = parser.parse_args(argv)
    for option, value, low, high, unit in (
            ('--duration-s', args.duration_s, EVENT_S, 3600.0, 's'),
            ('--step-s', args.step_s, 1e-4, 0.05, 's'),
            ('--rate-hz', args.rate_hz, 1.0, 20000.0, 'Hz'),
            ('--load-kg', args.load_kg, 0.0, 40000.0, 'kg'),
            ('--load-offset-m', args.load_offset_m, -12.0, 12.0, 'm')):
        if not (math.isfinite(value) and low <= value <= high):
            parser.error(f'{option} {value!r}: expected a number in [{low:g}, {high:g}] {unit}'
                         + (' (after the event at 1 s)' if option == '--duration-s' else ''))
    return args


def report(summary: dict, args) -> None:
    """The scenarios' results in a few lines, and the summary file."""
    if 'load_step' in summary:
        s = summary['load_step']
        time_text = ('not within the run' if s['relevelling_time_s'] is None
                     else f'{s["relevelling_time_s"]:.2f} s')
        print(f'load step: {args.load_kg:g} kg; relevelled into the +-{1e3 * s["dead_band_m"]:g} '
              f'mm dead band in {time_text}; air drawn {s["air_drawn_kg"]:.4f} kg')
    if 'burst' in summary:
        s = summary['burst']
        print(f'burst of 1L: roll at most {1e3 * s["roll_max_rad"]:.1f} mrad; bellow 1L ends at '
              f'{s["burst_bellow_final_pressure_Pa"] / 1e5:.3f} bar; '
              f'{s["nonfinite_count"]} non-finite values')
    if args.summary_json:
        args.summary_json.parent.mkdir(parents=True, exist_ok=True)
        write_text_whole(args.summary_json, strict_json(summary))
        print(f'wrote {args.summary_json}')


def main(argv=None) -> int:
    args = parse_args(argv)
    scenarios = ('load_step', 'burst') if args.scenario == 'both' else (args.scenario,)
    rclpy.init()
    context = rclpy.get_default_context()
    results, summary = {}, {}
    try:
        vehicle = load_vehicle(args.vehicle or find_config_file('vehicle.yaml'))
        config = args.config or vehicle.circuit_path
        with tempfile.TemporaryDirectory() as directory:
            for name in scenarios:
                path = burst_config(Path(directory), config) if name == 'burst' else config
                results[name] = run(context, name, path, vehicle, args)
                summary[name] = (load_step_summary if name == 'load_step'
                                 else burst_summary)(results[name])
        print(f'wrote {plot(results, args.png)}')
        report(summary, args)
    except (ConfigError, OSError, BodyError) as error:
        print(f'car_levelling: {error}', file=sys.stderr)
        return 2
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
