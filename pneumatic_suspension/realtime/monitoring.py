"""Watching a run for what a single step cannot show: heating that the wall exchange never catches.

The pipe dissipates the bellow's work into the air, the wall takes heat out
at ``h A (T - T_wall)``. Where the dissipation grows with the temperature
faster than the wall's loss does, or where the wall takes nothing (``h =
0``), the air heats without bound. (The closed airspring heats at constant
density; the motion imposes the same pressure ratios, at which the pipe
passes ``q ~ p / sqrt(T) ~ sqrt(T)`` against a drop ``~ p ~ T``: a
dissipation growing like ``T^1.5``.) The paper's 10 Hz test with ``h = 10
W/(m^2 K)`` climbs past 5000 degC in a minute, where ``h = 100`` settles at
80 degC. A settling run heats a little less in each window than in the one
before (the excess ``D - Q`` decays with the thermal time constant); a
runaway heats as much or more. :class:`ThermalRunawayMonitor` watches the window means of the air
temperatures for that.
"""
from typing import Optional


class ThermalRunawayMonitor:
    """Warns when the air heats in each of several consecutive windows at least as much as before.

    Parameters
    ----------
    window_s : float
        Length of the averaging window, [s] of simulated time; a few
        excitation periods at least.
    windows : int
        How many consecutive non-decreasing rises make a runaway.
    min_rise_K : float
        Rises smaller than this, [K] per window, are a settled run's noise.

    Examples
    --------
    Adiabatic air heating by 1 K per second, sampled every 10 ms:

    >>> monitor = ThermalRunawayMonitor(window_s=1.0, windows=3)
    >>> warnings = [monitor.update(k * 0.01, {'bellow': 293.0 + 0.01 * k}) for k in range(500)]
    >>> [w for w in warnings if w][0]
    'thermal runaway: the bellow air heated 1 K in each of the last 3 windows of 1 s, not less each time, now 296 K (23 degC): the wall exchange does not take the dissipation; raise heat_transfer_coefficient_W_m2K or ease the excitation'
    """

    def __init__(self, window_s: float = 2.0, windows: int = 3, min_rise_K: float = 0.5):
        if not window_s > 0.0:
            raise ValueError(f'window_s={window_s!r}: expected > 0')
        self.window_s = window_s
        self.windows = windows
        self.min_rise_K = min_rise_K
        self._window_start: Optional[float] = None
        self._sums: dict = {}
        self._count = 0
        self._means: list = []       # per window, {chamber: mean temperature [K]}

    def update(self, t: float, temperatures: dict) -> Optional[str]:
        """Add the air temperatures [K] by chamber at time ``t`` [s].

        Returns a warning sentence when a window closes in a runaway, else None.
        """
        if self._window_start is None:
            self._window_start = t
        if t - self._window_start >= self.window_s and self._count:
            self._means.append({name: total / self._count for name, total in self._sums.items()})
            del self._means[:-(self.windows + 1)]
            self._window_start, self._sums, self._count = t, {}, 0
            warning = self._verdict()
            if warning:
                return warning
        for name, value in temperatures.items():
            self._sums[name] = self._sums.get(name, 0.0) + value
        self._count += 1
        return None

    def _verdict(self) -> Optional[str]:
        if len(self._means) <= self.windows:
            return None
        for name in self._means[-1]:
            series = [means[name] for means in self._means]
            rises = [b - a for a, b in zip(series, series[1:])]
            # "Not less": within 1 %, the noise of window means over a
            # fractional number of excitation periods.
            if all(rise > self.min_rise_K for rise in rises) and all(
                    later >= 0.99 * earlier for earlier, later in zip(rises, rises[1:])):
                return (f'thermal runaway: the {name} air heated {min(rises):.3g} K in each of '
                        f'the last {self.windows} windows of {self.window_s:g} s, not less each '
                        f'time, now {series[-1]:.0f} K ({series[-1] - 273.15:.0f} degC): the '
                        'wall exchange does not take the dissipation; raise '
                        'heat_transfer_coefficient_W_m2K or ease the excitation')
        return None
