"""Linearised accuracy floor of bearing-only localization (SPEC §7.5), vectorised.

Bearing i seen from the head centre P = (x, y) with heading ψ is
θ_i = atan2(y_i − y, x_i − x) − ψ; its gradient with respect to the state (x, y, ψ) is the
row H_i = [(y_i − y)/d_i², −(x_i − x)/d_i², −1]. With independent bearing noise σ_θ
(quantisation alone: σ_θ = Δ/√12, uniform, so this is a linearised covariance, not a strict
Cramér–Rao bound) the covariance of an exact or least-squares fix is Σ = σ_θ² (HᵀH)⁻¹.

The heading is a nuisance parameter common to all rows, so the position block is computed in
closed form from the Schur complement S = Σ_i (a_i − ā)(a_i − ā)ᵀ of the centred gradients
a_i = (H_i1, H_i2): Σ_xy = σ_θ² S⁻¹, cov(xy, ψ) = σ_θ² S⁻¹ ā, var ψ = σ_θ² (1/n + āᵀS⁻¹ā).
No matrix inversion per row, no loop: everything is an array expression over N.

The critical-circle fallback of the absolute-angle method keeps the odometric heading ψ̂
(error σ_ψ) and intersects the bearing lines; linearised as a least-squares fit of (x, y)
with the heading fixed, its position covariance is σ_θ² A⁻¹ + σ_ψ² g gᵀ with A = Σ a_i a_iᵀ
and g = A⁻¹ Σ a_i. :func:`prefer_fallback` compares the two predicted errors; it is the
decision rule of the absolute and hybrid methods ("chosen by predicted error").
"""

import functools
import math
from itertools import combinations

import numpy as np

from tricycle_workbench.core.jit import kernel

__all__ = [
    "HEADING_SIGMA",
    "QUANTISATION_SIGMA",
    "bearing_gradients",
    "best_triples",
    "drms",
    "fallback_covariance",
    "fix_covariance",
    "fix_covariance_row",
    "prefer_fallback",
    "prefer_fallback3",
    "prefers_fallback",
    "quantisation_sigma",
    "triple_drms",
]


def quantisation_sigma(encoder_counts=65535):
    """Standard deviation of the bearing quantisation error, Δ/√12 [rad].

    Parameters
    ----------
    encoder_counts : int
        Head encoder counts per revolution.

    Returns
    -------
    float
    """
    return 2.0 * math.pi / encoder_counts / math.sqrt(12.0)


#: Δ/√12 for the default 65535-count encoder ≈ 27.7 µrad.
QUANTISATION_SIGMA = quantisation_sigma()
#: Default odometric heading error σ_ψ assumed by the critical-circle decision, 0.2° [rad].
HEADING_SIGMA = math.radians(0.2)


def bearing_gradients(reflectors, p):
    """Position part (a_i, b_i) of the bearing gradient rows H_i [1/m].

    Parameters
    ----------
    reflectors : ndarray, shape (N, M, 2)
        Reflector positions [m].
    p : ndarray, shape (N, 2)
        Head centre P [m].

    Returns
    -------
    tuple of ndarray, shape (N, M)
        ``(a, b)`` with a = (y_i − y)/d², b = −(x_i − x)/d².
    """
    dx = reflectors[..., 0] - p[:, None, 0]
    dy = reflectors[..., 1] - p[:, None, 1]
    with np.errstate(all="ignore"):
        inv = 1.0 / (dx * dx + dy * dy)
        return dy * inv, -dx * inv


@kernel
def _gradient(dx, dy):
    """:func:`bearing_gradients` of one reflector at R − P = (dx, dy), for kernels [1/m]."""
    inv = 1.0 / (dx * dx + dy * dy)
    return dy * inv, -dx * inv


def _sums(reflectors, p, mask):
    a, b = bearing_gradients(reflectors, p)
    if mask is None:
        n = np.full(a.shape[0], float(a.shape[1]))
    else:
        m = np.asarray(mask, dtype=bool)
        a = np.where(m, a, 0.0)
        b = np.where(m, b, 0.0)
        n = m.sum(axis=1).astype(float)
    return a, b, n


def fix_covariance(reflectors, p, sigma_bearing=QUANTISATION_SIGMA, mask=None):
    """Covariance σ_θ²(HᵀH)⁻¹ of an exact or least-squares fix from bearings.

    Parameters
    ----------
    reflectors : ndarray, shape (N, M, 2)
        Reflector positions [m], M ≥ 3.
    p : ndarray, shape (N, 2)
        Head centre P where the covariance is evaluated [m].
    sigma_bearing : float or ndarray (N,)
        Bearing standard deviation σ_θ [rad].
    mask : ndarray of bool, shape (N, M), optional
        Reflectors used per row (default all).

    Returns
    -------
    ndarray, shape (N, 3, 3)
        Covariance of (x_P, y_P, ψ) [m², m², rad²]; ``inf`` where HᵀH is singular (critical
        circle, fewer than three reflectors, collinear).
    """
    r = np.asarray(reflectors, dtype=float)
    p = np.asarray(p, dtype=float)
    n = np.broadcast_shapes(r.shape[:-2], p.shape[:-1])[0]
    r = np.ascontiguousarray(np.broadcast_to(r, (n, *r.shape[-2:])))
    p = np.ascontiguousarray(np.broadcast_to(p, (n, 2)))
    m = np.ones(r.shape[:2], dtype=bool)
    if mask is not None:
        m[...] = np.asarray(mask, dtype=bool)
    s2 = np.empty(n)
    s2[...] = np.asarray(sigma_bearing, dtype=float) ** 2
    out = np.empty((n, 3, 3))
    _fix_covariance_kernel(r, p, m, s2, out)
    return out


@kernel
def _fix_covariance_kernel(r, p, mask, s2, out):
    """:func:`fix_covariance` row by row (:func:`fix_covariance_row`)."""
    m = r.shape[1]
    a, b, ac, bc, t = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for i in range(r.shape[0]):
        fix_covariance_row(r[i], p[i, 0], p[i, 1], mask[i], s2[i], out[i], a, b, ac, bc, t)


@kernel
def fix_covariance_row(r, px, py, mask, s2, o, a, b, ac, bc, t):
    """:func:`fix_covariance` of one row, for compiled kernels: reflectors ``r`` (M, 2), the
    head at (px, py) [m], ``mask`` (M,), σ_θ² ``s2``; the 3 × 3 result into ``o``; ``a, b,
    ac, bc, t`` are scratch arrays of length M.

    The centred gradients' Schur complement S and the closed form of the module docstring;
    every sum over the reflectors in numpy's order (:func:`_row_sum`), so the values are those
    of the array expressions.
    """
    m = r.shape[0]
    used = 0
    for k in range(m):
        dx = r[k, 0] - px
        dy = r[k, 1] - py
        a[k], b[k] = _gradient(dx, dy) if mask[k] else (0.0, 0.0)
        used += mask[k]
    n = float(used)
    am, bm = _row_sum(a) / n, _row_sum(b) / n
    for k in range(m):
        ac[k] = a[k] - am if mask[k] else 0.0
        bc[k] = b[k] - bm if mask[k] else 0.0
    for k in range(m):
        t[k] = ac[k] * ac[k]
    sxx = _row_sum(t)
    for k in range(m):
        t[k] = ac[k] * bc[k]
    sxy = _row_sum(t)
    for k in range(m):
        t[k] = bc[k] * bc[k]
    syy = _row_sum(t)
    det = sxx * syy - sxy * sxy
    q = s2 / det
    cxx, cxy, cyy = syy * q, -sxy * q, sxx * q
    cxp = cxx * am + cxy * bm
    cyp = cxy * am + cyy * bm
    cpp = s2 / n + am * cxp + bm * cyp
    tr = sxx + syy
    if not (det > 1e-12 * (tr * tr)) or n < 3:  # singular
        o[:, :] = np.inf
    else:
        o[0, 0], o[0, 1], o[0, 2] = cxx, cxy, cxp
        o[1, 0], o[1, 1], o[1, 2] = cxy, cyy, cyp
        o[2, 0], o[2, 1], o[2, 2] = cxp, cyp, cpp


@kernel
def _row_sum(x):
    """``x.sum()`` of a row as numpy reduces it (its pairwise sum, from +0.0)."""
    return 0.0 + _pairwise_sum(x, 0, x.shape[0])


@kernel
def _pairwise_sum(x, lo, n):
    """numpy's pairwise summation of ``x[lo:lo + n]``: blocks of at most 128 terms
    (:func:`_block_sum`) summed as numpy's halving recursion does (left + right, a halving
    point a multiple of 8), written as an explicit post-order walk (no recursion)."""
    if n <= 128:
        return _block_sum(x, lo, n)
    depth = 2 * (64 - 7)  # halvings from 2⁶³ terms down to 128, two entries each
    los, ns, state = np.empty(depth, np.int64), np.empty(depth, np.int64), np.empty(depth, np.int64)
    vals = np.empty(depth)
    top, nv = 0, 0
    los[0], ns[0], state[0] = lo, n, 0
    while top >= 0:
        a, m = los[top], ns[top]
        if m <= 128:
            vals[nv] = _block_sum(x, a, m)
            nv += 1
            top -= 1
            continue
        half = m // 2
        half -= half % 8
        if state[top] == 0:  # the left half first
            state[top] = 1
            top += 1
            los[top], ns[top], state[top] = a, half, 0
        elif state[top] == 1:  # then the right half
            state[top] = 2
            top += 1
            los[top], ns[top], state[top] = a + half, m - half, 0
        else:  # both done: left + right
            nv -= 1
            vals[nv - 1] = vals[nv - 1] + vals[nv]
            top -= 1
    return vals[0]


@kernel
def _block_sum(x, lo, n):
    """numpy's pairwise sum of at most 128 terms: below 8 in sequence (from −0.0), else in 8
    interleaved partial sums and the rest in sequence."""
    if n < 8:
        res = -0.0
        for i in range(lo, lo + n):
            res += x[i]
        return res
    r0, r1, r2, r3 = x[lo], x[lo + 1], x[lo + 2], x[lo + 3]
    r4, r5, r6, r7 = x[lo + 4], x[lo + 5], x[lo + 6], x[lo + 7]
    i = 8
    while i < n - n % 8:
        j = lo + i
        r0, r1, r2, r3 = r0 + x[j], r1 + x[j + 1], r2 + x[j + 2], r3 + x[j + 3]
        r4, r5, r6, r7 = r4 + x[j + 4], r5 + x[j + 5], r6 + x[j + 6], r7 + x[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += x[lo + i]
        i += 1
    return res


def drms(cov):
    """Distance RMS √(σ_x² + σ_y²) of a covariance [m].

    Parameters
    ----------
    cov : ndarray, shape (N, k, k), k ≥ 2
        Covariance with x, y first [m²].

    Returns
    -------
    ndarray, shape (N,)
    """
    return np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])


def fallback_covariance(
    reflectors, p, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=HEADING_SIGMA, mask=None
):
    """Position covariance of a fix with the heading held at the odometric estimate.

    Parameters
    ----------
    reflectors : ndarray, shape (N, M, 2)
        Reflector positions [m].
    p : ndarray, shape (N, 2)
        Head centre P [m].
    sigma_bearing : float
        Bearing noise σ_θ [rad].
    sigma_heading : float or ndarray (N,)
        Odometric heading error σ_ψ [rad].
    mask : ndarray of bool, shape (N, M), optional
        Reflectors used.

    Returns
    -------
    ndarray, shape (N, 2, 2)
        σ_θ² A⁻¹ + σ_ψ² g gᵀ [m²] (see the module docstring).
    """
    a, b, _ = _sums(reflectors, np.asarray(p, dtype=float), mask)
    saa, sab, sbb = (a * a).sum(1), (a * b).sum(1), (b * b).sum(1)
    sa, sb = a.sum(1), b.sum(1)
    with np.errstate(all="ignore"):
        det = saa * sbb - sab * sab
        ixx, ixy, iyy = sbb / det, -sab / det, saa / det
        gx = ixx * sa + ixy * sb
        gy = ixy * sa + iyy * sb
        st2 = np.asarray(sigma_bearing, dtype=float) ** 2
        sp2 = np.asarray(sigma_heading, dtype=float) ** 2
        cxx = st2 * ixx + sp2 * gx * gx
        cxy = st2 * ixy + sp2 * gx * gy
        cyy = st2 * iyy + sp2 * gy * gy
    return np.stack([np.stack([cxx, cxy], -1), np.stack([cxy, cyy], -1)], -2)


def prefer_fallback(reflectors, p, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=HEADING_SIGMA):
    """Where the odometric-heading fallback has a smaller predicted DRMS than an exact fix.

    Compares tr Σ_xy of :func:`fix_covariance` with tr of :func:`fallback_covariance`,
    computed here directly as traces (no 3×3 matrices) for speed.

    Parameters
    ----------
    reflectors : ndarray, shape (N, M, 2)
        Reflector positions [m].
    p : ndarray, shape (N, 2)
        Head centre estimate where both covariances are evaluated [m].
    sigma_bearing, sigma_heading : float
        σ_θ and σ_ψ [rad].

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    p = np.asarray(p, dtype=float)
    r = np.asarray(reflectors, dtype=float)
    if r.ndim == 3 and r.shape[1] == 3:
        return prefer_fallback3(
            r[:, 0, 0] - p[:, 0], r[:, 0, 1] - p[:, 1],
            r[:, 1, 0] - p[:, 0], r[:, 1, 1] - p[:, 1],
            r[:, 2, 0] - p[:, 0], r[:, 2, 1] - p[:, 1],
            sigma_bearing, sigma_heading,
        )  # fmt: skip
    rt = r.transpose(2, 1, 0)  # (2, M, N)
    dx = rt[0] - p[:, 0]
    dy = rt[1] - p[:, 1]
    m = dx.shape[0]
    with np.errstate(all="ignore"):
        inv = 1.0 / (dx * dx + dy * dy)
        a = dy * inv
        b = -dx * inv
        saa, sab, sbb = (a * a).sum(0), (a * b).sum(0), (b * b).sum(0)
        sa, sb = a.sum(0), b.sum(0)
        # exact fix: Schur complement S = A − s sᵀ/M, tr S⁻¹ = tr S / det S
        cxx, cxy, cyy = saa - sa * sa / m, sab - sa * sb / m, sbb - sb * sb / m
        e2 = (cxx + cyy) / (cxx * cyy - cxy * cxy)
        # fallback: σ_θ² tr A⁻¹ + σ_ψ² |A⁻¹ s|²
        det = saa * sbb - sab * sab
        gx = (sbb * sa - sab * sb) / det
        gy = (saa * sb - sab * sa) / det
        st2, sp2 = sigma_bearing**2, sigma_heading**2
        f2 = st2 * (saa + sbb) / det + sp2 * (gx * gx + gy * gy)
        return ~(st2 * e2 <= f2) | (e2 < 0)


@np.errstate(all="ignore")
def prefer_fallback3(dx0, dy0, dx1, dy1, dx2, dy2, sigma_bearing, sigma_heading):
    """:func:`prefer_fallback` for three reflectors, from R_k − P (``dxk, dyk``, (N,) each,
    consumed: overwritten) -- the same arithmetic in the same order (bit for bit the same
    decision) on contiguous 1-D arrays, without the (N, 3, 2) gather and its temporaries."""
    n = np.shape(dx0)[0]
    sp2 = np.ascontiguousarray(np.asarray(sigma_heading, dtype=float).reshape(-1) ** 2)
    out = np.empty(n, dtype=bool)
    _prefer_fallback3_kernel(
        *(np.ascontiguousarray(v, dtype=float) for v in (dx0, dy0, dx1, dy1, dx2, dy2)),
        float(sigma_bearing) ** 2, sp2, out,
    )  # fmt: skip
    return out


@kernel
def _prefer_fallback3_kernel(dx0, dy0, dx1, dy1, dx2, dy2, st2, sp2, out):
    """:func:`prefer_fallback3` row by row: a_k = (y_k − y)/d_k², b_k = −(x_k − x)/d_k², the
    sums over the three in order; the exact fix's tr S⁻¹ = tr S / det S from the Schur
    complement S = A − s sᵀ/3 against the fallback's σ_θ² tr A⁻¹ + σ_ψ² |A⁻¹ s|²."""
    nh = sp2.shape[0]
    for i in range(dx0.shape[0]):
        out[i] = prefers_fallback(
            dx0[i], dy0[i], dx1[i], dy1[i], dx2[i], dy2[i], st2, sp2[i if nh > 1 else 0]
        )


@kernel
def prefers_fallback(dx0, dy0, dx1, dy1, dx2, dy2, st2, sp2):
    """One row of :func:`prefer_fallback3` inside a kernel (R_k − P as ``dxk, dyk`` [m],
    σ_θ² ``st2`` and σ_ψ² ``sp2`` [rad²]): True where the fallback is preferred."""
    a0, b0 = _gradient(dx0, dy0)
    a1, b1 = _gradient(dx1, dy1)
    a2, b2 = _gradient(dx2, dy2)
    saa = a0 * a0 + a1 * a1 + a2 * a2
    sab = a0 * b0 + a1 * b1 + a2 * b2
    sbb = b0 * b0 + b1 * b1 + b2 * b2
    sa = a0 + a1 + a2
    sb = b0 + b1 + b2
    cxx = saa - sa * sa / 3.0
    cxy = sab - sa * sb / 3.0
    cyy = sbb - sb * sb / 3.0
    e2 = (cxx + cyy) / (cxx * cyy - cxy * cxy)
    det = saa * sbb - sab * sab
    gx = (sbb * sa - sab * sb) / det
    gy = (saa * sb - sab * sa) / det
    f2 = (saa + sbb) * st2 / det + (gx * gx + gy * gy) * sp2
    return e2 < 0 or not (e2 * st2 <= f2)


def triple_drms(a, b, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=None, weights=None):
    """Predicted DRMS of fixes from triples of bearings, from their gradient rows.

    Parameters
    ----------
    a, b : ndarray, shape (..., 3)
        Position part of the bearing gradients of the three reflectors (see
        :func:`bearing_gradients`) [1/m].
    sigma_bearing : float
        σ_θ [rad] (used when ``weights`` is None).
    sigma_heading : float or ndarray broadcasting against (...), optional
        If given, the smaller of the exact-fix DRMS and the odometric-heading fallback's
        (the hybrid method's predicted error) [rad].
    weights : ndarray, shape (..., 3), optional
        Per-bearing information 1/σ_i² [1/rad²] (e.g. quantisation plus survey error σ_s/d_i);
        replaces ``sigma_bearing``.

    Returns
    -------
    ndarray, shape (...)
        DRMS [m]; ``inf`` where singular.
    """
    with np.errstate(all="ignore"):
        w = np.full(a.shape, 1.0 / sigma_bearing**2) if weights is None else weights
        wa, wb = w * a, w * b
        sums = ((wa * a).sum(-1), (wa * b).sum(-1), (wb * b).sum(-1), wa.sum(-1), wb.sum(-1))
    return _drms_from_sums(*sums, w.sum(-1), sigma_heading)


def _drms_from_sums(saa, sab, sbb, sa, sb, sw, sigma_heading):
    """:func:`triple_drms` from the sums Σwa², Σwab, Σwb², Σwa, Σwb, Σw over a triple.

    The same operations in the same order as the plain expressions, in place wherever an
    operand is not needed again (the same values, fewer temporaries).
    """
    scalar = np.ndim(saa) == 0 and np.ndim(sigma_heading) == 0
    saa, sab, sbb, sa, sb, sw = (np.atleast_1d(v) for v in (saa, sab, sbb, sa, sb, sw))
    with np.errstate(all="ignore"):
        cxx = sa * sa
        cxx /= sw
        np.subtract(saa, cxx, out=cxx)
        cxy = sa * sb
        cxy /= sw
        np.subtract(sab, cxy, out=cxy)
        cyy = sb * sb
        cyy /= sw
        np.subtract(sbb, cyy, out=cyy)
        det_s = cxx * cyy
        cxy *= cxy
        det_s -= cxy
        tr = np.add(cxx, cyy, out=cxx)
        e2 = tr / det_s
        tr *= tr
        tr *= 1e-12
        ok = np.greater(det_s, tr, out=np.empty(det_s.shape, dtype=bool))
        ok &= e2 >= 0
        np.copyto(e2, np.inf, where=np.logical_not(ok, out=ok))
        if sigma_heading is not None:
            det = saa * sbb
            det -= np.multiply(sab, sab, out=cyy)
            gx = sbb * sa
            gx -= np.multiply(sab, sb, out=cyy)
            gx /= det
            gy = saa * sb
            gy -= np.multiply(sab, sa, out=cyy)
            gy /= det
            gx *= gx
            gy *= gy
            gx += gy
            f2 = saa + sbb
            f2 /= det
            sh2 = np.asarray(sigma_heading) ** 2
            if np.broadcast_shapes(sh2.shape, gx.shape) == gx.shape:
                gx *= sh2
                f2 += gx
            else:  # σ_ψ broadcasts the sums to a larger shape
                f2 = f2 + sh2 * gx
            np.copyto(f2, np.inf, where=np.logical_not(det > 0))
            e2 = np.minimum(e2, f2, out=e2 if e2.shape == f2.shape else None)
        e2 = np.sqrt(e2, out=e2)
        return e2[0] if scalar else e2


def best_triples(
    xy, p, visible=None, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=None, sigma_survey=0.0
):
    """The triple of reflectors with the smallest predicted DRMS, for N positions at once.

    The predicted DRMS is :func:`triple_drms`'s, written per pair of reflectors instead of
    from per-triple sums (the same quantities, in fewer operations; equal to rounding). With
    g_i = (a_i, b_i) the gradients, σ_i² the bearing variances, Δ_ij = g_i − g_j and
    c_ij = g_i × g_j: the exact fix of triple (i, j, k) has DRMS² = (σ_i²|Δ_jk|² +
    σ_j²|Δ_ik|² + σ_k²|Δ_ij|²) / (Δ_ij × Δ_ik)² (its 3 × 3 bearing system is square: the
    position rows of H⁻¹ are the cofactors); the fallback with the heading known, tr A⁻¹ +
    σ_ψ²|A⁻¹s|² with A = Σ w_i g_i g_iᵀ, has det A = Σ_pairs w_i w_j c_ij² (Cauchy–Binet) and
    adj(A) s = J Σ_pairs w_i w_j c_ij Δ_ij (J the quarter turn), w_i = 1/σ_i².

    Parameters
    ----------
    xy : ndarray, shape (M, 2)
        All reflector positions of the map [m].
    p : ndarray, shape (N, 2)
        Head centre estimates [m].
    visible : ndarray of bool, shape (N, M), optional
        Reflectors usable per row (in range, fresh bearing); default all.
    sigma_bearing : float
        As :func:`triple_drms`.
    sigma_heading : float or ndarray (N,), optional
        As :func:`triple_drms`, per row.
    sigma_survey : float
        Reflector survey error per axis [m]: bearing i then has σ_i² = σ_θ² + (σ_s/d_i)²,
        which favours distant reflectors over close ones.

    Returns
    -------
    triples : ndarray of int, shape (N, 3)
        Reflector indices (ascending) of the best triple; -1 where no triple is usable.
        Collinear triples are never chosen (the triangulation methods refuse them), nor
        triples whose gradient triangle is degenerate (on the critical circle) without a
        usable fallback.
    drms : ndarray, shape (N,)
        Its predicted DRMS [m]; ``inf`` where none.
    """
    return _best_triples(xy, p, visible, sigma_bearing, sigma_heading, sigma_survey, True)


def _best_triples(xy, p, visible, sigma_bearing, sigma_heading, sigma_survey, prune):
    """:func:`best_triples`; ``prune`` = skip the triples that provably cannot win."""
    # fresh writeable arrays of fixed types: one compiled signature for every caller
    xy = np.array(xy, dtype=np.float64, order="C")
    p = np.asarray(p, dtype=np.float64)
    m, n = xy.shape[0], p.shape[0]
    combos, usable, pairs, pcols = _triple_table(xy.tobytes(), m)
    vis = np.ones((n, m), dtype=bool)
    if visible is not None:
        vis[...] = np.asarray(visible, dtype=bool)
    heading = sigma_heading is not None
    sh2 = np.empty(n)
    sh2[...] = np.asarray(sigma_heading if heading else 0.0, dtype=np.float64) ** 2
    tri = np.empty((n, 3), dtype=np.intp)
    best = np.empty(n)
    _best_triples_kernel(
        xy, p[:, 0].copy(), p[:, 1].copy(), vis, usable, combos, pairs, pcols,
        float(sigma_bearing) ** 2, float(sigma_survey) ** 2, bool(sigma_survey > 0.0), heading,
        sh2, bool(prune), tri, best,
    )  # fmt: skip
    return tri, best


#: Margin of :func:`_best_triples_kernel`'s skip test: above the rounding of one product
#: and one quotient (a few ulp), so that a skipped triple's DRMS would not have been smaller.
_PRUNE = 1.0 + 1e-12


@kernel
def _best_triples_kernel(
    xy, px, py, vis, usable, combos, pairs, pcols, sb2, ss2, survey, heading, sh2, prune, tri,
    best,
):  # fmt: skip
    """:func:`best_triples` row by row, compiled: the per-reflector and per-pair terms of a
    row's visible reflectors, then its visible triples in order (the first smallest wins).
    ``sb2, ss2`` = σ_θ², σ_s²; ``sh2`` (N,) = σ_ψ²; ``tri, best`` are written. With
    ``prune``, a triple whose DRMS is provably not below the best so far is skipped before
    its divisions (the same result, in about half the time)."""
    m, npair = xy.shape[0], pairs.shape[1]
    a, b, s2, g2, w = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    gw = np.empty(m)
    da, db, nn = np.empty(npair), np.empty(npair), np.empty(npair)
    wcc, wda, wdb = np.empty(npair), np.empty(npair), np.empty(npair)
    det, tr = 0.0, 0.0
    for r in range(px.shape[0]):
        for i in range(m):
            if vis[r, i]:
                dx = xy[i, 0] - px[r]
                dy = xy[i, 1] - py[r]
                a[i], b[i] = _gradient(dx, dy)  # the bearing gradient g_i
                g2[i] = a[i] * a[i] + b[i] * b[i]  # 1/d_i²
                s2[i] = g2[i] * ss2 + sb2 if survey else sb2
                w[i] = 1.0 / s2[i]
                gw[i] = g2[i] * w[i]
        for q in range(npair):
            i, j = pairs[0, q], pairs[1, q]
            if vis[r, i] and vis[r, j]:
                da[q] = a[i] - a[j]  # Δ_ij
                db[q] = b[i] - b[j]
                nn[q] = da[q] * da[q] + db[q] * db[q]
                if heading:
                    c = a[i] * b[j] - a[j] * b[i]  # c_ij
                    wc = w[i] * w[j] * c
                    wcc[q] = wc * c
                    wda[q] = da[q] * wc
                    wdb[q] = db[q] * wc
        k_best, e_best = 0, math.inf
        for t in range(combos.shape[0]):
            i, j, k = combos[t, 0], combos[t, 1], combos[t, 2]
            if not (usable[t] and vis[r, i] and vis[r, j] and vis[r, k]):
                continue
            p0, p1, p2 = pcols[0, t], pcols[1, t], pcols[2, t]  # pairs ij, ik, jk
            d = da[p0] * db[p1] - db[p0] * da[p1]  # Δ_ij × Δ_ik
            d = d * d
            e2 = s2[i] * nn[p2] + s2[j] * nn[p1] + s2[k] * nn[p0]
            flat = not (d > 1e-12 * nn[p0] * nn[p1])  # degenerate: no exact fix
            if heading:
                det = wcc[p0] + wcc[p1] + wcc[p2]
                tr = gw[i] + gw[j] + gw[k]
            # a triple that provably cannot beat the best so far is skipped before its
            # divisions: e2/d > e_best when e2 > e_best·d·(1 + 1e-12) (two roundings of the
            # product, one of the quotient), and the fallback is at least tr/det
            if prune and e_best < math.inf and (flat or e2 > e_best * d * _PRUNE):
                if not heading or not (det > 0) or tr > e_best * det * _PRUNE:
                    continue
            e2 = math.inf if flat else e2 / d
            if heading:  # the fallback with the odometric heading
                vx = wda[p0] + wda[p1] + wda[p2]
                vy = wdb[p0] + wdb[p1] + wdb[p2]
                f2 = tr / det
                f2 = f2 + (vx * vx + vy * vy) / det / det * sh2[r]
                if not (det > 0):
                    f2 = math.inf
                if math.isnan(e2) or f2 < e2:  # fmin
                    e2 = f2
            if e2 >= 0 and e2 < e_best:  # NaN (a position on a reflector) is none
                k_best, e_best = t, e2
        best[r] = math.sqrt(e_best)
        for c3 in range(3):
            tri[r, c3] = combos[k_best, c3] if e_best < math.inf else -1


@functools.lru_cache(maxsize=16)
def _triple_table(xy_bytes, m):
    """Triples of a map: indices (T, 3), not collinear (T,), the pairs (2, P) and each
    triple's pairs ij, ik, jk as indices into them (3, T).

    Cached by the map's bytes (a campaign asks for the same map at every detection).
    """
    xy = np.frombuffer(xy_bytes, dtype=float).reshape(m, 2)
    combos = np.array(list(combinations(range(m), 3)), dtype=np.intp).reshape(-1, 3)
    t = xy[combos]
    cr = (t[:, 0, 0] - t[:, 1, 0]) * (t[:, 2, 1] - t[:, 1, 1]) - (t[:, 2, 0] - t[:, 1, 0]) * (
        t[:, 0, 1] - t[:, 1, 1]
    )
    sc = ((t[:, 0] - t[:, 1]) ** 2).sum(-1) + ((t[:, 2] - t[:, 1]) ** 2).sum(-1)
    usable = np.abs(cr) > 1e-9 * sc  # relative tolerance
    for arr in (combos, usable):
        arr.flags.writeable = False
    pair_list = list(combinations(range(m), 2))
    pairs = np.array(pair_list, dtype=np.intp).reshape(-1, 2).T.copy()
    at = {pq: i for i, pq in enumerate(pair_list)}
    pcols = np.array(
        [[at[(i, j)] for i, j, _ in combos], [at[(i, k)] for i, _, k in combos],
         [at[(j, k)] for _, j, k in combos]], dtype=np.intp,
    ).reshape(3, -1)  # fmt: skip
    for arr in (pairs, pcols):
        arr.flags.writeable = False
    return combos, usable, pairs, pcols
