"""Tests of design.optimize and ``tricycle tune --optimize`` (issue #13): the optimum against
an independent brute-force grid over (λ, σ, ω), each constraint becoming active (and named),
the infeasibility exit, and the optimised table passing ``tricycle check``."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tricycle_workbench.design.check import Thresholds, check_table
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.design.optimize import OptimizeSpec, _table, optimize_entries
from tricycle_workbench.design.response import ResponseThresholds, predict
from tricycle_workbench.design.robustness import LoopModel
from tricycle_workbench.plant.robot import Robot, default_robot
from tricycle_workbench.validation.cli import main

TRUCK = Robot(
    wheelbase=1.6,
    laser_offset=1.2,
    steer_max=math.radians(70.0),
    steer_rate_max=math.radians(45.0),
)
SPEC = OptimizeSpec(initial_offset=0.2, rate_headroom=0.8, max_overshoot=0.05)


def _grid_best(v, spec, robot, n=16):
    """Independent brute force: every (λ, σ, ω) of a grid, gains by coefficient matching of
    the cubic (s + λ)(s² + 2σ s + σ² + ω²), evaluated exactly as check does; best feasible J."""
    L, tau, T = robot.wheelbase, robot.steer_lag, robot.control_period
    lam = np.geomspace(0.02, 3.0, n)
    sig = np.geomspace(0.05, 3.0, n)
    om = np.concatenate([[0.0], np.geomspace(0.02, 3.0, n - 1)])
    G = np.stack(np.meshgrid(lam, sig, om, indexing="ij"), -1).reshape(-1, 3)
    l, s, w = G.T
    q = s * s + w * w
    p2, p1, p0 = l + 2 * s, 2 * s * l + q, l * q
    a, b, c = p0 * L / v**2, p1 * L / v, p2
    best = np.inf
    model = LoopModel("12", L, tau, T, "time", L)
    for k in range(0, a.size, 700):
        sl = slice(k, k + 700)
        vv = np.full(a[sl].shape, v)
        pr = predict(
            "12", a[sl], b[sl], c[sl], vv, L, steer_lag=tau,
            initial_offset=spec.initial_offset, period=T, steps=3000,
        )  # fmt: skip
        ok = pr["peak_rate_cmd"] <= spec.rate_headroom * robot.steer_rate_max
        ok &= pr["peak_steer"] <= robot.steer_max
        if spec.max_overshoot is not None:
            ok &= pr["overshoot"] <= spec.max_overshoot
        zeta = np.full(vv.shape, np.inf)
        for lp in L * np.array([1 - spec.wheelbase_tolerance, 1.0, 1 + spec.wheelbase_tolerance]):
            m = model.metrics(a[sl], b[sl], c[sl], vv, lp, which={"poles", "discrete"})
            zeta = np.minimum(zeta, np.minimum(m["zeta"], m["zeta_d"]))
        ok &= zeta >= spec.min_damping
        dm = model.metrics(a[sl], b[sl], c[sl], vv, which={"margins"})["delay_margin_pose"]
        ok &= dm >= spec.delay
        if np.any(ok):
            best = min(best, float(np.min(pr["error_distance"][ok])))
    return best


@pytest.fixture(scope="module")
def optimum():
    spec = dataclasses.replace(SPEC, schedule_margin=0.0)
    speeds = [0.3, 0.8, 1.2]
    return spec, speeds, optimize_entries("12", spec, TRUCK, speeds)


def test_optimum_no_worse_than_brute_force_grid(optimum):
    spec, speeds, results = optimum
    for v, r in zip(speeds, results, strict=True):
        grid = _grid_best(v, spec, TRUCK)
        assert np.isfinite(grid)
        assert r.cost <= 1.01 * grid, (v, r.cost, grid)


def test_optimum_meets_every_constraint_as_check_does(optimum):
    spec, _, results = optimum
    table = _table("cruise", "general", "12", spec, TRUCK, results)
    # the entries alone (the schedule between 3 far-apart entries is the CLI's business)
    rep = check_table(
        table,
        TRUCK,
        Thresholds(),
        response=ResponseThresholds(0.2, max_overshoot=0.05, rate_headroom=0.8),
    )
    assert not [r for r in rep.failures if r.where.startswith("entry")], rep.to_text(False)
    for r in results:
        assert "rate" in r.active  # from 0.2 m the rate limit binds at every speed
        assert r.metrics["rate"] <= 1.0 and r.metrics["overshoot"] <= 0.05


@pytest.mark.parametrize(
    ("name", "change", "v"),
    [
        ("overshoot", {}, 0.3),
        ("steer", {"robot": {"steer_max": math.radians(6.0)}, "rate_headroom": 5.0}, 0.4),
        ("damping", {"min_damping": 0.75}, 1.2),
        ("settling", {"max_settling_distance": 2.7}, 1.2),
        ("delay", {"delay": 0.65}, 1.2),
    ],
)
def test_each_constraint_becomes_active(name, change, v):
    change = dict(change)
    robot = dataclasses.replace(TRUCK, **change.pop("robot", {}))
    spec = dataclasses.replace(SPEC, **change)
    (r,) = optimize_entries("12", spec, robot, [v])
    assert name in r.active, (name, r.active, r.metrics)
    ev = r.metrics
    if name == "steer":
        assert ev["steer"] <= 1.0
    if name == "damping":
        assert 0.75 <= ev["zeta"] < 0.76
    if name == "settling":
        assert ev["settling"] <= 2.7
    if name == "delay":
        assert ev["delay"] >= 0.65


def test_infeasible_exit_names_constraint_and_best(tmp_path, capsys):
    robot = tmp_path / "slow.json"
    robot.write_text(
        json.dumps(
            {
                "schema": "tricycle-robot/1",
                "wheelbase_m": 1.6,
                "laser_offset_m": 1.2,
                "steer_max_deg": 70.0,
                "steer_rate_max_dps": 2.0,
            }
        )
    )
    code = main(
        [
            "tune", "--optimize", "--mode", "cruise", "--robot", str(robot), "--speeds", "0.6",
            "--initial-offset", "0.2", "--max-settling-distance", "3", "-o",
            str(tmp_path / "t.json"),
        ]
    )  # fmt: skip
    _, err = capsys.readouterr()
    assert code == 1
    assert "--max-settling-distance" in err and "shortest settling distance" in err
    best = float(err.split("about ")[1].split(" m")[0])
    assert best > 3.0
    assert not (tmp_path / "t.json").exists()


def test_cli_optimize_table_passes_check(tmp_path, capsys):
    robot = tmp_path / "truck.json"
    robot.write_text(
        json.dumps(
            {
                "schema": "tricycle-robot/1",
                "wheelbase_m": 1.6,
                "laser_offset_m": 1.2,
                "steer_max_deg": 70.0,
                "steer_rate_max_dps": 45.0,
            }
        )
    )
    out_path = tmp_path / "m.json"
    code = main(
        [
            "tune", "--optimize", "--mode", "manoeuvre", "--law", "general", "--robot",
            str(robot), "--speeds=-0.4:-0.1:0.1", "--initial-offset", "0.2",
            "--rate-headroom", "0.8", "--max-overshoot", "0.05", "-o", str(out_path),
        ]
    )  # fmt: skip
    out, _ = capsys.readouterr()
    assert code == 0, out
    assert "# check with the same thresholds: PASS" in out
    t = load_gain_table(out_path)
    assert t.design["optimize"]["rate_headroom"] == 0.8 and t.predicted is not None
    code = main(
        [
            "check", str(out_path), "--robot", str(robot), "--initial-offset", "0.2",
            "--rate-headroom", "0.8", "--max-overshoot", "0.05", "--failures-only",
        ]
    )  # fmt: skip
    out, _ = capsys.readouterr()
    assert code == 0, out


OPTIMISED = sorted(
    (Path(__file__).resolve().parents[1] / "validation" / "data").glob("gains_*_optimised.json")
)


@pytest.mark.parametrize("path", OPTIMISED, ids=lambda p: p.name)
def test_committed_optimised_table_passes_check_and_regenerates(path):
    """Each committed optimised table passes the default gate and the response criteria of its
    own record, records the default robot's limits, and two inner entries re-optimised from
    that record land on the same J (within 1 %)."""
    robot = default_robot()
    table = load_gain_table(path)
    rec = table.design["optimize"]
    assert rec["steer_rate_max_rad_s"] == robot.steer_rate_max
    assert rec["steer_max_rad"] == robot.steer_max
    spec = OptimizeSpec.from_record(rec)
    resp = ResponseThresholds(
        spec.initial_offset,
        max_overshoot=spec.max_overshoot,
        rate_headroom=spec.rate_headroom,
        max_settling_distance=spec.max_settling_distance,
    )
    assert check_table(table, robot, Thresholds()).passed
    assert check_table(table, robot, Thresholds(), response=resp).passed
    speeds = [float(table.speeds[1]), float(table.speeds[-2])]  # the ends may be re-damped
    results = optimize_entries(table.variant, spec, robot, speeds)
    stored = {
        float(v): predict(
            table.variant, a, b, c, v, table.wheelbase, steer_lag=robot.steer_lag,
            initial_offset=spec.initial_offset,
        )["error_distance"][0]
        for v, a, b, c in zip(table.speeds, table.a, table.b, table.c, strict=True)
    }  # fmt: skip
    for r in results:
        assert abs(r.cost - stored[r.speed]) <= 0.01 * stored[r.speed], (r.speed, r.cost)
