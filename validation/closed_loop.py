"""The localizer-in-the-loop closed-loop simulation, vectorised over N runs.

This module owns the discrete-time loop that ties the plant (vehicle, goniometer, odometry),
the robot's software (dynamic localizer, guidance controller) and a :class:`Scenario`
together, and the ground-truth error signals the metrics are computed from. It implements no
physics, no localizer and no guidance law: those come from :mod:`plant`,
:mod:`tricycle_workbench.validation.localizer` and
:func:`tricycle_workbench.validation.controller_factory.make_controller`.

Loop (every control period T = ``robot.control_period``, zero-order hold, all runs at once):

1. the plant advances by T holding the commands (``plant.vehicle.step`` at the plant rate,
   returning the exact motion);
2. the goniometer reports every reflection in (t, t + T]; each detection is handed to the
   localizer in time order (one per run per call), which propagates with the last odometry
   sample and updates;
3. the encoders are sampled at t + T (``plant.odometry.sample_odometry``) and given to the
   localizer, whose estimate is propagated to t + T;
4. the controller of the current leg computes the steering-rate demand from that estimate
   and the encoders only (no ground truth); the speed demand comes from the leg's speed
   profile at the controller's own arc length, capped by a braking envelope
   ``sqrt(2 · 0.7 a_max · remaining)`` (+ a 0.03 m/s creep) so that the vehicle stops at the
   end of the path; the demands are held for the next period.

Legs run synchronously: a run that finishes a leg waits at a stop (excluded from the metrics)
until every run has finished it; then every run switches mode and controller at once
(mode switching between cruise and manoeuvre happens at a stop). Fail-safe (SPEC §7.3): when
the localizer's health says dead reckoning travelled more than ``failsafe_distance`` (0.5 m)
since the last fix, the run is commanded v = 0 and flagged. A run whose guided point is more
than ``divergence_limit`` (1 m) from the controller's projection, or whose state is not
finite, is stopped and flagged diverged. A leg not finished within the scenario's time limit
flags the run as timed out. Ground truth is used only for these harness flags and for the
metrics.
"""

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from tricycle_workbench.core.angles import wrap_angle
from tricycle_workbench.core.errors import input_error
from tricycle_workbench.design.curvature import arc_reference
from tricycle_workbench.plant import goniometer, odometry, vehicle
from tricycle_workbench.plant.error_model import GroundTruthErrors, load_error_model
from tricycle_workbench.plant.maps import default_lab_map, load_map
from tricycle_workbench.validation import metrics as M
from tricycle_workbench.validation.controller_factory import make_controller
from tricycle_workbench.validation.localizer.dynamic import (
    DynamicLocalizer,
    LocalizerConfig,
)
from tricycle_workbench.validation.scenarios import build_paths

__all__ = [
    "ClosedLoopResult",
    "LegTruth",
    "SimulationOptions",
    "initial_poses",
    "run_rng",
    "simulate",
]

_BRAKE_FRACTION = 0.7
_CREEP = 0.03
_STOPPED = 5e-3
#: Spawn-key suffix of the metrics' generator ("gt" in ASCII), far from the small integers
#: that ``SeedSequence.spawn`` hands out.
_METRICS_KEY = 0x6774


@dataclass(frozen=True)
class SimulationOptions:
    """Harness settings (not part of the robot or the scenario).

    Parameters
    ----------
    failsafe_distance : float
        Dead-reckoning distance without a fix that stops the vehicle [m] (SPEC §7.3).
    divergence_limit : float
        Distance of the true guided point from the controller's projection beyond which a run
        is declared diverged and stopped [m].
    record : bool
        Keep the time series (needed for metrics and plots).
    randomise : bool
        Draw the initial condition per run from the scenario's randomisation (Monte Carlo);
        False = nominal initial condition for every run (noise seeds still differ).
    standstill_revolutions : float
        The vehicle stands still (localizing) for this many head revolutions before it
        starts, as a real AGV does after power-up; these samples are not in the metrics.
        Two revolutions: with one, a few runs in a hundred start with a fix tens of mm off
        (the localizer's first revolution after its reset, reported upstream).
    pose_feedback : str
        ``"localizer"`` (default: the dynamic localizer's estimate, the product's loop) or
        ``"exact"`` (the true pose of O is fed back and the goniometer is not simulated; for
        linear-prediction tests and the continuous-time comparison).
    odometry_hold : str
        How the localizer holds the odometry inside a control period: ``"linear"`` (default:
        the period's detections are processed at its end, once the closing odometry sample
        is in, with the two samples interpolated; causal, since the law runs then) or
        ``"zoh"`` (each detection processed with the opening sample held).
    localizer_options : dict
        Extra keyword arguments for the dynamic localizer.
    controller_params : dict
        ``kind -> params`` dataclass for the peers (None = their documented fair tuning).
    law_backends : dict
        ``mode -> callable(LawController) -> Controller``: replaces our law's controller in
        that mode's legs (software in the loop: the exported C,
        :class:`tricycle_workbench.validation.sil.CLaw`); other modes run the Python law.
    """

    failsafe_distance: float = 0.5
    divergence_limit: float = 1.0
    record: bool = True
    randomise: bool = False
    standstill_revolutions: float = 2.0
    pose_feedback: str = "localizer"
    odometry_hold: str = "linear"
    localizer_options: dict = field(default_factory=dict)
    controller_params: dict = field(default_factory=dict)
    law_backends: dict = field(default_factory=dict)


@dataclass(frozen=True)
class LegTruth:
    """Ground-truth error signals of one leg (arrays (N, T) over the whole time axis).

    Parameters
    ----------
    active : ndarray of bool
        Samples where the run is driving this leg (not waiting, not stopped by a flag).
    eps : ndarray
        True lateral error of the guided point [m] (SPEC §4.1 signs).
    wheel_error : ndarray
        ξ_r − ξ_r,ref [rad] (see :mod:`tricycle_workbench.validation.metrics`).
    heading_error : ndarray
        ξ − ξ_ref [rad].
    s : ndarray
        Arc length of the true guided point's projection [m].
    loc_lat : ndarray
        Localizer lateral error of the guided point [m].
    """

    active: np.ndarray
    eps: np.ndarray
    wheel_error: np.ndarray
    heading_error: np.ndarray
    s: np.ndarray
    loc_lat: np.ndarray


@dataclass
class ClosedLoopResult:
    """Time series and flags of N closed-loop runs of one scenario with one controller kind.

    Arrays of shape (N, T) unless stated; ``t`` is (T,). Truth: ``x, y, psi`` (pose of O),
    ``gamma``, ``v``; robot software: ``x_hat, y_hat, psi_hat`` (localizer estimate propagated
    to the sample time), ``gamma_meas, v_meas`` (encoders), ``u_cmd, v_cmd`` (demands: ``u_cmd``
    is the steering rate held from this sample to the next), ``ctrl_lateral, ctrl_xi_r,
    ctrl_s`` (the controller's own view); ``leg`` (index of the leg being driven, −1
    waiting/stopped); ``fix_age_distance`` (dead reckoning since the last fix [m]);
    ``loc_status`` (the localizer's last status, ``EST_*`` of
    :mod:`tricycle_workbench.validation.localizer.dynamic`; 0 = fix with exact feedback).
    Actuators: ``gamma_ref`` (the servo reference, clipped at ±``steer_max``) and
    ``wheel_rate`` (the wheel's steering rate at the sample [rad/s]: with a servo lag τ,
    ``(γ_ref − γ)/τ`` clipped to ±``steer_rate_max``, exact for the first-order servo; without
    lag, the mean rate over the period that ends at the sample); :attr:`rate_limited` and
    :attr:`angle_limited` are the saturation flags. Per-run flags (N,): ``failsafe``,
    ``diverged``, ``timed_out``; ``leg_done`` (N, legs); ``reflector_xy`` (M, 2) the map
    used. For the metrics: ``ground_truth``, the error model's
    :class:`~tricycle_workbench.plant.error_model.GroundTruthErrors`, and
    ``metrics_seed``, the :class:`numpy.random.SeedSequence` of its draws (derived from the
    batch's generator without drawing from it: a function of (seed, batch) only).
    """

    scenario: object
    controller: str
    robot: object
    paths: list
    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    psi: np.ndarray
    gamma: np.ndarray
    v: np.ndarray
    x_hat: np.ndarray
    y_hat: np.ndarray
    psi_hat: np.ndarray
    gamma_meas: np.ndarray
    v_meas: np.ndarray
    u_cmd: np.ndarray
    v_cmd: np.ndarray
    ctrl_lateral: np.ndarray
    ctrl_xi_r: np.ndarray
    ctrl_s: np.ndarray
    leg: np.ndarray
    fix_age_distance: np.ndarray
    loc_status: np.ndarray
    gamma_ref: np.ndarray
    wheel_rate: np.ndarray
    failsafe: np.ndarray
    diverged: np.ndarray
    timed_out: np.ndarray
    leg_done: np.ndarray
    ground_truth: GroundTruthErrors
    metrics_seed: np.random.SeedSequence
    n_detections: int = 0
    wall_time: float = 0.0
    reflector_xy: np.ndarray | None = None

    @property
    def n(self):
        """Number of runs."""
        return self.x.shape[0]

    @property
    def rate_limited(self):
        """Steering-rate command at the limit, ``|u_cmd| >= steer_rate_max`` (N, T) bool."""
        return np.abs(self.u_cmd) >= self.robot.steer_rate_max

    @property
    def angle_limited(self):
        """Servo reference clipped at the angle limit, ``|γ_ref| >= steer_max`` (N, T) bool."""
        return np.abs(self.gamma_ref) >= self.robot.steer_max

    def truth(self, k):
        """Ground-truth error signals of leg ``k`` (:class:`LegTruth`, cached)."""
        cache = self.__dict__.setdefault("_truth_cache", {})
        if k not in cache:
            cache[k] = self._truth(k)
        return cache[k]

    def _truth(self, k):
        leg = self.scenario.legs[k]
        path = self.paths[k]
        L = self.robot.wheelbase
        off = L if leg.guide_point == "C" else 0.0
        active = self.leg == k
        gx = self.x + off * np.cos(self.psi)
        gy = self.y + off * np.sin(self.psi)
        flat = active.reshape(-1)
        n, t_len = self.x.shape
        eps = np.full((n, t_len), np.nan)
        wheel = np.full((n, t_len), np.nan)
        head = np.full((n, t_len), np.nan)
        s = np.full((n, t_len), np.nan)
        if flat.any():
            hint = self.ctrl_s.reshape(-1)[flat]
            hint = np.where(np.isfinite(hint), hint, 0.0)
            proj = path.project_near(
                gx.reshape(-1)[flat], gy.reshape(-1)[flat], hint, self.psi.reshape(-1)[flat]
            )
            kappa = np.clip(proj.kappa, -0.999 / max(off, 1e-9), 0.999 / max(off, 1e-9))
            g_ref, xi_ref = arc_reference(kappa, L, leg.guide_point)
            gam = self.gamma.reshape(-1)[flat]
            xi = proj.xi
            eps.reshape(-1)[flat] = proj.lateral
            wheel.reshape(-1)[flat] = wrap_angle(xi + gam - (xi_ref + g_ref))
            head.reshape(-1)[flat] = wrap_angle(xi - xi_ref)
            s.reshape(-1)[flat] = proj.s
        # localizer lateral error of the guided point, normal to its true direction of motion
        ex = self.x_hat + off * np.cos(self.psi_hat)
        ey = self.y_hat + off * np.sin(self.psi_hat)
        direction = self.psi + (self.gamma if leg.guide_point == "C" else 0.0)
        lat = M.localizer_lateral_error(ex, ey, gx, gy, direction)
        lat = np.where(active, lat, np.nan)
        return LegTruth(active, eps, wheel, head, s, lat)

    def leg_metrics(self):
        """Per-leg metric arrays (N,), in leg order (:func:`validation.metrics.leg_metrics`).

        The ground truth's position errors (``paper_localizer_*``) are drawn leg after leg from
        a generator seeded by ``metrics_seed``, fresh on every call (same result each time);
        with ``position_sigma = 0`` nothing is drawn.
        """
        gt = self.ground_truth
        rng = np.random.default_rng(self.metrics_seed) if gt.position_sigma > 0 else None
        out = []
        rate_limited, angle_limited = self.rate_limited, self.angle_limited
        for k in range(len(self.scenario.legs)):
            tr = self.truth(k)
            ok = self.leg_done[:, k] & ~self.failsafe & ~self.diverged & ~self.timed_out
            out.append(
                M.leg_metrics(
                    eps=tr.eps,
                    wheel_error=tr.wheel_error,
                    heading_error=tr.heading_error,
                    s=tr.s,
                    loc_lat=tr.loc_lat,
                    active=tr.active,
                    t=self.t,
                    ok=ok,
                    mark_period=gt.mark_period,
                    position_sigma=gt.position_sigma,
                    rng=rng,
                    steer_rate=self.u_cmd,
                    wheel_rate=self.wheel_rate,
                    gamma=self.gamma,
                    rate_limited=rate_limited,
                    angle_limited=angle_limited,
                )
            )
        return out

    def metrics(self):
        """Per-run metrics as JSON-ready dicts: ``(combined, {leg name: per-leg})`` lists of N."""
        legs = self.leg_metrics()
        combined = M.combine_legs(legs)
        flags = {
            "failsafe_stop": self.failsafe,
            "diverged": self.diverged,
            "timed_out": self.timed_out,
        }
        runs = []
        for i in range(self.n):
            r = M.run_values(combined, i)
            r.pop("settled", None)
            for name, arr in flags.items():
                r[name] = bool(arr[i])
            runs.append(r)
        per_leg = {}
        for leg, lm in zip(self.scenario.legs, legs, strict=True):
            vals = []
            for i in range(self.n):
                r = M.run_values(lm, i)
                r.pop("settled", None)
                vals.append(r)
            per_leg[leg.name] = vals
        return runs, per_leg


def run_rng(seed, batch=0):
    """The random generator of one batch of runs: independent of the number of workers.

    Parameters
    ----------
    seed : int
        Campaign seed.
    batch : int
        Batch index.
    """
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(int(batch),)))


def _metrics_seed(rng):
    """The seed of the metrics' own draws: a child of ``rng``'s seed that nothing else uses.

    Built from the entropy and spawn key of ``rng``'s :class:`numpy.random.SeedSequence`
    (nothing is drawn from ``rng`` and its spawn counter is untouched), extended by a
    constant, so that the metrics' random numbers depend only on how ``rng`` was seeded.
    """
    seq = rng.bit_generator.seed_seq
    return np.random.SeedSequence(entropy=seq.entropy, spawn_key=(*seq.spawn_key, _METRICS_KEY))


def initial_poses(scenario, path, robot, n, rng=None, randomise=False):
    """True initial state of the vehicle for N runs (pose of O, steering angle).

    The guided point is displaced from the start of leg 0's path by the scenario's lateral
    offset (left of the chassis-forward direction) and, when randomising, by Gaussian draws
    (lateral, along the path, heading); the chassis heading is the steady-arc reference
    (θ_p + ξ_ref) plus the heading error; the steering angle is ``initial.steer`` or γ_ref.

    Returns
    -------
    tuple of ndarray (N,)
        ``(x_O, y_O, psi, gamma)`` [m, m, rad, rad].
    """
    leg = scenario.legs[0]
    ini = scenario.initial
    L = robot.wheelbase
    off = L if leg.guide_point == "C" else 0.0
    x0, y0 = (float(np.asarray(c).reshape(-1)[0]) for c in path.point(np.array([0.0])))
    travel = float(np.asarray(path.heading(np.array([0.0]))).reshape(-1)[0])
    kap = float(np.asarray(path.curvature(np.array([0.0]))).reshape(-1)[0])
    theta_p = travel + (math.pi if path.reverse else 0.0)
    kappa = -kap if path.reverse else kap
    g_ref, xi_ref = (float(v) for v in arc_reference(kappa, L, leg.guide_point))
    lat = np.full(n, ini.lateral_offset)
    along = np.zeros(n)
    dpsi = np.full(n, ini.heading_error)
    if randomise:
        rng = np.random.default_rng() if rng is None else rng
        rs = scenario.randomise
        lat = lat + rs.lateral_offset_sigma * rng.standard_normal(n)
        along = rs.along_sigma * rng.standard_normal(n)
        dpsi = dpsi + rs.heading_error_sigma * rng.standard_normal(n)
    gx = x0 - lat * math.sin(theta_p) + along * math.cos(travel)
    gy = y0 + lat * math.cos(theta_p) + along * math.sin(travel)
    psi = theta_p + xi_ref + dpsi
    gamma = np.full(n, g_ref if ini.steer is None else ini.steer)
    return gx - off * np.cos(psi), gy - off * np.sin(psi), psi, gamma


def _resolve_errors(spec):
    """The :class:`plant.error_model.ErrorModel` named by a scenario's ``errors`` entry."""
    return load_error_model("ideal" if spec == "none" else spec)


def simulate(
    scenario,
    robot,
    gains,
    controller="law",
    *,
    n=1,
    rng=None,
    reflector_map=None,
    errors=None,
    options=None,
):
    """Run N closed-loop runs of ``scenario`` (vectorised) and return their time series.

    Parameters
    ----------
    scenario : tricycle_workbench.validation.scenarios.Scenario
    robot : tricycle_workbench.plant.robot.Robot
    gains : dict
        ``{"cruise": GainTable, "manoeuvre": GainTable}`` (the modes the legs use).
    controller : str
        ``"law"``, ``"pure-pursuit"`` or ``"stanley"`` (see ``make_controller``).
    n : int
        Number of runs N.
    rng : numpy.random.Generator, optional
        Randomness of the batch (noise, per-run error draws, head phases, initial conditions).
    reflector_map : tricycle_workbench.plant.maps.ReflectorMap, optional
        Default: the scenario's map.
    errors : tricycle_workbench.plant.error_model.ErrorModel, optional
        Error model; default: the scenario's.
    options : SimulationOptions, optional

    Returns
    -------
    ClosedLoopResult
    """
    t_wall = time.perf_counter()
    opts = SimulationOptions() if options is None else options
    rng = np.random.default_rng(0) if rng is None else rng
    n = int(n)
    if n < 1:
        raise input_error("simulate", "n", n, "an integer >= 1")
    if reflector_map is None:
        reflector_map = default_lab_map() if scenario.map == "default" else load_map(scenario.map)
    if errors is None:
        errors = _resolve_errors(scenario.errors)
    for mode in scenario.modes():
        if gains.get(mode) is None:
            raise input_error("simulate", f"gains.{mode}", None, f"a gain table for mode {mode}")
    if opts.pose_feedback not in ("localizer", "exact"):
        raise input_error(
            "SimulationOptions", "pose_feedback", opts.pose_feedback, "'localizer' or 'exact'"
        )
    exact = opts.pose_feedback == "exact"
    paths = build_paths(scenario, robot)
    sim_robot = robot
    dt = robot.control_period

    # -- initial state and sensors ---------------------------------------------------------
    x0, y0, psi0, g0 = initial_poses(scenario, paths[0], robot, n, rng, opts.randomise)
    state = vehicle.initial_state(x0, y0, psi0, g0, 0.0, n=n)
    gonio = goniometer.Goniometer(
        sim_robot, reflector_map, n, errors.laser, rng, head_phase=rng.uniform(0, 2 * np.pi, n)
    )
    odo_run = errors.odometry.draw(rng, n)
    v_meas, g_meas = odometry.sample_odometry(sim_robot, state, errors.odometry, rng, odo_run)
    if exact:
        loc = _ExactPose(state)
    else:
        loc = _make_localizer(robot, reflector_map, state, v_meas, g_meas, opts, rng)

    time_limit = scenario.default_time_limit([p.length for p in paths])
    legs = scenario.legs
    n_leg = len(legs)
    failsafe = np.zeros(n, bool)
    diverged = np.zeros(n, bool)
    timed_out = np.zeros(n, bool)
    leg_done = np.zeros((n, n_leg), bool)
    rec = {k: [] for k in _REC_KEYS}
    n_det = 0
    u_cmd = np.zeros(n)
    v_cmd = np.zeros(n)

    prev_gamma = state.gamma

    def record(leg_idx, out, est):
        if not opts.record:
            return
        rec["wheel_rate"].append(_wheel_rate(robot, state, prev_gamma, dt))
        rec["gamma_ref"].append(state.gamma_cmd)
        rec["loc_status"].append(est[4])
        rec["t"].append(state.t)
        for name in ("x", "y", "psi", "gamma", "v"):
            rec[name].append(getattr(state, name))
        rec["x_hat"].append(est[0])
        rec["y_hat"].append(est[1])
        rec["psi_hat"].append(est[2])
        rec["fix_age_distance"].append(est[3])
        rec["gamma_meas"].append(g_meas)
        rec["v_meas"].append(v_meas)
        rec["u_cmd"].append(u_cmd)
        rec["v_cmd"].append(v_cmd)
        rec["ctrl_lateral"].append(out.lateral)
        rec["ctrl_xi_r"].append(out.xi_r)
        rec["ctrl_s"].append(out.s)
        rec["leg"].append(leg_idx)

    t_motion = state.t + opts.standstill_revolutions / robot.laser_rate
    for k, (leg, path) in enumerate(zip(legs, paths, strict=True)):
        ctrl = make_controller(
            controller,
            path,
            robot,
            gains=gains[leg.mode],
            guide_point=leg.guide_point,
            params=opts.controller_params.get(controller),
        )
        if controller == "law" and leg.mode in opts.law_backends:
            ctrl = opts.law_backends[leg.mode](ctrl)
        ctrl.reset(n)
        sign = -1.0 if path.reverse else 1.0
        off = robot.wheelbase if leg.guide_point == "C" else 0.0
        brake = _BRAKE_FRACTION * (robot.accel_max if robot.accel_max else 1.0)
        t_leg_end = max(state.t, t_motion) + time_limit
        finished = failsafe | diverged | timed_out
        stopped_flag = finished.copy()
        est = loc.estimate(state.t)
        out = ctrl.command(state.t, est[0], est[1], est[2], g_meas, v_meas)
        while True:
            done = np.asarray(out.done, bool)
            # speed demand: profile at the controller's arc length, braking envelope, stop when done
            remaining = np.maximum(path.length - np.asarray(out.s, float), 0.0)
            v_mag = np.minimum(leg.speed.at(out.s), np.sqrt(2.0 * brake * remaining) + _CREEP)
            halt = done | stopped_flag
            slow = np.abs(v_meas) < _STOPPED
            at_rest = done & slow
            idle = stopped_flag | at_rest
            v_cmd = np.where(halt, 0.0, sign * v_mag)
            u_cmd = np.where(idle, 0.0, np.asarray(out.u_cmd, float))
            leg_idx = np.where(idle, -1, k)
            if state.t < t_motion - 1e-9:  # localizing at standstill before the start
                v_cmd = np.zeros(n)
                u_cmd = np.zeros(n)
                leg_idx = np.full(n, -1)
            record(leg_idx, out, est)
            arrived = at_rest & ~stopped_flag
            leg_done[:, k] |= arrived
            if (leg_done[:, k] | (stopped_flag & slow)).all():
                break  # every run arrived, or was flagged and has come to a stop
            if state.t >= t_leg_end:
                timed_out |= ~(leg_done[:, k] | stopped_flag)
                break
            prev_gamma = state.gamma
            state, traj = vehicle.step(sim_robot, state, v_cmd, u_cmd, dt, return_trajectory=True)
            if exact:
                loc.state = state
            else:
                dets = gonio.detect(traj)
                n_det += len(dets)
                if len(dets):
                    loc.update(dets.run, dets.t, dets.bearing)
            v_meas, g_meas = odometry.sample_odometry(
                sim_robot, state, errors.odometry, rng, odo_run
            )
            loc.odometry(state.t, v_meas, g_meas)
            est = loc.estimate(state.t)
            out = ctrl.command(state.t, est[0], est[1], est[2], g_meas, v_meas)
            # harness flags (ground truth used only here and in the metrics)
            lost = np.asarray(est[3], float) > opts.failsafe_distance
            gx = state.x + off * np.cos(state.psi)
            gy = state.y + off * np.sin(state.psi)
            # np.clip(np.nan_to_num(s), 0, length) without their overhead (NaN -> 0)
            px, py = path.point(np.minimum(path.length, np.fmax(0.0, np.asarray(out.s, float))))
            far = ~(np.hypot(gx - px, gy - py) <= opts.divergence_limit)
            bad = ~np.isfinite(np.asarray(out.u_cmd, float)) | ~np.isfinite(est[0])
            new_fs = lost & ~stopped_flag
            new_div = (far | bad) & ~stopped_flag & ~new_fs
            failsafe |= new_fs
            diverged |= new_div
            stopped_flag = stopped_flag | new_fs | new_div
            out = _sanitize(out)

    arrays = {}
    for key in _REC_KEYS:
        if key == "t":
            arrays[key] = np.asarray(rec["t"], float)
        elif opts.record:
            arrays[key] = np.stack(rec[key], axis=1) if rec[key] else np.zeros((n, 0))
        else:
            arrays[key] = np.zeros((n, 0))
    arrays["leg"] = arrays["leg"].astype(int)
    return ClosedLoopResult(
        scenario=scenario,
        controller=controller,
        robot=robot,
        paths=paths,
        failsafe=failsafe,
        diverged=diverged,
        timed_out=timed_out,
        leg_done=leg_done,
        ground_truth=errors.ground_truth,
        metrics_seed=_metrics_seed(rng),
        n_detections=n_det,
        wall_time=time.perf_counter() - t_wall,
        reflector_xy=np.asarray(reflector_map.xy, float),
        **arrays,
    )


_REC_KEYS = (
    "t",
    "x",
    "y",
    "psi",
    "gamma",
    "v",
    "x_hat",
    "y_hat",
    "psi_hat",
    "gamma_meas",
    "v_meas",
    "u_cmd",
    "v_cmd",
    "ctrl_lateral",
    "ctrl_xi_r",
    "ctrl_s",
    "leg",
    "fix_age_distance",
    "loc_status",
    "gamma_ref",
    "wheel_rate",
)


def _wheel_rate(robot, state, prev_gamma, dt):
    """The wheel's steering rate at ``state.t`` [rad/s] (see :class:`ClosedLoopResult`)."""
    if robot.steer_lag > 0.0:
        rate = (state.gamma_cmd - state.gamma) / robot.steer_lag
        return np.minimum(robot.steer_rate_max, np.maximum(-robot.steer_rate_max, rate))  # clip
    return (state.gamma - prev_gamma) / dt


def _sanitize(out):
    """Replace non-finite controller outputs by safe values (the run is already flagged)."""
    fields = {}
    for name in ("u_cmd", "lateral", "xi", "xi_r", "s"):
        v = np.asarray(getattr(out, name), float)
        if not np.isfinite(v).all():
            fields[name] = np.nan_to_num(v, nan=0.0, posinf=0.0, neginf=0.0)
    return replace(out, **fields) if fields else out


def _make_localizer(robot, reflector_map, state, v_meas, g_meas, opts, rng):
    """The dynamic localizer, initialised at the known start pose (see :class:`_LocalizerLink`)."""
    return _LocalizerLink(robot, reflector_map, state, v_meas, g_meas, opts)


class _ExactPose:
    """Exact pose feedback (``pose_feedback="exact"``): the true pose of O, no localizer."""

    def __init__(self, state):
        self.state = state

    def odometry(self, t, v, gamma):
        pass

    def estimate(self, t):
        st = self.state
        return st.x, st.y, st.psi, np.zeros(st.n), np.zeros(st.n, np.int8)


class _LocalizerLink:
    """Adapter between the harness and :class:`validation.localizer.dynamic.DynamicLocalizer`.

    The localizer starts from the known initial configuration (the paper's assumption: the
    vehicle is placed at a known pose), with the odometry sample of t = 0 held.
    """

    def __init__(self, robot, reflector_map, state, v_meas, g_meas, opts):
        cfg = LocalizerConfig(
            **{"failsafe_distance": opts.failsafe_distance, **opts.localizer_options}
        )
        if opts.odometry_hold not in ("linear", "zoh"):
            raise input_error(None, "odometry_hold", opts.odometry_hold, "'linear' or 'zoh'")
        self.linear = opts.odometry_hold == "linear"
        self.loc = DynamicLocalizer(robot, reflector_map, state.n, cfg)
        self.loc.reset(state.x, state.y, state.psi, t=state.t)
        self.loc.set_odometry(v_meas, g_meas)
        self.sample = (state.t, v_meas, g_meas)
        self.pending = None

    def update(self, run, t, bearing):
        if self.linear:
            self.pending = (run, t, bearing)  # processed at the end of the period
        else:
            self.loc.process(run, t, bearing)

    def odometry(self, t, v, gamma):
        if self.linear:
            t0, v0, g0 = self.sample
            self.loc.set_odometry_ramp(t0, v0, g0, t, v, gamma)
            if self.pending is not None:
                self.loc.process(*self.pending)
                self.pending = None
            self.sample = (t, v, gamma)
        # dead reckoning to t, then hold the new sample
        self.loc.propagate(t)
        self.loc.set_odometry(v, gamma)

    def estimate(self, t):
        e = self.loc.estimate()
        return e.x, e.y, e.psi, e.distance_since_fix, e.status
