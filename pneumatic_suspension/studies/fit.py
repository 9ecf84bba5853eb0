"""The equivalent mechanical model fitted to a sweep of a nonlinear one: the element to carry away.

Multibody codes take a spring-damper, not a pipe flow. The Berg-type
equivalent mechanical model (:class:`~.physics.monolithic.EquivalentMechanical`:
a spring ``k1`` in parallel with a spring ``k2`` in series with a mass ``M``
on a damper ``c |w'|^beta``) is fitted, by ``scipy.optimize.least_squares``,
to the dynamic stiffness and loss angle that a sweep of the nonlinear model
(a pipe model and its chambers) gives over frequencies and amplitudes. The
start is the model's own linearisation of the geometry
(:meth:`~.physics.monolithic.BergParameters.from_geometry`); the parameters
are fitted in logarithms (positive, of very different scales); each
iteration's finite-difference Jacobian is one batch of sweeps (the trial
and its perturbed parameters stepped together). The result is a
configuration a multibody code (or this package) takes as it is.
"""
from dataclasses import dataclass
import math
from typing import Mapping, Optional, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..configuration import SCHEMA, validate
from .sweep import Settling, SweepPoint, run_sweep

#: The fitted keys (the damper's exponent stays the configuration's).
FITTED = ('equivalent_mechanical.parallel_stiffness_N_m',
          'equivalent_mechanical.series_stiffness_N_m', 'equivalent_mechanical.mass_kg',
          'equivalent_mechanical.damping_coefficient')
#: Loss-angle error [deg] weighed as a stiffness error of one (100 %).
LOSS_ANGLE_SCALE_DEG = 30.0


@dataclass
class FitResult:
    """The fitted parameters, the fit's errors, and every point's target and fit."""

    parameters: dict          # key -> value, the FITTED keys
    start: dict               # the linearisation the fit started from
    stiffness_rms_error: float      # relative [-]
    loss_angle_rms_error_deg: float
    points: list              # (frequency [Hz], amplitude [m], target k, fit k, target, fit loss)
    evaluations: int


def _start(raw: dict, overrides: dict) -> dict:
    """The equivalent mechanical parameters of the configuration (its linearisation)."""
    from ..configuration import build_model
    model = build_model(validate(raw, {**overrides, 'model': 'equivalent_mechanical'}))
    berg = model.berg
    return dict(zip(FITTED, (berg.parallel_stiffness_N_m, berg.series_stiffness_N_m,
                             berg.mass_kg, berg.damping_coefficient)))


def _bounds() -> tuple:
    """The fitted keys' ranges, in logarithms."""
    keys = {key.path: key for key in SCHEMA}
    low = [math.log(max(keys[k].minimum or 1e-12, 1e-12)) for k in FITTED]
    high = [math.log(keys[k].maximum) if keys[k].maximum else math.inf for k in FITTED]
    return low, high


def _curves(raw, overrides, trials: Sequence[np.ndarray], targets, cycles, step_s) -> np.ndarray:
    """``(trials x points x 2)``: the equivalent model's stiffness and loss angle for each trial
    of (log) parameters, all trials of a frequency stepped together.

    Every trial runs the same number of cycles at a frequency (``cycles``: a number, or one
    per frequency): a trial that settled a cycle sooner than its neighbour would put a
    step of the tolerance's size into the finite differences of the Jacobian.
    """
    points = [SweepPoint('equivalent_mechanical', f, a,
                         tuple(zip(FITTED, np.exp(trial).tolist())))
              for trial in trials for f, a, _, _ in targets]
    counts = [cycles[p.frequency_Hz] if isinstance(cycles, Mapping) else cycles for p in points]
    results = [None] * len(points)
    for count in set(counts):
        indices = [i for i, c in enumerate(counts) if c == count]
        for i, result in zip(indices, run_sweep(raw, [points[i] for i in indices],
                                                Settling.fixed(count), step_s, overrides)):
            results[i] = result
    values = np.array([[r.row['dynamic_stiffness_N_m'], r.row['loss_angle_deg']]
                       for r in results], dtype=float)
    return values.reshape(len(trials), len(targets), 2)


def _residuals(curves: np.ndarray, targets) -> np.ndarray:
    """Relative stiffness errors, then loss-angle errors over LOSS_ANGLE_SCALE_DEG."""
    k = np.array([t[2] for t in targets])
    loss = np.array([t[3] for t in targets])
    return np.concatenate([(curves[:, 0] - k) / k,
                           (curves[:, 1] - loss) / LOSS_ANGLE_SCALE_DEG])


def fit_equivalent_mechanical(raw: dict, targets: Sequence[tuple], cycles=3,
                              step_s: float = 1e-3, overrides: Optional[dict] = None,
                              max_evaluations: int = 30) -> FitResult:
    """Fit :data:`FITTED` to ``targets``: ``(frequency [Hz], amplitude [m], stiffness [N/m],
    loss angle [deg])`` of a sweep of the nonlinear model (:func:`.sweep.run_sweep`).

    ``cycles``: the periods of each of the equivalent model's points, a number or one per
    frequency (those the sweep's points needed to settle, say)."""
    overrides = dict(overrides or {})
    start = _start(raw, overrides)
    x0 = np.log([start[k] for k in FITTED])
    low, high = _bounds()
    x0 = np.clip(x0, np.array(low) + 1e-9, np.array(high) - 1e-9)
    cache = {}

    def residuals(x):
        key = tuple(x)
        if key not in cache:
            cache[key] = _residuals(_curves(raw, overrides, [x], targets, cycles, step_s)[0],
                                    targets)
        return cache[key]

    def jacobian(x):
        # Forward differences, every perturbed trial in the same batch as the trial itself.
        delta = 1e-4
        trials = [x] + [x + delta * np.eye(len(x))[j] for j in range(len(x))]
        curves = _curves(raw, overrides, trials, targets, cycles, step_s)
        base = _residuals(curves[0], targets)
        cache[tuple(x)] = base
        return np.column_stack([(_residuals(curves[j + 1], targets) - base) / delta
                                for j in range(len(x))])

    solution = least_squares(residuals, x0, jac=jacobian, bounds=(low, high),
                             max_nfev=max_evaluations, x_scale='jac')
    fitted = dict(zip(FITTED, np.exp(solution.x).tolist()))
    curves = _curves(raw, overrides, [solution.x], targets, cycles, step_s)[0]
    k_error = (curves[:, 0] - [t[2] for t in targets]) / [t[2] for t in targets]
    loss_error = curves[:, 1] - [t[3] for t in targets]
    return FitResult(
        fitted, start, float(np.sqrt(np.mean(k_error ** 2))),
        float(np.sqrt(np.mean(loss_error ** 2))),
        [(f, a, k, float(fk), loss, float(fl))
         for (f, a, k, loss), (fk, fl) in zip(targets, curves)],
        solution.nfev)
