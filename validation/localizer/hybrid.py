"""Hybrid triangulation (the paper's future work (a)): ToTal away from the critical circle,
the absolute-angle method with the odometric heading inside its band. The localizer default.

Every configuration is first solved by ToTal (:func:`validation.localizer.total.total_core`),
the cheapest exact method (measured in ``benchmarks/bench_triangulation.py``). A cheap screen
built from ToTal's own intermediates — the side of the triangle of centres opposite the pair
with the largest |cot α| (half the modified-centre side of ToTal), the second-smallest |sin α|
and an upper bound of the largest reflector distance from ToTal's P — flags the
configurations that may lie in the critical-circle band; of those, the ones where the
fallback is also predicted better at ToTal's own fix are re-solved with
:func:`tricycle_workbench.validation.localizer.absolute.absolute`,
whose decision by predicted error (:func:`validation.localizer.covariance.prefer_fallback`)
picks either the exact fix or the odometric-heading fallback (``STATUS_CRITICAL``). Off the
band both methods are exact, so the hybrid returns the absolute-angle method's answer at
close to ToTal's cost.
"""

import numpy as np

from tricycle_workbench.validation.localizer.absolute import SCREEN_FACTOR, absolute
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    prefer_fallback,
)
from tricycle_workbench.validation.localizer.geometry import (
    ALIGN_TOL,
    check_inputs,
    count_aligned,
    status_and_finish,
)
from tricycle_workbench.validation.localizer.total import SINGULAR_TOL, total_core

__all__ = ["hybrid"]


@np.errstate(all="ignore")
def hybrid(
    reflectors,
    bearings,
    heading,
    *,
    sigma_bearing=QUANTISATION_SIGMA,
    sigma_heading=HEADING_SIGMA,
):
    """Hybrid resection for N configurations (ToTal, absolute-angle method in the band).

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        Reflector positions [m].
    bearings : array_like, shape (N, 3)
        Bearings relative to the chassis axis, at P [rad].
    heading : array_like, shape (N,)
        Odometric heading estimate ψ̂ [rad].
    sigma_bearing : float
        Bearing noise σ_θ of the band decision [rad].
    sigma_heading : float or ndarray (N,)
        Odometric heading error σ_ψ of the band decision [rad].

    Returns
    -------
    x, y, psi : ndarray, shape (N,)
        Pose of P [m, m, rad].
    status : ndarray of int8, shape (N,)
        As :func:`tricycle_workbench.validation.localizer.absolute.absolute`.
    """
    r, b, h, bad = check_inputs(reflectors, bearings, heading, need_heading=True)
    x, y, psi, d, scale2, sides2, t12, t23, t31, dist2sq, rmax2 = total_core(r, b, extras=True)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        a12, a23, a31 = t12 * t12, t23 * t23, t31 * t31  # cot² per pair
        amax = np.maximum(np.maximum(a12, a23), a31)  # worst pair = largest |cot|
        amin = np.minimum(np.minimum(a12, a23), a31)
        mid = (a12 + a23 + a31) - amax - amin  # cot² of the second-worst pair
        side2 = np.where(a12 == amax, sides2[0], np.where(a23 == amax, sides2[1], sides2[2]))
        # squared upper bound of the largest reflector distance:
        # (|P − R₂| + max|R_k − R₂|)² ≤ 2(|P − R₂|² + max|R_k − R₂|²)
        dmax2 = 2.0 * (dist2sq + rmax2)
        # the test of critical_screen, squared (no square roots): |sin α|₂² = 1 / (1 + mid)
        k = SCREEN_FACTOR * sigma_bearing / sigma_heading
        cand = ~(0.25 * side2 > k * k * dmax2 * (1.0 + mid)) | (mid > 1.0 / 0.05**2 - 1.0)
    lim2 = 1.0 / ALIGN_TOL**2
    n_aligned = count_aligned(amax > lim2, a12, a23, a31, lim2)
    cand |= ~(np.abs(d) > SINGULAR_TOL * scale2)
    cand &= ~bad
    singular = np.zeros(r.shape[0], dtype=bool)
    x, y, psi, status = status_and_finish(r, b, bad, x, y, psi, singular, n_aligned)
    sh = np.asarray(sigma_heading, dtype=float)
    if cand.any():
        # the band needs the fallback preferred at the exact fix too (absolute's rule): test
        # that first at ToTal's fix (NaN where ToTal failed: kept), re-solve only the rest
        ic = np.flatnonzero(cand)
        keep = prefer_fallback(
            r[ic], np.stack([x[ic], y[ic]], -1), sigma_bearing, sh[ic] if sh.ndim else sh
        )
        cand[ic[~keep]] = False
    if cand.any():
        xa, ya, pa, sa = absolute(
            r[cand],
            b[cand],
            h[cand],
            sigma_bearing=sigma_bearing,
            sigma_heading=sh[cand] if sh.ndim else sh,
            screen=False,
        )
        x[cand], y[cand], psi[cand], status[cand] = xa, ya, pa, sa
    return x, y, psi, status
