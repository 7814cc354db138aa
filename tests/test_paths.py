import json
import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.core.fileio import dumps_json
from tricycle_workbench.plant import paths as P
from tricycle_workbench.plant import vehicle as V
from tricycle_workbench.plant.paths import (
    arc,
    chain,
    check_feasible,
    clothoid,
    line,
    load_path,
    paper_track,
    path_to_file_dict,
)
from tricycle_workbench.plant.robot import default_robot

S_ARC = 1.24 * math.pi / 2


def _paper_closed_form(s):
    s = np.asarray(s, dtype=float)
    a = np.minimum(s, S_ARC) / 1.24
    x = np.where(s < S_ARC, 8.0 + 1.24 * np.sin(a), 9.24)
    y = np.where(s < S_ARC, 5.24 - 1.24 * np.cos(a), 5.24 + (s - S_ARC))
    return x, y


def test_paper_track_closed_form():
    p = paper_track()
    assert math.isclose(p.length, S_ARC + 3.0)
    s = np.linspace(0, p.length, 777)
    x, y = p.point(s)
    xe, ye = _paper_closed_form(s)
    np.testing.assert_allclose(x, xe, atol=1e-12)
    np.testing.assert_allclose(y, ye, atol=1e-12)
    np.testing.assert_allclose(p.curvature(s), np.where(s < S_ARC, 1 / 1.24, 0.0))
    assert np.allclose(p.end_pose, (9.24, 8.24, math.pi / 2))


def test_clothoid_against_quadrature_and_derivatives():
    th0, k0, k1, length = 0.3, -0.2, 1.7, 4.0
    p = chain((1.0, 2.0), th0, [clothoid(length, k0, k1)])
    dk = (k1 - k0) / length
    for s in (0.5, 1.7, 4.0):
        xe = 1.0 + quad(lambda u: math.cos(th0 + k0 * u + 0.5 * dk * u * u), 0, s, epsabs=1e-14)[0]
        ye = 2.0 + quad(lambda u: math.sin(th0 + k0 * u + 0.5 * dk * u * u), 0, s, epsabs=1e-14)[0]
        x, y = p.point(s)
        assert abs(x - xe) < 1e-12 and abs(y - ye) < 1e-12
    # tangent = direction of travel, dθ/ds = curvature (finite differences)
    s = np.linspace(0.01, 3.99, 50)
    e = 1e-6
    (xa, ya), (xb, yb) = p.point(s - e), p.point(s + e)
    np.testing.assert_allclose(np.arctan2(yb - ya, xb - xa), p.heading(s), atol=1e-8)
    np.testing.assert_allclose(
        (np.unwrap(p.heading(s + e)) - np.unwrap(p.heading(s - e))) / (2 * e),
        p.curvature(s),
        atol=1e-6,
    )


def test_constant_clothoid_equals_arc_and_chain_is_tangent_continuous():
    a = chain((0, 0), 1.0, [clothoid(2.0, 0.5, 0.5)])
    b = chain((0, 0), 1.0, [arc(2.0, 1.0)])
    np.testing.assert_allclose(
        a.point(np.linspace(0, 2, 9)), b.point(np.linspace(0, 2, 9)), atol=1e-12
    )
    p = chain((0, 0), 0.0, [line(1.0), clothoid(1.0, 0.0, 0.8), arc(1.25, -1.0), line(2.0)])
    for s0 in p._s0[1:-1]:
        xa, ya = p.point(s0 - 1e-7)
        xb, yb = p.point(s0 + 1e-7)
        assert math.hypot(xb - xa, yb - ya) < 3e-7  # continuous position
        assert abs(math.remainder(p.heading(s0 - 1e-9) - p.heading(s0 + 1e-9), 2 * math.pi)) < 1e-8
    assert p.curvature_jumps()[0][0] == pytest.approx(2.0)  # clothoid end 0.8 -> arc -0.8


@settings(max_examples=100, deadline=None)
@given(s=st.floats(0.0, S_ARC + 3.0), off=st.floats(-0.5, 0.5))
def test_projection_against_brute_force(s, off):
    p = paper_track()
    x, y = p.point(s)
    h = p.heading(s)
    qx, qy = x - off * math.sin(h), y + off * math.cos(h)  # `off` to the left of travel
    pr = p.project(qx, qy)
    dense = np.linspace(0, p.length, 200001)
    dx, dy = _paper_closed_form(dense)
    dmin = np.min(np.hypot(dx - qx, dy - qy))
    # as close as the dense search (whose samples are 2.5e-5 m apart), never worse
    assert abs(pr.lateral[0]) <= dmin + 1e-9
    assert dmin - abs(pr.lateral[0]) < 1.3e-5
    if 0 < s < p.length and abs(off) > 1e-9:
        assert pr.lateral[0] == pytest.approx(off, abs=1e-9)
        assert pr.s[0] == pytest.approx(s, abs=1e-8)
    # the hint-based projection agrees
    ph = p.project(qx, qy, s_hint=min(p.length, s + 0.3))
    assert ph.s[0] == pytest.approx(pr.s[0], abs=1e-8)


def test_reverse_conventions():
    fwd = paper_track()
    rev = paper_track(reverse=True)
    s = np.array([0.5, 1.0, 3.0])
    x, y = fwd.point(s)
    h = fwd.heading(s)
    qx, qy = x - 0.1 * np.sin(h), y + 0.1 * np.cos(h)  # 0.1 m left of travel
    a = fwd.project(qx, qy, psi=h)
    b = rev.project(qx, qy, psi=h + math.pi)  # chassis pointing against travel
    np.testing.assert_allclose(a.lateral, 0.1, atol=1e-9)
    np.testing.assert_allclose(b.lateral, -0.1, atol=1e-9)  # left of θ_p is right of travel
    np.testing.assert_allclose(np.sin(b.theta_p - h - math.pi), 0, atol=1e-12)
    np.testing.assert_allclose(b.kappa, -a.kappa)
    np.testing.assert_allclose(b.xi, 0, atol=1e-12)
    np.testing.assert_allclose(a.xi, 0, atol=1e-12)


def test_feasibility():
    robot = default_robot()  # L = 1, γ_max = 85°
    rep = check_feasible(paper_track(), robot)
    assert rep.guide_point == "C" and rep.min_radius == pytest.approx(
        1 / math.sin(math.radians(85))
    )
    with pytest.raises(TricycleInputError, match=r"minimum radius is 1\.004 m"):
        check_feasible(chain((0, 0), 0, [arc(1.0, 1.0)]), robot, "C")
    assert check_feasible(chain((0, 0), 0, [arc(0.1, 1.0)]), robot, "O").ok
    with pytest.raises(TricycleInputError, match=r"0\.08749"):
        check_feasible(chain((0, 0), 0, [arc(0.08, 1.0)]), robot, "O")
    # O-guided line–arc junction: reported, and an error when strict
    p = chain((0, 0), 0, [line(1.0), arc(2.0, 1.0), line(1.0)], guide_point="O")
    rep = check_feasible(p, robot)
    assert not rep.ok and len(rep.jumps) == 2
    assert rep.jumps[0].gamma_jump == pytest.approx(math.atan(1.0 / 2.0))
    assert rep.jumps[0].min_time == pytest.approx(math.atan(0.5) / math.radians(60))
    with pytest.raises(TricycleInputError, match="clothoid"):
        check_feasible(p, robot, strict=True)
    smooth = chain(
        (0, 0),
        0,
        [line(1.0), clothoid(1.0, 0, 0.5), arc(2.0, 0.5), clothoid(1, 0.5, 0)],
        guide_point="O",
    )
    assert check_feasible(smooth, robot, strict=True).ok
    tight = replace(robot, steer_max=math.radians(30))
    with pytest.raises(TricycleInputError, match="too tight"):
        check_feasible(paper_track(), tight)


def test_file_round_trip_and_errors(tmp_path):
    p = chain((1, 2), 0.5, [line(1.0), clothoid(1.0, 0, 0.5), arc(2.0, -0.7)], reverse=True)
    f = tmp_path / "p.json"
    f.write_text(dumps_json(path_to_file_dict(p)))
    q = load_path(f)
    s = np.linspace(0, p.length, 20)
    np.testing.assert_allclose(q.point(s), p.point(s), atol=1e-12)
    assert q.reverse
    bad = path_to_file_dict(p)
    bad["segments"][2]["type"] = "spiral"
    f.write_text(json.dumps(bad))
    with pytest.raises(TricycleInputError, match=r"segments\[2\].type"):
        load_path(f)
    bad = path_to_file_dict(p)
    bad["segments"][0]["length_m"] = -1
    f.write_text(json.dumps(bad))
    with pytest.raises(TricycleInputError, match=r"segments\[0\].length_m"):
        load_path(f)
    bad = path_to_file_dict(p)
    bad["start"]["heading_deg"] = 3
    f.write_text(json.dumps(bad))
    with pytest.raises(TricycleInputError, match="unknown field"):
        load_path(f)


def _clothoid_track(reverse=False):
    return chain(
        (1.0, 2.0), 0.4, [line(1.0), clothoid(1.0, 0.0, 1.2), arc(0.8, 2.5), line(1.5)],
        reverse=reverse,
    )  # fmt: skip


@pytest.mark.parametrize("reverse", [False, True])
def test_project_near_equals_project(reverse):
    # points near a known arc length (the truth near a controller's own projection)
    path = _clothoid_track(reverse)
    rng = np.random.default_rng(5)
    s_true = rng.uniform(0.0, path.length, 400)
    px, py = path.point(s_true)
    th = path.heading(s_true)
    off = rng.uniform(-0.2, 0.2, 400)
    x, y = px - off * np.sin(th), py + off * np.cos(th)
    psi = th + rng.normal(0, 0.1, 400)
    hint = np.clip(s_true + rng.normal(0, 0.01, 400), 0, path.length)
    got = path.project_near(x, y, hint, psi)
    ref = path.project(x, y, s_hint=hint, psi=psi)
    np.testing.assert_allclose(got.s, ref.s, atol=1e-9)
    np.testing.assert_allclose(got.lateral, ref.lateral, atol=1e-9)
    np.testing.assert_allclose(got.xi, ref.xi, atol=1e-9)
    np.testing.assert_allclose(np.abs(got.lateral), np.abs(off), atol=1e-6)  # offsets put there


def test_project_near_falls_back_to_the_search():
    # hints 0.4 m off: four Newton steps do not converge, the windowed search takes over
    path = _clothoid_track()
    s_true = np.linspace(0.5, path.length - 0.5, 50)
    x, y = path.point(s_true)
    hint = s_true + 0.4
    newton_only = path.project_near(x, y, hint, iterations=1, tol=np.inf)
    far = np.abs(newton_only.s - s_true) > 1e-6
    assert far.sum() > 10  # one step alone is not enough there
    got = path.project_near(x, y, hint, iterations=1)
    ref = path.project(x, y, s_hint=hint)
    np.testing.assert_array_equal(got.s[far], ref.s[far])  # bitwise: re-projected by project
    np.testing.assert_allclose(got.s, s_true, atol=1e-9)
    assert got.xi is None


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6, allow_nan=False) | st.just(0.0), min_size=1, max_size=20))
def test_private_sinc_is_numpy_sinc_bit_for_bit(xs):
    x = np.array(xs)
    assert np.array_equal(P._sinc(x), np.sinc(x))
    assert np.array_equal(V._sinc(x), np.sinc(x))


def test_frame_is_point_heading_curvature_on_flat_and_clothoid_paths():
    rng = np.random.default_rng(3)
    for path in (
        P.paper_track(),
        P.chain((0, 0), 0.3, [P.line(1.0), P.clothoid(1.0, 0, 0.5), P.arc(2.0, 1.0)]),
    ):
        s = rng.uniform(-0.5, path.length + 0.5, 500)
        x, y, th, k = path._frame(s)
        px, py = path.point(s)
        assert np.array_equal(x, px) and np.array_equal(y, py)
        assert np.array_equal(th, path.heading(s)) and np.array_equal(k, path.curvature(s))


def test_flat_path_kernels_are_the_general_numpy_path_bit_for_bit(monkeypatch):
    """On lines and arcs, points and the Newton projection run compiled (``_arc_points``,
    ``_newton_flat``); the general numpy path (the one clothoids take, with their closed-form
    branch for dk = 0) gives the same bits: points inside, before and past the ends, NaN,
    projections of noisy points from near and far, with many segments (a binary search)."""
    rng = np.random.default_rng(17)
    many = [line(0.5)] + [arc(rng.uniform(0.5, 3.0), rng.uniform(-2, 2)) for _ in range(11)]
    for path in (P.paper_track(), P.paper_track(reverse=True), P.Path((1.0, 2.0), 0.4, many)):
        s = rng.uniform(-0.5, path.length + 0.5, 4000)
        s[:3] = np.nan, 0.0, path.length
        x, y = path.point(np.clip(s, 0.0, path.length))
        x, y = x + rng.choice([1e-3, 0.05, 2.0], s.size) * rng.normal(size=(2, s.size))
        hint = s + rng.uniform(-0.3, 0.3, s.size)
        fast = (path.point(s), path.project(x, y, s_hint=hint), path.project_near(x, y, hint))
        monkeypatch.setattr(path, "_flat", False)
        ref = (path.point(s), path.project(x, y, s_hint=hint), path.project_near(x, y, hint))
        monkeypatch.undo()
        for u, v in zip(fast[0], ref[0], strict=True):
            assert np.array_equal(u, v, equal_nan=True)
        for a, b in zip(fast[1:], ref[1:], strict=True):
            for name in ("s", "x", "y", "heading", "curvature", "lateral"):
                assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name


@settings(max_examples=60, deadline=None)
@given(
    turns=st.lists(
        st.tuples(st.floats(0.2, 3.0), st.floats(-3.0, 3.0)), min_size=1, max_size=4
    ),
    seed=st.integers(0, 2**32 - 1),
    window=st.sampled_from([0.05, 0.5, 2.0]),
)
def test_windowed_search_shortcut_is_the_full_window_search(turns, seed, window):
    # on lines and arcs, the 7-candidate shortcut (convexity certificate, else the full
    # window) must pick the very candidate the full 51-candidate search picks, bit for bit,
    # for points near and far from the path, hints off by up to a window, and at the ends
    segs = [line(1.0)] + [arc(r, a) if abs(a) > 1e-3 else line(r) for r, a in turns]
    path = P.Path((0.0, 0.0), 0.3, segs)
    rng = np.random.default_rng(seed)
    n = 3000
    s = rng.uniform(-0.5, path.length + 0.5, n)
    x, y = path.point(np.clip(s, 0.0, path.length))
    scale = rng.choice([1e-3, 0.05, 0.5, 3.0], n)
    x, y = x + scale * rng.normal(size=n), y + scale * rng.normal(size=n)
    hint = s + rng.uniform(-1.0, 1.0, n) * rng.choice([0.01, window], n)
    offs = np.linspace(-window, window, 51)
    got = path._windowed_candidate(hint, x, y, offs, window)
    ref = path._nearest_candidate(hint, x, y, offs)
    assert np.array_equal(got, ref)


def test_windowed_search_shortcut_is_taken_when_tracking():
    # a controller's case (paper track, points a few cm off, the hint one control period's
    # travel behind): the 7 central candidates decide nearly always, else the shortcut would
    # cost instead of save (in a paper-track campaign: 98.8 % of the projections)
    path = paper_track()
    rng = np.random.default_rng(3)
    s = rng.uniform(0.0, path.length, 2000)
    x, y = path.point(s)
    x, y = x + rng.normal(0, 0.02, s.size), y + rng.normal(0, 0.02, s.size)
    hint = np.clip(s - rng.uniform(0.0, 0.025, s.size), 0.0, path.length)
    offs = np.linspace(-0.5, 0.5, 51)
    cand = np.clip(hint[:, None] + offs[None, 22:29], 0.0, path.length)
    cx, cy = path.point(cand)
    d2 = (cx - x[:, None]) ** 2 + (cy - y[:, None]) ** 2
    m = d2.argmin(axis=1)
    certified = (m > 0) & (m < 6) & (path._kmax * (np.sqrt(d2[:, 3]) + 0.5) < 0.9)
    assert certified.mean() > 0.9
    got = path._windowed_candidate(hint, x, y, offs, 0.5)
    assert np.array_equal(got, path._nearest_candidate(hint, x, y, offs))
