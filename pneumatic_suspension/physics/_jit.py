"""The one place where the physics is compiled.

Functions marked ``@kernel`` are plain Python that numba compiles to machine
code on first call (nopython mode) and caches on disk, so that a real-time
step costs microseconds instead of tens of microseconds of interpreter
overhead. They take and return floats and numpy arrays only; called from
Python they behave like the Python functions they are. Setting the
environment variable ``NUMBA_DISABLE_JIT=1`` runs them uncompiled (for a
debugger or a coverage tool).

``@kernel(inline=True)`` marks a small function that takes arrays and is called
in the hot loops (a chamber's volume, a table's value, booking a flow): numba
inlines it into its callers. A call that is not inlined passes its arrays by
reference count (an atomic increment and decrement each), which cost more than
such a function's arithmetic: measured, a chamber's volume 34 ns a call, 13
inlined. Only small ones: inlining the big dispatchers too made the first
compilation take minutes.
"""
from numba import njit


def kernel(function=None, *, inline: bool = False):
    """Compile ``function`` with numba (nopython, cached on disk); ``inline``: into callers."""
    def compile_(f):
        return njit(cache=True, inline='always' if inline else 'never')(f)
    return compile_ if function is None else compile_(function)
