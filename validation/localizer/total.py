"""ToTal three-object triangulation (Pierlot & Van Droogenbroeck 2014), vectorised.

Implemented from the published description (IEEE T-RO 30(3):566–577, 2014, Algorithm 1):
shift the frame to R₂, compute the two cotangents T₁₂ = cot(θ₂ − θ₁), T₂₃ = cot(θ₃ − θ₂)
and the third one from the identity T₃₁ = (1 − T₁₂T₂₃)/(T₁₂ + T₂₃), form the modified
circle centres (x'_ij, y'_ij), the parameter k'₃₁ and the determinant D; then
P = R₂ + k'₃₁ (y'₁₂ − y'₂₃, x'₂₃ − x'₁₂)/D and ψ = atan2(R₁ − P) − θ₁. Cotangents of 0 or π
are clipped to ±1e8 as in the published code (P aligned with two reflectors). ``1/|D|`` is
the method's reliability figure; D = 0 on the critical circle (status ``STATUS_SINGULAR``).

The arithmetic is one compiled pass per row (:func:`solve`), between numpy's two tangents
and its ``arctan2``; the same pass computes what the statuses need and, for the hybrid
method, its critical-circle band screen.
"""

import math

import numpy as np

from tricycle_workbench.core.jit import kernel, nan_clip, nan_max, nan_min
from tricycle_workbench.validation.localizer.geometry import (
    ALIGN_TOL,
    COLLINEAR_SCREEN,
    COT_MAX,
    check_inputs,
    fast_status,
)

__all__ = ["SINGULAR_TOL", "reliability", "solve", "total", "total_core"]

#: |D| / (|R₁ − R₂|² + |R₃ − R₂|²) below which ToTal reports ``STATUS_SINGULAR`` (on the
#: critical circle to about 1e-5 of the reflector spacing).
SINGULAR_TOL = 1e-12


@np.errstate(all="ignore")
def solve(r, b, bad, screen=None):
    """ToTal's fix of every row, with what its statuses need and, optionally, the hybrid
    method's critical-circle band screen (:func:`_solve_kernel`).

    numpy computes the two tangents before the kernel and ``arctan2`` after it (their SIMD
    results differ from the C library's in the last bit; the kernel does the rest).

    Parameters
    ----------
    r : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    b : ndarray, shape (N, 3)
        Bearings [rad].
    bad : ndarray of bool, shape (N,)
        Rows already known bad (a non-finite heading); updated in place with the rows whose
        reflectors or bearings are not finite.
    screen : tuple, optional
        ``(factor, forced_above)`` of the hybrid screen (:func:`_solve_kernel`): ``factor``
        an array of one value or one per row.

    Returns
    -------
    dict
        ``x, y, psi`` (pose of P, heading not wrapped), ``d`` (the determinant [m²]),
        ``scale2`` (|R₁ − R₂|² + |R₃ − R₂|² [m²]), ``cross`` (cross(R₁ − R₂, R₃ − R₂) [m²]),
        ``n_aligned`` (pairs with cot² above 1/ALIGN_TOL²), ``singular``, ``wrong`` (fix
        seeing a pair under α + π), ``near`` (reflectors nearly collinear), ``rare`` (a
        row the statuses must look at) and, with ``screen``, ``cand`` (the rows the band
        screen flags).
    """
    n = r.shape[0]
    rr = np.ascontiguousarray(r.reshape(n, 6), dtype=float)
    bb = np.ascontiguousarray(b, dtype=float)
    tan12 = np.tan(bb[:, 1] - bb[:, 0])
    tan23 = np.tan(bb[:, 2] - bb[:, 1])
    floats, flags = np.empty((7, n)), np.empty((5, n), dtype=bool)  # two allocations
    out = dict(zip(("x", "y", "ax", "ay", "d", "scale2", "cross"), floats, strict=True))
    out.update(zip(("singular", "wrong", "near", "rare", "cand"), flags, strict=True))
    out["n_aligned"] = np.empty(n, dtype=np.int8)
    factor, forced_above = (np.ones(1), 0.0) if screen is None else screen
    factor = np.ascontiguousarray(np.asarray(factor, dtype=float).reshape(-1))
    two_pi = 2.0 * np.pi
    _solve_kernel(
        rr, bb, tan12, tan23, COT_MAX, SINGULAR_TOL, 1.0 / ALIGN_TOL**2, two_pi, 1.0 / two_pi,
        COLLINEAR_SCREEN, screen is not None, factor, float(forced_above), bad,
        *(out[k] for k in ("x", "y", "ax", "ay", "d", "scale2", "cross", "n_aligned")),
        *(out[k] for k in ("singular", "wrong", "near", "rare", "cand")),
    )  # fmt: skip
    psi = np.arctan2(out.pop("ay"), out.pop("ax"))
    psi -= bb[:, 0]
    out["psi"] = psi
    if screen is None:
        del out["cand"]
    return out


@kernel
def _solve_kernel(rr, b, tan12, tan23, cot_max, singular_tol, lim2, two_pi, inv_two_pi,
                  collinear_screen, screen, factor, forced_above, bad, x, y, ax0, ay0, d,
                  scale2, cross, n_aligned, singular, wrong, near, rare, cand):  # fmt: skip
    """:func:`solve` row by row: ToTal (module docstring) from the tangents, the finite
    test, and the statuses' common part; constants are arguments (a cached kernel would not
    see a changed module constant).

    Statuses: the inconsistency test (a fix that sees a pair under α + π) needs only the
    sign of sin α, the sign of α wrapped to [−π, π] by ``rint`` (a rounding, not a
    transcendental); |sin α| > ALIGN_TOL is cot² α < ``lim2``. Rows with any rare condition
    (inconsistent, singular, an aligned pair, invalid, nearly collinear reflectors) are
    flagged ``rare`` for :func:`~validation.localizer.geometry.fast_status`.

    Band screen (``screen``): with the worst pair the one of largest |cot|, mid = 1 + cot²
    of the second worst (1 / |sin α|₂²), the squared upper bound of the largest reflector
    distance 2(|P − R₂|² + max|R_k − R₂|²) and s = |C12 − C23|², the test of
    ``absolute.critical_screen``, squared, is side² ≤ rhs with rhs = 8 (SCREEN_FACTOR
    σ_θ/σ_ψ)² mid (f² s + L²) (``factor`` = 8 (SCREEN_FACTOR σ_θ/σ_ψ)²) and side² the
    squared side of the modified-centre triangle opposite the worst pair. A row is first
    screened by a lower bound of side² that needs no choice of side (s itself, or D²/s for
    the two others, |D| = |cross| being at most the product of two sides; the margins cover
    the rounding of D); rows under it get the exact side. Rows with mid > ``forced_above``
    (|sin α|₂ < 0.05) and singular rows are always candidates; invalid rows never.
    """
    nf = factor.shape[0]
    for i in range(rr.shape[0]):
        r2x, r2y = rr[i, 2], rr[i, 3]
        x1 = rr[i, 0] - r2x
        y1 = rr[i, 1] - r2y
        x3 = rr[i, 4] - r2x
        y3 = rr[i, 5] - r2y
        t12 = nan_clip(1.0 / tan12[i], cot_max)
        t23 = nan_clip(1.0 / tan23[i], cot_max)
        t31 = t12 * t23
        t31 = 1.0 - t31
        t31 = nan_clip(t31 / (t12 + t23), cot_max)
        x12 = x1 + t12 * y1
        y12 = y1 - t12 * x1
        x23 = x3 - t23 * y3
        y23 = y3 + t23 * x3
        x31 = (x3 + x1) + t31 * (y3 - y1)
        y31 = (y3 + y1) - t31 * (x3 - x1)
        cr = x1 * y3 - x3 * y1
        k31 = x1 * x3 + y1 * y3 + t31 * cr
        dx12 = x12 - x23
        dy12 = y12 - y23
        di = dx12 * (y23 - y31) - dy12 * (x23 - x31)
        f = k31 / di
        xr = r2x + f * dy12
        yr = r2y - f * dx12
        s2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
        b0, b1, b2 = b[i, 0], b[i, 1], b[i, 2]
        bd = bad[i] or not math.isfinite((x1 + y1) + (x3 + y3) + (b0 + b1 + b2))
        x[i], y[i], d[i], scale2[i], cross[i], bad[i] = xr, yr, di, s2, cr, bd
        ax, ay = rr[i, 0] - xr, rr[i, 1] - yr
        ax0[i], ay0[i] = ax, ay
        # statuses: cross(R₀ − P, R₁ − P) and cross(R₀ − P, R₂ − P) against sign sin α
        c01 = ax * (rr[i, 3] - yr) - ay * (rr[i, 2] - xr)
        c02 = ax * (rr[i, 5] - yr) - ay * (rr[i, 4] - xr)
        a12, a23, a31 = t12 * t12, t23 * t23, t31 * t31
        w = b1 - b0
        w -= two_pi * np.rint(w * inv_two_pi)
        wr = c01 * w < 0.0 and a12 < lim2
        w = b2 - b0
        w -= two_pi * np.rint(w * inv_two_pi)
        wr = wr or (c02 * w < 0.0 and a31 < lim2)
        mx = nan_max(a12, a23)
        am = nan_max(mx, a31)
        sing = not (abs(di) > singular_tol * s2)
        nr = not (abs(cr) > collinear_screen * s2)
        n_aligned[i] = (a12 > lim2) + (a23 > lim2) + (a31 > lim2)
        singular[i], wrong[i], near[i] = sing, wr, nr
        rare[i] = wr or sing or am > lim2 or bd or nr
        if not screen:
            continue
        mid = nan_max(nan_min(a12, a23), nan_min(mx, a31)) + 1.0  # the median, + 1
        s = dx12 * dx12 + dy12 * dy12
        rhs = (f * f * s + s2) * mid * factor[i if nf > 1 else 0]
        lb = nan_min(di / s * di * (1.0 - 1e-12) - s * 1e-12, s)
        forced = mid > forced_above or sing
        c = False
        if not bd and (forced or not (lb > rhs)):  # the exact side on the rows left
            w12 = a12 == am
            ux = (x23 if w12 else x12) - x31
            uy = (y23 if w12 else y12) - y31
            side2 = ux * ux + uy * uy if (a23 == am or w12) else s
            c = forced or not (side2 > rhs)
        cand[i] = c


@np.errstate(all="ignore")
def total_core(reflectors, bearings):
    """ToTal arithmetic without validation or status (the fast kernel).

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    bearings : ndarray, shape (N, 3)
        Bearings relative to the chassis axis [rad].

    Returns
    -------
    tuple
        ``(x, y, psi, D, scale2)``: pose of P [m, m, rad], the determinant D [m²] and
        |R₁ − R₂|² + |R₃ − R₂|² [m²] (to normalise D).
    """
    k = solve(reflectors, bearings, np.zeros(np.shape(reflectors)[0], dtype=bool))
    return k["x"], k["y"], k["psi"], k["d"], k["scale2"]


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
    r, b, _, bad = check_inputs(reflectors, bearings, finite=False)
    k = solve(r, b, bad)
    return fast_status(r, k, bad)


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
