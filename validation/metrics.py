"""Closed-loop performance metrics (issue 6 definitions), vectorised over runs.

This module owns the *definitions* of every figure that ``tricycle validate`` reports and the
way a Monte Carlo campaign summarises them. It works on plain arrays (leading axis = run,
second axis = control sample), so it is independent of how the time series were produced.

Definitions
-----------
- ε is the TRUE signed lateral error of the guided point (C in cruise, O in manoeuvre), SPEC §3
  and §4.1 sign conventions.
- The transient ends the first time the true ``|ε|`` falls below 10 % of the initial offset
  ``|ε(t0)|``; when the initial offset is zero (below ``zero_offset``, default 1 mm, the size of
  the localizer's noise) it ends at the start. When it never ends the run is flagged
  ``settled = False``, the "after transient" window is the whole leg (so the figures stay
  numbers and stay pessimistic) and ``settling_distance_m`` is ``None``.
- ``settling_distance_m``: arc length travelled along the path by the guided point's projection
  from the start of the leg to the end of the transient [m].
- Wheel-orientation error: ``ξ_r − ξ_r,ref`` where ξ_r = ψ + γ − θ_p is the drive wheel's
  orientation error relative to the path direction (chassis-forward convention, SPEC §4.1) and
  ξ_r,ref its value on the steady reference (0 for a C-guided path, γ_ref = atan(L κ) for an
  O-guided one). The harness supplies it; this module only takes max ``|·|``.
- Localizer lateral error ``e_lat``: the component, perpendicular to the true path of the guided
  point (its true direction of motion), of (estimated − true) position of that point. The
  paper's pair "mean |e_lat|, standard deviation" is reported as the mean and the standard
  deviation of ``|e_lat|`` over every control sample of the leg.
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

__all__ = [
    "METRIC_NAMES",
    "PAPER_FIGURES",
    "combine_legs",
    "distribution",
    "leg_metrics",
    "localizer_lateral_error",
    "run_values",
    "summarise_runs",
    "transient_end_index",
]

#: Metric names reported for every run (and every leg), in table order.
METRIC_NAMES = (
    "max_lateral_error_after_transient_m",
    "rms_lateral_error_after_transient_m",
    "max_wheel_orientation_error_after_transient_deg",
    "settling_distance_m",
    "final_lateral_error_m",
    "final_heading_error_deg",
    "localizer_mean_abs_lateral_error_m",
    "localizer_std_lateral_error_m",
    "localizer_max_lateral_error_m",
    "stable",
)

#: The paper's experimental figures (SPEC §8), for side-by-side reading; ``None`` = not given.
PAPER_FIGURES = {
    "max_lateral_error_after_transient_m": 0.0165,
    "rms_lateral_error_after_transient_m": None,
    "max_wheel_orientation_error_after_transient_deg": 3.8,
    "settling_distance_m": None,
    "final_lateral_error_m": None,
    "final_heading_error_deg": None,
    "localizer_mean_abs_lateral_error_m": 0.0097,
    "localizer_std_lateral_error_m": 0.0066,
    "localizer_max_lateral_error_m": 0.023,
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


def transient_end_index(eps, active, zero_offset=1e-3):
    """Index of the end of the transient of each run.

    Parameters
    ----------
    eps : ndarray (N, T)
        True lateral error of the guided point [m].
    active : ndarray of bool (N, T)
        Samples that belong to the leg (a contiguous block per run).
    zero_offset : float
        Initial offsets below this are treated as zero [m].

    Returns
    -------
    index : ndarray of int (N,)
        Sample index where the transient ends (the first active sample with
        ``|ε| < 0.1 |ε0|``, or the first active sample when ``|ε0| < zero_offset``).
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
    below = active & (np.abs(eps) < 0.1 * eps0[:, None])
    ended = below.any(axis=1)
    idx = np.where(ended, np.argmax(below, axis=1), first)
    zero = eps0 < zero_offset
    idx = np.where(zero, first, idx)
    settled = (ended | zero) & has
    return idx, settled


def _masked_max(values, mask):
    v = np.where(mask, np.abs(values), -np.inf)
    m = v.max(axis=1)
    return np.where(np.isfinite(m), m, 0.0)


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
        Sample times [s]; None = the end window is the whole post-transient window.
    end_window : float
        Length of the end window: the last ``end_window`` seconds of the leg [s].
    ok : ndarray of bool (N,), optional
        Extra per-run condition for ``stable`` (e.g. path completed, no fail-safe stop,
        no divergence). Defaults to all True.

    Returns
    -------
    dict
        Metric name -> ndarray (N,) (float, with NaN standing for "undefined" in
        ``settling_distance_m``; bool for ``stable``) plus ``settled`` (bool).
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
    idx, settled = transient_end_index(eps, active, zero_offset)
    after = active & (np.arange(t_len)[None, :] >= idx[:, None])
    count = after.sum(axis=1)
    max_eps = _masked_max(eps, after)
    rms = np.sqrt(np.where(after, eps**2, 0.0).sum(axis=1) / np.maximum(count, 1))
    max_wheel = np.degrees(_masked_max(wheel_error, after))
    has = active.any(axis=1)
    first = np.where(has, np.argmax(active, axis=1), 0)
    last = np.where(has, t_len - 1 - np.argmax(active[:, ::-1], axis=1), 0)
    settling = np.where(settled, np.abs(s[rows, idx] - s[rows, first]), np.nan)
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
    return {
        "max_lateral_error_after_transient_m": max_eps,
        "rms_lateral_error_after_transient_m": rms,
        "max_wheel_orientation_error_after_transient_deg": max_wheel,
        "settling_distance_m": settling,
        "final_lateral_error_m": final_eps,
        "final_heading_error_deg": final_head,
        "localizer_mean_abs_lateral_error_m": lmean,
        "localizer_std_lateral_error_m": np.sqrt(lvar),
        "localizer_max_lateral_error_m": lmax,
        "stable": stable,
        "settled": settled,
        "_count_after": count,
        "_loc_count": lmask.sum(axis=1),
        "_loc_sum_abs": labs.sum(axis=1),
        "_loc_sum_abs2": np.where(lmask, loc_lat**2, 0.0).sum(axis=1),
    }


def combine_legs(legs):
    """Whole-scenario metrics from per-leg metrics (N runs each).

    Maxima are maxima over legs; the RMS and the localizer mean/std are pooled over every
    sample of every leg; the settling distance is the largest of the legs' (undefined if any
    leg never settled); final errors are the last leg's; ``stable`` requires every leg stable.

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
    settling = stack("settling_distance_m")
    out = {
        "max_lateral_error_after_transient_m": stack("max_lateral_error_after_transient_m").max(0),
        "rms_lateral_error_after_transient_m": np.sqrt(rms2.sum(0) / np.maximum(cnt.sum(0), 1)),
        "max_wheel_orientation_error_after_transient_deg": stack(
            "max_wheel_orientation_error_after_transient_deg"
        ).max(0),
        "settling_distance_m": np.where(
            np.isnan(settling).any(0), np.nan, np.nan_to_num(settling).max(0)
        ),
        "final_lateral_error_m": np.asarray(legs[-1]["final_lateral_error_m"], float),
        "final_heading_error_deg": np.asarray(legs[-1]["final_heading_error_deg"], float),
        "localizer_mean_abs_lateral_error_m": lmean,
        "localizer_std_lateral_error_m": np.sqrt(lvar),
        "localizer_max_lateral_error_m": stack("localizer_max_lateral_error_m").max(0),
        "stable": np.all([np.asarray(leg["stable"], bool) for leg in legs], axis=0),
        "settled": np.all([np.asarray(leg["settled"], bool) for leg in legs], axis=0),
    }
    return out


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
        v = arr[lo] if frac == 0.0 else arr[lo] + (arr[hi] - arr[lo]) * frac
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
