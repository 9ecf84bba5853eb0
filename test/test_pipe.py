"""The regularised loss law and the incompressible and Fanno flow laws of a pipe."""
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pneumatic_suspension.physics.laws.fanno import solve_fanno
from pneumatic_suspension.physics.laws.gas import air_viscosity
from pneumatic_suspension.physics.components.pipe import (FannoPipeFlow,
                                                          IncompressiblePipeFlow, LossLaw,
                                                          PipeGeometry,
                                                          fanno_exit_mach_of_flow)
from pneumatic_suspension.physics.components.pipe_models import PIPE_MODELS

RHO, MU = 4.7558, air_viscosity(293.0)


def test_turbulent_branch_is_the_corrected_eq7(table1_pipe):
    law = LossLaw(table1_pipe, lumped_loss=1.0)
    dp = 2e4
    A = table1_pipe.area
    eq7 = math.sqrt(2 * RHO * A * A * dp / (0.03567 * 1.0 / 0.018 + 1.0))
    assert law.mass_flow(dp, RHO, MU) == pytest.approx(eq7, rel=1e-12)
    assert law.mass_flow(-dp, RHO, MU) == pytest.approx(-eq7, rel=1e-12)


def test_loss_law_is_continuous_at_the_transition_reynolds_number(table1_pipe):
    law = LossLaw(table1_pipe, lumped_loss=1.0)
    dp_t = law.transition_pressure_drop(RHO, MU)
    below = law.mass_flow(dp_t * (1 - 1e-12), RHO, MU)
    above = law.mass_flow(dp_t * (1 + 1e-12), RHO, MU)
    assert below == pytest.approx(above, rel=1e-9)
    # The transition happens where 64/Re = lambda.
    reynolds = 4 * above / (math.pi * table1_pipe.diameter_m * MU)
    assert reynolds == pytest.approx(table1_pipe.transition_reynolds, rel=1e-6)
    assert table1_pipe.transition_reynolds == pytest.approx(64 / 0.03567)


def test_regularised_law_has_a_finite_slope_at_rest(table1_pipe):
    law = LossLaw(table1_pipe, lumped_loss=1.0)
    slope = law.mass_flow(1e-9, RHO, MU) / 1e-9
    hagen_poiseuille = RHO * math.pi * table1_pipe.diameter_m ** 4 / (128 * MU * 1.0)
    assert slope == pytest.approx(hagen_poiseuille, rel=1e-6)
    assert law.mass_flow(0.0, RHO, MU) == 0.0


@settings(max_examples=200, deadline=None)
@given(q=st.floats(-2.0, 2.0), zeta=st.floats(0.0, 10.0))
def test_mass_flow_inverts_pressure_drop(q, zeta):
    law = LossLaw(PipeGeometry(1.0, 0.018, 0.03567), lumped_loss=zeta)
    dp = law.pressure_drop(q, RHO, MU)
    assert law.mass_flow(dp, RHO, MU) == pytest.approx(q, rel=1e-9, abs=1e-15)


def test_incompressible_uses_the_mean_chamber_density(table1_pipe, air):
    flow = IncompressiblePipeFlow(table1_pipe, air)
    q_forward = flow.algebraic(5e5, 293.0, 3e5, 293.0)
    q_back = flow.algebraic(3e5, 293.0, 5e5, 293.0)
    assert q_back == -q_forward
    expected = flow.loss.mass_flow(2e5, air.density(4e5, 293.0), air_viscosity(293.0))
    assert q_forward == pytest.approx(expected, rel=1e-12)


def test_incompressible_differential_is_at_rest_on_the_algebraic_flow(table1_pipe, air):
    flow = IncompressiblePipeFlow(table1_pipe, air)
    for p_b in (3.99999e5, 3.9e5, 2e5):
        q = flow.algebraic(4e5, 293.0, p_b, 300.0)
        assert abs(flow.rate(4e5, 293.0, p_b, 300.0, q)) < 1e-9 * (4e5 - p_b)


def test_fanno_flow_follows_the_higher_pressure_and_its_temperature(table1_pipe, air):
    flow = FannoPipeFlow(table1_pipe, air)
    q = flow.algebraic(4e5, 293.0, 3e5, 350.0)
    exact = solve_fanno(0.75, table1_pipe.friction_parameter).mass_flow(
        4e5, 293.0, table1_pipe.area, air.R)
    assert q == pytest.approx(exact, rel=1e-6)
    assert flow.algebraic(3e5, 350.0, 4e5, 293.0) == -q


def test_fanno_and_incompressible_agree_as_the_ratio_tends_to_one(table1_pipe, air):
    incompressible = IncompressiblePipeFlow(table1_pipe, air)   # zeta = 1, the exit loss
    fanno = FannoPipeFlow(table1_pipe, air)
    previous_gap = math.inf
    for dp in (1e4, 1e3, 1e2, 10.0, 1.0, 0.1):
        gap = abs(fanno.algebraic(4e5, 293.0, 4e5 - dp, 293.0)
                  / incompressible.algebraic(4e5, 293.0, 4e5 - dp, 293.0) - 1)
        assert gap <= previous_gap
        previous_gap = gap
    assert previous_gap < 1e-5


def test_fanno_laminar_branch_joins_the_tabulated_flow(table1_pipe, air):
    fanno = FannoPipeFlow(table1_pipe, air)
    dp_t = fanno.laminar.transition_pressure_drop(air.density(4e5, 293.0), air_viscosity(293.0))
    below = fanno.algebraic(4e5, 293.0, 4e5 - dp_t * (1 - 1e-9), 293.0)
    above = fanno.algebraic(4e5, 293.0, 4e5 - dp_t * (1 + 1e-9), 293.0)
    assert below == pytest.approx(above, rel=1e-5)


def test_exit_mach_of_a_flow_inverts_eq16(table1_pipe, air):
    solution = solve_fanno(0.7, table1_pipe.friction_parameter)
    q = solution.mass_flow(4e5, 293.0, table1_pipe.area, air.R)
    mach = fanno_exit_mach_of_flow(air, q, table1_pipe.area, 293.0, 0.7 * 4e5)
    assert mach == pytest.approx(solution.exit_mach, rel=1e-10)
    assert fanno_exit_mach_of_flow(air, 10 * q, table1_pipe.area, 293.0, 0.7 * 4e5) == 1.0


@pytest.mark.parametrize('differential, algebraic', [
    ('incompressible_differential', 'incompressible_algebraic'),
    ('fanno_differential', 'fanno_algebraic')])
@pytest.mark.parametrize('p_bellow', [3.999e5, 3.9e5, 3.0e5, 1.0e5])
def test_differential_models_relax_to_their_algebraic_counterpart(differential, algebraic,
                                                                  p_bellow, table1_pipe, air):
    """Under a held pressure difference (tank at 4 bar), dq/dt drives q to the algebraic flow."""
    states = (4e5, 293.0, p_bellow, 293.0)
    pipe_state = PIPE_MODELS[differential]('pipe', table1_pipe, air, 1, 0)
    target = PIPE_MODELS[algebraic]('pipe', table1_pipe, air, 1, 0).flow(*states)[0]
    result = solve_ivp(lambda t, q: [pipe_state.flow(*states, q[0])[1]], (0.0, 2.0), [0.0],
                       method='LSODA', rtol=1e-10, atol=1e-14)
    q_final = result.y[0, -1]
    assert q_final == pytest.approx(target, rel=1e-6)
    # Monotone approach from rest: no overshoot of the steady flow.
    assert np.all(result.y[0] <= target * (1 + 1e-9))


@pytest.mark.parametrize('pressure_difference_Pa', [-2e5, -3e3, -1.0, 0.5, 30.0, 300.0, 3e3,
                                                    3e4, 2e5])
def test_the_fanno_pipe_s_partials_are_those_of_its_flow(pressure_difference_Pa):
    """Laminar (below about 1 Pa here), turbulent and choked, either way: the exact partials
    of Eq. 16's flow (the stepper's Jacobian) against central differences of the flow."""
    from pneumatic_suspension.configuration import load_model
    from pneumatic_suspension.physics.components.pipe import (fanno_algebraic_flow,
                                                              fanno_algebraic_gradient)
    _, _, rows, knots, coefficients, _ = load_model(model='fanno_algebraic').parameters
    row = rows[0]
    pipe = (row[0], row[1], row[3], row[4], row[6], knots[0], coefficients[0])
    state = [4e5, 300.0, 4e5 - pressure_difference_Pa, 285.0]      # p_a, T_a, p_b, T_b
    flow, *partials = fanno_algebraic_gradient(*pipe, *state)
    assert flow == fanno_algebraic_flow(*pipe, *state)               # the same, to the bit
    for k, partial in enumerate(partials):
        # Pressures moved by a small part of their difference (not across a branch).
        h = 1e-5 * abs(pressure_difference_Pa) if k % 2 == 0 else 1e-6 * state[k]
        up, down = list(state), list(state)
        up[k] += h
        down[k] -= h
        central = (fanno_algebraic_flow(*pipe, *up) - fanno_algebraic_flow(*pipe, *down)) / (2 * h)
        assert partial == pytest.approx(central, rel=1e-5, abs=1e-15)
