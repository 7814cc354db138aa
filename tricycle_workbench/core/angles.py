"""Angle conventions: the project's single ``wrap_angle``.

Angles are in radians, counter-clockwise positive, and wrapped to the half-open interval
[−π, π) (SPEC §2). :func:`wrap_scalar` is the same wrap for one float inside the compiled
(numba) kernels, and :func:`wrap_angle` uses it for small arrays: one formula;
:func:`mod_two_pi` is its remainder, ``np.mod(a, 2π)`` for kernels.
"""

import math

import numpy as np

from tricycle_workbench.core.jit import kernel

__all__ = ["mod_two_pi", "wrap_angle", "wrap_scalar"]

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
    that rounds up to π: the interval stays half-open. The remainder is :func:`mod_two_pi`'s,
    without ``fmod`` for every angle in [−3π, 3π) (every difference of two wrapped angles).
    """
    r = mod_two_pi(angle + math.pi) - math.pi
    return r - _TWO_PI if r >= math.pi else r


@kernel
def mod_two_pi(a):
    """``np.mod(a, 2π)`` of one float, for compiled kernels [rad]: for a in [−2π, 4π) it is
    a, a + 2π or a − 2π without ``fmod`` (:func:`_wrap_large`'s argument: the same single
    rounding, or an exact difference), elsewhere, and for NaN, the remainder itself."""
    if a >= 0.0 and a < _TWO_PI:
        return a + 0.0  # −0.0 becomes +0.0, as a zero remainder
    if a >= -_TWO_PI and a < 0.0:
        return a + _TWO_PI
    if a >= _TWO_PI and a < 2.0 * _TWO_PI:
        return a - _TWO_PI
    return a % _TWO_PI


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
