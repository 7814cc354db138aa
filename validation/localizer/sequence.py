"""Running a localizer: the factory of the localizer kinds and one vehicle's logs in sequence.

Owns :func:`make_localizer` (the vectorised
:class:`~tricycle_workbench.validation.localizer.dynamic.DynamicLocalizer`, or its EKF variant
:class:`~tricycle_workbench.validation.localizer.ekf.EKFLocalizer` for ``method="ekf"``) and
:func:`localize_sequence`, the sequential wrapper of one vehicle's detection and odometry logs
(the path of ``tricycle localize``). It sits above both localizer modules, so that the EKF can
inherit the dynamic localizer without an import cycle.
"""

import numpy as np

from tricycle_workbench.validation.localizer.dynamic import (
    DetectionResults,
    DynamicLocalizer,
    LocalizerConfig,
)
from tricycle_workbench.validation.localizer.ekf import EKFLocalizer
from tricycle_workbench.validation.localizer.guard import screen_odometry

__all__ = ["localize_sequence", "make_localizer"]


def make_localizer(robot, reflector_map, n, config=None):
    """The localizer for ``config.method``: :class:`DynamicLocalizer`, or the EKF for "ekf".

    Parameters
    ----------
    robot, reflector_map, n, config
        As :class:`DynamicLocalizer`.

    Returns
    -------
    DynamicLocalizer
    """
    config = LocalizerConfig() if config is None else config
    if config.method == "ekf":
        return EKFLocalizer(robot, reflector_map, n, config)
    return DynamicLocalizer(robot, reflector_map, n, config)


def localize_sequence(
    robot,
    reflector_map,
    det_t,
    det_bearing,
    odo_t,
    odo_v,
    odo_gamma,
    initial,
    config=None,
    det_reflector=None,
    interpolate=True,
):
    """Run one vehicle's logs through the localizer, in time order (the CLI's path).

    Odometry and detections are merged by time. Between two events the odometry is held:
    with ``interpolate`` (offline logs) at the mean of its linear interpolation over the
    interval, otherwise at the last sample (zero-order hold, as on the vehicle). Before the
    first sample the first one is used. With ``config.odometry_check`` (default) the logged
    samples are first checked against the robot's limits
    (:func:`~tricycle_workbench.validation.localizer.guard.screen_odometry`): a rejected
    sample is replaced by the last accepted one *before* the interpolation, so that it does
    not leak into its neighbours' intervals.

    Parameters
    ----------
    robot : Robot
    reflector_map : ReflectorMap
    det_t, det_bearing : ndarray (K,)
        Detection times [s] (non-decreasing) and readings [rad].
    odo_t, odo_v, odo_gamma : ndarray (S,)
        Odometry sample times [s] (increasing), speeds [m/s], steering angles [rad].
    initial : tuple of float
        Pose of O ``(x, y, psi)`` at the first event [m, m, rad].
    config : LocalizerConfig, optional
        ``method="ekf"`` selects the EKF.
    det_reflector : ndarray of int (K,), optional
        Reflector index per detection (``--use-ids``; −1 = spurious).
    interpolate : bool
        Linear interpolation of the odometry between samples (default) or zero-order hold.

    Returns
    -------
    DetectionResults
        One row per detection (run 0), with ``odometry_rejected`` (S,).
    """
    det_t = np.asarray(det_t, float)
    odo_t = np.asarray(odo_t, float)
    loc = make_localizer(robot, reflector_map, 1, config)
    odo_bad = np.zeros(odo_t.size, dtype=bool)
    if loc.config.odometry_check:
        odo_v, odo_gamma, odo_bad = screen_odometry(loc.limits, odo_t, odo_v, odo_gamma)
    t0 = min(det_t[0] if det_t.size else np.inf, odo_t[0])
    loc.reset(*initial, t=t0)
    # events: odometry sample times and detection times, detections after samples at ties
    times = np.concatenate([odo_t, det_t])
    kind = np.concatenate([np.zeros(odo_t.size, int), np.ones(det_t.size, int)])
    ref = np.concatenate([np.arange(odo_t.size), np.arange(det_t.size)])
    order = np.lexsort((kind, times))
    k_out = det_t.size
    out = {
        "x": np.empty(k_out),
        "y": np.empty(k_out),
        "psi": np.empty(k_out),
        "status": np.empty(k_out, np.int8),
        "n": np.empty(k_out, np.int16),
        "refl": np.empty(k_out, np.int64),
    }
    one = np.ones(1, bool)
    t_prev = t0
    for e in order:
        te = times[e]
        if te > t_prev:
            if interpolate:
                tm = 0.5 * (t_prev + te)
                v = np.interp(tm, odo_t, odo_v)
                g = np.interp(tm, odo_t, odo_gamma)
            else:
                j = max(int(np.searchsorted(odo_t, t_prev, side="right")) - 1, 0)
                v, g = odo_v[j], odo_gamma[j]
            loc.set_odometry(v, g)
            loc.propagate(te)
            t_prev = te
        if kind[e] == 1:
            i = ref[e]
            r = None if det_reflector is None else np.array([det_reflector[i]])
            loc.update(one, te, np.array([det_bearing[i]]), r)
            out["x"][i], out["y"][i], out["psi"][i] = loc.x[0], loc.y[0], loc.psi[0]
            out["status"][i], out["n"][i] = loc.status[0], loc.n_used[0]
            out["refl"][i] = loc.last_reflector[0]
    return DetectionResults(
        run=np.zeros(k_out, np.int64),
        t=det_t,
        x=out["x"],
        y=out["y"],
        psi=out["psi"],
        status=out["status"],
        n_reflectors=out["n"],
        reflector=out["refl"],
        odometry_rejected=odo_bad,
    )
