"""Fanno flow (Eqs. 10-16): textbook values, limits, choking, and the tabulated fast path."""
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from pneumatic_suspension.physics.laws.fanno import (FannoFlowTable, critical_pressure_ratio,
                                                     fanno_parameter, inlet_mach_from_exit,
                                                     normalized_mass_flow, solve_fanno)

TABLE1_K = 0.03567 * 1.0 / 0.018


@pytest.mark.parametrize('mach, expected, digits', [
    (0.1, 66.922, 3), (0.2, 14.533, 3), (0.5, 1.069060, 6), (0.8, 0.07229, 5), (1.0, 0.0, 9)])
def test_fanno_parameter_matches_the_textbook_tables(mach, expected, digits):
    # 4 C_f L*/D for gamma = 1.4, to the digits the tables print (Shapiro 1953;
    # Anderson, Modern Compressible Flow, Table A.4).
    assert fanno_parameter(mach) == pytest.approx(expected, abs=0.5 * 10 ** -digits)


def test_zero_length_pipe_chokes_at_the_isentropic_critical_ratio():
    assert critical_pressure_ratio(0.0) == pytest.approx(0.528282, abs=1e-6)
    assert solve_fanno(0.528, 0.0).choked
    assert not solve_fanno(0.529, 0.0).choked


def test_no_flow_at_ratio_one():
    solution = solve_fanno(1.0, TABLE1_K)
    assert solution.normalized_mass_flow == 0.0
    assert solution.exit_mach == 0.0


def test_choked_flow_no_longer_grows():
    critical = critical_pressure_ratio(TABLE1_K)
    flows = [solve_fanno(r, TABLE1_K).normalized_mass_flow for r in (critical, 0.2, 0.05, 1e-6)]
    assert all(solve_fanno(r, TABLE1_K).choked for r in (critical, 0.2, 0.05, 1e-6))
    assert max(flows) - min(flows) == 0.0
    just_above = solve_fanno(critical * (1 + 1e-6), TABLE1_K)
    assert not just_above.choked
    assert just_above.exit_mach == pytest.approx(1.0, abs=2e-3)


def test_longer_pipes_choke_at_lower_ratios_and_pass_less_flow():
    ratios = [critical_pressure_ratio(k) for k in (0.0, 0.5, 2.0, 20.0)]
    flows = [solve_fanno(0.05, k).normalized_mass_flow for k in (0.0, 0.5, 2.0, 20.0)]
    assert ratios == sorted(ratios, reverse=True)
    assert flows == sorted(flows, reverse=True)


def test_solution_satisfies_eqs_12_15_and_16():
    g, b = 1.4, 0.2
    s = solve_fanno(0.8, TABLE1_K)
    m1, m2 = s.inlet_mach, s.exit_mach
    assert fanno_parameter(m1) - fanno_parameter(m2) == pytest.approx(TABLE1_K, rel=1e-10)  # Eq. 12
    p1_over_p0 = (1 + b * m1 * m1) ** (-g / (g - 1))                                        # Eq. 11
    p2_over_p1 = (m1 / m2) * math.sqrt((1 + b * m1 * m1) / (1 + b * m2 * m2))               # Eq. 15
    assert p1_over_p0 * p2_over_p1 == pytest.approx(0.8, rel=1e-12)
    # Eq. 16 at the exit (T2 adiabatic) equals the flow through the inlet nozzle.
    exit_flow = 0.8 * m2 * math.sqrt(g * (1 + b * m2 * m2))
    assert exit_flow == pytest.approx(s.normalized_mass_flow, rel=1e-12)


def test_fanno_tends_to_the_incompressible_law_near_ratio_one():
    # Low Mach: p0 - p2 = (1 + K) rho V^2 / 2, i.e. phi = sqrt(2 (1 - r) / (1 + K)).
    for gap in (1e-4, 1e-7, 1e-10, 1e-13):
        ratio = 1 - gap
        one_minus_r = 1 - ratio   # exact: the gap as the float ratio holds it
        phi = solve_fanno(ratio, TABLE1_K).normalized_mass_flow
        incompressible = math.sqrt(2 * one_minus_r / (1 + TABLE1_K))
        assert phi / incompressible == pytest.approx(1.0, abs=max(10 * one_minus_r, 1e-9))


def test_inlet_mach_from_exit_inverts_eq12():
    for exit_mach in (0.01, 0.3, 0.9, 1.0):
        m1 = inlet_mach_from_exit(exit_mach, 0.7)
        assert m1 < exit_mach
        assert fanno_parameter(m1) - fanno_parameter(exit_mach) == pytest.approx(0.7, rel=1e-11)


@pytest.mark.parametrize('friction_parameter', [0.0, 0.5, TABLE1_K, 20.0, 200.0])
def test_fast_path_against_the_exact_solver(friction_parameter):
    table = FannoFlowTable(friction_parameter)
    ratios = np.concatenate([1 - np.logspace(-14, -0.01, 300), np.linspace(0.005, 0.999, 300)])
    worst_flow, worst_mach = 0.0, 0.0
    for r in ratios:
        exact = solve_fanno(float(r), friction_parameter)
        s = math.sqrt(1 - r)
        fast = table.normalized_mass_flow(s)
        worst_flow = max(worst_flow, abs(fast / exact.normalized_mass_flow - 1))
        worst_mach = max(worst_mach, abs(table.exit_mach(s) - exact.exit_mach))
    # The documented accuracy of the fast path (FannoFlowTable docstring).
    assert worst_flow < 1e-6
    assert worst_mach < 1e-6


def test_fast_path_is_exact_at_the_limits():
    table = FannoFlowTable(TABLE1_K)
    assert table.normalized_mass_flow(0.0) == 0.0
    assert table.exit_mach(0.0) == 0.0
    assert table.normalized_mass_flow(1.0) == solve_fanno(1e-3, TABLE1_K).normalized_mass_flow
    assert table.exit_mach(1.0) == 1.0
    assert table.critical_pressure_ratio == pytest.approx(critical_pressure_ratio(TABLE1_K),
                                                          rel=1e-14)


@settings(max_examples=300, deadline=None)
@given(ratio=st.floats(1e-9, 1.0), friction_parameter=st.floats(0.0, 500.0))
def test_exact_solution_is_physical_for_any_ratio(ratio, friction_parameter):
    s = solve_fanno(ratio, friction_parameter)
    assert 0.0 <= s.inlet_mach <= s.exit_mach <= 1.0
    assert 0.0 <= s.normalized_mass_flow <= normalized_mass_flow(1.0) * (1 + 1e-14)
    assert s.choked == (ratio <= critical_pressure_ratio(friction_parameter))


@pytest.mark.parametrize('bad', [0.0, -0.1, 1.5, math.nan])
def test_rejects_ratios_outside_the_unit_interval(bad):
    with pytest.raises(ValueError, match='pressure ratio'):
        solve_fanno(bad, 1.0)


def test_a_table_search_from_a_guess_finds_the_interval_of_the_whole_search():
    """table_interval_from: a right guess, a neighbour's, a far one, none (-1) and one past
    the table give the interval table_interval gives, at and between the knots and
    beyond the last."""
    from pneumatic_suspension.physics.laws.fanno import table_interval, table_interval_from
    knots = FannoFlowTable(20.0).knots
    last = len(knots) - 1
    for s in [*knots, *(0.5 * (knots[1:] + knots[:-1])), knots[-1] + 0.3]:
        expected = table_interval(knots, float(s))
        for guess in {expected[0], expected[0] - 1, expected[0] + 1, 0, 77, -1, last,
                      last + 5}:
            assert table_interval_from(knots, float(s), guess) == expected, (s, guess)
