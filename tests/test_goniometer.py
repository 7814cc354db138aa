import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.goniometer import (
    Detections,
    Goniometer,
    LaserErrors,
    tilt_bearing_error,
)
from tricycle_workbench.plant.maps import ReflectorMap, default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import initial_state, step

ROBOT = replace(default_robot(), accel_max=None, steer_lag=0.0)
RES = ROBOT.encoder_resolution


def _pose_closed_form(x0, y0, psi0, gamma, v, t, wheelbase):
    """Independent truth for a constant arc: rotation about the instantaneous centre."""
    t = np.asarray(t, dtype=float)
    psi = psi0 + v * math.sin(gamma) / wheelbase * t
    if abs(gamma) < 1e-7:  # straight (the chord formula's curvature term is < 1e-9 m here)
        return x0 + v * t * np.cos(psi0), y0 + v * t * np.sin(psi0), psi
    r = wheelbase / math.tan(gamma)
    cx, cy = x0 - r * math.sin(psi0), y0 + r * math.cos(psi0)
    return cx + r * np.sin(psi), cy - r * np.cos(psi), psi


def _true_bearing(xy_refl, x, y, psi, p):
    px, py = x + p * np.cos(psi), y + p * np.sin(psi)
    return np.arctan2(xy_refl[:, 1] - py, xy_refl[:, 0] - px) - psi, np.hypot(
        xy_refl[:, 1] - py, xy_refl[:, 0] - px
    )


def _run(robot, gmap, x0, y0, psi0, gamma, v, t_end, n=1, errors=None, seed=0, substeps=None,
         head_phase=0.0):  # fmt: skip
    s = initial_state(x0, y0, psi0, gamma, v=v, n=n)
    gon = Goniometer(robot, gmap, n, errors, np.random.default_rng(seed), head_phase=head_phase)
    parts = []
    for _ in range(round(t_end / robot.control_period)):
        s, tr = step(robot, s, v, 0.0, substeps=substeps, return_trajectory=True)
        parts.append(gon.detect(tr))
    return Detections.concat(parts), gon


@settings(max_examples=25, deadline=None)
@given(
    gamma=st.floats(-1.2, 1.2),
    v=st.floats(-1.5, 1.5),
    psi0=st.floats(-math.pi, math.pi),
    phase=st.floats(0, 2 * math.pi),
)
def test_every_bearing_within_one_count_of_the_true_bearing(gamma, v, psi0, phase):
    gmap = default_lab_map()
    det, _ = _run(ROBOT, gmap, 9.0, 6.0, psi0, gamma, v, 0.5, head_phase=phase)
    assert len(det) >= 3 * 8  # 4 revolutions, 8 reflectors (all in range in the lab)
    x, y, psi = _pose_closed_form(9.0, 6.0, psi0, gamma, v, det.t, ROBOT.wheelbase)
    for k in range(len(det)):
        xy = gmap.xy[[det.reflector[k]]]
        theta, _ = _true_bearing(xy, x[k], y[k], psi[k], ROBOT.laser_offset)
        err = np.mod(theta[0] - det.bearing[k], 2 * math.pi)
        # floor quantisation: the true bearing lies in [count·Δ, (count+1)·Δ)
        assert -1e-9 <= err < RES * (1 + 1e-6) or err > 2 * math.pi - 1e-9
        # the beam angle at the reported time is the true bearing (a crossing, not a sample)
        beam = phase + 2 * math.pi * ROBOT.laser_rate * det.t[k]
        assert abs(math.remainder(beam - theta[0], 2 * math.pi)) < 1e-9
    assert np.all((det.bearing >= 0) & (det.bearing < 2 * math.pi))
    assert np.all(np.diff(det.t) > 0)


def test_detections_per_revolution_equal_reflectors_in_range():
    robot = replace(ROBOT, laser_range=9.0)
    gmap = default_lab_map()
    x0, y0 = 9.5, 7.0
    det, _ = _run(robot, gmap, x0, y0, 0.2, 0.0, 0.0, 2.0, head_phase=0.1)
    d = np.hypot(*(gmap.xy - np.array([x0 + 0.8 * math.cos(0.2), y0 + 0.8 * math.sin(0.2)])).T)
    in_range = set(np.flatnonzero((d >= 0.5) & (d <= 9.0)))
    assert 3 <= len(in_range) < 8
    rev = np.floor(det.t * robot.laser_rate).astype(int)
    for k in range(16):
        assert sorted(det.reflector[rev == k]) == sorted(in_range)
    # moving slowly along x: still one detection per reflector in range per revolution
    det, _ = _run(robot, gmap, x0, y0, 0.0, 0.0, 0.3, 1.0, head_phase=0.1)
    rev = np.floor(det.t * robot.laser_rate).astype(int)
    for k in range(1, 7):
        tk = (k + 0.5) / robot.laser_rate
        p = np.array([x0 + 0.3 * tk + 0.8, y0])
        dk = np.hypot(*(gmap.xy - p).T)
        assert len(det.reflector[rev == k]) == np.sum((dk >= 0.5) & (dk <= 9.0))


def test_minimum_range():
    gmap = ReflectorMap(("A", "B", "C"), [[1.0, 0.3], [-5, 4], [-5, -4]])
    det, _ = _run(ROBOT, gmap, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)  # A is 0.36 m from P
    assert set(det.reflector) == {1, 2} and len(det) == 16


def test_crossings_do_not_depend_on_sub_steps():
    gmap = default_lab_map()
    a, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.5, 0.6, 1.2, 0.6, substeps=1)
    b, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.5, 0.6, 1.2, 0.6, substeps=20)
    assert len(a) == len(b)
    np.testing.assert_allclose(a.t, b.t, atol=1e-10, rtol=0)
    assert np.count_nonzero(a.count != b.count) <= 1  # only floor ties could differ


def test_reverse_and_fast_turning_keep_one_detection_per_reflector_per_revolution():
    gmap = default_lab_map()
    det, _ = _run(ROBOT, gmap, 10.0, 6.0, 1.0, -1.4, -1.5, 1.0, n=3)
    for j in range(3):
        dj = det.select(det.run == j)
        for i in range(8):
            ti = dj.t[dj.reflector == i]
            assert len(ti) in (8, 9)  # 1 s at 8 Hz with the chassis turning
            assert np.all(np.diff(ti) > 0.5 / ROBOT.laser_rate)


def test_mounting_yaw_and_leading_edge_width():
    gmap = default_lab_map()
    base, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 0.25)
    yaw = 0.01
    shifted, _ = _run(
        ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 0.25, errors=LaserErrors(mounting_yaw=yaw)
    )
    diff = np.mod(base.bearing[:8] - shifted.bearing[:8] + math.pi, 2 * math.pi) - math.pi
    # sorted by time; same reflectors, readings rotated by −δ (the crossing instants move)
    assert np.all(np.abs(diff - yaw) < 1.5 * RES)
    w = 0.1
    wide, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 0.25,
                   errors=LaserErrors(reflector_width=w))  # fmt: skip
    p = np.array([9.8, 6.0])
    for k in range(len(wide)):
        i = wide.reflector[k]
        j = np.flatnonzero(base.reflector == i)[0]
        d = np.linalg.norm(gmap.xy[i] - p)
        bias = math.remainder(wide.bearing[k] - base.bearing[j], 2 * math.pi)
        assert abs(bias + math.asin(w / (2 * d))) < 1.5 * RES
    cen, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 0.25,
                  errors=LaserErrors(reflector_width=w, detection="centroid"))  # fmt: skip
    for k in range(len(cen)):
        j = np.flatnonzero(base.reflector == cen.reflector[k])[0]
        assert abs(math.remainder(cen.bearing[k] - base.bearing[j], 2 * math.pi)) < 1.5 * RES


def test_centroid_on_moving_vehicle_is_mean_of_edge_crossings():
    # independent: find both edge crossings on the closed-form arc by bisection
    gmap = default_lab_map()
    w, gamma, v = 0.2, 0.8, 1.5
    err = LaserErrors(reflector_width=w, detection="centroid")
    det, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.3, gamma, v, 0.15, errors=err)
    for k in range(len(det)):
        i = det.reflector[k]

        def f(t, sgn, i=i):
            x, y, psi = _pose_closed_form(9.0, 6.0, 0.3, gamma, v, t, ROBOT.wheelbase)
            th, d = _true_bearing(gmap.xy[[i]], x, y, psi, ROBOT.laser_offset)
            edge = th[0] + sgn * math.asin(w / (2 * d[0]))
            return math.remainder(2 * math.pi * ROBOT.laser_rate * t - edge, 2 * math.pi)

        edges = []
        for sgn in (-1, 1):
            a, b = det.t[k] - 0.004, det.t[k] + 0.004
            for _ in range(60):
                c = 0.5 * (a + b)
                a, b = (c, b) if f(c, sgn) < 0 else (a, c)
            edges.append(2 * math.pi * ROBOT.laser_rate * b)
        centroid = np.mod(np.mean(edges), 2 * math.pi)
        assert abs(math.remainder(det.bearing[k] - centroid, 2 * math.pi)) < 1.5 * RES


def test_missed_spurious_jitter_and_survey():
    gmap = default_lab_map()
    n = 50
    ideal, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 1.0, n=n)
    missed, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 1.0, n=n,
                     errors=LaserErrors(miss_probability=0.2))  # fmt: skip
    frac = 1 - len(missed) / len(ideal)
    assert abs(frac - 0.2) < 4 * math.sqrt(0.2 * 0.8 / len(ideal))
    spur, gon = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 1.0, n=n,
                     errors=LaserErrors(spurious_rate=5.0))  # fmt: skip
    fake = spur.select(spur.reflector == -1)
    assert abs(len(fake) - 5.0 * n) < 4 * math.sqrt(5.0 * n)
    beam = np.mod(2 * math.pi * ROBOT.laser_rate * fake.t, 2 * math.pi)
    assert np.all(np.abs(np.mod(beam - fake.bearing + 1, 2 * math.pi) - 1) < 1.01 * RES)
    assert np.all(np.diff(spur.run) >= 0)
    jit, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 1.0, n=n,
                  errors=LaserErrors(bearing_jitter=5e-4))  # fmt: skip
    dif = np.mod(jit.bearing - ideal.bearing + math.pi, 2 * math.pi) - math.pi
    assert abs(np.std(dif) / 5e-4 - 1) < 0.1
    _, gon = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.0, 0.0, 0.02, n=n,
                  errors=LaserErrors(survey_sigma=0.001))  # fmt: skip
    dev = gon.true_xy - gmap.xy
    assert abs(np.std(dev) / 0.001 - 1) < 0.1


def test_bad_errors_refused():
    with pytest.raises(TricycleInputError, match="detection"):
        LaserErrors(detection="trailing")
    with pytest.raises(TricycleInputError, match="miss_probability"):
        LaserErrors(miss_probability=1.5)


# -- the head's error sources (docs/error-model.md) ------------------------------------------
OMEGA_H = 2 * math.pi * ROBOT.laser_rate


def _reading_diff(errors, n=40, t_end=1.0, base_errors=None, seed=3, head_phase=None):
    """Readings with ``errors`` minus the readings without, for stationary vehicles.

    Returns the wrapped difference [rad], the beam angle at each detection [rad], the range [m]
    and the run of each detection.
    """
    gmap = default_lab_map()
    # random phases and headings: the true bearings' fractions of a count are uniform
    rng = np.random.default_rng(99)
    phase = rng.uniform(0.0, 2 * math.pi, n) if head_phase is None else head_phase
    psi = rng.uniform(-math.pi, math.pi, n)
    base, _ = _run(ROBOT, gmap, 9.0, 6.0, psi, 0.0, 0.0, t_end, n=n, errors=base_errors,
                   seed=seed, head_phase=phase)  # fmt: skip
    on, _ = _run(ROBOT, gmap, 9.0, 6.0, psi, 0.0, 0.0, t_end, n=n, errors=errors,
                   seed=seed, head_phase=phase)  # fmt: skip
    assert len(on) == len(base)
    np.testing.assert_array_equal(on.reflector, base.reflector)
    diff = np.mod(on.bearing - base.bearing + math.pi, 2 * math.pi) - math.pi
    beta = phase[base.run] + OMEGA_H * base.t
    p = np.column_stack([9.0 + 0.8 * np.cos(psi), 6.0 + 0.8 * np.sin(psi)])[base.run]
    d = np.linalg.norm(gmap.xy[base.reflector] - p, axis=1)
    return diff, beta, d, base.run


def _harmonic_fit(diff, beta, k):
    """Least-squares c0 + a sin kβ + b cos kβ: (c0, amplitude, phase φ of sin(kβ + φ))."""
    a_mat = np.column_stack([np.ones_like(beta), np.sin(k * beta), np.cos(k * beta)])
    (c0, a, b), *_ = np.linalg.lstsq(a_mat, diff, rcond=None)
    return c0, math.hypot(a, b), math.atan2(b, a)


def test_leading_edge_bias_is_half_width_over_range_plus_half_divergence():
    w, div = 0.05, 1e-3
    diff, _, d, _ = _reading_diff(LaserErrors(reflector_width=w), n=4, t_end=0.25)
    # a strip of width w at range d: the CCW beam meets its clockwise edge at ≈ w/(2d) early
    # (asin for a post, atan for a flat strip: both w/2d within (w/2d)³ < 3e-6 rad here)
    assert np.all(np.abs(diff + w / (2 * d)) < 1.5 * RES + (w / (2 * d)) ** 3)
    diff, _, d, _ = _reading_diff(
        LaserErrors(reflector_width=w, beam_divergence=div), n=2, t_end=0.25
    )
    # the footprint w + d·divergence: bias (w + d·div) / 2d
    assert np.all(np.abs(diff + (w + d * div) / (2 * d)) < 1.5 * RES + (w / (2 * d)) ** 3)
    diff, _, _, _ = _reading_diff(LaserErrors(beam_divergence=div), n=2, t_end=0.25)
    assert np.all(np.abs(diff + div / 2) < 1.5 * RES)
    # centroid detection of a symmetric footprint is unbiased
    cen = LaserErrors(reflector_width=w, beam_divergence=div, detection="centroid")
    diff, _, _, _ = _reading_diff(cen, n=2, t_end=0.25)
    assert np.all(np.abs(diff) < 1.5 * RES)


def test_latency_bias_and_jitter_are_head_rate_times_latency():
    tau, sig = 1e-4, 2e-5
    diff, _, _, _ = _reading_diff(LaserErrors(latch_latency=tau), n=400, t_end=0.125)
    # floor quantisation of both readings: each difference is within one count of ω_h·τ,
    # and the mean over uniform fractions is ω_h·τ (3,200 detections: σ ≈ Δ/113)
    assert np.all(np.abs(diff - OMEGA_H * tau) < 1.01 * RES)
    assert abs(np.mean(diff) - OMEGA_H * tau) < 0.05 * RES
    diff, _, _, _ = _reading_diff(LaserErrors(latch_latency=tau, latch_jitter=sig))
    assert len(diff) > 2000
    assert abs(np.mean(diff) - OMEGA_H * tau) < 4 * OMEGA_H * sig / math.sqrt(len(diff))
    # quantisation adds ≈ Δ²/6 of variance to the difference of two floor readings
    std = math.sqrt(max(np.var(diff) - RES**2 / 6, 0.0))
    assert abs(std / (OMEGA_H * sig) - 1) < 0.1


def test_latency_time_stamp_is_not_moved():
    gmap = default_lab_map()
    base, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.3, 1.0, 0.3)
    late, _ = _run(ROBOT, gmap, 9.0, 6.0, 0.0, 0.3, 1.0, 0.3,
                   errors=LaserErrors(latch_latency=1e-3, latch_jitter=1e-4))  # fmt: skip
    np.testing.assert_array_equal(late.t, base.t)


def test_eccentricity_is_a_sine_of_the_head_angle():
    e = 2e-3
    diff, beta, _, run = _reading_diff(LaserErrors(encoder_eccentricity=e))
    # per run: e·sin(β + φ_j), one phase per run, the phases spread over the circle
    phases = []
    for j in range(run.max() + 1):
        sel = run == j
        c0, amp, phi = _harmonic_fit(diff[sel], beta[sel], 1)
        assert abs(amp - e) < RES and abs(c0) < RES
        assert np.all(np.abs(diff[sel] - e * np.sin(beta[sel] + phi)) < 1.5 * RES)
        phases.append(phi)
    assert np.ptp(np.mod(phases, 2 * math.pi)) > math.pi


def test_rate_ripple_reading_error_and_actual_rate_in_the_latency():
    rho, k, tau = 0.05, 2, 5e-3
    for err, mean, amp_expected in (
        (LaserErrors(rate_ripple=rho, ripple_harmonic=k), 0.0, rho / k),
        # (ρ/k)·sin x + ω_h(1 + ρ cos x)·τ: mean ω_h τ, amplitude √((ρ/k)² + (ω_h ρ τ)²)
        (
            LaserErrors(rate_ripple=rho, ripple_harmonic=k, latch_latency=tau),
            OMEGA_H * tau,
            math.hypot(rho / k, OMEGA_H * rho * tau),
        ),
    ):
        diff, beta, _, run = _reading_diff(err, n=10)
        for j in range(10):
            sel = run == j
            c0, amp, phi = _harmonic_fit(diff[sel], beta[sel], k)
            assert abs(c0 - mean) < RES and abs(amp - amp_expected) < RES
            fit = c0 + amp * np.sin(k * beta[sel] + phi)  # only the k-th harmonic
            assert np.all(np.abs(diff[sel] - fit) < 1.5 * RES)
    assert math.hypot(rho / k, OMEGA_H * rho * tau) - rho / k > 20 * RES  # rate effect seen


def _brute_tilt(theta, roll, pitch):
    """Encoder angle minus θ found numerically: rotate the beam, solve azimuth(β) = θ."""
    rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)],
                   [0, math.sin(roll), math.cos(roll)]])  # fmt: skip
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0],
                   [-math.sin(pitch), 0, math.cos(pitch)]])  # fmt: skip
    rot = ry @ rx

    def az(b):
        d = rot @ np.array([math.cos(b), math.sin(b), 0.0])
        return math.remainder(math.atan2(d[1], d[0]) - theta, 2 * math.pi)

    b = brentq(az, theta - 0.5, theta + 0.5, xtol=1e-14, rtol=1e-15)
    return math.remainder(b - theta, 2 * math.pi)


@settings(max_examples=60, deadline=None)
@given(
    theta=st.floats(-math.pi, math.pi),
    roll=st.floats(-0.2, 0.2),
    pitch=st.floats(-0.2, 0.2),
)
def test_tilt_closed_form_equals_brute_force_geometry(theta, roll, pitch):
    exact = _brute_tilt(theta, roll, pitch)
    assert abs(float(tilt_bearing_error(theta, roll, pitch)) - exact) < 1e-12
    # second order: roll·pitch·sin²θ + ½(roll² − pitch²)·sinθ·cosθ, third-order remainder
    s, c = math.sin(theta), math.cos(theta)
    second = roll * pitch * s * s + 0.5 * (roll**2 - pitch**2) * s * c
    # (+ the brute force's own root tolerance: brentq's xtol 1e-14 plus rtol·|θ|)
    assert abs(second - exact) < 2 * max(abs(roll), abs(pitch)) ** 3 + 1e-14 + 5e-15
    # the beam along the chassis axis is not moved (ψ is the azimuth of the chassis axis)
    assert abs(float(tilt_bearing_error(0.0, roll, pitch))) < 1e-15


def test_mounting_tilt_in_the_readings():
    roll, pitch = math.radians(3.0), math.radians(-2.0)
    err = LaserErrors(mounting_roll=roll, mounting_pitch=pitch)
    diff, beta, _, _ = _reading_diff(err, n=4, t_end=0.5)
    brute = np.array([_brute_tilt(math.remainder(b, 2 * math.pi), roll, pitch) for b in beta])
    assert np.all(np.abs(diff - brute) < 1.01 * RES)
    assert np.ptp(brute) > 20 * RES  # the test sees the effect


def test_tilt_process_is_gauss_markov_in_distance():
    sigma, corr = math.radians(1.0), 0.5
    n, v = 2200, 0.5
    gmap = ReflectorMap(("A", "B", "C"), [[50, 50], [-50, 50], [0, -60]])  # out of range
    err = LaserErrors(tilt_sigma=sigma, tilt_correlation=corr)
    speed = np.where(np.arange(n) < 2000, v, 0.0)  # 200 vehicles stand still
    s = initial_state(0.0, 0.0, 0.0, 0.0, v=speed, n=n)
    gon = Goniometer(ROBOT, gmap, n, err, np.random.default_rng(11))
    states = [gon.tilt]
    for _ in range(150):  # 3 s: 1.5 m at 0.5 m/s
        s, tr = step(ROBOT, s, speed, 0.0, return_trajectory=True)
        gon.detect(tr)
        states.append(gon.tilt)
    x = np.array(states)  # (T, N, 2)
    moving, still = x[:, :2000], x[:, 2000:]
    np.testing.assert_array_equal(still, np.broadcast_to(still[0], still.shape))
    assert abs(np.std(moving) / sigma - 1) < 0.05
    lag = round(corr / (v * ROBOT.control_period))  # steps per correlation length
    for mult, target in ((1, math.exp(-1)), (2, math.exp(-2))):
        a, b = moving[: -mult * lag].ravel(), moving[mult * lag :].ravel()
        rho = np.mean(a * b) / sigma**2  # 4,000 processes over 3 lengths: σ_ρ ≈ 0.013
        assert abs(rho - target) < 0.04


def test_new_sources_do_not_shift_the_other_draws():
    gmap = default_lab_map()
    base_err = LaserErrors(bearing_jitter=1e-4, miss_probability=0.1, spurious_rate=3.0)
    on_err = replace(base_err, encoder_eccentricity=1e-3, rate_ripple=0.01, tilt_sigma=0.01,
                     mounting_roll=0.01, latch_latency=1e-4, latch_jitter=1e-5)  # fmt: skip
    out = []
    for err in (base_err, on_err):
        rng = np.random.default_rng(7)
        s = initial_state(9.0, 6.0, 0.0, 0.2, v=0.8, n=5)
        gon = Goniometer(ROBOT, gmap, 5, err, rng)
        parts = []
        for _ in range(25):
            s, tr = step(ROBOT, s, 0.8, 0.0, return_trajectory=True)
            parts.append(gon.detect(tr))
        out.append((Detections.concat(parts), rng.random()))
    (a, ra), (b, rb) = out
    assert ra == rb  # the goniometer's own generator drew the same numbers
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.reflector, b.reflector)
    assert np.any(a.count != b.count)


def test_bad_head_errors_refused():
    for kw, name in (
        ({"ripple_harmonic": 0}, "ripple_harmonic"),
        ({"ripple_harmonic": 1.5}, "ripple_harmonic"),
        ({"rate_ripple": 0.6}, "rate_ripple"),
        ({"tilt_correlation": 0.0}, "tilt_correlation"),
        ({"latch_latency": -1e-4}, "latch_latency"),
        ({"beam_divergence": -1e-3}, "beam_divergence"),
    ):
        with pytest.raises(TricycleInputError, match=name):
            LaserErrors(**kw)


def test_head_height_lever_arm_first_order():
    # standing vehicles keep their floor tilt: the readings with and without the head height
    # differ by the bearing change of the head centre moved by (h·sin p, −h·sin r)
    sigma, height, n = math.radians(1.0), 2.0, 12
    gmap = default_lab_map()
    rng = np.random.default_rng(5)
    phase, psi = rng.uniform(0.0, 2 * math.pi, n), rng.uniform(-math.pi, math.pi, n)
    base_err = LaserErrors(tilt_sigma=sigma, tilt_correlation=3.0)
    out = []
    for err in (base_err, replace(base_err, head_height=height)):
        out.append(_run(ROBOT, gmap, 9.0, 6.0, psi, 0.0, 0.0, 0.5, n=n, errors=err, seed=4,
                        head_phase=phase))  # fmt: skip
    (base, gon), (on, _) = out
    np.testing.assert_array_equal(on.t, base.t)
    diff = np.mod(on.bearing - base.bearing + math.pi, 2 * math.pi) - math.pi
    roll, pitch = gon.tilt[base.run, 0], gon.tilt[base.run, 1]
    theta = phase[base.run] + OMEGA_H * base.t  # the beam angle at the crossing
    p = np.column_stack([9.0 + 0.8 * np.cos(psi), 6.0 + 0.8 * np.sin(psi)])[base.run]
    d = np.linalg.norm(gmap.xy[base.reflector] - p, axis=1)
    first = height * (pitch * np.sin(theta) + roll * np.cos(theta)) / d
    second = (height * (np.abs(roll) + np.abs(pitch)) / d) ** 2
    assert np.all(np.abs(diff - first) < 1.01 * RES + second)
    assert np.ptp(first) > 50 * RES  # the test sees the effect


def test_head_height_without_floor_tilt_changes_nothing():
    diff, _, _, _ = _reading_diff(LaserErrors(mounting_roll=0.02, head_height=2.0), n=4,
                                  base_errors=LaserErrors(mounting_roll=0.02))  # fmt: skip
    np.testing.assert_array_equal(diff, 0.0)
