"""Tests of validation.closed_loop: linear prediction vs the nonlinear loop, reverse docking,
instability detection, localizer in the loop.

Independent references: the poles requested from ``design`` (fitted back from the simulated
ε(t) of the nonlinear, sampled, saturating plant), closed forms of the initial condition, and
the plant's own ground truth.
"""

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from tricycle_workbench.design.gains import tune
from tricycle_workbench.plant.error_model import ideal_error_model, load_error_model
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.validation import closed_loop as CL
from tricycle_workbench.validation.scenarios import build_paths, named_scenario, scenario_from_dict

ROBOT = default_robot()
# an ideal actuator for the linear-prediction tests: no servo lag, no acceleration limit
IDEAL = dataclasses.replace(ROBOT, steer_lag=0.0, accel_max=None)
SPEEDS = np.round(np.arange(0.1, 1.51, 0.1), 10)


def _line_scenario(speed, offset, reverse=False, mode="cruise", length=8.0, heading_deg=0.0):
    return scenario_from_dict(
        {
            "schema": "tricycle-scenario/1",
            "name": "line",
            "errors": "none",
            "initial": {"lateral_offset_m": offset, "steer": 0.0},
            "legs": [
                {
                    "name": "l",
                    "mode": mode,
                    "path": {
                        "start_m": [5.0, 6.0],
                        "heading_deg": heading_deg,
                        "reverse": reverse,
                        "segments": [{"type": "line", "length_m": length}],
                    },
                    "speed": {"speed_mps": speed},
                }
            ],
        },
        "line.json",
    )


def _exact(**kw):
    return CL.SimulationOptions(pose_feedback="exact", **kw)


def _fit_damped(t, y, sigma0, omega0):
    """Fit y = A e^{-σ t} cos(ω t + φ) (least squares, starting 25 % off the guess)."""

    def resid(p):
        a, sig, om, ph = p
        return a * np.exp(-sig * t) * np.cos(om * t + ph) - y

    p0 = [y[0], 1.25 * sigma0, 0.75 * omega0, 0.0]
    sol = least_squares(resid, p0, x_scale="jac")
    return sol.x[1], abs(sol.x[2]), sol


@pytest.mark.parametrize(("speed", "sigma", "omega"), [(0.5, 0.8, 0.6), (1.0, 1.2, 0.9)])
def test_simple_law_small_offset_poles_match_design(speed, sigma, omega):
    poles = [complex(-sigma, omega), complex(-sigma, -omega)]
    table = tune("cruise", "simple", "20", poles, SPEEDS, IDEAL)
    sc = _line_scenario(speed, 0.005, length=12.0)
    res = CL.simulate(
        sc, IDEAL, {"cruise": table}, n=1, errors=ideal_error_model(), options=_exact()
    )
    tr = res.truth(0)
    sel = tr.active[0]
    t = res.t[sel] - res.t[sel][0]
    eps = tr.eps[0, sel]
    keep = t <= 6.0
    sig, om, sol = _fit_damped(t[keep], eps[keep], sigma, omega)
    assert np.max(np.abs(sol.fun)) < 0.03 * 0.005  # the linear model explains ε(t)
    # sampled at T = 20 ms with ZOH: within 3 % of the continuous design
    assert sig == pytest.approx(sigma, rel=0.03)
    assert om == pytest.approx(omega, rel=0.03)


def test_general_law_reverse_O_small_offset_poles_match_design():
    # manoeuvre, guide O, reversing at 0.3 m/s: law (11), real pole fast, pair slow
    lam, sigma, omega = 2.5, 0.5, 0.4
    poles = [complex(-lam, 0), complex(-sigma, omega), complex(-sigma, -omega)]
    speeds = np.round(np.r_[-np.arange(0.5, 0.09, -0.1), np.arange(0.1, 0.51, 0.1)], 10)
    table = tune("manoeuvre", "general", "11", poles, speeds, IDEAL)
    sc = _line_scenario(0.3, 0.004, reverse=True, mode="manoeuvre", length=5.0, heading_deg=180.0)
    res = CL.simulate(
        sc, IDEAL, {"manoeuvre": table}, n=1, errors=ideal_error_model(), options=_exact()
    )
    tr = res.truth(0)
    sel = tr.active[0]
    t = res.t[sel] - res.t[sel][0]
    eps = tr.eps[0, sel]
    keep = (t > 2.0) & (t < 14.0)  # after the fast real mode (e^{-2.5·2} < 1 %)
    sig, om, sol = _fit_damped(t[keep] - 2.0, eps[keep], sigma, omega)
    assert np.max(np.abs(sol.fun)) < 0.05 * np.max(np.abs(eps[keep]))
    assert sig == pytest.approx(sigma, rel=0.05)
    assert om == pytest.approx(omega, rel=0.05)


def test_initial_pose_places_guided_point_at_the_offset():
    sc = named_scenario("paper-track")
    (path,) = build_paths(sc, ROBOT)
    x, y, psi, gamma = CL.initial_poses(sc, path, ROBOT, 1)
    # C at (8, 4 + 0.11): the path starts at (8, 4) heading +x, left = +y
    assert x[0] + ROBOT.wheelbase * math.cos(psi[0]) == pytest.approx(8.0, abs=1e-12)
    assert y[0] + ROBOT.wheelbase * math.sin(psi[0]) == pytest.approx(4.11, abs=1e-12)
    # steering at the arc's reference: sin γ = L / R; chassis turned back by γ (ξ_r = 0)
    assert math.sin(gamma[0]) == pytest.approx(ROBOT.wheelbase / 1.24)
    assert psi[0] + gamma[0] == pytest.approx(0.0, abs=1e-12)


def _manoeuvre_table():
    poles = [complex(-1.5, 0), complex(-0.8, 0.5), complex(-0.8, -0.5)]
    speeds = np.round(np.r_[-np.arange(0.5, 0.09, -0.1), np.arange(0.1, 0.51, 0.1)], 10)
    return tune("manoeuvre", "general", "11", poles, speeds, ROBOT)


def test_reverse_docking_converges_with_exact_feedback():
    sc = named_scenario("reverse-docking")
    res = CL.simulate(
        sc,
        ROBOT,
        {"manoeuvre": _manoeuvre_table()},
        n=3,
        rng=np.random.default_rng(1),
        errors=load_error_model("default"),
        options=_exact(randomise=True),
    )
    runs, _ = res.metrics()
    for r in runs:
        assert r["stable"] and not r["diverged"] and not r["timed_out"]
        assert r["final_lateral_error_m"] < 0.01
        assert r["final_heading_error_deg"] < 1.0
    # the run really reversed: O's true path ends near the bay (14, 1.5), moving -y
    assert np.all(np.abs(res.y[:, -1] - 1.5) < 0.05)
    assert np.all(res.v[:, res.leg[0] == 0] <= 1e-12)


def test_unstable_table_is_detected_not_crashing():
    good = tune("cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], SPEEDS, ROBOT)
    # flip the sign of b: (23) s^2 + b s + a v has roots in the right half plane
    bad = dataclasses.replace(good, b=-good.b)
    sc = named_scenario("paper-track")
    res = CL.simulate(sc, ROBOT, {"cruise": bad}, n=1, errors=ideal_error_model(), options=_exact())
    runs, _ = res.metrics()
    r = runs[0]
    assert r["stable"] is False
    assert r["diverged"] or r["timed_out"]
    for k, v in r.items():
        assert v is None or isinstance(v, bool) or math.isfinite(v), k


def test_runs_are_vectorised_and_common_random_numbers_reproduce():
    table = tune("cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], SPEEDS, ROBOT)
    sc = named_scenario("paper-track")
    a = CL.simulate(
        sc, ROBOT, {"cruise": table}, n=2, rng=CL.run_rng(7, 0), options=_exact(randomise=True)
    )
    b = CL.simulate(
        sc, ROBOT, {"cruise": table}, n=2, rng=CL.run_rng(7, 0), options=_exact(randomise=True)
    )
    np.testing.assert_array_equal(a.x, b.x)
    assert not np.allclose(a.x[0], a.x[1])  # two different randomised runs


def test_error_budget_floor_single_sources_and_all():
    from tricycle_workbench.validation.budget import _only, budget, sources_of

    model = load_error_model("default")
    assert sources_of(model) == [
        "quantisation",
        "survey",
        "bearing_jitter",
        "traction_scale",
        "traction_noise",
        "steer_bias",
        "steer_noise",
    ]  # fmt: skip  (SPEC §9's list)
    only, robot = _only(model, ROBOT, "survey")
    assert only.laser.survey_sigma == 0.001 and only.laser.bearing_jitter == 0.0
    assert only.odometry == ideal_error_model().odometry and robot.encoder_counts == 2**31
    sc = _line_scenario(0.5, 0.02, length=1.0)
    table = tune("cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], SPEEDS, ROBOT)
    res = budget(sc, ROBOT, {"cruise": table}, model, runs=1, seed=3)
    rows = {r["source"]: r for r in res["rows"]}
    assert [r["source"] for r in res["rows"]][::8] == ["none", "all"] and len(rows) == 9
    # with every source off the localizer is exact to below a millimetre (what is left is
    # the odometry sample held over each 20 ms period)
    assert rows["none"]["localizer_max_lateral_error_m"] < 1e-3
    assert rows["none"]["contribution_rms_m"] == 0.0 and rows["all"]["contribution_rms_m"] > 0
    # the 'all' row is the scenario's model itself: same seeds, same numbers as a direct run
    direct = CL.simulate(sc, ROBOT, {"cruise": table}, n=1, rng=CL.run_rng(3, 0), errors=model)
    per, _ = direct.metrics()
    med = float(np.median([p["rms_lateral_error_after_transient_m"] for p in per]))
    assert rows["all"]["rms_lateral_error_after_transient_m"] == pytest.approx(med, rel=1e-12)
    assert (
        rows["all"]["localizer_max_lateral_error_m"] > rows["none"]["localizer_max_lateral_error_m"]
    )


def test_reverse_docking_converges_with_the_localizer_in_the_loop():
    from tricycle_workbench.validation import campaign

    inputs = campaign.load_inputs(campaign.CampaignSpec(scenario="reverse-docking"))
    res = CL.simulate(
        inputs["scenario"],
        inputs["robot"],
        inputs["gains"],
        n=2,
        rng=CL.run_rng(11, 0),
        errors=inputs["errors"],
        options=CL.SimulationOptions(randomise=True),
    )
    runs, _ = res.metrics()
    assert res.n_detections > 100 * 2  # the goniometer really fed the localizer
    for r in runs:
        assert r["stable"] and not r["failsafe_stop"]
        assert r["final_lateral_error_m"] < 0.01 and r["final_heading_error_deg"] < 1.0
        assert 0.0 < r["localizer_max_lateral_error_m"] < 0.023  # the paper's bound
    # the truth, independently: O ends at the bay (14, 1.5) with the chassis pointing north
    assert np.all(np.hypot(res.x[:, -1] - 14.0, res.y[:, -1] - 1.5) < 0.02)
    assert np.all(np.abs(np.degrees(res.psi[:, -1]) - 90.0) < 1.0)


def test_failsafe_stops_the_vehicle_when_localization_is_lost():
    from tricycle_workbench.plant.maps import ReflectorMap

    # every reflector beyond the laser's 30 m range: no fix ever, dead reckoning only
    far = ReflectorMap(("A", "B", "C"), np.array([[60.0, 0.0], [-40.0, 45.0], [-40.0, -45.0]]))
    table = tune("cruise", "simple", "20", [complex(-0.8, 0.6), complex(-0.8, -0.6)], SPEEDS, ROBOT)
    sc = _line_scenario(0.5, 0.0, length=3.0)
    res = CL.simulate(
        sc, ROBOT, {"cruise": table}, n=1, reflector_map=far, errors=ideal_error_model()
    )
    runs, _ = res.metrics()
    assert res.n_detections == 0
    assert runs[0]["failsafe_stop"] and not runs[0]["stable"]
    # the truth: the vehicle stopped after ~0.5 m of travel (plus braking), well short of 3 m
    travelled = np.hypot(res.x[0, -1] - res.x[0, 0], res.y[0, -1] - res.y[0, 0])
    assert 0.5 <= travelled < 0.5 + 0.5**2 / (2 * ROBOT.accel_max) + 0.05
    assert abs(res.v[0, -1]) < 1e-9
