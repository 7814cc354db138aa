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
  propagation of the bearings (consistent versus inconsistent triangulation, SPEC §7.3).

Every study returns plain numbers and arrays (dicts), no figure. No triangulation is
implemented here: the methods come from :mod:`tricycle_workbench.validation.localizer`.
"""

import numpy as np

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
    "accuracy_maps",
    "accuracy_study",
    "critical_circle",
    "critical_circle_profile",
    "dynamic_consistency",
    "error_triangle",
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
        det = log.detections
        setups = [
            (f"{method}/{label}", DynamicLocalizer, LocalizerConfig(method=method, compensate=comp))
            for method in methods
            for label, comp in (("consistent", True), ("inconsistent", False))
        ]
        if ekf:
            setups.append(("ekf", EKFLocalizer, LocalizerConfig(method="ekf")))
        for key, cls, config in setups:
            loc = cls(robot, reflector_map, runs, config)
            loc.reset(log.x[0], log.y[0], log.psi[0], t=0.0)
            ex, ey, ep = [], [], []
            for i in range(len(log.t) - 1):
                t0, t1 = log.t[i], log.t[i + 1]
                loc.set_odometry(log.v_meas[i], log.gamma_meas[i])
                sel = (det.t > t0) & (det.t <= t1)
                if np.any(sel):
                    loc.process(det.run[sel], det.t[sel], det.bearing[sel])
                loc.propagate(t1)
                est = loc.estimate()
                ex.append(est.x - log.x[i + 1])
                ey.append(est.y - log.y[i + 1])
                ep.append(np.angle(np.exp(1j * (est.psi - log.psi[i + 1]))))
            use = log.t[1:] > 0.5
            e = np.hypot(np.asarray(ex), np.asarray(ey))[use]
            res = results.setdefault(key, {"rms": [], "max": [], "heading_rms": []})
            res["rms"].append(float(np.sqrt(np.mean(e**2))))
            res["max"].append(float(np.max(e)))
            res["heading_rms"].append(float(np.sqrt(np.mean(np.asarray(ep)[use] ** 2))))
    for key, res in results.items():
        out[key] = {name: np.asarray(vals) for name, vals in res.items()}
    return out
