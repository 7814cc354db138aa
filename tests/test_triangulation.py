"""Triangulation methods: exactness, PyGeodesy oracle, noisy agreement, degenerate inputs,
the near-critical-circle claim (SPEC §7.1-7.2, issue 5)."""

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pygeodesy import Vector3d
from pygeodesy.resections import ResectionError, pierlot

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.validation.localizer import (
    CHUNK,
    METHODS,
    STATUS_ALIGNED,
    STATUS_COLLINEAR,
    STATUS_CRITICAL,
    STATUS_DEGENERATE,
    STATUS_INVALID,
    STATUS_OK,
    STATUS_SINGULAR,
    is_fix,
    triangulate,
    triangulate_one,
)
from tricycle_workbench.validation.localizer.absolute import absolute
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    QUANTISATION_SIGMA,
    fix_covariance,
    prefer_fallback,
)

ALL = ("absolute", "relative", "total", "hybrid")


def true_bearings(refl, p, psi):
    """Independent forward model: bearing of each reflector from P, chassis frame."""
    d = refl - p[:, None, :]
    return np.arctan2(d[..., 1], d[..., 0]) - psi[:, None]


def random_configs(rng, n, span=20.0):
    refl = rng.uniform(-span, span, (n, 3, 2))
    p = rng.uniform(-span, span, (n, 2))
    psi = rng.uniform(-np.pi, np.pi, n)
    return refl, p, psi


def well_conditioned(refl, p, bearings):
    """Away from singularities: reflectors not collinear, no pair within 3° of alignment, no
    reflector within 0.5 m, predicted exact-fix DRMS (σ = 1 rad) below 1e3 m (far from the
    critical circle)."""
    a = bearings[:, [1, 2, 2]] - bearings[:, [0, 0, 1]]
    d = np.hypot(*(refl - p[:, None, :]).transpose(2, 0, 1))
    cov = fix_covariance(refl, p, 1.0)
    drms = np.sqrt(cov[:, 0, 0] + cov[:, 1, 1])
    e1, e2 = refl[:, 1] - refl[:, 0], refl[:, 2] - refl[:, 0]
    cross = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    spread = cross > 1e-2 * np.maximum((e1**2).sum(1), (e2**2).sum(1))  # not collinear
    return (np.abs(np.sin(a)) > 0.05).all(1) & (d > 0.5).all(1) & (drms < 1e3) & spread


def run(method, refl, bearings, heading):
    return triangulate(
        method, refl, bearings, heading if method in ("absolute", "hybrid") else None
    )


def test_noise_free_exact_every_method():
    rng = np.random.default_rng(1)
    refl, p, psi = random_configs(rng, 20000)
    b = true_bearings(refl, p, psi)
    keep = well_conditioned(refl, p, b)
    heading = psi + rng.normal(0.0, 0.02, psi.shape)  # odometric heading error ~1°
    # the absolute method is exact off its critical band: exclude the predicted band
    keep &= ~prefer_fallback(refl, p, QUANTISATION_SIGMA, HEADING_SIGMA)
    refl, p, psi, b, heading = refl[keep], p[keep], psi[keep], b[keep], heading[keep]
    assert len(p) > 15000
    for m in ALL:
        x, y, ps, s = run(m, refl, b, heading)
        assert (s == STATUS_OK).all(), m
        assert np.max(np.hypot(x - p[:, 0], y - p[:, 1])) <= 1e-9, m
        assert np.max(np.abs(wrap_angle(ps - psi))) <= 1e-9, m


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-30, 30), min_size=6, max_size=6),
    st.floats(-15, 15),
    st.floats(-15, 15),
    st.floats(-math.pi, math.pi),
    st.floats(-0.1, 0.1),
)
def test_noise_free_exact_property(coords, px, py, psi, herr):
    refl = np.array(coords).reshape(1, 3, 2)
    p = np.array([[px, py]])
    b = true_bearings(refl, p, np.array([psi]))
    if not well_conditioned(refl, p, b)[0]:
        return
    if prefer_fallback(refl, p)[0]:
        return
    for m in ALL:
        x, y, ps, s = run(m, refl, b, np.array([psi + herr]))
        assert s[0] == STATUS_OK
        scale = max(1.0, np.abs(refl).max())
        assert math.hypot(x[0] - px, y[0] - py) <= 1e-9 * scale
        assert abs(wrap_angle(ps[0] - psi)) <= 1e-9 * scale


def test_agrees_with_pygeodesy_pierlot():
    rng = np.random.default_rng(2)
    refl, p, psi = random_configs(rng, 400)
    b = true_bearings(refl, p, psi) + rng.normal(0.0, 1e-3, (400, 3))  # noisy: any pose
    keep = well_conditioned(refl, p, b)
    refl, b, psi = refl[keep], b[keep], psi[keep]
    ours = {m: run(m, refl, b, psi) for m in ALL}
    n_cmp = 0
    for k in range(len(b)):
        v = [Vector3d(*refl[k, i], 0.0) for i in range(3)]
        a12 = math.degrees(b[k, 1] - b[k, 0]) % 360.0
        a23 = math.degrees(b[k, 2] - b[k, 1]) % 360.0
        try:
            q = pierlot(v[0], v[1], v[2], a12, a23)
        except ResectionError:
            continue
        n_cmp += 1
        for m in ALL:
            x, y, _, s = (arr[k] for arr in ours[m])
            if m in ("absolute", "hybrid") and s == STATUS_CRITICAL:
                continue
            assert math.hypot(x - q.x, y - q.y) <= 1e-9 * max(1.0, abs(q.x), abs(q.y)), m
    assert n_cmp > 300


def test_noisy_bearings_all_exact_methods_same_pose():
    """Three bearings, three unknowns: with noise every exact method returns the same pose,
    and that pose reproduces the noisy bearings exactly (SPEC §7.1 "What this buys")."""
    rng = np.random.default_rng(3)
    refl, p, psi = random_configs(rng, 5000, span=15.0)
    b = true_bearings(refl, p, psi) + rng.normal(0.0, 2e-3, (5000, 3))
    keep = well_conditioned(refl, p, b)
    heading = psi + rng.normal(0.0, 0.01, psi.shape)
    keep &= ~prefer_fallback(refl, p)
    refl, b, heading = refl[keep], b[keep], heading[keep]
    res = {m: run(m, refl, b, heading) for m in ALL}
    ok = res["total"][3] == STATUS_OK
    # bearings no pose can produce (noise close to a reflector) are flagged, by every method
    assert ok.mean() > 0.99
    for m in ALL:
        np.testing.assert_array_equal(res[m][3] == STATUS_OK, ok)
        assert (res[m][3][~ok] == STATUS_DEGENERATE).all()
    refl, b, heading = refl[ok], b[ok], heading[ok]
    res = {m: tuple(v[ok] for v in res[m]) for m in ALL}
    for m in ALL:
        x, y, ps, _s = res[m]
        # the fix reproduces every measured bearing (independent forward model)
        pred = true_bearings(refl, np.stack([x, y], -1), ps)
        assert np.max(np.abs(wrap_angle(pred - b))) < 1e-9
        for other in ALL:
            xo, yo, po, _ = res[other]
            assert np.max(np.hypot(x - xo, y - yo)) < 1e-8
            assert np.max(np.abs(wrap_angle(ps - po))) < 1e-9
    # the paper's weighted mean (7) of the three corrected intersections: the same point
    xw, yw, _, sw = absolute(refl, b, heading, average="weighted")
    assert (sw == STATUS_OK).all()
    assert np.max(np.hypot(xw - res["absolute"][0], yw - res["absolute"][1])) < 1e-8
    # the paper's area-ratio variant gives the same pose
    xa, ya, _pa, _sa = absolute(refl, b, heading, delta_method="area")
    assert np.max(np.hypot(xa - res["total"][0], ya - res["total"][1])) < 1e-7


def test_delta_methods_large_heading_error():
    """e^{2iδ} recovers heading errors up to ±85°; the arcsin of the paper's recipe loses
    precision as |δ| → 90° (r → 2) — the reason the complex identity is the default."""
    rng = np.random.default_rng(4)
    refl, p, psi = random_configs(rng, 4000, span=15.0)
    b = true_bearings(refl, p, psi)
    keep = well_conditioned(refl, p, b) & ~prefer_fallback(refl, p)
    refl, p, psi, b = refl[keep], p[keep], psi[keep], b[keep]
    delta = rng.choice([-1, 1], len(psi)) * np.radians(rng.uniform(60.0, 85.0, len(psi)))
    # σ_ψ of the band decision set to the heading errors actually applied
    sig = math.radians(85.0)
    x, y, _, s = absolute(refl, b, psi + delta, delta_method="complex", sigma_heading=sig)
    err_c = np.hypot(x - p[:, 0], y - p[:, 1])
    assert (s == STATUS_OK).all()
    assert np.max(err_c) < 1e-8
    x, y, _ps, s = absolute(refl, b, psi + delta, delta_method="area")
    err_a = np.hypot(x - p[:, 0], y - p[:, 1])
    assert np.median(err_a) > np.median(err_c)


def test_screen_and_hybrid_match_full_decision():
    """The cheap screen does not change decisions: absolute with and without it, and the
    hybrid, choose the fallback on exactly the same configurations (noisy, σ_ψ = 0.2°;
    0 mismatches in 1.8·10⁶ measured while calibrating, 6·10⁴ here)."""
    rng = np.random.default_rng(5)
    n = 60000
    refl, p, psi = random_configs(rng, n)
    b = true_bearings(refl, p, psi) + rng.uniform(-0.5, 0.5, (n, 3)) * 2 * np.pi / 65535
    heading = psi + rng.normal(0.0, HEADING_SIGMA, n)
    _, _, _, s_full = absolute(refl, b, heading, screen=False)
    _, _, _, s_scr = absolute(refl, b, heading)
    _, _, _, s_hyb = triangulate("hybrid", refl, b, heading)
    assert 100 < np.count_nonzero(s_full == STATUS_CRITICAL) < n // 10
    np.testing.assert_array_equal(s_full, s_scr)
    np.testing.assert_array_equal(s_full, s_hyb)


def test_absolute_compiled_matches_numpy_bit_for_bit():
    """The default absolute-angle method runs in two kernels (``_compiled``); the numpy path
    of every option (``_numpy``) with the same options gives the same bits: random noisy
    configurations, on and 1 mm off the critical circle (exact and quantised bearings),
    hostile rows, σ_ψ scalar and per row, with and without the screen."""
    from tricycle_workbench.validation.localizer import absolute as absolute_module
    from tricycle_workbench.validation.localizer.geometry import check_inputs

    rng = np.random.default_rng(21)
    n = 6000
    refl, p, psi = random_configs(rng, n)
    # a third of the rows with P on (or 1 mm off) the circle through the reflectors
    m = n // 3
    c = rng.uniform(-5.0, 5.0, (m, 2))
    rad = rng.uniform(1.0, 8.0, m)
    ang = rng.uniform(0.0, 2 * np.pi, (m, 4))
    pts = c[:, None, :] + rad[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)
    refl[:m], p[:m] = pts[:, :3], pts[:, 3] + rng.normal(0.0, 1e-3, (m, 2)) * (
        rng.random((m, 1)) < 0.5
    )
    exact = true_bearings(refl, p, psi)
    quantised = (np.floor(np.mod(exact, 2 * np.pi) / (2 * np.pi / 65535)) + 0.5) * (
        2 * np.pi / 65535
    )
    heading = psi + rng.normal(0.0, HEADING_SIGMA, n)
    refl[m, 0] = np.nan  # hostile rows: NaN, inf, coincident, collinear, aligned, NaN heading
    quantised[m + 1, 1] = exact[m + 1, 1] = np.inf
    refl[m + 2, 1] = refl[m + 2, 0]
    refl[m + 3, 2] = 0.5 * (refl[m + 3, 0] + refl[m + 3, 1])
    quantised[m + 4, 1], exact[m + 4, 1] = quantised[m + 4, 0], exact[m + 4, 0]
    heading[m + 5] = np.nan
    per_row = rng.uniform(0.2, 5.0, n) * HEADING_SIGMA
    seen = set()
    for b in (exact, quantised):
        r, bb, h, bad = check_inputs(refl, b, heading, need_heading=True)
        for sh in (HEADING_SIGMA, per_row):
            for screen in (True, False):
                args = (r, bb, h, bad.copy(), 1e-4, sh)
                fast = absolute_module._compiled(*args, screen)
                ref = absolute_module._numpy(*args, "complex", "best", screen)
                for u, v in zip(fast, ref, strict=True):
                    np.testing.assert_array_equal(u, v)
                seen.update(np.unique(ref[3]).tolist())
    assert {STATUS_OK, STATUS_CRITICAL, STATUS_INVALID} <= seen and len(seen) >= 5, seen


def _no_warnings(func, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return func(*args, **kwargs)


@pytest.mark.parametrize("method", ALL)
def test_degenerate_inputs_have_statuses(method):
    psi = 0.3
    good = np.array([[0.0, 0.0], [10.0, 0.0], [4.0, 7.0]])
    collinear = np.array([[0.0, 0.0], [5.0, 1.0], [10.0, 2.0]])
    coincident = np.array([[1.0, 1.0], [1.0, 1.0], [4.0, 7.0]])
    p_in = np.array([[4.0, 2.0]])
    p_between = np.array([[5.0, 0.0]])  # between R1 and R2: α12 = π
    p_beyond = np.array([[14.0, 0.0]])  # beyond R2: α12 = 0 (coincident bearings)
    # the circumcircle of `good`: centre (5, yc)
    yc = (16.0 + 49.0 - 40.0) / 14.0
    rad = math.hypot(5.0, yc)
    ang = 2.0
    p_circle = np.array([[5.0 + rad * math.cos(ang), yc + rad * math.sin(ang)]])

    def bear(refl, p):
        return true_bearings(refl[None], p, np.array([psi]))

    cases = {
        "ok": (good, bear(good, p_in), p_in),
        # collinear reflectors seen from off their line are solvable (issue 11); from 0.1 mm
        # off the line the predicted error is above 1 % of their spacing: refused
        "collinear": (collinear, bear(collinear, p_in), p_in),
        "collinear-near-line": (collinear, bear(collinear, np.array([[4.0, 0.8001]])), None),
        "coincident-reflectors": (coincident, bear(coincident, p_in), None),
        "between": (good, bear(good, p_between), p_between),
        "beyond": (good, bear(good, p_beyond), p_beyond),
        "circle": (good, bear(good, p_circle), p_circle),
        "all-coincident-bearings": (good, np.array([[0.4, 0.4, 0.4]]), None),
        "nan-bearing": (good, np.array([[0.1, np.nan, 1.0]]), None),
        "inf-reflector": (
            np.array([[0.0, np.inf], [10.0, 0.0], [4.0, 7.0]]),
            bear(good, p_in),
            None,
        ),
    }
    heading = np.array([psi + math.radians(0.1)])
    for name, (refl, b, p_true) in cases.items():
        x, y, ps, s = _no_warnings(triangulate, method, refl[None], b, heading)
        s = int(s[0])
        if name in ("ok", "collinear"):
            assert s == STATUS_OK, (name, s)
        elif name in ("collinear-near-line", "coincident-reflectors"):
            assert s == STATUS_COLLINEAR, name
        elif name in ("between", "beyond"):
            assert s == STATUS_ALIGNED, (name, s)
        elif name == "circle":
            expected = STATUS_CRITICAL if method in ("absolute", "hybrid") else STATUS_SINGULAR
            assert s == expected, (name, s)
        elif name == "all-coincident-bearings":
            assert s == STATUS_DEGENERATE, (name, s)
        else:
            assert s == STATUS_INVALID, (name, s)
        if is_fix(s):
            err = math.hypot(x[0] - p_true[0, 0], y[0] - p_true[0, 1])
            if s == STATUS_CRITICAL:
                # odometric heading error 0.1° × distance to the reflectors (≤ 2 radii)
                assert err <= math.radians(0.1) * 2 * rad
            else:
                assert err <= 1e-6, (name, err)
        else:
            assert np.isnan(x[0]) and np.isnan(y[0]) and np.isnan(ps[0])


def test_nan_heading_is_invalid_and_bad_calls_raise():
    refl = np.array([[[0.0, 0.0], [10.0, 0.0], [4.0, 7.0]]])
    b = np.array([[0.1, 1.0, 2.0]])
    assert triangulate("absolute", refl, b, np.array([np.nan]))[3][0] == STATUS_INVALID
    with pytest.raises(TricycleInputError):
        triangulate("absolute", refl, b)
    with pytest.raises(TricycleInputError):
        triangulate("nonsense", refl, b)
    with pytest.raises(TricycleInputError):
        triangulate("total", refl[:, :2], b)
    with pytest.raises(TricycleInputError):
        triangulate("total", refl, b[:, :2])


def test_scalar_wrapper_and_chunking_match_batch():
    rng = np.random.default_rng(6)
    n = CHUNK + 17
    refl, p, psi = random_configs(rng, n)
    b = true_bearings(refl, p, psi)
    for m in ALL:
        big = run(m, refl, b, psi)
        direct = METHODS[m](refl, b, psi) if m in ("absolute", "hybrid") else METHODS[m](refl, b)
        for u, v in zip(big, direct, strict=True):
            np.testing.assert_array_equal(u, v)
        for k in (0, n - 1):
            one = triangulate_one(m, refl[k], b[k], psi[k] if m in ("absolute", "hybrid") else None)
            assert one.status == big[3][k]
            assert one.x == pytest.approx(big[0][k], abs=1e-9)


def test_hybrid_decision_by_blocks_matches_one_block(monkeypatch):
    """The predicted-error test of ``hybrid.decide`` runs by blocks of rows: the same
    result with blocks of 7 rows as in one call, scalar and per-row σ_ψ."""
    from tricycle_workbench.validation.localizer import hybrid as hybrid_module

    rng = np.random.default_rng(13)
    n = 20000
    refl, p, psi = random_configs(rng, n)
    b = true_bearings(refl, p, psi) + rng.uniform(-0.5, 0.5, (n, 3)) * 2 * np.pi / 65535
    heading = psi + rng.normal(0.0, HEADING_SIGMA, n)
    sh = rng.uniform(0.2, 2.0, n) * HEADING_SIGMA
    for opts in ({}, {"sigma_heading": sh}):
        one = triangulate("hybrid", refl, b, heading, **opts)
        monkeypatch.setattr(hybrid_module, "_DECIDE_BLOCK", 7)
        blocks = triangulate("hybrid", refl, b, heading, **opts)
        monkeypatch.undo()
        assert np.count_nonzero(one[3] == STATUS_CRITICAL) > 100
        for u, v in zip(one, blocks, strict=True):
            np.testing.assert_array_equal(u, v)


def test_scalar_path_matches_batch_including_degenerate():
    """The pure-Python scalar ToTal/hybrid give the batch statuses and poses (noisy random
    configurations, near-critical ones, aligned, collinear, NaN)."""
    rng = np.random.default_rng(8)
    n = 3000
    refl, p, psi = random_configs(rng, n)
    b = true_bearings(refl, p, psi) + rng.normal(0.0, 1e-3, (n, 3))
    refl[0] = [[0, 0], [5, 1], [10, 2]]  # collinear
    b[1] = [0.4, 0.4, 0.4]  # all coincident
    b[2, 1] = np.nan
    heading = psi + rng.normal(0.0, HEADING_SIGMA, n)
    for m in ("total", "hybrid"):
        h = heading if m == "hybrid" else None
        xb, yb, pb, sb = triangulate(m, refl, b, h)
        for k in range(n):
            one = triangulate_one(m, refl[k], b[k], None if h is None else heading[k])
            assert one.status == sb[k], (m, k)
            if is_fix(sb[k]):
                scale = max(1.0, np.hypot(xb[k], yb[k]))
                assert abs(one.x - xb[k]) <= 1e-9 * scale and abs(one.y - yb[k]) <= 1e-9 * scale
                assert abs(wrap_angle(one.psi - pb[k])) <= 1e-9
            else:
                assert math.isnan(one.x)


def test_near_critical_circle_claim():
    """With an odometric heading error σ = 0.2° and quantised bearings, along a line through
    the critical circle: relative and ToTal diverge at the circle, absolute and hybrid stay
    bounded by about (heading error × distance); the band where they fall back is narrow."""
    rng = np.random.default_rng(7)
    refl = np.array([[2.0, 2.0], [18.0, 2.5], [12.0, 11.0]])
    # circumcircle
    (ax, ay), (bx, by), (cx, cy) = refl
    dd = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    ux = (
        (ax**2 + ay**2) * (by - cy) + (bx**2 + by**2) * (cy - ay) + (cx**2 + cy**2) * (ay - by)
    ) / dd
    uy = (
        (ax**2 + ay**2) * (cx - bx) + (bx**2 + by**2) * (ax - cx) + (cx**2 + cy**2) * (bx - ax)
    ) / dd
    rad = math.hypot(ax - ux, ay - uy)
    ang = math.radians(200.0)  # a point of the circle away from the reflectors
    offsets = np.array([-1.0, -0.3, -0.1, -0.03, -0.01, 0.0, 0.01, 0.03, 0.1, 0.3, 1.0])
    m = 400
    dres = 2 * np.pi / 65535
    rms = {k: [] for k in ALL}
    frac_fb = []
    for off in offsets:
        r_ = rad + off
        p = np.tile([ux + r_ * math.cos(ang), uy + r_ * math.sin(ang)], (m, 1))
        p = p + rng.uniform(-5e-3, 5e-3, p.shape)  # dither
        psi = rng.uniform(-np.pi, np.pi, m)
        b = true_bearings(np.tile(refl, (m, 1, 1)), p, psi)
        b = (np.floor(np.mod(b, 2 * np.pi) / dres) + 0.5) * dres  # quantised, + Δ/2
        heading = psi + rng.normal(0.0, math.radians(0.2), m)
        for k in ALL:
            x, y, _, s = run(k, np.tile(refl, (m, 1, 1)), b, heading)
            e = np.hypot(x - p[:, 0], y - p[:, 1])
            e = np.where(np.isfinite(e), e, 1e3)  # a singular fix counts as a failure
            rms[k].append(float(np.sqrt(np.mean(e**2))))
            if k == "hybrid":
                frac_fb.append(float(np.mean(s == STATUS_CRITICAL)))
    rms = {k: np.array(v) for k, v in rms.items()}
    dist = np.hypot(*(refl - [ux + rad * math.cos(ang), uy + rad * math.sin(ang)]).T).max()
    bound = math.radians(0.2) * dist  # heading error × distance
    print("\noffset from the critical circle [m]:", offsets.tolist())
    print(f"heading error × distance bound: {1e3 * bound:.1f} mm")
    for k in ALL:
        print(f"  RMS {k:9s} [mm]:", np.array2string(1e3 * rms[k], precision=2))
    print("  hybrid fallback fraction:", np.round(frac_fb, 2).tolist())
    on = offsets == 0.0
    near = np.abs(offsets) == 0.01
    far = np.abs(offsets) == 1.0
    for k in ("absolute", "hybrid"):
        assert rms[k].max() <= 1.5 * bound, (k, rms[k], bound)
    for k in ("relative", "total"):
        assert rms[k][on].min() > 100 * bound, (k, rms[k])  # diverges on the circle
        assert rms[k][near].min() > 1.5 * rms["hybrid"][near].max()  # worse 1 cm away
        assert rms[k][far].max() < 0.1 * bound  # exact, a few mm, 1 m from it
        np.testing.assert_allclose(rms[k][far], rms["hybrid"][far], rtol=1e-6)
    # ToTal's reliability figure 1/|D| peaks at the circle
    from tricycle_workbench.validation.localizer.total import reliability

    pts = np.array(
        [[ux + (rad + o) * math.cos(ang), uy + (rad + o) * math.sin(ang)] for o in offsets]
    )
    rel = reliability(
        np.tile(refl, (len(offsets), 1, 1)),
        true_bearings(np.tile(refl, (len(offsets), 1, 1)), pts, np.zeros(len(offsets))),
    )
    assert np.argmax(rel) == np.flatnonzero(offsets == 0.0)[0]
    assert rel[offsets == 0.0][0] > 1e6 * rel[far].max()
    # the band: hybrid falls back at the circle, never 1 m away from it
    frac_fb = np.array(frac_fb)
    assert frac_fb[offsets == 0.0][0] > 0.9
    assert frac_fb[far].max() == 0.0
