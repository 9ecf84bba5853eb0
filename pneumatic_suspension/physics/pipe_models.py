"""The paper's four pipe models as circuit connectors, each selectable by its name.

A connector joins chamber ``upstream`` (port a) to chamber ``downstream``
(port b) and returns the mass flow from a to b. The algebraic models
(Eqs. 7 and 10-16) have no state; the differential ones (Eqs. 8 and 17)
carry the flow ``q`` as their state.

==============================  =====  ==================================
name                            state  equations
==============================  =====  ==================================
``incompressible_algebraic``    --     Eq. 7 (corrected), regularised
``incompressible_differential`` q      Eq. 8
``fanno_algebraic``             --     Eqs. 10-16, tabulated, choking
``fanno_differential``          q      Eq. 17 with ``q_F`` of Eq. 16
==============================  =====  ==================================
"""
from .gas import PerfectGas
from .pipe import (FannoPipeFlow, IncompressiblePipeFlow, PipeGeometry, column_mach,
                   fanno_differential_rate, fanno_exit_mach_of_flow)

#: Relative pressure perturbation for the flow sensitivities [-], and its floor [Pa].
_SENSITIVITY_STEP = 1e-7
_SENSITIVITY_FLOOR_PA = 1e-3


class PipeConnector:
    """Base of the pipe models: geometry and the two chambers it joins.

    Parameters
    ----------
    name : str
        Used in output names (``<name>_mass_flow_kg_s``).
    pipe : PipeGeometry
    gas : PerfectGas
    upstream, downstream : int
        Indices of the chambers at ports a and b (flow positive from a to b).
    """

    #: Name of the model in configurations.
    model = ''
    #: Number of state variables the connector adds.
    state_size = 0
    #: Algebraic flow laws make the chambers' pressure equalisation stiff.
    stiff = False

    def __init__(self, name: str, pipe: PipeGeometry, gas: PerfectGas, upstream: int,
                 downstream: int):
        self.name = name
        self.pipe = pipe
        self.gas = gas
        self.upstream = upstream
        self.downstream = downstream

    def __repr__(self):
        return (f'{type(self).__name__}({self.name!r}, {self.pipe!r}, '
                f'upstream={self.upstream}, downstream={self.downstream})')

    def state_names(self) -> tuple[str, ...]:
        return (f'{self.name}_mass_flow_kg_s',) if self.state_size else ()

    def initial_states(self) -> list[float]:
        return [0.0] * self.state_size

    def flow(self, p_a: float, T_a: float, p_b: float, T_b: float,
             states) -> tuple[float, tuple[float, ...]]:
        """``(q, d(states)/dt)``: the flow [kg/s] from a to b and the state rates."""
        raise NotImplementedError

    def sensitivities(self, p_a: float, T_a: float, p_b: float, T_b: float, states,
                      response: float) -> tuple[float, float, float]:
        """Forward differences of the connector's response for the stepper's Jacobian.

        The response is the flow ``q`` of an algebraic connector, or the rate
        ``dq/dt`` of a differential one (``response`` is its current value).
        Returns ``(d/dp_a, d/dp_b, d/dq)``, the last 0 for an algebraic
        connector.
        """
        def respond(p_a, p_b, states):
            q, rates = self.flow(p_a, T_a, p_b, T_b, states)
            return rates[0] if self.state_size else q

        step = max(_SENSITIVITY_STEP * abs(p_a - p_b), _SENSITIVITY_FLOOR_PA)
        d_pa = (respond(p_a + step, p_b, states) - response) / step
        d_pb = (respond(p_a, p_b + step, states) - response) / step
        if not self.state_size:
            return d_pa, d_pb, 0.0
        q = states[0]
        q_step = max(_SENSITIVITY_STEP * abs(q), 1e-12)
        d_q = (respond(p_a, p_b, (q + q_step,)) - response) / q_step
        return d_pa, d_pb, d_q

    def exit_mach(self, p_a: float, T_a: float, p_b: float, T_b: float, q: float) -> float:
        """Mach number at the pipe exit for flow ``q`` [kg/s], [-]."""
        if q >= 0.0:
            return column_mach(self.gas, q, self.pipe.area, p_b, T_b)
        return column_mach(self.gas, q, self.pipe.area, p_a, T_a)


class IncompressibleAlgebraicPipe(PipeConnector):
    """Eq. 7: the flow follows the pressure difference instantly (no pipe inertia)."""

    model = 'incompressible_algebraic'
    stiff = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._law = IncompressiblePipeFlow(self.pipe, self.gas)

    def flow(self, p_a, T_a, p_b, T_b, states):
        return self._law.algebraic(p_a, T_a, p_b, T_b), ()


class IncompressibleDifferentialPipe(PipeConnector):
    """Eq. 8: the air column's momentum balance; the flow is a state."""

    model = 'incompressible_differential'
    state_size = 1

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._law = IncompressiblePipeFlow(self.pipe, self.gas)

    def flow(self, p_a, T_a, p_b, T_b, states):
        q = states[0]
        return q, (self._law.rate(p_a, T_a, p_b, T_b, q),)


class FannoAlgebraicPipe(PipeConnector):
    """Eqs. 10-16: steady compressible flow with friction, choking, both directions."""

    model = 'fanno_algebraic'
    stiff = True

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._law = FannoPipeFlow(self.pipe, self.gas)

    def flow(self, p_a, T_a, p_b, T_b, states):
        return self._law.algebraic(p_a, T_a, p_b, T_b), ()

    def exit_mach(self, p_a, T_a, p_b, T_b, q):
        return self._law.exit_mach(p_a, T_a, p_b, T_b)


class FannoDifferentialPipe(PipeConnector):
    """Eq. 17: the Fanno flow reached through a delay on ``q^2``.

    Parameters
    ----------
    delay_per_kg : float
        ``alpha``, [1/kg], > 0 (Table 1: 1250).
    """

    model = 'fanno_differential'
    state_size = 1

    def __init__(self, *args, delay_per_kg: float = 1250.0, **kwargs):
        super().__init__(*args, **kwargs)
        self.delay_per_kg = delay_per_kg
        self._law = FannoPipeFlow(self.pipe, self.gas)

    def flow(self, p_a, T_a, p_b, T_b, states):
        q = states[0]
        q_fanno = self._law.algebraic(p_a, T_a, p_b, T_b)
        return q, (fanno_differential_rate(self.delay_per_kg, q_fanno, q),)

    def exit_mach(self, p_a, T_a, p_b, T_b, q):
        """The Fanno exit Mach number of the pipe's own flow ``q`` (which lags ``q_F``)."""
        if q >= 0.0:
            return fanno_exit_mach_of_flow(self.gas, q, self.pipe.area, T_a, p_b)
        return fanno_exit_mach_of_flow(self.gas, q, self.pipe.area, T_b, p_a)


#: The pipe models by name, as configurations select them.
PIPE_MODELS = {cls.model: cls for cls in (
    IncompressibleAlgebraicPipe, IncompressibleDifferentialPipe,
    FannoAlgebraicPipe, FannoDifferentialPipe)}
