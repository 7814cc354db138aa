"""Absolute-angle triangulation (the paper's method, §2.3; SPEC §7.1), vectorised.

From the odometric heading ψ̂ each bearing gives a line ℓ_i through R_i with direction
Φ̂_i = ψ̂ + θ_i. With a heading error δ = ψ̂ − ψ the lines meet pairwise in the error
triangle T_ij, and each T_ij lies on the circle through R_i, R_j, P with centre C_ij:
T_ij = C_ij + e^{2iδ}(P − C_ij). Hence, for any two vertices,

    T_a − T_b = (1 − e^{2iδ})(C_a − C_b),

the error triangle is the triangle of centres scaled by r = 2|sin δ| (1) and rotated by
90° − |δ|, and every corrected intersection is P_ij = C_ij + e^{−2iδ}(T_ij − C_ij)
(identical to intersecting the lines rotated by −δ, without recomputing them).

Two ways to obtain δ are implemented (``delta_method``):

``"complex"`` (default)
    e^{2iδ} = 1 − (T_a − T_b)/(C_a − C_b) on the side of the error triangle opposite the
    pair with the smallest |sin α| (so the vertex at infinity when P is aligned with two
    reflectors is never used), δ = ½ arg(·). One complex division and one ``angle``; sign
    included; no ``arcsin`` clipping. Measured faster and more robust (see
    ``benchmarks/bench_triangulation.py`` and the tests), hence the default.
``"area"``
    The paper's literal recipe: r = √(A_e/A_c) (2), or the ratio of the finite homologous
    sides when P is aligned with two reflectors (3); |δ| = arcsin(r/2); sign δ = sign of
    the z component of (T_a − T_b) × (C_a − C_b) (6). The arcsin saturates when noise makes
    r > 2 and the area ratio loses precision for tiny triangles.

Position: the weighted mean of P₁₂, P₁₃, P₂₃ with W_ij = |sin α_ij| / max(L_ij, 2ρ_ij) (7).
Critical circle: near the circle through the three reflectors the centres coincide and δ is
undetermined. The method then keeps ψ̂ (δ = 0) and averages the error-triangle vertices with
the weights (7), status ``STATUS_CRITICAL``. "Near" is decided by predicted error
(:func:`validation.localizer.covariance.prefer_fallback`): the fallback is taken where its
predicted DRMS with an odometric heading error ``sigma_heading`` is below that of an exact
fix with bearing noise ``sigma_bearing``, evaluated both at the odometric-heading point and
at the exact fix (on the critical circle the exact fix errs along the circle, so both points
are in the band; far from it a badly wrong ψ̂ can throw the first point into the band). A
cheap screen (:func:`critical_screen`) limits that covariance evaluation to the
configurations that can be in the band.
"""

import math

import numpy as np

from tricycle_workbench.core.jit import kernel, nan_clip, nan_max, nan_min
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    prefer_fallback3,
    prefers_fallback,
)
from tricycle_workbench.validation.localizer.geometry import (
    ALIGN_TOL,
    COT_MAX,
    STATUS_ALIGNED,
    STATUS_COLLINEAR,
    STATUS_CRITICAL,
    STATUS_DEGENERATE,
    STATUS_INVALID,
    STATUS_OK,
    check_inputs,
    collinear_rows,
    finalize,
    inconsistent_rows,
)

__all__ = ["HEADING_GATE", "SCREEN_FACTOR", "absolute", "critical_screen"]

_I = np.array([0, 0, 1])
_J = np.array([1, 2, 2])
# for each worst pair (0:01, 1:02, 2:12) the two other pairs, whose vertices form the side used
_SIDE_A = np.array([1, 0, 0])
_SIDE_B = np.array([2, 2, 1])

#: Threshold of the critical-circle screen ratio (1.4× its largest value measured on fallback
#: rows of 10⁶ random noisy configurations).
SCREEN_FACTOR = 1.0
#: An exact fix whose heading differs from the odometric heading by more than this many σ_ψ
#: is inconsistent with the heading prior: inside the band (fallback preferred at the
#: odometric-heading point) the fallback is then taken. On the critical circle the bearings
#: fit every pose of the circle, and the exact fix can land metres away, where its own
#: predicted error looks small; only the heading prior tells the two apart.
HEADING_GATE = 5.0


def critical_screen(side_c, sin2, dmax, sigma_bearing, sigma_heading):
    """Cheap superset of the critical-circle band.

    The predicted heading error of an exact fix is about σ_θ·d/(2|sin α|·|C_a − C_b|) and the
    fallback's position error about σ_ψ·d, so a configuration can only prefer the fallback
    where ``|C_a − C_b|·σ_ψ·|sin α| / (σ_θ·d)`` is small. Measured on 10⁶ random
    configurations the ratio stays below 0.7 at the 99.9th percentile of the fallback rows;
    the few exceptions have P nearly aligned with all three reflectors (second-smallest
    |sin α| < 0.02). The screen flags ratio < :data:`SCREEN_FACTOR` or |sin α|₂ < 0.05.

    Parameters
    ----------
    side_c : ndarray
        |C_a − C_b|, the side of the triangle of centres used for δ [m].
    sin2 : ndarray
        Second-smallest |sin α_ij| (the pairs of that side).
    dmax : ndarray
        Largest distance from the vertex T_a to a reflector [m].
    sigma_bearing, sigma_heading : float
        σ_θ, σ_ψ [rad].

    Returns
    -------
    ndarray of bool
        True where the configuration may be in the band (then decide by predicted error).
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = side_c * sigma_heading * sin2 / (sigma_bearing * dmax)
        return ~(ratio >= SCREEN_FACTOR) | (sin2 < 0.05)


@np.errstate(all="ignore")
def absolute(
    reflectors,
    bearings,
    heading,
    *,
    sigma_bearing=QUANTISATION_SIGMA,
    sigma_heading=HEADING_SIGMA,
    delta_method="complex",
    average="best",
    screen=True,
):
    """Absolute-angle (error-triangle) resection for N configurations.

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        Reflector positions [m].
    bearings : array_like, shape (N, 3)
        Bearings relative to the chassis axis, at P [rad].
    heading : array_like, shape (N,)
        Odometric heading estimate ψ̂ [rad].
    sigma_bearing : float
        Bearing noise used by the critical-circle decision [rad].
    sigma_heading : float or ndarray (N,)
        Odometric heading error used by the critical-circle decision [rad].
    delta_method : {"complex", "area"}
        How δ is obtained (see the module docstring).
    average : {"best", "weighted"}
        Position of an exact fix: the intersection of the best-conditioned pair of corrected
        lines (default), or the paper's weighted mean (7) of the three. With δ exact the
        corrected lines are concurrent and both give the same point (SPEC §7.1; the tests
        check it); the weights matter, and are always used, in the critical-circle fallback.
    screen : bool
        Use the cheap screen before the predicted-error decision (False evaluates the
        covariances everywhere; same result, slower — used by the tests).

    Returns
    -------
    x, y, psi : ndarray, shape (N,)
        Pose of P [m, m, rad].
    status : ndarray of int8, shape (N,)
        ``STATUS_OK``, ``STATUS_ALIGNED``, ``STATUS_CRITICAL`` (heading from odometry),
        ``STATUS_COLLINEAR``, ``STATUS_DEGENERATE`` or ``STATUS_INVALID``.
    """
    if delta_method not in ("complex", "area"):
        raise ValueError(f"delta_method: got {delta_method!r}, expected 'complex' or 'area'")
    if average not in ("best", "weighted"):
        raise ValueError(f"average: got {average!r}, expected 'best' or 'weighted'")
    r, b, h, bad = check_inputs(reflectors, bearings, heading, need_heading=True)
    if delta_method == "complex" and average == "best":
        return _compiled(r, b, h, bad, sigma_bearing, sigma_heading, screen)
    return _numpy(r, b, h, bad, sigma_bearing, sigma_heading, delta_method, average, screen)


@np.errstate(all="ignore")
def _numpy(r, b, h, bad, sigma_bearing, sigma_heading, delta_method, average, screen):
    """:func:`absolute` in numpy, for every choice of ``delta_method`` and ``average``
    (``r, b, h, bad`` as returned by ``check_inputs``); the reference of :func:`_compiled`."""
    n = r.shape[0]
    g = _Geometry(r, b, h)
    if delta_method == "complex":
        c2, s2 = g.delta_complex()
    else:
        c2, s2 = g.delta_area()
    if average == "best":
        px, py = g.best_pair_position(c2, s2)
    else:
        px, py = g.corrected_position(c2, s2)
    psi = h - 0.5 * np.arctan2(s2, c2)
    if screen:
        cand = g.screen(sigma_bearing, sigma_heading)
    else:
        cand = np.ones(n, dtype=bool)
    cand &= ~bad
    fb = np.zeros(n, dtype=bool)
    if cand.any():
        sub = g if cand.all() else g.subset(cand)
        x0, y0 = sub.corrected_position(np.ones(sub.n), np.zeros(sub.n))
        sh = np.asarray(sigma_heading, dtype=float)
        sh = sh[cand] if sh.ndim else sh
        # both at the odometric-heading point and at the exact fix: when the
        # odometric heading is far off (a large error triangle) the former alone misleads
        every = cand.all()
        rc = r if every else r[cand]
        pxc, pyc = (px, py) if every else (px[cand], py[cand])
        use = _prefer(rc, x0, y0, sigma_bearing, sh)
        use &= _prefer(rc, pxc, pyc, sigma_bearing, sh) | ~(
            np.abs((h if every else h[cand]) - (psi if every else psi[cand])) <= HEADING_GATE * sh
        )
        fb[cand] = use
        px[fb] = x0[use]
        py[fb] = y0[use]
        psi[fb] = h[fb]
    status = np.full(n, STATUS_OK, dtype=np.int8)
    n_aligned = (
        (g.abs_sin[0] < ALIGN_TOL).astype(np.int8)
        + (g.abs_sin[1] < ALIGN_TOL)
        + (g.abs_sin[2] < ALIGN_TOL)
    )
    status[n_aligned == 1] = STATUS_ALIGNED
    status[inconsistent_rows(r, px, py, g.sin[0], g.sin[1]) & ~fb] = STATUS_DEGENERATE
    status[fb] = STATUS_CRITICAL
    status[n_aligned >= 2] = STATUS_DEGENERATE
    status[collinear_rows(r, px, py, exact=~fb)] = STATUS_COLLINEAR
    status[bad] = STATUS_INVALID
    return finalize(px, py, psi, status)


@np.errstate(all="ignore")
def _compiled(r, b, h, bad, sigma_bearing, sigma_heading, screen):
    """:func:`absolute` with ``delta_method="complex"`` and ``average="best"`` in two
    kernels, bit for bit the arithmetic of :func:`_numpy` (tests): :func:`_exact_kernel`
    (error triangle, δ, the best pair's corrected point, the screen, the fallback point of
    the screened rows, the statuses that need no heading), ``arctan2`` in numpy (its SIMD
    result differs from libm's in the last bit), :func:`_fallback_kernel` (the decision by
    predicted error on the screened rows)."""
    n = r.shape[0]
    rr = np.ascontiguousarray(r.reshape(n, 6))
    bb = np.ascontiguousarray(b)
    hh = np.ascontiguousarray(h)
    sh = np.ascontiguousarray(np.asarray(sigma_heading, dtype=float).reshape(-1))
    px, py, c2, s2, x0, y0, cross, scale2 = (np.empty(n) for _ in range(8))
    status, n_aligned = np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int8)
    cand = np.empty(n, dtype=bool)
    _exact_kernel(
        rr, bb, hh, bad, float(sigma_bearing), sh, screen, SCREEN_FACTOR, ALIGN_TOL, COT_MAX,
        STATUS_ALIGNED, STATUS_DEGENERATE, px, py, c2, s2, x0, y0, cross, scale2, status,
        n_aligned, cand,
    )  # fmt: skip
    psi = hh - 0.5 * np.arctan2(s2, c2)
    fb = np.zeros(n, dtype=bool)
    ic = np.flatnonzero(cand)
    if ic.size:
        _fallback_kernel(
            ic, rr, hh, float(sigma_bearing) ** 2, sh**2, sh, HEADING_GATE, STATUS_CRITICAL,
            STATUS_DEGENERATE, x0, y0, n_aligned, px, py, psi, status, fb,
        )  # fmt: skip
    status[collinear_rows(r, px, py, cross=cross, scale2=scale2, exact=~fb)] = STATUS_COLLINEAR
    status[bad] = STATUS_INVALID
    return finalize(px, py, psi, status)


@kernel
def _exact_kernel(rr, b, h, bad, sigma_bearing, sh, screen, screen_factor, align_tol, cot_max,
                  aligned, degenerate, px, py, c2, s2, x0, y0, cross, scale2, status, n_aligned,
                  cand):  # fmt: skip
    """:func:`_compiled`'s first pass, row by row (:class:`_Geometry`'s arithmetic in its
    order; pairs 01, 02, 12). Writes the exact fix (``px, py``), e^{2iδ} (``c2, s2``), the
    weighted fallback point (``x0, y0``, screened rows only), ``cross`` and ``scale2`` (for
    the collinear test), ``status`` (aligned, inconsistent, doubly aligned), ``n_aligned``
    and ``cand`` (screened and valid). Constants are arguments: a cached kernel would not
    see a changed module constant."""
    nh = sh.shape[0]
    # per-pair (01, 02, 12) and per-reflector scratch, allocated once
    tx, ty, cx, cy, sn, asn = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                               np.empty(3), np.empty(3))  # fmt: skip
    mx, my, dx, dy, fx, fy = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                              np.empty(3), np.empty(3))  # fmt: skip
    ux, uy, rx, ry = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    fin = np.empty(3, dtype=np.bool_)
    for i in range(rr.shape[0]):
        for k in range(3):
            rx[k], ry[k] = rr[i, 2 * k], rr[i, 2 * k + 1]
            phi = b[i, k] + h[i]
            ux[k], uy[k] = math.cos(phi), math.sin(phi)
        for k in range(3):
            p, q = (0, 0, 1)[k], (1, 2, 2)[k]
            sin_a = ux[p] * uy[q] - uy[p] * ux[q]
            cos_a = ux[p] * ux[q] + uy[p] * uy[q]
            ex, ey = rx[q] - rx[p], ry[q] - ry[p]
            inv = 1.0 / sin_a
            s = (ex * uy[q] - ey * ux[q]) * inv
            tx[k], ty[k] = rx[p] + s * ux[p], ry[p] + s * uy[p]
            cot = nan_clip(cos_a * inv, cot_max)
            mx[k], my[k] = 0.5 * (rx[p] + rx[q]), 0.5 * (ry[p] + ry[q])
            cx[k] = mx[k] - 0.5 * cot * ey
            cy[k] = my[k] + 0.5 * cot * ex
            sn[k], asn[k], dx[k], dy[k] = sin_a, abs(sin_a), ex, ey
        a0, a1, a2 = asn[0], asn[1], asn[2]
        w2 = a2 <= a0 and a2 <= a1
        w1 = not w2 and a1 <= a0
        sa = 0 if (w1 or w2) else 1  # the side opposite the worst pair: pairs (sa, sb)
        sb = 1 if w2 else 2
        if a0 >= a1 and a0 >= a2:
            best = 0
        elif a1 >= a2:
            best = 1
        else:
            best = 2
        dtx, dty = tx[sa] - tx[sb], ty[sa] - ty[sb]
        dcx, dcy = cx[sa] - cx[sb], cy[sa] - cy[sb]
        dc2 = dcx * dcx + dcy * dcy
        qr = (dtx * dcx + dty * dcy) / dc2
        qi = (dty * dcx - dtx * dcy) / dc2
        mr, mi = 1.0 - qr, -qi
        norm = math.hypot(mr, mi)
        c, sd = mr / norm, mi / norm
        c2[i], s2[i] = c, sd
        ex, ey = tx[best] - cx[best], ty[best] - cy[best]
        x, y = cx[best] + c * ex + sd * ey, cy[best] - sd * ex + c * ey
        px[i], py[i] = x, y
        sh_i = sh[i if nh > 1 else 0]
        if not screen:
            c_i = True
        else:
            sin2 = nan_min(a0, a1) if w2 else (nan_min(a0, a2) if w1 else nan_min(a1, a2))
            tax, tay = (tx[0], ty[0]) if (w1 or w2) else (tx[1], ty[1])
            d2 = (rx[0] - tax) * (rx[0] - tax) + (ry[0] - tay) * (ry[0] - tay)
            for k in range(1, 3):
                d2 = nan_max(d2, (rx[k] - tax) * (rx[k] - tax) + (ry[k] - tay) * (ry[k] - tay))
            ratio = math.hypot(dcx, dcy) * sh_i * sin2 / (sigma_bearing * math.sqrt(d2))
            c_i = not (ratio >= screen_factor) or sin2 < 0.05
        c_i = c_i and not bad[i]
        cand[i] = c_i
        if c_i:  # the fallback: δ = 0, the weighted mean (7) of the vertices
            for k in range(3):
                ex, ey = tx[k] - cx[k], ty[k] - cy[k]
                vx, vy = cx[k] + 1.0 * ex + 0.0 * ey, cy[k] - 0.0 * ex + 1.0 * ey
                fin[k] = math.isfinite(vx) and math.isfinite(vy) and asn[k] > align_tol
                fx[k], fy[k] = (vx, vy) if fin[k] else (0.0, 0.0)
            cnt = (1.0 if fin[0] else 0.0) + (1.0 if fin[1] else 0.0) + (1.0 if fin[2] else 0.0)
            ax, ay = (fx[0] + fx[1] + fx[2]) / cnt, (fy[0] + fy[1] + fy[2]) / cnt
            sw = sx = sy = 0.0
            for k in range(3):
                rho = math.hypot(mx[k] - ax, my[k] - ay)
                lij = math.hypot(dx[k], dy[k])
                w = asn[k] / nan_max(lij, 2.0 * rho) if fin[k] else 0.0
                sw = sw + w
                sx = sx + w * fx[k]
                sy = sy + w * fy[k]
            x0[i], y0[i] = sx / sw, sy / sw
        # statuses without the heading (ALIGNED, inconsistent: DEGENERATE, doubly aligned)
        na = (a0 < align_tol) + (a1 < align_tol) + (a2 < align_tol)
        n_aligned[i] = na
        st = aligned if na == 1 else 0
        bx0, by0 = rx[0] - x, ry[0] - y
        c01 = bx0 * (ry[1] - y) - by0 * (rx[1] - x)
        c02 = bx0 * (ry[2] - y) - by0 * (rx[2] - x)
        if (c01 * sn[0] < 0 and abs(sn[0]) > align_tol) or (
            c02 * sn[1] < 0 and abs(sn[1]) > align_tol
        ):
            st = degenerate
        if na >= 2:
            st = degenerate
        status[i] = st
        x1, y1 = rx[0] - rx[1], ry[0] - ry[1]
        x3, y3 = rx[2] - rx[1], ry[2] - ry[1]
        cross[i] = x1 * y3 - x3 * y1
        scale2[i] = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3


@kernel
def _fallback_kernel(ic, rr, h, st2, sp2, sh, gate, critical, degenerate, x0, y0, n_aligned,
                     px, py, psi, status, fb):  # fmt: skip
    """:func:`_compiled`'s second pass on the screened rows ``ic``: the fallback where it is
    predicted better both at its own point and at the exact fix (or the exact fix's heading
    is more than ``gate`` σ_ψ from the odometric one); then STATUS_CRITICAL (DEGENERATE if
    doubly aligned) and the odometric heading."""
    nh = sh.shape[0]
    for i in ic:
        j = i if nh > 1 else 0
        r = rr[i]
        use = prefers_fallback(
            r[0] - x0[i], r[1] - y0[i], r[2] - x0[i], r[3] - y0[i], r[4] - x0[i], r[5] - y0[i],
            st2, sp2[j],
        )  # fmt: skip
        if use and abs(h[i] - psi[i]) <= gate * sh[j]:  # else the heading decides
            use = prefers_fallback(
                r[0] - px[i], r[1] - py[i], r[2] - px[i], r[3] - py[i], r[4] - px[i],
                r[5] - py[i], st2, sp2[j],
            )  # fmt: skip
        if use:
            fb[i] = True
            px[i], py[i], psi[i] = x0[i], y0[i], h[i]
            status[i] = degenerate if n_aligned[i] >= 2 else critical


def _prefer(r, x, y, sigma_bearing, sigma_heading):
    """:func:`~validation.localizer.covariance.prefer_fallback` at (x, y), without the (N, 2)
    stack (the same arithmetic: :func:`~validation.localizer.covariance.prefer_fallback3`)."""
    return prefer_fallback3(
        r[:, 0, 0] - x, r[:, 0, 1] - y, r[:, 1, 0] - x, r[:, 1, 1] - y,
        r[:, 2, 0] - x, r[:, 2, 1] - y, sigma_bearing, sigma_heading,
    )  # fmt: skip


class _Geometry:
    """Error triangle and triangle of centres of N configurations, in real arithmetic.

    Pairs are (0, 1), (0, 2), (1, 2): the vertices ``tx, ty`` and centres ``cx, cy`` are
    (3, N) arrays (a row per pair, picked per configuration by flat index with ``np.take``,
    cheaper than nested ``np.where``), the other per-pair attributes lists of three (N,) arrays.
    """

    def __init__(self, r, b, h):
        n = self.n = r.shape[0]
        rr = np.ascontiguousarray(r.transpose(2, 1, 0))  # (2, 3, N), contiguous rows
        rx, ry = rr[0], rr[1]
        bb = np.ascontiguousarray(b.T)
        phi = bb + h  # Φ̂_k, shape (3, N)
        ux, uy = np.cos(phi), np.sin(phi)  # direction of line ℓ_k
        cb, sb = ux, uy  # α_ij = Φ̂_j − Φ̂_i: its sine and cosine from the same unit vectors
        self.rx, self.ry = rx, ry
        # vertices and centres as (3, N) arrays: a row per pair is picked by np.take
        self.tx, self.ty, self.cx, self.cy = np.empty((4, 3, n))
        self.sin, self.mx, self.my, self.dx, self.dy = [], [], [], [], []
        for k, (i, j) in enumerate(zip(_I, _J, strict=True)):
            sin_a = cb[i] * sb[j] - sb[i] * cb[j]
            cos_a = cb[i] * cb[j] + sb[i] * sb[j]
            dx, dy = rx[j] - rx[i], ry[j] - ry[i]
            inv = 1.0 / sin_a
            s = (dx * uy[j] - dy * ux[j]) * inv
            np.add(rx[i], s * ux[i], out=self.tx[k])
            np.add(ry[i], s * uy[i], out=self.ty[k])
            cot = np.clip(cos_a * inv, -COT_MAX, COT_MAX)
            mx, my = 0.5 * (rx[i] + rx[j]), 0.5 * (ry[i] + ry[j])
            np.subtract(mx, 0.5 * cot * dy, out=self.cx[k])
            np.add(my, 0.5 * cot * dx, out=self.cy[k])
            self.sin.append(sin_a)
            self.mx.append(mx)
            self.my.append(my)
            self.dx.append(dx)
            self.dy.append(dy)
        a0, a1, a2 = self.abs_sin = [np.abs(s) for s in self.sin]
        # side opposite the worst pair: worst=2 -> pairs (0, 1); worst=1 -> (0, 2); else (1, 2)
        w2 = self._w2 = (a2 <= a0) & (a2 <= a1)
        w1 = self._w1 = ~w2 & (a1 <= a0)
        # flat indices into a (3, N) array of the side's first and second pair, and of the
        # best pair (largest |sin α|): 0 if a0 largest, 1 if a1, else 2
        cols = np.arange(n)
        w12 = w1 | w2
        self._side_a = np.multiply(~w12, n, dtype=np.intp)
        self._side_a += cols
        self._side_b = np.multiply(w2, -n, dtype=np.intp)
        self._side_b += 2 * n
        self._side_b += cols
        b0 = (a0 >= a1) & (a0 >= a2)
        b1 = ~b0 & (a1 >= a2)
        # 0 · n for b0, 1 · n for b1, else 2 · n (b0 and b1 exclusive)
        best = np.multiply(b0, -2 * n, dtype=np.intp)
        best -= np.multiply(b1, n, dtype=np.intp)
        best += 2 * n
        best += cols
        self._best = best
        self.dtx, self.dty = self._side(self.tx), self._side(self.ty)
        self.dcx, self.dcy = self._side(self.cx), self._side(self.cy)

    def _side(self, v):
        """v[a] − v[b] for the side's pairs a, b of each row (``v`` of shape (3, N))."""
        flat = v.reshape(-1)
        return np.take(flat, self._side_a) - np.take(flat, self._side_b)

    def _pick(self, v, idx):
        """v[k] of each row for the flat indices ``idx`` into ``v`` of shape (3, N)."""
        return np.take(v.reshape(-1), idx)

    def worst_sin(self):
        """Smallest |sin α_ij| (the pair at infinity when P is aligned)."""
        a0, a1, a2 = self.abs_sin
        return np.where(self._w2, a2, np.where(self._w1, a1, a0))

    def sin2(self):
        """Second-smallest |sin α_ij| (the pairs of the side)."""
        a0, a1, a2 = self.abs_sin
        return np.where(
            self._w2,
            np.minimum(a0, a1),
            np.where(self._w1, np.minimum(a0, a2), np.minimum(a1, a2)),
        )

    def subset(self, mask):
        """The same geometry restricted to the rows where ``mask`` is true."""
        sub = object.__new__(_Geometry)
        n = sub.n = int(np.count_nonzero(mask))
        # the flat indices are re-based to the subset's (3, n) arrays
        cols = np.arange(n)
        for key, val in self.__dict__.items():
            if key == "n":
                continue
            if key in ("_side_a", "_side_b", "_best"):
                setattr(sub, key, (val[mask] // self.n) * n + cols)
            elif isinstance(val, list):
                setattr(sub, key, [v[mask] for v in val])
            elif val.ndim == 2:
                setattr(sub, key, val[:, mask])
            else:
                setattr(sub, key, val[mask])
        return sub

    def dmax2(self):
        """Largest squared distance from the vertex T_a to a reflector [m²]."""
        w12 = self._w1 | self._w2
        tax = np.where(w12, self.tx[0], self.tx[1])
        tay = np.where(w12, self.ty[0], self.ty[1])
        return ((self.rx - tax) ** 2 + (self.ry - tay) ** 2).max(axis=0)

    def delta_complex(self):
        """(cos 2δ, sin 2δ) from e^{2iδ} = 1 − ΔT/ΔC."""
        dc2 = self.dcx * self.dcx + self.dcy * self.dcy
        qr = (self.dtx * self.dcx + self.dty * self.dcy) / dc2
        qi = (self.dty * self.dcx - self.dtx * self.dcy) / dc2
        mr, mi = 1.0 - qr, -qi
        norm = np.hypot(mr, mi)
        return mr / norm, mi / norm

    def delta_area(self):
        """(cos 2δ, sin 2δ) by the paper's area ratio (2), side ratio (3), arcsin, sign (6)."""

        def area(x, y):
            return 0.5 * ((x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]))

        aligned = self.worst_sin() < ALIGN_TOL
        r_area = np.sqrt(np.abs(area(self.tx, self.ty) / area(self.cx, self.cy)))
        r_side = np.hypot(self.dtx, self.dty) / np.hypot(self.dcx, self.dcy)
        ratio = np.where(aligned | ~np.isfinite(r_area), r_side, r_area)
        mag = np.arcsin(np.minimum(0.5 * ratio, 1.0))
        delta = np.sign(self.dtx * self.dcy - self.dty * self.dcx) * mag
        return np.cos(2.0 * delta), np.sin(2.0 * delta)

    def best_pair_position(self, c2, s2):
        """P_ij = C_ij + e^{−2iδ}(T_ij − C_ij) of the pair with the largest |sin α|."""
        i = self._best
        cx, cy = self._pick(self.cx, i), self._pick(self.cy, i)
        tx, ty = self._pick(self.tx, i), self._pick(self.ty, i)
        dx, dy = tx - cx, ty - cy
        return cx + c2 * dx + s2 * dy, cy - s2 * dx + c2 * dy

    def corrected_position(self, c2, s2):
        """Weighted mean (7) of P_ij = C_ij + e^{−2iδ}(T_ij − C_ij)."""
        px, py = [], []
        for k in range(3):
            dx, dy = self.tx[k] - self.cx[k], self.ty[k] - self.cy[k]
            px.append(self.cx[k] + c2 * dx + s2 * dy)
            py.append(self.cy[k] - s2 * dx + c2 * dy)
        # a pair with P aligned (|sin α| tiny) has its vertex at or near infinity: leave it out
        finite = [
            np.isfinite(px[k]) & np.isfinite(py[k]) & (np.abs(self.sin[k]) > ALIGN_TOL)
            for k in range(3)
        ]
        px = [np.where(finite[k], px[k], 0.0) for k in range(3)]
        py = [np.where(finite[k], py[k], 0.0) for k in range(3)]
        cnt = finite[0].astype(float) + finite[1] + finite[2]
        ax, ay = (px[0] + px[1] + px[2]) / cnt, (py[0] + py[1] + py[2]) / cnt
        sw = sx = sy = 0.0
        for k in range(3):
            rho = np.hypot(self.mx[k] - ax, self.my[k] - ay)
            lij = np.hypot(self.dx[k], self.dy[k])
            w = np.where(finite[k], self.abs_sin[k] / np.maximum(lij, 2.0 * rho), 0.0)
            sw = sw + w
            sx = sx + w * px[k]
            sy = sy + w * py[k]
        return sx / sw, sy / sw

    def screen(self, sigma_bearing, sigma_heading):
        """Cheap superset of the critical-circle band (see :func:`critical_screen`)."""
        return critical_screen(
            np.hypot(self.dcx, self.dcy),
            self.sin2(),
            np.sqrt(self.dmax2()),
            sigma_bearing,
            sigma_heading,
        )
