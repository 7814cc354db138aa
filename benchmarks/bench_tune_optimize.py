"""Benchmark ``tune_optimize``: optimise a 12-speed cruise table (issue #13).

Ours: :func:`design.optimize.optimize_entries` (one parametric CasADi + Ipopt NLP per problem
shape, warm-started along the speeds, exact re-check) for the 1.6 m truck of the README, speeds
0.1 … 1.2 m/s, from a 0.2 m offset, steering rate ≤ 0.8 × 45 °/s, overshoot ≤ 5 %, damping
≥ 0.4 (wheelbase tolerance and sampled loop) and pose delay margin ≥ 0.02 s. Baseline, in the
same process: a vectorised numpy grid search of 20³ designs per speed over the real pole λ and
the pair σ ± jω (gains by coefficient matching), every design evaluated in the same linear loop
(:func:`design.response.predict`, :class:`design.robustness.LoopModel`) under the same
constraints; its best feasible J per speed. ``ratio`` = grid time / optimiser time (CPU time,
``time.process_time``: the process's threads together; the wall times are reported too);
``j_vs_grid`` = optimiser J / grid best J per speed (≤ 1.01 is the target). The optimiser's
times include building its NLP (once per process); the sympy derivation of the law (once per
process) is done before either is timed. With ``quick`` the grid runs at 3 of the 12 speeds and
its times are scaled to 12 (``grid_speeds`` says which it ran).
"""

import math
import time

import numpy as np

from tricycle_workbench.design.optimize import OptimizeSpec, optimize_entries
from tricycle_workbench.design.response import predict
from tricycle_workbench.design.robustness import LoopModel
from tricycle_workbench.plant.robot import Robot

__all__ = ["run"]

TRUCK = Robot(
    wheelbase=1.6,
    laser_offset=1.2,
    steer_max=math.radians(70.0),
    steer_rate_max=math.radians(45.0),
)
SPEC = OptimizeSpec(initial_offset=0.2, rate_headroom=0.8, max_overshoot=0.05)


def _grid_best(v, spec, robot, n):
    """Best feasible J [m] of an n³ grid over (λ, σ, ω) at speed v, vectorised in chunks."""
    L, tau, T = robot.wheelbase, robot.steer_lag, robot.control_period
    lam = np.geomspace(0.02, 3.0, n)
    sig = np.geomspace(0.05, 3.0, n)
    om = np.concatenate([[0.0], np.geomspace(0.02, 3.0, n - 1)])
    l, s, w = np.stack(np.meshgrid(lam, sig, om, indexing="ij"), -1).reshape(-1, 3).T
    q = s * s + w * w
    p2, p1, p0 = l + 2 * s, 2 * s * l + q, l * q
    a, b, c = p0 * L / v**2, p1 * L / v, p2
    model = LoopModel("12", L, tau, T, "time", L)
    lps = L * np.array([1 - spec.wheelbase_tolerance, 1.0, 1 + spec.wheelbase_tolerance])
    best = np.inf
    for k in range(0, a.size, 1000):
        sl = slice(k, k + 1000)
        vv = np.full(a[sl].shape, v)
        pr = predict(
            "12", a[sl], b[sl], c[sl], vv, L, steer_lag=tau,
            initial_offset=spec.initial_offset, period=T, steps=3000,
        )  # fmt: skip
        ok = pr["peak_rate_cmd"] <= spec.rate_headroom * robot.steer_rate_max
        ok &= pr["peak_steer"] <= robot.steer_max
        ok &= pr["overshoot"] <= spec.max_overshoot
        met = model.metrics(a[sl], b[sl], c[sl], vv, lps[:, None], which={"poles", "discrete"})
        ok &= np.min(np.minimum(met["zeta"], met["zeta_d"]), axis=0) >= spec.min_damping
        dm = model.metrics(a[sl], b[sl], c[sl], vv, which={"margins"})["delay_margin_pose"]
        ok &= dm >= spec.delay
        if np.any(ok):
            best = min(best, float(np.min(pr["error_distance"][ok])))
    return best


def run(quick=False):
    """Optimiser and grid side by side; see the module docstring."""
    speeds = np.round(np.arange(1, 13) * 0.1, 10)
    grid_speeds = speeds[[0, 5, 11]] if quick else speeds
    predict("12", 1.0, 1.0, 1.0, 1.0, TRUCK.wheelbase)  # the law's derivation, once
    t0, w0 = time.process_time(), time.perf_counter()
    results = optimize_entries("12", SPEC, TRUCK, speeds)
    t_opt, w_opt = time.process_time() - t0, time.perf_counter() - w0
    t0, w0 = time.process_time(), time.perf_counter()
    grid = np.array([_grid_best(float(v), SPEC, TRUCK, 20) for v in grid_speeds])
    scale = speeds.size / grid_speeds.size
    t_grid, w_grid = (time.process_time() - t0) * scale, (time.perf_counter() - w0) * scale
    cost = {float(r.speed): r.cost for r in results}
    ratios = np.array([cost[float(v)] / g for v, g in zip(grid_speeds, grid, strict=True)])
    return {
        "baseline": "numpy grid search, 20^3 (lambda, sigma, omega) per speed, same constraints",
        "ratio": t_grid / t_opt,
        "optimiser_cpu_s": t_opt,
        "optimiser_wall_s": w_opt,
        "grid_cpu_s": t_grid,
        "grid_wall_s": w_grid,
        "grid_speeds": [float(v) for v in grid_speeds],
        "j_vs_grid": [float(x) for x in ratios],
        "j_within_1pct": bool(np.all(ratios <= 1.01)),
        "solves": int(sum(r.solves for r in results)),
    }
