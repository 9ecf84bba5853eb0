"""The node's integration logic without ROS: timer mode, lockstep, holds and overruns."""
import numpy as np
import pytest

from pneumatic_suspension.config import load_model
from pneumatic_suspension.excitation import Sine
from pneumatic_suspension.realtime import RealTimeAirspring
from pneumatic_suspension.simulation import simulate


def test_late_ticks_lose_no_simulated_time_and_count_as_overruns():
    airspring = RealTimeAirspring(load_model(model='fanno_differential'), 1e-3)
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
    airspring = RealTimeAirspring(model, 1e-3)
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
        airspring = RealTimeAirspring(load_model(model='incompressible_algebraic'), 1e-3)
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


def test_hold_extrapolates_by_the_rate_then_holds():
    airspring = RealTimeAirspring(load_model(model='fanno_differential'), 1e-3,
                                  hold_horizon_s=0.05)
    airspring.set_input(1.0, 0.01, 0.1)
    assert airspring.motion(1.02) == pytest.approx((0.012, 0.1))
    assert airspring.motion(2.0) == pytest.approx((0.015, 0.0))


def test_restart_puts_the_model_at_rest_at_the_given_position():
    airspring = RealTimeAirspring(load_model(model='fanno_algebraic'), 1e-3)
    airspring.restart(5.0, 0.01, 0.0)
    out = airspring.outputs()
    assert airspring.t == 5.0
    assert out['bellow_pressure_Pa'] == pytest.approx(4e5)
