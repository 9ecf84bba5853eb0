"""A coach on its track with the car's circuit, offline: at rest, as the node would step it."""
import numpy as np
import pytest

from pneumatic_suspension.configuration import (build_circuit, circuit_section,
                                                find_config_file, load_circuit, read_config)
from pneumatic_suspension.realtime.model import RealTimeModel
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
    track = Track(Layout([Segment('straight', 30.0), Segment('transition', 60.0, 1000.0, 0.1),
                          Segment('curve', 40.0, 1000.0, 0.1)]),
                  generate_irregularities(ERRI_LOW, 130.0, seed=1))
    run = ride(VEHICLE, car, track, SPEED)
    coach = Coach(VEHICLE.parameters)
    model = RealTimeModel(car.circuit, coach.step_s)
    index = car.force_indices(VEHICLE.airspring_names)
    seats, _ = rail_inputs(coach, track, run.distance_m, SPEED)
    l = VEHICLE.parameters.bogie_pivot_half_distance_m
    lateral = [SPEED ** 2 * track.layout.curvature(run.distance_m + x) for x in (0.0, l, -l)]
    state, forces = np.zeros(20), []
    for k, t in enumerate(run.time_s):
        crushing, rate = coach.crushings(state)
        assert model.lockstep(t, crushing, rate) is None
        arrays = car.circuit.state_arrays(model.t, model.stepper.x, model.inputs)
        forces.append(arrays.forces[index] + coach.stop_forces(crushing))
        if k + 1 < len(run.time_s):
            state = coach.step(state, seats[k], seats[k + 1],
                               coach.generalised_forces(forces[-1], [a[k] for a in lateral]))
    assert np.array(forces) == pytest.approx(run.airspring_force_N, rel=1e-9)


def test_a_ride_on_a_rough_track_is_scored(car):
    run = ride(VEHICLE, car, _rough(400.0), SPEED)    # 8 s: a 5 s window after 2
    scores = ride_criteria(run)
    for place in ('front', 'centre', 'rear'):
        # ERRI's low level at 160 km/h: a good ride, clearly felt (Sperling 1.5-2.5), and
        # EN 12299's C_Cz well below 0.2 m/s^2.
        assert 1.5 < scores[f'sperling_wz_vertical_{place}'] < 2.5
        assert 0.02 < scores[f'cc_z_max_{place}'] < 0.2
        # ISO 2631-1's Wk rms over the scored record and the largest 5 s Wb rms weigh the
        # same 1-10 Hz band alike (Wk and Wb within 25 % there): the same order.
        ratio = scores[f'iso_wk_rms_{place}'] / scores[f'cc_z_max_{place}']
        assert 0.5 < ratio < 2.0, ratio
    # The body's ends move more than its centre (pitch, and the bending's antinodes).
    for kind in ('cc_z_max', 'iso_wk_rms', 'sperling_wz_vertical'):
        assert scores[f'{kind}_front'] > scores[f'{kind}_centre'] < scores[f'{kind}_rear']
    assert 0.05 < scores['dq_over_q_max'] < 0.4
    assert np.all(np.isfinite(run.wheel_forces_N))
    # On a straight the levelling valves stay in their dead band: no air drawn.
    assert scores['air_drawn_kg'] == 0.0 and scores['air_drawn_kg_per_100km'] == 0.0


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
    (point,) = nested['points']
    assert len(point['models']['fanno_differential']['per_seed']) == 2
    # The paired differences from fanno_differential, seed by seed, with their t interval.
    assert nested['reference_model'] == 'fanno_differential'
    per_seed = [a['sperling_wz_vertical_front'] - b['sperling_wz_vertical_front'] for a, b in
                zip(point['models']['incompressible_algebraic']['per_seed'],
                    point['models']['fanno_differential']['per_seed'])]
    paired = point['paired_differences']['incompressible_algebraic']['sperling_wz_vertical_front']
    half = 12.706 * np.std(per_seed, ddof=1) / np.sqrt(2)        # Student's t, 1 degree, 95 %
    assert paired['mean'] == pytest.approx(np.mean(per_seed))
    assert paired['high'] - paired['mean'] == pytest.approx(half, rel=1e-4)
    for figure in ('ride_psd.png', 'ride_track.png', 'ride_comfort.png', 'study.png'):
        assert (tmp_path / figure).stat().st_size > 10_000


@pytest.mark.parametrize('arguments, message', [
    (['--models', 'fanno'], "--models 'fanno': expected all or some of"),
    (['--models', ','], "--models '': expected all or some of"),
    (['--track', 'bumpy'], "--track 'bumpy': expected one of erri_low"),
    (['--length-m', '500'], '--length-m'),
    (['--vehicle', '/nonexistent.yaml'], 'nonexistent.yaml'),
    (['--speed-kmh', '1', '--length-m', '100000'], 'a shorter track or a higher speed'),
    (['--track-file', str(find_config_file('track_example.yaml')), '--track', 'erri_high'],
     '--track: the track file gives the track'),
    (['--track', 'none', '--seeds', '2'], '--seeds 2: a none track has one realisation'),
    (['--track-file', str(find_config_file('car.yaml'))], 'a track file has one top-level key'),
])
def test_ride_mistakes_are_one_line(tmp_path, capsys, arguments, message):
    from pneumatic_suspension.cli import main
    try:
        status = main(['ride', '--quiet', '--out-dir', str(tmp_path), *arguments])
    except SystemExit as stop:          # argparse's own refusal of an option's value
        status = stop.code
    err = capsys.readouterr().err
    assert status == 2 and message in err and len(err.strip().splitlines()) == 1, err


def _all_piped(raw):
    """config/car.yaml with bogie 2's orifices replaced by bogie 1's pipes."""
    import copy
    changed = copy.deepcopy(raw)
    for side in ('L', 'R'):
        del changed['connectors'][f'orifice_2{side}']
        changed['connectors'][f'pipe_2{side}'] = dict(
            raw['connectors'][f'pipe_1{side}'], **{'from': f'reservoir_2{side}',
                                                   'to': f'bellow_2{side}'})
    return changed


def test_with_linear_airsprings_the_floor_psd_is_the_transfer_function_times_the_track():
    """Every airspring the equivalent mechanical model with a linear damper: coach and
    airsprings are one linear system, whose response to the vertical profile (each wheelset
    seeing it at its own place) is |H(f)|^2 times the profile's PSD. The run's Welch
    estimate against it, 1-15 Hz, in bands (within the estimate's scatter)."""
    from scipy.signal import welch
    from pneumatic_suspension.vehicle.ride import MonolithicLink
    from pneumatic_suspension.vehicle.track import RailIrregularities
    raw = _all_piped(circuit_section(read_config(VEHICLE.circuit_path)))
    circuit = build_circuit(raw)
    link = MonolithicLink(circuit, VEHICLE.airspring_names, 1e-3, 'equivalent_mechanical',
                          {'equivalent_mechanical.damping_exponent': 1.0})
    length = 5000.0
    rough = generate_irregularities(ERRI_LOW, length, seed=4)
    profile_only = RailIrregularities(rough.spacing_m, rough.profile_m, rough.profile_slope,
                                      0 * rough.cross_level_rad, 0 * rough.cross_level_slope)
    run = ride(VEHICLE, link, Track(Layout([Segment('straight', length)]), profile_only),
               SPEED)
    coach = Coach(VEHICLE.parameters)
    berg = [link.models[name].berg for name in VEHICLE.airspring_names]
    n, m = len(coach.mass_matrix), len(berg)
    mass, damping, stiffness = (np.zeros((n + m, n + m)) for _ in range(3))
    mass[:n, :n], damping[:n, :n], stiffness[:n, :n] = (coach.mass_matrix, coach.damping_matrix,
                                                        coach.stiffness_matrix)
    for k, (row, b) in enumerate(zip(coach.airspring_rows, berg)):
        stiffness[:n, :n] += (b.parallel_stiffness_N_m + b.series_stiffness_N_m) * np.outer(row,
                                                                                          row)
        stiffness[:n, n + k] -= b.series_stiffness_N_m * row
        stiffness[n + k, :n] -= b.series_stiffness_N_m * row
        stiffness[n + k, n + k] += b.series_stiffness_N_m
        mass[n + k, n + k], damping[n + k, n + k] = b.mass_kg, b.damping_coefficient
    p = VEHICLE.parameters
    rails = np.zeros((n + m, 8, 2))
    rails[:n, :, 0] = p.primary_stiffness_N_m * coach.axle_box_rows.T
    rails[:n, :, 1] = p.primary_damping_N_s_m * coach.axle_box_rows.T
    fs = 1000.0
    begin = int(5 * fs)
    for place, row in enumerate(coach.floor_rows()):
        f, measured = welch(run.floor_acceleration_m_s2[begin:, place], fs=fs, nperseg=8192)
        keep = (f >= 1.0) & (f <= 15.0)
        f, measured = f[keep], measured[keep]
        expected = []
        for frequency in f:
            w = 2 * np.pi * frequency
            delays = np.exp(1j * w * coach.wheel_offsets_m / SPEED)     # per wheel
            force = rails[:, :, 0] @ delays + 1j * w * rails[:, :, 1] @ delays
            x = np.linalg.solve(-w ** 2 * mass + 1j * w * damping + stiffness, force)
            gain = abs(-w ** 2 * row @ x[:n])
            track_psd = 2 * np.pi * ERRI_LOW.vertical(2 * np.pi * frequency / SPEED) / SPEED
            expected.append(gain ** 2 * track_psd)
        expected = np.array(expected)
        for low, high in zip([1, 2, 4, 7, 10], [2, 4, 7, 10, 15]):
            band = (f >= low) & (f < high)
            assert np.mean(measured[band]) / np.mean(expected[band]) == pytest.approx(
                1.0, abs=0.2), (place, low)


def test_a_bellow_bursting_mid_ride_sets_the_coach_on_its_emergency_spring():
    """Bellow 1L opens to the atmosphere through 30 mm at 3 s (as examples/car_levelling.py's
    burst): no NaN, its force falls to the emergency spring's share, the run goes on."""
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    raw['connectors']['burst_1L'] = {
        'kind': 'leak', 'from': 'bellow_1L', 'to': 'atmosphere', 'diameter_m': 0.03,
        'discharge_coefficient': 0.8, 'critical_ratio': 0.3, 'rise_time_s': 0.05,
        'open_time_s': 3.0}
    run = ride(VEHICLE, build_circuit(raw), _rough(600.0), SPEED)
    for series in (run.floor_acceleration_m_s2, run.wheel_forces_N, run.crushing_m,
                   run.airspring_force_N):
        assert np.all(np.isfinite(series))
    after = run.time_s > 10.0
    clearance = VEHICLE.parameters.emergency_clearance_m
    assert np.mean(run.crushing_m[after, 0]) > clearance          # 1L sits on its spring
    assert np.all(run.crushing_m[run.time_s < 2.5, 0] < clearance)
    assert np.mean(run.airspring_force_N[after, 0]) > 0.5 * np.mean(
        run.airspring_force_N[after, 1])                            # carried, by the spring


def test_a_stop_beyond_the_bellows_stroke_is_refused_before_the_run(car):
    """An extension stop at the stroke's very end could never act: the run would stop at the
    first bump instead."""
    from dataclasses import replace
    vehicle = replace(VEHICLE, parameters=replace(VEHICLE.parameters,
                                                  extension_clearance_m=0.06))
    with pytest.raises(ValueError, match='extension_clearance_m 0.06 m: at or beyond'):
        ride(vehicle, car, _rough(60.0), SPEED)


def test_a_ride_on_a_track_file_of_measured_rails(tmp_path, capsys):
    """``ride --track-file``: a layout of its own, the rails of a measured CSV (here a
    generated profile written out: the same irregularities read back), scored as the
    generated track's would be."""
    import json
    from pneumatic_suspension.cli import main
    rough = generate_irregularities(ERRI_LOW, 1200.0, seed=2)
    x = np.linspace(0.0, 1200.0, 4801)          # 0.25 m apart, to the layout's end
    left, right, _, _ = rough.rails(x)
    rows = '\n'.join(f'{a:.17g},{b:.17g},{c:.17g}' for a, b, c in zip(x, left, right))
    (tmp_path / 'rails.csv').write_text('distance_m,left_m,right_m\n' + rows + '\n')
    (tmp_path / 'line.yaml').write_text(
        'track:\n  layout:\n    - {kind: straight, length_m: 1200.0}\n'
        '  irregularities: {csv: rails.csv}\n')
    status = main(['ride', '--track-file', str(tmp_path / 'line.yaml'), '--speed-kmh', '200',
                   '--quiet', '--no-plots', '--out-dir', str(tmp_path / 'out')])
    assert status == 0, capsys.readouterr().err
    result = json.loads((tmp_path / 'out' / 'ride.json').read_text())
    (point,) = result['points']
    assert point['point']['track'] == 'measured (rails.csv)' and result['length_m'] == 1200.0
    measured = point['models']['fanno_differential']['summary']
    generated = ride_criteria(ride(VEHICLE, load_circuit(find_config_file('car.yaml')),
                                   Track(Layout([Segment('straight', 1200.0)]), rough),
                                   200 / 3.6))
    # The CSV resamples the rails linearly on its 0.25 m grid: close, not equal.
    assert measured['sperling_wz_vertical_centre'] == pytest.approx(
        generated['sperling_wz_vertical_centre'], rel=0.02)


def test_on_a_rough_track_with_a_curve_the_levelling_draws_air(car):
    """The ride's 3 km on ERRI low: the levelling valves answer the curve's roll and the
    irregularities with the supply's air, grams of it (0.69 kg per 100 km here); per 100
    km is the same air over the distance run."""
    from pneumatic_suspension.vehicle.ride import ride_track
    from pneumatic_suspension.vehicle.track import SPECTRA
    run = ride(VEHICLE, car, ride_track(SPECTRA['erri_low'], 3000.0, 0), SPEED)
    scores = ride_criteria(run)
    travelled = run.distance_m[-1] - run.distance_m[0]
    assert 1e-3 < scores['air_drawn_kg'] < 0.1
    assert scores['air_drawn_kg_per_100km'] == pytest.approx(
        scores['air_drawn_kg'] / travelled * 1e5, rel=1e-12)


def test_the_levelling_valves_leave_the_curve_s_roll_within_their_dead_band(car):
    """After the ride's curve, on perfect rails: each airspring's height is back within the
    levelling valves' dead band, the left ones above the right ones (the curve's roll
    not wholly undone); a straight track has no such criterion."""
    from pneumatic_suspension.physics.components.connectors import DEAD_BAND, LevellingValve
    from pneumatic_suspension.vehicle.ride import ride_track
    run = ride(VEHICLE, car, ride_track(None, 3000.0), SPEED)
    heights = {k.rsplit('_', 1)[1]: v for k, v in ride_criteria(run).items()
               if k.startswith('height_after_curve_m_')}
    band = max(float(c.parameters[DEAD_BAND]) for c in car.circuit.connectors
               if isinstance(c, LevellingValve))
    assert set(heights) == {'1L', '1R', '2L', '2R'}
    assert all(abs(h) <= band for h in heights.values()), heights
    assert heights['1L'] - heights['1R'] > 1e-4 and heights['2L'] - heights['2R'] > 1e-4
    straight = ride(VEHICLE, car, Track(Layout([Segment('straight', 300.0)])), SPEED)
    assert not any(k.startswith('height_after') for k in ride_criteria(straight))


def test_a_ride_too_short_to_score_says_why_and_writes_strict_json(tmp_path, capsys):
    """A 200 m straight at 160 km/h scores 2 s after its 2 s of settling: no 5 s window for
    EN 12299's C_Cz. ride.json holds null with the reason (strict JSON, no bare NaN), the
    console says why, and every output names what it ran; the outputs of an earlier ride
    left in the folder are gone, not kept beside this one's."""
    import csv
    import json
    from pneumatic_suspension.cli import main
    (tmp_path / 'line.yaml').write_text('track:\n  layout:\n    - {kind: straight, '
                                        'length_m: 200.0}\n  irregularities: none\n')
    for stale in ('ride_psd.png', 'ride_comfort.png', 'ride.json'):
        (tmp_path / 'out' / stale).parent.mkdir(exist_ok=True)
        (tmp_path / 'out' / stale).write_text('an earlier ride')
    status = main(['ride', '--track-file', str(tmp_path / 'line.yaml'), '--models',
                   'fanno_differential', '--no-plots', '--quiet', '--out-dir',
                   str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert status == 0, err
    assert "cc_z_max_centre: not computed (null in ride.json): EN 12299's C_Cz" in err

    def refuse(constant):
        raise ValueError(f'not strict JSON: {constant}')
    nested = json.loads((tmp_path / 'out' / 'ride.json').read_text(), parse_constant=refuse)
    (point,) = nested['points']
    assert point['models']['fanno_differential']['per_seed'][0]['cc_z_max_centre'] is None
    assert 'a longer track' in nested['not_computed']['cc_z_max_centre']
    assert point['point'] == {'track': 'none', 'speed_kmh': 160.0}
    assert nested['circuit'].endswith('car.yaml')
    with open(tmp_path / 'out' / 'ride.csv', newline='') as stream:
        (row,) = csv.DictReader(stream)
    assert row['track'] == 'none' and row['circuit'].endswith('car.yaml')
    assert float(row['speed_kmh']) == 160.0
    assert sorted(p.name for p in (tmp_path / 'out').iterdir()) == ['ride.csv', 'ride.json',
                                                                    'runs.jsonl']


def test_an_empty_out_dir_is_refused_not_the_current_folder(capsys):
    from pneumatic_suspension.cli import main
    with pytest.raises(SystemExit) as stop:
        main(['ride', '--out-dir', ''])
    assert stop.value.code == 2 and 'an empty path' in capsys.readouterr().err


@pytest.mark.parametrize('model', ['equivalent_mechanical', 'oscillating_air_mass'])
def test_the_monolithic_models_ride_in_place_of_the_piped_airsprings(car, model):
    """The paper's two monolithic models take the place of the airsprings the circuit joins
    to a reservoir by one pipe (bogie 1's), the orifice airsprings keep the circuit: the
    ride is scored, within a few per cent of the circuit's own (they model the same
    airsprings), and not equal to it."""
    from pneumatic_suspension.vehicle.ride import link_of
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    track = _rough(400.0)
    link = link_of(model, raw, VEHICLE.airspring_names, 1e-3)
    assert set(link.models) == {'1L', '1R'}
    monolithic = ride_criteria(ride(VEHICLE, link, track, SPEED))
    circuit = ride_criteria(ride(VEHICLE, car, track, SPEED))
    for place in ('front', 'centre', 'rear'):
        name = f'sperling_wz_vertical_{place}'
        assert monolithic[name] == pytest.approx(circuit[name], rel=0.05)
    assert monolithic['sperling_wz_vertical_front'] != circuit['sperling_wz_vertical_front']
    # Finite but what a straight cannot score (its curve's, its twist's unloading), each said.
    from pneumatic_suspension.vehicle.ride import not_computed
    unscored = not_computed(monolithic, 0.0)
    assert set(unscored) == {f'dq_over_q_{s}_{kind}' for s in ('max', 'q99')
                             for kind in ('transition', 'curve', 'twist')}
    assert all(np.isfinite(v) for k, v in monolithic.items() if k not in unscored)


def _leaking_link(open_time_s: float, conductance_factor: float):
    """The car's circuit with a leak from bellow 1L opening at ``open_time_s`` [s], its
    sonic conductance ``conductance_factor`` times a 30 mm hole's (far beyond any file's:
    set in the built circuit), and its link."""
    from pneumatic_suspension.vehicle.ride import CircuitLink
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    circuit = build_circuit(dict(raw, connectors={**raw['connectors'], 'burst_1L': {
        'kind': 'leak', 'from': 'bellow_1L', 'to': 'atmosphere', 'diameter_m': 0.03,
        'discharge_coefficient': 0.8, 'critical_ratio': 0.3, 'rise_time_s': 0.05,
        'open_time_s': open_time_s}}))
    leak = [c.name for c in circuit.circuit.connectors].index('burst_1L')
    circuit.circuit.parameters[2][leak, 0] *= conductance_factor
    return CircuitLink(circuit, VEHICLE.airspring_names, 1e-3)


@pytest.mark.parametrize('compiled', [True, False])
def test_a_model_that_fails_mid_ride_stops_it_in_a_sentence(compiled):
    """A leak opening at 0.1 s that empties the bellow within a step even in substeps (its
    conductance 1e12 times a 30 mm hole's), or a monolithic model whose step cannot be
    taken (a column of no mass): a RideError naming the time and the model, never a NaN
    carried on; the compiled loop hands the step to Python, which says what it always
    said."""
    from pneumatic_suspension.vehicle.ride import link_of
    link = _leaking_link(0.1, 1e12)
    from pneumatic_suspension.vehicle.fused import fused_loop
    assert fused_loop(link) is not None
    with pytest.raises(RideError, match=r'at 0\.101 s the pneumatic model failed: circuit: '
                                        r'.* bellow_1L_mass_kg = .* even in 32 substeps'):
        ride(VEHICLE, link, _rough(60.0), SPEED, compiled=compiled)
    assert np.all(np.isfinite(link.stepper.x))             # the last good state
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    monolithic = link_of('oscillating_air_mass', raw, VEHICLE.airspring_names, 1e-3)
    k, name, model, stepper = monolithic.members[0]
    model.parameters[0][6] = 0.0             # m_p / A_p: Eq. 1 divides by it
    with pytest.raises(RideError, match=rf'at 0\.001 s the {name} model failed'):
        ride(VEHICLE, monolithic, _rough(60.0), SPEED, compiled=compiled)


def test_steps_retried_in_substeps_are_handed_to_python_and_the_loop_goes_on():
    """A leak a million times a 30 mm hole's: two of its steps are not physical as they
    stand and are retried in substeps (FixedStepStepper's retry). The compiled loop hands
    each to Python and goes on after it: the same run as Python's, step for step."""
    compiled = _leaking_link(0.1, 1e6)
    fused = ride(VEHICLE, compiled, _rough(60.0), SPEED)
    python = _leaking_link(0.1, 1e6)
    reference = ride(VEHICLE, python, _rough(60.0), SPEED, compiled=False)
    assert compiled.stepper.substepped == python.stepper.substepped == 2
    assert compiled.stepper.steps == python.stepper.steps == len(reference.time_s) - 1
    assert compiled.stepper.t == python.stepper.t           # the same sums of the step
    # The same to round-off, which this stiff a leak amplifies (to 3e-7 of the largest
    # force, measured; 1e-10 without it): a step taken twice or at another time would
    # move them by per cent.
    scale = np.abs(reference.airspring_force_N).max()
    assert np.abs(fused.airspring_force_N - reference.airspring_force_N).max() < 1e-5 * scale
    assert compiled.stepper.x == pytest.approx(python.stepper.x, rel=1e-4)


@pytest.mark.parametrize('model', ['fanno_differential', 'oscillating_air_mass'])
def test_every_step_the_loop_hands_back_is_taken_by_python_as_the_node_takes_it(
        model, monkeypatch):
    """The compiled loop told that the bellows' stroke ends at 0.2 mm (Python's own check
    keeps the true stroke): every step beyond it is handed back, taken in Python (the
    circuit's, and the monolithic models' beside it), and the loop goes on after it,
    from the state Python left. The run is the Python loop's to round-off, every step
    (measured: 2e-9 of a force at most)."""
    from pneumatic_suspension.vehicle import fused, ride as ride_module
    from pneumatic_suspension.vehicle.ride import link_of
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    handed = []

    def narrowed(link):
        loop = fused.fused_loop(link)
        assert loop is not None
        loop._circuit.update(lowest=np.full(4, -2e-4), highest=np.full(4, 2e-4))
        advance = loop.advance

        def counted(run, last=None):
            stopped = advance(run, last)
            handed.append(stopped)
            return stopped
        loop.advance = counted
        return loop
    monkeypatch.setattr(ride_module, 'fused_loop', narrowed)
    track = _rough(120.0)
    links = [link_of(model, raw, VEHICLE.airspring_names, 1e-3) for _ in range(2)]
    handing = ride(VEHICLE, links[0], track, SPEED)
    reference = ride(VEHICLE, links[1], track, SPEED, compiled=False)
    outside = np.abs(reference.crushing_m).max(axis=1) > 2e-4
    assert sum(handed) == outside.sum() > 100 and not outside.all()
    assert handing.airspring_force_N == pytest.approx(reference.airspring_force_N, rel=1e-8)
    assert handing.floor_acceleration_m_s2 == pytest.approx(
        reference.floor_acceleration_m_s2, rel=1e-6, abs=1e-7)
    for mine, python in zip(getattr(links[0], 'members', ()), getattr(links[1], 'members', ())):
        assert mine[3].steps == python[3].steps == len(reference.time_s) - 1
        assert mine[3].t == python[3].t
        assert mine[3].x == pytest.approx(python[3].x, rel=1e-6, abs=1e-12)


def test_the_compiled_loop_scores_every_model_as_the_python_loop():
    """The ride's layout (its curve, transitions, twist) on ERRI low, every model of
    RIDE_MODELS, and a burst on the Fanno differential pipes: the compiled loop's
    criteria are the Python loop's to round-off (1e-7 of each; measured, 5e-9 at most),
    its air drawn, and its forces step for step (to 1e-6 of the largest: the circuit's
    step amplifies the coach's round-off, 1e-20 m of crushing, to 1e-7 of a force)."""
    from pneumatic_suspension.vehicle.events import parse_event, with_burst
    from pneumatic_suspension.vehicle.ride import (RIDE_MODELS, coach_reach, link_of,
                                                   ride_track)
    from pneumatic_suspension.vehicle.track import SPECTRA
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    track = ride_track(SPECTRA['erri_low'], 1000.0, seed=2)
    burst = parse_event('burst:1L@500')
    burst_raw = with_burst(raw, burst, (burst.distance_m - coach_reach(VEHICLE)) / SPEED)
    cases = [(model, raw) for model in RIDE_MODELS] + [('fanno_differential', burst_raw)]
    from pneumatic_suspension.vehicle.fused import fused_loop
    for model, circuit in cases:
        links = [link_of(model, circuit, VEHICLE.airspring_names, 1e-3) for _ in range(2)]
        assert fused_loop(links[0]) is not None, model
        runs = [ride(VEHICLE, link, track, SPEED, compiled=compiled)
                for link, compiled in zip(links, (True, False))]
        fused, python = (ride_criteria(run) for run in runs)
        for name, value in python.items():
            if name in ('step_cost_us', 'real_time_factor') or not np.isfinite(value):
                continue
            assert fused[name] == pytest.approx(value, rel=1e-7, abs=1e-12), (model, name)
        assert runs[0].air_drawn_kg == pytest.approx(runs[1].air_drawn_kg, rel=1e-6, abs=1e-12)
        scale = np.abs(runs[1].airspring_force_N).max()
        assert np.abs(runs[0].airspring_force_N - runs[1].airspring_force_N).max() < 1e-6 * scale
        # The burst puts 1L on its emergency spring: the stops' forces, added in the loop.
        stops = runs[0].airspring_force_N - runs[0].pneumatic_force_N
        assert (stops[:, 0].max() > 1e3) == (circuit is burst_raw), model
        assert stops == pytest.approx(runs[1].airspring_force_N - runs[1].pneumatic_force_N,
                                      abs=1e-6 * scale)


def test_a_tabulated_bellow_rides_in_the_compiled_loop_as_in_python():
    """Bellow 1L a measured table (its area 0.215 to 0.185 m^2 over its stroke, PCHIP):
    the compiled loop evaluates the area's curve as scipy does, so that the run is the
    Python loop's to round-off, and the table's area, not a constant, is what it used."""
    from pneumatic_suspension.vehicle.fused import fused_loop
    from pneumatic_suspension.vehicle.ride import link_of
    raw = circuit_section(read_config(VEHICLE.circuit_path))
    bellow = dict(raw['chambers']['bellow_1L'])
    for key in ('volume_m3', 'volume_gradient_m2', 'effective_area_m2'):
        bellow.pop(key)
    bellow['table'] = {'crushing_m': [-0.06, -0.02, 0.0, 0.02, 0.06],
                       'volume_m3': [0.052, 0.044, 0.040, 0.036, 0.028],
                       'effective_area_m2': [0.215, 0.205, 0.2, 0.196, 0.185]}
    tabulated = dict(raw, chambers={**raw['chambers'], 'bellow_1L': bellow})
    links = [link_of('fanno_differential', tabulated, VEHICLE.airspring_names, 1e-3)
             for _ in range(2)]
    assert fused_loop(links[0]) is not None
    track = _rough(400.0)
    fused, python = (ride(VEHICLE, link, track, SPEED, compiled=compiled)
                     for link, compiled in zip(links, (True, False)))
    scale = np.abs(python.airspring_force_N).max()
    assert np.abs(fused.pneumatic_force_N - python.pneumatic_force_N).max() < 1e-8 * scale
    a, b = ride_criteria(fused), ride_criteria(python)
    for name, value in b.items():
        if name not in ('step_cost_us', 'real_time_factor') and np.isfinite(value):
            assert a[name] == pytest.approx(value, rel=1e-7, abs=1e-12), name
    # The table's area moved over the ride (the crushings it took span its curve).
    table = next(c for c in links[0].circuit.chambers if c.name == 'bellow_1L').table
    z = fused.crushing_m[:, 0]
    areas = np.array([table.effective_area(v) for v in z])
    assert np.ptp(areas) > 1e-4
