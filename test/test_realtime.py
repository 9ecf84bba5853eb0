"""The node's integration logic without ROS: timer mode, lockstep, holds and overruns."""
import math

import numpy as np
import pytest

from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.components.chamber import (
                                                             DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT,
                                                             DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT)
from pneumatic_suspension.physics.numerics.steppers import StepError
from pneumatic_suspension.realtime.model import RealTimeModel
from pneumatic_suspension.studies.simulation import simulate


def test_late_ticks_lose_no_simulated_time_and_count_as_overruns():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    assert airspring.advance_to(0.0105) == 10        # whole steps only
    assert airspring.t == pytest.approx(0.010)
    assert airspring.overruns == 1
    assert airspring.advance_to(0.0112) == 1
    assert airspring.overruns == 1
    assert airspring.advance_to(0.0112) == 0
    assert airspring.steps == 11


def test_lockstep_reproduces_the_offline_simulation():
    signal = Sine(0.02, 10.0)
    model = load_model(model='fanno_differential')
    airspring = RealTimeModel(model, 1e-3)
    forces = []
    for k in range(0, 301):
        t = k * 1e-3
        airspring.lockstep(t, *signal(t))
        forces.append(airspring.outputs()['bellow_force_N'])
    offline = simulate(model, signal, 0.3, 1e-3).outputs['bellow_force_N']
    assert np.max(np.abs(np.array(forces) - offline)) < 1e-6 * np.max(np.abs(offline))


def test_lockstep_lands_on_irregular_stamps_deterministically():
    signal = Sine(0.02, 5.0)
    stamps = np.cumsum(np.random.default_rng(7).uniform(0.2e-3, 3.7e-3, 200))

    def run():
        airspring = RealTimeModel(load_model(model='incompressible_algebraic'), 1e-3)
        airspring.lockstep(0.0, *signal(0.0))
        out = []
        for t in stamps:
            airspring.lockstep(float(t), *signal(float(t)))
            assert airspring.t == float(t)
            out.append(airspring.outputs()['bellow_pressure_Pa'])
        return out

    first, second = run(), run()
    assert first == second
    reference = simulate(load_model(model='incompressible_algebraic'), signal,
                         float(stamps[-1]), 1e-4, method='reference')
    p_ref = np.interp(stamps, reference.time_s, reference.outputs['bellow_pressure_Pa'])
    assert np.max(np.abs(np.array(first) - p_ref)) < 0.005 * np.max(p_ref)


def test_hold_extrapolates_by_the_rate_and_acceleration_then_holds():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3,
                                  hold_horizon_s=0.05)
    airspring.set_input(1.0, 0.01, 0.1)
    assert airspring.prediction(1.02) == pytest.approx((0.012, 0.1))
    assert airspring.prediction(2.0) == pytest.approx((0.015, 0.0))
    airspring.set_input(1.01, 0.011, 0.2)        # 10 m/s^2 since the sample before
    assert airspring.prediction(1.03) == pytest.approx((0.011 + 0.2 * 0.02 + 5 * 0.02 ** 2,
                                                        0.2 + 10 * 0.02))


def _arrivals(duration_s, seed=1):
    """Sample stamps every 1 ms and their arrival times, 0.1 to 0.9 ms later (DDS latency)."""
    stamps = np.arange(int(round(duration_s * 1e3)) + 1) * 1e-3
    return stamps, stamps + np.random.default_rng(seed).uniform(0.1e-3, 0.9e-3, stamps.size)


def _run_timer_mode(model, signal, stamps, arrivals, tick_phase_s=0.37e-3, after_s=0.0):
    """The node's timer mode on simulated time: ticks every 1 ms, samples delivered as they arrive.

    Returns the airspring and the bellow temperature after every tick.
    """
    airspring = RealTimeModel(model, 1e-3)
    airspring.set_input(0.0, *signal(0.0))
    temperatures, k = [], 1
    for tick in np.arange(1, int(round((stamps[-1] + after_s) * 1e3)) + 1) * 1e-3 + tick_phase_s:
        while k < stamps.size and arrivals[k] <= tick:
            assert airspring.set_input(stamps[k], *signal(stamps[k])) is None
            k += 1
        airspring.advance_to(tick)
        temperatures.append(airspring.outputs()['bellow_temperature_K'])
    return airspring, np.array(temperatures)


def test_timer_mode_heats_the_air_as_lockstep_does_over_a_long_run():
    # The paper's 10 Hz, 20 mm test for 20 s with the default wall exchange:
    # the air settles some 50 K above the wall. A timer mode whose input
    # reconstruction let the volume move without its p dV work settled 29 K
    # hotter than lockstep; the continuous second-order hold stays within 1 K.
    model = load_model(model='fanno_differential', overrides={
        'bellow.heat_transfer_coefficient_W_m2K': DEFAULT_BELLOW_HEAT_TRANSFER_COEFFICIENT,
        'tank.heat_transfer_coefficient_W_m2K': DEFAULT_TANK_HEAT_TRANSFER_COEFFICIENT})
    signal = Sine(0.02, 10.0)
    stamps, arrivals = _arrivals(20.0)
    timer, timer_temperatures = _run_timer_mode(model, signal, stamps, arrivals)
    lockstep = RealTimeModel(model, 1e-3)
    lockstep_temperatures = []
    for t in stamps:
        assert lockstep.lockstep(float(t), *signal(float(t))) is None
        lockstep_temperatures.append(lockstep.outputs()['bellow_temperature_K'])
    settled_lockstep = np.mean(lockstep_temperatures[-1000:])    # the last second
    settled_timer = np.mean(timer_temperatures[-1000:])
    assert settled_lockstep - 293.0 > 30.0
    assert abs(settled_timer - settled_lockstep) < 1.0
    assert timer.failed_steps == 0 and not timer.rejected


def test_a_stopped_excitation_is_held_inside_the_stroke():
    # 20 mm at 10 Hz stopped at a zero crossing (1.26 m/s): extrapolated for
    # the hold horizon, then held; never past the bellow's stroke.
    model = load_model(model='fanno_differential', overrides={'bellow.crushing_max_m': 0.021})
    signal = Sine(0.02, 10.0)
    stamps, arrivals = _arrivals(0.5)             # ends at a zero crossing, rising
    airspring, temperatures = _run_timer_mode(model, signal, stamps, arrivals, after_s=2.0)
    z, z_dot = airspring.motion()
    assert airspring.holding
    assert z == pytest.approx(0.021) and z_dot == 0.0      # clamped to the stroke, at rest
    outputs, problem = airspring.checked_outputs()
    assert problem is None and np.all(np.isfinite(temperatures))
    assert outputs['bellow_pressure_Pa'] > 4e5


@pytest.mark.parametrize('sample, reason', [
    ((1.0, math.nan, 0.0), 'invalid'), ((1.0, 0.0, math.inf), 'invalid'),
    ((1.0, 0.2, 0.0), 'invalid'), ((math.nan, 0.0, 0.0), 'invalid'),
    ((0.4, 0.0, 0.0), 'stale'), ((1e6, 0.0, 0.0), 'too far ahead')])
def test_bad_samples_are_refused_and_the_state_kept(sample, reason):
    for lockstep in (True, False):
        airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
        feed = airspring.lockstep if lockstep else airspring.set_input
        assert feed(0.5, 0.01, 0.0) is None
        state, t = airspring.stepper.x.copy(), airspring.t
        refusal = feed(*sample)
        assert refusal is not None and airspring.rejected == {reason: 1}
        assert airspring.last_problem == refusal
        assert np.array_equal(airspring.stepper.x, state) and airspring.t == t
        # Alive afterwards: the next good sample is used.
        assert feed(0.51, 0.012, 0.0) is None
        airspring.advance_to(0.51)
        assert airspring.checked_outputs()[1] is None


def test_refusals_name_the_value_and_the_accepted_range():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    assert airspring.lockstep(0.0, 0.0, 0.0) is None
    assert airspring.lockstep(0.001, 0.2, 0.0) == (
        'sample at 0.001000 s: crushing 0.2 m: outside the range [-0.0892308, 0.0803077] m '
        'where the fanno_differential model is valid')
    assert 'beyond max_sample_gap_s = 1 s' in airspring.lockstep(2.0, 0.0, 0.0)


def test_a_repeated_lockstep_stamp_is_answered_unchanged():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    signal = Sine(0.02, 10.0)
    for t in (0.0, 0.001, 0.002):
        airspring.lockstep(t, *signal(t))
    before = airspring.outputs()
    assert airspring.lockstep(0.002, 0.015, 0.3) is None
    assert airspring.outputs() == before and airspring.t == 0.002
    # And the steps after it are those of a model that never had the repeat, bit for bit.
    twin = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    for t in (0.0, 0.0, 0.001, 0.002, 0.003, 0.004):
        twin.lockstep(t, *signal(t))
    for t in (0.003, 0.004):
        airspring.lockstep(t, *signal(t))
    assert airspring.outputs() == twin.outputs() and airspring.samples == twin.samples == 5


def test_a_repeated_stamp_in_timer_mode_is_ignored_and_counted_not_refused():
    airspring, twin = (RealTimeModel(load_model(), 1e-3) for _ in range(2))
    for model in (airspring, twin):
        assert model.set_input(0.0, 0.0, 0.0) is None
        assert model.set_input(0.001, 0.001, 1.0) is None
    assert airspring.set_input(0.001, 0.005, 3.0) is None       # sent again: the first stands
    assert (airspring.samples, airspring.repeated, sum(airspring.rejected.values())) == (2, 1, 0)
    for model in (airspring, twin):
        model.advance_to(0.005, lambda: None)
    assert airspring.outputs() == twin.outputs()


def _recorded_positions(airspring) -> list:
    """The crushing at the end of every step the airspring takes from now on."""
    positions = []
    original_step = airspring._step

    def recording_step(h, begin, end):
        positions.append(end[0])
        original_step(h, begin, end)
    airspring._step = recording_step
    return positions


def test_a_hole_in_lockstep_samples_is_interpolated_without_overshoot():
    # 10 Hz samples of the paper's 20 mm sine, then 0.3 s missing: the
    # Hermite of the recorded rates would swing far past both samples (to
    # 94 mm, past the bellow's end); the monotone interpolation stays between.
    airspring = RealTimeModel(load_model(model='incompressible_algebraic'), 1e-3)
    signal = Sine(0.02, 10.0, phase_rad=1.0)
    for t in (0.0, 0.1, 0.2):
        airspring.lockstep(t, *signal(t))
    positions = _recorded_positions(airspring)
    airspring.lockstep(0.5, *signal(0.5))
    low, high = sorted((signal(0.2)[0], signal(0.5)[0]))
    assert len(positions) == 300
    assert all(low - 1e-12 <= z <= high + 1e-12 for z in positions)
    assert airspring.checked_outputs()[1] is None


def test_regular_lockstep_samples_keep_their_recorded_rates():
    # 50 Hz samples: each interval is the sampling's rhythm, not a hole, and
    # the Hermite of the recorded rates follows the sine between them.
    airspring = RealTimeModel(load_model(model='incompressible_algebraic'), 1e-3)
    signal = Sine(0.02, 10.0)
    for t in (0.0, 0.02, 0.04):
        airspring.lockstep(t, *signal(t))
    positions = _recorded_positions(airspring)
    airspring.lockstep(0.06, *signal(0.06))
    exact = [signal(0.04 + k * 1e-3)[0] for k in range(1, 21)]
    assert np.max(np.abs(np.array(positions) - exact)) < 2e-4     # 1 % of the amplitude


def test_a_stray_stamp_is_refused_but_a_new_timeline_is_followed():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    for t in (0.0, 0.001, 0.002):
        assert airspring.lockstep(t, 0.0, 0.0) is None
    assert airspring.lockstep(5000.0, 0.0, 0.0) is not None          # one stray stamp
    assert airspring.lockstep(0.003, 0.001, 0.0) is None             # the old timeline goes on
    # A co-simulation restarted its clock at 0: three samples in a row on it.
    assert airspring.lockstep(0.0, 0.0, 0.0) is not None
    assert airspring.lockstep(0.001, 0.0, 0.0) is not None
    assert airspring.lockstep(0.002, 0.0, 0.0) is None
    assert airspring.resynchronised == 1 and airspring.t == 0.002
    assert 'restarted at rest at 0.002000 s' in airspring.last_problem
    assert airspring.rejected == {'too far ahead': 1, 'stale': 2}
    assert airspring.lockstep(0.003, 0.001, 0.0) is None


def test_a_clock_jump_restarts_the_timer_mode_instead_of_integrating_it():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    airspring.advance_to(0.01)
    steps = airspring.steps
    assert airspring.advance_to(1e6) == 0          # not 1e9 steps in one tick
    assert airspring.t == 1e6 and airspring.resynchronised == 1
    assert airspring.steps == steps                # the counters run on
    assert airspring.advance_to(10.0) == 0         # and back
    assert airspring.t == 10.0 and airspring.resynchronised == 2


def test_the_first_sample_after_a_rest_start_has_no_acceleration():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    airspring.advance_to(0.001)                    # started at rest by the timer
    airspring.set_input(0.001, 0.0, 1.26)          # a zero crossing at 1.26 m/s
    assert airspring.prediction(0.011) == pytest.approx((0.0126, 1.26))


def test_a_failed_step_keeps_the_state_and_the_time_moves_on():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    airspring.lockstep(0.0, 0.0, 0.0)
    state = airspring.stepper.x.copy()

    def failing(*args):
        raise StepError('fanno_differential: the step failed')
    airspring.stepper.advance = failing
    assert airspring.lockstep(0.003, 0.001, 0.0) is None
    assert airspring.failed_steps == 3 and airspring.t == 0.003
    assert np.array_equal(airspring.stepper.x, state)
    assert airspring.last_problem == 'fanno_differential: the step failed'


def test_restart_puts_the_model_at_rest_at_the_given_position():
    airspring = RealTimeModel(load_model(model='fanno_algebraic'), 1e-3)
    airspring.restart(5.0, 0.01, 0.0)
    out = airspring.outputs()
    assert airspring.t == 5.0
    assert out['bellow_pressure_Pa'] == pytest.approx(4e5)


def test_a_new_model_keeps_the_time_the_place_and_the_counters():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    signal = Sine(0.02, 10.0)
    for k in range(10):
        airspring.lockstep(k * 1e-3, *signal(k * 1e-3))
    airspring.lockstep(-1.0, 0.0, 0.0)                 # one refusal
    steps, inputs = airspring.steps, airspring.inputs
    airspring.use_model(load_model(model='fanno_algebraic'))
    assert airspring.model.name == 'fanno_algebraic'
    assert airspring.t == 9 * 1e-3 and np.array_equal(airspring.inputs, inputs)
    assert airspring.steps == steps and airspring.rejected == {'stale': 1}
    assert airspring.samples == 10


def test_samples_lost_on_the_way_are_counted_from_the_gaps_in_the_stamps():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    stamps = [k * 1e-3 for k in range(10) if k not in (5, 6)]      # two lost
    for t in stamps:
        assert airspring.lockstep(t, 0.0, 0.0) is None
    assert airspring.gaps.missing == 2
    assert '2 samples missing before the one at 0.007000 s' in airspring.gaps.last_gap
    # A refused sample arrived: no gap after it. A repeated stamp is no interval.
    assert airspring.lockstep(0.010, 1.0, 0.0) is not None          # past the stroke
    assert airspring.lockstep(0.011, 0.0, 0.0) is None
    assert airspring.lockstep(0.011, 0.0, 0.0) is None
    assert airspring.gaps.missing == 2
    # A new timeline (a restarted co-simulation) is no gap either, forwards or back.
    for t in (0.0, 0.001, 0.002, 100.0, 100.001, 100.002):
        airspring.lockstep(t, 0.0, 0.0)
    assert airspring.resynchronised == 2 and airspring.gaps.missing == 2


def test_a_new_timeline_sent_sample_by_sample_twice_restarts_the_model():
    """A restarted co-simulation's sender that sends each refused sample again (its first,
    until answered) still restarts the model: a repeat is no second sample of a timeline."""
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    for t in (0.0, 0.001, 0.002):
        assert airspring.lockstep(t, 0.0, 0.0) is None
    refusals = [airspring.lockstep(t, 0.0, 0.0) for t in (50.0, 50.0, 50.001, 50.001, 50.002)]
    assert all(refusals[:4]) and refusals[4] is None
    assert airspring.resynchronised == 1 and airspring.t == 50.002


def test_timer_mode_counts_lost_samples_too():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    for k in (0, 1, 2, 3, 4, 8, 9):
        assert airspring.set_input(k * 1e-3, 0.0, 0.0) is None
    assert airspring.gaps.missing == 3


def test_a_crushing_rate_faster_than_any_bellow_is_refused():
    airspring = RealTimeModel(load_model(model='fanno_differential'), 1e-3)
    assert airspring.lockstep(0.0, 0.0, 0.0) is None
    refusal = airspring.lockstep(0.001, 0.0, 1e9)
    assert 'crushing rate 1e+09 m/s: beyond 50 m/s' in refusal
    assert airspring.rejected == {'invalid': 1} and airspring.t == 0.0
    assert airspring.lockstep(0.001, 0.0, 1.26) is None        # the paper's 10 Hz test
