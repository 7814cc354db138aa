"""Angle conventions: the project's single ``wrap_angle``.

Angles are in radians, counter-clockwise positive, and wrapped to the half-open interval
[−π, π) (SPEC §2).
"""

import numpy as np

__all__ = ["wrap_angle"]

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
    r = np.mod(a + np.pi, _TWO_PI) - np.pi
    # np.mod may round up to 2π for tiny negative arguments: keep the interval half-open.
    r = np.where(r >= np.pi, r - _TWO_PI, r)
    return float(r) if r.ndim == 0 else r
