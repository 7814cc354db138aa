"""Hybrid triangulation (the paper's future work (a)): ToTal away from the critical circle,
the absolute-angle method with the odometric heading inside its band. The localizer default.

Every configuration is first solved by ToTal (:func:`validation.localizer.total.solve`),
the cheapest exact method (measured in ``benchmarks/bench_triangulation.py``). A cheap
screen, computed in the same compiled pass from ToTal's own intermediates — the side of the
triangle of centres opposite the pair with the largest |cot α| (half the modified-centre side
of ToTal), the second-smallest |sin α| and an upper bound of the largest reflector distance
from ToTal's P — flags the configurations that may lie in the critical-circle band; of
those, the ones where the fallback is also predicted better at ToTal's own fix are re-solved
with :func:`tricycle_workbench.validation.localizer.absolute.absolute`, whose decision by
predicted error (:func:`validation.localizer.covariance.prefer_fallback`) picks either the
exact fix or the odometric-heading fallback (``STATUS_CRITICAL``). Off the band both methods
are exact, so the hybrid returns the absolute-angle method's answer at close to ToTal's cost.
"""

import numpy as np

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.validation.localizer.absolute import HEADING_GATE, SCREEN_FACTOR, absolute
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    prefer_fallback3,
)
from tricycle_workbench.validation.localizer.geometry import check_inputs, fast_status
from tricycle_workbench.validation.localizer.total import solve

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
    if ia.size:
        sh = np.asarray(sigma_heading, dtype=float)
        resolve(r[ia], b[ia], h[ia], sh[ia] if sh.ndim else sh, ia, x, y, psi, status,
                sigma_bearing)  # fmt: skip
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
    # the screen's factor 8 (SCREEN_FACTOR σ_θ / σ_ψ)², per row or one for all
    factor = np.asarray(8.0 * (SCREEN_FACTOR * sigma_bearing / np.asarray(sigma_heading)) ** 2)
    k = solve(r, b, bad, screen=(factor, 1.0 / 0.05**2))
    x, y, psi, status = fast_status(r, k, bad)
    ic = np.flatnonzero(k["cand"])
    return x, y, psi, status, ic, (k["singular"][ic], x[ic], y[ic], psi[ic])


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
