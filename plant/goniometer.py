"""The rotating laser goniometer: beam/reflector crossings of N moving vehicles (SPEC §5).

Owns the sensor's error model (:class:`LaserErrors`), the detections container
(:class:`Detections`) and the sensor itself (:class:`Goniometer`), which turns the motion of
one :func:`plant.vehicle.step` (a :class:`plant.vehicle.Trajectory` of exact arcs) into
the reflections seen during it.

Model
-----
The head turns counter-clockwise relative to the chassis, the beam's chassis-frame angle
being β(t) = β₀ + 2π f_h t. Reflector i (true world position R_i) has the true bearing
θ_i(t) = atan2(R_i − P(t)) − ψ(t), P the head centre at ``laser_offset`` ahead of O. A
reflection starts when β(t) − θ_i(t) crosses a multiple of 2π (increasing). The crossing
instant is found by root finding on the vehicle's exact motion, not by sampling: the phase
g = β − θ is evaluated at coarse nodes (at most a quarter revolution apart, so that it can be
unwrapped and each interval holds at most one crossing per reflector), bracketing intervals
are located, and the root is polished by the Illinois variant of regula falsi to 1e-12 s.
The encoder reading is the count at the start of the reflection, ``floor(angle / Δ)`` (not
rounded), Δ = 2π / counts; the reported bearing is ``count · Δ`` in [0, 2π). Only reflectors
within [``laser_min_range``, ``laser_range``] of P at that instant are detected. Occlusion is
not modelled.

Options (:class:`LaserErrors`): reflector survey error (the true positions differ from the
map by a Gaussian drawn once per run), bearing jitter (Gaussian added to the encoder angle),
timestamp jitter, laser mounting yaw (the encoder zero is rotated by δ: readings are the true
chassis angle − δ), finite reflector width w with leading-edge detection (the CCW beam meets
the clockwise edge first: the reflection starts at θ − asin(w / 2d)) or centroid detection
(the mean of the start and end readings, from the edge crossings linearised about the centre
crossing — second-order terms are below 1 µrad for w ≤ 0.1 m), missed detections (Bernoulli)
and spurious reflections (Poisson in time; their reading is the beam angle at that instant).

Errors of the head (off by default; ``docs/error-model.md`` derives them): beam divergence
(the leading edge moves by half the divergence more: the footprint w + d·divergence), encoder
eccentricity e·sin(β + φ_e) and the reading error (ρ/k)·sin(kβ + φ_r) of a head whose rate
ripples as ω_h(1 + ρ cos(kβ + φ_r)) while its angle is interpolated in time, the tilt of the
scan plane (:func:`tilt_bearing_error`; roll and pitch are a mounting tilt plus first-order
Gauss–Markov processes in the distance travelled by O, advanced once per :meth:`Goniometer.detect`
and interpolated linearly in time inside it), the lever arm of the head height under the floor
tilt (the head centre moves by h times the tilt: the exact bearing change from the moved centre;
first order, and correlated over metres like the tilt) and the latch latency τ + σ_τ·n (the
encoder is read τ after the reflection: the reading gains the actual head rate times the latency;
the time stamp is not moved). They change the reading only, never the crossing instant (the
instant moves by the error over ω_h, a few µs: the vehicle moves well under 1 µm). Their
random numbers (phases per run, tilt processes, latency jitter) come from one generator spawned
from ``rng`` when the first of them is on (spawning consumes no number of ``rng``), so the other
sources' draws are the same with these sources on or off.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from tricycle_workbench.core.angles import mod_two_pi, wrap_angle, wrap_scalar
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.core.fileio import require_number
from tricycle_workbench.core.jit import kernel, nan_max, nan_min
from tricycle_workbench.plant.vehicle import arc

__all__ = ["DETECTION_MODES", "Detections", "Goniometer", "LaserErrors", "tilt_bearing_error"]

DETECTION_MODES = ("leading", "centroid")
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class LaserErrors:
    """Error model of the goniometer; the default is ideal apart from encoder quantisation.

    Parameters
    ----------
    survey_sigma : float
        Reflector survey error, standard deviation per axis [m] (SPEC §9: 0.001).
    bearing_jitter : float
        Detection jitter, standard deviation of the encoder angle [rad] (SPEC §9: 5e-5).
    time_jitter : float
        Standard deviation of the detection timestamp [s].
    mounting_yaw : float
        Laser mounting yaw offset δ [rad] (reading = true chassis angle − δ).
    reflector_width : float
        Reflector width w [m]; 0 = point reflectors.
    detection : str
        ``"leading"`` (start of the reflection) or ``"centroid"`` (mid of start and end).
    miss_probability : float
        Probability that a reflection is missed [-].
    spurious_rate : float
        Mean rate of spurious reflections per vehicle [1/s].
    beam_divergence : float
        Full divergence angle of the beam [rad]; the leading edge moves by half of it.
    encoder_eccentricity : float
        Amplitude e of the reading error e·sin(β + φ_e) of an eccentric encoder disc
        (eccentricity over disc radius) [rad]; φ_e uniform per run.
    rate_ripple : float
        Relative amplitude ρ of the head-rate ripple ω_h(1 + ρ cos(kβ + φ_r)) [-]; the reading
        error is (ρ/k)·sin(kβ + φ_r), φ_r uniform per run.
    ripple_harmonic : int
        Harmonic k of the ripple [1/rev].
    tilt_sigma : float
        Standard deviation of the roll and of the pitch of the scan plane from the floor [rad]
        (two independent Gauss–Markov processes in distance).
    tilt_correlation : float
        Correlation length of the roll and pitch processes [m].
    mounting_roll, mounting_pitch : float
        Fixed tilt of the head on the chassis [rad] (roll: left side up; pitch: nose down).
    latch_latency : float
        Mean delay τ from the reflection to the encoder latch [s].
    latch_jitter : float
        Standard deviation σ_τ of that delay, per detection [s].
    head_height : float
        Height h of the head centre above the floor, about which the chassis rolls and
        pitches [m]: the floor tilt moves the head centre by (h·cos r·sin p, −h·sin r) in the
        chassis frame (first order in the tilt; needs ``tilt_sigma`` > 0, the mounting tilt is
        part of the surveyed head position).
    """

    survey_sigma: float = 0.0
    bearing_jitter: float = 0.0
    time_jitter: float = 0.0
    mounting_yaw: float = 0.0
    reflector_width: float = 0.0
    detection: str = "leading"
    miss_probability: float = 0.0
    spurious_rate: float = 0.0
    beam_divergence: float = 0.0
    encoder_eccentricity: float = 0.0
    rate_ripple: float = 0.0
    ripple_harmonic: int = 1
    tilt_sigma: float = 0.0
    tilt_correlation: float = 1.0
    mounting_roll: float = 0.0
    mounting_pitch: float = 0.0
    latch_latency: float = 0.0
    latch_jitter: float = 0.0
    head_height: float = 0.0

    def __post_init__(self):
        src = "LaserErrors"
        for name in (
            "survey_sigma",
            "bearing_jitter",
            "time_jitter",
            "reflector_width",
            "spurious_rate",
            "beam_divergence",
            "encoder_eccentricity",
            "tilt_sigma",
            "latch_latency",
            "latch_jitter",
            "head_height",
        ):
            require_number(getattr(self, name), src, name, lo=0.0)
        for name in ("mounting_yaw", "mounting_roll", "mounting_pitch"):
            require_number(getattr(self, name), src, name)
        require_number(self.rate_ripple, src, "rate_ripple", lo=0.0, hi=0.5)
        require_number(self.tilt_correlation, src, "tilt_correlation", lo=0.0, lo_open=True)
        if (
            isinstance(self.ripple_harmonic, bool)
            or not isinstance(self.ripple_harmonic, int)
            or self.ripple_harmonic < 1
        ):
            raise input_error(src, "ripple_harmonic", self.ripple_harmonic, "an integer >= 1")
        require_number(self.miss_probability, src, "miss_probability", lo=0.0, hi=1.0)
        if self.detection not in DETECTION_MODES:
            raise input_error(src, "detection", self.detection, " or ".join(DETECTION_MODES))

    @property
    def head_errors_on(self):
        """Whether any reading error of the head (eccentricity, ripple, tilt, latency) is on."""
        return any(
            getattr(self, name) != 0.0
            for name in (
                "encoder_eccentricity",
                "rate_ripple",
                "tilt_sigma",
                "mounting_roll",
                "mounting_pitch",
                "latch_latency",
                "latch_jitter",
            )
        )


@dataclass(frozen=True)
class Detections:
    """Reflections seen by N goniometers, sorted by (run, time).

    Parameters
    ----------
    run : ndarray of int, shape (K,)
        Vehicle index.
    t : ndarray, shape (K,)
        Time of the detection [s].
    count : ndarray of int, shape (K,)
        Encoder count at the start of the reflection, in [0, counts).
    bearing : ndarray, shape (K,)
        ``count · Δ`` [rad] in [0, 2π).
    reflector : ndarray of int, shape (K,)
        Index of the reflector in the map (ground truth); −1 for a spurious reflection.
    """

    run: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    count: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    bearing: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reflector: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def __len__(self):
        return int(self.t.shape[0])

    def select(self, mask):
        """The detections where ``mask`` (boolean or index array) holds."""
        return Detections(
            self.run[mask], self.t[mask], self.count[mask], self.bearing[mask],
            self.reflector[mask],
        )  # fmt: skip

    @staticmethod
    def concat(parts):
        """Concatenate detections of consecutive intervals, re-sorted by (run, time)."""
        parts = [p for p in parts if len(p)]
        if not parts:
            return Detections()
        run = np.concatenate([p.run for p in parts])
        t = np.concatenate([p.t for p in parts])
        order = np.lexsort((t, run))
        return Detections(
            run[order],
            t[order],
            np.concatenate([p.count for p in parts])[order],
            np.concatenate([p.bearing for p in parts])[order],
            np.concatenate([p.reflector for p in parts])[order],
        )


class Goniometer:
    """The laser goniometers of N vehicles in one world.

    Parameters
    ----------
    robot : Robot
        Laser rate, offset, encoder counts and range limits.
    reflector_map : ReflectorMap
        The surveyed map; the true positions add ``errors.survey_sigma`` noise per run.
    n : int
        Number of vehicles N.
    errors : LaserErrors, optional
        Error model (default ideal except quantisation).
    rng : numpy.random.Generator, optional
        Random source (needed when an error source is random).
    head_phase : float or array_like (N,)
        β₀, the beam's chassis-frame angle at t = 0 [rad].

    Attributes
    ----------
    true_xy : ndarray, shape (N, M, 2)
        True reflector positions of each run [m].
    """

    def __init__(self, robot, reflector_map, n, errors=None, rng=None, head_phase=0.0):
        self.robot = robot
        self.map = reflector_map
        self.n = int(n)
        self.errors = LaserErrors() if errors is None else errors
        self.rng = np.random.default_rng() if rng is None else rng
        self.head_phase = np.broadcast_to(np.asarray(head_phase, dtype=float), (self.n,)).copy()
        xy = np.broadcast_to(reflector_map.xy, (self.n, len(reflector_map), 2)).copy()
        if self.errors.survey_sigma > 0.0:
            xy += self.errors.survey_sigma * self.rng.standard_normal(xy.shape)
        self.true_xy = xy
        self._omega_h = _TWO_PI * robot.laser_rate
        self._nodes = {}  # (sub-steps, node spacing) -> coarse node indices
        self._init_head_errors()

    def _init_head_errors(self):
        """Per-run phases and tilt states of the head errors, from a spawned generator."""
        err, n = self.errors, self.n
        self._aux = None
        random = (err.encoder_eccentricity, err.rate_ripple, err.tilt_sigma, err.latch_jitter)
        if any(val > 0.0 for val in random):
            self._aux = self.rng.spawn(1)[0]
        self._ecc_phase = self._ripple_phase = self._tilt = None
        if err.encoder_eccentricity > 0.0:
            self._ecc_phase = self._aux.uniform(0.0, _TWO_PI, n)
        if err.rate_ripple > 0.0:
            self._ripple_phase = self._aux.uniform(0.0, _TWO_PI, n)
        if err.tilt_sigma > 0.0:
            # (N, 2): roll, pitch at the end of the last detect() call (stationary start)
            self._tilt = err.tilt_sigma * self._aux.standard_normal((n, 2))

    @property
    def tilt(self):
        """Roll and pitch of the floor processes after the last :meth:`detect`, (N, 2) [rad].

        ``None`` when ``errors.tilt_sigma`` is 0 (the mounting tilt is not included).
        """
        return None if self._tilt is None else self._tilt.copy()

    # -- geometry -------------------------------------------------------------------------
    def beam_angle(self, t, run=None):
        """True chassis-frame beam angle β(t) [rad] (not wrapped).

        Parameters
        ----------
        t : array_like
            Time [s].
        run : array_like of int, optional
            Vehicle indices (default all, broadcasting ``t`` against (N,)).
        """
        phase = self.head_phase if run is None else self.head_phase[run]
        return phase + _TWO_PI * np.mod(self.robot.laser_rate * np.asarray(t, dtype=float), 1.0)

    def _target(self, x, y, psi, run, refl, ref_xy=None, need_range=True):
        """Bearing the beam must reach to start the reflection, and the range [rad, m].

        ``ref_xy`` = the true reflector coordinates ``(x, y)`` of ``(run, refl)`` when the
        caller has them already; with ``need_range`` False the range is not computed unless
        the bearing needs it (returned as None then).
        """
        p = self.robot.laser_offset
        px, py = x + p * np.cos(psi), y + p * np.sin(psi)
        if ref_xy is None:
            ref_xy = self.true_xy[run, refl, 0], self.true_xy[run, refl, 1]
        return self._bearing(ref_xy[0] - px, ref_xy[1] - py, psi, need_range)

    def _bearing(self, rx, ry, psi, need_range):
        """The second half of :meth:`_target`, from the head-to-reflector vector (rx, ry)."""
        w, div = self.errors.reflector_width, self.errors.beam_divergence
        leading_width = w > 0.0 and self.errors.detection == "leading"
        d = np.hypot(rx, ry) if need_range or leading_width else None
        theta = np.arctan2(ry, rx) - psi
        if leading_width:
            theta = theta - np.arcsin(np.minimum(0.5 * w / np.maximum(d, 1e-12), 1.0))
        if div > 0.0 and self.errors.detection == "leading":
            theta = theta - 0.5 * div
        return theta, d

    # -- detection ------------------------------------------------------------------------
    def detect(self, traj):
        """Every reflection during one step of the vehicles.

        Parameters
        ----------
        traj : Trajectory
            Motion over the step (from ``plant.vehicle.step(..., return_trajectory=True)``);
            crossings in the half-open interval (t[0], t[-1]] are returned, so consecutive
            steps neither miss nor repeat one.

        Returns
        -------
        Detections
            Sorted by (run, time).
        """
        n = self.n
        if traj.x.shape[1] != n:
            raise input_error("Goniometer.detect", "traj", traj.x.shape, f"{n} vehicles")
        s_count = traj.gamma.shape[0]
        h = (traj.t[-1] - traj.t[0]) / s_count
        # coarse nodes at most a quarter revolution apart
        q = max(1, int((0.25 / self.robot.laser_rate) / h))
        nodes = self._nodes.get((s_count, q))
        if nodes is None:
            nodes = np.unique(np.r_[np.arange(0, s_count, q), s_count])
            nodes.flags.writeable = False
            self._nodes[(s_count, q)] = nodes
        tn = traj.t[nodes]
        ref = self.true_xy[None]  # (1, N, M, 2): every run's reflectors, broadcast over nodes
        th, _ = self._target(
            traj.x[nodes][:, :, None], traj.y[nodes][:, :, None], traj.psi[nodes][:, :, None],
            None, None, ref_xy=(ref[..., 0], ref[..., 1]), need_range=False,
        )  # fmt: skip
        # unwrapped phase g = β − θ at the nodes (C, N, M), its revolution count and the
        # crossings between nodes (compiled: _node_phases)
        th = np.ascontiguousarray(th, dtype=float)
        g, k_hi = np.empty(th.shape), np.empty(th.shape)
        cap = (th.shape[0] - 1) * th.shape[1] * th.shape[2]
        c_idx, run, refl = (np.empty(cap, dtype=np.intp) for _ in range(3))
        count = _node_phases(
            th, np.ascontiguousarray(self.beam_angle(tn[0]), dtype=float),
            np.ascontiguousarray(tn, dtype=float), self._omega_h, _TWO_PI, g, k_hi, c_idx, run,
            refl,
        )  # fmt: skip
        c_idx, run, refl = c_idx[:count], run[:count], refl[:count]
        tilt = self._advance_tilt(traj) if self._tilt is not None else None
        if c_idx.size:
            dets = self._polish(traj, nodes, tn, g, k_hi, th, c_idx, run, refl, h, tilt)
        else:
            dets = Detections()
        if self.errors.spurious_rate > 0.0:
            dets = Detections.concat([dets, self._spurious(traj.t[0], traj.t[-1])])
        return dets

    def _advance_tilt(self, traj):
        """Advance the roll and pitch processes by each vehicle's distance over the step.

        Returns the states at the step's start and end, each (N, 2) [rad].
        """
        err = self.errors
        ds = np.sum(np.abs(traj.v * np.cos(traj.gamma)) * np.diff(traj.t)[:, None], axis=0)
        a = np.exp(-ds / err.tilt_correlation)[:, None]
        start = self._tilt
        noise = self._aux.standard_normal(start.shape)
        self._tilt = a * start + err.tilt_sigma * np.sqrt(1.0 - a * a) * noise
        return start, self._tilt

    def _head_error(self, traj, t_star, run, refl, h, tilt):
        """Reading error of the head at the crossings (eccentricity, ripple, tilt, latency)."""
        err = self.errors
        beta = self.beam_angle(t_star, run)
        out = np.zeros(beta.shape)
        if err.encoder_eccentricity > 0.0:
            out += err.encoder_eccentricity * np.sin(beta + self._ecc_phase[run])
        rate = self._omega_h
        if err.rate_ripple > 0.0:
            k = err.ripple_harmonic
            arg = k * beta + self._ripple_phase[run]
            out += (err.rate_ripple / k) * np.sin(arg)
            rate = self._omega_h * (1.0 + err.rate_ripple * np.cos(arg))
        if tilt is not None or err.mounting_roll != 0.0 or err.mounting_pitch != 0.0:
            roll = np.full(beta.shape, err.mounting_roll)
            pitch = np.full(beta.shape, err.mounting_pitch)
            if tilt is not None:
                start, end = tilt
                frac = ((t_star - traj.t[0]) / (traj.t[-1] - traj.t[0]))[:, None]
                now = start[run] + frac * (end[run] - start[run])
                roll, pitch = roll + now[:, 0], pitch + now[:, 1]
                if err.head_height > 0.0:
                    out += self._lever_arm_error(traj, t_star, run, refl, h, now)
            out += tilt_bearing_error(beta, roll, pitch)
        if err.latch_latency > 0.0 or err.latch_jitter > 0.0:
            tau = np.full(beta.shape, err.latch_latency)
            if err.latch_jitter > 0.0:
                tau = tau + err.latch_jitter * self._aux.standard_normal(beta.shape)
            out += rate * tau
        return out

    def _lever_arm_error(self, traj, t_star, run, refl, h, floor_tilt):
        """Bearing change from the head centre moved by its height times the floor tilt [rad]."""
        x, y, psi = _advance(traj, t_star, run, h)
        height = self.errors.head_height
        roll, pitch = floor_tilt[:, 0], floor_tilt[:, 1]
        fwd, left = height * np.cos(roll) * np.sin(pitch), -height * np.sin(roll)
        c, s = np.cos(psi), np.sin(psi)
        p = self.robot.laser_offset
        rx = self.true_xy[run, refl, 0] - (x + p * c)
        ry = self.true_xy[run, refl, 1] - (y + p * s)
        moved = np.arctan2(ry - (s * fwd + c * left), rx - (c * fwd - s * left))
        return wrap_angle(moved - np.arctan2(ry, rx))

    def _polish(self, traj, nodes, tn, g, k_hi, th, c_idx, run, refl, h, tilt):
        # flat indices of (c_idx, run, refl) and (c_idx + 1, run, refl) into the (C, N, M) arrays
        n, m = g.shape[1], g.shape[2]
        at = (c_idx * n + run) * m + refl
        at1 = at + n * m
        target = k_hi.take(at1) * _TWO_PI
        ta, tb = tn[c_idx], tn[c_idx + 1]
        gc, thc = g.take(at), th.take(at)
        fa = gc - target  # < 0
        fb = g.take(at1) - target  # >= 0
        ref_xy = self.true_xy[run, refl, 0], self.true_xy[run, refl, 1]
        tcoarse = ta.copy()
        # Illinois (regula falsi, halving the retained end's value when the same side is kept
        # twice) on every crossing at once, until all have converged: the arithmetic of each
        # iteration in two compiled passes around numpy's arctan2 (the bearing)
        was_right = np.zeros(ta.shape, dtype=bool)  # the side kept by the last iteration
        was_left = np.zeros(ta.shape, dtype=bool)
        tm, rx, ry, psi = (np.empty(ta.shape) for _ in range(4))
        arcs = tuple(np.ascontiguousarray(a) for a in (traj.x, traj.y, traj.psi, traj.gamma))
        arcs += (np.ascontiguousarray(traj.v),)
        run_c = np.ascontiguousarray(run, dtype=np.int64)
        for _ in range(60):
            _illinois_point(
                float(traj.t[0]), h, traj.t, *arcs, traj.wheelbase, self.robot.laser_offset,
                run_c, ref_xy[0], ref_xy[1], ta, tb, fa, fb, tm, rx, ry, psi,
            )  # fmt: skip
            th_m = self._bearing(rx, ry, psi, False)[0]
            if _illinois_update(
                th_m, thc, gc, tm, tcoarse, self._omega_h, target, ta, tb, fa, fb, was_right,
                was_left,
            ):  # fmt: skip
                break
        t_star = tb
        d = np.empty(t_star.shape)
        _ranges_at(
            float(traj.t[0]), h, traj.t, *arcs, traj.wheelbase, self.robot.laser_offset, run_c,
            ref_xy[0], ref_xy[1], t_star, d,
        )  # fmt: skip
        rob, err = self.robot, self.errors
        keep = (d >= rob.laser_min_range) & (d <= rob.laser_range)
        if err.miss_probability > 0.0:
            keep &= self.rng.random(keep.shape) >= err.miss_probability
        run, refl, t_star, d = run[keep], refl[keep], t_star[keep], d[keep]
        reading = self.beam_angle(t_star, run) - err.mounting_yaw
        if err.head_errors_on:
            reading = reading + self._head_error(traj, t_star, run, refl, h, tilt)
        if err.bearing_jitter > 0.0:
            reading = reading + err.bearing_jitter * self.rng.standard_normal(reading.shape)
        res = rob.encoder_resolution
        if (err.reflector_width > 0.0 or err.beam_divergence > 0.0) and err.detection == "centroid":
            # edge readings linearised about the centre crossing: β_c ∓ β̇·α / (β̇ − θ̇)
            eps = 1e-4
            th_p = self._target(*_advance(traj, t_star + eps, run, h), run, refl)[0]
            th_m = self._target(*_advance(traj, t_star - eps, run, h), run, refl)[0]
            th_dot = wrap_angle(th_p - th_m) / (2 * eps)
            alpha = np.arcsin(np.minimum(0.5 * err.reflector_width / d, 1.0))
            if err.beam_divergence > 0.0:
                alpha = alpha + 0.5 * err.beam_divergence
            half = self._omega_h * alpha / (self._omega_h - th_dot)
            c_s = np.floor(np.mod(reading - half, _TWO_PI) / res)
            c_e = np.floor(np.mod(reading + half, _TWO_PI) / res)
            c_e = np.where(c_e < c_s, c_e + rob.encoder_counts, c_e)
            count = np.floor(0.5 * (c_s + c_e)).astype(np.int64) % rob.encoder_counts
        else:
            count = np.floor(np.mod(reading, _TWO_PI) / res).astype(np.int64)
            count %= rob.encoder_counts
        t_rep = t_star
        if err.time_jitter > 0.0:
            t_rep = t_star + err.time_jitter * self.rng.standard_normal(t_star.shape)
        order = np.lexsort((t_rep, run))
        return Detections(
            run[order].astype(np.int64),
            t_rep[order],
            count[order],
            count[order] * res,
            refl[order].astype(np.int64),
        )

    def _spurious(self, t0, t1):
        k = self.rng.poisson(self.errors.spurious_rate * (t1 - t0), self.n)
        run = np.repeat(np.arange(self.n), k)
        t = self.rng.uniform(t0, t1, run.shape[0])
        reading = self.beam_angle(t, run) - self.errors.mounting_yaw
        res = self.robot.encoder_resolution
        count = np.floor(np.mod(reading, _TWO_PI) / res).astype(np.int64) % (
            self.robot.encoder_counts
        )
        return Detections(run, t, count, count * res, np.full(run.shape, -1, dtype=np.int64))


@kernel
def _node_phases(th, beta0, tn, omega_h, two_pi, g, k_hi, c_idx, run, refl):
    """The coarse pass of :meth:`Goniometer.detect` per node, run and reflector: the
    unwrapped phase g = mod(β₀ − θ₀, 2π) + ω_h (t_c − t₀) − Σ wrap(θ_k − θ_{k−1}) (the sum
    running along the nodes as ``np.cumsum``), its revolution count floor(g / 2π), and the
    crossings where the count goes up from node c to c + 1, listed in (c, run, reflector)
    order as ``np.nonzero`` lists them. Returns their number."""
    nn, m = th.shape[1], th.shape[2]
    acc = np.zeros((nn, m))
    count = 0
    for c in range(th.shape[0]):
        step = omega_h * (tn[c] - tn[0])
        for j in range(nn):
            for q in range(m):
                if c == 0:
                    gc = mod_two_pi(beta0[j] - th[0, j, q])
                else:
                    d = wrap_scalar(th[c, j, q] - th[c - 1, j, q])
                    acc[j, q] = d if c == 1 else acc[j, q] + d
                    gc = (g[0, j, q] + step) - acc[j, q]
                g[c, j, q] = gc
                k_hi[c, j, q] = np.floor(gc / two_pi)
        if c == 0:
            continue
        for j in range(nn):
            for q in range(m):
                if k_hi[c, j, q] > k_hi[c - 1, j, q]:
                    c_idx[count], run[count], refl[count] = c - 1, j, q
                    count += 1
    return count


@kernel
def _illinois_point(t0, h, tk, xs, ys, psis, gammas, vs, wheelbase, p, run, ref_x, ref_y,
                    ta, tb, fa, fb, tm, rx, ry, psi):  # fmt: skip
    """First half of an Illinois iteration of :meth:`Goniometer._polish`, per crossing: the
    false-position time ``tm`` in [ta, tb], the pose there on its sub-step's arc
    (:func:`~tricycle_workbench.plant.vehicle.arc`) and the head-to-reflector vector."""
    for c in range(ta.shape[0]):
        t = tb[c] - fb[c] * (tb[c] - ta[c]) / (fb[c] - fa[c])
        t = nan_min(tb[c], nan_max(ta[c], t))
        tm[c] = t
        rx[c], ry[c], psi[c] = _head_vector(
            t0, h, tk, xs, ys, psis, gammas, vs, wheelbase, p, run, ref_x, ref_y, t, c
        )


@kernel
def _ranges_at(t0, h, tk, xs, ys, psis, gammas, vs, wheelbase, p, run, ref_x, ref_y, t, d):
    """The head-to-reflector range ``d`` of each crossing at its time ``t`` (the pose on its
    sub-step's arc, as :func:`_illinois_point`)."""
    for c in range(t.shape[0]):
        rx, ry, _ = _head_vector(
            t0, h, tk, xs, ys, psis, gammas, vs, wheelbase, p, run, ref_x, ref_y, t[c], c
        )
        d[c] = math.hypot(rx, ry)


@kernel
def _head_vector(t0, h, tk, xs, ys, psis, gammas, vs, wheelbase, p, run, ref_x, ref_y, t, c):
    """The head-to-reflector vector of crossing ``c`` at time ``t`` and its vehicle's heading
    there ``(rx [m], ry [m], psi [rad])``: the pose on its sub-step's arc
    (:func:`~tricycle_workbench.plant.vehicle.arc`)."""
    q = math.floor((t - t0) / h)  # the sub-step (_substep: NaN and overflow give 0)
    k = 0 if not (0.0 <= q < 9223372036854775808.0) else min(int(q), gammas.shape[0] - 1)
    j = run[c]
    x, y, ps = arc(xs[k, j], ys[k, j], psis[k, j], gammas[k, j], vs[k, j], t - tk[k], wheelbase)
    return ref_x[c] - (x + p * math.cos(ps)), ref_y[c] - (y + p * math.sin(ps)), ps


@kernel
def _illinois_update(theta, thc, gc, tm, tc, omega_h, target, ta, tb, fa, fb, was_right,
                     was_left):  # fmt: skip
    """Second half of an Illinois iteration, per crossing: the phase at ``tm`` from its
    bearing, the bracket and the end values updated in place; True when every crossing has
    converged (bracket below 1e-12 s or phase within 1e-11 rad)."""
    done = True
    for c in range(ta.shape[0]):
        fm = gc[c] + omega_h * (tm[c] - tc[c]) - wrap_scalar(theta[c] - thc[c]) - target[c]
        right = fm >= 0.0
        if right:
            if was_right[c]:
                fa[c] = 0.5 * fa[c]
            fb[c] = fm
            tb[c] = tm[c]
        else:
            fa[c] = fm
            ta[c] = tm[c]
            if was_left[c]:
                fb[c] = 0.5 * fb[c]
        was_right[c] = right
        was_left[c] = not right
        if not ((tb[c] - ta[c]) < 1e-12 or fb[c] < 1e-11):
            done = False
    return done


def tilt_bearing_error(theta, roll, pitch):
    """Reading error of a tilted scan plane for reflectors that are tall vertical strips.

    The head's frame is the level chassis frame rotated by pitch about the chassis y axis
    after roll about the x axis, R = R_y(pitch)·R_x(roll) (so the beam at encoder angle 0
    still points along the chassis heading ψ). The beam meets the strip at horizontal azimuth
    θ at the elevation ε of the tilted plane there,
    tan ε = tan(roll)·sin θ / cos(pitch) − tan(pitch)·cos θ, and the encoder then reads
    β = atan2(y, x) of Rᵀ(cos θ, sin θ, tan ε). Second order in the tilt:
    β − θ ≈ roll·pitch·sin²θ + ½(roll² − pitch²)·sin θ cos θ.

    Parameters
    ----------
    theta : array_like
        Horizontal azimuth of the reflector in the chassis frame [rad].
    roll, pitch : array_like
        Tilt of the scan plane [rad] (roll: left side up; pitch: nose down).

    Returns
    -------
    ndarray
        Encoder angle minus θ, wrapped [rad].
    """
    theta, roll, pitch = (np.asarray(a, dtype=float) for a in (theta, roll, pitch))
    c, s = np.cos(theta), np.sin(theta)
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    tan_eps = sr * s / (cr * cp) - sp * c / cp
    x = c * cp - tan_eps * sp
    y = s * cr + (c * sp + tan_eps * cp) * sr
    return wrap_angle(np.arctan2(y, x) - theta)


def _substep(traj, t, h):
    """Index of the sub-step of ``traj`` (of length ``h``) holding each time ``t``."""
    k = np.floor((t - traj.t[0]) / h).astype(np.int64)
    return np.minimum(np.maximum(k, 0), traj.gamma.shape[0] - 1)  # ints: np.clip, no overhead


def _advance(traj, t, run, h):
    k = _substep(traj, t, h)
    return traj.pose_at(k, run, t - traj.t[k])
