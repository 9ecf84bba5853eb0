"""A car body on four airsprings, in lockstep with pneumatic_model_node: levelling and a burst.

    python examples/car_levelling.py [--scenario load_step|burst|both] [--summary-json F]

This script plays the multibody code of a co-simulation. A rigid car body
(bounce, pitch, roll; 40 t, config/car.yaml's static load) sits on the car's
four airsprings, each beside a secondary vertical damper and an emergency
spring (the rubber spring inside the bellow that carries a deflated one).
Every co-simulation step it sends the four crushings and rates in one
JointState to the model node (lockstep, the circuit of config/car.yaml),
waits for the forces at that stamp (``airspring_forces``, efforts) and the
circuit's state (``circuit_state``), and integrates the body with them.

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
Body values that are not in the configuration are assumptions, said below.
"""
import argparse
from dataclasses import dataclass, field
import json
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

from pneumatic_suspension.circuit_config import load_circuit
from pneumatic_suspension.config import ConfigError, find_config_file
from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of
from pneumatic_suspension.physics.connectors import DEAD_BAND, LevellingValve
from pneumatic_suspension.realtime import interleaved

GRAVITY = 9.81                                  # [m/s^2]
AIRSPRINGS = ('1L', '1R', '2L', '2R')
#: Airspring positions on the body [m]: x towards bogie 1 (half the bogie distance of a
#: 19 m bogie pitch), y to the left (half the airspring spacing of 2 m). Assumptions.
POSITION_X_M = np.array([9.5, 9.5, -9.5, -9.5])
POSITION_Y_M = np.array([1.0, -1.0, 1.0, -1.0])
#: Body inertias [kg m^2] of a 26 m x 2.9 m x 3 m box of the body's mass (assumption).
LENGTH_M, WIDTH_M, HEIGHT_M = 26.0, 2.9, 3.0
#: A secondary vertical damper beside each airspring [N s/m] (typical 10-40 kN s/m).
DAMPING_N_S_M = 20e3
#: The emergency spring inside each bellow: clearance [m] and stiffness [N/m] (assumptions).
EMERGENCY_CLEARANCE_M, EMERGENCY_STIFFNESS_N_M = 0.035, 1.0e7
#: The burst: a 30 mm hole in bellow 1L (a leak to atmosphere, Cd 0.8).
BURST = {'kind': 'leak', 'from': 'bellow_1L', 'to': 'atmosphere', 'diameter_m': 0.03,
         'discharge_coefficient': 0.8, 'critical_ratio': 0.3, 'rise_time_s': 0.05}
EVENT_S = 1.0                                   # when the load boards or the bellow bursts


class BodyError(RuntimeError):
    """The body moved where the airsprings are not defined (beyond a bellow's stroke)."""


@dataclass
class Body:
    """Bounce w (up), pitch theta (bogie 1 end up), roll phi (left up): small angles."""

    mass_kg: float
    w: np.ndarray = field(default_factory=lambda: np.zeros(3))      # [m, rad, rad]
    rate: np.ndarray = field(default_factory=lambda: np.zeros(3))   # [m/s, rad/s, rad/s]

    def inertia(self) -> np.ndarray:
        """Mass and the pitch and roll inertias of a uniform box [kg, kg m^2, kg m^2]."""
        m = self.mass_kg
        return np.array([m, m * (LENGTH_M ** 2 + HEIGHT_M ** 2) / 12.0,
                         m * (WIDTH_M ** 2 + HEIGHT_M ** 2) / 12.0])

    def crushing(self) -> tuple:
        """The airsprings' crushings and rates [m, m/s]: the body's heights there, negated."""
        def at_airsprings(q):
            return q[0] + POSITION_X_M * q[1] + POSITION_Y_M * q[2]
        return -at_airsprings(self.w), -at_airsprings(self.rate)

    def step(self, h: float, airspring_N: np.ndarray, load_kg: float, load_x_m: float):
        """Semi-implicit Euler over ``h`` [s] with the airspring forces (up on the body)."""
        z, z_dot = self.crushing()
        emergency = EMERGENCY_STIFFNESS_N_M * np.maximum(z - EMERGENCY_CLEARANCE_M, 0.0)
        vertical = airspring_N + emergency + DAMPING_N_S_M * z_dot
        load = load_kg * GRAVITY
        generalised = np.array([vertical.sum() - (self.mass_kg + load_kg) * GRAVITY,
                                (POSITION_X_M * vertical).sum() - load * load_x_m,
                                (POSITION_Y_M * vertical).sum()])
        inertia = self.inertia() + load_kg * np.array([1.0, load_x_m ** 2, 0.0])
        self.rate = self.rate + h * generalised / inertia
        self.w = self.w + h * self.rate


class LockstepModel:
    """The model node of one circuit file and the script's endpoints, in one executor."""

    def __init__(self, context, namespace: str, config: Path, rate_hz: float):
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
        self.master = rclpy.create_node('car_body', namespace=namespace, context=context)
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
        sample = JointState(name=list(AIRSPRINGS), position=[float(v) for v in z],
                            velocity=[float(v) for v in z_dot])
        sample.header.stamp = Time(nanoseconds=int(round(t * 1e9))).to_msg()
        self.displacement.publish(sample)
        self.spin_until(lambda: len(self.forces) > k and len(self.states) > k,
                        f'answer at {t:.3f} s')
        return np.array(self.forces[k].effort), self.states[k]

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


def checked_vehicle(config: Path):
    """The car of ``config``: four airsprings named as this body's, levelling valves."""
    vehicle = load_circuit(config)
    if tuple(vehicle.airspring_names) != AIRSPRINGS:
        raise ConfigError(f'{config}: airsprings {list(vehicle.airspring_names)}; this body '
                          f'stands on {list(AIRSPRINGS)} (config/car.yaml\'s)')
    if not any(isinstance(c, LevellingValve) for c in vehicle.circuit.connectors):
        raise ConfigError(f'{config}: no levelling valve to relevel the car')
    return vehicle


def run(context, name: str, config: Path, args) -> dict:
    """One scenario: the body and the circuit over ``args.duration_s``; the time series."""
    vehicle = checked_vehicle(config)
    circuit = vehicle.circuit
    static_N = sum(bellow.force(bellow.initial_pressure_Pa or circuit.initial_pressure_Pa,
                                circuit.atmospheric_pressure_Pa, 0.0)
                   for bellow in vehicle.bellows.values())
    body = Body(mass_kg=static_N / GRAVITY)
    loop = LockstepModel(context, f'{args.namespace}/{name}', config, args.rate_hz)
    series = {'t': [], 'height': [], 'pressure': [], 'opening': [], 'roll': []}
    last = None
    try:
        steps = int(round(args.duration_s / args.step_s))
        for k in range(steps + 1):
            t = k * args.step_s
            z, z_dot = body.crushing()
            forces, last = loop.exchange(k, t, z, z_dot)
            load = args.load_kg if name == 'load_step' and t >= EVENT_S else 0.0
            body.step(args.step_s, forces, load, args.load_offset_m)
            series['t'].append(t)
            series['height'].append(-z)
            series['pressure'].append(list(last.pressure_pa))
            series['opening'].append(list(last.valve_opening))
            series['roll'].append(body.w[2])
            if not args.quiet and k % int(round(2.0 / args.step_s)) == 0:
                print(f'{name}: {t:5.1f} s of {args.duration_s:g}', file=sys.stderr)
    finally:
        loop.close()
    series = {key: np.array(value) for key, value in series.items()}
    series.update(chambers=list(last.chamber_names), valves=list(last.valve_names),
                  last=last, vehicle=vehicle)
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
            'final_height_error_m': {a: float(h) for a, h in zip(AIRSPRINGS,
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
            'height_final_m': {a: float(h) for a, h in zip(AIRSPRINGS, series['height'][-1])},
            'air_drawn_kg': float(last.air_drawn_kg), 'air_vented_kg': float(last.air_vented_kg)}


def plot(results: dict, path: Path) -> Path:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from pneumatic_suspension.plotting import line_styles
    figure, axes = plt.subplots(3, len(results), figsize=(6 * len(results), 9), sharex='col',
                                squeeze=False)
    # One style per airspring, chamber and valve in both columns: a colour means one thing.
    chambers = line_styles(sorted({c for s in results.values() for c in s['chambers']
                                   if c.startswith(('bellow', 'main'))}))
    valves = line_styles(sorted({v for s in results.values() for v in s['valves']
                                 if v.startswith(('levelling', 'dpv'))}))
    airsprings = line_styles(AIRSPRINGS)
    for column, (name, s) in enumerate(results.items()):
        top, middle, bottom = axes[:, column]
        for k, airspring in enumerate(AIRSPRINGS):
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
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', choices=('load_step', 'burst', 'both'), default='both')
    parser.add_argument('--config', type=Path, default=None,
                        help='the car circuit [path]; default config/car.yaml')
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
        args.summary_json.write_text(json.dumps(summary, indent=2, allow_nan=False))
        print(f'wrote {args.summary_json}')


def main(argv=None) -> int:
    args = parse_args(argv)
    config = args.config or find_config_file('car.yaml')
    scenarios = ('load_step', 'burst') if args.scenario == 'both' else (args.scenario,)
    rclpy.init()
    context = rclpy.get_default_context()
    results, summary = {}, {}
    try:
        with tempfile.TemporaryDirectory() as directory:
            for name in scenarios:
                path = burst_config(Path(directory), config) if name == 'burst' else config
                results[name] = run(context, name, path, args)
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
