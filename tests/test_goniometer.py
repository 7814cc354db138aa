import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.plant.goniometer import Detections, Goniometer, LaserErrors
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
