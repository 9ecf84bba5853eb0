"""The circuit's other components: orifices, check, differential and levelling valves, leaks, boundaries.

Against the ISO 6358 formula worked by hand, and on circuits whose end
states the physics fixes: a tank filled from a supply ends at the supply's
pressure with the energy the supply's enthalpy brought; a differential valve
equalises two bellows down to its cracking difference; a leak empties a
bellow to the atmosphere. Mass, with what the boundaries gave and took, is
conserved to round-off.
"""
import math

import numpy as np
import pytest

from pneumatic_suspension.physics.components.chamber import (Bellow, BellowTable, Boundary,
                                                             Chamber, WallHeatExchange)
from pneumatic_suspension.physics.assembly.circuit import PneumaticCircuit
from pneumatic_suspension.physics.components.connectors import (CheckValve,
                                                                DifferentialPressureValve,
                                                                Leak, LevellingValve, Orifice)
from pneumatic_suspension.physics.laws.gas import PerfectGas
from pneumatic_suspension.physics.laws.orifice import (iso6358_flow, iso6358_forward_flow,
                                                       levelling_command,
                                                       sonic_conductance_of_nozzle)
from pneumatic_suspension.physics.numerics.steppers import FixedStepStepper

C, B = 2.0e-8, 0.3          # a 4 mm nozzle's conductance [m^3/(s Pa)], a sharp edge's ratio
ISO = (C, B, 1.185, 293.15, 0.999)
ADIABATIC = WallHeatExchange(0.0, 1.0, 293.15)
AIR = PerfectGas()


def test_the_orifice_follows_iso_6358_in_each_regime():
    # Choked from 7 bar to 1 bar: q = C rho_ref p_in sqrt(T_ref / T_in), at 40 degC.
    choked = 2.0e-8 * 1.185 * 7e5 * math.sqrt(293.15 / 313.15)
    assert iso6358_forward_flow(*ISO, 7e5, 313.15, 1e5) == pytest.approx(choked, rel=1e-12)
    # Subsonic, r = 0.65: times sqrt(1 - ((0.65 - 0.3)/0.7)^2) = sqrt(0.75).
    subsonic = 2.0e-8 * 1.185 * 4e5 * math.sqrt(0.75)
    assert iso6358_forward_flow(*ISO, 4e5, 293.15, 2.6e5) == pytest.approx(subsonic, rel=1e-12)
    # Laminar, r = 0.9995: linear in 1 - r, continuous with the subsonic law at r_lam.
    at_lam = iso6358_forward_flow(*ISO, 4e5, 293.15, 4e5 * 0.999)
    assert iso6358_forward_flow(*ISO, 4e5, 293.15, 4e5 * 0.9995) == pytest.approx(at_lam / 2)


@pytest.mark.parametrize('ratio', [0.3, 0.999])
def test_the_orifice_is_continuous_where_its_branches_meet(ratio):
    below = iso6358_forward_flow(*ISO, 4e5, 293.0, 4e5 * (ratio - 1e-12))
    above = iso6358_forward_flow(*ISO, 4e5, 293.0, 4e5 * (ratio + 1e-12))
    assert above == pytest.approx(below, rel=1e-6)


def test_the_orifice_is_zero_at_rest_antisymmetric_and_has_a_finite_slope_there():
    assert iso6358_flow(*ISO, 4e5, 293.0, 4e5, 293.0) == 0.0
    for dp in (1.0, 1e3, 1e5):
        assert iso6358_flow(*ISO, 4e5 + dp, 293.0, 4e5, 293.0) == pytest.approx(
            -iso6358_flow(*ISO, 4e5, 293.0, 4e5 + dp, 293.0), rel=1e-12)
    slopes = [iso6358_flow(*ISO, 4e5 + dp, 293.0, 4e5, 293.0) / dp for dp in (1e-3, 1.0, 100.0)]
    assert slopes[0] == pytest.approx(slopes[2], rel=1e-3)     # linear at rest: no sqrt's cusp


def test_a_nozzle_converts_to_iso_6358_as_the_ideal_choked_flow():
    # The choked flow of an ideal nozzle at T_ref, C_d A p sqrt(gamma/(R T)) (2/(gamma+1))^3
    # for gamma = 1.4, equals C rho_ref p.
    C = sonic_conductance_of_nozzle(4e-3, 0.8)
    ideal = (0.8 * math.pi * 4e-3 ** 2 / 4 * 7e5 * math.sqrt(1.4 / (287.058 * 293.15))
             * (2 / 2.4) ** 3)
    assert C * 1.185 * 7e5 == pytest.approx(ideal, rel=1e-12)
    assert C * 1e8 == pytest.approx(0.156 * 0.8 * 16, rel=0.005)   # l/(s bar), the rule of thumb


def _circuit(chambers, connectors, pressure=4e5):
    return PneumaticCircuit(chambers, connectors, AIR, pressure, 293.15)


def _run(circuit, seconds, step=1e-3):
    stepper = FixedStepStepper(circuit)
    states = [stepper.x.copy()]
    for _ in range(int(round(seconds / step))):
        states.append(stepper.advance(step, ()).copy())
    return stepper, np.array(states)


def test_a_tank_filled_from_a_supply_ends_at_its_pressure_with_its_enthalpy():
    supply = Boundary.at('supply', 8e5, 330.0)
    tank = Chamber('tank', 0.04, ADIABATIC, initial_pressure_Pa=2e5)
    circuit = _circuit([supply, tank], [Orifice('feed', 0, 1, C, B)])
    stepper, states = _run(circuit, 30.0)
    out = circuit.outputs(stepper.t, stepper.x, ())
    assert out['tank_pressure_Pa'] == pytest.approx(8e5, rel=1e-6)
    # Mass: what the tank gained, the supply gave (its net inflow is negative).
    assert np.ptp(states[:, 0] + states[:, 2]) < 1e-11 * states[0, 2]     # round-off
    drawn = -out['supply_net_inflow_kg']
    # Energy of the adiabatic tank: c_v M T = c_v M0 T0 + c_p T_supply x drawn (Eq. 5), to
    # the stepper's accuracy (mass, linear in the state, is kept exactly; M T is not).
    m0 = AIR.mass(2e5, 293.15, 0.04)
    assert AIR.cv * out['tank_mass_kg'] * out['tank_temperature_K'] == pytest.approx(
        AIR.cv * m0 * 293.15 + AIR.cp * 330.0 * drawn, rel=1e-7)
    assert out['supply_pressure_Pa'] == 8e5 and out['supply_temperature_K'] == 330.0


def test_a_check_valve_passes_one_way_above_its_cracking_pressure():
    valve = CheckValve('check', 0, 1, C, B, cracking_pressure_Pa=0.5e5, opening_band_Pa=0.1e5)
    assert valve.flow(4.4e5, 293.0, 4e5, 293.0)[0] == 0.0          # 0.4 bar: closed
    assert valve.flow(4e5, 293.0, 6e5, 293.0)[0] == 0.0            # backwards: never
    open_flow = valve.flow(5e5, 293.0, 4e5, 293.0)[0]
    assert open_flow == pytest.approx(iso6358_forward_flow(*ISO, 5e5, 293.0, 4e5))
    half = valve.flow(4.55e5, 293.0, 4e5, 293.0)[0]
    assert half == pytest.approx(0.5 * iso6358_forward_flow(*ISO, 4.55e5, 293.0, 4e5))
    assert valve.outputs(4.55e5, 293.0, 4e5, 293.0, half)['opening'] == pytest.approx(0.5)


def test_a_differential_valve_equalises_two_bellows_down_to_its_cracking_difference():
    left = Chamber('left', 0.03, ADIABATIC, initial_pressure_Pa=6e5)
    right = Chamber('right', 0.03, ADIABATIC, initial_pressure_Pa=2e5)
    valve = DifferentialPressureValve('dpv', 0, 1, C, B, cracking_pressure_Pa=1.5e5,
                                      opening_band_Pa=0.05e5)
    circuit = _circuit([left, right], [valve])
    stepper, states = _run(circuit, 60.0)
    out = circuit.outputs(stepper.t, stepper.x, ())
    difference = out['left_pressure_Pa'] - out['right_pressure_Pa']
    assert 1.5e5 <= difference <= 1.55e5                  # inside the opening band
    assert np.ptp(states[:, 0] + states[:, 2]) < 1e-11 * states[0, 0]   # none made or lost
    # Below its cracking difference nothing passes, either way.
    assert valve.flow(4e5, 293.0, 2.6e5, 293.0)[0] == 0.0
    assert valve.flow(2.6e5, 293.0, 4e5, 293.0)[0] == 0.0


def test_a_leak_opens_at_its_time_and_empties_the_bellow_to_the_atmosphere():
    bellow = Chamber('bellow', 0.012, WallHeatExchange(100.0, 0.3, 293.15))
    atmosphere = Boundary.at('atmosphere', 101325.0, 293.15)
    leak = Leak('burst', 0, 1, 5 * C, B, open_time_s=1.0, rise_time_s=0.05)
    circuit = _circuit([bellow, atmosphere], [leak])
    stepper, states = _run(circuit, 20.0)
    assert np.all(np.isfinite(states)) and np.all(states[:, 0] > 0.0)
    assert states[999, 0] == states[0, 0]                  # closed until 1 s
    out = circuit.outputs(stepper.t, stepper.x, ())
    assert out['bellow_pressure_Pa'] == pytest.approx(101325.0, rel=1e-4)
    assert out['burst_opening'] == 1.0
    vented = out['atmosphere_net_inflow_kg']
    assert vented == pytest.approx(states[0, 0] - out['bellow_mass_kg'], rel=1e-9)


def test_valve_parameters_are_checked():
    with pytest.raises(ValueError, match='need 0 <= b < r_lam < 1'):
        Orifice('o', 0, 1, C, 1.2)
    with pytest.raises(ValueError, match='opening_band_Pa'):
        CheckValve('c', 0, 1, C, B, cracking_pressure_Pa=1e5, opening_band_Pa=0.0)
    with pytest.raises(ValueError, match='rise_time_s'):
        Leak('l', 0, 1, C, B, open_time_s=1.0, rise_time_s=0.0)
    with pytest.raises(ValueError, match='expected > 0'):
        Boundary.at('supply', -1.0, 293.0)


def _levelled_bellow():
    """A bellow on input pair 0, a levelling valve feeding it from an 8 bar supply."""
    supply = Boundary.at('supply', 8e5, 293.15)
    bellow = Bellow('bellow', 0.03, ADIABATIC, volume_gradient_m2=0.1, effective_area_m2=0.1)
    atmosphere = Boundary.at('atmosphere', 101325.0, 293.15)
    valve = LevellingValve('levelling', 0, 1, 2, C, B, dead_band_m=0.005, span_m=0.01,
                           time_constant_s=0.5, sensor=0)
    return _circuit([supply, bellow, atmosphere], [valve])


def _hold(circuit, crushing, seconds, step=1e-3):
    """The circuit with its bellow held at ``crushing`` [m]; states every step."""
    inputs = np.array([crushing, 0.0])
    stepper = FixedStepStepper(circuit, circuit.initial_state(inputs))
    states = [stepper.x.copy()]
    for _ in range(int(round(seconds / step))):
        states.append(stepper.advance(step, inputs, inputs).copy())
    return np.array(states), circuit.outputs(stepper.t, stepper.x, inputs)


def test_a_levelling_valve_is_closed_inside_its_dead_band():
    states, out = _hold(_levelled_bellow(), 0.004, 5.0)
    assert np.all(states[:, 6] == 0.0)                    # the opening never moves
    assert np.all(states[:, 2] == states[0, 2])            # not a microgram in or out
    assert out['levelling_mass_flow_kg_s'] == 0.0


@pytest.mark.parametrize('crushing, sign', [(0.03, 1.0), (-0.03, -1.0)])
def test_a_levelling_valve_fills_when_low_vents_when_high_through_its_lag(crushing, sign):
    states, out = _hold(_levelled_bellow(), crushing, 3.0)
    opening = states[:, 6]
    # Saturated command, first-order lag of 0.5 s: 1 - exp(-t / tau).
    assert opening[500] == pytest.approx(sign * (1.0 - math.exp(-1.0)), abs=1e-4)
    assert opening[-1] == pytest.approx(sign * (1.0 - math.exp(-6.0)), abs=1e-4)
    bellow_mass = states[:, 2]
    assert np.all(np.sign(np.diff(bellow_mass[10:])) == sign)     # fills, or vents
    if sign > 0:
        assert out['levelling_vent_mass_flow_kg_s'] == 0.0 < out['levelling_fill_mass_flow_kg_s']
    else:
        assert out['levelling_fill_mass_flow_kg_s'] == 0.0 < out['levelling_vent_mass_flow_kg_s']
    # Every gram accounted for: the bellow's, what the supply gave, what was vented.
    total = states[:, 0] + states[:, 2] + states[:, 4]
    assert np.ptp(total) < 1e-11 * states[0, 2]


def test_three_point_levelling_senses_the_mean_of_two_bellows():
    valve = LevellingValve('lv', 0, 1, 2, C, B, 0.005, 0.01, 0.5, sensor=0, second_sensor=1)
    _, _, rate = valve.rates(0.0, [0.02, 0.0, -0.02, 0.0], 8e5, 293.0, 4e5, 293.0, 1e5)
    assert rate == 0.0                                     # the mean is level: no command
    _, _, rate = valve.rates(0.0, [0.03, 0.0, 0.01, 0.0], 8e5, 293.0, 4e5, 293.0, 1e5)
    assert rate == pytest.approx(1.0 / 0.5)                # mean 20 mm low: full, over tau


def test_hysteresis_keeps_an_open_valve_filling_until_well_inside_its_dead_band():
    """Open at the 5 mm edge, closed again only 3 mm inside it; C1 in the opening."""
    valve = LevellingValve('lv', 0, 1, 2, C, B, 0.005, 0.01, 0.5, sensor=0, hysteresis_m=0.003)
    plain = LevellingValve('lv', 0, 1, 2, C, B, 0.005, 0.01, 0.5, sensor=0)

    def opening_rate(v, crushing, opening):
        return v.rates(opening, [crushing, 0.0], 8e5, 293.0, 4e5, 293.0, 1e5)[2]
    # 4 mm low, inside the dead band: closed it stays closed, filling it goes on filling.
    assert opening_rate(valve, 0.004, 0.0) == 0.0
    assert opening_rate(valve, 0.004, 0.5) > opening_rate(plain, 0.004, 0.5)
    assert opening_rate(valve, 0.0035, 0.5) == pytest.approx(
        (levelling_command(0.0035, 0.002, 0.01) - 0.5) / 0.5)
    # 1.5 mm low, inside the inner band too: the command is zero, the opening decays.
    assert opening_rate(valve, 0.0015, 0.5) == opening_rate(plain, 0.0015, 0.5) == -1.0
    # Venting side alike, and no jump anywhere in the opening (C1 engagement).
    assert opening_rate(valve, -0.004, -0.5) < opening_rate(plain, -0.004, -0.5)
    rates = [opening_rate(valve, 0.004, o) for o in np.linspace(0.0, 0.1, 201)]
    assert np.max(np.abs(np.diff(rates))) < 0.05
    with pytest.raises(ValueError, match='hysteresis_m'):
        LevellingValve('lv', 0, 1, 2, C, B, 0.005, 0.01, 0.5, sensor=0, hysteresis_m=0.006)


# -- tabulated bellows ----------------------------------------------------------
def _bellow_circuit(bellow):
    tank = Chamber('tank', 0.027, ADIABATIC)
    from pneumatic_suspension.physics.components.pipe import PipeGeometry
    from pneumatic_suspension.physics.components.pipe_models import FannoDifferentialPipe
    pipe = FannoDifferentialPipe('pipe', PipeGeometry(1.0, 0.018, 0.03567), AIR, 1, 0)
    return _circuit([bellow, tank], [pipe])


def test_the_linear_law_as_a_table_gives_the_same_airspring():
    from pneumatic_suspension.realtime.excitation import Sine
    from pneumatic_suspension.studies.simulation import simulate
    linear = Bellow('bellow', 11.6e-3, ADIABATIC)
    z = np.linspace(-0.08, 0.08, 9)
    table = BellowTable(tuple(z), tuple(11.6e-3 - 0.13 * z), (0.13,) * 9)
    tabulated = Bellow('bellow', 11.6e-3, ADIABATIC, table=table)
    signal = Sine(0.02, 10.0)
    a = simulate(_bellow_circuit(linear), signal, 0.3, 1e-3).outputs
    b = simulate(_bellow_circuit(tabulated), signal, 0.3, 1e-3).outputs
    for name in ('bellow_pressure_Pa', 'bellow_force_N', 'pipe_mass_flow_kg_s'):
        assert np.max(np.abs(a[name] - b[name])) <= 1e-8 * np.max(np.abs(a[name])), name


def test_a_curved_table_keeps_the_closed_bellow_isentropic():
    # A closed adiabatic bellow: p V^gamma stays constant only if dV/dz is the
    # derivative of the same V(z) (the p dV work and the volume agree).
    z = (-0.06, -0.02, 0.0, 0.03, 0.06)
    volume = (0.020, 0.0140, 0.0116, 0.0085, 0.0062)       # stiffening as it crushes
    area = (0.12, 0.125, 0.13, 0.138, 0.15)
    bellow = Bellow('bellow', 11.6e-3, ADIABATIC, table=BellowTable(z, volume, area))
    circuit = _circuit([bellow], [])
    assert circuit.crushing_ranges == ((-0.06, 0.06),)
    stepper = FixedStepStepper(circuit, circuit.initial_state((0.0, 0.0)))
    invariants = []
    for k in range(1000):                       # 0 to 50 mm and back, 1 s
        t0, t1 = k * 1e-3, (k + 1) * 1e-3
        motion = [(0.025 * (1 - math.cos(2 * math.pi * t)), 0.05 * math.pi * math.sin(
            2 * math.pi * t)) for t in (t0, t1)]
        stepper.advance(1e-3, motion[0], motion[1])
        out = circuit.outputs(stepper.t, stepper.x, motion[1])
        invariants.append(out['bellow_pressure_Pa'] * bellow.volume(motion[1])[0] ** 1.4)
    assert np.ptp(invariants) < 1e-6 * invariants[0]
    # The force uses A_e of the crushing: at a table point, exactly that area.
    assert bellow.force(5e5, 1e5, 0.03) == pytest.approx(0.138 * 4e5)


def test_a_table_interpolates_without_overshoot_and_refuses_what_is_not_a_bellow():
    table = BellowTable((0.0, 0.01, 0.02, 0.05), (0.012, 0.0119, 0.0080, 0.0079),
                        (0.13, 0.13, 0.13, 0.13))
    cubics = table.volume_cubics().ravel()
    from pneumatic_suspension.physics.components.chamber import table_volume
    samples = [table_volume(cubics, 0, 4, z) for z in np.linspace(0.0, 0.05, 501)]
    volumes = [v for v, _ in samples]
    assert all(b <= a + 1e-15 for a, b in zip(volumes, volumes[1:]))   # falling throughout
    assert all(g <= 0.0 for _, g in samples)
    with pytest.raises(ValueError, match='falling as the crushing rises'):
        BellowTable((0.0, 0.01), (0.01, 0.02), (0.1, 0.1))
    with pytest.raises(ValueError, match='increasing'):
        BellowTable((0.0, 0.0), (0.02, 0.01), (0.1, 0.1))
    with pytest.raises(ValueError, match='2 to 64 points'):
        BellowTable((0.0,), (0.02,), (0.1,))


# -- exact partials for the stepper's Jacobian ---------------------------------------------
def _central(function, values, k, relative=1e-6):
    """Central difference of ``function(*values)`` in its ``k``-th argument."""
    delta = relative * abs(values[k])
    up, down = list(values), list(values)
    up[k] += delta
    down[k] -= delta
    return (function(*up) - function(*down)) / (2 * delta)


@pytest.mark.parametrize('p_b', [1e5, 3.5e5, 4.6e5, 4.999e5, 5.001e5, 6e5])  # choked..reversed
@pytest.mark.parametrize('kind', ['orifice', 'check', 'differential', 'leak'])
def test_orifice_law_partials_are_its_derivatives(kind, p_b):
    from pneumatic_suspension.physics.components.connectors import (CHECK_VALVE,
                                                                    DIFFERENTIAL_VALVE, LEAK,
                                                                    ORIFICE, connector_flow,
                                                                    orifice_family_gradient)
    code = {'orifice': ORIFICE, 'check': CHECK_VALVE, 'differential': DIFFERENTIAL_VALVE,
            'leak': LEAK}[kind]
    row = np.zeros(12)
    # C, b, rho_ref, T_ref, r_lam, then the opening: from 0.5 bar over 2 bar (valves), or
    # a leak half open at t = 0.5 s.
    row[:7] = C, B, 1.185, 293.15, 0.999, (0.0 if kind == 'leak' else 0.5e5), \
        (1.0 if kind == 'leak' else 2e5)
    values = (5e5, 300.0, p_b, 280.0)
    gradient = orifice_family_gradient(code, row, 0.5, *values)

    def flow(p_a, T_a, p_b, T_b):
        return connector_flow(code, row, np.zeros(1), np.zeros((1, 4)), 0.5, p_a, T_a, p_b, T_b,
                              0.0)[0]
    # The same flow (compiled in another context: it may differ in the last bit).
    assert gradient[0] == pytest.approx(flow(*values), rel=1e-11)     # 1 - r near rest: 1e-4
    for k in range(4):
        assert gradient[1 + k] == pytest.approx(_central(flow, values, k), rel=1e-5,
                                                abs=1e-14)


@pytest.mark.parametrize('crushing, opening', [(0.004, 0.02), (0.012, 0.5), (-0.012, -0.5),
                                               (0.001, 0.3)])
def test_levelling_valve_partials_are_its_derivatives(crushing, opening):
    from pneumatic_suspension.physics.components.connectors import levelling_valve_gradient
    valve = LevellingValve('lv', 0, 1, 2, C, B, 0.005, 0.01, 0.5, sensor=0, hysteresis_m=0.003)
    inputs = np.array([crushing, 0.0])
    pressures = (8e5, 300.0, 6e5, 290.0)
    # Venting into a tank (4 bar) rather than the atmosphere: its pressure matters too.
    (fill, f_pr, f_Tr, f_pb, f_o, vent, v_pb, v_Tb, v_pa, v_o, rate,
     r_o) = levelling_valve_gradient(valve.parameters, opening, inputs, *pressures, 4e5)

    def rates(opening, p_res, T_res, p_bel, T_bel, p_vent):
        return np.array(valve.rates(opening, inputs, p_res, T_res, p_bel, T_bel, p_vent))
    values = (opening, *pressures, 4e5)
    assert (fill, vent, rate) == pytest.approx(tuple(rates(*values)), rel=1e-14)
    expected = {k: _central(rates, values, k) for k in range(6)}
    assert (f_o, f_pr, f_Tr, f_pb) == pytest.approx(
        (expected[0][0], expected[1][0], expected[2][0], expected[3][0]), rel=1e-5, abs=1e-14)
    assert (v_o, v_pb, v_Tb, v_pa) == pytest.approx(
        (expected[0][1], expected[3][1], expected[4][1], expected[5][1]), rel=1e-5, abs=1e-14)
    assert r_o == pytest.approx(expected[0][2], rel=1e-5)
