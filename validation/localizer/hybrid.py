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

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.validation.localizer.absolute import HEADING_GATE, SCREEN_FACTOR, absolute
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    prefer_fallback,
)
from tricycle_workbench.validation.localizer.geometry import check_inputs, fast_status
from tricycle_workbench.validation.localizer.total import SINGULAR_TOL, _kernel, finite_rows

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
    r, b, h, bad = check_inputs(reflectors, bearings, heading, need_heading=True, finite=False)
    k = _kernel(r, b)
    bad |= ~finite_rows(k, b)
    t12, t23, t31 = k["t12"], k["t23"], k["t31"]
    x12, y12, x31, y31 = k["x12"], k["y12"], k["x31"], k["y31"]
    a12, a23, a31 = t12 * t12, t23 * t23, t31 * t31  # cot² per pair
    mx = np.maximum(a12, a23)
    amax = np.maximum(mx, a31)  # worst pair = largest |cot|
    # 1 + cot² of the second-worst pair: the median of three, max(min(a, b), min(max(a, b), c))
    np.minimum(mx, a31, out=mx)
    mid1 = np.minimum(a12, a23)
    np.maximum(mid1, mx, out=mid1)
    mid1 += 1.0
    # the side of the modified-centre triangle opposite the worst pair: (C23, C31) for 12,
    # (C31, C12) for 23, (C12, C23) for 31
    w12 = a12 == amax
    w1223 = a23 == amax
    w1223 |= w12
    ux = np.where(w12, k["x23"], x12)
    uy = np.where(w12, k["y23"], y12)
    ux -= x31
    uy -= y31
    ux *= ux
    uy *= uy
    ux += uy
    dx, dy = k["dx12"], k["dy12"]
    s12_23 = dx * dx
    s12_23 += dy * dy
    side2 = np.where(w1223, ux, s12_23)
    # squared upper bound of the largest reflector distance:
    # (|P − R₂| + max|R_k − R₂|)² ≤ 2(|P − R₂|² + max|R_k − R₂|²) ≤ 2(|P − R₂|² + L²);
    # the test of critical_screen, squared (no square roots): |sin α|₂² = 1 / (1 + mid)
    f = k["f"]
    rhs = f * f
    rhs *= s12_23
    rhs += k["scale2"]
    rhs *= mid1
    rhs *= 8.0 * (SCREEN_FACTOR * sigma_bearing / sigma_heading) ** 2  # 2 · 4 (¼ side²)
    cand = ~(side2 > rhs)
    cand |= mid1 > 1.0 / 0.05**2
    # ToTal's denominator singular: its fix, finite or not, is meaningless (on the circle
    # the bearings fit every pose of it) -- always re-solved by the absolute-angle method
    singular = ~(np.abs(k["d"]) > SINGULAR_TOL * k["scale2"]) & ~bad
    cand |= singular
    cand &= ~bad
    x, y, psi, status = fast_status(
        r, b[:, 0], b[:, 1], b[:, 2], bad, k["x"], k["y"], k["psi"],
        a12, a23, a31, singular, k["cross"], k["scale2"], amax=amax,
    )  # fmt: skip
    sh = np.asarray(sigma_heading, dtype=float)
    if cand.any():
        # the band needs the fallback preferred at the exact fix too, or the exact fix's
        # heading inconsistent with the odometric one (absolute's rule): test that first at
        # ToTal's fix (NaN where ToTal failed: kept), re-solve only the rest
        ic = np.flatnonzero(cand)
        shc = sh[ic] if sh.ndim else sh
        keep = prefer_fallback(r[ic], np.stack([x[ic], y[ic]], -1), sigma_bearing, shc)
        keep |= ~(np.abs(wrap_angle(h[ic] - psi[ic])) <= HEADING_GATE * shc) | singular[ic]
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
