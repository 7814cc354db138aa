"""Tests of validation.localizer_studies: geometry and studies, against independent results."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.error_model import ideal_error_model, load_error_model
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import localizer_studies as ls

TRIPLE = np.array([[0.0, 2.0], [5.0, 12.0], [12.0, 0.0]])


@settings(max_examples=80, deadline=None)
@given(
    x=st.floats(1.0, 11.0),
    y=st.floats(1.0, 11.0),
    psi=st.floats(-3.0, 3.0),
    delta=st.floats(0.005, 0.2) | st.floats(-0.2, -0.005),
)
def test_error_triangle_is_the_scaled_triangle_of_centres(x, y, psi, delta):
    centre, radius = ls.critical_circle(TRIPLE)
    assume(abs(np.hypot(x - centre[0], y - centre[1]) - radius) > 0.5)
    assume(np.min(np.linalg.norm(TRIPLE - [x, y], axis=1)) > 0.5)
    # P on the line through two reflectors: the circle through them and P is a line (the
    # triangle of centres is undefined there)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        d = TRIPLE[j] - TRIPLE[i]
        off = abs(d[0] * (y - TRIPLE[i][1]) - d[1] * (x - TRIPLE[i][0])) / np.hypot(*d)
        assume(off > 0.2)
    g = ls.error_triangle(TRIPLE, (x, y), psi, delta)
    # SPEC §7.1 (1): similar triangles with ratio 2|sin δ|, and T_a − T_b = (1 − e^{2iδ})(C_a − C_b)
    assert g["ratio"] == pytest.approx(2 * abs(np.sin(delta)), rel=1e-6)
    t, c = g["triangle"], g["centres"]
    k = 1 - np.exp(2j * delta)
    assert abs((t[0] - t[1]) - k * (c[0] - c[1])) < 1e-6 * (1 + abs(c[0] - c[1]))
    # each T_ij lies on the circle through R_i, R_j and P (centre C_ij)
    p = complex(x, y)
    for n, (i, _j) in enumerate(((0, 1), (0, 2), (1, 2))):
        r_i = complex(*TRIPLE[i])
        assert abs(abs(t[n] - c[n]) - abs(r_i - c[n])) < 1e-6 * (1 + abs(r_i - c[n]))
        assert abs(abs(p - c[n]) - abs(r_i - c[n])) < 1e-6 * (1 + abs(r_i - c[n]))
    # and the absolute-angle method recovers P from the wrong heading
    assert np.hypot(g["fix"].x - x, g["fix"].y - y) < 1e-6


def test_critical_circle_passes_through_the_three_reflectors():
    centre, radius = ls.critical_circle(TRIPLE)
    assert np.allclose(np.linalg.norm(TRIPLE - centre, axis=1), radius)
    _, r_inf = ls.critical_circle([[0, 0], [1, 1], [2, 2]])
    assert np.isinf(r_inf)


def test_accuracy_study_follows_the_linearised_floor_off_the_circle():
    p = np.array([[4.5, 5.0], [6.0, 4.0]])
    out = ls.accuracy_study(TRIPLE, p, samples=400, methods=("total", "relative"), seed=3)
    for m in ("total", "relative"):
        assert np.allclose(out["rms"][m], out["floor"], rtol=0.25)


def test_absolute_method_stays_bounded_on_the_critical_circle():
    prof = ls.critical_circle_profile(TRIPLE, offsets=np.array([-0.002, 0.0, 0.002]), samples=64)
    assert np.all(prof["rms"]["absolute"] < 0.2)  # ~ σ_ψ × distance (0.0035 rad × ~10 m)
    assert np.nanmax(prof["rms"]["total"]) > 5 * np.nanmax(prof["rms"]["absolute"])


def test_consistent_beats_inconsistent_triangulation():
    study = ls.dynamic_consistency(
        default_robot(), default_lab_map(), [1.0], duration=2.5, runs=2, ekf=True
    )
    assert study["hybrid/consistent"]["rms"][0] < 0.2 * study["hybrid/inconsistent"]["rms"][0]
    assert study["ekf"]["rms"][0] < 0.2 * study["hybrid/inconsistent"]["rms"][0]


def test_error_triangle_checks_its_input():
    with pytest.raises(TricycleInputError):
        ls.error_triangle(np.zeros((4, 2)), (1.0, 1.0), 0.0, 0.1)


def test_studies_return_numbers_not_figures():
    out = ls.accuracy_study(TRIPLE, [[4.5, 5.0]], samples=4, methods=("total",))
    assert set(out) == {"rms", "fix_rate", "floor", "fallback", "sigma_bearing"}
    assert all(isinstance(v, np.ndarray) for v in (out["rms"]["total"], out["floor"]))


# -- estimator comparison under white and correlated errors ------------------------------------

_DRIVES = (("straight", 1.0), ("arc", 1.0))
_RUNS = 12


def _compare(errors, **kw):
    return ls.estimator_comparison(
        default_robot(), default_lab_map(), errors, drives=_DRIVES, runs=_RUNS, length=2.5,
        sigma_bearing="matched", warmup=2.0, **kw,
    )  # fmt: skip


@pytest.fixture(scope="module")
def white():
    """Pure Gaussian white bearing noise of 1 mrad, exact odometry and map."""
    ideal = ideal_error_model()
    return _compare(replace(ideal, laser=replace(ideal.laser, bearing_jitter=1e-3)), samples=True)


@pytest.fixture(scope="module")
def correlated():
    """The paper-calibrated profile: biased, correlated, heavy-tailed bearing errors."""
    return _compare(load_error_model("paper"))


def test_white_noise_readings_are_white_and_gaussian(white):
    b = white["bearing_error"]
    quant = default_robot().encoder_resolution / math.sqrt(12.0)  # the floor count, +Δ/2
    assert b["std"] == pytest.approx(math.hypot(1e-3, quant), rel=0.03)
    assert abs(b["mean"]) < 0.05e-3
    assert abs(b["excess_kurtosis"]) < 0.15
    assert abs(b["revolution_correlation"]) < 0.05
    assert white["sigma_bearing"] == b["rms"]


def test_under_white_gaussian_noise_the_ekf_is_consistent_and_best(white):
    tri, lsq, ekf = (white["all"][k] for k in ("triangulation", "lsq", "ekf"))
    for stats in (tri, lsq, ekf):
        assert stats["verdict"] == "consistent"
        assert stats["verdict_position"] == "consistent"
        assert 0.90 <= stats["coverage95"] <= 0.98
    # the filter averages independent bearings: several times better than one triple
    assert ekf["position_mean"] < 0.4 * tri["position_mean"]
    assert ekf["lateral_p95"] < 0.4 * tri["lateral_p95"]
    # least squares on every fresh bearing beats the best triple, and reports its own
    # (H^T W H)^-1: consistent too (see docs/localizer.md)
    assert lsq["position_mean"] < 0.9 * tri["position_mean"]


def test_under_correlated_errors_the_ekf_covariance_is_optimistic(correlated, white):
    b = correlated["bearing_error"]
    laser = load_error_model("paper").laser
    # leading edge asin(w/2d) with d below the hall's diagonal (23.3 m), half the divergence
    # and head rate × latency: every reading is biased by at least this much
    floor = (
        math.asin(0.5 * laser.reflector_width / math.hypot(20.0, 12.0))
        + 0.5 * laser.beam_divergence
        + 2.0 * math.pi * default_robot().laser_rate * laser.latch_latency
    )
    assert floor > 1e-3
    assert b["mean"] < -0.95 * floor
    assert b["revolution_correlation"] > 0.5  # a revolution later the error is still there
    assert b["excess_kurtosis"] > 0.5  # heavy tails: not Gaussian
    tri, ekf = correlated["all"]["triangulation"], correlated["all"]["ekf"]
    assert ekf["verdict"] == "optimistic"
    assert ekf["nees_mean"] > 5.0 * ekf["nees_bounds"][1]
    assert ekf["coverage95"] < 0.5
    # one revolution's triple does not average the correlated errors: its ellipse still covers
    assert tri["coverage95"] > 0.9
    # the EKF stays the most accurate, but its advantage over the triple mostly disappears
    ratio = ekf["position_mean"] / tri["position_mean"]
    assert ratio < 1.0
    assert (
        ratio
        > 2.0
        * white["all"]["ekf"]["position_mean"]
        / white["all"]["triangulation"]["position_mean"]
    )


def test_nees_and_coverage_recomputed_from_the_samples(white):
    rng = np.random.default_rng(7)
    # χ² bounds of a mean of N values with 3 degrees of freedom, by Monte Carlo of normals
    z = rng.standard_normal((20000, _RUNS, 3))
    mc = np.percentile((z**2).sum(-1).mean(-1), [2.5, 97.5])
    label = "arc@1"
    for name in ("triangulation", "ekf"):
        st_ = white["drives"][label][name]
        err, cov = st_["error"], st_["cov"]
        assert np.allclose(st_["nees_bounds"], mc, rtol=0.02)
        # NEES by Cholesky whitening, coverage by the ellipse's principal axes
        chol = np.linalg.cholesky(cov)
        w = np.linalg.solve(chol, err[..., None])[..., 0]
        nees = (w**2).sum(-1)
        assert st_["nees_mean"] == pytest.approx(nees.mean(), rel=1e-9)
        lam, vec = np.linalg.eigh(cov[..., :2, :2])
        d2 = (np.einsum("knij,kni->knj", vec, err[..., :2]) ** 2 / lam).sum(-1)
        assert st_["coverage95"] == pytest.approx(np.mean(d2 <= -2.0 * math.log(0.05)), abs=1e-9)
        # position error, and its component across the heading, from the samples
        pos = np.hypot(err[..., 0], err[..., 1])
        assert st_["position_mean"] == pytest.approx(pos.mean(), rel=1e-12)
        assert st_["lateral_max"] <= st_["position_max"]
        assert st_["heading_p95"] == pytest.approx(np.percentile(np.abs(err[..., 2]), 95))


def test_estimators_see_the_same_detections():
    kw = dict(drives=(("straight", 1.0),), runs=3, length=0.8, warmup=0.5, seed=4)
    robot, lab = default_robot(), default_lab_map()
    ideal = ideal_error_model()
    errors = replace(ideal, laser=replace(ideal.laser, bearing_jitter=5e-4))
    both = ls.estimator_comparison(robot, lab, errors, **kw)
    alone = ls.estimator_comparison(robot, lab, errors, estimators=("ekf",), **kw)
    assert alone["bearing_error"] == both["bearing_error"]
    assert alone["all"]["ekf"] == both["all"]["ekf"]
    assert both["all"]["ekf"]["position_mean"] != both["all"]["triangulation"]["position_mean"]


def test_estimator_comparison_checks_its_input():
    robot, lab, ideal = default_robot(), default_lab_map(), ideal_error_model()
    with pytest.raises(TricycleInputError, match="estimators"):
        ls.estimator_comparison(robot, lab, ideal, estimators=("kalman",))
    with pytest.raises(TricycleInputError, match="drives"):
        ls.estimator_comparison(robot, lab, ideal, drives=(("zigzag", 1.0),))
    with pytest.raises(TricycleInputError, match="drives"):
        ls.estimator_comparison(robot, lab, ideal, drives=(("arc", 0.0),))
    long_truck = replace(robot, wheelbase=1.3)  # the 1.24 m arc of C needs L < R sin γ_max
    with pytest.raises(TricycleInputError, match="arc"):
        ls.estimator_comparison(long_truck, lab, ideal, drives=(("arc", 0.2),), runs=1)


def test_a_singular_reported_covariance_counts_as_infinitely_optimistic():
    rng = np.random.default_rng(3)
    err = rng.standard_normal((400, 8, 3)) * [0.01, 0.02, 0.001]
    cov = np.broadcast_to(np.diag([0.01, 0.02, 0.001]) ** 2, (400, 8, 3, 3)).copy()
    good = ls._consistency(err, cov, 8)
    assert good["verdict"] == "consistent" and good["nees_mean"] == pytest.approx(3.0, rel=0.05)
    assert good["coverage95"] == pytest.approx(0.95, abs=0.015)
    cov[5, 2] = 0.0  # a run reporting zero uncertainty at one instant
    bad = ls._consistency(err, cov, 8)
    assert bad["nees_mean"] == np.inf and bad["verdict"] == "optimistic"
    was_inside = ((err[5, 2, :2] / [0.01, 0.02]) ** 2).sum() <= -2.0 * math.log(0.05)
    assert bad["coverage95"] == pytest.approx(good["coverage95"] - was_inside / 3200, abs=1e-12)


def test_the_arc_drive_is_the_papers_arc_of_c():
    from tricycle_workbench.plant.simulate import simulate

    robot, lab = default_robot(), default_lab_map()
    cmd, initial = ls._drive(robot, "arc", 1.0, 0.5 * math.pi * 1.24 + 3.0)
    log = simulate(robot, lab, cmd, initial)
    cx = log.x[:, 0] + robot.wheelbase * np.cos(log.psi[:, 0])
    cy = log.y[:, 0] + robot.wheelbase * np.sin(log.psi[:, 0])
    on_arc = log.t <= cmd.t[1]
    # C starts at the paper track's start (8, 4) heading +x and turns left on R = 1.24 m
    assert (cx[0], cy[0]) == pytest.approx((8.0, 4.0))
    assert np.allclose(np.hypot(cx[on_arc] - 8.0, cy[on_arc] - 5.24), 1.24, atol=2e-3)
    heading_c = log.psi[:, 0] + log.gamma[:, 0]  # C moves along its wheel
    assert heading_c[0] == pytest.approx(0.0, abs=1e-12)
    assert heading_c[on_arc][-1] == pytest.approx(math.pi / 2, abs=0.02)
    assert log.gamma[-1, 0] == pytest.approx(0.0, abs=1e-6)  # then straight
