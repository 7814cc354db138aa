"""The Monte Carlo and geometric studies of the laser localizer (SPEC §7): computations only.

Owns the studies behind the localizer notebook and the README's accuracy claims (their
figures are in :mod:`tricycle_workbench.validation.localizer_plots`):

- :func:`critical_circle`: the circumcircle of a triple of reflectors;
- :func:`error_triangle`: the geometry of the absolute-angle method (SPEC §7.1) for one pose
  and a heading error δ — the bearing lines, the error triangle T_ij, the triangle of centres
  C_ij (:func:`tricycle_workbench.validation.localizer.relative.circle_centres`), their size
  ratio against 2|sin δ| (1), and the corrected fix of
  :func:`tricycle_workbench.validation.localizer.triangulate_one`;
- :func:`accuracy_study`: Monte Carlo position errors of every triangulation method at N
  head positions at once (encoder floor quantisation of SPEC §5, the localizer's +Δ/2
  correction, optional jitter, a dithered heading so that the quantisation error is not a
  deterministic function of the grid, and an odometric heading error for the methods that
  use one), next to the linearised floor of SPEC §7.5
  (:func:`tricycle_workbench.validation.localizer.covariance.fix_covariance`) and the
  predicted error of the odometric-heading fallback
  (:func:`~tricycle_workbench.validation.localizer.covariance.fallback_covariance`);
  :func:`accuracy_maps` runs it on a grid over the lab, :func:`critical_circle_profile` on a
  line crossing a triple's critical circle;
- :func:`dynamic_consistency`: straight drives at several speeds
  (:func:`tricycle_workbench.plant.simulate.simulate`) localised by
  :class:`tricycle_workbench.validation.localizer.dynamic.DynamicLocalizer` with and without
  propagation of the bearings (consistent versus inconsistent triangulation, SPEC §7.3);
- :func:`estimator_comparison`: the best triple, least squares and the EKF on the same
  open-loop drives (straight and the paper's track, common random numbers) under any error
  model — their errors, and the NEES and 95 % coverage of the covariance each one reports —
  with the readings' actual error statistics (bias, spread, tails, correlation).

Every study returns plain numbers and arrays (dicts), no figure. No triangulation is
implemented here: the methods come from :mod:`tricycle_workbench.validation.localizer`.
"""

from dataclasses import replace

import numpy as np
from scipy.stats import chi2

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.plant.robot import default_robot
from tricycle_workbench.plant.simulate import CommandSeries, simulate
from tricycle_workbench.validation.localizer import is_fix, triangulate, triangulate_one
from tricycle_workbench.validation.localizer.covariance import (
    HEADING_SIGMA,
    best_triples,
    drms,
    fallback_covariance,
    fix_covariance,
    quantisation_sigma,
)
from tricycle_workbench.validation.localizer.dynamic import DynamicLocalizer, LocalizerConfig
from tricycle_workbench.validation.localizer.ekf import EKFLocalizer
from tricycle_workbench.validation.localizer.relative import circle_centres

__all__ = [
    "COMPARISON_DRIVES",
    "ESTIMATORS",
    "accuracy_maps",
    "accuracy_study",
    "critical_circle",
    "critical_circle_profile",
    "dynamic_consistency",
    "error_triangle",
    "estimator_comparison",
]


def _true_bearings(reflectors, p, psi):
    """Bearings of the reflectors from P relative to the chassis axis [rad], (..., 3)."""
    d = np.asarray(reflectors, dtype=float) - np.asarray(p, dtype=float)[..., None, :]
    return np.arctan2(d[..., 1], d[..., 0]) - np.asarray(psi, dtype=float)[..., None]


def critical_circle(reflectors):
    """Circumcircle of three reflectors: the critical circle of the triple (SPEC §7.1, 7).

    Parameters
    ----------
    reflectors : array_like, shape (3, 2)
        Reflector positions [m].

    Returns
    -------
    centre : ndarray, shape (2,)
        [m].
    radius : float
        [m] (``inf`` for collinear reflectors).
    """
    r = np.asarray(reflectors, dtype=float)
    (ax, ay), (bx, by), (cx, cy) = r
    d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    if abs(d) < 1e-12:
        return np.array([np.nan, np.nan]), float("inf")
    a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
    ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
    uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    centre = np.array([ux, uy])
    return centre, float(np.hypot(ax - ux, ay - uy))


def _line_intersection(p1, d1, p2, d2):
    """Intersection of the lines p1 + s d1 and p2 + t d2 (complex numbers); inf if parallel."""
    cross = (np.conj(d1) * d2).imag
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (np.conj(p2 - p1) * d2).imag / cross
    return np.where(np.abs(cross) > 1e-12, p1 + s * d1, complex(np.inf, np.inf))


def _area(z):
    """Signed area of the triangle with complex vertices z (3,)."""
    return 0.5 * ((np.conj(z[1] - z[0]) * (z[2] - z[0])).imag)


def error_triangle(reflectors, p, psi, heading_error):
    """Geometry of the absolute-angle method for one pose and one heading error (SPEC §7.1).

    Parameters
    ----------
    reflectors : array_like, shape (3, 2)
        Reflector positions R_1, R_2, R_3 [m].
    p : array_like, shape (2,)
        True position of the laser head centre P [m].
    psi : float
        True heading ψ [rad].
    heading_error : float
        δ = ψ̂ − ψ, the error of the odometric heading estimate [rad].

    Returns
    -------
    dict
        ``bearings`` (3,) [rad]; ``directions`` (3,) Φ̂_i = ψ̂ + θ_i [rad]; ``triangle``
        (3,) complex, the error-triangle vertices T_01, T_02, T_12 (pairs of lines); ``centres``
        (3,) complex, C_01, C_02, C_12; ``ratio`` = √(A_e/A_c) (2) and ``expected_ratio`` =
        2|sin δ| (1); ``fix`` (x, y, ψ, status) of the absolute-angle method started from ψ̂;
        ``critical`` (centre, radius) of the triple's critical circle.
    """
    r = np.asarray(reflectors, dtype=float)
    if r.shape != (3, 2):
        raise input_error(None, "reflectors", r.shape, "shape (3, 2)")
    pz = complex(p[0], p[1])
    theta = _true_bearings(r, np.asarray(p, dtype=float), psi)
    phi = psi + heading_error + theta
    rz = r[:, 0] + 1j * r[:, 1]
    dz = np.exp(1j * phi)
    pairs = ((0, 1), (0, 2), (1, 2))
    tri = np.array([_line_intersection(rz[i], dz[i], rz[j], dz[j]) for i, j in pairs])
    centres = circle_centres(r[None], theta[None])[0]
    a_e, a_c = abs(_area(tri)), abs(_area(centres))
    fix = triangulate_one("absolute", r, theta, heading=psi + heading_error)
    return {
        "bearings": theta,
        "directions": phi,
        "triangle": tri,
        "centres": centres,
        "ratio": float(np.sqrt(a_e / a_c)) if a_c > 0 else float("nan"),
        "expected_ratio": float(2.0 * abs(np.sin(heading_error))),
        "fix": fix,
        "p": pz,
        "critical": critical_circle(r),
    }


def accuracy_study(
    reflectors,
    p,
    *,
    robot=None,
    samples=16,
    sigma_heading=None,
    jitter=0.0,
    methods=("absolute", "relative", "total", "hybrid"),
    seed=0,
):
    """Monte Carlo position error of each triangulation method at N head positions.

    Every sample draws a heading ψ uniformly in [−π, π) and a position dither within ±5 mm
    (so that the encoder's floor quantisation is not a deterministic function of the pose,
    SPEC §7.5), quantises the true bearings to counts, adds the localizer's Δ/2, and gives the
    methods that need one an odometric heading ψ + N(0, σ_ψ).

    Parameters
    ----------
    reflectors : array_like, shape (N, 3, 2) or (3, 2)
        The triple used at each position [m].
    p : array_like, shape (N, 2)
        Nominal head centres P [m].
    robot : tricycle_workbench.plant.robot.Robot, optional
        Encoder counts (default robot).
    samples : int
        Monte Carlo samples per position.
    sigma_heading : float, optional
        Odometric heading error σ_ψ [rad] (default
        :data:`tricycle_workbench.validation.localizer.covariance.HEADING_SIGMA`).
    jitter : float
        Extra Gaussian bearing noise [rad] (SPEC §9 default model: 5e-5).
    methods : sequence of str
        Methods of :func:`tricycle_workbench.validation.localizer.triangulate`.
    seed : int
        Random seed.

    Returns
    -------
    dict
        ``rms`` {method: (N,) RMS position error [m] (NaN where fewer than half the samples
        gave a fix)}, ``fix_rate`` {method: (N,) fraction of samples with a fix},
        ``floor`` (N,) linearised DRMS of an exact fix [m] (inf on the critical circle),
        ``fallback`` (N,) predicted DRMS of the odometric-heading fallback [m],
        ``sigma_bearing`` [rad].
    """
    robot = default_robot() if robot is None else robot
    sigma_heading = HEADING_SIGMA if sigma_heading is None else float(sigma_heading)
    p = np.atleast_2d(np.asarray(p, dtype=float))
    n = p.shape[0]
    r = np.broadcast_to(np.asarray(reflectors, dtype=float), (n, 3, 2))
    rng = np.random.default_rng(seed)
    delta = 2.0 * np.pi / robot.encoder_counts
    pp = np.repeat(p, samples, axis=0) + rng.uniform(-0.005, 0.005, (n * samples, 2))
    rr = np.repeat(r, samples, axis=0)
    psi = rng.uniform(-np.pi, np.pi, n * samples)
    theta = np.mod(_true_bearings(rr, pp, psi), 2.0 * np.pi)
    if jitter:
        theta = theta + rng.normal(0.0, jitter, theta.shape)
    meas = np.floor(np.mod(theta, 2.0 * np.pi) / delta) * delta + 0.5 * delta
    heading = psi + rng.normal(0.0, sigma_heading, psi.shape)
    sigma_b = float(np.hypot(quantisation_sigma(robot.encoder_counts), jitter))
    rms, rate = {}, {}
    for method in methods:
        kw = {"heading": heading} if method in ("absolute", "hybrid") else {}
        if method in ("absolute", "hybrid"):
            kw.update(sigma_bearing=sigma_b, sigma_heading=sigma_heading)
        x, y, _, status = triangulate(method, rr, meas, **kw)
        ok = is_fix(status).reshape(n, samples)
        e2 = ((x - pp[:, 0]) ** 2 + (y - pp[:, 1]) ** 2).reshape(n, samples)
        count = ok.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            m = np.where(ok, e2, 0.0).sum(axis=1) / count
        rms[method] = np.where(count >= samples / 2, np.sqrt(m), np.nan)
        rate[method] = count / samples
    floor = drms(fix_covariance(r, p, sigma_b))
    fallback = drms(fallback_covariance(r, p, sigma_b, sigma_heading))
    return {
        "rms": rms,
        "fix_rate": rate,
        "floor": floor,
        "fallback": fallback,
        "sigma_bearing": sigma_b,
    }


def accuracy_maps(
    reflector_map,
    triple=None,
    *,
    robot=None,
    spacing=0.5,
    margin=0.25,
    samples=8,
    sigma_heading=None,
    jitter=0.0,
    seed=0,
    extent=None,
):
    """:func:`accuracy_study` on a grid of head positions over the lab.

    Parameters
    ----------
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap
    triple : sequence of 3 int or None
        Indices of a fixed triple (its critical circle shows in the maps); ``None`` = at every
        grid point the triple of least predicted error
        (:func:`validation.localizer.covariance.best_triples`, as the dynamic localizer).
    robot : tricycle_workbench.plant.robot.Robot, optional
    spacing : float
        Grid spacing [m].
    margin : float
        Distance kept from the bounding box of the reflectors [m].
    samples, sigma_heading, jitter, seed
        As :func:`accuracy_study`.
    extent : (xmin, xmax, ymin, ymax), optional
        Grid extent [m]; default the reflectors' bounding box.

    Returns
    -------
    dict
        ``x`` (nx,), ``y`` (ny,) [m], ``triple`` (3,) or None, ``rms`` {method: (ny, nx)},
        ``floor`` and ``fallback`` (ny, nx) [m], ``reflectors`` (M, 2).
    """
    xy = np.asarray(reflector_map.xy, dtype=float)
    if extent is None:
        extent = (xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max())
    x = np.arange(extent[0] + margin, extent[1] - margin + 1e-9, spacing)
    y = np.arange(extent[2] + margin, extent[3] - margin + 1e-9, spacing)
    gx, gy = np.meshgrid(x, y)
    p = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    d = np.linalg.norm(xy[None] - p[:, None], axis=-1)
    keep = np.all(d > 0.3, axis=1)  # a reflector at the grid point: no bearing
    if triple is None:
        idx, _ = best_triples(xy, p)
        r = xy[np.maximum(idx, 0)]
    else:
        r = np.broadcast_to(xy[list(triple)], (p.shape[0], 3, 2))
    study = accuracy_study(
        r[keep],
        p[keep],
        robot=robot,
        samples=samples,
        sigma_heading=sigma_heading,
        jitter=jitter,
        seed=seed,
    )

    def grid(values):
        out = np.full(p.shape[0], np.nan)
        out[keep] = values
        return out.reshape(gx.shape)

    return {
        "x": x,
        "y": y,
        "triple": None if triple is None else tuple(int(i) for i in triple),
        "rms": {k: grid(v) for k, v in study["rms"].items()},
        "floor": grid(study["floor"]),
        "fallback": grid(study["fallback"]),
        "reflectors": xy,
        "ids": tuple(reflector_map.ids),
    }


def critical_circle_profile(
    reflectors,
    *,
    through=None,
    offsets=None,
    robot=None,
    samples=64,
    sigma_heading=None,
    jitter=0.0,
    seed=0,
):
    """:func:`accuracy_study` along a radial line that crosses a triple's critical circle.

    Parameters
    ----------
    reflectors : array_like, shape (3, 2)
        The triple [m].
    through : array_like, shape (2,), optional
        A point of the critical circle the line crosses (default: the point of the circle
        midway between the first two reflectors, on the far side of the third).
    offsets : array_like, optional
        Signed distances from the circle along the inward normal [m] (default ±1 m).
    robot, samples, sigma_heading, jitter, seed
        As :func:`accuracy_study`.

    Returns
    -------
    dict
        ``offset`` (K,) [m], ``p`` (K, 2), and the entries of :func:`accuracy_study`.
    """
    r = np.asarray(reflectors, dtype=float)
    centre, radius = critical_circle(r)
    if not np.isfinite(radius):
        raise input_error(None, "reflectors", "collinear", "a triple with a critical circle")
    if through is None:
        a0 = np.arctan2(*(r[0] - centre)[::-1])
        a1 = np.arctan2(*(r[1] - centre)[::-1])
        mid = np.angle(np.exp(1j * a0) + np.exp(1j * a1))
        a2 = np.arctan2(*(r[2] - centre)[::-1])
        if abs(np.angle(np.exp(1j * (mid - a2)))) < np.pi / 2:
            mid += np.pi
        through = centre + radius * np.array([np.cos(mid), np.sin(mid)])
    through = np.asarray(through, dtype=float)
    normal = (centre - through) / np.linalg.norm(centre - through)
    offsets = np.linspace(-1.0, 1.0, 81) if offsets is None else np.asarray(offsets, dtype=float)
    p = through[None] + offsets[:, None] * normal[None]
    out = accuracy_study(
        r, p, robot=robot, samples=samples, sigma_heading=sigma_heading, jitter=jitter, seed=seed
    )
    out.update(offset=offsets, p=p)
    return out


def dynamic_consistency(
    robot,
    reflector_map,
    speeds,
    *,
    duration=None,
    distance=6.0,
    start=(3.0, 3.0, 0.0),
    runs=4,
    errors=None,
    seed=0,
    methods=("hybrid",),
    ekf=False,
):
    """Consistent versus inconsistent triangulation on straight drives at several speeds.

    For each speed the vehicle starts at rest at ``start`` (pose of O), accelerates at the
    robot's limit and drives straight (``plant.simulate.simulate``, N = ``runs`` runs with
    random head phases); its detections and odometry are fed to a
    :class:`validation.localizer.dynamic.DynamicLocalizer` with bearing propagation
    (consistent, SPEC §7.3) and without (the raw bearings of the last sweep treated as
    simultaneous). The estimate is compared with the truth at every control instant.

    Parameters
    ----------
    robot : tricycle_workbench.plant.robot.Robot
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap
    speeds : sequence of float
        Cruise speeds [m/s] (> 0).
    duration : float, optional
        Drive duration [s]; default the time to cover ``distance`` at each speed plus the
        acceleration, at most 20 s.
    distance : float
        Distance driven when ``duration`` is not given [m].
    start : (x, y, psi)
        Initial pose of O [m, m, rad].
    runs : int
        Runs per speed.
    errors : tricycle_workbench.plant.error_model.ErrorModel, optional
        Default: ideal (quantisation only), so that the difference is the motion itself.
    seed : int
    methods : sequence of str
        Triangulation methods of the localizer.
    ekf : bool
        Also run :class:`validation.localizer.ekf.EKFLocalizer` (one bearing update per
        detection; the paper's future work (b)), key ``"ekf"``.

    Returns
    -------
    dict
        ``speeds`` (S,), and for each key ``"<method>/consistent"``,
        ``"<method>/inconsistent"`` (and ``"ekf"``): ``rms`` (S,) RMS position error of O
        over the drive after the first 0.5 s [m], ``max`` (S,) [m], ``heading_rms`` (S,)
        [rad].
    """
    speeds = np.asarray(speeds, dtype=float)
    if np.any(speeds <= 0):
        raise input_error(None, "speeds", speeds.tolist(), "speeds > 0")
    out = {"speeds": speeds}
    rng = np.random.default_rng(seed)
    results = {}
    for k, v in enumerate(speeds):
        acc = robot.accel_max or np.inf
        t_end = duration if duration is not None else min(20.0, distance / v + v / acc)
        t_end = robot.control_period * np.ceil(t_end / robot.control_period)
        cmd = CommandSeries(t=np.array([0.0, t_end]), v=np.array([v, v]), u=np.zeros(2))
        log = simulate(
            robot,
            reflector_map,
            cmd,
            (*start, 0.0),
            errors=errors,
            seed=seed + k,
            n=runs,
            head_phase=rng.uniform(0, 2 * np.pi, runs),
        )
        setups = [
            (f"{method}/{label}", DynamicLocalizer, LocalizerConfig(method=method, compensate=comp))
            for method in methods
            for label, comp in (("consistent", True), ("inconsistent", False))
        ]
        if ekf:
            setups.append(("ekf", EKFLocalizer, LocalizerConfig(method="ekf")))
        for key, cls, config in setups:
            x, y, psi, _, _ = _localize(robot, reflector_map, log, cls, config)
            use = log.t[1:] > 0.5
            e = np.hypot(x - log.x[1:], y - log.y[1:])[use]
            ep = np.angle(np.exp(1j * (psi - log.psi[1:])))[use]
            res = results.setdefault(key, {"rms": [], "max": [], "heading_rms": []})
            res["rms"].append(float(np.sqrt(np.mean(e**2))))
            res["max"].append(float(np.max(e)))
            res["heading_rms"].append(float(np.sqrt(np.mean(ep**2))))
    for key, res in results.items():
        out[key] = {name: np.asarray(vals) for name, vals in res.items()}
    return out


def _localize(robot, reflector_map, log, cls, config, hold="zoh"):
    """Run one localizer over an open-loop log: estimates at the control instants t[1:].

    ``hold``: the odometry sample of each control instant held over the next period
    (``"zoh"``), or the line through the samples at both ends of the period, the detections
    being processed at its end (``"linear"``, the closed-loop harness's default).

    Returns x, y, psi (K, N) [m, m, rad], cov (K, N, 3, 3) and status (K, N).
    """
    det = log.detections
    runs = log.x.shape[1]
    loc = cls(robot, reflector_map, runs, config)
    loc.reset(log.x[0], log.y[0], log.psi[0], t=0.0)
    loc.set_odometry(log.v_meas[0], log.gamma_meas[0])
    xs, ys, ps, covs, sts = [], [], [], [], []
    for i in range(len(log.t) - 1):
        t0, t1 = log.t[i], log.t[i + 1]
        if hold == "linear":
            loc.set_odometry_ramp(
                t0, log.v_meas[i], log.gamma_meas[i], t1, log.v_meas[i + 1], log.gamma_meas[i + 1]
            )
        else:
            loc.set_odometry(log.v_meas[i], log.gamma_meas[i])
        sel = (det.t > t0) & (det.t <= t1)
        if np.any(sel):
            loc.process(det.run[sel], det.t[sel], det.bearing[sel])
        loc.propagate(t1)
        est = loc.estimate()
        xs.append(est.x)
        ys.append(est.y)
        ps.append(est.psi)
        covs.append(est.cov)
        sts.append(est.status)
    return tuple(np.asarray(a) for a in (xs, ys, ps, covs, sts))


#: Drives of :func:`estimator_comparison`: (kind, cruise speed of C [m/s]).
COMPARISON_DRIVES = (("straight", 0.2), ("arc", 0.2), ("straight", 1.0), ("arc", 1.0))
#: Estimators of :func:`estimator_comparison`: name -> (localizer class, method, solver).
ESTIMATORS = {
    "triangulation": (DynamicLocalizer, "hybrid", "triple"),
    "lsq": (DynamicLocalizer, "hybrid", "lsq"),
    "ekf": (EKFLocalizer, "ekf", "triple"),
}
#: The paper's track for C (SPEC §8, ``plant.paths.paper_track``): start, arc radius [m].
_TRACK_START_C = (8.0, 4.0)
_TRACK_RADIUS = 1.24
_TRACK_LENGTH = 0.5 * np.pi * _TRACK_RADIUS + 3.0


def _time_to_cover(s, speed, acc):
    """Time for C to cover s [m] from rest, accelerating at ``acc`` to ``speed`` [s]."""
    ramp = speed / acc
    if s < 0.5 * speed * ramp:
        return float(np.sqrt(2.0 * s / acc))
    return float(ramp + (s - 0.5 * speed * ramp) / speed)


def _drive(robot, kind, speed, length):
    """Open-loop commands and initial pose of O for one drive of :func:`estimator_comparison`.

    ``straight``: C from the paper track's start (8, 4), heading +x. ``arc``: the paper's track
    driven open loop — C on its path's start tangent with the steering angle of the 1.24 m arc,
    held for the quarter turn, then steered back to straight in whole control periods at most
    at the robot's rate limit. C covers ``length`` [m] after accelerating from rest at the
    robot's limit.
    """
    acc = robot.accel_max or np.inf
    period = robot.control_period
    t_end = period * np.ceil(_time_to_cover(length, speed, acc) / period)
    cx, cy = _TRACK_START_C
    if kind == "straight":
        cmd = CommandSeries(t=np.array([0.0, t_end]), v=np.full(2, speed), u=np.zeros(2))
        return cmd, (cx - robot.wheelbase, cy, 0.0, 0.0)
    if not robot.wheelbase / _TRACK_RADIUS < np.sin(robot.steer_max):
        raise input_error(None, "drives", kind, "a robot that can steer C on the 1.24 m arc")
    # C's path heads +x: the chassis heads ψ = −γ (SPEC §4.3: ξ_ref = −γ_ref)
    gamma = float(np.arcsin(robot.wheelbase / _TRACK_RADIUS))
    x0, y0 = cx - robot.wheelbase * np.cos(-gamma), cy - robot.wheelbase * np.sin(-gamma)
    t_arc = period * round(_time_to_cover(0.5 * np.pi * _TRACK_RADIUS, speed, acc) / period)
    if t_arc >= t_end:
        cmd = CommandSeries(t=np.array([0.0, t_end]), v=np.full(2, speed), u=np.zeros(2))
    else:  # back to straight in whole control periods, at most at the rate limit
        k = int(np.ceil(gamma / (robot.steer_rate_max * period) - 1e-9))
        t_back = min(t_arc + k * period, t_end)
        t = np.unique([0.0, t_arc, t_back, t_end])
        u = np.where(t == t_arc, -gamma / (k * period), 0.0)
        cmd = CommandSeries(t=t, v=np.full(t.size, speed), u=u)
    return cmd, (float(x0), float(y0), -gamma, gamma)


def _true_pose_at(log, run, t):
    """True pose of O at detection times: cubic Hermite in position, linear in heading."""
    period = log.t[1] - log.t[0]
    i = np.clip(np.floor(t / period).astype(np.int64), 0, len(log.t) - 2)
    s = (t - log.t[i]) / period
    h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
    h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
    out = []
    for k in (i, i + 1):
        v_o = log.v[k, run] * np.cos(log.gamma[k, run])  # speed of O
        out.append((log.x[k, run], log.y[k, run], log.psi[k, run], v_o))
    (x0, y0, p0, v0), (x1, y1, p1, v1) = out
    x = h00 * x0 + h10 * period * v0 * np.cos(p0) + h01 * x1 + h11 * period * v1 * np.cos(p1)
    y = h00 * y0 + h10 * period * v0 * np.sin(p0) + h01 * y1 + h11 * period * v1 * np.sin(p1)
    return x, y, p0 + s * wrap_angle(p1 - p0)


def _bearing_errors(robot, reflector_map, log):
    """Error of every associated reading (plus Δ/2) against the map bearing from the true pose.

    Returns the errors (K,) [rad] and, per detection, the run, the reflector and the time.
    """
    det = log.detections
    keep = det.reflector >= 0
    run, refl, t = det.run[keep], det.reflector[keep], det.t[keep]
    x, y, psi = _true_pose_at(log, run, t)
    p = robot.laser_offset
    xy = np.asarray(reflector_map.xy, dtype=float)[refl]
    theta = np.arctan2(xy[:, 1] - y - p * np.sin(psi), xy[:, 0] - x - p * np.cos(psi)) - psi
    z = det.bearing[keep] + 0.5 * robot.encoder_resolution
    return wrap_angle(z - theta), run, refl, t


def _bearing_summary(err, run, refl, t):
    """Mean, std, excess kurtosis and the correlation of the error of a reflector's reading
    with its reading one revolution later (0 for white noise)."""
    order = np.lexsort((t, refl, run))
    e, key = err[order], (run[order] * 100003 + refl[order])
    same = key[1:] == key[:-1]
    a, b = e[:-1][same], e[1:][same]
    c = e - e.mean()
    return {
        "mean": float(e.mean()),
        "std": float(e.std()),
        "rms": float(np.sqrt(np.mean(e**2))),
        "excess_kurtosis": float(np.mean(c**4) / np.mean(c**2) ** 2 - 3.0),
        "revolution_correlation": float(np.corrcoef(a, b)[0, 1]) if a.size > 2 else float("nan"),
    }


def _anees(nees, runs, dof):
    """Run-averaged NEES (K, N) against the two-sided 95 % bounds χ²_{dof·N}(0.025, 0.975)/N."""
    lo, hi = chi2.ppf([0.025, 0.975], dof * runs) / runs
    per_instant = nees.mean(axis=1)
    anees = float(per_instant.mean())
    verdict = "consistent" if lo <= anees <= hi else ("optimistic" if anees > hi else "pessimistic")
    inside = float(np.mean((per_instant >= lo) & (per_instant <= hi)))
    return anees, (float(lo), float(hi)), inside, verdict


def _mahalanobis(err, cov):
    """eᵀΣ⁻¹e of samples (K, N, d); ``inf`` where Σ is singular (it claims a zero spread)."""
    ok = np.linalg.det(cov) > 0.0
    safe = np.where(ok[..., None, None], cov, np.eye(cov.shape[-1]))
    val = np.einsum("kni,kni->kn", err, np.linalg.solve(safe, err[..., None])[..., 0])
    return np.where(ok, val, np.inf)


def _consistency(err, cov, runs):
    """NEES of the pose and of the position, and coverage, for error samples (K, N, 3)."""
    nees, d2 = _mahalanobis(err, cov), _mahalanobis(err[..., :2], cov[..., :2, :2])
    out = {"nees_median": float(np.median(nees))}
    for key, val, dof in (("nees", nees, 3), ("nees_position", d2, 2)):
        anees, bounds, inside, verdict = _anees(val, runs, dof)
        out[f"{key}_mean"] = anees
        out[f"{key}_bounds"] = bounds
        out[f"{key}_inside"] = inside
        out["verdict" if dof == 3 else "verdict_position"] = verdict
    out["coverage95"] = float(np.mean(d2 <= chi2.ppf(0.95, 2)))
    return out


def _error_stats(err, psi_true):
    """Mean, p95 and max of the 2-D position, lateral and heading errors (K, N, 3)."""
    pos = np.hypot(err[..., 0], err[..., 1])
    lat = np.abs(-err[..., 0] * np.sin(psi_true) + err[..., 1] * np.cos(psi_true))
    head = np.abs(err[..., 2])
    out = {}
    for name, e in (("position", pos), ("lateral", lat), ("heading", head)):
        out[f"{name}_mean"] = float(e.mean())
        out[f"{name}_p95"] = float(np.percentile(e, 95))
        out[f"{name}_max"] = float(e.max())
    return out


def estimator_comparison(
    robot,
    reflector_map,
    errors,
    *,
    drives=COMPARISON_DRIVES,
    length=_TRACK_LENGTH,
    runs=20,
    seed=0,
    estimators=tuple(ESTIMATORS),
    config=None,
    sigma_bearing=None,
    warmup=1.0,
    samples=False,
):
    """Consistent triangulation, least squares and EKF on the same drives, and their covariance.

    Each drive (open loop, :func:`tricycle_workbench.plant.simulate.simulate`, ``runs`` runs
    with random head phases) is simulated once and its detections and odometry are fed to
    every estimator (common random numbers): ``triangulation`` (the dynamic localizer, best
    triple), ``lsq`` (the same, refined by least squares on every fresh bearing) and ``ekf``.
    At every control instant after ``warmup`` the estimate of O is compared with the truth,
    and the error e = (x̂ − x, ŷ − y, ψ̂ − ψ) with the estimator's own reported covariance Σ:
    NEES eᵀΣ⁻¹e (χ² with 3 degrees of freedom when the covariance is right) and the coverage
    of the reported 95 % position ellipse. The verdict compares the average NEES (mean over
    runs per instant, then over instants) with the two-sided 95 % χ² bounds of a mean of
    ``runs`` values, χ²₃ₙ(0.025, 0.975)/N.

    Parameters
    ----------
    robot : tricycle_workbench.plant.robot.Robot
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap
    errors : tricycle_workbench.plant.error_model.ErrorModel
        Odometry and goniometer errors of the simulation (``ground_truth`` is not used).
    drives : sequence of (str, float)
        ``("straight" | "arc", speed of C [m/s])``; ``arc`` is the paper's track (the 1.24 m
        arc of C, a quarter turn, then straight) driven open loop from its start.
    length : float
        Distance covered by C per drive [m] (default the paper's track, 4.95 m).
    runs : int
        Runs per drive.
    seed : int
        Seed of the first drive (drive k uses ``seed + k``).
    estimators : sequence of str
        Keys of :data:`ESTIMATORS`.
    config : tricycle_workbench.validation.localizer.dynamic.LocalizerConfig, optional
        Base settings of every estimator (its ``method`` and ``solver`` are replaced).
    sigma_bearing : None, float or "matched"
        Bearing noise the estimators assume [rad]: ``None`` = the config's; ``"matched"`` = the
        RMS of the actual errors of the drives' readings (every source included, measured
        against the true pose and the map). When it differs from the config's, ``max_fix_drms``
        is scaled by the same factor so that the same geometries pass the filter.
    warmup : float
        Instants before this time are not scored [s].
    samples : bool
        Also return, per drive and estimator, ``error`` (K, N, 3) and ``cov`` (K, N, 3, 3).

    Returns
    -------
    dict
        ``sigma_bearing`` [rad] assumed; ``bearing_error`` (the readings' ``mean``, ``std``,
        ``rms`` [rad], ``excess_kurtosis`` [-] and ``revolution_correlation`` [-], pooled over
        the drives); ``drives`` {label ``"<kind>@<speed>"``: {estimator: stats}} and ``all``
        {estimator: stats pooled over the drives}. Stats: ``position_*``, ``lateral_*``
        (across the true heading) [m] and ``heading_*`` [rad] as ``_mean``, ``_p95``,
        ``_max`` of the absolute error; ``nees_mean``, ``nees_median``, ``nees_bounds`` (lo,
        hi), ``nees_inside`` (fraction of instants whose run-averaged NEES is inside) and
        ``verdict`` (``"consistent"``, ``"optimistic"``: covariance too small,
        ``"pessimistic"``) of the pose (3 degrees of freedom); ``nees_position_mean``,
        ``nees_position_bounds``, ``nees_position_inside`` and ``verdict_position`` of the
        position alone (2 degrees of freedom); ``coverage95`` (fraction of samples inside the
        reported 95 % position ellipse).
    """
    for name in estimators:
        if name not in ESTIMATORS:
            raise input_error(None, "estimators", name, " | ".join(ESTIMATORS))
    for kind, speed in drives:
        if kind not in ("straight", "arc") or not speed > 0:
            raise input_error(None, "drives", (kind, speed), "('straight' | 'arc', speed > 0)")
    config = LocalizerConfig() if config is None else config
    rng = np.random.default_rng(seed)
    logs = []
    for k, (kind, speed) in enumerate(drives):
        cmd, initial = _drive(robot, kind, speed, length)
        phase = rng.uniform(0, 2 * np.pi, runs)
        log = simulate(
            robot, reflector_map, cmd, initial, errors=errors, seed=seed + k, n=runs,
            head_phase=phase,
        )  # fmt: skip
        logs.append(log)
    parts = [_bearing_errors(robot, reflector_map, log) for log in logs]
    err, run, refl, t = (np.concatenate([p[i] for p in parts]) for i in range(4))
    drive = np.repeat(np.arange(len(parts)), [p[0].size for p in parts])
    bearing = _bearing_summary(err, drive * runs + run, refl, t)  # runs of every drive apart
    assumed = DynamicLocalizer(robot, reflector_map, 1, config).sigma_bearing
    if sigma_bearing is not None:
        sigma = bearing["rms"] if sigma_bearing == "matched" else float(sigma_bearing)
        config = replace(
            config, sigma_bearing=sigma, max_fix_drms=config.max_fix_drms * sigma / assumed
        )
        assumed = sigma
    out = {"sigma_bearing": assumed, "bearing_error": bearing, "drives": {}, "all": {}}
    pooled = {name: ([], [], []) for name in estimators}
    for (kind, speed), log in zip(drives, logs, strict=True):
        label = f"{kind}@{speed:g}"
        out["drives"][label] = {}
        use = log.t[1:] > warmup
        psi_true = log.psi[1:][use]
        for name in estimators:
            cls, method, solver = ESTIMATORS[name]
            x, y, psi, cov, _ = _localize(
                robot,
                reflector_map,
                log,
                cls,
                replace(config, method=method, solver=solver),
                hold="linear",
            )
            dpsi = wrap_angle(psi - log.psi[1:])
            err = np.stack([x - log.x[1:], y - log.y[1:], dpsi], axis=-1)[use]
            cov = cov[use]
            stats = {**_error_stats(err, psi_true), **_consistency(err, cov, runs)}
            if samples:
                stats.update(error=err, cov=cov)
            out["drives"][label][name] = stats
            for acc, val in zip(pooled[name], (err, cov, psi_true), strict=True):
                acc.append(val)
    for name, (errs, covs, psis) in pooled.items():
        err, cov = np.concatenate(errs), np.concatenate(covs)
        out["all"][name] = {
            **_error_stats(err, np.concatenate(psis)),
            **_consistency(err, cov, runs),
        }
    return out
