"""Dynamic (consistent) laser localization of N independent vehicles (SPEC §7.3), vectorised.

Owns the localizer that turns a stream of single detections plus odometry into poses with a
health record: bearing/range propagation, data association, best-triple (or least-squares)
triangulation, dead reckoning and its covariance, the fail-safe flag, and the inconsistent
baseline. The EKF variant (:mod:`validation.localizer.ekf`) shares this class's bookkeeping.

Model
-----
Every reflector i of the map keeps its last bearing θ_i (chassis frame, at P) and range d_i.
Between detections both are propagated with the odometry sample held (v, γ): the motion of
the chassis over dt is the exact arc of SPEC §2, and the reflector's position relative to P
is carried into the new chassis frame, which is the exact solution of
θ̇_i = −ω + (u_x sin θ_i − u_y cos θ_i)/d_i, ḋ_i = −(u_x cos θ_i + u_y sin θ_i)
for constant v, γ. At a detection: propagate to its time, associate it with the reflector
whose predicted bearing (from the dead-reckoned pose) is nearest, within a gate of
``gate_sigma`` predicted standard deviations (at least ``gate_min``) and the laser's range
limits; otherwise reject it. Replace that reflector's bearing (adding Δ/2 for the floor
quantisation, SPEC §5) and set its range from the current estimate. If at least three
reflectors have bearings younger than ``max_age``, triangulate with the triple of least
predicted error (:func:`validation.localizer.covariance.best_triples`, the hybrid's
prediction with the current heading uncertainty) — or, with ``solver="lsq"`` and four or more,
refine that fix by Gauss–Newton on all fresh bearings — and reset dead reckoning to the fix
(all ranges recomputed from it). Fewer than three fresh bearings: dead reckoning, flagged.
``compensate=False`` is the inconsistent baseline: bearings are not propagated, the raw
readings of the last sweep are triangulated as if taken at one pose.

Vectorised API (the closed-loop harness runs N vehicles at once)
-----------------------------------------------------------------
State arrays have a leading axis N (one row per independent run). A run is advanced only
where a boolean ``mask`` (N,) is true; time may differ between runs::

    loc = DynamicLocalizer(robot, reflector_map, n, LocalizerConfig())
    loc.reset(x0, y0, psi0, t=0.0)            # pose of O, (N,) or scalars
    loc.set_odometry(v_meas, gamma_meas)      # odometry sample, held until the next one
    loc.propagate(t)                          # dead reckoning to time t (scalar or (N,))
    st = loc.update(mask, t, bearing)         # at most ONE detection per run; runs
                                              # outside mask untouched; returns (N,) status
    est = loc.estimate()                      # Estimate: pose of O, status, health, cov
    out = loc.process(run, t, bearing)        # a batch of detections sorted by (run, t):
                                              # processed rank by rank, one row per detection

``update`` propagates the masked runs from their own time to ``t`` first.
:func:`tricycle_workbench.validation.localizer.sequence.make_localizer` returns this class or
the EKF (``config.method == "ekf"``), with the same interface;
:func:`~tricycle_workbench.validation.localizer.sequence.localize_sequence` is the sequential
wrapper of one vehicle's logs (the path of ``tricycle localize``). Typical loop of the
harness: at every control instant ``set_odometry`` with the new sample, ``process`` the
detections of the next control period, ``propagate`` to the next instant, read ``estimate``.

Statuses of an estimate (``EST_NAMES``): ``EST_FIX`` (a fix at this detection),
``EST_CRITICAL`` (a fix inside the critical-circle band: heading from odometry),
``EST_DEAD_RECKONING`` (no fix: fewer than three fresh bearings, or a failed triangulation),
``EST_REJECTED`` (the detection was not associated, or its fix failed the consistency gate),
``EST_REACQUIRED`` (the pose was re-acquired from the map at this detection, see below).

Reliability (issue 11)
----------------------
*Odometry check.* Every sample given to :meth:`DynamicLocalizer.set_odometry` (or
:meth:`~DynamicLocalizer.set_odometry_ramp`) is checked against the robot's limits
(:mod:`validation.localizer.guard`: speed, steering angle, acceleration and steering rate
against the last accepted sample, with a margin); a rejected sample is replaced by the last
accepted one and counted in :attr:`Estimate.odometry_rejected`. A non-finite or absurd sample
never reaches the dead reckoning.

*Re-acquisition.* Every detection's raw reading is kept for a revolution with the
dead-reckoned head pose it was taken at. When a run has had no fix for ``reacquire_after``
(default one head revolution) while at least three of its detections were rejected (by the
association gate or the fix gate: a persistently large innovation), the pose is searched from
the map without reflector ids (:func:`validation.localizer.reacquire.reacquire`: reflector
triples consistent with the bearings, the dead-reckoned pose as the prior, every reading of
the revolution checked against the association gate). A pose found that differs from the dead
reckoning by more than the fix gate (or ``gate_min`` in heading) replaces it: the matched
readings become the stored bearings, the estimate's status is ``EST_REACQUIRED`` and
:attr:`Estimate.reacquisitions` counts it; later detections go through the normal association
and fix gates. A failed search is retried every half revolution.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from tricycle_workbench.core.angles import wrap_angle, wrap_scalar
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.jit import kernel
from tricycle_workbench.plant.vehicle import arc
from tricycle_workbench.validation.localizer import STATUS_CRITICAL, is_fix, triangulate
from tricycle_workbench.validation.localizer.covariance import (
    bearing_gradients,
    best_triples,
    fallback_covariance,
    fix_covariance_row,
    quantisation_sigma,
)
from tricycle_workbench.validation.localizer.guard import OdometryLimits, plausible
from tricycle_workbench.validation.localizer.reacquire import reacquire

__all__ = [
    "EST_CRITICAL",
    "EST_DEAD_RECKONING",
    "EST_FIX",
    "EST_NAMES",
    "EST_REACQUIRED",
    "EST_REJECTED",
    "DetectionResults",
    "DynamicLocalizer",
    "Estimate",
    "LocalizerConfig",
]

EST_FIX = 0
EST_CRITICAL = 1
EST_DEAD_RECKONING = 2
EST_REJECTED = 3
EST_REACQUIRED = 4
EST_NAMES = {
    EST_FIX: "fix",
    EST_CRITICAL: "critical-circle",
    EST_DEAD_RECKONING: "dead-reckoning",
    EST_REJECTED: "rejected",
    EST_REACQUIRED: "reacquired",
}
_METHODS = ("absolute", "relative", "total", "hybrid")


@dataclass(frozen=True)
class LocalizerConfig:
    """Settings of the dynamic localizer (defaults match SPEC §5, §7.3 and §9).

    Parameters
    ----------
    method : str
        Triangulation method: ``"hybrid"`` (default), ``"absolute"``, ``"relative"``,
        ``"total"``.
    solver : str
        ``"triple"`` (best triple by predicted error) or ``"lsq"`` (Gauss–Newton on every
        fresh bearing, started from the best triple, when four or more are fresh).
    compensate : bool
        Propagate bearings with odometry (consistent triangulation); False = the
        inconsistent baseline.
    quantisation_correction : bool
        Add Δ/2 to every reading (the encoder reports the floor count).
    max_age : float or None
        Oldest bearing used in a fix [s]; None = 1.05 head revolutions.
    gate_sigma : float
        Association gate in predicted standard deviations of the bearing [-].
    gate_min : float
        Smallest association gate [rad].
    fix_gate : float
        A fix farther than ``fix_gate`` + ``gate_sigma``·DRMS_pred from the dead-reckoned
        position is refused (status rejected) [m]; not applied to the inconsistent
        baseline, whose fixes are off by design.
    sigma_bearing : float or None
        Bearing noise of the error predictions [rad]; None = quantisation Δ/√12 combined with
        the SPEC §9 jitter 0.05 mrad.
    sigma_survey : float
        Reflector survey error per axis [m] (SPEC §9: 1 mm), added as σ/d to the predicted
        bearing spread of the association gate and of the triple selection.
    speed_sigma_rel : float
        Relative speed error of the odometry, per sample [-] (SPEC §9: 0.5 % noise and a
        0.3 % scale error, combined).
    steer_sigma : float
        Steering-encoder error [rad] (SPEC §9: 0.1° bias and 0.02° noise, combined).
    initial_sigma_xy, initial_sigma_psi : float
        Standard deviations of the initial pose [m, rad].
    failsafe_distance : float
        Dead reckoning farther than this without a fix raises ``failsafe`` [m] (SPEC §7.3).
    band_sigma_heading : float
        Smallest odometric heading error assumed by the critical-circle decision and the
        triple selection [rad] (the larger of this and the dead-reckoning σ_ψ is used): right
        after a fix the heading is known to the bearings' accuracy, and keeping it would
        otherwise be "predicted" better than a new exact fix everywhere.
    max_fix_drms : float
        Largest predicted DRMS of the best triple for a fix [m]; above it (poor geometry,
        e.g. the first three reflectors seen at start-up) the localizer keeps dead reckoning.
    odometry_check : bool
        Check every odometry sample against the robot's limits and hold the last accepted
        one in place of a rejected sample (:mod:`validation.localizer.guard`).
    max_speed : float
        Largest plausible |v| of an odometry sample [m/s] (the robot file has no speed limit).
    odometry_margin : float
        Factor on the robot's acceleration and steering-rate limits in the check [-].
    speed_slack, steer_slack : float
        Allowed change of one sample beyond those limits (odometry noise) [m/s, rad]; the
        steering slack also widens |γ| ≤ γ_max.
    reacquire : bool
        Re-acquire the pose from the map when lost (module docstring); not in the
        inconsistent baseline.
    reacquire_after : float or None
        Time without a fix, with rejected detections, before a search [s]; None = one head
        revolution.
    reacquire_radius : float
        Search radius around the dead-reckoned position [m] (at least 3 σ of its covariance).
    reacquire_heading : float
        Search window of the heading [rad] (at least 3 σ_ψ).
    """

    method: str = "hybrid"
    solver: str = "triple"
    compensate: bool = True
    quantisation_correction: bool = True
    max_age: float | None = None
    gate_sigma: float = 4.0
    gate_min: float = math.radians(0.1)
    fix_gate: float = 0.02
    sigma_bearing: float | None = None
    sigma_survey: float = 1e-3
    speed_sigma_rel: float = 0.0058
    steer_sigma: float = math.radians(0.102)
    initial_sigma_xy: float = 0.05
    initial_sigma_psi: float = math.radians(1.0)
    failsafe_distance: float = 0.5
    band_sigma_heading: float = math.radians(0.2)
    max_fix_drms: float = 0.005
    odometry_check: bool = True
    max_speed: float = 5.0
    odometry_margin: float = 1.5
    speed_slack: float = 0.05
    steer_slack: float = math.radians(1.0)
    reacquire: bool = True
    reacquire_after: float | None = None
    reacquire_radius: float = 1.0
    reacquire_heading: float = math.radians(10.0)

    def __post_init__(self):
        src = "LocalizerConfig"
        if self.method not in (*_METHODS, "ekf"):
            raise input_error(src, "method", self.method, " | ".join((*_METHODS, "ekf")))
        if self.solver not in ("triple", "lsq"):
            raise input_error(src, "solver", self.solver, "'triple' or 'lsq'")
        for name in (
            "gate_sigma",
            "gate_min",
            "fix_gate",
            "speed_sigma_rel",
            "steer_sigma",
            "speed_slack",
            "steer_slack",
        ):
            if not (getattr(self, name) >= 0.0):
                raise input_error(src, name, getattr(self, name), "a number >= 0")
        for name in (
            "initial_sigma_xy",
            "initial_sigma_psi",
            "failsafe_distance",
            "band_sigma_heading",
            "max_fix_drms",
            "max_speed",
            "odometry_margin",
            "reacquire_radius",
            "reacquire_heading",
        ):
            if not (getattr(self, name) > 0.0):
                raise input_error(src, name, getattr(self, name), "a number > 0")
        if self.reacquire_after is not None and not (self.reacquire_after > 0.0):
            raise input_error(src, "reacquire_after", self.reacquire_after, "a time > 0 [s]")


@dataclass(frozen=True)
class Estimate:
    """Pose of O and localization health of N runs (arrays (N,), cov (N, 3, 3)).

    Parameters
    ----------
    x, y, psi : ndarray
        Estimated pose of O [m, m, rad].
    t : ndarray
        Time of the estimate [s].
    status : ndarray of int
        Last status (``EST_*``).
    n_reflectors : ndarray of int
        Reflectors used by the last fix, or fresh bearings available when there was none.
    time_since_fix : ndarray
        [s]; ``inf`` before the first fix.
    distance_since_fix : ndarray
        Odometric path length of O since the last fix (or the reset) [m].
    cov : ndarray, shape (N, 3, 3)
        Covariance of (x_O, y_O, ψ) [m², m², rad²].
    failsafe : ndarray of bool
        ``distance_since_fix > failsafe_distance``: the controller must stop the vehicle.
    odometry_rejected : ndarray of int
        Odometry samples rejected by the check since the reset.
    reacquisitions : ndarray of int
        Poses re-acquired from the map since the reset.
    """

    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    t: np.ndarray
    status: np.ndarray
    n_reflectors: np.ndarray
    time_since_fix: np.ndarray
    distance_since_fix: np.ndarray
    cov: np.ndarray
    failsafe: np.ndarray = field(default=None)
    odometry_rejected: np.ndarray = field(default=None)
    reacquisitions: np.ndarray = field(default=None)


@dataclass(frozen=True)
class DetectionResults:
    """One row per processed detection (arrays (K,)): the estimate right after it.

    ``reflector`` is the map index the detection was associated with (−1 = rejected).
    ``odometry_rejected`` (from
    :func:`~tricycle_workbench.validation.localizer.sequence.localize_sequence` only) marks
    the odometry samples (S,) the check rejected.
    """

    run: np.ndarray
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    status: np.ndarray
    n_reflectors: np.ndarray
    reflector: np.ndarray
    odometry_rejected: np.ndarray = None


def _full(n, value, name):
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise input_error("DynamicLocalizer", name, a.shape, f"a scalar or shape ({n},)")
    return a.astype(float, copy=True)


@kernel
def _shear3(c, u, out):
    """F Σ Fᵀ for F = I + u e₃ᵀ: Σ + u Σ₃,: + Σ:,₃ uᵀ + Σ₃₃ u uᵀ of one 3 × 3 matrix ``c``
    into ``out`` (not ``c``), term by term.

    The Jacobians of a dead-reckoning step and of the P → O change of point only add
    multiples of the heading column; written out instead of two stacked matrix products.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = c[i, j] + u[i] * c[2, j]
    for i in range(3):
        for j in range(3):
            out[i, j] += c[i, 2] * u[j]
    for i in range(3):
        for j in range(3):
            out[i, j] += u[i] * c[2, 2] * u[j]


@kernel
def _propagate_cov_row(cov, c, u, g0, g1, psi, v, g, dt, wheelbase, speed_sigma_rel, steer_sigma):
    """Σ' = F Σ Fᵀ + G Q Gᵀ of one run's ``cov`` (3 × 3, in place) for one held odometry
    sample (first order); ``psi`` its heading before the sample, ``c, u, g0, g1`` scratch.

    F = I + u e₃ᵀ with u = Δs (−sin ψ_m, cos ψ_m, 0) (:func:`_shear3`) and Q = diag(q₀, q₁),
    so G Q Gᵀ = q₀ g₀ g₀ᵀ + q₁ g₁ g₁ᵀ with g₀, g₁ the columns of G, g₀ = (cos γ cos ψ_m,
    cos γ sin ψ_m, sin γ / L) and g₁ = v (−sin γ cos ψ_m, −sin γ sin ψ_m, cos γ / L), with
    √q₀ = |σ_v,rel v| Δt and √q₁ = σ_γ Δt.
    """
    cg, sg = math.cos(g), math.sin(g)
    ground = v * cg * dt
    mid = psi + 0.5 * v * sg / wheelbase * dt
    cm, sm = math.cos(mid), math.sin(mid)
    u[0], u[1], u[2] = -ground * sm, ground * cm, 0.0
    c[:, :] = cov
    _shear3(c, u, cov)
    # the columns of G, each scaled by √q
    s0, s1 = abs(speed_sigma_rel * v) * dt, steer_sigma * dt
    g0[0], g0[1], g0[2] = cg * cm * s0, cg * sm * s0, sg / wheelbase * s0
    g1[0], g1[1], g1[2] = -v * sg * cm * s1, -v * sg * sm * s1, v * cg / wheelbase * s1
    for a in range(3):
        for b in range(3):
            cov[a, b] += g0[a] * g0[b]
    for a in range(3):
        for b in range(3):
            cov[a, b] += g1[a] * g1[b]


@kernel
def _advance_kernel(
    x, y, psi, t, dist, cov, theta, rng, idx, t_to, ramp, t0, t1, v0, g0, v1, g1, wheelbase,
    p, speed_sigma_rel, steer_sigma, advance, compensate, predict, xy, num, den, dpsi, hx, hy,
):  # fmt: skip
    """Dead reckoning of the runs ``idx`` to ``t_to`` and the vectors their bearings need.

    With ``advance``, :meth:`DynamicLocalizer.propagate` of each run: the held odometry
    (the ramp's value at the interval's midpoint with ``ramp``, else ``v0, g0``; zero where
    not finite), the exact arc of the pose, the covariance (:func:`_propagate_cov_row`), the
    time and the distance since the fix; with ``compensate`` also the ranges carried into
    the new chassis frame and, in ``num[0], den[0]``, the vectors whose ``arctan2`` minus
    ``dpsi`` are the carried bearings. With ``predict``, the head (``hx, hy``) at the new
    pose and, in ``num[-1], den[-1]``, the vectors to every reflector (the predicted
    bearings' ``arctan2``). numpy evaluates ``arctan2`` (its vector loop) between this kernel
    and :func:`_carry_theta` / :func:`_bearing_rows`.
    """
    c, u, w0, w1 = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3)
    m = xy.shape[0]
    for r in range(idx.shape[0]):
        j = idx[r]
        if advance:
            gap = t_to[j] - t[j]
            dt = gap if (gap >= 0.0 or gap != gap) else 0.0  # np.maximum(gap, 0.0)
            if ramp:
                f = (0.5 * (t[j] + (t[j] + dt)) - t0) / (t1 - t0)
                f = 0.0 if f < 0.0 else f
                f = 1.0 if f > 1.0 else f
                v = v0[j] + f * (v1[j] - v0[j])
                g = g0[j] + f * (g1[j] - g0[j])
            else:
                v, g = v0[j], g0[j]
            if not (math.isfinite(v) and math.isfinite(g)):  # never into NaN: stand still
                v, g = 0.0, 0.0
            p0 = psi[j]
            x1, y1, p1 = arc(x[j], y[j], p0, g, v, dt, wheelbase)
            _propagate_cov_row(
                cov[j], c, u, w0, w1, p0, v, g, dt, wheelbase, speed_sigma_rel, steer_sigma
            )
            x[j], y[j], psi[j] = x1, y1, wrap_scalar(p1)
            tj = t[j]
            t[j] = tj if (tj >= t_to[j] or tj != tj) else t_to[j]  # np.maximum
            dist[j] += abs(v * math.cos(g)) * dt
            if compensate:
                dx, dy, dp = arc(0.0, 0.0, 0.0, g, v, dt, wheelbase)  # motion in the old frame
                dp = wrap_scalar(dp)
                dpx = dx + p * math.cos(dp) - p  # displacement of P in the old chassis frame
                dpy = dy + p * math.sin(dp)
                dpsi[r] = dp
                for q in range(m):
                    th, d = theta[j, q], rng[j, q]
                    qx = d * math.cos(th) - dpx
                    qy = d * math.sin(th) - dpy
                    num[0, r, q], den[0, r, q] = qy, qx
                    rng[j, q] = math.hypot(qx, qy)
        if predict:
            px = x[j] + p * math.cos(psi[j])
            py = y[j] + p * math.sin(psi[j])
            hx[r], hy[r] = px, py
            k = num.shape[0] - 1
            for q in range(m):
                den[k, r, q] = xy[q, 0] - px
                num[k, r, q] = xy[q, 1] - py


@kernel
def _carry_theta(theta, idx, at, dpsi):
    """The carried bearings: ``theta[idx] = at − dpsi`` (:func:`_advance_kernel`)."""
    for r in range(idx.shape[0]):
        for q in range(at.shape[1]):
            theta[idx[r], q] = at[r, q] - dpsi[r]


@kernel
def _bearing_rows(theta, rx, ry, psi, cov, idx, p, sb2, ss, d, sd, a, b, hp):
    """:meth:`DynamicLocalizer._predict_bearings` from the reflector vectors and their
    world bearings ``theta`` (made chassis-relative in place): ranges, the gradient rows
    (a, b, h_ψ) and σ = √(H Σ Hᵀ + σ_θ² + (σ_s/d)²) on the six entries of the symmetric Σ."""
    for r in range(idx.shape[0]):
        j = idx[r]
        s, c = math.sin(psi[j]), math.cos(psi[j])
        v = cov[j]
        c0, c4, c8 = v[0, 0], v[1, 1], v[2, 2]
        c13, c26, c57 = v[0, 1] + v[1, 0], v[0, 2] + v[2, 0], v[1, 2] + v[2, 1]
        for q in range(theta.shape[1]):
            theta[r, q] = theta[r, q] - psi[j]
            dd = math.hypot(rx[r, q], ry[r, q])
            d2 = dd * dd
            aa = ry[r, q] / d2  # gradient w.r.t. (x_O, y_O, ψ): P = O + p e(ψ)
            bb = -rx[r, q] / d2
            h = -1.0 + p * (-aa * s + bb * c)
            var = aa * aa * c0
            var += bb * bb * c4
            var += h * h * c8
            var += aa * bb * c13
            var += aa * h * c26
            var += bb * h * c57
            e = ss / dd
            var += sb2 + e * e
            d[r, q], sd[r, q] = dd, np.sqrt(var)
            a[r, q], b[r, q], hp[r, q] = aa, bb, h


@kernel
def _gate(z, theta, d, sd, t, t_det, innov, idx, lo, hi, gate_sigma, gate_min, half_rev, k, best):
    """Data association of one detection per run: the in-range reflector of smallest
    innovation |wrap(z − θ̂)| (numpy's argmin: the first smallest, a NaN first), accepted
    within max(gate_sigma σ, gate_min) unless the same reflector was seen less than half a
    revolution ago with a smaller innovation; ``k`` = −1 when rejected, ``best`` the
    innovation."""
    for r in range(idx.shape[0]):
        j = idx[r]
        kb, sb = 0, math.inf
        for q in range(theta.shape[1]):
            score = math.inf
            if d[r, q] >= lo and d[r, q] <= hi:
                score = abs(wrap_scalar(z[r] - theta[r, q]))
            if score != score:
                kb, sb = q, score
                break
            if score < sb:
                kb, sb = q, score
        g = gate_sigma * sd[r, kb]
        gate = g if (g >= gate_min or g != g) else gate_min  # np.maximum
        ok = sb <= gate
        recent = (t[j] - t_det[j, kb]) < half_rev
        ok = ok and not (recent and sb > innov[j, kb])
        k[r] = kb if ok else -1
        best[r] = sb


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


@kernel
def _fix_inputs(
    t_det, ia, t, max_age, x, y, psi, cov, p, band2, n_used, status, dead_reckoning, fresh,
    pos, px, py, sig_psi,
):  # fmt: skip
    """The start of :meth:`DynamicLocalizer._fix` for the runs ``ia`` at times ``t``: every
    run's number of fresh bearings into ``n_used`` and status dead reckoning; the runs with
    three or more, compacted into the first rows of ``fresh, pos`` (their position in ``ia``),
    the head ``px, py`` and σ_ψ = √max(Σ_ψψ, σ_band²) ``sig_psi``. Returns their number."""
    nc = 0
    for r in range(ia.shape[0]):
        j = ia[r]
        nf = 0
        for q in range(t_det.shape[1]):
            f = (t[r] - t_det[j, q]) <= max_age
            fresh[nc, q] = f
            nf += f
        n_used[j] = nf
        status[j] = dead_reckoning
        if nf < 3:
            continue
        pos[nc] = r
        px[nc] = x[j] + p * math.cos(psi[j])
        py[nc] = y[j] + p * math.sin(psi[j])
        c = cov[j, 2, 2]
        sig_psi[nc] = math.sqrt(c if (c >= band2 or c != c) else band2)  # np.maximum
        nc += 1
    return nc


@kernel
def _triple_rows(tri, pred, max_drms, ia, pos, xy, theta, psi, keep, refl, bear, head):
    """The rows of :meth:`DynamicLocalizer._fix` with a triple whose predicted DRMS is at
    most ``max_drms``: their positions into ``keep`` and, compacted, the triple's reflector
    positions, stored bearings and the run's heading (the triangulation's inputs). Returns
    their number."""
    nk = 0
    for r in range(tri.shape[0]):
        if not (tri[r, 0] >= 0 and pred[r] <= max_drms):
            continue
        j = ia[pos[r]]
        keep[nk] = r
        for c in range(3):
            q = tri[r, c]
            refl[nk, c, 0], refl[nk, c, 1] = xy[q, 0], xy[q, 1]
            bear[nk, c] = theta[j, q]
        head[nk] = psi[j]
        nk += 1
    return nk


@kernel
def _jump_gate(cov, ic, x, y, px, py, fix_gate, gate_sigma, compensate, good, status, rejected):
    """The consistency gate of :meth:`DynamicLocalizer._fix`: a good fix farther from the
    dead-reckoned head (px, py) than ``fix_gate`` + ``gate_sigma`` √(Σ_xx + Σ_yy) is not good
    and its run's status is ``rejected`` (only with ``compensate``)."""
    if not compensate:
        return
    for r in range(ic.shape[0]):
        if not good[r]:
            continue
        j = ic[r]
        jump = math.hypot(x[r] - px[r], y[r] - py[r])
        if not (jump <= fix_gate + gate_sigma * math.sqrt(cov[j, 0, 0] + cov[j, 1, 1])):
            good[r] = False
            status[j] = rejected


@kernel
def _set_fix_kernel(
    ig, x, y, psi, tri, crit, t, own, cov_own, fb, xy, s2, p, cov, xo, yo, psio, status,
    est_fix, est_crit, t_fix, dist, t_good, n_rej, theta, rng,
):  # fmt: skip
    """:meth:`DynamicLocalizer._set_fix`: the runs ``ig`` reset to the fixes (x, y, ψ) of P.

    The covariance of P is the triple's :func:`fix_covariance_row` (σ_θ² = ``s2``), or
    ``cov_own`` where ``own`` (least squares), or for a critical fix the fallback's ``fb``
    (2 × 2) with the dead-reckoned Σ_ψψ; non-finite entries become 0; then the change of
    point P → O (:func:`_shear3` with u = p (sin ψ, −cos ψ, 0)). The pose of O, status, fix
    time, distance, rejection count, and the ranges of every known reflector from the fix
    (SPEC §7.3: d_i from the last fix).
    """
    m = xy.shape[0]
    r3, ones = np.empty((3, 2)), np.ones(3, dtype=np.bool_)
    a, b, ac, bc, tt = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    cp, u = np.empty((3, 3)), np.empty(3)
    for r in range(ig.shape[0]):
        j = ig[r]
        if crit[r]:
            cp[:, :] = 0.0
            cp[:2, :2] = fb[r]
            cp[2, 2] = cov[j, 2, 2]
        elif own[r]:
            cp[:, :] = cov_own[r]
        else:
            for k in range(3):
                r3[k, 0], r3[k, 1] = xy[tri[r, k], 0], xy[tri[r, k], 1]
            fix_covariance_row(r3, x[r], y[r], ones, s2, cp, a, b, ac, bc, tt)
        for e in range(3):
            for f in range(3):
                if not math.isfinite(cp[e, f]):
                    cp[e, f] = 0.0
        sp, cs = math.sin(psi[r]), math.cos(psi[r])
        u[0], u[1], u[2] = p * sp, -p * cs, 0.0
        _shear3(cp, u, cov[j])
        xo[j] = x[r] - p * cs
        yo[j] = y[r] - p * sp
        psio[j] = wrap_scalar(psi[r])
        status[j] = est_crit if crit[r] else est_fix
        t_fix[j] = t[r]
        dist[j] = 0.0
        t_good[j] = t[r]
        n_rej[j] = 0
        for q in range(m):
            if math.isfinite(theta[j, q]):
                rng[j, q] = math.hypot(xy[q, 0] - x[r], xy[q, 1] - y[r])
            else:
                rng[j, q] = math.nan


@kernel
def _remember_kernel(
    bt, bz, bpx, bpy, bpsi, buf_pos, idx, t, z, hx, hy, hpsi, status, rejected, n_rej, t_good,
    t_attempt, after, half_rev, search, lost,
):  # fmt: skip
    """:meth:`DynamicLocalizer._remember`: the raw readings into the ring buffers, the
    rejection count; with ``search``, ``lost`` = no good fix for ``after``, three rejections
    and no search for half a revolution."""
    nb = bt.shape[1]
    for r in range(idx.shape[0]):
        j = idx[r]
        k = buf_pos[j] % nb
        bt[j, k], bz[j, k], bpx[j, k], bpy[j, k], bpsi[j, k] = t[r], z[r], hx[r], hy[r], hpsi[r]
        buf_pos[j] += 1
        if status[j] == rejected:
            n_rej[j] += 1
        if search:
            lost[r] = (
                (t[r] - t_good[j] >= after)
                and (n_rej[j] >= 3)
                and (t[r] - t_attempt[j] >= half_rev)
            )


class DynamicLocalizer:
    """Consistent triangulation of N vehicles, one detection at a time (module docstring).

    Parameters
    ----------
    robot : Robot
        Wheelbase, laser offset, rate, encoder counts and range limits.
    reflector_map : ReflectorMap
        Surveyed reflector positions.
    n : int
        Number of independent runs N.
    config : LocalizerConfig, optional
        Settings.
    """

    def __init__(self, robot, reflector_map, n, config=None):
        self.robot = robot
        self.map = reflector_map
        self.xy = np.asarray(reflector_map.xy, dtype=float)
        self.n = int(n)
        self.config = LocalizerConfig() if config is None else config
        cfg = self.config
        if cfg.method == "ekf" and type(self) is DynamicLocalizer:
            raise input_error(
                "DynamicLocalizer", "method", "ekf", "a triangulation method (use make_localizer)"
            )
        self.delta = robot.encoder_resolution
        self.max_age = cfg.max_age if cfg.max_age is not None else 1.05 / robot.laser_rate
        if cfg.sigma_bearing is None:
            self.sigma_bearing = math.hypot(quantisation_sigma(robot.encoder_counts), 5e-5)
        else:
            self.sigma_bearing = float(cfg.sigma_bearing)
        m = self.xy.shape[0]
        self.theta = np.full((self.n, m), np.nan)
        self.range = np.full((self.n, m), np.nan)
        self.t_det = np.full((self.n, m), -np.inf)
        self.innov = np.zeros((self.n, m))
        self.limits = OdometryLimits.from_robot(
            robot,
            max_speed=cfg.max_speed,
            margin=cfg.odometry_margin,
            speed_slack=cfg.speed_slack,
            steer_slack=cfg.steer_slack,
        )
        self.rev = 1.0 / robot.laser_rate
        self.reacquire_after = cfg.reacquire_after if cfg.reacquire_after is not None else self.rev
        nb = 4 * m + 8  # raw readings kept per run (more than a revolution's worth)
        self._buf = {k: np.full((self.n, nb), np.nan) for k in ("z", "px", "py", "psi")}
        self._buf["t"] = np.full((self.n, nb), -np.inf)
        self._buf_pos = np.zeros(self.n, dtype=np.int64)
        self.reset(0.0, 0.0, 0.0)

    # -- state -------------------------------------------------------------------------------
    def reset(self, x, y, psi, t=0.0, mask=None):
        """Set the pose of O (dead reckoning restarts, bearings are forgotten).

        Parameters
        ----------
        x, y, psi : float or ndarray (N,)
            Pose of O [m, m, rad].
        t : float or ndarray (N,)
            Time [s].
        mask : ndarray of bool (N,), optional
            Runs to reset (default all).
        """
        n = self.n
        sel = np.ones(n, bool) if mask is None else np.asarray(mask, bool)
        vals = [_full(n, v, k) for k, v in (("x", x), ("y", y), ("psi", psi), ("t", t))]
        if mask is None:
            self.x, self.y, self.psi, self.t = vals
            self.v_hold = np.zeros(n)
            self.g_hold = np.zeros(n)
            self._ramp = None
            self.cov = np.zeros((n, 3, 3))
            self.status = np.full(n, EST_DEAD_RECKONING, dtype=np.int8)
            self.n_used = np.zeros(n, dtype=np.int16)
            self.t_fix = np.full(n, -np.inf)
            self.dist = np.zeros(n)
            self.last_reflector = np.full(n, -1, dtype=np.int64)
            self.odo_rejected = np.zeros(n, dtype=np.int64)
            self.n_reacquired = np.zeros(n, dtype=np.int64)
            self._v_ok = np.zeros(n)
            self._g_ok = np.zeros(n)
            self._t_ok = np.full(n, -np.inf)
            self._t_bad = np.full(n, -np.inf)
            self._last_bad = np.zeros(n, dtype=bool)
            self.t_good = np.zeros(n)
            self.n_rej = np.zeros(n, dtype=np.int64)
            self.t_attempt = np.full(n, -np.inf)
        else:
            for arr, v in zip((self.x, self.y, self.psi, self.t), vals, strict=True):
                arr[sel] = v[sel]
        self.psi[sel] = wrap_angle(self.psi[sel])
        c = np.zeros((3, 3))
        c[0, 0] = c[1, 1] = self.config.initial_sigma_xy**2
        c[2, 2] = self.config.initial_sigma_psi**2
        self.cov[sel] = c
        self.status[sel] = EST_DEAD_RECKONING
        self.n_used[sel] = 0
        self.t_fix[sel] = -np.inf
        self.dist[sel] = 0.0
        self.theta[sel] = np.nan
        self.range[sel] = np.nan
        self.t_det[sel] = -np.inf
        self._t_ok[sel] = -np.inf
        self._last_bad[sel] = False
        self.t_good[sel] = self.t[sel]
        self.n_rej[sel] = 0
        self.t_attempt[sel] = -np.inf
        self._buf["t"][sel] = -np.inf
        self._buf_pos[sel] = 0

    def _check_odometry(self, idx, v, g, t_sample):
        """The checked samples of runs ``idx`` at ``t_sample`` (rejected ones held)."""
        if not self.config.odometry_check or idx.size == 0:
            return v, g
        ok = plausible(
            self.limits, v, g, self._v_ok[idx], self._g_ok[idx], t_sample - self._t_ok[idx]
        )
        good, bad = idx[ok], idx[~ok]
        self._v_ok[good], self._g_ok[good], self._t_ok[good] = v[ok], g[ok], t_sample[ok]
        self._last_bad[idx] = ~ok
        if bad.size:
            new = t_sample[~ok] > self._t_bad[bad]  # count each bad sample once
            self.odo_rejected[bad[new]] += 1
            self._t_bad[bad] = np.maximum(self._t_bad[bad], t_sample[~ok])
            v, g = v.copy(), g.copy()
            v[~ok], g[~ok] = self._v_ok[bad], self._g_ok[bad]
        return v, g

    def set_odometry(self, v, gamma, mask=None):
        """Store an odometry sample, held until the next one (zero-order hold).

        Parameters
        ----------
        v : float or ndarray (N,)
            Measured speed of C [m/s].
        gamma : float or ndarray (N,)
            Measured steering angle [rad].
        mask : ndarray of bool (N,), optional
            Runs concerned (default all).
        """
        v = _full(self.n, v, "v")
        g = _full(self.n, gamma, "gamma")
        self._ramp = None
        idx = np.arange(self.n) if mask is None else np.flatnonzero(np.asarray(mask, bool))
        v[idx], g[idx] = self._check_odometry(idx, v[idx], g[idx], self.t[idx])
        if mask is None:
            self.v_hold, self.g_hold = v, g
        else:
            m = np.asarray(mask, bool)
            self.v_hold[m] = v[m]
            self.g_hold[m] = g[m]

    def set_odometry_ramp(self, t0, v0, gamma0, t1, v1, gamma1):
        """Hold the odometry as the line through two samples (first-order hold).

        Until the next :meth:`set_odometry` or ramp, :meth:`propagate` uses, over each
        interval it integrates, the linear interpolation of the two samples at the interval's
        midpoint: second order in time where the zero-order hold is first order. On the
        vehicle this is causal when the detections of a control period are processed at the
        end of the period, once its closing sample is in (the guidance law runs then anyway).

        Parameters
        ----------
        t0, t1 : float
            Times of the two samples [s], ``t1 > t0``.
        v0, v1 : float or ndarray (N,)
            Measured speeds of C [m/s].
        gamma0, gamma1 : float or ndarray (N,)
            Measured steering angles [rad].
        """
        if not t1 > t0:
            raise input_error("set_odometry_ramp", "t1", t1, f"a time > t0 = {t0}")
        n = self.n
        v0, g0 = _full(n, v0, "v0"), _full(n, gamma0, "gamma0")
        v1, g1 = _full(n, v1, "v1"), _full(n, gamma1, "gamma1")
        if self.config.odometry_check:
            # the ramp starts from what was used for the previous sample (held if rejected)
            lb = self._last_bad
            v0, g0 = np.where(lb, self._v_ok, v0), np.where(lb, self._g_ok, g0)
            v1, g1 = self._check_odometry(np.arange(n), v1, g1, np.full(n, float(t1)))
        self._ramp = (float(t0), float(t1), v0, g0, v1, g1)
        self.v_hold, self.g_hold = v1.copy(), g1.copy()

    def propagate(self, t, mask=None):
        """Dead-reckon the masked runs from their own time to ``t`` with the held odometry.

        Parameters
        ----------
        t : float or ndarray (N,)
            Target time [s] (not earlier than the run's time; earlier is ignored).
        mask : ndarray of bool (N,), optional
            Runs to advance (default all).
        """
        t = _full(self.n, t, "t")
        idx = np.arange(self.n) if mask is None else np.flatnonzero(mask)
        if idx.size:
            self._advance(idx, t, predict=False)

    def _advance(self, idx, t, predict, advance=True):
        """Propagate the runs ``idx`` (int64) to ``t`` (N,) and, with ``predict``, return
        their predicted bearings from the new pose (:meth:`_predict_bearings`) and the head
        positions ``hx, hy``."""
        cfg, robot = self.config, self.robot
        n, m = idx.size, self.xy.shape[0]
        comp = advance and cfg.compensate
        if self._ramp is None:
            ramp, t0, t1 = False, 0.0, 1.0
            v0 = v1 = self.v_hold
            g0 = g1 = self.g_hold
        else:
            ramp = True
            t0, t1, v0, g0, v1, g1 = self._ramp
        k = int(comp) + int(predict)
        num, den = np.empty((k, n, m)), np.empty((k, n, m))
        dpsi, hx, hy = np.empty(n), np.empty(n), np.empty(n)
        _advance_kernel(
            self.x, self.y, self.psi, self.t, self.dist, self.cov, self.theta, self.range, idx,
            t, ramp, t0, t1, v0, g0, v1, g1, float(robot.wheelbase), float(robot.laser_offset),
            float(cfg.speed_sigma_rel), float(cfg.steer_sigma), advance, comp, predict,
            self.xy, num, den, dpsi, hx, hy,
        )  # fmt: skip
        if k == 0:  # no bearing to carry or predict (the inconsistent baseline's propagation)
            return None
        at = np.arctan2(num, den)  # numpy's vector arctan2 (not the C library's)
        if comp:
            _carry_theta(self.theta, idx, at[0], dpsi)
        if not predict:
            return None
        theta = at[-1]
        d, sd, a, b, hp = (np.empty((n, m)) for _ in range(5))
        _bearing_rows(
            theta, den[-1], num[-1], self.psi, self.cov, idx, float(robot.laser_offset),
            self.sigma_bearing**2, float(cfg.sigma_survey), d, sd, a, b, hp,
        )  # fmt: skip
        return theta, d, sd, (a, b, hp), hx, hy

    def estimate(self):
        """The current estimate and health of every run.

        Returns
        -------
        Estimate
        """
        return Estimate(
            x=self.x.copy(),
            y=self.y.copy(),
            psi=self.psi.copy(),
            t=self.t.copy(),
            status=self.status.copy(),
            n_reflectors=self.n_used.copy(),
            time_since_fix=self.t - self.t_fix,
            distance_since_fix=self.dist.copy(),
            cov=self.cov.copy(),
            failsafe=self.dist > self.config.failsafe_distance,
            odometry_rejected=self.odo_rejected.copy(),
            reacquisitions=self.n_reacquired.copy(),
        )

    # -- detections --------------------------------------------------------------------------
    def _head(self, idx):
        p = self.robot.laser_offset
        return self.x[idx] + p * np.cos(self.psi[idx]), self.y[idx] + p * np.sin(self.psi[idx])

    def _predict_bearings(self, idx):
        """Predicted bearings, ranges, their standard deviations and the gradient rows.

        Returns ``theta, d, sd`` of shape (n, M) and the rows H = (a, b, h_ψ) of the bearings'
        gradient w.r.t. the state (x_O, y_O, ψ) as three (n, M) arrays; the variance
        H Σ Hᵀ is written out on the six entries of the symmetric Σ.
        """
        idx = np.asarray(idx, dtype=np.int64)
        return self._advance(idx, self.t, predict=True, advance=False)[:4]

    def _associate(self, idx, z, reflector, theta, d, sd):
        """Reflector index per detection (−1 = rejected) from the predicted bearings
        ``theta``, ranges ``d`` and standard deviations ``sd`` (n, M)."""
        lo, hi = self.robot.laser_min_range, self.robot.laser_range
        if reflector is not None:
            k = np.asarray(reflector, dtype=np.int64)
            ok = (k >= 0) & (k < self.xy.shape[0])
            self._innov_now = np.zeros(idx.size)
            return np.where(ok, k, -1)
        k, best = np.empty(idx.size, dtype=np.int64), np.empty(idx.size)
        cfg = self.config
        _gate(
            np.ascontiguousarray(z, dtype=float), theta, d, sd, self.t, self.t_det, self.innov,
            idx, 0.9 * lo, 1.02 * hi, float(cfg.gate_sigma), float(cfg.gate_min),
            0.5 / self.robot.laser_rate, k, best,
        )  # fmt: skip
        self._innov_now = best
        return k

    def update(self, mask, t, bearing, reflector=None):
        """Process at most one detection per run.

        Parameters
        ----------
        mask : ndarray of bool, shape (N,)
            Runs that have a detection now.
        t : float or ndarray (N,)
            Detection time [s] (entries outside ``mask`` ignored).
        bearing : ndarray (N,)
            Encoder reading ``count · Δ`` [rad] (the localizer adds Δ/2).
        reflector : ndarray of int (N,), optional
            Reflector index per detection (ground truth, ``--use-ids``); −1 = spurious.
            Default: data association by predicted bearing.

        Returns
        -------
        ndarray of int8, shape (N,)
            Status of each run after the update (``EST_*``); unmasked runs keep theirs.
        """
        mask = np.asarray(mask, dtype=bool)
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return self.status.copy()
        t = _full(self.n, t, "t")
        theta_pred, d_pred, sd, h, hx, hy = self._advance(idx, t, predict=True)
        z = np.asarray(bearing, dtype=float)[idx]
        if self.config.quantisation_correction:
            z = z + 0.5 * self.delta
        h_psi = self.psi[idx]
        ref = None if reflector is None else np.asarray(reflector)[idx]
        k = self._associate(idx, z, ref, theta_pred, d_pred, sd)
        acc = k >= 0
        self.last_reflector[idx] = k
        self.status[idx[~acc]] = EST_REJECTED
        ia, ka = idx[acc], k[acc]
        if ia.size:
            self.innov[ia, ka] = self._innov_now[acc]
            h_row = None  # the gradient rows of the accepted bearings, for the EKF only
            if self._uses_gradient:
                h_row = np.stack([h[0][acc, ka], h[1][acc, ka], h[2][acc, ka]], -1)
            self._accept(ia, ka, t[ia], z[acc], d_pred[acc, ka], h_row, theta_pred[acc, ka])
        self._remember(idx, t[idx], z, hx, hy, h_psi)
        return self.status.copy()

    # -- re-acquisition ----------------------------------------------------------------------
    def _remember(self, idx, t, z, hx, hy, h_psi):
        """Keep the raw readings; count rejections since the last fix; search when lost."""
        b, cfg = self._buf, self.config
        search = bool(cfg.reacquire and cfg.compensate)
        lost = np.zeros(idx.size, dtype=bool)
        _remember_kernel(
            b["t"], b["z"], b["px"], b["py"], b["psi"], self._buf_pos, idx, _f64(t), _f64(z),
            hx, hy, _f64(h_psi), self.status, EST_REJECTED, self.n_rej, self.t_good,
            self.t_attempt, float(self.reacquire_after), 0.5 * self.rev, search, lost,
        )  # fmt: skip
        for j in idx[lost]:  # a rare event: one search per lost run, each vectorised
            self._reacquire_run(int(j))

    def _reacquire_run(self, j):
        cfg = self.config
        t = self.t[j]
        self.t_attempt[j] = t
        b = self._buf
        bt = b["t"][j]
        use = (bt > self.t_good[j]) & (t - bt <= self.max_age) & np.isfinite(b["z"][j])
        order = np.flatnonzero(use)[np.argsort(-bt[use], kind="stable")]  # newest first
        if order.size < 3:
            return
        px, py = self._head(np.array([j]))
        px, py, psi = float(px[0]), float(py[0]), float(self.psi[j])
        c, s = math.cos(psi), math.sin(psi)
        dx, dy = b["px"][j, order] - px, b["py"][j, order] - py
        ax, ay = c * dx + s * dy, -s * dx + c * dy  # ray origins in the current chassis frame
        phi = b["psi"][j, order] + b["z"][j, order] - psi
        sig_xy = math.sqrt(max(self.cov[j, 0, 0] + self.cov[j, 1, 1], 0.0))
        sig_psi = math.sqrt(max(self.cov[j, 2, 2], 0.0))
        res = reacquire(
            self.xy, ax, ay, phi, (px, py, psi),
            radius=max(cfg.reacquire_radius, 3.0 * sig_xy),
            heading_window=max(cfg.reacquire_heading, 3.0 * sig_psi),
            range_limits=(self.robot.laser_min_range, self.robot.laser_range),
            gate=max(cfg.gate_min, cfg.gate_sigma * self.sigma_bearing),
        )  # fmt: skip
        if not res.found:
            return
        moved = math.hypot(res.x - px, res.y - py) > cfg.fix_gate
        turned = abs(wrap_angle(res.psi - psi)) > cfg.gate_min
        if not (moved or turned):
            return  # the dead reckoning agrees: nothing to re-acquire
        matched = res.reflector >= 0
        km = res.reflector[matched]
        self.theta[j] = np.nan
        self.range[j] = np.nan
        self.t_det[j] = -np.inf
        self.innov[j] = 0.0
        self.theta[j, km] = res.bearing[matched]
        self.range[j, km] = res.range[matched]
        self.t_det[j, km] = bt[order][matched]
        ig = np.array([j])
        self._set_fix(
            ig, np.array([res.x]), np.array([res.y]), np.array([res.psi]),
            res.triple[None, :], np.zeros(1, bool), np.array([t]),
        )  # fmt: skip
        self.status[j] = EST_REACQUIRED
        self.n_used[j] = res.inliers
        self.n_reacquired[j] += 1

    #: Whether :meth:`_accept` needs the gradient rows ``h_row`` (the EKF's update).
    _uses_gradient = False

    def _accept(self, ia, ka, t, z, d_pred, h_row, theta_pred):
        """Store the fresh bearings and triangulate (overridden by the EKF; ``h_row`` is
        None unless ``_uses_gradient``)."""
        self.theta[ia, ka] = z
        self.range[ia, ka] = d_pred
        self.t_det[ia, ka] = t
        self._fix(ia, t)

    def _fix(self, ia, t):
        cfg = self.config
        n, m = ia.size, self.xy.shape[0]
        fr, pos = np.empty((n, m), dtype=bool), np.empty(n, dtype=np.int64)
        px, py, sig_psi = np.empty(n), np.empty(n), np.empty(n)
        nc = _fix_inputs(
            self.t_det, ia, t, self.max_age, self.x, self.y, self.psi, self.cov,
            float(self.robot.laser_offset), float(cfg.band_sigma_heading) ** 2, self.n_used,
            self.status, EST_DEAD_RECKONING, fr, pos, px, py, sig_psi,
        )  # fmt: skip
        if nc == 0:
            return
        fr, pos, px, py, sig_psi = fr[:nc], pos[:nc], px[:nc], py[:nc], sig_psi[:nc]
        tri, pred = best_triples(
            self.xy, np.stack([px, py], -1), fr, self.sigma_bearing, sig_psi,
            sigma_survey=cfg.sigma_survey,
        )  # fmt: skip
        # no fix from a triple whose predicted error is too large (e.g. the first three
        # reflectors seen at start-up in a poor geometry): keep dead reckoning instead
        keep = np.empty(nc, dtype=np.int64)
        refl, bear, head = np.empty((nc, 3, 2)), np.empty((nc, 3)), np.empty(nc)
        nk = _triple_rows(
            tri, pred, float(cfg.max_fix_drms), ia, pos, self.xy, self.theta, self.psi, keep,
            refl, bear, head,
        )  # fmt: skip
        if nk == 0:
            return
        ok = keep[:nk]
        tri, fr, px, py, sig_psi, pos = tri[ok], fr[ok], px[ok], py[ok], sig_psi[ok], pos[ok]
        ic = ia[pos]
        x, y, psi, s = triangulate(
            cfg.method, refl[:nk], bear[:nk], head[:nk], sigma_bearing=self.sigma_bearing,
            sigma_heading=sig_psi,
        )  # fmt: skip
        good = is_fix(s)
        n_used = np.full(ic.size, 3)
        cov_lsq = None
        if cfg.solver == "lsq":
            more = good & (fr.sum(axis=1) >= 4) & (s != STATUS_CRITICAL)
            if more.any():
                cov_lsq = np.full((ic.size, 3, 3), np.nan)
                x[more], y[more], psi[more], cov_lsq[more] = self._lsq(
                    ic[more], fr[more], x[more], y[more], psi[more]
                )
                n_used[more] = fr[more].sum(axis=1)
        # consistency gate against the dead-reckoned head position (not applied to the
        # inconsistent baseline, which triangulates whatever it gets)
        _jump_gate(
            self.cov, ic, x, y, px, py, float(cfg.fix_gate), float(cfg.gate_sigma),
            bool(cfg.compensate), good, self.status, EST_REJECTED,
        )  # fmt: skip
        if not good.any():
            return
        ig = ic[good]
        crit = s[good] == STATUS_CRITICAL
        self._set_fix(
            ig, x[good], y[good], psi[good], tri[good], crit, t[pos[good]],
            None if cov_lsq is None else cov_lsq[good],
        )  # fmt: skip
        self.n_used[ig] = n_used[good]

    def _set_fix(self, ig, x, y, psi, tri, crit, t, cov_lsq=None):
        """Reset dead reckoning to a fix of P; ``cov_lsq`` (n, 3, 3): the least-squares
        fix's own covariance of P where finite, else the triple's (:func:`_set_fix_kernel`)."""
        n = ig.size
        tri = np.ascontiguousarray(tri, dtype=np.int64)
        fb = np.empty((n, 2, 2))  # the fallback's covariance of the critical fixes
        if crit.any():
            fb[crit] = fallback_covariance(
                self.xy[tri[crit]], np.stack([x[crit], y[crit]], -1), self.sigma_bearing,
                np.sqrt(self.cov[ig[crit], 2, 2]),
            )  # fmt: skip
        if cov_lsq is None:
            own, cov_lsq = np.zeros(n, dtype=bool), np.empty((n, 3, 3))
        else:
            own = np.isfinite(cov_lsq[:, 0, 0])
        _set_fix_kernel(
            np.asarray(ig, dtype=np.int64), _f64(x), _f64(y), _f64(psi), tri,
            np.asarray(crit, dtype=bool), _f64(t), own, np.ascontiguousarray(cov_lsq), fb,
            self.xy, self.sigma_bearing**2, float(self.robot.laser_offset), self.cov, self.x,
            self.y, self.psi, self.status, EST_FIX, EST_CRITICAL, self.t_fix, self.dist,
            self.t_good, self.n_rej, self.theta, self.range,
        )  # fmt: skip

    def _lsq(self, ic, fresh, x, y, psi, iterations=3):
        """Weighted Gauss–Newton on all fresh bearings for (x_P, y_P, ψ), from the triple fix.

        Returns the pose and its covariance (HᵀWH)⁻¹ (n, 3, 3) at the last linearisation
        point (NaN where the normal matrix is singular).
        """
        refl = np.broadcast_to(self.xy, (ic.size, *self.xy.shape))
        meas = self.theta[ic]
        for _ in range(iterations):
            p = np.stack([x, y], -1)
            a, b = bearing_gradients(refl, p)
            # weights 1/σ_i with σ_i² = σ_θ² + (σ_s/d_i)² (a² + b² = 1/d²)
            var = self.sigma_bearing**2 + self.config.sigma_survey**2 * (a * a + b * b)
            w = np.where(fresh, 1.0 / np.sqrt(var), 0.0)
            pred = np.arctan2(refl[..., 1] - y[:, None], refl[..., 0] - x[:, None]) - psi[:, None]
            r = np.where(fresh, wrap_angle(meas - pred), 0.0) * w  # whitened residuals
            hm = np.stack([a, b, -np.ones_like(a)], -1) * w[..., None]  # whitened rows
            nmat = np.einsum("nmi,nmj->nij", hm, hm)
            rhs = np.einsum("nmi,nm->ni", hm, r)
            det = np.linalg.det(nmat)
            okr = np.abs(det) > 1e-300
            step = np.zeros_like(rhs)
            if okr.any():
                step[okr] = np.linalg.solve(nmat[okr], rhs[okr][..., None])[..., 0]
            x, y, psi = x + step[:, 0], y + step[:, 1], psi + step[:, 2]
        cov = np.full(nmat.shape, np.nan)
        if okr.any():
            cov[okr] = np.linalg.inv(nmat[okr])
        return x, y, psi, cov

    # -- batches -----------------------------------------------------------------------------
    def process(self, run, t, bearing, reflector=None):
        """Process a batch of detections sorted by (run, time), rank by rank.

        Parameters
        ----------
        run : ndarray of int (K,)
            Run of each detection.
        t : ndarray (K,)
            Times [s], non-decreasing within a run.
        bearing : ndarray (K,)
            Readings ``count · Δ`` [rad].
        reflector : ndarray of int (K,), optional
            Ground-truth reflector index (``--use-ids``); −1 = spurious.

        Returns
        -------
        DetectionResults
            The estimate of the run right after each detection, in input order.
        """
        run = np.asarray(run, dtype=np.int64)
        t = np.asarray(t, dtype=float)
        bearing = np.asarray(bearing, dtype=float)
        k = run.size
        out = {
            "x": np.empty(k),
            "y": np.empty(k),
            "psi": np.empty(k),
            "status": np.empty(k, dtype=np.int8),
            "n": np.empty(k, dtype=np.int16),
            "refl": np.empty(k, dtype=np.int64),
        }
        if k:
            if np.any(np.diff(run) < 0):
                raise input_error("process", "run", "unsorted", "detections sorted by run")
            first = np.searchsorted(run, run, side="left")
            rank = np.arange(k) - first
            tt = np.zeros(self.n)
            bb = np.zeros(self.n)
            rr = np.full(self.n, -1, dtype=np.int64)
            for r in range(int(rank.max()) + 1):
                sel = np.flatnonzero(rank == r)
                runs = run[sel]
                mask = np.zeros(self.n, dtype=bool)
                mask[runs] = True
                tt[runs], bb[runs] = t[sel], bearing[sel]
                if reflector is not None:
                    rr[runs] = np.asarray(reflector)[sel]
                self.update(mask, tt, bb, None if reflector is None else rr)
                out["x"][sel], out["y"][sel] = self.x[runs], self.y[runs]
                out["psi"][sel] = self.psi[runs]
                out["status"][sel] = self.status[runs]
                out["n"][sel] = self.n_used[runs]
                out["refl"][sel] = self.last_reflector[runs]
        return DetectionResults(
            run=run,
            t=t,
            x=out["x"],
            y=out["y"],
            psi=out["psi"],
            status=out["status"],
            n_reflectors=out["n"],
            reflector=out["refl"],
        )
