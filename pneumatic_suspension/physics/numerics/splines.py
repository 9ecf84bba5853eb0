"""scipy's piecewise-polynomial evaluation as a kernel: the same arithmetic, so the same
numbers, callable from compiled loops.

A spline from :mod:`scipy.interpolate` (``CubicHermiteSpline``, ``PchipInterpolator``) is
a ``PPoly``: its breaks ``x`` and its coefficients ``c`` (order x intervals, the highest
power first). scipy evaluates it in C: the interval by ``find_interval`` (``x[i] <= value
< x[i + 1]``, the last break closing the last interval), then ``evaluate_poly1``'s sum of
powers of ``value - x[i]``. :func:`ppoly_value` does the same operations in the same
order, so that a compiled loop (the ride's, a track's rails) gets scipy's numbers bit for
bit without calling back into Python; the interval is guessed from the first interval's
width and walked to (exact for any increasing breaks, and one step on a uniform grid).
"""
from .._jit import kernel


@kernel(inline=True)
def ppoly_interval(breaks, points, value):
    """The interval ``i`` with ``breaks[i] <= value < breaks[i + 1]`` among the first
    ``points`` breaks (the last interval for the last break and beyond, the first before
    the first): scipy's ``find_interval`` when it extrapolates."""
    last = points - 2
    if value >= breaks[last + 1]:
        return last
    interval = min(max(int((value - breaks[0]) / (breaks[1] - breaks[0])), 0), last)
    while interval > 0 and breaks[interval] > value:
        interval -= 1
    while interval < last and breaks[interval + 1] <= value:
        interval += 1
    return interval


@kernel(inline=True)
def ppoly_value(breaks, coefficients, points, value, derivative):
    """The ``derivative`` (0, 1, 2, ...) at ``value`` of the piecewise polynomial of
    ``breaks`` (its first ``points``) and ``coefficients`` (scipy's ``PPoly.c``, order x
    intervals), as scipy computes it.

    >>> import numpy as np
    >>> from scipy.interpolate import PchipInterpolator
    >>> curve = PchipInterpolator([-0.05, 0.0, 0.02, 0.05], [0.21, 0.2, 0.18, 0.17])
    >>> all(ppoly_value(curve.x, curve.c, 4, z, d) == curve(z, d)
    ...     for z in (-0.05, -0.01, 0.0, 0.033, 0.05) for d in (0, 1, 2))
    True
    """
    interval = ppoly_interval(breaks, points, value)
    s = value - breaks[interval]
    order = coefficients.shape[0]
    result, power = 0.0, 1.0
    for k in range(derivative, order):
        factor = 1.0
        for j in range(k, k - derivative, -1):
            factor *= j
        result = result + coefficients[order - k - 1, interval] * power * factor
        if k < order - 1:
            power *= s
    return result
