"""The absolute-angle and hybrid methods on the critical circle (issue 11).

Thousands of poses on (and within a millimetre of) the circle through the three reflectors,
with exact and with quantised bearings (65535-count encoder, +Δ/2) and an odometric heading
with a 0.2° error: neither method may return ``STATUS_OK`` (or aligned) with an error beyond
the predicted error of an exact fix, and a ``STATUS_CRITICAL`` row stays within the predicted
error of the odometric-heading fallback for the heading error actually applied.
"""

import math

import numpy as np
import pytest

from tricycle_workbench.validation.localizer import triangulate
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    drms,
    fallback_covariance,
    fix_covariance,
)
from tricycle_workbench.validation.localizer.geometry import (
    STATUS_ALIGNED,
    STATUS_CRITICAL,
    STATUS_NAMES,
    STATUS_OK,
)

DELTA = 2 * math.pi / 65535


def on_circle(n, seed=0, radial=0.0):
    """Random reflector triangles and poses on their circumcircle (± ``radial`` [m])."""
    rng = np.random.default_rng(seed)
    refl = rng.uniform(-15.0, 15.0, (n, 3, 2))
    a, b, c = refl[:, 0], refl[:, 1], refl[:, 2]
    d = 2 * (
        a[:, 0] * (b[:, 1] - c[:, 1])
        + b[:, 0] * (c[:, 1] - a[:, 1])
        + c[:, 0] * (a[:, 1] - b[:, 1])
    )
    a2, b2, c2 = (a**2).sum(1), (b**2).sum(1), (c**2).sum(1)
    ux = (a2 * (b[:, 1] - c[:, 1]) + b2 * (c[:, 1] - a[:, 1]) + c2 * (a[:, 1] - b[:, 1])) / d
    uy = (a2 * (c[:, 0] - b[:, 0]) + b2 * (a[:, 0] - c[:, 0]) + c2 * (b[:, 0] - a[:, 0])) / d
    rad = np.hypot(a[:, 0] - ux, a[:, 1] - uy)
    ang = rng.uniform(0.0, 2 * np.pi, n)
    rr = rad + rng.uniform(-radial, radial, n)
    p = np.stack([ux + rr * np.cos(ang), uy + rr * np.sin(ang)], -1)
    dmin = np.hypot(*(refl - p[:, None]).transpose(2, 0, 1)).min(1)
    keep = (rad < 20.0) & (dmin > 0.5)
    psi = rng.uniform(-np.pi, np.pi, n)
    dd = refl - p[:, None]
    th = np.mod(np.arctan2(dd[..., 1], dd[..., 0]) - psi[:, None], 2 * np.pi)
    h = psi + rng.normal(0.0, HEADING_SIGMA, n)
    return refl[keep], th[keep], h[keep], p[keep], psi[keep]


def circle_statistics(n=6000, seed=0, radial=0.0):
    """Counts by status and worst errors of absolute and hybrid on the circle (see module)."""
    refl, th, h, p, psi = on_circle(n, seed, radial)
    dh = np.abs(h - psi)
    fb = drms(fallback_covariance(refl, p, QUANTISATION_SIGMA, np.maximum(dh, 1e-9)))
    ex = drms(fix_covariance(refl, p, QUANTISATION_SIGMA))
    out = {}
    for bname, b in (("exact", th), ("quantised", (np.floor(th / DELTA) + 0.5) * DELTA)):
        for m in ("absolute", "hybrid"):
            x, y, _, s = triangulate(m, refl, b, h)
            e = np.hypot(x - p[:, 0], y - p[:, 1])
            ok = (s == STATUS_OK) | (s == STATUS_ALIGNED)
            crit = s == STATUS_CRITICAL
            out[bname, m] = {
                "n": int(s.size),
                "counts": {
                    STATUS_NAMES[k]: int(v) for k, v in enumerate(np.bincount(s, minlength=7)) if v
                },
                "ok_max_error_m": float(e[ok].max()) if ok.any() else 0.0,
                "ok_max_over_bound": float((e[ok] / ex[ok]).max()) if ok.any() else 0.0,
                "critical_max_error_m": float(e[crit].max()) if crit.any() else 0.0,
                "critical_max_over_bound": float((e[crit] / fb[crit]).max()) if crit.any() else 0.0,
            }
    return out


@pytest.mark.parametrize("radial", [0.0, 1e-3])
def test_never_ok_beyond_predicted_error_on_the_circle(radial):
    stats = circle_statistics(6000, seed=1 if radial else 0, radial=radial)
    print()
    for key, st in stats.items():
        print(key, st)
    for key, st in stats.items():
        assert st["n"] > 3000
        # every pose is a fix (OK / aligned / critical-circle), never a no-fix or a wild OK
        assert (
            sum(v for k, v in st["counts"].items() if k in ("ok", "aligned", "critical-circle"))
            == st["n"]
        ), key
        # an OK row: within 5× the predicted DRMS of an exact fix at the true pose
        assert st["ok_max_over_bound"] <= 5.0, (key, st)
        # a critical-circle row: within 3× the fallback's predicted DRMS for the heading error
        assert st["critical_max_over_bound"] <= 3.0, (key, st)
        if radial == 0.0:
            assert st["counts"].get("ok", 0) == 0, key  # exactly on it: always the fallback


# -- collinear reflectors: decided by predicted error, scale-relative (issue 11) -----------


def _bearings(refl, p, psi=0.3):
    d = refl[None] - p[:, None]
    return np.arctan2(d[..., 1], d[..., 0]) - psi


@pytest.mark.parametrize("method", ["absolute", "hybrid", "total", "relative"])
@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_collinear_by_predicted_error_and_scale_free(method, scale):
    """Reflectors on a line, or 1e-6 (relative) off it: poses off the line are solved to
    1e-9 of the scale; poses whose predicted DRMS exceeds 1 % of the reflector spacing (within
    about 0.1 mm of the line at 10 m) are refused as collinear; the whole picture scales."""
    from tricycle_workbench.validation.localizer.geometry import (
        COLLINEAR_MAX_ERROR,
        STATUS_COLLINEAR,
    )

    rng = np.random.default_rng(3)
    for off in (0.0, 1e-6):
        refl = np.array([[0.0, 0.0], [5.0, 1.0 + off], [10.0, 2.0]]) * scale
        # solvable: 1 m to 8 m off the line
        n = 400
        u = rng.uniform(-5.0, 15.0, n)
        v = rng.choice([-1.0, 1.0], n) * rng.uniform(1.0, 8.0, n)
        nrm = np.array([-1.0, 5.0]) / math.hypot(1.0, 5.0)
        p = (np.stack([u, 0.2 * u], -1) + v[:, None] * nrm) * scale
        keep = np.hypot(*(refl[None] - p[:, None]).transpose(2, 0, 1)).min(1) > 0.5 * scale
        p = p[keep]
        b = _bearings(refl, p)
        x, y, _, s = triangulate(
            method, np.broadcast_to(refl, (len(p), 3, 2)), b, np.full(len(p), 0.3)
        )
        assert (s <= STATUS_ALIGNED).all(), (off, np.bincount(s))
        assert np.hypot(x - p[:, 0], y - p[:, 1]).max() <= 1e-9 * 10 * scale
        # unsolvable: 1e-5 of the spacing off the line, predicted error far above the bound
        p2 = (np.array([[4.0, 0.8]]) + 1e-5 * nrm) * scale
        b2 = _bearings(refl, p2)
        _, _, _, s2 = triangulate(method, refl[None], b2, np.array([0.3 + 1e-3]))
        pred = drms(fix_covariance(refl[None], p2, QUANTISATION_SIGMA))[0]
        assert pred > COLLINEAR_MAX_ERROR * math.hypot(*(refl[0] - refl[1]), *(refl[2] - refl[1]))
        if method in ("total", "relative"):
            assert s2[0] in (STATUS_COLLINEAR, 3), s2  # refused (collinear, or singular)
        else:  # the fallback is fine on the line (the collinear triple's critical circle)
            assert s2[0] in (STATUS_COLLINEAR, STATUS_CRITICAL), s2
