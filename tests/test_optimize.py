"""Tests of design.optimize and ``tricycle tune --optimize`` (issue #13): the optimum against
an independent brute-force grid over (λ, σ, ω), each constraint becoming active (and named),
the infeasibility exit, and the optimised table passing ``tricycle check``."""

import dataclasses
import json
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tricycle_workbench.design.check import Thresholds, check_table
from tricycle_workbench.design.gains import load_gain_table
from tricycle_workbench.design.optimize import (
    OptimizeSpec,
    _noise_params,
    _noise_std_expr,
    _table,
    optimize_entries,
)
from tricycle_workbench.design.response import (
    PoseNoise,
    ResponseThresholds,
    closed_loop_matrices,
    noise_std,
    predict,
)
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
    L = robot.wheelbase
    lam = np.geomspace(0.02, 3.0, n)
    sig = np.geomspace(0.05, 3.0, n)
    om = np.concatenate([[0.0], np.geomspace(0.02, 3.0, n - 1)])
    G = np.stack(np.meshgrid(lam, sig, om, indexing="ij"), -1).reshape(-1, 3)
    l, s, w = G.T
    q = s * s + w * w
    p2, p1, p0 = l + 2 * s, 2 * s * l + q, l * q
    return _best_feasible("12", p0 * L / v**2, p1 * L / v, p2, v, spec, robot)


def _best_feasible(variant, a, b, c, v, spec, robot):
    """The best J of the gains (a, b, c) (c None: simple law) that meet every constraint as
    check evaluates it (exact response, damping under the wheelbase tolerance and sampled,
    pose-only delay margin)."""
    L, tau, T = robot.wheelbase, robot.steer_lag, robot.control_period
    best = np.inf
    model = LoopModel(variant, L, tau, T, "time", L)
    for k in range(0, a.size, 700):
        sl = slice(k, k + 700)
        cs = None if c is None else c[sl]
        vv = np.full(a[sl].shape, v)
        pr = predict(
            variant, a[sl], b[sl], cs, vv, L, steer_lag=tau,
            initial_offset=spec.initial_offset, period=T, steps=3000,
        )  # fmt: skip
        ok = pr["peak_rate_cmd"] <= spec.rate_headroom * robot.steer_rate_max
        ok &= pr["peak_steer"] <= robot.steer_max
        if spec.max_overshoot is not None:
            ok &= pr["overshoot"] <= spec.max_overshoot
        zeta = np.full(vv.shape, np.inf)
        for lp in L * np.array([1 - spec.wheelbase_tolerance, 1.0, 1 + spec.wheelbase_tolerance]):
            m = model.metrics(a[sl], b[sl], cs, vv, lp, which={"poles", "discrete"})
            zeta = np.minimum(zeta, np.minimum(m["zeta"], m["zeta_d"]))
        ok &= zeta >= spec.min_damping
        dm = model.metrics(a[sl], b[sl], cs, vv, which={"margins"})["delay_margin_pose"]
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


def test_optimum_is_mirror_symmetric_in_the_sign_of_e0():
    """The loop is linear: from −e0 the response is the mirror image of that from e0, so the
    optimum (gains, J, active set) is the same; the overshoot is then a bound on the other side
    of ε_G (the positive part instead of the negative one)."""
    (pos,) = optimize_entries("12", SPEC, TRUCK, [0.3])
    (neg,) = optimize_entries("12", dataclasses.replace(SPEC, initial_offset=-0.2), TRUCK, [0.3])
    assert "overshoot" in pos.active and pos.active == neg.active
    for key in ("a", "b", "c", "cost"):
        assert getattr(neg, key) == pytest.approx(getattr(pos, key), rel=1e-6), key
    assert neg.metrics["overshoot"] <= 0.05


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


@pytest.mark.parametrize("e0", [0.2, -0.2])
def test_a_loose_bound_is_not_reported_active(e0):
    # overshoot allowed up to 50 %: the optimum's overshoot stays far below, so its bound (the
    # upper bound of one part of ε_G, whose lower bound 0 binds wherever ε_G has the other
    # sign) must not be named; the rate limit binds (the initial command is a |e0|)
    spec = dataclasses.replace(SPEC, initial_offset=e0, max_overshoot=0.5)
    (r,) = optimize_entries("12", spec, TRUCK, [1.2])
    assert r.metrics["overshoot"] < 0.5 * 0.5
    assert "overshoot" not in r.active and "rate" in r.active, r.active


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


# ---------------------------------------------------------------------------------------------
# the noise weight
# ---------------------------------------------------------------------------------------------
NOISE = PoseNoise(0.02, 0.01, 0.5)


@pytest.mark.parametrize("variant", ["11", "12"])
@pytest.mark.parametrize("noise", [PoseNoise(0.02, 0.01, 0.0), NOISE], ids=["white", "markov"])
@pytest.mark.parametrize("lag", [0.0, 0.05])
def test_nlp_noise_std_expression_equals_lyapunov_of_response(variant, noise, lag):
    """The NLP's std (a CasADi expression of the gains) against scipy's discrete Lyapunov
    solution in response.noise_std, at designs far apart, to 1e-6 relative."""
    robot = dataclasses.replace(TRUCK, steer_lag=lag)
    L = robot.wheelbase
    ell = L if variant == "12" else 0.0
    nx = 4 if lag > 0 else 3
    K = ca.SX.sym("K", 3)
    pn = ca.SX.sym("pn", nx * nx + nx + 4)
    f = ca.Function("s", [K, pn], [_noise_std_expr(K, ell, pn, nx, noise.correlation_time > 0)])
    rng = np.random.default_rng(7)
    for v in (0.2, 0.9):
        for _ in range(3):
            lam, sig, om = rng.uniform(0.2, 1.5, 3)
            q = sig * sig + om * om
            p2, p1, p0 = lam + 2 * sig, 2 * sig * lam + q, lam * q
            a, b, c = p0 * L / v**2, p1 * L / v, p2
            ref = noise_std(
                variant, a, b, c, v, L, noise, steer_lag=lag, period=robot.control_period
            )[0][0]
            got = float(f([a, b, c], _noise_params(robot, v, noise, 1.0)))
            assert np.isfinite(ref) and ref > 0
            assert abs(got - ref) <= 1e-6 * ref, (v, a, b, c, got, ref)


def _noise_bandwidth(r, robot):
    """−3 dB bandwidth [rad/s] of the continuous loop from a measured-ε noise to the true ε_G
    (|G(0)| = 1: a constant measurement error moves the truck by as much), on a frequency grid."""
    Acl, _, B, K = closed_loop_matrices(
        "12", r.a, r.b, r.c, r.speed, robot.wheelbase, robot.steer_lag
    )
    n = Acl.shape[-1]
    ce = np.zeros(n)
    ce[0], ce[1] = 1.0, robot.wheelbase
    w = np.geomspace(1e-3, 1e2, 4000)
    M = 1j * w[:, None, None] * np.eye(n) - Acl[0]
    g = np.abs(np.linalg.solve(M, np.broadcast_to(-B * K[0, 0], (w.size, n, 1)))[..., 0] @ ce)
    assert abs(g[0] - 1.0) < 1e-3
    return float(w[np.argmax(g < 1 / math.sqrt(2))])


def test_noise_weight_trades_bandwidth_for_std(optimum):
    """With w > 0 every entry's noise bandwidth and std fall and J rises against the w = 0
    optimum; the reported std is response.noise_std of the returned gains (to 1e-6), and the
    cost is J + w std / |e0|."""
    spec0, speeds, results0 = optimum
    spec = dataclasses.replace(spec0, noise=NOISE, noise_weight=50.0)
    results = optimize_entries("12", spec, TRUCK, speeds)
    T, L = TRUCK.control_period, TRUCK.wheelbase
    for r0, r in zip(results0, results, strict=True):
        std0, std = (
            noise_std("12", x.a, x.b, x.c, x.speed, L, NOISE, steer_lag=TRUCK.steer_lag, period=T)[
                0
            ][0]
            for x in (r0, r)
        )
        assert abs(r.metrics["noise_std_nlp"] - std) <= 1e-6 * std
        assert abs(r.metrics["pred"]["std_eps"] - std) <= 1e-9 * std
        J0, J = r0.metrics["error_distance"], r.metrics["error_distance"]
        assert r.cost == pytest.approx(J + 50.0 * std / 0.2, rel=1e-12)
        assert std < 0.95 * std0 and J > J0, (r.speed, std0, std, J0, J)
        assert _noise_bandwidth(r, TRUCK) < _noise_bandwidth(r0, TRUCK), r.speed
        assert r.metrics["rate"] <= 1.0 and r.metrics["overshoot"] <= 0.05


def test_noise_weight_needs_a_noise():
    with pytest.raises(ValueError, match="noise_weight"):
        OptimizeSpec(noise_weight=1.0)
    with pytest.raises(ValueError, match="noise_weight"):
        OptimizeSpec(noise_weight=-1.0, noise=NOISE)


# ---------------------------------------------------------------------------------------------
# the simple law (20): two gains, the pair of s² + b s + a v, the −v/L zero-dynamics pole
# ---------------------------------------------------------------------------------------------
def test_simple_law_optimum_no_worse_than_brute_force_over_the_pair():
    """Simple law, cruise forward: the optimiser's J against the best of a brute-force grid
    over the pair −σ ± jω and over two reals (−r1, −r2) of s² + b s + a v (b = 2σ or r1 + r2,
    a v = σ² + ω² or r1 r2), within 1 %; the −v/L pole is reported; constraints hold."""
    spec = dataclasses.replace(SPEC, schedule_margin=0.0)
    speeds = [0.3, 1.0]
    results = optimize_entries("20", spec, TRUCK, speeds)
    sig = np.geomspace(0.05, 3.0, 40)
    om = np.concatenate([[0.0], np.geomspace(0.02, 3.0, 39)])
    s_, w_ = (x.ravel() for x in np.meshgrid(sig, om, indexing="ij"))
    r = np.geomspace(0.02, 5.0, 40)
    r1, r2 = (x.ravel() for x in np.meshgrid(r, r, indexing="ij"))
    keep = r1 <= r2
    b = np.concatenate([2 * s_, (r1 + r2)[keep]])
    av = np.concatenate([s_**2 + w_**2, (r1 * r2)[keep]])
    for v, res in zip(speeds, results, strict=True):
        grid = _best_feasible("20", av / v, b, None, v, spec, TRUCK)
        assert np.isfinite(grid)
        assert res.cost <= 1.01 * grid, (v, res.cost, grid)
        assert math.isnan(res.c)
        assert np.min(np.abs(res.poles - (-v / TRUCK.wheelbase))) < 1e-9
        assert res.metrics["rate"] <= 1.0 and res.metrics["overshoot"] <= 0.05
        assert res.zeta >= 0.4 and res.metrics["delay"] >= 0.02


def test_readme_table_entry_at_0_4_not_left_on_the_overdamped_branch():
    """The README's cruise table (speeds 0.1 … 1.2 m/s, the spec of its command): the entry at
    0.4 m/s, which the warm starts along the speeds left on the overdamped branch (J 4 % above
    a 20³ grid's best), is within 1 % of the brute-force grid, and J grows with the speed."""
    speeds = [round(0.1 * k, 10) for k in range(1, 13)]
    results = optimize_entries("12", SPEC, TRUCK, speeds)
    cost = {r.speed: r.cost for r in results}
    grid = _grid_best(0.4, SPEC, TRUCK, n=20)
    assert np.isfinite(grid)
    assert cost[0.4] <= 1.01 * grid, (cost[0.4], grid)
    assert cost[0.3] < cost[0.4] < cost[0.5], cost
