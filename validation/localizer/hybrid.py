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
from tricycle_workbench.core.jit import kernel, nan_max, nan_min
from tricycle_workbench.validation.localizer.absolute import HEADING_GATE, SCREEN_FACTOR, absolute
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    prefer_fallback3,
)
from tricycle_workbench.validation.localizer.geometry import check_inputs, fast_status
from tricycle_workbench.validation.localizer.total import SINGULAR_TOL, _kernel, finite_rows

__all__ = ["decide", "hybrid", "resolve", "select"]

#: Rows per call of the predicted-error test in :func:`decide`: its forty-odd temporaries
#: stay in the L2 cache (2.8 against 3.9 ns per configuration measured at N = 10⁶, about
#: 5·10⁴ screened rows; one call below).
_DECIDE_BLOCK = 12288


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
    x, y, psi, status, ic, screened = select(r, b, bad, sigma_bearing, sigma_heading)
    ia = decide(r, h, ic, screened, sigma_bearing, sigma_heading)
    sh = np.asarray(sigma_heading, dtype=float)
    resolve(r[ia], b[ia], h[ia], sh[ia] if sh.ndim else sh, ia, x, y, psi, status, sigma_bearing)
    return x, y, psi, status


@np.errstate(all="ignore")
def select(r, b, bad, sigma_bearing, sigma_heading):
    """ToTal's fix and statuses, and the rows the band screen flags (the first part of
    :func:`hybrid`; ``r, b, bad`` as returned by ``check_inputs``).

    Returns
    -------
    tuple
        ``(x, y, psi, status, ic, screened)``: ToTal's finished pose and status, the
        indices of the screened rows and, for :func:`decide`, their singular flags and
        ToTal's pose ``(singular, x, y, psi)`` (gathered here, while the block is in cache).
    """
    k = _kernel(r, b)
    bad |= ~finite_rows(k, b)
    n = bad.shape[0]
    # the screen's factor 8 (SCREEN_FACTOR σ_θ / σ_ψ)², per row or one for all
    factor = np.asarray(8.0 * (SCREEN_FACTOR * sigma_bearing / np.asarray(sigma_heading)) ** 2)
    factor = np.ascontiguousarray(factor.reshape(-1), dtype=float)
    a12, a23, a31, amax = (np.empty(n) for _ in range(4))
    singular, cand = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
    _screen(
        k["t12"], k["t23"], k["t31"], k["dx12"], k["dy12"], k["f"], k["d"], k["scale2"],
        k["x12"], k["y12"], k["x23"], k["y23"], k["x31"], k["y31"], bad, factor,
        SINGULAR_TOL, 1.0 / 0.05**2, a12, a23, a31, amax, singular, cand,
    )  # fmt: skip
    x, y, psi, status = fast_status(
        r, b[:, 0], b[:, 1], b[:, 2], bad, k["x"], k["y"], k["psi"],
        a12, a23, a31, singular, k["cross"], k["scale2"], amax=amax,
    )  # fmt: skip
    ic = np.flatnonzero(cand)
    return x, y, psi, status, ic, (singular[ic], x[ic], y[ic], psi[ic])


@kernel
def _screen(t12, t23, t31, dx12, dy12, f, d, scale2, x12, y12, x23, y23, x31, y31, bad, factor,
            singular_tol, forced_above, a12, a23, a31, amax, singular, cand):  # fmt: skip
    """:func:`select`'s band screen row by row, from ToTal's intermediates.

    Writes the cot² of the three pairs and their largest (``a12, a23, a31, amax``, for the
    statuses), ``singular`` (ToTal's denominator singular on a finite row) and ``cand`` (the
    rows that may lie in the critical-circle band: :func:`decide` tests them). With the worst
    pair the one of largest |cot|, mid = 1 + cot² of the second worst (1 / |sin α|₂²), the
    squared upper bound of the largest reflector distance 2(|P − R₂|² + max|R_k − R₂|²) and
    s = |C12 − C23|²: the test of ``critical_screen``, squared, is side² ≤ rhs with
    rhs = 8 (SCREEN_FACTOR σ_θ/σ_ψ)² mid (f² s + L²) and side² the squared side of the
    modified-centre triangle opposite the worst pair. A row is first screened by a lower bound
    of side² that needs no choice of side (s itself, or D²/s for the two others, |D| = |cross|
    being at most the product of two sides; the margins cover the rounding of D); rows under
    it get the exact side. Rows with |sin α|₂ < 0.05 and singular rows are always candidates.
    """
    nf = factor.shape[0]
    for i in range(t12.shape[0]):
        b12, b23, b31 = t12[i] * t12[i], t23[i] * t23[i], t31[i] * t31[i]
        a12[i], a23[i], a31[i] = b12, b23, b31
        mx = nan_max(b12, b23)
        am = nan_max(mx, b31)
        amax[i] = am
        mid = nan_max(nan_min(b12, b23), nan_min(mx, b31)) + 1.0  # the median, + 1
        s = dx12[i] * dx12[i] + dy12[i] * dy12[i]
        rhs = (f[i] * f[i] * s + scale2[i]) * mid * factor[i if nf > 1 else 0]
        lb = nan_min(d[i] / s * d[i] * (1.0 - 1e-12) - s * 1e-12, s)
        good = not bad[i]
        sing = good and not (abs(d[i]) > singular_tol * scale2[i])
        singular[i] = sing
        forced = mid > forced_above or sing
        c = False
        if good and (forced or not (lb > rhs)):  # the exact side on the rows left
            w12 = b12 == am
            ux = (x23[i] if w12 else x12[i]) - x31[i]
            uy = (y23[i] if w12 else y12[i]) - y31[i]
            side2 = ux * ux + uy * uy if (b23 == am or w12) else s
            c = forced or not (side2 > rhs)
        cand[i] = c


@np.errstate(all="ignore")
def decide(r, h, ic, screened, sigma_bearing, sigma_heading):
    """The rows of the band to re-solve, among the screened rows ``ic`` of :func:`select`
    (``screened`` their singular flags and ToTal's pose, as returned by :func:`select`;
    ``sigma_heading`` scalar or per row of ``r``). Row-wise: the screened rows of several
    blocks can go in one call.

    The band needs the fallback preferred at the exact fix too, or the exact fix's heading
    inconsistent with the odometric one (absolute's rule): that is tested first at ToTal's
    fix (NaN where ToTal failed: kept); only the rest is re-solved.

    Returns
    -------
    ndarray of intp
        The indices (a subset of ``ic``) for :func:`resolve`.
    """
    if not ic.size:
        return ic
    singular, xc, yc, psic = screened
    sh = np.asarray(sigma_heading, dtype=float)
    shc = sh[ic] if sh.ndim else sh
    rc = np.take(r.reshape(-1, 6), ic, axis=0)  # rows of 6 (a faster gather than r[ic])
    keep = np.empty(ic.size, dtype=bool)
    for lo in range(0, ic.size, _DECIDE_BLOCK):  # by blocks: the temporaries stay in cache
        sl = slice(lo, lo + _DECIDE_BLOCK)
        q, x, y = rc[sl], xc[sl], yc[sl]
        keep[sl] = prefer_fallback3(
            q[:, 0] - x, q[:, 1] - y, q[:, 2] - x, q[:, 3] - y, q[:, 4] - x, q[:, 5] - y,
            sigma_bearing, shc[sl] if sh.ndim else shc,
        )  # fmt: skip
    keep |= ~(np.abs(wrap_angle(h[ic] - psic)) <= HEADING_GATE * shc)
    keep |= singular
    return np.compress(keep, ic)


def resolve(r, b, h, sh, ia, x, y, psi, status, sigma_bearing):
    """Last part of :func:`hybrid`: the rows ``ia`` chosen by :func:`decide` (their inputs
    ``r, b, h, sh`` already gathered) re-solved by the absolute-angle method, written into
    ``x, y, psi, status`` in place. Row-wise: the rows of several blocks can go in one call."""
    if ia.size:
        xa, ya, pa, sa = absolute(
            r, b, h, sigma_bearing=sigma_bearing, sigma_heading=sh, screen=False
        )
        x[ia], y[ia], psi[ia], status[ia] = xa, ya, pa, sa
