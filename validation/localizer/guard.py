"""Odometry sanity check of the localizer (issue 11): a bad sample is rejected, never used.

One odometry sample with its speed doubled, or 1e308, used to wreck the dead reckoning for
good (every later detection rejected) or turn every pose into NaN. The localizer now checks
each sample (v, γ) against the robot's limits before using it:

- finite, |v| ≤ ``max_speed`` and |γ| ≤ γ_max + ``steer_slack``;
- against the last *accepted* sample, ``dt`` earlier:
  |v − v_prev| ≤ ``margin`` · a_max · dt + ``speed_slack`` (when the robot has an acceleration
  limit) and |γ − γ_prev| ≤ ``margin`` · u_max · dt + ``steer_slack``.

The slacks cover the odometry noise of one sample (SPEC §9: 0.5 % speed noise, 0.02° steering
noise, far below them). A rejected sample is replaced by the last accepted one (held); since
the allowed change grows with ``dt``, a genuine step is accepted again within a few samples.
The checks are vectorised over N runs (:func:`plausible`); :func:`screen_odometry` applies them
to a whole logged series (the path of ``tricycle localize``), sample by sample, because each
sample is compared with the last accepted one.
"""

import math
from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.jit import kernel

__all__ = ["OdometryLimits", "plausible", "screen_odometry"]


@dataclass(frozen=True)
class OdometryLimits:
    """Bounds of a plausible odometry sample (see the module docstring).

    Parameters
    ----------
    max_speed : float
        Largest |v| [m/s].
    steer_max : float
        Largest |γ| before the slack [rad] (the robot's γ_max).
    accel_max : float or None
        The robot's traction acceleration limit [m/s²]; None: no rate check on v.
    steer_rate_max : float
        The robot's steering rate limit [rad/s].
    margin : float
        Factor on both rate limits [-].
    speed_slack : float
        Allowed |Δv| beyond the acceleration limit [m/s].
    steer_slack : float
        Allowed |Δγ| beyond the rate limit, and |γ| beyond γ_max [rad].
    """

    max_speed: float
    steer_max: float
    accel_max: float | None
    steer_rate_max: float
    margin: float = 1.5
    speed_slack: float = 0.05
    steer_slack: float = np.radians(1.0)

    @classmethod
    def from_robot(cls, robot, **kw):
        """The limits of ``robot`` (a :class:`~tricycle_workbench.plant.robot.Robot`)."""
        return cls(
            steer_max=robot.steer_max,
            accel_max=robot.accel_max,
            steer_rate_max=robot.steer_rate_max,
            **kw,
        )


@np.errstate(all="ignore")
def plausible(limits, v, gamma, v_prev, gamma_prev, dt):
    """Which samples pass the checks (vectorised).

    Parameters
    ----------
    limits : OdometryLimits
    v, gamma : ndarray (N,)
        New samples [m/s, rad].
    v_prev, gamma_prev : ndarray (N,)
        Last accepted samples [m/s, rad].
    dt : ndarray (N,)
        Time since the last accepted sample [s]; ``inf`` (none yet) skips the rate checks.

    Returns
    -------
    ndarray of bool, shape (N,)
    """
    v, gamma, v_prev, gamma_prev, dt = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (v, gamma, v_prev, gamma_prev, dt))
    )
    ok = np.empty(v.shape, dtype=bool)
    accel = limits.accel_max is not None
    _plausible_kernel(
        *(np.ascontiguousarray(a).reshape(-1) for a in (v, gamma, v_prev, gamma_prev, dt)),
        float(limits.max_speed), float(limits.steer_max + limits.steer_slack), accel,
        float(limits.margin * limits.accel_max) if accel else 0.0, float(limits.speed_slack),
        float(limits.margin * limits.steer_rate_max), float(limits.steer_slack), ok.reshape(-1),
    )  # fmt: skip
    return ok


@kernel
def _plausible_kernel(v, g, vp, gp, dt, v_max, g_max, accel, dv_rate, dv_slack, dg_rate,
                      dg_slack, ok):  # fmt: skip
    """:func:`plausible` sample by sample: |v| and |γ| within their bounds and, where ``dt``
    is finite, the changes within ``rate · max(dt, 0) + slack`` (the speed's only with
    ``accel``); a NaN anywhere fails."""
    for i in range(v.shape[0]):
        good = abs(v[i]) <= v_max and abs(g[i]) <= g_max
        if math.isfinite(dt[i]):
            d = dt[i] if dt[i] >= 0.0 else 0.0  # np.maximum(dt, 0.0) of a finite dt
            if accel:
                good = good and abs(v[i] - vp[i]) <= dv_rate * d + dv_slack
            good = good and abs(g[i] - gp[i]) <= dg_rate * d + dg_slack
        ok[i] = good


def screen_odometry(limits, t, v, gamma):
    """Check a logged odometry series; rejected samples hold the last accepted one.

    Parameters
    ----------
    limits : OdometryLimits
    t, v, gamma : ndarray (S,)
        Sample times [s] (increasing), speeds [m/s], steering angles [rad].

    Returns
    -------
    v, gamma : ndarray (S,)
        The series with every rejected sample replaced by the last accepted one (the first
        plausible sample before the first accepted one).
    rejected : ndarray of bool (S,)
    """
    t = np.asarray(t, dtype=float)
    v = np.array(v, dtype=float)
    gamma = np.array(gamma, dtype=float)
    s = t.size
    rejected = np.zeros(s, dtype=bool)
    if s == 0:
        return v, gamma, rejected
    # every sample against its predecessor at once; if all pass, that is the answer
    dt = np.concatenate([[np.inf], np.diff(t)])
    vp = np.concatenate([[0.0], v[:-1]])
    gp = np.concatenate([[0.0], gamma[:-1]])
    first = np.flatnonzero(~plausible(limits, v, gamma, vp, gp, dt))
    if first.size == 0:
        return v, gamma, rejected
    k0 = int(first[0])
    vp, gp, tp = (v[k0 - 1], gamma[k0 - 1], t[k0 - 1]) if k0 else (0.0, 0.0, -np.inf)
    for k in range(k0, s):  # sequential from there: each against the last accepted sample
        if plausible(limits, v[k : k + 1], gamma[k : k + 1], vp, gp, t[k : k + 1] - tp)[0]:
            vp, gp, tp = v[k], gamma[k], t[k]
        else:
            rejected[k] = True
    if rejected.any():
        good = np.flatnonzero(~rejected)
        if good.size == 0:
            v[:] = 0.0
            gamma[:] = 0.0
        else:
            j = np.searchsorted(good, np.arange(s), side="right") - 1
            j = good[np.maximum(j, 0)]
            v, gamma = v[j], gamma[j]
    return v, gamma, rejected
