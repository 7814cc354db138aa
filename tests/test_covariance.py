"""Linearised accuracy floor (SPEC §7.5) and the static quantisation Monte Carlo."""

import math
from itertools import combinations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.validation.localizer import STATUS_OK, triangulate
from tricycle_workbench.validation.localizer.covariance import (
    QUANTISATION_SIGMA,
    bearing_gradients,
    best_triples,
    drms,
    fallback_covariance,
    fix_covariance,
    prefer_fallback,
    triple_drms,
)

DELTA = 2 * math.pi / 65535


def numeric_jacobian(refl, p, psi, h=1e-6):
    """Finite-difference Jacobian of the bearings w.r.t. (x, y, ψ): an independent H."""

    def f(state):
        d = refl - state[:2]
        return np.arctan2(d[:, 1], d[:, 0]) - state[2]

    s0 = np.array([p[0], p[1], psi])
    cols = []
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        cols.append((f(s0 + e) - f(s0 - e)) / (2 * h))
    return np.stack(cols, -1)


def test_spec_example_values():
    """P at the centre of three reflectors 120° apart at 10 m: DRMS ≈ 0.32 mm; 30 m: 0.96 mm."""
    assert QUANTISATION_SIGMA == math.tau / 65535 / math.sqrt(12)
    for radius, expected in ((10.0, 0.32e-3), (30.0, 0.96e-3)):
        ang = np.radians([90.0, 210.0, 330.0])
        refl = radius * np.stack([np.cos(ang), np.sin(ang)], -1)
        cov = fix_covariance(refl[None], np.zeros((1, 2)))
        assert abs(drms(cov)[0] - expected) < 0.01e-3


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-20, 20), min_size=8, max_size=8), st.floats(-3, 3))
def test_closed_form_matches_inverse_of_numeric_jacobian(coords, psi):
    refl = np.array(coords[:6]).reshape(3, 2)
    p = np.array(coords[6:])
    if np.min(np.hypot(*(refl - p).T)) < 0.5:
        return
    h = numeric_jacobian(refl, p, psi)
    info = h.T @ h
    if np.linalg.cond(info) > 1e8:
        return
    ref = QUANTISATION_SIGMA**2 * np.linalg.inv(info)
    ours = fix_covariance(refl[None], p[None])[0]
    # finite differences: relative 1e-5, absolute 1e-6 of the largest entry
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    # fallback: heading known, position by least squares of the bearings
    hp = h[:, :2]
    g = np.linalg.solve(hp.T @ hp, hp.T @ np.ones(3))
    sp = math.radians(0.2)
    ref_fb = QUANTISATION_SIGMA**2 * np.linalg.inv(hp.T @ hp) + sp**2 * np.outer(g, g)
    np.testing.assert_allclose(
        fallback_covariance(refl[None], p[None])[0],
        ref_fb,
        rtol=1e-5,
        atol=1e-6 * np.abs(ref_fb).max(),
    )
    assert prefer_fallback(refl[None], p[None])[0] == (np.trace(ref_fb) < np.trace(ref[:2, :2]))
    a, b = bearing_gradients(refl[None], p[None])
    assert math.isclose(triple_drms(a, b)[0], math.sqrt(np.trace(ref[:2, :2])), rel_tol=1e-5)


def test_mask_and_best_triple_brute_force():
    rng = np.random.default_rng(0)
    xy = default_lab_map().xy
    p = rng.uniform([1, 1], [19, 11], (20, 2))
    visible = rng.random((20, len(xy))) > 0.3
    tri, best = best_triples(xy, p, visible)
    from itertools import combinations

    for k in range(20):
        vals = []
        for c in combinations(range(len(xy)), 3):
            if not visible[k, list(c)].all():
                continue
            cov = fix_covariance(xy[list(c)][None], p[k][None])
            vals.append((drms(cov)[0], c))
        if not vals:
            assert (tri[k] == -1).all()
            continue
        d_ref, _ = min(vals)
        assert math.isclose(best[k], d_ref, rel_tol=1e-9)
        # masked M-reflector covariance of the chosen triple equals the 3-reflector one
        mask = np.zeros((1, len(xy)), bool)
        mask[0, tri[k]] = True
        cov_m = fix_covariance(xy[None], p[k][None], mask=mask)
        assert math.isclose(drms(cov_m)[0], d_ref, rel_tol=1e-9)


def test_static_quantisation_monte_carlo_lab_grid():
    """Quantisation noise only, dithered poses, default lab: the RMS position error of the
    hybrid fix is within 15 % of the linearised floor off the critical-circle band."""
    rng = np.random.default_rng(1)
    lab = default_lab_map()
    gx, gy = np.meshgrid(np.arange(2.0, 19.0, 3.0), np.arange(2.0, 11.0, 3.0))
    grid = np.stack([gx.ravel(), gy.ravel()], -1)
    tri, floor = best_triples(lab.xy, grid)
    m = 600
    checked = 0
    for k in range(len(grid)):
        refl = np.tile(lab.xy[tri[k]], (m, 1, 1))
        p = grid[k] + rng.uniform(-0.01, 0.01, (m, 2))  # dither the position
        psi = rng.uniform(-np.pi, np.pi, m)  # and the heading (decorrelates the counts)
        d = refl - p[:, None, :]
        theta = np.mod(np.arctan2(d[..., 1], d[..., 0]) - psi[:, None], 2 * np.pi)
        meas = (np.floor(theta / DELTA) + 0.5) * DELTA  # count at the start, + Δ/2
        heading = psi + rng.normal(0.0, math.radians(0.2), m)
        x, y, _, s = triangulate("hybrid", refl, meas, heading)
        assert (s == STATUS_OK).all()
        if prefer_fallback(lab.xy[tri[k]][None], grid[k][None])[0] or not np.isfinite(floor[k]):
            continue
        rms = math.sqrt(np.mean((x - p[:, 0]) ** 2 + (y - p[:, 1]) ** 2))
        assert abs(rms / floor[k] - 1.0) < 0.15, (grid[k], rms, floor[k])
        print(f"MC {grid[k]}: rms {rms * 1e3:.3f} mm floor {floor[k] * 1e3:.3f} mm")
        checked += 1
    assert checked >= 15


def test_best_triples_is_the_argmin_of_triple_drms_over_all_triples():
    """Per-row heading σ, survey weights, visibility, two maps in turn (the map cache)."""
    rng = np.random.default_rng(5)
    lab = default_lab_map().xy
    other = rng.uniform(0, 10, (6, 2))
    for xy in (lab, other, lab):
        m, n = len(xy), 40
        p = rng.uniform(1, 9, (n, 2))
        vis = rng.random((n, m)) > 0.25
        sh = rng.uniform(1e-3, 1e-2, n)
        tri, best = best_triples(xy, p, vis, 3e-5, sh, sigma_survey=2e-3)
        combos = np.array(list(combinations(range(m), 3)))
        a, b = bearing_gradients(np.broadcast_to(xy, (n, m, 2)), p)
        w = 1.0 / (3e-5**2 + 2e-3**2 * (a * a + b * b))
        d = triple_drms(a[:, combos], b[:, combos], sigma_heading=sh[:, None], weights=w[:, combos])
        d = np.where(vis[:, combos].all(-1), d, np.inf)
        k = np.argmin(d, axis=1)
        ref = d[np.arange(n), k]
        fin = np.isfinite(ref)
        np.testing.assert_allclose(best[fin], ref[fin], rtol=1e-12)
        assert np.array_equal(tri[fin], combos[k[fin]])
        assert (tri[~fin] == -1).all()


def test_best_triples_skipping_hopeless_triples_changes_no_bit():
    # the kernel skips a triple whose DRMS provably cannot beat the best so far; against the
    # full evaluation of every triple: random rows, rows on and near the critical circles of
    # the map's triples and on reflectors (near-ties between triples), with and without the
    # heading fallback and the survey weights
    from tricycle_workbench.validation.localizer.covariance import _best_triples

    rng = np.random.default_rng(12)
    lab = default_lab_map().xy
    for xy in (lab, rng.uniform(0, 12, (8, 2)), rng.uniform(0, 3, (5, 2))):
        m, rows = len(xy), [rng.uniform(xy.min(0) - 2, xy.max(0) + 2, (3000, 2))]
        for i, j, k in combinations(range(m), 3):  # points on each triple's circle
            (x1, y1), (x2, y2), (x3, y3) = xy[i], xy[j], xy[k]
            d = 2 * (x1 * (y2 - y3) + x2 * (y3 - y1) + x3 * (y1 - y2))
            if abs(d) < 1e-9:
                continue
            q1, q2, q3 = x1**2 + y1**2, x2**2 + y2**2, x3**2 + y3**2
            ux = (q1 * (y2 - y3) + q2 * (y3 - y1) + q3 * (y1 - y2)) / d
            uy = (q1 * (x3 - x2) + q2 * (x1 - x3) + q3 * (x2 - x1)) / d
            r = math.hypot(x1 - ux, y1 - uy) * (1 + rng.normal(0, 1e-9, 20))
            a = rng.uniform(-np.pi, np.pi, 20)
            rows.append(np.stack([ux + r * np.cos(a), uy + r * np.sin(a)], -1))
        rows.append(xy + rng.normal(0, 1e-9, xy.shape))
        rows.append(xy.copy())
        p = np.concatenate(rows)
        vis = rng.random((len(p), m)) > 0.2
        for sh in (None, rng.uniform(1e-4, 2e-2, len(p))):
            for ss in (0.0, 2e-3):
                want = _best_triples(xy, p, vis, 3e-5, sh, ss, False)
                got = _best_triples(xy, p, vis, 3e-5, sh, ss, True)
                assert np.array_equal(got[0], want[0])
                assert np.array_equal(got[1], want[1], equal_nan=True)


def test_best_triples_degenerate_positions_never_pick_nan():
    # the head on a reflector (infinite gradient) or on the critical circle of three of them:
    # those triples are skipped (never a NaN chosen by argmin), the others still compete
    lab = default_lab_map().xy
    on_reflector = lab[:3] + 0.0
    centre = np.mean(lab[:3], axis=0)  # a point on no circle, for comparison
    for sh in (None, 3.5e-3):
        tri, best = best_triples(lab, np.vstack([on_reflector, centre]), None, 3e-5, sh)
        assert np.isfinite(best).all() and (tri >= 0).all()
        for k in range(3):  # the triple chosen for a head on reflector k does not contain it
            assert k not in tri[k]
    # exactly on the circle through reflectors 0, 1, 2: that triple has no exact fix
    (x1, y1), (x2, y2), (x3, y3) = lab[:3]
    d = 2 * (x1 * (y2 - y3) + x2 * (y3 - y1) + x3 * (y1 - y2))
    q1, q2, q3 = x1**2 + y1**2, x2**2 + y2**2, x3**2 + y3**2
    ux = (q1 * (y2 - y3) + q2 * (y3 - y1) + q3 * (y1 - y2)) / d
    uy = (q1 * (x3 - x2) + q2 * (x1 - x3) + q3 * (x2 - x1)) / d
    r = math.hypot(x1 - ux, y1 - uy)
    p = np.array([[ux + r * math.cos(0.3), uy + r * math.sin(0.3)]])
    vis = np.zeros((1, len(lab)), bool)
    vis[0, :3] = True
    tri, best = best_triples(lab, p, vis, 3e-5, None)
    assert (tri == -1).all() and np.isinf(best).all()  # exact only: none
    tri, best = best_triples(lab, p, vis, 3e-5, 3.5e-3)
    assert (tri == [0, 1, 2]).all() and np.isfinite(best).all()  # the fallback is usable


def test_compiled_row_sums_are_numpys_sums_bit_for_bit():
    # fix_covariance's kernel sums over the reflectors in numpy's pairwise order, so its
    # values are those of the array expressions; lengths across every branch of that order
    from tricycle_workbench.validation.localizer.covariance import _row_sum

    rng = np.random.default_rng(4)
    for m in [*range(0, 40), 127, 128, 129, 255, 256, 300, 1000, 4099]:
        x = rng.normal(size=m) * 10.0 ** rng.uniform(-8, 8, m)
        for row in (x, -np.abs(x) * 0.0, np.where(rng.random(m) < 0.5, -0.0, x)):
            assert np.float64(_row_sum(row)).tobytes() == row.sum().tobytes()
