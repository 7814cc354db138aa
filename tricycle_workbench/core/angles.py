"""Angle conventions: the project's single ``wrap_angle``.

Angles are in radians, counter-clockwise positive, and wrapped to the half-open interval
[−π, π) (SPEC §2). :func:`wrap_scalar` is the same wrap for one float inside the compiled
(numba) kernels, and :func:`wrap_angle` uses it for small arrays: one formula.
"""

import math

import numpy as np

from tricycle_workbench.core.jit import kernel

__all__ = ["wrap_angle", "wrap_scalar"]

_TWO_PI = 2.0 * np.pi


def wrap_angle(angle):
    """Wrap angles to [−π, π).

    Parameters
    ----------
    angle : float or array_like
        Angle(s) [rad].

    Returns
    -------
    float or ndarray
        The same angle(s) [rad] in [−π, π); a Python float for scalar input.

    Examples
    --------
    >>> wrap_angle(np.pi)
    -3.141592653589793
    """
    a = np.asarray(angle, dtype=float)
    if a.size >= _LARGE:
        return _wrap_large(a)
    r = np.empty(a.shape)
    _wrap_kernel(np.ascontiguousarray(a).reshape(-1), r.reshape(-1))
    return float(r) if r.ndim == 0 else r


@kernel
def wrap_scalar(angle):
    """:func:`wrap_angle` of one float, for compiled kernels (numba, ``njit``) [rad].

    ``np.mod(angle + π, 2π) − π`` (the floored remainder, as numpy and Python compute it:
    ``fmod``, plus 2π for a negative remainder, +0.0 for a zero one), then 2π less where
    that rounds up to π: the interval stays half-open.
    """
    r = (angle + math.pi) % _TWO_PI - math.pi
    return r - _TWO_PI if r >= math.pi else r


@kernel
def _wrap_kernel(a, out):
    for i in range(a.shape[0]):
        out[i] = wrap_scalar(a[i])


#: Array size from which :func:`_wrap_large` costs less than ``np.mod`` (about 16 ns per
#: element here, against a few passes of comparisons and additions, plus their calls).
_LARGE = 1024


def _wrap_large(x):
    """:func:`wrap_angle` of a large array, bit for bit, without ``np.mod`` where it is exact.

    With a = x + π, ``np.mod(a, 2π)`` is: a itself for a in [0, 2π); a + 2π for a in [−2π, 0)
    (``fmod`` returns a, and np.mod adds 2π: the same single rounding); a − 2π for a in
    [2π, 4π) (``fmod``'s result, exact by Sterbenz's lemma, no adjustment). A zero stays
    +0.0 both ways (−0.0 + 0.0 = +0.0, and np.mod returns +0.0 for a zero remainder). Rows
    outside [−2π, 4π), and NaN, take ``np.mod`` itself.
    """
    with np.errstate(invalid="ignore"):
        a = x + np.pi
        k = (a < 0.0).astype(float)
        k -= a >= _TWO_PI
        k *= _TWO_PI
        far = ~(a >= -_TWO_PI)
        far |= ~(a < 2.0 * _TWO_PI)
        a += k
        if far.any():
            i = np.flatnonzero(far)
            a.reshape(-1)[i] = np.mod(x.reshape(-1)[i] + np.pi, _TWO_PI)  # a: a new array
        a -= np.pi
        np.subtract(a, _TWO_PI, out=a, where=a >= np.pi)
    return a
