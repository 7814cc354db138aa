"""ToTal three-object triangulation (Pierlot & Van Droogenbroeck 2014), vectorised.

Implemented from the published description (IEEE T-RO 30(3):566–577, 2014, Algorithm 1):
shift the frame to R₂, compute the two cotangents T₁₂ = cot(θ₂ − θ₁), T₂₃ = cot(θ₃ − θ₂)
and the third one from the identity T₃₁ = (1 − T₁₂T₂₃)/(T₁₂ + T₂₃), form the modified
circle centres (x'_ij, y'_ij), the parameter k'₃₁ and the determinant D; then
P = R₂ + k'₃₁ (y'₁₂ − y'₂₃, x'₂₃ − x'₁₂)/D and ψ = atan2(R₁ − P) − θ₁. Cotangents of 0 or π
are clipped to ±1e8 as in the published code (P aligned with two reflectors). ``1/|D|`` is
the method's reliability figure; D = 0 on the critical circle (status ``STATUS_SINGULAR``).
"""

import numpy as np

from tricycle_workbench.validation.localizer.geometry import COT_MAX, check_inputs, fast_status

__all__ = ["SINGULAR_TOL", "finite_rows", "reliability", "total", "total_core"]

#: |D| / (|R₁ − R₂|² + |R₃ − R₂|²) below which ToTal reports ``STATUS_SINGULAR`` (on the
#: critical circle to about 1e-5 of the reflector spacing).
SINGULAR_TOL = 1e-12


def _cot(a, b):
    """cot(b − a) clipped to ±COT_MAX (as :func:`~validation.localizer.geometry.clipped_cot`
    for every finite input, without its NaN pass: a NaN only comes from a NaN input, and such
    a row is ``STATUS_INVALID`` anyway)."""
    t = np.subtract(b, a)
    np.tan(t, out=t)
    np.divide(1.0, t, out=t)
    return np.clip(t, -COT_MAX, COT_MAX, out=t)


def _kernel(reflectors, bearings):
    """ToTal's arithmetic (module docstring); every intermediate the callers reuse.

    Returns
    -------
    dict
        ``x, y, psi`` (pose of P), ``d`` (the determinant), ``scale2`` (|R₁ − R₂|² +
        |R₃ − R₂|²), ``cross`` (cross(R₁ − R₂, R₃ − R₂)), ``t12, t23, t31`` (cotangents),
        ``x1, y1, x3, y3`` (R₁, R₃ relative to R₂), ``x12 … y31`` (modified centres),
        ``dx12, dy12``, ``f`` (k′₃₁/D); lengths [m], areas [m²].
    """
    b0, b1, b2 = bearings[:, 0], bearings[:, 1], bearings[:, 2]
    r2x, r2y = reflectors[:, 1, 0], reflectors[:, 1, 1]
    x1 = reflectors[:, 0, 0] - r2x
    y1 = reflectors[:, 0, 1] - r2y
    x3 = reflectors[:, 2, 0] - r2x
    y3 = reflectors[:, 2, 1] - r2y
    t12 = _cot(b0, b1)
    t23 = _cot(b1, b2)
    t31 = t12 * t23
    np.subtract(1.0, t31, out=t31)
    np.divide(t31, t12 + t23, out=t31)
    np.clip(t31, -COT_MAX, COT_MAX, out=t31)
    x12 = x1 + t12 * y1
    y12 = y1 - t12 * x1
    x23 = x3 - t23 * y3
    y23 = y3 + t23 * x3
    x31 = (x3 + x1) + t31 * (y3 - y1)
    y31 = (y3 + y1) - t31 * (x3 - x1)
    cross = x1 * y3 - x3 * y1
    k31 = x1 * x3 + y1 * y3 + t31 * cross
    dx12 = x12 - x23
    dy12 = y12 - y23
    d = dx12 * (y23 - y31) - dy12 * (x23 - x31)
    f = k31 / d
    xr = r2x + f * dy12
    yr = r2y - f * dx12
    psi = np.arctan2(reflectors[:, 0, 1] - yr, reflectors[:, 0, 0] - xr) - b0
    scale2 = x1 * x1 + y1 * y1 + x3 * x3 + y3 * y3
    return {
        "x": xr, "y": yr, "psi": psi, "d": d, "scale2": scale2, "cross": cross,
        "t12": t12, "t23": t23, "t31": t31, "x1": x1, "y1": y1, "x3": x3, "y3": y3,
        "x12": x12, "y12": y12, "x23": x23, "y23": y23, "x31": x31, "y31": y31,
        "dx12": dx12, "dy12": dy12, "f": f,
    }  # fmt: skip


@np.errstate(all="ignore")
def total_core(reflectors, bearings, extras=False):
    """ToTal arithmetic without validation or status (the fast kernel).

    Parameters
    ----------
    reflectors : ndarray, shape (N, 3, 2)
        Reflector positions [m].
    bearings : ndarray, shape (N, 3)
        Bearings relative to the chassis axis [rad].
    extras : bool
        Also return the intermediates the hybrid method's screen reuses.

    Returns
    -------
    tuple
        ``(x, y, psi, D, scale2)``: pose of P [m, m, rad], the determinant D [m²] and
        |R₁ − R₂|² + |R₃ − R₂|² [m²] (to normalise D); with ``extras``
        also ``(sides2, t12, t23, t31, dist2sq, rmax2)``: the squared sides of the
        modified-centre triangle opposite each pair (= 4|C_a − C_b|², for the worst pair
        12, 23, 31) [m²], the three cotangents, |P − R₂|² [m²] and max |R_k − R₂|² [m²].
    """
    k = _kernel(reflectors, bearings)
    out = (k["x"], k["y"], k["psi"], k["d"], k["scale2"])
    if not extras:
        return out
    dx, dy = k["x23"] - k["x31"], k["y23"] - k["y31"]
    s23_31 = dx * dx + dy * dy
    dx, dy = k["x31"] - k["x12"], k["y31"] - k["y12"]
    s31_12 = dx * dx + dy * dy
    s12_23 = k["dx12"] ** 2 + k["dy12"] ** 2
    dist2sq = k["f"] * k["f"] * s12_23
    x1, y1, x3, y3 = k["x1"], k["y1"], k["x3"], k["y3"]
    rmax2 = np.maximum(x1 * x1 + y1 * y1, x3 * x3 + y3 * y3)
    return (*out, (s23_31, s31_12, s12_23), k["t12"], k["t23"], k["t31"], dist2sq, rmax2)


def finite_rows(k, bearings):
    """Rows whose inputs are all finite, from ToTal's differences (no extra pass over the
    reflectors: R₂ enters every difference, R₁ and R₃ one pair each)."""
    with np.errstate(all="ignore"):
        return np.isfinite(
            (k["x1"] + k["y1"]) + (k["x3"] + k["y3"])
            + (bearings[:, 0] + bearings[:, 1] + bearings[:, 2])
        )  # fmt: skip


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
    r, b, _, _ = check_inputs(reflectors, bearings, finite=False)
    k = _kernel(r, b)
    bad = ~finite_rows(k, b)
    t12, t23, t31 = k["t12"], k["t23"], k["t31"]
    singular = ~(np.abs(k["d"]) > SINGULAR_TOL * k["scale2"])
    return fast_status(
        r, b[:, 0], b[:, 1], b[:, 2], bad, k["x"], k["y"], k["psi"],
        t12 * t12, t23 * t23, t31 * t31, singular, k["cross"], k["scale2"],
    )  # fmt: skip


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
