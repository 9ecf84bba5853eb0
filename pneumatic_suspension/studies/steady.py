"""Steady characteristics of one pipe between two reservoirs (the paper's Fig. 6).

The exact Fanno solution (Eqs. 10-16) against the incompressible law (Eq. 7)
over the pressure ratio ``p2/p0``, at the stagnation state of the upstream
reservoir. Both reservoirs are at the same temperature.
"""
import numpy as np

from ..physics.components.pipe import IncompressiblePipeFlow, PipeGeometry
from ..physics.laws.fanno import critical_pressure_ratio, solve_fanno
from ..physics.laws.gas import PerfectGas


def pressure_ratios(points: int) -> np.ndarray:
    """``points`` ratios in (0, 1], denser near 1 where the flow rises steeply."""
    if points < 2:
        raise ValueError(f'points={points!r}: need at least 2')
    u = np.linspace(0.0, 1.0, points)
    return 1.0 - (1.0 - 0.01) * u ** 2      # from 1 (no flow) down to 0.01


def steady_characteristic(pipe: PipeGeometry, gas: PerfectGas, upstream_pressure_Pa: float,
                          upstream_temperature_K: float, ratios) -> dict:
    """The ``--json`` entry of one pipe: critical ratio and one point per pressure ratio.

    Parameters
    ----------
    pipe : PipeGeometry
    gas : PerfectGas
    upstream_pressure_Pa : float
        Stagnation pressure ``p0`` of the upstream reservoir, [Pa].
    upstream_temperature_K : float
        ``T0``, [K]; the downstream reservoir has the same temperature.
    ratios : iterable of float
        ``p2/p0`` values in (0, 1].
    """
    incompressible = IncompressiblePipeFlow(pipe, gas)
    p0, T0 = upstream_pressure_Pa, upstream_temperature_K
    points = []
    for r in ratios:
        r = float(r)
        fanno = solve_fanno(r, pipe.friction_parameter, gas.gamma)
        points.append({
            'pressure_ratio': r,
            'mass_flow_incompressible_kg_s': incompressible.algebraic(p0, T0, r * p0, T0),
            'mass_flow_fanno_kg_s': fanno.mass_flow(p0, T0, pipe.area, gas.R),
            'mach_exit_fanno': fanno.exit_mach,
            'choked': fanno.choked,
        })
    return {
        'pipe_length_m': pipe.length_m,
        'pipe_diameter_m': pipe.diameter_m,
        'friction_factor': pipe.friction_factor,
        'friction_parameter': pipe.friction_parameter,
        'critical_pressure_ratio': critical_pressure_ratio(pipe.friction_parameter, gas.gamma),
        'points': points,
    }
