"""ToTal three-object triangulation (Pierlot & Van Droogenbroeck 2014), vectorised.

Implemented from the published description (IEEE T-RO 30(3):566–577, 2014, Algorithm 1):
shift the frame to R₂, compute the two cotangents T₁₂ = cot(θ₂ − θ₁), T₂₃ = cot(θ₃ − θ₂)
and the third one from the identity T₃₁ = (1 − T₁₂T₂₃)/(T₁₂ + T₂₃), form the modified
circle centres (x'_ij, y'_ij), the parameter k'₃₁ and the determinant D; then
P = R₂ + k'₃₁ (y'₁₂ − y'₂₃, x'₂₃ − x'₁₂)/D and ψ = atan2(R₁ − P) − θ₁. Cotangents of 0 or π
are clipped to ±1e8 as in the published code (P aligned with two reflectors). ``1/|D|`` is
the method's reliability figure; D = 0 on the critical circle (status ``STATUS_SINGULAR``).
"""

import numpy as np

from tricycle_workbench.validation.localizer.geometry import (
    ALIGN_TOL,
    check_inputs,
    clipped_cot,
    count_aligned,
    status_and_finish,
)

__all__ = ["SINGULAR_TOL", "reliability", "total", "total_core"]

#: |D| / (|R₁ − R₂|² + |R₃ − R₂|²) below which ToTal reports ``STATUS_SINGULAR`` (on the
#: critical circle to about 1e-5 of the reflector spacing).
SINGULAR_TOL = 1e-12


def total_core(reflectors, bearings, extras=False):
    """ToTal arithmetic without validation or status (the fast kernel).

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    bearings : ndarray, shape (N, 3)
        Bearings relative to the chassis axis [rad].

    extras : bool
        Also return the intermediates the hybrid method's screen reuses.

    Returns
    -------
    tuple
        ``(x, y, psi, D, scale2)``: pose of P [m, m, rad], the determinant D [m²] and
        |R₁ − R₂|² + |R₃ − R₂|² [m²] (to normalise D); with ``extras``
        also ``(sides2, t12, t23, t31, dist2sq, rmax2)``: the squared sides of the
        modified-centre triangle opposite each pair (= 4|C_a − C_b|², for the worst pair
        12, 23, 31) [m²], the three cotangents, |P − R₂|² [m²] and max |R_k − R₂|² [m²].
    """
    x1 = reflectors[:, 0, 0] - reflectors[:, 1, 0]
    y1 = reflectors[:, 0, 1] - reflectors[:, 1, 1]
    x3 = reflectors[:, 2, 0] - reflectors[:, 1, 0]
    y3 = reflectors[:, 2, 1] - reflectors[:, 1, 1]
    t12 = clipped_cot(bearings[:, 1] - bearings[:, 0])
    t23 = clipped_cot(bearings[:, 2] - bearings[:, 1])
    den = t12 + t23
    with np.errstate(divide="ignore", invalid="ignore"):
        t31 = (1.0 - t12 * t23) / den
    t31 = np.clip(np.nan_to_num(t31, nan=1e8, posinf=1e8, neginf=-1e8), -1e8, 1e8)
    x12 = x1 + t12 * y1
    y12 = y1 - t12 * x1
    x23 = x3 - t23 * y3
    y23 = y3 + t23 * x3
    x31 = (x3 + x1) + t31 * (y3 - y1)
    y31 = (y3 + y1) - t31 * (x3 - x1)
    k31 = x1 * x3 + y1 * y3 + t31 * (x1 * y3 - x3 * y1)
    dx12 = x12 - x23
    dy12 = y12 - y23
    d = dx12 * (y23 - y31) - dy12 * (x23 - x31)
    with np.errstate(divide="ignore", invalid="ignore"):
        f = k31 / d
        xr = reflectors[:, 1, 0] + f * dy12
        yr = reflectors[:, 1, 1] - f * dx12
        psi = np.arctan2(reflectors[:, 0, 1] - yr, reflectors[:, 0, 0] - xr) - bearings[:, 0]
    s12_23 = dx12 * dx12 + dy12 * dy12
    s23_31 = (x23 - x31) ** 2 + (y23 - y31) ** 2
    scale2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
    if extras:
        s31_12 = (x31 - x12) ** 2 + (y31 - y12) ** 2
        with np.errstate(invalid="ignore", over="ignore"):
            dist2sq = f * f * s12_23
        rmax2 = np.maximum(x1 * x1 + y1 * y1, x3 * x3 + y3 * y3)
        return xr, yr, psi, d, scale2, (s23_31, s31_12, s12_23), t12, t23, t31, dist2sq, rmax2
    return xr, yr, psi, d, scale2


@np.errstate(all="ignore")
def total(reflectors, bearings, heading=None):
    """ToTal resection for N configurations.

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        Reflector positions [m].
    bearings : array_like, shape (N, 3)
        Bearings relative to the chassis axis, at P [rad].
    heading : array_like, shape (N,), optional
        Ignored (relative-angle method); accepted for a uniform interface.

    Returns
    -------
    x, y, psi : ndarray, shape (N,)
        Pose of the head centre P [m, m, rad].
    status : ndarray of int8, shape (N,)
        ``STATUS_OK``, ``STATUS_ALIGNED``, ``STATUS_SINGULAR``, ``STATUS_COLLINEAR``,
        ``STATUS_DEGENERATE`` or ``STATUS_INVALID`` (see :mod:`~validation.localizer.geometry`).
    """
    r, b, _, bad = check_inputs(reflectors, bearings)
    x, y, psi, d, scale2, _, t12, t23, t31, _, _ = total_core(r, b, extras=True)
    a12, a23, a31 = t12 * t12, t23 * t23, t31 * t31
    lim2 = 1.0 / ALIGN_TOL**2
    n_aligned = count_aligned(np.maximum(np.maximum(a12, a23), a31) > lim2, a12, a23, a31, lim2)
    singular = ~(np.abs(d) > SINGULAR_TOL * scale2)
    return status_and_finish(r, b, bad, x, y, psi, singular, n_aligned)


@np.errstate(all="ignore")
def reliability(reflectors, bearings):
    """ToTal's reliability figure 1/|D| [1/m²] (large near the critical circle, inf on it).

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        Reflector positions [m].
    bearings : array_like, shape (N, 3)
        Bearings [rad].

    Returns
    -------
    ndarray, shape (N,)
    """
    r, b, _, _ = check_inputs(reflectors, bearings)
    return 1.0 / np.abs(total_core(r, b)[3])
