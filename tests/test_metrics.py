"""Tests of validation.metrics against naive, loop-based re-computations of the definitions."""

import math
import statistics

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tricycle_workbench.validation import metrics as M


def _naive_leg(eps, wheel, s, lat, active, zero=1e-3):
    """Per-run Python loops straight from the issue-6 wording."""
    out = []
    for i in range(eps.shape[0]):
        idx = [k for k in range(eps.shape[1]) if active[i, k]]
        e0 = abs(eps[i, idx[0]])
        if e0 < zero:
            end, settled = idx[0], True
        else:
            hits = [k for k in idx if abs(eps[i, k]) < 0.1 * e0]
            end, settled = (hits[0], True) if hits else (idx[0], False)
        after = [k for k in idx if k >= end]
        lat_abs = [abs(lat[i, k]) for k in idx]
        out.append(
            {
                "max": max(abs(eps[i, k]) for k in after),
                "rms": math.sqrt(sum(eps[i, k] ** 2 for k in after) / len(after)),
                "wheel": math.degrees(max(abs(wheel[i, k]) for k in after)),
                "settling": abs(s[i, end] - s[i, idx[0]]) if settled else None,
                "final": abs(eps[i, idx[-1]]),
                "lmean": statistics.fmean(lat_abs),
                "lstd": statistics.pstdev(lat_abs),
                "lmax": max(lat_abs),
                "settled": settled,
                "stable": settled and max(abs(eps[i, k]) for k in after) <= max(e0, 0.05),
            }
        )
    return out


@settings(max_examples=80, deadline=None)
@given(
    eps=arrays(np.float64, (3, 12), elements=st.floats(-0.2, 0.2)),
    lat=arrays(np.float64, (3, 12), elements=st.floats(-0.05, 0.05)),
    starts=st.lists(st.integers(0, 5), min_size=3, max_size=3),
    lens=st.lists(st.integers(1, 6), min_size=3, max_size=3),
)
def test_leg_metrics_match_naive_definition(eps, lat, starts, lens):
    n, t = eps.shape
    active = np.zeros((n, t), bool)
    for i in range(n):
        active[i, starts[i] : starts[i] + lens[i]] = True
    wheel = 0.5 * eps[:, ::-1].copy()
    s = np.cumsum(np.abs(eps) + 0.01, axis=1)
    got = M.leg_metrics(eps=eps, wheel_error=wheel, s=s, loc_lat=lat, active=active)
    ref = _naive_leg(eps, wheel, s, lat, active)
    for i, r in enumerate(ref):
        assert math.isclose(got["max_lateral_error_after_transient_m"][i], r["max"], abs_tol=1e-12)
        assert math.isclose(got["rms_lateral_error_after_transient_m"][i], r["rms"], abs_tol=1e-12)
        assert math.isclose(
            got["max_wheel_orientation_error_after_transient_deg"][i], r["wheel"], abs_tol=1e-9
        )
        if r["settling"] is None:
            assert math.isnan(got["settling_distance_m"][i])
        else:
            assert math.isclose(got["settling_distance_m"][i], r["settling"], abs_tol=1e-12)
        assert math.isclose(got["final_lateral_error_m"][i], r["final"], abs_tol=1e-12)
        assert math.isclose(got["localizer_mean_abs_lateral_error_m"][i], r["lmean"], abs_tol=1e-12)
        assert math.isclose(got["localizer_std_lateral_error_m"][i], r["lstd"], abs_tol=1e-9)
        assert math.isclose(got["localizer_max_lateral_error_m"][i], r["lmax"], abs_tol=1e-12)
        assert bool(got["settled"][i]) == r["settled"]
        assert bool(got["stable"][i]) == r["stable"]


def test_transient_end_of_damped_oscillation_matches_closed_form():
    # eps = e0 exp(-t) : |eps| < 0.1 e0 first when t > ln 10.
    t = np.linspace(0.0, 5.0, 5001)
    e0 = 0.11
    eps = (e0 * np.exp(-t))[None, :]
    idx, settled = M.transient_end_index(eps, np.ones_like(eps, bool))
    assert settled[0]
    assert t[idx[0]] >= math.log(10.0) > t[idx[0] - 1]


def test_zero_initial_offset_ends_transient_at_start_and_nonconvergence_flags():
    eps = np.array([[0.0, 0.05, 0.02], [0.1, 0.2, 0.3]])
    idx, settled = M.transient_end_index(eps, np.ones_like(eps, bool))
    assert idx.tolist() == [0, 0] and settled.tolist() == [True, False]
    m = M.leg_metrics(
        eps=eps,
        wheel_error=np.zeros_like(eps),
        s=np.tile([0.0, 1.0, 2.0], (2, 1)),
        loc_lat=np.zeros_like(eps),
        active=np.ones_like(eps, bool),
    )
    assert m["stable"].tolist() == [True, False]
    # the never-settled run keeps a (pessimistic) number, not NaN
    assert m["max_lateral_error_after_transient_m"][1] == 0.3
    assert M.run_values(m, 1)["settling_distance_m"] is None


@settings(max_examples=100, deadline=None)
@given(
    dx=st.floats(-1, 1),
    dy=st.floats(-1, 1),
    th=st.floats(-4, 4),
)
def test_localizer_lateral_error_is_the_normal_component(dx, dy, th):
    lat = M.localizer_lateral_error(3.0 + dx, -2.0 + dy, 3.0, -2.0, th)
    # z component of the cross product (unit tangent) x (error vector)
    cross = math.cos(th) * dy - math.sin(th) * dx
    assert math.isclose(float(lat), cross, abs_tol=1e-12)
    along = math.cos(th) * dx + math.sin(th) * dy
    assert math.isclose(lat**2 + along**2, dx * dx + dy * dy, abs_tol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0, 10), min_size=2, max_size=40))
def test_distribution_median_and_max(vals):
    d = M.distribution(vals)
    assert math.isclose(d["median"], statistics.median(vals), abs_tol=1e-12)
    assert d["max"] == max(vals)
    p95 = float(np.percentile(vals, 95.0))  # numpy's linear interpolation as the oracle
    assert math.isclose(d["p95"], p95, rel_tol=1e-12, abs_tol=1e-12)


def test_distribution_with_undefined_runs():
    d = M.distribution([1.0, 2.0, None])
    assert d["median"] == 2.0 and d["max"] is None and d["p95"] is None


def test_summarise_runs_shapes():
    runs = [
        {"max_lateral_error_after_transient_m": 0.01, "stable": True},
        {"max_lateral_error_after_transient_m": 0.03, "stable": False},
    ]
    s = M.summarise_runs(runs)
    assert s["stable"] is False and s["unstable_runs"] == 1
    assert s["max_lateral_error_after_transient_m"]["max"] == 0.03
    assert M.summarise_runs(runs[:1]) == runs[0]


def test_combine_legs_pools_and_takes_worst():
    rng = np.random.default_rng(0)
    e1 = rng.normal(0, 0.01, (2, 50))
    e2 = rng.normal(0, 0.02, (2, 30))
    l1 = rng.normal(0, 0.005, (2, 50))
    l2 = rng.normal(0, 0.004, (2, 30))

    def leg(e, lat):
        e = e.copy()
        e[:, 0] = 0.0  # zero initial offset: the whole leg is post-transient
        return M.leg_metrics(
            eps=e,
            wheel_error=e,
            s=np.tile(np.arange(e.shape[1], dtype=float), (2, 1)),
            loc_lat=lat,
            active=np.ones(e.shape, bool),
        )

    e1[:, 0] = e2[:, 0] = 0.0
    c = M.combine_legs([leg(e1, l1), leg(e2, l2)])
    both = np.concatenate([e1, e2], axis=1)
    lat = np.abs(np.concatenate([l1, l2], axis=1))
    np.testing.assert_allclose(c["rms_lateral_error_after_transient_m"], np.sqrt((both**2).mean(1)))
    np.testing.assert_allclose(c["max_lateral_error_after_transient_m"], np.abs(both).max(1))
    np.testing.assert_allclose(c["localizer_mean_abs_lateral_error_m"], lat.mean(1))
    np.testing.assert_allclose(c["localizer_std_lateral_error_m"], lat.std(1), rtol=1e-9)
    np.testing.assert_allclose(c["final_lateral_error_m"], np.abs(e2[:, -1]))


def test_stability_uses_the_end_window_not_a_corner():
    t = np.arange(0.0, 10.0, 0.02)
    e0 = 0.05
    # crosses zero early, a 80 mm bump at t = 4 s (a corner), converged at the end
    corner = e0 * np.exp(-3 * t) + 0.08 * np.exp(-((t - 4.0) ** 2))
    # a growing oscillation: 50 mm -> 150 mm at the end
    cycle = e0 * (1 + 0.2 * t) * np.cos(2 * t)
    eps = np.stack([corner - corner[np.argmax(t > 1)], cycle])
    eps[0, 0] = e0
    m = M.leg_metrics(
        eps=eps,
        wheel_error=np.zeros_like(eps),
        s=np.tile(t, (2, 1)),
        loc_lat=np.zeros_like(eps),
        active=np.ones_like(eps, bool),
        t=t,
    )
    assert m["stable"].tolist() == [True, False]
