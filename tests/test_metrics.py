"""Tests of validation.metrics against naive, loop-based re-computations of the definitions."""

import dataclasses
import math
import statistics

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.error_model import GroundTruthErrors, default_error_model
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import closed_loop as CL
from tricycle_workbench.validation import metrics as M
from tricycle_workbench.validation.scenarios import scenario_from_dict


def _naive_leg(eps, wheel, s, lat, active, zero=1e-3):
    """Per-run Python loops straight from the issue-6 wording (bands floored at rms e_lat)."""
    out = []
    for i in range(eps.shape[0]):
        idx = [k for k in range(eps.shape[1]) if active[i, k]]
        e0 = abs(eps[i, idx[0]])
        floor = math.sqrt(statistics.fmean(lat[i, k] ** 2 for k in idx))
        if e0 < zero:
            end, settled = idx[0], True
        else:
            hits = [k for k in idx if abs(eps[i, k]) < max(0.1 * e0, floor)]
            end, settled = (hits[0], True) if hits else (idx[0], False)
        after = [k for k in idx if k >= end]
        # SPEC §11: last sample outside the 2 % band; never settled if it is the last one
        outside = [k for k in idx if abs(eps[i, k]) > max(0.02 * e0, floor)]
        if e0 < zero or not outside:
            settle = 0.0
        elif outside[-1] == idx[-1]:
            settle = None
        else:
            settle = abs(s[i, outside[-1]] - s[i, idx[0]])
        lat_abs = [abs(lat[i, k]) for k in idx]
        out.append(
            {
                "max": max(abs(eps[i, k]) for k in after),
                "rms": math.sqrt(sum(eps[i, k] ** 2 for k in after) / len(after)),
                "wheel": math.degrees(max(abs(wheel[i, k]) for k in after)),
                "transient_end": abs(s[i, end] - s[i, idx[0]]) if settled else None,
                "settling": settle,
                "whole_max": max(abs(eps[i, k]) for k in idx),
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
        for key, name in (("transient_end", "transient_end_distance_m"),
                          ("settling", "settling_distance_m")):  # fmt: skip
            if r[key] is None:
                assert math.isnan(got[name][i])
            else:
                assert math.isclose(got[name][i], r[key], abs_tol=1e-12)
        assert got["max_lateral_error_m"][i] == r["whole_max"]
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
    assert M.run_values(m, 1)["transient_end_distance_m"] is None


def test_settling_distance_of_an_exponential_is_the_2_percent_exit_distance():
    # eps = e0 exp(-t) at 0.5 m/s: |eps| > 0.02 e0 last just before t = ln 50; s = 0.5 t.
    # The 10 % crossing (transient end) is at ln 10, much earlier.
    t = np.linspace(0.0, 12.0, 12001)
    eps = (0.2 * np.exp(-t))[None, :]
    s = 0.5 * t[None, :]
    m = M.leg_metrics(
        eps=eps, wheel_error=0 * eps, s=s, loc_lat=0 * eps, active=np.ones_like(eps, bool)
    )
    assert m["settling_distance_m"][0] == pytest.approx(0.5 * math.log(50.0), abs=1e-3)
    assert m["transient_end_distance_m"][0] == pytest.approx(0.5 * math.log(10.0), abs=1e-3)


def test_settling_distance_takes_the_last_exit_after_an_overshoot_and_none_at_the_end():
    # a damped oscillation re-enters the band several times: the LAST exit counts
    t = np.linspace(0.0, 20.0, 20001)
    e0, sigma, omega = 0.1, 0.3, 2.0
    eps = e0 * np.exp(-sigma * t) * np.cos(omega * t)
    out = np.nonzero(np.abs(eps) > 0.02 * e0)[0]
    # independent: the envelope bound says no exit after ln(50)/sigma
    assert t[out[-1]] <= math.log(50.0) / sigma
    grow = np.concatenate([eps[:10000], np.linspace(0.0, 0.01, 10001)])  # leaves at the end
    both = np.stack([eps, grow])
    m = M.leg_metrics(
        eps=both,
        wheel_error=0 * both,
        s=np.tile(t, (2, 1)),
        loc_lat=0 * both,
        active=np.ones_like(both, bool),
    )
    assert m["settling_distance_m"][0] == t[out[-1]]
    assert math.isnan(m["settling_distance_m"][1])


def _naive_actuators(u, w, g, rate_lim, angle_lim, active, period):
    out = []
    for i in range(u.shape[0]):
        idx = [k for k in range(u.shape[1]) if active[i, k]]
        nr = sum(1 for k in idx if rate_lim[i, k])
        na = sum(1 for k in idx if angle_lim[i, k])
        out.append(
            {
                "time_at_steer_rate_limit_s": nr * period,
                "time_at_steer_rate_limit_fraction": nr / len(idx),
                "time_at_steer_angle_limit_s": na * period,
                "time_at_steer_angle_limit_fraction": na / len(idx),
                "peak_commanded_steer_rate_degps": math.degrees(max(abs(u[i, k]) for k in idx)),
                "peak_wheel_steer_rate_degps": math.degrees(max(abs(w[i, k]) for k in idx)),
                "peak_steer_angle_deg": math.degrees(max(abs(g[i, k]) for k in idx)),
            }
        )
    return out


@settings(max_examples=60, deadline=None)
@given(
    u=arrays(np.float64, (2, 15), elements=st.floats(-1.2, 1.2)),
    g=arrays(np.float64, (2, 15), elements=st.floats(-1.0, 1.0)),
    cut=st.integers(2, 13),
)
def test_actuator_figures_match_naive_counts_per_leg_and_pooled(u, g, cut):
    t = 0.05 * np.arange(15)
    rate_lim = np.abs(u) >= 1.0
    angle_lim = np.abs(g) >= 0.9
    w = 0.7 * u[:, ::-1]
    z = np.zeros_like(u)
    act1 = np.zeros_like(u, bool)
    act1[:, :cut] = True
    act2 = ~act1
    kw = dict(steer_rate=u, wheel_rate=w, gamma=g, rate_limited=rate_lim,
              angle_limited=angle_lim, t=t)  # fmt: skip
    legs = [M.leg_metrics(eps=z, wheel_error=z, s=z, loc_lat=z, active=a, **kw)
            for a in (act1, act2)]  # fmt: skip
    for leg, act in zip(legs, (act1, act2), strict=True):
        for i, r in enumerate(_naive_actuators(u, w, g, rate_lim, angle_lim, act, 0.05)):
            for k, v in r.items():
                assert leg[k][i] == pytest.approx(v, abs=1e-12)
    whole = M.combine_legs(legs)
    for i, r in enumerate(_naive_actuators(u, w, g, rate_lim, angle_lim, act1 | act2, 0.05)):
        for k, v in r.items():
            assert whole[k][i] == pytest.approx(v, abs=1e-12)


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


# -- paper-comparable localizer figures (1 Hz marks, ground-truth error) ---------------------


def _brute_marks(t, active_row, period):
    """Mark sample indices of one run: loop over marks, nearest active sample by argmin."""
    idx = np.flatnonzero(active_row)
    if idx.size == 0:
        return []
    t0, t1 = t[idx[0]], t[idx[-1]]
    out = []
    k = 0
    while t0 + k * period <= t1 + 1e-12:
        tau = t0 + k * period
        out.append(int(idx[np.argmin(np.abs(t[idx] - tau))]))  # first (earlier) on a tie
        k += 1
    return out


@settings(max_examples=60, deadline=None)
@given(
    steps=arrays(np.float64, 400, elements=st.floats(0.005, 0.05)),
    lat=arrays(np.float64, (3, 400), elements=st.floats(-0.05, 0.05)),
    starts=st.lists(st.integers(0, 150), min_size=3, max_size=3),
    lens=st.lists(st.integers(0, 250), min_size=3, max_size=3),
    period=st.sampled_from([0.3, 1.0, 1.7]),
)
def test_paper_figures_match_brute_force_marks(steps, lat, starts, lens, period):
    t = np.cumsum(steps)  # irregular sample times
    active = np.zeros(lat.shape, bool)
    for i in range(3):
        active[i, starts[i] : starts[i] + lens[i]] = True
    got = M.leg_metrics(
        eps=np.zeros_like(lat),
        wheel_error=np.zeros_like(lat),
        s=np.zeros_like(lat),
        loc_lat=lat,
        active=active,
        t=t,
        mark_period=period,
    )
    for i in range(3):
        marks = _brute_marks(t, active[i], period)
        vals = np.abs(lat[i, marks]) if marks else np.zeros(1)
        assert math.isclose(
            got["paper_localizer_mean_abs_lateral_error_m"][i], vals.mean(), abs_tol=1e-12
        )
        assert math.isclose(
            got["paper_localizer_std_abs_lateral_error_m"][i], vals.std(), abs_tol=1e-9
        )
        assert got["paper_localizer_max_abs_lateral_error_m"][i] == vals.max()


def test_marks_skip_what_happens_between_them():
    # 50 Hz samples, leg from t = 0.5 s to 25.5 s: marks at 0.5, 1.5, ..., 25.5 (26 marks)
    t = np.round(np.arange(0.0, 30.0, 0.02), 10)
    active = ((t >= 0.5 - 1e-9) & (t <= 25.5 + 1e-9))[None, :]
    lat = np.full((1, t.size), 0.004)
    on_mark = np.isclose((t - 0.5) % 1.0, 0.0, atol=1e-6) | np.isclose((t - 0.5) % 1.0, 1.0)
    k = np.round(t - 0.5)
    lat[0, on_mark] = np.where(k[on_mark] % 2 == 0, 0.010, -0.020)  # ±, so |·| matters
    lat[0, np.isclose(t, 3.22)] = 0.5  # a spike between two marks
    m = M.leg_metrics(
        eps=np.zeros_like(lat),
        wheel_error=np.zeros_like(lat),
        s=np.zeros_like(lat),
        loc_lat=lat,
        active=active,
        t=t,
    )
    assert on_mark[active[0]].sum() == 26
    ref = np.array([0.010, 0.020] * 13)  # marks k = 0..25 alternate 10 mm and -20 mm
    assert math.isclose(m["paper_localizer_mean_abs_lateral_error_m"][0], 0.015, abs_tol=1e-15)
    assert math.isclose(m["paper_localizer_std_abs_lateral_error_m"][0], ref.std(), abs_tol=1e-15)
    assert m["paper_localizer_max_abs_lateral_error_m"][0] == 0.020
    assert m["localizer_max_lateral_error_m"][0] == 0.5  # every sample: the spike counts


def test_ground_truth_noise_has_the_requested_std_and_sigma_zero_draws_nothing():
    t = np.arange(0.0, 24.01, 0.02)
    n = 2000
    lat = np.full((n, t.size), 0.1)  # far from 0: |0.1 + z| = 0.1 + z for every draw
    active = np.ones(lat.shape, bool)
    kw = dict(eps=np.zeros_like(lat), wheel_error=np.zeros_like(lat), s=np.zeros_like(lat))
    sigma = 0.004
    m = M.leg_metrics(
        **kw,
        loc_lat=lat,
        active=active,
        t=t,
        position_sigma=sigma,
        rng=np.random.default_rng(5),
    )
    c = M.combine_legs([m, m])  # pooled: 2 legs x 2000 runs x 25 marks
    assert m["_paper_count"].tolist() == [25] * n
    # Monte Carlo: 50,000 draws, the std's standard error is sigma / sqrt(2 * 50,000) = 0.3 %;
    # a run's std is over its 25 marks (ddof 0): E[std^2] = sigma^2 * 24 / 25
    pooled_std = np.sqrt(np.mean(m["paper_localizer_std_abs_lateral_error_m"] ** 2))
    assert abs(pooled_std / (sigma * math.sqrt(24 / 25)) - 1.0) < 0.015
    assert abs(c["paper_localizer_mean_abs_lateral_error_m"].mean() - 0.1) < 3 * sigma / 223
    # the per-sample figures do not see the ground truth's error
    assert np.all(m["localizer_std_lateral_error_m"] < 1e-15)
    # sigma 0: no draw at all, and the same figures with or without a generator
    rng = np.random.default_rng(5)
    before = rng.bit_generator.state
    a = M.leg_metrics(**kw, loc_lat=lat, active=active, t=t, rng=rng)
    b = M.leg_metrics(**kw, loc_lat=lat, active=active, t=t)
    assert rng.bit_generator.state == before
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    assert np.all(a["paper_localizer_std_abs_lateral_error_m"] < 1e-15)


def test_paper_figures_pool_the_marks_of_every_leg():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 40.0, 0.02)
    lat1 = rng.normal(0.0, 0.01, (2, t.size))
    lat2 = rng.normal(0.0, 0.02, (2, t.size))
    act1 = np.zeros((2, t.size), bool)
    act2 = np.zeros((2, t.size), bool)
    act1[:, 10:700] = True  # leg 1 first, leg 2 later and of another length per run
    act2[0, 800:1500] = True
    act2[1, 760:1990] = True
    legs = []
    for lat, act in ((lat1, act1), (lat2, act2)):
        z = np.zeros_like(lat)
        legs.append(M.leg_metrics(eps=z, wheel_error=z, s=z, loc_lat=lat, active=act, t=t))
    c = M.combine_legs(legs)
    for i in range(2):
        vals = np.abs(
            np.concatenate(
                [lat1[i, _brute_marks(t, act1[i], 1.0)], lat2[i, _brute_marks(t, act2[i], 1.0)]]
            )
        )
        assert math.isclose(c["paper_localizer_mean_abs_lateral_error_m"][i], vals.mean())
        assert math.isclose(
            c["paper_localizer_std_abs_lateral_error_m"][i], vals.std(), rel_tol=1e-9
        )
        assert c["paper_localizer_max_abs_lateral_error_m"][i] == vals.max()


def test_paper_figures_without_times_are_undefined_and_bad_period_is_an_input_error():
    z = np.zeros((1, 5))
    m = M.leg_metrics(eps=z, wheel_error=z, s=z, loc_lat=z, active=np.ones((1, 5), bool))
    assert M.run_values(m, 0)["paper_localizer_max_abs_lateral_error_m"] is None
    with pytest.raises(TricycleInputError, match="mark_period"):
        M.mark_samples(np.arange(5.0), np.ones((1, 5), bool), 0.0)


def test_paper_figures_are_the_ones_compared_with_the_paper():
    assert M.PAPER_FIGURES["paper_localizer_mean_abs_lateral_error_m"] == 0.0097
    assert M.PAPER_FIGURES["paper_localizer_std_abs_lateral_error_m"] == 0.0066
    assert M.PAPER_FIGURES["paper_localizer_max_abs_lateral_error_m"] == 0.023
    assert M.PAPER_FIGURES["localizer_max_lateral_error_m"] is None
    assert set(M.PAPER_FIGURES) == set(M.METRIC_NAMES)


def _two_leg_line():
    leg = {
        "mode": "cruise",
        "path": {"start_m": [5.0, 6.0], "heading_deg": 0.0, "segments": []},
        "speed": {"speed_mps": 0.5},
    }
    legs = [
        {
            **leg,
            "name": "a",
            "path": {**leg["path"], "segments": [{"type": "line", "length_m": 2.5}]},
        },
        {
            **leg,
            "name": "b",
            "path": {
                "start_m": [7.5, 6.0],
                "heading_deg": 0.0,
                "segments": [{"type": "line", "length_m": 1.5}],
            },
        },
    ]
    return scenario_from_dict(
        {
            "schema": "tricycle-scenario/1",
            "name": "two-lines",
            "initial": {"lateral_offset_m": 0.02, "steer": 0.0},
            "legs": legs,
        },
        "two-lines.json",
    )


def test_closed_loop_paper_figures_come_from_the_marks_and_change_nothing_else():
    sc = _two_leg_line()
    robot = default_robot()
    speeds = np.round(np.arange(0.1, 1.51, 0.1), 10)
    table = tune("cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], speeds, robot)
    model = default_error_model()
    noisy = dataclasses.replace(model, ground_truth=GroundTruthErrors(position_sigma=0.003))

    def run(errors):
        return CL.simulate(sc, robot, {"cruise": table}, n=3, rng=CL.run_rng(7, 2), errors=errors)

    exact, gt = run(model), run(noisy)
    np.testing.assert_array_equal(exact.x, gt.x)  # the ground truth's error draws nothing else
    (r0, l0), (r1, l1) = exact.metrics(), gt.metrics()
    paper = [k for k in r0[0] if k.startswith("paper_")]
    assert len(paper) == 3
    pairs = list(zip(r0, r1, strict=True))
    pairs += [p for leg in ("a", "b") for p in zip(l0[leg], l1[leg], strict=True)]
    for a, b in pairs:
        assert {k: v for k, v in a.items() if k not in paper} == {
            k: v for k, v in b.items() if k not in paper
        }
        assert all(a[k] != b[k] for k in paper)
    # exact ground truth: numpy on |e_lat| at the marks, marks found independently, pooled
    for i in range(3):
        marks = [exact.truth(k).loc_lat[i, _brute_marks(exact.t, exact.truth(k).active[i], 1.0)]
                 for k in range(2)]  # fmt: skip
        vals = np.abs(np.concatenate(marks))
        assert vals.size >= 2 + 5  # ~5 s then ~3 s of driving
        assert math.isclose(r0[i]["paper_localizer_mean_abs_lateral_error_m"], vals.mean())
        assert math.isclose(
            r0[i]["paper_localizer_std_abs_lateral_error_m"], vals.std(), rel_tol=1e-9
        )
        assert r0[i]["paper_localizer_max_abs_lateral_error_m"] == vals.max()
    # a function of (seed, batch) only: the same on a second call and on a fresh simulation
    assert gt.metrics() == (r1, l1)
    assert run(noisy).metrics() == (r1, l1)


def test_noise_floor_widens_the_bands_to_what_the_localizer_can_hold():
    # eps decays from 110 mm onto a 5 mm ripple; with a 10 mm-rms localizer the 2 % (2.2 mm)
    # band is floored at 10 mm, with an exact localizer it is not.
    t = np.linspace(0.0, 20.0, 2001)
    rng = np.random.default_rng(3)
    eps = (0.11 * np.exp(-t) + 0.005 * np.sin(7.0 * t))[None, :]
    s = 0.5 * t[None, :]
    active = np.ones_like(eps, bool)
    lat = 0.01 * rng.standard_normal(eps.shape)
    floor = np.sqrt(np.mean(lat**2))
    noisy = M.leg_metrics(eps=eps, wheel_error=0 * eps, s=s, loc_lat=lat, active=active, t=t)
    exact = M.leg_metrics(eps=eps, wheel_error=0 * eps, s=s, loc_lat=0 * lat, active=active, t=t)
    # exact localizer: the 5 mm ripple never stays inside 2.2 mm -> never settled
    assert np.isnan(exact["settling_distance_m"][0])
    # noisy: the band is `floor` (~10 mm): left for good when 0.11 e^-t + 5 mm < floor
    t_exit = t[np.nonzero(np.abs(eps[0]) > floor)[0][-1]]
    assert abs(noisy["settling_distance_m"][0] - 0.5 * t_exit) < 1e-12
    t_end = t[np.argmax(np.abs(eps[0]) < max(0.011, floor))]
    assert abs(noisy["transient_end_distance_m"][0] - 0.5 * t_end) < 1e-12
    assert M.noise_floor(lat, active)[0] == pytest.approx(floor, rel=1e-12)
