"""Laser localizer (robot software): triangulation methods and the dynamic localizer.

Public entry point of the static problem: :func:`triangulate` (batch, vectorised over N
configurations) and :func:`triangulate_one` (one configuration). Methods: ``"absolute"`` (the
paper's absolute-angle method), ``"relative"`` (intersection of arcs), ``"total"`` (ToTal,
Pierlot & Van Droogenbroeck 2014) and ``"hybrid"`` (ToTal off the critical-circle band, the
absolute-angle method with the odometric heading inside it; the default). Statuses are
defined in :mod:`tricycle_workbench.validation.localizer.geometry`.

Modules: :mod:`~tricycle_workbench.validation.localizer.geometry` (statuses, shared kernels),
:mod:`~validation.localizer.absolute`, :mod:`~validation.localizer.relative`,
:mod:`~validation.localizer.total`, :mod:`~validation.localizer.hybrid` (one method each),
:mod:`~tricycle_workbench.validation.localizer.scalar` (pure-Python single-pose path),
:mod:`~tricycle_workbench.validation.localizer.covariance` (linearised accuracy floor, best triple),
:mod:`~validation.localizer.dynamic` (the vectorised dynamic localizer of N runs: consistent
triangulation, association, health, least squares, inconsistent baseline; its docstring
documents the ``reset / set_odometry / propagate / update / process / estimate`` API),
:mod:`~validation.localizer.ekf` (EKF variant), :mod:`~validation.localizer.sequence` (the
factory ``make_localizer`` and one vehicle's logs in sequence, the path of ``tricycle
localize``), :mod:`~validation.localizer.logs` (CSV logs).
"""

from collections import namedtuple

import numpy as np

from tricycle_workbench.core.errors import input_error
from tricycle_workbench.validation.localizer import absolute, hybrid, relative, scalar, total
from tricycle_workbench.validation.localizer.covariance import HEADING_SIGMA, QUANTISATION_SIGMA
from tricycle_workbench.validation.localizer.geometry import (
    FIX_STATUSES,
    STATUS_ALIGNED,
    STATUS_COLLINEAR,
    STATUS_CRITICAL,
    STATUS_DEGENERATE,
    STATUS_INVALID,
    STATUS_NAMES,
    STATUS_OK,
    STATUS_SINGULAR,
    check_inputs,
    is_fix,
)

__all__ = [
    "FIX_STATUSES",
    "METHODS",
    "STATUS_ALIGNED",
    "STATUS_COLLINEAR",
    "STATUS_CRITICAL",
    "STATUS_DEGENERATE",
    "STATUS_INVALID",
    "STATUS_NAMES",
    "STATUS_OK",
    "STATUS_SINGULAR",
    "Fix",
    "is_fix",
    "triangulate",
    "triangulate_one",
]

METHODS = {
    "absolute": absolute.absolute,
    "relative": relative.relative,
    "total": total.total,
    "hybrid": hybrid.hybrid,
}
_NEEDS_HEADING = ("absolute", "hybrid")
#: Rows processed per block: keeps the temporaries in cache (≈2× faster at N = 10⁶).
CHUNK = 32768

Fix = namedtuple("Fix", "x y psi status")
Fix.__doc__ = "One fix: pose of P (x [m], y [m], psi [rad]) and its status code."


def triangulate(method, reflectors, bearings, heading=None, **options):
    """Three-reflector resection for N configurations at once.

    Parameters
    ----------
    method : {"absolute", "relative", "total", "hybrid"}
        Triangulation method.
    reflectors : array_like, shape (N, 3, 2)
        World positions of the three reflectors of each configuration [m].
    bearings : array_like, shape (N, 3)
        Bearings of the reflectors relative to the chassis axis, measured at the head centre
        P [rad].
    heading : array_like, shape (N,), optional
        Odometric heading estimate ψ̂ [rad]; required by ``absolute`` and ``hybrid``.
    **options
        Options of the absolute and hybrid methods (``sigma_bearing``, ``sigma_heading``
        — scalar or (N,) — and ``delta_method`` for absolute); ignored by the others.

    Returns
    -------
    x, y, psi : ndarray, shape (N,)
        Pose of the head centre P and the heading [m, m, rad]; NaN where no fix.
    status : ndarray of int8, shape (N,)
        Status codes (``STATUS_NAMES``; a fix where ``status <= STATUS_CRITICAL``).

    Raises
    ------
    TricycleInputError
        Unknown method, wrong shapes, missing heading. Bad *data* (NaN, degenerate
        geometry) never raises: it gives a status.
    """
    if method not in METHODS:
        raise input_error("triangulate", "method", method, " | ".join(METHODS))
    func = METHODS[method]
    if method in _NEEDS_HEADING and heading is None:
        raise input_error("triangulate", "heading", None, f"an odometric heading for {method!r}")
    r = np.asarray(reflectors, dtype=float)
    b = np.asarray(bearings, dtype=float)
    n = r.shape[0] if r.ndim else 0
    h = None
    if heading is not None and method in _NEEDS_HEADING:
        h = np.asarray(heading, dtype=float)
        if h.ndim == 0:
            h = np.full(n, float(h))
    if method not in _NEEDS_HEADING:
        options = {}  # relative-angle methods take no options
    if n <= CHUNK:
        return func(r, b, h, **options) if h is not None else func(r, b)
    check_inputs(r, b, h, finite=False)  # shape errors before any work (rows: per block)
    out = [np.empty(n), np.empty(n), np.empty(n), np.empty(n, dtype=np.int8)]
    if method == "hybrid":
        return _hybrid_blocks(r, b, h, n, out, **options)
    for lo in range(0, n, CHUNK):
        sl = slice(lo, lo + CHUNK)
        opts = {k: (v[sl] if np.ndim(v) else v) for k, v in options.items()}
        res = func(r[sl], b[sl], h[sl], **opts) if h is not None else func(r[sl], b[sl])
        for o, v in zip(out, res, strict=True):
            o[sl] = v
    return tuple(out)


def _hybrid_blocks(r, b, h, n, out, sigma_bearing=QUANTISATION_SIGMA, sigma_heading=HEADING_SIGMA):
    """The hybrid method by blocks: ToTal and the band screen block by block (in cache), then
    the decision and the re-solves of the few screened rows of every block in one call each
    (:func:`validation.localizer.hybrid.decide` and ``resolve`` are row-wise: the same
    result as block by block, without their fixed cost per block)."""
    sh = np.asarray(sigma_heading, dtype=float)
    ics, screened = [], []
    for lo in range(0, n, CHUNK):
        sl = slice(lo, lo + CHUNK)
        bad = ~np.isfinite(h[sl])  # shapes checked by the caller; select finds the rest
        *res, ic, sc = hybrid.select(r[sl], b[sl], bad, sigma_bearing, sh[sl] if sh.ndim else sh)
        for o, v in zip(out, res, strict=True):
            o[sl] = v
        ics.append(ic + lo)
        screened.append(sc)
    ic = np.concatenate(ics)
    screened = [np.concatenate(v) for v in zip(*screened, strict=True)]
    ia = hybrid.decide(r, h, ic, screened, sigma_bearing, sh)
    if ia.size:
        hybrid.resolve(
            np.take(r.reshape(-1, 6), ia, axis=0).reshape(-1, 3, 2),
            np.take(b, ia, axis=0), h[ia], sh[ia] if sh.ndim else sh, ia, *out, sigma_bearing,
        )  # fmt: skip
    return tuple(out)


def triangulate_one(method, reflectors, bearings, heading=None, **options):
    """One configuration: the scalar path of :func:`triangulate`.

    ``total`` and ``hybrid`` (outside the critical-circle screen) run in pure Python
    (:mod:`validation.localizer.scalar`, a few µs); the other cases call the batch path.

    Parameters
    ----------
    method : str
        As :func:`triangulate`.
    reflectors : array_like, shape (3, 2)
        Reflector positions [m].
    bearings : array_like, shape (3,)
        Bearings [rad].
    heading : float, optional
        Odometric heading [rad].

    Returns
    -------
    Fix
        ``(x, y, psi, status)`` as Python floats and int.
    """
    if method == "total":
        return Fix(*scalar.total_one(reflectors, bearings))
    if method == "hybrid" and heading is not None:
        res = scalar.hybrid_one(reflectors, bearings, heading, **options)
        if res is not None:
            return Fix(*res)
    h = None if heading is None else [float(heading)]
    x, y, p, s = triangulate(
        method, np.asarray(reflectors, float)[None], np.asarray(bearings, float)[None], h, **options
    )
    return Fix(float(x[0]), float(y[0]), float(p[0]), int(s[0]))
