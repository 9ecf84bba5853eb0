"""Fanno flow: steady adiabatic compressible pipe flow with wall friction (Eqs. 10-16).

The upstream reservoir (stagnation pressure ``p0``, temperature ``T0``) feeds
the pipe through an isentropic convergent nozzle (point 1, the pipe inlet);
the pipe exhausts into the downstream reservoir at ``p2`` (point 2, the pipe
exit). For a pipe of friction parameter ``K = 4 C_f L / d = lambda L / d``
(Eqs. 12 and 14) the flow is fixed by the pressure ratio ``r = p2 / p0``.

Working variables, chosen for conditioning:

* ``x = 1/M^2`` turns Eq. 13 into a sum of a linear and a log term, so the
  difference ``f(M1) - f(M2)`` of Eq. 12 is formed without cancellation even
  at very low Mach numbers.
* ``s = sqrt(1 - r)``: the mass flow grows like ``s`` near ``r = 1`` (the
  square-root law of the incompressible limit), so it is a smooth function of
  ``s`` across the whole range. The fast path tabulates it against ``s``.
* The exit Mach number ``M2`` in [0, 1] parameterises the unchoked solutions:
  every quantity follows from it in closed form but for one monotone scalar
  root (``M1`` from ``M2``), and ``M2 = 1`` is the choking limit.

References: A. H. Shapiro, *The dynamics and thermodynamics of compressible
fluid flow*, Ronald Press, 1953, chapter 6.
"""
from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from .._jit import kernel

#: Exit Mach intervals of a :class:`FannoFlowTable` unless told otherwise.
DEFAULT_KNOTS = 160

#: Exit Mach numbers below this are treated with the low-Mach asymptote.
_MACH_ASYMPTOTIC = 1e-7


def fanno_parameter(mach: float, gamma: float = 1.4) -> float:
    r"""Eq. 13: the Fanno friction function ``f(M) = 4 C_f L* / D``.

    .. math:: f(M) = \frac{1}{\gamma}\left(\frac{1-M^2}{M^2}
              + \frac{\gamma+1}{2}\ln\frac{\frac{\gamma+1}{2}M^2}
              {1+\frac{\gamma-1}{2}M^2}\right)

    the friction length ``L*`` that brings a flow at Mach ``M`` to ``M = 1``.

    Parameters
    ----------
    mach : float
        Mach number, [-], > 0.
    gamma : float
        Ratio of specific heats, [-].

    Examples
    --------
    Shapiro's table for gamma = 1.4:

    >>> round(fanno_parameter(0.5), 6)
    1.06906
    >>> fanno_parameter(1.0)
    0.0
    """
    x = 1.0 / (mach * mach)
    return _fanno_parameter_of_x(x, gamma)


def _fanno_parameter_of_x(x: float, gamma: float) -> float:
    """Eq. 13 in ``x = 1/M^2``: ``(1/gamma) ((x - 1) + c ln(c / (x + b)))``."""
    b = 0.5 * (gamma - 1.0)
    c = 0.5 * (gamma + 1.0)
    return ((x - 1.0) + c * math.log(c / (x + b))) / gamma


def inlet_mach_from_exit(exit_mach: float, friction_parameter: float,
                         gamma: float = 1.4) -> float:
    """Solve Eq. 12, ``f(M1) - f(M2) = K``, for the inlet Mach number ``M1 <= M2``.

    Parameters
    ----------
    exit_mach : float
        ``M2``, [-], in (0, 1].
    friction_parameter : float
        ``K = lambda L/d``, [-], >= 0.
    gamma : float
        [-]

    Examples
    --------
    >>> round(inlet_mach_from_exit(1.0, fanno_parameter(0.5)), 12)
    0.5
    """
    x2 = 1.0 / (exit_mach * exit_mach)
    return 1.0 / math.sqrt(x2 + _inverse_square_mach_gain(x2, friction_parameter, gamma))


def _inverse_square_mach_gain(x2: float, friction_parameter: float, gamma: float) -> float:
    """``d = 1/M1^2 - 1/M2^2`` across a pipe of friction parameter ``K`` (Eq. 12).

    With ``x = 1/M^2`` Eq. 12 reads ``d - c ln(1 + d/(x2 + b)) = gamma K``,
    whose left side is convex and increasing in ``d >= 0``: one root, found
    by bracketing. Kept apart from ``x2`` because at low Mach numbers ``d`` is
    of order one while ``x2`` is huge: their sum would lose the digits that
    the pressure ratio depends on.
    """
    if friction_parameter == 0.0:
        return 0.0
    b = 0.5 * (gamma - 1.0)
    c = 0.5 * (gamma + 1.0)
    target = gamma * friction_parameter

    def residual(d):
        return d - c * math.log1p(d / (x2 + b)) - target

    upper = target + 1.0
    while residual(upper) < 0.0:
        upper *= 2.0
    return brentq(residual, 0.0, upper, xtol=1e-15 * upper, rtol=1e-15)


def _log_pressure_ratio(exit_mach: float, gain: float, gamma: float) -> tuple[float, float]:
    """``(ln(p2/p0), M1)`` from Eq. 11 (``p1/p0``) and Eq. 15 (``p2/p1``), with log1p.

    ``gain`` is ``d = 1/M1^2 - 1/M2^2`` from :func:`_inverse_square_mach_gain`.
    """
    b = 0.5 * (gamma - 1.0)
    x2 = 1.0 / (exit_mach * exit_mach)
    # d >= 0, so M1 <= M2; the bound also holds against the last bit of rounding
    # when d is so small that x2 + d rounds back to x2.
    inlet_mach = min(exit_mach, 1.0 / math.sqrt(x2 + gain))
    a1 = b * inlet_mach * inlet_mach
    a2 = b * exit_mach * exit_mach
    log_p1_over_p0 = -gamma / (gamma - 1.0) * math.log1p(a1)           # Eq. 11
    log_p2_over_p1 = (-0.5 * math.log1p(gain / x2)                     # ln(M1/M2)
                      + 0.5 * (math.log1p(a1) - math.log1p(a2)))       # Eq. 15
    return log_p1_over_p0 + log_p2_over_p1, inlet_mach


def normalized_mass_flow(inlet_mach: float, gamma: float = 1.4) -> float:
    r"""Dimensionless mass flow ``phi = q sqrt(R T0) / (A p0)`` at inlet Mach ``M1``.

    .. math:: \phi = \sqrt{\gamma}\, M_1 \left(1 + \frac{\gamma-1}{2}M_1^2\right)
              ^{-\frac{\gamma+1}{2(\gamma-1)}}

    This is Eq. 16 evaluated at the inlet, equal to Eq. 16 at the exit by
    continuity (Eqs. 10, 11 and 15 link the two).

    Examples
    --------
    The isentropic nozzle's choked flow function for gamma = 1.4:

    >>> round(normalized_mass_flow(1.0), 6)
    0.684731
    """
    b = 0.5 * (gamma - 1.0)
    exponent = -0.5 * (gamma + 1.0) / (gamma - 1.0)
    return math.sqrt(gamma) * inlet_mach * (1.0 + b * inlet_mach * inlet_mach) ** exponent


@dataclass(frozen=True)
class FannoSolution:
    """The Fanno pipe at one pressure ratio.

    Attributes
    ----------
    pressure_ratio : float
        ``r = p2/p0``, downstream reservoir over upstream stagnation pressure, [-].
    inlet_mach, exit_mach : float
        ``M1`` and ``M2``, [-].
    normalized_mass_flow : float
        ``phi = q sqrt(R T0)/(A p0)``, [-].
    choked : bool
        ``M2 = 1``: the pressure ratio is at or below the critical ratio.
    """

    pressure_ratio: float
    inlet_mach: float
    exit_mach: float
    normalized_mass_flow: float
    choked: bool

    def mass_flow(self, upstream_pressure: float, upstream_temperature: float,
                  area: float, gas_constant: float) -> float:
        """Mass flow [kg/s] for stagnation ``p0`` [Pa], ``T0`` [K], area [m^2], R [J/(kg K)]."""
        return (self.normalized_mass_flow * area * upstream_pressure
                / math.sqrt(gas_constant * upstream_temperature))


def _one_minus_ratio_at_exit_mach(exit_mach: float, friction_parameter: float,
                                  gamma: float) -> tuple[float, float]:
    """``(1 - r, M1)`` of the unchoked pipe whose exit Mach number is ``M2``."""
    if exit_mach < _MACH_ASYMPTOTIC:
        # Low-Mach asymptote of Eqs. 11-15: 1 - r = gamma (1 + K) M^2 / 2.
        inlet_mach = exit_mach
        return 0.5 * gamma * (1.0 + friction_parameter) * exit_mach ** 2, inlet_mach
    gain = _inverse_square_mach_gain(1.0 / exit_mach ** 2, friction_parameter, gamma)
    log_ratio, inlet_mach = _log_pressure_ratio(exit_mach, gain, gamma)
    return -math.expm1(log_ratio), inlet_mach


def critical_pressure_ratio(friction_parameter: float, gamma: float = 1.4) -> float:
    """The pressure ratio ``p2/p0`` at which the pipe chokes (``M2 = 1``).

    Examples
    --------
    A pipe of zero length is the isentropic nozzle:

    >>> round(critical_pressure_ratio(0.0), 6)
    0.528282
    """
    one_minus_ratio, _ = _one_minus_ratio_at_exit_mach(1.0, friction_parameter, gamma)
    return 1.0 - one_minus_ratio


def solve_fanno(pressure_ratio: float, friction_parameter: float,
                gamma: float = 1.4) -> FannoSolution:
    """The exact Fanno solution (Eqs. 10-16) for ``r = p2/p0`` in (0, 1].

    At or below the critical ratio the pipe is choked: ``M2 = 1`` and the flow
    no longer grows. Above it, the exit Mach number is the root of the
    monotone ``r(M2) = r``, bracketed between its low-Mach estimate and 1.

    Parameters
    ----------
    pressure_ratio : float
        ``r = p2/p0``, [-], in (0, 1].
    friction_parameter : float
        ``K = 4 C_f L/d = lambda L/d`` (Eqs. 12, 14), [-], >= 0.
    gamma : float
        [-]

    Examples
    --------
    >>> sol = solve_fanno(0.9, 0.03567 * 1.0 / 0.018)
    >>> round(sol.exit_mach, 4), sol.choked
    (0.2304, False)
    >>> solve_fanno(0.1, 1.0).choked
    True
    """
    if not 0.0 < pressure_ratio <= 1.0:
        raise ValueError(f'pressure ratio {pressure_ratio!r} outside (0, 1]')
    if friction_parameter < 0.0:
        raise ValueError(f'friction parameter {friction_parameter!r} must be >= 0')
    if pressure_ratio == 1.0:
        return FannoSolution(1.0, 0.0, 0.0, 0.0, False)
    target = 1.0 - pressure_ratio
    choke_gap, choke_inlet_mach = _one_minus_ratio_at_exit_mach(1.0, friction_parameter, gamma)
    if target >= choke_gap:
        return FannoSolution(pressure_ratio, choke_inlet_mach, 1.0,
                             normalized_mass_flow(choke_inlet_mach, gamma), True)

    def residual(exit_mach):
        return _one_minus_ratio_at_exit_mach(exit_mach, friction_parameter, gamma)[0] - target

    low_mach_estimate = math.sqrt(2.0 * target / (gamma * (1.0 + friction_parameter)))
    lower = min(0.5 * low_mach_estimate, 0.5)
    exit_mach = brentq(residual, lower, 1.0, xtol=1e-15, rtol=1e-14)
    _, inlet_mach = _one_minus_ratio_at_exit_mach(exit_mach, friction_parameter, gamma)
    return FannoSolution(pressure_ratio, inlet_mach, exit_mach,
                         normalized_mass_flow(inlet_mach, gamma), False)


class FannoFlowTable:
    """The fast path: the Fanno flow of one pipe tabulated against ``s = sqrt(1 - r)``.

    Knots are exact solutions at exit Mach numbers ``M2 = k/n`` (no root
    finding on ``r``), joined by cubic splines of ``phi(s)`` and ``M2(s)``
    clamped to the exact low-Mach slopes at ``s = 0`` and, for ``phi``, to
    zero slope at the choking point, where the flow stops growing. Evaluation
    (:func:`table_value`) is a bisection and a cubic, a few hundred times
    cheaper than :func:`solve_fanno`; the relative error on the flow is below
    1e-6 for ``K`` up to 200 with the default 160 knots (measured in
    ``test/test_fanno.py``).

    Parameters
    ----------
    friction_parameter : float
        ``K = lambda L/d``, [-], >= 0.
    gamma : float
        [-]
    knots : int
        Number of exit Mach intervals, >= 8.

    Attributes
    ----------
    knots : numpy.ndarray
        ``s`` at the knots, increasing from 0 to the choking ``s``.
    flow_coefficients, mach_coefficients : numpy.ndarray
        Per interval, the cubic's coefficients in ``s - knots[i]``, lowest
        power first, shape ``(n + 1, 4)``: the last row, the constant choked
        value, holds beyond the last knot.
    """

    def __init__(self, friction_parameter: float, gamma: float = 1.4,
                 knots: int = DEFAULT_KNOTS):
        if knots < 8:
            raise ValueError(f'knots={knots!r}: need at least 8')
        exit_mach = np.linspace(0.0, 1.0, knots + 1)
        s = np.zeros_like(exit_mach)
        phi = np.zeros_like(exit_mach)
        for k, mach in enumerate(exit_mach[1:], start=1):
            one_minus_ratio, inlet_mach = _one_minus_ratio_at_exit_mach(
                float(mach), friction_parameter, gamma)
            s[k] = math.sqrt(one_minus_ratio)
            phi[k] = normalized_mass_flow(inlet_mach, gamma)
        self.friction_parameter = friction_parameter
        self.gamma = gamma
        self.critical_pressure_ratio = 1.0 - s[-1] ** 2
        self.choked_normalized_mass_flow = float(phi[-1])
        # End conditions: at s = 0 the exact low-Mach slopes (phi -> s sqrt(2/(1+K)),
        # M2 -> s sqrt(2/(gamma (1+K)))), so the table keeps its relative accuracy
        # down to r -> 1; at the choking point phi stops growing (zero slope).
        flow_slope_at_rest = math.sqrt(2.0 / (1.0 + friction_parameter))
        mach_slope_at_rest = flow_slope_at_rest / math.sqrt(gamma)
        flow_spline = CubicSpline(s, phi, bc_type=((1, flow_slope_at_rest), (1, 0.0)))
        mach_spline = CubicSpline(s, exit_mach, bc_type=((1, mach_slope_at_rest), 'not-a-knot'))
        self.knots = s
        self.flow_coefficients = _with_constant_tail(flow_spline.c, phi[-1])
        self.mach_coefficients = _with_constant_tail(mach_spline.c, 1.0)

    def normalized_mass_flow(self, s: float) -> float:
        """``phi`` at ``s = sqrt(1 - p2/p0)`` in [0, 1]; constant once choked."""
        return table_value(self.knots, self.flow_coefficients, s)

    def exit_mach(self, s: float) -> float:
        """``M2`` at ``s = sqrt(1 - p2/p0)``; 1 once choked."""
        return min(table_value(self.knots, self.mach_coefficients, s), 1.0)


def _with_constant_tail(spline_coefficients, end_value):
    """Spline coefficients lowest power first, one row per interval, plus the constant tail."""
    rows = np.asarray(spline_coefficients)[::-1].T
    return np.ascontiguousarray(np.vstack([rows, [end_value, 0.0, 0.0, 0.0]]))


@kernel(inline=True)
def table_value(knots, coefficients, s):
    """A tabulated function of :class:`FannoFlowTable` at ``s`` >= 0.

    Parameters
    ----------
    knots : array, shape (n + 1,)
    coefficients : array, shape (n + 1, 4)
        Cubic per interval in ``s - knots[i]``, lowest power first; the last
        row is the constant beyond ``knots[n]``.
    s : float
    """
    i, t = table_interval(knots, s)
    return (coefficients[i, 0] + t * (coefficients[i, 1]
            + t * (coefficients[i, 2] + t * coefficients[i, 3])))


@kernel(inline=True)
def table_interval(knots, s):
    """``(i, s - knots[i])``: the interval of a :class:`FannoFlowTable` that holds ``s``."""
    i = max(np.searchsorted(knots, s, side='right') - 1, 0)
    return i, s - knots[i]


@kernel(inline=True)
def table_interval_from(knots, s, guess):
    """:func:`table_interval`, the interval ``guess`` tried first (the same interval: the
    last knot at or below ``s``): a caller whose ``s`` moves little between calls keeps
    the last one and mostly pays two compares, not a search."""
    last = knots.shape[0] - 1
    if 0 <= guess <= last and knots[guess] <= s and (guess == last or s < knots[guess + 1]):
        return guess, s - knots[guess]
    return table_interval(knots, s)


@kernel(inline=True)
def table_value_and_slope(knots, coefficients, s):
    """:func:`table_value` at ``s`` >= 0 (the same number, to the last bit) and its
    derivative in ``s`` (0 beyond the last knot)."""
    i, t = table_interval(knots, s)
    return table_cubic(coefficients, i, t)


@kernel(inline=True)
def table_cubic(coefficients, i, t):
    """Interval ``i``'s cubic at ``t = s - knots[i]``, and its slope."""
    c0, c1, c2, c3 = (coefficients[i, 0], coefficients[i, 1], coefficients[i, 2],
                      coefficients[i, 3])
    return c0 + t * (c1 + t * (c2 + t * c3)), c1 + t * (2.0 * c2 + 3.0 * t * c3)


@lru_cache(maxsize=64)
def fanno_flow_table(friction_parameter: float, gamma: float = 1.4,
                     knots: int = DEFAULT_KNOTS) -> FannoFlowTable:
    """A shared :class:`FannoFlowTable` per pipe (tables are immutable once built)."""
    return FannoFlowTable(friction_parameter, gamma, knots)
