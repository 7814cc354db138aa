"""Odometry: the traction and steering encoders, and dead reckoning from them (SPEC §6).

Owns the encoder error model (:class:`OdometryErrors`, with the values drawn once per run in
:class:`OdometryRun`), the sampling of the encoders at the control rate
(:func:`sample_odometry`) and dead reckoning (:func:`dead_reckon`, the exact arc of the
kinematics of SPEC §2 over one odometry sample, vectorised).

Measurement model, per sample and run j::

    v_meas     = Q_v( v · (1 + scale_j + σ_vn·n) + bias_v )
    gamma_meas = Q_γ( γ + bias_γ,j + σ_γn·n )

with ``scale_j ~ N(traction_scale, traction_scale_sigma²)``, ``bias_γ,j ~ N(steer_bias,
steer_bias_sigma²)`` drawn once per run, white Gaussian noise ``n``, and ``Q`` rounding to the
nearest multiple of the quantum (0 = no quantisation). The default is exact odometry.
"""

from dataclasses import dataclass

import numpy as np

from tricycle_workbench.core.fileio import require_number
from tricycle_workbench.plant.vehicle import arc_step

__all__ = ["OdometryErrors", "OdometryRun", "dead_reckon", "sample_odometry"]


@dataclass(frozen=True)
class OdometryErrors:
    """Error model of the traction and steering encoders (default: exact).

    Parameters
    ----------
    traction_scale : float
        Mean relative scale error of the traction odometry [-].
    traction_scale_sigma : float
        Standard deviation of the per-run scale error [-] (SPEC §9: 0.003).
    traction_noise_sigma : float
        Relative white noise per sample [-] (SPEC §9: 0.005).
    traction_bias : float
        Constant speed bias [m/s].
    traction_quantum : float
        Speed quantum [m/s]; 0 = none.
    steer_bias : float
        Mean steering-encoder bias [rad].
    steer_bias_sigma : float
        Standard deviation of the per-run steering bias [rad] (SPEC §9: 0.1°).
    steer_noise_sigma : float
        White noise per sample [rad] (SPEC §9: 0.02°).
    steer_quantum : float
        Steering-encoder quantum [rad]; 0 = none.
    """

    traction_scale: float = 0.0
    traction_scale_sigma: float = 0.0
    traction_noise_sigma: float = 0.0
    traction_bias: float = 0.0
    traction_quantum: float = 0.0
    steer_bias: float = 0.0
    steer_bias_sigma: float = 0.0
    steer_noise_sigma: float = 0.0
    steer_quantum: float = 0.0

    def __post_init__(self):
        for name in ("traction_scale", "traction_bias", "steer_bias"):
            require_number(getattr(self, name), "OdometryErrors", name)
        for name in (
            "traction_scale_sigma",
            "traction_noise_sigma",
            "traction_quantum",
            "steer_bias_sigma",
            "steer_noise_sigma",
            "steer_quantum",
        ):
            require_number(getattr(self, name), "OdometryErrors", name, lo=0.0)

    @property
    def exact(self):
        """True when every error source is off."""
        return all(getattr(self, f) == 0.0 for f in self.__dataclass_fields__)

    def draw(self, rng, n):
        """Draw the per-run values for ``n`` runs.

        Parameters
        ----------
        rng : numpy.random.Generator
            Random source.
        n : int
            Number of runs.

        Returns
        -------
        OdometryRun
        """
        scale = self.traction_scale + self.traction_scale_sigma * rng.standard_normal(n)
        bias = self.steer_bias + self.steer_bias_sigma * rng.standard_normal(n)
        return OdometryRun(traction_scale=scale, steer_bias=bias)


@dataclass(frozen=True)
class OdometryRun:
    """Per-run values drawn from :class:`OdometryErrors` (arrays (N,)).

    Parameters
    ----------
    traction_scale : ndarray
        Relative scale error of each run's traction odometry [-].
    steer_bias : ndarray
        Steering-encoder bias of each run [rad].
    """

    traction_scale: np.ndarray
    steer_bias: np.ndarray


def _quantise(values, quantum):
    if quantum <= 0.0:
        return values
    return np.round(values / quantum) * quantum


def sample_odometry(robot, state, errors=None, rng=None, per_run=None):
    """Read the traction and steering encoders of N vehicles at the current instant.

    Parameters
    ----------
    robot : Robot
        Not used by the default model; kept so that encoder models may depend on it.
    state : VehicleState
        True state.
    errors : OdometryErrors, optional
        Error model; default exact.
    rng : numpy.random.Generator, optional
        Needed when a noise source is on.
    per_run : OdometryRun, optional
        Per-run values; default: drawn from ``errors`` with ``rng`` (on every call, so pass
        the run's values in a simulation).

    Returns
    -------
    tuple of ndarray
        ``(v_meas [m/s], gamma_meas [rad])``, shape (N,).
    """
    del robot
    if errors is None or errors.exact:
        return state.v.copy(), state.gamma.copy()
    n = state.n
    if rng is None:
        rng = np.random.default_rng()
    if per_run is None:
        per_run = errors.draw(rng, n)
    v = state.v * (1.0 + per_run.traction_scale)
    if errors.traction_noise_sigma > 0.0:
        v = v + state.v * errors.traction_noise_sigma * rng.standard_normal(n)
    v = _quantise(v + errors.traction_bias, errors.traction_quantum)
    g = state.gamma + per_run.steer_bias
    if errors.steer_noise_sigma > 0.0:
        g = g + errors.steer_noise_sigma * rng.standard_normal(n)
    g = _quantise(g, errors.steer_quantum)
    return v, g


def dead_reckon(x, y, psi, v, gamma, dt, wheelbase):
    """Propagate poses of O over one odometry sample (exact arc, vectorised).

    Parameters
    ----------
    x, y, psi : array_like
        Pose of O [m, m, rad].
    v : array_like
        Measured speed of C [m/s], held over ``dt``.
    gamma : array_like
        Measured steering angle [rad], held over ``dt``.
    dt : array_like
        Duration [s].
    wheelbase : float
        L [m].

    Returns
    -------
    tuple of ndarray
        ``(x [m], y [m], psi [rad])``, ψ wrapped to [−π, π).
    """
    return arc_step(x, y, psi, gamma, v, dt, wheelbase)
