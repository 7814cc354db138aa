"""Closed-loop performance metrics (issue 6 definitions), vectorised over runs.

This module owns the *definitions* of every figure that ``tricycle validate`` reports and the
way a Monte Carlo campaign summarises them. It works on plain arrays (leading axis = run,
second axis = control sample), so it is independent of how the time series were produced.

Definitions
-----------
- ε is the TRUE signed lateral error of the guided point (C in cruise, O in manoeuvre), SPEC §3
  and §4.1 sign conventions.
- The transient ends the first time the true ``|ε|`` falls below 10 % of the initial offset
  ``|ε(t0)|``, or below the localization noise floor when that is larger (the rms of the run's
  localizer lateral error over the leg, :func:`noise_floor`: the truck cannot be held tighter
  than the estimate it steers by); when the initial offset is zero (below
  ``zero_offset``, default 1 mm) it ends at the start. When it never ends the run is flagged
  ``settled = False``, the "after transient" window is the whole leg (so the figures stay
  numbers and stay pessimistic) and ``transient_end_distance_m`` is ``None``. The
  ``*_after_transient_*`` figures are taken over the samples from the end of the transient to
  the end of the leg; ``max_lateral_error_m`` is the max ``|ε|`` over the whole leg (transient
  included).
- ``transient_end_distance_m``: arc length travelled along the path by the guided point's
  projection from the start of the leg to the end of the transient (the distance to the first
  10 % crossing) [m].
- ``settling_distance_m`` (SPEC §11, the definition of the design's prediction): arc length
  travelled along the path by the guided point's projection from the start of the leg to the
  LAST active sample with ``|ε| > max(0.02 |ε0|, noise floor)`` [m]; 0 when no sample is
  outside that band or when ``|ε0| < zero_offset``; ``None`` when the leg's last sample is
  still outside it (never settled).
- Actuators (when the harness supplies them): ``time_at_steer_rate_limit_s`` and
  ``time_at_steer_angle_limit_s`` count the active samples whose saturation flag is raised
  (the rate command held for the next period at ``|u| >= steer_rate_max``; the servo
  reference clipped at ``|γ_ref| >= steer_max``), one control period each [s];
  ``*_fraction`` divides that count by the leg's active samples; ``peak_commanded_steer_rate``
  (max ``|u|``), ``peak_wheel_steer_rate`` (max ``|γ̇|`` of the wheel) and
  ``peak_steer_angle`` (max ``|γ|``) are maxima over the leg [deg/s, deg].
- Wheel-orientation error: ``ξ_r − ξ_r,ref`` where ξ_r = ψ + γ − θ_p is the drive wheel's
  orientation error relative to the path direction (chassis-forward convention, SPEC §4.1) and
  ξ_r,ref its value on the steady reference (0 for a C-guided path, γ_ref = atan(L κ) for an
  O-guided one). The harness supplies it; this module only takes max ``|·|``.
- Localizer lateral error ``e_lat``: the component, perpendicular to the true path of the guided
  point (its true direction of motion), of (estimated − true) position of that point. The
  ``localizer_*`` figures are the mean, the standard deviation and the maximum of ``|e_lat|``
  over every control sample of the leg.
- Paper-comparable localizer figures ``paper_localizer_*``: the paper measured ``|e_lat|`` on
  tracer marks, one per second, by photometry. Marks fall at ``t_start + k · mark_period``
  (k = 0, 1, ...; ``t_start`` the leg's first active sample, no mark after its last one); each
  mark takes ``e_lat`` of the control sample nearest its time (the earlier one on a tie), plus
  the ground truth's own error, a Gaussian draw of std ``position_sigma`` per mark. The figures
  are the mean, the standard deviation and the maximum of ``|e_lat + noise|`` over the marks of
  the leg; over a scenario the marks of every leg are pooled. These, not the per-sample ones,
  are compared with the paper (its maximum is taken over about 25 marks, ours per sample over
  about 50 times as many, and a maximum grows with the number of samples).
- ``stable``: the transient ended, every sample is finite, the max ``|ε|`` over the last 2 s
  of the leg does not exceed ``max(|ε0|, 50 mm)`` (no limit cycle or slow divergence after
  the first crossing; every embedded leg ends on a straight), and the harness's conditions
  hold (path completed, no fail-safe stop, no divergence, no time-out).
- Multi-run distributions: every numeric metric becomes ``{"median", "p95", "max"}`` over runs
  (linear-interpolated percentiles); ``None`` values (never settled) count as +∞, so a
  percentile that reaches them is ``None``. ``stable`` becomes ``True`` only if every run is
  stable, with ``unstable_runs`` counting the others.
"""

import math

import numpy as np

from tricycle_workbench.core.errors import input_error

__all__ = [
    "ACTUATOR_NAMES",
    "METRIC_NAMES",
    "NOISE_FLOOR_FACTOR",
    "PAPER_FIGURES",
    "combine_legs",
    "distribution",
    "leg_metrics",
    "localizer_lateral_error",
    "mark_samples",
    "noise_floor",
    "run_values",
    "settling_index",
    "summarise_runs",
    "transient_end_index",
]

#: Multiple of the rms localizer lateral error below which the transient and settling bands
#: never shrink (:func:`noise_floor`).
NOISE_FLOOR_FACTOR = 1.0

#: Metric names reported for every run (and every leg), in table order.
METRIC_NAMES = (
    "max_lateral_error_after_transient_m",
    "rms_lateral_error_after_transient_m",
    "max_wheel_orientation_error_after_transient_deg",
    "max_lateral_error_m",
    "settling_distance_m",
    "transient_end_distance_m",
    "final_lateral_error_m",
    "final_heading_error_deg",
    "localizer_mean_abs_lateral_error_m",
    "localizer_std_lateral_error_m",
    "localizer_max_lateral_error_m",
    "paper_localizer_mean_abs_lateral_error_m",
    "paper_localizer_std_abs_lateral_error_m",
    "paper_localizer_max_abs_lateral_error_m",
    "stable",
)

#: Actuator metric names (reported when the harness supplies the actuator signals).
ACTUATOR_NAMES = (
    "time_at_steer_rate_limit_s",
    "time_at_steer_rate_limit_fraction",
    "time_at_steer_angle_limit_s",
    "time_at_steer_angle_limit_fraction",
    "peak_commanded_steer_rate_degps",
    "peak_wheel_steer_rate_degps",
    "peak_steer_angle_deg",
)

_PAPER_NAMES = (
    "paper_localizer_mean_abs_lateral_error_m",
    "paper_localizer_std_abs_lateral_error_m",
    "paper_localizer_max_abs_lateral_error_m",
)

#: The paper's experimental figures (SPEC §8), for side-by-side reading; ``None`` = not given.
PAPER_FIGURES = {
    "max_lateral_error_after_transient_m": 0.0165,
    "rms_lateral_error_after_transient_m": None,
    "max_wheel_orientation_error_after_transient_deg": 3.8,
    "max_lateral_error_m": None,
    "settling_distance_m": None,
    "transient_end_distance_m": None,
    "final_lateral_error_m": None,
    "final_heading_error_deg": None,
    "localizer_mean_abs_lateral_error_m": None,
    "localizer_std_lateral_error_m": None,
    "localizer_max_lateral_error_m": None,
    "paper_localizer_mean_abs_lateral_error_m": 0.0097,
    "paper_localizer_std_abs_lateral_error_m": 0.0066,
    "paper_localizer_max_abs_lateral_error_m": 0.023,
    "stable": True,
}


def localizer_lateral_error(x_est, y_est, x_true, y_true, direction):
    """Localizer lateral error of a point: (estimated − true) projected on the true path normal.

    Parameters
    ----------
    x_est, y_est : array_like
        Estimated position of the guided point [m].
    x_true, y_true : array_like
        True position of the same point [m].
    direction : array_like
        Direction of the point's true path (its true direction of motion, chassis-forward
        convention) [rad].

    Returns
    -------
    ndarray
        Signed lateral error [m], positive to the left of ``direction``.
    """
    dx = np.asarray(x_est, float) - np.asarray(x_true, float)
    dy = np.asarray(y_est, float) - np.asarray(y_true, float)
    d = np.asarray(direction, float)
    return -dx * np.sin(d) + dy * np.cos(d)


def transient_end_index(eps, active, zero_offset=1e-3, floor=0.0):
    """Index of the end of the transient of each run.

    Parameters
    ----------
    eps : ndarray (N, T)
        True lateral error of the guided point [m].
    active : ndarray of bool (N, T)
        Samples that belong to the leg (a contiguous block per run).
    zero_offset : float
        Initial offsets below this are treated as zero [m].
    floor : float or ndarray (N,)
        Smallest half-width of the band [m]: the band is ``max(0.1 |ε0|, floor)`` (the
        localization noise floor, see :func:`noise_floor`; 0 = the plain 10 % band).

    Returns
    -------
    index : ndarray of int (N,)
        Sample index where the transient ends (the first active sample with
        ``|ε| < max(0.1 |ε0|, floor)``, or the first active sample when
        ``|ε0| < zero_offset``).
    settled : ndarray of bool (N,)
        False when the transient never ended (then ``index`` is the first active sample).
    """
    eps = np.asarray(eps, float)
    active = np.asarray(active, bool)
    n = eps.shape[0]
    has = active.any(axis=1)
    first = np.where(has, np.argmax(active, axis=1), 0)
    rows = np.arange(n)
    eps0 = np.abs(eps[rows, first])
    band = np.maximum(0.1 * eps0, floor)
    below = active & (np.abs(eps) < band[:, None])
    ended = below.any(axis=1)
    idx = np.where(ended, np.argmax(below, axis=1), first)
    zero = eps0 < zero_offset
    idx = np.where(zero, first, idx)
    settled = (ended | zero) & has
    return idx, settled


def noise_floor(loc_lat, active, factor=NOISE_FLOOR_FACTOR):
    """The localization noise floor of each run: ``factor`` × rms of ``e_lat`` over the leg.

    The guidance steers by the localizer's estimate, so the true ε cannot be held tighter than
    the error of that estimate: a band narrower than it (2 % of a 110 mm offset is 2.2 mm, the
    paper's localizer errs by ~10 mm) is never entered for good, and every later figure would
    count as "transient". With an exact localizer the floor is 0 and the bands are the plain
    10 % and 2 % ones.

    Parameters
    ----------
    loc_lat : ndarray (N, T)
        Localizer lateral error of the guided point [m].
    active : ndarray of bool (N, T)
        Samples of the leg.
    factor : float
        Multiple of the rms [-] (1: the band is never narrower than the rms error of the
        position the controller steers by; the loop low-passes that error, so |ε| does dip
        below it once the transient is over).

    Returns
    -------
    ndarray (N,)
        The floor [m] (0 for a run without finite samples).
    """
    mask = np.asarray(active, bool) & np.isfinite(loc_lat)
    count = mask.sum(axis=1)
    ms = np.where(mask, np.asarray(loc_lat, float) ** 2, 0.0).sum(axis=1) / np.maximum(count, 1)
    return factor * np.sqrt(ms)


def settling_index(eps, active, zero_offset=1e-3, band=0.02, floor=0.0):
    """Index of the last exit from the settling band of each run (SPEC §11).

    Parameters
    ----------
    eps : ndarray (N, T)
        True lateral error of the guided point [m].
    active : ndarray of bool (N, T)
        Samples that belong to the leg (a contiguous block per run).
    zero_offset : float
        Initial offsets below this are treated as zero (settled at the start) [m].
    band : float
        Half-width of the band as a fraction of ``|ε0|`` (0.02: the 2 % band).
    floor : float or ndarray (N,)
        Smallest half-width of the band [m]: ``max(band · |ε0|, floor)`` (the localization
        noise floor, see :func:`noise_floor`; 0 = the plain SPEC §11 band).

    Returns
    -------
    index : ndarray of int (N,)
        The last active sample with ``|ε| > band · |ε0|``; the first active sample when there
        is none or when ``|ε0| < zero_offset``.
    settled : ndarray of bool (N,)
        False when the leg's last active sample is still outside the band (or the run has no
        active sample).
    """
    eps = np.asarray(eps, float)
    active = np.asarray(active, bool)
    n, t_len = eps.shape
    has = active.any(axis=1)
    first = np.where(has, np.argmax(active, axis=1), 0)
    last = np.where(has, t_len - 1 - np.argmax(active[:, ::-1], axis=1), 0)
    eps0 = np.abs(eps[np.arange(n), first])
    half = np.maximum(band * eps0, floor)
    outside = active & (np.abs(eps) > half[:, None])
    any_out = outside.any(axis=1)
    exit_idx = np.where(any_out, t_len - 1 - np.argmax(outside[:, ::-1], axis=1), first)
    zero = eps0 < zero_offset
    idx = np.where(zero, first, exit_idx)
    settled = has & (zero | ~any_out | (exit_idx < last))
    return idx, settled


def _actuators(steer_rate, wheel_rate, gamma, rate_limited, angle_limited, active, t):
    """The actuator figures of one leg (see the module doc) and their pooled counts."""
    count = active.sum(axis=1)
    t_arr = np.asarray(t, float)
    period = (t_arr[-1] - t_arr[0]) / (t_arr.size - 1) if t_arr.size > 1 else 0.0
    n_rate = (active & np.asarray(rate_limited, bool)).sum(axis=1)
    n_angle = (active & np.asarray(angle_limited, bool)).sum(axis=1)
    frac = np.maximum(count, 1)
    return {
        "time_at_steer_rate_limit_s": n_rate * period,
        "time_at_steer_rate_limit_fraction": n_rate / frac,
        "time_at_steer_angle_limit_s": n_angle * period,
        "time_at_steer_angle_limit_fraction": n_angle / frac,
        "peak_commanded_steer_rate_degps": np.degrees(_masked_max(steer_rate, active)),
        "peak_wheel_steer_rate_degps": np.degrees(_masked_max(wheel_rate, active)),
        "peak_steer_angle_deg": np.degrees(_masked_max(gamma, active)),
        "_act_count": count,
        "_act_rate_count": n_rate,
        "_act_angle_count": n_angle,
    }


def _masked_max(values, mask):
    v = np.where(mask, np.abs(values), -np.inf)
    m = v.max(axis=1, initial=-np.inf)
    return np.where(np.isfinite(m), m, 0.0)


def mark_samples(t, active, mark_period=1.0):
    """Control samples nearest the ground-truth marks of each run's leg.

    Marks fall at ``t_start + k · mark_period`` (k = 0, 1, ...), where ``t_start`` is the
    time of the run's first active sample, up to the time of its last active sample; each
    mark takes the sample nearest its time (the earlier one on a tie).

    Parameters
    ----------
    t : ndarray (T,)
        Sample times, increasing [s].
    active : ndarray of bool (N, T)
        Samples that belong to the leg (a contiguous block per run).
    mark_period : float
        Time between two marks [s].

    Returns
    -------
    index : ndarray of int (N, K)
        Sample index of mark k of each run (K = the largest number of marks of any run).
    valid : ndarray of bool (N, K)
        False for the padding of runs with fewer marks (and for every mark of a run with no
        active sample).
    """
    if not (isinstance(mark_period, (int, float)) and math.isfinite(mark_period)) or (
        mark_period <= 0
    ):
        raise input_error("mark_samples", "mark_period", mark_period, "a positive time [s]")
    t = np.asarray(t, float)
    active = np.asarray(active, bool)
    n, t_len = active.shape
    has = active.any(axis=1)
    if not has.any():
        return np.zeros((n, 0), int), np.zeros((n, 0), bool)
    first = np.where(has, np.argmax(active, axis=1), 0)
    last = np.where(has, t_len - 1 - np.argmax(active[:, ::-1], axis=1), 0)
    t0, t1 = t[first], t[last]
    tol = 1e-9 * mark_period  # a mark on the last sample, up to rounding, counts
    k_max = int(np.floor((np.where(has, t1 - t0, 0.0).max() + tol) / mark_period)) + 1
    tau = t0[:, None] + mark_period * np.arange(k_max)[None, :]
    valid = has[:, None] & (tau <= t1[:, None] + tol)
    j = np.clip(np.searchsorted(t, tau), 1, max(t_len - 1, 1))
    lo = np.maximum(j - 1, 0)
    hi = np.minimum(j, t_len - 1)
    idx = np.where(tau - t[lo] <= t[hi] - tau, lo, hi)
    idx = np.clip(idx, first[:, None], last[:, None])
    valid &= active[np.arange(n)[:, None], idx]
    return idx, valid


def _paper_localizer(loc_lat, lmask, t, mark_period, position_sigma, rng):
    """The ``paper_localizer_*`` figures of one leg and their pooled sums (see module doc)."""
    n = loc_lat.shape[0]
    names = ("_paper_count", "_paper_sum_abs", "_paper_sum_abs2", *_PAPER_NAMES)
    if t is None:  # no sample times, no marks: undefined
        return {k: np.full(n, np.nan) for k in names}
    idx, valid = mark_samples(t, lmask, mark_period)
    val = loc_lat[np.arange(n)[:, None], idx]
    if position_sigma > 0:
        if rng is None:
            raise input_error(
                "leg_metrics", "rng", rng, "a numpy Generator when position_sigma > 0"
            )
        val = val + position_sigma * rng.standard_normal(val.shape)
    pabs = np.where(valid, np.abs(val), 0.0)
    count = valid.sum(axis=1)
    total = pabs.sum(axis=1)
    mean = total / np.maximum(count, 1)
    var = np.where(valid, (pabs - mean[:, None]) ** 2, 0.0).sum(axis=1) / np.maximum(count, 1)
    return dict(
        zip(
            names,
            (count, total, (pabs**2).sum(axis=1), mean, np.sqrt(var), _masked_max(pabs, valid)),
            strict=True,
        )
    )


def leg_metrics(
    *,
    eps,
    wheel_error,
    s,
    loc_lat,
    active,
    heading_error=None,
    zero_offset=1e-3,
    bound_floor=0.05,
    t=None,
    end_window=2.0,
    ok=None,
    mark_period=1.0,
    position_sigma=0.0,
    rng=None,
    steer_rate=None,
    wheel_rate=None,
    gamma=None,
    rate_limited=None,
    angle_limited=None,
):
    """Metrics of one leg for N runs (vectorised).

    Parameters
    ----------
    eps : ndarray (N, T)
        True lateral error of the guided point [m].
    wheel_error : ndarray (N, T)
        True wheel-orientation error ``ξ_r − ξ_r,ref`` [rad].
    s : ndarray (N, T)
        Arc length of the guided point's projection on the path [m].
    loc_lat : ndarray (N, T)
        Localizer lateral error of the guided point [m].
    active : ndarray of bool (N, T)
        Samples that belong to the leg (contiguous per run; non-finite samples are ignored).
    heading_error : ndarray (N, T), optional
        True chassis heading error ξ − ξ_ref [rad] (for the final heading error).
    zero_offset : float
        See :func:`transient_end_index` [m].
    bound_floor : float
        ``stable`` also requires the max ``|ε|`` over the end window not to exceed
        ``max(|ε0|, bound_floor)`` [m] (a limit cycle or a slow divergence after the first
        crossing is not stable; a bounded tracking error in a corner is).
    t : ndarray (T,), optional
        Sample times [s]; None = the end window is the whole post-transient window and the
        ``paper_localizer_*`` figures are undefined (NaN): they need the marks' times.
    end_window : float
        Length of the end window: the last ``end_window`` seconds of the leg [s].
    ok : ndarray of bool (N,), optional
        Extra per-run condition for ``stable`` (e.g. path completed, no fail-safe stop,
        no divergence). Defaults to all True.
    mark_period : float
        Time between two ground-truth marks for the ``paper_localizer_*`` figures [s]
        (:func:`mark_samples`).
    position_sigma : float
        Standard deviation of the ground truth's position error, drawn per mark and added to
        the mark's ``e_lat`` [m]; 0 draws nothing.
    rng : numpy.random.Generator, optional
        Source of those draws (needed when ``position_sigma > 0``).
    steer_rate, wheel_rate, gamma : ndarray (N, T), optional
        Commanded steering rate ``u`` [rad/s], the wheel's steering rate [rad/s] and the
        steering angle [rad]; with the two flags and ``t`` they add :data:`ACTUATOR_NAMES`.
    rate_limited, angle_limited : ndarray of bool (N, T), optional
        Saturation flags of each sample: rate command at the limit, servo reference clipped at
        the angle limit.

    Returns
    -------
    dict
        Metric name -> ndarray (N,) (float, with NaN standing for "undefined" in
        ``settling_distance_m`` and ``transient_end_distance_m``; bool for ``stable``) plus
        ``settled`` (bool) and private ``_``-prefixed sums for :func:`combine_legs`.
    """
    eps = np.asarray(eps, float)
    n, t_len = eps.shape
    wheel_error = np.asarray(wheel_error, float)
    s = np.asarray(s, float)
    loc_lat = np.asarray(loc_lat, float)
    finite = np.isfinite(eps) & np.isfinite(wheel_error) & np.isfinite(s)
    all_finite = ~(np.asarray(active, bool) & ~finite).any(axis=1)
    active = np.asarray(active, bool) & finite
    rows = np.arange(n)
    floor = noise_floor(loc_lat, active)
    idx, settled = transient_end_index(eps, active, zero_offset, floor)
    after = active & (np.arange(t_len)[None, :] >= idx[:, None])
    count = after.sum(axis=1)
    max_eps = _masked_max(eps, after)
    rms = np.sqrt(np.where(after, eps**2, 0.0).sum(axis=1) / np.maximum(count, 1))
    max_wheel = np.degrees(_masked_max(wheel_error, after))
    has = active.any(axis=1)
    first = np.where(has, np.argmax(active, axis=1), 0)
    last = np.where(has, t_len - 1 - np.argmax(active[:, ::-1], axis=1), 0)
    transient_end = np.where(settled, np.abs(s[rows, idx] - s[rows, first]), np.nan)
    s_idx, in_band = settling_index(eps, active, zero_offset, floor=floor)
    settling = np.where(in_band, np.abs(s[rows, s_idx] - s[rows, first]), np.nan)
    final_eps = np.abs(eps[rows, last])
    if heading_error is None:
        final_head = np.degrees(np.abs(wheel_error[rows, last]))
    else:
        final_head = np.degrees(np.abs(np.asarray(heading_error, float)[rows, last]))
    lmask = active & np.isfinite(loc_lat)
    lcount = np.maximum(lmask.sum(axis=1), 1)
    labs = np.where(lmask, np.abs(loc_lat), 0.0)
    lmean = labs.sum(axis=1) / lcount
    lvar = np.where(lmask, (np.abs(loc_lat) - lmean[:, None]) ** 2, 0.0).sum(axis=1) / lcount
    lmax = _masked_max(loc_lat, lmask)
    paper = _paper_localizer(loc_lat, lmask, t, mark_period, position_sigma, rng)
    eps0 = np.abs(eps[rows, first])
    if t is None:
        window = after
    else:
        t_arr = np.asarray(t, float)[None, :]
        window = after & (t_arr >= t_arr[0, last][:, None] - end_window)
    bounded = _masked_max(eps, window) <= np.maximum(eps0, bound_floor)
    stable = settled & all_finite & has & bounded
    if ok is not None:
        stable = stable & np.asarray(ok, bool)
    act = {}
    if steer_rate is not None:
        if t is None:
            raise input_error("leg_metrics", "t", t, "sample times with the actuator signals")
        act = _actuators(steer_rate, wheel_rate, gamma, rate_limited, angle_limited, active, t)
    return {
        "max_lateral_error_after_transient_m": max_eps,
        "rms_lateral_error_after_transient_m": rms,
        "max_wheel_orientation_error_after_transient_deg": max_wheel,
        "max_lateral_error_m": _masked_max(eps, active),
        "settling_distance_m": settling,
        "transient_end_distance_m": transient_end,
        "final_lateral_error_m": final_eps,
        "final_heading_error_deg": final_head,
        "localizer_mean_abs_lateral_error_m": lmean,
        "localizer_std_lateral_error_m": np.sqrt(lvar),
        "localizer_max_lateral_error_m": lmax,
        **{k: paper[k] for k in _PAPER_NAMES},
        **act,
        "stable": stable,
        "settled": settled,
        "_count_after": count,
        "_loc_count": lmask.sum(axis=1),
        "_loc_sum_abs": labs.sum(axis=1),
        "_loc_sum_abs2": np.where(lmask, loc_lat**2, 0.0).sum(axis=1),
        **{k: v for k, v in paper.items() if k.startswith("_")},
    }


def combine_legs(legs):
    """Whole-scenario metrics from per-leg metrics (N runs each).

    Maxima are maxima over legs; the RMS and the localizer mean/std are pooled over every
    sample of every leg, the ``paper_localizer_*`` mean/std over every mark of every leg; the
    settling distance is the largest of the legs' (undefined if any leg never settled); final
    errors are the last leg's; ``stable`` requires every leg stable. For the actuators: times
    add up, fractions are pooled over every active sample, peaks are maxima.

    Parameters
    ----------
    legs : list of dict
        Outputs of :func:`leg_metrics`, in leg order.

    Returns
    -------
    dict
        Same keys as :func:`leg_metrics` (without the private pooled sums).
    """
    if len(legs) == 1:
        return {k: v for k, v in legs[0].items() if not k.startswith("_")}

    def stack(key):
        return np.stack([np.asarray(leg[key], float) for leg in legs])

    cnt = stack("_count_after")
    rms2 = stack("rms_lateral_error_after_transient_m") ** 2 * cnt
    lcnt = stack("_loc_count").sum(axis=0)
    lsum = stack("_loc_sum_abs").sum(axis=0)
    lsq = stack("_loc_sum_abs2").sum(axis=0)
    lmean = lsum / np.maximum(lcnt, 1)
    lvar = np.maximum(lsq / np.maximum(lcnt, 1) - lmean**2, 0.0)
    pcnt = stack("_paper_count").sum(axis=0)
    pmean = stack("_paper_sum_abs").sum(axis=0) / np.maximum(pcnt, 1)
    pvar = np.maximum(stack("_paper_sum_abs2").sum(axis=0) / np.maximum(pcnt, 1) - pmean**2, 0.0)

    def worst(key):  # the largest of the legs', undefined if any leg's is
        v = stack(key)
        return np.where(np.isnan(v).any(0), np.nan, np.nan_to_num(v).max(0))

    out = {
        "max_lateral_error_after_transient_m": stack("max_lateral_error_after_transient_m").max(0),
        "rms_lateral_error_after_transient_m": np.sqrt(rms2.sum(0) / np.maximum(cnt.sum(0), 1)),
        "max_wheel_orientation_error_after_transient_deg": stack(
            "max_wheel_orientation_error_after_transient_deg"
        ).max(0),
        "max_lateral_error_m": stack("max_lateral_error_m").max(0),
        "settling_distance_m": worst("settling_distance_m"),
        "transient_end_distance_m": worst("transient_end_distance_m"),
        "final_lateral_error_m": np.asarray(legs[-1]["final_lateral_error_m"], float),
        "final_heading_error_deg": np.asarray(legs[-1]["final_heading_error_deg"], float),
        "localizer_mean_abs_lateral_error_m": lmean,
        "localizer_std_lateral_error_m": np.sqrt(lvar),
        "localizer_max_lateral_error_m": stack("localizer_max_lateral_error_m").max(0),
        "paper_localizer_mean_abs_lateral_error_m": pmean,
        "paper_localizer_std_abs_lateral_error_m": np.sqrt(pvar),
        "paper_localizer_max_abs_lateral_error_m": stack(
            "paper_localizer_max_abs_lateral_error_m"
        ).max(0),
        **_combine_actuators(legs, stack),
        "stable": np.all([np.asarray(leg["stable"], bool) for leg in legs], axis=0),
        "settled": np.all([np.asarray(leg["settled"], bool) for leg in legs], axis=0),
    }
    return out


def _combine_actuators(legs, stack):
    """Whole-scenario actuator figures (empty when the legs have none)."""
    if "_act_count" not in legs[0]:
        return {}
    count = np.maximum(stack("_act_count").sum(0), 1)
    out = {}
    for limit in ("rate", "angle"):
        out[f"time_at_steer_{limit}_limit_s"] = stack(f"time_at_steer_{limit}_limit_s").sum(0)
        out[f"time_at_steer_{limit}_limit_fraction"] = stack(f"_act_{limit}_count").sum(0) / count
    for key in ACTUATOR_NAMES[4:]:
        out[key] = stack(key).max(0)
    return {k: out[k] for k in ACTUATOR_NAMES}


def _scalar(value, key):
    if key in ("stable", "settled"):
        return bool(value)
    v = float(value)
    return v if math.isfinite(v) else None


def run_values(metrics, i):
    """The metrics of run ``i`` as a JSON-ready dict (numbers, bools, ``None``)."""
    return {k: _scalar(np.asarray(v)[i], k) for k, v in metrics.items() if not k.startswith("_")}


def distribution(values):
    """Median, 95th percentile and maximum over runs.

    Parameters
    ----------
    values : sequence of float or None
        One value per run; ``None`` (undefined, e.g. never settled) counts as +∞.

    Returns
    -------
    dict
        ``{"median", "p95", "max"}``; an entry is ``None`` when it reaches an undefined run.
    """
    arr = np.array([np.inf if v is None else float(v) for v in values], dtype=float)
    if arr.size == 0:
        return {"median": None, "p95": None, "max": None}
    arr = np.sort(np.where(np.isnan(arr), np.inf, arr))
    out = {}
    for name, q in (("median", 0.5), ("p95", 0.95), ("max", 1.0)):
        # linear interpolation between order statistics (numpy's default), +inf-safe
        pos = q * (arr.size - 1)
        lo = math.floor(pos)
        hi = min(lo + 1, arr.size - 1)
        frac = pos - lo
        if frac == 0.0:
            v = arr[lo]
        elif math.isinf(arr[hi]):  # reaches an undefined run (no inf - inf)
            v = math.inf
        else:
            v = arr[lo] + (arr[hi] - arr[lo]) * frac
        out[name] = float(v) if math.isfinite(v) else None
    return out


def summarise_runs(per_run):
    """Summarise a list of per-run metric dicts (as from :func:`run_values`).

    With one run the metrics are returned as they are (numbers); with more, every numeric
    metric becomes a :func:`distribution`, ``stable`` is True only if all runs are stable and
    ``unstable_runs`` counts the others; other boolean flags become the number of runs that
    raised them.

    Parameters
    ----------
    per_run : list of dict

    Returns
    -------
    dict
    """
    if not per_run:
        raise ValueError("no runs to summarise")
    if len(per_run) == 1:
        return dict(per_run[0])
    out = {}
    for key in per_run[0]:
        vals = [r.get(key) for r in per_run]
        if key in ("stable", "settled"):
            out[key] = all(bool(v) for v in vals)
            if key == "stable":
                out["unstable_runs"] = sum(1 for v in vals if not v)
        elif all(isinstance(v, bool) for v in vals):
            out[key] = sum(1 for v in vals if v)  # a flag: how many runs raised it
        else:
            out[key] = distribution(vals)
    return out
