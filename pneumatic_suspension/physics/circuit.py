"""A pneumatic circuit: chambers joined by connectors through mass flows.

The paper's argument for component models: each chamber balances the mass
and energy that its ports carry (Eqs. 4-6), each connector (a pipe today;
orifices and valves later) computes the flow between two chambers from their
states. The circuit only adds up flows; it knows no particular component.

State layout: ``[M_0, T_0, M_1, T_1, ..., connector states...]``, masses in
kg and temperatures in K for each chamber in order, then each connector's
own states (the flow of a differential pipe) in order.
"""
from typing import Sequence

from .chamber import Bellow, Chamber, chamber_rates
from .gas import P_ATMOSPHERIC, PerfectGas
from .model import Model, StateError
from .pipe_models import PipeConnector


class PneumaticCircuit(Model):
    """Chambers and connectors, integrated together.

    Stiff: the algebraic connectors near rest, and the differential ones for
    short pipes (little air-column inertia against its damping), have time
    constants far below a real-time step, so the fixed-step stepper takes
    the implicit ROS2 with :meth:`jacobian_factors` for every circuit.

    Parameters
    ----------
    chambers : sequence of Chamber
        Bellows and tanks; a bellow's volume follows its input pair.
    connectors : sequence of PipeConnector
        Each joins two chambers by index.
    gas : PerfectGas
    initial_pressure_Pa : float
        Absolute pressure of every chamber at rest, [Pa].
    initial_temperature_K : float
        Temperature of every chamber at rest, [K].
    atmospheric_pressure_Pa : float
        ``p_a`` of Eq. 3, [Pa].
    name : str
    """

    def __init__(self, chambers: Sequence[Chamber], connectors: Sequence[PipeConnector],
                 gas: PerfectGas, initial_pressure_Pa: float, initial_temperature_K: float,
                 atmospheric_pressure_Pa: float = P_ATMOSPHERIC, name: str = 'circuit'):
        self.chambers = tuple(chambers)
        self.connectors = tuple(connectors)
        self.gas = gas
        self.initial_pressure_Pa = initial_pressure_Pa
        self.initial_temperature_K = initial_temperature_K
        self.atmospheric_pressure_Pa = atmospheric_pressure_Pa
        self.name = name
        self.stiff = True
        offset = 2 * len(self.chambers)
        self._state_offsets = []
        for connector in self.connectors:
            for index in (connector.upstream, connector.downstream):
                if not 0 <= index < len(self.chambers):
                    raise ValueError(f'connector {connector.name!r} names chamber {index}, '
                                     f'the circuit has {len(self.chambers)}')
            self._state_offsets.append(offset)
            offset += connector.state_size
        self._state_size = offset
        self._connector_offsets = tuple(zip(self.connectors, self._state_offsets))
        self._heat_exchanges = tuple(chamber.heat_exchange for chamber in self.chambers)
        self._cp, self._cv = gas.cp, gas.cv

    @property
    def state_names(self) -> tuple[str, ...]:
        names = []
        for chamber in self.chambers:
            names += [f'{chamber.name}_mass_kg', f'{chamber.name}_temperature_K']
        for connector in self.connectors:
            names += connector.state_names()
        return tuple(names)

    def initial_state(self, inputs: Sequence[float] = (0.0, 0.0)) -> list[float]:
        """Every chamber at the initial pressure and temperature for the bellow position of ``inputs``."""
        state = []
        for chamber in self.chambers:
            volume, _ = chamber.volume(inputs)
            state += [self.gas.mass(self.initial_pressure_Pa, self.initial_temperature_K, volume),
                      self.initial_temperature_K]
        for connector in self.connectors:
            state += connector.initial_states()
        return state

    def _pressures(self, x, inputs):
        """Volumes, volume rates and pressures (Eq. 6) of all chambers."""
        volumes, rates, pressures = [], [], []
        R = self.gas.R
        for i, chamber in enumerate(self.chambers):
            volume, rate = chamber.volume(inputs)
            volumes.append(volume)
            rates.append(rate)
            pressures.append(x[2 * i] * R * x[2 * i + 1] / volume)
        return volumes, rates, pressures

    def rhs(self, t, x, inputs):
        # The hot loop of every simulation: plain lists and locals, no
        # temporary objects (a real-time step calls it two to four times).
        cp, cv = self._cp, self._cv
        _, volume_rates, pressures = self._pressures(x, inputs)
        mass_in = [0.0] * len(self.chambers)
        enthalpy_in = list(mass_in)
        derivative = [0.0] * self._state_size
        for connector, offset in self._connector_offsets:
            a, b = connector.upstream, connector.downstream
            T_a, T_b = x[2 * a + 1], x[2 * b + 1]
            q, rates = connector.flow(pressures[a], T_a, pressures[b], T_b,
                                      x[offset:offset + connector.state_size])
            # The flow carries the total enthalpy of the chamber it leaves.
            enthalpy = q * cp * (T_a if q >= 0.0 else T_b)
            mass_in[a] -= q
            mass_in[b] += q
            enthalpy_in[a] -= enthalpy
            enthalpy_in[b] += enthalpy
            derivative[offset:offset + connector.state_size] = rates
        for i, heat_exchange in enumerate(self._heat_exchanges):
            temperature = x[2 * i + 1]
            derivative[2 * i], derivative[2 * i + 1] = chamber_rates(
                cv, x[2 * i], temperature, pressures[i], volume_rates[i], mass_in[i],
                enthalpy_in[i], heat_exchange.heat_flow(temperature))
        return derivative

    def jacobian_factors(self, t, x, inputs):
        """The fast part of the Jacobian as a few rank-one terms ``u v^T``, for the ROS2 stepper.

        Per connector, with ``u = df/dq`` the response of the two chambers to
        the connector's flow (Eqs. 4 and 5) and ``w`` the sensitivity of the
        connector to the chamber states through their pressures (Eq. 6):

        * an algebraic connector (``q = q(p_a, p_b)``) adds ``u w^T``, the
          pressure-equalisation mode that makes it stiff near rest;
        * a differential one (state ``q`` at index ``s``) adds its column
          ``(u + dr/dq e_s) e_s^T`` and its row ``e_s w^T``: the air column's
          damping and its coupling to the chambers, stiff for short pipes.

        The slower dependences (of the loss laws on density and temperature,
        of the wall heat flows) are left out, which a W-method such as ROS2
        tolerates without losing its order.
        """
        gas = self.gas
        R, cp, cv = gas.R, gas.cp, gas.cv
        volumes, _, pressures = self._pressures(x, inputs)
        n = len(x)
        factors = []
        for connector, offset in self._connector_offsets:
            a, b = connector.upstream, connector.downstream
            M_a, T_a, M_b, T_b = x[2 * a], x[2 * a + 1], x[2 * b], x[2 * b + 1]
            p_a, p_b = pressures[a], pressures[b]
            states = x[offset:offset + connector.state_size]
            q, rates = connector.flow(p_a, T_a, p_b, T_b, states)
            response = rates[0] if connector.state_size else q
            s_a, s_b, s_q = connector.sensitivities(p_a, T_a, p_b, T_b, states, response)
            h_up = cp * (T_a if q >= 0.0 else T_b)
            u = [0.0] * n
            u[2 * a] -= 1.0
            u[2 * b] += 1.0
            u[2 * a + 1] -= (h_up - cv * T_a) / (M_a * cv)
            u[2 * b + 1] += (h_up - cv * T_b) / (M_b * cv)
            w = [0.0] * n
            w[2 * a] += s_a * R * T_a / volumes[a]
            w[2 * a + 1] += s_a * p_a / T_a
            w[2 * b] += s_b * R * T_b / volumes[b]
            w[2 * b + 1] += s_b * p_b / T_b
            if not connector.state_size:
                factors.append((u, w))
                continue
            unit = [0.0] * n
            unit[offset] = 1.0
            u[offset] = s_q
            factors.append((u, unit))
            factors.append((unit, w))
        return factors

    def outputs(self, t, x, inputs):
        _, _, pressures = self._pressures(x, inputs)
        values = {}
        for i, chamber in enumerate(self.chambers):
            values[f'{chamber.name}_pressure_Pa'] = pressures[i]
            values[f'{chamber.name}_temperature_K'] = x[2 * i + 1]
            values[f'{chamber.name}_mass_kg'] = x[2 * i]
            if isinstance(chamber, Bellow):
                values[f'{chamber.name}_force_N'] = chamber.force(
                    pressures[i], self.atmospheric_pressure_Pa)
        for connector, offset in zip(self.connectors, self._state_offsets):
            a, b = connector.upstream, connector.downstream
            args = (pressures[a], x[2 * a + 1], pressures[b], x[2 * b + 1])
            q, _ = connector.flow(*args, x[offset:offset + connector.state_size])
            values[f'{connector.name}_mass_flow_kg_s'] = q
            values[f'{connector.name}_exit_mach'] = connector.exit_mach(*args, q)
        return values

    def check_state(self, x):
        super().check_state(x)
        for i, chamber in enumerate(self.chambers):
            if not (x[2 * i] > 0.0 and x[2 * i + 1] > 0.0):
                raise StateError(f'{chamber.name}: mass {x[2 * i]!r} kg, temperature '
                                 f'{x[2 * i + 1]!r} K: the step is too large for this excitation')
