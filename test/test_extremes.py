"""Extreme but valid inputs: no NaN, no negative mass or temperature, mass conserved."""
import math

from hypothesis import HealthCheck, given, settings, strategies as st

from pneumatic_suspension.configuration import build_model, read_config, validate
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper

TABLE1 = read_config()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(model=st.sampled_from(list(PIPE_MODELS) + ['oscillating_air_mass']),
       amplitude=st.floats(0.0, 0.05), frequency=st.floats(0.2, 20.0),
       length=st.floats(0.1, 20.0), diameter=st.floats(0.006, 0.03),
       bellow_volume=st.floats(8e-3, 60e-3), tank_volume=st.floats(3e-3, 100e-3),
       pressure=st.floats(1.5e5, 10e5), heat=st.sampled_from([0.0, 10.0, 100.0]))
def test_the_real_time_step_stays_physical(model, amplitude, frequency, length, diameter,
                                           bellow_volume, tank_volume, pressure, heat):
    config = validate(TABLE1, {
        'model': model, 'pipe.length_m': length, 'pipe.diameter_m': diameter,
        'bellow.volume_m3': bellow_volume, 'tank.volume_m3': tank_volume,
        'initial_pressure_Pa': pressure, 'bellow.heat_transfer_coefficient_W_m2K': heat,
        'tank.heat_transfer_coefficient_W_m2K': heat})
    model = build_model(config)
    signal = Sine(amplitude, frequency)
    stepper = FixedStepStepper(model, model.initial_state(signal(0.0)))
    steps = int(min(2.0 / frequency, 1.0) / 1e-3)
    total = None
    for k in range(steps):
        x = stepper.advance(1e-3, signal(k * 1e-3), signal((k + 1) * 1e-3))
        assert all(math.isfinite(v) for v in x), x
        model.check_state(x)
        out = model.outputs(stepper.t, x, signal(stepper.t))
        assert out['bellow_pressure_Pa'] > 0.0 and out['tank_pressure_Pa'] > 0.0
        if model.name in PIPE_MODELS:
            mass = x[0] + x[2]
            total = total or mass
            assert abs(mass / total - 1) < 1e-12
