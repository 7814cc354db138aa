"""Dynamic localizer on the plant simulation (SPEC §7.3, issue 5 "Accuracy study")."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tricycle_workbench.plant.error_model import default_error_model
from tricycle_workbench.plant.goniometer import Goniometer, LaserErrors
from tricycle_workbench.plant.maps import ReflectorMap, default_lab_map
from tricycle_workbench.plant.odometry import OdometryErrors, sample_odometry
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.vehicle import initial_state, step
from tricycle_workbench.validation.localizer.covariance import fix_covariance
from tricycle_workbench.validation.localizer.dynamic import (
    EST_CRITICAL,
    EST_DEAD_RECKONING,
    EST_FIX,
    EST_REJECTED,
    DynamicLocalizer,
    LocalizerConfig,
    _shear3,
)
from tricycle_workbench.validation.localizer.ekf import EKFLocalizer

ROBOT = default_robot()
LAB = default_lab_map()


def simulate(localizers, speeds, per_speed=6, duration=2.5, warmup=0.5, gamma=0.0, seed=0,
             odo=None, laser=None, lab=LAB, filt=None, ids=None):  # fmt: skip
    """Drive the plant (vehicle.step + goniometer + odometry) for N = len(speeds)·per_speed
    runs at constant speed and steering, feeding every localizer the same data.

    ``ids`` maps a localizer's name to a function of the detections giving the reflector ids
    that localizer is handed (its ``use_ids`` path); the others associate by bearing.

    Returns, per localizer name, the position errors of O after every detection (after the
    warm-up), the statuses, the speed of each row's run and the DetectionResults rows."""
    rng = np.random.default_rng(seed)
    v = np.repeat(np.asarray(speeds, float), per_speed)
    n = v.size
    x0 = rng.uniform(6.0, 8.0, n)
    y0 = rng.uniform(4.0, 5.0, n)
    psi0 = rng.uniform(-0.2, 0.2, n)
    state = initial_state(x0, y0, psi0, gamma, v=v, n=n)
    gon = Goniometer(ROBOT, lab, n, laser or LaserErrors(), rng, rng.uniform(0, 2 * np.pi, n))
    odo = odo or OdometryErrors()
    per_run = odo.draw(rng, n)
    locs = {name: make(n) for name, make in localizers.items()}
    for loc in locs.values():
        loc.reset(x0, y0, psi0)
    out = {name: {"err": [], "status": [], "speed": [], "rows": []} for name in locs}
    period = ROBOT.control_period
    for k in range(round(duration / period)):
        vm, gm = sample_odometry(ROBOT, state, odo, rng, per_run)
        new, traj = step(ROBOT, state, v, 0.0, period, return_trajectory=True)
        det = gon.detect(traj)
        if filt is not None:
            det = det.select(filt(det))
        h = (traj.t[-1] - traj.t[0]) / traj.gamma.shape[0]
        ks = np.minimum(((det.t - traj.t[0]) / h).astype(int), traj.gamma.shape[0] - 1)
        xt, yt, _ = traj.pose_at(ks, det.run, det.t - traj.t[ks])
        for name, loc in locs.items():
            loc.set_odometry(vm, gm)
            refl = None if ids is None or name not in ids else ids[name](det)
            res = loc.process(det.run, det.t, det.bearing, refl)
            if k * period >= warmup:
                o = out[name]
                o["err"].append(np.hypot(res.x - xt, res.y - yt))
                o["status"].append(res.status)
                o["speed"].append(v[det.run])
                o["rows"].append((res, det))
            loc.propagate(new.t)
        state = new
    for o in out.values():
        for key in ("err", "status", "speed"):
            o[key] = np.concatenate(o[key])
    return out, locs


def rms(e):
    return float(np.sqrt(np.mean(e**2)))


def test_bearing_propagation_is_the_spec_ode():
    """The closed-form propagation equals the integral of SPEC §7.3's ODE."""
    loc = DynamicLocalizer(ROBOT, LAB, 3)
    loc.reset([5.0, 6.0, 7.0], [4.0, 5.0, 6.0], [0.1, -0.4, 2.0])
    theta0 = np.array([[0.3, 1.2], [-2.0, 2.5], [3.0, -0.7]])
    d0 = np.array([[4.0, 9.0], [6.0, 2.0], [12.0, 3.5]])
    loc.theta[:, :2], loc.range[:, :2] = theta0, d0
    v = np.array([1.5, -0.5, 0.8])
    g = np.array([0.3, -0.9, 0.0])
    dt = 0.05
    loc.set_odometry(v, g)
    loc.propagate(dt)
    lw, p = ROBOT.wheelbase, ROBOT.laser_offset
    for j in range(3):
        w = v[j] / lw * math.sin(g[j])
        ux, uy = v[j] * math.cos(g[j]), p * w

        def rhs(_t, s, ux=ux, uy=uy, w=w):
            th, d = s[:2], s[2:]
            return np.r_[-w + (ux * np.sin(th) - uy * np.cos(th)) / d,
                         -(ux * np.cos(th) + uy * np.sin(th))]  # fmt: skip

        sol = solve_ivp(rhs, (0, dt), np.r_[theta0[j], d0[j]], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(loc.theta[j, :2], sol.y[:2, -1], atol=1e-9)
        np.testing.assert_allclose(loc.range[j, :2], sol.y[2:, -1], atol=1e-9)


def _consistent(n):
    return DynamicLocalizer(ROBOT, LAB, n, LocalizerConfig())


def _inconsistent(n):
    return DynamicLocalizer(ROBOT, LAB, n, LocalizerConfig(compensate=False))


def _lsq(n):
    return DynamicLocalizer(ROBOT, LAB, n, LocalizerConfig(solver="lsq"))


def _ekf(n):
    return EKFLocalizer(ROBOT, LAB, n, LocalizerConfig())


def test_consistent_vs_inconsistent_exact_odometry():
    """Exact odometry: the consistent localizer at 0.2/1.0/1.5 m/s stays within 1.5× of its
    static error; the inconsistent baseline's error grows with speed."""
    speeds = [0.0, 0.2, 1.0, 1.5]
    out, _ = simulate({"c": _consistent, "i": _inconsistent}, speeds)
    res = {}
    for name in ("c", "i"):
        o = out[name]
        res[name] = [rms(o["err"][o["speed"] == s]) for s in speeds]
        assert (o["status"][o["speed"] == 0.0] == EST_FIX).all()
    static = res["c"][0]
    assert static < 1e-3  # sub-millimetre (quantisation only)
    for k in (1, 2, 3):
        assert res["c"][k] <= 1.5 * static, res["c"]
    assert res["i"][0] == pytest.approx(static, rel=1e-6)  # identical at rest
    # the baseline grows from 0.2 m/s to the higher speeds, and is >10× worse at every speed
    assert res["i"][1] < min(res["i"][2], res["i"][3])
    for k in (1, 2, 3):
        assert res["i"][k] > 10 * res["c"][k]
    print("exact odometry RMS [mm] consistent", np.round(1e3 * np.array(res["c"]), 3))
    print("exact odometry RMS [mm] inconsistent", np.round(1e3 * np.array(res["i"]), 3))


def test_error_model_report_against_paper():
    """SPEC §9 default error model: error vs speed for consistent, inconsistent, least
    squares and EKF, next to the paper's 9.7 mm mean and 23 mm max (0.2 m/s)."""
    em = default_error_model()
    speeds = [0.2, 1.0, 1.5]
    out, _ = simulate(
        {"consistent": _consistent, "inconsistent": _inconsistent, "lsq": _lsq, "ekf": _ekf},
        speeds, odo=em.odometry, laser=em.laser, seed=1,
    )  # fmt: skip
    table = {}
    for name, o in out.items():
        table[name] = [
            (1e3 * float(np.mean(e)), 1e3 * float(np.max(e)))
            for e in (o["err"][o["speed"] == s] for s in speeds)
        ]
    print("\nposition error of O [mm] (mean, max) at", speeds, "m/s; paper 0.2 m/s: 9.7, <23")
    for name, row in table.items():
        print(f"  {name:12s}", "  ".join(f"{m:7.2f} {x:7.2f}" for m, x in row))
    for name in ("consistent", "lsq", "ekf"):
        for mean, mx in table[name]:
            assert mean < 9.7 and mx < 23.0, (name, table[name])
    # the inconsistent baseline is worse than the paper's figures above 0.2 m/s
    assert table["inconsistent"][1][0] > 9.7
    # least squares over all fresh bearings beats the best triple (more than three in view)
    for k in range(3):
        assert table["lsq"][k][0] < table["consistent"][k][0]


def test_association_spurious_and_missed():
    """Spurious reflections are rejected, missed ones are tolerated, true detections are
    associated with the right reflector."""
    laser = LaserErrors(spurious_rate=20.0, miss_probability=0.3)
    out, _ = simulate({"c": _consistent}, [0.5], per_speed=6, laser=laser, seed=2)
    o = out["c"]
    res = [r for r, _ in o["rows"]]
    det = [d for _, d in o["rows"]]
    truth = np.concatenate([d.reflector for d in det])
    assoc = np.concatenate([r.reflector for r in res])
    status = np.concatenate([r.status for r in res])
    spurious = truth < 0
    assert spurious.sum() > 50
    # a spurious reading is rejected unless it falls inside a reflector's gate by chance
    assert np.mean(status[spurious] == EST_REJECTED) > 0.95
    real = ~spurious
    assert np.mean(assoc[real] == truth[real]) > 0.999
    fixes = np.isin(o["status"], (EST_FIX, EST_CRITICAL))
    assert np.max(o["err"][fixes]) < 5e-3


def test_use_ids_matches_association_on_clean_data():
    """Clean data: association by bearing finds the true reflector of every detection, and the
    localizer handed the true ids (``use_ids``) gives the same fixes; handed an id of −1
    (spurious) it rejects that detection, which association would have accepted."""

    def spurious_every_fifth(det):
        r = det.reflector.copy()
        r[::5] = -1
        return r

    out, _ = simulate(
        {"assoc": _consistent, "ids": _consistent, "spurious": _consistent}, [1.0],
        per_speed=3, duration=1.0, seed=3,
        ids={"ids": lambda det: det.reflector, "spurious": spurious_every_fifth},
    )  # fmt: skip
    rows = {name: o["rows"] for name, o in out.items()}
    assert sum(len(det.t) for _, det in rows["assoc"]) > 30
    fixes = 0
    for (ra, det), (ri, _), (rs, _) in zip(rows["assoc"], rows["ids"], rows["spurious"],
                                           strict=True):  # fmt: skip
        np.testing.assert_array_equal(ra.reflector, det.reflector)  # association is right
        np.testing.assert_array_equal(ri.reflector, det.reflector)  # the ids are used
        np.testing.assert_array_equal(ri.status, ra.status)
        np.testing.assert_allclose(ri.x, ra.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ri.y, ra.y, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ri.psi, ra.psi, rtol=0, atol=1e-12)
        fixes += int((ri.status == EST_FIX).sum())
        told = np.arange(len(det.t)) % 5 == 0
        assert (rs.reflector[told] == -1).all() and (rs.status[told] == EST_REJECTED).all()
        assert (ra.status[told] != EST_REJECTED).all()  # association accepted them
    assert fixes > 10


def test_fewer_than_three_dead_reckoning_and_failsafe():
    """Only two reflectors detected: dead reckoning flagged, health grows, fail-safe set
    after 0.5 m; with none at all the distance keeps growing too."""
    out, locs = simulate(
        {"c": _consistent}, [1.0], per_speed=2, duration=1.5, warmup=0.0,
        filt=lambda d: d.reflector < 2,
    )  # fmt: skip
    o = out["c"]
    assert (o["status"] == EST_DEAD_RECKONING).all()
    res = [r for r, _ in o["rows"]]
    assert max(int(r.n_reflectors.max()) for r in res if len(r.t)) <= 2
    est = locs["c"].estimate()
    # 1.5 s at 1 m/s of O (γ = 0): 1.5 m travelled without a fix
    np.testing.assert_allclose(est.distance_since_fix, 1.5, rtol=1e-6)
    assert est.failsafe.all()
    assert np.isinf(est.time_since_fix).all()
    # the dead-reckoning covariance grows with distance
    assert (est.cov[:, 0, 0] + est.cov[:, 1, 1] > 2 * 0.05**2).all()


def test_health_after_a_fix():
    _, locs = simulate({"c": _consistent}, [0.0], per_speed=2, duration=0.5, warmup=0.0)
    loc = locs["c"]
    est = loc.estimate()
    assert (est.status == EST_FIX).all() and not est.failsafe.any()
    assert (est.distance_since_fix == 0.0).all()
    assert (est.time_since_fix >= 0).all() and (est.time_since_fix < 0.05).all()
    # covariance: positive definite and equal to the fix covariance of P moved to O
    for j in range(2):
        assert np.all(np.linalg.eigvalsh(est.cov[j]) > 0)
    p = ROBOT.laser_offset
    px = est.x + p * np.cos(est.psi)
    py = est.y + p * np.sin(est.psi)
    # DRMS of O ≥ DRMS of P of the best triple of all 8 (heading lever arm adds to it)
    full = fix_covariance(np.broadcast_to(LAB.xy, (2, 8, 2)), np.stack([px, py], -1))
    assert (
        np.sqrt(est.cov[:, 0, 0] + est.cov[:, 1, 1]) >= np.sqrt(full[:, 0, 0] + full[:, 1, 1])
    ).all()


def test_vectorised_equals_one_run_at_a_time():
    """N runs in one localizer give exactly what N separate localizers give."""
    rng = np.random.default_rng(4)
    n = 4
    speeds = np.array([0.3, 1.0, 1.5, 0.7])
    x0, y0, psi0 = rng.uniform(6, 8, n), rng.uniform(4, 5, n), rng.uniform(-0.2, 0.2, n)
    state = initial_state(x0, y0, psi0, 0.1, v=speeds, n=n)
    gon = Goniometer(ROBOT, LAB, n, LaserErrors(), rng, rng.uniform(0, 2 * np.pi, n))
    big = DynamicLocalizer(ROBOT, LAB, n)
    big.reset(x0, y0, psi0)
    small = [DynamicLocalizer(ROBOT, LAB, 1) for _ in range(n)]
    for j, s in enumerate(small):
        s.reset(x0[j], y0[j], psi0[j])
    for _ in range(30):
        new, traj = step(ROBOT, state, speeds, 0.0, 0.02, return_trajectory=True)
        det = gon.detect(traj)
        big.set_odometry(state.v, state.gamma)
        rb = big.process(det.run, det.t, det.bearing)
        for j, s in enumerate(small):
            sel = det.run == j
            s.set_odometry(state.v[j], state.gamma[j])
            rs = s.process(np.zeros(sel.sum(), int), det.t[sel], det.bearing[sel])
            np.testing.assert_allclose(rb.x[sel], rs.x, rtol=0, atol=1e-12)
            np.testing.assert_array_equal(rb.status[sel], rs.status)
        state = new


def test_lsq_reduces_to_triple_with_three_reflectors():
    lab3 = ReflectorMap(("A", "B", "C"), np.array([[0.0, 2.0], [15.5, 12.0], [20.0, 2.5]]))

    def make(solver):
        return lambda n: DynamicLocalizer(ROBOT, lab3, n, LocalizerConfig(solver=solver))

    out, _ = simulate({"t": make("triple"), "l": make("lsq")}, [0.5], per_speed=2,
                      duration=1.0, lab=lab3)  # fmt: skip
    np.testing.assert_allclose(out["t"]["err"], out["l"]["err"], atol=1e-12)


def test_reverse_and_turning():
    """Reverse at −0.5 m/s on an arc (γ = 0.3 rad) and forward on a tight arc: the
    consistent localizer keeps its static accuracy."""
    static, _ = simulate({"c": _consistent}, [0.0], per_speed=4, duration=1.0, gamma=0.3)
    rev, _ = simulate({"c": _consistent}, [-0.5], per_speed=4, duration=1.5, gamma=0.3)
    turn, _ = simulate({"c": _consistent}, [1.0], per_speed=4, duration=1.5, gamma=0.5)
    ref = rms(static["c"]["err"])
    for out in (rev, turn):
        assert (out["c"]["status"] == EST_FIX).all()
        assert rms(out["c"]["err"]) <= 1.5 * ref


def test_start_up_fixes_guarded_by_predicted_error():
    """Standstill start, first two revolutions of 150 runs: the first triples seen can be
    poor; fixes are only taken from triples predicted within max_fix_drms (5 mm), so no
    start-up fix is tens of mm off (ideal sensors: quantisation-limited)."""
    em = default_error_model()
    for odo, laser, bound in ((None, None, 3e-3), (em.odometry, em.laser, 15e-3)):
        out, _ = simulate({"c": _consistent}, [0.0], per_speed=150, duration=0.25,
                          warmup=0.0, odo=odo, laser=laser, seed=5)  # fmt: skip
        o = out["c"]
        fix = o["status"] == EST_FIX
        assert fix.mean() > 0.7
        assert o["err"][fix].max() < bound


def test_first_order_hold_of_odometry_is_second_order():
    """Dead reckoning with the ramp between two samples against solve_ivp of the kinematics."""
    robot = default_robot()
    lw, v, g0, u, period = robot.wheelbase, 0.8, 0.1, 1.0, 0.02

    def rhs(t, q):
        g = g0 + u * t
        return [
            v * math.cos(g) * math.cos(q[2]),
            v * math.cos(g) * math.sin(q[2]),
            v / lw * math.sin(g),
        ]

    truth = solve_ivp(rhs, (0.0, period), [0.0, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]
    errors = {}
    for hold in ("zoh", "linear"):
        # the step of γ at the end is not physical: this test is about the hold, not the check
        cfg = LocalizerConfig(odometry_check=False)
        loc = DynamicLocalizer(robot, default_lab_map(), 1, cfg)
        loc.reset(0.0, 0.0, 0.0, t=0.0)
        if hold == "zoh":
            loc.set_odometry(v, g0)
        else:
            loc.set_odometry_ramp(0.0, v, g0, period, v, g0 + u * period)
        for t in (0.007, 0.013, period):  # detections split the period: the result must not care
            loc.propagate(t)
        errors[hold] = math.hypot(loc.x[0] - truth[0], loc.y[0] - truth[1])
        errors[hold + "_psi"] = abs(loc.psi[0] - truth[2])
    assert errors["linear"] < 0.01 * errors["zoh"]
    assert errors["linear_psi"] < 0.05 * errors["zoh_psi"]
    # after the ramp, set_odometry restores the zero-order hold
    loc.set_odometry(v, 0.0)
    x0 = loc.x[0]
    loc.propagate(period + 0.01)
    assert loc.x[0] - x0 == pytest.approx(v * 0.01, rel=1e-3)


def test_covariance_algebra_against_explicit_matrices():
    # the dead-reckoning step F Σ Fᵀ + G Q Gᵀ, the P -> O change and the predicted bearing
    # variance H Σ Hᵀ, written out on entries, against the textbook matrix products
    rng = np.random.default_rng(11)
    n = 40
    loc = DynamicLocalizer(ROBOT, LAB, n, LocalizerConfig(sigma_survey=0.003))
    a = rng.normal(size=(n, 3, 3)) * [0.05, 0.05, 0.01]
    loc.cov = a @ a.transpose(0, 2, 1)
    loc.x, loc.y, loc.psi = rng.uniform(5, 9, n), rng.uniform(3, 6, n), rng.uniform(-3, 3, n)
    v, g, dt = rng.uniform(-1.5, 1.5, n), rng.uniform(-1.4, 1.4, n), rng.uniform(0, 0.1, n)
    lw, cfg = ROBOT.wheelbase, loc.config
    mid = loc.psi + 0.5 * v * np.sin(g) / lw * dt
    f = np.tile(np.eye(3), (n, 1, 1))
    f[:, 0, 2] = -v * np.cos(g) * dt * np.sin(mid)
    f[:, 1, 2] = v * np.cos(g) * dt * np.cos(mid)
    gm = np.stack(
        [
            np.stack([np.cos(g) * np.cos(mid), -v * np.sin(g) * np.cos(mid)], -1),
            np.stack([np.cos(g) * np.sin(mid), -v * np.sin(g) * np.sin(mid)], -1),
            np.stack([np.sin(g) / lw, v * np.cos(g) / lw], -1),
        ],
        1,
    ) * dt[:, None, None]
    q = np.zeros((n, 2, 2))
    q[:, 0, 0], q[:, 1, 1] = (cfg.speed_sigma_rel * v) ** 2, cfg.steer_sigma**2
    want = f @ loc.cov @ f.transpose(0, 2, 1) + gm @ q @ gm.transpose(0, 2, 1)
    before, pose = loc.cov.copy(), (loc.x.copy(), loc.y.copy(), loc.psi.copy(), loc.t.copy())
    loc.v_hold, loc.g_hold = v, g  # held as given (the odometry check is not under test)
    loc.propagate(loc.t + dt)
    np.testing.assert_allclose(loc.cov, want, rtol=1e-12, atol=1e-18)
    loc.cov = before
    loc.x, loc.y, loc.psi, loc.t = pose
    # predicted bearings: variance = h Σ hᵀ + σ_θ² + (σ_s/d)², h the numeric gradient
    idx = np.arange(n)
    _, d, sd, (ga, gb, gp) = loc._predict_bearings(idx)
    h = np.stack([ga, gb, gp], -1)
    var = np.einsum("nmi,nij,nmj->nm", h, loc.cov, h)
    np.testing.assert_allclose(sd**2, var + loc.sigma_bearing**2 + (0.003 / d) ** 2, rtol=1e-12)
    eps = 1e-6
    for k, name in enumerate(("x", "y", "psi")):
        plus = getattr(loc, name).copy()
        setattr(loc, name, plus + eps)
        th_p = loc._predict_bearings(idx)[0]
        setattr(loc, name, plus - eps)
        th_m = loc._predict_bearings(idx)[0]
        setattr(loc, name, plus)
        np.testing.assert_allclose(h[..., k], (th_p - th_m) / (2 * eps), atol=1e-6)
    # the P -> O change of point of a fix: J Σ Jᵀ with J = I + u e₃ᵀ, any Σ
    u = np.zeros((n, 3))
    u[:, 0], u[:, 1] = ROBOT.laser_offset * np.sin(loc.psi), -ROBOT.laser_offset * np.cos(loc.psi)
    j = np.tile(np.eye(3), (n, 1, 1))
    j[:, :, 2] += u
    m = rng.normal(size=(n, 3, 3))
    out = np.empty_like(m)
    for i in range(n):
        _shear3(m[i], u[i], out[i])
    np.testing.assert_allclose(out, j @ m @ j.transpose(0, 2, 1), rtol=1e-12, atol=1e-15)
