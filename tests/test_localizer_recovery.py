"""The dynamic localizer recovers from odometry glitches and gaps (issue 11).

One vehicle on a circle of 3 m radius at 0.6 m/s through the default lab, with the default
error model; at t = 2 s one odometry sample is corrupted (v × 2, × 5, × 20, v = 1e308, or γ
+ 0.3 rad), or both logs have a 1-s gap. The logs go through
:func:`~tricycle_workbench.validation.localizer.sequence.localize_sequence`, the path of
``tricycle localize``. Measured: the time from the glitch (the end of the gap) to the first
fix, and the largest 2-D position error of O on every pose from 2 s after it, whatever the
pose's status (≤ 20 mm required). With the odometry check (default) the bad sample is
rejected and held; with the check off the localizer loses the pose and re-acquires it from
the map (status ``reacquired``).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tricycle_workbench.plant.error_model import default_error_model
from tricycle_workbench.plant.maps import default_lab_map
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.simulate import CommandSeries, simulate, write_logs
from tricycle_workbench.validation.cli import main
from tricycle_workbench.validation.localizer.dynamic import (
    EST_CRITICAL,
    EST_FIX,
    EST_NAMES,
    EST_REACQUIRED,
    DynamicLocalizer,
    LocalizerConfig,
)
from tricycle_workbench.validation.localizer.guard import OdometryLimits, plausible
from tricycle_workbench.validation.localizer.logs import read_poses
from tricycle_workbench.validation.localizer.sequence import localize_sequence

ROBOT = default_robot()
MAP = default_lab_map()
T_GLITCH = 2.0
INITIAL = (10.0, 3.0, 0.0)
GLITCHES = ("v x2", "v x5", "v x20", "v 1e308", "gamma +0.3", "gap 1 s")


@pytest.fixture(scope="module")
def log():
    cmds = CommandSeries(t=np.array([0.0, 7.0]), v=np.array([0.6, 0.6]), u=np.zeros(2))
    g0 = math.atan(ROBOT.wheelbase / 3.0)
    return simulate(ROBOT, MAP, cmds, (*INITIAL, g0), errors=default_error_model(), seed=3)


def glitched(log, kind):
    """Odometry (t, v, γ) and detections (t, bearing) of run 0 with one glitch."""
    ot, vm, gm = log.t.copy(), log.v_meas[:, 0].copy(), log.gamma_meas[:, 0].copy()
    dt, db = log.detections.t.copy(), log.detections.bearing.copy()
    k = round(T_GLITCH / ROBOT.control_period)
    if kind.startswith("v x"):
        vm[k] *= float(kind[3:])
    elif kind == "v 1e308":
        vm[k] = 1e308
    elif kind == "gamma +0.3":
        gm[k] += 0.3
    elif kind == "gap 1 s":
        keep = ~((ot > T_GLITCH) & (ot < T_GLITCH + 1.0))
        ot, vm, gm = ot[keep], vm[keep], gm[keep]
        keep = ~((dt > T_GLITCH) & (dt < T_GLITCH + 1.0))
        dt, db = dt[keep], db[keep]
    return ot, vm, gm, dt, db


def recovery(log, kind, method="hybrid", solver="triple", **options):
    """(time to the first fix after the glitch [s], max error from 2 s after it [m], result)."""
    ot, vm, gm, dt, db = glitched(log, kind)
    cfg = LocalizerConfig(method=method, solver=solver, **options)
    res = localize_sequence(ROBOT, MAP, dt, db, ot, vm, gm, INITIAL, cfg)
    t_end = T_GLITCH + (1.0 if kind.startswith("gap") else 0.0)
    xt = np.interp(res.t, log.t, log.x[:, 0])
    yt = np.interp(res.t, log.t, log.y[:, 0])
    err = np.hypot(res.x - xt, res.y - yt)
    good = (res.t >= t_end) & np.isin(res.status, (EST_FIX, EST_CRITICAL, EST_REACQUIRED))
    t_first = float(res.t[good][0] - t_end) if good.any() else math.inf
    late = res.t >= t_end + 2.0
    e_late = float(np.max(np.where(np.isfinite(err[late]), err[late], np.inf)))
    return t_first, e_late, res


CASES = [
    (k, m, s)
    for k in GLITCHES
    for m, s in (
        ("hybrid", "triple"),
        ("hybrid", "lsq"),
        ("absolute", "triple"),
        ("total", "triple"),
        ("relative", "triple"),
        ("ekf", "triple"),
    )
]


@pytest.mark.parametrize(("kind", "method", "solver"), CASES)
def test_recovers_with_the_odometry_check(log, kind, method, solver):
    t_first, e_late, res = recovery(log, kind, method, solver)
    print(f"\n{kind:11s} {method:8s} {solver:6s} first fix {1e3 * t_first:6.0f} ms "
          f"max error {1e3 * e_late:5.2f} mm")  # fmt: skip
    assert np.isfinite(res.x).all() and np.isfinite(res.y).all() and np.isfinite(res.psi).all()
    assert t_first <= 0.5
    assert e_late <= 0.020
    if kind.startswith(("v ", "gamma")):
        k = round(T_GLITCH / ROBOT.control_period)
        assert np.flatnonzero(res.odometry_rejected).tolist() == [k]  # that sample only
    else:
        assert not res.odometry_rejected.any()


@pytest.mark.parametrize("kind", ["v x2", "v x5", "v x20", "gamma +0.3"])
@pytest.mark.parametrize(("method", "solver"), [("hybrid", "triple"), ("total", "triple"),
                                                ("hybrid", "lsq"), ("ekf", "triple")])  # fmt: skip
def test_reacquires_without_the_odometry_check(log, kind, method, solver):
    t_first, e_late, res = recovery(log, kind, method, solver, odometry_check=False)
    after = res.t > T_GLITCH
    counts = {EST_NAMES[s]: int((res.status[after] == s).sum()) for s in np.unique(res.status)}
    print(f"\n{kind:11s} {method:8s} {solver:6s} first fix {1e3 * t_first:6.0f} ms "
          f"max error {1e3 * e_late:5.2f} mm {counts}")  # fmt: skip
    assert t_first <= 0.5
    assert e_late <= 0.020


def test_no_reacquisition_on_clean_logs(log):
    """Clean logs: nothing rejected, no search changes a pose (the re-acquisition and the
    check are invisible)."""
    _, _e_on, r_on = recovery(log, "none")
    _, _e_off, r_off = recovery(log, "none", odometry_check=False, reacquire=False)
    assert not r_on.odometry_rejected.any()
    assert not (r_on.status == EST_REACQUIRED).any()
    np.testing.assert_array_equal(r_on.x, r_off.x)
    np.testing.assert_array_equal(r_on.status, r_off.status)


def test_kidnapped_start_is_reacquired(log):
    """Started 0.4 m and 3° away from the true pose: the map finds the pose again."""
    ot, vm, gm, dt, db = glitched(log, "none")
    wrong = (INITIAL[0] + 0.3, INITIAL[1] - 0.27, INITIAL[2] + math.radians(3.0))
    res = localize_sequence(ROBOT, MAP, dt, db, ot, vm, gm, wrong, LocalizerConfig())
    assert (res.status == EST_REACQUIRED).any()
    xt = np.interp(res.t, log.t, log.x[:, 0])
    yt = np.interp(res.t, log.t, log.y[:, 0])
    late = res.t >= 2.0
    assert np.hypot(res.x - xt, res.y - yt)[late].max() <= 0.020


def test_online_check_counts_and_holds():
    """The vectorised check of set_odometry: an absurd sample is held and counted, a
    non-finite one never reaches the pose, the health record reports both."""
    loc = DynamicLocalizer(ROBOT, MAP, 3, LocalizerConfig())
    loc.reset(5.0, 5.0, 0.0)
    loc.set_odometry(0.5, 0.0)
    loc.propagate(0.02)
    loc.set_odometry(np.array([0.5, 1e308, np.nan]), np.array([0.0, 0.0, 0.0]))
    loc.propagate(0.04)
    est = loc.estimate()
    assert np.isfinite(est.x).all()
    np.testing.assert_allclose(est.x, 5.0 + 0.5 * 0.04, atol=1e-12)  # held 0.5 m/s
    assert est.odometry_rejected.tolist() == [0, 1, 1]
    assert est.reacquisitions.tolist() == [0, 0, 0]
    with pytest.raises(Exception, match="max_speed"):
        LocalizerConfig(max_speed=0.0)


def test_cli_localize_survives_1e308(log, tmp_path, capsys):
    """``tricycle localize`` on an odometry log with one v = 1e308 row: finite poses, exit 0,
    the rejected sample reported."""
    write_logs(log, tmp_path, MAP)
    odo = (tmp_path / "odometry.csv").read_text().splitlines()
    k = round(T_GLITCH / ROBOT.control_period) + 1
    cells = odo[k].split(",")
    odo[k] = ",".join([cells[0], "1e308", cells[2]])
    (tmp_path / "odometry.csv").write_text("\n".join(odo) + "\n")
    out = tmp_path / "poses.csv"
    map_file = str(
        __import__("pathlib").Path(__file__).parents[1] / "plant" / "data" / "lab_map.json"
    )
    code = main([
        "localize", "--detections", str(tmp_path / "detections.csv"),
        "--odometry", str(tmp_path / "odometry.csv"), "--map", map_file,
        "--initial", ",".join(map(str, INITIAL)), "-o", str(out),
    ])  # fmt: skip
    assert code == 0
    assert "1 odometry sample rejected" in capsys.readouterr().out
    poses = read_poses(out)
    assert np.isfinite(poses.x).all() and np.isfinite(poses.y).all()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans())
def test_plausible_is_the_documented_rule(seed, accel):
    # the compiled check against the rule written out: |v|, |γ| bounded; where dt is finite,
    # |Δv| <= margin·a_max·max(dt, 0) + slack (with an acceleration limit) and |Δγ| likewise
    rng = np.random.default_rng(seed)
    n = 300
    lim = OdometryLimits(
        max_speed=2.0, steer_max=1.4, accel_max=0.5 if accel else None, steer_rate_max=0.8,
        margin=1.5, speed_slack=0.05, steer_slack=0.02,
    )  # fmt: skip
    pick = rng.integers(0, 6, (5, n))
    special = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e308])
    v, g, vp, gp = (np.where(pick[k] == 0, special[rng.integers(0, 6, n)],
                             rng.normal(0, 1.5, n)) for k in range(4))  # fmt: skip
    dt = np.where(pick[4] == 0, special[rng.integers(0, 6, n)], rng.uniform(-0.1, 0.5, n))
    want = np.empty(n, dtype=bool)
    for i in range(n):
        ok = abs(v[i]) <= lim.max_speed and abs(g[i]) <= lim.steer_max + lim.steer_slack
        if math.isfinite(dt[i]):
            d = max(dt[i], 0.0)
            if accel:
                ok = ok and abs(v[i] - vp[i]) <= lim.margin * lim.accel_max * d + lim.speed_slack
            ok = ok and abs(g[i] - gp[i]) <= lim.margin * lim.steer_rate_max * d + lim.steer_slack
        want[i] = ok
    assert np.array_equal(plausible(lim, v, g, vp, gp, dt), want)
