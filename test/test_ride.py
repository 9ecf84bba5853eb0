"""A coach on its track with the car's circuit, offline: at rest, as the node would step it."""
import numpy as np
import pytest

from pneumatic_suspension.circuit_config import build_circuit, circuit_section, load_circuit
from pneumatic_suspension.config import find_config_file, read_config
from pneumatic_suspension.realtime import RealTimeModel
from pneumatic_suspension.vehicle.coach import Coach, rail_inputs
from pneumatic_suspension.vehicle.configuration import load_vehicle
from pneumatic_suspension.vehicle.ride import (RideError, ride, ride_criteria,
                                               with_pipe_model)
from pneumatic_suspension.vehicle.track import (ERRI_LOW, Layout, Segment, Track,
                                                generate_irregularities)

VEHICLE = load_vehicle(find_config_file().parent / 'vehicle.yaml')
SPEED = 160 / 3.6


@pytest.fixture(scope='module')
def car():
    return load_circuit(VEHICLE.circuit_path)


def _rough(length=120.0, seed=1):
    return Track(Layout([Segment('straight', length)]),
                 generate_irregularities(ERRI_LOW, length, seed=seed))


def test_on_perfect_rails_the_coach_stays_at_its_set_height(car):
    """config/car.yaml's bellows carry 98.1 kN, the coach's design 98.07: the body rises
    by the difference over the airsprings' stiffness, well inside the levelling's dead
    band, and nothing shakes."""
    run = ride(VEHICLE, car, Track(Layout([Segment('straight', 100.0)])), SPEED)
    assert np.abs(run.crushing_m).max() < 1e-3
    assert np.abs(run.floor_acceleration_m_s2).max() < 0.01
    dq = (run.static_wheel_forces_N - run.wheel_forces_N) / run.static_wheel_forces_N
    assert np.abs(dq).max() < 1e-3


def test_the_run_is_the_model_nodes_lockstep_step_for_step(car):
    """The same coach and track, its circuit stepped by RealTimeModel.lockstep (the model
    node's path) and answered by its state arrays: the same forces and criteria."""
    track = _rough()
    run = ride(VEHICLE, car, track, SPEED)
    coach = Coach(VEHICLE.parameters)
    model = RealTimeModel(car.circuit, coach.step_s)
    index = car.force_indices(VEHICLE.airspring_names)
    seats, _ = rail_inputs(coach, track, run.distance_m, SPEED)
    roll = track.unbalanced_lateral_acceleration(run.distance_m, SPEED)
    state, forces = np.zeros(20), []
    for k, t in enumerate(run.time_s):
        crushing, rate = coach.crushings(state)
        assert model.lockstep(t, crushing, rate) is None
        arrays = car.circuit.state_arrays(model.t, model.stepper.x, model.inputs)
        forces.append(arrays.forces[index] + coach.stop_forces(crushing))
        if k + 1 < len(run.time_s):
            state = coach.step(state, seats[k], seats[k + 1],
                               coach.generalised_forces(forces[-1], roll[k]))
    assert np.array(forces) == pytest.approx(run.airspring_force_N, rel=1e-9)


def test_a_ride_on_a_rough_track_is_scored(car):
    run = ride(VEHICLE, car, _rough(400.0), SPEED)    # 8 s: a 5 s window after 2
    scores = ride_criteria(run)
    for place in ('front', 'centre', 'rear'):
        # ERRI's low level at 160 km/h: a good ride, clearly felt (Sperling 1.5-2.5).
        assert 1.0 < scores[f'sperling_wz_vertical_{place}'] < 3.0
        assert 0.0 < scores[f'cc_z_max_{place}'] < 0.5
    # The body's ends move more than its centre (pitch, and the bending's antinodes).
    assert scores['cc_z_max_front'] > scores['cc_z_max_centre']
    assert 0.0 < scores['dq_over_q_max'] < 0.6
    assert np.all(np.isfinite(run.wheel_forces_N))


def test_each_pipe_model_runs_and_the_orifices_stay(car):
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    changed = with_pipe_model(raw, 'incompressible_algebraic')
    kinds = {name: c['kind'] for name, c in changed['connectors'].items()}
    assert kinds['pipe_1L'] == 'incompressible_algebraic' and kinds['orifice_2L'] == 'orifice'
    assert raw['connectors']['pipe_1L']['kind'] == 'fanno_differential'      # not changed
    track = _rough(60.0)
    fanno = ride(VEHICLE, car, track, SPEED)
    algebraic = ride(VEHICLE, build_circuit(changed), track, SPEED)
    difference = np.abs(fanno.airspring_force_N - algebraic.airspring_force_N).max(axis=0)
    assert difference[0] > 1.0 and difference[2] < difference[0]   # 1L's pipe, not 2L's


def test_a_coach_that_leaves_its_stroke_stops_the_run_in_a_sentence(car):
    """A 0.3 m step under the wheels: the bellows leave their stroke, and the run says so."""
    from pneumatic_suspension.vehicle.track import RailIrregularities
    x = np.arange(0.0, 80.0, 0.025)
    step = np.where(x > 40.0, 0.3, 0.0)
    bump = RailIrregularities(0.025, step, np.zeros_like(x), np.zeros_like(x),
                              np.zeros_like(x))
    with pytest.raises(RideError, match='outside its bellow\'s stroke'):
        ride(VEHICLE, car, Track(Layout([Segment('straight', 80.0)]), bump), SPEED)


def test_the_ride_command_writes_a_row_per_model_and_its_figures(tmp_path, capsys):
    import csv
    import json
    from pneumatic_suspension.cli import main
    status = main(['ride', '--models', 'incompressible_algebraic,fanno_differential',
                   '--length-m', '1000', '--seeds', '2', '--quiet', '--out-dir', str(tmp_path)])
    assert status == 0, capsys.readouterr().err
    with open(tmp_path / 'ride.csv', newline='') as stream:
        rows = list(csv.DictReader(stream))
    assert [r['model'] for r in rows] == ['incompressible_algebraic', 'fanno_differential']
    for name in ('sperling_wz_vertical_front', 'sperling_wz_vertical_centre',
                 'sperling_wz_vertical_rear', 'cc_z_max_front', 'dq_over_q_max',
                 'air_drawn_kg', 'step_cost_us', 'sperling_wz_vertical_front_seed_std'):
        assert np.isfinite(float(rows[0][name])), name
    # Two seeds differ: their spread is not zero.
    assert float(rows[0]['sperling_wz_vertical_front_seed_std']) > 0.0
    nested = json.loads((tmp_path / 'ride.json').read_text())
    assert len(nested['models']['fanno_differential']['per_seed']) == 2
    # The paired differences from fanno_differential, seed by seed.
    paired = nested['paired_differences']
    assert paired['reference'] == 'fanno_differential'
    per_seed = [a['sperling_wz_vertical_front'] - b['sperling_wz_vertical_front'] for a, b in
                zip(nested['models']['incompressible_algebraic']['per_seed'],
                    nested['models']['fanno_differential']['per_seed'])]
    mean, spread = paired['models']['incompressible_algebraic']['sperling_wz_vertical_front']
    assert mean == pytest.approx(np.mean(per_seed)) and spread == pytest.approx(
        np.std(per_seed, ddof=1))
    for figure in ('ride_psd.png', 'ride_track.png', 'ride_comfort.png'):
        assert (tmp_path / figure).stat().st_size > 10_000


@pytest.mark.parametrize('arguments, message', [
    (['--models', 'equivalent_mechanical'], 'the monolithic models in the ride are not there'),
    (['--models', 'fanno'], "--models 'fanno': expected all or pipe models"),
    (['--track', 'bumpy'], "--track 'bumpy': expected one of erri_low"),
    (['--length-m', '500'], '--length-m'),
    (['--vehicle', '/nonexistent.yaml'], 'nonexistent.yaml'),
])
def test_ride_mistakes_are_one_line(tmp_path, capsys, arguments, message):
    from pneumatic_suspension.cli import main
    try:
        status = main(['ride', '--quiet', '--out-dir', str(tmp_path), *arguments])
    except SystemExit as stop:          # argparse's own refusal of an option's value
        status = stop.code
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1, err
