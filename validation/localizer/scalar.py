"""Single-configuration fast path of ToTal and the hybrid method, in pure Python ``math``.

The batch functions pay numpy's per-call overhead (~100 µs for N = 1); a vehicle computes one
fix per detection, so :func:`validation.localizer.triangulate_one` uses these scalar versions
of :func:`validation.localizer.total.total_core` and of the hybrid screen, with the same
formulas, tolerances and statuses. A hybrid configuration flagged by the critical-circle
screen (rare) goes through the batch absolute-angle method.
"""

import math

import numpy as np

from tricycle_workbench.validation.localizer.absolute import SCREEN_FACTOR
from tricycle_workbench.validation.localizer.covariance import HEADING_SIGMA, QUANTISATION_SIGMA
from tricycle_workbench.validation.localizer.geometry import (
    ALIGN_TOL,
    COLLINEAR_SCREEN,
    COT_MAX,
    STATUS_ALIGNED,
    STATUS_COLLINEAR,
    STATUS_DEGENERATE,
    STATUS_INVALID,
    STATUS_OK,
    STATUS_SINGULAR,
    collinear_rows,
)
from tricycle_workbench.validation.localizer.total import SINGULAR_TOL

__all__ = ["hybrid_one", "total_one"]

_NAN = float("nan")


def _cot(a):
    t = math.tan(a)
    if t == 0.0:
        return COT_MAX
    return max(-COT_MAX, min(COT_MAX, 1.0 / t))


def _core(r, b):
    (ax, ay), (bx, by), (cx, cy) = r
    x1, y1, x3, y3 = ax - bx, ay - by, cx - bx, cy - by
    t12 = _cot(b[1] - b[0])
    t23 = _cot(b[2] - b[1])
    den = t12 + t23
    t31 = COT_MAX if den == 0.0 else max(-COT_MAX, min(COT_MAX, (1.0 - t12 * t23) / den))
    x12, y12 = x1 + t12 * y1, y1 - t12 * x1
    x23, y23 = x3 - t23 * y3, y3 + t23 * x3
    x31 = (x3 + x1) + t31 * (y3 - y1)
    y31 = (y3 + y1) - t31 * (x3 - x1)
    k31 = x1 * x3 + y1 * y3 + t31 * (x1 * y3 - x3 * y1)
    dx12, dy12 = x12 - x23, y12 - y23
    d = dx12 * (y23 - y31) - dy12 * (x23 - x31)
    scale2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
    if d == 0.0:
        return _NAN, _NAN, _NAN, d, scale2, None
    f = k31 / d
    xr, yr = bx + f * dy12, by - f * dx12
    psi = math.atan2(ay - yr, ax - xr) - b[0]
    sides2 = (
        (x23 - x31) ** 2 + (y23 - y31) ** 2,
        (x31 - x12) ** 2 + (y31 - y12) ** 2,
        dx12 * dx12 + dy12 * dy12,
    )
    extras = (sides2, t12, t23, t31, f * f * sides2[2], max(x1 * x1 + y1 * y1, x3 * x3 + y3 * y3))
    return xr, yr, psi, d, scale2, extras


def _status(r, b, x, y, singular, cots):
    """As :func:`validation.localizer.geometry.fast_status`, for one configuration."""
    lim2 = 1.0 / ALIGN_TOL**2
    n_aligned = sum(c * c > lim2 for c in cots)
    (ax, ay), (bx, by), (cx, cy) = r
    x1, y1, x3, y3 = ax - bx, ay - by, cx - bx, cy - by
    cross = x1 * y3 - x3 * y1
    scale2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
    if (
        not abs(cross) > COLLINEAR_SCREEN * scale2
        and collinear_rows(np.array([r], dtype=float), np.array([x]), np.array([y]))[0]
    ):
        return STATUS_COLLINEAR
    if n_aligned >= 2:
        return STATUS_DEGENERATE
    if singular:
        return STATUS_SINGULAR
    two_pi = 2.0 * math.pi
    w01 = b[1] - b[0]
    w01 -= two_pi * round(w01 * (1.0 / two_pi))
    w02 = b[2] - b[0]
    w02 -= two_pi * round(w02 * (1.0 / two_pi))
    c01 = (ax - x) * (by - y) - (ay - y) * (bx - x)
    c02 = (ax - x) * (cy - y) - (ay - y) * (cx - x)
    if (c01 * w01 < 0 and cots[0] ** 2 < lim2) or (c02 * w02 < 0 and cots[2] ** 2 < lim2):
        return STATUS_DEGENERATE
    return STATUS_ALIGNED if n_aligned == 1 else STATUS_OK


def _finish(x, y, psi, status):
    if status > 2 or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(psi)):
        return _NAN, _NAN, _NAN, status if status > 2 else STATUS_DEGENERATE
    return x, y, (psi + math.pi) % (2 * math.pi) - math.pi, status


def _valid(r, b, h=0.0):
    try:
        vals = [float(v) for row in r for v in row] + [float(v) for v in b] + [float(h)]
    except (TypeError, ValueError):
        return False
    return all(math.isfinite(v) for v in vals)


def total_one(reflectors, bearings):
    """ToTal for one configuration (see :func:`validation.localizer.total.total`).

    Parameters
    ----------
    reflectors : sequence of three (x, y) pairs
        Reflector positions [m].
    bearings : sequence of three floats
        Bearings relative to the chassis axis at P [rad].

    Returns
    -------
    tuple
        ``(x, y, psi, status)``.
    """
    if not _valid(reflectors, bearings):
        return _NAN, _NAN, _NAN, STATUS_INVALID
    x, y, psi, d, scale2, ex = _core(reflectors, bearings)
    cots = ex[1:4] if ex is not None else (0.0, 0.0, 0.0)
    singular = not abs(d) > SINGULAR_TOL * scale2
    return _finish(x, y, psi, _status(reflectors, bearings, x, y, singular, cots))


def hybrid_one(
    reflectors, bearings, heading, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=HEADING_SIGMA
):
    """The hybrid method for one configuration (see :func:`validation.localizer.hybrid.hybrid`).

    Returns
    -------
    tuple or None
        ``(x, y, psi, status)``, or None when the critical-circle screen flags the
        configuration (the caller then runs the batch absolute-angle method).
    """
    if not _valid(reflectors, bearings, heading):
        return _NAN, _NAN, _NAN, STATUS_INVALID
    x, y, psi, d, scale2, ex = _core(reflectors, bearings)
    if ex is None:
        return None
    sides2, t12, t23, t31, dist2sq, _rmax2 = ex
    a = (t12 * t12, t23 * t23, t31 * t31)
    amax, amin = max(a), min(a)
    mid = sum(a) - amax - amin
    side2 = sides2[0] if a[0] == amax else (sides2[1] if a[1] == amax else sides2[2])
    k = SCREEN_FACTOR * sigma_bearing / sigma_heading
    cand = not (0.25 * side2 > k * k * 2.0 * (dist2sq + scale2) * (1.0 + mid))  # as the batch
    cand = cand or mid > 1.0 / 0.05**2 - 1.0 or not abs(d) > SINGULAR_TOL * scale2
    if cand:
        return None
    return _finish(x, y, psi, _status(reflectors, bearings, x, y, False, (t12, t23, t31)))
