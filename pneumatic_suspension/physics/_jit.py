"""The one place where the physics is compiled.

Functions marked ``@kernel`` are plain Python that numba compiles to machine
code on first call (nopython mode) and caches on disk, so that a real-time
step costs microseconds instead of tens of microseconds of interpreter
overhead. They take and return floats and numpy arrays only; called from
Python they behave like the Python functions they are. Setting the
environment variable ``NUMBA_DISABLE_JIT=1`` runs them uncompiled (for a
debugger or a coverage tool).
"""
from numba import njit


def kernel(function):
    """Compile ``function`` with numba (nopython, cached on disk)."""
    return njit(cache=True)(function)
