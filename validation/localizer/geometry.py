"""Shared geometry of three-reflector resection: fix statuses, input checks, small kernels.

Owns the status codes every triangulation method returns, the validation of the batch inputs
of :func:`tricycle_workbench.validation.localizer.triangulate`, and the vectorised helpers the
methods share (row-wise degeneracy tests, cotangent with the published clipping, the count of
aligned pairs, :func:`count_aligned`, and the status assignment of the relative-angle
methods, :func:`status_and_finish`). Angles are radians, lengths metres; all arrays have a
leading axis N (one independent configuration per row).

Statuses (small integers, ``STATUS_NAMES`` maps them to words):

========================  =====  ============================================================
name                      value  meaning
========================  =====  ============================================================
``STATUS_OK``             0      exact fix (position and heading from the three bearings)
``STATUS_ALIGNED``        1      exact fix, P (nearly) on a line through two reflectors; the
                                 method used its fallback for that pair (still a fix)
``STATUS_CRITICAL``       2      fix inside the critical-circle band: position from the
                                 odometric heading (absolute / hybrid only)
``STATUS_SINGULAR``       3      no fix: on the critical circle a relative-angle method
                                 (relative, ToTal) is indeterminate
``STATUS_COLLINEAR``      4      no fix: the three reflectors are coincident, or so nearly
                                 collinear that the fix's predicted error exceeds
                                 :data:`COLLINEAR_MAX_ERROR` of their spacing
``STATUS_DEGENERATE``     5      no fix: bearings impossible for any pose (all three
                                 coincident with non-collinear reflectors, or a solution
                                 that reproduces them only modulo π)
``STATUS_INVALID``        6      no fix: NaN or infinite input (reflector, bearing, heading)
========================  =====  ============================================================

A row whose status is not a fix (``status > STATUS_CRITICAL``) has ``x = y = psi = NaN``.
"""

import math

import numpy as np

from tricycle_workbench.core.angles import wrap_scalar
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.jit import kernel
from tricycle_workbench.validation.localizer.covariance import QUANTISATION_SIGMA, fix_covariance

__all__ = [
    "ALIGN_TOL",
    "COINCIDENT_TOL",
    "COLLINEAR_MAX_ERROR",
    "COLLINEAR_SCREEN",
    "COT_MAX",
    "FIX_STATUSES",
    "STATUS_ALIGNED",
    "STATUS_COLLINEAR",
    "STATUS_CRITICAL",
    "STATUS_DEGENERATE",
    "STATUS_INVALID",
    "STATUS_NAMES",
    "STATUS_OK",
    "STATUS_SINGULAR",
    "check_inputs",
    "clipped_cot",
    "collinear_rows",
    "count_aligned",
    "fast_status",
    "finalize",
    "inconsistent_rows",
    "is_fix",
    "status_and_finish",
]

STATUS_OK = 0
STATUS_ALIGNED = 1
STATUS_CRITICAL = 2
STATUS_SINGULAR = 3
STATUS_COLLINEAR = 4
STATUS_DEGENERATE = 5
STATUS_INVALID = 6

STATUS_NAMES = {
    STATUS_OK: "ok",
    STATUS_ALIGNED: "aligned",
    STATUS_CRITICAL: "critical-circle",
    STATUS_SINGULAR: "singular",
    STATUS_COLLINEAR: "collinear",
    STATUS_DEGENERATE: "degenerate",
    STATUS_INVALID: "invalid",
}
FIX_STATUSES = (STATUS_OK, STATUS_ALIGNED, STATUS_CRITICAL)

#: Largest cotangent magnitude used (ToTal's published ``COT_MAX``); bearings closer than
#: 1e-8 rad to 0 or π modulo π are treated as aligned.
COT_MAX = 1e8
#: |sin α_ij| below which P counts as aligned with reflectors i and j.
ALIGN_TOL = 1e-7
#: Collinear reflectors are decided by predicted error, scale-relative (issue 11), not by a
#: fixed cross-product tolerance. With L² = |R₁ − R₂|² + |R₃ − R₂|² (R₂ the middle reflector):
#: rows with |cross(R₁ − R₂, R₃ − R₂)| ≤ COLLINEAR_SCREEN · L² are *nearly collinear* and
#: evaluated; among them a pair closer than √COINCIDENT_TOL · L is coincident (always refused),
#: and a fix whose predicted DRMS for the quantisation bearing noise
#: (:func:`validation.localizer.covariance.fix_covariance` at the fix) exceeds
#: COLLINEAR_MAX_ERROR · L is refused. Exactly collinear reflectors seen from off their line
#: are solvable (their "critical circle" is the line), and are solved.
COLLINEAR_SCREEN = 1e-3
COINCIDENT_TOL = 1e-18
COLLINEAR_MAX_ERROR = 1e-2


def is_fix(status):
    """True where ``status`` is a fix (OK, aligned or critical-circle fallback).

    Parameters
    ----------
    status : int or ndarray of int
        Status code(s).

    Returns
    -------
    bool or ndarray of bool
    """
    return np.asarray(status) <= STATUS_CRITICAL


def check_inputs(reflectors, bearings, heading=None, need_heading=False, finite=True):
    """Validate and convert the batch inputs of a triangulation.

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2)
        World positions of the three reflectors [m].
    bearings : array_like, shape (N, 3)
        Bearings relative to the chassis axis, measured at P [rad].
    heading : array_like, shape (N,) or scalar, optional
        Odometric heading estimate ψ̂ [rad].
    need_heading : bool
        Raise if ``heading`` is missing.
    finite : bool
        Compute ``bad`` (False: the caller finds non-finite rows itself, e.g. from ToTal's
        differences, in :func:`validation.localizer.total.solve`; ``bad`` is then only the
        heading's).

    Returns
    -------
    tuple
        ``(reflectors (N,3,2), bearings (N,3), heading (N,) or None, bad (N,) bool)`` as
        float arrays; ``bad`` marks rows with a NaN or infinite entry.

    Raises
    ------
    TricycleInputError
        Wrong shapes (a contract violation, not a data problem) or a missing heading.
    """
    r = np.asarray(reflectors, dtype=float)
    b = np.asarray(bearings, dtype=float)
    if r.ndim != 3 or r.shape[1:] != (3, 2):
        raise input_error("triangulate", "reflectors", r.shape, "an array of shape (N, 3, 2)")
    n = r.shape[0]
    if b.shape != (n, 3):
        raise input_error("triangulate", "bearings", b.shape, f"an array of shape ({n}, 3)")
    # a NaN or ±inf anywhere in a row makes the row sum non-finite; explicit column sums (a
    # matrix product with ones would wake a BLAS helper thread for nothing)
    if finite:
        with np.errstate(all="ignore"):
            rr = r.reshape(n, 6)
            bad = ~np.isfinite(
                ((rr[:, 0] + rr[:, 1]) + (rr[:, 2] + rr[:, 3]) + (rr[:, 4] + rr[:, 5]))
                + (b[:, 0] + b[:, 1] + b[:, 2])
            )
    else:
        bad = np.zeros(n, dtype=bool)
    h = None
    if heading is not None:
        h = (
            np.broadcast_to(np.asarray(heading, dtype=float), (n,))
            if np.ndim(heading) == 0
            else (np.asarray(heading, dtype=float))
        )
        if h.shape != (n,):
            raise input_error("triangulate", "heading", h.shape, f"an array of shape ({n},)")
        bad = bad | ~np.isfinite(h)
    elif need_heading:
        raise input_error("triangulate", "heading", None, "the odometric heading (N,) [rad]")
    return r, b, h, bad


def collinear_rows(
    reflectors, x, y, sigma_bearing=QUANTISATION_SIGMA, cross=None, scale2=None, exact=None
):
    """Rows refused as collinear: coincident reflectors, or nearly collinear ones whose fix
    has a predicted error above :data:`COLLINEAR_MAX_ERROR` of their spacing.

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    x, y : ndarray, shape (N,)
        The candidate fix of P [m] (NaN where there is none).
    sigma_bearing : float
        Bearing noise of the predicted error [rad].
    cross, scale2 : ndarray, shape (N,), optional
        cross(R₁ − R₂, R₃ − R₂) [m²] and |R₁ − R₂|² + |R₃ − R₂|² [m²], if already computed.
    exact : ndarray of bool, shape (N,), optional
        Rows whose fix is an exact one (default all); the others (the absolute-angle
        method's critical-circle fallback, whose error is the heading's) are refused only
        for coincident reflectors.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    with np.errstate(all="ignore"):
        if cross is None or scale2 is None:
            x1 = reflectors[:, 0, 0] - reflectors[:, 1, 0]
            y1 = reflectors[:, 0, 1] - reflectors[:, 1, 1]
            x3 = reflectors[:, 2, 0] - reflectors[:, 1, 0]
            y3 = reflectors[:, 2, 1] - reflectors[:, 1, 1]
            cross = x1 * y3 - x3 * y1
            scale2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
        near = ~(np.abs(cross) > COLLINEAR_SCREEN * scale2)
        out = np.zeros(near.shape[0], dtype=bool)
        if not near.any():
            return out
        i = np.flatnonzero(near)
        r = reflectors[i]
        sc = scale2[i]
        side2 = np.minimum.reduce(
            [((r[:, a] - r[:, b]) ** 2).sum(-1) for a, b in ((0, 1), (1, 2), (0, 2))]
        )
        coincident = ~(side2 > COINCIDENT_TOL * sc)
        p = np.stack([x[i], y[i]], -1)
        cov = fix_covariance(r, p, sigma_bearing)
        err = np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])
        big = ~(err <= COLLINEAR_MAX_ERROR * np.sqrt(sc))
        if exact is not None:
            big &= exact[i]
        out[i] = coincident | big
        return out


def inconsistent_rows(reflectors, x, y, sin01, sin02):
    """Rows whose fix reproduces the bearings only modulo π (impossible bearings).

    Relative-angle resections use cot α, which cannot tell α from α + π: bearings that no
    pose can produce (noise near a reflector, a spurious reflection) give a point that sees
    a pair of reflectors under α + π. Such a row is caught by the sign of
    cross(R_i − P, R_j − P) against sin α_ij for the pairs (0, 1) and (0, 2).

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    x, y : ndarray, shape (N,)
        Candidate head centre [m].
    sin01, sin02 : ndarray, shape (N,)
        sin(θ₁ − θ₀), sin(θ₂ − θ₀).

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    ax = reflectors[:, 0, 0] - x
    ay = reflectors[:, 0, 1] - y
    bx = reflectors[:, 1, 0] - x
    by = reflectors[:, 1, 1] - y
    cx = reflectors[:, 2, 0] - x
    cy = reflectors[:, 2, 1] - y
    with np.errstate(invalid="ignore"):
        c01 = ax * by - ay * bx
        c02 = ax * cy - ay * cx
        return (c01 * sin01 < 0) & (np.abs(sin01) > ALIGN_TOL) | (c02 * sin02 < 0) & (
            np.abs(sin02) > ALIGN_TOL
        )


def clipped_cot(angle):
    """cot(angle) with its magnitude clipped to :data:`COT_MAX` (finite for every angle).

    Parameters
    ----------
    angle : ndarray
        Angle(s) [rad].

    Returns
    -------
    ndarray
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        c = 1.0 / np.tan(angle)
    c = np.nan_to_num(c, nan=COT_MAX, posinf=COT_MAX, neginf=-COT_MAX)
    return np.clip(c, -COT_MAX, COT_MAX)


def finalize(x, y, psi, status):
    """Blank the pose of rows that are not fixes and wrap the heading to [−π, π).

    Parameters
    ----------
    x, y, psi : ndarray, shape (N,)
        Candidate pose of P [m, m, rad].
    status : ndarray of int, shape (N,)
        Status codes.

    Returns
    -------
    tuple
        ``(x, y, psi, status)``, with NaN pose where the status is not a fix and
        non-finite results of a "fix" downgraded to ``STATUS_DEGENERATE``.
    """
    x, y, psi = (np.ascontiguousarray(v, dtype=float) for v in (x, y, psi))
    status = np.ascontiguousarray(status, dtype=np.int8)
    out = (np.empty(x.shape), np.empty(x.shape), np.empty(x.shape))
    st = np.empty(x.shape, dtype=np.int8)
    _finalize_kernel(
        x.reshape(-1), y.reshape(-1), psi.reshape(-1), status.reshape(-1), STATUS_CRITICAL,
        STATUS_DEGENERATE, *(v.reshape(-1) for v in out), st.reshape(-1),
    )  # fmt: skip
    return (*out, st)


@kernel
def _finalize_kernel(x, y, psi, status, critical, degenerate, xo, yo, po, so):
    """:func:`finalize` row by row: ψ wrapped (:func:`wrap_scalar`), a "fix" whose x + y + ψ
    is not finite downgraded to ``degenerate``, NaN pose where the status is not a fix."""
    for i in range(x.shape[0]):
        st = status[i]
        if st <= critical and not math.isfinite(x[i] + y[i] + psi[i]):
            st = degenerate
        so[i] = st
        if st <= critical:
            xo[i], yo[i], po[i] = x[i], y[i], wrap_scalar(psi[i])
        else:
            xo[i], yo[i], po[i] = math.nan, math.nan, math.nan


def count_aligned(any_aligned, a12, a23, a31, lim2):
    """Number of aligned pairs per row (cot² > ``lim2``), counted only where any is.

    Parameters
    ----------
    any_aligned : ndarray of bool, shape (N,)
        Rows where at least one pair may be aligned (the others count 0).
    a12, a23, a31 : ndarray, shape (N,)
        cot² of the bearing differences of the pairs 12, 23, 31.
    lim2 : float
        Threshold on cot² (``1 / ALIGN_TOL²``).

    Returns
    -------
    ndarray of int8, shape (N,)
    """
    n = np.zeros(a12.shape[0], dtype=np.int8)
    if any_aligned.any():
        i = np.flatnonzero(any_aligned)
        n[i] = (a12[i] > lim2).astype(np.int8) + (a23[i] > lim2) + (a31[i] > lim2)
    return n


def fast_status(r, k, bad):
    """Statuses of a ToTal fix from what :func:`validation.localizer.total.solve` found, then
    :func:`finalize` -- every rare condition resolved on its rows only.

    Parameters
    ----------
    r : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    k : dict
        :func:`~validation.localizer.total.solve`'s result (``x, y, psi, rare, n_aligned,
        wrong, singular, near, cross, scale2``).
    bad : ndarray of bool, shape (N,)
        Non-finite input.

    Returns
    -------
    tuple
        ``(x, y, psi, status)`` as :func:`status_and_finish` (same precedence).
    """
    x, y, rare = k["x"], k["y"], k["rare"]
    status = np.zeros(x.shape[0], dtype=np.int8)
    if rare.any():
        i = np.flatnonzero(rare)
        n_al = k["n_aligned"][i]
        st = np.zeros(i.size, dtype=np.int8)
        st[n_al == 1] = STATUS_ALIGNED
        st[k["wrong"][i]] = STATUS_DEGENERATE
        st[k["singular"][i]] = STATUS_SINGULAR
        st[n_al >= 2] = STATUS_DEGENERATE
        sub = k["near"][i]
        if sub.any():
            j = i[sub]
            st[sub] = np.where(
                collinear_rows(r[j], x[j], y[j], cross=k["cross"][j], scale2=k["scale2"][j]),
                STATUS_COLLINEAR,
                st[sub],
            )
        st[bad[i]] = STATUS_INVALID
        status[i] = st
    return finalize(x, y, k["psi"], status)


def status_and_finish(r, b, bad, x, y, psi, singular, n_aligned=None):
    """Statuses of a relative-angle method's candidate fixes, then :func:`finalize`.

    Parameters
    ----------
    r : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    b : ndarray, shape (N, 3)
        Bearings [rad].
    bad : ndarray of bool, shape (N,)
        Rows with non-finite input (``STATUS_INVALID``).
    x, y, psi : ndarray, shape (N,)
        Candidate pose of P [m, m, rad].
    singular : ndarray of bool, shape (N,)
        Rows on the critical circle (``STATUS_SINGULAR``).
    n_aligned : ndarray of int, shape (N,), optional
        Aligned pairs per row (:func:`count_aligned`); computed from the bearings if None.

    Returns
    -------
    tuple
        ``(x, y, psi, status)`` as :func:`finalize`. Precedence, lowest first: aligned,
        inconsistent (degenerate), singular, two aligned pairs (degenerate), collinear,
        invalid.
    """
    if n_aligned is None:
        s = np.sin(b[:, [1, 2, 2]] - b[:, [0, 0, 1]])
        n_aligned = (np.abs(s) < ALIGN_TOL).sum(axis=1)
    status = np.full(r.shape[0], STATUS_OK, dtype=np.int8)
    status[n_aligned == 1] = STATUS_ALIGNED
    wrong = inconsistent_rows(r, x, y, np.sin(b[:, 1] - b[:, 0]), np.sin(b[:, 2] - b[:, 0]))
    status[wrong] = STATUS_DEGENERATE
    status[singular] = STATUS_SINGULAR
    status[n_aligned >= 2] = STATUS_DEGENERATE
    status[collinear_rows(r, x, y)] = STATUS_COLLINEAR
    status[bad] = STATUS_INVALID
    return finalize(x, y, psi, status)
