"""Benchmark ``margin_check``: gate a large gain table on every criterion.

Ours: :func:`design.check.check_table` (vectorised closed forms, exact Routh boundaries along the
schedule, sweep + golden-section worst points). Baseline: the same verdicts reached by dense
sampling with python-control alone (``ss``/``poles``/``damp`` for the continuous loop,
``sample_system`` (ZOH) for the discrete one, ``stability_margins`` for the delay margins), entry
by entry and at ``per_piece`` speeds on every piece of the schedule envelope. Both run here, in
the same process, on the same table; ``ratio`` = baseline time / our time, and ``verdict_diffs``
counts (entry or schedule direction, criterion) pairs on which the two disagree.
"""

import time

import control as ct
import numpy as np

from tricycle_workbench.design.check import Thresholds, check_table
from tricycle_workbench.design.criteria import names
from tricycle_workbench.design.gains import tune
from tricycle_workbench.design.robustness import envelope_pieces
from tricycle_workbench.plant.robot import default_robot

#: The gated criteria of each place, from the gate's own table (the baseline decides each one).
ENTRY_CRITERIA = names("entry", gated=True)
SCHEDULE_CRITERIA = names("schedule", gated=True)


def _matrices(v, lp, tau, a, b, c):
    """Physical plant (ε_O, ξ, γ, γ̇) with servo lag, typed from SPEC §3, and the general row."""
    A = np.array([[0, v, 0, 0], [0, 0, v / lp, 0], [0, 0, 0, 1], [0, 0, 0, -1 / tau]], float)
    B = np.array([[0], [0], [0], [1 / tau]])
    K = np.array([[a, b, c, 0.0]])
    return A, B, K


def _ct_point(v, lp, tau, T, a, b, c, th, distance=False, want=("cont", "disc", "dm")):
    """Every figure at one (v, L′) by python-control."""
    A, B, K = _matrices(v, lp, tau, a, b, c)
    out = {}
    scale = abs(v) if distance else 1.0
    if "cont" in want:
        cl = ct.ss(A - B @ K, B, np.eye(4), 0)
        _, zeta, poles = ct.damp(cl, doprint=False)
        out["stable"] = bool(np.all(poles.real < 0))
        out["zeta"] = float(np.min(zeta))
        out["decay"] = float(np.min(-poles.real)) / scale
    if "disc" in want:
        sysd = ct.sample_system(ct.ss(A, B, np.eye(4), 0), T, method="zoh")
        cld = ct.ss(sysd.A - sysd.B @ K, sysd.B, np.eye(4), 0, T)
        _, zeta_d, z = ct.damp(cld, doprint=False)
        out["radius"] = float(np.max(np.abs(z)))
        out["zeta_d"] = float(np.min(zeta_d))
        out["decay_d"] = float(np.min(-np.log(np.abs(z)) / T)) / scale
    if "dm" in want:
        kg = np.array([[0.0, 0.0, c, 0.0]])
        pose = ct.ss(A - B @ kg, B, np.array([[a, b, 0.0, 0.0]]), 0)
        _, pm, _, _, wgc, _ = ct.stability_margins(pose, returnall=True)
        pm, wgc = np.atleast_1d(pm), np.atleast_1d(wgc)
        dm = float(np.min(np.radians(np.mod(pm, 360.0)) / wgc)) if pm.size else np.inf
        out["dm_pose"] = dm if out.get("stable", True) else 0.0
    return out


def baseline_verdicts(table, robot, th, per_piece=20, n_tol=11):
    """Verdicts by dense sampling with python-control alone (general law)."""
    tau, T, L = robot.steer_lag, robot.control_period, table.wheelbase
    distance = table.pole_domain == "distance"
    verdict = {}

    def dec_ok(d):
        return d > 0 and d >= th.min_decay

    for i, v in enumerate(table.speeds):
        a, b, c = table.a[i], table.b[i], table.c[i]
        f = _ct_point(v, L, tau, T, a, b, c, th, distance)
        verdict[(i, "routh")] = f["stable"]
        verdict[(i, "damping")] = f["zeta"] >= th.min_damping
        verdict[(i, "decay")] = f["stable"] and dec_ok(f["decay"])
        verdict[(i, "discrete_stability")] = f["radius"] < 1
        verdict[(i, "discrete_damping")] = f["zeta_d"] >= th.min_damping
        verdict[(i, "discrete_decay")] = f["radius"] < 1 and dec_ok(f["decay_d"])
        verdict[(i, "delay_margin_pose")] = f["dm_pose"] >= th.delay
        vt = np.linspace(v * (1 - th.speed_tolerance), v * (1 + th.speed_tolerance), n_tol)
        verdict[(i, "speed_tolerance")] = all(
            _ct_point(x, L, tau, T, a, b, c, th, distance, ("cont",))["stable"] for x in vt
        )
        lps = np.linspace(L * (1 - th.wheelbase_tolerance), L * (1 + th.wheelbase_tolerance), n_tol)
        wb = [_ct_point(v, lp, tau, T, a, b, c, th, distance, ("cont",)) for lp in lps]
        verdict[(i, "wheelbase_damping")] = min(w["zeta"] for w in wb) >= th.min_damping
        verdict[(i, "wheelbase_decay")] = all(dec_ok(w["decay"]) for w in wb)
    pieces = envelope_pieces(table.speeds, th.speed_tolerance)
    fwd = {k: True for k in SCHEDULE_CRITERIA}
    for v0, v1, kind in pieces:
        t = np.linspace(0.0, 1.0, per_piece)
        if v0 == 0.0:
            t = t[1:]
        for x in v0 + t * (v1 - v0):
            a, b, c = (float(g) for g in table.schedule(x))
            f = _ct_point(x, L, tau, T, a, b, c, th, distance)
            decay_applies = distance or kind != "toward zero"
            fwd["routh"] &= f["stable"]
            for lp in np.linspace(
                L * (1 - th.wheelbase_tolerance), L * (1 + th.wheelbase_tolerance), 5
            ):
                g = _ct_point(x, lp, tau, T, a, b, c, th, distance, ("cont",))
                fwd["wheelbase_routh"] &= g["stable"]
            fwd["damping"] &= f["zeta"] >= th.min_damping
            if decay_applies:
                fwd["decay"] &= f["stable"] and dec_ok(f["decay"])
                fwd["discrete_decay"] &= f["radius"] < 1 and dec_ok(f["decay_d"])
            fwd["discrete_stability"] &= f["radius"] < 1
            fwd["discrete_damping"] &= f["zeta_d"] >= th.min_damping
            fwd["delay_margin_pose"] &= f["dm_pose"] >= th.delay
    for k, ok in fwd.items():
        verdict[("forward", k)] = bool(ok)
    decided = {k for (place, k) in verdict if isinstance(place, int)}
    if decided != set(ENTRY_CRITERIA):  # the gate's table gained or lost a criterion
        raise RuntimeError(f"baseline decides {sorted(decided)}, the gate {ENTRY_CRITERIA}")
    return verdict


def our_verdicts(report, speeds):
    index = {round(float(v), 9): i for i, v in enumerate(speeds)}
    verdict = {}
    for r in report.results:
        if not r.gated:
            continue
        if r.where.startswith("entry"):
            verdict[(index[round(r.speed, 9)], r.criterion)] = r.passed
        else:
            verdict[(r.where.split()[1], r.criterion)] = r.passed
    return verdict


def _compare(table, robot, th, per_piece):
    check_table(table, robot, th)  # warm-up: sympy lambdification is cached per variant
    t0 = time.perf_counter()
    report = check_table(table, robot, th)
    ours_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    base = baseline_verdicts(table, robot, th, per_piece=per_piece)
    base_s = time.perf_counter() - t0
    ours = our_verdicts(report, table.speeds)
    keys = sorted(set(base), key=str)
    diffs = [k for k in keys if ours.get(k) != base[k]]
    failing = sorted(
        {f"{'entry' if isinstance(k[0], int) else k[0]}:{k[1]}" for k in keys if not base[k]}
    )
    return ours_s, base_s, len(keys), diffs, failing


def run(quick: bool) -> dict:
    n = 100 if quick else 1000
    per_piece = 6 if quick else 8
    robot = default_robot()
    poles = [-1.0, -0.8 + 0.6j, -0.8 - 0.6j]
    table = tune("cruise", "general", None, poles, np.linspace(0.1, 1.5, n), robot)
    # thresholds chosen so that some criteria fail (the wheelbase decay dips below 0.8 1/s)
    th = Thresholds(min_decay=0.8)
    ours_s, base_s, n_keys, diffs, failing = _compare(table, robot, th, per_piece)
    # a coarse table that passes at its entries but is unstable between them
    coarse = tune("cruise", "general", None, [-0.3, -0.5, -0.5], [0.1, 0.8, 1.5], robot)
    c_ours, c_base, _, c_diffs, c_failing = _compare(coarse, robot, Thresholds(), 40)
    return {
        "entries": n,
        "criteria_per_entry": len(ENTRY_CRITERIA),
        "criteria_per_direction": len(SCHEDULE_CRITERIA),
        "ours_s": ours_s,
        "baseline_s": base_s,
        "verdicts_compared": n_keys,
        "verdict_diffs": len(diffs),
        "failing": failing,
        "coarse_table_verdict_diffs": len(c_diffs),
        "coarse_table_failing": c_failing,
        "coarse_ours_s": c_ours,
        "coarse_baseline_s": c_base,
        "baseline": "dense sampling with python-control alone (ss/damp/sample_system/"
        f"stability_margins; {per_piece} speeds per schedule piece (5 L′ each), 11 speeds and "
        "11 L′ per entry)",
        "ratio": base_s / ours_s,
    }


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(run("--quick" in sys.argv), indent=2))
