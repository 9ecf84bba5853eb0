"""The launch-free examples run as users will run them."""
import os
from pathlib import Path
import subprocess
import sys

import pytest
import yaml

from conftest import _domain_id

pytestmark = pytest.mark.ros   # real rclpy and DDS; also run on Kilted (make test-kilted)

EXAMPLES = Path(__file__).resolve().parent.parent / 'examples'


def test_two_airsprings_example_records_both_airsprings_in_opposite_phase(tmp_path):
    from pneumatic_suspension.recording.reader import read_messages
    bag = tmp_path / 'bag'
    run = subprocess.run([sys.executable, str(EXAMPLES / 'two_airsprings.py'), str(bag)],
                         env=dict(os.environ, ROS_DOMAIN_ID=str(_domain_id())),
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert len(counts) == 13 and len(set(counts.values())) == 1
    left = [m.wrench.force.z for _, _, m in read_messages(bag, ['/bogie1/left/bellow_force'])]
    right = [m.wrench.force.z for _, _, m in read_messages(bag, ['/bogie1/right/bellow_force'])]
    static = 0.13 * (4e5 - 101325.0)
    # Opposite crushing: one airspring above its static force while the other is below.
    assert max(left) - static > 1000.0 and static - min(right) > 1000.0
    quarter = len(left) // 6
    assert (left[quarter] - static) * (right[quarter] - static) < 0.0


def test_lockstep_cosimulation_example_is_deterministic_and_physical(monkeypatch):
    import importlib.util
    monkeypatch.setenv('ROS_DOMAIN_ID', str(_domain_id()))
    spec = importlib.util.spec_from_file_location('cosim', EXAMPLES / 'cosimulation_lockstep.py')
    cosim = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cosim)
    first, second = cosim.main(0.6), cosim.main(0.6)
    assert first == second                      # same inputs, same outputs, bit for bit
    t, bogie, body, force = zip(*first)
    assert abs(force[0] - cosim.STATIC_FORCE_N) < 1e-6 * cosim.STATIC_FORCE_N
    assert max(body) > 0.02                      # the carbody follows, and overshoots


def test_car_levelling_example_relevels_after_a_load_step_and_survives_a_burst(tmp_path):
    """The coach of config/vehicle.yaml standing on its airsprings, in lockstep with the
    circuit node (config/car.yaml), in simulated time."""
    import json
    summary_path = tmp_path / 'summary.json'
    run = subprocess.run([sys.executable, str(EXAMPLES / 'car_levelling.py'), '--quiet',
                          '--duration-s', '15', '--summary-json', str(summary_path),
                          '--png', str(tmp_path / 'car.png')],
                         env=dict(os.environ, ROS_DOMAIN_ID=str(_domain_id())),
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / 'car.png').stat().st_size > 10_000
    summary = json.loads(summary_path.read_text())
    load_step, burst = summary['load_step'], summary['burst']
    assert load_step['dead_band_m'] == 0.005
    # Relevelled: inside the dead band at the end, and the time it took was reported.
    assert 1.0 < load_step['relevelling_time_s'] < 14.0
    assert set(load_step['final_height_error_m']) == {'1L', '1R', '2L', '2R'}
    assert all(abs(e) <= load_step['dead_band_m']
               for e in load_step['final_height_error_m'].values())
    # Filling 4 t of load at ~0.5 bar more in 0.08 m^3 of bellow and reservoir each: ~0.2 kg.
    assert 0.05 < load_step['air_drawn_kg'] < 1.0
    assert burst['nonfinite_count'] == 0 and load_step['nonfinite_count'] == 0
    assert burst['mass_min_kg'] > 0.0
    # The burst bellow near the atmosphere (its levelling valve still feeds the hole), the
    # body on its emergency spring at 1L, the roll limited: tens of mrad, not a capsizing.
    assert burst['burst_bellow_final_pressure_Pa'] < burst['atmospheric_pressure_Pa'] + 0.3e5
    assert burst['height_final_m']['1L'] < -0.03
    assert 0.001 < burst['roll_max_rad'] < 0.05


def test_coach_fmu_example_gives_the_ros_graph_s_forces(tmp_path):
    """The coach as an FMI master of the car circuit's FMU (FMPy), and the same ride through
    ROS 2 lockstep: the same forces, to round-off, step for step."""
    import json
    summary_path = tmp_path / 'summary.json'
    run = subprocess.run([sys.executable, str(EXAMPLES / 'coach_fmu.py'), '--ros', '--quiet',
                          '--speed-kmh', '250', '--summary-json', str(summary_path),
                          '--png', str(tmp_path / 'coach.png')],
                         env=dict(os.environ, ROS_DOMAIN_ID=str(_domain_id())),
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    summary = json.loads(summary_path.read_text())
    assert summary['largest_force_N'] > 9e4
    assert summary['largest_force_difference_N'] < 1e-8 * summary['largest_force_N']
    assert (tmp_path / 'coach.png').stat().st_size > 20_000
    assert 0.5 < summary['fmu']['sperling_wz_vertical_centre'] < 5.0
