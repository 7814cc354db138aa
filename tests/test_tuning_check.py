"""validation.tuning_check: optimised tables of the 1.6 m truck verified on the nonlinear loop.

Issue 13, item 3(b): from a 0.2 m offset on a straight of more than three predicted settling
distances followed by a 90° turn on a 3 m radius, the optimised cruise table (guide C, 1.2 m/s)
and the optimised manoeuvre table (guide O, reversing at 0.4 m/s) command the steering rate at
its limit for ≤ 2 % of the run, and the error distance J measured on the first straight on the
nonlinear loop with the localizer in the loop is within 15 % of the linear prediction of
``design.response``. The measurements themselves are checked against closed forms.
"""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.core.errors import TricycleInputError
from tricycle_workbench.design.gains import load_gain_table, tune
from tricycle_workbench.plant.robot import load_robot
from tricycle_workbench.validation.scenarios import load_scenario
from tricycle_workbench.validation.tuning_check import (
    error_distance,
    saturated_fraction,
    verify_table,
)

DATA = Path(__file__).parent / "data" / "truck16"


def _load(name):
    sc = load_scenario(DATA / name)
    mode = sc.legs[0].mode
    return sc, load_robot(sc.robot), {mode: load_gain_table(sc.gains[mode])}


@settings(max_examples=30, deadline=None)
@given(
    tau=st.floats(0.2, 5.0),
    v=st.floats(-1.5, 1.5).filter(lambda x: abs(x) > 0.05),
    dt=st.sampled_from([0.005, 0.02, 0.05]),
    e0=st.floats(-0.5, 0.5).filter(lambda x: abs(x) > 0.01),
)
def test_error_distance_of_an_exponential_is_its_geometric_sum(tau, v, dt, e0):
    t = np.arange(int(40 * tau / dt)) * dt
    eps = e0 * np.exp(-t / tau)
    got = error_distance(eps[None], np.full((1, t.size), v), np.ones((1, t.size), bool), dt, e0)
    q = math.exp(-dt / tau)
    exact_sum = abs(v) * dt * (1 - q**t.size) / (1 - q)
    assert got[0] == pytest.approx(exact_sum, rel=1e-9)
    # and the rectangle rule is the integral |v| tau within one sample
    assert abs(got[0] - abs(v) * tau) <= abs(v) * dt


def test_error_distance_counts_only_the_masked_samples():
    eps = np.array([[0.2, np.nan, -0.1, 0.05], [0.1, 0.1, 0.1, 0.1]])
    v = np.array([[1.0, 1.0, 2.0, 1.0], [0.5, 0.5, 0.5, 0.5]])
    mask = np.array([[True, False, True, False], [True, True, False, False]])
    got = error_distance(eps, v, mask, 0.1, -0.2)
    assert got == pytest.approx([(0.2 * 1.0 + 0.1 * 2.0) * 0.1 / 0.2, 2 * 0.1 * 0.5 * 0.1 / 0.2])


def test_saturated_fraction_is_the_share_of_active_samples_at_the_limit():
    rng = np.random.default_rng(3)
    limited = rng.random((3, 500)) < 0.1
    active = rng.random((3, 500)) < 0.8
    active[2] = False
    got = saturated_fraction(limited, active)
    for i in range(2):
        brute = sum(1 for k in range(500) if active[i, k] and limited[i, k]) / active[i].sum()
        assert got[i] == pytest.approx(brute)
    assert math.isnan(got[2])


@pytest.mark.parametrize(
    ("name", "speed"),
    [("truck16-straight-arc.json", 1.2), ("truck16-reverse-straight-arc.json", -0.4)],
)
def test_optimised_table_meets_its_prediction_on_the_nonlinear_loop(name, speed):
    sc, robot, gains = _load(name)
    got = verify_table(sc, robot, gains, runs=1, seed=0)
    assert got.speed == speed
    assert got.completed.all()
    # the first straight is long enough for the transient to be over
    assert got.straight_length >= 3 * got.predicted["settling_distance"]
    assert np.all(got.saturated_fraction <= 0.02)
    assert np.all(np.abs(got.error_distance / got.predicted["error_distance"] - 1) <= 0.15)
    assert got.passed().all()


def test_a_table_too_fast_for_the_steering_rate_is_caught():
    sc, robot, _ = _load("truck16-straight-arc.json")
    # poles three times the optimised entry's at 1.2 m/s: the linear loop asks for about ten
    # times the 45°/s limit; on the truck the rate saturates and the run breaks away
    fast = tune("cruise", "general", None, [-2.1, -3.8 + 4.8j, -3.8 - 4.8j], [0.6, 1.2], robot)
    got = verify_table(sc, robot, {"cruise": fast}, runs=1, seed=0)
    assert got.predicted["peak_rate_cmd"] > 5 * robot.steer_rate_max
    assert np.all(got.saturated_fraction > 0.02)
    assert not got.passed().any()


def test_scenarios_the_prediction_does_not_describe_are_refused():
    sc, robot, gains = _load("truck16-straight-arc.json")
    leg = sc.legs[0]
    short = replace(leg, path=replace(leg.path, segments=(("line", 4.0), *leg.path.segments[1:])))
    with pytest.raises(TricycleInputError, match="settling distances"):
        verify_table(replace(sc, legs=(short,)), robot, gains)
    turned = replace(sc, initial=replace(sc.initial, heading_error=math.radians(2)))
    with pytest.raises(TricycleInputError, match="heading_error_deg"):
        verify_table(turned, robot, gains)
    arc_first = replace(leg, path=replace(leg.path, segments=leg.path.segments[1:]))
    with pytest.raises(TricycleInputError, match="'line'"):
        verify_table(replace(sc, legs=(arc_first,)), robot, gains)
