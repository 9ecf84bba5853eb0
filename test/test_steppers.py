"""The fixed-step stepper against the solve_ivp reference, its order, and its behaviour at rest."""
import math

import numpy as np
import pytest

from pneumatic_suspension.configuration import MODEL_NAMES, build_model, load_model, validate
from pneumatic_suspension.realtime.excitation import Sine
from pneumatic_suspension.physics._jit import kernel
from pneumatic_suspension.physics.model import Model
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS
from pneumatic_suspension.physics.numerics.steppers import (FixedStepStepper, StepError, hold,
                                                            interpolate_inputs)
from pneumatic_suspension.studies.simulation import simulate

PRESSURES = ('bellow_pressure_Pa', 'tank_pressure_Pa')


def _errors(name, frequency, cycles=3, step=1e-3):
    """Stepper vs reference, last cycle: (pressure error, peak flow error).

    The pressure error is the largest difference over the reference's
    peak-to-peak swing (over the absolute pressure, 0.5 % would be several
    % of the dynamic part).
    """
    signal = Sine(0.02, frequency)
    duration = cycles * signal.period_s
    model = load_model(model=name)
    fixed = simulate(model, signal, duration, step)
    reference = simulate(model, signal, duration, step, method='reference')
    mask = fixed.last_cycle(signal.period_s)
    pressure_error = max(
        np.max(np.abs(fixed.outputs[k][mask] - reference.outputs[k][mask]))
        / np.ptp(reference.outputs[k][mask]) for k in PRESSURES)
    flow_f = np.max(np.abs(fixed.outputs['pipe_mass_flow_kg_s'][mask]))
    flow_r = np.max(np.abs(reference.outputs['pipe_mass_flow_kg_s'][mask]))
    return pressure_error, abs(flow_f - flow_r) / flow_r


#: The step each model needs for the target at 10 Hz: 1 ms, but the incompressible
#: algebraic pipe, whose tank pressure is 0.52 % of its swing off at 1 ms (0.05 % at 0.5 ms).
STEP_AT_10_HZ = {name: 5e-4 if name == 'incompressible_algebraic' else 1e-3
                 for name in MODEL_NAMES}


@pytest.mark.parametrize('name', MODEL_NAMES)
def test_stepper_meets_the_accuracy_target_on_the_papers_10_hz_case(name):
    pressure_error, peak_flow_error = _errors(name, 10.0, step=STEP_AT_10_HZ[name])
    assert pressure_error < 0.005
    assert peak_flow_error < 0.02


@pytest.mark.parametrize('name', list(PIPE_MODELS))
def test_stepper_meets_the_accuracy_target_at_1_hz(name):
    pressure_error, peak_flow_error = _errors(name, 1.0, cycles=2)
    assert pressure_error < 0.005
    assert peak_flow_error < 0.02


@kernel
def _stiff_scalar_rhs(t, x, inputs, parameters):
    derivative = np.empty(1)
    derivative[0] = -parameters[0][0] * (x[0] - math.cos(t)) - math.sin(t)
    return derivative


@kernel
def _oscillator_rhs(t, x, inputs, parameters):
    derivative = np.empty(2)
    derivative[0] = x[1]
    derivative[1] = -x[0]
    return derivative


class _StiffScalar(Model):
    """``y' = -k (y - cos t) - sin t``: solution ``cos t`` for any stiffness k."""

    name = 'stiff_scalar'
    state_names = ('y',)
    kernel = staticmethod(_stiff_scalar_rhs)
    input_size = 0

    def __init__(self, k):
        self.parameters = (np.array([k]),)

    def initial_state(self, inputs=(0.0, 0.0)):
        return [1.0]

    def outputs(self, t, x, inputs):
        return {'y': x[0]}


class _Oscillator(_StiffScalar):
    """``y'' = -y``: solution ``cos t``."""

    name = 'oscillator'
    state_names = ('y', 'v')
    stiff = False
    kernel = staticmethod(_oscillator_rhs)

    def __init__(self):
        self.parameters = (np.zeros(1),)

    def initial_state(self, inputs=(0.0, 0.0)):
        return [1.0, 0.0]


def _final_error(model, method, step, t_end=0.5):
    stepper = FixedStepStepper(model, method=method)
    for _ in range(int(round(t_end / step))):
        stepper.advance(step, ())
    return abs(stepper.x[0] - math.cos(stepper.t))


@pytest.mark.parametrize('model, method, order', [
    (_Oscillator(), 'rk4', 4), (_StiffScalar(10.0), 'ros2', 2), (_Oscillator(), 'ros2', 2)])
def test_methods_converge_at_their_order(model, method, order):
    coarse, fine = _final_error(model, method, 0.005), _final_error(model, method, 0.0025)
    assert math.log2(coarse / fine) == pytest.approx(order, abs=0.3)


def test_ros2_is_stable_and_second_order_far_beyond_the_explicit_limit():
    # k h = 1e4: RK4 blows up; ROS2 (L-stable, with f_t) follows the slow
    # solution at second order, without the order reduction of stiff forcing.
    stiff = _StiffScalar(1e7)
    assert math.log2(_final_error(stiff, 'ros2', 2e-3) / _final_error(stiff, 'ros2', 1e-3)) \
        == pytest.approx(2.0, abs=0.2)
    assert _final_error(stiff, 'ros2', 1e-3) < 1e-4
    with pytest.raises(StepError, match='stiff_scalar: the step of 0.001 s from t = '):
        _final_error(stiff, 'rk4', 1e-3)     # blows up: refused, even in substeps


@pytest.mark.parametrize('name', ['incompressible_algebraic', 'fanno_algebraic'])
def test_algebraic_models_come_to_rest_without_chatter(name, table1_raw):
    """A held bellow with 100 Pa over the tank: the pressure difference decays to zero.

    Its magnitude falls at every step (no chatter), it changes sign at most
    once (an overshoot of the nonlinear step, below 1 % of the start), and it
    reaches zero (no stall).
    """
    model = build_model(validate(table1_raw, {'model': name}))
    x = model.initial_state()
    x[0] *= 1.0 + 100.0 / 4e5          # 100 Pa more in the bellow
    stepper = FixedStepStepper(model, x)
    differences = []
    for _ in range(1000):
        out = model.outputs(0.0, stepper.advance(1e-3, (0.0, 0.0)), (0.0, 0.0))
        differences.append(out['bellow_pressure_Pa'] - out['tank_pressure_Pa'])
    magnitudes = [abs(d) for d in differences]
    settled = [m for m in magnitudes if m > 1e-9]
    assert all(b < a for a, b in zip(settled, settled[1:]))
    # Below 1e-9 Pa the difference of two pressures of 4 bar is a few of their last bits
    # (5.8e-11 Pa each): it has no sign.
    signed = [d for d in differences if abs(d) > 1e-9]
    sign_changes = sum(1 for a, b in zip(signed, signed[1:]) if a * b < 0)
    assert sign_changes <= 1
    assert -min(differences) < 1.0                       # overshoot below 1 % of 100 Pa
    assert magnitudes[-1] < 1e-6                         # equilibrium reached


def test_cubic_hermite_inputs_reproduce_a_cubic_motion():
    def motion(t):
        return (1 + 2 * t - 3 * t ** 2 + 0.5 * t ** 3, 2 - 6 * t + 1.5 * t ** 2)
    dt = 0.3
    for tau in (0.0, 0.1, 0.2, 0.3):
        z, z_dot = interpolate_inputs(np.array(motion(0.0)), np.array(motion(dt)), dt, tau)
        assert (z, z_dot) == pytest.approx(motion(tau), rel=1e-12)


def test_first_order_hold_without_the_next_inputs():
    start = np.array([0.01, 0.5, -0.02, 0.0])
    end = hold(start, 1e-3)
    assert interpolate_inputs(start, end, 1e-3, 0.5e-3) == pytest.approx([0.01025, 0.5, -0.02, 0])


def test_stepper_rejects_inputs_of_the_wrong_size():
    stepper = FixedStepStepper(load_model(model='fanno_algebraic'))
    with pytest.raises(ValueError, match='takes 2 inputs'):
        stepper.advance(1e-3, (0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match='takes 2 inputs'):
        stepper.advance(1e-3, (0.0, 0.0), (0.0,))


def test_stepper_rejects_bad_steps_and_methods():
    model = load_model(model='fanno_differential')
    with pytest.raises(ValueError, match='method'):
        FixedStepStepper(model, method='euler')
    stepper = FixedStepStepper(model)
    for bad in (0.0, -1e-3, math.nan):
        with pytest.raises(ValueError, match='must be > 0'):
            stepper.step(bad, 0.0, 0.0)
    assert stepper.steps == 0 and stepper.t == 0.0


def test_auto_method_follows_stiffness():
    assert FixedStepStepper(load_model(model='fanno_algebraic')).method == 'ros2'
    assert FixedStepStepper(_Oscillator()).method == 'rk4'


@pytest.mark.parametrize('name', ['incompressible_differential', 'fanno_differential',
                                  'oscillating_air_mass'])
def test_short_pipes_make_the_differential_models_stiff(name, table1_raw):
    # A 6 cm, 8 mm pipe: the air column's damping rate exceeds 1e4 1/s, past
    # what RK4 can step at 1 ms; ROS2 stays on the reference.
    model = build_model(validate(table1_raw, {'model': name, 'pipe.length_m': 0.0625,
                                              'pipe.diameter_m': 0.0078125,
                                              'bellow.volume_m3': 0.015625}))
    signal = Sine(0.03, 1.0)
    ros2 = simulate(model, signal, 1.0, 1e-3, method='ros2')
    reference = simulate(model, signal, 1.0, 1e-3, method='reference')
    p_ros2 = ros2.outputs['bellow_pressure_Pa']
    p_reference = reference.outputs['bellow_pressure_Pa']
    assert np.max(np.abs(p_ros2 - p_reference)) < 0.005 * np.ptp(p_reference)
    if name == 'incompressible_differential':
        stepper = FixedStepStepper(model, model.initial_state(signal(0.0)), method='rk4')
        with pytest.raises((ArithmeticError, ValueError)):
            for k in range(1000):
                model.check_state(stepper.advance(1e-3, signal(k * 1e-3),
                                                  signal((k + 1) * 1e-3)))


_STEP_IN_A_FRESH_PROCESS = '''
import json
from pneumatic_suspension.configuration import load_model
from pneumatic_suspension.physics.numerics.steppers import (FixedStepStepper, compiled_methods,
                                                   compiled_w_size, step_layout)
model = load_model(model='equivalent_mechanical')
stepper = FixedStepStepper(model)
x = [float(v) for v in stepper.step(1e-3, 0.01, 0.1)]
size = compiled_w_size(step_layout(model, stepper.jacobian)[1])
stats = compiled_methods(model.kernel, model.kernel_into, model.jacobian_into,
                         size)['ros2'].stats
print(json.dumps({'hits': sum(stats.cache_hits.values()),
                  'misses': sum(stats.cache_misses.values()), 'x': x}))
'''


def test_a_second_process_loads_the_compiled_step_from_the_disk_cache(tmp_path):
    import json
    import os
    import subprocess
    import sys
    env = {**os.environ, 'XDG_CACHE_HOME': str(tmp_path)}
    env.pop('NUMBA_CACHE_DIR', None)

    def run():
        done = subprocess.run([sys.executable, '-c', _STEP_IN_A_FRESH_PROCESS], env=env,
                              capture_output=True, text=True, check=True)
        return json.loads(done.stdout.splitlines()[-1])
    first, second = run(), run()
    assert (first['hits'], first['misses']) == (0, 1)            # compiled, and cached
    assert (second['hits'], second['misses']) == (1, 0)          # loaded
    assert second['x'] == first['x']
    assert len(list((tmp_path / 'pneumatic_suspension').glob('compiled_*.py'))) == 1


def test_a_kernel_made_at_run_time_is_stepped_too_compiled_for_its_process_only():
    from numba import njit
    from pneumatic_suspension.physics._jit import kernel_name

    @njit
    def decay(t, x, inputs, parameters):
        return -parameters[0][0] * (x - math.cos(t)) - math.sin(t)

    class Decay(_StiffScalar):
        kernel = staticmethod(decay)
    assert kernel_name(decay) is None                          # not importable by name
    assert kernel_name(_stiff_scalar_rhs) == f'{__name__}._stiff_scalar_rhs'
    assert _final_error(Decay(10.0), 'ros2', 1e-3) == _final_error(_StiffScalar(10.0), 'ros2',
                                                                  1e-3)


@pytest.mark.parametrize('case, jacobian', [
    ('table_1', 'model'), ('table_1', 'dense'), ('car', 'model'), ('car', 'sparse'),
    ('train', 'model'), ('equivalent_mechanical', 'sparse')])
def test_a_step_keeps_to_its_work_arrays(case, jacobian, two_car_train):
    """The compiled step checks no bounds: what it writes stays inside the sizes
    ``ros2_work_sizes`` gives (a guard past them keeps its values), and its step is the
    stepper's."""
    from pneumatic_suspension.configuration import load_circuit
    from pneumatic_suspension.configuration import find_config_file
    from pneumatic_suspension.physics.numerics.steppers import (compiled_methods,
                                                                compiled_w_size,
                                                                jacobian_pattern,
                                                                ros2_work_sizes, step_layout)
    model = {'table_1': lambda: load_model(model='fanno_differential'),
             'car': lambda: load_circuit(find_config_file('car.yaml')).circuit,
             'train': two_car_train,
             'equivalent_mechanical': lambda: load_model(model='equivalent_mechanical')}[case]()
    inputs = np.tile([0.004, 0.05], model.input_size // 2)
    x = np.array(model.initial_state(inputs))
    pattern, colours = jacobian_pattern(model, jacobian)
    order, starts, columns = step_layout(model, jacobian)
    assert (len(starts) > 2) == (case == 'train')          # the train's W by blocks
    # The step the stepper compiles: for W's size where W is whole (the others).
    w_size = compiled_w_size(starts)
    assert (w_size == 0) == (case == 'train')
    step = compiled_methods(model.kernel, model.kernel_into,
                            model.jacobian_into if jacobian == 'model' else None,
                            w_size)['ros2']
    float_size, integer_size = ros2_work_sizes(model, jacobian, starts)
    guard = 256
    floats = np.full(float_size + guard, 1.2345e300)
    integers = np.full(integer_size + guard, -987654321, dtype=np.int64)
    out = np.empty_like(x)
    assert step(0.0, x, inputs, inputs, 1e-3, model.parameters, model.positive_states, colours,
                pattern, order, starts, columns, floats, integers, out)
    assert np.all(floats[float_size:] == 1.2345e300)
    assert np.all(integers[integer_size:] == -987654321)
    stepper = FixedStepStepper(model, x, jacobian=jacobian)
    np.testing.assert_array_equal(out, stepper.advance(1e-3, inputs, inputs))


def test_an_initial_state_of_another_size_is_refused_in_a_sentence():
    model = load_model(model='fanno_differential')
    with pytest.raises(ValueError, match='initial state of shape \\(4,\\), expected 5 values'):
        FixedStepStepper(model, [0.05, 293.0, 0.1, 293.0])


def test_cached_modules_unused_for_a_month_are_removed_with_their_caches(tmp_path,
                                                                         monkeypatch):
    import os
    from pathlib import Path
    import time
    from pneumatic_suspension.physics import _jit
    monkeypatch.setenv('NUMBA_CACHE_DIR', str(tmp_path))
    monkeypatch.setattr(_jit, '_PRUNED', set())
    directory = tmp_path / 'pneumatic_suspension'
    (directory / '__pycache__').mkdir(parents=True)
    now = time.time()
    files = {}
    for stem, days in (('compiled_old', _jit.UNUSED_DAYS + 10), ('compiled_recent', 10)):
        files[stem] = [directory / f'{stem}.py',
                       directory / '__pycache__' / f'{stem}.step-87.py311.nbi',
                       directory / '__pycache__' / f'{stem}.step-87.py311.1.nbc',
                       directory / '__pycache__' / f'{stem}.cpython-311.pyc']
        for path in files[stem]:
            path.write_text('')
            os.utime(path, (now - days * 86400, now - days * 86400))
    module = _jit.cached_module('ANSWER = 42\n', 'a test')
    assert module.ANSWER == 42
    assert not any(path.exists() for path in files['compiled_old'])
    assert all(path.exists() for path in files['compiled_recent'])
    # A module used again is marked used (its time is its last use), so it stays.
    written = directory / Path(module.__file__).name
    os.utime(written, (now - 100 * 86400, now - 100 * 86400))
    _jit.cached_module('ANSWER = 42\n', 'a test')
    assert written.stat().st_mtime > now - 60
