"""The project's one way to compile a kernel (numba), and its settings.

A kernel is a row-by-row loop that replaces many small numpy operations (ARCHITECTURE.md,
"Compiled kernels"): ``nopython`` mode, no GIL held, numpy's floating-point error model (a
division by zero gives inf or NaN, never an exception), and compiled machine code cached on
disk so that a new process loads it instead of compiling again. ``nan_max``, ``nan_min``
and ``nan_clip`` are numpy's ``maximum``, ``minimum`` and ``clip`` for the kernels.
"""

import numba

__all__ = ["kernel", "nan_clip", "nan_max", "nan_min"]

_OPTIONS = {"nogil": True, "error_model": "numpy"}


def kernel(func):
    """Compile ``func`` as a kernel (``numba.njit``) with a disk cache when one can be had.

    numba looks for a writable cache directory (beside the source, then the user's cache
    directory or ``NUMBA_CACHE_DIR``) when the function is decorated; where there is none (a
    read-only installation and home), the kernel is compiled in memory in each process
    instead of failing at import.

    Parameters
    ----------
    func : function
        Python function written in numba's ``nopython`` subset.

    Returns
    -------
    numba dispatcher
        Callable from Python and from other kernels.
    """
    try:
        return numba.njit(cache=True, **_OPTIONS)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return numba.njit(**_OPTIONS)(func)


@kernel
def nan_max(a, b):
    """``np.maximum`` of two floats inside a kernel (NaN if either is NaN)."""
    return a if (a >= b or a != a) else b


@kernel
def nan_min(a, b):
    """``np.minimum`` of two floats inside a kernel (NaN if either is NaN)."""
    return a if (a <= b or a != a) else b


@kernel
def nan_clip(v, lim):
    """``np.clip(v, −lim, lim)`` of one float inside a kernel (NaN stays NaN, −0.0 stays)."""
    if v < -lim:
        return -lim
    if v > lim:
        return lim
    return v
