"""Lockstep co-simulation: a multibody stand-in drives the pneumatic model over DDS.

    python examples/cosimulation_lockstep.py [DURATION_S]

A carbody mass sits on the airspring (Table 1: its static force carries
3958 kg); the bogie under it rises by 20 mm at t = 0.2 s. This script plays
the multibody code: every millisecond it sends the airspring's crushing and
rate to pneumatic_model_node (lockstep mode), waits for the force at that
stamp, and integrates the carbody with it. The exchange is deterministic:
the same run gives the same numbers, whatever the machine's load.
"""
import math
import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.time import Time
from sensor_msgs.msg import JointState

from pneumatic_suspension.nodes.pneumatic_model_node import PneumaticModelNode
from pneumatic_suspension.nodes.ros_common import CONTRACT, qos_of

GRAVITY = 9.81                                  # [m/s^2]
STEP_S = 1e-3                                   # the co-simulation step [s]
STATIC_FORCE_N = 0.13 * (4.0e5 - 101325.0)      # A_e (p0 - p_a), Table 1
BODY_MASS_KG = STATIC_FORCE_N / GRAVITY


def bogie_height(t: float) -> tuple:
    """A 20 mm rise over 50 ms at t = 0.2 s: (height [m], rate [m/s])."""
    u = min(max((t - 0.2) / 0.05, 0.0), 1.0)
    rate = 0.01 * math.pi / 0.05 * math.sin(math.pi * u) if 0.0 < u < 1.0 else 0.0
    return 0.01 * (1.0 - math.cos(math.pi * u)), rate


def main(duration_s: float = 2.0) -> list:
    rclpy.init()
    executor = SingleThreadedExecutor()
    model = PneumaticModelNode(namespace='/cosim', parameter_overrides=[
        Parameter('lockstep', value=True),
        Parameter('bellow.heat_transfer_coefficient_W_m2K', value=10.0),
        Parameter('tank.heat_transfer_coefficient_W_m2K', value=10.0)])
    master = rclpy.create_node('multibody', namespace='/cosim')
    qos = qos_of(CONTRACT.topics['bellow_displacement'])
    displacement = master.create_publisher(JointState, 'bellow_displacement', qos)
    forces = []
    master.create_subscription(CONTRACT.topics['bellow_force'].message_class(), 'bellow_force',
                               lambda m: forces.append(m.wrench.force.z), qos)
    executor.add_node(model)
    executor.add_node(master)
    while displacement.get_subscription_count() == 0 or master.count_publishers(
            '/cosim/bellow_force') == 0:
        executor.spin_once(timeout_sec=0.05)

    body, body_rate = 0.0, 0.0        # carbody height and velocity [m, m/s]
    history = []
    for k in range(int(round(duration_s / STEP_S)) + 1):
        t = k * STEP_S
        bogie, bogie_rate = bogie_height(t)
        sample = JointState(name=['airspring'], position=[bogie - body],
                            velocity=[bogie_rate - body_rate])
        sample.header.stamp = Time(nanoseconds=k * 1_000_000).to_msg()
        displacement.publish(sample)
        while len(forces) <= k:                   # the answer at this stamp
            executor.spin_once(timeout_sec=1.0)
        force = forces[k]
        # Semi-implicit Euler for the carbody: M x'' = F - M g.
        body_rate += STEP_S * (force / BODY_MASS_KG - GRAVITY)
        body += STEP_S * body_rate
        history.append((t, bogie, body, force))
    for node in (model, master):
        node.destroy_node()
    rclpy.shutdown()
    peak = max(history, key=lambda row: row[2])
    print(f'carbody: peak {1e3 * peak[2]:.2f} mm at {peak[0]:.3f} s for a 20 mm bogie rise; '
          f'{1e3 * history[-1][2]:.2f} mm at {history[-1][0]:.1f} s; '
          f'force {history[-1][3] / 1e3:.2f} kN')
    return history


if __name__ == '__main__':
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 2.0)
