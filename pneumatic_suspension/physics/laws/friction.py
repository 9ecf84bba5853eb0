"""Pipe wall friction: the Darcy distributed loss coefficient ``lambda``.

The paper uses the fully rough limit of the Colebrook formula (Eq. 18); the
full Colebrook-White equation, which also depends on the Reynolds number, is
offered for smooth pipes and moderate Reynolds numbers.
"""
import math

from scipy.optimize import brentq

#: Reynolds number below which the flow is laminar whatever the roughness.
LAMINAR_REYNOLDS_LIMIT = 2300.0


def colebrook_fully_rough(relative_roughness: float) -> float:
    r"""Darcy friction factor of a fully rough pipe, the paper's Eq. 18.

    .. math:: \frac{1}{\sqrt{\lambda}} = -2.0 \log_{10}\left(\frac{\epsilon/D}{3.7}\right)

    (the paper prints ``1/lambda``; ``1/sqrt(lambda)`` is the Colebrook form
    and reproduces the paper's value).

    Parameters
    ----------
    relative_roughness : float
        Wall roughness over diameter ``epsilon/D``, [-], in (0, 0.1].

    Returns
    -------
    float
        Darcy distributed loss coefficient ``lambda``, [-].

    Examples
    --------
    Table 1 of the paper: 0.15 mm roughness in an 18 mm pipe.

    >>> round(colebrook_fully_rough(0.15e-3 / 18e-3), 5)
    0.03567
    """
    if not 0.0 < relative_roughness <= 0.1:
        raise ValueError(f'relative roughness {relative_roughness!r} outside (0, 0.1]')
    return (-2.0 * math.log10(relative_roughness / 3.7)) ** -2


def colebrook_white(reynolds: float, relative_roughness: float) -> float:
    r"""Darcy friction factor from the full Colebrook-White equation.

    .. math:: \frac{1}{\sqrt{\lambda}} = -2.0 \log_{10}\left(
              \frac{\epsilon/D}{3.7} + \frac{2.51}{Re \sqrt{\lambda}}\right)

    solved for ``lambda`` by bracketing root finding. Below
    :data:`LAMINAR_REYNOLDS_LIMIT` the Hagen-Poiseuille value ``64/Re`` is
    returned instead.

    Parameters
    ----------
    reynolds : float
        Reynolds number ``rho V D / mu``, [-], > 0.
    relative_roughness : float
        ``epsilon/D``, [-], in [0, 0.1].

    Examples
    --------
    >>> round(colebrook_white(1e5, 1e-4), 5)
    0.01851
    >>> colebrook_white(1000.0, 1e-3)
    0.064
    """
    if reynolds <= 0.0:
        raise ValueError(f'Reynolds number {reynolds!r} must be > 0')
    if not 0.0 <= relative_roughness <= 0.1:
        raise ValueError(f'relative roughness {relative_roughness!r} outside [0, 0.1]')
    if reynolds < LAMINAR_REYNOLDS_LIMIT:
        return 64.0 / reynolds

    def residual(inv_sqrt_lambda):
        return inv_sqrt_lambda + 2.0 * math.log10(
            relative_roughness / 3.7 + 2.51 * inv_sqrt_lambda / reynolds)

    return brentq(residual, 1.0, 50.0, xtol=1e-14) ** -2


def reynolds_number(mass_flow: float, diameter: float, viscosity: float) -> float:
    """Pipe Reynolds number from the mass flow: ``Re = 4 |q| / (pi d mu)``, [-].

    Parameters
    ----------
    mass_flow : float
        [kg/s]
    diameter : float
        [m]
    viscosity : float
        Dynamic viscosity, [Pa s].
    """
    return 4.0 * abs(mass_flow) / (math.pi * diameter * viscosity)
