"""Table 1's airspring in vector lanes (physics/numerics/lanes.py): the scalar kernels' and steps'
numbers, many instances at once."""
import numpy as np

from pneumatic_suspension.configuration import find_config_file, load_circuit, load_model
from pneumatic_suspension.physics.numerics import lanes
from pneumatic_suspension.physics.numerics.batch import BatchStepper, _stacked
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper, interpolate_inputs

LANES = 24


def _airsprings(count=LANES):
    """Table 1 airsprings of other pipes (short to long: laminar to choked) and tanks."""
    return [load_model(model='fanno_differential',
                       overrides={'pipe.length_m': 0.3 + 3.0 * k / count,
                                  'tank.volume_m3': 0.01 + 0.002 * k}) for k in range(count)]


def _states_and_inputs(models, rng):
    """States about rest: the bellow from a third below the tank's pressure to a third
    above it (flows either way, laminar near equality, choked far from it), flows of
    either sign, crushings and their rates either way."""
    x = np.array([m.initial_state((0.0, 0.0)) for m in models]).T.copy()
    x[0] *= np.linspace(0.67, 1.33, len(models))
    x[0, :3] = x[2, :3] * (x[0, :3] / x[2, :3]).mean() * (1.0 + np.array([0.0, 1e-7, -1e-7]))
    x[1] *= 1.0 + 0.03 * rng.standard_normal(len(models))
    x[4] = 0.05 * rng.standard_normal(len(models))
    inputs = np.array([0.02 * rng.standard_normal(len(models)),
                       0.2 * rng.standard_normal(len(models))])
    return x, inputs


def test_only_table_1_s_airspring_takes_the_lanes():
    assert lanes.fits_lanes(load_model(model='fanno_differential'))
    for other in (load_model(model='fanno_algebraic'),
                  load_model(model='incompressible_differential'),
                  load_model(model='equivalent_mechanical'),
                  load_circuit(find_config_file('car.yaml')).circuit):
        assert not lanes.fits_lanes(other)
    assert BatchStepper(_airsprings(3)).lanes
    assert not BatchStepper([load_model(model='fanno_algebraic')] * 2).lanes


def _kernels(model, x, inputs):
    """The model's own right-hand side and Jacobian at ``x``, ``inputs`` (its scalar
    kernels, those the single stepper calls)."""
    rate, partials = np.empty(5), np.empty((5, 5))
    model.kernel_into(0.0, x.copy(), inputs.copy(), model.parameters,
                      np.empty(model.scratch_size), rate)
    floats, integers = model.jacobian_work(5)
    model.jacobian_into(0.0, x.copy(), inputs.copy(), model.parameters, np.arange(5), partials,
                        np.empty(floats), np.empty(integers, dtype=np.int64))
    return rate, partials


def test_the_lanes_right_hand_side_and_jacobian_are_the_scalar_kernels():
    models = _airsprings()
    values, knots, coefficients = lanes.lane_parameters(_stacked(models))
    work, out, at_start = np.empty((lanes.WORK_ROWS, LANES)), np.empty((5, LANES)), np.empty(
        (5, LANES))
    jacobian = np.zeros((5, 5, LANES))             # its structural zeros are not written
    rng = np.random.default_rng(11)
    for _ in range(4):
        x, inputs = _states_and_inputs(models, rng)
        intervals = np.zeros(LANES, dtype=np.int64)
        lanes.rhs_lanes(x, inputs, values, knots, coefficients, work, intervals, out)
        lanes._rates_and_jacobian(x, values, work, at_start, jacobian)   # at those pressures
        for lane, model in enumerate(models):
            rate, partials = _kernels(model, x[:, lane], inputs[:, lane])
            np.testing.assert_allclose(out[:, lane], rate, rtol=1e-14, atol=0.0)
            np.testing.assert_allclose(at_start[:, lane], rate, rtol=1e-14, atol=0.0)
            np.testing.assert_allclose(jacobian[:, :, lane], partials, rtol=1e-13,
                                       atol=1e-13 * np.abs(partials).max())


def _time_derivative_by_differences(model, x, inputs, inputs_next, h):
    """``df/dt`` at fixed ``x`` along the step's Hermite motion, by central differences of
    the model's own right-hand side 2 and 1 us apart, extrapolated (Richardson: their
    O(delta^2) errors cancel, ~1e-5 of row 4 here at these motions' accelerations)."""
    def rate_at(tau):
        return _kernels(model, x, interpolate_inputs(inputs, inputs_next, h, tau))[0]

    def central(delta):        # the motion is a cubic on [0, h], extended past 0 by itself
        return (rate_at(delta) - rate_at(-delta)) / (2.0 * delta)
    return (4.0 * central(1e-6) - central(2e-6)) / 3.0


def _lanes_time_derivative(models, x, inputs, inputs_next, h):
    """:func:`lanes._time_derivative` of every lane (states x lanes)."""
    values, knots, coefficients = lanes.lane_parameters(_stacked(models))
    count = len(models)
    work, f0 = np.empty((lanes.WORK_ROWS, count)), np.empty((5, count))
    jacobian, f_t = np.empty((5, 5, count)), np.empty((5, count))
    lanes.rhs_lanes(x, inputs, values, knots, coefficients, work, np.zeros(count, np.int64), f0)
    lanes._rates_and_jacobian(x, values, work, f0, jacobian)
    lanes._time_derivative(x, inputs, inputs_next, h, values, work, jacobian, f_t)
    return f_t


def test_the_lanes_time_derivative_is_the_right_hand_side_s():
    models = _airsprings()
    x, inputs = _states_and_inputs(models, np.random.default_rng(15))
    inputs_next = inputs + np.array([[2e-4], [0.05]])
    f_t = _lanes_time_derivative(models, x, inputs, inputs_next, 1e-3)
    for lane, model in enumerate(models):
        expected = _time_derivative_by_differences(model, x[:, lane], inputs[:, lane],
                                                   inputs_next[:, lane], 1e-3)
        # The masses' rates are the flow, the tank's temperature sees the state alone.
        assert np.all(f_t[[0, 2, 3], lane] == 0.0) and np.all(expected[[0, 2, 3]] == 0.0)
        assert np.abs(expected[[1, 4]]).min() > 0.0         # rates that do move
        np.testing.assert_allclose(f_t[[1, 4], lane], expected[[1, 4]], rtol=1e-8, atol=0.0)


def _ros2_step(model, x, inputs, inputs_next, h, f_t):
    """ROS2 (the step :mod:`._method_template` writes) in numpy: the model's Jacobian and
    the time derivative ``f_t`` given, W solved by LAPACK."""
    gamma = 1.0 + 1.0 / np.sqrt(2.0)
    f0, jacobian = _kernels(model, x, inputs)
    w = np.eye(5) - gamma * h * jacobian
    k1 = np.linalg.solve(w, f0 + gamma * h * f_t)
    f1, _ = _kernels(model, x + h * k1, inputs_next)
    k2 = np.linalg.solve(w, f1 - 2.0 * k1 - gamma * h * f_t)
    return x + h * (1.5 * k1 + 0.5 * k2)


def test_a_lane_step_is_ros2_s_step():
    """Every lane whose step the single stepper takes without substeps: ROS2's step to
    round-off (its f_t the lanes' exact one, tested above; W's LU without row exchanges),
    and the single stepper's to its f_t's difference (~1e-7 of it); the others are flagged,
    for the scalar step to take over."""
    models = _airsprings()
    values, knots, coefficients = lanes.lane_parameters(_stacked(models))
    work, out = np.empty((lanes.WORK_ROWS, LANES)), np.empty((5, LANES))
    good = np.empty(LANES, dtype=np.bool_)
    x, inputs = _states_and_inputs(models, np.random.default_rng(12))
    inputs_next = inputs + np.array([[2e-4], [0.01]])
    f_t = _lanes_time_derivative(models, x, inputs, inputs_next, 1e-3)
    lanes.step_lanes(0.0, x, inputs, inputs_next, 1e-3, values, knots, coefficients, work,
                     np.zeros(LANES, dtype=np.int64), out, good)
    compared = 0
    for lane, model in enumerate(models):
        single = FixedStepStepper(model, x[:, lane].copy())
        expected = single.advance(1e-3, inputs[:, lane].copy(), inputs_next[:, lane].copy())
        if single.substepped:
            assert not good[lane]
            continue
        assert good[lane]
        ros2 = _ros2_step(model, x[:, lane], inputs[:, lane], inputs_next[:, lane], 1e-3,
                          f_t[:, lane])
        np.testing.assert_allclose(out[:, lane], ros2, rtol=1e-13, atol=0.0)
        # The single stepper's f_t by a difference of 1e-7 h is ~1e-7 off (its truncation,
        # at these motions' accelerations), the flow after a step ~5e-9.
        np.testing.assert_allclose(out[:, lane], expected, rtol=2e-8, atol=0.0)
        compared += 1
    assert compared >= LANES - 4


def test_a_lane_whose_pivot_is_small_or_not_finite_goes_to_the_scalar_step():
    """W's LU without exchanges takes pivots of 1/2 at least, finite: lanes whose bellow's
    temperature row makes W's second pivot 1, 0.51, 0.49 or 0, or whose Eq. 17 row makes
    the last one NaN or infinite; the others factorised as before."""
    gamma_h = 1e-3
    pivots = np.array([1.0, 0.51, 0.49, 0.0, 1.0, 1.0])
    jacobian = np.zeros((5, 5, len(pivots)))
    jacobian[1, 1] = (1.0 - pivots) / gamma_h                   # W11 = 1 - gamma h J11
    jacobian[4, 4, 4:] = [np.nan, -np.inf]                      # W44 NaN, +inf
    good = np.ones(len(pivots), dtype=np.bool_)
    lanes._factor(jacobian, gamma_h, good)
    assert list(good) == [True, True, False, False, False, False]
    np.testing.assert_allclose(jacobian[1, 1, :2], 1.0 / pivots[:2])   # its reciprocals


def test_a_batch_in_lanes_is_its_instances_stepped_one_at_a_time():
    """A run of 70 instances (a block and a padded one) from states off rest, two of them
    with the tank at 20 times its pressure and the bellow at a twentieth of its air (their
    first step of 5 ms empties the bellow unless substepped): each instance's states, step
    by step, the single stepper's (to its f_t's difference), the two retried as it retries
    them."""
    models = _airsprings(70)
    x, _ = _states_and_inputs(models, np.random.default_rng(13))
    x[2, [5, 40]] *= 20.0
    x[0, [5, 40]] *= 0.05
    batch = BatchStepper(models, states=x.T)
    assert batch.lanes
    rng = np.random.default_rng(14)
    motion = np.cumsum(rng.normal(0.0, 2e-4, (31, 70, 2)), axis=0)
    motion[..., 1] = np.gradient(motion[..., 0], 5e-3, axis=0)
    history = batch.run(5e-3, motion)
    substepped, worst = [], []
    for i, model in enumerate(models):
        single = FixedStepStepper(model, x[:, i].copy())
        expected = np.array([single.advance(5e-3, motion[k, i], motion[k + 1, i]).copy()
                             for k in range(30)])
        # Each state to ~1e-8 of its range, the single stepper's f_t by a difference
        # (~1e-7 of it at these motions' accelerations).
        ranges = np.abs(expected).max(axis=0)
        worst.append((np.abs(history[:, i] - expected) / ranges).max())
        if single.substepped:
            substepped.append(i)
    assert substepped == [5, 40] and batch.substepped == 2
    assert max(worst) < 1e-7, max(worst)       # 2.4e-8 here
