"""Orifices and valves of the vehicle's circuit: the ISO 6358 flow law and what opens it.

ISO 6358 characterises a pneumatic restriction by its sonic conductance
``C`` [m^3/(s Pa)] and its critical pressure ratio ``b`` [-]. With
``r = p_out / p_in`` (absolute pressures), reference conditions ``rho_ref``,
``T_ref``, and the law as Sanville proposed it (Simscape's "Orifice ISO 6358",
MapleSim's "AirOrificeISO6358")::

    choked,   r <= b:           q = C rho_ref p_in sqrt(T_ref / T_in)
    subsonic, b < r < r_lam:    q = C rho_ref p_in sqrt(T_ref / T_in) sqrt(1 - ((r - b)/(1 - b))^2)
    laminar,  r >= r_lam:       q = k (1 - r) p_in sqrt(T_ref / T_in),
                                k = C rho_ref sqrt(1 - ((r_lam - b)/(1 - b))^2) / (1 - r_lam)

The laminar branch joins the subsonic one continuously at ``r_lam`` and
makes the slope at rest finite (the square root's is infinite), which the
implicit stepper needs where the flow reverses. The flow goes from the
higher to the lower pressure; the law is antisymmetric. ISO 6358's
reference conditions (ANR) are 100 kPa and 20 degC, ``rho_ref = 1.185
kg/m^3`` at ``T_ref = 293.15 K``.

Valves are the same law times an opening in [0, 1] (:func:`ramp`: a smooth
ramp, so no step in the flow stalls or chatters the implicit stepper):

* a **check valve** opens from its cracking pressure difference over a band;
* a **differential pressure valve** is two opposed check valves;
* a **leak** (a burst, a failed seal) opens at a time, over a rise time.
"""
import math

from .._jit import kernel

#: ISO 6358 reference conditions (ANR): air density [kg/m^3] at the reference temperature [K].
ISO6358_REFERENCE_DENSITY = 1.185
ISO6358_REFERENCE_TEMPERATURE = 293.15
#: Pressure ratio where the laminar branch begins (Simscape's default; 0.995 to 0.999).
DEFAULT_LAMINAR_RATIO = 0.999
#: The critical ratio of an ideal nozzle, (2/(gamma+1))^(gamma/(gamma-1)) for air.
IDEAL_NOZZLE_CRITICAL_RATIO = 0.528


@kernel
def iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_in, T_in, p_out):
    """ISO 6358 mass flow [kg/s] from ``p_in`` to ``p_out <= p_in`` [Pa], inlet at ``T_in`` [K].

    Examples
    --------
    A 4 mm nozzle (``C = 0.156 C_d d^2`` l/(s bar), ``C_d = 0.8``: 2.0e-8
    m^3/(s Pa)) from 7 bar at 20 degC, choked, passes ``C rho_ref p_in``:

    >>> C = 0.156 * 0.8 * 4.0 ** 2 * 1e-3 / 1e5
    >>> round(iso6358_forward_flow(C, 0.528, 1.185, 293.15, 0.999, 7e5, 293.15, 1e5), 5)
    0.01656
    >>> round(1.185 * C * 7e5, 5)
    0.01656
    """
    if p_in <= 0.0:
        return 0.0
    r = p_out / p_in
    choked = C * rho_ref * p_in * math.sqrt(T_ref / T_in)
    if r <= b:
        return choked
    if r < r_lam:
        u = (r - b) / (1.0 - b)
        return choked * math.sqrt(1.0 - u * u)
    u = (r_lam - b) / (1.0 - b)
    return choked * math.sqrt(1.0 - u * u) * (1.0 - r) / (1.0 - r_lam)


@kernel
def iso6358_flow(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b, T_b):
    """ISO 6358 mass flow from chamber a to chamber b [kg/s], either way (antisymmetric).

    Examples
    --------
    >>> args = (2e-8, 0.5, 1.185, 293.15, 0.999)
    >>> iso6358_flow(*args, 5e5, 293.0, 4e5, 293.0) == -iso6358_flow(*args, 4e5, 293.0, 5e5, 293.0)
    True
    >>> iso6358_flow(*args, 4e5, 293.0, 4e5, 293.0)
    0.0
    """
    if p_a >= p_b:
        return iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b)
    return -iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_b, T_b, p_a)


@kernel
def ramp(x, start, width):
    """A smooth opening in [0, 1]: 0 below ``start``, 1 above ``start + width``, C1 between.

    The cubic ``3u^2 - 2u^3`` of ``u = (x - start)/width``: no step, no kink.

    Examples
    --------
    >>> ramp(0.0, 1.0, 2.0), ramp(2.0, 1.0, 2.0), ramp(5.0, 1.0, 2.0)
    (0.0, 0.5, 1.0)
    """
    if x <= start:
        return 0.0
    if width <= 0.0 or x >= start + width:
        return 1.0
    u = (x - start) / width
    return u * u * (3.0 - 2.0 * u)


@kernel
def check_valve_flow(C, b, rho_ref, T_ref, r_lam, cracking, band, p_a, T_a, p_b, T_b):
    """Flow a to b [kg/s] of a check valve: only from a, once ``p_a - p_b`` passes ``cracking``.

    The opening ramps over ``band`` [Pa] above the cracking pressure
    difference ``cracking`` [Pa].
    """
    opening = ramp(p_a - p_b, cracking, band)
    if opening == 0.0:
        return 0.0
    return opening * iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b)


@kernel
def differential_valve_flow(C, b, rho_ref, T_ref, r_lam, cracking, band, p_a, T_a, p_b, T_b):
    """Flow a to b [kg/s] of a differential pressure valve: two opposed check valves.

    Nothing passes while ``|p_a - p_b| <= cracking``; above, the higher side
    feeds the lower one.
    """
    return (check_valve_flow(C, b, rho_ref, T_ref, r_lam, cracking, band, p_a, T_a, p_b, T_b)
            - check_valve_flow(C, b, rho_ref, T_ref, r_lam, cracking, band, p_b, T_b, p_a, T_a))


def sonic_conductance_of_nozzle(diameter_m: float, discharge_coefficient: float,
                                gamma: float = 1.4, gas_constant: float = 287.058) -> float:
    """``C`` [m^3/(s Pa)] of a nozzle of diameter ``d`` [m] and discharge coefficient ``C_d``.

    Equating the choked flows, ``C_d A p sqrt(gamma/(R T)) (2/(gamma+1))^((gamma+1)/(2(gamma-1)))
    = C rho_ref p sqrt(T_ref/T)``. For air about ``0.156 C_d d^2`` l/(s bar) with ``d``
    in mm (1 m^3/(s Pa) = 1e8 l/(s bar)).

    Examples
    --------
    >>> round(sonic_conductance_of_nozzle(4e-3, 0.8) * 1e8, 3)     # l/(s bar)
    2.002
    >>> round(0.156 * 0.8 * 4.0 ** 2, 3)
    1.997
    """
    area = math.pi * diameter_m ** 2 / 4.0
    choked_factor = math.sqrt(gamma / gas_constant) * (2.0 / (gamma + 1.0)) ** (
        (gamma + 1.0) / (2.0 * (gamma - 1.0)))
    return discharge_coefficient * area * choked_factor / (
        ISO6358_REFERENCE_DENSITY * math.sqrt(ISO6358_REFERENCE_TEMPERATURE))


#: The opening [-] over which a levelling valve's hysteresis engages: C1, not a switch.
HYSTERESIS_ENGAGED_AT = 0.05


@kernel
def levelling_command(height_error, dead_band, span, hysteresis=0.0, opening=0.0):
    """The signed opening a levelling valve asks for: +1 fill, -1 vent, 0 inside its dead band.

    ``height_error`` [m] is the crushing of its sensing point from its set
    height (positive: the car sits low). Beyond ``dead_band`` [m] the
    command rises smoothly (:func:`ramp`) to full over ``span`` [m]. With
    ``hysteresis`` [m], the dead band of the side the valve is open on
    (its ``opening``, [-1, 1]) narrows by that much as the opening grows to
    :data:`HYSTERESIS_ENGAGED_AT`: the valve opens at the dead band's edge
    and closes only ``hysteresis`` inside it.

    Examples
    --------
    >>> levelling_command(0.002, 0.005, 0.01), levelling_command(0.02, 0.005, 0.01)
    (0.0, 1.0)
    >>> levelling_command(-0.01, 0.005, 0.01)
    -0.5

    4 mm low, inside a 5 mm dead band: a closed valve stays closed, one
    filling with 3 mm of hysteresis keeps filling (until 2 mm):

    >>> closed = levelling_command(0.004, 0.005, 0.01, 0.003, 0.0)
    >>> filling = levelling_command(0.004, 0.005, 0.01, 0.003, 0.5)
    >>> closed, round(filling, 3)
    (0.0, 0.104)
    """
    fill_band = dead_band - hysteresis * ramp(opening, 0.0, HYSTERESIS_ENGAGED_AT)
    vent_band = dead_band - hysteresis * ramp(-opening, 0.0, HYSTERESIS_ENGAGED_AT)
    return ramp(height_error, fill_band, span) - ramp(-height_error, vent_band, span)


@kernel
def levelling_valve_flows(C, b, rho_ref, T_ref, r_lam, opening, p_res, T_res, p_bel, T_bel,
                          p_atm):
    """``(fill, vent)`` [kg/s] of a levelling valve at ``opening`` in [-1, 1].

    Open on the low side (``opening > 0``) it passes air from the reservoir
    into the bellow, on the high side (``< 0``) from the bellow to the
    atmosphere, each through the ISO 6358 law of its opening's conductance
    and only downhill (the valve's own check valves).
    """
    fill, vent = 0.0, 0.0
    if opening > 0.0 and p_res > p_bel:
        fill = opening * iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_res, T_res, p_bel)
    elif opening < 0.0 and p_bel > p_atm:
        vent = -opening * iso6358_forward_flow(C, b, rho_ref, T_ref, r_lam, p_bel, T_bel, p_atm)
    return fill, vent


# -- gradients, for the stepper's Jacobian (circuit_jacobian) ------------------------------
# Each returns the flow and its partial derivatives, exactly (the laws above are
# piecewise smooth; at a branch's edge the one-sided slope of the branch taken).

@kernel
def ramp_slope(x, start, width):
    """``d ramp(x, start, width) / dx`` (:func:`ramp`), [1/unit of x]."""
    if x <= start or width <= 0.0 or x >= start + width:
        return 0.0
    u = (x - start) / width
    return 6.0 * u * (1.0 - u) / width


@kernel
def iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_in, T_in, p_out):
    """``(q, dq/dp_in, dq/dT_in, dq/dp_out)`` of :func:`iso6358_forward_flow`.

    Examples
    --------
    Choked, the flow is proportional to ``p_in`` and to ``T_in^(-1/2)``:

    >>> q, dp_in, dT_in, dp_out = iso6358_forward_gradient(2e-8, 0.5, 1.185, 293.15, 0.999,
    ...                                                    7e5, 293.15, 1e5)
    >>> round(dp_in * 7e5 / q, 12), dT_in == -0.5 * q / 293.15, dp_out
    (1.0, True, 0.0)
    """
    if p_in <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    # The flow as iso6358_forward_flow computes it, to the last bit.
    r = p_out / p_in
    choked = C * rho_ref * p_in * math.sqrt(T_ref / T_in)
    per_pascal = choked / p_in                               # d choked / d p_in
    if r <= b:
        q, d_in, d_out = choked, per_pascal, 0.0
    elif r < r_lam:
        u = (r - b) / (1.0 - b)
        root = math.sqrt(1.0 - u * u)
        d_root = -u / (root * (1.0 - b))                     # d root / d r
        q = choked * root
        d_in, d_out = per_pascal * (root - d_root * r), per_pascal * d_root
    else:
        u = (r_lam - b) / (1.0 - b)
        q = choked * math.sqrt(1.0 - u * u) * (1.0 - r) / (1.0 - r_lam)
        slope = per_pascal * math.sqrt(1.0 - u * u) / (1.0 - r_lam)
        d_in, d_out = slope, -slope
    return q, d_in, -0.5 * q / T_in, d_out


@kernel
def iso6358_gradient(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b, T_b):
    """``(q, dq/dp_a, dq/dT_a, dq/dp_b, dq/dT_b)`` of :func:`iso6358_flow`, a to b."""
    if p_a >= p_b:
        q, d_in, d_T, d_out = iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_a, T_a,
                                                       p_b)
        return q, d_in, d_T, d_out, 0.0
    q, d_in, d_T, d_out = iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_b, T_b, p_a)
    return -q, -d_out, 0.0, -d_in, -d_T


@kernel
def check_valve_gradient(C, b, rho_ref, T_ref, r_lam, cracking, band, p_a, T_a, p_b, T_b):
    """``(q, dq/dp_a, dq/dT_a, dq/dp_b, dq/dT_b)`` of :func:`check_valve_flow`."""
    opening = ramp(p_a - p_b, cracking, band)
    slope = ramp_slope(p_a - p_b, cracking, band)
    if opening == 0.0 and slope == 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    f, d_in, d_T, d_out = iso6358_forward_gradient(C, b, rho_ref, T_ref, r_lam, p_a, T_a, p_b)
    return (opening * f, slope * f + opening * d_in, opening * d_T,
            -slope * f + opening * d_out, 0.0)


@kernel
def differential_valve_gradient(C, b, rho_ref, T_ref, r_lam, cracking, band, p_a, T_a, p_b,
                                T_b):
    """``(q, dq/dp_a, dq/dT_a, dq/dp_b, dq/dT_b)`` of :func:`differential_valve_flow`."""
    q1, a1, ta1, b1, tb1 = check_valve_gradient(C, b, rho_ref, T_ref, r_lam, cracking, band,
                                                p_a, T_a, p_b, T_b)
    q2, b2, tb2, a2, ta2 = check_valve_gradient(C, b, rho_ref, T_ref, r_lam, cracking, band,
                                                p_b, T_b, p_a, T_a)
    return q1 - q2, a1 - a2, ta1 - ta2, b1 - b2, tb1 - tb2


@kernel
def levelling_command_slope(height_error, dead_band, span, hysteresis, opening):
    """``d levelling_command / d opening`` (its hysteresis makes it depend on the opening)."""
    if hysteresis == 0.0:
        return 0.0
    fill_band = dead_band - hysteresis * ramp(opening, 0.0, HYSTERESIS_ENGAGED_AT)
    vent_band = dead_band - hysteresis * ramp(-opening, 0.0, HYSTERESIS_ENGAGED_AT)
    return hysteresis * (
        ramp_slope(height_error, fill_band, span) * ramp_slope(opening, 0.0,
                                                               HYSTERESIS_ENGAGED_AT)
        + ramp_slope(-height_error, vent_band, span) * ramp_slope(-opening, 0.0,
                                                                  HYSTERESIS_ENGAGED_AT))
